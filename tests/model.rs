//! The appearance model end to end on an in-memory talking head made from a real photo:
//! training, projection and synthesis, truncation, files, and bad input.

mod common;

use common::{Breakage, TakeoCorpus};
use image::RgbImage;
use mouthpiece::container::{Container, FileError};
use mouthpiece::eval::metrics::psnr_masked_db;
use mouthpiece::model::{AppearanceModel, ModelError, TrainOptions};
use mouthpiece::{FrameParams, Shape};
use std::sync::OnceLock;

fn corpus() -> &'static TakeoCorpus {
    static C: OnceLock<TakeoCorpus> = OnceLock::new();
    C.get_or_init(TakeoCorpus::small)
}

/// Every mode of every sub-model, at about two reference pixels an image pixel.
fn full_model() -> &'static AppearanceModel {
    static M: OnceLock<AppearanceModel> = OnceLock::new();
    M.get_or_init(|| {
        let opts = TrainOptions {
            variance: 1.0,
            pixels: Some(20_000),
            ..TrainOptions::default()
        };
        AppearanceModel::train(corpus(), &opts).unwrap()
    })
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("model");
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// PSNR inside the face (the pixels the mesh covers at `shape`).
fn face_psnr(m: &AppearanceModel, a: &RgbImage, b: &RgbImage, shape: &Shape) -> f64 {
    let mask = m.reference_frame().coverage(shape, a.width(), a.height());
    let w = a.width();
    psnr_masked_db(a, b, |x, y| mask[(y * w + x) as usize])
}

fn reconstruction_psnr(m: &AppearanceModel, sentence: usize, frame: usize) -> f64 {
    let c = corpus();
    let (img, shape) = (&c.frames[sentence][frame], &c.shapes[sentence][frame]);
    let p = m.project(img, shape);
    face_psnr(m, img, &m.render(&p), shape)
}

#[test]
fn training_uses_the_train_split_only() {
    let m = full_model();
    assert_eq!(m.info().images, 75);
    assert_eq!((m.width(), m.height()), (150, 225));
    assert_eq!(m.frame_rate(), 25.0);
}

#[test]
fn psnr_rises_with_t_and_exceeds_40_db_with_every_mode() {
    let m = full_model();
    let frames: Vec<(usize, usize)> = (0..3)
        .flat_map(|s| (0..25).step_by(4).map(move |f| (s, f)))
        .collect();
    let mean_psnr = |mm: &AppearanceModel| {
        frames
            .iter()
            .map(|&(s, f)| reconstruction_psnr(mm, s, f))
            .sum::<f64>()
            / frames.len() as f64
    };
    let mut seen: Vec<f64> = Vec::new();
    for t in [1, 2, 4, 8, 16, m.n_modes()] {
        let psnr = mean_psnr(&m.truncated(t));
        eprintln!("t = {t}: {psnr:.2} dB");
        seen.push(psnr);
    }
    eprintln!("{seen:?}");
    assert!(
        seen.windows(2).all(|w| w[1] > w[0]),
        "PSNR does not rise with t: {seen:?}"
    );
    assert!(*seen.last().unwrap() > 40.0, "all modes: {seen:?}");
}

#[test]
fn projecting_with_every_mode_recovers_the_landmarks() {
    let m = full_model();
    let c = corpus();
    for (s, f) in [(0, 0), (2, 17)] {
        let p = m.project(&c.frames[s][f], &c.shapes[s][f]);
        let back = m.shape_of(&p.c, &p.pose);
        let err = back.mean_distance(&c.shapes[s][f]);
        assert!(err < 1e-6, "sentence {s} frame {f}: {err} px");
    }
}

#[test]
fn default_model_keeps_98_percent_and_reports_its_figures() {
    let m = AppearanceModel::train(corpus(), &TrainOptions::default()).unwrap();
    let info = m.info();
    assert!(info.combined_variance_captured >= 0.98 - 1e-12);
    assert!(info.shape_variance_captured >= 0.95 && info.texture_variance_captured >= 0.95);
    assert_eq!(info.combined_modes, m.n_modes());
    assert_eq!(info.combined_cumulative_variance.len(), m.n_modes());
    assert!(
        (info.pixels as f64 - 6000.0).abs() < 200.0,
        "{} px",
        info.pixels
    );
    let json = serde_json::to_value(&info).unwrap();
    for key in [
        "shape_modes",
        "texture_modes",
        "combined_modes",
        "pixels",
        "images",
    ] {
        assert!(json.get(key).is_some(), "no {key}");
    }
    assert_eq!(m.mode_sd().len(), m.n_modes());
    assert!(m.mode_sd().windows(2).all(|w| w[0] >= w[1]));
    let fixed = AppearanceModel::train(
        corpus(),
        &TrainOptions {
            modes: Some(3),
            ..TrainOptions::default()
        },
    )
    .unwrap();
    assert_eq!(fixed.n_modes(), 3);
}

