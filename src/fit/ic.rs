//! Project-out inverse compositional fitting (Matthews & Baker 2004) of the shape sub-model
//! and pose, with texture variation, brightness and contrast projected out of the residual.
//!
//! Per pyramid level everything that depends only on the model is precomputed: the template
//! (mean texture) and its gradient on the reference grid, the steepest-descent images
//! `SD = ∇T · ∂W/∂p` for the 4 similarity and `t_s` shape parameters, their projection
//! orthogonal to the texture subspace `B = orth[A, 1, ā]`, and the update matrix
//! `R = (SDᵀSD)⁻¹ SDᵀ`. An iteration then samples the image at the current landmarks,
//! normalises its mean and deviation to the template's, takes `δp = R (g − T)` and composes the
//! warp with `W(δp)⁻¹` (landmarks moved by the per-vertex mean of the current triangle affine
//! maps), then projects the landmarks back onto the shape model within ±`limit_sd` standard
//! deviations.

use super::pyramid;
use crate::geometry::blur::{blur_in_place, gaussian_taps};
use crate::geometry::warp::{bilinear_rgb, RefPixel, ReferenceFrame};
use crate::geometry::{Pose, Shape};
use crate::model::AppearanceModel;
use image::RgbImage;
use nalgebra::{DMatrix, DVector, Point2};

/// One pyramid level's precomputed fitting data.
#[derive(Clone, Debug)]
pub(crate) struct Level {
    pub(crate) frame: ReferenceFrame,
    /// The frame's pixels the fit samples: all of them, or a regular subset of a frame
    /// denser than [`super::FitOptions::grid_density`].
    samples: Vec<RefPixel>,
    /// Template (model mean texture, model units), three values for each of `samples`.
    template: Vec<f64>,
    t_mean: f64,
    t_sd: f64,
    /// `n_params × D` update matrix.
    update: DMatrix<f64>,
    /// `n_params × t_s`: the shape prior's pull on the increment, `δp += prior · b`.
    prior: DMatrix<f64>,
    /// Its first [`RESIDUAL_MODES`] texture modes with brightness and contrast: the subspace
    /// the residual measure projects out (cheap enough to rank many starts).
    residual_out: DMatrix<f64>,
    /// `136 × n_params` landmark derivatives on the grid (similarity, then shape modes).
    grid_basis: DMatrix<f64>,
    /// Triangles touching each landmark.
    vertex_triangles: Vec<Vec<usize>>,
    /// Combined-model fitting: texture for `c = 0` and its `D × t` basis (model units).
    c_offset: Vec<f64>,
    c_basis: DMatrix<f64>,
    /// `(4 + t) × D` update and `(4 + t) × t` prior matrices of the combined fit.
    c_update: DMatrix<f64>,
    c_prior: DMatrix<f64>,
    /// `136 × (4 + t)` landmark derivatives of the combined fit on the grid.
    c_grid_basis: DMatrix<f64>,
    /// The coarse level's smoothing of sampled textures (`None` at the finest level).
    blur: Option<GridBlur>,
    /// Weight of each texture value in the fit: 0 on the mesh's outermost ring, where the
    /// samples mix the face with whatever is behind it, rising to 1 inside.
    weights: Vec<f64>,
}

/// Width (image pixels) of the ring along the mesh's edge that the fit leaves out, and of
/// the ramp after it.
const EDGE_RING_PX: f64 = 1.0;
const EDGE_RAMP_PX: f64 = 1.0;

