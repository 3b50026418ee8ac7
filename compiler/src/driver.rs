//! Reading a mission from disk or memory and running the front end on it.
//!
//! The CLI, the build-script API and the tests all go through these functions, so a mission
//! checks the same way everywhere.

use crate::check::{self, ModuleSearch, Override, formula::Mission};
use crate::diag::{Code, Diagnostic, Diagnostics};
use crate::limits::Limits;
use crate::source::{FileId, SourceMap, Span};
use std::path::{Path, PathBuf};

/// A mission file that could not be read at all (as opposed to one with errors in it).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LoadError {
    /// The file could not be opened or read.
    #[error("cannot read `{}`: {source}", path.display())]
    Io {
        /// The mission file.
        path: PathBuf,
        /// Why reading failed.
        source: std::io::Error,
    },
    /// The path names a directory, not a mission file.
    #[error("cannot read `{}`: it is a directory", path.display())]
    IsDirectory {
        /// The directory.
        path: PathBuf,
    },
}

/// The front end's result for one mission file.
pub struct Frontend {
    /// The mission and every module it imported, for rendering diagnostics.
    pub sources: SourceMap,
    /// The mission file in `sources`.
    pub file: FileId,
    /// Everything the front end reported, errors and warnings.
    pub diagnostics: Diagnostics,
    /// The elaborated mission, when there were no errors.
    pub mission: Option<Mission>,
    /// Every local module file the mission imports (directly or not), as found on the search
    /// path; read even when the check failed, so a build script can rerun when one changes.
    pub imported_files: Vec<PathBuf>,
}

/// The overrides that take effect: for a parameter set more than once, the last value wins
/// (`--set D=3 --set D=5` is D = 5, as `Config::set_param` twice is), in first-mention order.
pub(crate) fn last_wins(overrides: &[Override]) -> Vec<Override> {
    let mut out: Vec<Override> = Vec::with_capacity(overrides.len());
    for o in overrides {
        match out.iter_mut().find(|p| p.name == o.name) {
            Some(p) => p.value.clone_from(&o.value),
            None => out.push(o.clone()),
        }
    }
    out
}

/// Parses and checks a mission given as bytes; `name` is how diagnostics refer to it.
/// Repeated overrides of one parameter are last-wins. The default [`Limits`]
/// apply, and local modules (`use arena`) cannot be found: the text has no folder (see
/// [`check_bytes_in`] for both).
///
/// Never panics: invalid UTF-8 is a located diagnostic, like any other error.
pub fn check_bytes(name: &str, bytes: &[u8], overrides: &[Override]) -> Frontend {
    check_bytes_in(name, bytes, overrides, &ModuleSearch::default(), &Limits::default())
}

/// [`check_bytes`] under the given limits (formula nodes, plan segments and samples).
pub fn check_bytes_limited(name: &str, bytes: &[u8], overrides: &[Override], limits: &Limits) -> Frontend {
    check_bytes_in(name, bytes, overrides, &ModuleSearch::default(), limits)
}

/// [`check_bytes`], with local modules looked up as `search` says.
pub fn check_bytes_with(name: &str, bytes: &[u8], overrides: &[Override], search: &ModuleSearch) -> Frontend {
    check_bytes_in(name, bytes, overrides, search, &Limits::default())
}

/// [`check_bytes`] with local modules looked up as `search` says, under the given limits.
pub fn check_bytes_in(
    name: &str,
    bytes: &[u8],
    overrides: &[Override],
    search: &ModuleSearch,
    limits: &Limits,
) -> Frontend {
    let overrides = &last_wins(overrides)[..];
    let mut sources = SourceMap::new();
    match std::str::from_utf8(bytes) {
        Ok(text) => {
            let file = sources.add(name, text);
            let (module, mut diagnostics) = {
                let (m, d) = crate::syntax::parse_module(file, text);
                (m, Diagnostics(d))
            };
            let checked = check::check(&mut sources, file, module, overrides, search, limits);
            diagnostics.extend(checked.diagnostics.0);
            let mission = if diagnostics.has_errors() {
                None
            } else {
                checked.mission
            };
            Frontend {
                sources,
                file,
                diagnostics,
                mission,
                imported_files: checked.imported_files,
            }
        }
        Err(e) => {
            let text = String::from_utf8_lossy(bytes).into_owned();
            // The lossy text keeps the valid prefix byte-for-byte, so the offset is right; the
            // invalid bytes became one U+FFFD, which the label covers whole.
            let at = e.valid_up_to();
            let len = text[at..].chars().next().map_or(0, char::len_utf8);
            let file = sources.add(name, text);
            let d = Diagnostic::error(Code::InvalidUtf8, "the mission file is not valid UTF-8")
                .primary(Span::new(file, at, at + len), "invalid byte sequence here")
                .help("save the file as UTF-8");
            Frontend {
                sources,
                file,
                diagnostics: Diagnostics(vec![d]),
                mission: None,
                imported_files: Vec::new(),
            }
        }
    }
}

impl Frontend {
    /// Runs the passes (NNF, horizon, strictification, smoothing) on the checked mission.
    ///
    /// Warnings and errors are appended to `self.diagnostics`; `None` when there are errors
    /// (including those of the front end).
    pub fn compile(&mut self) -> Option<crate::passes::Compiled> {
        let mission = self.mission.as_ref()?;
        match crate::passes::compile(mission) {
            Ok(mut c) => {
                self.diagnostics.extend(std::mem::take(&mut c.warnings).0);
                Some(c)
            }
            Err(d) => {
                self.diagnostics.extend(d.0);
                None
            }
        }
    }
}

/// Reads and checks a mission file under the default [`Limits`]; local modules are looked up
/// next to it.
pub fn check_path(path: &Path, overrides: &[Override]) -> Result<Frontend, LoadError> {
    check_path_in(path, overrides, &[], &Limits::default())
}

/// Reads and checks a mission file under the given limits.
pub fn check_path_limited(path: &Path, overrides: &[Override], limits: &Limits) -> Result<Frontend, LoadError> {
    check_path_in(path, overrides, &[], limits)
}

/// Reads and checks a mission file; local modules are looked up next to it, then in each
/// `include` folder in order (`-I DIR` on the command line).
pub fn check_path_with(path: &Path, overrides: &[Override], include: &[PathBuf]) -> Result<Frontend, LoadError> {
    check_path_in(path, overrides, include, &Limits::default())
}

/// [`check_path_with`] under the given limits.
pub fn check_path_in(
    path: &Path,
    overrides: &[Override],
    include: &[PathBuf],
    limits: &Limits,
) -> Result<Frontend, LoadError> {
    if path.is_dir() {
        return Err(LoadError::IsDirectory {
            path: path.to_path_buf(),
        });
    }
    let bytes = std::fs::read(path).map_err(|source| LoadError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let name = path.display().to_string();
    let search = ModuleSearch::for_mission(path, &name, include);
    Ok(check_bytes_in(&name, &bytes, overrides, &search, limits))
}
