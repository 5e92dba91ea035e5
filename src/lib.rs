//! mouthpiece: a talking face from text or phoneme alignments, and a face codec at a few
//! kbit/s, built on active appearance models (Theobald, Cawley, Kruse & Bangham, "Towards a
//! low bandwidth talking face using appearance models").
//!
//! One module a pipeline stage; stages exchange plain values (`Shape`, `RgbImage`, `Params`,
//! `Alignment`, models) and never reach into each other's internals.

#![warn(missing_docs)]
// `!(x > 0.0)` is how this code refuses NaN along with the values out of range.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Numeric loops here index several arrays by one index; tuples of slices are named where
// they are used.
#![allow(clippy::needless_range_loop, clippy::type_complexity)]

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
pub mod speech;

pub use geometry::{Pose, Shape};

/// An error and its causes (its [`source`](std::error::Error::source) chain) joined by ": ":
/// every error of this crate says its own part and returns the error it wraps, so this is
/// the whole message, as in `corpus.json: No such file or directory (os error 2)`.
pub fn error_chain(e: &dyn std::error::Error) -> String {
    let mut out = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        // An error that already says its cause (`{source}` in its message) is not repeated.
        let text = c.to_string();
        if !out.ends_with(&text) {
            let text = without_repeated_name(&out, &text).to_string();
            out.push_str(": ");
            out.push_str(&text);
        }
        cause = c.source();
    }
    out
}

/// `text` without a leading `NAME: ` that `before` already ends with (`loading the model
/// m.mpce` then `m.mpce: checksum mismatch` reads `…m.mpce: checksum mismatch`).
fn without_repeated_name<'a>(before: &str, text: &'a str) -> &'a str {
    match text.split_once(": ") {
        Some((name, rest))
            if name.len() >= 3 && (before == name || before.ends_with(&format!(" {name}"))) =>
        {
            rest
        }
        _ => text,
    }
}
pub use model::params::{FrameParams, Params};
pub use phonetics::{Alignment, Phone, Segment};
