//! `mouthpiece say MODEL "TEXT" -o OUT`: text → phones → durations → c(t) → frames → a video
//! that speaks with the built-in talker's formant voice, in sync.

use anyhow::{Context, Result};
use clap::Args;
use mouthpiece::animate::{Generator, TalkingHead};
use mouthpiece::corpus::synth::voice;
use mouthpiece::media;
use mouthpiece::phonetics::{write_labels, Alignment, Frontend};
use mouthpiece::{FrameParams, Params};
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct SayArgs {
    /// The model file (trained on a corpus with alignments).
    pub model: PathBuf,
    /// The text to say (`-`: read it from standard input).
    #[arg(required_unless_present = "text_file", conflicts_with = "text_file")]
    pub text: Option<String>,
    /// A file holding the text to say (`-`: standard input).
    #[arg(long, value_name = "FILE")]
    pub text_file: Option<PathBuf>,
    /// Output: `.y4m`, `.mp4`/`.webm`/`.mkv`/`.mov`/`.avi` (through ffmpeg), or any other name
    /// (`take.2` too): a folder of PNGs.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Speaking rate (2 = twice as fast).
    #[arg(long, default_value_t = 1.0)]
    pub rate: f64,
    /// Also write the per-frame (pose, c) as CSV.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Also write the timed phones (format by extension: .lab, .TextGrid, .csv, .json).
    #[arg(long)]
    pub labels: Option<PathBuf>,
    /// Trajectory generator: mlpg, steps or spline.
    #[arg(long, default_value = "mlpg")]
    pub generator: String,
    /// User lexicon overriding and extending the built-in one (CMU format).
    #[arg(long)]
    pub lexicon: Option<PathBuf>,
    /// Leave out the sound track.
    #[arg(long)]
    pub no_audio: bool,
    /// The voice: `builtin` (the talker's formant voice, timed by the model's durations) or
    /// `espeak[:VOICE]` (the espeak-ng program, e.g. `espeak:en-gb`; the face is aligned to
    /// its speech). Without espeak-ng installed, says so and uses the built-in voice.
    #[arg(long, default_value = "builtin")]
    pub voice: String,
    /// Seed of the voice's noise sources.
    #[arg(long, default_value_t = mouthpiece::corpus::DEFAULT_SEED)]
    pub seed: u64,
    #[command(flatten)]
    pub video: super::VideoFlags,
    /// Print one JSON object (`frames`, `duration_s`, `outputs`, ...).
    #[arg(long)]
    pub json: bool,
}

/// Writes the optional side outputs: the parameters CSV and the labels.
pub(super) fn write_side_outputs(
    name: &str,
    frames: &[FrameParams],
    alignment: &Alignment,
    params: Option<&Path>,
    labels: Option<&Path>,
) -> Result<Vec<PathBuf>> {
    let mut paths = Vec::new();
    if let Some(p) = params {
        let track = Params {
            sentence: name.to_string(),
            frames: frames.to_vec(),
        };
        mouthpiece::model::params::write_csv(p, &[track])
            .with_context(|| format!("writing {}", p.display()))?;
        paths.push(p.to_path_buf());
    }
    if let Some(p) = labels {
        write_labels(p, alignment).with_context(|| format!("writing {}", p.display()))?;
        paths.push(p.to_path_buf());
    }
    Ok(paths)
}

pub fn run(a: SayArgs) -> Result<()> {
    let start = std::time::Instant::now();
    let generator: Generator = a.generator.parse()?;
    let text = super::text_input::required_text(a.text.as_deref(), a.text_file.as_deref())?;
    let head = TalkingHead::load(&a.model)?;
    let fe = match &a.lexicon {
        Some(p) => Frontend::with_user_lexicon(p)
            .with_context(|| format!("reading the lexicon {}", p.display()))?,
        None => Frontend::builtin(),
    };
    let espeak_voice = match a.voice.as_str() {
        "builtin" => None,
        "espeak" => Some("en-us".to_string()),
        v => match v.strip_prefix("espeak:") {
            Some(name) => Some(name.to_string()),
            None => anyhow::bail!(
                "--voice {v:?}: expected builtin, espeak or espeak:VOICE (e.g. espeak:en-gb)"
            ),
        },
    };
    let espeak_voice = espeak_voice.filter(|_| {
        let ok = media::espeak_available();
        if !ok {
            super::progress::note(&format!(
                "--voice {} needs espeak-ng, which is not installed ({}); speaking with the built-in voice",
                a.voice,
                media::ESPEAK_HINT
            ));
        }
        ok
    });
    let (alignment, utt) = head.alignment_for_text(&fe, &text, a.rate)?;
    let (alignment, audio, confidence) = match &espeak_voice {
        Some(v) => {
            let spoken = media::espeak_say(&text, v, a.rate)?;
            // espeak-ng speaks from its first few milliseconds: no silence to require.
            let aligner = mouthpiece::speech::Aligner::new(
                mouthpiece::speech::AcousticModel::builtin(),
                mouthpiece::speech::AlignOptions {
                    edge_silence: mouthpiece::speech::graph::EdgeSilence::Optional,
                    ..Default::default()
                },
            );
            let r = aligner
                .align_text(&spoken, &text, &fe, &format!("espeak-ng -v {v}"))
                .context("aligning the face to espeak-ng's speech")?;
            (r.alignment, Some(spoken), Some(r.confidence))
        }
        None => {
            let audio = (!a.no_audio).then(|| voice::synthesise(&alignment, a.seed));
            (alignment, audio, None)
        }
    };
    let audio = audio.filter(|_| !a.no_audio);
    let n_frames = match &audio {
        Some(au) => (au.duration_s() * head.fps()).round() as usize,
        None => alignment.n_frames(head.fps()),
    };
    let frames = head.frames_for_alignment(&alignment, n_frames, generator)?;
    let (frames, fps) = a.video.resample(frames, head.fps())?;
    let n_frames = frames.len();
    let mut outputs = super::write_rendered_video(
        &head.model,
        &frames,
        fps,
        audio.as_ref(),
        &a.video,
        &a.output,
    )?;
    outputs.extend(write_side_outputs(
        "say",
        &frames,
        &alignment,
        a.params.as_deref(),
        a.labels.as_deref(),
    )?);
    let elapsed_s = start.elapsed().as_secs_f64();
    let g2p_words = utt.g2p_words();
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "frames": n_frames,
                "fps": fps,
                "duration_s": alignment.duration_s(),
                "phones": alignment.segments.len(),
                "generator": generator.to_string(),
                "letter_to_sound_words": g2p_words,
                "audio": audio.is_some(),
                "voice": espeak_voice.as_ref().map_or("builtin".to_string(), |v| format!("espeak:{v}")),
                "alignment_confidence": confidence,
                "outputs": super::path_strings(&outputs),
                "elapsed_s": elapsed_s,
            })
        );
    } else if !super::progress::is_json() {
        if !g2p_words.is_empty() {
            eprintln!("from letter-to-sound: {}", g2p_words.join(", "));
        }
        eprintln!(
            "{n_frames} frames ({:.2} s, {} phones, {generator}) in {elapsed_s:.2} s -> {}",
            alignment.duration_s(),
            alignment.segments.len(),
            super::path_strings(&outputs).join(", ")
        );
    }
    Ok(())
}
