//! Context-dependent phone models: for every sub-phone state of a phone in its triphone
//! context, a diagonal Gaussian of the observation `[c, Δc, Δ²c]`, tied by phonetic
//! decision-tree clustering (one tree per centre phone and state, as in HTK's `TB`).
//!
//! Each tree starts from every triphone context of its phone and state seen in training and
//! splits greedily on the question about the left or right neighbour (identity, place, manner,
//! height, voicing, rounding, silence, vowel) with the largest log-likelihood gain. A split is
//! kept only when both halves hold at least `min_count` frames and the gain beats the
//! minimum-description-length penalty `mdl_factor · (3·dim) · ln N` (the cost of one more
//! Gaussian's `2·3·dim` parameters over the tree's `N` frames).
//!
//! Trees never mix centre phones, so a critical articulation (the closure of /p b m/) is never
//! averaged with a phone that does not make it. Fallback where data is thin: an unseen
//! triphone follows the feature questions to a leaf; a phone (or one of its states) with fewer
//! than `min_count` training frames uses the tree of the nearest phone by articulatory
//! features ([`feature_distance`]), so every alignment can be generated.

use super::features::drift_free_observations;
use super::AnimateError;
use crate::container::{ByteReader, ByteWriter};
use crate::phonetics::{Alignment, Phone};
use crate::phonetics::{Height, Manner, Place};
use nalgebra::DVector;
use std::collections::BTreeMap;

/// Version of the `PHMD` section layout written by [`PhoneModels::write_section`]. Version 2
/// added the closure targets; version 1 files still load (without them).
pub const SECTION_VERSION: u32 = 2;
/// Fewest training tokens of a bilabial for its own closure target; thinner phones share the
/// target pooled over /p b m/.
pub const MIN_CLOSURE_TOKENS: u32 = 3;
/// Tag of the section in the model container.
pub const SECTION_TAG: &[u8; 4] = b"PHMD";

/// One training sentence: its alignment and the c of each frame (frame `k` shows time `k/fps`).
pub struct TrainExample<'a> {
    pub alignment: &'a Alignment,
    pub c: &'a [DVector<f64>],
    /// The inner-lip aperture (px) of the talker's own landmarks at each frame, when known. It
    /// shows when the lips actually meet in each /p b m/, which teaches the closure targets
    /// ([`PhoneModels::closure_offset`]); without it the closure is the middle state's mean.
    pub aperture_px: Option<&'a [f64]>,
    /// Frames (0-based, sorted) whose c is not to be trusted, such as fits that failed their
    /// quality test: no observation is taken whose Δ window touches one.
    pub flagged_frames: &'a [usize],
}

impl<'a> TrainExample<'a> {
    /// A sentence with no apertures and no flagged frames.
    pub fn new(alignment: &'a Alignment, c: &'a [DVector<f64>]) -> Self {
        TrainExample {
            alignment,
            c,
            aperture_px: None,
            flagged_frames: &[],
        }
    }
}

/// Whether `phone` closes the lips completely (/p b m/): the critical articulation that
/// generation must reach.
pub fn is_bilabial_closure(phone: Phone) -> bool {
    let f = phone.features();
    f.place == Place::Bilabial && matches!(f.manner, Manner::Stop | Manner::Nasal)
}

/// The closure target of one bilabial phone: the mean, over its training tokens, of the c at
/// the frame where the lips were most closed minus the middle-state mean of that token's
/// context. Adding it to a context's middle-state mean gives that context's closure.
#[derive(Clone, Debug, PartialEq)]
struct ClosureOffset {
    phone: Phone,
    offset: Vec<f64>,
    tokens: u32,
}

/// Training settings.
#[derive(Clone, Debug, PartialEq)]
pub struct PhoneModelOptions {
    /// Sub-phone states per phone (3: onset, middle, offset), equal thirds of its duration.
    pub states: usize,
    /// Fewest frames a cluster may hold.
    pub min_count: usize,
    /// Weight of the MDL penalty (1 is plain MDL; smaller grows bigger trees).
    pub mdl_factor: f64,
    /// Variance floor as a fraction of each feature's global variance.
    pub var_floor_ratio: f64,
    /// How firmly generation holds the closure of /p b m/: the closure is a critical
    /// articulation that smoothing across a short phone must not undershoot. With the
    /// appearance model's closure geometry ([`PhoneModels::set_closure_geometry`], which
    /// training through `train` always sets), the phone's centre frame is held at its closure
    /// target with this factor on the static precision of the modes that move the lips;
    /// without it, every mode of every middle-state frame gets the factor. 1 leaves the ML
    /// model alone. Default 10,000 (`eval synthesis` on the built-in talker, model of 20
    /// modes: worst held-out /p b m/ 4.5 px open at 1, 0.36 px at 100, 0.06 px at 1,000,
    /// under 0.1 px at 10,000).
    pub closure_precision_gain: f64,
    /// Strength, in frames, of the prior that shrinks each cluster's variances towards the
    /// variance pooled within clusters, scaled per feature by the share of its variance the
    /// clusters do not explain (0 keeps the ML variances; see `shrink_variances`). The
    /// default, 30, was chosen with `eval synthesis` on the built-in talker (default model:
    /// PSNR 31.15 → 31.38 dB, aperture correlation 0.974 → 0.976, mouth error 0.583 → 0.601 px;
    /// 10 and 50 gave within 0.02 dB of it).
    pub var_prior_frames: f64,
}

impl Default for PhoneModelOptions {
    fn default() -> Self {
        PhoneModelOptions {
            states: 3,
            min_count: 10,
            mdl_factor: 1.0,
            var_floor_ratio: 0.002,
            closure_precision_gain: 10_000.0,
            var_prior_frames: 30.0,
        }
    }
}

/// A phone with its neighbours (`sil` outside the alignment).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Context {
    pub left: Phone,
    pub centre: Phone,
    pub right: Phone,
}

impl Context {
    /// The context of segment `i` of `alignment`.
    pub fn of(alignment: &Alignment, i: usize) -> Context {
        let s = &alignment.segments;
        Context {
            left: if i > 0 { s[i - 1].phone } else { Phone::Sil },
            centre: s[i].phone,
            right: s.get(i + 1).map_or(Phone::Sil, |x| x.phone),
        }
    }
}

/// Which phone of the triphone a question asks about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Position {
    Left,
    Centre,
    Right,
}

/// What a question asks about that phone.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Test {
    Is(Phone),
    Place(Place),
    Manner(Manner),
    Height(Height),
    Voiced,
    Rounded,
    Silence,
    Vowel,
}

