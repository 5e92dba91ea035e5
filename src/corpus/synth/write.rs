//! Writing the talker to disk in the project's corpus format: `corpus.json`, `frames/<id>/`
//! PNGs, `landmarks/<id>/` `.pts`, `labels/<id>.lab`, `audio/<id>.wav` and the ground-truth
//! articulator trajectories `truth/<id>.csv`. Every file is written atomically.

use super::face::FaceState;
use super::{face, ArticulatorTrack, BuiltinCorpus, SynthError, TalkerConfig, ARTICULATOR_NAMES};
use crate::corpus::manifest::{Manifest, ManifestSentence};
use crate::corpus::{CorpusSource, Split};
use crate::geometry::Shape;
use crate::media::Audio;
use crate::output::{write_atomic, write_bytes_atomic};
use crate::phonetics::{htk::to_lab_string, Alignment};
use rayon::prelude::*;
use std::io::Write;
use std::path::Path;

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> SynthError + '_ {
    move |source| SynthError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// The `.pts` text of a shape (iBUG format, pixel coordinates).
pub(crate) fn pts_string(shape: &Shape) -> String {
    let mut s = format!("version: 1\nn_points: {}\n{{\n", shape.len());
    for p in &shape.points {
        s.push_str(&format!("{:.4} {:.4}\n", p.x, p.y));
    }
    s.push_str("}\n");
    s
}

/// The truth CSV: one row a frame with its time, phone, articulators, blink and head pose
/// (the similarity from the talker's reference frame to image pixels).
pub(crate) fn truth_csv(track: &ArticulatorTrack, al: &Alignment, states: &[FaceState]) -> String {
    let mut s = String::from("frame,time_s,phone");
    for n in ARTICULATOR_NAMES {
        s.push(',');
        s.push_str(n);
    }
    s.push_str(",blink,pose_scale,pose_rotation_rad,pose_tx_px,pose_ty_px\n");
    for (k, a) in track.frames.iter().enumerate() {
        let t = k as f64 / track.fps;
        let ph = al
            .segment_at(t)
            .map_or("sil", |i| al.segments[i].phone.name());
        s.push_str(&format!("{k},{t:.4},{ph}"));
        for v in a.to_array() {
            s.push_str(&format!(",{v:.5}"));
        }
        match states.get(k) {
            Some(st) => s.push_str(&format!(
                ",{:.4},{:.6},{:.6},{:.4},{:.4}\n",
                st.blink, st.pose.scale, st.pose.rotation_rad, st.pose.tx_px, st.pose.ty_px
            )),
            None => s.push_str(",0,1,0,0,0\n"),
        }
    }
    s
}

fn wav_bytes(audio: &Audio) -> Result<Vec<u8>, hound::Error> {
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: audio.sample_rate,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut cur = std::io::Cursor::new(Vec::new());
    {
        let mut w = hound::WavWriter::new(&mut cur, spec)?;
        for &x in &audio.samples {
            w.write_sample((x.clamp(-1.0, 1.0) * 32767.0).round() as i16)?;
        }
        w.finalize()?;
    }
    Ok(cur.into_inner())
}

/// Writes the corpus into `dir`, refusing a folder that exists and is not empty.
pub fn write_corpus(cfg: &TalkerConfig, dir: &Path) -> Result<(), SynthError> {
    write_corpus_with(cfg, dir, false, |_, _| {})
}

/// Writes the corpus into `dir`; with `force`, into a non-empty folder too (files of the
/// same names are replaced). `progress(done, total)` is called after each sentence.
pub fn write_corpus_with(
    cfg: &TalkerConfig,
    dir: &Path,
    force: bool,
    progress: impl Fn(usize, usize),
) -> Result<(), SynthError> {
    cfg.validate()?;
    if dir.exists() {
        let mut entries = std::fs::read_dir(dir).map_err(io_err(dir))?;
        if !force && entries.next().is_some() {
            return Err(SynthError::NotEmpty {
                path: dir.display().to_string(),
            });
        }
    }
    crate::output::create_folder(dir).map_err(io_err(dir))?;
    let corpus = BuiltinCorpus::try_new(*cfg)?;
    let n = corpus.sentences().len();
    let mut manifest = Manifest {
        frame_rate: cfg.fps,
        width: cfg.width,
        height: cfg.height,
        sentences: Vec::with_capacity(n),
    };
    for i in 0..n {
        let info = corpus.sentences()[i].clone();
        let id = &info.id;
        let states = corpus.face_states(i);
        let frames_dir = dir.join("frames").join(id);
        let lm_dir = dir.join("landmarks").join(id);
        crate::output::create_folder(&frames_dir).map_err(io_err(&frames_dir))?;
        crate::output::create_folder(&lm_dir).map_err(io_err(&lm_dir))?;
        states
            .par_iter()
            .enumerate()
            .try_for_each(|(k, st)| -> Result<(), SynthError> {
                let img = corpus.render_frame(i, k, st);
                let png = frames_dir.join(format!("{k:06}.png"));
                crate::media::write_png(&png, &img)?;
                let pts = lm_dir.join(format!("{k:06}.pts"));
                write_bytes_atomic(&pts, pts_string(&face::landmarks(st)).as_bytes())
                    .map_err(io_err(&pts))
            })?;
        let al = corpus.alignment(i);
        let lab = dir.join("labels").join(format!("{id}.lab"));
        write_bytes_atomic(&lab, to_lab_string(al).as_bytes()).map_err(io_err(&lab))?;
        let wav = dir.join("audio").join(format!("{id}.wav"));
        let bytes = wav_bytes(&corpus.audio(i)).map_err(|e| SynthError::Encode {
            path: wav.display().to_string(),
            message: e.to_string(),
        })?;
        write_bytes_atomic(&wav, &bytes).map_err(io_err(&wav))?;
        let truth = dir.join("truth").join(format!("{id}.csv"));
        write_bytes_atomic(&truth, truth_csv(&corpus.truth(i), al, &states).as_bytes())
            .map_err(io_err(&truth))?;
        manifest.sentences.push(ManifestSentence {
            id: id.clone(),
            text: info.text.clone(),
            frames: format!("frames/{id}"),
            landmarks: format!("landmarks/{id}"),
            alignment: Some(format!("labels/{id}.lab")),
            audio: Some(format!("audio/{id}.wav")),
            split: (info.split == Split::Test).then_some(Split::Test),
            flagged_frames: Vec::new(),
        });
        progress(i + 1, n);
    }
    let json_path = dir.join("corpus.json");
    write_atomic(&json_path, |w| {
        serde_json::to_writer_pretty(&mut *w, &manifest).map_err(std::io::Error::other)?;
        w.write_all(b"\n")
    })
    .map_err(io_err(&json_path))?;
    Ok(())
}
