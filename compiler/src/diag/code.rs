//! The registry of diagnostic codes: every kind of problem stlc reports, in one enum.
//!
//! A code is the stable, machine-readable half of a diagnostic: it is printed as
//! `error[code]`, serialised as `"code"` by `--message-format json`, matched by tests and
//! listed in the language reference (docs/language.md §11, tested against [`Code::ALL`]). The
//! kebab-case spelling of each variant is written next to it, so a grep for a code finds its
//! definition; the variants are grouped by the stage (and, in the checker, the module) that
//! owns the rule.

use serde::{Serialize, Serializer};
use std::fmt;

macro_rules! codes {
    ($( $(#[$attr:meta])* $variant:ident = $name:literal, )*) => {
        /// The kind of a [`Diagnostic`](super::Diagnostic); its `Display` is the stable
        /// kebab-case name (`Code::WrongType` prints `wrong-type`).
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        #[non_exhaustive]
        pub enum Code {
            $( $(#[$attr])* $variant, )*
        }

        impl Code {
            /// Every code, in declaration order (grouped by the stage that reports it).
            pub const ALL: &'static [Code] = &[$(Code::$variant),*];

            /// The stable kebab-case name, as shown in `error[...]` and in JSON output.
            pub const fn as_str(self) -> &'static str {
                match self {
                    $(Code::$variant => $name,)*
                }
            }
        }
    };
}

codes! {
    // ---- syntax: the lexer and the parser
    /// A character outside the language (`≤`, `∧`, `"`); the help gives the ASCII spelling.
    InvalidCharacter = "invalid-character",
    /// A number literal too large for a 64-bit float (`1e999`).
    InvalidNumber = "invalid-number",
    /// A `/*` block comment without its `*/`.
    UnterminatedComment = "unterminated-comment",
    /// An expression more than 200 levels deep, or more than 200 open brackets.
    NestingTooDeep = "nesting-too-deep",
    /// A syntax error: a token the grammar does not allow here.
    UnexpectedToken = "unexpected-token",
    /// The file ends in the middle of an item.
    UnexpectedEof = "unexpected-eof",
    /// Input left over where the file should end.
    ExtraToken = "extra-token",
    /// The parser rejected a token the lexer produced: a bug in stlc.
    InternalError = "internal-error",

    // ---- driver: reading the file
    /// A mission file that is not valid UTF-8.
    InvalidUtf8 = "invalid-utf8",

    // ---- check::modules: items, names and imports
    /// `use` of a non-`std` module, of an unknown `std` module, or a path of more than three segments.
    UnknownModule = "unknown-module",
    /// A name not in scope, or `use std::M::T` where `M` has no template `T`.
    UnknownName = "unknown-name",
    /// An item where it is not allowed: a `fleet`, `plan`, `spec` or `mission` in a module.
    MisplacedItem = "misplaced-item",
    /// A `use` path written like a file path: `..`, `.`, a leading `/` or `::`, or `/` between
    /// segments.
    InvalidModulePath = "invalid-module-path",
    /// A local module whose file resolves (through a symbolic link) outside the folder it was
    /// found in.
    ModuleOutsideSearchPath = "module-outside-search-path",
    /// Local modules that import each other in a cycle.
    ModuleCycle = "module-cycle",
    /// A second `mission`, `world`, `plan` or `spec`.
    DuplicateItem = "duplicate-item",
    /// No `world`, no `spec`, or no drones.
    MissingItem = "missing-item",
    /// Two declarations of one name, or a quantifier binding one variable twice.
    DuplicateName = "duplicate-name",
    /// A declaration named like a built-in (`box`, `ball`, `polytope`, `dist`, `sound`, `lse`).
    ReservedName = "reserved-name",
    /// A declaration whose value depends on itself.
    CyclicDefinition = "cyclic-definition",
    /// (warning) A declaration of the mission file that the specification never reaches.
    UnusedDeclaration = "unused-declaration",

    // ---- check::params: parameters and `--set` overrides
    /// `--set NAME=...` where the mission declares no parameter `NAME`.
    UnknownParameter = "unknown-parameter",
    /// A `--set` value that cannot be read, or does not fit the parameter's declared type.
    InvalidOverride = "invalid-override",
    /// An unknown parameter or template-parameter type.
    UnknownType = "unknown-type",

    // ---- check::declarations: world, regions, fleets and groups
    /// A fleet size below 1.
    EmptyFleet = "empty-fleet",
    /// More drones in the mission than stlc plans (1024).
    FleetTooLarge = "fleet-too-large",
    /// A fleet without `vmax` or `amax`.
    MissingProperty = "missing-property",
    /// A fleet property other than `vmax`, `amax`, `start`, or an unknown plan setting.
    UnknownProperty = "unknown-property",
    /// A `vmax` or `amax` that is not positive, or a negative `dist` bound.
    InvalidBound = "invalid-bound",
    /// `speed`/`accel` written with `=` instead of `<=`, or another fleet property with `<=`.
    PropertyRelation = "property-relation",
    /// A fleet `altitude` outside the world's z range, or a declared start off it.
    InvalidAltitude = "invalid-altitude",
    /// `minimize` with something other than `effort` or `distance` (optionally `W * ...`).
    UnknownCost = "unknown-cost",
    /// A region that does not overlap the world box.
    RegionOutsideWorld = "region-outside-world",
    /// A region array or set declared with no regions.
    EmptyRegionSet = "empty-region-set",

    // ---- check::plan: plan settings
    /// A plan setting given twice.
    DuplicateProperty = "duplicate-property",
    /// A plan setting outside its choices, a non-positive time, or a sharpness k outside (0, 10000].
    InvalidSetting = "invalid-setting",
    /// The plan's sample grid breaks the runtime's rule (`SampleGrid::new`): a `sample_period`
    /// that does not divide `waypoint_period` or too many samples per period, a `horizon` that
    /// is not a whole number of waypoint periods or too many of them. Also reported by the
    /// compile pass for a mission built through the library API.
    InvalidSampleGrid = "invalid-sample-grid",
    /// (warning) `guarantee = samples`: the mission is planned and certified at the samples
    /// only, without strictification; no continuous-time guarantee holds.
    SampledGuarantee = "sampled-guarantee",
    /// A plan (given, or as long as the formula needs) with more segments or samples per
    /// drone than the limits allow (`--limit segments=…`, `--limit samples=…`), or a plan file
    /// that `stlc export` or `stlc fly` would sample to more than `--limit samples`.
    PlanTooLong = "plan-too-long",

    // ---- check::expr: expressions, units, intervals and predicates
    /// A unit the compiler cannot read (`m/s^5`).
    UnknownUnit = "unknown-unit",
    /// Incompatible dimensions: in `+`, `-` or a comparison, or where a setting, bound or
    /// interval expects a particular unit.
    UnitMismatch = "unit-mismatch",
    /// A value of the wrong kind for where it is used.
    WrongType = "wrong-type",
    /// Dividing by a literal or computed zero.
    DivisionByZero = "division-by-zero",
    /// Arithmetic on constants whose result is not a finite number (`1e308 * 10`).
    NonFiniteValue = "non-finite-value",
    /// A product or quotient of signals, or a constant divided by a signal.
    NonlinearSignal = "nonlinear-signal",
    /// `==` or `!=` on a signal or distance.
    EqualityOnSignal = "equality-on-signal",
    /// A drone signal other than `x y z vx vy vz pos vel`, or a field on a value without fields.
    UnknownField = "unknown-field",
    /// `drones[i]` with `i` outside the fleet or group.
    IndexOutOfRange = "index-out-of-range",
    /// More elaborated formula nodes, or quantifier cases, than the compiler accepts.
    FormulaTooLarge = "formula-too-large",
    /// An interval bound that is not finite.
    UnboundedInterval = "unbounded-interval",
    /// An interval starting before 0.
    NegativeInterval = "negative-interval",
    /// An interval whose upper bound is below its lower bound.
    InvertedInterval = "inverted-interval",
    /// A singleton interval `[a, a]`.
    EmptyInterval = "empty-interval",

    // ---- check::builtins, check::shapes: calls and the region built-ins
    /// Calling something that is not a template or a built-in.
    NotCallable = "not-callable",
    /// An argument name a built-in or a template does not have.
    UnknownArgument = "unknown-argument",
    /// A named argument given twice.
    DuplicateArgument = "duplicate-argument",
    /// An incomplete `box` or `ball`, an empty `polytope()`, or an unset template parameter.
    MissingArgument = "missing-argument",
    /// A wrong number or form of arguments to a template or a built-in.
    WrongArity = "wrong-arity",
    /// A `[lo, hi]` range with `hi < lo`, a negative half-width, or a box corner `hi` below `lo`.
    InvertedRange = "inverted-range",
    /// A region with no volume (no area, for one unbounded in z): a box with zero extent on an
    /// axis, a ball or cylinder whose radius is not positive, a zero height, a prism with
    /// fewer than 3 distinct points or all of them on a line.
    EmptyRegion = "empty-region",
    /// A prism whose points are not a convex polygon (a reflex vertex, or an outline that
    /// crosses itself).
    NonConvexPolygon = "non-convex-polygon",
    /// `dist(d, d)`: a drone's distance to itself.
    SelfDistance = "self-distance",

    // ---- check::feasibility: what the world, the fleet's bounds and the starts allow
    /// A predicate no trajectory in the world and within the fleet's bounds can satisfy
    /// (`dist(d, p) <= 0`, `d.vx >= 2` with `vmax = 1 m/s`): an error when the specification
    /// needs it, a warning when an alternative remains.
    NeverHolds = "never-holds",
    /// (warning) A predicate every trajectory in the world and within the fleet's bounds
    /// satisfies (`d.z >= -1` in a world from z = 0).
    AlwaysHolds = "always-holds",
    /// A start (declared, from a starts file, or drawn at random) that violates what the
    /// specification requires at t = 0; a warning for velocity predicates at t = 0, where
    /// planned drones are at rest.
    StartViolatesSpec = "start-violates-spec",

    // ---- check::templates: `def` expansion
    /// A template that expands into itself, or expansions nested too deeply.
    RecursiveTemplate = "recursive-template",

    // ---- passes: intervals on the sample grid, lowering, horizon, strictification
    /// An interval that contains no sample time.
    IntervalWithoutSamples = "interval-without-samples",
    /// An interval too long to sample (more than 10^9 samples).
    IntervalTooLong = "interval-too-long",
    /// (warning) An interval end off the sample grid; the window keeps the samples inside.
    MisalignedInterval = "misaligned-interval",
    /// A predicate naming a drone the mission does not have (a bug in elaboration, or a
    /// mission built through the library API).
    UnknownDroneIndex = "unknown-drone-index",
    /// A polytope row with a zero or non-finite normal.
    DegeneratePolytope = "degenerate-polytope",
    /// A specification that folds to `true`.
    VacuousFormula = "vacuous-formula",
    /// A specification that folds to `false`.
    UnsatisfiableFormula = "unsatisfiable-formula",
    /// A formula whose horizon is longer than the plan.
    HorizonExceedsPlan = "horizon-exceeds-plan",
    /// An interval that strictification shrinks to nothing.
    EmptyAfterStrictification = "empty-after-strictification",

    // ---- the command line: files, flags, and the inputs besides the mission
    /// An input file (mission, trace, starts) that cannot be read. Exit code 2.
    CannotRead = "cannot-read",
    /// An output file that cannot be written, found before any work starts. Exit code 2.
    CannotWrite = "cannot-write",
    /// Bad or conflicting flags, or nothing to do. Exit code 2.
    InvalidUsage = "invalid-usage",
    /// An empty trace file.
    TraceEmpty = "trace-empty",
    /// A trace whose first column is not `t`.
    TraceFirstColumn = "trace-first-column",
    /// A trace column for a drone the mission does not have.
    TraceUnknownDrone = "trace-unknown-drone",
    /// A trace column other than `t`, `<drone>.x|y|z` and `<drone>.vx|vy|vz`.
    TraceUnknownColumn = "trace-unknown-column",
    /// A trace column given twice.
    TraceDuplicateColumn = "trace-duplicate-column",
    /// A trace without a position column of some drone, or with only some velocity columns.
    TraceMissingColumn = "trace-missing-column",
    /// A trace row with more or fewer fields than the header.
    TraceFieldCount = "trace-field-count",
    /// A trace field that is not a number.
    TraceBadNumber = "trace-bad-number",
    /// A trace field that is NaN or infinite.
    TraceNotFinite = "trace-not-finite",
    /// A trace row whose time is not its index times the mission's sample period.
    TraceTimeStep = "trace-time-step",
    /// A trace with a header and no rows.
    TraceNoRows = "trace-no-rows",
    /// A trace read with a sample period that is not positive (a bug: checked missions have one).
    TraceSamplePeriod = "trace-sample-period",
    /// A trace shorter than the formula's horizon.
    TraceTooShort = "trace-too-short",
    /// A trace with more data rows than `--limit trace-rows` allows.
    TraceTooLong = "trace-too-long",
    /// A trace without velocity columns for a mission that reads velocities.
    TraceMissingVelocity = "trace-missing-velocity",
    /// A starts file that is not valid JSON.
    StartsInvalidJson = "starts-invalid-json",
    /// A starts file that is not a JSON object.
    StartsNotAnObject = "starts-not-an-object",
    /// A start for a drone the mission does not have.
    StartsUnknownDrone = "starts-unknown-drone",
    /// A starts file without a start for some drone.
    StartsMissingDrone = "starts-missing-drone",
    /// A start that is not an array of three finite numbers.
    StartsBadPoint = "starts-bad-point",
    /// `stlc plan` with neither `--starts`, `--random-starts` nor a declared `start`.
    NoStart = "no-start",
    /// A start position outside the world box (a fleet's `start`, or a start given to
    /// `stlc plan`).
    StartOutsideWorld = "start-outside-world",
    /// The planner could not produce a plan at all (infeasible constraints, solver failure).
    PlanningFailed = "planning-failed",
    /// Planning or evaluating would hold more memory than `--limit memory` allows (estimated
    /// from the formula, the plan, the trace and the number of starts, before allocating).
    MemoryLimit = "memory-limit",
    /// A checked mission the code generator cannot write (a bug in stlc).
    CodegenFailed = "codegen-failed",
    /// A checked mission and a parsed trace the evaluator cannot evaluate (a bug in stlc).
    EvalFailed = "eval-failed",
    /// A plan file that is not a valid plan (syntax, schema, shape, or a failed check).
    PlanFile = "plan-file",
    /// A plan that cannot be exported or flown as asked (it does not fit the trajectory
    /// memory, a timeline option is out of range).
    ExportFailed = "export-failed",
    /// The mission file does not match the plan (another name or hash, or errors with the
    /// plan's parameters).
    PlanMissionMismatch = "plan-mission-mismatch",
    /// A plan the dense-time verifier cannot check against its mission (pieces that do not line
    /// up, a plan shorter than the formula's continuous-time horizon, another fleet).
    VerifyFailed = "verify-failed",
    /// `stlc render` could not draw a plan.
    RenderFailed = "render-failed",
    /// The flight simulator could not fly a plan.
    SimulationFailed = "simulation-failed",
    /// A live flight that could not start or did not complete (every drone was landed).
    FlightFailed = "flight-failed",
}

impl fmt::Display for Code {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl Serialize for Code {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

/// Lets tests and tools compare a code with its name: `d.code == "wrong-type"`.
impl PartialEq<&str> for Code {
    fn eq(&self, other: &&str) -> bool {
        self.as_str() == *other
    }
}

#[cfg(test)]
mod tests {
    use super::Code;
    use std::collections::HashSet;

    #[test]
    fn names_are_unique_kebab_case() {
        let mut seen = HashSet::new();
        for c in Code::ALL {
            let name = c.as_str();
            assert!(seen.insert(name), "{name} is listed twice");
            assert!(
                !name.is_empty()
                    && !name.starts_with('-')
                    && !name.ends_with('-')
                    && !name.contains("--")
                    && name
                        .chars()
                        .all(|ch| ch.is_ascii_lowercase() || ch.is_ascii_digit() || ch == '-'),
                "{name} is not kebab-case"
            );
            assert_eq!(c.to_string(), name);
            // The name is the variant's own name in kebab case (`WrongType` is `wrong-type`).
            let mut kebab = String::new();
            for (i, ch) in format!("{c:?}").chars().enumerate() {
                if ch.is_ascii_uppercase() && i > 0 {
                    kebab.push('-');
                }
                kebab.push(ch.to_ascii_lowercase());
            }
            assert_eq!(kebab, name, "variant {c:?}");
            assert_eq!(serde_json::to_string(c).unwrap(), format!("\"{name}\""));
        }
    }
}