const PLACES: [Place; 12] = [
    Place::Bilabial,
    Place::Labiodental,
    Place::Dental,
    Place::Alveolar,
    Place::Postalveolar,
    Place::Palatal,
    Place::Velar,
    Place::Glottal,
    Place::Front,
    Place::Central,
    Place::Back,
    Place::None,
];
const MANNERS: [Manner; 9] = [
    Manner::Stop,
    Manner::Fricative,
    Manner::Affricate,
    Manner::Nasal,
    Manner::Liquid,
    Manner::Glide,
    Manner::Vowel,
    Manner::Diphthong,
    Manner::Silence,
];
const HEIGHTS: [Height; 4] = [Height::High, Height::Mid, Height::Low, Height::NotVowel];

/// A yes/no question about a triphone context.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Question {
    pub position: Position,
    pub test: Test,
}

impl Question {
    /// The answer for `ctx`.
    pub fn ask(&self, ctx: &Context) -> bool {
        let p = match self.position {
            Position::Left => ctx.left,
            Position::Centre => ctx.centre,
            Position::Right => ctx.right,
        };
        let f = p.features();
        match self.test {
            Test::Is(q) => p == q,
            Test::Place(x) => f.place == x,
            Test::Manner(x) => f.manner == x,
            Test::Height(x) => f.height == x && p.is_vowel(),
            Test::Voiced => f.voiced,
            Test::Rounded => f.rounded,
            Test::Silence => p.is_silence(),
            Test::Vowel => p.is_vowel(),
        }
    }

    /// Every question, in a fixed order (feature questions first, so ties favour them).
    /// Questions about the centre phone are not asked: trees are per centre phone.
    pub fn all() -> Vec<Question> {
        let mut tests = vec![Test::Silence, Test::Vowel, Test::Voiced, Test::Rounded];
        tests.extend(PLACES.iter().map(|&p| Test::Place(p)));
        tests.extend(MANNERS.iter().map(|&m| Test::Manner(m)));
        tests.extend(HEIGHTS[..3].iter().map(|&h| Test::Height(h)));
        tests.extend(Phone::ALL.iter().map(|&p| Test::Is(p)));
        let mut out = Vec::new();
        for position in [Position::Left, Position::Right] {
            out.extend(tests.iter().map(|&test| Question { position, test }));
        }
        out
    }

    /// A short name such as `C-place-bilabial` or `R-is-sil`.
    pub fn name(&self) -> String {
        let pos = match self.position {
            Position::Left => "L",
            Position::Centre => "C",
            Position::Right => "R",
        };
        let what = match self.test {
            Test::Is(p) => format!("is-{p}"),
            Test::Place(x) => format!("place-{x:?}").to_lowercase(),
            Test::Manner(x) => format!("manner-{x:?}").to_lowercase(),
            Test::Height(x) => format!("height-{x:?}").to_lowercase(),
            Test::Voiced => "voiced".into(),
            Test::Rounded => "rounded".into(),
            Test::Silence => "silence".into(),
            Test::Vowel => "vowel".into(),
        };
        format!("{pos}-{what}")
    }

    fn encode(&self, w: &mut ByteWriter) {
        w.u8(match self.position {
            Position::Left => 0,
            Position::Centre => 1,
            Position::Right => 2,
        });
        let (kind, value) = match self.test {
            Test::Is(p) => (0, p.index()),
            Test::Place(x) => (1, PLACES.iter().position(|&y| y == x).unwrap_or(0)),
            Test::Manner(x) => (2, MANNERS.iter().position(|&y| y == x).unwrap_or(0)),
            Test::Height(x) => (3, HEIGHTS.iter().position(|&y| y == x).unwrap_or(0)),
            Test::Voiced => (4, 0),
            Test::Rounded => (5, 0),
            Test::Silence => (6, 0),
            Test::Vowel => (7, 0),
        };
        w.u8(kind);
        w.u8(value as u8);
    }

    fn decode(r: &mut ByteReader) -> Result<Question, AnimateError> {
        let bad = |what: String| AnimateError::BadSection(what);
        let position = match r.u8()? {
            0 => Position::Left,
            1 => Position::Centre,
            2 => Position::Right,
            x => return Err(bad(format!("question position {x} (expected 0–2)"))),
        };
        let (kind, v) = (r.u8()?, r.u8()? as usize);
        let pick = |n: usize| {
            if v < n {
                Ok(v)
            } else {
                Err(bad(format!(
                    "question kind {kind} value {v} (expected < {n})"
                )))
            }
        };
        let test = match kind {
            0 => Test::Is(Phone::ALL[pick(Phone::ALL.len())?]),
            1 => Test::Place(PLACES[pick(PLACES.len())?]),
            2 => Test::Manner(MANNERS[pick(MANNERS.len())?]),
            3 => Test::Height(HEIGHTS[pick(HEIGHTS.len())?]),
            4 => Test::Voiced,
            5 => Test::Rounded,
            6 => Test::Silence,
            7 => Test::Vowel,
            x => return Err(bad(format!("question kind {x} (expected 0–7)"))),
        };
        Ok(Question { position, test })
    }
}

/// A diagonal Gaussian of `[c, Δc, Δ²c]` (length `3·n_modes`), and the frames it was fitted to.
#[derive(Clone, Debug, PartialEq)]
pub struct Gaussian {
    pub mean: Vec<f64>,
    pub var: Vec<f64>,
    pub count: u64,
}

/// A node of a decision tree; children always follow their parent in `nodes`.
#[derive(Clone, Debug, PartialEq)]
enum Node {
    Split {
        question: Question,
        yes: u32,
        no: u32,
    },
    Leaf(u32),
}

/// The tree of one centre phone's state; its leaves index the model's Gaussian pool.
#[derive(Clone, Debug, PartialEq)]
struct Tree {
    phone: Phone,
    state: u8,
    nodes: Vec<Node>,
    /// Distinct triphone contexts seen in training.
    contexts_seen: u32,
    /// Training frames.
    frames: u64,
}

impl Tree {
    fn leaf(&self, ctx: &Context) -> u32 {
        let mut at = 0usize;
        loop {
            match &self.nodes[at] {
                Node::Leaf(l) => return *l,
                Node::Split { question, yes, no } => {
                    at = if question.ask(ctx) { *yes } else { *no } as usize;
                }
            }
        }
    }

    /// Depth of the tree (children follow parents, so one backward pass, no recursion).
    fn depth(&self) -> usize {
        let mut d = vec![0usize; self.nodes.len()];
        for i in (0..self.nodes.len()).rev() {
            if let Node::Split { yes, no, .. } = &self.nodes[i] {
                d[i] = 1 + d[*yes as usize].max(d[*no as usize]);
            }
        }
        d.first().copied().unwrap_or(0)
    }
}

/// Trained phone models: decision trees per state, their Gaussians, and phone durations.
#[derive(Clone, Debug, PartialEq)]
pub struct PhoneModels {
    n_modes: usize,
    fps: f64,
    opts: PhoneModelOptions,
    frames: u64,
    states: usize,
    /// Sorted by state, then phone.
    trees: Vec<Tree>,
    gaussians: Vec<Gaussian>,
    /// Mean duration in seconds and count, per phone (`Phone::index`).
    durations: Vec<(f64, u32)>,
    /// `lookup[state][phone]`: index in `trees` of the tree modelling that phone's state
    /// (its own, or the nearest phone's by features). Derived from `trees`.
    lookup: Vec<Vec<u32>>,
    /// Closure targets of the bilabials seen with apertures, in phone order.
    closures: Vec<ClosureOffset>,
    /// The inner-lip gap of the appearance model's shape as a linear function of c, when the
    /// models were trained with their appearance model ([`PhoneModels::set_closure_geometry`]).
    closure_geometry: Option<ClosureGeometry>,
}

