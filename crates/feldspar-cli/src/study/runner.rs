//! Running a study's runs: each one a child process `feldspar run ... --progress json` of this
//! same binary, up to `jobs` at a time.
//!
//! A child runs in its own process group (a Ctrl-C at the terminal reaches only the study,
//! which passes one SIGTERM on to every child, so each writes its checkpoint once), and on
//! Linux it gets SIGTERM when the study dies (`PR_SET_PDEATHSIG`), so that even a study killed
//! with SIGKILL leaves checkpoints and no orphans. A child that crashes or fails takes only its
//! own run with it: its exit code and error go to `failed.json` and the others go on.

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::checkpoint::CHECKPOINT_FILE;
use crate::error::{io_error, CliError};
use crate::job::Signals;
use crate::outputs::SUMMARY_FILE;

use super::spec::Study;
use super::state::{
    run_state, runs_dir, Failure, RunState, FAILED_FILE, JOB_FILE, LOG_FILE, RUN_LOCK,
};

/// How many runs go at once and on how many threads each: the `--jobs` and `--threads`
/// options of `feldspar study` and `feldspar calibrate`.
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct PoolArgs {
    /// Runs at once [default: the cores divided by --threads].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    jobs: Option<u16>,
    /// Threads of each run [default: 1; more runs on one thread each were measured faster than
    /// fewer runs on more threads, docs/studies.md].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    threads: Option<u16>,
}

impl PoolArgs {
    /// (runs at once, threads per run) on this machine.
    pub fn resolve(&self) -> (usize, usize) {
        let threads = self.threads.map_or(super::DEFAULT_THREADS, usize::from);
        let cores = std::thread::available_parallelism().map_or(1, usize::from);
        let jobs = self
            .jobs
            .map_or_else(|| (cores / threads).max(1), usize::from);
        (jobs, threads)
    }
}

/// How the runs are run.
#[derive(Debug, Clone)]
pub struct RunnerOptions {
    /// Runs at once.
    pub jobs: usize,
    /// Threads of each run.
    pub threads: usize,
    /// Show progress (bars on a terminal, lines otherwise); `false`: nothing.
    pub progress: bool,
    /// Run failed runs again (they are skipped otherwise: runs are deterministic).
    pub retry_failed: bool,
    /// Seconds between checkpoints, passed to each run (`--checkpoint-interval`).
    pub checkpoint_interval: Option<f64>,
}

/// What a session of the study did.
#[derive(Debug, Clone, Default)]
pub struct Outcome {
    /// Runs that were already finished and kept.
    pub kept: usize,
    /// Runs finished in this session.
    pub finished: usize,
    /// Runs resumed from a checkpoint in this session.
    pub resumed: usize,
    /// Runs that failed in this session, or had failed before and were not retried.
    pub failed: usize,
    /// Runs left unfinished (interrupted; they resume next time).
    pub unfinished: usize,
    /// Whether the study was interrupted by a signal.
    pub interrupted: bool,
}

struct Active {
    index: usize,
    child: Child,
    bar: ProgressBar,
    reader: Option<std::thread::JoinHandle<()>>,
    started: Instant,
}

fn now_unix() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

/// The run's error from its log: the last line starting with `error:` (and the indented lines
/// after it), else the last non-empty line.
pub fn error_from_log(log: &str) -> String {
    let lines: Vec<&str> = log.lines().collect();
    if let Some(k) = lines.iter().rposition(|l| l.starts_with("error:")) {
        let mut msg = lines[k].trim_start_matches("error:").trim().to_string();
        for l in &lines[k + 1..] {
            if l.starts_with(' ') {
                msg.push(' ');
                msg.push_str(l.trim());
            } else {
                break;
            }
        }
        return msg;
    }
    lines
        .iter()
        .rev()
        .find(|l| !l.trim().is_empty())
        .map_or_else(|| "no output".to_string(), |l| l.trim().to_string())
}

