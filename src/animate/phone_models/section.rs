//! The models' section of the model file (`PHMD`): writing it, reading it back with every
//! index, length and variance checked, and loading it from a model file.

use super::closure::{is_bilabial_closure, ClosureGeometry, ClosureOffset};
use super::questions::Question;
use super::tree::{build_lookup, Node, Tree};
use super::{Gaussian, PhoneModelOptions, PhoneModels};
use crate::animate::AnimateError;
use crate::container::{ByteReader, ByteWriter};
use crate::phonetics::Phone;

/// Version of the `PHMD` section layout written by [`PhoneModels::write_section`]. Version 2
/// added the closure targets; version 1 files still load (without them).
pub const SECTION_VERSION: u32 = 2;
/// Tag of the section in the model container.
pub const SECTION_TAG: &[u8; 4] = b"PHMD";

impl PhoneModels {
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
        }
        if let Some(m) = opts.problem() {
            return Err(bad(m));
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
        // A tree takes at least 23 bytes (phone, state, counts, one 5-byte leaf), a node 5,
        // a Gaussian 24 (two empty arrays and a count): counts that the bytes left cannot
        // hold are refused before anything is allocated for them.
        let n_trees = r.u32()?;
        let n_trees = r.check_count(n_trees.into(), 23, "trees")?;
        if n_modes == 0
            || n_modes > 1 << 16
            || !fps.is_finite()
            || fps <= 0.0
            || states == 0
            || states > 255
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
            let n_nodes = r.u32()?;
            let n_nodes = r.check_count(n_nodes.into(), 5, "tree nodes")?;
            if n_nodes == 0 {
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
        let n_g = r.u32()?;
        let n_g = r.check_count(n_g.into(), 24, "Gaussians")?;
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
}
