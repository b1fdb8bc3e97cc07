//! The main job (`feldspar` with no arguments): Alashan granite at quick resolution, a UCS test
//! and a Brazilian test, and a table beside the study's values.

use std::path::Path;

use feldspar_config::Config;

use crate::error::CliError;
use crate::job::{run_job, JobOptions, Signals, Start};
use crate::outputs::Summary;
use crate::progress::ProgressMode;

/// The study's calibrated model (Zhou et al. 2017): UCS, BTS (MPa), E (GPa), UCS/BTS.
pub const STUDY_MODEL: (f64, f64, f64, f64) = (164.6, 12.2, 49.7, 13.7);

/// The two configurations of the main job: the defaults (UCS), and the defaults with
/// `test.kind = "bts"`, which makes the specimen a 40 mm disk.
pub fn configs() -> (Config, Config) {
    let ucs = feldspar_config::default_config();
    let bts = feldspar_config::parse_str("", "<defaults>", &["test.kind=bts".to_string()])
        .expect("the built-in defaults are valid");
    (ucs, bts)
}

/// Runs both tests into `out/ucs` and `out/bts` (replacing earlier results) and prints the table.
pub fn run(out: &Path, mode: ProgressMode, signals: &Signals) -> Result<(), CliError> {
    let (ucs_cfg, bts_cfg) = configs();
    if mode == ProgressMode::Bars {
        eprintln!(
            "feldspar {}: Alashan granite, grain-based model, quick resolution (rmin {} mm, seed {}).\n\
             A UCS test, then a Brazilian test; results in {}/ucs and {}/bts. \
             (Ctrl-C writes a checkpoint and stops; `feldspar --help` lists the commands.)",
            env!("CARGO_PKG_VERSION"),
            ucs_cfg.specimen.rmin * 1e3,
            ucs_cfg.seed,
            out.display(),
            out.display()
        );
    }
    let mut results = Vec::new();
    for (cfg, name) in [(ucs_cfg, "ucs"), (bts_cfg, "bts")] {
        let opts = JobOptions {
            out: out.join(name),
            mode,
            stop_after_steps: None,
        };
        results.push(run_job(Start::Fresh(Box::new(cfg)), &opts, signals)?);
    }
    let table = table(&results[0], &results[1]);
    if mode == ProgressMode::Json {
        let v = serde_json::json!({
            "phase": "finished",
            "ucs": results[0],
            "bts": results[1],
            "out": out.display().to_string(),
        });
        println!("{v}");
    } else {
        print!("{table}");
        println!("Results: {}/ucs and {}/bts", out.display(), out.display());
    }
    Ok(())
}

fn opt(v: Option<f64>, prec: usize) -> String {
    v.map_or("-".to_string(), |x| format!("{x:.prec$}"))
}

/// The summary table of the main job.
pub fn table(ucs: &Summary, bts: &Summary) -> String {
    let (m_ucs, m_bts, m_e, m_ratio) = STUDY_MODEL;
    let ratio = match (ucs.peak_stress_mpa, bts.tensile_strength_mpa) {
        (Some(u), Some(b)) if b > 0.0 => Some(u / b),
        _ => None,
    };
    let mut s = String::new();
    s.push_str(&format!(
        "\nAlashan granite, grain-based model, {} resolution (rmin {} mm), seed {}\n\n",
        ucs.resolution, ucs.rmin_mm, ucs.seed
    ));
    s.push_str(&format!(
        "{:<24}{:>12}{:>14}{:>16}\n",
        "", "Feldspar", "study model", "laboratory"
    ));
    let row = |name: &str, ours: String, model: String, lab: &str| {
        format!("{name:<24}{ours:>12}{model:>14}{lab:>16}\n")
    };
    s.push_str(&row(
        "UCS (MPa)",
        opt(ucs.peak_stress_mpa, 1),
        format!("{m_ucs:.1}"),
        "113.1-159.3",
    ));
    s.push_str(&row(
        "BTS (MPa)",
        opt(bts.tensile_strength_mpa, 2),
        format!("{m_bts:.1}"),
        "7.8-11.0",
    ));
    s.push_str(&row(
        "E (GPa)",
        opt(ucs.youngs_modulus_gpa, 1),
        format!("{m_e:.1}"),
        "49.5",
    ));
    s.push_str(&row(
        "Poisson's ratio",
        opt(ucs.poisson_ratio, 3),
        "-".into(),
        "0.24",
    ));
    s.push_str(&row("UCS/BTS", opt(ratio, 1), format!("{m_ratio:.1}"), "-"));
    s.push_str(&row(
        "strain at UCS peak (%)",
        opt(ucs.strain_at_peak.map(|e| 100.0 * e), 3),
        "-".into(),
        "0.35-0.40",
    ));
    s.push_str(&format!(
        "\n{:<24}{:>12}{:>14}\n",
        "", "UCS test", "BTS test"
    ));
    let pair = |name: &str, a: String, b: String| format!("{name:<24}{a:>12}{b:>14}\n");
    let c = |x: &Summary| x.cracks;
    s.push_str(&pair(
        "intragrain tensile",
        c(ucs).intragrain_tensile.to_string(),
        c(bts).intragrain_tensile.to_string(),
    ));
    s.push_str(&pair(
        "intragrain shear",
        c(ucs).intragrain_shear.to_string(),
        c(bts).intragrain_shear.to_string(),
    ));
    s.push_str(&pair(
        "intergrain tensile",
        c(ucs).intergrain_tensile.to_string(),
        c(bts).intergrain_tensile.to_string(),
    ));
    s.push_str(&pair(
        "intergrain shear",
        c(ucs).intergrain_shear.to_string(),
        c(bts).intergrain_shear.to_string(),
    ));
    s.push_str(&pair(
        "cracks in all",
        c(ucs).total.to_string(),
        c(bts).total.to_string(),
    ));
    s.push_str(&pair(
        "particles",
        ucs.particles.to_string(),
        bts.particles.to_string(),
    ));
    s.push_str(&pair("steps", ucs.steps.to_string(), bts.steps.to_string()));
    s.push_str(&pair(
        "wall time (s)",
        format!("{:.1}", ucs.wall_seconds),
        format!("{:.1}", bts.wall_seconds),
    ));
    s.push_str(
        "\nStudy: Zhou et al. 2017, PFC2D grain-based model at rmin 0.1 mm (about 55,560 disks);\n",
    );
    if ucs.rmin_mm > 0.1 {
        s.push_str(&format!(
            "rmin {} mm has about {:.0} times fewer disks and about {:.0} times the study's share of\n\
             contacts on grain boundaries (larger disks on the same grains), which makes it softer\n\
             and weaker; --set specimen.resolution=paper runs the study's resolution.\n",
            ucs.rmin_mm,
            (ucs.rmin_mm / 0.1).powi(2),
            ucs.rmin_mm / 0.1
        ));
    }
    s.push('\n');
    s
}
