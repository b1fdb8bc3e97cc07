//! The parallel-bond force pass, [`LANES`] bonds at a time in lane arrays.
//!
//! The scalar force law ([`bond_step_at`]) runs one bond at a time and spends most of its
//! instructions on scalar arithmetic that is the same for every bond. Here a block of [`LANES`]
//! intact bonds is gathered into arrays (one array per quantity, one entry per bond), the whole
//! law, [`BondClass::coeffs`] included, runs as straight-line loops over those arrays with
//! selects instead of branches, so that the compiler turns it into vector instructions (SSE2
//! everywhere; AVX2 when the processor has it, chosen at run time), and the results are
//! scattered back.
//!
//! Results are bit-identical to the scalar law, on any processor: every lane performs the same
//! IEEE-754 operations in the same order as [`bond_step_at`] (additions, products, divisions
//! and square roots are correctly rounded in vector registers as in scalar ones, and Rust never
//! fuses a product and a sum on its own). A block that holds a broken bond, the short block at
//! the end of a chunk and every bond that fails in this step go through the scalar law (the
//! failing bond from its state before the step), so failures and their energies are the scalar
//! law's own. `lanes_match_the_scalar_law` checks the equality bit by bit.

use crate::contact::pbond::{bond_step_at, BondClass, BondProps, BondState, BondStatus};
use crate::contact::SlotForce;
use crate::engine::{ChunkAcc, Kin};
use crate::particles::{FIX_ROTATION, FIX_TRANSLATION};
use crate::team::STEP_CHUNK;

/// Bonds per block.
pub(crate) const LANES: usize = 8;

/// One chunk of the bond store: `props`, `states` and `outs` are the same bonds, `brk` their
/// break-energy entries. Returns the chunk's accumulator: friction dissipation and broken-bond
/// energy summed in bond order, the largest overlap beyond `limit` times the smaller radius
/// (`max_val`) and whether a bond broke (`flag`).
#[allow(clippy::too_many_arguments)]
pub(crate) fn bond_chunk(
    props: &[BondProps],
    states: &mut [BondState],
    outs: &mut [SlotForce],
    brk: &mut [f64],
    kin: &[Kin],
    classes: &[BondClass],
    dt: f64,
    limit: f64,
) -> ChunkAcc {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has AVX2 (checked just above).
            return unsafe { bond_chunk_avx2(props, states, outs, brk, kin, classes, dt, limit) };
        }
    }
    bond_chunk_body(props, states, outs, brk, kin, classes, dt, limit)
}

/// [`bond_chunk_body`] compiled for AVX2 (4 lanes of f64 per instruction, no fused
/// multiply-add, so the same roundings as SSE2).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
unsafe fn bond_chunk_avx2(
    props: &[BondProps],
    states: &mut [BondState],
    outs: &mut [SlotForce],
    brk: &mut [f64],
    kin: &[Kin],
    classes: &[BondClass],
    dt: f64,
    limit: f64,
) -> ChunkAcc {
    bond_chunk_body(props, states, outs, brk, kin, classes, dt, limit)
}

/// The scalar law on bond `q` of the chunk, with the force pass's bookkeeping.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn scalar_bond(
    q: usize,
    props: &[BondProps],
    states: &mut [BondState],
    outs: &mut [SlotForce],
    brk: &mut [f64],
    kin: &[Kin],
    classes: &[BondClass],
    dt: f64,
    limit: f64,
    r: &mut ChunkAcc,
) {
    let pr = &props[q];
    let k = crate::engine::kin_pair(kin, pr.i, pr.j);
    let g = k.geometry();
    let c = classes[pr.class as usize].coeffs(pr.rgap, k.r1, k.r2);
    let st = &mut states[q];
    let (slot, loss) = bond_step_at(&c, st, &k, &g, dt);
    outs[q] = slot;
    r.dissipated += loss.friction;
    r.broken += loss.broken;
    if st.just_broke {
        brk[q] = loss.broken;
        r.flag = true;
    }
    // health: overlap beyond the limit (no extra square root)
    r.max_val = r.max_val.max(loss.overlap - limit * k.r1.min(k.r2));
}

