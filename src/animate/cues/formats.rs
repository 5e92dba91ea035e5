//! The cue files, written as Rhubarb Lip Sync 1.14 writes them so its plug-ins and scripts
//! read ours unchanged: TSV (`start<TAB>shape`, a last line at the end), JSON and XML (with
//! `metadata.soundFile`, `metadata.duration` and `mouthCues`), and Moho's switch data (DAT,
//! 1-based frames, cues shorter than a frame dropped). Times are seconds with two decimals.

use super::{CueTrack, MouthShape, ShapeSet};
use std::path::Path;

/// A cue file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CueFormat {
    /// Tab-separated start times and shapes, a last line at the end.
    Tsv,
    /// Rhubarb's JSON: `metadata` and `mouthCues`.
    Json,
    /// Rhubarb's XML: `rhubarbResult`.
    Xml,
    /// Moho switch data.
    Dat,
}

/// A format that cannot be written, or a bad DAT frame rate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CueFormatError {
    /// The extension names no cue format.
    #[error("{path}: unknown cue format (expected .tsv, .txt, .json, .xml or .dat)")]
    UnknownFormat {
        /// The output path.
        path: String,
    },
    /// A DAT frame rate outside 24–100.
    #[error(
        "DAT frame rate {} (Rhubarb's Moho export takes 24 to 100 frames a second{})",
        .0,
        film_hint(*.0)
    )]
    FrameRate(f64),
}

/// A hint for film's 23.976 fps, which DAT does not take.
fn film_hint(fps: f64) -> &'static str {
    if (23.0..24.0).contains(&fps) {
        "; for 23.976 fps film, give --fps 24"
    } else {
        ""
    }
}

impl CueFormat {
    /// The format a path's extension names.
    pub fn of(path: &Path) -> Result<CueFormat, CueFormatError> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .as_deref()
        {
            Some("tsv") | Some("txt") => Ok(CueFormat::Tsv),
            Some("json") => Ok(CueFormat::Json),
            Some("xml") => Ok(CueFormat::Xml),
            Some("dat") => Ok(CueFormat::Dat),
            _ => Err(CueFormatError::UnknownFormat {
                path: path.display().to_string(),
            }),
        }
    }
}

impl std::str::FromStr for CueFormat {
    type Err = String;

    /// A format by name, as Rhubarb's `--exportFormat` takes it: `tsv` (or `txt`), `json`,
    /// `xml` or `dat`, in any case.
    fn from_str(s: &str) -> Result<CueFormat, String> {
        let bad = || format!("{s:?} is not a cue format (tsv, json, xml or dat)");
        if !s.chars().all(|c| c.is_ascii_alphabetic()) {
            return Err(bad());
        }
        CueFormat::of(Path::new(&format!("x.{s}"))).map_err(|_| bad())
    }
}

/// What goes with the cues into a file.
#[derive(Clone, Debug, PartialEq)]
pub struct CueFileOptions {
    /// `metadata.soundFile` (JSON, XML): Rhubarb writes the absolute path of its input.
    pub sound_file: String,
    /// The shapes the animator drew.
    pub shapes: ShapeSet,
    /// DAT frames per second (24–100, Rhubarb's default 24).
    pub dat_fps: f64,
    /// DAT with Preston Blair names (MBP, etc, E, AI, O, U, FV, L, rest).
    pub dat_preston_blair: bool,
}

fn secs(cs: u32) -> String {
    format!("{:.2}", cs as f64 / 100.0)
}

fn rest(set: &ShapeSet) -> MouthShape {
    set.map(MouthShape::X)
}

