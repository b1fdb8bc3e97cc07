//! `checkpoint.bin`: everything a run needs to go on exactly where it stopped.
//!
//! Layout: the 8 bytes `FLDCKPT1`, the format version as a little-endian `u32`, then the bincode
//! encoding of [`Checkpoint`]. The checkpoint holds the whole [`LabTest`] (specimen, engine,
//! curve, cracks), the configuration as run and the seed, so `feldspar run --resume DIR` needs
//! nothing else from DIR. It is written atomically (temporary file, fsync, rename), so a kill
//! at any moment leaves either the previous checkpoint or the new one.

use std::path::Path;

use feldspar_config::Config;
use feldspar_lab::LabTest;
use serde::{Deserialize, Serialize};

use crate::error::CliError;

/// File name of the checkpoint in an output folder.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";

/// Version of the checkpoint layout; a file of another version is refused with a clear message.
/// 3: the specimen parameters and the configuration hold the packing relaxation. 4: the test
/// holds its lateral-strain method and measurement circles. 5: the engine settings and the
/// configuration hold the time-step method. 6: the test parameters and the configuration hold
/// the rotational inertia scale. 7: the test parameters and the configuration hold the adaptive
/// ramp as a strain or a step count, the test the time at which the slow-down began. 8: the
/// engine settings and the configuration hold the active skin, the engine its sleeping linear
/// candidates. 9: each bond holds its radii's reciprocal product q. 10: the engine settings and
/// the configuration hold the damping velocity. 11: smooth joints and their configuration hold their
/// kinematics. 12: the seating servo and the loading's acceleration. 13: the test parameters
/// and the configuration hold the confining stress, the grip length and the crack-initiation
/// method; the test its side walls' and grips' state and each curve point its sigma_3. 14: the
/// configuration holds the engine's and the specimen's own option types (the time-step
/// method's variants in the engine's order). 15: the configuration holds the engine's materials,
/// the specimen's joint set and radius bins (a mineral's density now follows its friction; the
/// joint's options precede its strengths).
pub const FORMAT: u32 = 15;

const MAGIC: &[u8; 8] = b"FLDCKPT1";

/// A saved run.
#[derive(Debug, Deserialize)]
pub struct Checkpoint {
    /// Layout version ([`FORMAT`]).
    pub format: u32,
    /// Version of the program that wrote it.
    pub version: String,
    /// The configuration as run.
    pub config: Config,
    /// The seed of the run (also `config.seed`).
    pub seed: u64,
    /// The test in progress, with its specimen.
    pub test: LabTest,
    /// Wall-clock seconds the job had used when the checkpoint was written.
    pub wall_seconds: f64,
}

/// The borrowed twin of [`Checkpoint`], so that saving does not copy the engine; bincode
/// encodes both the same way.
#[derive(Serialize)]
struct CheckpointRef<'a> {
    format: u32,
    version: &'a str,
    config: &'a Config,
    seed: u64,
    test: &'a LabTest,
    wall_seconds: f64,
}

/// Writes `dir/checkpoint.bin` atomically.
pub fn save(
    dir: &Path,
    config: &Config,
    test: &LabTest,
    wall_seconds: f64,
) -> Result<(), CliError> {
    let path = dir.join(CHECKPOINT_FILE);
    let bytes = encode(config, test, wall_seconds, env!("CARGO_PKG_VERSION")).map_err(|e| {
        CliError::Runtime(format!(
            "{}: cannot encode the checkpoint: {e}",
            path.display()
        ))
    })?;
    feldspar_report::atomic::write_atomic(&path, &bytes)?;
    tracing::debug!(
        path = %path.display(),
        bytes = bytes.len(),
        step = test.specimen.engine.steps(),
        "checkpoint written"
    );
    Ok(())
}

/// The bytes of a checkpoint (header, then bincode), as written by the program `version`.
fn encode(
    config: &Config,
    test: &LabTest,
    wall_seconds: f64,
    version: &str,
) -> Result<Vec<u8>, bincode::Error> {
    let c = CheckpointRef {
        format: FORMAT,
        version,
        config,
        seed: config.seed,
        test,
        wall_seconds,
    };
    let mut bytes = Vec::with_capacity(1 << 20);
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&FORMAT.to_le_bytes());
    bincode::serialize_into(&mut bytes, &c)?;
    Ok(bytes)
}

