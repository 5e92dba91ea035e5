//! Text as people write it (issue #19): the share of the hand-written sentences of
//! `tests/data/text/sentences.tsv` whose words the front end reads exactly as expected.
//!
//! Only `Frontend::builtin().phones(text)` and the words' `text` are used, so the same file
//! measures any version of the front end.

use mouthpiece::phonetics::Frontend;
use std::path::Path;

/// Words compared as a reader would: lower case, a hyphen as a space, white space collapsed.
fn canonical(s: &str) -> String {
    s.to_lowercase()
        .replace('-', " ")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

/// The sentences: (line, text, expected words, whether it is in the part written after the
/// rules were fixed — the line `# written after the rules above were fixed` and below).
fn sentences() -> Vec<(usize, String, String, bool)> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/text/sentences.tsv");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut out = Vec::new();
    let mut held_out = false;
    for (i, line) in text.lines().enumerate() {
        if line.starts_with("# written after the rules") {
            held_out = true;
        }
        if line.trim().is_empty() || line.starts_with('#') {
            continue;
        }
        let (t, expected) = line
            .split_once('\t')
            .unwrap_or_else(|| panic!("{}:{}: expected TEXT<TAB>WORDS", path.display(), i + 1));
        out.push((i + 1, t.to_string(), canonical(expected), held_out));
    }
    out
}

