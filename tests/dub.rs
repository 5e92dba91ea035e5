//! Dubbing end to end through the command line: `dub` re-animates the lower face of real
//! footage to new speech and leaves the rest of every frame alone, `eval dub` measures it by
//! self-reenactment, and bad lengths and sizes are refused before anything is written.

use mouthpiece::media::{read_frame_folder, read_video};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

const EXE: &str = env!("CARGO_BIN_EXE_mouthpiece");

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("mouthpiece-dub");
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn run(args: &[&str]) -> Output {
    Command::new(EXE).args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A model trained on `builtin:8` and that corpus written to disk (footage, audio, labels).
fn setup() -> &'static (PathBuf, PathBuf) {
    static M: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    M.get_or_init(|| {
        let model = tmp("talker.mpce");
        let o = run(&[
            "train",
            "builtin:8",
            "-o",
            s(&model),
            "--max-images",
            "300",
            "--no-adapt-voice",
        ]);
        assert!(o.status.success(), "train failed: {}", stderr(&o));
        let corpus = tmp("corpus");
        let o = run(&[
            "corpus",
            "synth",
            "-o",
            s(&corpus),
            "--sentences",
            "3",
            "--force",
        ]);
        assert!(o.status.success(), "corpus synth failed: {}", stderr(&o));
        (model, corpus)
    })
}

