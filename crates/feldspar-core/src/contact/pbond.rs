//! Linear parallel bond (PFC `linearpbond`, docs/reference/contact-models.md, linear parallel
//! bond).
//!
//! The linear model of [`super::linear`] in parallel with an elastic cement patch of radius
//! R_bar = lambda min(R_1, R_2) (`pb_rmul`), area A = 2 R_bar t and second moment
//! I = (2/3) R_bar^3 t (t = 1). Bond stiffness per unit area k_bar_n = E_bar* / (R_1 + R_2)
//! (`pb_emod`), k_bar_s = k_bar_n / kappa_bar* (`pb_kratio`). Incremental update (bonded only, no
//! activation correction, active whatever the gap):
//!
//! * F_n <- F_n - k_bar_n A dd_n, F_s <- F_s - k_bar_s A dd_s, M <- M - k_bar_n I dtheta.
//!
//! Failure, tension first (PFC `pbSMax`, `pbShearStrength`):
//!
//! * sigma = -F_n/A (tension positive), sigma_max = sigma + beta |M| R_bar / I (`pb_mcf` = beta);
//!   tension if sigma_max >= sigma_c (`pb_ten`);
//! * else tau = |F_s|/A, tau_c = c - sigma tan(phi) (`pb_coh`, `pb_fa`), with sigma capped at
//!   sigma_c; shear if tau >= tau_c.
//!
//! On failure the bond force and moment vanish and the contact carries on as linear with friction.

use super::linear::{linear_part, spring_energy};
use super::{slot_at, Geometry, Pair, SlotForce};
use crate::events::FailureMode;
use crate::math::*;
use serde::{Deserialize, Serialize};

/// Bond state code, as PFC's `pb_state`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[repr(u8)]
pub enum BondStatus {
    /// Never bonded (PFC `pb_state = 0`; smooth joints installed without a bond).
    Unbonded = 0,
    /// Intact bond (PFC `pb_state = 3`).
    #[default]
    Bonded = 3,
    /// Broken in tension (1).
    BrokenTension = 1,
    /// Broken in shear (2).
    BrokenShear = 2,
}

/// Per-contact properties of a parallel-bonded contact as stored (32 bytes): the two ends, the
/// [`BondClass`] it belongs to, the reference gap and the radii's reciprocal product q.
/// Everything else is derived per step from the class, the two radii and q by
/// [`BondClass::coeffs`]: streaming 32 instead of 120 bytes per bond costs a few products.
/// (Radii do not change after bonding.) q is stored rather than divided out in every step
/// because the vector divider is the bond kernel's busiest unit: the law still divides three
/// times per bond (1 / |d|, the activation fraction and the slip), and most blocks of eight
/// bonds need all three (docs/benchmarks.md).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct BondProps {
    /// End 1.
    pub i: u32,
    /// End 2.
    pub j: u32,
    /// Index into the engine's bond classes.
    pub class: u32,
    /// Reference gap of the linear part g_r (m); the initial overlap at bonding.
    pub rgap: f64,
    /// The radii's reciprocal product q = 1 / ((R_1 + R_2) min(R_1, R_2))
    /// ([`radius_reciprocal`]), stored at bonding: the one division of [`BondClass::coeffs`]
    /// that depends on nothing that changes.
    pub q: f64,
}

/// q = 1 / ((R_1 + R_2) min(R_1, R_2)), from which [`BondClass::coeffs`] derives 1 / (R_1 + R_2)
/// = q min(R_1, R_2) and 1 / R_bar = q (R_1 + R_2) / lambda by products.
#[inline(always)]
pub fn radius_reciprocal(r1: f64, r2: f64) -> f64 {
    1.0 / ((r1 + r2) * r1.min(r2))
}

/// Constants shared by every bond made of one bond material between one pair of linear
/// materials; the engine keeps one per distinct combination. `repr(C)`: the AVX-512 bond
/// kernel reads a block's mixed classes as rows of four f64s.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[repr(C)]
pub struct BondClass {
    /// Linear part: effective modulus E* (Pa, mean of the two materials', see
    /// [`super::linear::LinearMaterial::stiffness`]).
    pub emod: f64,
    /// Linear part: kn/ks.
    pub kratio: f64,
    /// Linear part: friction coefficient.
    pub fric: f64,
    /// The bond material.
    pub bond: BondMaterial,
    /// tan of the bond friction angle (precomputed).
    pub tan_fa: f64,
    /// 1 / kratio, 0 when kratio <= 0 (precomputed: the step multiplies instead of dividing).
    pub ks_per_kn: f64,
    /// 1 / pb_kratio, 0 when pb_kratio <= 0 (precomputed).
    pub kbs_per_kbn: f64,
    /// 1 / pb_rmul (precomputed).
    pub inv_rmul: f64,
}

