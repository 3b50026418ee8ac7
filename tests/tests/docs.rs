//! The code blocks of `docs/language.md` are checked through the library front end.
//!
//! - ```` ```fbl ````: a complete mission that must check without errors;
//! - ```` ```fbl,error ````: a mission that must be rejected; when the block mentions
//!   `error[CODE]`, that code must be among the diagnostics;
//! - ```` ```fbl,fragment ````: an excerpt, not checked.
//!
//! The worked examples of the language reference must also be verbatim copies of the files in
//! `examples/`.

use stlc::driver;

struct Block {
    /// 1-based line of the opening fence.
    line: usize,
    kind: String,
    text: String,
}

fn doc_path(rel: &str) -> String {
    format!("{}/../{rel}", env!("CARGO_MANIFEST_DIR"))
}

fn read(rel: &str) -> String {
    std::fs::read_to_string(doc_path(rel)).unwrap_or_else(|e| panic!("cannot read {rel}: {e}"))
}

/// The fenced blocks whose info string starts with `fbl`.
fn fbl_blocks(doc: &str) -> Vec<Block> {
    let mut out = Vec::new();
    let mut open: Option<Block> = None;
    for (i, line) in doc.lines().enumerate() {
        let trimmed = line.trim_start();
        match &mut open {
            Some(b) => {
                if trimmed.starts_with("```") {
                    out.push(open.take().unwrap());
                } else {
                    b.text.push_str(line);
                    b.text.push('\n');
                }
            }
            None => {
                if let Some(info) = trimmed.strip_prefix("```") {
                    let info = info.trim();
                    if info == "fbl" || info.starts_with("fbl,") {
                        open = Some(Block {
                            line: i + 1,
                            kind: info.to_string(),
                            text: String::new(),
                        });
                    } else if !info.is_empty() {
                        // Any other fenced block (text, rust, …): skip to its end.
                        open = Some(Block {
                            line: i + 1,
                            kind: format!("skip:{info}"),
                            text: String::new(),
                        });
                    } else {
                        open = Some(Block {
                            line: i + 1,
                            kind: "skip:".into(),
                            text: String::new(),
                        });
                    }
                }
            }
        }
    }
    assert!(open.is_none(), "unterminated code block in docs/language.md");
    out.retain(|b| !b.kind.starts_with("skip:"));
    out
}

/// The codes named as `error[CODE]` in a block's text.
fn expected_codes(text: &str) -> Vec<String> {
    let mut codes = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find("error[") {
        rest = &rest[i + "error[".len()..];
        if let Some(j) = rest.find(']') {
            codes.push(rest[..j].to_string());
            rest = &rest[j..];
        }
    }
    codes
}

