//! Line plots: stress–strain curves and general x–y plots.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontStyle;

use super::text::TextBackend;
use super::{ensure_fonts, plot_err, Image, FONT, PALETTE};
use crate::ReportError;

/// Axis labels of a line plot (units included, e.g. `"axial strain (%)"`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlotAxes {
    /// Label under the horizontal axis.
    pub x_label: String,
    /// Label beside the vertical axis.
    pub y_label: String,
}

impl PlotAxes {
    /// Axis labels from anything string-like.
    pub fn new(x_label: impl Into<String>, y_label: impl Into<String>) -> Self {
        PlotAxes {
            x_label: x_label.into(),
            y_label: y_label.into(),
        }
    }
}

/// One curve: paired `x` and `y` values and a legend label.
///
/// Non-finite points are skipped and break the line. Series get colours
/// from a fixed qualitative palette in order; an empty label keeps the
/// series out of the legend. Series with at most 40 points are also drawn
/// with point markers.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    /// Legend text (empty: no legend entry).
    pub label: String,
    /// Horizontal coordinates.
    pub x: Vec<f64>,
    /// Vertical coordinates, one per `x`.
    pub y: Vec<f64>,
}

impl Series {
    /// A series from its label and coordinates.
    pub fn new(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Series {
            label: label.into(),
            x,
            y,
        }
    }
}

/// Width of line plots in pixels.
const WIDTH: u32 = 1200;
/// Height of line plots in pixels.
const HEIGHT: u32 = 800;
/// Series with at most this many points also get point markers.
const MARKER_LIMIT: usize = 40;

#[derive(Debug, Clone, Copy)]
struct Options {
    include_origin: bool,
    zero_lines: bool,
    mark_peaks: bool,
}

/// A stress–strain plot, e.g. axial stress (MPa) against axial strain (%)
/// together with the lateral-strain curve (negative strains) on the same axes.
///
/// Compared with [`line_plot`], the origin is always in view, the lines
/// `x = 0` and `y = 0` are drawn, and the peak (largest `y`) of each series
/// is marked with a dot. Written as a 1200 x 800 PNG, atomically.
pub fn stress_strain(
    path: &Path,
    title: &str,
    axes: &PlotAxes,
    series: &[Series],
) -> Result<(), ReportError> {
    render(
        path,
        title,
        axes,
        series,
        Options {
            include_origin: true,
            zero_lines: true,
            mark_peaks: true,
        },
    )
}

/// A general x–y line plot (cracks against strain, cumulative grain-size
/// distributions, UCS against grain size, ...).
///
/// Axis ranges fit the finite data with a small margin; with no finite data
/// the axes span 0..1 and the plot says "no data". Written as a 1200 x 800
/// PNG, atomically.
pub fn line_plot(
    path: &Path,
    title: &str,
    axes: &PlotAxes,
    series: &[Series],
) -> Result<(), ReportError> {
    render(
        path,
        title,
        axes,
        series,
        Options {
            include_origin: false,
            zero_lines: false,
            mark_peaks: false,
        },
    )
}

fn finite_points(s: &Series) -> impl Iterator<Item = (f64, f64)> + '_ {
    s.x.iter()
        .zip(&s.y)
        .map(|(&x, &y)| (x, y))
        .filter(|(x, y)| x.is_finite() && y.is_finite())
}

/// Maximal runs of consecutive finite points.
fn runs(s: &Series) -> Vec<Vec<(f64, f64)>> {
    let mut out = vec![Vec::new()];
    for (&x, &y) in s.x.iter().zip(&s.y) {
        if x.is_finite() && y.is_finite() {
            out.last_mut().expect("non-empty").push((x, y));
        } else if !out.last().expect("non-empty").is_empty() {
            out.push(Vec::new());
        }
    }
    out.retain(|r| !r.is_empty());
    out
}

/// Padded axis range covering `lo..hi`.
fn padded(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    if !span.is_finite() {
        return (lo, hi);
    }
    if span <= f64::EPSILON * hi.abs().max(lo.abs()).max(f64::MIN_POSITIVE) {
        let d = if lo.abs() > 0.0 { 0.1 * lo.abs() } else { 1.0 };
        return (lo - d, hi + d);
    }
    let pad = 0.04 * span;
    (lo - pad, hi + pad)
}

