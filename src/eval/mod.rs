//! Evaluation: metrics, degradations, the equivalence test (web page + analysis), reports and
//! plots.

pub mod metrics;
