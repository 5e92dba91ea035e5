//! Bilabial closures, the critical articulation of /p b m/: the closure offsets learnt from the
//! talker's own apertures, the appearance model's closure geometry, and the target a /p b m/'s
//! centre frame is held at when generating.

use super::questions::Context;
use super::{Gaussian, PhoneModels, TrainExample};
use crate::animate::AnimateError;
use crate::phonetics::{Manner, Phone, Place};
use std::collections::BTreeMap;

/// Fewest training tokens of a bilabial for its own closure target; thinner phones share the
/// target pooled over /p b m/.
pub const MIN_CLOSURE_TOKENS: u32 = 3;
/// Whether `phone` closes the lips completely (/p b m/): the critical articulation that
/// generation must reach.
pub fn is_bilabial_closure(phone: Phone) -> bool {
    let f = phone.features();
    f.place == Place::Bilabial && matches!(f.manner, Manner::Stop | Manner::Nasal)
}

/// The closure target of one bilabial phone: the mean, over its training tokens, of the c at
/// the frame where the lips were most closed minus the middle-state mean of that token's
/// context. Adding it to a context's middle-state mean gives that context's closure.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct ClosureOffset {
    pub(super) phone: Phone,
    pub(super) offset: Vec<f64>,
    pub(super) tokens: u32,
}

/// Where the centre frame of a /p b m/ is held ([`PhoneModels::closure_target`]): a static
/// mean, and a factor on the state's static precision, per mode.
#[derive(Clone, Debug, PartialEq)]
pub struct ClosureTarget {
    /// The static target of each mode.
    pub mean: Vec<f64>,
    /// The factor on each mode's static precision.
    pub precision_gain: Vec<f64>,
}

/// The inner-lip gap (px, signed: [`crate::geometry::landmarks::inner_lip_gap_px`]) of the
/// appearance model's shape for c, linearised: `gap(c) ≈ gap_at_zero + Σ gradient[d]·c[d]`.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct ClosureGeometry {
    pub(super) gradient: Vec<f64>,
    pub(super) gap_at_zero: f64,
}

impl ClosureGeometry {
    /// The geometry, when it has one finite gradient value per mode and a finite gap.
    pub(super) fn checked(gradient: Vec<f64>, gap_at_zero: f64, n_modes: usize) -> Option<Self> {
        (gradient.len() == n_modes
            && gap_at_zero.is_finite()
            && gradient.iter().all(|g| g.is_finite()))
        .then_some(ClosureGeometry {
            gradient,
            gap_at_zero,
        })
    }
}

impl PhoneModels {
    /// The closure target of every bilabial with tokens in `examples` that have apertures:
    /// per token, the frame of smallest aperture (ties: nearest the phone's centre), its c
    /// less the token's middle-state mean, averaged.
    pub(super) fn learn_closures(
        &self,
        examples: &[TrainExample],
    ) -> Result<Vec<ClosureOffset>, AnimateError> {
        let mut sums: BTreeMap<Phone, (Vec<f64>, u32)> = BTreeMap::new();
        for (e, ex) in examples.iter().enumerate() {
            let Some(ap) = ex.aperture_px else {
                continue;
            };
            if ap.len() != ex.c.len() {
                return Err(AnimateError::BadOptions(format!(
                    "training example {e}: {} apertures for {} frames",
                    ap.len(),
                    ex.c.len()
                )));
            }
            let segs = ex.alignment.frame_segments(self.fps, ex.c.len());
            for (i, seg) in ex.alignment.segments.iter().enumerate() {
                if !is_bilabial_closure(seg.phone) {
                    continue;
                }
                let mid = seg.mid_s();
                let apex = (0..ex.c.len())
                    .filter(|&k| {
                        segs[k] == i
                            && ap[k].is_finite()
                            && ex.flagged_frames.binary_search(&k).is_err()
                    })
                    .min_by(|&a, &b| {
                        let key = |k: usize| (ap[k], (k as f64 / self.fps - mid).abs());
                        let (ka, kb) = (key(a), key(b));
                        ka.0.total_cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
                    });
                let Some(k) = apex else {
                    continue;
                };
                let g = self.gaussian(&Context::of(ex.alignment, i), self.states / 2);
                let entry = sums
                    .entry(seg.phone)
                    .or_insert_with(|| (vec![0.0; self.n_modes], 0));
                for (d, v) in entry.0.iter_mut().enumerate() {
                    *v += ex.c[k][d] - g.mean[d];
                }
                entry.1 += 1;
            }
        }
        Ok(sums
            .into_iter()
            .map(|(phone, (sum, tokens))| ClosureOffset {
                phone,
                offset: sum.iter().map(|v| v / tokens as f64).collect(),
                tokens,
            })
            .collect())
    }

