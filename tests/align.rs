//! Hearing end to end: the shipped acoustic model loads, the front end computes Sphinx's own
//! cepstra, forced alignment lands near the hand labels of real recordings, confidence tells
//! a wrong transcript, adaptation to the built-in voice lowers its boundary error, and bad
//! input gives clear errors with no output left behind.

use mouthpiece::eval::alignment::{boundary_errors, summarise, BoundaryError};
use mouthpiece::media::{read_wav, Audio};
use mouthpiece::phonetics::{read_labels, Frontend, LabelOptions, PhoneMapping};
use mouthpiece::speech::{AcousticModel, AlignOptions, Aligner};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

const EXE: &str = env!("CARGO_BIN_EXE_mouthpiece");

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("mouthpiece-align");
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/real-speech")
        .join(name)
}

fn run(args: &[&str]) -> Output {
    Command::new(EXE).args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn aligner() -> &'static Aligner {
    static A: OnceLock<Aligner> = OnceLock::new();
    A.get_or_init(|| Aligner::new(AcousticModel::builtin(), AlignOptions::default()))
}

fn frontend() -> &'static Frontend {
    static F: OnceLock<Frontend> = OnceLock::new();
    F.get_or_init(Frontend::builtin)
}

/// A recording's hand labels, read with its symbol table.
fn hand_labels(textgrid: &str, map: PhoneMapping) -> mouthpiece::phonetics::Alignment {
    read_labels(
        &data(textgrid),
        &LabelOptions {
            tier: None,
            mapping: Some(map),
        },
    )
    .unwrap()
}

/// The three praatio recordings: audio, hand labels, their symbol table, the words.
fn recordings() -> Vec<(&'static str, &'static str, PhoneMapping, &'static str)> {
    vec![
        (
            "bobby.wav",
            "bobby_phones.TextGrid",
            PhoneMapping::arpabet_extra(),
            "Bobby ripped the ledger",
        ),
        (
            "mary.wav",
            "mary.TextGrid",
            PhoneMapping::ipa(),
            "Mary rolled the barrel",
        ),
        (
            "damon_set_test.wav",
            "damon_set_test.TextGrid",
            PhoneMapping::sampa(),
            "Damon fried the omelet",
        ),
    ]
}

#[test]
fn front_end_reproduces_sphinx_cepstra() {
    // Reference: PocketSphinx 5.1.1's own front end on the same 16 kHz file (see the header
    // of the fixture).
    let text = std::fs::read_to_string(data("damon_sphinx_cepstra.txt")).unwrap();
    let want: Vec<Vec<f32>> = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    let audio = read_wav(&data("damon_set_test.wav")).unwrap();
    assert_eq!(audio.sample_rate, 16000);
    let am = AcousticModel::builtin();
    let got = am.front_end().cepstra(&audio.samples);
    assert_eq!(got.len() / 13, want.len(), "frame count");
    let mut worst = 0f32;
    for (t, row) in want.iter().enumerate() {
        for (i, v) in row.iter().enumerate() {
            worst = worst.max((got[t * 13 + i] - v).abs());
        }
    }
    eprintln!(
        "{} frames: largest difference from Sphinx's cepstra {worst:.5}",
        want.len()
    );
    assert!(
        worst < 2e-3,
        "largest difference from Sphinx's cepstra: {worst}"
    );
}

#[test]
fn the_shipped_model_has_triphones_and_ptm_codebooks() {
    let am = AcousticModel::builtin();
    let m = &am.files.mdef;
    assert_eq!(m.ci_names.len(), 42);
    assert!(m.n_phones() > 100_000, "{} phones", m.n_phones());
    assert_eq!(m.n_sen, 5126);
    assert_eq!(am.files.shape.n_codebook, 42);
    assert_eq!(am.files.shape.stream_len, vec![13, 13, 13]);
    // "cat": K AE T — the AE between K and T is a triphone of its own.
    let (k, ae, t) = (
        m.ci_id("K").unwrap(),
        m.ci_id("AE").unwrap(),
        m.ci_id("T").unwrap(),
    );
    let p = m.triphone(ae, k, t, mouthpiece::speech::sphinx::WordPos::Internal);
    assert!(!m.is_ci(p));
}

