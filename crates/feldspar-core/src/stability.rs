//! The critical time step from the largest natural frequency of the assembly.
//!
//! The engine integrates M q'' = F(q) with leapfrog (velocity Verlet). On a linear, undamped
//! system F = -K q that scheme is stable exactly when dt < 2 / omega_max, with omega_max^2 the
//! largest eigenvalue of M^-1 K (standard central-difference analysis, e.g. Hughes, *The Finite
//! Element Method*, section 9.1). PFC's estimate min_i sqrt(m_i / sum_c k_c)
//! (docs/reference/contact-models.md, numerics; [`crate::Engine::critical_timestep`]) only
//! bounds that limit from one particle's
//! springs; on a dense bonded packing the true limit lies well above it, and every step spent
//! below the limit is a step the test did not need.
//!
//! **Local damping.** F_d = -alpha |F| sign(v) is evaluated with the half-step velocity
//! v_{n-1/2}. In the highest mode, which alternates sign every step, v_{n-1/2} and F_n have
//! opposite signs, so F_d has the sign of F and the mode sees the force (1 + alpha) F: an
//! effective stiffness (1 + alpha) K. The stable step with local damping is therefore
//! dt_crit = 2 / sqrt((1 + alpha) lambda_max). The test `blow_up_threshold` checks both limits
//! on a bonded assembly, with and without damping.
//!
//! With the sign taken from the undamped prediction v* = v_{n-1/2} + F_n dt / m of v_{n+1/2}
//! ([`crate::DampingVelocity::Predicted`]) the highest mode no longer sees that factor: in the
//! alternating mode v* = v_{n-1/2} (1 - lambda dt^2 / 2), which has the sign of F once
//! lambda dt^2 > 2, so there F_d opposes the restoring force, and below it the stiffened mode
//! is still stable (1.7 lambda dt^2 < 3.4 < 4). The step is then the undamped limit
//! 2 / sqrt(lambda_max), 1.30x longer at alpha = 0.7 (`predicted_damping_keeps_the_undamped_limit`;
//! the same bonded assembly stays bounded up to 1.7x that limit with alpha = 0.7 and blows up
//! at 2x, about 1 / sqrt(1 - alpha) = 1.83x, but the engine does not go past 2 / omega_max,
//! where the undamped scheme itself would be unstable).
//!
//! **The linearised stiffness.** Every contact contributes springs of stiffness k on a scalar
//! relative displacement s (energy k s^2 / 2): for a unit direction e (the contact normal n, the
//! joint normal n_j for a smooth joint, and their tangents),
//! s = (u_2 - u_1) . e - (theta_2 d_2 + theta_1 d_1) (t . e), with t = (-n_y, n_x) the centre-line
//! tangent and d_1, d_2 the distances from the centres to the contact point (a rotation theta of
//! a disk moves its contact point by theta d t); the bond's bending spring k_bar_n I acts on
//! theta_2 - theta_1. Normal and shear springs are k_n + k_bar_n A and k_s + k_bar_s A for a
//! parallel bond (k_n, k_s alone once the bond is broken), k_n A and k_s A for a smooth joint,
//! k_n and k_s for a linear or a wall contact (a smooth joint with
//! [`crate::contact::sjoint::JointKinematics::Centres`] has no lever arms: d_1 = d_2 = 0).
//! Like PFC's estimate, every contact in the lists counts, touching or not: adding stiffness
//! only raises eigenvalues, so the step stays stable until the next neighbour search whichever
//! of those contacts close.
//!
//! **The eigenvalue.** Lanczos iteration on A = M^-1/2 K M^-1/2 (fixed degrees of freedom
//! removed) from a fixed pseudo-random start, with no reorthogonalisation; the largest
//! eigenvalue of the tridiagonal matrix is found by Sturm-sequence bisection. Ritz values
//! approach lambda_max from below, so the iteration runs until the estimate changes by less than
//! [`LANCZOS_TOLERANCE`] over [`LANCZOS_WINDOW`] iterations, and the result is raised by
//! [`LANCZOS_MARGIN`]. All sums are serial, in index order: the result does not depend on the
//! number of threads.

