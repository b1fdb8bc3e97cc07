//! End-to-end tests of the `feldspar` binary on tiny specimens (a few hundred particles).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{feldspar, read, text, TestDir, BIN, TINY_UCS};

#[track_caller]
fn assert_ok(o: &Output) {
    assert!(
        o.status.success(),
        "feldspar failed ({:?})\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        text(&o.stdout),
        text(&o.stderr)
    );
}

/// summary.json without the fields that may differ between equal runs.
fn summary_numbers(dir: &Path) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(&read(&dir.join("summary.json"))).unwrap();
    let m = v.as_object_mut().unwrap();
    m.remove("wall_seconds");
    m.remove("threads");
    v
}

#[track_caller]
fn assert_same_results(a: &Path, b: &Path) {
    for f in ["curve.csv", "cracks.csv"] {
        assert!(
            read(&a.join(f)) == read(&b.join(f)),
            "{f} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
    assert_eq!(summary_numbers(a), summary_numbers(b));
}

fn bad_config(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../feldspar-config/tests/configs/bad")
        .join(name)
}

#[test]
fn bad_configs_exit_2_with_one_line_and_write_nothing() {
    let d = TestDir::new("bad");
    let cases = [
        ("syntax-error.toml", "syntax"),
        ("unknown-key.toml", "specimen.widht"),
        ("wrong-unit.toml", "test.loading_rate"),
        ("bts-rectangle.toml", "test.kind"),
        ("biaxial-disk.toml", "test.kind"),
        ("biaxial-negative-confining.toml", "test.confining_stress"),
        ("tension-long-grips.toml", "test.grip_length"),
        ("fractions-sum.toml", "minerals"),
        ("negative-seed.toml", "seed"),
    ];
    for (file, key) in cases {
        let path = bad_config(file);
        assert!(path.exists(), "{}", path.display());
        let o = feldspar(d.path(), &["run", path.to_str().unwrap(), "--out", "out"]);
        assert_eq!(o.status.code(), Some(2), "{file}: {}", text(&o.stderr));
        let err = text(&o.stderr);
        assert_eq!(
            err.lines().count(),
            1,
            "{file}: one line expected, got {err:?}"
        );
        assert!(err.starts_with("error: "), "{file}: {err}");
        assert!(err.contains(key), "{file}: {err} should name {key}");
        assert!(
            !d.join("out").exists(),
            "{file}: the output folder was created"
        );
    }
    // a bad override, a missing file, and the specimen command
    let good = d.write("tiny.toml", TINY_UCS);
    let o = feldspar(
        d.path(),
        &[
            "run",
            good.to_str().unwrap(),
            "--set",
            "specimen.width=-1",
            "--out",
            "out",
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("specimen.width"),
        "{}",
        text(&o.stderr)
    );
    assert!(!d.join("out").exists());
    let o = feldspar(d.path(), &["run", "no-such-job.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).starts_with("error: "));
    assert!(!d.join("feldspar-out").exists());
    let o = feldspar(
        d.path(),
        &[
            "specimen",
            bad_config("unknown-shape.toml").to_str().unwrap(),
            "--out",
            "sp",
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(!d.join("sp").exists());
    // a bad flag is a usage error, also exit code 2
    let o = feldspar(d.path(), &["run", good.to_str().unwrap(), "--threads", "0"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn run_refuses_a_finished_or_unfinished_folder_without_force() {
    let d = TestDir::new("refuse");
    let job = d.write("tiny.toml", TINY_UCS);
    let job = job.to_str().unwrap();
    std::fs::create_dir_all(d.join("done")).unwrap();
    std::fs::write(d.join("done/summary.json"), "{\"marker\": 1}").unwrap();
    let o = feldspar(d.path(), &["run", job, "--out", "done"]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(err.contains("--force") && err.contains("--out"), "{err}");
    assert_eq!(read(&d.join("done/summary.json")), "{\"marker\": 1}");

    // the default folder is ./feldspar-out/<stem>
    std::fs::create_dir_all(d.join("feldspar-out/tiny")).unwrap();
    std::fs::write(d.join("feldspar-out/tiny/checkpoint.bin"), "x").unwrap();
    let o = feldspar(d.path(), &["run", job]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("--resume"), "{}", text(&o.stderr));

    // --force runs and replaces the old summary
    let o = feldspar(
        d.path(),
        &["run", job, "--out", "done", "--force", "--quiet"],
    );
    assert_ok(&o);
    let s: serde_json::Value = serde_json::from_str(&read(&d.join("done/summary.json"))).unwrap();
    assert_eq!(s["test"], "ucs");
    assert!(s["peak_stress_mpa"].as_f64().unwrap() > 1.0);
    assert!(
        !d.join("done/checkpoint.bin").exists(),
        "a finished run keeps no checkpoint"
    );
    for f in [
        "config.toml",
        "curve.csv",
        "cracks.csv",
        "stress_strain.png",
        "cracks_map.png",
        "rose.png",
        "cracks_vs_strain.png",
        "particles_start.vtu",
        "particles_end.vtu",
        "cracks.vtp",
        "specimen.json",
    ] {
        assert!(d.join("done").join(f).exists(), "{f} missing");
    }
    // --quiet prints the table only
    assert!(text(&o.stdout).contains("UCS"));
    assert!(text(&o.stderr).is_empty(), "{}", text(&o.stderr));
    // the config written back is a valid job file giving the same configuration
    let again = feldspar(
        d.path(),
        &[
            "run",
            "done/config.toml",
            "--set",
            "test.kind=none",
            "--out",
            "again",
        ],
    );
    assert_ok(&again);
}

/// `feldspar keys` prints the generated key reference, which is docs/job-keys.md.
#[test]
fn keys_prints_the_job_key_reference() {
    let d = TestDir::new("keys");
    let o = feldspar(d.path(), &["keys"]);
    assert_ok(&o);
    let out = text(&o.stdout);
    assert_eq!(out, feldspar_config::key_reference());
    let page = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/job-keys.md");
    assert_eq!(
        std::fs::read_to_string(page).unwrap(),
        out,
        "docs/job-keys.md is stale: run `feldspar keys > docs/job-keys.md`"
    );
    assert!(out.contains("| `minerals.NAME.pb_ten` |"), "{out}");
    assert!(
        std::fs::read_dir(d.path()).unwrap().next().is_none(),
        "keys wrote files"
    );
}

#[test]
fn example_lists_and_prints() {
    let d = TestDir::new("example");
    let o = feldspar(d.path(), &["example"]);
    assert_ok(&o);
    let list = text(&o.stdout);
    for name in [
        "alashan-ucs",
        "alashan-bts",
        "lattice-ucs",
        "alashan-ucs-paper",
    ] {
        assert!(list.contains(name), "{list}");
    }
    let o = feldspar(d.path(), &["example", "lattice-ucs"]);
    assert_ok(&o);
    let (_, _, expected) = feldspar_config::examples()
        .iter()
        .find(|(n, _, _)| *n == "lattice-ucs")
        .unwrap();
    assert_eq!(text(&o.stdout), *expected);
    let o = feldspar(d.path(), &["example", "no-such-example"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("alashan-ucs"));
    assert!(
        std::fs::read_dir(d.path()).unwrap().next().is_none(),
        "example wrote files"
    );
}

#[test]
fn help_teaches_each_command() {
    let d = TestDir::new("help");
    for (cmd, words) in [
        (
            "run",
            &["summary.json", "cracks.csv", "--resume", "Examples"][..],
        ),
        (
            "specimen",
            &["specimen.json", "minerals.png", "specimen.bin", "Examples"][..],
        ),
        ("example", &["NAME", "Examples"][..]),
        ("bench", &["state hash", "specimen-<N>.bin", "Examples"][..]),
        ("demo", &["164.6", "feldspar-out", "Examples"][..]),
    ] {
        let o = feldspar(d.path(), &[cmd, "--help"]);
        assert_ok(&o);
        let h = text(&o.stdout);
        for w in words {
            assert!(h.contains(w), "`feldspar {cmd} --help` lacks {w:?}:\n{h}");
        }
    }
    let o = feldspar(d.path(), &["--help"]);
    assert_ok(&o);
    assert!(text(&o.stdout).contains("feldspar-out/ucs"));
}

#[test]
fn threads_do_not_change_results() {
    let d = TestDir::new("threads");
    let job = d.write("tiny.toml", TINY_UCS);
    let job = job.to_str().unwrap();
    assert_ok(&feldspar(
        d.path(),
        &["run", job, "--out", "t1", "--threads", "1", "--quiet"],
    ));
    assert_ok(&feldspar(
        d.path(),
        &["run", job, "--out", "t2", "--threads", "2", "--quiet"],
    ));
    assert_same_results(&d.join("t1"), &d.join("t2"));
    let s: serde_json::Value = serde_json::from_str(&read(&d.join("t1/summary.json"))).unwrap();
    assert_eq!(s["threads"], 1);
    let cracks = s["cracks"]["total"].as_u64().unwrap();
    assert!(cracks > 0, "the tiny specimen should crack");
    assert_eq!(
        read(&d.join("t1/cracks.csv")).lines().count() as u64,
        cracks + 1
    );
}

#[test]
fn resume_after_a_stop_gives_the_same_results() {
    let d = TestDir::new("resume");
    let job = d.write("tiny.toml", TINY_UCS);
    let job = job.to_str().unwrap();
    assert_ok(&feldspar(
        d.path(),
        &["run", job, "--out", "full", "--quiet"],
    ));
    // stop halfway through the test
    let steps = summary_numbers(&d.join("full"))["steps"].as_u64().unwrap();
    assert!(steps > 100, "{steps} steps");
    let half = (steps / 2).to_string();
    let o = feldspar(
        d.path(),
        &[
            "run",
            job,
            "--out",
            "part",
            "--stop-after-steps",
            &half,
            "--quiet",
        ],
    );
    assert_eq!(o.status.code(), Some(130), "{}", text(&o.stderr));
    assert!(d.join("part/checkpoint.bin").exists());
    assert!(!d.join("part/summary.json").exists());
    assert!(text(&o.stderr).contains("--resume"), "{}", text(&o.stderr));
    // a plain run into the unfinished folder is refused
    let o = feldspar(d.path(), &["run", job, "--out", "part"]);
    assert_eq!(o.status.code(), Some(2));
    // resuming needs no job file and no config.toml
    std::fs::remove_file(d.join("part/config.toml")).unwrap();
    let o = feldspar(
        d.path(),
        &["run", "--resume", "part", "--threads", "1", "--quiet"],
    );
    assert_ok(&o);
    assert_same_results(&d.join("full"), &d.join("part"));
    assert!(!d.join("part/checkpoint.bin").exists());
    // resuming a finished run is refused with a clear message
    let o = feldspar(d.path(), &["run", "--resume", "part"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("finished"), "{}", text(&o.stderr));
    // a stop inside the slow-down ramp: the checkpoint carries where and when it began
    let full = summary_numbers(&d.join("full"));
    let (a, b) = (
        full["schedule"]["slowdown_step"].as_u64().unwrap(),
        full["schedule"]["loading_rate_step"].as_u64().unwrap(),
    );
    assert!(b > a + 10, "ramp from step {a} to {b}");
    let mid = ((a + b) / 2).to_string();
    let o = feldspar(
        d.path(),
        &[
            "run",
            job,
            "--out",
            "ramp",
            "--stop-after-steps",
            &mid,
            "--quiet",
        ],
    );
    assert_eq!(o.status.code(), Some(130), "{}", text(&o.stderr));
    assert_ok(&feldspar(d.path(), &["run", "--resume", "ramp", "--quiet"]));
    assert_same_results(&d.join("full"), &d.join("ramp"));
}

fn wait_for(path: &Path, child: &mut Child, limit: Duration) -> bool {
    let t = Instant::now();
    while t.elapsed() < limit {
        if path.exists() {
            return true;
        }
        if let Ok(Some(_)) = child.try_wait() {
            return path.exists();
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    false
}

/// A pseudo-random duration in [0, max_ms) ms from the clock.
fn random_ms(max_ms: u64) -> u64 {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos() as u64;
    (nanos.wrapping_mul(6364136223846793005) >> 11) % max_ms
}

#[test]
fn resume_after_sigkill_gives_the_same_results() {
    let d = TestDir::new("kill");
    let job = d.write("tiny.toml", TINY_UCS);
    let job = job.to_str().unwrap();
    assert_ok(&feldspar(
        d.path(),
        &["run", job, "--out", "full", "--quiet"],
    ));
    let mut child = Command::new(BIN)
        .args([
            "run",
            job,
            "--out",
            "killed",
            "--checkpoint-interval",
            "0.2",
            "--quiet",
        ])
        .current_dir(d.path())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let ckpt = d.join("killed/checkpoint.bin");
    assert!(
        wait_for(&ckpt, &mut child, Duration::from_secs(60)),
        "no checkpoint appeared"
    );
    let delay = random_ms(1500);
    std::thread::sleep(Duration::from_millis(delay));
    let _ = child.kill(); // SIGKILL
    let status = child.wait().unwrap();
    let finished = d.join("killed/summary.json").exists();
    eprintln!(
        "killed after {delay} ms past the first checkpoint: {status:?}, finished: {finished}"
    );
    if !finished {
        assert!(ckpt.exists());
        let o = feldspar(d.path(), &["run", "--resume", "killed", "--quiet"]);
        assert_ok(&o);
    }
    assert_same_results(&d.join("full"), &d.join("killed"));
    let leftovers: Vec<_> = std::fs::read_dir(d.join("killed"))
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

#[test]
fn sigterm_writes_a_checkpoint_and_exits_130() {
    let d = TestDir::new("term");
    let job = d.write("tiny.toml", TINY_UCS);
    let job = job.to_str().unwrap();
    let mut child = Command::new(BIN)
        .args(["run", job, "--out", "term", "--progress", "json"])
        .current_dir(d.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let ckpt = d.join("term/checkpoint.bin");
    assert!(
        wait_for(&ckpt, &mut child, Duration::from_secs(60)),
        "no checkpoint appeared"
    );
    std::thread::sleep(Duration::from_millis(300));
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let o = child.wait_with_output().unwrap();
    if d.join("term/summary.json").exists() {
        eprintln!("the run finished before SIGTERM arrived");
        return;
    }
    assert_eq!(o.status.code(), Some(130), "{}", text(&o.stderr));
    assert!(ckpt.exists());
    assert!(text(&o.stderr).contains("--resume"), "{}", text(&o.stderr));
    // JSON progress lines on stdout
    let lines: Vec<serde_json::Value> = text(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{l:?}: {e}")))
        .collect();
    assert!(lines.len() >= 2);
    assert_eq!(lines[0]["phase"], "specimen");
    for l in &lines {
        for k in [
            "phase",
            "step",
            "axial_strain",
            "axial_stress_mpa",
            "cracks",
        ] {
            assert!(l.get(k).is_some(), "{l} lacks {k}");
        }
    }
    let o = feldspar(d.path(), &["run", "--resume", "term", "--progress", "json"]);
    assert_ok(&o);
    let last: serde_json::Value =
        serde_json::from_str(text(&o.stdout).lines().last().unwrap()).unwrap();
    assert_eq!(last["phase"], "finished");
    assert_eq!(last["summary"]["test"], "ucs");
}

#[test]
fn specimen_command_writes_a_loadable_specimen() {
    let d = TestDir::new("specimen");
    let job = d.write("tiny.toml", TINY_UCS);
    let o = feldspar(d.path(), &["specimen", job.to_str().unwrap(), "--quiet"]);
    assert_ok(&o);
    let sp = d.join("feldspar-out/tiny-specimen");
    for f in [
        "specimen.json",
        "minerals.png",
        "grain_sizes.png",
        "particles.vtu",
        "specimen.bin",
        "config.toml",
    ] {
        assert!(sp.join(f).exists(), "{f} missing");
    }
    let r: serde_json::Value = serde_json::from_str(&read(&sp.join("specimen.json"))).unwrap();
    for k in [
        "particles",
        "porosity",
        "coordination_number",
        "grains",
        "mean_grain_diameter_mm",
        "radius_range",
        "packing",
    ] {
        assert!(r.get(k).is_some(), "specimen.json lacks {k}");
    }
    assert!(r["particles"].as_u64().unwrap() > 100);
    assert!(r["grains"].as_u64().unwrap() > 5);
    assert_eq!(r["mineral_fractions"].as_array().unwrap().len(), 4);
    for k in ["parallel_bond", "smooth_joint", "linear"] {
        assert!(r["contacts"].get(k).is_some());
    }
    let m = &r["mineral_fractions"][0];
    assert!(m.get("target").is_some() && m.get("achieved").is_some());
    // a short test of the saved specimen (stop at 0.05 % strain)
    let o = feldspar(
        d.path(),
        &[
            "run",
            sp.join("config.toml").to_str().unwrap(),
            "--set",
            &format!("specimen.load={}", sp.join("specimen.bin").display()),
            "--set",
            "test.max_strain=0.0005",
            "--set",
            "output.png=false",
            "--set",
            "output.vtk=false",
            "--out",
            "loaded",
            "--quiet",
        ],
    );
    assert_ok(&o);
    let s: serde_json::Value = serde_json::from_str(&read(&d.join("loaded/summary.json"))).unwrap();
    assert_eq!(s["particles"], r["particles"]);
    assert!(
        s["stop_reason"].as_str().unwrap().contains("strain limit"),
        "{s}"
    );
    assert!(
        !d.join("loaded/stress_strain.png").exists(),
        "output.png = false"
    );
    assert!(
        !d.join("loaded/particles_end.vtu").exists(),
        "output.vtk = false"
    );
    // a specimen file that is not one
    let o = feldspar(
        d.path(),
        &[
            "run",
            job.to_str().unwrap(),
            "--set",
            "specimen.load=tiny.toml",
            "--out",
            "bad",
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(!d.join("bad").exists());
}

#[test]
fn brazilian_and_lattice_tests_run() {
    let d = TestDir::new("bts");
    let job = d.write("tiny.toml", TINY_UCS);
    let o = feldspar(
        d.path(),
        &[
            "run",
            job.to_str().unwrap(),
            "--set",
            "test.kind=bts",
            "--set",
            "specimen.shape=disk",
            "--set",
            "specimen.diameter=0.012",
            "--out",
            "bts",
            "--quiet",
        ],
    );
    assert_ok(&o);
    let s: serde_json::Value = serde_json::from_str(&read(&d.join("bts/summary.json"))).unwrap();
    assert_eq!(s["test"], "bts");
    assert!(s["tensile_strength_mpa"].as_f64().unwrap() > 0.5);
    assert!(s["youngs_modulus_gpa"].is_null() && s["poisson_ratio"].is_null());
    assert_eq!(s["shape"], "disk");

    // the verification lattice, small: E and nu from a linear fit, no VTK files
    let lattice = d.join("lattice.toml");
    let o = feldspar(d.path(), &["example", "lattice-ucs"]);
    std::fs::write(&lattice, &o.stdout).unwrap();
    let o = feldspar(
        d.path(),
        &[
            "run",
            lattice.to_str().unwrap(),
            "--set",
            "specimen.width=0.004",
            "--set",
            "specimen.height=0.008",
            "--set",
            "specimen.rmin=0.0002",
            "--set",
            "test.strain_rate=1.0",
            "--seed",
            "3",
            "--out",
            "lattice",
            "--quiet",
        ],
    );
    assert_ok(&o);
    let s: serde_json::Value =
        serde_json::from_str(&read(&d.join("lattice/summary.json"))).unwrap();
    assert_eq!(s["seed"], 3);
    assert!(s["youngs_modulus_gpa"].as_f64().unwrap() > 1.0, "{s}");
    assert_eq!(s["cracks"]["total"], 0);
    assert!(!d.join("lattice/particles_end.vtu").exists());
    assert!(read(&d.join("lattice/config.toml")).contains("seed = 3"));
}

/// The biaxial and tension kinds through the binary on a tiny lattice: their summary fields,
/// the run table's lines and the figures, with no branch per kind in the CLI.
#[test]
fn biaxial_and_tension_tests_run() {
    let d = TestDir::new("biaxial");
    let lattice = d.join("lattice.toml");
    let o = feldspar(d.path(), &["example", "lattice-ucs"]);
    std::fs::write(&lattice, &o.stdout).unwrap();
    let small = [
        "specimen.width=0.004",
        "specimen.height=0.008",
        "specimen.rmin=0.0002",
        "test.strain_rate=1.0",
        "test.max_strain=4e-4",
    ];
    for (kind, extra) in [
        ("biaxial", "test.confining_stress=2 MPa"),
        ("tension", "test.grip_length=1 mm"),
    ] {
        let mut args = vec!["run".to_string(), lattice.to_str().unwrap().to_string()];
        for s in small.iter().copied().chain([extra]) {
            args.extend(["--set".to_string(), s.to_string()]);
        }
        args.extend([
            "--set".into(),
            format!("test.kind={kind}"),
            "--out".into(),
            kind.into(),
        ]);
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = feldspar(d.path(), &argv);
        assert_ok(&o);
        let s: serde_json::Value =
            serde_json::from_str(&read(&d.join(&format!("{kind}/summary.json")))).unwrap();
        assert_eq!(s["test"], kind);
        assert!(s["youngs_modulus_gpa"].as_f64().unwrap() > 10.0, "{s}");
        assert!(d.join(&format!("{kind}/stress_strain.png")).exists());
        let table = text(&o.stdout);
        if kind == "biaxial" {
            let s3 = s["confining_stress_mpa"].as_f64().unwrap();
            assert!((s3 - 2.0).abs() < 0.02, "{s}");
            assert!(
                s["confining_stress_max_error"].as_f64().unwrap() < 0.05,
                "{s}"
            );
            assert!(s["poisson_ratio"].as_f64().unwrap() > 0.0);
            assert!(
                table.contains("peak sigma_1") && table.contains("sigma_3"),
                "{table}"
            );
            assert!(read(&d.join("biaxial/curve.csv")).contains("confining_stress_mpa"));
        } else {
            assert_eq!(s["tensile_strength_mpa"], s["peak_stress_mpa"]);
            assert!(s["poisson_ratio"].is_null() && s.get("confining_stress_mpa").is_none());
            assert!(table.contains("tensile strength"), "{table}");
        }
    }
}

#[test]
fn test_kind_none_builds_the_specimen_only() {
    let d = TestDir::new("none");
    let job = d.write("tiny.toml", TINY_UCS);
    let o = feldspar(
        d.path(),
        &[
            "run",
            job.to_str().unwrap(),
            "--set",
            "test.kind=none",
            "--out",
            "none",
            "--quiet",
        ],
    );
    assert_ok(&o);
    let s: serde_json::Value = serde_json::from_str(&read(&d.join("none/summary.json"))).unwrap();
    assert_eq!(s["test"], "none");
    assert!(s["peak_stress_mpa"].is_null());
    assert!(d.join("none/specimen.bin").exists());
}

#[test]
fn bench_is_thread_independent_and_caches_its_specimen() {
    let d = TestDir::new("bench");
    let args = [
        "bench",
        "--particles",
        "400",
        "--steps",
        "100",
        "--warmup",
        "20",
        "--json",
    ];
    let run = |threads: &str, extra: &[&str]| -> (serde_json::Value, String) {
        let mut a = args.to_vec();
        a.extend_from_slice(&["--threads", threads]);
        a.extend_from_slice(extra);
        let o = feldspar(d.path(), &a);
        assert_ok(&o);
        let out = text(&o.stdout);
        assert_eq!(out.lines().count(), 1, "one JSON object expected: {out}");
        (serde_json::from_str(&out).unwrap(), text(&o.stderr))
    };
    let (a, _) = run("1", &[]);
    assert!(d.join("feldspar-out/bench/specimen-400.bin").exists());
    let (b, err) = run("2", &[]);
    assert!(err.contains("reusing"), "{err}");
    let (c, _) = run("2", &["--rebuild"]);
    for k in [
        "particles",
        "contacts",
        "computed_contacts",
        "bonds",
        "steps",
        "seconds",
        "contact_steps_per_second",
        "threads",
        "state_hash",
        "setup_seconds",
        "engine_bytes",
        "state_gb_per_second",
        "vector_isa",
    ] {
        assert!(a.get(k).is_some(), "bench JSON lacks {k}: {a}");
    }
    // contact-steps count the computed contacts: the sleeping open candidates do not
    let (listed, computed) = (
        a["contacts"].as_f64().unwrap(),
        a["computed_contacts"].as_f64().unwrap(),
    );
    assert!(computed > 0.5 * listed && computed <= listed, "{a}");
    assert!(
        ["avx512", "avx2", "plain"].contains(&a["vector_isa"].as_str().unwrap()),
        "{}",
        a["vector_isa"]
    );
    // the streamed-state figure is the engine's bytes times its steps per second
    let streamed = a["engine_bytes"].as_f64().unwrap() * a["steps_per_second"].as_f64().unwrap();
    let reported = a["state_gb_per_second"].as_f64().unwrap() * 1e9;
    assert!(
        (streamed - reported).abs() <= 1e-9 * streamed,
        "{reported} against {streamed}"
    );
    // --repeat: the median and the best of the timed windows
    let (r, _) = run("2", &["--repeat", "3"]);
    let w: Vec<f64> = r["window_contact_steps_per_second"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!((w.len(), r["repeat"].as_u64()), (3, Some(3)), "{r}");
    let mut sorted = w.clone();
    sorted.sort_by(f64::total_cmp);
    let (median, best) = (
        r["contact_steps_per_second"].as_f64().unwrap(),
        r["best_contact_steps_per_second"].as_f64().unwrap(),
    );
    assert_eq!(median, sorted[1], "{r}");
    assert_eq!(best, sorted[2], "{r}");
    assert_eq!(
        a["window_contact_steps_per_second"]
            .as_array()
            .unwrap()
            .len(),
        1
    );
    assert_eq!(a["threads"], 1);
    assert_eq!(b["threads"], 2);
    assert_eq!(a["state_hash"], b["state_hash"]);
    assert_eq!(
        a["state_hash"], c["state_hash"],
        "a specimen built on 2 threads differs"
    );
    let n = a["particles"].as_u64().unwrap();
    assert!(
        (250..=600).contains(&n),
        "{n} particles for --particles 400"
    );
    assert!(a["bonds"].as_u64().unwrap() > n, "a bonded specimen");
    assert_eq!(
        (a["grains"].as_bool(), a["joints"].as_u64()),
        (Some(false), Some(0))
    );
    // --grains: the grain-based specimen, cached apart, thread-independent as well
    let (g1, _) = run("1", &["--grains"]);
    assert!(d
        .join("feldspar-out/bench/specimen-400-grains.bin")
        .exists());
    let (g2, err) = run("2", &["--grains"]);
    assert!(err.contains("reusing"), "{err}");
    assert_eq!(g1["grains"], true);
    assert!(
        g1["joints"].as_u64().unwrap() > 0,
        "smooth joints on the grain boundaries: {g1}"
    );
    assert_eq!(g1["state_hash"], g2["state_hash"]);
    assert_ne!(g1["state_hash"], a["state_hash"], "another specimen");
}

#[test]
fn engine_failure_exits_1_and_keeps_the_checkpoint() {
    let d = TestDir::new("fail");
    let job = d.write("tiny.toml", TINY_UCS);
    // platens at 200 m/s crush the tiny specimen as they touch it: seating cannot bring it to
    // rest, and the run stops with an error that names the loading rate
    let o = feldspar(
        d.path(),
        &[
            "run",
            job.to_str().unwrap(),
            "--set",
            "test.loading_rate=200",
            "--set",
            "test.stop_fraction=0.001",
            "--set",
            "test.max_strain=0.5",
            "--out",
            "fail",
            "--quiet",
        ],
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    let err = text(&o.stderr);
    assert!(err.starts_with("error: "), "{err}");
    assert!(
        err.contains("test.loading_rate"),
        "says what to change: {err}"
    );
    assert!(err.contains("checkpoint"), "{err}");
    assert!(d.join("fail/checkpoint.bin").exists());
    assert!(!d.join("fail/summary.json").exists());
}
