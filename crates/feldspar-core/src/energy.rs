//! Energy bookkeeping.
//!
//! Balance over a test: boundary work = strain (contacts and bonds) + kinetic + friction slip +
//! local damping + energy released by bond failure (+ dilation work, which is returned as normal
//! strain energy of the joints). The ledger holds the accumulated terms; the instantaneous ones
//! (kinetic, strain) are computed from the state by [`crate::Engine::energy`].

use serde::{Deserialize, Serialize};

/// Accumulated energy terms (J, per metre of thickness), plus a snapshot of the stored terms.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct EnergyLedger {
    /// Kinetic energy sum(m v^2/2 + I w^2/2) (snapshot).
    pub kinetic: f64,
    /// Strain energy in linear springs, bonds and joints (snapshot).
    pub strain: f64,
    /// Work done on the particles by the walls (accumulated): the sum over the walls of
    /// -F_wall . v_wall dt.
    pub boundary_work: f64,
    /// Energy dissipated by Coulomb slip (accumulated): mean shear force times slip increment.
    pub friction: f64,
    /// Energy dissipated by local damping (accumulated): sum |F_d . v| dt.
    pub damping: f64,
    /// Strain energy lost when bonds break (accumulated).
    pub bond_break: f64,
}

impl EnergyLedger {
    /// Relative error of the balance: |W - (strain + kinetic + friction + damping + bond_break)|
    /// divided by max(|W|, tiny).
    pub fn balance_error(&self) -> f64 {
        let stored = self.strain + self.kinetic + self.friction + self.damping + self.bond_break;
        (self.boundary_work - stored).abs() / self.boundary_work.abs().max(1e-300)
    }
}
