//! A small anti-aliased rasteriser writing straight into an RGB8 buffer.
//!
//! Plotters draws each shape through a generic per-pixel backend call, which
//! is slow for tens of thousands of particles; these loops touch only the
//! pixels each shape covers. Coverage is estimated from the distance of the
//! pixel centre to the shape edge (a one-pixel linear ramp), which is cheap
//! and looks smooth at the sizes used here.

/// A clipping rectangle in pixels: `x0 <= x < x1`, `y0 <= y < y1`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Clip {
    pub(crate) x0: i64,
    pub(crate) y0: i64,
    pub(crate) x1: i64,
    pub(crate) y1: i64,
}

/// A mutable view of an RGB8 image with a clip rectangle.
pub(crate) struct Raster<'a> {
    rgb: &'a mut [u8],
    width: usize,
    clip: Clip,
}

impl<'a> Raster<'a> {
    /// Wraps `rgb` (`width * height * 3` bytes); `clip` is intersected with the image.
    pub(crate) fn new(rgb: &'a mut [u8], width: u32, height: u32, clip: Clip) -> Self {
        let clip = Clip {
            x0: clip.x0.max(0),
            y0: clip.y0.max(0),
            x1: clip.x1.min(i64::from(width)),
            y1: clip.y1.min(i64::from(height)),
        };
        debug_assert_eq!(rgb.len(), width as usize * height as usize * 3);
        Raster {
            rgb,
            width: width as usize,
            clip,
        }
    }

    #[inline]
    fn blend(&mut self, x: i64, y: i64, c: [u8; 3], a: f64) {
        if a <= 0.0 {
            return;
        }
        let i = (y as usize * self.width + x as usize) * 3;
        let px = &mut self.rgb[i..i + 3];
        if a >= 1.0 {
            px.copy_from_slice(&c);
        } else {
            for k in 0..3 {
                let d = f64::from(px[k]);
                px[k] = (d + (f64::from(c[k]) - d) * a).round() as u8;
            }
        }
    }

    /// Fills a disc of radius `r` centred at `(cx, cy)` (pixel units, pixel
    /// `(i, j)` has its centre at `(i + 0.5, j + 0.5)`).
    pub(crate) fn fill_disc(&mut self, cx: f64, cy: f64, r: f64, c: [u8; 3]) {
        if !(cx.is_finite() && cy.is_finite() && r.is_finite() && r > 0.0) {
            return;
        }
        let reach = r + 0.5;
        let ylo = ((cy - reach).floor() as i64).max(self.clip.y0);
        let yhi = ((cy + reach).ceil() as i64).min(self.clip.y1);
        let inner = (r - 0.5).max(0.0);
        let inner2 = inner * inner;
        for y in ylo..yhi {
            let dy = y as f64 + 0.5 - cy;
            let span2 = reach * reach - dy * dy;
            if span2 <= 0.0 {
                continue;
            }
            let span = span2.sqrt();
            let xlo = ((cx - span).floor() as i64).max(self.clip.x0);
            let xhi = ((cx + span).ceil() as i64).min(self.clip.x1);
            for x in xlo..xhi {
                let dx = x as f64 + 0.5 - cx;
                let d2 = dx * dx + dy * dy;
                let a = if d2 <= inner2 {
                    1.0
                } else {
                    (reach - d2.sqrt()).min(1.0)
                };
                self.blend(x, y, c, a);
            }
        }
    }

    /// Draws the segment `p -> q` with width `2 * half_width` and round caps.
    pub(crate) fn stroke_segment(&mut self, p: [f64; 2], q: [f64; 2], half_width: f64, c: [u8; 3]) {
        if !(p.iter().chain(&q).all(|v| v.is_finite()) && half_width > 0.0) {
            return;
        }
        let reach = half_width + 0.5;
        let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
        let len2 = dx * dx + dy * dy;
        let ylo = ((p[1].min(q[1]) - reach).floor() as i64).max(self.clip.y0);
        let yhi = ((p[1].max(q[1]) + reach).ceil() as i64).min(self.clip.y1);
        for y in ylo..yhi {
            let yc = y as f64 + 0.5;
            // Parameter range of segment points within `reach` of this row.
            let (t0, t1) = if dy.abs() < 1e-12 {
                (0.0, 1.0)
            } else {
                let a = (yc - reach - p[1]) / dy;
                let b = (yc + reach - p[1]) / dy;
                (a.min(b).max(0.0), a.max(b).min(1.0))
            };
            if t0 > t1 {
                continue;
            }
            let xa = p[0] + t0 * dx;
            let xb = p[0] + t1 * dx;
            let xlo = ((xa.min(xb) - reach).floor() as i64).max(self.clip.x0);
            let xhi = ((xa.max(xb) + reach).ceil() as i64).min(self.clip.x1);
            for x in xlo..xhi {
                let xc = x as f64 + 0.5;
                let t = if len2 > 0.0 {
                    (((xc - p[0]) * dx + (yc - p[1]) * dy) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let ex = xc - (p[0] + t * dx);
                let ey = yc - (p[1] + t * dy);
                let d = (ex * ex + ey * ey).sqrt();
                self.blend(x, y, c, (reach - d).min(1.0));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn px(buf: &[u8], w: usize, x: usize, y: usize) -> [u8; 3] {
        let i = (y * w + x) * 3;
        [buf[i], buf[i + 1], buf[i + 2]]
    }

    #[test]
    fn disc_covers_centre_not_corners_and_respects_clip() {
        let (w, h) = (20u32, 20u32);
        let mut buf = vec![255u8; (w * h * 3) as usize];
        let clip = Clip {
            x0: 0,
            y0: 0,
            x1: 10,
            y1: 20,
        };
        let mut r = Raster::new(&mut buf, w, h, clip);
        r.fill_disc(10.0, 10.0, 5.0, [0, 0, 0]);
        assert_eq!(px(&buf, 20, 8, 10), [0, 0, 0]);
        assert_eq!(px(&buf, 20, 11, 10), [255, 255, 255], "clipped");
        assert_eq!(px(&buf, 20, 0, 0), [255, 255, 255]);
        assert_eq!(px(&buf, 20, 3, 3), [255, 255, 255]);
    }

    #[test]
    fn segment_is_drawn_along_its_length_only() {
        let (w, h) = (30u32, 30u32);
        let mut buf = vec![255u8; (w * h * 3) as usize];
        let clip = Clip {
            x0: 0,
            y0: 0,
            x1: 30,
            y1: 30,
        };
        let mut r = Raster::new(&mut buf, w, h, clip);
        r.stroke_segment([5.0, 5.0], [25.0, 25.0], 1.0, [200, 0, 0]);
        assert_eq!(px(&buf, 30, 15, 15), [200, 0, 0]);
        assert_eq!(px(&buf, 30, 20, 20), [200, 0, 0]);
        assert_eq!(px(&buf, 30, 25, 5), [255, 255, 255]);
        assert_eq!(px(&buf, 30, 28, 28), [255, 255, 255]);
    }
}
