//! Issue #15, "Bounds": every count a reader takes from a file is checked against what the
//! rest of the input can justify before anything is allocated for it. Each test crafts a
//! small input that claims a huge count and checks that it is refused with a message naming
//! the file and the claim, in a process whose address space is limited (`RLIMIT_AS`), so a
//! reader that allocated for the claim would die of it (an abort, not exit code 1 or 2).
//! The same command on a valid small input passes under the same limit.
//!
//! Readers only the library reaches (Sphinx `mdef`, the g2p section, phone streams) run in a
//! copy of this test binary started with the limit (`in_limited_child`).

use mouthpiece::container::Container;
use mouthpiece::model::{AppearanceModel, TrainOptions};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The address space the `mouthpiece` processes get: enough for the commands on small
/// inputs (rayon's threads included), far below what the claims below would need.
const CLI_LIMIT: u64 = 1 << 30;
/// The address space of a child test process (one test thread, no rayon work).
const CHILD_LIMIT: u64 = 128 << 20;

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("mp-bounds");
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn limit_address_space(cmd: &mut Command, bytes: u64) {
    // A panic's backtrace cannot be symbolised in so little memory: with RUST_BACKTRACE set
    // (as CI may set it) the failing process hung there ("memory allocation of 80 bytes
    // failed") instead of failing.
    cmd.env("RUST_BACKTRACE", "0")
        .env("RUST_LIB_BACKTRACE", "0");
    // SAFETY: setrlimit is async-signal-safe; nothing else runs between fork and exec.
    unsafe {
        cmd.pre_exec(move || {
            let r = libc::rlimit {
                rlim_cur: bytes as libc::rlim_t,
                rlim_max: bytes as libc::rlim_t,
            };
            if libc::setrlimit(libc::RLIMIT_AS, &r) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
}

/// Runs `mouthpiece ARGS` under [`CLI_LIMIT`]: its exit code (`None` if a signal ended it)
/// and standard error.
fn mp_limited(args: &[&str]) -> (Option<i32>, String) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_mouthpiece"));
    cmd.args(args);
    limit_address_space(&mut cmd, CLI_LIMIT);
    let out = cmd.output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `mouthpiece ARGS` passes under the limit.
fn passes(args: &[&str]) {
    let (code, err) = mp_limited(args);
    assert_eq!(code, Some(0), "mouthpiece {args:?} under the limit: {err}");
}

/// `mouthpiece ARGS` is refused under the limit with an error (exit 1 or 2, not a signal or
/// a panic) whose text holds every one of `needles`.
fn refused(args: &[&str], needles: &[&str]) -> String {
    let (code, err) = mp_limited(args);
    assert!(
        matches!(code, Some(1 | 2)),
        "mouthpiece {args:?} ended with {code:?} (expected a refusal, exit 1 or 2): {err}"
    );
    for n in needles {
        assert!(err.contains(n), "mouthpiece {args:?}: {n:?} not in {err}");
    }
    err
}

/// Runs `body` in a copy of this test binary (test `name`) limited to [`CHILD_LIMIT`], and
/// fails unless it passed there. Inside that copy, runs `body` itself.
fn in_limited_child(name: &str, body: impl FnOnce()) {
    if std::env::var_os("MP_BOUNDS_CHILD").is_some() {
        body();
        return;
    }
    let mut cmd = Command::new(std::env::current_exe().unwrap());
    cmd.args([name, "--exact", "--nocapture", "--test-threads=1"])
        .env("MP_BOUNDS_CHILD", "1");
    limit_address_space(&mut cmd, CHILD_LIMIT);
    let out = cmd.output().unwrap();
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "{name} under a {CHILD_LIMIT}-byte address space: {:?}\n{text}",
        out.status
    );
    assert!(
        text.contains("1 passed"),
        "{name} did not run in the child:\n{text}"
    );
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Checks that the fuzz corpus `target` holds `bytes` as `file`, so `tests/fuzz_corpora.rs`
/// replays it; with `MP_WRITE_CORPUS` set, writes it there.
fn keep_in_corpus(target: &str, file: &str, bytes: &[u8]) {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/corpus")
        .join(target)
        .join(file);
    if std::env::var_os("MP_WRITE_CORPUS").is_some() {
        std::fs::write(&p, bytes).unwrap();
    }
    assert!(
        std::fs::read(&p).ok().as_deref() == Some(bytes),
        "{} is missing or stale: rerun with MP_WRITE_CORPUS=1",
        p.display()
    );
}

// ---------------------------------------------------------------------------------------
// Y4M

/// A 16-bit 4:4:4 header claiming 16384×16384 frames (1.6 GB each) before 2 bytes of data.
const HUGE_Y4M: &[u8] = b"YUV4MPEG2 W16384 H16384 F25:1 Ip A1:1 C444p16\nFRAME\n\x10\x10";

#[test]
fn a_y4m_whose_header_claims_more_than_the_file_holds_is_refused() {
    keep_in_corpus("y4m", "bounds-16384x16384-p16.y4m", HUGE_Y4M);
    let frames: Vec<image::RgbImage> = (0..3)
        .map(|k| image::RgbImage::from_fn(8, 6, |x, y| image::Rgb([x as u8 * 30, y as u8, k])))
        .collect();
    let ok = tmp("ok.y4m");
    std::fs::write(&ok, mouthpiece::media::y4m_bytes(&frames, 25.0)).unwrap();
    passes(&["compare", s(&ok), s(&ok)]);
    let bad = tmp("bounds-huge.y4m");
    std::fs::write(&bad, HUGE_Y4M).unwrap();
    refused(
        &["compare", s(&bad), s(&ok)],
        &[
            "bounds-huge.y4m",
            "16384×16384",
            "frame 0 truncated: 2 of 1610612736 bytes",
        ],
    );
}

// ---------------------------------------------------------------------------------------
// PNG and JPEG frames

/// `png` (a whole PNG file) with its IHDR width and height replaced and its CRC fixed.
fn png_claiming(png: &[u8], w: u32, h: u32) -> Vec<u8> {
    let mut b = png.to_vec();
    // Signature (8), IHDR length (4) and type (4), then width and height.
    assert_eq!(&b[12..16], b"IHDR");
    b[16..20].copy_from_slice(&w.to_be_bytes());
    b[20..24].copy_from_slice(&h.to_be_bytes());
    let crc = crc32fast::hash(&b[12..29]);
    b[29..33].copy_from_slice(&crc.to_be_bytes());
    b
}

/// `jpeg` with the size in its baseline frame header (SOF0) replaced.
fn jpeg_claiming(jpeg: &[u8], w: u16, h: u16) -> Vec<u8> {
    let mut b = jpeg.to_vec();
    let at = b
        .windows(2)
        .position(|m| m == [0xFF, 0xC0])
        .expect("a baseline JPEG");
    // Marker (2), length (2), precision (1), then height and width.
    b[at + 5..at + 7].copy_from_slice(&h.to_be_bytes());
    b[at + 7..at + 9].copy_from_slice(&w.to_be_bytes());
    b
}

fn encoded(img: &image::RgbImage, format: image::ImageFormat) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, format).unwrap();
    out.into_inner()
}

#[test]
fn png_and_jpeg_frames_with_huge_headers_are_refused_before_decoding() {
    let img = image::RgbImage::from_fn(16, 12, |x, y| image::Rgb([x as u8 * 9, y as u8 * 9, 80]));
    let png = encoded(&img, image::ImageFormat::Png);
    let jpeg = encoded(&img, image::ImageFormat::Jpeg);
    let folder = |name: &str, file: &str, bytes: &[u8]| {
        let d = tmp(name);
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join(file), bytes).unwrap();
        d
    };
    let ok = folder("frames-ok", "frame_00000.png", &png);
    let ok_jpeg = folder("frames-ok-jpeg", "frame_00000.jpg", &jpeg);
    passes(&["compare", s(&ok), s(&ok)]);
    passes(&["compare", s(&ok_jpeg), s(&ok_jpeg)]);
    for (name, file, bytes, claim) in [
        (
            "frames-png-wide",
            "frame_00000.png",
            png_claiming(&png, 100_000, 100_000),
            "100000×100000",
        ),
        // Within the side limit, but 256 Mpixel.
        (
            "frames-png-many",
            "frame_00000.png",
            png_claiming(&png, 16_000, 16_000),
            "16000×16000",
        ),
        (
            "frames-jpeg",
            "frame_00000.jpg",
            jpeg_claiming(&jpeg, 65_000, 65_000),
            "65000×65000",
        ),
    ] {
        let d = folder(name, file, &bytes);
        refused(
            &["compare", s(&d), s(&ok)],
            &[file, claim, "pixels", "are not read"],
        );
    }
}

