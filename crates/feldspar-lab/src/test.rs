//! UCS and Brazilian tests as resumable state machines
//! (docs/reference/grain-structure-and-genesis.md, tests).
//!
//! **UCS** (fistPkg `ct.fis`, unconfined): the specimen between two frictionless platens (wall
//! segments 1.5 W wide, linear contacts with E* = `platen_emod`), no lateral walls. *Seating*:
//! the platens approach at the loading velocity until the axial stress reaches the seating
//! stress. *Loading*: each platen moves at the loading velocity v (strain rate 2v/H). Axial
//! stress sigma_a = (F_top,y - F_bottom,y) / (2 W t) with the initial width W (fistPkg's
//! initial-dimension area mode); axial strain from the platen spacing, (h_0 - h)/h_0, with h_0
//! the spacing when the platens first touch; lateral strain (extension positive) from three
//! measurement circles on the specimen's axis by default, as fistPkg does ([`LateralStrain`]),
//! or from the outermost particles of each horizontal band; Poisson's ratio divides it by the
//! axial strain measured in the same place ([`CurvePoint::local_axial_strain`]). Young's
//! modulus and Poisson's ratio: secant at 50 % of the peak (default), tangent (least squares
//! over 40-60 % of the peak), or a least-squares fit over 10-50 % of the peak, all on the
//! pre-peak branch. Stops when the stress falls below `stop_fraction` of the peak after the
//! peak, or at `max_strain`.
//!
//! **Brazilian** (fistPkg `dc.fis`): the disk between two platens tangent to it; loading as
//! above; F = (F_top,y - F_bottom,y)/2; BTS = 2 F_peak / (pi D t).

use crate::cracks::{Crack, CrackCounts};
use feldspar_core::particles::{FIX_ROTATION, FIX_TRANSLATION};
use feldspar_core::{EngineError, Wall};
use feldspar_specimen::specimen::{Specimen, SpecimenShape};
use serde::{Deserialize, Serialize};

/// Which test (`test.kind` in a job file, named by its serde name).
///
/// A test kind is defined here, with its walls, its loading and its measurements
/// ([`LabTest::new`], [`LabTest::axial_stress`], [`LabTest::axial_strain`]); what the output
/// writer needs to know of it is in its methods ([`TestKind::label`], [`TestKind::name`],
/// [`TestKind::title`], [`TestKind::stress_axis`], [`TestKind::strain_axis`]) and in the
/// fields of its [`TestResult`], so that neither the CLI nor the report branch on it
/// (ARCHITECTURE.md, "Adding a test").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(
    rename_all = "lowercase",
    expecting = "one of \"ucs\", \"bts\", \"none\", \"biaxial\" or \"tension\""
)]
pub enum TestKind {
    /// Uniaxial compression between two platens.
    Ucs,
    /// Brazilian (diametral compression) test of a disk.
    Bts,
    /// No test: build (and save) the specimen only. [`LabTest::new`] refuses it.
    None,
    /// Confined (biaxial) compression: platens load axially while the side walls hold the
    /// confining stress with a servo (PFC's `ct_testType = 0`).
    Biaxial,
    /// Direct tension: grips of particles at both ends moved apart.
    Tension,
}

impl TestKind {
    /// Every kind, in declaration order.
    pub const ALL: [TestKind; 5] = [
        TestKind::Ucs,
        TestKind::Bts,
        TestKind::None,
        TestKind::Biaxial,
        TestKind::Tension,
    ];

    /// The name in job files and `summary.json` (`"ucs"`, `"bts"`, `"biaxial"`, `"tension"`,
    /// `"none"`): its serde name.
    pub fn name(self) -> &'static str {
        match self {
            TestKind::Ucs => "ucs",
            TestKind::Bts => "bts",
            TestKind::None => "none",
            TestKind::Biaxial => "biaxial",
            TestKind::Tension => "tension",
        }
    }

    /// Short upper-case label for progress lines and messages.
    pub fn label(self) -> &'static str {
        match self {
            TestKind::Ucs => "UCS",
            TestKind::Bts => "BTS",
            TestKind::None => "specimen",
            TestKind::Biaxial => "BIAXIAL",
            TestKind::Tension => "TENSION",
        }
    }

    /// Title of the test in figures.
    pub fn title(self) -> &'static str {
        match self {
            TestKind::Ucs => "UCS",
            TestKind::Bts => "Brazilian test",
            TestKind::None => "specimen",
            TestKind::Biaxial => "Biaxial test",
            TestKind::Tension => "Direct tension",
        }
    }

    /// What its strength is called in result tables: "UCS", "BTS", "peak sigma_1",
    /// "tensile strength".
    pub fn strength_label(self) -> &'static str {
        match self {
            TestKind::Ucs => "UCS",
            TestKind::Bts => "BTS",
            TestKind::None => "",
            TestKind::Biaxial => "peak sigma_1",
            TestKind::Tension => "tensile strength",
        }
    }

    /// What its peak stress is called in figures.
    pub fn peak_name(self) -> &'static str {
        match self {
            TestKind::Ucs => "peak",
            TestKind::Bts => "BTS",
            TestKind::None => "",
            TestKind::Biaxial => "peak sigma_1",
            TestKind::Tension => "tensile strength",
        }
    }

    /// Axis label of the stress in the stress-strain figure.
    pub fn stress_axis(self) -> &'static str {
        match self {
            TestKind::Ucs => "axial stress (MPa)",
            TestKind::Bts => "indirect tensile stress 2F/(pi D t) (MPa)",
            TestKind::None => "",
            TestKind::Biaxial => "axial stress sigma_1 (MPa)",
            TestKind::Tension => "tensile stress F/(W t) (MPa)",
        }
    }

    /// Axis label of the strain in the stress-strain figure.
    pub fn strain_axis(self) -> &'static str {
        match self {
            TestKind::Ucs | TestKind::Biaxial => {
                "strain (%): axial (compression +), lateral (extension, drawn -)"
            }
            TestKind::Bts => "axial strain: platen displacement / diameter (%)",
            TestKind::None => "",
            TestKind::Tension => "axial strain: grip separation (extension +) (%)",
        }
    }

    /// Whether the test measures a lateral strain (and so Poisson's ratio and the volumetric
    /// strain).
    pub fn has_lateral_strain(self) -> bool {
        matches!(self, TestKind::Ucs | TestKind::Biaxial)
    }

    /// Whether Young's modulus is read from its curve.
    pub fn has_modulus(self) -> bool {
        matches!(self, TestKind::Ucs | TestKind::Biaxial | TestKind::Tension)
    }

    /// The specimen shapes it accepts, for messages.
    pub fn shapes(self) -> &'static str {
        match self {
            TestKind::Ucs | TestKind::Biaxial => "\"rectangle\" or \"lattice\"",
            TestKind::Tension => "\"rectangle\" or \"lattice\"",
            TestKind::Bts => "\"disk\"",
            TestKind::None => "any shape",
        }
    }
}

/// How E and nu are taken from the curve (`test.modulus_method`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(expecting = "one of \"secant50\", \"tangent50\" or \"linear_fit\"")]
pub enum ModulusMethod {
    /// Secant from the origin to the point at 50 % of the peak.
    #[serde(rename = "secant50")]
    Secant50,
    /// Least-squares slope over 40-60 % of the peak.
    #[serde(rename = "tangent50")]
    Tangent50,
    /// Least-squares slope over 10-50 % of the peak.
    #[serde(rename = "linear_fit")]
    LinearFit,
}

/// How the lateral strain of a UCS test is measured.
///
/// Decided with tests: on the verification lattice (`tests/lateral_strain.rs`) both methods
/// come within 1 % of the closed form; on four quick realizations (docs/loading-rate.md)
/// the outermost-particle Poisson's ratio of the default schedule missed that of
/// a 4x slower rate by up to 7.7 % (its width lagged by 10 % already at 10 MPa, before any
/// crack), the circles', which average a few hundred interior particles, by up to 1.4 %.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(
    rename_all = "snake_case",
    expecting = "one of \"circles\" or \"outermost\""
)]
pub enum LateralStrain {
    /// fistPkg's measurement circles (docs/reference/grain-structure-and-genesis.md, compression
    /// test: lateral and volumetric strains
    /// come from three measurement circles along the long axis). Three circles of radius
    /// r = min(W/4, h_0/8) centred on the specimen's vertical axis at 1/4, 1/2 and 3/4 of the
    /// platen spacing h_0 (fistPkg's inset factors are not known; this is the largest radius
    /// at which three circles fit without overlapping and stay W/4 clear of the sides). Each
    /// circle's strain is the symmetric part of the best-fit (least-squares) displacement
    /// gradient of the particles whose centres lay in it at the start,
    /// L = (sum u' X'^T)(sum X' X'^T)^-1 with X' and u' the reference positions and the
    /// displacements less their means; the lateral strain is the mean eps_xx of the circles.
    /// To first order in the strain this is PFC's integral of the best-fit strain rate.
    /// Poisson's ratio is then the circles' own -eps_xx / eps_yy (both strains where a lab's
    /// strain gauges would be): on the verification lattice the platen strain exceeded the
    /// interior axial strain by 4.4 % (the compliance of the platen contacts), and dividing by
    /// it put nu 5 % below the closed form. Young's modulus keeps the platen strain (fistPkg).
    Circles,
    /// The leftmost and rightmost particle of each horizontal band of height 4 R_max over the
    /// middle 80 % of the height (chosen at the start): (w - w_0)/w_0 of their mean positions.
    /// Poisson's ratio divides it by the platen strain.
    Outermost,
}

/// A measurement circle: the particles whose centres lay in it at the start of the test, and
/// their positions then.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeasurementCircle {
    /// Centre (m).
    pub center: [f64; 2],
    /// Radius (m).
    pub radius: f64,
    /// Member particles.
    pub members: Vec<u32>,
    /// Their reference positions (m).
    pub x0: Vec<[f64; 2]>,
}

