//! Geometric push-apart of overlapping disks inside a region, deterministically: the one
//! relaxation behind the cloud stage of genesis ([`crate::genesis`], step 2) and the grain-disk
//! packing of the grain structure ([`crate::grains`], step 2).
//!
//! A sweep visits every disk i once. For each disk j with overlap
//! `δ_ij = (s R_i + s R_j) - |x_i - x_j| > 0` (s: the growth scale, 1 without growth) disk i
//! takes the share `δ_ij w_j / (w_i + w_j)` along `u_ij = (x_i - x_j) / |x_i - x_j|`, with the
//! weight `w = R` ([`Share::Radius`]: the smaller disk moves more) or `w = R^2`
//! ([`Share::Area`]: shares in inverse proportion to the areas). The new centre is
//! `x_i + ω Σ_j k δ_ij w_j / (w_i + w_j) u_ij`, clamped into the region ([`Containment`]), where
//! the schedule ([`Sweeps`]) sets the pair factor k, the disk factor ω and which positions the
//! shares are computed from:
//!
//! - [`Sweeps::Jacobi`] (k = `step`, ω = 1): every disk from the positions of the previous sweep,
//!   in parallel over fixed chunks of disks, the shares summed in increasing order of j (so the
//!   sum depends neither on the threads nor on the binning);
//! - [`Sweeps::ColouredGaussSeidel`] (k = 1, ω = `over_relaxation`): each disk from the current
//!   positions, as soon as it is visited, bin by bin in four colours (column and row parity of
//!   bins at least one largest diameter wide, so that bins of one colour never touch each other's
//!   disks); the rows of a colour run in parallel, inside a row the bins and inside a bin the
//!   disks go in order.
//!
//! Both find their neighbours on one [`BinGrid`] over the region's bounding box, visiting the
//! 3 x 3 bins around a disk's bin: Gauss-Seidel with bins `2 R_max` wide, rebinned every sweep;
//! Jacobi with bins `2 R_max + skin` wide, from which it keeps candidate lists (pairs closer
//! than `R_i + R_j + skin`, skin [`JACOBI_SKIN`] `R_max`) until a disk has moved more than half
//! the skin. Coincident centres (`|x_i - x_j| <= 1e-12 (R_i + R_j)`) are pushed apart along a
//! direction hashed from (i, j), opposite for (j, i). A sweep's largest overlap (as the
//! [`Tolerance`] measures it) is a maximum, and the mean overlap is summed per chunk or row and
//! then in chunk or row order, so every result is the same for any number of threads. The
//! iteration stops after the first sweep at full size whose largest overlap is below the
//! [`Tolerance`], or after [`PushApart::max_sweeps`].

use feldspar_core::reduce::CHUNK;
use rand::RngCore;
use rayon::prelude::*;

use crate::grains::grid::BinGrid;

/// Where the disks must stay: a rectangle `[lo, hi]` or a disk of centre `c` and radius `r`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Region {
    Rect { lo: [f64; 2], hi: [f64; 2] },
    Disk { c: [f64; 2], r: f64 },
}

impl Region {
    /// Uniform random point of the region (rejection from the bounding square for a disk).
    pub(crate) fn sample(&self, rng: &mut impl RngCore) -> [f64; 2] {
        use crate::grains::packing::unit_f64;
        match *self {
            Region::Rect { lo, hi } => [
                lo[0] + (hi[0] - lo[0]) * unit_f64(rng),
                lo[1] + (hi[1] - lo[1]) * unit_f64(rng),
            ],
            Region::Disk { c, r } => loop {
                let x = 2.0 * unit_f64(rng) - 1.0;
                let y = 2.0 * unit_f64(rng) - 1.0;
                if x * x + y * y <= 1.0 {
                    return [c[0] + r * x, c[1] + r * y];
                }
            },
        }
    }

    /// Nearest point of the region.
    pub(crate) fn clamp(&self, p: [f64; 2]) -> [f64; 2] {
        self.clamp_disk(p, 0.0)
    }

