//! `stlc plan`: planning a compiled mission with the runtime's SQP planner and the reference
//! evaluator, from start positions given in a file, drawn at random, or declared in the mission.

use crate::check::InitialConditions;
use crate::check::formula::{Mission, Value};
use crate::diag::{Code, closest_name};
use crate::eval::{Attribution, Evaluator};
use crate::passes::Compiled;
use crate::source::{SourceMap, Span};
use stlc_runtime::optimize::{Control, Plan, PlanError, Planner, PlannerOptions, StartOptions, random_starts_where};
use stlc_runtime::spec::Samples;
use stlc_runtime::trajectory::{InitialState, Layout, SplineMap};

/// A starts file that cannot be used.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum StartsError {
    /// The file is not valid JSON.
    #[error("{message}")]
    Json {
        /// 1-based line of the error.
        line: usize,
        /// 1-based column of the error.
        column: usize,
        /// serde_json's message.
        message: String,
    },
    /// The JSON is not an object.
    #[error("the starts file must be a JSON object mapping drone names to [x, y, z]")]
    NotAnObject,
    /// A key that is not a drone of the mission.
    #[error("unknown drone `{name}`{}", hint.as_ref().map(|h| format!(" (did you mean `{h}`?)")).unwrap_or_default())]
    UnknownDrone {
        /// The key.
        name: String,
        /// The closest drone name, if one is close.
        hint: Option<String>,
    },
    /// A drone without a start in the file.
    #[error("no start for drone `{name}`")]
    Missing {
        /// The drone.
        name: String,
    },
    /// A start that is not three finite numbers.
    #[error("the start of `{name}` must be an array of three finite numbers [x, y, z]")]
    BadPoint {
        /// The drone.
        name: String,
    },
}

impl StartsError {
    /// The diagnostic code the command line reports it under.
    pub fn code(&self) -> Code {
        match self {
            StartsError::Json { .. } => Code::StartsInvalidJson,
            StartsError::NotAnObject => Code::StartsNotAnObject,
            StartsError::UnknownDrone { .. } => Code::StartsUnknownDrone,
            StartsError::Missing { .. } => Code::StartsMissingDrone,
            StartsError::BadPoint { .. } => Code::StartsBadPoint,
        }
    }

    /// What to say under the located text.
    pub fn label(&self) -> &'static str {
        match self {
            StartsError::Json { .. } => "invalid JSON",
            StartsError::NotAnObject => "expected `{`",
            StartsError::UnknownDrone { .. } => "no such drone in the mission",
            StartsError::Missing { .. } => "missing",
            StartsError::BadPoint { .. } => "its value is not [x, y, z]",
        }
    }

    /// The bytes of `text` (the file [`parse_starts`] read) that the error is about, if any.
    pub fn locate(&self, text: &str) -> Option<std::ops::Range<usize>> {
        // The character at byte `start`, or the one it falls inside: serde_json's column can
        // point into a multi-byte character (a string cut off after `é`).
        let at = |start: usize| {
            let mut start = start.min(text.len());
            while !text.is_char_boundary(start) {
                start -= 1;
            }
            let len = text[start..].chars().next().map_or(0, char::len_utf8);
            start..start + len
        };
        match self {
            StartsError::Json { line, column, .. } => {
                // serde_json counts lines from 1 and bytes within the line from 1 (0 at a line
                // start).
                let line_start: usize = text
                    .split_inclusive('\n')
                    .take(line.saturating_sub(1))
                    .map(str::len)
                    .sum();
                Some(at(line_start + column.saturating_sub(1)))
            }
            StartsError::NotAnObject => Some(at(text.len() - text.trim_start().len())),
            // Drone names are identifiers with indices, which JSON never escapes; a name in
            // quotes can only be an object key, since every value is an array of numbers.
            StartsError::UnknownDrone { name, .. } | StartsError::BadPoint { name } => {
                let quoted = format!("\"{name}\"");
                text.find(&quoted).map(|i| i..i + quoted.len())
            }
            StartsError::Missing { .. } => None,
        }
    }
}

/// Reads `STARTS.json`: `{"drones[0]": [x, y, z], ...}`, one entry per drone (velocity 0).
pub fn parse_starts(text: &str, drone_names: &[String]) -> Result<Vec<[f64; 3]>, StartsError> {
    let value: serde_json::Value = serde_json::from_str(text).map_err(|e| {
        // serde_json ends its message with the position, which the error carries anyway.
        let message = e.to_string();
        let suffix = format!(" at line {} column {}", e.line(), e.column());
        StartsError::Json {
            line: e.line(),
            column: e.column(),
            message: message.strip_suffix(&suffix).unwrap_or(&message).to_string(),
        }
    })?;
    let serde_json::Value::Object(map) = value else {
        return Err(StartsError::NotAnObject);
    };
    for name in map.keys() {
        if !drone_names.contains(name) {
            let hint = closest_name(name, drone_names.iter().map(String::as_str)).map(str::to_string);
            return Err(StartsError::UnknownDrone {
                name: name.clone(),
                hint,
            });
        }
    }
    drone_names
        .iter()
        .map(|name| {
            let v = map
                .get(name)
                .ok_or_else(|| StartsError::Missing { name: name.clone() })?;
            let bad = || StartsError::BadPoint { name: name.clone() };
            let arr = v.as_array().filter(|a| a.len() == 3).ok_or_else(bad)?;
            let mut p = [0.0; 3];
            for (slot, x) in p.iter_mut().zip(arr) {
                *slot = x.as_f64().filter(|f| f.is_finite()).ok_or_else(bad)?;
            }
            Ok(p)
        })
        .collect()
}

