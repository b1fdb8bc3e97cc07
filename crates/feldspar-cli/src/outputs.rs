//! The files of a finished test and of a specimen, all written atomically.

use std::path::Path;

use feldspar_config::Config;
use feldspar_lab::{Crack, CrackCounts, CrackLocation, CrackMode, LabTest, ModulusMethod};
use feldspar_report::csv::{Cell, CsvTable};
use feldspar_report::plots::{self, colours, Crack2, MineralMap, PlotAxes, Rose, Series};
use feldspar_report::vtk::{write_particles_vtu, write_segments_vtp, Field};
use feldspar_specimen::Specimen;
use serde::{Deserialize, Serialize};

use crate::error::CliError;

/// The file whose presence marks a finished run; written last.
pub const SUMMARY_FILE: &str = "summary.json";

/// `summary.json`: the results of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The test kind's name ([`feldspar_lab::TestKind::name`]): "ucs", "bts", "biaxial",
    /// "tension" or "none" (specimen only).
    pub test: String,
    /// Peak axial stress, MPa (UCS; sigma_1 of a biaxial test), the Brazilian strength
    /// 2F/(pi D t) (BTS), or the direct tensile strength F/(W t).
    pub peak_stress_mpa: Option<f64>,
    /// Axial strain at the peak (platen displacement over the loaded length).
    pub strain_at_peak: Option<f64>,
    /// Young's modulus, GPa (UCS, biaxial: deviatoric stress over axial strain; direct tension).
    pub youngs_modulus_gpa: Option<f64>,
    /// Poisson's ratio (UCS, biaxial).
    pub poisson_ratio: Option<f64>,
    /// Tensile strength, MPa: Brazilian, or direct tension.
    pub tensile_strength_mpa: Option<f64>,
    /// Peak platen force per unit thickness, N/m (BTS only).
    pub peak_force_n_per_m: Option<f64>,
    /// Cracks by type.
    pub cracks: CrackCounts,
    /// Particles in the specimen.
    pub particles: usize,
    /// Contacts at the end (bonds, joints, linear and wall candidates).
    pub contacts: usize,
    /// Steps of the test.
    pub steps: u64,
    /// Wall-clock seconds of the whole job (specimen and test, over all resumes).
    pub wall_seconds: f64,
    /// The seed.
    pub seed: u64,
    /// Threads of the last (or only) session of the run.
    pub threads: usize,
    /// Version of feldspar that finished the run.
    pub version: String,
    /// Why the test stopped.
    pub stop_reason: String,
    /// Speed of each platen, m/s.
    pub platen_velocity: f64,
    /// Resolution preset ("quick" or "paper"; `rmin_mm` is the value used).
    pub resolution: String,
    /// Minimum particle radius, mm.
    pub rmin_mm: f64,
    /// Specimen shape ("rectangle", "disk", "lattice").
    pub shape: String,
    /// Where the adaptive schedule changed speed; absent at a constant rate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub schedule: Option<ScheduleSummary>,
    /// UCS: Young's modulus read by each method of `test.modulus_method`, GPa, whichever the
    /// run used for `youngs_modulus_gpa` (how E is read is one of the sensitivities of
    /// docs/fidelity.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub moduli_gpa: Option<ModuliSummary>,
    /// Biaxial: the confining stress sigma_3 held by the side walls, its mean over the
    /// loading, MPa.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub confining_stress_mpa: Option<f64>,
    /// Biaxial: the largest relative error |sigma_3 - P_c| / P_c of either side wall during the
    /// loading.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub confining_stress_max_error: Option<f64>,
    /// Crack-initiation stress CI (sigma_1), MPa: UCS and biaxial (docs/lab-tests.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crack_initiation_stress_mpa: Option<f64>,
    /// Crack-damage stress CD (sigma_1 at the reversal of the volumetric strain), MPa: UCS and
    /// biaxial; absent when the volumetric strain did not reverse before the peak.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crack_damage_stress_mpa: Option<f64>,
}