    /// Tells the models how c opens and closes the lips of their appearance model: the signed
    /// inner-lip gap is `gap_at_zero + gradient·c` (px). With it, every /p b m/ is generated
    /// closed at its centre frame ([`closure_target`](Self::closure_target)). Errors when the
    /// gradient's length is not the models' mode count or a value is not finite.
    pub fn set_closure_geometry(
        &mut self,
        gradient: Vec<f64>,
        gap_at_zero: f64,
    ) -> Result<(), AnimateError> {
        let n = gradient.len();
        let geo =
            ClosureGeometry::checked(gradient, gap_at_zero, self.n_modes).ok_or_else(|| {
                AnimateError::BadOptions(format!(
                    "closure geometry of {n} values for {} modes (or not finite)",
                    self.n_modes
                ))
            })?;
        self.closure_geometry = Some(geo);
        Ok(())
    }

    /// The static target of the centre frame of bilabial `phone` whose middle state is `g`:
    /// the state's mean plus the phone's closure offset (`closure_offset`),
    /// then, if the lips would still be apart there, the most likely c under the state's static
    /// variances whose inner-lip gap is zero (with the closure geometry). `None` when neither
    /// is known or `phone` is not a bilabial.
    ///
    /// The precision gains say how firmly each mode is held there. With the closure geometry,
    /// [`PhoneModelOptions::closure_precision_gain`](super::PhoneModelOptions::closure_precision_gain) goes to the modes in proportion to their
    /// share of the gap's variance under the state, so the lips are held shut while modes that
    /// do not move them (lighting, a head turn, the eyes) stay free; a uniform gain would
    /// drag those towards one state's mean over the whole smooth trajectory. Without it, every
    /// mode gets the full gain.
    pub fn closure_target(&self, phone: Phone, g: &Gaussian) -> Option<ClosureTarget> {
        if !is_bilabial_closure(phone) {
            return None;
        }
        let offset = self.closure_offset(phone);
        if offset.is_none() && self.closure_geometry.is_none() {
            return None;
        }
        let n = self.n_modes;
        let gain = self.opts.closure_precision_gain;
        let mut mean: Vec<f64> = g.mean[..n].to_vec();
        if let Some(o) = offset {
            for (v, d) in mean.iter_mut().zip(o.iter()) {
                *v += d;
            }
        }
        let mut precision_gain = vec![gain; n];
        if let Some(geo) = &self.closure_geometry {
            let var = &g.var[..n];
            let gap = geo.gap_at_zero
                + geo
                    .gradient
                    .iter()
                    .zip(&mean)
                    .map(|(a, v)| a * v)
                    .sum::<f64>();
            let spread: f64 = geo.gradient.iter().zip(var).map(|(a, s)| a * a * s).sum();
            if spread > 0.0 {
                if gap > 0.0 {
                    for ((v, a), s) in mean.iter_mut().zip(&geo.gradient).zip(var) {
                        *v -= s * a * gap / spread;
                    }
                }
                for ((p, a), s) in precision_gain.iter_mut().zip(&geo.gradient).zip(var) {
                    *p = 1.0 + (gain - 1.0) * a * a * s / spread;
                }
            }
        }
        Some(ClosureTarget {
            mean,
            precision_gain,
        })
    }

    /// What to add to the static mean of the middle state of bilabial `phone` at the frame of
    /// its closure: the phone's own closure target with at least [`MIN_CLOSURE_TOKENS`]
    /// tokens, else the target pooled over every bilabial, else `None` (no apertures in
    /// training, or not a bilabial).
    pub(crate) fn closure_offset(&self, phone: Phone) -> Option<std::borrow::Cow<'_, [f64]>> {
        if !is_bilabial_closure(phone) {
            return None;
        }
        if let Some(c) = self
            .closures
            .iter()
            .find(|c| c.phone == phone && c.tokens >= MIN_CLOSURE_TOKENS)
        {
            return Some(std::borrow::Cow::Borrowed(&c.offset));
        }
        let total: u32 = self.closures.iter().map(|c| c.tokens).sum();
        if total < MIN_CLOSURE_TOKENS {
            return None;
        }
        let mut pooled = vec![0.0; self.n_modes];
        for c in &self.closures {
            for (p, v) in pooled.iter_mut().zip(&c.offset) {
                *p += v * c.tokens as f64 / total as f64;
            }
        }
        Some(std::borrow::Cow::Owned(pooled))
    }
}
