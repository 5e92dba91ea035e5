//! The acoustic model: Sphinx's phonetically tied mixtures (one codebook of Gaussians a base
//! phone, per-senone mixture weights over its phone's codebook) and the likelihood of a
//! feature frame under any senone.

use super::band::CepstralPrior;
use super::features::FrontEnd;
use super::sphinx::{ModelFileError, SphinxFiles, WordPos};
use crate::phonetics::Phone;
use std::path::Path;

macro_rules! shipped {
    ($($name:literal),*) => {
        /// The shipped US-English model's files (CMU Sphinx, BSD-2; `models/en-us/`).
        pub const BUILTIN_FILES: &[(&str, &[u8])] = &[
            $(($name, include_bytes!(concat!("../../models/en-us/", $name)))),*
        ];
    };
}
shipped!(
    "feat.params",
    "mdef",
    "means",
    "variances",
    "sendump",
    "transition_matrices",
    "noisedict"
);

/// The most `Σ (μ − c)² / (2σ²)` a block's densities may reach and still be scored in the
/// expanded form: f32 keeps about 10⁻⁷ of it, so at most about 10⁻³ nats lost.
const MAX_EXPANDED_NATS: f64 = 1e4;

/// Gaussians kept per codebook and stream when scoring a frame (Sphinx's `-topn`).
pub const DEFAULT_TOP_N: usize = 4;

/// One codebook's Gaussians for one stream, laid out for scoring all densities at once:
/// `ln N(x) = log_norm − Σ_d y_d (p_d y_d + q_d)` with `y = x − c`, `p = 1 / (2σ²)` and
/// `q = −2 (μ − c) p`, two fused multiply–adds a dimension where `(x − μ)² p` takes four.
/// `c`, the block's mean of the means, keeps the expanded terms small. A block where they
/// stay large (a density with a floored variance away from `c`: the shipped model has some)
/// would lose nats to f32 cancellation, and is scored directly as `(x − μ)² p` instead.
#[derive(Clone, Debug)]
struct Block {
    /// `c`, per dimension (zero for a direct block).
    centre: Vec<f32>,
    /// Scored as `(x − μ)² p`: `cross` holds `μ`.
    direct: bool,
    /// `q = −(μ − c) / σ²` (a direct block: `μ`), `[dimension][density]`.
    cross: Vec<f32>,
    /// `p = 1 / (2 σ²)`, `[dimension][density]`.
    half_precision: Vec<f32>,
    /// `−½ Σ ln(2π σ²) − Σ (μ − c)² p` per density (a direct block: `−½ Σ ln(2π σ²)`).
    log_norm: Vec<f32>,
}

/// The acoustic model, ready to score frames.
#[derive(Clone, Debug)]
pub struct AcousticModel {
    /// The parsed model files.
    pub files: SphinxFiles,
    /// Where it came from (`builtin:en-us` or a folder).
    pub source: String,
    blocks: Vec<Block>,
    top_n: usize,
    fingerprint: std::sync::OnceLock<u32>,
    /// What speech looks like to this model, for audio lacking some filters.
    cepstral_prior: std::sync::OnceLock<Option<CepstralPrior>>,
    /// Whether the means were adapted to a talker.
    pub adapted: bool,
}

/// The `top_n` best Gaussians of every codebook and stream for one frame.
#[derive(Clone, Debug)]
pub struct FrameScores {
    top_n: usize,
    n_stream: usize,
    /// `[codebook][stream][k]`: density index and ln density.
    index: Vec<u16>,
    score: Vec<f32>,
    /// `[codebook][stream][k]`: each density relative to its list's best, e^(score − best).
    relative: Vec<f32>,
    /// `[codebook][stream][k]`: where each density's mixture weights (one byte a senone)
    /// start in the stored weights, so a senone's score finds each with one addition (the
    /// weights' reader refuses more than fit in 32 bits).
    row: Vec<u32>,
    /// `[codebook]`: the sum over streams of each list's best ln density.
    peak: Vec<f32>,
}

