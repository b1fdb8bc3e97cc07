//! Specimens: the bonded base material with a grain structure laid over it
//! (docs/reference/grain-structure-and-genesis.md).
//!
//! * **Rectangle**: packed in a vessel of the specimen's size by [`crate::genesis`].
//! * **Disk** (Brazilian test): cut from a packed square block of side D, keeping the particles
//!   whose centre lies inside the circle, as fistPkg's `dc.fis` carves its disk out of the
//!   material (`ball delete range circle ... not`). Cutting keeps the packing statistics of the
//!   interior; packing in a round vessel would add a wall-ordered rim.
//! * **Lattice**: a regular triangular lattice of equal disks, rows horizontal, for
//!   verification.
//!
//! Finalisation (fistPkg `_mpFinalizationPhase`): velocities and contact forces are zeroed; every
//! pair with gap g_c <= installation gap is bonded, with the linear reference gap set to g_c when
//! the disks overlap, so the bonded specimen starts stress-free. In a grain-based specimen each
//! particle takes the grain and mineral of the polygon containing its centre; pairs inside one
//! grain get that mineral's parallel bond, pairs across a boundary a bonded smooth joint whose
//! normal is the normal of the grain edge that the pair's centre line crosses ([`JointNormal`];
//! with `between = minerals` ([`JointsBetween`]) a boundary between two grains of one mineral is
//! bonded like the inside of a grain). The vessel walls are removed afterwards.
//!
//! Smooth-joint stiffness factors (docs/reference/grain-structure-and-genesis.md, stiffness
//! factors): reading
//! **A** sj_kn = f_n k_bar_n, sj_ks = f_s k_bar_s with k_bar_n = E_bar*/(R_1 + R_2)
//! the parallel-bond stiffness that contact would have inside a grain (the two minerals'
//! E_bar* and kappa_bar* averaged); reading **B** takes the whole bonded contact's stiffness
//! per bond area, sj_kn = f_n (k_bar_n + k_n/A_bar), sj_ks = f_s (k_bar_s + k_s/A_bar).
//! Feldspar's configurations default to A, the closer of the two to the study's model at its
//! resolution (E, UCS and the intragrain share of the cracks; docs/fidelity.md, "Which stiffness
//! reading"); B keeps the modulus continuous at unit factors
//! (`feldspar-lab/tests/stiffness_reading.rs`).

use crate::genesis::{
    equilibrate, pack_rectangle, GenesisError, PackingParams, PackingRelaxation, PackingReport,
    RadiusDistribution,
};
use crate::grains::{
    Domain, GrainError, GrainParams, GrainSizeDistribution, GrainStructure, MineralTarget,
};
use feldspar_core::{
    BondMaterial, DampingVelocity, Engine, JointKinematics, JointMaterial, LinearMaterial, Settings,
};
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One mineral: name, linear contact material, parallel-bond material, target area fraction.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct MineralSpec {
    /// Mineral name (e.g. "quartz").
    pub name: String,
    /// Linear contact properties (emod, kratio, fric) and density.
    pub linear: LinearMaterial,
    /// Parallel-bond properties inside grains of this mineral.
    pub bond: BondMaterial,
    /// Target area fraction.
    pub fraction: f64,
    /// Optional grain diameters of this mineral (min, max) in m.
    pub grain_diameters: Option<(f64, f64)>,
}

/// Which reference stiffness the smooth-joint stiffness factors multiply (see module docs).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(expecting = "one of \"A\" or \"B\"")]
pub enum StiffnessReading {
    /// f times the parallel-bond stiffness per area.
    A,
    /// f times (bond + linear) stiffness per bond area.
    B,
}

/// Which direction a grain-boundary smooth joint takes as its normal.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(
    rename_all = "snake_case",
    expecting = "one of \"crossed_edge\" or \"sites\""
)]
pub enum JointNormal {
    /// The normal of the grain edge that the contact's centre line crosses, the crossing
    /// nearest the contact point where it crosses several
    /// ([`crate::grains::GrainStructure::crossed_edge`]): PFC's rule for a contact that
    /// intersects joint segments. The default.
    CrossedEdge,
    /// The direction between the two grains' sites
    /// ([`crate::grains::GrainStructure::boundary_normal`]): the edge normal where the two
    /// grains share the crossed edge, and meaningless near triple junctions where they do not.
    /// Feldspar's rule before 2026-12-23, kept for comparison.
    Sites,
}

