//! Batch simulation of DCF scenarios without the bus: scenario files, runs,
//! summaries, trajectories, plots, random fields and the paper study.
#![forbid(unsafe_code)]
// `!(x > y)` is deliberate: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod batch;
pub mod depth_plot;
pub mod fields;
pub mod guidance_figures;
pub mod lower_bound;
pub mod output;
pub mod plot;
pub mod raster;
pub mod scenario;
pub mod sim;
pub mod study;
pub mod svg;