/// Where the centre frame of a /p b m/ is held ([`PhoneModels::closure_target`]): a static
/// mean, and a factor on the state's static precision, per mode.
#[derive(Clone, Debug, PartialEq)]
pub struct ClosureTarget {
    pub mean: Vec<f64>,
    pub precision_gain: Vec<f64>,
}

/// The inner-lip gap (px, signed: [`crate::geometry::landmarks::inner_lip_gap_px`]) of the
/// appearance model's shape for c, linearised: `gap(c) ≈ gap_at_zero + Σ gradient[d]·c[d]`.
#[derive(Clone, Debug, PartialEq)]
struct ClosureGeometry {
    gradient: Vec<f64>,
    gap_at_zero: f64,
}

impl ClosureGeometry {
    /// The geometry, when it has one finite gradient value per mode and a finite gap.
    fn checked(gradient: Vec<f64>, gap_at_zero: f64, n_modes: usize) -> Option<Self> {
        (gradient.len() == n_modes
            && gap_at_zero.is_finite()
            && gradient.iter().all(|g| g.is_finite()))
        .then_some(ClosureGeometry {
            gradient,
            gap_at_zero,
        })
    }
}

/// How different two phones are for backoff: place and manner weigh 3, rounding 2, height
/// and voicing 1, and silence against speech 20.
pub fn feature_distance(a: Phone, b: Phone) -> u32 {
    let (fa, fb) = (a.features(), b.features());
    3 * (fa.place != fb.place) as u32
        + 3 * (fa.manner != fb.manner) as u32
        + 2 * (fa.rounded != fb.rounded) as u32
        + (fa.height != fb.height) as u32
        + (fa.voiced != fb.voiced) as u32
        + 20 * (a.is_silence() != b.is_silence()) as u32
}

/// For every state and phone, the tree to use: the phone's own, else the nearest phone's by
/// `feature_distance` (ties to the lower phone index). `None` if a state has no tree.
fn build_lookup(trees: &[Tree], states: usize) -> Option<Vec<Vec<u32>>> {
    (0..states)
        .map(|s| {
            let own: Vec<(Phone, u32)> = trees
                .iter()
                .enumerate()
                .filter(|(_, t)| t.state as usize == s)
                .map(|(i, t)| (t.phone, i as u32))
                .collect();
            Phone::ALL
                .iter()
                .map(|&p| {
                    own.iter()
                        .min_by_key(|(q, _)| (*q != p, feature_distance(p, *q), q.index()))
                        .map(|&(_, i)| i)
                })
                .collect::<Option<Vec<u32>>>()
        })
        .collect()
}

/// Sufficient statistics of a set of observations.
#[derive(Clone, Debug)]
struct Stats {
    n: f64,
    sum: Vec<f64>,
    sumsq: Vec<f64>,
}

impl Stats {
    fn new(dim: usize) -> Stats {
        Stats {
            n: 0.0,
            sum: vec![0.0; dim],
            sumsq: vec![0.0; dim],
        }
    }
    fn add_obs(&mut self, o: &DVector<f64>) {
        self.n += 1.0;
        for (d, v) in o.iter().enumerate() {
            self.sum[d] += v;
            self.sumsq[d] += v * v;
        }
    }
    fn add(&mut self, o: &Stats) {
        self.n += o.n;
        for d in 0..self.sum.len() {
            self.sum[d] += o.sum[d];
            self.sumsq[d] += o.sumsq[d];
        }
    }
    fn var(&self, d: usize, floor: f64) -> f64 {
        let m = self.sum[d] / self.n;
        (self.sumsq[d] / self.n - m * m).max(floor)
    }
    /// Log-likelihood under its own ML diagonal Gaussian, without constant terms.
    fn loglik(&self, floor: &[f64]) -> f64 {
        if self.n <= 0.0 {
            return 0.0;
        }
        let s: f64 = (0..self.sum.len())
            .map(|d| self.var(d, floor[d]).ln())
            .sum();
        -0.5 * self.n * s
    }
    fn gaussian(&self, floor: &[f64]) -> Gaussian {
        Gaussian {
            mean: self.sum.iter().map(|s| s / self.n).collect(),
            var: (0..self.sum.len()).map(|d| self.var(d, floor[d])).collect(),
            count: self.n as u64,
        }
    }
}

/// Shrinks every cluster's variances towards the variance pooled within all clusters: the
/// MAP estimate under a prior centred there and worth `prior_frames · u` frames, where `u` is
/// the share of that feature's variance the clusters leave unexplained (1 for a feature the
/// phones do not control, near 0 for one they do).
///
/// A cluster of a few frames, often all from one or two sentences, otherwise claims a small
/// variance in features its phone does not control (lighting drift, head motion); MLPG, which
/// weighs every frame's mean by its precision, then pulls the whole smooth trajectory of such
/// a feature towards that one cluster's mean. Features the phones do control keep their
/// context-specific variances nearly untouched.
fn shrink_variances(gaussians: &mut [Gaussian], prior_frames: f64) {
    if prior_frames <= 0.0 || gaussians.is_empty() {
        return;
    }
    let dim = gaussians[0].var.len();
    let total: f64 = gaussians.iter().map(|g| g.count as f64).sum();
    if total <= 0.0 {
        return;
    }
    let weighted_mean = |f: &dyn Fn(&Gaussian) -> f64| {
        gaussians.iter().map(|g| g.count as f64 * f(g)).sum::<f64>() / total
    };
    let prior: Vec<(f64, f64)> = (0..dim)
        .map(|d| {
            let within = weighted_mean(&|g| g.var[d]);
            let mean = weighted_mean(&|g| g.mean[d]);
            let between = weighted_mean(&|g| (g.mean[d] - mean).powi(2));
            let unexplained = if within + between > 0.0 {
                within / (within + between)
            } else {
                1.0
            };
            (within, prior_frames * unexplained)
        })
        .collect();
    for g in gaussians.iter_mut() {
        let n = g.count as f64;
        for (v, &(pooled, k)) in g.var.iter_mut().zip(&prior) {
            *v = (n * *v + k * pooled) / (n + k);
        }
    }
}

/// The sub-phone state shown by frame time `t_s` inside `seg` (equal shares of its duration).
pub fn state_at(alignment: &Alignment, seg: usize, t_s: f64, states: usize) -> usize {
    let s = &alignment.segments[seg];
    let dur = s.duration_s();
    let u = if dur > 0.0 {
        ((t_s - s.start_s) / dur).clamp(0.0, 1.0)
    } else {
        0.5
    };
    ((u * states as f64) as usize).min(states.saturating_sub(1))
}

