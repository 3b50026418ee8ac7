//! The consumer side of `stlc::build`.

/// Includes the Rust module that `stlc::build` generated for a mission, by file stem:
/// `stlc_runtime::include_mission!("patrol");` defines `mod patrol { pub struct Mission; .. }`
/// (the struct implements [`Specification`](crate::spec::Specification)).
///
/// Expands to `include!(concat!(env!("OUT_DIR"), "/stlc/", $name, ".rs"))`, so it must be used
/// in a crate whose build script ran `stlc::build` for that mission.
#[macro_export]
macro_rules! include_mission {
    ($name:literal) => {
        include!(concat!(env!("OUT_DIR"), "/stlc/", $name, ".rs"));
    };
}