#[test]
fn real_recordings_align_near_their_hand_labels() {
    let mut all: Vec<BoundaryError> = Vec::new();
    for (wav, tg, map, text) in recordings() {
        let audio = read_wav(&data(wav)).unwrap();
        let r = aligner().align_text(&audio, text, frontend(), wav).unwrap();
        let hand = hand_labels(tg, map);
        let e = boundary_errors(&hand, &r.alignment);
        let s = summarise(&e);
        eprintln!(
            "{wav}: {} boundaries, mean {:.1} ms, median {:.1} ms, within 25 ms {:.0}%, confidence {:.2}",
            s.boundaries,
            s.mean_abs_s * 1e3,
            s.median_abs_s * 1e3,
            s.within_25ms * 100.0,
            r.confidence
        );
        assert!(r.confidence > 0.7, "{wav}: confidence {}", r.confidence);
        assert_eq!(r.alignment.words.len(), 4, "{wav}");
        r.alignment.validate(1e-9).unwrap();
        assert!((r.alignment.end_s() - audio.duration_s()).abs() < 1e-6);
        all.extend(e);
    }
    let s = summarise(&all);
    eprintln!(
        "all: {} boundaries ({} unmatched), mean {:.1} ms, median {:.1} ms, within 20 ms {:.0}%, within 25 ms {:.0}%",
        s.boundaries,
        s.unmatched,
        s.mean_abs_s * 1e3,
        s.median_abs_s * 1e3,
        s.within_20ms * 100.0,
        s.within_25ms * 100.0
    );
    // Measured 12.2 ms mean, 9.8 ms median, 91% (42 of 46) within 25 ms; the bounds leave
    // room for float noise, not for a regression.
    assert_eq!(s.boundaries, 46);
    assert!(s.mean_abs_s < 0.0130, "mean {}", s.mean_abs_s);
    assert!(s.median_abs_s < 0.0105, "median {}", s.median_abs_s);
    assert!(s.within_25ms >= 0.90, "within 25 ms {}", s.within_25ms);
}

#[test]
fn posterior_boundaries_beat_the_best_paths_frames_and_stay_in_order() {
    // The same alignments with boundaries on the best path's frame grid (scale 0), and the
    // refined ones: every refined boundary within the band of frames around its frame-grid
    // one, in order, and the total error lower.
    let frames_only = Aligner::new(
        AcousticModel::builtin(),
        AlignOptions {
            boundary_posterior_scale: 0.0,
            ..AlignOptions::default()
        },
    );
    let (mut grid, mut refined) = (Vec::new(), Vec::new());
    for (wav, tg, map, text) in recordings() {
        let audio = read_wav(&data(wav)).unwrap();
        let a = frames_only
            .align_text(&audio, text, frontend(), wav)
            .unwrap();
        let b = aligner().align_text(&audio, text, frontend(), wav).unwrap();
        assert_eq!(
            a.alignment.segments.len(),
            b.alignment.segments.len(),
            "{wav}"
        );
        for (x, y) in a.alignment.segments.iter().zip(&b.alignment.segments) {
            assert_eq!(x.phone, y.phone, "{wav}");
            assert!((x.start_s - y.start_s).abs() <= 0.155, "{wav}: {x:?} {y:?}");
            assert!(y.end_s > y.start_s, "{wav}: {y:?}");
        }
        // Off the 10 ms grid: some boundary is not a whole number of frames from the first.
        let off_grid = |s: &mouthpiece::phonetics::Segment| {
            let k = (s.start_s - 0.0078) / 0.01;
            (k - k.round()).abs() > 0.01
        };
        assert!(b.alignment.segments[1..].iter().any(off_grid), "{wav}");
        let hand = hand_labels(tg, map);
        grid.extend(boundary_errors(&hand, &a.alignment));
        refined.extend(boundary_errors(&hand, &b.alignment));
    }
    let (g, r) = (summarise(&grid), summarise(&refined));
    eprintln!(
        "frame grid: mean {:.1} ms, within 25 ms {:.0}%; posterior: mean {:.1} ms, within 25 ms {:.0}%",
        g.mean_abs_s * 1e3,
        g.within_25ms * 1e2,
        r.mean_abs_s * 1e3,
        r.within_25ms * 1e2
    );
    // Measured 14.3 ms and 12.2 ms.
    assert!(
        r.mean_abs_s < g.mean_abs_s - 0.001,
        "{} {}",
        r.mean_abs_s,
        g.mean_abs_s
    );
}