/// A progress message from one JSON line of `feldspar run --progress json`.
fn progress_message(line: &str) -> Option<String> {
    let v: serde_json::Value = serde_json::from_str(line).ok()?;
    let phase = v.get("phase")?.as_str()?;
    Some(match phase {
        "specimen" => match v.get("state").and_then(|s| s.as_str()) {
            Some("done") => format!(
                "specimen ready ({} particles)",
                v.get("particles").and_then(|p| p.as_u64()).unwrap_or(0)
            ),
            _ => "building the specimen".to_string(),
        },
        "finished" => "writing results".to_string(),
        p => format!(
            "{p}: strain {:.3} %  stress {:7.2} MPa  peak {:7.2} MPa  cracks {}  step {}",
            100.0
                * v.get("axial_strain")
                    .and_then(|x| x.as_f64())
                    .unwrap_or(0.0),
            v.get("axial_stress_mpa")
                .and_then(|x| x.as_f64())
                .unwrap_or(0.0),
            v.get("peak_mpa").and_then(|x| x.as_f64()).unwrap_or(0.0),
            v.get("cracks").and_then(|x| x.as_u64()).unwrap_or(0),
            v.get("step").and_then(|x| x.as_u64()).unwrap_or(0),
        ),
    })
}

/// Sends SIGTERM to a child (it writes a checkpoint and exits with code 130).
fn terminate(child: &Child) {
    if let Ok(pid) = i32::try_from(child.id()) {
        let _ = nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(pid),
            nix::sys::signal::Signal::SIGTERM,
        );
    }
}

fn spawn(exe: &Path, dir: &Path, resume: bool, opts: &RunnerOptions) -> Result<Child, CliError> {
    let log_path = dir.join(LOG_FILE);
    let mut log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log_path)
        .map_err(|e| io_error(&log_path, e))?;
    let _ = writeln!(
        log,
        "--- feldspar study: {} at unix time {}, {} thread(s) ---",
        if resume { "resuming" } else { "starting" },
        now_unix(),
        opts.threads
    );
    let mut cmd = Command::new(exe);
    cmd.arg("run");
    if resume {
        cmd.arg("--resume").arg(dir);
    } else {
        cmd.arg(dir.join(JOB_FILE)).arg("--out").arg(dir);
    }
    cmd.args(["--progress", "json", "--threads", &opts.threads.to_string()]);
    if let Some(s) = opts.checkpoint_interval {
        cmd.arg("--checkpoint-interval").arg(format!("{s:?}"));
    }
    cmd.stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::from(log));
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        // its own process group: a terminal's Ctrl-C reaches the study only, which passes it on
        cmd.process_group(0);
    }
    // the run stops (checkpoint, exit 130) when the study's process exits
    cmd.env(
        crate::job::STOP_WITH_PARENT_ENV,
        std::process::id().to_string(),
    );
    let child = cmd
        .spawn()
        .map_err(|e| CliError::Runtime(format!("cannot start {} run: {e}", exe.display())))?;
    // a plain write: the child clears temporary files of atomic writes from its folder as it
    // starts, and an unreadable marker only reads as "not running"
    let lock = dir.join(RUN_LOCK);
    std::fs::write(&lock, child.id().to_string()).map_err(|e| io_error(&lock, e))?;
    Ok(child)
}

/// Writes each run's `job.toml` (its resolved configuration) where it is missing or differs.
pub fn prepare_runs(study_dir: &Path, study: &Study) -> Result<(), CliError> {
    let runs = runs_dir(study_dir);
    for r in &study.runs {
        write_job(&runs.join(&r.dir), &r.config)?;
    }
    Ok(())
}

/// Creates the run folder `dir` and writes its `job.toml` where it is missing or differs.
pub fn write_job(dir: &Path, config: &feldspar_config::Config) -> Result<(), CliError> {
    std::fs::create_dir_all(dir).map_err(|e| io_error(dir, e))?;
    let job = dir.join(JOB_FILE);
    let text = config.to_toml_string();
    if std::fs::read_to_string(&job).ok().as_deref() != Some(text.as_str()) {
        feldspar_report::atomic::write_atomic(&job, text.as_bytes())?;
    }
    Ok(())
}

fn one_line(s: &str) -> String {
    let s = s.replace('\n', " ");
    if s.chars().count() > 160 {
        format!("{}...", s.chars().take(157).collect::<String>())
    } else {
        s
    }
}

