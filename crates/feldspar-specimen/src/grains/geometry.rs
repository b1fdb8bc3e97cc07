//! Convex-polygon helpers: half-plane clipping with edge labels, area, point tests.

/// Label of a polygon edge: the site that cut it, or `NONE` for the domain boundary.
pub(crate) const NONE: u32 = u32::MAX;

/// A convex polygon (counter-clockwise) whose edge `k` (from `v[k]` to `v[k + 1]`) carries label
/// `labels[k]`.
#[derive(Debug, Clone, Default)]
pub(crate) struct LabelledPolygon {
    pub(crate) v: Vec<[f64; 2]>,
    pub(crate) labels: Vec<u32>,
}

impl LabelledPolygon {
    /// Polygon from vertices, every edge labelled `NONE`.
    pub(crate) fn from_vertices(v: Vec<[f64; 2]>) -> Self {
        let labels = vec![NONE; v.len()];
        LabelledPolygon { v, labels }
    }

    /// True when fewer than three vertices are left.
    pub(crate) fn is_empty(&self) -> bool {
        self.v.len() < 3
    }

    /// Keeps the part where `n . q <= c`; the new edge along the line gets `label`. Vertices
    /// closer than `eps` to their predecessor are merged. `scratch` is reused storage.
    pub(crate) fn clip(
        &mut self,
        n: [f64; 2],
        c: f64,
        label: u32,
        eps: f64,
        scratch: &mut LabelledPolygon,
    ) {
        let m = self.v.len();
        if m < 3 {
            return;
        }
        // Fast paths: all inside (nothing to do) or all outside (empty).
        let mut any_out = false;
        let mut any_in = false;
        for q in &self.v {
            if dot(n, *q) - c > 0.0 {
                any_out = true;
            } else {
                any_in = true;
            }
        }
        if !any_out {
            return;
        }
        if !any_in {
            self.v.clear();
            self.labels.clear();
            return;
        }
        scratch.v.clear();
        scratch.labels.clear();
        for k in 0..m {
            let a = self.v[k];
            let b = self.v[(k + 1) % m];
            let sa = dot(n, a) - c;
            let sb = dot(n, b) - c;
            let a_in = sa <= 0.0;
            let b_in = sb <= 0.0;
            if a_in {
                scratch.v.push(a);
                scratch.labels.push(self.labels[k]);
                if !b_in {
                    scratch.v.push(lerp(a, b, sa / (sa - sb)));
                    scratch.labels.push(label);
                }
            } else if b_in {
                scratch.v.push(lerp(a, b, sa / (sa - sb)));
                scratch.labels.push(self.labels[k]);
            }
        }
        scratch.dedup(eps);
        std::mem::swap(self, scratch);
    }

    /// Merges vertices closer than `eps` to the previous one (cyclically); the surviving vertex
    /// takes the label of the edge that follows the removed one.
    fn dedup(&mut self, eps: f64) {
        let eps2 = eps * eps;
        let mut k = 0;
        while self.v.len() >= 2 && k < self.v.len() {
            let m = self.v.len();
            let next = (k + 1) % m;
            if dist2(self.v[k], self.v[next]) < eps2 {
                // Edge k is degenerate: drop vertex `next`, vertex k starts edge `next`'s line.
                self.labels[k] = self.labels[next];
                self.v.remove(next);
                self.labels.remove(next);
                if next < k {
                    k -= 1;
                }
            } else {
                k += 1;
            }
        }
        if self.v.len() < 3 {
            self.v.clear();
            self.labels.clear();
        }
    }
}

/// Signed area (positive for counter-clockwise).
pub(crate) fn signed_area(v: &[[f64; 2]]) -> f64 {
    let m = v.len();
    if m < 3 {
        return 0.0;
    }
    let mut s = 0.0;
    for k in 0..m {
        let a = v[k];
        let b = v[(k + 1) % m];
        s += a[0] * b[1] - a[1] * b[0];
    }
    0.5 * s
}

/// True when `p` is inside or on the convex counter-clockwise polygon `v`, with tolerance `tol`
/// (a length).
pub(crate) fn convex_contains(v: &[[f64; 2]], p: [f64; 2], tol: f64) -> bool {
    let m = v.len();
    if m < 3 {
        return false;
    }
    for k in 0..m {
        let a = v[k];
        let b = v[(k + 1) % m];
        let e = sub(b, a);
        let len = norm(e);
        if len == 0.0 {
            continue;
        }
        if cross(e, sub(p, a)) < -tol * len {
            return false;
        }
    }
    true
}

#[inline]
pub(crate) fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

#[inline]
pub(crate) fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

#[inline]
pub(crate) fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

#[inline]
pub(crate) fn norm(a: [f64; 2]) -> f64 {
    a[0].hypot(a[1])
}

#[inline]
pub(crate) fn dist2(a: [f64; 2], b: [f64; 2]) -> f64 {
    let d = sub(a, b);
    dot(d, d)
}

#[inline]
fn lerp(a: [f64; 2], b: [f64; 2], t: f64) -> [f64; 2] {
    [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clip_square_keeps_labels() {
        let mut p =
            LabelledPolygon::from_vertices(vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        let mut s = LabelledPolygon::default();
        // Keep x <= 0.5.
        p.clip([1.0, 0.0], 0.5, 7, 1e-12, &mut s);
        assert_eq!(p.v.len(), 4);
        assert!((signed_area(&p.v) - 0.5).abs() < 1e-15);
        assert_eq!(p.labels.iter().filter(|&&l| l == 7).count(), 1);
        // The edge labelled 7 lies on x = 0.5.
        let k = p.labels.iter().position(|&l| l == 7).unwrap();
        assert_eq!(p.v[k][0], 0.5);
        assert_eq!(p.v[(k + 1) % 4][0], 0.5);
        // A cut through a vertex leaves no zero-length edge.
        p.clip([2.0, 1.0], 1.0, 8, 1e-12, &mut s);
        assert_eq!(p.v.len(), 3);
        assert!((signed_area(&p.v) - 0.25).abs() < 1e-15);
        assert_eq!(p.labels, vec![NONE, 8, NONE]);
        assert!(convex_contains(&p.v, [0.2, 0.2], 0.0));
        assert!(!convex_contains(&p.v, [0.4, 0.4], 0.0));
        p.clip([-1.0, 0.0], -2.0, 9, 1e-12, &mut s);
        assert!(p.is_empty());
    }
}
