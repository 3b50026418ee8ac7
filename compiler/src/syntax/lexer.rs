//! The lexer: a logos scanner plus an adapter that feeds lalrpop.
//!
//! logos only recognises the raw lexemes. The adapter ([`Lexer`]) does everything that needs
//! context: it merges a number with a following unit (`2 m/s^2`), turns `G`/`F`/`U` into
//! temporal keywords when a bracket follows, merges runs of invalid characters, and caps bracket
//! nesting. Lexical problems never surface as lalrpop errors (those would abort the parse);
//! they are recorded in a [`LexReport`] and the parser sees [`Tok::Error`], which no grammar rule
//! accepts, so ordinary error recovery resynchronises.

use crate::diag::{Code, Diagnostic};
use crate::source::{FileId, Span};
use logos::Logos;
use std::collections::VecDeque;
use std::fmt;
use std::ops::Range;

/// More open brackets than this stop the lexer: the parser's stack and every later recursive
/// pass stay bounded.
pub(crate) const MAX_BRACKET_DEPTH: u32 = 200;

/// Unit names that a number absorbs; any other identifier after a number stays a name.
pub(crate) const UNIT_NAMES: &[&str] = &["s", "ms", "min", "m", "cm", "mm", "km"];

#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub(crate) enum LexErrorKind {
    #[default]
    InvalidCharacter,
    UnterminatedComment,
}

/// A lexical error with its byte range; also lalrpop's `Error` type, though the adapter never
/// hands one to the parser.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub(crate) struct LexError {
    pub(crate) kind: LexErrorKind,
    pub(crate) start: usize,
    pub(crate) end: usize,
}

impl LexError {
    fn from_lexer(lex: &mut logos::Lexer<'_, Raw>) -> LexError {
        let span = lex.span();
        LexError {
            kind: LexErrorKind::InvalidCharacter,
            start: span.start,
            end: span.end,
        }
    }
}

fn block_comment(lex: &mut logos::Lexer<'_, Raw>) -> Result<logos::Skip, LexError> {
    let start = lex.span().start;
    match lex.remainder().find("*/") {
        Some(i) => {
            lex.bump(i + 2);
            Ok(logos::Skip)
        }
        None => {
            let rest = lex.remainder().len();
            lex.bump(rest);
            // Only the opening `/*` is labelled: the rest of the file is no useful span.
            Err(LexError {
                kind: LexErrorKind::UnterminatedComment,
                start,
                end: start + 2,
            })
        }
    }
}

/// Raw lexemes. Identifiers and numbers carry no payload: the adapter slices the source.
#[derive(Logos, Clone, Copy, Debug, PartialEq, Eq)]
#[logos(error(LexError, LexError::from_lexer))]
#[logos(skip r"[ \t\r\n\x0B\x0C]+")]
enum Raw {
    #[regex(r"//[^\n]*", logos::skip, allow_greedy = true)]
    LineComment,
    #[token("/*", block_comment)]
    BlockComment,

    #[token("mission")]
    Mission,
    #[token("use")]
    Use,
    #[token("param")]
    Param,
    #[token("let")]
    Let,
    #[token("world")]
    World,
    #[token("region")]
    Region,
    #[token("regions")]
    Regions,
    #[token("fleet")]
    Fleet,
    #[token("group")]
    Group,
    #[token("plan")]
    Plan,
    #[token("def")]
    Def,
    #[token("spec")]
    Spec,
    #[token("minimize")]
    Minimize,
    #[token("via")]
    Via,
    #[token("forall")]
    Forall,
    #[token("exists")]
    Exists,
    #[token("in")]
    In,
    #[token("always")]
    Always,
    #[token("eventually")]
    Eventually,
    #[token("until")]
    Until,
    #[token("true")]
    True,
    #[token("false")]
    False,

    #[regex(r"[A-Za-z_][A-Za-z0-9_]*")]
    Ident,
    #[regex(r"[0-9]+(\.[0-9]+)?([eE][+-]?[0-9]+)?")]
    Number,

