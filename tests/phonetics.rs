//! Phonetics: label files as users meet them (real praatio TextGrids, HTK-style edge cases),
//! round trips of every format, the text front end, letter-to-sound and durations.

use mouthpiece::phonetics::g2p::{self, G2p, TrainOptions};
use mouthpiece::phonetics::labels::{parse_labels, LabelFormat};
use mouthpiece::phonetics::{
    htk, labels, read_labels, textgrid, write_labels, Alignment, DurationModel, Frontend,
    LabelError, LabelOptions, Lexicon, Phone, PhoneMapping,
};
use std::path::{Path, PathBuf};

fn data(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(p)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("mp-phonetics");
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn names(a: &Alignment) -> String {
    a.phones()
        .iter()
        .map(|p| p.name())
        .collect::<Vec<_>>()
        .join(" ")
}

fn with_map(m: PhoneMapping) -> LabelOptions {
    LabelOptions {
        tier: None,
        mapping: Some(m),
    }
}

fn bobby() -> Alignment {
    read_labels(
        &data("real-speech/bobby_phones.TextGrid"),
        &with_map(PhoneMapping::arpabet_extra()),
    )
    .unwrap()
}

#[test]
fn bobby_reads_with_pt_split_into_p_and_t_and_the_leading_gap_as_silence() {
    let a = bobby();
    assert_eq!(names(&a), "sil b aa b iy r ih p t dh ah l eh jh er sil");
    a.validate(1e-9).unwrap();
    assert_eq!(a.start_s(), 0.0);
    assert_eq!(a.end_s(), 1.194625);
    let (p, t) = (&a.segments[7], &a.segments[8]);
    assert!((p.duration_s() - t.duration_s()).abs() < 1e-12);
    assert_eq!(p.start_s, 0.521315192744);
    assert_eq!(t.end_s, 0.658052967538796);
}

#[test]
fn bobby_without_a_mapping_names_the_file_line_and_label_pt() {
    let plain = LabelOptions {
        tier: None,
        mapping: None,
    };
    let e = read_labels(&data("real-speech/bobby_phones.TextGrid"), &plain).unwrap_err();
    let msg = e.to_string();
    assert!(
        matches!(e, LabelError::UnknownLabel { line: 46, .. }),
        "{msg}"
    );
    assert!(
        msg.contains("bobby_phones.TextGrid:46") && msg.contains("\"PT\""),
        "{msg}"
    );
}

#[test]
fn bobby_words_tier_spans_the_dictionary_words() {
    let a = bobby();
    let tiers = textgrid::parse_tiers(
        &std::fs::read(data("real-speech/bobby_words.TextGrid")).unwrap(),
        "w",
    )
    .unwrap();
    assert_eq!(
        tiers.iter().map(|t| t.name.as_str()).collect::<Vec<_>>(),
        ["word", "phrase"]
    );
    let words: Vec<(String, f64, f64)> = tiers[0]
        .items
        .iter()
        .map(|(t, a, b, _)| (t.clone(), *a, *b))
        .collect();
    let spans = labels::words_from_intervals(&a, &words);
    let lex = Lexicon::builtin();
    let got: Vec<String> = spans.iter().map(|w| w.text.clone()).collect();
    assert_eq!(got, ["BOBBY", "RIPPED", "THE", "LEDGER"]);
    for w in &spans {
        let phones: Vec<Phone> = a.segments[w.first_segment..w.end_segment]
            .iter()
            .map(|s| s.phone)
            .collect();
        assert_eq!(phones, lex.lookup(&w.text).unwrap()[0].phones, "{}", w.text);
    }
}

#[test]
fn mary_reads_through_the_ipa_table_with_its_word_tier() {
    let a = read_labels(
        &data("real-speech/mary.TextGrid"),
        &with_map(PhoneMapping::ipa()),
    )
    .unwrap();
    assert_eq!(names(&a), "sil m ah r iy r ow l d th ah b ae r l sil");
    let words: Vec<&str> = a.words.iter().map(|w| w.text.as_str()).collect();
    assert_eq!(words, ["mary", "rolled", "the", "barrel"]);
    a.validate(1e-9).unwrap();
}

#[test]
fn utf16_and_utf32_textgrids_read_the_same_as_utf8() {
    let o = with_map(PhoneMapping::ipa());
    let a = read_labels(&data("real-speech/mary.TextGrid"), &o).unwrap();
    let b = read_labels(&data("real-speech/mary-utf16le.TextGrid"), &o).unwrap();
    assert_eq!(a, b);
    // Big-endian without a byte-order mark, as some editors save it.
    let text = std::fs::read_to_string(data("real-speech/mary.TextGrid")).unwrap();
    let be: Vec<u8> = text.encode_utf16().flat_map(|u| u.to_be_bytes()).collect();
    assert_eq!(
        parse_labels(&be, LabelFormat::TextGrid, "be", &o).unwrap(),
        a
    );
    // UTF-32 with its mark (whose LE form begins as UTF-16 LE's), both byte orders.
    for le in [true, false] {
        let mark: [u8; 4] = if le {
            [0xFF, 0xFE, 0, 0]
        } else {
            [0, 0, 0xFE, 0xFF]
        };
        let bytes: Vec<u8> = mark
            .into_iter()
            .chain(text.chars().flat_map(|c| {
                if le {
                    (c as u32).to_le_bytes()
                } else {
                    (c as u32).to_be_bytes()
                }
            }))
            .collect();
        assert_eq!(
            parse_labels(&bytes, LabelFormat::TextGrid, "utf32", &o).unwrap(),
            a
        );
    }
}

#[test]
fn damon_short_format_reads_through_the_sampa_table() {
    let a = read_labels(
        &data("real-speech/damon_set_test.TextGrid"),
        &with_map(PhoneMapping::sampa()),
    )
    .unwrap();
    assert_eq!(names(&a), "sil d ey m ah n f r ay d dh ah aa m l ah t sil");
}

#[test]
fn a_symbol_missing_from_the_mapping_table_is_named() {
    let e = read_labels(
        &data("real-speech/mary.TextGrid"),
        &with_map(PhoneMapping::sampa()),
    )
    .unwrap_err();
    let msg = e.to_string();
    assert!(
        matches!(e, LabelError::NotInMapping { ref label, .. } if label == "ə"),
        "{msg}"
    );
    assert!(
        msg.contains("mary.TextGrid:") && msg.contains("sampa.map"),
        "{msg}"
    );
}

#[test]
fn a_tier_is_chosen_by_name_and_a_missing_one_lists_the_tiers() {
    let o = LabelOptions {
        tier: Some("phone".into()),
        mapping: Some(PhoneMapping::ipa()),
    };
    assert_eq!(
        read_labels(&data("real-speech/mary.TextGrid"), &o)
            .unwrap()
            .segments
            .len(),
        16
    );
    let o = LabelOptions {
        tier: Some("phones".into()),
        mapping: None,
    };
    let msg = read_labels(&data("real-speech/mary.TextGrid"), &o)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("no interval tier named \"phones\"") && msg.contains("\"word\""),
        "{msg}"
    );
}

