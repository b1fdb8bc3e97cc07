//! One grain boundary on its own: a bicrystal, two grains of one mineral on a triangular
//! lattice of equal disks, split by one straight boundary inclined at 0, 30, 60 and 90 degrees
//! to the lattice rows, pulled across the boundary and sheared along it under a normal stress.
//!
//! The grains are rigid: every disk's motion is prescribed (grain 0 at rest, grain 1 in
//! translation), which stands for intragrain bonds that neither break nor deform. The boundary
//! then responds exactly as the sum of the smooth joints that cross it
//! (docs/reference/contact-models.md, smooth joint), each with area A = 2 R t (R = sj_rmul
//! min(R_1, R_2), t = 1) and, for equal disks of radius R, the per-joint stiffness
//!
//! * reading A: k_n A = f_n k_bar_n 2R = f_n E_bar* (k_bar_n = E_bar* / 2R),
//! * reading B: k_n A = f_n (E_bar* + E*) (the linear spring k_n = E* for equal disks),
//!
//! and k_s A the same with kappa* and kappa_bar*. So with N joints on a boundary of length L:
//!
//! * normal stiffness per unit length N k_n A / L,
//! * tensile strength N sj_ten A (all joints open together),
//! * shear strength N (sj_coh + sigma tan sj_fa) A at the joint normal stress sigma, then the
//!   residual friction N sj_fric sigma A.
//!
//! The test compares what the engine's forces on grain 1 show with these sums, for both
//! stiffness readings and both joint kinematics (equal here: the disks do not rotate). It fails
//! if a joint takes a normal other than the boundary's, if the joint frame's decomposition of a
//! contact inclined to the joint is wrong, or if an area, a stiffness reading or a strength
//! criterion is.

use feldspar_core::particles::{FIX_ROTATION, FIX_TRANSLATION};
use feldspar_core::{BondMaterial, BondStatus, JointKinematics, LinearMaterial, Settings};
use feldspar_specimen::grains::{Domain, Grain, GrainStructure};
use feldspar_specimen::specimen::*;

const L: f64 = 0.01; // square side (m)
const R: f64 = 0.25e-3; // disk radius (m)
const PB_EMOD: f64 = 40e9;
const PB_KRATIO: f64 = 2.0;
const EMOD: f64 = 30e9;
const KRATIO: f64 = 1.5;
const F_N: f64 = 0.5;
const F_S: f64 = 0.8;
const SJ_TEN: f64 = 10e6;
const SJ_COH: f64 = 60e6;
const SJ_FA: f64 = 40.0;
const SJ_FRIC: f64 = 0.8;

/// The two halves of the square [0, L]^2 on either side of the line through its centre with
/// unit normal `n`, as grains 0 (n . (p - c) < 0) and 1; the cut edge names the other grain.
fn halves(n: [f64; 2]) -> GrainStructure {
    let c = [0.5 * L, 0.5 * L];
    let square = [[0.0, 0.0], [L, 0.0], [L, L], [0.0, L]];
    let side = |p: [f64; 2]| n[0] * (p[0] - c[0]) + n[1] * (p[1] - c[1]);
    let half = |sign: f64, id: usize, other: usize| {
        let (mut poly, mut nb) = (Vec::new(), Vec::new());
        for k in 0..4 {
            let (p, q) = (square[k], square[(k + 1) % 4]);
            let (sp, sq) = (sign * side(p), sign * side(q));
            if sp <= 0.0 {
                poly.push(p);
                nb.push(None);
            }
            if (sp < 0.0 && sq > 0.0) || (sp > 0.0 && sq < 0.0) {
                let t = sp / (sp - sq);
                poly.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
                // the edge from a point leaving the half runs along the cut
                nb.push(if sp < 0.0 { Some(other) } else { None });
            }
        }
        let m = poly.len();
        let area = 0.5
            * (0..m)
                .map(|k| {
                    let (a, b) = (poly[k], poly[(k + 1) % m]);
                    a[0] * b[1] - b[0] * a[1]
                })
                .sum::<f64>();
        Grain {
            id,
            site: [c[0] - sign * 0.25 * L * n[0], c[1] - sign * 0.25 * L * n[1]],
            disk_radius: 0.0,
            polygon: poly,
            area,
            mineral: 0,
            edge_neighbors: nb,
        }
    };
    let domain = Domain::Rectangle {
        xmin: 0.0,
        ymin: 0.0,
        xmax: L,
        ymax: L,
    };
    GrainStructure::from_grains(vec![half(1.0, 0, 1), half(-1.0, 1, 0)], domain).unwrap()
}

