//! Step 1 and 2 of the grain construction: drawing grain-disk diameters and packing the disks.
//!
//! Random numbers come from ChaCha8 streams and are turned into floats and integers here (not by
//! `rand`'s distributions), so that a seed gives the same structure whatever the `rand` version.

use rand::RngCore;

use super::grid::BinGrid;
use super::GrainSizeDistribution;
use crate::push_apart::{
    pair_direction, push_apart, Containment, Growth, PushApart, Region, Share, Stats, Sweeps,
    Tolerance,
};

/// Uniform float in [0, 1) from the top 53 bits of one `u64`.
pub(crate) fn unit_f64(rng: &mut impl RngCore) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Uniform integer in `0..n` (`n >= 1`) by rejection, unbiased.
pub(crate) fn below(rng: &mut impl RngCore, n: usize) -> usize {
    let n = n as u64;
    let zone = u64::MAX - (u64::MAX - n + 1) % n;
    loop {
        let x = rng.next_u64();
        if x <= zone {
            return (x % n) as usize;
        }
    }
}

/// Fisher-Yates shuffle driven by [`below`].
pub(crate) fn shuffle<T>(rng: &mut impl RngCore, v: &mut [T]) {
    for i in (1..v.len()).rev() {
        let j = below(rng, i + 1);
        v.swap(i, j);
    }
}

/// Draws diameters from a validated size distribution.
pub(crate) enum Sampler {
    Uniform {
        min: f64,
        max: f64,
    },
    /// Discrete classes, chosen by number with the cumulative probabilities `cum`.
    Table {
        d: Vec<f64>,
        cum: Vec<f64>,
    },
}

impl Sampler {
    /// Sampler for a distribution that passed validation.
    pub(crate) fn new(dist: &GrainSizeDistribution) -> Sampler {
        match dist {
            GrainSizeDistribution::Uniform {
                min_diameter,
                max_diameter,
            } => Sampler::Uniform {
                min: *min_diameter,
                max: *max_diameter,
            },
            GrainSizeDistribution::Table(classes) => {
                let probs = dist.class_number_probabilities();
                let mut acc = 0.0;
                let cum = probs
                    .iter()
                    .map(|p| {
                        acc += p;
                        acc
                    })
                    .collect();
                Sampler::Table {
                    d: classes.iter().map(|c| c.0).collect(),
                    cum,
                }
            }
        }
    }

    /// One diameter.
    pub(crate) fn sample(&self, rng: &mut impl RngCore) -> f64 {
        match self {
            Sampler::Uniform { min, max } => min + (max - min) * unit_f64(rng),
            Sampler::Table { d, cum } => {
                let u = unit_f64(rng) * cum.last().copied().unwrap_or(1.0);
                let k = cum.partition_point(|&c| c <= u).min(d.len() - 1);
                d[k]
            }
        }
    }
}

/// Draws diameters until their total disk area reaches `target_area` (the last disk is kept only
/// if that leaves the total closer to the target). Returns `None` if more than `limit` would be
/// needed.
pub(crate) fn draw_diameters(
    sampler: &Sampler,
    target_area: f64,
    limit: usize,
    rng: &mut impl RngCore,
) -> Option<Vec<f64>> {
    let mut out = Vec::new();
    let mut total = 0.0;
    while total < target_area {
        if out.len() >= limit {
            return None;
        }
        let d = sampler.sample(rng);
        total += disk_area(d);
        out.push(d);
    }
    if out.len() > 1 {
        let last = disk_area(out[out.len() - 1]);
        if total - target_area > target_area - (total - last) {
            out.pop();
        }
    }
    Some(out)
}

/// Area of a disk of diameter `d`.
pub(crate) fn disk_area(d: f64) -> f64 {
    0.25 * std::f64::consts::PI * d * d
}

