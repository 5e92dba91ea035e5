//! Streaming synthesis against offline MLPG on held-out sentences (`eval stream`): what each
//! look-ahead costs in mouth error, how late frames come out, and how fast the stream runs.
//!
//! Each sentence's phones are pushed one at a time, as a live recogniser would emit them when
//! each phone ends, and every frame is taken as soon as the stream gives it. A frame's
//! latency is the end time of the last phone pushed when it came out minus the frame's own
//! time: the look-ahead plus the wait for the phone that reaches past it.

use super::metrics::{landmark_error_px, pearson};
use super::synthesis::{bilabial_max_aperture_px, EvalSentence, ShapeFn};
use crate::animate::stream::frames_before;
use crate::animate::TrajectoryStream;
use crate::animate::{generate, AnimateError, Generator, PhoneModels, StreamOptions};
use crate::geometry::landmarks::{apertures_px, MOUTH};
use crate::geometry::Shape;
use crate::phonetics::Alignment;
use nalgebra::DVector;
use std::time::Instant;

/// The figures of one look-ahead (or of offline MLPG) over every held-out frame.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StreamRow {
    /// Frames of look-ahead; `None` for offline MLPG (the whole sentence known).
    pub lookahead_frames: Option<usize>,
    /// The look-ahead in milliseconds (NaN, null in JSON, for offline).
    pub lookahead_ms: f64,
    /// Mean distance in pixels of the 20 mouth landmarks from the truth's.
    pub mouth_lmd_px: f64,
    /// How much larger the mouth error is than offline MLPG's, percent.
    pub mouth_vs_offline_pct: f64,
    /// Root-mean-square difference of c from offline MLPG's, over every frame and mode.
    pub rmse_from_offline_c: f64,
    /// Pearson correlation over time of the inner-lip aperture with the truth's.
    pub aperture_corr: f64,
    /// The worst bilabial closure (see `eval synthesis`), pixels.
    pub bilabial_max_aperture_px: f64,
    /// Mean frame latency, milliseconds (see the module's note).
    pub latency_mean_ms: f64,
    /// Largest frame latency, milliseconds.
    pub latency_max_ms: f64,
    /// CPU time of the trajectory per frame, microseconds (one thread).
    pub us_per_frame: f64,
    /// Seconds of speech the trajectory is generated for per second of CPU time.
    pub real_time_factor: f64,
}

/// One sentence streamed: every frame's c and latency in seconds, and the CPU time it took.
pub struct Streamed {
    /// c of every frame, in order.
    pub c: Vec<DVector<f64>>,
    /// Each frame's latency, seconds.
    pub latency_s: Vec<f64>,
    /// Seconds spent generating.
    pub cpu_s: f64,
}

/// Streams `alignment` through `models` one phone at a time, taking frames as they come.
pub fn stream_alignment(
    models: &PhoneModels,
    alignment: &Alignment,
    fps: f64,
    opts: StreamOptions,
) -> Result<Streamed, AnimateError> {
    let start = Instant::now();
    let mut s = TrajectoryStream::new(models, fps, opts)?;
    let (mut c, mut arrival) = (Vec::new(), Vec::new());
    for seg in &alignment.segments {
        s.push(seg.phone, seg.duration_s())?;
        while let Some(x) = s.next_frame()? {
            c.push(x);
            arrival.push(s.end_s());
        }
    }
    s.finish();
    while let Some(x) = s.next_frame()? {
        c.push(x);
        arrival.push(s.end_s());
    }
    let cpu_s = start.elapsed().as_secs_f64();
    let latency_s = arrival
        .iter()
        .enumerate()
        .map(|(k, &a)| a - k as f64 / fps)
        .collect();
    Ok(Streamed {
        c,
        latency_s,
        cpu_s,
    })
}

