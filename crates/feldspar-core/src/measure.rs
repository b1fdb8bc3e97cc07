//! Measurements on the assembly: average stress.

use crate::engine::Engine;
use crate::math::*;

impl Engine {
    /// Average stress of the particles over an area `area` (m^2, t = 1), tension positive:
    /// sigma_ij = (1/A) sum_p sum_c (x_c - x_p)_i F_c,j (Potyondy & Cundall's measurement
    /// stress, the sum running over every contact force acting on a particle, wall contacts
    /// included). For a ball-ball contact the two ends add up to -(x_2 - x_1) (x) F_2.
    /// Summed sequentially in slot order.
    pub fn average_stress(&self, area: f64) -> [[f64; 2]; 2] {
        let p = &self.particles;
        let slots = self.slots();
        let mut s = [[0.0; 2]; 2];
        let mut add = |l: [f64; 2], f: [f64; 2]| {
            for a in 0..2 {
                for b in 0..2 {
                    s[a][b] += l[a] * f[b];
                }
            }
        };
        let mut k = 0;
        let ball_ball = self.contact_count() - self.wall_contacts.len();
        let ends = self.slot_ends().take(ball_ball);
        for (i, j) in ends {
            let f = slots[k].f();
            k += 1;
            if f == [0.0; 2] {
                continue;
            }
            let d = sub(p.x[j as usize], p.x[i as usize]);
            add([-d[0], -d[1]], f);
        }
        for c in &self.wall_contacts {
            let f = slots[k].f();
            k += 1;
            if f == [0.0; 2] {
                continue;
            }
            let i = c.p as usize;
            let q = self.walls[c.wall as usize].closest_point(p.x[i]);
            let gap = norm(sub(p.x[i], q)) - p.r[i];
            let n = sub(p.x[i], q);
            let nn = norm(n);
            let l = [
                -(p.r[i] + 0.5 * gap) * n[0] / nn,
                -(p.r[i] + 0.5 * gap) * n[1] / nn,
            ];
            add(l, f);
        }
        for row in &mut s {
            for v in row.iter_mut() {
                *v /= area;
            }
        }
        // symmetrise (the moment balance makes it symmetric at equilibrium)
        let m = 0.5 * (s[0][1] + s[1][0]);
        s[0][1] = m;
        s[1][0] = m;
        s
    }

    /// Mean pressure -(sigma_xx + sigma_yy)/2 of [`Engine::average_stress`] (compression positive).
    pub fn mean_pressure(&self, area: f64) -> f64 {
        let s = self.average_stress(area);
        -0.5 * (s[0][0] + s[1][1])
    }
}

/// Memory held by the engine's per-particle and per-contact arrays.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct MemoryUse {
    /// Bytes per particle (state, mirror, incidence offsets).
    pub bytes_per_particle: usize,
    /// Bytes per parallel-bonded contact (properties, state, force slot, two incidence entries).
    pub bytes_per_bond: usize,
    /// Bytes per smooth joint.
    pub bytes_per_joint: usize,
    /// Bytes per linear contact or candidate.
    pub bytes_per_linear: usize,
    /// Total bytes of these arrays for the current model.
    pub total: usize,
}

impl Engine {
    /// Sizes of the flat arrays (the capacity actually held may be larger).
    pub fn memory_use(&self) -> MemoryUse {
        use crate::contact::*;
        use std::mem::size_of;
        let slot = size_of::<Slot>() + 2 * size_of::<u32>();
        // x, v, w, r, mass, inertia, material, fixity, force, torque, x_ref, kin, inc_start,
        // and the reference positions of the sleeping linear candidates when some sleep
        let near_ref = if self.sleeping_linear() > 0 { 16 } else { 0 };
        let per_particle = 16 + 16 + 8 + 8 + 8 + 8 + 2 + 1 + 16 + 8 + 16 + 48 + 4 + near_ref;
        // bonds and joints also hold a break-energy scratch entry (written only on failure)
        let scratch = size_of::<f64>();
        let per_bond = size_of::<BondProps>() + size_of::<BondState>() + slot + scratch;
        let per_joint = size_of::<JointProps>() + size_of::<JointState>() + slot + scratch;
        let per_linear = size_of::<LinearContact>() + slot;
        let per_wall = size_of::<WallContact>() + slot - size_of::<u32>();
        MemoryUse {
            bytes_per_particle: per_particle,
            bytes_per_bond: per_bond,
            bytes_per_joint: per_joint,
            bytes_per_linear: per_linear,
            total: per_particle * self.particles.len()
                + per_bond * self.bonds.len()
                + per_joint * self.joints.len()
                + per_linear * self.linear.len()
                + per_wall * self.wall_contacts.len(),
        }
    }
}