    #[token("(")]
    LParen,
    #[token(")")]
    RParen,
    #[token("[")]
    LBracket,
    #[token("]")]
    RBracket,
    #[token("{")]
    LBrace,
    #[token("}")]
    RBrace,
    #[token(",")]
    Comma,
    #[token(":")]
    Colon,
    #[token("::")]
    ColonColon,
    #[token("=")]
    Eq,
    #[token("==")]
    EqEq,
    #[token("!=")]
    Ne,
    #[token("<")]
    Lt,
    #[token("<=")]
    Le,
    #[token(">")]
    Gt,
    #[token(">=")]
    Ge,
    #[token("+")]
    Plus,
    #[token("-")]
    Minus,
    #[token("*")]
    Star,
    #[token("/")]
    Slash,
    #[token("^")]
    Caret,
    #[token("!")]
    Bang,
    #[token("&&")]
    AndAnd,
    #[token("||")]
    OrOr,
    #[token("->")]
    Arrow,
    #[token(".")]
    Dot,
    #[token(";")]
    Semi,
}

/// A unit written after a number, with its byte range.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct UnitLit {
    pub(crate) text: String,
    pub(crate) start: usize,
    pub(crate) end: usize,
}

/// A numeric literal; `unit` is set when the adapter merged a unit into it.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct NumberLit {
    pub(crate) value: f64,
    pub(crate) is_int: bool,
    pub(crate) unit: Option<UnitLit>,
}

/// The parser's terminals (see the `extern` block of `grammar.lalrpop` for their names).
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Tok {
    Mission,
    Use,
    Param,
    Let,
    World,
    Region,
    Regions,
    Fleet,
    Group,
    Plan,
    Def,
    Spec,
    Minimize,
    Via,
    Forall,
    Exists,
    In,
    Always,
    Eventually,
    Until,
    True,
    False,
    Ident(String),
    Number(NumberLit),
    /// A number that does not fit an f64; already reported, parsed as an error expression.
    BadNumber,
    LParen,
    RParen,
    LBracket,
    RBracket,
    LBrace,
    RBrace,
    Comma,
    Colon,
    ColonColon,
    Eq,
    EqEq,
    Ne,
    Lt,
    Le,
    Gt,
    Ge,
    Plus,
    Minus,
    Star,
    Slash,
    Caret,
    Bang,
    AndAnd,
    OrOr,
    Arrow,
    Dot,
    Semi,
    /// Invalid characters; already reported, and accepted by no rule.
    Error,
}

impl fmt::Display for Tok {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = match self {
            Tok::Mission => "mission",
            Tok::Use => "use",
            Tok::Param => "param",
            Tok::Let => "let",
            Tok::World => "world",
            Tok::Region => "region",
            Tok::Regions => "regions",
            Tok::Fleet => "fleet",
            Tok::Group => "group",
            Tok::Plan => "plan",
            Tok::Def => "def",
            Tok::Spec => "spec",
            Tok::Minimize => "minimize",
            Tok::Via => "via",
            Tok::Forall => "forall",
            Tok::Exists => "exists",
            Tok::In => "in",
            Tok::Always => "always",
            Tok::Eventually => "eventually",
            Tok::Until => "until",
            Tok::True => "true",
            Tok::False => "false",
            Tok::Ident(name) => return f.write_str(name),
            Tok::Number(n) => return write!(f, "{}", n.value),
            Tok::BadNumber => "number",
            Tok::LParen => "(",
            Tok::RParen => ")",
            Tok::LBracket => "[",
            Tok::RBracket => "]",
            Tok::LBrace => "{",
            Tok::RBrace => "}",
            Tok::Comma => ",",
            Tok::Colon => ":",
            Tok::ColonColon => "::",
            Tok::Eq => "=",
            Tok::EqEq => "==",
            Tok::Ne => "!=",
            Tok::Lt => "<",
            Tok::Le => "<=",
            Tok::Gt => ">",
            Tok::Ge => ">=",
            Tok::Plus => "+",
            Tok::Minus => "-",
            Tok::Star => "*",
            Tok::Slash => "/",
            Tok::Caret => "^",
            Tok::Bang => "!",
            Tok::AndAnd => "&&",
            Tok::OrOr => "||",
            Tok::Arrow => "->",
            Tok::Dot => ".",
            Tok::Semi => ";",
            Tok::Error => "invalid character",
        };
        f.write_str(s)
    }
}