// ---------------------------------------------------------------------------------------
// corpus.json

#[test]
fn a_corpus_json_claiming_huge_frames_is_refused() {
    let text = br#"{"frame_rate":25.0,"width":100000,"height":100000,"sentences":[{"id":"clip","frames":"frames/clip","landmarks":"landmarks/clip"}]}"#;
    keep_in_corpus("corpus_json", "bounds-100000x100000.json", text);
    let d = tmp("corpus-huge");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("corpus.json"), text).unwrap();
    let out = tmp("corpus-huge.model");
    refused(
        &["train", s(&d), "-o", s(&out)],
        &["corpus.json", "frame size 100000×100000"],
    );
    assert!(!out.exists());
}

// ---------------------------------------------------------------------------------------
// Face streams

/// A small model and its file.
fn model() -> (&'static AppearanceModel, &'static Path) {
    use std::sync::OnceLock;
    static MODEL: OnceLock<(AppearanceModel, PathBuf)> = OnceLock::new();
    let (m, p) = MODEL.get_or_init(|| {
        let corpus = mouthpiece::corpus::open("builtin:3", 7).unwrap();
        let m = AppearanceModel::train(
            &*corpus,
            &TrainOptions {
                pixels: Some(400),
                ..TrainOptions::default()
            },
        )
        .unwrap();
        let p = tmp("stream.model");
        m.save(&p).unwrap();
        (m, p)
    });
    (m, p.as_path())
}

