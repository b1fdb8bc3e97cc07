//! Specimen tests: packing quality, grain overlay rules, determinism, save/load.

use feldspar_core::{BondStatus, Settings};
use feldspar_specimen::specimen::*;

mod common;
use common::mineral;

fn params(shape: SpecimenShape, grains: bool) -> SpecimenParams {
    SpecimenParams {
        shape,
        rmin: 0.25e-3,
        rmax_ratio: 1.55,
        installation_stress: 0.1e6,
        cloud_porosity: 0.08,
        minerals: vec![
            mineral("alkali_feldspar", 0.5, 45e9),
            mineral("quartz", 0.25, 60e9),
            mineral("plagioclase", 0.15, 40e9),
            mineral("biotite", 0.10, 23e9),
        ],
        joint: JointSpec {
            sj_kn_factor: 0.5,
            sj_ks_factor: 0.8,
            reading: StiffnessReading::A,
            kinematics: feldspar_core::JointKinematics::ContactPoint,
            normal: JointNormal::CrossedEdge,
            between: JointsBetween::Grains,
            sj_ten: 10e6,
            sj_coh: 60e6,
            sj_fa: 40.0,
            sj_fric: 0.8,
            sj_da: 0.0,
            sj_rmul: 1.0,
        },
        grains: grains.then_some((2e-3, 3e-3)),
        installation_gap: 0.0,
        radii: feldspar_specimen::genesis::RadiusDistribution::Uniform,
        eliminate_floaters: true,
        packing_relaxation: feldspar_specimen::genesis::PackingRelaxation::Fire,
        seed: 7,
        settings: Settings {
            skin: 0.1 * 0.25e-3,
            ..Default::default()
        },
    }
}

fn rect() -> SpecimenShape {
    SpecimenShape::Rectangle {
        width: 0.012,
        height: 0.024,
    }
}

#[test]
fn packing_density_and_coordination_in_range() {
    let s = build(&params(rect(), false)).unwrap();
    let r = &s.report;
    // frictionless polydisperse 2D packing near jamming: porosity 0.14-0.18
    assert!(
        r.porosity > 0.13 && r.porosity < 0.19,
        "porosity {}",
        r.porosity
    );
    // bonded coordination number of a jammed frictionless disk packing: about 3.5-4.5
    assert!(
        r.coordination_number > 3.3 && r.coordination_number < 4.6,
        "coordination {}",
        r.coordination_number
    );
    let pk = r.packing.as_ref().unwrap();
    assert_eq!(
        pk.relaxation,
        feldspar_specimen::genesis::PackingRelaxation::Fire
    );
    assert!(
        (pk.pressure - 0.1e6).abs() < 0.02e6,
        "pressure {}",
        pk.pressure
    );
    // every particle inside the vessel
    let p = &s.engine.particles();
    for i in 0..p.len() {
        assert!(p.x[i][0] > 0.0 && p.x[i][0] < 0.012 && p.x[i][1] > 0.0 && p.x[i][1] < 0.024);
    }
    // the bonded specimen starts nearly stress-free (rgap removes the packing overlaps)
    assert!(s
        .engine
        .bond_state()
        .iter()
        .all(|b| b.status == BondStatus::Bonded));
}