#[test]
fn language_reference_blocks_check_as_marked() {
    let doc = read("docs/language.md");
    let blocks = fbl_blocks(&doc);
    assert!(
        blocks.len() >= 20,
        "expected the reference to have many fbl blocks, found {}",
        blocks.len()
    );
    let mut failures = Vec::new();
    let (mut ok, mut errors, mut fragments) = (0, 0, 0);
    for b in &blocks {
        let name = format!("docs/language.md:{}", b.line);
        match b.kind.as_str() {
            "fbl,fragment" => fragments += 1,
            "fbl" => {
                ok += 1;
                let front = driver::check_bytes(&name, b.text.as_bytes(), &[]);
                if front.diagnostics.has_errors() || front.mission.is_none() {
                    failures.push(format!(
                        "{name}: block marked `fbl` is rejected:\n{}",
                        front.diagnostics.render(&front.sources, false)
                    ));
                }
            }
            "fbl,error" => {
                errors += 1;
                let front = driver::check_bytes(&name, b.text.as_bytes(), &[]);
                if front.mission.is_some() || !front.diagnostics.has_errors() {
                    failures.push(format!("{name}: block marked `fbl,error` is accepted"));
                    continue;
                }
                let got: Vec<&str> = front
                    .diagnostics
                    .iter()
                    .filter(|d| d.is_error())
                    .map(|d| d.code.as_str())
                    .collect();
                for code in expected_codes(&b.text) {
                    if !got.contains(&code.as_str()) {
                        failures.push(format!(
                            "{name}: expected error[{code}], got {got:?}:\n{}",
                            front.diagnostics.render(&front.sources, false)
                        ));
                    }
                }
            }
            other => failures.push(format!(
                "{name}: unknown code block kind `{other}` (use fbl, fbl,error or fbl,fragment)"
            )),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
    assert!(
        ok > 0 && errors > 0 && fragments > 0,
        "ok {ok}, error {errors}, fragment {fragments}"
    );
}

#[test]
fn worked_examples_are_verbatim_copies() {
    let doc = read("docs/language.md");
    let blocks = fbl_blocks(&doc);
    for file in [
        "examples/reach_avoid.fbl",
        "examples/multi_mission.fbl",
        "examples/keys_doors_2d.fbl",
        "examples/stepping_stones.fbl",
    ] {
        let text = read(file);
        assert!(
            blocks.iter().any(|b| b.kind == "fbl" && b.text == text),
            "docs/language.md has no `fbl` block equal to {file}; update the walkthrough"
        );
    }
}

#[test]
fn block_extraction_understands_the_markers() {
    let doc = "text\n```fbl\nspec = true\n```\n```text\nnot checked\n```\n```fbl,error\nx\n```\n";
    let blocks = fbl_blocks(doc);
    assert_eq!(blocks.len(), 2);
    assert_eq!(blocks[0].kind, "fbl");
    assert_eq!(blocks[0].text, "spec = true\n");
    assert_eq!(blocks[1].kind, "fbl,error");
    assert_eq!(
        expected_codes("// error[unit-mismatch] and error[wrong-type]: x"),
        vec!["unit-mismatch", "wrong-type"]
    );
}

/// Every fenced block: (1-based line of the opening fence, info string, text).
fn fenced_blocks(doc: &str) -> Vec<(usize, String, String)> {
    let mut out = Vec::new();
    let mut open: Option<(usize, String, String)> = None;
    for (i, line) in doc.lines().enumerate() {
        let trimmed = line.trim_start();
        match &mut open {
            Some((_, _, text)) if !trimmed.starts_with("```") => {
                text.push_str(line);
                text.push('\n');
            }
            Some(_) => out.push(open.take().unwrap()),
            None => {
                if let Some(info) = trimmed.strip_prefix("```") {
                    open = Some((i + 1, info.trim().to_string(), String::new()));
                }
            }
        }
    }
    out
}

/// The name a mission declares on its first line (`mission NAME`).
fn mission_name(text: &str) -> Option<&str> {
    text.lines()
        .find(|l| !l.trim().is_empty())?
        .strip_prefix("mission ")
        .map(str::trim)
}

/// What a sample output block shows.
enum Sample {
    /// `$ stlc check NAME.fbl`
    Summary,
    /// `$ stlc NAME.fbl --emit ast`
    Ast,
    /// The rendered diagnostics of an `fbl,error` block.
    Diagnostics,
}

impl Sample {
    fn print(&self, front: &mut driver::Frontend) -> String {
        match self {
            Sample::Summary => front.compile().expect("the mission compiles").summary().to_string(),
            Sample::Ast => stlc::check::print_mission(front.mission.as_ref().expect("the mission checks")),
            Sample::Diagnostics => front.diagnostics.render(&front.sources, false),
        }
    }
}

#[test]
fn sample_outputs_are_what_the_tool_prints() {
    // `$ stlc check NAME.fbl` and `$ stlc NAME.fbl --emit ast` blocks show the output for the
    // mission `NAME` of an earlier block; a `text` block right after an `fbl,error` block that
    // starts with `error[` is that mission's rendered diagnostics.
    let doc = read("docs/language.md");
    let blocks = fenced_blocks(&doc);
    let mut checked = 0;
    let mut failures = Vec::new();
    for (i, (line, info, text)) in blocks.iter().enumerate() {
        if info != "text" {
            continue;
        }
        let earlier = |name: &str| {
            blocks[..i]
                .iter()
                .rev()
                .find(|(_, info, t)| info.starts_with("fbl") && mission_name(t) == Some(name))
                .map(|(_, _, t)| t.clone())
        };
        let (source, file, expected, sample) = if let Some(rest) = text.strip_prefix("$ stlc ") {
            let (command, expected) = rest.split_once('\n').unwrap_or((rest, ""));
            let words: Vec<&str> = command.split_whitespace().collect();
            let (file, sample) = match words.as_slice() {
                ["check", file] => (*file, Sample::Summary),
                [file, "--emit", "ast"] => (*file, Sample::Ast),
                _ => {
                    failures.push(format!(
                        "docs/language.md:{line}: untested sample command `stlc {command}`"
                    ));
                    continue;
                }
            };
            let name = file.trim_end_matches(".fbl");
            let Some(source) = earlier(name) else {
                failures.push(format!("docs/language.md:{line}: no earlier mission `{name}`"));
                continue;
            };
            (source, file.to_string(), expected, sample)
        } else if text.starts_with("error[") && i > 0 && blocks[i - 1].1 == "fbl,error" {
            let source = blocks[i - 1].2.clone();
            let name = mission_name(&source).expect("the error sample names its mission");
            let file = format!("{name}.fbl");
            (source, file, text.as_str(), Sample::Diagnostics)
        } else {
            continue;
        };
        let mut front = driver::check_bytes(&file, source.as_bytes(), &[]);
        let printed = sample.print(&mut front);
        if printed.trim_end() != expected.trim_end() {
            failures.push(format!(
                "docs/language.md:{line}: the sample differs from what stlc prints:\n--- doc\n{expected}\n--- stlc\n{printed}"
            ));
        }
        checked += 1;
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
    assert!(checked >= 3, "expected the §1 samples to be checked, checked {checked}");
}

#[test]
fn docs_cite_only_files_in_the_repository() {
    // Backticked paths with a folder (`compiler/src/build.rs`) and relative links
    // (`[x](semantics.md)`) must exist; the project's docs never send readers outside it.
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut failures = Vec::new();
    let docs: Vec<String> = std::fs::read_dir(root.join("docs"))
        .unwrap()
        .map(|e| format!("docs/{}", e.unwrap().file_name().to_string_lossy()))
        .filter(|p| p.ends_with(".md"))
        .chain(["README.md".to_string()])
        .collect();
    let top: Vec<String> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    for doc in &docs {
        let text = read(doc);
        let base = std::path::Path::new(doc).parent().unwrap().to_path_buf();
        let notes = ["stack-notes.md", "scenarios.md", "crazyflie.md", "crazyflie-2.md"];
        for forbidden in ["/work/", "shared reference", "reference folder"]
            .into_iter()
            .chain(notes)
        {
            if text.contains(forbidden) {
                failures.push(format!("{doc} cites `{forbidden}`, which readers do not have"));
            }
        }
        let mut cited = Vec::new();
        for (i, piece) in text.split('`').enumerate() {
            // Odd pieces are inside backticks; a path starts with a top-level entry.
            if i % 2 == 1
                && !piece.contains(' ')
                && piece.contains('/')
                && top.iter().any(|t| piece.starts_with(&format!("{t}/")))
            {
                cited.push(root.join(piece.trim_end_matches(['.', ',', ':'])));
            }
        }
        let mut rest = text.as_str();
        while let Some(i) = rest.find("](") {
            rest = &rest[i + 2..];
            let target = &rest[..rest.find(')').unwrap_or(0)];
            let target = target.split('#').next().unwrap_or("");
            if !target.is_empty() && !target.contains("://") {
                cited.push(root.join(&base).join(target));
            }
        }
        for path in cited {
            if !path.exists() {
                failures.push(format!("{doc} cites `{}`, which does not exist", path.display()));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Every `.rs` file under `dir`, skipping build output.
fn rust_sources(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            if path.file_name().is_some_and(|n| n != "target") {
                rust_sources(&path, out);
            }
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn code_comments_cite_only_the_projects_docs() {
    // Rustdoc is read by users too: a `docs/NAME.md` citation must exist, and the notes the
    // project was built from (which users do not have) are never cited.
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut files = Vec::new();
    for dir in ["compiler", "runtime", "tests", "examples"] {
        rust_sources(&root.join(dir), &mut files);
    }
    assert!(files.len() > 50, "found only {} Rust files", files.len());
    let this_file = std::path::Path::new(file!()).file_name().unwrap();
    let mut failures = Vec::new();
    // This file names the forbidden notes itself.
    for file in files.iter().filter(|f| f.file_name() != Some(this_file)) {
        let text = std::fs::read_to_string(file).unwrap();
        let name = file.strip_prefix(&root).unwrap_or(file).display().to_string();
        for (n, line) in text.lines().enumerate() {
            let at = format!("{name}:{}", n + 1);
            for notes in ["stack-notes.md", "scenarios.md", "crazyflie.md", "crazyflie-2.md"] {
                if line.contains(notes) {
                    failures.push(format!("{at} cites `{notes}`, which readers do not have"));
                }
            }
            // The reference notes share these names (numbered differently), so a bare name is
            // ambiguous: the project's page is always cited with its folder.
            for page in ["trajectories.md", "semantics.md"] {
                for (i, _) in line.match_indices(page) {
                    if !line[..i].ends_with("docs/") {
                        failures.push(format!("{at} cites `{page}`; the page is `docs/{page}`"));
                    }
                }
            }
            for (i, _) in line.match_indices("docs/") {
                let cited: String = line[i..]
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || "/-_.".contains(*c))
                    .collect();
                let cited = cited.trim_end_matches('.');
                if !cited.ends_with(".md") {
                    continue;
                }
                let Ok(page) = std::fs::read_to_string(root.join(cited)) else {
                    failures.push(format!("{at} cites `{cited}`, which does not exist"));
                    continue;
                };
                // `docs/semantics.md` §8 (or §3.6, §8–9): the section must be a heading there.
                let after = line[i + cited.len()..].trim_start_matches('`').trim_start();
                if let Some(number) = after.strip_prefix('§') {
                    let number: String = number.chars().take_while(|c| c.is_ascii_digit() || *c == '.').collect();
                    let number = number.trim_end_matches('.');
                    let heading = |h: &str| {
                        let title = h.trim_start_matches('#').trim_start();
                        h.starts_with('#')
                            && (title.starts_with(&format!("{number}. ")) || title.starts_with(&format!("{number} ")))
                    };
                    if !page.lines().any(heading) {
                        failures.push(format!("{at} cites `{cited}` §{number}, which it has not"));
                    }
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
