//! Where local modules are found: the search roots and the resolution of a `use` path to a
//! file inside one of them.
//!
//! The roots are the mission file's folder, then each include folder (`-I DIR`,
//! `stlc::build::Config::include`) in order. `use a::b::c` names the file `a/b/c.fbl` (the
//! whole module) or, failing that, the declaration `c` of `a/b.fbl`; the first root in which
//! either exists is the one used. A path is made of identifiers only (the checker rejects
//! `..`, `.` and absolute spellings before asking here), and the file found must lie inside
//! its root once every symbolic link is resolved, so a module can never be read from outside
//! the folders the user named.

use std::path::{Path, PathBuf};

/// One folder modules are looked up in.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct SearchRoot {
    /// The folder, as given.
    pub(crate) dir: PathBuf,
    /// How files under it are named in diagnostics (the folder as the user wrote it, so that
    /// messages and snapshots do not depend on the working directory).
    pub(crate) display: String,
}

/// The search roots of one check, and the mission file itself (so that a module importing
/// the mission is reported as a cycle).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ModuleSearch {
    pub(crate) roots: Vec<SearchRoot>,
    /// The mission file on disk, when it was read from one.
    pub(crate) mission: Option<PathBuf>,
}

impl ModuleSearch {
    /// The roots for a mission read from `path` and named `display` in diagnostics: its
    /// folder first, then `include` in order.
    pub fn for_mission(path: &Path, display: &str, include: &[PathBuf]) -> ModuleSearch {
        let parent = |p: &Path| match p.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let shown = match Path::new(display).parent() {
            Some(d) if !d.as_os_str().is_empty() => d.display().to_string(),
            _ => ".".to_string(),
        };
        let mut roots = vec![SearchRoot {
            dir: parent(path),
            display: shown,
        }];
        roots.extend(include.iter().map(|d| SearchRoot {
            dir: d.clone(),
            display: d.display().to_string(),
        }));
        ModuleSearch {
            roots,
            mission: Some(path.to_path_buf()),
        }
    }
}

/// A module file found for a `use` path.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Found {
    /// The file as reached from its root (`root/a/b.fbl`), for reading and rerun directives.
    pub(crate) path: PathBuf,
    /// The file with every link resolved: the module's identity.
    pub(crate) canonical: PathBuf,
    /// How diagnostics name the file.
    pub(crate) display: String,
    /// The declaration the path names in that module, when it names one (`use a::goal`).
    pub(crate) item: Option<String>,
}

/// Why a `use` path resolves to no module.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum SearchError {
    /// No root holds a matching file; the candidates tried, as displayed.
    NotFound {
        tried: Vec<String>,
        suggestion: Option<String>,
    },
    /// The file exists but, with links resolved, lies outside its root.
    Outside {
        display: String,
        resolved: PathBuf,
        root: String,
    },
}

/// Resolves `segments` (identifiers) against the roots, as the module docs describe.
pub(crate) fn resolve(search: &ModuleSearch, segments: &[&str]) -> Result<Found, SearchError> {
    let mut tried = Vec::new();
    let mut suggestion = None;
    for root in &search.roots {
        let Ok(canonical_root) = std::fs::canonicalize(&root.dir) else {
            continue;
        };
        // The whole module first, then an item of the module one level up.
        let forms: Vec<(&[&str], Option<&str>)> = match segments.split_last() {
            Some((last, init)) if !init.is_empty() => vec![(segments, None), (init, Some(last))],
            _ => vec![(segments, None)],
        };
        for (file_segments, item) in forms {
            let rel: PathBuf = file_segments.iter().collect::<PathBuf>().with_extension("fbl");
            let path = root.dir.join(&rel);
            let display = if root.display == "." {
                rel.display().to_string()
            } else {
                format!("{}/{}", root.display.trim_end_matches('/'), rel.display())
            };
            tried.push(display.clone());
            if !path.is_file() {
                if suggestion.is_none() {
                    suggestion = closest_module(&path, file_segments.last().copied().unwrap_or_default());
                }
                continue;
            }
            let canonical = std::fs::canonicalize(&path).unwrap_or_else(|_| path.clone());
            if !canonical.starts_with(&canonical_root) {
                return Err(SearchError::Outside {
                    display,
                    resolved: canonical,
                    root: root.display.clone(),
                });
            }
            return Ok(Found {
                path,
                canonical,
                display,
                item: item.map(str::to_string),
            });
        }
    }
    Err(SearchError::NotFound { tried, suggestion })
}

/// The stem of a `.fbl` file next to `path` whose name is close to `name`.
fn closest_module(path: &Path, name: &str) -> Option<String> {
    let dir = path.parent()?;
    let stems: Vec<String> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let p = e.path();
            (p.extension().is_some_and(|x| x == "fbl")).then(|| p.file_stem()?.to_str().map(str::to_string))?
        })
        .collect();
    crate::diag::closest_name(name, stems.iter().map(String::as_str)).map(str::to_string)
}
