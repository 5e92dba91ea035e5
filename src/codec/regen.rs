//! The codec seen from a trained model: the [`CodecContext`] of an [`AppearanceModel`], the
//! phone stream encoded with (or without) the residual a `phones+residual` stream carries, and
//! decoding for a model. The trajectory generator comes in as a [`Regenerator`] (the animate
//! stage's `PhoneModels::regenerator`), so the codec never depends on it.

use super::{CodecContext, CodecError, Decoded, Encoded, Regenerator};
use crate::model::params::{FrameParams, Params};
use crate::model::AppearanceModel;
use crate::phonetics::Alignment;

/// The codec context of a model: its mode s.d.s, fingerprint and frame rate.
pub fn context_of(model: &AppearanceModel) -> CodecContext<'_> {
    CodecContext {
        mode_sd: model.mode_sd(),
        fingerprint: model.fingerprint(),
        fps: model.frame_rate(),
    }
}

/// The message for a phone stream or phone encoding with a model that has no phone models.
pub const NO_PHONE_MODELS: &str =
    "the model file has no phone models (PHMD section): retrain it with alignments to use the phone mode";

/// The residual a `phones+residual` stream codes: the true track minus what the decoder's
/// generator makes from the alignment on the frame grid; poses are the true ones.
pub(crate) fn residual_for(
    params: &Params,
    alignment: &Alignment,
    regen: &dyn Regenerator,
    fps: f64,
) -> Result<Params, CodecError> {
    let n = params.frames.len();
    let t = params.frames.first().map_or(0, |f| f.c.len());
    let grid = super::phones::on_frames(alignment, fps, n)?;
    let gen = super::phones::regenerate(regen, &grid, n, t)?;
    let frames = params
        .frames
        .iter()
        .zip(&gen)
        .enumerate()
        .map(|(k, (f, g))| {
            if f.c.len() != t {
                return Err(CodecError::Input(format!(
                    "frame {k} has {} appearance parameters, frame 0 has {t}",
                    f.c.len()
                )));
            }
            Ok(FrameParams {
                pose: f.pose,
                c: &f.c - g,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Params {
        sentence: params.sentence.clone(),
        frames,
    })
}

/// Encodes `alignment` as a phone stream; with `residual = Some((track, regen))`, a
/// `phones+residual` stream that also codes the true `track` minus what `regen` makes of the
/// alignment (`residual_for`).
pub fn encode_phone_stream(
    alignment: &Alignment,
    residual: Option<(&Params, &dyn Regenerator)>,
    ctx: &CodecContext,
) -> Result<Encoded, CodecError> {
    match residual {
        None => super::encode_phones(alignment, None, ctx),
        Some((track, regen)) => {
            let res = residual_for(track, alignment, regen, ctx.fps)?;
            super::encode_phones(alignment, Some(&res), ctx)
        }
    }
}

/// Decodes a stream of any mode for `model`; phone streams use `regen` (an error saying the
/// model needs retraining when absent), and a phone stream without a residual, which sends no
/// pose, is given the model's mean pose.
pub fn decode_for_model(
    bytes: &[u8],
    model: &AppearanceModel,
    regen: Option<&dyn Regenerator>,
) -> Result<Decoded, CodecError> {
    let ctx = context_of(model);
    let mut d = match super::decode_with(bytes, &ctx, regen) {
        Err(CodecError::NeedsRegenerator) => return Err(CodecError::NoPhoneModels),
        r => r?,
    };
    if d.stats.mode == "phones" {
        let pose = model.mean_pose();
        for f in &mut d.params.frames {
            f.pose = pose;
        }
    }
    Ok(d)
}