/// Young's modulus by each reading of the pre-peak curve ([`Summary::moduli_gpa`]), GPa.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModuliSummary {
    /// Secant from the origin to 50 % of the peak.
    pub secant50: Option<f64>,
    /// Least-squares slope over 40-60 % of the peak.
    pub tangent50: Option<f64>,
    /// Least-squares slope over 10-50 % of the peak (the linear part of the curve).
    pub linear_fit: Option<f64>,
}

/// Where the adaptive schedule changed speed ([`Summary::schedule`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ScheduleSummary {
    /// Step of the first crack, where the platens began to slow down.
    pub slowdown_step: u64,
    /// Axial stress there, MPa.
    pub slowdown_stress_mpa: f64,
    /// Step where the platens reached the loading rate (null: the test ended in the ramp).
    pub loading_rate_step: Option<u64>,
    /// Axial stress there, MPa.
    pub loading_rate_stress_mpa: Option<f64>,
    /// UCS: the axial stress where E and nu were read, MPa.
    pub moduli_read_stress_mpa: Option<f64>,
    /// UCS: the platen speed over the loading rate where E and nu were read (1: at the rate;
    /// above 1 they carry the fast phase's rate effect).
    pub moduli_read_speed: Option<f64>,
}

/// The conventional colour of a mineral (names as in the configuration, `alkali_feldspar`).
pub fn mineral_colour(name: &str) -> [u8; 3] {
    let spaced = name.replace('_', " ");
    colours::MINERALS
        .iter()
        .find(|(n, _)| *n == spaced)
        .map(|(_, c)| *c)
        .unwrap_or([150, 150, 150])
}

/// One empty rose diagram per crack type ([`colours::CRACK_TYPES`], in [`crack_type`]'s
/// order), with 10-degree bins, for the cracks' inclinations.
pub fn crack_roses() -> Vec<Rose> {
    colours::CRACK_TYPES
        .iter()
        .map(|(name, colour)| Rose {
            title: name.to_string(),
            angles_deg: Vec::new(),
            bin_deg: 10.0,
            colour: *colour,
        })
        .collect()
}

/// Index of a crack's type in [`colours::CRACK_TYPES`] order (intragrain tensile, intragrain
/// shear, intergrain tensile, intergrain shear).
pub fn crack_type(c: &Crack) -> usize {
    match (c.location, c.mode) {
        (CrackLocation::Intragrain, CrackMode::Tensile) => 0,
        (CrackLocation::Intragrain, CrackMode::Shear) => 1,
        (CrackLocation::Intergrain, CrackMode::Tensile) => 2,
        (CrackLocation::Intergrain, CrackMode::Shear) => 3,
    }
}

/// The crack's trace as a segment: its size long, through its position, at its inclination.
fn crack_segment(c: &Crack) -> [[f64; 2]; 2] {
    let a = c.inclination_deg.to_radians();
    let h = 0.5 * c.size;
    let (dx, dy) = (h * a.cos(), h * a.sin());
    [
        [c.position[0] - dx, c.position[1] - dy],
        [c.position[0] + dx, c.position[1] + dy],
    ]
}