/// JSON string escaping as Rhubarb does it: UTF-16 units, everything outside printable
/// ASCII as `\uXXXX` (lower-case hex), `/` left alone.
fn json_escape(s: &str) -> String {
    let mut o = String::new();
    for u in s.encode_utf16() {
        match u {
            0x22 => o.push_str("\\\""),
            0x5c => o.push_str("\\\\"),
            0x08 => o.push_str("\\b"),
            0x0c => o.push_str("\\f"),
            0x0a => o.push_str("\\n"),
            0x0d => o.push_str("\\r"),
            0x09 => o.push_str("\\t"),
            0x20..=0x7e => o.push(u as u8 as char),
            _ => o.push_str(&format!("\\u{u:04x}")),
        }
    }
    o
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace('\'', "&apos;")
}

/// Frame rates a `.dat` file may have (Rhubarb's Moho export's).
pub const DAT_FPS: std::ops::RangeInclusive<f64> = 24.0..=100.0;

/// Refuses a `.dat` frame rate outside [`DAT_FPS`]: the writer's check, which a caller may
/// run before the work that makes the cues.
pub fn check_dat_fps(fps: f64) -> Result<(), CueFormatError> {
    if DAT_FPS.contains(&fps) {
        Ok(())
    } else {
        Err(CueFormatError::FrameRate(fps))
    }
}

/// The cue file's text.
pub fn cue_file_string(
    track: &CueTrack,
    format: CueFormat,
    opts: &CueFileOptions,
) -> Result<String, CueFormatError> {
    let rest = rest(&opts.shapes);
    // Rhubarb writes one zero-length rest cue when there is nothing else.
    let cues: Vec<(u32, u32, MouthShape)> = if track.cues.is_empty() {
        vec![(0, 0, rest)]
    } else {
        track
            .cues
            .iter()
            .map(|c| (c.start_cs, c.end_cs, c.shape))
            .collect()
    };
    let mut o = String::new();
    match format {
        CueFormat::Tsv => {
            for c in track.cues.iter() {
                o.push_str(&format!("{}\t{}\n", secs(c.start_cs), c.shape));
            }
            o.push_str(&format!("{}\t{}\n", secs(track.duration_cs), rest));
        }
        CueFormat::Json => {
            o.push_str("{\n  \"metadata\": {\n");
            o.push_str(&format!(
                "    \"soundFile\": \"{}\",\n",
                json_escape(&opts.sound_file)
            ));
            o.push_str(&format!(
                "    \"duration\": {}\n  }},\n",
                secs(track.duration_cs)
            ));
            o.push_str("  \"mouthCues\": [\n");
            let lines: Vec<String> = cues
                .iter()
                .map(|(s, e, v)| {
                    format!(
                        "    {{ \"start\": {}, \"end\": {}, \"value\": \"{v}\" }}",
                        secs(*s),
                        secs(*e)
                    )
                })
                .collect();
            o.push_str(&lines.join(",\n"));
            o.push_str("\n  ]\n}\n");
        }
        CueFormat::Xml => {
            o.push_str(
                "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n<rhubarbResult>\n  <metadata>\n",
            );
            o.push_str(&format!(
                "    <soundFile>{}</soundFile>\n",
                xml_escape(&opts.sound_file)
            ));
            o.push_str(&format!(
                "    <duration>{}</duration>\n  </metadata>\n  <mouthCues>\n",
                secs(track.duration_cs)
            ));
            for (s, e, v) in &cues {
                o.push_str(&format!(
                    "    <mouthCue start=\"{}\" end=\"{}\">{v}</mouthCue>\n",
                    secs(*s),
                    secs(*e)
                ));
            }
            o.push_str("  </mouthCues>\n</rhubarbResult>\n");
        }
        CueFormat::Dat => {
            check_dat_fps(opts.dat_fps)?;
            let name = |s: MouthShape| {
                if opts.dat_preston_blair {
                    s.preston_blair().to_string()
                } else {
                    s.letter().to_string()
                }
            };
            let frame = |cs: u32| 1 + (opts.dat_fps * (cs as f64 / 100.0)) as u64;
            o.push_str("MohoSwitch1\n");
            let mut last = 0u64;
            for c in &track.cues {
                let f = frame(c.start_cs);
                if f == last {
                    // A cue shorter than a frame: the first cue in a frame wins.
                    continue;
                }
                o.push_str(&format!("{f} {}\n", name(c.shape)));
                last = f;
            }
            let mut f = frame(track.duration_cs);
            if f == last {
                f += 1;
            }
            o.push_str(&format!("{f} {}\n", name(rest)));
        }
    }
    Ok(o)
}

