//! Fitting and tracking on the built-in talker with a small model trained once.

use mouthpiece::corpus::{self, CorpusSource, DiskCorpus, Sentence, Split};
use mouthpiece::eval::fit as evaluate;
use mouthpiece::fit::bootstrap::{bootstrap, BootstrapOptions};
use mouthpiece::fit::init::{self, BBox};
use mouthpiece::fit::track::{track, write_corpus, CorpusOut, Start};
use mouthpiece::fit::{FitError, FitOptions, Fitter};
use mouthpiece::model::{AppearanceModel, TrainOptions};
use mouthpiece::Shape;
use std::collections::BTreeMap;
use std::sync::OnceLock;

fn corpus() -> &'static dyn CorpusSource {
    static C: OnceLock<Box<dyn CorpusSource>> = OnceLock::new();
    C.get_or_init(|| corpus::open("builtin:8", 1).unwrap())
        .as_ref()
}

fn small_train() -> TrainOptions {
    TrainOptions {
        max_images: Some(300),
        pixels: Some(3000),
        ..TrainOptions::default()
    }
}

fn model() -> &'static AppearanceModel {
    static M: OnceLock<AppearanceModel> = OnceLock::new();
    M.get_or_init(|| AppearanceModel::train(corpus(), &small_train()).unwrap())
}

fn fitter() -> &'static Fitter<'static> {
    static F: OnceLock<Fitter<'static>> = OnceLock::new();
    F.get_or_init(|| Fitter::new(model(), FitOptions::default()).unwrap())
}

fn test_sentence() -> &'static Sentence {
    static S: OnceLock<Sentence> = OnceLock::new();
    S.get_or_init(|| {
        corpus()
            .load(corpus().split_indices(Split::Test)[0])
            .unwrap()
    })
}

fn mean_error(a: &[Shape], b: &[Shape]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| x.mean_distance(y))
        .sum::<f64>()
        / a.len() as f64
}

#[test]
fn fits_from_perturbed_truth_land_near_a_pixel_and_none_diverge() {
    let (r, per) =
        evaluate::evaluate(fitter(), corpus(), 0.05, Default::default(), 3, Some(40)).unwrap();
    assert_eq!(per.len(), 40);
    // The small test model (300 images, 3,000 pixels); the full-size figure is measured by
    // `mouthpiece eval fit`.
    assert!(r.mean_error_px <= 1.5, "{r:?}");
    assert!(r.median_error_px <= 0.6, "{r:?}");
    assert_eq!(r.diverged_frames, 0, "{r:?}");
    assert!(r.mean_error_px < 0.2 * r.mean_initial_error_px, "{r:?}");
}

#[test]
fn the_blurred_coarse_level_converges_from_ten_pixels_off() {
    // One start, no retries: what the coarse level alone does from the truth moved by 10 px
    // (beyond the sharp level's basin on this synthetic face). The blurred model must also
    // converge to the truth, not beside it.
    let s = test_sentence();
    let one = |smooth_px: f64| FitOptions {
        smooth_px,
        starts: 1,
        retries: 1,
        ..FitOptions::default()
    };
    let blurred = Fitter::new(model(), one(1.5)).unwrap();
    let sharp = Fitter::new(model(), one(0.0)).unwrap();
    let (mut eb, mut es) = (0.0, 0.0);
    let mut n = 0.0;
    for f in (0..s.frames.len()).step_by(10) {
        for (dx, dy) in [(10.0, 0.0), (0.0, 10.0), (-10.0, 0.0), (0.0, -10.0)] {
            let p = mouthpiece::Pose {
                scale: 1.0,
                rotation_rad: 0.0,
                tx_px: dx,
                ty_px: dy,
            };
            let start = s.shapes[f].transformed(&p);
            eb += blurred
                .fit(&s.frames[f], &start)
                .unwrap()
                .shape
                .mean_distance(&s.shapes[f]);
            es += sharp
                .fit(&s.frames[f], &start)
                .unwrap()
                .shape
                .mean_distance(&s.shapes[f]);
            n += 1.0;
        }
    }
    let (eb, es) = (eb / n, es / n);
    eprintln!("10 px off: blurred {eb:.3} px, sharp {es:.3} px");
    assert!(eb < 0.6, "blurred {eb:.3} px, sharp {es:.3} px");
    assert!(eb < es, "blurred {eb:.3} px, sharp {es:.3} px");
}

#[test]
fn evaluation_is_deterministic_for_a_seed() {
    let (a, _) =
        evaluate::evaluate(fitter(), corpus(), 0.05, Default::default(), 9, Some(3)).unwrap();
    let (b, _) =
        evaluate::evaluate(fitter(), corpus(), 0.05, Default::default(), 9, Some(3)).unwrap();
    assert_eq!(a.mean_error_px, b.mean_error_px);
    assert_eq!(a.mean_initial_error_px, b.mean_initial_error_px);
}

