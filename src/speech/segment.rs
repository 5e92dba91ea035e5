//! Cutting a long recording into sentences: the whole transcript is aligned against the
//! whole recording, and each sentence runs from a little before its first word to a little
//! after its last, never past the middle of the pause that separates it from the next.
//! Times are rounded to a frame grid so each sentence's frames and sound stay in step.

use super::align::{words_of_text, Aligner};
use super::SpeechError;
use crate::media::Audio;
use crate::phonetics::{Alignment, Frontend};

/// Silence kept before a sentence's first word and after its last, seconds (less where the
/// pause to the next sentence is shorter than twice this).
pub const SENTENCE_PAD_S: f64 = 0.25;

/// Why a sentence with no letters or digits was left out.
pub const NOTHING_TO_SAY: &str = "nothing to say (no letters or digits)";
/// Why a sentence spoken past the video's last frame was left out.
pub const AFTER_THE_VIDEO: &str = "spoken (partly) after the video ends";
/// Why a subtitle cue whose stretch of sound holds no frame was left out.
pub const NO_ROOM: &str = "its cue leaves no frame of sound to align";

/// One sentence of a long recording.
#[derive(Clone, Debug, PartialEq)]
pub struct SentenceSpan {
    /// The sentence as written in the transcript.
    pub text: String,
    /// First frame (at the frame rate asked for).
    pub first_frame: usize,
    /// One past the last frame.
    pub end_frame: usize,
    /// Its phones and words, times from the sentence's own start (`first_frame / fps`).
    pub alignment: Alignment,
}

impl SentenceSpan {
    /// Start time in the recording, seconds.
    pub fn start_s(&self, fps: f64) -> f64 {
        self.first_frame as f64 / fps
    }

    /// End time in the recording, seconds.
    pub fn end_s(&self, fps: f64) -> f64 {
        self.end_frame as f64 / fps
    }
}

/// Titles and short forms whose full stop ends no sentence.
const ABBREVIATIONS: [&str; 12] = [
    "Mr", "Mrs", "Ms", "Dr", "St", "Jr", "Sr", "Prof", "vs", "etc", "Mt", "No",
];

/// The sentences of a transcript: split after `.`, `!` or `?` (with any closing quotes or
/// brackets) before white space, and at line breaks; empty pieces dropped.
pub fn split_sentences(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in text.lines() {
        let mut cur = String::new();
        let chars: Vec<char> = line.chars().collect();
        let mut i = 0;
        while i < chars.len() {
            let c = chars[i];
            cur.push(c);
            if matches!(c, '.' | '!' | '?') {
                let mut j = i + 1;
                while j < chars.len() && matches!(chars[j], '"' | '\'' | ')' | ']' | '”' | '’')
                {
                    cur.push(chars[j]);
                    j += 1;
                }
                let before: String = cur
                    .trim_end_matches(['.', '!', '?', '"', '\'', ')', ']', '”', '’'])
                    .rsplit(|c: char| !c.is_alphabetic())
                    .next()
                    .unwrap_or("")
                    .to_string();
                let abbreviation = c == '.' && ABBREVIATIONS.contains(&before.as_str());
                if !abbreviation && (j >= chars.len() || chars[j].is_whitespace()) {
                    let t = cur.trim();
                    if !t.is_empty() {
                        out.push(t.to_string());
                    }
                    cur.clear();
                }
                i = j;
                continue;
            }
            i += 1;
        }
        let t = cur.trim();
        if !t.is_empty() {
            out.push(t.to_string());
        }
    }
    out
}

