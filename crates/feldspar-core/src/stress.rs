//! Per-particle measurements from the contact forces of the last force pass, summed over the
//! engine's own slot order (bonds, joints, linear contacts, wall contacts), so that callers do
//! not re-derive the layout of the slots.

use crate::contact::store::ContactStore;
use crate::engine::{for_each_store, Engine};

impl Engine {
    /// (end 1, end 2) of every slot in slot order ([`Engine::slots`]): bonds, joints, linear
    /// contacts (sleepers first, [`Engine::linear`]), wall contacts; end 1 of a wall contact is
    /// `u32::MAX`, end 2 its particle.
    pub fn slot_ends(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        let mut ends = Vec::with_capacity(self.contact_count());
        for_each_store!(self, |store, _first| {
            ends.extend((0..store.len()).map(|k| store.ends(k)));
        });
        ends.into_iter()
    }

    /// Average stress of each particle, [sigma_xx, sigma_yy, sigma_xy] in Pa, tension
    /// positive: sigma_p = (1/(pi R^2)) sum over the particle's contacts of (x_c - x_p) (x) F_c,
    /// with the contact point halfway across the gap (the particle-scale version of Potyondy
    /// and Cundall's measurement stress; t = 1 m), symmetrised. Zero for every particle before
    /// the first force pass.
    pub fn particle_stresses(&self) -> Vec<[f64; 3]> {
        let p = &self.particles;
        let n = p.len();
        let slots = self.slots();
        if slots.len() != self.contact_count() {
            return vec![[0.0; 3]; n];
        }
        let mut s = vec![[0.0f64; 4]; n];
        let mut add = |k: usize, l: [f64; 2], f: [f64; 2]| {
            s[k][0] += l[0] * f[0];
            s[k][1] += l[0] * f[1];
            s[k][2] += l[1] * f[0];
            s[k][3] += l[1] * f[1];
        };
        let balls = self.bonds.len() + self.joints.len() + self.linear.len();
        for (slot, (i, j)) in slots[..balls].iter().zip(self.slot_ends()) {
            let f = slot.f();
            if f == [0.0; 2] {
                continue;
            }
            let (i, j) = (i as usize, j as usize);
            let d = [p.x[j][0] - p.x[i][0], p.x[j][1] - p.x[i][1]];
            let dist = (d[0] * d[0] + d[1] * d[1]).sqrt();
            if dist == 0.0 {
                continue;
            }
            let nrm = [d[0] / dist, d[1] / dist];
            let half_gap = 0.5 * (dist - p.r[i] - p.r[j]);
            let li = (p.r[i] + half_gap).max(0.0);
            let lj = (p.r[j] + half_gap).max(0.0);
            // f acts on end j, -f on end i
            add(i, [li * nrm[0], li * nrm[1]], [-f[0], -f[1]]);
            add(j, [-lj * nrm[0], -lj * nrm[1]], f);
        }
        for (slot, c) in slots[balls..].iter().zip(&self.wall_contacts) {
            let f = slot.f();
            if f == [0.0; 2] {
                continue;
            }
            let i = c.p as usize;
            let q = self.walls[c.wall as usize].closest_point(p.x[i]);
            let d = [p.x[i][0] - q[0], p.x[i][1] - q[1]];
            let dist = (d[0] * d[0] + d[1] * d[1]).sqrt();
            if dist == 0.0 {
                continue;
            }
            let l = (p.r[i] + 0.5 * (dist - p.r[i])).max(0.0);
            add(i, [-l * d[0] / dist, -l * d[1] / dist], f);
        }
        s.iter()
            .zip(&p.r)
            .map(|(t, r)| {
                let a = std::f64::consts::PI * r * r;
                [t[0] / a, t[3] / a, 0.5 * (t[1] + t[2]) / a]
            })
            .collect()
    }

    /// Sum of the magnitudes of the contact forces on each particle (N), over every slot.
    pub fn contact_force_sums(&self) -> Vec<f64> {
        let mut sum = vec![0.0f64; self.particles.len()];
        for (s, (a, b)) in self.slots().iter().zip(self.slot_ends()) {
            let f = s.f();
            let m = (f[0] * f[0] + f[1] * f[1]).sqrt();
            if a != u32::MAX {
                sum[a as usize] += m;
            }
            sum[b as usize] += m;
        }
        sum
    }
}

#[cfg(test)]
mod tests {
    use crate::{Engine, LinearMaterial, Settings, Wall};

    /// Two disks pressed together between two walls: each disk's stress is the compression
    /// of its contacts, the same on both (symmetry), and the sums count every force.
    #[test]
    fn a_pressed_pair_has_symmetric_compressive_stresses() {
        let mut e = Engine::new(Settings {
            skin: 1e-4,
            ..Settings::default()
        });
        let m = e.add_material(LinearMaterial {
            emod: 1e8,
            kratio: 1.0,
            fric: 0.5,
            density: 2600.0,
        });
        let r = 1e-3;
        e.add_particle([0.0, 0.9 * r], r, m);
        e.add_particle([0.0, 2.7 * r], r, m);
        e.add_wall(Wall::new([-1.0, 0.0], [1.0, 0.0], 1e8));
        e.add_wall(Wall::new([1.0, 3.6 * r], [-1.0, 3.6 * r], 1e8));
        assert!(e.particle_stresses().iter().all(|s| *s == [0.0; 3]));
        e.prepare().unwrap();
        let s = e.particle_stresses();
        // compression along y, nothing along x or in shear
        for t in &s {
            assert!(t[1] < 0.0, "{s:?}");
            assert!(
                t[0].abs() < 1e-9 * t[1].abs() && t[2].abs() < 1e-9 * t[1].abs(),
                "{s:?}"
            );
        }
        assert!((s[0][1] - s[1][1]).abs() <= 1e-12 * s[0][1].abs(), "{s:?}");
        let f = e.contact_force_sums();
        let total: f64 = e.slots().iter().map(|s| s.f()[1].abs()).sum();
        // each ball-ball force is counted on both disks, a wall force on its disk only
        let ball = e.slots()[0].f()[1].abs();
        assert!(
            (f[0] + f[1] - (total + ball)).abs() <= 1e-12 * total,
            "{f:?}"
        );
        assert_eq!(e.slot_ends().count(), e.slots().len());
    }
}
