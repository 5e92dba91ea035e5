//! `mouthpiece cues INPUT -o cues.{tsv,json,xml,dat}`: Rhubarb-compatible mouth cues for 2D
//! animation, from an alignment file, or from audio with its text (forced alignment) or
//! without (phone recognition).

use super::read_labels;
use anyhow::{Context, Result};
use clap::Args;
use mouthpiece::animate::cues::formats::{cue_file_string, CueFileOptions};
use mouthpiece::animate::cues::{
    cues_from_frames, frame_shapes, write_cues, CueFormat, CueTrack, ShapeSet,
};
use mouthpiece::phonetics::phone_lm::PhoneLm;
use mouthpiece::phonetics::{Alignment, LabelFormat};
use mouthpiece::speech::recognise::{recognise_phones, RecogniseOptions};
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct CuesArgs {
    /// An alignment (.lab, .mlf, .TextGrid, .csv, .json), or speech audio (WAV, or with ffmpeg
    /// any audio or video file).
    pub input: PathBuf,
    /// Output: .tsv (or .txt), .json, .xml or .dat (Moho switch data), by extension. Without
    /// it (or `-`), the cues go to standard output, as Rhubarb writes them.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// The cue format (Rhubarb's --exportFormat): tsv, json, xml or dat. Default: the
    /// output's extension; tsv on standard output.
    #[arg(
        short = 'f',
        long,
        alias = "exportFormat",
        value_name = "tsv|json|xml|dat"
    )]
    pub format: Option<CueFormat>,
    /// What is said in the audio (forced alignment; `-`: read it from standard input);
    /// without it the phones are recognised.
    #[arg(long, conflicts_with = "dialog")]
    pub text: Option<String>,
    /// A text file of what is said (Rhubarb's --dialogFile; `-`: standard input).
    #[arg(
        short = 'd',
        long,
        visible_alias = "text-file",
        alias = "dialogFile",
        value_name = "FILE"
    )]
    pub dialog: Option<PathBuf>,
    /// Your own pronunciations (CMU format).
    #[arg(long)]
    pub lexicon: Option<PathBuf>,
    /// With text: whether the audio begins and ends with silence (`required`) or may be cut
    /// tight to the words (`optional`).
    #[arg(long, default_value = "required", value_name = "required|optional")]
    pub edge_silence: mouthpiece::speech::graph::EdgeSilence,
    /// The extended shapes your drawings have (Rhubarb's --extendedShapes): any of G, H, X.
    #[arg(long, alias = "extendedShapes", default_value = "GHX")]
    pub extended_shapes: String,
    /// Frame rate of a .dat file (24–100; 24 when not given; Rhubarb's --datFrameRate).
    /// Other formats time cues in seconds and take no frame rate.
    #[arg(long, alias = "datFrameRate")]
    pub fps: Option<f64>,
    /// Preston Blair shape names in a .dat file (MBP, etc, E, AI, O, U, FV, L, rest;
    /// Rhubarb's --datUsePrestonBlair).
    #[arg(long, alias = "datUsePrestonBlair")]
    pub dat_preston_blair: bool,
    /// A talker model file whose voice-adapted acoustic model to use.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Without text: the phone LM the recogniser weighs phone sequences by, an ARPA-format
    /// n-gram over ARPAbet phones (its bigrams, and its trigrams if it has them; `SIL` and
    /// `</s>` are the pause). Default: CMU Sphinx's US-English phone LM (a trigram).
    #[arg(long, value_name = "FILE", conflicts_with_all = ["text", "dialog"])]
    pub phone_lm: Option<PathBuf>,
    #[command(flatten)]
    pub self_adapt: SelfAdaptFlag,
    #[command(flatten)]
    pub labels: super::LabelFlags,
    /// Print one JSON object (cues, duration, how the phones were found).
    #[arg(long)]
    pub json: bool,
}

/// How the phones behind the cues were found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PhoneSource {
    AlignmentFile,
    ForcedAlignment,
    Recognition,
}

impl PhoneSource {
    fn name(self) -> &'static str {
        match self {
            PhoneSource::AlignmentFile => "alignment file",
            PhoneSource::ForcedAlignment => "forced alignment",
            PhoneSource::Recognition => "phone recognition",
        }
    }
}

