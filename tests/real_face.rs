//! A real face: the carphone clip (`tests/data/real-video/carphone`, a man talking in a car,
//! 176×144, dlib landmarks; train `a`, test `b`). Compositing: the test frames projected into
//! a model trained on `a` and drawn onto their own footage with a feathered edge, against
//! the mean training frame (the default) and a hard edge, measured inside the face.
//!
//! `cargo test --test real_face -- --nocapture` prints the figures.

use mouthpiece::corpus::{self, Split};
use mouthpiece::eval::metrics::psnr_masked_db;
use mouthpiece::model::{AppearanceModel, TrainOptions};
use std::path::PathBuf;

fn carphone() -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/real-video/carphone")
        .display()
        .to_string()
}

/// Runs the `mouthpiece` program with `args`.
fn mouthpiece(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_mouthpiece"))
        .args(args)
        .output()
        .unwrap()
}

/// A fresh folder `name` under the test temporary folder, and the model `train` makes there
/// from the carphone corpus with its defaults: `(folder, model)`.
fn fresh_dir_with_cli_model(name: &str) -> (PathBuf, PathBuf) {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let model = dir.join("car.mpce");
    let o = mouthpiece(&[
        "train",
        &carphone(),
        "-o",
        model.to_str().unwrap(),
        "--no-adapt-voice",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    (dir, model)
}

/// Pixels within `margin` px of the mesh drawn at the true landmarks: the face and the seam
/// around it.
fn face_mask(m: &AppearanceModel, shape: &mouthpiece::geometry::Shape, margin: i64) -> Vec<bool> {
    let (w, h) = (m.width() as i64, m.height() as i64);
    let inside = m.reference_frame().coverage(shape, m.width(), m.height());
    let mut out = vec![false; inside.len()];
    for y in 0..h {
        for x in 0..w {
            if !inside[(y * w + x) as usize] {
                continue;
            }
            for dy in -margin..=margin {
                for dx in -margin..=margin {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx >= 0 && ny >= 0 && nx < w && ny < h {
                        out[(ny * w + nx) as usize] = true;
                    }
                }
            }
        }
    }
    out
}

#[test]
fn the_face_drawn_onto_its_own_footage_with_a_feathered_edge_shows_no_seam() {
    let corpus = corpus::open(&carphone(), 0).unwrap();
    let model = AppearanceModel::train(corpus.as_ref(), &TrainOptions::default()).unwrap();
    let test = corpus.split_indices(Split::Test);
    assert_eq!(test.len(), 1);
    let s = corpus.load(test[0]).unwrap();
    let params = model
        .project_sequence(&s.info.id, &s.frames, &s.shapes)
        .unwrap();
    let (soft, hard) = (model.edge_alpha(0.05), model.edge_alpha(0.0));
    // Mean PSNR over frames inside the face (with a 3 px margin for the seam).
    let mut sums = [0.0f64; 3];
    for (k, p) in params.frames.iter().enumerate() {
        let truth = &s.frames[k];
        let mask = face_mask(&model, &s.shapes[k], 3);
        let at = |x: u32, y: u32| mask[(y * model.width() + x) as usize];
        let mean_bg = model.render(p);
        let own_soft = model.render_onto(p, truth, &soft).unwrap();
        let own_hard = model.render_onto(p, truth, &hard).unwrap();
        for (acc, img) in sums.iter_mut().zip([&mean_bg, &own_hard, &own_soft]) {
            *acc += psnr_masked_db(img, truth, at);
        }
    }
    let n = params.frames.len() as f64;
    let [mean_bg, own_hard, own_soft] = sums.map(|v| v / n);
    println!(
        "carphone b, {} frames, {} modes, face + 3 px: onto the mean frame {mean_bg:.2} dB, onto its own frames hard edge {own_hard:.2} dB, feathered (0.05) {own_soft:.2} dB",
        params.frames.len(),
        model.n_modes()
    );
    assert!(own_hard > mean_bg, "{own_hard} vs {mean_bg}");
    assert!(own_soft > own_hard, "{own_soft} vs {own_hard}");
    // A background of another size is refused, not drawn.
    let small = image::RgbImage::new(10, 10);
    let e = model
        .render_onto(&params.frames[0], &small, &soft)
        .unwrap_err();
    assert!(e.to_string().contains("expected the model's size"), "{e}");
}

#[test]
fn render_takes_a_background_video_or_still_and_refuses_one_of_another_size() {
    let (dir, model) = fresh_dir_with_cli_model("mouthpiece-real-face");
    let csv = dir.join("b.csv");
    let run = mouthpiece;
    let ok = |o: &std::process::Output| {
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr))
    };
    let car = carphone();
    ok(&run(&[
        "project",
        model.to_str().unwrap(),
        &car,
        "--split",
        "test",
        "-o",
        csv.to_str().unwrap(),
    ]));
    // `render MODEL CSV -o OUT --background BACKGROUND`.
    let render_onto = |out: &std::path::Path, background: &str| {
        run(&[
            "render",
            model.to_str().unwrap(),
            csv.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--background",
            background,
        ])
    };
    let out = dir.join("onto-own");
    ok(&render_onto(&out, &format!("{car}/frames/b")));
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 36);
    ok(&render_onto(
        &dir.join("onto-still.y4m"),
        &format!("{car}/frames/b/000001.png"),
    ));
    let small = dir.join("small.png");
    image::RgbImage::new(64, 48).save(&small).unwrap();
    let o = render_onto(&dir.join("never.y4m"), small.to_str().unwrap());
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("small.png") && e.contains("64x48") && e.contains("176x144"),
        "{e}"
    );
    assert!(!dir.join("never.y4m").exists());
}

