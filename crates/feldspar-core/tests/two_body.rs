//! Two-body verification of every contact model against closed-form values.
//!
//! All tests drive the bodies kinematically: both disks are fixed (fixity 3) and given
//! velocities and spins, with a fixed time step and no damping, so that every relative
//! displacement increment is exactly v dt (or the contact-point velocity times dt) per step.
//! Forces are compared with the closed-form force-displacement laws of
//! docs/reference/contact-models.md
//! (linear model, parallel bond, smooth joint) to a relative tolerance of 1e-12 to 1e-9
//! (floating-point rounding of the
//! incremental sums only), failures with the exact step at which the stated strength is
//! reached.

mod common;

use common::*;
use feldspar_core::*;

const R1: f64 = 1.0e-3;
const R2: f64 = 1.5e-3;
const DT: f64 = 1e-7;
const EMOD: f64 = 1e9;
const KRATIO: f64 = 2.5;
const FRIC: f64 = 0.5;

/// Two fixed disks of radii `r1` (at the origin) and `r2` on the +x axis with gap `gap`.
fn pair(r1: f64, r2: f64, gap: f64, fric: f64) -> Engine {
    let mut e = Engine::new(kinematic_settings(DT));
    let m = e.add_material(material(EMOD, KRATIO, fric));
    e.add_particle([0.0, 0.0], r1, m);
    e.add_particle([r1 + r2 + gap, 0.0], r2, m);
    e.motion_mut().fixity.copy_from_slice(&[FIXED, FIXED]);
    e
}

/// Linear stiffness by the deformability method (2D, t = 1): k_n = 2 min(R) E*/(R1 + R2).
fn kn_linear(r1: f64, r2: f64) -> f64 {
    2.0 * r1.min(r2) * EMOD / (r1 + r2)
}

/// Bond constants of docs/reference/contact-models.md, linear parallel bond: (k_bar_n A, k_bar_s A,
/// k_bar_n I, R_bar, A, I).
fn bond_consts(r1: f64, r2: f64, m: &BondMaterial) -> (f64, f64, f64, f64, f64, f64) {
    let rbar = m.pb_rmul * r1.min(r2);
    let a = 2.0 * rbar;
    let i = 2.0 / 3.0 * rbar.powi(3);
    let kbar_n = m.pb_emod / (r1 + r2);
    let kbar_s = kbar_n / m.pb_kratio;
    (kbar_n * a, kbar_s * a, kbar_n * i, rbar, a, i)
}

fn bond_material(mcf: f64) -> BondMaterial {
    BondMaterial {
        pb_emod: 2e9,
        pb_kratio: 2.0,
        pb_ten: 1e30,
        pb_coh: 1e30,
        pb_fa: 0.0,
        pb_rmul: 0.8,
        pb_mcf: mcf,
    }
}

/// Two fixed touching disks whose centre line is at 30 degrees, joined by a smooth joint of
/// material `jm` with joint normal `normal`.
fn oblique_pair(normal: [f64; 2], jm: &JointMaterial) -> Engine {
    let mut e = Engine::new(kinematic_settings(DT));
    let m = e.add_material(material(EMOD, KRATIO, FRIC));
    let d = R1 + R2;
    let a = 30f64.to_radians();
    e.add_particle([0.0, 0.0], R1, m);
    e.add_particle([d * a.cos(), d * a.sin()], R2, m);
    e.motion_mut().fixity.copy_from_slice(&[FIXED, FIXED]);
    e.add_joint(0, 1, normal, jm, 0.0);
    e.prepare().unwrap();
    e
}

fn joint_material() -> JointMaterial {
    JointMaterial {
        sj_kn: 5e11,
        sj_ks: 2e11,
        sj_fric: 0.4,
        sj_da: 0.0,
        sj_ten: 1e30,
        sj_coh: 1e30,
        sj_fa: 0.0,
        sj_rmul: 0.9,
        bonded: true,
        kinematics: feldspar_core::JointKinematics::ContactPoint,
    }
}

/// Check that `ev` is exactly one failure of the contact (0, 1) with the given mode and model,
/// at the current contact point, with crack normal `normal` and the released energy `energy`.
#[track_caller]
fn check_break(
    e: &Engine,
    ev: &[BondBreak],
    mode: FailureMode,
    model: BondModel,
    normal: [f64; 2],
    energy: f64,
) {
    assert_eq!(ev.len(), 1, "exactly one bond_break event: {ev:?}");
    let b = &ev[0];
    assert_eq!((b.i, b.j), (0, 1));
    assert_eq!(b.mode, mode);
    assert_eq!(b.model, model);
    assert_eq!(b.step, e.steps());
    let p = &e.particles();
    let (xc, _) = contact_point(p.x[0], p.r[0], p.x[1], p.r[1]);
    for k in 0..2 {
        assert_close("event position", b.position[k], xc[k], 1e-12, 1e-15);
        assert_close("event normal", b.normal[k], normal[k], 1e-12, 1e-12);
    }
    assert_close("event energy", b.energy, energy, 1e-9, 0.0);
}

// ------------------------------------------------------------------------------------------
// Linear model
// ------------------------------------------------------------------------------------------

