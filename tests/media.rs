//! Media I/O: every format round-trips, bad files give errors naming them.

use image::{Rgb, RgbImage};
use mouthpiece::media::{self, Audio};
use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    let d = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("mp-media-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn frames(n: usize) -> Vec<RgbImage> {
    (0..n)
        .map(|k| {
            RgbImage::from_fn(32, 24, |x, y| {
                Rgb([(x * 8) as u8, (y * 10) as u8, (k * 20) as u8])
            })
        })
        .collect()
}

#[test]
fn png_folder_round_trip_is_exact_and_replaces_old_frames() {
    let d = scratch("png");
    let out = d.join("frames");
    media::write_video(&out, &frames(5), 25.0, None).unwrap();
    media::write_video(&out, &frames(3), 25.0, None).unwrap();
    let v = media::read_video(&out, 25.0).unwrap();
    assert_eq!(v.frames, frames(3));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn wav_round_trip_keeps_length_and_rate() {
    let d = scratch("wav");
    let a = Audio {
        sample_rate: 16000,
        samples: (0..1600).map(|i| (i as f32 * 0.01).sin() * 0.5).collect(),
    };
    let p = d.join("a.wav");
    media::write_wav(&p, &a).unwrap();
    let b = media::read_wav(&p).unwrap();
    assert_eq!(b.sample_rate, 16000);
    assert_eq!(b.samples.len(), 1600);
    assert!(a
        .samples
        .iter()
        .zip(&b.samples)
        .all(|(x, y)| (x - y).abs() < 1e-4));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn real_recorded_wav_reads() {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/real-speech/bobby.wav");
    let a = media::read_wav(&p).unwrap();
    assert_eq!(a.sample_rate, 48000);
    assert!((a.duration_s() - 1.19).abs() < 0.05, "{}", a.duration_s());
}

#[test]
fn missing_and_garbage_files_name_the_path() {
    let d = scratch("bad");
    let e = media::read_video(&d.join("none.y4m"), 25.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("none.y4m"), "{e}");
    let g = d.join("garbage.wav");
    std::fs::write(&g, b"not a wav").unwrap();
    let e = media::read_wav(&g).unwrap_err().to_string();
    assert!(e.contains("garbage.wav"), "{e}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn mp4_with_sound_round_trips_frame_count_when_ffmpeg_is_installed() {
    if !media::ffmpeg_available() {
        assert!(std::env::var_os("CI").is_none(), "CI must install ffmpeg");
        eprintln!("SKIP: ffmpeg not installed");
        return;
    }
    let d = scratch("mp4");
    let p = d.join("v.mp4");
    let a = Audio {
        sample_rate: 16000,
        samples: vec![0.1; 16000 * 10 / 25],
    };
    let w = media::write_video(&p, &frames(10), 25.0, Some(&a)).unwrap();
    assert_eq!(w.fallback_reason, None);
    let v = media::read_video(&p, 25.0).unwrap();
    assert_eq!(v.frames.len(), 10);
    assert_eq!(v.fps, 25.0);
    let track = media::read_audio_track(&p, 16000)
        .unwrap()
        .expect("has sound");
    assert!(
        (track.duration_s() - 0.4).abs() < 0.05,
        "{}",
        track.duration_s()
    );
    assert!(!d.read_dir().unwrap().any(|e| e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .contains(".part")));
    std::fs::remove_dir_all(&d).unwrap();
}

/// The names in `d`, sorted.
fn names(d: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = d
        .read_dir()
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn streamed_frames_equal_the_whole_write_and_sound_lands_beside_them() {
    let d = scratch("stream");
    let a = Audio {
        sample_rate: 16000,
        samples: vec![0.1; 16000 * 70 / 25],
    };
    let all = frames(70);
    media::write_video(&d.join("whole.y4m"), &all, 25.0, Some(&a)).unwrap();
    let w = media::write_rendered(&d.join("streamed.y4m"), 70, 25.0, Some(&a), |k| {
        all[k].clone()
    })
    .unwrap();
    assert_eq!(
        w.paths,
        vec![d.join("streamed.y4m"), d.join("streamed.wav")]
    );
    assert_eq!(
        std::fs::read(d.join("whole.y4m")).unwrap(),
        std::fs::read(d.join("streamed.y4m")).unwrap()
    );
    let w =
        media::write_rendered(&d.join("folder"), 70, 25.0, Some(&a), |k| all[k].clone()).unwrap();
    assert_eq!(w.paths, vec![d.join("folder"), d.join("folder/audio.wav")]);
    assert_eq!(
        media::read_video(&d.join("folder"), 25.0).unwrap().frames,
        all
    );
    assert_eq!(
        names(&d),
        [
            "folder",
            "streamed.wav",
            "streamed.y4m",
            "whole.wav",
            "whole.y4m"
        ]
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn an_unfinished_or_failed_video_leaves_nothing_behind() {
    let d = scratch("unfinished");
    let mut targets = vec![d.join("a.y4m"), d.join("frames")];
    if media::ffmpeg_available() {
        targets.push(d.join("a.mp4"));
    }
    let a = Audio {
        sample_rate: 16000,
        samples: vec![0.0; 1600],
    };
    for t in &targets {
        // Dropped part way (an error upstream, or a panic in the renderer).
        let mut w = media::VideoWriter::create(t, 25.0, Some(&a)).unwrap();
        for f in frames(3) {
            w.push(&f).unwrap();
        }
        drop(w);
        // A frame of another size.
        let mut w = media::VideoWriter::create(t, 25.0, Some(&a)).unwrap();
        w.push(&frames(1)[0]).unwrap();
        let e = w.push(&RgbImage::new(8, 8)).unwrap_err().to_string();
        assert!(e.contains("frame 1 is 8×8, but frame 0 is 32×24"), "{e}");
        drop(w);
        // No frames at all.
        let e = media::VideoWriter::create(t, 25.0, None)
            .unwrap()
            .finish()
            .unwrap_err()
            .to_string();
        assert!(e.contains("no frames"), "{e}");
        assert!(names(&d).is_empty(), "{}: {:?}", t.display(), names(&d));
    }
    let e = media::VideoWriter::create(&d.join("b.y4m"), 0.0, None)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("b.y4m") && e.contains("frame rate"), "{e}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn only_known_video_extensions_name_a_video_to_write() {
    use media::{video_kind, VideoKind};
    let d = scratch("kinds");
    for (name, kind) in [
        ("out.y4m", VideoKind::Y4m),
        ("out.MP4", VideoKind::Ffmpeg),
        ("out.webm", VideoKind::Ffmpeg),
        ("out.mkv", VideoKind::Ffmpeg),
        ("out.mov", VideoKind::Ffmpeg),
        ("out.avi", VideoKind::Ffmpeg),
        ("dec_rd0.6", VideoKind::Folder),
        ("take.2", VideoKind::Folder),
        ("frames", VideoKind::Folder),
    ] {
        assert_eq!(video_kind(&d.join(name)), kind, "{name}");
    }
    // An existing file is read by ffmpeg whatever its name; an existing folder is a folder.
    let f = d.join("clip.3gp");
    std::fs::write(&f, b"x").unwrap();
    assert_eq!(video_kind(&f), VideoKind::Ffmpeg);
    let g = d.join("shot.mp4");
    std::fs::create_dir_all(&g).unwrap();
    assert_eq!(video_kind(&g), VideoKind::Folder);
    std::fs::remove_dir_all(&d).unwrap();
}