    /// Nearest centre for which a disk of radius `rd` lies in the region: per axis `x` clamped
    /// into `[lo + rd, hi - rd]` (the middle when the rectangle is narrower than `2 rd`), or `p`
    /// moved onto the circle of radius `max(r - rd, 0)` when it lies outside it.
    pub(crate) fn clamp_disk(&self, p: [f64; 2], rd: f64) -> [f64; 2] {
        match *self {
            Region::Rect { lo, hi } => {
                let axis = |k: usize| {
                    let mid = 0.5 * (lo[k] + hi[k]);
                    p[k].clamp((lo[k] + rd).min(mid), (hi[k] - rd).max(mid))
                };
                [axis(0), axis(1)]
            }
            Region::Disk { c, r } => {
                let r = (r - rd).max(0.0);
                let d = [p[0] - c[0], p[1] - c[1]];
                let len = d[0].hypot(d[1]);
                if len <= r {
                    p
                } else {
                    [c[0] + d[0] * r / len, c[1] + d[1] * r / len]
                }
            }
        }
    }

    /// How far a disk of radius `rd` at `p` reaches out of the region (negative inside):
    /// `max(lo + rd - x, x + rd - hi)` over both axes, or `|p - c| + rd - r`.
    pub(crate) fn penetration(&self, p: [f64; 2], rd: f64) -> f64 {
        match *self {
            Region::Rect { lo, hi } => (lo[0] + rd - p[0])
                .max(p[0] + rd - hi[0])
                .max(lo[1] + rd - p[1])
                .max(p[1] + rd - hi[1]),
            Region::Disk { c, r } => (p[0] - c[0]).hypot(p[1] - c[1]) + rd - r,
        }
    }

    /// Bounding rectangle `(lo, hi)`.
    pub(crate) fn bounds(&self) -> ([f64; 2], [f64; 2]) {
        match *self {
            Region::Rect { lo, hi } => (lo, hi),
            Region::Disk { c, r } => ([c[0] - r, c[1] - r], [c[0] + r, c[1] + r]),
        }
    }
}

/// What of a disk must lie in the [`Region`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Containment {
    /// Its centre: disks may protrude across the boundary (grain disks, which seed power cells
    /// of a domain cut from a rock).
    Centre,
    /// The whole disk: centres are clamped [`Region::clamp_disk`] with the disk's radius, and
    /// the reach out of the region ([`Region::penetration`]) counts as an overlap (the vessel's
    /// walls of genesis).
    Disk,
}

/// Which positions a disk's shares are computed from (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Sweeps {
    /// From the previous sweep's positions, each share times `step`: the pair's gap closes by
    /// `step` of its overlap when both move (no over-shoot for `step <= 1`).
    Jacobi { step: f64 },
    /// From the current positions, four colours of bins; the sum of the shares times
    /// `over_relaxation` (1: exactly the shares; above 1 speeds up the nearly jammed end).
    ColouredGaussSeidel { over_relaxation: f64 },
}

/// How an overlap is shared between its two disks: disk i takes `w_j / (w_i + w_j)` of it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Share {
    /// `w = R`.
    Radius,
    /// `w = R^2`.
    Area,
}

impl Share {
    fn weight(self, r: f64) -> f64 {
        match self {
            Share::Radius => r,
            Share::Area => r * r,
        }
    }
}

/// When a sweep's overlaps are small enough to stop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Tolerance {
    /// Largest overlap (and reach out of the region, with [`Containment::Disk`]) below this
    /// length.
    Absolute(f64),
    /// Largest overlap relative to the smaller radius of the pair (the reach out of the region
    /// relative to the disk's radius) below this fraction.
    Relative(f64),
}

/// Disks growing from `start` of their radius to full size, linearly over `sweeps` sweeps:
/// scale `s = min(start + (1 - start) k / sweeps, 1)` in sweep k (from 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Growth {
    pub(crate) start: f64,
    pub(crate) sweeps: usize,
}

/// A push-apart problem: the region, the schedule, the share rule and the stopping rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PushApart {
    pub(crate) region: Region,
    pub(crate) containment: Containment,
    pub(crate) sweeps: Sweeps,
    pub(crate) share: Share,
    pub(crate) tolerance: Tolerance,
    /// Sweeps at most.
    pub(crate) max_sweeps: usize,
    /// Growth from a smaller size; `None`: full size from the first sweep.
    pub(crate) growth: Option<Growth>,
}

