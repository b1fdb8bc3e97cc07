//! Evaluations each optimizer needs on the analytic specimen (docs/calibration.md):
//!
//! ```text
//! cargo run --release -p feldspar-calibrate --example optimizers
//! ```
//!
//! Problems: the Alashan-like targets (E, nu, UCS, BTS) in two stages of two parameters, as
//! `feldspar calibrate example:alashan-calibrate` poses them, and the same four targets in one
//! stage of four parameters; tolerances 3 % and 1 %. Methods: the quasi-Newton steps from the
//! physics-based guess followed by EGO (Feldspar's default), EGO alone, the steps alone, and
//! CMA-ES (the `cmaes` crate, step size 0.3 in log space, default population, 5 seeds).

use feldspar_calibrate::analytic::{alashan_like, AnalyticSpecimen};
use feldspar_calibrate::{calibrate, Evaluate, Method, Problem, Stage};

const CAP: usize = 400;

/// Evaluations until every target is met (None: not within `CAP`), with Feldspar's driver.
fn feldspar(p: &Problem) -> Option<usize> {
    let mut e = AnalyticSpecimen {
        seeds: 2,
        stop_after: None,
        points: 0,
    };
    let o = calibrate(p, &mut e, &mut |_| {}).ok()?;
    // the final check is not a search step
    o.converged.then_some(o.history.len() - 1)
}

/// CMA-ES stage by stage: evaluations until each stage is met.
fn cmaes(p: &Problem, seed: u64) -> Option<usize> {
    let mut x = p.start();
    let mut total = 0;
    for stage in &p.stages {
        let needs = p.needs(&stage.targets);
        let free = stage.parameters.clone();
        let u0: Vec<f64> = free
            .iter()
            .map(|&j| p.parameters[j].to_coord(x[j]))
            .collect();
        let count = std::cell::Cell::new(0usize);
        let met_at: std::cell::RefCell<Option<Vec<f64>>> = std::cell::RefCell::new(None);
        let base = x.clone();
        let objective = |u: &cmaes::DVector<f64>| -> f64 {
            let mut xx = base.clone();
            for (k, &j) in free.iter().enumerate() {
                let par = &p.parameters[j];
                let (lo, hi) = par.coord_bounds();
                xx[j] = par.from_coord(u[k].clamp(lo, hi));
            }
            let mut e = AnalyticSpecimen {
                seeds: 2,
                stop_after: None,
                points: 0,
            };
            let obs = e
                .evaluate(std::slice::from_ref(&xx), needs)
                .unwrap()
                .remove(0);
            let mut f = 0.0;
            let mut met = true;
            for &k in &stage.targets {
                let t = &p.targets[k];
                let v = &obs.samples[&t.metric];
                let m = v.iter().sum::<f64>() / v.len() as f64;
                let z = t.relative_error(m) / t.tolerance;
                f += z * z;
                met &= t.met(m);
            }
            count.set(count.get() + 1);
            if met && met_at.borrow().is_none() {
                *met_at.borrow_mut() = Some(xx);
            }
            f
        };
        let mut state = cmaes::CMAESOptions::new(u0, 0.3)
            .seed(seed)
            .max_function_evals(CAP)
            .fun_target(0.0)
            .build(objective)
            .ok()?;
        // generation by generation until a point met the stage (or CMA-ES stops)
        while state.next().is_none() && met_at.borrow().is_none() {}
        drop(state);
        let xm = met_at.into_inner()?;
        total += count.get();
        x = xm;
    }
    Some(total)
}

fn one_stage(mut p: Problem) -> Problem {
    let budget = p.stages.iter().map(|s| s.budget).sum();
    p.stages = vec![Stage {
        name: "all".into(),
        targets: (0..p.targets.len()).collect(),
        parameters: (0..p.parameters.len()).collect(),
        budget,
    }];
    p
}

fn show(v: Option<usize>) -> String {
    v.map_or(format!("not met in {CAP}"), |n| n.to_string())
}

fn main() {
    println!(
        "| problem | tolerance | Newton + EGO | EGO alone | Newton alone | CMA-ES (5 seeds) |"
    );
    println!("|---|---|---|---|---|---|");
    for (label, staged) in [("two stages of 2", true), ("one stage of 4", false)] {
        for tol in [0.03, 0.01] {
            let mk = |m: Method, steps: usize| {
                let mut p = alashan_like(m, tol, CAP / 2);
                p.newton_steps = steps;
                if staged {
                    p
                } else {
                    one_stage(p)
                }
            };
            let a = feldspar(&mk(Method::Ego, 4));
            let b = feldspar(&mk(Method::Ego, 0));
            let c = feldspar(&mk(Method::Newton, 40));
            let runs: Vec<Option<usize>> = (1..=5).map(|s| cmaes(&mk(Method::Ego, 0), s)).collect();
            let cm = if runs.iter().all(Option::is_some) {
                let v: Vec<usize> = runs.iter().map(|r| r.unwrap()).collect();
                format!(
                    "{:.0} (min {}, max {})",
                    v.iter().sum::<usize>() as f64 / v.len() as f64,
                    v.iter().min().unwrap(),
                    v.iter().max().unwrap()
                )
            } else {
                format!("{} of 5 met", runs.iter().filter(|r| r.is_some()).count())
            };
            println!(
                "| {label} | {} % | {} | {} | {} | {cm} |",
                tol * 100.0,
                show(a),
                show(b),
                show(c)
            );
        }
    }
}
