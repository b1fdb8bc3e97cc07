//! # feldspar-lab: laboratory tests on specimens
//!
//! Uniaxial compression (UCS) and Brazilian (BTS) tests as fistPkg's `ct.fis` and `dc.fis`
//! run them (docs/reference/grain-structure-and-genesis.md), crack records (same page). The mapping from a
//! job configuration to [`TestParams`] is `feldspar_config::params`: the configuration names
//! the kinds defined here.
//!
//! A test is a serialisable state machine, [`LabTest`]: the caller advances it in chunks of
//! steps ([`LabTest::advance`]), reports progress between chunks, and may save it at any chunk
//! boundary and resume it bit-identically.
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod cracks;
pub mod envelope;
pub mod test;

pub use cracks::{Crack, CrackCounts, CrackLocation, CrackMode};
pub use envelope::{hoek_brown, mohr_coulomb, HoekBrown, MohrCoulomb, Peak};
pub use test::{
    CrackInitiation, CurvePoint, LabError, LabTest, LateralStrain, MeasurementCircle,
    ModulusMethod, Phase, Schedule, SlowdownRamp, Status, TestKind, TestParams, TestResult,
};