/// The stream bytes `body` (from the magic on) with their CRC-32 appended.
fn with_crc(mut body: Vec<u8>) -> Vec<u8> {
    let crc = crc32fast::hash(&body);
    body.extend_from_slice(&crc.to_le_bytes());
    body
}

/// A stream header claiming `frames` frames in `mode`, for a model of `t` modes.
fn stream_header(fingerprint: u64, t: u16, fps: f64, frames: u32, mode: u8) -> Vec<u8> {
    let mut b = b"MPFS".to_vec();
    b.extend_from_slice(&1u16.to_le_bytes());
    b.extend_from_slice(&fingerprint.to_le_bytes());
    b.extend_from_slice(&t.to_le_bytes());
    b.extend_from_slice(&fps.to_le_bytes());
    b.extend_from_slice(&frames.to_le_bytes());
    b.push(mode);
    b.push(0); // no sentence name
    b
}

/// An `rd` stream of a million frames with no mode sent and no pose: no bit of it is about a
/// frame, yet the decoder used to make (and write) all of them.
fn million_frames_from_nothing(fingerprint: u64, t: usize, fps: f64) -> Vec<u8> {
    let mut b = stream_header(fingerprint, t as u16, fps, 1_000_000, 3);
    b.extend_from_slice(&1.0f32.to_le_bytes()); // rd step
    b.extend(std::iter::repeat_n(0u8, t)); // no mode sent
    b.push(2); // pose coding: absent
    b.extend_from_slice(&5u32.to_le_bytes());
    b.extend_from_slice(&0u32.to_le_bytes());
    b.extend_from_slice(&[0; 5]); // an empty range-coder payload
    with_crc(b)
}