/// Per texture value (three a pixel), the fit's weight by the pixel's distance from the
/// mesh's outside: 0 within [`EDGE_RING_PX`], rising linearly over [`EDGE_RAMP_PX`] to 1.
/// `image_px_per_cell` converts grid distances to image pixels.
fn edge_weights(frame: &ReferenceFrame, image_px_per_cell: f64) -> Vec<f64> {
    let (w, h) = (frame.width, frame.height);
    let mut dist = vec![u32::MAX; w * h];
    for p in &frame.pixels {
        dist[p.y as usize * w + p.x as usize] = u32::MAX - 1;
    }
    let mut queue = std::collections::VecDeque::new();
    for (i, d) in dist.iter_mut().enumerate() {
        if *d == u32::MAX {
            *d = 0;
            queue.push_back(i);
        }
    }
    while let Some(i) = queue.pop_front() {
        let (x, y) = (i % w, i / w);
        let next = dist[i] + 1;
        for j in [
            (x > 0).then(|| i - 1),
            (x + 1 < w).then(|| i + 1),
            (y > 0).then(|| i - w),
            (y + 1 < h).then(|| i + w),
        ]
        .into_iter()
        .flatten()
        {
            if dist[j] == u32::MAX - 1 {
                dist[j] = next;
                queue.push_back(j);
            }
        }
    }
    frame
        .pixels
        .iter()
        .flat_map(|p| {
            let d = dist[p.y as usize * w + p.x as usize] as f64 * image_px_per_cell;
            let v = ((d - EDGE_RING_PX) / EDGE_RAMP_PX).clamp(0.0, 1.0);
            [v; 3]
        })
        .collect()
}

/// Multiplies row `i` of `m` by `w[i]`.
fn weigh_rows(m: &mut DMatrix<f64>, w: &[f64]) {
    for j in 0..m.ncols() {
        for (v, &k) in m.column_mut(j).iter_mut().zip(w) {
            *v *= k;
        }
    }
}

/// A Gaussian blur of textures on a reference grid that sees only the mesh's pixels:
/// `blur(v·m) / blur(m)` with `m` the mesh mask (normalised convolution).
#[derive(Clone, Debug)]
struct GridBlur {
    taps: Vec<f64>,
    width: usize,
    height: usize,
    /// Grid cell of each texture pixel.
    cells: Vec<usize>,
    /// `1 / blur(m)` at each texture pixel.
    inv_weight: Vec<f64>,
}

impl GridBlur {
    /// The blur of deviation `sigma` (grid pixels) on `frame`'s grid.
    fn new(frame: &ReferenceFrame, sigma: f64) -> GridBlur {
        let taps = gaussian_taps(sigma);
        let (width, height) = (frame.width, frame.height);
        let cells: Vec<usize> = frame
            .pixels
            .iter()
            .map(|p| p.y as usize * width + p.x as usize)
            .collect();
        let mut mask = vec![0.0f64; width * height];
        for &c in &cells {
            mask[c] = 1.0;
        }
        blur_in_place(&mut mask, width, height, 1, &taps);
        let inv_weight = cells.iter().map(|&c| 1.0 / mask[c].max(1e-12)).collect();
        GridBlur {
            taps,
            width,
            height,
            cells,
            inv_weight,
        }
    }

    /// Blurs an RGB texture (`3 × n_pixels` values) in place.
    fn apply(&self, tex: &mut [f64]) {
        let mut grid = vec![0.0f64; 3 * self.width * self.height];
        for (&c, v) in self.cells.iter().zip(tex.chunks_exact(3)) {
            grid[3 * c..3 * c + 3].copy_from_slice(v);
        }
        blur_in_place(&mut grid, self.width, self.height, 3, &self.taps);
        for ((&c, &k), v) in self
            .cells
            .iter()
            .zip(&self.inv_weight)
            .zip(tex.chunks_exact_mut(3))
        {
            for (o, &g) in v.iter_mut().zip(&grid[3 * c..3 * c + 3]) {
                *o = g * k;
            }
        }
    }
}

/// How thinly to sample a grid that has `oversampling` times too many cells each way: one
/// in `round(oversampling²)` pixels, 1 to 4.
pub(crate) fn lattice_stride(oversampling: f64) -> usize {
    let n = oversampling * oversampling;
    if n.is_finite() {
        (n.round() as usize).clamp(1, 4)
    } else {
        1
    }
}

