//! Speaker adaptation of the acoustic model's Gaussian means from aligned speech: a global
//! per-dimension linear transform (diagonal MLLR), robust with seconds of audio, then MAP
//! re-estimation of each Gaussian that saw enough frames.

use super::acoustic::AcousticModel;
use super::features::Features;
use super::graph::PhoneGraph;
use super::viterbi::PathPhone;

/// Sufficient statistics for mean adaptation: per Gaussian, its occupancy and the
/// occupancy-weighted sum of the frames it explained.
#[derive(Clone, Debug)]
pub struct AdaptStats {
    /// `[codebook][stream][density]`.
    occupancy: Vec<f64>,
    /// Same layout as the model's means: `[codebook][stream][density][dimension]`.
    sum_x: Vec<f64>,
    /// Frames accumulated.
    pub frames: usize,
}

impl AdaptStats {
    /// Empty statistics for `am`.
    pub fn new(am: &AcousticModel) -> AdaptStats {
        let s = &am.files.shape;
        let n_g = s.n_codebook * s.stream_len.len() * s.n_density;
        AdaptStats {
            occupancy: vec![0.0; n_g],
            sum_x: vec![0.0; am.files.means.len()],
            frames: 0,
        }
    }

    /// Adds the frames of `feats` with their senones (`senones[t]`, one a frame; frames are
    /// `factor` times as dense as the model's, so each counts `1 / factor`).
    pub fn accumulate(
        &mut self,
        am: &AcousticModel,
        feats: &Features,
        senones: &[u16],
        factor: usize,
    ) {
        let shape = &am.files.shape;
        let nd = shape.n_density;
        let ns = shape.stream_len.len();
        let dim = shape.dim();
        let weight = 1.0 / factor.max(1) as f64;
        let mut fs = am.new_frame_scores();
        for (t, &sen) in senones.iter().enumerate().take(feats.n_frames()) {
            let sen = sen as usize;
            let cb = am.files.mdef.sen_to_ci[sen] as usize;
            let x = feats.frame(t);
            am.score_frame(x, |c| c == cb, &mut fs);
            let mut offset = 0;
            for s in 0..ns {
                let len = shape.stream_len[s];
                let post = am.gaussian_posteriors(sen, s, &fs);
                for (g, p) in post {
                    let gi = (cb * ns + s) * nd + g;
                    let p = p * weight;
                    self.occupancy[gi] += p;
                    let base = cb * nd * dim + offset * nd + g * len;
                    for d in 0..len {
                        self.sum_x[base + d] += p * x[offset + d] as f64;
                    }
                }
                offset += len;
            }
            self.frames += 1;
        }
    }
}

/// What adaptation changed.
#[derive(Clone, Debug, PartialEq)]
pub struct AdaptReport {
    /// Frames (at the model's rate) the statistics came from.
    pub frames: usize,
    /// Gaussians moved by MAP (those with occupancy above a frame).
    pub gaussians_updated: usize,
    /// Mean absolute shift of the means, in units of their standard deviation.
    pub mean_shift_sd: f64,
}

/// The adaptation statistics of a path's frames under `am` (frames `factor` times as dense
/// as the model's).
pub fn path_stats(
    graph: &PhoneGraph,
    am: &AcousticModel,
    feats: &Features,
    path: &[PathPhone],
    factor: usize,
) -> AdaptStats {
    let senones = path_senones(graph, am, feats, path);
    let mut stats = AdaptStats::new(am);
    stats.accumulate(am, feats, &senones, factor);
    stats
}

/// Self-adaptation to one recording: `passes` times, `base`'s means are adapted (with prior
/// weight `tau`, [`adapt_means`]) to the frames of the path found last, as the model that
/// found it scores them, and `search` finds the path again with the adapted model. Returns
/// the last path and the last adapted model (none when `passes` is 0).
pub fn self_adapt<E>(
    base: &AcousticModel,
    graph: &PhoneGraph,
    feats: &Features,
    factor: usize,
    (passes, tau): (usize, f64),
    mut path: Vec<PathPhone>,
    search: impl Fn(&AcousticModel) -> Result<Vec<PathPhone>, E>,
) -> Result<(Vec<PathPhone>, Option<AcousticModel>), E> {
    let mut adapted: Option<AcousticModel> = None;
    for _ in 0..passes {
        let stats = path_stats(
            graph,
            adapted.as_ref().unwrap_or(base),
            feats,
            &path,
            factor,
        );
        let mut next = base.clone();
        adapt_means(&mut next, &stats, tau);
        path = search(&next)?;
        adapted = Some(next);
    }
    Ok((path, adapted))
}

