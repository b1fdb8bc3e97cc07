//! The calibration loop: per stage the start point, quasi-Newton steps from the physics-based
//! Jacobian, then efficient global optimization until every target of the stage is met or the
//! stage's budget is spent; at the end one evaluation of the result with every test.
//!
//! Every proposal is a deterministic function of the problem (its seed included) and of the
//! values measured before it, so a calibration that is run again from the start with the same
//! measurements proposes the same points: an evaluator that keeps its finished runs (the CLI's
//! run folders, keyed by the resolved job) makes a killed calibration continue where it
//! stopped and end as an uninterrupted one.

use std::collections::BTreeMap;

use egobox_ego::{EgorServiceBuilder, InfillStrategy};
use ndarray::{Array2, ArrayView1};
use serde::{Deserialize, Serialize};

use crate::model::{Method, Metric, Needs, Problem};
use crate::newton::{step, Jacobian};

/// The per-seed values of the metrics measured at one point.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    /// For each metric measured, one value per seed (SI).
    pub samples: BTreeMap<Metric, Vec<f64>>,
}

/// A mean over seeds with its standard error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// The mean (SI).
    pub mean: f64,
    /// The standard error of the mean, s / sqrt(n) (0 for one seed).
    pub standard_error: f64,
    /// The number of seeds.
    pub n: usize,
}

impl Estimate {
    /// The mean and standard error of `values` (none if empty or not all finite).
    pub fn of(values: &[f64]) -> Option<Estimate> {
        if values.is_empty() || values.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let n = values.len();
        let mean = values.iter().sum::<f64>() / n as f64;
        let se = if n > 1 {
            let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            (var / n as f64).sqrt()
        } else {
            0.0
        };
        Some(Estimate {
            mean,
            standard_error: se,
            n,
        })
    }
}

/// How a point was proposed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// The stage's start (the base job, or where the stage before ended).
    Start,
    /// A quasi-Newton step.
    Newton,
    /// A point added so that the surrogate has enough points to start from.
    Design,
    /// Proposed by the global optimizer.
    Global,
    /// The result, measured with every test.
    Final,
}

impl Phase {
    /// Its name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Start => "start",
            Phase::Newton => "newton",
            Phase::Design => "design",
            Phase::Global => "global",
            Phase::Final => "final",
        }
    }
}

/// One evaluated point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Its number, from 1.
    pub index: usize,
    /// The stage it belongs to (index; the final check has the last stage's).
    pub stage: usize,
    /// How it was proposed.
    pub phase: Phase,
    /// A value per parameter (SI or factor).
    pub x: Vec<f64>,
    /// Per target of the problem, the estimate measured (none: its test was not run).
    pub estimates: Vec<Option<Estimate>>,
    /// The stage's objective, sum over its targets of (relative error / tolerance)^2.
    pub objective: f64,
    /// Whether every target of its stage is within its tolerance.
    pub met: bool,
}

/// How a stage ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageOutcome {
    /// The stage's name.
    pub name: String,
    /// Evaluations it spent.
    pub evaluations: usize,
    /// The number of its best evaluation.
    pub best: usize,
    /// Whether its targets were all met.
    pub converged: bool,
}

/// The result of a calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// Every evaluation, in order.
    pub history: Vec<Evaluation>,
    /// Per stage.
    pub stages: Vec<StageOutcome>,
    /// The calibrated point.
    pub x: Vec<f64>,
    /// Its evaluation with every test.
    pub last: Evaluation,
    /// Whether every target is met there.
    pub converged: bool,
}

/// Measures points. `points` are full parameter vectors; `needs` says which tests to run.
/// Returns one observation per point, in order.
pub trait Evaluate {
    /// Why an evaluation could not finish (interrupted, a run failed, ...).
    type Error;
    /// Measures the points.
    fn evaluate(
        &mut self,
        points: &[Vec<f64>],
        needs: Needs,
    ) -> Result<Vec<Observation>, Self::Error>;
}

