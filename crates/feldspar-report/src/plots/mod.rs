//! PNG figures: stress–strain curves, general line plots, mineral maps,
//! crack-orientation rose diagrams, and a study's error-bar and stacked-bar charts.
//!
//! Everything is rendered into an in-memory RGB buffer (plotters' bitmap
//! backend plus, for the mineral map, a small anti-aliased rasteriser of our
//! own), encoded as PNG and written with [`write_atomic`](crate::atomic::write_atomic).
//! Text uses DejaVu Sans, embedded in the binary, so no system fonts are
//! needed.

mod bars;
mod envelope;
mod line;
mod map;
mod raster;
mod rose;
mod text;

pub mod colours;

pub use bars::{error_bars, stacked_bars, ErrorSeries, StackedBars, XAxis};
pub use envelope::{mohr_circles, strength_envelope};
pub use line::{line_plot, stress_strain, PlotAxes, Series};
pub use map::{mineral_map, mineral_map_sized, Crack2, MineralMap, DEFAULT_MAP_LONG_SIDE_PX};
pub use rose::{rose_diagrams, Rose};

use std::path::Path;
use std::sync::Once;

use plotters::style::FontStyle;

use crate::{atomic, ReportError};

/// The font family name under which the embedded font is registered.
pub(crate) const FONT: &str = "sans-serif";

/// Registers the embedded DejaVu Sans (regular and bold) with plotters, once.
pub(crate) fn ensure_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // Both calls only fail for malformed font data, which the embedded
        // files are not; a failure would surface as a `Plot` error on first text.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
    });
}

/// An RGB8 image buffer, row-major, top row first.
pub(crate) struct Image {
    pub(crate) width: u32,
    pub(crate) height: u32,
    pub(crate) rgb: Vec<u8>,
}

impl Image {
    /// A white image; `path` names the file in errors.
    pub(crate) fn new(path: &Path, width: u32, height: u32) -> Result<Self, ReportError> {
        const MAX_SIDE: u32 = 20_000;
        if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
            return Err(ReportError::invalid(
                path,
                format!("image size {width} x {height} px is out of range (1..={MAX_SIDE})"),
            ));
        }
        Ok(Image {
            width,
            height,
            rgb: vec![255; width as usize * height as usize * 3],
        })
    }

    /// Encodes the image as PNG and writes it atomically to `path`.
    pub(crate) fn save_png(&self, path: &Path) -> Result<(), ReportError> {
        let png_err = |e: png::EncodingError| ReportError::Png {
            path: path.to_path_buf(),
            message: e.to_string(),
        };
        let mut out = Vec::with_capacity(self.rgb.len() / 4);
        {
            let mut enc = png::Encoder::new(&mut out, self.width, self.height);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            enc.set_compression(png::Compression::Balanced);
            let mut writer = enc.write_header().map_err(png_err)?;
            writer.write_image_data(&self.rgb).map_err(png_err)?;
            writer.finish().map_err(png_err)?;
        }
        atomic::write_atomic(path, &out)
    }
}

/// Maps any plotting-library error to [`ReportError::Plot`].
pub(crate) fn plot_err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> ReportError + '_ {
    move |e| ReportError::Plot {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Colours for successive series when the caller gives none (a qualitative
/// palette that stays distinguishable for most colour-vision deficiencies).
pub(crate) const PALETTE: [[u8; 3]; 10] = [
    [31, 119, 180],
    [214, 39, 40],
    [44, 160, 44],
    [255, 127, 14],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
    [188, 189, 34],
    [23, 190, 207],
];

/// A "nice" number (1, 2 or 5 times a power of ten) close to `x > 0`;
/// rounded to nearest if `round`, else the smallest nice number `>= x`.
pub(crate) fn nice_number(x: f64, round: bool) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let exp = x.log10().floor();
    let base = 10f64.powf(exp);
    let f = x / base;
    let nf = if round {
        if f < 1.5 {
            1.0
        } else if f < 3.5 {
            2.0
        } else if f < 7.5 {
            5.0
        } else {
            10.0
        }
    } else if f <= 1.0 {
        1.0
    } else if f <= 2.0 {
        2.0
    } else if f <= 5.0 {
        5.0
    } else {
        10.0
    };
    nf * base
}

#[cfg(test)]
pub(crate) mod test_png {
    //! Decoding helpers for tests.
    use std::path::Path;

    /// Checks the PNG signature and decodes the file; returns (width, height, RGB bytes).
    pub fn decode(path: &Path) -> (u32, u32, Vec<u8>) {
        let bytes = std::fs::read(path).unwrap();
        assert!(
            bytes.len() > 2000,
            "PNG suspiciously small: {} bytes",
            bytes.len()
        );
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let dec = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut reader = dec.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        buf.truncate(info.buffer_size());
        (info.width, info.height, buf)
    }

    /// Number of distinct colours (a cheap proxy for "something was drawn").
    pub fn distinct_colours(rgb: &[u8]) -> usize {
        let mut set = std::collections::HashSet::new();
        for p in rgb.chunks(3) {
            set.insert([p[0], p[1], p[2]]);
        }
        set.len()
    }

    /// Whether some pixel is within `tol` of `c` in every channel.
    pub fn has_colour(rgb: &[u8], c: [u8; 3], tol: u8) -> bool {
        rgb.chunks(3)
            .any(|p| (0..3).all(|k| p[k].abs_diff(c[k]) <= tol))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_numbers() {
        assert_eq!(nice_number(0.7, false), 1.0);
        assert_eq!(nice_number(13.0, false), 20.0);
        assert_eq!(nice_number(40.0, true), 50.0);
        assert!((nice_number(0.0042, true) - 0.005).abs() < 1e-15);
        assert_eq!(nice_number(0.0, true), 1.0);
    }
}
