//! How close an alignment's phone boundaries are to a reference (hand labels or a talker's
//! exact labels): the two phone sequences are matched by edit distance, and every reference
//! boundary whose two phones both match consecutive phones of the alignment is compared.

use crate::phonetics::{Alignment, Phone};

/// Reference segments shorter than this are dropped before matching (label tools leave
/// slivers such as a 20 µs silence at the end of a file).
pub const SLIVER_S: f64 = 0.001;

/// One compared boundary.
#[derive(Clone, Debug, PartialEq)]
pub struct BoundaryError {
    /// The reference phones either side.
    pub left: Phone,
    /// The reference phone after the boundary.
    pub right: Phone,
    /// Reference time of the boundary.
    pub reference_s: f64,
    /// Ours minus the reference, in seconds.
    pub error_s: f64,
    /// Whether both phones matched ours; if not, the error is to our nearest boundary.
    pub matched: bool,
}

/// Summary figures over many boundaries.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct BoundaryStats {
    /// Reference boundaries compared.
    pub boundaries: usize,
    /// Of those, the ones whose phones ours does not have in order (compared with our
    /// nearest boundary instead).
    pub unmatched: usize,
    /// Mean absolute error, seconds.
    pub mean_abs_s: f64,
    /// Median absolute error, seconds.
    pub median_abs_s: f64,
    /// Mean signed error (ours later than the reference is positive).
    pub bias_s: f64,
    /// Share within 10 ms.
    pub within_10ms: f64,
    /// Share within 20 ms.
    pub within_20ms: f64,
    /// Share within 25 ms.
    pub within_25ms: f64,
}

fn class(p: Phone) -> Phone {
    if p.is_silence() {
        Phone::Sil
    } else {
        p
    }
}

fn cost(a: Phone, b: Phone) -> u32 {
    if a == b {
        0
    } else if a.is_silence() != b.is_silence() {
        4
    } else {
        2
    }
}

/// Every internal boundary of `reference` compared with `ours`: with the boundary between
/// the same two phones where both are matched, else with our nearest boundary.
pub fn boundary_errors(reference: &Alignment, ours: &Alignment) -> Vec<BoundaryError> {
    let h: Vec<(Phone, f64)> = merge(reference);
    let o: Vec<(Phone, f64)> = merge(ours);
    let (n, m) = (h.len(), o.len());
    if n < 2 || m == 0 {
        return Vec::new();
    }
    // Edit distance (substitution 2, silence for speech 4, insertion/deletion 3).
    let mut d = vec![vec![0u32; m + 1]; n + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = 3 * i as u32;
    }
    for j in 0..=m {
        d[0][j] = 3 * j as u32;
    }
    for i in 1..=n {
        for j in 1..=m {
            d[i][j] = (d[i - 1][j - 1] + cost(h[i - 1].0, o[j - 1].0))
                .min(d[i - 1][j] + 3)
                .min(d[i][j - 1] + 3);
        }
    }
    let mut pair = vec![None; n];
    let (mut i, mut j) = (n, m);
    while i > 0 && j > 0 {
        if d[i][j] == d[i - 1][j - 1] + cost(h[i - 1].0, o[j - 1].0) {
            pair[i - 1] = Some(j - 1);
            i -= 1;
            j -= 1;
        } else if d[i][j] == d[i - 1][j] + 3 {
            i -= 1;
        } else {
            j -= 1;
        }
    }
    let ours_inner: Vec<f64> = o[..m - 1].iter().map(|s| s.1).collect();
    let mut out = Vec::new();
    for i in 0..n - 1 {
        let t = h[i].1;
        let (error_s, matched) = match (pair[i], pair[i + 1]) {
            (Some(a), Some(b)) if b == a + 1 => (o[a].1 - t, true),
            _ => (
                ours_inner
                    .iter()
                    .map(|b| b - t)
                    .min_by(|x, y| x.abs().total_cmp(&y.abs()))
                    .unwrap_or(f64::INFINITY),
                false,
            ),
        };
        out.push(BoundaryError {
            left: h[i].0,
            right: h[i + 1].0,
            reference_s: t,
            error_s,
            matched,
        });
    }
    out
}