/// Linear normal law (docs/reference/contact-models.md, linear model): F_n = k_n (g_r - g_c) with
/// k_n = 2 min(R) E*/(R1 + R2) (unequal radii, so min(R) matters), zero force while the
/// gap is open (approach from a gap, then separation: no tension). Tolerance 1e-12 relative.
#[test]
fn linear_normal_stiffness_and_no_tension() {
    let step = 1e-9; // v dt
    let v = step / DT;
    let g0 = 3.5 * step;
    let mut e = pair(R1, R2, g0, FRIC);
    e.prepare().unwrap();
    assert_eq!(e.linear().len(), 1, "one linear candidate within the skin");
    let kn = kn_linear(R1, R2);
    assert_close("k_n", e.linear()[0].kn, kn, 1e-14, 0.0);
    assert_close("k_s", e.linear()[0].ks, kn / KRATIO, 1e-14, 0.0);
    e.motion_mut().v[1] = [-v, 0.0];
    let mut touched = 0;
    for n in 1..=200u32 {
        e.step().unwrap();
        let p = &e.particles();
        let ov = R1 + R2 - (p.x[1][0] - p.x[0][0]);
        assert_close("overlap", ov, n as f64 * step - g0, 1e-6, 1e-20);
        let f = p.force[1];
        if ov < 0.0 {
            assert_eq!(f, [0.0, 0.0], "no force across an open gap (step {n})");
        } else {
            touched += 1;
            assert_close("F_n on end 2", f[0], kn * ov, 1e-12, 1e-12 * kn * step);
        }
        assert_eq!(f[1], 0.0);
        assert_eq!(p.force[0][0], -f[0], "action = reaction");
        assert!(p.torque[0].abs() < 1e-15 && p.torque[1].abs() < 1e-15);
    }
    assert_eq!(touched, 197);
    // separate: the force follows k_n * overlap down to zero and stays zero (no tension)
    e.motion_mut().v[1] = [v, 0.0];
    let mut open = 0;
    for _ in 0..400 {
        e.step().unwrap();
        let p = &e.particles();
        let ov = R1 + R2 - (p.x[1][0] - p.x[0][0]);
        let f = p.force[1][0];
        if ov < 0.0 {
            open += 1;
            assert_eq!(f, 0.0, "linear contact carries no tension");
        } else {
            assert_close("F_n unloading", f, kn * ov, 1e-12, 1e-12 * kn * step);
        }
    }
    assert!(open > 150);
    assert_eq!(e.linear()[0].fn_, 0.0);
}

/// Linear shear stiffness and Coulomb slip. The disks overlap by delta_0 and co-rotate at the
/// same spin w, so the geometry is fixed and the contact points slide past each other by
/// exactly w d dt per step (d the centre distance): F_s grows by k_s w d dt per step with
/// k_s = k_n / kratio until it reaches mu F_n, then stays there; each sliding step dissipates
/// mu F_n w d dt (ledger). Lever-arm torques -(R_i + g/2) F_s on both disks. Tolerance 1e-12.
#[test]
fn linear_shear_stiffness_and_friction_slip() {
    let delta0 = 1e-7;
    let mut e = pair(R1, R2, -delta0, FRIC);
    e.prepare().unwrap();
    let kn = kn_linear(R1, R2);
    let ks = kn / KRATIO;
    let d = R1 + R2 - delta0;
    let fn0 = kn * delta0;
    assert_close("initial F_n", e.particles().force[1][0], fn0, 1e-9, 0.0);
    let w = 4.0;
    e.motion_mut().w.copy_from_slice(&[w, w]);
    let dfs = ks * w * d * DT;
    let n_slip = steps_to_reach(FRIC * fn0, dfs);
    let mut friction_before = e.ledger().friction;
    for n in 1..=n_slip + 50 {
        e.step().unwrap();
        let p = &e.particles();
        let want = (n as f64 * dfs).min(FRIC * fn0);
        let f = p.force[1];
        assert_close("F_n", f[0], fn0, 1e-9, 0.0);
        assert_close("F_s", f[1], want, 1e-10, 0.0);
        let g = d - (R1 + R2);
        assert_close(
            "torque 1",
            p.torque[0],
            -(R1 + 0.5 * g) * f[1],
            1e-12,
            1e-18,
        );
        assert_close(
            "torque 2",
            p.torque[1],
            -(R2 + 0.5 * g) * f[1],
            1e-12,
            1e-18,
        );
        let dissipated = e.ledger().friction - friction_before;
        friction_before = e.ledger().friction;
        if n < n_slip {
            assert_eq!(dissipated, 0.0, "no slip below mu F_n");
        } else if n > n_slip {
            assert_close(
                "slip dissipation",
                dissipated,
                FRIC * fn0 * w * d * DT,
                1e-9,
                0.0,
            );
        }
    }
    assert_eq!(
        e.linear()[0].fs,
        FRIC * e.linear()[0].fn_,
        "|F_s| = mu F_n while sliding"
    );
}

/// Activation correction (docs/reference/contact-models.md, linear model, item 1): on the step a
/// contact forms only the
/// part of the increment after touching makes shear: F_s = -c k_s dd_s with
/// c = overlap / |dd_n|. Disk 2 approaches obliquely (normal and tangential velocity).
#[test]
fn linear_activation_correction_on_first_touch() {
    let step = 1e-9;
    let g0 = 0.3 * step;
    let mut e = pair(R1, R2, g0, 10.0);
    e.prepare().unwrap();
    let (vn, vt) = (step / DT, 2.0 * step / DT);
    e.motion_mut().v[1] = [-vn, vt];
    e.step().unwrap();
    let p = &e.particles();
    let (_, n) = contact_point(p.x[0], R1, p.x[1], R2);
    let t = [-n[1], n[0]];
    let dist = norm(p.x[1]);
    let ov = R1 + R2 - dist;
    let ddn = -vn * DT * n[0] + vt * DT * n[1];
    let dds = -vn * DT * t[0] + vt * DT * t[1];
    let c = ov / -ddn;
    assert!(
        c > 0.6 && c < 0.8,
        "about 70% of the step after touching: {c}"
    );
    let kn = kn_linear(R1, R2);
    let ks = kn / KRATIO;
    assert_close("F_n", e.linear()[0].fn_, kn * ov, 1e-9, 0.0);
    assert_close("F_s", e.linear()[0].fs, -c * ks * dds, 1e-6, 0.0);
}

/// Regression: velocities that are set before the first step (here before the model is
/// prepared) must not be counted twice. The first step used to run the neighbour search and a
/// force pass with the incremental laws, then the step's own force pass, so a bond saw 2 v dt
/// after one step of v dt.
#[test]
fn velocities_set_before_the_first_step_are_counted_once() {
    let bm = unbreakable_bond(2e9, 2.0, 0.8);
    let mut e = pair(R1, R2, 0.0, FRIC);
    e.add_bond(0, 1, &bm);
    e.motion_mut().v[1] = [1e-2, 0.0];
    e.motion_mut().w[1] = 3.0;
    e.step().unwrap();
    let (kbn_a, _, kbn_i, ..) = bond_consts(R1, R2, &bm);
    assert_close(
        "F_bar_n",
        e.bond_state()[0].pb_fn,
        -kbn_a * 1e-2 * DT,
        1e-12,
        0.0,
    );
    assert_close(
        "M_bar",
        e.bond_state()[0].pb_m,
        -kbn_i * 3.0 * DT,
        1e-12,
        0.0,
    );
}

