//! The piecewise-affine warp between an image at a shape and the shape-free reference frame.
//!
//! [`ReferenceFrame`] holds the mean shape scaled to a pixel grid and, for each reference pixel
//! inside the mesh, its triangle and barycentric coordinates. Sampling a texture is then one
//! weighted sum of three landmarks and one bilinear lookup per pixel; drawing a texture into a
//! shape rasterises each destination triangle and maps its pixels back by their affine map.

use super::triangulation::{face_outline, Triangles};
use super::{Pose, Shape};
use image::RgbImage;
use nalgebra::Point2;

/// One reference pixel inside the mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefPixel {
    /// Column in the reference grid.
    pub x: u32,
    /// Row in the reference grid.
    pub y: u32,
    /// The triangle of the mesh it lies in.
    pub triangle: u32,
    /// Barycentric weights of the triangle's three corners.
    pub bary: [f64; 3],
}

/// The shape-free frame: a pixel grid, the mean shape placed on it, the mesh and the pixels.
#[derive(Clone, Debug)]
pub struct ReferenceFrame {
    /// Width of the reference grid, pixels.
    pub width: usize,
    /// Height of the reference grid, pixels.
    pub height: usize,
    /// Maps the model's normalised reference coordinates to reference-grid pixels.
    pub to_grid: Pose,
    /// The mean shape in grid pixels.
    pub shape_px: Shape,
    /// Triangles of the mesh, as landmark indices.
    pub triangles: Triangles,
    /// Pixels inside the mesh, in raster order.
    pub pixels: Vec<RefPixel>,
    /// For every grid cell (row-major), the index into `pixels` of the nearest mesh pixel: the
    /// border padding that keeps bilinear lookups at the mesh edge inside the texture.
    pub fill: Vec<u32>,
}

fn polygon_area(poly: &[Point2<f64>]) -> f64 {
    let mut a = 0.0;
    let mut j = poly.len() - 1;
    for i in 0..poly.len() {
        a += poly[j].x * poly[i].y - poly[i].x * poly[j].y;
        j = i;
    }
    (a / 2.0).abs()
}

fn mesh_area(shape: &Shape, tris: &Triangles) -> f64 {
    tris.iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| shape.points[i as usize]);
            ((b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x)).abs() / 2.0
        })
        .sum()
}

/// Barycentric coordinates of `p` in triangle `(a, b, c)`, or `None` if degenerate.
#[inline]
pub(crate) fn barycentric(
    a: Point2<f64>,
    b: Point2<f64>,
    c: Point2<f64>,
    p: Point2<f64>,
) -> Option<[f64; 3]> {
    let d = (b.y - c.y) * (a.x - c.x) + (c.x - b.x) * (a.y - c.y);
    if d.abs() < 1e-12 {
        return None;
    }
    let l1 = ((b.y - c.y) * (p.x - c.x) + (c.x - b.x) * (p.y - c.y)) / d;
    let l2 = ((c.y - a.y) * (p.x - c.x) + (a.x - c.x) * (p.y - c.y)) / d;
    Some([l1, l2, 1.0 - l1 - l2])
}

impl ReferenceFrame {
    /// Places `mean` (normalised reference coordinates) on a grid so that the mesh covers about
    /// `target_pixels` pixels, and rasterises the mesh.
    pub fn new(mean: &Shape, triangles: Triangles, target_pixels: usize) -> ReferenceFrame {
        let target = target_pixels.max(16) as f64;
        let area = if mean.len() >= 27 {
            polygon_area(&face_outline(mean))
        } else {
            mesh_area(mean, &triangles)
        }
        .max(1e-12);
        let mut scale = (target / area).sqrt();
        let mut frame = Self::rasterise(mean, &triangles, scale);
        for _ in 0..2 {
            let n = frame.pixels.len().max(1) as f64;
            scale *= (target / n).sqrt();
            frame = Self::rasterise(mean, &triangles, scale);
        }
        frame
    }

    /// Rebuilds a frame from its stored numbers (the grid placement and the mesh).
    pub(crate) fn from_parts(mean: &Shape, triangles: Triangles, to_grid: Pose) -> ReferenceFrame {
        Self::rasterise_with(mean, triangles, to_grid)
    }