#[test]
fn training_twice_gives_the_same_model() {
    let opts = TrainOptions {
        max_images: Some(30),
        seed: 7,
        ..TrainOptions::default()
    };
    let a = AppearanceModel::train(corpus(), &opts).unwrap();
    let b = AppearanceModel::train(corpus(), &opts).unwrap();
    assert_eq!(a.fingerprint(), b.fingerprint());
    assert_eq!(a.info().images, 30);
}

#[test]
fn mean_parameters_render_the_mean_face_at_the_mean_pose() {
    let m = full_model();
    let p = FrameParams {
        pose: m.mean_pose(),
        c: nalgebra::DVector::zeros(m.n_modes()),
    };
    let img = m.render(&p);
    let mut again = RgbImage::new(1, 1);
    m.render_into(&p, &mut again);
    assert_eq!(img, again);
    // The face is drawn: the render differs from the bare background inside the mesh.
    assert_ne!(&img, m.background());
}

#[test]
fn save_then_load_renders_bit_identical_frames_and_keeps_other_sections() {
    let m = full_model().truncated(6);
    let path = tmp("m.mpm");
    let mut c = Container::new();
    c.put(b"PHON", vec![1, 2, 3]);
    c.save(&path).unwrap();
    m.save(&path).unwrap();
    let back = AppearanceModel::load(&path).unwrap();
    assert_eq!(back.fingerprint(), m.fingerprint());
    assert_eq!(
        Container::load(&path).unwrap().get(b"PHON"),
        Some(&[1u8, 2, 3][..])
    );
    let cs = corpus();
    for (s, f) in [(0, 5), (3, 20)] {
        let p = m.project(&cs.frames[s][f], &cs.shapes[s][f]);
        assert_eq!(back.project(&cs.frames[s][f], &cs.shapes[s][f]), p);
        assert_eq!(back.render(&p), m.render(&p));
    }
}

#[test]
fn damaged_or_foreign_files_are_refused_clearly() {
    let m = full_model().truncated(2);
    let path = tmp("d.mpm");
    m.save(&path).unwrap();
    let mut bytes = std::fs::read(&path).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x40;
    let bad = tmp("damaged.mpm");
    std::fs::write(&bad, &bytes).unwrap();
    let err = AppearanceModel::load(&bad).unwrap_err();
    assert!(
        matches!(err, ModelError::File(FileError::Checksum { .. })),
        "{err}"
    );
    assert!(err.to_string().contains("damaged.mpm"));

    let short = tmp("short.mpm");
    std::fs::write(&short, &std::fs::read(&path).unwrap()[..100]).unwrap();
    assert!(AppearanceModel::load(&short).is_err());

    let other = tmp("other.mpm");
    let mut c = Container::new();
    c.put(b"PHON", vec![0]);
    c.save(&other).unwrap();
    let err = AppearanceModel::load(&other).unwrap_err().to_string();
    assert!(err.contains("AAM1") && err.contains("other.mpm"), "{err}");

    let text = tmp("text.mpm");
    std::fs::write(&text, "sentence,frame\n").unwrap();
    assert!(matches!(
        AppearanceModel::load(&text),
        Err(ModelError::File(FileError::BadMagic { .. }))
    ));
    assert!(AppearanceModel::load(&tmp("missing.mpm")).is_err());
}

#[test]
fn bad_training_input_gives_errors_naming_the_frame() {
    let mut c = TakeoCorpus::new(2, 6, 150, 225);
    c.breakage = Some(Breakage::ShortShape);
    let err = AppearanceModel::train(&c, &TrainOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("s00") && err.contains("frame 3") && err.contains("67"),
        "{err}"
    );

    c.breakage = Some(Breakage::WrongSize);
    let err = AppearanceModel::train(&c, &TrainOptions::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("frame 2") && err.contains("10x10"), "{err}");

    c.breakage = None;
    for s in &mut c.sentences {
        s.split = mouthpiece::corpus::Split::Test;
    }
    assert!(matches!(
        AppearanceModel::train(&c, &TrainOptions::default()),
        Err(ModelError::NoTrainingData)
    ));

    let c = TakeoCorpus::new(2, 6, 150, 225);
    for bad in [
        TrainOptions {
            modes: Some(0),
            ..TrainOptions::default()
        },
        TrainOptions {
            variance: 0.0,
            ..TrainOptions::default()
        },
        TrainOptions {
            pixels: Some(3),
            ..TrainOptions::default()
        },
        TrainOptions {
            max_images: Some(1),
            ..TrainOptions::default()
        },
    ] {
        assert!(AppearanceModel::train(&c, &bad).is_err(), "{bad:?}");
    }
}