impl MeasurementCircle {
    /// The circle of `radius` around `center` over the particles at positions `x`.
    pub fn new(center: [f64; 2], radius: f64, x: &[[f64; 2]]) -> MeasurementCircle {
        let members: Vec<u32> = (0..x.len())
            .filter(|&i| {
                let (dx, dy) = (x[i][0] - center[0], x[i][1] - center[1]);
                dx * dx + dy * dy <= radius * radius
            })
            .map(|i| i as u32)
            .collect();
        let x0 = members.iter().map(|&i| x[i as usize]).collect();
        MeasurementCircle {
            center,
            radius,
            members,
            x0,
        }
    }

    /// Small strain (tension positive) of the members now at positions `x`: the symmetric part
    /// of the least-squares displacement gradient L = B A^-1, A = sum X' X'^T,
    /// B = sum u' X'^T (X' the reference positions less their mean, u' the displacements less
    /// theirs), summed in member order. Zero when fewer than three members or a degenerate A.
    pub fn strain(&self, x: &[[f64; 2]]) -> [[f64; 2]; 2] {
        let n = self.members.len();
        if n < 3 {
            return [[0.0; 2]; 2];
        }
        let u = |k: usize| {
            let p = x[self.members[k] as usize];
            [p[0] - self.x0[k][0], p[1] - self.x0[k][1]]
        };
        let (mut xm, mut um) = ([0.0; 2], [0.0; 2]);
        for k in 0..n {
            let uk = u(k);
            for d in 0..2 {
                xm[d] += self.x0[k][d];
                um[d] += uk[d];
            }
        }
        for d in 0..2 {
            xm[d] /= n as f64;
            um[d] /= n as f64;
        }
        let (mut a, mut b) = ([[0.0; 2]; 2], [[0.0; 2]; 2]);
        for k in 0..n {
            let uk = u(k);
            let xr = [self.x0[k][0] - xm[0], self.x0[k][1] - xm[1]];
            let ur = [uk[0] - um[0], uk[1] - um[1]];
            for i in 0..2 {
                for j in 0..2 {
                    a[i][j] += xr[i] * xr[j];
                    b[i][j] += ur[i] * xr[j];
                }
            }
        }
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        if det == 0.0 || det.is_nan() {
            return [[0.0; 2]; 2];
        }
        let inv = [
            [a[1][1] / det, -a[0][1] / det],
            [-a[1][0] / det, a[0][0] / det],
        ];
        let mut l = [[0.0; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                l[i][j] = b[i][0] * inv[0][j] + b[i][1] * inv[1][j];
            }
        }
        let off = 0.5 * (l[0][1] + l[1][0]);
        [[l[0][0], off], [off, l[1][1]]]
    }
}

/// Test parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TestParams {
    /// UCS or BTS.
    pub kind: TestKind,
    /// Velocity of each platen (m/s).
    pub platen_velocity: f64,
    /// Seating stress (Pa).
    pub seating_stress: f64,
    /// Post-peak stop fraction.
    pub stop_fraction: f64,
    /// Axial strain limit.
    pub max_strain: f64,
    /// Platen contact modulus E* (Pa).
    pub platen_emod: f64,
    /// Platen friction.
    pub platen_fric: f64,
    /// Modulus method.
    pub modulus_method: ModulusMethod,
    /// Record a curve point every this many steps.
    pub record_every: u64,
    /// Adaptive loading: the platens move `fast_factor` times faster until the first crack,
    /// then slow down linearly in time over the [`TestParams::ramp`] to the set velocity and
    /// stay there. 1 = constant rate.
    #[serde(default = "one")]
    pub fast_factor: f64,
    /// Length of the slow-down ramp.
    pub ramp: SlowdownRamp,
    /// How the lateral strain is measured (UCS).
    pub lateral_strain: LateralStrain,
    /// Rotational inertia scaling: [`LabTest::new`] multiplies every disk's moment of inertia
    /// by this factor (>= 1; 1 = the disks' own m R^2 / 2), which lengthens the critical time
    /// step where the rotations set it (`numerics.rotational_inertia_scale`). The statics do
    /// not depend on it, but the slower rotational response moves the dynamic results as a
    /// higher loading rate would (docs/loading-rate.md).
    #[serde(default = "one")]
    pub inertia_scale: f64,
    /// Biaxial test: the confining stress sigma_3 the side walls hold (Pa, > 0); 0 for the
    /// other tests.
    #[serde(default)]
    pub confining_stress: f64,
    /// Direct tension: the length of each grip (m), the particles whose lower (upper) edge is
    /// within it of the specimen's bottom (top); 0 for the other tests.
    #[serde(default)]
    pub grip_length: f64,
    /// How the crack-initiation stress is read ([`CrackInitiation`]).
    #[serde(default)]
    pub crack_initiation: CrackInitiation,
}

fn one() -> f64 {
    1.0
}

/// How the crack-initiation stress CI of a compression test is read
/// (`test.crack_initiation`, docs/lab-tests.md).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(
    rename_all = "snake_case",
    expecting = "one of \"volumetric\" or \"crack_count\""
)]
pub enum CrackInitiation {
    /// Martin and Chandler's crack volumetric strain (the default): the elastic area strain
    /// eps_v^el = a + C q is fitted by least squares over [`CI_FIT_RANGE`] of the peak
    /// deviatoric stress q = sigma_1 - sigma_3, the crack volumetric strain is
    /// eps_v^c = eps_v - eps_v^el, and CI is sigma_1 at the first pre-peak point past the fit
    /// range from which on eps_v^c stays below -[`CI_VOLUMETRIC_TOLERANCE`] C q_peak up to
    /// the peak ([`crack_initiation_volumetric`]).
    #[default]
    Volumetric,
    /// The onset of cracking read from the crack count: sigma_1 where the cumulative crack
    /// count first reaches [`CI_CRACK_FRACTION`] of its count at the peak
    /// ([`crack_initiation_count`]).
    CrackCount,
}

/// Range of the peak deviatoric stress over which the elastic volumetric strain is fitted
/// ([`CrackInitiation::Volumetric`]): below the CI of laboratory granites (0.3-0.5 of the
/// peak; Martin and Chandler 1994) and above the first contacts' seating.
pub const CI_FIT_RANGE: (f64, f64) = (0.1, 0.3);

/// Departure of the crack volumetric strain that marks CI, as a fraction of the elastic
/// volumetric strain at the peak ([`CrackInitiation::Volumetric`]).
pub const CI_VOLUMETRIC_TOLERANCE: f64 = 0.02;

/// Fraction of the cracks at the peak that marks CI ([`CrackInitiation::CrackCount`]).
pub const CI_CRACK_FRACTION: f64 = 0.05;

/// Servo velocity cap of the side walls while loading, in multiples of the platens' fast
/// speed (PFC's `ct_vLimit` = 20 x (1/2 eps_rate H)); during the confinement they approach
/// at most at the platens' fast speed.
pub const SERVO_VELOCITY_CAP: f64 = 20.0;

/// Length of the adaptive schedule's slow-down ramp ([`TestParams::ramp`]). Over the ramp the
/// platen speed falls linearly in time from `fast_factor` v to v.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum SlowdownRamp {
    /// The platens close by this axial strain (of the platen spacing at first contact, h0)
    /// while they slow down. Each platen moves (v_fast + v) T / 2 in a ramp of duration T, so
    /// T = strain h0 / (v_fast + v): a physical length, the same for any time step, resolution
    /// or inertia scale.
    Strain(f64),
    /// Over this many steps. Its physical length is the step count times the time step, so it
    /// changes with the resolution, the time-step method and the safety factor
    /// (docs/loading-rate.md).
    Steps(u64),
}

/// Test phase.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    /// Platens approach to the seating stress.
    Seating,
    /// Loading at the set rate.
    Loading,
    /// Finished.
    Done,
}

/// One point of the recorded curve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// Time (s).
    pub time: f64,
    /// Step.
    pub step: u64,
    /// Axial strain (compression positive).
    pub axial_strain: f64,
    /// Lateral strain (extension positive); 0 for a Brazilian test.
    pub lateral_strain: f64,
    /// Axial strain (compression positive) measured where the lateral strain is: the
    /// measurement circles' mean -eps_yy ([`LateralStrain::Circles`]), or the platen strain
    /// ([`LateralStrain::Outermost`]); Poisson's ratio is lateral_strain over this.
    #[serde(default)]
    pub local_axial_strain: f64,
    /// Axial stress (Pa, compression positive); Brazilian: 2F/(pi D t).
    pub axial_stress: f64,
    /// Cracks so far.
    pub cracks: usize,
    /// Boundary work (J).
    pub boundary_work: f64,
    /// Strain energy (J).
    pub strain_energy: f64,
    /// Kinetic energy (J).
    pub kinetic_energy: f64,
    /// Friction dissipation (J).
    pub friction: f64,
    /// Damping dissipation (J).
    pub damping: f64,
    /// Energy released by bond failure (J).
    pub bond_break: f64,
    /// Confining stress sigma_3 measured on the side walls (Pa, compression positive):
    /// biaxial test; 0 otherwise.
    #[serde(default)]
    pub confining_stress: f64,
}

impl CurvePoint {
    /// Deviatoric stress q = sigma_1 - sigma_3 (Pa); the axial stress where there is no
    /// confinement.
    pub fn deviatoric_stress(&self) -> f64 {
        self.axial_stress - self.confining_stress
    }

    /// Area (2D volumetric) strain, compression positive: eps_v = eps_axial - eps_lateral,
    /// both measured in the same place (the lateral strain is extension positive). In 2D the
    /// area strain takes one lateral strain, where the 3D volumetric strain takes two.
    pub fn volumetric_strain(&self) -> f64 {
        self.local_axial_strain - self.lateral_strain
    }
}

/// Progress after an [`LabTest::advance`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Status {
    /// Phase.
    pub phase: Phase,
    /// Steps so far.
    pub step: u64,
    /// Axial strain.
    pub axial_strain: f64,
    /// Axial stress (Pa).
    pub axial_stress: f64,
    /// Peak so far (Pa).
    pub peak: f64,
    /// Cracks so far.
    pub cracks: usize,
}

