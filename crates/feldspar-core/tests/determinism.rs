//! Determinism: the state after N steps does not depend on the number of threads, and a saved
//! and reloaded engine resumes bit-identically.

mod common;

use common::*;
use feldspar_core::*;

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
    let e0 = breaking_assembly();
    let (a, ev_a) = run(e0.clone(), 1, 500);
    assert!(ev_a.len() > 5, "bonds broke ({})", ev_a.len());
    assert!(a.rebuilds() > 2, "neighbour searches happened");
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
    let mut e0 = breaking_assembly();
    e0.set_settings(feldspar_core::Settings {
        timestep_method: TimestepMethod::Eigenvalue,
        ..*e0.settings()
    });
    e0.invalidate();
    let (a, _) = run(e0.clone(), 1, 300);
    assert!(a.rebuilds() > 2, "neighbour searches happened");
    assert!(a.dt() > 1.1 * a.critical_timestep().unwrap() * a.settings().timestep_safety);
    for threads in [2, 3] {
        let (b, _) = run(e0.clone(), threads, 300);
        assert_eq!(a.dt().to_bits(), b.dt().to_bits(), "{threads} threads");
        assert_eq!(a.state_hash(), b.state_hash(), "{threads} threads");
    }
}

/// Serialising the engine with serde_json after 250 steps, deserialising it, restoring its
/// caches and running 250 more steps gives the same state hash, ledger and events as 500
/// uninterrupted steps. (serde_json is built with `float_roundtrip`, which makes its float
/// parsing exact.)
#[test]
fn json_round_trip_resumes_identically() {
    let e0 = breaking_assembly();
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
    assert_eq!(straight.steps(), resumed.steps());
}

/// Deferred stepping moves the particles exactly as `step` does: after 500 steps (and a
/// checkpoint round trip in the middle, taken between deferred steps, as the lab tests save
/// theirs) the state hash, ledger and events are the same, and once `sync_resultants` has run
/// the particle resultants are bit-identical too; `cycle` leaves them synced by itself.
#[test]
fn deferred_stepping_matches_step() {
    let e0 = breaking_assembly();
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
        a.particles().force,
        b.particles().force,
        "deferred: last step's resultants"
    );
    b.sync_resultants();
    assert_eq!(a.particles().force, b.particles().force);
    assert_eq!(a.particles().torque, b.particles().torque);
    let mut c = e0;
    in_pool(2, || c.cycle(500)).unwrap();
    assert_eq!(a.state_hash(), c.state_hash());
    assert_eq!(a.particles().force, c.particles().force);
    assert_eq!(a.particles().torque, c.particles().torque);
}

/// Positions, velocities and spins, bit for bit.
fn motion_bits(e: &Engine) -> Vec<u64> {
    let p = &e.particles();
    (0..p.len())
        .flat_map(|i| [p.x[i][0], p.x[i][1], p.v[i][0], p.v[i][1], p.w[i]])
        .map(f64::to_bits)
        .collect()
}

/// The two-level contact list (`Engine::sleeping_linear`) is exact. With a skin of 0.2 R and an
/// active skin of 0.02 R most open candidates sleep and the two runs are refreshed as the
/// particles move; after 500 steps with the eigenvalue time step the positions, velocities and
/// spins, the wall forces, the bond failures, the neighbour searches and the time step are bit
/// for bit those of computing every candidate, and so are both time-step estimates on the split
/// list (they sum over the linear contacts in (i, j) order); the same on 2 threads, and a JSON
/// round trip in the middle resumes identically (energies too). The energy ledger differs from
/// computing every candidate only in its last bits.
#[test]
fn sleeping_candidates_change_no_trajectory() {
    let mut all = breaking_assembly();
    all.set_settings(Settings {
        skin: 0.2e-3,
        timestep_method: TimestepMethod::Eigenvalue,
        ..*all.settings()
    });
    all.invalidate();
    let mut sleep = all.clone();
    sleep.set_settings(Settings {
        active_skin: Some(0.02e-3),
        ..*sleep.settings()
    });
    let (a, ev_a) = run(all, 1, 500);
    // step by step, counting the refreshes (the sleepers change without a neighbour search)
    let (b, ev_b, most, refreshes) = in_pool(1, move || {
        let mut e = sleep;
        e.prepare().unwrap();
        let (mut events, mut most, mut refreshes) = (Vec::new(), 0, 0);
        let mut last = (e.rebuilds(), e.sleeping_linear());
        for _ in 0..500 {
            e.step().unwrap();
            events.extend(e.take_events());
            let now = (e.rebuilds(), e.sleeping_linear());
            if now.0 == last.0 && now.1 != last.1 {
                refreshes += 1;
            }
            most = most.max(now.1);
            last = now;
        }
        (e, events, most, refreshes)
    });
    assert!(
        most > b.linear().len() / 2,
        "most open candidates slept ({most} of {})",
        b.linear().len()
    );
    assert!(refreshes >= 2, "the runs were refreshed ({refreshes})");
    assert!(a.rebuilds() > 2, "neighbour searches happened");
    assert!(ev_a.len() > 5, "bonds broke ({})", ev_a.len());
    let (ma, mb) = (motion_bits(&a), motion_bits(&b));
    let differ = ma.iter().zip(&mb).filter(|(x, y)| x != y).count();
    assert_eq!(differ, 0, "{differ} of {} motion values differ", ma.len());
    let wall_forces = |e: &Engine| e.walls().iter().map(|w| w.force).collect::<Vec<_>>();
    assert_eq!(wall_forces(&a), wall_forces(&b));
    assert!(
        wall_forces(&a).iter().any(|f| f[1] != 0.0),
        "a wall is loaded"
    );
    assert_eq!(ev_a, ev_b);
    assert_eq!(
        (a.rebuilds(), a.dt().to_bits()),
        (b.rebuilds(), b.dt().to_bits())
    );
    // the time-step estimates sum over the linear contacts in (i, j) order, split or not
    assert!(b.sleeping_linear() > 0);
    let steps = |e: &Engine| {
        let pfc = e.critical_timestep().unwrap().to_bits();
        (pfc, e.max_frequency_squared().to_bits())
    };
    assert_eq!(steps(&a), steps(&b));
    let (ea, eb) = (a.energy(), b.energy());
    assert!((ea.friction - eb.friction).abs() <= 1e-12 * ea.friction.abs());
    // threads and a round trip
    let mut e0 = breaking_assembly();
    e0.set_settings(feldspar_core::Settings {
        skin: 0.2e-3,
        ..*e0.settings()
    });
    e0.set_settings(feldspar_core::Settings {
        timestep_method: TimestepMethod::Eigenvalue,
        ..*e0.settings()
    });
    e0.set_settings(feldspar_core::Settings {
        active_skin: Some(0.02e-3),
        ..*e0.settings()
    });
    e0.invalidate();
    let (c, _) = run(e0.clone(), 2, 500);
    assert_eq!(b.state_hash(), c.state_hash());
    assert_eq!(b.energy(), c.energy());
    let (half, _) = run(e0, 2, 250);
    let text = serde_json::to_string(&half).unwrap();
    let mut back: Engine = serde_json::from_str(&text).unwrap();
    back.restore_caches();
    let (resumed, _) = run(back, 2, 250);
    assert_eq!(b.state_hash(), resumed.state_hash());
    assert_eq!(b.energy(), resumed.energy());
}
