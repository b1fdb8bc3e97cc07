//! Contact models. Each model is a pair of plain structs (constant properties, mutable state) and
//! a pure force-displacement function on the two bodies' kinematics, so that it can be tested on
//! two bodies and run in a tight loop over a flat vector of contacts.
//!
//! Conventions (docs/reference/contact-models.md, kinematics and signs):
//! contact normal n_c = (x_2 - x_1)/d from end 1 to end 2;
//! tangent t = (-n_y, n_x); gap g_c = d - (R_1 + R_2); contact point
//! x_c = x_1 + (R_1 + g_c/2) n_c; normal force F_n positive in compression; force on end 2 is
//! F_n n + F_s t and on end 1 its opposite; each end also receives the lever-arm moment
//! (x_c - x_i) x F and any bond moment (+M on end 2, -M on end 1).

pub mod linear;
pub mod pbond;
pub mod sjoint;
pub(crate) mod store;
pub mod wall;

pub use linear::{LinearContact, LinearMaterial};
pub use pbond::{BondClass, BondCoeffs, BondProps, BondState, BondStatus};
pub use sjoint::{JointProps, JointState};
pub use wall::WallContact;

use crate::math::*;
use serde::{Deserialize, Serialize};

/// The force a contact applies, written into the contact's own slot by the force pass.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
#[repr(C)]
pub struct SlotForce {
    /// Force on end 2 (N); end 1 receives its opposite. For a wall contact: force on the particle.
    pub f: [f64; 2],
    /// Moment on end 1 (N m).
    pub t1: f64,
    /// Moment on end 2 (N m); for a wall contact the particle's moment.
    pub t2: f64,
}

/// A contact's slot as the engine stores it: the [`SlotForce`] (f_x, f_y, t_1, t_2) in one
/// 32-byte record aligned to 32 bytes, so that it never straddles two cache lines and the
/// motion pass reads it with one aligned four-wide load (and picks its end's moment and sign
/// in registers). Saved (serde) as the [`SlotForce`] it holds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(from = "SlotForce", into = "SlotForce")]
#[repr(C, align(32))]
pub struct Slot {
    /// f_x, f_y (force on end 2, N), t_1, t_2 (moments on ends 1 and 2, N m).
    pub values: [f64; 4],
}

impl Slot {
    /// Force on end 2 (N); for a wall contact the force on the particle.
    #[inline(always)]
    pub fn f(&self) -> [f64; 2] {
        [self.values[0], self.values[1]]
    }

    /// Moment on end 1 (N m).
    #[inline(always)]
    pub fn t1(&self) -> f64 {
        self.values[2]
    }

    /// Moment on end 2 (N m).
    #[inline(always)]
    pub fn t2(&self) -> f64 {
        self.values[3]
    }

    /// The force and the two moments as one [`SlotForce`].
    #[inline(always)]
    pub fn force(&self) -> SlotForce {
        SlotForce {
            f: self.f(),
            t1: self.t1(),
            t2: self.t2(),
        }
    }
}

impl From<SlotForce> for Slot {
    #[inline(always)]
    fn from(s: SlotForce) -> Slot {
        Slot {
            values: [s.f[0], s.f[1], s.t1, s.t2],
        }
    }
}

impl From<Slot> for SlotForce {
    #[inline(always)]
    fn from(s: Slot) -> SlotForce {
        s.force()
    }
}

/// Kinematics of the two ends of a ball-ball contact.
#[derive(Clone, Copy, Debug, Default)]
pub struct Pair {
    /// Centre of end 1.
    pub x1: [f64; 2],
    /// Centre of end 2.
    pub x2: [f64; 2],
    /// Velocity of end 1.
    pub v1: [f64; 2],
    /// Velocity of end 2.
    pub v2: [f64; 2],
    /// Spin of end 1.
    pub w1: f64,
    /// Spin of end 2.
    pub w2: f64,
    /// Radius of end 1.
    pub r1: f64,
    /// Radius of end 2.
    pub r2: f64,
}

/// Derived geometry of a ball-ball contact.
#[derive(Clone, Copy, Debug, Default)]
pub struct Geometry {
    /// Unit contact normal n_c.
    pub n: [f64; 2],
    /// Contact gap g_c (negative in overlap).
    pub gap: f64,
    /// Contact point x_c.
    pub xc: [f64; 2],
    /// Relative velocity of end 2 with respect to end 1 at the contact point.
    pub vrel: [f64; 2],
}

impl Pair {
    /// Contact geometry and relative contact-point velocity (docs/reference/contact-models.md,
    /// kinematics and signs).
    #[inline(always)]
    pub fn geometry(&self) -> Geometry {
        let d = sub(self.x2, self.x1);
        let dist = norm(d);
        let n = if dist > 0.0 {
            let inv = 1.0 / dist;
            [d[0] * inv, d[1] * inv]
        } else {
            [1.0, 0.0]
        };
        let gap = dist - (self.r1 + self.r2);
        let xc = axpy(self.x1, self.r1 + 0.5 * gap, n);
        let vrel = sub(
            point_velocity(self.v2, self.w2, self.x2, xc),
            point_velocity(self.v1, self.w1, self.x1, xc),
        );
        Geometry { n, gap, xc, vrel }
    }
}

/// Assemble the slot of a force `f` on end 2 at `xc`, plus a moment `m` (+m on end 2, -m on end 1).
#[inline(always)]
pub fn slot_at(p: &Pair, xc: [f64; 2], f: [f64; 2], m: f64) -> SlotForce {
    SlotForce {
        f,
        t1: -cross(sub(xc, p.x1), f) - m,
        t2: cross(sub(xc, p.x2), f) + m,
    }
}

/// Coulomb slip of a trial shear force: returns (shear force, energy dissipated) for a trial
/// force `fs_trial`, previous force `fs_old`, limit `fs_max >= 0` and shear stiffness `ks`.
/// Dissipation is the mean shear force times the slip increment (|F*| - F_max)/k_s.
#[inline(always)]
pub fn coulomb(fs_trial: f64, fs_old: f64, fs_max: f64, ks: f64) -> (f64, f64) {
    if fs_trial.abs() <= fs_max {
        (fs_trial, 0.0)
    } else {
        let fs = fs_max.copysign(fs_trial);
        let slip = if ks > 0.0 {
            (fs_trial.abs() - fs_max) / ks
        } else {
            0.0
        };
        (fs, 0.5 * (fs_old.abs() + fs_max) * slip)
    }
}