    fn rasterise(mean: &Shape, triangles: &Triangles, scale: f64) -> ReferenceFrame {
        let (x0, y0, _, _) = mean.bounds();
        let margin = 2.0;
        let to_grid = Pose {
            scale,
            rotation_rad: 0.0,
            tx_px: margin - scale * x0,
            ty_px: margin - scale * y0,
        };
        Self::rasterise_with(mean, triangles.clone(), to_grid)
    }

    fn rasterise_with(mean: &Shape, triangles: Triangles, to_grid: Pose) -> ReferenceFrame {
        let shape_px = mean.transformed(&to_grid);
        let (_, _, x1, y1) = shape_px.bounds();
        let width = (x1.max(0.0).ceil() as usize + 3).min(1 << 14);
        let height = (y1.max(0.0).ceil() as usize + 3).min(1 << 14);
        let mut owner: Vec<Option<(u32, [f64; 3])>> = vec![None; width * height];
        for (ti, t) in triangles.iter().enumerate() {
            let [a, b, c] = t.map(|i| shape_px.points[i as usize]);
            let xs = a.x.min(b.x).min(c.x).floor().max(0.0) as usize;
            let xe = (a.x.max(b.x).max(c.x).ceil() as usize).min(width - 1);
            let ys = a.y.min(b.y).min(c.y).floor().max(0.0) as usize;
            let ye = (a.y.max(b.y).max(c.y).ceil() as usize).min(height - 1);
            for y in ys..=ye {
                for x in xs..=xe {
                    let cell = &mut owner[y * width + x];
                    if cell.is_some() {
                        continue;
                    }
                    if let Some(l) = barycentric(a, b, c, Point2::new(x as f64, y as f64)) {
                        if l.iter().all(|&v| v >= -1e-9) {
                            *cell = Some((ti as u32, l));
                        }
                    }
                }
            }
        }
        let mut pixels = Vec::new();
        let mut index = vec![u32::MAX; width * height];
        for y in 0..height {
            for x in 0..width {
                if let Some((triangle, bary)) = owner[y * width + x] {
                    index[y * width + x] = pixels.len() as u32;
                    pixels.push(RefPixel {
                        x: x as u32,
                        y: y as u32,
                        triangle,
                        bary,
                    });
                }
            }
        }
        // Nearest mesh pixel for every cell: breadth-first from all mesh pixels (4-neighbour).
        let mut fill = index.clone();
        let mut queue: std::collections::VecDeque<usize> = (0..width * height)
            .filter(|&i| index[i] != u32::MAX)
            .collect();
        while let Some(i) = queue.pop_front() {
            let (x, y) = (i % width, i / width);
            let mut visit = |j: usize| {
                if fill[j] == u32::MAX {
                    fill[j] = fill[i];
                    queue.push_back(j);
                }
            };
            if x > 0 {
                visit(i - 1);
            }
            if x + 1 < width {
                visit(i + 1);
            }
            if y > 0 {
                visit(i - width);
            }
            if y + 1 < height {
                visit(i + width);
            }
        }
        if pixels.is_empty() {
            fill.iter_mut().for_each(|f| *f = 0);
        }
        ReferenceFrame {
            width,
            height,
            to_grid,
            shape_px,
            triangles,
            pixels,
            fill,
        }
    }

    /// Number of pixels inside the mesh.
    pub fn n_pixels(&self) -> usize {
        self.pixels.len()
    }

    /// Texture length: three values (R, G, B) a pixel.
    pub fn texture_len(&self) -> usize {
        3 * self.pixels.len()
    }

    /// Samples `image` at `shape` (image pixels) into a shape-free texture (`3 × n_pixels`
    /// values, RGB interleaved, 0–255), bilinearly; points outside the image clamp to its edge.
    pub fn sample(&self, image: &RgbImage, shape: &Shape, out: &mut [f64]) {
        self.sample_pixels(&self.pixels, image, shape, out);
    }

