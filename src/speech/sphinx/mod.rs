//! Readers for CMU Sphinx's acoustic-model files: `feat.params`, the binary `mdef`, the
//! Gaussian codebooks (`means`, `variances`), the quantised mixture weights (`sendump`), the
//! transition matrices and `noisedict`. Each checks sizes against the others before it
//! allocates, and every error names the file.

mod gauden;
mod mdef;
mod mixw;
mod params;
mod s3;
mod tmat;

pub use gauden::{read_gauden, GaudenShape, VARIANCE_FLOOR};
pub use mdef::{Mdef, PhoneEntry, WordPos};
pub use mixw::{read_sendump, MixtureWeights, SENDUMP_STEP_NATS};
pub use params::{Cmn, FeatParams, Transform};
pub use tmat::{read_tmat, TRANSITION_FLOOR};

/// A model file that cannot be used, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {message}")]
pub struct ModelFileError {
    /// The file.
    pub file: String,
    /// What is wrong with it.
    pub message: String,
}

impl ModelFileError {
    pub(crate) fn new(file: &str, message: impl Into<String>) -> Self {
        ModelFileError {
            file: file.to_string(),
            message: message.into(),
        }
    }
}

/// The parsed files of one Sphinx continuous or PTM model.
#[derive(Clone, Debug)]
pub struct SphinxFiles {
    /// `feat.params`.
    pub params: FeatParams,
    /// The model definition.
    pub mdef: Mdef,
    /// The dimensions of the Gaussian files.
    pub shape: GaudenShape,
    /// `[codebook][stream][density][dimension]`.
    pub means: Vec<f32>,
    /// Same layout as `means`.
    pub variances: Vec<f32>,
    /// The mixture weights of every senone.
    pub mixture_weights: MixtureWeights,
    /// Emitting states per HMM.
    pub n_state: usize,
    /// ln transition probabilities, `[matrix][from][to]` with `n_state + 1` destinations.
    pub transitions: Vec<f32>,
    /// `noisedict`: filler words and their phones (`<sil> SIL`, `[NOISE] +NSN+`, …).
    pub fillers: Vec<(String, String)>,
}

impl SphinxFiles {
    /// Parses a model from its files; `read(name)` returns the bytes of the file `name`
    /// (`feat.params`, `mdef`, …), borrowed or owned, and `dir` is the folder they came
    /// from, for messages.
    pub fn parse(
        dir: &str,
        read: impl Fn(&str) -> Result<std::borrow::Cow<'static, [u8]>, ModelFileError>,
    ) -> Result<SphinxFiles, ModelFileError> {
        let name = |f: &str| format!("{dir}/{f}");
        let params_name = name("feat.params");
        let params = FeatParams::parse(
            &String::from_utf8_lossy(&read("feat.params")?),
            &params_name,
        )?;
        let mdef_name = name("mdef");
        let mdef = Mdef::parse(read("mdef")?, &mdef_name)?;
        let means_name = name("means");
        let (shape, means) = read_gauden(&read("means")?, &means_name)?;
        let var_name = name("variances");
        let (vshape, mut variances) = read_gauden(&read("variances")?, &var_name)?;
        if vshape != shape {
            return Err(ModelFileError::new(
                &var_name,
                format!("shape {vshape:?} differs from the means' {shape:?}"),
            ));
        }
        for v in &mut variances {
            if *v < VARIANCE_FLOOR {
                *v = VARIANCE_FLOOR;
            }
        }
        let want: Vec<usize> = params.streams.iter().map(|r| r.len()).collect();
        if shape.stream_len != want {
            return Err(ModelFileError::new(
                &means_name,
                format!(
                    "streams of {:?} dimensions, but feat.params says {:?}",
                    shape.stream_len, want
                ),
            ));
        }
        if shape.n_codebook != mdef.ci_names.len() {
            return Err(ModelFileError::new(
                &means_name,
                format!(
                    "{} codebooks for {} base phones: only phonetically tied (PTM) models are supported",
                    shape.n_codebook,
                    mdef.ci_names.len()
                ),
            ));
        }
        let mixw_name = name("sendump");
        let mixture_weights = read_sendump(
            read("sendump")?,
            &mixw_name,
            shape.stream_len.len(),
            shape.n_density,
            mdef.n_sen,
        )?;
        let tmat_name = name("transition_matrices");
        let (n_tmat, n_state, transitions) = read_tmat(&read("transition_matrices")?, &tmat_name)?;
        if n_tmat != mdef.n_tmat || n_state != mdef.n_emit_state {
            return Err(ModelFileError::new(
                &tmat_name,
                format!(
                    "{n_tmat} matrices of {n_state} states, but mdef has {} of {}",
                    mdef.n_tmat, mdef.n_emit_state
                ),
            ));
        }
        let fillers = String::from_utf8_lossy(&read("noisedict")?)
            .lines()
            .filter_map(|l| {
                let mut w = l.split_whitespace();
                Some((w.next()?.to_string(), w.next()?.to_string()))
            })
            .collect();
        Ok(SphinxFiles {
            params,
            mdef,
            shape,
            means,
            variances,
            mixture_weights,
            n_state,
            transitions,
            fillers,
        })
    }
}
