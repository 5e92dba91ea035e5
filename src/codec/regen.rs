//! The codec seen from a trained model: the [`CodecContext`] of an [`AppearanceModel`], the
//! phone-stream [`Regenerator`] that wraps the animate stage's MLPG trajectory generator, the
//! phone models stored in a model file, and the residual a `phones+residual` stream carries.

use super::{CodecContext, CodecError, Decoded, Regenerator};
use crate::animate::{self, Generator, PhoneModels};
use crate::container::Container;
use crate::model::params::{FrameParams, Params};
use crate::model::AppearanceModel;
use crate::phonetics::Alignment;
use nalgebra::DVector;
use std::path::Path;

/// The codec context of a model: its mode s.d.s, fingerprint and frame rate.
pub fn context_of(model: &AppearanceModel) -> CodecContext<'_> {
    CodecContext {
        mode_sd: model.mode_sd(),
        fingerprint: model.fingerprint(),
        fps: model.frame_rate(),
    }
}

/// The phone models in the `PHMD` section of the model file at `path`, or `None` when the
/// file has no such section (a model trained without alignments).
pub fn load_phone_models(path: &Path) -> Result<Option<PhoneModels>, CodecError> {
    let c = Container::load(path).map_err(|e| CodecError::Regenerator(e.to_string()))?;
    match c.get(animate::phone_models::SECTION_TAG) {
        None => Ok(None),
        Some(bytes) => PhoneModels::read_section(bytes)
            .map(Some)
            .map_err(|e| CodecError::Regenerator(format!("{}: {e}", path.display()))),
    }
}

/// What a phone stream decodes with: `animate::generate(.., Generator::Mlpg)` at `fps`.
pub struct MlpgRegenerator<'a> {
    pub models: &'a PhoneModels,
    pub fps: f64,
}

impl Regenerator for MlpgRegenerator<'_> {
    fn generate(
        &self,
        alignment: &Alignment,
        n_frames: usize,
    ) -> Result<Vec<DVector<f64>>, String> {
        animate::generate(self.models, alignment, self.fps, n_frames, Generator::Mlpg)
            .map_err(|e| e.to_string())
    }
}

/// The message for a phone stream or phone encoding with a model that has no phone models.
pub const NO_PHONE_MODELS: &str =
    "the model file has no phone models (PHMD section): retrain it with alignments to use the phone mode";

/// The residual a `phones+residual` stream codes: the true track minus what the decoder's
/// generator makes from the alignment on the frame grid; poses are the true ones.
pub fn residual_for(
    params: &Params,
    alignment: &Alignment,
    regen: &dyn Regenerator,
    fps: f64,
) -> Result<Params, CodecError> {
    let n = params.frames.len();
    let grid = super::phones::on_frames(alignment, fps, n)?;
    let gen = regen.generate(&grid, n).map_err(CodecError::Regenerator)?;
    if gen.len() != n {
        return Err(CodecError::Regenerator(format!(
            "returned {} frames, expected {n}",
            gen.len()
        )));
    }
    let frames = params
        .frames
        .iter()
        .zip(&gen)
        .enumerate()
        .map(|(k, (f, g))| {
            if g.len() != f.c.len() {
                return Err(CodecError::Regenerator(format!(
                    "frame {k}: the phone models give {} parameters, the track has {}",
                    g.len(),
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

/// Decodes a stream of any mode for `model`; phone streams use `phone_models` (an error
/// saying the model needs retraining when absent), and a phone stream without a residual,
/// which sends no pose, is given the model's mean pose.
pub fn decode_for_model(
    bytes: &[u8],
    model: &AppearanceModel,
    phone_models: Option<&PhoneModels>,
) -> Result<Decoded, CodecError> {
    let ctx = context_of(model);
    let regen = phone_models.map(|m| MlpgRegenerator {
        models: m,
        fps: model.frame_rate(),
    });
    let mut d = match super::decode_with(bytes, &ctx, regen.as_ref().map(|r| r as &dyn Regenerator))
    {
        Err(CodecError::NeedsRegenerator) => {
            return Err(CodecError::Regenerator(NO_PHONE_MODELS.into()))
        }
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
