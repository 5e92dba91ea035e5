//! `fit` and `track` through the command line: a short clip tracked into a corpus `train`
//! reads, and the errors a user meets (an existing corpus, a box outside the image, a
//! missing video, a `.pts` with the wrong point count).

use mouthpiece::corpus::{self, CorpusSource, DiskCorpus, Split};
use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::OnceLock;

const EXE: &str = env!("CARGO_BIN_EXE_mouthpiece");

fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("fit-cli");
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn run(args: &[&str]) -> Output {
    Command::new(EXE).args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A small model, and a folder of 6 frames of a held-out sentence with its first `.pts`.
fn setup() -> &'static (PathBuf, PathBuf, PathBuf) {
    static S: OnceLock<(PathBuf, PathBuf, PathBuf)> = OnceLock::new();
    S.get_or_init(|| {
        let model = scratch("model.mpce");
        let o = run(&[
            "train",
            "builtin:6",
            "-o",
            model.to_str().unwrap(),
            "--max-images",
            "200",
            "--pixels",
            "2000",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let c = corpus::open("builtin:6", corpus::DEFAULT_SEED).unwrap();
        let s = c.load(c.split_indices(Split::Test)[0]).unwrap();
        let frames = scratch("clip");
        let _ = std::fs::remove_dir_all(&frames);
        std::fs::create_dir_all(&frames).unwrap();
        for (k, f) in s.frames.iter().take(6).enumerate() {
            f.save(frames.join(format!("{k:06}.png"))).unwrap();
        }
        let pts = scratch("first.pts");
        std::fs::write(&pts, mouthpiece::geometry::pts::to_pts_string(&s.shapes[0])).unwrap();
        (model, frames, pts)
    })
}

#[test]
fn track_writes_a_corpus_and_refuses_to_write_over_one() {
    let (model, frames, pts) = setup();
    let out = scratch("tracked");
    let _ = std::fs::remove_dir_all(&out);
    let args = |extra: &[&'static str]| {
        let mut v = vec![
            "track".to_string(),
            model.to_str().unwrap().into(),
            frames.to_str().unwrap().into(),
            "-o".into(),
            out.to_str().unwrap().into(),
            "--init".into(),
            pts.to_str().unwrap().into(),
            "--json".into(),
        ];
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let o = Command::new(EXE).args(args(&[])).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["frames"], 6, "{v}");
    assert!(v["flagged_frames"].is_array() && v["not_converged_frames"].is_array());
    let c = DiskCorpus::open(&out).unwrap();
    assert_eq!(c.sentences().len(), 1);
    assert_eq!(c.sentences()[0].n_frames, 6);
    // Again into the same folder: refused before any tracking, naming the folder.
    let o = Command::new(EXE).args(args(&[])).output().unwrap();
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("tracked") && e.contains("not empty") && e.contains("--force"),
        "{e}"
    );
    // With --force the sentence is replaced, not mixed with the old frames.
    let o = Command::new(EXE).args(args(&["--force"])).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let c = DiskCorpus::open(&out).unwrap();
    assert_eq!(c.sentences()[0].n_frames, 6);
    // The tracked corpus trains an appearance model.
    let m = scratch("retrained.mpce");
    let o = run(&[
        "train",
        out.to_str().unwrap(),
        "-o",
        m.to_str().unwrap(),
        "--pixels",
        "1000",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn track_fits_a_sound_a_little_off_its_video_and_refuses_one_far_off_before_tracking() {
    let (model, _, _) = setup();
    let c = corpus::open("builtin:6", corpus::DEFAULT_SEED).unwrap();
    let s = c.load(c.split_indices(Split::Test)[0]).unwrap();
    let n = s.frames.len();
    let frames = scratch("take");
    let _ = std::fs::remove_dir_all(&frames);
    std::fs::create_dir_all(&frames).unwrap();
    for (k, f) in s.frames.iter().enumerate() {
        f.save(frames.join(format!("{k:06}.png"))).unwrap();
    }
    let pts = scratch("take-first.pts");
    std::fs::write(&pts, mouthpiece::geometry::pts::to_pts_string(&s.shapes[0])).unwrap();
    let audio = s.audio.clone().unwrap();
    let video_s = n as f64 / 25.0;
    // The sound cut to `short_s` less than the video, as muxing into AAC may leave it.
    let cut = |short_s: f64, name: &str| -> PathBuf {
        let mut a = audio.clone();
        a.samples
            .truncate(((video_s - short_s) * a.sample_rate as f64) as usize);
        let p = scratch(name);
        mouthpiece::media::write_wav(&p, &a).unwrap();
        p
    };
    let text = s.info.text.clone().unwrap();
    let track = |extra: &[&str], out: &PathBuf| -> Output {
        let _ = std::fs::remove_dir_all(out);
        let mut v = vec![
            "track",
            model.to_str().unwrap(),
            frames.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--init",
            pts.to_str().unwrap(),
        ];
        v.extend_from_slice(extra);
        run(&v)
    };
    let near = cut(0.1, "near.wav");
    let out = scratch("take-near");
    let o = track(&["--audio", near.to_str().unwrap(), "--text", &text], &out);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("0.100 s before the video's end"),
        "{}",
        stderr(&o)
    );
    let al = DiskCorpus::open(&out)
        .unwrap()
        .load_alignment(0)
        .unwrap()
        .unwrap();
    assert!(
        (al.end_s() - video_s).abs() < 1e-6,
        "{} against {video_s}",
        al.end_s()
    );
    // A second short: refused before tracking, saying which is the longer; nothing written.
    let far = cut(1.0, "far.wav");
    let out = scratch("take-far");
    let o = track(&["--audio", far.to_str().unwrap(), "--text", &text], &out);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("far.wav")
            && e.contains("before the video's end")
            && e.contains("trim the video"),
        "{e}"
    );
    assert!(!out.exists(), "{} was written", out.display());
    // Without text the sound stored beside the frames is fitted the same way, and one far
    // off refused; a folder of frames given no --fps is said to have an assumed rate.
    let out = scratch("take-near-no-text");
    let o = track(&["--audio", near.to_str().unwrap()], &out);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("padded with silence"), "{}", stderr(&o));
    let stored: Vec<PathBuf> = std::fs::read_dir(out.join("audio"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    let a = mouthpiece::media::read_wav(&stored[0]).unwrap();
    let stored_s = a.samples.len() as f64 / a.sample_rate as f64;
    assert!(
        (stored_s - video_s).abs() < 1e-3,
        "{stored_s} against {video_s}"
    );
    let out = scratch("take-far-no-text");
    let o = track(&["--audio", far.to_str().unwrap()], &out);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("far.wav") && e.contains("the video is 1.000 s longer") && e.contains("--fps"),
        "{e}"
    );
    assert!(!out.exists(), "{} was written", out.display());
    // A label file out of step is refused, naming it.
    let labels = s.alignment.as_ref().unwrap().clipped(0.0, video_s - 1.0);
    let lab = scratch("short.lab");
    mouthpiece::phonetics::labels::write_labels(&lab, &labels).unwrap();
    let o = track(&["--labels", lab.to_str().unwrap()], &out);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("short.lab") && e.contains("out of step"), "{e}");
    assert!(!out.exists());
}

#[test]
fn fit_names_each_pts_after_its_image_so_a_folder_numbered_from_one_keeps_its_numbers() {
    let (model, frames, pts) = setup();
    let one_based = scratch("clip-from-1");
    let _ = std::fs::remove_dir_all(&one_based);
    std::fs::create_dir_all(&one_based).unwrap();
    for k in 0..3 {
        std::fs::copy(
            frames.join(format!("{k:06}.png")),
            one_based.join(format!("{:06}.png", k + 1)),
        )
        .unwrap();
    }
    let out = scratch("fitted-from-1");
    let _ = std::fs::remove_dir_all(&out);
    let fit = || {
        run(&[
            "fit",
            model.to_str().unwrap(),
            one_based.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--init",
            pts.to_str().unwrap(),
        ])
    };
    let o = fit();
    assert!(o.status.success(), "{}", stderr(&o));
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["000001.pts", "000002.pts", "000003.pts"]);
    // Into a folder of other .pts files (an earlier run's under other names): refused before
    // fitting, naming one; the files are left alone.
    std::fs::write(out.join("frame_00000.pts"), "old").unwrap();
    let o = fit();
    assert!(!o.status.success());
    assert!(stderr(&o).contains("frame_00000.pts"), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(out.join("frame_00000.pts")).unwrap(),
        "old"
    );
}