/// Offline MLPG and a stream per look-ahead in `lookaheads` (the other options from `base`),
/// on `sentences`; `shape_of` maps c to the landmark shape. The first row is offline. Frames are compared over the frames both
/// the truth and the stream have (the stream covers the frames before the last phone's end).
pub fn evaluate_stream(
    models: &PhoneModels,
    sentences: &[EvalSentence],
    fps: f64,
    shape_of: &ShapeFn<'_>,
    lookaheads: &[usize],
    base: StreamOptions,
) -> Result<Vec<StreamRow>, AnimateError> {
    struct Acc {
        gen: Vec<Shape>,
        apertures: Vec<Vec<f64>>,
        se_offline: f64,
        values: usize,
        latency: Vec<f64>,
        cpu_s: f64,
    }
    let kinds: Vec<Option<usize>> = std::iter::once(None)
        .chain(lookaheads.iter().map(|&l| Some(l)))
        .collect();
    let mut acc: Vec<Acc> = kinds
        .iter()
        .map(|_| Acc {
            gen: Vec::new(),
            apertures: Vec::new(),
            se_offline: 0.0,
            values: 0,
            latency: Vec::new(),
            cpu_s: 0.0,
        })
        .collect();
    // Every kind is compared over the same frames, so the truth is gathered once.
    let mut truth: Vec<Shape> = Vec::new();
    let mut alignments = Vec::new();
    for s in sentences {
        let n = frames_before(s.alignment.end_s(), fps).min(s.truth_c.len());
        if n == 0 {
            continue;
        }
        alignments.push(s.alignment);
        truth.extend(s.truth_c[..n].iter().map(shape_of));
        let started = Instant::now();
        let offline = generate(models, s.alignment, fps, n, Generator::Mlpg)?;
        let offline_cpu = started.elapsed().as_secs_f64();
        for (kind, a) in kinds.iter().zip(acc.iter_mut()) {
            let streamed;
            let (c, cpu_s): (&[DVector<f64>], f64) = match kind {
                None => (&offline, offline_cpu),
                Some(l) => {
                    let opts = StreamOptions {
                        lookahead_frames: *l,
                        max_window_frames: base.max_window_frames.max(*l),
                        ..base
                    };
                    streamed = stream_alignment(models, s.alignment, fps, opts)?;
                    a.latency.extend(streamed.latency_s.iter().take(n));
                    (&streamed.c, streamed.cpu_s)
                }
            };
            let c = &c[..n];
            for (x, y) in c.iter().zip(&offline) {
                a.se_offline += (x - y).norm_squared();
                a.values += x.len();
            }
            let shapes: Vec<Shape> = c.iter().map(shape_of).collect();
            a.apertures.push(apertures_px(&shapes));
            a.gen.extend(shapes);
            a.cpu_s += cpu_s;
        }
    }
    let truth_apertures = apertures_px(&truth);
    let frames = truth.len();
    let mouth_offline = landmark_error_px(&acc[0].gen, &truth, MOUTH);
    Ok(kinds
        .iter()
        .zip(acc)
        .map(|(kind, a)| {
            let mouth = landmark_error_px(&a.gen, &truth, MOUTH);
            let speech_s = frames as f64 / fps;
            let (latency_mean_ms, latency_max_ms) = if a.latency.is_empty() {
                (f64::NAN, f64::NAN)
            } else {
                (
                    1000.0 * a.latency.iter().sum::<f64>() / a.latency.len() as f64,
                    1000.0 * a.latency.iter().copied().fold(f64::MIN, f64::max),
                )
            };
            StreamRow {
                lookahead_frames: *kind,
                lookahead_ms: kind.map_or(f64::NAN, |l| 1000.0 * l as f64 / fps),
                mouth_lmd_px: mouth,
                mouth_vs_offline_pct: 100.0 * (mouth / mouth_offline - 1.0),
                rmse_from_offline_c: if a.values > 0 {
                    (a.se_offline / a.values as f64).sqrt()
                } else {
                    f64::NAN
                },
                aperture_corr: pearson(&apertures_px(&a.gen), &truth_apertures),
                bilabial_max_aperture_px: bilabial_max_aperture_px(&alignments, &a.apertures, fps),
                latency_mean_ms,
                latency_max_ms,
                us_per_frame: 1e6 * a.cpu_s / frames.max(1) as f64,
                real_time_factor: speech_s / a.cpu_s.max(1e-12),
            }
        })
        .collect())
}
