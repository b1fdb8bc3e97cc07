//! The force and motion passes in lane arrays, so that they compile to vector instructions.
//!
//! The scalar force laws ([`bond_step_at`], [`joint_step_at`], [`LinearContact::step_at`]) run
//! one contact at a time and spend most of their instructions on scalar arithmetic that is the
//! same for every contact. Here a block of [`LANES`] contacts is gathered into arrays (one
//! array per quantity, one entry per contact), the whole law, [`BondClass::coeffs`] included,
//! runs as straight-line loops over those arrays with selects instead of branches, so that the
//! compiler turns it into vector instructions (SSE2 everywhere; AVX2 or AVX-512 when the
//! processor has them, chosen at run time, [`isa`]), and the results are scattered back. In
//! the AVX2 and AVX-512 versions the
//! particles, the bond states and the slots move between their array-of-structs stores and the
//! lane arrays four records at a time, through 4 x 4 transposes in registers ([`gather4x4`],
//! [`scatter4x4`]): filling a lane array with eight-byte stores and reading it back as 32-byte
//! vectors would stall store forwarding. The AVX-512 versions move all eight records at once
//! ([`transpose8`], [`gather8x4`], [`scatter8x4`]; [`wide_lanes`]), with fewer shuffles, which
//! all run on one port. The motion pass integrates a chunk of particles the same way
//! ([`motion_chunk`]).
//!
//! Results are bit-identical to the scalar laws, on any processor: every lane performs the same
//! IEEE-754 operations in the same order as the scalar law (additions, products, divisions and
//! square roots are correctly rounded in vector registers as in scalar ones, and Rust never fuses a
//! product and a sum on its own), and the chunk's sums are made in a fixed order that does not
//! depend on the instruction set ([`LaneAcc`]: contact q of a chunk into part q mod [`LANES`]; the
//! motion pass four parts wide, [`MOTION_SUMS`]). The rare cases go through the scalar law for that
//! contact, from its state before the step: a bond or joint that fails in this step, and the short
//! block at the end of a chunk. A broken bond, which stays in the bond list until the next
//! neighbour search, stays in the lanes: selects keep its bond state and pass its linear force
//! alone, as the scalar law does. So does an unbonded smooth joint (joints stay in their list for
//! good): open, or sliding by Coulomb's law with dilation, in the scalar law's order of operations.
//! The tests check the equality bit by bit, and the engine's state hash is unchanged by this
//! module.

// A lane loop indexes several arrays by the lane number: that is the point of the layout.
#![allow(clippy::needless_range_loop)]

use crate::contact::pbond::{
    bond_step_at, BondClass, BondMaterial, BondProps, BondState, BondStatus,
};
use crate::contact::sjoint::{joint_step_at, JointProps, JointState};
use crate::contact::{LinearContact, Slot, SlotForce};
use crate::engine::{kin_pair, prefetch, ChunkAcc, Kin};
use crate::particles::{FIX_ROTATION, FIX_TRANSLATION};
use crate::team::STEP_CHUNK;

/// Contacts per block.
pub(crate) const LANES: usize = 8;

/// The instruction sets the lane kernels are compiled for, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Isa {
    /// The baseline (SSE2 on x86-64): 2 lanes of f64 per instruction.
    Plain,
    /// AVX2: 4 lanes of f64 per instruction.
    Avx2,
    /// AVX-512 (F, DQ and VL): 8 lanes of f64 per instruction and 32 vector registers, so a
    /// whole block of [`LANES`] contacts is one register.
    Avx512,
}

/// The best [`Isa`] of this processor (the detection is cached by the standard library); in
/// the tests, no better than the calling thread's cap (`isa_cap::CAP`, a test-only module).
#[inline(always)]
pub(crate) fn isa() -> Isa {
    #[cfg(target_arch = "x86_64")]
    let best = if std::is_x86_feature_detected!("avx512f")
        && std::is_x86_feature_detected!("avx512dq")
        && std::is_x86_feature_detected!("avx512vl")
    {
        Isa::Avx512
    } else if std::is_x86_feature_detected!("avx2") {
        Isa::Avx2
    } else {
        Isa::Plain
    };
    #[cfg(not(target_arch = "x86_64"))]
    let best = Isa::Plain;
    #[cfg(test)]
    let best = best.min(isa_cap::CAP.with(|c| c.get()));
    best
}

impl Isa {
    /// The name `feldspar bench` reports: "avx512", "avx2" or "plain".
    pub(crate) fn name(self) -> &'static str {
        match self {
            Isa::Plain => "plain",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }
}

/// A per-thread cap on [`isa`] for the tests, so that each compiled version of the kernels is
/// compared with the plain one on a processor that has them all.
#[cfg(test)]
pub(crate) mod isa_cap {
    use super::Isa;
    use std::cell::Cell;

    thread_local! {
        /// The best instruction set the kernels may use on this thread.
        pub(crate) static CAP: Cell<Isa> = const { Cell::new(Isa::Avx512) };
    }

    /// Run `f` once with each instruction set this processor has, best first.
    pub(crate) fn each(mut f: impl FnMut(Isa)) {
        CAP.with(|c| c.set(Isa::Avx512));
        let best = super::isa();
        for cap in [Isa::Avx512, Isa::Avx2, Isa::Plain] {
            if best >= cap {
                CAP.with(|c| c.set(cap));
                f(cap);
            }
        }
        CAP.with(|c| c.set(Isa::Avx512));
    }
}