/// Everything the force law of one bond needs (formulas in the module docs), derived from its
/// [`BondClass`] and radii.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BondCoeffs {
    /// Linear normal stiffness k_n = 2 min(R_1, R_2) E* / (R_1 + R_2) (N/m).
    pub kn: f64,
    /// Linear shear stiffness k_s = k_n / kappa* (N/m).
    pub ks: f64,
    /// Linear friction coefficient.
    pub fric: f64,
    /// Reference gap of the linear part g_r (m).
    pub rgap: f64,
    /// Bond normal stiffness k_bar_n A (N/m).
    pub kbn_a: f64,
    /// Bond shear stiffness k_bar_s A (N/m).
    pub kbs_a: f64,
    /// Bond bending stiffness k_bar_n I (N m/rad).
    pub kbn_i: f64,
    /// Bond radius R_bar (m).
    pub rbar: f64,
    /// Tensile strength sigma_c (Pa).
    pub ten: f64,
    /// Cohesion c (Pa).
    pub coh: f64,
    /// tan of the friction angle phi.
    pub tan_fa: f64,
    /// 1 / A.
    pub inv_area: f64,
    /// beta R_bar / I: sigma_max = -F_n/A + this |M|.
    pub bend: f64,
}

impl BondClass {
    /// The class of bonds of material `m` whose linear part has modulus `emod`, stiffness ratio
    /// `kratio` and friction `fric`.
    pub fn new(emod: f64, kratio: f64, fric: f64, m: &BondMaterial) -> BondClass {
        BondClass {
            emod,
            kratio,
            fric,
            bond: *m,
            tan_fa: m.pb_fa.to_radians().tan(),
            ks_per_kn: if kratio > 0.0 { 1.0 / kratio } else { 0.0 },
            kbs_per_kbn: if m.pb_kratio > 0.0 {
                1.0 / m.pb_kratio
            } else {
                0.0
            },
            inv_rmul: 1.0 / m.pb_rmul,
        }
    }

    /// Coefficients of a bond of this class with reference gap `rgap` between disks of radii
    /// `r1`, `r2`: R_bar = lambda min(R), A = 2 R_bar, I = (2/3) R_bar^3, k_bar_n = E_bar* /
    /// (R_1 + R_2), k_bar_s = k_bar_n / kappa_bar* (docs/reference/contact-models.md, linear
    /// parallel bond), and the linear
    /// part by the deformability method.
    ///
    /// No division: the bond's stored q = 1 / ((R_1 + R_2) min(R)) ([`radius_reciprocal`])
    /// gives both 1 / (R_1 + R_2) = q min(R) and 1 / R_bar = q (R_1 + R_2) / lambda; the
    /// stiffness ratios are precomputed reciprocals.
    #[inline(always)]
    pub fn coeffs(&self, rgap: f64, q: f64, r1: f64, r2: f64) -> BondCoeffs {
        let m = &self.bond;
        let rmin = r1.min(r2);
        let sum = r1 + r2;
        let inv_sum = q * rmin;
        let kn = 2.0 * rmin * self.emod * inv_sum;
        let ks = kn * self.ks_per_kn;
        let rbar = m.pb_rmul * rmin;
        let area = 2.0 * rbar;
        let kbar_n = m.pb_emod * inv_sum;
        let kbn_a = kbar_n * area;
        let inv_rbar = q * sum * self.inv_rmul;
        BondCoeffs {
            kn,
            ks,
            fric: self.fric,
            rgap,
            kbn_a,
            kbs_a: kbn_a * self.kbs_per_kbn,
            kbn_i: kbar_n * (2.0 / 3.0) * rbar * rbar * rbar,
            rbar,
            ten: m.pb_ten,
            coh: m.pb_coh,
            tan_fa: self.tan_fa,
            inv_area: 0.5 * inv_rbar,
            // beta R_bar / I = 1.5 beta / R_bar^2
            bend: 1.5 * m.pb_mcf * inv_rbar * inv_rbar,
        }
    }
}

/// Parallel-bond material parameters (PFC names), before they are applied to a contact
/// (`repr(C)`, see [`BondClass`]).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[repr(C)]
pub struct BondMaterial {
    /// Bond effective modulus E_bar* (Pa).
    pub pb_emod: f64,
    /// Bond stiffness ratio kappa_bar*.
    pub pb_kratio: f64,
    /// Tensile strength (Pa).
    pub pb_ten: f64,
    /// Cohesion (Pa).
    pub pb_coh: f64,
    /// Friction angle (degrees).
    pub pb_fa: f64,
    /// Radius multiplier lambda.
    pub pb_rmul: f64,
    /// Moment contribution factor beta.
    pub pb_mcf: f64,
}

impl BondCoeffs {
    /// Bond area A = 2 R_bar (t = 1).
    #[inline(always)]
    pub fn area(&self) -> f64 {
        2.0 * self.rbar
    }

    /// Bond second moment I = (2/3) R_bar^3.
    #[inline(always)]
    pub fn inertia(&self) -> f64 {
        2.0 / 3.0 * self.rbar * self.rbar * self.rbar
    }
}