fn params(reading: StiffnessReading, kinematics: JointKinematics) -> SpecimenParams {
    SpecimenParams {
        shape: SpecimenShape::Lattice {
            width: L,
            height: L,
        },
        rmin: R,
        rmax_ratio: 1.0,
        radii: feldspar_specimen::genesis::RadiusDistribution::Uniform,
        installation_stress: 0.0,
        cloud_porosity: 0.08,
        minerals: vec![MineralSpec {
            name: "quartz".into(),
            linear: LinearMaterial {
                emod: EMOD,
                kratio: KRATIO,
                fric: 0.5,
                density: 2650.0,
            },
            bond: BondMaterial {
                pb_emod: PB_EMOD,
                pb_kratio: PB_KRATIO,
                pb_ten: f64::INFINITY,
                pb_coh: f64::INFINITY,
                pb_fa: 0.0,
                pb_rmul: 1.0,
                pb_mcf: 1.0,
            },
            fraction: 1.0,
            grain_diameters: None,
        }],
        joint: JointSpec {
            sj_kn_factor: F_N,
            sj_ks_factor: F_S,
            reading,
            kinematics,
            normal: JointNormal::CrossedEdge,
            between: JointsBetween::Grains,
            sj_ten: SJ_TEN,
            sj_coh: SJ_COH,
            sj_fa: SJ_FA,
            sj_fric: SJ_FRIC,
            sj_da: 0.0,
            sj_rmul: 1.0,
        },
        grains: None,
        installation_gap: 0.0,
        eliminate_floaters: false,
        packing_relaxation: feldspar_specimen::genesis::PackingRelaxation::Fire,
        seed: 1,
        settings: Settings {
            skin: 0.1 * R,
            ..Default::default()
        },
    }
}

/// Per-joint (k_n A, k_s A) of the closed form (module docs).
fn joint_stiffness(reading: StiffnessReading) -> (f64, f64) {
    match reading {
        StiffnessReading::A => (F_N * PB_EMOD, F_S * PB_EMOD / PB_KRATIO),
        StiffnessReading::B => (
            F_N * (PB_EMOD + EMOD),
            F_S * (PB_EMOD / PB_KRATIO + EMOD / KRATIO),
        ),
    }
}

/// A bicrystal specimen whose disks all move as prescribed, with the boundary normal and the
/// number of joints on it.
struct Bicrystal {
    s: Specimen,
    n: [f64; 2],
    joints: usize,
    dt: f64,
}

impl Bicrystal {
    fn new(boundary_deg: f64, reading: StiffnessReading, kinematics: JointKinematics) -> Self {
        // the boundary runs at boundary_deg to the rows; its normal is 90 deg further
        let a = (boundary_deg + 90.0).to_radians();
        let n = [a.cos(), a.sin()];
        let mut s = build_with_grains(&params(reading, kinematics), halves(n)).unwrap();
        let e = &mut s.engine;
        // every joint crosses the one boundary and takes its normal
        for j in e.joints() {
            assert!((j.nj[0] * n[0] + j.nj[1] * n[1]).abs() > 1.0 - 1e-12);
            assert!((j.radius - R).abs() < 1e-12 * R);
        }
        let joints = e.joints().len();
        assert!(joints >= 15, "{joints} joints on the boundary");
        for i in 0..e.particles().len() {
            e.motion_mut().fixity[i] = FIX_TRANSLATION | FIX_ROTATION;
            e.motion_mut().v[i] = [0.0; 2];
            e.motion_mut().w[i] = 0.0;
        }
        let dt = 1e-8;
        e.set_settings(feldspar_core::Settings {
            fixed_dt: Some(dt),
            ..*e.settings()
        });
        e.invalidate();
        Bicrystal { s, n, joints, dt }
    }

    /// Moves grain 1 at velocity `v` for `steps` steps; returns, after each, grain 1's
    /// displacement along the boundary normal and tangent and the force the boundary puts on
    /// grain 1 along them.
    fn drive(&mut self, v: [f64; 2], steps: usize) -> Vec<([f64; 2], [f64; 2])> {
        let (n, t) = (self.n, [-self.n[1], self.n[0]]);
        let e = &mut self.s.engine;
        let grain1: Vec<usize> = (0..e.particles().len())
            .filter(|&i| self.s.grain_of[i] == 1)
            .collect();
        let x0 = e.particles().x[grain1[0]];
        for &i in &grain1 {
            e.motion_mut().v[i] = v;
        }
        let mut out = Vec::with_capacity(steps);
        for _ in 0..steps {
            e.step().unwrap();
            let mut f = [0.0; 2];
            for &i in &grain1 {
                f[0] += e.particles().force[i][0];
                f[1] += e.particles().force[i][1];
            }
            let x = e.particles().x[grain1[0]];
            let d = [x[0] - x0[0], x[1] - x0[1]];
            let dot = |a: [f64; 2], b: [f64; 2]| a[0] * b[0] + a[1] * b[1];
            out.push(([dot(d, n), dot(d, t)], [dot(f, n), dot(f, t)]));
        }
        for &i in &grain1 {
            e.motion_mut().v[i] = [0.0; 2];
        }
        out
    }

    fn boundary_length(&self) -> f64 {
        let gs = self.s.grains.as_ref().unwrap();
        gs.boundary_edges()
            .iter()
            .map(|(_, _, p, q)| ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt())
            .sum()
    }
}

const ANGLES: [f64; 4] = [0.0, 30.0, 60.0, 90.0];
const READINGS: [StiffnessReading; 2] = [StiffnessReading::A, StiffnessReading::B];
const KINEMATICS: [JointKinematics; 2] = [JointKinematics::ContactPoint, JointKinematics::Centres];

