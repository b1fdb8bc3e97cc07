//! Energy checks: conservation in an undamped elastic assembly, and the energy ledger of a
//! damped, frictional, breaking assembly compressed by a wall.

mod common;

use common::*;
use feldspar_core::*;

const R: f64 = 1e-3;

/// Kinetic energy with the velocities brought to the time of the positions. The leapfrog
/// velocities lag the positions by half a step; v_n = v_{n-1/2} + F_n dt / (2m) (no damping,
/// free particles) is the velocity at the time of the positions and forces, so that
/// kinetic(v_n) + strain(x_n) is the energy the integrator conserves to O(dt^2).
fn synchronised_kinetic(e: &Engine) -> f64 {
    let p = &e.particles();
    let h = 0.5 * e.dt();
    let mut k = 0.0;
    for i in 0..p.len() {
        let v = [
            p.v[i][0] + p.force[i][0] / p.mass[i] * h,
            p.v[i][1] + p.force[i][1] / p.mass[i] * h,
        ];
        let w = p.w[i] + p.torque[i] / p.inertia[i] * h;
        k += 0.5 * p.mass[i] * (v[0] * v[0] + v[1] * v[1]) + 0.5 * p.inertia[i] * w * w;
    }
    k
}

/// Statistics of the total energy of an undamped run: (largest |E - E0| / E0, secular drift
/// |mean of the last 10% - mean of the first 10%| / E0, number of steps).
fn undamped_run(safety: f64, steps: usize) -> (f64, f64) {
    let mut e = Engine::new(Settings {
        damping: 0.0,
        timestep_safety: safety,
        ..Default::default()
    });
    let m = e.add_material(material(1e9, 2.0, 0.0));
    for (x, r) in random_assembly(5, 6, 6, R, 0.1, 0.02) {
        e.add_particle(x, r, m);
    }
    let bm = unbreakable_bond(1.5e9, 2.0, 1.0);
    for (i, j) in near_pairs(&e, 0.1 * R) {
        e.add_bond(i, j, &bm);
    }
    // bonded pairs that overlap have their linear spring engaged from the start
    assert!(e.bonds().len() > 70 && e.bonds().iter().filter(|b| b.rgap < 0.0).count() > 15);
    e.prepare().unwrap();
    random_velocities(&mut e, 9, 0.05);
    let e0 = synchronised_kinetic(&e) + e.strain_energy();
    let mut series = Vec::with_capacity(steps);
    for _ in 0..steps {
        e.step().unwrap();
        series.push(synchronised_kinetic(&e) + e.strain_energy());
    }
    assert!(
        e.bond_state().iter().any(|s| s.lin_fn > 0.0),
        "the no-tension linear parts switch on and off"
    );
    let max_dev = series
        .iter()
        .map(|x| (x - e0).abs() / e0)
        .fold(0.0, f64::max);
    let w = steps / 10;
    let first: f64 = series[..w].iter().sum::<f64>() / w as f64;
    let last: f64 = series[steps - w..].iter().sum::<f64>() / w as f64;
    (max_dev, (last - first).abs() / e0)
}

/// An undamped, frictionless, unbreakable bonded assembly (36 jittered disks of varied size,
/// 80-odd parallel bonds, a third of them on initially overlapping pairs whose no-tension
/// linear springs switch on and off around the rest state) with random velocities (no net
/// momentum or angular momentum) conserves kinetic + strain energy. With the engine's time step
/// at a safety factor of 0.1 (dt = 6.2e-8 s; about 470 steps per period of the lowest
/// mode, estimated as 2L/c with c the lattice wave speed), over 20 000 steps (~40 periods):
/// the energy, with the velocities synchronised with the positions, stays within 1.5e-3 of its
/// initial value (measured 7.0e-4) and shows no secular drift (mean of the last tenth versus
/// the first tenth within 2e-4, measured 6.7e-5). The engine's own snapshot (kinetic energy of
/// the half-step velocities) would deviate by 2.4e-2, a first-order artefact of the staggering.
/// Doubling dt multiplies the deviation by about 4 (asserted in [3, 5.5]): it is the integrator's
/// O(dt^2) error, not a modelling leak, which would not scale so.
#[test]
fn undamped_bonded_assembly_conserves_energy() {
    let (dev_fine, drift_fine) = undamped_run(0.1, 20_000);
    assert!(dev_fine < 1.5e-3, "energy deviation {dev_fine:.3e}");
    assert!(drift_fine < 2e-4, "secular drift {drift_fine:.3e}");
    let (dev_coarse, drift_coarse) = undamped_run(0.2, 10_000);
    assert!(drift_coarse < 1e-3, "secular drift {drift_coarse:.3e}");
    let order = dev_coarse / dev_fine;
    assert!(
        (3.0..5.5).contains(&order),
        "deviation ratio for 2 dt: {order:.3} (dt^2 scaling expects 4)"
    );
}

