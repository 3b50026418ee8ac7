//! Name resolution, types and units, and elaboration into an explicit formula.
//!
//! [`check`] is the pass's entry point: it takes a parsed module and returns the elaborated
//! [`formula::Mission`] (the IR's input) or the diagnostics that stop it.

mod elaborate;
pub mod formula;
mod grid;
mod print;
pub mod stdlib;
pub mod units;
mod value;

pub use elaborate::{MAX_DRONES, Override, elaborate as check};
pub use grid::{GridSpans, grid_diagnostic};
pub use print::{FormulaStats, print_mission};