/// Errors of a test.
#[derive(Debug, thiserror::Error)]
pub enum LabError {
    /// The engine stopped.
    #[error("{0}")]
    Engine(#[from] EngineError),
    /// Bad setup.
    #[error("test setup: {0}")]
    Setup(String),
    /// Kinetic energy ran away.
    #[error("runaway kinetic energy at step {step} (time {time:.6e} s): kinetic {kinetic:.3e} J exceeds half the work done by the platens ({work:.3e} J); the test is no longer quasi-static: lower test.loading_rate, or numerics.timestep_safety")]
    Runaway {
        /// Step.
        step: u64,
        /// Time (s).
        time: f64,
        /// Kinetic energy (J).
        kinetic: f64,
        /// Platen work (J).
        work: f64,
    },
    /// The seating servo did not bring the platens to the seating stress at rest.
    #[error("seating did not settle in {steps} steps: the axial stress is {stress_mpa:.4} MPa against a seating stress of {target_mpa:.4} MPa and the mean unbalanced-force ratio {ratio:.2e} (limit {SEATING_FORCE_RATIO:.0e}); the platens approach at the loading speed: lower test.loading_rate or test.platen_emod, or raise test.seating_stress")]
    SeatingUnsettled {
        /// Steps spent seating.
        steps: u64,
        /// Axial stress reached (MPa).
        stress_mpa: f64,
        /// Seating stress (MPa).
        target_mpa: f64,
        /// Mean unbalanced-force ratio reached.
        ratio: f64,
    },
    /// The stress fell past the stop fraction of its peak with no bond broken since loading
    /// began: a dynamic transient, not a failure, so the peak is no strength.
    #[error("at step {step} the axial stress fell from its peak of {peak_mpa:.4} MPa to {stress_mpa:.4} MPa (below test.stop_fraction = {stop_fraction}) with no bond broken since loading began: that is a dynamic transient, not a failure, and its peak is no strength; the test is not quasi-static: lower test.loading_rate or test.platen_emod")]
    Transient {
        /// Step.
        step: u64,
        /// Peak (MPa).
        peak_mpa: f64,
        /// Stress when the drop was seen (MPa).
        stress_mpa: f64,
        /// The stop fraction.
        stop_fraction: f64,
    },
}

/// Loading accelerates the platens from rest to the loading speed over this many times the
/// time a stress wave takes to cross the specimen (h0 / c, c the scale of the wave speed,
/// `LabTest::wave_speed`): two round trips of the wave, a few thousand steps, over
/// which the platens close by a strain of about 1e-5 at the usual rates.
pub const LOADING_ACCELERATION_TRANSITS: f64 = 4.0;

/// Seating ends when each platen's stress is within this fraction of the seating stress ...
pub const SEATING_STRESS_TOLERANCE: f64 = 0.01;

/// ... and the mean unbalanced-force ratio ([`feldspar_core::Engine::mean_force_ratio`]) is at
/// most this (fistPkg `ct.fis` seats to its `ct_Pc` within `ct_PTol` = 0.01 and an average
/// ratio limit; its default 1e-5 is for a servo that runs at every step of PFC's density-scaled
/// equilibration, which a dynamic seating cannot afford).
pub const SEATING_FORCE_RATIO: f64 = 1e-3;

/// The seating servo checks for the end of seating every this many steps.
pub const SEATING_CHECK_EVERY: u64 = 50;

/// Seating that has not settled after this many steps is an error
/// ([`LabError::SeatingUnsettled`]).
pub const SEATING_MAX_STEPS: u64 = 200_000;

/// Relaxation factor of the seating servo: each step the platen moves to close this fraction
/// of its force error (fistPkg's servo gain alpha = 0.5).
pub const SEATING_SERVO_GAIN: f64 = 0.5;

/// Results of a finished test.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TestResult {
    /// UCS or BTS.
    pub kind: TestKind,
    /// Peak stress (Pa): UCS, or BTS for a Brazilian test.
    pub peak_stress: f64,
    /// Axial strain at the peak.
    pub strain_at_peak: f64,
    /// Young's modulus (Pa), UCS only.
    pub youngs_modulus: Option<f64>,
    /// Poisson's ratio, UCS only.
    pub poisson_ratio: Option<f64>,
    /// Peak force per thickness (N/m), Brazilian only.
    pub peak_force: Option<f64>,
    /// Crack counts.
    pub crack_counts: CrackCounts,
    /// Steps.
    pub steps: u64,
    /// Why it stopped.
    pub stop_reason: String,
    /// Where the adaptive schedule changed speed (None at a constant rate, or before the
    /// slow-down).
    pub schedule: Option<Schedule>,
    /// Step and axial stress (Pa) of the curve point where E and nu were read (UCS): the point
    /// at half the peak for `secant50`, the last point of the fitted range otherwise.
    pub modulus_read: Option<(u64, f64)>,
    /// Platen speed over the loading rate at that point ([`LabTest::speed_factor_at`]): 1 when
    /// E and nu were read at the loading rate; above 1 they were read in the fast phase or the
    /// ramp and carry its rate effect (a lagging lateral strain reads nu low;
    /// docs/loading-rate.md).
    pub modulus_read_speed: Option<f64>,
    /// Tensile strength (Pa): the Brazilian 2 F_peak / (pi D t), or the direct tension peak
    /// F_peak / (W t); None for compression tests.
    #[serde(default)]
    pub tensile_strength: Option<f64>,
    /// Biaxial test: the confining stress held, its mean over the loading (Pa).
    #[serde(default)]
    pub confining_stress: Option<f64>,
    /// Biaxial test: the largest relative error |sigma_3 - P_c| / P_c of either side wall
    /// during the loading.
    #[serde(default)]
    pub confining_stress_max_error: Option<f64>,
    /// Biaxial test: the axial and lateral strains (compression positive) of the specimen
    /// brought from its first contact to the confining stress, from the wall positions.
    #[serde(default)]
    pub confinement_strain: Option<[f64; 2]>,
    /// Crack-initiation stress CI, sigma_1 (Pa) ([`CrackInitiation`]); UCS and biaxial.
    #[serde(default)]
    pub crack_initiation_stress: Option<f64>,
    /// Crack-damage stress CD, sigma_1 (Pa) at the largest pre-peak volumetric strain (its
    /// reversal; [`crack_damage`]); None when the volumetric strain rose up to the peak.
    #[serde(default)]
    pub crack_damage_stress: Option<f64>,
}

/// Where the adaptive schedule changed speed ([`TestResult::schedule`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Schedule {
    /// Step where the platens began to slow down (the first crack).
    pub slowdown_step: u64,
    /// Axial stress (Pa) at that step.
    pub slowdown_stress: f64,
    /// Step and axial stress (Pa) where the platens reached the loading rate; None if the test
    /// ended inside the ramp.
    pub rate_reached: Option<(u64, f64)>,
}

/// A UCS or Brazilian test in progress (serialisable: a checkpoint is this struct).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LabTest {
    /// The specimen with its engine.
    pub specimen: Specimen,
    /// Parameters.
    pub params: TestParams,
    /// Phase.
    pub phase: Phase,
    /// Platen spacing at first contact (m).
    pub h0: f64,
    /// Loaded width (UCS: W) or diameter (BTS: D) (m).
    pub width: f64,
    /// Recorded curve.
    pub curve: Vec<CurvePoint>,
    /// Cracks.
    pub cracks: Vec<Crack>,
    /// Peak stress so far (Pa).
    pub peak: f64,
    /// Strain at the peak.
    pub peak_strain: f64,
    /// Left and right outermost particles.
    pub lateral: (Vec<u32>, Vec<u32>),
    /// Initial lateral width between them (m).
    pub lateral_w0: f64,
    /// Measurement circles ([`LateralStrain::Circles`], UCS; empty otherwise).
    pub circles: Vec<MeasurementCircle>,
    /// Why it stopped.
    pub stop_reason: String,
    /// Step at which the slow-down began (adaptive loading), if it has.
    #[serde(default)]
    pub slowdown_step: Option<u64>,
    /// Time (s) at which the slow-down began (adaptive loading), if it has.
    #[serde(default)]
    pub slowdown_time: Option<f64>,
    /// Axial stress (Pa) at which the slow-down began, if it has.
    #[serde(default)]
    pub slowdown_stress: Option<f64>,
    /// Step and axial stress (Pa) at which the platens reached the loading rate after the
    /// slow-down, if they have.
    #[serde(default)]
    pub rate_reached: Option<(u64, f64)>,
    /// Step at which seating ended and loading began, once it has.
    #[serde(default)]
    pub loading_step: Option<u64>,
    /// Time (s) at which loading began, once it has.
    #[serde(default)]
    pub loading_time: Option<f64>,
    /// Duration (s) of the platens' acceleration from rest at the start of loading
    /// ([`LOADING_ACCELERATION_TRANSITS`]).
    #[serde(default)]
    pub acceleration_time: f64,
    /// Biaxial: side-wall separation (m) at the start of loading (the lateral strain's
    /// reference); direct tension: the initial free length between the grips (m).
    #[serde(default)]
    pub w0: f64,
    /// Biaxial: platen spacing and side-wall separation (m) when the walls first touched.
    #[serde(default)]
    pub first_contact: [f64; 2],
    /// Direct tension: the bottom and top grips' particles.
    #[serde(default)]
    pub grips: (Vec<u32>, Vec<u32>),
    /// Direct tension: the separation of the grips' mean positions at the start (m).
    #[serde(default)]
    pub grip_s0: f64,
    /// Direct tension: the speed of each grip (m/s).
    #[serde(default)]
    pub grip_speed: f64,
    /// Biaxial: sum of sigma_3 over the loading steps (Pa) and their count.
    #[serde(default)]
    pub confining_sum: (f64, u64),
    /// Biaxial: largest relative error of a side wall's stress during loading.
    #[serde(default)]
    pub confining_max_error: f64,
    /// sigma_3 (Pa) at the peak of sigma_1.
    #[serde(default)]
    pub peak_confining: f64,
    /// Biaxial: the axial and lateral strains of the confinement ([`TestResult::confinement_strain`]).
    #[serde(default)]
    pub confinement: Option<[f64; 2]>,
}

