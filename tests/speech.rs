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
            pixels: Some(1000),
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

/// Runs `stream MODEL ARGS…` with `input` on standard input; its output.
fn run_stream(args: &[&str], input: &str) -> Output {
    use std::io::Write;
    use std::process::Stdio;
    let mut child = Command::new(EXE)
        .arg("stream")
        .arg(model())
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    // A bad line ends the command early: a broken pipe on the rest is expected.
    let _ = stdin.write_all(input.as_bytes());
    drop(stdin);
    child.wait_with_output().unwrap()
}

#[test]
fn stream_writes_frames_while_the_phones_are_still_coming() {
    use std::io::{BufRead, BufReader, Write};
    use std::process::Stdio;
    use std::sync::mpsc;
    use std::time::Duration;
    let mut child = Command::new(EXE)
        .args(["stream", model(), "--format", "json", "--lookahead", "1"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let stdout = child.stdout.take().unwrap();
    let (tx, rx) = mpsc::channel::<String>();
    let reader = std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            if tx.send(line.unwrap()).is_err() {
                break;
            }
        }
    });
    // 0.2 s of silence and 0.12 s of /hh/: frames 0–7 (0 to 280 ms) are covered; with one
    // frame of look-ahead frames 0–6 are ready (frame 7 waits for input past 0.32 s).
    writeln!(stdin, r#"{{"phone": "sil", "duration": 0.2}}"#).unwrap();
    writeln!(stdin, r#"{{"phone": "HH", "start": 0.2, "end": 0.32}}"#).unwrap();
    stdin.flush().unwrap();
    let mut early = Vec::new();
    for _ in 0..7 {
        match rx.recv_timeout(Duration::from_secs(60)) {
            Ok(l) => early.push(l),
            Err(_) => break,
        }
    }
    // Exactly the ready frames came out with the input still open.
    assert_eq!(early.len(), 7, "{early:?}");
    assert!(
        rx.recv_timeout(Duration::from_millis(500)).is_err(),
        "a frame came out before its look-ahead was covered"
    );
    writeln!(stdin, r#"{{"phone": "AH0", "duration": 0.1}}"#).unwrap();
    writeln!(stdin, r#"{{"phone": "L", "duration": 0.08}}"#).unwrap();
    // A gap before `start` is a pause: silence from 0.5 to 0.6 s.
    writeln!(stdin, r#"{{"phone": "OW1", "start": 0.6, "end": 0.8}}"#).unwrap();
    drop(stdin);
    let status = child.wait().unwrap();
    reader.join().unwrap();
    let rest: Vec<String> = rx.try_iter().collect();
    assert!(status.success());
    let frames: Vec<serde_json::Value> = early
        .iter()
        .chain(&rest)
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    // Every frame before the end (0.8 s): 20 frames, in order, each with c of every mode.
    assert_eq!(frames.len(), 20);
    let n_modes = trained().1["combined_modes"].as_u64().unwrap() as usize;
    for (k, f) in frames.iter().enumerate() {
        assert_eq!(f["frame"], k);
        assert!((f["time_s"].as_f64().unwrap() - k as f64 / 25.0).abs() < 1e-9);
        let c = f["c"].as_array().unwrap();
        assert_eq!(c.len(), n_modes);
        assert!(c.iter().all(|v| v.as_f64().is_some_and(f64::is_finite)));
    }
}

#[test]
fn stream_writes_a_y4m_of_the_models_frames() {
    let input = [
        r#"{"phone": "sil", "duration": 0.1}"#,
        r#"{"phone": "M", "duration": 0.08}"#,
        r#"{"phone": "AA1", "duration": 0.16}"#,
        "",
        r#"{"phone": "sil", "duration": 0.1}"#,
    ]
    .join("\n");
    let o = run_stream(&[], &input);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = mouthpiece::media::parse_y4m(&o.stdout, "stream output").unwrap();
    assert_eq!(v.frames.len(), 11);
    let m = AppearanceModel::load(trained().0.as_path()).unwrap();
    assert_eq!(v.frames[0].dimensions(), (m.width(), m.height()));
}

#[test]
fn stream_of_a_first_phone_before_zero_says_so() {
    let o = run_stream(
        &["--format", "json"],
        r#"{"phone": "AA", "start": -5, "end": 0.1}"#,
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("line 1: phone AA starts at -5 s, before 0 s"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn stream_of_no_phones_says_so() {
    let o = run_stream(&[], "\n\n");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
    assert!(stderr(&o).contains("held no phones"), "{}", stderr(&o));
}

#[test]
fn stream_names_the_line_of_bad_input() {
    let ok = r#"{"phone": "sil", "duration": 0.2}"#;
    let runaway = "x".repeat(70_000);
    for (bad, expect) in [
        (runaway.as_str(), "longer than 65536 bytes"),
        (r#"{"phone": "QQ", "duration": 0.1}"#, "unknown phone"),
        (
            r#"{"phone": "AA", "duration": -0.1}"#,
            "expected a positive duration",
        ),
        (
            r#"{"phone": "AA", "start": 0.1, "end": 0.3}"#,
            "phone AA starts at 0.1 s, before the previous one ends at 0.2 s",
        ),
        (
            r#"{"phone": "AA", "start": 0.3, "end": 0.2}"#,
            "phone AA lasts -0.1 s",
        ),
        (
            r#"{"phone": "AA"}"#,
            "give the phone's \"duration\" or its \"end\"",
        ),
        (
            r#"{"phone": "AA", "durration": 0.1}"#,
            "unknown key \"durration\"",
        ),
        (
            r#"{"phone": "AA", "duration": 1e9}"#,
            "lasts 1000000000 s (expected at most 30 s for a speech sound",
        ),
        (r#"{"phone": "AA", "duration": 1e308}"#, "lasts 1.000e308 s"),
        // A pause before `start` is bounded like a phone (times in milliseconds gave 80 s
        // phones and pauses of minutes, without a word).
        (
            r#"{"phone": "AA1", "start": 310, "end": 390}"#,
            "phone AA1 lasts 80 s (expected at most 30 s for a speech sound",
        ),
        (
            r#"{"phone": "B", "start": 100000, "end": 100000.1}"#,
            "phone B starts at 100000 s, after a pause of 99999.8 s (expected at most 600 s",
        ),
        (
            r#"{"phone": "AA", "duration": "0.1"}"#,
            "expected a finite number of seconds",
        ),
        ("[1, 2]", "expected a JSON object"),
        ("phone AA 0.1", "not a JSON object"),
    ] {
        let o = run_stream(&["--format", "json"], &format!("{ok}\n{bad}\n{ok}\n"));
        assert_eq!(o.status.code(), Some(1), "{bad}");
        let e = stderr(&o);
        assert!(e.contains("standard input, line 2"), "{bad}: {e}");
        assert!(e.contains(expect), "{bad}: {e}");
        assert!(!e.contains("panicked"), "{e}");
    }
}

#[test]
fn eval_stream_measures_each_look_ahead_against_offline_and_plots_it() {
    let (q, l) = (tmp("stream-quality.svg"), tmp("stream-latency.png"));
    let o = run(&[
        "eval",
        "stream",
        model(),
        "builtin:8",
        "--lookahead",
        "0,1,3",
        "--plot",
        q.to_str().unwrap(),
        "--latency-plot",
        l.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = v["rows"].as_array().unwrap();
    let looks: Vec<&serde_json::Value> = rows.iter().map(|r| &r["lookahead_frames"]).collect();
    assert_eq!(
        looks,
        [&serde_json::Value::Null, &0.into(), &1.into(), &3.into()]
    );
    for r in &rows[1..] {
        for k in [
            "mouth_lmd_px",
            "rmse_from_offline_c",
            "latency_mean_ms",
            "real_time_factor",
        ] {
            assert!(r[k].as_f64().is_some_and(f64::is_finite), "{k} in {r}");
        }
        // A frame cannot come out before the input reaches its look-ahead past it.
        assert!(r["latency_mean_ms"].as_f64().unwrap() >= r["lookahead_ms"].as_f64().unwrap());
    }
    // One frame (40 ms) of look-ahead keeps the mouth within 5% of offline MLPG.
    let pct = rows[2]["mouth_vs_offline_pct"].as_f64().unwrap();
    assert!(
        pct < 5.0,
        "one frame of look-ahead: {pct}% worse than offline"
    );
    assert!(std::fs::read_to_string(&q).unwrap().contains("<svg"));
    assert!(image::open(&l).is_ok());
}

#[test]
fn train_on_one_sentence_warns_and_still_makes_a_model_that_speaks() {
    let path = tmp("one-sentence.mpm");
    let p = path.to_str().unwrap();
    let o = run(&[
        "train",
        "builtin:2",
        "-o",
        p,
        "--max-images",
        "200",
        "--pixels",
        "2000",
        "--no-adapt-voice",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let warnings = v["speech"]["warnings"].as_array().unwrap();
    assert!(!warnings.is_empty(), "{v}");
    assert!(
        stderr(&o).contains("warning: phone models: state"),
        "{}",
        stderr(&o)
    );
    let out = tmp("one-sentence.y4m");
    let o = run(&["say", p, "Bring the map", "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(y4m_frames(&out) > 10);
}

#[cfg(unix)]
#[test]
fn a_run_stopped_by_a_signal_leaves_no_temporary_file_behind() {
    use std::os::unix::process::ExitStatusExt;
    let dir = tmp("interrupted");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let text = "Bob may pay me a map, and the man by the bay may buy the boat. ".repeat(40);
    // A video file, and a folder of PNGs that several threads fill.
    for (signal, name) in [("TERM", "long.y4m"), ("INT", "frames")] {
        let out = dir.join(name);
        let mut child = Command::new(EXE)
            .args(["say", model(), &text, "-o", out.to_str().unwrap()])
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        // Stopped once it is writing: its temporary (`.NAME.partPID`) is there.
        let started = std::time::Instant::now();
        let writing = || {
            std::fs::read_dir(&dir)
                .unwrap()
                .flatten()
                .any(|e| e.file_name().to_string_lossy().contains(".part"))
        };
        while !writing() && started.elapsed().as_secs() < 120 {
            if child.try_wait().unwrap().is_some() {
                panic!("say ended before it could be stopped");
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        assert!(writing(), "say never started writing");
        let number = if signal == "TERM" {
            libc::SIGTERM
        } else {
            libc::SIGINT
        };
        // SAFETY: a signal to our own child, which has not been waited for yet.
        assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, number) }, 0);
        let status = child.wait().unwrap();
        let expected = number;
        assert_eq!(status.signal(), Some(expected), "{status:?}");
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .collect();
        assert!(left.is_empty(), "after SIG{signal}: {left:?}");
    }
}
