//! Helpers shared by the physics verification tests (builders, closed-form geometry, checks).
//!
//! Every test file uses only part of this module.
#![allow(dead_code)]

use feldspar_core::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Fixity bits for a particle whose velocity and spin are prescribed (kinematic driving).
pub const FIXED: u8 = 3;

/// Settings for kinematically driven tests: no damping, a fixed time step, energy tracked.
pub fn kinematic_settings(dt: f64) -> Settings {
    Settings {
        damping: 0.0,
        fixed_dt: Some(dt),
        ..Default::default()
    }
}

/// A linear material (density 2650 kg/m^3).
pub fn material(emod: f64, kratio: f64, fric: f64) -> LinearMaterial {
    LinearMaterial {
        emod,
        kratio,
        fric,
        density: 2650.0,
    }
}

/// A parallel-bond material that never breaks.
pub fn unbreakable_bond(pb_emod: f64, pb_kratio: f64, pb_rmul: f64) -> BondMaterial {
    BondMaterial {
        pb_emod,
        pb_kratio,
        pb_ten: 1e30,
        pb_coh: 1e30,
        pb_fa: 0.0,
        pb_rmul,
        pb_mcf: 1.0,
    }
}

/// A bonded smooth-joint material that never breaks, with normal and shear stiffness per area
/// `sj_kn`, `sj_ks` (Pa/m) and friction 0.5.
pub fn unbreakable_joint(sj_kn: f64, sj_ks: f64) -> JointMaterial {
    JointMaterial {
        sj_kn,
        sj_ks,
        sj_fric: 0.5,
        sj_da: 0.0,
        sj_ten: 1e30,
        sj_coh: 1e30,
        sj_fa: 0.0,
        sj_rmul: 1.0,
        bonded: true,
        kinematics: feldspar_core::JointKinematics::ContactPoint,
    }
}

/// `|got - want| <= rel |want| + abs`, with a message naming the quantity.
#[track_caller]
pub fn assert_close(what: &str, got: f64, want: f64, rel: f64, abs: f64) {
    let err = (got - want).abs();
    assert!(
        err <= rel * want.abs() + abs,
        "{what}: got {got:.15e}, want {want:.15e} (error {err:.3e}, allowed rel {rel:.1e} + abs {abs:.1e})"
    );
}

/// Contact point of two disks, x_c = x_1 + (R_1 + g_c/2) n_c (docs/reference/contact-models.md,
/// kinematics and signs), and
/// the contact normal n_c.
pub fn contact_point(x1: [f64; 2], r1: f64, x2: [f64; 2], r2: f64) -> ([f64; 2], [f64; 2]) {
    let d = [x2[0] - x1[0], x2[1] - x1[1]];
    let dist = (d[0] * d[0] + d[1] * d[1]).sqrt();
    let n = [d[0] / dist, d[1] / dist];
    let g = dist - (r1 + r2);
    let s = r1 + 0.5 * g;
    ([x1[0] + s * n[0], x1[1] + s * n[1]], n)
}

/// 2D cross product a x b.
pub fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// Vector rotated anticlockwise by `angle`.
pub fn rotate(angle: f64, v: [f64; 2]) -> [f64; 2] {
    let (s, c) = angle.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

/// Euclidean norm.
pub fn norm(v: [f64; 2]) -> f64 {
    (v[0] * v[0] + v[1] * v[1]).sqrt()
}

/// Smallest number of equal steps of size `per_step` whose sum reaches `limit`, checking that
/// the threshold does not fall within rounding of a step boundary (a test-design guard).
#[track_caller]
pub fn steps_to_reach(limit: f64, per_step: f64) -> u64 {
    let q = limit / per_step;
    let frac = q - q.floor();
    assert!(
        frac > 1e-3 && frac < 1.0 - 1e-3,
        "test design: threshold {q} too close to a step boundary"
    );
    q.ceil() as u64
}

/// Centres of a regular triangular lattice of `nx` x `ny` equal disks of radius `r`, rows
/// horizontal (spacing 2r along a row, rows sqrt(3) r apart, odd rows shifted by r).
pub fn hex_positions(nx: usize, ny: usize, r: f64) -> Vec<[f64; 2]> {
    let h = 3f64.sqrt() * r;
    let mut x = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            let shift = if j % 2 == 1 { r } else { 0.0 };
            x.push([2.0 * r * i as f64 + shift, h * j as f64]);
        }
    }
    x
}

/// A random assembly: the sites of an `nx` x `ny` triangular lattice of spacing 2 `r`, each
/// jittered by up to `jitter` r and given a radius r (1 - `shrink` u), u uniform in [0, 1).
pub fn random_assembly(
    seed: u64,
    nx: usize,
    ny: usize,
    r: f64,
    jitter: f64,
    shrink: f64,
) -> Vec<([f64; 2], f64)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    hex_positions(nx, ny, r)
        .into_iter()
        .map(|p| {
            let q = [
                p[0] + jitter * r * (rng.gen::<f64>() - 0.5),
                p[1] + jitter * r * (rng.gen::<f64>() - 0.5),
            ];
            (q, r * (1.0 - shrink * rng.gen::<f64>()))
        })
        .collect()
}