impl LabTest {
    /// Set up a test on a specimen: scales the disks' moments of inertia by
    /// [`TestParams::inertia_scale`] and adds the platens.
    pub fn new(mut specimen: Specimen, params: TestParams) -> Result<LabTest, LabError> {
        let e = &mut specimen.engine;
        if params.inertia_scale != 1.0 {
            if !(params.inertia_scale.is_finite() && params.inertia_scale >= 1.0) {
                return Err(LabError::Setup(format!(
                    "the rotational inertia scale must be a finite number >= 1, not {}",
                    params.inertia_scale
                )));
            }
            // asks for a new critical time step, which changes with the inertia
            e.scale_inertia(params.inertia_scale);
        }
        let p = &e.particles();
        if p.is_empty() {
            return Err(LabError::Setup("the specimen has no particles".into()));
        }
        let ymin = (0..p.len())
            .map(|i| p.x[i][1] - p.r[i])
            .fold(f64::INFINITY, f64::min);
        let ymax = (0..p.len())
            .map(|i| p.x[i][1] + p.r[i])
            .fold(f64::NEG_INFINITY, f64::max);
        let xmin = (0..p.len())
            .map(|i| p.x[i][0] - p.r[i])
            .fold(f64::INFINITY, f64::min);
        let xmax = (0..p.len())
            .map(|i| p.x[i][0] + p.r[i])
            .fold(f64::NEG_INFINITY, f64::max);
        let width = match (params.kind, specimen.shape) {
            (
                TestKind::Ucs | TestKind::Biaxial | TestKind::Tension,
                SpecimenShape::Rectangle { width, .. } | SpecimenShape::Lattice { width, .. },
            ) => width,
            (TestKind::Bts, SpecimenShape::Disk { diameter }) => diameter,
            (TestKind::None, _) => {
                return Err(LabError::Setup(
                    "test.kind = \"none\" is no test (the specimen only)".into(),
                ))
            }
            (k, s) => {
                return Err(LabError::Setup(format!(
                    "a {} test needs a {} specimen, not {s:?}",
                    k.name(),
                    k.shapes()
                )))
            }
        };
        if params.kind == TestKind::Biaxial
            && !(params.confining_stress.is_finite() && params.confining_stress > 0.0)
        {
            return Err(LabError::Setup(format!(
                "a biaxial test needs a confining stress > 0, not {} Pa",
                params.confining_stress
            )));
        }
        if params.kind == TestKind::Tension
            && !(params.grip_length > 0.0 && 2.0 * params.grip_length < ymax - ymin)
        {
            return Err(LabError::Setup(format!(
                "the grips of a tension test must be longer than 0 and shorter than half the \
                 specimen ({} m high), not {} m",
                ymax - ymin,
                params.grip_length
            )));
        }
        let cx = 0.5 * (xmin + xmax);
        let half = 0.75 * (xmax - xmin);
        let v = params.platen_velocity;
        let mk = |y: f64, a: f64, b: f64, vy: f64| {
            let mut w = Wall::new([a, y], [b, y], params.platen_emod);
            w.fric = params.platen_fric;
            w.kratio = if params.platen_fric > 0.0 { 1.0 } else { 0.0 };
            w.velocity = [0.0, vy];
            w
        };
        e.clear_walls();
        let mut grips = (Vec::new(), Vec::new());
        match params.kind {
            TestKind::Tension => {
                // grips: the particles within grip_length of either end, moved as rigid bodies
                let g = params.grip_length;
                let p = e.motion_mut();
                for i in 0..p.x.len() {
                    let bottom = p.x[i][1] - p.r[i] < ymin + g;
                    let top = p.x[i][1] + p.r[i] > ymax - g;
                    if bottom || top {
                        p.fixity[i] |= FIX_TRANSLATION | FIX_ROTATION;
                        p.v[i] = [0.0; 2];
                        p.w[i] = 0.0;
                        if bottom {
                            grips.0.push(i as u32);
                        } else {
                            grips.1.push(i as u32);
                        }
                    }
                }
            }
            _ => {
                e.add_wall(mk(ymin, cx - half, cx + half, v));
                e.add_wall(mk(ymax, cx + half, cx - half, -v));
            }
        }
        if params.kind == TestKind::Biaxial {
            // side walls (particles on their left, as the platens): left from top to bottom,
            // right from bottom to top, 1.5 H long, frictionless like the platens
            let cy = 0.5 * (ymin + ymax);
            let hh = 0.75 * (ymax - ymin);
            let side = |p0: [f64; 2], p1: [f64; 2]| {
                let mut w = mk(0.0, 0.0, 0.0, 0.0);
                w.p0 = p0;
                w.p1 = p1;
                w.velocity = [0.0; 2];
                w
            };
            e.add_wall(side([xmin, cy + hh], [xmin, cy - hh]));
            e.add_wall(side([xmax, cy - hh], [xmax, cy + hh]));
        }
        e.prepare()?;
        // outermost particles per band (UCS)
        let mut left = Vec::new();
        let mut right = Vec::new();
        let rmax = p_rmax(&e.particles().r);
        let band = 4.0 * rmax;
        let (y0, y1) = (ymin + 0.1 * (ymax - ymin), ymax - 0.1 * (ymax - ymin));
        let nb = (((y1 - y0) / band).floor() as usize).max(1);
        let mut lb = vec![(f64::INFINITY, u32::MAX); nb];
        let mut rb = vec![(f64::NEG_INFINITY, u32::MAX); nb];
        let p = &e.particles();
        for i in 0..p.len() {
            let y = p.x[i][1];
            if y < y0 || y >= y1 {
                continue;
            }
            let b = (((y - y0) / band) as usize).min(nb - 1);
            if p.x[i][0] < lb[b].0 {
                lb[b] = (p.x[i][0], i as u32);
            }
            if p.x[i][0] > rb[b].0 {
                rb[b] = (p.x[i][0], i as u32);
            }
        }
        for b in 0..nb {
            if lb[b].1 != u32::MAX {
                left.push(lb[b].1);
            }
            if rb[b].1 != u32::MAX {
                right.push(rb[b].1);
            }
        }
        let mut t = LabTest {
            specimen,
            params,
            phase: Phase::Seating,
            h0: ymax - ymin,
            width,
            curve: Vec::new(),
            cracks: Vec::new(),
            peak: 0.0,
            peak_strain: 0.0,
            lateral: (left, right),
            lateral_w0: 0.0,
            circles: Vec::new(),
            stop_reason: String::new(),
            slowdown_step: None,
            slowdown_time: None,
            slowdown_stress: None,
            rate_reached: None,
            loading_step: None,
            loading_time: None,
            acceleration_time: 0.0,
            w0: 0.0,
            first_contact: [ymax - ymin, xmax - xmin],
            grips,
            grip_s0: 0.0,
            grip_speed: 0.0,
            confining_sum: (0.0, 0),
            confining_max_error: 0.0,
            peak_confining: 0.0,
            confinement: None,
        };
        t.acceleration_time = LOADING_ACCELERATION_TRANSITS * t.h0 / t.wave_speed();
        if params.kind == TestKind::Biaxial {
            t.w0 = xmax - xmin;
        }
        if params.kind == TestKind::Tension {
            // no seating: the grips hold the specimen; loading starts from rest
            t.w0 = (ymax - ymin) - 2.0 * params.grip_length;
            t.grip_s0 = t.grip_separation();
            t.acceleration_time = LOADING_ACCELERATION_TRANSITS * t.w0 / t.wave_speed();
            t.phase = Phase::Loading;
            t.loading_step = Some(t.specimen.engine.steps());
            t.loading_time = Some(t.specimen.engine.time());
        } else {
            t.set_platen_speed(params.platen_velocity * params.fast_factor.max(1.0));
        }
        t.lateral_w0 = t.lateral_width();
        if params.kind == TestKind::Ucs && params.lateral_strain == LateralStrain::Circles {
            let h0 = ymax - ymin;
            let r = (0.25 * width).min(h0 / 8.0);
            let x = &t.specimen.engine.particles().x;
            t.circles = [0.25, 0.5, 0.75]
                .iter()
                .map(|f| MeasurementCircle::new([cx, ymin + f * h0], r, x))
                .collect();
            if let Some(c) = t.circles.iter().find(|c| c.members.len() < 3) {
                return Err(LabError::Setup(format!(
                    "the measurement circle at y = {:.4e} m (radius {:.4e} m) holds {} particles, \
                     too few to measure the lateral strain; use test.lateral_strain = \"outermost\" \
                     or a finer specimen",
                    c.center[1],
                    c.radius,
                    c.members.len()
                )));
            }
        }
        t.record()?;
        Ok(t)
    }

    /// One step of seating (fistPkg `ct.fis`, `dc.fis`): each platen is servoed to the
    /// seating stress sigma_s: it closes at
    /// v = clamp(alpha (F_s - F) / (K dt), -v_a, v_a), with F its force, F_s = sigma_s W (UCS) or
    /// sigma_s pi D / 2 (Brazilian), K the summed normal stiffness of its loaded contacts,
    /// alpha = [`SEATING_SERVO_GAIN`] and v_a the approach speed (the loading speed, times the
    /// fast factor); a platen that touches nothing approaches at v_a. Seating is over (true)
    /// when both platens are within [`SEATING_STRESS_TOLERANCE`] of sigma_s and the specimen is
    /// at rest ([`SEATING_FORCE_RATIO`]); at once for a zero seating stress.
    fn seat(&mut self) -> Result<bool, LabError> {
        if self.params.kind == TestKind::Biaxial {
            return self.confine();
        }
        let target = self.params.seating_stress;
        if target <= 0.0 {
            return Ok(true);
        }
        let scale = match self.params.kind {
            TestKind::Bts => 0.5 * std::f64::consts::PI * self.width,
            _ => self.width,
        };
        let v_a = self.params.platen_velocity * self.params.fast_factor.max(1.0);
        let e = &mut self.specimen.engine;
        let mut stiffness = [0.0; 2];
        for c in e.wall_contacts() {
            if c.fn_ > 0.0 && (c.wall as usize) < 2 {
                stiffness[c.wall as usize] += c.kn;
            }
        }
        // the force each platen takes from the specimen, positive in compression
        let force = [-e.walls()[0].force[1], e.walls()[1].force[1]];
        let mut settled = true;
        for k in 0..2 {
            let v = if stiffness[k] > 0.0 {
                let dv = SEATING_SERVO_GAIN * (target * scale - force[k]) / (stiffness[k] * e.dt());
                dv.clamp(-v_a, v_a)
            } else {
                v_a
            };
            e.set_wall_velocity(k, [0.0, if k == 0 { v } else { -v }]);
            settled &= (force[k] / scale - target).abs() <= SEATING_STRESS_TOLERANCE * target;
        }
        self.settling(settled, target, Self::axial_stress)
    }