impl FrameScores {
    /// Fills codebook `cb`'s relative densities, weight rows and peak from its scores, for
    /// weights of `n_density` densities a stream and `n_sen` senones.
    fn summarise(&mut self, cb: usize, n_density: usize, n_sen: usize) {
        let mut peak = 0f32;
        for s in 0..self.n_stream {
            let slot = (cb * self.n_stream + s) * self.top_n;
            let best = self.score[slot];
            peak += best;
            for j in slot..slot + self.top_n {
                self.relative[j] = (self.score[j] - best).exp();
                self.row[j] = ((s * n_density + self.index[j] as usize) * n_sen) as u32;
            }
        }
        self.peak[cb] = peak;
    }
}

impl AcousticModel {
    /// The shipped US-English model (compiled into the program, no files needed).
    pub fn builtin() -> AcousticModel {
        let files = SphinxFiles::parse("builtin:en-us", |name| {
            BUILTIN_FILES
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(_, b)| std::borrow::Cow::Borrowed(*b))
                .ok_or_else(|| ModelFileError::new(name, "not shipped"))
        })
        .expect("the shipped acoustic model is valid (tested)");
        AcousticModel::from_files(files, "builtin:en-us".into())
    }

    /// A Sphinx PTM model from a folder holding `feat.params mdef means variances sendump
    /// transition_matrices noisedict`.
    pub fn load(dir: &Path) -> Result<AcousticModel, ModelFileError> {
        let d = dir.display().to_string();
        let files = SphinxFiles::parse(&d, |name| {
            let p = dir.join(name);
            std::fs::read(&p)
                .map(std::borrow::Cow::Owned)
                .map_err(|e| ModelFileError::new(&p.display().to_string(), e.to_string()))
        })?;
        Ok(AcousticModel::from_files(files, d))
    }

    /// A model over parsed files.
    pub fn from_files(files: SphinxFiles, source: String) -> AcousticModel {
        let mut m = AcousticModel {
            blocks: Vec::new(),
            files,
            source,
            top_n: DEFAULT_TOP_N,
            fingerprint: std::sync::OnceLock::new(),
            cepstral_prior: std::sync::OnceLock::new(),
            adapted: false,
        };
        m.rebuild();
        m
    }

    /// A CRC-32 naming the base model: of its variances, mixture weights and transitions,
    /// which adaptation (of the means) leaves alone.
    pub fn base_fingerprint(&self) -> u32 {
        *self.fingerprint.get_or_init(|| {
            let mut h = crc32fast::Hasher::new();
            for v in [&self.files.variances, &self.files.transitions] {
                for x in v.iter() {
                    h.update(&x.to_le_bytes());
                }
            }
            h.update(self.files.mixture_weights.stored_bytes());
            h.finalize()
        })
    }

    /// Recomputes the scoring layout from `files` (after the means change).
    pub(crate) fn rebuild(&mut self) {
        let shape = &self.files.shape;
        let nd = shape.n_density;
        let dim = shape.dim();
        let mut blocks = Vec::with_capacity(shape.n_codebook * shape.stream_len.len());
        for cb in 0..shape.n_codebook {
            let mut offset = 0;
            for &len in &shape.stream_len {
                let base = cb * nd * dim + offset * nd;
                // The block's densities, one row of `len` values each.
                let means = &self.files.means[base..base + nd * len];
                let vars = &self.files.variances[base..base + nd * len];
                let rows = || means.chunks_exact(len).zip(vars.chunks_exact(len));
                let mut centre = vec![-0.0f64; len];
                for row in means.chunks_exact(len) {
                    for (c, &m) in centre.iter_mut().zip(row) {
                        *c += m as f64;
                    }
                }
                centre.iter_mut().for_each(|c| *c /= nd as f64);
                // Σ (μ − c)² p of each density: what the expanded form carries in f32.
                let expanded: Vec<f64> = rows()
                    .map(|(mu, va)| {
                        mu.iter()
                            .zip(va)
                            .zip(&centre)
                            .map(|((&m, &v), &c)| {
                                let m = m as f64 - c;
                                m * m * (0.5 / v as f64)
                            })
                            .sum()
                    })
                    .collect();
                let direct = expanded.iter().any(|&e| e > MAX_EXPANDED_NATS);
                if direct {
                    centre.iter_mut().for_each(|c| *c = 0.0);
                }
                let mut cross = vec![0f32; len * nd];
                let mut half_precision = vec![0f32; len * nd];
                let mut log_norm = vec![0f32; nd];
                for (g, (mu, va)) in rows().enumerate() {
                    // −½ ln Π 2πv: one logarithm a density, not one a dimension (they were
                    // a tenth of a short clip's instructions); the sum of logarithms where
                    // the product would leave f64's range.
                    let mut product = 1f64;
                    for (d, ((&m, &v), &c)) in mu.iter().zip(va).zip(&centre).enumerate() {
                        let v = v as f64;
                        let p = 0.5 / v;
                        let m = m as f64 - c;
                        cross[d * nd + g] = if direct { m } else { -2.0 * m * p } as f32;
                        half_precision[d * nd + g] = p as f32;
                        product *= 2.0 * std::f64::consts::PI * v;
                    }
                    let ln = if product.is_normal() {
                        -0.5 * product.ln()
                    } else {
                        va.iter()
                            .map(|&v| -0.5 * (2.0 * std::f64::consts::PI * v as f64).ln())
                            .sum()
                    };
                    log_norm[g] = if direct { ln } else { ln - expanded[g] } as f32;
                }
                let centre: Vec<f32> = centre.iter().map(|&c| c as f32).collect();
                blocks.push(Block {
                    centre,
                    direct,
                    cross,
                    half_precision,
                    log_norm,
                });
                offset += len;
            }
        }
        self.blocks = blocks;
    }

    /// A front end computing this model's features.
    pub fn front_end(&self) -> FrontEnd {
        FrontEnd::new(&self.files.params)
    }

    /// `audio` at this model's rate, and `front`'s features of it, `factor` a model frame:
    /// the filters above half the rate it was recorded at estimated from the ones below
    /// ([`super::band`]).
    pub fn features<'a>(
        &self,
        front: &FrontEnd,
        audio: &'a crate::media::Audio,
        factor: usize,
    ) -> (
        std::borrow::Cow<'a, crate::media::Audio>,
        super::features::Features,
    ) {
        let band_hz = audio.sample_rate as f64 / 2.0;
        let audio = super::audio::resample(audio, self.files.params.sample_rate_hz as u32);
        let feats =
            front.features_in_band(&audio.samples, factor, band_hz, || self.cepstral_prior());
        (audio, feats)
    }

    /// The prior over static cepstra of this model's densities: the first `n_cep` values of
    /// the first stream (`None` when it is shorter). Built once, from the means the model
    /// had on first use; copies made after that keep it.
    fn cepstral_prior(&self) -> Option<&CepstralPrior> {
        self.cepstral_prior
            .get_or_init(|| {
                let shape = &self.files.shape;
                let (nd, dim) = (shape.n_density, shape.dim());
                let len = *shape.stream_len.first()?;
                let nc = self.files.params.n_cep;
                if len < nc {
                    return None;
                }
                let rows = (0..shape.n_codebook).flat_map(|cb| {
                    (0..nd).map(move |g| {
                        let base = cb * nd * dim + g * len;
                        (
                            &self.files.means[base..base + nc],
                            &self.files.variances[base..base + nc],
                        )
                    })
                });
                Some(CepstralPrior::of_densities(nc, rows))
            })
            .as_ref()
    }

    /// Sets how many Gaussians a codebook keeps per frame (at least 1).
    pub fn set_top_n(&mut self, n: usize) {
        self.top_n = n.clamp(1, self.files.shape.n_density);
    }

    /// Gaussian codebooks (one a base phone).
    pub fn n_codebooks(&self) -> usize {
        self.files.shape.n_codebook
    }

    fn n_stream(&self) -> usize {
        self.files.shape.stream_len.len()
    }

    /// Empty scores to fill with [`AcousticModel::score_frame`].
    pub fn new_frame_scores(&self) -> FrameScores {
        let n = self.n_codebooks() * self.n_stream() * self.top_n;
        FrameScores {
            top_n: self.top_n,
            n_stream: self.n_stream(),
            index: vec![0; n],
            score: vec![f32::NEG_INFINITY; n],
            relative: vec![0.0; n],
            row: vec![0; n],
            peak: vec![f32::NEG_INFINITY; self.n_codebooks()],
        }
    }

    /// Scores feature vector `x` under the codebooks for which `wanted(codebook)` holds,
    /// keeping each one's best Gaussians.
    pub fn score_frame(&self, x: &[f32], wanted: impl Fn(usize) -> bool, out: &mut FrameScores) {
        self.score_frames(&[x], wanted, std::slice::from_mut(out));
    }

    /// Scores several frames at once under the wanted codebooks (each codebook's Gaussians
    /// are read from memory once for all the frames, which is what limits the speed).
    pub fn score_frames(
        &self,
        frames: &[&[f32]],
        wanted: impl Fn(usize) -> bool,
        outs: &mut [FrameScores],
    ) {
        let nd = self.files.shape.n_density;
        let ns = self.n_stream();
        let k = self.top_n;
        let mut acc = vec![0f32; nd];
        for cb in 0..self.n_codebooks() {
            if !wanted(cb) {
                continue;
            }
            let mut offset = 0;
            for s in 0..ns {
                let len = self.files.shape.stream_len[s];
                let b = &self.blocks[cb * ns + s];
                let slot = (cb * ns + s) * k;
                for (x, out) in frames.iter().zip(outs.iter_mut()) {
                    gaussian_scores(
                        &x[offset..offset + len],
                        b,
                        nd,
                        &mut acc,
                        &mut out.index[slot..slot + k],
                        &mut out.score[slot..slot + k],
                    );
                }
                offset += len;
            }
            let n_sen = self.files.mdef.n_sen;
            for out in outs.iter_mut().take(frames.len()) {
                out.summarise(cb, nd, n_sen);
            }
        }
    }

    /// ln p(frame | senone) from a frame's codebook scores (its phone's codebook must have
    /// been scored).
    pub fn senone_score(&self, senone: usize, fs: &FrameScores) -> f32 {
        let cb = self.files.mdef.sen_to_ci[senone] as usize;
        let peak = fs.peak[cb];
        if peak == f32::NEG_INFINITY {
            return peak;
        }
        // The shipped model's shape (3 streams, the default top 4) with the bounds known.
        if fs.n_stream == 3 && fs.top_n == DEFAULT_TOP_N {
            return self.senone_terms(senone, cb, peak, fs, 3, DEFAULT_TOP_N);
        }
        self.senone_terms(senone, cb, peak, fs, fs.n_stream, fs.top_n)
    }

    /// [`AcousticModel::senone_score`] for `ns` streams of `k` densities each.
    #[inline(always)]
    fn senone_terms(
        &self,
        senone: usize,
        cb: usize,
        peak: f32,
        fs: &FrameScores,
        ns: usize,
        k: usize,
    ) -> f32 {
        let w = &self.files.mixture_weights;
        // Π over streams of Σ weight · e^(score − best): the smallest a stream's sum can be
        // is its best density's weight (≥ e^-26.1), so a product of three stays clear of
        // f32's underflow (e^-87); more streams take a logarithm every three.
        let bytes = &w.stored_bytes()[senone..];
        let lists = cb * ns * k..(cb + 1) * ns * k;
        let (rows, relative) = (&fs.row[lists.clone()], &fs.relative[lists]);
        let mut total = peak;
        let mut product = 1f32;
        for (s, (rows, relative)) in rows
            .chunks_exact(k)
            .zip(relative.chunks_exact(k))
            .enumerate()
        {
            let mut sum = 0f32;
            for (&r, &q) in rows.iter().zip(relative) {
                sum += w.linear(bytes[r as usize]) * q;
            }
            product *= sum;
            if s % 3 == 2 && s + 1 < ns {
                total += product.ln();
                product = 1.0;
            }
        }
        total + product.ln()
    }

    /// The posterior of each kept Gaussian of `senone`'s stream `stream` for the frame
    /// (density index, probability), from the frame's codebook scores.
    pub fn gaussian_posteriors(
        &self,
        senone: usize,
        stream: usize,
        fs: &FrameScores,
    ) -> Vec<(usize, f64)> {
        let cb = self.files.mdef.sen_to_ci[senone] as usize;
        let ns = fs.n_stream;
        let k = fs.top_n;
        let w = &self.files.mixture_weights;
        let slot = (cb * ns + stream) * k;
        let terms: Vec<(usize, f64)> = (0..k)
            .map(|j| {
                let g = fs.index[slot + j] as usize;
                (g, (w.ln(senone, stream, g) + fs.score[slot + j]) as f64)
            })
            .filter(|(_, v)| v.is_finite())
            .collect();
        let best = terms.iter().map(|t| t.1).fold(f64::NEG_INFINITY, f64::max);
        let sum: f64 = terms.iter().map(|t| (t.1 - best).exp()).sum();
        terms
            .into_iter()
            .map(|(g, v)| (g, (v - best).exp() / sum))
            .collect()
    }

    /// The model's base phone id for one of our phones (`sil`/`sp` → `SIL`).
    pub fn ci_of(&self, p: Phone) -> usize {
        let name = if p.is_silence() {
            "SIL".to_string()
        } else {
            p.name().to_ascii_uppercase()
        };
        self.files.mdef.ci_id(&name).unwrap_or(self.files.mdef.sil)
    }

    /// The model phone for `base` between `left` and `right` (base ids) at `pos`.
    pub fn phone_in_context(&self, base: usize, left: usize, right: usize, pos: WordPos) -> usize {
        self.files.mdef.triphone(base, left, right, pos)
    }
}