use crate::contact::store::{ContactStore, Layout};
use crate::engine::{for_each_store, DampingVelocity, Engine};
use crate::math::*;
use crate::particles::{FIX_ROTATION, FIX_TRANSLATION};

/// Most Lanczos iterations.
pub const LANCZOS_MAX_ITERATIONS: usize = 300;
/// The iteration stops when the largest Ritz value changed by less than this fraction over the
/// last [`LANCZOS_WINDOW`] iterations.
pub const LANCZOS_TOLERANCE: f64 = 1e-3;
/// Iterations over which [`LANCZOS_TOLERANCE`] is checked.
pub const LANCZOS_WINDOW: usize = 10;
/// The converged Ritz value is multiplied by this, since Ritz values lie below lambda_max.
pub const LANCZOS_MARGIN: f64 = 1.01;

/// Per-particle degrees of freedom (x, y, rotation).
type Dof = [f64; 3];

impl Engine {
    /// Largest eigenvalue lambda_max = omega_max^2 (1/s^2) of M^-1 K for the linearised contact
    /// stiffness described in the module docs, by Lanczos iteration (upper estimate: the Ritz
    /// value times [`LANCZOS_MARGIN`]). 0 when nothing is free to move or nothing is stiff.
    pub fn max_frequency_squared(&self) -> f64 {
        let p = &self.particles;
        let n = p.len();
        // M^-1/2 per degree of freedom; 0 removes a fixed one
        let scale: Vec<Dof> = (0..n)
            .map(|i| {
                let t = if p.fixity[i] & FIX_TRANSLATION == 0 && p.mass[i] > 0.0 {
                    1.0 / p.mass[i].sqrt()
                } else {
                    0.0
                };
                let r = if p.fixity[i] & FIX_ROTATION == 0 && p.inertia[i] > 0.0 {
                    1.0 / p.inertia[i].sqrt()
                } else {
                    0.0
                };
                [t, t, r]
            })
            .collect();
        // fixed pseudo-random start (splitmix64 of the index)
        let mut q: Vec<Dof> = (0..n)
            .map(|i| {
                let mut d = [0.0; 3];
                for (c, v) in d.iter_mut().enumerate() {
                    *v = if scale[i][c] > 0.0 {
                        unit_hash((3 * i + c) as u64)
                    } else {
                        0.0
                    };
                }
                d
            })
            .collect();
        let norm0 = norm_dofs(&q);
        if norm0 == 0.0 {
            return 0.0;
        }
        scale_dofs(&mut q, 1.0 / norm0);
        let mut q_prev = vec![[0.0; 3]; n];
        let mut w = vec![[0.0; 3]; n];
        let mut u = vec![[0.0; 3]; n];
        let (mut alpha, mut beta) = (Vec::new(), Vec::new());
        let mut history: Vec<f64> = Vec::new();
        let mut b_prev = 0.0;
        for _ in 0..LANCZOS_MAX_ITERATIONS {
            // w = A q = M^-1/2 K M^-1/2 q
            for i in 0..n {
                for c in 0..3 {
                    u[i][c] = q[i][c] * scale[i][c];
                }
            }
            self.apply_stiffness(&u, &mut w);
            for i in 0..n {
                for c in 0..3 {
                    w[i][c] = w[i][c] * scale[i][c] - b_prev * q_prev[i][c];
                }
            }
            let a = dot_dofs(&w, &q);
            for i in 0..n {
                for c in 0..3 {
                    w[i][c] -= a * q[i][c];
                }
            }
            let b = norm_dofs(&w);
            alpha.push(a);
            let top = largest_tridiagonal_eigenvalue(&alpha, &beta);
            history.push(top);
            let k = history.len();
            if k > LANCZOS_WINDOW {
                let old = history[k - 1 - LANCZOS_WINDOW];
                if (top - old).abs() <= LANCZOS_TOLERANCE * top {
                    break;
                }
            }
            if b.is_nan() || b <= 1e-12 * top.abs().max(a.abs()) {
                break; // an invariant subspace: the Ritz values are exact
            }
            beta.push(b);
            std::mem::swap(&mut q_prev, &mut q);
            for i in 0..n {
                for c in 0..3 {
                    q[i][c] = w[i][c] / b;
                }
            }
            b_prev = b;
        }
        history.last().copied().unwrap_or(0.0).max(0.0) * LANCZOS_MARGIN
    }

