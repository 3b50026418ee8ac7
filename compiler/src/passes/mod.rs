//! Passes over the IR, in the order [`compile`] runs them: lowering to NNF (with folding),
//! flattening, horizon, strictification (IR → IR, then flattened again), smoothing bounds, the
//! formula's task [`structure`] for the planner; and the evaluation [`schedule`] the evaluator
//! and the code generator share.

pub mod compile;
pub mod flatten;
pub mod horizon;
pub mod nnf;
pub mod schedule;
pub mod smoothing;
pub mod strictify;
pub mod structure;

pub use compile::{Compiled, IrDocument, KindMargin, SmoothingReport, Summary, compile, compile_with};
pub use strictify::Strictness;
