//! Invariance checks: the order of the two ends of a contact, the frame of reference, and
//! rigid-body motions of a bonded assembly.

mod common;

use common::*;
use feldspar_core::*;

const R: f64 = 1e-3;
const DT: f64 = 1e-7;

/// Which model the two-body swap test installs.
#[derive(Clone, Copy, Debug)]
enum Model {
    Linear,
    Bond,
    Joint,
}

/// Two fixed disks A (R) and B (1.4 R), slightly overlapping along a 20 degree centre line,
/// both translating and spinning; created in the order (A, B) or (B, A). Returns the engine
/// and the index of A.
fn swap_pair(model: Model, swapped: bool) -> (Engine, usize) {
    let mut e = Engine::new(kinematic_settings(DT));
    let m = e.add_material(material(1e9, 2.5, 0.3));
    let (ra, rb) = (R, 1.4 * R);
    let a = 20f64.to_radians();
    let d = ra + rb - 2e-7;
    let xa = [0.0, 0.0];
    let xb = [d * a.cos(), d * a.sin()];
    let (ia, ib) = if swapped {
        let ib = e.add_particle(xb, rb, m);
        (e.add_particle(xa, ra, m), ib)
    } else {
        let ia = e.add_particle(xa, ra, m);
        (ia, e.add_particle(xb, rb, m))
    };
    e.motion_mut().fixity.copy_from_slice(&[FIXED, FIXED]);
    match model {
        Model::Linear => {}
        Model::Bond => {
            e.add_bond(ib, ia, &unbreakable_bond(2e9, 2.0, 0.9));
        }
        Model::Joint => {
            let jm = JointMaterial {
                sj_kn: 5e11,
                sj_ks: 2e11,
                sj_fric: 0.4,
                sj_da: 5.0,
                sj_ten: 0.0,
                sj_coh: 0.0,
                sj_fa: 0.0,
                sj_rmul: 1.0,
                bonded: false,
                kinematics: feldspar_core::JointKinematics::ContactPoint,
            };
            let dip = 70f64.to_radians();
            e.add_joint(ia, ib, [dip.sin(), dip.cos()], &jm, 0.0);
        }
    }
    e.prepare().unwrap();
    e.motion_mut().v[ia] = [2e-3, -1e-3];
    e.motion_mut().v[ib] = [-6e-3, -2e-3];
    e.motion_mut().w[ia] = 2.0;
    e.motion_mut().w[ib] = -3.0;
    (e, ia)
}

/// Swapping the creation order of the two particles (so end 1 and end 2 of the contact are
/// exchanged and the contact normal flips) must give the same force and moment on each
/// physical disk, for the linear model (with slip), the parallel bond (force, shear and
/// moment) and the smooth joint (normal flipped at installation). Tolerance 1e-10 of the
/// largest force (rounding of the flipped geometry accumulated over 300 incremental steps).
#[test]
fn swapping_contact_ends_mirrors_forces() {
    for model in [Model::Linear, Model::Bond, Model::Joint] {
        let (mut e1, a1) = swap_pair(model, false);
        let (mut e2, a2) = swap_pair(model, true);
        assert_ne!(a1, a2);
        let (b1, b2) = (1 - a1, 1 - a2);
        let mut fmax: f64 = 0.0;
        for _ in 0..300 {
            e1.step().unwrap();
            e2.step().unwrap();
            let (p1, p2) = (&e1.particles(), &e2.particles());
            fmax = fmax.max(norm(p1.force[a1]));
            let tol = 1e-10 * fmax.max(1e-3);
            for k in 0..2 {
                assert_close("force on A", p2.force[a2][k], p1.force[a1][k], 0.0, tol);
                assert_close("force on B", p2.force[b2][k], p1.force[b1][k], 0.0, tol);
            }
            assert_close("torque on A", p2.torque[a2], p1.torque[a1], 0.0, tol * R);
            assert_close("torque on B", p2.torque[b2], p1.torque[b1], 0.0, tol * R);
        }
        assert!(fmax > 10.0, "{model:?}: the contact was loaded ({fmax} N)");
    }
}

