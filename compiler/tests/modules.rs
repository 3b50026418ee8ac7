//! Local modules on disk: resolution against the mission's folder and the include folders,
//! cycles, and every way out of the search path (`..`, absolute paths, symbolic links)
//! rejected with an error located at the `use`. The diagnostics snapshots
//! (`tests/diagnostics/module_*.fbl`) cover the messages; these build the folder layouts that a
//! snapshot cannot (include folders, links, a module importing the mission).

use std::path::{Path, PathBuf};
use std::process::Command;
use stlc::diag::Code;
use stlc::driver::{self, Frontend};

const WORLD: &str = "world box(x: [-2, 2], y: [-2, 2], z: [0, 2])\n";
const FLEET: &str = "fleet q { vmax = 1 m/s  amax = 2 m/s^2 }\n";

fn write(path: &Path, text: &str) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, text).unwrap();
}

fn check(mission: &Path, include: &[PathBuf]) -> Frontend {
    driver::check_path_with(mission, &[], include).unwrap()
}

/// The first error's code and its `line:column` in the file whose path ends with `file` (later
/// errors may follow from it, e.g. the names the missing module would have declared).
fn located_error(front: &Frontend, file: &str) -> (Code, String) {
    let errors: Vec<_> = front.diagnostics.iter().filter(|d| d.is_error()).collect();
    assert!(!errors.is_empty(), "no error");
    let rendered = errors[0].render(&front.sources, false);
    let at = rendered
        .lines()
        .find_map(|l| l.trim_start().strip_prefix("┌─ "))
        .and_then(|loc| loc.split_once(&format!("{file}:")).map(|(_, at)| at.to_string()))
        .unwrap_or_else(|| panic!("not located in {file}:\n{rendered}"));
    (errors[0].code, at)
}

fn ok(front: &Frontend) {
    assert!(
        !front.diagnostics.has_errors(),
        "{}",
        front.diagnostics.render(&front.sources, false)
    );
}

#[test]
fn modules_resolve_next_to_the_mission_then_in_include_order() {
    let dir = tempfile::tempdir().unwrap();
    let (here, inc1, inc2) = (dir.path().join("m"), dir.path().join("inc1"), dir.path().join("inc2"));
    write(
        &here.join("lab/arena.fbl"),
        &format!("{WORLD}region goal = box(x: [1, 2], y: [1, 2])\n"),
    );
    write(
        &inc1.join("lab/arena.fbl"),
        &format!("{WORLD}region goal = box(x: [-2, -1], y: [1, 2])\n"),
    );
    write(
        &inc1.join("pads.fbl"),
        "region pad = cylinder(center: (0, 0), radius: 0.5)\nregion spare = box(x: [0, 1], y: [0, 1])\n",
    );
    write(
        &inc2.join("pads.fbl"),
        "region pad = cylinder(center: (1, 1), radius: 0.5)\n",
    );
    let mission = here.join("mission.fbl");
    write(
        &mission,
        &format!(
            "use lab::arena\nuse pads::pad\n{FLEET}spec = eventually[0, 5] (q in goal) && eventually[0, 5] (q in pad)\n"
        ),
    );
    let front = check(&mission, &[inc1.clone(), inc2.clone()]);
    ok(&front);
    let m = front.mission.as_ref().unwrap();
    let shape = |n: &str| m.regions.iter().find(|r| r.name == n).map(|r| r.shape.clone());
    // The mission's own folder wins over the include folders; the first include folder over
    // the second; `use pads::pad` imports that one declaration only.
    assert_eq!(
        shape("goal"),
        Some(stlc::check::formula::Shape::PlanarBox {
            lo: [1.0, 1.0],
            hi: [2.0, 2.0]
        })
    );
    assert_eq!(
        shape("pad"),
        Some(stlc::check::formula::Shape::Cylinder {
            center: [0.0, 0.0],
            radius: 0.5,
            z: None
        })
    );
    assert_eq!(shape("spare"), None);
    // The files the check read: what build.rs turns into rerun directives.
    assert_eq!(
        front.imported_files,
        [here.join("lab/arena.fbl"), inc1.join("pads.fbl")]
    );
    // Include folders in the other order: the mission folder still comes first.
    let front = check(&mission, &[inc2.clone(), inc1.clone()]);
    let m = front.mission.as_ref().unwrap();
    let pad = m.regions.iter().find(|r| r.name == "pad").unwrap();
    assert_eq!(
        pad.shape,
        stlc::check::formula::Shape::Cylinder {
            center: [1.0, 1.0],
            radius: 0.5,
            z: None
        }
    );
    // Without the include folders, `pads` is not found, at the `use`.
    assert_eq!(
        located_error(&check(&mission, &[]), "m/mission.fbl").0,
        Code::UnknownModule
    );
}

