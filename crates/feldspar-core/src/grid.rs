//! Neighbour search on a uniform cell grid.
//!
//! Cell size h = 2 R_max + skin, so every pair closer than R_i + R_j + skin lies in the same or an
//! adjacent cell. Particles are binned by a counting sort (cell order, then particle index), and
//! candidate pairs are produced per fixed chunk of particles, then concatenated in chunk order: the
//! list is sorted by (i, j) and identical for any thread count.

use crate::reduce::{n_chunks, CHUNK};
use rayon::prelude::*;

/// Candidate pairs (i < j) with |x_i - x_j| < R_i + R_j + skin, for which `exclude(i, j)` is false,
/// sorted by (i, j).
pub fn candidate_pairs<E>(x: &[[f64; 2]], r: &[f64], skin: f64, exclude: E) -> Vec<(u32, u32)>
where
    E: Fn(u32, u32) -> bool + Sync,
{
    let n = x.len();
    if n == 0 {
        return Vec::new();
    }
    let rmax = r.iter().cloned().fold(0.0, f64::max);
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for p in x {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let mut h = 2.0 * rmax + skin;
    // keep the number of cells proportional to the number of particles
    loop {
        let nx = ((hi[0] - lo[0]) / h).floor() as usize + 1;
        let ny = ((hi[1] - lo[1]) / h).floor() as usize + 1;
        if nx.saturating_mul(ny) <= 4 * n + 16 {
            break;
        }
        h *= 1.5;
    }
    let nx = ((hi[0] - lo[0]) / h).floor() as usize + 1;
    let ny = ((hi[1] - lo[1]) / h).floor() as usize + 1;
    let cell_of = |p: &[f64; 2]| -> (usize, usize) {
        let cx = (((p[0] - lo[0]) / h) as usize).min(nx - 1);
        let cy = (((p[1] - lo[1]) / h) as usize).min(ny - 1);
        (cx, cy)
    };
    let mut start = vec![0u32; nx * ny + 1];
    let cells: Vec<(usize, usize)> = x.iter().map(cell_of).collect();
    for &(cx, cy) in &cells {
        start[cy * nx + cx + 1] += 1;
    }
    for c in 0..nx * ny {
        start[c + 1] += start[c];
    }
    let mut fill = start.clone();
    let mut sorted = vec![0u32; n];
    for (i, &(cx, cy)) in cells.iter().enumerate() {
        let c = cy * nx + cx;
        sorted[fill[c] as usize] = i as u32;
        fill[c] += 1;
    }
    let chunks: Vec<Vec<(u32, u32)>> = (0..n_chunks(n))
        .into_par_iter()
        .map(|c| {
            let mut out = Vec::new();
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                let (cx, cy) = cells[i];
                let first = out.len();
                for yy in cy.saturating_sub(1)..=(cy + 1).min(ny - 1) {
                    for xx in cx.saturating_sub(1)..=(cx + 1).min(nx - 1) {
                        let cell = yy * nx + xx;
                        for &j in &sorted[start[cell] as usize..start[cell + 1] as usize] {
                            if (j as usize) <= i {
                                continue;
                            }
                            let dx = x[j as usize][0] - x[i][0];
                            let dy = x[j as usize][1] - x[i][1];
                            let reach = r[i] + r[j as usize] + skin;
                            if dx * dx + dy * dy < reach * reach && !exclude(i as u32, j) {
                                out.push((i as u32, j));
                            }
                        }
                    }
                }
                out[first..].sort_unstable();
            }
            out
        })
        .collect();
    chunks.concat()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_brute_force() {
        let mut x = Vec::new();
        let mut r = Vec::new();
        let mut s = 12345u64;
        let mut rnd = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s % 1_000_000) as f64 / 1e6
        };
        for _ in 0..3000 {
            x.push([rnd() * 0.1, rnd() * 0.05]);
            r.push(0.0005 + 0.0003 * rnd());
        }
        let skin = 0.0002;
        let got = candidate_pairs(&x, &r, skin, |i, j| (i + j) % 7 == 0);
        let mut want = Vec::new();
        for i in 0..x.len() {
            for j in i + 1..x.len() {
                let d = ((x[i][0] - x[j][0]).powi(2) + (x[i][1] - x[j][1]).powi(2)).sqrt();
                if d < r[i] + r[j] + skin && (i + j) % 7 != 0 {
                    want.push((i as u32, j as u32));
                }
            }
        }
        assert_eq!(got, want);
    }
}
