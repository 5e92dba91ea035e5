//! The command line: thin wiring of the stages, one file a subcommand.

use clap::{Parser, Subcommand};
use std::path::PathBuf;

pub use progress::{Progress, ProgressFlags, Reporter};

pub mod align;
mod animate;
mod bootstrap;
pub mod codec;
mod compare;
pub mod corpus;
pub mod cues;
pub mod degrade;
mod demo;
mod dub;
pub mod eval;
pub mod eval_align;
pub mod eval_codec;
pub mod eval_cues;
pub mod eval_dub;
pub mod eval_figures;
mod eval_fit;
mod eval_reconstruction;
pub mod eval_stream;
mod fit;
pub mod g2p;
mod heap;
mod info;
pub mod labels;
pub mod modes;
pub mod perceptual;
pub mod phones;
pub mod progress;
mod project;
mod render;
mod say;
mod stream;
pub mod text_input;
mod track;
mod train;

/// A talking face from text or phoneme alignments, and a face codec at a few kbit/s.
#[derive(Parser, Debug)]
#[command(name = "mouthpiece", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
    /// Let a corpus's corpus.json name files outside its folder (absolute paths, `..`);
    /// refused by default.
    #[arg(long, global = true)]
    pub allow_outside: bool,
    #[command(flatten)]
    pub progress: ProgressFlags,
}

/// Whether `--allow-outside` was given (set once by [`run`], read by [`open_corpus`]).
static ALLOW_OUTSIDE: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

#[derive(Subcommand, Debug)]
pub enum Command {
    /// The whole pipeline on the built-in talker: train, resynthesise, speak the paper's sentence.
    Demo(demo::DemoArgs),
    /// PSNR and SSIM between two videos or frame folders.
    Compare(compare::CompareArgs),
    /// Train the appearance model on a corpus's train split.
    Train(train::TrainArgs),
    /// Project every frame of a corpus onto a model: per-frame (pose, c) as CSV.
    Project(project::ProjectArgs),
    /// Describe a model: modes, variance captured, pixels, training images.
    Info(info::InfoArgs),
    /// Render frames from a parameters CSV.
    Render(render::RenderArgs),
    /// Print the version and the build's capabilities.
    Version,
    /// Corpus tools: `synth` (the built-in talker), `build` (from a long recording), `merge`,
    /// `info`.
    Corpus {
        #[command(subcommand)]
        cmd: corpus::CorpusCommand,
    },
    /// Print the phones and durations `say` would use for TEXT.
    Phones(phones::PhonesArgs),
    /// Alignment files: convert between HTK .lab/.mlf, TextGrid, CSV and JSON.
    #[command(subcommand)]
    Labels(labels::LabelsCommand),
    /// Letter-to-sound: train the model from the dictionary, evaluate it on the held-out 5%.
    #[command(subcommand)]
    G2p(g2p::G2pCommand),
    /// The equivalence test: serve its page, analyse its results.
    Perceptual(perceptual::PerceptualArgs),
    /// Say TEXT: a talking-face video with the built-in voice, in sync.
    Say(say::SayArgs),
    /// A talking face for a phone alignment (.lab, .mlf, .TextGrid), with its recording.
    Animate(animate::AnimateArgs),
    /// Dub footage: its lower face re-animated to new speech, the rest of each frame kept.
    Dub(dub::DubArgs),
    /// Forced alignment: the words and phones of a transcript timed against its speech.
    Align(align::AlignArgs),
    /// Phones in as JSON lines on standard input, frames out as they are ready (Y4M or c(t)).
    Stream(stream::StreamArgs),
    /// Rhubarb-compatible mouth cues (A–F, G H X) for 2D animation: TSV, JSON, XML or DAT.
    Cues(cues::CuesArgs),
    /// Evaluations: `synthesis`, `codec`, `modes`, `quality`, `fit`, `reconstruction`, `align`, `cues`, …
    #[command(subcommand)]
    Eval(eval::EvalCommand),
    /// Encode a parameter track (or a corpus sentence, or an alignment) as a face stream.
    Encode(codec::EncodeArgs),
    /// Decode a face stream to a parameters CSV or a rendered video.
    Decode(codec::DecodeArgs),
    /// Degrade a video by one of the paper's four methods at a slider level (15 = untouched).
    Degrade(degrade::DegradeArgs),
    /// A picture of the first combined modes at -2, 0 and +2 standard deviations
    Modes(modes::ModesArgs),
    /// Fit the model to images: one .pts a frame.
    Fit(fit::FitArgs),
    /// Track a video with a model and write a corpus (failed fits flagged).
    Track(track::TrackArgs),
    /// Train on a few labelled frames, track the video, retrain on confident fits, repeat.
    Bootstrap(bootstrap::BootstrapArgs),
}

