//! Resource limits: every size stlc derives from a mission or an input file is checked against
//! one of these before memory for it is reserved, so that a typo (`eventually[0, 1e6]`,
//! `--set D=100000`, `--multistart 100000`) is a located error rather than an allocation
//! failure or a run that never ends.
//!
//! The defaults suit missions of a lab fleet; `--limit NAME=VALUE` on the command line and
//! [`crate::build::Config::limits`] change them (README, "Limits"). Each value is itself
//! bounded by a ceiling the tool's arithmetic needs (sample offsets stay below 10⁹; the sample
//! grid's own caps, [`MAX_SEGMENTS`] and [`MAX_SAMPLES`], are those ceilings).

use crate::ir::Ir;
use crate::passes::Compiled;
use crate::passes::schedule::Schedule;
use std::fmt;
use stlc_runtime::mission::{MAX_SAMPLES, MAX_SEGMENTS};

/// The limits one run of the front end, the passes, the evaluator and the planner obey.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Samples per drone, N·H + 1 (`samples`).
    pub samples: usize,
    /// Spline segments N, the plan horizon over the waypoint period (`segments`).
    pub segments: usize,
    /// Elaborated formula nodes, counted while quantifiers and templates expand (`nodes`).
    pub formula_nodes: usize,
    /// Data rows of a trace file read by `stlc eval` (`trace-rows`).
    pub trace_rows: usize,
    /// Bytes of evaluation memory that `stlc plan` and `stlc eval` may hold at once, estimated
    /// from the formula, the plan and the number of starts before anything is allocated
    /// (`memory`).
    pub memory: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits::DEFAULT
    }
}

/// One limit: its name on the command line, what it counts, its default and its ceiling.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct LimitSpec {
    pub(crate) name: &'static str,
    pub(crate) counts: &'static str,
    pub(crate) default: u64,
    pub(crate) ceiling: u64,
}

const GIB: u64 = 1 << 30;

/// Every limit, in the order the README's table lists them.
pub(crate) const LIMITS: &[LimitSpec] = &[
    LimitSpec {
        name: "samples",
        counts: "samples per drone (N·H + 1)",
        default: 10_000_000,
        // N·H + 1 samples within the sample grid's ceiling of N·H intervals.
        ceiling: MAX_SAMPLES as u64,
    },
    LimitSpec {
        name: "segments",
        counts: "spline segments N (plan horizon / waypoint period)",
        default: 100_000,
        ceiling: MAX_SEGMENTS as u64,
    },
    LimitSpec {
        name: "nodes",
        counts: "elaborated formula nodes (and cases of one quantifier)",
        default: 2_000_000,
        ceiling: 1_000_000_000,
    },
    LimitSpec {
        name: "trace-rows",
        counts: "data rows of a trace file",
        default: 10_000_000,
        ceiling: 1_000_000_000,
    },
    LimitSpec {
        name: "memory",
        counts: "bytes of evaluation memory held at once (estimated before planning or evaluating)",
        default: 4 * GIB,
        ceiling: 1 << 50,
    },
];

/// A `--limit NAME=VALUE` that cannot be used.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum LimitError {
    /// Not of the form `NAME=VALUE`.
    #[error("expected NAME=VALUE, found `{0}`")]
    Syntax(String),
    /// A name that is not one of `LIMITS`.
    #[error("unknown limit `{name}`{}; the limits are: {}", hint.as_ref().map(|h| format!(" (did you mean `{h}`?)")).unwrap_or_default(), LIMITS.iter().map(|l| l.name).collect::<Vec<_>>().join(", "))]
    Unknown {
        /// The name given.
        name: String,
        /// The closest known limit name, if one is close.
        hint: Option<String>,
    },
    /// A value that is not a whole number (or a byte size for `memory`).
    #[error("cannot read `{value}` as a value for limit `{name}` (expected a whole number{})", if *name == "memory" { " of bytes, optionally with a unit: 512MiB, 8GiB, 2GB" } else { ", e.g. 20000000 or 2e7" })]
    Value {
        /// The limit.
        name: String,
        /// The text that is not a number.
        value: String,
    },
    /// A value of 0 or above the limit's ceiling.
    #[error("limit `{name}` must be between 1 and {ceiling}, found {value}")]
    Range {
        /// The limit.
        name: String,
        /// The value given.
        value: u64,
        /// The largest value it accepts.
        ceiling: u64,
    },
}

impl Limits {
    /// The documented defaults ([`LIMITS`]).
    pub(crate) const DEFAULT: Limits = Limits {
        samples: LIMITS[0].default as usize,
        segments: LIMITS[1].default as usize,
        formula_nodes: LIMITS[2].default as usize,
        trace_rows: LIMITS[3].default as usize,
        memory: LIMITS[4].default,
    };

