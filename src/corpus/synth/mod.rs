//! The built-in talker: a synthetic audio-visual corpus with exact landmarks and known truth.
//!
//! Sentences of real CMU-dictionary words are chosen for diphone coverage (`sentences`), timed
//! (`durations`), turned into articulator trajectories by a coarticulation model
//! (`articulators`), drawn as a shaded, anti-aliased face whose 68 landmarks are the control
//! points of the drawn outlines (`face`, `paint`, `raster`), and voiced by a formant
//! synthesiser in sync to the sample (`voice`). Frames are rendered on demand from
//! `(seed, sentence, frame)` alone, so any frame can be made in any order, in parallel.

pub mod articulators;
pub mod durations;
pub mod face;
pub(crate) mod paint;
pub(crate) mod raster;
pub mod sentences;
pub mod voice;
mod write;

pub use articulators::{ArticulatorTrack, Articulators, ARTICULATOR_NAMES};
pub use sentences::PAPER_TEST_SENTENCE;
pub use write::{write_corpus, write_corpus_with};

use super::{CorpusError, CorpusInfo, CorpusSource, Sentence, SentenceInfo, Split};
use crate::geometry::{Pose, Shape};
use crate::media::Audio;
use crate::phonetics::{Alignment, Lexicon};
use face::FaceState;
use paint::Lighting;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::sync::OnceLock;

/// Sentences in the default corpus: about 5,000 frames at 25 fps (checked by `tests/talker.rs`).
pub const DEFAULT_SENTENCES: usize = 53;

/// Settings of the built-in talker.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TalkerConfig {
    /// Number of sentences.
    pub sentences: usize,
    /// Seed of everything random: the same seed gives the same talker.
    pub seed: u64,
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// Frames per second.
    pub fps: f64,
}

impl Default for TalkerConfig {
    /// 25 fps, 360×288, about 5,000 frames, seed 1.
    fn default() -> Self {
        TalkerConfig {
            sentences: DEFAULT_SENTENCES,
            seed: crate::corpus::DEFAULT_SEED,
            width: 360,
            height: 288,
            fps: 25.0,
        }
    }
}

impl TalkerConfig {
    /// The default settings with `n` sentences.
    pub fn with_sentences(n: usize) -> Self {
        TalkerConfig {
            sentences: n,
            ..Default::default()
        }
    }

    /// Checks the settings, naming the bad one and the allowed range.
    pub fn validate(&self) -> Result<(), SynthError> {
        if self.sentences == 0 || self.sentences > 100_000 {
            return Err(SynthError::Config(format!(
                "invalid sentence count {} (expected 1 to 100000)",
                self.sentences
            )));
        }
        if !(32..=4096).contains(&self.width) || !(32..=4096).contains(&self.height) {
            return Err(SynthError::Config(format!(
                "invalid frame size {}x{} (expected each side 32 to 4096 px)",
                self.width, self.height
            )));
        }
        if !(self.fps.is_finite() && self.fps >= 1.0 && self.fps <= 240.0) {
            return Err(SynthError::Config(format!(
                "invalid frame rate {} (expected 1 to 240 fps)",
                self.fps
            )));
        }
        Ok(())
    }
}

/// Errors of the talker.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    /// A setting is out of range (the text says which).
    #[error("{0}")]
    Config(String),
    /// A file or folder could not be written.
    #[error("{path}")]
    Io {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The error underneath.
        source: std::io::Error,
    },
    /// The output folder is not empty (and writing was not forced).
    #[error("{path}: output folder is not empty (use --force to write into it anyway)")]
    NotEmpty {
        /// The file (or the name of the source) it is about.
        path: String,
    },
    /// A file could not be encoded (the text says why).
    #[error("{path}: {message}")]
    Encode {
        /// The file (or the name of the source) it is about.
        path: String,
        /// What is wrong, in words.
        message: String,
    },
    /// A frame or sound file could not be written.
    #[error(transparent)]
    Media(#[from] crate::media::MediaError),
}

/// The nuisance variation of one sentence: head motion, lighting drift, blinks.
#[derive(Clone, Debug)]
struct Nuisance {
    motion: [(f64, f64, f64); 4], // (amplitude, frequency Hz, phase) for tx, ty, rotation, scale
    light_phase: f64,
    gain_phase: f64,
    blinks_s: Vec<f64>,
    brow_phase: f64,
    gaze: (f64, f64),
}

/// One planned sentence: text, alignment, nuisance.
#[derive(Clone, Debug)]
struct Plan {
    info: SentenceInfo,
    alignment: Alignment,
    nuisance: Nuisance,
}

/// The built-in talker as a corpus in memory.
pub struct BuiltinCorpus {
    cfg: TalkerConfig,
    info: CorpusInfo,
    infos: Vec<SentenceInfo>,
    plans: Vec<Plan>,
}

