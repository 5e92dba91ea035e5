//! Long outputs in bounded memory, run as a user runs them: `say` of a 2,000-word paragraph
//! to MP4 (with its labels and parameters), `animate` of that alignment and sound, `encode`
//! and `decode` of its parameters. Prints seconds of speech a second and the peak resident
//! memory of the command and the ffmpeg it feeds (the largest process of the run).
//!
//! The model: `MOUTHPIECE_SAY_MODEL=FILE`, else one trained here by
//! `mouthpiece train builtin --max-images 2000` (about 45 s). Needs ffmpeg.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

const EXE: &str = env!("CARGO_BIN_EXE_mouthpiece");

/// Runs `mouthpiece ARGS`; returns wall seconds and the peak resident memory (MB) of it and
/// of its own children (ffmpeg), as wait4 reports them.
fn run(args: &[&str]) -> (f64, f64) {
    let err =
        std::env::temp_dir().join(format!("mouthpiece-bench-long-{}.err", std::process::id()));
    let t = Instant::now();
    // Waited for by wait4 below, which reports the peak memory `Child::wait` does not.
    #[allow(clippy::zombie_processes)]
    let child = Command::new(EXE)
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::fs::File::create(&err).unwrap())
        .spawn()
        .unwrap();
    let mut status = 0;
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: waits for our own child, filling `status` and `u`, both valid for writes.
    let r = unsafe { libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut u) };
    let wall = t.elapsed().as_secs_f64();
    assert!(
        r > 0 && libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0,
        "mouthpiece {}: {}",
        args.join(" "),
        std::fs::read_to_string(&err).unwrap_or_default()
    );
    let _ = std::fs::remove_file(&err);
    (wall, u.ru_maxrss as f64 / 1024.0)
}

fn paragraph(words: usize) -> String {
    const TEXT: &str = "The old harbour town woke slowly on the morning of the storm. Fishermen \
        pulled their boats high on the shingle and tied them to iron rings set into the sea \
        wall. In the bakery on the corner, a woman with flour on her arms watched the clouds \
        gather over the headland and wondered whether the ferry would sail at noon. Her son \
        had promised to bring the letters from the mainland, and she had not heard from her \
        sister in nearly a month. By ten the wind had turned to the east, and the gulls had \
        gone quiet.";
    TEXT.split_whitespace()
        .cycle()
        .take(words)
        .collect::<Vec<_>>()
        .join(" ")
}

fn speech_seconds(wav: &Path) -> f64 {
    let r = hound::WavReader::open(wav).unwrap();
    r.duration() as f64 / r.spec().sample_rate as f64
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let dir = std::env::temp_dir().join(format!("mouthpiece-bench-long-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = |n: &str| dir.join(n).display().to_string();
    let model: PathBuf = match std::env::var("MOUTHPIECE_SAY_MODEL") {
        Ok(m) => m.into(),
        Err(_) => {
            let m = dir.join("talker.mpce");
            let o = Command::new(EXE)
                .args([
                    "train",
                    "builtin",
                    "--max-images",
                    "2000",
                    "--no-adapt-voice",
                    "-o",
                ])
                .arg(&m)
                .output()
                .unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            m
        }
    };
    let model = model.display().to_string();
    let text = paragraph(2000);
    // The sound and labels, once, to give animate and encode their inputs.
    run(&[
        "say",
        &model,
        &text,
        "-o",
        &p("say.y4m"),
        "--labels",
        &p("say.lab"),
        "--params",
        &p("say.csv"),
    ]);
    let seconds = speech_seconds(&dir.join("say.wav"));
    let mut rows = Vec::new();
    let (t, rss) = run(&["say", &model, &text, "-o", &p("say.mp4")]);
    rows.push(("say 2,000 words -> mp4", t, rss));
    let (t, rss) = run(&[
        "animate",
        &model,
        "--align",
        &p("say.lab"),
        "--audio",
        &p("say.wav"),
        "-o",
        &p("animate.mp4"),
    ]);
    rows.push(("animate its labels + sound -> mp4", t, rss));
    run(&[
        "encode",
        &model,
        &p("say.csv"),
        "--mode",
        "paper1",
        "-o",
        &p("say.mpc"),
    ]);
    let (t, rss) = run(&["decode", &model, &p("say.mpc"), "-o", &p("decode.mp4")]);
    rows.push(("decode its paper1 stream -> mp4", t, rss));
    println!("{seconds:.1} s of speech");
    for (what, t, rss) in rows {
        println!(
            "{what:<36} {t:6.1} s  {:5.1}x real time  peak RSS {rss:6.0} MB",
            seconds / t
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