#[test]
fn pulled_across_the_boundary_its_stiffness_and_tensile_strength_are_its_joints() {
    for angle in ANGLES {
        for reading in READINGS {
            for kin in KINEMATICS {
                let mut b = Bicrystal::new(angle, reading, kin);
                let (kn_a, _) = joint_stiffness(reading);
                let n_j = b.joints as f64;
                let area = 2.0 * R;
                // opening speed: the joints break after about 400 steps
                let delta_c = SJ_TEN * area / kn_a;
                let v = delta_c / (400.0 * b.dt);
                let curve = b.drive([v * b.n[0], v * b.n[1]], 600);
                let mut peak: f64 = 0.0;
                for &(d, f) in &curve {
                    // the boundary pulls grain 1 back (force along -n)
                    let pull = -f[0];
                    peak = peak.max(pull);
                    if d[0] < 0.999 * delta_c {
                        let expected = n_j * kn_a * d[0];
                        assert!(
                            (pull - expected).abs() <= 1e-9 * expected.abs() + 1e-6,
                            "{angle} deg {reading:?} {kin:?}: pull {pull} at {} against {expected}",
                            d[0]
                        );
                        assert!(f[1].abs() <= 1e-9 * expected.abs() + 1e-6, "no shear");
                    }
                    if d[0] > 1.001 * delta_c {
                        // open: nothing but round-off of the zeroed joints' moments
                        let strength = n_j * SJ_TEN * area;
                        assert!(
                            pull.abs() < 1e-12 * strength,
                            "{angle} deg: {pull} when open"
                        );
                    }
                }
                // the peak is the tensile strength, to one step's opening
                let strength = n_j * SJ_TEN * area;
                assert!(
                    peak <= strength * (1.0 + 1e-9) && peak >= strength * (1.0 - 0.005),
                    "{angle} deg {reading:?}: peak {peak} against {strength}"
                );
                let st = &b.s.engine.joint_state();
                assert!(st.iter().all(|s| s.status == BondStatus::BrokenTension));
                let per_length = n_j * kn_a / b.boundary_length();
                eprintln!(
                    "{angle:>4} deg {reading:?} {kin:?}: {} joints on {:.3} mm, normal \
                     stiffness {per_length:.4e} N/m per m, tensile strength {:.4e} N per m",
                    b.joints,
                    b.boundary_length() * 1e3,
                    strength / b.boundary_length()
                );
            }
        }
    }
}

#[test]
fn sheared_along_the_boundary_under_a_normal_stress_it_follows_coulomb() {
    let tan_fa = SJ_FA.to_radians().tan();
    for angle in ANGLES {
        for reading in READINGS {
            for kin in KINEMATICS {
                let mut b = Bicrystal::new(angle, reading, kin);
                let (kn_a, ks_a) = joint_stiffness(reading);
                let n_j = b.joints as f64;
                let area = 2.0 * R;
                // close the boundary to a joint normal stress of 20 MPa in 100 steps
                let sigma = 20e6;
                let delta_n = sigma * area / kn_a;
                let vn = delta_n / (100.0 * b.dt);
                b.drive([-vn * b.n[0], -vn * b.n[1]], 100);
                let st = &b.s.engine.joint_state();
                let fn_sum: f64 = st.iter().map(|s| s.fn_).sum();
                assert!((fn_sum / (n_j * sigma * area) - 1.0).abs() < 1e-9);
                // then shear along the boundary: the bonds break in shear at
                // |F_s| = (c + sigma tan phi) A, then slide at mu F_n
                let tau_c = SJ_COH + sigma * tan_fa;
                let delta_s = tau_c * area / ks_a;
                let vs = delta_s / (400.0 * b.dt);
                let t = [-b.n[1], b.n[0]];
                let curve = b.drive([vs * t[0], vs * t[1]], 600);
                let mut peak: f64 = 0.0;
                for &(d, f) in &curve {
                    let resist = -f[1];
                    peak = peak.max(resist);
                    // the normal force stays the closure's (no dilation)
                    assert!((-f[0] / (n_j * sigma * area) + 1.0).abs() < 1e-9, "{f:?}");
                    if d[1] < 0.999 * delta_s {
                        let expected = n_j * ks_a * d[1];
                        assert!(
                            (resist - expected).abs() <= 1e-9 * expected + 1e-6,
                            "{angle} deg {reading:?} {kin:?}: {resist} against {expected}"
                        );
                    }
                    if d[1] > 1.001 * delta_s {
                        let residual = n_j * SJ_FRIC * sigma * area;
                        assert!(
                            (resist / residual - 1.0).abs() < 1e-9,
                            "{angle} deg: residual {resist} against {residual}"
                        );
                    }
                }
                let strength = n_j * tau_c * area;
                assert!(
                    peak <= strength * (1.0 + 1e-9) && peak >= strength * (1.0 - 0.005),
                    "{angle} deg {reading:?}: shear peak {peak} against {strength}"
                );
                let st = &b.s.engine.joint_state();
                assert!(st.iter().all(|s| s.status == BondStatus::BrokenShear));
            }
        }
    }
}
