//! Golden file of the saved specimen format (`tests/golden/specimen-<format>.bin`, the format
//! the three digits of [`MAGIC`]): a tiny specimen built from fixed parameters must encode to
//! exactly the committed bytes, and those bytes must decode and encode again unchanged. When a
//! serialised struct of the engine or the specimen changes, this fails until [`MAGIC`] is
//! bumped and the file regenerated: `FELDSPAR_BLESS=1 cargo test -p feldspar-specimen --test
//! golden`. Keep the golden files of older formats: each must be refused with an error that
//! names its format and this version's.

use feldspar_core::Settings;
use feldspar_specimen::specimen::*;
use std::path::{Path, PathBuf};

mod common;
use common::mineral;

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

fn blessing() -> bool {
    std::env::var_os("FELDSPAR_BLESS").is_some_and(|v| v == "1")
}

/// The format of this version: the digits after `FSPEC` in [`MAGIC`].
fn format() -> &'static str {
    std::str::from_utf8(&MAGIC[5..8]).unwrap()
}

/// A grain-based specimen of a few dozen disks: parallel bonds inside the grains and smooth
/// joints on their boundaries, so that every serialised contact type is in the file.
fn tiny() -> SpecimenParams {
    SpecimenParams {
        shape: SpecimenShape::Rectangle {
            width: 3e-3,
            height: 3e-3,
        },
        rmin: 0.25e-3,
        rmax_ratio: 1.55,
        installation_stress: 0.1e6,
        cloud_porosity: 0.08,
        minerals: vec![mineral("quartz", 0.5, 60e9), mineral("feldspar", 0.5, 45e9)],
        joint: JointSpec {
            sj_kn_factor: 0.5,
            sj_ks_factor: 0.8,
            reading: StiffnessReading::A,
            kinematics: feldspar_core::JointKinematics::ContactPoint,
            normal: JointNormal::CrossedEdge,
            between: JointsBetween::Grains,
            sj_ten: 10e6,
            sj_coh: 60e6,
            sj_fa: 40.0,
            sj_fric: 0.8,
            sj_da: 0.0,
            sj_rmul: 1.0,
        },
        grains: Some((1e-3, 1.5e-3)),
        installation_gap: 0.0,
        radii: feldspar_specimen::genesis::RadiusDistribution::Uniform,
        eliminate_floaters: true,
        packing_relaxation: feldspar_specimen::genesis::PackingRelaxation::Fire,
        seed: 3,
        settings: Settings {
            skin: 0.1 * 0.25e-3,
            ..Default::default()
        },
    }
}

#[test]
fn the_specimen_format_matches_its_golden_file() {
    let path = golden_dir().join(format!("specimen-{}.bin", format()));
    let s = build(&tiny()).unwrap();
    assert!(!s.engine.bonds().is_empty() && !s.engine.joints().is_empty());
    let fresh = s.to_bytes().unwrap();
    if blessing() {
        std::fs::create_dir_all(golden_dir()).unwrap();
        std::fs::write(&path, &fresh).unwrap();
        eprintln!("wrote {}", path.display());
        return;
    }
    let regenerate = "FELDSPAR_BLESS=1 cargo test -p feldspar-specimen --test golden";
    let golden = std::fs::read(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}. There is no golden file for specimen format {}: after bumping MAGIC, write \
             it with `{regenerate}` and commit it (keep the older ones)",
            path.display(),
            format()
        )
    });
    let decoded = Specimen::from_bytes(&golden, &path).unwrap_or_else(|e| {
        panic!(
            "the golden file of format {} no longer loads ({e}): a serialised struct of the \
             engine or the specimen changed. Bump MAGIC in crates/feldspar-specimen/src/specimen.rs \
             and regenerate with `{regenerate}`",
            format()
        )
    });
    assert!(
        decoded.to_bytes().unwrap() == golden,
        "the golden file of format {} loads but encodes to other bytes: the saved format \
         changed. Bump MAGIC in crates/feldspar-specimen/src/specimen.rs and regenerate with \
         `{regenerate}`",
        format()
    );
    assert!(
        fresh == golden,
        "the golden specimen now encodes to {} bytes that differ from {} ({} bytes) although \
         MAGIC is still {:?}: if a serialised struct changed (a field added, removed, \
         reordered, or its meaning changed), bump MAGIC in \
         crates/feldspar-specimen/src/specimen.rs and regenerate with `{regenerate}`; if only \
         the numbers of the build changed, regenerate it with the same command",
        fresh.len(),
        path.display(),
        golden.len(),
        String::from_utf8_lossy(MAGIC)
    );
}

/// The message for a file of `old` format names both formats and what to do.
fn check_older(bytes: &[u8], path: &Path, old: &str) {
    let msg = match Specimen::from_bytes(bytes, path) {
        Ok(_) => panic!(
            "{}: a specimen of format {old} was accepted",
            path.display()
        ),
        Err(e) => e.to_string(),
    };
    assert!(
        msg.contains("written by another Feldspar version")
            && msg.contains(&format!("format {old}"))
            && msg.contains(&format!("reads {}", format()))
            && msg.contains("feldspar specimen")
            && msg.contains(&path.display().to_string()),
        "{msg}"
    );
}

#[test]
fn older_specimen_formats_get_a_clear_error() {
    // the committed golden files of earlier formats
    let mut older = 0;
    for entry in std::fs::read_dir(golden_dir()).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let Some(v) = name
            .strip_prefix("specimen-")
            .and_then(|n| n.strip_suffix(".bin"))
        else {
            continue;
        };
        if v != format() {
            check_older(&std::fs::read(&path).unwrap(), &path, v);
            older += 1;
        }
    }
    // and the current golden file relabelled as the format before this one
    let path = golden_dir().join(format!("specimen-{}.bin", format()));
    let mut bytes = std::fs::read(&path).unwrap();
    let previous = format!("{:03}", format().parse::<u32>().unwrap() - 1);
    bytes[5..8].copy_from_slice(previous.as_bytes());
    check_older(&bytes, &path, &previous);
    eprintln!("{older} committed golden files of older formats refused");
}
