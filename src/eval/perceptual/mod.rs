//! The equivalence test of the paper's section 3: a plan (pre-rendered videos), a local web
//! page where a viewer moves a slider until the degraded reference looks as good or bad as
//! the test video, a results file written as matches happen, and the analysis of results.

pub mod analyse;
pub mod plan;
pub mod results;
pub mod server;
