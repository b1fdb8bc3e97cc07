//! Mineral maps: particles coloured by mineral, grain boundaries, cracks,
//! a legend and a scale bar.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::raster::{Clip, Raster};
use super::text::{text_size, TextBackend};
use super::{colours, ensure_fonts, nice_number, plot_err, Image, FONT};
use crate::ReportError;
use plotters::style::FontStyle;

/// Long side of the map area in pixels used by [`mineral_map`].
pub const DEFAULT_MAP_LONG_SIDE_PX: u32 = 1000;

/// A crack drawn as a straight trace.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crack2 {
    /// Centre of the trace (m).
    pub centre: [f64; 2],
    /// Half the trace length (m).
    pub half_length: f64,
    /// Trace direction, radians anticlockwise from +x.
    pub angle_rad: f64,
    /// Colour, e.g. one of the crack colours in [`colours`].
    pub colour: [u8; 3],
}

/// Everything a mineral map shows. Coordinates are in metres with `y` up.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MineralMap {
    /// Region shown: `[xmin, ymin, xmax, ymax]` (m); drawn with a frame.
    pub bounds: [f64; 4],
    /// Particles as `(centre, radius, colour)`; drawn first, as filled discs.
    pub particles: Vec<([f64; 2], f64, [u8; 3])>,
    /// Grain-boundary segments, drawn as thin dark lines over the particles.
    pub boundaries: Vec<[[f64; 2]; 2]>,
    /// Cracks, drawn last as thicker coloured traces.
    pub cracks: Vec<Crack2>,
    /// Legend entries `(text, colour)` listed beside the map (none: no legend).
    pub legend: Vec<(String, [u8; 3])>,
}

/// Writes a mineral map PNG whose map area is [`DEFAULT_MAP_LONG_SIDE_PX`]
/// pixels on its long side. See [`mineral_map_sized`].
pub fn mineral_map(path: &Path, map: &MineralMap) -> Result<(), ReportError> {
    mineral_map_sized(path, map, DEFAULT_MAP_LONG_SIDE_PX)
}

