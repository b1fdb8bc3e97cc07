//! Particle-wall linear contact (docs/reference/contact-models.md, linear model, ball-facet case).
//!
//! The wall is end 1 and the particle end 2: n = (x_ball - q)/|x_ball - q| with q the closest
//! point of the segment; gap g = |x_ball - q| - R; contact point x_c = x_ball - (R + g/2) n.
//! Normal force F_n = k_n (g_r - g) clamped at 0; incremental shear with Coulomb slip.
//! Deformability: k_n = 2 E* (A = 2R t, L = R, t = 1), k_s = k_n/kappa*.

use super::{coulomb, SlotForce};
use crate::math::*;
use crate::walls::Wall;
use serde::{Deserialize, Serialize};

/// A particle-wall contact (properties and state).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct WallContact {
    /// Particle index.
    pub p: u32,
    /// Wall index.
    pub wall: u32,
    /// Normal stiffness (N/m).
    pub kn: f64,
    /// Shear stiffness (N/m).
    pub ks: f64,
    /// Friction coefficient.
    pub fric: f64,
    /// Reference gap (m).
    pub rgap: f64,
    /// Normal force (N, compression positive).
    pub fn_: f64,
    /// Shear force (N).
    pub fs: f64,
}

impl WallContact {
    /// A new contact of particle `p` (radius `r`) with wall `wi`.
    pub fn new(p: u32, wi: u32, wall: &Wall, _r: f64) -> WallContact {
        let kn = 2.0 * wall.emod;
        WallContact {
            p,
            wall: wi,
            kn,
            ks: if wall.kratio > 0.0 {
                kn / wall.kratio
            } else {
                0.0
            },
            fric: wall.fric,
            rgap: 0.0,
            fn_: 0.0,
            fs: 0.0,
        }
    }

    /// Gap of the particle at `x` with radius `r` to `wall`.
    #[inline(always)]
    pub fn gap(wall: &Wall, x: [f64; 2], r: f64) -> f64 {
        wall.distance(x) - r
    }

    /// One force-displacement step. Returns the slot (force and moment on the particle in `f`
    /// and `t2`) and the slip dissipation.
    #[inline(always)]
    pub fn step(
        &mut self,
        wall: &Wall,
        x: [f64; 2],
        v: [f64; 2],
        w: f64,
        r: f64,
        dt: f64,
    ) -> (SlotForce, f64) {
        let q = wall.closest_point(x);
        let d = sub(x, q);
        let dist = norm(d);
        let gap = dist - r;
        let overlap = self.rgap - gap;
        if overlap < 0.0 || dist == 0.0 {
            self.fn_ = 0.0;
            self.fs = 0.0;
            return (SlotForce::default(), 0.0);
        }
        let n = [d[0] / dist, d[1] / dist];
        let t = tangent(n);
        let xc = axpy(x, -(r + 0.5 * gap), n);
        let vrel = sub(point_velocity(v, w, x, xc), wall.velocity);
        let ddn = dot(vrel, n) * dt;
        let dds = dot(vrel, t) * dt;
        let c = if self.fn_ == 0.0 && ddn < 0.0 {
            (overlap / -ddn).min(1.0)
        } else {
            1.0
        };
        self.fn_ = self.kn * overlap;
        let trial = self.fs - c * self.ks * dds;
        let (fs, diss) = coulomb(trial, self.fs, self.fric * self.fn_, self.ks);
        self.fs = fs;
        let f = [self.fn_ * n[0] + fs * t[0], self.fn_ * n[1] + fs * t[1]];
        (
            SlotForce {
                f,
                t1: 0.0,
                t2: cross(sub(xc, x), f),
            },
            diss,
        )
    }
}
