//! Measuring a calibration's points: each point's runs (tests x seeds) are run folders of the
//! study runner, `DIR/runs/<test>-s<seed>-<hash12>`, keyed by the resolved job, so that a point
//! measured before (in an earlier stage, or before the calibration was killed) is read back,
//! not run again.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use feldspar_calibrate::{Evaluate, Metric, Needs, Observation};

use crate::error::CliError;
use crate::job::Signals;
use crate::outputs::Summary;
use crate::study::runner::{run_all, write_job, RunnerOptions};
use crate::study::spec::config_hash;
use crate::study::state::{run_state, runs_dir, RunState};

use super::spec::Calibration;

/// What became of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRecord {
    /// Its folder's name under `runs/`.
    pub dir: String,
    /// "ucs" or "bts".
    pub test: String,
    /// The seed.
    pub seed: u64,
    /// Why it failed, if it did.
    pub failure: Option<String>,
}

/// Runs a calibration's points with the study runner.
pub struct RunEvaluator<'a> {
    /// The calibration.
    pub calibration: &'a Calibration,
    /// Its folder.
    pub dir: PathBuf,
    /// The seeds of each point.
    pub seeds: Vec<u64>,
    /// How runs are run.
    pub options: RunnerOptions,
    /// Ctrl-C and SIGTERM.
    pub signals: &'a Signals,
    /// The runs of every point measured, in order (a point's list per evaluation).
    pub runs: Vec<Vec<RunRecord>>,
}

/// The metrics of one seed from its runs' summaries: every metric that the tests in `needs`
/// give, NaN where a run failed (`None`) or its summary lacks the value, so that a failed run
/// counts as a missing value of each metric it would have given.
pub fn seed_metrics(
    needs: Needs,
    ucs: Option<&Summary>,
    bts: Option<&Summary>,
) -> BTreeMap<Metric, f64> {
    let nan = f64::NAN;
    let mut m: BTreeMap<Metric, f64> = Metric::ALL
        .into_iter()
        .filter(|k| {
            let n = k.needs();
            (needs.ucs || !n.ucs) && (needs.bts || !n.bts)
        })
        .map(|k| (k, nan))
        .collect();
    let (ucs, bts) = (ucs.filter(|_| needs.ucs), bts.filter(|_| needs.bts));
    if let Some(u) = ucs {
        m.insert(
            Metric::YoungsModulus,
            u.youngs_modulus_gpa.map_or(nan, |e| e * 1e9),
        );
        m.insert(Metric::PoissonRatio, u.poisson_ratio.unwrap_or(nan));
        m.insert(Metric::Ucs, u.peak_stress_mpa.map_or(nan, |s| s * 1e6));
        m.insert(Metric::StrainAtPeak, u.strain_at_peak.unwrap_or(nan));
        let c = &u.cracks;
        let total = c.total as f64;
        let frac = |n: usize| if c.total > 0 { n as f64 / total } else { nan };
        m.insert(
            Metric::IntragrainCrackFraction,
            frac(c.intragrain_tensile + c.intragrain_shear),
        );
        m.insert(
            Metric::TensileCrackFraction,
            frac(c.intragrain_tensile + c.intergrain_tensile),
        );
    }
    if let Some(b) = bts {
        m.insert(Metric::Bts, b.tensile_strength_mpa.map_or(nan, |s| s * 1e6));
    }
    if let (Some(u), Some(b)) = (m.get(&Metric::Ucs).copied(), m.get(&Metric::Bts).copied()) {
        m.insert(Metric::UcsBtsRatio, u / b);
    }
    m
}

impl RunEvaluator<'_> {
    fn plan(&self, x: &[f64], needs: Needs) -> Result<Vec<RunRecord>, CliError> {
        let runs = runs_dir(&self.dir);
        let mut out = Vec::new();
        for (need, test) in [(needs.ucs, "ucs"), (needs.bts, "bts")] {
            if !need {
                continue;
            }
            for &seed in &self.seeds {
                let config = self.calibration.job(test, x, seed)?;
                let hash = config_hash(&config)?;
                let dir = format!("{test}-s{seed}-{}", &hash[..12]);
                write_job(&runs.join(&dir), &config)?;
                out.push(RunRecord {
                    dir,
                    test: test.to_string(),
                    seed,
                    failure: None,
                });
            }
        }
        Ok(out)
    }
}

fn summary_of(dir: &Path) -> Result<Summary, String> {
    match run_state(dir) {
        RunState::Done(s) => Ok(*s),
        RunState::Failed(f) => Err(f.error),
        other => Err(format!("the run is {}", other.name())),
    }
}

impl Evaluate for RunEvaluator<'_> {
    type Error = CliError;

    fn evaluate(
        &mut self,
        points: &[Vec<f64>],
        needs: Needs,
    ) -> Result<Vec<Observation>, CliError> {
        let mut plans = Vec::new();
        for x in points {
            plans.push(self.plan(x, needs)?);
        }
        let mut dirs: Vec<String> = Vec::new();
        for r in plans.iter().flatten() {
            if !dirs.contains(&r.dir) {
                dirs.push(r.dir.clone());
            }
        }
        let outcome = run_all(
            &self.dir,
            &format!("calibration {} evaluation", self.calibration.name),
            &dirs,
            &self.options,
            self.signals,
        )?;
        if outcome.interrupted || outcome.unfinished > 0 {
            return Err(CliError::Interrupted(format!(
                "the calibration stopped with {} run(s) unfinished; run the same command again to continue (finished runs are kept, the others resume from their checkpoints)",
                outcome.unfinished
            )));
        }
        let runs = runs_dir(&self.dir);
        let mut out = Vec::new();
        for mut plan in plans {
            let mut samples: BTreeMap<Metric, Vec<f64>> = BTreeMap::new();
            for &seed in &self.seeds {
                let mut get = |test: &str| -> Option<Summary> {
                    let r = plan.iter_mut().find(|r| r.test == test && r.seed == seed)?;
                    match summary_of(&runs.join(&r.dir)) {
                        Ok(s) => Some(s),
                        Err(e) => {
                            r.failure = Some(e);
                            None
                        }
                    }
                };
                let u = if needs.ucs { get("ucs") } else { None };
                let b = if needs.bts { get("bts") } else { None };
                let m = seed_metrics(needs, u.as_ref(), b.as_ref());
                for (k, v) in m {
                    samples.entry(k).or_default().push(v);
                }
            }
            self.runs.push(plan);
            out.push(Observation { samples });
        }
        Ok(out)
    }
}
