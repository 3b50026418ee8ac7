//! The language reference names exactly the diagnostic codes the compiler has.
//!
//! The tables of docs/language.md §11 must list every [`Code`] once and nothing else, and the
//! reference pages must not name a code the compiler does not emit.

use std::collections::BTreeSet;
use std::path::Path;
use stlc::diag::Code;

/// A page of the repository, by its path from the workspace root (`docs/language.md`).
fn read_doc(page: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(page);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn section<'a>(text: &'a str, heading: &str) -> &'a str {
    let start = text
        .find(heading)
        .unwrap_or_else(|| panic!("no heading `{heading}` in docs/language.md"));
    let rest = &text[start + heading.len()..];
    let end = rest.find("\n## ").unwrap_or(rest.len());
    &rest[..end]
}

/// Backticked words that look like codes: lowercase kebab-case starting with a letter.
fn code_like(text: &str) -> impl Iterator<Item = &str> {
    text.split('`').skip(1).step_by(2).filter(|w| {
        w.contains('-')
            && w.starts_with(|c: char| c.is_ascii_lowercase())
            && !w.ends_with('-')
            && w.chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-')
    })
}

fn all_codes() -> BTreeSet<&'static str> {
    Code::ALL.iter().map(|c| c.as_str()).collect()
}

#[test]
fn the_diagnostics_tables_list_exactly_the_compilers_codes() {
    let doc = read_doc("docs/language.md");
    let mut listed = BTreeSet::new();
    for line in section(&doc, "## 11. Diagnostics").lines() {
        let Some(row) = line.strip_prefix("| `") else {
            continue;
        };
        let code = row.split('`').next().unwrap_or_default();
        assert!(listed.insert(code), "docs/language.md §11 lists `{code}` twice");
    }
    let known = all_codes();
    let undocumented: Vec<_> = known.difference(&listed).collect();
    let unknown: Vec<_> = listed.difference(&known).collect();
    assert!(
        undocumented.is_empty(),
        "codes missing from the tables of docs/language.md §11: {undocumented:?}"
    );
    assert!(
        unknown.is_empty(),
        "docs/language.md §11 lists codes the compiler does not have: {unknown:?}"
    );
}

#[test]
fn the_reference_pages_name_only_real_codes() {
    let known = all_codes();
    for page in ["docs/language.md", "docs/semantics.md"] {
        let text = read_doc(page);
        let unknown: BTreeSet<_> = code_like(&text).filter(|w| !known.contains(w)).collect();
        assert!(
            unknown.is_empty(),
            "{page} names codes the compiler does not have: {unknown:?} \
             (diagnostic codes are listed in compiler/src/diag/code.rs)"
        );
    }
}
