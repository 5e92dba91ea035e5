//! The codec's rate–quality table on a corpus's test sentences: for each mode and rate, the
//! appearance bit rate, the pose bit rate, the PSNR of the decoded render against the uncoded
//! render and against the corpus frames (over the whole frame, and luma PSNR and SSIM over the
//! face: the convex hull of each frame's landmarks), the parameter error in s.d. units and the objective
//! observer's level (reference = the corpus frames), so rates sit beside the paper's
//! 14.3 (uncoded) / 13.6 (mode one) / 11.0 (mode two).

use super::metrics::{psnr_of_sse, HullRegion};
use super::{EvalError, Method, Metric, ObserverCurve};
use crate::animate::PhoneModels;
use crate::codec::regen::{context_of, decode_for_model, encode_phone_stream};
use crate::codec::{encode, Mode, Regenerator};
use crate::corpus::{CorpusSource, Split};
use crate::model::AppearanceModel;
use image::RgbImage;
use rayon::prelude::*;
use serde::Serialize;

/// Rates of the `rd` rows, kbit/s: from well below the paper's mode two to beyond mode one's
/// half rate.
pub const DEFAULT_RD_KBPS: [f64; 6] = [0.3, 0.6, 0.9, 1.2, 1.8, 2.4];

/// What [`rate_quality`] measures.
#[derive(Clone, Debug, PartialEq)]
pub struct RateOptions {
    /// Target rates of the `rd` rows, kbit/s.
    pub rd_kbps: Vec<f64>,
    /// Degradation the objective observer compares with; `None` skips the observer. The
    /// default is the spatial blur: measured on the built-in talker at t = 14, with the
    /// temporal warp every mode, float32 included, lies farther from the corpus frames than
    /// the level-0 warp (a render differs from its frame in space, not in time), so every
    /// level reads 0; the blur places float32 near 11.7 and separates the modes.
    pub observer: Option<Method>,
    /// Seed of the observer's degradations.
    pub seed: u64,
    /// Use at most this many test sentences (in corpus order).
    pub max_sentences: Option<usize>,
    /// Refine each frame's projection by this many iterations of analysis by synthesis
    /// ([`crate::fit::refine`]) before coding it: the encoder's choice of `c`, which the
    /// decoder does not see. `None` codes the projections.
    pub refine: Option<usize>,
}

impl Default for RateOptions {
    fn default() -> Self {
        RateOptions {
            rd_kbps: DEFAULT_RD_KBPS.to_vec(),
            observer: Some(Method::GaussianBlur),
            seed: 0,
            max_sentences: None,
            refine: None,
        }
    }
}

/// One row of the table: a mode at one rate, pooled over the test sentences.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RateRow {
    /// `float32`, `paper1`, `paper2`, `rd:KBPS`, `phones`, `phones+residual`.
    pub mode: String,
    /// `float32`, `paper`, `rd` or `phones`: the lines of the plot.
    pub family: String,
    /// Appearance bits per second (what the paper reports).
    pub bitrate_bps: f64,
    /// Pose bits per second.
    pub pose_bitrate_bps: f64,
    /// Every bit of the streams (header, pose, CRC included) per frame.
    pub bits_per_frame: f64,
    /// Appearance bits of 32-bit floats over the mode's appearance bits.
    pub compression_vs_float32: f64,
    /// Decoded render against the render of the uncoded parameters, MSE pooled over frames.
    pub psnr_vs_uncoded_db: f64,
    /// Decoded render against the corpus frames.
    pub psnr_vs_original_db: f64,
    /// Luma PSNR inside the convex hull of the corpus landmarks of each frame (the face),
    /// decoded render against the uncoded render, MSE pooled over frames. The whole-frame
    /// figures are mostly background, which the model renders the same at every rate.
    pub face_psnr_vs_uncoded_db: f64,
    /// Luma PSNR inside the landmarks' hull, decoded render against the corpus frames.
    pub face_psnr_vs_original_db: f64,
    /// Mean SSIM inside the landmarks' hull, decoded render against the uncoded render.
    pub face_ssim_vs_uncoded: f64,
    /// Mean SSIM inside the landmarks' hull, decoded render against the corpus frames.
    pub face_ssim_vs_original: f64,
    /// Mean |Δc| / sd over frames and modes, against the uncoded parameters.
    pub param_error_sd: f64,
    /// Mean over sentences of the objective observer's level (0–15), if measured.
    pub observer_level: Option<f64>,
    /// Test sentences coded.
    pub sentences: usize,
    /// Frames coded.
    pub frames: usize,
}

