//! Corpus tools through the command line: `corpus merge` joins folders with unique ids and
//! one frame rate, `corpus info` counts what a corpus holds, `track --append` adds a sentence
//! to an existing corpus and `track --force` replaces one without leaving its files behind.

use mouthpiece::corpus::{CorpusSource, DiskCorpus};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

const EXE: &str = env!("CARGO_BIN_EXE_mouthpiece");

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("mouthpiece-corpus-cli");
    std::fs::create_dir_all(&d).unwrap();
    let p = d.join(name);
    let _ = std::fs::remove_dir_all(&p);
    p
}

fn run(args: &[&str]) -> Output {
    Command::new(EXE).args(args).output().unwrap()
}

fn ok(args: &[&str]) -> String {
    let o = run(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Two-sentence built-in corpora on disk: seed 1 at 25 fps, seed 2 at 25 fps, seed 3 at 30.
fn corpora() -> &'static (PathBuf, PathBuf, PathBuf) {
    static C: OnceLock<(PathBuf, PathBuf, PathBuf)> = OnceLock::new();
    C.get_or_init(|| {
        let synth = |name: &str, seed: &str, fps: &str| {
            let p = tmp(name);
            ok(&[
                "corpus",
                "synth",
                "-o",
                s(&p),
                "--sentences",
                "2",
                "--seed",
                seed,
                "--fps",
                fps,
            ]);
            p
        };
        (
            synth("a", "1", "25"),
            synth("b", "2", "25"),
            synth("c30", "3", "30"),
        )
    })
}

/// A small model of the built-in talker.
fn model() -> &'static PathBuf {
    static M: OnceLock<PathBuf> = OnceLock::new();
    M.get_or_init(|| {
        let p = tmp("small.mpce");
        ok(&[
            "train",
            "builtin:4",
            "-o",
            s(&p),
            "--max-images",
            "200",
            "--no-adapt-voice",
        ]);
        p
    })
}