/// What [`sentence_spans`] found.
#[derive(Clone, Debug)]
pub struct Segmented {
    /// The sentences with words, in order.
    pub sentences: Vec<SentenceSpan>,
    /// Sentences left out, each with why: nothing to say (no letters or digits), or spoken
    /// (partly) after the video ends.
    pub skipped: Vec<(String, &'static str)>,
    /// The whole alignment's confidence (0–1).
    pub confidence: f64,
    /// Words that fit the audio far worse than the rest (times in the whole recording).
    pub doubtful_words: Vec<super::align::DoubtfulWord>,
    /// Pauses between words that score like speech (times in the whole recording).
    pub spoken_pauses: Vec<super::align::SpokenPause>,
}

/// Aligns `sentences` (in order) against the whole of `audio` and cuts it into one span per
/// sentence on a frame grid of `fps`, within the first `n_frames` frames (the video's
/// length; a sentence that starts after it is left out, into `skipped`). `name` names the
/// recording in errors.
pub fn sentence_spans(
    aligner: &Aligner,
    audio: &Audio,
    sentences: &[String],
    fe: &Frontend,
    fps: f64,
    n_frames: usize,
    name: &str,
) -> Result<Segmented, SpeechError> {
    let mut words = Vec::new();
    let mut kept: Vec<(String, usize)> = Vec::new();
    let mut skipped = Vec::new();
    for s in sentences {
        let (w, _, _) = words_of_text(s, fe);
        if w.is_empty() {
            skipped.push((s.clone(), NOTHING_TO_SAY));
            continue;
        }
        kept.push((s.clone(), w.len()));
        words.extend(w);
    }
    if words.is_empty() {
        return Err(SpeechError::NoWords {
            text: sentences.join(" "),
        });
    }
    let r = aligner.align_words(audio, &words, name)?;
    let al = &r.alignment;
    if al.words.len() != words.len() {
        return Err(SpeechError::Audio {
            path: name.to_string(),
            message: format!(
                "the alignment has {} words for the transcript's {}",
                al.words.len(),
                words.len()
            ),
        });
    }
    // Each sentence's speech: its first word's start to its last word's end.
    let mut speech = Vec::new();
    let mut w0 = 0;
    for (_, n) in &kept {
        let first = &al.words[w0];
        let last = &al.words[w0 + n - 1];
        speech.push((
            al.segments[first.first_segment].start_s,
            al.segments[last.end_segment - 1].end_s,
        ));
        w0 += n;
    }
    let total_s = al.end_s().min(n_frames as f64 / fps);
    let mut out = Vec::new();
    for (i, ((text, _), &(s0, s1))) in kept.iter().zip(&speech).enumerate() {
        let lo = if i == 0 {
            0.0
        } else {
            0.5 * (speech[i - 1].1 + s0)
        };
        let hi = if i + 1 == speech.len() {
            total_s
        } else {
            0.5 * (s1 + speech[i + 1].0)
        };
        let t0 = (s0 - SENTENCE_PAD_S).max(lo);
        let t1 = (s1 + SENTENCE_PAD_S).min(hi);
        let first_frame = (t0 * fps).round() as usize;
        if first_frame >= n_frames || s1 > n_frames as f64 / fps {
            skipped.push((text.clone(), AFTER_THE_VIDEO));
            continue;
        }
        let end_frame = ((t1 * fps).round() as usize)
            .max(first_frame + 1)
            .min(n_frames);
        let (a, b) = (first_frame as f64 / fps, end_frame as f64 / fps);
        out.push(SentenceSpan {
            text: text.clone(),
            first_frame,
            end_frame,
            alignment: al.clipped(a, b),
        });
    }
    Ok(Segmented {
        sentences: out,
        skipped,
        confidence: r.confidence,
        doubtful_words: r.doubtful_words.clone(),
        spoken_pauses: r.spoken_pauses.clone(),
    })
}

/// One subtitle cue: its text and when it is shown.
#[derive(Clone, Debug, PartialEq)]
pub struct Cue {
    /// What is said (the cue's lines joined by spaces, tags such as `<i>` removed).
    pub text: String,
    /// When the cue appears, seconds.
    pub start_s: f64,
    /// When it goes, seconds.
    pub end_s: f64,
    /// The 1-based line of its `START --> END` in the file.
    pub line: usize,
}

/// `cues` in time order with every group of cues shown at the same time (two speakers' lines
/// on screen together) merged into one, its text in the order the cues start; and the
/// timing lines of each group merged, so the caller can say so. A corpus sentence needs
/// frames of its own, and the words of both are spoken somewhere in their joint span.
pub fn merge_overlapping(cues: &[Cue]) -> (Vec<Cue>, Vec<Vec<usize>>) {
    let mut sorted = cues.to_vec();
    sorted.sort_by(|a, b| a.start_s.total_cmp(&b.start_s));
    let mut out: Vec<Cue> = Vec::with_capacity(sorted.len());
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut open: Option<usize> = None;
    for c in sorted {
        match out.last_mut() {
            Some(last) if c.start_s < last.end_s => {
                last.text = format!("{} {}", last.text, c.text);
                last.end_s = last.end_s.max(c.end_s);
                let g = *open.get_or_insert_with(|| {
                    groups.push(vec![last.line]);
                    groups.len() - 1
                });
                groups[g].push(c.line);
            }
            _ => {
                open = None;
                out.push(c);
            }
        }
    }
    (out, groups)
}

/// `HH:MM:SS,mmm` (or with a `.`) in seconds.
fn srt_time(s: &str) -> Option<f64> {
    let (hms, ms) = s.trim().split_once([',', '.'])?;
    let mut parts = hms.split(':');
    let (h, m, sec) = (parts.next()?, parts.next()?, parts.next()?);
    if parts.next().is_some() || ms.is_empty() || !ms.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let num = |x: &str| -> Option<f64> {
        (!x.is_empty() && x.bytes().all(|b| b.is_ascii_digit()))
            .then(|| x.parse::<f64>().ok())
            .flatten()
    };
    let (h, m, sec) = (num(h)?, num(m)?, num(sec)?);
    if m >= 60.0 || sec >= 60.0 {
        return None;
    }
    let frac = ms.parse::<f64>().ok()? / 10f64.powi(ms.len() as i32);
    let t = h * 3600.0 + m * 60.0 + sec + frac;
    // No recording runs for a day; more digits than that would be no time at all.
    (t <= crate::phonetics::labels::MAX_TIME_S).then_some(t)
}

/// Parses a SubRip (`.srt`) file's text: blocks of an index line, `START --> END` and the
/// text lines, separated by blank lines. `name` names the file in errors, which give the
/// line. Cues must not run backwards; cues with no text are dropped ([`parse_srt_noting`]
/// says which).
pub fn parse_srt(text: &str, name: &str) -> Result<Vec<Cue>, SpeechError> {
    parse_srt_noting(text, name).map(|(cues, _)| cues)
}

/// [`parse_srt`], and the 1-based line numbers of the cues dropped for having no text.
pub fn parse_srt_noting(text: &str, name: &str) -> Result<(Vec<Cue>, Vec<usize>), SpeechError> {
    let bad = |line: usize, message: String| SpeechError::Audio {
        path: name.to_string(),
        message: format!("line {line}: {message}"),
    };
    let mut cues = Vec::new();
    let mut empty = Vec::new();
    let lines: Vec<&str> = text.trim_start_matches('\u{feff}').lines().collect();
    let mut i = 0;
    while i < lines.len() {
        if lines[i].trim().is_empty() {
            i += 1;
            continue;
        }
        // The index line is optional; the timing line is not.
        let mut t = i;
        if !lines[t].contains("-->") {
            t += 1;
        }
        let Some(timing) = lines.get(t) else {
            return Err(bad(i + 1, "a cue without its `START --> END` line".into()));
        };
        let Some((a, b)) = timing.split_once("-->") else {
            return Err(bad(
                t + 1,
                format!("expected `START --> END`, found {timing:?}"),
            ));
        };
        // Positioning after the end time (`X1:…`) is ignored.
        let b = b.split_whitespace().next().unwrap_or("");
        let (Some(start_s), Some(end_s)) = (srt_time(a), srt_time(b)) else {
            return Err(bad(
                t + 1,
                format!(
                    "times {:?} (expected HH:MM:SS,mmm --> HH:MM:SS,mmm, within 24 hours)",
                    timing.trim()
                ),
            ));
        };
        if end_s < start_s {
            return Err(bad(
                t + 1,
                format!("the cue ends ({end_s:.3} s) before it starts ({start_s:.3} s)"),
            ));
        }
        let mut words = Vec::new();
        let mut j = t + 1;
        while j < lines.len() && !lines[j].trim().is_empty() {
            words.push(strip_tags(lines[j].trim()));
            j += 1;
        }
        let text = words.join(" ").trim().to_string();
        if text.is_empty() {
            empty.push(t + 1);
        } else {
            cues.push(Cue {
                text,
                start_s,
                end_s,
                line: t + 1,
            });
        }
        i = j;
    }
    if cues.is_empty() {
        return Err(SpeechError::NoWords {
            text: format!("the subtitles {name}"),
        });
    }
    Ok((cues, empty))
}

/// `line` without `<…>` and `{…}` formatting tags.
fn strip_tags(line: &str) -> String {
    let mut out = String::new();
    let mut depth: Option<char> = None;
    for c in line.chars() {
        match (depth, c) {
            (None, '<') => depth = Some('>'),
            (None, '{') => depth = Some('}'),
            (Some(close), c) if c == close => depth = None,
            (Some(_), _) => {}
            (None, c) => out.push(c),
        }
    }
    out
}

/// Time allowed around a subtitle cue for its words, seconds: subtitles are often shown a
/// little before or after the speech.
pub const CUE_SLACK_S: f64 = 0.5;

/// One span per subtitle cue: each cue's words aligned against its stretch of `audio` (the
/// cue's times widened by [`CUE_SLACK_S`], never past the middle of the gap to a neighbouring
/// cue) and cut as [`sentence_spans`] cuts, on a frame grid of `fps` within `n_frames`. The
/// cues must be in time order and not overlap ([`merge_overlapping`] makes them so); two
/// that do are an error naming their lines.
pub fn subtitle_spans(
    aligner: &Aligner,
    audio: &Audio,
    cues: &[Cue],
    fe: &Frontend,
    fps: f64,
    n_frames: usize,
    name: &str,
) -> Result<Segmented, SpeechError> {
    let rate = audio.sample_rate.max(1) as f64;
    let audio_s = (audio.samples.len() as f64 / rate).min(n_frames as f64 / fps);
    if let Some(w) = cues.windows(2).find(|w| w[1].start_s < w[0].end_s) {
        return Err(SpeechError::Audio {
            path: name.to_string(),
            message: format!(
                "the subtitle cues timed on lines {} and {} overlap or are out of order (merge them first)",
                w[0].line, w[1].line
            ),
        });
    }
    let mut out = Vec::new();
    let mut skipped = Vec::new();
    let mut confidence = 0.0;
    let mut aligned = 0usize;
    let mut doubtful_words = Vec::new();
    let mut spoken_pauses = Vec::new();
    for (i, cue) in cues.iter().enumerate() {
        let mut lo = cue.start_s - CUE_SLACK_S;
        if let Some(prev) = i.checked_sub(1).map(|k| &cues[k]) {
            lo = lo.max((0.5 * (prev.end_s + cue.start_s)).min(cue.start_s));
        }
        let mut hi = cue.end_s + CUE_SLACK_S;
        if let Some(next) = cues.get(i + 1) {
            hi = hi.min((0.5 * (cue.end_s + next.start_s)).max(cue.end_s));
        }
        let (lo, hi) = (lo.max(0.0), hi.min(audio_s));
        // The window on the frame grid, so the cut is too.
        let (f0, f1) = ((lo * fps).ceil() as usize, (hi * fps).floor() as usize);
        if f1 <= f0 {
            skipped.push((cue.text.clone(), NO_ROOM));
            continue;
        }
        let (a0, a1) = (
            ((f0 as f64 / fps) * rate).round() as usize,
            (((f1 as f64 / fps) * rate).round() as usize).min(audio.samples.len()),
        );
        let window = Audio {
            sample_rate: audio.sample_rate,
            samples: audio.samples[a0.min(a1)..a1].to_vec(),
        };
        let at = format!(
            "{name} (the cue timed on line {} at {:.2} s)",
            cue.line, cue.start_s
        );
        let seg = match sentence_spans(
            aligner,
            &window,
            std::slice::from_ref(&cue.text),
            fe,
            fps,
            f1 - f0,
            &at,
        ) {
            Ok(s) => s,
            Err(SpeechError::NoWords { .. }) => {
                skipped.push((cue.text.clone(), NOTHING_TO_SAY));
                continue;
            }
            Err(e) => return Err(e),
        };
        confidence += seg.confidence;
        aligned += 1;
        skipped.extend(seg.skipped);
        let offset_s = f0 as f64 / fps;
        doubtful_words.extend(seg.doubtful_words.into_iter().map(|mut w| {
            w.start_s += offset_s;
            w.end_s += offset_s;
            w
        }));
        spoken_pauses.extend(seg.spoken_pauses.into_iter().map(|mut p| {
            p.start_s += offset_s;
            p.end_s += offset_s;
            p
        }));
        for mut s in seg.sentences {
            s.first_frame += f0;
            s.end_frame += f0;
            out.push(s);
        }
    }
    Ok(Segmented {
        sentences: out,
        skipped,
        doubtful_words,
        spoken_pauses,
        confidence: if aligned > 0 {
            confidence / aligned as f64
        } else {
            0.0
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phonetics::{Phone, Segment, WordSpan};

    #[test]
    fn sentences_split_at_final_punctuation_and_line_breaks_not_inside_numbers() {
        assert_eq!(
            split_sentences("Dr. Smith paid $5.50. Did he? \"Yes!\" he said\nA new line"),
            [
                "Dr. Smith paid $5.50.",
                "Did he?",
                "\"Yes!\"",
                "he said",
                "A new line"
            ]
        );
        assert!(split_sentences("  \n\n ").is_empty());
    }

    #[test]
    fn a_clipped_alignment_tiles_its_span_and_keeps_only_whole_words() {
        let seg = |p, s, e| Segment {
            phone: p,
            start_s: s,
            end_s: e,
        };
        let al = Alignment {
            segments: vec![
                seg(Phone::Sil, 0.0, 0.5),
                seg(Phone::Hh, 0.5, 0.6),
                seg(Phone::Ay, 0.6, 0.9),
                seg(Phone::Sil, 0.9, 1.5),
                seg(Phone::B, 1.5, 1.6),
                seg(Phone::Ay, 1.6, 2.0),
            ],
            words: vec![
                WordSpan {
                    text: "hi".into(),
                    first_segment: 1,
                    end_segment: 3,
                },
                WordSpan {
                    text: "bye".into(),
                    first_segment: 4,
                    end_segment: 6,
                },
            ],
        };
        let c = al.clipped(0.4, 1.2);
        assert!((c.segments[0].start_s).abs() < 1e-12);
        assert!((c.end_s() - 0.8).abs() < 1e-12);
        assert_eq!(c.segments.len(), 4);
        assert_eq!(c.words.len(), 1);
        assert_eq!(c.words[0].text, "hi");
        assert_eq!(c.segments[c.words[0].first_segment].phone, Phone::Hh);
        c.validate(1e-9).unwrap();
    }

    #[test]
    fn overlapping_cues_merge_into_one_in_time_order_and_say_which_lines() {
        let srt = "1\n00:00:05,000 --> 00:00:07,000\nLater\n\n\
                   2\n00:00:01,000 --> 00:00:03,000\nFirst speaker\n\n\
                   3\n00:00:02,500 --> 00:00:04,000\nSecond speaker\n\n\
                   4\n00:00:03,900 --> 00:00:04,500\nThird\n\n\
                   5\n00:00:07,000 --> 00:00:08,000\nTouching is not overlapping\n";
        let cues = parse_srt(srt, "o.srt").unwrap();
        let (merged, groups) = merge_overlapping(&cues);
        let texts: Vec<&str> = merged.iter().map(|c| c.text.as_str()).collect();
        assert_eq!(
            texts,
            [
                "First speaker Second speaker Third",
                "Later",
                "Touching is not overlapping"
            ]
        );
        assert_eq!((merged[0].start_s, merged[0].end_s), (1.0, 4.5));
        assert_eq!(groups, vec![vec![6, 10, 14]]);
        // Merging again changes nothing.
        assert_eq!(merge_overlapping(&merged), (merged.clone(), vec![]));
    }

    #[test]
    fn subtitles_parse_with_their_times_tags_and_positions_and_bad_ones_name_the_line() {
        let srt = "\u{feff}1\n00:00:01,000 --> 00:00:03,500\n<i>Hello</i> there\nfriend\n\n2\n00:00:04.250 --> 00:00:05,000 X1:10\n{\\an8}Bye.\n\n3\n00:00:06,000 --> 00:00:07,000\n\n";
        let (cues, empty) = parse_srt_noting(srt, "a.srt").unwrap();
        assert_eq!(empty, [11], "the third cue's timing line");
        assert_eq!(cues.len(), 2);
        assert_eq!(cues[0].text, "Hello there friend");
        assert!((cues[0].start_s - 1.0).abs() < 1e-9 && (cues[0].end_s - 3.5).abs() < 1e-9);
        assert_eq!(cues[1].text, "Bye.");
        assert!((cues[1].start_s - 4.25).abs() < 1e-9);
        let e = parse_srt("1\n00:00:01,000 -> 00:00:02,000\nHi\n", "b.srt")
            .unwrap_err()
            .to_string();
        assert!(e.contains("b.srt") && e.contains("line 2"), "{e}");
        let e = parse_srt("1\n00:00:05,000 --> 00:00:02,000\nHi\n", "c.srt")
            .unwrap_err()
            .to_string();
        assert!(e.contains("before it starts"), "{e}");
        let e = parse_srt("1\n00:00:61,000 --> 00:01:02,000\nHi\n", "d.srt")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2"), "{e}");
        assert!(parse_srt("", "e.srt").is_err());
        // Hours of 400 digits parse as an infinite time: refused, as is anything past a day.
        let h = "9".repeat(400);
        let huge = format!("1\n{h}:00:00,000 --> {h}:00:01,000\nHi\n");
        let e = parse_srt(&huge, "f.srt").unwrap_err().to_string();
        assert!(e.contains("f.srt") && e.contains("line 2"), "{e}");
        assert!(parse_srt("1\n24:00:00,001 --> 24:00:01,000\nHi\n", "g.srt").is_err());
    }
}