/// Regression: when a neighbour search inside a step sets a new automatic time step, the
/// contact increments of that step must still use the step's own dt (the one the positions
/// moved by), not the new one. Two small disks C, D approach so that their contact enters the
/// candidate list at a search and lowers the critical time step; meanwhile the bond A-B is
/// pulled, and its force must equal -k_bar_n A times the actual opening at every step.
#[test]
fn increments_use_the_step_dt_when_a_search_changes_it() {
    let mut e = Engine::new(Settings {
        damping: 0.0,
        ..Default::default()
    });
    let m = e.add_material(material(EMOD, KRATIO, FRIC));
    let r = 1e-3;
    let rs = 2e-4;
    e.add_particle([0.0, 0.0], r, m);
    e.add_particle([2.0 * r, 0.0], r, m);
    e.add_particle([0.01, 0.0], rs, m);
    e.add_particle([0.01 + 2.0 * rs + 3e-4, 0.0], rs, m);
    let bm = unbreakable_bond(1e9, 2.0, 1.0);
    e.add_bond(0, 1, &bm);
    e.motion_mut().fixity.fill(FIXED);
    e.prepare().unwrap();
    let kbn_a = e.bond_coeffs(0).kbn_a;
    let xb0 = e.particles().x[1][0];
    e.motion_mut().v[1] = [0.01, 0.0];
    e.motion_mut().v[2] = [1.0, 0.0];
    let dt0 = e.dt();
    let mut changed = 0;
    for _ in 0..400 {
        let dt = e.dt();
        e.step().unwrap();
        if e.dt() != dt {
            changed += 1;
        }
        if e.gap(2, 3) < 2e-5 {
            e.motion_mut().v[2] = [0.0, 0.0];
        }
        let opening = e.particles().x[1][0] - xb0;
        assert_close(
            "F_bar_n",
            e.bond_state()[0].pb_fn,
            -kbn_a * opening,
            1e-9,
            0.0,
        );
    }
    assert!(
        changed >= 1 && e.dt() < 0.9 * dt0,
        "the search changed dt ({dt0:e} -> {:e})",
        e.dt()
    );
}

// ------------------------------------------------------------------------------------------
// Parallel bond
// ------------------------------------------------------------------------------------------

/// Parallel-bond geometry and stiffness (docs/reference/contact-models.md, linear parallel bond):
/// R_bar = lambda min(R),
/// A = 2 R_bar, I = (2/3) R_bar^3, k_bar_n = E_bar/(R1 + R2), k_bar_s = k_bar_n/kappa_bar.
/// Normal response: pushed together the contact has stiffness k_n + k_bar_n A, pulled apart
/// only the bond resists (F = -k_bar_n A dx, the linear part carries no tension).
/// Tolerance 1e-9 relative (incremental bond sum against the absolute expectation).
#[test]
fn pbond_normal_stiffness_compression_and_tension() {
    let bm = bond_material(1.0);
    let mut e = pair(R1, R2, 0.0, FRIC);
    e.add_bond(0, 1, &bm);
    e.prepare().unwrap();
    let (kbn_a, kbs_a, kbn_i, rbar, ..) = bond_consts(R1, R2, &bm);
    let b = e.bond_coeffs(0);
    assert_close("k_bar_n A", b.kbn_a, kbn_a, 1e-14, 0.0);
    assert_close("k_bar_s A", b.kbs_a, kbs_a, 1e-14, 0.0);
    assert_close("k_bar_n I", b.kbn_i, kbn_i, 1e-14, 0.0);
    assert_close("R_bar", b.rbar, rbar, 1e-15, 0.0);
    let kn = kn_linear(R1, R2);
    assert_close("linear k_n of the bonded contact", b.kn, kn, 1e-14, 0.0);
    let x20 = e.particles().x[1][0];
    let step = 1e-9;
    let mut saw_tension = 0;
    for (v, steps) in [(-step / DT, 100), (step / DT, 300)] {
        e.motion_mut().v[1] = [v, 0.0];
        for _ in 0..steps {
            e.step().unwrap();
            let closure = x20 - e.particles().x[1][0];
            let want = kn * closure.max(0.0) + kbn_a * closure;
            if closure < 0.0 {
                saw_tension += 1;
            }
            let f = e.particles().force[1];
            assert_close("F_n", f[0], want, 1e-9, 1e-9 * kbn_a * step);
            assert_eq!(f[1], 0.0);
            assert_close(
                "bond F_bar_n",
                e.bond_state()[0].pb_fn,
                kbn_a * closure,
                1e-9,
                1e-9,
            );
        }
    }
    assert!(saw_tension > 150);
    assert_eq!(e.intact_bonds(), 1);
}

/// Bond shear stiffness: co-rotating touching disks (fixed geometry, contact points sliding by
/// w d dt per step) load the bond in pure shear, F_bar_s = n k_bar_s A w d dt; the linear part
/// has F_n = 0 so it adds no shear, and the bond moment stays zero (no relative rotation).
#[test]
fn pbond_shear_stiffness() {
    let bm = bond_material(1.0);
    let mut e = pair(R1, R2, 0.0, FRIC);
    e.add_bond(0, 1, &bm);
    e.prepare().unwrap();
    let (_, kbs_a, ..) = bond_consts(R1, R2, &bm);
    let w = 4.0;
    let d = R1 + R2;
    e.motion_mut().w.copy_from_slice(&[w, w]);
    for n in 1..=300 {
        e.step().unwrap();
        let want = n as f64 * kbs_a * w * d * DT;
        let f = e.particles().force[1];
        assert_close("F_s", f[1], want, 1e-11, 0.0);
        assert_eq!(f[0], 0.0);
        assert_eq!(e.bond_state()[0].pb_m, 0.0);
        assert_close("torque 1", e.particles().torque[0], -R1 * want, 1e-11, 0.0);
        assert_close("torque 2", e.particles().torque[1], -R2 * want, 1e-11, 0.0);
    }
}

