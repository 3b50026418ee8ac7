//! The standard library: `.fbl` modules under `stdlib/`, embedded in the compiler so the
//! binary needs no installed files.

const MODULES: &[(&str, &str)] = &[
    ("reach_avoid", include_str!("../../../stdlib/reach_avoid.fbl")),
    ("separation", include_str!("../../../stdlib/separation.fbl")),
    ("patrol", include_str!("../../../stdlib/patrol.fbl")),
    ("stay_in", include_str!("../../../stdlib/stay_in.fbl")),
];

/// The source of `std::<name>`.
pub(crate) fn source(name: &str) -> Option<&'static str> {
    MODULES.iter().find(|(n, _)| *n == name).map(|(_, s)| *s)
}

pub(crate) fn module_names() -> Vec<&'static str> {
    MODULES.iter().map(|(n, _)| *n).collect()
}

/// The module that defines a template of this name, for "add `use std::…`" hints.
pub(crate) fn defines(template: &str) -> Option<&'static str> {
    let needle = format!("def {template}(");
    MODULES.iter().find(|(_, src)| src.contains(&needle)).map(|(n, _)| *n)
}
