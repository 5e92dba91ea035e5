//! Anti-aliased polygon rasterisation into a float RGB canvas: exact horizontal coverage on a
//! few sub-scanlines per pixel row, computed only inside each polygon's bounding box.

use image::RgbImage;

/// A point in image pixels.
pub type P = (f64, f64);

/// Sub-scanlines per pixel row (vertical anti-aliasing levels).
const SUB: usize = 6;

/// A float RGB image (0–255 per channel) being drawn.
pub(crate) struct Canvas {
    pub width: usize,
    pub height: usize,
    pub data: Vec<[f32; 3]>,
}

/// Per-pixel coverage of a shape inside its bounding box, in [0, 1].
#[derive(Clone, Debug)]
pub(crate) struct Coverage {
    pub x0: usize,
    pub y0: usize,
    pub w: usize,
    pub h: usize,
    pub data: Vec<f32>,
}

impl Coverage {
    fn empty() -> Coverage {
        Coverage {
            x0: 0,
            y0: 0,
            w: 0,
            h: 0,
            data: Vec::new(),
        }
    }

    /// Coverage at image pixel `(x, y)` (zero outside the box).
    pub fn at(&self, x: usize, y: usize) -> f32 {
        if x < self.x0 || y < self.y0 || x >= self.x0 + self.w || y >= self.y0 + self.h {
            return 0.0;
        }
        self.data[(y - self.y0) * self.w + (x - self.x0)]
    }

    /// This coverage multiplied pixel by pixel by `clip` (a shape drawn inside another).
    pub fn clipped(mut self, clip: &Coverage) -> Coverage {
        for yy in 0..self.h {
            for xx in 0..self.w {
                let c = clip.at(self.x0 + xx, self.y0 + yy);
                self.data[yy * self.w + xx] *= c;
            }
        }
        self
    }
}

/// Coverage of the polygon `poly` (even-odd rule) on a `width`×`height` image.
pub fn coverage(poly: &[P], width: usize, height: usize) -> Coverage {
    if poly.len() < 3 {
        return Coverage::empty();
    }
    let (mut minx, mut miny, mut maxx, mut maxy) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for &(x, y) in poly {
        minx = minx.min(x);
        miny = miny.min(y);
        maxx = maxx.max(x);
        maxy = maxy.max(y);
    }
    if !(minx.is_finite() && maxx.is_finite() && miny.is_finite() && maxy.is_finite()) {
        return Coverage::empty();
    }
    let x0 = minx.floor().max(0.0) as usize;
    let y0 = miny.floor().max(0.0) as usize;
    let x1 = (maxx.ceil().max(0.0) as usize).min(width);
    let y1 = (maxy.ceil().max(0.0) as usize).min(height);
    if x1 <= x0 || y1 <= y0 {
        return Coverage::empty();
    }
    let (w, h) = (x1 - x0, y1 - y0);
    let mut data = vec![0.0f32; w * h];
    let wsub = 1.0 / SUB as f64;
    let mut xs: Vec<f64> = Vec::with_capacity(16);
    let n = poly.len();
    // Edges as (y_top, y_bottom, x at y_top, dx/dy), horizontal ones dropped.
    let edges: Vec<(f64, f64, f64, f64)> = (0..n)
        .filter_map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            if a.1 == b.1 {
                return None;
            }
            let (t, u) = if a.1 < b.1 { (a, b) } else { (b, a) };
            Some((t.1, u.1, t.0, (u.0 - t.0) / (u.1 - t.1)))
        })
        .collect();
    for row in 0..h {
        let line = &mut data[row * w..(row + 1) * w];
        let (row_top, row_bottom) = ((y0 + row) as f64, (y0 + row + 1) as f64);
        let active: Vec<&(f64, f64, f64, f64)> = edges
            .iter()
            .filter(|e| e.0 < row_bottom && e.1 > row_top)
            .collect();
        for s in 0..SUB {
            let ys = row_top + (s as f64 + 0.5) * wsub;
            xs.clear();
            for e in &active {
                if e.0 <= ys && ys < e.1 {
                    xs.push(e.2 + (ys - e.0) * e.3);
                }
            }
            if xs.len() < 2 {
                continue;
            }
            xs.sort_by(|a, b| a.total_cmp(b));
            for pair in xs.chunks_exact(2) {
                let xl = (pair[0] - x0 as f64).clamp(0.0, w as f64);
                let xr = (pair[1] - x0 as f64).clamp(0.0, w as f64);
                if xr <= xl {
                    continue;
                }
                let il = xl.floor() as usize;
                let ir = (xr.floor() as usize).min(w - 1);
                if il >= ir {
                    line[il.min(w - 1)] += ((xr - xl) * wsub) as f32;
                } else {
                    line[il] += ((il as f64 + 1.0 - xl) * wsub) as f32;
                    for c in &mut line[il + 1..ir] {
                        *c += wsub as f32;
                    }
                    line[ir] += ((xr - ir as f64) * wsub) as f32;
                }
            }
        }
    }
    for c in &mut data {
        *c = c.min(1.0);
    }
    Coverage { x0, y0, w, h, data }
}