#[derive(Default, Clone)]
struct Acc {
    appearance_bits: u64,
    pose_bits: u64,
    bits: u64,
    frames: usize,
    sse_unc: f64,
    n_unc: u64,
    sse_orig: f64,
    n_orig: u64,
    face_unc: Face,
    face_orig: Face,
    abs_sd: f64,
    n_sd: usize,
    level_sum: f64,
    level_n: usize,
    sentences: usize,
}

fn sse(a: &[RgbImage], b: &[RgbImage]) -> (f64, u64) {
    a.par_iter()
        .zip(b)
        .map(|(x, y)| {
            let s: f64 = x
                .as_raw()
                .iter()
                .zip(y.as_raw())
                .map(|(&p, &q)| {
                    let d = p as f64 - q as f64;
                    d * d
                })
                .sum();
            (s, x.as_raw().len().min(y.as_raw().len()) as u64)
        })
        .reduce(|| (0.0, 0), |(s1, n1), (s2, n2)| (s1 + s2, n1 + n2))
}

/// Face-region sums: luma SSE and pixels inside the hulls, SSIM summed over frames.
#[derive(Default, Clone, Copy)]
struct Face {
    sse: f64,
    n: u64,
    ssim_sum: f64,
    frames: usize,
}

impl Face {
    /// `a` against `b` inside each frame's hull.
    fn of(regions: &[HullRegion], a: &[RgbImage], b: &[RgbImage]) -> Face {
        regions
            .par_iter()
            .zip(a)
            .zip(b)
            .map(|((r, x), y)| {
                let (sse, n) = r.luma_sse(x, y);
                Face {
                    sse,
                    n,
                    ssim_sum: r.ssim(x, y),
                    frames: 1,
                }
            })
            .reduce(Face::default, Face::add)
    }

    fn add(self, o: Face) -> Face {
        Face {
            sse: self.sse + o.sse,
            n: self.n + o.n,
            ssim_sum: self.ssim_sum + o.ssim_sum,
            frames: self.frames + o.frames,
        }
    }

    fn psnr_db(&self) -> f64 {
        psnr_of_sse(self.sse, self.n)
    }

    fn ssim(&self) -> f64 {
        if self.frames == 0 {
            f64::NAN
        } else {
            self.ssim_sum / self.frames as f64
        }
    }
}

fn psnr(sse: f64, n: u64) -> f64 {
    if n == 0 {
        return f64::NAN;
    }
    let mse = sse / n as f64;
    (10.0 * (255.0f64 * 255.0 / mse.max(1e-10)).log10()).min(100.0)
}

/// The modes of the table, in order.
pub(crate) fn table_modes(opts: &RateOptions, phones: bool) -> Vec<Mode> {
    let mut m = vec![Mode::Float32, Mode::Paper1, Mode::Paper2];
    m.extend(opts.rd_kbps.iter().map(|&kbps| Mode::Rd { kbps }));
    if phones {
        m.push(Mode::Phones { residual: false });
        m.push(Mode::Phones { residual: true });
    }
    m
}

fn family(mode: &Mode) -> &'static str {
    match mode {
        Mode::Float32 => "float32",
        Mode::Paper1 | Mode::Paper2 => "paper",
        Mode::Rd { .. } => "rd",
        Mode::Phones { .. } => "phones",
    }
}

