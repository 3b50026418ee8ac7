//! Passes over the IR: lowering to NNF (with flattening and folding), horizon, strictification
//! and smoothing bounds, and the [`compile`] entry point that runs them in order.

pub mod compile;
pub mod horizon;
pub mod nnf;
pub mod smoothing;
pub mod strictify;
pub mod structure;

pub use compile::{Compiled, KindMargin, SmoothingReport, Summary, compile, compile_with};
pub use strictify::Strictness;
