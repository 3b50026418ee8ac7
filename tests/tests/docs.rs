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
    for file in ["examples/reach_avoid.fbl", "examples/multi_mission.fbl"] {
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