/// Renders `frames` with `model` and writes them (and `audio`) to `out` as they are made,
/// in memory independent of their number; prints the ffmpeg fallback note. Returns the paths
/// written.
pub fn write_rendered_video(
    model: &mouthpiece::model::AppearanceModel,
    frames: &[mouthpiece::FrameParams],
    fps: f64,
    audio: Option<&mouthpiece::media::Audio>,
    video: &VideoFlags,
    out: &std::path::Path,
) -> anyhow::Result<Vec<PathBuf>> {
    use anyhow::Context;
    let background = video.background(model, fps)?;
    let bar = Progress::new("rendering", frames.len(), false);
    let written = mouthpiece::media::write_rendered(out, frames.len(), fps, audio, |k| {
        bar.set(k + 1, frames.len());
        match &background {
            None => model.render(&frames[k]),
            Some((images, alpha)) => {
                let bg = &images[k.min(images.len() - 1)];
                // Sizes were checked when the background was read.
                model
                    .render_onto(&frames[k], bg, alpha)
                    .unwrap_or_else(|_| model.render(&frames[k]))
            }
        }
    })
    .with_context(|| format!("writing {}", out.display()))?;
    bar.finish();
    if let Some(why) = written.fallback_reason {
        progress::note(&why.to_string());
    }
    Ok(written.paths)
}

/// The paths as text, for `--json` lists and for messages (joined with ", ").
pub fn path_strings(paths: &[PathBuf]) -> Vec<String> {
    paths.iter().map(|p| p.display().to_string()).collect()
}

/// How every command reads a label file: `--tier` and `--map`.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct LabelFlags {
    /// TextGrid tier (default: a tier named phones/phone/…, else the first interval tier).
    #[arg(long)]
    pub tier: Option<String>,
    /// Symbol table for labels that are not ARPAbet: `ipa`, `sampa` (SAMPA/X-SAMPA) or
    /// `arpabet` by name (the tables built in), or the path of a file of `SYMBOL PHONE…`
    /// lines (write `./ipa` for a file of that name). Default: `arpabet`, ARPAbet plus the
    /// merged clusters of `lexicon/mappings/arpabet-extra.map` (e.g. praatio's `PT`).
    #[arg(long, value_name = "NAME|FILE")]
    pub map: Option<PathBuf>,
    /// How non-speech labels (MFA's `spn`, `<unk>`, `noise`, `laugh`, `<noise>`, `<laugh>`,
    /// `nsn`) are read: `rest` as `sp`, a pause inside speech that keeps the mouth at rest
    /// between the sounds around it; `silence` as `sil`, the silence at the ends of an
    /// utterance. `sil`, `sp` and empty intervals are silence either way.
    #[arg(long, value_enum, default_value_t = NonSpeech::Rest)]
    pub non_speech: NonSpeech,
}

/// How non-speech labels are read (`--non-speech`).
#[derive(clap::ValueEnum, Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum NonSpeech {
    /// As `sp`: the mouth at rest.
    #[default]
    Rest,
    /// As `sil`.
    Silence,
}

impl LabelFlags {
    /// The label options these flags ask for (the phonetics stage's default mapping when no
    /// `--map`, the one a corpus's alignments are read with).
    pub fn options(&self) -> anyhow::Result<mouthpiece::phonetics::LabelOptions> {
        use mouthpiece::phonetics::{LabelOptions, PhoneMapping};
        let mut opts = LabelOptions {
            tier: self.tier.clone(),
            ..LabelOptions::default()
        };
        if let Some(p) = &self.map {
            opts.mapping = Some(match p.to_str() {
                Some("ipa") => PhoneMapping::ipa(),
                Some("sampa") => PhoneMapping::sampa(),
                Some("arpabet") => PhoneMapping::arpabet_extra(),
                _ => PhoneMapping::load(p)?,
            });
        }
        if let Some(m) = opts.mapping.as_mut() {
            let phone = match self.non_speech {
                NonSpeech::Rest => mouthpiece::phonetics::Phone::Sp,
                NonSpeech::Silence => mouthpiece::phonetics::Phone::Sil,
            };
            for label in mouthpiece::phonetics::labels::mapping::NON_SPEECH_LABELS {
                // A table's own entry for the label wins.
                for l in [label.to_string(), label.to_uppercase()] {
                    m.table.entry(l).or_insert_with(|| vec![phone]);
                }
            }
        }
        Ok(opts)
    }
}