/// What the adapter learned besides the tokens; read after parsing.
#[derive(Debug, Default)]
pub(crate) struct LexReport {
    pub(crate) diags: Vec<Diagnostic>,
    /// The lexer stopped before the end of the text (nesting too deep, unterminated comment):
    /// the parser's "unexpected end of file" is a consequence and is not reported.
    pub(crate) truncated: bool,
    /// Start offsets of tokens that directly follow a temporal keyword and are not an interval
    /// bracket, in increasing order; a syntax error there gets a help line.
    pub(crate) after_temporal: Vec<usize>,
    /// The text ends right after a temporal keyword.
    pub(crate) eof_after_temporal: bool,
    /// Declaration keywords met while a bracket was open: (keyword start, the innermost open
    /// bracket). A syntax error at such a keyword is most likely that bracket's missing close.
    pub(crate) open_at_item: Vec<(usize, OpenBracket)>,
    /// The innermost bracket still open at the end of the text.
    pub(crate) open_at_eof: Option<OpenBracket>,
    /// Brackets right after a temporal keyword, as in `eventually (a in goal)`: (start of the
    /// closing bracket, the opening one). The parser reads such a bracket as the start of an
    /// interval, so an error at its close means the interval is missing.
    pub(crate) temporal_groups: Vec<(usize, OpenBracket)>,
}

/// A bracket seen opening (and perhaps never closed).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct OpenBracket {
    pub(crate) start: usize,
    pub(crate) open: char,
    /// The temporal keyword right before it, as written (`eventually`, `F`, ...).
    pub(crate) after_temporal: Option<String>,
}

impl OpenBracket {
    /// The bracket that closes this one.
    pub(crate) fn close(&self) -> char {
        match self.open {
            '(' => ')',
            '[' => ']',
            _ => '}',
        }
    }
}

type RawItem = (Result<Raw, LexError>, Range<usize>);

pub(crate) type Spanned = Result<(usize, Tok, usize), LexError>;

/// The adapter from logos to lalrpop triples (byte offsets as locations).
pub(crate) struct Lexer<'a, 'r> {
    text: &'a str,
    file: FileId,
    raw: logos::SpannedIter<'a, Raw>,
    ahead: VecDeque<RawItem>,
    report: &'r mut LexReport,
    depth: u32,
    done: bool,
    prev_temporal: bool,
    /// The temporal keyword just read, as written, while `prev_temporal`.
    temporal_word: &'a str,
    /// The brackets open at this point, innermost last (at most `MAX_BRACKET_DEPTH`).
    open: Vec<OpenBracket>,
}

impl<'a, 'r> Lexer<'a, 'r> {
    pub(crate) fn new(file: FileId, text: &'a str, report: &'r mut LexReport) -> Lexer<'a, 'r> {
        Lexer {
            text,
            file,
            raw: Raw::lexer(text).spanned(),
            ahead: VecDeque::new(),
            report,
            depth: 0,
            done: false,
            prev_temporal: false,
            temporal_word: "",
            open: Vec::new(),
        }
    }

    fn peek(&mut self, k: usize) -> Option<&RawItem> {
        while self.ahead.len() <= k {
            let item = self.raw.next()?;
            self.ahead.push_back(item);
        }
        self.ahead.get(k)
    }

    fn pop(&mut self) -> Option<RawItem> {
        self.ahead.pop_front().or_else(|| self.raw.next())
    }

    fn span(&self, start: usize, end: usize) -> Span {
        Span::new(self.file, start, end)
    }