/// Writes the particles of `e` as a `.vtu` with fields mineral, grain (-1: none), velocity,
/// and the particle stresses in MPa, compression positive: `mean_stress_mpa`
/// (-(sxx + syy)/2), `axial_stress_mpa` (-syy), `lateral_stress_mpa` (-sxx),
/// `max_shear_stress_mpa` (the in-plane maximum shear), and `contact_force_per_diameter_mpa`
/// (|sum of contact force magnitudes| / 2R).
pub fn write_particles(path: &Path, specimen: &Specimen) -> Result<(), CliError> {
    let e = &specimen.engine;
    let p = &e.particles();
    let n = p.len();
    let x: Vec<f64> = p.x.iter().map(|v| v[0]).collect();
    let y: Vec<f64> = p.x.iter().map(|v| v[1]).collect();
    let mineral: Vec<i64> = p.material.iter().map(|&m| i64::from(m)).collect();
    let grain: Vec<i64> = (0..n)
        .map(|i| match specimen.grain_of.get(i) {
            Some(&g) if g != u32::MAX => i64::from(g),
            _ => -1,
        })
        .collect();
    let stress = e.particle_stresses();
    let mean: Vec<f64> = stress.iter().map(|s| -0.5 * (s[0] + s[1]) / 1e6).collect();
    let axial: Vec<f64> = stress.iter().map(|s| -s[1] / 1e6).collect();
    let lateral: Vec<f64> = stress.iter().map(|s| -s[0] / 1e6).collect();
    let shear: Vec<f64> = stress
        .iter()
        .map(|s| ((0.5 * (s[0] - s[1])).powi(2) + s[2] * s[2]).sqrt() / 1e6)
        .collect();
    let fsum = e.contact_force_sums();
    let fpd: Vec<f64> = fsum
        .iter()
        .zip(&p.r)
        .map(|(f, r)| f / (2.0 * r) / 1e6)
        .collect();
    write_particles_vtu(
        path,
        &x,
        &y,
        &p.r,
        &[
            Field::int("mineral", &mineral),
            Field::int("grain", &grain),
            Field::vector("velocity", &p.v),
            Field::scalar("mean_stress_mpa", &mean),
            Field::scalar("axial_stress_mpa", &axial),
            Field::scalar("lateral_stress_mpa", &lateral),
            Field::scalar("max_shear_stress_mpa", &shear),
            Field::scalar("contact_force_per_diameter_mpa", &fpd),
        ],
    )?;
    Ok(())
}

/// A mineral map of the specimen in its current state, with its grain boundaries and `cracks`.
fn specimen_map(specimen: &Specimen, cracks: &[Crack]) -> MineralMap {
    let p = &specimen.engine.particles();
    let mut b = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for (x, r) in p.x.iter().zip(&p.r) {
        b[0] = b[0].min(x[0] - r);
        b[1] = b[1].min(x[1] - r);
        b[2] = b[2].max(x[0] + r);
        b[3] = b[3].max(x[1] + r);
    }
    let pad = 0.01 * (b[2] - b[0]).max(b[3] - b[1]);
    let bounds = [b[0] - pad, b[1] - pad, b[2] + pad, b[3] + pad];
    let mcol: Vec<[u8; 3]> = specimen
        .minerals
        .iter()
        .map(|m| mineral_colour(&m.name))
        .collect();
    let particles =
        p.x.iter()
            .zip(&p.r)
            .zip(&p.material)
            .map(|((x, r), m)| (*x, *r, mcol.get(*m as usize).copied().unwrap_or([150; 3])))
            .collect();
    let boundaries = specimen
        .grains
        .as_ref()
        .map(|g| {
            g.boundary_edges()
                .into_iter()
                .map(|(_, _, a, b)| [a, b])
                .collect()
        })
        .unwrap_or_default();
    let mut legend: Vec<(String, [u8; 3])> = specimen
        .report
        .mineral_fractions
        .iter()
        .map(|f| {
            (
                format!(
                    "{} {:.0} %",
                    f.mineral.replace('_', " "),
                    100.0 * f.achieved
                ),
                mineral_colour(&f.mineral),
            )
        })
        .collect();
    let crack_traces = cracks
        .iter()
        .map(|c| Crack2 {
            centre: c.position,
            half_length: 0.5 * c.size,
            angle_rad: c.inclination_deg.to_radians(),
            colour: colours::CRACK_TYPES[crack_type(c)].1,
        })
        .collect();
    if !cracks.is_empty() {
        let counts = CrackCounts::of(cracks);
        let n = [
            counts.intragrain_tensile,
            counts.intragrain_shear,
            counts.intergrain_tensile,
            counts.intergrain_shear,
        ];
        for (k, (name, colour)) in colours::CRACK_TYPES.iter().enumerate() {
            legend.push((format!("{name} ({})", n[k]), *colour));
        }
    }
    MineralMap {
        bounds,
        particles,
        boundaries,
        cracks: crack_traces,
        legend,
    }
}

/// What a test's output files need besides the test itself.
pub struct RunInfo<'a> {
    /// The configuration as run.
    pub config: &'a Config,
    /// Wall-clock seconds of the job.
    pub wall_seconds: f64,
    /// Threads of this session.
    pub threads: usize,
}