/// Mutable state of a parallel-bonded contact.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
#[repr(C)]
pub struct BondState {
    /// Linear normal force (N).
    pub lin_fn: f64,
    /// Linear shear force (N).
    pub lin_fs: f64,
    /// Bond normal force F_bar_n (N, compression positive).
    pub pb_fn: f64,
    /// Bond shear force F_bar_s (N).
    pub pb_fs: f64,
    /// Bond bending moment M_bar (N m).
    pub pb_m: f64,
    /// Bonded or broken.
    pub status: BondStatus,
    /// Set on the step the bond breaks, cleared when the event is collected.
    pub just_broke: bool,
}

/// Result of one parallel-bond step besides the slot.
#[derive(Clone, Copy, Debug, Default)]
pub struct StepLoss {
    /// Friction slip dissipation (J).
    pub friction: f64,
    /// Strain energy released by a failure this step (J).
    pub broken: f64,
    /// Overlap of the linear part g_r - g_c (m), negative when apart.
    pub overlap: f64,
}

/// Peak stresses of a bond: (sigma_max, tau, tau_c) as defined in the module docs.
#[inline(always)]
pub fn bond_stresses(p: &BondCoeffs, pb_fn: f64, pb_fs: f64, pb_m: f64) -> (f64, f64, f64) {
    let sigma = -pb_fn * p.inv_area;
    let sigma_max = sigma + p.bend * pb_m.abs();
    let tau = pb_fs.abs() * p.inv_area;
    let tau_c = p.coh - sigma.min(p.ten) * p.tan_fa;
    (sigma_max, tau, tau_c)
}

/// One force-displacement step of a parallel-bonded contact (linear part plus bond).
#[inline(always)]
pub fn bond_step(p: &BondCoeffs, s: &mut BondState, k: &Pair, dt: f64) -> (SlotForce, StepLoss) {
    bond_step_at(p, s, k, &k.geometry(), dt)
}

/// [`bond_step`] on the geometry `g = k.geometry()` computed beforehand (the force pass computes
/// the geometry of a block of contacts first, so that their square roots and divisions overlap).
#[inline(always)]
pub fn bond_step_at(
    p: &BondCoeffs,
    s: &mut BondState,
    k: &Pair,
    g: &Geometry,
    dt: f64,
) -> (SlotForce, StepLoss) {
    let g = *g;
    let (mut f, friction) = linear_part(
        p.kn,
        p.ks,
        p.fric,
        p.rgap,
        &mut s.lin_fn,
        &mut s.lin_fs,
        &g,
        dt,
    );
    let mut loss = StepLoss {
        friction,
        broken: 0.0,
        overlap: p.rgap - g.gap,
    };
    let mut m = 0.0;
    if s.status == BondStatus::Bonded {
        let t = tangent(g.n);
        let ddn = dot(g.vrel, g.n) * dt;
        let dds = dot(g.vrel, t) * dt;
        let dtheta = (k.w2 - k.w1) * dt;
        s.pb_fn -= p.kbn_a * ddn;
        s.pb_fs -= p.kbs_a * dds;
        s.pb_m -= p.kbn_i * dtheta;
        let (sigma_max, tau, tau_c) = bond_stresses(p, s.pb_fn, s.pb_fs, s.pb_m);
        let mode = if sigma_max >= p.ten {
            Some(FailureMode::Tension)
        } else if tau >= tau_c {
            Some(FailureMode::Shear)
        } else {
            None
        };
        match mode {
            Some(mode) => {
                loss.broken = bond_energy(p, s);
                s.pb_fn = 0.0;
                s.pb_fs = 0.0;
                s.pb_m = 0.0;
                s.status = match mode {
                    FailureMode::Tension => BondStatus::BrokenTension,
                    FailureMode::Shear => BondStatus::BrokenShear,
                };
                s.just_broke = true;
            }
            None => {
                f[0] += s.pb_fn * g.n[0] + s.pb_fs * t[0];
                f[1] += s.pb_fn * g.n[1] + s.pb_fs * t[1];
                m = s.pb_m;
            }
        }
    }
    (slot_at(k, g.xc, f, m), loss)
}

/// Strain energy of the bond: F_n^2/(2 k_bar_n A) + F_s^2/(2 k_bar_s A) + M^2/(2 k_bar_n I).
#[inline]
pub fn bond_energy(p: &BondCoeffs, s: &BondState) -> f64 {
    spring_energy(s.pb_fn, p.kbn_a)
        + spring_energy(s.pb_fs, p.kbs_a)
        + spring_energy(s.pb_m, p.kbn_i)
}

/// Strain energy of the whole contact: linear springs plus bond.
#[inline]
pub fn contact_energy(p: &BondCoeffs, s: &BondState) -> f64 {
    spring_energy(s.lin_fn, p.kn) + spring_energy(s.lin_fs, p.ks) + bond_energy(p, s)
}