#[test]
fn a_sixty_byte_stream_claiming_a_million_frames_is_refused() {
    let (m, path) = model();
    let ctx = mouthpiece::codec::regen::context_of(m);
    let good = mouthpiece::codec::encode(
        &mouthpiece::codec::synthetic::track("s", 12, ctx.mode_sd, ctx.fps, 3),
        &ctx,
        &"rd:2.0".parse().unwrap(),
    )
    .unwrap()
    .bytes;
    let ok = tmp("ok.mpfs");
    std::fs::write(&ok, &good).unwrap();
    passes(&["decode", s(path), s(&ok), "-o", s(&tmp("ok.csv"))]);

    // No pose, no modes: nothing in the stream justifies its frames.
    let nothing = million_frames_from_nothing(ctx.fingerprint, ctx.mode_sd.len(), ctx.fps);
    assert!(nothing.len() < 80, "{} bytes", nothing.len());
    let p = tmp("bounds-nothing.mpfs");
    std::fs::write(&p, &nothing).unwrap();
    let out = tmp("bounds-nothing.csv");
    let _ = std::fs::remove_file(&out);
    refused(
        &["decode", s(path), s(&p), "-o", s(&out)],
        &["bounds-nothing.mpfs", "pose coding 2", "mode 3"],
    );
    assert!(!out.exists());

    // A real stream whose frame count is raised to a million (the CRC fixed).
    let mut body = good[..good.len() - 4].to_vec();
    body[24..28].copy_from_slice(&1_000_000u32.to_le_bytes());
    let p = tmp("bounds-million.mpfs");
    std::fs::write(&p, with_crc(body)).unwrap();
    refused(
        &["decode", s(path), s(&p), "-o", s(&out)],
        &[
            "bounds-million.mpfs",
            "the header says 1000000 frames",
            "pose payload holds at most",
        ],
    );
}

#[test]
fn stream_claims_are_kept_in_the_fuzz_corpus() {
    // For the fuzz target's model (tests/fuzz_corpora.rs decodes with it).
    let fp = 0x00C0_FFEE_1234_5678;
    keep_in_corpus(
        "stream",
        "bounds-million-frames-no-pose.mpfs",
        &million_frames_from_nothing(fp, 14, 25.0),
    );
    keep_in_corpus(
        "stream",
        "bounds-million-phones.mpfs",
        &million_phones(fp, 14, 25.0),
    );
}

/// A phone stream (no residual, so no pose) of a million frames and a million phones in a
/// 5-byte payload.
fn million_phones(fingerprint: u64, t: usize, fps: f64) -> Vec<u8> {
    let mut b = stream_header(fingerprint, t as u16, fps, 1_000_000, 4);
    b.extend_from_slice(&1_000_000u32.to_le_bytes()); // phones
    b.push(0); // no residual
    b.push(2); // pose coding: absent
    b.extend_from_slice(&5u32.to_le_bytes());
    b.extend_from_slice(&0u32.to_le_bytes());
    b.extend_from_slice(&[0; 5]);
    with_crc(b)
}

#[test]
fn a_phone_stream_claiming_a_million_phones_is_refused() {
    in_limited_child(
        "a_phone_stream_claiming_a_million_phones_is_refused",
        || {
            let sd = mouthpiece::codec::synthetic::mode_sd(14);
            let ctx = mouthpiece::codec::CodecContext {
                mode_sd: &sd,
                fingerprint: 7,
                fps: 25.0,
            };
            let bytes = million_phones(7, 14, 25.0);
            let regen = |_: &mouthpiece::phonetics::Alignment,
                         n: usize|
             -> Result<Vec<nalgebra::DVector<f64>>, String> {
                Ok(vec![nalgebra::DVector::zeros(14); n])
            };
            let e = mouthpiece::codec::decode_with(&bytes, &ctx, Some(&regen))
                .map(|_| ())
                .unwrap_err()
                .to_string();
            assert!(e.contains("the header says 1000000 phones"), "{e}");
            assert!(e.contains("5-byte phone payload"), "{e}");
        },
    );
}

// ---------------------------------------------------------------------------------------
// Model files and their sections

#[test]
fn a_g2p_section_claiming_millions_of_contexts_is_refused() {
    in_limited_child(
        "a_g2p_section_claiming_millions_of_contexts_is_refused",
        || {
            use mouthpiece::phonetics::G2p;
            // The shipped model loads under the limit.
            let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("lexicon/g2p.bin");
            G2p::load(&shipped).unwrap();
            for (nc, nn) in [(1u64 << 24, 0u64), (0, 1 << 24), (u64::MAX, 0)] {
                let mut sec = Vec::new();
                sec.extend_from_slice(&1u32.to_le_bytes()); // version
                sec.extend_from_slice(&3u32.to_le_bytes()); // order
                sec.extend_from_slice(&0u32.to_le_bytes()); // graphones
                sec.extend_from_slice(&nc.to_le_bytes());
                if nc == 0 {
                    sec.extend_from_slice(&nn.to_le_bytes());
                }
                let mut c = Container::new();
                c.put(b"G2PN", sec);
                let e = match G2p::from_bytes(&c.to_bytes(), "bounds.g2p") {
                    Ok(_) => panic!("loaded"),
                    Err(e) => mouthpiece::error_chain(&e),
                };
                let (what, n) = if nc == 0 {
                    ("n-grams", nn)
                } else {
                    ("contexts", nc)
                };
                assert!(e.contains("bounds.g2p"), "{e}");
                assert!(e.contains(&format!("{what}: {n} claimed")), "{e}");
            }
        },
    );
}