impl Canvas {
    /// A canvas filled row by row with `row_colour(y)` at each row's centre.
    pub fn new(width: usize, height: usize, row_colour: impl Fn(f64) -> [f32; 3]) -> Canvas {
        let mut data = Vec::with_capacity(width * height);
        for y in 0..height {
            let c = row_colour(y as f64 + 0.5);
            data.extend(std::iter::repeat_n(c, width));
        }
        Canvas {
            width,
            height,
            data,
        }
    }

    /// Blends `paint` over the canvas with the given coverage times `alpha`.
    pub(crate) fn composite(
        &mut self,
        cov: &Coverage,
        alpha: f32,
        paint: impl Fn(f64, f64) -> [f32; 3],
    ) {
        for yy in 0..cov.h {
            let y = cov.y0 + yy;
            for xx in 0..cov.w {
                let c = cov.data[yy * cov.w + xx] * alpha;
                if c <= 0.0 {
                    continue;
                }
                let x = cov.x0 + xx;
                let src = paint(x as f64 + 0.5, y as f64 + 0.5);
                let d = &mut self.data[y * self.width + x];
                for k in 0..3 {
                    d[k] += (src[k] - d[k]) * c;
                }
            }
        }
    }

    /// Fills a polygon; returns its coverage for clipping later shapes.
    pub fn fill(
        &mut self,
        poly: &[P],
        alpha: f32,
        paint: impl Fn(f64, f64) -> [f32; 3],
    ) -> Coverage {
        let cov = coverage(poly, self.width, self.height);
        self.composite(&cov, alpha, paint);
        cov
    }

    /// Fills a polygon clipped to `clip`.
    pub(crate) fn fill_clipped(
        &mut self,
        poly: &[P],
        clip: &Coverage,
        alpha: f32,
        paint: impl Fn(f64, f64) -> [f32; 3],
    ) {
        let cov = coverage(poly, self.width, self.height).clipped(clip);
        self.composite(&cov, alpha, paint);
    }

    /// The canvas as 8-bit RGB with sensor noise of amplitude `noise` grey levels from a hash of
    /// `noise_seed` (deterministic and cheap).
    pub fn to_image(&self, noise: f32, noise_seed: u64) -> RgbImage {
        let mut raw = vec![0u8; self.width * self.height * 3];
        let scale = noise / 1023.0;
        // xorshift64* stream seeded per frame: sequential, cheap and deterministic.
        let mut state = splitmix(noise_seed) | 1;
        for (px, src) in raw.chunks_exact_mut(3).zip(&self.data) {
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            let hsh = state.wrapping_mul(0x2545_F491_4F6C_DD1D);
            for k in 0..3 {
                let r1 = ((hsh >> (k * 20)) & 0x3FF) as f32;
                let r2 = ((hsh >> (k * 20 + 10)) & 0x3FF) as f32;
                let v = src[k] + scale * (r1 + r2) - noise;
                // Round half up; `as u8` saturates, so the clamp is implicit.
                px[k] = (v + 0.5).max(0.0) as u8;
            }
        }
        RgbImage::from_raw(self.width as u32, self.height as u32, raw).expect("buffer size")
    }
}

