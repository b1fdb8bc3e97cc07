//! `feldspar calibrate`: micro-parameters from laboratory values, automatically
//! (docs/calibration.md).
//!
//! * [`spec`]: the calibration file and its validation (before any run starts);
//! * [`evaluate`]: a point's runs as run folders of the study runner (kept, so a killed
//!   calibration continues where it stopped);
//! * [`output`]: calibration.json, history.csv, the calibrated job files, figures and
//!   report.html.
//!
//! The optimizer itself (targets, parameters, first guess, quasi-Newton steps, efficient
//! global optimization) is the library `feldspar_calibrate`.

pub mod evaluate;
pub mod examples;
pub mod output;
pub mod spec;

use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};
use feldspar_calibrate::{calibrate, Evaluation, Phase};

use crate::error::{io_error, CliError};
use crate::job::Signals;
use crate::study::runner::RunnerOptions;
use crate::study::state::{lock_pid, process_alive, runs_dir};

use self::evaluate::RunEvaluator;
use self::spec::{short, Calibration};

/// The copy of the calibration file in its folder.
pub const CALIBRATION_COPY: &str = "calibration.toml";
/// The lock of a calibration folder.
const LOCK: &str = ".calibration.lock";

/// The long help of `feldspar calibrate`.
pub const CALIBRATE_ABOUT: &str = "\
Calibrates micro-parameters to laboratory values: finds the values of the free parameters of a
calibration file (TOML; `feldspar calibrate example` lists the built-in ones) for which the mean
over seeds of each target (E, nu, UCS, BTS, UCS/BTS, strain at peak, crack fractions) is within
its tolerance. Every key, bound and target is checked before any run starts; a bad file prints
one line `error: FILE: key KEY: ...` and exits with code 2.

Method (docs/calibration.md): stage by stage (e.g. the elastic targets with the stiffnesses,
then the strengths with the bond strengths), from the base job's values: quasi-Newton steps in
log space whose first Jacobian comes from closed forms (E in proportion to the moduli, nu from
the lattice formula, strengths in proportion to the bond strengths), then efficient global
optimization (a Gaussian-process surrogate, batches of points of highest expected improvement,
seeded). Each evaluation runs every needed test for every seed as a child `feldspar run`.

The folder DIR is the state: the runs are kept in DIR/runs/ keyed by their resolved job, and
every proposal depends only on the values measured before it. Kill the calibration at any time
and run the same command again: it proposes the same points, reads back the runs it has, and
ends as an uninterrupted one would.

Outputs in DIR: calibration.json (the result, its values with their standard errors, the
history), history.csv, calibrated-ucs.toml and calibrated-bts.toml (job files `feldspar run`
takes, every key spelled out), figures/convergence.png, figures/parameter-NAME.png (each
parameter against the objective) and report.html.

Exit codes: 0 every target met, 1 not met within the budget (the outputs say which) or a run
failed, 2 bad input, 130 interrupted (run the same command again to continue).";

/// The examples under `feldspar calibrate --help`.
pub const CALIBRATE_AFTER: &str = "\
Examples:
  feldspar calibrate example                         list the built-in calibrations
  feldspar calibrate example alashan-calibrate > c.toml
  feldspar calibrate c.toml --out cal --jobs 2
  feldspar calibrate example:alashan-calibrate --out cal
  feldspar calibrate c.toml --dry-run                 check it and show the problem
  feldspar calibrate c.toml --slurm --out /scratch/cal -- --time=12:00:00";

/// `feldspar calibrate`.
#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct CalibrateArgs {
    #[command(subcommand)]
    command: Option<CalibrateCommand>,
    /// The calibration file (TOML), or example:NAME for a built-in one.
    #[arg(value_name = "CALIB.toml", required = true)]
    calibration: Option<String>,
    /// The calibration folder [default: ./feldspar-out/NAME].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    #[command(flatten)]
    pool: crate::study::runner::PoolArgs,
    /// Check the file and show the problem; run nothing, write nothing.
    #[arg(long)]
    dry_run: bool,
    /// Submit the calibration to Slurm as one job on one node (--jobs runs at once there);
    /// options for sbatch follow `--`.
    #[arg(long)]
    slurm: bool,
    /// With --slurm: write DIR/slurm/calibrate.sh but do not call sbatch.
    #[arg(long, requires = "slurm")]
    no_submit: bool,
    /// Print only the final table and errors.
    #[arg(long, short)]
    quiet: bool,
    /// Options for sbatch, after `--` (with --slurm).
    #[arg(last = true, value_name = "SBATCH OPTIONS")]
    sbatch: Vec<String>,
}