    fn slice(&self, r: Range<usize>) -> &'a str {
        self.text.get(r).unwrap_or("")
    }

    /// The next raw lexeme, if it is `want` and begins exactly at `at`.
    fn peek_adjacent(&mut self, k: usize, want: Raw, at: usize) -> Option<Range<usize>> {
        match self.peek(k) {
            Some((Ok(raw), r)) if *raw == want && r.start == at => Some(r.clone()),
            _ => None,
        }
    }

    fn peek_unit(&mut self, k: usize, at: Option<usize>) -> Option<Range<usize>> {
        let (Ok(Raw::Ident), r) = self.peek(k)? else {
            return None;
        };
        let r = r.clone();
        let name = self.slice(r.clone());
        let placed = match at {
            Some(at) => r.start == at,
            // Only blanks may separate a number from its unit: a newline ends the number.
            None => true,
        };
        (placed && UNIT_NAMES.contains(&name)).then_some(r)
    }

    /// A number, and the unit after it if there is one: `UNIT ("/" UNIT ("^" INT)?)?`, with
    /// no blanks around `/` and `^` so that `4 m / t` stays a division.
    fn number(&mut self, r: Range<usize>) -> (usize, Tok, usize) {
        let text = self.slice(r.clone());
        let is_int = text.bytes().all(|b| b.is_ascii_digit());
        let mut end = r.end;
        let mut unit = None;
        let gap_is_blank = |lexer: &mut Self| match lexer.peek(0) {
            Some((_, next)) => {
                let next_start = next.start;
                lexer.slice(r.end..next_start).bytes().all(|b| b == b' ' || b == b'\t')
            }
            None => false,
        };
        if gap_is_blank(self)
            && let Some(u) = self.peek_unit(0, None)
        {
            let mut unit_end = u.end;
            let mut consumed = 1;
            if let Some(slash) = self.peek_adjacent(1, Raw::Slash, unit_end)
                && let Some(den) = self.peek_unit(2, Some(slash.end))
            {
                unit_end = den.end;
                consumed = 3;
                if let Some(caret) = self.peek_adjacent(3, Raw::Caret, unit_end)
                    && let Some(exp) = self.peek_adjacent(4, Raw::Number, caret.end)
                    && self.slice(exp.clone()).bytes().all(|b| b.is_ascii_digit())
                {
                    unit_end = exp.end;
                    consumed = 5;
                }
            }
            self.ahead.drain(..consumed);
            unit = Some(UnitLit {
                text: self.slice(u.start..unit_end).to_string(),
                start: u.start,
                end: unit_end,
            });
            end = unit_end;
        }
        // The regex admits only valid float syntax, so parsing fails only by overflowing to
        // infinity (e.g. `1e400` or a 400-digit integer).
        match text.parse::<f64>() {
            Ok(value) if value.is_finite() => (r.start, Tok::Number(NumberLit { value, is_int, unit }), end),
            _ => {
                let shown = truncate(text, 24);
                self.report.diags.push(
                    Diagnostic::error(Code::InvalidNumber, format!("number `{shown}` is too large"))
                        .primary(self.span(r.start, r.end), "does not fit a 64-bit float")
                        .note(format!("the largest number is about {:e}", f64::MAX)),
                );
                (r.start, Tok::BadNumber, end)
            }
        }
    }

    fn invalid_characters(&mut self, first: Range<usize>) -> (usize, Tok, usize) {
        let start = first.start;
        let mut end = first.end;
        while let Some((
            Err(LexError {
                kind: LexErrorKind::InvalidCharacter,
                ..
            }),
            r,
        )) = self.peek(0)
        {
            if r.start != end {
                break;
            }
            end = r.end;
            self.ahead.pop_front();
        }
        let text = self.slice(start..end);
        let shown: String = truncate(text, 16).chars().flat_map(char::escape_debug).collect();
        let plural = if text.chars().nth(1).is_some() { "s" } else { "" };
        let mut d = Diagnostic::error(Code::InvalidCharacter, format!("invalid character{plural} `{shown}`"))
            .primary(self.span(start, end), "not part of the mission language");
        if let Some(help) = text.chars().find_map(lookalike) {
            d = d.help(help);
        }
        self.report.diags.push(d);
        (start, Tok::Error, end)
    }

    fn open_bracket(&mut self, r: &Range<usize>) -> bool {
        self.depth += 1;
        if self.depth <= MAX_BRACKET_DEPTH {
            return true;
        }
        self.report.diags.push(
            Diagnostic::error(Code::NestingTooDeep, "brackets nested too deeply")
                .primary(
                    self.span(r.start, r.end),
                    format!("more than {MAX_BRACKET_DEPTH} brackets are open here"),
                )
                .note("the rest of the file is not read"),
        );
        self.report.truncated = true;
        self.done = true;
        false
    }

    fn next_token(&mut self) -> Option<(usize, Tok, usize)> {
        loop {
            if self.done {
                return None;
            }
            let Some((res, r)) = self.pop() else {
                self.done = true;
                return None;
            };
            let raw = match res {
                Ok(raw) => raw,
                Err(LexError {
                    kind: LexErrorKind::InvalidCharacter,
                    ..
                }) => return Some(self.invalid_characters(r)),
                Err(LexError {
                    kind: LexErrorKind::UnterminatedComment,
                    start,
                    end,
                }) => {
                    self.report.diags.push(
                        Diagnostic::error(Code::UnterminatedComment, "unterminated block comment")
                            .primary(self.span(start, end), "this comment is never closed")
                            .help("close it with `*/`"),
                    );
                    self.report.truncated = true;
                    continue;
                }
            };
            let tok = match raw {
                // Both are skipped inside logos; listed so the match stays exhaustive.
                Raw::LineComment | Raw::BlockComment => continue,
                Raw::Number => return Some(self.number(r)),
                Raw::Ident => {
                    let name = self.slice(r.clone());
                    // Only the aliases look ahead: the look-ahead queue costs every other name.
                    let bracket_next = matches!(name, "G" | "F" | "U")
                        && matches!(self.peek(0), Some((Ok(Raw::LParen | Raw::LBracket), _)));
                    match name {
                        "G" if bracket_next => Tok::Always,
                        "F" if bracket_next => Tok::Eventually,
                        "U" if bracket_next => Tok::Until,
                        _ => Tok::Ident(name.to_string()),
                    }
                }
                Raw::LParen | Raw::LBracket | Raw::LBrace => {
                    if !self.open_bracket(&r) {
                        return None;
                    }
                    match raw {
                        Raw::LParen => Tok::LParen,
                        Raw::LBracket => Tok::LBracket,
                        _ => Tok::LBrace,
                    }
                }
                Raw::RParen | Raw::RBracket | Raw::RBrace => {
                    self.depth = self.depth.saturating_sub(1);
                    match raw {
                        Raw::RParen => Tok::RParen,
                        Raw::RBracket => Tok::RBracket,
                        _ => Tok::RBrace,
                    }
                }
                Raw::Mission => Tok::Mission,
                Raw::Use => Tok::Use,
                Raw::Param => Tok::Param,
                Raw::Let => Tok::Let,
                Raw::World => Tok::World,
                Raw::Region => Tok::Region,
                Raw::Regions => Tok::Regions,
                Raw::Fleet => Tok::Fleet,
                Raw::Group => Tok::Group,
                Raw::Plan => Tok::Plan,
                Raw::Def => Tok::Def,
                Raw::Spec => Tok::Spec,
                Raw::Minimize => Tok::Minimize,
                Raw::Via => Tok::Via,
                Raw::Forall => Tok::Forall,
                Raw::Exists => Tok::Exists,
                Raw::In => Tok::In,
                Raw::Always => Tok::Always,
                Raw::Eventually => Tok::Eventually,
                Raw::Until => Tok::Until,
                Raw::True => Tok::True,
                Raw::False => Tok::False,
                Raw::Comma => Tok::Comma,
                Raw::Colon => Tok::Colon,
                Raw::ColonColon => Tok::ColonColon,
                Raw::Eq => Tok::Eq,
                Raw::EqEq => Tok::EqEq,
                Raw::Ne => Tok::Ne,
                Raw::Lt => Tok::Lt,
                Raw::Le => Tok::Le,
                Raw::Gt => Tok::Gt,
                Raw::Ge => Tok::Ge,
                Raw::Plus => Tok::Plus,
                Raw::Minus => Tok::Minus,
                Raw::Star => Tok::Star,
                Raw::Slash => Tok::Slash,
                Raw::Caret => Tok::Caret,
                Raw::Bang => Tok::Bang,
                Raw::AndAnd => Tok::AndAnd,
                Raw::OrOr => Tok::OrOr,
                Raw::Arrow => Tok::Arrow,
                Raw::Dot => Tok::Dot,
                Raw::Semi => Tok::Semi,
            };
            return Some((r.start, tok, r.end));
        }
    }
}