/// Reads `dir/checkpoint.bin` and makes its engine ready to step (caches restored).
pub fn load(dir: &Path) -> Result<Checkpoint, CliError> {
    let path = dir.join(CHECKPOINT_FILE);
    let bytes = std::fs::read(&path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            if dir.join(crate::outputs::SUMMARY_FILE).exists() {
                CliError::Input(format!(
                    "{} holds a finished run (summary.json) and no {CHECKPOINT_FILE}: a finished \
                     run's checkpoint is removed; nothing to resume",
                    dir.display()
                ))
            } else {
                CliError::Input(format!(
                    "no {CHECKPOINT_FILE} in {}: nothing to resume (is it the output folder of a \
                     `feldspar run`?)",
                    dir.display()
                ))
            }
        } else {
            CliError::Input(format!(
                "{}: cannot read the checkpoint: {e}",
                path.display()
            ))
        }
    })?;
    decode(&bytes, &path)
}

/// Decodes the bytes of a checkpoint file (`path` names it in errors): header and format
/// checked, the decoding bounded by the size of `bytes` with the specimen loader's options (a
/// corrupt length prefix gives an error, not an allocation of its size; trailing bytes are
/// refused), the specimen checked for consistency (`Specimen::validate`) and the engine's
/// caches restored.
fn decode(bytes: &[u8], path: &Path) -> Result<Checkpoint, CliError> {
    if bytes.len() < 12 || &bytes[..8] != MAGIC {
        return Err(CliError::Input(format!(
            "{}: not a Feldspar checkpoint (bad header)",
            path.display()
        )));
    }
    let format = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
    if format != FORMAT {
        return Err(CliError::Input(format!(
            "{}: checkpoint format {format}, written by {} version of feldspar, but this \
             feldspar ({}) reads format {FORMAT}; finish it with the version that wrote it, or \
             start again with --force",
            path.display(),
            if format < FORMAT {
                "an older"
            } else {
                "a newer"
            },
            env!("CARGO_PKG_VERSION")
        )));
    }
    use bincode::Options;
    let opts = bincode::options()
        .with_fixint_encoding()
        .with_limit(bytes.len() as u64);
    let mut c: Checkpoint = opts.deserialize(&bytes[12..]).map_err(|e| {
        CliError::Input(format!(
            "{}: corrupt or incompatible checkpoint: {e}",
            path.display()
        ))
    })?;
    if c.format != FORMAT || c.seed != c.config.seed {
        return Err(CliError::Input(format!(
            "{}: inconsistent checkpoint (format {}, seed {} for a configuration with seed {})",
            path.display(),
            c.format,
            c.seed,
            c.config.seed
        )));
    }
    c.test
        .specimen
        .validate()
        .map_err(|m| CliError::Input(format!("{}: corrupt checkpoint: {m}", path.display())))?;
    c.test.specimen.engine.restore_caches();
    Ok(c)
}

/// Removes `dir/checkpoint.bin` if present.
pub fn remove(dir: &Path) -> Result<(), CliError> {
    let path = dir.join(CHECKPOINT_FILE);
    match std::fs::remove_file(&path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(crate::error::io_error(&path, e)),
    }
}

#[cfg(test)]
mod tests {
    //! The bounded decoding, and the golden file of the checkpoint format
    //! (`tests/golden/checkpoint-<FORMAT>.bin`): a tiny test's checkpoint must encode to exactly
    //! the committed bytes, and those bytes must decode and encode again unchanged. When a
    //! serialised struct changes, this fails until [`FORMAT`] is bumped and the file
    //! regenerated: `FELDSPAR_BLESS=1 cargo test -p feldspar-cli checkpoint`. Keep the golden
    //! files of older formats: each must be refused as written by an older version.

    use super::*;
    use std::path::PathBuf;

