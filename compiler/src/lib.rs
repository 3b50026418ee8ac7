// Public items say what they are, and every type a public signature mentions can be named.
#![deny(missing_docs, unnameable_types)]
//! `stlc`: the compiler for Fly-by-Logic missions.
//!
//! Data flows one way: [`syntax`] (lexer, grammar, AST) → [`check`] (names, types, units,
//! elaboration into an explicit formula over named drones) → [`ir`] and [`passes`] (negation
//! normal form, horizon, strictification, smoothing bounds) → [`eval`] (the reference
//! evaluator) and [`codegen`] (Rust source). Every stage reports through [`diag`].

pub mod build;
pub mod check;
pub mod codegen;
pub mod diag;
pub mod driver;
pub mod eval;
/// `stlc export` and `stlc fly`: plans back to their missions, flown trajectories evaluated.
#[cfg(feature = "cli")]
pub mod flight;
pub mod ir;
pub mod limits;
pub mod margins;
pub mod output;
pub mod passes;
/// `stlc plan`: the reference evaluator driving the runtime planner.
#[cfg(feature = "cli")]
pub mod planning;
/// Pictures of a plan (`stlc render`): SVG, PNG and an interactive HTML page.
#[cfg(feature = "cli")]
pub mod render;
pub mod source;
pub mod syntax;
pub mod verify;
