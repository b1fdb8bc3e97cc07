//! The fully resolved configuration: plain `f64` fields in SI units (angles in degrees, as PFC
//! stores them), enums for the choices, every default and preset value filled in.

use std::collections::BTreeMap;
use std::path::PathBuf;

// The lab's own option types (one definition per concept, as the specimen's): a test kind is
// defined in feldspar-lab and named here.
pub use feldspar_core::{
    BondMaterial, DampingVelocity, JointKinematics, LinearMaterial, TimestepMethod,
};
pub use feldspar_lab::{CrackInitiation, LateralStrain, ModulusMethod, TestKind};
// The radius bin, the materials and the joint set are the library's own structs too: the
// resolved configuration holds what the specimen and the engine take.
pub use feldspar_specimen::genesis::{PackingRelaxation, RadiusBin};
pub use feldspar_specimen::grains::GrainPreset;
pub use feldspar_specimen::specimen::{JointNormal, JointSpec, JointsBetween, StiffnessReading};
use serde::{Deserialize, Serialize};

/// The mineral names a `[minerals.<name>]` table may use, in Feldspar's fixed order (the order of
/// [`Config::minerals_in_order`] and of mineral ids).
pub const MINERAL_NAMES: [&str; 7] = [
    "quartz",
    "alkali_feldspar",
    "plagioclase",
    "biotite",
    "hornblende",
    "muscovite",
    "calcite",
];

/// The built-in material presets that `material = "..."` may name (besides `"none"`).
pub const MATERIALS: [&str; 1] = ["alashan-granite"];

/// A complete, validated job configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Seed of every random draw (packing, grain structure, mineral placement). Default 1;
    /// 0 to 2^63-1 (TOML integers are signed 64-bit).
    pub seed: u64,
    /// The material preset the minerals and smooth joints were filled from: `"alashan-granite"`
    /// (default) or `"none"` (everything given in the file).
    pub material: String,
    /// The specimen: shape, particle sizes, genesis.
    pub specimen: SpecimenConfig,
    /// The grain structure overlaid on the particles.
    pub grains: GrainsConfig,
    /// Micro-properties per mineral, keyed by mineral name (one of [`MINERAL_NAMES`]).
    pub minerals: BTreeMap<String, MineralConfig>,
    /// The bonded smooth joints on every grain boundary (`[smooth_joint]`; the job file's
    /// `stiffness_reading` is [`JointSpec::reading`]). Ranges: factors > 0 (>= 0 when grains are
    /// disabled), strengths >= 0 (infinite = unbreakable), angles in [0, 90) degrees,
    /// `sj_fric` >= 0, `sj_rmul` > 0.
    pub smooth_joint: JointSpec,
    /// The laboratory test to run.
    pub test: TestConfig,
    /// Numerical settings of the time stepping.
    pub numerics: NumericsConfig,
    /// What is written to disk.
    pub output: OutputConfig,
}

/// Specimen shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(
    rename_all = "snake_case",
    expecting = "one of \"rectangle\", \"disk\" or \"lattice\""
)]
pub enum Shape {
    /// A `width` x `height` rectangle of randomly packed disks (UCS).
    Rectangle,
    /// A disk of `diameter`, carved from a packed rectangle (Brazilian test).
    Disk,
    /// A `width` x `height` regular triangular lattice of equal disks of radius `rmin`
    /// (verification against closed-form elasticity).
    Lattice,
}

impl Shape {
    /// Its name in job files (`specimen.shape`).
    pub fn name(self) -> String {
        variant_name(&self)
    }
}

/// Particle resolution preset; sets `rmin` unless `rmin` is given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", expecting = "one of \"quick\" or \"paper\"")]
pub enum Resolution {
    /// `rmin` = 0.4 mm: about 16 times fewer particles than the paper (about 3,500 disks in a
    /// 40 x 80 mm specimen); minutes per test.
    Quick,
    /// `rmin` = 0.1 mm, as in the study (about 55,560 disks in 40 x 80 mm).
    Paper,
}

impl Resolution {
    /// Its name in job files (`specimen.resolution`).
    pub fn name(self) -> String {
        variant_name(&self)
    }