#[test]
fn grain_overlay_rules() {
    let s = build(&params(rect(), true)).unwrap();
    let gs = s.grains.as_ref().unwrap();
    let e = &s.engine;
    assert!(!e.bonds().is_empty() && !e.joints().is_empty());
    // no smooth joint inside a grain and no parallel bond across a boundary
    for b in e.bonds() {
        assert_eq!(s.grain_of[b.i as usize], s.grain_of[b.j as usize]);
        // the bond has its grain's mineral
        assert_eq!(
            e.particles().material[b.i as usize],
            e.particles().material[b.j as usize]
        );
    }
    for (j, st) in e.joints().iter().zip(e.joint_state()) {
        let (gi, gj) = (s.grain_of[j.i as usize], s.grain_of[j.j as usize]);
        assert_ne!(gi, gj);
        assert_eq!(st.status, BondStatus::Bonded);
        // the joint normal is the normal of the grain edge that the centre line crosses
        // nearest the contact point: perpendicular to that polygon edge
        let (xi, xj) = (e.particles().x[j.i as usize], e.particles().x[j.j as usize]);
        let (ri, rj) = (e.particles().r[j.i as usize], e.particles().r[j.j as usize]);
        let dist = ((xj[0] - xi[0]).powi(2) + (xj[1] - xi[1]).powi(2)).sqrt();
        let t_c = (ri + 0.5 * (dist - ri - rj)) / dist;
        let crossed = gs.crossed_edge(gi as usize, gj as usize, xi, xj, t_c);
        let n = crossed.map_or_else(
            || gs.boundary_normal(gi as usize, gj as usize),
            |c| c.normal,
        );
        assert!((j.nj[0] * n[0] + j.nj[1] * n[1]).abs() > 1.0 - 1e-12);
        if let Some(c) = crossed {
            let edge = gs.boundary_edges().into_iter().find(|(a, b, _, _)| {
                (*a, *b) == (c.grains.0.min(c.grains.1), c.grains.0.max(c.grains.1))
            });
            let (_, _, p0, p1) = edge.expect("a crossed edge is a boundary edge");
            let t = [p1[0] - p0[0], p1[1] - p0[1]];
            let l = (t[0] * t[0] + t[1] * t[1]).sqrt();
            assert!((t[0] * j.nj[0] + t[1] * j.nj[1]).abs() / l < 1e-9);
        }
        // oriented along the centre line
        let d = [
            e.particles().x[j.j as usize][0] - e.particles().x[j.i as usize][0],
            e.particles().x[j.j as usize][1] - e.particles().x[j.i as usize][1],
        ];
        assert!(j.nj[0] * d[0] + j.nj[1] * d[1] >= 0.0);
    }
    // the report counts every joint once; the walk reaches the other grain for (nearly) all
    let jn = &s.report.joint_normals;
    assert_eq!(jn.joints, e.joints().len());
    assert_eq!(jn.angle_change_deg.iter().sum::<usize>(), jn.joints);
    assert_eq!(jn.alignment_crossed_edge.iter().sum::<usize>(), jn.joints);
    assert!(jn.fallbacks * 100 <= jn.joints, "{jn:?}");
    assert!(
        jn.changed > 0,
        "some contacts near junctions change normal: {jn:?}"
    );
    // each particle's mineral is its grain's mineral
    for i in 0..e.particles().len() {
        let g = s.grain_of[i] as usize;
        assert_eq!(gs.grains[g].mineral, e.particles().material[i] as usize);
    }
    // mineral fractions within 2 % of the targets... on a 12 x 24 mm specimen with
    // 2-3 mm grains (about 50 grains) one grain is 2 % of the area, so allow 0.05 here; the
    // 80 x 40 mm specimen is checked in the grains module at 0.02.
    for f in &s.report.mineral_fractions {
        assert!((f.achieved - f.target).abs() < 0.05, "{f:?}");
    }
}

#[test]
fn stiffness_readings_differ_as_defined() {
    let mut pa = params(rect(), true);
    let a = build(&pa).unwrap();
    pa.joint.reading = StiffnessReading::B;
    let b = build(&pa).unwrap();
    assert_eq!(a.engine.joints().len(), b.engine.joints().len());
    for (ja, jb) in a.engine.joints().iter().zip(b.engine.joints()) {
        // B adds the linear spring per bond area, so it is stiffer
        assert!(jb.kn_a > ja.kn_a && jb.ks_a > ja.ks_a);
        // reading A: sj_kn A = f_n Ebar/(R1+R2) * 2 Rmin
        let (r1, r2) = (
            a.engine.particles().r[ja.i as usize],
            a.engine.particles().r[ja.j as usize],
        );
        let m1 = &pa.minerals[a.engine.particles().material[ja.i as usize] as usize];
        let m2 = &pa.minerals[a.engine.particles().material[ja.j as usize] as usize];
        let ebar = 0.5 * (m1.bond.pb_emod + m2.bond.pb_emod);
        let want = 0.5 * ebar / (r1 + r2) * 2.0 * r1.min(r2);
        assert!((ja.kn_a - want).abs() < 1e-9 * want);
    }
}

