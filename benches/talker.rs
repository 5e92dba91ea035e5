//! Rendering speed of the built-in talker: sentences of frames in memory at 360×288.
//! The target is 1,000 frames in under 10 s on a 2-core machine.

use criterion::{criterion_group, criterion_main, Criterion};
use mouthpiece::corpus::synth::{BuiltinCorpus, TalkerConfig};
use mouthpiece::corpus::CorpusSource;
use std::hint::black_box;

fn bench_talker(c: &mut Criterion) {
    let corpus = BuiltinCorpus::new(TalkerConfig::with_sentences(12));
    // Enough whole sentences for about 1,000 frames.
    let mut n = 0;
    let mut frames = 0;
    while frames < 1000 && n < corpus.sentences().len() {
        frames += corpus.sentences()[n].n_frames;
        n += 1;
    }
    let mut g = c.benchmark_group("talker");
    g.sample_size(10);
    g.bench_function(format!("render_{frames}_frames_360x288"), |b| {
        b.iter(|| {
            for i in 0..n {
                black_box(corpus.load(i).unwrap());
            }
        })
    });
    g.bench_function("one_frame_360x288", |b| {
        b.iter(|| black_box(corpus.load_frame(0, 40).unwrap()))
    });
    g.bench_function("shapes_only_one_sentence", |b| {
        b.iter(|| black_box(corpus.load_shapes(0).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, bench_talker);
criterion_main!(benches);
