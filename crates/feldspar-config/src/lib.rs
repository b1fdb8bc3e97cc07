//! Feldspar's job files.
//!
//! A job file is TOML with PFC's property names; [`load`] and [`parse_str`] turn it into a fully
//! resolved, validated [`Config`] with plain SI values (angles in degrees, as PFC stores them).
//!
//! * Any quantity may be a TOML number, in SI units (a bare angle is in degrees), or a string
//!   with a unit, e.g. `"0.1 mm"`, `"60 GPa"`, `"0.06 mm/min"`, `"50 deg"` (see [`units`]).
//! * `material = "alashan-granite"` (the default) fills `[minerals.*]` and `[smooth_joint]` with
//!   the study's micro-parameters; any key in the file overrides the preset value.
//!   `material = "none"` means every mineral property must be given.
//! * `--set dotted.key=value` overrides are applied to the document before it is read, so they
//!   may change anything, including `material` and `specimen.shape`. An override of one of two
//!   keys that exclude each other (`test.loading_rate` / `test.strain_rate`,
//!   `test.adaptive_ramp_strain` / `test.adaptive_ramp_steps`) replaces the other where the
//!   file gives it.
//! * Every error is one line naming the file, the dotted key, what is allowed and the line and
//!   column (or the override): see [`ConfigError`].
//!
//! [`examples()`] lists the commented example jobs; [`Config::to_toml_string`] writes a
//! configuration back with every value spelled out; [`key_reference`] is the reference of every
//! key (docs/job-keys.md, `feldspar keys`), generated from the schema, the defaults and the
//! validator.

#![forbid(unsafe_code)]
#![warn(missing_docs)]

mod de;
mod error;
mod examples;
pub mod params;
mod raw;
mod reference;
mod resolve;
mod schema;
mod tree;
mod types;
pub mod units;
mod validate;
mod write;

use std::path::Path;

use serde::Deserialize;

pub use error::{ConfigError, ErrorKind, Location};
pub use examples::examples;
pub use params::{specimen_params, test_params};
pub use reference::key_reference;
pub use types::{
    AdaptiveRamp, BondMaterial, Config, CrackInitiation, DampingVelocity, GrainPreset,
    GrainsConfig, JointKinematics, JointNormal, JointSpec, JointsBetween, LateralStrain,
    LinearMaterial, LoadingRate, MineralConfig, ModulusMethod, NumericsConfig, OutputConfig,
    Packing, PackingRelaxation, RadiusBin, Resolution, Shape, SpecimenConfig, StiffnessReading,
    TestConfig, TestKind, TimestepMethod, MATERIALS, MINERAL_NAMES,
};

pub use write::toml_number;

use error::Fault;
use tree::Node;

/// Reads and resolves the job file at `path`, after applying the `--set` overrides
/// (`"dotted.key=value"`, in order).
pub fn load(path: &Path, overrides: &[String]) -> Result<Config, ConfigError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
        path: origin.clone(),
        source,
    })?;
    parse_str(&text, &origin, overrides)
}

/// Resolves a job file given as text. `origin` names it in messages (a file name);
/// `overrides` are `"dotted.key=value"` strings applied in order, each value read as TOML or,
/// failing that, as a string (`specimen.shape=disk`, `test.loading_rate=5 mm/s`).
pub fn parse_str(text: &str, origin: &str, overrides: &[String]) -> Result<Config, ConfigError> {
    let mut root = tree::parse(text, origin)?;
    for o in overrides {
        tree::apply_override(&mut root, o, origin)?;
    }
    let raw = raw::RawConfig::deserialize(de::NodeDe {
        node: &root,
        path: String::new(),
    })
    .map_err(|e| {
        let at = e.at.unwrap_or(tree::At::None);
        ConfigError::Key {
            origin: origin.to_string(),
            key: e.key.unwrap_or_default(),
            kind: e.kind,
            message: e.message,
            location: tree::location(text, &at),
        }
    })?;
    let mut config = resolve::resolve(raw).map_err(|f| locate(f, text, origin, &root))?;
    config
        .faults()
        .map_err(|f| locate(f, text, origin, &root))?;
    config.clear_other_tests_keys();
    Ok(config)
}

/// Ties a resolution or validation fault to the place in the file that shows it best.
fn locate(fault: Fault, text: &str, origin: &str, root: &Node) -> ConfigError {
    let mut at = tree::find_at(root, &fault.key);
    if at == tree::At::None {
        if let Some(near) = &fault.near {
            at = tree::find_at(root, near);
        }
    }
    let location = tree::location(text, &at);
    fault.into_error(origin, location)
}

/// The main job's configuration: Alashan granite, quick resolution, UCS test, every default.
/// Equal to what the `"alashan-ucs"` example gives.
pub fn default_config() -> Config {
    parse_str("", "<defaults>", &[]).expect("the built-in defaults are valid")
}
