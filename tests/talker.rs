//! The built-in talker: landmarks on the drawn features, articulation (closure for /p b m/,
//! lip-to-teeth for /f v/, open vowels open), alignments that tile, determinism, and clear
//! errors for bad arguments.

use mouthpiece::corpus::manifest::Manifest;
use mouthpiece::corpus::synth::{
    write_corpus, BuiltinCorpus, TalkerConfig, DEFAULT_SENTENCES, PAPER_TEST_SENTENCE,
};
use mouthpiece::corpus::{CorpusSource, Split};
use mouthpiece::geometry::landmarks::inner_lip_aperture_px;
use mouthpiece::phonetics::{Height, Lexicon, Phone};
use std::path::{Path, PathBuf};

fn temp_dir(name: &str) -> PathBuf {
    let d = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("mp-talker-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Lip colour: green well below red (skin, teeth, tongue and the dark cavity are not).
fn is_lip(p: &image::Rgb<u8>) -> bool {
    let (r, g) = (p.0[0] as f64, p.0[1] as f64);
    r > 90.0 && g < 0.55 * r
}

/// Distance in pixels from `y` to the nearest lip/non-lip transition down pixel column `x`.
fn distance_to_lip_edge(img: &image::RgbImage, x: f64, y: f64) -> f64 {
    let col = x.floor() as u32;
    let mut best = f64::INFINITY;
    let y0 = (y.floor() as i64 - 5).max(0) as u32;
    let y1 = (y.floor() as u32 + 5).min(img.height() - 1);
    for row in y0..y1 {
        let a = is_lip(img.get_pixel(col, row));
        let b = is_lip(img.get_pixel(col, row + 1));
        if a != b {
            best = best.min((row as f64 + 1.0 - y).abs());
        }
    }
    best
}

#[test]
fn lip_landmarks_lie_on_the_drawn_lip_edges() {
    let corpus = BuiltinCorpus::new(TalkerConfig::with_sentences(2));
    for i in 0..2 {
        let shapes = corpus.load_shapes(i).unwrap();
        let (k, ap) = shapes
            .iter()
            .map(inner_lip_aperture_px)
            .enumerate()
            .fold((0, 0.0), |b, (k, a)| if a > b.1 { (k, a) } else { b });
        assert!(ap > 6.0, "sentence {i}: widest aperture only {ap} px");
        let (img, shape) = corpus.load_frame(i, k).unwrap();
        for idx in [50, 51, 52, 56, 57, 58, 61, 62, 63, 65, 66, 67] {
            let p = shape.points[idx];
            let d = distance_to_lip_edge(&img, p.x, p.y);
            assert!(
                d <= 1.0,
                "sentence {i} frame {k}: landmark {idx} at ({:.1}, {:.1}) is {d} px from the lip edge",
                p.x,
                p.y
            );
        }
    }
}

#[test]
fn lips_close_in_every_bilabial_and_open_most_in_open_vowels() {
    let corpus = BuiltinCorpus::new(TalkerConfig::with_sentences(8));
    let fps = corpus.info().frame_rate;
    let (mut low, mut n_low, mut high, mut n_high) = (0.0, 0, 0.0, 0);
    let mut n_bilabial = 0;
    for i in 0..8 {
        let al = corpus.load_alignment(i).unwrap().unwrap();
        let shapes = corpus.load_shapes(i).unwrap();
        let ap: Vec<f64> = shapes.iter().map(inner_lip_aperture_px).collect();
        for s in &al.segments {
            let k = ((s.mid_s() * fps).round() as usize).min(ap.len() - 1);
            match s.phone {
                Phone::P | Phone::B | Phone::M => {
                    n_bilabial += 1;
                    assert!(
                        ap[k] < 0.3,
                        "sentence {i}: /{}/ at {:.3} s has aperture {:.2} px at frame {k}",
                        s.phone,
                        s.mid_s(),
                        ap[k]
                    );
                }
                p if p.is_vowel() && p.features().height == Height::Low => {
                    low += ap[k];
                    n_low += 1;
                }
                p if p.is_vowel() && p.features().height == Height::High => {
                    high += ap[k];
                    n_high += 1;
                }
                _ => {}
            }
        }
        // The widest opening of the sentence is in (or next to) a vowel.
        let kmax = (0..ap.len())
            .max_by(|&a, &b| ap[a].total_cmp(&ap[b]))
            .unwrap();
        let seg = al.segment_at(kmax as f64 / fps).unwrap();
        let near_vowel = (seg.saturating_sub(1)..=(seg + 1).min(al.segments.len() - 1))
            .any(|j| al.segments[j].phone.is_vowel());
        assert!(
            near_vowel,
            "sentence {i}: widest aperture at /{}/",
            al.segments[seg].phone
        );
    }
    assert!(n_bilabial > 5 && n_low > 3 && n_high > 3);
    let (low, high) = (low / n_low as f64, high / n_high as f64);
    assert!(
        low > 1.5 * high,
        "open vowels {low:.2} px vs close vowels {high:.2} px"
    );
}

#[test]
fn labiodentals_tuck_the_lower_lip_and_dentals_show_the_tongue() {
    let corpus = BuiltinCorpus::new(TalkerConfig::with_sentences(8));
    let fps = corpus.info().frame_rate;
    let mut checked = 0;
    for i in 0..8 {
        let al = corpus.load_alignment(i).unwrap().unwrap();
        let truth = corpus.truth(i);
        assert_eq!(truth.frames.len(), al.n_frames(fps));
        for s in &al.segments {
            let k = ((s.mid_s() * fps).round() as usize).min(truth.frames.len() - 1);
            let a = truth.frames[k];
            match s.phone {
                Phone::F | Phone::V => {
                    checked += 1;
                    assert!(
                        a.lower_lip_to_teeth > 0.6,
                        "sentence {i}: /{}/ tuck {a:?}",
                        s.phone
                    );
                }
                Phone::Th | Phone::Dh | Phone::T | Phone::D | Phone::N | Phone::L => {
                    checked += 1;
                    assert!(
                        a.tongue_tip > 0.4,
                        "sentence {i}: /{}/ tongue {a:?}",
                        s.phone
                    );
                }
                _ => {}
            }
        }
    }
    assert!(checked > 10);
}

#[test]
fn alignments_tile_each_sentence_and_agree_with_frames_and_audio() {
    let corpus = BuiltinCorpus::new(TalkerConfig {
        width: 120,
        height: 96,
        ..TalkerConfig::with_sentences(3)
    });
    let fps = corpus.info().frame_rate;
    for i in 0..3 {
        let s = corpus.load(i).unwrap();
        let al = s.alignment.unwrap();
        al.validate(0.0).unwrap();
        assert_eq!(al.start_s(), 0.0);
        assert_eq!(al.segments.first().unwrap().phone, Phone::Sil);
        assert_eq!(al.segments.last().unwrap().phone, Phone::Sil);
        assert_eq!(s.frames.len(), al.n_frames(fps));
        assert_eq!(s.shapes.len(), al.n_frames(fps));
        assert_eq!(s.info.n_frames, al.n_frames(fps));
        assert!(s.shapes.iter().all(|p| p.len() == 68));
        let audio = s.audio.unwrap();
        assert_eq!(audio.sample_rate, 16_000);
        assert_eq!(audio.samples.len() as f64, (al.end_s() * 16_000.0).round());
        // Boundaries on whole samples: the voice changes phone exactly at the labels.
        for seg in &al.segments {
            let samples = seg.end_s * 16_000.0;
            assert!((samples - samples.round()).abs() < 1e-6);
        }
        let peak = audio.samples.iter().fold(0.0f32, |m, x| m.max(x.abs()));
        assert!(peak > 0.05 && peak <= 1.0, "peak {peak}");
    }
}

#[test]
fn sentences_are_dictionary_words_with_a_tenth_for_testing() {
    let corpus = BuiltinCorpus::new(TalkerConfig::default());
    let lex = Lexicon::builtin();
    let infos = corpus.sentences();
    assert_eq!(infos.len(), DEFAULT_SENTENCES);
    assert_eq!(infos[0].text.as_deref(), Some(PAPER_TEST_SENTENCE));
    assert_eq!(infos[0].split, Split::Test);
    let frames = corpus.total_frames();
    assert!(
        (4500..=5500).contains(&frames),
        "default corpus has {frames} frames"
    );
    let test = corpus.split_indices(Split::Test).len();
    assert!(
        (4..=8).contains(&test),
        "{test} test sentences of {}",
        infos.len()
    );
    for (i, s) in infos.iter().enumerate() {
        let text = s.text.as_ref().unwrap();
        let al = corpus.load_alignment(i).unwrap().unwrap();
        let mut expected = vec![Phone::Sil];
        for w in text.split_whitespace() {
            let pron = lex
                .lookup(w)
                .unwrap_or_else(|| panic!("{w:?} not in the lexicon"));
            expected.extend_from_slice(&pron[0].phones);
        }
        expected.push(Phone::Sil);
        let got: Vec<Phone> = al
            .phones()
            .into_iter()
            .filter(|p| *p != Phone::Sp)
            .collect();
        assert_eq!(got, expected, "sentence {i}: {text}");
    }
}

fn all_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

#[test]
fn the_same_seed_writes_byte_identical_corpora() {
    let cfg = TalkerConfig {
        sentences: 2,
        seed: 7,
        width: 96,
        height: 80,
        fps: 25.0,
    };
    let (a, b) = (temp_dir("det-a"), temp_dir("det-b"));
    write_corpus(&cfg, &a).unwrap();
    write_corpus(&cfg, &b).unwrap();
    let fa = all_files(&a);
    let fb = all_files(&b);
    assert_eq!(fa.len(), fb.len());
    assert!(fa.len() > 20);
    for (x, y) in fa.iter().zip(&fb) {
        assert_eq!(x.strip_prefix(&a).unwrap(), y.strip_prefix(&b).unwrap());
        assert!(
            std::fs::read(x).unwrap() == std::fs::read(y).unwrap(),
            "{} differs",
            x.display()
        );
    }
    let m: Manifest =
        serde_json::from_str(&std::fs::read_to_string(a.join("corpus.json")).unwrap()).unwrap();
    assert_eq!(m.sentences.len(), 2);
    assert_eq!(m.sentences[0].split(), Split::Test);
    let frames = std::fs::read_dir(a.join(&m.sentences[1].frames))
        .unwrap()
        .count();
    let pts = std::fs::read_dir(a.join(&m.sentences[1].landmarks))
        .unwrap()
        .count();
    assert_eq!(frames, pts);
    assert!(a.join(m.sentences[1].audio.as_ref().unwrap()).is_file());
    // Refuses a non-empty folder.
    assert!(write_corpus(&cfg, &a)
        .unwrap_err()
        .to_string()
        .contains("not empty"));
    // Frames in memory do not depend on the order they are made in.
    let c = BuiltinCorpus::new(cfg);
    let f1 = c.load_frame(1, 10).unwrap();
    let s1 = c.load(1).unwrap();
    assert_eq!(f1.0, s1.frames[10]);
    assert_eq!(f1.1, s1.shapes[10]);
    // A bigger corpus with the same seed starts with the same sentences.
    let bigger = BuiltinCorpus::new(TalkerConfig {
        sentences: 5,
        ..cfg
    });
    assert_eq!(bigger.sentences()[1], c.sentences()[1]);
    assert_eq!(bigger.load_shapes(1).unwrap(), c.load_shapes(1).unwrap());
    std::fs::remove_dir_all(&a).unwrap();
    std::fs::remove_dir_all(&b).unwrap();
}

fn run_cli(args: &[&str]) -> (bool, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_mouthpiece"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn corpus_synth_rejects_bad_arguments_with_clear_errors() {
    let dir = temp_dir("cli");
    let d = dir.to_str().unwrap();
    for (args, needle) in [
        (vec!["--size", "360"], "expected WIDTHxHEIGHT"),
        (vec!["--size", "0x288"], "invalid frame size 0x288"),
        (vec!["--fps", "0"], "invalid frame rate 0"),
        (vec!["--sentences", "0"], "invalid sentence count 0"),
    ] {
        let mut full = vec!["corpus", "synth", "-o", d];
        full.extend(args.iter());
        let (ok, _, err) = run_cli(&full);
        assert!(!ok, "{args:?} succeeded");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!dir.exists(), "{args:?} left output behind");
    }
    let (ok, out, err) = run_cli(&[
        "corpus",
        "synth",
        "-o",
        d,
        "--sentences",
        "1",
        "--size",
        "64x52",
        "--json",
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["sentences"], 1);
    let (ok, _, err) = run_cli(&[
        "corpus",
        "synth",
        "-o",
        d,
        "--sentences",
        "1",
        "--size",
        "64x52",
    ]);
    assert!(
        !ok && err.contains("not empty") && err.contains("--force"),
        "{err}"
    );
    let (ok, _, err) = run_cli(&[
        "corpus",
        "synth",
        "-o",
        d,
        "--sentences",
        "1",
        "--size",
        "64x52",
        "--force",
    ]);
    assert!(ok, "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_voice_is_loud_in_vowels_and_quiet_in_silences_and_voiceless_closures() {
    let corpus = BuiltinCorpus::new(TalkerConfig::with_sentences(3));
    let (mut vowel, mut closure, mut sil) = ((0.0, 0), (0.0, 0), (0.0, 0));
    for i in 0..3 {
        let audio = corpus.audio(i);
        let al = corpus.load_alignment(i).unwrap().unwrap();
        for s in &al.segments {
            let b = (s.start_s * 16_000.0).round() as usize;
            let e = (s.end_s * 16_000.0).round() as usize;
            // Skip the first 10 ms (resonator ring-down of the previous phone).
            let b = (b + 160).min(e);
            let acc = match s.phone {
                p if p.is_vowel() => &mut vowel,
                Phone::P | Phone::T | Phone::K => {
                    // Closure only: the burst is in the last 12 ms.
                    let e2 = e.saturating_sub(200).max(b);
                    closure.0 += audio.samples[b..e2]
                        .iter()
                        .map(|x| (*x as f64).powi(2))
                        .sum::<f64>();
                    closure.1 += e2 - b;
                    continue;
                }
                Phone::Sil => &mut sil,
                _ => continue,
            };
            acc.0 += audio.samples[b..e]
                .iter()
                .map(|x| (*x as f64).powi(2))
                .sum::<f64>();
            acc.1 += e - b;
        }
    }
    let rms = |(e, n): (f64, usize)| (e / n.max(1) as f64).sqrt();
    let (v, c, s) = (rms(vowel), rms(closure), rms(sil));
    assert!(v > 0.1, "vowel rms {v}");
    assert!(c < 0.2 * v, "closure rms {c} vs vowel {v}");
    assert!(s < 0.2 * v, "silence rms {s} vs vowel {v}");
}

#[test]
fn a_corpus_reads_its_labels_as_every_command_does_praatio_pt_included() {
    let cfg = TalkerConfig {
        sentences: 2,
        seed: 3,
        width: 96,
        height: 80,
        fps: 25.0,
    };
    let dir = temp_dir("pt-labels");
    write_corpus(&cfg, &dir).unwrap();
    let m: Manifest =
        serde_json::from_str(&std::fs::read_to_string(dir.join("corpus.json")).unwrap()).unwrap();
    // Relabel the first speech segment of sentence 1 as praatio's merged /p t/.
    let lab = dir.join(m.sentences[1].alignment.as_ref().unwrap());
    let text = std::fs::read_to_string(&lab).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let k = lines
        .iter()
        .position(|l| !l.ends_with(" sil") && !l.ends_with(" sp"))
        .unwrap();
    let mut f: Vec<&str> = lines[k].split_whitespace().collect();
    f[2] = "PT";
    lines[k] = f.join(" ");
    std::fs::write(&lab, lines.join("\n") + "\n").unwrap();
    let c = mouthpiece::corpus::DiskCorpus::open(&dir).unwrap();
    let phones = c.load_alignment(1).unwrap().unwrap().phones();
    assert_eq!(&phones[k..k + 2], &[Phone::P, Phone::T]);
    std::fs::remove_dir_all(&dir).unwrap();
}
