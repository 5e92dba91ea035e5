//! Frames to cues, with Rhubarb's timing conventions: a stretch of closed (A) or open mouth
//! lasts at least 8 cs and a shape within an open stretch at least 7 cs (Rhubarb's
//! `minSegmentDuration` and `minShapeDuration`; the rest shape X has no minimum), chosen as
//! the labelling closest to the frames with closures kept; a pause inside speech shorter than
//! 12 cs holds the shape before it, one up to 35 cs relaxes it, a longer one is X; shapes the
//! animator did not draw become their basic replacement.

use super::{Cue, CueTrack, MouthShape, ShapeSet};

/// Shortest stretch of closed (A) or open mouth, in centiseconds (Rhubarb's
/// `minSegmentDuration`).
pub const MIN_CUE_CS: u32 = 8;
/// Shortest shape within an open stretch, in centiseconds (Rhubarb's `minShapeDuration`).
pub const MIN_SHAPE_CS: u32 = 7;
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

/// Which stretch of mouth a shape belongs to, as Rhubarb's timing sees it.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Stretch {
    /// X, the mouth at rest: no minimum.
    Idle,
    /// A.
    Closed,
    /// Every other shape.
    Open,
}

fn stretch(s: MouthShape) -> Stretch {
    match s {
        MouthShape::X => Stretch::Idle,
        MouthShape::A => Stretch::Closed,
        _ => Stretch::Open,
    }
}

/// A state of the labelling's dynamic programme: the shape shown, how long it has been
/// shown (`shape_cs`, counted up to [`MIN_SHAPE_CS`]) and how long its stretch has lasted
/// (`stretch_cs`, up to [`MIN_CUE_CS`]). An open shape that does not start its stretch
/// follows one of at least [`MIN_SHAPE_CS`], so its stretch is complete (`stretch_cs` at the
/// cap); one that does has `stretch_cs == shape_cs`. So an open shape has 14 states, A 8
/// and X one.
#[derive(Clone, Copy)]
struct LabelState {
    shape: usize,
    shape_cs: u32,
    stretch_cs: u32,
}

impl LabelState {
    /// May another shape of the same (open) stretch follow?
    fn shape_done(&self) -> bool {
        stretch(MouthShape::ALL[self.shape]) != Stretch::Open || self.shape_cs >= MIN_SHAPE_CS
    }

    /// May a shape of another stretch follow?
    fn stretch_done(&self) -> bool {
        match stretch(MouthShape::ALL[self.shape]) {
            Stretch::Idle => true,
            Stretch::Closed => self.stretch_cs >= MIN_CUE_CS,
            Stretch::Open => self.shape_done() && self.stretch_cs >= MIN_CUE_CS,
        }
    }
}

/// Every state, and for each its index by `(shape, shape_cs, stretch_cs)`.
fn label_states() -> (Vec<LabelState>, impl Fn(usize, u32, u32) -> usize) {
    let (ms, mg) = (MIN_SHAPE_CS, MIN_CUE_CS);
    let mut states = Vec::new();
    let mut index = vec![usize::MAX; MouthShape::ALL.len() * (ms as usize) * (mg as usize)];
    let at = move |shape: usize, shape_cs: u32, stretch_cs: u32| {
        (shape * ms as usize + shape_cs as usize - 1) * mg as usize + stretch_cs as usize - 1
    };
    for (shape, &s) in MouthShape::ALL.iter().enumerate() {
        let mut add = |shape_cs: u32, stretch_cs: u32| {
            index[at(shape, shape_cs, stretch_cs)] = states.len();
            states.push(LabelState {
                shape,
                shape_cs,
                stretch_cs,
            });
        };
        match stretch(s) {
            Stretch::Idle => add(1, 1),
            Stretch::Closed => (1..=mg).for_each(|g| add(1, g)),
            Stretch::Open => {
                for l in 1..=ms {
                    add(l, l);
                    if l < mg {
                        add(l, mg);
                    }
                }
            }
        }
    }
    (states, move |shape, shape_cs, stretch_cs| {
        index[at(shape, shape_cs, stretch_cs)]
    })
}

/// The labelling of `frames` that agrees with them on the most (weighted) frames under
/// Rhubarb's timing: every stretch of closed (A) or open mouth lasts at least
/// [`MIN_CUE_CS`], and every shape within an open stretch at least [`MIN_SHAPE_CS`].
///
/// Found exactly, a stretch of speech at a time: in the middle of a long rest the best
/// labelling is the rest (a shape lengthened into it takes at most [`MIN_CUE_CS`] frames), so
/// the frames are cut there and each piece labelled on its own, which keeps the memory to the
/// longest stretch.
pub fn min_length_cues(frames: &[MouthShape]) -> Vec<MouthShape> {
    let reach = MIN_CUE_CS as usize;
    let mut out = Vec::with_capacity(frames.len());
    let mut piece_start = 0;
    for r in runs(frames) {
        let (start, end) = (r.start as usize, r.end as usize);
        if r.shape == MouthShape::X && end - start > 2 * reach + 1 && start > piece_start {
            let cut = start + (end - start) / 2;
            out.extend(label_exactly(&frames[piece_start..cut]));
            piece_start = cut;
        }
    }
    out.extend(label_exactly(&frames[piece_start..]));
    out
}