/// Whether `path` names an alignment file rather than audio.
fn is_alignment(path: &Path) -> bool {
    LabelFormat::of(path).is_ok()
}

/// What hears the audio: the acoustic model, and the phone LM and settings recognition uses.
pub struct Hearing {
    pub model: mouthpiece::speech::AcousticModel,
    pub phone_lm: PhoneLm,
    pub recognise: RecogniseOptions,
}

impl Hearing {
    /// The shipped acoustic model and phone LM, with the default settings.
    pub fn builtin() -> Hearing {
        Hearing {
            model: mouthpiece::speech::AcousticModel::builtin(),
            phone_lm: PhoneLm::builtin(),
            recognise: RecogniseOptions::default(),
        }
    }
}

/// `--self-adapt`: searches after the first with the model adapted to the audio.
#[derive(Args, Debug, Clone, Copy)]
pub struct SelfAdaptFlag {
    /// Without text: searches after the first, each with the acoustic model's means adapted
    /// to this audio (a per-dimension transform estimated from the phones the search before
    /// found), which fits the model to the voice and the microphone. 0: one search, about
    /// twice as fast. [default: 1]
    #[arg(long, value_name = "N")]
    pub self_adapt: Option<usize>,
}

impl SelfAdaptFlag {
    /// The recognition settings with this many adapted passes (the default's when not given).
    pub fn options(&self) -> RecogniseOptions {
        let default = RecogniseOptions::default();
        RecogniseOptions {
            self_adapt_passes: self.self_adapt.unwrap_or(default.self_adapt_passes),
            ..default
        }
    }
}

/// The phone LM for recognition: the ARPA file at `path` (its bigrams and trigrams), or the
/// shipped one.
pub fn phone_lm_of(path: Option<&Path>) -> Result<PhoneLm> {
    let Some(path) = path else {
        return Ok(PhoneLm::builtin());
    };
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading the phone LM {}", path.display()))?;
    Ok(PhoneLm::from_arpa(&text, &path.display().to_string())?)
}

/// The phones of `input` (and the audio duration when it is audio).
pub fn phones_of(
    input: &Path,
    text: Option<&str>,
    fe: &mouthpiece::phonetics::Frontend,
    hearing: Hearing,
    edge_silence: mouthpiece::speech::graph::EdgeSilence,
    labels: &super::LabelFlags,
    progress: &super::Reporter,
) -> Result<(Alignment, f64, PhoneSource)> {
    let Hearing {
        model,
        phone_lm,
        recognise,
    } = hearing;
    if is_alignment(input) {
        let al = read_labels(input, &labels.options()?)?;
        let d = al.end_s();
        return Ok((al, d, PhoneSource::AlignmentFile));
    }
    progress.step("reading audio", 0.0);
    let audio = mouthpiece::speech::audio::read_speech(input)?;
    let name = input.display().to_string();
    match text {
        Some(t) => {
            progress.step("aligning", 0.3);
            let options = mouthpiece::speech::AlignOptions {
                edge_silence,
                ..Default::default()
            };
            let aligner = mouthpiece::speech::Aligner::new(model, options);
            let r = aligner.align_text(&audio, t, fe, &name)?;
            super::align::report_warnings(&r, input);
            Ok((
                r.alignment,
                audio.duration_s(),
                PhoneSource::ForcedAlignment,
            ))
        }
        None => {
            progress.step("recognising phones", 0.3);
            let al = recognise_phones(&model, &audio, &phone_lm, &recognise, &name)?;
            Ok((al, audio.duration_s(), PhoneSource::Recognition))
        }
    }
}

/// The cues of an alignment lasting `duration_s`.
pub fn cues_of(al: &Alignment, duration_s: f64, shapes: &ShapeSet) -> CueTrack {
    let duration_cs = (duration_s * 100.0 + 1e-6).floor().max(0.0) as u32;
    cues_from_frames(&frame_shapes(al, duration_cs), shapes)
}

/// Frame rate of a `.dat` file when `--fps` is not given (Rhubarb's default).
const DEFAULT_DAT_FPS: f64 = 24.0;

