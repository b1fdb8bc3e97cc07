//! A study's failure envelope: where a study has biaxial runs at two or more confining
//! stresses (UCS runs count as sigma_3 = 0; runs of one test and seed with the same peak, as
//! the UCS repeated by a grid over the confining stress, count once), the Mohr-Coulomb and Hoek-Brown fits of their
//! peaks (`feldspar_lab::envelope`), `envelope.csv` (one row per finished run), `envelope.json`
//! (the fits), two figures and a section of report.html (docs/lab-tests.md).

use std::fmt::Write as _;
use std::path::Path;

use feldspar_lab::envelope::{hoek_brown, mohr_coulomb, HoekBrown, MohrCoulomb, Peak};
use feldspar_report::csv::{Cell, CsvTable};
use feldspar_report::plots::{mohr_circles, strength_envelope};
use serde::Serialize;

use crate::error::CliError;

use super::collect::Collected;
use super::report::Figure;
use super::state::{run_state, runs_dir, RunState};

/// The envelope's table of runs.
pub const ENVELOPE_CSV: &str = "envelope.csv";
/// The envelope's fits.
pub const ENVELOPE_JSON: &str = "envelope.json";

/// One finished run's point of the envelope.
#[derive(Debug, Clone, Serialize)]
pub struct EnvelopeRun {
    /// The run's folder.
    pub run: String,
    /// "ucs" or "biaxial".
    pub test: String,
    /// Confining stress held, MPa (0 for a UCS run).
    pub sigma_3_mpa: f64,
    /// Axial stress at the peak, MPa.
    pub sigma_1_mpa: f64,
    /// Crack-initiation stress, MPa.
    pub crack_initiation_stress_mpa: Option<f64>,
    /// Crack-damage stress, MPa.
    pub crack_damage_stress_mpa: Option<f64>,
}

/// `envelope.json`: the fits of a study's peaks (stresses in MPa, angles in degrees).
#[derive(Debug, Clone, Serialize)]
pub struct Envelope {
    /// The peaks fitted.
    pub runs: Vec<EnvelopeRun>,
    /// Cohesion c and its standard error, MPa.
    pub cohesion_mpa: f64,
    /// Standard error of c, MPa.
    pub cohesion_se_mpa: f64,
    /// Friction angle phi, degrees.
    pub friction_angle_deg: f64,
    /// Standard error of phi, degrees.
    pub friction_angle_se_deg: f64,
    /// The line sigma_1 = a + b sigma_3: a (MPa).
    pub intercept_mpa: f64,
    /// b.
    pub slope: f64,
    /// R^2 of the line.
    pub r2: f64,
    /// sigma_ci of the Hoek-Brown fit: the mean UCS of the study's UCS runs, MPa.
    pub sigma_ci_mpa: Option<f64>,
    /// Hoek-Brown m_i.
    pub m_i: Option<f64>,
    /// Its standard error.
    pub m_i_se: Option<f64>,
}

