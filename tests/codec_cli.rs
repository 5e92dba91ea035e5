//! `encode`, `decode` and `eval codec` on the built-in talker through a small model: decoded
//! CSVs equal the encoder's reconstruction bit for bit, corpus sentences and phone streams
//! encode, videos render, bad streams and missing phone models give clear errors, and the
//! rate–quality table has the paper's order.

use mouthpiece::animate::phone_models::SECTION_TAG;
use mouthpiece::animate::train_phone_models_from;
use mouthpiece::animate::PhoneModelOptions;
use mouthpiece::codec::regen::context_of;
use mouthpiece::codec::{self, Mode};
use mouthpiece::container::Container;
use mouthpiece::corpus::{self, Split};
use mouthpiece::model::params::{read_csv, write_csv};
use mouthpiece::model::{AppearanceModel, TrainOptions};
use mouthpiece::Params;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

const CORPUS: &str = "builtin:8";

struct Setup {
    model: AppearanceModel,
    /// Model file with a PHMD section.
    with_phones: PathBuf,
    /// The same model without phone models.
    without_phones: PathBuf,
    /// A model trained with another seed (another fingerprint).
    other: PathBuf,
    /// One test sentence's projection.
    params: Params,
    csv: PathBuf,
}

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("codec_cli");
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn train(seed: u64) -> AppearanceModel {
    let c = corpus::open(CORPUS, 0).unwrap();
    AppearanceModel::train(
        c.as_ref(),
        &TrainOptions {
            modes: Some(8),
            sub_variance: 0.995,
            pixels: Some(3000),
            max_images: Some(300),
            seed,
            ..Default::default()
        },
    )
    .unwrap()
}

fn setup() -> &'static Setup {
    static S: OnceLock<Setup> = OnceLock::new();
    S.get_or_init(|| {
        let c = corpus::open(CORPUS, 0).unwrap();
        let model = train(0);
        let pm =
            train_phone_models_from(&model, c.as_ref(), &PhoneModelOptions::default()).unwrap();
        let mut file = Container::new();
        model.write_sections(&mut file);
        let without_phones = tmp("model.mpm");
        file.save(&without_phones).unwrap();
        file.put(SECTION_TAG, pm.write_section());
        let with_phones = tmp("model_phones.mpm");
        file.save(&with_phones).unwrap();
        let other = tmp("other.mpm");
        train(7).save(&other).unwrap();
        let test = c.split_indices(Split::Test);
        let s = c.load(test[0]).unwrap();
        let params = model
            .project_sequence(&s.info.id, &s.frames, &s.shapes)
            .unwrap();
        let csv = tmp("s0.csv");
        write_csv(&csv, std::slice::from_ref(&params)).unwrap();
        Setup {
            model,
            with_phones,
            without_phones,
            other,
            params,
            csv,
        }
    })
}

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mouthpiece"))
        .args(args)
        .output()
        .unwrap()
}