/// Bond bending stiffness k_bar_n I with I = (2/3) R_bar^3: the disks counter-rotate with
/// w1 = W R2, w2 = -W R1, so the contact points move together (no relative displacement) and
/// the relative rotation is -W (R1 + R2) dt per step: M_bar = n k_bar_n I W (R1 + R2) dt,
/// +M_bar on disk 2 and -M_bar on disk 1, no force.
#[test]
fn pbond_bending_stiffness() {
    let bm = bond_material(1.0);
    let mut e = pair(R1, R2, 0.0, FRIC);
    e.add_bond(0, 1, &bm);
    e.prepare().unwrap();
    let (_, _, kbn_i, ..) = bond_consts(R1, R2, &bm);
    let big_w = 1000.0;
    e.motion_mut().w.copy_from_slice(&[big_w * R2, -big_w * R1]);
    let dtheta = big_w * (R1 + R2) * DT;
    for n in 1..=300 {
        e.step().unwrap();
        let want = n as f64 * kbn_i * dtheta;
        assert_close("M_bar", e.bond_state()[0].pb_m, want, 1e-11, 0.0);
        assert_close(
            "torque 2",
            e.particles().torque[1],
            want,
            1e-11,
            1e-12 * want,
        );
        assert_close(
            "torque 1",
            e.particles().torque[0],
            -want,
            1e-11,
            1e-12 * want,
        );
        assert!(
            norm(e.particles().force[1]) < 1e-9 * want / R1,
            "pure bending: no force"
        );
    }
}

/// Tensile failure, pure pull: sigma_max = -F_bar_n / A reaches pb_ten at the first step where
/// k_bar_n A n dx >= pb_ten A, whatever the moment contribution factor (checked for
/// pb_mcf = 1 and 0.2). One BondBreak event (tension, parallel bond, at the contact point, with
/// the contact normal and the bond strain energy F^2/(2 k_bar_n A)); afterwards the contact is
/// linear: no force while open, k_n alone when pushed back into contact.
#[test]
fn pbond_tension_failure_pure_pull() {
    for mcf in [1.0, 0.2] {
        let mut bm = bond_material(mcf);
        bm.pb_ten = 1e6;
        let mut e = pair(R1, R2, 0.0, FRIC);
        e.add_bond(0, 1, &bm);
        e.prepare().unwrap();
        let (kbn_a, _, _, _, a, _) = bond_consts(R1, R2, &bm);
        let step = 1.23e-9;
        let n_fail = steps_to_reach(bm.pb_ten * a, kbn_a * step);
        e.motion_mut().v[1] = [step / DT, 0.0];
        for n in 1..n_fail {
            e.step().unwrap();
            assert!(
                e.take_events().is_empty(),
                "no failure before step {n_fail} (step {n})"
            );
            assert_close(
                "F_n",
                e.particles().force[1][0],
                -kbn_a * n as f64 * step,
                1e-9,
                0.0,
            );
        }
        e.step().unwrap();
        let ev = e.take_events();
        let f_fail = kbn_a * n_fail as f64 * step;
        check_break(
            &e,
            &ev,
            FailureMode::Tension,
            BondModel::ParallelBond,
            [1.0, 0.0],
            0.5 * f_fail * f_fail / kbn_a,
        );
        assert_close(
            "size 2 R_bar",
            ev[0].size,
            2.0 * bm.pb_rmul * R1,
            1e-14,
            0.0,
        );
        assert_eq!(e.bond_state()[0].status, BondStatus::BrokenTension);
        assert_close(
            "ledger bond_break",
            e.ledger().bond_break,
            ev[0].energy,
            1e-12,
            0.0,
        );
        for _ in 0..50 {
            assert_eq!(e.particles().force[1], [0.0, 0.0]);
            assert_eq!(e.particles().torque[1], 0.0);
            e.step().unwrap();
            assert!(e.take_events().is_empty());
        }
        assert_eq!(e.intact_bonds(), 0);
        // pushed back into contact it is a linear contact: k_n only, no bond stiffness
        e.motion_mut().v[1] = [-step / DT, 0.0];
        let kn = kn_linear(R1, R2);
        for _ in 0..(n_fail + 150) {
            e.step().unwrap();
            let ov = R1 + R2 - e.particles().x[1][0];
            assert_close(
                "linear after failure",
                e.particles().force[1][0],
                kn * ov.max(0.0),
                1e-9,
                1e-9,
            );
        }
        assert!(e.particles().force[1][0] > 50.0 * kn * step);
    }
}

/// Tensile failure, pure bending: sigma_max = beta |M| R_bar / I reaches pb_ten, so the bond
/// breaks in tension when |M| = pb_ten I / (beta R_bar): 5 times later in M for
/// pb_mcf = 0.2 than for 1. After failure the contact carries no moment.
#[test]
fn pbond_tension_failure_pure_bending() {
    let mut failure_moment = Vec::new();
    for mcf in [1.0, 0.2] {
        let mut bm = bond_material(mcf);
        bm.pb_ten = 1e6;
        let mut e = pair(R1, R2, 0.0, FRIC);
        e.add_bond(0, 1, &bm);
        e.prepare().unwrap();
        let (_, _, kbn_i, rbar, _, inertia) = bond_consts(R1, R2, &bm);
        let big_w = 1.7e4;
        e.motion_mut().w.copy_from_slice(&[big_w * R2, -big_w * R1]);
        let dm = kbn_i * big_w * (R1 + R2) * DT;
        let m_crit = bm.pb_ten * inertia / (mcf * rbar);
        let n_fail = steps_to_reach(m_crit, dm);
        for n in 1..n_fail {
            e.step().unwrap();
            assert!(
                e.take_events().is_empty(),
                "no failure before step {n_fail} ({n})"
            );
        }
        let m_before = e.bond_state()[0].pb_m;
        assert!(m_before < m_crit && m_before + dm >= m_crit);
        e.step().unwrap();
        let ev = e.take_events();
        let m_fail = m_before + dm;
        check_break(
            &e,
            &ev,
            FailureMode::Tension,
            BondModel::ParallelBond,
            [1.0, 0.0],
            0.5 * m_fail * m_fail / kbn_i,
        );
        failure_moment.push(m_fail);
        for _ in 0..20 {
            assert_eq!(e.particles().torque[0], 0.0, "no moment after failure");
            assert_eq!(e.particles().torque[1], 0.0);
            e.step().unwrap();
        }
        assert!(e.take_events().is_empty());
    }
    assert_close(
        "M_fail(0.2) / M_fail(1)",
        failure_moment[1] / failure_moment[0],
        5.0,
        2e-3,
        0.0,
    );
}

