//! A small software rasteriser: an RGB canvas with a depth buffer, shaded
//! sphere impostors, thick line segments, rectangles and bitmap text. All
//! coordinates are in pixels, (0, 0) the top-left corner, pixel (i, j)
//! covering [i, i + 1) × [j, j + 1) and sampled at its centre.

use super::font;

/// An RGB colour, 8 bits per channel.
pub type Rgb = [u8; 3];

/// Direction towards the light in screen space (x right, y down, depth
/// away from the viewer): from the upper left, in front of the scene.
const LIGHT: [f64; 3] = [-0.45, -0.55, -0.70];
/// Share of the colour lit whatever the orientation (so shadowed sides stay
/// readable).
const AMBIENT: f64 = 0.35;

/// A pixel buffer with a depth buffer.
pub struct Canvas {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Row-major RGB pixels.
    pub rgb: Vec<Rgb>,
    depth: Vec<f64>,
}

impl Canvas {
    /// A canvas filled with `background`, the depth buffer empty (infinitely far).
    pub fn new(width: usize, height: usize, background: Rgb) -> Self {
        Canvas {
            width,
            height,
            rgb: vec![background; width * height],
            depth: vec![f64::INFINITY; width * height],
        }
    }

    /// Sets one pixel, ignoring the depth buffer; out-of-range is ignored.
    pub fn put(&mut self, x: i64, y: i64, c: Rgb) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            self.rgb[y as usize * self.width + x as usize] = c;
        }
    }

    /// The pixel at (x, y).
    pub fn get(&self, x: usize, y: usize) -> Rgb {
        self.rgb[y * self.width + x]
    }

    /// A sphere of centre (cx, cy), radius `r` and centre depth `depth` (all
    /// in pixels), seen orthographically: every pixel whose centre is within
    /// `r` of (cx, cy) gets the Lambert-shaded `base` colour where the
    /// sphere's front surface is nearer than what the depth buffer holds.
    pub fn sphere(&mut self, cx: f64, cy: f64, r: f64, depth: f64, base: [f64; 3]) {
        if r.is_nan() || r <= 0.0 || !cx.is_finite() || !cy.is_finite() {
            return;
        }
        let norm = (LIGHT[0] * LIGHT[0] + LIGHT[1] * LIGHT[1] + LIGHT[2] * LIGHT[2]).sqrt();
        let light = LIGHT.map(|v| v / norm);
        let (x0, x1) = self.span(cx - r, cx + r, self.width);
        let (y0, y1) = self.span(cy - r, cy + r, self.height);
        for y in y0..y1 {
            let dy = y as f64 + 0.5 - cy;
            for x in x0..x1 {
                let dx = x as f64 + 0.5 - cx;
                let d2 = dx * dx + dy * dy;
                if d2 > r * r {
                    continue;
                }
                let dz = (r * r - d2).sqrt();
                let z = depth - dz;
                let k = y * self.width + x;
                if z >= self.depth[k] {
                    continue;
                }
                self.depth[k] = z;
                let n = [dx / r, dy / r, -dz / r];
                let lambert = (n[0] * light[0] + n[1] * light[1] + n[2] * light[2]).max(0.0);
                let shade = AMBIENT + (1.0 - AMBIENT) * lambert;
                self.rgb[k] = base.map(|c| (c * shade).round().clamp(0.0, 255.0) as u8);
            }
        }
    }

    /// A segment from `a` to `b` of full width `w` (pixels), drawn over
    /// everything (no depth test), with round caps.
    pub fn segment(&mut self, a: (f64, f64), b: (f64, f64), w: f64, c: Rgb) {
        let half = 0.5 * w.max(1.0);
        let (x0, x1) = self.span(a.0.min(b.0) - half, a.0.max(b.0) + half, self.width);
        let (y0, y1) = self.span(a.1.min(b.1) - half, a.1.max(b.1) + half, self.height);
        let (ux, uy) = (b.0 - a.0, b.1 - a.1);
        let len2 = ux * ux + uy * uy;
        for y in y0..y1 {
            let py = y as f64 + 0.5;
            for x in x0..x1 {
                let px = x as f64 + 0.5;
                let t = if len2 > 0.0 {
                    (((px - a.0) * ux + (py - a.1) * uy) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let (qx, qy) = (a.0 + t * ux - px, a.1 + t * uy - py);
                if qx * qx + qy * qy <= half * half {
                    self.rgb[y * self.width + x] = c;
                }
            }
        }
    }

    /// Fills the pixels of [x0, x1) × [y0, y1).
    pub fn rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: Rgb) {
        for y in y0.max(0)..y1.min(self.height as i64) {
            for x in x0.max(0)..x1.min(self.width as i64) {
                self.rgb[y as usize * self.width + x as usize] = c;
            }
        }
    }

    /// The outline (1 px) of [x0, x1) × [y0, y1).
    pub fn frame(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: Rgb) {
        self.rect(x0, y0, x1, y0 + 1, c);
        self.rect(x0, y1 - 1, x1, y1, c);
        self.rect(x0, y0, x0 + 1, y1, c);
        self.rect(x1 - 1, y0, x1, y1, c);
    }

    /// `text` in the built-in font, each font pixel a `scale`×`scale` block,
    /// its top-left corner at (x, y).
    pub fn text(&mut self, x: i64, y: i64, text: &str, scale: usize, c: Rgb) {
        let s = scale.max(1) as i64;
        font::for_each_pixel(text, |fx, fy| {
            let (px, py) = (x + fx as i64 * s, y + fy as i64 * s);
            self.rect(px, py, px + s, py + s, c);
        });
    }

    /// The pixel index range whose centres may fall in [lo, hi].
    fn span(&self, lo: f64, hi: f64, n: usize) -> (usize, usize) {
        let a = (lo - 0.5).ceil().max(0.0);
        let b = (hi - 0.5).floor() + 1.0;
        let a = if a.is_finite() {
            (a as usize).min(n)
        } else {
            0
        };
        let b = if b.is_finite() {
            (b.max(0.0) as usize).min(n)
        } else {
            0
        };
        (a, b.max(a))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const WHITE: Rgb = [255, 255, 255];

    fn covered(c: &Canvas) -> usize {
        c.rgb.iter().filter(|p| **p != WHITE).count()
    }

    #[test]
    fn sphere_covers_its_disc() {
        let mut c = Canvas::new(200, 200, WHITE);
        c.sphere(100.3, 99.6, 40.0, 0.0, [200.0, 0.0, 0.0]);
        let area = std::f64::consts::PI * 1600.0;
        assert!((covered(&c) as f64 / area - 1.0).abs() < 0.01);
    }

    #[test]
    fn nearer_sphere_wins_whatever_the_order() {
        for near_first in [true, false] {
            let mut c = Canvas::new(100, 100, WHITE);
            let near = (50.0, 50.0, 20.0, -30.0, [0.0, 0.0, 250.0]);
            let far = (55.0, 50.0, 20.0, 30.0, [250.0, 0.0, 0.0]);
            let order = if near_first { [near, far] } else { [far, near] };
            for s in order {
                c.sphere(s.0, s.1, s.2, s.3, s.4);
            }
            let p = c.get(50, 50);
            assert!(p[2] > 0 && p[0] == 0, "{p:?}");
        }
    }

    #[test]
    fn segment_has_its_width() {
        let mut c = Canvas::new(100, 100, WHITE);
        c.segment((10.0, 50.0), (90.0, 50.0), 6.0, [0, 0, 0]);
        let column: usize = (0..100).filter(|&y| c.get(50, y) != WHITE).count();
        assert_eq!(column, 6);
    }
}