/// Result summary of [`push_apart`]; overlaps are measured as the [`Tolerance`] says (a length,
/// or a fraction of the smaller radius of the pair) and, with [`Containment::Disk`], include
/// the reach out of the region.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(not(test), allow(dead_code))]
pub(crate) struct Stats {
    /// Sweeps done.
    pub(crate) sweeps: usize,
    /// True when the last sweep met the [`Tolerance`] at full size.
    pub(crate) converged: bool,
    /// Largest overlap met in the last sweep.
    pub(crate) max_overlap: f64,
    /// Mean over the disks of their largest overlap in the last sweep.
    pub(crate) mean_overlap: f64,
}

/// Largest overlaps met, merged in a fixed order.
#[derive(Debug, Clone, Copy, Default)]
struct Worst {
    max: f64,
    /// Sum over the disks of their largest overlap.
    sum: f64,
}

impl Worst {
    /// Adds a disk whose largest overlap is `own`.
    fn disk(&mut self, own: f64) {
        self.max = self.max.max(own);
        self.sum += own;
    }

    fn merge(&mut self, o: Worst) {
        self.max = self.max.max(o.max);
        self.sum += o.sum;
    }
}

/// Overlap of disk i with disk j and i's share of it.
struct Overlap {
    /// `k δ_ij w_j / (w_i + w_j) u_ij`.
    push: [f64; 2],
    /// `δ_ij`, or `δ_ij / min(s R_i, s R_j)` for a [`Tolerance::Relative`].
    size: f64,
}

/// One sweep's view of the problem: what every disk update needs.
struct Kernel {
    region: Region,
    containment: Containment,
    share: Share,
    /// Growth scale of this sweep.
    scale: f64,
    /// Factor of each share (k) and of their sum (ω).
    pair_factor: f64,
    disk_factor: f64,
    /// Overlaps measured relative to the smaller radius.
    relative: bool,
}

/// The disk being updated: its index, centre, radius at this sweep's size and share weight.
struct Visited {
    id: usize,
    x: [f64; 2],
    s: f64,
    w: f64,
}

impl Kernel {
    /// Disk `id` at `x` with drawn radius `r`, about to be updated.
    #[inline(always)]
    fn visit(&self, id: usize, x: [f64; 2], r: f64) -> Visited {
        Visited {
            id,
            x,
            s: r * self.scale,
            w: self.share.weight(r),
        }
    }

    /// The overlap of disk `a` with disk `j` (centre `xj`, drawn radius `rj`), if any.
    #[inline(always)]
    fn pair(&self, a: &Visited, j: usize, xj: [f64; 2], rj: f64) -> Option<Overlap> {
        let (si, sj) = (a.s, rj * self.scale);
        let xi = a.x;
        let d = [xi[0] - xj[0], xi[1] - xj[1]];
        let sum = si + sj;
        let dist2 = d[0] * d[0] + d[1] * d[1];
        if dist2 >= sum * sum {
            return None;
        }
        let dist = dist2.sqrt();
        let overlap = sum - dist;
        let u = if dist > 1e-12 * sum {
            [d[0] / dist, d[1] / dist]
        } else {
            pair_direction(a.id, j)
        };
        let (wi, wj) = (a.w, self.share.weight(rj));
        let share = self.pair_factor * overlap * wj / (wi + wj);
        Some(Overlap {
            push: [u[0] * share, u[1] * share],
            size: if self.relative {
                overlap / si.min(sj)
            } else {
                overlap
            },
        })
    }

    /// New centre of disk `a` after the sum of its shares `disp`: `x_a + ω disp`, clamped into
    /// the region; with [`Containment::Disk`] its reach out of the region joins `worst`.
    #[inline(always)]
    fn finish(&self, a: &Visited, disp: [f64; 2], worst: &mut f64) -> [f64; 2] {
        let xi = a.x;
        let p = [
            xi[0] + self.disk_factor * disp[0],
            xi[1] + self.disk_factor * disp[1],
        ];
        match self.containment {
            Containment::Centre => self.region.clamp(p),
            Containment::Disk => {
                let si = a.s;
                let out = self.region.penetration(p, si);
                *worst = worst.max(if self.relative { out / si } else { out });
                self.region.clamp_disk(p, si)
            }
        }
    }
}

