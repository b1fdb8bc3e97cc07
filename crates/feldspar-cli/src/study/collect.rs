//! Collecting a study: `study.csv` (one row per run), `groups.csv` (per case and test: mean,
//! standard deviation and count of each quantity) and the summary table.

use std::path::Path;

use feldspar_report::csv::{Cell, CsvTable};

use crate::error::CliError;
use crate::outputs::Summary;

use super::state::{run_state, runs_dir, stale_runs, Plan, PlanRun, RunState};

/// The per-run quantities, in column order: (column name, label in tables).
pub const QUANTITIES: [(&str, &str); 18] = [
    ("ucs_mpa", "UCS (MPa)"),
    ("bts_mpa", "BTS (MPa)"),
    ("youngs_modulus_gpa", "E (GPa)"),
    ("poisson_ratio", "Poisson's ratio"),
    ("ucs_bts_ratio", "UCS/BTS"),
    ("strain_at_peak", "strain at peak"),
    ("biaxial_peak_mpa", "biaxial peak (MPa)"),
    ("confining_stress_mpa", "confining stress (MPa)"),
    ("direct_tension_mpa", "direct tensile strength (MPa)"),
    ("crack_initiation_mpa", "crack initiation stress (MPa)"),
    ("crack_damage_mpa", "crack damage stress (MPa)"),
    ("intragrain_tensile", "intragrain tensile cracks"),
    ("intragrain_shear", "intragrain shear cracks"),
    ("intergrain_tensile", "intergrain tensile cracks"),
    ("intergrain_shear", "intergrain shear cracks"),
    ("cracks_total", "cracks"),
    ("steps", "steps"),
    ("wall_seconds", "wall time (s)"),
];

/// Index of a quantity in [`QUANTITIES`].
pub fn q(name: &str) -> usize {
    QUANTITIES
        .iter()
        .position(|(n, _)| *n == name)
        .expect("a known quantity")
}

/// One run's row of `study.csv`.
#[derive(Debug, Clone)]
pub struct Row {
    /// The run as planned.
    pub run: PlanRun,
    /// done, running, failed or pending.
    pub status: String,
    /// The quantities ([`QUANTITIES`] order); `None` where not applicable or not finished.
    pub values: Vec<Option<f64>>,
    /// Particles of the specimen (finished runs).
    pub particles: Option<usize>,
    /// Exit code of a failed run.
    pub exit_code: Option<i32>,
    /// Error of a failed run.
    pub error: String,
}

/// Mean, sample standard deviation and count of one quantity over a group.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Stat {
    /// Mean (None: no values).
    pub mean: Option<f64>,
    /// Sample standard deviation, n - 1 in the denominator (None: fewer than 2 values).
    pub std: Option<f64>,
    /// Number of values.
    pub n: usize,
}

