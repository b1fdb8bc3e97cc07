//! Figures of a study: means with error bars against a varied parameter, and stacked bars.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::FontStyle;

use super::text::TextBackend;
use super::{ensure_fonts, nice_number, plot_err, Image, FONT, PALETTE};
use crate::ReportError;

/// Width of the figures in pixels.
const WIDTH: u32 = 1200;
/// Height of the figures in pixels.
const HEIGHT: u32 = 800;

/// One series of means with error bars: at `x[k]`, `mean[k]` ± `err[k]` (an error of 0 or NaN
/// draws no bar; a NaN mean skips the point).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ErrorSeries {
    /// Legend text (empty: no legend entry).
    pub label: String,
    /// Horizontal positions (category indices 0, 1, ... when the axis has category labels).
    pub x: Vec<f64>,
    /// Means.
    pub mean: Vec<f64>,
    /// Half-lengths of the error bars (e.g. one standard deviation).
    pub err: Vec<f64>,
    /// Join the points with a line.
    pub line: bool,
}

/// The horizontal axis of an [`error_bars`] plot.
#[derive(Debug, Clone, PartialEq)]
pub enum XAxis {
    /// A numeric axis with this label.
    Numeric(String),
    /// Categories at 0, 1, ..., labelled in order; the axis label is the first field.
    Categories(String, Vec<String>),
}

/// One stacked bar chart: a bar per category, each made of layers stacked in order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StackedBars {
    /// Bar labels under the axis.
    pub categories: Vec<String>,
    /// (legend label, colour, one height per category), bottom layer first.
    pub layers: Vec<(String, [u8; 3], Vec<f64>)>,
}

fn y_range(lo: f64, hi: f64, from_zero: bool) -> (f64, f64) {
    let (mut lo, mut hi) = if lo.is_finite() && hi.is_finite() {
        (lo, hi)
    } else {
        (0.0, 1.0)
    };
    if from_zero {
        lo = lo.min(0.0);
    }
    if hi - lo <= f64::EPSILON * hi.abs().max(1.0) {
        hi = lo + if lo.abs() > 0.0 { lo.abs() } else { 1.0 };
    }
    let pad = 0.06 * (hi - lo);
    (
        if from_zero && lo >= 0.0 {
            0.0
        } else {
            lo - pad
        },
        hi + pad,
    )
}

fn label_of(v: f64, span: f64) -> String {
    let step = nice_number(span / 10.0, true);
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    format!("{v:.decimals$}")
}