/// Calls `f` with the 3 x 3 bins around bin (`x`, `y`) of `grid` (those inside it), row by row.
#[inline(always)]
fn around(grid: &BinGrid, x: usize, y: usize, mut f: impl FnMut(usize, usize)) {
    let (nx, ny) = grid.dims();
    for yy in y.saturating_sub(1)..(y + 2).min(ny) {
        for xx in x.saturating_sub(1)..(x + 2).min(nx) {
            f(xx, yy);
        }
    }
}

/// Skin of the Jacobi candidate lists, as a fraction of the largest radius: the lists hold the
/// pairs closer than `R_i + R_j + skin` and are rebuilt when a disk has moved more than half the
/// skin since (so that they hold every overlapping pair).
const JACOBI_SKIN: f64 = 0.3;

/// Pushes overlapping disks (centres `pos`, radii `radii`) apart as `p` says (module docs).
pub(crate) fn push_apart(pos: &mut [[f64; 2]], radii: &[f64], p: &PushApart) -> Stats {
    let n = pos.len();
    let mut stats = Stats {
        sweeps: 0,
        converged: true,
        max_overlap: 0.0,
        mean_overlap: 0.0,
    };
    if n == 0 {
        return stats;
    }
    stats.converged = false;
    let r_max = radii.iter().copied().fold(0.0, f64::max);
    let skin = match p.sweeps {
        Sweeps::Jacobi { .. } => JACOBI_SKIN * r_max,
        Sweeps::ColouredGaussSeidel { .. } => 0.0,
    };
    let (lo, hi) = p.region.bounds();
    let mut grid = BinGrid::new(lo, hi, (2.0 * r_max + skin) * (1.0 + 1e-9), pos);
    let mut scratch = Scratch::default();
    let (pair_factor, disk_factor) = match p.sweeps {
        Sweeps::Jacobi { step } => (step, 1.0),
        Sweeps::ColouredGaussSeidel { over_relaxation } => (1.0, over_relaxation),
    };
    for it in 0..p.max_sweeps {
        let scale = match p.growth {
            Some(g) => (g.start + (1.0 - g.start) * it as f64 / g.sweeps as f64).min(1.0),
            None => 1.0,
        };
        let k = Kernel {
            region: p.region,
            containment: p.containment,
            share: p.share,
            scale,
            pair_factor,
            disk_factor,
            relative: matches!(p.tolerance, Tolerance::Relative(_)),
        };
        let worst = match p.sweeps {
            Sweeps::Jacobi { .. } => {
                if it == 0 || 2.0 * scratch.moved(pos) > skin {
                    if it > 0 {
                        grid.fill(pos);
                    }
                    scratch.candidates(&grid, pos, radii, skin);
                }
                jacobi(&k, pos, radii, &mut scratch)
            }
            Sweeps::ColouredGaussSeidel { .. } => {
                if it > 0 {
                    grid.fill(pos);
                }
                gauss_seidel(&k, &grid, pos, radii, &mut scratch)
            }
        };
        let tol = match p.tolerance {
            Tolerance::Absolute(t) | Tolerance::Relative(t) => t,
        };
        stats = Stats {
            sweeps: it + 1,
            converged: scale >= 1.0 && worst.max < tol,
            max_overlap: worst.max,
            mean_overlap: worst.sum / n as f64,
        };
        if stats.converged {
            break;
        }
    }
    stats
}

/// Buffers kept between sweeps.
#[derive(Default)]
struct Scratch {
    /// Jacobi: the new positions. Gauss-Seidel: positions in bin order.
    work: Vec<[f64; 2]>,
    /// Gauss-Seidel: a snapshot of `work` and the radii in bin order.
    snap: Vec<[f64; 2]>,
    rad: Vec<f64>,
    /// Jacobi: candidates of disk i `nb[start[i]..start[i + 1]]` (increasing), and the
    /// positions they were found at.
    start: Vec<u32>,
    nb: Vec<u32>,
    anchor: Vec<[f64; 2]>,
}

