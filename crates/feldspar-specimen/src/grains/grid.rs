//! Uniform bin grid over a rectangle, used for every neighbour search of the module: disk overlaps
//! during packing, the power-cell construction and [`super::GrainStructure::locate`].
//!
//! Points are binned by `floor((x - x0) / h)`, clamped into the grid, and stored in compressed
//! rows (`start`/`items`). Searches visit square rings of bins around a centre bin; after ring `k`
//! [`BinGrid::unseen_lower_bound`] gives a lower bound on the distance from a query point to every
//! point not visited yet, which is what makes the cell construction and `locate` provably exact.

use serde::{Deserialize, Serialize};

/// Bins of point indices over the rectangle `[x0, x0 + nx h] x [y0, y0 + ny h]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct BinGrid {
    x0: f64,
    y0: f64,
    h: f64,
    nx: usize,
    ny: usize,
    /// `start[c]..start[c + 1]` indexes `items` for bin `c = row * nx + col`.
    start: Vec<u32>,
    items: Vec<u32>,
}

/// Largest number of bins a grid may have, whatever the requested bin size.
const MAX_BINS: usize = 1 << 24;

impl BinGrid {
    /// Grid over `[lo, hi]` with bins of about `h` (enlarged if needed so that the grid has at most
    /// `MAX_BINS` bins), holding `points`.
    pub(crate) fn new(lo: [f64; 2], hi: [f64; 2], h: f64, points: &[[f64; 2]]) -> BinGrid {
        let w = (hi[0] - lo[0]).max(f64::MIN_POSITIVE);
        let ht = (hi[1] - lo[1]).max(f64::MIN_POSITIVE);
        let mut h = if h.is_finite() && h > 0.0 {
            h
        } else {
            w.max(ht)
        };
        let dims = |h: f64| {
            (
                ((w / h).ceil() as usize).max(1),
                ((ht / h).ceil() as usize).max(1),
            )
        };
        let (mut nx, mut ny) = dims(h);
        while nx.saturating_mul(ny) > MAX_BINS {
            h *= 1.5;
            (nx, ny) = dims(h);
        }
        let mut grid = BinGrid {
            x0: lo[0],
            y0: lo[1],
            h,
            nx,
            ny,
            start: vec![0; nx * ny + 1],
            items: Vec::new(),
        };
        grid.fill(points);
        grid
    }

    /// Re-bins `points` into the same bins (a stable counting sort: the indices stay increasing
    /// within each bin).
    pub(crate) fn fill(&mut self, points: &[[f64; 2]]) {
        let nb = self.nx * self.ny;
        self.start.clear();
        self.start.resize(nb + 1, 0);
        let bins: Vec<usize> = points.iter().map(|&p| self.bin_of(p)).collect();
        for &b in &bins {
            self.start[b + 1] += 1;
        }
        for b in 0..nb {
            self.start[b + 1] += self.start[b];
        }
        let mut next: Vec<u32> = self.start[..nb].to_vec();
        self.items.clear();
        self.items.resize(points.len(), 0);
        for (i, &b) in bins.iter().enumerate() {
            self.items[next[b] as usize] = i as u32;
            next[b] += 1;
        }
    }

    /// Number of columns and rows.
    pub(crate) fn dims(&self) -> (usize, usize) {
        (self.nx, self.ny)
    }

    /// Column and row of the bin holding `p` (clamped into the grid; NaN goes to bin 0).
    pub(crate) fn cell_of(&self, p: [f64; 2]) -> (usize, usize) {
        let cx = ((p[0] - self.x0) / self.h).floor();
        let cy = ((p[1] - self.y0) / self.h).floor();
        // `as` saturates (NaN -> 0), then clamp into the grid.
        let cx = (cx.max(0.0) as usize).min(self.nx - 1);
        let cy = (cy.max(0.0) as usize).min(self.ny - 1);
        (cx, cy)
    }

    fn bin_of(&self, p: [f64; 2]) -> usize {
        let (cx, cy) = self.cell_of(p);
        cy * self.nx + cx
    }

    /// Point indices of every bin, bin after bin (row-major).
    pub(crate) fn items(&self) -> &[u32] {
        &self.items
    }

    /// Positions in [`BinGrid::items`] of the points of bin (`cx`, `cy`).
    pub(crate) fn bin_range(&self, cx: usize, cy: usize) -> std::ops::Range<usize> {
        let b = cy * self.nx + cx;
        self.start[b] as usize..self.start[b + 1] as usize
    }

