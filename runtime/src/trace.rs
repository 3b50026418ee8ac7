//! Reading recorded or simulated fleet trajectories (CSV traces).
//!
//! # Format
//!
//! ```text
//! t,drones[0].x,drones[0].y,drones[0].z,drones[1].x,drones[1].y,drones[1].z
//! 0,0.0,0.0,1.0,1.0,0.0,1.0
//! 0.05,0.01,0.0,1.0,1.0,0.02,1.0
//! ```
//!
//! - The header's first column is `t`; then `<drone>.x`, `<drone>.y`, `<drone>.z` for every
//!   drone, with drone names as the checker prints them (`drones[0]`, or a fleet name). The
//!   conventional order is drone by drone in declaration order, x y z; any order is accepted.
//! - Velocity columns `<drone>.vx`, `<drone>.vy`, `<drone>.vz` are optional, but if any is present
//!   all must be (every drone, every axis).
//! - One row per sample: row i (counting from 0) has t = i·dt' within 1e-6 s, starting at 0.
//! - Fields are decimal numbers (surrounding spaces allowed); NaN and infinities are rejected.
//! - Blank lines at the end are ignored; a blank line in between is an error (it would shift
//!   every later time).
//!
//! Errors carry their kind, the 1-based line and character column (shown as
//! `LINE:COLUMN: message`) and the byte range of the offending text. Whether the trace is long enough for a formula is
//! the evaluator's check (it knows the horizon).

use crate::spec::{SampleLayout, Samples};
use std::ops::Range;
use thiserror::Error;

/// Tolerance on each row's time stamp, seconds.
pub(crate) const TIME_TOLERANCE: f64 = 1e-6;

/// A parsed trace in the [`SampleLayout`] flat layout.
#[derive(Clone, Debug, PartialEq)]
pub struct Trace {
    /// Drones and samples per drone.
    pub layout: SampleLayout,
    /// dt', seconds.
    pub sample_period: f64,
    /// Positions, `(drone·samples + i)·3 + axis`.
    pub pos: Vec<f64>,
    /// Velocities in the same layout, or empty when the trace has no velocity columns.
    pub vel: Vec<f64>,
}

impl Trace {
    /// The positions and velocities as the evaluator reads them.
    pub fn samples(&self) -> Samples<'_> {
        Samples {
            pos: &self.pos,
            vel: &self.vel,
        }
    }
    /// Whether the trace has velocity columns.
    pub fn has_velocity(&self) -> bool {
        !self.vel.is_empty()
    }
    /// Samples per drone.
    pub fn len(&self) -> usize {
        self.layout.samples
    }
    /// Whether the trace has no samples.
    pub fn is_empty(&self) -> bool {
        self.layout.samples == 0
    }
}

/// Where an error is in the trace text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// 1-based line.
    pub line: usize,
    /// 1-based column, in characters.
    pub column: usize,
    /// The offending text as a byte range of the whole input (for underlining it).
    pub bytes: Range<usize>,
}

/// A trace that cannot be read: what is wrong, and where (`LINE:COLUMN: message` when shown).
#[derive(Clone, Debug, PartialEq, Error)]
#[error("{}{kind}", .at.as_ref().map(|a| format!("{}:{}: ", a.line, a.column)).unwrap_or_default())]
pub struct TraceError {
    /// What is wrong.
    pub kind: TraceErrorKind,
    /// `None` for errors about the whole trace (empty input, invalid sample period).
    pub at: Option<Location>,
}