/// ln N(x; μ, σ²) of every density of a block (into the scratch `out`), and the best `k`
/// of them (see [`top_k`]).
fn gaussian_scores(
    x: &[f32],
    b: &Block,
    nd: usize,
    out: &mut [f32],
    idx: &mut [u16],
    score: &mut [f32],
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU has the features the function was compiled for.
            unsafe { gaussian_scores_avx2(x, b, nd, out, idx, score) };
            return;
        }
    }
    block_scores::<false>(x, b, nd, out);
    top_k(out, idx, score);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn gaussian_scores_avx2(
    x: &[f32],
    b: &Block,
    nd: usize,
    out: &mut [f32],
    idx: &mut [u16],
    score: &mut [f32],
) {
    block_scores::<true>(x, b, nd, out);
    // SAFETY: this function's caller checked the CPU has AVX2.
    top_k_with(out, idx, score, |v| argmax_avx2(v));
}

/// [`argmax`] in AVX2: each lane's best value and its index in two registers (the compiler
/// turns the portable version's index updates into scalar moves). The same answer as
/// [`argmax`], ties included: the first of equal values within a lane, then the lowest lane.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn argmax_avx2(v: &[f32]) -> (f32, usize) {
    use std::arch::x86_64::*;
    let chunks = v.chunks_exact(8);
    let rest = chunks.remainder();
    let mut best = _mm256_set1_ps(f32::NEG_INFINITY);
    let mut at = _mm256_setzero_si256();
    let mut here = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let step = _mm256_set1_epi32(8);
    for c in chunks {
        // SAFETY: `c` holds 8 f32s; the load is unaligned.
        let x = _mm256_loadu_ps(c.as_ptr());
        let better = _mm256_cmp_ps::<_CMP_GT_OQ>(x, best);
        best = _mm256_blendv_ps(best, x, better);
        at = _mm256_blendv_epi8(at, here, _mm256_castps_si256(better));
        here = _mm256_add_epi32(here, step);
    }
    let (mut lanes, mut idx) = ([0f32; 8], [0u32; 8]);
    _mm256_storeu_ps(lanes.as_mut_ptr(), best);
    _mm256_storeu_si256(idx.as_mut_ptr() as *mut __m256i, at);
    let mut m = (f32::NEG_INFINITY, 0usize);
    for j in 0..8 {
        if lanes[j] > m.0 {
            m = (lanes[j], idx[j] as usize);
        }
    }
    let start = v.len() - rest.len();
    for (i, &x) in rest.iter().enumerate() {
        if x > m.0 {
            m = (x, start + i);
        }
    }
    m
}

