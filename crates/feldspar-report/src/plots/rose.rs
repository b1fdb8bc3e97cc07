//! Rose diagrams of crack-trace orientations.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontStyle;

use super::text::TextBackend;
use super::{ensure_fonts, nice_number, plot_err, Image, FONT};
use crate::ReportError;

/// One rose diagram: axial orientation data binned and drawn half-symmetric.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Rose {
    /// Panel title; the number of cracks is appended as `(n = N)`.
    pub title: String,
    /// Trace angles in degrees anticlockwise from +x. Axial data: values are
    /// reduced into `[0, 180)`; non-finite values are ignored (and not counted).
    pub angles_deg: Vec<f64>,
    /// Bin width in degrees, in `(0, 180]`; rounded so that a whole number of
    /// bins fills 180°.
    pub bin_deg: f64,
    /// Fill colour of the petals.
    pub colour: [u8; 3],
}

/// Size of one panel in pixels.
const PANEL_W: u32 = 560;
const PANEL_H: u32 = 600;
const TITLE_H: i32 = 52;

/// Writes rose diagrams as one PNG: one panel per rose, in a row for up to
/// three roses, a 2 x 2 grid for four, and rows of three beyond.
///
/// Each bin of width `bin_deg` is drawn as a petal at `theta` and at
/// `theta + 180°` (axial data), with radius proportional to its count;
/// rings mark counts. Angles run anticlockwise from the horizontal (0° to
/// the right, 90° up). An empty rose is drawn with its rings and the words
/// "no cracks". `roses` must not be empty.
pub fn rose_diagrams(path: &Path, roses: &[Rose]) -> Result<(), ReportError> {
    if roses.is_empty() {
        return Err(ReportError::invalid(path, "no rose diagrams given"));
    }
    for (i, r) in roses.iter().enumerate() {
        if !(r.bin_deg.is_finite() && r.bin_deg > 0.0 && r.bin_deg <= 180.0) {
            return Err(ReportError::invalid(
                path,
                format!(
                    "rose {i} ('{}'): bin width {} deg is not in (0, 180]",
                    r.title, r.bin_deg
                ),
            ));
        }
    }
    ensure_fonts();

    let n = roses.len();
    let cols = if n == 4 { 2 } else { n.min(3) };
    let rows = n.div_ceil(cols);
    let width = PANEL_W * cols as u32;
    let height = PANEL_H * rows as u32;
    let mut img = Image::new(path, width, height)?;
    {
        let root = TextBackend(BitMapBackend::with_buffer(&mut img.rgb, (width, height)))
            .into_drawing_area();
        root.fill(&WHITE).map_err(plot_err(path))?;
        let panels = root.split_evenly((rows, cols));
        for (rose, area) in roses.iter().zip(&panels) {
            draw_rose(path, area, rose)?;
        }
        root.present().map_err(plot_err(path))?;
    }
    img.save_png(path)
}

/// Bin counts over `[0, 180)` and the number of finite angles.
fn bin_counts(angles: &[f64], nbins: usize) -> (Vec<usize>, usize) {
    let width = 180.0 / nbins as f64;
    let mut counts = vec![0usize; nbins];
    let mut total = 0;
    for &a in angles.iter().filter(|a| a.is_finite()) {
        let a = a.rem_euclid(180.0);
        let k = ((a / width).floor() as usize).min(nbins - 1);
        counts[k] += 1;
        total += 1;
    }
    (counts, total)
}

