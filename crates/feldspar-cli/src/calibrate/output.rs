//! What a calibration writes: calibration.json, history.csv, calibrated-<test>.toml, figures and
//! report.html (docs/calibration.md).

use std::fmt::Write as _;
use std::path::Path;

use base64::Engine as _;
use feldspar_calibrate::{Binding, Estimate, Evaluation, Observation, Outcome};
use feldspar_report::csv::CsvTable;
use feldspar_report::plots::{line_plot, PlotAxes, Series};
use serde::Serialize;

use crate::error::{io_error, CliError};

use super::evaluate::RunRecord;
use super::spec::{short, Calibration};

/// The result file.
pub const CALIBRATION_JSON: &str = "calibration.json";
/// The table of evaluations.
pub const HISTORY_CSV: &str = "history.csv";

/// The result measured on the validation seeds.
#[derive(Debug, Clone, Serialize)]
pub struct Validation {
    /// The seeds.
    pub seeds: Vec<u64>,
    /// Per target.
    pub targets: Vec<TargetResult>,
    /// Whether every target is met there.
    pub met: bool,
}

impl Validation {
    /// The targets' estimates from an observation on the validation seeds.
    pub fn of(cal: &Calibration, obs: &Observation) -> Validation {
        let targets: Vec<TargetResult> = cal
            .problem
            .targets
            .iter()
            .map(|t| {
                let e = obs.samples.get(&t.metric).and_then(|v| Estimate::of(v));
                TargetResult::new(t, e)
            })
            .collect();
        Validation {
            seeds: cal.validation_seeds.clone(),
            met: targets.iter().all(|t| t.met),
            targets,
        }
    }
}

/// A target and what was measured (SI).
#[derive(Debug, Clone, Serialize)]
pub struct TargetResult {
    /// The metric's name.
    pub name: String,
    /// The laboratory value.
    pub target: f64,
    /// The relative tolerance.
    pub tolerance: f64,
    /// The mean over seeds (null: not measured, or a run failed).
    pub mean: Option<f64>,
    /// Its standard error.
    pub standard_error: Option<f64>,
    /// The seeds.
    pub n: usize,
    /// (mean - target)/target.
    pub relative_error: Option<f64>,
    /// Whether it is within the tolerance.
    pub met: bool,
}

impl TargetResult {
    fn new(t: &feldspar_calibrate::Target, e: Option<Estimate>) -> TargetResult {
        TargetResult {
            name: t.metric.name().to_string(),
            target: t.value,
            tolerance: t.tolerance,
            mean: e.map(|e| e.mean),
            standard_error: e.map(|e| e.standard_error),
            n: e.map_or(0, |e| e.n),
            relative_error: e.map(|e| t.relative_error(e.mean)),
            met: e.is_some_and(|e| t.met(e.mean)),
        }
    }
}

#[derive(Serialize)]
struct ParameterResult {
    name: String,
    value: f64,
    start: f64,
    lo: f64,
    hi: f64,
    log: bool,
    /// The keys it sets and the values they get.
    keys: Vec<(String, f64)>,
}

#[derive(Serialize)]
struct FailedRun {
    evaluation: usize,
    run: String,
    error: String,
}

#[derive(Serialize)]
struct CalibrationJson<'a> {
    name: &'a str,
    description: &'a str,
    source: &'a str,
    version: &'a str,
    method: &'a str,
    seeds: &'a [u64],
    converged: bool,
    evaluations: usize,
    stages: &'a [feldspar_calibrate::StageOutcome],
    parameters: Vec<ParameterResult>,
    overrides: Vec<String>,
    targets: Vec<TargetResult>,
    validation: Option<&'a Validation>,
    failed_runs: Vec<FailedRun>,
    history: &'a [Evaluation],
}