    /// Applies one `NAME=VALUE` setting, e.g. `samples=2e7` or `memory=16GiB`.
    pub fn set(&mut self, setting: &str) -> Result<(), LimitError> {
        let Some((name, value)) = setting.split_once('=') else {
            return Err(LimitError::Syntax(setting.to_string()));
        };
        let (name, value) = (name.trim(), value.trim());
        let Some(spec) = LIMITS.iter().find(|l| l.name == name) else {
            let hint = crate::diag::closest_name(name, LIMITS.iter().map(|l| l.name)).map(str::to_string);
            return Err(LimitError::Unknown {
                name: name.to_string(),
                hint,
            });
        };
        let parsed = if name == "memory" {
            parse_bytes(value)
        } else {
            parse_count(value)
        };
        let v = parsed.ok_or_else(|| LimitError::Value {
            name: name.to_string(),
            value: value.to_string(),
        })?;
        if v == 0 || v > spec.ceiling {
            return Err(LimitError::Range {
                name: name.to_string(),
                value: v,
                ceiling: spec.ceiling,
            });
        }
        match name {
            "samples" => self.samples = v as usize,
            "segments" => self.segments = v as usize,
            "nodes" => self.formula_nodes = v as usize,
            "trace-rows" => self.trace_rows = v as usize,
            _ => self.memory = v,
        }
        Ok(())
    }
}

/// A whole number: digits (with `_` separators) or a float form that is a whole number
/// (`2e7`, `1.5e6`).
fn parse_count(text: &str) -> Option<u64> {
    let t = text.replace('_', "");
    if let Ok(v) = t.parse::<u64>() {
        return Some(v);
    }
    let f: f64 = t.parse().ok()?;
    ((0.0..1.8e19).contains(&f) && f.fract() == 0.0).then_some(f as u64)
}

/// Bytes with an optional unit: `4096`, `512MiB`, `8 GiB`, `2GB`, `1.5e9`.
fn parse_bytes(text: &str) -> Option<u64> {
    let t = text.trim();
    let split = t
        .find(|c: char| c.is_ascii_alphabetic() && c != 'e' && c != 'E')
        .unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let scale: u64 = match unit.trim() {
        "" | "B" => 1,
        "KB" | "kB" => 1_000,
        "MB" => 1_000_000,
        "GB" => 1_000_000_000,
        "TB" => 1_000_000_000_000,
        "KiB" => 1 << 10,
        "MiB" => 1 << 20,
        "GiB" => 1 << 30,
        "TiB" => 1 << 40,
        _ => return None,
    };
    let f: f64 = num.trim().replace('_', "").parse().ok()?;
    let bytes = f * scale as f64;
    (0.0..1.8e19).contains(&bytes).then_some(bytes.round() as u64)
}

/// Bytes one reference evaluator of `ir` holds (`crate::eval`): a value and an adjoint for
/// every (node, time) pair its [`Schedule`] evaluates, the argument columns and rows of the
/// widest ∧/∨ over a batch of times, and the three Until/Release prefix buffers of the longest
/// window, plus the schedule itself. Computed from the schedule, before the buffers are allocated.
pub(crate) fn evaluator_bytes(ir: &Ir) -> u64 {
    let sched = Schedule::new(ir);
    let args = 2 * crate::eval::ARG_BATCH as u64 * sched.fan as u64;
    let floats = 2 * sched.total as u64 + args + 3 * (sched.longest as u64 + 1);
    // Per node: its range, base offset and two flags.
    8 * floats + 26 * ir.len() as u64
}

/// Bytes of the evaluation state of one planner start: an evaluator of φ and φ_s, and the
/// sampled positions, velocities and their gradients of every drone.
pub fn start_bytes(c: &Compiled) -> u64 {
    let samples = (c.info.drones.len() * c.info.samples()) as u64;
    evaluator_bytes(&c.phi) + evaluator_bytes(&c.phi_s) + 4 * 3 * 8 * samples
}

/// The evaluation memory `stlc plan` holds at once with `workers` planner workers: one
/// evaluator per worker and the planner's own (the planner's QP and feasibility rows are its
/// own estimate, `PlannerOptions::max_memory_mb`, which the command line bounds by what is left
/// of `--limit memory`).
pub fn plan_bytes(c: &Compiled, workers: usize) -> u64 {
    start_bytes(c).saturating_mul(workers as u64 + 1)
}

/// The planner's workers for `starts` starts on `threads` threads (0: one per core), as the
/// planner counts them.
pub fn planner_workers(starts: usize, threads: usize) -> usize {
    // One start is one worker whatever the core count: do not ask for it (on Linux the
    // question reads the scheduler affinity and cgroup files, a cost in every `stlc plan`).
    if starts <= 1 {
        return 1;
    }
    let threads = match threads {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        t => t,
    };
    threads.min(starts.max(1))
}