    /// [`sample`](Self::sample) at some of the frame's pixels only (`3 × pixels.len()` values).
    pub fn sample_pixels(
        &self,
        pixels: &[RefPixel],
        image: &RgbImage,
        shape: &Shape,
        out: &mut [f64],
    ) {
        assert_eq!(out.len(), 3 * pixels.len());
        let (w, h) = (image.width() as usize, image.height() as usize);
        let data = image.as_raw();
        for (px, o) in pixels.iter().zip(out.chunks_exact_mut(3)) {
            let t = self.triangles[px.triangle as usize];
            let [a, b, c] = t.map(|i| shape.points[i as usize]);
            let x = px.bary[0] * a.x + px.bary[1] * b.x + px.bary[2] * c.x;
            let y = px.bary[0] * a.y + px.bary[1] * b.y + px.bary[2] * c.y;
            bilinear_rgb(data, w, h, x, y, o);
        }
    }

    /// Spreads a texture (`3 × n_pixels`) over the whole grid (`3 × width × height`), padding
    /// outside the mesh with the nearest mesh pixel.
    pub fn fill_grid(&self, texture: &[f32], grid: &mut [f32]) {
        for (g, &src) in grid.chunks_exact_mut(3).zip(&self.fill) {
            let s = src as usize * 3;
            g.copy_from_slice(&texture[s..s + 3]);
        }
    }

    /// Draws a grid texture (from [`fill_grid`](Self::fill_grid)) into `out` at `shape`
    /// (image pixels): every destination pixel inside a triangle is mapped back to the grid
    /// and sampled bilinearly. Pixels outside the mesh are left as they are.
    pub fn draw(&self, grid: &[f32], shape: &Shape, out: &mut RgbImage) {
        self.draw_with(grid, None, shape, out)
    }

    /// [`draw`](Self::draw) blended over what `out` holds by `alpha` (one value 0–1 per grid
    /// cell, from [`edge_alpha`](Self::edge_alpha)): a feathered edge instead of a seam.
    pub fn draw_blended(&self, grid: &[f32], alpha: &[f32], shape: &Shape, out: &mut RgbImage) {
        self.draw_with(grid, Some(alpha), shape, out)
    }

    /// Per grid cell, how opaque the face is: 1 inside the mesh farther than `feather_px`
    /// (grid pixels) from its edge, falling linearly to 0 at the edge, 0 outside. A blend by
    /// it hides the seam where a rendered face meets a background that is not its own.
    pub fn edge_alpha(&self, feather_px: f64) -> Vec<f32> {
        let (w, h) = (self.width, self.height);
        let mut inside = vec![false; w * h];
        for p in &self.pixels {
            inside[p.y as usize * w + p.x as usize] = true;
        }
        // Cells outside the mesh next to one inside it: the edge.
        let mut edge = Vec::new();
        for y in 0..h {
            for x in 0..w {
                if inside[y * w + x] {
                    continue;
                }
                let near_inside =
                    [(0i64, 1i64), (0, -1), (1, 0), (-1, 0)]
                        .iter()
                        .any(|(dx, dy)| {
                            let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                            nx >= 0
                                && ny >= 0
                                && (nx as usize) < w
                                && (ny as usize) < h
                                && inside[ny as usize * w + nx as usize]
                        });
                if near_inside {
                    edge.push((x as f64, y as f64));
                }
            }
        }
        // The grid's own border counts as outside too.
        for x in 0..w {
            edge.push((x as f64, -1.0));
            edge.push((x as f64, h as f64));
        }
        for y in 0..h {
            edge.push((-1.0, y as f64));
            edge.push((w as f64, y as f64));
        }
        let feather = feather_px.max(1e-9);
        (0..w * h)
            .map(|i| {
                if !inside[i] {
                    return 0.0;
                }
                let (x, y) = ((i % w) as f64, (i / w) as f64);
                let d2 = edge
                    .iter()
                    .map(|&(ex, ey)| (ex - x).powi(2) + (ey - y).powi(2))
                    .fold(f64::INFINITY, f64::min);
                // Distance from the cell's centre to the edge cell's centre, less half a cell.
                ((d2.sqrt() - 0.5) / feather).clamp(0.0, 1.0) as f32
            })
            .collect()
    }

