//! `say` end to end with the model loaded: text → phones → durations → MLPG → rendered frames
//! and the formant voice → a `.y4m` and `.wav` on disk, for a sentence of about 3 s. Prints
//! the frames rendered per second against the 25 frames/s of real time.
//!
//! The model: `MOUTHPIECE_SAY_MODEL=FILE` (e.g. one made by `mouthpiece train builtin`), else a
//! model trained here on `builtin:8` (300 images, the default 6,000 pixels).

use criterion::{criterion_group, criterion_main, Criterion};
use mouthpiece::animate::{train_speech, Generator, PhoneModelOptions, TalkingHead};
use mouthpiece::corpus::synth::voice;
use mouthpiece::media::write_rendered;
use mouthpiece::model::{AppearanceModel, TrainOptions};
use mouthpiece::phonetics::Frontend;
use std::hint::black_box;
use std::path::Path;

const TEXT: &str = "Bob took the map to the harbour before the storm.";

fn head() -> TalkingHead {
    if let Ok(p) = std::env::var("MOUTHPIECE_SAY_MODEL") {
        return TalkingHead::load(Path::new(&p)).unwrap();
    }
    let corpus = mouthpiece::corpus::open("builtin:8", 0).unwrap();
    let opts = TrainOptions {
        max_images: Some(300),
        ..Default::default()
    };
    let model = AppearanceModel::train(corpus.as_ref(), &opts).unwrap();
    train_speech(model, corpus.as_ref(), &PhoneModelOptions::default())
        .unwrap()
        .0
}

/// One `say`: returns the number of frames written.
fn say(head: &TalkingHead, fe: &Frontend, out: &Path) -> usize {
    let (a, _) = head.alignment_for_text(fe, TEXT, 1.0).unwrap();
    let n = a.n_frames(head.fps());
    let frames = head.frames_for_alignment(&a, n, Generator::Mlpg).unwrap();
    let audio = voice::synthesise(&a, 0);
    write_rendered(out, n, head.fps(), Some(&audio), |k| {
        head.model.render(&frames[k])
    })
    .unwrap();
    n
}

fn bench(c: &mut Criterion) {
    let head = head();
    let fe = Frontend::builtin();
    let dir = std::env::temp_dir().join(format!("mouthpiece-bench-say-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("say.y4m");
    let n = say(&head, &fe, &out);
    let seconds = n as f64 / head.fps();
    let t0 = std::time::Instant::now();
    let reps = 3;
    for _ in 0..reps {
        black_box(say(&head, &fe, &out));
    }
    let per_s = t0.elapsed().as_secs_f64() / reps as f64;
    println!(
        "say: {n} frames ({seconds:.2} s of speech) in {per_s:.3} s: {:.0} frames/s, {:.1}× real time ({} modes, {}×{})",
        n as f64 / per_s,
        seconds / per_s,
        head.model.n_modes(),
        head.model.width(),
        head.model.height()
    );
    let mut g = c.benchmark_group("say");
    g.sample_size(10);
    g.bench_function("say_sentence_to_y4m", |b| {
        b.iter(|| black_box(say(&head, &fe, &out)))
    });
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench);
criterion_main!(benches);