/// Shear failure under a compressive bond force: with sigma = -F_bar_n/A < 0 the shear
/// strength is tau_c = c - sigma tan(phi) = c + |sigma| tan(phi) (here the friction term is
/// 70% of tau_c). The bond is first compressed, then sheared by co-rotation; it must survive
/// past the cohesion alone and break at the first step with |F_bar_s|/A >= tau_c. Afterwards
/// the contact is linear with friction: F_n = k_n delta, |F_s| = mu F_n (already sliding), also
/// after the neighbour search has moved it to the linear list.
#[test]
fn pbond_shear_failure_with_friction_angle() {
    let mut bm = bond_material(1.0);
    bm.pb_coh = 2e5;
    bm.pb_fa = 30.0;
    bm.pb_ten = 1e7;
    let mut e = pair(R1, R2, 0.0, FRIC);
    e.add_bond(0, 1, &bm);
    e.prepare().unwrap();
    let (kbn_a, kbs_a, _, _, a, _) = bond_consts(R1, R2, &bm);
    let kn = kn_linear(R1, R2);
    // compress by delta0 = 1e-6 m in 100 steps
    e.motion_mut().v[1] = [-1e-8 / DT, 0.0];
    e.cycle(100).unwrap();
    e.motion_mut().v[1] = [0.0, 0.0];
    let delta0 = R1 + R2 - e.particles().x[1][0];
    assert_close("delta0", delta0, 1e-6, 1e-9, 0.0);
    let pb_fn = e.bond_state()[0].pb_fn;
    assert_close("F_bar_n", pb_fn, kbn_a * delta0, 1e-9, 0.0);
    let sigma = -pb_fn / a;
    let tau_c = bm.pb_coh - sigma * bm.pb_fa.to_radians().tan();
    assert!(tau_c > 3.0 * bm.pb_coh);
    // shear by co-rotation
    let w = 10.0;
    e.motion_mut().w.copy_from_slice(&[w, w]);
    let d = R1 + R2 - delta0;
    let dfs = kbs_a * w * d * DT;
    let n_coh = steps_to_reach(bm.pb_coh * a, dfs);
    let n_fail = steps_to_reach(tau_c * a, dfs);
    for n in 1..n_fail {
        e.step().unwrap();
        assert!(
            e.take_events().is_empty(),
            "no failure before step {n_fail} ({n})"
        );
        assert_close(
            "F_bar_s",
            e.bond_state()[0].pb_fs,
            n as f64 * dfs,
            1e-9,
            0.0,
        );
    }
    assert!(n_fail > 3 * n_coh);
    let s_before = e.bond_state()[0];
    assert_eq!(
        s_before.lin_fs,
        FRIC * s_before.lin_fn,
        "linear part already sliding"
    );
    e.step().unwrap();
    let ev = e.take_events();
    let fs_fail = n_fail as f64 * dfs;
    let energy = 0.5 * pb_fn * pb_fn / kbn_a + 0.5 * fs_fail * fs_fail / kbs_a;
    check_break(
        &e,
        &ev,
        FailureMode::Shear,
        BondModel::ParallelBond,
        [1.0, 0.0],
        energy,
    );
    assert_eq!(e.bond_state()[0].status, BondStatus::BrokenShear);
    let check_linear = |e: &Engine| {
        let f = e.particles().force[1];
        assert_close("F_n after failure", f[0], kn * delta0, 1e-9, 0.0);
        assert_close("F_s after failure", f[1], FRIC * kn * delta0, 1e-9, 0.0);
    };
    check_linear(&e);
    e.cycle(20).unwrap();
    check_linear(&e);
    // the neighbour search moves the broken bond into the linear list with its history
    e.invalidate();
    e.cycle(20).unwrap();
    assert!(e.bonds().is_empty());
    assert_eq!(e.linear().len(), 1);
    check_linear(&e);
    assert!(e.take_events().is_empty());
}

// ------------------------------------------------------------------------------------------
// Smooth joint
// ------------------------------------------------------------------------------------------

/// Smooth-joint stiffness (docs/reference/contact-models.md, smooth joint): totals k_n A and k_s A
/// with the joint
/// area A = 2 sj_rmul min(R). Joint normal along the centre line; pushed along it F_n = k_n A
/// closure, then translated along the joint F_s = -k_s A slip. The joint replaces the ball
/// contact (no linear contact) and adds no moment: each disk's torque is exactly the lever arm
/// (x_c - x_i) x F_i.
#[test]
fn sjoint_normal_and_shear_stiffness() {
    let jm = joint_material();
    let mut e = pair(R1, R2, 0.0, FRIC);
    e.add_joint(0, 1, [1.0, 0.0], &jm, 0.0);
    e.prepare().unwrap();
    assert!(
        e.linear().is_empty(),
        "the smooth joint replaces the linear contact"
    );
    let area = 2.0 * jm.sj_rmul * R1;
    let (kn_a, ks_a) = (jm.sj_kn * area, jm.sj_ks * area);
    assert_close("k_n A", e.joints()[0].kn_a, kn_a, 1e-14, 0.0);
    assert_close("k_s A", e.joints()[0].ks_a, ks_a, 1e-14, 0.0);
    let x20 = e.particles().x[1];
    let step = 1e-9;
    e.motion_mut().v[1] = [-step / DT, 0.0];
    let check = |e: &Engine| {
        let p = &e.particles();
        let closure = x20[0] - p.x[1][0];
        let slip = p.x[1][1] - x20[1];
        let f = p.force[1];
        assert_close("F_n", f[0], kn_a * closure, 1e-9, 1e-9);
        assert_close("F_s", f[1], -ks_a * slip, 1e-9, 1e-9);
        let (xc, _) = contact_point(p.x[0], R1, p.x[1], R2);
        let arm1 = [xc[0] - p.x[0][0], xc[1] - p.x[0][1]];
        let arm2 = [xc[0] - p.x[1][0], xc[1] - p.x[1][1]];
        assert_close(
            "torque 1 = lever arm",
            p.torque[0],
            -cross(arm1, f),
            1e-12,
            1e-18,
        );
        assert_close(
            "torque 2 = lever arm",
            p.torque[1],
            cross(arm2, f),
            1e-12,
            1e-18,
        );
    };
    for _ in 0..100 {
        e.step().unwrap();
        check(&e);
    }
    e.motion_mut().v[1] = [0.0, step / DT];
    for _ in 0..200 {
        e.step().unwrap();
        check(&e);
    }
    assert!(e.particles().force[1][1] < -50.0);
}

