//! `feldspar study submit --slurm` against a real Slurm: `scripts/slurm-local.sh` brings up a
//! single-node cluster on localhost (munged, slurmctld and slurmd in a temporary folder), the
//! tiny study of tests/study.rs runs as a job array plus its collect job, and its study.csv
//! must equal that of the same study run by `feldspar study` on this machine. Then the two
//! tasks of a slower study are stopped mid-way, one as Slurm does before a time limit (SIGTERM
//! to its batch shell), one by `scancel`, and the resubmitted study resumes both from their
//! checkpoints, again to the study.csv of `feldspar study`.
//!
//! Runs only where Slurm is installed (`slurmctld` on PATH or in /usr/sbin; Debian's munge,
//! slurmctld, slurmd and slurm-client, which .ci/run installs) and as root; elsewhere it says
//! why and passes.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{
    assert_code, csv_without_wall, feldspar, read, text, BIN, SLOW_STUDY, TINY_BTS,
    TINY_CALIBRATION, TINY_STUDY, TINY_UCS,
};

/// How long a job array and its collect job may take before the test fails.
const JOB_TIMEOUT: Duration = Duration::from_secs(300);

/// Why this machine cannot run the test, if it cannot.
fn why_skip() -> Option<String> {
    let on_path = Command::new("sh")
        .args(["-c", "command -v slurmctld"])
        .stdout(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !on_path && !Path::new("/usr/sbin/slurmctld").exists() {
        return Some(
            "no slurmctld on PATH or in /usr/sbin (apt-get install munge slurmctld slurmd \
             slurm-client)"
                .into(),
        );
    }
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        return Some("not root (scripts/slurm-local.sh runs the daemons as SlurmUser=root)".into());
    }
    None
}

/// The single-node cluster of `scripts/slurm-local.sh` in a folder; dropping it stops the
/// daemons (also when the test fails), and removes the folder when the test passed.
struct Cluster {
    dir: PathBuf,
    script: PathBuf,
    conf: PathBuf,
    path: String,
}

impl Cluster {
    fn start(dir: &Path) -> Cluster {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/slurm-local.sh");
        let t0 = Instant::now();
        let o = Command::new("bash")
            .arg(&script)
            .arg("start")
            .arg(dir)
            .stdin(Stdio::null())
            .output()
            .unwrap();
        let c = Cluster {
            dir: dir.to_path_buf(),
            script,
            conf: dir.join("slurm.conf"),
            path: format!("/usr/sbin:{}", std::env::var("PATH").unwrap_or_default()),
        };
        assert!(
            o.status.success(),
            "slurm-local.sh start failed:\n{}{}",
            text(&o.stdout),
            text(&o.stderr)
        );
        eprintln!("cluster up in {:.1} s", t0.elapsed().as_secs_f64());
        c
    }

    /// A command with SLURM_CONF and /usr/sbin on PATH.
    fn cmd(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf)
            .env("PATH", &self.path)
            .stdin(Stdio::null());
        c
    }

    /// A Slurm client's stdout; panics with its stderr when it fails.
    fn client(&self, program: &str, args: &[&str]) -> String {
        let o = self.cmd(program).args(args).output().unwrap();
        assert!(
            o.status.success(),
            "{program} {}: {}",
            args.join(" "),
            text(&o.stderr)
        );
        text(&o.stdout)
    }

    /// The daemons' logs, the last lines of each, for a failure message.
    fn logs(&self) -> String {
        let mut s = String::new();
        for name in ["slurmctld", "slurmd"] {
            let t = std::fs::read_to_string(self.dir.join("log").join(format!("{name}.log")))
                .unwrap_or_default();
            let lines: Vec<&str> = t.lines().collect();
            s += &format!("--- {name}.log\n");
            for l in &lines[lines.len().saturating_sub(15)..] {
                s += l;
                s.push('\n');
            }
        }
        s
    }

    /// Waits until none of `jobs` is queued or running any more.
    fn wait(&self, jobs: &[&str]) {
        let t0 = Instant::now();
        let list = jobs.join(",");
        loop {
            let o = self
                .cmd("squeue")
                .args(["-h", "-j", &list, "-o", "%i %T"])
                .output()
                .unwrap();
            let out = text(&o.stdout);
            if o.status.success() && out.trim().is_empty() {
                return;
            }
            assert!(
                t0.elapsed() < JOB_TIMEOUT,
                "jobs {list} still queued after {} s:\n{out}{}\n{}",
                JOB_TIMEOUT.as_secs(),
                text(&o.stderr),
                self.logs()
            );
            std::thread::sleep(Duration::from_millis(250));
        }
    }

    /// (task id, JobState, ExitCode) of each job of `job` (an array's tasks, or the one job),
    /// from `scontrol -o show job`.
    fn states(&self, job: &str) -> Vec<(String, String, String)> {
        let out = self.client("scontrol", &["-o", "show", "job", job]);
        let field = |line: &str, key: &str| {
            line.split_whitespace()
                .find_map(|w| w.strip_prefix(key))
                .unwrap_or("")
                .to_string()
        };
        let mut v: Vec<(String, String, String)> = out
            .lines()
            .filter(|l| !l.trim().is_empty())
            .map(|l| {
                (
                    field(l, "ArrayTaskId="),
                    field(l, "JobState="),
                    field(l, "ExitCode="),
                )
            })
            .collect();
        v.sort();
        v
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let o = Command::new("bash")
            .arg(&self.script)
            .arg("stop")
            .arg(&self.dir)
            .stdin(Stdio::null())
            .output();
        match o {
            Ok(o) if o.status.success() => {
                if !std::thread::panicking() {
                    let _ = std::fs::remove_dir_all(&self.dir);
                }
            }
            Ok(o) => eprintln!("slurm-local.sh stop failed: {}", text(&o.stderr)),
            Err(e) => eprintln!("cannot run slurm-local.sh stop: {e}"),
        }
    }
}