    /// The minimum particle radius this resolution stands for, in m.
    pub fn rmin(self) -> f64 {
        match self {
            Resolution::Quick => 0.4e-3,
            Resolution::Paper => 0.1e-3,
        }
    }
}

/// How the specimen is packed to the installation stress (PFC `pk_procCode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(
    rename_all = "snake_case",
    expecting = "one of \"grain_scaling\" or \"boundary_contraction\""
)]
pub enum Packing {
    /// Radii are scaled until the mean stress reaches the installation stress (fistPkg
    /// `pk_procCode = 1`).
    GrainScaling,
    /// Servo-controlled walls move in until the installation stress is reached
    /// (`pk_procCode = 0`).
    BoundaryContraction,
}

/// The specimen: its shape, size, particle sizes and genesis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpecimenConfig {
    /// Shape. Default `Rectangle` (`Disk` when `test.kind = "bts"`).
    pub shape: Shape,
    /// Resolution preset that gave `rmin` (kept for the record). Default `Quick`.
    pub resolution: Resolution,
    /// Minimum particle radius, m, > 0. Resolved: the file's `rmin`, else `resolution`'s value
    /// (quick 0.4 mm, paper 0.1 mm).
    pub rmin: f64,
    /// Rmax/Rmin, >= 1; radii are uniform in [rmin, rmin * rmax_ratio] unless `radius_bins`
    /// are given. Default 1.55 (the study); always 1 for a lattice (equal radii rmin).
    pub rmax_ratio: f64,
    /// Radius size distribution (`specimen.radius_bins`, PFC `ball distribute ... bin`): each
    /// bin holds radii uniform in [`lo`, `hi`] x `rmin` (multiples of `rmin`, so `resolution`
    /// scales them), covering `volume_fraction` of the solid area. Each bin
    /// 1 <= lo <= hi <= `rmax_ratio`, fractions in (0, 1] summing to 1 (within 1e-6); not for a
    /// lattice. Default empty: radii uniform in [rmin, rmin * rmax_ratio] (the study).
    ///
    /// [`lo`]: RadiusBin::lo
    /// [`hi`]: RadiusBin::hi
    ///
    /// The bins are the specimen's own [`RadiusBin`]s.
    // always serialised (no skip_serializing_if): checkpoints are bincode, which cannot skip
    #[serde(default)]
    pub radius_bins: Vec<RadiusBin>,
    /// Width (x), m, > 0, for rectangle and lattice. Default 0.04 (40 mm).
    pub width: f64,
    /// Height (y, loading axis), m, > 0, for rectangle and lattice. Default 0.08 (80 mm).
    pub height: f64,
    /// Diameter of a disk specimen, m, > 0. Default 0.04 (40 mm).
    pub diameter: f64,
    /// Isotropic locked-in stress of genesis (PFC `pk_Pm`), Pa, > 0. Default 1e5 (0.1 MPa).
    pub installation_stress: f64,
    /// Packing procedure. Default and only implemented value `GrainScaling`
    /// (`boundary_contraction` is refused with an error).
    pub packing: Packing,
    /// How the packing relaxes. Default `Fire`.
    #[serde(default = "default_relaxation")]
    pub packing_relaxation: PackingRelaxation,
    /// Porosity of genesis' initial cloud of disks, in (0, 1): the disks are drawn at this
    /// porosity before the relaxation and the grain scaling to the installation stress.
    /// Default 0.08 (fistPkg's PB example).
    pub cloud_porosity: f64,
    /// Bonding gap (PFC `pbm_igap`), m, >= 0: pairs whose gap is at most this are bonded at
    /// installation. Default 0 (only touching pairs are bonded, as fistPkg).
    pub installation_gap: f64,
    /// Whether genesis grows floaters (disks with fewer than three contacts) until they have
    /// three, as fistPkg does before bonding. Default true.
    pub eliminate_floaters: bool,
    /// A saved specimen to load instead of generating one. Default none. A relative path is
    /// kept as written (relative to the working directory of the run).
    pub load: Option<PathBuf>,
}

impl SpecimenConfig {
    /// The maximum particle radius, m.
    pub fn rmax(&self) -> f64 {
        self.rmin * self.rmax_ratio
    }

