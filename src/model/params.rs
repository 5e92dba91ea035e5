//! Per-frame parameters `(pose, c)` and their CSV form:
//! `sentence,frame,scale,rotation_rad,tx_px,ty_px,c1,…,ct`, one row a frame.

use crate::geometry::Pose;
use nalgebra::DVector;
use std::io::Write;
use std::path::Path;

/// One frame's full description.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameParams {
    /// Similarity transform from the reference frame to the image.
    pub pose: Pose,
    /// The appearance parameters.
    pub c: DVector<f64>,
}

/// The parameter track of one sentence.
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    /// The sentence's id.
    pub sentence: String,
    /// One entry a frame, in order.
    pub frames: Vec<FrameParams>,
}

impl FrameParams {
    /// Whether the pose and every parameter are finite numbers.
    pub fn is_finite(&self) -> bool {
        self.pose.to_array().iter().all(|v| v.is_finite()) && self.c.iter().all(|v| v.is_finite())
    }
}

impl Params {
    /// Number of appearance parameters per frame (0 for an empty track).
    pub fn n_modes(&self) -> usize {
        self.frames.first().map_or(0, |f| f.c.len())
    }
}

/// The track `frames`, sampled at `from_fps`, resampled in time to `to_fps`: frame `k` of the
/// result shows time `k / to_fps`, its pose and `c` interpolated linearly between the two
/// input frames around that time (the last frame held past the end). The result covers the
/// same duration: `round(len · to_fps / from_fps)` frames (at least one for a non-empty
/// track). The same rate ([`crate::media::same_frame_rate`]: 29.97 and 30000/1001 are one)
/// returns the frames unchanged.
pub fn resample(frames: &[FrameParams], from_fps: f64, to_fps: f64) -> Vec<FrameParams> {
    if frames.is_empty() || crate::media::same_frame_rate(from_fps, to_fps) {
        return frames.to_vec();
    }
    let n = ((frames.len() as f64 * to_fps / from_fps).round() as usize).max(1);
    let last = frames.len() - 1;
    (0..n)
        .map(|k| {
            let x = k as f64 / to_fps * from_fps;
            let i = (x.floor() as usize).min(last);
            let j = (i + 1).min(last);
            let w = (x - i as f64).clamp(0.0, 1.0);
            let (a, b) = (&frames[i], &frames[j]);
            let mix = |p: f64, q: f64| p + (q - p) * w;
            FrameParams {
                pose: Pose {
                    scale: mix(a.pose.scale, b.pose.scale),
                    rotation_rad: mix(a.pose.rotation_rad, b.pose.rotation_rad),
                    tx_px: mix(a.pose.tx_px, b.pose.tx_px),
                    ty_px: mix(a.pose.ty_px, b.pose.ty_px),
                },
                c: &a.c + (&b.c - &a.c) * w,
            }
        })
        .collect()
}

/// Errors reading a parameters CSV.
#[derive(Debug, thiserror::Error)]
pub enum ParamsError {
    /// The file could not be read.
    #[error("{path}")]
    Io {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The error underneath.
        source: std::io::Error,
    },
    /// A line of the CSV is not what the header says (the text says what).
    #[error("{path}:{line}: {message}")]
    Malformed {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The line of the file, counted from 1.
        line: usize,
        /// What is wrong, in words.
        message: String,
    },
}

/// The CSV header for `t` appearance parameters.
pub(crate) fn csv_header(t: usize) -> String {
    let mut h = String::from("sentence,frame");
    for c in Pose::COLUMNS {
        h.push(',');
        h.push_str(c);
    }
    for i in 1..=t {
        h.push_str(&format!(",c{i}"));
    }
    h
}

/// A sentence id as a CSV field: as it is, or in double quotes (inner quotes doubled) when it
/// holds a comma or a quote or starts or ends with white space, which a reader would lose.
fn csv_field(s: &str) -> std::borrow::Cow<'_, str> {
    if s.contains([',', '"']) || s.trim() != s {
        format!("\"{}\"", s.replace('"', "\"\"")).into()
    } else {
        s.into()
    }
}