/// Means with error bars (a plot of UCS against grain-size series, say): one colour per series,
/// categories or a numeric horizontal axis. Written as a 1200 x 800 PNG, atomically.
pub fn error_bars(
    path: &Path,
    title: &str,
    x_axis: &XAxis,
    y_label: &str,
    series: &[ErrorSeries],
) -> Result<(), ReportError> {
    for s in series {
        if s.x.len() != s.mean.len() || s.x.len() != s.err.len() {
            return Err(ReportError::mismatch(
                path,
                format!("mean and err of series '{}'", s.label),
                s.x.len(),
                s.mean.len().min(s.err.len()),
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
    for s in series {
        for k in 0..s.x.len() {
            let (x, m) = (s.x[k], s.mean[k]);
            if !(x.is_finite() && m.is_finite()) {
                continue;
            }
            let e = if s.err[k].is_finite() {
                s.err[k].abs()
            } else {
                0.0
            };
            xlo = xlo.min(x);
            xhi = xhi.max(x);
            ylo = ylo.min(m - e);
            yhi = yhi.max(m + e);
        }
    }
    let (xr, n_cat) = match x_axis {
        XAxis::Categories(_, c) => ((-0.5, c.len().max(1) as f64 - 0.5), c.len()),
        XAxis::Numeric(_) => {
            if xlo.is_finite() {
                let span = (xhi - xlo).max(xhi.abs() * 0.1).max(1e-9);
                ((xlo - 0.08 * span, xhi + 0.08 * span), 0)
            } else {
                ((0.0, 1.0), 0)
            }
        }
    };
    let yr = y_range(ylo, yhi, true);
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
        let (x_desc, cats): (&str, &[String]) = match x_axis {
            XAxis::Categories(l, c) => (l, c),
            XAxis::Numeric(l) => (l, &[]),
        };
        let x_fmt = |v: &f64| {
            if n_cat > 0 {
                let k = v.round();
                if (v - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < n_cat {
                    cats[k as usize].clone()
                } else {
                    String::new()
                }
            } else {
                label_of(*v, xr.1 - xr.0)
            }
        };
        let y_fmt = |v: &f64| label_of(*v, yr.1 - yr.0);
        let mut mesh = chart.configure_mesh();
        mesh.x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .x_desc(x_desc)
            .y_desc(y_label)
            .axis_desc_style((FONT, 22))
            .label_style((FONT, 17))
            .y_labels(10)
            .bold_line_style(RGBColor(215, 215, 215))
            .light_line_style(RGBColor(240, 240, 240))
            .axis_style(BLACK);
        if n_cat > 0 {
            mesh.x_labels(n_cat + 1).disable_x_mesh();
        } else {
            mesh.x_labels(10);
        }
        mesh.draw().map_err(plot_err(path))?;
        let cap = if n_cat > 0 {
            0.08
        } else {
            0.01 * (xr.1 - xr.0)
        };
        let offsets = series.len().max(1) as f64;
        for (i, s) in series.iter().enumerate() {
            let [r, g, b] = PALETTE[i % PALETTE.len()];
            let colour = RGBColor(r, g, b);
            let style = ShapeStyle::from(colour).stroke_width(2);
            // series side by side within a category, so their bars do not hide each other
            let dx = if n_cat > 0 {
                (i as f64 - (offsets - 1.0) / 2.0) * 0.12
            } else {
                0.0
            };
            let pts: Vec<(f64, f64, f64)> = (0..s.x.len())
                .filter(|&k| s.x[k].is_finite() && s.mean[k].is_finite())
                .map(|k| {
                    (
                        s.x[k] + dx,
                        s.mean[k],
                        if s.err[k].is_finite() {
                            s.err[k].abs()
                        } else {
                            0.0
                        },
                    )
                })
                .collect();
            if s.line && pts.len() > 1 {
                chart
                    .draw_series(LineSeries::new(pts.iter().map(|p| (p.0, p.1)), style))
                    .map_err(plot_err(path))?;
            }
            for &(x, m, e) in &pts {
                if e > 0.0 {
                    chart
                        .draw_series([
                            PathElement::new([(x, m - e), (x, m + e)], style),
                            PathElement::new([(x - cap, m - e), (x + cap, m - e)], style),
                            PathElement::new([(x - cap, m + e), (x + cap, m + e)], style),
                        ])
                        .map_err(plot_err(path))?;
                }
            }
            let anno = chart
                .draw_series(
                    pts.iter()
                        .map(|&(x, m, _)| Circle::new((x, m), 6, colour.filled())),
                )
                .map_err(plot_err(path))?;
            if !s.label.is_empty() {
                anno.label(s.label.as_str()).legend(move |(x, y)| {
                    EmptyElement::at((x, y))
                        + PathElement::new([(-2, 0), (24, 0)], style)
                        + Circle::new((11, 0), 5, colour.filled())
                });
            }
        }
        if series.iter().any(|s| !s.label.is_empty()) {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerRight)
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

/// Stacked bars (crack types per case and test, say): one bar per category, its layers
/// stacked bottom up. Written as a 1200 x 800 PNG, atomically.
pub fn stacked_bars(
    path: &Path,
    title: &str,
    y_label: &str,
    bars: &StackedBars,
) -> Result<(), ReportError> {
    let n = bars.categories.len();
    for (label, _, h) in &bars.layers {
        if h.len() != n {
            return Err(ReportError::mismatch(
                path,
                format!("layer '{label}'"),
                n,
                h.len(),
            ));
        }
    }
    ensure_fonts();
    let top = (0..n)
        .map(|k| {
            bars.layers
                .iter()
                .map(|l| l.2[k])
                .filter(|v| v.is_finite() && *v > 0.0)
                .sum::<f64>()
        })
        .fold(0.0f64, f64::max);
    let yr = y_range(0.0, if top > 0.0 { top * 1.25 } else { 1.0 }, true);
    let xr = (-0.5, n.max(1) as f64 - 0.5);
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
        let cats = &bars.categories;
        let x_fmt = |v: &f64| {
            let k = v.round();
            if (v - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < n {
                cats[k as usize].clone()
            } else {
                String::new()
            }
        };
        let y_fmt = |v: &f64| label_of(*v, yr.1 - yr.0);
        chart
            .configure_mesh()
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .y_desc(y_label)
            .axis_desc_style((FONT, 22))
            .label_style((FONT, if n > 12 { 13 } else { 17 }))
            .x_labels(n + 1)
            .y_labels(10)
            .disable_x_mesh()
            .bold_line_style(RGBColor(215, 215, 215))
            .light_line_style(RGBColor(240, 240, 240))
            .axis_style(BLACK)
            .draw()
            .map_err(plot_err(path))?;
        let mut base = vec![0.0f64; n];
        for (label, [r, g, b], h) in &bars.layers {
            let colour = RGBColor(*r, *g, *b);
            let rects: Vec<Rectangle<(f64, f64)>> = (0..n)
                .filter(|&k| h[k].is_finite() && h[k] > 0.0)
                .map(|k| {
                    let y0 = base[k];
                    base[k] += h[k];
                    Rectangle::new(
                        [(k as f64 - 0.35, y0), (k as f64 + 0.35, base[k])],
                        colour.filled(),
                    )
                })
                .collect();
            chart
                .draw_series(rects)
                .map_err(plot_err(path))?
                .label(label.as_str())
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 7), (x + 22, y + 7)], colour.filled())
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .margin(14)
            .label_font((FONT, 18))
            .background_style(WHITE.mix(0.9))
            .border_style(RGBColor(120, 120, 120))
            .draw()
            .map_err(plot_err(path))?;
        root.present().map_err(plot_err(path))?;
    }
    img.save_png(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plots::test_png::{decode, has_colour};
    use crate::test_util::TestDir;

    #[test]
    fn error_bars_and_stacked_bars_draw_their_colours() {
        let d = TestDir::new("bars");
        let p = d.path().join("e.png");
        let s = ErrorSeries {
            label: "model".into(),
            x: vec![0.0, 1.0, 2.0],
            mean: vec![140.0, 150.0, f64::NAN],
            err: vec![5.0, 0.0, 1.0],
            line: true,
        };
        let axis = XAxis::Categories("series".into(), vec!["A".into(), "B".into(), "C".into()]);
        error_bars(&p, "UCS", &axis, "UCS (MPa)", &[s]).unwrap();
        let (w, h, rgb) = decode(&p);
        assert_eq!((w, h), (1200, 800));
        assert!(has_colour(&rgb, PALETTE[0], 10));
        let p = d.path().join("s.png");
        let bars = StackedBars {
            categories: vec!["A ucs".into(), "A bts".into()],
            layers: vec![
                ("t".into(), [200, 30, 30], vec![10.0, 3.0]),
                ("s".into(), [30, 30, 200], vec![5.0, 0.0]),
            ],
        };
        stacked_bars(&p, "cracks", "cracks", &bars).unwrap();
        let (_, _, rgb) = decode(&p);
        assert!(has_colour(&rgb, [200, 30, 30], 4) && has_colour(&rgb, [30, 30, 200], 4));
        let bad = StackedBars {
            categories: vec!["A".into()],
            layers: vec![("t".into(), [0, 0, 0], vec![])],
        };
        assert!(stacked_bars(&p, "", "", &bad).is_err());
    }
}