/// `--fps` of every command that writes video.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct VideoFlags {
    /// Frame rate of the video written (e.g. 24 or 30): the trajectory c(t) is resampled in
    /// time, each frame interpolated between the model's frames around it (not repeated
    /// frames). Default: the model's frame rate.
    #[arg(long)]
    pub fps: Option<f64>,
    /// Draw the face onto this instead of the model's mean training frame: an image (a
    /// still), or a video or frame folder (its frame k behind frame k, its last frame held
    /// when it is shorter), of the model's frame size: the talker's own footage, for dubbing.
    /// The face's edge is feathered into it (`--feather`).
    #[arg(long, value_name = "IMAGE|VIDEO")]
    pub background: Option<PathBuf>,
    /// With `--background`: the width of the face's feathered edge, as a fraction of the
    /// model's reference frame (0: a hard edge).
    #[arg(long, default_value_t = 0.05, allow_negative_numbers = true)]
    pub feather: f64,
}

/// Background frames and the face's edge alpha, for `--background`.
type Background = (Vec<image::RgbImage>, Vec<f32>);

impl VideoFlags {
    /// The `--background` frames (checked against the model's frame size) and the edge
    /// alpha; `None` without `--background`.
    pub fn background(
        &self,
        model: &mouthpiece::model::AppearanceModel,
        fps: f64,
    ) -> anyhow::Result<Option<Background>> {
        use anyhow::Context;
        let Some(path) = &self.background else {
            return Ok(None);
        };
        anyhow::ensure!(
            self.feather.is_finite() && (0.0..=0.5).contains(&self.feather),
            "--feather {} (expected a fraction from 0 to 0.5 of the face's reference frame)",
            self.feather
        );
        let is_image = path.is_file()
            && path
                .extension()
                .and_then(|e| e.to_str())
                .map(|e| e.to_ascii_lowercase())
                .is_some_and(|e| mouthpiece::media::IMAGE_EXTENSIONS.contains(&e.as_str()));
        let images = if is_image {
            vec![mouthpiece::media::read_image(path)?]
        } else {
            mouthpiece::media::read_video(path, fps)
                .with_context(|| format!("reading --background {}", path.display()))?
                .frames
        };
        let Some(first) = images.first() else {
            anyhow::bail!("--background {}: no frames", path.display());
        };
        let want = (model.width(), model.height());
        anyhow::ensure!(
            images.iter().all(|i| i.dimensions() == want),
            "--background {}: {}x{} frames, but the model renders {}x{} (expected the model's frame size)",
            path.display(),
            first.width(),
            first.height(),
            want.0,
            want.1
        );
        Ok(Some((images, model.edge_alpha(self.feather))))
    }

    /// `frames` (a track at `model_fps`) at the asked frame rate, and that rate; the track
    /// itself when no `--fps` was given.
    pub fn resample(
        &self,
        frames: Vec<mouthpiece::FrameParams>,
        model_fps: f64,
    ) -> anyhow::Result<(Vec<mouthpiece::FrameParams>, f64)> {
        match self.fps {
            None => Ok((frames, model_fps)),
            Some(f) => {
                anyhow::ensure!(
                    f.is_finite() && (1.0..=240.0).contains(&f),
                    "--fps {f} (expected a frame rate from 1 to 240)"
                );
                Ok((
                    mouthpiece::model::params::resample(&frames, model_fps, f),
                    f,
                ))
            }
        }
    }
}

/// Reads an alignment file as [`mouthpiece::phonetics::read_labels`] does, and says when its
/// phones are estimated from a TextGrid's words tier.
pub fn read_labels(
    path: &std::path::Path,
    opts: &mouthpiece::phonetics::LabelOptions,
) -> Result<mouthpiece::phonetics::Alignment, mouthpiece::phonetics::LabelError> {
    let al = mouthpiece::phonetics::read_labels(path, opts)?;
    note_words_only(path, opts);
    Ok(al)
}

/// The note for a TextGrid with words and no phones (see [`read_labels`]).
pub fn note_words_only(path: &std::path::Path, opts: &mouthpiece::phonetics::LabelOptions) {
    if let Some(tier) = mouthpiece::phonetics::labels::words_only_tier(path, opts) {
        progress::note(&format!(
            "{}: no phone tier, only the words of tier {tier:?}: each word's phones are the dictionary's (or letter-to-sound's), timed by their usual durations within the word (estimates; align the audio for measured phones)",
            path.display()
        ));
    }
}