/// history.csv: one row per evaluation (parameters, each target's mean, standard error and
/// relative error, the objective), written after every evaluation.
pub fn write_history(
    dir: &Path,
    cal: &Calibration,
    history: &[Evaluation],
) -> Result<(), CliError> {
    let mut header = vec!["evaluation".to_string(), "stage".into(), "phase".into()];
    header.extend(cal.problem.parameters.iter().map(|p| p.name.clone()));
    for t in &cal.problem.targets {
        let n = t.metric.name();
        header.push(format!("{n}_mean"));
        header.push(format!("{n}_se"));
        header.push(format!("{n}_rel_error"));
    }
    header.push("objective".into());
    header.push("stage_met".into());
    let mut table = CsvTable::new(header);
    for ev in history {
        let mut row = vec![
            ev.index.to_string(),
            cal.problem.stages[ev.stage].name.clone(),
            ev.phase.name().to_string(),
        ];
        row.extend(ev.x.iter().map(|v| feldspar_config::toml_number(*v)));
        for (t, e) in cal.problem.targets.iter().zip(&ev.estimates) {
            match e {
                Some(e) => {
                    row.push(feldspar_config::toml_number(e.mean));
                    row.push(feldspar_config::toml_number(e.standard_error));
                    row.push(format!("{:.5}", t.relative_error(e.mean)));
                }
                None => row.extend([String::new(), String::new(), String::new()]),
            }
        }
        row.push(if ev.objective.is_finite() {
            format!("{:.6}", ev.objective)
        } else {
            String::new()
        });
        row.push(ev.met.to_string());
        table.push_row(row);
    }
    table.write(&dir.join(HISTORY_CSV))?;
    Ok(())
}

/// The job file of `test` at the result, every key spelled out, with a header that says
/// where it came from.
fn calibrated_job(cal: &Calibration, test: &str, x: &[f64]) -> Result<String, CliError> {
    let seed = cal.seeds[0];
    let config = cal.job(test, x, seed)?;
    let mut s = format!(
        "# Feldspar job: {test} with the parameters of calibration {:?} (feldspar calibrate {}).\n\
         # Calibrated parameters: {}\n\
         # The calibration's seeds were {:?}; change `seed` for other realizations.\n",
        cal.name,
        cal.source,
        cal.describe(x),
        cal.seeds
    );
    for o in super::spec::overrides(cal.problem.settings(x)) {
        let _ = writeln!(s, "#   {o}");
    }
    s.push('\n');
    s.push_str(&config.to_toml_string());
    Ok(s)
}

/// Writes every output; returns the names written.
pub fn write_all(
    dir: &Path,
    cal: &Calibration,
    outcome: &Outcome,
    validation: Option<&Validation>,
    runs: &[Vec<RunRecord>],
) -> Result<Vec<String>, CliError> {
    let mut written = Vec::new();
    write_history(dir, cal, &outcome.history)?;
    written.push(HISTORY_CSV.to_string());
    let parameters = cal
        .problem
        .parameters
        .iter()
        .zip(&outcome.x)
        .map(|(p, &v)| ParameterResult {
            name: p.name.clone(),
            value: v,
            start: p.start,
            lo: p.lo,
            hi: p.hi,
            log: p.log,
            keys: match &p.binding {
                Binding::Key { key } => vec![(key.clone(), v)],
                Binding::Scale { keys } => keys.iter().map(|(k, b)| (k.clone(), b * v)).collect(),
            },
        })
        .collect();
    let targets: Vec<TargetResult> = cal
        .problem
        .targets
        .iter()
        .zip(&outcome.last.estimates)
        .map(|(t, e)| TargetResult::new(t, *e))
        .collect();
    let failed_runs = runs
        .iter()
        .enumerate()
        .flat_map(|(i, rs)| {
            rs.iter().filter_map(move |r| {
                r.failure.as_ref().map(|e| FailedRun {
                    evaluation: i + 1,
                    run: r.dir.clone(),
                    error: e.clone(),
                })
            })
        })
        .collect();
    let json = CalibrationJson {
        name: &cal.name,
        description: &cal.description,
        source: &cal.source,
        version: env!("CARGO_PKG_VERSION"),
        method: cal.problem.method.name(),
        seeds: &cal.seeds,
        converged: outcome.converged,
        evaluations: outcome.history.len(),
        stages: &outcome.stages,
        parameters,
        overrides: super::spec::overrides(cal.problem.settings(&outcome.x)),
        targets,
        validation,
        failed_runs,
        history: &outcome.history,
    };
    let text = serde_json::to_string_pretty(&json).expect("plain data");
    feldspar_report::atomic::write_atomic(&dir.join(CALIBRATION_JSON), text.as_bytes())?;
    written.push(CALIBRATION_JSON.to_string());
    for b in &cal.bases {
        let name = format!("calibrated-{}.toml", b.test);
        let t = calibrated_job(cal, &b.test, &outcome.x)?;
        feldspar_report::atomic::write_atomic(&dir.join(&name), t.as_bytes())?;
        written.push(name);
    }
    let figures = write_figures(dir, cal, &outcome.history)?;
    written.extend(figures.iter().map(|(f, _)| f.clone()));
    let html = report_html(dir, cal, outcome, validation, &figures)?;
    feldspar_report::atomic::write_atomic(&dir.join("report.html"), html.as_bytes())?;
    written.push("report.html".into());
    Ok(written)
}