/// Checks an alignment for generation or training.
pub(crate) fn check_alignment(alignment: &Alignment, what: &str) -> Result<(), AnimateError> {
    alignment
        .validate(1e-6)
        .map_err(|source| AnimateError::Alignment {
            what: what.to_string(),
            source,
        })
}

struct Builder<'a> {
    items: &'a [(Context, Stats)],
    floor: &'a [f64],
    questions: &'a [Question],
    min_count: f64,
    threshold: f64,
    nodes: Vec<Node>,
    gaussians: &'a mut Vec<Gaussian>,
}

impl Builder<'_> {
    fn total(&self, idx: &[usize]) -> Stats {
        let mut s = Stats::new(self.floor.len());
        for &i in idx {
            s.add(&self.items[i].1);
        }
        s
    }

    /// Builds the subtree over `idx`, returning its node index.
    fn build(&mut self, idx: Vec<usize>) -> u32 {
        let parent = self.total(&idx);
        let base = parent.loglik(self.floor);
        let mut best: Option<(f64, usize)> = None;
        for (qi, q) in self.questions.iter().enumerate() {
            let mut yes = Stats::new(self.floor.len());
            for &i in &idx {
                if q.ask(&self.items[i].0) {
                    yes.add(&self.items[i].1);
                }
            }
            if yes.n < self.min_count || parent.n - yes.n < self.min_count {
                continue;
            }
            let mut no = parent.clone();
            no.n -= yes.n;
            for d in 0..no.sum.len() {
                no.sum[d] -= yes.sum[d];
                no.sumsq[d] -= yes.sumsq[d];
            }
            let gain = yes.loglik(self.floor) + no.loglik(self.floor) - base;
            if gain > self.threshold && best.is_none_or(|(g, _)| gain > g) {
                best = Some((gain, qi));
            }
        }
        let at = self.nodes.len();
        match best {
            None => {
                self.gaussians.push(parent.gaussian(self.floor));
                self.nodes
                    .push(Node::Leaf((self.gaussians.len() - 1) as u32));
            }
            Some((_, qi)) => {
                let question = self.questions[qi];
                self.nodes.push(Node::Leaf(0)); // replaced below
                let (y, n): (Vec<usize>, Vec<usize>) = idx
                    .into_iter()
                    .partition(|&i| question.ask(&self.items[i].0));
                let yes = self.build(y);
                let no = self.build(n);
                self.nodes[at] = Node::Split { question, yes, no };
            }
        }
        at as u32
    }
}

impl PhoneModels {
    /// Learns the models from aligned training sentences at `fps`.
    ///
    /// Errors: no examples, a bad alignment, c of the wrong length (more than one frame away
    /// from `alignment.n_frames(fps)`), c vectors of differing lengths, non-finite values.
    pub fn train(
        examples: &[TrainExample],
        fps: f64,
        opts: &PhoneModelOptions,
    ) -> Result<Self, AnimateError> {
        if !(fps > 0.0 && fps.is_finite()) {
            return Err(AnimateError::BadFps(fps));
        }
        if opts.states == 0 || opts.states > 255 {
            return Err(AnimateError::BadOptions(format!(
                "states = {} (expected 1–255)",
                opts.states
            )));
        }
        if !(opts.closure_precision_gain >= 1.0 && opts.closure_precision_gain.is_finite()) {
            return Err(AnimateError::BadOptions(format!(
                "closure_precision_gain = {} (expected a finite number ≥ 1)",
                opts.closure_precision_gain
            )));
        }
        if !(opts.var_prior_frames >= 0.0 && opts.var_prior_frames.is_finite()) {
            return Err(AnimateError::BadOptions(format!(
                "var_prior_frames = {} (expected a finite number ≥ 0)",
                opts.var_prior_frames
            )));
        }
        if examples.is_empty() {
            return Err(AnimateError::NoTrainingData);
        }
        let n_modes = examples[0].c.first().map_or(0, |c| c.len());
        if n_modes == 0 {
            return Err(AnimateError::NoTrainingData);
        }
        let dim = 3 * n_modes;
        let mut per_state: Vec<BTreeMap<Context, Stats>> = vec![BTreeMap::new(); opts.states];
        let mut global = Stats::new(dim);
        let mut dur_sum = vec![(0.0f64, 0u32); Phone::ALL.len()];
        for (e, ex) in examples.iter().enumerate() {
            check_alignment(ex.alignment, &format!("training example {e}"))?;
            let expected = ex.alignment.n_frames(fps);
            if ex.c.len().abs_diff(expected) > 1 {
                return Err(AnimateError::FrameCount {
                    example: e,
                    expected,
                    found: ex.c.len(),
                });
            }
            for (k, c) in ex.c.iter().enumerate() {
                if c.len() != n_modes {
                    return Err(AnimateError::ModeCount {
                        example: e,
                        frame: k,
                        expected: n_modes,
                        found: c.len(),
                    });
                }
                if c.iter().any(|v| !v.is_finite()) {
                    return Err(AnimateError::NotFinite {
                        example: e,
                        frame: k,
                    });
                }
            }
            if !ex.flagged_frames.windows(2).all(|w| w[0] < w[1]) {
                return Err(AnimateError::BadOptions(format!(
                    "training example {e}: flagged frames must be sorted and distinct"
                )));
            }
            for s in &ex.alignment.segments {
                let d = &mut dur_sum[s.phone.index()];
                d.0 += s.duration_s();
                d.1 += 1;
            }
            let obs = drift_free_observations(ex.c);
            let flagged = |k: usize| ex.flagged_frames.binary_search(&k).is_ok();
            for (k, o) in obs.iter().enumerate() {
                if flagged(k) || (k > 0 && flagged(k - 1)) || flagged(k + 1) {
                    continue;
                }
                let t = k as f64 / fps;
                let Some(seg) = ex.alignment.segment_at(t) else {
                    continue;
                };
                let state = state_at(ex.alignment, seg, t, opts.states);
                let ctx = Context::of(ex.alignment, seg);
                per_state[state]
                    .entry(ctx)
                    .or_insert_with(|| Stats::new(dim))
                    .add_obs(o);
                global.add_obs(o);
            }
        }
        if global.n < 2.0 {
            return Err(AnimateError::NoTrainingData);
        }
        let floor: Vec<f64> = (0..dim)
            .map(|d| (global.var(d, 0.0) * opts.var_floor_ratio).max(1e-12))
            .collect();
        let questions = Question::all();
        let min_count = opts.min_count.max(1) as f64;
        let mut gaussians = Vec::new();
        let mut trees = Vec::new();
        for (state, map) in per_state.into_iter().enumerate() {
            // Contexts grouped by centre phone (BTreeMap order keeps this deterministic).
            let mut by_phone: BTreeMap<Phone, Vec<(Context, Stats)>> = BTreeMap::new();
            for (ctx, st) in map {
                by_phone.entry(ctx.centre).or_default().push((ctx, st));
            }
            for (phone, items) in by_phone {
                let n_tree: f64 = items.iter().map(|(_, s)| s.n).sum();
                if n_tree < min_count {
                    continue; // too thin: backs off to the nearest phone by features
                }
                let mut b = Builder {
                    items: &items,
                    floor: &floor,
                    questions: &questions,
                    min_count,
                    threshold: opts.mdl_factor * dim as f64 * n_tree.max(2.0).ln(),
                    nodes: Vec::new(),
                    gaussians: &mut gaussians,
                };
                b.build((0..items.len()).collect());
                trees.push(Tree {
                    phone,
                    state: state as u8,
                    nodes: b.nodes,
                    contexts_seen: items.len() as u32,
                    frames: n_tree as u64,
                });
            }
        }
        let lookup = build_lookup(&trees, opts.states).ok_or_else(|| {
            AnimateError::BadOptions(format!(
                "some state of {} has no phone with {} training frames (too little data, or phones too short for that many states at {fps} frames/s)",
                opts.states, opts.min_count
            ))
        })?;
        shrink_variances(&mut gaussians, opts.var_prior_frames);
        let durations = dur_sum
            .iter()
            .map(|&(s, n)| if n > 0 { (s / n as f64, n) } else { (0.0, 0) })
            .collect();
        let mut models = PhoneModels {
            n_modes,
            fps,
            opts: opts.clone(),
            frames: global.n as u64,
            states: opts.states,
            trees,
            gaussians,
            durations,
            lookup,
            closures: Vec::new(),
            closure_geometry: None,
        };
        models.closures = models.learn_closures(examples)?;
        Ok(models)
    }

