//! One fit (project-out inverse compositional, two levels, 13 starts) of a 2,000-pixel model
//! of the built-in talker from its true landmarks moved by a 5% similarity.

use criterion::{criterion_group, criterion_main, Criterion};
use mouthpiece::corpus::{self, Split};
use mouthpiece::fit::{init, FitOptions, Fitter};
use mouthpiece::model::{AppearanceModel, TrainOptions};
use rand::SeedableRng;
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let corpus = corpus::open("builtin:8", 1).unwrap();
    let model = AppearanceModel::train(
        corpus.as_ref(),
        &TrainOptions {
            pixels: 2000,
            max_images: Some(400),
            sub_variance: 0.9999,
            ..TrainOptions::default()
        },
    )
    .unwrap();
    let info = model.info();
    eprintln!(
        "model: {} pixels, {} shape, {} texture modes",
        info.pixels, info.shape_modes, info.texture_modes
    );
    let fitter = Fitter::new(&model, FitOptions::default()).unwrap();
    let s = corpus.load(corpus.split_indices(Split::Test)[0]).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let start = init::perturb(&s.shapes[10], 0.05, &mut rng);
    c.bench_function("fit 2000 px from a 5% perturbation", |b| {
        b.iter(|| {
            fitter
                .fit(black_box(&s.frames[10]), black_box(&start))
                .unwrap()
        })
    });
}

criterion_group! {
    name = fit;
    config = Criterion::default().sample_size(20);
    targets = benches
}
criterion_main!(fit);