fn lexicon() -> &'static Lexicon {
    static LEX: OnceLock<Lexicon> = OnceLock::new();
    LEX.get_or_init(Lexicon::builtin)
}

fn sentence_rng(seed: u64, index: usize, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream.wrapping_mul(1_000_003).wrapping_add(index as u64));
    r
}

/// Blink profile: closes fast, opens a little slower (about 0.15 s in all).
fn blink_amount(blinks_s: &[f64], t: f64) -> f64 {
    let mut b: f64 = 0.0;
    for &t0 in blinks_s {
        let d = t - t0;
        let v = if (0.0..0.06).contains(&d) {
            d / 0.06
        } else if (0.06..0.16).contains(&d) {
            1.0 - (d - 0.06) / 0.10
        } else {
            0.0
        };
        b = b.max(v);
    }
    b
}

impl BuiltinCorpus {
    /// Plans the sentences (text, phones, timing, nuisance); pixels are rendered by `load`.
    /// Panics if `cfg` is invalid; use `try_new` for settings from a user.
    pub fn new(cfg: TalkerConfig) -> Self {
        Self::try_new(cfg).expect("valid talker configuration")
    }

    /// Like `new`, but reports invalid settings.
    pub fn try_new(cfg: TalkerConfig) -> Result<Self, SynthError> {
        cfg.validate()?;
        let texts = sentences::choose_sentences(lexicon(), cfg.sentences, cfg.seed);
        let plans: Vec<Plan> = texts
            .iter()
            .enumerate()
            .map(|(i, text)| {
                let mut rng = sentence_rng(cfg.seed, i, 1);
                let alignment = durations::time_sentence(text, &mut rng);
                let dur = alignment.end_s();
                let mut motion = [(0.0, 0.0, 0.0); 4];
                let amps = [2.5, 1.8, 0.022, 0.018];
                for (m, amp) in motion.iter_mut().zip(amps) {
                    *m = (
                        amp * rng.random_range(0.5..1.0),
                        rng.random_range(0.15..0.6),
                        rng.random_range(0.0..std::f64::consts::TAU),
                    );
                }
                let mut blinks_s = Vec::new();
                let mut t = rng.random_range(0.2..2.5);
                while t < dur {
                    blinks_s.push(t);
                    t += rng.random_range(1.8..4.5);
                }
                let nuisance = Nuisance {
                    motion,
                    light_phase: rng.random_range(0.0..std::f64::consts::TAU),
                    gain_phase: rng.random_range(0.0..std::f64::consts::TAU),
                    blinks_s,
                    brow_phase: rng.random_range(0.0..std::f64::consts::TAU),
                    gaze: (rng.random_range(-1.5..1.5), rng.random_range(-0.8..0.8)),
                };
                let split = if i == 0 || i % 10 == 5 {
                    Split::Test
                } else {
                    Split::Train
                };
                let info = SentenceInfo {
                    id: format!("s{i:04}"),
                    text: Some(text.text.clone()),
                    split,
                    n_frames: alignment.n_frames(cfg.fps),
                    flagged_frames: Vec::new(),
                };
                Plan {
                    info,
                    alignment,
                    nuisance,
                }
            })
            .collect();
        Ok(BuiltinCorpus {
            cfg,
            info: CorpusInfo {
                frame_rate: cfg.fps,
                width: cfg.width,
                height: cfg.height,
            },
            infos: plans.iter().map(|p| p.info.clone()).collect(),
            plans,
        })
    }

    /// `builtin` or `builtin:N` (N sentences) as a corpus with `seed`; `None` if `spec` is
    /// not of that form.
    pub(crate) fn from_spec(spec: &str, seed: u64) -> Option<Result<BuiltinCorpus, SynthError>> {
        let rest = spec.strip_prefix("builtin")?;
        let n = if rest.is_empty() {
            DEFAULT_SENTENCES
        } else {
            let num = rest.strip_prefix(':')?;
            match num.parse::<usize>() {
                Ok(n) => n,
                Err(_) => {
                    return Some(Err(SynthError::Config(format!(
                        "invalid corpus {spec:?} (expected builtin or builtin:N with N a number of sentences)"
                    ))))
                }
            }
        };
        Some(BuiltinCorpus::try_new(TalkerConfig {
            sentences: n,
            seed,
            ..Default::default()
        }))
    }

    /// The talker's settings.
    pub fn config(&self) -> &TalkerConfig {
        &self.cfg
    }

    fn plan(&self, index: usize) -> &Plan {
        &self.plans[index]
    }

    /// The alignment of sentence `index` (panics if out of range).
    pub fn alignment(&self, index: usize) -> &Alignment {
        &self.plan(index).alignment
    }

    /// Ground-truth articulator values of sentence `index`, one per frame.
    pub fn truth(&self, index: usize) -> ArticulatorTrack {
        articulators::track(&self.plan(index).alignment, self.cfg.fps)
    }