#[derive(Subcommand, Debug)]
enum CalibrateCommand {
    /// List the built-in calibrations, or print one.
    Example {
        /// The calibration to print (without it: list them).
        #[arg(value_name = "NAME")]
        name: Option<String>,
    },
}

/// Runs `feldspar calibrate ...`.
pub fn run(a: CalibrateArgs, signals: &Signals) -> Result<(), CliError> {
    if let Some(CalibrateCommand::Example { name }) = a.command {
        return example(name);
    }
    let source = a.calibration.clone().expect("clap requires the file");
    let cal = spec::load(&source)?;
    let out = a.out.clone().unwrap_or_else(|| {
        Path::new("feldspar-out").join(crate::study::spec::folder_safe(&cal.name))
    });
    let (jobs, threads) = a.pool.resolve();
    if a.dry_run {
        print!("{}", describe(&cal));
        return Ok(());
    }
    if a.slurm {
        return submit(&source, &cal, &out, jobs, threads, a.no_submit, &a.sbatch);
    }
    prepare_folder(&out, &cal)?;
    let _lock = lock(&out)?;
    if !a.quiet {
        eprint!("{}", describe(&cal));
    }
    let options = RunnerOptions {
        jobs,
        threads,
        progress: !a.quiet,
        retry_failed: false,
        checkpoint_interval: None,
    };
    let mut eval = RunEvaluator {
        calibration: &cal,
        dir: out.clone(),
        seeds: cal.seeds.clone(),
        options: options.clone(),
        signals,
        runs: Vec::new(),
    };
    let quiet = a.quiet;
    let mut seen: Vec<Evaluation> = Vec::new();
    let mut on_eval = |ev: &Evaluation| {
        if !quiet {
            eprintln!("{}", evaluation_line(&cal, ev));
        }
        seen.push(ev.clone());
        let _ = output::write_history(&out, &cal, &seen);
    };
    let outcome = calibrate(&cal.problem, &mut eval, &mut on_eval)?;
    let runs = std::mem::take(&mut eval.runs);
    // the result on seeds the calibration never saw
    let validation = if cal.validation_seeds.is_empty() {
        None
    } else {
        if !quiet {
            eprintln!("validation: the result on seeds {:?}", cal.validation_seeds);
        }
        let mut v = RunEvaluator {
            calibration: &cal,
            dir: out.clone(),
            seeds: cal.validation_seeds.clone(),
            options,
            signals,
            runs: Vec::new(),
        };
        let all: Vec<usize> = (0..cal.problem.targets.len()).collect();
        let needs = cal.problem.needs(&all);
        let obs = feldspar_calibrate::Evaluate::evaluate(
            &mut v,
            std::slice::from_ref(&outcome.x),
            needs,
        )?;
        Some(output::Validation::of(&cal, &obs[0]))
    };
    let written = output::write_all(&out, &cal, &outcome, validation.as_ref(), &runs)?;
    print!(
        "{}",
        output::summary_table(&cal, &outcome, validation.as_ref())
    );
    println!("Results in {}: {}", out.display(), written.join(", "));
    let failed: usize = runs
        .iter()
        .flatten()
        .filter(|r| r.failure.is_some())
        .count();
    if !outcome.converged {
        let missed: Vec<String> = cal
            .problem
            .targets
            .iter()
            .zip(&outcome.last.estimates)
            .filter(|(t, e)| e.is_none_or(|e| !t.met(e.mean)))
            .map(|(t, _)| t.metric.name().to_string())
            .collect();
        return Err(CliError::Runtime(format!(
            "not calibrated: {} outside tolerance after {} evaluations{}; the best point is in {} (calibration.json says how far each target is)",
            missed.join(", "),
            outcome.history.len(),
            if failed > 0 { format!(" ({failed} runs failed: see calibration.json)") } else { String::new() },
            out.display()
        )));
    }
    Ok(())
}