/// A tick label: `0` for (near) zero, otherwise the value rounded to ten
/// significant digits in its shortest form (`0.3`, not `0.30000000000000004`;
/// `180`, not `180.0`), in exponent form when very large or small.
fn tick_label(v: f64, span: f64) -> String {
    if v == 0.0 || v.abs() < span.abs() * 1e-9 {
        return "0".to_string();
    }
    let r: f64 = format!("{v:.9e}").parse().unwrap_or(v);
    if r.abs() >= 1e6 || r.abs() < 1e-4 {
        format!("{r:e}")
    } else {
        format!("{r}")
    }
}

/// Picks the legend corner that hides the fewest data (sampled along lines).
fn legend_position(
    series: &[Series],
    xr: (f64, f64),
    yr: (f64, f64),
    n_labels: usize,
    longest_label: usize,
) -> SeriesLabelPosition {
    let fw = ((longest_label as f64 * 10.0 + 70.0) / 1000.0).min(0.6);
    let fh = ((n_labels as f64 * 26.0 + 24.0) / 650.0).min(0.8);
    // (position, x fraction range, y fraction range), in order of preference.
    let corners = [
        (SeriesLabelPosition::UpperLeft, (0.0, fw), (1.0 - fh, 1.0)),
        (
            SeriesLabelPosition::UpperRight,
            (1.0 - fw, 1.0),
            (1.0 - fh, 1.0),
        ),
        (SeriesLabelPosition::LowerRight, (1.0 - fw, 1.0), (0.0, fh)),
        (SeriesLabelPosition::LowerLeft, (0.0, fw), (0.0, fh)),
    ];
    let mut hits = [0usize; 4];
    let mut count = |x: f64, y: f64| {
        let u = (x - xr.0) / (xr.1 - xr.0);
        let v = (y - yr.0) / (yr.1 - yr.0);
        for (k, (_, xs, ys)) in corners.iter().enumerate() {
            if u >= xs.0 && u <= xs.1 && v >= ys.0 && v <= ys.1 {
                hits[k] += 1;
            }
        }
    };
    for s in series {
        for run in runs(s) {
            for w in run.windows(2) {
                for k in 0..8 {
                    let t = f64::from(k) / 8.0;
                    count(
                        w[0].0 + t * (w[1].0 - w[0].0),
                        w[0].1 + t * (w[1].1 - w[0].1),
                    );
                }
            }
            if let Some(&(x, y)) = run.last() {
                count(x, y);
            }
        }
    }
    let best = (0..4).min_by_key(|&k| (hits[k], k)).expect("four corners");
    corners[best].0.clone()
}