#[test]
fn every_format_round_trips_read_write_read() {
    let src = bobby();
    for ext in ["lab", "mlf", "TextGrid", "csv", "json"] {
        let p1 = tmp(&format!("rt1.{ext}"));
        write_labels(&p1, &src).unwrap();
        let a1 = read_labels(&p1, &LabelOptions::default()).unwrap();
        let p2 = tmp(&format!("rt2.{ext}"));
        write_labels(&p2, &a1).unwrap();
        let a2 = read_labels(&p2, &LabelOptions::default()).unwrap();
        assert_eq!(a1, a2, "{ext}");
        assert_eq!(a1.phones(), src.phones(), "{ext}");
        if matches!(ext, "TextGrid" | "csv" | "json") {
            assert_eq!(a1.segments, src.segments, "{ext} keeps times exactly");
        }
    }
    // The short TextGrid format too.
    let short = textgrid::to_short_textgrid_string(&src);
    let a = textgrid::parse(short.as_bytes(), "short", &LabelOptions::default()).unwrap();
    assert_eq!(a.segments, src.segments);
}

#[test]
fn textgrid_round_trip_keeps_word_spans() {
    let a = read_labels(
        &data("real-speech/mary.TextGrid"),
        &with_map(PhoneMapping::ipa()),
    )
    .unwrap();
    let p = tmp("mary-out.TextGrid");
    write_labels(&p, &a).unwrap();
    assert_eq!(read_labels(&p, &LabelOptions::default()).unwrap(), a);
    let j = tmp("mary-out.json");
    write_labels(&j, &a).unwrap();
    assert_eq!(read_labels(&j, &LabelOptions::default()).unwrap(), a);
}