/// The fields of one CSV line: unquoted fields trimmed, quoted ones (`"…"`, `""` for a quote)
/// kept exactly. `Err` names what is wrong.
fn csv_fields(line: &str) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut rest = line;
    loop {
        let trimmed = rest.trim_start();
        if let Some(body) = trimmed.strip_prefix('"') {
            let mut field = String::new();
            let mut chars = body.char_indices();
            let after = loop {
                match chars.next() {
                    Some((i, '"')) if body[i + 1..].starts_with('"') => {
                        field.push('"');
                        chars.next();
                    }
                    Some((i, '"')) => break &body[i + 1..],
                    Some((_, c)) => field.push(c),
                    None => return Err(format!("field {} has no closing quote", out.len() + 1)),
                }
            };
            out.push(field);
            let after = after.trim_start();
            match after.strip_prefix(',') {
                Some(r) => rest = r,
                None if after.is_empty() => return Ok(out),
                None => {
                    return Err(format!(
                        "field {} has text after its closing quote",
                        out.len()
                    ))
                }
            }
        } else {
            match rest.split_once(',') {
                Some((f, r)) => {
                    out.push(f.trim().to_string());
                    rest = r;
                }
                None => {
                    out.push(rest.trim().to_string());
                    return Ok(out);
                }
            }
        }
    }
}

/// Writes tracks to CSV (atomically). Values are printed with full round-trip precision;
/// a sentence id with a comma or a quote is quoted. An id with a line break is refused.
pub fn write_csv(path: &Path, tracks: &[Params]) -> std::io::Result<()> {
    if let Some(t) = tracks.iter().find(|t| t.sentence.contains(['\n', '\r'])) {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("sentence id {:?} holds a line break", t.sentence),
        ));
    }
    for t in tracks {
        if let Some(k) = t.frames.iter().position(|f| !f.is_finite()) {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!(
                    "sentence {:?}, frame {k}: a parameter is not finite; nothing written",
                    t.sentence
                ),
            ));
        }
    }
    let t = tracks.iter().map(|p| p.n_modes()).max().unwrap_or(0);
    crate::output::write_atomic(path, |w| {
        writeln!(w, "{}", csv_header(t))?;
        for track in tracks {
            let id = csv_field(&track.sentence);
            for (k, f) in track.frames.iter().enumerate() {
                write!(w, "{id},{k}")?;
                for v in f.pose.to_array() {
                    write!(w, ",{v}")?;
                }
                for v in f.c.iter() {
                    write!(w, ",{v}")?;
                }
                writeln!(w)?;
            }
        }
        Ok(())
    })
}

/// Reads tracks from CSV, in the order sentences first appear; frames must be numbered
/// 0, 1, 2, … within each sentence.
pub fn read_csv(path: &Path) -> Result<Vec<Params>, ParamsError> {
    let p = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ParamsError::Io {
        path: p.clone(),
        source,
    })?;
    parse_csv(&text, &p)
}

