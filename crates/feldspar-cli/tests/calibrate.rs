//! End-to-end tests of `feldspar calibrate` on the tiny specimens (a second or two per run).

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{assert_code, feldspar, read, TestDir, BIN, TINY_BTS, TINY_CALIBRATION, TINY_UCS};

/// A test folder with the tiny base jobs and the tiny calibration as cal.toml.
fn with_calibration(tag: &str) -> TestDir {
    let d = TestDir::new(tag);
    d.write("ucs.toml", TINY_UCS);
    d.write("bts.toml", TINY_BTS);
    d.write("cal.toml", TINY_CALIBRATION);
    d
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&read(p)).unwrap()
}

#[test]
fn a_calibration_meets_its_targets_writes_its_outputs_and_resumes_to_the_same_result() {
    let d = with_calibration("full");
    let o = feldspar(
        d.path(),
        &[
            "calibrate",
            "cal.toml",
            "--out",
            "ref",
            "--jobs",
            "2",
            "--quiet",
        ],
    );
    assert_code(&o, 0);
    let out = d.join("ref");
    let cal = json(&out.join("calibration.json"));
    assert_eq!(cal["converged"], true);
    let targets = cal["targets"].as_array().unwrap();
    assert_eq!(targets.len(), 3);
    for t in targets {
        let (m, v, tol) = (
            t["mean"].as_f64().unwrap(),
            t["target"].as_f64().unwrap(),
            t["tolerance"].as_f64().unwrap(),
        );
        assert!(((m - v) / v).abs() <= tol, "{t}");
        assert_eq!(t["met"], true);
    }
    // the stiffness moved E to its target, and only the strength stage moved the strengths
    let params = cal["parameters"].as_array().unwrap();
    assert!(params[0]["value"].as_f64().unwrap() > 1.2, "{params:?}");
    let history = cal["history"].as_array().unwrap();
    let n = history.len();
    assert_eq!(cal["evaluations"].as_u64().unwrap() as usize, n);
    assert_eq!(history[n - 1]["phase"], "final");
    for h in history.iter().filter(|h| h["stage"] == 0) {
        assert_eq!(h["x"][1].as_f64(), Some(1.0));
        assert_eq!(h["x"][2].as_f64(), Some(1.0));
    }
    // one row per evaluation in history.csv
    assert_eq!(read(&out.join("history.csv")).lines().count(), n + 1);
    // the validation seed was run and reported
    assert_eq!(cal["validation"]["seeds"][0], 2);
    assert!(cal["validation"]["targets"][1]["mean"].as_f64().unwrap() > 0.0);
    for f in [
        "figures/convergence.png",
        "figures/parameter-stiffness.png",
        "figures/parameter-tension.png",
    ] {
        let b = std::fs::read(out.join(f)).unwrap();
        assert_eq!(&b[1..4], b"PNG", "{f}");
    }
    let html = read(&out.join("report.html"));
    assert!(html.contains("Calibration tiny") && html.contains("data:image/png;base64,"));

    // the calibrated job files give the calibrated values: the UCS of seed 1, bit for bit
    let job = out.join("calibrated-ucs.toml");
    let o = feldspar(
        d.path(),
        &["run", job.to_str().unwrap(), "--out", "again", "--quiet"],
    );
    assert_code(&o, 0);
    let s = json(&d.join("again/summary.json"));
    let ucs = s["peak_stress_mpa"].as_f64().unwrap() * 1e6;
    assert_eq!(ucs, targets[1]["mean"].as_f64().unwrap());
    let e = s["youngs_modulus_gpa"].as_f64().unwrap() * 1e9;
    assert_eq!(e, targets[0]["mean"].as_f64().unwrap());
    let job = out.join("calibrated-bts.toml");
    let o = feldspar(
        d.path(),
        &[
            "run",
            job.to_str().unwrap(),
            "--out",
            "again-bts",
            "--quiet",
        ],
    );
    assert_code(&o, 0);
    let s = json(&d.join("again-bts/summary.json"));
    assert_eq!(
        s["tensile_strength_mpa"].as_f64().unwrap() * 1e6,
        targets[2]["mean"].as_f64().unwrap()
    );

    // killed after its second evaluation and run again: the same proposals, the same end
    let mut child = Command::new(BIN)
        .args([
            "calibrate",
            "cal.toml",
            "--out",
            "cut",
            "--jobs",
            "2",
            "--quiet",
        ])
        .current_dir(d.path())
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    let history_csv = d.join("cut/history.csv");
    while t0.elapsed() < Duration::from_secs(120) {
        if std::fs::read_to_string(&history_csv).is_ok_and(|t| t.lines().count() >= 3) {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    // SAFETY: signalling our own child.
    unsafe {
        libc::kill(child.id() as i32, libc::SIGTERM);
    }
    let status = child.wait().unwrap();
    if status.code() == Some(130) {
        let cut = read(&history_csv).lines().count() - 1;
        assert!(cut < n, "it stopped before the end ({cut} of {n})");
        assert!(!d.join("cut/calibration.json").exists());
    } else {
        // the machine was fast enough to finish first; the comparison still holds
        assert_eq!(status.code(), Some(0));
    }
    let o = feldspar(
        d.path(),
        &[
            "calibrate",
            "cal.toml",
            "--out",
            "cut",
            "--jobs",
            "2",
            "--quiet",
        ],
    );
    assert_code(&o, 0);
    assert_eq!(
        read(&d.join("cut/calibration.json")),
        read(&out.join("calibration.json"))
    );
    assert_eq!(
        read(&d.join("cut/history.csv")),
        read(&out.join("history.csv"))
    );
}

#[test]
fn bad_calibrations_exit_2_before_any_run() {
    let d = with_calibration("bad");
    let cases: [(&str, &str, &str); 8] = [
        ("[targets]", "[targets]\nhardness = { value = 3, tolerance = 0.1 }\n[targets.x]\nvalue = 1\ntolerance = 0.1\n[oops]", "unknown"),
        ("youngs_modulus = { value = \"45 GPa\", tolerance = 0.05 }", "youngs_modulus = { value = \"45 GPa\", tolerance = 0.05 }\nstrength = { value = 1, tolerance = 0.1 }", "targets.strength: unknown target \"strength\""),
        ("parameters = [\"stiffness\"]", "parameters = [\"cohesion\"]", "no parameter of stage \"elastic\" moves youngs_modulus"),
        ("bounds = [0.5, 3.0]\n\n[[parameter]]\nname = \"cohesion\"", "bounds = [1.5, 3.0]\n\n[[parameter]]\nname = \"cohesion\"", "excludes the start 1"),
        ("\"minerals.*.emod\"", "\"minerals.*.youngs\"", "\"minerals.alkali_feldspar.youngs\" is not a numeric key"),
        ("tolerance = 0.08", "tolerance = 8", "bts.tolerance: 8 is not a relative tolerance"),
        ("budget = 8", "budget = 9", "exceed budget = 12"),
        ("seeds = [1]", "seeds = [1]\nmethod = \"simplex\"", "unknown method \"simplex\""),
    ];
    for (from, to, message) in cases {
        assert!(TINY_CALIBRATION.contains(from), "{from}");
        let text = TINY_CALIBRATION.replacen(from, to, 1);
        std::fs::write(d.join("bad.toml"), text).unwrap();
        let o = feldspar(d.path(), &["calibrate", "bad.toml", "--out", "out"]);
        assert_code(&o, 2);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("bad.toml") && err.contains(message),
            "{message}: {err}"
        );
        assert!(
            !d.join("out").exists(),
            "nothing is written before the file is valid"
        );
    }
}

#[test]
fn built_in_calibrations_list_print_and_validate() {
    let d = with_calibration("examples");
    let o = feldspar(d.path(), &["calibrate", "example"]);
    assert_code(&o, 0);
    assert!(String::from_utf8_lossy(&o.stdout).contains("alashan-calibrate"));
    let o = feldspar(d.path(), &["calibrate", "example", "alashan-calibrate"]);
    assert_code(&o, 0);
    std::fs::write(d.join("a.toml"), &o.stdout).unwrap();
    for src in ["a.toml", "example:alashan-calibrate"] {
        let o = feldspar(d.path(), &["calibrate", src, "--dry-run"]);
        assert_code(&o, 0);
        let s = String::from_utf8_lossy(&o.stdout);
        assert!(
            s.contains("stage     elastic") && s.contains("49.5 GPa"),
            "{s}"
        );
    }
    assert!(!d.join("feldspar-out").exists(), "--dry-run writes nothing");
    let o = feldspar(
        d.path(),
        &[
            "calibrate",
            "cal.toml",
            "--slurm",
            "--no-submit",
            "--out",
            "s",
            "--jobs",
            "3",
        ],
    );
    assert_code(&o, 0);
    let script = read(&d.join("s/slurm/calibrate.sh"));
    assert!(
        script.contains("#SBATCH --cpus-per-task=3") && script.contains("calibrate"),
        "{script}"
    );
    assert!(script.contains("--jobs 3"), "{script}");
}
