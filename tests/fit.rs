//! Fitting and tracking on the built-in talker with a small model trained once.

use mouthpiece::corpus::{self, CorpusSource, Split};
use mouthpiece::fit::{evaluate, init, FitError, FitOptions, Fitter};
use mouthpiece::model::{AppearanceModel, TrainOptions};
use std::sync::OnceLock;

fn corpus() -> &'static dyn CorpusSource {
    static C: OnceLock<Box<dyn CorpusSource>> = OnceLock::new();
    C.get_or_init(|| corpus::open("builtin:8", 1).unwrap()).as_ref()
}

fn model() -> &'static AppearanceModel {
    static M: OnceLock<AppearanceModel> = OnceLock::new();
    M.get_or_init(|| {
        let opts = TrainOptions {
            max_images: Some(300),
            pixels: 3000,
            ..TrainOptions::default()
        };
        AppearanceModel::train(corpus(), &opts).unwrap()
    })
}

fn fitter() -> &'static Fitter<'static> {
    static F: OnceLock<Fitter<'static>> = OnceLock::new();
    F.get_or_init(|| Fitter::new(model(), FitOptions::default()).unwrap())
}

#[test]
fn fits_from_perturbed_truth_are_within_a_pixel() {
    let (r, _) = evaluate::evaluate(fitter(), corpus(), 0.05, 3, Some(40)).unwrap();
    eprintln!("{r:?}");
    assert!(r.mean_error_px <= 1.0, "{r:?}");
    assert_eq!(r.diverged_frames, 0, "{r:?}");
    assert!(r.mean_error_px < r.mean_initial_error_px);
}

#[test]
#[ignore]
fn explore_options() {
    let sent = corpus().load(corpus().split_indices(Split::Test)[0]).unwrap();
    let f = fitter();
    let mut e0 = 0.0;
    let mut e1 = 0.0;
    for k in 0..10 {
        let (_, c) = f.constrain(&sent.shapes[k]);
        e0 += c.mean_distance(&sent.shapes[k]) / 10.0;
        let r = f.fit(&sent.frames[k], &sent.shapes[k]).unwrap();
        e1 += r.shape.mean_distance(&sent.shapes[k]) / 10.0;
        eprintln!("frame {k}: it {} conv {} res {:.3} err {:.3}", r.iterations, r.converged, r.residual, r.shape.mean_distance(&sent.shapes[k]));
    }
    eprintln!("constrain error {e0:.3} px, fit-from-truth error {e1:.3} px");
    {
        let f3 = Fitter::new(model(), FitOptions { levels: 3, method: mouthpiece::fit::Method::ProjectOut, iterations: vec![60, 30, 30], ..FitOptions::default() }).unwrap();
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(1);
        for k in [0usize, 20, 40] {
            let truth = &sent.shapes[k];
            let st = init::perturb(truth, 0.05, &mut rng);
            let r = f3.fit(&sent.frames[k], &st).unwrap();
            let mut reg = [0.0; 4];
            for (i, (a, b)) in r.shape.points.iter().zip(&truth.points).enumerate() {
                let g = if i < 17 { 0 } else if i < 27 { 1 } else if i < 48 { 2 } else { 3 };
                reg[g] += (a - b).norm();
            }
            let d = r.shape.centroid() - truth.centroid();
            eprintln!("frame {k}: jaw {:.2} brows {:.2} nose+eyes {:.2} mouth {:.2} centroid shift ({:.2},{:.2})", reg[0]/17.0, reg[1]/10.0, reg[2]/21.0, reg[3]/20.0, d.x, d.y);
        }
    }
    use mouthpiece::fit::Method;
    for (method, levels, iters, starts) in [(Method::ProjectOut, 2, vec![30, 30], 1), (Method::ProjectOut, 2, vec![30, 30], 5), (Method::ProjectOut, 2, vec![30, 30], 9), (Method::Combined, 2, vec![30, 30], 9), (Method::CombinedThenProjectOut, 2, vec![30, 30], 9)] {
        let prior_weight = 0.0;
        let f = Fitter::new(
            model(),
            FitOptions {
                levels, prior_weight, method, starts,
                iterations: iters.clone(),
                ..FitOptions::default()
            },
        )
        .unwrap();
        let (r, per) = evaluate::evaluate(&f, corpus(), 0.05, 3, Some(40)).unwrap();
        eprintln!("{method:?} levels {levels} {iters:?} starts {starts}: {r:?}");
        for e in per.iter().take(0) {
            eprintln!("  s{} f{} init {:.2} err {:.2} it {} ok {}", e.sentence, e.frame, e.initial_px, e.error_px, e.iterations, e.ok);
        }
    }
}