    /// The specimen length along the loading axis, m: the height, or the diameter of a disk.
    pub fn loaded_length(&self) -> f64 {
        match self.shape {
            Shape::Disk => self.diameter,
            Shape::Rectangle | Shape::Lattice => self.height,
        }
    }
}

fn default_relaxation() -> PackingRelaxation {
    PackingRelaxation::Fire
}

/// The grain structure (Potyondy's disk-packing GBM).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GrainsConfig {
    /// Whether a grain structure is built (smooth joints on grain boundaries). Default true
    /// (false for a lattice).
    pub enabled: bool,
    /// The grain-size series that set the diameters, if one was named. Default none.
    pub preset: Option<GrainPreset>,
    /// Minimum grain diameter, m, > 0. Default 0.003 (3 mm); set by `preset` if given.
    pub min_diameter: f64,
    /// Maximum grain diameter, m, >= `min_diameter`. Default 0.005 (5 mm); set by `preset`.
    pub max_diameter: f64,
}

/// Micro-properties of one mineral (intra-grain linear parallel bonds), PFC names. The job
/// file's flat keys (`[minerals.quartz] emod`, `pb_ten`, ...) fill the engine's own
/// [`LinearMaterial`] and [`BondMaterial`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MineralConfig {
    /// Area fraction of the specimen, in [0, 1]; the fractions of all minerals sum to 1
    /// (within 1e-6).
    pub fraction: f64,
    /// The linear contact (`emod` Pa > 0, `kratio` > 0, `fric` >= 0) and the particle
    /// `density` (kg/m3, > 0).
    pub linear: LinearMaterial,
    /// The parallel bond: `pb_emod` Pa > 0, `pb_kratio` > 0, `pb_ten` and `pb_coh` Pa >= 0
    /// (infinite = never breaks in tension or shear), `pb_fa` degrees in [0, 90), `pb_rmul`
    /// > 0, `pb_mcf` in [0, 1].
    pub bond: BondMaterial,
    /// Minimum grain diameter of this mineral, m, > 0; none = `grains.min_diameter`.
    pub min_diameter: Option<f64>,
    /// Maximum grain diameter of this mineral, m, >= its minimum; none = `grains.max_diameter`.
    pub max_diameter: Option<f64>,
}

/// How fast the platens move.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LoadingRate {
    /// Speed of each platen, m/s, > 0 (`test.loading_rate`).
    PlatenVelocity(f64),
    /// Axial strain rate, 1/s, > 0 (`test.strain_rate`); each platen moves at
    /// ½ · rate · loaded length (fistPkg `ct_eRate`).
    StrainRate(f64),
}

impl LoadingRate {
    /// The speed of each platen, m/s, for a specimen of `loaded_length` m along the load.
    pub fn platen_velocity(&self, loaded_length: f64) -> f64 {
        match *self {
            LoadingRate::PlatenVelocity(v) => v,
            LoadingRate::StrainRate(rate) => 0.5 * rate * loaded_length,
        }
    }

    /// The axial strain rate, 1/s, for a specimen of `loaded_length` m (both platens move).
    pub fn strain_rate(&self, loaded_length: f64) -> f64 {
        match *self {
            LoadingRate::PlatenVelocity(v) => 2.0 * v / loaded_length,
            LoadingRate::StrainRate(rate) => rate,
        }
    }
}

/// Length of the adaptive schedule's slow-down ramp, over which the platen speed falls
/// linearly in time from 4x the loading rate to the loading rate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum AdaptiveRamp {
    /// `test.adaptive_ramp_strain`: the axial strain over which the platens slow down, >= 0
    /// (0: at once). A physical length, the same for any time step, resolution or inertia
    /// scale. Default 4e-4 for UCS: the first crack comes at about 0.2 of the peak and E and
    /// nu are read at 0.5 of it, 4.9-5.3e-4 of strain later on the quick and paper Alashan
    /// specimens, so the platens reach the loading rate before the reading (an 8e-4 ramp read
    /// nu 2.3 % low; docs/loading-rate.md). `summary.json` gives the platen speed
    /// where E and nu were read (`schedule.moduli_read_speed`). Default 2e-4 for the Brazilian
    /// test, whose first cracks come close to its peak: the quick disk's 5,000 steps at the
    /// eigenvalue step, the default before 2026-12-17.
    Strain(f64),
    /// `test.adaptive_ramp_steps`: the ramp in steps, a whole number >= 0. Its physical
    /// length changes with the time step (resolution, safety factor, time-step method).
    Steps(u64),
}