/// Every density's score of a block, in its form (expanded or direct).
#[inline(always)]
fn block_scores<const FMA: bool>(x: &[f32], b: &Block, nd: usize, out: &mut [f32]) {
    if b.direct {
        gaussian_scores_portable::<FMA, true>(x, b, nd, out);
    } else {
        gaussian_scores_portable::<FMA, false>(x, b, nd, out);
    }
}

/// Thirty-two densities at a time, their sums kept in registers across the dimensions;
/// `FMA` fuses each multiply–add (only where the CPU has the instruction: elsewhere
/// `mul_add` is a slow library call), so scores differ in their last bits between CPUs with
/// and without it (the recordings' cues came out the same either way).
#[inline(always)]
fn gaussian_scores_portable<const FMA: bool, const DIRECT: bool>(
    x: &[f32],
    b: &Block,
    nd: usize,
    out: &mut [f32],
) {
    // a − x (p x + q), or for a direct block a − p (x − μ)²
    let less = |a: f32, xd: f32, p: f32, q: f32| {
        if DIRECT {
            let diff = xd - q;
            if FMA {
                (-(diff * p)).mul_add(diff, a)
            } else {
                a - diff * diff * p
            }
        } else if FMA {
            (-xd).mul_add(xd.mul_add(p, q), a)
        } else {
            a - xd * (xd * p + q)
        }
    };
    const W: usize = 32;
    // The frame relative to the block's centre (on the stack for streams of up to 64).
    let mut stack = [0f32; 64];
    let heap: Vec<f32>;
    let x: &[f32] = if x.len() <= stack.len() {
        for ((y, &v), &c) in stack.iter_mut().zip(x).zip(&b.centre) {
            *y = v - c;
        }
        &stack[..x.len()]
    } else {
        heap = x.iter().zip(&b.centre).map(|(&v, &c)| v - c).collect();
        &heap
    };
    let chunks = nd / W;
    for c in 0..chunks {
        let g0 = c * W;
        let mut a = [0f32; W];
        a.copy_from_slice(&b.log_norm[g0..g0 + W]);
        for (d, &xd) in x.iter().enumerate() {
            let i = d * nd + g0;
            let (Some(q), Some(p)) = (
                b.cross
                    .get(i..i + W)
                    .and_then(|s| <&[f32; W]>::try_from(s).ok()),
                b.half_precision
                    .get(i..i + W)
                    .and_then(|s| <&[f32; W]>::try_from(s).ok()),
            ) else {
                continue;
            };
            for j in 0..W {
                a[j] = less(a[j], xd, p[j], q[j]);
            }
        }
        out[g0..g0 + W].copy_from_slice(&a);
    }
    for g in chunks * W..nd {
        let mut a = b.log_norm[g];
        for (d, &xd) in x.iter().enumerate() {
            let i = d * nd + g;
            a = less(a, xd, b.half_precision[i], b.cross[i]);
        }
        out[g] = a;
    }
}