/// Define `$name`, which runs the code block compiled for the best instruction set of the
/// processor ([`isa`]): AVX-512 or AVX2 when it has them (no fused multiply-add in either, so
/// the same roundings as SSE2), as it is otherwise; `$body` is the plain version (the tests
/// call it directly). In both vector versions the body's `AVX2` is true, so its explicit
/// 256-bit transposes are used; the compiler picks the register width of the lane loops.
macro_rules! avx2_dispatch {
    ($(#[$m:meta])* fn $name:ident / $avx:ident / $avx512:ident / $body:ident ($($a:ident : $t:ty),* $(,)?) -> $r:ty $code:block) => {
        $(#[$m])*
        #[allow(clippy::too_many_arguments)]
        pub(crate) fn $name($($a: $t),*) -> $r {
            #[cfg(target_arch = "x86_64")]
            match isa() {
                // SAFETY: the processor has AVX-512F, DQ and VL (`isa` checked them).
                Isa::Avx512 => return unsafe { $avx512($($a),*) },
                // SAFETY: the processor has AVX2 (`isa` checked it).
                Isa::Avx2 => return unsafe { $avx($($a),*) },
                Isa::Plain => {}
            }
            $body::<false>($($a),*)
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        #[allow(clippy::too_many_arguments)]
        unsafe fn $avx($($a: $t),*) -> $r {
            $body::<true>($($a),*)
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,avx512f,avx512dq,avx512vl")]
        #[allow(clippy::too_many_arguments)]
        unsafe fn $avx512($($a: $t),*) -> $r {
            $body::<true>($($a),*)
        }

        /// The plain version with `AVX2 = false`; with `AVX2 = true` it may use AVX2
        /// instructions directly, so only the dispatched version calls it so.
        #[inline(always)]
        #[allow(clippy::too_many_arguments)]
        fn $body<const AVX2: bool>($($a: $t),*) -> $r $code
    };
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

/// Kinematics of a block's two ends, one entry per lane.
#[derive(Default)]
struct PairLanes {
    x1: [[f64; LANES]; 2],
    x2: [[f64; LANES]; 2],
    v1: [[f64; LANES]; 2],
    v2: [[f64; LANES]; 2],
    w1: [f64; LANES],
    w2: [f64; LANES],
    r1: [f64; LANES],
    r2: [f64; LANES],
}

/// Geometry of one lane, as [`crate::contact::Pair::geometry`] computes it.
struct LaneGeometry {
    n: [f64; 2],
    gap: f64,
    xc: [f64; 2],
    vrel: [f64; 2],
}

impl LaneGeometry {
    /// Relative displacement increments of the step along the contact normal and tangent:
    /// (dd_n, dd_s) = (v_rel . n, v_rel . t) dt, t = (-n_y, n_x).
    #[inline(always)]
    fn increments(&self, dt: f64) -> (f64, f64) {
        let ([nx, ny], [vrx, vry]) = (self.n, self.vrel);
        let (tx, ty) = (-ny, nx);
        ((vrx * nx + vry * ny) * dt, (vrx * tx + vry * ty) * dt)
    }
}

impl PairLanes {
    /// Copy the kinematics of the ends `(i, j)` of lane `l`.
    #[inline(always)]
    fn set(&mut self, l: usize, kin: &[Kin], i: u32, j: u32) {
        let a = &kin[i as usize];
        let b = &kin[j as usize];
        for d in 0..2 {
            self.x1[d][l] = a.x[d];
            self.x2[d][l] = b.x[d];
            self.v1[d][l] = a.v[d];
            self.v2[d][l] = b.v[d];
        }
        self.w1[l] = a.w;
        self.w2[l] = b.w;
        self.r1[l] = a.r;
        self.r2[l] = b.r;
    }

    /// Copy the kinematics of a whole block, lane `l` from the ends `ends(l)`. With `AVX2`
    /// (only inside the vector versions of the chunk functions, `_avx2` and `_avx512`) four
    /// particles at a time are loaded whole and transposed in registers, so that the law's vector
    /// loads read whole vector stores: eight-byte stores read back by one 32-byte load would stall
    /// store forwarding, as they did in the motion pass. With `wide` as well ([`wide_lanes`],
    /// AVX-512) all eight at once ([`transpose8`]).
    #[inline(always)]
    fn set_block<const AVX2: bool>(
        &mut self,
        kin: &[Kin],
        wide: bool,
        ends: impl Fn(usize) -> (u32, u32),
    ) {
        #[cfg(not(target_arch = "x86_64"))]
        let _ = wide;
        #[cfg(target_arch = "x86_64")]
        if AVX2 && wide {
            // (plain loops: `array::map` and `from_fn` were not always inlined here)
            let mut a = [std::ptr::null::<f64>(); LANES];
            let mut b = [std::ptr::null::<f64>(); LANES];
            for l in 0..LANES {
                let (i, j) = ends(l);
                a[l] = &kin[i as usize] as *const Kin as *const f64;
                b[l] = &kin[j as usize] as *const Kin as *const f64;
            }
            // SAFETY: `wide` is true only where `isa` found AVX-512F and DQ (`wide_lanes`), and
            // `a` and `b` point to live `Kin` records.
            unsafe {
                transpose8(a, &mut self.x1, &mut self.v1, &mut self.w1, &mut self.r1);
                transpose8(b, &mut self.x2, &mut self.v2, &mut self.w2, &mut self.r2);
            }
            return;
        }
        #[cfg(target_arch = "x86_64")]
        if AVX2 {
            for q in (0..LANES).step_by(4) {
                let e = [ends(q), ends(q + 1), ends(q + 2), ends(q + 3)];
                let a = e.map(|(i, _)| &kin[i as usize]);
                let b = e.map(|(_, j)| &kin[j as usize]);
                // SAFETY: AVX2 is true only in the `_avx2` and `_avx512` functions, which run
                // after the processor was found to have AVX2; `a` and `b` are live references.
                unsafe {
                    transpose4(a, q, &mut self.x1, &mut self.v1, &mut self.w1, &mut self.r1);
                    transpose4(b, q, &mut self.x2, &mut self.v2, &mut self.w2, &mut self.r2);
                }
            }
            return;
        }
        for l in 0..LANES {
            let (i, j) = ends(l);
            self.set(l, kin, i, j);
        }
    }

    /// Geometry of lane `l`: the same operations as [`crate::contact::Pair::geometry`].
    #[inline(always)]
    fn geometry(&self, l: usize) -> LaneGeometry {
        let (x1x, x1y, x2x, x2y) = (self.x1[0][l], self.x1[1][l], self.x2[0][l], self.x2[1][l]);
        let (r1, r2) = (self.r1[l], self.r2[l]);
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
        let (w1, w2) = (self.w1[l], self.w2[l]);
        let p2x = self.v2[0][l] - w2 * (xcy - x2y);
        let p2y = self.v2[1][l] + w2 * (xcx - x2x);
        let p1x = self.v1[0][l] - w1 * (xcy - x1y);
        let p1y = self.v1[1][l] + w1 * (xcx - x1x);
        LaneGeometry {
            n: [nx, ny],
            gap,
            xc: [xcx, xcy],
            vrel: [p2x - p1x, p2y - p1y],
        }
    }

    /// Moments of a force `f` on end 2 at `xc` plus a moment `m`, as
    /// [`crate::contact::slot_at`]: (t1, t2).
    #[inline(always)]
    fn moments(&self, l: usize, xc: [f64; 2], f: [f64; 2], m: f64) -> (f64, f64) {
        let (ax, ay) = (xc[0] - self.x1[0][l], xc[1] - self.x1[1][l]);
        let (bx, by) = (xc[0] - self.x2[0][l], xc[1] - self.x2[1][l]);
        (-(ax * f[1] - ay * f[0]) - m, (bx * f[1] - by * f[0]) + m)
    }
}

/// Ask for the particles of the contacts `ends` while the current block computes.
#[inline(always)]
fn prefetch_ends(kin: &[Kin], ends: impl Iterator<Item = (u32, u32)>) {
    for (i, j) in ends {
        prefetch(&kin[i as usize]);
        prefetch(&kin[j as usize]);
    }
}

/// Lanes `q..q + 4` of `x`, `v`, `w` and `r` from the particles `k`: each [`Kin`] is read as
/// one 32-byte (x, v) and one 16-byte (w, r) load, and the 4 x 4 block is transposed in
/// registers (pure data movement: the values are bit for bit those of [`PairLanes::set`]).
///
/// # Safety
/// The processor must have AVX (every AVX2 processor has).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
#[inline]
unsafe fn transpose4(
    k: [&Kin; 4],
    q: usize,
    x: &mut [[f64; LANES]; 2],
    v: &mut [[f64; LANES]; 2],
    w: &mut [f64; LANES],
    r: &mut [f64; LANES],
) {
    use std::arch::x86_64::*;
    let p = k.map(|k| k as *const Kin as *const f64);
    // rows (x0, x1, v0, v1) of the four particles (`Kin` is repr(C): x, v, w, r)
    let [x0, x1] = x;
    let [v0, v1] = v;
    gather4x4(p, q, [x0, x1, v0, v1]);
    // (w, r) of the four particles
    let c02 = _mm256_insertf128_pd(
        _mm256_castpd128_pd256(_mm_loadu_pd(p[0].add(4))),
        _mm_loadu_pd(p[2].add(4)),
        1,
    );
    let c13 = _mm256_insertf128_pd(
        _mm256_castpd128_pd256(_mm_loadu_pd(p[1].add(4))),
        _mm_loadu_pd(p[3].add(4)),
        1,
    );
    _mm256_storeu_pd(w[q..].as_mut_ptr(), _mm256_unpacklo_pd(c02, c13));
    _mm256_storeu_pd(r[q..].as_mut_ptr(), _mm256_unpackhi_pd(c02, c13));
}

/// Lanes `q..q + 4` of the four arrays `cols` from four rows of four consecutive `f64`s at
/// `rows` (row `k` gives lane `q + k`): four loads and a transpose in registers.
///
/// # Safety
/// The processor must have AVX, and each `rows[k]` must point to four readable `f64`s.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
#[inline]
unsafe fn gather4x4(rows: [*const f64; 4], q: usize, cols: [&mut [f64; LANES]; 4]) {
    use std::arch::x86_64::*;
    let a0 = _mm256_loadu_pd(rows[0]);
    let a1 = _mm256_loadu_pd(rows[1]);
    let a2 = _mm256_loadu_pd(rows[2]);
    let a3 = _mm256_loadu_pd(rows[3]);
    let t0 = _mm256_unpacklo_pd(a0, a1); // column 0 of rows 0, 1; column 2 of rows 0, 1
    let t1 = _mm256_unpackhi_pd(a0, a1); // columns 1 and 3
    let t2 = _mm256_unpacklo_pd(a2, a3);
    let t3 = _mm256_unpackhi_pd(a2, a3);
    let [c0, c1, c2, c3] = cols;
    _mm256_storeu_pd(c0[q..].as_mut_ptr(), _mm256_permute2f128_pd(t0, t2, 0x20));
    _mm256_storeu_pd(c1[q..].as_mut_ptr(), _mm256_permute2f128_pd(t1, t3, 0x20));
    _mm256_storeu_pd(c2[q..].as_mut_ptr(), _mm256_permute2f128_pd(t0, t2, 0x31));
    _mm256_storeu_pd(c3[q..].as_mut_ptr(), _mm256_permute2f128_pd(t1, t3, 0x31));
}

/// Whether the lane kernels move their data with AVX-512 (eight lanes per register,
/// [`transpose8`], [`gather8x4`], [`scatter8x4`]) rather than with AVX's 4 x 4 transposes: on
/// AVX-512 every 4 x 4 transpose's halves had to be joined into one register again, and the
/// shuffles of the data movement, which all run on one port, were the bond kernel's busiest
/// unit. The values are the same either way (pure data movement).
#[inline(always)]
fn wide_lanes<const AVX2: bool>() -> bool {
    AVX2 && isa() == Isa::Avx512
}

/// [`transpose4`] for all [`LANES`] particles `k` at once in AVX-512 registers: each [`Kin`]
/// as one 32-byte (x, v) load, two of them per register, and one 16-byte (w, r) load.
///
/// # Safety
/// The processor must have AVX-512F and DQ, and each `k[l]` must point to a `Kin`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,avx512f,avx512dq")]
#[inline]
unsafe fn transpose8(
    k: [*const f64; LANES],
    x: &mut [[f64; LANES]; 2],
    v: &mut [[f64; LANES]; 2],
    w: &mut [f64; LANES],
    r: &mut [f64; LANES],
) {
    let [x0, x1] = x;
    let [v0, v1] = v;
    // SAFETY: the caller's contract; `Kin` is repr(C): x, v, w, r.
    unsafe {
        gather8x4(k, [x0, x1, v0, v1]);
        gather8x2(rows_at(k, 4), [w, r]);
    }
}

/// The first [`LANES`] records of `records` as rows of `f64`s (each pointing at its record's
/// start), for the wide gathers.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn record_rows<T>(records: &[T]) -> [*const f64; LANES] {
    let mut rows = [std::ptr::null::<f64>(); LANES];
    for (row, r) in rows.iter_mut().zip(&records[..LANES]) {
        *row = r as *const T as *const f64;
    }
    rows
}

/// The rows `rows`, each `k` `f64`s further on.
///
/// # Safety
/// Each row plus `k` must stay within the record it points into (as for `pointer::add`).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn rows_at(rows: [*const f64; LANES], k: usize) -> [*const f64; LANES] {
    let mut r = rows;
    for p in &mut r {
        // SAFETY: the caller's contract.
        *p = unsafe { p.add(k) };
    }
    r
}

/// The two arrays `cols` (all [`LANES`] lanes) from the first two `f64`s of each of the rows
/// `rows`: the pairs of rows 0, 2, 4, 6 and of rows 1, 3, 5, 7 fill one register each (one
/// pair per 128-bit lane), and one in-lane unpack per column.
///
/// # Safety
/// The processor must have AVX-512F and DQ, and each `rows[l]` must point to two readable
/// `f64`s.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,avx512f,avx512dq")]
#[inline]
unsafe fn gather8x2(rows: [*const f64; LANES], cols: [&mut [f64; LANES]; 2]) {
    use std::arch::x86_64::*;
    // SAFETY: the caller's contract.
    unsafe {
        macro_rules! pairs {
            ($first:expr) => {{
                let mut z = _mm512_castpd128_pd512(_mm_loadu_pd(rows[$first]));
                z = _mm512_insertf64x2::<1>(z, _mm_loadu_pd(rows[$first + 2]));
                z = _mm512_insertf64x2::<2>(z, _mm_loadu_pd(rows[$first + 4]));
                _mm512_insertf64x2::<3>(z, _mm_loadu_pd(rows[$first + 6]))
            }};
        }
        let (even, odd) = (pairs!(0), pairs!(1));
        let [c0, c1] = cols;
        _mm512_storeu_pd(c0.as_mut_ptr(), _mm512_unpacklo_pd(even, odd));
        _mm512_storeu_pd(c1.as_mut_ptr(), _mm512_unpackhi_pd(even, odd));
    }
}

/// The four arrays `cols` (all [`LANES`] lanes) from the first four `f64`s of each of the
/// rows `rows` (row `l` gives lane `l`): rows l and l + 4 share a register, then one in-lane
/// unpack and one two-source permute per column, eight shuffles for the 8 x 4 block.
///
/// # Safety
/// The processor must have AVX-512F, and each `rows[l]` must point to four readable `f64`s.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,avx512f")]
#[inline]
unsafe fn gather8x4(rows: [*const f64; LANES], cols: [&mut [f64; LANES]; 4]) {
    use std::arch::x86_64::*;
    // SAFETY: the caller's contract.
    unsafe {
        macro_rules! row {
            ($l:expr) => {
                _mm512_insertf64x4::<1>(
                    _mm512_castpd256_pd512(_mm256_loadu_pd(rows[$l])),
                    _mm256_loadu_pd(rows[$l + 4]),
                )
            };
        }
        let (z0, z1, z2, z3) = (row!(0), row!(1), row!(2), row!(3));
        // (column 0 of rows l, l + 1; column 2 of rows l, l + 1), for l = 0 and 4
        let t0 = _mm512_unpacklo_pd(z0, z1);
        let t1 = _mm512_unpackhi_pd(z0, z1);
        let t2 = _mm512_unpacklo_pd(z2, z3);
        let t3 = _mm512_unpackhi_pd(z2, z3);
        let lo = _mm512_set_epi64(13, 12, 5, 4, 9, 8, 1, 0);
        let hi = _mm512_set_epi64(15, 14, 7, 6, 11, 10, 3, 2);
        let [c0, c1, c2, c3] = cols;
        _mm512_storeu_pd(c0.as_mut_ptr(), _mm512_permutex2var_pd(t0, lo, t2));
        _mm512_storeu_pd(c1.as_mut_ptr(), _mm512_permutex2var_pd(t1, lo, t3));
        _mm512_storeu_pd(c2.as_mut_ptr(), _mm512_permutex2var_pd(t0, hi, t2));
        _mm512_storeu_pd(c3.as_mut_ptr(), _mm512_permutex2var_pd(t1, hi, t3));
    }
}

/// The inverse of [`gather8x4`]: the four arrays `cols` written into the first four `f64`s
/// of each of the `LANES` records at `base` (record `l` holds lane `l`; `STRIDE` `f64`s from
/// one record to the next). Two interleaving permutes per pair of columns, then one
/// two-source permute per pair of records, which one 64-byte store writes where the records
/// are contiguous (`STRIDE` = 4, the slots) and two 32-byte stores otherwise.
///
/// # Safety
/// The processor must have AVX-512F, and the `LANES` records at `base` must be writable and
/// borrowed by nothing else.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,avx512f")]
#[inline]
unsafe fn scatter8x4<const STRIDE: usize>(cols: [&[f64; LANES]; 4], base: *mut f64) {
    use std::arch::x86_64::*;
    // SAFETY: the caller's contract.
    unsafe {
        let [c0, c1, c2, c3] = [
            _mm512_loadu_pd(cols[0].as_ptr()),
            _mm512_loadu_pd(cols[1].as_ptr()),
            _mm512_loadu_pd(cols[2].as_ptr()),
            _mm512_loadu_pd(cols[3].as_ptr()),
        ];
        // (c0, c1) and (c2, c3) of lanes 0-3 and of lanes 4-7, interleaved
        let lo = _mm512_set_epi64(11, 3, 10, 2, 9, 1, 8, 0);
        let hi = _mm512_set_epi64(15, 7, 14, 6, 13, 5, 12, 4);
        let a = _mm512_permutex2var_pd(c0, lo, c1);
        let b = _mm512_permutex2var_pd(c0, hi, c1);
        let c = _mm512_permutex2var_pd(c2, lo, c3);
        let d = _mm512_permutex2var_pd(c2, hi, c3);
        // records (l, l + 1): (a or b, c or d) pairs
        let first = _mm512_set_epi64(11, 10, 3, 2, 9, 8, 1, 0);
        let second = _mm512_set_epi64(15, 14, 7, 6, 13, 12, 5, 4);
        let pairs = [
            _mm512_permutex2var_pd(a, first, c),
            _mm512_permutex2var_pd(a, second, c),
            _mm512_permutex2var_pd(b, first, d),
            _mm512_permutex2var_pd(b, second, d),
        ];
        for (q, z) in pairs.into_iter().enumerate() {
            let at = base.add(2 * q * STRIDE);
            if STRIDE == 4 {
                _mm512_storeu_pd(at, z);
            } else {
                _mm256_storeu_pd(at, _mm512_castpd512_pd256(z));
                _mm256_storeu_pd(at.add(STRIDE), _mm512_extractf64x4_pd::<1>(z));
            }
        }
    }
}

/// The inverse of [`gather4x4`]: lanes `q..q + 4` of the arrays `cols` written as four rows of
/// four consecutive `f64`s at `rows`.
///
/// # Safety
/// The processor must have AVX, and each `rows[k]` must point to four writable `f64`s that
/// nothing else borrows.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
#[inline]
unsafe fn scatter4x4(cols: [&[f64; LANES]; 4], q: usize, rows: [*mut f64; 4]) {
    use std::arch::x86_64::*;
    let c0 = _mm256_loadu_pd(cols[0][q..].as_ptr());
    let c1 = _mm256_loadu_pd(cols[1][q..].as_ptr());
    let c2 = _mm256_loadu_pd(cols[2][q..].as_ptr());
    let c3 = _mm256_loadu_pd(cols[3][q..].as_ptr());
    let t0 = _mm256_unpacklo_pd(c0, c1); // (c0, c1) of lanes 0 and 2
    let t1 = _mm256_unpackhi_pd(c0, c1); // lanes 1 and 3
    let t2 = _mm256_unpacklo_pd(c2, c3);
    let t3 = _mm256_unpackhi_pd(c2, c3);
    _mm256_storeu_pd(rows[0], _mm256_permute2f128_pd(t0, t2, 0x20));
    _mm256_storeu_pd(rows[1], _mm256_permute2f128_pd(t1, t3, 0x20));
    _mm256_storeu_pd(rows[2], _mm256_permute2f128_pd(t0, t2, 0x31));
    _mm256_storeu_pd(rows[3], _mm256_permute2f128_pd(t1, t3, 0x31));
}

/// The four arrays `cols` written into the first four `f64`s of each of the `LANES` records
/// `rows`, four records at a time ([`scatter4x4`]).
///
/// # Safety
/// The processor must have AVX, and `T` must be `repr(C)` with four `f64`s first.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn store_rows<T>(cols: [&[f64; LANES]; 4], rows: &mut [T]) {
    let base = rows[..LANES].as_mut_ptr();
    for q in (0..LANES).step_by(4) {
        scatter4x4(cols, q, [0, 1, 2, 3].map(|k| base.add(q + k) as *mut f64));
    }
}

/// Slot and new state of one lane, kept until it is known whether the scalar law must redo it.
#[derive(Default)]
struct LaneSlots {
    f: [[f64; LANES]; 2],
    t1: [f64; LANES],
    t2: [f64; LANES],
    /// The lane must go through the scalar law.
    scalar: [bool; LANES],
}

impl LaneSlots {
    /// Write every lane's slot to `outs[l]` (`outs` is the block's `LANES` slots); with `AVX2`
    /// (only inside the `_avx2` and `_avx512` functions) four at a time through a transpose in
    /// registers, and with `wide` ([`wide_lanes`]) all eight through [`scatter8x4`].
    #[inline(always)]
    fn store_block<const AVX2: bool>(&self, outs: &mut [Slot], wide: bool) {
        #[cfg(not(target_arch = "x86_64"))]
        let _ = wide;
        let outs = &mut outs[..LANES];
        #[cfg(target_arch = "x86_64")]
        if AVX2 && wide {
            // SAFETY: `wide` is true only where `isa` found AVX-512F (`wide_lanes`); `Slot` is
            // repr(C), four f64s (f_x, f_y, t_1, t_2), and `outs` holds the LANES slots.
            unsafe {
                scatter8x4::<4>(
                    [&self.f[0], &self.f[1], &self.t1, &self.t2],
                    outs.as_mut_ptr() as *mut f64,
                )
            };
            return;
        }
        #[cfg(target_arch = "x86_64")]
        if AVX2 {
            // SAFETY: AVX2 is true only after the processor was found to have it; `Slot` is
            // repr(C): f_x, f_y, t_1, t_2.
            unsafe { store_rows([&self.f[0], &self.f[1], &self.t1, &self.t2], outs) };
            return;
        }
        for (l, o) in outs.iter_mut().enumerate() {
            *o = self.slot(l).into();
        }
    }

    #[inline(always)]
    fn slot(&self, l: usize) -> SlotForce {
        SlotForce {
            f: [self.f[0][l], self.f[1][l]],
            t1: self.t1[l],
            t2: self.t2[l],
        }
    }
}

/// The partial results of a force-pass chunk in [`LANES`] interleaved parts: contact `q` of
/// the chunk adds into part `q mod LANES`, so that a block's lanes add into their own parts
/// with vector additions instead of a chain of dependent scalar ones. [`LaneAcc::chunk`]
/// combines the parts in a fixed tree, so the sums are the same for any number of threads
/// (and any processor); the maximum and the flag do not depend on the order at all.
#[derive(Clone, Copy)]
pub(crate) struct LaneAcc {
    dissipated: [f64; LANES],
    broken: [f64; LANES],
    max_val: [f64; LANES],
    flag: bool,
}

impl LaneAcc {
    /// Nothing summed, no overlap seen (`max_val` = -inf).
    pub(crate) fn fresh() -> LaneAcc {
        LaneAcc {
            dissipated: [0.0; LANES],
            broken: [0.0; LANES],
            max_val: [f64::NEG_INFINITY; LANES],
            flag: false,
        }
    }

    /// Contact `q` of the chunk: its dissipation, released bond energy and health.
    #[inline(always)]
    pub(crate) fn add(&mut self, q: usize, dissipated: f64, broken: f64, health: f64) {
        let l = q % LANES;
        self.dissipated[l] += dissipated;
        self.broken[l] += broken;
        self.max_val[l] = self.max_val[l].max(health);
    }

    /// A whole block of lanes (contact `start + l` in lane `l`, `start` a multiple of
    /// [`LANES`]) that released no bond energy: `broken` gains +0 exactly, so it is left out.
    #[inline(always)]
    fn add_block(&mut self, dissipated: &[f64; LANES], health: &[f64; LANES]) {
        for l in 0..LANES {
            self.dissipated[l] += dissipated[l];
            self.max_val[l] = self.max_val[l].max(health[l]);
        }
    }

    /// The chunk's accumulator: each sum as ((p0 + p1) + (p2 + p3)) + ((p4 + p5) + (p6 + p7)).
    pub(crate) fn chunk(&self) -> ChunkAcc {
        fn tree(p: &[f64; LANES]) -> f64 {
            ((p[0] + p[1]) + (p[2] + p[3])) + ((p[4] + p[5]) + (p[6] + p[7]))
        }
        ChunkAcc {
            dissipated: tree(&self.dissipated),
            broken: tree(&self.broken),
            max_val: self
                .max_val
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max),
            max_near: 0.0,
            flag: self.flag,
        }
    }
}
const _: () = assert!(LANES == 8 && STEP_CHUNK.is_multiple_of(LANES));

// ---------------------------------------------------------------- parallel bonds

avx2_dispatch! {
    /// One chunk of the bond store: `props`, `states` and `outs` are the same bonds, `brk` their
    /// break-energy entries. Returns the chunk's accumulator: friction dissipation and
    /// broken-bond energy (summed as [`LaneAcc`] does), the largest overlap beyond `limit`
    /// times the smaller radius (`max_val`) and whether a bond broke (`flag`).
    fn bond_chunk / bond_chunk_avx2 / bond_chunk_avx512 / bond_chunk_body(
        props: &[BondProps],
        states: &mut [BondState],
        outs: &mut [Slot],
        brk: &mut [f64],
        kin: &[Kin],
        classes: &[BondClass],
        dt: f64,
        limit: f64,
    ) -> ChunkAcc {
        let mut r = LaneAcc::fresh();
        let n = states.len();
        let mut pair = PairLanes::default();
        let wide = wide_lanes::<AVX2>();
        let mut cl = BondClassLanes::default();
        let mut out = LaneSlots::default();
        // full blocks in lanes, then the short last block contact by contact
        let full = n - n % LANES;
        for start in (0..full).step_by(LANES) {
            let mut bl = BondLanes::default();
            let next = &props[start + LANES..(start + 2 * LANES).min(n)];
            prefetch_ends(kin, next.iter().map(|p| (p.i, p.j)));
            let block = &props[start..start + LANES];
            let class = block[0].class;
            if block.iter().all(|p| p.class == class) {
                // one class (the common case inside a grain): broadcast its constants, unless
                // the previous block already did
                if cl.broadcast != Some(class) {
                    cl.set_class_all(&classes[class as usize]);
                    cl.broadcast = Some(class);
                }
            } else {
                if wide {
                    #[cfg(target_arch = "x86_64")]
                    cl.set_classes_wide(block, classes);
                } else {
                    for (l, pr) in block.iter().enumerate() {
                        cl.set_class(l, &classes[pr.class as usize]);
                    }
                }
                cl.broadcast = None;
            }
            pair.set_block::<AVX2>(kin, wide, |l| (block[l].i, block[l].j));
            bl.set_states::<AVX2>(&states[start..start + LANES], wide);
            for l in 0..LANES {
                bl.rgap[l] = block[l].rgap;
                bl.q[l] = block[l].q;
            }
            let any_scalar = bond_lanes(&pair, &cl, &mut bl, dt, limit, &mut out, wide);
            // the common block: no lane fails, so the states and slots go back whole
            if !any_scalar {
                bl.store_states::<AVX2>(&mut states[start..start + LANES], wide);
                out.store_block::<AVX2>(&mut outs[start..start + LANES], wide);
                r.add_block(&bl.friction, &bl.health);
                continue;
            }
            // (moved out and read lane by lane: `bl` itself is indexed by constants only, so that
            // it stays in registers)
            let done = bl;
            for l in 0..LANES {
                let q = start + l;
                if out.scalar[l] {
                    scalar_bond(q, props, states, outs, brk, kin, classes, dt, limit, &mut r);
                    continue;
                }
                let st = &mut states[q];
                st.lin_fn = done.lin_fn[l];
                st.lin_fs = done.lin_fs[l];
                st.pb_fn = done.pb_fn[l];
                st.pb_fs = done.pb_fs[l];
                st.pb_m = done.pb_m[l];
                outs[q] = out.slot(l).into();
                r.add(q, done.friction[l], 0.0, done.health[l]);
            }
        }
        for q in full..n {
            scalar_bond(q, props, states, outs, brk, kin, classes, dt, limit, &mut r);
        }
        r.chunk()
    }
}

/// The scalar law on bond `q` of the chunk, with the force pass's bookkeeping.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn scalar_bond(
    q: usize,
    props: &[BondProps],
    states: &mut [BondState],
    outs: &mut [Slot],
    brk: &mut [f64],
    kin: &[Kin],
    classes: &[BondClass],
    dt: f64,
    limit: f64,
    r: &mut LaneAcc,
) {
    let pr = &props[q];
    let k = kin_pair(kin, pr.i, pr.j);
    let g = k.geometry();
    let c = classes[pr.class as usize].coeffs(pr.rgap, pr.q, k.r1, k.r2);
    let st = &mut states[q];
    let (slot, loss) = bond_step_at(&c, st, &k, &g, dt);
    outs[q] = slot.into();
    if st.just_broke {
        brk[q] = loss.broken;
        r.flag = true;
    }
    // health: overlap beyond the limit (no extra square root)
    let health = loss.overlap - limit * k.r1.min(k.r2);
    r.add(q, loss.friction, loss.broken, health);
}