pub fn run(a: CuesArgs) -> Result<()> {
    super::heap::reserve_huge_pages();
    let start = std::time::Instant::now();
    let progress = super::Reporter::start("cues");
    // Standard output without -o (or with `-`), as Rhubarb writes.
    let output = a.output.as_deref().filter(|p| *p != Path::new("-"));
    let format = match (a.format, output) {
        (Some(f), _) => f,
        (None, Some(p)) => CueFormat::of(p)?,
        (None, None) => CueFormat::Tsv,
    };
    let output_name = output.map_or("standard output".to_string(), |p| p.display().to_string());
    anyhow::ensure!(
        output.is_some() || !a.json,
        "--json prints its summary on standard output, where the cues go without -o: give -o FILE"
    );
    let shapes: ShapeSet = a.extended_shapes.parse()?;
    let dat_fps = a.fps.unwrap_or(DEFAULT_DAT_FPS);
    if format == CueFormat::Dat {
        mouthpiece::animate::cues::formats::check_dat_fps(dat_fps).context("--fps")?;
    } else {
        for (given, flag) in [
            (a.fps.is_some(), "--fps"),
            (a.dat_preston_blair, "--dat-preston-blair"),
        ] {
            if given {
                super::progress::note(&format!(
                    "{flag} only affects a .dat file; {output_name} times its cues in seconds (ignored)"
                ));
            }
        }
    }
    let text = super::text_input::text_from(a.text.as_deref(), a.dialog.as_deref())?;
    if let Some(t) = &text {
        anyhow::ensure!(
            !t.trim().is_empty(),
            "{} is empty (give the words said, or leave it out to recognise the audio)",
            match super::text_input::source_name(a.text.as_deref(), a.dialog.as_deref(), "--text")
                .as_str()
            {
                "--text" => "--text".to_string(),
                "standard input" => "the text on standard input".to_string(),
                file => format!("the dialog file {file}"),
            }
        );
        if a.self_adapt.self_adapt.is_some() {
            super::progress::note(
                "--self-adapt only affects recognition without a transcript; the text is aligned (ignored)",
            );
        }
    }
    // The dictionary is read only when there is text to say.
    let fe = match (&a.lexicon, &text) {
        (Some(p), _) => mouthpiece::phonetics::Frontend::with_user_lexicon(p)?,
        (None, Some(_)) => mouthpiece::phonetics::Frontend::builtin(),
        (None, None) => {
            mouthpiece::phonetics::Frontend::new(mouthpiece::phonetics::Lexicon::default())
        }
    };
    let model = match &a.model {
        Some(m) => super::train::acoustic_model_of(m)?,
        None => mouthpiece::speech::AcousticModel::builtin(),
    };
    let phone_lm = phone_lm_of(a.phone_lm.as_deref())?;
    let (al, duration_s, source) = phones_of(
        &a.input,
        text.as_deref(),
        &fe,
        Hearing {
            model,
            phone_lm,
            recognise: a.self_adapt.options(),
        },
        a.edge_silence,
        &a.labels,
        &progress,
    )?;
    progress.step("animating", 0.9);
    let track = cues_of(&al, duration_s, &shapes);
    let sound_file = std::path::absolute(&a.input)
        .unwrap_or_else(|_| a.input.clone())
        .display()
        .to_string();
    let file = CueFileOptions {
        sound_file,
        shapes,
        dat_fps,
        dat_preston_blair: a.dat_preston_blair,
    };
    match output {
        Some(path) => write_cues(path, &track, format, &file)?,
        None => {
            use std::io::Write;
            let text = cue_file_string(&track, format, &file)?;
            let mut out = std::io::stdout().lock();
            out.write_all(text.as_bytes())
                .and_then(|()| out.flush())
                .context("writing the cues to standard output")?;
        }
    }
    progress.done();
    let elapsed_s = start.elapsed().as_secs_f64();
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "input": a.input.display().to_string(),
                "output": output_name,
                "phones_from": source.name(),
                "duration_s": duration_s,
                "cues": track.cues.iter().map(|c| serde_json::json!({
                    "start_s": c.start_cs as f64 / 100.0,
                    "end_s": c.end_cs as f64 / 100.0,
                    "value": c.shape.to_string(),
                })).collect::<Vec<_>>(),
                "elapsed_s": elapsed_s,
            })
        );
    } else if !progress.is_json() {
        eprintln!(
            "{} for {:.2} s ({}) in {elapsed_s:.2} s -> {}",
            super::count(track.cues.len(), "cue"),
            duration_s,
            source.name(),
            output_name
        );
    }
    Ok(())
}