/// Whether `px` is on the lattice that keeps one in `n` pixels: every `n`-th along
/// `x + k·y`, `k` spreading them evenly (a checkerboard for 2, diagonals for 3, rows of
/// spacing 4 staggered by 2 for 4).
fn on_lattice(px: &RefPixel, n: usize) -> bool {
    let k = match n {
        3 | 4 => 2,
        _ => 1,
    };
    (px.x as usize + k * px.y as usize).is_multiple_of(n)
}

/// The values (three a pixel) of the pixels `keep` (`n` = 1: all of them, unchanged).
fn pick_values(v: &[f64], keep: &[usize], n: usize) -> Vec<f64> {
    if n == 1 {
        return v.to_vec();
    }
    keep.iter()
        .flat_map(|&i| v[3 * i..3 * i + 3].iter().copied())
        .collect()
}

/// `(H + D)⁻¹` by Cholesky (LU if that fails, zeros if singular).
fn inverse(mut hess: DMatrix<f64>, diag: &[f64]) -> DMatrix<f64> {
    let n = hess.nrows();
    let ridge = 1e-9 * hess.diagonal().max().max(1e-12);
    for j in 0..n {
        hess[(j, j)] += ridge + diag[j];
    }
    hess.clone()
        .cholesky()
        .map(|c| c.inverse())
        .or_else(|| hess.try_inverse())
        .unwrap_or_else(|| DMatrix::zeros(n, n))
}

/// Texture modes the residual measure projects out (the rest is mostly noise).
pub(crate) const RESIDUAL_MODES: usize = 40;

/// Mean and standard deviation of a texture.
fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / n;
    (m, var.sqrt().max(1e-9))
}

/// Spreads a texture over `frame`'s grid (nearest mesh pixel outside the mesh).
fn to_grid(frame: &ReferenceFrame, tex: &[f64]) -> Vec<f64> {
    let mut g = vec![0.0; 3 * frame.width * frame.height];
    for (cell, &src) in g.chunks_exact_mut(3).zip(&frame.fill) {
        let s = src as usize * 3;
        cell.copy_from_slice(&tex[s..s + 3]);
    }
    g
}

/// Gram–Schmidt (twice) of the columns of `m`, dropping columns that are (nearly) dependent.
fn orthonormal(m: &DMatrix<f64>) -> DMatrix<f64> {
    let mut cols: Vec<DVector<f64>> = Vec::new();
    for j in 0..m.ncols() {
        let mut v = m.column(j).into_owned();
        let n0 = v.norm();
        if n0 < 1e-12 {
            continue;
        }
        for _ in 0..2 {
            for q in &cols {
                let d = q.dot(&v);
                v.axpy(-d, q, 1.0);
            }
        }
        let n = v.norm();
        if n > 1e-8 * n0 {
            cols.push(v / n);
        }
    }
    DMatrix::from_columns(&cols)
}

