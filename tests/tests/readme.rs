//! The README's "Use from build.rs" crate, built and run exactly as written, outside this
//! workspace.
//!
//! The section's files (each code block captioned by a line `` `PATH`: ``) are written into a
//! scratch folder next to a link named `stlc` to this repository, so that the README's
//! `path = "../stlc/..."` dependencies resolve as they would for a user who cloned it there.
//! The crate is built offline with this workspace's lock file (the same dependency versions,
//! all already downloaded) and target folder (shared artifacts, so the build is incremental),
//! then run. Skipped, with a message, only when no `cargo` can be started.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The files of one README section: (path, content) for every fenced block whose preceding
/// non-blank line is `` `PATH`: ``.
fn captioned_files(readme: &str, heading: &str) -> Vec<(String, String)> {
    let start = readme
        .find(heading)
        .unwrap_or_else(|| panic!("README.md has no `{heading}` section"));
    let section = &readme[start + heading.len()..];
    let section = &section[..section.find("\n## ").unwrap_or(section.len())];
    let mut files = Vec::new();
    let mut caption: Option<String> = None;
    let mut lines = section.lines();
    while let Some(line) = lines.next() {
        let t = line.trim();
        if t.starts_with("```") {
            let body: Vec<&str> = lines.by_ref().take_while(|l| l.trim() != "```").collect();
            if let Some(path) = caption.take() {
                files.push((path, body.join("\n") + "\n"));
            }
        } else if !t.is_empty() {
            caption = t
                .strip_prefix('`')
                .and_then(|r| r.strip_suffix("`:"))
                .map(str::to_string);
        }
    }
    files
}

#[test]
fn captions_name_the_blocks_that_follow() {
    let text = "## Use\n\n`a.toml`:\n\n```toml\nx = 1\n```\n\nprose\n\n```sh\nnot a file\n```\n`src/b.rs`:\n```rust\nfn f() {}\n```\n## Next\n`c`:\n```\n```\n";
    assert_eq!(
        captioned_files(text, "## Use"),
        vec![
            ("a.toml".to_string(), "x = 1\n".to_string()),
            ("src/b.rs".to_string(), "fn f() {}\n".to_string())
        ]
    );
}

#[test]
fn readme_build_rs_example_builds_and_runs_outside_the_workspace() {
    let root = std::fs::canonicalize(root()).unwrap();
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let files = captioned_files(&readme, "## Use from build.rs");
    let names: Vec<&str> = files.iter().map(|(p, _)| p.as_str()).collect();
    for wanted in ["Cargo.toml", "build.rs", "src/main.rs"] {
        assert!(names.contains(&wanted), "the section lacks `{wanted}`: {names:?}");
    }

    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    if Command::new(&cargo).arg("--version").output().is_err() {
        eprintln!(
            "SKIPPED: cannot run `{}`, so the README crate is not built",
            cargo.to_string_lossy()
        );
        return;
    }

    // One scratch folder per checkout (stable across runs, so the build stays incremental),
    // outside the workspace so that Cargo does not take the crate for a member.
    let key = root
        .to_string_lossy()
        .bytes()
        .fold(0u64, |h, b| h.wrapping_mul(131).wrapping_add(u64::from(b)));
    let scratch = std::env::temp_dir().join(format!("stlc-readme-build-rs-{key:016x}"));
    let app = scratch.join("app");
    let _ = std::fs::remove_dir_all(&app);
    std::fs::create_dir_all(&app).unwrap();
    let link = scratch.join("stlc");
    if std::fs::read_link(&link).ok().as_deref() != Some(root.as_path()) {
        let _ = std::fs::remove_file(&link);
        #[cfg(unix)]
        std::os::unix::fs::symlink(&root, &link).unwrap();
        #[cfg(not(unix))]
        {
            eprintln!("SKIPPED: the README crate test needs symbolic links");
            return;
        }
    }
    for (path, content) in &files {
        let p = app.join(path);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(&p, content).unwrap();
    }
    std::fs::copy(root.join("Cargo.lock"), app.join("Cargo.lock")).unwrap();

    // This test's own target folder (`<target>/debug/deps/readme-…`), wherever it is.
    let exe = std::env::current_exe().unwrap();
    let target = exe
        .ancestors()
        .nth(3)
        .map_or_else(|| root.join("target"), Path::to_path_buf);
    let out = Command::new(&cargo)
        .args(["build", "--offline", "--quiet"])
        .current_dir(&app)
        .env("CARGO_TARGET_DIR", &target)
        .env_remove("RUSTFLAGS")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "the README's build.rs crate does not build:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let run = Command::new(
        target
            .join("debug")
            .join(format!("reach-app{}", std::env::consts::EXE_SUFFIX)),
    )
    .output()
    .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    assert_eq!(String::from_utf8_lossy(&run.stdout), "reach: ρ = 0.250\n");
}
