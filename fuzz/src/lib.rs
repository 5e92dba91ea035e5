//! The bodies of mouthpiece's fuzz targets, one function a reader. Each takes arbitrary bytes,
//! feeds them to the reader through its public entry point, and checks what a reader promises:
//! no panic, and whatever it accepts is sane (finite times within a day, finite samples,
//! finite decoded parameters). `fuzz_targets/NAME.rs` calls `NAME` under libFuzzer;
//! `tests/fuzz_corpora.rs` in the main crate includes this file and replays every file of
//! `fuzz/corpus/NAME/` through the same function, so `cargo test` runs the corpora.

use mouthpiece::codec::{self, CodecContext};
use mouthpiece::corpus::disk::parse_manifest;
use mouthpiece::corpus::PathPolicy;
use mouthpiece::eval::{ApiRequest, RequestHandler};
use mouthpiece::geometry::pts::parse_pts;
use mouthpiece::media::{parse_wav, parse_y4m};
use mouthpiece::model::AppearanceModel;
use mouthpiece::phonetics::labels::{parse_labels, LabelFormat, MAX_TIME_S};
use mouthpiece::phonetics::phone_lm::PhoneLm;
use mouthpiece::phonetics::{Alignment, LabelOptions};
use mouthpiece::speech::segment::{merge_overlapping, parse_srt_noting};
use mouthpiece::speech::sphinx::{read_gauden, read_sendump, read_tmat, FeatParams, Mdef};
use std::path::Path;

/// Every target by name, as `fuzz/corpus/NAME/` and `fuzz_targets/NAME.rs` are named.
pub const TARGETS: &[(&str, fn(&[u8]))] = &[
    ("pts", pts),
    ("textgrid", textgrid),
    ("lab", lab),
    ("mlf", mlf),
    ("csv", csv),
    ("json", json),
    ("wav", wav),
    ("y4m", y4m),
    ("corpus_json", corpus_json),
    ("model", model),
    ("stream", stream),
    ("server", server),
    ("sphinx_mdef", sphinx_mdef),
    ("sphinx_params", sphinx_params),
    ("sphinx_gauden", sphinx_gauden),
    ("sphinx_tmat", sphinx_tmat),
    ("sphinx_sendump", sphinx_sendump),
    ("srt", srt),
    ("phone_lm", phone_lm),
];

/// The model fingerprint the stream seeds were encoded for.
pub const STREAM_FINGERPRINT: u64 = 0x00C0_FFEE_1234_5678;
/// Modes of the stream seeds.
pub const STREAM_MODES: usize = 14;

/// `.pts` text, with and without the 68-point requirement.
pub fn pts(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    for expected in [Some(68), None] {
        if let Ok(s) = parse_pts(&text, "fuzz.pts", expected) {
            assert!(s.points.iter().all(|p| p.x.is_finite() && p.y.is_finite()));
        }
    }
}

/// What every label reader promises of an alignment it accepts.
fn check_alignment(a: &Alignment) {
    let mut prev = f64::NEG_INFINITY;
    for s in &a.segments {
        assert!(s.start_s.is_finite() && s.end_s.is_finite(), "{s:?}");
        assert!(
            s.start_s.abs() <= MAX_TIME_S && s.end_s.abs() <= MAX_TIME_S,
            "{s:?}"
        );
        assert!(s.end_s >= s.start_s && s.start_s >= prev - 1e-6, "{s:?}");
        prev = s.end_s;
    }
    for w in &a.words {
        assert!(w.first_segment < w.end_segment && w.end_segment <= a.segments.len());
    }
    // What animate asks next must be computable.
    let _ = a.n_frames(25.0);
}

fn labels(data: &[u8], format: LabelFormat) {
    if let Ok(a) = parse_labels(data, format, "fuzz", &LabelOptions::default()) {
        check_alignment(&a);
    }
}

/// Praat TextGrids (long and short form, UTF-8 or UTF-16).
pub fn textgrid(data: &[u8]) {
    labels(data, LabelFormat::TextGrid)
}

/// HTK `.lab` files.
pub fn lab(data: &[u8]) {
    labels(data, LabelFormat::Lab)
}

