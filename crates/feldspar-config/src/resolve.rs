//! From the file as written to the fully resolved [`Config`]: the material preset, the defaults
//! and the shape-dependent rules. Range checks are in `validate.rs`.

use std::collections::BTreeMap;
use std::path::PathBuf;

use crate::error::{ErrorKind, Fault};
use crate::raw::{Number, RawConfig, RawMineral, RawRadiusBins, RawSmoothJoint};
use crate::types::{
    AdaptiveRamp, BondMaterial, Config, DampingVelocity, GrainsConfig, JointKinematics,
    JointNormal, JointSpec, JointsBetween, LateralStrain, LinearMaterial, LoadingRate,
    MineralConfig, ModulusMethod, NumericsConfig, OutputConfig, Packing, PackingRelaxation,
    RadiusBin, Resolution, Shape, SpecimenConfig, StiffnessReading, TestConfig, TestKind,
    TimestepMethod, MATERIALS,
};

/// One mineral of a preset, in the units of the study's Table 1.
struct Row {
    name: &'static str,
    fraction: f64,
    /// kg/m3
    density: f64,
    /// GPa
    emod: f64,
    kratio: f64,
    fric: f64,
    /// GPa
    pb_emod: f64,
    pb_kratio: f64,
    /// MPa
    pb_ten: f64,
    /// MPa
    pb_coh: f64,
    /// degrees
    pb_fa: f64,
    pb_rmul: f64,
    pb_mcf: f64,
}

/// The Alashan granite minerals (Zhou et al. 2017, Table 1, and the area fractions of the
/// rock). Biotite stands for biotite plus hornblende, as in the study. The calibration model
/// uses one grain size for all minerals, so no per-mineral sizes are set.
const ALASHAN_MINERALS: [Row; 4] = [
    Row {
        name: "quartz",
        fraction: 0.25,
        density: 2600.0,
        emod: 60.0,
        kratio: 1.0,
        fric: 0.8,
        pb_emod: 60.0,
        pb_kratio: 1.0,
        pb_ten: 50.0,
        pb_coh: 90.0,
        pb_fa: 50.0,
        pb_rmul: 1.0,
        pb_mcf: 0.2,
    },
    Row {
        name: "alkali_feldspar",
        fraction: 0.50,
        density: 2650.0,
        emod: 45.0,
        kratio: 2.0,
        fric: 0.8,
        pb_emod: 45.0,
        pb_kratio: 2.0,
        pb_ten: 45.0,
        pb_coh: 113.0,
        pb_fa: 48.0,
        pb_rmul: 1.0,
        pb_mcf: 0.2,
    },
    Row {
        name: "plagioclase",
        fraction: 0.15,
        density: 2650.0,
        emod: 40.0,
        kratio: 2.0,
        fric: 0.8,
        pb_emod: 40.0,
        pb_kratio: 2.0,
        pb_ten: 45.0,
        pb_coh: 113.0,
        pb_fa: 48.0,
        pb_rmul: 1.0,
        pb_mcf: 0.2,
    },
    Row {
        name: "biotite",
        fraction: 0.10,
        density: 2850.0,
        emod: 23.0,
        kratio: 3.0,
        fric: 0.8,
        pb_emod: 23.0,
        pb_kratio: 3.0,
        pb_ten: 40.0,
        pb_coh: 125.0,
        pb_fa: 45.0,
        pb_rmul: 1.0,
        pb_mcf: 0.2,
    },
];

/// A mineral with every property optional, in SI units.
#[derive(Debug, Default, Clone, Copy)]
struct PartialMineral {
    fraction: Option<f64>,
    density: Option<f64>,
    emod: Option<f64>,
    kratio: Option<f64>,
    fric: Option<f64>,
    pb_emod: Option<f64>,
    pb_kratio: Option<f64>,
    pb_ten: Option<f64>,
    pb_coh: Option<f64>,
    pb_fa: Option<f64>,
    pb_rmul: Option<f64>,
    pb_mcf: Option<f64>,
    min_diameter: Option<f64>,
    max_diameter: Option<f64>,
}