/// Segments as (phone class, end time), slivers dropped and neighbouring silences merged.
fn merge(a: &Alignment) -> Vec<(Phone, f64)> {
    let mut out: Vec<(Phone, f64)> = Vec::new();
    for s in &a.segments {
        if s.end_s - s.start_s < SLIVER_S {
            continue;
        }
        let p = class(s.phone);
        match out.last_mut() {
            Some(last) if last.0 == Phone::Sil && p == Phone::Sil => last.1 = s.end_s,
            _ => out.push((p, s.end_s)),
        }
    }
    out
}

/// Summary figures of `errors`.
pub fn summarise(errors: &[BoundaryError]) -> BoundaryStats {
    let unmatched = errors.iter().filter(|e| !e.matched).count();
    let n = errors.len();
    let mut abs: Vec<f64> = errors.iter().map(|e| e.error_s.abs()).collect();
    abs.sort_by(f64::total_cmp);
    let share = |t: f64| {
        if n == 0 {
            0.0
        } else {
            abs.iter().filter(|&&e| e <= t + 1e-9).count() as f64 / n as f64
        }
    };
    let mean = |v: &mut dyn Iterator<Item = f64>| {
        if n == 0 {
            0.0
        } else {
            v.sum::<f64>() / n as f64
        }
    };
    BoundaryStats {
        boundaries: n,
        unmatched,
        mean_abs_s: mean(&mut abs.iter().copied()),
        median_abs_s: if n == 0 {
            0.0
        } else if n % 2 == 1 {
            abs[n / 2]
        } else {
            0.5 * (abs[n / 2 - 1] + abs[n / 2])
        },
        bias_s: mean(&mut errors.iter().map(|e| e.error_s)),
        within_10ms: share(0.010),
        within_20ms: share(0.020),
        within_25ms: share(0.025),
    }
}

