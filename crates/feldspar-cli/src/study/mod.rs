//! `feldspar study`: many independent runs of one or two base jobs (cases x tests x seeds),
//! resumable, collected into tables, figures and a self-contained HTML report.
//!
//! * [`spec`]: the study file and its validation (every run resolved before any starts);
//! * [`state`]: the study folder, which is the whole state (plan, run folders, locks);
//! * [`runner`]: runs as child processes of this binary, `jobs` at a time;
//! * [`collect`]: `study.csv`, `groups.csv` and the summary table;
//! * [`report`]: the figures and `report.html`;
//! * [`slurm`]: the study as a Slurm job array (`feldspar study submit`).
//!
//! The format, the folder layout and the resume rules are in `docs/studies.md`.

pub mod collect;
pub mod envelope;
pub mod examples;
pub mod report;
pub mod runner;
pub mod slurm;
pub mod spec;
pub mod state;

use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};

use crate::error::{io_error, CliError};
use crate::job::Signals;

use self::state::{run_state, runs_dir, Plan, RunState};

/// The copy of the study file in a study folder.
pub const STUDY_COPY: &str = "study.toml";

/// Threads per run unless `--threads` is given. Measured on the 2-core development machine
/// with the quick UCS example (docs/studies.md): two runs at once on one thread each finished
/// in 74.3 s, the same two runs one after the other on two threads each in 86.3 s, so a study
/// runs one thread per run and as many runs at once as there are cores.
pub const DEFAULT_THREADS: usize = 1;

/// The long help of `feldspar study`.
pub const STUDY_ABOUT: &str = "\
Runs a study: the runs of one or two base jobs for every case, test and seed of a study file
(TOML; `feldspar study example` lists the built-in ones, `feldspar study example NAME` prints
one). Every run is resolved and checked before any starts; a bad study file prints one line
`error: FILE: key KEY: ...` and exits with code 2.

Each run is a child process `feldspar run` of this binary, in its own folder
DIR/runs/<case>-<test>-s<seed>-<hash12>, the hash that of its fully resolved configuration.
The folder is the state: kill the study at any time (Ctrl-C writes checkpoints) and run the
same command again; finished runs are kept, unfinished ones resume from their checkpoints, and
a run whose inputs the study file no longer gives is left aside as stale. A failed run is
recorded (DIR/runs/.../failed.json) and the others go on.

