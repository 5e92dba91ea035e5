//! Trajectory generation speed: MLPG for 10,000 frames (400 s at 25 frames/s), with the toy
//! talker's 4 modes and with 30 modes (a typical combined appearance model); and streaming
//! MLPG over the same frames, phones pushed one at a time, one frame of look-ahead (one
//! thread: the stream is sequential).

#[path = "../tests/toy_talker/mod.rs"]
mod toy_talker;

use criterion::{criterion_group, criterion_main, Criterion};
use mouthpiece::animate::{
    generate, Generator, PhoneModelOptions, PhoneModels, StreamOptions, TrainExample,
    TrajectoryStream,
};
use mouthpiece::{Alignment, Segment};
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use toy_talker::FPS;

/// One long alignment of at least `n_frames` frames, made of toy sentences end to end.
fn long_alignment(n_frames: usize) -> Alignment {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut segs: Vec<Segment> = Vec::new();
    let mut t = 0.0;
    while ((t * FPS) as usize) < n_frames {
        for s in toy_talker::random_alignment(&mut rng).segments {
            segs.push(Segment {
                phone: s.phone,
                start_s: t + s.start_s,
                end_s: t + s.end_s,
            });
        }
        t = segs.last().unwrap().end_s;
    }
    Alignment::new(segs)
}

/// Models trained on the toy corpus with c lifted to `n_modes` by a fixed linear map.
fn models(n_modes: usize) -> PhoneModels {
    let corpus = toy_talker::corpus(60, 1);
    let lift = DMatrix::from_fn(n_modes, toy_talker::N_MODES, |i, j| {
        if i < toy_talker::N_MODES {
            (i == j) as u8 as f64
        } else {
            ((i * 7 + j * 3) % 5) as f64 * 0.2 - 0.4
        }
    });
    let lifted: Vec<Vec<DVector<f64>>> = corpus
        .iter()
        .map(|(_, c)| c.iter().map(|v| &lift * v).collect())
        .collect();
    let examples: Vec<TrainExample> = corpus
        .iter()
        .zip(&lifted)
        .map(|((a, _), c)| TrainExample::new(a, c))
        .collect();
    PhoneModels::train(&examples, FPS, &PhoneModelOptions::default()).unwrap()
}

/// Streams `a` phone by phone and counts the frames, stopping after `n_frames`.
fn stream_frames(m: &PhoneModels, a: &Alignment, n_frames: usize) -> usize {
    let mut s = TrajectoryStream::new(m, FPS, StreamOptions::default()).unwrap();
    let mut n = 0;
    for seg in &a.segments {
        s.push(seg.phone, seg.duration_s()).unwrap();
        while let Some(c) = s.next_frame().unwrap() {
            black_box(c);
            n += 1;
        }
        if n >= n_frames {
            break;
        }
    }
    n
}

fn bench(c: &mut Criterion) {
    let a = long_alignment(10_000);
    let mut g = c.benchmark_group("generate_10000_frames");
    g.sample_size(20);
    for n_modes in [4, 30] {
        let m = models(n_modes);
        g.bench_function(format!("mlpg_{n_modes}_modes"), |b| {
            b.iter(|| generate(&m, black_box(&a), FPS, 10_000, Generator::Mlpg).unwrap())
        });
        g.bench_function(format!("steps_{n_modes}_modes"), |b| {
            b.iter(|| generate(&m, black_box(&a), FPS, 10_000, Generator::Steps).unwrap())
        });
        g.bench_function(format!("spline_{n_modes}_modes"), |b| {
            b.iter(|| generate(&m, black_box(&a), FPS, 10_000, Generator::Spline).unwrap())
        });
        g.bench_function(format!("stream_{n_modes}_modes"), |b| {
            b.iter(|| stream_frames(&m, black_box(&a), 10_000))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