/// No moment from the joint itself: counter-rotating disks whose contact points move together
/// (w1 = W R2, w2 = -W R1) load a parallel bond in pure bending, but a smooth joint sees no
/// relative displacement and produces neither force nor moment.
#[test]
fn sjoint_carries_no_moment() {
    let jm = joint_material();
    let mut e = pair(R1, R2, 0.0, FRIC);
    e.add_joint(0, 1, [1.0, 0.0], &jm, 0.0);
    e.prepare().unwrap();
    e.motion_mut().w.copy_from_slice(&[1e4 * R2, -1e4 * R1]);
    for _ in 0..200 {
        e.step().unwrap();
        assert!(norm(e.particles().force[1]) < 1e-9);
        assert!(e.particles().torque[0].abs() < 1e-12 && e.particles().torque[1].abs() < 1e-12);
    }
}

/// `JointKinematics::Centres` (YADE JCFpm's reading): a spin of either disk loads the joint not
/// at all (with the default contact-point kinematics the same spin of disk 2 alone moves the
/// contact point by w R2 dt per step and shears the joint), a translation gives the same forces
/// as the default, and the force acts on the centres: no moment on either disk, although the
/// oblique joint's force is off the centre line.
#[test]
fn sjoint_centres_kinematics_ignore_rotations_and_apply_no_moment() {
    let jm = JointMaterial {
        kinematics: JointKinematics::Centres,
        ..joint_material()
    };
    let area = 2.0 * jm.sj_rmul * R1;
    let ks_a = jm.sj_ks * area;
    let spun = |kinematics| {
        let mut e = pair(R1, R2, 0.0, FRIC);
        e.add_joint(0, 1, [1.0, 0.0], &JointMaterial { kinematics, ..jm }, 0.0);
        e.prepare().unwrap();
        e.motion_mut().w.copy_from_slice(&[0.0, 1e4]);
        for _ in 0..100 {
            e.step().unwrap();
        }
        (e.particles().force[1], e.particles().torque.clone())
    };
    let (f, t) = spun(JointKinematics::Centres);
    assert_eq!(f, [0.0, 0.0], "a spin does not load a centres joint");
    assert_eq!(t, vec![0.0, 0.0]);
    // contact point of disk 2 moves by -w R2 dt along y per step (its arm is -R2 x)
    let (f, _) = spun(JointKinematics::ContactPoint);
    assert_close(
        "spin shears a contact-point joint",
        f[1],
        ks_a * 1e4 * R2 * DT * 100.0,
        1e-9,
        1e-12,
    );
    // oblique centre line, joint normal +y: translations give the default's forces, no moments
    let mut forces = Vec::new();
    for kinematics in [JointKinematics::ContactPoint, JointKinematics::Centres] {
        let mut e = oblique_pair([0.0, 1.0], &JointMaterial { kinematics, ..jm });
        e.motion_mut().v[1] = [1e-2, -2e-2];
        let mut f = Vec::new();
        for _ in 0..100 {
            e.step().unwrap();
            f.push(e.particles().force[1]);
            let moments = e.particles().torque[0].abs() + e.particles().torque[1].abs();
            if kinematics == JointKinematics::Centres {
                assert_eq!(moments, 0.0, "no moment from a centres joint");
            } else {
                assert!(moments > 0.0, "the contact-point joint turns the disks");
            }
        }
        forces.push(f);
    }
    assert_eq!(
        forces[0], forces[1],
        "translations load both readings alike"
    );
    assert!(forces[1][99][1] > 0.0 && forces[1][99][0] < 0.0);
}

/// The joint respects its own normal: joint normal along +y while the centre line is at 30
/// degrees. A relative motion along x is pure shear on the joint (F_x = -k_s A u, F_y = 0,
/// although a ball contact would see a normal component); a motion along -y is pure closure
/// (F_y = k_n A u, F_x = 0). A normal given as (0, -1) is flipped to agree with the centre
/// line (n_j . n_c >= 0).
#[test]
fn sjoint_oblique_centre_line() {
    let jm = joint_material();
    let area = 2.0 * jm.sj_rmul * R1;
    let (kn_a, ks_a) = (jm.sj_kn * area, jm.sj_ks * area);
    for given in [[0.0, 1.0], [0.0, -1.0]] {
        let mut e = oblique_pair(given, &jm);
        assert_eq!(e.joints()[0].nj, [0.0, 1.0]);
        let x20 = e.particles().x[1];
        let step = 1e-9;
        e.motion_mut().v[1] = [step / DT, 0.0];
        for _ in 0..200 {
            e.step().unwrap();
            let u = e.particles().x[1][0] - x20[0];
            let f = e.particles().force[1];
            assert_close("shear on the joint", f[0], -ks_a * u, 1e-9, 1e-9);
            assert_eq!(f[1], 0.0, "no normal force from motion along the joint");
            assert_eq!(e.joint_state()[0].fn_, 0.0);
        }
        e.motion_mut().v[1] = [0.0, -step / DT];
        let fx = e.particles().force[1][0];
        for _ in 0..200 {
            e.step().unwrap();
            let u = x20[1] - e.particles().x[1][1];
            let f = e.particles().force[1];
            assert_close("normal on the joint", f[1], kn_a * u, 1e-9, 1e-9);
            assert_eq!(f[0], fx, "no shear from motion along the joint normal");
        }
    }
}