/// Draws `audio`'s waveform and spectrogram over its label tiers (`(name, alignment)`, top
/// to bottom), every tier's boundaries marked across the spectrogram in its colour, as a PNG.
pub fn draw_alignment_figure(
    audio: &crate::media::Audio,
    tiers: &[(&str, &Alignment)],
    title: &str,
    path: &std::path::Path,
) -> Result<(), super::EvalError> {
    use plotters::prelude::*;
    super::plot::register_font();
    let err = |e: &dyn std::fmt::Display| super::EvalError::Plot {
        path: path.into(),
        message: e.to_string(),
    };
    let (w, h) = (1400u32, 300 + 70 * tiers.len() as u32 + 60);
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    let colours = [
        RGBColor(200, 30, 30),
        RGBColor(20, 70, 200),
        RGBColor(20, 140, 60),
    ];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let dur = audio.duration_s().max(1e-3);
        let (x0, x1) = (90i32, w as i32 - 20);
        let xs = |t: f64| x0 + ((t / dur) * (x1 - x0) as f64).round() as i32;
        let font = ("sans-serif", 18).into_font();
        root.draw(&Text::new(title.to_string(), (x0, 8), font.clone()))
            .map_err(|e| err(&e))?;
        // Waveform.
        let (wy0, wy1) = (40i32, 120i32);
        let peak = audio.samples.iter().fold(1e-6f32, |m, s| m.max(s.abs()));
        let cols = (x1 - x0) as usize;
        let n = audio.samples.len();
        for c in 0..cols {
            let a = c * n / cols;
            let b = ((c + 1) * n / cols).max(a + 1).min(n);
            let (lo, hi) = audio.samples[a..b]
                .iter()
                .fold((0f32, 0f32), |(l, h), &s| (l.min(s), h.max(s)));
            let mid = (wy0 + wy1) / 2;
            let half = (wy1 - wy0) as f32 / 2.0;
            let y_hi = mid - (hi / peak * half) as i32;
            let y_lo = mid - (lo / peak * half) as i32;
            root.draw(&PathElement::new(
                vec![(x0 + c as i32, y_hi), (x0 + c as i32, y_lo.max(y_hi + 1))],
                RGBColor(60, 60, 60),
            ))
            .map_err(|e| err(&e))?;
        }
        // Spectrogram: 25 ms Hamming windows every 5 ms, 0–8 kHz, log power.
        let (sy0, sy1) = (130i32, 290i32);
        let rate = audio.sample_rate as f64;
        let win = ((0.025 * rate) as usize).max(16);
        let hop = ((0.005 * rate) as usize).max(1);
        let nfft = win.next_power_of_two();
        let fft = realfft::RealFftPlanner::<f64>::new().plan_fft_forward(nfft);
        let mut inp = fft.make_input_vec();
        let mut out = fft.make_output_vec();
        let max_bin = ((8000.0 / rate * nfft as f64) as usize).min(nfft / 2);
        let mut frames: Vec<Vec<f64>> = Vec::new();
        let mut start = 0;
        while start + win <= n {
            inp.iter_mut().for_each(|v| *v = 0.0);
            for k in 0..win {
                let hw = 0.54 - 0.46 * (std::f64::consts::TAU * k as f64 / (win - 1) as f64).cos();
                inp[k] = audio.samples[start + k] as f64 * hw;
            }
            let _ = fft.process(&mut inp, &mut out);
            frames.push(
                out[..max_bin]
                    .iter()
                    .map(|c| (c.norm_sqr() + 1e-12).log10())
                    .collect(),
            );
            start += hop;
        }
        let top = frames
            .iter()
            .flatten()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        for (fi, f) in frames.iter().enumerate() {
            let t0 = (fi * hop) as f64 / rate;
            let t1 = ((fi + 1) * hop) as f64 / rate;
            let (px0, px1) = (
                xs(t0 + win as f64 / rate / 2.0 - hop as f64 / rate / 2.0),
                xs(t1 + win as f64 / rate / 2.0 - hop as f64 / rate / 2.0),
            );
            for (bi, &v) in f.iter().enumerate() {
                // 70 dB of range, dark is loud.
                let g = (1.0 - ((v - top) * 10.0 + 70.0).clamp(0.0, 70.0) / 70.0) * 255.0;
                let g = g as u8;
                let py1 = sy1 - ((bi as f64 / max_bin as f64) * (sy1 - sy0) as f64) as i32;
                let py0 = sy1 - (((bi + 1) as f64 / max_bin as f64) * (sy1 - sy0) as f64) as i32;
                root.draw(&Rectangle::new(
                    [(px0, py0), (px1.max(px0 + 1), py1)],
                    RGBColor(g, g, g).filled(),
                ))
                .map_err(|e| err(&e))?;
            }
        }
        let small = ("sans-serif", 14).into_font();
        root.draw(&Text::new("8 kHz", (x0 - 60, sy0), small.clone()))
            .map_err(|e| err(&e))?;
        root.draw(&Text::new("0", (x0 - 20, sy1 - 14), small.clone()))
            .map_err(|e| err(&e))?;
        // Tiers.
        for (ti, (name, al)) in tiers.iter().enumerate() {
            let colour = colours[ti % colours.len()];
            let ty0 = 300 + 70 * ti as i32;
            let ty1 = ty0 + 50;
            root.draw(&Text::new(
                name.to_string(),
                (4, ty0 + 16),
                small.clone().color(&colour),
            ))
            .map_err(|e| err(&e))?;
            for s in &al.segments {
                let (a, b) = (xs(s.start_s), xs(s.end_s));
                root.draw(&Rectangle::new(
                    [(a, ty0), (b, ty1)],
                    colour.stroke_width(1),
                ))
                .map_err(|e| err(&e))?;
                let label = s.phone.name();
                let tw = 8 * label.len() as i32;
                if b - a > tw {
                    root.draw(&Text::new(
                        label.to_string(),
                        ((a + b) / 2 - tw / 2, ty0 + 16),
                        font.clone().color(&colour),
                    ))
                    .map_err(|e| err(&e))?;
                }
                // The boundary across the spectrogram.
                root.draw(&PathElement::new(
                    vec![(a, sy0), (a, ty1)],
                    colour.mix(0.8).stroke_width(if ti == 0 { 3 } else { 1 }),
                ))
                .map_err(|e| err(&e))?;
            }
        }
        // Time axis.
        let ay = h as i32 - 40;
        root.draw(&PathElement::new(vec![(x0, ay), (x1, ay)], BLACK))
            .map_err(|e| err(&e))?;
        let step = if dur > 4.0 { 0.5 } else { 0.1 };
        let mut t = 0.0;
        while t <= dur + 1e-9 {
            let x = xs(t);
            root.draw(&PathElement::new(vec![(x, ay), (x, ay + 5)], BLACK))
                .map_err(|e| err(&e))?;
            root.draw(&Text::new(
                format!("{t:.1}"),
                (x - 10, ay + 8),
                small.clone(),
            ))
            .map_err(|e| err(&e))?;
            t += step;
        }
        root.draw(&Text::new("s", (x1 - 10, ay + 8), small.clone()))
            .map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
    }
    let img = image::RgbImage::from_raw(w, h, buf).expect("buffer has w*h*3 bytes");
    crate::output::write_atomic(path, |f| {
        img.write_to(f, image::ImageFormat::Png)
            .map_err(std::io::Error::other)
    })
    .map_err(|e| super::EvalError::Plot {
        path: path.into(),
        message: e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phonetics::Segment;

    fn al(v: &[(Phone, f64, f64)]) -> Alignment {
        Alignment::new(
            v.iter()
                .map(|&(phone, start_s, end_s)| Segment {
                    phone,
                    start_s,
                    end_s,
                })
                .collect(),
        )
    }

    #[test]
    fn matched_boundaries_are_compared_and_extra_phones_skipped() {
        use Phone::*;
        let hand = al(&[
            (Sil, 0.0, 0.1),
            (B, 0.1, 0.2),
            (Ae, 0.2, 0.4),
            (Sil, 0.4, 0.5),
        ]);
        // Ours: a different vowel, an inserted schwa, and a boundary 10 ms late.
        let ours = al(&[
            (Sil, 0.0, 0.11),
            (B, 0.11, 0.2),
            (Eh, 0.2, 0.35),
            (Ah, 0.35, 0.4),
            (Sp, 0.4, 0.5),
        ]);
        let e = boundary_errors(&hand, &ours);
        assert_eq!(e.len(), 3, "{e:?}");
        assert!((e[0].error_s - 0.01).abs() < 1e-9);
        assert_eq!(e[1].error_s, 0.0);
        // ae|sil: ours has eh + ah there; either way the boundary compared is at 0.4.
        assert!(e[2].error_s.abs() < 1e-9);
        let s = summarise(&e);
        assert!((s.mean_abs_s - 0.01 / 3.0).abs() < 1e-9);
        assert_eq!(s.within_10ms, 1.0);
    }

    #[test]
    fn slivers_and_split_silences_do_not_count() {
        use Phone::*;
        let hand = al(&[
            (Sil, 0.0, 0.1),
            (Sp, 0.1, 0.2),
            (T, 0.2, 0.3),
            (Sil, 0.3, 0.30002),
        ]);
        let ours = al(&[(Sil, 0.0, 0.21), (T, 0.21, 0.3)]);
        let e = boundary_errors(&hand, &ours);
        assert_eq!(e.len(), 1);
        assert!(e[0].matched);
        assert!((e[0].error_s - 0.01).abs() < 1e-9);
    }
}