impl PartialMineral {
    fn from_row(r: &Row) -> Self {
        PartialMineral {
            fraction: Some(r.fraction),
            density: Some(r.density),
            emod: Some(r.emod * 1e9),
            kratio: Some(r.kratio),
            fric: Some(r.fric),
            pb_emod: Some(r.pb_emod * 1e9),
            pb_kratio: Some(r.pb_kratio),
            pb_ten: Some(r.pb_ten * 1e6),
            pb_coh: Some(r.pb_coh * 1e6),
            pb_fa: Some(r.pb_fa),
            pb_rmul: Some(r.pb_rmul),
            pb_mcf: Some(r.pb_mcf),
            min_diameter: None,
            max_diameter: None,
        }
    }

    /// The file's values over the preset's.
    fn overlay(self, raw: &RawMineral) -> Self {
        PartialMineral {
            fraction: raw.fraction.map(|q| q.0).or(self.fraction),
            density: raw.density.map(|q| q.0).or(self.density),
            emod: raw.emod.map(|q| q.0).or(self.emod),
            kratio: raw.kratio.map(|q| q.0).or(self.kratio),
            fric: raw.fric.map(|q| q.0).or(self.fric),
            pb_emod: raw.pb_emod.map(|q| q.0).or(self.pb_emod),
            pb_kratio: raw.pb_kratio.map(|q| q.0).or(self.pb_kratio),
            pb_ten: raw.pb_ten.map(|q| q.0).or(self.pb_ten),
            pb_coh: raw.pb_coh.map(|q| q.0).or(self.pb_coh),
            pb_fa: raw.pb_fa.map(|q| q.0).or(self.pb_fa),
            pb_rmul: raw.pb_rmul.map(|q| q.0).or(self.pb_rmul),
            pb_mcf: raw.pb_mcf.map(|q| q.0).or(self.pb_mcf),
            min_diameter: raw.min_diameter.map(|q| q.0).or(self.min_diameter),
            max_diameter: raw.max_diameter.map(|q| q.0).or(self.max_diameter),
        }
    }

    fn finish(self, name: &str, why: &str) -> Result<MineralConfig, Fault> {
        let need = |v: Option<f64>, field: &str| {
            v.ok_or_else(|| {
                Fault::new(
                    ErrorKind::Missing,
                    format!("minerals.{name}.{field}"),
                    format!("missing value; {why}, so [minerals.{name}] needs {field}"),
                )
            })
        };
        // in the job file's order, so that the first missing key is reported
        let fraction = need(self.fraction, "fraction")?;
        let density = need(self.density, "density")?;
        let linear = LinearMaterial {
            emod: need(self.emod, "emod")?,
            kratio: need(self.kratio, "kratio")?,
            fric: need(self.fric, "fric")?,
            density,
        };
        let bond = BondMaterial {
            pb_emod: need(self.pb_emod, "pb_emod")?,
            pb_kratio: need(self.pb_kratio, "pb_kratio")?,
            pb_ten: need(self.pb_ten, "pb_ten")?,
            pb_coh: need(self.pb_coh, "pb_coh")?,
            pb_fa: need(self.pb_fa, "pb_fa")?,
            pb_rmul: need(self.pb_rmul, "pb_rmul")?,
            pb_mcf: need(self.pb_mcf, "pb_mcf")?,
        };
        Ok(MineralConfig {
            fraction,
            linear,
            bond,
            min_diameter: self.min_diameter,
            max_diameter: self.max_diameter,
        })
    }
}

