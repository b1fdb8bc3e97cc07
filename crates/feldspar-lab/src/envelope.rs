//! Failure envelopes from a series of confined tests (docs/lab-tests.md, "Failure envelope").
//!
//! * **Mohr-Coulomb**: the peaks (sigma_3, sigma_1) are fitted by least squares with the line
//!   sigma_1 = a + b sigma_3 (Jaeger, Cook and Zimmerman 2007, sec. 4.5), so that
//!   b = (1 + sin phi) / (1 - sin phi) and a = 2 c cos phi / (1 - sin phi):
//!   phi = asin((b - 1) / (b + 1)), c = a (1 - sin phi) / (2 cos phi) = a / (2 sqrt(b)).
//!   Their standard errors propagate those of a and b (with their covariance) to first order.
//! * **Hoek-Brown** (intact rock, Hoek and Brown 1980): sigma_1 = sigma_3 + sigma_ci
//!   sqrt(m_i sigma_3 / sigma_ci + 1), with sigma_ci the uniaxial strength. Squared it is
//!   linear in m_i, (sigma_1 - sigma_3)^2 - sigma_ci^2 = m_i sigma_ci sigma_3, and m_i is the
//!   least-squares slope of that line through the origin (Hoek and Brown's own fit).

use serde::{Deserialize, Serialize};

/// One test's peak: the confining stress and the axial stress at the peak (Pa, compression
/// positive).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Peak {
    /// sigma_3 (Pa).
    pub sigma_3: f64,
    /// sigma_1 at the peak (Pa).
    pub sigma_1: f64,
}

/// A least-squares line y = a + b x with its standard errors.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LineFit {
    /// Intercept a.
    pub a: f64,
    /// Slope b.
    pub b: f64,
    /// Standard error of a: s sqrt(1/n + xbar^2 / Sxx).
    pub se_a: f64,
    /// Standard error of b: s / sqrt(Sxx).
    pub se_b: f64,
    /// Covariance of a and b: -xbar s^2 / Sxx.
    pub cov_ab: f64,
    /// Coefficient of determination R^2 (1 for a perfect fit).
    pub r2: f64,
    /// Number of points.
    pub n: usize,
}

/// Ordinary least squares y = a + b x; s^2 = SSR / (n - 2) (0 for two points). None with
/// fewer than two points or a single distinct x.
pub fn fit_line(x: &[f64], y: &[f64]) -> Option<LineFit> {
    let n = x.len().min(y.len());
    if n < 2 {
        return None;
    }
    let nf = n as f64;
    let xm = x[..n].iter().sum::<f64>() / nf;
    let ym = y[..n].iter().sum::<f64>() / nf;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for k in 0..n {
        let (dx, dy) = (x[k] - xm, y[k] - ym);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    if sxx <= 0.0 {
        return None;
    }
    let b = sxy / sxx;
    let a = ym - b * xm;
    let ssr: f64 = (0..n).map(|k| (y[k] - a - b * x[k]).powi(2)).sum();
    let s2 = if n > 2 { ssr / (nf - 2.0) } else { 0.0 };
    Some(LineFit {
        a,
        b,
        se_a: (s2 * (1.0 / nf + xm * xm / sxx)).sqrt(),
        se_b: (s2 / sxx).sqrt(),
        cov_ab: -xm * s2 / sxx,
        r2: if syy > 0.0 { 1.0 - ssr / syy } else { 1.0 },
        n,
    })
}

/// The Mohr-Coulomb envelope of a series of peaks.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MohrCoulomb {
    /// The fitted line sigma_1 = a + b sigma_3 (Pa; b dimensionless).
    pub line: LineFit,
    /// Cohesion c = a / (2 sqrt(b)) (Pa).
    pub cohesion: f64,
    /// Its standard error (Pa).
    pub cohesion_se: f64,
    /// Friction angle phi = asin((b - 1) / (b + 1)) (degrees).
    pub friction_angle_deg: f64,
    /// Its standard error (degrees).
    pub friction_angle_se_deg: f64,
}

impl MohrCoulomb {
    /// Shear strength on the envelope at normal stress sigma (Pa): tau = c + sigma tan phi.
    pub fn tau(&self, sigma: f64) -> f64 {
        self.cohesion + sigma * self.friction_angle_deg.to_radians().tan()
    }
}

