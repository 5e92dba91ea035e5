//! The `.pts` landmark format (iBUG / 300-W): `version: 1`, `n_points: 68`, `{`, one `x y` line a
//! point, `}`. The reader takes what dlib and the 300-W tools write: a BOM, CRLF, extra
//! whitespace, a missing version line, `n_points:  68` with two spaces.

use super::{Shape, N_LANDMARKS};
use std::path::Path;

/// The largest coordinate (pixels, either side of zero) a `.pts` file may hold: far beyond
/// any image, small enough that squares and sums of a shape stay finite.
pub const MAX_COORDINATE_PX: f64 = 1e6;

/// Errors reading a `.pts` file; each names the file and the line.
#[derive(Debug, thiserror::Error)]
pub enum PtsError {
    /// The file could not be read.
    #[error("{path}")]
    Io {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The error underneath.
        source: std::io::Error,
    },
    /// The file is not a `.pts` of the expected points (the text says what).
    #[error("{path}:{line}: {message}")]
    Malformed {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The line of the file, counted from 1.
        line: usize,
        /// What is wrong, in words.
        message: String,
    },
    /// A point lies so far outside the frame it belongs to that it can only be a mistake.
    #[error("{path}: point {point} at ({x}, {y}) lies far outside the {width}x{height} frame (more than half a frame beyond its edge): one wrong landmark distorts the whole shape model")]
    OutsideFrame {
        /// The file.
        path: String,
        /// The point, counted from 1 as annotation tools number them.
        point: usize,
        /// Its coordinates.
        x: f64,
        /// Its coordinates.
        y: f64,
        /// The frame's size.
        width: u32,
        /// The frame's size.
        height: u32,
    },
}

/// Checks that every point of `shape` (read from `source`) lies within half a frame of the
/// `width`×`height` frame it annotates. A face may run off the frame's edge, so points a
/// little outside are fine; a point further out is a typing or export error.
pub fn check_in_frame(
    shape: &Shape,
    width: u32,
    height: u32,
    source: &str,
) -> Result<(), PtsError> {
    let (w, h) = (width as f64, height as f64);
    for (i, p) in shape.points.iter().enumerate() {
        if p.x < -0.5 * w || p.x > 1.5 * w || p.y < -0.5 * h || p.y > 1.5 * h {
            return Err(PtsError::OutsideFrame {
                path: source.to_string(),
                point: i + 1,
                x: p.x,
                y: p.y,
                width,
                height,
            });
        }
    }
    Ok(())
}

/// Reads a `.pts` file and checks it holds exactly `N_LANDMARKS` points.
pub fn read_pts(path: &Path) -> Result<Shape, PtsError> {
    let p = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| PtsError::Io {
        path: p.clone(),
        source,
    })?;
    let text = String::from_utf8_lossy(&bytes);
    parse_pts(&text, &p, Some(N_LANDMARKS))
}

/// Parses `.pts` text; `source` names it in errors. With `expected` set, any other point count
/// is an error.
pub fn parse_pts(text: &str, source: &str, expected: Option<usize>) -> Result<Shape, PtsError> {
    let bad = |line: usize, message: String| PtsError::Malformed {
        path: source.to_string(),
        line,
        message,
    };
    let text = text.trim_start_matches('\u{feff}');
    let mut declared: Option<usize> = None;
    let mut in_body = false;
    let mut closed = false;
    let mut points = Vec::new();
    let mut last_line = 0;
    for (i, raw) in text.lines().enumerate() {
        let ln = i + 1;
        last_line = ln;
        let line = raw.trim();
        if line.is_empty() {
            continue;
        }
        if closed {
            return Err(bad(
                ln,
                format!("unexpected {line:?} after the closing '}}'"),
            ));
        }
        if !in_body {
            if line == "{" {
                in_body = true;
                continue;
            }
            let (key, value) = match line.split_once(':') {
                Some((k, v)) => (k.trim().to_ascii_lowercase(), v.trim()),
                None => {
                    return Err(bad(
                        ln,
                        format!("expected 'version:', 'n_points:' or '{{', found {line:?}"),
                    ))
                }
            };
            match key.as_str() {
                "version" => {}
                "n_points" => {
                    declared = Some(value.parse().map_err(|_| {
                        bad(ln, format!("n_points {value:?} is not a whole number"))
                    })?)
                }
                _ => {
                    return Err(bad(
                        ln,
                        format!("unknown header key {key:?} (expected version or n_points)"),
                    ))
                }
            }
            continue;
        }
        if line == "}" {
            closed = true;
            continue;
        }
        let mut it = line.split_whitespace();
        let (x, y) = match (it.next(), it.next(), it.next()) {
            (Some(x), Some(y), None) => (x, y),
            _ => {
                return Err(bad(
                    ln,
                    format!("expected two numbers 'x y', found {line:?}"),
                ))
            }
        };
        let num = |s: &str| -> Result<f64, PtsError> {
            let v = s
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(ln, format!("{s:?} is not a finite number")))?;
            if v.abs() > MAX_COORDINATE_PX {
                return Err(bad(
                    ln,
                    format!("coordinate {v} is further than {MAX_COORDINATE_PX} px from the origin (not a landmark of any image)"),
                ));
            }
            Ok(v)
        };
        points.push((num(x)?, num(y)?));
    }
    if !in_body {
        return Err(bad(
            last_line.max(1),
            "no '{' opening the point list".into(),
        ));
    }
    if !closed {
        return Err(bad(last_line, "the point list is not closed by '}'".into()));
    }
    if let Some(n) = declared {
        if n != points.len() {
            return Err(bad(
                last_line,
                format!("n_points says {n} but the file lists {}", points.len()),
            ));
        }
    }
    if let Some(n) = expected {
        if n != points.len() {
            return Err(bad(
                last_line,
                format!(
                    "{} points, expected {n} (iBUG 68-point convention)",
                    points.len()
                ),
            ));
        }
    }
    if points.len() >= 2 && points.iter().all(|p| *p == points[0]) {
        return Err(bad(
            last_line,
            format!(
                "all {} points are the same ({} {}): a degenerate shape, not landmarks",
                points.len(),
                points[0].0,
                points[0].1
            ),
        ));
    }
    Ok(Shape::from_xy(&points))
}