/// Sentence ids of the corpus on disk, in order.
fn ids(corpus: &Path) -> Vec<String> {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(corpus.join("corpus.json")).unwrap())
            .unwrap();
    v["sentences"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["id"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn self_reenactment_puts_the_mouth_nearer_the_truth_than_a_still_mouth_and_changes_nothing_else() {
    let (model, _) = setup();
    let o = run(&["eval", "dub", s(model), "builtin:8", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    println!("{v}");
    let row = |m: &str| {
        v["rows"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["method"] == m)
            .unwrap()
            .clone()
    };
    let (neutral, dub, own) = (row("neutral"), row("dub"), row("own_face"));
    let f = |r: &serde_json::Value, k: &str| r[k].as_f64().unwrap();
    assert_eq!(v["changed_outside_mask"], 0, "{v}");
    assert!(v["frames"].as_u64().unwrap() > 100, "{v}");
    // The generated mouth is much nearer the real one than the silence mouth is.
    assert!(
        f(&dub, "mouth_lmd_px") < 0.7 * f(&neutral, "mouth_lmd_px"),
        "{v}"
    );
    assert!(
        f(&dub, "mouth_psnr_db") > f(&neutral, "mouth_psnr_db") + 1.0,
        "{v}"
    );
    assert!(f(&dub, "mouth_ssim") > f(&neutral, "mouth_ssim"), "{v}");
    // The footage's own face, composited, is the ceiling.
    assert!(f(&own, "mouth_lmd_px") < f(&dub, "mouth_lmd_px"), "{v}");
    assert!(f(&own, "mouth_psnr_db") > f(&dub, "mouth_psnr_db"), "{v}");
}

#[test]
fn dub_lasts_as_long_as_the_new_audio_and_keeps_the_footage_above_the_mouth() {
    let (model, corpus) = setup();
    let ids = ids(corpus);
    let footage = corpus.join("frames").join(&ids[0]);
    let audio = corpus.join("audio").join(format!("{}.wav", ids[1]));
    let labels = corpus.join("labels").join(format!("{}.lab", ids[1]));
    let out = tmp("dub-loop");
    let _ = std::fs::remove_dir_all(&out);
    let o = run(&[
        "dub",
        s(model),
        s(&footage),
        s(&audio),
        "--align",
        s(&labels),
        "--landmarks",
        s(&corpus.join("landmarks").join(&ids[0])),
        "--footage",
        "bounce",
        "-o",
        s(&out),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let wav = mouthpiece::media::read_wav(&audio).unwrap();
    let want = (wav.duration_s() * 25.0).round() as usize;
    let dubbed = read_frame_folder(&out).unwrap();
    assert_eq!(dubbed.len(), want, "{v}");
    assert_eq!(v["frames"], want, "{v}");
    let src = read_frame_folder(&footage).unwrap();
    // Rows above the nose never change: the top third of every frame is the footage's.
    let n = src.len();
    for (k, d) in dubbed.iter().enumerate() {
        let p = k % (2 * n - 2);
        let j = if p < n { p } else { 2 * n - 2 - p };
        let rows = d.height() as usize / 3;
        let len = rows * d.width() as usize * 3;
        assert_eq!(
            &d.as_raw()[..len],
            &src[j].as_raw()[..len],
            "frame {k} (footage frame {j}) changed above the mouth"
        );
    }
    // And the mouth did change somewhere.
    assert!(dubbed.iter().zip(&src).any(|(d, f)| d != f));
}

#[test]
fn dub_tracks_the_footage_itself_and_aligns_a_transcript() {
    let (model, corpus) = setup();
    let ids = ids(corpus);
    let footage = corpus.join("frames").join(&ids[2]);
    let audio = corpus.join("audio").join(format!("{}.wav", ids[2]));
    let text = {
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(corpus.join("corpus.json")).unwrap())
                .unwrap();
        v["sentences"][2]["text"].as_str().unwrap().to_string()
    };
    let out = tmp("dub-self.y4m");
    let o = run(&[
        "dub",
        s(model),
        s(&footage),
        s(&audio),
        "--text",
        &text,
        "-o",
        s(&out),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["tracked"], true, "{v}");
    assert!(v["alignment_confidence"].as_f64().is_some(), "{v}");
    let frames = read_video(&out, 25.0).unwrap().frames.len();
    assert_eq!(frames as u64, v["frames"].as_u64().unwrap(), "{v}");
}

#[test]
fn a_length_mismatch_without_footage_says_what_to_do_and_writes_nothing() {
    let (model, corpus) = setup();
    let ids = ids(corpus);
    let footage = corpus.join("frames").join(&ids[0]);
    let audio = corpus.join("audio").join(format!("{}.wav", ids[2]));
    let labels = corpus.join("labels").join(format!("{}.lab", ids[2]));
    let n_footage = read_frame_folder(&footage).unwrap().len();
    let n_audio =
        (mouthpiece::media::read_wav(&audio).unwrap().duration_s() * 25.0).round() as usize;
    assert!(
        n_footage.abs_diff(n_audio) > 1,
        "pick sentences of other lengths"
    );
    let out = tmp("dub-refused.y4m");
    let _ = std::fs::remove_file(&out);
    let o = run(&[
        "dub",
        s(model),
        s(&footage),
        s(&audio),
        "--align",
        s(&labels),
        "-o",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("--footage") && e.contains("nothing written"),
        "{e}"
    );
    assert!(e.contains(&ids[2]), "names the audio: {e}");
    assert!(!out.exists());
    // trim cannot lengthen short footage.
    if n_audio > n_footage {
        let o = run(&[
            "dub",
            s(model),
            s(&footage),
            s(&audio),
            "--align",
            s(&labels),
            "--footage",
            "trim",
            "-o",
            s(&out),
        ]);
        assert_eq!(o.status.code(), Some(1));
        assert!(stderr(&o).contains("cannot lengthen"), "{}", stderr(&o));
    }
}

#[test]
fn footage_of_another_size_is_refused_naming_both_sizes() {
    let (model, _) = setup();
    let small = tmp("small-footage");
    std::fs::create_dir_all(&small).unwrap();
    image::RgbImage::new(64, 48)
        .save(small.join("000000.png"))
        .unwrap();
    let wav = tmp("short.wav");
    mouthpiece::media::write_wav(
        &wav,
        &mouthpiece::media::Audio {
            sample_rate: 16_000,
            samples: vec![0.0; 16_000],
        },
    )
    .unwrap();
    let lab = tmp("short.lab");
    std::fs::write(&lab, "0 10000000 sil\n").unwrap();
    let out = tmp("dub-size.y4m");
    let dub = |extra: &[&str]| {
        let mut args = vec!["dub", s(model), s(&small), s(&wav), "--align", s(&lab)];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["-o", s(&out)]);
        run(&args)
    };
    let o = dub(&["--footage", "hold"]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("64x48") && e.contains("360x288"), "{e}");
    assert!(!out.exists());
    // A negative feather reaches the range check, not clap's `-- -1` tip.
    let o = dub(&["--feather", "-0.1"]);
    let e = stderr(&o);
    assert!(
        !o.status.success() && e.contains("--feather") && !e.contains("tip"),
        "{e}"
    );
    assert!(!out.exists());
}

#[test]
fn the_lower_face_operator_is_the_identity_over_the_whole_face_and_moves_the_mouth_not_the_eyes() {
    use mouthpiece::model::region::{blend_region, FaceRegion};
    use mouthpiece::model::AppearanceModel;
    let (model, _) = setup();
    let m = AppearanceModel::load(model).unwrap();
    let t = m.n_modes();
    let lower = m.lower_face_region();
    let all = FaceRegion {
        landmarks: vec![1.0; lower.landmarks.len()],
        pixels: vec![1.0; lower.pixels.len()],
    };
    let none = FaceRegion {
        landmarks: vec![0.0; lower.landmarks.len()],
        pixels: vec![0.0; lower.pixels.len()],
    };
    let id = m.region_operator(&all);
    assert!((id - nalgebra::DMatrix::<f64>::identity(t, t)).amax() < 1e-6);
    assert!(m.region_operator(&none).amax() < 1e-9);
    // Blend a face whose every mode is +2 s.d. into the mean face: the mouth moves most of
    // the way, the eyes stay nearly where they were.
    let a_op = m.region_operator(&lower);
    let c_a = nalgebra::DVector::zeros(t);
    let c_b = nalgebra::DVector::from_iterator(t, m.mode_sd().iter().map(|s| 2.0 * s));
    let c = blend_region(&a_op, &c_a, &c_b);
    let pose = m.mean_pose();
    let (sa, sb, sc) = (
        m.shape_of(&c_a, &pose),
        m.shape_of(&c_b, &pose),
        m.shape_of(&c, &pose),
    );
    let moved = |range: std::ops::Range<usize>, x: &mouthpiece::geometry::Shape| {
        range
            .map(|i| (x.points[i] - sa.points[i]).norm())
            .sum::<f64>()
    };
    let (mouth, eyes) = (48..68, 36..48);
    let mouth_share = moved(mouth.clone(), &sc) / moved(mouth, &sb);
    let eye_share = moved(eyes.clone(), &sc) / moved(eyes, &sb);
    println!("mouth moved {mouth_share:.3} of the way, eyes {eye_share:.3}");
    assert!(mouth_share > 0.6, "mouth {mouth_share}");
    // With few modes one mode moves eyes and mouth together; the image mask, not the
    // operator, keeps the eyes of the footage.
    assert!(
        eye_share < mouth_share - 0.1,
        "eyes {eye_share} mouth {mouth_share}"
    );
}

#[test]
fn an_alignment_longer_than_the_new_audio_or_landmarks_of_other_frames_are_refused() {
    let (model, corpus) = setup();
    let ids = ids(corpus);
    let footage = corpus.join("frames").join(&ids[2]);
    let audio = corpus.join("audio").join(format!("{}.wav", ids[2]));
    // Sentence 0's alignment is longer than sentence 2's audio.
    let long = corpus.join("labels").join(format!("{}.lab", ids[0]));
    let out = tmp("dub-wrong-align.y4m");
    let o = run(&[
        "dub",
        s(model),
        s(&footage),
        s(&audio),
        "--align",
        s(&long),
        "-o",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("past the end of the audio") && e.contains(&ids[0]),
        "{e}"
    );
    assert!(!out.exists());
    // Landmarks of another sentence: another frame count.
    let labels = corpus.join("labels").join(format!("{}.lab", ids[2]));
    let o = run(&[
        "dub",
        s(model),
        s(&footage),
        s(&audio),
        "--align",
        s(&labels),
        "--landmarks",
        s(&corpus.join("landmarks").join(&ids[0])),
        "-o",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("landmark files for the"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
}