/// The test and its control.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TestConfig {
    /// Which test (`"ucs"`, `"bts"`, `"biaxial"`, `"tension"` or `"none"`; the kinds are
    /// feldspar-lab's). Default `Ucs`.
    pub kind: TestKind,
    /// Platen speed or strain rate. Default `PlatenVelocity(0.02)` for UCS (0.02 m/s with the
    /// adaptive schedule, within 1.1 % of a constant 0.005 m/s in the convergence
    /// study) and `PlatenVelocity(0.01)` for the Brazilian test (the study's 0.01 m/s).
    pub loading_rate: LoadingRate,
    /// Seating stress the platens are servoed to before loading, Pa, >= 0. Default 1e5
    /// (0.1 MPa). For a Brazilian test the seating force per unit thickness is this stress
    /// times the diameter.
    pub seating_stress: f64,
    /// Stop when, after the peak, the stress (force for bts) drops below this fraction of the
    /// peak; in (0, 1). Default 0.8.
    pub stop_fraction: f64,
    /// Stop at this axial strain in any case, > 0. Default 0.02.
    pub max_strain: f64,
    /// Effective modulus E* of the grain-platen contacts, Pa, > 0. Default: the largest mineral
    /// `emod`.
    pub platen_emod: f64,
    /// Friction coefficient of the grain-platen contacts, >= 0. Default 0 (frictionless).
    pub platen_fric: f64,
    /// How Young's modulus is measured. Default `Secant50`.
    pub modulus_method: ModulusMethod,
    /// Whether the platens move 4x faster until the first crack and then slow down to the
    /// loading rate over the ramp [`TestConfig::adaptive_ramp`]. Default true
    /// (docs/loading-rate.md).
    pub adaptive_rate: bool,
    /// How many times faster than the loading rate the platens move until the first crack
    /// with [`TestConfig::adaptive_rate`], in [1, 100]. Default 4 (docs/loading-rate.md).
    pub adaptive_fast_factor: f64,
    /// Steps between the recorded points of the curve (curve.csv, the figures, and the points
    /// E and nu are read from), a whole number >= 1. Default 200.
    pub record_every: u64,
    /// Length of the adaptive schedule's slow-down ramp: `test.adaptive_ramp_strain` (the
    /// default) or `test.adaptive_ramp_steps`.
    pub adaptive_ramp: AdaptiveRamp,
    /// How the lateral strain (and so Poisson's ratio) is measured. Default `Circles`: three
    /// measurement circles on the specimen's axis, as fistPkg measures it; `Outermost` reads
    /// the outermost particle of each horizontal band (Feldspar's way before 2026-12-16).
    pub lateral_strain: LateralStrain,
    /// Biaxial test: the confining stress sigma_3 the side walls hold, Pa; > 0 for
    /// `kind = "biaxial"`. Default 0. Other tests do not read it: a value given for them is
    /// checked (>= 0), then set to 0 in the resolved job.
    #[serde(default)]
    pub confining_stress: f64,
    /// Direct tension: the length of each grip, m, > 0 and below half the height (the
    /// particles within it of either end are moved apart as rigid grips). Default 10 % of
    /// `specimen.height`; 0 in the resolved job of any other test.
    #[serde(default)]
    pub grip_length: f64,
    /// How the crack-initiation stress CI of a UCS or biaxial test is read. Default
    /// `Volumetric` (the crack volumetric strain; docs/lab-tests.md).
    #[serde(default)]
    pub crack_initiation: CrackInitiation,
}