/// `eval fit`'s figures on carphone `b` (5% perturbation, seed 0) for a model of `pixels`
/// reference pixels (`None`: the default, three per face pixel) fitted with the default fitter.
fn carphone_fit(pixels: Option<usize>) -> (AppearanceModel, mouthpiece::eval::fit::FitReport) {
    carphone_fit_with(pixels, mouthpiece::fit::FitOptions::default())
}

/// [`carphone_fit`] with other fit options.
fn carphone_fit_with(
    pixels: Option<usize>,
    fit: mouthpiece::fit::FitOptions,
) -> (AppearanceModel, mouthpiece::eval::fit::FitReport) {
    use mouthpiece::fit::Fitter;
    let corpus = corpus::open(&carphone(), 0).unwrap();
    let opts = TrainOptions {
        pixels,
        ..TrainOptions::default()
    };
    let model = AppearanceModel::train(corpus.as_ref(), &opts).unwrap();
    let report = {
        let fitter = Fitter::new(&model, fit).unwrap();
        mouthpiece::eval::fit::evaluate(&fitter, corpus.as_ref(), 0.05, Default::default(), 0, None)
            .unwrap()
            .0
    };
    (model, report)
}

#[test]
fn the_default_model_is_sized_from_the_face_and_fits_the_real_clip_within_a_pixel() {
    let (model, r) = carphone_fit(None);
    // The face covers about 1,960 of the 176×144 frame's pixels: three reference pixels each
    // (a 6,000-pixel frame, the old default, diverged on 10 of these frames when every
    // pixel was fitted).
    let px = model.reference_frame().n_pixels();
    println!(
        "carphone b, default model ({px} pixels): {} frames, mean {:.3} px, median {:.3} px, {} diverged, {} recovered",
        r.frames, r.mean_error_px, r.median_error_px, r.diverged_frames, r.recovered_frames
    );
    assert!((5500..=6000).contains(&px), "{px} pixels");
    assert_eq!(r.frames, 36);
    assert_eq!(r.diverged_frames, 0);
    // The goal is 1.0 px mean (dlib's landmarks carry about a pixel of noise):
    // 0.992 px measured; 1.046 px with a face-sized 1,962-pixel frame, 25.4 px at 6,000
    // pixels before the fitter thinned a dense frame's samples.
    assert!(r.mean_error_px <= 1.0, "{}", r.mean_error_px);
}