#[test]
fn a_module_importing_the_mission_is_a_cycle() {
    let dir = tempfile::tempdir().unwrap();
    let mission = dir.path().join("main.fbl");
    write(
        &mission,
        &format!("use lib\n{WORLD}{FLEET}spec = eventually[0, 5] (q in a)\n"),
    );
    write(
        &dir.path().join("lib.fbl"),
        "use main\nregion a = box(x: [0, 1], y: [0, 1])\n",
    );
    let front = check(&mission, &[]);
    assert_eq!(located_error(&front, "lib.fbl"), (Code::ModuleCycle, "1:5".to_string()));
    let text = front.diagnostics.render(&front.sources, false);
    let d = dir.path().display();
    assert!(
        text.contains(&format!("{d}/main.fbl → {d}/lib.fbl → {d}/main.fbl")),
        "{text}"
    );
}

#[test]
fn dot_dot_and_absolute_paths_are_rejected_at_the_use() {
    let dir = tempfile::tempdir().unwrap();
    write(&dir.path().join("secret.fbl"), "region s = box(x: [0, 1], y: [0, 1])\n");
    let mission = dir.path().join("m/mission.fbl");
    for (use_line, col) in [
        ("use ../secret", 5),
        ("use ..::secret", 5),
        ("use /tmp/secret", 5),
        ("use ::secret", 5),
    ] {
        write(
            &mission,
            &format!("{WORLD}{use_line}\n{FLEET}spec = eventually[0, 5] (q in s)\n"),
        );
        let front = check(&mission, &[]);
        let errors: Vec<_> = front.diagnostics.iter().filter(|d| d.is_error()).collect();
        assert!(!errors.is_empty(), "{use_line} accepted");
        assert_eq!(errors[0].code, Code::InvalidModulePath, "{use_line}");
        let text = errors[0].render(&front.sources, false);
        assert!(text.contains(&format!("mission.fbl:2:{col}")), "{use_line}:\n{text}");
        assert!(
            front.imported_files.is_empty(),
            "{use_line} read {:?}",
            front.imported_files
        );
    }
}

#[cfg(unix)]
#[test]
fn symbolic_links_leaving_the_root_are_rejected_and_links_inside_it_are_followed() {
    use std::os::unix::fs::symlink;
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("root");
    write(
        &dir.path().join("outside/secret.fbl"),
        "region s = box(x: [0, 1], y: [0, 1])\n",
    );
    write(&root.join("real/pads.fbl"), "region s = box(x: [-1, 0], y: [0, 1])\n");
    std::fs::create_dir_all(root.join("lab")).unwrap();
    // A file link and a folder link out of the root, and a link that stays inside it.
    symlink(dir.path().join("outside/secret.fbl"), root.join("lab/secret.fbl")).unwrap();
    symlink(dir.path().join("outside"), root.join("elsewhere")).unwrap();
    symlink(root.join("real/pads.fbl"), root.join("lab/pads.fbl")).unwrap();
    let mission = root.join("mission.fbl");
    for module in ["lab::secret", "elsewhere::secret"] {
        write(
            &mission,
            &format!("{WORLD}{FLEET}use {module}\nspec = eventually[0, 5] (q in s)\n"),
        );
        let front = check(&mission, &[]);
        let (code, at) = located_error(&front, "root/mission.fbl");
        assert_eq!((code, at.as_str()), (Code::ModuleOutsideSearchPath, "3:5"), "{module}");
        assert!(
            front.imported_files.is_empty(),
            "{module}: read {:?}",
            front.imported_files
        );
    }
    // The same holds for an include folder.
    let elsewhere = dir.path().join("m.fbl");
    write(
        &elsewhere,
        &format!("{WORLD}{FLEET}use lab::secret\nspec = eventually[0, 5] (q in s)\n"),
    );
    assert_eq!(
        located_error(&check(&elsewhere, std::slice::from_ref(&root)), "m.fbl").0,
        Code::ModuleOutsideSearchPath
    );
    write(
        &mission,
        &format!("{WORLD}{FLEET}use lab::pads\nspec = eventually[0, 5] (q in s)\n"),
    );
    ok(&check(&mission, &[]));
}

#[test]
fn the_cli_searches_include_folders() {
    let dir = tempfile::tempdir().unwrap();
    write(
        &dir.path().join("lib/lab/arena.fbl"),
        &format!("{WORLD}region goal = box(x: [1, 2], y: [1, 2])\n"),
    );
    let mission = dir.path().join("missions/go.fbl");
    write(
        &mission,
        &format!("use lab::arena\n{FLEET}spec = eventually[0, 5] (q in goal)\n"),
    );
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_stlc"))
            .args(args)
            .current_dir(dir.path())
            .output()
            .unwrap()
    };
    let out = run(&["check", "missions/go.fbl"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("unknown-module") && stderr.contains("missions/go.fbl:1:5"),
        "{stderr}"
    );
    for flag in ["-I", "--include"] {
        let out = run(&["check", flag, "lib", "missions/go.fbl"]);
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    }
}
