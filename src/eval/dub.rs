//! Dubbing measured by self-reenactment: each held-out sentence's footage dubbed with its own
//! speech, against its real frames and the corpus's landmarks (the truth).
//!
//! Three ways of filling the lower face, all composited the same way
//! ([`crate::animate::dub`]): `neutral` pastes the silence mouth (a still mouth at rest),
//! `dub` the mouth generated from the sentence's phones, and `own_face` the footage's own `c`
//! (the ceiling: what the compositing alone costs).

use super::metrics::{landmark_error_px, mouth_rect, psnr_rect_db, ssim_rect};
use super::quality::MOUTH_MARGIN;
use super::EvalError;
use crate::animate::dub::{DubOptions, Dubber};
use crate::animate::{Generator, TalkingHead};
use crate::corpus::{CorpusSource, Split};
use crate::fit::track::{track, Start};
use crate::fit::Fitter;
use crate::geometry::landmarks::MOUTH;
use crate::phonetics::{Alignment, Phone, Segment};
use rayon::prelude::*;

/// The three lower faces compared, in report order.
pub const METHODS: [&str; 3] = ["neutral", "dub", "own_face"];

/// One method's figures over every frame of the split.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DubRow {
    /// `neutral`, `dub` or `own_face` (the footage's own face composited back: the ceiling).
    pub method: &'static str,
    /// Mean distance of the dubbed face's 20 mouth landmarks from the truth's, pixels.
    pub mouth_lmd_px: f64,
    /// PSNR over the mouth's box (the truth's mouth with a 30% margin), frame mean, dB.
    pub mouth_psnr_db: f64,
    /// SSIM over the same box, frame mean.
    pub mouth_ssim: f64,
}

/// What [`evaluate_dub`] measured.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DubReport {
    /// One row per method of [`METHODS`].
    pub rows: Vec<DubRow>,
    /// Sentences dubbed.
    pub sentences: usize,
    /// Frames dubbed.
    pub frames: usize,
    /// Mean share of a frame's pixels the lower-face mask let change.
    pub masked_share: f64,
    /// Pixels that changed outside the mask (0 when nothing outside the mouth region moves).
    pub changed_outside_mask: u64,
    /// Whether the footage was tracked (else its true landmarks were projected).
    pub tracked: bool,
}

/// Dubs every sentence of `split` that has an alignment with its own phones (MLPG from
/// `head`'s phone models) and measures the three methods against its frames. The footage's
/// `(pose, c)` come from projecting its true landmarks, or with `fitter` from tracking it as
/// `dub` does (from an automatic search on its first frame).
pub fn evaluate_dub(
    head: &TalkingHead,
    corpus: &dyn CorpusSource,
    split: Split,
    opts: DubOptions,
    fitter: Option<&Fitter>,
) -> Result<DubReport, EvalError> {
    let dubber = Dubber::new(&head.model, opts.clone())?;
    let fps = head.fps();
    // Per method: sums of mouth error, PSNR, SSIM; then frames.
    let mut sums = [[0.0f64; 3]; 3];
    let mut frames = 0usize;
    let mut sentences = 0usize;
    let mut masked = 0.0;
    let mut changed_outside = 0u64;
    for i in corpus.split_indices(split) {
        let s = corpus.load(i).map_err(|e| EvalError::Sentence {
            sentence: i.to_string(),
            source: e,
        })?;
        let Some(alignment) = &s.alignment else {
            continue;
        };
        let n = s.frames.len();
        let tracked_shapes = match fitter {
            Some(f) => track(f, &s.frames, &Start::Search, &|_, _| {})
                .map_err(|source| EvalError::SentenceFit {
                    sentence: s.info.id.clone(),
                    source,
                })?
                .into_iter()
                .map(|r| r.shape)
                .collect(),
            None => s.shapes.clone(),
        };
        let tracked = head
            .model
            .project_sequence(&s.info.id, &s.frames, &tracked_shapes)?
            .frames;
        let speech = head.frames_for_alignment(alignment, n, Generator::Mlpg)?;
        let rest = head.frames_for_alignment(&silence(n as f64 / fps), n, Generator::Mlpg)?;
        let per_frame: Vec<Result<FrameFigures, EvalError>> = (0..n)
            .into_par_iter()
            .map(|k| {
                let truth = &s.shapes[k];
                let footage = &s.frames[k];
                let rect = mouth_rect(truth, MOUTH_MARGIN, footage.width(), footage.height());
                let mut out = [[0.0; 3]; 3];
                let mut share = 0.0;
                let mut outside = 0;
                for (m, src) in [&rest[k].c, &speech[k].c, &tracked[k].c].iter().enumerate() {
                    let params = dubber.params(&tracked[k], src);
                    let d = dubber.frame(footage, &tracked[k], &params)?;
                    out[m] = [
                        landmark_error_px(
                            std::slice::from_ref(&d.shape),
                            std::slice::from_ref(truth),
                            MOUTH,
                        ),
                        psnr_rect_db(&d.image, footage, rect),
                        ssim_rect(&d.image, footage, rect),
                    ];
                    if m == 1 {
                        share = d.masked_share;
                        outside = changed_outside_mask(&d.image, footage, &d.mask);
                    }
                }
                Ok((out, share, outside))
            })
            .collect();
        for r in per_frame {
            let (f, share, outside) = r?;
            for m in 0..3 {
                for j in 0..3 {
                    sums[m][j] += f[m][j].min(99.0);
                }
            }
            masked += share;
            changed_outside += outside;
        }
        frames += n;
        sentences += 1;
    }
    if frames == 0 {
        return Err(EvalError::Format {
            path: "corpus".into(),
            message: format!("no {split:?} sentence with an alignment to dub"),
        });
    }
    let nf = frames as f64;
    Ok(DubReport {
        rows: METHODS
            .iter()
            .zip(sums)
            .map(|(&method, s)| DubRow {
                method,
                mouth_lmd_px: s[0] / nf,
                mouth_psnr_db: s[1] / nf,
                mouth_ssim: s[2] / nf,
            })
            .collect(),
        sentences,
        frames,
        masked_share: masked / nf,
        changed_outside_mask: changed_outside,
        tracked: fitter.is_some(),
    })
}

/// Per method `[mouth error, PSNR, SSIM]`, the masked share and the pixels changed outside
/// the mask, of one frame.
type FrameFigures = ([[f64; 3]; 3], f64, u64);

/// Pixels of `a` that differ from `b` where `mask` is 0.
fn changed_outside_mask(a: &image::RgbImage, b: &image::RgbImage, mask: &[f32]) -> u64 {
    a.as_raw()
        .chunks_exact(3)
        .zip(b.as_raw().chunks_exact(3))
        .zip(mask)
        .filter(|((p, q), &w)| w <= 0.0 && p != q)
        .count() as u64
}

/// One silence over `seconds`.
fn silence(seconds: f64) -> Alignment {
    Alignment {
        segments: vec![Segment {
            phone: Phone::Sil,
            start_s: 0.0,
            end_s: seconds.max(1e-3),
        }],
        words: Vec::new(),
    }
}