impl Scratch {
    /// Largest displacement since the candidate lists were built (a maximum: exact whatever
    /// the threads).
    fn moved(&self, pos: &[[f64; 2]]) -> f64 {
        pos.par_iter()
            .zip(self.anchor.par_iter())
            .map(|(a, b)| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2))
            .reduce(|| 0.0, f64::max)
            .sqrt()
    }

    /// Candidate lists from `grid` (holding `pos`): for each disk the disks closer than
    /// `R_i + R_j + skin`, in increasing order, found per chunk of disks and joined in chunk
    /// order.
    fn candidates(&mut self, grid: &BinGrid, pos: &[[f64; 2]], radii: &[f64], skin: f64) {
        let n = pos.len();
        let chunks: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let (mut counts, mut nb) = (Vec::new(), Vec::new());
                for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                    let first = nb.len();
                    let (cx, cy) = grid.cell_of(pos[i]);
                    around(grid, cx, cy, |xx, yy| {
                        for &j in grid.bin(xx, yy) {
                            let ju = j as usize;
                            let d = [pos[ju][0] - pos[i][0], pos[ju][1] - pos[i][1]];
                            let reach = radii[i] + radii[ju] + skin;
                            if ju != i && d[0] * d[0] + d[1] * d[1] < reach * reach {
                                nb.push(j);
                            }
                        }
                    });
                    nb[first..].sort_unstable();
                    counts.push((nb.len() - first) as u32);
                }
                (counts, nb)
            })
            .collect();
        self.start.clear();
        self.start.push(0);
        self.nb.clear();
        for (counts, nb) in chunks {
            for c in counts {
                let last = self.start[self.start.len() - 1];
                self.start.push(last + c);
            }
            self.nb.extend_from_slice(&nb);
        }
        self.anchor.clear();
        self.anchor.extend_from_slice(pos);
    }
}

/// One Jacobi sweep over `pos`, with the candidate lists of `s`.
fn jacobi(k: &Kernel, pos: &mut [[f64; 2]], radii: &[f64], s: &mut Scratch) -> Worst {
    s.work.clear();
    s.work.resize(pos.len(), [0.0; 2]);
    let xs: &[[f64; 2]] = pos;
    let (start, nb) = (&s.start, &s.nb);
    let chunks: Vec<Worst> = s
        .work
        .par_chunks_mut(CHUNK)
        .enumerate()
        .map(|(c, out)| {
            let mut w = Worst::default();
            for (m, o) in out.iter_mut().enumerate() {
                let i = c * CHUNK + m;
                let mut own: f64 = 0.0;
                let mut disp = [0.0; 2];
                let a = k.visit(i, xs[i], radii[i]);
                for &j in &nb[start[i] as usize..start[i + 1] as usize] {
                    let j = j as usize;
                    if let Some(ov) = k.pair(&a, j, xs[j], radii[j]) {
                        disp[0] += ov.push[0];
                        disp[1] += ov.push[1];
                        own = own.max(ov.size);
                    }
                }
                *o = k.finish(&a, disp, &mut own);
                w.disk(own);
            }
            w
        })
        .collect();
    pos.copy_from_slice(&s.work);
    let mut worst = Worst::default();
    for c in chunks {
        worst.merge(c);
    }
    worst
}

/// One coloured Gauss-Seidel sweep over `pos`, binned in `grid`.
fn gauss_seidel(
    k: &Kernel,
    grid: &BinGrid,
    pos: &mut [[f64; 2]],
    radii: &[f64],
    s: &mut Scratch,
) -> Worst {
    let n = pos.len();
    let (_, ny) = grid.dims();
    s.work.resize(n, [0.0; 2]);
    s.snap.resize(n, [0.0; 2]);
    s.rad.resize(n, 0.0);
    for (a, &i) in grid.items().iter().enumerate() {
        s.work[a] = pos[i as usize];
        s.rad[a] = radii[i as usize];
    }
    let mut worst = Worst::default();
    for colour in 0..4 {
        let (px, py) = (colour % 2, colour / 2);
        s.snap.copy_from_slice(&s.work);
        let mut rows: Vec<(usize, &mut [[f64; 2]])> = Vec::with_capacity(ny / 2 + 1);
        let mut rest: &mut [[f64; 2]] = &mut s.work;
        let mut offset = 0;
        for y in 0..ny {
            let end = grid.row_range(y).end;
            let (head, tail) = std::mem::take(&mut rest).split_at_mut(end - offset);
            if y % 2 == py {
                rows.push((y, head));
            }
            rest = tail;
            offset = end;
        }
        let sweep = Colour {
            k,
            grid,
            snap: &s.snap,
            rad: &s.rad,
        };
        let results: Vec<Worst> = rows
            .into_par_iter()
            .map(|(y, row)| sweep.row(y, px, row))
            .collect();
        for w in results {
            worst.merge(w);
        }
    }
    for (a, &i) in grid.items().iter().enumerate() {
        pos[i as usize] = s.work[a];
    }
    worst
}

