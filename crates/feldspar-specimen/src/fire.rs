//! FIRE, the Fast Inertial Relaxation Engine (Bitzek, Koskinen, Gähler, Moseler & Gumbsch,
//! Phys. Rev. Lett. 97, 170201, 2006), as the relaxation of the packing stages of genesis.
//!
//! The packing only has to reach a static state (its dynamics are not part of the model), so
//! instead of PFC's local damping it can be relaxed by a minimiser. FIRE runs the undamped
//! equations of motion and, after every step, with the power P = sum_i F_i . v_i and the norms
//! |F| = sqrt(sum_i |F_i|^2), |v| = sqrt(sum_i |v_i|^2) over all disks:
//!
//! - if P > 0 (moving downhill): v_i <- (1 - a) v_i + a |v| F_i / |F|, and after more than
//!   N_min = 5 such steps in a row a <- a f_a (f_a = 0.99);
//! - otherwise: every velocity and spin is set to zero and a <- a_0 = 0.1.
//!
//! The paper's time-step adaptation is left out: the time step stays the engine's stable one,
//! which the stiff contacts of a dense packing already set (a longer one is unstable there).
//! The packing's contacts and walls are frictionless, so no moment acts and the spins are only
//! reset with the velocities.
//!
//! Measured with `examples/pack.rs` (a 40 mm x 80 mm vessel, seed 1): the whole packing stage
//! took 22,850 steps with local damping 0.5 and 11,550 with FIRE at 14,204 disks, and 19,850
//! (83.4 s) against 9,750 (40.2 s) at 56,722 disks. The steps of local damping grow with the
//! number of disks (at 255,389 disks one equilibration after the pressure servo alone took
//! 16,450 steps, 32,200 in all), FIRE's hardly do (about 16,200 at 1,021,413 disks, most of them in
//! the pressure servo), because resetting the velocities takes out the slow collective
//! oscillations that local damping removes only gradually.
//!
//! The sums are reduced chunk by chunk in index order, so the result does not depend on the
//! number of threads.

use feldspar_core::reduce::CHUNK;
use feldspar_core::{Engine, EngineError};
use rayon::prelude::*;

/// FIRE's state between steps: the mixing parameter and the count of downhill steps.
#[derive(Clone, Debug)]
pub struct Fire {
    /// Mixing parameter a.
    mix: f64,
    /// Steps in a row with P > 0.
    downhill: u32,
    /// Per-chunk (P, |F|^2, |v|^2), reused between steps.
    sums: Vec<[f64; 3]>,
}

impl Default for Fire {
    fn default() -> Self {
        Fire::new()
    }
}

impl Fire {
    /// Downhill steps before the mixing parameter starts to decay (N_min).
    pub const N_MIN: u32 = 5;
    /// Initial mixing parameter a_0.
    pub const MIX_START: f64 = 0.1;
    /// Decay factor of the mixing parameter f_a.
    pub const MIX_DECAY: f64 = 0.99;

    /// A fresh state: a = a_0, no downhill steps yet.
    pub fn new() -> Fire {
        Fire {
            mix: Self::MIX_START,
            downhill: 0,
            sums: Vec::new(),
        }
    }

    /// One FIRE step: an undamped engine step (the engine's local damping is switched off for
    /// it), then the velocity mixing or reset above. Returns the power P of the step.
    pub fn step(&mut self, e: &mut Engine) -> Result<f64, EngineError> {
        e.step_undamped()?;
        let p = e.motion_mut();
        p.force
            .par_chunks(CHUNK)
            .zip(p.v.par_chunks(CHUNK))
            .map(|(fs, vs)| {
                let mut s = [0.0; 3];
                for (f, v) in fs.iter().zip(vs) {
                    s[0] += f[0] * v[0] + f[1] * v[1];
                    s[1] += f[0] * f[0] + f[1] * f[1];
                    s[2] += v[0] * v[0] + v[1] * v[1];
                }
                s
            })
            .collect_into_vec(&mut self.sums);
        let [power, ff, vv] = self
            .sums
            .iter()
            .fold([0.0; 3], |a, s| [a[0] + s[0], a[1] + s[1], a[2] + s[2]]);
        if power > 0.0 {
            let a = self.mix;
            let pull = if ff > 0.0 { a * (vv / ff).sqrt() } else { 0.0 };
            p.v.par_chunks_mut(CHUNK)
                .zip(p.force.par_chunks(CHUNK))
                .for_each(|(vs, fs)| {
                    for (v, f) in vs.iter_mut().zip(fs) {
                        v[0] = (1.0 - a) * v[0] + pull * f[0];
                        v[1] = (1.0 - a) * v[1] + pull * f[1];
                    }
                });
            self.downhill += 1;
            if self.downhill > Self::N_MIN {
                self.mix *= Self::MIX_DECAY;
            }
        } else {
            p.v.par_iter_mut().for_each(|v| *v = [0.0; 2]);
            p.w.par_iter_mut().for_each(|w| *w = 0.0);
            self.downhill = 0;
            self.mix = Self::MIX_START;
        }
        Ok(power)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use feldspar_core::{LinearMaterial, Settings, Wall};

    /// A disk pressed into the floor by gravity-free overlap: FIRE must bring it to rest at the
    /// contact's zero-force position (a minimum of the energy) and stop there.
    #[test]
    fn an_overlapping_disk_comes_to_rest_on_the_floor() {
        let mut e = Engine::new(Settings {
            damping: 0.7,
            skin: 1e-4,
            track_energy: false,
            ..Settings::default()
        });
        let m = e.add_material(LinearMaterial {
            emod: 1e8,
            kratio: 1.5,
            fric: 0.0,
            density: 2650.0,
        });
        let r = 1e-3;
        e.add_particle([0.0, 0.8 * r], r, m);
        let mut w = Wall::new([-1.0, 0.0], [1.0, 0.0], 1e8);
        w.fric = 0.0;
        e.add_wall(w);
        e.prepare().unwrap();
        let mut f = Fire::new();
        let mut resets = 0;
        for _ in 0..400 {
            if f.step(&mut e).unwrap() <= 0.0 {
                resets += 1;
            }
        }
        // the disk leaves the floor: no overlap, no force, no motion
        let y = e.particles().x[0][1];
        assert!(y >= r * (1.0 - 1e-9), "still overlapping: y = {y}");
        assert!(y < 1.5 * r, "shot off: y = {y}");
        assert!(resets >= 1, "the uphill step must reset the velocity");
        assert_eq!(e.particles().force[0], [0.0, 0.0]);
        // the local damping setting is left as it was
        assert_eq!(e.settings().damping, 0.7);
    }

    /// On a packing, the same seed and any number of threads give the same state.
    #[test]
    fn fire_is_independent_of_the_thread_count() {
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let pp = crate::genesis::PackingParams {
                    eliminate_floaters: false,
                    ..crate::genesis::PackingParams::new(0.008, 0.008, 2e-4)
                };
                let (e, _) = crate::genesis::pack_rectangle(&pp).unwrap();
                e.state_hash()
            })
        };
        assert_eq!(run(1), run(3));
    }
}