#[test]
fn tracking_a_test_sentence_from_its_first_truth_does_not_drift() {
    let s = test_sentence();
    let fits = track(
        fitter(),
        &s.frames,
        &Start::Shape(s.shapes[0].clone()),
        &|_, _| {},
    )
    .unwrap();
    let shapes: Vec<Shape> = fits.iter().map(|r| r.shape.clone()).collect();
    let n = shapes.len();
    let all = mean_error(&shapes, &s.shapes);
    let last = mean_error(&shapes[n - 10..], &s.shapes[n - 10..]);
    assert!(all < 1.0, "mean {all:.3} px over {n} frames");
    assert!(last < 1.0, "last ten frames {last:.3} px");
}

#[test]
fn analysis_by_synthesis_finds_the_parameters_a_render_was_drawn_from() {
    // A frame the model can draw exactly, started half a deviation off in every mode and a
    // pixel and a half off in position: the refined render matches it far better, and never
    // worse than where it started.
    use mouthpiece::eval::metrics::HullRegion;
    use mouthpiece::fit::refine::refine;
    let m = model();
    let s = test_sentence();
    let truth = m.project(&s.frames[4], &s.shapes[4]);
    let image = m.render(&truth);
    let shape = m.shape_of(&truth.c, &truth.pose);
    let mut start = truth.clone();
    for (v, sd) in start.c.iter_mut().zip(m.mode_sd()) {
        *v += 0.5 * sd;
    }
    start.pose.tx_px += 1.5;
    let region = HullRegion::of_shape(&shape, image.width(), image.height());
    let db = |p: &mouthpiece::model::params::FrameParams| region.psnr_luma_db(&image, &m.render(p));
    let refined = refine(m, &image, &shape, &start, 8).unwrap();
    let (before, after) = (db(&start), db(&refined));
    let off_px = (refined.pose.tx_px - truth.pose.tx_px).abs();
    println!("refine: {before:.2} -> {after:.2} dB, translation {off_px:.3} px off");
    assert!(after > before + 10.0, "{before:.2} -> {after:.2} dB");
    assert!(off_px < 0.2, "{off_px} px");
    // No iterations: the start itself.
    assert_eq!(refine(m, &image, &shape, &start, 0).unwrap(), start);
    // An image of another size is refused, not read out of bounds.
    let small = image::RgbImage::new(20, 20);
    let e = refine(m, &small, &shape, &start, 2).unwrap_err();
    assert!(e.to_string().contains("20x20"), "{e}");
}

#[test]
fn the_automatic_search_finds_the_face() {
    let s = test_sentence();
    let start = init::search(fitter(), &s.frames[5]).unwrap();
    let r = fitter().fit(&s.frames[5], &start).unwrap();
    let e = r.shape.mean_distance(&s.shapes[5]);
    assert!(e < 2.0, "{e:.2} px");
    assert!(r.ok(fitter().options()));
}

#[test]
fn a_box_start_fits_like_a_shape_start() {
    let s = test_sentence();
    let b = BBox::of(&s.shapes[3]);
    let start = init::shape_in_box(fitter(), &b);
    let r = fitter().fit(&s.frames[3], &start).unwrap();
    let e = r.shape.mean_distance(&s.shapes[3]);
    assert!(e < 1.5, "{e:.2} px");
}

#[test]
fn a_fit_started_far_from_the_face_fails_its_quality_test() {
    let s = test_sentence();
    let start = init::shape_in_box(
        fitter(),
        &BBox {
            x: 2.0,
            y: 2.0,
            w: 40.0,
            h: 40.0,
        },
    );
    let r = fitter().fit(&s.frames[0], &start).unwrap();
    assert!(r.shape.mean_distance(&s.shapes[0]) > 10.0);
    assert!(!r.ok(fitter().options()), "residual {}", r.residual);
}

#[test]
fn a_shape_with_the_wrong_point_count_is_refused() {
    let s = test_sentence();
    let short = Shape {
        points: s.shapes[0].points[..60].to_vec(),
    };
    let e = fitter().fit(&s.frames[0], &short).unwrap_err();
    assert!(matches!(e, FitError::PointCount { got: 60, .. }), "{e}");
    assert!(e.to_string().contains("60 landmarks"), "{e}");
}

#[test]
fn a_grid_density_that_is_not_positive_is_refused() {
    for bad in [0.0, -1.0, f64::NAN] {
        let opts = FitOptions {
            grid_density: bad,
            ..FitOptions::default()
        };
        let e = Fitter::new(model(), opts).unwrap_err();
        assert!(e.to_string().contains("grid density"), "{e}");
    }
}