/// Numerical settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NumericsConfig {
    /// Local damping coefficient α, in [0, 1). Default 0.7 (fistPkg).
    pub damping: f64,
    /// Which velocity's sign the damping force takes. Default `HalfStep` (PFC's).
    pub damping_velocity: DampingVelocity,
    /// Safety factor on the critical time step, in (0, 1]. Default 0.8.
    pub timestep_safety: f64,
    /// How the critical time step is found. Default `Eigenvalue`.
    pub timestep_method: TimestepMethod,
    /// Factor on every disk's moment of inertia (m R^2 / 2) during a test, in [1, 100]
    /// (rotational inertia scaling, a quasi-static device like PFC's density scaling but on
    /// the rotations alone). Default 1: the disks' own inertia. The highest natural
    /// frequency of a bonded packing is a rotational one, so a factor of 2 lengthens the
    /// critical step by about 1.37x and 4 by about 1.57x (then the translations set it). The
    /// statics do not change, but the slower rotational response moves the dynamic results as a
    /// faster rate would (the paper-resolution UCS at 0.01 m/s: +4 % at 2, where 0.0025-0.01 m/s
    /// spread by 1.5 %); docs/loading-rate.md.
    pub rotational_inertia_scale: f64,
    /// Verlet-list skin as a fraction of `rmin`, > 0. Default 0.5.
    pub skin: f64,
    /// Inner skin of the two-level contact list as a fraction of `rmin`, > 0; a value >= `skin`
    /// turns it off. Default 0.05.
    ///
    /// Of the unbonded candidate pairs within `skin`, those that are open by at least this
    /// (and carry no force) sleep: the force pass skips them until the largest displacement
    /// since the last refresh could have closed the smallest such gap, when the list is split
    /// again. The trajectories are bit-identical with any value (`feldspar_core`'s
    /// `Engine::sleeping_linear`); it only saves work. On the paper-resolution UCS specimen
    /// 0.05 leaves 23,814 of its 31,336 open candidates asleep at the start (0.1: 19,477), for
    /// about 200 refreshes in the main job's UCS test (docs/benchmarks.md).
    pub active_skin: f64,
    /// Whether energy terms (strain, kinetic, damping, friction, bond) are tracked. Default true.
    pub energy: bool,
    /// The largest overlap, as a fraction of the smaller radius, before a run stops as
    /// numerically unstable, in (0, 1]. Default 0.5 (an overlap of half a radius is far beyond
    /// any quasi-static contact).
    pub max_overlap_ratio: f64,
}

/// Output settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    /// Whether PNG figures are drawn. Default true.
    pub png: bool,
    /// Whether VTK files are written. Default true.
    pub vtk: bool,
    /// Wall-clock seconds between checkpoints, > 0. Default 300.
    pub checkpoint_interval: f64,
}

impl Config {
    /// The minimum particle radius, m (the resolved `specimen.rmin`).
    pub fn rmin(&self) -> f64 {
        self.specimen.rmin
    }

    /// The minerals in Feldspar's fixed order ([`MINERAL_NAMES`]), with their names.
    pub fn minerals_in_order(&self) -> Vec<(&'static str, &MineralConfig)> {
        MINERAL_NAMES
            .iter()
            .filter_map(|name| self.minerals.get(*name).map(|m| (*name, m)))
            .collect()
    }

    /// The (min, max) grain diameter of a mineral, m: its own sizes where given, else the
    /// `[grains]` sizes. None if the mineral is not in the configuration.
    pub fn grain_diameters(&self, mineral: &str) -> Option<(f64, f64)> {
        self.minerals.get(mineral).map(|m| {
            (
                m.min_diameter.unwrap_or(self.grains.min_diameter),
                m.max_diameter.unwrap_or(self.grains.max_diameter),
            )
        })
    }

    /// The speed of each platen, m/s (a strain rate converted with the loaded length).
    pub fn platen_velocity(&self) -> f64 {
        self.test
            .loading_rate
            .platen_velocity(self.specimen.loaded_length())
    }
}

/// The name a unit enum variant has in a job file: its serde name, so that the names written
/// are by construction the ones the reader accepts.
pub(crate) fn variant_name<T: serde::Serialize>(v: &T) -> String {
    match toml::Value::try_from(v) {
        Ok(toml::Value::String(s)) => s,
        other => unreachable!("a unit enum variant serialises to a string, not {other:?}"),
    }
}