/// Smooth-joint tensile failure: bonded, pulled along its normal, F_n = -k_n A u; it breaks at
/// the first step with F_n <= -sj_ten A (whether PFC uses <= or < is unconfirmed; the
/// threshold is kept away from a step boundary so either reading gives the same step) (one event:
/// tension, smooth joint, at the contact point, crack normal n_j, energy F^2/(2 k_n A)), after
/// which the open joint carries nothing.
#[test]
fn sjoint_tension_failure() {
    let mut jm = joint_material();
    jm.sj_ten = 1e6;
    let mut e = pair(R1, R2, 0.0, FRIC);
    e.add_joint(0, 1, [1.0, 0.0], &jm, 0.0);
    e.prepare().unwrap();
    let area = 2.0 * jm.sj_rmul * R1;
    let kn_a = jm.sj_kn * area;
    let step = 1.37e-9;
    let n_fail = steps_to_reach(jm.sj_ten * area, kn_a * step);
    e.motion_mut().v[1] = [step / DT, 0.0];
    for n in 1..n_fail {
        e.step().unwrap();
        assert!(e.take_events().is_empty());
        assert_close(
            "F_n",
            e.particles().force[1][0],
            -kn_a * n as f64 * step,
            1e-9,
            0.0,
        );
    }
    e.step().unwrap();
    let ev = e.take_events();
    let f = kn_a * n_fail as f64 * step;
    check_break(
        &e,
        &ev,
        FailureMode::Tension,
        BondModel::SmoothJoint,
        [1.0, 0.0],
        0.5 * f * f / kn_a,
    );
    assert_eq!(e.joint_state()[0].status, BondStatus::BrokenTension);
    assert_eq!(e.particles().force[1], [0.0, 0.0]);
    e.cycle(10).unwrap();
    assert_eq!(e.particles().force[1], [0.0, 0.0]);
    assert!(e.take_events().is_empty());
}

/// Smooth-joint shear failure under compression: tau_c = sj_coh + sigma tan(sj_fa) with
/// sigma = F_n/A (compression positive). The joint breaks at the first step with
/// |F_s*| >= tau_c A, and in that same step the unbonded law applies: F_s = sj_fric F_n
/// (Coulomb with the residual friction, not sj_fa). That the unbonded law acts in the failure
/// step is unconfirmed for PFC; this is the "natural reading" of docs/reference/contact-models.md,
/// smooth joint. It then slides at sj_fric F_n,
/// dissipating sj_fric F_n du per step of slip du. The event energy is what the failure
/// released: (F_s*^2 - (mu F_n)^2) / (2 k_s A).
#[test]
fn sjoint_shear_failure_then_coulomb_sliding() {
    let mut jm = joint_material();
    jm.sj_coh = 1e5;
    jm.sj_fa = 35.0;
    let mut e = pair(R1, R2, 0.0, FRIC);
    e.add_joint(0, 1, [1.0, 0.0], &jm, 0.0);
    e.prepare().unwrap();
    let area = 2.0 * jm.sj_rmul * R1;
    let (kn_a, ks_a) = (jm.sj_kn * area, jm.sj_ks * area);
    e.motion_mut().v[1] = [-1e-8 / DT, 0.0];
    e.cycle(100).unwrap();
    e.motion_mut().v[1] = [0.0, 0.0];
    let fn0 = e.joint_state()[0].fn_;
    assert_close("F_n", fn0, kn_a * 1e-6, 1e-9, 0.0);
    let tau_c = jm.sj_coh + fn0 / area * jm.sj_fa.to_radians().tan();
    assert!(tau_c > 3.0 * jm.sj_coh);
    let du = 2.1e-9;
    let n_fail = steps_to_reach(tau_c * area, ks_a * du);
    assert!(n_fail > 3 * steps_to_reach(jm.sj_coh * area, ks_a * du));
    e.motion_mut().v[1] = [0.0, du / DT];
    for n in 1..n_fail {
        e.step().unwrap();
        assert!(
            e.take_events().is_empty(),
            "no failure before step {n_fail} ({n})"
        );
        assert_close(
            "F_s",
            e.joint_state()[0].fs,
            -(n as f64) * ks_a * du,
            1e-9,
            0.0,
        );
    }
    let before = e.ledger().friction;
    e.step().unwrap();
    let ev = e.take_events();
    let trial = n_fail as f64 * ks_a * du;
    let limit = jm.sj_fric * fn0;
    let released = 0.5 * (trial * trial - limit * limit) / ks_a;
    check_break(
        &e,
        &ev,
        FailureMode::Shear,
        BondModel::SmoothJoint,
        [1.0, 0.0],
        released,
    );
    assert_eq!(
        e.ledger().friction,
        before,
        "the failure step counts as bond_break energy"
    );
    assert_close(
        "F_s at failure",
        e.particles().force[1][1],
        -limit,
        1e-9,
        0.0,
    );
    assert_close("F_n at failure", e.particles().force[1][0], fn0, 1e-9, 0.0);
    for _ in 0..50 {
        let before = e.ledger().friction;
        e.step().unwrap();
        assert_close("sliding F_s", e.particles().force[1][1], -limit, 1e-9, 0.0);
        assert_close("F_n", e.particles().force[1][0], fn0, 1e-9, 0.0);
        assert!(e.joint_state()[0].slip);
        assert_close(
            "dissipation",
            e.ledger().friction - before,
            limit * du,
            1e-9,
            0.0,
        );
    }
    assert!(e.take_events().is_empty());
}