/// The summary of a finished test.
pub fn summary(lab: &LabTest, info: &RunInfo) -> Summary {
    let r = lab.result();
    let c = info.config;
    let mpa = |x: Option<f64>| x.map(|x| x / 1e6);
    Summary {
        test: r.kind.name().to_string(),
        peak_stress_mpa: Some(r.peak_stress / 1e6),
        strain_at_peak: Some(r.strain_at_peak),
        youngs_modulus_gpa: r.youngs_modulus.map(|e| e / 1e9),
        poisson_ratio: r.poisson_ratio,
        tensile_strength_mpa: mpa(r.tensile_strength),
        peak_force_n_per_m: r.peak_force,
        cracks: CrackCounts::of(&lab.cracks),
        particles: lab.specimen.engine.particles().len(),
        contacts: lab.specimen.engine.contact_count(),
        steps: r.steps,
        wall_seconds: info.wall_seconds,
        seed: c.seed,
        threads: info.threads,
        version: env!("CARGO_PKG_VERSION").to_string(),
        stop_reason: r.stop_reason.clone(),
        platen_velocity: c.platen_velocity(),
        resolution: c.specimen.resolution.name(),
        rmin_mm: c.specimen.rmin * 1e3,
        shape: c.specimen.shape.name(),
        schedule: r.schedule.map(|s| ScheduleSummary {
            slowdown_step: s.slowdown_step,
            slowdown_stress_mpa: s.slowdown_stress / 1e6,
            loading_rate_step: s.rate_reached.map(|(step, _)| step),
            loading_rate_stress_mpa: s.rate_reached.map(|(_, stress)| stress / 1e6),
            moduli_read_stress_mpa: r.modulus_read.map(|(_, stress)| stress / 1e6),
            moduli_read_speed: r.modulus_read_speed,
        }),
        moduli_gpa: r.kind.has_modulus().then(|| {
            let read = |m: ModulusMethod| lab.youngs_modulus_by(m).map(|e| e / 1e9);
            ModuliSummary {
                secant50: read(ModulusMethod::Secant50),
                tangent50: read(ModulusMethod::Tangent50),
                linear_fit: read(ModulusMethod::LinearFit),
            }
        }),
        confining_stress_mpa: mpa(r.confining_stress),
        confining_stress_max_error: r.confining_stress_max_error,
        crack_initiation_stress_mpa: mpa(r.crack_initiation_stress),
        crack_damage_stress_mpa: mpa(r.crack_damage_stress),
    }
}

/// Writes `summary.json` (pretty JSON).
pub fn write_summary(dir: &Path, s: &Summary) -> Result<(), CliError> {
    let mut text = serde_json::to_string_pretty(s).expect("a summary always serialises");
    text.push('\n');
    feldspar_report::atomic::write_atomic(&dir.join(SUMMARY_FILE), text.as_bytes())?;
    Ok(())
}

/// Writes `config.toml`: the configuration as run.
pub fn write_config(dir: &Path, config: &Config) -> Result<(), CliError> {
    feldspar_report::atomic::write_atomic(
        &dir.join("config.toml"),
        config.to_toml_string().as_bytes(),
    )?;
    Ok(())
}

/// Writes `specimen.json`: the specimen report with the shape, seed and radius range in mm.
pub fn write_specimen_json(
    path: &Path,
    specimen: &Specimen,
    config: &Config,
) -> Result<(), CliError> {
    let mut v = serde_json::to_value(&specimen.report).expect("a report always serialises");
    if let serde_json::Value::Object(m) = &mut v {
        let (r0, r1) = specimen.report.radius_range;
        m.insert("shape".into(), config.specimen.shape.name().into());
        m.insert("seed".into(), config.seed.into());
        m.insert("rmin_mm".into(), (config.specimen.rmin * 1e3).into());
        m.insert("rmax_ratio".into(), config.specimen.rmax_ratio.into());
        // empty: radii uniform in [rmin, rmin * rmax_ratio]
        m.insert(
            "radius_bins".into(),
            serde_json::to_value(&config.specimen.radius_bins).expect("bins serialise"),
        );
        m.insert(
            "radius_range_mm".into(),
            serde_json::json!([r0 * 1e3, r1 * 1e3]),
        );
        m.insert("area_m2".into(), specimen.area().into());
        m.insert("version".into(), env!("CARGO_PKG_VERSION").into());
    }
    let mut text = serde_json::to_string_pretty(&v).expect("JSON values serialise");
    text.push('\n');
    feldspar_report::atomic::write_atomic(path, text.as_bytes())?;
    Ok(())
}

