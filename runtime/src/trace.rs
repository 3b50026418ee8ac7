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
//! Errors name the 1-based line and column. Whether the trace is long enough for a formula is
//! the evaluator's check (it knows the horizon).

use crate::spec::{SampleLayout, Samples};
use thiserror::Error;

/// Tolerance on each row's time stamp, seconds.
pub const TIME_TOLERANCE: f64 = 1e-6;

/// A parsed trace in the [`SampleLayout`] flat layout.
#[derive(Clone, Debug, PartialEq)]
pub struct Trace {
    pub layout: SampleLayout,
    pub sample_period: f64,
    /// Positions, `(drone·samples + i)·3 + axis`.
    pub pos: Vec<f64>,
    /// Velocities in the same layout, or empty when the trace has no velocity columns.
    pub vel: Vec<f64>,
}

impl Trace {
    pub fn samples(&self) -> Samples<'_> {
        Samples {
            pos: &self.pos,
            vel: &self.vel,
        }
    }
    pub fn has_velocity(&self) -> bool {
        !self.vel.is_empty()
    }
    /// Samples per drone.
    pub fn len(&self) -> usize {
        self.layout.samples
    }
    pub fn is_empty(&self) -> bool {
        self.layout.samples == 0
    }
}

#[derive(Clone, Debug, PartialEq, Error)]
pub enum TraceError {
    #[error("the trace is empty (expected a header line `t,<drone>.x,...`)")]
    Empty,
    #[error("line 1, column {column}: the first column must be `t`, found `{found}`")]
    FirstColumnNotTime { column: usize, found: String },
    #[error("line 1, column {column}: unknown drone `{drone}` in column `{name}`{}", hint.as_ref().map(|h| format!(" (did you mean `{h}`?)")).unwrap_or_default())]
    UnknownDrone {
        column: usize,
        name: String,
        drone: String,
        hint: Option<String>,
    },
    #[error("line 1, column {column}: unknown column `{name}` (expected `<drone>.x|y|z` or `<drone>.vx|vy|vz`)")]
    UnknownColumn { column: usize, name: String },
    #[error("line 1, column {column}: duplicate column `{name}` (first at column {first})")]
    DuplicateColumn { column: usize, name: String, first: usize },
    #[error("line 1: missing column `{name}`")]
    MissingColumn { name: String },
    #[error("line {line}: expected {expected} fields like the header, found {found}")]
    FieldCount { line: usize, expected: usize, found: usize },
    #[error("line {line}, column {column}: cannot parse `{text}` as a number")]
    BadNumber { line: usize, column: usize, text: String },
    #[error("line {line}, column {column}: `{text}` is not finite")]
    NotFinite { line: usize, column: usize, text: String },
    #[error("line {line}, column 1: time {found} s, expected {expected} s (row {row} at dt' = {sample_period} s)")]
    NonUniformTime {
        line: usize,
        row: usize,
        found: f64,
        expected: f64,
        sample_period: f64,
    },
    #[error("line 1: the header has no data rows")]
    NoRows,
    #[error("the sample period must be positive and finite, got {0}")]
    BadSamplePeriod(f64),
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

/// Parses a CSV trace of the drones `drone_names` (in declaration order) sampled every
/// `sample_period` seconds.
pub fn parse_trace(text: &str, drone_names: &[String], sample_period: f64) -> Result<Trace, TraceError> {
    if !(sample_period.is_finite() && sample_period > 0.0) {
        return Err(TraceError::BadSamplePeriod(sample_period));
    }
    let mut lines: Vec<&str> = text.lines().collect();
    while lines.last().is_some_and(|l| l.trim().is_empty()) {
        lines.pop();
    }
    let header = lines.first().ok_or(TraceError::Empty)?;
    let header = header.trim_start_matches('\u{feff}');
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    if names[0] != "t" {
        return Err(TraceError::FirstColumnNotTime {
            column: 1,
            found: names[0].to_string(),
        });
    }
    let d = drone_names.len();
    let mut cols = Vec::with_capacity(names.len());
    // Column (1-based) holding each position/velocity coordinate, if any.
    let mut pos_at = vec![None; d * 3];
    let mut vel_at = vec![None; d * 3];
    cols.push(Col::Time);
    for (i, name) in names.iter().enumerate().skip(1) {
        let column = i + 1;
        if *name == "t" {
            return Err(TraceError::DuplicateColumn {
                column,
                name: name.to_string(),
                first: 1,
            });
        }
        let Some((drone, field)) = name.rsplit_once('.') else {
            return Err(TraceError::UnknownColumn {
                column,
                name: name.to_string(),
            });
        };
        let (vel, axis) = match field {
            "x" => (false, 0),
            "y" => (false, 1),
            "z" => (false, 2),
            "vx" => (true, 0),
            "vy" => (true, 1),
            "vz" => (true, 2),
            _ => {
                return Err(TraceError::UnknownColumn {
                    column,
                    name: name.to_string(),
                });
            }
        };
        let Some(di) = drone_names.iter().position(|n| n == drone) else {
            return Err(TraceError::UnknownDrone {
                column,
                name: name.to_string(),
                drone: drone.to_string(),
                hint: closest(drone, drone_names).cloned(),
            });
        };
        let slot = if vel {
            &mut vel_at[di * 3 + axis]
        } else {
            &mut pos_at[di * 3 + axis]
        };
        if let Some(first) = *slot {
            return Err(TraceError::DuplicateColumn {
                column,
                name: name.to_string(),
                first,
            });
        }
        *slot = Some(column);
        cols.push(if vel { Col::Vel(di, axis) } else { Col::Pos(di, axis) });
    }
    let axis_name = ["x", "y", "z"];
    for (i, c) in pos_at.iter().enumerate() {
        if c.is_none() {
            return Err(TraceError::MissingColumn {
                name: format!("{}.{}", drone_names[i / 3], axis_name[i % 3]),
            });
        }
    }
    let has_vel = vel_at.iter().any(Option::is_some);
    if has_vel && let Some(i) = vel_at.iter().position(Option::is_none) {
        return Err(TraceError::MissingColumn {
            name: format!("{}.v{}", drone_names[i / 3], axis_name[i % 3]),
        });
    }
    let rows = &lines[1..];
    if rows.is_empty() {
        return Err(TraceError::NoRows);
    }
    let layout = SampleLayout {
        drones: d,
        samples: rows.len(),
    };
    let mut pos = vec![0.0; layout.len()];
    let mut vel = if has_vel { vec![0.0; layout.len()] } else { Vec::new() };
    for (row, text) in rows.iter().enumerate() {
        let line = row + 2;
        let fields: Vec<&str> = text.split(',').collect();
        if fields.len() != cols.len() {
            return Err(TraceError::FieldCount {
                line,
                expected: cols.len(),
                found: fields.len(),
            });
        }
        for (i, (field, col)) in fields.iter().zip(&cols).enumerate() {
            let column = i + 1;
            let f = field.trim();
            let v: f64 = f.parse().map_err(|_| TraceError::BadNumber {
                line,
                column,
                text: f.to_string(),
            })?;
            if !v.is_finite() {
                return Err(TraceError::NotFinite {
                    line,
                    column,
                    text: f.to_string(),
                });
            }
            match *col {
                Col::Time => {
                    let expected = row as f64 * sample_period;
                    if (v - expected).abs() > TIME_TOLERANCE {
                        return Err(TraceError::NonUniformTime {
                            line,
                            row,
                            found: v,
                            expected,
                            sample_period,
                        });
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
        assert!(e("x,drones[0].x").contains("column 1"));
        assert!(e("t,drones[9].x").contains("unknown drone `drones[9]`"));
        assert!(e("t,drone[0].x").contains("did you mean `drones[0]`"));
        assert!(e("t,drones[0].w").contains("unknown column `drones[0].w`"));
        assert!(e("t,drones[0].x,drones[0].x").contains("line 1, column 3: duplicate column"));
        assert!(e("t,drones[0].x,drones[0].y,drones[0].z").contains("missing column `drones[1].x`"));
        let vel = format!("{HEADER},drones[0].vx\n");
        assert!(e(&vel).contains("missing column `drones[0].vy`"));
        assert!(e(HEADER).contains("no data rows"));
        assert!(e(&format!("{HEADER}\n0,1,2,3,4,5\n")).contains("line 2: expected 7 fields"));
        assert!(e(&format!("{HEADER}\n0,1,2,3,4,5,abc\n")).contains("line 2, column 7: cannot parse `abc`"));
        assert!(e(&format!("{HEADER}\n0,1,NaN,3,4,5,6\n")).contains("line 2, column 3: `NaN` is not finite"));
        assert!(e(&format!("{HEADER}\n0,1,2,3,4,5,inf\n")).contains("not finite"));
        assert!(
            e(&format!("{HEADER}\n0,1,2,3,4,5,6\n0.1,1,2,3,4,5,6\n"))
                .contains("line 3, column 1: time 0.1 s, expected 0.05 s")
        );
        assert!(e(&format!("{HEADER}\n0.01,1,2,3,4,5,6\n")).contains("line 2"));
        assert!(e(&format!("{HEADER}\n0,1,2,3,4,5,6\n\n0.1,1,2,3,4,5,6\n")).contains("line 3: expected 7 fields"));
        assert!(parse_trace("t", &n, 0.0).is_err());
    }

    #[test]
    fn tolerates_tiny_time_jitter() {
        let text = format!("{HEADER}\n0,1,2,3,4,5,6\n0.0500004,1,2,3,4,5,6\n");
        assert!(parse_trace(&text, &names(), 0.05).is_ok());
    }
}