/// Which grain boundaries carry smooth joints.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(
    rename_all = "snake_case",
    expecting = "one of \"grains\" or \"minerals\""
)]
pub enum JointsBetween {
    /// Every boundary between two grains (Potyondy's GBM). The default.
    Grains,
    /// Only boundaries between grains of different minerals; a contact between two grains of
    /// one mineral gets that mineral's parallel bond, as inside a grain.
    Minerals,
}

/// Grain-boundary smooth-joint parameters (PFC names).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct JointSpec {
    /// Normal stiffness factor f_n.
    pub sj_kn_factor: f64,
    /// Shear stiffness factor f_s.
    pub sj_ks_factor: f64,
    /// Reading of the factors.
    pub reading: StiffnessReading,
    /// Which relative motion the joints see ([`JointKinematics`]).
    pub kinematics: JointKinematics,
    /// How each joint's normal is chosen.
    pub normal: JointNormal,
    /// Which boundaries are joints.
    pub between: JointsBetween,
    /// Tensile strength (Pa).
    pub sj_ten: f64,
    /// Cohesion (Pa).
    pub sj_coh: f64,
    /// Bond friction angle (deg).
    pub sj_fa: f64,
    /// Friction coefficient.
    pub sj_fric: f64,
    /// Dilation angle (deg).
    pub sj_da: f64,
    /// Radius multiplier.
    pub sj_rmul: f64,
}

/// Specimen geometry.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub enum SpecimenShape {
    /// Rectangle [0, width] x [0, height].
    Rectangle {
        /// Width (m).
        width: f64,
        /// Height (m).
        height: f64,
    },
    /// Disk of diameter D centred at (D/2, D/2).
    Disk {
        /// Diameter (m).
        diameter: f64,
    },
    /// Triangular lattice filling [0, width] x [0, height].
    Lattice {
        /// Width (m).
        width: f64,
        /// Height (m).
        height: f64,
    },
}

/// Everything needed to build a specimen.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct SpecimenParams {
    /// Geometry.
    pub shape: SpecimenShape,
    /// Smallest drawn radius (m); the lattice radius.
    pub rmin: f64,
    /// R_max / R_min.
    pub rmax_ratio: f64,
    /// How the packing draws its radii between R_min and R_max (uniform, as the study, or bins).
    pub radii: RadiusDistribution,
    /// Locked-in isotropic stress of the packing P_m (Pa).
    pub installation_stress: f64,
    /// Cloud porosity of the packing (PFC `pk_nc`).
    pub cloud_porosity: f64,
    /// Minerals (at least one).
    pub minerals: Vec<MineralSpec>,
    /// Grain-boundary joints.
    pub joint: JointSpec,
    /// Grain diameters (min, max) in m; `None` for no grain structure.
    pub grains: Option<(f64, f64)>,
    /// Bonding gap (m): pairs with g_c <= this are bonded (fistPkg `pbm_igap`).
    pub installation_gap: f64,
    /// Grow floaters.
    pub eliminate_floaters: bool,
    /// How the packing stages relax (FIRE or PFC's local damping; see [`crate::genesis`]).
    pub packing_relaxation: PackingRelaxation,
    /// Random seed.
    pub seed: u64,
    /// Engine settings for the specimen's later use (damping, safety, skin...).
    pub settings: Settings,
}

/// Per-mineral area fractions, target and achieved.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct MineralFraction {
    /// Mineral name.
    pub mineral: String,
    /// Target area fraction.
    pub target: f64,
    /// Achieved fraction by grain-polygon area.
    pub achieved: f64,
    /// Achieved fraction by particle area.
    pub achieved_particles: f64,
}

/// Contact counts per model.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct ContactCounts {
    /// Parallel bonds.
    pub parallel_bond: usize,
    /// Smooth joints.
    pub smooth_joint: usize,
    /// Unbonded linear contacts carrying load.
    pub linear: usize,
}

/// Bins of [`JointNormalReport`]'s histograms.
pub const JOINT_NORMAL_BINS: usize = 9;

