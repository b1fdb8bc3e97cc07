//! `feldspar study submit STUDY.toml --slurm [-- SBATCH OPTIONS]`: the study as a Slurm job
//! array, one task per unfinished run, and a collect job that runs after them.
//!
//! The task list is `DIR/slurm/runs.txt` (one run folder per line; task i runs line i), so a
//! later edit of the study does not shift the tasks. Each task is `feldspar study task DIR i`,
//! which runs its run as `feldspar study` would (a child `feldspar run`, resuming from a
//! checkpoint, skipping a finished run) and exits with its code; Slurm's SIGTERM before the time
//! limit (`--signal=B:TERM@120`, the script `exec`s feldspar) makes the run write a checkpoint,
//! so submitting again continues every unfinished run.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::error::{io_error, CliError};

use super::state::{run_state, Plan, RunState};

/// The folder of the scripts in a study folder.
pub const SLURM_DIR: &str = "slurm";
/// The task list.
pub const TASKS_FILE: &str = "runs.txt";

/// A word quoted for bash: in single quotes, any single quote written as `'\''`.
pub fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// The job-array script: `tasks` tasks of `threads` cores each.
pub fn array_script(exe: &Path, dir: &Path, name: &str, tasks: usize, threads: usize) -> String {
    let d = dir.display().to_string();
    format!(
        "#!/bin/bash\n\
         # Feldspar study {name}: one array task per unfinished run (written by `feldspar study \
         submit`).\n\
         # Task i runs line i of {d}/{SLURM_DIR}/{TASKS_FILE}: a finished run exits at once, an \
         unfinished one\n\
         # resumes from its checkpoint; SIGTERM 120 s before the time limit writes a checkpoint, \
         so submitting\n\
         # again goes on where the runs stopped.\n\
         #SBATCH --job-name=feldspar-{name}\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --cpus-per-task={threads}\n\
         #SBATCH --output={d}/{SLURM_DIR}/task-%a.out\n\
         #SBATCH --signal=B:TERM@120\n\
         exec {exe} study task {dq} \"$SLURM_ARRAY_TASK_ID\" --threads {threads}\n",
        last = tasks.saturating_sub(1),
        exe = shell_quote(&exe.display().to_string()),
        dq = shell_quote(&d),
    )
}

/// The collect job's script.
pub fn collect_script(exe: &Path, dir: &Path, name: &str) -> String {
    let d = dir.display().to_string();
    format!(
        "#!/bin/bash\n\
         # Feldspar study {name}: tables, figures and report.html once the array has ended.\n\
         #SBATCH --job-name=feldspar-{name}-collect\n\
         #SBATCH --cpus-per-task=1\n\
         #SBATCH --output={d}/{SLURM_DIR}/collect.out\n\
         exec {exe} study collect {dq}\n",
        exe = shell_quote(&exe.display().to_string()),
        dq = shell_quote(&d),
    )
}

/// What `submit` did.
#[derive(Debug, Clone)]
pub struct Submitted {
    /// The array script.
    pub array: PathBuf,
    /// The collect script.
    pub collect: PathBuf,
    /// Tasks in the array (0: nothing to run).
    pub tasks: usize,
    /// Job ids of the array and the collect job, when submitted.
    pub jobs: Option<(String, String)>,
}

fn sbatch(args: &[String]) -> Result<String, CliError> {
    let o = Command::new("sbatch").args(args).output().map_err(|e| {
        CliError::Runtime(format!(
            "cannot run sbatch ({e}); is Slurm installed here? `--no-submit` writes the scripts \
             only"
        ))
    })?;
    if !o.status.success() {
        return Err(CliError::Runtime(format!(
            "sbatch {} failed: {}",
            args.join(" "),
            String::from_utf8_lossy(&o.stderr).trim()
        )));
    }
    // --parsable prints "jobid" or "jobid;cluster"
    let out = String::from_utf8_lossy(&o.stdout);
    let id = out.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() {
        return Err(CliError::Runtime(format!(
            "sbatch {} printed no job id",
            args.join(" ")
        )));
    }
    Ok(id)
}