    /// One step of the biaxial test's confinement (PFC `ct.fis`, `ct_testType = 0`: all walls
    /// servoed to P_c): every wall is servoed to the confining stress ([`LabTest::servo_walls`]),
    /// approaching at most at the platens' fast speed. Over (true) when each wall's stress is
    /// within [`SEATING_STRESS_TOLERANCE`] of P_c and the specimen is at rest
    /// ([`SEATING_FORCE_RATIO`]).
    fn confine(&mut self) -> Result<bool, LabError> {
        let target = self.params.confining_stress;
        let cap = self.params.platen_velocity * self.params.fast_factor.max(1.0);
        let settled = self.servo_walls(0, 4, target, cap);
        self.settling(settled, target, Self::confining_stress)
    }

    /// The end of a seating or confinement step: checked every [`SEATING_CHECK_EVERY`] steps,
    /// over (true) when the walls are `settled` and the specimen is at rest
    /// ([`SEATING_FORCE_RATIO`]); after [`SEATING_MAX_STEPS`] an error that gives the stress
    /// reached (`stress`) against the `target` (Pa).
    fn settling(
        &self,
        settled: bool,
        target: f64,
        stress: impl FnOnce(&Self) -> f64,
    ) -> Result<bool, LabError> {
        let e = &self.specimen.engine;
        if !e.steps().is_multiple_of(SEATING_CHECK_EVERY) {
            return Ok(false);
        }
        let ratio = e.mean_force_ratio();
        if settled && ratio <= SEATING_FORCE_RATIO {
            return Ok(true);
        }
        if e.steps() >= SEATING_MAX_STEPS {
            return Err(LabError::SeatingUnsettled {
                steps: e.steps(),
                stress_mpa: stress(self) * 1e-6,
                target_mpa: target * 1e-6,
                ratio,
            });
        }
        Ok(false)
    }

    /// The stress each wall takes from the specimen (Pa, compression positive): its normal
    /// force over its loaded length, the side-wall separation for the platens (0, 1) and the
    /// platen spacing for the side walls (2, 3), unit thickness.
    pub fn wall_stress(&self, k: usize) -> f64 {
        let w = &self.specimen.engine.walls();
        match k {
            0 => -w[0].force[1] / self.side_separation(),
            1 => w[1].force[1] / self.side_separation(),
            2 => -w[2].force[0] / self.spacing(),
            _ => w[3].force[0] / self.spacing(),
        }
    }

    /// PFC's wall servo on walls `first..last`: each moves inwards at
    /// v = clamp(alpha (sigma_t - sigma) A / (K dt), -cap, cap) (v = G (sigma - sigma_t) with
    /// G = alpha A / (K dt) and the sign turned to the inward direction), sigma its stress
    /// ([`LabTest::wall_stress`]), A its loaded length times the unit thickness, K the summed
    /// normal stiffness of its loaded contacts, alpha = [`SEATING_SERVO_GAIN`]; a wall that
    /// touches nothing approaches at the cap. Returns whether every wall is within
    /// [`SEATING_STRESS_TOLERANCE`] of the target.
    fn servo_walls(&mut self, first: usize, last: usize, target: f64, cap: f64) -> bool {
        let mut stiffness = [0.0; 4];
        for c in self.specimen.engine.wall_contacts() {
            if c.fn_ > 0.0 && (c.wall as usize) < 4 {
                stiffness[c.wall as usize] += c.kn;
            }
        }
        let (h, w) = (self.spacing(), self.side_separation());
        let mut settled = true;
        for k in first..last {
            let sigma = self.wall_stress(k);
            let area = if k < 2 { w } else { h };
            let dt = self.specimen.engine.dt();
            let v = if stiffness[k] > 0.0 {
                (SEATING_SERVO_GAIN * (target - sigma) * area / (stiffness[k] * dt))
                    .clamp(-cap, cap)
            } else {
                cap
            };
            let inward = [[0.0, 1.0], [0.0, -1.0], [1.0, 0.0], [-1.0, 0.0]][k];
            self.specimen
                .engine
                .set_wall_velocity(k, [inward[0] * v, inward[1] * v]);
            settled &= (sigma - target).abs() <= SEATING_STRESS_TOLERANCE * target;
        }
        settled
    }

    /// Side-wall separation (m): the biaxial specimen's current width; the initial width of
    /// the other tests.
    pub fn side_separation(&self) -> f64 {
        let w = &self.specimen.engine.walls();
        if self.params.kind == TestKind::Biaxial {
            w[3].p0[0] - w[2].p0[0]
        } else {
            self.width
        }
    }

    /// Confining stress sigma_3 (Pa, compression positive): the mean of the side walls'
    /// stresses in a biaxial test, 0 otherwise.
    pub fn confining_stress(&self) -> f64 {
        if self.params.kind == TestKind::Biaxial {
            0.5 * (self.wall_stress(2) + self.wall_stress(3))
        } else {
            0.0
        }
    }

    /// Separation of the direct-tension grips' mean heights (m).
    fn grip_separation(&self) -> f64 {
        let x = &self.specimen.engine.particles().x;
        let mean = |v: &[u32]| {
            if v.is_empty() {
                0.0
            } else {
                v.iter().map(|&i| x[i as usize][1]).sum::<f64>() / v.len() as f64
            }
        };
        mean(&self.grips.1) - mean(&self.grips.0)
    }

    /// The tensile force per unit thickness (N/m) the grips take from the specimen:
    /// (F_bottom,y - F_top,y) / 2, each grip's force the sum of its particles' contact forces
    /// (those between two of its particles cancel). The particles' resultants are those of the
    /// last motion pass, one step old inside [`LabTest::advance`].
    fn grip_force(&self) -> f64 {
        let f = &self.specimen.engine.particles().force;
        let sum = |v: &[u32]| v.iter().map(|&i| f[i as usize][1]).sum::<f64>();
        0.5 * (sum(&self.grips.0) - sum(&self.grips.1))
    }

    /// The length the axial strain is measured over (m): the platen spacing at first contact
    /// (at the start of loading for the biaxial test), or the free length between the grips.
    fn gauge_length(&self) -> f64 {
        if self.params.kind == TestKind::Tension {
            self.w0
        } else {
            self.h0
        }
    }

    /// The biaxial test's start of loading: the confinement strains are kept, the strains'
    /// references reset to the confined specimen, and the curve restarts there.
    fn start_loading_biaxial(&mut self) -> Result<(), LabError> {
        let (h, w) = (self.spacing(), self.side_separation());
        let [h1, w1] = self.first_contact;
        self.h0 = h;
        self.w0 = w;
        self.acceleration_time = LOADING_ACCELERATION_TRANSITS * self.h0 / self.wave_speed();
        self.confinement = Some([(h1 - h) / h1, (w1 - w) / w1]);
        self.curve.clear();
        self.record()
    }

    /// The platens start loading from rest (they are at rest after seating) and reach the
    /// loading speed linearly in time over [`LabTest::acceleration_time`]: a jump to full
    /// speed would send a stress wave of about rho c v through the specimen, which against
    /// stiff platens is larger than the seating stress, and its oscillation would be read as a
    /// peak ([`LabError::Transient`]). Once the adaptive slow-down has begun,
    /// [`LabTest::control_rate`] sets the speed instead.
    fn accelerate(&mut self) {
        let (Some(t0), None) = (self.loading_time, self.slowdown_step) else {
            return;
        };
        let v_a = self.params.platen_velocity * self.params.fast_factor.max(1.0);
        let f = if self.acceleration_time > 0.0 {
            ((self.specimen.engine.time() - t0) / self.acceleration_time).min(1.0)
        } else {
            1.0
        };
        self.set_platen_speed(v_a * f);
    }

    /// The scale of the speed of a stress wave through the specimen (m/s), sqrt(E / rho) with
    /// E the largest contact modulus (E* of a linear material, E_bar* of a bond; a bonded
    /// material's own modulus is of that order) and rho the smallest density.
    fn wave_speed(&self) -> f64 {
        let e = &self.specimen.engine;
        let rho = (0..e.particles().len())
            .map(|i| {
                let r = e.particles().r[i];
                e.particles().mass[i] / (std::f64::consts::PI * r * r)
            })
            .filter(|d| d.is_finite() && *d > 0.0)
            .fold(f64::INFINITY, f64::min);
        let modulus = e
            .materials()
            .iter()
            .map(|m| m.emod)
            .chain(e.bond_classes().iter().map(|c| c.bond.pb_emod))
            .fold(0.0, f64::max);
        if rho.is_finite() && modulus > 0.0 {
            (modulus / rho).sqrt()
        } else {
            f64::INFINITY
        }
    }

    /// Sets the speed of each platen (closing), or of each grip (opening) in direct tension.
    fn set_platen_speed(&mut self, v: f64) {
        if self.params.kind == TestKind::Tension {
            self.grip_speed = v;
            let p = self.specimen.engine.motion_mut();
            for &i in &self.grips.0 {
                p.v[i as usize] = [0.0, -v];
            }
            for &i in &self.grips.1 {
                p.v[i as usize] = [0.0, v];
            }
            return;
        }
        let e = &mut self.specimen.engine;
        e.set_wall_velocity(0, [0.0, v]);
        e.set_wall_velocity(1, [0.0, -v]);
    }