/// What is wrong with a trace file.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum TraceErrorKind {
    /// No header line.
    #[error("the trace is empty (expected a header line `t,<drone>.x,...`)")]
    Empty,
    /// The first column is not `t`.
    #[error("the first column must be `t`, found `{found}`")]
    FirstColumnNotTime {
        /// The first header.
        found: String,
    },
    /// A column names a drone the mission does not have.
    #[error("unknown drone `{drone}` in column `{name}`{}", hint.as_ref().map(|h| format!(" (did you mean `{h}`?)")).unwrap_or_default())]
    UnknownDrone {
        /// The column's header.
        name: String,
        /// The drone part of it.
        drone: String,
        /// The closest drone name, if one is close.
        hint: Option<String>,
    },
    /// A header that is not `<drone>.<axis>`.
    #[error("unknown column `{name}` (expected `<drone>.x|y|z` or `<drone>.vx|vy|vz`)")]
    UnknownColumn {
        /// The header.
        name: String,
    },
    /// A column that appears twice.
    #[error("duplicate column `{name}` (first at column {first})")]
    DuplicateColumn {
        /// The header.
        name: String,
        /// 1-based column of its first occurrence.
        first: usize,
    },
    /// A position column a drone needs is absent.
    #[error("missing column `{name}`")]
    MissingColumn {
        /// The missing header.
        name: String,
    },
    /// A row with another number of fields than the header.
    #[error("expected {expected} fields like the header, found {found}")]
    FieldCount {
        /// Fields in the header.
        expected: usize,
        /// Fields in the row.
        found: usize,
    },
    /// A field that is not a number.
    #[error("cannot parse `{text}` as a number")]
    BadNumber {
        /// The field.
        text: String,
    },
    /// A field that is NaN or infinite.
    #[error("`{text}` is not finite")]
    NotFinite {
        /// The field.
        text: String,
    },
    /// The time column is not 0, dt', 2·dt', ... .
    #[error("time {found} s, expected {expected} s (row {row} at dt' = {sample_period} s)")]
    NonUniformTime {
        /// 1-based data row.
        row: usize,
        /// The time in the row, seconds.
        found: f64,
        /// The time the row should have, seconds.
        expected: f64,
        /// dt', seconds.
        sample_period: f64,
    },
    /// A header without data rows.
    #[error("the header has no data rows")]
    NoRows,
    /// A sample period (given by the caller) that is not positive and finite.
    #[error("the sample period must be positive and finite, got {0}")]
    BadSamplePeriod(f64),
    /// More rows than the reader's limit.
    #[error("the trace has {rows} data rows, more than the limit of {limit}")]
    TooManyRows {
        /// Rows in the file.
        rows: usize,
        /// The limit.
        limit: usize,
    },
}

impl TraceErrorKind {
    /// What to say under the underlined text.
    pub fn label(&self) -> &'static str {
        match self {
            TraceErrorKind::Empty | TraceErrorKind::BadSamplePeriod(_) => "here",
            TraceErrorKind::FirstColumnNotTime { .. } => "expected `t`",
            TraceErrorKind::UnknownDrone { .. } => "no such drone in the mission",
            TraceErrorKind::UnknownColumn { .. } => "unknown column",
            TraceErrorKind::DuplicateColumn { .. } => "duplicate column",
            TraceErrorKind::MissingColumn { .. } => "this header lacks the column",
            TraceErrorKind::FieldCount { .. } => "wrong number of fields",
            TraceErrorKind::BadNumber { .. } => "not a number",
            TraceErrorKind::NotFinite { .. } => "not a finite number",
            TraceErrorKind::NonUniformTime { .. } => "unexpected time",
            TraceErrorKind::NoRows => "no rows follow this header",
            TraceErrorKind::TooManyRows { .. } => "the first row beyond the limit",
        }
    }
}

#[derive(Clone, Copy)]
enum Col {
    Time,
    Pos(usize, usize),
    Vel(usize, usize),
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != *cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// A near miss worth suggesting: at most two edits away.
fn closest<'a>(name: &str, candidates: &'a [String]) -> Option<&'a String> {
    candidates
        .iter()
        .map(|c| (edit_distance(name, c), c))
        .filter(|(d, _)| *d <= 2)
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

/// One line of the input: its 1-based number, its text (without the line break) and where the
/// text starts in the input.
#[derive(Clone, Copy)]
struct Line<'a> {
    number: usize,
    start: usize,
    text: &'a str,
}

impl<'a> Line<'a> {
    /// The comma-separated fields, trimmed, each with its byte offset in the input.
    fn fields(&self) -> Vec<(usize, &'a str)> {
        let mut out = Vec::new();
        let mut at = 0;
        for raw in self.text.split(',') {
            let lead = raw.len() - raw.trim_start().len();
            out.push((self.start + at + lead, raw.trim()));
            at += raw.len() + 1;
        }
        out
    }
    /// The location of `len` bytes at input offset `byte` on this line.
    fn at(&self, byte: usize, len: usize) -> Location {
        let within = byte.saturating_sub(self.start).min(self.text.len());
        let column = self.text.get(..within).map_or(within, |s| s.chars().count()) + 1;
        Location {
            line: self.number,
            column,
            bytes: byte..byte + len,
        }
    }
    /// The whole line.
    fn whole(&self) -> Location {
        self.at(self.start, self.text.len())
    }
}

/// The lines of `text` with their offsets (`\n` and `\r\n` breaks), lazily: a trace is read
/// without a per-line allocation.
fn lines(text: &str) -> impl Iterator<Item = Line<'_>> {
    let mut start = 0;
    text.split_inclusive('\n').enumerate().map(move |(i, chunk)| {
        let body = chunk.strip_suffix('\n').unwrap_or(chunk);
        let body = body.strip_suffix('\r').unwrap_or(body);
        let line = Line {
            number: i + 1,
            start,
            text: body,
        };
        start += chunk.len();
        line
    })
}

