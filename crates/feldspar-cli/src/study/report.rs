//! A study's figures (`figures/*.png`) and `report.html`, one self-contained page: the figures
//! embedded as base64 data URIs, the tables of groups and runs, the study file and the version.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use base64::Engine as _;
use feldspar_report::plots::{
    colours, error_bars, line_plot, rose_diagrams, stacked_bars, ErrorSeries, PlotAxes, Series,
    StackedBars, XAxis,
};

use crate::error::{io_error, CliError};

use super::collect::{mean_std, q, value_cell, Collected, Stat, QUANTITIES};
use super::state::runs_dir;

/// The figures folder in a study folder.
pub const FIGURES_DIR: &str = "figures";
/// The report's file name.
pub const REPORT_FILE: &str = "report.html";

/// One figure: its file and caption.
#[derive(Debug, Clone)]
pub struct Figure {
    /// The PNG file.
    pub path: PathBuf,
    /// What it shows.
    pub caption: String,
}

/// The horizontal axis of the strength plots: the varied key's values where one key is varied
/// and every case sets it (numeric if all values are numbers), else the case names.
fn x_axis(c: &Collected) -> (XAxis, Vec<f64>) {
    let cases = &c.plan.cases;
    if c.plan.varied.len() == 1 && cases.iter().all(|x| !x.values[0].is_empty()) {
        let key = c.plan.varied[0].clone();
        let nums: Option<Vec<f64>> = cases
            .iter()
            .map(|x| x.values[0].parse::<f64>().ok())
            .collect();
        if let Some(v) = nums {
            return (XAxis::Numeric(key), v);
        }
        let labels = cases.iter().map(|x| value_cell(&x.values[0])).collect();
        return (
            XAxis::Categories(key, labels),
            (0..cases.len()).map(|k| k as f64).collect(),
        );
    }
    (
        XAxis::Categories(
            "case".into(),
            cases.iter().map(|x| x.name.clone()).collect(),
        ),
        (0..cases.len()).map(|k| k as f64).collect(),
    )
}

fn nan(v: Option<f64>) -> f64 {
    v.unwrap_or(f64::NAN)
}

