//! The adaptive schedule's slow-down ramp (`test.adaptive_ramp_strain`, `..._steps`).
//!
//! Over the ramp the platen speed falls linearly in time from 4 v to v, so the platens close by
//! (4 v + v) T in a ramp of duration T. A strain ramp sets T = strain h0 / (5 v): the closure
//! during the ramp must be strain h0, whatever the time step. A step ramp lasts N dt, so its
//! closure follows the time step. On the small verification lattice, the slow-down is started
//! by hand as soon as the platens have reached the fast speed (the lattice's bonds do not break).

mod common;

use feldspar_config::{specimen_params, test_params};
use feldspar_lab::{LabTest, Phase, SlowdownRamp};

/// The small lattice with the adaptive schedule, `ramp` and the time-step safety factor
/// `safety`, seated and accelerated to the fast speed, with the slow-down started by hand then
/// (what the first crack would do).
fn slowing_lattice(ramp: &str, safety: f64) -> LabTest {
    let c = common::small_lattice(&[
        "test.adaptive_rate=true".to_string(),
        ramp.to_string(),
        format!("numerics.timestep_safety={safety}"),
    ]);
    let spec = feldspar_specimen::build(&specimen_params(&c)).unwrap();
    let tp = test_params(&c).unwrap();
    assert_eq!(tp.fast_factor, 4.0);
    let v = tp.platen_velocity;
    let mut t = LabTest::new(spec, tp).unwrap();
    while t.phase == Phase::Seating {
        t.advance(1).unwrap();
    }
    // loading starts from rest and accelerates to the fast speed
    assert_eq!(t.platen_speed(), 0.0, "at rest after seating");
    let mut last = 0.0;
    while t.platen_speed() < 4.0 * v {
        t.advance(1).unwrap();
        assert!(t.platen_speed() >= last, "accelerating");
        last = t.platen_speed();
    }
    assert_eq!(t.platen_speed(), 4.0 * v, "fast until the slow-down");
    t.slowdown_step = Some(t.specimen.engine.steps());
    t.slowdown_time = Some(t.specimen.engine.time());
    t.slowdown_stress = Some(t.axial_stress());
    t
}

/// (platen closure during the ramp / h0, steps of the ramp, time step, the test left where the
/// platens reached the loading rate) for [`slowing_lattice`].
fn ramp_test(ramp: &str, safety: f64) -> (f64, u64, f64, LabTest) {
    let mut t = slowing_lattice(ramp, safety);
    let v = t.params.platen_velocity;
    let s0 = t.spacing();
    let step0 = t.specimen.engine.steps();
    let mut last = t.platen_speed();
    while t.platen_speed() != v {
        assert!(t.phase == Phase::Loading, "the test ended inside the ramp");
        t.advance(1).unwrap();
        let now = t.platen_speed();
        assert!(now <= last && now >= v, "speed {now} after {last}");
        last = now;
    }
    // the step that set the speed to v moved the platens at the speed before it
    (
        (s0 - t.spacing()) / t.h0,
        t.specimen.engine.steps() - step0,
        t.specimen.engine.dt(),
        t,
    )
}

#[test]
fn a_strain_ramp_closes_the_platens_by_its_strain_at_any_time_step() {
    let strain = 1e-4;
    let key = format!("test.adaptive_ramp_strain={strain}");
    let (c8, n8, dt8, mut t) = ramp_test(&key, 0.8);
    // the result says where the schedule changed and at what speed E and nu were read: the
    // lattice's linear fit reads up to half the final stress, about 2e-4 of strain, after the
    // ramp; the slow-down point itself is in the fast phase
    let reached = t.rate_reached.expect("the loading rate was reached");
    assert_eq!(reached.0, t.specimen.engine.steps());
    let slowdown = t.slowdown_step.unwrap();
    let r = t.run(10_000, |_| {}).unwrap();
    let s = r.schedule.expect("a schedule");
    assert_eq!((s.slowdown_step, s.rate_reached), (slowdown, Some(reached)));
    assert_eq!(r.modulus_read_speed, Some(1.0));
    let before = t.curve.iter().rfind(|c| c.step <= slowdown).unwrap();
    assert_eq!(t.speed_factor_at(before), 4.0);
    let (c4, n4, dt4, _) = ramp_test(&key, 0.4);
    eprintln!("safety 0.8: closure {c8:.5e} in {n8} steps of {dt8:.3e} s");
    eprintln!("safety 0.4: closure {c4:.5e} in {n4} steps of {dt4:.3e} s");
    assert!((dt8 / dt4 - 2.0).abs() < 1e-9, "{dt8} against {dt4}");
    // within a few steps' motion at the fast rate (4 v dt per platen, a few 1e-8 here)
    for c in [c8, c4] {
        assert!(
            (c / strain - 1.0).abs() < 0.01,
            "closure {c} against {strain}"
        );
    }
    // twice the steps at half the step: the same physical ramp
    assert!(
        (n4 as f64 / n8 as f64 - 2.0).abs() < 0.01,
        "{n4} against {n8} steps"
    );
}

#[test]
fn moduli_read_inside_the_ramp_report_the_speed_there() {
    // a ramp of 1e-3 from the start of loading still runs at the test's end (4e-4)
    let mut t = slowing_lattice("test.adaptive_ramp_strain=1e-3", 0.8);
    let r = t.run(10_000, |_| {}).unwrap();
    assert_eq!(r.schedule.unwrap().rate_reached, None);
    let f = r.modulus_read_speed.unwrap();
    assert!(f > 1.0 && f < 4.0, "speed factor {f}");
}

#[test]
fn a_step_ramp_lasts_its_steps_and_closes_the_platens_by_its_duration() {
    let (closure, steps, dt, _) = ramp_test("test.adaptive_ramp_steps=2000", 0.8);
    assert_eq!(steps, 2000);
    // the closure of a linear ramp: (4 v + v) N dt over h0, so it follows the time step
    let c = common::small_lattice(&["test.adaptive_ramp_steps=2000".to_string()]);
    let tp = test_params(&c).unwrap();
    assert_eq!(tp.ramp, SlowdownRamp::Steps(2000));
    let spec = feldspar_specimen::build(&specimen_params(&c)).unwrap();
    let h0 = LabTest::new(spec, tp).unwrap().h0;
    let expected = 5.0 * tp.platen_velocity * 2000.0 * dt / h0;
    assert!(
        (closure / expected - 1.0).abs() < 0.01,
        "{closure} against {expected}"
    );
}