/// Number of push-apart sweeps at most.
pub(crate) const RELAX_ITERATIONS: usize = 400;
/// Sweeps over which the disks grow from `GROW_START` of their size to full size.
const GROW_ITERATIONS: usize = 100;
/// Initial size of the disks, as a fraction of their radius.
const GROW_START: f64 = 0.5;
/// Over-relaxation of the Gauss-Seidel step (1 = move exactly by the overlap shares); values
/// above 1 speed up the slow, nearly jammed end of the relaxation.
const OVER_RELAXATION: f64 = 1.5;
/// Stop once every overlap is below this fraction of the smaller radius.
const OVERLAP_TOL: f64 = 1e-3;

/// The push-apart of the grain disks with centres in `region` ([`crate::push_apart`]): at most
/// [`RELAX_ITERATIONS`] coloured Gauss-Seidel sweeps over-relaxed by [`OVER_RELAXATION`], shares
/// in inverse proportion to the disk areas, the disks growing from [`GROW_START`] of their size
/// over [`GROW_ITERATIONS`] sweeps, until every overlap is below [`OVERLAP_TOL`] of the smaller
/// radius. Disks may protrude across the boundary: only their centres stay in `region`.
pub(crate) fn grain_packing(region: Region) -> PushApart {
    PushApart {
        region,
        containment: Containment::Centre,
        sweeps: Sweeps::ColouredGaussSeidel {
            over_relaxation: OVER_RELAXATION,
        },
        share: Share::Area,
        tolerance: Tolerance::Relative(OVERLAP_TOL),
        max_sweeps: RELAX_ITERATIONS,
        growth: Some(Growth {
            start: GROW_START,
            sweeps: GROW_ITERATIONS,
        }),
    }
}

/// Pushes the grain disks apart ([`grain_packing`]).
pub(crate) fn relax(pos: &mut [[f64; 2]], radii: &[f64], region: &Region) -> Stats {
    push_apart(pos, radii, &grain_packing(*region))
}

/// Passes of [`free_covered_sites`] at most.
const FREE_PASSES: usize = 32;