#[test]
fn hvite_output_with_scores_and_word_labels_reads_and_drops_the_empty_sp() {
    let a = read_labels(
        &data("htk/hvite-scores-and-words.lab"),
        &LabelOptions::default(),
    )
    .unwrap();
    assert_eq!(names(&a), "sil dh ae t b oy sil");
    assert_eq!(a.segments[1].start_s, 0.23);
    assert_eq!(a.end_s(), 0.98);
}

#[test]
fn bom_crlf_and_quoted_labels_read_like_plain_ones() {
    let plain = htk::parse_lab(
        "0 1000000 sil\n1000000 1500000 b\n1500000 3000000 oy\n3000000 4000000 sil\n",
        "p",
    )
    .unwrap();
    for f in ["bom-crlf.lab", "quoted-labels.lab", "empty-intervals.lab"] {
        assert_eq!(
            read_labels(&data(&format!("htk/{f}")), &LabelOptions::default()).unwrap(),
            plain,
            "{f}"
        );
    }
}

#[test]
fn label_only_files_get_default_durations() {
    let a = read_labels(&data("htk/label-only.lab"), &LabelOptions::default()).unwrap();
    assert_eq!(names(&a), "sil b oy sil");
    a.validate(1e-9).unwrap();
    assert!(
        (a.segments[1].duration_s()
            - mouthpiece::phonetics::duration::default_duration_s(Phone::B))
        .abs()
            < 1e-7
    );
}

#[test]
fn overlapping_and_unsorted_segments_are_refused_with_the_line() {
    for (f, line) in [("overlapping.lab", 3), ("unsorted.lab", 3)] {
        let e = read_labels(&data(&format!("htk/{f}")), &LabelOptions::default()).unwrap_err();
        let msg = e.to_string();
        assert!(
            matches!(e, LabelError::Overlap { line: l, .. } if l == line),
            "{f}: {msg}"
        );
        assert!(
            msg.contains(&format!("{f}:{line}")) && msg.contains("must not overlap"),
            "{msg}"
        );
    }
    let e = htk::parse_lab("0 100 sil\n300 200 b\n", "rev.lab").unwrap_err();
    assert!(matches!(e, LabelError::Reversed { line: 2, .. }), "{e}");
}

#[test]
fn an_unknown_label_names_file_line_and_label_unless_mapped() {
    let p = data("htk/unknown-label.lab");
    let msg = read_labels(&p, &LabelOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("unknown-label.lab:3") && msg.contains("\"xoy\""),
        "{msg}"
    );
    let m = PhoneMapping::parse("@fallback arpabet\nxoy oy\n", "my.map").unwrap();
    assert_eq!(
        names(&read_labels(&p, &with_map(m)).unwrap()),
        "sil b oy sil"
    );
}

#[test]
fn mlf_entries_read_by_name_and_round_trip() {
    let text = std::fs::read_to_string(data("htk/two-entries.mlf")).unwrap();
    let e = htk::parse_mlf(&text, "two-entries.mlf").unwrap();
    assert_eq!(
        e.iter().map(|x| x.0.as_str()).collect::<Vec<_>>(),
        ["boy", "food"]
    );
    assert_eq!(names(&e[1].1), "sil f uw d sil");
    assert_eq!(htk::parse_mlf(&htk::to_mlf_string(&e), "rt").unwrap(), e);
    let first = read_labels(&data("htk/two-entries.mlf"), &LabelOptions::default()).unwrap();
    assert_eq!(first, e[0].1);
    let bad = htk::parse_mlf("#!MLF!#\n\"*/a.lab\"\n0 1 sil\n", "bad.mlf")
        .unwrap_err()
        .to_string();
    assert!(
        bad.contains("bad.mlf:2") && bad.contains("terminating"),
        "{bad}"
    );
}

#[test]
fn malformed_textgrids_are_errors_not_panics() {
    for text in ["", "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n0\n1\n<exists>\n1\n\"IntervalTier\"\n\"p\"\n0\n1\n3\n0\n", "garbage", "File type = \"ooTextFile\"\nObject class = \"Sound\"\n"] {
        assert!(textgrid::parse(text.as_bytes(), "x.TextGrid", &LabelOptions::default()).is_err());
    }
}

