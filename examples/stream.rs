//! Stream phones in, frames out: a talking head that starts moving before the sentence is
//! over. Phones (with durations) are pushed as they become known — here from the text front
//! end one at a time, as a live recogniser or a streaming TTS would hand them over — and
//! each frame is rendered and written to a Y4M stream as soon as the look-ahead allows.
//!
//! `cargo run --release --example stream -- MODEL.mpce "Hello there." > out.y4m`
//! (pipe it to `ffplay -` to watch, or `ffmpeg -i - out.mp4` to keep it).

use mouthpiece::animate::{StreamOptions, TalkingHead, TrajectoryStream};
use mouthpiece::media::Y4mStream;
use mouthpiece::phonetics::Frontend;
use mouthpiece::FrameParams;
use std::path::Path;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let [_, model, text] = &args[..] else {
        anyhow::bail!("usage: stream MODEL TEXT > OUT.y4m");
    };
    let head = TalkingHead::load(Path::new(model))?;
    let (alignment, _) = head.alignment_for_text(&Frontend::builtin(), text, 1.0)?;
    let pose = head.model.mean_pose();
    let mut stream = TrajectoryStream::new(&head.phones, head.fps(), StreamOptions::default())?;
    let mut video = Y4mStream::new(std::io::stdout().lock(), head.fps());
    let mut take_ready = |stream: &mut TrajectoryStream| -> anyhow::Result<()> {
        while let Some(c) = stream.next_frame()? {
            video.push(&head.model.render(&FrameParams { pose, c }))?;
        }
        Ok(())
    };
    for seg in &alignment.segments {
        stream.push(seg.phone, seg.duration_s())?;
        take_ready(&mut stream)?;
    }
    stream.finish();
    take_ready(&mut stream)?;
    eprintln!(
        "{} frames, {:.0} ms look-ahead",
        stream.emitted(),
        1000.0 * stream.lookahead_s()
    );
    Ok(())
}
