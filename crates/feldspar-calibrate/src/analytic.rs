//! An analytic stand-in for a rock specimen, to test and compare optimizers without running
//! the engine (tests/driver.rs, examples/optimizers.rs).
//!
//! Four factors x = (s, k, c, t) on the stiffnesses, the stiffness ratio, the cohesion and the
//! tensile strength give
//!
//! * E = E0 s^1.1 g(2k)/g(2), g(r) = (1 + 1/r)/(3 + 1/r) (the lattice's dependence on kn/ks),
//! * nu = 0.15 k^0.6,
//! * UCS = 90 MPa c^0.8 t^0.25,
//! * BTS = 11 MPa t^0.95 c^0.05,
//!
//! power laws near, but not equal to, the exponents of the physics-based first guess; each
//! seed scales every value by 1 + 0.01 sin(1.7 (seed + 1)).

use std::collections::BTreeMap;

use crate::driver::{Evaluate, Observation};
use crate::model::{Binding, Method, Metric, Needs, Parameter, Problem, Role, Stage, Target};

/// E at x = (1, 1, 1, 1), Pa.
pub const E0: f64 = 40e9;

/// The metrics at x (one realization, no scatter).
pub fn specimen(x: &[f64]) -> BTreeMap<Metric, f64> {
    let (s, k, c, t) = (x[0], x[1], x[2], x[3]);
    let g = |r: f64| (1.0 + 1.0 / r) / (3.0 + 1.0 / r);
    let mut m = BTreeMap::new();
    m.insert(
        Metric::YoungsModulus,
        E0 * s.powf(1.1) * g(2.0 * k) / g(2.0),
    );
    m.insert(Metric::PoissonRatio, 0.15 * k.powf(0.6));
    m.insert(Metric::Ucs, 90e6 * c.powf(0.8) * t.powf(0.25));
    m.insert(Metric::Bts, 11e6 * t.powf(0.95) * c.powf(0.05));
    m
}

/// The scatter factor of realization `seed` (0-based).
pub fn scatter(seed: usize) -> f64 {
    1.0 + 0.01 * ((seed as f64 + 1.0) * 1.7).sin()
}

/// An [`Evaluate`]r of [`specimen`] over `seeds` realizations, which can be made to fail after
/// a number of points (as an interrupted calibration does).
#[derive(Debug, Clone, Default)]
pub struct AnalyticSpecimen {
    /// Realizations per point.
    pub seeds: usize,
    /// Fail after this many points.
    pub stop_after: Option<usize>,
    /// Points evaluated so far.
    pub points: usize,
}

impl Evaluate for AnalyticSpecimen {
    type Error = String;
    fn evaluate(&mut self, points: &[Vec<f64>], needs: Needs) -> Result<Vec<Observation>, String> {
        let mut out = Vec::new();
        for x in points {
            if self.stop_after == Some(self.points) {
                return Err(format!("stopped after {} points", self.points));
            }
            self.points += 1;
            let mut samples: BTreeMap<Metric, Vec<f64>> = BTreeMap::new();
            for s in 0..self.seeds {
                for (k, v) in specimen(x) {
                    let wanted = if k == Metric::Bts {
                        needs.bts
                    } else {
                        needs.ucs
                    };
                    if wanted {
                        samples.entry(k).or_default().push(v * scatter(s));
                    }
                }
            }
            out.push(Observation { samples });
        }
        Ok(out)
    }
}

/// A factor on one key, searched on a log scale in [lo, hi] from 1.
pub fn factor(name: &str, key: &str, lo: f64, hi: f64) -> Parameter {
    Parameter {
        name: name.into(),
        binding: Binding::Scale {
            keys: vec![(key.into(), 1.0)],
        },
        lo,
        hi,
        log: true,
        start: 1.0,
        roles: vec![Role::of_key(key)],
    }
}

/// The Alashan-like problem: E 49.5 GPa, nu 0.24, UCS 136 MPa, BTS 9.4 MPa within
/// `tolerance`, in an elastic and a strength stage of `budget` evaluations each.
pub fn alashan_like(method: Method, tolerance: f64, budget: usize) -> Problem {
    let t = |metric, value| Target {
        metric,
        value,
        tolerance,
    };
    Problem {
        targets: vec![
            t(Metric::YoungsModulus, 49.5e9),
            t(Metric::PoissonRatio, 0.24),
            t(Metric::Ucs, 136e6),
            t(Metric::Bts, 9.4e6),
        ],
        parameters: vec![
            factor("stiffness", "minerals.quartz.emod", 0.5, 3.0),
            factor("kratio", "minerals.quartz.kratio", 0.5, 4.0),
            factor("cohesion", "minerals.quartz.pb_coh", 0.5, 3.0),
            factor("tension", "minerals.quartz.pb_ten", 0.3, 3.0),
        ],
        stages: vec![
            Stage {
                name: "elastic".into(),
                targets: vec![0, 1],
                parameters: vec![0, 1],
                budget,
            },
            Stage {
                name: "strength".into(),
                targets: vec![2, 3],
                parameters: vec![2, 3],
                budget,
            },
        ],
        method,
        batch: 2,
        seed: 7,
        newton_steps: 4,
        stiffness_ratio: 2.0,
    }
}
