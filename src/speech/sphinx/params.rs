//! `feat.params`: how the acoustic model's features were computed (`-name value` pairs).

use super::ModelFileError;
use std::ops::Range;

/// How cepstra are taken from the log mel spectrum.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Transform {
    /// Orthonormal DCT-II (`-transform dct`).
    Dct,
    /// Sphinx's original cosine transform (`legacy`, the default).
    Legacy,
    /// HTK's DCT (`htk`).
    Htk,
}

/// Cepstral mean normalisation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cmn {
    /// Subtract the mean over the whole utterance.
    Batch,
    /// A running mean, started from `cmninit`.
    Live,
    /// No normalisation.
    None,
}

/// The front-end parameters, with Sphinx's defaults for what the file leaves out.
#[derive(Clone, Debug, PartialEq)]
pub struct FeatParams {
    /// Audio rate the model expects (`-samprate`).
    pub sample_rate_hz: f64,
    /// Frames a second (`-frate`).
    pub frame_rate_hz: f64,
    /// Analysis window (`-wlen`).
    pub window_s: f64,
    /// Pre-emphasis coefficient (`-alpha`).
    pub pre_emphasis: f64,
    /// FFT size (`-nfft`).
    pub n_fft: usize,
    /// Mel filters (`-nfilt`).
    pub n_filters: usize,
    /// Lowest filter edge (`-lowerf`).
    pub lower_hz: f64,
    /// Highest filter edge (`-upperf`).
    pub upper_hz: f64,
    /// Cepstra kept (`-ncep`).
    pub n_cep: usize,
    /// Sine lifter length, 0 for none (`-lifter`).
    pub lifter: usize,
    /// Cepstral transform (`-transform`).
    pub transform: Transform,
    /// Filters of unit area (`-unit_area`).
    pub unit_area: bool,
    /// Filter corners on FFT bins (`-round_filters`).
    pub round_filters: bool,
    /// Cepstral mean normalisation (`-cmn`).
    pub cmn: Cmn,
    /// Starting mean for live normalisation (`-cmninit`).
    pub cmn_init: Vec<f32>,
    /// Remove each frame's mean (`-remove_dc`).
    pub remove_dc: bool,
    /// Sphinx's spectral noise removal (`-remove_noise`).
    pub remove_noise: bool,
    /// The feature streams as ranges of the 39-dimensional `1s_c_d_dd` vector.
    pub streams: Vec<Range<usize>>,
    /// Options the file sets that this front end does not implement (reported, not silently
    /// dropped).
    pub ignored: Vec<String>,
}

impl Default for FeatParams {
    fn default() -> Self {
        FeatParams {
            sample_rate_hz: 16000.0,
            frame_rate_hz: 100.0,
            window_s: 0.025625,
            pre_emphasis: 0.97,
            n_fft: 512,
            n_filters: 40,
            lower_hz: 133.33334,
            upper_hz: 6855.4976,
            n_cep: 13,
            lifter: 0,
            transform: Transform::Legacy,
            unit_area: true,
            round_filters: true,
            cmn: Cmn::Live,
            cmn_init: vec![40.0, 3.0, -1.0],
            remove_dc: false,
            remove_noise: false,
            // One stream of all 39 values (a list, since a model may split them).
            #[allow(clippy::single_range_in_vec_init)]
            streams: vec![0..39],
            ignored: Vec::new(),
        }
    }
}