/// The Alashan smooth joint (Table 1): factors 0.5 / 0.8, 10 MPa, 60 MPa, 40 deg, 0.8; the study
/// gives no dilation angle or radius multiplier, so PFC's defaults 0 and 1 are used.
fn alashan_smooth_joint() -> JointSpec {
    JointSpec {
        sj_kn_factor: 0.5,
        sj_ks_factor: 0.8,
        // reading A (since 2026-12-18; B before): at the study's resolution (R_min 0.1 mm,
        // 7 % of the contacts on boundaries) A comes closer to the study's model in E, UCS and
        // the intragrain share of the cracks than B (docs/fidelity.md, "Which stiffness
        // reading"), and
        // docs/reference/grain-structure-and-genesis.md calls it the most plausible. B keeps E
        // continuous at unit
        // factors (feldspar-lab/tests/stiffness_reading.rs) and matched the study's E only at
        // the quick resolution, where 27 % of the contacts lie on boundaries
        reading: StiffnessReading::A,
        sj_ten: 10e6,
        sj_coh: 60e6,
        sj_fa: 40.0,
        sj_fric: 0.8,
        sj_da: 0.0,
        sj_rmul: 1.0,
        kinematics: JointKinematics::ContactPoint,
        normal: JointNormal::CrossedEdge,
        between: JointsBetween::Grains,
    }
}

/// PFC's property defaults of the smooth-joint model (all 0, `sj_rmul` 1); used only where no
/// grain boundaries exist, so nothing reads them.
fn pfc_default_smooth_joint() -> JointSpec {
    JointSpec {
        sj_kn_factor: 0.0,
        sj_ks_factor: 0.0,
        reading: StiffnessReading::A,
        sj_ten: 0.0,
        sj_coh: 0.0,
        sj_fa: 0.0,
        sj_fric: 0.0,
        sj_da: 0.0,
        sj_rmul: 1.0,
        kinematics: JointKinematics::ContactPoint,
        normal: JointNormal::CrossedEdge,
        between: JointsBetween::Grains,
    }
}

fn smooth_joint(
    raw: Option<RawSmoothJoint>,
    preset: Option<JointSpec>,
    grains_enabled: bool,
) -> Result<JointSpec, Fault> {
    let base = match preset {
        Some(p) => p,
        None => {
            if grains_enabled {
                let raw = raw.clone().unwrap_or_default();
                let fields = [
                    ("sj_kn_factor", raw.sj_kn_factor.is_some()),
                    ("sj_ks_factor", raw.sj_ks_factor.is_some()),
                    ("sj_ten", raw.sj_ten.is_some()),
                    ("sj_coh", raw.sj_coh.is_some()),
                    ("sj_fa", raw.sj_fa.is_some()),
                    ("sj_fric", raw.sj_fric.is_some()),
                    ("sj_da", raw.sj_da.is_some()),
                    ("sj_rmul", raw.sj_rmul.is_some()),
                ];
                if let Some((field, _)) = fields.iter().find(|(_, given)| !given) {
                    return Err(Fault::new(
                        ErrorKind::Missing,
                        format!("smooth_joint.{field}"),
                        format!(
                            "missing value; with material = \"none\" and grains enabled, \
                             [smooth_joint] needs {field} (or set grains.enabled = false)"
                        ),
                    )
                    .near("material"));
                }
            }
            pfc_default_smooth_joint()
        }
    };
    let Some(raw) = raw else {
        return Ok(base);
    };
    Ok(JointSpec {
        sj_kn_factor: raw.sj_kn_factor.map_or(base.sj_kn_factor, |q| q.0),
        sj_ks_factor: raw.sj_ks_factor.map_or(base.sj_ks_factor, |q| q.0),
        reading: raw.stiffness_reading.unwrap_or(base.reading),
        sj_ten: raw.sj_ten.map_or(base.sj_ten, |q| q.0),
        sj_coh: raw.sj_coh.map_or(base.sj_coh, |q| q.0),
        sj_fa: raw.sj_fa.map_or(base.sj_fa, |q| q.0),
        sj_fric: raw.sj_fric.map_or(base.sj_fric, |q| q.0),
        sj_da: raw.sj_da.map_or(base.sj_da, |q| q.0),
        sj_rmul: raw.sj_rmul.map_or(base.sj_rmul, |q| q.0),
        kinematics: raw.kinematics.unwrap_or(base.kinematics),
        normal: raw.normal.unwrap_or(base.normal),
        between: raw.between.unwrap_or(base.between),
    })
}

