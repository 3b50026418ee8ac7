//! Name resolution, types and units, and elaboration into an explicit formula.
//!
//! `check` is the pass's entry point: it takes a parsed module and returns the elaborated
//! [`formula::Mission`] (the IR's input) or the diagnostics that stop it.
//!
//! Type checking and elaboration are one walk over the AST: every expression evaluates to a
//! compile-time value (`value::Val`) whose variant is its type. The walk is one `Checker`
//! (`context`: the state every part needs) with one `impl` block per concern, each the one
//! home of its rules:
//!
//! | module | owns |
//! |---|---|
//! | `mission` | the entry point, evaluation order, items a mission has once or must have |
//! | `modules` | modules, `use` imports, declared names and name lookup |
//! | `params` | parameters, their types and `--set` overrides |
//! | `declarations` | `let`, `region`, `fleet`, `group`, `def`: on-demand evaluation, cycles, fleet bounds, unused declarations |
//! | `plan` | the `plan` block: settings, choices, the sampling grid (the runtime's rule) |
//! | `expr` | literals and units, names, signals, indexing, intervals, temporal operators |
//! | `operators` | `&&`/`\|\|`/`->`, arithmetic and comparisons: affine predicates and their units |
//! | `builtins` | calls: `dist`, `sound`, `lse`, named arguments, points; dispatch to the other built-ins |
//! | `shapes` | the region built-ins `box`, `ball`, `polytope`, `cylinder`, `prism`: forms, volume, convexity |
//! | `regions` | region arrays `[..]` and sets `{..}`, `any`, indexing, union/difference, `in` |
//! | `templates` | `def` expansion: arguments, recursion and depth |
//! | `quantifiers` | `forall`/`exists` over fleets, groups and region sets, unrolled |
//! | `feasibility` | after elaboration: predicates that can never or always hold in the world and within the fleet's bounds, starts outside the world or violating the specification at t = 0 |
//!
//! Beside them: `search` (where local modules' files are found), [`formula`] (the output),
//! `grid` (the one diagnostic for the sample grid's rule, shared with the compile pass),
//! `geometry` (exact region tests: room in the world, emptiness of polytopes), `units`
//! (dimensions and unit parsing), `value`
//! (compile-time values), `print` (`--emit ast`) and `stdlib` (the embedded standard
//! library). Every diagnostic code a part reports is a [`crate::diag::Code`].

mod builtins;
mod context;
mod declarations;
mod expr;
mod feasibility;
pub mod formula;
pub(crate) mod geometry;
mod grid;
mod mission;
mod modules;
mod operators;
mod params;
mod plan;
mod print;
mod quantifiers;
mod regions;
pub(crate) mod search;
mod shapes;
pub(crate) mod stdlib;
mod templates;
pub(crate) mod units;
mod value;

pub use feasibility::{InitialConditions, Literal, Violation};
pub(crate) use grid::{GridSpans, grid_diagnostic};
pub(crate) use mission::check;
pub use params::Override;
pub use print::print_mission;
pub use search::ModuleSearch;