/// Inputs of a block, one entry per lane.
#[derive(Default)]
struct BlockIn {
    x1: [[f64; LANES]; 2],
    x2: [[f64; LANES]; 2],
    v1: [[f64; LANES]; 2],
    v2: [[f64; LANES]; 2],
    w1: [f64; LANES],
    w2: [f64; LANES],
    r1: [f64; LANES],
    r2: [f64; LANES],
    rgap: [f64; LANES],
    // class constants
    emod: [f64; LANES],
    ks_per_kn: [f64; LANES],
    fric: [f64; LANES],
    pb_emod: [f64; LANES],
    pb_rmul: [f64; LANES],
    inv_rmul: [f64; LANES],
    kbs_per_kbn: [f64; LANES],
    pb_ten: [f64; LANES],
    pb_coh: [f64; LANES],
    tan_fa: [f64; LANES],
    pb_mcf: [f64; LANES],
    // state before the step
    lin_fn: [f64; LANES],
    lin_fs: [f64; LANES],
    pb_fn: [f64; LANES],
    pb_fs: [f64; LANES],
    pb_m: [f64; LANES],
}

/// Results of a block, one entry per lane.
#[derive(Default)]
struct BlockOut {
    lin_fn: [f64; LANES],
    lin_fs: [f64; LANES],
    pb_fn: [f64; LANES],
    pb_fs: [f64; LANES],
    pb_m: [f64; LANES],
    f: [[f64; LANES]; 2],
    t1: [f64; LANES],
    t2: [f64; LANES],
    friction: [f64; LANES],
    health: [f64; LANES],
    fails: [bool; LANES],
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn bond_chunk_body(
    props: &[BondProps],
    states: &mut [BondState],
    outs: &mut [SlotForce],
    brk: &mut [f64],
    kin: &[Kin],
    classes: &[BondClass],
    dt: f64,
    limit: f64,
) -> ChunkAcc {
    let mut r = ChunkAcc {
        max_val: f64::NEG_INFINITY,
        ..Default::default()
    };
    let n = states.len();
    let mut inp = BlockIn::default();
    let mut out = BlockOut::default();
    let mut start = 0;
    while start < n {
        let m = (n - start).min(LANES);
        // ask for the next block's particles while this one computes
        for pr in &props[(start + m).min(n)..(start + m + LANES).min(n)] {
            crate::engine::prefetch(&kin[pr.i as usize]);
            crate::engine::prefetch(&kin[pr.j as usize]);
        }
        let intact = states[start..start + m]
            .iter()
            .all(|s| s.status == BondStatus::Bonded);
        if m < LANES || !intact {
            for q in start..start + m {
                scalar_bond(q, props, states, outs, brk, kin, classes, dt, limit, &mut r);
            }
            start += m;
            continue;
        }
        gather(
            &props[start..start + LANES],
            &states[start..start + LANES],
            kin,
            classes,
            &mut inp,
        );
        bond_lanes(&inp, dt, limit, &mut out);
        for l in 0..LANES {
            let q = start + l;
            if out.fails[l] {
                scalar_bond(q, props, states, outs, brk, kin, classes, dt, limit, &mut r);
                continue;
            }
            let st = &mut states[q];
            st.lin_fn = out.lin_fn[l];
            st.lin_fs = out.lin_fs[l];
            st.pb_fn = out.pb_fn[l];
            st.pb_fs = out.pb_fs[l];
            st.pb_m = out.pb_m[l];
            outs[q] = SlotForce {
                f: [out.f[0][l], out.f[1][l]],
                t1: out.t1[l],
                t2: out.t2[l],
            };
            r.dissipated += out.friction[l];
            r.broken += 0.0;
            r.max_val = r.max_val.max(out.health[l]);
        }
        start += LANES;
    }
    r
}

/// Copy a block's kinematics, class constants and states into lane arrays.
#[inline(always)]
fn gather(
    props: &[BondProps],
    states: &[BondState],
    kin: &[Kin],
    classes: &[BondClass],
    inp: &mut BlockIn,
) {
    for l in 0..LANES {
        let pr = &props[l];
        let a = &kin[pr.i as usize];
        let b = &kin[pr.j as usize];
        for d in 0..2 {
            inp.x1[d][l] = a.x[d];
            inp.x2[d][l] = b.x[d];
            inp.v1[d][l] = a.v[d];
            inp.v2[d][l] = b.v[d];
        }
        inp.w1[l] = a.w;
        inp.w2[l] = b.w;
        inp.r1[l] = a.r;
        inp.r2[l] = b.r;
        inp.rgap[l] = pr.rgap;
        let c = &classes[pr.class as usize];
        inp.emod[l] = c.emod;
        inp.ks_per_kn[l] = c.ks_per_kn;
        inp.fric[l] = c.fric;
        inp.pb_emod[l] = c.bond.pb_emod;
        inp.pb_rmul[l] = c.bond.pb_rmul;
        inp.inv_rmul[l] = c.inv_rmul;
        inp.kbs_per_kbn[l] = c.kbs_per_kbn;
        inp.pb_ten[l] = c.bond.pb_ten;
        inp.pb_coh[l] = c.bond.pb_coh;
        inp.tan_fa[l] = c.tan_fa;
        inp.pb_mcf[l] = c.bond.pb_mcf;
        let s = &states[l];
        inp.lin_fn[l] = s.lin_fn;
        inp.lin_fs[l] = s.lin_fs;
        inp.pb_fn[l] = s.pb_fn;
        inp.pb_fs[l] = s.pb_fs;
        inp.pb_m[l] = s.pb_m;
    }
}

/// Select without a branch.
#[inline(always)]
fn pick(c: bool, a: f64, b: f64) -> f64 {
    if c {
        a
    } else {
        b
    }
}

/// The parallel-bond law of [`bond_step_at`] on a block of intact bonds, lane by lane, with the
/// same operations in the same order: geometry ([`crate::contact::Pair::geometry`]),
/// coefficients ([`BondClass::coeffs`]), linear part
/// ([`crate::contact::linear::linear_part`]), bond increments and the failure test. A lane
/// whose bond fails is only flagged (`fails`); its other outputs are then meaningless.
#[inline(always)]
fn bond_lanes(inp: &BlockIn, dt: f64, limit: f64, out: &mut BlockOut) {
    for l in 0..LANES {
        let (x1x, x1y, x2x, x2y) = (inp.x1[0][l], inp.x1[1][l], inp.x2[0][l], inp.x2[1][l]);
        let (r1, r2) = (inp.r1[l], inp.r2[l]);
        // geometry
        let dx = x2x - x1x;
        let dy = x2y - x1y;
        let dist = (dx * dx + dy * dy).sqrt();
        let inv = 1.0 / dist;
        let apart = dist > 0.0;
        let nx = pick(apart, dx * inv, 1.0);
        let ny = pick(apart, dy * inv, 0.0);
        let gap = dist - (r1 + r2);
        let s = r1 + 0.5 * gap;
        let xcx = x1x + s * nx;
        let xcy = x1y + s * ny;
        let (w1, w2) = (inp.w1[l], inp.w2[l]);
        let p2x = inp.v2[0][l] - w2 * (xcy - x2y);
        let p2y = inp.v2[1][l] + w2 * (xcx - x2x);
        let p1x = inp.v1[0][l] - w1 * (xcy - x1y);
        let p1y = inp.v1[1][l] + w1 * (xcx - x1x);
        let vrx = p2x - p1x;
        let vry = p2y - p1y;
        // coefficients
        let rmin = r1.min(r2);
        let sum = r1 + r2;
        let q = 1.0 / (sum * rmin);
        let inv_sum = q * rmin;
        let kn = 2.0 * rmin * inp.emod[l] * inv_sum;
        let ks = kn * inp.ks_per_kn[l];
        let rbar = inp.pb_rmul[l] * rmin;
        let area = 2.0 * rbar;
        let kbar_n = inp.pb_emod[l] * inv_sum;
        let kbn_a = kbar_n * area;
        let inv_rbar = q * sum * inp.inv_rmul[l];
        let kbs_a = kbn_a * inp.kbs_per_kbn[l];
        let kbn_i = kbar_n * (2.0 / 3.0) * rbar * rbar * rbar;
        let inv_area = 0.5 * inv_rbar;
        let bend = 1.5 * inp.pb_mcf[l] * inv_rbar * inv_rbar;
        // linear part
        let rgap = inp.rgap[l];
        let overlap = rgap - gap;
        // the scalar law zeroes the linear part iff overlap < 0 (a NaN overlap stays active)
        let inactive = overlap < 0.0;
        let (tx, ty) = (-ny, nx);
        let ddn = (vrx * nx + vry * ny) * dt;
        let dds = (vrx * tx + vry * ty) * dt;
        let fn0 = inp.lin_fn[l];
        let fs0 = inp.lin_fs[l];
        let c = pick(fn0 == 0.0 && ddn < 0.0, (overlap / -ddn).min(1.0), 1.0);
        let fn1 = kn * overlap;
        let trial = fs0 - c * ks * dds;
        let fs_max = inp.fric[l] * fn1;
        let sticks = trial.abs() <= fs_max;
        let slip = pick(ks > 0.0, (trial.abs() - fs_max) / ks, 0.0);
        let fs1 = pick(sticks, trial, fs_max.copysign(trial));
        let diss = pick(sticks, 0.0, 0.5 * (fs0.abs() + fs_max) * slip);
        let lin_fx = pick(inactive, 0.0, fn1 * nx + fs1 * tx);
        let lin_fy = pick(inactive, 0.0, fn1 * ny + fs1 * ty);
        out.lin_fn[l] = pick(inactive, 0.0, fn1);
        out.lin_fs[l] = pick(inactive, 0.0, fs1);
        out.friction[l] = pick(inactive, 0.0, diss);
        // bond
        let dtheta = (w2 - w1) * dt;
        let pb_fn = inp.pb_fn[l] - kbn_a * ddn;
        let pb_fs = inp.pb_fs[l] - kbs_a * dds;
        let pb_m = inp.pb_m[l] - kbn_i * dtheta;
        let sigma = -pb_fn * inv_area;
        let sigma_max = sigma + bend * pb_m.abs();
        let tau = pb_fs.abs() * inv_area;
        let ten = inp.pb_ten[l];
        let tau_c = inp.pb_coh[l] - sigma.min(ten) * inp.tan_fa[l];
        out.fails[l] = sigma_max >= ten || tau >= tau_c;
        out.pb_fn[l] = pb_fn;
        out.pb_fs[l] = pb_fs;
        out.pb_m[l] = pb_m;
        let fx = lin_fx + (pb_fn * nx + pb_fs * tx);
        let fy = lin_fy + (pb_fn * ny + pb_fs * ty);
        out.f[0][l] = fx;
        out.f[1][l] = fy;
        out.t1[l] = -((xcx - x1x) * fy - (xcy - x1y) * fx) - pb_m;
        out.t2[l] = ((xcx - x2x) * fy - (xcy - x2y) * fx) + pb_m;
        out.health[l] = overlap - limit * rmin;
    }
}

/// What the motion pass reads besides a chunk's own particles: the slots and incidence lists of
/// the last force pass, the constant particle properties and the step's constants.
pub(crate) struct MotionInput<'a> {
    pub(crate) slots: &'a [SlotForce],
    pub(crate) inc_start: &'a [u32],
    pub(crate) inc: &'a [u32],
    pub(crate) mass: &'a [f64],
    pub(crate) inertia: &'a [f64],
    pub(crate) fixity: &'a [u8],
    pub(crate) radius: &'a [f64],
    pub(crate) x_ref: &'a [[f64; 2]],
    pub(crate) dt: f64,
    pub(crate) alpha: f64,
}

