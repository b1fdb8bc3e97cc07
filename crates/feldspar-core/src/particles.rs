//! Particle state: disks of unit thickness, structure of arrays.

use serde::{Deserialize, Serialize};

/// Fixity bit: translation is prescribed (velocity kept as set, no force response).
pub const FIX_TRANSLATION: u8 = 1;
/// Fixity bit: rotation is prescribed.
pub const FIX_ROTATION: u8 = 2;

/// All particles, one entry per disk in each vector (structure of arrays).
///
/// Disks have unit thickness t = 1 m (PFC2D): mass m = rho pi R^2 t and moment of inertia
/// I = m R^2 / 2 about the disk axis.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Particles {
    /// Centre positions (m).
    pub x: Vec<[f64; 2]>,
    /// Velocities (m/s); with leapfrog integration they lag positions by half a step.
    pub v: Vec<[f64; 2]>,
    /// Spins, anticlockwise positive (rad/s).
    pub w: Vec<f64>,
    /// Radii (m).
    pub r: Vec<f64>,
    /// Masses (kg, per metre of thickness).
    pub mass: Vec<f64>,
    /// Moments of inertia (kg m^2).
    pub inertia: Vec<f64>,
    /// Index of each particle's linear contact material in [`crate::Engine::materials`].
    pub material: Vec<u16>,
    /// Fixity bits ([`FIX_TRANSLATION`], [`FIX_ROTATION`]).
    pub fixity: Vec<u8>,
    /// Total contact force of the last force pass (N), for diagnostics and outputs.
    pub force: Vec<[f64; 2]>,
    /// Total contact moment of the last force pass (N m).
    pub torque: Vec<f64>,
}

impl Particles {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Add a disk at rest with radius `r` (m), density `rho` (kg/m^3) and linear material index
    /// `material`; returns its index. Mass rho pi r^2 (t = 1), inertia m r^2 / 2.
    pub fn push(&mut self, x: [f64; 2], r: f64, rho: f64, material: u16) -> usize {
        let m = rho * std::f64::consts::PI * r * r;
        self.x.push(x);
        self.v.push([0.0; 2]);
        self.w.push(0.0);
        self.r.push(r);
        self.mass.push(m);
        self.inertia.push(0.5 * m * r * r);
        self.material.push(material);
        self.fixity.push(0);
        self.force.push([0.0; 2]);
        self.torque.push(0.0);
        self.len() - 1
    }

    /// Set the radius of particle `i` keeping its density (mass and inertia are updated).
    /// Bonds keep the radius product q of their ends at bonding
    /// ([`crate::contact::BondProps::q`]): change radii before installing bonds.
    pub fn set_radius(&mut self, i: usize, r: f64) {
        let rho = self.mass[i] / (std::f64::consts::PI * self.r[i] * self.r[i]);
        self.r[i] = r;
        self.mass[i] = rho * std::f64::consts::PI * r * r;
        self.inertia[i] = 0.5 * self.mass[i] * r * r;
    }

    /// Keep only the particles for which `keep[i]` is true; returns the map old index -> new index
    /// (`u32::MAX` for removed ones).
    pub fn retain(&mut self, keep: &[bool]) -> Vec<u32> {
        let mut map = vec![u32::MAX; self.len()];
        let mut n = 0usize;
        for (i, &k) in keep.iter().enumerate() {
            if k {
                map[i] = n as u32;
                n += 1;
            }
        }
        macro_rules! filt {
            ($f:ident) => {{
                let mut it = keep.iter();
                self.$f.retain(|_| *it.next().unwrap());
            }};
        }
        filt!(x);
        filt!(v);
        filt!(w);
        filt!(r);
        filt!(mass);
        filt!(inertia);
        filt!(material);
        filt!(fixity);
        filt!(force);
        filt!(torque);
        map
    }

    /// Reorder the particles: new particle k is old particle `order[k]`.
    pub fn permute(&mut self, order: &[u32]) {
        fn p<T: Copy>(v: &mut Vec<T>, order: &[u32]) {
            *v = order.iter().map(|&o| v[o as usize]).collect();
        }
        p(&mut self.x, order);
        p(&mut self.v, order);
        p(&mut self.w, order);
        p(&mut self.r, order);
        p(&mut self.mass, order);
        p(&mut self.inertia, order);
        p(&mut self.material, order);
        p(&mut self.fixity, order);
        p(&mut self.force, order);
        p(&mut self.torque, order);
    }
}