impl Level {
    /// Precomputes level `level` (0 = full resolution) of `model`.
    ///
    /// `prior_weight` κ weighs a Gaussian prior on the shape parameters: the fit minimises
    /// `|e|² + (κ σ_n)² Σ b_j²/λ_j` (λ_j the mode variances; σ_n the training textures' deviation
    /// the kept texture modes leave out, divided by the image pixels per grid pixel where the
    /// grid is the denser), so modes the texture hardly constrains (a brow on the mesh's
    /// edge) stay near the mean, and more so where the model explains the image less well.
    ///
    /// `smooth` is the deviation (grid pixels) of a Gaussian applied to every model texture
    /// at this level; the images fitted at this level must be blurred to match (see
    /// [`super::Fitter::pyramid`]).
    ///
    /// `stride` (1 to 4, from [`lattice_stride`]) thins the samples: the finest level keeps
    /// one in `stride` of the model's own pixels (exact model textures, no resampling), a
    /// coarse level's resampled grid is `√stride` times sparser each way (see
    /// [`super::FitOptions::grid_density`]).
    pub fn new(
        model: &AppearanceModel,
        level: usize,
        prior_weight: f64,
        smooth: f64,
        stride: usize,
    ) -> Level {
        let (stride, coarse_density) = if level == 0 {
            (stride.max(1), 1.0)
        } else {
            (1, 1.0 / (stride.max(1) as f64).sqrt())
        };
        let f = pyramid::level_scale(level) * coarse_density;
        let full = model.reference_frame();
        let mean = model.mean_shape();
        let g0 = full.to_grid;
        let own_grid = f == 1.0;
        let frame = if own_grid {
            full.clone()
        } else {
            let (x0, y0, _, _) = mean.bounds();
            let s = g0.scale * f;
            let to_grid = Pose {
                scale: s,
                rotation_rad: 0.0,
                tx_px: 2.0 - s * x0,
                ty_px: 2.0 - s * y0,
            };
            ReferenceFrame::from_parts(&mean, full.triangles.clone(), to_grid)
        };
        let d = frame.texture_len();
        let tm = model.texture_model();
        // Resample full-resolution textures onto this level's pixels (and smooth them).
        let resample_raw = |tex: &[f64]| -> Vec<f64> {
            if own_grid {
                return tex.to_vec();
            }
            let grid = to_grid(full, tex);
            let mut out = vec![0.0; d];
            let (gl, g0s) = (frame.to_grid, g0.scale);
            for (px, o) in frame.pixels.iter().zip(out.chunks_exact_mut(3)) {
                let ux = (px.x as f64 - gl.tx_px) / gl.scale;
                let uy = (px.y as f64 - gl.ty_px) / gl.scale;
                let (fx, fy) = (g0s * ux + g0.tx_px, g0s * uy + g0.ty_px);
                bilinear_rgb(&grid, full.width, full.height, fx, fy, o);
            }
            out
        };
        // Smoothing inside the mesh only (normalised convolution on the grid), the same for
        // the model's textures here and the image's samples in `error`: what lies around the
        // face (a moving background, which the model's mean frame does not show) cannot pull
        // the fit.
        // The blur works on the whole grid's pixels: only coarse levels, which keep them all.
        debug_assert!(
            stride == 1 || smooth == 0.0,
            "a blurred level is not thinned"
        );
        let blur = (smooth > 0.0).then(|| GridBlur::new(&frame, smooth));
        let resample = |tex: &[f64]| -> Vec<f64> {
            let mut out = resample_raw(tex);
            if let Some(b) = &blur {
                b.apply(&mut out);
            }
            out
        };
        let template = resample(tm.pca.mean.as_slice());
        let keep_px: Vec<usize> = (0..frame.pixels.len())
            .filter(|&i| on_lattice(&frame.pixels[i], stride))
            .collect();
        let pick = |v: &[f64]| -> Vec<f64> { pick_values(v, &keep_px, stride) };
        let (t_mean, t_sd) = mean_sd(&pick(&template));
        // The noise the prior is weighed against: the training textures' variance the kept
        // modes leave out, per value, counted once per image pixel where the grid samples
        // the image more densely than its pixels.
        let kept: f64 = tm.pca.variances.iter().sum();
        let residual_sd = ((tm.pca.total_variance - kept).max(0.0)
            / tm.pca.mean.len().max(1) as f64)
            .sqrt()
            .max(1e-3 * t_sd);
        let ratio = model.mean_pose().scale * pyramid::level_scale(level) / frame.to_grid.scale;
        // Image pixels per kept sample, each way.
        let sample_ratio = ratio * (stride as f64).sqrt();
        let noise_sd = residual_sd / sample_ratio.clamp(1e-3, 1.0);
        let weights = pick(&edge_weights(&frame, ratio));
        let d = 3 * keep_px.len();
        let nb = tm.pca.n_modes();
        let mut tex = DMatrix::zeros(d, nb + 2);
        for j in 0..nb {
            let col = pick(&resample(tm.pca.basis.column(j).as_slice()));
            tex.set_column(j, &DVector::from_vec(col));
        }
        tex.set_column(nb, &DVector::from_element(d, 1.0));
        tex.set_column(nb + 1, &DVector::from_vec(pick(&template)));
        weigh_rows(&mut tex, &weights);
        let texture_out = orthonormal(&tex);
        let keep = nb.min(RESIDUAL_MODES);
        let mut rtex = DMatrix::zeros(d, keep + 2);
        rtex.columns_mut(0, keep).copy_from(&tex.columns(0, keep));
        rtex.columns_mut(keep, 2).copy_from(&tex.columns(nb, 2));
        let residual_out = orthonormal(&rtex);

        // Landmark derivatives on the grid: similarity about the centroid, then shape modes.
        let sm = model.shape_model();
        let ts = sm.pca.n_modes();
        let np = 4 + ts;
        let s0 = &frame.shape_px;
        let c = s0.centroid();
        let nl = s0.len();
        let mut gb = DMatrix::zeros(2 * nl, np);
        for (k, p) in s0.points.iter().enumerate() {
            let (dx, dy) = (p.x - c.x, p.y - c.y);
            gb[(2 * k, 0)] = dx;
            gb[(2 * k + 1, 0)] = dy;
            gb[(2 * k, 1)] = -dy;
            gb[(2 * k + 1, 1)] = dx;
            gb[(2 * k, 2)] = 1.0;
            gb[(2 * k + 1, 3)] = 1.0;
        }
        let gs = frame.to_grid.scale;
        for j in 0..ts {
            for r in 0..2 * nl {
                gb[(r, 4 + j)] = sm.pca.basis[(r, j)] * gs;
            }
        }

        // Template gradient (central differences on the padded grid).
        let grid = to_grid(&frame, &template);
        let (w, h) = (frame.width, frame.height);
        let at = |x: usize, y: usize, k: usize| grid[(y * w + x) * 3 + k];
        let mut sd = DMatrix::zeros(d, np);
        for (i, px) in keep_px.iter().map(|&i| &frame.pixels[i]).enumerate() {
            let (x, y) = (px.x as usize, px.y as usize);
            let (xl, xr) = (x.saturating_sub(1), (x + 1).min(w - 1));
            let (yu, yd) = (y.saturating_sub(1), (y + 1).min(h - 1));
            let tri = frame.triangles[px.triangle as usize];
            for j in 0..np {
                let mut wx = 0.0;
                let mut wy = 0.0;
                for (v, &lam) in tri.iter().zip(&px.bary) {
                    wx += lam * gb[(2 * *v as usize, j)];
                    wy += lam * gb[(2 * *v as usize + 1, j)];
                }
                for k in 0..3 {
                    let gx = (at(xr, y, k) - at(xl, y, k)) / (xr - xl).max(1) as f64;
                    let gy = (at(x, yd, k) - at(x, yu, k)) / (yd - yu).max(1) as f64;
                    sd[(3 * i + k, j)] = gx * wx + gy * wy;
                }
            }
        }
        // The combined fit's Jacobian: similarity, then ∂/∂c of (warped image − model texture).
        let cm = model.combined_model();
        let t = cm.pca.n_modes();
        let qs = cm.pca.basis.rows(0, ts) / cm.r;
        let qa = cm
            .pca
            .basis
            .rows(ts, cm.pca.basis.nrows() - ts)
            .into_owned();
        let qb = &cm.pca.mean;
        let full_offset = &tm.pca.mean + &tm.pca.basis * qb.rows(ts, qb.len() - ts);
        let full_basis = &tm.pca.basis * &qa;
        let c_offset = pick(&resample(full_offset.as_slice()));
        let mut c_basis = DMatrix::zeros(d, t);
        for j in 0..t {
            let col = pick(&resample(full_basis.column(j).as_slice()));
            c_basis.set_column(j, &DVector::from_vec(col));
        }
        let mut jac = DMatrix::zeros(d, 4 + t);
        jac.columns_mut(0, 4).copy_from(&sd.columns(0, 4));
        let sdc = sd.columns(4, ts) * &qs - &c_basis;
        jac.columns_mut(4, t).copy_from(&sdc);
        weigh_rows(&mut jac, &weights);
        let mut c_grid_basis = DMatrix::zeros(2 * nl, 4 + t);
        c_grid_basis.columns_mut(0, 4).copy_from(&gb.columns(0, 4));
        c_grid_basis
            .columns_mut(4, t)
            .copy_from(&(gb.columns(4, ts) * &qs));
        let lam_c = (prior_weight * noise_sd).powi(2);
        let mut cdiag = vec![0.0; 4 + t];
        for (j, v) in cm.pca.variances.iter().enumerate() {
            cdiag[4 + j] = lam_c / v.max(1e-12);
        }
        let jt = jac.transpose();
        let cinv = inverse(&jt * &jac, &cdiag);
        let c_update = &cinv * jt;
        let mut c_prior = DMatrix::zeros(4 + t, t);
        for j in 0..t {
            c_prior.set_column(j, &(cinv.column(4 + j) * cdiag[4 + j]));
        }

        // Project out the texture subspace, then R = (SDᵀSD)⁻¹ SDᵀ.
        weigh_rows(&mut sd, &weights);
        let proj = texture_out.tr_mul(&sd);
        sd -= &texture_out * proj;
        let sdt = sd.transpose();
        let mut hess = &sdt * &sd;
        let ridge = 1e-9 * hess.diagonal().max().max(1e-12);
        for j in 0..np {
            hess[(j, j)] += ridge;
        }
        let lam = (prior_weight * noise_sd).powi(2);
        let mut pdiag = vec![0.0; np];
        for (j, v) in sm.pca.variances.iter().enumerate() {
            pdiag[4 + j] = lam / v.max(1e-12);
            hess[(4 + j, 4 + j)] += pdiag[4 + j];
        }
        let inv = hess
            .clone()
            .cholesky()
            .map(|c| c.inverse())
            .or_else(|| hess.clone().try_inverse())
            .unwrap_or_else(|| DMatrix::zeros(np, np));
        let update = &inv * sdt;
        let mut prior = DMatrix::zeros(np, ts);
        for j in 0..ts {
            prior.set_column(j, &(inv.column(4 + j) * pdiag[4 + j]));
        }

        let mut vertex_triangles = vec![Vec::new(); nl];
        for (ti, t) in frame.triangles.iter().enumerate() {
            for &v in t {
                vertex_triangles[v as usize].push(ti);
            }
        }
        let samples = keep_px.iter().map(|&i| frame.pixels[i]).collect();
        Level {
            frame,
            samples,
            template: pick(&template),
            t_mean,
            t_sd,
            update,
            prior,
            residual_out,
            grid_basis: gb,
            vertex_triangles,
            c_offset,
            c_basis,
            c_update,
            c_prior,
            c_grid_basis,
            blur,
            weights,
        }
    }