fn draw_rose(
    path: &Path,
    area: &DrawingArea<TextBackend<'_>, Shift>,
    rose: &Rose,
) -> Result<(), ReportError> {
    let nbins = ((180.0 / rose.bin_deg).round() as usize).max(1);
    let bin = 180.0 / nbins as f64;
    let (counts, total) = bin_counts(&rose.angles_deg, nbins);
    let max = counts.iter().copied().max().unwrap_or(0);

    let cx = PANEL_W as i32 / 2;
    let cy = TITLE_H + (PANEL_H as i32 - TITLE_H) / 2 - 8;
    let big_r = f64::from(PANEL_W.min(PANEL_H - TITLE_H as u32)) / 2.0 - 58.0;
    let at = |r: f64, deg: f64| -> (i32, i32) {
        let t = deg.to_radians();
        (
            cx + (r * t.cos()).round() as i32,
            cy - (r * t.sin()).round() as i32,
        )
    };
    let grey = RGBColor(200, 200, 200);
    let dark = RGBColor(70, 70, 70);

    // Title.
    let title = if rose.title.is_empty() {
        format!("n = {total}")
    } else {
        format!("{} (n = {total})", rose.title)
    };
    area.draw(&Text::new(
        title,
        (cx, 16),
        (FONT, 22)
            .into_font()
            .style(FontStyle::Bold)
            .color(&BLACK)
            .pos(Pos::new(HPos::Center, VPos::Top)),
    ))
    .map_err(plot_err(path))?;

    // Count scale: at most about four rings of a nice step (whole cracks).
    let step = nice_number(max as f64 / 4.0, false).max(1.0);
    let n_rings = ((max as f64 / step).ceil() as usize).max(1);
    let outer = n_rings as f64 * step;

    // Grid: spokes every 30 degrees, count rings.
    for k in 0..12 {
        let deg = f64::from(k) * 30.0;
        area.draw(&PathElement::new([(cx, cy), at(big_r, deg)], grey))
            .map_err(plot_err(path))?;
    }
    for k in 1..=n_rings {
        let rr = big_r * k as f64 / n_rings as f64;
        area.draw(&Circle::new((cx, cy), rr.round() as i32, grey))
            .map_err(plot_err(path))?;
    }

    // Petals at theta and theta + 180.
    let [r, g, b] = rose.colour;
    let fill = RGBColor(r, g, b);
    let edge = RGBColor(
        (f64::from(r) * 0.55) as u8,
        (f64::from(g) * 0.55) as u8,
        (f64::from(b) * 0.55) as u8,
    );
    for (k, &c) in counts.iter().enumerate() {
        if c == 0 {
            continue;
        }
        let rr = big_r * c as f64 / outer;
        for half in [0.0, 180.0] {
            let a0 = half + k as f64 * bin;
            let steps = (bin.ceil() as usize).max(2);
            let mut pts = vec![(cx, cy)];
            pts.extend((0..=steps).map(|s| at(rr, a0 + bin * s as f64 / steps as f64)));
            area.draw(&Polygon::new(pts.clone(), fill.filled()))
                .map_err(plot_err(path))?;
            pts.push((cx, cy));
            area.draw(&PathElement::new(pts, edge))
                .map_err(plot_err(path))?;
        }
    }

    // Outer circle and angle labels on the upper half.
    area.draw(&Circle::new(
        (cx, cy),
        big_r.round() as i32,
        ShapeStyle::from(dark).stroke_width(2),
    ))
    .map_err(plot_err(path))?;
    let label_font = (FONT, 16).into_font().color(&dark);
    for k in 0..=6 {
        let deg = f64::from(k) * 30.0;
        let (x, y) = at(big_r + 8.0, deg);
        let h = match k {
            0 => HPos::Left,
            6 => HPos::Right,
            3 => HPos::Center,
            1 | 2 => HPos::Left,
            _ => HPos::Right,
        };
        let v = if k == 0 || k == 6 {
            VPos::Center
        } else {
            VPos::Bottom
        };
        area.draw(&Text::new(
            format!("{deg}°"),
            (x, y),
            label_font.clone().pos(Pos::new(h, v)),
        ))
        .map_err(plot_err(path))?;
    }

    if total == 0 {
        boxed_text(
            path,
            area,
            "no cracks",
            (cx, cy),
            24,
            RGBColor(110, 110, 110),
        )?;
    } else {
        // Ring counts along the emptiest direction of the lower half, away
        // from the horizontal (where the angle labels are).
        let mid = |k: usize| (k as f64 + 0.5) * bin;
        // A bin's own count weighs double; neighbours (axially wrapped) count too.
        let score =
            |k: usize| 2 * counts[k] + counts[(k + nbins - 1) % nbins] + counts[(k + 1) % nbins];
        let kmin = (0..nbins)
            .filter(|&k| (20.0..=160.0).contains(&mid(k)))
            .min_by(|&a, &b| {
                (score(a), (mid(a) - 150.0).abs())
                    .partial_cmp(&(score(b), (mid(b) - 150.0).abs()))
                    .unwrap_or(std::cmp::Ordering::Equal)
            });
        let deg = 180.0 + kmin.map_or(150.0, mid);
        for k in 1..=n_rings {
            let rr = big_r * k as f64 / n_rings as f64;
            let label = format!("{}", (k as f64 * step).round());
            boxed_text(path, area, &label, at(rr, deg), 14, dark)?;
        }
    }

    let footer = format!("trace angle anticlockwise from horizontal, {bin}° bins");
    area.draw(&Text::new(
        footer,
        (cx, PANEL_H as i32 - 12),
        (FONT, 14)
            .into_font()
            .color(&RGBColor(110, 110, 110))
            .pos(Pos::new(HPos::Center, VPos::Bottom)),
    ))
    .map_err(plot_err(path))?;
    Ok(())
}