/// Whether `--allow-outside` was given.
pub fn allow_outside() -> bool {
    ALLOW_OUTSIDE.load(std::sync::atomic::Ordering::Relaxed)
}

/// Opens a corpus spec (`builtin[:N]` or a corpus folder); `seed` drives the built-in talker.
pub fn open_corpus(
    spec: &str,
    seed: u64,
) -> anyhow::Result<Box<dyn mouthpiece::corpus::CorpusSource>> {
    use anyhow::Context;
    use mouthpiece::corpus::PathPolicy;
    let policy = if allow_outside() {
        PathPolicy::AllowOutside
    } else {
        PathPolicy::Inside
    };
    mouthpiece::corpus::open_with(spec, seed, policy)
        .with_context(|| format!("opening the corpus {spec}"))
}

/// Runs the parsed command.
/// Runs the parsed command line; `command` names it in progress reports ([`command_path`]).
pub fn run(cli: Cli, command: &str) -> anyhow::Result<()> {
    ALLOW_OUTSIDE.store(cli.allow_outside, std::sync::atomic::Ordering::Relaxed);
    progress::init(&cli.progress, command, main_input(&cli.command).as_deref())?;
    let result = run_command(cli.command);
    if result.is_ok() {
        progress::report_success();
    }
    result
}

/// The command and its subcommands as clap parsed them (`cues`, `eval cues`), for progress
/// reports.
pub fn command_path(matches: &clap::ArgMatches) -> String {
    let mut names = Vec::new();
    let mut m = matches;
    while let Some((name, sub)) = m.subcommand() {
        names.push(name);
        m = sub;
    }
    names.join(" ")
}

/// The file a command works on, where it has one, for progress reports.
fn main_input(cmd: &Command) -> Option<PathBuf> {
    match cmd {
        Command::Cues(a) => Some(a.input.clone()),
        Command::Align(a) => Some(a.audio.clone()),
        Command::Animate(a) => a.audio.clone(),
        Command::Dub(a) => Some(a.audio.clone()),
        Command::Track(a) => Some(a.video.clone()),
        _ => None,
    }
}

fn run_command(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Demo(a) => demo::run(a),
        Command::Compare(a) => compare::run(a),
        Command::Train(a) => train::run(a),
        Command::Project(a) => project::run(a),
        Command::Info(a) => info::run(a),
        Command::Render(a) => render::run(a),
        Command::Version => {
            println!("mouthpiece {}", env!("CARGO_PKG_VERSION"));
            println!(
                "model files: container version {}, phone models section version {}; face streams: version {} (reads {} to {})",
                mouthpiece::container::FORMAT_VERSION,
                mouthpiece::animate::phone_models::SECTION_VERSION,
                mouthpiece::codec::stream::VERSION,
                mouthpiece::codec::stream::OLDEST_VERSION,
                mouthpiece::codec::stream::VERSION
            );
            if mouthpiece::media::ffmpeg_available() {
                println!("ffmpeg: found (.mp4/.webm output with sound, any video as input)");
            } else {
                println!(
                    "ffmpeg: not found (videos are written as .y4m + .wav; apt-get install ffmpeg)"
                );
            }
            Ok(())
        }
        Command::Corpus { cmd } => corpus::run(cmd),
        Command::Phones(a) => phones::run(a),
        Command::Labels(c) => labels::run(c),
        Command::G2p(c) => g2p::run(c),
        Command::Perceptual(args) => perceptual::run(args),
        Command::Say(a) => say::run(a),
        Command::Stream(a) => stream::run(a),
        Command::Animate(a) => animate::run(a),
        Command::Dub(a) => dub::run(a),
        Command::Align(a) => align::run(a),
        Command::Cues(a) => cues::run(a),
        Command::Eval(c) => eval::run(c),
        Command::Encode(a) => codec::run_encode(a),
        Command::Decode(a) => codec::run_decode(a),
        Command::Degrade(a) => degrade::run(a),
        Command::Modes(a) => modes::run(a),
        Command::Fit(a) => fit::run(a),
        Command::Track(a) => track::run(a),
        Command::Bootstrap(a) => bootstrap::run(a),
    }
}

/// `n` and a noun, plural unless `n` is 1 (`1 sentence`, `3 sentences`).
pub fn count(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else if noun.ends_with('s') || noun.ends_with("sh") || noun.ends_with("ch") {
        format!("{n} {noun}es")
    } else {
        format!("{n} {noun}s")
    }
}
