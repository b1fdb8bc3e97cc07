//! Bond-failure events: the engine's only output channel besides its state.

use serde::{Deserialize, Serialize};

/// How a bond failed (PFC `bond_break` mode: 1 = tension, 2 = shear).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FailureMode {
    /// Tensile failure: sigma_max >= tensile strength.
    Tension,
    /// Shear failure: tau >= shear strength.
    Shear,
}

/// Which bonded model failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum BondModel {
    /// Linear parallel bond (intragranular in a grain-based model).
    ParallelBond,
    /// Bonded smooth joint (intergranular in a grain-based model).
    SmoothJoint,
}

/// One bond failure (one microcrack, as fistPkg's `ck.fis` counts them).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BondBreak {
    /// Step at which the bond failed.
    pub step: u64,
    /// Time (s).
    pub time: f64,
    /// Contact point x_c = x_1 + (R_1 + g_c/2) n_c (m).
    pub position: [f64; 2],
    /// First particle.
    pub i: u32,
    /// Second particle.
    pub j: u32,
    /// Crack normal: the contact normal n_c for a parallel bond, the joint normal n_j for a smooth
    /// joint (docs/reference/grain-structure-and-genesis.md, cracks). The crack trace is
    /// perpendicular to it.
    pub normal: [f64; 2],
    /// Tension or shear.
    pub mode: FailureMode,
    /// Parallel bond or smooth joint.
    pub model: BondModel,
    /// Crack size: the bond width 2 R_bar (m).
    pub size: f64,
    /// Strain energy released by the failure (J), the same amount the energy ledger adds to
    /// `bond_break`: the bond's strain energy for a parallel bond; for a smooth joint what its
    /// springs held before the failure less what they still hold under the unbonded law.
    pub energy: f64,
}
