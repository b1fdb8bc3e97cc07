//! Calibration of a model's micro-parameters to laboratory values (docs/calibration.md).
//!
//! A [`Problem`] names targets (E, nu, UCS, BTS, UCS/BTS, the strain at the peak, crack
//! fractions, each with a relative tolerance), free parameters (a job-file key, or one factor
//! on several keys: tied parameters) with bounds, and stages that pair targets with the
//! parameters that move them (the elastic properties first, with the stiffnesses; then the
//! strengths). [`calibrate`] runs it against an [`Evaluate`]r that measures points (the CLI
//! runs the tests for every seed and returns the per-seed values):
//!
//! 1. each stage starts from where the one before ended and measures that point;
//! 2. quasi-Newton steps in log space from a physics-based Jacobian ([`Metric::sensitivity`]:
//!    E in proportion to the stiffnesses, nu from the lattice closed form, strengths in
//!    proportion to the bond strengths), corrected by Broyden's update after every step;
//! 3. where those stall, efficient global optimization (egobox: a Gaussian-process surrogate
//!    of ln(1 + objective), batches of points of highest expected improvement) over the
//!    stage's parameters, seeded;
//! 4. the result is measured once more with every test.
//!
//! Every proposal depends only on the problem and the values measured before it.

#![forbid(unsafe_code)]

pub mod analytic;
pub mod driver;
pub mod model;
pub mod newton;

pub use driver::{
    calibrate, Estimate, Evaluate, Evaluation, Observation, Outcome, Phase, StageOutcome,
};
pub use model::{Binding, Method, Metric, Needs, Parameter, Problem, Role, Stage, Target};