    /// The closure target of every bilabial with tokens in `examples` that have apertures:
    /// per token, the frame of smallest aperture (ties: nearest the phone's centre), its c
    /// less the token's middle-state mean, averaged.
    fn learn_closures(
        &self,
        examples: &[TrainExample],
    ) -> Result<Vec<ClosureOffset>, AnimateError> {
        let mut sums: BTreeMap<Phone, (Vec<f64>, u32)> = BTreeMap::new();
        for (e, ex) in examples.iter().enumerate() {
            let Some(ap) = ex.aperture_px else {
                continue;
            };
            if ap.len() != ex.c.len() {
                return Err(AnimateError::BadOptions(format!(
                    "training example {e}: {} apertures for {} frames",
                    ap.len(),
                    ex.c.len()
                )));
            }
            let segs = ex.alignment.frame_segments(self.fps, ex.c.len());
            for (i, seg) in ex.alignment.segments.iter().enumerate() {
                if !is_bilabial_closure(seg.phone) {
                    continue;
                }
                let mid = seg.mid_s();
                let apex = (0..ex.c.len())
                    .filter(|&k| {
                        segs[k] == i
                            && ap[k].is_finite()
                            && ex.flagged_frames.binary_search(&k).is_err()
                    })
                    .min_by(|&a, &b| {
                        let key = |k: usize| (ap[k], (k as f64 / self.fps - mid).abs());
                        let (ka, kb) = (key(a), key(b));
                        ka.0.total_cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
                    });
                let Some(k) = apex else {
                    continue;
                };
                let g = self.gaussian(&Context::of(ex.alignment, i), self.states / 2);
                let entry = sums
                    .entry(seg.phone)
                    .or_insert_with(|| (vec![0.0; self.n_modes], 0));
                for (d, v) in entry.0.iter_mut().enumerate() {
                    *v += ex.c[k][d] - g.mean[d];
                }
                entry.1 += 1;
            }
        }
        Ok(sums
            .into_iter()
            .map(|(phone, (sum, tokens))| ClosureOffset {
                phone,
                offset: sum.iter().map(|v| v / tokens as f64).collect(),
                tokens,
            })
            .collect())
    }

    /// Tells the models how c opens and closes the lips of their appearance model: the signed
    /// inner-lip gap is `gap_at_zero + gradient·c` (px). With it, every /p b m/ is generated
    /// closed at its centre frame ([`closure_target`](Self::closure_target)). Errors when the
    /// gradient's length is not the models' mode count or a value is not finite.
    pub fn set_closure_geometry(
        &mut self,
        gradient: Vec<f64>,
        gap_at_zero: f64,
    ) -> Result<(), AnimateError> {
        let n = gradient.len();
        let geo =
            ClosureGeometry::checked(gradient, gap_at_zero, self.n_modes).ok_or_else(|| {
                AnimateError::BadOptions(format!(
                    "closure geometry of {n} values for {} modes (or not finite)",
                    self.n_modes
                ))
            })?;
        self.closure_geometry = Some(geo);
        Ok(())
    }

    /// The static target of the centre frame of bilabial `phone` whose middle state is `g`:
    /// the state's mean plus the phone's closure offset ([`closure_offset`](Self::closure_offset)),
    /// then, if the lips would still be apart there, the most likely c under the state's static
    /// variances whose inner-lip gap is zero (with the closure geometry). `None` when neither
    /// is known or `phone` is not a bilabial.
    ///
    /// The precision gains say how firmly each mode is held there. With the closure geometry,
    /// [`PhoneModelOptions::closure_precision_gain`] goes to the modes in proportion to their
    /// share of the gap's variance under the state, so the lips are held shut while modes that
    /// do not move them (lighting, a head turn, the eyes) stay free; a uniform gain would
    /// drag those towards one state's mean over the whole smooth trajectory. Without it, every
    /// mode gets the full gain.
    pub fn closure_target(&self, phone: Phone, g: &Gaussian) -> Option<ClosureTarget> {
        if !is_bilabial_closure(phone) {
            return None;
        }
        let offset = self.closure_offset(phone);
        if offset.is_none() && self.closure_geometry.is_none() {
            return None;
        }
        let n = self.n_modes;
        let gain = self.opts.closure_precision_gain;
        let mut mean: Vec<f64> = g.mean[..n].to_vec();
        if let Some(o) = offset {
            for (v, d) in mean.iter_mut().zip(o.iter()) {
                *v += d;
            }
        }
        let mut precision_gain = vec![gain; n];
        if let Some(geo) = &self.closure_geometry {
            let var = &g.var[..n];
            let gap = geo.gap_at_zero
                + geo
                    .gradient
                    .iter()
                    .zip(&mean)
                    .map(|(a, v)| a * v)
                    .sum::<f64>();
            let spread: f64 = geo.gradient.iter().zip(var).map(|(a, s)| a * a * s).sum();
            if spread > 0.0 {
                if gap > 0.0 {
                    for ((v, a), s) in mean.iter_mut().zip(&geo.gradient).zip(var) {
                        *v -= s * a * gap / spread;
                    }
                }
                for ((p, a), s) in precision_gain.iter_mut().zip(&geo.gradient).zip(var) {
                    *p = 1.0 + (gain - 1.0) * a * a * s / spread;
                }
            }
        }
        Some(ClosureTarget {
            mean,
            precision_gain,
        })
    }