    /// The voice of sentence `index`, 16 kHz mono, exactly as long as its alignment.
    pub fn audio(&self, index: usize) -> Audio {
        let seed = raster::splitmix(self.cfg.seed ^ 0x5A5A_0000 ^ index as u64);
        voice::synthesise(&self.plan(index).alignment, seed)
    }

    /// Per frame: the face state (articulators + nuisance) of sentence `index`.
    pub(crate) fn face_states(&self, index: usize) -> Vec<FaceState> {
        let track = self.truth(index);
        let p = self.plan(index);
        let nu = &p.nuisance;
        let base = self.cfg.height as f64 / 288.0;
        let (cx, cy) = (
            self.cfg.width as f64 / 2.0,
            self.cfg.height as f64 / 2.0 + 6.0 * base,
        );
        track
            .frames
            .iter()
            .enumerate()
            .map(|(k, art)| {
                let t = k as f64 / self.cfg.fps;
                let w = |m: (f64, f64, f64)| m.0 * (std::f64::consts::TAU * m.1 * t + m.2).sin();
                let pose = Pose {
                    scale: base * (1.0 + w(nu.motion[3])),
                    rotation_rad: w(nu.motion[2]),
                    tx_px: cx + base * w(nu.motion[0]),
                    ty_px: cy + base * w(nu.motion[1]),
                };
                FaceState {
                    art: *art,
                    blink: blink_amount(&nu.blinks_s, t),
                    brow_raise: 0.5 + 0.5 * (0.9 * t + nu.brow_phase).sin(),
                    gaze: nu.gaze,
                    pose,
                }
            })
            .collect()
    }

    fn lighting(&self, index: usize, frame: usize) -> Lighting {
        let nu = &self.plan(index).nuisance;
        let t = frame as f64 / self.cfg.fps;
        Lighting {
            light_x: 0.35 * (std::f64::consts::TAU * t / 9.0 + nu.light_phase).sin(),
            gain: 1.0 + 0.05 * (std::f64::consts::TAU * t / 6.0 + nu.gain_phase).sin(),
            noise: 3.0,
            noise_seed: raster::splitmix(
                self.cfg.seed.wrapping_mul(0x1000_0001) ^ ((index as u64) << 24) ^ frame as u64,
            ),
        }
    }

    /// Renders frame `frame` of sentence `index` from its state.
    pub(crate) fn render_frame(
        &self,
        index: usize,
        frame: usize,
        state: &FaceState,
    ) -> image::RgbImage {
        let g = face::geometry(state);
        paint::paint(
            &g,
            self.cfg.width as usize,
            self.cfg.height as usize,
            &self.lighting(index, frame),
        )
    }

    fn check(&self, index: usize) -> Result<(), CorpusError> {
        if index >= self.plans.len() {
            Err(CorpusError::NoSuchSentence(index))
        } else {
            Ok(())
        }
    }
}

impl CorpusSource for BuiltinCorpus {
    fn info(&self) -> &CorpusInfo {
        &self.info
    }

    fn sentences(&self) -> &[SentenceInfo] {
        &self.infos
    }

    fn load(&self, index: usize) -> Result<Sentence, CorpusError> {
        self.check(index)?;
        let states = self.face_states(index);
        let frames: Vec<image::RgbImage> = states
            .par_iter()
            .enumerate()
            .map(|(k, st)| self.render_frame(index, k, st))
            .collect();
        let shapes = states.iter().map(face::landmarks).collect();
        Ok(Sentence {
            info: self.infos[index].clone(),
            frames,
            shapes,
            alignment: Some(self.plan(index).alignment.clone()),
            audio: Some(self.audio(index)),
        })
    }

    fn load_shapes(&self, index: usize) -> Result<Vec<Shape>, CorpusError> {
        self.check(index)?;
        Ok(self
            .face_states(index)
            .iter()
            .map(face::landmarks)
            .collect())
    }

    fn load_alignment(&self, index: usize) -> Result<Option<Alignment>, CorpusError> {
        self.check(index)?;
        Ok(Some(self.plan(index).alignment.clone()))
    }

    fn load_audio(&self, index: usize) -> Result<Option<Audio>, CorpusError> {
        self.check(index)?;
        Ok(Some(self.audio(index)))
    }

    fn load_frame(
        &self,
        index: usize,
        frame: usize,
    ) -> Result<(image::RgbImage, Shape), CorpusError> {
        self.check(index)?;
        let states = self.face_states(index);
        let st = states.get(frame).ok_or_else(|| CorpusError::NoSuchFrame {
            sentence: self.sentences()[index].id.clone(),
            frame,
            frames: states.len(),
        })?;
        Ok((self.render_frame(index, frame, st), face::landmarks(st)))
    }
}