/// Draws the figures into `dir/figures/` and returns them in order.
pub fn figures(dir: &Path, c: &Collected) -> Result<Vec<Figure>, CliError> {
    let fig_dir = dir.join(FIGURES_DIR);
    std::fs::create_dir_all(&fig_dir).map_err(|e| io_error(&fig_dir, e))?;
    // the folder holds exactly the figures of this report (a case may have lost its runs)
    if let Ok(entries) = std::fs::read_dir(&fig_dir) {
        for e in entries.flatten() {
            if e.path().extension().is_some_and(|x| x == "png") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    let (axis, xs) = x_axis(c);
    let ncase = c.plan.cases.len();
    let has = |t: &str| c.plan.tests.iter().any(|x| x == t);
    let stat = |ci: usize, t: &str, name: &str| {
        c.group(ci, t).map_or(Stat::default(), |g| g.stats[q(name)])
    };
    let reference = c.plan.reference.clone().unwrap_or_default();
    let ref_label = if reference.source.is_empty() {
        "reference".to_string()
    } else {
        reference.source.clone()
    };
    let mut out = Vec::new();
    let mut strength = |file: &str,
                        title: &str,
                        y: &str,
                        test: &str,
                        name: &str,
                        refs: Vec<Option<f64>>|
     -> Result<(), CliError> {
        let stats: Vec<Stat> = (0..ncase).map(|ci| stat(ci, test, name)).collect();
        let mut series = vec![ErrorSeries {
            label: "Feldspar: mean ± standard deviation over the seeds".into(),
            x: xs.clone(),
            mean: stats.iter().map(|s| nan(s.mean)).collect(),
            err: stats.iter().map(|s| s.std.unwrap_or(0.0)).collect(),
            line: true,
        }];
        if refs.iter().any(Option::is_some) {
            series.push(ErrorSeries {
                label: ref_label.clone(),
                x: xs.clone(),
                mean: refs.iter().map(|v| nan(*v)).collect(),
                err: vec![0.0; ncase],
                line: true,
            });
        }
        let path = fig_dir.join(file);
        error_bars(&path, title, &axis, y, &series)?;
        out.push(Figure {
            path,
            caption: format!("{title}: mean and one standard deviation per case"),
        });
        Ok(())
    };
    let ref_of = |m: &std::collections::BTreeMap<String, f64>| -> Vec<Option<f64>> {
        c.plan
            .cases
            .iter()
            .map(|x| m.get(&x.name).copied())
            .collect()
    };
    if has("ucs") {
        strength(
            "ucs.png",
            "UCS",
            "UCS (MPa)",
            "ucs",
            "ucs_mpa",
            ref_of(&reference.ucs_mpa),
        )?;
    }
    if has("bts") {
        strength(
            "bts.png",
            "Brazilian tensile strength",
            "BTS (MPa)",
            "bts",
            "bts_mpa",
            ref_of(&reference.bts_mpa),
        )?;
    }
    if has("ucs") && has("bts") {
        let refs: Vec<Option<f64>> = c
            .plan
            .cases
            .iter()
            .map(|x| {
                match (
                    reference.ucs_mpa.get(&x.name),
                    reference.bts_mpa.get(&x.name),
                ) {
                    (Some(u), Some(b)) => Some(u / b),
                    _ => None,
                }
            })
            .collect();
        strength(
            "ucs_bts.png",
            "UCS/BTS (same case and seed)",
            "UCS / BTS",
            "ucs",
            "ucs_bts_ratio",
            refs,
        )?;
    }
    // crack types: mean counts per case and test
    let mut cats = Vec::new();
    let kinds = [
        "intragrain_tensile",
        "intragrain_shear",
        "intergrain_tensile",
        "intergrain_shear",
    ];
    let mut layers: Vec<(String, [u8; 3], Vec<f64>)> = kinds
        .iter()
        .enumerate()
        .map(|(k, name)| {
            (
                name.replace('_', " "),
                colours::CRACK_TYPES[k].1,
                Vec::new(),
            )
        })
        .collect();
    for (ci, case) in c.plan.cases.iter().enumerate() {
        for t in &c.plan.tests {
            cats.push(format!("{} {}", case.name, t.to_uppercase()));
            for (k, name) in kinds.iter().enumerate() {
                layers[k].2.push(nan(stat(ci, t, name).mean));
            }
        }
    }
    let path = fig_dir.join("cracks.png");
    stacked_bars(
        &path,
        "Cracks by type (mean over the seeds)",
        "cracks",
        &StackedBars {
            categories: cats,
            layers,
        },
    )?;
    out.push(Figure {
        path,
        caption: "Mean number of cracks of each type per case and test".into(),
    });
    // grain sizes: each case's grains, pooled over its finished runs (their grain_sizes.csv)
    let runs_root = runs_dir(dir);
    let mut series = Vec::new();
    for (ci, case) in c.plan.cases.iter().enumerate() {
        let mut d: Vec<f64> = Vec::new();
        let mut n_runs = 0;
        for r in c
            .rows
            .iter()
            .filter(|r| r.run.case_index == ci && r.status == "done")
        {
            let v = grain_diameters(&runs_root.join(&r.run.dir).join("grain_sizes.csv"));
            if !v.is_empty() {
                n_runs += 1;
                d.extend(v);
            }
        }
        if d.is_empty() {
            continue;
        }
        d.sort_by(f64::total_cmp);
        let n = d.len() as f64;
        let y = (1..=d.len()).map(|i| 100.0 * i as f64 / n).collect();
        series.push(Series::new(
            format!("{} ({} grains of {n_runs} specimens)", case.name, d.len()),
            d,
            y,
        ));
    }
    if !series.is_empty() {
        let path = fig_dir.join("grain_sizes.png");
        line_plot(
            &path,
            "Grain sizes per case",
            &PlotAxes::new(
                "equivalent grain diameter sqrt(4A/pi) (mm)",
                "cumulative fraction of grains (%)",
            ),
            &series,
        )?;
        out.push(Figure {
            path,
            caption: "Cumulative distribution of the grains' equivalent diameters per case, \
                      pooled over the case's finished runs (UCS and Brazilian specimens)"
                .into(),
        });
    }
    // rose diagrams per case and test: the cracks of all its finished runs (their cracks.csv)
    for (ci, case) in c.plan.cases.iter().enumerate() {
        for t in &c.plan.tests {
            let done: Vec<_> = c
                .rows
                .iter()
                .filter(|r| r.run.case_index == ci && &r.run.test == t && r.status == "done")
                .collect();
            if done.is_empty() {
                continue;
            }
            let mut roses = crate::outputs::crack_roses();
            for r in &done {
                for (k, a) in crack_angles(&runs_root.join(&r.run.dir).join("cracks.csv")) {
                    roses[k].angles_deg.push(a);
                }
            }
            let path = fig_dir.join(format!(
                "rose-{}-{t}.png",
                super::spec::folder_safe(&case.name)
            ));
            rose_diagrams(&path, &roses)?;
            out.push(Figure {
                path,
                caption: format!(
                    "Crack orientations by type, case {} {}, the cracks of its {} finished runs \
                     together",
                    case.name,
                    t.to_uppercase(),
                    done.len()
                ),
            });
        }
    }
    if let Some(env) = super::envelope::envelope(dir, c) {
        out.extend(super::envelope::figures(&fig_dir, &env)?);
    }
    Ok(out)
}

/// The `equivalent_diameter_mm` column of a run's `grain_sizes.csv` (empty if it has none).
fn grain_diameters(path: &Path) -> Vec<f64> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Vec::new();
    };
    let mut lines = text.lines();
    let Some(k) = lines
        .next()
        .and_then(|h| h.split(',').position(|c| c == "equivalent_diameter_mm"))
    else {
        return Vec::new();
    };
    lines
        .filter_map(|l| l.split(',').nth(k)?.parse::<f64>().ok())
        .collect()
}