/// What `stlc eval` holds for a trace of `rows` rows: one evaluator of φ and φ_s and the
/// trace's positions (and velocities).
pub fn eval_bytes(c: &Compiled, rows: usize, velocity: bool) -> u64 {
    let per_axis = if velocity { 2 } else { 1 };
    let trace = (rows as u64).saturating_mul((c.info.drones.len() * 3 * 8 * per_axis) as u64);
    (evaluator_bytes(&c.phi) + evaluator_bytes(&c.phi_s)).saturating_add(trace)
}

/// A byte count for messages: `3.2 GiB`, `512.0 MiB`, `900 B`.
pub struct Bytes(pub u64);

impl fmt::Display for Bytes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let b = self.0 as f64;
        for (unit, scale) in [
            ("TiB", 1u64 << 40),
            ("GiB", 1 << 30),
            ("MiB", 1 << 20),
            ("KiB", 1 << 10),
        ] {
            if self.0 >= scale {
                return write!(f, "{:.1} {unit}", b / scale as f64);
            }
        }
        write!(f, "{} B", self.0)
    }
}

/// A count for messages: digits while they are readable, then the float form (`1e300`).
pub fn count(x: f64) -> String {
    if x.abs() < 1e15 {
        format!("{x:.0}")
    } else {
        format!("{x:e}")
    }
}

/// How to get past limit `name` for something that needs `needed` of it: the `--limit` to
/// give, or, beyond the limit's ceiling, that it cannot be raised that far.
pub fn raise(name: &str, needed: f64) -> String {
    let ceiling = LIMITS.iter().find(|l| l.name == name).map_or(0, |l| l.ceiling);
    if needed <= ceiling as f64 {
        format!("raise the limit with `--limit {name}={}`", count(needed.ceil()))
    } else {
        format!("`--limit {name}` goes up to {ceiling} at most")
    }
}

/// A `--limit memory=` value of at least `bytes`: the next power of two, as `8GiB`.
pub fn memory_setting(bytes: u64) -> String {
    let p = bytes.max(1).next_power_of_two();
    for (unit, shift) in [("TiB", 40), ("GiB", 30), ("MiB", 20), ("KiB", 10)] {
        if p >= 1 << shift {
            return format!("{}{unit}", p >> shift);
        }
    }
    p.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_parse_counts_and_bytes() {
        let mut l = Limits::default();
        l.set("samples=2e7").unwrap();
        l.set("segments = 200_000").unwrap();
        l.set("nodes=5000").unwrap();
        l.set("trace-rows=1000").unwrap();
        l.set("memory=16GiB").unwrap();
        assert_eq!(
            l,
            Limits {
                samples: 20_000_000,
                segments: 200_000,
                formula_nodes: 5000,
                trace_rows: 1000,
                memory: 16 << 30,
            }
        );
        l.set("memory=2GB").unwrap();
        assert_eq!(l.memory, 2_000_000_000);
        l.set("memory=1.5e9").unwrap();
        assert_eq!(l.memory, 1_500_000_000);
    }

    #[test]
    fn bad_settings_say_what_is_wrong() {
        let mut l = Limits::default();
        assert_eq!(l.set("samples"), Err(LimitError::Syntax("samples".into())));
        let e = l.set("sample=5").unwrap_err();
        assert!(e.to_string().contains("did you mean `samples`"), "{e}");
        assert!(matches!(l.set("samples=lots"), Err(LimitError::Value { .. })));
        assert!(matches!(l.set("samples=1.5"), Err(LimitError::Value { .. })));
        assert!(matches!(l.set("memory=3 parsecs"), Err(LimitError::Value { .. })));
        assert!(matches!(l.set("samples=0"), Err(LimitError::Range { .. })));
        assert!(matches!(l.set("samples=1e12"), Err(LimitError::Range { .. })));
        assert_eq!(l, Limits::default());
    }

    #[test]
    fn defaults_are_the_documented_ones() {
        let d = Limits::DEFAULT;
        assert_eq!(
            (d.samples, d.segments, d.formula_nodes, d.trace_rows, d.memory),
            (10_000_000, 100_000, 2_000_000, 10_000_000, 4 << 30)
        );
        assert_eq!(Bytes(4 << 30).to_string(), "4.0 GiB");
        assert_eq!(Bytes(900).to_string(), "900 B");
        assert_eq!(memory_setting(5 << 30), "8GiB");
        assert_eq!(memory_setting(3 << 20), "4MiB");
    }
}