#[test]
fn a_box_outside_the_image_is_refused() {
    let b = BBox::parse("300,200,100,100").unwrap();
    let e = b.check_inside(360, 288).unwrap_err();
    assert!(
        e.to_string().contains("not inside the 360x288 image"),
        "{e}"
    );
    assert!(BBox::parse("1,2,3").is_err());
    let s = test_sentence();
    let e = track(fitter(), &s.frames[..1], &Start::BBox(b), &|_, _| {}).unwrap_err();
    assert!(matches!(e, FitError::BoxOutside { .. }));
}

#[test]
fn concurrent_appends_to_one_corpus_keep_every_sentence() {
    use mouthpiece::fit::track::append_to_corpus;
    let s = test_sentence();
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("fit_corpus_concurrent");
    let _ = std::fs::remove_dir_all(&dir);
    let out = |id: &'static str| CorpusOut {
        id,
        frames: &s.frames[..2],
        shapes: &s.shapes[..2],
        fps: 25.0,
        flagged: vec![],
        alignment: None,
        audio: None,
        text: None,
        split: None,
    };
    write_corpus(&dir, &out("first"), false).unwrap();
    // Eight appends at once from one process's threads take turns (without the lock they
    // collide on corpus.json's temporary file; `tests/corpus_cli.rs` runs processes).
    let ids = ["a", "b", "c", "d", "e", "f", "g", "h"];
    std::thread::scope(|scope| {
        for id in ids {
            let (dir, out) = (&dir, &out);
            scope.spawn(move || append_to_corpus(dir, &[out(id)]).unwrap());
        }
    });
    let c = DiskCorpus::open(&dir).unwrap();
    let mut listed: Vec<&str> = c.sentences().iter().map(|x| x.id.as_str()).collect();
    listed.sort();
    assert_eq!(listed, ["a", "b", "c", "d", "e", "f", "first", "g", "h"]);
    assert!(!dir.join(".corpus.json.lock").exists());
}

#[test]
fn a_tracked_corpus_opens_with_its_flagged_frames() {
    let s = test_sentence();
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("fit_corpus");
    let _ = std::fs::remove_dir_all(&dir);
    let frames = &s.frames[..6];
    write_corpus(
        &dir,
        &CorpusOut {
            id: "clip",
            frames,
            shapes: &s.shapes[..6],
            fps: 25.0,
            flagged: vec![2, 4],
            alignment: None,
            audio: None,
            text: None,
            split: None,
        },
        false,
    )
    .unwrap();
    let c = DiskCorpus::open(&dir).unwrap();
    assert_eq!(c.sentences()[0].n_frames, 6);
    let back = c.load(0).unwrap();
    assert!(mean_error(&back.shapes, &s.shapes[..6]) < 1e-3);
    let json = std::fs::read_to_string(dir.join("corpus.json")).unwrap();
    assert!(json.contains("\"flagged_frames\""), "{json}");
    assert_eq!(c.sentences()[0].flagged_frames, vec![2, 4]);
    // `train` leaves the flagged frames out of the appearance model.
    let m = AppearanceModel::train(
        &c,
        &TrainOptions {
            pixels: Some(1000),
            ..TrainOptions::default()
        },
    )
    .unwrap();
    assert_eq!(m.info().images, 4);
    // A flag past the sentence's last frame is an error naming the file.
    std::fs::write(
        dir.join("corpus.json"),
        json.replace(
            "\"flagged_frames\": [\n        2,",
            "\"flagged_frames\": [\n        9,",
        ),
    )
    .unwrap();
    let e = match DiskCorpus::open(&dir) {
        Ok(_) => panic!("a flag past the last frame was accepted"),
        Err(e) => e.to_string(),
    };
    assert!(
        e.contains("corpus.json") && e.contains("flagged frame 9"),
        "{e}"
    );
}

#[test]
fn bootstrap_from_a_few_labelled_frames_recovers_the_rest() {
    let s = test_sentence();
    let n = s.frames.len().min(60);
    let frames = &s.frames[..n];
    let labelled: BTreeMap<usize, Shape> = (0..n)
        .step_by(6)
        .map(|k| (k, s.shapes[k].clone()))
        .collect();
    let opts = BootstrapOptions {
        rounds: 2,
        train: TrainOptions {
            pixels: Some(2000),
            ..TrainOptions::default()
        },
        fit: FitOptions::default(),
    };
    let out = bootstrap(frames, 25.0, &labelled, &opts, &|_| {}).unwrap();
    assert_eq!(out.rounds.len(), 2);
    assert_eq!(out.shapes.len(), n);
    let unlabelled: Vec<usize> = (0..n).filter(|k| !labelled.contains_key(k)).collect();
    let e = unlabelled
        .iter()
        .map(|&k| out.shapes[k].mean_distance(&s.shapes[k]))
        .sum::<f64>()
        / unlabelled.len() as f64;
    assert!(
        e < 1.5,
        "{e:.3} px on {} unlabelled frames",
        unlabelled.len()
    );
}
