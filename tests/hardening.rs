//! Hostile input (issue #16): absurd times in every label format, unclear or silent errors,
//! model files with bad numbers, corpora that pair frames wrongly, ids and paths that leave
//! their folder. Each test failed before its fix.

use image::RgbImage;
use mouthpiece::corpus::{CorpusSource, DiskCorpus, PathPolicy};
use mouthpiece::fit::track::{write_corpus, CorpusOut};
use mouthpiece::geometry::Shape;
use mouthpiece::model::{AppearanceModel, TrainOptions};
use mouthpiece::phonetics::labels::{parse_labels, LabelFormat};
use mouthpiece::phonetics::{write_labels, Alignment, LabelError, LabelOptions, Phone, Segment};
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("mp-hardening");
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn mp(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_mouthpiece"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn parse(text: &str, format: LabelFormat, name: &str) -> Result<Alignment, LabelError> {
    parse_labels(text.as_bytes(), format, name, &LabelOptions::default())
}

// ---- item 1: absurd times ----

#[test]
fn a_textgrid_tier_ending_at_infinity_is_refused_with_its_line() {
    let tg = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\nxmin = 0\nxmax = 1e999\ntiers? <exists>\nsize = 1\nitem []:\n    item [1]:\n        class = \"IntervalTier\"\n        name = \"phones\"\n        xmin = 0\n        xmax = 1e999\n        intervals: size = 1\n        intervals [1]:\n            xmin = 0\n            xmax = 0.5\n            text = \"AA\"\n";
    let e = parse(tg, LabelFormat::TextGrid, "inf.TextGrid").unwrap_err();
    assert!(matches!(e, LabelError::BadTime { line: 5, .. }), "{e}");
    assert!(e.to_string().contains("inf.TextGrid:5"), "{e}");
}

#[test]
fn json_mlf_csv_and_lab_times_beyond_a_day_are_refused() {
    let json = r#"{"segments": [{"phone": "AA", "start_s": 0, "end_s": 1e308}]}"#;
    let e = parse(json, LabelFormat::Json, "big.json").unwrap_err();
    assert!(matches!(e, LabelError::BadTime { .. }), "{e}");
    let mlf = "#!MLF!#\n\"*/a.lab\"\n0 9223372036854775807 aa\n.\n";
    let e = parse(mlf, LabelFormat::Mlf, "big.mlf").unwrap_err();
    assert!(matches!(e, LabelError::BadTime { line: 3, .. }), "{e}");
    let e = parse("0 1e999 aa\n", LabelFormat::Lab, "inf.lab").unwrap_err();
    assert!(matches!(e, LabelError::BadTime { line: 1, .. }), "{e}");
    for csv in ["0,inf,AA\n", "0,1e308,AA\n", "-1e300,1,AA\n"] {
        let e = parse(csv, LabelFormat::Csv, "big.csv").unwrap_err();
        assert!(
            matches!(e, LabelError::BadTime { line: 1, .. }),
            "{csv}: {e}"
        );
    }
    // A long but real file still reads.
    let a = parse("0,3600,AA\n", LabelFormat::Csv, "hour.csv").unwrap();
    assert_eq!(a.end_s(), 3600.0);
}

#[test]
fn an_alignment_with_an_infinite_time_is_not_written() {
    let a = Alignment::new(vec![Segment {
        phone: Phone::Aa,
        start_s: 0.0,
        end_s: f64::INFINITY,
    }]);
    for ext in ["csv", "lab", "json", "TextGrid", "mlf"] {
        let p = tmp(&format!("inf.{ext}"));
        let _ = std::fs::remove_file(&p);
        let e = write_labels(&p, &a).unwrap_err();
        assert!(matches!(e, LabelError::BadTime { .. }), "{ext}: {e}");
        assert!(!p.exists(), "{ext}");
    }
}

// ---- item 9: unclear or silent ----

#[test]
fn a_csv_row_without_its_phone_is_an_error() {
    let e = parse(
        "start_s,end_s,phone\n0,0.5,AA\n0.5,1.0\n",
        LabelFormat::Csv,
        "short.csv",
    )
    .unwrap_err();
    assert!(e.to_string().contains("short.csv:3"), "{e}");
    assert!(e.to_string().contains("no phone"), "{e}");
}

#[test]
fn an_unterminated_quote_in_a_lab_is_an_error() {
    let e = parse("0 5000000 \"aa\n", LabelFormat::Lab, "q.lab").unwrap_err();
    assert!(e.to_string().contains("q.lab:1"), "{e}");
    assert!(e.to_string().contains("never closed"), "{e}");
}