/// Dilation while sliding (docs/reference/contact-models.md, smooth joint, item 4): an unbonded
/// joint under normal
/// compression, sheared at constant rate, slides at mu F_n and its normal force rises each
/// sliding step by (|F_s*| - mu F_n)(k_n/k_s) tan(psi), with F_s* = F_s + k_s A du the trial
/// shear force and F_n the value before the step. The rise is kept (gap shifted) when
/// shearing stops, and normal unloading then starts from the dilated force (with the same
/// slip-dilation rule while mu F_n drops below the held shear force:
/// docs/reference/contact-models.md ties
/// dilation to any slip increment, whatever drives it).
#[test]
fn sjoint_dilation_while_sliding() {
    let mut jm = joint_material();
    jm.bonded = false;
    jm.sj_da = 10.0;
    let mut e = pair(R1, R2, 0.0, FRIC);
    e.add_joint(0, 1, [1.0, 0.0], &jm, 0.0);
    e.prepare().unwrap();
    let area = 2.0 * jm.sj_rmul * R1;
    let ks_a = jm.sj_ks * area;
    let kn_a = jm.sj_kn * area;
    e.motion_mut().v[1] = [-1e-8 / DT, 0.0];
    e.cycle(100).unwrap();
    let du = 2.1e-9;
    e.motion_mut().v[1] = [0.0, -du / DT];
    let ratio = jm.sj_kn / jm.sj_ks * jm.sj_da.to_radians().tan();
    let mu = jm.sj_fric;
    let mut slid = 0;
    for _ in 0..1200 {
        let (fn_old, fs_old) = (e.joint_state()[0].fn_, e.joint_state()[0].fs);
        e.step().unwrap();
        let trial = fs_old.abs() + ks_a * du;
        let s = e.joint_state()[0];
        if trial > mu * fn_old {
            slid += 1;
            assert!(s.slip);
            assert_close("F_s = mu F_n", s.fs, mu * fn_old, 1e-12, 0.0);
            let rise = (trial - mu * fn_old) * ratio;
            assert_close("dilation rise", s.fn_ - fn_old, rise, 1e-6, 1e-9);
        } else {
            assert!(!s.slip);
            assert_close("elastic F_s", s.fs, trial, 1e-12, 0.0);
            assert_eq!(s.fn_, fn_old);
        }
        assert_close(
            "F_n on disk 2",
            e.particles().force[1][0],
            s.fn_,
            1e-12,
            0.0,
        );
    }
    assert!(slid > 600);
    let fn_dilated = e.joint_state()[0].fn_;
    assert!(fn_dilated > 1.15 * kn_a * 1e-6);
    e.motion_mut().v[1] = [0.0, 0.0];
    e.cycle(10).unwrap();
    assert_eq!(e.joint_state()[0].fn_, fn_dilated);
    // normal unloading from the dilated force: F_n drops by k_n A per unit opening, and as
    // mu F_n falls below the held shear force the joint slips (and dilates) again
    e.motion_mut().v[1] = [1e-9 / DT, 0.0];
    for _ in 0..100 {
        let (fn_old, fs_old) = (e.joint_state()[0].fn_, e.joint_state()[0].fs);
        e.step().unwrap();
        let fn_elastic = fn_old - kn_a * 1e-9;
        let excess = fs_old.abs() - mu * fn_elastic;
        assert!(excess > 0.0);
        let s = e.joint_state()[0];
        assert_close("F_s", s.fs, mu * fn_elastic, 1e-9, 0.0);
        assert_close(
            "F_n unloading",
            s.fn_,
            fn_elastic + excess * ratio,
            1e-9,
            1e-9,
        );
    }
    assert!(e.joint_state()[0].fn_ < fn_dilated - 0.5 * kn_a * 1e-7);
}

/// Gap-based normal law (docs/reference/contact-models.md, smooth joint, item 5, the recommended
/// reading of an
/// inferred point; PFC's sj_gap/sj_un suggest it): an unbonded joint compressed, then
/// opened well past its zero-force point, then reclosed, carries F_n = k_n A max(0, closure)
/// at every step, with the closure measured from the position where it was installed: it
/// returns to zero force exactly at the opening point. No shear while open.
#[test]
fn sjoint_gap_law_open_and_reclose() {
    let mut jm = joint_material();
    jm.bonded = false;
    let mut e = pair(R1, R2, 0.0, FRIC);
    e.add_joint(0, 1, [1.0, 0.0], &jm, 0.0);
    e.prepare().unwrap();
    let kn_a = jm.sj_kn * 2.0 * jm.sj_rmul * R1;
    let x20 = e.particles().x[1][0];
    let step = 1e-9;
    let mut open = 0;
    for (v, n) in [(-1.0, 100), (1.0, 300), (-1.0, 300)] {
        e.motion_mut().v[1] = [v * step / DT, 0.3 * step / DT];
        for _ in 0..n {
            e.step().unwrap();
            let closure = x20 - e.particles().x[1][0];
            let f = e.particles().force[1];
            assert_close("F_n", f[0], kn_a * closure.max(0.0), 1e-9, 1e-6);
            if closure < -0.5 * step {
                open += 1;
                assert_eq!(f, [0.0, 0.0], "open joint");
            }
        }
    }
    assert!(open > 300);
}

// ------------------------------------------------------------------------------------------
// Particle-wall contact
// ------------------------------------------------------------------------------------------

/// Particle-wall linear contact (ball-facet deformability, L = R): k_n = 2 E*, k_s = k_n/kratio;
/// F_n = k_n overlap, no tension when the particle leaves; the wall receives the opposite force.
/// Shear by spinning the particle on the wall: F_s grows by k_s w (R - overlap/2) dt per step
/// until mu F_n.
#[test]
fn wall_contact_stiffness_and_no_tension() {
    let r = 1.2e-3;
    let wall_e = 3e9;
    let mut e = Engine::new(kinematic_settings(DT));
    let m = e.add_material(material(EMOD, KRATIO, FRIC));
    let step = 1e-9;
    e.add_particle([0.0, r + 2.5 * step], r, m);
    e.motion_mut().fixity[0] = FIXED;
    let mut w = Wall::new([-0.01, 0.0], [0.01, 0.0], wall_e);
    w.kratio = 2.0;
    w.fric = 0.3;
    e.add_wall(w);
    e.prepare().unwrap();
    assert_eq!(e.wall_contacts().len(), 1);
    let kn = 2.0 * wall_e;
    let ks = kn / 2.0;
    assert_close("wall k_n", e.wall_contacts()[0].kn, kn, 1e-15, 0.0);
    e.motion_mut().v[0] = [0.0, -step / DT];
    for _ in 0..100 {
        e.step().unwrap();
        let ov = r - e.particles().x[0][1];
        let f = e.particles().force[0];
        assert_close("F_n", f[1], kn * ov.max(0.0), 1e-9, 1e-9);
        assert_eq!(e.walls()[0].force, [-f[0], -f[1]]);
    }
    e.motion_mut().v[0] = [0.0, 0.0];
    let ov = r - e.particles().x[0][1];
    let fn0 = kn * ov;
    let spin = 3.0;
    e.motion_mut().w[0] = spin;
    let dfs = ks * spin * (r - 0.5 * ov) * DT;
    let n_slip = steps_to_reach(0.3 * fn0, dfs);
    for n in 1..n_slip + 20 {
        e.step().unwrap();
        let want = (n as f64 * dfs).min(0.3 * fn0);
        assert_close("wall F_s", -e.particles().force[0][0], want, 1e-9, 0.0);
    }
    e.motion_mut().w[0] = 0.0;
    e.motion_mut().v[0] = [0.0, step / DT];
    for _ in 0..300 {
        e.step().unwrap();
        let ov = r - e.particles().x[0][1];
        if ov < 0.0 {
            assert_eq!(e.particles().force[0], [0.0, 0.0], "no tension at a wall");
        } else {
            assert_close("F_n", e.particles().force[0][1], kn * ov, 1e-9, 1e-9);
        }
    }
}
