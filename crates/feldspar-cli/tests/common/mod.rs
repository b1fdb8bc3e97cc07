//! What the study tests share: the tiny specimens and study, and the comparison of study.csv
//! files.

use std::path::Path;

/// A 10 x 20 mm Alashan granite specimen at quick resolution with 2-3 mm grains (about 220
/// particles), as in cli.rs.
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