/// Writes a mineral map PNG whose map area is `long_side_px` pixels
/// (64..=16000) along the longer side of `map.bounds`, with the true aspect
/// ratio, a legend on the right and a scale bar below.
///
/// Particles, boundaries and cracks are rasterised directly into the image
/// with anti-aliasing (tens of thousands of particles take milliseconds);
/// anything outside `bounds` is clipped, and entries with non-finite
/// coordinates or non-positive sizes are skipped. Line widths grow with
/// `long_side_px` so maps look alike at any size.
pub fn mineral_map_sized(
    path: &Path,
    map: &MineralMap,
    long_side_px: u32,
) -> Result<(), ReportError> {
    let [x0, y0, x1, y1] = map.bounds;
    if !map.bounds.iter().all(|v| v.is_finite()) || x1 <= x0 || y1 <= y0 {
        return Err(ReportError::invalid(
            path,
            format!(
                "map bounds {:?} must be finite with xmax > xmin and ymax > ymin",
                map.bounds
            ),
        ));
    }
    if !(64..=16_000).contains(&long_side_px) {
        return Err(ReportError::invalid(
            path,
            format!("long side of {long_side_px} px is out of range (64..=16000)"),
        ));
    }
    ensure_fonts();

    let long = f64::from(long_side_px);
    let scale = long / (x1 - x0).max(y1 - y0); // px per m
    let map_w = (((x1 - x0) * scale).round() as u32).max(1);
    let map_h = (((y1 - y0) * scale).round() as u32).max(1);
    let k = (long / 1000.0).max(0.5); // size factor for strokes and text
    let font_px = (18.0 * k).clamp(14.0, 40.0);
    let margin = (24.0 * k).round() as u32;
    let scalebar_h = (font_px * 3.0).round() as u32;
    let row_h = (font_px * 1.6).round() as u32;
    let swatch = (font_px * 1.1).round() as u32;

    let text_w = max_text_width(map.legend.iter().map(|(s, _)| s.as_str()), font_px);
    let legend_w = if map.legend.is_empty() {
        0
    } else {
        margin + swatch + (font_px * 0.6) as u32 + text_w + margin / 2
    };
    let legend_h = row_h * map.legend.len() as u32;
    let width = margin + map_w + legend_w + margin;
    let height = margin + map_h.max(legend_h) + scalebar_h + margin;
    let mut img = Image::new(path, width, height)?;

    // Map area origin in pixels, and world -> pixel transform (y flipped).
    let (ox, oy) = (f64::from(margin), f64::from(margin));
    let to_px = |p: [f64; 2]| [ox + (p[0] - x0) * scale, oy + (y1 - p[1]) * scale];
    {
        let clip = Clip {
            x0: i64::from(margin),
            y0: i64::from(margin),
            x1: i64::from(margin + map_w),
            y1: i64::from(margin + map_h),
        };
        let mut r = Raster::new(&mut img.rgb, width, height, clip);
        for &(c, rad, col) in &map.particles {
            let [px, py] = to_px(c);
            r.fill_disc(px, py, rad * scale, col);
        }
        let bw = 0.5 * k.max(1.0);
        for seg in &map.boundaries {
            r.stroke_segment(to_px(seg[0]), to_px(seg[1]), bw, colours::GRAIN_BOUNDARY);
        }
        let cw = 1.1 * k.max(1.0);
        for c in &map.cracks {
            if !(c.half_length.is_finite() && c.half_length > 0.0 && c.angle_rad.is_finite()) {
                continue;
            }
            let (s, co) = c.angle_rad.sin_cos();
            let d = [c.half_length * co, c.half_length * s];
            let a = [c.centre[0] - d[0], c.centre[1] - d[1]];
            let b = [c.centre[0] + d[0], c.centre[1] + d[1]];
            r.stroke_segment(to_px(a), to_px(b), cw, c.colour);
        }
    }

    {
        let root = TextBackend(BitMapBackend::with_buffer(&mut img.rgb, (width, height)))
            .into_drawing_area();
        let m = margin as i32;
        let frame = ShapeStyle::from(BLACK).stroke_width(1);
        root.draw(&Rectangle::new(
            [(m - 1, m - 1), (m + map_w as i32, m + map_h as i32)],
            frame,
        ))
        .map_err(plot_err(path))?;

        // Scale bar: a nice length near a fifth of the width, at most 40 %.
        let width_m = x1 - x0;
        let mut bar_m = nice_number(width_m / 5.0, true);
        if bar_m > 0.4 * width_m {
            bar_m = nice_number(width_m / 10.0, true);
        }
        let bar_px = (bar_m * scale).round() as i32;
        let bar_y = m + map_h as i32 + (font_px * 1.2) as i32;
        let bar_t = (4.0 * k).round().max(3.0) as i32;
        root.draw(&Rectangle::new(
            [
                (m, bar_y - bar_t / 2),
                (m + bar_px, bar_y + bar_t - bar_t / 2),
            ],
            BLACK.filled(),
        ))
        .map_err(plot_err(path))?;
        for xt in [m, m + bar_px] {
            root.draw(&PathElement::new(
                [(xt, bar_y - 2 * bar_t), (xt, bar_y + 2 * bar_t)],
                ShapeStyle::from(BLACK).stroke_width((k.round() as u32).max(1)),
            ))
            .map_err(plot_err(path))?;
        }
        let label_style = (FONT, font_px)
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Left, VPos::Center));
        root.draw(&Text::new(
            length_label(bar_m),
            (m + bar_px + (font_px * 0.7) as i32, bar_y),
            label_style.clone(),
        ))
        .map_err(plot_err(path))?;

        // Legend.
        let lx = m + map_w as i32 + m;
        for (i, (text, col)) in map.legend.iter().enumerate() {
            let cy = m + (i as u32 * row_h + row_h / 2) as i32;
            let s = swatch as i32;
            let [r, g, b] = *col;
            root.draw(&Rectangle::new(
                [(lx, cy - s / 2), (lx + s, cy + s - s / 2)],
                RGBColor(r, g, b).filled(),
            ))
            .map_err(plot_err(path))?;
            root.draw(&Rectangle::new(
                [(lx, cy - s / 2), (lx + s, cy + s - s / 2)],
                ShapeStyle::from(RGBColor(60, 60, 60)).stroke_width(1),
            ))
            .map_err(plot_err(path))?;
            root.draw(&Text::new(
                text.as_str(),
                (lx + s + (font_px * 0.6) as i32, cy),
                label_style.clone(),
            ))
            .map_err(plot_err(path))?;
        }
        root.present().map_err(plot_err(path))?;
    }
    img.save_png(path)
}