    /// The number of values the residual counts: the squared weights' sum.
    fn weight_sq_sum(&self) -> f64 {
        self.weights.iter().map(|w| w * w).sum::<f64>().max(1.0)
    }

    /// The image sampled at `shape` (this level's pixels), smoothed as the model is here.
    fn sample(&self, image: &RgbImage, shape: &Shape, buf: &mut Vec<f64>) {
        buf.resize(3 * self.samples.len(), 0.0);
        self.frame.sample_pixels(&self.samples, image, shape, buf);
        if let Some(b) = &self.blur {
            b.apply(buf);
        }
    }

    /// The image sampled at `shape` (this level's pixels) with its mean and deviation set to
    /// the template's, minus the template.
    fn error(&self, image: &RgbImage, shape: &Shape, buf: &mut Vec<f64>) {
        self.sample(image, shape, buf);
        let (m, s) = mean_sd(buf);
        let k = self.t_sd / s;
        for ((e, t), w) in buf.iter_mut().zip(&self.template).zip(&self.weights) {
            *e = ((*e - m) * k + self.t_mean - t) * w;
        }
    }

    /// Root-mean-square residual after projecting out the texture subspace, relative to the
    /// template's standard deviation (0 = the model explains the image exactly).
    pub fn residual(&self, image: &RgbImage, shape: &Shape) -> f64 {
        let mut e = Vec::new();
        self.error(image, shape, &mut e);
        let ev = DVector::from_vec(e);
        let b = self.residual_out.tr_mul(&ev);
        let r = ev - &self.residual_out * b;
        (r.norm_squared() / self.weight_sq_sum()).sqrt() / self.t_sd
    }

