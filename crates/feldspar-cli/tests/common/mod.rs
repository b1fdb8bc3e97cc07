//! What the binary's tests (cli.rs, study.rs, study_slurm.rs) share: the tiny specimens and
//! study, fresh test folders, running the binary, and the comparison of study.csv files.
// each test crate uses a part of this module
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};

/// The binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_feldspar");

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// A fresh folder under the system temp dir, removed when the test passes (kept for a look
/// when it fails).
pub struct TestDir(PathBuf);

impl TestDir {
    /// A new empty folder named after the test crate, the process, a counter and `tag`.
    pub fn new(tag: &str) -> TestDir {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let p = std::env::temp_dir().join(format!(
            "feldspar-{}-test-{}-{n}-{tag}",
            env!("CARGO_CRATE_NAME"),
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        TestDir(p)
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.0
    }

    /// A path inside the folder.
    pub fn join(&self, p: &str) -> PathBuf {
        self.0.join(p)
    }

    /// Writes a file into the folder and returns its path.
    pub fn write(&self, name: &str, text: &str) -> PathBuf {
        let p = self.0.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }
}

impl Drop for TestDir {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// Runs the binary in `dir` with `args` and no standard input.
pub fn feldspar(dir: &Path, args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .output()
        .expect("the feldspar binary runs")
}

/// Asserts the exit code, printing both streams when it differs.
#[track_caller]
pub fn assert_code(o: &Output, code: i32) {
    assert_eq!(
        o.status.code(),
        Some(code),
        "stdout:\n{}\nstderr:\n{}",
        text(&o.stdout),
        text(&o.stderr)
    );
}

/// Output bytes as text.
pub fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A file's text; panics naming the file.
pub fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// A 10 x 20 mm Alashan granite specimen at quick resolution with 2-3 mm grains: about 220
/// particles and 33 grains; its UCS test takes a few seconds.
pub const TINY_UCS: &str = r#"
seed = 1
material = "alashan-granite"

[specimen]
resolution = "quick"
width = "10 mm"
height = "20 mm"

[grains]
min_diameter = "2 mm"
max_diameter = "3 mm"
"#;

/// Its Brazilian twin: a 12 mm disk.
pub const TINY_BTS: &str = r#"
seed = 1
material = "alashan-granite"

[specimen]
resolution = "quick"
shape = "disk"
diameter = "12 mm"

[grains]
min_diameter = "2 mm"
max_diameter = "3 mm"

[test]
kind = "bts"
"#;

/// Two cases (grain sizes), both tests, one seed: four runs.
pub const TINY_STUDY: &str = r#"
name = "tiny"
tests = ["ucs", "bts"]
seeds = [1]

[base]
ucs = "ucs.toml"
bts = "bts.toml"

[[case]]
name = "fine"
set = { "grains.max_diameter" = "2.5 mm" }

[[case]]
name = "coarse"
set = { "grains.min_diameter" = "2.5 mm", "grains.max_diameter" = "3.5 mm" }

[reference]
source = "made-up values"
ucs_mpa = { fine = 80.0, coarse = 90.0 }
bts_mpa = { fine = 15.0, coarse = 20.0 }
"#;

/// Two seeds of the tiny UCS with slow platens, so that each run lasts a few seconds (long
/// enough to be interrupted after its first checkpoint).
pub const SLOW_STUDY: &str = "name = \"slow\"\nbase = \"ucs.toml\"\nseeds = [1, 2]\nset = { \"test.loading_rate\" = \"0.005 m/s\" }\n";

/// study.csv without its wall_seconds column (the one value that differs between equal runs).
pub fn csv_without_wall(p: &Path) -> Vec<String> {
    let t = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let rows: Vec<&str> = t.lines().collect();
    let k = rows[0]
        .split(',')
        .position(|h| h == "wall_seconds")
        .unwrap();
    rows.iter()
        .map(|l| {
            l.split(',')
                .enumerate()
                .filter(|(i, _)| *i != k)
                .map(|(_, c)| c)
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect()
}

/// E, UCS and BTS of the tiny specimens (seed 1: about 31 GPa, 92 MPa and 10.5 MPa at the
/// base values) moved to values the stiffness, cohesion and tension factors reach.
pub const TINY_CALIBRATION: &str = r#"
name = "tiny"
seeds = [1]
validation_seeds = [2]
budget = 12

[base]
ucs = "ucs.toml"
bts = "bts.toml"

[targets]
youngs_modulus = { value = "45 GPa", tolerance = 0.05 }
ucs = { value = "110 MPa", tolerance = 0.05 }
bts = { value = "12 MPa", tolerance = 0.08 }

[[parameter]]
name = "stiffness"
scale = ["minerals.*.emod", "minerals.*.pb_emod"]
bounds = [0.5, 3.0]

[[parameter]]
name = "cohesion"
scale = ["minerals.*.pb_coh", "smooth_joint.sj_coh"]
bounds = [0.5, 3.0]

[[parameter]]
name = "tension"
scale = ["minerals.*.pb_ten", "smooth_joint.sj_ten"]
bounds = [0.3, 3.0]

[[stage]]
name = "elastic"
targets = ["youngs_modulus"]
parameters = ["stiffness"]
budget = 4

[[stage]]
name = "strength"
targets = ["ucs", "bts"]
parameters = ["cohesion", "tension"]
budget = 8
"#;