impl FeatParams {
    /// Parses a `feat.params` file.
    pub fn parse(text: &str, file: &str) -> Result<FeatParams, ModelFileError> {
        let mut p = FeatParams::default();
        let mut words = text.split_whitespace();
        let line_of = |name: &str| {
            text.lines()
                .position(|l| l.split_whitespace().next() == Some(name))
                .map_or(0, |i| i + 1)
        };
        while let Some(name) = words.next() {
            let line = line_of(name);
            let err = |m: String| ModelFileError::new(file, format!("line {line}: {m}"));
            let Some(key) = name.strip_prefix('-') else {
                return Err(err(format!(
                    "expected an option like -nfilt, found {name:?}"
                )));
            };
            let value = words
                .next()
                .ok_or_else(|| err(format!("{name} has no value")))?;
            let num = || {
                value
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| err(format!("{name} {value:?} is not a number")))
            };
            let int = |max: usize| {
                value
                    .parse::<usize>()
                    .ok()
                    .filter(|&v| v <= max)
                    .ok_or_else(|| {
                        err(format!(
                            "{name} {value:?} is not a whole number up to {max}"
                        ))
                    })
            };
            let yes = || match value {
                "yes" | "true" | "1" => Ok(true),
                "no" | "false" | "0" => Ok(false),
                _ => Err(err(format!("{name} {value:?}: expected yes or no"))),
            };
            match key {
                "samprate" => p.sample_rate_hz = num()?,
                "frate" => p.frame_rate_hz = num()?,
                "wlen" => p.window_s = num()?,
                "alpha" => p.pre_emphasis = num()?,
                "nfft" => p.n_fft = int(1 << 14)?,
                "nfilt" => p.n_filters = int(256)?,
                "lowerf" => p.lower_hz = num()?,
                "upperf" => p.upper_hz = num()?,
                "ncep" => p.n_cep = int(64)?,
                "lifter" => p.lifter = int(1000)?,
                "unit_area" => p.unit_area = yes()?,
                "round_filters" => p.round_filters = yes()?,
                "remove_dc" => p.remove_dc = yes()?,
                "remove_noise" => p.remove_noise = yes()?,
                "transform" => {
                    p.transform = match value {
                        "dct" => Transform::Dct,
                        "legacy" => Transform::Legacy,
                        "htk" => Transform::Htk,
                        _ => return Err(err(format!("unknown -transform {value:?}"))),
                    }
                }
                "feat" => {
                    if value != "1s_c_d_dd" {
                        return Err(err(format!(
                            "-feat {value}: only 1s_c_d_dd features are supported"
                        )));
                    }
                }
                "svspec" => p.streams = parse_svspec(value).map_err(err)?,
                "cmn" => {
                    p.cmn = match value {
                        "batch" | "current" => Cmn::Batch,
                        "live" | "prior" => Cmn::Live,
                        "none" => Cmn::None,
                        _ => return Err(err(format!("unknown -cmn {value:?}"))),
                    }
                }
                "cmninit" => {
                    p.cmn_init = value
                        .split(',')
                        .map(|v| v.trim().parse::<f32>())
                        .collect::<Result<_, _>>()
                        .map_err(|_| err(format!("-cmninit {value:?} is not a list of numbers")))?
                }
                "agc" | "varnorm" | "dither" | "remove_silence" | "doublebw" => {
                    let off = matches!(value, "none" | "no" | "false");
                    if !off {
                        if key == "doublebw" || key == "varnorm" {
                            return Err(err(format!("-{key} {value} is not supported")));
                        }
                        p.ignored.push(format!("-{key} {value}"));
                    }
                }
                "model" | "topn" | "mmap" | "lda" | "ldadim" | "ncep_lda" => {}
                _ => p.ignored.push(format!("-{key} {value}")),
            }
        }
        p.check().map_err(|m| ModelFileError::new(file, m))?;
        Ok(p)
    }

    fn check(&self) -> Result<(), String> {
        let shift = self.frame_shift();
        let size = self.frame_size();
        if !(self.sample_rate_hz >= 1000.0 && self.sample_rate_hz <= 192_000.0) {
            return Err(format!(
                "sample rate {} Hz is out of range",
                self.sample_rate_hz
            ));
        }
        if shift < 2 || size < shift || size > self.n_fft || !self.n_fft.is_power_of_two() {
            return Err(format!(
                "frames of {size} samples every {shift} do not fit an FFT of {}",
                self.n_fft
            ));
        }
        if !(self.lower_hz >= 0.0 && self.lower_hz < self.upper_hz)
            || self.upper_hz > self.sample_rate_hz / 2.0 + 1.0
        {
            return Err(format!(
                "filter bank {}–{} Hz does not fit below half the sample rate",
                self.lower_hz, self.upper_hz
            ));
        }
        if self.n_filters < 2 || self.n_cep == 0 || self.n_cep > self.n_filters {
            return Err(format!(
                "{} cepstra from {} filters",
                self.n_cep, self.n_filters
            ));
        }
        let dim = 3 * self.n_cep;
        let mut next = 0;
        for s in &self.streams {
            if s.start != next || s.end <= s.start {
                return Err(format!(
                    "feature streams {:?} do not tile 0..{dim}",
                    self.streams
                ));
            }
            next = s.end;
        }
        if next != dim {
            return Err(format!(
                "feature streams {:?} do not tile 0..{dim}",
                self.streams
            ));
        }
        Ok(())
    }

    /// Samples between frame starts.
    pub fn frame_shift(&self) -> usize {
        (self.sample_rate_hz / self.frame_rate_hz + 0.5) as usize
    }

    /// Samples in a frame's window.
    pub fn frame_size(&self) -> usize {
        (self.window_s * self.sample_rate_hz + 0.5) as usize
    }

    /// The feature dimension (cepstra, Δ, Δ²).
    pub fn dim(&self) -> usize {
        3 * self.n_cep
    }
}

fn parse_svspec(v: &str) -> Result<Vec<Range<usize>>, String> {
    v.split('/')
        .map(|part| {
            let (a, b) = part
                .split_once('-')
                .ok_or_else(|| format!("-svspec {v:?}: expected ranges like 0-12/13-25"))?;
            let a: usize = a.trim().parse().map_err(|_| format!("-svspec {v:?}"))?;
            let b: usize = b.trim().parse().map_err(|_| format!("-svspec {v:?}"))?;
            if b < a || b > 4096 {
                return Err(format!("-svspec {v:?}: range {a}-{b}"));
            }
            Ok(a..b + 1)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_shipped_parameters() {
        let p = FeatParams::parse(
            "-lowerf 130\n-upperf 6800\n-nfilt 25\n-transform dct\n-lifter 22\n-feat 1s_c_d_dd\n-svspec 0-12/13-25/26-38\n-agc none\n-cmn batch\n-varnorm no\n-model ptm\n-cmninit 41.00,-5.29\n",
            "feat.params",
        )
        .unwrap();
        assert_eq!(p.n_filters, 25);
        assert_eq!(p.transform, Transform::Dct);
        assert_eq!(p.streams, vec![0..13, 13..26, 26..39]);
        assert_eq!(p.cmn, Cmn::Batch);
        assert_eq!((p.frame_shift(), p.frame_size()), (160, 410));
        assert!(p.ignored.is_empty());
    }

    #[test]
    fn bad_values_name_the_line() {
        let e = FeatParams::parse("-nfilt 25\n-upperf lots\n", "feat.params")
            .unwrap_err()
            .to_string();
        assert!(e.contains("feat.params") && e.contains("line 2"), "{e}");
        let e = FeatParams::parse("-feat s2_4x\n", "feat.params")
            .unwrap_err()
            .to_string();
        assert!(e.contains("1s_c_d_dd"), "{e}");
        let e = FeatParams::parse("-upperf 9000\n", "f")
            .unwrap_err()
            .to_string();
        assert!(e.contains("half the sample rate"), "{e}");
    }
}