/// Shared data of one colour pass, in bin order.
struct Colour<'a> {
    k: &'a Kernel,
    grid: &'a BinGrid,
    snap: &'a [[f64; 2]],
    rad: &'a [f64],
}

impl Colour<'_> {
    /// Gauss-Seidel update of the disks of the bins of row `y` with column parity `px`; `row`
    /// holds the row's positions (the other rows are read from the snapshot, which they equal,
    /// as no bin next to one of this colour has this colour).
    fn row(&self, y: usize, px: usize, row: &mut [[f64; 2]]) -> Worst {
        let grid = self.grid;
        let items = grid.items();
        let (nx, _) = grid.dims();
        let row0 = grid.row_range(y).start;
        let mut worst = Worst::default();
        for x in (px..nx).step_by(2) {
            let own_bin = grid.bin_range(x, y);
            for a in own_bin.clone() {
                let va = self.k.visit(items[a] as usize, row[a - row0], self.rad[a]);
                let mut disp = [0.0, 0.0];
                let mut own: f64 = 0.0;
                around(grid, x, y, |xx, yy| {
                    for b in grid.bin_range(xx, yy) {
                        if b == a {
                            continue;
                        }
                        // the bins of this row next to this colour's are not updated in this pass
                        let xj = if yy == y { row[b - row0] } else { self.snap[b] };
                        if let Some(ov) = self.k.pair(&va, items[b] as usize, xj, self.rad[b]) {
                            disp[0] += ov.push[0];
                            disp[1] += ov.push[1];
                            own = own.max(ov.size);
                        }
                    }
                });
                row[a - row0] = self.k.finish(&va, disp, &mut own);
                worst.disk(own);
            }
        }
        worst
    }
}

