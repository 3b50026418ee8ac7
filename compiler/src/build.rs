//! Compiling missions from a build script (`stlc::build`), like `prost-build` or `lalrpop`.
//!
//! In the `build.rs` of a crate with `stlc` (without default features) as a build-dependency
//! and `stlc-runtime` as a dependency (the README's "Use from build.rs" section is a complete,
//! tested example):
//!
//! ```no_run
//! fn main() -> Result<(), stlc::build::Error> {
//!     // On error, Cargo shows the rendered diagnostics (`Error`'s `Debug` is its `Display`).
//!     stlc::build::compile_missions(&["missions/patrol.fbl"])
//! }
//! ```
//!
//! and in the crate: `stlc_runtime::include_mission!("patrol");`, which defines
//! `mod patrol { pub struct Mission; .. }` implementing `Specification`.
//!
//! - Each mission becomes `OUT_DIR/stlc/<file stem>.rs`, a module named after the file stem,
//!   written only when its content changes (file watchers and incremental builds stay quiet),
//!   and atomically (a temporary file renamed into place).
//! - Two different mission files with the same stem (`a/hop.fbl`, `b/hop.fbl`) would write the
//!   same file: that is [`Error::StemCollision`], naming both, whether they are compiled in one
//!   call or in several calls of the same build script. Compiling the same file again (say with
//!   other parameters) replaces its module.
//! - Parameter overrides are last-wins, as on the command line: `set_param("D", "3")` then
//!   `set_param("D", "5")` compiles with D = 5.
//! - `cargo::rerun-if-changed=` is printed for every mission file and for every local module it
//!   imports, directly or through other modules (`use arena`, found next to the mission or in
//!   a folder given with [`Config::include`]), also when the mission has errors, so that fixing
//!   a module reruns the build script. The standard library (`use std::…`) is embedded in the
//!   compiler, so it changes only with the compiler itself, which Cargo already tracks.
//! - Warnings are printed as `cargo::warning=FILE:LINE:COLUMN: warning[code]: message` lines,
//!   one per diagnostic.
//! - The output is exactly what `stlc FILE --emit rust` prints: both go through
//!   [`codegen::generate`] with [`codegen::CodegenOptions::for_path`].

use crate::check::Override;
use crate::check::formula::Smoothing;
use crate::codegen::{self, CodegenError, CodegenOptions};
use crate::driver::{self, LoadError};
use crate::limits::Limits;
use crate::output::{self, OutputError};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, PoisonError};
use thiserror::Error;

/// Why a mission could not be compiled to Rust.
///
/// `Debug` shows the same text as `Display` (the rendered diagnostics), so a build script's
/// `fn main() -> Result<(), Error>`, `?` or `.unwrap()` prints them readably.
#[derive(Error)]
#[non_exhaustive]
pub enum Error {
    /// The mission has errors; the message is the rendered diagnostics, without colour.
    #[error("{rendered}error: could not compile mission `{}` due to {count} previous error{}", path.display(), if *count == 1 { "" } else { "s" })]
    Mission {
        /// The mission file.
        path: PathBuf,
        /// Its diagnostics, rendered.
        rendered: String,
        /// How many of them are errors.
        count: usize,
    },
    /// The mission file could not be read.
    #[error(transparent)]
    Load(#[from] LoadError),
    /// The output directory could not be created.
    #[error("cannot create `{}`: {source}", path.display())]
    CreateDir {
        /// The directory.
        path: PathBuf,
        /// Why creating it failed.
        source: std::io::Error,
    },
    /// The generated file could not be written.
    #[error(transparent)]
    Write(#[from] OutputError),
    /// The mission checked but its Rust could not be generated.
    #[error("cannot generate Rust for `{}`: {source}", path.display())]
    Codegen {
        /// The mission file.
        path: PathBuf,
        /// The generator's error.
        source: CodegenError,
    },
    /// A `set_param` string that is not `NAME=VALUE`.
    #[error("`{0}` is not a valid parameter override (expected NAME=VALUE)")]
    BadParam(String),
    /// A folder given to `Config::include` that is not a folder.
    #[error("`{}` (given to `Config::include`) is not a folder", .0.display())]
    Include(PathBuf),
    /// Neither `Config::out_dir` nor `OUT_DIR` is set.
    #[error("no output directory: set `Config::out_dir` or run from a build script (OUT_DIR)")]
    NoOutDir,
    /// A mission path without a file name.
    #[error("`{}` has no file stem to name the generated module after", .0.display())]
    NoStem(PathBuf),
    #[error(
        "`{}` and `{}` would both be generated as `{}`: `include_mission!` finds a mission by its file stem, so rename one of the files",
        mission.display(), other.display(), output.display()
    )]
    /// Two missions with one file stem in one build script.
    StemCollision {
        /// The mission being compiled.
        mission: PathBuf,
        /// The mission compiled earlier to the same output.
        other: PathBuf,
        /// The generated file both would write.
        output: PathBuf,
    },
}

impl std::fmt::Debug for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Display::fmt(self, f)
    }
}