/// One chunk of the motion pass: particles `first..first + x.len()` (at most [`STEP_CHUNK`]),
/// whose positions, velocities, spins, resultants and packed kinematics are the slices given.
/// Returns the chunk's damping work (`dissipated`), largest squared displacement since the last
/// neighbour search (`max_val`) and whether a value became non-finite (`flag`).
///
/// The resultants are summed first (in incidence order, [`resultant`]), then all the chunk's
/// particles are integrated in one loop with selects in place of branches, so that it compiles
/// to vector instructions, and the damping work and the displacement are reduced last, in
/// particle order. Bit-identical to integrating particle by particle.
#[allow(clippy::too_many_arguments)]
pub(crate) fn motion_chunk(
    first: usize,
    x: &mut [[f64; 2]],
    v: &mut [[f64; 2]],
    w: &mut [f64],
    force: &mut [[f64; 2]],
    torque: &mut [f64],
    kin: &mut [Kin],
    c: &MotionInput,
) -> ChunkAcc {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has AVX2 (checked just above).
            return unsafe { motion_chunk_avx2(first, x, v, w, force, torque, kin, c) };
        }
    }
    motion_chunk_body(first, x, v, w, force, torque, kin, c)
}

/// [`motion_chunk_body`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
unsafe fn motion_chunk_avx2(
    first: usize,
    x: &mut [[f64; 2]],
    v: &mut [[f64; 2]],
    w: &mut [f64],
    force: &mut [[f64; 2]],
    torque: &mut [f64],
    kin: &mut [Kin],
    c: &MotionInput,
) -> ChunkAcc {
    motion_chunk_body(first, x, v, w, force, torque, kin, c)
}

