//! The paper's figures on small inputs: Figure 4 (modes vs images), Figure 5 (observer level
//! vs modes), resynthesis, the modes picture, the degradations on the built-in talker, and the
//! `degrade`, `modes`, `eval modes`, `eval quality` and `perceptual plan` commands.

use image::RgbImage;
use mouthpiece::corpus::{open, CorpusSource, Split};
use mouthpiece::eval::degrade::{degrade, Method};
use mouthpiece::eval::metrics::sequence_psnr_db;
use mouthpiece::eval::modes::{modes_figure, TexturePool};
use mouthpiece::eval::modes_grid::{modes_grid, GRID_SD};
use mouthpiece::eval::observer::Metric;
use mouthpiece::eval::quality::{quality_figure, QualityOptions};
use mouthpiece::eval::resynth::resynthesise;
use mouthpiece::model::{AppearanceModel, TrainOptions};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

const PIXELS: usize = 1500;

/// A 6-sentence built-in talker (test sentences 0 and 5).
fn corpus() -> &'static dyn CorpusSource {
    static C: OnceLock<Box<dyn CorpusSource>> = OnceLock::new();
    C.get_or_init(|| open("builtin:6", mouthpiece::corpus::DEFAULT_SEED).unwrap())
        .as_ref()
}

/// A small model of [`corpus`], every combined mode kept, saved to a file for the commands.
fn model() -> &'static (AppearanceModel, PathBuf) {
    static M: OnceLock<(AppearanceModel, PathBuf)> = OnceLock::new();
    M.get_or_init(|| {
        let opts = TrainOptions {
            modes: Some(1000),
            pixels: Some(PIXELS),
            max_images: Some(250),
            ..TrainOptions::default()
        };
        let m = AppearanceModel::train(corpus(), &opts).unwrap();
        let path = scratch("model").join("small.aam");
        m.save(&path).unwrap();
        (m, path)
    })
}

fn scratch(name: &str) -> PathBuf {
    let d = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("mouthpiece-figures-{name}"));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The first `n` frames of the paper's test sentence (sentence 0) with their landmarks.
fn test_sentence(n: usize) -> (Vec<RgbImage>, Vec<mouthpiece::geometry::Shape>) {
    let s = corpus().load(0).unwrap();
    let n = n.min(s.frames.len());
    (s.frames[..n].to_vec(), s.shapes[..n].to_vec())
}

fn mp(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mouthpiece"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn figure_four_on_every_frame_agrees_with_the_trained_model() {
    // With the whole train split in the draw, the pool's shared reference frame is the one
    // training builds, so the Gram-block shortcut must give the trained model's mode counts.
    let pool = TexturePool::build(corpus(), PIXELS, None, 0).unwrap();
    let all: Vec<usize> = (0..pool.len()).collect();
    let fractions = [0.7, 0.9, 0.95];
    let got = pool.modes_needed(&all, 0.95, &fractions).unwrap();
    let opts = TrainOptions {
        modes: Some(10_000),
        pixels: Some(PIXELS),
        ..TrainOptions::default()
    };
    let trained = AppearanceModel::train(corpus(), &opts).unwrap();
    let cum = trained.info().combined_cumulative_variance;
    let want: Vec<usize> = fractions
        .iter()
        .map(|&f| cum.iter().position(|&c| c >= f - 1e-12).unwrap() + 1)
        .collect();
    assert_eq!(got, want, "cumulative variance {cum:?}");
}

#[test]
fn figure_four_points_are_the_mean_and_sd_of_their_draws_and_reproducible() {
    let pool = TexturePool::build(corpus(), 800, Some(200), 3).unwrap();
    assert_eq!(pool.len(), 200);
    let fig = modes_figure(&pool, &[20, 80, 500], &[0.7, 0.95], 4, 0.95, 7).unwrap();
    assert_eq!(fig.skipped_sizes, vec![500]);
    assert_eq!(fig.points.len(), 4);
    for p in &fig.points {
        assert_eq!(p.draws.len(), 4);
        let mean = p.draws.iter().sum::<usize>() as f64 / 4.0;
        assert!((p.mean_modes - mean).abs() < 1e-12);
        let var = p
            .draws
            .iter()
            .map(|&d| (d as f64 - mean).powi(2))
            .sum::<f64>()
            / 3.0;
        assert!((p.sd_modes - var.sqrt()).abs() < 1e-12);
    }
    // More variance never needs fewer modes.
    for size in [20, 80] {
        let at = |f: f64| {
            fig.points
                .iter()
                .find(|p| p.images == size && p.fraction == f)
                .unwrap()
                .mean_modes
        };
        assert!(at(0.95) >= at(0.7));
    }
    let again = modes_figure(&pool, &[20, 80, 500], &[0.7, 0.95], 4, 0.95, 7).unwrap();
    assert_eq!(fig, again);
    assert!(modes_figure(&pool, &[1], &[0.9], 4, 0.95, 7).is_err());
}