/// Class constants of a bond block, one entry per lane; they outlive the block, so that a run
/// of blocks of one class broadcasts them once.
#[derive(Default)]
struct BondClassLanes {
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
    /// The class whose constants fill every lane (by [`BondClassLanes::set_class_all`]), if
    /// any.
    broadcast: Option<u32>,
}

/// Properties and states of one bond block, one entry per lane. It lives for one block only
/// (a fresh value per block), so that the compiler keeps it in vector registers: as a value
/// carried from block to block it stayed in memory, and each lane array written as two 32-byte
/// halves by the transposes was read back by one 64-byte load that cannot be forwarded from
/// two stores.
#[derive(Default)]
struct BondLanes {
    rgap: [f64; LANES],
    q: [f64; LANES],
    bonded: [bool; LANES],
    // state: before the step, then after it
    lin_fn: [f64; LANES],
    lin_fs: [f64; LANES],
    pb_fn: [f64; LANES],
    pb_fs: [f64; LANES],
    pb_m: [f64; LANES],
    friction: [f64; LANES],
    health: [f64; LANES],
}

impl BondLanes {
    /// The four force arrays that the state records start with (`BondState` is repr(C):
    /// lin_fn, lin_fs, pb_fn, pb_fs), in that order, for the transposes.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn forces(&self) -> [&[f64; LANES]; 4] {
        [&self.lin_fn, &self.lin_fs, &self.pb_fn, &self.pb_fs]
    }

    /// [`BondLanes::forces`], to be written.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn forces_mut(&mut self) -> [&mut [f64; LANES]; 4] {
        [
            &mut self.lin_fn,
            &mut self.lin_fs,
            &mut self.pb_fn,
            &mut self.pb_fs,
        ]
    }

    /// The states before the step of the block's bonds `states` (`LANES` of them); with
    /// `AVX2` (only inside the `_avx2` and `_avx512` functions) the four forces of four bonds at a
    /// time through a transpose in registers, and with `wide` ([`wide_lanes`]) of all eight
    /// ([`gather8x4`]).
    #[inline(always)]
    fn set_states<const AVX2: bool>(&mut self, states: &[BondState], wide: bool) {
        #[cfg(not(target_arch = "x86_64"))]
        let _ = wide;
        let states = &states[..LANES];
        for (l, st) in states.iter().enumerate() {
            self.bonded[l] = st.status == BondStatus::Bonded;
            self.pb_m[l] = st.pb_m;
        }
        #[cfg(target_arch = "x86_64")]
        if AVX2 && wide {
            let rows = record_rows(states);
            // SAFETY: `wide` is true only where `isa` found AVX-512F (`wide_lanes`);
            // `BondState` is repr(C) and starts with lin_fn, lin_fs, pb_fn, pb_fs.
            unsafe { gather8x4(rows, self.forces_mut()) };
            return;
        }
        #[cfg(target_arch = "x86_64")]
        if AVX2 {
            for q in (0..LANES).step_by(4) {
                // SAFETY: AVX2 is true only after the processor was found to have it;
                // `BondState` is repr(C) and starts with lin_fn, lin_fs, pb_fn, pb_fs.
                unsafe {
                    let rows =
                        [0, 1, 2, 3].map(|k| &states[q + k] as *const BondState as *const f64);
                    gather4x4(rows, q, self.forces_mut());
                }
            }
            return;
        }
        for (l, st) in states.iter().enumerate() {
            self.lin_fn[l] = st.lin_fn;
            self.lin_fs[l] = st.lin_fs;
            self.pb_fn[l] = st.pb_fn;
            self.pb_fs[l] = st.pb_fs;
        }
    }

    /// Write the new forces of every lane back to `states` (the block's `LANES` bonds), as
    /// [`BondLanes::set_states`] read them (`wide`: [`scatter8x4`]).
    #[inline(always)]
    fn store_states<const AVX2: bool>(&self, states: &mut [BondState], wide: bool) {
        #[cfg(not(target_arch = "x86_64"))]
        let _ = wide;
        let states = &mut states[..LANES];
        for (l, st) in states.iter_mut().enumerate() {
            st.pb_m = self.pb_m[l];
        }
        #[cfg(target_arch = "x86_64")]
        if AVX2 && wide {
            const STRIDE: usize = std::mem::size_of::<BondState>() / 8;
            const { assert!(std::mem::size_of::<BondState>() == 8 * STRIDE) };
            // SAFETY: `wide` is true only where `isa` found AVX-512F (`wide_lanes`);
            // `BondState` is repr(C), starts with lin_fn, lin_fs, pb_fn, pb_fs and is STRIDE
            // f64s long, and `states` holds the LANES records.
            unsafe { scatter8x4::<STRIDE>(self.forces(), states.as_mut_ptr() as *mut f64) };
            return;
        }
        #[cfg(target_arch = "x86_64")]
        if AVX2 {
            // SAFETY: AVX2 is true only after the processor was found to have it; `BondState`
            // is repr(C) and starts with lin_fn, lin_fs, pb_fn, pb_fs.
            unsafe { store_rows(self.forces(), states) };
            return;
        }
        for (l, st) in states.iter_mut().enumerate() {
            st.lin_fn = self.lin_fn[l];
            st.lin_fs = self.lin_fs[l];
            st.pb_fn = self.pb_fn[l];
            st.pb_fs = self.pb_fs[l];
        }
    }
}