#[test]
fn labels_convert_keeps_every_mlf_entry_or_refuses() {
    let mlf = tmp("two.mlf");
    std::fs::write(
        &mlf,
        "#!MLF!#\n\"*/one.lab\"\n0 5000000 aa\n.\n\"*/two.lab\"\n0 3000000 b\n3000000 6000000 iy\n.\n",
    )
    .unwrap();
    let csv = tmp("two.csv");
    let _ = std::fs::remove_file(&csv);
    let (ok, err) = mp(&[
        "labels",
        "convert",
        mlf.to_str().unwrap(),
        "-o",
        csv.to_str().unwrap(),
    ]);
    assert!(!ok, "converting two entries to one CSV succeeded");
    assert!(
        err.contains("2 entries") && err.contains("one, two"),
        "{err}"
    );
    assert!(!csv.exists());
    let out = tmp("two-out.mlf");
    let (ok, err) = mp(&[
        "labels",
        "convert",
        mlf.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let back = mouthpiece::phonetics::htk::parse_mlf(&std::fs::read_to_string(&out).unwrap(), "o")
        .unwrap();
    let names: Vec<&str> = back.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["one", "two"]);
    assert_eq!(back[1].1.phones(), vec![Phone::B, Phone::Iy]);
}

#[test]
fn parameters_that_are_not_finite_are_not_written() {
    let p = tmp("nan.csv");
    let _ = std::fs::remove_file(&p);
    let track = mouthpiece::Params {
        sentence: "s1".into(),
        frames: vec![mouthpiece::model::params::FrameParams {
            pose: mouthpiece::geometry::Pose::default(),
            c: nalgebra::DVector::from_vec(vec![0.5, f64::NAN]),
        }],
    };
    let e = mouthpiece::model::params::write_csv(&p, &[track]).unwrap_err();
    assert!(e.to_string().contains("frame 0"), "{e}");
    assert!(!p.exists());
}

// ---- corpora: items 5, 6, 7, 9 ----

/// 68 distinct points inside a `w`×`h` frame.
fn ring(w: f64, h: f64, k: usize) -> Shape {
    Shape::from_xy(
        &(0..68)
            .map(|i| {
                let a = i as f64 / 68.0 * std::f64::consts::TAU;
                (
                    w / 2.0 + (w / 3.0 + k as f64) * a.cos(),
                    h / 2.0 + h / 3.0 * a.sin(),
                )
            })
            .collect::<Vec<_>>(),
    )
}

/// A three-frame, one-sentence corpus written by `track`'s writer.
fn small_corpus(name: &str) -> PathBuf {
    let dir = corpus_at(name, 25.0);
    DiskCorpus::open(&dir).unwrap();
    dir
}

/// The files of folder `dir`, sorted by name.
fn sorted_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    files
}