/// The work folder, removed when the test passes.
struct Work(PathBuf);

impl Drop for Work {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// `feldspar study submit s.toml --slurm --out OUT` in `dir`: what it prints, and the array's
/// and the collect job's ids from it.
fn submit(c: &Cluster, dir: &Path, out: &str) -> (String, String, String) {
    let o = c
        .cmd(BIN)
        .args(["study", "submit", "s.toml", "--slurm", "--out", out])
        .current_dir(dir)
        .output()
        .unwrap();
    assert_code(&o, 0);
    let s = text(&o.stdout);
    // "submitted job array ID (N tasks) and collect job ID (after it)"
    let words: Vec<&str> = s
        .lines()
        .find(|l| l.starts_with("submitted job array "))
        .unwrap_or_else(|| panic!("no job ids in:\n{s}"))
        .split_whitespace()
        .collect();
    let collect = words.iter().position(|w| *w == "collect").unwrap() + 2;
    (words[3].to_string(), words[collect].to_string(), s)
}

#[track_caller]
fn assert_done(c: &Cluster, job: &str, tasks: usize) {
    let states = c.states(job);
    assert_eq!(states.len(), tasks, "{states:?}");
    for (task, state, code) in &states {
        assert!(
            state == "COMPLETED" && code == "0:0",
            "job {job} task {task:?}: {state} {code}\n{}",
            c.logs()
        );
    }
}

#[test]
fn a_study_runs_as_a_slurm_job_array_and_resumes_its_stopped_tasks() {
    if let Some(why) = why_skip() {
        eprintln!("skipped: {why}");
        return;
    }
    let work = Work(
        std::env::temp_dir().join(format!("feldspar-study-slurm-test-{}", std::process::id())),
    );
    let d = work.0.clone();
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("ucs.toml"), TINY_UCS).unwrap();
    std::fs::write(d.join("bts.toml"), TINY_BTS).unwrap();
    std::fs::write(d.join("s.toml"), TINY_STUDY).unwrap();
    let c = Cluster::start(&d.join("cluster"));

