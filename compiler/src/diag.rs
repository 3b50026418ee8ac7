//! The one diagnostic type of the compiler, and its rendering.
//!
//! Every pass reports through [`Diagnostic`]: a severity, a stable [`Code`] (for tools and
//! tests; `code` is the registry of all of them), a message, primary and secondary labels,
//! notes and help lines. Rendering goes through codespan-reporting for humans and through
//! serde for `--message-format json`.

pub(crate) mod code;

pub use code::Code;

use crate::source::{SourceMap, Span};
use codespan_reporting::diagnostic as cs;
use codespan_reporting::term;
use serde::Serialize;

/// How serious a diagnostic is; any error fails the compilation.
#[non_exhaustive]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, PartialOrd, Ord)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    /// The input is rejected.
    Error,
    /// Suspicious but accepted (e.g. an unused declaration).
    Warning,
    /// Information only.
    Note,
}

/// A span of source code with a message, underlined when rendered.
#[derive(Clone, Debug, PartialEq)]
pub struct Label {
    /// The code the label points at.
    pub span: Span,
    /// What the label says about it.
    pub message: String,
    /// Primary labels mark the problem; secondary ones give context.
    pub primary: bool,
}

/// A problem found in a mission, with a stable code and source labels.
#[derive(Clone, Debug, PartialEq)]
#[must_use]
pub struct Diagnostic {
    /// Error, warning or note.
    pub severity: Severity,
    /// The kind of problem; displays as its stable kebab-case name, e.g. `unknown-name`.
    pub code: Code,
    /// The one-line summary.
    pub message: String,
    /// Labelled spans, primary first as added.
    pub labels: Vec<Label>,
    /// `note:` lines: facts that explain the problem.
    pub notes: Vec<String>,
    /// `help:` lines: what to change.
    pub help: Vec<String>,
}

impl Diagnostic {
    /// An error diagnostic without labels yet.
    pub fn error(code: Code, message: impl Into<String>) -> Diagnostic {
        Diagnostic::new(Severity::Error, code, message)
    }
    /// A warning diagnostic without labels yet.
    pub fn warning(code: Code, message: impl Into<String>) -> Diagnostic {
        Diagnostic::new(Severity::Warning, code, message)
    }
    fn new(severity: Severity, code: Code, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            severity,
            code,
            message: message.into(),
            labels: vec![],
            notes: vec![],
            help: vec![],
        }
    }
    /// Adds a primary label: the place of the problem.
    pub fn primary(mut self, span: Span, message: impl Into<String>) -> Diagnostic {
        self.labels.push(Label {
            span,
            message: message.into(),
            primary: true,
        });
        self
    }
    /// Adds a secondary label: related source.
    pub fn secondary(mut self, span: Span, message: impl Into<String>) -> Diagnostic {
        self.labels.push(Label {
            span,
            message: message.into(),
            primary: false,
        });
        self
    }
    /// Adds a `note:` line.
    pub fn note(mut self, note: impl Into<String>) -> Diagnostic {
        self.notes.push(note.into());
        self
    }
    /// Adds a `help:` line.
    pub fn help(mut self, help: impl Into<String>) -> Diagnostic {
        self.help.push(help.into());
        self
    }
    /// Whether this is an error (rather than a warning or note).
    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
    /// The span of the first primary label, if any.
    pub fn primary_span(&self) -> Option<Span> {
        self.labels.iter().find(|l| l.primary).map(|l| l.span)
    }

    fn to_codespan(&self) -> cs::Diagnostic<usize> {
        let severity = match self.severity {
            Severity::Error => cs::Severity::Error,
            Severity::Warning => cs::Severity::Warning,
            Severity::Note => cs::Severity::Note,
        };
        let labels = self
            .labels
            .iter()
            .map(|l| {
                let style = if l.primary {
                    cs::LabelStyle::Primary
                } else {
                    cs::LabelStyle::Secondary
                };
                cs::Label::new(style, l.span.file, l.span.range()).with_message(l.message.clone())
            })
            .collect();
        let mut notes = self.notes.iter().map(|n| format!("note: {n}")).collect::<Vec<_>>();
        notes.extend(self.help.iter().map(|h| format!("help: {h}")));
        cs::Diagnostic::new(severity)
            .with_code(self.code.as_str())
            .with_message(self.message.clone())
            .with_labels(labels)
            .with_notes(notes)
    }

    /// Renders the diagnostic as rustc-style text, with or without ANSI colour.
    pub fn render(&self, sources: &SourceMap, color: bool) -> String {
        let config = term::Config::default();
        let diag = self.to_codespan();
        if color {
            let mut buf = term::termcolor::Buffer::ansi();
            if term::emit_to_write_style(&mut buf, &config, sources.files(), &diag).is_ok() {
                return String::from_utf8_lossy(buf.as_slice()).into_owned();
            }
        }
        term::emit_into_string(&config, sources.files(), &diag)
            .unwrap_or_else(|e| format!("{}: {} (could not render: {e})\n", self.code, self.message))
    }

    /// The machine-readable form used by `--message-format json`.
    pub fn to_json(&self, sources: &SourceMap) -> JsonDiagnostic {
        JsonDiagnostic {
            severity: self.severity,
            code: self.code,
            message: self.message.clone(),
            spans: self
                .labels
                .iter()
                .map(|l| {
                    let (line_start, column_start) = sources.line_col(l.span.file, l.span.start as usize);
                    let (line_end, column_end) = sources.line_col(l.span.file, l.span.end as usize);
                    JsonSpan {
                        file: sources.name(l.span.file).to_string(),
                        byte_start: l.span.start,
                        byte_end: l.span.end,
                        line_start,
                        column_start,
                        line_end,
                        column_end,
                        label: l.message.clone(),
                        primary: l.primary,
                    }
                })
                .collect(),
            notes: self.notes.clone(),
            help: self.help.clone(),
            rendered: self.render(sources, false),
        }
    }
}