impl BondClassLanes {
    /// The constants of each lane's class (`classes[block[l].class]`) for a block of mixed
    /// classes, in AVX-512 registers: three 8 x 4 transposes and one 8 x 2 of the
    /// [`BondClass`] records (`repr(C)`), instead of eleven lanes' worth of single stores that
    /// the law's vector loads cannot forward (on the quick grain specimen half the bond blocks
    /// mix classes). Only where [`wide_lanes`] holds.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn set_classes_wide(&mut self, block: &[BondProps], classes: &[BondClass]) {
        use std::mem::offset_of;
        // BondClass is repr(C), its f64s in this order (the nested BondMaterial too)
        const {
            let bond = offset_of!(BondClass, bond);
            assert!(offset_of!(BondClass, emod) == 0);
            assert!(offset_of!(BondClass, fric) == 16);
            assert!(bond == 24);
            assert!(bond + offset_of!(BondMaterial, pb_emod) == 24);
            assert!(bond + offset_of!(BondMaterial, pb_ten) == 40);
            assert!(bond + offset_of!(BondMaterial, pb_coh) == 48);
            assert!(bond + offset_of!(BondMaterial, pb_rmul) == 64);
            assert!(bond + offset_of!(BondMaterial, pb_mcf) == 72);
            assert!(offset_of!(BondClass, tan_fa) == 80);
            assert!(offset_of!(BondClass, ks_per_kn) == 88);
            assert!(offset_of!(BondClass, kbs_per_kbn) == 96);
            assert!(offset_of!(BondClass, inv_rmul) == 104);
            assert!(std::mem::size_of::<BondClass>() == 112);
        }
        let block = &block[..LANES];
        let mut rows = [std::ptr::null::<f64>(); LANES];
        for (row, p) in rows.iter_mut().zip(block) {
            *row = &classes[p.class as usize] as *const BondClass as *const f64;
        }
        // SAFETY: within the record (the offsets are checked above)
        let at = |k: usize| unsafe { rows_at(rows, k) };
        // the columns the law does not read (kratio, pb_fa, kbs_per_kbn twice)
        let (mut unused, mut unused2, mut unused3) = ([0.0; LANES], [0.0; LANES], [0.0; LANES]);
        // SAFETY: `wide_lanes` held, so the processor has AVX-512F and DQ; each row points to
        // a live `BondClass` (112 bytes) with four (two) f64s at these offsets.
        unsafe {
            gather8x4(
                at(0),
                [
                    &mut self.emod,
                    &mut unused,
                    &mut self.fric,
                    &mut self.pb_emod,
                ],
            );
            gather8x4(
                at(5),
                [
                    &mut self.pb_ten,
                    &mut self.pb_coh,
                    &mut unused2,
                    &mut self.pb_rmul,
                ],
            );
            gather8x4(
                at(9),
                [
                    &mut self.pb_mcf,
                    &mut self.tan_fa,
                    &mut self.ks_per_kn,
                    &mut self.kbs_per_kbn,
                ],
            );
            gather8x2(at(12), [&mut unused3, &mut self.inv_rmul]);
        }
    }

    /// The constants of class `c` in lane `l`.
    #[inline(always)]
    fn set_class(&mut self, l: usize, c: &BondClass) {
        self.emod[l] = c.emod;
        self.ks_per_kn[l] = c.ks_per_kn;
        self.fric[l] = c.fric;
        self.pb_emod[l] = c.bond.pb_emod;
        self.pb_rmul[l] = c.bond.pb_rmul;
        self.inv_rmul[l] = c.inv_rmul;
        self.kbs_per_kbn[l] = c.kbs_per_kbn;
        self.pb_ten[l] = c.bond.pb_ten;
        self.pb_coh[l] = c.bond.pb_coh;
        self.tan_fa[l] = c.tan_fa;
        self.pb_mcf[l] = c.bond.pb_mcf;
    }

    /// The constants of class `c` in every lane.
    #[inline(always)]
    fn set_class_all(&mut self, c: &BondClass) {
        self.emod = [c.emod; LANES];
        self.ks_per_kn = [c.ks_per_kn; LANES];
        self.fric = [c.fric; LANES];
        self.pb_emod = [c.bond.pb_emod; LANES];
        self.pb_rmul = [c.bond.pb_rmul; LANES];
        self.inv_rmul = [c.inv_rmul; LANES];
        self.kbs_per_kbn = [c.kbs_per_kbn; LANES];
        self.pb_ten = [c.bond.pb_ten; LANES];
        self.pb_coh = [c.bond.pb_coh; LANES];
        self.tan_fa = [c.tan_fa; LANES];
        self.pb_mcf = [c.bond.pb_mcf; LANES];
    }
}

/// The parallel-bond law of [`bond_step_at`] on a block of bonds, lane by lane, with the same
/// operations in the same order: geometry, coefficients ([`BondClass::coeffs`]), linear part
/// ([`crate::contact::linear::linear_part`]), bond increments and the failure test. The state
/// arrays of `b` are updated in place. A lane whose bond is not intact or fails is only flagged
/// (`out.scalar`); its other outputs are then meaningless. Returns whether any lane is flagged.
/// Without `wide` (AVX2, or plain) one loop body runs lanes h and h + 4, so that the two
/// four-lane halves' square roots and divisions are in flight together (with one half after
/// the other, the one-thread bench on an AMD EPYC host ran 1.06x slower in two alternating
/// rounds; docs/benchmarks.md).
#[inline(always)]
fn bond_lanes(
    pair: &PairLanes,
    cl: &BondClassLanes,
    b: &mut BondLanes,
    dt: f64,
    limit: f64,
    out: &mut LaneSlots,
    wide: bool,
) -> bool {
    // the flags are also or-ed in registers: reading the eight flag bytes back as one word
    // would wait on the two four-byte stores of the halves (no store forwarding)
    let mut any = false;
    if wide {
        for l in 0..LANES {
            any |= bond_lane(pair, cl, b, dt, limit, out, l);
        }
    } else {
        for h in 0..LANES / 2 {
            any |= bond_lane(pair, cl, b, dt, limit, out, h)
                | bond_lane(pair, cl, b, dt, limit, out, h + LANES / 2);
        }
    }
    any
}

/// Lane `l` of [`bond_lanes`]; returns its `out.scalar` flag.
#[inline(always)]
fn bond_lane(
    pair: &PairLanes,
    cl: &BondClassLanes,
    b: &mut BondLanes,
    dt: f64,
    limit: f64,
    out: &mut LaneSlots,
    l: usize,
) -> bool {
    let g = pair.geometry(l);
    let (r1, r2) = (pair.r1[l], pair.r2[l]);
    let [nx, ny] = g.n;
    // coefficients
    let rmin = r1.min(r2);
    let sum = r1 + r2;
    let q = b.q[l];
    let inv_sum = q * rmin;
    let kn = 2.0 * rmin * cl.emod[l] * inv_sum;
    let ks = kn * cl.ks_per_kn[l];
    let rbar = cl.pb_rmul[l] * rmin;
    let area = 2.0 * rbar;
    let kbar_n = cl.pb_emod[l] * inv_sum;
    let kbn_a = kbar_n * area;
    let inv_rbar = q * sum * cl.inv_rmul[l];
    let kbs_a = kbn_a * cl.kbs_per_kbn[l];
    let kbn_i = kbar_n * (2.0 / 3.0) * rbar * rbar * rbar;
    let inv_area = 0.5 * inv_rbar;
    let bend = 1.5 * cl.pb_mcf[l] * inv_rbar * inv_rbar;
    // linear part
    let (ddn, dds) = g.increments(dt);
    let (lin_f, fn1, fs1, diss, overlap) = linear_lane(
        kn,
        ks,
        cl.fric[l],
        b.rgap[l],
        b.lin_fn[l],
        b.lin_fs[l],
        &g,
        (ddn, dds),
    );
    b.lin_fn[l] = fn1;
    b.lin_fs[l] = fs1;
    b.friction[l] = diss;
    // bond; a broken bond keeps its zeroed bond state and passes the linear force alone,
    // as the scalar law does (selects, not additions of zero, so the bits are the same)
    let bonded = b.bonded[l];
    let (tx, ty) = (-ny, nx);
    let dtheta = (pair.w2[l] - pair.w1[l]) * dt;
    let pb_fn = pick(bonded, b.pb_fn[l] - kbn_a * ddn, b.pb_fn[l]);
    let pb_fs = pick(bonded, b.pb_fs[l] - kbs_a * dds, b.pb_fs[l]);
    let pb_m = pick(bonded, b.pb_m[l] - kbn_i * dtheta, b.pb_m[l]);
    let sigma = -pb_fn * inv_area;
    let sigma_max = sigma + bend * pb_m.abs();
    let tau = pb_fs.abs() * inv_area;
    let ten = cl.pb_ten[l];
    let tau_c = cl.pb_coh[l] - sigma.min(ten) * cl.tan_fa[l];
    out.scalar[l] = bonded & ((sigma_max >= ten) | (tau >= tau_c));
    b.pb_fn[l] = pb_fn;
    b.pb_fs[l] = pb_fs;
    b.pb_m[l] = pb_m;
    let f = [
        pick(bonded, lin_f[0] + (pb_fn * nx + pb_fs * tx), lin_f[0]),
        pick(bonded, lin_f[1] + (pb_fn * ny + pb_fs * ty), lin_f[1]),
    ];
    out.f[0][l] = f[0];
    out.f[1][l] = f[1];
    (out.t1[l], out.t2[l]) = pair.moments(l, g.xc, f, pick(bonded, pb_m, 0.0));
    b.health[l] = overlap - limit * rmin;
    out.scalar[l]
}

/// The linear law of [`crate::contact::linear::linear_part`] on one lane, with selects, for the
/// displacement increments `(dd_n, dd_s)` of [`LaneGeometry::increments`]: returns (force on
/// end 2, new F_n, new F_s, slip dissipation, overlap g_r - g_c).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn linear_lane(
    kn: f64,
    ks: f64,
    fric: f64,
    rgap: f64,
    fn0: f64,
    fs0: f64,
    g: &LaneGeometry,
    (ddn, dds): (f64, f64),
) -> ([f64; 2], f64, f64, f64, f64) {
    let [nx, ny] = g.n;
    let overlap = rgap - g.gap;
    // the scalar law zeroes everything iff overlap < 0 (a NaN overlap stays active)
    let inactive = overlap < 0.0;
    let (tx, ty) = (-ny, nx);
    let c = pick(fn0 == 0.0 && ddn < 0.0, (overlap / -ddn).min(1.0), 1.0);
    let fn1 = kn * overlap;
    let trial = fs0 - c * ks * dds;
    let fs_max = fric * fn1;
    let sticks = trial.abs() <= fs_max;
    let slip = pick(ks > 0.0, (trial.abs() - fs_max) / ks, 0.0);
    let fs1 = pick(sticks, trial, fs_max.copysign(trial));
    let diss = pick(sticks, 0.0, 0.5 * (fs0.abs() + fs_max) * slip);
    (
        [
            pick(inactive, 0.0, fn1 * nx + fs1 * tx),
            pick(inactive, 0.0, fn1 * ny + fs1 * ty),
        ],
        pick(inactive, 0.0, fn1),
        pick(inactive, 0.0, fs1),
        pick(inactive, 0.0, diss),
        overlap,
    )
}

// ---------------------------------------------------------------- smooth joints

