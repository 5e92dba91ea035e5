//! Load a model and speak a sentence: text → phones → durations → c(t) → frames, written to
//! a video as they are rendered, with the talker's formant voice as its sound.
//!
//! `cargo run --release --example speak -- MODEL.mpce "Hello there." out.mp4`

use mouthpiece::animate::{Generator, TalkingHead};
use mouthpiece::corpus::synth::voice;
use mouthpiece::media::write_rendered;
use mouthpiece::phonetics::Frontend;
use std::path::Path;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let [_, model, text, out] = &args[..] else {
        anyhow::bail!("usage: speak MODEL TEXT OUT(.mp4|.y4m|folder)");
    };
    let head = TalkingHead::load(Path::new(model))?;
    let (alignment, _) = head.alignment_for_text(&Frontend::builtin(), text, 1.0)?;
    let n = alignment.n_frames(head.fps());
    let frames = head.frames_for_alignment(&alignment, n, Generator::Mlpg)?;
    let sound = voice::synthesise(&alignment, 0);
    let written = write_rendered(Path::new(out), n, head.fps(), Some(&sound), |k| {
        head.model.render(&frames[k])
    })?;
    println!("{n} frames -> {:?}", written.paths);
    Ok(())
}
