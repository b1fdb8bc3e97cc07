//! Quasi-Newton steps in log space from a physics-based Jacobian (docs/calibration.md).
//!
//! Each target's residual is r_k = ln(m_k / t_k). Near the solution the metrics behave as
//! power laws of the parameters, so ln m is close to linear in the search coordinates u (ln p
//! for a log-scale parameter): r(u + du) ~ r(u) + J du. J starts from the closed forms of
//! [`crate::Metric::sensitivity`] and is corrected after every step by Broyden's rank-one
//! update J += (dr - J du) du^T / (du^T du), so that after a step or two it holds the
//! measured sensitivities.

/// A dense row-major matrix of targets x parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Jacobian {
    /// Rows (targets).
    pub rows: usize,
    /// Columns (parameters).
    pub cols: usize,
    /// Entries, row-major.
    pub a: Vec<f64>,
}

impl Jacobian {
    /// A zero matrix.
    pub fn zeros(rows: usize, cols: usize) -> Self {
        Jacobian {
            rows,
            cols,
            a: vec![0.0; rows * cols],
        }
    }

    /// Entry (i, j).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.a[i * self.cols + j]
    }

    /// Sets entry (i, j).
    pub fn set(&mut self, i: usize, j: usize, v: f64) {
        self.a[i * self.cols + j] = v;
    }

    /// J du.
    pub fn apply(&self, du: &[f64]) -> Vec<f64> {
        (0..self.rows)
            .map(|i| (0..self.cols).map(|j| self.get(i, j) * du[j]).sum())
            .collect()
    }

    /// Broyden's update from a step `du` that changed the residuals by `dr`.
    pub fn broyden(&mut self, du: &[f64], dr: &[f64]) {
        let nn: f64 = du.iter().map(|d| d * d).sum();
        if nn <= 1e-300 {
            return;
        }
        let jdu = self.apply(du);
        for i in 0..self.rows {
            let e = (dr[i] - jdu[i]) / nn;
            if !e.is_finite() {
                continue;
            }
            for (j, &d) in du.iter().enumerate() {
                let v = self.get(i, j) + e * d;
                self.set(i, j, v);
            }
        }
    }
}

/// The step du that minimises sum_k w_k^2 (r_k + (J du)_k)^2 + lambda |du|^2 (Levenberg's
/// damping, lambda relative to the largest diagonal of the normal matrix), each component
/// then limited to `max_step` with the direction kept.
pub fn step(j: &Jacobian, r: &[f64], w: &[f64], lambda: f64, max_step: f64) -> Vec<f64> {
    let n = j.cols;
    // normal equations (J^T W^2 J + lambda D) du = -J^T W^2 r
    let mut m = vec![0.0; n * n];
    let mut b = vec![0.0; n];
    for k in 0..j.rows {
        let w2 = w[k] * w[k];
        for p in 0..n {
            b[p] -= j.get(k, p) * w2 * r[k];
            for q in 0..n {
                m[p * n + q] += j.get(k, p) * w2 * j.get(k, q);
            }
        }
    }
    let diag_max = (0..n).map(|p| m[p * n + p]).fold(0.0f64, f64::max);
    if diag_max <= 0.0 {
        return vec![0.0; n];
    }
    for p in 0..n {
        m[p * n + p] += lambda * diag_max;
    }
    let Some(mut du) = solve(&mut m, &mut b, n) else {
        return vec![0.0; n];
    };
    let largest = du.iter().fold(0.0f64, |a, d| a.max(d.abs()));
    if largest > max_step {
        for d in &mut du {
            *d *= max_step / largest;
        }
    }
    du
}

/// Gaussian elimination with partial pivoting of the n x n system m x = b (m, b consumed).
fn solve(m: &mut [f64], b: &mut [f64], n: usize) -> Option<Vec<f64>> {
    for c in 0..n {
        let p = (c..n).max_by(|&x, &y| m[x * n + c].abs().total_cmp(&m[y * n + c].abs()))?;
        if m[p * n + c].abs() < 1e-300 {
            return None;
        }
        if p != c {
            for q in 0..n {
                m.swap(p * n + q, c * n + q);
            }
            b.swap(p, c);
        }
        for r in c + 1..n {
            let f = m[r * n + c] / m[c * n + c];
            for q in c..n {
                m[r * n + q] -= f * m[c * n + q];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = vec![0.0; n];
    for c in (0..n).rev() {
        let s: f64 = (c + 1..n).map(|q| m[c * n + q] * x[q]).sum();
        x[c] = (b[c] - s) / m[c * n + c];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_linear_problem_is_solved_in_one_step() {
        // r(u) = A u - c with A known exactly: one undamped step lands on the solution
        let mut j = Jacobian::zeros(2, 2);
        j.set(0, 0, 1.0);
        j.set(0, 1, 0.3);
        j.set(1, 0, -0.2);
        j.set(1, 1, 0.9);
        let c = [0.4, -0.1];
        let r: Vec<f64> = c.iter().map(|v| -v).collect(); // at u = 0
        let du = step(&j, &r, &[1.0, 1.0], 0.0, 10.0);
        let res = j.apply(&du);
        for k in 0..2 {
            assert!((res[k] - c[k]).abs() < 1e-12, "{res:?}");
        }
    }

    #[test]
    fn broyden_learns_the_sensitivity_along_the_step() {
        let mut j = Jacobian::zeros(1, 2);
        j.set(0, 0, 1.0);
        // the true sensitivity along u0 is 2: after the step, J du reproduces the change
        j.broyden(&[0.5, 0.0], &[1.0]);
        assert!((j.get(0, 0) - 2.0).abs() < 1e-12);
        assert_eq!(j.get(0, 1), 0.0);
    }

    #[test]
    fn the_step_is_limited_with_its_direction_kept() {
        let mut j = Jacobian::zeros(2, 2);
        j.set(0, 0, 1.0);
        j.set(1, 1, 1.0);
        let du = step(&j, &[-4.0, -2.0], &[1.0, 1.0], 0.0, 1.0);
        assert!(
            (du[0] - 1.0).abs() < 1e-12 && (du[1] - 0.5).abs() < 1e-12,
            "{du:?}"
        );
    }

    #[test]
    fn a_target_no_parameter_moves_gives_no_step() {
        let j = Jacobian::zeros(1, 2);
        assert_eq!(step(&j, &[1.0], &[1.0], 1e-6, 1.0), vec![0.0, 0.0]);
    }
}