#[test]
fn the_paper_sentence_gets_the_dictionary_phones_for_every_word() {
    let fe = Frontend::builtin();
    let text = "That boy ought not to gorge food while sitting round the campfire";
    let utt = fe.phones(text).unwrap();
    assert!(utt.g2p_words().is_empty());
    for (w, word) in utt.words.iter().zip(text.split(' ')) {
        assert_eq!(
            w.phones,
            fe.lexicon.lookup(word).unwrap()[0].phones,
            "{word}"
        );
    }
    let seq = utt.phone_sequence();
    assert_eq!((seq[0], *seq.last().unwrap()), (Phone::Sil, Phone::Sil));
    // The shipped example files are this sentence.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("alignments");
    let lab = read_labels(
        &root.join("that-boy-ought-not.lab"),
        &LabelOptions::default(),
    )
    .unwrap();
    let tg = read_labels(
        &root.join("that-boy-ought-not.TextGrid"),
        &LabelOptions::default(),
    )
    .unwrap();
    assert_eq!(lab.phones(), seq);
    assert_eq!(tg.segments, lab.segments);
}

#[test]
fn numbers_punctuation_hyphens_and_apostrophes_become_words() {
    let fe = Frontend::builtin();
    let utt = fe
        .phones("In 1999, I didn't buy 21 well-made campfires!")
        .unwrap();
    let words: Vec<&str> = utt.words.iter().map(|w| w.text.as_str()).collect();
    assert_eq!(
        words,
        [
            "in",
            "nineteen",
            "ninety",
            "nine",
            "i",
            "didn't",
            "buy",
            "twenty",
            "one",
            "well-made",
            "campfires"
        ]
    );
    let sp = utt
        .phone_sequence()
        .iter()
        .filter(|p| **p == Phone::Sp)
        .count();
    assert_eq!(sp, 1, "a pause at the comma only (the final ! ends in sil)");
    assert_eq!(
        utt.words[5].phones,
        fe.lexicon.lookup("didn't").unwrap()[0].phones
    );
}

#[test]
fn words_not_in_the_lexicon_come_from_letter_to_sound_and_say_so() {
    let fe = Frontend::builtin();
    let utt = fe.phones("the blorptastic zingwheel").unwrap();
    assert_eq!(utt.g2p_words(), ["blorptastic", "zingwheel"]);
    assert!(utt.words[1].phones.len() >= 8);
}

#[test]
fn a_user_lexicon_overrides_and_extends_the_builtin_one() {
    let p = tmp("user.dict");
    std::fs::write(&p, "tomato T AH0 M AA1 T OW2\nzingwheel Z IH1 NG W IY2 L\n").unwrap();
    let fe = Frontend::with_user_lexicon(&p).unwrap();
    let utt = fe.phones("Tomato zingwheel").unwrap();
    assert!(utt.g2p_words().is_empty());
    assert_eq!(utt.words[0].phones[3], Phone::Aa);
    std::fs::write(&p, "bad X Y Z\n").unwrap();
    let e = Frontend::with_user_lexicon(&p).unwrap_err().to_string();
    assert!(e.contains("user.dict:1"), "{e}");
}

#[test]
fn the_shipped_g2p_model_is_accurate_on_held_out_words() {
    let m = G2p::builtin();
    let (_, test) = g2p::split_dictionary(&Lexicon::builtin());
    let sample: Vec<_> = test.into_iter().step_by(20).collect();
    let e = g2p::evaluate(&m, &sample);
    assert!(
        e.word_accuracy >= 0.6 && e.phone_error_rate <= 0.12,
        "{e:?}"
    );
}

#[test]
fn g2p_trains_on_a_subset_and_survives_saving() {
    let (train, _) = g2p::split_dictionary(&Lexicon::builtin());
    let small: Vec<_> = train.into_iter().step_by(40).collect();
    let m = G2p::train(
        &small,
        &TrainOptions {
            order: 5,
            ..TrainOptions::default()
        },
    );
    let back = G2p::from_bytes(&m.to_bytes(), "mem").unwrap();
    for w in ["cat", "shipping", "bakery", "x-ray", "phone"] {
        assert_eq!(m.predict(w), back.predict(w));
        assert!(!m.predict(w).phones.is_empty(), "{w}");
    }
    let mut bytes = m.to_bytes();
    let n = bytes.len();
    bytes[n / 2] ^= 1;
    assert!(G2p::from_bytes(&bytes, "damaged").is_err());
}

