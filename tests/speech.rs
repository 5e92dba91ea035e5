//! Speech end to end through the command line: `train` builds the phone models, `say` and
//! `animate` write videos of the right length in sync with their sound, `eval synthesis`
//! reports every generator, and bad input gives clear errors.

use mouthpiece::animate::{Generator, TalkingHead};
use mouthpiece::media::{read_video, read_wav};
use mouthpiece::model::{AppearanceModel, TrainOptions};
use mouthpiece::phonetics::{htk, read_labels, LabelOptions, PhoneMapping};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

const EXE: &str = env!("CARGO_BIN_EXE_mouthpiece");

fn tmp(name: &str) -> PathBuf {
    let d = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("mouthpiece-speech");
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn run(args: &[&str]) -> Output {
    Command::new(EXE).args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A small model trained once by the `train` command on `builtin:8`, and its JSON report.
fn trained() -> &'static (PathBuf, serde_json::Value) {
    static M: OnceLock<(PathBuf, serde_json::Value)> = OnceLock::new();
    M.get_or_init(|| {
        let path = tmp("small.mpm");
        let p = path.to_str().unwrap();
        let o = run(&[
            "train",
            "builtin:8",
            "-o",
            p,
            "--max-images",
            "300",
            "--pixels",
            "3000",
            "--json",
        ]);
        assert!(o.status.success(), "train failed: {}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        (path, v)
    })
}

fn model() -> &'static str {
    trained().0.to_str().unwrap()
}

fn y4m_frames(p: &Path) -> usize {
    read_video(p, 25.0).unwrap().frames.len()
}

#[test]
fn train_reports_the_phone_and_duration_models_it_saved() {
    let v = &trained().1;
    let speech = &v["speech"];
    // builtin:8 holds out sentences 0 and 5: six train sentences, all aligned.
    assert_eq!(speech["sentences"], 6, "{v}");
    assert!(speech["frames"].as_u64().unwrap() > 100, "{v}");
    assert!(
        speech["phone_models"]["clusters"].as_u64().unwrap() > 0,
        "{v}"
    );
    assert_eq!(speech["duration_sentences"], 6, "{v}");
    // The closure geometry comes from the appearance model; the targets from the landmarks.
    assert_eq!(speech["phone_models"]["closure_geometry"], true, "{v}");
    assert!(
        speech["phone_models"]["closure_tokens"]
            .as_object()
            .is_some_and(|t| !t.is_empty()),
        "{v}"
    );
    let head = TalkingHead::load(Path::new(model())).unwrap();
    assert_eq!(head.phones.n_modes(), head.model.n_modes());
    assert_eq!(head.durations.n_trained, 6);
}

#[test]
fn say_writes_one_frame_per_frame_of_speech_with_its_sound() {
    let out = tmp("say.y4m");
    let lab = tmp("say.lab");
    let o = run(&[
        "say",
        model(),
        "Bob may pay me a map.",
        "-o",
        out.to_str().unwrap(),
        "--labels",
        lab.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let a = read_labels(&lab, &LabelOptions::default()).unwrap();
    let expected = a.n_frames(25.0);
    assert_eq!(v["frames"], expected as u64);
    assert_eq!(y4m_frames(&out), expected);
    let wav = read_wav(&out.with_extension("wav")).unwrap();
    assert!(
        (wav.duration_s() - expected as f64 / 25.0).abs() <= 1.0 / 25.0,
        "audio {} s for {expected} frames",
        wav.duration_s()
    );
}

#[test]
fn say_is_deterministic_and_the_generators_differ() {
    let head = TalkingHead::load(Path::new(model())).unwrap();
    let fe = mouthpiece::phonetics::Frontend::builtin();
    let (a, utt) = head.alignment_for_text(&fe, "map the bomb", 1.0).unwrap();
    assert!(!utt.words.is_empty());
    let n = a.n_frames(head.fps());
    let m1 = head.frames_for_alignment(&a, n, Generator::Mlpg).unwrap();
    let m2 = head.frames_for_alignment(&a, n, Generator::Mlpg).unwrap();
    let st = head.frames_for_alignment(&a, n, Generator::Steps).unwrap();
    assert_eq!(m1.len(), n);
    assert_eq!(m1, m2);
    assert_ne!(m1, st);
    assert!(m1.iter().all(|f| f.pose == head.model.mean_pose()));
    assert!(head.alignment_for_text(&fe, "hello", 0.0).is_err());
}

#[test]
fn animate_with_the_real_recording_keeps_sound_and_video_within_one_frame() {
    let out = tmp("bobby.y4m");
    let wav = data("real-speech/bobby.wav");
    let o = run(&[
        "animate",
        model(),
        "--align",
        data("real-speech/bobby_phones.TextGrid").to_str().unwrap(),
        "--audio",
        wav.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let audio_s = read_wav(&wav).unwrap().duration_s();
    let frames = y4m_frames(&out);
    assert!(
        (frames as f64 / 25.0 - audio_s).abs() <= 1.0 / 25.0,
        "{frames} frames for {audio_s} s of audio"
    );
    // The sound track beside the .y4m is the recording.
    let copied = read_wav(&out.with_extension("wav")).unwrap();
    assert!((copied.duration_s() - audio_s).abs() < 1e-3);
}

#[test]
fn animate_an_htk_lab_gives_the_alignments_frame_count() {
    let opts = LabelOptions {
        tier: None,
        mapping: Some(PhoneMapping::arpabet_extra()),
    };
    let a = read_labels(&data("real-speech/bobby_phones.TextGrid"), &opts).unwrap();
    let lab = tmp("bobby.lab");
    std::fs::write(&lab, htk::to_lab_string(&a)).unwrap();
    let out = tmp("bobby-lab.y4m");
    let o = run(&[
        "animate",
        model(),
        "--align",
        lab.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(y4m_frames(&out), a.n_frames(25.0));
    assert!(!out.with_extension("wav").exists());
}

#[test]
fn an_unknown_phone_is_an_error_naming_the_file_line_and_label() {
    let lab = data("htk/unknown-label.lab");
    let out = tmp("unknown.y4m");
    let o = run(&[
        "animate",
        model(),
        "--align",
        lab.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("unknown-label.lab"), "{e}");
    assert!(e.contains(":3"), "{e}");
    assert!(e.contains("xoy"), "{e}");
    assert!(!out.exists());
}

#[test]
fn an_alignment_past_the_end_of_the_audio_is_an_error() {
    let lab = tmp("long.lab");
    // 3 s of phones against the 1.19 s recording.
    std::fs::write(
        &lab,
        "0 10000000 sil\n10000000 20000000 b\n20000000 30000000 aa\n",
    )
    .unwrap();
    let out = tmp("long.y4m");
    let o = run(&[
        "animate",
        model(),
        "--align",
        lab.to_str().unwrap(),
        "--audio",
        data("real-speech/bobby.wav").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("long.lab") && e.contains("past the end of the audio"),
        "{e}"
    );
    assert!(!out.exists());
}

#[test]
fn a_model_without_phone_models_is_refused_clearly() {
    let corpus = mouthpiece::corpus::open("builtin:2", mouthpiece::corpus::DEFAULT_SEED).unwrap();
    let m = AppearanceModel::train(
        corpus.as_ref(),
        &TrainOptions {
            max_images: Some(40),
            pixels: 1000,
            ..Default::default()
        },
    )
    .unwrap();
    let path = tmp("appearance-only.mpm");
    m.save(&path).unwrap();
    let err = TalkingHead::load(&path).unwrap_err().to_string();
    assert!(err.contains("no phone models"), "{err}");
    let o = run(&[
        "say",
        path.to_str().unwrap(),
        "hello",
        "-o",
        tmp("nothing.y4m").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("retrain with a corpus that has alignments"),
        "{e}"
    );
}

#[test]
fn eval_synthesis_reports_a_row_per_generator() {
    let o = run(&["eval", "synthesis", model(), "builtin:8", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["test_sentences"], 2, "{v}");
    let rows = v["rows"].as_array().unwrap();
    let names: Vec<&str> = rows
        .iter()
        .map(|r| r["generator"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["mlpg", "steps", "spline"]);
    for r in rows {
        for k in ["rmse_c", "mouth_lmd_px", "aperture_corr", "psnr_db"] {
            assert!(r[k].as_f64().is_some_and(f64::is_finite), "{k} in {r}");
        }
    }
    assert!(v["truth_bilabial_max_aperture_px"].is_number() || v["bilabial_segments"] == 0);
    // The model trained by `train` knows its face's closure geometry: even from six train
    // sentences every held-out /p b m/ is generated shut, which neither baseline manages.
    assert!(v["bilabial_segments"].as_u64().unwrap() > 0, "{v}");
    let bilabial = |i: usize| rows[i]["bilabial_max_aperture_px"].as_f64().unwrap();
    assert!(
        bilabial(0) <= 1.0,
        "mlpg leaves a bilabial {} px open",
        bilabial(0)
    );
    assert!(
        bilabial(0) < bilabial(1) && bilabial(0) < bilabial(2),
        "{v}"
    );
    assert_eq!(v["n_modes"], trained().1["combined_modes"], "{v}");
}

#[test]
fn animate_to_mp4_muxes_the_recording_in_sync_when_ffmpeg_is_installed() {
    if !mouthpiece::media::ffmpeg_available() {
        // In CI (`.ci/run` installs ffmpeg) a missing tool is a failure, never a pass.
        assert!(
            std::env::var_os("CI").is_none(),
            "CI is set but ffmpeg is not installed: this test must run there"
        );
        eprintln!("SKIP: ffmpeg not installed; the .y4m + .wav fallback is what media tests cover");
        return;
    }
    let out = tmp("bobby.mp4");
    let wav = data("real-speech/bobby.wav");
    let o = run(&[
        "animate",
        model(),
        "--align",
        data("real-speech/bobby_phones.TextGrid").to_str().unwrap(),
        "--audio",
        wav.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let audio_s = read_wav(&wav).unwrap().duration_s();
    let video_s = read_video(&out, 25.0).unwrap().frames.len() as f64 / 25.0;
    let track = mouthpiece::media::read_audio_track(&out, 16_000)
        .unwrap()
        .expect("the .mp4 has a sound track");
    assert!(
        (video_s - audio_s).abs() <= 1.0 / 25.0,
        "{video_s} s vs {audio_s} s"
    );
    assert!(
        (track.duration_s() - audio_s).abs() <= 1.0 / 25.0,
        "track {} s vs {audio_s} s",
        track.duration_s()
    );
}

#[test]
fn speech_only_retrains_the_phone_models_and_keeps_the_appearance_model() {
    let path = tmp("speech-only.mpm");
    std::fs::copy(model(), &path).unwrap();
    let o = run(&[
        "train",
        "builtin:8",
        "-o",
        path.to_str().unwrap(),
        "--speech-only",
        "--closure-gain",
        "100",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["speech"]["phone_models"]["closure_precision_gain"], 100.0);
    let before = TalkingHead::load(Path::new(model())).unwrap();
    let after = TalkingHead::load(&path).unwrap();
    assert_eq!(before.model.fingerprint(), after.model.fingerprint());
    assert_ne!(before.phones, after.phones);
}

#[test]
fn animate_warns_when_the_recording_runs_long_past_its_alignment() {
    let out = tmp("mismatch.y4m");
    let o = run(&[
        "animate",
        model(),
        "--align",
        data("real-speech/bobby_phones.TextGrid").to_str().unwrap(),
        "--audio",
        data("real-speech/mary.wav").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("warning") && e.contains("mary.wav"), "{e}");
    // Its own recording: no warning.
    let o = run(&[
        "animate",
        model(),
        "--align",
        data("real-speech/bobby_phones.TextGrid").to_str().unwrap(),
        "--audio",
        data("real-speech/bobby.wav").to_str().unwrap(),
        "-o",
        tmp("matched.y4m").to_str().unwrap(),
    ]);
    assert!(
        o.status.success() && !stderr(&o).contains("warning"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_one_millisecond_alignment_makes_no_empty_video() {
    let lab = tmp("tiny.lab");
    std::fs::write(&lab, "0 10000 aa\n").unwrap();
    let out = tmp("tiny.y4m");
    let _ = std::fs::remove_file(&out);
    let o = run(&[
        "animate",
        model(),
        "--align",
        lab.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let err = stderr(&o);
    assert!(!o.status.success(), "a 1 ms alignment animated: {err}");
    assert!(
        err.contains("tiny.lab") && err.contains("no frame"),
        "{err}"
    );
    assert!(!out.exists());
}