/// The rate–quality table on the test sentences of `corpus`: every mode of
/// `table_modes` (the phone rows only with `phone_models`), each stream encoded and then
/// decoded from its bytes. Errors: no test sentence, frames that do not fit the model, a test
/// sentence without an alignment when the phone rows are asked for, a codec error.
pub fn rate_quality(
    model: &AppearanceModel,
    corpus: &dyn CorpusSource,
    phone_models: Option<&PhoneModels>,
    opts: &RateOptions,
) -> Result<Vec<RateRow>, EvalError> {
    let ctx = context_of(model);
    let t = model.n_modes();
    let fps = model.frame_rate();
    let modes = table_modes(opts, phone_models.is_some());
    let regen = phone_models.map(|m| m.regenerator(fps));
    let regen = regen.as_ref().map(|r| r as &dyn Regenerator);
    let mut accs = vec![Acc::default(); modes.len()];
    let mut test = corpus.split_indices(Split::Test);
    if let Some(m) = opts.max_sentences {
        test.truncate(m);
    }
    if test.is_empty() {
        return Err(EvalError::Invalid(
            "the corpus has no test sentences".into(),
        ));
    }
    for &i in &test {
        let s = corpus.load(i)?;
        let mut uncoded = model.project_sequence(&s.info.id, &s.frames, &s.shapes)?;
        if let Some(n) = opts.refine {
            uncoded = crate::fit::refine::refine_track(model, &uncoded, &s.frames, &s.shapes, n)
                .map_err(|e| EvalError::Invalid(e.to_string()))?;
        }
        let uncoded_render: Vec<RgbImage> =
            uncoded.frames.par_iter().map(|p| model.render(p)).collect();
        let regions: Vec<HullRegion> = s
            .shapes
            .iter()
            .zip(&s.frames)
            .map(|(sh, f)| HullRegion::of_shape(sh, f.width(), f.height()))
            .collect();
        let curve = opts
            .observer
            .map(|m| ObserverCurve::new(&s.frames, m, Metric::Psnr, opts.seed));
        for (mode, acc) in modes.iter().zip(accs.iter_mut()) {
            let enc = match mode {
                Mode::Phones { residual } => {
                    let regen = regen.expect("phone rows only with phone models");
                    let al = s.alignment.as_ref().ok_or_else(|| {
                        EvalError::Invalid(format!(
                            "test sentence {:?} has no alignment for the phone mode",
                            s.info.id
                        ))
                    })?;
                    encode_phone_stream(al, residual.then_some((&uncoded, regen)), &ctx)?
                }
                m => encode(&uncoded, &ctx, m)?,
            };
            let dec = decode_for_model(&enc.bytes, model, regen)?;
            let render: Vec<RgbImage> = dec
                .params
                .frames
                .par_iter()
                .map(|p| model.render(p))
                .collect();
            let (su, nu) = sse(&uncoded_render, &render);
            let (so, no) = sse(&s.frames, &render);
            let pe = crate::codec::param_error(&uncoded, &dec.params, model.mode_sd());
            let n_cmp = uncoded.frames.len().min(dec.params.frames.len());
            acc.appearance_bits += dec.stats.appearance_bits;
            acc.pose_bits += dec.stats.pose_bits;
            acc.bits += dec.stats.bits;
            acc.frames += dec.stats.frames;
            acc.sse_unc += su;
            acc.n_unc += nu;
            acc.sse_orig += so;
            acc.n_orig += no;
            acc.face_unc = acc
                .face_unc
                .add(Face::of(&regions, &uncoded_render, &render));
            acc.face_orig = acc.face_orig.add(Face::of(&regions, &s.frames, &render));
            acc.abs_sd += pe.mean_abs_sd * (n_cmp * t) as f64;
            acc.n_sd += n_cmp * t;
            if let Some(c) = &curve {
                acc.level_sum += c.level(&render);
                acc.level_n += 1;
            }
            acc.sentences += 1;
        }
    }
    Ok(modes
        .iter()
        .zip(&accs)
        .map(|(mode, a)| {
            let dur_s = a.frames as f64 / fps;
            RateRow {
                mode: mode.to_string(),
                family: family(mode).to_string(),
                bitrate_bps: a.appearance_bits as f64 / dur_s,
                pose_bitrate_bps: a.pose_bits as f64 / dur_s,
                bits_per_frame: a.bits as f64 / a.frames.max(1) as f64,
                compression_vs_float32: (a.frames * t * 32) as f64
                    / a.appearance_bits.max(1) as f64,
                psnr_vs_uncoded_db: psnr(a.sse_unc, a.n_unc),
                psnr_vs_original_db: psnr(a.sse_orig, a.n_orig),
                face_psnr_vs_uncoded_db: a.face_unc.psnr_db(),
                face_psnr_vs_original_db: a.face_orig.psnr_db(),
                face_ssim_vs_uncoded: a.face_unc.ssim(),
                face_ssim_vs_original: a.face_orig.ssim(),
                param_error_sd: a.abs_sd / a.n_sd.max(1) as f64,
                observer_level: (a.level_n > 0).then(|| a.level_sum / a.level_n as f64),
                sentences: a.sentences,
                frames: a.frames,
            }
        })
        .collect())
}
