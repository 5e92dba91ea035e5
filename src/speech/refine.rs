//! Boundaries below the frame: each boundary of an aligned phone sequence moved to its
//! posterior mean (a forward–backward pass over the sequence's HMMs, each phone's states
//! kept within a band of frames around where the best path put it, so time and memory stay
//! linear in the audio's length).

use super::acoustic::AcousticModel;
use super::features::Features;
use super::graph::PhoneGraph;
use super::viterbi::{hmms, PathPhone};
// In f64: the posterior's sums reach 10⁵ nats within minutes of audio, where an f32 would
// round away the small scaled transition costs.
use crate::phonetics::phone_lm::log_add;

/// Frames either side of a phone's best-path frames where its states may still be.
const BAND_FRAMES: usize = 15;

/// The shortest phone a refined boundary may leave (seconds).
const MIN_PHONE_S: f64 = 0.005;

/// The times (seconds) where each phone of `path` starts, then the audio's end
/// (`duration_s`): at the frame grid, then, with `scale` above 0, each moved to its posterior
/// mean ([`posterior_boundaries`]) and kept [`MIN_PHONE_S`] apart.
pub fn path_bounds(
    graph: &PhoneGraph,
    am: &AcousticModel,
    feats: &Features,
    path: &[PathPhone],
    frame_factor: usize,
    scale: f32,
    duration_s: f64,
) -> Vec<f64> {
    let mut bounds: Vec<f64> = path
        .iter()
        .map(|p| feats.boundary_s(p.start, duration_s))
        .collect();
    bounds.push(duration_s);
    if scale > 0.0 && path.len() > 1 {
        let frames = posterior_boundaries(graph, am, feats, path, frame_factor, scale);
        for (i, k) in frames.into_iter().enumerate() {
            bounds[i + 1] =
                (feats.first_centre_s + (k - 0.5) / feats.frame_rate_hz).clamp(0.0, duration_s);
        }
        keep_phones_apart(&mut bounds, MIN_PHONE_S.min(duration_s / path.len() as f64));
    }
    bounds
}

/// Moves boundaries (first and last fixed) so that consecutive ones are at least `gap` apart.
fn keep_phones_apart(bounds: &mut [f64], gap: f64) {
    let n = bounds.len();
    for i in 1..n - 1 {
        bounds[i] = bounds[i].max(bounds[i - 1] + gap);
    }
    for i in (1..n - 1).rev() {
        bounds[i] = bounds[i].min(bounds[i + 1] - gap);
    }
}

