//! `mouthpiece eval stream MODEL CORPUS`: streaming MLPG against offline on the held-out
//! sentences, one row per look-ahead, with plots of mouth error and latency against it.

use anyhow::Result;
use clap::Args;
use mouthpiece::animate::StreamOptions;
use mouthpiece::eval::stream::{evaluate_stream, StreamRow};
use mouthpiece::eval::synthesis::EvalSentence;
use mouthpiece::eval::{plot_lines, Series};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct EvalStreamArgs {
    /// The model file (with phone models).
    pub model: PathBuf,
    /// The corpus whose test sentences are the truth: a folder or `builtin[:N]`.
    pub corpus: String,
    /// Seed of a built-in corpus (the one the model was trained with).
    #[arg(long, default_value_t = mouthpiece::corpus::DEFAULT_SEED)]
    pub seed: u64,
    /// Look-aheads to measure, in frames (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "0,1,2,3,4,6,8,12")]
    pub lookahead: Vec<usize>,
    /// The most frames one solve covers (`StreamOptions::max_window_frames`).
    #[arg(long, default_value_t = StreamOptions::default().max_window_frames)]
    pub max_window: usize,
    /// Frames past the input's end expected to show whatever phone comes next
    /// (`StreamOptions::future_frames`; 0: none).
    #[arg(long, default_value_t = StreamOptions::default().future_frames)]
    pub future: usize,
    /// Plot mouth-landmark error against look-ahead to this file (.svg or .png).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Plot frame latency (mean and largest) against look-ahead to this file (.svg or .png).
    #[arg(long)]
    pub latency_plot: Option<PathBuf>,
    /// Print one JSON object (`rows`, counts).
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: EvalStreamArgs) -> Result<()> {
    let (head, test) = super::eval::head_and_test_sentences(&a.model, &a.corpus, a.seed)?;
    anyhow::ensure!(
        a.max_window >= 1,
        "--max-window {} (expected at least 1 frame)",
        a.max_window
    );
    let fps = head.fps();
    let pose = head.model.mean_pose();
    let model = &head.model;
    let shape_of = |c: &nalgebra::DVector<f64>| model.shape_of(c, &pose);
    let sentences: Vec<EvalSentence> = test
        .iter()
        .map(|s| EvalSentence {
            alignment: &s.alignment,
            truth_c: &s.c,
        })
        .collect();
    let rows = evaluate_stream(
        &head.phones,
        &sentences,
        fps,
        &shape_of,
        &a.lookahead,
        StreamOptions {
            lookahead_frames: 0,
            max_window_frames: a.max_window,
            future_frames: a.future,
        },
    )?;
    let frames: usize = test.iter().map(|s| s.c.len()).sum();
    if let Some(p) = &a.plot {
        plot_quality(p, &rows)?;
    }
    if let Some(p) = &a.latency_plot {
        plot_latency(p, &rows)?;
    }
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "model": a.model.display().to_string(),
                "corpus": a.corpus,
                "test_sentences": test.len(),
                "test_frames": frames,
                "fps": fps,
                "n_modes": head.phones.n_modes(),
                "max_window_frames": a.max_window,
                "future_frames": a.future,
                "rows": rows,
            })
        );
        return Ok(());
    }
    println!(
        "{} test sentences, {frames} frames at {fps} frames/s, {} modes",
        test.len(),
        head.phones.n_modes()
    );
    println!(
        "{:<10} {:>9} {:>13} {:>11} {:>9} {:>10} {:>13} {:>12} {:>10} {:>10}",
        "look-ahead",
        "ms",
        "mouth_lmd_px",
        "vs_offline",
        "rmse_c",
        "ap_corr",
        "bilabial_px",
        "latency_ms",
        "max_ms",
        "x_realtime"
    );
    // The offline row has no latency: a dash, not NaN.
    let ms = |v: f64| {
        if v.is_finite() {
            format!("{v:.0}")
        } else {
            "—".to_string()
        }
    };
    for r in &rows {
        println!(
            "{:<10} {:>9.0} {:>13.3} {:>10.1}% {:>9.2} {:>10.3} {:>13.3} {:>12} {:>10} {:>10.0}",
            r.lookahead_frames
                .map_or("offline".to_string(), |l| format!("{l} frames")),
            r.lookahead_ms,
            r.mouth_lmd_px,
            r.mouth_vs_offline_pct,
            r.rmse_from_offline_c,
            r.aperture_corr,
            r.bilabial_max_aperture_px,
            ms(r.latency_mean_ms),
            ms(r.latency_max_ms),
            r.real_time_factor
        );
    }
    Ok(())
}

/// Mouth-landmark error of each look-ahead, with offline MLPG as a flat line.
fn plot_quality(path: &std::path::Path, rows: &[StreamRow]) -> Result<()> {
    let streamed: Vec<&StreamRow> = rows
        .iter()
        .filter(|r| r.lookahead_frames.is_some())
        .collect();
    let offline = rows.iter().find(|r| r.lookahead_frames.is_none());
    let mut series = vec![Series {
        name: "streaming MLPG".into(),
        points: streamed
            .iter()
            .map(|r| (r.lookahead_ms, r.mouth_lmd_px, 0.0))
            .collect(),
    }];
    if let (Some(o), Some(first), Some(last)) = (offline, streamed.first(), streamed.last()) {
        series.push(Series {
            name: "offline MLPG (whole sentence)".into(),
            points: vec![
                (first.lookahead_ms, o.mouth_lmd_px, 0.0),
                (last.lookahead_ms, o.mouth_lmd_px, 0.0),
            ],
        });
        series.push(Series {
            name: "offline + 5%".into(),
            points: vec![
                (first.lookahead_ms, 1.05 * o.mouth_lmd_px, 0.0),
                (last.lookahead_ms, 1.05 * o.mouth_lmd_px, 0.0),
            ],
        });
    }
    plot_lines(
        path,
        "Streaming synthesis: quality against look-ahead",
        "look-ahead (ms)",
        "mouth-landmark error (px)",
        &series,
    )?;
    Ok(())
}

/// Mean and largest frame latency of each look-ahead.
fn plot_latency(path: &std::path::Path, rows: &[StreamRow]) -> Result<()> {
    let streamed: Vec<&StreamRow> = rows
        .iter()
        .filter(|r| r.lookahead_frames.is_some())
        .collect();
    let line = |name: &str, f: &dyn Fn(&StreamRow) -> f64| Series {
        name: name.into(),
        points: streamed
            .iter()
            .map(|r| (r.lookahead_ms, f(r), 0.0))
            .collect(),
    };
    plot_lines(
        path,
        "Streaming synthesis: frame latency against look-ahead",
        "look-ahead (ms)",
        "latency (ms), phones arriving as they end",
        &[
            line("mean", &|r| r.latency_mean_ms),
            line("largest", &|r| r.latency_max_ms),
            line("look-ahead alone", &|r| r.lookahead_ms),
        ],
    )?;
    Ok(())
}