/// Parses a CSV trace of the drones `drone_names` (in declaration order) sampled every
/// `sample_period` seconds, of any length.
pub fn parse_trace(text: &str, drone_names: &[String], sample_period: f64) -> Result<Trace, TraceError> {
    parse_trace_limited(text, drone_names, sample_period, usize::MAX)
}

/// [`parse_trace`] of a trace with at most `max_rows` data rows: a longer one is
/// [`TraceErrorKind::TooManyRows`], found by counting line breaks before anything is allocated.
pub fn parse_trace_limited(
    text: &str,
    drone_names: &[String],
    sample_period: f64,
    max_rows: usize,
) -> Result<Trace, TraceError> {
    let fail = |kind, at| Err(TraceError { kind, at });
    if !(sample_period.is_finite() && sample_period > 0.0) {
        return fail(TraceErrorKind::BadSamplePeriod(sample_period), None);
    }
    // Blank lines (and spaces) at the end are ignored.
    let text_end = text.trim_end().len();
    let body = &text[..text_end];
    if body.is_empty() {
        return fail(TraceErrorKind::Empty, None);
    }
    let row_count = body.bytes().filter(|&b| b == b'\n').count();
    if row_count > max_rows {
        let first_extra = lines(body).nth(max_rows.saturating_add(1)).map(|l| l.whole());
        return fail(
            TraceErrorKind::TooManyRows {
                rows: row_count,
                limit: max_rows,
            },
            first_extra,
        );
    }
    let mut lines = lines(body);
    let Some(mut header) = lines.next() else {
        return fail(TraceErrorKind::Empty, None);
    };
    if let Some(rest) = header.text.strip_prefix('\u{feff}') {
        header.start += '\u{feff}'.len_utf8();
        header.text = rest;
    }
    let names = header.fields();
    let (t_at, t_name) = names[0];
    if t_name != "t" {
        return fail(
            TraceErrorKind::FirstColumnNotTime {
                found: t_name.to_string(),
            },
            Some(header.at(t_at, t_name.len())),
        );
    }
    let d = drone_names.len();
    let mut cols = Vec::with_capacity(names.len());
    // Header field (0-based) holding each position/velocity coordinate, if any.
    let mut pos_at = vec![None; d * 3];
    let mut vel_at = vec![None; d * 3];
    cols.push(Col::Time);
    for (i, &(byte, name)) in names.iter().enumerate().skip(1) {
        let here = Some(header.at(byte, name.len()));
        let column_of = |field: usize| header.at(names[field].0, 0).column;
        if name == "t" {
            return fail(
                TraceErrorKind::DuplicateColumn {
                    name: name.to_string(),
                    first: column_of(0),
                },
                here,
            );
        }
        let unknown = || TraceErrorKind::UnknownColumn { name: name.to_string() };
        let Some((drone, field)) = name.rsplit_once('.') else {
            return fail(unknown(), here);
        };
        let (vel, axis) = match field {
            "x" => (false, 0),
            "y" => (false, 1),
            "z" => (false, 2),
            "vx" => (true, 0),
            "vy" => (true, 1),
            "vz" => (true, 2),
            _ => return fail(unknown(), here),
        };
        let Some(di) = drone_names.iter().position(|n| n == drone) else {
            return fail(
                TraceErrorKind::UnknownDrone {
                    name: name.to_string(),
                    drone: drone.to_string(),
                    hint: closest(drone, drone_names).cloned(),
                },
                Some(header.at(byte, drone.len())),
            );
        };
        let slot = if vel {
            &mut vel_at[di * 3 + axis]
        } else {
            &mut pos_at[di * 3 + axis]
        };
        if let Some(first) = *slot {
            return fail(
                TraceErrorKind::DuplicateColumn {
                    name: name.to_string(),
                    first: column_of(first),
                },
                here,
            );
        }
        *slot = Some(i);
        cols.push(if vel { Col::Vel(di, axis) } else { Col::Pos(di, axis) });
    }
    let axis_name = ["x", "y", "z"];
    if let Some(i) = pos_at.iter().position(Option::is_none) {
        return fail(
            TraceErrorKind::MissingColumn {
                name: format!("{}.{}", drone_names[i / 3], axis_name[i % 3]),
            },
            Some(header.whole()),
        );
    }
    let has_vel = vel_at.iter().any(Option::is_some);
    if has_vel && let Some(i) = vel_at.iter().position(Option::is_none) {
        return fail(
            TraceErrorKind::MissingColumn {
                name: format!("{}.v{}", drone_names[i / 3], axis_name[i % 3]),
            },
            Some(header.whole()),
        );
    }
    if row_count == 0 {
        return fail(TraceErrorKind::NoRows, Some(header.whole()));
    }
    let layout = SampleLayout {
        drones: d,
        samples: row_count,
    };
    let mut pos = vec![0.0; layout.len()];
    let mut vel = if has_vel { vec![0.0; layout.len()] } else { Vec::new() };
    for (row, line) in lines.enumerate() {
        let fields = line.fields();
        if fields.len() != cols.len() {
            return fail(
                TraceErrorKind::FieldCount {
                    expected: cols.len(),
                    found: fields.len(),
                },
                Some(line.whole()),
            );
        }
        for (&(byte, f), col) in fields.iter().zip(&cols) {
            let here = || Some(line.at(byte, f.len()));
            let Ok(v) = f.parse::<f64>() else {
                return fail(TraceErrorKind::BadNumber { text: f.to_string() }, here());
            };
            if !v.is_finite() {
                return fail(TraceErrorKind::NotFinite { text: f.to_string() }, here());
            }
            match *col {
                Col::Time => {
                    let expected = row as f64 * sample_period;
                    if (v - expected).abs() > TIME_TOLERANCE {
                        return fail(
                            TraceErrorKind::NonUniformTime {
                                row,
                                found: v,
                                expected,
                                sample_period,
                            },
                            here(),
                        );
                    }
                }
                Col::Pos(di, a) => pos[layout.index(di, row, a)] = v,
                Col::Vel(di, a) => vel[layout.index(di, row, a)] = v,
            }
        }
    }
    Ok(Trace {
        layout,
        sample_period,
        pos,
        vel,
    })
}