/// `specimen.radius_bins`: every bin needs all three keys; absent means none (uniform radii).
fn radius_bins(raw: Option<RawRadiusBins>) -> Result<Vec<RadiusBin>, Fault> {
    let Some(RawRadiusBins(bins)) = raw else {
        return Ok(Vec::new());
    };
    bins.iter()
        .enumerate()
        .map(|(k, b)| {
            let need = |v: Option<Number>, field: &str| {
                v.map(|q| q.0).ok_or_else(|| {
                    Fault::new(
                        ErrorKind::Missing,
                        format!("specimen.radius_bins[{k}].{field}"),
                        "missing value; each radius bin needs lo, hi and volume_fraction, \
                         e.g. { lo = 1.0, hi = 1.2, volume_fraction = 0.6 }",
                    )
                })
            };
            Ok(RadiusBin {
                lo: need(b.lo, "lo")?,
                hi: need(b.hi, "hi")?,
                volume_fraction: need(b.volume_fraction, "volume_fraction")?,
            })
        })
        .collect()
}

/// Resolves the file as written into a complete configuration (not yet range-checked).
pub(crate) fn resolve(raw: RawConfig) -> Result<Config, Fault> {
    let seed = match raw.seed {
        None => 1,
        Some(s) => u64::try_from(s.0).map_err(|_| {
            Fault::new(
                ErrorKind::OutOfRange,
                "seed",
                format!("{} is out of range: the seed must be >= 0", s.0),
            )
        })?,
    };

    let material = raw
        .material
        .clone()
        .unwrap_or_else(|| "alashan-granite".to_string());
    let is_alashan = match material.as_str() {
        "alashan-granite" => true,
        "none" => false,
        other => {
            let mut allowed: Vec<String> = MATERIALS.iter().map(|m| format!("\"{m}\"")).collect();
            allowed.push("\"none\"".into());
            return Err(Fault::new(
                ErrorKind::InvalidValue,
                "material",
                format!(
                    "unknown material {other:?}; use {}",
                    crate::units::or_list(allowed.iter().map(String::as_str))
                ),
            ));
        }
    };

    // [test] first: the default shape depends on the test.
    let t = raw.test;
    let kind = t.kind.unwrap_or(TestKind::Ucs);

    // [specimen]
    let s = raw.specimen;
    let shape = s.shape.unwrap_or(if kind == TestKind::Bts {
        Shape::Disk
    } else {
        Shape::Rectangle
    });
    let resolution = s.resolution.unwrap_or(Resolution::Quick);
    let packing = match s.packing {
        None | Some(Packing::GrainScaling) => Packing::GrainScaling,
        Some(Packing::BoundaryContraction) => {
            return Err(Fault::new(
                ErrorKind::OutOfRange,
                "specimen.packing",
                "\"boundary_contraction\" (servo-controlled walls, pk_procCode = 0) is not \
                 implemented; the allowed value is \"grain_scaling\""
                    .to_string(),
            ))
        }
    };
    let specimen = SpecimenConfig {
        shape,
        resolution,
        rmin: s.rmin.map_or(resolution.rmin(), |q| q.0),
        rmax_ratio: if shape == Shape::Lattice {
            1.0
        } else {
            s.rmax_ratio.map_or(1.55, |q| q.0)
        },
        radius_bins: radius_bins(s.radius_bins)?,
        width: s.width.map_or(0.04, |q| q.0),
        height: s.height.map_or(0.08, |q| q.0),
        diameter: s.diameter.map_or(0.04, |q| q.0),
        installation_stress: s.installation_stress.map_or(0.1e6, |q| q.0),
        packing,
        packing_relaxation: s.packing_relaxation.unwrap_or(PackingRelaxation::Fire),
        cloud_porosity: s.cloud_porosity.map_or(0.08, |q| q.0),
        installation_gap: s.installation_gap.map_or(0.0, |q| q.0),
        eliminate_floaters: s.eliminate_floaters.unwrap_or(true),
        load: s.load.map(PathBuf::from),
    };

    // [grains]
    let g = raw.grains;
    let (min_diameter, max_diameter) = match g.preset {
        Some(p) => p.diameters(),
        None => (
            g.min_diameter.map_or(3e-3, |q| q.0),
            g.max_diameter.map_or(5e-3, |q| q.0),
        ),
    };
    let grains = GrainsConfig {
        enabled: g.enabled.unwrap_or(shape != Shape::Lattice),
        preset: g.preset,
        min_diameter,
        max_diameter,
    };

    // [minerals.*]: the preset's minerals, each key of the file over them.
    let mut partial: BTreeMap<&'static str, PartialMineral> = BTreeMap::new();
    if is_alashan {
        for row in &ALASHAN_MINERALS {
            partial.insert(row.name, PartialMineral::from_row(row));
        }
    }
    for (name, m) in raw.minerals.into_list() {
        let base = partial.get(name).copied().unwrap_or_default();
        partial.insert(name, base.overlay(&m));
    }
    if partial.is_empty() {
        return Err(Fault::new(
            ErrorKind::Missing,
            "minerals",
            format!(
                "no minerals; material = \"none\" gives no preset, so at least one \
                 [minerals.<name>] table is needed (names: {})",
                crate::units::or_list(crate::MINERAL_NAMES.iter().copied())
            ),
        )
        .near("material"));
    }
    let mut minerals = BTreeMap::new();
    for (name, m) in partial {
        let why = if is_alashan {
            format!("the preset \"{material}\" has no {name}")
        } else {
            "material = \"none\" gives no preset".to_string()
        };
        minerals.insert(name.to_string(), m.finish(name, &why)?);
    }

    // [smooth_joint]
    let smooth_joint = smooth_joint(
        raw.smooth_joint,
        is_alashan.then(alashan_smooth_joint),
        grains.enabled,
    )?;

    // [test]
    let tensile = matches!(kind, TestKind::Bts | TestKind::Tension);
    let loading_rate = match (t.loading_rate, t.strain_rate) {
        (Some(_), Some(_)) => {
            return Err(Fault::new(
                ErrorKind::Conflict,
                "test.strain_rate",
                "give either test.loading_rate (platen velocity) or test.strain_rate, not both",
            ))
        }
        (Some(v), None) => LoadingRate::PlatenVelocity(v.0),
        (None, Some(r)) => LoadingRate::StrainRate(r.0),
        // defaults from the loading-rate convergence study (docs/loading-rate.md): UCS results
        // at 0.02 m/s
        // with the adaptive schedule are within 1.1 % of a constant 0.005 m/s; the Brazilian
        // test needs 0.01 m/s at a constant rate (0.9 % from 0.005 m/s)
        (None, None) => {
            // direct tension: as the Brazilian test, whose strength it measures directly
            LoadingRate::PlatenVelocity(if tensile { 0.01 } else { 0.02 })
        }
    };
    let largest_emod = minerals
        .values()
        .map(|m| m.linear.emod)
        .fold(f64::NEG_INFINITY, f64::max);
    let test = TestConfig {
        kind,
        loading_rate,
        seating_stress: t.seating_stress.map_or(0.1e6, |q| q.0),
        stop_fraction: t.stop_fraction.map_or(0.8, |q| q.0),
        max_strain: t.max_strain.map_or(0.02, |q| q.0),
        platen_emod: t.platen_emod.map_or(largest_emod, |q| q.0),
        platen_fric: t.platen_fric.map_or(0.0, |q| q.0),
        modulus_method: t.modulus_method.unwrap_or(ModulusMethod::Secant50),
        lateral_strain: t.lateral_strain.unwrap_or(LateralStrain::Circles),
        confining_stress: t.confining_stress.map_or(0.0, |q| q.0),
        grip_length: t.grip_length.map_or(0.1 * specimen.height, |q| q.0),
        crack_initiation: t.crack_initiation.unwrap_or_default(),
        // both tests: within 1.3 % of a 4x slower constant rate in the convergence study, in
        // 23 % (UCS) and 70 % (Brazilian) of the steps of the set rate held constant
        adaptive_rate: t.adaptive_rate.unwrap_or(true),
        adaptive_fast_factor: t.adaptive_fast_factor.map_or(4.0, |q| q.0),
        record_every: match t.record_every {
            None => 200,
            Some(q) if q.0 >= 1.0 && q.0.fract() == 0.0 && q.0 <= 1e12 => q.0 as u64,
            Some(q) => {
                return Err(Fault::new(
                    ErrorKind::OutOfRange,
                    "test.record_every",
                    format!(
                        "{} is out of range: must be a whole number of steps, 1 to 1e12",
                        q.0
                    ),
                ))
            }
        },
        adaptive_ramp: match (t.adaptive_ramp_strain, t.adaptive_ramp_steps) {
            (Some(_), Some(_)) => {
                return Err(Fault::new(
                    ErrorKind::Conflict,
                    "test.adaptive_ramp_steps",
                    "give either test.adaptive_ramp_strain (the ramp as axial strain) or \
                     test.adaptive_ramp_steps, not both",
                ))
            }
            // UCS: the ramp ends before E and nu are read at half the peak
            // (docs/loading-rate.md); BTS: the quick disk's 5,000 steps at the eigenvalue step
            (None, None) if tensile => AdaptiveRamp::Strain(2e-4),
            (None, None) => AdaptiveRamp::Strain(4e-4),
            (Some(q), None) if q.0.is_finite() && (0.0..=1.0).contains(&q.0) => {
                AdaptiveRamp::Strain(q.0)
            }
            (Some(q), None) => {
                return Err(Fault::new(
                    ErrorKind::OutOfRange,
                    "test.adaptive_ramp_strain",
                    format!("{} is out of range: must be an axial strain, 0 to 1", q.0),
                ))
            }
            (None, Some(q)) if q.0 >= 0.0 && q.0.fract() == 0.0 && q.0 <= 1e12 => {
                AdaptiveRamp::Steps(q.0 as u64)
            }
            (None, Some(q)) => {
                return Err(Fault::new(
                    ErrorKind::OutOfRange,
                    "test.adaptive_ramp_steps",
                    format!(
                        "{} is out of range: must be a whole number of steps, 0 to 1e12",
                        q.0
                    ),
                ))
            }
        },
    };

    let n = raw.numerics;
    let numerics = NumericsConfig {
        damping: n.damping.map_or(0.7, |q| q.0),
        damping_velocity: n.damping_velocity.unwrap_or(DampingVelocity::HalfStep),
        timestep_safety: n.timestep_safety.map_or(0.8, |q| q.0),
        timestep_method: n.timestep_method.unwrap_or(TimestepMethod::Eigenvalue),
        rotational_inertia_scale: n.rotational_inertia_scale.map_or(1.0, |q| q.0),
        skin: n.skin.map_or(0.5, |q| q.0),
        active_skin: n.active_skin.map_or(0.05, |q| q.0),
        energy: n.energy.unwrap_or(true),
        max_overlap_ratio: n.max_overlap_ratio.map_or(0.5, |q| q.0),
    };

    let o = raw.output;
    let output = OutputConfig {
        png: o.png.unwrap_or(true),
        vtk: o.vtk.unwrap_or(true),
        checkpoint_interval: o.checkpoint_interval.map_or(300.0, |q| q.0),
    };

    Ok(Config {
        seed,
        material,
        specimen,
        grains,
        minerals,
        smooth_joint,
        test,
        numerics,
        output,
    })
}

impl Config {
    /// Sets the keys that only another test kind reads to 0, after they were checked: a
    /// biaxial test's `test.confining_stress` and a direct tension test's `test.grip_length`.
    /// The resolved job then says what its test uses, and two jobs that differ only in such a
    /// key resolve to the same job: a study whose grid varies the confining stress runs its
    /// UCS test once, not once per value (docs/studies.md).
    pub(crate) fn clear_other_tests_keys(&mut self) {
        if self.test.kind != TestKind::Biaxial {
            self.test.confining_stress = 0.0;
        }
        if self.test.kind != TestKind::Tension {
            self.test.grip_length = 0.0;
        }
    }
}
