//! Linear contact model (PFC `linear`, docs/reference/contact-models.md, linear model), with the
//! deformability method.
//!
//! * k_n = A E* / L with A = 2 R_bar t (t = 1), R_bar = min(R_1, R_2), L = R_1 + R_2;
//!   k_s = k_n / kappa*. For equal radii k_n = E*.
//! * absolute normal law (`lin_mode = 0`): F_n = k_n (g_r - g_c), clamped at 0 (no tension);
//!   active iff the surface gap g_s = g_c - g_r <= 0;
//! * incremental shear with the activation correction c = overlap / (-dd_n) on the step the
//!   contact becomes active: F_s* = F_s - c k_s dd_s;
//! * Coulomb slip: |F_s| <= mu F_n;
//! * an inactive contact carries no force and forgets its shear force.

use super::{coulomb, slot_at, Geometry, Pair, SlotForce};
use crate::math::*;
use serde::{Deserialize, Serialize};

/// Linear contact material of a particle (PFC names: `emod`, `kratio`, `fric`).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct LinearMaterial {
    /// Effective modulus E* (Pa).
    pub emod: f64,
    /// Normal-to-shear stiffness ratio kappa* = k_n/k_s.
    pub kratio: f64,
    /// Friction coefficient mu.
    pub fric: f64,
    /// Density (kg/m^3), used by specimen builders.
    pub density: f64,
}

impl LinearMaterial {
    /// Deformability method (2D, t = 1): k_n = 2 min(R_1,R_2) E* / (R_1 + R_2), k_s = k_n/kappa*.
    /// Between two different materials the moduli and ratios are averaged and the friction is
    /// the smaller one (PFC's inheritance takes min(fric) as well).
    pub fn stiffness(a: &LinearMaterial, b: &LinearMaterial, r1: f64, r2: f64) -> (f64, f64, f64) {
        let (emod, kratio, fric) = LinearMaterial::mixed(a, b);
        let kn = 2.0 * r1.min(r2) * emod / (r1 + r2);
        let ks = if kratio > 0.0 { kn / kratio } else { 0.0 };
        (kn, ks, fric)
    }

    /// (E*, kappa*, fric) of a contact between materials `a` and `b`: the means of the moduli
    /// and of the ratios, the smaller friction.
    pub fn mixed(a: &LinearMaterial, b: &LinearMaterial) -> (f64, f64, f64) {
        (
            0.5 * (a.emod + b.emod),
            0.5 * (a.kratio + b.kratio),
            a.fric.min(b.fric),
        )
    }
}

/// An unbonded linear ball-ball contact (properties and state together; 56 bytes + indices).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct LinearContact {
    /// End 1.
    pub i: u32,
    /// End 2.
    pub j: u32,
    /// Normal stiffness k_n (N/m).
    pub kn: f64,
    /// Shear stiffness k_s (N/m).
    pub ks: f64,
    /// Friction coefficient.
    pub fric: f64,
    /// Reference gap g_r (m).
    pub rgap: f64,
    /// Normal force (N, compression positive).
    pub fn_: f64,
    /// Shear force (N).
    pub fs: f64,
}

/// Linear force-displacement step on precomputed geometry `g`. Updates `fn_`, `fs` and returns
/// the force on end 2 and the slip dissipation (J).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn linear_part(
    kn: f64,
    ks: f64,
    fric: f64,
    rgap: f64,
    fn_: &mut f64,
    fs: &mut f64,
    g: &Geometry,
    dt: f64,
) -> ([f64; 2], f64) {
    let overlap = rgap - g.gap;
    if overlap < 0.0 {
        *fn_ = 0.0;
        *fs = 0.0;
        return ([0.0; 2], 0.0);
    }
    let t = tangent(g.n);
    let ddn = dot(g.vrel, g.n) * dt;
    let dds = dot(g.vrel, t) * dt;
    // activation correction: only the part of this increment after touching makes shear.
    let c = if *fn_ == 0.0 && ddn < 0.0 {
        (overlap / -ddn).min(1.0)
    } else {
        1.0
    };
    *fn_ = kn * overlap;
    let trial = *fs - c * ks * dds;
    let (fs_new, diss) = coulomb(trial, *fs, fric * *fn_, ks);
    *fs = fs_new;
    (
        [*fn_ * g.n[0] + fs_new * t[0], *fn_ * g.n[1] + fs_new * t[1]],
        diss,
    )
}

impl LinearContact {
    /// One force-displacement step of this contact.
    #[inline(always)]
    pub fn step(&mut self, p: &Pair, dt: f64) -> (SlotForce, f64) {
        self.step_at(p, &p.geometry(), dt)
    }

    /// [`LinearContact::step`] on the geometry `g = p.geometry()` computed beforehand.
    #[inline(always)]
    pub fn step_at(&mut self, p: &Pair, g: &Geometry, dt: f64) -> (SlotForce, f64) {
        let g = *g;
        let (f, diss) = linear_part(
            self.kn,
            self.ks,
            self.fric,
            self.rgap,
            &mut self.fn_,
            &mut self.fs,
            &g,
            dt,
        );
        (slot_at(p, g.xc, f, 0.0), diss)
    }

    /// Strain energy F_n^2/(2 k_n) + F_s^2/(2 k_s).
    pub fn strain_energy(&self) -> f64 {
        spring_energy(self.fn_, self.kn) + spring_energy(self.fs, self.ks)
    }
}

/// F^2 / (2k), zero for a zero stiffness.
#[inline]
pub fn spring_energy(f: f64, k: f64) -> f64 {
    if k > 0.0 {
        0.5 * f * f / k
    } else {
        0.0
    }
}