avx2_dispatch! {
    /// One chunk of the smooth-joint store (as [`bond_chunk`]; joints report no overlap).
    fn joint_chunk / joint_chunk_avx2 / joint_chunk_avx512 / joint_chunk_body(
        props: &[JointProps],
        states: &mut [JointState],
        outs: &mut [Slot],
        brk: &mut [f64],
        kin: &[Kin],
        dt: f64,
    ) -> ChunkAcc {
        let mut r = LaneAcc::fresh();
        let n = states.len();
        let mut pair = PairLanes::default();
        let wide = wide_lanes::<AVX2>();
        let mut out = LaneSlots::default();
        let mut jl = JointLanes::default();
        let mut gap = [0.0; LANES];
        let mut fs = [0.0; LANES];
        let mut fnorm = [0.0; LANES];
        let mut slip = [false; LANES];
        let mut diss = [0.0; LANES];
        // full blocks in lanes, then the short last block contact by contact
        let full = n - n % LANES;
        for start in (0..full).step_by(LANES) {
            let next = &props[start + LANES..(start + 2 * LANES).min(n)];
            prefetch_ends(kin, next.iter().map(|p| (p.i, p.j)));
            let block = &props[start..start + LANES];
            pair.set_block::<AVX2>(kin, wide, |l| (block[l].i, block[l].j));
            #[cfg(target_arch = "x86_64")]
            if wide {
                jl.set_props_wide(block);
                jl.set_states_wide(&states[start..start + LANES]);
            }
            for l in 0..LANES {
                let (p, st) = (&block[l], &states[start + l]);
                jl.bonded[l] = st.status == BondStatus::Bonded;
                jl.centres[l] = p.centres;
                if wide {
                    continue;
                }
                jl.gap[l] = st.gap;
                jl.fs[l] = st.fs;
                jl.nj[0][l] = p.nj[0];
                jl.nj[1][l] = p.nj[1];
                jl.kn_a[l] = p.kn_a;
                jl.ks_a[l] = p.ks_a;
                jl.radius[l] = p.radius;
                jl.ten[l] = p.ten;
                jl.coh[l] = p.coh;
                jl.tan_fa[l] = p.tan_fa;
                jl.fric[l] = p.fric;
                jl.tan_da[l] = p.tan_da;
            }
            // the bonded law without failure, and the unbonded (frictional) law with selects in
            // the order of `joint_step_at`; a joint that fails in this step goes to the scalar law
            for l in 0..LANES {
                let g = pair.geometry(l);
                let centres = jl.centres[l];
                let vrx = pick(centres, pair.v2[0][l] - pair.v1[0][l], g.vrel[0]);
                let vry = pick(centres, pair.v2[1][l] - pair.v1[1][l], g.vrel[1]);
                let (njx, njy) = (jl.nj[0][l], jl.nj[1][l]);
                let (tx, ty) = (-njy, njx);
                let ddn = (vrx * njx + vry * njy) * dt;
                let dds = (vrx * tx + vry * ty) * dt;
                let g1 = jl.gap[l] + ddn;
                let trial = jl.fs[l] - jl.ks_a[l] * dds;
                let f_n = -jl.kn_a[l] * g1;
                let area = 2.0 * jl.radius[l];
                let bonded = jl.bonded[l];
                let fails = (f_n <= -jl.ten[l] * area)
                    | (trial.abs() >= (jl.coh[l] + f_n / area * jl.tan_fa[l]) * area);
                out.scalar[l] = bonded & fails;
                // unbonded: open (no force), or Coulomb slip with dilation
                let open = g1 >= 0.0;
                let limit = jl.fric[l] * f_n;
                let slides = !bonded & !open & (trial.abs() > limit);
                let du = pick(
                    jl.ks_a[l] > 0.0,
                    (trial.abs() - limit) / jl.ks_a[l],
                    0.0,
                );
                let g_slid = g1 - du * jl.tan_da[l];
                let shut = !bonded & open;
                let f_n = pick(shut, 0.0, pick(slides, -jl.kn_a[l] * g_slid, f_n));
                let trial = pick(shut, 0.0, pick(slides, limit.copysign(trial), trial));
                diss[l] = pick(slides, 0.5 * (jl.fs[l].abs() + limit) * du, 0.0);
                slip[l] = slides;
                gap[l] = pick(slides, g_slid, g1);
                fs[l] = trial;
                fnorm[l] = f_n;
                let f = [f_n * njx + trial * tx, f_n * njy + trial * ty];
                out.f[0][l] = f[0];
                out.f[1][l] = f[1];
                let (t1, t2) = pair.moments(l, g.xc, f, 0.0);
                out.t1[l] = pick(centres, 0.0, t1);
                out.t2[l] = pick(centres, 0.0, t2);
            }
            let whole = !out.scalar.contains(&true);
            if whole {
                out.store_block::<AVX2>(&mut outs[start..start + LANES], wide);
            }
            for l in 0..LANES {
                let q = start + l;
                if out.scalar[l] {
                    scalar_joint(q, props, states, outs, brk, kin, dt, &mut r);
                    continue;
                }
                let st = &mut states[q];
                st.gap = gap[l];
                st.fn_ = fnorm[l];
                st.fs = fs[l];
                st.slip = slip[l];
                if !whole {
                    outs[q] = out.slot(l).into();
                }
                // an intact joint dissipates nothing and releases nothing: its parts gain +0
                // exactly, so they are left alone; an unbonded one adds its slip work
                if !jl.bonded[l] {
                    r.add(q, diss[l], 0.0, f64::NEG_INFINITY);
                }
            }
        }
        for q in full..n {
            scalar_joint(q, props, states, outs, brk, kin, dt, &mut r);
        }
        r.chunk()
    }
}

/// Properties and state of a smooth-joint block, one entry per lane.
#[derive(Default)]
struct JointLanes {
    nj: [[f64; LANES]; 2],
    kn_a: [f64; LANES],
    ks_a: [f64; LANES],
    radius: [f64; LANES],
    ten: [f64; LANES],
    coh: [f64; LANES],
    tan_fa: [f64; LANES],
    fric: [f64; LANES],
    tan_da: [f64; LANES],
    bonded: [bool; LANES],
    centres: [bool; LANES],
    gap: [f64; LANES],
    fs: [f64; LANES],
}

impl JointLanes {
    /// The gaps and shear forces of the block's joints `states` (`LANES` of them) through two
    /// 8 x 2 transposes of the `repr(C)` [`JointState`] records (gap, F_n, F_s first): single
    /// stores read back by the law's vector loads cannot be forwarded. Only where
    /// [`wide_lanes`] holds.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn set_states_wide(&mut self, states: &[JointState]) {
        use std::mem::offset_of;
        const {
            assert!(offset_of!(JointState, gap) == 0);
            assert!(offset_of!(JointState, fn_) == 8);
            assert!(offset_of!(JointState, fs) == 16);
        }
        let states = &states[..LANES];
        let rows = record_rows(states);
        // SAFETY: within the record (fn_ and fs, checked above)
        let shifted = unsafe { rows_at(rows, 1) };
        let mut unused = [0.0; LANES];
        let mut unused2 = [0.0; LANES];
        // SAFETY: `wide_lanes` held, so the processor has AVX-512F and DQ; each row points to
        // two f64s of a live `JointState`.
        unsafe {
            gather8x2(rows, [&mut self.gap, &mut unused]);
            gather8x2(shifted, [&mut unused2, &mut self.fs]);
        }
    }

    /// The properties of the block's joints `block` (`LANES` of them) in AVX-512 registers:
    /// (n_j, k_n A, k_s A) and (R, mu, tan dilation, tensile strength) through two 8 x 4
    /// transposes and (cohesion, tan friction angle) through one 8 x 2, instead of ten lanes'
    /// worth of single loads and inserts. Only where [`wide_lanes`] holds.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn set_props_wide(&mut self, block: &[JointProps]) {
        // JointProps is repr(C): i, j (8 bytes), then its ten f64s in this order
        const NJ: usize = std::mem::offset_of!(JointProps, nj) / 8;
        const RADIUS: usize = std::mem::offset_of!(JointProps, radius) / 8;
        const COH: usize = std::mem::offset_of!(JointProps, coh) / 8;
        const {
            assert!(std::mem::offset_of!(JointProps, nj) == 8);
            assert!(std::mem::offset_of!(JointProps, kn_a) == 24);
            assert!(std::mem::offset_of!(JointProps, ks_a) == 32);
            assert!(std::mem::offset_of!(JointProps, radius) == 40);
            assert!(std::mem::offset_of!(JointProps, fric) == 48);
            assert!(std::mem::offset_of!(JointProps, tan_da) == 56);
            assert!(std::mem::offset_of!(JointProps, ten) == 64);
            assert!(std::mem::offset_of!(JointProps, coh) == 72);
            assert!(std::mem::offset_of!(JointProps, tan_fa) == 80);
        }
        let block = &block[..LANES];
        let rows = record_rows(block);
        // SAFETY: within the record (the offsets are checked above)
        let at = |k: usize| unsafe { rows_at(rows, k) };
        let [nj0, nj1] = &mut self.nj;
        // SAFETY: `wide_lanes` held, so the processor has AVX-512F and DQ; each row points to
        // a live `JointProps` with four (two) f64s at these offsets.
        unsafe {
            gather8x4(at(NJ), [nj0, nj1, &mut self.kn_a, &mut self.ks_a]);
            gather8x4(
                at(RADIUS),
                [
                    &mut self.radius,
                    &mut self.fric,
                    &mut self.tan_da,
                    &mut self.ten,
                ],
            );
            gather8x2(at(COH), [&mut self.coh, &mut self.tan_fa]);
        }
    }
}

/// The scalar law on joint `q` of the chunk, with the force pass's bookkeeping.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn scalar_joint(
    q: usize,
    props: &[JointProps],
    states: &mut [JointState],
    outs: &mut [Slot],
    brk: &mut [f64],
    kin: &[Kin],
    dt: f64,
    r: &mut LaneAcc,
) {
    let pr = &props[q];
    let k = kin_pair(kin, pr.i, pr.j);
    let st = &mut states[q];
    let (slot, diss, broken) = joint_step_at(pr, st, &k, &k.geometry(), dt);
    outs[q] = slot.into();
    r.add(q, diss, broken, f64::NEG_INFINITY);
    if st.just_broke {
        brk[q] = broken;
        r.flag = true;
    }
}

// ---------------------------------------------------------------- linear contacts

avx2_dispatch! {
    /// One chunk of the linear-contact store (as [`bond_chunk`]; nothing breaks). `max_val`
    /// is the largest F_n/k_n - `limit` min(R_1, R_2) over the contacts in compression.
    fn linear_chunk / linear_chunk_avx2 / linear_chunk_avx512 / linear_chunk_body(
        cs: &mut [LinearContact],
        outs: &mut [Slot],
        kin: &[Kin],
        dt: f64,
        limit: f64,
    ) -> ChunkAcc {
        let mut r = LaneAcc::fresh();
        let n = cs.len();
        let mut pair = PairLanes::default();
        let wide = wide_lanes::<AVX2>();
        let mut out = LaneSlots::default();
        let mut diss = [0.0; LANES];
        let mut health = [0.0; LANES];
        // full blocks in lanes, then the short last block contact by contact
        let full = n - n % LANES;
        for start in (0..full).step_by(LANES) {
            let next = &cs[start + LANES..(start + 2 * LANES).min(n)];
            prefetch_ends(kin, next.iter().map(|c| (c.i, c.j)));
            let block = &mut cs[start..start + LANES];
            pair.set_block::<AVX2>(kin, wide, |l| (block[l].i, block[l].j));
            for l in 0..LANES {
                let c = &mut block[l];
                let g = pair.geometry(l);
                let (f, fn1, fs1, d, _) = linear_lane(c.kn, c.ks, c.fric, c.rgap, c.fn_, c.fs, &g, g.increments(dt));
                c.fn_ = fn1;
                c.fs = fs1;
                diss[l] = d;
                // `overlap_health` with a select: the quotient is computed in every lane
                let (r1, r2) = (pair.r1[l], pair.r2[l]);
                health[l] = pick(fn1 > 0.0, fn1 / c.kn - limit * r1.min(r2), f64::NEG_INFINITY);
                out.f[0][l] = f[0];
                out.f[1][l] = f[1];
                (out.t1[l], out.t2[l]) = pair.moments(l, g.xc, f, 0.0);
            }
            out.store_block::<AVX2>(&mut outs[start..start + LANES], wide);
            r.add_block(&diss, &health);
        }
        for q in full..n {
            let c = &mut cs[q];
            let k = kin_pair(kin, c.i, c.j);
            let (slot, d) = c.step_at(&k, &k.geometry(), dt);
            outs[q] = slot.into();
            r.add(q, d, 0.0, overlap_health(c, k.r1, k.r2, limit));
        }
        r.chunk()
    }
}

/// Health of a linear contact after its step: for a contact in compression its overlap
/// F_n/k_n beyond `limit` times the smaller radius (no extra square root); -inf otherwise.
#[inline(always)]
fn overlap_health(c: &LinearContact, r1: f64, r2: f64, limit: f64) -> f64 {
    if c.fn_ > 0.0 {
        c.fn_ / c.kn - limit * r1.min(r2)
    } else {
        f64::NEG_INFINITY
    }
}

// ---------------------------------------------------------------- motion

/// What the motion pass reads besides a chunk's own particles: the slots and incidence lists of
/// the last force pass, the constant particle properties and the step's constants.
pub(crate) struct MotionInput<'a> {
    pub(crate) slots: &'a [Slot],
    pub(crate) inc_start: &'a [u32],
    pub(crate) inc: &'a [u32],
    /// Every entry of `inc` is a slot index below this (the slot count when the lists were
    /// built); the fixed-trip sums read the slots unchecked only while `slots` holds as many.
    pub(crate) inc_slots: usize,
    pub(crate) mass: &'a [f64],
    pub(crate) inertia: &'a [f64],
    pub(crate) fixity: &'a [u8],
    pub(crate) radius: &'a [f64],
    pub(crate) x_ref: &'a [[f64; 2]],
    /// Positions at the last refresh of the computed linear contacts
    /// ([`crate::Engine::sleeping_linear`]); `None` when none sleeps.
    pub(crate) x_near: Option<&'a [[f64; 2]]>,
    /// Sum the resultants with a fixed trip count ([`resultants_fixed_avx`]) on the vector
    /// paths; the engine sets it on AVX-512 and, for AVX2, from [`FIXED_TRIP_MIN_PARTICLES`].
    /// The sums are the same either way.
    pub(crate) fixed_trip: bool,
    /// The damping takes the sign of the predicted velocity
    /// ([`crate::DampingVelocity::Predicted`]) instead of the half-step one.
    pub(crate) predicted: bool,
    pub(crate) dt: f64,
    pub(crate) alpha: f64,
}