/// Writes `trace` in the format [`parse_trace`] reads (positions, and velocities if present).
pub fn write_trace(trace: &Trace, drone_names: &[String]) -> String {
    let mut out = String::from("t");
    for n in drone_names {
        out.push_str(&format!(",{n}.x,{n}.y,{n}.z"));
    }
    if trace.has_velocity() {
        for n in drone_names {
            out.push_str(&format!(",{n}.vx,{n}.vy,{n}.vz"));
        }
    }
    out.push('\n');
    let l = trace.layout;
    for i in 0..l.samples {
        out.push_str(&format!("{}", i as f64 * trace.sample_period));
        for d in 0..l.drones {
            for a in 0..3 {
                out.push_str(&format!(",{}", trace.pos[l.index(d, i, a)]));
            }
        }
        if trace.has_velocity() {
            for d in 0..l.drones {
                for a in 0..3 {
                    out.push_str(&format!(",{}", trace.vel[l.index(d, i, a)]));
                }
            }
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names() -> Vec<String> {
        vec!["drones[0]".into(), "drones[1]".into()]
    }
    const HEADER: &str = "t,drones[0].x,drones[0].y,drones[0].z,drones[1].x,drones[1].y,drones[1].z";

    #[test]
    fn parses_positions_into_the_flat_layout() {
        let text = format!("{HEADER}\n0,1,2,3,4,5,6\n0.05,1.5,2,3,4,5,6.5\n\n");
        let t = parse_trace(&text, &names(), 0.05).unwrap();
        assert_eq!(t.layout, SampleLayout { drones: 2, samples: 2 });
        assert_eq!(t.pos[t.layout.index(0, 1, 0)], 1.5);
        assert_eq!(t.pos[t.layout.index(1, 1, 2)], 6.5);
        assert_eq!(t.pos[t.layout.index(1, 0, 0)], 4.0);
        assert!(!t.has_velocity());
        let back = parse_trace(&write_trace(&t, &names()), &names(), 0.05).unwrap();
        assert_eq!(back, t);
    }

    #[test]
    fn reads_velocity_columns_in_any_order() {
        let text = "t,drones[0].vz,drones[0].z,drones[0].y,drones[0].x,drones[0].vx,drones[0].vy\n0,1,2,3,4,5,6\n";
        let t = parse_trace(text, &names()[..1], 0.1).unwrap();
        assert_eq!(t.pos, vec![4.0, 3.0, 2.0]);
        assert_eq!(t.vel, vec![5.0, 6.0, 1.0]);
    }

    #[test]
    fn errors_name_line_and_column() {
        let n = names();
        let e = |s: &str| parse_trace(s, &n, 0.05).unwrap_err().to_string();
        assert!(e("").contains("empty"));
        assert!(e("x,drones[0].x").starts_with("1:1: the first column must be `t`"));
        assert!(e("t,drones[9].x").contains("1:3: unknown drone `drones[9]`"));
        assert!(e("t,drone[0].x").contains("did you mean `drones[0]`"));
        assert!(e("t,drones[0].w").contains("unknown column `drones[0].w`"));
        assert!(e("t,drones[0].x,drones[0].x").contains("1:15: duplicate column `drones[0].x` (first at column 3)"));
        assert!(e("t,drones[0].x,drones[0].y,drones[0].z").contains("missing column `drones[1].x`"));
        let vel = format!("{HEADER},drones[0].vx\n");
        assert!(e(&vel).contains("missing column `drones[0].vy`"));
        assert!(e(HEADER).contains("no data rows"));
        assert!(e(&format!("{HEADER}\n0,1,2,3,4,5\n")).contains("2:1: expected 7 fields"));
        assert!(e(&format!("{HEADER}\n0,1,2,3,4,5,abc\n")).contains("2:13: cannot parse `abc`"));
        assert!(e(&format!("{HEADER}\n0,1,NaN,3,4,5,6\n")).contains("2:5: `NaN` is not finite"));
        assert!(e(&format!("{HEADER}\n0,1,2,3,4,5,inf\n")).contains("not finite"));
        assert!(e(&format!("{HEADER}\n0,1,2,3,4,5,6\n0.1,1,2,3,4,5,6\n")).contains("3:1: time 0.1 s, expected 0.05 s"));
        assert!(e(&format!("{HEADER}\n0.01,1,2,3,4,5,6\n")).starts_with("2:1:"));
        assert!(e(&format!("{HEADER}\n0,1,2,3,4,5,6\n\n0.1,1,2,3,4,5,6\n")).contains("3:1: expected 7 fields"));
        assert!(parse_trace("t", &n, 0.0).is_err());
    }

    #[test]
    fn locations_point_at_the_offending_text() {
        let n = names();
        // CRLF line breaks, a byte-order mark and spaces around fields: the byte range still
        // covers exactly the field.
        let text = format!("\u{feff}{HEADER}\r\n0, 1,2,3,4,5,6\r\n0.05,1, 2,3,4,5, x\u{e9}y\r\n");
        let err = parse_trace(&text, &n, 0.05).unwrap_err();
        assert!(matches!(err.kind, TraceErrorKind::BadNumber { .. }), "{err:?}");
        let at = err.at.unwrap();
        assert_eq!(&text[at.bytes.clone()], "x\u{e9}y");
        assert_eq!((at.line, at.column), (3, 18));
        // Columns count characters, not bytes.
        let err = parse_trace("t,\u{e9}.x,\u{e9}.y,\u{e9}.z,q.x\n", &["\u{e9}".to_string()], 0.05).unwrap_err();
        assert_eq!(err.at.map(|a| (a.column, a.bytes)), Some((15, 17..18)));
        let err = parse_trace("t,drone[1].x\n", &n, 0.05).unwrap_err();
        assert!(matches!(err.kind, TraceErrorKind::UnknownDrone { .. }), "{err:?}");
        assert_eq!(err.at.unwrap().bytes, 2..10);
        let err = parse_trace("t", &n, f64::NAN).unwrap_err();
        assert!(
            matches!(err.kind, TraceErrorKind::BadSamplePeriod(_)) && err.at.is_none(),
            "{err:?}"
        );
    }

    #[test]
    fn rows_beyond_the_limit_are_counted_before_anything_is_read() {
        let text = format!("{HEADER}\n0,1,2,3,4,5,6\n0.05,1,2,3,4,5,6\nnot even a row\n\n");
        let err = parse_trace_limited(&text, &names(), 0.05, 2).unwrap_err();
        assert_eq!(err.kind, TraceErrorKind::TooManyRows { rows: 3, limit: 2 });
        let at = err.at.unwrap();
        assert_eq!((at.line, &text[at.bytes]), (4, "not even a row"));
        // Trailing blank lines are not rows.
        let text = format!("{HEADER}\n0,1,2,3,4,5,6\n0.05,1,2,3,4,5,6\n\n  \n");
        assert_eq!(parse_trace_limited(&text, &names(), 0.05, 2).unwrap().len(), 2);
    }

    #[test]
    fn tolerates_tiny_time_jitter() {
        let text = format!("{HEADER}\n0,1,2,3,4,5,6\n0.0500004,1,2,3,4,5,6\n");
        assert!(parse_trace(&text, &names(), 0.05).is_ok());
    }
}
