//! Step 3 of the grain construction: power (Laguerre) cells by half-plane clipping.
//!
//! The cell of site `i` (weight `w_i = r_i^2`) is `{p : |p - x_i|^2 - w_i <= |p - x_j|^2 - w_j
//! for all j}`. In coordinates `q = p - x_i` local to the site, with `e = x_j - x_i`, site `j`
//! contributes the half-plane `q . e <= (|e|^2 + w_i - w_j) / 2`, whose boundary is perpendicular
//! to `e`. Working in local coordinates keeps the clipping accurate far from the origin.
//!
//! **Safe radius.** Let `R` be the largest distance from `x_i` to a vertex of the current cell.
//! The line of site `j` lies at distance `t = (|e|^2 + w_i - w_j) / (2 |e|)` from `x_i` along `e`,
//! so `j` cannot cut the cell when `t >= R`, which holds for every `j` with
//! `|e| >= R + sqrt(R^2 + w_max - w_i)`. Sites are visited in square rings of bins; once every
//! unvisited site is provably farther than that radius (or none is left) the cell is final.

use rayon::prelude::*;

use super::geometry::{dot, LabelledPolygon};
use super::grid::BinGrid;

/// Inputs shared by every cell.
pub(crate) struct PowerInput<'a> {
    pub(crate) sites: &'a [[f64; 2]],
    pub(crate) weights: &'a [f64],
    pub(crate) grid: &'a BinGrid,
    /// Starting polygon (world coordinates, counter-clockwise), containing the domain.
    pub(crate) start: &'a [[f64; 2]],
    /// For a disk domain: its polygon, by whose edges cells reaching beyond the inradius are
    /// clipped.
    pub(crate) disk: Option<DiskClip<'a>>,
    /// Vertices closer than this are merged.
    pub(crate) eps: f64,
}

/// The polygon of a disk domain.
pub(crate) struct DiskClip<'a> {
    /// Counter-clockwise vertices.
    pub(crate) polygon: &'a [[f64; 2]],
    /// Centre of the disk.
    pub(crate) centre: [f64; 2],
    /// Inradius of the polygon: cells within it need no clipping.
    pub(crate) inradius: f64,
}

/// All cells, in world coordinates, with edge labels (index of the neighbouring site or
/// [`super::geometry::NONE`] for the domain boundary). Empty cells have no vertices.
pub(crate) fn power_cells(input: &PowerInput<'_>) -> Vec<LabelledPolygon> {
    let w_max = input
        .weights
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    (0..input.sites.len())
        .into_par_iter()
        .map_init(
            || (LabelledPolygon::default(), Vec::new()),
            |(scratch, cand), i| cell(input, i, w_max, scratch, cand),
        )
        .collect()
}

fn cell(
    input: &PowerInput<'_>,
    i: usize,
    w_max: f64,
    scratch: &mut LabelledPolygon,
    cand: &mut Vec<(f64, u32)>,
) -> LabelledPolygon {
    let xi = input.sites[i];
    let wi = input.weights[i];
    let grid = input.grid;
    let mut poly = LabelledPolygon::from_vertices(
        input
            .start
            .iter()
            .map(|v| [v[0] - xi[0], v[1] - xi[1]])
            .collect(),
    );
    let (cx, cy) = grid.cell_of(xi);
    let mut k = 0usize;
    loop {
        // Candidates of this batch, nearest first (ties by index, for determinism).
        cand.clear();
        let first = k == 0;
        let upto = if first { 1 } else { k };
        for ring in k..=upto {
            grid.for_ring(cx, cy, ring, |j| {
                if j as usize != i {
                    let s = input.sites[j as usize];
                    let d2 = (s[0] - xi[0]).powi(2) + (s[1] - xi[1]).powi(2);
                    cand.push((d2, j));
                }
            });
        }
        k = upto;
        cand.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for &(_, j) in cand.iter() {
            if !clip_by_site(input, i, j as usize, &mut poly, scratch) {
                return LabelledPolygon::default();
            }
            if poly.is_empty() {
                return LabelledPolygon::default();
            }
        }
        if first {
            if let Some(disk) = &input.disk {
                clip_by_disk(input.eps, xi, disk, &mut poly, scratch);
                if poly.is_empty() {
                    return LabelledPolygon::default();
                }
            }
        }
        if grid.covers_all(cx, cy, k) {
            break;
        }
        let r2 = poly.v.iter().map(|q| dot(*q, *q)).fold(0.0, f64::max);
        let safe = r2.sqrt() + (r2 + w_max - wi).max(0.0).sqrt();
        if grid.unseen_lower_bound(xi, cx, cy, k) >= safe {
            break;
        }
        k += 1;
    }
    for q in &mut poly.v {
        *q = [q[0] + xi[0], q[1] + xi[1]];
    }
    poly
}

/// Clips cell `i` (local coordinates) by the power half-plane of site `j`. Returns false when `j`
/// coincides with `i` and wins the tie (cell `i` is then empty).
fn clip_by_site(
    input: &PowerInput<'_>,
    i: usize,
    j: usize,
    poly: &mut LabelledPolygon,
    scratch: &mut LabelledPolygon,
) -> bool {
    let xi = input.sites[i];
    let xj = input.sites[j];
    let e = [xj[0] - xi[0], xj[1] - xi[1]];
    let (wi, wj) = (input.weights[i], input.weights[j]);
    if e == [0.0, 0.0] {
        // Coincident sites: the larger weight (then the lower index) takes the whole region.
        return wi > wj || (wi == wj && i < j);
    }
    let c = 0.5 * (dot(e, e) + wi - wj);
    poly.clip(e, c, j as u32, input.eps, scratch);
    true
}

fn clip_by_disk(
    eps: f64,
    xi: [f64; 2],
    disk: &DiskClip<'_>,
    poly: &mut LabelledPolygon,
    scratch: &mut LabelledPolygon,
) {
    let (dpoly, centre, r_in) = (disk.polygon, disk.centre, disk.inradius);
    let off = [xi[0] - centre[0], xi[1] - centre[1]];
    let r2 = poly
        .v
        .iter()
        .map(|q| (q[0] + off[0]).powi(2) + (q[1] + off[1]).powi(2))
        .fold(0.0, f64::max);
    if r2 <= r_in * r_in {
        return;
    }
    let m = dpoly.len();
    for k in 0..m {
        let a = dpoly[k];
        let b = dpoly[(k + 1) % m];
        // Outward normal of a counter-clockwise edge.
        let n = [b[1] - a[1], a[0] - b[0]];
        let c = dot(n, [a[0] - xi[0], a[1] - xi[1]]);
        poly.clip(n, c, super::geometry::NONE, eps, scratch);
        if poly.is_empty() {
            return;
        }
    }
}
