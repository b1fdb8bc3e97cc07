//! The calibration loop on the analytic specimen: it must find the parameters, propose the
//! same points when run again, and continue after an interruption as if none had happened.

use feldspar_calibrate::analytic::{alashan_like, scatter, specimen, AnalyticSpecimen};
use feldspar_calibrate::{calibrate, Evaluation, Method, Phase, Stage};

fn run(
    p: &feldspar_calibrate::Problem,
    stop_after: Option<usize>,
) -> Result<Vec<Evaluation>, String> {
    let mut e = AnalyticSpecimen {
        seeds: 2,
        stop_after,
        points: 0,
    };
    let mut seen = Vec::new();
    let out = calibrate(p, &mut e, &mut |ev| seen.push(ev.clone()));
    out.map(|o| {
        assert_eq!(o.history, seen, "the callback sees every evaluation");
        o.history
    })
}

#[test]
fn the_physics_guess_and_newton_steps_meet_every_target() {
    let p = alashan_like(Method::Newton, 0.03, 12);
    let mut e = AnalyticSpecimen {
        seeds: 2,
        stop_after: None,
        points: 0,
    };
    let o = calibrate(&p, &mut e, &mut |_| {}).unwrap();
    assert!(o.converged, "{:#?}", o.last);
    assert_eq!(o.last.phase, Phase::Final);
    // the result really meets the targets of the model (mean of the two realizations)
    let m = specimen(&o.x);
    let mean_scatter = (scatter(0) + scatter(1)) / 2.0;
    for t in &p.targets {
        assert!(t.met(m[&t.metric] * mean_scatter), "{:?}", t.metric);
    }
    // near-diagonal power laws need few steps: a start and at most 4 steps per stage
    assert!(o.history.len() <= 11, "{} evaluations", o.history.len());
    // the elastic stage never moved the strengths, the strength stage never the stiffnesses
    for ev in &o.history {
        if ev.stage == 0 {
            assert_eq!((ev.x[2], ev.x[3]), (1.0, 1.0));
        } else {
            assert_eq!((ev.x[0], ev.x[1]), (o.x[0], o.x[1]));
        }
    }
}

#[test]
fn global_optimization_alone_finds_a_one_parameter_target() {
    // no quasi-Newton steps: the surrogate must find t with BTS = 7 MPa by itself
    let mut p = alashan_like(Method::Ego, 0.03, 14);
    p.targets = vec![p.targets[3].clone()];
    p.targets[0].value = 7.0e6;
    p.stages = vec![Stage {
        name: "bts".into(),
        targets: vec![0],
        parameters: vec![3],
        budget: 14,
    }];
    p.newton_steps = 0;
    let h = run(&p, None).unwrap();
    let last = h.last().unwrap();
    assert!(last.met, "{h:#?}");
    assert!(
        h.iter().any(|e| e.phase == Phase::Global),
        "EGO proposed points"
    );
    assert!(h.iter().all(|e| e.phase != Phase::Newton));
}

#[test]
fn a_calibration_run_again_proposes_the_same_points() {
    let mut p = alashan_like(Method::Ego, 0.03, 12);
    p.newton_steps = 1; // so that the global phase runs too
    let a = run(&p, None).unwrap();
    assert!(a.iter().any(|e| e.phase == Phase::Global));
    let b = run(&p, None).unwrap();
    assert_eq!(a, b);
}

#[test]
fn an_interrupted_calibration_continues_to_the_same_result() {
    let mut p = alashan_like(Method::Ego, 0.03, 12);
    p.newton_steps = 1;
    let full = run(&p, None).unwrap();
    for stop in [1, 3, full.len() - 2] {
        // killed after `stop` points: the first session ends with an error
        assert!(run(&p, Some(stop)).is_err());
        // the next session starts from the beginning; an evaluator that keeps its
        // measurements (the CLI's run folders) returns the same values, so the same points
        // follow and the end is the same
        let again = run(&p, None).unwrap();
        assert_eq!(again, full, "stopped after {stop}");
    }
}

#[test]
fn the_budget_is_respected_and_an_unmet_target_is_reported() {
    let mut p = alashan_like(Method::Ego, 0.03, 12);
    // unreachable: no k within the bounds gives nu = 0.9
    p.targets[1].value = 0.9;
    p.stages[0].budget = 5;
    let h = run(&p, None).unwrap();
    assert_eq!(h.iter().filter(|e| e.stage == 0).count(), 5);
    assert!(!h.last().unwrap().met);
    // the best elastic point has kratio at its upper bound, where nu is largest
    let best = h
        .iter()
        .filter(|e| e.stage == 0)
        .min_by(|a, b| a.objective.total_cmp(&b.objective))
        .unwrap();
    assert!((best.x[1] - 4.0).abs() < 1e-6, "{:?}", best.x);
}

/// Two tensile strengths the first guess cannot tell apart (both have the role "tension"),
/// though one moves the UCS more and the other the BTS: UCS = 90 MPa a^0.63 b^0.17,
/// BTS = 11 MPa a^0.47 b^0.53, as the bonds inside grains and the joints on their boundaries
/// do in the grain-based model.
struct TwoTensions;

impl feldspar_calibrate::Evaluate for TwoTensions {
    type Error = String;
    fn evaluate(
        &mut self,
        points: &[Vec<f64>],
        _needs: feldspar_calibrate::Needs,
    ) -> Result<Vec<feldspar_calibrate::Observation>, String> {
        use feldspar_calibrate::Metric;
        Ok(points
            .iter()
            .map(|x| {
                let (a, b) = (x[0], x[1]);
                let mut o = feldspar_calibrate::Observation::default();
                o.samples
                    .insert(Metric::Ucs, vec![90e6 * a.powf(0.63) * b.powf(0.17)]);
                o.samples
                    .insert(Metric::Bts, vec![11e6 * a.powf(0.47) * b.powf(0.53)]);
                o
            })
            .collect())
    }
}

#[test]
fn a_failed_step_measures_the_jacobian_and_the_steps_go_on() {
    use feldspar_calibrate::analytic::factor;
    let mut p = alashan_like(Method::Newton, 0.03, 12);
    p.targets = vec![p.targets[2].clone(), p.targets[3].clone()]; // UCS 136, BTS 9.4 MPa
    p.parameters = vec![
        factor("bond_tension", "minerals.quartz.pb_ten", 0.3, 4.0),
        factor("joint_tension", "smooth_joint.sj_ten", 0.1, 4.0),
    ];
    p.stages = vec![Stage {
        name: "strength".into(),
        targets: vec![0, 1],
        parameters: vec![0, 1],
        budget: 12,
    }];
    p.newton_steps = 6;
    let o = calibrate(&p, &mut TwoTensions, &mut |_| {}).unwrap();
    assert!(o.converged, "{:#?}", o.history);
    // the guess moves both strengths alike; only the measured Jacobian separates them
    assert!(o.history.iter().any(|e| e.phase == Phase::Design));
    assert!(o.x[0] > 1.5 && o.x[1] < 0.7, "{:?}", o.x);
}