/// Where the start positions come from.
#[derive(Clone, Debug, PartialEq)]
pub enum Starts {
    /// Given explicitly, one per drone in declaration order.
    Given(Vec<[f64; 3]>),
    /// Drawn by `stlc_runtime::optimize::random_starts` with this seed.
    Random(u64),
    /// The `start` declared for every drone in the mission.
    Declared,
}

/// Why `stlc plan` could not produce a plan at all.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlanningError {
    /// The planner failed (infeasible limits, solver errors, budgets).
    #[error(transparent)]
    Planner(#[from] PlanError),
    /// A drone (by name) without a declared start, and no starts file or seed.
    #[error("drone `{0}` has no declared `start`: give --starts FILE or --random-starts SEED")]
    NoDeclaredStart(String),
    /// Given starts break a predicate the specification requires at t = 0.
    #[error("the start{} of {} violate{} what the specification requires at t = 0", if drones.len() > 1 { "s" } else { "" }, drones.join(" and "), if drones.len() > 1 { "" } else { "s" })]
    StartViolatesSpec {
        /// The drones the violated predicate reads, by name.
        drones: Vec<String>,
        /// The predicate.
        span: Span,
        /// Its robustness at the starts (≤ 0).
        value: f64,
    },
}

/// The mission's parameters as JSON (`PLAN.json`'s `params`).
pub(crate) fn params_json(mission: &Mission) -> serde_json::Value {
    let mut map = serde_json::Map::new();
    for p in &mission.params {
        let v = match p.value {
            Value::Int(i) => serde_json::json!(i),
            Value::Real(r, _) => serde_json::json!(r),
            Value::Bool(b) => serde_json::json!(b),
        };
        map.insert(p.name.clone(), v);
    }
    serde_json::Value::Object(map)
}

/// The plan's `mission_hash`: [`stlc_runtime::plan::mission_hash`] of the elaborated mission
/// as `stlc check --emit ast` prints it, without the `// --set` markers, so that a parameter
/// given on the command line and the same value written in the file hash alike.
pub fn mission_hash(mission: &Mission) -> String {
    let text = crate::check::print_mission(mission);
    let unmarked: String = text
        .lines()
        .map(|l| l.strip_suffix("  // --set").unwrap_or(l))
        .flat_map(|l| [l, "\n"])
        .collect();
    stlc_runtime::plan::mission_hash(&unmarked)
}

/// Resolves the start positions of every drone and checks them against what the specification
/// requires at t = 0 (drones start at rest). Random starts are drawn to meet what the
/// certificate requires there ([`InitialConditions::for_certificate`]): inside the boxes its
/// single-axis position predicates allow, and passing the rest.
pub fn start_positions(
    compiled: &Compiled,
    mission: &Mission,
    starts: &Starts,
) -> Result<Vec<[f64; 3]>, PlanningError> {
    let init = InitialConditions::of(mission);
    let positions = match starts {
        Starts::Given(v) => v.clone(),
        Starts::Random(seed) => {
            // Drawn for the certificate, not only for φ: a start φ allows but φ_s does not
            // (the left side of `a until[0, T] b` false at t = 0) can never be certified.
            let strict = InitialConditions::for_certificate(mission);
            let options = StartOptions {
                within: strict.start_boxes(mission),
                ..StartOptions::default()
            };
            random_starts_where(&compiled.info, *seed, &options, |placed, p| strict.admits(placed, p))?
        }
        Starts::Declared => mission
            .drones
            .iter()
            .map(|d| d.start.ok_or_else(|| PlanningError::NoDeclaredStart(d.name.clone())))
            .collect::<Result<_, _>>()?,
    };
    if let Some(v) = init.violation(&positions) {
        return Err(PlanningError::StartViolatesSpec {
            drones: v
                .literal
                .drones()
                .iter()
                .map(|&d| mission.drones[d].name.clone())
                .collect(),
            span: v.literal.span,
            value: v.value,
        });
    }
    Ok(positions)
}

/// Plans the mission with the reference evaluator; the plan carries the mission's parameters.
pub fn plan(
    compiled: &Compiled,
    mission: &Mission,
    starts: &[[f64; 3]],
    options: PlannerOptions,
) -> Result<Plan, PlanningError> {
    plan_with(compiled, mission, starts, options, &Control::new())
}