#[test]
fn merge_joins_every_sentence_renames_taken_ids_and_info_counts_them() {
    let (a, b, _) = corpora();
    let out = tmp("ab");
    // The same corpus twice is refused: every sentence would be copied twice.
    let o = run(&["corpus", "merge", s(a), s(b), s(a), "-o", s(&out)]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("given twice"));
    assert!(!out.exists());
    let o = run(&["corpus", "merge", s(a), s(b), "-o", s(&out), "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["sentences"], 4, "{v}");
    // b's ids are a's too (both built-in corpora): renamed `b-…`.
    assert_eq!(v["renamed"].as_array().unwrap().len(), 2, "{v}");
    assert_eq!(v["renamed"][0][2], "b-s0000", "{v}");
    let merged = DiskCorpus::open(&out).unwrap();
    let ca = DiskCorpus::open(a).unwrap();
    let ids: Vec<&str> = merged.sentences().iter().map(|x| x.id.as_str()).collect();
    let unique: std::collections::HashSet<_> = ids.iter().collect();
    assert_eq!(unique.len(), 4, "{ids:?}");
    // The first sentence is a's first, frame for frame and with its alignment.
    let (m0, a0) = (merged.load(0).unwrap(), ca.load(0).unwrap());
    assert_eq!(m0.frames, a0.frames);
    assert_eq!(m0.shapes, a0.shapes);
    assert_eq!(m0.alignment, a0.alignment);
    assert_eq!(m0.info.split, a0.info.split);
    assert!(m0.audio.is_some());

    let v: serde_json::Value =
        serde_json::from_str(&ok(&["corpus", "info", s(&out), "--json"])).unwrap();
    let frames: usize = merged.sentences().iter().map(|x| x.n_frames).sum();
    assert_eq!(v["frames"], frames, "{v}");
    assert_eq!(v["aligned_sentences"], 4, "{v}");
    assert_eq!(v["audio_sentences"], 4, "{v}");
    let segments: usize = (0..4)
        .map(|i| merged.load_alignment(i).unwrap().unwrap().segments.len())
        .sum();
    let by_class: u64 = v["phones_per_class"]
        .as_object()
        .unwrap()
        .values()
        .map(|x| x.as_u64().unwrap())
        .sum();
    assert_eq!(by_class as usize, segments, "{v}");
    assert!((v["minutes"].as_f64().unwrap() - frames as f64 / 25.0 / 60.0).abs() < 1e-9);
    let text = ok(&["corpus", "info", s(&out)]);
    assert!(text.contains("4 sentences"), "{text}");
}

#[test]
fn merge_refuses_corpora_of_other_frame_rates_and_writes_nothing() {
    let (a, _, c30) = corpora();
    let out = tmp("a-c30");
    let o = run(&["corpus", "merge", s(a), s(c30), "-o", s(&out)]);
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("30 fps") && e.contains("25 fps"), "{e}");
    assert!(!out.exists());
    // No leftover staging folder beside it.
    let parent = out.parent().unwrap();
    assert!(!std::fs::read_dir(parent)
        .unwrap()
        .flatten()
        .any(|e| e.file_name().to_string_lossy().starts_with(".a-c30.part")));
}

#[test]
fn track_appends_a_sentence_to_a_corpus_and_refuses_a_taken_id_before_tracking() {
    let (a, _, c30) = corpora();
    let corpus = tmp("grow");
    ok(&["corpus", "merge", s(a), "-o", s(&corpus)]);
    let footage = a.join("frames").join("s0001");
    let v: serde_json::Value = serde_json::from_str(&ok(&[
        "track",
        s(model()),
        s(&footage),
        "-o",
        s(&corpus),
        "--append",
        "--id",
        "take2",
        "--split",
        "test",
        "--json",
    ]))
    .unwrap();
    assert!(v["frames"].as_u64().unwrap() > 50, "{v}");
    let c = DiskCorpus::open(&corpus).unwrap();
    assert_eq!(c.sentences().len(), 3);
    let last = &c.sentences()[2];
    assert_eq!(last.id, "take2");
    assert_eq!(last.split, mouthpiece::corpus::Split::Test);
    // The same id again: refused at once, naming it.
    let o = run(&[
        "track",
        s(model()),
        s(&footage),
        "-o",
        s(&corpus),
        "--append",
        "--id",
        "take2",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("\"take2\" is already in the corpus"));
    // Frames of another rate: refused, the corpus unchanged.
    let o = run(&[
        "track",
        s(model()),
        s(&c30.join("frames").join("s0000")),
        "-o",
        s(&corpus),
        "--append",
        "--id",
        "fast",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("one frame size and rate"));
    assert_eq!(DiskCorpus::open(&corpus).unwrap().sentences().len(), 3);
    assert!(!corpus.join("frames").join("fast").exists());
    // --append to a folder without a corpus says how to start one.
    let empty = tmp("no-corpus");
    std::fs::create_dir_all(&empty).unwrap();
    let o = run(&[
        "track",
        s(model()),
        s(&footage),
        "-o",
        s(&empty),
        "--append",
        "--id",
        "x",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("leave out --append"));
}

#[test]
fn concurrent_track_appends_into_one_corpus_lose_no_sentence() {
    let (a, _, _) = corpora();
    let corpus = tmp("grow-concurrent");
    ok(&["corpus", "merge", s(a), "-o", s(&corpus)]);
    // A short clip: the first 8 frames of a sentence.
    let clip = tmp("short-clip");
    let _ = std::fs::remove_dir_all(&clip);
    std::fs::create_dir_all(&clip).unwrap();
    let mut frames: Vec<_> = std::fs::read_dir(a.join("frames").join("s0001"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    frames.sort();
    for f in &frames[..8] {
        std::fs::copy(f, clip.join(f.file_name().unwrap())).unwrap();
    }
    // Before the manifest lock, each run read corpus.json, added its sentence and wrote it
    // back, so runs finishing together lost each other's sentences.
    let ids = ["p1", "p2", "p3", "p4"];
    let children: Vec<_> = ids
        .iter()
        .map(|id| {
            std::process::Command::new(env!("CARGO_BIN_EXE_mouthpiece"))
                .args([
                    "track",
                    s(model()),
                    s(&clip),
                    "-o",
                    s(&corpus),
                    "--append",
                    "--id",
                    id,
                ])
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    for c in children {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let c = DiskCorpus::open(&corpus).unwrap();
    let listed: Vec<&str> = c.sentences().iter().map(|x| x.id.as_str()).collect();
    for id in ids {
        assert!(listed.contains(&id), "{id} lost: {listed:?}");
    }
    assert_eq!(listed.len(), 2 + ids.len());
    assert!(!corpus.join(".corpus.json.lock").exists());
}

#[test]
fn track_force_replaces_a_corpus_without_leaving_its_old_sentences_files() {
    let (a, _, _) = corpora();
    let corpus = tmp("replace");
    ok(&["corpus", "merge", s(a), "-o", s(&corpus)]);
    assert!(corpus.join("frames").join("s0000").exists());
    let footage = a.join("frames").join("s0001");
    ok(&[
        "track",
        s(model()),
        s(&footage),
        "-o",
        s(&corpus),
        "--force",
        "--id",
        "only",
    ]);
    let c = DiskCorpus::open(&corpus).unwrap();
    assert_eq!(c.sentences().len(), 1);
    for old in ["s0000", "s0001"] {
        assert!(
            !corpus.join("frames").join(old).exists(),
            "{old} left behind"
        );
        assert!(!corpus.join("landmarks").join(old).exists());
        assert!(!corpus.join("labels").join(format!("{old}.lab")).exists());
        assert!(!corpus.join("audio").join(format!("{old}.wav")).exists());
    }
}

/// The corpus `a` written out as one long recording: its frames in one folder, its sounds in
/// one WAV, its texts as one transcript. Returns (frames, wav, transcript, each sentence's
/// first frame in the recording).
fn long_recording() -> &'static (PathBuf, PathBuf, String, Vec<usize>) {
    static L: OnceLock<(PathBuf, PathBuf, String, Vec<usize>)> = OnceLock::new();
    L.get_or_init(|| {
        let (a, _, _) = corpora();
        let c = DiskCorpus::open(a).unwrap();
        let frames = tmp("long-frames");
        std::fs::create_dir_all(&frames).unwrap();
        let mut samples = Vec::new();
        let mut rate = 0;
        let mut texts = Vec::new();
        let mut starts = Vec::new();
        let mut k = 0;
        for i in 0..c.sentences().len() {
            let s = c.load(i).unwrap();
            starts.push(k);
            for f in &s.frames {
                f.save(frames.join(format!("{k:06}.png"))).unwrap();
                k += 1;
            }
            let au = s.audio.unwrap();
            rate = au.sample_rate;
            // The sound padded or cut to the frames' length, so the two stay in step.
            let n = (s.frames.len() as f64 / 25.0 * rate as f64).round() as usize;
            let mut x = au.samples.clone();
            x.resize(n, 0.0);
            samples.extend(x);
            texts.push(format!("{}.", s.info.text.clone().unwrap()));
        }
        let wav = tmp("long.wav");
        mouthpiece::media::write_wav(
            &wav,
            &mouthpiece::media::Audio {
                sample_rate: rate,
                samples,
            },
        )
        .unwrap();
        (frames, wav, texts.join(" "), starts)
    })
}

#[test]
fn corpus_build_cuts_a_long_recording_into_aligned_tracked_sentences() {
    let (a, _, _) = corpora();
    let (frames, wav, text, starts) = long_recording();
    let out = tmp("built");
    let v: serde_json::Value = serde_json::from_str(&ok(&[
        "corpus",
        "build",
        "--model",
        s(model()),
        s(frames),
        "--audio",
        s(wav),
        "--text",
        text,
        "-o",
        s(&out),
        "--fps",
        "25",
        "--test-every",
        "2",
        "--json",
    ]))
    .unwrap();
    println!("{v}");
    let built = DiskCorpus::open(&out).unwrap();
    let truth = DiskCorpus::open(a).unwrap();
    assert_eq!(built.sentences().len(), truth.sentences().len(), "{v}");
    assert_eq!(built.sentences()[1].split, mouthpiece::corpus::Split::Test);
    // Phone boundaries in the recording's time, against the truth's, where the phones agree.
    let (mut err, mut n) = (0.0, 0usize);
    for i in 0..truth.sentences().len() {
        let t0 = starts[i] as f64 / 25.0;
        let b0 = v["sentences"][i]["start_s"].as_f64().unwrap();
        let speech = |al: mouthpiece::Alignment, off: f64| -> Vec<(mouthpiece::Phone, f64)> {
            al.segments
                .iter()
                .filter(|x| !x.phone.is_silence())
                .map(|x| (x.phone, x.start_s + off))
                .collect()
        };
        let t = speech(truth.load_alignment(i).unwrap().unwrap(), t0);
        let b = speech(built.load_alignment(i).unwrap().unwrap(), b0);
        // The sentence holds all of its speech.
        let first = t[0].1;
        assert!(
            b0 <= first + 0.05,
            "sentence {i} starts at {b0}, its speech at {first}"
        );
        if t.iter().map(|x| x.0).eq(b.iter().map(|x| x.0)) {
            for (x, y) in t.iter().zip(&b) {
                err += (x.1 - y.1).abs();
                n += 1;
            }
        }
        // Its text is the transcript's sentence.
        assert_eq!(
            built.sentences()[i]
                .text
                .as_deref()
                .map(|s| s.trim_end_matches('.')),
            truth.sentences()[i].text.as_deref()
        );
    }
    assert!(n > 20, "phones agreed at only {n} boundaries");
    let mean_ms = 1000.0 * err / n as f64;
    // Tracked landmarks against the truth's, frame for frame.
    let (mut lm, mut frames_n) = (0.0, 0usize);
    let truth_shapes: Vec<_> = (0..truth.sentences().len())
        .map(|i| truth.load_shapes(i).unwrap())
        .collect();
    for i in 0..built.sentences().len() {
        let k0 = (v["sentences"][i]["start_s"].as_f64().unwrap() * 25.0).round() as usize;
        let shapes = built.load_shapes(i).unwrap();
        for (j, b) in shapes.iter().enumerate() {
            let k = k0 + j;
            let (ti, tk) = match starts.iter().rposition(|&st| st <= k) {
                Some(ti) => (ti, k - starts[ti]),
                None => continue,
            };
            let t = &truth_shapes[ti][tk];
            lm += b
                .points
                .iter()
                .zip(&t.points)
                .map(|(p, q)| (p - q).norm())
                .sum::<f64>()
                / 68.0;
            frames_n += 1;
        }
    }
    let lm = lm / frames_n as f64;
    println!(
        "corpus build: {} sentences, {n} phone starts with a mean error of {mean_ms:.1} ms, landmarks {lm:.3} px from the truth over {frames_n} frames, {:.2} min of video a minute",
        built.sentences().len(),
        v["minutes_per_minute"].as_f64().unwrap()
    );
    assert!(lm < 1.0, "{lm} px");
    assert!(mean_ms < 60.0, "{mean_ms} ms");
    // And the corpus trains.
    let m = tmp("built.mpce");
    ok(&[
        "train",
        s(&out),
        "-o",
        s(&m),
        "--max-images",
        "100",
        "--no-adapt-voice",
    ]);
}

#[test]
fn corpus_build_refuses_a_video_without_sound_and_an_empty_transcript() {
    let (frames, _, _, _) = long_recording();
    let out = tmp("built-silent");
    let o = run(&[
        "corpus",
        "build",
        "--model",
        s(model()),
        s(frames),
        "--text",
        "Hello.",
        "-o",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("--audio"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!out.exists());
    // A transcript the audio does not bear out, under --min-confidence: nothing written.
    let (_, wav, text, _) = long_recording();
    let o = run(&[
        "corpus",
        "build",
        "--model",
        s(model()),
        s(frames),
        "--audio",
        s(wav),
        "--text",
        text,
        "-o",
        s(&out),
        "--min-confidence",
        "0.999",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("--min-confidence") && e.contains("nothing written"),
        "{e}"
    );
    assert!(!out.exists());
}

#[test]
fn corpus_build_takes_subtitles_each_cue_a_sentence() {
    let (frames, wav, _, starts) = long_recording();
    let (a, _, _) = corpora();
    let truth = DiskCorpus::open(a).unwrap();
    // Cues shown a little off the speech, as subtitles are.
    let mut srt = String::new();
    for i in 0..truth.sentences().len() {
        let t0 = starts[i] as f64 / 25.0 + 0.2;
        let t1 = t0 + truth.sentences()[i].n_frames as f64 / 25.0 - 0.5;
        let ts = |t: f64| {
            let ms = (t * 1000.0).round() as u64;
            format!("00:00:{:02},{:03}", ms / 1000, ms % 1000)
        };
        srt.push_str(&format!(
            "{}\n{} --> {}\n{}\n\n",
            i + 1,
            ts(t0),
            ts(t1),
            truth.sentences()[i].text.clone().unwrap()
        ));
    }
    // As a Windows subtitle editor saves it: UTF-16 with a byte-order mark, CRLF.
    let subs = tmp("long.srt");
    let utf16: Vec<u8> = [0xFF, 0xFE]
        .into_iter()
        .chain(
            srt.replace('\n', "\r\n")
                .encode_utf16()
                .flat_map(u16::to_le_bytes),
        )
        .collect();
    std::fs::write(&subs, utf16).unwrap();
    let out = tmp("built-srt");
    let v: serde_json::Value = serde_json::from_str(&ok(&[
        "corpus",
        "build",
        "--model",
        s(model()),
        s(frames),
        "--audio",
        s(wav),
        "--subtitles",
        s(&subs),
        "-o",
        s(&out),
        "--fps",
        "25",
        "--json",
    ]))
    .unwrap();
    let built = DiskCorpus::open(&out).unwrap();
    assert_eq!(built.sentences().len(), truth.sentences().len(), "{v}");
    for i in 0..truth.sentences().len() {
        // Each sentence starts near its own speech, not at the cue.
        let speech0 = starts[i] as f64 / 25.0
            + truth
                .load_alignment(i)
                .unwrap()
                .unwrap()
                .segments
                .iter()
                .find(|x| !x.phone.is_silence())
                .unwrap()
                .start_s;
        let b0 = v["sentences"][i]["start_s"].as_f64().unwrap();
        assert!(
            b0 <= speech0 + 0.05 && b0 >= speech0 - 0.6,
            "sentence {i}: starts {b0}, speech {speech0}"
        );
        assert_eq!(built.sentences()[i].text, truth.sentences()[i].text);
    }
    // A malformed cue names the file and the line.
    std::fs::write(&subs, "1\n00:00:01,000 -> 00:00:02,000\nHi\n").unwrap();
    let o = run(&[
        "corpus",
        "build",
        "--model",
        s(model()),
        s(frames),
        "--audio",
        s(wav),
        "--subtitles",
        s(&subs),
        "-o",
        s(&tmp("built-bad-srt")),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("long.srt") && e.contains("line 2"), "{e}");
}

#[test]
fn track_force_removes_only_the_files_the_old_corpus_lists() {
    let (a, _, _) = corpora();
    // An old corpus whose frames and landmarks sit beside its corpus.json, and a file of the
    // user's that it does not list.
    let corpus = tmp("flat");
    std::fs::create_dir_all(&corpus).unwrap();
    for (sub, ext) in [("frames", "png"), ("landmarks", "pts")] {
        for e in std::fs::read_dir(a.join(sub).join("s0000"))
            .unwrap()
            .flatten()
        {
            let p = e.path();
            if p.extension().is_some_and(|x| x == ext) {
                std::fs::copy(&p, corpus.join(p.file_name().unwrap())).unwrap();
            }
        }
    }
    std::fs::write(
        corpus.join("corpus.json"),
        r#"{"frame_rate": 25.0, "width": 360, "height": 288,
            "sentences": [{"id": "old", "frames": ".", "landmarks": "."}]}"#,
    )
    .unwrap();
    std::fs::write(corpus.join("notes.txt"), "mine").unwrap();
    DiskCorpus::open(&corpus).unwrap();
    let footage = a.join("frames").join("s0001");
    ok(&[
        "track",
        s(model()),
        s(&footage),
        "-o",
        s(&corpus),
        "--force",
        "--id",
        "new",
    ]);
    assert_eq!(
        std::fs::read_to_string(corpus.join("notes.txt")).unwrap(),
        "mine"
    );
    assert!(
        !corpus.join("000000.png").exists(),
        "the old frames are listed, so removed"
    );
    let c = DiskCorpus::open(&corpus).unwrap();
    assert_eq!(c.sentences().len(), 1);
    assert_eq!(c.sentences()[0].id, "new");
}

#[test]
fn corpus_build_reads_a_video_file_with_its_own_sound_track() {
    if !mouthpiece::media::ffmpeg_available() {
        assert!(std::env::var_os("CI").is_none(), "CI must install ffmpeg");
        eprintln!("SKIP: ffmpeg not installed");
        return;
    }
    let (frames, wav, text, _) = long_recording();
    // The long recording as one MP4 with its sound, as a user's footage comes.
    let video = tmp("long.mp4");
    let imgs = mouthpiece::media::read_frame_folder(frames).unwrap();
    let sound = mouthpiece::media::read_wav(wav).unwrap();
    let w = mouthpiece::media::write_video(&video, &imgs, 25.0, Some(&sound)).unwrap();
    assert_eq!(w.fallback_reason, None);
    let out = tmp("built-mp4");
    let v: serde_json::Value = serde_json::from_str(&ok(&[
        "corpus",
        "build",
        "--model",
        s(model()),
        s(&video),
        "--text",
        text,
        "-o",
        s(&out),
        "--json",
    ]))
    .unwrap();
    let built = DiskCorpus::open(&out).unwrap();
    assert_eq!(built.sentences().len(), 2, "{v}");
    for i in 0..2 {
        let au = built
            .load_audio(i)
            .unwrap()
            .expect("each sentence has its sound");
        let n = built.sentences()[i].n_frames as f64 / 25.0;
        assert!(
            (au.duration_s() - n).abs() < 0.05,
            "{} s of sound for {n} s of frames",
            au.duration_s()
        );
    }
    let flagged = v["flagged"].as_u64().unwrap() as f64 / v["frames"].as_u64().unwrap() as f64;
    println!(
        "corpus build from an MP4: {} frames, {:.1}% flagged",
        v["frames"],
        100.0 * flagged
    );
    assert!(flagged < 0.05, "{v}");
}