#[test]
fn photometric_normalisation_trains_and_reconstructs() {
    let opts = TrainOptions {
        normalise_light: true,
        variance: 1.0,
        max_images: Some(40),
        ..TrainOptions::default()
    };
    let m = AppearanceModel::train(corpus(), &opts).unwrap();
    assert!(m.info().normalise_light);
    let psnr = reconstruction_psnr(&m, 1, 4);
    assert!(psnr > 30.0, "{psnr:.2} dB");
}

#[test]
fn info_and_render_commands_work_on_a_saved_model() {
    let m = full_model().truncated(5);
    let path = tmp("cli.mpm");
    m.save(&path).unwrap();
    let exe = env!("CARGO_BIN_EXE_mouthpiece");
    let out = std::process::Command::new(exe)
        .args(["info", path.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["combined_modes"], 5);
    assert_eq!(v["images"], 75);

    let cs = corpus();
    let track = mouthpiece::Params {
        sentence: "s01".into(),
        frames: (0..3)
            .map(|f| m.project(&cs.frames[1][f], &cs.shapes[1][f]))
            .collect(),
    };
    let csv = tmp("cli.csv");
    mouthpiece::model::params::write_csv(&csv, std::slice::from_ref(&track)).unwrap();
    let dir = tmp("cli-frames");
    let _ = std::fs::remove_dir_all(&dir);
    let out = std::process::Command::new(exe)
        .args([
            "render",
            path.to_str().unwrap(),
            csv.to_str().unwrap(),
            "-o",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let files = mouthpiece::media::list_images(&dir).unwrap();
    assert_eq!(files.len(), 3);
    // The CSV round trip is exact, so the command renders the library's frames bit for bit.
    let first = image::open(&files[0]).unwrap().to_rgb8();
    assert_eq!(first, m.render(&track.frames[0]));

    // A .y4m output holds the same frames.
    let y4m = tmp("cli.y4m");
    let out = std::process::Command::new(exe)
        .args([
            "render",
            path.to_str().unwrap(),
            csv.to_str().unwrap(),
            "-o",
        ])
        .arg(&y4m)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let video = mouthpiece::media::read_y4m(&y4m).unwrap();
    assert_eq!(video.frames.len(), 3);
    assert_eq!(video.frames[0].dimensions(), (150, 225));

    // A model with fewer modes than the CSV is refused.
    let small = tmp("cli-small.mpm");
    m.truncated(2).save(&small).unwrap();
    let out = std::process::Command::new(exe)
        .args([
            "render",
            small.to_str().unwrap(),
            csv.to_str().unwrap(),
            "-o",
        ])
        .arg(tmp("never"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("5 appearance parameters"));
}

#[test]
fn train_and_project_commands_run_on_the_builtin_talker() {
    let exe = env!("CARGO_BIN_EXE_mouthpiece");
    let model = tmp("builtin.mpm");
    let out = std::process::Command::new(exe)
        .args(["train", "builtin:4", "--modes", "4", "--json", "-o"])
        .arg(&model)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["combined_modes"], 4);
    let csv = tmp("builtin.csv");
    let out = std::process::Command::new(exe)
        .args([
            "project",
            model.to_str().unwrap(),
            "builtin:2",
            "--json",
            "-o",
        ])
        .arg(&csv)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let tracks = mouthpiece::model::params::read_csv(&csv).unwrap();
    assert_eq!(tracks.len(), 2);
    assert_eq!(
        tracks.iter().map(|t| t.frames.len()).sum::<usize>() as u64,
        v["frames"].as_u64().unwrap()
    );
    assert!(tracks.iter().all(|t| t.n_modes() == 4));

    let out = std::process::Command::new(exe)
        .args(["train", "builtin:2", "--variance", "1.5", "-o"])
        .arg(tmp("never.mpm"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--variance 1.5"));
    assert!(!tmp("never.mpm").exists());
}
