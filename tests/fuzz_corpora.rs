//! The fuzz targets' corpora replayed as ordinary tests: every file of `fuzz/corpus/NAME/`
//! goes through the same function `cargo fuzz run NAME` fuzzes (`fuzz/src/lib.rs`, included
//! here), so CI replays the interesting inputs the fuzzers found and the seeds they grew from.
//! `cargo test --test fuzz_corpora -- --ignored write_seed_corpora` rewrites the seeds.

#[path = "../fuzz/src/lib.rs"]
#[allow(dead_code)]
mod targets;

use std::path::{Path, PathBuf};

fn corpus_dir(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/corpus")
        .join(name)
}

#[test]
fn every_corpus_file_replays_through_its_target_without_a_panic() {
    let mut total = 0;
    for (name, target) in targets::TARGETS {
        let dir = corpus_dir(name);
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e} (every target keeps a corpus)", dir.display()))
            .map(|e| e.unwrap().path())
            .filter(|p| p.is_file())
            .collect();
        files.sort();
        assert!(!files.is_empty(), "{}: no corpus files", dir.display());
        for f in &files {
            let bytes = std::fs::read(f).unwrap();
            if std::panic::catch_unwind(|| target(&bytes)).is_err() {
                panic!("fuzz target {name} panicked on {}", f.display());
            }
        }
        total += files.len();
    }
    eprintln!(
        "replayed {total} corpus files through {} targets",
        targets::TARGETS.len()
    );
}

fn put(name: &str, file: &str, bytes: &[u8]) {
    let dir = corpus_dir(name);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(file), bytes).unwrap();
}

fn copy(name: &str, from: &str) {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join(from);
    let file = format!("seed-{}", src.file_name().unwrap().to_string_lossy());
    put(name, &file, &std::fs::read(&src).unwrap());
}

fn head(name: &str, from: &str, n: usize) {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join(from);
    let bytes = std::fs::read(&src).unwrap();
    let file = format!("seed-head-{}", src.file_name().unwrap().to_string_lossy());
    put(name, &file, &bytes[..n.min(bytes.len())]);
}