avx2_dispatch! {
    /// One chunk of the motion pass: particles `first..first + x.len()` (at most [`STEP_CHUNK`]),
    /// whose positions, velocities, spins, resultants and packed kinematics are the slices given.
    /// Returns the chunk's damping work (`dissipated`), largest squared displacement since the last
    /// neighbour search (`max_val`) and since the last refresh of the computed linear contacts
    /// (`max_near`, 0 without [`MotionInput::x_near`]), and whether a value became non-finite
    /// (`flag`).
    ///
    /// The resultants are summed first (in incidence order, [`resultant`]), then the chunk's
    /// particles are integrated in loops with selects in place of branches, so that they compile
    /// to vector instructions across particles (the translations as one flat run of the 2n
    /// degrees of freedom); the motion is bit-identical to integrating particle by particle.
    /// The damping work and the displacement are reduced last, in [`MOTION_SUMS`] interleaved
    /// partial results (the k-th particle of the chunk into result k mod 4, its x, y and
    /// rotation work in that order), combined as (s_0 + s_1) + (s_2 + s_3): a fixed order, so
    /// the energy ledger is the same for any number of threads, without a chain of dependent
    /// additions through the whole chunk (three per particle, the pass's longest latency).
    fn motion_chunk / motion_chunk_avx2 / motion_chunk_avx512 / motion_chunk_body(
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
        // the chunk's incidence lists are one contiguous run, taken particle by particle
        let starts = &c.inc_start[first..=first + n];
        // the vector path reads FIXED_INC incidences for every particle, used or not
        let fixed = AVX2
            && c.fixed_trip
            && !c.slots.is_empty()
            && c.slots.len() >= c.inc_slots
            && c.inc.len() >= starts[n] as usize + FIXED_INC;
        if fixed {
            // SAFETY: AVX2 is true only after the processor was found to have it; `inc` holds
            // FIXED_INC entries past every list and each entry is a slot index below
            // `inc_slots` (the padding 0), so within `slots` (all checked above).
            #[cfg(target_arch = "x86_64")]
            unsafe {
                if isa() == Isa::Avx512 {
                    resultants_fixed_avx512(c.slots, c.inc, starts, force, torque)
                } else {
                    resultants_fixed_avx(c.slots, c.inc, starts, force, torque)
                }
            };
        } else {
            let mut rest = &c.inc[starts[0] as usize..starts[n] as usize];
            for (k, w) in starts.windows(2).enumerate() {
                let (mine, tail) = rest.split_at((w[1] - w[0]) as usize);
                (force[k], torque[k]) = resultant::<AVX2>(c.slots, mine);
                rest = tail;
            }
        }
        let mass = &c.mass[first..first + n];
        let inertia = &c.inertia[first..first + n];
        let fixity = &c.fixity[first..first + n];
        let radius = &c.radius[first..first + n];
        let x_ref = &c.x_ref[first..first + n];
        let (dt, alpha) = (c.dt, c.alpha);
        // damping work of x, y and rotation, and squared displacement, per particle
        let mut work_rot = [0.0f64; STEP_CHUNK];
        let mut d2s = [0.0f64; STEP_CHUNK];
        // the velocity whose sign the damping takes (`DampingVelocity`); the rotations'
        // prediction needs a division, so they get a loop of their own for each choice
        let predicted = c.predicted;
        let mut work_xy = [0.0f64; 2 * STEP_CHUNK];
        if wide_lanes::<AVX2>() {
            // AVX-512: particle by particle (as measured there before the flat run below)
            for k in 0..n {
                let free = fixity[k] & FIX_TRANSLATION == 0;
                let inv_m = 1.0 / mass[k];
                for d in 0..2 {
                    let (f, v0) = (force[k][d], v[k][d]);
                    let vs = pick(predicted, v0 + f * inv_m * dt, v0);
                    let fd = -alpha * f.abs() * sign(vs);
                    let v1 = v0 + (f + fd) * inv_m * dt;
                    work_xy[2 * k + d] = pick(free, fd * 0.5 * (v0 + v1) * dt, 0.0);
                    v[k][d] = pick(free, v1, v0);
                }
            }
        } else {
            // the translations as one flat run of 2n degrees of freedom (x, y of particle k at
            // 2k, 2k + 1), so that the loop runs across particles in vector registers (particle
            // by particle it compiled to scalar code with a branch on AVX2); the reciprocal
            // masses and the fixity flags are spread to both of a particle's entries first
            let mut inv_m2 = [0.0f64; 2 * STEP_CHUNK];
            let mut free2 = [false; 2 * STEP_CHUNK];
            for k in 0..n {
                let inv_m = 1.0 / mass[k];
                let free = fixity[k] & FIX_TRANSLATION == 0;
                inv_m2[2 * k] = inv_m;
                inv_m2[2 * k + 1] = inv_m;
                free2[2 * k] = free;
                free2[2 * k + 1] = free;
            }
            let vf = &mut v.as_flattened_mut()[..2 * n];
            let ff = &force.as_flattened()[..2 * n];
            let (inv_m2, free2) = (&inv_m2[..2 * n], &free2[..2 * n]);
            let work_xy = &mut work_xy[..2 * n];
            for j in 0..2 * n {
                let (f, v0, inv_m, free) = (ff[j], vf[j], inv_m2[j], free2[j]);
                let vs = pick(predicted, v0 + f * inv_m * dt, v0);
                let fd = -alpha * f.abs() * sign_select(vs);
                let v1 = v0 + (f + fd) * inv_m * dt;
                work_xy[j] = pick(free, fd * 0.5 * (v0 + v1) * dt, 0.0);
                vf[j] = pick(free, v1, v0);
            }
        }
        macro_rules! rotations {
            ($ws:expr) => {
                for k in 0..n {
                    let spins = fixity[k] & FIX_ROTATION == 0;
                    let (t, w0) = (torque[k], w[k]);
                    let td = -alpha * t.abs() * sign($ws(k, t, w0));
                    let w1 = w0 + (t + td) / inertia[k] * dt;
                    work_rot[k] = pick(spins, td * 0.5 * (w0 + w1) * dt, 0.0);
                    w[k] = pick(spins, w1, w0);
                }
            };
        }
        if predicted {
            rotations!(|k: usize, t: f64, w0: f64| w0 + t / inertia[k] * dt);
        } else {
            rotations!(|_, _, w0: f64| w0);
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
        let mut max_near: f64 = 0.0;
        if let Some(x_near) = c.x_near {
            let x_near = &x_near[first..first + n];
            for k in 0..n {
                let dx = x[k][0] - x_near[k][0];
                let dy = x[k][1] - x_near[k][1];
                max_near = max_near.max(dx * dx + dy * dy);
            }
        }
        // the force pass reads the new kinematics from here
        // (field by field: building a whole `Kin` first went through the stack, and reading
        // it back as one 32-byte load stalled on the two 16-byte stores before it)
        for k in 0..n {
            let out = &mut kin[k];
            out.x = x[k];
            out.v = v[k];
            out.w = w[k];
            out.r = radius[k];
        }
        // reductions in a fixed order, four partial sums wide (see `motion_chunk`); a fixed
        // degree of freedom and the zeros past `n` subtract 0 (x - 0 = x exactly) and the
        // zeros past `n` do not raise the maximum (d2 >= 0)
        let mut damp = [0.0f64; MOTION_SUMS];
        let mut max_d2 = [0.0f64; MOTION_SUMS];
        for q in (0..n).step_by(MOTION_SUMS) {
            for l in 0..MOTION_SUMS {
                damp[l] -= work_xy[2 * (q + l)];
                damp[l] -= work_xy[2 * (q + l) + 1];
                damp[l] -= work_rot[q + l];
                max_d2[l] = max_d2[l].max(d2s[q + l]);
            }
        }
        ChunkAcc {
            dissipated: (damp[0] + damp[1]) + (damp[2] + damp[3]),
            broken: 0.0,
            max_val: max_d2[0].max(max_d2[1]).max(max_d2[2].max(max_d2[3])),
            max_near,
            flag: bad,
        }
    }

}

/// Resultant force and moment on one particle from the slots of its incidence list `inc`
/// (slot index << 1 | end), summed in list order: end 2 (bit set) receives +f and t2, end 1
/// receives -f and t1. With `AVX2` (only inside the `_avx2` and `_avx512` functions) each slot is
/// one aligned four-wide load, its end's moment is moved into the third entry and the force's sign
/// flipped in registers, and the row is added with one four-wide addition; the entries are
/// summed in the same order, so the sums are bit for bit the scalar ones.
#[inline(always)]
pub(crate) fn resultant<const AVX2: bool>(slots: &[Slot], inc: &[u32]) -> ([f64; 2], f64) {
    #[cfg(target_arch = "x86_64")]
    if AVX2 {
        // SAFETY: AVX2 is true only after the processor was found to have it.
        return unsafe { resultant_avx(slots, inc) };
    }
    let mut f = [0.0; 2];
    let mut t = 0.0;
    for &e in inc {
        let s = &slots[(e >> 1) as usize];
        let end2 = (e & 1) as usize;
        // end 1 receives -f: the sign bit flipped (exactly f - s.f), without a select
        let flip = ((end2 ^ 1) as u64) << 63;
        let sf = s.f();
        f[0] += f64::from_bits(sf[0].to_bits() ^ flip);
        f[1] += f64::from_bits(sf[1].to_bits() ^ flip);
        t += pick(end2 == 1, s.t2(), s.t1());
    }
    (f, t)
}

/// [`resultant`] in AVX registers: per incidence one aligned load of the slot, an in-lane
/// permute that puts t_1 (end 1) or t_2 (end 2) third, a sign flip of the force for end 1,
/// and one four-wide addition (the fourth entry is not used).
///
/// # Safety
/// The processor must have AVX.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
#[inline]
unsafe fn resultant_avx(slots: &[Slot], inc: &[u32]) -> ([f64; 2], f64) {
    use std::arch::x86_64::*;
    let mut acc = _mm256_setzero_pd();
    for &e in inc {
        let s = &slots[(e >> 1) as usize];
        let end2 = (e & 1) as usize;
        // SAFETY: `Slot` and the rows of `PICK_T` and `SIGN` are four 8-byte values aligned
        // to 32 bytes.
        let (row, pick_t, sign) = unsafe {
            (
                _mm256_load_pd(s.values.as_ptr()),
                _mm256_load_si256(RESULTANT_PICK_T.0[end2].as_ptr() as *const __m256i),
                _mm256_load_pd(RESULTANT_SIGN.0[end2].as_ptr()),
            )
        };
        acc = _mm256_add_pd(acc, _mm256_xor_pd(_mm256_permutevar_pd(row, pick_t), sign));
    }
    let mut out = [0.0f64; 4];
    // SAFETY: `out` holds four f64.
    unsafe { _mm256_storeu_pd(out.as_mut_ptr(), acc) };
    ([out[0], out[1]], out[2])
}

/// Incidences that [`resultants_fixed_avx`] reads for every particle, used or not. Most
/// particles of a dense bonded packing have 3 to 6 computed contacts (the study's bench
/// specimen: 12 %, 38 %, 40 % and 9 %); 5 measured the same as 6 there.
pub(crate) const FIXED_INC: usize = 6;

/// Fewest particles for which the motion pass sums with a fixed trip count on the AVX2 path
/// ([`resultants_fixed_avx`]; the AVX-512 path always does, [`resultants_fixed_avx512`]).
/// Measured on the development machine (docs/benchmarks.md) with the grain-based specimens of
/// `bench_core` on 2 threads, the AVX version (five loads per incidence) against the loop over
/// the list: 3 % faster at 14,204 and 56,722 particles, but 5 % slower at 7,253 and 6 % at
/// 3,553, where the loop's exits are predicted well enough and the padded reads cost more than
/// they save. The AVX-512 version (three loads) was 3 % faster at 7,253 particles and as fast
/// at 3,553 on 2 threads, 4-13 % faster on 1.
pub(crate) const FIXED_TRIP_MIN_PARTICLES: usize = 12_000;

/// The loop shared by [`resultants_fixed_avx`] and [`resultants_fixed_avx512`]: for each
/// particle `k` of a chunk, over its incidences `inc[starts[k]..starts[k + 1]]`, with a fixed
/// trip count. The first [`FIXED_INC`] entries are always read, and `add(acc, e, used)` adds
/// entry `e`'s row if `used` and leaves the sum as it is otherwise (bit for bit); a longer list
/// adds its rest afterwards, in order. So no loop exit depends on the list's length, which
/// varies from particle to particle (3 to 6 mostly) and would cost a mispredicted branch per
/// particle. The resultants go to `force[k]` and `torque[k]`.
///
/// # Safety
/// The processor must have AVX; `inc` must hold at least `starts[k] + max(n_k, FIXED_INC)`
/// entries for every particle.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn fixed_trip_sums(
    inc: &[u32],
    starts: &[u32],
    force: &mut [[f64; 2]],
    torque: &mut [f64],
    add: impl Fn(std::arch::x86_64::__m256d, u32, bool) -> std::arch::x86_64::__m256d,
) {
    use std::arch::x86_64::*;
    for (k, w) in starts.windows(2).enumerate() {
        let (s0, cnt) = (w[0] as usize, (w[1] - w[0]) as usize);
        // SAFETY: AVX is there (the caller); the entries exist (the caller)
        unsafe {
            let mut acc = _mm256_setzero_pd();
            for m in 0..FIXED_INC {
                acc = add(acc, *inc.get_unchecked(s0 + m), m < cnt);
            }
            for m in FIXED_INC..cnt {
                acc = add(acc, *inc.get_unchecked(s0 + m), true);
            }
            _mm_storeu_pd(force[k].as_mut_ptr(), _mm256_castpd256_pd128(acc));
            torque[k] = _mm_cvtsd_f64(_mm256_extractf128_pd(acc, 1));
        }
    }
}