fn ok_json(args: &[&str]) -> serde_json::Value {
    let out = run(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn decoded_csv_equals_the_encoders_reconstruction_bit_for_bit() {
    let st = setup();
    let ctx = context_of(&st.model);
    for mode in ["float32", "paper1", "paper2", "rd:0.9"] {
        let stream = tmp(&format!("{mode}.mpfs"));
        let out_csv = tmp(&format!("{mode}.csv"));
        let e = ok_json(&[
            "encode",
            s(&st.without_phones),
            s(&st.csv),
            "-o",
            s(&stream),
            "--mode",
            mode,
            "--json",
        ]);
        for key in [
            "bitrate_bps",
            "pose_bitrate_bps",
            "bits_per_frame",
            "bytes_per_frame",
            "frames",
            "fps",
            "mode",
        ] {
            assert!(e.get(key).is_some(), "{mode}: no {key} in {e}");
        }
        assert_eq!(
            e["frames"].as_u64().unwrap() as usize,
            st.params.frames.len()
        );
        let d = ok_json(&[
            "decode",
            s(&st.without_phones),
            s(&stream),
            "-o",
            s(&out_csv),
            "--json",
        ]);
        assert_eq!(d["bitrate_bps"], e["bitrate_bps"], "{mode}");
        let m: Mode = mode.parse().unwrap();
        let want = codec::reconstruct(&st.params, &ctx, &m).unwrap();
        let got = read_csv(&out_csv).unwrap().remove(0);
        assert_eq!(got.frames.len(), want.frames.len());
        for (a, b) in got.frames.iter().zip(&want.frames) {
            assert_eq!(a.c, b.c, "{mode}");
            assert_eq!(a.pose.to_array(), b.pose.to_array(), "{mode}");
        }
    }
}

#[test]
fn a_corpus_sentence_encodes_at_the_asked_rate_and_decodes_to_a_video() {
    let st = setup();
    let stream = tmp("corpus.mpfs");
    let e = ok_json(&[
        "encode",
        s(&st.without_phones),
        "--corpus",
        CORPUS,
        "--sentence",
        "s0000",
        "--kbps",
        "1.2",
        "-o",
        s(&stream),
        "--json",
    ]);
    assert_eq!(e["mode"], "rd");
    let rate = e["bitrate_bps"].as_f64().unwrap();
    assert!(
        (rate - 1200.0).abs() < 0.2 * 1200.0,
        "rd at 1.2 kbit/s gave {rate}"
    );
    // A rate for a mode that takes none, or two rates, are refused (paper1 with --kbps was
    // taken for rd, and rd:0.6 with --kbps 1.8 coded at 1.8 kbit/s, both silently).
    let refused = |mode: &str, kbps: &str| -> String {
        let out = tmp("refused.mpfs");
        let _ = std::fs::remove_file(&out);
        let o = run(&[
            "encode",
            s(&st.without_phones),
            "--corpus",
            CORPUS,
            "--sentence",
            "s0000",
            "--mode",
            mode,
            "--kbps",
            kbps,
            "-o",
            s(&out),
        ]);
        assert!(!o.status.success(), "--mode {mode} --kbps {kbps} was taken");
        assert!(!out.exists(), "a refused encode wrote {}", out.display());
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let e1 = refused("paper1", "1");
    assert!(e1.contains("not of paper1"), "{e1}");
    let e2 = refused("rd:0.6", "1.8");
    assert!(e2.contains("give one"), "{e2}");
    let rd = tmp("rd.mpfs");
    let e = ok_json(&[
        "encode",
        s(&st.without_phones),
        "--corpus",
        CORPUS,
        "--sentence",
        "s0000",
        "--mode",
        "rd",
        "--kbps",
        "0.8",
        "-o",
        s(&rd),
        "--json",
    ]);
    let rate = e["bitrate_bps"].as_f64().unwrap();
    assert!(
        (rate - 800.0).abs() < 0.2 * 800.0,
        "rd at 0.8 kbit/s gave {rate}"
    );
    let video = tmp("corpus.y4m");
    let d = ok_json(&[
        "decode",
        s(&st.without_phones),
        s(&stream),
        "-o",
        s(&video),
        "--json",
    ]);
    let v = mouthpiece::media::read_video(&video, 25.0).unwrap();
    assert_eq!(v.frames.len() as u64, d["frames"].as_u64().unwrap());
    assert_eq!(
        v.frames[0].dimensions(),
        (st.model.width(), st.model.height())
    );
    // A dot in a folder's name is not an extension: `dec_rd1.2` is a PNG folder (it was taken
    // for a video with the extension `.2`, and ffmpeg found no format for it).
    let folder = tmp("dec_rd1.2");
    let _ = std::fs::remove_dir_all(&folder);
    let _ = std::fs::remove_file(&folder);
    let d = ok_json(&[
        "decode",
        s(&st.without_phones),
        s(&stream),
        "-o",
        s(&folder),
        "--json",
    ]);
    assert!(folder.is_dir(), "{} is not a folder", folder.display());
    let pngs = mouthpiece::media::list_images(&folder).unwrap();
    assert_eq!(pngs.len() as u64, d["frames"].as_u64().unwrap());
}

#[test]
fn phone_streams_encode_from_the_corpus_and_need_phone_models_to_decode() {
    let st = setup();
    for mode in ["phones", "phones+residual"] {
        let stream = tmp(&format!("{mode}.mpfs"));
        let e = ok_json(&[
            "encode",
            s(&st.with_phones),
            "--corpus",
            CORPUS,
            "--sentence",
            "s0005",
            "--mode",
            mode,
            "-o",
            s(&stream),
            "--json",
        ]);
        assert_eq!(e["mode"], mode);
        let rate = e["bitrate_bps"].as_f64().unwrap();
        assert!(rate > 0.0 && rate < 1000.0, "{mode}: {rate} bit/s");
        let csv = tmp(&format!("{mode}.csv"));
        let d = ok_json(&[
            "decode",
            s(&st.with_phones),
            s(&stream),
            "-o",
            s(&csv),
            "--json",
        ]);
        let got = read_csv(&csv).unwrap().remove(0);
        assert_eq!(got.frames.len() as u64, d["frames"].as_u64().unwrap());
        assert!(got.frames.iter().all(|f| f.c.len() == 8));
        if mode == "phones" {
            let mean = st.model.mean_pose().to_array();
            assert!(got.frames.iter().all(|f| f.pose.to_array() == mean));
        }
        let out = run(&[
            "decode",
            s(&st.without_phones),
            s(&stream),
            "-o",
            s(&tmp("never.csv")),
        ]);
        assert!(!out.status.success());
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("retrain"),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(!tmp("never.csv").exists());
    }
    // From an alignment file: the same stream as from the corpus sentence.
    let c = corpus::open(CORPUS, 0).unwrap();
    let i = c.sentences().iter().position(|x| x.id == "s0005").unwrap();
    let lab = tmp("s0005.lab");
    mouthpiece::phonetics::write_labels(&lab, &c.load_alignment(i).unwrap().unwrap()).unwrap();
    let from_file = tmp("from_lab.mpfs");
    let e = ok_json(&[
        "encode",
        s(&st.with_phones),
        "--align",
        s(&lab),
        "--mode",
        "phones",
        "-o",
        s(&from_file),
        "--json",
    ]);
    assert_eq!(e["mode"], "phones");
    let pm = mouthpiece::animate::PhoneModels::load(&st.with_phones)
        .unwrap()
        .unwrap();
    let regen = pm.regenerator(st.model.frame_rate());
    let a = codec::regen::decode_for_model(
        &std::fs::read(&from_file).unwrap(),
        &st.model,
        Some(&regen),
    )
    .unwrap();
    assert_eq!(a.alignment.unwrap().phones(), {
        let al = c.load_alignment(i).unwrap().unwrap();
        al.phones()
    });
    let out = run(&[
        "encode",
        s(&st.with_phones),
        s(&st.csv),
        "--mode",
        "phones",
        "-o",
        s(&tmp("never.mpfs")),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("needs an alignment"));
}

#[test]
fn damaged_foreign_and_mismatched_streams_are_refused_clearly() {
    let st = setup();
    let stream = tmp("good.mpfs");
    ok_json(&[
        "encode",
        s(&st.without_phones),
        s(&st.csv),
        "-o",
        s(&stream),
        "--mode",
        "paper2",
        "--json",
    ]);
    let bytes = std::fs::read(&stream).unwrap();
    let truncated = tmp("truncated.mpfs");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    let mut flipped = bytes.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x10;
    let damaged = tmp("damaged.mpfs");
    std::fs::write(&damaged, &flipped).unwrap();
    let cases: [(&Path, &Path, &str); 4] = [
        (&st.without_phones, &truncated, "truncated"),
        (&st.without_phones, &damaged, "CRC"),
        (&st.without_phones, &st.csv, "not a mouthpiece face stream"),
        (&st.other, &stream, "not with this model"),
    ];
    for (model, input, want) in cases {
        let out_csv = tmp("refused.csv");
        let out = run(&["decode", s(model), s(input), "-o", s(&out_csv)]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success());
        assert!(err.contains(want), "{}: {err}", input.display());
        assert!(!out_csv.exists());
    }
    let out = run(&[
        "encode",
        s(&st.without_phones),
        s(&st.csv),
        "-o",
        s(&tmp("never.mpfs")),
        "--mode",
        "paper3",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown codec mode"));
}

#[test]
fn eval_codec_gives_rows_in_the_papers_order_with_a_csv_and_plots() {
    let st = setup();
    let dir = tmp("eval");
    let v = ok_json(&[
        "eval",
        "codec",
        s(&st.with_phones),
        CORPUS,
        "--max-sentences",
        "1",
        "--rd-kbps",
        "0.9,1.8",
        // The default blur observer costs minutes here; the warp one exercises the same path.
        "--observer",
        "warp",
        "-o",
        s(&dir),
        "--json",
    ]);
    let rows = v["rows"].as_array().unwrap();
    let modes: Vec<&str> = rows.iter().map(|r| r["mode"].as_str().unwrap()).collect();
    assert_eq!(
        modes,
        [
            "float32",
            "paper1",
            "paper2",
            "rd:0.9",
            "rd:1.8",
            "phones",
            "phones+residual"
        ]
    );
    let get = |m: &str, k: &str| {
        rows.iter().find(|r| r["mode"] == m).unwrap()[k]
            .as_f64()
            .unwrap()
    };
    assert!(get("paper1", "psnr_vs_uncoded_db") > get("paper2", "psnr_vs_uncoded_db"));
    assert!(get("paper1", "bitrate_bps") > get("paper2", "bitrate_bps"));
    assert!(get("float32", "psnr_vs_uncoded_db") > get("paper1", "psnr_vs_uncoded_db"));
    assert!(get("phones", "bitrate_bps") < get("rd:0.9", "bitrate_bps"));
    for r in rows {
        assert!(r["psnr_vs_original_db"].as_f64().unwrap() > 10.0, "{r}");
        let level = r["observer_level"].as_f64().unwrap();
        assert!((0.0..=15.0).contains(&level), "{r}");
        // The face figures: luma PSNR and SSIM inside the landmarks' hull.
        assert!(
            r["face_psnr_vs_original_db"].as_f64().unwrap() > 10.0,
            "{r}"
        );
        for k in ["face_ssim_vs_uncoded", "face_ssim_vs_original"] {
            let v = r[k].as_f64().unwrap();
            assert!(v > 0.0 && v <= 1.0, "{k}: {r}");
        }
    }
    // The face figures follow the rate as the whole-frame ones do.
    assert!(get("paper1", "face_psnr_vs_uncoded_db") > get("paper2", "face_psnr_vs_uncoded_db"));
    assert!(get("rd:1.8", "face_psnr_vs_uncoded_db") > get("rd:0.9", "face_psnr_vs_uncoded_db"));
    assert!(get("paper1", "face_ssim_vs_uncoded") >= get("paper2", "face_ssim_vs_uncoded"));
    // The face holds the differences: it is further from the uncoded render than the frame.
    assert!(get("paper2", "face_psnr_vs_uncoded_db") < get("paper2", "psnr_vs_uncoded_db"));
    for f in [
        "rate_quality.csv",
        "rate_quality_vs_uncoded.png",
        "rate_quality_vs_uncoded.svg",
        "rate_quality_vs_original.png",
        "rate_quality_vs_original.svg",
        "rate_quality_face_vs_uncoded.png",
        "rate_quality_face_vs_original.svg",
        "rate_quality_face_ssim_vs_original.png",
    ] {
        assert!(dir.join(f).exists(), "{f}");
    }
    let csv = std::fs::read_to_string(dir.join("rate_quality.csv")).unwrap();
    assert_eq!(csv.lines().count(), rows.len() + 1);
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    for k in ["face_psnr_vs_original_db", "face_ssim_vs_original"] {
        assert!(header.contains(&k), "{header:?}");
    }
    assert!(csv.lines().all(|l| l.split(',').count() == header.len()));
}

#[test]
fn version_names_the_file_formats_and_whether_ffmpeg_is_there() {
    let out = run(&["version"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.starts_with(&format!("mouthpiece {}", env!("CARGO_PKG_VERSION"))));
    assert!(text.contains(&format!(
        "face streams: version {}",
        mouthpiece::codec::stream::VERSION
    )));
    let ffmpeg = if mouthpiece::media::ffmpeg_available() {
        "ffmpeg: found"
    } else {
        "ffmpeg: not found"
    };
    assert!(text.contains(ffmpeg), "{text}");
}

#[test]
fn output_into_a_closed_pipe_ends_quietly_not_in_a_panic() {
    // `mouthpiece version | head -0`: the reader is gone before anything is written.
    use std::os::fd::FromRawFd;
    let mut fds = [0i32; 2];
    assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0);
    unsafe { libc::close(fds[0]) };
    let write_end = unsafe { std::fs::File::from_raw_fd(fds[1]) };
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_mouthpiece"))
        .arg("version")
        .stdout(std::process::Stdio::from(write_end))
        .stderr(std::process::Stdio::piped())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{:?}: {err}", out.status);
    assert!(!err.contains("panicked"), "{err}");
}
