//! What a calibration is made of: measured quantities ([`Metric`]), laboratory targets
//! ([`Target`]), free parameters ([`Parameter`]) and the stages that pair them ([`Stage`]).

use serde::{Deserialize, Serialize};

/// A quantity a calibration can aim at, read from the runs' `summary.json`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    /// Young's modulus of the UCS test, Pa.
    YoungsModulus,
    /// Poisson's ratio of the UCS test.
    PoissonRatio,
    /// Uniaxial compressive strength (peak axial stress), Pa.
    Ucs,
    /// Brazilian tensile strength 2F/(pi D t), Pa.
    Bts,
    /// UCS over BTS, of the same seed.
    UcsBtsRatio,
    /// Axial strain at the UCS peak.
    StrainAtPeak,
    /// Intragrain cracks (broken parallel bonds) over all cracks, in the UCS test.
    IntragrainCrackFraction,
    /// Tensile cracks over all cracks, in the UCS test.
    TensileCrackFraction,
}

/// Which tests a metric needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Needs {
    /// The UCS test.
    pub ucs: bool,
    /// The Brazilian test.
    pub bts: bool,
}

impl Metric {
    /// Every metric, in the order of tables.
    pub const ALL: [Metric; 8] = [
        Metric::YoungsModulus,
        Metric::PoissonRatio,
        Metric::Ucs,
        Metric::Bts,
        Metric::UcsBtsRatio,
        Metric::StrainAtPeak,
        Metric::IntragrainCrackFraction,
        Metric::TensileCrackFraction,
    ];

    /// The name in calibration files and tables.
    pub fn name(self) -> &'static str {
        match self {
            Metric::YoungsModulus => "youngs_modulus",
            Metric::PoissonRatio => "poisson_ratio",
            Metric::Ucs => "ucs",
            Metric::Bts => "bts",
            Metric::UcsBtsRatio => "ucs_bts_ratio",
            Metric::StrainAtPeak => "strain_at_peak",
            Metric::IntragrainCrackFraction => "intragrain_crack_fraction",
            Metric::TensileCrackFraction => "tensile_crack_fraction",
        }
    }

    /// The metric of a name, if it is one.
    pub fn from_name(name: &str) -> Option<Metric> {
        Metric::ALL.into_iter().find(|m| m.name() == name)
    }

    /// Whether its values are stresses (Pa; given in files as numbers or strings with units).
    pub fn is_stress(self) -> bool {
        matches!(self, Metric::YoungsModulus | Metric::Ucs | Metric::Bts)
    }

    /// The factor from SI to the unit of tables and figures, and that unit.
    pub fn display_unit(self) -> (f64, &'static str) {
        match self {
            Metric::YoungsModulus => (1e-9, "GPa"),
            Metric::Ucs | Metric::Bts => (1e-6, "MPa"),
            Metric::StrainAtPeak => (100.0, "%"),
            _ => (1.0, ""),
        }
    }

    /// The tests it is read from.
    pub fn needs(self) -> Needs {
        match self {
            Metric::Bts => Needs {
                ucs: false,
                bts: true,
            },
            Metric::UcsBtsRatio => Needs {
                ucs: true,
                bts: true,
            },
            _ => Needs {
                ucs: true,
                bts: false,
            },
        }
    }

    /// Whether it is an elastic property (read before the specimen is damaged): strengths and
    /// friction do not move it.
    pub fn is_elastic(self) -> bool {
        matches!(self, Metric::YoungsModulus | Metric::PoissonRatio)
    }

    /// Whether a parameter in `role` can move this metric at all. Elastic metrics depend on
    /// the stiffnesses (and on anything the model does not classify), not on strengths or
    /// friction: a bonded assembly below its first crack is a network of linear springs.
    pub fn affected_by(self, role: Role) -> bool {
        !self.is_elastic() || matches!(role, Role::Stiffness | Role::StiffnessRatio | Role::Other)
    }

    /// The physics-based first-guess sensitivity d ln(metric) / d ln(p) of a parameter in
    /// `role`, `r` being the effective normal-to-shear stiffness ratio of the material.
    ///
    /// * E: an assembly of springs whose stiffnesses all scale by s has E scaled by s
    ///   (exponent 1); the stiffness ratio r = kn/ks enters as in the hexagonal lattice of equal
    ///   disks, E = 2 sqrt(3) kn (kn + ks) / (t (3 kn + ks)) (docs/reference/closed-forms.md),
    ///   which at fixed kn is g(r) = (1 + 1/r)/(3 + 1/r): d ln g / d ln r = -2/((r+1)(3r+1)).
    /// * nu: the lattice's nu = (r - 1)/(3 r + 1), d ln nu / d ln r = 4 r/((r - 1)(3 r + 1)).
    /// * UCS: bonds fail mostly in shear under compression (cohesion 0.7, tension 0.3 of the
    ///   exponent; both together 1: strengths in stress units scale the peak in proportion).
    /// * BTS: tension 0.9, cohesion 0.1. UCS/BTS: their quotient. Strain at peak: UCS/E.
    ///
    /// These only set the direction of the first steps; measured differences replace them
    /// (Broyden's update, [`crate::newton`]). Crack fractions get no guess.
    pub fn sensitivity(self, role: Role, r: f64) -> f64 {
        let r = r.max(1.0 + 1e-3);
        let e_r = -2.0 / ((r + 1.0) * (3.0 * r + 1.0));
        let nu_r = 4.0 * r / ((r - 1.0) * (3.0 * r + 1.0));
        let (ucs_t, ucs_c) = (0.3, 0.7);
        let (bts_t, bts_c) = (0.9, 0.1);
        match (self, role) {
            (Metric::YoungsModulus, Role::Stiffness) => 1.0,
            (Metric::YoungsModulus, Role::StiffnessRatio) => e_r,
            (Metric::PoissonRatio, Role::StiffnessRatio) => nu_r,
            (Metric::Ucs, Role::Tension) => ucs_t,
            (Metric::Ucs, Role::Cohesion) => ucs_c,
            (Metric::Bts, Role::Tension) => bts_t,
            (Metric::Bts, Role::Cohesion) => bts_c,
            (Metric::UcsBtsRatio, Role::Tension) => ucs_t - bts_t,
            (Metric::UcsBtsRatio, Role::Cohesion) => ucs_c - bts_c,
            (Metric::StrainAtPeak, Role::Tension) => ucs_t,
            (Metric::StrainAtPeak, Role::Cohesion) => ucs_c,
            (Metric::StrainAtPeak, Role::Stiffness) => -1.0,
            (Metric::StrainAtPeak, Role::StiffnessRatio) => -e_r,
            _ => 0.0,
        }
    }
}