/// The estimates of every target, and the objective and verdict over `targets`.
fn score(
    problem: &Problem,
    obs: &Observation,
    targets: &[usize],
) -> (Vec<Option<Estimate>>, f64, bool) {
    let est: Vec<Option<Estimate>> = problem
        .targets
        .iter()
        .map(|t| obs.samples.get(&t.metric).and_then(|v| Estimate::of(v)))
        .collect();
    let mut objective = 0.0;
    let mut met = true;
    for &k in targets {
        let t = &problem.targets[k];
        match est[k] {
            Some(e) => {
                let z = t.relative_error(e.mean) / t.tolerance;
                objective += z * z;
                met &= t.met(e.mean);
            }
            None => {
                objective = f64::INFINITY;
                met = false;
            }
        }
    }
    (est, objective, met)
}

/// Residuals ln(m/t) of a stage's targets at an evaluation (none where a mean is not positive).
fn residuals(problem: &Problem, ev: &Evaluation, targets: &[usize]) -> Option<Vec<f64>> {
    targets
        .iter()
        .map(|&k| {
            let m = ev.estimates[k]?.mean;
            (m > 0.0).then(|| (m / problem.targets[k].value).ln())
        })
        .collect()
}

/// The finite-difference step in search coordinates when the Jacobian is measured (ln 1.25:
/// a factor of 1.25 on a log-scale parameter), at most a quarter of the range.
pub const FD_STEP: f64 = 0.223_143_551_314_209_7;

struct Run<'a, E: Evaluate> {
    problem: &'a Problem,
    eval: &'a mut E,
    history: Vec<Evaluation>,
    on_evaluation: &'a mut dyn FnMut(&Evaluation),
}

impl<E: Evaluate> Run<'_, E> {
    fn measure(
        &mut self,
        stage: usize,
        targets: &[usize],
        points: Vec<(Vec<f64>, Phase)>,
    ) -> Result<Vec<usize>, E::Error> {
        let needs = self.problem.needs(targets);
        let xs: Vec<Vec<f64>> = points.iter().map(|(x, _)| x.clone()).collect();
        let obs = self.eval.evaluate(&xs, needs)?;
        let mut out = Vec::new();
        for ((x, phase), o) in points.into_iter().zip(obs) {
            let (estimates, objective, met) = score(self.problem, &o, targets);
            let ev = Evaluation {
                index: self.history.len() + 1,
                stage,
                phase,
                x,
                estimates,
                objective,
                met,
            };
            (self.on_evaluation)(&ev);
            self.history.push(ev);
            out.push(self.history.len() - 1);
        }
        Ok(out)
    }
}

/// Runs a calibration. `on_evaluation` sees every evaluation as it is recorded.
pub fn calibrate<E: Evaluate>(
    problem: &Problem,
    eval: &mut E,
    on_evaluation: &mut dyn FnMut(&Evaluation),
) -> Result<Outcome, E::Error> {
    let mut run = Run {
        problem,
        eval,
        history: Vec::new(),
        on_evaluation,
    };
    let mut x = problem.start();
    let mut stages = Vec::new();
    for (si, stage) in problem.stages.iter().enumerate() {
        let (best, spent) = run_stage(&mut run, si, &x)?;
        x = run.history[best].x.clone();
        stages.push(StageOutcome {
            name: stage.name.clone(),
            evaluations: spent,
            best: run.history[best].index,
            converged: run.history[best].met,
        });
    }
    let all: Vec<usize> = (0..problem.targets.len()).collect();
    let last_stage = problem.stages.len().saturating_sub(1);
    let k = run.measure(last_stage, &all, vec![(x.clone(), Phase::Final)])?[0];
    let last = run.history[k].clone();
    Ok(Outcome {
        converged: last.met,
        history: run.history,
        stages,
        x,
        last,
    })
}

fn best_of(history: &[Evaluation], idx: &[usize]) -> usize {
    *idx.iter()
        .min_by(|&&a, &&b| history[a].objective.total_cmp(&history[b].objective))
        .expect("a stage has evaluations")
}