/// Makes every centre lie strictly inside its own power cell, which holds when
/// `|x_i - x_j|^2 > r_j^2 - r_i^2` for every pair with `r_j > r_i` (the power distance of `x_i`
/// to disk `j` then exceeds its power distance `-r_i^2` to its own disk). The relaxation can leave
/// a small disk with its centre inside a large one, typically pinned against the domain
/// boundary; such a disk is moved out along the line of centres or, if the boundary stops it,
/// the large disk is moved away instead. Sequential and deterministic; returns the number of
/// pairs still violating the condition (zero in practice).
pub(crate) fn free_covered_sites(pos: &mut [[f64; 2]], radii: &[f64], region: &Region) -> usize {
    let n = pos.len();
    if n < 2 {
        return 0;
    }
    let r_max = radii.iter().copied().fold(0.0, f64::max);
    let (lo, hi) = region.bounds();
    let mut grid = BinGrid::new(lo, hi, 2.0 * r_max * (1.0 + 1e-9), pos);
    let mut violations = 0;
    let mut pairs: Vec<usize> = Vec::new();
    for pass in 0..FREE_PASSES {
        if pass > 0 {
            grid.fill(pos);
        }
        violations = 0;
        for i in 0..n {
            let (cx, cy) = grid.cell_of(pos[i]);
            pairs.clear();
            grid.for_ring(cx, cy, 0, |j| pairs.push(j as usize));
            grid.for_ring(cx, cy, 1, |j| pairs.push(j as usize));
            for &j in &pairs {
                let (wi, wj) = (radii[i] * radii[i], radii[j] * radii[j]);
                if j == i || wj <= wi {
                    continue;
                }
                let need2 = (wj - wi) * (1.0 + 1e-4);
                let d = [pos[i][0] - pos[j][0], pos[i][1] - pos[j][1]];
                let d2 = d[0] * d[0] + d[1] * d[1];
                if d2 >= need2 {
                    continue;
                }
                violations += 1;
                let dist = d2.sqrt();
                let u = if dist > 1e-12 * radii[j] {
                    [d[0] / dist, d[1] / dist]
                } else {
                    pair_direction(i, j)
                };
                let need = need2.sqrt() * (1.0 + 1e-9);
                let xj = pos[j];
                let moved = region.clamp([xj[0] + u[0] * need, xj[1] + u[1] * need]);
                let dm = [moved[0] - xj[0], moved[1] - xj[1]];
                if dm[0] * dm[0] + dm[1] * dm[1] >= need2 {
                    pos[i] = moved;
                } else {
                    let xi = pos[i];
                    pos[j] = region.clamp([xi[0] - u[0] * need, xi[1] - u[1] * need]);
                }
            }
        }
        if violations == 0 {
            break;
        }
    }
    violations
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn two_overlapping_disks_are_separated() {
        let region = Region::Rect {
            lo: [0.0, 0.0],
            hi: [10.0, 10.0],
        };
        let mut pos = vec![[5.0, 5.0], [5.5, 5.0], [5.5, 5.0]];
        let radii = [1.0, 0.5, 0.5];
        let stats = relax(&mut pos, &radii, &region);
        assert!(stats.sweeps < RELAX_ITERATIONS && stats.converged);
        assert!(stats.max_overlap < OVERLAP_TOL);
        assert!(stats.mean_overlap <= stats.max_overlap);
        for a in 0..3 {
            for b in a + 1..3 {
                let d = ((pos[a][0] - pos[b][0]).powi(2) + (pos[a][1] - pos[b][1]).powi(2)).sqrt();
                assert!(d > (radii[a] + radii[b]) * (1.0 - 2e-3), "{a} {b} {d}");
            }
        }
        // Deterministic.
        let mut again = vec![[5.0, 5.0], [5.5, 5.0], [5.5, 5.0]];
        relax(&mut again, &radii, &region);
        assert_eq!(pos, again);
    }

    #[test]
    fn covered_centre_against_the_wall_is_freed() {
        let region = Region::Rect {
            lo: [0.0, 0.0],
            hi: [10.0, 1.0],
        };
        // A small disk on the top wall whose centre lies inside a large disk below it.
        let mut pos = vec![[5.0, 1.0], [5.0, 0.9]];
        let radii = [0.1, 1.0];
        assert_eq!(free_covered_sites(&mut pos, &radii, &region), 0);
        let d2 = (pos[0][0] - pos[1][0]).powi(2) + (pos[0][1] - pos[1][1]).powi(2);
        assert!(d2 > radii[1].powi(2) - radii[0].powi(2));
        assert_eq!(pos[0], [5.0, 1.0]);
    }

    #[test]
    fn samplers_stay_in_range() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let table = Sampler::new(&GrainSizeDistribution::Table(vec![(1.0, 0.0), (2.0, 1.0)]));
        for _ in 0..1000 {
            assert_eq!(table.sample(&mut rng), 2.0);
            let u = unit_f64(&mut rng);
            assert!((0.0..1.0).contains(&u));
            assert!(below(&mut rng, 7) < 7);
        }
        let d = draw_diameters(&table, 100.0, 1000, &mut rng).unwrap();
        let area: f64 = d.iter().map(|&x| disk_area(x)).sum();
        assert!((area - 100.0).abs() <= 0.5 * disk_area(2.0));
        assert!(draw_diameters(&table, 100.0, 10, &mut rng).is_none());
        let disk = Region::Disk {
            c: [1.0, 2.0],
            r: 3.0,
        };
        for _ in 0..100 {
            let p = disk.sample(&mut rng);
            assert!((p[0] - 1.0).hypot(p[1] - 2.0) <= 3.0);
        }
        let q = disk.clamp([10.0, 2.0]);
        assert!((q[0] - 4.0).abs() < 1e-12 && (q[1] - 2.0).abs() < 1e-12);
    }
}
