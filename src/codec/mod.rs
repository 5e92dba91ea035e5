//! The low-bandwidth codec (paper §2 and §4): bit I/O, the paper's two-class quantiser, better
//! rate–distortion modes with prediction and adaptive range coding, and the phone-stream mode
//! that sends phones and durations for the trajectory generator to turn back into c(t).
//!
//! Every stream carries a header (magic, version, the model's fingerprint, t, fps, mode and
//! its settings, frame count) and a CRC-32; decoding checks all of it and returns a
//! [`CodecError`] naming what is wrong and where, never a panic or a silently wrong face.
//! Appearance and pose are coded in separate payloads so their rates are reported apart.

pub mod bits;
pub mod paper;
pub mod phones;
pub mod pose;
pub mod range;
pub mod rd;
pub mod regen;
pub mod stream;
pub mod synthetic;

use crate::model::params::{FrameParams, Params};
use crate::phonetics::Alignment;
use nalgebra::DVector;
use serde::Serialize;
use std::fmt;
use std::str::FromStr;
use stream::{ByteSink, ByteSource, Header};

/// How the appearance parameters are coded.
#[derive(Clone, Debug, PartialEq)]
pub enum Mode {
    /// 32-bit floats: the paper's uncompressed reference (11.2 kbit/s at t = 14, 25 Hz).
    Float32,
    /// The paper's first mode: one-digit accuracy, 4 or 10 bits a parameter plus a class bit.
    Paper1,
    /// The paper's second mode: a small fixed set of integers, 2 or 4 bits plus a class bit.
    Paper2,
    /// Reverse water-filling step, AR(2) prediction, adaptive range coding, at a target rate
    /// for the appearance parameters in kbit/s.
    Rd {
        /// Target rate of the appearance parameters in kbit/s.
        kbps: f64,
    },
    /// Phones and durations only (optionally with a coarse residual); see [`encode_phones`].
    Phones {
        /// Whether a coarse residual track is sent too.
        residual: bool,
    },
}

impl Mode {
    /// The mode's name as written in stats and on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            Mode::Float32 => "float32",
            Mode::Paper1 => "paper1",
            Mode::Paper2 => "paper2",
            Mode::Rd { .. } => "rd",
            Mode::Phones { residual: false } => "phones",
            Mode::Phones { residual: true } => "phones+residual",
        }
    }

    fn code(&self) -> u8 {
        match self {
            Mode::Float32 => 0,
            Mode::Paper1 => 1,
            Mode::Paper2 => 2,
            Mode::Rd { .. } => 3,
            Mode::Phones { .. } => 4,
        }
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Mode::Rd { kbps } => write!(f, "rd:{kbps}"),
            m => f.write_str(m.name()),
        }
    }
}

/// Default target of `rd` when no rate is given: below the paper's 1.7 kbit/s mode two.
pub const DEFAULT_RD_KBPS: f64 = 1.2;

impl FromStr for Mode {
    type Err = String;
    /// `float32 | paper1 | paper2 | rd | rd:KBPS | phones | phones+residual`.
    fn from_str(s: &str) -> Result<Mode, String> {
        let s = s.trim().to_ascii_lowercase();
        if let Some(r) = s.strip_prefix("rd:") {
            let kbps: f64 = r
                .parse()
                .map_err(|_| format!("rate {r:?} in {s:?} is not a number (kbit/s)"))?;
            if !(kbps.is_finite() && kbps > 0.0) {
                return Err(format!("rate {kbps} kbit/s must be positive"));
            }
            return Ok(Mode::Rd { kbps });
        }
        match s.as_str() {
            "float32" => Ok(Mode::Float32),
            "paper1" => Ok(Mode::Paper1),
            "paper2" => Ok(Mode::Paper2),
            "rd" => Ok(Mode::Rd {
                kbps: DEFAULT_RD_KBPS,
            }),
            "phones" => Ok(Mode::Phones { residual: false }),
            "phones+residual" => Ok(Mode::Phones { residual: true }),
            _ => Err(format!(
                "unknown codec mode {s:?} (expected float32, paper1, paper2, rd, rd:KBPS, phones or phones+residual)"
            )),
        }
    }
}

