//! Analysis of equivalence-test results: per model, the mean slider level and its standard
//! error over every match (viewers × repeats), and a plot like the paper's Figure 5.

use super::results::{read_results, ResultRow};
use crate::eval::plot::{plot_lines, plot_lines_log_x, Series};
use crate::eval::EvalError;
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};

/// One model's figures.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModelSummary {
    /// The test video's name.
    pub model: String,
    /// Matches pooled (viewers × repeats).
    pub n: usize,
    /// Distinct viewers.
    pub viewers: usize,
    /// Mean slider level the viewers (or the observer) matched.
    pub mean_level: f64,
    /// Sample standard deviation (n − 1); 0 when n < 2.
    pub sd_level: f64,
    /// Standard error of the mean, sd / √n; 0 when n < 2.
    pub se_level: f64,
}

/// The analysis of one or more results files.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Analysis {
    /// The results files read.
    pub files: Vec<PathBuf>,
    /// Matches read.
    pub n_matches: usize,
    /// Models ordered by the number in their name (e.g. `t1, t2, t14`), then by name.
    pub models: Vec<ModelSummary>,
}

/// The first run of digits in a name, as a number (`t14` → 14).
pub(crate) fn name_number(name: &str) -> Option<f64> {
    let start = name.find(|c: char| c.is_ascii_digit())?;
    let digits: String = name[start..]
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.')
        .collect();
    digits.trim_end_matches('.').parse().ok()
}

/// Summarises rows already read.
pub fn analyse_rows(files: Vec<PathBuf>, rows: &[ResultRow]) -> Analysis {
    let mut names: Vec<&str> = rows.iter().map(|r| r.model.as_str()).collect();
    names.sort();
    names.dedup();
    names.sort_by(|a, b| {
        let (na, nb) = (name_number(a), name_number(b));
        match (na, nb) {
            (Some(x), Some(y)) => x.total_cmp(&y).then(a.cmp(b)),
            (Some(_), None) => std::cmp::Ordering::Less,
            (None, Some(_)) => std::cmp::Ordering::Greater,
            (None, None) => a.cmp(b),
        }
    });
    let models = names
        .into_iter()
        .map(|m| {
            let levels: Vec<f64> = rows
                .iter()
                .filter(|r| r.model == m)
                .map(|r| r.level)
                .collect();
            let mut viewers: Vec<&str> = rows
                .iter()
                .filter(|r| r.model == m)
                .map(|r| r.viewer.as_str())
                .collect();
            viewers.sort();
            viewers.dedup();
            let n = levels.len();
            let mean = levels.iter().sum::<f64>() / n as f64;
            let sd = if n < 2 {
                0.0
            } else {
                (levels.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
            };
            ModelSummary {
                model: m.to_string(),
                n,
                viewers: viewers.len(),
                mean_level: mean,
                sd_level: sd,
                se_level: if n < 2 { 0.0 } else { sd / (n as f64).sqrt() },
            }
        })
        .collect();
    Analysis {
        files,
        n_matches: rows.len(),
        models,
    }
}

/// Reads every results file and summarises all their matches together.
pub fn analyse(results: &[PathBuf]) -> Result<Analysis, EvalError> {
    if results.is_empty() {
        return Err(EvalError::Invalid("no results files given".into()));
    }
    let mut rows = Vec::new();
    for p in results {
        rows.extend(read_results(p)?);
    }
    if rows.is_empty() {
        return Err(EvalError::Invalid(format!(
            "{}: no matches in the results files",
            results
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    Ok(analyse_rows(results.to_vec(), &rows))
}

/// Writes `dir/summary.csv` and the Figure-5-like plot `dir/quality.png` and `.svg`: mean level
/// per model, error bars ±2 s.e. The x axis is the number in each model's name (log scale
/// when it spans a decade or more, as the paper's mode counts 1…207 do), else the model's rank.
pub fn write_report(dir: &Path, analysis: &Analysis) -> Result<Vec<PathBuf>, EvalError> {
    crate::output::create_folder(dir).map_err(|e| EvalError::io(dir, e))?;
    let csv = dir.join("summary.csv");
    crate::output::write_atomic(&csv, |w| {
        writeln!(w, "model,n,viewers,mean_level,sd_level,se_level")?;
        for m in &analysis.models {
            writeln!(
                w,
                "{},{},{},{:.4},{:.4},{:.4}",
                m.model, m.n, m.viewers, m.mean_level, m.sd_level, m.se_level
            )?;
        }
        Ok(())
    })
    .map_err(|e| EvalError::io(&csv, e))?;
    let numbers: Vec<Option<f64>> = analysis
        .models
        .iter()
        .map(|m| name_number(&m.model))
        .collect();
    let mut xs: Vec<f64> = numbers.iter().flatten().copied().collect();
    xs.dedup();
    let by_number = xs.len() == analysis.models.len();
    let points: Vec<(f64, f64, f64)> = analysis
        .models
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let x = if by_number {
                numbers[i].unwrap_or(0.0)
            } else {
                (i + 1) as f64
            };
            (x, m.mean_level, 2.0 * m.se_level)
        })
        .collect();
    let log_x = by_number
        && xs.iter().all(|&x| x > 0.0)
        && xs.last().copied().unwrap_or(1.0) / xs.first().copied().unwrap_or(1.0) >= 10.0;
    let x_label = if by_number {
        "modes (number in model name)"
    } else {
        "model (rank)"
    };
    let series = [Series {
        name: "mean level ±2 s.e.".into(),
        points,
    }];
    let mut written = vec![csv];
    for ext in ["png", "svg"] {
        let path = dir.join(format!("quality.{ext}"));
        let title = "Perceived quality (0 worst, 15 best)";
        if log_x {
            plot_lines_log_x(&path, title, x_label, "equivalent level", &series)?;
        } else {
            plot_lines(&path, title, x_label, "equivalent level", &series)?;
        }
        written.push(path);
    }
    Ok(written)
}
