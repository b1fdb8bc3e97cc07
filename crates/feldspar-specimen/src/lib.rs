//! Grain-based specimens: bonded-disk genesis, lattices, grain structure and minerals.
#![forbid(unsafe_code)]
pub mod grains;

pub mod fire;
pub mod genesis;
mod push_apart;
pub mod specimen;

pub use specimen::{
    build, build_with_grains, Specimen, SpecimenParams, SpecimenReport, SpecimenShape,
};