/// Runs every unfinished run of `dirs` (folder names under `runs/`, each with its `job.toml`)
/// in `study_dir`; `name` (e.g. "study NAME") heads its progress lines.
pub fn run_all(
    study_dir: &Path,
    name: &str,
    dirs: &[String],
    opts: &RunnerOptions,
    signals: &Signals,
) -> Result<Outcome, CliError> {
    let exe = std::env::current_exe()
        .map_err(|e| CliError::Runtime(format!("cannot find the feldspar binary: {e}")))?;
    let runs = runs_dir(study_dir);
    let total = dirs.len();
    let mut out = Outcome::default();
    let mut queue: VecDeque<usize> = VecDeque::new();
    let mut elsewhere: Vec<usize> = Vec::new();
    for (i, r) in dirs.iter().enumerate() {
        let dir = runs.join(r);
        match run_state(&dir) {
            RunState::Done(_) => out.kept += 1,
            RunState::Running(_) => elsewhere.push(i),
            RunState::Failed(_) if !opts.retry_failed => out.failed += 1,
            RunState::Failed(_) => {
                let _ = std::fs::remove_file(dir.join(FAILED_FILE));
                queue.push_back(i);
            }
            RunState::Pending(_) => queue.push_back(i),
        }
    }

    let multi = MultiProgress::with_draw_target(if opts.progress {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    });
    let plain = opts.progress && multi.is_hidden();
    let main = multi.add(ProgressBar::new(total as u64));
    main.set_style(
        ProgressStyle::with_template(
            "study [{elapsed_precise}] {bar:28.cyan/blue} {pos}/{len} runs {msg}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    main.set_position(out.kept as u64);
    let say = |msg: String| {
        if plain {
            eprintln!("{msg}");
        } else if opts.progress {
            multi.suspend(|| eprintln!("{msg}"));
        }
    };
    if opts.progress {
        say(format!(
            "{}: {total} runs, {} finished before, {} to run, {} at a time with {} thread(s) each{}",
            name,
            out.kept,
            queue.len() + elsewhere.len(),
            opts.jobs,
            opts.threads,
            if out.failed > 0 {
                format!("; {} failed before (not retried: --retry-failed)", out.failed)
            } else {
                String::new()
            }
        ));
    }
    let run_style = ProgressStyle::with_template("  {prefix:.bold} [{elapsed_precise}] {msg}")
        .expect("valid template");

    let mut active: Vec<Active> = Vec::new();
    let mut forwarded = false;
    let mut done_count = out.kept;
    loop {
        if signals.raised() && !forwarded {
            forwarded = true;
            out.interrupted = true;
            for a in &active {
                terminate(&a.child);
            }
            say(format!(
                "signal received: {} run(s) write their checkpoints and stop; run the same command again to continue",
                active.len()
            ));
        }
        // runs another process was working on: queue them once it has let go
        elsewhere.retain(|&i| {
            let dir = runs.join(&dirs[i]);
            match run_state(&dir) {
                RunState::Running(_) => true,
                RunState::Done(_) => {
                    out.kept += 1;
                    done_count += 1;
                    main.set_position(done_count as u64);
                    false
                }
                _ => {
                    queue.push_back(i);
                    false
                }
            }
        });
        while !forwarded && active.len() < opts.jobs {
            let Some(i) = queue.pop_front() else { break };
            let r = &dirs[i];
            let dir = runs.join(r);
            let resume = dir.join(CHECKPOINT_FILE).exists();
            let mut child = spawn(&exe, &dir, resume, opts)?;
            if resume {
                out.resumed += 1;
            }
            let bar = multi.add(ProgressBar::new_spinner());
            bar.set_style(run_style.clone());
            bar.set_prefix(r.clone());
            bar.set_message(if resume { "resuming" } else { "starting" });
            if plain {
                eprintln!(
                    "[{}/{total}] {} {}",
                    done_count + active.len() + 1,
                    if resume { "resuming" } else { "starting" },
                    r
                );
            }
            let stdout = child.stdout.take().expect("piped stdout");
            let b = bar.clone();
            let reader = std::thread::spawn(move || {
                for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                    if let Some(m) = progress_message(&line) {
                        b.set_message(m);
                    }
                }
            });
            active.push(Active {
                index: i,
                child,
                bar,
                reader: Some(reader),
                started: Instant::now(),
            });
        }
        main.set_message(format!(
            "({} running, {} failed{})",
            active.len(),
            out.failed,
            if elsewhere.is_empty() {
                String::new()
            } else {
                format!(", {} run by another process", elsewhere.len())
            }
        ));
        if active.is_empty() && (queue.is_empty() || forwarded) && elsewhere.is_empty() {
            break;
        }
        if active.is_empty() && forwarded {
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
        let mut k = 0;
        while k < active.len() {
            let status = active[k]
                .child
                .try_wait()
                .map_err(|e| CliError::Runtime(format!("waiting for a run: {e}")))?;
            let Some(status) = status else {
                k += 1;
                continue;
            };
            let mut a = active.swap_remove(k);
            if let Some(h) = a.reader.take() {
                let _ = h.join();
            }
            a.bar.finish_and_clear();
            multi.remove(&a.bar);
            let r = &dirs[a.index];
            let dir = runs.join(r);
            let _ = std::fs::remove_file(dir.join(RUN_LOCK));
            let secs = a.started.elapsed().as_secs_f64();
            #[cfg(unix)]
            let signal = std::os::unix::process::ExitStatusExt::signal(&status);
            #[cfg(not(unix))]
            let signal: Option<i32> = None;
            match status.code() {
                Some(0) if dir.join(SUMMARY_FILE).exists() => {
                    out.finished += 1;
                    done_count += 1;
                    main.set_position(done_count as u64);
                    let what = match run_state(&dir) {
                        RunState::Done(s) => {
                            let label = feldspar_lab::TestKind::ALL
                                .into_iter()
                                .find(|k| k.name() == s.test)
                                .map_or("peak", |k| k.strength_label());
                            s.peak_stress_mpa
                                .map_or(String::new(), |p| format!("{label} {p:.2} MPa"))
                        }
                        _ => String::new(),
                    };
                    say(format!(
                        "[{done_count}/{total}] done {} ({what}, {secs:.1} s)",
                        r
                    ));
                }
                Some(130) => {
                    out.unfinished += 1;
                    say(format!(
                        "stopped {} (checkpoint written; it resumes next time)",
                        r
                    ));
                }
                None if forwarded => {
                    out.unfinished += 1;
                    say(format!("stopped {} by a signal", r));
                }
                code => {
                    let log = std::fs::read_to_string(dir.join(LOG_FILE)).unwrap_or_default();
                    let error = match (code, signal) {
                        (Some(0), _) => "exited with code 0 but wrote no summary.json".to_string(),
                        (None, Some(s)) => format!("killed by signal {s}"),
                        _ => error_from_log(&log),
                    };
                    let f = Failure {
                        exit_code: code,
                        signal,
                        error,
                    };
                    let text = serde_json::to_string_pretty(&f).expect("plain data");
                    feldspar_report::atomic::write_atomic(&dir.join(FAILED_FILE), text.as_bytes())?;
                    out.failed += 1;
                    say(format!(
                        "failed {} (exit code {}): {}; the log is {}",
                        r,
                        code.map_or("none".to_string(), |c| c.to_string()),
                        one_line(&f.error),
                        dir.join(LOG_FILE).display()
                    ));
                }
            }
        }
        if forwarded && active.is_empty() {
            break;
        }
    }
    out.unfinished += queue.len();
    main.finish_and_clear();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_error_is_the_last_error_line_with_its_continuation() {
        let log = "--- start ---\nerror: old\n--- resume ---\nUCS: building\nerror: the test stopped at step 5: blew up\n  the last checkpoint is kept\nnext\n";
        assert_eq!(
            error_from_log(log),
            "the test stopped at step 5: blew up the last checkpoint is kept"
        );
        assert_eq!(error_from_log("a\nb\n\n"), "b");
    }

    #[test]
    fn progress_lines_become_messages() {
        let m = progress_message(
            r#"{"phase":"loading","test":"ucs","step":120,"axial_strain":0.001,"axial_stress_mpa":50.0,"peak_mpa":50.0,"cracks":3}"#,
        )
        .unwrap();
        assert!(m.contains("0.100 %") && m.contains("cracks 3"), "{m}");
        assert!(progress_message("not json").is_none());
    }
}
