//! Shared helpers for the end-to-end tests, and the entry points the fuzz targets in `fuzz/`
//! run ([`entry`]).

pub mod entry;