impl Iterator for Lexer<'_, '_> {
    type Item = Spanned;

    fn next(&mut self) -> Option<Spanned> {
        let next = self.next_token();
        match &next {
            Some((start, tok, end)) => {
                if self.prev_temporal && !matches!(tok, Tok::LParen | Tok::LBracket) {
                    self.report.after_temporal.push(*start);
                }
                self.track_brackets(*start, tok);
                self.prev_temporal = matches!(tok, Tok::Always | Tok::Eventually | Tok::Until);
                if self.prev_temporal {
                    self.temporal_word = self.slice(*start..*end);
                }
            }
            None => {
                self.report.eof_after_temporal = self.prev_temporal && !self.report.truncated;
                self.report.open_at_eof = self.open.last().cloned();
            }
        }
        next.map(Ok)
    }
}

impl Lexer<'_, '_> {
    /// Keeps the stack of open brackets for the parser's messages about unclosed brackets and
    /// missing intervals (see [`LexReport`]).
    fn track_brackets(&mut self, start: usize, tok: &Tok) {
        match tok {
            Tok::LParen | Tok::LBracket | Tok::LBrace => self.open.push(OpenBracket {
                start,
                open: match tok {
                    Tok::LParen => '(',
                    Tok::LBracket => '[',
                    _ => '{',
                },
                after_temporal: self.prev_temporal.then(|| self.temporal_word.to_string()),
            }),
            Tok::RParen | Tok::RBracket | Tok::RBrace => {
                if let Some(b) = self.open.pop()
                    && b.after_temporal.is_some()
                {
                    self.report.temporal_groups.push((start, b));
                }
            }
            Tok::Mission
            | Tok::Use
            | Tok::Param
            | Tok::Let
            | Tok::World
            | Tok::Plan
            | Tok::Def
            | Tok::Spec
            | Tok::Minimize
            | Tok::Via => {
                if let Some(b) = self.open.last() {
                    self.report.open_at_item.push((start, b.clone()));
                }
                // These only start declarations, where the parser resumes after an error.
                self.open.clear();
            }
            // Also type names inside brackets (`def f(r: region)`), so they leave the stack.
            Tok::Region | Tok::Regions | Tok::Fleet | Tok::Group => {
                if let Some(b) = self.open.last() {
                    self.report.open_at_item.push((start, b.clone()));
                }
            }
            _ => {}
        }
    }
}