    /// The stable leapfrog step 2 / sqrt((1 + alpha) lambda_max) (s), with alpha the local
    /// damping and lambda_max from [`Engine::max_frequency_squared`], or the undamped
    /// 2 / sqrt(lambda_max) when the damping takes the predicted velocity's sign
    /// ([`crate::DampingVelocity`]); `None` when nothing is stiff or free.
    pub fn stable_timestep(&self) -> Option<f64> {
        let lambda = self.max_frequency_squared();
        let stiffening = match self.settings.damping_velocity {
            DampingVelocity::HalfStep => 1.0 + self.settings.damping,
            DampingVelocity::Predicted => 1.0,
        };
        let dt = 2.0 / (stiffening * lambda).sqrt();
        (dt.is_finite() && dt > 0.0).then_some(dt)
    }

    /// out = K u for the linearised contact stiffness (module docs); `u` and `out` hold
    /// (x, y, rotation) per particle.
    fn apply_stiffness(&self, u: &[Dof], out: &mut [Dof]) {
        out.fill([0.0; 3]);
        let p = &self.particles;
        let centre_line = |i: u32, j: u32| {
            let d = sub(p.x[j as usize], p.x[i as usize]);
            let dist = norm(d);
            let n = if dist > 0.0 {
                [d[0] / dist, d[1] / dist]
            } else {
                [1.0, 0.0]
            };
            let (r1, r2) = (p.r[i as usize], p.r[j as usize]);
            let half_gap = 0.5 * (dist - r1 - r2);
            (n, r1 + half_gap, r2 + half_gap)
        };
        for_each_store!(self, |store, _first| {
            store.for_each_springs(|s| {
                let (ends, e) = match s.layout {
                    Layout::Wall { wall } => {
                        let x = p.x[s.j as usize];
                        let d = sub(x, self.walls[wall as usize].closest_point(x));
                        let dist = norm(d);
                        if dist == 0.0 {
                            return;
                        }
                        let n = [d[0] / dist, d[1] / dist];
                        let r = p.r[s.j as usize];
                        let ends = Ends {
                            i: None,
                            j: s.j as usize,
                            t: [-n[1], n[0]],
                            d1: 0.0,
                            d2: r + 0.5 * (dist - r),
                        };
                        (ends, n)
                    }
                    Layout::CentreLine { i } => {
                        let (n, d1, d2) = centre_line(i, s.j);
                        (Ends::pair(i, s.j, n, d1, d2), n)
                    }
                    Layout::Fixed {
                        i,
                        normal,
                        lever_arms,
                    } => {
                        let (n, d1, d2) = centre_line(i, s.j);
                        let (d1, d2) = if lever_arms { (d1, d2) } else { (0.0, 0.0) };
                        (Ends::pair(i, s.j, n, d1, d2), normal)
                    }
                };
                ends.add(u, out, e, s.kn, s.ks, s.kb);
            });
        });
    }
}

/// The two ends of a contact for [`Engine::apply_stiffness`]: end 1 (`None` for a wall), end 2,
/// the centre-line tangent and the lever arms to the contact point.
struct Ends {
    i: Option<usize>,
    j: usize,
    t: [f64; 2],
    d1: f64,
    d2: f64,
}

impl Ends {
    fn pair(i: u32, j: u32, n: [f64; 2], d1: f64, d2: f64) -> Ends {
        Ends {
            i: Some(i as usize),
            j: j as usize,
            t: [-n[1], n[0]],
            d1,
            d2,
        }
    }

