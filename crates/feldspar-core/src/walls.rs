//! Rigid walls: line segments that are fixed or move at a set velocity (platens, vessel walls).

use serde::{Deserialize, Serialize};

/// A rigid wall segment from `p0` to `p1`, translating at `velocity`.
///
/// Its contacts with particles use the linear model with the deformability method for a
/// ball-facet contact: A = 2 R t, L = R, so k_n = 2 E* (t = 1), k_s = k_n / kratio
/// (docs/reference/contact-models.md, linear model). `kratio = 0` means no shear stiffness.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Wall {
    /// First end point (m).
    pub p0: [f64; 2],
    /// Second end point (m).
    pub p1: [f64; 2],
    /// Translation velocity (m/s).
    pub velocity: [f64; 2],
    /// Effective modulus E* of the wall-particle contacts (Pa).
    pub emod: f64,
    /// Normal-to-shear stiffness ratio (0: no shear stiffness).
    pub kratio: f64,
    /// Friction coefficient.
    pub fric: f64,
    /// Total force exerted by the particles on the wall in the last force pass (N).
    pub force: [f64; 2],
    /// Work done by the wall on the particles since the start (J): the sum over steps of
    /// -F_wall . (v dt), with F_wall averaged over the step (trapezoidal rule).
    pub work: f64,
    /// Displacement since the last neighbour search (m).
    pub moved: f64,
}

impl Wall {
    /// A frictionless wall without shear stiffness.
    pub fn new(p0: [f64; 2], p1: [f64; 2], emod: f64) -> Wall {
        Wall {
            p0,
            p1,
            velocity: [0.0; 2],
            emod,
            kratio: 0.0,
            fric: 0.0,
            force: [0.0; 2],
            work: 0.0,
            moved: 0.0,
        }
    }

    /// Closest point of the segment to `c`.
    #[inline]
    pub fn closest_point(&self, c: [f64; 2]) -> [f64; 2] {
        let d = [self.p1[0] - self.p0[0], self.p1[1] - self.p0[1]];
        let l2 = d[0] * d[0] + d[1] * d[1];
        let s = if l2 > 0.0 {
            (((c[0] - self.p0[0]) * d[0] + (c[1] - self.p0[1]) * d[1]) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        [self.p0[0] + s * d[0], self.p0[1] + s * d[1]]
    }

    /// Distance from `c` to the segment.
    #[inline]
    pub fn distance(&self, c: [f64; 2]) -> f64 {
        let q = self.closest_point(c);
        ((c[0] - q[0]).powi(2) + (c[1] - q[1]).powi(2)).sqrt()
    }
}