/// HTK master label files.
pub fn mlf(data: &[u8]) {
    labels(data, LabelFormat::Mlf)
}

/// `start_s,end_s,phone` CSV alignments.
pub fn csv(data: &[u8]) {
    labels(data, LabelFormat::Csv)
}

/// JSON alignments.
pub fn json(data: &[u8]) {
    labels(data, LabelFormat::Json)
}

/// WAV files.
pub fn wav(data: &[u8]) {
    if let Ok(a) = parse_wav(data, "fuzz.wav") {
        assert!(a.samples.len() <= data.len());
    }
}

/// Y4M videos.
pub fn y4m(data: &[u8]) {
    if let Ok(v) = parse_y4m(data, "fuzz.y4m") {
        if let Some(f) = v.frames.first() {
            assert!(v.frames.iter().all(|g| g.dimensions() == f.dimensions()));
        }
    }
}

/// `corpus.json` manifests (the checks that need no files).
pub fn corpus_json(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    if let Ok(m) = parse_manifest(&text, Path::new("corpus.json"), PathPolicy::Inside) {
        assert!(m.frame_rate.is_finite() && m.frame_rate > 0.0);
        for s in &m.sentences {
            assert!(!s.id.contains('/'));
            let climbs = |p: &str| {
                Path::new(p).is_absolute()
                    || Path::new(p)
                        .components()
                        .any(|c| matches!(c, std::path::Component::ParentDir))
            };
            assert!(!climbs(&s.frames) && !climbs(&s.landmarks), "{s:?}");
        }
    }
}

/// Model files (the container and the appearance model section).
pub fn model(data: &[u8]) {
    if let Ok(m) = AppearanceModel::from_bytes(data, "fuzz.model") {
        let info = m.info();
        assert!(m.frame_rate().is_finite() && m.frame_rate() > 0.0);
        let _ = info;
    }
}

/// Face streams (`.mpfs`), decoded for a model of [`STREAM_MODES`] modes.
pub fn stream(data: &[u8]) {
    let sd = codec::synthetic::mode_sd(STREAM_MODES);
    let ctx = CodecContext {
        mode_sd: &sd,
        fingerprint: STREAM_FINGERPRINT,
        fps: 25.0,
    };
    if let Ok(d) = codec::decode(data, &ctx) {
        for f in &d.params.frames {
            assert!(f.c.iter().all(|v| v.is_finite()));
            assert!(f.pose.to_array().iter().all(|v| v.is_finite()));
        }
    }
}

/// The equivalence-test server's request handler, on a small plan written once to a
/// temporary folder. The input is `METHOD\nURL\nName: value\n…\n\nBODY`; a token header of
/// `TOKEN` is replaced by the session's token so matches reach the results file.
pub fn server(data: &[u8]) {
    use std::sync::OnceLock;
    static HANDLER: OnceLock<RequestHandler> = OnceLock::new();
    let h = HANDLER.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("mp-fuzz-server-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let frames: Vec<image::RgbImage> = (0..4)
            .map(|k| {
                image::RgbImage::from_fn(16, 16, |x, y| {
                    image::Rgb([(x * 9 + k) as u8, (y * 7) as u8, 90])
                })
            })
            .collect();
        let tests = vec![mouthpiece::eval::PlanVideo {
            model: "t3".into(),
            frames: frames.clone(),
        }];
        mouthpiece::eval::write_plan(
            &dir,
            &frames,
            25.0,
            &tests,
            mouthpiece::eval::Method::GaussianBlur,
            &[0.0, 7.5, 15.0],
            2,
            9,
        )
        .unwrap();
        RequestHandler::new(&dir.join("plan.json"), 8123, &dir.join("results.csv")).unwrap()
    });
    let text = String::from_utf8_lossy(data);
    let (head, body) = text.split_once("\n\n").unwrap_or((&text, ""));
    let mut lines = head.lines();
    let method = lines.next().unwrap_or("GET");
    let url = lines.next().unwrap_or("/");
    let (mut host, mut origin, mut token) = (None, None, None);
    for l in lines {
        let Some((k, v)) = l.split_once(':') else {
            continue;
        };
        let v = v.trim();
        match k.trim().to_ascii_lowercase().as_str() {
            "host" => host = Some(v),
            "origin" => origin = Some(v),
            "x-mouthpiece-token" => token = Some(if v == "TOKEN" { h.token() } else { v }),
            _ => {}
        }
    }
    let reply = h.handle(&ApiRequest {
        method,
        url,
        host,
        origin,
        token,
        body: body.as_bytes(),
    });
    assert!((200..600).contains(&reply.status));
    if reply.status == 200 && method == "POST" {
        assert_eq!(token, Some(h.token()));
    }
}