/// The `.pts` text of a shape (full round-trip precision).
pub fn to_pts_string(shape: &Shape) -> String {
    let mut s = format!("version: 1\nn_points: {}\n{{\n", shape.len());
    for p in &shape.points {
        s.push_str(&format!("{} {}\n", p.x, p.y));
    }
    s.push_str("}\n");
    s
}

/// Writes a `.pts` file atomically.
pub fn write_pts(path: &Path, shape: &Shape) -> std::io::Result<()> {
    crate::output::write_bytes_atomic(path, to_pts_string(shape).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn body(n: usize) -> String {
        (0..n).map(|i| format!("{}.5 {}\n", i, 2 * i)).collect()
    }

    #[test]
    fn write_then_read_returns_the_shape() {
        let s = Shape::from_xy(
            &(0..68)
                .map(|i| (i as f64 / 3.0, 1.0 + i as f64))
                .collect::<Vec<_>>(),
        );
        let back = parse_pts(&to_pts_string(&s), "t.pts", Some(68)).unwrap();
        assert_eq!(back, s);
    }

    #[test]
    fn dlib_style_file_with_bom_crlf_and_no_version_is_read() {
        let text = format!(
            "\u{feff}n_points:  68\r\n{{\r\n{}}}\r\n",
            body(68).replace('\n', "  \r\n")
        );
        let s = parse_pts(&text, "d.pts", Some(68)).unwrap();
        assert_eq!(s.len(), 68);
        assert_eq!(s.points[3].x, 3.5);
    }

    #[test]
    fn wrong_point_count_is_an_error_naming_the_file() {
        let text = format!("version: 1\nn_points: 67\n{{\n{}}}\n", body(67));
        let err = parse_pts(&text, "short.pts", Some(68))
            .unwrap_err()
            .to_string();
        assert!(err.contains("short.pts") && err.contains("67"), "{err}");
    }

    #[test]
    fn bad_number_names_the_line() {
        let text = "version: 1\nn_points: 2\n{\n1 2\n3 x\n}\n";
        let err = parse_pts(text, "b.pts", None).unwrap_err().to_string();
        assert!(err.contains("b.pts:5"), "{err}");
    }

    #[test]
    fn absurd_or_degenerate_points_are_refused_naming_the_file() {
        let far = format!("n_points: 68\n{{\n1e300 2\n{}}}\n", body(67));
        let err = parse_pts(&far, "far.pts", Some(68))
            .unwrap_err()
            .to_string();
        assert!(err.contains("far.pts:3"), "{err}");
        let same = format!("n_points: 68\n{{\n{}}}\n", "5 5\n".repeat(68));
        let err = parse_pts(&same, "same.pts", Some(68))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("same.pts") && err.contains("degenerate"),
            "{err}"
        );
    }

    #[test]
    fn missing_closing_brace_is_an_error() {
        let text = "n_points: 1\n{\n1 2\n";
        assert!(parse_pts(text, "c.pts", None).is_err());
    }
}