/// Writes every result file of a finished test except `summary.json` (see [`write_summary`]):
/// `config.toml`, `curve.csv`, `cracks.csv`, the PNG figures (if `output.png`) and the VTK
/// files (if `output.vtk`; `particles_start.vtu` is written when the test starts).
pub fn write_test_files(dir: &Path, lab: &LabTest, info: &RunInfo) -> Result<(), CliError> {
    let config = info.config;
    write_config(dir, config)?;

    let mut curve = CsvTable::new([
        "time",
        "step",
        "axial_strain",
        "lateral_strain",
        "axial_stress_mpa",
        "cracks",
        "boundary_work",
        "strain_energy",
        "kinetic_energy",
        "friction",
        "damping",
        "bond_break",
        "local_axial_strain",
        "confining_stress_mpa",
    ]);
    for c in &lab.curve {
        curve.push_row([
            Cell::Num(c.time),
            Cell::from(c.step as usize),
            Cell::Num(c.axial_strain),
            Cell::Num(c.lateral_strain),
            Cell::Num(c.axial_stress / 1e6),
            Cell::from(c.cracks),
            Cell::Num(c.boundary_work),
            Cell::Num(c.strain_energy),
            Cell::Num(c.kinetic_energy),
            Cell::Num(c.friction),
            Cell::Num(c.damping),
            Cell::Num(c.bond_break),
            Cell::Num(c.local_axial_strain),
            Cell::Num(c.confining_stress / 1e6),
        ]);
    }
    curve.write(&dir.join("curve.csv"))?;

    let mut cracks = CsvTable::new([
        "step",
        "time",
        "axial_strain",
        "axial_stress_mpa",
        "x",
        "y",
        "size",
        "inclination_deg",
        "mode",
        "location",
        "mineral_1",
        "mineral_2",
    ]);
    for c in &lab.cracks {
        cracks.push_row([
            Cell::from(c.step as usize),
            Cell::Num(c.time),
            Cell::Num(c.axial_strain),
            Cell::Num(c.axial_stress / 1e6),
            Cell::Num(c.position[0]),
            Cell::Num(c.position[1]),
            Cell::Num(c.size),
            Cell::Num(c.inclination_deg),
            Cell::from(c.mode.name()),
            Cell::from(c.location.name()),
            Cell::from(c.minerals[0].clone()),
            Cell::from(c.minerals[1].clone()),
        ]);
    }
    cracks.write(&dir.join("cracks.csv"))?;

    if config.output.png {
        write_test_figures(dir, lab, info)?;
    }
    if config.output.vtk {
        write_particles(&dir.join("particles_end.vtu"), &lab.specimen)?;
        let segs: Vec<[[f64; 2]; 2]> = lab.cracks.iter().map(crack_segment).collect();
        let ty: Vec<i64> = lab.cracks.iter().map(|c| crack_type(c) as i64).collect();
        let mode: Vec<i64> = lab
            .cracks
            .iter()
            .map(|c| i64::from(c.mode == CrackMode::Shear))
            .collect();
        let loc: Vec<i64> = lab
            .cracks
            .iter()
            .map(|c| i64::from(c.location == CrackLocation::Intergrain))
            .collect();
        let step: Vec<i64> = lab.cracks.iter().map(|c| c.step as i64).collect();
        let size: Vec<f64> = lab.cracks.iter().map(|c| c.size).collect();
        write_segments_vtp(
            &dir.join("cracks.vtp"),
            &segs,
            &[
                Field::int("type", &ty),
                Field::int("mode", &mode),
                Field::int("location", &loc),
                Field::int("step", &step),
                Field::scalar("size", &size),
            ],
        )?;
    }
    Ok(())
}

