//! The built-in talker: a synthetic audio-visual corpus with exact landmarks and known truth.