/// Adapts `am`'s means to the statistics: diagonal MLLR (a scale and offset per feature
/// dimension, shared by all Gaussians), then MAP towards each Gaussian's own data with prior
/// weight `tau` frames (`tau` infinite: the transform alone, for little data such as one
/// utterance).
pub fn adapt_means(am: &mut AcousticModel, stats: &AdaptStats, tau: f64) -> AdaptReport {
    let shape = am.files.shape.clone();
    let nd = shape.n_density;
    let ns = shape.stream_len.len();
    let dim = shape.dim();
    let old = am.files.means.clone();
    // Diagonal MLLR: per dimension, weighted least squares of x on μ.
    let mut a_b = vec![(1.0f64, 0.0f64); dim];
    {
        let mut acc = vec![[0f64; 5]; dim];
        for cb in 0..shape.n_codebook {
            let mut offset = 0;
            for s in 0..ns {
                let len = shape.stream_len[s];
                for g in 0..nd {
                    let occ = stats.occupancy[(cb * ns + s) * nd + g];
                    if occ <= 0.0 {
                        continue;
                    }
                    let base = cb * nd * dim + offset * nd + g * len;
                    for d in 0..len {
                        let mu = old[base + d] as f64;
                        let inv = 1.0 / am.files.variances[base + d] as f64;
                        let sx = stats.sum_x[base + d];
                        let a = &mut acc[offset + d];
                        a[0] += occ * mu * mu * inv;
                        a[1] += occ * mu * inv;
                        a[2] += occ * inv;
                        a[3] += mu * sx * inv;
                        a[4] += sx * inv;
                    }
                }
                offset += len;
            }
        }
        for (d, a) in acc.iter().enumerate() {
            let det = a[0] * a[2] - a[1] * a[1];
            // Enough data and a well-posed system; otherwise leave the dimension alone.
            if a[2] > 0.0 && det > 1e-9 * a[0] * a[2] {
                let scale = (a[3] * a[2] - a[1] * a[4]) / det;
                let offset = (a[0] * a[4] - a[1] * a[3]) / det;
                if scale.is_finite() && offset.is_finite() && (0.5..=2.0).contains(&scale) {
                    a_b[d] = (scale, offset);
                }
            }
        }
    }
    let mut updated = 0usize;
    let mut shift = 0f64;
    for cb in 0..shape.n_codebook {
        let mut offset = 0;
        for s in 0..ns {
            let len = shape.stream_len[s];
            for g in 0..nd {
                let occ = stats.occupancy[(cb * ns + s) * nd + g];
                let base = cb * nd * dim + offset * nd + g * len;
                if occ > 1.0 && tau.is_finite() {
                    updated += 1;
                }
                for d in 0..len {
                    let (a, b) = a_b[offset + d];
                    let prior = a * old[base + d] as f64 + b;
                    let sx = stats.sum_x[base + d];
                    let new = if tau.is_infinite() {
                        prior
                    } else {
                        (tau * prior + sx) / (tau + occ)
                    };
                    am.files.means[base + d] = new as f32;
                    shift += (new - old[base + d] as f64).abs()
                        / (am.files.variances[base + d] as f64).sqrt();
                }
            }
            offset += len;
        }
    }
    am.adapted = true;
    am.rebuild();
    AdaptReport {
        frames: stats.frames,
        gaussians_updated: updated,
        mean_shift_sd: shift / old.len().max(1) as f64,
    }
}

/// The senone of every frame of a path: each phone's frames divided among its states by a
/// Viterbi pass inside the phone.
pub fn path_senones(
    graph: &PhoneGraph,
    am: &AcousticModel,
    feats: &Features,
    path: &[PathPhone],
) -> Vec<u16> {
    let mdef = &am.files.mdef;
    let ns = mdef.n_emit_state;
    let nd = ns + 1;
    let mut out = vec![0u16; feats.n_frames()];
    let mut fs = am.new_frame_scores();
    for p in path {
        let pid = graph.nodes[p.node as usize].model_phone as usize;
        let sen = mdef.senones(pid);
        let tm = mdef.phone(pid).tmat as usize;
        let trans = &am.files.transitions[tm * ns * nd..(tm + 1) * ns * nd];
        let n = p.end - p.start;
        if n == 0 {
            continue;
        }
        let cb = mdef.sen_to_ci[sen[0] as usize] as usize;
        let mut score = vec![f32::NEG_INFINITY; ns];
        let mut back = vec![0u8; n * ns];
        for k in 0..n {
            let t = p.start + k;
            am.score_frame(feats.frame(t), |c| c == cb, &mut fs);
            let emit: Vec<f32> = sen
                .iter()
                .map(|&s| am.senone_score(s as usize, &fs))
                .collect();
            let mut next = vec![f32::NEG_INFINITY; ns];
            if k == 0 {
                next[0] = emit[0];
            } else {
                for to in 0..ns {
                    let mut best = (f32::NEG_INFINITY, 0u8);
                    for from in 0..=to {
                        let v = score[from] + trans[from * nd + to];
                        if v > best.0 {
                            best = (v, from as u8);
                        }
                    }
                    next[to] = best.0 + emit[to];
                    back[k * ns + to] = best.1;
                }
            }
            score = next;
        }
        // End in the last state that can exit (the last one when reachable).
        let mut st = (0..ns)
            .rev()
            .find(|&s| score[s] > f32::NEG_INFINITY && trans[s * nd + ns] > f32::NEG_INFINITY)
            .unwrap_or(0);
        for k in (0..n).rev() {
            out[p.start + k] = sen[st];
            if k > 0 {
                st = back[k * ns + st] as usize;
            }
        }
    }
    out
}

