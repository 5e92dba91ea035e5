//! `mouthpiece encode` and `mouthpiece decode`: a parameter track (from a CSV, or projected
//! from a corpus sentence) or an alignment to a face stream, and back to a CSV or a video.

use super::read_labels;
use anyhow::{bail, Context, Result};
use clap::Args;
use mouthpiece::animate::PhoneModels;
use mouthpiece::codec::regen::{
    context_of, decode_for_model, encode_phone_stream, NO_PHONE_MODELS,
};
use mouthpiece::codec::{self, Mode, Regenerator, StreamStats};
use mouthpiece::model::params::{read_csv, write_csv};
use mouthpiece::model::AppearanceModel;
use mouthpiece::{Alignment, Params};
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct EncodeArgs {
    /// The model file (the stream is tied to it by its fingerprint).
    pub model: PathBuf,
    /// Parameters CSV (`sentence,frame,scale,…,c1,…`); or give --corpus and --sentence.
    pub params: Option<PathBuf>,
    /// The stream file to write.
    #[arg(short, long)]
    pub output: PathBuf,
    /// float32, paper1, paper2, rd (at 1.2 kbit/s of appearance), rd:KBPS, phones or
    /// phones+residual [default: paper1; rd with --kbps].
    #[arg(long)]
    pub mode: Option<String>,
    /// Target appearance rate of `rd` in kbit/s (with no --mode, or --mode rd).
    #[arg(long)]
    pub kbps: Option<f64>,
    /// A corpus (`builtin[:N]` or a folder): project --sentence onto the model and encode it.
    #[arg(long)]
    pub corpus: Option<String>,
    /// The sentence id, in the CSV or the corpus (needed when there are several).
    #[arg(long)]
    pub sentence: Option<String>,
    /// Alignment for the phone modes (.lab, .mlf, .TextGrid, .csv, .json).
    #[arg(long)]
    pub align: Option<PathBuf>,
    #[command(flatten)]
    pub labels: super::LabelFlags,
    /// Seed of a built-in corpus (use the one the model was trained with).
    #[arg(long, default_value_t = mouthpiece::corpus::DEFAULT_SEED)]
    pub seed: u64,
    /// Print one JSON object (bitrate_bps, pose_bitrate_bps, bits_per_frame, bytes_per_frame,
    /// frames, fps, mode, …).
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct DecodeArgs {
    /// The model file the stream was made with.
    pub model: PathBuf,
    /// The stream file.
    pub stream: PathBuf,
    /// A parameters `.csv`, or a video rendered through the model: `.y4m`, with ffmpeg `.mp4`,
    /// `.webm`, `.mkv`, `.mov` or `.avi`, or any other name (`dec_rd0.6` too) a PNG folder.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Frame rate of a video output (a `.csv` keeps the stream's frames).
    #[command(flatten)]
    pub video: super::VideoFlags,
    /// Print one JSON object (bitrate_bps, pose_bitrate_bps, bits_per_frame, bytes_per_frame,
    /// frames, fps, mode, …).
    #[arg(long)]
    pub json: bool,
}

fn load_model(path: &Path) -> Result<AppearanceModel> {
    AppearanceModel::load(path).with_context(|| format!("loading the model {}", path.display()))
}

fn parse_mode(args: &EncodeArgs) -> Result<Mode> {
    let given = args.mode.as_deref();
    let mode: Mode = given
        .unwrap_or("paper1")
        .parse()
        .map_err(|e: String| anyhow::anyhow!("--mode: {e}"))?;
    let Some(k) = args.kbps else {
        return Ok(mode);
    };
    if !(k.is_finite() && k > 0.0) {
        bail!("--kbps {k} must be a positive number of kbit/s");
    }
    match (given, &mode) {
        // paper1 is only the default: --kbps alone asks for rd.
        (None, _) => Ok(Mode::Rd { kbps: k }),
        (Some(g), Mode::Rd { kbps }) if g.trim().to_ascii_lowercase().starts_with("rd:") => {
            bail!(
                "--mode {g} and --kbps {k} both set the rd rate ({kbps} and {k} kbit/s): give one"
            )
        }
        (Some(_), Mode::Rd { .. }) => Ok(Mode::Rd { kbps: k }),
        (Some(_), m) => bail!("--kbps sets the rate of the rd mode, not of {m}"),
    }
}

/// The track and (when the corpus has one) alignment of the sentence to encode.
fn source(
    args: &EncodeArgs,
    model: &AppearanceModel,
) -> Result<(Option<Params>, Option<Alignment>)> {
    if let Some(spec) = &args.corpus {
        if args.params.is_some() {
            bail!("give either a parameters CSV or --corpus, not both");
        }
        let id = args
            .sentence
            .as_ref()
            .context("--corpus needs --sentence ID")?;
        let corpus = super::open_corpus(spec, args.seed)?;
        let i = corpus
            .sentences()
            .iter()
            .position(|s| &s.id == id)
            .with_context(|| format!("{spec}: no sentence {id:?}"))?;
        let s = corpus
            .load(i)
            .with_context(|| format!("loading sentence {id:?} of {spec}"))?;
        let p = model.project_sequence(&s.info.id, &s.frames, &s.shapes)?;
        return Ok((Some(p), s.alignment));
    }
    let Some(path) = &args.params else {
        return Ok((None, None));
    };
    let mut tracks = read_csv(path)?;
    let ids = |tracks: &[Params]| {
        tracks
            .iter()
            .take(5)
            .map(|t| t.sentence.as_str())
            .collect::<Vec<_>>()
            .join(", ")
            + if tracks.len() > 5 { ", …" } else { "" }
    };
    if let Some(id) = &args.sentence {
        let all = ids(&tracks);
        tracks.retain(|t| &t.sentence == id);
        if tracks.is_empty() {
            bail!("{}: no sentence {id:?} (it holds {all})", path.display());
        }
    }
    match tracks.len() {
        0 => bail!("{}: no frames to encode", path.display()),
        1 => Ok((tracks.pop(), None)),
        n => bail!(
            "{} holds {n} sentences ({}); pick one with --sentence ID",
            path.display(),
            ids(&tracks)
        ),
    }
}

/// `resampled`: the frames and frame rate of a video written at another rate than the stream's.
fn print_stats(
    stats: &StreamStats,
    t: usize,
    json: bool,
    verb: &str,
    path: &Path,
    resampled: Option<(usize, f64)>,
) {
    if json {
        let mut v = stats.report();
        v["compression_vs_float32"] = serde_json::json!(stats.compression_vs_float32(t));
        v[verb] = serde_json::json!(path.display().to_string());
        if let Some((n, fps)) = resampled {
            v["written_frames"] = serde_json::json!(n);
            v["written_fps"] = serde_json::json!(fps);
        }
        println!("{v}");
    } else {
        println!(
            "{}: {} frames at {} fps, mode {}: {:.1} bit/s appearance ({:.2}x vs float32), {:.1} bit/s pose, {:.1} bit/s in all with the {} bytes of header and checks, {:.2} bits/frame ({:.2} bytes/frame) -> {}",
            verb,
            stats.frames,
            mouthpiece::media::format_frame_rate(stats.fps),
            stats.mode,
            stats.bitrate_bps(),
            stats.compression_vs_float32(t),
            stats.pose_bitrate_bps(),
            stats.total_bitrate_bps(),
            stats.header_bits.div_ceil(8),
            stats.bits_per_frame(),
            stats.bits_per_frame() / 8.0,
            path.display()
        );
        if let Some((n, fps)) = resampled {
            println!(
                "  (the video is resampled in time: {n} frames at {} fps)",
                mouthpiece::media::format_frame_rate(fps)
            );
        }
    }
}

pub fn run_encode(args: EncodeArgs) -> Result<()> {
    let mode = parse_mode(&args)?;
    let rd_kbps = match mode {
        Mode::Rd { kbps } => Some(kbps),
        _ => None,
    };
    let model = load_model(&args.model)?;
    let ctx = context_of(&model);
    let (params, corpus_alignment) = source(&args, &model)?;
    let encoded = match mode {
        Mode::Phones { residual } => {
            let alignment = match (&args.align, corpus_alignment) {
                (Some(p), _) => read_labels(p, &args.labels.options()?)
                    .with_context(|| format!("reading the alignment {}", p.display()))?,
                (None, Some(a)) => a,
                (None, None) => bail!(
                    "--mode {mode} needs an alignment: --align FILE, or --corpus … --sentence … with alignments"
                ),
            };
            // The stream is tied to this model (its fingerprint), and only its phone models
            // can turn the phones back into frames: refuse now rather than write a stream
            // that no decoder can play.
            let pm = PhoneModels::load(&args.model)?
                .with_context(|| format!("{}: {NO_PHONE_MODELS}", args.model.display()))?;
            if residual {
                let params = params.context(
                    "--mode phones+residual needs the true track too: a parameters CSV or --corpus … --sentence …",
                )?;
                let regen = pm.regenerator(model.frame_rate());
                encode_phone_stream(&alignment, Some((&params, &regen)), &ctx)?
            } else {
                encode_phone_stream(&alignment, None, &ctx)?
            }
        }
        m => {
            let params =
                params.context("give a parameters CSV, or --corpus CORPUS --sentence ID")?;
            codec::encode(&params, &ctx, &m)
                .with_context(|| format!("encoding sentence {:?}", params.sentence))?
        }
    };
    mouthpiece::output::write_bytes_atomic(&args.output, &encoded.bytes)
        .with_context(|| format!("writing {}", args.output.display()))?;
    if let Some(kbps) = rd_kbps {
        let got = encoded.stats.bitrate_bps() / 1000.0;
        // The step sizes are water-filled to the rate; at the ends of their range the rate
        // asked cannot be met.
        if (got - kbps).abs() > 0.15 * kbps && !args.json {
            let (side, steps) = if got > kbps {
                ("above", "the coarsest steps")
            } else {
                ("below", "the finest steps")
            };
            super::progress::note(&format!(
                "the appearance takes {got:.3} kbit/s, {side} the {kbps} kbit/s asked: {steps} \
                 the rd mode has give no {}",
                if got > kbps { "less" } else { "more" }
            ));
        }
    }
    print_stats(
        &encoded.stats,
        model.n_modes(),
        args.json,
        "encoded",
        &args.output,
        None,
    );
    Ok(())
}

pub fn run_decode(args: DecodeArgs) -> Result<()> {
    let model = load_model(&args.model)?;
    let bytes = std::fs::read(&args.stream)
        .with_context(|| format!("reading {}", args.stream.display()))?;
    if bytes.is_empty() {
        bail!(
            "{}: the file is empty (not a mouthpiece face stream)",
            args.stream.display()
        );
    }
    let pm = PhoneModels::load(&args.model)?;
    let regen = pm.as_ref().map(|m| m.regenerator(model.frame_rate()));
    let decoded = decode_for_model(
        &bytes,
        &model,
        regen.as_ref().map(|r| r as &dyn Regenerator),
    )
    .with_context(|| {
        format!(
            "decoding {} with the model {}",
            args.stream.display(),
            args.model.display()
        )
    })?;
    let is_csv = args
        .output
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    let mut resampled = None;
    if is_csv {
        write_csv(&args.output, std::slice::from_ref(&decoded.params))
            .with_context(|| format!("writing {}", args.output.display()))?;
    } else {
        let (params, fps) = args
            .video
            .resample(decoded.params.frames.clone(), model.frame_rate())?;
        super::write_rendered_video(&model, &params, fps, None, &args.video, &args.output)?;
        if !mouthpiece::media::same_frame_rate(fps, model.frame_rate()) {
            resampled = Some((params.len(), fps));
        }
    }
    print_stats(
        &decoded.stats,
        model.n_modes(),
        args.json,
        "decoded",
        &args.output,
        resampled,
    );
    Ok(())
}