#[test]
fn durations_sit_on_the_frame_grid_without_drift() {
    let fe = Frontend::builtin();
    let utt = fe
        .phones(&"that boy ought not to gorge food while sitting round the campfire, ".repeat(8))
        .unwrap();
    let dm = DurationModel::builtin_default();
    let fps = 25.0;
    let a = dm.alignment(&utt, 1.0, fps);
    a.validate(1e-9).unwrap();
    for s in &a.segments {
        let f = s.end_s * fps;
        assert!((f - f.round()).abs() < 1e-9 && s.duration_s() >= 1.0 / fps - 1e-9);
    }
    let exact: f64 = utt.phones.iter().map(|c| dm.duration_s(c)).sum();
    assert!(
        (a.end_s() - exact).abs() <= 0.5 / fps + 1e-9,
        "{} vs {exact}",
        a.end_s()
    );
    let fast = dm.alignment(&utt, 2.0, fps);
    assert!((fast.end_s() - exact / 2.0).abs() <= 0.5 / fps + 1e-9);
    assert_eq!(a.words.len(), utt.words.len());
}

#[test]
fn the_duration_model_learns_from_alignments_and_skips_mismatches() {
    let fe = Frontend::builtin();
    // A "corpus" spoken by a talker whose vowels are 1.5× the defaults.
    let mut talker = DurationModel::builtin_default();
    for p in Phone::ALL.iter().filter(|p| p.is_vowel()) {
        talker.log_mean[p.index()] += 1.5f64.ln();
    }
    let texts = [
        "that boy ought not to gorge food",
        "while sitting round the campfire",
        "bobby ripped the ledger",
        "mary rolled the barrel",
    ];
    let texts: Vec<&str> = texts.iter().copied().cycle().take(40).collect();
    let aligns: Vec<Alignment> = texts
        .iter()
        .map(|t| talker.alignment(&fe.phones(t).unwrap(), 1.0, 1000.0))
        .collect();
    let mut ex: Vec<(Option<&str>, &Alignment)> = texts
        .iter()
        .zip(&aligns)
        .map(|(t, a)| (Some(*t), a))
        .collect();
    let wrong = aligns[0].clone();
    ex.push((Some("food"), &wrong));
    // The aligner may choose another of a word's pronunciations ("barrel" as /b eh r ah l/,
    // the dictionary's second): still the sentence's phones, and trained on.
    let mut variant = aligns[3].clone();
    let ae = variant
        .segments
        .iter()
        .rposition(|s| s.phone == Phone::Ae)
        .unwrap();
    variant.segments[ae].phone = Phone::Eh;
    ex.push((Some("mary rolled the barrel"), &variant));
    let m = DurationModel::train(&ex, &fe);
    assert_eq!((m.n_trained, m.n_skipped), (41, 1));
    let utt = fe.phones("boy").unwrap();
    let oy = &utt.phones[2];
    let ratio = m.duration_s(oy) / DurationModel::builtin_default().duration_s(oy);
    assert!(ratio > 1.2, "learnt vowel lengthening {ratio}");
    let back = DurationModel::read_section(&m.write_section()).unwrap();
    assert_eq!(back, m);
    assert!(DurationModel::read_section(&m.write_section()[..20]).is_err());
}

#[test]
fn phones_command_prints_the_dictionary_phones_and_labels_convert_writes_files() {
    let bin = env!("CARGO_BIN_EXE_mouthpiece");
    let out = std::process::Command::new(bin)
        .args([
            "phones",
            "That boy ought not to gorge food while sitting round the campfire",
            "--format",
            "json",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["letter_to_sound_words"].as_array().unwrap().len(), 0);
    assert_eq!(v["segments"][1]["phone"], "dh");
    let o = tmp("bobby.lab");
    let st = std::process::Command::new(bin)
        .args(["labels", "convert"])
        .arg(data("real-speech/bobby_phones.TextGrid"))
        .arg("-o")
        .arg(&o)
        .arg("--map")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("lexicon/mappings/arpabet-extra.map"))
        .status()
        .unwrap();
    assert!(st.success());
    assert_eq!(
        read_labels(&o, &LabelOptions::default()).unwrap().phones(),
        bobby().phones()
    );
    // Every command reads labels alike: without --map, ARPAbet plus arpabet-extra.map.
    let o2 = tmp("bobby-default.lab");
    let st = std::process::Command::new(bin)
        .args(["labels", "convert"])
        .arg(data("real-speech/bobby_phones.TextGrid"))
        .arg("-o")
        .arg(&o2)
        .status()
        .unwrap();
    assert!(st.success());
    assert_eq!(std::fs::read(&o2).unwrap(), std::fs::read(&o).unwrap());
    let bad = std::process::Command::new(bin)
        .args(["labels", "convert"])
        .arg(data("htk/overlapping.lab"))
        .arg("-o")
        .arg(tmp("x.csv"))
        .output()
        .unwrap();
    assert!(!bad.status.success() && !tmp("x.csv").exists());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("overlapping.lab:3"));
}