    /// Add the normal spring `kn` along `e`, the shear spring `ks` along e's tangent and the
    /// bending spring `kb` on the relative rotation.
    #[inline(always)]
    fn add(&self, u: &[Dof], out: &mut [Dof], e: [f64; 2], kn: f64, ks: f64, kb: f64) {
        self.spring(u, out, e, kn);
        self.spring(u, out, [-e[1], e[0]], ks);
        if kb != 0.0 {
            let s = u[self.j][2] - self.i.map_or(0.0, |i| u[i][2]);
            out[self.j][2] += kb * s;
            if let Some(i) = self.i {
                out[i][2] -= kb * s;
            }
        }
    }

    /// out += k s grad(s) for s = (u_2 - u_1) . e - (theta_2 d_2 + theta_1 d_1) (t . e).
    #[inline(always)]
    fn spring(&self, u: &[Dof], out: &mut [Dof], e: [f64; 2], k: f64) {
        if k == 0.0 {
            return;
        }
        let te = dot(self.t, e);
        let (uj, ui) = (u[self.j], self.i.map_or([0.0; 3], |i| u[i]));
        let s = (uj[0] - ui[0]) * e[0] + (uj[1] - ui[1]) * e[1]
            - (uj[2] * self.d2 + ui[2] * self.d1) * te;
        let f = k * s;
        let oj = &mut out[self.j];
        oj[0] += f * e[0];
        oj[1] += f * e[1];
        oj[2] -= f * self.d2 * te;
        if let Some(i) = self.i {
            let oi = &mut out[i];
            oi[0] -= f * e[0];
            oi[1] -= f * e[1];
            oi[2] -= f * self.d1 * te;
        }
    }
}

fn dot_dofs(a: &[Dof], b: &[Dof]) -> f64 {
    let mut s = 0.0;
    for (x, y) in a.iter().zip(b) {
        s += x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
    }
    s
}

fn norm_dofs(a: &[Dof]) -> f64 {
    dot_dofs(a, a).sqrt()
}

fn scale_dofs(a: &mut [Dof], s: f64) {
    for x in a {
        for v in x {
            *v *= s;
        }
    }
}

/// A number in [-1, 1) from the splitmix64 hash of `k`.
fn unit_hash(k: u64) -> f64 {
    let mut z = k.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

/// Largest eigenvalue of the symmetric tridiagonal matrix with diagonal `a` and off-diagonal `b`
/// (`b.len() >= a.len() - 1`; extra entries are ignored), by Sturm-sequence bisection between
/// the Gershgorin bounds.
pub fn largest_tridiagonal_eigenvalue(a: &[f64], b: &[f64]) -> f64 {
    let m = a.len();
    if m == 0 {
        return 0.0;
    }
    let off = |k: usize| if k < m - 1 { b[k].abs() } else { 0.0 };
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for (k, &ak) in a.iter().enumerate() {
        let r = off(k) + if k > 0 { off(k - 1) } else { 0.0 };
        lo = lo.min(ak - r);
        hi = hi.max(ak + r);
    }
    // number of eigenvalues below x (Sturm count of the LDL^T pivots)
    let below = |x: f64| {
        let mut count = 0;
        let mut d = 1.0;
        for k in 0..m {
            let b2 = if k > 0 { b[k - 1] * b[k - 1] } else { 0.0 };
            d = a[k] - x - if k > 0 { b2 / d } else { 0.0 };
            if d == 0.0 {
                d = f64::MIN_POSITIVE;
            }
            if d < 0.0 {
                count += 1;
            }
        }
        count
    };
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if below(mid) >= m {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tridiagonal_eigenvalue_matches_closed_form() {
        // the free-free chain of 6 unit springs and masses: 4 sin^2(j pi / 12), j = 0..5
        let m = 6;
        let mut a = vec![2.0; m];
        a[0] = 1.0;
        a[m - 1] = 1.0;
        let b = vec![-1.0; m - 1];
        let exact = 4.0 * (5.0 * std::f64::consts::PI / 12.0).sin().powi(2);
        assert!((largest_tridiagonal_eigenvalue(&a, &b) - exact).abs() < 1e-12 * exact);
        assert_eq!(largest_tridiagonal_eigenvalue(&[3.0], &[]), 3.0);
    }
}