/// (crack type in `colours::CRACK_TYPES` order, inclination in degrees) of every crack in a
/// run's `cracks.csv` (empty if it has none).
fn crack_angles(path: &Path) -> Vec<(usize, f64)> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Vec::new();
    };
    let mut lines = text.lines();
    let Some(head) = lines.next() else {
        return Vec::new();
    };
    let col = |name: &str| head.split(',').position(|c| c == name);
    let (Some(ia), Some(im), Some(il)) = (col("inclination_deg"), col("mode"), col("location"))
    else {
        return Vec::new();
    };
    lines
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let a = f.get(ia)?.parse::<f64>().ok()?;
            let k = match (*f.get(il)?, *f.get(im)?) {
                ("intragrain", "tensile") => 0,
                ("intragrain", "shear") => 1,
                ("intergrain", "tensile") => 2,
                ("intergrain", "shear") => 3,
                _ => return None,
            };
            Some((k, a))
        })
        .collect()
}

fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

fn num(v: Option<f64>, p: usize) -> String {
    v.map_or(String::new(), |x| format!("{x:.p$}"))
}

/// Decimals shown for each quantity in the HTML tables.
fn decimals(name: &str) -> usize {
    match name {
        "poisson_ratio" => 3,
        "strain_at_peak" => 5,
        "bts_mpa" | "direct_tension_mpa" => 2,
        "steps" | "intragrain_tensile" | "intragrain_shear" | "intergrain_tensile"
        | "intergrain_shear" | "cracks_total" => 0,
        _ => 1,
    }
}