    /// One inverse compositional step: the landmarks (this level's pixels) after composing the
    /// current warp with the inverse of the estimated increment.
    /// `b` is the current shape parameters (for the prior).
    pub fn step(
        &self,
        image: &RgbImage,
        shape: &Shape,
        b: &DVector<f64>,
        buf: &mut Vec<f64>,
    ) -> Shape {
        self.error(image, shape, buf);
        let e = nalgebra::DVectorView::from_slice(buf, buf.len());
        let mut dp = &self.update * e;
        dp += &self.prior * b;
        let ds = &self.grid_basis * dp;
        self.move_landmarks(shape, &ds, -1.0)
    }

    /// The model texture for `c` at this level (model units).
    fn model_texture(&self, c: &DVector<f64>) -> DVector<f64> {
        let mut t = DVector::from_column_slice(&self.c_offset);
        t.gemv(1.0, &self.c_basis, c, 1.0);
        t
    }

    /// Relative RMS difference between the normalised image texture at `shape` (this level's
    /// pixels) and the model texture for `c`.
    pub(crate) fn combined_residual(
        &self,
        image: &RgbImage,
        shape: &Shape,
        c: &DVector<f64>,
    ) -> f64 {
        let mut buf = Vec::new();
        let t = self.model_texture(c);
        self.combined_error(image, shape, &t, &mut buf);
        (buf.iter().map(|v| v * v).sum::<f64>() / self.weight_sq_sum()).sqrt() / self.t_sd
    }