/// Widest rendered width among `texts` at `font_px`, in pixels.
fn max_text_width<'a>(texts: impl Iterator<Item = &'a str>, font_px: f64) -> u32 {
    texts
        .map(|t| text_size(t, font_px, FontStyle::Normal).0)
        .max()
        .unwrap_or(0)
}

/// "10 mm", "0.5 mm", "200 µm", "2 m" for a length in metres.
fn length_label(m: f64) -> String {
    let (v, unit) = if m >= 1.0 {
        (m, "m")
    } else if m >= 1e-3 {
        (m * 1e3, "mm")
    } else {
        (m * 1e6, "µm")
    };
    let v = (v * 1e6).round() / 1e6;
    format!("{v} {unit}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plots::test_png::{decode, has_colour};
    use crate::test_util::TestDir;

    /// A hexagonally packed specimen of `nx * ny` particles with Voronoi-like
    /// "grains" from a few seeds, boundaries between differing grains, and a
    /// band of cracks.
    pub(crate) fn synthetic_map(nx: usize, ny: usize) -> MineralMap {
        let r = 0.5e-3;
        let width = nx as f64 * 2.0 * r;
        let height = ny as f64 * 2.0 * r * 0.866;
        let minerals = [
            colours::ALKALI_FELDSPAR,
            colours::QUARTZ,
            colours::PLAGIOCLASE,
            colours::BIOTITE,
        ];
        // Deterministic pseudo-random grain seeds.
        let mut state = 12345u64;
        let mut rnd = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let seeds: Vec<([f64; 2], usize)> = (0..(nx * ny / 120).max(8))
            .map(|_| ([rnd() * width, rnd() * height], (rnd() * 4.0) as usize % 4))
            .collect();
        let grain_of = |p: [f64; 2]| {
            let mut best = (f64::INFINITY, 0);
            for (i, (s, _)) in seeds.iter().enumerate() {
                let d = (s[0] - p[0]).powi(2) + (s[1] - p[1]).powi(2);
                if d < best.0 {
                    best = (d, i);
                }
            }
            best.1
        };
        let mut particles = Vec::with_capacity(nx * ny);
        let mut grain = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                let off = if j % 2 == 1 { r } else { 0.0 };
                let c = [r + off + i as f64 * 2.0 * r, r + j as f64 * 2.0 * r * 0.866];
                let g = grain_of(c);
                grain.push(g);
                let rad = r * (0.8 + 0.18 * rnd());
                particles.push((c, rad, minerals[seeds[g].1]));
            }
        }
        let mut boundaries = Vec::new();
        let mut cracks = Vec::new();
        let idx = |i: usize, j: usize| j * nx + i;
        for j in 0..ny {
            for i in 0..nx {
                let a = idx(i, j);
                let mut nbrs = vec![];
                if i + 1 < nx {
                    nbrs.push(idx(i + 1, j));
                }
                if j + 1 < ny {
                    nbrs.push(idx(i, j + 1));
                    let k = if j % 2 == 1 { i + 1 } else { i.wrapping_sub(1) };
                    if k < nx {
                        nbrs.push(idx(k, j + 1));
                    }
                }
                for b in nbrs {
                    let (pa, pb) = (particles[a].0, particles[b].0);
                    let mid = [(pa[0] + pb[0]) / 2.0, (pa[1] + pb[1]) / 2.0];
                    let n = [pb[0] - pa[0], pb[1] - pa[1]];
                    let l = (n[0] * n[0] + n[1] * n[1]).sqrt();
                    let t = [-n[1] / l * r * 0.6, n[0] / l * r * 0.6];
                    let inter = grain[a] != grain[b];
                    if inter {
                        boundaries.push([
                            [mid[0] - t[0], mid[1] - t[1]],
                            [mid[0] + t[0], mid[1] + t[1]],
                        ]);
                    }
                    // A diagonal shear band of cracks.
                    let band = (mid[1] - (0.2 * height + 0.9 * mid[0])).abs() < 4.0 * r;
                    if band && rnd() < 0.5 {
                        let shear = rnd() < 0.3;
                        let colour = match (inter, shear) {
                            (false, false) => colours::INTRAGRAIN_TENSILE,
                            (false, true) => colours::INTRAGRAIN_SHEAR,
                            (true, false) => colours::INTERGRAIN_TENSILE,
                            (true, true) => colours::INTERGRAIN_SHEAR,
                        };
                        cracks.push(Crack2 {
                            centre: mid,
                            half_length: r * 0.9,
                            angle_rad: n[1].atan2(n[0]) + std::f64::consts::FRAC_PI_2,
                            colour,
                        });
                    }
                }
            }
        }
        let mut legend: Vec<(String, [u8; 3])> = colours::MINERALS[..4]
            .iter()
            .map(|(n, c)| (n.to_string(), *c))
            .collect();
        legend.extend(
            colours::CRACK_TYPES
                .iter()
                .map(|(n, c)| (format!("{n} crack"), *c)),
        );
        MineralMap {
            bounds: [0.0, 0.0, width + r, height + r],
            particles,
            boundaries,
            cracks,
            legend,
        }
    }

    #[test]
    fn mineral_map_writes_png_with_true_aspect() {
        let dir = TestDir::new("plot_map");
        let p = dir.path().join("map.png");
        let map = synthetic_map(60, 110);
        mineral_map_sized(&p, &map, 600).unwrap();
        let (w, h, rgb) = decode(&p);
        let [x0, y0, x1, y1] = map.bounds;
        let map_w = ((x1 - x0) * 600.0 / (y1 - y0)).round() as u32;
        assert!(h > 600 && h < 800, "{h}");
        assert!(w > map_w + 48, "{w}");
        for c in [
            colours::QUARTZ,
            colours::ALKALI_FELDSPAR,
            colours::INTRAGRAIN_TENSILE,
            colours::INTERGRAIN_TENSILE,
        ] {
            assert!(has_colour(&rgb, c, 2), "missing {c:?}");
        }
    }

    #[test]
    fn invalid_bounds_and_sizes_are_errors() {
        let dir = TestDir::new("plot_map_err");
        let p = dir.path().join("bad.png");
        let mut map = MineralMap {
            bounds: [0.0, 0.0, 0.0, 1.0],
            ..Default::default()
        };
        assert!(matches!(
            mineral_map(&p, &map),
            Err(ReportError::InvalidInput { .. })
        ));
        map.bounds = [0.0, 0.0, 1.0, f64::NAN];
        assert!(mineral_map(&p, &map).is_err());
        map.bounds = [0.0, 0.0, 1.0, 1.0];
        assert!(mineral_map_sized(&p, &map, 10).is_err());
        assert!(!p.exists());
        // An empty map is fine.
        mineral_map(&p, &map).unwrap();
        decode(&p);
    }

    #[test]
    fn sixty_thousand_particles_are_fast() {
        let dir = TestDir::new("plot_map_big");
        let p = dir.path().join("big.png");
        let map = synthetic_map(175, 345);
        assert!(map.particles.len() >= 60_000);
        let t = std::time::Instant::now();
        mineral_map(&p, &map).unwrap();
        let dt = t.elapsed();
        eprintln!(
            "mineral map: {} particles, {} boundaries, {} cracks in {dt:?}",
            map.particles.len(),
            map.boundaries.len(),
            map.cracks.len()
        );
        decode(&p);

        // The rasterisation alone (no legend, no PNG encoding).
        let (w, h) = (600u32, 1000u32);
        let mut rgb = vec![255u8; (w * h * 3) as usize];
        let clip = Clip {
            x0: 0,
            y0: 0,
            x1: 600,
            y1: 1000,
        };
        let s = 1000.0 / map.bounds[3];
        let t = std::time::Instant::now();
        let mut r = Raster::new(&mut rgb, w, h, clip);
        for &(c, rad, col) in &map.particles {
            r.fill_disc(c[0] * s, 1000.0 - c[1] * s, rad * s, col);
        }
        eprintln!("raster of {} discs: {:?}", map.particles.len(), t.elapsed());
    }

    #[test]
    fn length_labels() {
        assert_eq!(length_label(0.01), "10 mm");
        assert_eq!(length_label(0.0005), "500 µm");
        assert_eq!(length_label(2.0), "2 m");
        assert_eq!(length_label(0.002), "2 mm");
    }
}