/// `stress_strain.png`, `cracks_map.png`, `rose.png`, `cracks_vs_strain.png`.
fn write_test_figures(dir: &Path, lab: &LabTest, info: &RunInfo) -> Result<(), CliError> {
    let r = lab.result();
    let peak = r.peak_stress / 1e6;
    let strain: Vec<f64> = lab.curve.iter().map(|c| 100.0 * c.axial_strain).collect();
    let stress: Vec<f64> = lab.curve.iter().map(|c| c.axial_stress / 1e6).collect();
    let kind = lab.params.kind;
    let mut title = format!("{}: {} {peak:.2} MPa", kind.title(), kind.peak_name());
    match r.confining_stress {
        Some(s3) => title.push_str(&format!(", sigma_3 {:.2} MPa", s3 / 1e6)),
        None => title.push_str(&format!(" at {:.3} % strain", 100.0 * r.strain_at_peak)),
    }
    if let Some(e) = r.youngs_modulus {
        title.push_str(&format!(", E {:.1} GPa", e / 1e9));
    }
    if let Some(nu) = r.poisson_ratio {
        title.push_str(&format!(", nu {nu:.3}"));
    }
    let mut series = vec![Series::new(kind.title(), strain.clone(), stress.clone())];
    if kind.has_lateral_strain() {
        series[0].label = "axial strain".into();
        let lateral: Vec<f64> = lab
            .curve
            .iter()
            .map(|c| -100.0 * c.lateral_strain)
            .collect();
        let volumetric: Vec<f64> = lab
            .curve
            .iter()
            .map(|c| 100.0 * c.volumetric_strain())
            .collect();
        series.push(Series::new("lateral strain", lateral, stress.clone()));
        series.push(Series::new(
            "volumetric (area) strain",
            volumetric,
            stress.clone(),
        ));
    }
    // crack initiation and damage: horizontal lines across the strains
    let (lo, hi) = series
        .iter()
        .flat_map(|s| s.x.iter().copied())
        .filter(|x| x.is_finite())
        .fold((0.0f64, 0.0f64), |(lo, hi), x| (lo.min(x), hi.max(x)));
    for (name, level) in [
        ("CI", r.crack_initiation_stress),
        ("CD", r.crack_damage_stress),
    ] {
        if let Some(l) = level {
            series.push(Series::new(
                format!(
                    "{name} {:.1} MPa ({:.2} of the peak)",
                    l / 1e6,
                    l / r.peak_stress
                ),
                vec![lo, hi],
                vec![l / 1e6; 2],
            ));
        }
    }
    plots::stress_strain(
        &dir.join("stress_strain.png"),
        &title,
        &PlotAxes::new(kind.strain_axis(), kind.stress_axis()),
        &series,
    )?;

    let _ = info;
    plots::mineral_map(
        &dir.join("cracks_map.png"),
        &specimen_map(&lab.specimen, &lab.cracks),
    )?;

    let mut roses = crack_roses();
    for c in &lab.cracks {
        roses[crack_type(c)].angles_deg.push(c.inclination_deg);
    }
    plots::rose_diagrams(&dir.join("rose.png"), &roses)?;

    // cumulative cracks of each type at every curve point
    let mut counts = [0usize; 4];
    let mut k = 0;
    let mut ys: [Vec<f64>; 5] = Default::default();
    for c in &lab.curve {
        while k < lab.cracks.len() && lab.cracks[k].step <= c.step {
            counts[crack_type(&lab.cracks[k])] += 1;
            k += 1;
        }
        for t in 0..4 {
            ys[t].push(counts[t] as f64);
        }
        ys[4].push(counts.iter().sum::<usize>() as f64);
    }
    // line_plot colours series by position in its palette (blue, red, green, orange, purple,
    // brown, pink, grey, ...); empty placeholder series put each type on the palette colour
    // nearest its crack-map colour: intragrain shear blue, intragrain tensile red, intergrain
    // tensile pink, intergrain shear grey; the total is green.
    let name = |t: usize| colours::CRACK_TYPES[t].0;
    let empty = || Series::new("", Vec::new(), Vec::new());
    let series = vec![
        Series::new(name(1), strain.clone(), ys[1].clone()),
        Series::new(name(0), strain.clone(), ys[0].clone()),
        Series::new("total", strain.clone(), ys[4].clone()),
        empty(),
        empty(),
        empty(),
        Series::new(name(2), strain.clone(), ys[2].clone()),
        Series::new(name(3), strain.clone(), ys[3].clone()),
    ];
    plots::line_plot(
        &dir.join("cracks_vs_strain.png"),
        &format!("{}: cracks against axial strain", lab.params.kind.title()),
        &PlotAxes::new("axial strain (%)", "cracks (cumulative)"),
        &series,
    )?;
    Ok(())
}