/// [`resultant_avx`] for each particle of a chunk with a fixed trip count
/// ([`fixed_trip_sums`]): an entry past the list is masked to +0.0 before it is added (the sum
/// starts at +0.0 and so is never -0.0: adding +0.0 changes no bit).
///
/// # Safety
/// The processor must have AVX; `inc` as for [`fixed_trip_sums`], each entry a slot index
/// (shifted, with its end bit) within `slots`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
#[inline]
unsafe fn resultants_fixed_avx(
    slots: &[Slot],
    inc: &[u32],
    starts: &[u32],
    force: &mut [[f64; 2]],
    torque: &mut [f64],
) {
    use std::arch::x86_64::*;
    let add = |acc: __m256d, e: u32, used: bool| {
        let end2 = (e & 1) as usize;
        // SAFETY: the slot exists (the caller); the tables are four 8-byte values aligned to
        // 32 bytes; AVX is there.
        unsafe {
            let row = _mm256_load_pd(slots.get_unchecked((e >> 1) as usize).values.as_ptr());
            let pick_t = _mm256_load_si256(RESULTANT_PICK_T.0[end2].as_ptr() as *const __m256i);
            let sign = _mm256_load_pd(RESULTANT_SIGN.0[end2].as_ptr());
            let keep = _mm256_load_pd(RESULTANT_KEEP.0[used as usize].as_ptr() as *const f64);
            let term = _mm256_xor_pd(_mm256_permutevar_pd(row, pick_t), sign);
            _mm256_add_pd(acc, _mm256_and_pd(term, keep))
        }
    };
    // SAFETY: as the caller guarantees
    unsafe { fixed_trip_sums(inc, starts, force, torque, add) }
}

/// [`resultants_fixed_avx`] with AVX-512 masks and a two-source permute: the row and its
/// force-negated copy (-f, t_1, t_2) go through one permute that picks (f, t_2) for end 2 or
/// (-f, t_1) for end 1, and a masked addition leaves the sum as it is for the entries past the
/// list. Per incidence three loads (entry, slot, permute control) instead of five: the load
/// ports are the loop's busiest units.
///
/// # Safety
/// As [`resultants_fixed_avx`], and the processor must have AVX-512F and VL.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2,avx512f,avx512vl")]
#[inline]
unsafe fn resultants_fixed_avx512(
    slots: &[Slot],
    inc: &[u32],
    starts: &[u32],
    force: &mut [[f64; 2]],
    torque: &mut [f64],
) {
    use std::arch::x86_64::*;
    // entries 0 and 1 of the row negated (the force of end 1), 2 and 3 kept
    let neg = _mm256_set_pd(0.0, 0.0, -0.0, -0.0);
    let add = |acc: __m256d, e: u32, used: bool| {
        let end2 = (e & 1) as usize;
        // SAFETY: the slot exists (the caller); the table rows are four 8-byte values
        // aligned to 32 bytes; AVX-512F and VL are there.
        unsafe {
            let row = _mm256_load_pd(slots.get_unchecked((e >> 1) as usize).values.as_ptr());
            let idx = _mm256_load_si256(RESULTANT_PERMUTE2.0[end2].as_ptr() as *const __m256i);
            let term = _mm256_permutex2var_pd(row, idx, _mm256_xor_pd(row, neg));
            let keep: __mmask8 = if used { 0xF } else { 0 };
            _mm256_mask_add_pd(acc, keep, acc, term)
        }
    };
    // SAFETY: as the caller guarantees
    unsafe { fixed_trip_sums(inc, starts, force, torque, add) }
}

/// The permute of [`resultants_fixed_avx512`] over (row, negated row), indices 0-3 and 4-7:
/// end 1 takes (-f_x, -f_y, t_1), end 2 (f_x, f_y, t_2); the fourth entry is not used.
static RESULTANT_PERMUTE2: Aligned4<i64> = Aligned4([[4, 5, 2, 2], [0, 1, 3, 3]]);

/// The masks of [`resultants_fixed_avx`]: an entry past the list (index 0) is cleared to +0.0,
/// one inside it (index 1) kept.
static RESULTANT_KEEP: Aligned4<u64> = Aligned4([[0; 4], [u64::MAX; 4]]);

/// Rows of four 8-byte values aligned to 32 bytes, for aligned vector loads.
#[repr(C, align(32))]
struct Aligned4<T>([[T; 4]; 2]);

/// The in-lane permute of [`resultant_avx`] for end 1 and end 2: `_mm256_permutevar_pd` picks
/// within each 128-bit half by bit 1 of each index, so entries 0 and 1 keep f_x, f_y and
/// entry 2 takes t_1 (index 0) or t_2 (index 2).
static RESULTANT_PICK_T: Aligned4<i64> = Aligned4([[0, 2, 0, 0], [0, 2, 2, 2]]);

/// The sign mask of [`resultant_avx`]: end 1 receives -f, end 2 +f.
static RESULTANT_SIGN: Aligned4<f64> = Aligned4([[-0.0, -0.0, 0.0, 0.0], [0.0; 4]]);

/// Partial sums of the motion pass's reductions ([`motion_chunk`]); [`STEP_CHUNK`] is a
/// multiple of it, so the zeroed tail of the chunk's work arrays pads the last group.
pub(crate) const MOTION_SUMS: usize = 4;
const _: () = assert!(STEP_CHUNK.is_multiple_of(MOTION_SUMS));

/// sign(v): 1, -1 or 0.
#[inline(always)]
fn sign(v: f64) -> f64 {
    ((v > 0.0) as i32 - (v < 0.0) as i32) as f64
}

