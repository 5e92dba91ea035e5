//! Align a recording to its transcript and make the talker say it: the recording's own words
//! and phones (forced alignment with the talker's adapted voice, if the model has one), the
//! face's c(t) from them, the recording as the sound track.
//!
//! `cargo run --release --example dub -- MODEL.mpce speech.wav "What it says." out.mp4`

use mouthpiece::animate::{Generator, TalkingHead};
use mouthpiece::media::{read_wav, write_rendered};
use mouthpiece::phonetics::Frontend;
use mouthpiece::speech::{adapt::acoustic_model_of_file, AlignOptions, Aligner};
use std::path::Path;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let [_, model, wav, text, out] = &args[..] else {
        anyhow::bail!("usage: dub MODEL WAV TEXT OUT(.mp4|.y4m|folder)");
    };
    let head = TalkingHead::load(Path::new(model))?;
    let audio = read_wav(Path::new(wav))?;
    let aligner = Aligner::new(
        acoustic_model_of_file(Path::new(model))?,
        AlignOptions::default(),
    );
    let aligned = aligner.align_text(&audio, text, &Frontend::builtin(), wav)?;
    println!("alignment confidence {:.2}", aligned.confidence);
    let n = (audio.duration_s() * head.fps()).round() as usize;
    let frames = head.frames_for_alignment(&aligned.alignment, n, Generator::Mlpg)?;
    let written = write_rendered(Path::new(out), n, head.fps(), Some(&audio), |k| {
        head.model.render(&frames[k])
    })?;
    println!("{n} frames -> {:?}", written.paths);
    Ok(())
}