/// One diagnostic as `--message-format json` prints it (one JSON object per line).
#[derive(Clone, Debug, Serialize)]
pub struct JsonDiagnostic {
    /// `error`, `warning` or `note`.
    pub severity: Severity,
    /// The stable kebab-case code, e.g. `unknown-name`.
    pub code: Code,
    /// The one-line summary.
    pub message: String,
    /// The labels with resolved positions.
    pub spans: Vec<JsonSpan>,
    /// `note:` lines.
    pub notes: Vec<String>,
    /// `help:` lines.
    pub help: Vec<String>,
    /// The same diagnostic rendered as text, without colour.
    pub rendered: String,
}

/// A label with its position resolved to file, bytes, lines and columns.
#[derive(Clone, Debug, Serialize)]
pub struct JsonSpan {
    /// The file's name as given to the [`SourceMap`].
    pub file: String,
    /// Start byte offset.
    pub byte_start: u32,
    /// End byte offset (exclusive).
    pub byte_end: u32,
    /// 1-based line of the start.
    pub line_start: usize,
    /// 1-based column of the start.
    pub column_start: usize,
    /// 1-based line of the end.
    pub line_end: usize,
    /// 1-based column of the end.
    pub column_end: usize,
    /// The label's message.
    pub label: String,
    /// Whether it is a primary label.
    pub primary: bool,
}

/// The diagnostics of one compilation, in the order they were found.
#[derive(Clone, Debug, Default)]
pub struct Diagnostics(pub Vec<Diagnostic>);

impl Diagnostics {
    /// Appends a diagnostic.
    pub fn push(&mut self, d: Diagnostic) {
        self.0.push(d);
    }
    /// Appends several diagnostics.
    pub fn extend(&mut self, ds: impl IntoIterator<Item = Diagnostic>) {
        self.0.extend(ds);
    }
    /// Whether any diagnostic is an error.
    pub fn has_errors(&self) -> bool {
        self.0.iter().any(Diagnostic::is_error)
    }
    /// Number of errors (warnings and notes not counted).
    pub fn error_count(&self) -> usize {
        self.0.iter().filter(|d| d.is_error()).count()
    }
    /// The diagnostics in the order they were found.
    pub fn iter(&self) -> impl Iterator<Item = &Diagnostic> {
        self.0.iter()
    }
    /// Whether there are no diagnostics at all.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
    /// Number of diagnostics of every severity.
    pub fn len(&self) -> usize {
        self.0.len()
    }
    /// All diagnostics rendered one after another.
    pub fn render(&self, sources: &SourceMap, color: bool) -> String {
        self.0.iter().map(|d| d.render(sources, color)).collect()
    }
}

/// "did you mean": the closest candidate by edit distance (transpositions count once), if it
/// is within a third of the name's length.
pub fn closest_name<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let limit = (name.chars().count() / 3).max(1);
    let mut best: Option<(usize, f64, &str)> = None;
    for c in candidates {
        if c == name {
            continue;
        }
        let dist = if c.eq_ignore_ascii_case(name) {
            0
        } else {
            strsim::osa_distance(name, c)
        };
        if dist > limit {
            continue;
        }
        let score = strsim::jaro_winkler(name, c);
        if best.is_none_or(|(d, s, _)| dist < d || (dist == d && score > s)) {
            best = Some((dist, score, c));
        }
    }
    best.map(|(_, _, c)| c)
}