fn render(
    path: &Path,
    title: &str,
    axes: &PlotAxes,
    series: &[Series],
    opts: Options,
) -> Result<(), ReportError> {
    for s in series {
        if s.x.len() != s.y.len() {
            return Err(ReportError::mismatch(
                path,
                format!("y of series '{}'", s.label),
                s.x.len(),
                s.y.len(),
            ));
        }
    }
    ensure_fonts();

    let (mut xlo, mut xhi, mut ylo, mut yhi) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    let mut any = false;
    for (x, y) in series.iter().flat_map(finite_points) {
        any = true;
        xlo = xlo.min(x);
        xhi = xhi.max(x);
        ylo = ylo.min(y);
        yhi = yhi.max(y);
    }
    if opts.include_origin && any {
        xlo = xlo.min(0.0);
        xhi = xhi.max(0.0);
        ylo = ylo.min(0.0);
        yhi = yhi.max(0.0);
    }
    let xr = if any { padded(xlo, xhi) } else { (0.0, 1.0) };
    let yr = if any { padded(ylo, yhi) } else { (0.0, 1.0) };

    let labels: Vec<&str> = series
        .iter()
        .map(|s| s.label.as_str())
        .filter(|l| !l.is_empty())
        .collect();
    let legend_pos = legend_position(
        series,
        xr,
        yr,
        labels.len(),
        labels.iter().map(|l| l.chars().count()).max().unwrap_or(0),
    );

    let mut img = Image::new(path, WIDTH, HEIGHT)?;
    {
        let root = TextBackend(BitMapBackend::with_buffer(&mut img.rgb, (WIDTH, HEIGHT)))
            .into_drawing_area();
        root.fill(&WHITE).map_err(plot_err(path))?;
        let mut builder = ChartBuilder::on(&root);
        builder
            .margin(24)
            .x_label_area_size(70)
            .y_label_area_size(105);
        if !title.is_empty() {
            builder.caption(title, (FONT, 30).into_font().style(FontStyle::Bold));
        }
        let mut chart = builder
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(plot_err(path))?;
        let x_fmt = |v: &f64| tick_label(*v, xr.1 - xr.0);
        let y_fmt = |v: &f64| tick_label(*v, yr.1 - yr.0);
        chart
            .configure_mesh()
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .x_desc(axes.x_label.as_str())
            .y_desc(axes.y_label.as_str())
            .axis_desc_style((FONT, 22))
            .label_style((FONT, 17))
            .x_labels(10)
            .y_labels(10)
            .bold_line_style(RGBColor(215, 215, 215))
            .light_line_style(RGBColor(240, 240, 240))
            .axis_style(BLACK)
            .draw()
            .map_err(plot_err(path))?;

        if opts.zero_lines {
            let zero = ShapeStyle::from(RGBColor(90, 90, 90)).stroke_width(1);
            if xr.0 < 0.0 && xr.1 > 0.0 {
                chart
                    .draw_series(LineSeries::new([(0.0, yr.0), (0.0, yr.1)], zero))
                    .map_err(plot_err(path))?;
            }
            if yr.0 < 0.0 && yr.1 > 0.0 {
                chart
                    .draw_series(LineSeries::new([(xr.0, 0.0), (xr.1, 0.0)], zero))
                    .map_err(plot_err(path))?;
            }
        }

        for (i, s) in series.iter().enumerate() {
            let [r, g, b] = PALETTE[i % PALETTE.len()];
            let colour = RGBColor(r, g, b);
            let line = ShapeStyle::from(colour).stroke_width(2);
            let runs = runs(s);
            let n_points: usize = runs.iter().map(Vec::len).sum();
            let markers = n_points <= MARKER_LIMIT;
            for (k, run) in runs.iter().enumerate() {
                let anno = chart
                    .draw_series(LineSeries::new(run.iter().copied(), line))
                    .map_err(plot_err(path))?;
                if k == 0 && !s.label.is_empty() {
                    anno.label(s.label.as_str()).legend(move |(x, y)| {
                        EmptyElement::at((x, y))
                            + PathElement::new([(-2, 0), (24, 0)], line)
                            + Circle::new((11, 0), if markers { 4 } else { 0 }, colour.filled())
                    });
                }
            }
            if runs.is_empty() && !s.label.is_empty() {
                // Keep the legend entry of a series without finite data.
                chart
                    .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                    .map_err(plot_err(path))?
                    .label(s.label.as_str())
                    .legend(move |(x, y)| PathElement::new([(x - 2, y), (x + 24, y)], line));
            }
            if markers {
                chart
                    .draw_series(
                        runs.iter()
                            .flatten()
                            .map(|&p| Circle::new(p, 4, colour.filled())),
                    )
                    .map_err(plot_err(path))?;
            }
            if opts.mark_peaks {
                let peak = finite_points(s).fold(None, |best: Option<(f64, f64)>, p| match best {
                    Some(b) if b.1 >= p.1 => Some(b),
                    _ => Some(p),
                });
                if let Some(p) = peak {
                    chart
                        .draw_series([
                            Circle::new(p, 6, colour.filled()),
                            Circle::new(p, 6, ShapeStyle::from(BLACK).stroke_width(1)),
                        ])
                        .map_err(plot_err(path))?;
                }
            }
        }

        if !any {
            chart
                .draw_series([Text::new(
                    "no data",
                    (0.5, 0.5),
                    (FONT, 26)
                        .into_font()
                        .color(&RGBColor(120, 120, 120))
                        .pos(Pos::new(HPos::Center, VPos::Center)),
                )])
                .map_err(plot_err(path))?;
        }

        if !labels.is_empty() {
            chart
                .configure_series_labels()
                .position(legend_pos)
                .margin(14)
                .label_font((FONT, 18))
                .background_style(WHITE.mix(0.9))
                .border_style(RGBColor(120, 120, 120))
                .draw()
                .map_err(plot_err(path))?;
        }
        root.present().map_err(plot_err(path))?;
    }
    img.save_png(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plots::test_png::{decode, distinct_colours, has_colour};
    use crate::test_util::TestDir;

    fn curve() -> Vec<Series> {
        // A brittle-rock-like curve: nonlinear rise, peak near 180 MPa, softening.
        let n = 400;
        let mut ax = Vec::new();
        let mut lat = Vec::new();
        let mut s = Vec::new();
        for i in 0..n {
            let e = 0.35 * f64::from(i) / f64::from(n - 1);
            let sig = if e < 0.25 {
                180.0 * (e / 0.25) * (2.0 - e / 0.25)
            } else {
                180.0 - 900.0 * (e - 0.25)
            };
            ax.push(e);
            lat.push(-0.25 * e - 0.6 * (e / 0.35).powi(4) * 0.2);
            s.push(sig);
        }
        vec![
            Series::new("axial strain", ax, s.clone()),
            Series::new("lateral strain", lat, s),
        ]
    }

    #[test]
    fn stress_strain_writes_png() {
        let dir = TestDir::new("plot_ss");
        let p = dir.path().join("ss.png");
        let axes = PlotAxes::new("strain (%)", "axial stress (MPa)");
        stress_strain(&p, "UCS test: Lac du Bonnet granite", &axes, &curve()).unwrap();
        let (w, h, rgb) = decode(&p);
        assert_eq!((w, h), (WIDTH, HEIGHT));
        assert!(distinct_colours(&rgb) > 20);
        let [r, g, b] = PALETTE[0];
        assert!(has_colour(&rgb, [r, g, b], 0));
    }

    #[test]
    fn line_plot_handles_markers_gaps_and_empty_data() {
        let dir = TestDir::new("plot_line");
        let p = dir.path().join("ucs.png");
        let axes = PlotAxes::new("mean grain size (mm)", "UCS (MPa)");
        let s = [
            Series::new(
                "model",
                vec![0.5, 1.0, 2.0, 4.0],
                vec![230.0, 205.0, f64::NAN, 160.0],
            ),
            Series::new("lab", vec![0.6, 1.1, 3.8], vec![225.0, 200.0, 158.0]),
            Series::new("", vec![], vec![]),
        ];
        line_plot(&p, "UCS vs grain size", &axes, &s).unwrap();
        decode(&p);

        let p = dir.path().join("empty.png");
        line_plot(&p, "nothing yet", &axes, &[]).unwrap();
        decode(&p);

        let bad = [Series::new("bad", vec![1.0, 2.0], vec![1.0])];
        let e = line_plot(&p, "x", &axes, &bad).unwrap_err();
        assert!(matches!(e, ReportError::LengthMismatch { .. }));
        assert!(e.to_string().contains("empty.png"));
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick_label(-1e-17, 0.5), "0");
        assert_eq!(tick_label(0.1 + 0.2, 1.0), "0.3");
        assert_eq!(tick_label(180.0, 200.0), "180");
        assert_eq!(tick_label(-0.25, 1.0), "-0.25");
        assert_eq!(tick_label(2.5e-6, 1e-5), "2.5e-6");
        assert_eq!(tick_label(3e7, 1e8), "3e7");
    }

    #[test]
    fn constant_series_gets_a_usable_range() {
        assert_eq!(padded(5.0, 5.0), (4.5, 5.5));
        assert_eq!(padded(0.0, 0.0), (-1.0, 1.0));
        let (a, b) = padded(0.0, 10.0);
        assert!(a < 0.0 && b > 10.0);
    }

    #[test]
    fn legend_avoids_the_data() {
        // Data in the upper left: the legend must go elsewhere.
        let s = [Series::new("a", vec![0.0, 0.1, 0.2], vec![1.0, 0.95, 0.9])];
        let pos = legend_position(&s, (0.0, 1.0), (0.0, 1.0), 1, 1);
        assert!(!matches!(pos, SeriesLabelPosition::UpperLeft));
    }
}