    fn golden_dir() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
    }

    const REGENERATE: &str = "FELDSPAR_BLESS=1 cargo test -p feldspar-cli checkpoint";

    /// A UCS test of a few dozen disks in two grains, after 30 steps of seating.
    fn tiny() -> (Config, LabTest) {
        let text = r#"
seed = 1
material = "alashan-granite"

[specimen]
resolution = "quick"
width = "3 mm"
height = "6 mm"

[grains]
min_diameter = "2 mm"
max_diameter = "3 mm"

[test]
lateral_strain = "outermost"
"#;
        let config = feldspar_config::parse_str(text, "golden.toml", &[]).unwrap();
        let specimen = crate::job::make_specimen(&config, None).unwrap();
        let params = feldspar_config::test_params(&config).unwrap();
        let mut test = LabTest::new(specimen, params).unwrap();
        test.advance(30).unwrap();
        (config, test)
    }

    #[test]
    fn a_corrupt_length_is_an_error_not_an_allocation() {
        let path = Path::new("out/checkpoint.bin");
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&FORMAT.to_le_bytes());
        bytes.extend_from_slice(&FORMAT.to_le_bytes());
        // the version string's length prefix: 2^62 bytes
        bytes.extend_from_slice(&(1u64 << 62).to_le_bytes());
        bytes.extend_from_slice(b"garbage");
        let msg = decode(&bytes, path).unwrap_err().to_string();
        // an error naming the file, not an abort on allocating 2^62 bytes (which a decoder that
        // trusts the prefix, such as bincode reading from a stream without a limit, would do)
        assert!(
            msg.contains("out/checkpoint.bin") && msg.contains("corrupt or incompatible"),
            "{msg}"
        );
        // a header alone, and plain garbage
        let msg = decode(&bytes[..12], path).unwrap_err().to_string();
        assert!(msg.contains("corrupt or incompatible"), "{msg}");
        let msg = decode(b"hello, world", path).unwrap_err().to_string();
        assert!(msg.contains("not a Feldspar checkpoint"), "{msg}");
    }

    /// The same options as the specimen loader: bytes after the checkpoint are refused (the
    /// plain `bincode::deserialize` would ignore them).
    #[test]
    fn bytes_after_the_checkpoint_are_refused() {
        let path = golden_dir().join(format!("checkpoint-{FORMAT}.bin"));
        let mut bytes = std::fs::read(&path).unwrap();
        assert!(decode(&bytes, &path).is_ok());
        bytes.extend_from_slice(b"trailing");
        let msg = decode(&bytes, &path).unwrap_err().to_string();
        assert!(msg.contains("corrupt or incompatible"), "{msg}");
    }

    #[test]
    fn the_checkpoint_format_matches_its_golden_file() {
        let path = golden_dir().join(format!("checkpoint-{FORMAT}.bin"));
        let (config, test) = tiny();
        let fresh = encode(&config, &test, 0.0, "golden").unwrap();
        if std::env::var_os("FELDSPAR_BLESS").is_some_and(|v| v == "1") {
            std::fs::create_dir_all(golden_dir()).unwrap();
            std::fs::write(&path, &fresh).unwrap();
            eprintln!("wrote {}", path.display());
            return;
        }
        let golden = std::fs::read(&path).unwrap_or_else(|e| {
            panic!(
                "{}: {e}. There is no golden file for checkpoint format {FORMAT}: after \
                 bumping FORMAT, write it with `{REGENERATE}` and commit it (keep the older ones)",
                path.display()
            )
        });
        let c = decode(&golden, &path).unwrap_or_else(|e| {
            panic!(
                "the golden checkpoint of format {FORMAT} no longer loads ({e}): a serialised \
                 struct of the test, specimen, engine or configuration changed. Bump FORMAT in \
                 crates/feldspar-cli/src/checkpoint.rs and regenerate with `{REGENERATE}`"
            )
        });
        let again = encode(&c.config, &c.test, c.wall_seconds, &c.version).unwrap();
        assert!(
            again == golden,
            "the golden checkpoint of format {FORMAT} loads but encodes to other bytes: the \
             saved format changed. Bump FORMAT in crates/feldspar-cli/src/checkpoint.rs and \
             regenerate with `{REGENERATE}`"
        );
        assert!(
            fresh == golden,
            "the golden checkpoint now encodes to {} bytes that differ from {} ({} bytes) \
             although FORMAT is still {FORMAT}: if a serialised struct changed (a field added, \
             removed, reordered, or its meaning changed), bump FORMAT in \
             crates/feldspar-cli/src/checkpoint.rs and regenerate with `{REGENERATE}`; if only \
             the numbers of the run changed, regenerate it with the same command",
            fresh.len(),
            path.display(),
            golden.len()
        );
    }

    /// A checkpoint of format `old` is refused as an older version's, with both formats named.
    fn check_older(bytes: &[u8], path: &Path, old: u32) {
        let msg = match decode(bytes, path) {
            Ok(_) => panic!(
                "{}: a checkpoint of format {old} was accepted",
                path.display()
            ),
            Err(e) => e.to_string(),
        };
        assert!(
            msg.contains(&format!(
                "checkpoint format {old}, written by an older version"
            )) && msg.contains(&format!("reads format {FORMAT}"))
                && msg.contains(&path.display().to_string()),
            "{msg}"
        );
    }

    #[test]
    fn older_checkpoint_formats_get_a_clear_error() {
        for entry in std::fs::read_dir(golden_dir()).unwrap() {
            let path = entry.unwrap().path();
            let name = path.file_name().unwrap().to_string_lossy().to_string();
            let Some(v) = name
                .strip_prefix("checkpoint-")
                .and_then(|n| n.strip_suffix(".bin"))
                .and_then(|n| n.parse::<u32>().ok())
            else {
                continue;
            };
            if v != FORMAT {
                check_older(&std::fs::read(&path).unwrap(), &path, v);
            }
        }
        // and the current golden file relabelled as the format before this one
        let path = golden_dir().join(format!("checkpoint-{FORMAT}.bin"));
        let mut bytes = std::fs::read(&path).unwrap();
        bytes[8..12].copy_from_slice(&(FORMAT - 1).to_le_bytes());
        check_older(&bytes, &path, FORMAT - 1);
    }
}