/// One stage; returns the index of its best evaluation and the evaluations spent.
fn run_stage<E: Evaluate>(
    run: &mut Run<'_, E>,
    si: usize,
    x0: &[f64],
) -> Result<(usize, usize), E::Error> {
    let problem = run.problem;
    let stage = &problem.stages[si];
    let targets = &stage.targets;
    let free = &stage.parameters;
    let budget = stage.budget.max(1);
    let mut mine: Vec<usize> = run.measure(si, targets, vec![(x0.to_vec(), Phase::Start)])?;
    let coords = |x: &[f64]| -> Vec<f64> {
        free.iter()
            .map(|&p| problem.parameters[p].to_coord(x[p]))
            .collect()
    };
    let point = |base: &[f64], u: &[f64]| -> Vec<f64> {
        let mut x = base.to_vec();
        for (j, &p) in free.iter().enumerate() {
            let par = &problem.parameters[p];
            let (lo, hi) = par.coord_bounds();
            x[p] = par.from_coord(u[j].clamp(lo, hi));
        }
        x
    };
    let done = |run: &Run<'_, E>, mine: &[usize]| {
        mine.iter().any(|&k| run.history[k].met) || mine.len() >= budget
    };

    // quasi-Newton steps from the physics-based Jacobian
    let mut jac = Jacobian::zeros(targets.len(), free.len());
    for (i, &k) in targets.iter().enumerate() {
        for (j, &p) in free.iter().enumerate() {
            let s = problem.parameters[p]
                .sensitivity(problem.targets[k].metric, problem.stiffness_ratio);
            jac.set(i, j, s);
        }
    }
    let weights: Vec<f64> = targets
        .iter()
        .map(|&k| 1.0 / problem.targets[k].tolerance)
        .collect();
    let mut current = mine[0];
    let mut steps = 0;
    let mut refreshed = false;
    while !done(run, &mine) && steps < problem.newton_steps {
        let ev = &run.history[current];
        let Some(r) = residuals(problem, ev, targets) else {
            break;
        };
        let u = coords(&ev.x);
        let du = step(&jac, &r, &weights, 1e-6, 2f64.ln());
        let x_new = point(
            &ev.x,
            &u.iter().zip(&du).map(|(a, b)| a + b).collect::<Vec<_>>(),
        );
        let du_taken: Vec<f64> = coords(&x_new).iter().zip(&u).map(|(a, b)| a - b).collect();
        if du_taken.iter().all(|d| d.abs() < 1e-9) {
            break;
        }
        steps += 1;
        let k = run.measure(si, targets, vec![(x_new, Phase::Newton)])?[0];
        mine.push(k);
        let improved = run.history[k].objective < run.history[current].objective;
        if let Some(r_new) = residuals(problem, &run.history[k], targets) {
            let dr: Vec<f64> = r_new.iter().zip(&r).map(|(a, b)| a - b).collect();
            jac.broyden(&du_taken, &dr);
        }
        if improved {
            current = k;
            continue;
        }
        // the step failed: the Jacobian is wrong in a direction the steps have not explored
        // (Broyden's update only learns along the steps taken). Measure it once by finite
        // differences along every parameter from the best point, then step again.
        if refreshed || mine.len() + free.len() > budget {
            break;
        }
        refreshed = true;
        let base = run.history[current].x.clone();
        let u0 = coords(&base);
        let mut axis = Vec::new();
        let mut moves = Vec::new();
        for j in 0..free.len() {
            let (lo, hi) = problem.parameters[free[j]].coord_bounds();
            let h = FD_STEP.min(0.25 * (hi - lo));
            let mut uj = u0.clone();
            uj[j] = if u0[j] + h <= hi {
                u0[j] + h
            } else {
                u0[j] - h
            };
            moves.push(uj[j] - u0[j]);
            axis.push((point(&base, &uj), Phase::Design));
        }
        let ks = run.measure(si, targets, axis)?;
        mine.extend(&ks);
        let Some(r0) = residuals(problem, &run.history[current], targets) else {
            break;
        };
        for (j, &kj) in ks.iter().enumerate() {
            if let Some(rj) = residuals(problem, &run.history[kj], targets) {
                for i in 0..targets.len() {
                    jac.set(i, j, (rj[i] - r0[i]) / moves[j]);
                }
            }
        }
        if let Some(&kb) = ks
            .iter()
            .filter(|&&kj| run.history[kj].objective < run.history[current].objective)
            .min_by(|&&a, &&b| {
                run.history[a]
                    .objective
                    .total_cmp(&run.history[b].objective)
            })
        {
            current = kb;
        }
    }

    // global optimization over the stage's parameters
    if problem.method == Method::Ego && !done(run, &mine) {
        let n = free.len();
        let mut limits = Array2::<f64>::zeros((n, 2));
        for (j, &p) in free.iter().enumerate() {
            let (lo, hi) = problem.parameters[p].coord_bounds();
            limits[[j, 0]] = lo;
            limits[[j, 1]] = hi;
        }
        let base = run.history[current].x.clone();
        // enough points for a surrogate: the best one moved by a quarter of each range
        let mut design = Vec::new();
        let need = (n + 1).saturating_sub(mine.len());
        let ub = coords(&base);
        for j in 0..n {
            if design.len() >= need {
                break;
            }
            let (lo, hi) = (limits[[j, 0]], limits[[j, 1]]);
            let mut u = ub.clone();
            let d = 0.25 * (hi - lo);
            u[j] = if u[j] + d <= hi { u[j] + d } else { u[j] - d };
            design.push((point(&base, &u), Phase::Design));
        }
        if !design.is_empty() {
            let room = budget.saturating_sub(mine.len());
            design.truncate(room);
            mine.extend(run.measure(si, targets, design)?);
        }
        let batch = problem.batch.max(1);
        let ego = EgorServiceBuilder::optimize()
            .configure(|c| {
                c.infill_strategy(InfillStrategy::LogEI)
                    .seed(problem.seed.wrapping_add(si as u64))
                    .configure_qei(|q| q.batch(batch))
            })
            .min_within(&limits)
            .expect("bounds were checked: lo < hi, finite");
        while !done(run, &mine) {
            let usable: Vec<usize> = mine
                .iter()
                .copied()
                .filter(|&k| run.history[k].objective.is_finite())
                .collect();
            let mut xd = Array2::<f64>::zeros((usable.len(), n));
            let mut yd = Array2::<f64>::zeros((usable.len(), 1));
            for (row, &k) in usable.iter().enumerate() {
                for (j, u) in coords(&run.history[k].x).into_iter().enumerate() {
                    xd[[row, j]] = u;
                }
                yd[[row, 0]] = run.history[k].objective.ln_1p();
            }
            let proposals = ego.suggest(&xd, &yd);
            let room = budget - mine.len();
            let mut points: Vec<(Vec<f64>, Phase)> = Vec::new();
            for row in proposals.rows() {
                let u: Vec<f64> = ArrayView1::to_vec(&row);
                let x = point(&base, &u);
                // a point measured before (the surrogate's belief has settled there) is not
                // measured again: the seeds are the same, so the values would be too
                let seen = mine
                    .iter()
                    .map(|&k| &run.history[k].x)
                    .chain(points.iter().map(|(p, _)| p))
                    .any(|y| same_point(problem, free, y, &x));
                if !seen && points.len() < room {
                    points.push((x, Phase::Global));
                }
            }
            if points.is_empty() {
                break;
            }
            mine.extend(run.measure(si, targets, points)?);
        }
    }
    let spent = mine.len();
    Ok((best_of(&run.history, &mine), spent))
}

/// Whether two points coincide in the stage's coordinates to within 1e-4 of each range.
fn same_point(problem: &Problem, free: &[usize], a: &[f64], b: &[f64]) -> bool {
    free.iter().all(|&p| {
        let par = &problem.parameters[p];
        let (lo, hi) = par.coord_bounds();
        (par.to_coord(a[p]) - par.to_coord(b[p])).abs() <= 1e-4 * (hi - lo)
    })
}
