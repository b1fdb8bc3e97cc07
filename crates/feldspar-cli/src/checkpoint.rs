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
/// method; the test its side walls' and grips' state and each curve point its sigma_3.
pub const FORMAT: u32 = 13;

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
    let c = CheckpointRef {
        format: FORMAT,
        version: env!("CARGO_PKG_VERSION"),
        config,
        seed: config.seed,
        test,
        wall_seconds,
    };
    let mut bytes = Vec::with_capacity(1 << 20);
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&FORMAT.to_le_bytes());
    bincode::serialize_into(&mut bytes, &c).map_err(|e| {
        CliError::Runtime(format!(
            "{}: cannot encode the checkpoint: {e}",
            path.display()
        ))
    })?;
    feldspar_report::atomic::write_atomic(&path, &bytes)?;
    Ok(())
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
    if bytes.len() < 12 || &bytes[..8] != MAGIC {
        return Err(CliError::Input(format!(
            "{}: not a Feldspar checkpoint (bad header)",
            path.display()
        )));
    }
    let format = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
    if format != FORMAT {
        return Err(CliError::Input(format!(
            "{}: checkpoint format {format}, but this feldspar ({}) reads format {FORMAT}; \
             finish it with the version that wrote it, or start again with --force",
            path.display(),
            env!("CARGO_PKG_VERSION")
        )));
    }
    let mut c: Checkpoint = bincode::deserialize(&bytes[12..]).map_err(|e| {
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