/// SplitMix64 finaliser: a fast, well-mixed hash.
pub(crate) fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Points of a Catmull–Rom spline through `pts` (open: ends duplicated; closed: wraps), with
/// `per_seg` samples per span. Every control point is itself a vertex of the result, so
/// landmarks placed as control points lie exactly on the drawn outline.
pub fn spline(pts: &[P], closed: bool, per_seg: usize) -> Vec<P> {
    let n = pts.len();
    if n < 2 {
        return pts.to_vec();
    }
    let get = |i: isize| -> P {
        if closed {
            pts[i.rem_euclid(n as isize) as usize]
        } else {
            pts[i.clamp(0, n as isize - 1) as usize]
        }
    };
    let spans = if closed { n } else { n - 1 };
    let mut out = Vec::with_capacity(spans * per_seg + 1);
    for i in 0..spans as isize {
        let (p0, p1, p2, p3) = (get(i - 1), get(i), get(i + 1), get(i + 2));
        for k in 0..per_seg {
            let t = k as f64 / per_seg as f64;
            let (t2, t3) = (t * t, t * t * t);
            let f = |a: f64, b: f64, c: f64, d: f64| {
                0.5 * (2.0 * b
                    + (-a + c) * t
                    + (2.0 * a - 5.0 * b + 4.0 * c - d) * t2
                    + (-a + 3.0 * b - 3.0 * c + d) * t3)
            };
            out.push((f(p0.0, p1.0, p2.0, p3.0), f(p0.1, p1.1, p2.1, p3.1)));
        }
    }
    if !closed {
        out.push(pts[n - 1]);
    }
    out
}

/// An ellipse as a polygon.
pub(crate) fn ellipse(c: P, rx: f64, ry: f64, angle: f64, n: usize) -> Vec<P> {
    let (ca, sa) = (angle.cos(), angle.sin());
    (0..n)
        .map(|k| {
            let t = k as f64 / n as f64 * std::f64::consts::TAU;
            let (x, y) = (rx * t.cos(), ry * t.sin());
            (c.0 + ca * x - sa * y, c.1 + sa * x + ca * y)
        })
        .collect()
}

/// A polyline thickened into a polygon of half-width `half_w(i)` at vertex `i`.
pub(crate) fn stroke(line: &[P], half_w: impl Fn(usize) -> f64) -> Vec<P> {
    let n = line.len();
    if n < 2 {
        return Vec::new();
    }
    let normal = |i: usize| {
        let a = line[i.saturating_sub(1)];
        let b = line[(i + 1).min(n - 1)];
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let l = (dx * dx + dy * dy).sqrt().max(1e-9);
        (-dy / l, dx / l)
    };
    let mut left = Vec::with_capacity(n);
    let mut right = Vec::with_capacity(n);
    for (i, &(x, y)) in line.iter().enumerate() {
        let (nx, ny) = normal(i);
        let w = half_w(i);
        left.push((x + nx * w, y + ny * w));
        right.push((x - nx * w, y - ny * w));
    }
    right.reverse();
    left.extend(right);
    left
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coverage_of_a_square_sums_to_its_area() {
        let sq = [(2.25, 3.5), (12.25, 3.5), (12.25, 9.5), (2.25, 9.5)];
        let c = coverage(&sq, 20, 20);
        let area: f32 = c.data.iter().sum();
        assert!((area - 60.0).abs() < 0.01, "area {area}");
    }

    #[test]
    fn spline_passes_through_its_control_points() {
        let pts = [(0.0, 0.0), (3.0, 1.0), (6.0, -1.0), (9.0, 2.0)];
        let s = spline(&pts, false, 5);
        for p in pts {
            assert!(s
                .iter()
                .any(|q| (q.0 - p.0).abs() < 1e-12 && (q.1 - p.1).abs() < 1e-12));
        }
    }
}