/// The largest value and its index, lane by lane so the compiler vectorises it (scores are
/// never NaN).
#[inline(always)]
fn argmax(v: &[f32]) -> (f32, usize) {
    let mut lanes = [f32::NEG_INFINITY; 8];
    let mut at = [0u32; 8];
    let chunks = v.chunks_exact(8);
    let rest = chunks.remainder();
    for (ci, c) in chunks.enumerate() {
        let base = (ci * 8) as u32;
        for j in 0..8 {
            let better = c[j] > lanes[j];
            lanes[j] = if better { c[j] } else { lanes[j] };
            at[j] = if better { base + j as u32 } else { at[j] };
        }
    }
    let mut m = (f32::NEG_INFINITY, 0usize);
    for j in 0..8 {
        if lanes[j] > m.0 {
            m = (lanes[j], at[j] as usize);
        }
    }
    let start = v.len() - rest.len();
    for (i, &x) in rest.iter().enumerate() {
        if x > m.0 {
            m = (x, start + i);
        }
    }
    m
}

/// Gaussians further than this (nats) below a block's best are left out of its top list:
/// their share of any mixture is below e^-20.
const TOP_SPAN_NATS: f32 = 20.0;

/// The `k` largest values of `v` (indices and values), best first; values more than
/// `TOP_SPAN_NATS` below the best are dropped (their slots hold −∞). `v` is used as scratch.
#[inline(always)]
fn top_k(v: &mut [f32], idx: &mut [u16], score: &mut [f32]) {
    top_k_with(v, idx, score, argmax)
}

