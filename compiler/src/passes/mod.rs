//! Passes over the IR, in the order [`compile`] runs them: lowering to NNF (with folding),
//! flattening, horizon, strictification (IR → IR, then flattened again), smoothing bounds, the
//! formula's task `structure` for the planner; and the evaluation `schedule` the evaluator
//! and the code generator share.

pub(crate) mod compile;
pub(crate) mod flatten;
pub(crate) mod horizon;
pub use horizon::Horizon;
pub mod nnf;
pub(crate) mod schedule;
pub mod smoothing;
pub mod strictify;
pub(crate) mod structure;

pub use compile::{Compiled, IrDocument, KindMargin, SmoothingReport, Summary, compile, compile_with};
pub use strictify::Strictness;