    // the four runs of the tiny study as a job array, then the collect job
    let t0 = Instant::now();
    let (array, collect, _) = submit(&c, &d, "slurm");
    c.wait(&[&array, &collect]);
    eprintln!(
        "4-run job array and collect job done in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    assert_done(&c, &array, 4);
    assert_done(&c, &collect, 1);
    for i in 0..4 {
        assert!(
            d.join(format!("slurm/slurm/task-{i}.out")).exists(),
            "task {i}"
        );
    }
    assert!(d.join("slurm/report.html").exists());
    let o = feldspar(&d, &["study", "status", "slurm"]);
    assert_code(&o, 0);
    let s = text(&o.stdout);
    assert!(
        s.contains("4 runs: 4 done, 0 running, 0 failed, 0 pending, 0 stale"),
        "{s}"
    );
    // the same numbers as `feldspar study` here
    let t0 = Instant::now();
    let o = feldspar(&d, &["study", "s.toml", "--out", "local", "--quiet"]);
    eprintln!(
        "the same study by `feldspar study`: {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    assert_code(&o, 0);
    assert_eq!(
        csv_without_wall(&d.join("slurm/study.csv")),
        csv_without_wall(&d.join("local/study.csv"))
    );

    // a study of two slow runs, both stopped mid-way once they have a checkpoint: task 0 by
    // SIGTERM to its batch shell (what `--signal=B:TERM@120` does before a time limit), task 1
    // by `scancel` (SIGTERM to every process of the task, SIGKILL after KillWait)
    std::fs::write(d.join("s.toml"), SLOW_STUDY).unwrap();
    let t0 = Instant::now();
    let (array, collect, _) = submit(&c, &d, "slow");
    let runs: Vec<PathBuf> = read(&d.join("slow/slurm/runs.txt"))
        .lines()
        .map(|l| d.join("slow/runs").join(l))
        .collect();
    assert_eq!(runs.len(), 2);
    while !runs.iter().all(|r| r.join("checkpoint.bin").exists()) {
        assert!(
            t0.elapsed() < JOB_TIMEOUT,
            "the runs wrote no checkpoints: {:?}\n{}",
            c.states(&array),
            c.logs()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    c.client(
        "scancel",
        &["--batch", "--signal=TERM", &format!("{array}_0")],
    );
    c.client("scancel", &[&format!("{array}_1")]);
    c.wait(&[&array, &collect]);
    let states = c.states(&array);
    eprintln!(
        "2 tasks stopped mid-way in {:.1} s: {states:?}",
        t0.elapsed().as_secs_f64()
    );
    for r in &runs {
        assert!(
            !r.join("summary.json").exists(),
            "{} finished before it was stopped: {states:?}",
            r.display()
        );
        assert!(r.join("checkpoint.bin").exists(), "{}", r.display());
    }
    // task 0 exits with 130 (feldspar's code for a run stopped with its checkpoint written),
    // task 1 is cancelled
    let got: Vec<(&str, &str)> = states
        .iter()
        .map(|(_, s, e)| (s.as_str(), e.as_str()))
        .collect();
    assert_eq!(got.len(), 2, "{states:?}");
    assert_eq!(got[0], ("FAILED", "130:0"), "{states:?}");
    assert_eq!(got[1].0, "CANCELLED", "{states:?}");
    assert_done(&c, &collect, 1);
    let o = feldspar(&d, &["study", "status", "slow"]);
    let s = text(&o.stdout);
    assert!(
        s.contains("2 runs: 0 done, 0 running, 0 failed, 2 pending"),
        "{s}"
    );
    assert_eq!(s.matches("checkpoint: resumes").count(), 2, "{s}");

    // submitted again: both resume from their checkpoints and finish
    let t0 = Instant::now();
    let (array, collect, printed) = submit(&c, &d, "slow");
    assert!(printed.contains("2 of 2 runs to run"), "{printed}");
    c.wait(&[&array, &collect]);
    eprintln!(
        "resubmitted: 2 tasks resumed and collected in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    assert_done(&c, &array, 2);
    assert_done(&c, &collect, 1);
    for r in &runs {
        assert!(
            read(&r.join("run.log")).contains("resuming"),
            "{} did not resume",
            r.display()
        );
    }
    let o = feldspar(&d, &["study", "status", "slow"]);
    let s = text(&o.stdout);
    assert!(
        s.contains("2 runs: 2 done, 0 running, 0 failed, 0 pending, 0 stale"),
        "{s}"
    );
    let o = feldspar(&d, &["study", "s.toml", "--out", "slow-local", "--quiet"]);
    assert_code(&o, 0);
    assert_eq!(
        csv_without_wall(&d.join("slow/study.csv")),
        csv_without_wall(&d.join("slow-local/study.csv"))
    );

    // a calibration submitted as one job ends as it does here
    std::fs::write(d.join("cal.toml"), TINY_CALIBRATION).unwrap();
    let t0 = Instant::now();
    let o = c
        .cmd(BIN)
        .args([
            "calibrate",
            "cal.toml",
            "--slurm",
            "--out",
            "cal-slurm",
            "--jobs",
            "2",
        ])
        .current_dir(&d)
        .output()
        .unwrap();
    assert_code(&o, 0);
    let s = text(&o.stdout);
    // "submitted calibration NAME as job ID (N CPUs); ..."
    let words: Vec<&str> = s.split_whitespace().collect();
    let job = words[words
        .iter()
        .position(|w| *w == "job")
        .unwrap_or_else(|| panic!("{s}"))
        + 1];
    c.wait(&[job]);
    eprintln!(
        "calibration job done in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    assert_done(&c, job, 1);
    let o = feldspar(
        &d,
        &["calibrate", "cal.toml", "--out", "cal-local", "--quiet"],
    );
    assert_code(&o, 0);
    // the same file but for where it came from (the job names it by its absolute path)
    let without_source = |p: &Path| -> Vec<String> {
        read(p)
            .lines()
            .filter(|l| !l.trim_start().starts_with("\"source\""))
            .map(str::to_string)
            .collect()
    };
    assert_eq!(
        without_source(&d.join("cal-slurm/calibration.json")),
        without_source(&d.join("cal-local/calibration.json"))
    );
    assert_eq!(
        read(&d.join("cal-slurm/history.csv")),
        read(&d.join("cal-local/history.csv"))
    );
    drop(c);
}