/// Pairs (i < j) whose gap is at most `max_gap` (brute force, for small assemblies).
pub fn near_pairs(e: &Engine, max_gap: f64) -> Vec<(usize, usize)> {
    let n = e.particles().len();
    let mut out = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            if e.gap(i, j) <= max_gap {
                out.push((i, j));
            }
        }
    }
    out
}

/// Random velocities of magnitude up to `vmax` and spins up to `vmax / r`, with the mean
/// momentum and the angular momentum about the centre of mass removed.
pub fn random_velocities(e: &mut Engine, seed: u64, vmax: f64) {
    random_velocities_mapped(e, seed, vmax, &|v| v);
}

/// [`random_velocities`] with the drawn velocity vectors mapped by `rot` (the same motion seen
/// in a rotated frame).
pub fn random_velocities_mapped(
    e: &mut Engine,
    seed: u64,
    vmax: f64,
    rot: &dyn Fn([f64; 2]) -> [f64; 2],
) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let p = e.motion_mut();
    let n = p.v.len();
    for i in 0..n {
        p.v[i] = rot([
            vmax * (2.0 * rng.gen::<f64>() - 1.0),
            vmax * (2.0 * rng.gen::<f64>() - 1.0),
        ]);
        p.w[i] = vmax / p.r[i] * (2.0 * rng.gen::<f64>() - 1.0);
    }
    let mtot: f64 = p.mass.iter().sum();
    let mut c = [0.0; 2];
    let mut mv = [0.0; 2];
    for i in 0..n {
        for k in 0..2 {
            c[k] += p.mass[i] * p.x[i][k] / mtot;
            mv[k] += p.mass[i] * p.v[i][k] / mtot;
        }
    }
    for v in p.v.iter_mut() {
        *v = [v[0] - mv[0], v[1] - mv[1]];
    }
    // angular momentum L = sum m r x v + I w, removed by a rigid rotation Omega = L / J
    let mut l = 0.0;
    let mut j = 0.0;
    for i in 0..n {
        let r = [p.x[i][0] - c[0], p.x[i][1] - c[1]];
        l += p.mass[i] * cross(r, p.v[i]) + p.inertia[i] * p.w[i];
        j += p.mass[i] * (r[0] * r[0] + r[1] * r[1]) + p.inertia[i];
    }
    let om = l / j;
    for i in 0..n {
        let r = [p.x[i][0] - c[0], p.x[i][1] - c[1]];
        p.v[i][0] += om * r[1];
        p.v[i][1] -= om * r[0];
        p.w[i] -= om;
    }
}

/// A random bonded assembly big enough that every parallel loop has several chunks (2500
/// particles, ~7000 bonds, so more than one 2048-item chunk per contact list and per particle
/// pass): jittered disks of varied size, weak parallel bonds, a band of bonded smooth joints,
/// friction, random velocities, local damping and a moving top wall, so that bonds break
/// (events), contacts form and neighbour searches happen within 500 steps.
pub fn breaking_assembly() -> Engine {
    const R: f64 = 1e-3;
    let mut e = Engine::new(Settings::default());
    let m = e.add_material(material(1e9, 2.0, 0.5));
    for (x, r) in random_assembly(42, 50, 50, R, 0.1, 0.05) {
        e.add_particle(x, r, m);
    }
    let bm = BondMaterial {
        pb_emod: 1e9,
        pb_kratio: 2.0,
        pb_ten: 2e6,
        pb_coh: 4e6,
        pb_fa: 30.0,
        pb_rmul: 1.0,
        pb_mcf: 1.0,
    };
    let jm = JointMaterial {
        sj_kn: 4e11,
        sj_ks: 1.5e11,
        sj_fric: 0.5,
        sj_da: 5.0,
        sj_ten: 1e6,
        sj_coh: 2e6,
        sj_fa: 25.0,
        sj_rmul: 1.0,
        bonded: true,
        kinematics: feldspar_core::JointKinematics::ContactPoint,
    };
    let mid = 0.5 * e.particles().x.iter().map(|x| x[0]).fold(0.0, f64::max);
    for (i, j) in near_pairs(&e, 0.1 * R) {
        let (a, b) = (e.particles().x[i][0], e.particles().x[j][0]);
        if (a - mid) * (b - mid) < 0.0 {
            e.add_joint(i, j, [1.0, 0.2], &jm, 0.0);
        } else {
            e.add_bond(i, j, &bm);
        }
    }
    let top = e.particles().x.iter().map(|x| x[1]).fold(0.0, f64::max) + R;
    let mut w = Wall::new([0.2, top], [-0.1, top], 1e9);
    w.velocity = [0.0, -0.5];
    w.fric = 0.3;
    e.add_wall(w);
    e.add_wall(Wall::new([-0.1, -R], [0.2, -R], 1e9));
    random_velocities(&mut e, 5, 0.5);
    assert!(e.bonds().len() > 2 * 2048 && e.particles().len() > 2048 && !e.joints().is_empty());
    e
}