/// The model-file section holding a talker's adapted acoustic model.
pub const ADAPTED_SECTION: &[u8; 4] = b"ACMD";
const ADAPTED_VERSION: u32 = 1;

/// The adapted means of `am` as a model-file section (the base model is named by its
/// fingerprint, so only what adaptation changed is stored).
pub fn adapted_section(am: &AcousticModel) -> Vec<u8> {
    let mut w = crate::container::ByteWriter::new();
    w.u32(ADAPTED_VERSION);
    w.u32(am.base_fingerprint());
    w.bytes(am.source.as_bytes());
    w.f32s(&am.files.means);
    w.into_bytes()
}

/// `base` with the adapted means of a section written by [`adapted_section`]; `path` names
/// the model file in errors.
pub fn read_adapted_section(
    bytes: &[u8],
    base: &AcousticModel,
    path: &str,
) -> Result<AcousticModel, super::SpeechError> {
    let err = |m: String| super::SpeechError::Adapted {
        path: path.to_string(),
        message: m,
    };
    let mut r = crate::container::ByteReader::new(bytes, "ACMD");
    let v = r.u32().map_err(|e| err(e.to_string()))?;
    if v != ADAPTED_VERSION {
        return Err(err(format!(
            "adapted acoustic model section version {v}, this build reads {ADAPTED_VERSION}"
        )));
    }
    let fp = r.u32().map_err(|e| err(e.to_string()))?;
    let source = String::from_utf8_lossy(&r.bytes().map_err(|e| err(e.to_string()))?).into_owned();
    if fp != base.base_fingerprint() {
        return Err(err(format!(
            "the acoustic model was adapted from {source} (fingerprint {fp:08x}), not from {} ({:08x})",
            base.source, base.base_fingerprint()
        )));
    }
    let means = r.f32s().map_err(|e| err(e.to_string()))?;
    if means.len() != base.files.means.len() {
        return Err(err(format!(
            "{} adapted means for a model with {}",
            means.len(),
            base.files.means.len()
        )));
    }
    if let Some(i) = means.iter().position(|m| !m.is_finite()) {
        return Err(err(format!("adapted mean {i} is not a finite number")));
    }
    let mut am = base.clone();
    am.files.means = means;
    am.adapted = true;
    am.rebuild();
    Ok(am)
}

/// How to adapt to a talker.
#[derive(Clone, Debug, PartialEq)]
pub struct AdaptOptions {
    /// Rounds of align → re-estimate.
    pub passes: usize,
    /// MAP prior weight, in frames: a Gaussian moves halfway to its data after this many.
    pub tau: f64,
    /// Whether the recordings begin and end with silence.
    pub edge_silence: super::graph::EdgeSilence,
}

impl Default for AdaptOptions {
    fn default() -> Self {
        AdaptOptions {
            passes: 3,
            tau: 10.0,
            edge_silence: Default::default(),
        }
    }
}

/// One recording of the talker with what is said in it.
#[derive(Clone, Debug)]
pub struct Recording {
    /// Its name in messages.
    pub name: String,
    /// The speech.
    pub audio: crate::media::Audio,
    /// What is said, with the pronunciations to allow.
    pub words: Vec<super::graph::WordChoice>,
}

