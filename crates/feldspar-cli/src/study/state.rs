//! The study folder is the state: the plan, the run folders and what each holds.
//!
//! ```text
//! DIR/study.toml        the study file as given (a copy, for the record)
//! DIR/plan.json         the runs of the study as last started (case, test, seed, key, folder)
//! DIR/.study.lock       the process id of the `feldspar study` that is running it, if any
//! DIR/runs/<case>-<test>-s<seed>-<hash12>/
//!     job.toml          the run's resolved configuration (its input)
//!     run.log           the run's stderr, every session appended
//!     .running          the process id of the `feldspar run` working on it, while it does
//!     failed.json       why it failed (exit code, error), if it did
//!     checkpoint.bin    an unfinished run's state (written by `feldspar run`)
//!     summary.json      a finished run's results (written last by `feldspar run`)
//! DIR/study.csv, groups.csv, figures/*.png, report.html   the collected results
//! ```

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::checkpoint::CHECKPOINT_FILE;
use crate::error::{io_error, CliError};
use crate::outputs::{Summary, SUMMARY_FILE};

use super::spec::{Case, Reference, Study};

/// The plan file in a study folder.
pub const PLAN_FILE: &str = "plan.json";
/// The study-level lock.
pub const STUDY_LOCK: &str = ".study.lock";
/// The marker of a run being worked on.
pub const RUN_LOCK: &str = ".running";
/// The record of a failed run.
pub const FAILED_FILE: &str = "failed.json";
/// A run's input.
pub const JOB_FILE: &str = "job.toml";
/// A run's stderr.
pub const LOG_FILE: &str = "run.log";
/// Layout version of `plan.json`.
const PLAN_FORMAT: u32 = 1;

/// One run as `plan.json` records it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanRun {
    /// Folder name under `runs/`.
    pub dir: String,
    /// Case name.
    pub case: String,
    /// Index of the case in [`Plan::cases`].
    pub case_index: usize,
    /// "ucs" or "bts".
    pub test: String,
    /// The seed.
    pub seed: u64,
    /// SHA-256 of the resolved configuration.
    pub hash: String,
}

/// `plan.json`: what the study folder holds runs for, written before any run starts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Layout version.
    pub format: u32,
    /// The study's name.
    pub name: String,
    /// Its description.
    pub description: String,
    /// Where it came from (a path or `example:NAME`).
    pub source: String,
    /// The tests, in order.
    pub tests: Vec<String>,
    /// The base job of each test.
    pub bases: Vec<(String, String)>,
    /// The varied keys.
    pub varied: Vec<String>,
    /// The cases, with their values of the varied keys.
    pub cases: Vec<Case>,
    /// Published values to show beside the results.
    pub reference: Option<Reference>,
    /// The runs.
    pub runs: Vec<PlanRun>,
    /// Version of feldspar that wrote the plan.
    pub version: String,
}

impl Plan {
    /// The plan of a validated study.
    pub fn of(study: &Study) -> Plan {
        Plan {
            format: PLAN_FORMAT,
            name: study.name.clone(),
            description: study.description.clone(),
            source: study.source.clone(),
            tests: study.tests.clone(),
            bases: study.bases.clone(),
            varied: study.varied.clone(),
            cases: study.cases.clone(),
            reference: study.reference.clone(),
            runs: study
                .runs
                .iter()
                .map(|r| PlanRun {
                    dir: r.dir.clone(),
                    case: study.cases[r.case].name.clone(),
                    case_index: r.case,
                    test: r.test.clone(),
                    seed: r.seed,
                    hash: r.hash.clone(),
                })
                .collect(),
            version: env!("CARGO_PKG_VERSION").to_string(),
        }
    }

    /// Reads `dir/plan.json`.
    pub fn load(dir: &Path) -> Result<Plan, CliError> {
        let p = dir.join(PLAN_FILE);
        let text = std::fs::read_to_string(&p).map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                CliError::Input(format!(
                    "{} is not a study folder (no {PLAN_FILE}); start one with `feldspar study \
                     STUDY.toml --out {}`",
                    dir.display(),
                    dir.display()
                ))
            } else {
                io_error(&p, e)
            }
        })?;
        let plan: Plan = serde_json::from_str(&text)
            .map_err(|e| CliError::Input(format!("{}: not a study plan: {e}", p.display())))?;
        if plan.format != PLAN_FORMAT {
            return Err(CliError::Input(format!(
                "{}: plan format {}, this feldspar reads {PLAN_FORMAT}",
                p.display(),
                plan.format
            )));
        }
        Ok(plan)
    }

    /// Writes `dir/plan.json` atomically.
    pub fn save(&self, dir: &Path) -> Result<(), CliError> {
        let text = serde_json::to_string_pretty(self)
            .map_err(|e| CliError::Runtime(format!("cannot encode the plan: {e}")))?;
        feldspar_report::atomic::write_atomic(&dir.join(PLAN_FILE), text.as_bytes())?;
        Ok(())
    }
}