/// [`min_length_cues`] over the whole of `frames` at once, by dynamic programming over
/// [`LabelState`]s.
fn label_exactly(frames: &[MouthShape]) -> Vec<MouthShape> {
    let n = frames.len();
    if n == 0 {
        return Vec::new();
    }
    let (states, index) = label_states();
    let ns = states.len();
    let k = MouthShape::ALL.len();
    let (ms, mg) = (MIN_SHAPE_CS, MIN_CUE_CS);
    // Each state's successor when its shape goes on, and the state a shape starts in
    // (after a shape of another stretch).
    let go_on: Vec<usize> = states
        .iter()
        .map(|st| {
            let open = stretch(MouthShape::ALL[st.shape]) == Stretch::Open;
            let l = if open { (st.shape_cs + 1).min(ms) } else { 1 };
            let g = if stretch(MouthShape::ALL[st.shape]) == Stretch::Idle {
                1
            } else {
                (st.stretch_cs + 1).min(mg)
            };
            // An open shape past MIN_SHAPE_CS keeps counting its stretch to MIN_CUE_CS.
            let g = if open && g != l { mg } else { g };
            index(st.shape, l, g)
        })
        .collect();
    let fresh: Vec<usize> = (0..k).map(|s| index(s, 1, 1)).collect();
    // An open shape after another open one: its stretch is complete already.
    let within: Vec<Option<usize>> = (0..k)
        .map(|s| (stretch(MouthShape::ALL[s]) == Stretch::Open).then(|| index(s, 1, mg)))
        .collect();
    let neg = f64::NEG_INFINITY;
    let mut score = vec![neg; ns];
    let mut next = vec![neg; ns];
    // For each frame after the first and each state, the state it came from.
    let mut back: Vec<u16> = vec![u16::MAX; n * ns];
    // Each frame's weight, from the length of the run of its shape it sits in.
    let mut weights = vec![0f64; n];
    for r in runs(frames) {
        let w = weight(r.shape, r.len() as usize);
        weights[r.start as usize..r.end as usize].fill(w);
    }
    // Ties (a shape too short to show, between two others) go to no rest shape in speech,
    // and then to fewer changes: costs far below a frame's weight.
    const REST_IN_SPEECH: f64 = 1e-3;
    const CHANGE: f64 = 1e-6;
    let gain = |t: usize, s: usize| {
        if MouthShape::ALL[s] == frames[t] {
            weights[t]
        } else if MouthShape::ALL[s] == MouthShape::X {
            -REST_IN_SPEECH
        } else {
            0.0
        }
    };
    for s in 0..k {
        score[fresh[s]] = gain(0, s);
    }
    // Per shape, its best state this frame that may give way to another stretch, and to
    // another open shape.
    let mut leave = vec![(neg, usize::MAX); k];
    let mut turn = vec![(neg, usize::MAX); k];
    for t in 1..n {
        next.fill(neg);
        leave.fill((neg, usize::MAX));
        turn.fill((neg, usize::MAX));
        let back_t = &mut back[t * ns..(t + 1) * ns];
        for (i, st) in states.iter().enumerate() {
            let v = score[i];
            if v == neg {
                continue;
            }
            let j = go_on[i];
            let g = v + gain(t, st.shape);
            if g > next[j] {
                next[j] = g;
                back_t[j] = i as u16;
            }
            if st.stretch_done() && v > leave[st.shape].0 {
                leave[st.shape] = (v, i);
            }
            if st.shape_done() && v > turn[st.shape].0 {
                turn[st.shape] = (v, i);
            }
        }
        for s2 in 0..k {
            let c2 = stretch(MouthShape::ALL[s2]);
            let g = gain(t, s2) - CHANGE;
            for s in (0..k).filter(|&s| s != s2) {
                let same_open = c2 == Stretch::Open && stretch(MouthShape::ALL[s]) == c2;
                let ((v, from), j) = if same_open {
                    (turn[s], within[s2].unwrap_or(fresh[s2]))
                } else if stretch(MouthShape::ALL[s]) == c2 {
                    // X after X, A after A: the same shape, not a change.
                    continue;
                } else {
                    (leave[s], fresh[s2])
                };
                if from != usize::MAX && v + g > next[j] {
                    next[j] = v + g;
                    back_t[j] = from as u16;
                }
            }
        }
        std::mem::swap(&mut score, &mut next);
    }
    // End with every stretch complete (or, if the whole is too short, anywhere).
    let best = |ok: &dyn Fn(&LabelState) -> bool| {
        (0..ns)
            .filter(|&i| score[i] > neg && ok(&states[i]))
            .max_by(|&a, &b| score[a].total_cmp(&score[b]))
    };
    let end = best(&|st| st.stretch_done())
        .or_else(|| best(&|_| true))
        .unwrap_or(0);
    let mut out = vec![MouthShape::X; n];
    let mut st = end;
    for t in (0..n).rev() {
        out[t] = MouthShape::ALL[states[st].shape];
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

    /// Does every open or closed stretch last 8 cs and every open shape in it 7 cs?
    fn meets_rhubarbs_minimums(labels: &[MouthShape]) -> bool {
        let r = runs(labels);
        let mut stretch_start = 0;
        for (i, c) in r.iter().enumerate() {
            if stretch(c.shape) == Stretch::Open && c.len() < MIN_SHAPE_CS {
                return false;
            }
            if r.get(i + 1)
                .is_none_or(|n| stretch(n.shape) != stretch(c.shape))
            {
                if c.shape != X && c.end - r[stretch_start].start < MIN_CUE_CS {
                    return false;
                }
                stretch_start = i + 1;
            }
        }
        true
    }

    fn assert_meets_rhubarbs_minimums(t: &CueTrack) {
        let labels: Vec<MouthShape> = t
            .cues
            .iter()
            .flat_map(|c| std::iter::repeat_n(c.shape, (c.end_cs - c.start_cs) as usize))
            .collect();
        assert!(meets_rhubarbs_minimums(&labels), "{t:?}");
    }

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
        assert_meets_rhubarbs_minimums(&t);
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

    #[test]
    fn a_shape_inside_an_open_stretch_needs_7_cs_and_the_stretch_8() {
        // "ey" of "Damon" (5 cs of C between consonants' B) is shown, lengthened to 7 cs,
        // where the 8 cs of the old rule had no room for it before the closure.
        let f = frames(&[(X, 10), (B, 6), (C, 5), (B, 4), (A, 5), (B, 20), (X, 20)]);
        let t = cues_from_frames(&f, &ShapeSet::default());
        assert_meets_rhubarbs_minimums(&t);
        let c = t.cues.iter().find(|c| c.shape == C).expect("the C is kept");
        assert_eq!(c.end_cs - c.start_cs, MIN_SHAPE_CS);
        // A closure is a stretch of its own: 8 cs.
        let a = t.cues.iter().find(|c| c.shape == A).unwrap();
        assert_eq!(a.end_cs - a.start_cs, MIN_CUE_CS);
        // On short random frame strings: the labelling meets the minimums and is as close
        // to the frames as the best that does (found by brute force over A, B, C and X).
        let mut rng = 12345u64;
        for _ in 0..200 {
            let mut draw = |m: u64| {
                rng = rng
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (rng >> 33) % m
            };
            let n = 6 + draw(4) as usize;
            let f: Vec<MouthShape> = (0..n).map(|_| [A, B, C, X][draw(4) as usize]).collect();
            let mut w = vec![0.0; n];
            for r in runs(&f) {
                w[r.start as usize..r.end as usize].fill(weight(r.shape, r.len() as usize));
            }
            let score =
                |l: &[MouthShape]| -> f64 { (0..n).filter(|&i| l[i] == f[i]).map(|i| w[i]).sum() };
            let mut best = f64::NEG_INFINITY;
            let mut l = vec![X; n];
            for code in 0..4usize.pow(n as u32) {
                for (i, x) in l.iter_mut().enumerate() {
                    *x = [A, B, C, X][code / 4usize.pow(i as u32) % 4];
                }
                if meets_rhubarbs_minimums(&l) {
                    best = best.max(score(&l));
                }
            }
            let got = min_length_cues(&f);
            assert!(meets_rhubarbs_minimums(&got), "{f:?} -> {got:?}");
            assert!(
                (score(&got) - best).abs() < 1e-9,
                "{f:?} -> {got:?}: below {best}"
            );
        }
    }

    #[test]
    fn labelling_a_stretch_at_a_time_is_as_close_as_labelling_the_whole() {
        let mut rng = 99u64;
        let mut draw = |m: u64| {
            rng = rng
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (rng >> 33) % m
        };
        for _ in 0..50 {
            let mut f = Vec::new();
            while f.len() < 600 {
                let s = [A, B, C, D, E, X, X][draw(7) as usize];
                let len = if s == X { 1 + draw(40) } else { 1 + draw(12) };
                f.extend(std::iter::repeat_n(s, len as usize));
            }
            let (whole, pieces) = (label_exactly(&f), min_length_cues(&f));
            let mut w = vec![0.0; f.len()];
            for r in runs(&f) {
                w[r.start as usize..r.end as usize].fill(weight(r.shape, r.len() as usize));
            }
            let score = |l: &[MouthShape]| -> f64 {
                (0..f.len()).filter(|&i| l[i] == f[i]).map(|i| w[i]).sum()
            };
            assert!(meets_rhubarbs_minimums(&pieces));
            assert!((score(&whole) - score(&pieces)).abs() < 1e-9);
        }
    }
}
