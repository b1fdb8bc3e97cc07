//! Smooth joint (PFC `smoothjoint`, docs/reference/contact-models.md, smooth joint).
//!
//! A planar interface with a joint normal n_j fixed in global axes (flipped at installation so
//! that n_j . n_c >= 0, as YADE JCFpm does), independent of the centre line of the two disks.
//! Joint radius R = lambda min(R_1, R_2) (`sj_rmul`), area A = 2 R t (t = 1); stiffnesses per
//! unit area `sj_kn`, `sj_ks` (Pa/m), totals k_n A and k_s A. No moment. Always active (PFC's
//! small-strain mode): the contact persists however far the disks slide.
//!
//! The relative displacement of the contact point is decomposed on (n_j, t_j):
//! dd_n = dd . n_j (opening positive), dd_s = dd . t_j. Normal law, gap based (our decision,
//! recommended by docs/reference/contact-models.md, smooth joint, gap bookkeeping): the joint gap
//! g_j accumulates dd_n and
//! F_n = -k_n A g_j, so a reopened joint recloses where it opened. Shear is incremental:
//! F_s* = F_s - k_s A dd_s.
//!
//! * Bonded (`sj_ten`, `sj_coh`, `sj_fa`): tension failure when F_n <= -sigma_c A (both forces
//!   vanish); else shear failure when |F_s*| >= (c + sigma tan phi) A with sigma = F_n/A, after
//!   which the unbonded law applies in the same step (the natural reading of section 3).
//! * Unbonded: open (F_n = F_s = 0) when g_j >= 0; else Coulomb with mu = `sj_fric`; while
//!   sliding the joint dilates: g_j <- g_j - du_slip tan(psi), du_slip = (|F_s*| - mu F_n)/(k_s A),
//!   which is the seed paper's F_n <- F_n + (|F_s*| - mu F_n)(k_n/k_s) tan(psi) (`sj_da` = psi).
//!
//! Kinematics ([`JointKinematics`], an open point of docs/reference/contact-models.md, smooth
//! joint: it says only that
//! PFC's force acts at the contact point, with lever-arm moments on the disks, and that YADE's
//! re-implementation applies none). [`JointKinematics::ContactPoint`], the default, is PFC's
//! reading: dd is the relative displacement of the contact point, rotations included, and the
//! force acts there. [`JointKinematics::Centres`] is YADE JCFpm's: dd is the relative
//! translation of the centres and the force acts on the centres, with no moment on either disk
//! (the joint then does not see the disks' rotations and does not turn them; angular momentum
//! is not conserved by a joint force off the centre line). Each is energy-consistent on its own;
//! mixing them is not: rotations left out of dd while the moments are applied ran away within
//! 1,600 steps on the quick UCS specimen.

use super::linear::spring_energy;
use super::{slot_at, BondStatus, Geometry, Pair, SlotForce};
use crate::events::FailureMode;
use crate::math::*;
use serde::{Deserialize, Serialize};

/// Smooth-joint material (PFC property names; angles in degrees).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct JointMaterial {
    /// Normal stiffness per unit area (Pa/m).
    pub sj_kn: f64,
    /// Shear stiffness per unit area (Pa/m).
    pub sj_ks: f64,
    /// Friction coefficient after failure.
    pub sj_fric: f64,
    /// Dilation angle (deg).
    pub sj_da: f64,
    /// Bond tensile strength (Pa).
    pub sj_ten: f64,
    /// Bond cohesion (Pa).
    pub sj_coh: f64,
    /// Bond friction angle (deg).
    pub sj_fa: f64,
    /// Radius multiplier.
    pub sj_rmul: f64,
    /// Whether the joint is installed bonded.
    pub bonded: bool,
    /// Which relative motion the joint sees and where its force acts.
    pub kinematics: JointKinematics,
}

/// Which relative motion a smooth joint sees and where its force acts (module docs).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(
    rename_all = "snake_case",
    expecting = "one of \"contact_point\" or \"centres\""
)]
pub enum JointKinematics {
    /// PFC's reading (the default): the relative displacement of the contact point,
    /// dd = (v_2 + w_2 x (x_c - x_2) - v_1 - w_1 x (x_c - x_1)) dt, and the force at x_c, with its
    /// lever-arm moments on both disks.
    #[default]
    ContactPoint,
    /// YADE JCFpm's reading: the relative translation of the centres, dd = (v_2 - v_1) dt, and
    /// the force on the centres, no moment.
    Centres,
}

/// Constant properties of a smooth-joint contact (`repr(C)`: the AVX-512 joint kernel reads
/// the f64s after `i` and `j` as rows of four and two).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
#[repr(C)]
pub struct JointProps {
    /// End 1.
    pub i: u32,
    /// End 2.
    pub j: u32,
    /// Joint normal n_j, oriented so that n_j . n_c >= 0 at installation.
    pub nj: [f64; 2],
    /// Normal stiffness k_n A (N/m).
    pub kn_a: f64,
    /// Shear stiffness k_s A (N/m).
    pub ks_a: f64,
    /// Joint radius R (m); area 2R.
    pub radius: f64,
    /// Friction coefficient mu.
    pub fric: f64,
    /// tan of the dilation angle.
    pub tan_da: f64,
    /// Tensile strength (Pa).
    pub ten: f64,
    /// Cohesion (Pa).
    pub coh: f64,
    /// tan of the bond friction angle.
    pub tan_fa: f64,
    /// [`JointKinematics::Centres`]: the joint sees the centres' relative translation and puts
    /// no moment on the disks.
    pub centres: bool,
}

