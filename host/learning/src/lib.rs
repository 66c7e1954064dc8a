//! # knack-learning
//!
//! The skill side of knack: trajectory features ([`features`]), datasets of demonstrations
//! simulated by knack-core ([`dataset`]), rule inference with the trainer's ONNX model run by
//! tract ([`infer`]), the metrics the trainer also computes ([`metrics`], [`eval`]), and skill
//! transfer to a new path ([`transfer`]).

#![forbid(unsafe_code)]

pub mod corners;
pub mod dataset;
pub mod denoise;
pub mod eval;
pub mod features;
pub mod glitches;
pub mod infer;
pub mod labels;
pub mod metrics;
pub mod recording;
pub mod scene;
pub mod transfer;

pub use infer::{Inference, ModelError, RuleModel};
