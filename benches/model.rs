//! Hot paths of the appearance model: render one 360×288 frame at t = 14, project one frame,
//! and train on 1,000 frames (the takeo test corpus on a 360×288 canvas; 20 train sentences of 50 frames).

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{criterion_group, criterion_main, Criterion};
use image::RgbImage;
use mouthpiece::model::{AppearanceModel, TrainOptions};
use std::hint::black_box;
use std::time::Duration;

fn benches(c: &mut Criterion) {
    let corpus = common::TakeoCorpus::new(4, 50, 360, 288);
    let model = AppearanceModel::train(
        &corpus,
        &TrainOptions {
            modes: Some(14),
            ..TrainOptions::default()
        },
    )
    .unwrap();
    assert_eq!(model.n_modes(), 14);
    let p = model.project(&corpus.frames[3][7], &corpus.shapes[3][7]);
    let mut out = RgbImage::new(360, 288);
    c.bench_function("render 360x288 t=14", |b| {
        b.iter(|| model.render_into(black_box(&p), &mut out))
    });
    // The machine is shared, so also print the render's CPU time per frame (this thread's
    // user + system time from /proc), which load on the other core does not inflate.
    if let Some(start) = thread_cpu_s() {
        let n = 3000;
        for _ in 0..n {
            model.render_into(black_box(&p), &mut out);
        }
        if let Some(end) = thread_cpu_s() {
            let per = (end - start) / n as f64;
            println!(
                "render 360x288 t=14: {:.3} ms CPU a frame = {:.0} frames/s on one core",
                per * 1e3,
                1.0 / per
            );
        }
    }
    c.bench_function("project 360x288 t=14", |b| {
        b.iter(|| model.project(black_box(&corpus.frames[3][7]), &corpus.shapes[3][7]))
    });

    let big = common::TakeoCorpus::new(21, 50, 360, 288);
    let mut g = c.benchmark_group("train");
    g.sample_size(10).measurement_time(Duration::from_secs(60));
    g.bench_function("train 1000 frames 360x288", |b| {
        b.iter(|| AppearanceModel::train(black_box(&big), &TrainOptions::default()).unwrap())
    });
    g.finish();
}

/// This thread's CPU time in seconds (Linux), from `/proc/thread-self/stat`.
fn thread_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").ok()?;
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    // Fields 14 and 15 of stat (utime, stime) are 11 and 12 after the command name.
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

criterion_group!(model, benches);
criterion_main!(model);
