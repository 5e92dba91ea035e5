//! Clustering a tree's contexts: sufficient statistics of the observations, the greedy split
//! under the minimum-description-length stopping rule, and the shrinkage of thin clusters'
//! variances towards the pooled variance.

use super::questions::{Context, Question};
use super::tree::Node;
use super::Gaussian;
use nalgebra::DVector;

/// Sufficient statistics of a set of observations.
#[derive(Clone, Debug)]
pub(super) struct Stats {
    pub(super) n: f64,
    sum: Vec<f64>,
    sumsq: Vec<f64>,
}

impl Stats {
    pub(super) fn new(dim: usize) -> Stats {
        Stats {
            n: 0.0,
            sum: vec![0.0; dim],
            sumsq: vec![0.0; dim],
        }
    }
    pub(super) fn add_obs(&mut self, o: &DVector<f64>) {
        self.n += 1.0;
        for (d, v) in o.iter().enumerate() {
            self.sum[d] += v;
            self.sumsq[d] += v * v;
        }
    }
    pub(super) fn add(&mut self, o: &Stats) {
        self.n += o.n;
        for d in 0..self.sum.len() {
            self.sum[d] += o.sum[d];
            self.sumsq[d] += o.sumsq[d];
        }
    }
    pub(super) fn var(&self, d: usize, floor: f64) -> f64 {
        let m = self.sum[d] / self.n;
        (self.sumsq[d] / self.n - m * m).max(floor)
    }
    /// Log-likelihood under its own ML diagonal Gaussian, without constant terms.
    pub(super) fn loglik(&self, floor: &[f64]) -> f64 {
        if self.n <= 0.0 {
            return 0.0;
        }
        let s: f64 = (0..self.sum.len())
            .map(|d| self.var(d, floor[d]).ln())
            .sum();
        -0.5 * self.n * s
    }
    pub(super) fn gaussian(&self, floor: &[f64]) -> Gaussian {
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
pub(super) fn shrink_variances(gaussians: &mut [Gaussian], prior_frames: f64) {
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

/// Grows one tree greedily: at each node the question with the largest log-likelihood gain,
/// kept when both halves hold `min_count` frames and the gain beats `threshold` (the MDL
/// penalty); leaves push their Gaussian onto `gaussians`.
pub(super) struct Builder<'a> {
    pub(super) items: &'a [(Context, Stats)],
    pub(super) floor: &'a [f64],
    pub(super) questions: &'a [Question],
    pub(super) min_count: f64,
    pub(super) threshold: f64,
    pub(super) nodes: Vec<Node>,
    pub(super) gaussians: &'a mut Vec<Gaussian>,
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
    pub(super) fn build(&mut self, idx: Vec<usize>) -> u32 {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phonetics::Phone;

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
