//! Grain-based specimens: bonded-disk genesis, lattices, grain structure and minerals.
pub mod grains;

pub mod genesis;
