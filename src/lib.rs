//! mouthpiece: a talking face from text or phoneme alignments, and a face codec at a few
//! kbit/s, built on active appearance models (Theobald, Cawley, Kruse & Bangham, "Towards a
//! low bandwidth talking face using appearance models").
//!
//! One module a pipeline stage; stages exchange plain values (`Shape`, `RgbImage`, `Params`,
//! `Alignment`, models) and never reach into each other's internals.

pub mod animate;
pub mod codec;
pub mod container;
pub mod corpus;
pub mod eval;
pub mod fit;
pub mod geometry;
pub mod media;
pub mod model;
pub mod output;
pub mod phonetics;
pub mod render;

pub use geometry::{Pose, Shape};
pub use model::params::{FrameParams, Params};
pub use phonetics::{Alignment, Phone, Segment};