/// Sphinx `mdef` text.
pub fn sphinx_mdef(data: &[u8]) {
    let _ = Mdef::parse(data.to_vec(), "fuzz/mdef");
}

/// Sphinx `feat.params` text.
pub fn sphinx_params(data: &[u8]) {
    let _ = FeatParams::parse(&String::from_utf8_lossy(data), "fuzz/feat.params");
}

/// Sphinx `means`/`variances` (s3 binary Gaussians).
pub fn sphinx_gauden(data: &[u8]) {
    let _ = read_gauden(data, "fuzz/means");
}

/// Sphinx `transition_matrices`.
pub fn sphinx_tmat(data: &[u8]) {
    let _ = read_tmat(data, "fuzz/transition_matrices");
}

/// A phone LM: ARPA text (a first byte of `A`), else a binary trigram table read against
/// the shipped LM's phones. What is accepted holds ln probabilities (no NaN, none above 0),
/// every row of the full length.
pub fn phone_lm(data: &[u8]) {
    let Some((&kind, rest)) = data.split_first() else {
        return;
    };
    let check_rows = |t: &[f32], n: usize| {
        for row in t.chunks(n) {
            assert!(row.iter().all(|v| !v.is_nan() && *v <= 0.0));
        }
    };
    if kind == b'A' {
        let Ok(text) = std::str::from_utf8(rest) else {
            return;
        };
        if let Ok(lm) = PhoneLm::from_arpa(text, "fuzz.lm") {
            let n = lm.phones.len();
            assert!(lm.log_prob.iter().all(|r| r.len() == n));
            if let Some(t) = &lm.trigram {
                assert_eq!(t.len(), n * n * n);
                check_rows(t, n);
            }
        }
    } else {
        let lm = PhoneLm::builtin();
        if let Ok(t) = lm.read_trigram(rest, "fuzz.bin") {
            check_rows(&t, lm.phones.len());
        }
    }
}

/// Sphinx `sendump`; the first three bytes choose the streams, densities and senones it is
/// read for.
pub fn sphinx_sendump(data: &[u8]) {
    if data.len() < 3 {
        return;
    }
    let n_stream = 1 + data[0] as usize % 4;
    let n_density = 1 + data[1] as usize % 256;
    let n_sen = 1 + data[2] as usize * 8;
    let _ = read_sendump(
        data[3..].to_vec().into(),
        "fuzz/sendump",
        n_stream,
        n_density,
        n_sen,
    );
}

/// SubRip subtitles (`corpus build --subtitles`): accepted cues have text and finite times
/// that do not run backwards, and merging the overlapping ones leaves cues in time order,
/// not overlapping, with every cue's time inside one of them.
pub fn srt(data: &[u8]) {
    let Ok((cues, _)) = parse_srt_noting(&String::from_utf8_lossy(data), "fuzz.srt") else {
        return;
    };
    for c in &cues {
        assert!(
            c.start_s.is_finite() && c.end_s.is_finite() && c.start_s <= c.end_s,
            "{c:?}"
        );
        assert!(!c.text.trim().is_empty(), "{c:?}");
    }
    let (merged, _) = merge_overlapping(&cues);
    assert!(
        merged.windows(2).all(|w| w[0].end_s <= w[1].start_s),
        "{merged:?}"
    );
    for c in &cues {
        assert!(
            merged
                .iter()
                .any(|m| m.start_s <= c.start_s && c.end_s <= m.end_s),
            "{c:?} in no merged cue"
        );
    }
}