#[test]
fn eval_fit_with_menpofits_starts_runs_from_the_mean_shape_and_lands_where_the_default_does() {
    let (_dir, model) = fresh_dir_with_cli_model("mouthpiece-real-face-menpofit");
    let car = carphone();
    let run = |args: &[&str]| {
        let o = mouthpiece(args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        o
    };
    let fit = |style: &str| -> serde_json::Value {
        let o = run(&[
            "eval",
            "fit",
            model.to_str().unwrap(),
            &car,
            "--seed",
            "0",
            "--perturb-style",
            style,
            "--json",
        ]);
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let (normal, menpofit) = (fit("normal"), fit("menpofit"));
    let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
    println!(
        "carphone b, menpofit's starts: {:.2} px off, fitted {:.3} px, {} diverged (normal: {:.2} px off, {:.3} px)",
        f(&menpofit, "mean_initial_error_px"),
        f(&menpofit, "mean_error_px"),
        menpofit["diverged_frames"],
        f(&normal, "mean_initial_error_px"),
        f(&normal, "mean_error_px")
    );
    assert_eq!(menpofit["perturb_style"], "menpofit");
    assert_eq!(normal["perturb_style"], "normal");
    // The mean shape in the box starts further off than the moved truth (6.1 px against
    // 3.5 px measured), and the fits end in the same place.
    assert!(f(&menpofit, "mean_initial_error_px") > f(&normal, "mean_initial_error_px") + 1.0);
    assert_eq!(menpofit["diverged_frames"], 0);
    assert!((f(&menpofit, "mean_error_px") - f(&normal, "mean_error_px")).abs() < 0.05);
}

#[test]
fn track_notes_footage_of_another_size_than_the_models_when_it_searches_for_the_face() {
    let (dir, model) = fresh_dir_with_cli_model("mouthpiece-real-face-big");
    let big = dir.join("big");
    std::fs::create_dir_all(&big).unwrap();
    let car = carphone();
    let run = mouthpiece;
    // Two of the clip's frames at twice their size.
    for k in 1..=2 {
        let f = PathBuf::from(&car).join(format!("frames/a/{k:06}.png"));
        let img = image::open(&f).unwrap().to_rgb8();
        image::imageops::resize(&img, 352, 288, image::imageops::FilterType::Triangle)
            .save(big.join(format!("{k:06}.png")))
            .unwrap();
    }
    let track = |extra: &[&str]| {
        let out = dir.join(format!("out{}", extra.len()));
        let mut args = vec![
            "track",
            model.to_str().unwrap(),
            big.to_str().unwrap(),
            "-o",
        ];
        args.push(out.to_str().unwrap());
        args.extend_from_slice(&["--fps", "25"]);
        args.extend_from_slice(extra);
        let o = run(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let e = track(&[]);
    assert!(
        e.contains("352x288") && e.contains("176x144") && e.contains("--bbox"),
        "{e}"
    );
    // With a starting box there is no search, and no note.
    let e = track(&["--bbox", "100,60,120,140"]);
    assert!(!e.contains("the face search"), "{e}");
}

#[test]
fn the_fitter_does_not_diverge_on_the_real_clip_whatever_the_reference_frame_size() {
    // Before the fitter weighed the mesh's edge down and scaled its coarse blur to the face,
    // 3,000 and 6,000 pixels diverged on 2 and 10 of these 36 frames.
    for pixels in [1000, 6000] {
        let (_, r) = carphone_fit(Some(pixels));
        println!(
            "carphone b, {pixels} pixels: mean {:.3} px, {} diverged",
            r.mean_error_px, r.diverged_frames
        );
        assert_eq!(r.diverged_frames, 0, "{pixels} pixels");
        assert!(
            r.mean_error_px < 1.4,
            "{pixels} pixels: {}",
            r.mean_error_px
        );
    }
    // A frame twice the face's density is fitted on one pixel in two: where it lands is the
    // same as from every pixel (1.011 and 1.010 px measured), at half the cost.
    let every = mouthpiece::fit::FitOptions {
        grid_density: f64::INFINITY,
        ..Default::default()
    };
    let (_, all) = carphone_fit_with(Some(4000), every);
    let (_, thinned) = carphone_fit(Some(4000));
    println!(
        "carphone b, 4000 pixels: mean {:.3} px fitting every pixel, {:.3} px one in two",
        all.mean_error_px, thinned.mean_error_px
    );
    assert_eq!(thinned.diverged_frames, 0);
    assert!((thinned.mean_error_px - all.mean_error_px).abs() < 0.02);
}

#[test]
fn a_fit_from_the_true_landmarks_of_a_small_face_stays_on_it() {
    // Frame 1 of carphone `a`: with the full coarse-level blur on its 25-pixel half-size face,
    // every start ran off the face (70 px away).
    use mouthpiece::fit::{FitOptions, Fitter};
    let corpus = corpus::open(&carphone(), 0).unwrap();
    let model = AppearanceModel::train(corpus.as_ref(), &TrainOptions::default()).unwrap();
    let fitter = Fitter::new(&model, FitOptions::default()).unwrap();
    let s = corpus.load(corpus.split_indices(Split::Train)[0]).unwrap();
    for k in [0, 40, 79] {
        let r = fitter.fit(&s.frames[k], &s.shapes[k]).unwrap();
        let e = r.shape.mean_distance(&s.shapes[k]);
        assert!(
            e < 1.5 && r.ok(fitter.options()),
            "frame {k}: {e} px, residual {}",
            r.residual
        );
    }
}

#[test]
fn the_real_clips_pose_costs_under_600_bit_s_and_moves_the_landmarks_under_a_seventh_pixel() {
    use mouthpiece::codec::{self, CodecContext, Mode};
    let corpus = corpus::open(&carphone(), 0).unwrap();
    let model = AppearanceModel::train(corpus.as_ref(), &TrainOptions::default()).unwrap();
    let s = corpus.load(corpus.split_indices(Split::Test)[0]).unwrap();
    let params = model
        .project_sequence(&s.info.id, &s.frames, &s.shapes)
        .unwrap();
    let ctx = CodecContext {
        mode_sd: model.mode_sd(),
        fingerprint: model.fingerprint(),
        fps: model.frame_rate(),
    };
    let enc = codec::encode(&params, &ctx, &Mode::Rd { kbps: 1.2 }).unwrap();
    let dec = codec::decode(&enc.bytes, &ctx).unwrap();
    // The landmarks each decoded pose moves, against the same c at the encoder's pose.
    let mut moved = 0.0;
    for (a, b) in params.frames.iter().zip(&dec.params.frames) {
        let at = |pose: &mouthpiece::geometry::Pose| model.shape_of(&b.c, pose);
        moved += at(&a.pose).mean_distance(&at(&b.pose));
    }
    moved /= params.frames.len() as f64;
    let rate = enc.stats.pose_bitrate_bps();
    println!("carphone b pose: {rate:.1} bit/s, landmarks moved {moved:.3} px on average");
    // Before: fixed steps of 1/8 px, 2^-10 rad and 0.1% of scale, 753 bit/s.
    assert!(rate < 600.0, "{rate} bit/s");
    assert!(moved < 0.15, "{moved} px");
}

/// Dubbing machinery on a real face (the clip has no sound, so no phone models): each test
/// frame gets the mouth of the frame 18 later through the lower-face operator, composited
/// inside the lower-face mask with its colour matched.
#[test]
fn a_real_faces_mouth_is_replaced_inside_the_lower_face_and_nothing_else_changes() {
    use mouthpiece::animate::dub::{DubOptions, Dubber};
    use mouthpiece::eval::metrics::{mouth_rect, psnr_rect_db};
    let corpus = corpus::open(&carphone(), 0).unwrap();
    let model = AppearanceModel::train(corpus.as_ref(), &TrainOptions::default()).unwrap();
    let s = corpus.load(corpus.split_indices(Split::Test)[0]).unwrap();
    let tracked = model
        .project_sequence(&s.info.id, &s.frames, &s.shapes)
        .unwrap()
        .frames;
    let dubber = Dubber::new(&model, DubOptions::default()).unwrap();
    let plain = Dubber::new(
        &model,
        DubOptions {
            colour_match: false,
            ..DubOptions::default()
        },
    )
    .unwrap();
    let n = tracked.len();
    // A picture: frames 6, 12 and 30, their own face above, dubbed with the later mouth below.
    let (cw, ch) = (110u32, 90u32);
    let mut sheet = image::RgbImage::new(3 * cw, 2 * ch);
    let (mut to_source, mut to_own, mut ceiling, mut ceiling_plain) = (0.0, 0.0, 0.0, 0.0);
    let mut changed_outside = 0usize;
    for k in 0..n {
        let j = (k + 18) % n;
        let (footage, tk) = (&s.frames[k], &tracked[k]);
        let src = model.shape_of(&tracked[j].c, &tk.pose);
        let own = model.shape_of(&tk.c, &tk.pose);
        let d = dubber
            .frame(footage, tk, &dubber.params(tk, &tracked[j].c))
            .unwrap();
        let mouth = |a: &mouthpiece::geometry::Shape, b: &mouthpiece::geometry::Shape| {
            (48..68)
                .map(|i| (a.points[i] - b.points[i]).norm())
                .sum::<f64>()
                / 20.0
        };
        if let Some(col) = [6, 12, 30].iter().position(|&f| f == k) {
            for (row, im) in [footage, &d.image].into_iter().enumerate() {
                let crop = image::imageops::crop_imm(im, 45, 45, cw, ch).to_image();
                image::imageops::replace(
                    &mut sheet,
                    &crop,
                    (col as u32 * cw) as i64,
                    (row as u32 * ch) as i64,
                );
            }
        }
        to_source += mouth(&d.shape, &src) / n as f64;
        to_own += mouth(&d.shape, &own) / n as f64;
        changed_outside += d
            .image
            .as_raw()
            .chunks_exact(3)
            .zip(footage.as_raw().chunks_exact(3))
            .zip(&d.mask)
            .filter(|((p, q), &w)| w <= 0.0 && p != q)
            .count();
        let rect = mouth_rect(&s.shapes[k], 0.3, footage.width(), footage.height());
        let same = |dd: &Dubber| {
            let f = dd.frame(footage, tk, &dd.params(tk, &tk.c)).unwrap();
            psnr_rect_db(&f.image, footage, rect)
        };
        ceiling += same(&dubber) / n as f64;
        ceiling_plain += same(&plain) / n as f64;
    }
    println!(
        "carphone b, mouth of the frame 18 later: dubbed mouth {to_source:.3} px from it, {to_own:.3} px from the frame's own; own face composited: mouth-box PSNR {ceiling:.2} dB colour-matched, {ceiling_plain:.2} dB not; {changed_outside} pixels changed outside the mask"
    );
    let picture = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("carphone-dub.png");
    image::imageops::resize(
        &sheet,
        2 * sheet.width(),
        2 * sheet.height(),
        image::imageops::FilterType::Lanczos3,
    )
    .save(&picture)
    .unwrap();
    println!("wrote {}", picture.display());
    assert_eq!(changed_outside, 0);
    assert!(to_source < 0.5 * to_own, "{to_source} vs {to_own}");
    assert!(
        ceiling >= ceiling_plain - 0.05,
        "{ceiling} vs {ceiling_plain}"
    );
    assert!(ceiling > 24.0, "{ceiling}");
}

/// menpofit 0.7.1's HolisticAAM on the same frames, its appearance model at 5 to 35
/// components from the true landmarks, luma PSNR over the mesh in the frame, pooled
/// (`tools/menpofit/measure.py`, metric B, uint8; measured 2026-12-18).
const MENPOFIT_MESH_DB: [(usize, f64); 6] = [
    (5, 28.24),
    (10, 28.66),
    (14, 28.96),
    (20, 29.22),
    (30, 29.46),
    (35, 29.54),
];

#[test]
fn the_texture_model_reproduces_held_out_faces_at_least_as_well_as_menpofits_at_equal_modes() {
    let (dir, model) = fresh_dir_with_cli_model("mouthpiece-real-face-reconstruction");
    let reconstruct = |corpus: &str, more: &[&str]| {
        let mut args = vec!["eval", "reconstruction", model.to_str().unwrap(), corpus];
        args.extend_from_slice(more);
        mouthpiece(&args)
    };
    let o = reconstruct(&carphone(), &["--modes", "5,10,14,20,30,35", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(r["frames"], 36);
    assert_eq!(r["held_out"], true);
    let ceiling = r["resampling_db"].as_f64().unwrap();
    let rows = r["rows"].as_array().unwrap();
    assert_eq!(rows.len(), MENPOFIT_MESH_DB.len());
    for (row, (modes, menpofit)) in rows.iter().zip(MENPOFIT_MESH_DB) {
        let (texture, combined) = (
            row["texture_db"].as_f64().unwrap(),
            row["combined_db"].as_f64().unwrap(),
        );
        println!(
            "carphone b, {modes} modes, over the mesh: texture model {texture:.2} dB (menpofit {menpofit:.2}), combined model rendered {combined:.2} dB ({} modes), resampling alone {ceiling:.2} dB",
            row["combined_modes"]
        );
        assert_eq!(row["texture_modes"], modes);
        // The goal: at least as good. Measured 0.03–0.15 dB above (a face-sized
        // frame was 0.04–0.10 dB below).
        assert!(
            texture >= menpofit,
            "{modes} modes: {texture} dB, menpofit's {menpofit}"
        );
        assert!(ceiling > texture && texture > combined, "{row}");
    }
    // A mode count of 0 is refused before anything is measured.
    let o = reconstruct(&carphone(), &["--modes", "0"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("at least 1"));
    // Landmarks that put the face outside the frame are refused, naming the file (when the
    // corpus is read), not scored as a perfect match.
    let off = dir.join("off-frame");
    copy_dir(std::path::Path::new(&carphone()), &off);
    let pts = off.join("landmarks/b/000001.pts");
    let text = std::fs::read_to_string(&pts).unwrap();
    let moved: String = text
        .lines()
        .map(|l| match l.split_whitespace().collect::<Vec<_>>()[..] {
            [x, y] if x.parse::<f64>().is_ok() => format!(
                "{} {}\n",
                x.parse::<f64>().unwrap() + 1000.0,
                y.parse::<f64>().unwrap() + 1000.0
            ),
            _ => format!("{l}\n"),
        })
        .collect();
    std::fs::write(&pts, moved).unwrap();
    let o = reconstruct(off.to_str().unwrap(), &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(
        err.contains("000001.pts") && err.contains("far outside the 176x144 frame"),
        "{err}"
    );
}

/// Copies the folder `from` to `to`, recursively.
fn copy_dir(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let dest = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &dest);
        } else {
            std::fs::copy(e.path(), dest).unwrap();
        }
    }
}

#[test]
fn an_encoder_that_refines_by_analysis_by_synthesis_codes_a_face_closer_to_the_real_frames() {
    let (dir, model) = fresh_dir_with_cli_model("mouthpiece-real-face-refine");
    let carphone_path = carphone();
    let codec = |more: &[&str]| -> serde_json::Value {
        let mut args = vec![
            "eval",
            "codec",
            model.to_str().unwrap(),
            &carphone_path,
            "--rd-kbps",
            "3",
            "--observer",
            "none",
            "--json",
        ];
        args.extend_from_slice(more);
        let o = mouthpiece(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let face = |v: &serde_json::Value, mode: &str| -> (f64, f64) {
        let row = v["rows"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["mode"] == mode)
            .unwrap_or_else(|| panic!("no {mode} row in {v}"));
        (
            row["face_psnr_vs_original_db"].as_f64().unwrap(),
            row["bitrate_bps"].as_f64().unwrap() + row["pose_bitrate_bps"].as_f64().unwrap(),
        )
    };
    let (plain, refined) = (codec(&[]), codec(&["--refine"]));
    for mode in ["float32", "rd:3"] {
        let ((before, _), (after, bps)) = (face(&plain, mode), face(&refined, mode));
        println!("carphone b, {mode}: face vs real frames {before:.2} dB projected, {after:.2} dB refined, {bps:.0} bit/s in all");
        // Measured 27.31 -> 28.79 dB (float32) and 27.27 -> 28.63 dB (rd:3, 3.49 kbit/s
        // with the pose); the 30 dB is not reached.
        assert!(after > before + 1.0, "{mode}: {before} -> {after} dB");
    }
    // `project --refine` writes the refined track, frame for frame; drawn onto the clip's
    // own footage (for dubbing) its face is closer to the real one than the projection's.
    let face_on_footage = |refine: &[&str], name: &str| -> f64 {
        let csv = dir.join(format!("{name}.csv"));
        let mut args = vec![
            "project",
            model.to_str().unwrap(),
            &carphone_path,
            "--split",
            "test",
            "-o",
            csv.to_str().unwrap(),
            "--json",
        ];
        args.extend_from_slice(refine);
        let o = mouthpiece(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["frames"], 36);
        let out = dir.join(name);
        let footage = format!("{carphone_path}/frames/b");
        let o = mouthpiece(&[
            "render",
            model.to_str().unwrap(),
            csv.to_str().unwrap(),
            "--background",
            &footage,
            "-o",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let o = mouthpiece(&[
            "compare",
            out.to_str().unwrap(),
            &footage,
            "--landmarks",
            &format!("{carphone_path}/landmarks/b"),
            "--json",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v["face_psnr_db"].as_f64().unwrap()
    };
    let (projected, refined) = (
        face_on_footage(&[], "projected"),
        face_on_footage(&["--refine"], "refined"),
    );
    println!("carphone b, drawn onto its own footage (feathered): face {projected:.2} dB projected, {refined:.2} dB refined");
    // Measured 30.36 and 31.18 dB.
    assert!(refined > projected + 0.4, "{projected} -> {refined} dB");
}

#[test]
fn the_default_frame_oversamples_a_small_face_and_not_one_the_cap_would_barely_oversample() {
    use mouthpiece::model::{default_pixels, MAX_DEFAULT_PIXELS};
    // A carphone face in image pixels covers about 1,960 pixels at scale 1.
    let face = mouthpiece::geometry::pts::read_pts(std::path::Path::new(&format!(
        "{}/landmarks/a/000001.pts",
        carphone()
    )))
    .unwrap();
    let at = |scale: f64| default_pixels(&face, scale);
    let own = at(1.0) as f64 / 3.0;
    println!("carphone frame 1's face: {own:.0} pixels");
    assert!((1700.0..2300.0).contains(&own), "{own}");
    // Half the size: three pixels each.
    assert!(
        (at(0.5) as f64 - 0.75 * own).abs() < 0.02 * own,
        "{}",
        at(0.5)
    );
    // 1.2 times: three each would pass the cap, which still gives 2 and more: the cap.
    assert_eq!(at(1.2), MAX_DEFAULT_PIXELS);
    // 1.5 times (4,400 pixels): the cap would give only 1.36 each, so the face's own size.
    let big = at(1.5) as f64;
    assert!((big - 2.25 * own).abs() < 0.02 * big, "{big}");
    // Far larger faces: the cap, as before.
    assert_eq!(at(3.0), MAX_DEFAULT_PIXELS);
}
