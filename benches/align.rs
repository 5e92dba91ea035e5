//! Forced alignment speed and memory: a 60 s recording (the three shipped recordings, over
//! and over, with their words) aligned on one core, and then ten minutes of it, printing the
//! real-time factor and the peak resident memory. Criterion then times the parts: the front
//! end, one frame's Gaussian scoring, and the alignment of one short recording.

use criterion::{criterion_group, criterion_main, Criterion};
use mouthpiece::media::{read_wav, Audio};
use mouthpiece::phonetics::Frontend;
use mouthpiece::speech::audio::resample;
use mouthpiece::speech::{AcousticModel, AlignOptions, Aligner};
use std::hint::black_box;
use std::path::PathBuf;
use std::time::Instant;

const RECORDINGS: [(&str, &str); 3] = [
    ("bobby.wav", "bobby ripped the ledger"),
    ("mary.wav", "mary rolled the barrel"),
    ("damon_set_test.wav", "damon fried the omelet"),
];

/// The shipped recordings at 16 kHz, repeated to at least `seconds`, and their words.
fn long_recording(seconds: f64) -> (Audio, String) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/real-speech");
    let parts: Vec<(Audio, &str)> = RECORDINGS
        .iter()
        .map(|(f, t)| {
            (
                resample(&read_wav(&dir.join(f)).unwrap(), 16_000).into_owned(),
                *t,
            )
        })
        .collect();
    let mut samples = Vec::new();
    let mut text = String::new();
    while (samples.len() as f64) < seconds * 16_000.0 {
        for (a, t) in &parts {
            samples.extend_from_slice(&a.samples);
            text.push_str(t);
            text.push_str(". ");
        }
    }
    (
        Audio {
            sample_rate: 16_000,
            samples,
        },
        text,
    )
}

fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn report() {
    let fe = Frontend::builtin();
    let t0 = Instant::now();
    let am = AcousticModel::builtin();
    let load_s = t0.elapsed().as_secs_f64();
    let aligner = Aligner::new(am, AlignOptions::default());
    // Warm the lexicon.
    let (short, short_text) = long_recording(1.0);
    aligner
        .align_text(&short, &short_text, &fe, "warm-up")
        .unwrap();
    let (audio, text) = long_recording(60.0);
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let t = Instant::now();
        let r = aligner.align_text(&audio, &text, &fe, "60 s").unwrap();
        best = best.min(t.elapsed().as_secs_f64());
        black_box(r);
    }
    println!(
        "align: {:.1} s of speech ({} words) in {:.3} s on one thread: {:.0}× real time (model load {:.3} s)",
        audio.duration_s(),
        text.split_whitespace().count(),
        best,
        audio.duration_s() / best,
        load_s
    );
    let (long, long_text) = long_recording(600.0);
    let t = Instant::now();
    let r = aligner
        .align_text(&long, &long_text, &fe, "10 min")
        .unwrap();
    println!(
        "align: {:.0} s of speech in {:.2} s ({:.0}× real time), peak resident memory {:.0} MB, confidence {:.2}",
        long.duration_s(),
        t.elapsed().as_secs_f64(),
        long.duration_s() / t.elapsed().as_secs_f64(),
        peak_rss_mb(),
        r.confidence
    );
}

fn bench(c: &mut Criterion) {
    // One thread: the figures are per core.
    let _ = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build_global();
    report();
    let am = AcousticModel::builtin();
    let fe = Frontend::builtin();
    let (audio, text) = long_recording(1.0);
    let front = am.front_end();
    c.bench_function("front end, 1 s", |b| {
        b.iter(|| black_box(front.features(&audio.samples)))
    });
    let feats = front.features(&audio.samples);
    let mut fs = am.new_frame_scores();
    c.bench_function("score one frame, all 42 codebooks", |b| {
        b.iter(|| am.score_frame(black_box(feats.frame(10)), |_| true, &mut fs))
    });
    let aligner = Aligner::new(am.clone(), AlignOptions::default());
    c.bench_function("align 4.0 s (three recordings)", |b| {
        b.iter(|| black_box(aligner.align_text(&audio, &text, &fe, "bench").unwrap()))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
