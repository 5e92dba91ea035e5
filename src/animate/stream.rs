//! Streaming trajectory generation: phones (with durations) go in as they become known, c
//! comes out frame by frame with a fixed look-ahead, in memory that does not grow with length.
//!
//! Offline MLPG solves one banded system over the whole sentence. Its matrix is
//! pentadiagonal, so given the two frames before frame `t` nothing earlier matters: the
//! stream keeps the two frames it last emitted fixed, solves the system of the frames it has
//! targets for (from `t` up to the input's end, at most [`StreamOptions::max_window_frames`]),
//! and emits frame `t` of that solution. With a window reaching the sentence's end this is
//! exactly offline MLPG; a short window differs only by the pull of targets not yet known.
//!
//! A phone's Gaussians depend on the phone after it (the models are triphones). Until that
//! phone arrives the last phone uses [`PhoneModels::gaussian_right_unknown`], every right
//! neighbour's Gaussian merged; when the next phone (or the end) arrives, the frames not yet
//! emitted get the real context.
//!
//! Past the input's end nothing is known, but something will follow: each solve that reaches
//! the input's end adds [`StreamOptions::future_frames`] frames expected to show the first
//! state of whichever phone comes next ([`PhoneModels::gaussian_next_unknown`]), a weak pull
//! that keeps the trajectory from stalling at the edge of what it knows.

use super::mlpg::BandedSystem;
use super::phone_models::{state_in, ClosureTarget, Context, Gaussian};
use super::{AnimateError, PhoneModels};
use crate::phonetics::Phone;
use nalgebra::DVector;
use std::collections::VecDeque;

/// How far the stream looks ahead.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StreamOptions {
    /// Frames of look-ahead: frame `k` is emitted once the phones received reach past frame
    /// `k + lookahead_frames` (or the input has ended).
    pub lookahead_frames: usize,
    /// The most frames one solve covers beyond the frame it emits, when more of the future is
    /// already known than the look-ahead needs (bounds the work per frame).
    pub max_window_frames: usize,
    /// Frames past the input's end that a solve adds, each expected to show the first state
    /// of whichever phone comes next (its Gaussian merged over every phone): a weak pull
    /// towards what usually follows, instead of no future at all.
    pub future_frames: usize,
}

impl Default for StreamOptions {
    /// One frame of look-ahead (40 ms at 25 frames/s), windows of up to 50 frames, and 10
    /// frames of expected future: see `mouthpiece eval stream` for what each look-ahead costs
    /// in mouth error. Without the expected future, a model trained on six sentences lost 13%
    /// at one frame of look-ahead (0.1% with it); the built-in talker's full model was within
    /// 5% either way.
    fn default() -> Self {
        StreamOptions {
            lookahead_frames: 1,
            max_window_frames: 50,
            future_frames: 10,
        }
    }
}

/// A phone received by the stream, with what generation needs of it.
#[derive(Clone, Debug)]
struct Received {
    phone: Phone,
    left: Phone,
    start_s: f64,
    end_s: f64,
    /// One Gaussian per state, for the right context known so far.
    gaussians: Vec<Gaussian>,
    /// The frame nearest its centre among the frames that show it, and its closure target.
    centre: Option<usize>,
    closure: Option<ClosureTarget>,
}

/// Streaming MLPG over [`PhoneModels`]: [`push`](Self::push) phones as they become known,
/// [`finish`](Self::finish) at the end, and take frames with [`next_frame`](Self::next_frame)
/// whenever it has one. Frame `k` shows time `k / fps`; the stream covers every frame before
/// the last phone's end.
pub struct TrajectoryStream<'m> {
    models: &'m PhoneModels,
    fps: f64,
    opts: StreamOptions,
    /// Phones still needed: from the one showing the frame before `emitted` onwards.
    phones: VecDeque<Received>,
    /// End of the input so far, seconds.
    end_s: f64,
    finished: bool,
    /// Frames emitted so far.
    emitted: usize,
    /// The last two frames emitted, oldest first.
    past: VecDeque<DVector<f64>>,
    /// What the frames just past the input's end are expected to show (the first state of
    /// whichever phone follows the last one), when [`StreamOptions::future_frames`] asks.
    next_onset: Option<Gaussian>,
    sys: BandedSystem,
    x: Vec<f64>,
}

impl<'m> TrajectoryStream<'m> {
    /// A stream over `models` at `fps` (which must be the models' training rate).
    pub fn new(
        models: &'m PhoneModels,
        fps: f64,
        opts: StreamOptions,
    ) -> Result<Self, AnimateError> {
        models.check_fps(fps)?;
        if opts.max_window_frames < opts.lookahead_frames {
            return Err(AnimateError::BadOptions(format!(
                "stream window of {} frames is shorter than its look-ahead of {} frames",
                opts.max_window_frames, opts.lookahead_frames
            )));
        }
        Ok(TrajectoryStream {
            models,
            fps,
            opts,
            phones: VecDeque::new(),
            end_s: 0.0,
            finished: false,
            emitted: 0,
            past: VecDeque::with_capacity(2),
            next_onset: None,
            sys: BandedSystem::default(),
            x: Vec::new(),
        })
    }

