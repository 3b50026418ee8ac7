//! Writing results to files without losing them.
//!
//! A plan can take minutes; an output path that cannot be written must fail before that work
//! starts, not after it. And a file that is being written when the process dies must not be
//! left half-written: readers (a flight script, a file watcher) see the old content or the new.
//!
//! - [`OutputFile::check`] verifies up front that a path can be written: its folder exists, it
//!   is not a folder itself, it is not read-only, and a file can be created next to it (which
//!   also catches `/proc`, read-only mounts and missing permissions).
//! - [`OutputFile::write`] (and [`write_atomic`]) write to a temporary file in the destination
//!   folder, sync it, and rename it over the destination, which is atomic within a folder.
//!   A destination that exists and is not a regular file (`/dev/null`, a terminal, a named
//!   pipe) is written directly: a rename would replace the device or pipe with a plain file —
//!   run as root, `-o /dev/null` replaced `/dev/null` itself, and every later reader of
//!   `/dev/null` read the plan.
//!
//! The CLI (`plan -o`, `--emit … -o`, `check -o`) and the build API share these functions.

use std::io::Write;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Why an output file cannot be written.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum OutputError {
    /// The destination is a folder.
    #[error("cannot write `{}`: it is a folder", path.display())]
    IsDirectory {
        /// The destination.
        path: PathBuf,
    },
    /// The destination's folder does not exist.
    #[error("cannot write `{}`: the folder `{}` does not exist", path.display(), folder.display())]
    NoFolder {
        /// The destination.
        path: PathBuf,
        /// Its parent folder.
        folder: PathBuf,
    },
    /// The destination exists and is read-only.
    #[error("cannot write `{}`: the file is read-only", path.display())]
    ReadOnly {
        /// The destination.
        path: PathBuf,
    },
    /// The folder exists but the temporary file next to the destination could not be created.
    #[error("cannot write `{}`: no file can be created in `{}` ({source})", path.display(), folder.display())]
    FolderNotWritable {
        /// The destination.
        path: PathBuf,
        /// Its folder.
        folder: PathBuf,
        /// The I/O error creating the temporary file.
        source: std::io::Error,
    },
    /// Writing, syncing or renaming failed.
    #[error("cannot write `{}`: {source}", path.display())]
    Io {
        /// The destination.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// A destination checked to be writable (see the module documentation).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OutputFile {
    /// The path as the user gave it, for messages.
    shown: PathBuf,
    /// Where the bytes go: `shown` with a symbolic link resolved, so that writing through a
    /// link replaces its target, not the link.
    target: PathBuf,
}

impl OutputFile {
    /// Checks now that `path` can be written later; nothing is created or changed.
    pub fn check(path: &Path) -> Result<OutputFile, OutputError> {
        let target = if path.is_symlink() {
            std::fs::canonicalize(path).map_err(|source| OutputError::Io {
                path: path.to_path_buf(),
                source,
            })?
        } else {
            path.to_path_buf()
        };
        let err_path = || path.to_path_buf();
        if target.is_dir() || path.as_os_str().to_string_lossy().ends_with(std::path::MAIN_SEPARATOR) {
            return Err(OutputError::IsDirectory { path: err_path() });
        }
        let folder = folder_of(&target);
        if !folder.is_dir() {
            return Err(OutputError::NoFolder {
                path: err_path(),
                folder: folder.to_path_buf(),
            });
        }
        if let Ok(meta) = std::fs::metadata(&target)
            && meta.permissions().readonly()
        {
            return Err(OutputError::ReadOnly { path: err_path() });
        }
        if is_special(&target) {
            // Written in place (no temporary file), so its folder need not be writable.
            return Ok(OutputFile {
                shown: path.to_path_buf(),
                target,
            });
        }
        // The only reliable test of "can a file be created here" is to create one; the
        // temporary file is removed when dropped.
        temp_file_in(folder, &target).map_err(|e| OutputError::FolderNotWritable {
            path: err_path(),
            folder: folder.to_path_buf(),
            source: without_temp_path(e),
        })?;
        Ok(OutputFile {
            shown: path.to_path_buf(),
            target,
        })
    }

    /// The path as given.
    pub fn path(&self) -> &Path {
        &self.shown
    }

    /// Replaces the file's content with `bytes`, atomically.
    pub fn write(&self, bytes: &[u8]) -> Result<(), OutputError> {
        replace(&self.target, bytes).map_err(|source| OutputError::Io {
            path: self.shown.clone(),
            source,
        })
    }
}

/// Writes `bytes` to `path` atomically (temporary file in the same folder, then rename),
/// without the up-front checks of [`OutputFile::check`].
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    if path.is_dir() {
        return Err(OutputError::IsDirectory {
            path: path.to_path_buf(),
        });
    }
    replace(path, bytes).map_err(|source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// The folder a file goes into (`.` for a bare file name).
fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// A temporary file next to `target`: hidden, named after it, with the permissions a newly
/// created file gets (`0o666` minus the umask) rather than tempfile's private `0o600`.
fn temp_file_in(folder: &Path, target: &Path) -> std::io::Result<tempfile::NamedTempFile> {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let prefix = format!(".{name}.");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    builder.tempfile_in(folder)
}

/// tempfile appends ` at path "<random temporary name>"` to its errors, which means nothing
/// to the user; this keeps the operating system's message before it.
fn without_temp_path(e: std::io::Error) -> std::io::Error {
    let text = e.to_string();
    match text.rsplit_once(" at path ") {
        Some((os, _)) => std::io::Error::new(e.kind(), os.to_string()),
        None => e,
    }
}

/// An existing destination that is neither a regular file nor a folder: a device, a named
/// pipe or a socket, which must stay what it is (see the module documentation).
fn is_special(target: &Path) -> bool {
    std::fs::metadata(target).is_ok_and(|m| !m.is_file() && !m.is_dir())
}

fn replace(target: &Path, bytes: &[u8]) -> std::io::Result<()> {
    if is_special(target) {
        let mut f = std::fs::OpenOptions::new().write(true).open(target)?;
        return f.write_all(bytes);
    }
    let mut tmp = temp_file_in(folder_of(target), target).map_err(without_temp_path)?;
    // An existing file keeps its permissions.
    if let Ok(meta) = std::fs::metadata(target) {
        tmp.as_file().set_permissions(meta.permissions())?;
    }
    tmp.write_all(bytes)?;
    tmp.as_file().sync_all()?;
    tmp.persist(target).map_err(|e| e.error)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("stlc-output-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn unwritable_destinations_are_refused_up_front() {
        let dir = scratch("refuse");
        assert!(matches!(OutputFile::check(&dir), Err(OutputError::IsDirectory { .. })));
        let missing = dir.join("no/such/folder/plan.json");
        let err = OutputFile::check(&missing).unwrap_err();
        assert!(matches!(err, OutputError::NoFolder { .. }), "{err}");
        assert!(err.to_string().contains("does not exist"), "{err}");
        if Path::new("/proc/self").is_dir() {
            let err = OutputFile::check(Path::new("/proc/x.json")).unwrap_err();
            assert!(matches!(err, OutputError::FolderNotWritable { .. }), "{err}");
            assert!(!err.to_string().contains(".tmp"), "{err}");
        }
        let ro = dir.join("ro.json");
        std::fs::write(&ro, "old").unwrap();
        let mut perms = std::fs::metadata(&ro).unwrap().permissions();
        perms.set_readonly(true);
        std::fs::set_permissions(&ro, perms).unwrap();
        assert!(matches!(OutputFile::check(&ro), Err(OutputError::ReadOnly { .. })));
        // The checks leave nothing behind.
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(left, vec![std::ffi::OsString::from("ro.json")]);
    }

    #[test]
    fn writes_replace_the_file_and_leave_no_temporary() {
        let dir = scratch("write");
        let path = dir.join("plan.json");
        let out = OutputFile::check(&path).unwrap();
        assert!(!path.exists(), "checking must not create the file");
        out.write(b"first").unwrap();
        out.write(b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        write_atomic(&path, b"third").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"third");
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("plan.json")]);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
            assert_ne!(mode, 0o600, "output files get the usual permissions, not tempfile's");
        }
    }

    #[cfg(unix)]
    #[test]
    fn writing_through_a_symbolic_link_replaces_its_target() {
        let dir = scratch("link");
        let real = dir.join("real.json");
        std::fs::write(&real, "old").unwrap();
        let link = dir.join("link.json");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        OutputFile::check(&link).unwrap().write(b"new").unwrap();
        assert!(link.is_symlink());
        assert_eq!(std::fs::read(&real).unwrap(), b"new");
    }

    /// `-o /dev/null` and `-o` a named pipe write into them; they stay a device and a pipe.
    #[cfg(unix)]
    #[test]
    fn devices_and_pipes_are_written_in_place_not_replaced() {
        use std::io::Read;
        use std::os::unix::fs::FileTypeExt;
        let null = Path::new("/dev/null");
        if std::fs::metadata(null).is_ok_and(|m| m.file_type().is_char_device()) {
            let out = OutputFile::check(null).unwrap();
            out.write(b"a plan").unwrap();
            write_atomic(null, b"a plan").unwrap();
            let kind = std::fs::metadata(null).unwrap().file_type();
            assert!(kind.is_char_device(), "/dev/null was replaced: {kind:?}");
        }
        let dir = scratch("fifo");
        let fifo = dir.join("plan.pipe");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if !made.is_ok_and(|s| s.success()) {
            eprintln!("SKIPPED: mkfifo is not available");
            return;
        }
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || {
                let mut text = String::new();
                std::fs::File::open(&fifo).unwrap().read_to_string(&mut text).unwrap();
                text
            })
        };
        let out = OutputFile::check(&fifo).unwrap();
        out.write(b"{\"schema\": 1}").unwrap();
        // Before the join: a pipe replaced by a file would leave the reader waiting.
        assert!(
            std::fs::metadata(&fifo).unwrap().file_type().is_fifo(),
            "the pipe was replaced"
        );
        assert_eq!(reader.join().unwrap(), "{\"schema\": 1}");
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(
            left,
            vec![std::ffi::OsString::from("plan.pipe")],
            "no temporary is left"
        );
    }
}