    fn draw_with(&self, grid: &[f32], alpha: Option<&[f32]>, shape: &Shape, out: &mut RgbImage) {
        let (w, h) = (out.width() as usize, out.height() as usize);
        let buf: &mut [u8] = out.as_mut();
        self.for_each_drawn(shape, w, h, |o, u, v| match alpha {
            None => bilinear_grid(grid, self.width, self.height, u, v, &mut buf[o..o + 3]),
            Some(a) => {
                let a = bilinear_scalar(a, self.width, self.height, u, v);
                if a > 0.0 {
                    let mut face = [0u8; 3];
                    bilinear_grid(grid, self.width, self.height, u, v, &mut face);
                    for (b, f) in buf[o..o + 3].iter_mut().zip(face) {
                        let v = a * f as f32 + (1.0 - a) * *b as f32;
                        *b = (v + 0.5).clamp(0.0, 255.0) as u8;
                    }
                }
            }
        });
    }

    /// [`draw`](Self::draw) into RGB values kept as floats, not rounded to bytes (`out`:
    /// `3 × width × height`): a render whose small changes can be told apart, for analysis by
    /// synthesis.
    pub fn draw_f32(
        &self,
        grid: &[f32],
        shape: &Shape,
        width: usize,
        height: usize,
        out: &mut [f32],
    ) {
        assert_eq!(out.len(), 3 * width * height);
        self.for_each_drawn(shape, width, height, |o, u, v| {
            bilinear_grid_f32(grid, self.width, self.height, u, v, &mut out[o..o + 3])
        });
    }

    /// Calls `put(offset, u, v)` for every pixel of a `width × height` image inside the mesh
    /// drawn at `shape`: `offset` is its first value's index (three a pixel), `(u, v)` the
    /// grid point it maps back to.
    fn for_each_drawn(
        &self,
        shape: &Shape,
        width: usize,
        height: usize,
        mut put: impl FnMut(usize, f64, f64),
    ) {
        let (w, h) = (width as i64, height as i64);
        for t in &self.triangles {
            let [d0, d1, d2] = t.map(|i| shape.points[i as usize]);
            let [r0, r1, r2] = t.map(|i| self.shape_px.points[i as usize]);
            let det = (d1.x - d0.x) * (d2.y - d0.y) - (d1.y - d0.y) * (d2.x - d0.x);
            if det.abs() < 1e-9 {
                continue;
            }
            // Barycentric (l1, l2) of p relative to d0 are an affine function of p; so is the
            // reference point r0 + l1 (r1 − r0) + l2 (r2 − r0).
            let inv = 1.0 / det;
            let (e1x, e1y) = (d1.x - d0.x, d1.y - d0.y);
            let (e2x, e2y) = (d2.x - d0.x, d2.y - d0.y);
            // l1 = ( e2y·px − e2x·py)/det, l2 = (−e1y·px + e1x·py)/det, with p relative to d0.
            let l1x = e2y * inv;
            let l1y = -e2x * inv;
            let l2x = -e1y * inv;
            let l2y = e1x * inv;
            let (f1x, f1y) = (r1.x - r0.x, r1.y - r0.y);
            let (f2x, f2y) = (r2.x - r0.x, r2.y - r0.y);
            let xs = d0.x.min(d1.x).min(d2.x).floor().max(0.0) as i64;
            let xe = (d0.x.max(d1.x).max(d2.x).ceil() as i64).min(w - 1);
            let ys = d0.y.min(d1.y).min(d2.y).floor().max(0.0) as i64;
            let ye = (d0.y.max(d1.y).max(d2.y).ceil() as i64).min(h - 1);
            if xs > xe || ys > ye {
                continue;
            }
            const EPS: f64 = -1e-9;
            for y in ys..=ye {
                let py = y as f64 - d0.y;
                let px0 = xs as f64 - d0.x;
                let mut l1 = l1x * px0 + l1y * py;
                let mut l2 = l2x * px0 + l2y * py;
                let row = (y * w) as usize * 3;
                for x in xs..=xe {
                    if l1 >= EPS && l2 >= EPS && l1 + l2 <= 1.0 - EPS {
                        let u = r0.x + l1 * f1x + l2 * f2x;
                        let v = r0.y + l1 * f1y + l2 * f2y;
                        put(row + x as usize * 3, u, v);
                    }
                    l1 += l1x;
                    l2 += l2x;
                }
            }
        }
    }