#[test]
fn real_world_sentences_are_read_as_people_say_them() {
    let fe = Frontend::builtin();
    let set = sentences();
    assert!(set.len() >= 100, "{} sentences", set.len());
    let mut right = 0;
    let (mut held, mut held_right) = (0, 0);
    for (line, text, expected, held_out) in &set {
        held += *held_out as usize;
        let got = match fe.phones(text) {
            Ok(u) => canonical(
                &u.words
                    .iter()
                    .map(|w| w.text.as_str())
                    .collect::<Vec<_>>()
                    .join(" "),
            ),
            Err(e) => format!("error: {e}"),
        };
        if &got == expected {
            right += 1;
            held_right += *held_out as usize;
        } else {
            println!("line {line}: {text}\n    expected: {expected}\n    got:      {got}");
        }
    }
    let share = right as f64 / set.len() as f64;
    println!(
        "read right: {right} of {} sentences ({:.1}%); of the {held} written after the rules were fixed: {held_right} ({:.1}%)",
        set.len(),
        100.0 * share,
        100.0 * held_right as f64 / held.max(1) as f64
    );
    assert!(share >= 0.9, "only {:.1}% read right", 100.0 * share);
    // The README's figure: 171 (the two misses are a ZIP code and a house number). A rule
    // that breaks another sentence fails here (COVID-19 was spelled for a session unseen).
    assert!(
        right >= 171,
        "{right} of {} read right; the README says 171",
        set.len()
    );
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("mouthpiece-text-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn mouthpiece(args: &[&str], stdin: Option<&str>) -> std::process::Output {
    use std::io::Write;
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_mouthpiece"))
        .args(args)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut input = child.stdin.take().unwrap();
    input.write_all(stdin.unwrap_or("").as_bytes()).unwrap();
    drop(input);
    child.wait_with_output().unwrap()
}

fn json(out: &std::process::Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn short_capitals_no_dictionary_has_are_spelled_and_those_it_has_are_said() {
    let fe = Frontend::builtin();
    let words = |t: &str| {
        fe.phones(t)
            .unwrap()
            .words
            .iter()
            .map(|w| w.text.clone())
            .collect::<Vec<_>>()
            .join(" ")
    };
    assert_eq!(words("Read XKCD in NY."), "read x k c d in n y");
    // A word of a words-only label tier, taken as written, follows the same rule: XKCD is
    // spelled (by rule, not letter-to-sound), COVID said (by letter-to-sound).
    assert_eq!(fe.word_prons("XKCD").map(|(_, lts)| lts), Some(false));
    assert_eq!(fe.word_prons("COVID").map(|(_, lts)| lts), Some(true));
    assert_eq!(words("LMFAO, said NASA."), "l m f a o said nasa");
    // Shouted words the dictionary has are words; a long unknown one is not spelled; nor
    // is a short one in a caption written all in capitals, or a Roman numeral.
    assert_eq!(words("STOP THAT"), "stop that");
    assert!(!words("BLORPINGTON").contains(' '));
    assert_eq!(words("ELON MUSK SPOKE"), "elon musk spoke");
    assert!(!words("Henry VIII ruled").contains("v i i i"));
    assert!(!words("Henry IV ruled").contains("i v"));
}

#[test]
fn phones_reads_text_from_stdin_and_files_and_explains_where_each_pronunciation_came_from() {
    let said = |v: &serde_json::Value| -> Vec<String> {
        v["segments"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["phone"].as_str().unwrap().to_string())
            .collect()
    };
    let direct = json(&mouthpiece(
        &["phones", "Dr. Smith paid $5.50", "--json"],
        None,
    ));
    let piped = json(&mouthpiece(
        &["phones", "-", "--json"],
        Some("Dr. Smith paid $5.50\n"),
    ));
    let file = tmp("say.txt");
    std::fs::write(&file, "\u{feff}Dr. Smith paid $5.50\n").unwrap();
    let from_file = json(&mouthpiece(
        &[
            "phones",
            "--text-file",
            file.to_str().unwrap(),
            "--format",
            "json",
        ],
        None,
    ));
    assert_eq!(said(&direct), said(&piped));
    assert_eq!(said(&direct), said(&from_file));
    // `--json` is `--format json`; asking for two outputs is refused.
    let both = mouthpiece(&["phones", "hi", "--json", "--format", "lab"], None);
    assert!(!both.status.success());

    // The user lexicon wins over the normaliser: `$5` as written.
    let lex = tmp("user.dict");
    std::fs::write(&lex, "$5 F AY1 V B AH1 K S\n").unwrap();
    let v = json(&mouthpiece(
        &[
            "phones",
            "--explain",
            "--json",
            "--lexicon",
            lex.to_str().unwrap(),
            "Dr. Who owes me $5, naïvely",
        ],
        None,
    ));
    let tokens = v["tokens"].as_array().unwrap();
    let find = |t: &str| {
        tokens
            .iter()
            .find(|x| x["token"] == t)
            .unwrap_or_else(|| panic!("{t}: {v}"))
    };
    assert_eq!(find("Dr.")["read_as"], serde_json::json!(["doctor"]));
    assert_eq!(find("Dr.")["words"][0]["from"], "dictionary");
    assert_eq!(find("$5,")["how"], serde_json::json!(["user lexicon"]));
    assert_eq!(find("$5,")["words"][0]["from"], "user lexicon");
    assert_eq!(find("$5,")["break_after"], true);
    assert_eq!(
        find("naïvely")["how"],
        serde_json::json!(["accents folded"])
    );
    let table = mouthpiece(&["phones", "--explain", "U.S. zingwheel"], None);
    let table = String::from_utf8_lossy(&table.stdout).to_string();
    assert!(
        table.contains("letters") && table.contains("rule"),
        "{table}"
    );
    assert!(table.contains("letter-to-sound"), "{table}");

    // Empty input and bad bytes are errors that say where.
    let empty = mouthpiece(&["phones", "-"], Some("  \n"));
    assert!(String::from_utf8_lossy(&empty.stderr).contains("standard input: no text"));
    std::fs::write(&file, b"fine\nnot \xff utf8").unwrap();
    let bad = mouthpiece(&["phones", "--text-file", file.to_str().unwrap()], None);
    let e = String::from_utf8_lossy(&bad.stderr).to_string();
    assert!(
        !bad.status.success() && e.contains("say.txt: not UTF-8 text (line 2"),
        "{e}"
    );
}

#[test]
fn map_takes_the_built_in_tables_by_name() {
    use mouthpiece::phonetics::{read_labels, LabelOptions, PhoneMapping};
    let mary = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/real-speech/mary.TextGrid");
    let o = tmp("mary.lab");
    let out = mouthpiece(
        &[
            "labels",
            "convert",
            mary.to_str().unwrap(),
            "-o",
            o.to_str().unwrap(),
            "--map",
            "ipa",
        ],
        None,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let want = read_labels(
        &mary,
        &LabelOptions {
            tier: None,
            mapping: Some(PhoneMapping::ipa()),
        },
    )
    .unwrap();
    assert_eq!(
        read_labels(&o, &LabelOptions::default()).unwrap().phones(),
        want.phones()
    );
    // Without the table the IPA symbols are refused, naming the file.
    let refused = mouthpiece(
        &[
            "labels",
            "convert",
            mary.to_str().unwrap(),
            "-o",
            o.to_str().unwrap(),
            "--map",
            "arpabet",
        ],
        None,
    );
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("mary.TextGrid"));
    let missing = mouthpiece(
        &[
            "labels",
            "convert",
            mary.to_str().unwrap(),
            "-o",
            o.to_str().unwrap(),
            "--map",
            "ipa.map",
        ],
        None,
    );
    assert!(String::from_utf8_lossy(&missing.stderr).contains("ipa.map"));
}

#[test]
fn non_speech_labels_rest_the_mouth_unless_asked_to_be_silence() {
    use mouthpiece::phonetics::{read_labels, LabelOptions, Phone};
    let lab = tmp("noise.lab");
    std::fs::write(
        &lab,
        "0 2000000 sil\n2000000 4000000 aa\n4000000 6000000 spn\n6000000 8000000 b\n\
         8000000 10000000 <unk>\n10000000 12000000 iy\n12000000 14000000 NOISE\n\
         14000000 16000000 m\n16000000 18000000 laugh\n18000000 20000000 aa\n20000000 22000000 sil\n",
    )
    .unwrap();
    let rest = read_labels(&lab, &LabelOptions::default()).unwrap();
    let names = |a: &mouthpiece::phonetics::Alignment| {
        a.phones()
            .iter()
            .map(|p| p.name())
            .collect::<Vec<_>>()
            .join(" ")
    };
    assert_eq!(names(&rest), "sil aa sp b sp iy sp m sp aa sil");
    assert_eq!(rest.phones()[2], Phone::Sp);
    for (flag, want) in [
        ("rest", "sil aa sp b sp iy sp m sp aa sil"),
        ("silence", "sil aa sil b sil iy sil m sil aa sil"),
    ] {
        let o = tmp(&format!("noise-{flag}.csv"));
        let out = mouthpiece(
            &[
                "labels",
                "convert",
                lab.to_str().unwrap(),
                "-o",
                o.to_str().unwrap(),
                "--non-speech",
                flag,
            ],
            None,
        );
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(
            names(&read_labels(&o, &LabelOptions::default()).unwrap()),
            want,
            "{flag}"
        );
    }
}

#[test]
fn fps_resamples_the_trajectory_for_every_command_that_writes_video() {
    let model = tmp("fps.mpce");
    let o = mouthpiece(
        &[
            "train",
            "builtin:8",
            "-o",
            model.to_str().unwrap(),
            "--max-images",
            "150",
            "--pixels",
            "1500",
            "--no-adapt-voice",
        ],
        None,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let m = model.to_str().unwrap();
    let say = |fps: Option<&str>, stem: &str| {
        let video = tmp(&format!("{stem}.y4m"));
        let params = tmp(&format!("{stem}.csv"));
        let mut args = vec![
            "say",
            m,
            "-",
            "-o",
            video.to_str().unwrap(),
            "--no-audio",
            "--json",
            "--params",
            params.to_str().unwrap(),
        ];
        if let Some(f) = fps {
            args.extend(["--fps", f]);
        }
        let v = json(&mouthpiece(&args, Some("Bring the map to the meeting.")));
        (v, video, params)
    };
    let (v25, _, p25) = say(None, "say25");
    let (v30, video30, p30) = say(Some("30"), "say30");
    assert_eq!(v25["fps"], 25.0);
    assert_eq!(v30["fps"], 30.0);
    let (n25, n30) = (
        v25["frames"].as_u64().unwrap(),
        v30["frames"].as_u64().unwrap(),
    );
    assert_eq!(n30, (n25 as f64 * 30.0 / 25.0).round() as u64);
    let written = mouthpiece::media::read_video(&video30, 30.0).unwrap();
    assert_eq!(written.frames.len() as u64, n30);
    assert!((written.fps - 30.0).abs() < 1e-9, "{}", written.fps);
    // Interpolated, not repeated: frame 6 at 30 fps is frame 5 at 25 fps (t = 0.2 s), and
    // frame 1 at 30 fps lies between frames 0 and 1 at 25 fps.
    let t25 = &mouthpiece::model::params::read_csv(&p25).unwrap()[0].frames;
    let t30 = &mouthpiece::model::params::read_csv(&p30).unwrap()[0].frames;
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * (1.0 + a.abs());
    for k in 0..t25[0].c.len() {
        assert!(close(t30[6].c[k], t25[5].c[k]), "mode {k}");
        let w = 25.0 / 30.0;
        assert!(
            close(t30[1].c[k], t25[0].c[k] + (t25[1].c[k] - t25[0].c[k]) * w),
            "mode {k}"
        );
    }
    // render takes --fps too, and a bad rate is refused.
    let r = tmp("render50.y4m");
    let o = mouthpiece(
        &[
            "render",
            m,
            p25.to_str().unwrap(),
            "-o",
            r.to_str().unwrap(),
            "--fps",
            "50",
        ],
        None,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        mouthpiece::media::read_video(&r, 50.0)
            .unwrap()
            .frames
            .len(),
        2 * t25.len()
    );
    let bad = mouthpiece(
        &[
            "render",
            m,
            p25.to_str().unwrap(),
            "-o",
            r.to_str().unwrap(),
            "--fps",
            "0",
        ],
        None,
    );
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--fps 0"));
}