    /// Positions in [`BinGrid::items`] of the points of row `cy`.
    pub(crate) fn row_range(&self, cy: usize) -> std::ops::Range<usize> {
        self.start[cy * self.nx] as usize..self.start[(cy + 1) * self.nx] as usize
    }

    /// Point indices in bin (`cx`, `cy`).
    pub(crate) fn bin(&self, cx: usize, cy: usize) -> &[u32] {
        let b = cy * self.nx + cx;
        &self.items[self.start[b] as usize..self.start[b + 1] as usize]
    }

    /// Calls `f` with every point index in the bins at Chebyshev distance exactly `k` from bin
    /// (`cx`, `cy`), row by row. Returns false when the ring lies entirely outside the grid.
    pub(crate) fn for_ring(&self, cx: usize, cy: usize, k: usize, mut f: impl FnMut(u32)) -> bool {
        let (cx, cy, k) = (cx as i64, cy as i64, k as i64);
        let (nx, ny) = (self.nx as i64, self.ny as i64);
        let (x_lo, x_hi) = ((cx - k).max(0), (cx + k).min(nx - 1));
        let (y_lo, y_hi) = ((cy - k).max(0), (cy + k).min(ny - 1));
        let mut any = false;
        for y in y_lo..=y_hi {
            let full_row = (y - cy).abs() == k;
            let mut visit = |x: i64| {
                for &i in self.bin(x as usize, y as usize) {
                    f(i);
                }
            };
            if full_row {
                for x in x_lo..=x_hi {
                    visit(x);
                }
                any = true;
            } else {
                if cx - k >= 0 {
                    visit(cx - k);
                    any = true;
                }
                if k > 0 && cx + k < nx {
                    visit(cx + k);
                    any = true;
                }
            }
        }
        any
    }

    /// Lower bound on the distance from `p` to every point held in a bin outside the square of
    /// rings `0..=k` around bin (`cx`, `cy`); infinity when that square covers the whole grid.
    pub(crate) fn unseen_lower_bound(&self, p: [f64; 2], cx: usize, cy: usize, k: usize) -> f64 {
        // Slack for the rounding of the bin computation of points lying on a bin edge.
        let slack = 1e-9 * self.h;
        let mut lb = f64::INFINITY;
        if cx > k {
            let edge = self.x0 + (cx - k) as f64 * self.h;
            lb = lb.min((p[0] - edge).max(0.0));
        }
        if cx + k + 1 < self.nx {
            let edge = self.x0 + (cx + k + 1) as f64 * self.h;
            lb = lb.min((edge - p[0]).max(0.0));
        }
        if cy > k {
            let edge = self.y0 + (cy - k) as f64 * self.h;
            lb = lb.min((p[1] - edge).max(0.0));
        }
        if cy + k + 1 < self.ny {
            let edge = self.y0 + (cy + k + 1) as f64 * self.h;
            lb = lb.min((edge - p[1]).max(0.0));
        }
        (lb - slack).max(0.0)
    }

    /// True when the square of rings `0..=k` around (`cx`, `cy`) covers the whole grid.
    pub(crate) fn covers_all(&self, cx: usize, cy: usize, k: usize) -> bool {
        cx <= k && cy <= k && cx + k + 1 >= self.nx && cy + k + 1 >= self.ny
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rings_visit_every_point_once() {
        let pts: Vec<[f64; 2]> = (0..200)
            .map(|i| {
                let t = i as f64 * 0.618_033_988_75;
                [t.fract() * 10.0, (t * 7.3).fract() * 4.0]
            })
            .collect();
        let g = BinGrid::new([0.0, 0.0], [10.0, 4.0], 1.0, &pts);
        assert_eq!(g.items.len(), 200);
        let (cx, cy) = g.cell_of([3.2, 1.1]);
        let mut seen = vec![0u32; pts.len()];
        let mut k = 0;
        while !g.covers_all(cx, cy, k) {
            g.for_ring(cx, cy, k, |i| seen[i as usize] += 1);
            // Every unseen point is at least the bound away.
            let lb = g.unseen_lower_bound([3.2, 1.1], cx, cy, k);
            for (i, p) in pts.iter().enumerate() {
                if seen[i] == 0 {
                    let d = ((p[0] - 3.2).powi(2) + (p[1] - 1.1).powi(2)).sqrt();
                    assert!(d >= lb);
                }
            }
            k += 1;
        }
        g.for_ring(cx, cy, k, |i| seen[i as usize] += 1);
        assert!(seen.iter().all(|&s| s == 1));
    }
}
