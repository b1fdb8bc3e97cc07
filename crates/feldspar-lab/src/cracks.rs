//! Microcracks: one per bond failure (fistPkg `ck.fis`), classified as in the grain-based
//! model: intragrain = parallel bond, intergrain = smooth joint; tensile or shear.

use feldspar_core::{BondBreak, BondModel, FailureMode};
use serde::{Deserialize, Serialize};

/// Failure mode of a crack.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum CrackMode {
    /// Tensile failure.
    Tensile,
    /// Shear failure.
    Shear,
}

/// Where the crack lies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum CrackLocation {
    /// Inside a grain (a parallel bond broke).
    Intragrain,
    /// On a grain boundary (a smooth-joint bond broke).
    Intergrain,
}

impl CrackMode {
    /// The name in tables (cracks.csv): "tensile" or "shear".
    pub fn name(self) -> &'static str {
        match self {
            CrackMode::Tensile => "tensile",
            CrackMode::Shear => "shear",
        }
    }
}

impl CrackLocation {
    /// The name in tables (cracks.csv): "intragrain" or "intergrain".
    pub fn name(self) -> &'static str {
        match self {
            CrackLocation::Intragrain => "intragrain",
            CrackLocation::Intergrain => "intergrain",
        }
    }
}

/// One microcrack.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Crack {
    /// Step of the failure.
    pub step: u64,
    /// Time (s).
    pub time: f64,
    /// Axial strain at that moment (compression positive).
    pub axial_strain: f64,
    /// Axial stress at that moment (Pa, compression positive); for a Brazilian test the
    /// indirect tensile stress 2F/(pi D t).
    pub axial_stress: f64,
    /// Position: the contact point (m).
    pub position: [f64; 2],
    /// Size: the bond width 2 R_bar (m).
    pub size: f64,
    /// Inclination of the crack trace from horizontal, anticlockwise, in [0, 180) degrees.
    /// The trace is perpendicular to the crack normal (contact normal, or joint normal).
    pub inclination_deg: f64,
    /// Tensile or shear.
    pub mode: CrackMode,
    /// Intragrain or intergrain.
    pub location: CrackLocation,
    /// Particles on both sides.
    pub particles: [u32; 2],
    /// Mineral names on both sides.
    pub minerals: [String; 2],
}

impl Crack {
    /// Build a crack record from an engine event.
    pub fn from_event(
        ev: &BondBreak,
        axial_strain: f64,
        axial_stress: f64,
        minerals: [String; 2],
    ) -> Crack {
        Crack {
            step: ev.step,
            time: ev.time,
            axial_strain,
            axial_stress,
            position: ev.position,
            size: ev.size,
            inclination_deg: trace_inclination(ev.normal),
            mode: match ev.mode {
                FailureMode::Tension => CrackMode::Tensile,
                FailureMode::Shear => CrackMode::Shear,
            },
            location: match ev.model {
                BondModel::ParallelBond => CrackLocation::Intragrain,
                BondModel::SmoothJoint => CrackLocation::Intergrain,
            },
            particles: [ev.i, ev.j],
            minerals,
        }
    }
}

/// Trace inclination (deg, [0, 180)) of a crack with unit normal n: the trace direction is the
/// normal turned by 90 degrees, angle(n) + 90, reduced to [0, 180) (axial data).
pub fn trace_inclination(n: [f64; 2]) -> f64 {
    let a = n[1].atan2(n[0]).to_degrees() + 90.0;
    let r = a.rem_euclid(180.0);
    if r >= 180.0 {
        0.0
    } else {
        r
    }
}

/// Counts of the four crack types (the study's Table 3).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct CrackCounts {
    /// Parallel bond, tension.
    pub intragrain_tensile: usize,
    /// Parallel bond, shear.
    pub intragrain_shear: usize,
    /// Smooth joint, tension.
    pub intergrain_tensile: usize,
    /// Smooth joint, shear.
    pub intergrain_shear: usize,
    /// All four (`summary.json` shows it; older result files without it read as 0).
    #[serde(default)]
    pub total: usize,
}

impl CrackCounts {
    /// Count a list of cracks.
    pub fn of(cracks: &[Crack]) -> CrackCounts {
        let mut c = CrackCounts::default();
        for k in cracks {
            match (k.location, k.mode) {
                (CrackLocation::Intragrain, CrackMode::Tensile) => c.intragrain_tensile += 1,
                (CrackLocation::Intragrain, CrackMode::Shear) => c.intragrain_shear += 1,
                (CrackLocation::Intergrain, CrackMode::Tensile) => c.intergrain_tensile += 1,
                (CrackLocation::Intergrain, CrackMode::Shear) => c.intergrain_shear += 1,
            }
        }
        c.total = cracks.len();
        c
    }

    /// Total of the four types.
    pub fn total(&self) -> usize {
        self.intragrain_tensile
            + self.intragrain_shear
            + self.intergrain_tensile
            + self.intergrain_shear
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inclination_of_trace() {
        // horizontal normal: vertical trace
        assert!((trace_inclination([1.0, 0.0]) - 90.0).abs() < 1e-12);
        assert!((trace_inclination([-1.0, 0.0]) - 90.0).abs() < 1e-12);
        // vertical normal: horizontal trace
        assert!(trace_inclination([0.0, 1.0]).abs() < 1e-12);
        assert!(trace_inclination([0.0, -1.0]).abs() < 1e-12);
        // normal at 45 deg: trace at 135 deg
        let s = 0.5f64.sqrt();
        assert!((trace_inclination([s, s]) - 135.0).abs() < 1e-9);
        assert!((trace_inclination([-s, -s]) - 135.0).abs() < 1e-9);
        assert!((trace_inclination([s, -s]) - 45.0).abs() < 1e-9);
    }
}