/// What the codec needs from the model: per-mode standard deviations of c, the model's
/// fingerprint (so a stream is never decoded with another model) and the frame rate.
#[derive(Clone, Copy, Debug)]
pub struct CodecContext<'a> {
    /// Standard deviation of each c over the model's training set.
    pub mode_sd: &'a [f64],
    /// The model's fingerprint ([`AppearanceModel::fingerprint`](crate::model::AppearanceModel::fingerprint)).
    pub fingerprint: u64,
    /// Frames per second.
    pub fps: f64,
}

/// Sizes of a stream, split into what the paper counts (appearance) and the rest.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StreamStats {
    /// Frames in the stream.
    pub frames: usize,
    /// Frames per second.
    pub fps: f64,
    /// Whole stream, header and CRC included.
    pub bits: u64,
    /// Bits of the appearance payload (what the paper counts).
    pub appearance_bits: u64,
    /// Bits of the pose payload.
    pub pose_bits: u64,
    /// Header, settings, payload lengths and CRC.
    pub header_bits: u64,
    /// The mode's name ([`Mode::name`]).
    pub mode: String,
}

impl StreamStats {
    fn duration_s(&self) -> f64 {
        self.frames as f64 / self.fps
    }

    /// Appearance bits per second, the figure the paper reports (0 for an empty stream).
    pub fn bitrate_bps(&self) -> f64 {
        if self.frames == 0 {
            0.0
        } else {
            self.appearance_bits as f64 / self.duration_s()
        }
    }

    /// Pose bits per second.
    pub fn pose_bitrate_bps(&self) -> f64 {
        if self.frames == 0 {
            0.0
        } else {
            self.pose_bits as f64 / self.duration_s()
        }
    }

    /// Every bit of the stream (header and CRC included) per second: what a channel carries.
    pub fn total_bitrate_bps(&self) -> f64 {
        if self.frames == 0 {
            0.0
        } else {
            self.bits as f64 / self.duration_s()
        }
    }

    /// All bits of the stream per frame.
    pub fn bits_per_frame(&self) -> f64 {
        if self.frames == 0 {
            0.0
        } else {
            self.bits as f64 / self.frames as f64
        }
    }

    /// The figures `encode` and `decode` print (`--json`): `bitrate_bps`, `pose_bitrate_bps`,
    /// `total_bitrate_bps`, `bits_per_frame`, `bytes_per_frame`, `frames`, `fps`, `mode`, and the bit counts.
    pub fn report(&self) -> serde_json::Value {
        serde_json::json!({
            "bitrate_bps": self.bitrate_bps(),
            "pose_bitrate_bps": self.pose_bitrate_bps(),
            "total_bitrate_bps": self.total_bitrate_bps(),
            "bits_per_frame": self.bits_per_frame(),
            "bytes_per_frame": self.bits_per_frame() / 8.0,
            "frames": self.frames,
            "fps": self.fps,
            "mode": self.mode,
            "bits": self.bits,
            "appearance_bits": self.appearance_bits,
            "pose_bits": self.pose_bits,
            "header_bits": self.header_bits,
        })
    }

    /// Compression factor of the appearance parameters against 32-bit floats.
    pub fn compression_vs_float32(&self, t: usize) -> f64 {
        (self.frames * t * 32) as f64 / self.appearance_bits.max(1) as f64
    }
}

/// An encoded stream and its sizes.
#[derive(Clone, Debug)]
pub struct Encoded {
    /// The stream's bytes.
    pub bytes: Vec<u8>,
    /// The stream's sizes.
    pub stats: StreamStats,
}

/// A decoded stream.
#[derive(Clone, Debug)]
pub struct Decoded {
    /// The decoded track.
    pub params: Params,
    /// The stream's sizes.
    pub stats: StreamStats,
    /// The phones on the frame grid, for phone streams.
    pub alignment: Option<Alignment>,
}