/// [`sign`] by two selects (the same values), which the flat translation loop of
/// [`motion_chunk`] turns into blends on AVX2.
#[inline(always)]
fn sign_select(v: f64) -> f64 {
    pick(v > 0.0, 1.0, pick(v < 0.0, -1.0, 0.0))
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

    /// `np` particles on a 2 mm grid with random velocities, spins and radii, two of them at
    /// the same place.
    fn random_kin(rng: &mut Rng, np: usize) -> Vec<Kin> {
        let mut kin: Vec<Kin> = (0..np)
            .map(|p| Kin {
                x: [(p % 20) as f64 * 2e-3, (p / 20) as f64 * 2e-3],
                v: [0.05 * rng.sym(), 0.05 * rng.sym()],
                w: 20.0 * rng.sym(),
                r: 1e-3 * (0.8 + 0.4 * rng.next()),
            })
            .collect();
        kin[1].x = kin[0].x;
        kin
    }

    /// Ends of contact `c`: the coincident pair first, then random distinct particles.
    fn random_ends(rng: &mut Rng, np: usize, c: usize) -> (u32, u32) {
        if c == 0 {
            return (0, 1);
        }
        let i = (rng.next() * np as f64) as u32 % np as u32;
        let j = (rng.next() * np as f64) as u32 % np as u32;
        (i, if j == i { (j + 1) % np as u32 } else { j })
    }

    /// Current gap of contact (i, j).
    fn gap_of(kin: &[Kin], i: u32, j: u32) -> f64 {
        let (a, c) = (kin[i as usize], kin[j as usize]);
        ((a.x[0] - c.x[0]).powi(2) + (a.x[1] - c.x[1]).powi(2)).sqrt() - a.r - c.r
    }

    fn acc_bits(a: &ChunkAcc) -> ([u64; 3], bool) {
        (
            [a.dissipated, a.broken, a.max_val].map(f64::to_bits),
            a.flag,
        )
    }

    fn slot_bits(o: &Slot) -> [u64; 4] {
        o.values.map(f64::to_bits)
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
        // every constant differs between the classes, and the tensile strength and the
        // cohesion differ within each finite class, so that a mixed block whose lanes read
        // a wrong field of their class changes a state or a failure
        let medium = BondMaterial {
            pb_emod: 55e9,
            pb_kratio: 1.2,
            pb_ten: 35e6,
            pb_coh: 12e6,
            pb_fa: 20.0,
            pb_rmul: 0.9,
            pb_mcf: 0.7,
        };
        vec![
            BondClass::new(30e9, 2.0, 0.5, &weak),
            BondClass::new(50e9, 1.5, 0.0, &strong),
            BondClass::new(35e9, 0.0, 0.8, &medium),
        ]
    }

    /// Random bonds near contact, some far into tension or compression, some slipping, some
    /// failing, some broken, some activating, one with coincident centres: the lane path must
    /// give exactly the scalar law's states, slots and sums.
    #[test]
    fn bond_lanes_match_the_scalar_law() {
        // every compiled version of the kernel against the plain one
        isa_cap::each(|_| bond_lanes_match_the_scalar_law_once());
    }

    fn bond_lanes_match_the_scalar_law_once() {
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
                // blocks of eight bonds in fours: two of one class, one mixed, one of the
                // same class again (its constants broadcast anew after the mixed block), then
                // the next class
                class: if (b / 8) % 4 == 2 {
                    b % 3
                } else {
                    (b / 32) % 3
                } as u32,
                rgap,
                q: crate::contact::pbond::radius_reciprocal(a.r, c.r),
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
            let mut o_lane = vec![Slot::default(); nb];
            let mut o_ref = vec![Slot::default(); nb];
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
                let b = bond_chunk_body::<false>(
                    &props[lo..hi],
                    &mut states.clone()[lo..hi],
                    &mut vec![Slot::default(); nb][lo..hi],
                    &mut vec![0.0; nb][lo..hi],
                    &kin,
                    &classes,
                    dt,
                    limit,
                );
                let mut r = LaneAcc::fresh();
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
                let r = r.chunk();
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
                assert_eq!(slot_bits(&o_lane[q]), slot_bits(&o_ref[q]), "bond {q} slot");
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

    /// Bonded joints in tension, compression and shear, some failing either way, some
    /// unbonded (open or sliding): the lane path must give exactly the scalar law's results.
    #[test]
    fn joint_lanes_match_the_scalar_law() {
        // every compiled version of the kernel against the plain one
        isa_cap::each(|_| joint_lanes_match_the_scalar_law_once());
    }

    fn joint_lanes_match_the_scalar_law_once() {
        use crate::contact::sjoint::{JointKinematics, JointMaterial};
        let mut rng = Rng(0x2545_f491_4f6c_dd1d);
        let np = 300;
        let kin = random_kin(&mut rng, np);
        let n = 1003;
        let mut props = Vec::new();
        let mut states = Vec::new();
        for c in 0..n {
            let (i, j) = random_ends(&mut rng, np, c);
            let m = JointMaterial {
                sj_kn: 2e13,
                sj_ks: [2e13, 0.0][c % 2],
                sj_fric: 0.5,
                sj_da: 5.0,
                sj_ten: 10e6,
                sj_coh: 20e6,
                sj_fa: 30.0,
                sj_rmul: 1.0,
                bonded: true,
                kinematics: if c % 3 == 1 {
                    JointKinematics::Centres
                } else {
                    JointKinematics::ContactPoint
                },
            };
            let angle = 6.3 * rng.next();
            let (r1, r2) = (kin[i as usize].r, kin[j as usize].r);
            props.push(JointProps::new(
                i,
                j,
                r1,
                r2,
                [1.0, 0.0],
                [angle.cos(), angle.sin()],
                &m,
            ));
            let area = 2.0 * props[c].radius;
            // contacts 512..576 (eight whole blocks): bonded and far from failure, so that
            // their blocks go through the lanes whole
            let calm = (512..576).contains(&c);
            let gap = [8e-7, 1e-9][calm as usize] * rng.sym();
            states.push(JointState {
                gap,
                fn_: -props[c].kn_a * gap,
                fs: [30e6, 1e5][calm as usize] * area * rng.sym(),
                status: if c % 7 == 3 && !calm {
                    BondStatus::BrokenTension
                } else {
                    BondStatus::Bonded
                },
                just_broke: false,
                slip: c % 5 == 0,
            });
        }
        let dt = 1e-7;
        let mut lane = states.clone();
        let mut reference = states.clone();
        let (mut o_lane, mut o_ref) = (vec![Slot::default(); n], vec![Slot::default(); n]);
        let (mut b_lane, mut b_ref) = (vec![0.0; n], vec![0.0; n]);
        for lo in (0..n).step_by(256) {
            let hi = (lo + 256).min(n);
            let r = lo..hi;
            let a = joint_chunk(
                &props[r.clone()],
                &mut lane[r.clone()],
                &mut o_lane[r.clone()],
                &mut b_lane[r.clone()],
                &kin,
                dt,
            );
            let b = joint_chunk_body::<false>(
                &props[r.clone()],
                &mut states.clone()[r.clone()],
                &mut vec![Slot::default(); n][r.clone()],
                &mut vec![0.0; n][r.clone()],
                &kin,
                dt,
            );
            let mut acc = LaneAcc::fresh();
            for q in 0..hi - lo {
                scalar_joint(
                    q,
                    &props[r.clone()],
                    &mut reference[r.clone()],
                    &mut o_ref[r.clone()],
                    &mut b_ref[r.clone()],
                    &kin,
                    dt,
                    &mut acc,
                );
            }
            let acc = acc.chunk();
            assert_eq!(acc_bits(&a), acc_bits(&acc));
            assert_eq!(acc_bits(&b), acc_bits(&acc));
        }
        let bits = |s: &JointState| {
            (
                [s.gap, s.fn_, s.fs].map(f64::to_bits),
                s.status,
                s.just_broke,
                s.slip,
            )
        };
        for q in 0..n {
            assert_eq!(bits(&lane[q]), bits(&reference[q]), "joint {q}");
            assert_eq!(slot_bits(&o_lane[q]), slot_bits(&o_ref[q]), "joint {q}");
            assert_eq!(b_lane[q].to_bits(), b_ref[q].to_bits());
        }
        let count = |status| {
            reference
                .iter()
                .zip(&states)
                .filter(|(s, s0)| {
                    s.just_broke && s.status == status && s0.status == BondStatus::Bonded
                })
                .count()
        };
        let (tension, shear) = (
            count(BondStatus::BrokenTension),
            count(BondStatus::BrokenShear),
        );
        let intact = reference
            .iter()
            .filter(|s| s.status == BondStatus::Bonded)
            .count();
        let sliding = reference.iter().filter(|s| s.slip).count();
        assert!(
            tension > 10 && shear > 10 && intact > 100 && sliding > 10,
            "{tension} {shear} {intact} {sliding}"
        );
    }

    /// Linear contacts apart, touching, just touching (activation correction) and sliding.
    #[test]
    fn linear_lanes_match_the_scalar_law() {
        // every compiled version of the kernel against the plain one
        isa_cap::each(|_| linear_lanes_match_the_scalar_law_once());
    }

    fn linear_lanes_match_the_scalar_law_once() {
        let mut rng = Rng(0x1234_5678_9abc_def1);
        let np = 300;
        let kin = random_kin(&mut rng, np);
        let n = 1005;
        let contacts: Vec<LinearContact> = (0..n)
            .map(|c| {
                let (i, j) = random_ends(&mut rng, np, c);
                let kn = 1e8 * (1.0 + rng.next());
                let rgap = gap_of(&kin, i, j) + 2e-6 * rng.sym();
                LinearContact {
                    i,
                    j,
                    kn,
                    ks: [kn / 2.0, 0.0][c % 2],
                    fric: [0.5, 0.0, 0.3][c % 3],
                    rgap,
                    fn_: if c % 4 == 0 { 0.0 } else { 200.0 * rng.next() },
                    fs: 100.0 * rng.sym(),
                }
            })
            .collect();
        let dt = 1e-7;
        let limit = 0.5;
        let mut lane = contacts.clone();
        let mut reference = contacts.clone();
        let (mut o_lane, mut o_ref) = (vec![Slot::default(); n], vec![Slot::default(); n]);
        for lo in (0..n).step_by(256) {
            let hi = (lo + 256).min(n);
            let a = linear_chunk(&mut lane[lo..hi], &mut o_lane[lo..hi], &kin, dt, limit);
            let b = linear_chunk_body::<false>(
                &mut contacts.clone()[lo..hi],
                &mut vec![Slot::default(); n][lo..hi],
                &kin,
                dt,
                limit,
            );
            // contact q of the chunk into part q mod LANES, the parts summed as a tree
            let mut parts = [0.0f64; LANES];
            let mut worst = f64::NEG_INFINITY;
            for q in lo..hi {
                let c = &mut reference[q];
                let k = kin_pair(&kin, c.i, c.j);
                let (slot, d) = c.step(&k, dt);
                o_ref[q] = slot.into();
                parts[(q - lo) % LANES] += d;
                if c.fn_ > 0.0 {
                    worst = worst.max(c.fn_ / c.kn - limit * k.r1.min(k.r2));
                }
            }
            let p = parts;
            let acc = ChunkAcc {
                dissipated: ((p[0] + p[1]) + (p[2] + p[3])) + ((p[4] + p[5]) + (p[6] + p[7])),
                broken: 0.0,
                max_val: worst,
                max_near: 0.0,
                flag: false,
            };
            assert_eq!(acc_bits(&a), acc_bits(&acc));
            assert_eq!(acc_bits(&b), acc_bits(&acc));
        }
        for q in 0..n {
            assert_eq!(
                [lane[q].fn_, lane[q].fs].map(f64::to_bits),
                [reference[q].fn_, reference[q].fs].map(f64::to_bits),
                "contact {q}"
            );
            assert_eq!(slot_bits(&o_lane[q]), slot_bits(&o_ref[q]), "contact {q}");
        }
        let apart = reference.iter().filter(|c| c.fn_ == 0.0).count();
        let sliding = reference
            .iter()
            .filter(|c| c.fn_ > 0.0 && c.fric > 0.0 && c.fs.abs() == c.fric * c.fn_)
            .count();
        assert!(
            apart > 100 && apart < n - 100 && sliding > 10,
            "{apart} {sliding}"
        );
    }

    /// The motion pass of a chunk against particle-by-particle integration (the formulas of
    /// the engine docs), with free, translation-fixed, rotation-fixed and fixed particles.
    #[test]
    fn motion_lanes_match_particle_by_particle() {
        // every compiled version of the kernel against the plain one, with both ways of
        // summing the resultants
        for fixed_trip in [false, true] {
            isa_cap::each(|_| motion_lanes_match_particle_by_particle_once(fixed_trip, false));
        }
        // the damping's sign from the predicted velocity (`DampingVelocity::Predicted`)
        isa_cap::each(|_| motion_lanes_match_particle_by_particle_once(true, true));
    }

    fn motion_lanes_match_particle_by_particle_once(fixed_trip: bool, predicted: bool) {
        let mut rng = Rng(0x0bad_cafe_f00d_beef);
        let np = 603;
        let ns = 2000;
        let forces: Vec<SlotForce> = (0..ns)
            .map(|_| SlotForce {
                f: [rng.sym(), rng.sym()],
                t1: 1e-3 * rng.sym(),
                t2: 1e-3 * rng.sym(),
            })
            .collect();
        let slots: Vec<Slot> = forces.iter().map(|&s| s.into()).collect();
        let mut inc_start = vec![0u32];
        let mut inc = Vec::new();
        for p in 0..np {
            for _ in 0..p % 9 {
                inc.push(
                    ((rng.next() * ns as f64) as u32 % ns as u32) << 1 | (rng.next() < 0.5) as u32,
                );
            }
            inc_start.push(inc.len() as u32);
        }
        // the padding the engine leaves for the vector path's fixed trip count (0 to 8
        // incidences per particle: lists shorter and longer than FIXED_INC)
        inc.extend([0; FIXED_INC]);
        let mass: Vec<f64> = (0..np).map(|_| 1e-3 * (1.0 + rng.next())).collect();
        let inertia: Vec<f64> = mass.iter().map(|m| 0.5 * m * 1e-6).collect();
        let fixity: Vec<u8> = (0..np).map(|p| (p % 4) as u8).collect();
        let radius: Vec<f64> = (0..np).map(|_| 1e-3 * (1.0 + rng.next())).collect();
        let x_ref: Vec<[f64; 2]> = (0..np).map(|_| [rng.sym(), rng.sym()]).collect();
        let x0: Vec<[f64; 2]> = x_ref
            .iter()
            .map(|x| [x[0] + 1e-4 * rng.sym(), x[1]])
            .collect();
        // some velocities exactly zero, to cover sign(0)
        let v0: Vec<[f64; 2]> = (0..np)
            .map(|p| {
                if p % 5 == 0 {
                    [0.0, rng.sym()]
                } else {
                    [rng.sym(), rng.sym()]
                }
            })
            .collect();
        let w0: Vec<f64> = (0..np)
            .map(|p| if p % 7 == 0 { 0.0 } else { 10.0 * rng.sym() })
            .collect();
        // with the predicted velocity, a step long enough that F dt / m often outweighs v
        let (dt, alpha) = (if predicted { 1e-3 } else { 1e-6 }, 0.7);
        let input = MotionInput {
            slots: &slots,
            inc_start: &inc_start,
            inc: &inc,
            inc_slots: ns,
            mass: &mass,
            inertia: &inertia,
            fixity: &fixity,
            radius: &radius,
            x_ref: &x_ref,
            x_near: None,
            fixed_trip,
            predicted,
            dt,
            alpha,
        };
        let (mut x, mut v, mut w) = (x0.clone(), v0.clone(), w0.clone());
        let mut force = vec![[0.0; 2]; np];
        let mut torque = vec![0.0; np];
        let mut kin = vec![Kin::default(); np];
        let mut accs = Vec::new();
        for lo in (0..np).step_by(STEP_CHUNK) {
            let hi = (lo + STEP_CHUNK).min(np);
            accs.push(motion_chunk(
                lo,
                &mut x[lo..hi],
                &mut v[lo..hi],
                &mut w[lo..hi],
                &mut force[lo..hi],
                &mut torque[lo..hi],
                &mut kin[lo..hi],
                &input,
            ));
        }
        // the plain build (SSE2) gives the same bits as the one the processor picked
        let (mut x2, mut v2, mut w2) = (x0.clone(), v0.clone(), w0.clone());
        let (mut force2, mut torque2) = (vec![[0.0; 2]; np], vec![0.0; np]);
        let mut kin2 = vec![Kin::default(); np];
        for (c, lo) in (0..np).step_by(STEP_CHUNK).enumerate() {
            let hi = (lo + STEP_CHUNK).min(np);
            let a = motion_chunk_body::<false>(
                lo,
                &mut x2[lo..hi],
                &mut v2[lo..hi],
                &mut w2[lo..hi],
                &mut force2[lo..hi],
                &mut torque2[lo..hi],
                &mut kin2[lo..hi],
                &input,
            );
            assert_eq!(acc_bits(&a), acc_bits(&accs[c]));
        }
        let flat = |x: &[[f64; 2]], v: &[[f64; 2]], w: &[f64]| -> Vec<u64> {
            x.iter()
                .chain(v)
                .flatten()
                .chain(w)
                .map(|a| a.to_bits())
                .collect()
        };
        assert_eq!(flat(&x2, &v2, &w2), flat(&x, &v, &w));
        assert_eq!(flat(&force2, &[], &torque2), flat(&force, &[], &torque));
        // particle by particle
        let sgn = |a: f64| {
            if a > 0.0 {
                1.0
            } else if a < 0.0 {
                -1.0
            } else {
                0.0
            }
        };
        // degrees of freedom whose predicted velocity has another sign than the half-step one
        let mut flipped = 0;
        for (c, lo) in (0..np).step_by(STEP_CHUNK).enumerate() {
            // the damping work in four partial sums, particle k of the chunk into sum k mod 4
            let mut sums = [0.0f64; MOTION_SUMS];
            let mut max_d2: f64 = 0.0;
            for i in lo..(lo + STEP_CHUNK).min(np) {
                let work = &mut sums[(i - lo) % MOTION_SUMS];
                let mut f = [0.0; 2];
                let mut t = 0.0;
                for &e in &inc[inc_start[i] as usize..inc_start[i + 1] as usize] {
                    let s = &forces[(e >> 1) as usize];
                    let sign = if e & 1 == 1 { 1.0 } else { -1.0 };
                    f[0] += sign * s.f[0];
                    f[1] += sign * s.f[1];
                    t += if e & 1 == 1 { s.t2 } else { s.t1 };
                }
                assert_eq!(
                    [force[i][0], force[i][1], torque[i]].map(f64::to_bits),
                    [f[0], f[1], t].map(f64::to_bits)
                );
                let mut vi = v0[i];
                if fixity[i] & FIX_TRANSLATION == 0 {
                    for d in 0..2 {
                        let vs = if predicted {
                            vi[d] + f[d] * (1.0 / mass[i]) * dt
                        } else {
                            vi[d]
                        };
                        flipped += (sgn(vs) != sgn(vi[d])) as usize;
                        let fd = -alpha * f[d].abs() * sgn(vs);
                        let v1 = vi[d] + (f[d] + fd) * (1.0 / mass[i]) * dt;
                        *work -= fd * 0.5 * (vi[d] + v1) * dt;
                        vi[d] = v1;
                    }
                }
                let mut wi = w0[i];
                if fixity[i] & FIX_ROTATION == 0 {
                    let ws = if predicted {
                        wi + t / inertia[i] * dt
                    } else {
                        wi
                    };
                    flipped += (sgn(ws) != sgn(wi)) as usize;
                    let td = -alpha * t.abs() * sgn(ws);
                    let w1 = wi + (t + td) / inertia[i] * dt;
                    *work -= td * 0.5 * (wi + w1) * dt;
                    wi = w1;
                }
                let xi = [x0[i][0] + vi[0] * dt, x0[i][1] + vi[1] * dt];
                let (dx, dy) = (xi[0] - x_ref[i][0], xi[1] - x_ref[i][1]);
                max_d2 = max_d2.max(dx * dx + dy * dy);
                let got = [x[i][0], x[i][1], v[i][0], v[i][1], w[i]];
                let want = [xi[0], xi[1], vi[0], vi[1], wi];
                assert_eq!(
                    got.map(f64::to_bits),
                    want.map(f64::to_bits),
                    "particle {i}"
                );
                let k = kin[i];
                assert_eq!(
                    [k.x[0], k.x[1], k.v[0], k.v[1], k.w, k.r].map(f64::to_bits),
                    [xi[0], xi[1], vi[0], vi[1], wi, radius[i]].map(f64::to_bits)
                );
            }
            let work = (sums[0] + sums[1]) + (sums[2] + sums[3]);
            assert_eq!(accs[c].dissipated.to_bits(), work.to_bits());
            assert_eq!(accs[c].max_val.to_bits(), max_d2.to_bits());
            assert!(!accs[c].flag);
        }
        if predicted {
            assert!(flipped > 200, "only {flipped} signs flipped");
        }
        // a non-finite velocity is reported
        let mut bad_v = v0.clone();
        bad_v[3] = [f64::NAN, 0.0];
        let a = motion_chunk(
            0,
            &mut x0.clone()[..256],
            &mut bad_v[..256],
            &mut w0.clone()[..256],
            &mut force[..256],
            &mut torque[..256],
            &mut kin[..256],
            &input,
        );
        assert!(a.flag);
    }
}