/// The first `max` characters of `s` (char-boundary safe), with `…` if cut.
pub(crate) fn truncate(s: &str, max: usize) -> String {
    match s.char_indices().nth(max) {
        Some((i, _)) => format!("{}…", &s[..i]),
        None => s.to_string(),
    }
}

/// Mathematical notation that people paste from papers, and what to write instead.
fn lookalike(c: char) -> Option<String> {
    let ascii = match c {
        '≤' => "<=",
        '≥' => ">=",
        '≠' => "!=",
        '¬' => "!",
        '∧' => "&&",
        '∨' => "||",
        '→' | '⇒' => "->",
        '□' | '◻' => "always",
        '◇' | '◊' => "eventually",
        '∀' => "forall",
        '∃' => "exists",
        '∈' => "in",
        '−' => "-",
        '“' | '”' | '"' | '\'' => return Some("the language has no strings".to_string()),
        _ => return None,
    };
    Some(format!("write `{ascii}` instead of `{c}`"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lex(text: &str) -> (Vec<(usize, Tok, usize)>, LexReport) {
        let mut report = LexReport::default();
        let toks = Lexer::new(0, text, &mut report).map(|t| t.unwrap()).collect();
        (toks, report)
    }

    fn toks(text: &str) -> Vec<Tok> {
        lex(text).0.into_iter().map(|(_, t, _)| t).collect()
    }

    fn num(value: f64, unit: Option<&str>) -> Tok {
        Tok::Number(NumberLit {
            value,
            is_int: value.fract() == 0.0,
            unit: unit.map(|u| UnitLit {
                text: u.into(),
                start: 0,
                end: 0,
            }),
        })
    }

    /// Compares number tokens by value and unit text only.
    fn shape(ts: Vec<Tok>) -> Vec<Tok> {
        ts.into_iter()
            .map(|t| match t {
                Tok::Number(mut n) => {
                    if let Some(u) = &mut n.unit {
                        u.start = 0;
                        u.end = 0;
                    }
                    Tok::Number(n)
                }
                t => t,
            })
            .collect()
    }

    #[test]
    fn units_merge_only_known_names_on_one_line() {
        assert_eq!(shape(toks("1 m/s")), vec![num(1.0, Some("m/s"))]);
        assert_eq!(shape(toks("2 m/s^2")), vec![num(2.0, Some("m/s^2"))]);
        assert_eq!(shape(toks("50ms")), vec![num(50.0, Some("ms"))]);
        assert_eq!(shape(toks("30\tcm/s")), vec![num(30.0, Some("cm/s"))]);
        assert_eq!(shape(toks("4 mission")), vec![num(4.0, None), Tok::Mission]);
        assert_eq!(shape(toks("4 x")), vec![num(4.0, None), Tok::Ident("x".into())]);
        assert_eq!(shape(toks("4\nm")), vec![num(4.0, None), Tok::Ident("m".into())]);
        assert_eq!(shape(toks("4 /* c */ m")), vec![num(4.0, None), Tok::Ident("m".into())]);
        assert_eq!(
            shape(toks("4 m / s")),
            vec![num(4.0, Some("m")), Tok::Slash, Tok::Ident("s".into())]
        );
        assert_eq!(
            shape(toks("4 m/t")),
            vec![num(4.0, Some("m")), Tok::Slash, Tok::Ident("t".into())]
        );
        assert_eq!(
            shape(toks("4 m/s^x")),
            vec![num(4.0, Some("m/s")), Tok::Caret, Tok::Ident("x".into())]
        );
        assert_eq!(
            shape(toks("4 m/s^2.5")),
            vec![num(4.0, Some("m/s")), Tok::Caret, num(2.5, None)]
        );
    }

    #[test]
    fn unit_span_and_number_span() {
        let (ts, _) = lex("x = 2 m/s^2;");
        let (l, Tok::Number(n), r) = &ts[2] else {
            panic!("{ts:?}")
        };
        assert_eq!((*l, *r), (4, 11));
        let u = n.unit.as_ref().unwrap();
        assert_eq!((u.start, u.end), (6, 11));
        assert!(n.is_int);
    }

    #[test]
    fn number_forms() {
        let (ts, _) = lex("1.5e3 2e-1 7 1e 3.x");
        let vals: Vec<_> = ts.iter().map(|(_, t, _)| t.to_string()).collect();
        assert_eq!(vals, ["1500", "0.2", "7", "1", "e", "3", ".", "x"]);
        let Tok::Number(n) = &ts[0].1 else { panic!() };
        assert!(!n.is_int);
    }

    #[test]
    fn temporal_aliases_need_a_bracket() {
        assert_eq!(
            toks("G[ F( U[ G x F U"),
            vec![
                Tok::Always,
                Tok::LBracket,
                Tok::Eventually,
                Tok::LParen,
                Tok::Until,
                Tok::LBracket,
                Tok::Ident("G".into()),
                Tok::Ident("x".into()),
                Tok::Ident("F".into()),
                Tok::Ident("U".into()),
            ]
        );
    }

    #[test]
    fn comments_and_invalid_runs() {
        let (ts, rep) = lex("a // x $ \n /* $$ */ b $$€ c");
        assert_eq!(ts.len(), 4);
        assert_eq!(ts[2], (22, Tok::Error, 27));
        assert_eq!(rep.diags.len(), 1);
        assert_eq!(rep.diags[0].code, "invalid-character");
    }

    #[test]
    fn unterminated_comment_truncates() {
        let (ts, rep) = lex("a /* b");
        assert_eq!(ts.len(), 1);
        assert!(rep.truncated);
        assert_eq!(rep.diags[0].code, "unterminated-comment");
        assert_eq!(rep.diags[0].primary_span().unwrap().range(), 2..4);
    }

    #[test]
    fn bracket_depth_is_capped() {
        let (ts, rep) = lex(&"(".repeat(1000));
        assert_eq!(ts.len(), MAX_BRACKET_DEPTH as usize);
        assert_eq!(rep.diags.len(), 1);
        assert_eq!(rep.diags[0].code, "nesting-too-deep");
    }
}
