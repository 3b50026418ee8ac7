//! Lexer (logos), grammar (lalrpop) and the AST with byte spans.
//!
//! [`parse_module`] is the one entry point. It always returns a module: items the parser could
//! not read become `ItemKind::Error` / `ExprKind::Error` after their diagnostic is recorded.
//! It is meant to be safe on any text: the lexer caps bracket nesting, the grammar actions cap
//! expression depth (see `actions`), and recovery never scans the input more than once.

mod actions;
pub mod ast;
pub(crate) mod lexer;

lalrpop_util::lalrpop_mod!(
    #[allow(clippy::all, clippy::pedantic, unused_qualifications, dead_code)]
    grammar,
    "/syntax/grammar.rs"
);

#[cfg(test)]
mod tests;

pub use actions::{MAX_EXPR_DEPTH, expr_depth};

use crate::diag::{Code, Diagnostic};
use crate::source::{FileId, Span};
use actions::Ctx;
use lalrpop_util::ParseError;
use lexer::{LexError, LexErrorKind, LexReport, Lexer, Tok};

/// Parses one `.fbl` file. Never panics; the diagnostics are in source order.
pub fn parse_module(file: FileId, text: &str) -> (ast::Module, Vec<Diagnostic>) {
    let mut report = LexReport::default();
    let mut ctx = Ctx::new(file);
    let result = grammar::ModuleParser::new().parse(&mut ctx, Lexer::new(file, text, &mut report));
    let conv = Converter {
        file,
        text,
        report: &report,
    };
    let mut diags = report.diags.clone();
    diags.append(&mut ctx.diags);
    diags.extend(ctx.errors.into_iter().filter_map(|e| conv.convert(e.error)));
    let module = match result {
        Ok(module) => module,
        // Unreachable in practice (item-level recovery accepts any lookahead), but a failed
        // parse must still produce a module and a diagnostic.
        Err(e) => {
            diags.extend(conv.convert(e));
            ast::Module::default()
        }
    };
    diags.sort_by_key(|d| d.primary_span().map(|s| (s.start, s.end)));
    (module, diags)
}

struct Converter<'a> {
    file: FileId,
    text: &'a str,
    report: &'a LexReport,
}

impl Converter<'_> {
    fn span(&self, l: usize, r: usize) -> Span {
        Span::new(self.file, l, r)
    }

    fn temporal_help(&self, d: Diagnostic, after_temporal: bool) -> Diagnostic {
        if after_temporal {
            d.help("temporal operators need a bounded interval, e.g. `always[0, 5] …`")
        } else {
            d
        }
    }

    /// `eventually (a in goal)`: the bracket after the keyword was read as the start of an
    /// interval, so the parser wants a `,` at its close. Say so, and show the fix.
    fn missing_interval(&self, d: Diagnostic, at: usize, expected: &[String]) -> Diagnostic {
        if !expected.iter().any(|e| e == "\",\"") {
            return d;
        }
        let Some((_, b)) = self.report.temporal_groups.iter().find(|(close, _)| *close == at) else {
            return d;
        };
        let keyword = b.after_temporal.as_deref().unwrap_or("eventually");
        let operand = lexer::truncate(self.text.get(b.start + 1..at).unwrap_or("").trim(), 32);
        d.secondary(
            self.span(b.start, b.start + 1),
            format!("read as the start of the interval of `{keyword}`"),
        )
        .help(format!(
            "`{keyword}` needs an interval before its operand, e.g. `{keyword}[0, 5] ({operand})`"
        ))
    }

    /// Points at the bracket that is still open where the parse went wrong.
    fn unclosed(&self, d: Diagnostic, b: &lexer::OpenBracket) -> Diagnostic {
        d.secondary(
            self.span(b.start, b.start + 1),
            format!("this `{}` is never closed", b.open),
        )
        .help(format!("add the missing `{}`", b.close()))
    }

    /// The diagnostic for one parse error, or `None` when the lexer already reported its cause.
    fn convert(&self, e: ParseError<usize, Tok, LexError>) -> Option<Diagnostic> {
        match e {
            ParseError::UnrecognizedToken {
                token: (_, Tok::Error, _),
                ..
            } => None,
            ParseError::UnrecognizedToken {
                token: (l, tok, r),
                expected,
            } => {
                let shown = lexer::truncate(self.text.get(l..r).unwrap_or(""), 32);
                let label = match tok {
                    Tok::Ident(_) => "unexpected identifier",
                    Tok::Number(_) | Tok::BadNumber => "unexpected number",
                    _ => "unexpected token",
                };
                let mut d = Diagnostic::error(Code::UnexpectedToken, format!("unexpected `{shown}`"))
                    .primary(self.span(l, r), label);
                if let Some(note) = expected_note(&expected) {
                    d = d.note(note);
                }
                let after_temporal = self.report.after_temporal.binary_search(&l).is_ok();
                let d = self.temporal_help(d, after_temporal);
                let d = self.missing_interval(d, l, &expected);
                Some(match self.report.open_at_item.iter().find(|(at, _)| *at == l) {
                    Some((_, b)) => self.unclosed(d, b),
                    None => d,
                })
            }
            ParseError::UnrecognizedEof { expected, .. } => {
                if self.report.truncated {
                    return None;
                }
                let end = self.text.len();
                let mut d = Diagnostic::error(Code::UnexpectedEof, "unexpected end of file")
                    .primary(self.span(end, end), "the file ends here");
                if let Some(note) = expected_note(&expected) {
                    d = d.note(note);
                }
                let d = self.temporal_help(d, self.report.eof_after_temporal);
                Some(match &self.report.open_at_eof {
                    Some(b) => self.unclosed(d, b),
                    None => d,
                })
            }
            ParseError::ExtraToken {
                token: (_, Tok::Error, _),
            } => None,
            ParseError::ExtraToken { token: (l, _, r) } => {
                let shown = lexer::truncate(self.text.get(l..r).unwrap_or(""), 32);
                Some(
                    Diagnostic::error(Code::ExtraToken, format!("extra token `{shown}`"))
                        .primary(self.span(l, r), "expected the end of the file"),
                )
            }
            ParseError::User { error } => Some(
                match error.kind {
                    LexErrorKind::InvalidCharacter => Diagnostic::error(Code::InvalidCharacter, "invalid character"),
                    LexErrorKind::UnterminatedComment => {
                        Diagnostic::error(Code::UnterminatedComment, "unterminated block comment")
                    }
                }
                .primary(self.span(error.start, error.end), "here"),
            ),
            ParseError::InvalidToken { location } => Some(
                Diagnostic::error(Code::InternalError, "the parser rejected a token the lexer produced")
                    .primary(self.span(location, location), "here")
                    .note("this is a bug in stlc"),
            ),
        }
    }
}

/// "expected one of …" from lalrpop's terminal names (which carry their grammar quotes).
fn expected_note(expected: &[String]) -> Option<String> {
    let mut names: Vec<String> = Vec::new();
    for e in expected {
        let raw = e.strip_prefix('"').and_then(|s| s.strip_suffix('"')).unwrap_or(e);
        let name = match raw {
            "identifier" | "number" => raw.to_string(),
            // Never what the author meant to write.
            "invalid number" | "invalid character" => continue,
            other => format!("`{other}`"),
        };
        if !names.contains(&name) {
            names.push(name);
        }
    }
    match names.as_slice() {
        [] => None,
        [one] => Some(format!("expected {one}")),
        many => Some(format!("expected one of {}", many.join(", "))),
    }
}
