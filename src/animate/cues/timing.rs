//! Frames to cues, with Rhubarb's timing conventions: no shape (but the rest shape X) shown
//! for less than 8 cs — a short one borrows up to 6 cs from its left neighbour and the rest
//! from its right, and is absorbed only when neither can spare it; a pause inside speech
//! shorter than 12 cs holds the shape before it, one up to 35 cs relaxes it, a longer one is X;
//! shapes the animator did not draw become their basic replacement.

use super::{Cue, CueTrack, MouthShape, ShapeSet};

/// Shortest cue other than X, in centiseconds (Rhubarb's).
pub const MIN_CUE_CS: u32 = 8;
/// Most a short cue takes from the cue before it.
pub const MAX_BORROW_CS: u32 = 6;
/// Pauses shorter than this hold the previous shape.
pub const HOLD_PAUSE_CS: u32 = 12;
/// Pauses up to this long relax the previous shape; longer ones are X.
pub const RELAX_PAUSE_CS: u32 = 35;

/// Rhubarb's relaxed form of a shape (the mouth at rest after it).
pub fn relax(s: MouthShape) -> MouthShape {
    use MouthShape::*;
    match s {
        A => A,
        B => B,
        C => B,
        D => C,
        E => C,
        F => B,
        G => X,
        H => B,
        X => X,
    }
}

#[derive(Clone, Copy, Debug)]
struct Run {
    shape: MouthShape,
    start: u32,
    end: u32,
}

impl Run {
    fn len(&self) -> u32 {
        self.end - self.start
    }
}

fn runs(frames: &[MouthShape]) -> Vec<Run> {
    let mut out: Vec<Run> = Vec::new();
    for (k, &s) in frames.iter().enumerate() {
        match out.last_mut() {
            Some(r) if r.shape == s => r.end = k as u32 + 1,
            _ => out.push(Run {
                shape: s,
                start: k as u32,
                end: k as u32 + 1,
            }),
        }
    }
    out
}

fn merge_equal(runs: &mut Vec<Run>) {
    let mut out: Vec<Run> = Vec::with_capacity(runs.len());
    for r in runs.drain(..) {
        match out.last_mut() {
            Some(l) if l.shape == r.shape => l.end = r.end,
            _ => out.push(r),
        }
    }
    *runs = out;
}

/// Weight of a frame agreeing with its shape, in a run of `run_cs` frames of it: a closure
/// too short to show counts most, so it is kept (lengthened); pauses count least, so the time
/// a short shape needs comes out of them first. A closure long enough already lends frames
/// like any shape (else a short vowel between two long closures, the /ɑ/ of "Bob", would
/// never open the mouth).
fn weight(s: MouthShape, run_cs: usize) -> f64 {
    match s {
        MouthShape::A if run_cs < MIN_CUE_CS as usize => 3.0,
        MouthShape::X => 0.5,
        _ => 1.0,
    }
}

/// The labelling of `frames` that agrees with them on the most (weighted) frames while every
/// run of a shape other than X lasts at least [`MIN_CUE_CS`] — found exactly by dynamic
/// programming over (shape, run length so far).
pub fn min_length_cues(frames: &[MouthShape]) -> Vec<MouthShape> {
    let n = frames.len();
    let m = MIN_CUE_CS as usize;
    let k = MouthShape::ALL.len();
    if n == 0 {
        return Vec::new();
    }
    // State (shape, l) with l = min(run length, m); index s * m + (l - 1).
    let ns = k * m;
    let neg = f64::NEG_INFINITY;
    let mut score = vec![neg; ns];
    let mut back: Vec<u16> = vec![u16::MAX; n * ns];
    // Each frame's weight, from the length of the run of its shape it sits in.
    let mut weights = vec![0f64; n];
    for r in runs(frames) {
        let w = weight(r.shape, r.len() as usize);
        weights[r.start as usize..r.end as usize].fill(w);
    }
    let gain = |t: usize, s: usize| {
        if MouthShape::ALL[s] == frames[t] {
            weights[t]
        } else {
            0.0
        }
    };
    for s in 0..k {
        score[s * m] = gain(0, s);
    }
    let complete = |s: usize, l: usize| MouthShape::ALL[s] == MouthShape::X || l >= m;
    for t in 1..n {
        let mut next = vec![neg; ns];
        // Best completed run to switch from, and the runner-up (to switch to another shape).
        let mut best: [(f64, usize); 2] = [(neg, usize::MAX); 2];
        for s in 0..k {
            for l in 1..=m {
                let v = score[s * m + l - 1];
                if v == neg || !complete(s, l) {
                    continue;
                }
                let st = s * m + l - 1;
                if v > best[0].0 {
                    best[1] = best[0];
                    best[0] = (v, st);
                } else if v > best[1].0 {
                    best[1] = (v, st);
                }
            }
        }
        for s in 0..k {
            let g = gain(t, s);
            // Continue the run.
            for l in 1..=m {
                let v = score[s * m + l - 1];
                if v == neg {
                    continue;
                }
                let nl = (l + 1).min(m);
                let idx = s * m + nl - 1;
                if v + g > next[idx] {
                    next[idx] = v + g;
                    back[t * ns + idx] = (s * m + l - 1) as u16;
                }
            }
            // Or start it, from a completed run of another shape.
            let from = if best[0].1 != usize::MAX && best[0].1 / m != s {
                best[0]
            } else {
                best[1]
            };
            if from.1 != usize::MAX {
                let idx = s * m;
                if from.0 + g > next[idx] {
                    next[idx] = from.0 + g;
                    back[t * ns + idx] = from.1 as u16;
                }
            }
        }
        score = next;
    }
    // End in a completed run (or, if the whole thing is too short, anywhere).
    let end = (0..ns)
        .filter(|&i| complete(i / m, i % m + 1) && score[i] > neg)
        .max_by(|&a, &b| score[a].total_cmp(&score[b]))
        .or_else(|| (0..ns).max_by(|&a, &b| score[a].total_cmp(&score[b])))
        .unwrap_or(0);
    let mut out = vec![MouthShape::X; n];
    let mut st = end;
    for t in (0..n).rev() {
        out[t] = MouthShape::ALL[st / m];
        if t > 0 {
            st = back[t * ns + st] as usize;
        }
    }
    out
}