/// What a job-file property does, from its name (the last part of its key).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// A modulus or stiffness factor: `emod`, `pb_emod`, `sj_kn_factor`, `sj_ks_factor`.
    Stiffness,
    /// A normal-to-shear stiffness ratio: `kratio`, `pb_kratio`.
    StiffnessRatio,
    /// A tensile strength: `pb_ten`, `sj_ten`.
    Tension,
    /// A cohesion: `pb_coh`, `sj_coh`.
    Cohesion,
    /// A friction coefficient or angle: `fric`, `pb_fa`, `sj_fa`, `sj_fric`.
    Friction,
    /// Anything else (radius multipliers, moment factor, ...): assumed to move every metric.
    Other,
}

impl Role {
    /// The role of a dotted job-file key, from its last part.
    pub fn of_key(key: &str) -> Role {
        match key.rsplit('.').next().unwrap_or(key) {
            "emod" | "pb_emod" | "sj_kn_factor" | "sj_ks_factor" => Role::Stiffness,
            "kratio" | "pb_kratio" => Role::StiffnessRatio,
            "pb_ten" | "sj_ten" => Role::Tension,
            "pb_coh" | "sj_coh" => Role::Cohesion,
            "fric" | "pb_fa" | "sj_fa" | "sj_fric" => Role::Friction,
            _ => Role::Other,
        }
    }
}

/// A laboratory value to reach.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Target {
    /// What is measured.
    pub metric: Metric,
    /// The laboratory value, SI.
    pub value: f64,
    /// The accepted relative error |m - value| / value.
    pub tolerance: f64,
}

impl Target {
    /// The relative error (m - value)/value of a measured mean `m`.
    pub fn relative_error(&self, m: f64) -> f64 {
        (m - self.value) / self.value
    }

    /// Whether a measured mean is within the tolerance.
    pub fn met(&self, m: f64) -> bool {
        self.relative_error(m).abs() <= self.tolerance
    }
}

/// How a parameter's value is applied to the job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Binding {
    /// The value is the key's value (SI).
    Key {
        /// The dotted job-file key.
        key: String,
    },
    /// The value is a factor on the base job's value of every key (tied parameters): key k
    /// gets `factor * base_k`.
    Scale {
        /// The keys and their base values (SI).
        keys: Vec<(String, f64)>,
    },
}