/// Fits Mohr-Coulomb to the peaks (at least two distinct sigma_3, and b > 1). Standard errors
/// to first order: dphi/db = 2 / ((b + 1)^2 cos phi) = 1 / ((b + 1) sqrt(b)); dc/da =
/// 1 / (2 sqrt(b)), dc/db = -a / (4 b^(3/2)), with the covariance of a and b.
pub fn mohr_coulomb(peaks: &[Peak]) -> Option<MohrCoulomb> {
    let x: Vec<f64> = peaks.iter().map(|p| p.sigma_3).collect();
    let y: Vec<f64> = peaks.iter().map(|p| p.sigma_1).collect();
    let line = fit_line(&x, &y)?;
    let (a, b) = (line.a, line.b);
    if b <= 1.0 {
        return None;
    }
    let phi = ((b - 1.0) / (b + 1.0)).asin();
    let dphi_db = 1.0 / ((b + 1.0) * b.sqrt());
    let cohesion = a / (2.0 * b.sqrt());
    let (dc_da, dc_db) = (1.0 / (2.0 * b.sqrt()), -a / (4.0 * b.powf(1.5)));
    let var_c = dc_da * dc_da * line.se_a * line.se_a
        + dc_db * dc_db * line.se_b * line.se_b
        + 2.0 * dc_da * dc_db * line.cov_ab;
    Some(MohrCoulomb {
        line,
        cohesion,
        cohesion_se: var_c.max(0.0).sqrt(),
        friction_angle_deg: phi.to_degrees(),
        friction_angle_se_deg: (dphi_db * line.se_b).to_degrees(),
    })
}

/// The Hoek-Brown envelope of intact rock.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HoekBrown {
    /// The uniaxial strength sigma_ci used (Pa).
    pub sigma_ci: f64,
    /// m_i.
    pub m_i: f64,
    /// Its standard error.
    pub m_i_se: f64,
    /// Number of peaks fitted.
    pub n: usize,
}

impl HoekBrown {
    /// sigma_1 at the peak for a confining stress sigma_3 (Pa):
    /// sigma_3 + sigma_ci sqrt(m_i sigma_3 / sigma_ci + 1).
    pub fn sigma_1(&self, sigma_3: f64) -> f64 {
        sigma_3 + self.sigma_ci * (self.m_i * sigma_3 / self.sigma_ci + 1.0).max(0.0).sqrt()
    }
}