impl JointProps {
    /// Joint between `i`, `j` (radii `r1`, `r2`, centre-line normal `nc`) with joint normal
    /// `normal` (flipped to agree with `nc`) and material `m`.
    pub fn new(
        i: u32,
        j: u32,
        r1: f64,
        r2: f64,
        nc: [f64; 2],
        normal: [f64; 2],
        m: &JointMaterial,
    ) -> JointProps {
        let nlen = norm(normal);
        let mut nj = [normal[0] / nlen, normal[1] / nlen];
        if dot(nj, nc) < 0.0 {
            nj = [-nj[0], -nj[1]];
        }
        let radius = m.sj_rmul * r1.min(r2);
        let area = 2.0 * radius;
        JointProps {
            i,
            j,
            nj,
            kn_a: m.sj_kn * area,
            ks_a: m.sj_ks * area,
            radius,
            fric: m.sj_fric,
            tan_da: m.sj_da.to_radians().tan(),
            ten: m.sj_ten,
            coh: m.sj_coh,
            tan_fa: m.sj_fa.to_radians().tan(),
            centres: m.kinematics == JointKinematics::Centres,
        }
    }

    /// Joint area A = 2 R (t = 1).
    #[inline(always)]
    pub fn area(&self) -> f64 {
        2.0 * self.radius
    }
}

/// Mutable state of a smooth-joint contact (`repr(C)`: the AVX-512 joint kernel reads gap,
/// F_n and F_s as rows).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
#[repr(C)]
pub struct JointState {
    /// Joint gap g_j (m): negative when closed; F_n = -k_n A g_j.
    pub gap: f64,
    /// Normal force (N, compression positive).
    pub fn_: f64,
    /// Shear force (N).
    pub fs: f64,
    /// Bonded, broken, or never bonded.
    pub status: BondStatus,
    /// Set on the step the bond breaks, cleared when the event is collected.
    pub just_broke: bool,
    /// Sliding in the last step (PFC `sj_slip`).
    pub slip: bool,
}

/// Strain energy F_n^2/(2 k_n A) + F_s^2/(2 k_s A).
#[inline]
pub fn joint_energy(p: &JointProps, s: &JointState) -> f64 {
    spring_energy(s.fn_, p.kn_a) + spring_energy(s.fs, p.ks_a)
}

/// One force-displacement step; returns the slot, the slip dissipation and the energy released
/// by a failure in this step (J).
#[inline(always)]
pub fn joint_step(p: &JointProps, s: &mut JointState, k: &Pair, dt: f64) -> (SlotForce, f64, f64) {
    joint_step_at(p, s, k, &k.geometry(), dt)
}

/// [`joint_step`] on the geometry `g = k.geometry()` computed beforehand.
#[inline(always)]
pub fn joint_step_at(
    p: &JointProps,
    s: &mut JointState,
    k: &Pair,
    g: &Geometry,
    dt: f64,
) -> (SlotForce, f64, f64) {
    let g = *g;
    let t = tangent(p.nj);
    let vrel = if p.centres { sub(k.v2, k.v1) } else { g.vrel };
    let ddn = dot(vrel, p.nj) * dt;
    let dds = dot(vrel, t) * dt;
    s.gap += ddn;
    let mut trial = s.fs - p.ks_a * dds;
    let mut fnorm = -p.kn_a * s.gap;
    let area = p.area();
    let mut diss = 0.0;
    let mut broken = 0.0;
    s.slip = false;
    let mut unbonded = s.status != BondStatus::Bonded;
    if !unbonded {
        let mode = if fnorm <= -p.ten * area {
            Some(FailureMode::Tension)
        } else if trial.abs() >= (p.coh + fnorm / area * p.tan_fa) * area {
            Some(FailureMode::Shear)
        } else {
            None
        };
        if let Some(mode) = mode {
            s.status = match mode {
                FailureMode::Tension => BondStatus::BrokenTension,
                FailureMode::Shear => BondStatus::BrokenShear,
            };
            s.just_broke = true;
            broken = spring_energy(fnorm, p.kn_a) + spring_energy(trial, p.ks_a);
            if mode == FailureMode::Tension {
                trial = 0.0;
            }
            unbonded = true;
        }
    }
    if unbonded {
        if s.gap >= 0.0 {
            fnorm = 0.0;
            trial = 0.0;
        } else {
            let limit = p.fric * fnorm;
            if trial.abs() > limit {
                let du = if p.ks_a > 0.0 {
                    (trial.abs() - limit) / p.ks_a
                } else {
                    0.0
                };
                diss = 0.5 * (s.fs.abs() + limit) * du;
                trial = limit.copysign(trial);
                s.gap -= du * p.tan_da;
                fnorm = -p.kn_a * s.gap;
                s.slip = true;
            }
        }
    }
    s.fn_ = fnorm;
    s.fs = trial;
    if broken > 0.0 {
        // the failure released what the springs held beyond what they still hold
        broken -= joint_energy(p, s);
        diss = 0.0;
    }
    let f = [
        fnorm * p.nj[0] + trial * t[0],
        fnorm * p.nj[1] + trial * t[1],
    ];
    let slot = if p.centres {
        SlotForce {
            f,
            t1: 0.0,
            t2: 0.0,
        }
    } else {
        slot_at(k, g.xc, f, 0.0)
    };
    (slot, diss, broken)
}