/// A free parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Parameter {
    /// Its name in tables.
    pub name: String,
    /// What it sets.
    pub binding: Binding,
    /// Lower bound (SI, or a factor).
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Whether it is searched on a log scale (bounds > 0).
    pub log: bool,
    /// The value the calibration starts from: the base job's (a factor starts at 1).
    pub start: f64,
    /// The roles of the keys it sets.
    pub roles: Vec<Role>,
}

impl Parameter {
    /// The search coordinate of a value: ln(value) on a log scale, else the value.
    pub fn to_coord(&self, v: f64) -> f64 {
        if self.log {
            v.ln()
        } else {
            v
        }
    }

    /// The value of a search coordinate.
    pub fn from_coord(&self, u: f64) -> f64 {
        if self.log {
            u.exp()
        } else {
            u
        }
    }

    /// The search interval.
    pub fn coord_bounds(&self) -> (f64, f64) {
        (self.to_coord(self.lo), self.to_coord(self.hi))
    }

    /// The job-file keys this parameter sets at `v`, with their values (SI numbers): the key
    /// itself, or each scaled key at `v` times its base value. The caller writes them as
    /// `key=value` overrides (feldspar-cli, with `feldspar_config::toml_number`).
    pub fn settings(&self, v: f64) -> Vec<(String, f64)> {
        match &self.binding {
            Binding::Key { key } => vec![(key.clone(), v)],
            Binding::Scale { keys } => keys.iter().map(|(k, base)| (k.clone(), v * base)).collect(),
        }
    }

    /// Whether moving it can move `metric` (see [`Metric::affected_by`]).
    pub fn affects(&self, metric: Metric) -> bool {
        self.roles.iter().any(|&r| metric.affected_by(r))
    }

    /// The physics-based first guess of d ln(metric)/d(coordinate): the roles' sensitivities
    /// summed (a factor on both the tensile strength and the cohesion scales the strengths by
    /// the sum of their exponents); 0 for a parameter on a linear scale.
    pub fn sensitivity(&self, metric: Metric, r: f64) -> f64 {
        if !self.log {
            return 0.0;
        }
        let mut roles = self.roles.clone();
        roles.sort();
        roles.dedup();
        roles.iter().map(|&role| metric.sensitivity(role, r)).sum()
    }
}

/// A stage: some targets, met by moving some parameters (the others stay where the stages
/// before left them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Stage {
    /// Its name.
    pub name: String,
    /// Indices into [`Problem::targets`].
    pub targets: Vec<usize>,
    /// Indices into [`Problem::parameters`].
    pub parameters: Vec<usize>,
    /// Evaluations this stage may spend at most.
    pub budget: usize,
}

/// The optimizer that takes over when the quasi-Newton steps stall.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Efficient global optimization (egobox): a Gaussian-process surrogate of the objective
    /// and batches of points of highest expected improvement.
    Ego,
    /// Only the quasi-Newton steps from the physics-based guess (no global search).
    Newton,
}

impl Method {
    /// The name in calibration files.
    pub fn name(self) -> &'static str {
        match self {
            Method::Ego => "ego",
            Method::Newton => "newton",
        }
    }
}

/// A whole calibration problem.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Problem {
    /// The targets.
    pub targets: Vec<Target>,
    /// The free parameters.
    pub parameters: Vec<Parameter>,
    /// The stages, in order.
    pub stages: Vec<Stage>,
    /// The global optimizer.
    pub method: Method,
    /// Points proposed at once by the global optimizer (run side by side).
    pub batch: usize,
    /// Seed of the global optimizer.
    pub seed: u64,
    /// Quasi-Newton steps per stage before the global optimizer takes over.
    pub newton_steps: usize,
    /// The effective stiffness ratio kn/ks of the base material (for the first guess).
    pub stiffness_ratio: f64,
}

impl Problem {
    /// The tests a set of targets needs.
    pub fn needs(&self, targets: &[usize]) -> Needs {
        let mut n = Needs {
            ucs: false,
            bts: false,
        };
        for &t in targets {
            let m = self.targets[t].metric.needs();
            n.ucs |= m.ucs;
            n.bts |= m.bts;
        }
        n
    }

    /// The start point: every parameter at its base value.
    pub fn start(&self) -> Vec<f64> {
        self.parameters.iter().map(|p| p.start).collect()
    }

    /// The job-file keys a point (a value per parameter) sets, with their values (see
    /// [`Parameter::settings`]).
    pub fn settings(&self, x: &[f64]) -> Vec<(String, f64)> {
        self.parameters
            .iter()
            .zip(x)
            .flat_map(|(p, &v)| p.settings(v))
            .collect()
    }
}