#[test]
fn fit_errors_name_the_input() {
    let (model, frames, _) = setup();
    let out = scratch("pts");
    let m = model.to_str().unwrap();
    let f = frames.to_str().unwrap();
    let o = run(&[
        "fit",
        m,
        f,
        "-o",
        out.to_str().unwrap(),
        "--bbox",
        "300,250,200,200",
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("not inside"), "{}", stderr(&o));
    let o = run(&["fit", m, "no-such-clip.mp4", "-o", out.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("no-such-clip.mp4"), "{}", stderr(&o));
    let bad = scratch("five.pts");
    std::fs::write(
        &bad,
        "version: 1\nn_points: 5\n{\n1 1\n2 2\n3 3\n4 4\n5 5\n}\n",
    )
    .unwrap();
    let o = run(&[
        "fit",
        m,
        f,
        "-o",
        out.to_str().unwrap(),
        "--init",
        bad.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("five.pts") && e.contains("68"), "{e}");
}

#[test]
fn track_reads_a_video_without_a_sound_track() {
    if !mouthpiece::media::ffmpeg_available() {
        assert!(std::env::var_os("CI").is_none(), "CI must install ffmpeg");
        eprintln!("SKIP: ffmpeg not installed");
        return;
    }
    let (model, frames, pts) = setup();
    // An .mp4 with only a video stream (ffmpeg used to exit 1 on the optional audio map).
    let video = scratch("silent.mp4");
    let imgs = mouthpiece::media::read_frame_folder(frames).unwrap();
    let w = mouthpiece::media::write_video(&video, &imgs, 25.0, None).unwrap();
    assert_eq!(w.fallback_reason, None);
    assert_eq!(
        mouthpiece::media::read_audio_track(&video, 16_000).unwrap(),
        None
    );
    let out = scratch("tracked-silent");
    let _ = std::fs::remove_dir_all(&out);
    let o = run(&[
        "track",
        model.to_str().unwrap(),
        video.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--init",
        pts.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("silent.mp4") && e.contains("no sound track"),
        "{e}"
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["frames"], 6, "{v}");
    assert_eq!(v["audio"], false, "{v}");
    // Asked for explicitly, the missing sound is an error that names the file.
    let o = run(&[
        "track",
        model.to_str().unwrap(),
        video.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--force",
        "--init",
        pts.to_str().unwrap(),
        "--audio",
        video.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("silent.mp4") && e.contains("no sound track"),
        "{e}"
    );
}

/// An empty scratch folder `name`.
fn fresh_dir(name: &str) -> PathBuf {
    let d = scratch(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `bootstrap VIDEO --labelled LABELS -o OUT`, one quick round of a small model.
fn bootstrap_args<'a>(
    video: &'a std::path::Path,
    labels: &'a std::path::Path,
    out: &'a std::path::Path,
) -> Vec<&'a str> {
    vec![
        "bootstrap",
        video.to_str().unwrap(),
        "--labelled",
        labels.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--rounds",
        "1",
        "--pixels",
        "1000",
    ]
}

#[test]
fn bootstrap_maps_one_based_label_names_or_asks_which_numbering_is_meant() {
    let c = corpus::open("builtin:6", corpus::DEFAULT_SEED).unwrap();
    let s = c.load(c.split_indices(Split::Test)[0]).unwrap();
    // dlib / 300-W style names: f001.pts is the first frame.
    let labels = fresh_dir("labels-1based");
    for k in [0usize, 3, 5] {
        let text = mouthpiece::geometry::pts::to_pts_string(&s.shapes[k]);
        std::fs::write(labels.join(format!("f{:03}.pts", k + 1)), text).unwrap();
    }
    let label_of = |out: &PathBuf, k: usize| {
        let c = DiskCorpus::open(out).unwrap();
        c.load(0).unwrap().shapes[k].clone()
    };
    let close = |a: &mouthpiece::Shape, b: &mouthpiece::Shape| {
        a.points
            .iter()
            .zip(&b.points)
            .all(|(p, q)| (p - q).norm() < 0.01)
    };
    // A frame folder numbered from 1: labels go to the frames carrying their numbers.
    let frames = fresh_dir("clip-1based");
    for (k, f) in s.frames.iter().take(6).enumerate() {
        f.save(frames.join(format!("{:06}.png", k + 1))).unwrap();
    }
    let out = scratch("bootstrapped-1based");
    let _ = std::fs::remove_dir_all(&out);
    let bs = |video: &PathBuf, extra: &[&str]| {
        let mut v = bootstrap_args(video, &labels, &out);
        v.push("--force");
        v.extend_from_slice(extra);
        run(&v)
    };
    let o = bs(&frames, &["--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(close(&label_of(&out, 3), &s.shapes[3]));
    assert!(close(&label_of(&out, 5), &s.shapes[5]));
    // A video file has no names: numbered from 1 with no 0 is refused, saying what to give.
    let video = scratch("clip-1based.y4m");
    mouthpiece::media::write_video(&video, &s.frames[..7], 25.0, None).unwrap();
    let o = bs(&video, &[]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("numbered from 1") && e.contains("--first-frame 1") && e.contains("f001.pts"),
        "{e}"
    );
    let o = bs(&video, &["--first-frame", "1", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(close(&label_of(&out, 3), &s.shapes[3]));
    // Said to be 0-based, the same names land one frame later, as asked (f006 is then
    // frame 6: the video has a seventh frame for it).
    let o = bs(&video, &["--first-frame", "0", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(close(&label_of(&out, 4), &s.shapes[3]));
}

#[test]
fn a_frame_folder_gets_its_rate_from_fps_or_its_corpus_or_says_it_assumes_25() {
    let (model, frames, pts) = setup();
    let track = |video: &PathBuf, out: &str, extra: &[&str]| {
        let out = scratch(out);
        let _ = std::fs::remove_dir_all(&out);
        let mut v = vec![
            "track",
            model.to_str().unwrap(),
            video.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--init",
            pts.to_str().unwrap(),
            "--json",
        ];
        v.extend_from_slice(extra);
        let o = run(&v);
        assert!(o.status.success(), "{}", stderr(&o));
        let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        (j["frame_rate"].as_f64().unwrap(), stderr(&o), out)
    };
    // A loose folder: 25 fps, said.
    let (fps, e, _) = track(frames, "rate-assumed", &[]);
    assert_eq!(fps, 25.0);
    assert!(e.contains("assuming 25 fps") && e.contains("--fps"), "{e}");
    // --fps: taken, nothing said.
    let (fps, e, out) = track(frames, "rate-given", &["--fps", "29.97"]);
    assert_eq!(fps, 29.97);
    assert!(!e.contains("fps"), "{e}");
    // A corpus's frame folder: the corpus.json's frame_rate, said.
    let (fps, e, _) = track(&out.join("frames").join("tracked"), "rate-corpus", &[]);
    assert_eq!(fps, 29.97);
    assert!(
        e.contains("29.97 fps from") && e.contains("corpus.json"),
        "{e}"
    );
}

#[test]
fn bootstrap_stores_the_sound_and_with_the_text_its_phones() {
    let c = corpus::open("builtin:6", corpus::DEFAULT_SEED).unwrap();
    let s = c.load(c.split_indices(Split::Test)[0]).unwrap();
    let frames = fresh_dir("clip-with-sound");
    for (k, f) in s.frames.iter().enumerate() {
        f.save(frames.join(format!("{k:06}.png"))).unwrap();
    }
    let labels = fresh_dir("labels-with-sound");
    for k in (0..s.frames.len()).step_by(10) {
        let text = mouthpiece::geometry::pts::to_pts_string(&s.shapes[k]);
        std::fs::write(labels.join(format!("{k:06}.pts")), text).unwrap();
    }
    let wav = scratch("clip-with-sound.wav");
    mouthpiece::media::write_wav(&wav, s.audio.as_ref().unwrap()).unwrap();
    let text = s.info.text.clone().unwrap();
    let out = scratch("bootstrapped-with-sound");
    let _ = std::fs::remove_dir_all(&out);
    let mut args = bootstrap_args(&frames, &labels, &out);
    args.extend_from_slice(&[
        "--fps",
        "25",
        "--audio",
        wav.to_str().unwrap(),
        "--text",
        &text,
        "--id",
        "take1",
        "--json",
    ]);
    let o = run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["audio"], true, "{v}");
    assert_eq!(v["alignment"], true, "{v}");
    // (The built-in acoustic model hears the built-in talker's formant voice badly, so the
    // confidence is low; `train` adapts it to a corpus's voice.)
    assert!(v["alignment_confidence"].as_f64().is_some(), "{v}");
    let built = DiskCorpus::open(&out).unwrap();
    assert_eq!(built.sentences()[0].id, "take1");
    assert_eq!(built.sentences()[0].text.as_deref(), Some(text.trim()));
    let loaded = built.load(0).unwrap();
    let video_s = s.frames.len() as f64 / 25.0;
    let al = loaded.alignment.unwrap();
    assert!(
        (al.end_s() - video_s).abs() <= 1.0 / 25.0,
        "{} against {video_s}",
        al.end_s()
    );
    // The truth's phones (a word may take another of its pronunciations: "while" with its
    // /hh/), and speech where the truth has it.
    let speech = |a: &mouthpiece::phonetics::Alignment| -> Vec<_> {
        a.segments
            .iter()
            .filter(|x| !x.phone.is_silence())
            .cloned()
            .collect()
    };
    let (ours, truth) = (speech(&al), speech(s.alignment.as_ref().unwrap()));
    assert!(ours.len().abs_diff(truth.len()) <= 2, "{ours:?}");
    for (a, b) in [
        (&ours[0], &truth[0]),
        (ours.last().unwrap(), truth.last().unwrap()),
    ] {
        assert_eq!(a.phone, b.phone);
        assert!((a.start_s - b.start_s).abs() < 0.06, "{a:?} against {b:?}");
    }
    let a = loaded.audio.unwrap();
    assert!((a.samples.len() as f64 / a.sample_rate as f64 - video_s).abs() < 1e-3);
}