/// The energy ledger of a damped compression: 64 jittered disks, breakable parallel bonds,
/// friction 0.5 between disks and 0.3 at the walls, local damping 0.7, the engine's automatic
/// time step, a fixed bottom wall and a top wall moving down at 0.05 m/s for 16 000 steps,
/// by which time about 70% of the bonds have broken. At every check (every 2000 steps, once
/// the boundary work exceeds 0.1 J) boundary work = strain + kinetic + friction + damping +
/// bond_break within 1% (measured at most 3.5e-4). The residual is the integrator's
/// discretisation error, first order in dt (it halves with dt); in the violent fragmentation
/// that follows, if the run is continued, it reaches 6e-3 at this dt, 1.8e-3 at dt/2 and
/// 8.5e-4 at dt/4. Also: the ledger's boundary work equals the work of the wall forces
/// integrated here (trapezoidal rule) to 1e-9, the bond-break term equals the sum of the
/// event energies, and every dissipation term is more than 5% of the work.
#[test]
fn damped_compression_energy_ledger_balances() {
    let mut e = Engine::new(Settings {
        damping: 0.7,
        ..Default::default()
    });
    let m = e.add_material(material(1e9, 2.0, 0.5));
    for (x, r) in random_assembly(21, 8, 8, R, 0.1, 0.05) {
        e.add_particle(x, r, m);
    }
    let bm = BondMaterial {
        pb_emod: 1e9,
        pb_kratio: 2.0,
        pb_ten: 3e6,
        pb_coh: 6e6,
        pb_fa: 30.0,
        pb_rmul: 1.0,
        pb_mcf: 1.0,
    };
    for (i, j) in near_pairs(&e, 0.1 * R) {
        e.add_bond(i, j, &bm);
    }
    let p = &e.particles();
    let ymin = (0..p.len())
        .map(|i| p.x[i][1] - p.r[i])
        .fold(f64::MAX, f64::min);
    let ymax = (0..p.len())
        .map(|i| p.x[i][1] + p.r[i])
        .fold(f64::MIN, f64::max);
    for (a, b, v) in [
        ([-0.01, ymin], [0.03, ymin], 0.0),
        ([0.03, ymax], [-0.01, ymax], -0.05),
    ] {
        let mut w = Wall::new(a, b, 1e9);
        w.fric = 0.3;
        w.kratio = 2.0;
        w.velocity = [0.0, v];
        e.add_wall(w);
    }
    e.prepare().unwrap();
    let bonds0 = e.intact_bonds();
    let mut work = 0.0;
    let mut event_energy = 0.0;
    let mut checks = 0;
    for s in 1..=16_000u32 {
        let f_before: Vec<[f64; 2]> = e.walls().iter().map(|w| w.force).collect();
        let dt = e.dt(); // the step's own dt (a neighbour search may set a new one for the next)
        e.step().unwrap();
        for (w, f0) in e.walls().iter().zip(&f_before) {
            let d = [w.velocity[0] * dt, w.velocity[1] * dt];
            work -= 0.5 * ((f0[0] + w.force[0]) * d[0] + (f0[1] + w.force[1]) * d[1]);
        }
        event_energy += e.take_events().iter().map(|b| b.energy).sum::<f64>();
        if s % 2000 == 0 {
            let l = e.energy();
            assert_close("boundary work", l.boundary_work, work, 1e-9, 0.0);
            assert_close(
                "bond_break = sum of events",
                l.bond_break,
                event_energy,
                1e-9,
                0.0,
            );
            if l.boundary_work > 0.1 {
                checks += 1;
                assert!(
                    l.balance_error() < 0.01,
                    "step {s}: ledger {l:?} off by {:.3e}",
                    l.balance_error()
                );
            }
        }
    }
    assert!(checks >= 7);
    let l = e.energy();
    assert!(e.intact_bonds() < bonds0 / 2, "the specimen failed");
    for (name, term) in [
        ("friction", l.friction),
        ("damping", l.damping),
        ("bond_break", l.bond_break),
    ] {
        assert!(
            term > 0.05 * l.boundary_work,
            "{name} = {term} J is a sizeable share"
        );
    }
}
