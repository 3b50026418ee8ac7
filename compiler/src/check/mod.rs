//! Name resolution, types and units, and elaboration into an explicit formula.

pub mod formula;