/// `failed.json`: why a run failed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Failure {
    /// The exit code of `feldspar run` (null: killed by a signal).
    pub exit_code: Option<i32>,
    /// The signal that ended it, if one did.
    pub signal: Option<i32>,
    /// The error it printed (its last `error:` line, or the last lines of its log).
    pub error: String,
}

/// Where a run stands.
#[derive(Debug, Clone, PartialEq)]
pub enum RunState {
    /// Finished: `summary.json` is there.
    Done(Box<Summary>),
    /// A `feldspar run` process is working on it now.
    Running(u32),
    /// Failed; not retried unless asked (`--retry-failed`).
    Failed(Failure),
    /// Not finished: `true` when a checkpoint is there to resume from.
    Pending(bool),
}

impl RunState {
    /// The state's name in tables: done, running, failed, pending.
    pub fn name(&self) -> &'static str {
        match self {
            RunState::Done(_) => "done",
            RunState::Running(_) => "running",
            RunState::Failed(_) => "failed",
            RunState::Pending(_) => "pending",
        }
    }
}

/// The folder of the runs.
pub fn runs_dir(study: &Path) -> PathBuf {
    study.join("runs")
}

/// Whether process `pid` is alive and its command line contains `marker` (on Linux; elsewhere
/// whether it is alive), so that a reused process id is not taken for a run.
pub fn process_alive(pid: u32, marker: &str) -> bool {
    let Ok(p) = i32::try_from(pid) else {
        return false;
    };
    // kill with no signal only checks that the process exists and may be signalled
    let exists = match nix::sys::signal::kill(nix::unistd::Pid::from_raw(p), None) {
        Ok(()) => true,
        Err(e) => e == nix::errno::Errno::EPERM,
    };
    if !exists {
        return false;
    }
    if cfg!(target_os = "linux") {
        match std::fs::read(format!("/proc/{pid}/cmdline")) {
            Ok(b) => String::from_utf8_lossy(&b).contains(marker),
            Err(_) => false,
        }
    } else {
        true
    }
}

/// Reads a lock file's process id.
pub fn lock_pid(path: &Path) -> Option<u32> {
    std::fs::read_to_string(path).ok()?.trim().parse().ok()
}

/// The state of the run in `dir`.
pub fn run_state(dir: &Path) -> RunState {
    let summary = dir.join(SUMMARY_FILE);
    if let Ok(text) = std::fs::read_to_string(&summary) {
        if let Ok(s) = serde_json::from_str::<Summary>(&text) {
            return RunState::Done(Box::new(s));
        }
    }
    if let Some(pid) = lock_pid(&dir.join(RUN_LOCK)) {
        let name = dir
            .file_name()
            .map_or(String::new(), |n| n.to_string_lossy().into_owned());
        if process_alive(pid, &name) {
            return RunState::Running(pid);
        }
    }
    if let Ok(text) = std::fs::read_to_string(dir.join(FAILED_FILE)) {
        if let Ok(f) = serde_json::from_str::<Failure>(&text) {
            return RunState::Failed(f);
        }
    }
    RunState::Pending(dir.join(CHECKPOINT_FILE).exists())
}

/// Folders under `runs/` that the plan does not name: runs of an earlier version of the study
/// whose inputs have changed since (never mixed into the results).
pub fn stale_runs(study: &Path, plan: &Plan) -> Vec<String> {
    let mut out = Vec::new();
    if let Ok(entries) = std::fs::read_dir(runs_dir(study)) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if e.path().is_dir() && !plan.runs.iter().any(|r| r.dir == name) {
                out.push(name);
            }
        }
    }
    out.sort();
    out
}

/// Takes the study-level lock, refusing a folder that another live `feldspar study` holds.
pub fn lock_study(dir: &Path) -> Result<StudyLock, CliError> {
    let p = dir.join(STUDY_LOCK);
    if let Some(pid) = lock_pid(&p) {
        if pid != std::process::id() && process_alive(pid, "study") {
            return Err(CliError::Input(format!(
                "{} is being run by another `feldspar study` (process {pid}); follow it with \
                 `feldspar study status {}`",
                dir.display(),
                dir.display()
            )));
        }
    }
    feldspar_report::atomic::write_atomic(&p, std::process::id().to_string().as_bytes())?;
    Ok(StudyLock(p))
}

/// The study-level lock; removed when dropped.
pub struct StudyLock(PathBuf);

impl Drop for StudyLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}