/// Writes the cue file in `format` atomically.
pub fn write_cues(
    path: &Path,
    track: &CueTrack,
    format: CueFormat,
    opts: &CueFileOptions,
) -> Result<(), super::super::AnimateError> {
    let text = cue_file_string(track, format, opts)?;
    crate::output::write_bytes_atomic(path, text.as_bytes()).map_err(|source| {
        super::super::AnimateError::CueWrite {
            path: path.display().to_string(),
            source,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::super::Cue;
    use super::*;
    use MouthShape::*;

    fn track() -> CueTrack {
        // Rhubarb 1.14 on HH 5–12, AY 12–40 in 60 cs writes X .00, D .05, B .26, X .40, X .60.
        CueTrack {
            duration_cs: 60,
            cues: vec![
                Cue {
                    start_cs: 0,
                    end_cs: 5,
                    shape: X,
                },
                Cue {
                    start_cs: 5,
                    end_cs: 26,
                    shape: D,
                },
                Cue {
                    start_cs: 26,
                    end_cs: 40,
                    shape: B,
                },
                Cue {
                    start_cs: 40,
                    end_cs: 60,
                    shape: X,
                },
            ],
        }
    }

    fn opts() -> CueFileOptions {
        CueFileOptions {
            sound_file: "/cwd/./hi.wav".into(),
            shapes: ShapeSet::default(),
            dat_fps: 24.0,
            dat_preston_blair: false,
        }
    }

    #[test]
    fn tsv_and_dat_match_rhubarb_output() {
        let t = cue_file_string(&track(), CueFormat::Tsv, &opts()).unwrap();
        assert_eq!(t, "0.00\tX\n0.05\tD\n0.26\tB\n0.40\tX\n0.60\tX\n");
        let mut o = opts();
        o.dat_preston_blair = true;
        let d = cue_file_string(&track(), CueFormat::Dat, &o).unwrap();
        assert_eq!(d, "MohoSwitch1\n1 rest\n2 AI\n7 etc\n10 rest\n15 rest\n");
    }

    #[test]
    fn json_and_xml_have_rhubarbs_fields_and_layout() {
        let j = cue_file_string(&track(), CueFormat::Json, &opts()).unwrap();
        assert!(j.starts_with("{\n  \"metadata\": {\n    \"soundFile\": \"/cwd/./hi.wav\",\n    \"duration\": 0.60\n  },\n  \"mouthCues\": [\n    { \"start\": 0.00, \"end\": 0.05, \"value\": \"X\" },\n"), "{j}");
        let v: serde_json::Value = serde_json::from_str(&j).unwrap();
        assert_eq!(v["mouthCues"][1]["value"], "D");
        let x = cue_file_string(&track(), CueFormat::Xml, &opts()).unwrap();
        assert!(
            x.contains("<mouthCue start=\"0.05\" end=\"0.26\">D</mouthCue>"),
            "{x}"
        );
        let empty = CueTrack {
            duration_cs: 0,
            cues: vec![],
        };
        let j = cue_file_string(&empty, CueFormat::Json, &opts()).unwrap();
        assert!(j.contains("{ \"start\": 0.00, \"end\": 0.00, \"value\": \"X\" }"));
        assert_eq!(
            cue_file_string(&empty, CueFormat::Tsv, &opts()).unwrap(),
            "0.00\tX\n"
        );
        assert_eq!(json_escape("naïve\"/"), "na\\u00efve\\\"/");
    }

    #[test]
    fn dat_frame_rate_is_checked() {
        let mut o = opts();
        o.dat_fps = 12.0;
        assert!(cue_file_string(&track(), CueFormat::Dat, &o).is_err());
    }
}