/// Writes the files of the `specimen` command: `specimen.json`, `minerals.png` and
/// `grain_sizes.png` (if `output.png`), `particles.vtu` (if `output.vtk`), `specimen.bin` and
/// `config.toml`.
pub fn write_specimen_files(
    dir: &Path,
    specimen: &Specimen,
    config: &Config,
) -> Result<(), CliError> {
    write_config(dir, config)?;
    if config.output.png {
        plots::mineral_map(&dir.join("minerals.png"), &specimen_map(specimen, &[]))?;
        let mut series = Vec::new();
        if let Some(g) = &specimen.grains {
            let d = g.equivalent_diameters();
            series.push(cumulative(
                "all grains",
                d.iter().map(|x| x * 1e3).collect(),
            ));
            if specimen.minerals.len() > 1 {
                for (k, m) in specimen.minerals.iter().enumerate() {
                    let dm: Vec<f64> = g
                        .grains
                        .iter()
                        .zip(&d)
                        .filter(|(gr, _)| gr.mineral == k)
                        .map(|(_, x)| x * 1e3)
                        .collect();
                    if !dm.is_empty() {
                        series.push(cumulative(&m.name.replace('_', " "), dm));
                    }
                }
            }
        }
        plots::line_plot(
            &dir.join("grain_sizes.png"),
            &format!(
                "Grain sizes: {} grains, mean equivalent diameter {:.2} mm",
                specimen.report.grains, specimen.report.mean_grain_diameter_mm
            ),
            &PlotAxes::new(
                "equivalent grain diameter sqrt(4A/pi) (mm)",
                "cumulative fraction of grains (%)",
            ),
            &series,
        )?;
    }
    if config.output.vtk {
        write_particles(&dir.join("particles.vtu"), specimen)?;
    }
    specimen
        .save(&dir.join("specimen.bin"))
        .map_err(|e| CliError::Runtime(e.to_string()))?;
    write_specimen_json(&dir.join("specimen.json"), specimen, config)?;
    Ok(())
}

/// `grain_sizes.csv`: one row per grain of the specimen (grain, mineral,
/// equivalent_diameter_mm, the diameter sqrt(4A/pi) of its cell); nothing without grains. A
/// study pools these into its grain-size distributions.
pub fn write_grain_sizes(path: &Path, specimen: &Specimen) -> Result<(), CliError> {
    let Some(g) = &specimen.grains else {
        return Ok(());
    };
    let mut t = CsvTable::new(["grain", "mineral", "equivalent_diameter_mm"]);
    for (k, (gr, d)) in g.grains.iter().zip(g.equivalent_diameters()).enumerate() {
        let mineral = specimen
            .minerals
            .get(gr.mineral)
            .map_or(String::new(), |m| m.name.clone());
        t.push_row([Cell::from(k), Cell::from(mineral), Cell::from(d * 1e3)]);
    }
    t.write(path)?;
    Ok(())
}

/// A cumulative distribution (%) of `values`.
fn cumulative(label: &str, mut values: Vec<f64>) -> Series {
    values.sort_by(f64::total_cmp);
    let n = values.len() as f64;
    let y = (1..=values.len()).map(|i| 100.0 * i as f64 / n).collect();
    Series::new(label, values, y)
}