/// One line per evaluation: its number, stage, phase, parameters and the targets' values.
fn evaluation_line(cal: &Calibration, ev: &Evaluation) -> String {
    let stage = &cal.problem.stages[ev.stage];
    let mut s = format!(
        "[eval {}] {} {}: {} |",
        ev.index,
        stage.name,
        ev.phase.name(),
        cal.describe(&ev.x)
    );
    for (t, e) in cal.problem.targets.iter().zip(&ev.estimates) {
        if let Some(e) = e {
            let (f, unit) = t.metric.display_unit();
            s.push_str(&format!(
                " {} {}{} ({:+.1} %)",
                t.metric.name(),
                short(e.mean * f),
                if unit.is_empty() {
                    String::new()
                } else {
                    format!(" {unit}")
                },
                100.0 * t.relative_error(e.mean)
            ));
        }
    }
    if ev.phase != Phase::Final {
        s.push_str(&format!(
            " | objective {:.3}{}",
            ev.objective,
            if ev.met { " (stage met)" } else { "" }
        ));
    }
    s
}

/// The problem as `--dry-run` shows it.
fn describe(cal: &Calibration) -> String {
    use std::fmt::Write;
    let p = &cal.problem;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "calibration {}: {} target(s), {} parameter(s), {} stage(s), seeds {:?}, budget {} evaluations, method {} (batch {})",
        cal.name,
        p.targets.len(),
        p.parameters.len(),
        p.stages.len(),
        cal.seeds,
        cal.budget,
        p.method.name(),
        p.batch
    );
    for t in &p.targets {
        let (f, unit) = t.metric.display_unit();
        let _ = writeln!(
            s,
            "  target    {:<26} {}{} +- {} %",
            t.metric.name(),
            short(t.value * f),
            if unit.is_empty() {
                String::new()
            } else {
                format!(" {unit}")
            },
            short(100.0 * t.tolerance)
        );
    }
    for q in &p.parameters {
        let what = match &q.binding {
            feldspar_calibrate::Binding::Key { key } => key.clone(),
            feldspar_calibrate::Binding::Scale { keys } => format!(
                "factor on {}",
                keys.iter()
                    .map(|(k, _)| k.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        };
        let _ = writeln!(
            s,
            "  parameter {:<26} start {} in [{}, {}]{}: {what}",
            q.name,
            short(q.start),
            short(q.lo),
            short(q.hi),
            if q.log { " (log)" } else { "" }
        );
    }
    for st in &p.stages {
        let needs = p.needs(&st.targets);
        let runs = cal.seeds.len() * (usize::from(needs.ucs) + usize::from(needs.bts));
        let _ = writeln!(
            s,
            "  stage     {:<26} targets {}; parameters {}; at most {} evaluations of {runs} runs",
            st.name,
            st.targets
                .iter()
                .map(|&k| p.targets[k].metric.name())
                .collect::<Vec<_>>()
                .join(", "),
            st.parameters
                .iter()
                .map(|&k| p.parameters[k].name.as_str())
                .collect::<Vec<_>>()
                .join(", "),
            st.budget
        );
    }
    s
}

fn example(name: Option<String>) -> Result<(), CliError> {
    match name {
        None => {
            println!(
                "Built-in calibrations (print one with `feldspar calibrate example NAME > c.toml`, or run it as `feldspar calibrate example:NAME`):\n"
            );
            for (n, d, _) in examples::calibrations() {
                println!("  {n:<26} {d}");
            }
            Ok(())
        }
        Some(n) => match examples::example(&n) {
            Some(t) => {
                print!("{t}");
                Ok(())
            }
            None => Err(CliError::Input(format!(
                "no built-in calibration named {n:?}; the calibrations are {}",
                examples::names().join(", ")
            ))),
        },
    }
}

/// Makes `out` the calibration's folder (refusing a non-empty folder of something else) and
/// writes the copy of the calibration file.
fn prepare_folder(out: &Path, cal: &Calibration) -> Result<(), CliError> {
    if out.exists() && !out.join(CALIBRATION_COPY).exists() {
        let non_empty = std::fs::read_dir(out)
            .map_err(|e| io_error(out, e))?
            .next()
            .is_some();
        if non_empty {
            return Err(CliError::Input(format!(
                "{} is not empty and is not a calibration folder (no {CALIBRATION_COPY}); choose another --out",
                out.display()
            )));
        }
    }
    std::fs::create_dir_all(runs_dir(out)).map_err(|e| io_error(out, e))?;
    feldspar_report::atomic::write_atomic(&out.join(CALIBRATION_COPY), cal.text.as_bytes())?;
    Ok(())
}

/// The folder's lock: refuses a folder that another live `feldspar calibrate` works in.
struct FolderLock(PathBuf);

impl Drop for FolderLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

fn lock(dir: &Path) -> Result<FolderLock, CliError> {
    let p = dir.join(LOCK);
    if let Some(pid) = lock_pid(&p) {
        if pid != std::process::id() && process_alive(pid, "calibrate") {
            return Err(CliError::Input(format!(
                "{} is being calibrated by another `feldspar calibrate` (process {pid})",
                dir.display()
            )));
        }
    }
    feldspar_report::atomic::write_atomic(&p, std::process::id().to_string().as_bytes())?;
    Ok(FolderLock(p))
}

/// `--slurm`: the calibration as one batch job on one node, `jobs` runs at once there.
fn submit(
    source: &str,
    cal: &Calibration,
    out: &Path,
    jobs: usize,
    threads: usize,
    no_submit: bool,
    extra: &[String],
) -> Result<(), CliError> {
    use crate::study::slurm::shell_quote;
    prepare_folder(out, cal)?;
    let exe = std::env::current_exe()
        .map_err(|e| CliError::Runtime(format!("cannot find the feldspar binary: {e}")))?;
    let abs = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let dir = abs(out);
    let src = if source.starts_with(crate::study::spec::EXAMPLE_PREFIX) {
        source.to_string()
    } else {
        abs(Path::new(source)).display().to_string()
    };
    let slurm_dir = dir.join("slurm");
    std::fs::create_dir_all(&slurm_dir).map_err(|e| io_error(&slurm_dir, e))?;
    let script = format!(
        "#!/bin/bash\n\
         #SBATCH --job-name=feldspar-cal-{name}\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --cpus-per-task={cpus}\n\
         #SBATCH --output={log}\n\
         #SBATCH --signal=B:TERM@120\n\
         # `feldspar calibrate` on one node; submit again after a time limit: it continues\n\
         # where it stopped (finished runs are kept, unfinished ones resume).\n\
         exec {exe} calibrate {src} --out {dir} --jobs {jobs} --threads {threads}\n",
        name = crate::study::spec::folder_safe(&cal.name),
        cpus = jobs * threads,
        log = shell_quote(&slurm_dir.join("calibrate-%j.out").display().to_string()),
        exe = shell_quote(&exe.display().to_string()),
        src = shell_quote(&src),
        dir = shell_quote(&dir.display().to_string()),
    );
    let path = slurm_dir.join("calibrate.sh");
    feldspar_report::atomic::write_atomic(&path, script.as_bytes())?;
    if no_submit {
        println!(
            "wrote {}; submit it with: sbatch {}",
            path.display(),
            path.display()
        );
        return Ok(());
    }
    let o = std::process::Command::new("sbatch")
        .arg("--parsable")
        .args(extra)
        .arg(&path)
        .output()
        .map_err(|e| {
            CliError::Runtime(format!("cannot run sbatch: {e} (is Slurm installed here?)"))
        })?;
    if !o.status.success() {
        return Err(CliError::Runtime(format!(
            "sbatch refused {}: {}",
            path.display(),
            String::from_utf8_lossy(&o.stderr).trim()
        )));
    }
    let id = String::from_utf8_lossy(&o.stdout).trim().to_string();
    println!(
        "submitted calibration {} as job {id} ({} CPUs); its log is {}; results in {}",
        cal.name,
        jobs * threads,
        slurm_dir.join(format!("calibrate-{id}.out")).display(),
        dir.display()
    );
    Ok(())
}