/// A small cluster (20 jittered disks) whose near pairs carry parallel bonds, with every
/// fifth pair a smooth joint (normal at 25 degrees, mapped with the frame) and every fifth
/// pair unbonded (a linear contact when it closes); random velocities, and the first and last
/// particles driven towards each other. `pos` maps positions into the frame, `rot` rotates
/// vectors (velocities, joint normals).
fn cluster(
    pos: &dyn Fn([f64; 2]) -> [f64; 2],
    rot: &dyn Fn([f64; 2]) -> [f64; 2],
    damping: f64,
) -> Engine {
    let mut e = Engine::new(Settings {
        damping,
        ..Default::default()
    });
    let m = e.add_material(material(1e9, 2.0, 0.4));
    for (x, r) in random_assembly(7, 5, 4, R, 0.1, 0.03) {
        e.add_particle(pos(x), r, m);
    }
    let bm = BondMaterial {
        pb_emod: 1e9,
        pb_kratio: 2.0,
        pb_ten: 5e6,
        pb_coh: 5e6,
        pb_fa: 20.0,
        pb_rmul: 1.0,
        pb_mcf: 1.0,
    };
    let jm = JointMaterial {
        sj_kn: 4e11,
        sj_ks: 1.5e11,
        sj_fric: 0.5,
        sj_da: 3.0,
        sj_ten: 1e6,
        sj_coh: 2e6,
        sj_fa: 25.0,
        sj_rmul: 1.0,
        bonded: true,
        kinematics: feldspar_core::JointKinematics::ContactPoint,
    };
    let nj = rot(rotate(25f64.to_radians(), [1.0, 0.0]));
    for (k, (i, j)) in near_pairs(&e, 0.2 * R).into_iter().enumerate() {
        match k % 5 {
            0 => {
                e.add_joint(i, j, nj, &jm, 0.0);
            }
            1 => {}
            _ => {
                e.add_bond(i, j, &bm);
            }
        }
    }
    random_velocities_mapped(&mut e, 11, 0.1, rot);
    let n = e.particles().len();
    let (x0, x1) = (e.particles().x[0], e.particles().x[n - 1]);
    let dir = [
        (x1[0] - x0[0]) / norm(sub(x1, x0)),
        (x1[1] - x0[1]) / norm(sub(x1, x0)),
    ];
    e.motion_mut().fixity[0] = FIXED;
    e.motion_mut().fixity[n - 1] = FIXED;
    e.motion_mut().v[0] = [0.3 * dir[0], 0.3 * dir[1]];
    e.motion_mut().v[n - 1] = [-0.3 * dir[0], -0.3 * dir[1]];
    e
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

/// Run a cluster in the reference frame and in the frame given by `pos` (positions) and `rot`
/// (vectors), and compare each particle's force (rotated), moment, and each bond's and joint's
/// scalar state, every 10 steps, to `rel` times the largest force so far.
fn compare_frames(
    pos: &dyn Fn([f64; 2]) -> [f64; 2],
    rot: &dyn Fn([f64; 2]) -> [f64; 2],
    damping: f64,
    steps: u64,
    rel: f64,
) {
    let mut a = cluster(&|x| x, &|v| v, damping);
    let mut b = cluster(pos, rot, damping);
    assert_eq!(a.bonds().len(), b.bonds().len());
    assert!(a.bonds().len() >= 20 && !a.joints().is_empty());
    let mut fmax: f64 = 0.0;
    for s in 0..steps {
        a.step().unwrap();
        b.step().unwrap();
        for f in &a.particles().force {
            fmax = fmax.max(norm(*f));
        }
        if s % 10 != 9 {
            continue;
        }
        let tol = rel * fmax;
        for i in 0..a.particles().len() {
            let fa = rot(a.particles().force[i]);
            let fb = b.particles().force[i];
            assert_close("rotated force x", fb[0], fa[0], 0.0, tol);
            assert_close("rotated force y", fb[1], fa[1], 0.0, tol);
            assert_close(
                "moment",
                b.particles().torque[i],
                a.particles().torque[i],
                0.0,
                tol * R,
            );
        }
        for (sa, sb) in a.bond_state().iter().zip(b.bond_state()) {
            assert_eq!(sa.status, sb.status);
            assert_close("bond F_n", sb.pb_fn, sa.pb_fn, 0.0, tol);
            assert_close("bond F_s", sb.pb_fs, sa.pb_fs, 0.0, tol);
            assert_close("bond M", sb.pb_m, sa.pb_m, 0.0, tol * R);
        }
        for (sa, sb) in a.joint_state().iter().zip(b.joint_state()) {
            assert_eq!(sa.status, sb.status);
            assert_close("joint F_n", sb.fn_, sa.fn_, 0.0, tol);
            assert_close("joint F_s", sb.fs, sa.fs, 0.0, tol);
        }
    }
    let ea = a.take_events();
    let eb = b.take_events();
    assert_eq!(ea.len(), eb.len(), "same failures in both frames");
    for (x, y) in ea.iter().zip(&eb) {
        assert_eq!(
            (x.i, x.j, x.mode, x.model, x.step),
            (y.i, y.j, y.mode, y.model, y.step)
        );
    }
    assert!(fmax > 10.0, "the cluster was loaded ({fmax} N)");
    assert!(
        !ea.is_empty(),
        "some bonds failed, so failure is covered too"
    );
}

/// Frame invariance with a general rotation (37 degrees) and a translation of 3 cm (30 disk
/// radii): an undamped cluster with random velocities, two driven particles and some bond
/// failures gives rotated forces, equal moments, equal bond/joint scalar states and the same
/// failures. Local damping is off here because PFC's local damping, -alpha |F_i| sign(v_i)
/// per Cartesian component, is not objective. Tolerance 1e-9 of the largest force: the
/// rotated and translated positions differ by rounding (~1e-18 m), which the stiff absolute
/// linear law (k_n ~ 1e9 N/m) turns into ~1e-9 N; the measured difference stays near 1e-11
/// of the forces over 600 steps.
#[test]
fn translated_and_rotated_frame_gives_rotated_forces() {
    let a = 37f64.to_radians();
    compare_frames(
        &|x| {
            let y = rotate(a, x);
            [y[0] + 0.03, y[1] - 0.02]
        },
        &|v| rotate(a, v),
        0.0,
        600,
        1e-9,
    );
}

/// A quarter turn, (x, y) -> (-y, x), is exact in floating point and maps the axes onto each
/// other, so even local damping (per component) is invariant: with damping 0.7 the results
/// agree to rounding (1e-12 of the largest force).
#[test]
fn quarter_turn_is_invariant_with_local_damping() {
    let q = |v: [f64; 2]| [-v[1], v[0]];
    compare_frames(&q, &q, 0.7, 600, 1e-12);
}

/// A bonded cluster with every touching or overlapping pair bonded (the linear parts start
/// unloaded through their reference gap) and all contact forces zero at the start.
fn free_cluster() -> Engine {
    let mut e = Engine::new(kinematic_settings(DT));
    let m = e.add_material(material(1e9, 2.0, 0.4));
    for (x, r) in random_assembly(3, 5, 4, R, 0.2, 0.02) {
        e.add_particle(x, r, m);
    }
    let pairs = near_pairs(&e, 0.2 * R);
    let bm = unbreakable_bond(1e9, 2.0, 1.0);
    let jm = unbreakable_joint(4e11, 1.5e11);
    for (k, &(i, j)) in pairs.iter().enumerate() {
        if k % 7 == 3 {
            e.add_joint(i, j, [0.6, 0.8], &jm, 0.0);
        } else {
            e.add_bond(i, j, &bm);
        }
    }
    assert!(e.bonds().len() > 25);
    assert!(
        e.bonds().iter().any(|b| b.rgap < 0.0),
        "some bonded pairs overlap"
    );
    e.motion_mut().fixity.fill(FIXED);
    e.prepare().unwrap();
    e
}

/// Largest contact force (N) over all contacts.
fn max_slot_force(e: &Engine) -> f64 {
    e.slots().iter().map(|s| norm(s.f())).fold(0.0, f64::max)
}

/// Centre of the particles.
fn centroid(e: &Engine) -> [f64; 2] {
    let n = e.particles().len() as f64;
    let mut c = [0.0; 2];
    for x in &e.particles().x {
        c[0] += x[0] / n;
        c[1] += x[1] / n;
    }
    c
}

/// Reference "strain case": the same cluster compressed affinely by `strain` in `steps` steps.
/// Returns the largest contact force.
fn strain_case(strain: f64, steps: u64) -> f64 {
    let mut e = free_cluster();
    let c = centroid(&e);
    let rate = strain / (steps as f64 * DT);
    for i in 0..e.particles().len() {
        let x = e.particles().x[i];
        e.motion_mut().v[i] = [-rate * (x[0] - c[0]), -rate * (x[1] - c[1])];
    }
    e.cycle(steps).unwrap();
    max_slot_force(&e)
}

/// A rigid-body translation leaves every contact force at zero: the relative contact-point
/// velocity is exactly zero, so only the rounding of the translated positions enters the
/// absolute linear law. The cluster moves 60 micrometres (several neighbour searches);
/// bound: 1e-9 of the largest force of a 1e-3 compressive strain of the same cluster.
#[test]
fn rigid_translation_leaves_forces_zero() {
    let f_strain = strain_case(1e-3, 2000);
    assert!(f_strain > 100.0);
    let mut e = free_cluster();
    assert_eq!(max_slot_force(&e), 0.0);
    e.motion_mut().v.fill([0.3, -0.2]);
    for _ in 0..20 {
        e.cycle(100).unwrap();
        let f = max_slot_force(&e);
        assert!(f <= 1e-9 * f_strain, "translation made a force of {f} N");
        for s in e.slots() {
            assert!(s.t1().abs() <= 1e-9 * f_strain * R && s.t2().abs() <= 1e-9 * f_strain * R);
        }
    }
    assert!(
        e.rebuilds() >= 3,
        "neighbour searches happened during the motion"
    );
}

/// Drive the cluster through an exact rigid rotation by `total` radians in `steps` steps (each
/// step the velocities are the chords of the rotation by theta = total/steps about the centroid,
/// and the spins theta/dt). Returns the engine.
fn rotate_rigidly(total: f64, steps: u64) -> Engine {
    let mut e = free_cluster();
    let c = centroid(&e);
    let th = total / steps as f64;
    for _ in 0..steps {
        for i in 0..e.particles().len() {
            let x = e.particles().x[i];
            let y = rotate(th, [x[0] - c[0], x[1] - c[1]]);
            e.motion_mut().v[i] = [(c[0] + y[0] - x[0]) / DT, (c[1] + y[1] - x[1]) / DT];
            e.motion_mut().w[i] = th / DT;
        }
        e.step().unwrap();
    }
    e
}

/// A rigid-body rotation leaves the contact forces (nearly) zero. Spins make the relative
/// rotation exactly zero (no bond moment) and the absolute linear law is exact, but the
/// incremental bond update is objective only to first order: per step of rotation theta, the
/// relative contact-point displacement (chord of the rotation minus the spin term, evaluated on
/// the end-of-step geometry) projected on the end-of-step normal is d (1 - cos theta), an
/// opening of d theta^2 / 2, and on the tangent d (sin theta - theta) ~ -d theta^3 / 6. Over a
/// total rotation T = N theta the bond normal force therefore drifts to the tension
/// -k_bar_n A d T theta / 2 and the bond shear to about k_bar_s A d T theta^2 / 6.
///
/// Asserted, for T = 0.05 rad: (1) every bond's normal force equals -k_bar_n A d T theta / 2
/// within 2% (the closed form of the second-order error), its shear force is below
/// k_bar_s A d T theta^2 and its moment is zero; (2) the largest contact force is below theta
/// times that of a compressive strain of the same magnitude T (same displacements); (3) halving
/// theta halves it (first-order convergence to exact objectivity, ratio 0.5 within 1%).
#[test]
fn rigid_rotation_leaves_forces_near_zero() {
    let total = 0.05;
    let f_strain = strain_case(total, 2000);
    let mut fmax = Vec::new();
    for steps in [2000u64, 4000] {
        let e = rotate_rigidly(total, steps);
        let th = total / steps as f64;
        let p = &e.particles();
        for (k, (b, s)) in e.bonds().iter().zip(e.bond_state()).enumerate() {
            let d = norm(sub(p.x[b.j as usize], p.x[b.i as usize]));
            let b = e.bond_coeffs(k);
            let want = -b.kbn_a * d * total * th / 2.0;
            assert_close("second-order bond F_n", s.pb_fn, want, 0.02, 0.0);
            assert!(
                s.pb_fs.abs() <= b.kbs_a * d * total * th * th,
                "F_s {}",
                s.pb_fs
            );
            assert_eq!(s.pb_m, 0.0);
        }
        let f = max_slot_force(&e);
        assert!(
            f > 0.0 && f < th * f_strain,
            "rotation: {f} N vs strain case {f_strain} N"
        );
        fmax.push(f);
    }
    assert_close(
        "halving theta halves the error",
        fmax[1] / fmax[0],
        0.5,
        0.01,
        0.0,
    );
}