    /// The frame rate.
    pub fn fps(&self) -> f64 {
        self.fps
    }

    /// The look-ahead in seconds: how far the input must reach past a frame before it is out.
    pub fn lookahead_s(&self) -> f64 {
        self.opts.lookahead_frames as f64 / self.fps
    }

    /// End of the phones received so far, seconds (the next phone starts here).
    pub fn end_s(&self) -> f64 {
        self.end_s
    }

    /// Frames emitted so far.
    pub fn emitted(&self) -> usize {
        self.emitted
    }

    /// Appends `phone`, lasting `duration_s` seconds, after the phones received so far.
    pub fn push(&mut self, phone: Phone, duration_s: f64) -> Result<(), AnimateError> {
        if self.finished {
            return Err(AnimateError::BadOptions(
                "a phone after the stream was finished".into(),
            ));
        }
        if !(duration_s > 0.0 && duration_s.is_finite()) {
            return Err(AnimateError::BadOptions(format!(
                "phone {phone} lasts {duration_s} s (expected a positive, finite duration)"
            )));
        }
        let start_s = self.end_s;
        let end_s = start_s + duration_s;
        if end_s <= start_s {
            return Err(AnimateError::BadOptions(format!(
                "phone {phone} of {duration_s} s after {start_s} s is too short to move time on"
            )));
        }
        let left = match self.phones.len().checked_sub(1) {
            Some(prev) => {
                self.refresh(prev, Some(phone));
                self.phones[prev].phone
            }
            None => Phone::Sil,
        };
        // Pruning always keeps the last phone, so only the first push finds none.
        let first = self.phones.is_empty();
        let mut r = Received {
            phone,
            left,
            start_s,
            end_s,
            gaussians: Vec::new(),
            centre: None,
            closure: None,
        };
        r.centre = centre_frame(&r, first, self.fps);
        self.end_s = end_s;
        self.phones.push_back(r);
        let last = self.phones.len() - 1;
        self.refresh(last, None);
        if self.opts.future_frames > 0 {
            self.next_onset = Some(self.models.gaussian_next_unknown(phone, 0));
        }
        Ok(())
    }

    /// Ends the input: the last phone is followed by silence, and every frame before its end
    /// can be taken.
    pub fn finish(&mut self) {
        if self.finished {
            return;
        }
        self.finished = true;
        if let Some(last) = self.phones.len().checked_sub(1) {
            self.refresh(last, Some(Phone::Sil));
        }
    }

    /// The next frame's c, when the input reaches far enough past it (`Ok(None)` until then,
    /// and after the last frame once finished).
    pub fn next_frame(&mut self) -> Result<Option<DVector<f64>>, AnimateError> {
        let known = frames_before(self.end_s, self.fps);
        let t = self.emitted;
        if t >= known || (!self.finished && t + self.opts.lookahead_frames >= known) {
            return Ok(None);
        }
        let last = (known - 1).min(t + self.opts.max_window_frames);
        let reaches_end = last + 1 == known;
        let future = match (&self.next_onset, reaches_end && !self.finished) {
            (Some(_), true) => self.opts.future_frames,
            _ => 0,
        };
        let c = self.solve(t, last, future, reaches_end && self.finished)?;
        self.emitted += 1;
        if self.past.len() == 2 {
            self.past.pop_front();
        }
        self.past.push_back(c.clone());
        self.prune();
        Ok(Some(c))
    }

    /// The Gaussians and closure target of phone `i` for right context `right` (`None`: not
    /// known yet).
    fn refresh(&mut self, i: usize, right: Option<Phone>) {
        let m = self.models;
        let r = &mut self.phones[i];
        r.gaussians = (0..m.states())
            .map(|s| match right {
                Some(right) => m
                    .gaussian(
                        &Context {
                            left: r.left,
                            centre: r.phone,
                            right,
                        },
                        s,
                    )
                    .clone(),
                None => m.gaussian_right_unknown(r.left, r.phone, s),
            })
            .collect();
        r.closure = m.closure_target(r.phone, &r.gaussians[m.states() / 2]);
    }

    /// Drops phones that no longer show a frame a solve can touch (the frame before the next).
    fn prune(&mut self) {
        let keep_from = self.emitted.saturating_sub(1) as f64 / self.fps;
        while self.phones.len() > 1 && self.phones[0].end_s <= keep_from {
            self.phones.pop_front();
        }
    }

    /// The phone showing frame `k` (one that the input covers).
    fn phone_of(&self, k: usize) -> &Received {
        let t = k as f64 / self.fps;
        let i = self.phones.partition_point(|r| r.end_s <= t);
        &self.phones[i.min(self.phones.len() - 1)]
    }

