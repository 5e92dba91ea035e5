//! The results file of the equivalence test: one CSV line a match, appended and synced as it
//! happens so a crash loses nothing. People and the objective observer write the same format.

use crate::eval::EvalError;
use std::fs::OpenOptions;
use std::io::Write;
use std::path::Path;

/// The header line of every results file.
pub const HEADER: &str = "viewer,trial,model,level,unix_time_s,response_s";

/// One match: who, which trial, which model, the slider level chosen, when, and how long the
/// trial took.
#[derive(Clone, Debug, PartialEq)]
pub struct ResultRow {
    /// Who matched.
    pub viewer: String,
    /// The trial, counted from 0.
    pub trial: usize,
    /// The model's name (`t14`: resynthesis with 14 modes).
    pub model: String,
    /// Slider level, 0 (most degraded) to 15 (untouched).
    pub level: f64,
    /// When, seconds since 1970.
    pub unix_time_s: f64,
    /// How long the match took, seconds.
    pub response_s: f64,
}

/// Whether `s` can stand in a results file field (non-empty, no comma, quote or line break).
pub(crate) fn valid_name(s: &str) -> bool {
    !s.is_empty() && s.len() <= 200 && !s.chars().any(|c| c == ',' || c == '"' || c.is_control())
}

impl ResultRow {
    /// The row as one CSV line (no newline).
    pub(crate) fn to_line(&self) -> String {
        format!(
            "{},{},{},{},{:.3},{:.3}",
            self.viewer, self.trial, self.model, self.level, self.unix_time_s, self.response_s
        )
    }

    fn check(&self) -> Result<(), EvalError> {
        if !valid_name(&self.viewer) || !valid_name(&self.model) {
            return Err(EvalError::Invalid(format!(
                "viewer {:?} / model {:?}: names must be non-empty, without commas, quotes or control characters",
                self.viewer, self.model
            )));
        }
        if !self.level.is_finite() {
            return Err(EvalError::Invalid(format!(
                "level {} is not finite",
                self.level
            )));
        }
        Ok(())
    }
}

/// Appends one row to `path` (writing the header first if the file is new or empty) and
/// syncs it to disk before returning.
pub fn append_result(path: &Path, row: &ResultRow) -> Result<(), EvalError> {
    row.check()?;
    let mut f = OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(|e| EvalError::io(path, e))?;
    let empty = f.metadata().map_err(|e| EvalError::io(path, e))?.len() == 0;
    let mut text = String::new();
    if empty {
        text.push_str(HEADER);
        text.push('\n');
    }
    text.push_str(&row.to_line());
    text.push('\n');
    f.write_all(text.as_bytes())
        .and_then(|_| f.sync_data())
        .map_err(|e| EvalError::io(path, e))
}

/// Writes a whole results file atomically (used by the objective observer).
pub fn write_results(path: &Path, rows: &[ResultRow]) -> Result<(), EvalError> {
    for r in rows {
        r.check()?;
    }
    crate::output::write_atomic(path, |w| {
        writeln!(w, "{HEADER}")?;
        for r in rows {
            writeln!(w, "{}", r.to_line())?;
        }
        Ok(())
    })
    .map_err(|e| EvalError::io(path, e))
}

/// Reads a results file, naming the line of any malformed row.
pub fn read_results(path: &Path) -> Result<Vec<ResultRow>, EvalError> {
    let text = std::fs::read_to_string(path).map_err(|e| EvalError::io(path, e))?;
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, h)) if h.trim() == HEADER => {}
        Some((_, h)) => {
            return Err(EvalError::format(
                path,
                format!("line 1: expected header {HEADER:?}, found {h:?}"),
            ))
        }
        None => {
            return Err(EvalError::format(
                path,
                "empty file: expected a header line",
            ))
        }
    }
    let mut rows = Vec::new();
    for (i, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let bad =
            |what: &str| EvalError::format(path, format!("line {}: {what} in {line:?}", i + 1));
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 6 {
            return Err(bad(&format!(
                "expected 6 comma-separated fields, found {}",
                f.len()
            )));
        }
        let num = |s: &str, name: &str| -> Result<f64, EvalError> {
            s.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(&format!("{name} {s:?} is not a number")))
        };
        let row = ResultRow {
            viewer: f[0].to_string(),
            trial: f[1]
                .trim()
                .parse()
                .map_err(|_| bad(&format!("trial {:?} is not a whole number", f[1])))?,
            model: f[2].to_string(),
            level: num(f[3], "level")?,
            unix_time_s: num(f[4], "unix_time_s")?,
            response_s: num(f[5], "response_s")?,
        };
        if row.viewer.is_empty() || row.model.is_empty() {
            return Err(bad("empty viewer or model"));
        }
        rows.push(row);
    }
    Ok(rows)
}