/// The envelope of the finished UCS and biaxial runs of a study; None without biaxial runs or
/// with fewer than two distinct confining stresses.
pub fn envelope(dir: &Path, c: &Collected) -> Option<Envelope> {
    if !c.plan.tests.iter().any(|t| t == "biaxial") {
        return None;
    }
    let runs_dir = runs_dir(dir);
    let mut runs = Vec::new();
    let mut seeds: Vec<u64> = Vec::new();
    for r in &c.plan.runs {
        if r.test != "ucs" && r.test != "biaxial" {
            continue;
        }
        let RunState::Done(s) = run_state(&runs_dir.join(&r.dir)) else {
            continue;
        };
        let Some(s1) = s.peak_stress_mpa else {
            continue;
        };
        let s3 = s.confining_stress_mpa.unwrap_or(0.0);
        // a run that several cases share (the UCS run of a grid over test.confining_stress),
        // or one that repeats another's result, counts once
        if runs
            .iter()
            .zip(&seeds)
            .any(|(o, seed): (&EnvelopeRun, &u64)| {
                o.test == r.test && *seed == r.seed && o.sigma_1_mpa == s1 && o.sigma_3_mpa == s3
            })
        {
            continue;
        }
        seeds.push(r.seed);
        runs.push(EnvelopeRun {
            run: r.dir.clone(),
            test: r.test.clone(),
            sigma_3_mpa: s3,
            sigma_1_mpa: s1,
            crack_initiation_stress_mpa: s.crack_initiation_stress_mpa,
            crack_damage_stress_mpa: s.crack_damage_stress_mpa,
        });
    }
    // in Pa for the fits
    let peaks: Vec<Peak> = runs
        .iter()
        .map(|r| Peak {
            sigma_3: r.sigma_3_mpa * 1e6,
            sigma_1: r.sigma_1_mpa * 1e6,
        })
        .collect();
    let mc: MohrCoulomb = mohr_coulomb(&peaks)?;
    let ucs: Vec<f64> = runs
        .iter()
        .filter(|r| r.test == "ucs")
        .map(|r| r.sigma_1_mpa)
        .collect();
    let sigma_ci = (!ucs.is_empty()).then(|| ucs.iter().sum::<f64>() / ucs.len() as f64);
    let hb: Option<HoekBrown> = sigma_ci.and_then(|s| hoek_brown(&peaks, s * 1e6));
    Some(Envelope {
        runs,
        cohesion_mpa: mc.cohesion / 1e6,
        cohesion_se_mpa: mc.cohesion_se / 1e6,
        friction_angle_deg: mc.friction_angle_deg,
        friction_angle_se_deg: mc.friction_angle_se_deg,
        intercept_mpa: mc.line.a / 1e6,
        slope: mc.line.b,
        r2: mc.line.r2,
        sigma_ci_mpa: sigma_ci,
        m_i: hb.map(|h| h.m_i),
        m_i_se: hb.map(|h| h.m_i_se),
    })
}

/// Writes `envelope.csv` and `envelope.json` where the study has an envelope; removes them
/// where it has none (any longer).
pub fn write_files(dir: &Path, env: Option<&Envelope>) -> Result<(), CliError> {
    let Some(env) = env else {
        for f in [ENVELOPE_CSV, ENVELOPE_JSON] {
            let _ = std::fs::remove_file(dir.join(f));
        }
        return Ok(());
    };
    let mut t = CsvTable::new([
        "run",
        "test",
        "sigma_3_mpa",
        "sigma_1_mpa",
        "crack_initiation_stress_mpa",
        "crack_damage_stress_mpa",
    ]);
    let opt = |v: Option<f64>| v.map_or(Cell::Text(String::new()), Cell::Num);
    for r in &env.runs {
        t.push_row([
            Cell::from(r.run.clone()),
            Cell::from(r.test.clone()),
            Cell::Num(r.sigma_3_mpa),
            Cell::Num(r.sigma_1_mpa),
            opt(r.crack_initiation_stress_mpa),
            opt(r.crack_damage_stress_mpa),
        ]);
    }
    t.write(&dir.join(ENVELOPE_CSV))?;
    let mut text = serde_json::to_string_pretty(env).expect("plain data");
    text.push('\n');
    feldspar_report::atomic::write_atomic(&dir.join(ENVELOPE_JSON), text.as_bytes())?;
    Ok(())
}