#[test]
fn edge_silence_is_required_unless_asked_otherwise() {
    // bobby.wav starts with the voicing before its /b/ and ends on a fading vowel, both
    // labelled silence by hand: required edge silence brackets the words, optional lets the
    // first and last phones reach the file's ends.
    let wav = data("bobby.wav");
    let mut firsts = Vec::new();
    for edge in [None, Some("optional"), Some("required")] {
        let out = tmp(&format!("edge-{}.lab", edge.unwrap_or("default")));
        let mut args = vec![
            "align",
            wav.to_str().unwrap(),
            "--text",
            "Bobby ripped the ledger",
            "-o",
            out.to_str().unwrap(),
        ];
        if let Some(e) = edge {
            args.extend(["--edge-silence", e, "--json"]);
        }
        let o = run(&args);
        assert!(o.status.success(), "{edge:?}: {}", stderr(&o));
        if let Some(e) = edge {
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            assert_eq!(v["edge_silence"], e);
        }
        let al = read_labels(&out, &Default::default()).unwrap();
        let (first, last) = (al.segments[0].phone, al.segments.last().unwrap().phone);
        firsts.push((first.name().to_string(), last.name().to_string()));
    }
    // Too short for "bobby" with 30 ms of silence either side: aligned without, with a note.
    let full = read_wav(&wav).unwrap();
    let cut = tmp("bobby-150ms.wav");
    let n = (0.15 * full.sample_rate as f64) as usize;
    write_wav(
        &cut,
        &Audio {
            sample_rate: full.sample_rate,
            samples: full.samples[..n].to_vec(),
        },
    );
    let o = run(&[
        "align",
        cut.to_str().unwrap(),
        "--text",
        "Bobby",
        "-o",
        tmp("edge-short.lab").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("too short for the words with silence at both ends"),
        "{}",
        stderr(&o)
    );
    let sil = ("sil".to_string(), "sil".to_string());
    assert_eq!(firsts[0], sil, "default");
    assert_eq!(firsts[2], sil, "required");
    assert_eq!(firsts[1], ("b".to_string(), "er".to_string()), "optional");
    let o = run(&[
        "align",
        wav.to_str().unwrap(),
        "--text",
        "Bobby",
        "-o",
        tmp("edge-bad.lab").to_str().unwrap(),
        "--edge-silence",
        "sometimes",
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("expected required or optional"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_wrong_transcript_has_low_confidence() {
    let audio = read_wav(&data("bobby.wav")).unwrap();
    let right = aligner()
        .align_text(&audio, "bobby ripped the ledger", frontend(), "bobby")
        .unwrap();
    let wrong = aligner()
        .align_text(&audio, "mary rolled the barrel", frontend(), "bobby")
        .unwrap();
    assert!(right.confidence > 0.9, "{}", right.confidence);
    assert!(wrong.confidence < 0.1, "{}", wrong.confidence);
}

#[test]
fn stereo_and_other_rates_align_like_the_original() {
    // bobby at 48 kHz mono, and the same at 22.05 kHz as two channels.
    let audio = read_wav(&data("bobby.wav")).unwrap();
    let r1 = aligner()
        .align_text(&audio, "bobby ripped the ledger", frontend(), "bobby")
        .unwrap();
    let low = mouthpiece::speech::audio::resample(&audio, 22_050);
    let path = tmp("bobby-stereo-22k.wav");
    {
        let spec = hound::WavSpec {
            channels: 2,
            sample_rate: 22_050,
            bits_per_sample: 24,
            sample_format: hound::SampleFormat::Int,
        };
        let mut w = hound::WavWriter::create(&path, spec).unwrap();
        for s in &low.samples {
            let v = (s * 8_388_000.0) as i32;
            w.write_sample(v).unwrap();
            w.write_sample(v).unwrap();
        }
        w.finalize().unwrap();
    }
    let again = mouthpiece::speech::audio::read_speech(&path).unwrap();
    let r2 = aligner()
        .align_text(&again, "bobby ripped the ledger", frontend(), "stereo")
        .unwrap();
    let e = summarise(&boundary_errors(&r1.alignment, &r2.alignment));
    assert!(e.mean_abs_s < 0.004, "{e:?}");
}

#[test]
fn align_writes_textgrid_with_words_and_phones_and_json() {
    let out = tmp("bobby.TextGrid");
    let _ = std::fs::remove_file(&out);
    let o = run(&[
        "align",
        data("bobby.wav").to_str().unwrap(),
        "--text",
        "Bobby ripped the ledger.",
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["confidence"].as_f64().unwrap() > 0.7, "{v}");
    let words: Vec<&str> = v["words"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["word"].as_str().unwrap())
        .collect();
    assert_eq!(words, ["bobby", "ripped", "the", "ledger"]);
    let phones = v["phones"].as_array().unwrap();
    assert!(phones.len() >= 14);
    for p in phones {
        assert!(p["end_s"].as_f64() > p["start_s"].as_f64());
        assert!(p["log_likelihood_per_frame"].as_f64().unwrap().is_finite());
    }
    // The TextGrid reads back with both tiers.
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        text.contains("\"words\"") && text.contains("\"phones\""),
        "{text}"
    );
    let back = read_labels(&out, &LabelOptions::default()).unwrap();
    assert_eq!(back.words.len(), 4);
    // Every other format too.
    for ext in ["lab", "mlf", "csv", "json"] {
        let p = tmp(&format!("bobby.{ext}"));
        let o = run(&[
            "align",
            data("bobby.wav").to_str().unwrap(),
            "--text",
            "bobby ripped the ledger",
            "-o",
            p.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{ext}: {}", stderr(&o));
        let a = read_labels(&p, &LabelOptions::default()).unwrap();
        assert!(a.segments.len() >= 14, "{ext}");
    }
}

#[test]
fn align_writes_to_standard_output_in_the_format_asked() {
    use mouthpiece::phonetics::{labels::parse_labels, LabelFormat};
    let wav = data("bobby.wav");
    let align = |extra: &[&str]| {
        let args = [
            &[
                "align",
                wav.to_str().unwrap(),
                "--text",
                "bobby ripped the ledger",
            ],
            extra,
        ]
        .concat();
        run(&args)
    };
    let file = tmp("bobby-for-stdout.TextGrid");
    let o = align(&["-o", file.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let from_file = read_labels(&file, &LabelOptions::default()).unwrap();
    // `-o -`: a TextGrid by default, else `-f`'s format; the same alignment as the file.
    for (f, format) in [
        (None, LabelFormat::TextGrid),
        (Some("csv"), LabelFormat::Csv),
        (Some("json"), LabelFormat::Json),
        (Some("lab"), LabelFormat::Lab),
        (Some("mlf"), LabelFormat::Mlf),
    ] {
        let mut extra = vec!["-o", "-"];
        extra.extend(f.iter().flat_map(|f| ["-f", *f]));
        let o = align(&extra);
        assert!(o.status.success(), "{f:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("-> standard output"), "{}", stderr(&o));
        let back = parse_labels(&o.stdout, format, "stdout", &LabelOptions::default()).unwrap();
        assert_eq!(back.segments.len(), from_file.segments.len(), "{f:?}");
        if format == LabelFormat::Mlf {
            assert!(String::from_utf8_lossy(&o.stdout).contains("\"*/bobby.lab\""));
        }
    }
    // `-f` overrides a file's extension.
    let odd = tmp("bobby-as-csv.txt");
    let o = align(&["-o", odd.to_str().unwrap(), "-f", "csv"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read_to_string(&odd)
        .unwrap()
        .starts_with("start_s,end_s,phone"));
    // --json would share standard output with the alignment; an unknown format is named.
    let o = align(&["-o", "-", "--json"]);
    assert!(
        !o.status.success() && stderr(&o).contains("--json"),
        "{}",
        stderr(&o)
    );
    assert!(o.stdout.is_empty());
    let o = align(&["-o", "-", "-f", "wav"]);
    assert!(
        !o.status.success() && stderr(&o).contains("\"wav\" is not a label format"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn transcript_files_and_user_lexicons_are_read() {
    let t = tmp("damon.txt");
    std::fs::write(&t, "Damon fried the omelet\n").unwrap();
    let lex = tmp("damon.dict");
    // A made-up pronunciation of "damon" the dictionary does not have.
    std::fs::write(&lex, "damon D EY M IH N\n").unwrap();
    let out = tmp("damon.json");
    let o = run(&[
        "align",
        data("damon_set_test.wav").to_str().unwrap(),
        "--transcript",
        t.to_str().unwrap(),
        "--lexicon",
        lex.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let names: Vec<&str> = v["phones"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["phone"].as_str().unwrap())
        .collect();
    assert!(names.windows(3).any(|w| w == ["m", "ih", "n"]), "{names:?}");
}

#[test]
fn a_wrong_transcript_is_refused_with_min_confidence() {
    let out = tmp("refused.lab");
    let _ = std::fs::remove_file(&out);
    let o = run(&[
        "align",
        data("bobby.wav").to_str().unwrap(),
        "--text",
        "mary rolled the barrel",
        "-o",
        out.to_str().unwrap(),
        "--min-confidence",
        "0.5",
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("bobby.wav") && e.contains("confidence"), "{e}");
    assert!(!out.exists());
    // Without the option it warns and names where it fits worst.
    let o = run(&[
        "align",
        data("bobby.wav").to_str().unwrap(),
        "--text",
        "mary rolled the barrel",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    assert!(
        stderr(&o).contains("warning") && stderr(&o).contains(" s)"),
        "{}",
        stderr(&o)
    );
}

fn write_wav(path: &Path, audio: &Audio) {
    mouthpiece::media::write_wav(path, audio).unwrap();
}

#[test]
fn bad_input_gives_clear_errors_and_no_output() {
    let out = tmp("bad.lab");
    let silent = tmp("silent.wav");
    write_wav(
        &silent,
        &Audio {
            sample_rate: 16000,
            samples: vec![0.0; 16000],
        },
    );
    let short = tmp("short.wav");
    write_wav(
        &short,
        &Audio {
            sample_rate: 16000,
            samples: (0..800).map(|i| (i as f32 * 0.3).sin() * 0.3).collect(),
        },
    );
    let one_hz = tmp("one-hz.wav");
    write_wav(
        &one_hz,
        &Audio {
            sample_rate: 1,
            samples: vec![0.1; 50],
        },
    );
    let truncated = tmp("truncated.wav");
    let bytes = std::fs::read(data("bobby.wav")).unwrap();
    std::fs::write(&truncated, &bytes[..3001]).unwrap();
    let cases: Vec<(PathBuf, &str, &str)> = vec![
        (silent.clone(), "hello world", "silent"),
        (short.clone(), "hello there my old friend", "too short"),
        (one_hz.clone(), "hello", "sample rate 1 Hz"),
        (truncated.clone(), "hello", "truncated"),
        (data("bobby.wav"), "   ", "empty"),
        (data("bobby.wav"), "@@ ## !!", "no words"),
        (tmp("missing.wav"), "hello", "missing.wav"),
    ];
    for (audio, text, want) in cases {
        let _ = std::fs::remove_file(&out);
        let o = run(&[
            "align",
            audio.to_str().unwrap(),
            "--text",
            text,
            "-o",
            out.to_str().unwrap(),
        ]);
        let e = stderr(&o);
        assert!(!o.status.success(), "{want}: succeeded");
        assert!(e.contains(want), "{want}: {e}");
        assert!(!e.contains("panicked"), "{e}");
        // The search's error is said once, though its message already holds its cause.
        if want == "too short" {
            assert_eq!(e.matches(want).count(), 1, "{e}");
        }
        if !matches!(want, "empty" | "no words") {
            let name = audio.file_name().unwrap().to_string_lossy().into_owned();
            assert!(
                e.contains(&name),
                "{want}: the error should name the file: {e}"
            );
        }
        assert!(!out.exists(), "{want}: left an output file");
    }
    // An empty transcript file is named.
    let blank = tmp("blank.txt");
    std::fs::write(&blank, "\n  \n").unwrap();
    let o = run(&[
        "align",
        data("bobby.wav").to_str().unwrap(),
        "--transcript",
        blank.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let e = stderr(&o);
    assert!(
        !o.status.success() && e.contains("blank.txt") && e.contains("empty"),
        "{e}"
    );
    assert!(!out.exists());
    // A format the writer does not know is refused before any work.
    let o = run(&[
        "align",
        data("bobby.wav").to_str().unwrap(),
        "--text",
        "bobby",
        "-o",
        tmp("out.xyz").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
}

#[test]
fn damaged_model_files_are_refused_with_their_name() {
    let dir = tmp("damaged-model");
    std::fs::create_dir_all(&dir).unwrap();
    for (name, bytes) in mouthpiece::speech::acoustic::BUILTIN_FILES {
        std::fs::write(dir.join(name), bytes).unwrap();
    }
    assert!(AcousticModel::load(&dir).is_ok());
    for name in [
        "means",
        "mdef",
        "sendump",
        "transition_matrices",
        "variances",
    ] {
        let good = std::fs::read(dir.join(name)).unwrap();
        // Truncated, then one flipped byte in the middle.
        std::fs::write(dir.join(name), &good[..good.len() / 2]).unwrap();
        let e = AcousticModel::load(&dir).unwrap_err().to_string();
        assert!(e.contains(name), "{name}: {e}");
        let mut bad = good.clone();
        let mid = bad.len() / 2;
        bad[mid] ^= 0x40;
        std::fs::write(dir.join(name), &bad).unwrap();
        if let Err(e) = AcousticModel::load(&dir) {
            assert!(e.to_string().contains(name), "{name}: {e}");
        }
        std::fs::write(dir.join(name), &good).unwrap();
    }
}

#[test]
fn adapting_to_the_built_in_voice_lowers_its_boundary_error() {
    let o = run(&["eval", "align", "builtin:16", "--adapt", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let before = v["base"]["mean_abs_s"].as_f64().unwrap();
    let after = v["adapted"]["mean_abs_s"].as_f64().unwrap();
    eprintln!("built-in voice: mean boundary error {before:.4} s → {after:.4} s after adaptation");
    assert!(after < 0.85 * before, "{v}");
}

#[test]
fn a_model_trained_on_a_voiced_corpus_carries_its_adapted_acoustic_model() {
    let model = tmp("voiced.mpce");
    let o = run(&[
        "train",
        "builtin:8",
        "-o",
        model.to_str().unwrap(),
        "--max-images",
        "200",
        "--pixels",
        "2000",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(
        v["voice_adaptation"]["recordings"].as_u64().unwrap() >= 5,
        "{v}"
    );
    // animate aligns the recording itself (dubbing in one command) with that model.
    let video = tmp("dubbed.y4m");
    let o = run(&[
        "animate",
        model.to_str().unwrap(),
        "--audio",
        data("bobby.wav").to_str().unwrap(),
        "--text",
        "bobby ripped the ledger",
        "-o",
        video.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["frames"], 30, "{v}");
    assert!(v["alignment_confidence"].as_f64().unwrap() > 0.5, "{v}");
    // align reads the adapted model from the file.
    let lab = tmp("with-model.lab");
    let o = run(&[
        "align",
        data("bobby.wav").to_str().unwrap(),
        "--model",
        model.to_str().unwrap(),
        "--text",
        "bobby ripped the ledger",
        "-o",
        lab.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// Edit distance between two phone sequences.
fn edit_distance(a: &[mouthpiece::phonetics::Phone], b: &[mouthpiece::phonetics::Phone]) -> usize {
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, pa) in a.iter().enumerate() {
        let mut diag = row[0];
        row[0] = i + 1;
        for (j, pb) in b.iter().enumerate() {
            let up = row[j + 1];
            row[j + 1] = (diag + (pa != pb) as usize).min(up + 1).min(row[j] + 1);
            diag = up;
        }
    }
    row[b.len()]
}

#[test]
fn triphone_recognition_beats_the_base_phone_loop_on_real_speech() {
    use mouthpiece::phonetics::phone_lm::PhoneLm;
    use mouthpiece::speech::recognise::{recognise_phones, RecogniseOptions};
    let am = AcousticModel::builtin();
    let lm = PhoneLm::builtin();
    let tri = RecogniseOptions::default();
    let base = RecogniseOptions {
        triphones: false,
        ..tri.clone()
    };
    let (mut err_tri, mut err_base, mut n) = (0, 0, 0);
    for (wav, tg, mapping, _) in recordings() {
        let audio = read_wav(&data(wav)).unwrap();
        let hand = read_labels(
            &data(tg),
            &LabelOptions {
                tier: None,
                mapping: Some(mapping),
            },
        )
        .unwrap();
        let speech = |a: &mouthpiece::phonetics::Alignment| -> Vec<_> {
            a.segments
                .iter()
                .map(|s| s.phone)
                .filter(|p| !p.is_silence())
                .collect()
        };
        let truth = speech(&hand);
        for (opts, errs) in [(&tri, &mut err_tri), (&base, &mut err_base)] {
            let got = recognise_phones(&am, &audio, &lm, opts, wav).unwrap();
            *errs += edit_distance(&speech(&got), &truth);
        }
        n += truth.len();
    }
    eprintln!("phone errors: triphones {err_tri}/{n}, base phones {err_base}/{n}");
    // Measured 10/44 and 19/44 with the trigram at weight 6 (15/44 and 23/44 with the bigram
    // alone at weight 8; 15/44 and 19/44 with the dictionary's bigram at weight 3).
    assert!(err_tri < err_base, "triphones {err_tri}, base {err_base}");
    assert!((err_tri as f64) / (n as f64) < 0.40, "{err_tri}/{n}");
}

/// bobby.wav at 16 kHz with `pad_s` of digital silence (exact zeros) at each end.
fn padded_bobby(pad_s: f64) -> Audio {
    let a = read_wav(&data("bobby.wav")).unwrap();
    let a = mouthpiece::speech::audio::resample(&a, 16000);
    let pad = vec![0f32; (pad_s * 16000.0) as usize];
    let mut samples = pad.clone();
    samples.extend(&a.samples);
    samples.extend(&pad);
    Audio {
        sample_rate: 16000,
        samples,
    }
}

#[test]
fn padding_of_exact_zeros_leaves_the_confidence_and_the_inner_boundaries_alone() {
    // Before the front end dithered digital silence, this padding took the confidence from
    // 0.98 to 0.00 and `--min-confidence` refused a correct alignment.
    let text = "Bobby ripped the ledger";
    let plain = aligner()
        .align_text(
            &read_wav(&data("bobby.wav")).unwrap(),
            text,
            frontend(),
            "bobby",
        )
        .unwrap();
    let padded = aligner()
        .align_text(&padded_bobby(0.5), text, frontend(), "padded")
        .unwrap();
    assert!(padded.confidence > 0.9, "{}", padded.confidence);
    assert!(padded.voiced_vowel_share.unwrap() > 0.8);
    let (p, q) = (&plain.alignment.segments, &padded.alignment.segments);
    assert_eq!(p.len(), q.len());
    // The boundaries between the words' phones (not the first and last, which meet the
    // padding) move with the padding.
    for (a, b) in p[2..p.len() - 1].iter().zip(&q[2..q.len() - 1]) {
        assert!(
            (a.start_s + 0.5 - b.start_s).abs() < 0.01,
            "{:?} {} vs {}",
            a.phone,
            a.start_s + 0.5,
            b.start_s
        );
    }
}

#[test]
fn noise_is_not_taken_for_the_transcript() {
    use rand::{RngExt, SeedableRng};
    // White noise: before the voicing check its confidence was 0.70–0.78.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let noise = Audio {
        sample_rate: 16000,
        samples: (0..32000)
            .map(|_| rng.random_range(-0.05f32..0.05))
            .collect(),
    };
    let r = aligner()
        .align_text(&noise, "Bobby ripped the ledger", frontend(), "noise")
        .unwrap();
    assert!(
        r.voiced_vowel_share.unwrap() < 0.25,
        "{:?}",
        r.voiced_vowel_share
    );
    assert!(r.confidence < 0.1, "{}", r.confidence);
    // Through the command: refused with the reason, and nothing written.
    let wav = tmp("noise.wav");
    mouthpiece::media::write_wav(&wav, &noise).unwrap();
    let out = tmp("noise.lab");
    let _ = std::fs::remove_file(&out);
    let o = run(&[
        "align",
        wav.to_str().unwrap(),
        "--text",
        "Bobby ripped the ledger",
        "--min-confidence",
        "0.5",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success() && !out.exists());
    assert!(stderr(&o).contains("mostly unvoiced"), "{}", stderr(&o));
}

#[test]
fn words_left_out_of_the_transcript_or_added_to_it_are_warned_about_where() {
    // The three recordings one after the other, at 16 kHz.
    let mut samples = Vec::new();
    for (wav, _, _, _) in recordings() {
        let a = mouthpiece::speech::audio::read_speech(&data(wav)).unwrap();
        samples.extend_from_slice(&mouthpiece::speech::audio::resample(&a, 16_000).samples);
    }
    let wav = tmp("three-sentences.wav");
    mouthpiece::media::write_wav(
        &wav,
        &Audio {
            sample_rate: 16_000,
            samples,
        },
    )
    .unwrap();
    let grid = tmp("three-sentences.TextGrid");
    let align = |text: &str| {
        let o = run(&[
            "align",
            wav.to_str().unwrap(),
            "--text",
            text,
            "-o",
            grid.to_str().unwrap(),
            "--json",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        (v, String::from_utf8_lossy(&o.stderr).into_owned())
    };
    let (whole, warnings) =
        align("Bobby ripped the ledger. Mary rolled the barrel. Damon fried the omelet.");
    assert!(!warnings.contains("aligned as a pause"), "{warnings}");
    assert!(whole["long_pauses"]
        .as_array()
        .unwrap()
        .iter()
        .all(|p| p["voiced_share"].as_f64().unwrap_or(0.0) < 0.35));
    // Without the last sentence its speech lies in a pause: measured 2.75–3.98 s, 62% voiced
    // (the confidence, 0.57, stays above ½).
    let (cut, warnings) = align("Bobby ripped the ledger. Mary rolled the barrel.");
    assert!(
        warnings.contains("aligned as a pause") && warnings.contains("leave out words"),
        "{warnings}"
    );
    let pauses = cut["long_pauses"].as_array().unwrap();
    let voiced = pauses
        .iter()
        .find(|p| p["voiced_share"].as_f64().unwrap_or(0.0) >= 0.35)
        .unwrap_or_else(|| panic!("{pauses:?}"));
    assert!(
        voiced["start_s"].as_f64().unwrap() > 2.5 && voiced["end_s"].as_f64().unwrap() > 3.8,
        "{voiced}"
    );
    // The other way round, words the recording does not say: squeezed between their
    // neighbours or laid over the silence between two sentences, they fit far worse than the
    // rest, while the whole stays well explained (confidence above ½).
    let doubtful = |v: &serde_json::Value| -> Vec<String> {
        v["doubtful_words"]
            .as_array()
            .unwrap()
            .iter()
            .map(|w| w["word"].as_str().unwrap().to_string())
            .collect()
    };
    assert!(doubtful(&whole).is_empty(), "{whole}");
    assert!(doubtful(&cut).is_empty(), "{cut}");
    for (text, added) in [
        (
            "Bobby ripped the old ledger. Mary rolled the barrel. Damon fried the omelet.",
            vec!["old"],
        ),
        (
            "Bobby ripped the ledger. She said. Mary rolled the barrel. Damon fried the omelet.",
            vec!["she", "said"],
        ),
    ] {
        let (v, warnings) = align(text);
        assert!(v["confidence"].as_f64().unwrap() > 0.5, "{v}");
        assert_eq!(doubtful(&v), added, "{v}");
        assert!(
            warnings.contains("fits the audio far worse than the other words"),
            "{warnings}"
        );
        assert!(spoken(&v).is_empty(), "{v}");
    }
    // A word said but left out in mid-sentence: the aligner lays a short pause over it, which
    // scores like speech (measured 9.2 and 10.8 nats a frame below the best phones, the median
    // word 1.1 and 0.6; every true pause of these recordings, joined by silence or noise and
    // in noise down to 5 dB, 2.6 or less).
    assert!(
        spoken(&whole).is_empty() && spoken(&cut).is_empty(),
        "{whole} {cut}"
    );
    for (text, (from, to)) in [
        (
            "Bobby ripped the ledger. Mary the barrel. Damon fried the omelet.",
            (1.8, 2.3),
        ),
        (
            "Bobby ripped the ledger. Mary rolled the barrel. Damon the omelet.",
            (3.2, 3.6),
        ),
    ] {
        let (v, warnings) = align(text);
        assert!(v["confidence"].as_f64().unwrap() > 0.5, "{v}");
        let pauses = spoken(&v);
        assert_eq!(pauses.len(), 1, "{v}");
        assert!(pauses[0].0 >= from && pauses[0].1 <= to, "{pauses:?}");
        assert!(
            warnings.contains("aligned as a pause between words, but it sounds like speech"),
            "{warnings}"
        );
    }
}

/// The `spoken_pauses` of `align --json`, as (start, end) seconds.
fn spoken(v: &serde_json::Value) -> Vec<(f64, f64)> {
    v["spoken_pauses"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (p["start_s"].as_f64().unwrap(), p["end_s"].as_f64().unwrap()))
        .collect()
}