#[test]
fn damaged_label_files_give_errors_not_panics() {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let sources: Vec<(Vec<u8>, LabelFormat)> = vec![
        (
            std::fs::read(data("real-speech/bobby_phones.TextGrid")).unwrap(),
            LabelFormat::TextGrid,
        ),
        (
            std::fs::read(data("real-speech/damon_set_test.TextGrid")).unwrap(),
            LabelFormat::TextGrid,
        ),
        (
            std::fs::read(data("htk/hvite-scores-and-words.lab")).unwrap(),
            LabelFormat::Lab,
        ),
        (
            std::fs::read(data("htk/two-entries.mlf")).unwrap(),
            LabelFormat::Mlf,
        ),
        (
            labels::to_csv_string(&bobby()).into_bytes(),
            LabelFormat::Csv,
        ),
        (
            labels::to_json_string(&bobby()).into_bytes(),
            LabelFormat::Json,
        ),
    ];
    let opts = [
        LabelOptions::default(),
        with_map(PhoneMapping::arpabet_extra()),
    ];
    for (src, fmt) in &sources {
        for _ in 0..150 {
            let mut b = src.clone();
            for _ in 0..rng.random_range(1..6) {
                let i = rng.random_range(0..b.len());
                match rng.random_range(0..3) {
                    0 => b[i] = rng.random(),
                    1 => {
                        b.remove(i);
                    }
                    _ => b.truncate(i),
                }
                if b.is_empty() {
                    break;
                }
            }
            for o in &opts {
                if let Ok(a) = parse_labels(&b, *fmt, "fuzz", o) {
                    a.validate(1e-6).unwrap();
                }
            }
        }
    }
}

#[test]
fn json_word_spans_survive_merged_silences() {
    let text = r#"{"segments": [
        {"phone": "sil", "start_s": 0.0, "end_s": 0.2},
        {"phone": "sil", "start_s": 0.2, "end_s": 0.3},
        {"phone": "b", "start_s": 0.3, "end_s": 0.4},
        {"phone": "oy", "start_s": 0.4, "end_s": 0.6},
        {"phone": "sil", "start_s": 0.6, "end_s": 0.8}],
      "words": [{"text": "boy", "first_segment": 2, "end_segment": 4}]}"#;
    let a = parse_labels(
        text.as_bytes(),
        LabelFormat::Json,
        "boy.json",
        &LabelOptions::default(),
    )
    .unwrap();
    assert_eq!(a.phones(), [Phone::Sil, Phone::B, Phone::Oy, Phone::Sil]);
    assert_eq!(
        a.words,
        [mouthpiece::phonetics::WordSpan {
            text: "boy".into(),
            first_segment: 1,
            end_segment: 3,
        }]
    );
}

#[test]
fn a_words_only_textgrid_is_said_by_the_lexicon_in_its_times() {
    let a = read_labels(
        &data("real-speech/bobby_words.TextGrid"),
        &LabelOptions::default(),
    )
    .unwrap();
    assert_eq!(names(&a), "sil b aa b iy r ih p t dh ah l eh jh er sil");
    a.validate(1e-9).unwrap();
    let words: Vec<&str> = a.words.iter().map(|w| w.text.as_str()).collect();
    assert_eq!(words, ["bobby", "ripped", "the", "ledger"]);
    // Each word keeps its interval: "ripped" 0.4116–0.6577 s.
    let ripped = &a.words[1];
    assert!((a.segments[ripped.first_segment].start_s - 0.41156462585).abs() < 1e-9);
    assert!((a.segments[ripped.end_segment - 1].end_s - 0.6576881808447274).abs() < 1e-9);
    // A word with nothing to say is refused with its line.
    let bad = std::fs::read_to_string(data("real-speech/bobby_words.TextGrid"))
        .unwrap()
        .replace("\"LEDGER\"", "\"@@@\"");
    let p = tmp("bad_words.TextGrid");
    std::fs::write(&p, bad).unwrap();
    let e = read_labels(&p, &LabelOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bad_words.TextGrid:") && e.contains("\"@@@\""),
        "{e}"
    );
}
