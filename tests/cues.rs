//! Mouth cues end to end: every format reads back (XML with a real XML parser, JSON with
//! serde) and is laid out the way Rhubarb writes it, cues come from alignments, from audio
//! with its text and from audio alone, agree with Rhubarb's own rules on the real recordings,
//! and bad input gives clear errors.

use mouthpiece::animate::cues::formats::{cue_file_string, CueFileOptions};
use mouthpiece::animate::cues::{Cue, CueFormat, CueTrack, MouthShape, ShapeSet};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const EXE: &str = env!("CARGO_BIN_EXE_mouthpiece");

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("mouthpiece-cues");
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

/// Reads a cue file back as (start, end, shape) in seconds, whatever its format.
fn read_back(path: &PathBuf) -> (f64, Vec<(f64, f64, String)>) {
    let text = std::fs::read_to_string(path).unwrap();
    match path.extension().unwrap().to_str().unwrap() {
        "json" => {
            let v: serde_json::Value = serde_json::from_str(&text).unwrap();
            let d = v["metadata"]["duration"].as_f64().unwrap();
            assert!(v["metadata"]["soundFile"]
                .as_str()
                .unwrap()
                .starts_with('/'));
            let cues = v["mouthCues"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| {
                    (
                        c["start"].as_f64().unwrap(),
                        c["end"].as_f64().unwrap(),
                        c["value"].as_str().unwrap().to_string(),
                    )
                })
                .collect();
            (d, cues)
        }
        "xml" => {
            let doc = roxmltree::Document::parse(&text).unwrap();
            let root = doc.root_element();
            assert_eq!(root.tag_name().name(), "rhubarbResult");
            let d: f64 = root
                .descendants()
                .find(|n| n.has_tag_name("duration"))
                .unwrap()
                .text()
                .unwrap()
                .parse()
                .unwrap();
            let cues = root
                .descendants()
                .filter(|n| n.has_tag_name("mouthCue"))
                .map(|n| {
                    (
                        n.attribute("start").unwrap().parse().unwrap(),
                        n.attribute("end").unwrap().parse().unwrap(),
                        n.text().unwrap().to_string(),
                    )
                })
                .collect();
            (d, cues)
        }
        "tsv" => {
            let rows: Vec<(f64, String)> = text
                .lines()
                .map(|l| {
                    let (t, s) = l.split_once('\t').unwrap();
                    (t.parse().unwrap(), s.to_string())
                })
                .collect();
            let d = rows.last().unwrap().0;
            let cues = rows
                .windows(2)
                .map(|w| (w[0].0, w[1].0, w[0].1.clone()))
                .collect();
            (d, cues)
        }
        e => panic!("{e}"),
    }
}

#[test]
fn a_track_is_written_exactly_as_rhubarb_writes_it() {
    use MouthShape::*;
    // Rhubarb 1.14 on "HH 5–12 cs, AY 12–40 cs" in 60 cs of audio writes these files.
    let track = CueTrack {
        duration_cs: 60,
        cues: vec![
            Cue {
                start_cs: 0,
                end_cs: 5,
                shape: X,
            },
            Cue {
                start_cs: 5,
                end_cs: 26,
                shape: D,
            },
            Cue {
                start_cs: 26,
                end_cs: 40,
                shape: B,
            },
            Cue {
                start_cs: 40,
                end_cs: 60,
                shape: X,
            },
        ],
    };
    let opts = CueFileOptions {
        sound_file: "/home/anna/hi.wav".into(),
        shapes: ShapeSet::default(),
        dat_fps: 24.0,
        dat_preston_blair: false,
    };
    let rhubarb_json = r#"{
  "metadata": {
    "soundFile": "/home/anna/hi.wav",
    "duration": 0.60
  },
  "mouthCues": [
    { "start": 0.00, "end": 0.05, "value": "X" },
    { "start": 0.05, "end": 0.26, "value": "D" },
    { "start": 0.26, "end": 0.40, "value": "B" },
    { "start": 0.40, "end": 0.60, "value": "X" }
  ]
}
"#;
    let rhubarb_xml = r#"<?xml version="1.0" encoding="utf-8"?>
<rhubarbResult>
  <metadata>
    <soundFile>/home/anna/hi.wav</soundFile>
    <duration>0.60</duration>
  </metadata>
  <mouthCues>
    <mouthCue start="0.00" end="0.05">X</mouthCue>
    <mouthCue start="0.05" end="0.26">D</mouthCue>
    <mouthCue start="0.26" end="0.40">B</mouthCue>
    <mouthCue start="0.40" end="0.60">X</mouthCue>
  </mouthCues>
</rhubarbResult>
"#;
    assert_eq!(
        cue_file_string(&track, CueFormat::Json, &opts).unwrap(),
        rhubarb_json
    );
    assert_eq!(
        cue_file_string(&track, CueFormat::Xml, &opts).unwrap(),
        rhubarb_xml
    );
    assert_eq!(
        cue_file_string(&track, CueFormat::Tsv, &opts).unwrap(),
        "0.00\tX\n0.05\tD\n0.26\tB\n0.40\tX\n0.60\tX\n"
    );
    assert_eq!(
        cue_file_string(&track, CueFormat::Dat, &opts).unwrap(),
        "MohoSwitch1\n1 X\n2 D\n7 B\n10 X\n15 X\n"
    );
}