    /// What to add to the static mean of the middle state of bilabial `phone` at the frame of
    /// its closure: the phone's own closure target with at least [`MIN_CLOSURE_TOKENS`]
    /// tokens, else the target pooled over every bilabial, else `None` (no apertures in
    /// training, or not a bilabial).
    pub fn closure_offset(&self, phone: Phone) -> Option<std::borrow::Cow<'_, [f64]>> {
        if !is_bilabial_closure(phone) {
            return None;
        }
        if let Some(c) = self
            .closures
            .iter()
            .find(|c| c.phone == phone && c.tokens >= MIN_CLOSURE_TOKENS)
        {
            return Some(std::borrow::Cow::Borrowed(&c.offset));
        }
        let total: u32 = self.closures.iter().map(|c| c.tokens).sum();
        if total < MIN_CLOSURE_TOKENS {
            return None;
        }
        let mut pooled = vec![0.0; self.n_modes];
        for c in &self.closures {
            for (p, v) in pooled.iter_mut().zip(&c.offset) {
                *p += v * c.tokens as f64 / total as f64;
            }
        }
        Some(std::borrow::Cow::Owned(pooled))
    }

    /// Length of c the models describe.
    pub fn n_modes(&self) -> usize {
        self.n_modes
    }

    /// Sub-phone states per phone.
    pub fn states(&self) -> usize {
        self.states
    }

    /// Frame rate of the training data.
    pub fn fps(&self) -> f64 {
        self.fps
    }

    /// The Gaussian of `[c, Δc, Δ²c]` for state `state` of the phone in `ctx`.
    pub fn gaussian(&self, ctx: &Context, state: usize) -> &Gaussian {
        let state = state.min(self.states - 1);
        let tree = &self.trees[self.lookup[state][ctx.centre.index()] as usize];
        &self.gaussians[tree.leaf(ctx) as usize]
    }

    /// The factor on the static precision of `state` of `phone` when generating (see
    /// [`PhoneModelOptions::closure_precision_gain`]).
    pub fn static_precision_gain(&self, phone: Phone, state: usize) -> f64 {
        // With the closure geometry the closure is held at the phone's centre frame alone,
        // along the modes that move the lips (`closure_target`).
        if self.closure_geometry.is_none() && is_bilabial_closure(phone) && state == self.states / 2
        {
            self.opts.closure_precision_gain
        } else {
            1.0
        }
    }

    /// Mean training duration of `phone` in seconds; for a phone never seen, the mean over
    /// seen phones of the same manner, else over all phones.
    pub fn mean_duration_s(&self, phone: Phone) -> f64 {
        let (d, n) = self.durations[phone.index()];
        if n > 0 {
            return d;
        }
        let pool = |keep: &dyn Fn(Phone) -> bool| {
            let (mut s, mut n) = (0.0, 0u32);
            for p in Phone::ALL.iter().copied().filter(|&p| keep(p)) {
                let (d, c) = self.durations[p.index()];
                s += d * c as f64;
                n += c;
            }
            (n > 0).then(|| s / n as f64)
        };
        let manner = phone.features().manner;
        pool(&|p: Phone| p.features().manner == manner)
            .or_else(|| pool(&|_| true))
            .unwrap_or(0.1)
    }

    /// Encodes the models as the payload of the `PHMD` container section.
    pub fn write_section(&self) -> Vec<u8> {
        let mut w = ByteWriter::new();
        w.u32(SECTION_VERSION);
        w.u32(self.n_modes as u32);
        w.f64(self.fps);
        w.u32(self.opts.states as u32);
        w.u64(self.opts.min_count as u64);
        w.f64(self.opts.mdl_factor);
        w.f64(self.opts.var_floor_ratio);
        w.f64(self.opts.closure_precision_gain);
        w.f64(self.opts.var_prior_frames);
        w.u64(self.frames);
        w.f64s(&self.durations.iter().map(|d| d.0).collect::<Vec<_>>());
        w.u32s(&self.durations.iter().map(|d| d.1).collect::<Vec<_>>());
        w.u32(self.trees.len() as u32);
        for t in &self.trees {
            w.u8(t.phone.index() as u8);
            w.u8(t.state);
            w.u32(t.contexts_seen);
            w.u64(t.frames);
            w.u32(t.nodes.len() as u32);
            for n in &t.nodes {
                match n {
                    Node::Leaf(l) => {
                        w.u8(0);
                        w.u32(*l);
                    }
                    Node::Split { question, yes, no } => {
                        w.u8(1);
                        question.encode(&mut w);
                        w.u32(*yes);
                        w.u32(*no);
                    }
                }
            }
        }
        w.u32(self.gaussians.len() as u32);
        for g in &self.gaussians {
            w.f64s(&g.mean);
            w.f64s(&g.var);
            w.u64(g.count);
        }
        w.u32(self.closures.len() as u32);
        for c in &self.closures {
            w.u8(c.phone.index() as u8);
            w.u32(c.tokens);
            w.f64s(&c.offset);
        }
        match &self.closure_geometry {
            None => w.u8(0),
            Some(geo) => {
                w.u8(1);
                w.f64s(&geo.gradient);
                w.f64(geo.gap_at_zero);
            }
        }
        w.into_bytes()
    }

    /// The phone models in the `PHMD` section of the model file at `path`, or `None` when the
    /// file has no such section (a model trained without alignments).
    pub fn load(path: &std::path::Path) -> Result<Option<Self>, AnimateError> {
        let c = crate::container::Container::load(path)?;
        c.get(SECTION_TAG)
            .map(|bytes| {
                Self::read_section(bytes).map_err(|e| AnimateError::InFile {
                    path: path.display().to_string(),
                    source: Box::new(e),
                })
            })
            .transpose()
    }

    /// Decodes a `PHMD` section, checking every index, length and variance.
    pub fn read_section(bytes: &[u8]) -> Result<Self, AnimateError> {
        let bad = |s: String| AnimateError::BadSection(s);
        let mut r = ByteReader::new(bytes, "PHMD");
        let version = r.u32()?;
        if !(1..=SECTION_VERSION).contains(&version) {
            return Err(bad(format!(
                "version {version}, but this build reads versions 1 to {SECTION_VERSION}"
            )));
        }
        let n_modes = r.u32()? as usize;
        let fps = r.f64()?;
        let states = r.u32()? as usize;
        let mut opts = PhoneModelOptions {
            states,
            min_count: r.u64()? as usize,
            mdl_factor: r.f64()?,
            var_floor_ratio: r.f64()?,
            closure_precision_gain: r.f64()?,
            var_prior_frames: 0.0,
        };
        if version >= 2 {
            opts.var_prior_frames = r.f64()?;
            if !(opts.var_prior_frames >= 0.0 && opts.var_prior_frames.is_finite()) {
                return Err(bad(format!("variance prior {}", opts.var_prior_frames)));
            }
        }
        if !(opts.closure_precision_gain >= 1.0 && opts.closure_precision_gain.is_finite()) {
            return Err(bad(format!("closure gain {}", opts.closure_precision_gain)));
        }
        let frames = r.u64()?;
        let dmeans = r.f64s()?;
        let dcounts = r.u32s()?;
        if dmeans.len() != Phone::ALL.len() || dcounts.len() != Phone::ALL.len() {
            return Err(bad(format!(
                "{} phone durations (expected {})",
                dmeans.len(),
                Phone::ALL.len()
            )));
        }
        let n_trees = r.u32()? as usize;
        if n_modes == 0
            || !fps.is_finite()
            || fps <= 0.0
            || states == 0
            || states > 255
            || n_trees > bytes.len()
        {
            return Err(bad(format!(
                "header n_modes {n_modes}, fps {fps}, {n_trees} trees for {states} states"
            )));
        }
        let mut trees: Vec<Tree> = Vec::with_capacity(n_trees);
        for ti in 0..n_trees {
            let (pi, state) = (r.u8()? as usize, r.u8()?);
            if pi >= Phone::ALL.len() || state as usize >= states {
                return Err(bad(format!("tree {ti} for phone {pi} state {state}")));
            }
            let phone = Phone::ALL[pi];
            if let Some(prev) = trees.last() {
                if (prev.state, prev.phone) >= (state, phone) {
                    return Err(bad(format!("tree {ti} out of order or repeated")));
                }
            }
            let contexts_seen = r.u32()?;
            let frames = r.u64()?;
            let n_nodes = r.u32()? as usize;
            if n_nodes == 0 || n_nodes > bytes.len() {
                return Err(bad(format!("tree {ti} has {n_nodes} nodes")));
            }
            let mut nodes = Vec::with_capacity(n_nodes);
            for ni in 0..n_nodes {
                nodes.push(match r.u8()? {
                    0 => Node::Leaf(r.u32()?),
                    1 => {
                        let question = Question::decode(&mut r)?;
                        let (yes, no) = (r.u32()?, r.u32()?);
                        // Children after their parent: no cycles, every walk ends.
                        for c in [yes, no] {
                            if c as usize <= ni || c as usize >= n_nodes {
                                return Err(bad(format!(
                                    "tree {ti} node {ni} points to node {c} (expected {}..{n_nodes})",
                                    ni + 1
                                )));
                            }
                        }
                        Node::Split { question, yes, no }
                    }
                    x => return Err(bad(format!("tree {ti} node {ni} kind {x}"))),
                });
            }
            trees.push(Tree {
                phone,
                state,
                nodes,
                contexts_seen,
                frames,
            });
        }
        let n_g = r.u32()? as usize;
        if n_g > bytes.len() {
            return Err(bad(format!("{n_g} Gaussians")));
        }
        let mut gaussians = Vec::with_capacity(n_g);
        for gi in 0..n_g {
            let mean = r.f64s()?;
            let var = r.f64s()?;
            let count = r.u64()?;
            if mean.len() != 3 * n_modes || var.len() != 3 * n_modes {
                return Err(bad(format!(
                    "Gaussian {gi} has {} means and {} variances (expected {})",
                    mean.len(),
                    var.len(),
                    3 * n_modes
                )));
            }
            if mean.iter().any(|m| !m.is_finite())
                || var.iter().any(|v| !(*v > 0.0 && v.is_finite()))
            {
                return Err(bad(format!(
                    "Gaussian {gi} has a non-finite mean or a non-positive variance"
                )));
            }
            gaussians.push(Gaussian { mean, var, count });
        }
        for (ti, t) in trees.iter().enumerate() {
            for n in &t.nodes {
                if let Node::Leaf(l) = n {
                    if *l as usize >= n_g {
                        return Err(bad(format!("tree {ti} leaf {l} of {n_g} Gaussians")));
                    }
                }
            }
        }
        let mut closures = Vec::new();
        let mut closure_geometry = None;
        if version >= 2 {
            let n_c = r.u32()? as usize;
            if n_c > Phone::ALL.len() {
                return Err(bad(format!("{n_c} closure targets")));
            }
            for ci in 0..n_c {
                let pi = r.u8()? as usize;
                let tokens = r.u32()?;
                let offset = r.f64s()?;
                let phone = Phone::ALL.get(pi).copied();
                match phone {
                    Some(phone)
                        if is_bilabial_closure(phone)
                            && tokens > 0
                            && offset.len() == n_modes
                            && offset.iter().all(|v| v.is_finite())
                            && closures
                                .last()
                                .is_none_or(|c: &ClosureOffset| c.phone < phone) =>
                    {
                        closures.push(ClosureOffset {
                            phone,
                            offset,
                            tokens,
                        })
                    }
                    _ => {
                        return Err(bad(format!(
                            "closure target {ci} (phone {pi}, {tokens} tokens, {} values)",
                            offset.len()
                        )))
                    }
                }
            }
            closure_geometry = match r.u8()? {
                0 => None,
                1 => {
                    let gradient = r.f64s()?;
                    let gap_at_zero = r.f64()?;
                    let n = gradient.len();
                    Some(
                        ClosureGeometry::checked(gradient, gap_at_zero, n_modes).ok_or_else(
                            || {
                                bad(format!(
                                    "closure geometry of {n} values for {n_modes} modes"
                                ))
                            },
                        )?,
                    )
                }
                x => return Err(bad(format!("closure geometry flag {x}"))),
            };
        }
        if !r.is_done() {
            return Err(bad("trailing bytes".into()));
        }
        let lookup =
            build_lookup(&trees, states).ok_or_else(|| bad("a state without any tree".into()))?;
        Ok(PhoneModels {
            n_modes,
            fps,
            opts,
            frames,
            states,
            trees,
            gaussians,
            durations: dmeans.into_iter().zip(dcounts).collect(),
            lookup,
            closures,
            closure_geometry,
        })
    }

    /// Figures about the models: frames, contexts seen, trees and clusters per state, the
    /// deepest tree, and which phones back off to another phone's models.
    pub fn summary(&self) -> serde_json::Value {
        let per_state: Vec<serde_json::Value> = (0..self.states)
            .map(|s| {
                let trees: Vec<&Tree> = self
                    .trees
                    .iter()
                    .filter(|t| t.state as usize == s)
                    .collect();
                let leaves: usize = trees
                    .iter()
                    .map(|t| {
                        t.nodes
                            .iter()
                            .filter(|n| matches!(n, Node::Leaf(_)))
                            .count()
                    })
                    .sum();
                serde_json::json!({
                    "state": s,
                    "trees": trees.len(),
                    "contexts_seen": trees.iter().map(|t| t.contexts_seen as u64).sum::<u64>(),
                    "clusters": leaves,
                    "max_tree_depth": trees.iter().map(|t| t.depth()).max().unwrap_or(0),
                })
            })
            .collect();
        let backoff: serde_json::Map<String, serde_json::Value> = Phone::ALL
            .iter()
            .filter_map(|&p| {
                let t = &self.trees[self.lookup[self.states / 2][p.index()] as usize];
                (t.phone != p).then(|| (p.name().to_string(), t.phone.name().into()))
            })
            .collect();
        serde_json::json!({
            "n_modes": self.n_modes,
            "fps": self.fps,
            "states": self.states,
            "training_frames": self.frames,
            "phones_seen": self.durations.iter().filter(|d| d.1 > 0).count(),
            "contexts_seen": self.trees.iter().map(|t| t.contexts_seen as u64).sum::<u64>(),
            "trees": self.trees.len(),
            "clusters": self.gaussians.len(),
            "min_count": self.opts.min_count,
            "mdl_factor": self.opts.mdl_factor,
            "closure_precision_gain": self.opts.closure_precision_gain,
            "var_prior_frames": self.opts.var_prior_frames,
            "closure_tokens": self
                .closures
                .iter()
                .map(|c| (c.phone.name().to_string(), serde_json::Value::from(c.tokens)))
                .collect::<serde_json::Map<_, _>>(),
            "closure_geometry": self.closure_geometry.is_some(),
            "middle_state_backoff": backoff,
            "per_state": per_state,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phonetics::Segment;

    fn seg(phone: Phone, start_s: f64, end_s: f64) -> Segment {
        Segment {
            phone,
            start_s,
            end_s,
        }
    }

    #[test]
    fn questions_answer_from_the_neighbours_features() {
        let ctx = Context {
            left: Phone::W,
            centre: Phone::Iy,
            right: Phone::Sp,
        };
        let q = |position, test| Question { position, test }.ask(&ctx);
        assert!(q(Position::Left, Test::Rounded));
        assert!(q(Position::Left, Test::Place(Place::Bilabial)));
        assert!(!q(Position::Left, Test::Vowel));
        assert!(q(Position::Right, Test::Silence));
        assert!(!q(Position::Right, Test::Is(Phone::Sil)));
        assert!(q(Position::Centre, Test::Height(Height::High)));
        // Consonants have no vowel height.
        assert!(!q(Position::Left, Test::Height(Height::NotVowel)));
    }

    #[test]
    fn every_question_survives_encoding() {
        for q in Question::all() {
            let mut w = ByteWriter::new();
            q.encode(&mut w);
            let bytes = w.into_bytes();
            let back = Question::decode(&mut ByteReader::new(&bytes, "Q")).unwrap();
            assert_eq!(back, q, "{}", q.name());
        }
    }

    #[test]
    fn backoff_prefers_the_phone_itself_then_the_nearest_by_features() {
        assert_eq!(feature_distance(Phone::Zh, Phone::Zh), 0);
        let nearest = |p: Phone| {
            Phone::ALL
                .iter()
                .copied()
                .filter(|&q| q != p)
                .min_by_key(|&q| (feature_distance(p, q), q.index()))
                .unwrap()
        };
        assert_eq!(nearest(Phone::Zh), Phone::Sh);
        assert_eq!(nearest(Phone::B), Phone::P);
        assert_eq!(nearest(Phone::Sp), Phone::Sil);
    }

    #[test]
    fn states_split_a_phone_into_equal_thirds() {
        let a = Alignment::new(vec![seg(Phone::Sil, 0.0, 0.3), seg(Phone::Aa, 0.3, 0.6)]);
        assert_eq!(state_at(&a, 1, 0.31, 3), 0);
        assert_eq!(state_at(&a, 1, 0.45, 3), 1);
        assert_eq!(state_at(&a, 1, 0.59, 3), 2);
        assert_eq!(state_at(&a, 1, 0.9, 3), 2);
        let ctx = Context::of(&a, 0);
        assert_eq!((ctx.left, ctx.right), (Phone::Sil, Phone::Aa));
    }

    #[test]
    fn shrinkage_lifts_thin_clusters_only_in_features_the_phones_do_not_explain() {
        // Feature 0: the clusters' means differ a lot (phones explain it). Feature 1: same
        // mean everywhere (a nuisance); the thin cluster claims a tiny variance in both.
        let mk = |m0: f64, v: [f64; 2], count| Gaussian {
            mean: vec![m0, 0.0],
            var: v.to_vec(),
            count,
        };
        let mut gs = vec![
            mk(-10.0, [1.0, 1.0], 1000),
            mk(10.0, [1.0, 1.0], 1000),
            mk(0.0, [0.01, 0.01], 5),
        ];
        shrink_variances(&mut gs, 30.0);
        let thin = &gs[2];
        // Nuisance: pulled most of the way to the pooled variance (≈ 1).
        assert!(thin.var[1] > 0.8, "{:?}", thin.var);
        // Explained by the phones (1% unexplained): a prior of 0.3 frames, so it stays small.
        assert!(thin.var[0] < 0.1, "{:?}", thin.var);
        // Big clusters barely move; 0 frames of prior changes nothing.
        assert!((gs[0].var[1] - 1.0).abs() < 0.01);
        let mut same = vec![mk(0.0, [0.5, 0.5], 3)];
        shrink_variances(&mut same, 0.0);
        assert_eq!(same[0].var, vec![0.5, 0.5]);
    }

    #[test]
    fn a_split_is_taken_only_when_it_pays() {
        // Two left contexts with clearly different c: the tree splits on the left phone.
        let mut items = Vec::new();
        for (left, v) in [(Phone::W, 1.0), (Phone::S, -1.0)] {
            let mut st = Stats::new(3);
            for k in 0..40 {
                st.add_obs(&DVector::from_vec(vec![
                    v + 0.01 * (k % 3) as f64,
                    0.0,
                    0.0,
                ]));
            }
            let ctx = Context {
                left,
                centre: Phone::Iy,
                right: Phone::Sil,
            };
            items.push((ctx, st));
        }
        let floor = vec![1e-6; 3];
        let questions = Question::all();
        let mut gaussians = Vec::new();
        let mut b = Builder {
            items: &items,
            floor: &floor,
            questions: &questions,
            min_count: 10.0,
            threshold: 3.0 * 80f64.ln(),
            nodes: Vec::new(),
            gaussians: &mut gaussians,
        };
        b.build(vec![0, 1]);
        assert_eq!(b.nodes.len(), 3);
        assert_eq!(gaussians.len(), 2);
        // With a minimum count above either half, it stays one cluster.
        let mut gaussians = Vec::new();
        let mut b = Builder {
            items: &items,
            floor: &floor,
            questions: &questions,
            min_count: 41.0,
            threshold: 0.0,
            nodes: Vec::new(),
            gaussians: &mut gaussians,
        };
        b.build(vec![0, 1]);
        assert_eq!(gaussians.len(), 1);
    }
}
