//! Name resolution, types and units, and elaboration into an explicit formula.
//!
//! [`check`] is the pass's entry point: it takes a parsed module and returns the elaborated
//! [`formula::Mission`] (the IR's input) or the diagnostics that stop it.

mod builtins;
mod context;
mod declarations;
mod elaborate;
mod expr;
pub mod formula;
mod modules;
mod operators;
mod params;
mod plan;
mod print;
mod quantifiers;
pub mod stdlib;
mod templates;
pub mod units;
mod value;

pub use declarations::MAX_DRONES;
pub use elaborate::elaborate as check;
pub use params::Override;
pub use print::{FormulaStats, print_mission};
