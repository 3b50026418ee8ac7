//! Source files and byte spans.
//!
//! Every file the compiler reads (the mission, and each `use std::…` module) is registered in a
//! [`SourceMap`], which implements codespan's `Files` so diagnostics can name file, line and
//! column. Spans are byte ranges plus the file they belong to.

use codespan_reporting::files::{Files, SimpleFiles};

/// Index of a file in the [`SourceMap`].
pub type FileId = usize;

/// A byte range `start..end` in one file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
pub struct Span {
    /// The file the bytes belong to.
    pub file: FileId,
    /// First byte.
    pub start: u32,
    /// One past the last byte.
    pub end: u32,
}

impl Span {
    /// A span of `start..end` in `file`; offsets beyond `u32::MAX` saturate.
    pub fn new(file: FileId, start: usize, end: usize) -> Span {
        Span {
            file,
            start: clamp_u32(start),
            end: clamp_u32(end),
        }
    }
    /// The smallest span covering both (same file assumed; falls back to `self` otherwise).
    pub(crate) fn to(self, other: Span) -> Span {
        if self.file != other.file {
            return self;
        }
        Span {
            file: self.file,
            start: self.start.min(other.start),
            end: self.end.max(other.end),
        }
    }
    /// The byte range, for slicing the file's text.
    pub fn range(self) -> std::ops::Range<usize> {
        self.start as usize..self.end as usize
    }
}

fn clamp_u32(x: usize) -> u32 {
    u32::try_from(x).unwrap_or(u32::MAX)
}

/// All source files of one compilation.
#[derive(Default)]
pub struct SourceMap {
    files: SimpleFiles<String, String>,
}

impl SourceMap {
    /// An empty map.
    pub fn new() -> SourceMap {
        SourceMap::default()
    }
    /// Registers a file under the name diagnostics print for it.
    pub fn add(&mut self, name: impl Into<String>, text: impl Into<String>) -> FileId {
        self.files.add(name.into(), text.into())
    }
    /// The text of a file (empty for an unknown id).
    pub fn text(&self, id: FileId) -> &str {
        self.files.get(id).map(|f| f.source().as_str()).unwrap_or("")
    }
    /// The name a file was registered under (`<unknown>` for an unknown id).
    pub fn name(&self, id: FileId) -> &str {
        self.files.get(id).map(|f| f.name().as_str()).unwrap_or("<unknown>")
    }
    /// The source text a span covers (empty if the span is out of range).
    pub(crate) fn snippet(&self, span: Span) -> &str {
        self.text(span.file).get(span.range()).unwrap_or("")
    }
    /// 1-based (line, column) of a byte offset.
    pub fn line_col(&self, file: FileId, byte: usize) -> (usize, usize) {
        let Ok(line) = self.files.line_index(file, byte) else {
            return (1, 1);
        };
        let col = self.files.column_number(file, line, byte).unwrap_or(1);
        (line + 1, col)
    }
    /// Every file's name, indexed by [`FileId`].
    pub(crate) fn names(&self) -> Vec<&str> {
        (0..)
            .map_while(|id| self.files.get(id).ok().map(|f| f.name().as_str()))
            .collect()
    }
    pub(crate) fn files(&self) -> &SimpleFiles<String, String> {
        &self.files
    }
}