/// [`plan`] with a caller's [`Control`]: cancel it (Ctrl-C) to get the best plan so far, read it
/// for progress.
pub fn plan_with(
    compiled: &Compiled,
    mission: &Mission,
    starts: &[[f64; 3]],
    options: PlannerOptions,
    control: &Control,
) -> Result<Plan, PlanningError> {
    plan_guided(compiled, mission, starts, None, options, control)
}

/// [`plan_with`] warm-started from `guess`, a plan of any mission with the same drone names
/// (`stlc plan --guess`): its trajectories, sampled at this mission's waypoint times, are the
/// first start's initial guess.
pub fn plan_guided(
    compiled: &Compiled,
    mission: &Mission,
    starts: &[[f64; 3]],
    guess: Option<&Plan>,
    options: PlannerOptions,
    control: &Control,
) -> Result<Plan, PlanningError> {
    let spec = Evaluator::new(compiled);
    let planner = Planner::new(spec, options)?;
    let init: Vec<InitialState> = starts.iter().map(|p| InitialState::at_rest(*p)).collect();
    let x = guess.map(|g| planner.guess_from_plan(g)).transpose()?;
    let mut plan = planner.plan_with(&init, x.as_deref(), control)?;
    plan.params = params_json(mission);
    plan.mission_hash = Some(mission_hash(mission));
    Ok(plan)
}

/// Where the plan's exact ρ(φ_s) is decided: the conjunct, predicate, drones and time that fail
/// when the plan is not certified. `None` if the plan does not fit the mission.
pub fn failure(compiled: &Compiled, plan: &Plan, sources: Option<&SourceMap>) -> Option<Attribution> {
    let info = &compiled.info;
    let layout = Layout::from_mission(info).ok()?;
    let init: Vec<InitialState> = plan
        .drones
        .iter()
        .map(|d| InitialState {
            pos: d.start,
            vel: d.start_velocity,
        })
        .collect();
    let map = SplineMap::new(layout);
    let mut pos = vec![0.0; map.output_len()];
    let mut vel = vec![0.0; if info.uses_velocity { map.output_len() } else { 0 }];
    let v = info.uses_velocity.then_some(&mut vel[..]);
    map.apply(&plan.decision, &init, &mut pos, v, None).ok()?;
    let mut ev = Evaluator::new(compiled);
    let mut a = ev
        .strict_attribution_on(Samples { pos: &pos, vel: &vel }, info.samples())
        .ok()?;
    if let Some(src) = sources {
        a.resolve(src);
    }
    Some(a)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names() -> Vec<String> {
        vec!["drones[0]".into(), "drones[1]".into()]
    }

    #[test]
    fn starts_files_are_read_and_checked() {
        let ok = parse_starts(r#"{"drones[1]": [1, 2, 3], "drones[0]": [0.5, -1, 1.5]}"#, &names()).unwrap();
        assert_eq!(ok, vec![[0.5, -1.0, 1.5], [1.0, 2.0, 3.0]]);
        assert!(matches!(
            parse_starts("[1, 2]", &names()),
            Err(StartsError::NotAnObject)
        ));
        let text = "{\n  \"drones[0]\": [1, 2,\n";
        let err = parse_starts(text, &names()).unwrap_err();
        assert!(matches!(err, StartsError::Json { line: 3, .. }), "{err:?}");
        assert!(!err.to_string().contains("at line"), "{err}");
        assert_eq!(err.locate(text), Some(text.len()..text.len()));
        // A string cut off after a multi-byte character: the error's column is inside it.
        let text = "{\"\u{e9}";
        let err = parse_starts(text, &names()).unwrap_err();
        assert_eq!(err.locate(text).map(|r| &text[r]), Some("\u{e9}"));
        let text = "{\"drones[0]\": [1, 2, x]}";
        let err = parse_starts(text, &names()).unwrap_err();
        assert_eq!(err.code(), "starts-invalid-json");
        assert_eq!(err.locate(text).map(|r| &text[r]), Some("x"));
        let text = r#"{"drones[0]": [0, 0, 1], "drone[1]": [0, 0, 1]}"#;
        let err = parse_starts(text, &names()).unwrap_err();
        assert_eq!(err.locate(text).map(|r| &text[r]), Some("\"drone[1]\""));
        assert_eq!(
            parse_starts(text, &names()),
            Err(StartsError::UnknownDrone {
                name: "drone[1]".into(),
                hint: Some("drones[1]".into())
            })
        );
        assert_eq!(
            parse_starts(r#"{"drones[0]": [0, 0, 1]}"#, &names()),
            Err(StartsError::Missing {
                name: "drones[1]".into()
            })
        );
        assert_eq!(
            parse_starts(r#"{"drones[0]": [0, 0], "drones[1]": [0, 0, 1]}"#, &names()),
            Err(StartsError::BadPoint {
                name: "drones[0]".into()
            })
        );
        assert_eq!(
            parse_starts(r#"{"drones[0]": [0, "a", 1], "drones[1]": [0, 0, 1]}"#, &names()),
            Err(StartsError::BadPoint {
                name: "drones[0]".into()
            })
        );
    }
}
