//! Failure-envelope figures: peak strengths against the confining stress with their fitted
//! envelopes, and the Mohr circles of the peaks with the Mohr-Coulomb line.

use std::path::Path;

use super::line::{line_plot, PlotAxes, Series};
use crate::error::ReportError;

/// Points of a circle of `radius` about (`centre`, 0), upper half (tau >= 0), 91 points.
fn half_circle(centre: f64, radius: f64) -> (Vec<f64>, Vec<f64>) {
    (0..=90)
        .map(|k| {
            let t = std::f64::consts::PI * k as f64 / 90.0;
            (centre + radius * t.cos(), radius * t.sin())
        })
        .unzip()
}

/// sigma_1 at the peak against sigma_3 (MPa): the tests' peaks as markers and each fitted
/// envelope (`fits`: a label and sigma_1 as a function of sigma_3) drawn over
/// [0, the largest sigma_3] in 50 steps. Written as a 1200 x 800 PNG, atomically.
pub fn strength_envelope(
    path: &Path,
    title: &str,
    peaks: &[(f64, f64)],
    fits: &[(String, &dyn Fn(f64) -> f64)],
) -> Result<(), ReportError> {
    let mut sorted = peaks.to_vec();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let top = sorted.iter().map(|p| p.0).fold(0.0, f64::max);
    let mut series = vec![Series::new(
        "peaks of the tests",
        sorted.iter().map(|p| p.0).collect(),
        sorted.iter().map(|p| p.1).collect(),
    )];
    for (label, f) in fits {
        let xs: Vec<f64> = (0..=50).map(|k| top * k as f64 / 50.0).collect();
        let ys = xs.iter().map(|&x| f(x)).collect();
        series.push(Series::new(label.clone(), xs, ys));
    }
    line_plot(
        path,
        title,
        &PlotAxes::new(
            "confining stress sigma_3 (MPa)",
            "axial stress at the peak sigma_1 (MPa)",
        ),
        &series,
    )
}

/// The Mohr circles of the peaks (MPa; centre (sigma_1 + sigma_3)/2, radius
/// (sigma_1 - sigma_3)/2) and the Mohr-Coulomb envelope tau = c + sigma tan(phi) (c in MPa,
/// phi in degrees). The axes are not drawn to the same scale. Written as a 1200 x 800 PNG,
/// atomically.
pub fn mohr_circles(
    path: &Path,
    title: &str,
    peaks: &[(f64, f64)],
    cohesion: f64,
    friction_deg: f64,
) -> Result<(), ReportError> {
    let mut series = Vec::new();
    let mut sorted = peaks.to_vec();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut right: f64 = 0.0;
    for (s3, s1) in &sorted {
        let (x, y) = half_circle(0.5 * (s1 + s3), 0.5 * (s1 - s3));
        right = right.max(*s1);
        series.push(Series::new(format!("sigma_3 = {s3:.1} MPa"), x, y));
    }
    let t = friction_deg.to_radians().tan();
    let xs = vec![0.0, right];
    let ys = xs.iter().map(|s| cohesion + s * t).collect();
    series.push(Series::new(
        format!("Mohr-Coulomb: c = {cohesion:.1} MPa, phi = {friction_deg:.1} deg"),
        xs,
        ys,
    ));
    line_plot(
        path,
        title,
        &PlotAxes::new("normal stress sigma (MPa)", "shear stress tau (MPa)"),
        &series,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelope_figures_are_drawn() {
        let dir = std::env::temp_dir().join(format!("feldspar-envelope-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let peaks = [(0.0, 100.0), (5.0, 125.0), (10.0, 150.0), (10.0, 148.0)];
        let line = |s: f64| 100.0 + 5.0 * s;
        strength_envelope(
            &dir.join("s.png"),
            "envelope",
            &peaks,
            &[("Mohr-Coulomb".into(), &line)],
        )
        .unwrap();
        mohr_circles(&dir.join("m.png"), "circles", &peaks, 22.4, 41.8).unwrap();
        for f in ["s.png", "m.png"] {
            let (w, h, rgb) = crate::plots::test_png::decode(&dir.join(f));
            assert_eq!((w, h), (1200, 800));
            assert!(crate::plots::test_png::distinct_colours(&rgb) > 5, "{f}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