/// `cues` on bobby.wav with its words, written to `out`, with `extra` arguments.
fn bobby_cues(out: &Path, extra: &[&str]) -> Output {
    let wav = data("bobby.wav");
    let mut args = vec![
        "cues",
        wav.to_str().unwrap(),
        "--text",
        "Bobby ripped the ledger",
        "-o",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    run(&args)
}

/// Rhubarb's timing: a stretch of closed (A) or open mouth lasts 0.08 s, an open shape within
/// one 0.07 s; the rest shape X has no minimum.
fn assert_meets_rhubarbs_minimums(cues: &[(f64, f64, String)], what: &str) {
    let stretch = |s: &str| match s {
        "X" => 0,
        "A" => 1,
        _ => 2,
    };
    let mut stretch_start = 0.0;
    for (i, c) in cues.iter().enumerate() {
        if stretch(&c.2) == 2 {
            assert!(
                c.1 - c.0 >= 0.07 - 1e-9,
                "{what}: cue {c:?} shorter than Rhubarb's 0.07 s"
            );
        }
        if i == 0 || stretch(&cues[i - 1].2) != stretch(&c.2) {
            stretch_start = c.0;
        }
        let ends = cues
            .get(i + 1)
            .is_none_or(|n| stretch(&n.2) != stretch(&c.2));
        if ends && c.2 != "X" {
            assert!(
                c.1 - stretch_start >= 0.08 - 1e-9,
                "{what}: the mouth {} for less than Rhubarb's 0.08 s at {c:?}",
                if c.2 == "A" { "closed" } else { "open" }
            );
        }
    }
}

#[test]
fn cues_from_audio_and_text_read_back_in_every_format() {
    let mut tracks = Vec::new();
    for ext in ["tsv", "json", "xml"] {
        let out = tmp(&format!("bobby.{ext}"));
        let o = bobby_cues(&out, &[]);
        assert!(o.status.success(), "{ext}: {}", stderr(&o));
        let (d, cues) = read_back(&out);
        assert!((d - 1.19).abs() < 1e-9, "{ext}: duration {d}");
        assert_eq!(cues[0].0, 0.0);
        assert!((cues.last().unwrap().1 - d).abs() < 1e-9);
        for w in cues.windows(2) {
            assert_eq!(w[0].1, w[1].0, "{ext}: cues must tile the audio");
            assert_ne!(w[0].2, w[1].2);
        }
        assert_meets_rhubarbs_minimums(&cues, ext);
        for c in &cues {
            assert!("ABCDEFGHX".contains(c.2.as_str()));
        }
        // The /b/ of "Bobby" and the /p/ of "ripped" close the lips.
        assert!(cues.iter().filter(|c| c.2 == "A").count() >= 2, "{cues:?}");
        tracks.push(cues);
    }
    assert_eq!(tracks[0], tracks[1]);
    assert_eq!(tracks[1], tracks[2]);
}

#[test]
fn without_o_the_cues_go_to_standard_output_and_rhubarbs_flag_names_work() {
    let wav = data("bobby.wav").display().to_string();
    let text = "Bobby ripped the ledger";
    let file = |name: &str, extra: &[&str]| {
        let out = tmp(name);
        let o = bobby_cues(&out, extra);
        assert!(o.status.success(), "{}", stderr(&o));
        std::fs::read_to_string(out).unwrap()
    };
    let stdout = |args: &[&str]| {
        let o = run(args);
        assert!(o.status.success(), "{}", stderr(&o));
        // Only the cue file is on standard output; the summary is on standard error.
        assert!(stderr(&o).contains("standard output"), "{}", stderr(&o));
        String::from_utf8(o.stdout).unwrap()
    };
    // TSV by default, as Rhubarb; `-o -` is the same.
    let tsv = file("stdout.tsv", &[]);
    assert_eq!(stdout(&["cues", &wav, "--text", text]), tsv);
    assert_eq!(stdout(&["cues", &wav, "--text", text, "-o", "-"]), tsv);
    // `-f` (Rhubarb's --exportFormat) picks the format, and wins over an extension.
    let json = file("stdout.json", &[]);
    assert_eq!(stdout(&["cues", &wav, "--text", text, "-f", "json"]), json);
    let xml = file("stdout.xml", &[]);
    assert_eq!(file("xml-in.txt", &["-f", "xml"]), xml);
    // A Rhubarb command line, flag for flag.
    let dialog = tmp("dialog.txt");
    std::fs::write(&dialog, text).unwrap();
    let rhubarb_style = stdout(&[
        "cues",
        "--exportFormat",
        "dat",
        "--dialogFile",
        dialog.to_str().unwrap(),
        "--extendedShapes",
        "GX",
        "--datFrameRate",
        "30",
        "--datUsePrestonBlair",
        &wav,
    ]);
    let ours = file(
        "rhubarb-style.dat",
        &[
            "--extended-shapes",
            "GX",
            "--fps",
            "30",
            "--dat-preston-blair",
        ],
    );
    assert_eq!(rhubarb_style, ours);
    // A dialog file saved as UTF-16 (Notepad's "Unicode") reads as the same text.
    let utf16: Vec<u8> = [0xFF, 0xFE]
        .into_iter()
        .chain(text.encode_utf16().flat_map(u16::to_le_bytes))
        .collect();
    std::fs::write(&dialog, utf16).unwrap();
    assert_eq!(
        stdout(&["cues", "--dialog", dialog.to_str().unwrap(), &wav]),
        tsv
    );
    // --json's summary would share standard output with the cues: refused, saying so.
    let o = run(&["cues", &wav, "--text", text, "--json"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("give -o FILE"), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
    for bad in ["mp3", "x.json"] {
        let o = run(&["cues", &wav, "--text", text, "-f", bad]);
        assert!(
            !o.status.success() && stderr(&o).contains("not a cue format"),
            "{}",
            stderr(&o)
        );
    }
    // Rhubarb's short -d for the dialog file.
    assert_eq!(stdout(&["cues", "-d", dialog.to_str().unwrap(), &wav]), tsv);
}

#[test]
fn edge_silence_can_be_optional_for_dialog_cut_tight() {
    // With edges required (the default) the aligner gives bobby.wav's last 50 ms to silence,
    // the mouth at rest; with them optional the final /ɝ/'s rounded lips last to the end.
    let mut last = Vec::new();
    for edge in ["required", "optional"] {
        let out = tmp(&format!("edge-{edge}.tsv"));
        let o = bobby_cues(&out, &["--edge-silence", edge]);
        assert!(o.status.success(), "{edge}: {}", stderr(&o));
        let cues = read_back(&out).1;
        // Either way the lips close for the /b/ that starts the recording.
        assert_eq!(
            (cues[0].0, cues[0].2.as_str()),
            (0.0, "A"),
            "{edge}: {cues:?}"
        );
        last.push(cues.last().unwrap().clone());
    }
    assert_eq!(last[0].2, "X", "{last:?}");
    assert_eq!(last[1].2, "E", "{last:?}");
    assert!(last[1].0 < last[0].0, "{last:?}");
}

#[test]
fn basic_shapes_only_and_dat_frames() {
    let out = tmp("basic.tsv");
    let o = run(&[
        "cues",
        data("bobby_phones.TextGrid").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--extended-shapes",
        "",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        !text.contains('X') && !text.contains('G') && !text.contains('H'),
        "{text}"
    );
    let dat = tmp("bobby.dat");
    let o = run(&[
        "cues",
        data("bobby_phones.TextGrid").to_str().unwrap(),
        "-o",
        dat.to_str().unwrap(),
        "--fps",
        "30",
        "--dat-preston-blair",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&dat).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("MohoSwitch1"));
    let frames: Vec<u32> = lines
        .map(|l| {
            let (f, name) = l.split_once(' ').unwrap();
            assert!(
                ["MBP", "etc", "E", "AI", "O", "U", "FV", "L", "rest"].contains(&name),
                "{l}"
            );
            f.parse().unwrap()
        })
        .collect();
    assert_eq!(frames[0], 1);
    assert!(frames.windows(2).all(|w| w[1] > w[0]), "{frames:?}");
    // 1.19 s at 30 fps ends on frame 1 + 35.
    assert_eq!(*frames.last().unwrap(), 36);
}

#[test]
fn cues_agree_with_rhubarbs_own_rules_on_the_real_recordings() {
    let mut totals = [(0.0, 0.0); 3];
    let mut n = 0.0;
    let mut one_search = 0.0;
    for (wav, tg, map, text) in [
        (
            "bobby.wav",
            "bobby_phones.TextGrid",
            None,
            "bobby ripped the ledger",
        ),
        (
            "mary.wav",
            "mary.TextGrid",
            Some("ipa.map"),
            "mary rolled the barrel",
        ),
        (
            "damon_set_test.wav",
            "damon_set_test.TextGrid",
            Some("sampa.map"),
            "damon fried the omelet",
        ),
    ] {
        let mut args = vec![
            "eval".to_string(),
            "cues".into(),
            "--audio".into(),
            data(wav).display().to_string(),
            "--reference".into(),
            data(tg).display().to_string(),
            "--text".into(),
            text.into(),
            "--json".into(),
        ];
        if let Some(m) = map {
            args.push("--map".into());
            args.push(
                PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                    .join("lexicon/mappings")
                    .join(m)
                    .display()
                    .to_string(),
            );
        }
        let a: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        let o = run(&a);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let frames = v["frames"].as_f64().unwrap();
        n += frames;
        // The same with one search, not adapted to the recording.
        let o = run(&[a.as_slice(), &["--self-adapt", "0"]].concat());
        assert!(o.status.success(), "{}", stderr(&o));
        let one: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let row = one["rows"].as_array().unwrap().last().unwrap().clone();
        assert_eq!(row["from"], "audio only");
        one_search += frames * row["agreement"].as_f64().unwrap();
        for (i, row) in v["rows"].as_array().unwrap().iter().enumerate() {
            eprintln!(
                "{wav}: from {}: {:.1}% ({:.1}% basic)",
                row["from"],
                100.0 * row["agreement"].as_f64().unwrap(),
                100.0 * row["agreement_basic"].as_f64().unwrap()
            );
            totals[i].0 += frames * row["agreement"].as_f64().unwrap();
            totals[i].1 += frames * row["agreement_basic"].as_f64().unwrap();
        }
    }
    let share: Vec<f64> = totals.iter().map(|t| t.0 / n).collect();
    let basic: Vec<f64> = totals.iter().map(|t| t.1 / n).collect();
    eprintln!(
        "all {n} frames: reference alignment {:.1}% ({:.1}% basic), audio and text {:.1}% ({:.1}%), audio only {:.1}% ({:.1}%)",
        share[0] * 100.0,
        basic[0] * 100.0,
        share[1] * 100.0,
        basic[1] * 100.0,
        share[2] * 100.0,
        basic[2] * 100.0
    );
    let one_search = one_search / n;
    eprintln!("audio only with one search: {:.1}%", one_search * 100.0);
    // Measured 85.6%, 76.8% and 73.2%, and 71.7% with one search (66.9% and 68.2% with the
    // best path's frame boundaries for recognised phones; with the phone bigram alone 65.9%
    // and 64.4%; 73.2%, 68.4% and 58.3% before the costs of changing a drawing and the /p b/
    // release; audio only 62.9% with the dictionary's phone bigram); Rhubarb 1.14 scores
    // 46–57% on bobby. In noise the adapted search gains more (below).
    assert!(share[0] > 0.84, "{share:?}");
    assert!(share[1] > 0.75, "{share:?}");
    assert!(share[2] > 0.72, "{share:?}");
    assert!(one_search > 0.705, "{one_search}");
}

/// `wav` with noise mixed in at `snr_db` (a fixed, reproducible noise: half white, half
/// low-passed, like a room's hum and hiss), written to `out`.
fn with_noise(wav: &Path, snr_db: f64, out: &Path) {
    let mut r = hound::WavReader::open(wav).unwrap();
    let spec = r.spec();
    assert_eq!(
        (spec.channels, spec.bits_per_sample),
        (1, 16),
        "{}",
        wav.display()
    );
    let x: Vec<f64> = r.samples::<i16>().map(|s| s.unwrap() as f64).collect();
    let power = x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64;
    let sd = (power / 10f64.powf(snr_db / 10.0)).sqrt();
    // A Gaussian from twelve uniforms of a 64-bit LCG.
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut gauss = || {
        (0..12)
            .map(|_| {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                (state >> 11) as f64 / (1u64 << 53) as f64
            })
            .sum::<f64>()
            - 6.0
    };
    let mut w = hound::WavWriter::create(out, spec).unwrap();
    let mut low = 0.0;
    for v in x {
        low = 0.9 * low + 0.3 * gauss();
        let noise = (0.5 * gauss() + low) * sd / 1.1;
        w.write_sample((v + noise).round().clamp(-32768.0, 32767.0) as i16)
            .unwrap();
    }
    w.finalize().unwrap();
}

/// `eval cues`'s audio-only row for `wav` against the hand alignment `tg` (in `tests/data`,
/// its symbols read with `map`): (frames, agreement).
fn audio_only_agreement(wav: &Path, tg: &str, map: Option<&str>, extra: &[&str]) -> (f64, f64) {
    let (w, r) = (wav.display().to_string(), data(tg).display().to_string());
    let mut args = vec!["eval", "cues", "--audio", &w, "--reference", &r, "--json"];
    if let Some(m) = map {
        args.extend(["--map", m]);
    }
    args.extend(extra);
    let o = run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let row = v["rows"].as_array().unwrap().last().unwrap().clone();
    assert_eq!(row["from"], "audio only");
    (
        v["frames"].as_f64().unwrap(),
        row["agreement"].as_f64().unwrap(),
    )
}

/// The three recordings with their hand alignments and symbol tables.
const RECORDINGS: [(&str, &str, Option<&str>); 3] = [
    ("bobby.wav", "bobby_phones.TextGrid", None),
    ("mary.wav", "mary.TextGrid", Some("ipa")),
    (
        "damon_set_test.wav",
        "damon_set_test.TextGrid",
        Some("sampa"),
    ),
];

#[test]
fn band_limited_recordings_are_heard_from_the_filters_they_have() {
    // The three recordings at telephone (8 kHz) and old game-audio (11.025 kHz) rates: the
    // model's filters above half the rate are estimated from the ones below (src/speech/band.rs).
    for (rate, least) in [(8000, 0.64), (11025, 0.69)] {
        let (mut agree, mut n) = (0.0, 0.0);
        for (wav, tg, map) in RECORDINGS {
            let audio = mouthpiece::speech::audio::read_speech(&data(wav)).unwrap();
            let narrow = mouthpiece::speech::audio::resample(&audio, rate);
            let path = tmp(&format!("{rate}-{wav}"));
            mouthpiece::media::write_wav(&path, &narrow).unwrap();
            let (frames, a) = audio_only_agreement(&path, tg, map, &[]);
            agree += frames * a;
            n += frames;
        }
        let share = agree / n;
        eprintln!("at {rate} Hz, audio only: {:.1}%", 100.0 * share);
        // Measured 65.7% and 70.7% (73.2% at 16 kHz); before, with the resampler's empty top
        // filters read as they were, 56.8% and 58.8%.
        assert!(share > least, "{share} at {rate} Hz");
    }
}

#[test]
fn in_noise_the_search_adapted_to_the_recording_gains_on_the_first() {
    // The three recordings at 20 and 15 dB SNR: the model no longer matches the channel, and
    // the transform estimated from the first search's phones wins back part of it.
    let (mut adapted, mut first, mut n) = (0.0, 0.0, 0.0);
    for (snr_db, (wav, tg, map)) in [20.0, 15.0]
        .into_iter()
        .flat_map(|snr| RECORDINGS.map(|r| (snr, r)))
    {
        let noisy = tmp(&format!("noisy-{snr_db}-{wav}"));
        with_noise(&data(wav), snr_db, &noisy);
        let audio_only =
            |passes: &str| audio_only_agreement(&noisy, tg, map, &["--self-adapt", passes]);
        let (frames, a) = audio_only("1");
        adapted += frames * a;
        first += frames * audio_only("0").1;
        n += frames;
    }
    let (adapted, first) = (adapted / n, first / n);
    eprintln!(
        "at 20 and 15 dB SNR, audio only: {:.1}% adapted, {:.1}% with one search",
        100.0 * adapted,
        100.0 * first
    );
    // Measured 60.0% against 55.4%. On 24 such files a level (four noises each) and on the
    // espeak-ng sets at 20 dB the adapted search gained 0.4–2.5 points (README).
    assert!(adapted > first + 0.005, "{adapted} against {first}");
}

#[test]
fn cues_take_a_users_phone_lm_and_refuse_a_broken_one_by_line() {
    // The shipped tables are rebuilt from that LM: the trigram goes beside `-o`'s bigram.
    let dir = tmp("g2p-tables");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let lm_path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models/en-us/en-us-phone.lm");
    let g2p_bigram = |arpa: &Path| {
        run(&[
            "g2p",
            "bigram",
            "--arpa",
            arpa.to_str().unwrap(),
            "-o",
            dir.join("b.tsv").to_str().unwrap(),
        ])
    };
    let o = g2p_bigram(&lm_path);
    assert!(o.status.success(), "{}", stderr(&o));
    let shipped = |f: &str| {
        std::fs::read(
            PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join("lexicon")
                .join(f),
        )
        .unwrap()
    };
    // The bigram's first line says which file it came from; the rest is the table.
    let table = |b: Vec<u8>| {
        let t = String::from_utf8(b).unwrap();
        t.split_once('\n').unwrap().1.to_string()
    };
    assert!(
        table(std::fs::read(dir.join("b.tsv")).unwrap()) == table(shipped("phone-bigram.tsv")),
        "the bigram differs from lexicon/phone-bigram.tsv"
    );
    assert!(
        std::fs::read(dir.join("phone-trigram.bin")).unwrap() == shipped("phone-trigram.bin"),
        "the trigram differs from lexicon/phone-trigram.bin"
    );
    // A bigram-only LM leaves that trigram table as it was, and says so.
    let bigram_only = dir.join("bigram-only.lm");
    std::fs::write(
        &bigram_only,
        "\\data\\\nngram 1=3\nngram 2=1\n\n\\1-grams:\n-1.0 </s>\n-0.5 AA -0.3\n-0.7 B -0.2\n\n\\2-grams:\n-0.2 B AA\n\n\\end\\\n",
    )
    .unwrap();
    let o = g2p_bigram(&bigram_only);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("has no trigrams"), "{}", stderr(&o));
    assert!(
        std::fs::read(dir.join("phone-trigram.bin")).unwrap() == shipped("phone-trigram.bin"),
        "the trigram table was touched"
    );
    let wav = data("bobby.wav").display().to_string();
    let lm = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models/en-us/en-us-phone.lm");
    let (ours, shipped) = (tmp("lm-own.tsv"), tmp("lm-default.tsv"));
    for (out, extra) in [
        (&ours, vec!["--phone-lm", lm.to_str().unwrap()]),
        (&shipped, vec![]),
    ] {
        let mut args = vec!["cues", wav.as_str(), "-o", out.to_str().unwrap()];
        args.extend(extra);
        let o = run(&args);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    // The shipped tables are that LM's bigram and trigram: the same cues.
    assert_eq!(
        std::fs::read_to_string(&ours).unwrap(),
        std::fs::read_to_string(&shipped).unwrap()
    );
    let bad = tmp("broken.lm");
    std::fs::write(&bad, "\\data\\\nngram 1=2\n\n\\1-grams:\n-0.5 AA\n-x B\n").unwrap();
    let out = tmp("lm-broken.tsv");
    let _ = std::fs::remove_file(&out);
    let o = run(&[
        "cues",
        &wav,
        "--phone-lm",
        bad.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("broken.lm: line 6:") && e.contains("\"-x\""),
        "{e}"
    );
    assert!(!out.exists(), "no cue file after a refused LM");
    // `eval cues` measures a user's LM the same way.
    let tg = data("bobby_phones.TextGrid").display().to_string();
    let eval_cues = |extra: &[&str]| {
        let mut args = vec![
            "eval",
            "cues",
            "--audio",
            &wav,
            "--reference",
            &tg,
            "--json",
        ];
        args.extend(extra);
        run(&args)
    };
    let audio_only = |extra: &[&str]| {
        let o = eval_cues(extra);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v["rows"].as_array().unwrap().last().unwrap()["agreement"].clone()
    };
    assert_eq!(
        audio_only(&["--phone-lm", lm.to_str().unwrap()]),
        audio_only(&[])
    );
    let o = eval_cues(&["--phone-lm", bad.to_str().unwrap()]);
    assert!(
        !o.status.success() && stderr(&o).contains("broken.lm: line 6:"),
        "{}",
        stderr(&o)
    );
}

/// Whether `program` is here (`have`): CI must have it; elsewhere its tests skip.
fn installed(program: &str, have: bool) -> bool {
    if !have {
        assert!(
            std::env::var_os("CI").is_none(),
            "{program} must be installed in CI (.ci/run installs it)"
        );
        eprintln!("SKIP: {program} is not installed");
    }
    have
}

/// Whether the espeak-ng program can be run.
fn have_espeak() -> bool {
    installed(
        "espeak-ng",
        Command::new("espeak-ng").arg("--version").output().is_ok(),
    )
}

/// Twenty everyday sentences for espeak-ng to say.
const ESPEAK_SENTENCES: [&str; 20] = [
    "the quick brown fox jumps over the lazy dog",
    "she sells sea shells by the sea shore",
    "peter piper picked a peck of pickled peppers",
    "we will meet again in the morning",
    "my father bought a blue umbrella",
    "please call me when you arrive at the station",
    "the weather was cold and windy all week",
    "a bottle of water is on the table",
    "he played the violin for many years",
    "they walked through the forest at night",
    "the museum opens at nine every day",
    "good food brings people together",
    "she read the letter twice before answering",
    "the children laughed at the funny clown",
    "our train leaves from platform four",
    "I would like a cup of coffee",
    "the river flows quietly under the bridge",
    "we painted the fence bright yellow",
    "never judge a book by its cover",
    "the doctor told him to rest for a week",
];

#[test]
fn audio_only_cues_follow_a_second_voice_and_do_not_take_speech_for_a_pause() {
    if !have_espeak() {
        return;
    }
    // Each sentence's cues from its audio alone against the cues of its forced alignment.
    let (mut agree, mut n) = (0.0, 0.0);
    for (i, text) in ESPEAK_SENTENCES.iter().enumerate() {
        let wav = tmp(&format!("espeak-{i:02}.wav"));
        let o = Command::new("espeak-ng")
            .arg("-w")
            .arg(&wav)
            .arg(text)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        let reference = tmp(&format!("espeak-{i:02}.TextGrid"));
        let w = wav.display().to_string();
        let r = reference.display().to_string();
        let o = run(&["align", &w, "--text", text, "-o", &r]);
        assert!(o.status.success(), "{}", stderr(&o));
        let o = run(&["eval", "cues", "--audio", &w, "--reference", &r, "--json"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let frames = v["frames"].as_f64().unwrap();
        let rows = v["rows"].as_array().unwrap();
        let audio_only = rows.last().unwrap();
        assert_eq!(audio_only["from"], "audio only");
        agree += frames * audio_only["agreement"].as_f64().unwrap();
        n += frames;
    }
    let share = agree / n;
    eprintln!("espeak-ng, {n} frames: audio only {:.1}%", 100.0 * share);
    // Measured 56.5% (57.2% with the best path's frame boundaries; 55.0% with the phone
    // bigram alone, 51.0% with one search; 38.5% with the dictionary's phone bigram, which
    // let stretches of this voice's speech be recognised as a pause).
    assert!(share > 0.545, "{share}");
}

#[test]
fn progress_json_is_one_object_a_line() {
    let out = tmp("progress.tsv");
    let o = run(&[
        "cues",
        data("mary.wav").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--progress",
        "json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines: Vec<serde_json::Value> = stderr(&o)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{l}: {e}")))
        .collect();
    assert_eq!(lines.first().unwrap()["type"], "start");
    assert_eq!(lines.last().unwrap()["type"], "success");
    let values: Vec<f64> = lines
        .iter()
        .filter(|l| l["type"] == "progress")
        .map(|l| l["value"].as_f64().unwrap())
        .collect();
    assert!(values.windows(2).all(|w| w[1] >= w[0]) && !values.is_empty());
    // A failure is reported the same way.
    let o = run(&[
        "cues",
        tmp("missing.wav").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--progress",
        "json",
    ]);
    assert!(!o.status.success());
    let lines = json_lines(&o);
    let last = lines.last().unwrap();
    assert_eq!(last["type"], "failure");
    assert!(last["reason"].as_str().unwrap().contains("missing.wav"));
    // Rhubarb's flag for the same runs Rhubarb's scripts unchanged.
    let o = run(&[
        "cues",
        data("bobby_phones.TextGrid").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--machineReadable",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines = json_lines(&o);
    assert_eq!(lines.first().unwrap()["type"], "start");
    assert_eq!(lines.last().unwrap()["type"], "success");
}

/// Every line of a run's stderr as JSON (a line that is not JSON fails the test).
fn json_lines(o: &std::process::Output) -> Vec<serde_json::Value> {
    stderr(o)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not JSON: {l}: {e}")))
        .collect()
}

#[test]
fn with_progress_json_warnings_notes_and_other_commands_speak_json_too() {
    // A wrong transcript with a word the dictionary lacks, and a flag the format ignores:
    // a warning and two notes, each a `log` line.
    let out = tmp("warned.tsv");
    let o = run(&[
        "cues",
        data("bobby.wav").to_str().unwrap(),
        "--text",
        "mary rolled the barrel zorblax",
        "--fps",
        "30",
        "-o",
        out.to_str().unwrap(),
        "--progress",
        "json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines = json_lines(&o);
    let logs: Vec<&serde_json::Value> = lines.iter().filter(|l| l["type"] == "log").collect();
    assert!(
        logs.iter().any(|l| l["level"] == "warning"
            && l["message"]
                .as_str()
                .unwrap()
                .contains("explains the audio poorly")),
        "{logs:?}"
    );
    assert!(
        logs.iter()
            .any(|l| l["level"] == "note" && l["message"].as_str().unwrap().contains("zorblax")),
        "{logs:?}"
    );
    assert!(logs
        .iter()
        .any(|l| l["message"].as_str().unwrap().contains("--fps")));
    // --self-adapt with a transcript is noted as ignored.
    let o = run(&[
        "cues",
        data("bobby.wav").to_str().unwrap(),
        "--text",
        "bobby ripped the ledger",
        "--self-adapt",
        "2",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("note: --self-adapt only affects recognition"),
        "{}",
        stderr(&o)
    );
    // `align` takes it as well: start, steps, success; and a failure is its JSON line alone.
    let grid = tmp("progress.TextGrid");
    let o = run(&[
        "align",
        data("mary.wav").to_str().unwrap(),
        "--text",
        "mary rolled the barrel",
        "-o",
        grid.to_str().unwrap(),
        "--progress",
        "json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines = json_lines(&o);
    assert_eq!(lines[0]["type"], "start");
    assert_eq!(lines[0]["command"], "align");
    assert!(lines.iter().any(|l| l["type"] == "progress"));
    assert_eq!(lines.last().unwrap()["type"], "success");
    let o = run(&[
        "align",
        tmp("missing.wav").to_str().unwrap(),
        "--text",
        "hello",
        "-o",
        grid.to_str().unwrap(),
        "--progress",
        "json",
    ]);
    assert!(!o.status.success());
    assert_eq!(json_lines(&o).last().unwrap()["type"], "failure");
    // Before the command too, and for a command whose report is text on stderr: nothing but
    // JSON there, and the command named as parsed.
    let o = run(&[
        "--progress",
        "json",
        "eval",
        "cues",
        "--audio",
        data("bobby.wav").to_str().unwrap(),
        "--reference",
        data("bobby_phones.TextGrid").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines = json_lines(&o);
    assert_eq!(lines[0]["command"], "eval cues");
    assert_eq!(lines.last().unwrap()["type"], "success");
    // A value it does not know is refused.
    let o = run(&["cues", "x.wav", "-o", "x.tsv", "--progress", "loud"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--progress"), "{}", stderr(&o));
}

#[test]
fn audio_too_short_for_a_phone_is_a_rest_cue() {
    let wav = tmp("twenty-ms.wav");
    let tone: Vec<f32> = (0..320)
        .map(|i| 0.3 * (i as f32 * 2.0 * std::f32::consts::PI * 300.0 / 16_000.0).sin())
        .collect();
    mouthpiece::media::write_wav(
        &wav,
        &mouthpiece::media::Audio {
            sample_rate: 16_000,
            samples: tone,
        },
    )
    .unwrap();
    let out = tmp("twenty-ms.tsv");
    let o = run(&["cues", wav.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let cues = std::fs::read_to_string(&out).unwrap();
    assert!(cues.lines().all(|l| l.ends_with("\tX")), "{cues}");
}

#[test]
fn digital_silence_without_text_is_one_rest_cue_and_a_frame_rate_for_tsv_is_noted() {
    let wav = tmp("silence.wav");
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: 16000,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut w = hound::WavWriter::create(&wav, spec).unwrap();
    for _ in 0..24000 {
        w.write_sample(0i16).unwrap();
    }
    w.finalize().unwrap();
    let out = tmp("silence.json");
    let o = run(&[
        "cues",
        wav.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--fps",
        "30",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--fps only affects a .dat"),
        "{}",
        stderr(&o)
    );
    let (duration, cues) = read_back(&out);
    assert!((duration - 1.5).abs() < 1e-9, "{duration}");
    assert_eq!(cues, vec![(0.0, 1.5, "X".to_string())]);
    // With a transcript, silence is still refused: there is nothing to align it to.
    let o = run(&[
        "cues",
        wav.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--text",
        "hello",
    ]);
    assert!(
        !o.status.success() && stderr(&o).contains("silent"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn bad_cue_requests_are_refused_clearly() {
    let wav = data("bobby.wav");
    for (args, want) in [
        (vec!["-o", "x.mp3"], "unknown cue format"),
        (vec!["-o", "x.dat", "--fps", "12"], "24 to 100"),
        (
            vec!["-o", "x.tsv", "--extended-shapes", "GQ"],
            "not a mouth shape",
        ),
        (vec!["-o", "x.tsv", "--text", "  "], "empty"),
    ] {
        let mut a = vec!["cues", wav.to_str().unwrap()];
        let out;
        let mut args = args.clone();
        if args[0] == "-o" {
            out = tmp(args[1]).display().to_string();
            args[1] = &out;
        }
        a.extend(args);
        let o = run(&a);
        assert!(!o.status.success(), "{want}");
        assert!(stderr(&o).contains(want), "{want}: {}", stderr(&o));
    }
}

#[test]
fn say_speaks_with_espeak_when_it_is_installed() {
    if !have_espeak() {
        return;
    }
    // A small model: the built-in talker, few images.
    let model = tmp("say-espeak.mpce");
    if !model.exists() {
        let o = run(&[
            "train",
            "builtin:8",
            "-o",
            model.to_str().unwrap(),
            "--max-images",
            "150",
            "--pixels",
            "1500",
            "--no-adapt-voice",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let out = tmp("espeak.y4m");
    let labels = tmp("espeak.lab");
    let o = run(&[
        "say",
        model.to_str().unwrap(),
        "Bring the map to the meeting.",
        "--voice",
        "espeak:en-us",
        "-o",
        out.to_str().unwrap(),
        "--labels",
        labels.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["voice"], "espeak:en-us");
    // The video lasts as long as the speech, to the frame.
    let wav = out.with_extension("wav");
    let audio = mouthpiece::media::read_wav(&wav).unwrap();
    let frames = v["frames"].as_f64().unwrap();
    assert!(
        (frames / 25.0 - audio.duration_s()).abs() <= 0.5 / 25.0 + 1e-9,
        "{v}"
    );
    // The face says every word's phones, in order.
    let al = mouthpiece::phonetics::read_labels(&labels, &Default::default()).unwrap();
    let core: Vec<&str> = al
        .segments
        .iter()
        .filter(|s| !s.phone.is_silence())
        .map(|s| s.phone.name())
        .collect();
    assert_eq!(core[..4], ["b", "r", "ih", "ng"], "{core:?}");
}

#[test]
fn wav_encodings_the_built_in_reader_lacks_are_read_through_ffmpeg() {
    if !installed("ffmpeg", mouthpiece::media::ffmpeg_available()) {
        return;
    }
    let reference = tmp("pcm.tsv");
    let mary = data("mary.wav");
    let o = run(&[
        "cues",
        mary.to_str().unwrap(),
        "-o",
        reference.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let expected = std::fs::read_to_string(&reference).unwrap();
    // µ-law and MS ADPCM (which the built-in reader refuses), 64-bit float (which it cannot
    // hold): each read through ffmpeg; 64-bit float is lossless, so its cues are the same.
    for (codec, lossless) in [
        ("pcm_mulaw", false),
        ("adpcm_ms", false),
        ("pcm_f64le", true),
    ] {
        let wav = tmp(&format!("{codec}.wav"));
        let f = Command::new("ffmpeg")
            .args(["-loglevel", "error", "-y", "-i"])
            .arg(&mary)
            .args(["-c:a", codec])
            .arg(&wav)
            .output()
            .unwrap();
        assert!(f.status.success(), "{}", stderr(&f));
        let out = tmp(&format!("{codec}.tsv"));
        let o = run(&["cues", wav.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        assert!(o.status.success(), "{codec}: {}", stderr(&o));
        let cues = std::fs::read_to_string(&out).unwrap();
        assert!(cues.trim_end().ends_with('X'), "{codec}: {cues}");
        if lossless {
            assert_eq!(cues, expected, "{codec}");
        }
    }
    // Text named .wav: neither reads it, and the error says so, naming the file.
    let text = tmp("words.wav");
    std::fs::write(&text, "hello, not a sound\n").unwrap();
    let out = tmp("words.tsv");
    let o = run(&["cues", text.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("words.wav") && e.contains("ffmpeg"), "{e}");
    assert!(!out.exists());
}

#[test]
fn a_textgrid_of_words_alone_is_said_to_give_estimated_phones() {
    // bobby_words.TextGrid has a words tier and no phones: the cues come from the
    // dictionary's phones timed within each word, which the user is told; the phone tier's
    // file gets no such note.
    let out = tmp("words-only.tsv");
    let words = data("bobby_words.TextGrid").display().to_string();
    let o = run(&["cues", &words, "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("no phone tier, only the words of tier \"word\""),
        "{}",
        stderr(&o)
    );
    let phones = data("bobby_phones.TextGrid").display().to_string();
    let o = run(&["cues", &phones, "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("no phone tier"), "{}", stderr(&o));
}