    /// Integer pixels of an image covered by the mesh drawn at `shape`: the mask that
    /// [`draw`](Self::draw) writes. Row-major flags, `width × height`.
    pub fn coverage(&self, shape: &Shape, width: u32, height: u32) -> Vec<bool> {
        let mut probe = RgbImage::new(width, height);
        let grid = vec![255.0f32; 3 * self.width * self.height];
        self.draw(&grid, shape, &mut probe);
        probe
            .as_raw()
            .chunks_exact(3)
            .map(|p| p[0] == 255)
            .collect()
    }
}

/// Bilinear lookup of the RGB value at `(x, y)` in an interleaved `w × h` RGB buffer (any
/// element type), clamped to its edge.
#[inline]
pub(crate) fn bilinear_rgb<T: Copy + Into<f64>>(
    data: &[T],
    w: usize,
    h: usize,
    x: f64,
    y: f64,
    out: &mut [f64],
) {
    let x = x.clamp(0.0, (w - 1) as f64);
    let y = y.clamp(0.0, (h - 1) as f64);
    let (x0, y0) = (x.floor() as usize, y.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (fx, fy) = (x - x0 as f64, y - y0 as f64);
    let i00 = (y0 * w + x0) * 3;
    let i01 = (y0 * w + x1) * 3;
    let i10 = (y1 * w + x0) * 3;
    let i11 = (y1 * w + x1) * 3;
    let v = |i: usize| -> f64 { data[i].into() };
    for k in 0..3 {
        let top = v(i00 + k) * (1.0 - fx) + v(i01 + k) * fx;
        let bot = v(i10 + k) * (1.0 - fx) + v(i11 + k) * fx;
        out[k] = top * (1.0 - fy) + bot * fy;
    }
}

#[inline]
/// Bilinear sample of a one-value-per-cell grid.
fn bilinear_scalar(grid: &[f32], w: usize, h: usize, x: f64, y: f64) -> f32 {
    let x = x.clamp(0.0, (w - 1) as f64) as f32;
    let y = y.clamp(0.0, (h - 1) as f64) as f32;
    let (x0, y0) = (x as usize, y as usize);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let top = grid[y0 * w + x0] + (grid[y0 * w + x1] - grid[y0 * w + x0]) * fx;
    let bot = grid[y1 * w + x0] + (grid[y1 * w + x1] - grid[y1 * w + x0]) * fx;
    top + (bot - top) * fy
}

/// The RGB value of a grid texture at `(x, y)` (grid pixels, clamped to the grid),
/// interpolated bilinearly and not yet clamped to 0–255.
#[inline]
fn bilinear_grid_value(grid: &[f32], w: usize, h: usize, x: f64, y: f64) -> [f32; 3] {
    let x = x.clamp(0.0, (w - 1) as f64) as f32;
    let y = y.clamp(0.0, (h - 1) as f64) as f32;
    let (x0, y0) = (x as usize, y as usize);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let i00 = (y0 * w + x0) * 3;
    let i01 = (y0 * w + x1) * 3;
    let i10 = (y1 * w + x0) * 3;
    let i11 = (y1 * w + x1) * 3;
    std::array::from_fn(|k| {
        let top = grid[i00 + k] + (grid[i01 + k] - grid[i00 + k]) * fx;
        let bot = grid[i10 + k] + (grid[i11 + k] - grid[i10 + k]) * fx;
        top + (bot - top) * fy
    })
}

/// [`bilinear_grid`] without the rounding to bytes.
fn bilinear_grid_f32(grid: &[f32], w: usize, h: usize, x: f64, y: f64, out: &mut [f32]) {
    for (o, v) in out.iter_mut().zip(bilinear_grid_value(grid, w, h, x, y)) {
        *o = v.clamp(0.0, 255.0);
    }
}

fn bilinear_grid(grid: &[f32], w: usize, h: usize, x: f64, y: f64, out: &mut [u8]) {
    for (o, v) in out.iter_mut().zip(bilinear_grid_value(grid, w, h, x, y)) {
        *o = (v + 0.5).clamp(0.0, 255.0) as u8;
    }
}