/// How the grain-boundary joints' normals came out: the rule in use against the other
/// ([`JointNormal`]), so that a change of rule can be judged joint by joint.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct JointNormalReport {
    /// Smooth joints.
    pub joints: usize,
    /// Joints whose crossed-edge normal differs from the site direction by more than 0.01 deg.
    pub changed: usize,
    /// Joints whose centre line could not be walked to the other grain (they keep the site
    /// direction under either rule).
    pub fallbacks: usize,
    /// Angle between the two rules' normals, in [`JOINT_NORMAL_BINS`] bins of 10 deg from 0 to
    /// 90 deg (a normal and its opposite are one orientation); the first bin holds the
    /// unchanged joints too.
    pub angle_change_deg: [usize; JOINT_NORMAL_BINS],
    /// |n_joint . n_contact| under the site rule, in bins of width 1/9 from 0 to 1.
    pub alignment_sites: [usize; JOINT_NORMAL_BINS],
    /// |n_joint . n_contact| under the crossed-edge rule, the same bins.
    pub alignment_crossed_edge: [usize; JOINT_NORMAL_BINS],
    /// Boundary contacts between two grains of one mineral, bonded with that mineral's parallel
    /// bond under `between = minerals` (joints under `grains`).
    pub same_mineral_boundaries: usize,
}

impl JointNormalReport {
    fn bin(x: f64) -> usize {
        ((x * JOINT_NORMAL_BINS as f64) as usize).min(JOINT_NORMAL_BINS - 1)
    }

    /// Adds one joint: the site normal, the crossed-edge normal (`None` for a fallback) and the
    /// contact normal, all unit vectors.
    fn add(&mut self, sites: [f64; 2], crossed: Option<[f64; 2]>, contact: [f64; 2]) {
        let dot = |a: [f64; 2], b: [f64; 2]| (a[0] * b[0] + a[1] * b[1]).abs().min(1.0);
        self.joints += 1;
        let edge = crossed.unwrap_or(sites);
        if crossed.is_none() {
            self.fallbacks += 1;
        }
        let angle = dot(sites, edge).acos().to_degrees();
        if angle > 0.01 {
            self.changed += 1;
        }
        self.angle_change_deg[Self::bin(angle / 90.0)] += 1;
        self.alignment_sites[Self::bin(dot(sites, contact))] += 1;
        self.alignment_crossed_edge[Self::bin(dot(edge, contact))] += 1;
    }
}

/// What was built.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct SpecimenReport {
    /// Particles.
    pub particles: usize,
    /// Porosity 1 - sum(pi R^2) / specimen area.
    pub porosity: f64,
    /// Bonded coordination number 2 (bonds + joints) / particles.
    pub coordination_number: f64,
    /// Number of grains (0 without a grain structure).
    pub grains: usize,
    /// Mean equivalent grain diameter (mm).
    pub mean_grain_diameter_mm: f64,
    /// Mineral fractions.
    pub mineral_fractions: Vec<MineralFraction>,
    /// Contacts per model.
    pub contacts: ContactCounts,
    /// Smallest and largest radius after packing (m).
    pub radius_range: (f64, f64),
    /// Packing details (absent for a lattice).
    pub packing: Option<PackingReport>,
    /// The joints' normals under both rules (empty without grains).
    pub joint_normals: JointNormalReport,
}

/// A finished specimen: the engine (no walls), particle-to-grain map, grains and minerals.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Specimen {
    /// The DEM state; particle material index = mineral index.
    pub engine: Engine,
    /// Geometry.
    pub shape: SpecimenShape,
    /// Minerals, indexed as the particles' materials.
    pub minerals: Vec<MineralSpec>,
    /// Grain of each particle (`u32::MAX` without a grain structure).
    pub grain_of: Vec<u32>,
    /// Grain structure.
    pub grains: Option<GrainStructure>,
    /// Build report.
    pub report: SpecimenReport,
    /// Parameters it was built from.
    pub params: SpecimenParams,
}