/// The envelope's two figures in `fig_dir`: sigma_1 against sigma_3 with the fits, and the
/// Mohr circles with the Mohr-Coulomb line.
pub fn figures(fig_dir: &Path, env: &Envelope) -> Result<Vec<Figure>, CliError> {
    let peaks: Vec<(f64, f64)> = env
        .runs
        .iter()
        .map(|r| (r.sigma_3_mpa, r.sigma_1_mpa))
        .collect();
    let (a, b) = (env.intercept_mpa, env.slope);
    let mc = move |s: f64| a + b * s;
    let mut fits: Vec<(String, &dyn Fn(f64) -> f64)> = vec![(
        format!(
            "Mohr-Coulomb: c = {:.1} ± {:.1} MPa, phi = {:.1} ± {:.1} deg",
            env.cohesion_mpa,
            env.cohesion_se_mpa,
            env.friction_angle_deg,
            env.friction_angle_se_deg
        ),
        &mc,
    )];
    let hb = env
        .sigma_ci_mpa
        .zip(env.m_i)
        .map(|(sci, mi)| move |s: f64| s + sci * (mi * s / sci + 1.0).max(0.0).sqrt());
    if let (Some(f), Some(mi), Some(se), Some(sci)) = (&hb, env.m_i, env.m_i_se, env.sigma_ci_mpa) {
        fits.push((
            format!("Hoek-Brown: m_i = {mi:.1} ± {se:.1}, sigma_ci = {sci:.1} MPa (UCS)"),
            f,
        ));
    }
    let s_path = fig_dir.join("envelope.png");
    strength_envelope(
        &s_path,
        "Failure envelope: peak sigma_1 against sigma_3",
        &peaks,
        &fits,
    )?;
    let m_path = fig_dir.join("mohr_circles.png");
    mohr_circles(
        &m_path,
        "Mohr circles of the peaks and the Mohr-Coulomb envelope",
        &peaks,
        env.cohesion_mpa,
        env.friction_angle_deg,
    )?;
    Ok(vec![
        Figure {
            path: s_path,
            caption: "Peak sigma_1 against sigma_3 of every finished UCS and biaxial run, with \
                      the Mohr-Coulomb line and the Hoek-Brown curve (sigma_ci the mean UCS)"
                .into(),
        },
        Figure {
            path: m_path,
            caption: "Mohr circles of the peaks and the fitted Mohr-Coulomb envelope (the axes \
                      are not to the same scale)"
                .into(),
        },
    ])
}

/// The report's section: the fits with their standard errors.
pub fn html_section(env: &Envelope) -> String {
    let mut h = String::new();
    let _ = writeln!(
        h,
        "<h2>Failure envelope</h2>\n<p>From {} finished UCS and biaxial runs (envelope.csv, \
         envelope.json); standard errors from the least-squares fits (docs/lab-tests.md).</p>",
        env.runs.len()
    );
    let _ = writeln!(
        h,
        "<table id=\"envelope\">\n<tr><th>quantity</th><th>value</th><th>standard error</th></tr>"
    );
    let row = |h: &mut String, name: &str, v: f64, se: Option<f64>, p: usize| {
        let _ = writeln!(
            h,
            "<tr><td>{name}</td><td>{v:.p$}</td><td>{}</td></tr>",
            se.map_or(String::new(), |s| format!("{s:.p$}"))
        );
    };
    row(
        &mut h,
        "Mohr-Coulomb cohesion c (MPa)",
        env.cohesion_mpa,
        Some(env.cohesion_se_mpa),
        2,
    );
    row(
        &mut h,
        "Mohr-Coulomb friction angle phi (deg)",
        env.friction_angle_deg,
        Some(env.friction_angle_se_deg),
        2,
    );
    row(
        &mut h,
        "line sigma_1 = a + b sigma_3: a (MPa)",
        env.intercept_mpa,
        None,
        2,
    );
    row(&mut h, "b", env.slope, None, 3);
    row(&mut h, "R^2", env.r2, None, 4);
    if let (Some(sci), Some(mi)) = (env.sigma_ci_mpa, env.m_i) {
        row(&mut h, "Hoek-Brown sigma_ci: mean UCS (MPa)", sci, None, 2);
        row(&mut h, "Hoek-Brown m_i", mi, env.m_i_se, 2);
    }
    let _ = writeln!(h, "</table>");
    h
}