fn edit_manifest(dir: &Path, f: impl FnOnce(&mut serde_json::Value)) {
    let p = dir.join("corpus.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    f(&mut v);
    std::fs::write(&p, serde_json::to_string_pretty(&v).unwrap()).unwrap();
}

fn open_err(dir: &Path) -> String {
    match DiskCorpus::open(dir) {
        Ok(_) => panic!("{} opened", dir.display()),
        Err(e) => mouthpiece::error_chain(&e),
    }
}

#[test]
fn an_unknown_corpus_json_key_is_refused() {
    let dir = small_corpus("typo");
    edit_manifest(&dir, |v| {
        v["sentences"][0]["alignmnet"] = "labels/clip.lab".into();
    });
    let e = open_err(&dir);
    assert!(e.contains("corpus.json") && e.contains("alignmnet"), "{e}");
}

#[test]
fn a_renamed_landmark_file_is_refused_not_paired_by_position() {
    let dir = small_corpus("renamed");
    let lm = dir.join("landmarks/clip");
    let files = sorted_files(&lm);
    std::fs::rename(&files[1], lm.join("zzz.pts")).unwrap();
    let e = open_err(&dir);
    assert!(
        e.contains("frame_00001.png has no landmark file") && e.contains("zzz.pts"),
        "{e}"
    );
}

#[test]
fn a_sentence_id_that_climbs_out_is_refused_everywhere() {
    let dir = small_corpus("climb-id");
    edit_manifest(&dir, |v| v["sentences"][0]["id"] = "../escaped".into());
    let e = open_err(&dir);
    assert!(
        e.contains("../escaped") && e.contains("not a safe name"),
        "{e}"
    );
    // The corpus writer of `track` refuses it before touching anything.
    let out = tmp("climb-track");
    let _ = std::fs::remove_dir_all(&out);
    let frames = vec![RgbImage::new(48, 48)];
    let shapes = vec![ring(48.0, 48.0, 0)];
    let e = write_corpus(
        &out.join("inner"),
        &CorpusOut {
            id: "../../x",
            frames: &frames,
            shapes: &shapes,
            fps: 25.0,
            flagged: vec![],
            alignment: None,
            audio: None,
            text: None,
            split: None,
        },
        false,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("not a safe name"), "{e}");
    assert!(!out.exists());
    // And the command says so before it reads anything.
    let (ok, err) = mp(&[
        "track",
        "no-such-model",
        "no-such-video",
        "-o",
        out.to_str().unwrap(),
        "--id",
        "../../x",
    ]);
    assert!(
        !ok && err.contains("--id") && err.contains("not a safe name"),
        "{err}"
    );
}

#[test]
fn corpus_paths_outside_the_folder_are_refused_unless_allowed() {
    let dir = small_corpus("outside");
    // The same frames reached through `..`: refused by default, read with the opt-in.
    edit_manifest(&dir, |v| {
        v["sentences"][0]["frames"] = "../outside/frames/clip".into();
    });
    let e = open_err(&dir);
    assert!(
        e.contains("climbs out") && e.contains("--allow-outside"),
        "{e}"
    );
    let c = DiskCorpus::open_with(&dir, PathPolicy::AllowOutside).unwrap();
    assert_eq!(c.sentences()[0].n_frames, 3);
    // The command line refuses it too, and takes `--allow-outside`.
    let model = tmp("outside.model");
    let args = [
        dir.to_str().unwrap(),
        "-o",
        model.to_str().unwrap(),
        "--pixels",
        "500",
    ];
    let (ok, err) = mp(&[&["train"][..], &args].concat());
    assert!(!ok && err.contains("climbs out"), "{err}");
    let (ok, err) = mp(&[&["train", "--allow-outside"][..], &args].concat());
    assert!(ok, "{err}");
    // An absolute path to a file that is not a label file: refused without reading it.
    let secret = tmp("secret.lab");
    std::fs::write(&secret, "TOP-SECRET-LINE\n").unwrap();
    edit_manifest(&dir, |v| {
        v["sentences"][0]["frames"] = "frames/clip".into();
        v["sentences"][0]["alignment"] = secret.to_str().unwrap().into();
    });
    let e = open_err(&dir);
    assert!(
        e.contains("is absolute") && !e.contains("TOP-SECRET"),
        "{e}"
    );
}

// ---- item 8: model numbers ----

/// A small model's container bytes.
fn model_bytes() -> Vec<u8> {
    use std::sync::OnceLock;
    static BYTES: OnceLock<Vec<u8>> = OnceLock::new();
    BYTES
        .get_or_init(|| {
            let corpus = mouthpiece::corpus::open("builtin:3", 7).unwrap();
            let m = AppearanceModel::train(
                &*corpus,
                &TrainOptions {
                    pixels: Some(800),
                    ..TrainOptions::default()
                },
            )
            .unwrap();
            let p = tmp("small.model");
            m.save(&p).unwrap();
            std::fs::read(&p).unwrap()
        })
        .clone()
}

/// The model with its AAM1 section changed by `f` and the checksum fixed.
fn tampered(name: &str, f: impl FnOnce(&mut Vec<u8>)) -> PathBuf {
    let mut c = mouthpiece::container::Container::from_bytes(&model_bytes(), "m").unwrap();
    let s = c.sections.iter_mut().find(|(t, _)| t == b"AAM1").unwrap();
    f(&mut s.1);
    let p = tmp(name);
    std::fs::write(&p, c.to_bytes()).unwrap();
    p
}

fn load_err(p: &Path) -> String {
    match AppearanceModel::load(p) {
        Ok(_) => panic!("{} loaded", p.display()),
        Err(e) => mouthpiece::error_chain(&e),
    }
}

#[test]
fn model_files_with_bad_numbers_are_refused() {
    // Section layout: version u32, frame rate f64 at byte 4 …
    for fr in [f64::NAN, 0.0, -25.0] {
        let p = tampered("fps.model", |b| b[4..12].copy_from_slice(&fr.to_le_bytes()));
        let e = load_err(&p);
        assert!(e.contains("frame rate"), "{fr}: {e}");
    }
    // … light, weights, then the shape PCA: mean (u64 n + n f64), k u64, basis (u64 + n·k
    // f64), variances (u64 k + k f64).
    let head = 4 + 8 + 4 + 4 + 8 + 1 + 8 + 8 + 8;
    let bytes = model_bytes();
    let c = mouthpiece::container::Container::from_bytes(&bytes, "m").unwrap();
    let sec = c.get(b"AAM1").unwrap();
    let u64_at = |at: usize| u64::from_le_bytes(sec[at..at + 8].try_into().unwrap()) as usize;
    let n = u64_at(head);
    let k = u64_at(head + 8 + 8 * n);
    let basis0 = head + 8 + 8 * n + 8 + 8;
    let var0 = basis0 + 8 * n * k + 8;
    let p = tampered("basis.model", |b| {
        b[basis0..basis0 + 8].copy_from_slice(&f64::NAN.to_le_bytes())
    });
    assert!(load_err(&p).contains("basis"), "{}", load_err(&p));
    let p = tampered("variance.model", |b| {
        b[var0..var0 + 8].copy_from_slice(&(-3.0f64).to_le_bytes())
    });
    assert!(load_err(&p).contains("variance"), "{}", load_err(&p));
    // The untouched bytes still load.
    let p = tampered("fine.model", |_| {});
    AppearanceModel::load(&p).unwrap();
}

#[test]
fn a_model_file_with_a_duplicate_section_is_refused() {
    let mut c = mouthpiece::container::Container::from_bytes(&model_bytes(), "m").unwrap();
    let first = c.sections[0].clone();
    c.sections.push(first);
    let p = tmp("dup.model");
    std::fs::write(&p, c.to_bytes()).unwrap();
    let e = load_err(&p);
    assert!(e.contains("appears twice"), "{e}");
}

#[test]
fn an_interval_starting_before_an_empty_one_is_an_overlap() {
    // Found by fuzzing (fuzz/corpus/lab/found-overlap-after-empty.lab): the empty `sp` at
    // 0.1 s was skipped without moving the end, so `b` from 0.01 s overlapped the silence.
    let lab = "0 100000 sil\n1000000 1000000 sp\n100000 b\n1500000 2000000 oy\n";
    let e = parse(lab, LabelFormat::Lab, "o.lab").unwrap_err();
    assert!(matches!(e, LabelError::Overlap { line: 3, .. }), "{e}");
}

#[test]
fn overlapping_words_of_a_words_only_tier_are_refused_and_gaps_are_pauses() {
    // Found by fuzzing (fuzz/corpus/textgrid/found-overlapping-words.TextGrid): a words-only
    // tier was said word by word without checking that each word starts after the last.
    let tier = |intervals: &[(f64, f64, &str)]| {
        let mut t = format!(
            "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\nxmin = 0\nxmax = 2\ntiers? <exists>\nsize = 1\nitem []:\n    item [1]:\n        class = \"IntervalTier\"\n        name = \"words\"\n        xmin = 0\n        xmax = 2\n        intervals: size = {}\n",
            intervals.len()
        );
        for (i, (a, b, w)) in intervals.iter().enumerate() {
            t += &format!(
                "        intervals [{}]:\n            xmin = {a}\n            xmax = {b}\n            text = \"{w}\"\n",
                i + 1
            );
        }
        t
    };
    let e = parse(
        &tier(&[(0.0, 0.8, "bobby"), (0.4, 0.9, "ripped")]),
        LabelFormat::TextGrid,
        "w.TextGrid",
    )
    .unwrap_err();
    assert!(matches!(e, LabelError::Overlap { .. }), "{e}");
    assert!(e.to_string().contains("w.TextGrid:"), "{e}");
    let a = parse(
        &tier(&[(0.0, 0.5, "bobby"), (0.7, 1.0, "ripped")]),
        LabelFormat::TextGrid,
        "w.TextGrid",
    )
    .unwrap();
    let pause = a
        .segments
        .iter()
        .find(|s| s.phone.is_silence())
        .expect("the gap is a pause");
    assert!(
        (pause.start_s - 0.5).abs() < 1e-9 && (pause.end_s - 0.7).abs() < 1e-9,
        "{pause:?}"
    );
    assert!(a
        .segments
        .windows(2)
        .all(|w| (w[1].start_s - w[0].end_s).abs() < 1e-9));
}

// ---- a new user's run on real material (session 11) ----

/// A three-frame, one-sentence corpus written by `track`'s writer, at `fps` frames a second.
fn corpus_at(name: &str, fps: f64) -> PathBuf {
    let dir = tmp(name);
    let _ = std::fs::remove_dir_all(&dir);
    let frames: Vec<RgbImage> = (0..3)
        .map(|k| RgbImage::from_pixel(48, 48, image::Rgb([40 * k as u8, 90, 120])))
        .collect();
    let shapes: Vec<Shape> = (0..3).map(|k| ring(48.0, 48.0, k)).collect();
    write_corpus(
        &dir,
        &CorpusOut {
            id: "clip",
            frames: &frames,
            shapes: &shapes,
            fps,
            flagged: vec![],
            alignment: None,
            audio: None,
            text: None,
            split: None,
        },
        false,
    )
    .unwrap();
    dir
}

#[test]
fn a_landmark_far_outside_its_frame_is_refused_naming_the_file_and_the_point() {
    let dir = small_corpus("far-landmark");
    let lm = dir.join("landmarks/clip");
    let files = sorted_files(&lm);
    let text = std::fs::read_to_string(&files[1]).unwrap();
    // The file's fifth line is its second point.
    let set_point_2 = |xy: &str| {
        let edited: Vec<&str> = text
            .lines()
            .enumerate()
            .map(|(i, l)| if i == 4 { xy } else { l })
            .collect();
        std::fs::write(&files[1], edited.join("\n") + "\n").unwrap();
    };
    set_point_2("5000 -3000");
    let out = tmp("far-landmark.mpce");
    let _ = std::fs::remove_file(&out);
    let (ok, err) = mp(&["train", dir.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert!(!ok && !out.exists(), "{err}");
    let name = files[1].file_name().unwrap().to_str().unwrap();
    assert!(
        err.contains(name) && err.contains("point 2") && err.contains("48x48"),
        "{err}"
    );
    // A point a little off the edge (a face running out of the frame) is fine.
    set_point_2("-10 50");
    let c = DiskCorpus::open(&dir).unwrap();
    c.load_shapes(0).unwrap();
}

#[test]
fn ntsc_rates_written_two_ways_merge_as_one_rate() {
    let a = corpus_at("ntsc-exact", 30000.0 / 1001.0);
    let b = corpus_at("ntsc-rounded", 29.97);
    let out = tmp("ntsc-merged");
    let _ = std::fs::remove_dir_all(&out);
    let (ok, err) = mp(&[
        "corpus",
        "merge",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    // 25 and 29.97 are still two rates.
    let c = corpus_at("pal", 25.0);
    let _ = std::fs::remove_dir_all(tmp("ntsc-pal"));
    let (ok, err) = mp(&[
        "corpus",
        "merge",
        a.to_str().unwrap(),
        c.to_str().unwrap(),
        "-o",
        tmp("ntsc-pal").to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("one frame size and rate"), "{err}");
}

#[test]
fn a_phone_stream_is_not_encoded_for_a_model_that_could_not_decode_it() {
    let model = tmp("no-phones.mpce");
    std::fs::write(&model, model_bytes()).unwrap();
    let lab = tmp("hello.lab");
    std::fs::write(
        &lab,
        "0 2000000 sil\n2000000 4000000 hh\n4000000 6000000 ah\n",
    )
    .unwrap();
    let out = tmp("no-phones.mpf");
    let _ = std::fs::remove_file(&out);
    let (ok, err) = mp(&[
        "encode",
        model.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--mode",
        "phones",
        "--align",
        lab.to_str().unwrap(),
    ]);
    assert!(!ok && !out.exists(), "{err}");
    assert!(err.contains("no phone models"), "{err}");
}

#[test]
fn a_damaged_model_is_named_once_and_a_file_in_the_way_of_a_folder_is_named() {
    let mut bytes = model_bytes();
    bytes.truncate(bytes.len() - 10);
    let p = tmp("cut.mpce");
    std::fs::write(&p, bytes).unwrap();
    let (ok, err) = mp(&["info", p.to_str().unwrap()]);
    let name = p.display().to_string();
    assert!(!ok && err.matches(&name).count() == 1, "{err}");

    let file = tmp("a-file");
    std::fs::write(&file, "not a folder").unwrap();
    let target = file.join("x.tsv");
    let lab = tmp("hello-cues.lab");
    std::fs::write(
        &lab,
        "0 2000000 sil\n2000000 4000000 hh\n4000000 6000000 ah\n",
    )
    .unwrap();
    let (ok, err) = mp(&[
        "cues",
        lab.to_str().unwrap(),
        "-o",
        target.to_str().unwrap(),
    ]);
    assert!(
        !ok && err.contains(&format!("{} is a file, not a folder", file.display())),
        "{err}"
    );
}