/// Reads a results file to resume from, recovering from a torn last line: every row is
/// written with its line break in one write, so a last line without one is the remains of a
/// write cut short (power loss, kill -9). That line is removed from the file (saved beside it
/// as `NAME.torn`) so new rows append cleanly, and the second value says what was dropped.
/// A damaged line anywhere else is still an error.
pub fn recover_results(path: &Path) -> Result<(Vec<ResultRow>, Option<String>), EvalError> {
    let bytes = std::fs::read(path).map_err(|e| EvalError::io(path, e))?;
    let cut = match bytes.last() {
        None | Some(b'\n') => None,
        Some(_) => Some(bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1)),
    };
    let Some(cut) = cut else {
        return Ok((read_results(path)?, None));
    };
    let line = bytes[..cut].iter().filter(|&&b| b == b'\n').count() + 1;
    let torn = &bytes[cut..];
    let aside = path.with_file_name(format!(
        "{}.torn",
        path.file_name().unwrap_or_default().to_string_lossy()
    ));
    crate::output::write_bytes_atomic(&aside, torn).map_err(|e| EvalError::io(&aside, e))?;
    if cut == 0 {
        // Not even the header is whole: start the file again.
        std::fs::remove_file(path).map_err(|e| EvalError::io(path, e))?;
    } else {
        let f = OpenOptions::new()
            .write(true)
            .open(path)
            .map_err(|e| EvalError::io(path, e))?;
        f.set_len(cut as u64)
            .and_then(|_| f.sync_all())
            .map_err(|e| EvalError::io(path, e))?;
    }
    let rows = if cut == 0 {
        Vec::new()
    } else {
        read_results(path)?
    };
    let warning = format!(
        "{}: line {line} was torn ({} bytes without a line break, from a write cut short); dropped it and kept the {} complete rows before it (the torn bytes are in {})",
        path.display(),
        torn.len(),
        rows.len(),
        aside.display()
    );
    Ok((rows, Some(warning)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn appended_rows_read_back() {
        let dir = std::env::temp_dir().join(format!("mp-results-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("r.csv");
        let _ = std::fs::remove_file(&path);
        let row = |t: usize, l: f64| ResultRow {
            viewer: "v1".into(),
            trial: t,
            model: "t14".into(),
            level: l,
            unix_time_s: 1.5,
            response_s: 2.25,
        };
        append_result(&path, &row(0, 7.5)).unwrap();
        append_result(&path, &row(1, 3.0)).unwrap();
        assert_eq!(read_results(&path).unwrap(), vec![row(0, 7.5), row(1, 3.0)]);
        std::fs::write(&path, format!("{HEADER}\nv1,0,t1,abc,0,0\n")).unwrap();
        let e = read_results(&path).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("level"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_torn_last_line_is_dropped_and_the_rest_kept() {
        let dir = std::env::temp_dir().join(format!("mp-torn-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("r.csv");
        let row = |t: usize| ResultRow {
            viewer: "v1".into(),
            trial: t,
            model: "t14".into(),
            level: 7.5,
            unix_time_s: 1.5,
            response_s: 2.25,
        };
        let _ = std::fs::remove_file(&path);
        append_result(&path, &row(0)).unwrap();
        append_result(&path, &row(1)).unwrap();
        let mut f = OpenOptions::new().append(true).open(&path).unwrap();
        f.write_all(b"v1,2,t1").unwrap();
        drop(f);
        assert!(read_results(&path).is_err());
        let (rows, warning) = recover_results(&path).unwrap();
        assert_eq!(rows.len(), 2);
        let w = warning.unwrap();
        assert!(w.contains("line 4") && w.contains("7 bytes"), "{w}");
        assert_eq!(std::fs::read(dir.join("r.csv.torn")).unwrap(), b"v1,2,t1");
        append_result(&path, &row(2)).unwrap();
        assert_eq!(read_results(&path).unwrap().len(), 3);
        // A whole file reads as it is.
        let (rows, warning) = recover_results(&path).unwrap();
        assert_eq!((rows.len(), warning), (3, None));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
