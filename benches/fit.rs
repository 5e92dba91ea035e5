//! One fit (project-out inverse compositional, two levels, 13 ranked starts, blurred coarse
//! level) of a model the size of the reference benchmark: about 2,000 shape-free pixels,
//! 20 shape and 35 texture modes, from the true landmarks moved by a 5% similarity.
//!
//! The built-in talker's landmarks have only 13 shape modes of non-zero variance (its face
//! moves by a few articulators and a head pose), whatever the corpus size or `sub_variance`.
//! To time a 20-mode model the bench trains on the talker's frames with every landmark moved
//! by Gaussian noise of 0.5 px sd (like hand labels), which gives the shape PCA a full rank;
//! 20 shape modes are kept (`TrainOptions::shape_modes`), the last 7 mostly that noise. The
//! cost of a fit depends on the mode counts, not on what the modes hold. The mode counts are
//! printed, and so is the accuracy of this model on 60 test frames.

use criterion::{criterion_group, criterion_main, Criterion};
use mouthpiece::corpus::Split;
use mouthpiece::corpus::{self, CorpusError, CorpusInfo, CorpusSource, Sentence, SentenceInfo};
use mouthpiece::eval::fit as evaluate;
use mouthpiece::fit::{init, FitOptions, Fitter};
use mouthpiece::model::{AppearanceModel, TrainOptions};
use mouthpiece::Shape;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use std::hint::black_box;

/// A corpus whose landmarks are moved by Gaussian noise (deterministic per sentence).
struct Jittered {
    inner: Box<dyn CorpusSource>,
    sd_px: f64,
}

impl Jittered {
    fn jitter(&self, index: usize, shapes: &mut [Shape]) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1000 + index as u64);
        let n = Normal::new(0.0, self.sd_px).unwrap();
        for s in shapes {
            for p in &mut s.points {
                p.x += n.sample(&mut rng);
                p.y += n.sample(&mut rng);
            }
        }
    }
}

impl CorpusSource for Jittered {
    fn info(&self) -> &CorpusInfo {
        self.inner.info()
    }
    fn sentences(&self) -> &[SentenceInfo] {
        self.inner.sentences()
    }
    fn load(&self, index: usize) -> Result<Sentence, CorpusError> {
        let mut s = self.inner.load(index)?;
        self.jitter(index, &mut s.shapes);
        Ok(s)
    }
    fn load_shapes(&self, index: usize) -> Result<Vec<Shape>, CorpusError> {
        let mut s = self.inner.load_shapes(index)?;
        self.jitter(index, &mut s);
        Ok(s)
    }
}

fn benches(c: &mut Criterion) {
    let corpus = corpus::open("builtin:8", 1).unwrap();
    let noisy = Jittered {
        inner: corpus::open("builtin:8", 1).unwrap(),
        sd_px: 0.5,
    };
    let model = AppearanceModel::train(
        &noisy,
        &TrainOptions {
            pixels: Some(2000),
            max_images: Some(400),
            shape_modes: Some(20),
            texture_modes: Some(35),
            ..TrainOptions::default()
        },
    )
    .unwrap();
    let info = model.info();
    eprintln!(
        "model: {} pixels, {} shape, {} texture, {} combined modes",
        info.pixels, info.shape_modes, info.texture_modes, info.combined_modes
    );
    let fitter = Fitter::new(&model, FitOptions::default()).unwrap();
    // Accuracy of this model against the clean landmarks of the test sentences.
    let (r, _) = evaluate::evaluate(
        &fitter,
        corpus.as_ref(),
        0.05,
        Default::default(),
        1,
        Some(60),
    )
    .unwrap();
    eprintln!(
        "accuracy on {} test frames: mean {:.3} px, median {:.3} px, {} diverged",
        r.frames, r.mean_error_px, r.median_error_px, r.diverged_frames
    );
    let s = corpus.load(corpus.split_indices(Split::Test)[0]).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let starts: Vec<Shape> = (0..8)
        .map(|k| init::perturb(&s.shapes[5 * k], 0.05, &mut rng))
        .collect();
    let mut k = 0;
    c.bench_function(
        "fit 2000 px, 20 shape, 35 texture modes, 5% perturbation",
        |b| {
            b.iter(|| {
                k = (k + 1) % starts.len();
                fitter
                    .fit(black_box(&s.frames[5 * k]), black_box(&starts[k]))
                    .unwrap()
            })
        },
    );
}

criterion_group! {
    name = fit;
    config = Criterion::default().sample_size(20);
    targets = benches
}
criterion_main!(fit);