    fn combined_error(
        &self,
        image: &RgbImage,
        shape: &Shape,
        t: &DVector<f64>,
        buf: &mut Vec<f64>,
    ) {
        self.sample(image, shape, buf);
        let (m, s) = mean_sd(buf);
        let (tm, ts) = mean_sd(t.as_slice());
        let k = ts / s;
        for ((e, tv), w) in buf.iter_mut().zip(t.iter()).zip(&self.weights) {
            *e = ((*e - m) * k + tm - tv) * w;
        }
    }

    /// One combined-model Gauss–Newton step (fixed Jacobian, Cootes et al. 2001, derived
    /// analytically from the template gradient): the landmarks moved by the similarity and
    /// shape increment, and the increment of `c`.
    pub(crate) fn combined_step(
        &self,
        image: &RgbImage,
        shape: &Shape,
        c: &DVector<f64>,
        buf: &mut Vec<f64>,
    ) -> (Shape, DVector<f64>) {
        let t = self.model_texture(c);
        self.combined_error(image, shape, &t, buf);
        let e = nalgebra::DVectorView::from_slice(buf, buf.len());
        let mut dp = &self.c_update * e;
        dp += &self.c_prior * c;
        dp.neg_mut();
        let ds = &self.c_grid_basis * &dp;
        let moved = self.move_landmarks(shape, &ds, 1.0);
        (moved, dp.rows(4, dp.len() - 4).into_owned())
    }