    /// Current platen speed (m/s); the grips' speed in direct tension.
    pub fn platen_speed(&self) -> f64 {
        if self.params.kind == TestKind::Tension {
            return self.grip_speed;
        }
        self.specimen.engine.walls()[0].velocity[1]
    }

    /// Adaptive loading: fast until the first crack, then a linear ramp down to the set rate.
    fn control_rate(&mut self) {
        let p = self.params;
        if p.fast_factor <= 1.0 {
            return;
        }
        let step = self.specimen.engine.steps();
        let time = self.specimen.engine.time();
        if self.slowdown_step.is_none() && !self.cracks.is_empty() {
            self.slowdown_step = Some(step);
            self.slowdown_time = Some(time);
            self.slowdown_stress = Some(self.axial_stress());
        }
        if self.slowdown_step.is_some() {
            let f = self.ramp_progress(step, time);
            let factor = p.fast_factor + (1.0 - p.fast_factor) * f;
            self.set_platen_speed(p.platen_velocity * factor);
            if f >= 1.0 && self.rate_reached.is_none() {
                self.rate_reached = Some((step, self.axial_stress()));
            }
        }
    }

    /// Progress of the slow-down ramp at `step` and `time`, 0 (the fast speed) to 1 (the
    /// loading rate); 0 before the slow-down began.
    fn ramp_progress(&self, step: u64, time: f64) -> f64 {
        let p = &self.params;
        let (Some(s0), Some(t0)) = (self.slowdown_step, self.slowdown_time) else {
            return 0.0;
        };
        if step < s0 {
            return 0.0;
        }
        match p.ramp {
            SlowdownRamp::Steps(0) => 1.0,
            SlowdownRamp::Steps(n) => ((step - s0) as f64 / n as f64).min(1.0),
            SlowdownRamp::Strain(e) => {
                // T = e h0 / (v_fast + v), per-platen speeds
                let duration =
                    e * self.gauge_length() / (p.platen_velocity * (p.fast_factor + 1.0));
                if duration > 0.0 {
                    ((time - t0) / duration).min(1.0)
                } else {
                    1.0
                }
            }
        }
    }

    /// Platen speed over the loading rate at a recorded curve point: 1 at a constant rate or
    /// after the ramp, `fast_factor` before the slow-down.
    pub fn speed_factor_at(&self, c: &CurvePoint) -> f64 {
        let fast = self.params.fast_factor;
        if fast <= 1.0 {
            return 1.0;
        }
        fast + (1.0 - fast) * self.ramp_progress(c.step, c.time)
    }

    fn lateral_width(&self) -> f64 {
        let x = &self.specimen.engine.particles().x;
        let mean = |v: &[u32]| {
            if v.is_empty() {
                0.0
            } else {
                v.iter().map(|&i| x[i as usize][0]).sum::<f64>() / v.len() as f64
            }
        };
        mean(&self.lateral.1) - mean(&self.lateral.0)
    }

    /// Platen spacing (m).
    pub fn spacing(&self) -> f64 {
        if self.params.kind == TestKind::Tension {
            return self.grip_separation();
        }
        let w = &self.specimen.engine.walls();
        w[1].p0[1] - w[0].p0[1]
    }

    /// Axial strain: (h_0 - h)/h_0 from the platen spacing (compression positive); direct
    /// tension (s - s_0)/L_0, s the grips' separation and L_0 the free length between them
    /// (extension positive).
    pub fn axial_strain(&self) -> f64 {
        if self.params.kind == TestKind::Tension {
            (self.grip_separation() - self.grip_s0) / self.w0
        } else {
            (self.h0 - self.spacing()) / self.h0
        }
    }

    /// Axial stress (Pa): UCS F/W (compression positive); Brazilian 2F/(pi D t); biaxial
    /// sigma_1 = F/w with w the current side-wall separation; direct tension F/W (tension
    /// positive). F is the mean of the two platens' (grips') forces per unit thickness.
    pub fn axial_stress(&self) -> f64 {
        let w = self.specimen.engine.walls();
        match self.params.kind {
            TestKind::Ucs => 0.5 * (w[1].force[1] - w[0].force[1]) / self.width,
            TestKind::Bts => {
                let f = 0.5 * (w[1].force[1] - w[0].force[1]);
                2.0 * f / (std::f64::consts::PI * self.width)
            }
            TestKind::Biaxial => 0.5 * (w[1].force[1] - w[0].force[1]) / self.side_separation(),
            TestKind::Tension => self.grip_force() / self.width,
            TestKind::None => 0.0,
        }
    }

    /// The measurement circles' mean strain (zero without circles).
    fn circles_strain(&self) -> [[f64; 2]; 2] {
        let x = &self.specimen.engine.particles().x;
        let mut sum = [[0.0; 2]; 2];
        for c in &self.circles {
            let e = c.strain(x);
            for i in 0..2 {
                for j in 0..2 {
                    sum[i][j] += e[i][j];
                }
            }
        }
        let n = self.circles.len().max(1) as f64;
        sum.map(|row| row.map(|v| v / n))
    }

    /// (lateral strain, extension positive; axial strain where it is measured, compression
    /// positive): the circles' mean (eps_xx, -eps_yy), or the outermost particles' width
    /// strain with the platen strain; (0, platen strain) for a Brazilian test.
    fn lateral_and_local_axial(&self) -> (f64, f64) {
        match (self.params.kind, self.params.lateral_strain) {
            (TestKind::Bts | TestKind::Tension | TestKind::None, _) => (0.0, self.axial_strain()),
            (TestKind::Biaxial, _) => (
                (self.side_separation() - self.w0) / self.w0,
                self.axial_strain(),
            ),
            (TestKind::Ucs, LateralStrain::Circles) => {
                let e = self.circles_strain();
                (e[0][0], -e[1][1])
            }
            (TestKind::Ucs, LateralStrain::Outermost) => {
                let lateral = if self.lateral_w0 == 0.0 {
                    0.0
                } else {
                    (self.lateral_width() - self.lateral_w0) / self.lateral_w0
                };
                (lateral, self.axial_strain())
            }
        }
    }

    /// Axial strain (compression positive) where the lateral strain is measured: the circles'
    /// mean -eps_yy, or the platen strain for the outermost-particle method and Brazilian tests.
    pub fn local_axial_strain(&self) -> f64 {
        self.lateral_and_local_axial().1
    }

    /// Lateral strain (extension positive).
    pub fn lateral_strain(&self) -> f64 {
        self.lateral_and_local_axial().0
    }

    fn record(&mut self) -> Result<(), LabError> {
        let e = &self.specimen.engine;
        let en = if e.settings().track_energy {
            e.energy()
        } else {
            *e.ledger()
        };
        let kinetic = if e.settings().track_energy {
            en.kinetic
        } else {
            e.kinetic_energy()
        };
        let work = self
            .specimen
            .engine
            .walls()
            .iter()
            .map(|w| w.work)
            .sum::<f64>();
        if e.settings().track_energy && work > 0.0 && kinetic > 0.5 * work {
            return Err(LabError::Runaway {
                step: e.steps(),
                time: e.time(),
                kinetic,
                work,
            });
        }
        let (lateral_strain, local_axial_strain) = self.lateral_and_local_axial();
        self.curve.push(CurvePoint {
            time: e.time(),
            step: e.steps(),
            axial_strain: self.axial_strain(),
            lateral_strain,
            local_axial_strain,
            axial_stress: self.axial_stress(),
            cracks: self.cracks.len(),
            boundary_work: en.boundary_work,
            strain_energy: en.strain,
            kinetic_energy: en.kinetic,
            friction: en.friction,
            damping: en.damping,
            bond_break: en.bond_break,
            confining_stress: self.confining_stress(),
        });
        Ok(())
    }

    /// Current status.
    pub fn status(&self) -> Status {
        Status {
            phase: self.phase,
            step: self.specimen.engine.steps(),
            axial_strain: self.axial_strain(),
            axial_stress: self.axial_stress(),
            peak: self.peak,
            cracks: self.cracks.len(),
        }
    }

    /// Advance by up to `steps` steps (fewer if the test ends).
    pub fn advance(&mut self, steps: u64) -> Result<Status, LabError> {
        feldspar_core::reduce::on_pool(|| self.advance_here(steps))
    }

    fn advance_here(&mut self, steps: u64) -> Result<Status, LabError> {
        let every = self.params.record_every.max(1);
        for _ in 0..steps {
            if self.phase == Phase::Done {
                break;
            }
            self.specimen.engine.step_deferred()?;
            let events = self.specimen.engine.take_events();
            let strain = self.axial_strain();
            let stress = self.axial_stress();
            for ev in &events {
                let m = |i: u32| {
                    self.specimen.minerals[self.specimen.mineral_of(i as usize)]
                        .name
                        .clone()
                };
                let minerals = [m(ev.i), m(ev.j)];
                self.cracks
                    .push(Crack::from_event(ev, strain, stress, minerals));
            }
            match self.phase {
                Phase::Seating => {
                    if self.seat()? {
                        self.phase = Phase::Loading;
                        self.loading_step = Some(self.specimen.engine.steps());
                        self.loading_time = Some(self.specimen.engine.time());
                        self.set_platen_speed(0.0);
                        if self.params.kind == TestKind::Biaxial {
                            self.start_loading_biaxial()?;
                        }
                    }
                }
                Phase::Loading => {
                    // sigma_3 (0 without confinement): the peak is that of sigma_1, the stop
                    // compares the deviatoric stress q = sigma_1 - sigma_3 with its peak
                    let conf = self.confining_stress();
                    if self.params.kind == TestKind::Biaxial {
                        let pc = self.params.confining_stress;
                        let err = (self.wall_stress(2) - pc)
                            .abs()
                            .max((self.wall_stress(3) - pc).abs())
                            / pc;
                        self.confining_max_error = self.confining_max_error.max(err);
                        self.confining_sum.0 += conf;
                        self.confining_sum.1 += 1;
                    }
                    if stress > self.peak {
                        self.peak = stress;
                        self.peak_strain = strain;
                        self.peak_confining = conf;
                    }
                    let q_peak = self.peak - self.peak_confining;
                    if q_peak > 2.0 * self.params.seating_stress
                        && stress - conf < self.params.stop_fraction * q_peak
                        && strain > self.peak_strain
                    {
                        if self.cracks.is_empty() {
                            return Err(LabError::Transient {
                                step: self.specimen.engine.steps(),
                                peak_mpa: self.peak * 1e-6,
                                stress_mpa: stress * 1e-6,
                                stop_fraction: self.params.stop_fraction,
                            });
                        }
                        self.stop_reason = format!(
                            "stress fell below {} of the peak",
                            self.params.stop_fraction
                        );
                        self.phase = Phase::Done;
                    }
                }
                Phase::Done => {}
            }
            if strain >= self.params.max_strain && self.phase != Phase::Done {
                self.stop_reason = format!("axial strain limit {} reached", self.params.max_strain);
                self.phase = Phase::Done;
            }
            if self.phase == Phase::Loading {
                self.accelerate();
                self.control_rate();
                if self.params.kind == TestKind::Biaxial {
                    let cap = SERVO_VELOCITY_CAP
                        * self.params.platen_velocity
                        * self.params.fast_factor.max(1.0);
                    self.servo_walls(2, 4, self.params.confining_stress, cap);
                }
            }
            if self.specimen.engine.steps().is_multiple_of(every) || self.phase == Phase::Done {
                self.record()?;
            }
        }
        Ok(self.status())
    }