/// Resultant force and moment on one particle from the slots of its incidence list `inc`
/// (slot index << 1 | end), summed in list order: end 2 (bit set) receives +f and t2, end 1
/// receives -f and t1.
#[inline(always)]
pub(crate) fn resultant(slots: &[SlotForce], inc: &[u32]) -> ([f64; 2], f64) {
    let mut f = [0.0; 2];
    let mut t = 0.0;
    for &e in inc {
        let s = &slots[(e >> 1) as usize];
        let end2 = e & 1 == 1;
        // exactly f +/- s.f: adding the negation is subtracting
        f[0] += pick(end2, s.f[0], -s.f[0]);
        f[1] += pick(end2, s.f[1], -s.f[1]);
        t += pick(end2, s.t2, s.t1);
    }
    (f, t)
}

/// sign(v): 1, -1 or 0.
#[inline(always)]
fn sign(v: f64) -> f64 {
    ((v > 0.0) as i32 - (v < 0.0) as i32) as f64
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn motion_chunk_body(
    first: usize,
    x: &mut [[f64; 2]],
    v: &mut [[f64; 2]],
    w: &mut [f64],
    force: &mut [[f64; 2]],
    torque: &mut [f64],
    kin: &mut [Kin],
    c: &MotionInput,
) -> ChunkAcc {
    let n = x.len().min(STEP_CHUNK);
    let (x, v, w) = (&mut x[..n], &mut v[..n], &mut w[..n]);
    let (force, torque, kin) = (&mut force[..n], &mut torque[..n], &mut kin[..n]);
    for k in 0..n {
        let i = first + k;
        (force[k], torque[k]) = resultant(
            c.slots,
            &c.inc[c.inc_start[i] as usize..c.inc_start[i + 1] as usize],
        );
    }
    let mass = &c.mass[first..first + n];
    let inertia = &c.inertia[first..first + n];
    let fixity = &c.fixity[first..first + n];
    let radius = &c.radius[first..first + n];
    let x_ref = &c.x_ref[first..first + n];
    let (dt, alpha) = (c.dt, c.alpha);
    // damping work of x, y and rotation, and squared displacement, per particle
    let mut work = [[0.0f64; STEP_CHUNK]; 3];
    let mut d2s = [0.0f64; STEP_CHUNK];
    for k in 0..n {
        let free = fixity[k] & FIX_TRANSLATION == 0;
        let inv_m = 1.0 / mass[k];
        for d in 0..2 {
            let (f, v0) = (force[k][d], v[k][d]);
            let fd = -alpha * f.abs() * sign(v0);
            let v1 = v0 + (f + fd) * inv_m * dt;
            work[d][k] = pick(free, fd * 0.5 * (v0 + v1) * dt, 0.0);
            v[k][d] = pick(free, v1, v0);
        }
    }
    for k in 0..n {
        let spins = fixity[k] & FIX_ROTATION == 0;
        let (t, w0) = (torque[k], w[k]);
        let td = -alpha * t.abs() * sign(w0);
        let w1 = w0 + (t + td) / inertia[k] * dt;
        work[2][k] = pick(spins, td * 0.5 * (w0 + w1) * dt, 0.0);
        w[k] = pick(spins, w1, w0);
    }
    for k in 0..n {
        let xn = [x[k][0] + v[k][0] * dt, x[k][1] + v[k][1] * dt];
        let dx = xn[0] - x_ref[k][0];
        let dy = xn[1] - x_ref[k][1];
        d2s[k] = dx * dx + dy * dy;
        x[k] = xn;
    }
    let mut bad = false;
    for k in 0..n {
        bad |= !d2s[k].is_finite() | !w[k].is_finite();
    }
    // the force pass reads the new kinematics from here
    for k in 0..n {
        kin[k] = Kin {
            x: x[k],
            v: v[k],
            w: w[k],
            r: radius[k],
        };
    }
    // ordered reductions; a fixed degree of freedom adds 0 (x - 0 = x exactly)
    let mut damp_work = 0.0;
    let mut max_d2: f64 = 0.0;
    for k in 0..n {
        damp_work -= work[0][k];
        damp_work -= work[1][k];
        damp_work -= work[2][k];
        max_d2 = max_d2.max(d2s[k]);
    }
    ChunkAcc {
        dissipated: damp_work,
        broken: 0.0,
        max_val: max_d2,
        flag: bad,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::pbond::BondMaterial;

    /// A small deterministic generator (xorshift), so the test needs no dependency.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        fn sym(&mut self) -> f64 {
            2.0 * self.next() - 1.0
        }
    }

    fn classes() -> Vec<BondClass> {
        let weak = BondMaterial {
            pb_emod: 40e9,
            pb_kratio: 2.0,
            pb_ten: 20e6,
            pb_coh: 40e6,
            pb_fa: 30.0,
            pb_rmul: 1.0,
            pb_mcf: 1.0,
        };
        let strong = BondMaterial {
            pb_emod: 70e9,
            pb_kratio: 1.5,
            pb_ten: 1e12,
            pb_coh: 1e12,
            pb_fa: 0.0,
            pb_rmul: 0.8,
            pb_mcf: 0.5,
        };
        vec![
            BondClass::new(30e9, 2.0, 0.5, &weak),
            BondClass::new(50e9, 1.5, 0.0, &strong),
            BondClass::new(30e9, 0.0, 0.8, &strong),
        ]
    }

    /// Random bonds near contact, some far into tension or compression, some slipping, some
    /// failing, some broken, some activating, one with coincident centres: the lane path must
    /// give exactly the scalar law's states, slots and sums.
    #[test]
    fn lanes_match_the_scalar_law() {
        let classes = classes();
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let np = 400;
        let mut kin = Vec::with_capacity(np);
        for p in 0..np {
            kin.push(Kin {
                x: [(p % 20) as f64 * 2e-3, (p / 20) as f64 * 2e-3],
                v: [0.05 * rng.sym(), 0.05 * rng.sym()],
                w: 20.0 * rng.sym(),
                r: 1e-3 * (0.8 + 0.4 * rng.next()),
            });
        }
        // a pair with coincident centres
        kin[1].x = kin[0].x;
        let nb = 1000;
        let mut props = Vec::new();
        let mut states = Vec::new();
        for b in 0..nb {
            let (i, j) = if b == 0 {
                (0u32, 1u32)
            } else {
                let i = (rng.next() * np as f64) as u32 % np as u32;
                let mut j = (rng.next() * np as f64) as u32 % np as u32;
                if j == i {
                    j = (j + 1) % np as u32;
                }
                (i, j)
            };
            let (a, c) = (kin[i as usize], kin[j as usize]);
            let d = ((a.x[0] - c.x[0]).powi(2) + (a.x[1] - c.x[1]).powi(2)).sqrt();
            let gap = d - a.r - c.r;
            // reference gap around the current gap: active or not
            let rgap = gap + 2e-6 * rng.sym();
            props.push(BondProps {
                i,
                j,
                class: (b % 3) as u32,
                rgap,
            });
            let scale = [1e3, 1e5, 1e7][(b / 3) % 3];
            states.push(BondState {
                lin_fn: if b % 5 == 0 { 0.0 } else { scale * rng.next() },
                lin_fs: scale * rng.sym(),
                pb_fn: scale * rng.sym(),
                pb_fs: scale * rng.sym(),
                pb_m: 1e-3 * scale * rng.sym(),
                status: if b % 97 == 13 {
                    BondStatus::BrokenShear
                } else {
                    BondStatus::Bonded
                },
                just_broke: false,
            });
        }
        let dt = 1e-7;
        let limit = 0.5;
        for chunk in [256usize, 37, 8] {
            let mut s_lane = states.clone();
            let mut s_ref = states.clone();
            let mut o_lane = vec![SlotForce::default(); nb];
            let mut o_ref = vec![SlotForce::default(); nb];
            let mut b_lane = vec![0.0; nb];
            let mut b_ref = vec![0.0; nb];
            let mut broke = 0;
            for lo in (0..nb).step_by(chunk) {
                let hi = (lo + chunk).min(nb);
                let a = bond_chunk(
                    &props[lo..hi],
                    &mut s_lane[lo..hi],
                    &mut o_lane[lo..hi],
                    &mut b_lane[lo..hi],
                    &kin,
                    &classes,
                    dt,
                    limit,
                );
                let b = bond_chunk_body(
                    &props[lo..hi],
                    &mut states.clone()[lo..hi],
                    &mut vec![SlotForce::default(); nb][lo..hi],
                    &mut vec![0.0; nb][lo..hi],
                    &kin,
                    &classes,
                    dt,
                    limit,
                );
                let mut r = ChunkAcc {
                    max_val: f64::NEG_INFINITY,
                    ..Default::default()
                };
                for q in 0..hi - lo {
                    scalar_bond(
                        q,
                        &props[lo..hi],
                        &mut s_ref[lo..hi],
                        &mut o_ref[lo..hi],
                        &mut b_ref[lo..hi],
                        &kin,
                        &classes,
                        dt,
                        limit,
                        &mut r,
                    );
                }
                for acc in [a, b] {
                    assert_eq!(acc.dissipated.to_bits(), r.dissipated.to_bits());
                    assert_eq!(acc.broken.to_bits(), r.broken.to_bits());
                    assert_eq!(acc.max_val.to_bits(), r.max_val.to_bits());
                    assert_eq!(acc.flag, r.flag);
                }
                broke += s_ref[lo..hi].iter().filter(|s| s.just_broke).count();
            }
            for q in 0..nb {
                let (a, b) = (&s_lane[q], &s_ref[q]);
                let bits = |s: &BondState| {
                    [s.lin_fn, s.lin_fs, s.pb_fn, s.pb_fs, s.pb_m].map(f64::to_bits)
                };
                assert_eq!(bits(a), bits(b), "bond {q} state");
                assert_eq!((a.status, a.just_broke), (b.status, b.just_broke));
                let sb = |o: &SlotForce| [o.f[0], o.f[1], o.t1, o.t2].map(f64::to_bits);
                assert_eq!(sb(&o_lane[q]), sb(&o_ref[q]), "bond {q} slot");
                assert_eq!(b_lane[q].to_bits(), b_ref[q].to_bits());
            }
            // the test covers failures, slip and both signs of the linear part
            assert!(broke > 10, "{broke} failures");
            let slipping = (0..nb)
                .filter(|&q| {
                    let (c, s) = (classes[props[q].class as usize], s_ref[q]);
                    c.fric > 0.0 && s.lin_fn > 0.0 && s.lin_fs.abs() == c.fric * s.lin_fn
                })
                .count();
            let inactive = s_ref.iter().filter(|s| s.lin_fn == 0.0).count();
            assert!(slipping > 10, "{slipping} slipping");
            assert!(inactive > 10 && inactive < nb - 10, "{inactive} inactive");
        }
    }
}