/// Centred text on a translucent white box, legible over petals and grid.
fn boxed_text(
    path: &Path,
    area: &DrawingArea<TextBackend<'_>, Shift>,
    text: &str,
    (x, y): (i32, i32),
    size: u32,
    colour: RGBColor,
) -> Result<(), ReportError> {
    let style = TextStyle::from((FONT, f64::from(size)).into_font())
        .color(&colour)
        .pos(Pos::new(HPos::Center, VPos::Center));
    let (w, h) = area
        .estimate_text_size(text, &style)
        .map_err(plot_err(path))?;
    let (hw, hh) = (w as i32 / 2 + 4, h as i32 / 2 + 3);
    area.draw(&Rectangle::new(
        [(x - hw, y - hh), (x + hw, y + hh)],
        WHITE.mix(0.8).filled(),
    ))
    .map_err(plot_err(path))?;
    area.draw(&Text::new(text, (x, y), style))
        .map_err(plot_err(path))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::colours;
    use crate::plots::test_png::{decode, has_colour};
    use crate::test_util::TestDir;

    #[test]
    fn binning_is_axial_and_counts_finite_values() {
        let (c, n) = bin_counts(&[0.0, 5.0, 179.9, 180.0, 190.0, -10.0, f64::NAN], 18);
        assert_eq!(n, 6);
        assert_eq!(c[0], 3); // 0, 5, 180 -> 0
        assert_eq!(c[17], 2); // 179.9, -10 -> 170
        assert_eq!(c[1], 1); // 190 -> 10
    }

    #[test]
    fn four_roses_in_a_grid_with_an_empty_one() {
        let dir = TestDir::new("plot_rose");
        let p = dir.path().join("rose.png");
        let spread = |centre: f64, n: usize| -> Vec<f64> {
            (0..n)
                .map(|i| centre + 25.0 * ((i as f64 * 0.618).fract() - 0.5) * 2.0)
                .collect()
        };
        let roses = [
            Rose {
                title: "intragrain tensile".into(),
                angles_deg: spread(90.0, 400),
                bin_deg: 10.0,
                colour: colours::INTRAGRAIN_TENSILE,
            },
            Rose {
                title: "intragrain shear".into(),
                angles_deg: spread(60.0, 50),
                bin_deg: 10.0,
                colour: colours::INTRAGRAIN_SHEAR,
            },
            Rose {
                title: "intergrain tensile".into(),
                angles_deg: spread(100.0, 120),
                bin_deg: 15.0,
                colour: colours::INTERGRAIN_TENSILE,
            },
            Rose {
                title: "intergrain shear".into(),
                angles_deg: vec![],
                bin_deg: 10.0,
                colour: colours::INTERGRAIN_SHEAR,
            },
        ];
        rose_diagrams(&p, &roses).unwrap();
        let (w, h, rgb) = decode(&p);
        assert_eq!((w, h), (2 * PANEL_W, 2 * PANEL_H));
        assert!(has_colour(&rgb, colours::INTRAGRAIN_TENSILE, 0));
        assert!(has_colour(&rgb, colours::INTERGRAIN_TENSILE, 0));

        let p1 = dir.path().join("one.png");
        rose_diagrams(&p1, &roses[..1]).unwrap();
        assert_eq!(decode(&p1).0, PANEL_W);
    }

    #[test]
    fn bad_input_is_rejected() {
        let dir = TestDir::new("plot_rose_err");
        let p = dir.path().join("bad.png");
        assert!(rose_diagrams(&p, &[]).is_err());
        let r = Rose {
            title: "x".into(),
            angles_deg: vec![1.0],
            bin_deg: 0.0,
            colour: [0, 0, 0],
        };
        let e = rose_diagrams(&p, &[r]).unwrap_err();
        assert!(matches!(e, ReportError::InvalidInput { .. }));
        assert!(!p.exists());
    }
}