/// Errors of specimen building and loading.
#[derive(Debug, thiserror::Error)]
pub enum SpecimenError {
    /// Packing failed.
    #[error(transparent)]
    Genesis(#[from] GenesisError),
    /// Grain structure failed.
    #[error("grain structure: {0}")]
    Grains(#[from] GrainError),
    /// A parameter is invalid.
    #[error("invalid specimen parameter {key}: {msg}")]
    Param {
        /// Key.
        key: String,
        /// What is allowed.
        msg: String,
    },
    /// Reading or writing a saved specimen failed.
    #[error("specimen file {path}: {msg}")]
    File {
        /// Path.
        path: String,
        /// What went wrong.
        msg: String,
    },
}

/// Magic header of saved specimen files, with the layout version: bump the number whenever a
/// serialised struct of the engine or the specimen changes, so old files get a clear error.
pub const MAGIC: &[u8; 8] = b"FSPEC011";

impl Specimen {
    /// Specimen area (m^2): W H, or pi D^2 / 4.
    pub fn area(&self) -> f64 {
        match self.shape {
            SpecimenShape::Rectangle { width, height }
            | SpecimenShape::Lattice { width, height } => width * height,
            SpecimenShape::Disk { diameter } => std::f64::consts::PI * diameter * diameter / 4.0,
        }
    }

    /// Save exactly (bincode) to `path`, atomically (temporary file, then rename).
    pub fn save(&self, path: &Path) -> Result<(), SpecimenError> {
        let err = |m: String| SpecimenError::File {
            path: path.display().to_string(),
            msg: m,
        };
        let bytes = self.to_bytes().map_err(|e| err(e.to_string()))?;
        let tmp = path.with_extension("tmp");
        std::fs::write(&tmp, &bytes).map_err(|e| err(e.to_string()))?;
        std::fs::rename(&tmp, path).map_err(|e| err(e.to_string()))
    }

    /// The bytes [`Specimen::save`] writes: [`MAGIC`], then the bincode encoding.
    pub fn to_bytes(&self) -> Result<Vec<u8>, bincode::Error> {
        let mut bytes = MAGIC.to_vec();
        bincode::serialize_into(&mut bytes, self)?;
        Ok(bytes)
    }

    /// Load a specimen saved by [`Specimen::save`]; a clear error for any other file.
    pub fn load(path: &Path) -> Result<Specimen, SpecimenError> {
        let bytes = std::fs::read(path).map_err(|e| SpecimenError::File {
            path: path.display().to_string(),
            msg: e.to_string(),
        })?;
        Specimen::from_bytes(&bytes, path)
    }

    /// Decode the bytes of a specimen file (`path` names it in errors): the header is checked
    /// (another version's file is refused with both versions named), the decoding is bounded
    /// by the size of `bytes`, and the result is checked for consistency.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Specimen, SpecimenError> {
        let err = |m: String| SpecimenError::File {
            path: path.display().to_string(),
            msg: m,
        };
        if bytes.len() < 8 || &bytes[..8] != MAGIC {
            return Err(err(if bytes.len() >= 8 && &bytes[..5] == b"FSPEC" {
                format!(
                    "written by another Feldspar version (format {}, this version reads {}); rebuild it with `feldspar specimen`",
                    String::from_utf8_lossy(&bytes[5..8]),
                    String::from_utf8_lossy(&MAGIC[5..8])
                )
            } else {
                "not a Feldspar specimen file (bad header)".into()
            }));
        }
        // bounded decoding: a corrupt length prefix cannot make it allocate beyond the file size
        use bincode::Options;
        let opts = bincode::options()
            .with_fixint_encoding()
            .with_limit(bytes.len() as u64);
        let mut s: Specimen = opts
            .deserialize(&bytes[8..])
            .map_err(|e| err(format!("corrupt or incompatible specimen file: {e}")))?;
        s.validate().map_err(err)?;
        s.engine.restore_caches();
        Ok(s)
    }

    /// Consistency checks of a loaded specimen (indices in range, finite values), so that a
    /// corrupt file gives an error rather than a panic in the first step; [`Specimen::load`]
    /// runs them, and so does a loader of a file that holds a specimen (a checkpoint).
    pub fn validate(&self) -> Result<(), String> {
        let e = &self.engine;
        let n = e.particles().len();
        let p = &e.particles();
        let lens = [
            p.v.len(),
            p.w.len(),
            p.r.len(),
            p.mass.len(),
            p.inertia.len(),
            p.material.len(),
            p.fixity.len(),
            p.force.len(),
            p.torque.len(),
            self.grain_of.len(),
        ];
        if lens.iter().any(|&l| l != n) {
            return Err("particle arrays of different lengths".into());
        }
        if p.material
            .iter()
            .any(|&m| m as usize >= e.materials().len())
            || e.materials().len() != self.minerals.len()
        {
            return Err("particle material out of range".into());
        }
        if !p.x.iter().all(|x| x[0].is_finite() && x[1].is_finite())
            || !p.r.iter().all(|r| *r > 0.0 && r.is_finite())
        {
            return Err("non-finite position or bad radius".into());
        }
        e.check_contacts()?;
        if let Some(g) = &self.grains {
            if self
                .grain_of
                .iter()
                .any(|&k| k != u32::MAX && k as usize >= g.len())
            {
                return Err("grain index out of range".into());
            }
        }
        Ok(())
    }

    /// Mineral of each particle.
    pub fn mineral_of(&self, i: usize) -> usize {
        self.engine.particles().material[i] as usize
    }
}

fn check(params: &SpecimenParams) -> Result<(), SpecimenError> {
    let bad = |k: &str, m: &str| {
        Err(SpecimenError::Param {
            key: k.into(),
            msg: m.into(),
        })
    };
    if params.minerals.is_empty() {
        return bad("minerals", "at least one mineral is needed");
    }
    let sum: f64 = params.minerals.iter().map(|m| m.fraction).sum();
    if (sum - 1.0).abs() > 1e-6 {
        return bad(
            "minerals.*.fraction",
            &format!("fractions sum to {sum}, not 1"),
        );
    }
    if params.rmin.is_nan() || params.rmin <= 0.0 {
        return bad("specimen.rmin", "must be > 0");
    }
    Ok(())
}

/// Build a specimen: the packing (or lattice), the grain structure of `params.grains` over
/// it, and the bonds.
pub fn build(params: &SpecimenParams) -> Result<Specimen, SpecimenError> {
    build_over(params, None)
}

/// Build a specimen over a given grain structure (a bicrystal, a map traced from a thin
/// section...) instead of one drawn from `params.grains`: each particle takes the grain whose
/// polygon holds its centre ([`GrainStructure::locate`]), and the overlay and bonding are
/// those of [`build`]. The structure should tile the specimen; its grains' `mineral` fields
/// index `params.minerals`.
pub fn build_with_grains(
    params: &SpecimenParams,
    grains: GrainStructure,
) -> Result<Specimen, SpecimenError> {
    let n = params.minerals.len();
    if let Some(g) = grains.grains.iter().find(|g| g.mineral >= n) {
        return Err(SpecimenError::Param {
            key: format!("grains[{}].mineral", g.id),
            msg: format!(
                "{} is not a mineral index; {n} minerals are given",
                g.mineral
            ),
        });
    }
    build_over(params, Some(grains))
}

fn build_over(
    params: &SpecimenParams,
    given: Option<GrainStructure>,
) -> Result<Specimen, SpecimenError> {
    check(params)?;
    let mut engine;
    let mut packing = None;
    let (w, h) = match params.shape {
        SpecimenShape::Rectangle { width, height } | SpecimenShape::Lattice { width, height } => {
            (width, height)
        }
        SpecimenShape::Disk { diameter } => (diameter, diameter),
    };
    // mean properties for the packing material
    let mean = |f: &dyn Fn(&MineralSpec) -> f64| {
        params
            .minerals
            .iter()
            .map(|m| m.fraction * f(m))
            .sum::<f64>()
    };
    if let SpecimenShape::Lattice { .. } = params.shape {
        engine = lattice(
            w,
            h,
            params.rmin,
            params.minerals[0].linear,
            params.settings,
        );
    } else {
        let pp = PackingParams {
            width: w,
            height: h,
            rmin: params.rmin,
            rmax_ratio: params.rmax_ratio,
            cloud_porosity: params.cloud_porosity,
            installation_stress: params.installation_stress,
            stress_tolerance: 0.01,
            // soft packing contacts: overlaps of about 2 P_m / E (0.4 %) of the radius; the
            // overlap is removed at bonding, so the packing stiffness only sets the geometry.
            emod: params.installation_stress / 2e-3,
            kratio: mean(&|m| m.linear.kratio),
            density: mean(&|m| m.linear.density),
            eliminate_floaters: params.eliminate_floaters,
            seed: params.seed,
            skin_ratio: 0.25,
            relaxation: params.packing_relaxation,
            damping: 0.5,
            radii: params.radii.clone(),
        };
        let (e, rep) = pack_rectangle(&pp)?;
        engine = e;
        packing = Some(rep);
    }
    // carve the disk
    if let SpecimenShape::Disk { diameter } = params.shape {
        let c = [diameter / 2.0, diameter / 2.0];
        let keep: Vec<bool> = engine
            .particles()
            .x
            .iter()
            .map(|x| (x[0] - c[0]).powi(2) + (x[1] - c[1]).powi(2) <= (diameter / 2.0).powi(2))
            .collect();
        engine.retain_particles(&keep);
        engine.clear_walls();
        engine.prepare().map_err(GenesisError::from)?;
    }
    // grains
    let n = engine.particles().len();
    let mut grain_of = vec![u32::MAX; n];
    let mut mineral_of = vec![0u16; n];
    let grains = match (given, params.grains) {
        (Some(gs), _) => {
            for i in 0..n {
                let g = gs.locate(engine.particles().x[i]);
                grain_of[i] = g as u32;
                mineral_of[i] = gs.grains[g].mineral as u16;
            }
            Some(gs)
        }
        (None, Some((dmin, dmax))) => {
            let domain = match params.shape {
                SpecimenShape::Disk { diameter } => Domain::Disk {
                    cx: diameter / 2.0,
                    cy: diameter / 2.0,
                    radius: diameter / 2.0,
                },
                _ => Domain::Rectangle {
                    xmin: 0.0,
                    ymin: 0.0,
                    xmax: w,
                    ymax: h,
                },
            };
            let gp = GrainParams {
                domain,
                sizes: GrainSizeDistribution::Uniform {
                    min_diameter: dmin,
                    max_diameter: dmax,
                },
                minerals: params
                    .minerals
                    .iter()
                    .enumerate()
                    .map(|(k, m)| MineralTarget {
                        mineral: k,
                        area_fraction: m.fraction,
                        size: m
                            .grain_diameters
                            .map(|(a, b)| GrainSizeDistribution::Uniform {
                                min_diameter: a,
                                max_diameter: b,
                            }),
                    })
                    .collect(),
                seed: params.seed ^ 0x9e37_79b9_7f4a_7c15,
            };
            let gs = GrainStructure::build(&gp)?;
            for i in 0..n {
                let g = gs.locate(engine.particles().x[i]);
                grain_of[i] = g as u32;
                mineral_of[i] = gs.grains[g].mineral as u16;
            }
            Some(gs)
        }
        (None, None) => {
            // no grain structure: minerals drawn per particle by fraction
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(params.seed ^ 0x51);
            for m in mineral_of.iter_mut() {
                let u: f64 = rng.gen();
                let mut acc = 0.0;
                for (k, ms) in params.minerals.iter().enumerate() {
                    acc += ms.fraction;
                    if u < acc || k + 1 == params.minerals.len() {
                        *m = k as u16;
                        break;
                    }
                }
            }
            None
        }
    };
    // finalisation: minerals, zero state, bonds
    engine.set_materials(
        params.minerals.iter().map(|m| m.linear).collect(),
        &mineral_of,
    );
    let rest = engine.motion_mut();
    rest.v.fill([0.0; 2]);
    rest.w.fill(0.0);
    // a lattice touches at gap 0 up to round-off
    let igap = match params.shape {
        SpecimenShape::Lattice { .. } => params.installation_gap.max(1e-9 * params.rmin),
        _ => params.installation_gap,
    };
    let pairs: Vec<(u32, u32)> = engine
        .linear()
        .iter()
        .filter(|c| engine.gap(c.i as usize, c.j as usize) <= igap)
        .map(|c| (c.i, c.j))
        .collect();
    engine.clear_contacts();
    engine.clear_walls();
    engine.set_settings(params.settings);
    let mut counts = ContactCounts::default();
    let mut normals = JointNormalReport::default();
    for (i, j) in pairs {
        let (i, j) = (i as usize, j as usize);
        let (gi, gj) = (grain_of[i], grain_of[j]);
        let same_mineral = mineral_of[i] == mineral_of[j];
        if gi != gj && same_mineral {
            normals.same_mineral_boundaries += 1;
        }
        if gi == gj || (same_mineral && params.joint.between == JointsBetween::Minerals) {
            let b = params.minerals[mineral_of[i] as usize].bond;
            engine.add_bond(i, j, &b);
            counts.parallel_bond += 1;
        } else {
            let gs = grains.as_ref().expect("grain ids imply a grain structure");
            let normal = joint_normal(&engine, gs, i, j, gi as usize, gj as usize, &mut normals);
            let normal = match params.joint.normal {
                JointNormal::CrossedEdge => normal.crossed_edge,
                JointNormal::Sites => normal.sites,
            };
            let jm = joint_material(&engine, params, i, j, mineral_of[i], mineral_of[j]);
            engine.add_joint(i, j, normal, &jm, 0.0);
            counts.smooth_joint += 1;
        }
    }
    engine.reset_clock();
    engine.prepare().map_err(GenesisError::from)?;
    // release (stress-free after bonding, so this only settles round-off), with PFC's
    // damping whatever the test's `damping_velocity`, so that both get the same specimen
    engine.set_settings(Settings {
        damping_velocity: DampingVelocity::HalfStep,
        ..params.settings
    });
    equilibrate(&mut engine, 1e-3, 2_000)?;
    if params.settings.damping_velocity != DampingVelocity::HalfStep {
        // the stable step depends on it
        engine.set_settings(params.settings);
    }
    let rest = engine.motion_mut();
    rest.v.fill([0.0; 2]);
    rest.w.fill(0.0);
    engine.reset_clock();
    engine.prepare().map_err(GenesisError::from)?;
    counts.linear = engine.linear().iter().filter(|c| c.fn_ > 0.0).count();
    let mut report = report(&engine, params, grains.as_ref(), counts, packing);
    report.joint_normals = normals;
    Ok(Specimen {
        engine,
        shape: params.shape,
        minerals: params.minerals.clone(),
        grain_of,
        grains,
        report,
        params: params.clone(),
    })
}

/// A boundary contact's joint normal under both rules of [`JointNormal`].
struct BothNormals {
    sites: [f64; 2],
    crossed_edge: [f64; 2],
}

/// The normals of the boundary contact between particle `i` (grain `gi`) and `j` (grain `gj`)
/// under both rules, recorded in `report`. The contact point lies on the centre line in the
/// middle of the gap (or overlap), `t_c = (r_i + g/2) / d` of the way from `i`
/// (docs/reference, contact models: 2D kinematics).
fn joint_normal(
    e: &Engine,
    gs: &GrainStructure,
    i: usize,
    j: usize,
    gi: usize,
    gj: usize,
    report: &mut JointNormalReport,
) -> BothNormals {
    let (xi, xj) = (e.particles().x[i], e.particles().x[j]);
    let (ri, rj) = (e.particles().r[i], e.particles().r[j]);
    let d = [xj[0] - xi[0], xj[1] - xi[1]];
    let dist = d[0].hypot(d[1]);
    let contact = [d[0] / dist, d[1] / dist];
    let t_c = (ri + 0.5 * (dist - ri - rj)) / dist;
    let sites = gs.boundary_normal(gi, gj);
    let crossed = gs.crossed_edge(gi, gj, xi, xj, t_c).map(|c| c.normal);
    report.add(sites, crossed, contact);
    BothNormals {
        sites,
        crossed_edge: crossed.unwrap_or(sites),
    }
}

/// Smooth-joint material of the boundary contact (i, j) under the chosen stiffness reading.
fn joint_material(
    e: &Engine,
    params: &SpecimenParams,
    i: usize,
    j: usize,
    mi: u16,
    mj: u16,
) -> JointMaterial {
    let a = &params.minerals[mi as usize];
    let b = &params.minerals[mj as usize];
    let (r1, r2) = (e.particles().r[i], e.particles().r[j]);
    let pb_emod = 0.5 * (a.bond.pb_emod + b.bond.pb_emod);
    let pb_kratio = 0.5 * (a.bond.pb_kratio + b.bond.pb_kratio);
    let kbar_n = pb_emod / (r1 + r2);
    let kbar_s = if pb_kratio > 0.0 {
        kbar_n / pb_kratio
    } else {
        0.0
    };
    let js = &params.joint;
    let (kn_ref, ks_ref) = match js.reading {
        StiffnessReading::A => (kbar_n, kbar_s),
        StiffnessReading::B => {
            let (kn, ks, _) = LinearMaterial::stiffness(&a.linear, &b.linear, r1, r2);
            let rmul = 0.5 * (a.bond.pb_rmul + b.bond.pb_rmul);
            let abar = 2.0 * rmul * r1.min(r2);
            (kbar_n + kn / abar, kbar_s + ks / abar)
        }
    };
    JointMaterial {
        sj_kn: js.sj_kn_factor * kn_ref,
        sj_ks: js.sj_ks_factor * ks_ref,
        sj_fric: js.sj_fric,
        sj_da: js.sj_da,
        sj_ten: js.sj_ten,
        sj_coh: js.sj_coh,
        sj_fa: js.sj_fa,
        sj_rmul: js.sj_rmul,
        bonded: true,
        kinematics: js.kinematics,
    }
}

fn report(
    e: &Engine,
    params: &SpecimenParams,
    grains: Option<&GrainStructure>,
    contacts: ContactCounts,
    packing: Option<PackingReport>,
) -> SpecimenReport {
    let p = &e.particles();
    let n = p.len();
    let area = match params.shape {
        SpecimenShape::Rectangle { width, height } | SpecimenShape::Lattice { width, height } => {
            width * height
        }
        SpecimenShape::Disk { diameter } => std::f64::consts::PI * diameter * diameter / 4.0,
    };
    let pa: Vec<f64> = p.r.iter().map(|r| std::f64::consts::PI * r * r).collect();
    let total: f64 = pa.iter().sum();
    let nm = params.minerals.len();
    let mut by_mineral = vec![0.0; nm];
    for i in 0..n {
        by_mineral[p.material[i] as usize] += pa[i];
    }
    let poly = grains.map(|g| g.mineral_area_fractions(nm));
    let mineral_fractions = params
        .minerals
        .iter()
        .enumerate()
        .map(|(k, m)| MineralFraction {
            mineral: m.name.clone(),
            target: m.fraction,
            achieved: poly.as_ref().map(|f| f[k]).unwrap_or(by_mineral[k] / total),
            achieved_particles: by_mineral[k] / total,
        })
        .collect();
    let diam = grains.map(|g| g.equivalent_diameters()).unwrap_or_default();
    SpecimenReport {
        particles: n,
        porosity: 1.0 - total / area,
        coordination_number: 2.0 * (e.bonds().len() + e.joints().len()) as f64 / n.max(1) as f64,
        grains: diam.len(),
        mean_grain_diameter_mm: if diam.is_empty() {
            0.0
        } else {
            1e3 * diam.iter().sum::<f64>() / diam.len() as f64
        },
        mineral_fractions,
        contacts,
        radius_range: (
            p.r.iter().cloned().fold(f64::INFINITY, f64::min),
            p.r.iter().cloned().fold(0.0, f64::max),
        ),
        packing,
        joint_normals: JointNormalReport::default(),
    }
}

/// A regular triangular lattice of equal disks of radius `r` (rows horizontal, spacing 2r,
/// row pitch sqrt(3) r) filling [0, w] x [0, h], with material `mat` as material 0. Touching
/// neighbours are at gap 0 and get bonded by the finalisation.
pub fn lattice(w: f64, h: f64, r: f64, mat: LinearMaterial, settings: Settings) -> Engine {
    let mut e = Engine::new(settings);
    let m = e.add_material(mat);
    let pitch = 3f64.sqrt() * r;
    let rows = ((h - 2.0 * r) / pitch).floor() as usize + 1;
    for row in 0..rows {
        let y = r + row as f64 * pitch;
        let x0 = if row % 2 == 0 { r } else { 2.0 * r };
        let cols = ((w - x0 - r) / (2.0 * r)).floor() as usize + 1;
        for c in 0..cols {
            e.add_particle([x0 + 2.0 * r * c as f64, y], r, m);
        }
    }
    e.sort_spatially();
    // candidate pairs need a skin larger than round-off; contacts at gap ~0 get bonded
    e.set_settings(Settings {
        skin: settings.skin.max(1e-3 * r),
        ..settings
    });
    let _ = e.prepare();
    e
}