/// Bytes in hex, with their text where they are printable ASCII (`52 49 46 46 ("RIFF")`).
fn bytes_shown(b: &[u8]) -> String {
    if b.is_empty() {
        return "nothing (an empty file)".into();
    }
    let hex: Vec<String> = b.iter().map(|x| format!("{x:02x}")).collect();
    if b.iter().all(|x| x.is_ascii_graphic() || *x == b' ') {
        format!("{} ({:?})", hex.join(" "), String::from_utf8_lossy(b))
    } else {
        hex.join(" ")
    }
}

/// Everything that can go wrong encoding or decoding; decoding errors name the byte (or bit)
/// offset and what was expected there.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CodecError {
    #[error(
        "not a mouthpiece face stream: starts with {}, expected 4d 50 46 53 (\"MPFS\")",
        bytes_shown(.found)
    )]
    /// The bytes do not start with the stream's magic number `MPFS`.
    BadMagic {
        /// The value found.
        found: Vec<u8>,
    },
    /// The stream has another format version than this build reads.
    #[error(
        "stream format version {found}, but this build reads versions {} to {expected}",
        stream::OLDEST_VERSION
    )]
    Version {
        /// The value found.
        found: u16,
        /// The newest version this build reads.
        expected: u16,
    },
    #[error(
        "stream truncated: {what} at byte {byte_offset} needs {needed} bytes, {available} left"
    )]
    /// The stream ends inside a field.
    Truncated {
        /// What was being read, or what is wrong.
        what: &'static str,
        /// Byte offset in the stream.
        byte_offset: usize,
        /// Bytes the field needs.
        needed: usize,
        /// Bytes left in the stream.
        available: usize,
    },
    /// The stream's CRC-32 does not match its bytes (damaged or cut).
    #[error("stream damaged or truncated: CRC-32 at byte {byte_offset} is {stored:08x} but the data gives {computed:08x}")]
    Checksum {
        /// Byte offset in the stream.
        byte_offset: usize,
        /// The CRC-32 stored in the stream.
        stored: u32,
        /// The CRC-32 of the data.
        computed: u32,
    },
    /// The stream is shorter than its header declares (and so its CRC-32 does not match).
    #[error("stream truncated: {length} bytes, where its header declares {declared} (the last {} are missing, or the header is damaged)", declared - length)]
    Cut {
        /// The stream's length.
        length: usize,
        /// The length its header and payload lengths declare.
        declared: usize,
    },
    /// The stream was made with another model (fingerprints differ).
    #[error("stream was made with model {stream:016x}, not with this model ({model:016x})")]
    WrongModel {
        /// What the stream says.
        stream: u64,
        /// What the model has.
        model: u64,
    },
    /// The stream has another number of appearance parameters than the model.
    #[error("stream has t = {stream} appearance parameters but the model has {model}")]
    ModeCount {
        /// What the stream says.
        stream: usize,
        /// What the model has.
        model: usize,
    },
    /// A header or settings field holds an impossible value.
    #[error("malformed stream at byte {byte_offset}: {what}")]
    Malformed {
        /// What was being read, or what is wrong.
        what: String,
        /// Byte offset in the stream.
        byte_offset: usize,
    },
    /// A payload does not decode (a bad code or too few bits) at some frame.
    #[error("malformed {payload} payload (starting at stream byte {byte_offset}) at frame {frame}: {what}")]
    Payload {
        /// Which payload (appearance or pose).
        payload: &'static str,
        /// Byte offset in the stream.
        byte_offset: usize,
        /// The frame, counted from 0.
        frame: usize,
        /// What was being read, or what is wrong.
        what: String,
    },
    /// What was given to encode is not codable (the text says why).
    #[error("cannot encode: {0}")]
    Input(String),
    /// The alignment given to the phone mode is malformed.
    #[error("cannot encode: alignment")]
    Alignment(#[source] crate::phonetics::AlignmentError),
    /// A phone stream was decoded without a trajectory generator.
    #[error("a phone stream needs a trajectory generator to decode (use decode_with)")]
    NeedsRegenerator,
    /// A phone stream was decoded for a model file without phone models.
    #[error("trajectory generator: {}", regen::NO_PHONE_MODELS)]
    NoPhoneModels,
    /// The trajectory generator failed; its error is the source.
    #[error("trajectory generator")]
    Regenerator(#[source] RegeneratorError),
    /// The trajectory generator returned another number of frames than asked for.
    #[error("trajectory generator: returned {found} frames, expected {expected}")]
    RegeneratorFrames {
        /// The value found.
        found: usize,
        /// The value expected.
        expected: usize,
    },
    /// The trajectory generator returned a frame of another length than the model's t.
    #[error("trajectory generator: frame {frame} has {found} parameters, expected {expected}")]
    RegeneratorModes {
        /// The frame, counted from 0.
        frame: usize,
        /// The value found.
        found: usize,
        /// The value expected.
        expected: usize,
    },
}

/// What a [`Regenerator`] fails with, kept whole as the source of
/// [`CodecError::Regenerator`].
pub type RegeneratorError = Box<dyn std::error::Error + Send + Sync>;

/// Turns a decoded alignment back into appearance parameters: the animate stage's trajectory
/// generator (`PhoneModels::regenerator`), seen through this small trait so the codec does
/// not depend on it.
pub trait Regenerator {
    /// One c vector (length t) for each of `n_frames` frames.
    fn generate(
        &self,
        alignment: &Alignment,
        n_frames: usize,
    ) -> Result<Vec<DVector<f64>>, RegeneratorError>;
}

/// A function from an alignment and a frame count to c(t) is a regenerator.
impl<F, E> Regenerator for F
where
    F: Fn(&Alignment, usize) -> Result<Vec<DVector<f64>>, E>,
    E: Into<RegeneratorError>,
{
    fn generate(
        &self,
        alignment: &Alignment,
        n_frames: usize,
    ) -> Result<Vec<DVector<f64>>, RegeneratorError> {
        self(alignment, n_frames).map_err(Into::into)
    }
}

/// A track as a dense row-major `n × t` array.
pub struct Track {
    /// Frames.
    pub n: usize,
    /// Parameters a frame.
    pub t: usize,
    /// The parameters, row-major: frame `k`'s are `c[k·t..(k+1)·t]`.
    pub c: Vec<f64>,
}

fn check_context(ctx: &CodecContext) -> Result<(), CodecError> {
    if ctx.mode_sd.is_empty() || ctx.mode_sd.len() > stream::MAX_MODES as usize {
        return Err(CodecError::Input(format!(
            "the model has {} modes (expected 1..={})",
            ctx.mode_sd.len(),
            stream::MAX_MODES
        )));
    }
    if let Some((k, s)) = ctx
        .mode_sd
        .iter()
        .enumerate()
        .find(|(_, s)| !(s.is_finite() && **s > 0.0))
    {
        return Err(CodecError::Input(format!(
            "mode {} standard deviation is {s} (expected positive and finite)",
            k + 1
        )));
    }
    if !(ctx.fps.is_finite() && ctx.fps > 0.0 && ctx.fps <= 1000.0) {
        return Err(CodecError::Input(format!(
            "frame rate {} (expected 0 < fps <= 1000)",
            ctx.fps
        )));
    }
    Ok(())
}

/// The dense form of a track, checked against the context (t, finite values, frame count).
pub(crate) fn track_of(params: &Params, ctx: &CodecContext) -> Result<Track, CodecError> {
    check_context(ctx)?;
    let t = ctx.mode_sd.len();
    let n = params.frames.len();
    if n > stream::MAX_FRAMES as usize {
        return Err(CodecError::Input(format!(
            "{n} frames (a stream holds at most {})",
            stream::MAX_FRAMES
        )));
    }
    let mut c = Vec::with_capacity(n * t);
    for (k, f) in params.frames.iter().enumerate() {
        if f.c.len() != t {
            return Err(CodecError::Input(format!(
                "frame {k} has {} appearance parameters, the model has {t}",
                f.c.len()
            )));
        }
        if let Some(j) = f.c.iter().position(|v| !v.is_finite()) {
            return Err(CodecError::Input(format!(
                "frame {k} parameter c{} is not finite",
                j + 1
            )));
        }
        c.extend(f.c.iter());
    }
    Ok(Track { n, t, c })
}

fn header_for(params_name: &str, ctx: &CodecContext, n: usize, mode: &Mode) -> Header {
    Header {
        fingerprint: ctx.fingerprint,
        t: ctx.mode_sd.len() as u16,
        fps: ctx.fps,
        frames: n as u32,
        mode: mode.code(),
        sentence: params_name.to_string(),
    }
}

fn stats_of(
    bytes_len: usize,
    appearance: usize,
    pose: usize,
    frames: usize,
    fps: f64,
    mode: &str,
) -> StreamStats {
    let bits = bytes_len as u64 * 8;
    let appearance_bits = appearance as u64 * 8;
    let pose_bits = pose as u64 * 8;
    StreamStats {
        frames,
        fps,
        bits,
        appearance_bits,
        pose_bits,
        header_bits: bits - appearance_bits - pose_bits,
        mode: mode.to_string(),
    }
}

fn params_of(name: &str, c: &[f64], t: usize, poses: &[crate::geometry::Pose]) -> Params {
    Params {
        sentence: name.to_string(),
        frames: poses
            .iter()
            .enumerate()
            .map(|(k, p)| FrameParams {
                pose: *p,
                c: DVector::from_column_slice(&c[k * t..(k + 1) * t]),
            })
            .collect(),
    }
}

/// Encodes and returns the stream with what the decoder will output.
fn encode_full(
    params: &Params,
    ctx: &CodecContext,
    mode: &Mode,
) -> Result<(Encoded, Params), CodecError> {
    let track = track_of(params, ctx)?;
    let poses: Vec<_> = params.frames.iter().map(|f| f.pose).collect();
    let mut sink = ByteSink::default();
    header_for(&params.sentence, ctx, track.n, mode).write(&mut sink);
    let (appearance, recon) = match mode {
        Mode::Float32 => paper::encode_float32(&track),
        Mode::Paper1 | Mode::Paper2 => {
            let which = if *mode == Mode::Paper1 {
                paper::Variant::One
            } else {
                paper::Variant::Two
            };
            sink.f32(paper::UNITS_PER_SD as f32);
            paper::encode(&track, ctx.mode_sd, which, paper::UNITS_PER_SD)
        }
        Mode::Rd { kbps } => {
            if !(kbps.is_finite() && *kbps > 0.0) {
                return Err(CodecError::Input(format!(
                    "target rate {kbps} kbit/s must be positive"
                )));
            }
            let (settings, bytes, rec) = rd::encode_at_rate(&track, ctx.mode_sd, ctx.fps, *kbps);
            settings.write(&mut sink);
            (bytes, rec)
        }
        Mode::Phones { .. } => {
            return Err(CodecError::Input(
                "the phone mode codes an alignment: use encode_phones".into(),
            ))
        }
    };
    let pose_coding = if *mode == Mode::Float32 {
        pose::PoseCoding::Raw
    } else {
        pose::PoseCoding::dpcm_for(&poses)?
    };
    pose_coding.write(&mut sink);
    let (pose_bytes, pose_recon) = pose::encode(&poses, &pose_coding)?;
    let bytes = stream::finish(sink, &appearance, &pose_bytes);
    let stats = stats_of(
        bytes.len(),
        appearance.len(),
        pose_bytes.len(),
        track.n,
        ctx.fps,
        mode.name(),
    );
    let recon = params_of(&params.sentence, &recon, track.t, &pose_recon);
    Ok((Encoded { bytes, stats }, recon))
}

/// Encodes a parameter track in `mode` (not `Phones`: see [`encode_phones`]).
pub fn encode(params: &Params, ctx: &CodecContext, mode: &Mode) -> Result<Encoded, CodecError> {
    encode_full(params, ctx, mode).map(|(e, _)| e)
}

/// What [`decode`] will return for `encode(params, ctx, mode)`, computed by the encoder's own
/// quantisation loop; equal to the decoder's output bit for bit.
pub fn reconstruct(params: &Params, ctx: &CodecContext, mode: &Mode) -> Result<Params, CodecError> {
    encode_full(params, ctx, mode).map(|(_, r)| r)
}

/// Encodes an alignment as a phone stream: phones (adaptively entropy coded) and their
/// durations in frames; with `residual`, also a coarse code of that track (the difference
/// between the true c(t) and the generator's output on [`phones::on_frames`]) and its pose.
pub fn encode_phones(
    alignment: &Alignment,
    residual: Option<&Params>,
    ctx: &CodecContext,
) -> Result<Encoded, CodecError> {
    check_context(ctx)?;
    phones::encode(alignment, residual, ctx)
}

/// Decodes a stream of any mode but `Phones`.
pub fn decode(bytes: &[u8], ctx: &CodecContext) -> Result<Decoded, CodecError> {
    decode_with(bytes, ctx, None)
}

/// A stream's mode settings.
enum Settings {
    Float32,
    Paper(paper::Variant, f64),
    Rd(rd::RdSettings),
    Phones(phones::PhoneSettings),
}

/// Reads the mode's settings and the pose coding that follow the header.
fn read_settings(
    r: &mut ByteSource,
    header: &Header,
    version: u16,
) -> Result<(Settings, pose::PoseCoding), CodecError> {
    let (n, t) = (header.frames as usize, header.t as usize);
    let settings = match header.mode {
        0 => Settings::Float32,
        1 | 2 => {
            let units = r.f32("paper scaling")?;
            if !(units.is_finite() && units > 0.0) {
                return Err(r.bad(4, format!("paper scaling {units} (expected > 0)")));
            }
            let v = if header.mode == 1 {
                paper::Variant::One
            } else {
                paper::Variant::Two
            };
            Settings::Paper(v, units as f64)
        }
        3 => Settings::Rd(rd::RdSettings::read(r, t, version)?),
        4 => Settings::Phones(phones::PhoneSettings::read(r, t, n, version)?),
        m => {
            return Err(r.bad(
                0,
                format!("mode code {m} (expected 0..=4: float32, paper1, paper2, rd, phones)"),
            ))
        }
    };
    let pose_coding = pose::PoseCoding::read(r)?;
    // Only a phone stream without a residual goes without pose (its frame count is the sum
    // of its phones' durations); in every other stream the pose payload holds a frame's
    // worth of bits for each of the header's frames, which bounds what is allocated.
    let pose_optional = matches!(&settings, Settings::Phones(s) if s.residual.is_none());
    if pose_coding == pose::PoseCoding::Absent && !pose_optional {
        return Err(r.bad(
            1,
            format!(
                "pose coding 2 (no pose) in a mode {} stream (only phone streams without a residual have no pose)",
                header.mode
            ),
        ));
    }
    Ok((settings, pose_coding))
}

/// A stream whose CRC-32 failed because it is shorter than its header declares (a copy cut
/// short): that, with both lengths, says more than the checksum. `None` when the header does
/// not parse or declares no more than is there.
fn cut_short(bytes: &[u8]) -> Option<CodecError> {
    let version = u16::from_le_bytes(bytes.get(4..6)?.try_into().ok()?);
    let mut r = ByteSource::new(bytes, 6);
    let header = Header::read(&mut r).ok()?;
    read_settings(&mut r, &header, version).ok()?;
    let a = r.u32("appearance payload length").ok()? as usize;
    let p = r.u32("pose payload length").ok()? as usize;
    let declared = r.pos.checked_add(a)?.checked_add(p)?.checked_add(4)?;
    (declared > bytes.len()).then_some(CodecError::Cut {
        length: bytes.len(),
        declared,
    })
}

/// Decodes any stream; phone streams need `regen` to turn phones back into c(t).
pub fn decode_with(
    bytes: &[u8],
    ctx: &CodecContext,
    regen: Option<&dyn Regenerator>,
) -> Result<Decoded, CodecError> {
    let (body, version) = match stream::check_envelope(bytes) {
        Err(e @ CodecError::Checksum { .. }) => return Err(cut_short(bytes).unwrap_or(e)),
        r => r?,
    };
    let mut r = ByteSource::new(body, 6);
    let header = Header::read(&mut r)?;
    if header.fingerprint != ctx.fingerprint {
        return Err(CodecError::WrongModel {
            stream: header.fingerprint,
            model: ctx.fingerprint,
        });
    }
    if header.t as usize != ctx.mode_sd.len() {
        return Err(CodecError::ModeCount {
            stream: header.t as usize,
            model: ctx.mode_sd.len(),
        });
    }
    let n = header.frames as usize;
    let t = header.t as usize;
    let mode_sd = ctx.mode_sd;
    let (settings, pose_coding) = read_settings(&mut r, &header, version)?;
    let (appearance, pose_payload, start) = stream::payloads(&mut r)?;
    let pose_start = start + appearance.len();
    let poses = pose::decode(pose_payload, &pose_coding, n, pose_start)?;
    let mut alignment = None;
    let (c, mode_name) = match settings {
        Settings::Float32 => (paper::decode_float32(appearance, n, t, start)?, "float32"),
        Settings::Paper(v, units) => (
            paper::decode(appearance, n, t, mode_sd, v, units, start)?,
            if v == paper::Variant::One {
                "paper1"
            } else {
                "paper2"
            },
        ),
        Settings::Rd(s) => (rd::decode(appearance, n, t, &s, start)?, "rd"),
        Settings::Phones(s) => {
            let regen = regen.ok_or(CodecError::NeedsRegenerator)?;
            let (c, al) = phones::decode(appearance, &s, n, t, header.fps, regen, start)?;
            alignment = Some(al);
            (
                c,
                if s.residual.is_some() {
                    "phones+residual"
                } else {
                    "phones"
                },
            )
        }
    };
    let stats = stats_of(
        bytes.len(),
        appearance.len(),
        pose_payload.len(),
        n,
        header.fps,
        mode_name,
    );
    Ok(Decoded {
        params: params_of(&header.sentence, &c, t, &poses),
        stats,
        alignment,
    })
}

/// How far a decoded track is from the original.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParamError {
    /// Mean over frames and modes of |Δc_k| / sd_k.
    pub mean_abs_sd: f64,
    /// Σ Δc² / (frames · Σ sd²): the share of the model's variance lost; tracks image error
    /// because the combined model's modes are orthonormal-ish in image space.
    pub weighted_sq_err: f64,
    /// −10 log10 of `weighted_sq_err`.
    pub snr_db: f64,
}

/// Compares two tracks of equal shape (the shorter one bounds the comparison).
pub fn param_error(reference: &Params, decoded: &Params, mode_sd: &[f64]) -> ParamError {
    let mut abs_sd = 0.0;
    let mut sq = 0.0;
    let mut count = 0usize;
    let mut frames = 0usize;
    for (a, b) in reference.frames.iter().zip(&decoded.frames) {
        frames += 1;
        for ((x, y), sd) in a.c.iter().zip(b.c.iter()).zip(mode_sd) {
            abs_sd += (x - y).abs() / sd;
            sq += (x - y) * (x - y);
            count += 1;
        }
    }
    let total_var: f64 = mode_sd.iter().map(|s| s * s).sum();
    let w = if frames == 0 {
        0.0
    } else {
        sq / (frames as f64 * total_var)
    };
    ParamError {
        mean_abs_sd: abs_sd / count.max(1) as f64,
        weighted_sq_err: w,
        snr_db: -10.0 * w.max(1e-300).log10(),
    }
}
