//! End-to-end tests of `feldspar study` on tiny specimens (a few hundred particles, about a
//! second per run).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use base64::Engine as _;

mod common;
use common::{
    assert_code, csv_without_wall, feldspar, read, text, TestDir, BIN, SLOW_STUDY, TINY_BTS,
    TINY_STUDY, TINY_UCS,
};

/// A fresh folder with the tiny base jobs (ucs.toml, bts.toml) and `study` as s.toml.
fn study_dir(tag: &str, study: &str) -> TestDir {
    let d = TestDir::new(tag);
    d.write("ucs.toml", TINY_UCS);
    d.write("bts.toml", TINY_BTS);
    d.write("s.toml", study);
    d
}

/// The run folders of a study folder, sorted.
fn run_dirs(out: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(out.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    v.sort();
    v
}

/// How many sessions of `feldspar run` a run folder has seen (its log's headers).
fn sessions(run: &Path) -> usize {
    read(&run.join("run.log"))
        .lines()
        .filter(|l| l.starts_with("--- feldspar study:"))
        .count()
}

#[test]
fn a_study_runs_collects_and_keeps_finished_runs() {
    let d = study_dir("resume", TINY_STUDY);
    let o = feldspar(
        d.path(),
        &["study", "s.toml", "--out", "out", "--jobs", "2"],
    );
    assert_code(&o, 0);
    let stdout = text(&o.stdout);
    assert!(
        stdout.contains("fine") && stdout.contains("coarse"),
        "{stdout}"
    );
    let out = d.join("out");
    let runs = run_dirs(&out);
    assert_eq!(runs.len(), 4);
    for r in &runs {
        assert!(r.join("summary.json").exists(), "{}", r.display());
        assert!(!r.join("checkpoint.bin").exists());
        assert_eq!(sessions(r), 1);
    }
    let csv = read(&out.join("study.csv"));
    let head = csv.lines().next().unwrap();
    assert!(head.starts_with("run,case,test,seed,grains.max_diameter,grains.min_diameter,status,ucs_mpa,bts_mpa,youngs_modulus_gpa,poisson_ratio,ucs_bts_ratio,strain_at_peak,biaxial_peak_mpa,confining_stress_mpa,direct_tension_mpa,crack_initiation_mpa,crack_damage_mpa,intragrain_tensile,intragrain_shear,intergrain_tensile,intergrain_shear,cracks_total,steps,wall_seconds"), "{head}");
    assert_eq!(csv.lines().count(), 5);
    assert!(csv.lines().skip(1).all(|l| l.contains(",done,")), "{csv}");
    let groups = read(&out.join("groups.csv"));
    assert!(groups
        .lines()
        .next()
        .unwrap()
        .contains("ucs_mpa_mean,ucs_mpa_std,ucs_mpa_n"));
    assert_eq!(groups.lines().count(), 5, "two cases x two tests");

    // a finished run loses its summary: only that run runs again
    let redo = runs
        .iter()
        .find(|r| {
            r.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("coarse-bts")
        })
        .unwrap()
        .clone();
    let kept: Vec<(PathBuf, String)> = runs
        .iter()
        .filter(|r| **r != redo)
        .map(|r| (r.clone(), read(&r.join("summary.json"))))
        .collect();
    std::fs::remove_file(redo.join("summary.json")).unwrap();
    let o = feldspar(d.path(), &["study", "s.toml", "--out", "out", "--quiet"]);
    assert_code(&o, 0);
    assert!(
        text(&o.stdout).contains("1 finished (0 resumed from checkpoints), 3 kept"),
        "{}",
        text(&o.stdout)
    );
    assert_eq!(sessions(&redo), 2);
    for (r, s) in &kept {
        assert_eq!(sessions(r), 1, "{} ran again", r.display());
        assert_eq!(&read(&r.join("summary.json")), s);
    }
    // the same results (runs are deterministic); only the rerun's wall time differs
    let again = read(&out.join("study.csv"));
    let first = d.write("first.csv", &csv);
    assert_eq!(
        csv_without_wall(&first),
        csv_without_wall(&out.join("study.csv"))
    );

    // status
    let o = feldspar(d.path(), &["study", "status", "out"]);
    assert_code(&o, 0);
    let s = text(&o.stdout);
    assert!(
        s.contains("4 runs: 4 done, 0 running, 0 failed, 0 pending, 0 stale"),
        "{s}"
    );

    // the report: every figure as a data URI, both tables, the study file, the reference
    let html = read(&out.join("report.html"));
    let figures: Vec<PathBuf> = std::fs::read_dir(out.join("figures"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    for want in [
        "ucs.png",
        "bts.png",
        "ucs_bts.png",
        "cracks.png",
        "grain_sizes.png",
    ] {
        assert!(out.join("figures").join(want).exists(), "{want}");
    }
    for f in &figures {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        let b64 = base64::engine::general_purpose::STANDARD.encode(std::fs::read(f).unwrap());
        assert!(
            html.contains(&format!(
                "alt=\"{name}\" src=\"data:image/png;base64,{b64}\""
            )),
            "{name} is not embedded"
        );
    }
    assert_eq!(
        html.matches("data:image/png;base64,").count(),
        figures.len()
    );
    assert!(html.contains("<table id=\"groups\">") && html.contains("<table id=\"runs\">"));
    for r in &runs {
        let name = r.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            html.contains(&format!("<td class=\"t\">{name}</td>")),
            "{name}"
        );
    }
    assert!(html.contains("made-up values") && html.contains("<pre id=\"study-file\">"));
    assert!(html.contains(env!("CARGO_PKG_VERSION")));
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "self-contained"
    );

    // collect again from the folder alone
    std::fs::remove_file(out.join("report.html")).unwrap();
    let o = feldspar(d.path(), &["study", "collect", "out", "--quiet"]);
    assert_code(&o, 0);
    assert!(out.join("report.html").exists());
    assert_eq!(read(&out.join("study.csv")), again);
}

#[test]
fn an_interrupted_study_resumes_its_runs_from_their_checkpoints() {
    // slow platens so that each run lasts a few seconds
    let d = study_dir("interrupt", SLOW_STUDY);
    let mut child = Command::new(BIN)
        .args(["study", "s.toml", "--out", "out", "--jobs", "2", "--quiet"])
        .current_dir(d.path())
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // wait until both runs have checkpointed (after their specimens), then stop the study
    let t0 = Instant::now();
    loop {
        let ready = d.join("out/runs").exists() && {
            let runs = run_dirs(&d.join("out"));
            runs.len() == 2 && runs.iter().all(|r| r.join("checkpoint.bin").exists())
        };
        if ready || t0.elapsed() > Duration::from_secs(60) {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    // SAFETY: signalling our own child.
    unsafe {
        libc::kill(child.id() as i32, libc::SIGTERM);
    }
    let status = child.wait().unwrap();
    let out = d.join("out");
    let interrupted: Vec<PathBuf> = run_dirs(&out)
        .into_iter()
        .filter(|r| !r.join("summary.json").exists())
        .collect();
    if status.code() == Some(130) {
        assert!(!interrupted.is_empty());
        for r in &interrupted {
            assert!(r.join("checkpoint.bin").exists(), "{}", r.display());
        }
        let o = feldspar(d.path(), &["study", "status", "out"]);
        assert!(
            text(&o.stdout).contains("checkpoint: resumes"),
            "{}",
            text(&o.stdout)
        );
    } else {
        // the machine was fast enough to finish first; the rest still holds
        assert_eq!(status.code(), Some(0));
    }
    let o = feldspar(d.path(), &["study", "s.toml", "--out", "out", "--quiet"]);
    assert_code(&o, 0);
    for r in &interrupted {
        assert!(
            read(&r.join("run.log")).contains("resuming"),
            "{}",
            r.display()
        );
    }
    // the same numbers as a study that was never interrupted
    let o = feldspar(d.path(), &["study", "s.toml", "--out", "ref", "--quiet"]);
    assert_code(&o, 0);
    assert_eq!(
        csv_without_wall(&out.join("study.csv")),
        csv_without_wall(&d.join("ref/study.csv"))
    );
}

#[test]
fn a_failed_run_is_recorded_the_rest_go_on_and_edits_make_runs_stale() {
    // the "crush" case crushes the specimen (platens at 200 m/s): seating cannot settle, and
    // the run stops with exit 1 and an error that names the loading rate
    let study = r#"
base = "ucs.toml"
[[case]]
name = "ok"
[[case]]
name = "crush"
set = { "test.loading_rate" = 200, "test.stop_fraction" = 0.001, "test.max_strain" = 0.5 }
"#;
    let d = study_dir("fail", study);
    let o = feldspar(d.path(), &["study", "s.toml", "--out", "out", "--quiet"]);
    assert_code(&o, 1);
    assert!(
        text(&o.stderr).contains("1 run(s) failed"),
        "{}",
        text(&o.stderr)
    );
    let o = feldspar(d.path(), &["study", "status", "out"]);
    let s = text(&o.stdout);
    assert!(
        s.contains("1 done, 0 running, 1 failed, 0 pending, 0 stale"),
        "{s}"
    );
    assert!(s.contains("exit code 1: the test stopped"), "{s}");
    let csv = read(&d.join("out/study.csv"));
    let crush = csv.lines().find(|l| l.starts_with("crush-")).unwrap();
    assert!(
        crush.contains(",failed,") && crush.contains("test.loading_rate"),
        "{crush}"
    );

    // a rerun keeps the failure (runs are deterministic) and runs nothing
    let o = feldspar(d.path(), &["study", "s.toml", "--out", "out", "--quiet"]);
    assert_code(&o, 1);
    assert!(
        text(&o.stdout).contains("0 finished"),
        "{}",
        text(&o.stdout)
    );

    // edit the study: the crushed run's inputs change, its folder is stale and not collected
    d.write("s.toml", &study.replace("200", "0.05"));
    let o = feldspar(d.path(), &["study", "s.toml", "--out", "out", "--quiet"]);
    assert_code(&o, 0);
    let o = feldspar(d.path(), &["study", "status", "out"]);
    let s = text(&o.stdout);
    assert!(
        s.contains("2 done, 0 running, 0 failed, 0 pending, 1 stale"),
        "{s}"
    );
    let csv = read(&d.join("out/study.csv"));
    assert_eq!(csv.lines().count(), 3);
    assert!(!csv.contains(",failed,"), "{csv}");
}

#[test]
fn bad_studies_exit_2_before_anything_runs() {
    let cases: [(&str, &[&str]); 5] = [
        (
            "base = \"ucs.toml\"\nseed = [1]\n",
            &["s.toml", "unknown field `seed`"],
        ),
        (
            "base = \"ucs.toml\"\ntests = [\"bts\"]\n",
            &["key tests", "no base job runs \"bts\""],
        ),
        (
            "base = \"ucs.toml\"\n[[case]]\nname = \"A\"\nset = { \"grains.preset\" = \"F\" }\n",
            &["case \"A\"", "grains.preset", "\"E\""],
        ),
        (
            "base = \"nope.toml\"\n",
            &["key base", "cannot read the job file"],
        ),
        (
            "base = \"ucs.toml\"\nrealizations = 0\n",
            &["key realizations", "1 to 10000", "line 2"],
        ),
    ];
    for (study, wants) in cases {
        let d = study_dir("bad", study);
        let o = feldspar(d.path(), &["study", "s.toml", "--out", "out"]);
        assert_code(&o, 2);
        let e = text(&o.stderr);
        assert!(
            e.starts_with("error: ") && e.trim_end().lines().count() == 1,
            "{e}"
        );
        for w in wants {
            assert!(e.contains(w), "{w:?} not in {e}");
        }
        assert!(!d.join("out").exists(), "nothing written for {study}");
    }
}

#[test]
fn built_in_studies_list_print_and_validate() {
    let d = TestDir::new("examples");
    let o = feldspar(d.path(), &["study", "example"]);
    assert_code(&o, 0);
    let list = text(&o.stdout);
    assert!(list.contains("alashan-grain-size ") && list.contains("alashan-grain-size-quick"));
    let o = feldspar(d.path(), &["study", "example", "alashan-grain-size"]);
    assert_code(&o, 0);
    d.write("gs.toml", &text(&o.stdout));
    let o = feldspar(d.path(), &["study", "gs.toml", "--dry-run"]);
    assert_code(&o, 0);
    let s = text(&o.stdout);
    assert!(
        s.contains("40 runs (5 cases x 2 tests x seeds), all valid"),
        "{s}"
    );
    assert!(
        s.contains("runs/A-ucs-s1-") && s.contains("runs/E-bts-s4-"),
        "{s}"
    );
    let o = feldspar(
        d.path(),
        &["study", "example:alashan-grain-size-quick", "--dry-run"],
    );
    assert_code(&o, 0);
    assert!(text(&o.stdout).contains("all valid"));
    let o = feldspar(
        d.path(),
        &["study", "example:alashan-envelope", "--dry-run"],
    );
    assert_code(&o, 0);
    assert!(
        text(&o.stdout).contains("6 runs (3 cases x 2 tests x seeds), all valid"),
        "{}",
        text(&o.stdout)
    );
    let o = feldspar(d.path(), &["study", "example", "nope"]);
    assert_code(&o, 2);
    let o = feldspar(d.path(), &["study", "--help"]);
    assert_code(&o, 0);
    let h = text(&o.stdout);
    for w in [
        "study.csv",
        "groups.csv",
        "report.html",
        "resume",
        "stale",
        "Exit codes",
        "Examples",
    ] {
        assert!(h.contains(w), "`feldspar study --help` lacks {w:?}:\n{h}");
    }
    assert!(!d.join("feldspar-out").exists());
}

#[test]
fn submit_writes_a_job_array_of_the_unfinished_runs_and_calls_sbatch() {
    let study = "name = \"sub\"\nbase = \"ucs.toml\"\nseeds = [1, 2]\n";
    let d = study_dir("slurm", study);
    // a stand-in sbatch that records its arguments and answers with a job id
    let bin = d.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let fake = bin.join("sbatch");
    std::fs::write(
        &fake,
        format!(
            "#!/bin/sh\necho \"$@\" >> '{}'\necho 4242\n",
            d.join("sbatch.log").display()
        ),
    )
    .unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let submit = |extra: &[&str]| {
        let mut args = vec!["study", "submit", "s.toml", "--slurm", "--out", "out"];
        args.extend_from_slice(extra);
        Command::new(BIN)
            .args(&args)
            .current_dir(d.path())
            .env("PATH", &path)
            .stdin(Stdio::null())
            .output()
            .unwrap()
    };
    let o = submit(&["--", "--time=1:00:00"]);
    assert_code(&o, 0);
    let s = text(&o.stdout);
    assert!(
        s.contains("2 of 2 runs to run") && s.contains("squeue -j 4242"),
        "{s}"
    );
    let array = read(&d.join("out/slurm/array.sh"));
    assert!(array.contains("#SBATCH --array=0-1\n"), "{array}");
    let log = read(&d.join("sbatch.log"));
    let calls: Vec<&str> = log.lines().collect();
    assert_eq!(calls.len(), 2, "{log}");
    assert!(calls[0].starts_with("--parsable --time=1:00:00 ") && calls[0].ends_with("array.sh"));
    assert!(calls[1].contains("--dependency=afterany:4242") && calls[1].ends_with("collect.sh"));

    // what task 1 runs is line 1 of the list; run it as Slurm would, then resubmit: one left
    let tasks = read(&d.join("out/slurm/runs.txt"));
    let second = tasks.lines().nth(1).unwrap().to_string();
    let o = feldspar(d.path(), &["study", "task", "out", "1"]);
    assert_code(&o, 0);
    assert!(d
        .join("out/runs")
        .join(&second)
        .join("summary.json")
        .exists());
    let o = feldspar(d.path(), &["study", "task", "out", "2"]);
    assert_code(&o, 2);
    let o = submit(&["--no-submit"]);
    assert_code(&o, 0);
    assert!(
        text(&o.stdout).contains("1 of 2 runs to run"),
        "{}",
        text(&o.stdout)
    );
    assert!(read(&d.join("out/slurm/array.sh")).contains("#SBATCH --array=0-0\n"));
    assert_eq!(
        read(&d.join("sbatch.log")).lines().count(),
        2,
        "--no-submit calls nothing"
    );
}

/// Linux: the runs get SIGTERM when the study dies (PR_SET_PDEATHSIG), even by SIGKILL: none
/// is left running, and the study picks them up again from their checkpoints.
#[cfg(target_os = "linux")]
#[test]
fn a_study_killed_with_sigkill_leaves_no_orphans_and_resumes() {
    let d = study_dir("sigkill", SLOW_STUDY);
    let mut child = Command::new(BIN)
        .args(["study", "s.toml", "--out", "out", "--jobs", "2", "--quiet"])
        .current_dir(d.path())
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    let mut pids: Vec<(u32, String)> = Vec::new();
    while t0.elapsed() < Duration::from_secs(60) {
        let runs = if d.join("out/runs").exists() {
            run_dirs(&d.join("out"))
        } else {
            Vec::new()
        };
        if runs.len() == 2 && runs.iter().all(|r| r.join("checkpoint.bin").exists()) {
            pids = runs
                .iter()
                .filter_map(|r| {
                    let pid = std::fs::read_to_string(r.join(".running")).ok()?;
                    Some((
                        pid.trim().parse().ok()?,
                        r.file_name()?.to_string_lossy().into_owned(),
                    ))
                })
                .collect();
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(pids.len(), 2, "both runs started");
    child.kill().unwrap();
    child.wait().unwrap();
    // each run notices its parent's death and stops (with a checkpoint, or at once when the
    // kernel repeats the signal as the study's threads exit)
    let alive = |(pid, name): &(u32, String)| {
        std::fs::read(format!("/proc/{pid}/cmdline"))
            .is_ok_and(|c| String::from_utf8_lossy(&c).contains(name.as_str()))
    };
    let t0 = Instant::now();
    while pids.iter().any(alive) && t0.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(!pids.iter().any(alive), "a run outlived its study");
    let o = feldspar(d.path(), &["study", "s.toml", "--out", "out", "--quiet"]);
    assert_code(&o, 0);
    assert!(
        text(&o.stdout).contains("2 finished (2 resumed from checkpoints)"),
        "{}",
        text(&o.stdout)
    );
}

/// The first of `names` that is on PATH.
fn find_program(names: &[&str]) -> Option<String> {
    names
        .iter()
        .find(|n| {
            Command::new("sh")
                .args(["-c", &format!("command -v {n}")])
                .stdout(Stdio::null())
                .status()
                .is_ok_and(|s| s.success())
        })
        .map(|n| n.to_string())
}

/// report.html as a browser draws it: a headless Chromium screenshot of the page shows the
/// figures (their colours) and the tables. Needs Debian's `chromium` (.ci/run installs it);
/// without one the test says so and checks nothing.
#[test]
fn the_report_renders_in_headless_chromium() {
    let Some(browser) = find_program(&["chromium", "chromium-browser", "google-chrome"]) else {
        eprintln!("skipped: no chromium on PATH (apt-get install chromium)");
        return;
    };
    let d = study_dir("chromium", TINY_STUDY);
    let o = feldspar(d.path(), &["study", "s.toml", "--out", "out", "--quiet"]);
    assert_code(&o, 0);
    let report = d.join("out/report.html");
    let shot = d.join("shot.png");
    let profile = d.join("profile");
    let o = Command::new(&browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
            "--window-size=1300,4000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--screenshot={}", shot.display()))
        .arg(format!("file://{}", report.display()))
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert!(shot.exists(), "no screenshot: {}", text(&o.stderr));
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&shot).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let px = info.color_type.samples();
    let pixels: Vec<[u8; 3]> = buf[..info.buffer_size()]
        .chunks(px)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    let near = |c: [u8; 3], tol: i32| {
        pixels
            .iter()
            .any(|p| (0..3).all(|k| (i32::from(p[k]) - i32::from(c[k])).abs() <= tol))
    };
    // the plots' first series colour, and the crack colours of the stacked bars
    assert!(
        near([31, 119, 180], 12),
        "no error-bar plot in the screenshot"
    );
    assert!(
        near([220, 20, 20], 40) || near([215, 25, 28], 40),
        "no crack bars in the screenshot"
    );
    let dark = pixels.iter().filter(|p| p.iter().all(|&v| v < 90)).count();
    assert!(
        dark > 5_000,
        "no text or table lines drawn ({dark} dark pixels)"
    );
}

/// A study of UCS and biaxial runs over the confining stress gets its failure envelope: the
/// UCS, repeated by the grid with one result, counts once; Mohr-Coulomb and Hoek-Brown fits,
/// two figures and a report section.
#[test]
fn a_biaxial_study_collects_its_failure_envelope() {
    let d = TestDir::new("envelope");
    d.write("ucs.toml", TINY_UCS);
    d.write(
        "biaxial.toml",
        &format!("{TINY_UCS}\n[test]\nkind = \"biaxial\"\nconfining_stress = \"1 MPa\"\n"),
    );
    d.write(
        "s.toml",
        "tests = [\"ucs\", \"biaxial\"]\n[base]\nucs = \"ucs.toml\"\nbiaxial = \"biaxial.toml\"\n\
         [grid]\n\"test.confining_stress\" = [\"4 MPa\", \"8 MPa\"]\n",
    );
    let o = feldspar(
        d.path(),
        &["study", "s.toml", "--out", "out", "--jobs", "2", "--quiet"],
    );
    assert_code(&o, 0);
    let out = d.join("out");
    let csv = read(&out.join("envelope.csv"));
    assert_eq!(
        csv.lines().count(),
        4,
        "one UCS and two biaxial peaks:\n{csv}"
    );
    let env: serde_json::Value = serde_json::from_str(&read(&out.join("envelope.json"))).unwrap();
    let phi = env["friction_angle_deg"].as_f64().unwrap();
    let c = env["cohesion_mpa"].as_f64().unwrap();
    assert!(phi > 10.0 && phi < 80.0 && c > 0.0, "{env}");
    assert!(env["m_i"].as_f64().unwrap() > 0.0, "{env}");
    // three peaks, a line of two parameters: a standard error
    assert!(env["cohesion_se_mpa"].as_f64().unwrap() >= 0.0);
    for f in ["envelope.png", "mohr_circles.png"] {
        assert!(out.join("figures").join(f).exists(), "{f}");
    }
    let html = read(&out.join("report.html"));
    assert!(html.contains("Failure envelope") && html.contains("Hoek-Brown m_i"));
    // the held confining stresses are those of the grid
    let s3: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    assert_eq!(s3[0], 0.0);
    assert!(
        (s3[1] - 4.0).abs() < 0.2 && (s3[2] - 8.0).abs() < 0.4,
        "{s3:?}"
    );
    // study.csv: a biaxial row has its peak and confinement, a UCS row its UCS and no biaxial
    // columns; peaks and crack thresholds are those of envelope.csv, run by run
    let table = read(&out.join("study.csv"));
    let mut lines = table.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let envelope: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let mut seen = 0;
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let value = |name: &str| f[col(name)].parse::<f64>().ok();
        let e = envelope
            .iter()
            .find(|e| e[0] == f[col("run")])
            .unwrap_or_else(|| panic!("{line} is not in\n{csv}"));
        let number = |k: usize| e[k].parse::<f64>().ok();
        if f[col("test")] == "biaxial" {
            assert_eq!(value("biaxial_peak_mpa"), number(3), "{line}");
            assert!(value("confining_stress_mpa").unwrap() > 3.0, "{line}");
            assert!(value("ucs_mpa").is_none());
        } else {
            assert_eq!(value("ucs_mpa"), number(3), "{line}");
            assert!(value("biaxial_peak_mpa").is_none());
        }
        assert_eq!(value("crack_initiation_mpa"), number(4), "{line}");
        assert_eq!(value("crack_damage_mpa"), number(5), "{line}");
        assert!(value("direct_tension_mpa").is_none());
        seen += 1;
    }
    // the UCS test does not read the confining stress: both cases share one UCS run, so the
    // study ran three runs for its four rows
    assert_eq!(seen, 4);
    assert_eq!(run_dirs(&out).len(), 3, "{table}");
}