/// The real `mdef` cut after its base phone names, with its phone count raised to 2^24 (and
/// no triphone tree, so the phone table comes next).
fn mdef_claiming_many_phones() -> Vec<u8> {
    let real =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("models/en-us/mdef")).unwrap();
    let u32_at = |b: &[u8], at: usize| u32::from_le_bytes(b[at..at + 4].try_into().unwrap());
    let hdr_len = u32_at(&real, 8) as usize;
    // Magic, version, header length, header; then ten counts.
    let counts = 12 + hdr_len;
    let mut b = real[..counts + 40 + 600].to_vec();
    b[counts + 4..counts + 8].copy_from_slice(&(1u32 << 24).to_le_bytes());
    b[counts + 32..counts + 36].copy_from_slice(&0u32.to_le_bytes());
    b
}

#[test]
fn an_mdef_claiming_millions_of_phones_is_refused_before_allocating() {
    in_limited_child(
        "an_mdef_claiming_millions_of_phones_is_refused_before_allocating",
        || {
            use mouthpiece::speech::sphinx::Mdef;
            let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/en-us");
            Mdef::parse(std::fs::read(dir.join("mdef")).unwrap(), "mdef").unwrap();
            let bytes = mdef_claiming_many_phones();
            let e = Mdef::parse(bytes, "bounds/mdef").unwrap_err().to_string();
            assert!(e.contains("bounds/mdef"), "{e}");
            assert!(e.contains("phone table: needs 201326592 bytes"), "{e}");
        },
    );
    keep_in_corpus(
        "sphinx_mdef",
        "bounds-16777216-phones",
        &mdef_claiming_many_phones(),
    );
}

// ---------------------------------------------------------------------------------------
// Video through ffmpeg

#[test]
fn a_tiny_video_that_decodes_to_hundreds_of_gigabytes_is_refused() {
    if !mouthpiece::media::ffmpeg_available() {
        eprintln!("skipped: no ffmpeg");
        return;
    }
    let ffmpeg = |args: &[&str]| {
        let st = Command::new("ffmpeg")
            .args(["-y", "-v", "error"])
            .args(args)
            .status()
            .unwrap();
        assert!(st.success(), "ffmpeg {args:?}");
    };
    let ok = tmp("ok.mkv");
    ffmpeg(&[
        "-f",
        "lavfi",
        "-i",
        "testsrc=s=64x48:r=25",
        "-frames:v",
        "10",
        "-c:v",
        "ffv1",
        s(&ok),
    ]);
    passes(&["compare", s(&ok), s(&ok)]);
    // Two 1024×1024 frames an hour apart: 4 KB that decode to 90,001 frames (283 GB) at a
    // constant rate.
    let long = tmp("bounds-an-hour.mkv");
    ffmpeg(&[
        "-f",
        "lavfi",
        "-i",
        "color=black:s=1024x1024:r=25",
        "-frames:v",
        "2",
        "-vf",
        "setpts=N*3600/TB",
        "-c:v",
        "ffv1",
        "-fps_mode",
        "passthrough",
        s(&long),
    ]);
    assert!(std::fs::metadata(&long).unwrap().len() < 100_000);
    refused(
        &["compare", s(&long), s(&ok)],
        &["bounds-an-hour.mkv", "frames of 1024×1024", "MB as RGB"],
    );
    // A frame wider than any this reads.
    let wide = tmp("bounds-wide.mkv");
    ffmpeg(&[
        "-f",
        "lavfi",
        "-i",
        "color=black:s=20000x16:r=25",
        "-frames:v",
        "1",
        "-c:v",
        "png",
        s(&wide),
    ]);
    refused(
        &["compare", s(&wide), s(&ok)],
        &["bounds-wide.mkv", "20000×16"],
    );
}