At the end (and with `feldspar study collect DIR`): DIR/study.csv (one row per run),
DIR/groups.csv (mean, standard deviation and count per case and test), DIR/figures/*.png and
DIR/report.html (one self-contained page), and a summary table.

Exit codes: 0 all runs done, 1 some runs failed, 2 bad input, 130 interrupted (run the same
command again to continue).";

/// The examples under `feldspar study --help`.
pub const STUDY_AFTER: &str = "\
Examples:
  feldspar study example                                   list the built-in studies
  feldspar study example alashan-grain-size-quick > s.toml
  feldspar study s.toml --out grain-size --jobs 2
  feldspar study example:alashan-grain-size-quick --out quick
  feldspar study s.toml --dry-run                          check it and list its runs
  feldspar study status grain-size
  feldspar study collect grain-size
  feldspar study submit s.toml --slurm --out /scratch/gs -- --time=24:00:00 --partition=long";

/// `feldspar study`.
#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct StudyArgs {
    #[command(subcommand)]
    command: Option<StudyCommand>,
    /// The study file (TOML), or example:NAME for a built-in study.
    #[arg(value_name = "STUDY.toml", required = true)]
    study: Option<String>,
    /// The study folder [default: ./feldspar-out/NAME, NAME the study's name].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    #[command(flatten)]
    pool: runner::PoolArgs,
    /// Run failed runs again (they are kept as failed otherwise: runs are deterministic).
    #[arg(long)]
    retry_failed: bool,
    /// Seconds between each run's checkpoints [default: the job's output.checkpoint_interval].
    #[arg(long, value_name = "SECONDS", value_parser = crate::positive_seconds)]
    checkpoint_interval: Option<f64>,
    /// Check the study and list its runs; run nothing, write nothing.
    #[arg(long)]
    dry_run: bool,
    /// Print only the final table and errors.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Subcommand, Debug)]
enum StudyCommand {
    /// Counts of done, running, failed, pending and stale runs, and a line per run.
    Status {
        /// The study folder.
        #[arg(value_name = "DIR")]
        dir: PathBuf,
    },
    /// Write study.csv, groups.csv, the figures and report.html from the runs done so far.
    Collect {
        /// The study folder.
        #[arg(value_name = "DIR")]
        dir: PathBuf,
        /// Print only errors.
        #[arg(long, short)]
        quiet: bool,
    },
    /// List the built-in studies, or print one.
    Example {
        /// The study to print (without it: list them).
        #[arg(value_name = "NAME")]
        name: Option<String>,
    },
    /// Submit the study to Slurm: a job array of one task per unfinished run (each resumes
    /// from its checkpoint), then a job that collects them.
    #[command(after_help = SUBMIT_AFTER)]
    Submit {
        /// The study file (TOML), or example:NAME.
        #[arg(value_name = "STUDY.toml")]
        study: String,
        /// Submit to Slurm with sbatch (the only scheduler so far).
        #[arg(long, required = true)]
        slurm: bool,
        /// The study folder [default: ./feldspar-out/NAME]; it must be on a file system the
        /// nodes see.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Threads (and Slurm CPUs) per task.
        #[arg(long, value_name = "N", default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..))]
        threads: u16,
        /// Put failed runs in the array too.
        #[arg(long)]
        retry_failed: bool,
        /// Write the task list and the scripts (DIR/slurm/) but do not call sbatch.
        #[arg(long)]
        no_submit: bool,
        /// Options for sbatch, after `--` (e.g. -- --time=24:00:00 --partition=long).
        #[arg(last = true, value_name = "SBATCH OPTIONS")]
        sbatch: Vec<String>,
    },
    /// One array task of `submit`: runs line INDEX of DIR/slurm/runs.txt.
    #[command(hide = true)]
    Task {
        /// The study folder.
        #[arg(value_name = "DIR")]
        dir: PathBuf,
        /// The task index ($SLURM_ARRAY_TASK_ID).
        #[arg(value_name = "INDEX")]
        index: usize,
        /// Threads of the run.
        #[arg(long, value_name = "N", default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..))]
        threads: u16,
    },
}

const SUBMIT_AFTER: &str = "\
Writes DIR/slurm/runs.txt (the unfinished runs, one per line), DIR/slurm/array.sh (the job
array: task i runs line i; `#SBATCH --signal=B:TERM@120` lets a run write its checkpoint before
the time limit) and DIR/slurm/collect.sh (after the array, `feldspar study collect DIR`), and
submits both with sbatch. Submit the same command again after a time limit or a node failure:
finished runs are left out, the others resume from their checkpoints.

Examples:
  feldspar study submit s.toml --slurm --out /scratch/gs -- --time=12:00:00
  feldspar study submit s.toml --slurm --no-submit     write the scripts only";

/// Runs `feldspar study ...`.
pub fn run(a: StudyArgs, signals: &Signals) -> Result<(), CliError> {
    match a.command {
        Some(StudyCommand::Status { dir }) => status(&dir),
        Some(StudyCommand::Collect { dir, quiet }) => {
            let c = collect_all(&dir)?;
            if !quiet {
                print!("{}", collect::summary_table(&c));
                println!("Tables and report in {}", dir.display());
            }
            Ok(())
        }
        Some(StudyCommand::Example { name }) => example(name),
        Some(StudyCommand::Submit {
            study,
            slurm: _,
            out,
            threads,
            retry_failed,
            no_submit,
            sbatch,
        }) => submit(&study, out, threads, retry_failed, no_submit, &sbatch),
        Some(StudyCommand::Task {
            dir,
            index,
            threads,
        }) => task(&dir, index, threads, signals),
        None => {
            let source = a
                .study
                .clone()
                .expect("clap requires STUDY without a command");
            run_study(&source, &a, signals)
        }
    }
}

fn example(name: Option<String>) -> Result<(), CliError> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match name {
        None => {
            let _ = writeln!(
                out,
                "Built-in studies (print one with `feldspar study example NAME > study.toml`, or \
                 run it as `feldspar study example:NAME`):\n"
            );
            for (n, d, _) in examples::studies() {
                let _ = writeln!(out, "  {n:<26} {d}");
            }
            Ok(())
        }
        Some(n) => match examples::study_example(&n) {
            Some(t) => {
                let _ = out.write_all(t.as_bytes());
                Ok(())
            }
            None => Err(CliError::Input(format!(
                "no built-in study named {n:?}; the studies are {}",
                examples::names().join(", ")
            ))),
        },
    }
}

/// Collects the study in `dir`: tables, figures, report.
pub fn collect_all(dir: &Path) -> Result<collect::Collected, CliError> {
    let c = collect::collect(dir)?;
    collect::write_tables(dir, &c)?;
    envelope::write_files(dir, envelope::envelope(dir, &c).as_ref())?;
    report::write_report(dir, &c)?;
    Ok(c)
}

fn default_out(study: &spec::Study) -> PathBuf {
    Path::new("feldspar-out").join(spec::folder_safe(&study.name))
}

/// Makes `out` the study's folder: refuses a folder of something else and one that a live
/// study holds, then writes the copy of the study file, the plan and each run's `job.toml`.
/// The returned lock is held until dropped.
fn prepare_folder(out: &Path, study: &spec::Study) -> Result<state::StudyLock, CliError> {
    if out.exists() && !out.join(state::PLAN_FILE).exists() {
        let non_empty = std::fs::read_dir(out)
            .map_err(|e| io_error(out, e))?
            .next()
            .is_some();
        if non_empty {
            return Err(CliError::Input(format!(
                "{} is not empty and is not a study folder (no {}); choose another --out",
                out.display(),
                state::PLAN_FILE
            )));
        }
    }
    std::fs::create_dir_all(runs_dir(out)).map_err(|e| io_error(out, e))?;
    let lock = state::lock_study(out)?;
    feldspar_report::atomic::write_atomic(&out.join(STUDY_COPY), study.text.as_bytes())?;
    Plan::of(study).save(out)?;
    runner::prepare_runs(out, study)?;
    Ok(lock)
}

fn submit(
    source: &str,
    out: Option<PathBuf>,
    threads: u16,
    retry_failed: bool,
    no_submit: bool,
    extra: &[String],
) -> Result<(), CliError> {
    let study = spec::load(source)?;
    let out = out.unwrap_or_else(|| default_out(&study));
    let lock = prepare_folder(&out, &study)?;
    drop(lock);
    let s = slurm::submit(&out, usize::from(threads), retry_failed, extra, no_submit)?;
    println!(
        "study {}: {} of {} runs to run; scripts {} and {}",
        study.name,
        s.tasks,
        study.runs.len(),
        s.array.display(),
        s.collect.display()
    );
    match &s.jobs {
        None => {
            println!("not submitted (--no-submit); submit with:");
            if s.tasks > 0 {
                println!(
                    "  id=$(sbatch --parsable {}) && sbatch --dependency=afterany:$id {}",
                    s.array.display(),
                    s.collect.display()
                );
            } else {
                println!("  sbatch {}", s.collect.display());
            }
        }
        Some((array, collect)) => {
            if !array.is_empty() {
                println!(
                    "submitted job array {array} ({} tasks) and collect job {collect} (after it)",
                    s.tasks
                );
                println!(
                    "follow with: squeue -j {array},{collect}   and   feldspar study status {}",
                    out.display()
                );
            } else {
                println!("every run is finished; submitted collect job {collect}");
            }
            println!(
                "after a time limit or a failure, submit the same command again: unfinished runs resume from their checkpoints"
            );
        }
    }
    Ok(())
}

fn task(dir: &Path, index: usize, threads: u16, signals: &Signals) -> Result<(), CliError> {
    let plan = Plan::load(dir)?;
    let run = slurm::task_run(dir, index)?;
    if !runs_dir(dir).join(&run).join(state::JOB_FILE).exists() {
        return Err(CliError::Input(format!(
            "{}: no run folder {run} with its {}",
            dir.display(),
            state::JOB_FILE
        )));
    }
    let opts = runner::RunnerOptions {
        jobs: 1,
        threads: usize::from(threads),
        progress: true,
        retry_failed: false,
        checkpoint_interval: None,
    };
    let o = runner::run_all(
        dir,
        &format!("study {}", plan.name),
        std::slice::from_ref(&run),
        &opts,
        signals,
    )?;
    if o.interrupted || o.unfinished > 0 {
        return Err(CliError::Interrupted(format!(
            "{run}: checkpoint written; submit the study again to continue"
        )));
    }
    if o.failed > 0 {
        return Err(CliError::Runtime(format!("{run} failed; see its run.log")));
    }
    Ok(())
}

fn run_study(source: &str, a: &StudyArgs, signals: &Signals) -> Result<(), CliError> {
    let study = spec::load(source)?;
    if a.dry_run {
        println!(
            "study {}: {} runs ({} cases x {} tests x seeds), all valid",
            study.name,
            study.runs.len(),
            study.cases.len(),
            study.tests.len()
        );
        for r in &study.runs {
            println!("  runs/{}", r.dir);
        }
        return Ok(());
    }
    let out = a.out.clone().unwrap_or_else(|| default_out(&study));
    let _lock = prepare_folder(&out, &study)?;

    let (jobs, threads) = a.pool.resolve();
    let opts = runner::RunnerOptions {
        jobs,
        threads,
        progress: !a.quiet,
        retry_failed: a.retry_failed,
        checkpoint_interval: a.checkpoint_interval,
    };
    // one entry per run folder: cases that share a run list it once
    let mut dirs: Vec<String> = Vec::new();
    for r in &study.runs {
        if !dirs.contains(&r.dir) {
            dirs.push(r.dir.clone());
        }
    }
    let outcome = runner::run_all(
        &out,
        &format!("study {}", study.name),
        &dirs,
        &opts,
        signals,
    )?;
    let c = collect_all(&out)?;
    print!("{}", collect::summary_table(&c));
    println!(
        "this session: {} finished ({} resumed from checkpoints), {} kept from before, {} failed, {} unfinished",
        outcome.finished, outcome.resumed, outcome.kept, outcome.failed, outcome.unfinished
    );
    println!(
        "Results: {} (study.csv, groups.csv, {}, {})",
        out.display(),
        report::REPORT_FILE,
        report::FIGURES_DIR
    );
    if outcome.interrupted || outcome.unfinished > 0 {
        return Err(CliError::Interrupted(format!(
            "{} run(s) unfinished, their checkpoints written; continue with the same command \
             (feldspar study {source} --out {})",
            outcome.unfinished,
            out.display()
        )));
    }
    if outcome.failed > 0 {
        return Err(CliError::Runtime(format!(
            "{} run(s) failed; see `feldspar study status {}` (each failed run's log is \
             runs/<run>/run.log); after changing the study, run it again, or use --retry-failed",
            outcome.failed,
            out.display()
        )));
    }
    Ok(())
}

/// `feldspar study status DIR`.
fn status(dir: &Path) -> Result<(), CliError> {
    let plan = Plan::load(dir)?;
    let runs = runs_dir(dir);
    let states: Vec<RunState> = plan
        .runs
        .iter()
        .map(|r| run_state(&runs.join(&r.dir)))
        .collect();
    let stale = state::stale_runs(dir, &plan);
    let count = |n: &str| states.iter().filter(|s| s.name() == n).count();
    let study_pid =
        state::lock_pid(&dir.join(state::STUDY_LOCK)).filter(|&p| state::process_alive(p, "study"));
    println!(
        "study {} in {}: {} runs: {} done, {} running, {} failed, {} pending, {} stale{}",
        plan.name,
        dir.display(),
        plan.runs.len(),
        count("done"),
        count("running"),
        count("failed"),
        count("pending"),
        stale.len(),
        study_pid.map_or(String::new(), |p| format!(" (being run by process {p})"))
    );
    let w = plan.runs.iter().map(|r| r.dir.len()).max().unwrap_or(10);
    for (r, s) in plan.runs.iter().zip(&states) {
        let detail = match s {
            RunState::Done(x) => {
                let v = match (x.peak_stress_mpa, x.tensile_strength_mpa) {
                    (_, Some(b)) => format!("BTS {b:.2} MPa"),
                    (Some(u), None) => format!("UCS {u:.2} MPa"),
                    _ => String::new(),
                };
                format!("{v}, {} steps, {:.1} s", x.steps, x.wall_seconds)
            }
            RunState::Running(pid) => format!("process {pid}"),
            RunState::Failed(f) => format!(
                "exit code {}: {}",
                f.exit_code.map_or("none".to_string(), |c| c.to_string()),
                f.error
            ),
            RunState::Pending(true) => "checkpoint: resumes where it stopped".to_string(),
            RunState::Pending(false) => "not started".to_string(),
        };
        println!("  {:<w$}  {:<8} {detail}", r.dir, s.name());
    }
    for s in &stale {
        println!(
            "  {s:<w$}  {:<8} not in the study any more (its inputs changed); not collected",
            "stale"
        );
    }
    Ok(())
}