/// Parses CSV text; `source` names it in errors.
pub fn parse_csv(text: &str, source: &str) -> Result<Vec<Params>, ParamsError> {
    let bad = |line: usize, message: String| ParamsError::Malformed {
        path: source.to_string(),
        line,
        message,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines
        .next()
        .ok_or_else(|| bad(1, "empty file (expected a header line)".into()))?;
    let cols: Vec<&str> = header
        .trim_start_matches('\u{feff}')
        .split(',')
        .map(str::trim)
        .collect();
    let expected_head = [
        "sentence",
        "frame",
        "scale",
        "rotation_rad",
        "tx_px",
        "ty_px",
    ];
    if cols.len() < 6 || cols[..6] != expected_head {
        return Err(bad(
            1,
            format!("header must start with {}", expected_head.join(",")),
        ));
    }
    let t = cols.len() - 6;
    let mut tracks: Vec<Params> = Vec::new();
    for (i, line) in lines {
        let ln = i + 1;
        let fields = csv_fields(line).map_err(|m| bad(ln, m))?;
        if fields.len() != cols.len() {
            return Err(bad(
                ln,
                format!(
                    "{} fields, expected {} as in the header",
                    fields.len(),
                    cols.len()
                ),
            ));
        }
        let sentence = fields[0].clone();
        let frame: usize = fields[1].parse().map_err(|_| {
            bad(
                ln,
                format!("frame {:?} is not a non-negative integer", fields[1]),
            )
        })?;
        let mut nums = Vec::with_capacity(4 + t);
        for (j, f) in fields[2..].iter().enumerate() {
            let v: f64 = f.parse().map_err(|_| {
                bad(
                    ln,
                    format!(
                        "column {} ({}) value {:?} is not a number",
                        j + 3,
                        cols[j + 2],
                        f
                    ),
                )
            })?;
            if !v.is_finite() {
                return Err(bad(
                    ln,
                    format!("column {} ({}) is not finite", j + 3, cols[j + 2]),
                ));
            }
            nums.push(v);
        }
        let pose = Pose::from_array([nums[0], nums[1], nums[2], nums[3]]);
        let c = DVector::from_column_slice(&nums[4..]);
        let idx = match tracks.iter().position(|tr| tr.sentence == sentence) {
            Some(k) => k,
            None => {
                tracks.push(Params {
                    sentence: sentence.clone(),
                    frames: Vec::new(),
                });
                tracks.len() - 1
            }
        };
        let track = &mut tracks[idx];
        if frame != track.frames.len() {
            return Err(bad(
                ln,
                format!(
                    "sentence {sentence:?}: frame {frame} out of order (expected {})",
                    track.frames.len()
                ),
            ));
        }
        track.frames.push(FrameParams { pose, c });
    }
    Ok(tracks)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resampling_interpolates_between_frames_and_keeps_the_duration() {
        let f = |c: f64| FrameParams {
            pose: Pose::IDENTITY,
            c: DVector::from_vec(vec![c, -c]),
        };
        let track: Vec<FrameParams> = (0..25).map(|k| f(k as f64)).collect();
        let out = resample(&track, 25.0, 30.0);
        assert_eq!(out.len(), 30);
        // Frame 6 at 30 fps is t = 0.2 s = frame 5 at 25 fps; frame 1 is t = 1/30 s.
        assert!((out[6].c[0] - 5.0).abs() < 1e-12);
        assert!((out[1].c[0] - 25.0 / 30.0).abs() < 1e-12);
        assert!((out[1].c[1] + 25.0 / 30.0).abs() < 1e-12);
        // Not a repeated frame: every output frame differs from the one before.
        assert!(out.windows(2).all(|w| w[1].c[0] > w[0].c[0]));
        assert_eq!(resample(&track, 25.0, 12.5).len(), 13);
        assert_eq!(resample(&track, 25.0, 25.0), track);
        assert_eq!(resample(&track, 30000.0 / 1001.0, 29.97), track);
    }

    #[test]
    fn csv_round_trip_is_exact() {
        let track = Params {
            sentence: "s01".into(),
            frames: (0..3)
                .map(|k| FrameParams {
                    pose: Pose {
                        scale: 1.0 + k as f64 * 0.1,
                        rotation_rad: 0.01,
                        tx_px: 180.3,
                        ty_px: 144.0 / 3.0,
                    },
                    c: DVector::from_vec(vec![0.1 / 3.0, -2.0, k as f64]),
                })
                .collect(),
        };
        let dir = std::env::temp_dir().join(format!("mp-params-{}", std::process::id()));
        let path = dir.join("p.csv");
        write_csv(&path, std::slice::from_ref(&track)).unwrap();
        let back = read_csv(&path).unwrap();
        assert_eq!(back, vec![track]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn sentence_ids_with_commas_and_quotes_survive_the_round_trip() {
        let track = |id: &str| Params {
            sentence: id.into(),
            frames: vec![FrameParams {
                pose: Pose {
                    scale: 1.0,
                    rotation_rad: 0.0,
                    tx_px: 1.0,
                    ty_px: 2.0,
                },
                c: DVector::from_vec(vec![0.5]),
            }],
        };
        let tracks = vec![
            track("take 1, left"),
            track("say \"hi\""),
            track(" padded "),
        ];
        let dir = std::env::temp_dir().join(format!("mp-params-q-{}", std::process::id()));
        let path = dir.join("p.csv");
        write_csv(&path, &tracks).unwrap();
        assert_eq!(read_csv(&path).unwrap(), tracks);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn malformed_rows_name_the_line() {
        let text = "sentence,frame,scale,rotation_rad,tx_px,ty_px,c1\ns,0,1,0,0,0,x\n";
        let err = parse_csv(text, "p.csv").unwrap_err().to_string();
        assert!(err.contains("p.csv:2"), "{err}");
        assert!(err.contains("c1"), "{err}");
    }
}