    /// Run to the end; `progress` is called after every chunk of `chunk` steps.
    pub fn run(
        &mut self,
        chunk: u64,
        mut progress: impl FnMut(&Status),
    ) -> Result<TestResult, LabError> {
        while self.phase != Phase::Done {
            let s = self.advance(chunk)?;
            progress(&s);
        }
        Ok(self.result())
    }

    /// The loading's curve points (for the biaxial test the whole curve, which restarts at
    /// the start of loading).
    fn loading_curve(&self) -> &[CurvePoint] {
        &self.curve
    }

    /// Young's modulus (Pa) read by `method` from the deviatoric stress against the axial
    /// strain ([`modulus`]); None for a test that reads none.
    pub fn youngs_modulus_by(&self, method: ModulusMethod) -> Option<f64> {
        if !self.params.kind.has_modulus() {
            return None;
        }
        modulus(
            self.loading_curve(),
            self.peak - self.peak_confining,
            self.peak_strain,
            method,
        )
        .0
    }

    /// Results from the recorded curve.
    pub fn result(&self) -> TestResult {
        let kind = self.params.kind;
        let curve = self.loading_curve();
        // the deviatoric peak q = sigma_1 - sigma_3 (the peak itself without confinement)
        let q_peak = self.peak - self.peak_confining;
        let read = kind
            .has_modulus()
            .then(|| {
                modulus_reading_point(curve, q_peak, self.peak_strain, self.params.modulus_method)
            })
            .flatten();
        let (e_mod, nu) = if kind.has_modulus() {
            let (e, n) = modulus(curve, q_peak, self.peak_strain, self.params.modulus_method);
            (e, n.filter(|_| kind.has_lateral_strain()))
        } else {
            (None, None)
        };
        let compression = kind.has_lateral_strain();
        let biaxial = kind == TestKind::Biaxial;
        TestResult {
            kind,
            peak_stress: self.peak,
            strain_at_peak: self.peak_strain,
            youngs_modulus: e_mod,
            poisson_ratio: nu,
            peak_force: (kind == TestKind::Bts)
                .then(|| self.peak * std::f64::consts::PI * self.width / 2.0),
            crack_counts: CrackCounts::of(&self.cracks),
            steps: self.specimen.engine.steps(),
            stop_reason: self.stop_reason.clone(),
            schedule: self.slowdown_step.map(|step| Schedule {
                slowdown_step: step,
                slowdown_stress: self.slowdown_stress.unwrap_or(0.0),
                rate_reached: self.rate_reached,
            }),
            modulus_read: read.map(|c| (c.step, c.axial_stress)),
            modulus_read_speed: read.map(|c| self.speed_factor_at(c)),
            tensile_strength: matches!(kind, TestKind::Bts | TestKind::Tension)
                .then_some(self.peak),
            confining_stress: (biaxial && self.confining_sum.1 > 0)
                .then(|| self.confining_sum.0 / self.confining_sum.1 as f64),
            confining_stress_max_error: (biaxial && self.confining_sum.1 > 0)
                .then_some(self.confining_max_error),
            confinement_strain: self.confinement,
            crack_initiation_stress: compression
                .then(|| match self.params.crack_initiation {
                    CrackInitiation::Volumetric => {
                        crack_initiation_volumetric(curve, q_peak, self.peak_strain)
                    }
                    CrackInitiation::CrackCount => crack_initiation_count(curve, self.peak_strain),
                })
                .flatten(),
            crack_damage_stress: compression
                .then(|| crack_damage(curve, self.peak_strain))
                .flatten(),
        }
    }
}

/// The pre-peak branch of a curve: the points up to the strain at the peak.
fn pre_peak(curve: &[CurvePoint], peak_strain: f64) -> Vec<&CurvePoint> {
    curve
        .iter()
        .filter(|c| c.axial_strain <= peak_strain)
        .collect()
}

/// Least-squares line y = a + b x through the points; None with fewer than two distinct x.
pub fn least_squares(pts: impl Iterator<Item = (f64, f64)> + Clone) -> Option<(f64, f64)> {
    let n = pts.clone().count() as f64;
    if n < 2.0 {
        return None;
    }
    let mx = pts.clone().map(|p| p.0).sum::<f64>() / n;
    let my = pts.clone().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = pts.clone().map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = pts.map(|(x, _)| (x - mx).powi(2)).sum();
    (sxx > 0.0).then(|| (my - sxy / sxx * mx, sxy / sxx))
}

/// Crack-damage stress CD (Pa): sigma_1 at the largest area strain
/// ([`CurvePoint::volumetric_strain`], compression positive) of the pre-peak branch, where
/// the volumetric strain reverses from compaction to dilation (Bieniawski 1967; Martin and
/// Chandler 1994). None when its largest value is the last pre-peak point (no reversal before
/// the peak) or the branch has fewer than three points.
pub fn crack_damage(curve: &[CurvePoint], peak_strain: f64) -> Option<f64> {
    let pre = pre_peak(curve, peak_strain);
    if pre.len() < 3 {
        return None;
    }
    let mut best = 0;
    for (k, c) in pre.iter().enumerate() {
        if c.volumetric_strain() > pre[best].volumetric_strain() {
            best = k;
        }
    }
    (best + 1 < pre.len()).then(|| pre[best].axial_stress)
}

/// Crack-initiation stress CI (Pa) by the crack volumetric strain (Martin and Chandler 1994;
/// [`CrackInitiation::Volumetric`]): the elastic area strain eps_v^el = a + C q is the
/// least-squares line of eps_v against q = sigma_1 - sigma_3 over [`CI_FIT_RANGE`] of
/// `q_peak` (in 2D, C = (1 - nu) / E), the crack volumetric strain is eps_v - eps_v^el, and CI
/// is sigma_1 at the first pre-peak point above the fit range from which on the crack
/// volumetric strain stays below -[`CI_VOLUMETRIC_TOLERANCE`] C q_peak (dilatant cracking) up
/// to the peak. None without a fit or when it never departs before the peak.
pub fn crack_initiation_volumetric(
    curve: &[CurvePoint],
    q_peak: f64,
    peak_strain: f64,
) -> Option<f64> {
    let pre = pre_peak(curve, peak_strain);
    let (lo, hi) = (CI_FIT_RANGE.0 * q_peak, CI_FIT_RANGE.1 * q_peak);
    let (a, c) = least_squares(
        pre.iter()
            .filter(|p| p.deviatoric_stress() >= lo && p.deviatoric_stress() <= hi)
            .map(|p| (p.deviatoric_stress(), p.volumetric_strain())),
    )?;
    if c <= 0.0 {
        return None;
    }
    let tol = CI_VOLUMETRIC_TOLERANCE * c * q_peak;
    let above: Vec<&&CurvePoint> = pre.iter().filter(|p| p.deviatoric_stress() > hi).collect();
    let crack = |p: &CurvePoint| p.volumetric_strain() - (a + c * p.deviatoric_stress());
    // the last point still within the tolerance; CI is the next one
    let last_within = above.iter().rposition(|p| crack(p) >= -tol);
    let k = last_within.map_or(0, |k| k + 1);
    above.get(k).map(|p| p.axial_stress)
}

/// Crack-initiation stress CI (Pa) from the crack count ([`CrackInitiation::CrackCount`]):
/// sigma_1 at the first pre-peak point whose cumulative crack count reaches
/// [`CI_CRACK_FRACTION`] of the count at the last pre-peak point (at least one crack). None
/// without cracks before the peak.
pub fn crack_initiation_count(curve: &[CurvePoint], peak_strain: f64) -> Option<f64> {
    let pre = pre_peak(curve, peak_strain);
    let n_peak = pre.last()?.cracks;
    if n_peak == 0 {
        return None;
    }
    let threshold = ((CI_CRACK_FRACTION * n_peak as f64).ceil() as usize).max(1);
    pre.iter()
        .find(|p| p.cracks >= threshold)
        .map(|p| p.axial_stress)
}

fn p_rmax(r: &[f64]) -> f64 {
    r.iter().cloned().fold(0.0, f64::max)
}