/// The boundary before each phone of `path` after the first, as a fractional frame index:
/// the posterior mean of the frame where the phone starts, given the phones in order, with
/// every ln probability (acoustic and transition) multiplied by `scale`. Frames are not
/// independent, so the raw likelihoods make the posterior far too sharp (no better than the
/// best path); recognisers scale acoustic scores by about 0.1 for the same reason.
pub fn posterior_boundaries(
    graph: &PhoneGraph,
    am: &AcousticModel,
    feats: &Features,
    path: &[PathPhone],
    frame_factor: usize,
    scale: f32,
) -> Vec<f64> {
    let n_phones = path.len();
    let n_frames = feats.n_frames();
    if n_phones < 2 || n_frames == 0 {
        return Vec::new();
    }
    let factor = frame_factor.max(1);
    let band = BAND_FRAMES * factor;
    let h = hmms(graph, am, factor);
    let ns = h.n_state;
    let nd = ns + 1;
    let weight = scale as f64 / factor as f64;
    let sen_to_ci = &am.files.mdef.sen_to_ci;
    let lo: Vec<usize> = path.iter().map(|p| p.start.saturating_sub(band)).collect();
    let hi: Vec<usize> = path.iter().map(|p| (p.end + band).min(n_frames)).collect();
    let trans: Vec<Vec<f64>> = path
        .iter()
        .map(|p| {
            let n = p.node as usize;
            h.matrix(n)
                .iter()
                .map(|&v| v as f64 * scale as f64)
                .collect()
        })
        .collect();
    // Emissions of each phone's states over its band. The bands covering a frame are a run
    // of consecutive phones (starts and ends only grow): score their codebooks once a frame.
    let senones = |i: usize| {
        let n = path[i].node as usize;
        &h.senones[n * ns..(n + 1) * ns]
    };
    let codebook: Vec<usize> = (0..n_phones)
        .map(|i| sen_to_ci[senones(i)[0] as usize] as usize)
        .collect();
    let mut emit: Vec<Vec<f64>> = (0..n_phones)
        .map(|i| Vec::with_capacity((hi[i] - lo[i]) * ns))
        .collect();
    let mut fs = am.new_frame_scores();
    let mut wanted = vec![false; am.n_codebooks()];
    let (mut first, mut last) = (0usize, 0usize);
    for t in 0..n_frames {
        while first < n_phones && hi[first] <= t {
            first += 1;
        }
        while last < n_phones && lo[last] <= t {
            last += 1;
        }
        let covering = first..last;
        if covering.is_empty() {
            continue;
        }
        wanted.iter_mut().for_each(|w| *w = false);
        for i in covering.clone() {
            wanted[codebook[i]] = true;
        }
        am.score_frame(feats.frame(t), |c| wanted[c], &mut fs);
        // Every covering phone's band has begun (lo[i] <= t, as `last` only counts those).
        for i in covering {
            emit[i].extend(
                senones(i)
                    .iter()
                    .map(|&s| am.senone_score(s as usize, &fs) as f64 * weight),
            );
        }
    }
    let at = |v: &[Vec<f64>], i: usize, t: usize, s: usize| -> f64 {
        if t < lo[i] || t >= hi[i] {
            f64::NEG_INFINITY
        } else {
            v[i][(t - lo[i]) * ns + s]
        }
    };
    let leave = |v: &[Vec<f64>], i: usize, t: usize| -> f64 {
        (0..ns).fold(f64::NEG_INFINITY, |acc, s| {
            log_add(acc, at(v, i, t, s) + trans[i][s * nd + ns])
        })
    };
    // Forward: alpha[i][t][s] = ln p(frames 0..=t, in state s of phone i at t).
    let mut alpha: Vec<Vec<f64>> = Vec::with_capacity(n_phones);
    for i in 0..n_phones {
        let mut a = vec![f64::NEG_INFINITY; (hi[i] - lo[i]) * ns];
        for t in lo[i]..hi[i] {
            let k = (t - lo[i]) * ns;
            for s in 0..ns {
                let mut v = f64::NEG_INFINITY;
                if t > lo[i] {
                    for from in 0..=s {
                        v = log_add(v, a[k - ns + from] + trans[i][from * nd + s]);
                    }
                }
                if s == 0 {
                    let entry = if i == 0 {
                        if t == 0 {
                            0.0
                        } else {
                            f64::NEG_INFINITY
                        }
                    } else if t > 0 {
                        leave(&alpha, i - 1, t - 1)
                    } else {
                        f64::NEG_INFINITY
                    };
                    v = log_add(v, entry);
                }
                a[k + s] = v + emit[i][k + s];
            }
        }
        alpha.push(a);
    }
    // Backward: beta[i][t][s] = ln p(frames t+1.. | in state s of phone i at t).
    let mut beta: Vec<Vec<f64>> = vec![Vec::new(); n_phones];
    for i in (0..n_phones).rev() {
        let mut b = vec![f64::NEG_INFINITY; (hi[i] - lo[i]) * ns];
        for t in (lo[i]..hi[i]).rev() {
            let k = (t - lo[i]) * ns;
            for s in 0..ns {
                let mut v = f64::NEG_INFINITY;
                if t + 1 == n_frames {
                    if i + 1 == n_phones {
                        v = trans[i][s * nd + ns];
                    }
                } else {
                    if t + 1 < hi[i] {
                        for to in s..ns {
                            v = log_add(
                                v,
                                trans[i][s * nd + to] + emit[i][k + ns + to] + b[k + ns + to],
                            );
                        }
                    }
                    if i + 1 < n_phones {
                        let next = at(&emit, i + 1, t + 1, 0) + at(&beta, i + 1, t + 1, 0);
                        v = log_add(v, trans[i][s * nd + ns] + next);
                    }
                }
                b[k + s] = v;
            }
        }
        beta[i] = b;
    }
    // The boundary before phone i + 1: where it is entered.
    (0..n_phones - 1)
        .map(|i| {
            let j = i + 1;
            let terms: Vec<(usize, f64)> = (lo[j].max(1)..hi[j])
                .map(|t| {
                    let v = leave(&alpha, i, t - 1) + at(&emit, j, t, 0) + at(&beta, j, t, 0);
                    (t, v)
                })
                .filter(|(_, v)| v.is_finite())
                .collect();
            let best = terms.iter().map(|x| x.1).fold(f64::NEG_INFINITY, f64::max);
            if !best.is_finite() {
                return path[j].start as f64;
            }
            let (mut num, mut den) = (0f64, 0f64);
            for &(t, v) in &terms {
                let p = (v - best).exp();
                num += p * t as f64;
                den += p;
            }
            num / den
        })
        .collect()
}
