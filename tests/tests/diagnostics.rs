//! Snapshot tests of rendered diagnostics, with inline markers checked both ways.
//!
//! Every `tests/diagnostics/*.fbl` is checked and compiled through the library. Level 1 snapshots the
//! rendered text (colour off). Level 2 reads the `┌─ file:line:col` headers back out of the
//! rendering and matches them against `//~ ERROR <substring>` markers at the end of the
//! offending line (`//~? ERROR …` for a diagnostic without a location, or one located in an
//! imported module): every marker needs a matching error on its line, and every error needs a
//! marker. A first line `// set: NAME=VALUE, ...` passes parameter overrides. Local modules
//! (`use modules::x`) are looked up next to the file, as for any mission read from disk, and
//! named relative to it (`diagnostics/modules/x.fbl`).

use stlc::check::Override;

#[derive(Debug)]
struct Rendered {
    severity: String,
    headline: String,
    line: Option<usize>,
}

fn parse_rendering(text: &str, file: &str) -> Vec<Rendered> {
    let mut out: Vec<Rendered> = Vec::new();
    for line in text.lines() {
        if let Some(rest) = line.strip_prefix("error[").or_else(|| line.strip_prefix("warning[")) {
            let severity = if line.starts_with("error") { "ERROR" } else { "WARNING" };
            out.push(Rendered {
                severity: severity.into(),
                headline: rest.to_string(),
                line: None,
            });
        } else if let Some(loc) = line.trim_start().strip_prefix("┌─ ")
            && let Some(last) = out.last_mut()
            && last.line.is_none()
            && loc.starts_with(file)
        {
            last.line = loc[file.len()..]
                .trim_start_matches(':')
                .split(':')
                .next()
                .and_then(|l| l.parse().ok());
        }
    }
    out
}

struct Marker {
    line: Option<usize>,
    severity: String,
    text: String,
}

fn markers(source: &str) -> Vec<Marker> {
    let mut out = Vec::new();
    for (i, line) in source.lines().enumerate() {
        let Some(pos) = line.find("//~") else { continue };
        let rest = &line[pos + 3..];
        let (anywhere, rest) = match rest.strip_prefix('?') {
            Some(r) => (true, r),
            None => (false, rest),
        };
        let rest = rest.trim();
        let (severity, text) = rest.split_once(' ').unwrap_or((rest, ""));
        out.push(Marker {
            line: (!anywhere).then_some(i + 1),
            severity: severity.to_string(),
            text: text.trim().to_string(),
        });
    }
    out
}

fn overrides(source: &str) -> Vec<Override> {
    let Some(first) = source.lines().next() else {
        return vec![];
    };
    let Some(list) = first.strip_prefix("// set:") else {
        return vec![];
    };
    list.split(',')
        .map(|s| Override::parse(s.trim()).expect("bad `// set:` header"))
        .collect()
}

#[test]
fn diagnostics_match_snapshots_and_markers() {
    insta::glob!("../diagnostics", "*.fbl", |path| {
        let source = std::fs::read_to_string(path).unwrap();
        let name = format!("diagnostics/{}", path.file_name().unwrap().to_string_lossy());
        let search = stlc::check::ModuleSearch::for_mission(path, &name, &[]);
        let mut front = stlc::driver::check_bytes_with(&name, source.as_bytes(), &overrides(&source), &search);
        // The passes (horizon, strictification, smoothing) report too.
        let compiled = front.compile();
        let rendered = front.diagnostics.render(&front.sources, false);
        insta::assert_snapshot!(rendered);

        let found = parse_rendering(&rendered, &name);
        let wanted = markers(&source);
        assert!(
            !wanted.is_empty(),
            "{name}: a diagnostics test needs at least one `//~` marker"
        );
        for m in &wanted {
            let hit = found.iter().any(|d| {
                d.severity == m.severity && (m.line.is_none() || d.line == m.line) && d.headline.contains(&m.text)
            });
            assert!(
                hit,
                "{name}: no {} matching `{}` at line {:?}; got:\n{rendered}",
                m.severity, m.text, m.line
            );
        }
        for d in found.iter().filter(|d| d.severity == "ERROR") {
            let marked = wanted.iter().any(|m| {
                m.severity == "ERROR" && (m.line.is_none() || m.line == d.line) && d.headline.contains(&m.text)
            });
            assert!(
                marked,
                "{name}: error without a marker at line {:?}: {}\n{rendered}",
                d.line, d.headline
            );
        }
        assert_eq!(compiled.is_some(), !front.diagnostics.has_errors());
    });
}