/// Which mission file wrote each generated file in this process (a build script is one
/// process): how two missions with one stem are caught across `compile` calls.
static WRITTEN: Mutex<Option<HashMap<PathBuf, PathBuf>>> = Mutex::new(None);

/// Records that `mission` generates `output`, or names the other mission that already does.
fn claim(output: &Path, mission: &Path) -> Result<(), Error> {
    let key = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let mut guard = WRITTEN.lock().unwrap_or_else(PoisonError::into_inner);
    let owners = guard.get_or_insert_with(HashMap::new);
    let out_key = output
        .parent()
        .map(key)
        .unwrap_or_default()
        .join(output.file_name().unwrap_or_default());
    match owners.get(&out_key) {
        Some(other) if *other != key(mission) => Err(Error::StemCollision {
            mission: mission.to_path_buf(),
            other: other.clone(),
            output: output.to_path_buf(),
        }),
        _ => {
            owners.insert(out_key, key(mission));
            Ok(())
        }
    }
}

/// One generated file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Generated {
    /// The mission file.
    pub(crate) mission: PathBuf,
    /// The generated module's name (the mission file's stem, sanitised).
    pub module: String,
    /// `OUT_DIR/stlc/<stem>.rs`.
    pub path: PathBuf,
    /// Whether the file was (re)written; `false` when it already had this content.
    pub written: bool,
}

/// Build-script configuration (`&mut self` setters, then [`Config::compile`]).
#[derive(Clone, Debug)]
pub struct Config {
    params: Vec<Override>,
    include: Vec<PathBuf>,
    smoothing: Option<Smoothing>,
    limits: Limits,
    out_dir: Option<PathBuf>,
    runtime_path: String,
    rerun: bool,
    format: bool,
}

impl Default for Config {
    fn default() -> Self {
        Config::new()
    }
}

impl Config {
    /// The defaults: no overrides, default limits, output under `OUT_DIR`, runtime path
    /// `::stlc_runtime`, formatted output, Cargo directives printed.
    pub fn new() -> Config {
        Config {
            params: Vec::new(),
            include: Vec::new(),
            smoothing: None,
            limits: Limits::default(),
            out_dir: None,
            runtime_path: CodegenOptions::default().runtime_path,
            rerun: true,
            format: true,
        }
    }
    /// Overrides a mission parameter, as `--set NAME=VALUE` does (`"D", "16"`, `"delta", "0.2 m"`).
    /// Setting the same parameter again replaces the earlier value (last wins, as on the
    /// command line).
    pub fn set_param(&mut self, name: impl Into<String>, value: impl Into<String>) -> &mut Self {
        let o = Override {
            name: name.into(),
            value: value.into(),
        };
        self.params.retain(|p| p.name != o.name);
        self.params.push(o);
        self
    }
    /// Adds a folder of local modules (`use arena`), searched after the mission file's own
    /// folder and the folders added before it, as `stlc -I DIR` does. Relative folders are
    /// relative to the build script's working directory (the crate's root).
    pub fn include(&mut self, dir: impl Into<PathBuf>) -> &mut Self {
        self.include.push(dir.into());
        self
    }
    /// Overrides the mission's `smoothing` setting (kind and final sharpness k).
    pub fn smoothing(&mut self, smoothing: Smoothing) -> &mut Self {
        self.smoothing = Some(smoothing);
        self
    }
    /// The resource limits (formula nodes, plan segments and samples), as `--limit` sets them
    /// on the command line; [`Limits::default`] unless set.
    pub fn limits(&mut self, limits: Limits) -> &mut Self {
        self.limits = limits;
        self
    }
    /// Where `stlc/<stem>.rs` goes; defaults to `OUT_DIR`.
    pub fn out_dir(&mut self, path: impl Into<PathBuf>) -> &mut Self {
        self.out_dir = Some(path.into());
        self
    }
    /// The runtime crate's path in the generated code, e.g. `::my_crate::stlc_runtime`.
    pub fn runtime_path(&mut self, path: impl Into<String>) -> &mut Self {
        self.runtime_path = path.into();
        self
    }
    /// Print `cargo::rerun-if-changed` and `cargo::warning` lines (default true). Once a build
    /// script prints any `rerun-if-changed`, Cargo reruns it only when a listed file changes.
    pub fn emit_rerun_directives(&mut self, on: bool) -> &mut Self {
        self.rerun = on;
        self
    }
    /// Pretty-print the output with prettyplease (default true).
    pub fn format(&mut self, on: bool) -> &mut Self {
        self.format = on;
        self
    }

    /// Generates the Rust source of one mission, without writing it.
    pub(crate) fn generate(&self, mission: &Path) -> Result<(String, String), Error> {
        if self.rerun {
            println!("cargo::rerun-if-changed={}", mission.display());
        }
        let mut opts = CodegenOptions::for_path(mission).ok_or_else(|| Error::NoStem(mission.to_path_buf()))?;
        opts.runtime_path = self.runtime_path.clone();
        opts.format = self.format;
        let module = opts.module_name.clone().unwrap_or_default();
        let code = generate_path_with(
            mission,
            &self.params,
            &self.include,
            self.smoothing,
            &self.limits,
            &opts,
            self.rerun,
        )?;
        Ok((module, code))
    }