/// Writes the task list and the scripts for the study folder `dir` (plan and run folders in
/// place) and, unless `no_submit`, submits them with `sbatch` (`extra` options first).
pub fn submit(
    dir: &Path,
    threads: usize,
    retry_failed: bool,
    extra: &[String],
    no_submit: bool,
) -> Result<Submitted, CliError> {
    let dir = std::path::absolute(dir).map_err(|e| io_error(dir, e))?;
    let plan = Plan::load(&dir)?;
    let runs = super::state::runs_dir(&dir);
    let mut todo: Vec<&str> = Vec::new();
    for r in &plan.runs {
        let pending = match run_state(&runs.join(&r.dir)) {
            RunState::Done(_) => false,
            RunState::Failed(_) => retry_failed,
            _ => true,
        };
        // a run that several cases share is one task
        if pending && !todo.contains(&r.dir.as_str()) {
            todo.push(&r.dir);
        }
    }
    if retry_failed {
        for r in &todo {
            let _ = std::fs::remove_file(runs.join(r).join(super::state::FAILED_FILE));
        }
    }
    let sdir = dir.join(SLURM_DIR);
    std::fs::create_dir_all(&sdir).map_err(|e| io_error(&sdir, e))?;
    let mut list = todo.join("\n");
    list.push('\n');
    feldspar_report::atomic::write_atomic(&sdir.join(TASKS_FILE), list.as_bytes())?;
    let exe = std::env::current_exe()
        .map_err(|e| CliError::Runtime(format!("cannot find the feldspar binary: {e}")))?;
    let array = sdir.join("array.sh");
    let collect = sdir.join("collect.sh");
    feldspar_report::atomic::write_atomic(
        &array,
        array_script(&exe, &dir, &plan.name, todo.len(), threads).as_bytes(),
    )?;
    feldspar_report::atomic::write_atomic(
        &collect,
        collect_script(&exe, &dir, &plan.name).as_bytes(),
    )?;
    let mut s = Submitted {
        array: array.clone(),
        collect: collect.clone(),
        tasks: todo.len(),
        jobs: None,
    };
    if no_submit {
        return Ok(s);
    }
    let collect_args = |dep: Option<&str>| {
        let mut a = vec!["--parsable".to_string()];
        if let Some(d) = dep {
            a.push(format!("--dependency=afterany:{d}"));
        }
        a.extend(extra.iter().cloned());
        a.push(collect.display().to_string());
        a
    };
    if todo.is_empty() {
        let c = sbatch(&collect_args(None))?;
        s.jobs = Some((String::new(), c));
        return Ok(s);
    }
    let mut a = vec!["--parsable".to_string()];
    a.extend(extra.iter().cloned());
    a.push(array.display().to_string());
    let id = sbatch(&a)?;
    let c = sbatch(&collect_args(Some(&id)))?;
    s.jobs = Some((id, c));
    Ok(s)
}

/// The run folder of array task `index` of the study in `dir`.
pub fn task_run(dir: &Path, index: usize) -> Result<String, CliError> {
    let p = dir.join(SLURM_DIR).join(TASKS_FILE);
    let text = std::fs::read_to_string(&p).map_err(|e| {
        CliError::Input(format!(
            "{}: {e}; a task list is written by `feldspar study submit`",
            p.display()
        ))
    })?;
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    lines
        .get(index)
        .map(|s| s.trim().to_string())
        .ok_or_else(|| {
            CliError::Input(format!(
                "{}: no task {index} (it lists {} runs, tasks 0 to {})",
                p.display(),
                lines.len(),
                lines.len().saturating_sub(1)
            ))
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scripts_quote_their_paths_and_size_the_array() {
        let s = array_script(
            Path::new("/opt/feld spar"),
            Path::new("/w/it's"),
            "gs",
            16,
            2,
        );
        assert!(s.contains("#SBATCH --array=0-15\n"), "{s}");
        assert!(s.contains("#SBATCH --cpus-per-task=2\n"));
        assert!(s.contains("exec '/opt/feld spar' study task '/w/it'\\''s' \"$SLURM_ARRAY_TASK_ID\" --threads 2"), "{s}");
        assert!(s.contains("--signal=B:TERM@120"));
        let c = collect_script(Path::new("/f"), Path::new("/w"), "gs");
        assert!(c.contains("exec '/f' study collect '/w'"), "{c}");
    }
}
