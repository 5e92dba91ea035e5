//! Lexicon and letter-to-sound speed: loading the whole CMU dictionary (goal < 150 ms),
//! loading the g2p model, predicting an out-of-vocabulary word, and text → phones.

use criterion::{criterion_group, criterion_main, Criterion};
use mouthpiece::phonetics::{Frontend, G2p, Lexicon};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("lexicon");
    g.sample_size(10);
    g.bench_function("load_whole_cmudict", |b| {
        b.iter(|| black_box(Lexicon::builtin()))
    });
    g.bench_function("load_g2p_model", |b| b.iter(|| black_box(G2p::builtin())));
    let m = G2p::builtin();
    g.bench_function("g2p_predict_blorptastic", |b| {
        b.iter(|| black_box(m.predict(black_box("blorptastic"))))
    });
    let fe = Frontend::builtin();
    g.bench_function("frontend_paper_sentence", |b| {
        b.iter(|| {
            black_box(
                fe.phones("That boy ought not to gorge food while sitting round the campfire")
                    .unwrap(),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