/// The page: everything inline, nothing fetched.
pub fn html(dir: &Path, c: &Collected, figures: &[Figure]) -> Result<String, CliError> {
    let plan = &c.plan;
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>Feldspar study {}</title>\n<style>\nbody{{font-family:sans-serif;margin:2em auto;max-width:1300px;color:#222}}\ntable{{border-collapse:collapse;margin:1em 0;font-size:0.9em}}\nth,td{{border:1px solid #bbb;padding:3px 7px;text-align:right}}\nth{{background:#eee}}\ntd.t{{text-align:left}}\nimg{{max-width:100%}}\nfigure{{margin:1.5em 0}}\npre{{background:#f6f6f6;padding:1em;overflow-x:auto}}\n.failed{{color:#a00}}\n</style>\n</head>\n<body>\n",
        esc(&plan.name)
    );
    let _ = writeln!(h, "<h1>Feldspar study {}</h1>", esc(&plan.name));
    if !plan.description.is_empty() {
        let _ = writeln!(h, "<p>{}</p>", esc(&plan.description));
    }
    let count = |s: &str| c.rows.iter().filter(|r| r.status == s).count();
    let _ = writeln!(
        h,
        "<p>feldspar {}; study file {}; {} runs: {} done, {} running, {} failed, {} pending{}.</p>",
        esc(env!("CARGO_PKG_VERSION")),
        esc(&plan.source),
        c.rows.len(),
        count("done"),
        count("running"),
        count("failed"),
        count("pending"),
        if c.stale.is_empty() {
            String::new()
        } else {
            format!(", {} stale run folders not used", c.stale.len())
        }
    );

    // groups
    let reference = plan.reference.clone().unwrap_or_default();
    let has_ref = !reference.ucs_mpa.is_empty() || !reference.bts_mpa.is_empty();
    let _ = writeln!(h, "<h2>Results per case and test</h2>");
    let _ = writeln!(
        h,
        "<p>Mean ± sample standard deviation over the finished runs (n); UCS/BTS is each seed's \
         UCS over the Brazilian strength of the same case and seed. groups.csv holds the same \
         numbers in full precision.{}</p>",
        if has_ref {
            format!(" Reference: {}.", esc(&reference.source))
        } else {
            String::new()
        }
    );
    let _ = write!(h, "<table id=\"groups\">\n<tr><th>case</th><th>test</th>");
    for k in &plan.varied {
        let _ = write!(h, "<th>{}</th>", esc(k));
    }
    let _ = write!(h, "<th>done / runs</th>");
    let shown: Vec<usize> = QUANTITIES
        .iter()
        .enumerate()
        .filter(|(_, (n, _))| *n != "wall_seconds")
        .map(|(k, _)| k)
        .collect();
    for &k in &shown {
        let _ = write!(h, "<th>{}</th>", esc(QUANTITIES[k].1));
        if has_ref && matches!(QUANTITIES[k].0, "ucs_mpa" | "bts_mpa") {
            let _ = write!(h, "<th>reference</th>");
        }
    }
    let _ = writeln!(h, "</tr>");
    for g in &c.groups {
        let case = &plan.cases[g.case_index];
        let _ = write!(
            h,
            "<tr><td class=\"t\">{}</td><td class=\"t\">{}</td>",
            esc(&case.name),
            esc(&g.test)
        );
        for v in &case.values {
            let _ = write!(h, "<td class=\"t\">{}</td>", esc(&value_cell(v)));
        }
        let _ = write!(h, "<td>{} / {}</td>", g.done, g.runs);
        for &k in &shown {
            let name = QUANTITIES[k].0;
            let s = &g.stats[k];
            let cell = if s.n == 0 {
                String::new()
            } else {
                format!("{} (n {})", mean_std(s, decimals(name)), s.n)
            };
            let _ = write!(h, "<td>{}</td>", esc(&cell));
            if has_ref && matches!(name, "ucs_mpa" | "bts_mpa") {
                let m = if name == "ucs_mpa" {
                    &reference.ucs_mpa
                } else {
                    &reference.bts_mpa
                };
                let v = if (name == "ucs_mpa") == (g.test == "ucs") {
                    m.get(&case.name).copied()
                } else {
                    None
                };
                let _ = write!(h, "<td>{}</td>", num(v, 1));
            }
        }
        let _ = writeln!(h, "</tr>");
    }
    let _ = writeln!(h, "</table>");

    if let Some(env) = super::envelope::envelope(dir, c) {
        h.push_str(&super::envelope::html_section(&env));
    }

    // figures
    let _ = writeln!(h, "<h2>Figures</h2>");
    for f in figures {
        let bytes = std::fs::read(&f.path).map_err(|e| io_error(&f.path, e))?;
        let name = f
            .path
            .file_name()
            .map_or(String::new(), |n| n.to_string_lossy().into_owned());
        let _ = writeln!(
            h,
            "<figure id=\"fig-{}\"><img alt=\"{}\" src=\"data:image/png;base64,{}\"><figcaption>{} ({})</figcaption></figure>",
            esc(&name),
            esc(&name),
            base64::engine::general_purpose::STANDARD.encode(&bytes),
            esc(&f.caption),
            esc(&format!("{FIGURES_DIR}/{name}"))
        );
    }

    // runs
    let _ = writeln!(h, "<h2>Runs</h2>\n<p>One row per run, as in study.csv; each run's files are in runs/&lt;run&gt;/.</p>");
    let _ = write!(
        h,
        "<table id=\"runs\">\n<tr><th>run</th><th>case</th><th>test</th><th>seed</th>"
    );
    for k in &plan.varied {
        let _ = write!(h, "<th>{}</th>", esc(k));
    }
    let _ = write!(h, "<th>status</th>");
    for (_, label) in QUANTITIES {
        let _ = write!(h, "<th>{}</th>", esc(label));
    }
    let _ = writeln!(h, "<th>error</th></tr>");
    for r in &c.rows {
        let _ = write!(
            h,
            "<tr{}><td class=\"t\">{}</td><td class=\"t\">{}</td><td class=\"t\">{}</td><td>{}</td>",
            if r.status == "failed" { " class=\"failed\"" } else { "" },
            esc(&r.run.dir),
            esc(&r.run.case),
            esc(&r.run.test),
            r.run.seed
        );
        for v in &plan.cases[r.run.case_index].values {
            let _ = write!(h, "<td class=\"t\">{}</td>", esc(&value_cell(v)));
        }
        let _ = write!(h, "<td class=\"t\">{}</td>", esc(&r.status));
        for (k, (name, _)) in QUANTITIES.iter().enumerate() {
            let _ = write!(h, "<td>{}</td>", num(r.values[k], decimals(name)));
        }
        let err = match r.exit_code {
            Some(code) => format!("exit code {code}: {}", r.error),
            None => r.error.clone(),
        };
        let _ = writeln!(h, "<td class=\"t\">{}</td></tr>", esc(&err));
    }
    let _ = writeln!(h, "</table>");

    // configuration
    let _ = writeln!(h, "<h2>Study configuration</h2>\n<p>Base jobs:</p>\n<ul>");
    for (t, b) in &plan.bases {
        let _ = writeln!(h, "<li>{}: {}</li>", esc(t), esc(b));
    }
    let _ = writeln!(h, "</ul>");
    let text = std::fs::read_to_string(dir.join(super::STUDY_COPY)).unwrap_or_default();
    let _ = writeln!(h, "<pre id=\"study-file\">{}</pre>", esc(&text));
    if !c.stale.is_empty() {
        let _ = writeln!(h, "<h2>Stale run folders</h2>\n<p>Runs of an earlier version of the study whose inputs have changed; not in the tables.</p>\n<ul>");
        for s in &c.stale {
            let _ = writeln!(h, "<li>{}</li>", esc(s));
        }
        let _ = writeln!(h, "</ul>");
    }
    let _ = writeln!(h, "</body>\n</html>");
    Ok(h)
}

/// Draws the figures and writes `report.html`; returns the figures.
pub fn write_report(dir: &Path, c: &Collected) -> Result<Vec<Figure>, CliError> {
    let figs = figures(dir, c)?;
    let page = html(dir, c, &figs)?;
    feldspar_report::atomic::write_atomic(&dir.join(REPORT_FILE), page.as_bytes())?;
    Ok(figs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn html_text_is_escaped() {
        assert_eq!(esc("<a & \"b\">"), "&lt;a &amp; &quot;b&quot;&gt;");
    }
}