/// Adapts `base` to a talker from their recordings: each pass aligns every recording with
/// the current model, pools the statistics, and re-estimates the means from `base`'s
/// (MLLR, then MAP). Recordings that fail to align are skipped and named in the report.
pub fn adapt_to_talker(
    base: &AcousticModel,
    recordings: &[Recording],
    opts: &AdaptOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<(AcousticModel, TalkerAdaptReport), super::SpeechError> {
    use super::align::{AlignOptions, Aligner};
    use rayon::prelude::*;
    let mut model = base.clone();
    let mut report = TalkerAdaptReport::default();
    let total = opts.passes * recordings.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    for pass in 0..opts.passes {
        let options = AlignOptions {
            edge_silence: opts.edge_silence,
            ..AlignOptions::default()
        };
        let aligner = Aligner::new(model.clone(), options);
        let per: Vec<Result<AdaptStats, String>> = recordings
            .par_iter()
            .map(|rec| {
                let r = aligner.align_for_adaptation(&rec.audio, &rec.words, &rec.name);
                progress(
                    done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1,
                    total,
                );
                r.map_err(|e| format!("{}: {e}", rec.name))
            })
            .collect();
        let mut stats = AdaptStats::new(base);
        let mut skipped = Vec::new();
        for s in per {
            match s {
                Ok(s) => stats.add(&s),
                Err(e) => skipped.push(e),
            }
        }
        if stats.frames == 0 {
            return Err(super::SpeechError::Adapted {
                path: recordings
                    .first()
                    .map(|r| r.name.clone())
                    .unwrap_or_default(),
                message: format!(
                    "no recording could be aligned for adaptation ({})",
                    skipped.join("; ")
                ),
            });
        }
        let mut next = base.clone();
        let r = adapt_means(&mut next, &stats, opts.tau);
        model = next;
        report.passes = pass + 1;
        report.last = Some(r);
        report.skipped = skipped;
    }
    report.recordings = recordings.len() - report.skipped.len();
    Ok((model, report))
}

/// What talker adaptation did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TalkerAdaptReport {
    /// Passes run.
    pub passes: usize,
    /// Recordings used in the last pass.
    pub recordings: usize,
    /// Recordings that could not be aligned (with why).
    pub skipped: Vec<String>,
    /// What the last pass changed.
    pub last: Option<AdaptReport>,
}

impl AdaptStats {
    /// Adds another set of statistics to this one.
    pub fn add(&mut self, other: &AdaptStats) {
        for (a, b) in self.occupancy.iter_mut().zip(&other.occupancy) {
            *a += b;
        }
        for (a, b) in self.sum_x.iter_mut().zip(&other.sum_x) {
            *a += b;
        }
        self.frames += other.frames;
    }
}

/// The acoustic model for the talker of a model file: the voice adapted to it by `train`
/// when the file has one, else the shipped model.
pub fn acoustic_model_of_file(path: &std::path::Path) -> Result<AcousticModel, super::SpeechError> {
    let c = crate::container::Container::load(path)?;
    let base = AcousticModel::builtin();
    match c.get(ADAPTED_SECTION) {
        Some(b) => read_adapted_section(b, &base, &path.display().to_string()),
        None => Ok(base),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::speech::recognise::{triphone_loop, RecogniseOptions};
    use crate::speech::viterbi::best_path;

    #[test]
    fn without_map_every_mean_takes_its_dimensions_transform() {
        let am = AcousticModel::builtin();
        let wav = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/real-speech/bobby.wav");
        let audio = crate::speech::audio::read_speech(&wav).unwrap();
        let feats = am.front_end().features(&audio.samples);
        let graph = triphone_loop(&am, |_, _| 0.0, None);
        let opts = RecogniseOptions::default().search();
        let (path, _) = best_path(&graph, &am, &feats, &opts).unwrap();
        let senones = path_senones(&graph, &am, &feats, &path);
        let mut stats = AdaptStats::new(&am);
        stats.accumulate(&am, &feats, &senones, 1);
        let mut adapted = am.clone();
        adapt_means(&mut adapted, &stats, f64::INFINITY);
        let (old, new) = (&am.files.means, &adapted.files.means);
        assert!(new.iter().all(|m| m.is_finite()));
        assert!(old.iter().zip(new).any(|(a, b)| a != b), "nothing moved");
        // Within one codebook and stream, each dimension's means lie on one line old → new
        // (seen and unseen Gaussians alike): the slope from densities 0 and 1 predicts 2.
        let len = am.files.shape.stream_len[0];
        for d in 0..len {
            let at = |g: usize| g * len + d;
            let (x0, x1, x2) = (old[at(0)] as f64, old[at(1)] as f64, old[at(2)] as f64);
            let (y0, y1, y2) = (new[at(0)] as f64, new[at(1)] as f64, new[at(2)] as f64);
            let slope = (y1 - y0) / (x1 - x0);
            let predicted = y0 + slope * (x2 - x0);
            assert!(
                (predicted - y2).abs() < 1e-3 * (1.0 + y2.abs()),
                "dimension {d}"
            );
            assert!((0.5..=2.0).contains(&slope), "dimension {d}: slope {slope}");
        }
    }
}