/// The cues for one shape a centisecond, with the shapes of `set`.
pub fn cues_from_frames(frames: &[MouthShape], set: &ShapeSet) -> CueTrack {
    let duration_cs = frames.len() as u32;
    let mut r = runs(frames);
    // Pauses between speech.
    for i in 1..r.len().saturating_sub(1) {
        if r[i].shape != MouthShape::X {
            continue;
        }
        let (prev, next, len) = (r[i - 1].shape, r[i + 1].shape, r[i].len());
        r[i].shape = if len < HOLD_PAUSE_CS {
            prev
        } else if len <= RELAX_PAUSE_CS {
            let mut s = relax(prev);
            while s == next && relax(s) != s {
                s = relax(s);
            }
            if s == next {
                MouthShape::X
            } else {
                s
            }
        } else {
            MouthShape::X
        };
    }
    merge_equal(&mut r);
    // The cue sequence closest to the frames with no cue but X shorter than the minimum.
    let held: Vec<MouthShape> = r
        .iter()
        .flat_map(|x| std::iter::repeat_n(x.shape, x.len() as usize))
        .collect();
    let mut r = runs(&min_length_cues(&held));
    for x in &mut r {
        x.shape = set.map(x.shape);
    }
    merge_equal(&mut r);
    CueTrack {
        duration_cs,
        cues: r
            .into_iter()
            .map(|x| Cue {
                start_cs: x.start,
                end_cs: x.end,
                shape: x.shape,
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use MouthShape::*;

    fn frames(spec: &[(MouthShape, usize)]) -> Vec<MouthShape> {
        spec.iter()
            .flat_map(|&(s, n)| std::iter::repeat_n(s, n))
            .collect()
    }

    #[test]
    fn cues_tile_the_duration_and_none_but_x_is_shorter_than_8_cs() {
        let f = frames(&[
            (X, 20),
            (A, 3),
            (D, 30),
            (C, 2),
            (B, 15),
            (X, 5),
            (E, 12),
            (X, 40),
        ]);
        let t = cues_from_frames(&f, &ShapeSet::default());
        assert_eq!(t.cues[0].start_cs, 0);
        assert_eq!(t.cues.last().unwrap().end_cs, f.len() as u32);
        for w in t.cues.windows(2) {
            assert_eq!(w[0].end_cs, w[1].start_cs);
            assert_ne!(w[0].shape, w[1].shape);
        }
        for c in &t.cues {
            assert!(c.shape == X || c.end_cs - c.start_cs >= MIN_CUE_CS, "{c:?}");
        }
        // The 3 cs closure survives, lengthened (into the pause before it).
        let a = t.cues.iter().find(|c| c.shape == A).unwrap();
        assert_eq!(a.end_cs - a.start_cs, MIN_CUE_CS);
        // The 5 cs pause between B and E holds the B.
        assert!(t
            .cues
            .iter()
            .all(|c| !(c.shape == X && c.start_cs > 30 && c.end_cs < 80)));
    }

    #[test]
    fn a_short_vowel_between_long_closures_still_opens_the_mouth() {
        // "Bob" said quickly: the /b/ closures and the second one's lead-in are long enough
        // to lend the 5 cs /ɑ/ the 3 cs it lacks.
        let f = frames(&[(X, 20), (A, 8), (D, 5), (A, 13), (X, 20)]);
        let t = cues_from_frames(&f, &ShapeSet::default());
        let shapes: Vec<(MouthShape, u32)> = t
            .cues
            .iter()
            .map(|c| (c.shape, c.end_cs - c.start_cs))
            .collect();
        assert_eq!(shapes[1..4], [(A, 8), (D, 8), (A, 10)], "{shapes:?}");
    }

    #[test]
    fn disabled_extended_shapes_are_replaced() {
        let f = frames(&[(X, 20), (G, 10), (H, 10), (X, 20)]);
        let t = cues_from_frames(&f, &"".parse().unwrap());
        let shapes: Vec<MouthShape> = t.cues.iter().map(|c| c.shape).collect();
        assert_eq!(shapes, vec![A, C, A]);
    }
}