impl Stat {
    /// The statistics of `values`.
    pub fn of(values: &[f64]) -> Stat {
        let n = values.len();
        if n == 0 {
            return Stat::default();
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let std = (n > 1).then(|| {
            (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        });
        Stat {
            mean: Some(mean),
            std,
            n,
        }
    }
}

/// One case and test of `groups.csv`.
#[derive(Debug, Clone)]
pub struct Group {
    /// Index of the case in the plan.
    pub case_index: usize,
    /// "ucs" or "bts".
    pub test: String,
    /// Runs planned.
    pub runs: usize,
    /// Runs finished.
    pub done: usize,
    /// Statistics per quantity ([`QUANTITIES`] order).
    pub stats: Vec<Stat>,
}

/// Everything collected from a study folder.
#[derive(Debug, Clone)]
pub struct Collected {
    /// The plan.
    pub plan: Plan,
    /// One row per planned run, in plan order.
    pub rows: Vec<Row>,
    /// One group per case and test, in plan order.
    pub groups: Vec<Group>,
    /// Run folders that the plan does not name (inputs changed since).
    pub stale: Vec<String>,
}

impl Collected {
    /// The group of case `case` and test `test`.
    pub fn group(&self, case: usize, test: &str) -> Option<&Group> {
        self.groups
            .iter()
            .find(|g| g.case_index == case && g.test == test)
    }
}

fn values_of(s: &Summary) -> Vec<Option<f64>> {
    let c = s.cracks;
    let ucs = (s.test == "ucs").then_some(s.peak_stress_mpa).flatten();
    let bts = (s.test == "bts")
        .then_some(s.tensile_strength_mpa)
        .flatten();
    let biaxial = (s.test == "biaxial").then_some(s.peak_stress_mpa).flatten();
    let tension = (s.test == "tension")
        .then_some(s.tensile_strength_mpa)
        .flatten();
    vec![
        ucs,
        bts,
        s.youngs_modulus_gpa,
        s.poisson_ratio,
        None,
        s.strain_at_peak,
        biaxial,
        s.confining_stress_mpa,
        tension,
        s.crack_initiation_stress_mpa,
        s.crack_damage_stress_mpa,
        Some(c.intragrain_tensile as f64),
        Some(c.intragrain_shear as f64),
        Some(c.intergrain_tensile as f64),
        Some(c.intergrain_shear as f64),
        Some(c.total as f64),
        Some(s.steps as f64),
        Some(s.wall_seconds),
    ]
}

/// Reads the state of every run of the study in `dir`.
pub fn collect(dir: &Path) -> Result<Collected, CliError> {
    let plan = Plan::load(dir)?;
    let runs = runs_dir(dir);
    let mut rows: Vec<Row> = plan
        .runs
        .iter()
        .map(|r| {
            let st = run_state(&runs.join(&r.dir));
            let (values, particles, exit_code, error) = match &st {
                RunState::Done(s) => (values_of(s), Some(s.particles), None, String::new()),
                RunState::Failed(f) => (
                    vec![None; QUANTITIES.len()],
                    None,
                    f.exit_code,
                    f.error.clone(),
                ),
                _ => (vec![None; QUANTITIES.len()], None, None, String::new()),
            };
            Row {
                run: r.clone(),
                status: st.name().to_string(),
                values,
                particles,
                exit_code,
                error,
            }
        })
        .collect();
    // UCS/BTS on each UCS row: over the Brazilian run of the same case and seed
    let (iu, ib, ir) = (q("ucs_mpa"), q("bts_mpa"), q("ucs_bts_ratio"));
    for k in 0..rows.len() {
        if rows[k].run.test != "ucs" {
            continue;
        }
        let Some(u) = rows[k].values[iu] else {
            continue;
        };
        let b = rows.iter().find_map(|o| {
            (o.run.test == "bts"
                && o.run.case_index == rows[k].run.case_index
                && o.run.seed == rows[k].run.seed)
                .then_some(o.values[ib])
                .flatten()
        });
        if let Some(b) = b.filter(|b| *b > 0.0) {
            rows[k].values[ir] = Some(u / b);
        }
    }
    let mut groups = Vec::new();
    for (ci, _) in plan.cases.iter().enumerate() {
        for t in &plan.tests {
            let members: Vec<&Row> = rows
                .iter()
                .filter(|r| r.run.case_index == ci && &r.run.test == t)
                .collect();
            let stats = (0..QUANTITIES.len())
                .map(|k| {
                    let v: Vec<f64> = members.iter().filter_map(|r| r.values[k]).collect();
                    Stat::of(&v)
                })
                .collect();
            groups.push(Group {
                case_index: ci,
                test: t.clone(),
                runs: members.len(),
                done: members.iter().filter(|r| r.status == "done").count(),
                stats,
            });
        }
    }
    let stale = stale_runs(dir, &plan);
    Ok(Collected {
        plan,
        rows,
        groups,
        stale,
    })
}

fn opt(v: Option<f64>) -> Cell {
    v.map_or(Cell::Text(String::new()), Cell::Num)
}

/// The columns of `study.csv`, the varied keys after the seed.
pub fn study_columns(plan: &Plan) -> Vec<String> {
    let mut h: Vec<String> = ["run", "case", "test", "seed"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    h.extend(plan.varied.iter().cloned());
    h.push("status".into());
    h.extend(QUANTITIES.iter().map(|(n, _)| n.to_string()));
    h.extend(["particles", "exit_code", "error", "hash"].map(String::from));
    h
}

/// A varied value as a cell: the TOML text without the quotes of a string.
pub fn value_cell(v: &str) -> String {
    v.strip_prefix('"')
        .and_then(|s| s.strip_suffix('"'))
        .unwrap_or(v)
        .to_string()
}

/// `study.csv` as a table.
pub fn study_table(c: &Collected) -> CsvTable {
    let mut t = CsvTable::new(study_columns(&c.plan));
    for r in &c.rows {
        let mut row: Vec<Cell> = vec![
            Cell::from(r.run.dir.as_str()),
            Cell::from(r.run.case.as_str()),
            Cell::from(r.run.test.as_str()),
            Cell::Int(i64::try_from(r.run.seed).unwrap_or(i64::MAX)),
        ];
        for v in &c.plan.cases[r.run.case_index].values {
            row.push(Cell::Text(value_cell(v)));
        }
        row.push(Cell::from(r.status.as_str()));
        row.extend(r.values.iter().map(|v| opt(*v)));
        row.push(r.particles.map_or(Cell::Text(String::new()), Cell::from));
        row.push(r.exit_code.map_or(Cell::Text(String::new()), Cell::from));
        row.push(Cell::from(r.error.as_str()));
        row.push(Cell::from(r.run.hash.as_str()));
        t.push_row(row);
    }
    t
}

/// `groups.csv` as a table: case, test, the varied keys, runs, done, then `Q_mean`, `Q_std`,
/// `Q_n` for each quantity Q.
pub fn groups_table(c: &Collected) -> CsvTable {
    let mut h: Vec<String> = vec!["case".into(), "test".into()];
    h.extend(c.plan.varied.iter().cloned());
    h.extend(["runs", "done"].map(String::from));
    for (n, _) in QUANTITIES {
        h.extend([format!("{n}_mean"), format!("{n}_std"), format!("{n}_n")]);
    }
    let mut t = CsvTable::new(h);
    for g in &c.groups {
        let case = &c.plan.cases[g.case_index];
        let mut row: Vec<Cell> = vec![Cell::from(case.name.as_str()), Cell::from(g.test.as_str())];
        for v in &case.values {
            row.push(Cell::Text(value_cell(v)));
        }
        row.push(Cell::from(g.runs));
        row.push(Cell::from(g.done));
        for s in &g.stats {
            row.push(opt(s.mean));
            row.push(opt(s.std));
            row.push(Cell::from(s.n));
        }
        t.push_row(row);
    }
    t
}

/// Writes `study.csv` and `groups.csv` into `dir`.
pub fn write_tables(dir: &Path, c: &Collected) -> Result<(), CliError> {
    study_table(c).write(&dir.join("study.csv"))?;
    groups_table(c).write(&dir.join("groups.csv"))?;
    Ok(())
}

/// `mean ± std` with `p` decimals ("-" without values).
pub fn mean_std(s: &Stat, p: usize) -> String {
    match (s.mean, s.std) {
        (Some(m), Some(d)) => format!("{m:.p$} ± {d:.p$}"),
        (Some(m), None) => format!("{m:.p$}"),
        _ => "-".to_string(),
    }
}

/// The summary table printed at the end of a study: one line per case.
pub fn summary_table(c: &Collected) -> String {
    let reference = c.plan.reference.as_ref();
    let has_ref_u = reference.is_some_and(|r| !r.ucs_mpa.is_empty());
    let has_ref_b = reference.is_some_and(|r| !r.bts_mpa.is_empty());
    let w = c
        .plan
        .cases
        .iter()
        .map(|x| x.name.chars().count())
        .max()
        .unwrap_or(4)
        .max(4);
    let mut t = format!(
        "\nstudy {} (mean ± standard deviation over the seeds)\n",
        c.plan.name
    );
    let mut head = format!("  {:<w$}  {:>4}  {:>16}", "case", "n", "UCS (MPa)");
    if has_ref_u {
        head += &format!("  {:>6}", "ref");
    }
    head += &format!("  {:>14}", "BTS (MPa)");
    if has_ref_b {
        head += &format!("  {:>6}", "ref");
    }
    head += &format!(
        "  {:>14}  {:>15}  {:>13}  {:>22}\n",
        "E (GPa)", "nu", "UCS/BTS", "cracks it/is/et/es"
    );
    t += &head;
    let stat = |ci: usize, test: &str, name: &str| {
        c.group(ci, test)
            .map_or(Stat::default(), |g| g.stats[q(name)])
    };
    for (ci, case) in c.plan.cases.iter().enumerate() {
        let n: usize = c
            .groups
            .iter()
            .filter(|g| g.case_index == ci)
            .map(|g| g.done)
            .sum();
        let mut line = format!(
            "  {:<w$}  {:>4}  {:>16}",
            case.name,
            n,
            mean_std(&stat(ci, "ucs", "ucs_mpa"), 1)
        );
        if has_ref_u {
            let v = reference.and_then(|r| r.ucs_mpa.get(&case.name));
            line += &format!("  {:>6}", v.map_or("-".to_string(), |v| format!("{v:.1}")));
        }
        line += &format!("  {:>14}", mean_std(&stat(ci, "bts", "bts_mpa"), 2));
        if has_ref_b {
            let v = reference.and_then(|r| r.bts_mpa.get(&case.name));
            line += &format!("  {:>6}", v.map_or("-".to_string(), |v| format!("{v:.1}")));
        }
        let cracks = [
            "intragrain_tensile",
            "intragrain_shear",
            "intergrain_tensile",
            "intergrain_shear",
        ]
        .iter()
        .map(|k| {
            stat(ci, "ucs", k)
                .mean
                .map_or("-".to_string(), |m| format!("{m:.0}"))
        })
        .collect::<Vec<_>>()
        .join("/");
        line += &format!(
            "  {:>14}  {:>15}  {:>13}  {:>22}\n",
            mean_std(&stat(ci, "ucs", "youngs_modulus_gpa"), 1),
            mean_std(&stat(ci, "ucs", "poisson_ratio"), 3),
            mean_std(&stat(ci, "ucs", "ucs_bts_ratio"), 1),
            cracks
        );
        t += &line;
    }
    let count = |s: &str| c.rows.iter().filter(|r| r.status == s).count();
    t += &format!(
        "runs: {} done, {} running, {} failed, {} pending{}\n",
        count("done"),
        count("running"),
        count("failed"),
        count("pending"),
        if c.stale.is_empty() {
            String::new()
        } else {
            format!(", {} stale (not in the study any more)", c.stale.len())
        }
    );
    if let Some(r) = reference {
        if !r.source.is_empty() {
            t += &format!("ref: {}\n", r.source);
        }
    }
    t += "cracks: UCS means of intragrain tensile / intragrain shear / intergrain tensile / intergrain shear\n";
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics_use_the_sample_deviation() {
        let s = Stat::of(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(s.n, 4);
        assert!((s.mean.unwrap() - 2.5).abs() < 1e-12);
        assert!((s.std.unwrap() - (5.0f64 / 3.0).sqrt()).abs() < 1e-12);
        let one = Stat::of(&[7.0]);
        assert_eq!((one.mean, one.std, one.n), (Some(7.0), None, 1));
        assert_eq!(Stat::of(&[]).n, 0);
        assert_eq!(mean_std(&s, 1), "2.5 ± 1.3");
    }

    #[test]
    fn quoted_values_lose_their_quotes() {
        assert_eq!(value_cell("\"A\""), "A");
        assert_eq!(value_cell("2.5"), "2.5");
    }
}