#[test]
fn same_seed_same_specimen_and_save_load() {
    let p = params(SpecimenShape::Disk { diameter: 0.016 }, true);
    let a = build(&p).unwrap();
    let b = build(&p).unwrap();
    assert_eq!(a.engine.state_hash(), b.engine.state_hash());
    assert_eq!(a.engine.particles(), b.engine.particles());
    // disk: all centres inside the circle
    for x in &a.engine.particles().x {
        assert!(((x[0] - 0.008).powi(2) + (x[1] - 0.008).powi(2)).sqrt() <= 0.008 + 1e-12);
    }
    let mut q = p.clone();
    q.seed = 8;
    let c = build(&q).unwrap();
    assert_ne!(a.engine.state_hash(), c.engine.state_hash());
    let dir = std::env::temp_dir().join(format!("feldspar-spec-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("s.bin");
    a.save(&f).unwrap();
    let l = Specimen::load(&f).unwrap();
    assert_eq!(l.engine.state_hash(), a.engine.state_hash());
    assert_eq!(l.engine.bonds(), a.engine.bonds());
    // garbage is a clear error, not a panic
    std::fs::write(&f, [MAGIC.as_slice(), b"garbage"].concat()).unwrap();
    assert!(Specimen::load(&f).is_err());
    std::fs::write(&f, b"hello").unwrap();
    let msg = Specimen::load(&f).unwrap_err().to_string();
    assert!(msg.contains("not a Feldspar specimen"), "{msg}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn lattice_is_regular_and_fully_bonded() {
    let mut p = params(
        SpecimenShape::Lattice {
            width: 0.01,
            height: 0.01,
        },
        false,
    );
    p.minerals = vec![mineral("quartz", 1.0, 60e9)];
    let s = build(&p).unwrap();
    let n = s.engine.particles().len();
    // interior particles have 6 bonds: bonds ~ 3 n minus the boundary
    let bonds = s.engine.bonds().len();
    assert!(
        bonds as f64 > 2.6 * n as f64 && bonds <= 3 * n,
        "{bonds} bonds for {n}"
    );
    for b in s.engine.bonds() {
        let g = s.engine.gap(b.i as usize, b.j as usize);
        assert!(g.abs() < 1e-12, "gap {g}");
    }
}

#[test]
fn joints_between_minerals_bond_same_mineral_boundaries() {
    let grains = build(&params(rect(), true)).unwrap();
    let mut p = params(rect(), true);
    p.joint.between = JointsBetween::Minerals;
    let minerals = build(&p).unwrap();
    // the same packing and grains: only the contact models differ
    assert_eq!(grains.grain_of, minerals.grain_of);
    let (g, m) = (&grains.report, &minerals.report);
    assert!(g.joint_normals.same_mineral_boundaries > 0);
    assert_eq!(
        g.joint_normals.same_mineral_boundaries,
        m.joint_normals.same_mineral_boundaries
    );
    assert_eq!(
        m.contacts.smooth_joint,
        g.contacts.smooth_joint - g.joint_normals.same_mineral_boundaries
    );
    assert_eq!(
        m.contacts.parallel_bond,
        g.contacts.parallel_bond + g.joint_normals.same_mineral_boundaries
    );
    let e = &minerals.engine;
    for j in e.joints() {
        assert_ne!(
            e.particles().material[j.i as usize],
            e.particles().material[j.j as usize]
        );
    }
    // every same-mineral boundary contact became a bond
    let across = e
        .bonds()
        .iter()
        .filter(|b| minerals.grain_of[b.i as usize] != minerals.grain_of[b.j as usize])
        .count();
    assert_eq!(across, g.joint_normals.same_mineral_boundaries);
}
