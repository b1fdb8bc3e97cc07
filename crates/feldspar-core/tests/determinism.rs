//! Determinism: the state after N steps does not depend on the number of threads, and a saved
//! and reloaded engine resumes bit-identically.

mod common;

use common::*;
use feldspar_core::*;

const R: f64 = 1e-3;

/// A random bonded assembly big enough that every parallel loop has several chunks (2500
/// particles, ~7000 bonds, so more than one 2048-item chunk per contact list and per particle
/// pass): jittered disks of varied size, weak parallel bonds, a band of bonded smooth joints,
/// friction, random velocities, local damping and a moving top wall, so that bonds break
/// (events), contacts form and neighbour searches happen within 500 steps.
fn assembly() -> Engine {
    let mut e = Engine::new(Settings::default());
    let m = e.add_material(material(1e9, 2.0, 0.5));
    for (x, r) in random_assembly(42, 50, 50, R, 0.1, 0.05) {
        e.add_particle(x, r, m);
    }
    let bm = BondMaterial {
        pb_emod: 1e9,
        pb_kratio: 2.0,
        pb_ten: 2e6,
        pb_coh: 4e6,
        pb_fa: 30.0,
        pb_rmul: 1.0,
        pb_mcf: 1.0,
    };
    let jm = JointMaterial {
        sj_kn: 4e11,
        sj_ks: 1.5e11,
        sj_fric: 0.5,
        sj_da: 5.0,
        sj_ten: 1e6,
        sj_coh: 2e6,
        sj_fa: 25.0,
        sj_rmul: 1.0,
        bonded: true,
    };
    let mid = 0.5 * e.particles.x.iter().map(|x| x[0]).fold(0.0, f64::max);
    for (i, j) in near_pairs(&e, 0.1 * R) {
        let (a, b) = (e.particles.x[i][0], e.particles.x[j][0]);
        if (a - mid) * (b - mid) < 0.0 {
            e.add_joint(i, j, [1.0, 0.2], &jm, 0.0);
        } else {
            e.add_bond(i, j, &bm);
        }
    }
    let top = e.particles.x.iter().map(|x| x[1]).fold(0.0, f64::max) + R;
    let mut w = Wall::new([0.2, top], [-0.1, top], 1e9);
    w.velocity = [0.0, -0.5];
    w.fric = 0.3;
    e.add_wall(w);
    e.add_wall(Wall::new([-0.1, -R], [0.2, -R], 1e9));
    random_velocities(&mut e, 5, 0.5);
    assert!(e.bonds.len() > 2 * 2048 && e.particles.len() > 2048 && !e.joints.is_empty());
    e
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

/// Run `steps` steps of `step` in a pool of `threads` threads; returns the engine and all
/// events.
fn run_with(
    mut e: Engine,
    threads: usize,
    steps: u64,
    step: fn(&mut Engine) -> Result<(), EngineError>,
) -> (Engine, Vec<BondBreak>) {
    in_pool(threads, move || {
        let mut events = Vec::new();
        for _ in 0..steps {
            step(&mut e).unwrap();
            events.extend(e.take_events());
        }
        (e, events)
    })
}

/// [`run_with`] [`Engine::step`].
fn run(e: Engine, threads: usize, steps: u64) -> (Engine, Vec<BondBreak>) {
    run_with(e, threads, steps, Engine::step)
}

/// [`run_with`] [`Engine::step_deferred`]: the resultants of each force pass are summed by the
/// next motion pass instead of at the end of the step.
fn run_deferred(e: Engine, threads: usize, steps: u64) -> (Engine, Vec<BondBreak>) {
    run_with(e, threads, steps, Engine::step_deferred)
}

/// 500 steps in pools of 1, 2, 3 and 5 threads (uneven team shares; with five members some
/// get no wall contacts) give the same state hash (positions, velocities,
/// spins, every contact force, bit for bit), the same energy ledger and the same bond-failure
/// events in the same order.
#[test]
fn same_state_for_any_thread_count() {
    let e0 = assembly();
    let (a, ev_a) = run(e0.clone(), 1, 500);
    assert!(ev_a.len() > 5, "bonds broke ({})", ev_a.len());
    assert!(a.rebuilds > 2, "neighbour searches happened");
    for threads in [2, 3, 5] {
        let (b, ev_b) = run(e0.clone(), threads, 500);
        assert_eq!(a.state_hash(), b.state_hash(), "{threads} threads");
        assert_eq!(a.energy(), b.energy(), "{threads} threads");
        assert_eq!(ev_a, ev_b, "{threads} threads");
    }
}

/// The same with the eigenvalue time step (`stability.rs`), which is recomputed at every
/// neighbour search: its Lanczos sums are serial, so the step and the states agree bit for bit.
#[test]
fn same_state_for_any_thread_count_with_the_eigenvalue_step() {
    let mut e0 = assembly();
    e0.settings.timestep_method = TimestepMethod::Eigenvalue;
    e0.invalidate();
    let (a, _) = run(e0.clone(), 1, 300);
    assert!(a.rebuilds > 2, "neighbour searches happened");
    assert!(a.dt > 1.1 * a.critical_timestep().unwrap() * a.settings.timestep_safety);
    for threads in [2, 3] {
        let (b, _) = run(e0.clone(), threads, 300);
        assert_eq!(a.dt.to_bits(), b.dt.to_bits(), "{threads} threads");
        assert_eq!(a.state_hash(), b.state_hash(), "{threads} threads");
    }
}

/// Serialising the engine with serde_json after 250 steps, deserialising it, restoring its
/// caches and running 250 more steps gives the same state hash, ledger and events as 500
/// uninterrupted steps. (serde_json is built with `float_roundtrip`, which makes its float
/// parsing exact.)
#[test]
fn json_round_trip_resumes_identically() {
    let e0 = assembly();
    let (straight, ev_straight) = run(e0.clone(), 2, 500);
    let (half, mut ev) = run(e0, 2, 250);
    let text = serde_json::to_string(&half).unwrap();
    drop(half);
    let mut back: Engine = serde_json::from_str(&text).unwrap();
    back.restore_caches();
    let (resumed, ev2) = run(back, 2, 250);
    ev.extend(ev2);
    assert_eq!(straight.state_hash(), resumed.state_hash());
    assert_eq!(straight.energy(), resumed.energy());
    assert_eq!(ev_straight, ev);
    assert_eq!(straight.step, resumed.step);
}

/// Deferred stepping moves the particles exactly as `step` does: after 500 steps (and a
/// checkpoint round trip in the middle, taken between deferred steps, as the lab tests save
/// theirs) the state hash, ledger and events are the same, and once `sync_resultants` has run
/// the particle resultants are bit-identical too; `cycle` leaves them synced by itself.
#[test]
fn deferred_stepping_matches_step() {
    let e0 = assembly();
    let (a, ev_a) = run(e0.clone(), 2, 500);
    let (half, mut ev_b) = run_deferred(e0.clone(), 2, 250);
    let text = serde_json::to_string(&half).unwrap();
    let mut back: Engine = serde_json::from_str(&text).unwrap();
    back.restore_caches();
    let (mut b, ev2) = run_deferred(back, 2, 250);
    ev_b.extend(ev2);
    assert_eq!(a.state_hash(), b.state_hash());
    assert_eq!(a.energy(), b.energy());
    assert_eq!(ev_a, ev_b);
    assert_ne!(
        a.particles.force, b.particles.force,
        "deferred: last step's resultants"
    );
    b.sync_resultants();
    assert_eq!(a.particles.force, b.particles.force);
    assert_eq!(a.particles.torque, b.particles.torque);
    let mut c = e0;
    in_pool(2, || c.cycle(500)).unwrap();
    assert_eq!(a.state_hash(), c.state_hash());
    assert_eq!(a.particles.force, c.particles.force);
    assert_eq!(a.particles.torque, c.particles.torque);
}
