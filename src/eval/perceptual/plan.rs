//! The plan of an equivalence test: the reference degraded at every slider level and the test
//! videos, pre-rendered as PNG sprite sheets beside `plan.json` so the slider is instant in a
//! browser (which cannot play Y4M, and needs no ffmpeg this way).

use crate::eval::degrade::{degrade, Method, LEVEL_MAX};
use crate::eval::EvalError;
use image::RgbImage;
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The plan file format version.
pub(crate) const PLAN_VERSION: u32 = 1;
/// The plan's file name inside its folder.
pub const PLAN_FILE: &str = "plan.json";

/// The slider levels a plan uses unless told otherwise: every whole level 0, 1, …, 15.
pub fn default_levels() -> Vec<f64> {
    (0..=LEVEL_MAX as u32).map(f64::from).collect()
}

/// A test video to be judged: the model's name (as it will appear in results) and its frames.
pub struct PlanVideo {
    /// The model's name (`t14`: resynthesis with 14 modes).
    pub model: String,
    /// The frames.
    pub frames: Vec<RgbImage>,
}

/// One pre-rendered sprite sheet: frames left to right, top to bottom, `columns` a row.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sheet {
    /// File name inside the plan folder.
    pub file: String,
    /// Frames in the video.
    pub n_frames: usize,
}

/// The reference degraded to one slider level.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReferenceLevel {
    /// Slider level, 0 (most degraded) to 15 (untouched).
    pub level: f64,
    /// Where the frames are in the plan's contact sheet.
    pub sheet: Sheet,
}

/// A test video of the plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TestVideo {
    /// The model's name (`t14`: resynthesis with 14 modes).
    pub model: String,
    /// Where the frames are in the plan's contact sheet.
    pub sheet: Sheet,
}

/// `plan.json`: everything the page needs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Version of the plan's layout.
    pub version: u32,
    /// Frames per second of the videos.
    pub fps: f64,
    /// The degradation of the reference.
    pub method: String,
    /// Seed of the random draws (the same seed gives the same figures).
    pub seed: u64,
    /// How many times each test video is shown to each viewer.
    pub repeats: usize,
    /// Frame width in pixels.
    pub frame_width_px: u32,
    /// Frame height in pixels.
    pub frame_height_px: u32,
    /// Frames per row in every sprite sheet.
    pub columns: u32,
    /// Ascending slider levels.
    pub levels: Vec<ReferenceLevel>,
    /// The test videos.
    pub tests: Vec<TestVideo>,
}

/// One trial as shown to a viewer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trial {
    /// The trial, counted from 0.
    pub trial: usize,
    /// The model's name (`t14`: resynthesis with 14 modes).
    pub model: String,
    /// Index into `Plan::levels` where the slider starts (random, so no position is favoured).
    pub start_index: usize,
}

/// Frames per row of a sheet of `n` frames: a roughly square grid.
fn columns_for(n: usize) -> u32 {
    ((n as f64).sqrt().ceil() as u32).max(1)
}

/// Packs frames into one sprite sheet image.
pub(crate) fn sprite_sheet(frames: &[RgbImage], columns: u32) -> RgbImage {
    let (w, h) = frames[0].dimensions();
    let rows = (frames.len() as u32).div_ceil(columns);
    let mut sheet = RgbImage::new(w * columns, h * rows);
    for (k, f) in frames.iter().enumerate() {
        let (cx, cy) = (k as u32 % columns, k as u32 / columns);
        image::imageops::replace(&mut sheet, f, (cx * w) as i64, (cy * h) as i64);
    }
    sheet
}

/// Cuts a sprite sheet back into `n_frames` frames of `w × h`.
pub fn unpack_sheet(
    sheet: &RgbImage,
    w: u32,
    h: u32,
    columns: u32,
    n_frames: usize,
) -> Vec<RgbImage> {
    (0..n_frames as u32)
        .map(|k| {
            image::imageops::crop_imm(sheet, (k % columns) * w, (k / columns) * h, w, h).to_image()
        })
        .collect()
}

fn check_frames(what: &str, frames: &[RgbImage], w: u32, h: u32) -> Result<(), EvalError> {
    if frames.is_empty() {
        return Err(EvalError::Invalid(format!("{what}: no frames")));
    }
    if let Some((k, f)) = frames
        .iter()
        .enumerate()
        .find(|(_, f)| f.dimensions() != (w, h))
    {
        return Err(EvalError::Invalid(format!(
            "{what}: frame {k} is {}x{}, expected {w}x{h} like the reference",
            f.width(),
            f.height()
        )));
    }
    Ok(())
}