/// figures/convergence.png and figures/parameter-<name>.png; returns (path, caption).
fn write_figures(
    dir: &Path,
    cal: &Calibration,
    history: &[Evaluation],
) -> Result<Vec<(String, String)>, CliError> {
    let fig = dir.join("figures");
    std::fs::create_dir_all(&fig).map_err(|e| io_error(&fig, e))?;
    let mut out = Vec::new();
    let lg = |o: f64| {
        if o.is_finite() {
            (o.max(1e-6)).log10()
        } else {
            f64::NAN
        }
    };
    // convergence: every evaluation's objective and the best so far, per stage
    let mut series = Vec::new();
    for (si, st) in cal.problem.stages.iter().enumerate() {
        let evs: Vec<&Evaluation> = history
            .iter()
            .filter(|e| e.stage == si && e.phase != feldspar_calibrate::Phase::Final)
            .collect();
        if evs.is_empty() {
            continue;
        }
        let x: Vec<f64> = evs.iter().map(|e| e.index as f64).collect();
        let y: Vec<f64> = evs.iter().map(|e| lg(e.objective)).collect();
        let mut best = f64::INFINITY;
        let yb: Vec<f64> = evs
            .iter()
            .map(|e| {
                best = best.min(e.objective);
                lg(best)
            })
            .collect();
        series.push(Series::new(
            format!("{}: each evaluation", st.name),
            x.clone(),
            y,
        ));
        series.push(Series::new(format!("{}: best so far", st.name), x, yb));
    }
    let met = Series::new(
        "met (objective 1 = every target at its tolerance)",
        vec![1.0, history.len().max(2) as f64],
        vec![0.0, 0.0],
    );
    series.push(met);
    let p = fig.join("convergence.png");
    line_plot(
        &p,
        &format!("Calibration {}: objective per evaluation", cal.name),
        &PlotAxes::new(
            "evaluation",
            "log10 objective  (sum of (relative error / tolerance)^2)",
        ),
        &series,
    )?;
    out.push((
        "figures/convergence.png".to_string(),
        "The objective of each evaluation and the best so far, per stage (below 0: every target of the stage within its tolerance).".to_string(),
    ));
    for (j, p) in cal.problem.parameters.iter().enumerate() {
        let mut series = Vec::new();
        for (si, st) in cal.problem.stages.iter().enumerate() {
            let mut x = Vec::new();
            let mut y = Vec::new();
            for e in history
                .iter()
                .filter(|e| e.stage == si && e.phase != feldspar_calibrate::Phase::Final)
            {
                x.push(e.x[j]);
                y.push(lg(e.objective));
                x.push(f64::NAN);
                y.push(f64::NAN);
            }
            if !x.is_empty() {
                series.push(Series::new(st.name.clone(), x, y));
            }
        }
        let name = format!(
            "figures/parameter-{}.png",
            crate::study::spec::folder_safe(&p.name)
        );
        line_plot(
            &dir.join(&name),
            &format!("{} against the objective", p.name),
            &PlotAxes::new(
                match &p.binding {
                    Binding::Key { key } => key.clone(),
                    Binding::Scale { .. } => format!("{} (factor on the base values)", p.name),
                },
                "log10 objective",
            ),
            &series,
        )?;
        out.push((
            name,
            format!("Each evaluation's objective against {}, per stage.", p.name),
        ));
    }
    Ok(out)
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn report_html(
    dir: &Path,
    cal: &Calibration,
    outcome: &Outcome,
    validation: Option<&Validation>,
    figures: &[(String, String)],
) -> Result<String, CliError> {
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>Feldspar calibration {}</title>\n<style>\nbody{{font-family:sans-serif;margin:2em auto;max-width:1300px;color:#222}}\ntable{{border-collapse:collapse;margin:1em 0;font-size:0.9em}}\nth,td{{border:1px solid #bbb;padding:3px 7px;text-align:right}}\nth{{background:#eee}}\ntd.t{{text-align:left}}\nimg{{max-width:100%}}\npre{{background:#f6f6f6;padding:1em;overflow-x:auto}}\n.miss{{color:#a00}}\n</style>\n</head>\n<body>\n<h1>Calibration {}</h1>\n<p>{}</p>\n<p>{} after {} evaluations, method {}, seeds {:?}. Feldspar {}.</p>\n",
        esc(&cal.name),
        esc(&cal.name),
        esc(&cal.description),
        if outcome.converged { "<b>Every target met</b>" } else { "<b class=\"miss\">Not every target met</b>" },
        outcome.history.len(),
        cal.problem.method.name(),
        cal.seeds,
        env!("CARGO_PKG_VERSION")
    );
    h.push_str("<h2>Targets</h2>\n<table><tr><th>target</th><th>laboratory</th><th>tolerance</th><th>calibrated (mean &plusmn; s.e.)</th><th>error</th>");
    if validation.is_some() {
        h.push_str("<th>validation seeds</th><th>error</th>");
    }
    h.push_str("</tr>\n");
    for (k, t) in cal.problem.targets.iter().enumerate() {
        let (f, unit) = t.metric.display_unit();
        let cell = |e: Option<Estimate>| match e {
            Some(e) => (
                format!(
                    "{} &plusmn; {} {unit}",
                    short(e.mean * f),
                    short(e.standard_error * f)
                ),
                format!(
                    "<td class=\"{}\">{:+.1} %</td>",
                    if t.met(e.mean) { "" } else { "miss" },
                    100.0 * t.relative_error(e.mean)
                ),
            ),
            None => ("not measured".into(), "<td></td>".into()),
        };
        let (a, b) = cell(outcome.last.estimates[k]);
        let _ = write!(
            h,
            "<tr><td class=\"t\">{}</td><td>{} {unit}</td><td>{} %</td><td>{a}</td>{b}",
            t.metric.name(),
            short(t.value * f),
            short(100.0 * t.tolerance)
        );
        if let Some(v) = validation {
            let r = &v.targets[k];
            let e = r.mean.map(|m| Estimate {
                mean: m,
                standard_error: r.standard_error.unwrap_or(0.0),
                n: r.n,
            });
            let (a, b) = cell(e);
            let _ = write!(h, "<td>{a}</td>{b}");
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n<h2>Parameters</h2>\n<table><tr><th>parameter</th><th>start</th><th>bounds</th><th>calibrated</th><th>keys</th></tr>\n");
    for (p, v) in cal.problem.parameters.iter().zip(&outcome.x) {
        let keys = match &p.binding {
            Binding::Key { key } => key.clone(),
            Binding::Scale { keys } => keys
                .iter()
                .map(|(k, b)| format!("{k} = {}", short(b * v)))
                .collect::<Vec<_>>()
                .join("<br>"),
        };
        let _ = writeln!(
            h,
            "<tr><td class=\"t\">{}</td><td>{}</td><td>[{}, {}]</td><td>{}</td><td class=\"t\">{keys}</td></tr>",
            esc(&p.name),
            short(p.start),
            short(p.lo),
            short(p.hi),
            short(*v)
        );
    }
    h.push_str("</table>\n<h2>Stages</h2>\n<table><tr><th>stage</th><th>evaluations</th><th>best</th><th>met</th></tr>\n");
    for s in &outcome.stages {
        let _ = writeln!(
            h,
            "<tr><td class=\"t\">{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(&s.name),
            s.evaluations,
            s.best,
            if s.converged {
                "yes"
            } else {
                "<span class=\"miss\">no</span>"
            }
        );
    }
    h.push_str("</table>\n<h2>Figures</h2>\n");
    for (f, caption) in figures {
        let p = dir.join(f);
        let bytes = std::fs::read(&p).map_err(|e| io_error(&p, e))?;
        let _ = writeln!(
            h,
            "<figure><img alt=\"{f}\" src=\"data:image/png;base64,{}\"><figcaption>{} ({f})</figcaption></figure>",
            base64::engine::general_purpose::STANDARD.encode(&bytes),
            esc(caption)
        );
    }
    let _ = write!(
        h,
        "<h2>History</h2>\n<p>Every evaluation is a row of {HISTORY_CSV}; the result and the history are in {CALIBRATION_JSON}; the calibrated jobs are calibrated-*.toml.</p>\n<h2>Calibration file</h2>\n<pre>{}</pre>\n</body>\n</html>\n",
        esc(&cal.text)
    );
    Ok(h)
}

/// The final table: each target's laboratory value, the calibrated mean and error (and on the
/// validation seeds), then each parameter's value.
pub fn summary_table(
    cal: &Calibration,
    outcome: &Outcome,
    validation: Option<&Validation>,
) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\ncalibration {}: {} after {} evaluations",
        cal.name,
        if outcome.converged {
            "every target met"
        } else {
            "NOT every target met"
        },
        outcome.history.len()
    );
    let _ = writeln!(
        s,
        "  {:<26} {:>12} {:>7} {:>22} {:>8}{}",
        "target",
        "laboratory",
        "tol",
        "calibrated (mean+-se)",
        "error",
        if validation.is_some() {
            format!(" {:>22} {:>8}", "validation seeds", "error")
        } else {
            String::new()
        }
    );
    for (k, t) in cal.problem.targets.iter().enumerate() {
        let (f, unit) = t.metric.display_unit();
        let fmt = |m: Option<f64>, se: Option<f64>| match m {
            Some(m) => (
                format!(
                    "{} +- {} {unit}",
                    short(m * f),
                    short(se.unwrap_or(0.0) * f)
                ),
                format!("{:+.1} %", 100.0 * t.relative_error(m)),
            ),
            None => ("-".into(), "-".into()),
        };
        let e = outcome.last.estimates[k];
        let (a, b) = fmt(e.map(|e| e.mean), e.map(|e| e.standard_error));
        let _ = write!(
            s,
            "  {:<26} {:>12} {:>7} {:>22} {:>8}",
            t.metric.name(),
            format!("{} {unit}", short(t.value * f)),
            format!("{} %", short(100.0 * t.tolerance)),
            a,
            b
        );
        if let Some(v) = validation {
            let r = &v.targets[k];
            let (a, b) = fmt(r.mean, r.standard_error);
            let _ = write!(s, " {a:>22} {b:>8}");
        }
        s.push('\n');
    }
    for (p, v) in cal.problem.parameters.iter().zip(&outcome.x) {
        let _ = writeln!(
            s,
            "  parameter {:<16} {} (start {}, bounds [{}, {}])",
            p.name,
            short(*v),
            short(p.start),
            short(p.lo),
            short(p.hi)
        );
    }
    s
}