    /// Compiles every mission into `out_dir/stlc/<stem>.rs`.
    pub fn compile(&self, missions: &[impl AsRef<Path>]) -> Result<Vec<Generated>, Error> {
        let out = match &self.out_dir {
            Some(d) => d.clone(),
            None => std::env::var_os("OUT_DIR").map(PathBuf::from).ok_or(Error::NoOutDir)?,
        };
        let dir = out.join("stlc");
        std::fs::create_dir_all(&dir).map_err(|source| Error::CreateDir {
            path: dir.clone(),
            source,
        })?;
        let mut done = Vec::new();
        for m in missions {
            let m = m.as_ref();
            let stem = m.file_stem().ok_or_else(|| Error::NoStem(m.to_path_buf()))?;
            let path = dir.join(stem).with_extension("rs");
            // Before the work, so that a collision is reported whichever mission has errors.
            claim(&path, m)?;
            let (module, code) = self.generate(m)?;
            let written = write_if_changed(&path, &code)?;
            done.push(Generated {
                mission: m.to_path_buf(),
                module,
                path,
                written,
            });
        }
        Ok(done)
    }
}

/// The common case: default configuration, output in `OUT_DIR`.
pub fn compile_missions(missions: &[impl AsRef<Path>]) -> Result<(), Error> {
    Config::new().compile(missions).map(|_| ())
}

/// Front end, passes and code generation for one mission file: the path shared by the CLI's
/// `--emit rust` (through [`codegen::generate`] on the same options) and the build API. Local
/// modules are also looked up in `include`. With `cargo_directives`, prints the rerun
/// directive of every local module the mission imports and its warnings.
pub(crate) fn generate_path_with(
    mission: &Path,
    params: &[Override],
    include: &[PathBuf],
    smoothing: Option<Smoothing>,
    limits: &Limits,
    opts: &CodegenOptions,
    cargo_directives: bool,
) -> Result<String, Error> {
    for p in params {
        if p.name.trim().is_empty() {
            return Err(Error::BadParam(format!("{}={}", p.name, p.value)));
        }
    }
    for dir in include {
        if !dir.is_dir() {
            return Err(Error::Include(dir.clone()));
        }
    }
    let mut front = driver::check_path_in(mission, params, include, limits)?;
    if cargo_directives {
        for f in &front.imported_files {
            println!("cargo::rerun-if-changed={}", f.display());
        }
    }
    if let (Some(s), Some(m)) = (smoothing, front.mission.as_mut()) {
        m.plan.smoothing = s;
    }
    let compiled = front.compile();
    if cargo_directives {
        for d in front.diagnostics.iter().filter(|d| !d.is_error()) {
            println!("cargo::warning={}", cargo_warning(&front, d, mission));
        }
    }
    let Some(compiled) = compiled.filter(|_| !front.diagnostics.has_errors()) else {
        return Err(Error::Mission {
            path: mission.to_path_buf(),
            rendered: front.diagnostics.render(&front.sources, false),
            count: front.diagnostics.error_count(),
        });
    };
    codegen::generate(&compiled, opts).map_err(|source| Error::Codegen {
        path: mission.to_path_buf(),
        source,
    })
}

/// One warning as a single `cargo::warning=` line: `FILE:LINE:COLUMN: warning[code]: message`
/// (Cargo shows only one line per directive, so labels and notes are left out).
fn cargo_warning(front: &driver::Frontend, d: &crate::diag::Diagnostic, mission: &Path) -> String {
    let head = format!("warning[{}]: {}", d.code, d.message.replace('\n', " "));
    match d.primary_span() {
        Some(span) => {
            let (line, column) = front.sources.line_col(span.file, span.start as usize);
            format!("{}:{line}:{column}: {head}", front.sources.name(span.file))
        }
        None => format!("{}: {head}", mission.display()),
    }
}

/// Writes `text` unless the file already holds exactly it; returns whether it wrote.
fn write_if_changed(path: &Path, text: &str) -> Result<bool, Error> {
    if std::fs::read(path).is_ok_and(|old| old == text.as_bytes()) {
        return Ok(false);
    }
    output::write_atomic(path, text.as_bytes())?;
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cargo_warnings_carry_file_line_and_column() {
        let text = "world box(x: [-2, 2], y: [-2, 2], z: [0, 2])\nregion goal = box(x: [1, 2], y: [1, 2], z: [0, 1])\nlet T = 5 s\nfleet d[1] { vmax = 1 m/s  amax = 2 m/s^2 }\nspec = forall a in d: eventually[0, 5] (a in goal)\n";
        let front = driver::check_bytes("missions/w.fbl", text.as_bytes(), &[]);
        let lines: Vec<String> = front
            .diagnostics
            .iter()
            .filter(|d| !d.is_error())
            .map(|d| cargo_warning(&front, d, Path::new("missions/w.fbl")))
            .collect();
        assert_eq!(
            lines,
            ["missions/w.fbl:3:5: warning[unused-declaration]: constant `T` is never used"]
        );
    }
}