#[test]
fn resynthesis_gets_closer_to_the_original_with_more_modes() {
    let (m, _) = model();
    let (frames, shapes) = test_sentence(20);
    let videos = resynthesise(m, "s", &frames, &shapes, &[1, 3, 1000]).unwrap();
    let names: Vec<&str> = videos.iter().map(|v| v.model.as_str()).collect();
    assert_eq!(names[..2], ["t1", "t3"]);
    assert_eq!(names[2], format!("t{}", m.n_modes()));
    let psnr: Vec<f64> = videos
        .iter()
        .map(|v| sequence_psnr_db(&frames, &v.frames, None))
        .collect();
    assert!(
        psnr[0] < psnr[1] && psnr[1] < psnr[2],
        "PSNR by t: {psnr:?}"
    );
}

#[test]
fn degradations_of_talker_frames_are_monotonic_and_identity_at_fifteen() {
    let (frames, _) = test_sentence(40);
    for method in Method::ALL {
        let d: Vec<f64> = (0..=15)
            .map(|l| Metric::Psnr.distance(&frames, &degrade(&frames, method, l as f64, 0)))
            .collect();
        assert!(
            degrade(&frames, method, 15.0, 0) == frames,
            "{method} at 15"
        );
        for w in d.windows(2) {
            assert!(w[0] >= w[1] - 1e-9, "{method}: distance by level {d:?}");
        }
        assert!(d[0] > d[15] + 3.0, "{method} barely degrades: {d:?}");
    }
}

#[test]
fn figure_five_on_a_small_talker_has_a_level_per_t_and_picks_the_steadiest_observer() {
    let opts = QualityOptions {
        modes: vec![1, 3, 1000],
        images: 200,
        pixels: PIXELS,
        methods: vec![Method::TemporalBlur, Method::TemporalWarp],
        level_step: 3.0,
        ..QualityOptions::default()
    };
    let (fig, rows) = quality_figure(corpus(), &opts, &|_, _| {}).unwrap();
    assert_eq!(
        fig.sentences,
        vec!["s0000".to_string(), "s0005".to_string()]
    );
    assert_eq!(fig.observers.len(), 2 * 4);
    assert_eq!(fig.points.len(), 3);
    assert_eq!(fig.points[2].t, fig.model_modes);
    assert_eq!(rows.len(), 2 * 3);
    for p in &fig.points {
        assert!(p.levels.iter().all(|l| (0.0..=15.0).contains(l)));
        assert!(p.variance_fraction > 0.0 && p.variance_fraction <= 1.0 + 1e-9);
    }
    let chosen = fig
        .observers
        .iter()
        .find(|o| o.method == fig.method && o.metric == fig.metric)
        .unwrap();
    let candidates: Vec<_> = fig
        .observers
        .iter()
        .filter(|o| o.range_of_means_level >= 3.0)
        .collect();
    if !candidates.is_empty() {
        assert!(candidates
            .iter()
            .all(|o| o.mean_sd_level >= chosen.mean_sd_level));
    }
}