    /// Landmarks (this level's pixels) moved by `sign · ds` (grid coordinates) through the
    /// per-vertex mean of the current triangle affine maps.
    fn move_landmarks(&self, shape: &Shape, ds: &DVector<f64>, sign: f64) -> Shape {
        let s0 = &self.frame.shape_px.points;
        let lin: Vec<[f64; 4]> = self
            .frame
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| s0[i as usize]);
                let [pa, pb, pc] = t.map(|i| shape.points[i as usize]);
                affine_linear(a, b, c, pa, pb, pc)
            })
            .collect();
        let mut out = shape.clone();
        for (k, p) in out.points.iter_mut().enumerate() {
            let ts = &self.vertex_triangles[k];
            if ts.is_empty() {
                continue;
            }
            let mut m = [0.0; 4];
            for &t in ts {
                for q in 0..4 {
                    m[q] += lin[t][q];
                }
            }
            let n = ts.len() as f64;
            let (dx, dy) = (ds[2 * k], ds[2 * k + 1]);
            p.x += sign * (m[0] * dx + m[1] * dy) / n;
            p.y += sign * (m[2] * dx + m[3] * dy) / n;
        }
        out
    }
}

/// The 2×2 linear part `[m00 m01; m10 m11]` of the affine map taking triangle `(a, b, c)` to
/// `(pa, pb, pc)` (identity if the source is degenerate).
fn affine_linear(
    a: Point2<f64>,
    b: Point2<f64>,
    c: Point2<f64>,
    pa: Point2<f64>,
    pb: Point2<f64>,
    pc: Point2<f64>,
) -> [f64; 4] {
    let (u1, u2) = (b - a, c - a);
    let det = u1.x * u2.y - u2.x * u1.y;
    if det.abs() < 1e-12 {
        return [1.0, 0.0, 0.0, 1.0];
    }
    let (v1, v2) = (pb - pa, pc - pa);
    // M = [v1 v2] [u1 u2]⁻¹
    let inv = [u2.y / det, -u2.x / det, -u1.y / det, u1.x / det];
    [
        v1.x * inv[0] + v2.x * inv[2],
        v1.x * inv[1] + v2.x * inv[3],
        v1.y * inv[0] + v2.y * inv[2],
        v1.y * inv[1] + v2.y * inv[3],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid_pixel(x: u32, y: u32) -> RefPixel {
        RefPixel {
            x,
            y,
            triangle: 0,
            bary: [1.0, 0.0, 0.0],
        }
    }

    #[test]
    fn the_lattice_keeps_one_pixel_in_n_spread_evenly() {
        for n in 1..=4usize {
            let kept: Vec<(i64, i64)> = (0..40u32)
                .flat_map(|y| (0..40u32).map(move |x| (x, y)))
                .filter(|&(x, y)| on_lattice(&grid_pixel(x, y), n))
                .map(|(x, y)| (x as i64, y as i64))
                .collect();
            assert!(
                kept.len().abs_diff(1600 / n) <= 1,
                "one in {n}: {}",
                kept.len()
            );
            // Every pixel inside has a kept one within √n (no gaps, no clusters).
            for y in 4..36i64 {
                for x in 4..36i64 {
                    let d2 = kept
                        .iter()
                        .map(|&(kx, ky)| (kx - x).pow(2) + (ky - y).pow(2))
                        .min()
                        .unwrap();
                    assert!(d2 as f64 <= n as f64, "one in {n}: ({x}, {y}) is {d2}");
                }
            }
        }
    }

    #[test]
    fn the_stride_takes_about_one_sample_an_image_pixel() {
        assert_eq!(lattice_stride(1.0), 1);
        assert_eq!(lattice_stride(1.1), 1);
        assert_eq!(lattice_stride(2f64.sqrt()), 2);
        assert_eq!(lattice_stride(3f64.sqrt()), 3);
        assert_eq!(lattice_stride(5.0), 4);
        assert_eq!(lattice_stride(0.5), 1);
        assert_eq!(lattice_stride(0.0), 1);
        assert_eq!(lattice_stride(f64::INFINITY), 1);
    }
}