/// [`top_k`] with the given argmax.
#[inline(always)]
fn top_k_with(
    v: &mut [f32],
    idx: &mut [u16],
    score: &mut [f32],
    argmax: impl Fn(&[f32]) -> (f32, usize),
) {
    let mut floor = f32::NEG_INFINITY;
    for j in 0..idx.len() {
        let (m, i) = argmax(v);
        if j == 0 {
            floor = m - TOP_SPAN_NATS;
        }
        if m < floor || m == f32::NEG_INFINITY {
            for r in j..idx.len() {
                score[r] = f32::NEG_INFINITY;
                idx[r] = 0;
            }
            return;
        }
        score[j] = m;
        idx[j] = i as u16;
        v[i] = f32::NEG_INFINITY;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx2_argmax_gives_the_portable_ones_answer_ties_included() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        // Coarse values make ties common; lengths with and without a remainder.
        let mut state = 12345u32;
        for len in [1usize, 7, 8, 9, 64, 128, 131] {
            for _ in 0..200 {
                let v: Vec<f32> = (0..len)
                    .map(|_| {
                        state = state.wrapping_mul(1_103_515_245).wrapping_add(12_345);
                        match state >> 28 {
                            0 => f32::NEG_INFINITY,
                            r => (r % 5) as f32 - 40.0,
                        }
                    })
                    .collect();
                // SAFETY: the CPU has AVX2 (checked above).
                assert_eq!(unsafe { argmax_avx2(&v) }, argmax(&v), "{v:?}");
            }
        }
    }

    #[test]
    fn gaussian_scores_match_the_direct_formula_in_f64_on_the_shipped_model() {
        let am = AcousticModel::builtin();
        let shape = &am.files.shape;
        let (nd, dim) = (shape.n_density, shape.dim());
        let mut state = 99u32;
        let mut noise = || {
            state = state.wrapping_mul(1_103_515_245).wrapping_add(12_345);
            (state >> 8) as f64 / (1u32 << 24) as f64 - 0.5
        };
        let mut worst = 0f64;
        let mut out = vec![0f32; nd];
        for cb in 0..shape.n_codebook {
            let mut offset = 0;
            for (s, &len) in shape.stream_len.iter().enumerate() {
                let b = &am.blocks[cb * shape.stream_len.len() + s];
                let base = cb * nd * dim + offset * nd;
                // Frames near a few densities' means, the floored-variance ones included.
                for g0 in (0..nd).step_by(7) {
                    let at = |g: usize, d: usize| base + g * len + d;
                    let x: Vec<f32> = (0..len)
                        .map(|d| {
                            let i = at(g0, d);
                            let sd = (am.files.variances[i] as f64).sqrt();
                            (am.files.means[i] as f64 + sd * noise()) as f32
                        })
                        .collect();
                    block_scores::<false>(&x, b, nd, &mut out);
                    for (g, &got) in out.iter().enumerate() {
                        let mut want = 0f64;
                        for (d, &xd) in x.iter().enumerate() {
                            let v = am.files.variances[at(g, d)] as f64;
                            let diff = xd as f64 - am.files.means[at(g, d)] as f64;
                            want -= 0.5 * (2.0 * std::f64::consts::PI * v).ln()
                                + diff * diff / (2.0 * v);
                        }
                        worst = worst.max((got as f64 - want).abs() / want.abs().max(1.0));
                    }
                }
                offset += len;
            }
        }
        // Relative to the score's size (a far density's −10⁶ may be off by more nats).
        assert!(worst < 1e-4, "worst relative error {worst}");
    }

    #[test]
    fn top_k_keeps_the_best_in_order() {
        let mut v = [0.5, 3.0, -1.0, 2.0, 7.0, 2.5];
        let mut idx = [0u16; 3];
        let mut sc = [0f32; 3];
        top_k(&mut v, &mut idx, &mut sc);
        assert_eq!(idx, [4, 1, 5]);
        assert_eq!(sc, [7.0, 3.0, 2.5]);
    }
}