#[test]
fn the_modes_picture_has_a_row_per_mode_and_three_columns() {
    let (m, _) = model();
    let g = modes_grid(m, 3);
    assert_eq!(GRID_SD.len(), 3);
    let (cw, ch) = ((g.width() - 2 * 4) / 3, (g.height() - 2 * 4) / 3);
    assert_eq!(g.width(), 3 * cw + 2 * 4);
    assert_eq!(g.height(), 3 * ch + 2 * 4);
    // The middle column (the mean face) is the same in every row; ±2 s.d. differ from it.
    let cell = |img: &RgbImage, r: u32, c: u32| {
        image::imageops::crop_imm(img, c * (cw + 4), r * (ch + 4), cw, ch).to_image()
    };
    assert!(cell(&g, 0, 1) == cell(&g, 2, 1));
    assert!(cell(&g, 0, 0) != cell(&g, 0, 1));
}

#[test]
fn degrade_command_writes_the_degraded_video_and_rejects_a_bad_level() {
    let dir = scratch("degrade");
    let (frames, _) = test_sentence(6);
    let input = dir.join("in");
    mouthpiece::media::write_video(&input, &frames, 25.0, None).unwrap();
    let out = dir.join("out");
    let o = mp(&[
        "degrade",
        input.to_str().unwrap(),
        "--method",
        "blur",
        "--level",
        "5",
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["frames"], 6);
    let back = mouthpiece::media::read_video(&out, 25.0).unwrap();
    assert!(back.frames == degrade(&frames, Method::GaussianBlur, 5.0, 0));
    let bad = mp(&[
        "degrade",
        input.to_str().unwrap(),
        "--method",
        "blur",
        "--level",
        "16",
        "-o",
        dir.join("bad").to_str().unwrap(),
    ]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--level 16"));
    assert!(!dir.join("bad").exists());
}

fn run_ok(args: &[&str]) -> serde_json::Value {
    let o = mp(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn perceptual_plan_and_modes_commands_work_on_a_saved_model() {
    let (_, model_path) = model();
    let dir = scratch("plan");
    let plan_dir = dir.join("plan");
    let v = run_ok(&[
        "perceptual",
        "plan",
        model_path.to_str().unwrap(),
        "builtin:6",
        "-o",
        plan_dir.to_str().unwrap(),
        "--modes",
        "1,3",
        "--repeats",
        "2",
        "--json",
    ]);
    assert_eq!(v["sentence"], "s0000");
    assert_eq!(v["models"], serde_json::json!(["t1", "t3"]));
    let plan = mouthpiece::eval::perceptual::plan::read_plan(&plan_dir.join("plan.json")).unwrap();
    assert_eq!(plan.levels.len(), 16);
    assert_eq!(plan.method, "warp");
    assert_eq!(plan.repeats, 2);
    let n_frames = corpus().sentences()[0].n_frames;
    assert!(plan.tests.iter().all(|t| t.sheet.n_frames == n_frames));
    let missing = mp(&[
        "perceptual",
        "plan",
        model_path.to_str().unwrap(),
        "builtin:6",
        "-o",
        dir.join("p2").to_str().unwrap(),
        "--sentence",
        "nope",
    ]);
    assert!(String::from_utf8_lossy(&missing.stderr).contains("no sentence with id \"nope\""));

    let png = dir.join("modes.png");
    let v = run_ok(&[
        "modes",
        model_path.to_str().unwrap(),
        "-o",
        png.to_str().unwrap(),
        "--count",
        "2",
        "--json",
    ]);
    assert_eq!(v["modes"], 2);
    assert!(image::open(&png).is_ok());
}

#[test]
fn eval_modes_command_writes_csv_and_plots() {
    let dir = scratch("eval modes");
    let v = run_ok(&[
        "eval",
        "modes",
        "builtin:3",
        "-o",
        dir.to_str().unwrap(),
        "--sizes",
        "10,40",
        "--draws",
        "3",
        "--pixels",
        "600",
        "--json",
    ]);
    assert_eq!(v["points"].as_array().unwrap().len(), 2 * 4);
    let csv = std::fs::read_to_string(dir.join("modes.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 8);
    for f in ["modes.png", "modes.svg"] {
        assert!(Path::new(&dir.join(f)).exists(), "{f}");
    }
    let bad = mp(&[
        "eval",
        "modes",
        "builtin:3",
        "-o",
        dir.to_str().unwrap(),
        "--fractions",
        "1.5",
    ]);
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--fractions"));
}

#[test]
fn the_test_split_is_what_figure_five_judges() {
    assert_eq!(corpus().split_indices(Split::Test), vec![0, 5]);
}