    /// What frame `k` is asked to reproduce: its state's Gaussian, the gain on its static
    /// precision, and at a bilabial's centre frame the closure target that replaces both.
    fn frame_target(&self, k: usize) -> (&Gaussian, f64, Option<&ClosureTarget>) {
        let m = self.models;
        let r = self.phone_of(k);
        let centre = r.centre == Some(k);
        let state = if centre {
            m.states() / 2
        } else {
            state_in(r.start_s, r.end_s, k as f64 / self.fps, m.states())
        };
        let closure = if centre { r.closure.as_ref() } else { None };
        (
            &r.gaussians[state],
            m.static_precision_gain(r.phone, state),
            closure,
        )
    }

    /// Solves for frames `t..=last` with the frames before `t` fixed at what was emitted, and
    /// returns frame `t`. `at_end`: `last` is the sentence's last frame (its windows are
    /// padded as offline); otherwise windows reaching past `last` are left out.
    fn solve(
        &mut self,
        t: usize,
        last: usize,
        future: usize,
        at_end: bool,
    ) -> Result<DVector<f64>, AnimateError> {
        let mut sys = std::mem::take(&mut self.sys);
        let mut x = std::mem::take(&mut self.x);
        let out = self.solve_with(t, last, future, at_end, &mut sys, &mut x);
        self.sys = sys;
        self.x = x;
        out
    }

    fn solve_with(
        &self,
        t: usize,
        known_last: usize,
        future: usize,
        at_end: bool,
        sys: &mut BandedSystem,
        x: &mut Vec<f64>,
    ) -> Result<DVector<f64>, AnimateError> {
        let n = self.models.n_modes();
        let last = known_last + future;
        let m = last - t + 1;
        let first = t.saturating_sub(1);
        let whole_is_one_frame = at_end && t == 0 && last == 0;
        let windows = [
            super::features::DELTA_WINDOW,
            super::features::DELTA2_WINDOW,
        ];
        let mut targets: Vec<_> = (first..=known_last).map(|j| self.frame_target(j)).collect();
        if let Some(g) = &self.next_onset {
            targets.extend((0..future).map(|_| (g, 1.0, None)));
        }
        let mut out = DVector::zeros(n);
        for d in 0..n {
            sys.reset(m);
            for (j, &(g, gain, closure)) in (first..=last).zip(&targets) {
                if j >= t {
                    let (m0, p0) = match closure {
                        Some(c) => (c.mean[d], c.precision_gain[d] / g.var[d]),
                        None => (g.mean[d], gain / g.var[d]),
                    };
                    sys.add_taps(&[(j - t, 1.0)], m0, p0);
                }
                if whole_is_one_frame {
                    continue;
                }
                let after = if j < last {
                    j + 1
                } else if at_end {
                    j
                } else {
                    continue;
                };
                let before = j.saturating_sub(1);
                for (w, o) in windows.iter().zip([n, 2 * n]) {
                    let (mu, p) = (g.mean[o + d], 1.0 / g.var[o + d]);
                    let mut taps = [(0usize, 0.0f64); 3];
                    let mut n_taps = 0;
                    let mut known = 0.0;
                    for (i, wk) in [(before, w[0]), (j, w[1]), (after, w[2])] {
                        if wk == 0.0 {
                            continue;
                        }
                        if i < t {
                            known += wk * self.past_value(i, t, d);
                        } else {
                            taps[n_taps] = (i - t, wk);
                            n_taps += 1;
                        }
                    }
                    if n_taps > 0 {
                        sys.add_taps(&taps[..n_taps], mu - known, p);
                    }
                }
            }
            sys.solve(x)
                .map_err(|e| super::mlpg::NotPositiveDefinite { frame: t + e.frame })?;
            out[d] = x[0];
        }
        Ok(out)
    }

    /// Mode `d` of emitted frame `i` (one of the two before `t`).
    fn past_value(&self, i: usize, t: usize, d: usize) -> f64 {
        let back = t - i; // 1 or 2
        self.past[self.past.len() - back][d]
    }
}

/// Frames at `fps` whose time `k / fps` is before `end_s`: how many a stream of phones ending
/// at `end_s` gives.
pub fn frames_before(end_s: f64, fps: f64) -> usize {
    let mut k = (end_s * fps).ceil().max(0.0) as usize;
    while k > 0 && (k - 1) as f64 / fps >= end_s {
        k -= 1;
    }
    while (k as f64) / fps < end_s {
        k += 1;
    }
    k
}

/// The frame nearest `r`'s centre among those that show it (frames before its start show the
/// first phone), or `None` when no frame falls inside it.
fn centre_frame(r: &Received, first: bool, fps: f64) -> Option<usize> {
    let lo = if first {
        0
    } else {
        frames_before(r.start_s, fps)
    };
    let hi = frames_before(r.end_s, fps);
    let mid = 0.5 * (r.start_s + r.end_s);
    (lo..hi).min_by(|&a, &b| {
        let da = (a as f64 / fps - mid).abs();
        let db = (b as f64 / fps - mid).abs();
        da.total_cmp(&db)
    })
}