/// Fits m_i with sigma_ci given: y = (sigma_1 - sigma_3)^2 - sigma_ci^2 against
/// x = sigma_ci sigma_3, m_i = sum x y / sum x^2, its standard error
/// sqrt(s^2 / sum x^2) with s^2 = sum (y - m_i x)^2 / (n - 1) (0 for one point). None without a
/// confined peak or with sigma_ci <= 0.
pub fn hoek_brown(peaks: &[Peak], sigma_ci: f64) -> Option<HoekBrown> {
    if sigma_ci.is_nan() || sigma_ci <= 0.0 {
        return None;
    }
    let xy: Vec<(f64, f64)> = peaks
        .iter()
        .map(|p| {
            (
                sigma_ci * p.sigma_3,
                (p.sigma_1 - p.sigma_3).powi(2) - sigma_ci * sigma_ci,
            )
        })
        .collect();
    let sxx: f64 = xy.iter().map(|(x, _)| x * x).sum();
    if sxx <= 0.0 {
        return None;
    }
    let m_i = xy.iter().map(|(x, y)| x * y).sum::<f64>() / sxx;
    let n = xy.len();
    let ssr: f64 = xy.iter().map(|(x, y)| (y - m_i * x).powi(2)).sum();
    let s2 = if n > 1 { ssr / (n as f64 - 1.0) } else { 0.0 };
    Some(HoekBrown {
        sigma_ci,
        m_i,
        m_i_se: (s2 / sxx).sqrt(),
        n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn peaks_of(f: impl Fn(f64) -> f64, s3: &[f64]) -> Vec<Peak> {
        s3.iter()
            .map(|&s| Peak {
                sigma_3: s,
                sigma_1: f(s),
            })
            .collect()
    }

    /// Exact data on a Mohr-Coulomb line give its c and phi back with zero standard errors.
    #[test]
    fn mohr_coulomb_of_exact_data() {
        let (c, phi) = (25e6, 50f64.to_radians());
        let b = (1.0 + phi.sin()) / (1.0 - phi.sin());
        let a = 2.0 * c * phi.cos() / (1.0 - phi.sin());
        let p = peaks_of(|s| a + b * s, &[0.0, 5e6, 10e6, 20e6]);
        let m = mohr_coulomb(&p).unwrap();
        assert!((m.cohesion - c).abs() < 1e-6 * c, "{}", m.cohesion);
        assert!((m.friction_angle_deg - 50.0).abs() < 1e-9);
        assert!(m.cohesion_se < 1e-3 && m.friction_angle_se_deg < 1e-9);
        assert!((m.line.r2 - 1.0).abs() < 1e-12);
        // the envelope touches each Mohr circle: the circle's distance to the line
        // tau = c + sigma tan phi equals its radius
        for q in &p {
            let (centre, radius) = (0.5 * (q.sigma_1 + q.sigma_3), 0.5 * (q.sigma_1 - q.sigma_3));
            let d = m.tau(centre) * phi.cos();
            assert!((d - radius).abs() < 1e-6 * radius, "{d} {radius}");
        }
        // no envelope from one confining stress, or a slope below 1
        assert!(mohr_coulomb(&p[..1]).is_none());
        assert!(mohr_coulomb(&peaks_of(|s| 1e8 + 0.5 * s, &[0.0, 1e7])).is_none());
    }

    /// The standard errors are the spread of the estimates: over many noisy series the
    /// standard deviation of b, phi and c matches the mean standard error within 10 %.
    #[test]
    fn mohr_coulomb_standard_errors_are_the_spread() {
        let (a, b, noise) = (100e6, 5.0, 4e6);
        let s3 = [0.0, 5e6, 10e6, 15e6, 20e6, 30e6];
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let trials = 4000;
        let (mut bs, mut phis, mut cs) = (Vec::new(), Vec::new(), Vec::new());
        let (mut se_b, mut se_phi, mut se_c) = (0.0, 0.0, 0.0);
        for _ in 0..trials {
            let p: Vec<Peak> = s3
                .iter()
                .map(|&s| {
                    // a normal deviate from the sum of 12 uniforms
                    let z: f64 = (0..12).map(|_| rng.gen::<f64>()).sum::<f64>() - 6.0;
                    Peak {
                        sigma_3: s,
                        sigma_1: a + b * s + noise * z,
                    }
                })
                .collect();
            let m = mohr_coulomb(&p).unwrap();
            bs.push(m.line.b);
            phis.push(m.friction_angle_deg);
            cs.push(m.cohesion);
            se_b += m.line.se_b / trials as f64;
            se_phi += m.friction_angle_se_deg / trials as f64;
            se_c += m.cohesion_se / trials as f64;
        }
        let sd = |v: &[f64]| {
            let m = v.iter().sum::<f64>() / v.len() as f64;
            (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
        };
        for (name, spread, se) in [
            ("b", sd(&bs), se_b),
            ("phi", sd(&phis), se_phi),
            ("c", sd(&cs), se_c),
        ] {
            assert!(
                (spread - se).abs() < 0.1 * spread,
                "{name}: spread {spread:e}, mean standard error {se:e}"
            );
        }
    }

    /// Exact Hoek-Brown data give m_i back with zero standard error; the criterion passes
    /// through sigma_ci at sigma_3 = 0.
    #[test]
    fn hoek_brown_of_exact_data() {
        let (sci, mi) = (150e6, 22.0);
        let f = |s: f64| s + sci * (mi * s / sci + 1.0).sqrt();
        let p = peaks_of(f, &[0.0, 5e6, 10e6, 20e6, 40e6]);
        let h = hoek_brown(&p, sci).unwrap();
        assert!((h.m_i - mi).abs() < 1e-9 * mi, "{}", h.m_i);
        assert!(h.m_i_se < 1e-9);
        assert_eq!(h.sigma_1(0.0), sci);
        assert!((h.sigma_1(20e6) - f(20e6)).abs() < 1e-6);
        // a wrong sigma_ci misfits: the standard error grows
        let off = hoek_brown(&p, 0.9 * sci).unwrap();
        assert!(off.m_i_se > 0.01 * off.m_i, "{off:?}");
        assert!(hoek_brown(&p[..1], sci).is_none(), "no confined peak");
    }
}