/// Builds a plan in `dir`: the reference degraded by `method` at each of `levels` and every
/// test video, as sprite sheets, then `dir/plan.json` (written last, atomically, so a plan
/// file only exists once everything it names does). Returns the plan.
#[allow(clippy::too_many_arguments)]
pub fn write_plan(
    dir: &Path,
    reference: &[RgbImage],
    fps: f64,
    tests: &[PlanVideo],
    method: Method,
    levels: &[f64],
    repeats: usize,
    seed: u64,
) -> Result<Plan, EvalError> {
    let (w, h) = reference
        .first()
        .map(|f| f.dimensions())
        .ok_or_else(|| EvalError::Invalid("reference video has no frames".into()))?;
    check_frames("reference", reference, w, h)?;
    if !(fps.is_finite() && fps > 0.0) {
        return Err(EvalError::Invalid(format!("fps {fps} (expected > 0)")));
    }
    if repeats == 0 {
        return Err(EvalError::Invalid("repeats 0 (expected >= 1)".into()));
    }
    if tests.is_empty() {
        return Err(EvalError::Invalid("no test videos".into()));
    }
    let mut sorted: Vec<f64> = levels.to_vec();
    if sorted.is_empty() || sorted.iter().any(|l| !(0.0..=LEVEL_MAX).contains(l)) {
        return Err(EvalError::Invalid(format!(
            "levels {levels:?} (expected at least one, each in 0..=15)"
        )));
    }
    sorted.sort_by(f64::total_cmp);
    sorted.dedup();
    for (i, t) in tests.iter().enumerate() {
        if !super::results::valid_name(&t.model) {
            return Err(EvalError::Invalid(format!(
                "test {i}: model name {:?} must be non-empty, without commas, quotes or control characters",
                t.model
            )));
        }
        if tests[..i].iter().any(|o| o.model == t.model) {
            return Err(EvalError::Invalid(format!(
                "test {i}: model {:?} appears twice",
                t.model
            )));
        }
        check_frames(&format!("test video {:?}", t.model), &t.frames, w, h)?;
    }
    crate::output::create_folder(dir).map_err(|e| EvalError::io(dir, e))?;
    let n_max = tests
        .iter()
        .map(|t| t.frames.len())
        .chain([reference.len()])
        .max()
        .unwrap_or(1);
    let columns = columns_for(n_max);
    let ref_levels: Vec<ReferenceLevel> = sorted
        .par_iter()
        .enumerate()
        .map(|(i, &level)| {
            let frames = degrade(reference, method, level, seed);
            let file = format!("reference-{i:02}.png");
            crate::media::write_png(&dir.join(&file), &sprite_sheet(&frames, columns))?;
            Ok(ReferenceLevel {
                level,
                sheet: Sheet {
                    file,
                    n_frames: frames.len(),
                },
            })
        })
        .collect::<Result<_, EvalError>>()?;
    let test_videos: Vec<TestVideo> = tests
        .par_iter()
        .enumerate()
        .map(|(i, t)| {
            let file = format!("test-{i:02}.png");
            crate::media::write_png(&dir.join(&file), &sprite_sheet(&t.frames, columns))?;
            Ok(TestVideo {
                model: t.model.clone(),
                sheet: Sheet {
                    file,
                    n_frames: t.frames.len(),
                },
            })
        })
        .collect::<Result<_, EvalError>>()?;
    let plan = Plan {
        version: PLAN_VERSION,
        fps,
        method: method.as_str().to_string(),
        seed,
        repeats,
        frame_width_px: w,
        frame_height_px: h,
        columns,
        levels: ref_levels,
        tests: test_videos,
    };
    let path = dir.join(PLAN_FILE);
    let json = serde_json::to_vec_pretty(&plan).expect("plan serialises");
    crate::output::write_bytes_atomic(&path, &json).map_err(|e| EvalError::io(&path, e))?;
    Ok(plan)
}

/// Reads and checks `plan.json`: version, sheets present beside it, names usable.
pub fn read_plan(path: &Path) -> Result<Plan, EvalError> {
    let text = std::fs::read(path).map_err(|e| EvalError::io(path, e))?;
    let plan: Plan = serde_json::from_slice(&text)
        .map_err(|e| EvalError::format(path, format!("not a plan: {e}")))?;
    if plan.version != PLAN_VERSION {
        return Err(EvalError::format(
            path,
            format!("plan version {} (expected {PLAN_VERSION})", plan.version),
        ));
    }
    if plan.levels.is_empty() || plan.tests.is_empty() || plan.repeats == 0 || plan.fps <= 0.0 {
        return Err(EvalError::format(
            path,
            "expected at least one level, one test, repeats >= 1 and fps > 0",
        ));
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    let sheets = plan
        .levels
        .iter()
        .map(|l| &l.sheet)
        .chain(plan.tests.iter().map(|t| &t.sheet));
    for s in sheets {
        if s.file.contains('/') || s.file.contains('\\') || s.file.starts_with('.') {
            return Err(EvalError::format(
                path,
                format!("sheet name {:?} must be a plain file name", s.file),
            ));
        }
        if !dir.join(&s.file).is_file() {
            return Err(EvalError::format(
                path,
                format!("sheet {:?} is missing beside the plan", s.file),
            ));
        }
    }
    for t in &plan.tests {
        if !super::results::valid_name(&t.model) {
            return Err(EvalError::format(
                path,
                format!("model name {:?} is not usable", t.model),
            ));
        }
    }
    Ok(plan)
}

/// FNV-1a of a viewer id, to give each viewer their own deterministic order.
fn fnv1a(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

impl Plan {
    /// The trials `viewer` sees: each test video `repeats` times in a random order (fixed by
    /// the plan's seed and the viewer id), each with a random starting slider position.
    pub fn trials_for(&self, viewer: &str) -> Vec<Trial> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed ^ fnv1a(viewer));
        let mut models: Vec<&str> = (0..self.repeats)
            .flat_map(|_| self.tests.iter().map(|t| t.model.as_str()))
            .collect();
        models.shuffle(&mut rng);
        models
            .into_iter()
            .enumerate()
            .map(|(trial, m)| Trial {
                trial,
                model: m.to_string(),
                start_index: rng.random_range(0..self.levels.len()),
            })
            .collect()
    }
}