/// Deterministic unit direction for two coincident centres, opposite for (i, j) and (j, i).
#[cold]
#[inline(never)]
pub(crate) fn pair_direction(i: usize, j: usize) -> [f64; 2] {
    let (a, b, sign) = if i < j { (i, j, 1.0) } else { (j, i, -1.0) };
    let h = (a as u64)
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add((b as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F));
    let angle = (h >> 11) as f64 * (std::f64::consts::TAU / (1u64 << 53) as f64);
    [sign * angle.cos(), sign * angle.sin()]
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// A random cloud of `n` disks of radii in [1, 1.55] x `r0` with centres in `region`.
    fn cloud(n: usize, r0: f64, region: &Region, seed: u64) -> (Vec<[f64; 2]>, Vec<f64>) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let r: Vec<f64> = (0..n).map(|_| r0 * rng.gen_range(1.0..1.55)).collect();
        let x = (0..n).map(|_| region.sample(&mut rng)).collect();
        (x, r)
    }

    fn cloud_problem(w: f64, h: f64, tol: f64, max_sweeps: usize) -> PushApart {
        PushApart {
            region: Region::Rect {
                lo: [0.0, 0.0],
                hi: [w, h],
            },
            containment: Containment::Disk,
            sweeps: Sweeps::Jacobi { step: 0.6 },
            share: Share::Radius,
            tolerance: Tolerance::Absolute(tol),
            max_sweeps,
            growth: None,
        }
    }

    fn grain_problem(region: Region, containment: Containment) -> PushApart {
        PushApart {
            region,
            containment,
            sweeps: Sweeps::ColouredGaussSeidel {
                over_relaxation: 1.5,
            },
            share: Share::Area,
            tolerance: Tolerance::Relative(1e-3),
            max_sweeps: 400,
            growth: Some(Growth {
                start: 0.5,
                sweeps: 100,
            }),
        }
    }

    /// Largest overlap, absolute and relative to the smaller radius, by brute force.
    fn overlaps(x: &[[f64; 2]], r: &[f64]) -> (f64, f64) {
        let (mut abs, mut rel): (f64, f64) = (0.0, 0.0);
        for i in 0..x.len() {
            for j in i + 1..x.len() {
                let ov = r[i] + r[j] - (x[i][0] - x[j][0]).hypot(x[i][1] - x[j][1]);
                abs = abs.max(ov);
                rel = rel.max(ov / r[i].min(r[j]));
            }
        }
        (abs, rel)
    }

    /// The Jacobi sweeps written out directly (every pair, j in increasing order): the binned,
    /// listed and chunked implementation must give the same bits.
    #[test]
    fn jacobi_is_the_plain_sweep_bit_for_bit() {
        let (w, h) = (1.0, 0.6);
        let region = Region::Rect {
            lo: [0.0, 0.0],
            hi: [w, h],
        };
        let (x0, r) = cloud(250, 0.015, &region, 1);
        let (tol, step) = (1e-4, 0.6);
        let mut plain = x0.clone();
        let mut plain_sweeps = 0;
        for _ in 0..300 {
            plain_sweeps += 1;
            let mut worst: f64 = 0.0;
            let old = plain.clone();
            for i in 0..old.len() {
                let mut d = [0.0; 2];
                for j in 0..old.len() {
                    let e = [old[i][0] - old[j][0], old[i][1] - old[j][1]];
                    let dist = (e[0] * e[0] + e[1] * e[1]).sqrt();
                    let ov = r[i] + r[j] - dist;
                    if j != i && ov > 0.0 {
                        worst = worst.max(ov);
                        let s = step * ov * r[j] / (r[i] + r[j]);
                        d[0] += e[0] / dist * s;
                        d[1] += e[1] / dist * s;
                    }
                }
                let p = [old[i][0] + d[0], old[i][1] + d[1]];
                worst = worst
                    .max(r[i] - p[0])
                    .max(p[0] + r[i] - w)
                    .max(r[i] - p[1])
                    .max(p[1] + r[i] - h);
                plain[i] = [p[0].clamp(r[i], w - r[i]), p[1].clamp(r[i], h - r[i])];
            }
            if worst < tol {
                break;
            }
        }
        let mut x = x0;
        let stats = push_apart(&mut x, &r, &cloud_problem(w, h, tol, 300));
        assert!(stats.converged, "{stats:?}");
        assert_eq!(stats.sweeps, plain_sweeps);
        assert_eq!(x, plain);
    }

    /// Jacobi in a rectangle keeping whole disks inside: below the tolerance, every disk inside.
    #[test]
    fn whole_disks_end_inside_the_rectangle_without_overlaps() {
        let (w, h) = (1.0, 0.5);
        let region = Region::Rect {
            lo: [0.0, 0.0],
            hi: [w, h],
        };
        let (mut x, r) = cloud(150, 0.02, &region, 2);
        let tol = 2e-4;
        let stats = push_apart(&mut x, &r, &cloud_problem(w, h, tol, 2000));
        assert!(stats.converged && stats.max_overlap < tol, "{stats:?}");
        assert!(stats.mean_overlap <= stats.max_overlap);
        // one more sweep's worth of motion at most separates the measured and the final state
        let (abs, _) = overlaps(&x, &r);
        assert!(abs < 2.0 * tol, "{abs}");
        for (p, ri) in x.iter().zip(&r) {
            assert!(p[0] >= *ri && p[0] <= w - ri && p[1] >= *ri && p[1] <= h - ri);
        }
    }

    /// Gauss-Seidel with growth in a disk region: centres (or whole disks) stay in the disk and
    /// the relative overlaps end below the tolerance.
    #[test]
    fn disks_relax_inside_a_disk_region() {
        let region = Region::Disk {
            c: [0.3, -0.2],
            r: 1.0,
        };
        for containment in [Containment::Centre, Containment::Disk] {
            let (mut x, r) = cloud(500, 0.03, &region, 3);
            let stats = push_apart(&mut x, &r, &grain_problem(region, containment));
            assert!(stats.converged && stats.sweeps > 100, "{stats:?}");
            let (_, rel) = overlaps(&x, &r);
            assert!(rel < 3e-3, "{containment:?} {rel}");
            for (p, ri) in x.iter().zip(&r) {
                let reach = match containment {
                    Containment::Centre => 0.0,
                    Containment::Disk => *ri,
                };
                assert!((p[0] - 0.3).hypot(p[1] + 0.2) + reach <= 1.0 + 1e-12);
            }
        }
    }

    /// Both schedules give the same bits on 1 and 4 threads (more disks than one chunk, many
    /// rows per colour).
    #[test]
    fn results_do_not_depend_on_the_threads() {
        let region = Region::Rect {
            lo: [0.0, 0.0],
            hi: [2.0, 1.0],
        };
        let (x0, r) = cloud(3 * CHUNK, 0.008, &region, 4);
        let problems = [
            cloud_problem(2.0, 1.0, 1e-5, 60),
            grain_problem(region, Containment::Centre),
        ];
        for p in problems {
            let run = |threads| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let mut x = x0.clone();
                let stats = pool.install(|| push_apart(&mut x, &r, &p));
                (
                    x,
                    stats.sweeps,
                    stats.max_overlap.to_bits(),
                    stats.mean_overlap.to_bits(),
                )
            };
            assert_eq!(run(1), run(4), "{:?}", p.sweeps);
        }
    }

    #[test]
    fn regions_clamp_disks_inside() {
        let rect = Region::Rect {
            lo: [1.0, 2.0],
            hi: [3.0, 2.5],
        };
        assert_eq!(rect.clamp_disk([0.0, 9.0], 0.1), [1.1, 2.4]);
        // narrower than the disk: the middle
        assert_eq!(rect.clamp_disk([0.0, 9.0], 0.5), [1.5, 2.25]);
        assert!((rect.penetration([1.05, 2.2], 0.1) - 0.05).abs() < 1e-12);
        let disk = Region::Disk {
            c: [1.0, 1.0],
            r: 2.0,
        };
        let q = disk.clamp_disk([5.0, 1.0], 0.5);
        assert!((q[0] - 2.5).abs() < 1e-12 && (q[1] - 1.0).abs() < 1e-12);
        assert!((disk.penetration([3.0, 1.0], 0.5) - 0.5).abs() < 1e-12);
        assert_eq!(disk.clamp([1.5, 1.5]), [1.5, 1.5]);
    }

    /// The measurement of docs/physics.md ("Geometric push-apart"): the genesis cloud (72 %
    /// coverage of a 40 x 80 mm vessel, radii in [1, 1.55] R_min, tolerance 1 % of R_min) relaxed
    /// by each schedule. `RAYON_NUM_THREADS=1 cargo test --release -p feldspar-specimen --lib
    /// schedules_on_the_genesis_cloud -- --ignored --nocapture`
    #[test]
    #[ignore]
    fn schedules_on_the_genesis_cloud() {
        for rmin in [0.4e-3, 0.15e-3] {
            let (w, h) = (0.04, 0.08);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
            let mut r = Vec::new();
            let mut covered = 0.0;
            while covered < 0.92 * w * h {
                let ri: f64 = rmin * rng.gen_range(1.0..1.55);
                covered += std::f64::consts::PI * ri * ri;
                r.push(ri);
            }
            let x0: Vec<[f64; 2]> = r
                .iter()
                .map(|_| [rng.gen_range(0.0..w), rng.gen_range(0.0..h)])
                .collect();
            let shrink = (0.72 / (covered / (w * h))).sqrt();
            let r: Vec<f64> = r.iter().map(|ri| ri * shrink).collect();
            let gs = |over_relaxation| Sweeps::ColouredGaussSeidel { over_relaxation };
            for (name, sweeps, share) in [
                (
                    "Jacobi, step 0.6, radius shares",
                    Sweeps::Jacobi { step: 0.6 },
                    Share::Radius,
                ),
                (
                    "Gauss-Seidel, omega 1.0, radius shares",
                    gs(1.0),
                    Share::Radius,
                ),
                (
                    "Gauss-Seidel, omega 1.5, radius shares",
                    gs(1.5),
                    Share::Radius,
                ),
                ("Gauss-Seidel, omega 1.5, area shares", gs(1.5), Share::Area),
            ] {
                let p = PushApart {
                    sweeps,
                    share,
                    ..cloud_problem(w, h, 1e-2 * rmin, 2000)
                };
                let mut x = x0.clone();
                let t = std::time::Instant::now();
                let st = push_apart(&mut x, &r, &p);
                eprintln!(
                    "{} disks, {name}: {} sweeps, converged {}, largest overlap {:.4} R_min, {:.2} s",
                    r.len(),
                    st.sweeps,
                    st.converged,
                    st.max_overlap / rmin,
                    t.elapsed().as_secs_f64()
                );
            }
        }
    }
}