/// The last curve point that [`modulus`] reads: the first pre-peak point at or above half the
/// peak for `secant50`, the last pre-peak point of the fitted range (0.4-0.6 or 0.1-0.5 of the
/// peak) otherwise.
pub fn modulus_reading_point(
    curve: &[CurvePoint],
    peak: f64,
    peak_strain: f64,
    method: ModulusMethod,
) -> Option<&CurvePoint> {
    let pre = || curve.iter().filter(move |c| c.axial_strain <= peak_strain);
    let in_range = |lo: f64, hi: f64| {
        pre().rfind(|c| c.deviatoric_stress() >= lo * peak && c.deviatoric_stress() <= hi * peak)
    };
    match method {
        ModulusMethod::Secant50 => pre().find(|c| c.deviatoric_stress() >= 0.5 * peak),
        ModulusMethod::Tangent50 => in_range(0.4, 0.6),
        ModulusMethod::LinearFit => in_range(0.1, 0.5),
    }
}

/// Young's modulus and Poisson's ratio from the pre-peak branch of the curve: E from the
/// deviatoric stress q = sigma_1 - sigma_3 ([`CurvePoint::deviatoric_stress`], the axial stress
/// without confinement) against the axial strain, nu = lateral over local axial strain;
/// `peak` is the deviatoric peak. Under a constant sigma_3 an elastic specimen gives
/// d eps_a = dq / E and d eps_l = nu dq / E (closed form; docs/lab-tests.md).
pub fn modulus(
    curve: &[CurvePoint],
    peak: f64,
    peak_strain: f64,
    method: ModulusMethod,
) -> (Option<f64>, Option<f64>) {
    let pre: Vec<&CurvePoint> = curve
        .iter()
        .filter(|c| c.axial_strain <= peak_strain)
        .collect();
    if pre.len() < 3 || peak <= 0.0 {
        return (None, None);
    }
    let fit = |lo: f64, hi: f64| -> (Option<f64>, Option<f64>) {
        let pts: Vec<&&CurvePoint> = pre
            .iter()
            .filter(|c| c.deviatoric_stress() >= lo * peak && c.deviatoric_stress() <= hi * peak)
            .collect();
        if pts.len() < 2 {
            return (None, None);
        }
        let slope = |ys: &dyn Fn(&CurvePoint) -> f64, xs: &dyn Fn(&CurvePoint) -> f64| {
            let n = pts.len() as f64;
            let mx = pts.iter().map(|c| xs(c)).sum::<f64>() / n;
            let my = pts.iter().map(|c| ys(c)).sum::<f64>() / n;
            let sxy: f64 = pts.iter().map(|c| (xs(c) - mx) * (ys(c) - my)).sum();
            let sxx: f64 = pts.iter().map(|c| (xs(c) - mx).powi(2)).sum();
            (sxx > 0.0).then(|| sxy / sxx)
        };
        let e = slope(&|c| c.deviatoric_stress(), &|c| c.axial_strain);
        let nu = slope(&|c| c.lateral_strain, &|c| c.local_axial_strain);
        (e, nu)
    };
    match method {
        ModulusMethod::Secant50 => match modulus_reading_point(curve, peak, peak_strain, method) {
            Some(c) if c.axial_strain > 0.0 => (
                Some(c.deviatoric_stress() / c.axial_strain),
                (c.local_axial_strain > 0.0).then(|| c.lateral_strain / c.local_axial_strain),
            ),
            _ => (None, None),
        },
        ModulusMethod::Tangent50 => fit(0.4, 0.6),
        ModulusMethod::LinearFit => fit(0.1, 0.5),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A disordered cloud of points, deterministic.
    fn cloud(n: usize) -> Vec<[f64; 2]> {
        let mut s: u64 = 12345;
        let mut r = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| [0.01 + 0.02 * r(), 0.03 + 0.02 * r()])
            .collect()
    }

    #[test]
    fn circle_strain_of_an_affine_deformation_is_exact() {
        let x0 = cloud(400);
        let c = MeasurementCircle::new([0.02, 0.04], 0.008, &x0);
        assert!(c.members.len() > 100, "{} members", c.members.len());
        // x = x0 + L (x0 - o) + translation, with a non-symmetric L
        let l = [[2e-4, 3e-5], [-1e-5, -1e-3]];
        let o = [0.013, 0.041];
        let x: Vec<[f64; 2]> = x0
            .iter()
            .map(|p| {
                let d = [p[0] - o[0], p[1] - o[1]];
                [
                    p[0] + l[0][0] * d[0] + l[0][1] * d[1] + 1e-6,
                    p[1] + l[1][0] * d[0] + l[1][1] * d[1] - 2e-6,
                ]
            })
            .collect();
        let e = c.strain(&x);
        let want = [[2e-4, 1e-5], [1e-5, -1e-3]];
        for i in 0..2 {
            for j in 0..2 {
                assert!(
                    (e[i][j] - want[i][j]).abs() < 1e-12,
                    "eps[{i}][{j}] = {:e}, want {:e}",
                    e[i][j],
                    want[i][j]
                );
            }
        }
    }

    #[test]
    fn circle_strain_ignores_rigid_motion_and_averages_noise() {
        let x0 = cloud(400);
        let c = MeasurementCircle::new([0.02, 0.04], 0.008, &x0);
        // a small rigid rotation about an outside point, a translation, and per-particle
        // noise of 1e-7 m on top of a lateral strain of 1e-4
        let th: f64 = 1e-4;
        let (cs, sn) = (th.cos(), th.sin());
        let mut s: u64 = 7;
        let mut noise = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
            ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2e-7
        };
        let x: Vec<[f64; 2]> = x0
            .iter()
            .map(|p| {
                let q = [p[0] * (1.0 + 1e-4), p[1]];
                [
                    cs * q[0] - sn * q[1] + 3e-6 + noise(),
                    sn * q[0] + cs * q[1] + noise(),
                ]
            })
            .collect();
        let e = c.strain(&x);
        assert!((e[0][0] - 1e-4).abs() < 3e-6, "eps_xx {:e}", e[0][0]);
        assert!(e[1][1].abs() < 3e-6, "eps_yy {:e}", e[1][1]);
        assert!(e[0][1].abs() < 3e-6, "eps_xy {:e}", e[0][1]);
    }

    /// Crack dilatancy of the synthetic curve: the volumetric strain reverses 60 MPa past CI.
    const K_CRACK: f64 = 0.8 / (2.0 * 50e9 * 60e6);

    /// A synthetic compression curve: elastic (E, nu, under sigma_3) up to sigma_ci, then a
    /// crack volumetric strain -k (q - q_ci)^2 that reverses the volumetric strain; cracks at
    /// a rate that grows from sigma_ci. Points every 1 MPa of q up to the peak q_peak.
    fn synthetic(sigma_3: f64, q_ci: f64, q_peak: f64) -> Vec<CurvePoint> {
        let (e, nu, k) = (50e9, 0.2, K_CRACK);
        (0..=(q_peak / 1e6) as usize)
            .map(|n| {
                let q = n as f64 * 1e6;
                let crack = if q > q_ci {
                    k * (q - q_ci).powi(2)
                } else {
                    0.0
                };
                let axial = q / e;
                CurvePoint {
                    time: n as f64,
                    step: n as u64,
                    axial_strain: axial,
                    lateral_strain: nu * q / e + crack,
                    local_axial_strain: axial,
                    axial_stress: sigma_3 + q,
                    cracks: if q > q_ci {
                        ((q - q_ci) / 1e6).powi(2) as usize
                    } else {
                        0
                    },
                    boundary_work: 0.0,
                    strain_energy: 0.0,
                    kinetic_energy: 0.0,
                    friction: 0.0,
                    damping: 0.0,
                    bond_break: 0.0,
                    confining_stress: sigma_3,
                }
            })
            .collect()
    }

    /// CI where the crack volumetric strain departs by the stated tolerance, CD at the
    /// maximum of the volumetric strain: both as the closed forms of the synthetic curve give
    /// them, with and without confinement.
    #[test]
    fn crack_thresholds_of_a_synthetic_curve() {
        for sigma_3 in [0.0, 10e6] {
            let (q_ci, q_peak) = (60e6, 150e6);
            let c = synthetic(sigma_3, q_ci, q_peak);
            let peak_strain = c.last().unwrap().axial_strain;
            // eps_v = (1 - nu) q / E - k (q - q_ci)^2: its maximum at
            // q = q_ci + (1 - nu) / (2 k E)
            let q_cd = q_ci + 0.8 / (2.0 * K_CRACK * 50e9);
            let cd = crack_damage(&c, peak_strain).unwrap();
            assert!(
                (cd - sigma_3 - q_cd).abs() <= 1e6,
                "CD {cd} against {}",
                q_cd + sigma_3
            );
            // the crack volumetric strain reaches -0.02 C q_peak, C = (1 - nu) / E, at
            // q = q_ci + sqrt(0.02 C q_peak / k)
            let q_tol = q_ci + (0.02 * 0.8 / 50e9 * q_peak / K_CRACK).sqrt();
            let ci = crack_initiation_volumetric(&c, q_peak, peak_strain).unwrap();
            assert!(
                (ci - sigma_3 - q_tol).abs() <= 1e6,
                "CI {ci} against {}",
                q_tol + sigma_3
            );
            assert!(ci < cd);
            // the crack count: 5 % of the count at the peak
            let n_peak = c.last().unwrap().cracks as f64;
            let q_n = q_ci + (0.05 * n_peak).sqrt() * 1e6;
            let cc = crack_initiation_count(&c, peak_strain).unwrap();
            assert!(
                (cc - sigma_3 - q_n).abs() <= 1e6,
                "CI count {cc} against {}",
                q_n + sigma_3
            );
        }
        // an elastic curve has no threshold
        let elastic = synthetic(0.0, 1e12, 100e6);
        let ps = elastic.last().unwrap().axial_strain;
        assert_eq!(crack_damage(&elastic, ps), None);
        assert_eq!(crack_initiation_volumetric(&elastic, 100e6, ps), None);
        assert_eq!(crack_initiation_count(&elastic, ps), None);
    }

    #[test]
    fn an_empty_circle_measures_nothing() {
        let x0 = cloud(50);
        let c = MeasurementCircle::new([1.0, 1.0], 0.001, &x0);
        assert!(c.members.is_empty());
        assert_eq!(c.strain(&x0), [[0.0; 2]; 2]);
    }
}