/// Writes the seed inputs of every target (real files of the repository, small generated
/// files, and the hostile inputs of issue #16).
#[test]
#[ignore]
fn write_seed_corpora() {
    use mouthpiece::geometry::pts::to_pts_string;
    use mouthpiece::geometry::Shape;
    // .pts
    copy("pts", "tests/data/takeo.pts");
    put(
        "pts",
        "seed-1e300.pts",
        b"version: 1\nn_points: 2\n{\n1e300 2\n3 4\n}\n",
    );
    put("pts", "seed-unclosed.pts", b"n_points: 68\n{\n1 2\n");
    let same = format!("n_points: 68\n{{\n{}}}\n", "5 5\n".repeat(68));
    put("pts", "seed-equal-points.pts", same.as_bytes());
    let ring = Shape::from_xy(
        &(0..68)
            .map(|i| (i as f64, (i * i) as f64 / 9.0))
            .collect::<Vec<_>>(),
    );
    put("pts", "seed-ring.pts", to_pts_string(&ring).as_bytes());
    // Label files.
    for f in [
        "tests/data/real-speech/bobby_phones.TextGrid",
        "tests/data/real-speech/bobby_words.TextGrid",
        "tests/data/bobby-phones-arpabet.TextGrid",
    ] {
        copy("textgrid", f);
    }
    put(
        "textgrid",
        "seed-inf.TextGrid",
        b"File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n0\n1e999\n<exists>\n1\n\"IntervalTier\"\n\"phones\"\n0\n1e999\n1\n0\n0.5\n\"AA\"\n",
    );
    for f in
        std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/htk")).unwrap()
    {
        let p = f.unwrap().path();
        let rel = p
            .strip_prefix(env!("CARGO_MANIFEST_DIR"))
            .unwrap()
            .to_str()
            .unwrap()
            .to_string();
        match p.extension().and_then(|e| e.to_str()) {
            Some("lab") => copy("lab", &rel),
            Some("mlf") => copy("mlf", &rel),
            _ => {}
        }
    }
    put("lab", "seed-i64max.lab", b"0 9223372036854775807 aa\n");
    put("lab", "seed-quote.lab", b"0 5000000 \"aa\n");
    put("lab", "seed-inf.lab", b"0 1e999 aa\n");
    put(
        "mlf",
        "seed-1e308.mlf",
        b"#!MLF!#\n\"*/a.lab\"\n0 1e308 aa\n.\n",
    );
    put(
        "csv",
        "seed-good.csv",
        b"start_s,end_s,phone\n0,0.2,sil\n0.2,0.35,HH\n0.35,0.5,AH0\n",
    );
    put("csv", "seed-inf.csv", b"0,inf,AA\n");
    put(
        "csv",
        "seed-nophone.csv",
        b"start_s,end_s,phone\n0,0.5,AA\n0.5,1.0\n",
    );
    put("json", "seed-good.json", br#"{"segments":[{"phone":"sil","start_s":0,"end_s":0.2},{"phone":"AA","start_s":0.2,"end_s":0.4}],"words":[{"text":"ah","first_segment":1,"end_segment":2}]}"#);
    put(
        "json",
        "seed-1e308.json",
        br#"{"segments": [{"phone": "AA", "start_s": 0, "end_s": 1e308}]}"#,
    );
    // WAV and Y4M.
    let tmp = std::env::temp_dir().join(format!("mp-seeds-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let audio = mouthpiece::media::Audio {
        sample_rate: 16_000,
        samples: (0..64).map(|i| (i as f32 * 0.3).sin() * 0.5).collect(),
    };
    mouthpiece::media::write_wav(&tmp.join("a.wav"), &audio).unwrap();
    put(
        "wav",
        "seed-tiny.wav",
        &std::fs::read(tmp.join("a.wav")).unwrap(),
    );
    let mut lying = std::fs::read(tmp.join("a.wav")).unwrap();
    lying[40..44].copy_from_slice(&u32::MAX.to_le_bytes());
    put("wav", "seed-claims-4gb.wav", &lying);
    let frames: Vec<image::RgbImage> = (0..2)
        .map(|k| {
            image::RgbImage::from_fn(8, 6, |x, y| {
                image::Rgb([(x * 30) as u8, (y * 40) as u8, 100 * k])
            })
        })
        .collect();
    put(
        "y4m",
        "seed-2x8x6.y4m",
        &mouthpiece::media::y4m_bytes(&frames, 25.0),
    );
    put(
        "y4m",
        "seed-huge-size.y4m",
        b"YUV4MPEG2 W99999999 H99999999 F25:1 Ip A1:1 C444\nFRAME\n\x10\x10",
    );
    // corpus.json
    put("corpus_json", "seed-good.json", br#"{"frame_rate":25.0,"width":48,"height":48,"sentences":[{"id":"clip","frames":"frames/clip","landmarks":"landmarks/clip","alignment":"labels/clip.lab","split":"test","flagged_frames":[1]}]}"#);
    put("corpus_json", "seed-typo.json", br#"{"frame_rate":25.0,"width":48,"height":48,"sentences":[{"id":"clip","frames":"f","landmarks":"l","alignmnet":"a.lab"}]}"#);
    put("corpus_json", "seed-escape.json", br#"{"frame_rate":25.0,"width":48,"height":48,"sentences":[{"id":"../escaped","frames":"/etc","landmarks":"../../l"}]}"#);
    // A small model file.
    let corpus =
        mouthpiece::corpus::synth::BuiltinCorpus::new(mouthpiece::corpus::synth::TalkerConfig {
            sentences: 3,
            seed: 7,
            width: 64,
            height: 48,
            ..Default::default()
        });
    let m = mouthpiece::model::AppearanceModel::train(
        &corpus,
        &mouthpiece::model::TrainOptions {
            pixels: Some(120),
            ..Default::default()
        },
    )
    .unwrap();
    m.save(&tmp.join("m.model")).unwrap();
    put(
        "model",
        "seed-small.model",
        &std::fs::read(tmp.join("m.model")).unwrap(),
    );
    put("model", "seed-magic-only", b"MPCE\x01\x00\x00\x00");
    // Face streams.
    let sd = mouthpiece::codec::synthetic::mode_sd(targets::STREAM_MODES);
    let ctx = mouthpiece::codec::CodecContext {
        mode_sd: &sd,
        fingerprint: targets::STREAM_FINGERPRINT,
        fps: 25.0,
    };
    let track = mouthpiece::codec::synthetic::track("s", 12, &sd, 25.0, 3);
    for mode in ["float32", "paper1", "paper2", "rd:1.0"] {
        let mode: mouthpiece::codec::Mode = mode.parse().unwrap();
        let bytes = mouthpiece::codec::encode(&track, &ctx, &mode)
            .unwrap()
            .bytes;
        put(
            "stream",
            &format!(
                "seed-{}.mpfs",
                mode.to_string().replace([':', '.', ' '], "_")
            ),
            &bytes,
        );
    }
    // The server.
    put("server", "seed-page", b"GET\n/\nHost: 127.0.0.1:8123\n\n");
    put(
        "server",
        "seed-trials",
        b"GET\n/api/trials?viewer=ann\nHost: localhost:8123\n\n",
    );
    put("server", "seed-match", b"POST\n/api/match\nHost: 127.0.0.1:8123\nOrigin: http://127.0.0.1:8123\nX-Mouthpiece-Token: TOKEN\n\n{\"viewer\":\"ann\",\"trial\":0,\"model\":\"t3\",\"level\":7.5,\"response_s\":4.0}");
    put("server", "seed-forged", b"POST\n/api/match\nHost: 127.0.0.1:8123\nOrigin: http://evil.example\n\n{\"viewer\":\"eve\",\"trial\":0,\"model\":\"t3\",\"level\":7.5,\"response_s\":4.0}");
    put(
        "server",
        "seed-sheet",
        b"GET\n/sheets/../plan.json\nHost: 127.0.0.1:8123\n\n",
    );
    // Sphinx readers: the shipped small files, and the heads of the large ones.
    copy("sphinx_params", "models/en-us/feat.params");
    copy("sphinx_tmat", "models/en-us/transition_matrices");
    head("sphinx_mdef", "models/en-us/mdef", 3000);
    put("sphinx_mdef", "seed-tiny-mdef", b"0.3\n1 n_base\n0 n_tri\n3 n_state_map\n2 n_tied_state\n2 n_tied_ci_state\n1 n_tied_tmat\n#\nSIL - - - filler 0 0 1 N\n");
    head("sphinx_gauden", "models/en-us/means", 2000);
    head("sphinx_gauden", "models/en-us/variances", 600);
    let mut sendump = vec![0u8, 3, 1];
    sendump.extend_from_slice(
        &std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("models/en-us/sendump")).unwrap()
            [..2000],
    );
    put("sphinx_sendump", "seed-head-sendump", &sendump);
    // Phone LMs: the head of the shipped ARPA file and a whole tiny one with trigrams, and
    // the head of the shipped trigram table.
    let arpa =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("models/en-us/en-us-phone.lm"))
            .unwrap();
    put(
        "phone_lm",
        "seed-head-arpa",
        &[b"A", &arpa[..3000]].concat(),
    );
    put("phone_lm", "seed-tiny-trigram-arpa", b"A\\data\\\nngram 1=3\nngram 2=1\nngram 3=1\n\n\\1-grams:\n-1.0 </s>\n-0.5 AA -0.3\n-0.7 B -0.2\n\n\\2-grams:\n-0.2 B AA -0.25\n\n\\3-grams:\n-0.1 B AA B\n\n\\end\\\n");
    let table =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("lexicon/phone-trigram.bin"))
            .unwrap();
    put(
        "phone_lm",
        "seed-head-trigram-table",
        &[b"T", &table[..4000]].concat(),
    );
    let _ = std::fs::remove_dir_all(&tmp);
}
