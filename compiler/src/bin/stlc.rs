//! `stlc`: check, analyse, evaluate, plan and compile Fly-by-Logic missions.
//!
//! The file reads top to bottom: the command line (clap), [`Outcome`] (the exit codes every
//! subcommand shares), [`Reporter`] (every message, as text or JSON), [`Destination`] (output
//! files, checked before the work and written atomically), then one `cmd_*` function per
//! subcommand. A new subcommand adds a `Command` variant, a line in `run` and its `cmd_*`,
//! returns an [`Outcome`] and reports through the [`Reporter`].

use clap::error::{ContextKind, ContextValue, ErrorKind};
use clap::{Args, CommandFactory, FromArgMatches, Parser, Subcommand, ValueEnum};
#[path = "stlc/verification.rs"]
mod verification;

use std::ffi::OsString;

/// `println!` that ignores a closed stdout (for `export` and `fly`).
macro_rules! outln {
    ($($arg:tt)*) => {{
        let _ = writeln!(std::io::stdout().lock(), $($arg)*);
    }};
}
// `stlc export` and `stlc fly`, after the macro they use.
#[path = "stlc/flight.rs"]
mod flight;
#[cfg(feature = "crazyflie")]
#[path = "stlc/live.rs"]
mod live;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use stlc::check::Override;
use stlc::diag::{Code, Diagnostic};
use stlc::driver::{self, Frontend};
use stlc::limits::{self, Bytes, Limits};
use stlc::output::OutputFile;
use stlc::source::{SourceMap, Span};

#[derive(Parser, Debug)]
#[command(
    name = "stlc",
    version,
    about = "Compiler and planner for Fly-by-Logic drone missions (Signal Temporal Logic)",
    long_about = "Checks .fbl missions, prints their elaborated formula, evaluates recorded \
                  trajectories against them and plans fleet trajectories that satisfy them.",
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true,
    // A bare `stlc` shows the subcommands, not only "required argument <FILE>".
    arg_required_else_help = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Mission file to compile (`stlc FILE --emit ...`).
    #[arg(required = true)]
    file: Option<PathBuf>,
    #[command(flatten)]
    common: Common,
    #[command(flatten)]
    emit: EmitArgs,
}

#[derive(Args, Debug, Clone)]
struct Common {
    /// Override a mission parameter, e.g. `--set D=16` or `--set delta=0.2m` (repeatable; when
    /// a parameter is set twice, the last value wins).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_override, global = true)]
    set: Vec<Override>,
    /// A folder of local modules (`use arena`, `use lib::arena`), searched after the mission
    /// file's own folder (repeatable, searched in order). Modules never resolve outside these
    /// folders.
    #[arg(short = 'I', long = "include", value_name = "DIR", global = true)]
    include: Vec<PathBuf>,
    /// How to print diagnostics and errors: rustc-style text on stderr, or one JSON object per
    /// line on stderr.
    #[arg(long, value_enum, default_value_t = MessageFormat::Human, global = true)]
    message_format: MessageFormat,
    /// When to colour human-readable diagnostics.
    #[arg(long, value_enum, default_value_t = ColorChoice::Auto, global = true)]
    color: ColorChoice,
    /// Change a resource limit: `samples`, `segments`, `nodes`, `trace-rows` or `memory`, e.g.
    /// `--limit samples=2e7` or `--limit memory=16GiB` (repeatable; the README's "Limits"
    /// lists the defaults).
    #[arg(long = "limit", value_name = "NAME=VALUE", value_parser = parse_limit, global = true)]
    limit: Vec<String>,
}

impl Common {
    /// The limits after every `--limit`, in order (each was validated when parsed).
    fn limits(&self) -> Limits {
        let mut limits = Limits::default();
        for l in &self.limit {
            let _ = limits.set(l);
        }
        limits
    }
}

#[derive(Args, Debug, Clone, Default)]
struct EmitArgs {
    /// Print a stage of the compilation: the elaborated formula (`ast`), the STL IR of φ and of
    /// its strictification φ_s (`ir`), or the generated Rust module (`rust`).
    #[arg(long, value_enum)]
    emit: Option<Emit>,
    /// Write the output (the emitted stage, or `check`'s summary) to this file instead of
    /// stdout (`-` for stdout). Checked before any work; written atomically.
    #[arg(short = 'o', long = "output", value_name = "OUT")]
    output: Option<PathBuf>,
    /// With `--emit ir`: print the IR as JSON (keys `version`, `files`, `phi`, `phi_s`,
    /// `strict_origin`), the form tools and `serde` read back.
    #[arg(long, requires = "emit")]
    json: bool,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Check a mission: syntax, names, types, units, intervals; print a summary.
    Check {
        /// The mission file.
        file: PathBuf,
        #[command(flatten)]
        emit: EmitArgs,
    },
    /// Evaluate a recorded or simulated trajectory (CSV trace) against a mission.
    ///
    /// Trace format: header `t,<drone>.x,<drone>.y,<drone>.z,...` with every drone as the
    /// checker names it (e.g. `drones[0].x`), optional `<drone>.vx,.vy,.vz` columns, one row per
    /// sample at exactly the mission's sample period from t = 0, at least max(hrz(φ), hrz(φ_s)) + 1
    /// samples (`stlc check` prints both horizons; a trace as long as the plan always suffices).
    /// Exit 0 when the trace satisfies the mission (ρ(φ) > 0), 3 when it was evaluated and
    /// violates it, 1 on errors in the mission or the trace.
    Eval {
        /// The mission file.
        file: PathBuf,
        /// The trace to evaluate.
        #[arg(long, value_name = "TRACE.csv")]
        trace: PathBuf,
        /// Print the report as JSON (keys `robustness`, `strict_robustness`, `smooth_robustness`,
        /// `smooth_bound`, `satisfied`, `certified`, `critical`, ...).
        #[arg(long)]
        json: bool,
    },
    /// Plan trajectories that satisfy the mission.
    ///
    /// The search: every drone is first routed from the formula (regions to reach, hold and
    /// avoid, their windows, `until` orderings and either-or choices; A* around the avoided
    /// boxes), then SQP maximises the smooth robustness of the strictified formula. A plan is
    /// certified when its exact strict robustness ρ(φ_s) is positive: then it satisfies the
    /// mission in continuous time. --multistart runs distinct routes in parallel, --retries
    /// more starts after them, --time-budget bounds it all; Ctrl-C stops the search and keeps
    /// the best plan so far.
    ///
    /// Starts come from --starts (a JSON object mapping drone names to [x, y, z], at rest),
    /// --random-starts SEED (uniform in the world, outside every region the mission names,
    /// pairwise at least the largest separation bound + 5 cm apart, and meeting what the
    /// specification requires at t = 0), or, when neither is given, the `start` each drone
    /// declares. Every start must satisfy what the specification requires at t = 0. Exit 0 when the plan carries the continuous-time
    /// certificate, 3 when it does not (the plan found is still written with -o), 1 when the
    /// mission or the starts have errors or no plan could be computed.
    Plan {
        /// The mission file.
        file: PathBuf,
        #[command(flatten)]
        args: PlanArgs,
    },
    /// Export a plan for Crazyflies: Crazyswarm2 CSVs, command logs (hl, stream), or a trace.
    ///
    /// Files go into --out DIR, each written atomically, with a manifest.json listing them.
    /// Command logs are JSON lines (t, drone, command, port, channel, payload hex; see
    /// docs/flight.md). Exit 1 when the plan is invalid or does not fit the firmware's limits.
    Export {
        #[command(flatten)]
        args: flight::ExportArgs,
    },
    /// Verify a plan on its pieces in dense time, independently of the planner's certificate.
    ///
    /// Exact satisfaction of φ by certified root isolation on every quintic piece (the first
    /// violating instant, the subformula and its drones when violated), a certified lower
    /// bound on the continuous-time robustness, and the margins per drone and conjunct. The
    /// mission is the file the plan records, with its parameters, unless --mission or --set
    /// say otherwise. Exit 0 when the plan satisfies the mission, 3 when it is violated or
    /// undecided, 1 when the plan or its mission cannot be used.
    Verify {
        #[command(flatten)]
        args: verification::VerifyArgs,
    },
    /// Draw a plan: --svg / --png (top and side views, robustness over time of the critical
    /// conjuncts) and --html (one offline page with an interactive 3-D view).
    Render {
        #[command(flatten)]
        args: verification::RenderArgs,
    },
    /// Fly a plan: in the simulator (--sim) or on Crazyflies (--uri DRONE=URI, needs the
    /// `crazyflie` build feature).
    ///
    /// --sim flies every drone through the same commands a real flight sends and reports the
    /// tracking error per drone and the robustness of the flown trajectories against the
    /// mission (the plan's mission file, checked against the plan's hash). Exit 3 when the
    /// flown trajectories violate the mission; 1 when the plan or its mission cannot be used
    /// or a live flight did not complete (every drone was landed).
    Fly {
        #[command(flatten)]
        args: flight::FlyArgs,
    },
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
enum PlanMode {
    Robust,
    Boolean,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
enum Emit {
    /// The elaborated formula over named drones.
    Ast,
    /// The STL IR (negation normal form, windows in samples) of φ and φ_s.
    Ir,
    /// A Rust module implementing `stlc_runtime::spec::Specification` (what `stlc::build`
    /// writes; the module is named after the file stem).
    Rust,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
enum MessageFormat {
    Human,
    Json,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
enum ColorChoice {
    Auto,
    Always,
    Never,
}

fn parse_override(s: &str) -> Result<Override, String> {
    Override::parse(s)
}

fn parse_limit(s: &str) -> Result<String, String> {
    Limits::default()
        .set(s)
        .map(|()| s.to_string())
        .map_err(|e| e.to_string())
}

// ------------------------------------------------------------------------------- exit codes

/// How a command ended: the exit codes of every `stlc` subcommand, in one place.
///
/// Scripts rely on these, so a new subcommand maps its results onto them rather than adding
/// codes: 1 means "fix your input", 2 "fix the command line or the file system", 3 "the tool
/// worked, but the answer is no". A panic exits with 101 (a bug in stlc; `main` says so).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Outcome {
    /// 0: done, and the result holds: the mission checks, the plan is certified, the trace
    /// satisfies the mission.
    Success,
    /// 1: errors in the mission or in one of its inputs (trace, starts file, plan file), or no
    /// result could be computed from them; the diagnostics are printed.
    InvalidInput,
    /// 2: a usage error (bad flags, nothing to do) or an I/O error (an input that cannot be
    /// read, an output that cannot be written).
    UsageOrIo,
    /// 3: the command ran and wrote its result, but the result does not carry the guarantee it
    /// checks: a plan without the continuous-time certificate, a trace that violates the
    /// mission.
    NotCertified,
}

impl Outcome {
    fn code(self) -> u8 {
        match self {
            Outcome::Success => 0,
            Outcome::InvalidInput => 1,
            Outcome::UsageOrIo => 2,
            Outcome::NotCertified => 3,
        }
    }
}

/// The exit-code table shown at the end of every `--help`.
const EXIT_CODES_HELP: &str = "\
Exit codes (the same for every subcommand):
  0  success: the mission checks, the plan is certified, the trace satisfies the mission
  1  errors in the mission or its inputs (trace, starts file, plan file)
  2  usage or I/O error (bad flags, unreadable input, unwritable output)
  3  result written, but not certified (plan) or not satisfied (trace)
  101  internal error: a bug in stlc (please report it with the mission)";

// --------------------------------------------------------------------------------- messages

/// Prints every message the tool produces besides its results: diagnostics of the mission,
/// and errors about files and flags, as rustc-style text or as one JSON object per line.
struct Reporter {
    format: MessageFormat,
    color: bool,
}

impl Reporter {
    fn new(common: &Common) -> Reporter {
        let color = match common.color {
            ColorChoice::Always => true,
            ColorChoice::Never => false,
            ColorChoice::Auto => {
                std::io::IsTerminal::is_terminal(&std::io::stderr()) && std::env::var_os("NO_COLOR").is_none()
            }
        };
        Reporter {
            format: common.message_format,
            color,
        }
    }

    /// Prints one diagnostic; `sources` holds the files its spans point into.
    fn emit(&self, d: &Diagnostic, sources: &SourceMap) {
        let mut err = std::io::stderr().lock();
        let _ = match self.format {
            MessageFormat::Human => write!(err, "{}", d.render(sources, self.color)),
            MessageFormat::Json => writeln!(
                err,
                "{}",
                serde_json::to_string(&d.to_json(sources)).unwrap_or_default()
            ),
        };
    }

    /// Prints `d` and returns `outcome`: the last words of a command that stops.
    fn fail(&self, outcome: Outcome, d: Diagnostic, sources: &SourceMap) -> Outcome {
        self.emit(&d, sources);
        outcome
    }

    /// An error about no particular place in any file (flags, I/O).
    fn fail_plain(&self, outcome: Outcome, code: Code, message: impl Into<String>) -> Outcome {
        self.fail(outcome, Diagnostic::error(code, message), &SourceMap::new())
    }

    /// Prints the mission's diagnostics; returns whether any was an error.
    fn frontend(&self, front: &Frontend) -> bool {
        for d in front.diagnostics.iter() {
            self.emit(d, &front.sources);
        }
        let errors = front.diagnostics.error_count();
        if errors > 0 && self.format == MessageFormat::Human {
            let _ = writeln!(
                std::io::stderr().lock(),
                "error: could not check `{}` due to {errors} previous error{}",
                front.sources.name(front.file),
                if errors == 1 { "" } else { "s" }
            );
        }
        errors > 0
    }
}

// ---------------------------------------------------------------------------------- outputs

/// Where a result goes: stdout, or a file checked before the work starts.
enum Destination {
    Stdout,
    File(OutputFile),
}

impl Destination {
    /// `None` and `-` are stdout; a file must be writable now, or the command stops with 2
    /// before doing any work.
    fn check(path: Option<&Path>, reporter: &Reporter) -> Result<Destination, Outcome> {
        match path {
            None => Ok(Destination::Stdout),
            Some(p) if p.as_os_str() == "-" => Ok(Destination::Stdout),
            Some(p) => OutputFile::check(p)
                .map(Destination::File)
                .map_err(|e| reporter.fail_plain(Outcome::UsageOrIo, Code::CannotWrite, e.to_string())),
        }
    }

    fn is_stdout(&self) -> bool {
        matches!(self, Destination::Stdout)
    }

    fn write(&self, text: &str, reporter: &Reporter) -> Outcome {
        match self {
            Destination::File(file) => match file.write(text.as_bytes()) {
                Ok(()) => Outcome::Success,
                Err(e) => reporter.fail_plain(Outcome::UsageOrIo, Code::CannotWrite, e.to_string()),
            },
            Destination::Stdout => {
                let mut out = std::io::stdout().lock();
                match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
                    Ok(()) => Outcome::Success,
                    // A closed pipe (`stlc check x | head`) is not worth a message.
                    Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Outcome::UsageOrIo,
                    Err(e) => reporter.fail_plain(
                        Outcome::UsageOrIo,
                        Code::CannotWrite,
                        format!("cannot write to stdout: {e}"),
                    ),
                }
            }
        }
    }
}

// ------------------------------------------------------------------------------------- main

fn main() -> ExitCode {
    // `stlc --version` is what scripts call to probe the tool: answer it before building the
    // command line or the compiler thread, so that it costs little more than starting a process.
    if let Some(code) = version_fast_path() {
        return code;
    }
    // Deeply nested missions are rejected by the parser, but templates and quantifiers can
    // still build deep trees; a large stack keeps every pass comfortable. The main thread,
    // which would only wait for it, shows the planner's progress meanwhile: no thread is
    // started for that.
    let (to_main, watches) = std::sync::mpsc::channel();
    let child = std::thread::Builder::new()
        .stack_size(256 << 20)
        .spawn(move || run(&to_main));
    if child.is_ok() {
        // Returns once the compiler thread has dropped its sender: returned or panicked.
        show_progress(&watches);
    }
    match child.map(|h| h.join()) {
        Ok(Ok(outcome)) => ExitCode::from(outcome.code()),
        Ok(Err(_)) => {
            eprintln!("error: internal compiler error (a panic); please report this with the mission that caused it");
            ExitCode::from(101)
        }
        Err(e) => {
            eprintln!("error: cannot start the compiler thread: {e}");
            ExitCode::from(Outcome::UsageOrIo.code())
        }
    }
}

/// `stlc --version` / `stlc -V` alone: clap's exact output (`stlc X.Y.Z`), without clap.
fn version_fast_path() -> Option<ExitCode> {
    let mut args = std::env::args_os().skip(1);
    let (Some(flag), None) = (args.next(), args.next()) else {
        return None;
    };
    if flag != "--version" && flag != "-V" {
        return None;
    }
    let mut out = std::io::stdout().lock();
    let written = writeln!(out, "stlc {}", env!("CARGO_PKG_VERSION")).and_then(|()| out.flush());
    Some(match written {
        Ok(()) => ExitCode::SUCCESS,
        Err(_) => ExitCode::from(Outcome::UsageOrIo.code()),
    })
}

/// The clap command, with the exit-code table on every (sub)command's help.
fn cli_command() -> clap::Command {
    Cli::command()
        .after_help(EXIT_CODES_HELP)
        .mut_subcommands(|s| s.after_help(EXIT_CODES_HELP))
}

fn run(progress: &std::sync::mpsc::Sender<Watch>) -> Outcome {
    let args: Vec<OsString> = std::env::args_os().collect();
    let cli = match parse_one_subcommand(&args) {
        Some(c) => c,
        None => match parse_full(&args) {
            Ok(c) => c,
            Err(o) => return o,
        },
    };
    let common = cli.common.clone();
    let reporter = Reporter::new(&common);
    match cli.command {
        Some(Command::Check { file, emit }) => cmd_check(&file, &common, &reporter, &emit, true),
        Some(Command::Eval { file, trace, json }) => cmd_eval(&file, &trace, json, &common, &reporter),
        Some(Command::Plan { file, args }) => cmd_plan(&file, &args, &common, &reporter, progress),
        Some(Command::Export { args }) => flight::cmd_export(&args, &common.limits(), &reporter),
        Some(Command::Fly { args }) => match check_include(&common.include, &reporter) {
            Ok(()) => flight::cmd_fly(&args, &common.include, &common.limits(), &reporter),
            Err(o) => o,
        },
        Some(Command::Verify { args }) => match check_include(&common.include, &reporter) {
            Ok(()) => verification::cmd_verify(&args, &common, &reporter),
            Err(o) => o,
        },
        Some(Command::Render { args }) => match check_include(&common.include, &reporter) {
            Ok(()) => verification::cmd_render(&args, &common, &reporter),
            Err(o) => o,
        },
        None => {
            let Some(file) = cli.file else {
                return reporter.fail_plain(
                    Outcome::UsageOrIo,
                    Code::InvalidUsage,
                    "no mission file given (try `stlc --help`)",
                );
            };
            if cli.emit.emit.is_none() {
                return reporter.fail_plain(
                    Outcome::UsageOrIo,
                    Code::InvalidUsage,
                    format!(
                        "nothing to do: give `--emit ast`, or use a subcommand such as `stlc check {}`",
                        file.display()
                    ),
                );
            }
            cmd_check(&file, &common, &reporter, &cli.emit, false)
        }
    }
}

/// The whole command line through the whole clap command; errors, `--help` and suggestions
/// for misspelt subcommands are printed here.
fn parse_full(args: &[OsString]) -> Result<Cli, Outcome> {
    let mut cmd = cli_command();
    if let Some(e) = misspelt_subcommand(&cmd, args) {
        return Err(usage_error(&e, args));
    }
    cmd.try_get_matches_from_mut(args)
        .and_then(|m| Cli::from_arg_matches(&m))
        .map_err(|e| usage_error(&e, args))
}

/// `stlc SUBCOMMAND ARGS...` with the subcommand's exact name first, parsed by a clap command
/// of that one subcommand's arguments (and the global ones): building the whole command, every
/// subcommand with every argument, was a tenth of a `stlc check`. Such a command line means
/// the same to both, since a subcommand's arguments are parsed by its own arguments and the
/// globals alone; `None` whenever the short command does not accept the line (help, errors,
/// global flags before the subcommand), and then [`parse_full`] reads it, so that every
/// message, usage line and help text is the whole command's. `tests::one_subcommand_*` holds
/// both to the same results.
fn parse_one_subcommand(args: &[OsString]) -> Option<Cli> {
    // The subcommand's name stands in for the binary name the short parsers skip.
    let rest = args.get(1..)?;
    let command = match rest.first()?.to_str()? {
        "check" => {
            let one = OneCheck::try_parse_from(rest).ok()?;
            (
                Command::Check {
                    file: one.file,
                    emit: one.emit,
                },
                one.common,
            )
        }
        "eval" => {
            let one = OneEval::try_parse_from(rest).ok()?;
            (
                Command::Eval {
                    file: one.file,
                    trace: one.trace,
                    json: one.json,
                },
                one.common,
            )
        }
        "plan" => {
            let one = OnePlan::try_parse_from(rest).ok()?;
            (
                Command::Plan {
                    file: one.file,
                    args: one.args,
                },
                one.common,
            )
        }
        "verify" => {
            let one = OneVerify::try_parse_from(rest).ok()?;
            (Command::Verify { args: one.args }, one.common)
        }
        _ => return None,
    };
    let (command, common) = command;
    Some(Cli {
        command: Some(command),
        file: None,
        common,
        emit: EmitArgs::default(),
    })
}

// The arguments of one subcommand, as its `Command` variant declares them, plus the globals:
// what [`parse_one_subcommand`] parses. Only successful parses are used, so the help texts are
// the variants' (on `Command`).

#[derive(Parser, Debug)]
struct OneCheck {
    file: PathBuf,
    #[command(flatten)]
    emit: EmitArgs,
    #[command(flatten)]
    common: Common,
}

#[derive(Parser, Debug)]
struct OneEval {
    file: PathBuf,
    #[arg(long, value_name = "TRACE.csv")]
    trace: PathBuf,
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    common: Common,
}

#[derive(Parser, Debug)]
struct OnePlan {
    file: PathBuf,
    #[command(flatten)]
    args: PlanArgs,
    #[command(flatten)]
    common: Common,
}

#[derive(Parser, Debug)]
struct OneVerify {
    #[command(flatten)]
    args: verification::VerifyArgs,
    #[command(flatten)]
    common: Common,
}

/// Prints a clap error (or `--help`, `--version`); as a JSON diagnostic under
/// `--message-format json`, since then the flags were read far enough to know that.
fn usage_error(e: &clap::Error, args: &[OsString]) -> Outcome {
    if !e.use_stderr() {
        let _ = e.print();
        return Outcome::Success;
    }
    if wants_json(args) {
        let text = e.render().to_string();
        let mut lines = text.lines().filter(|l| !l.trim().is_empty());
        let message = lines.next().unwrap_or("invalid usage").trim_start_matches("error: ");
        let mut d = Diagnostic::error(Code::InvalidUsage, message);
        for tip in lines.filter_map(|l| l.trim().strip_prefix("tip: ")) {
            d = d.help(tip);
        }
        let _ = writeln!(
            std::io::stderr().lock(),
            "{}",
            serde_json::to_string(&d.to_json(&SourceMap::new())).unwrap_or_default()
        );
    } else {
        let _ = e.print();
    }
    Outcome::UsageOrIo
}

fn wants_json(args: &[OsString]) -> bool {
    args.iter()
        .zip(args.iter().skip(1).map(Some).chain([None]))
        .any(|(a, next)| a == "--message-format=json" || (a == "--message-format" && next.is_some_and(|n| n == "json")))
}

/// `stlc chek x.fbl`: the word is read as a mission file (`stlc FILE --emit …`), so clap has
/// no chance to say "did you mean `check`". When the first positional argument is no file and
/// is close to a subcommand's name, this is clap's own "unrecognized subcommand" error with
/// the suggestion.
fn misspelt_subcommand(cmd: &clap::Command, args: &[OsString]) -> Option<clap::Error> {
    let takes_value = |flag: &str| {
        cmd.get_arguments().any(|a| {
            a.get_action().takes_values()
                && (a.get_long().is_some_and(|l| flag.strip_prefix("--") == Some(l))
                    || a.get_short()
                        .is_some_and(|s| flag.strip_prefix('-') == Some(s.encode_utf8(&mut [0; 4]))))
        })
    };
    let mut rest = args.iter().skip(1).map(|a| a.to_string_lossy());
    let word = loop {
        let a = rest.next()?;
        if a == "--" {
            break rest.next()?;
        }
        if a.starts_with('-') && a.len() > 1 {
            if !a.contains('=') && takes_value(&a) {
                rest.next();
            }
            continue;
        }
        break a;
    };
    let names: Vec<&str> = cmd.get_subcommands().map(|s| s.get_name()).collect();
    if names.contains(&word.as_ref()) || Path::new(word.as_ref()).exists() {
        return None;
    }
    let suggestion = stlc::diag::closest_name(&word, names.iter().copied())?;
    let mut err = clap::Error::new(ErrorKind::InvalidSubcommand).with_cmd(cmd);
    err.insert(ContextKind::InvalidSubcommand, ContextValue::String(word.into_owned()));
    err.insert(
        ContextKind::SuggestedSubcommand,
        ContextValue::Strings(vec![suggestion.to_string()]),
    );
    err.insert(ContextKind::Usage, ContextValue::StyledStr(cmd.clone().render_usage()));
    Some(err)
}

// ------------------------------------------------------------------------------ subcommands

/// Reads and checks the mission; an unreadable file or a missing `-I` folder is an I/O error
/// (exit 2).
fn load(file: &Path, common: &Common, reporter: &Reporter) -> Result<Frontend, Outcome> {
    check_include(&common.include, reporter)?;
    driver::check_path_in(file, &common.set, &common.include, &common.limits())
        .map_err(|e| reporter.fail_plain(Outcome::UsageOrIo, Code::CannotRead, e.to_string()))
}

/// Every `-I` folder must be a readable folder.
fn check_include(include: &[PathBuf], reporter: &Reporter) -> Result<(), Outcome> {
    for dir in include {
        if std::fs::read_dir(dir).is_err() {
            return Err(reporter.fail_plain(
                Outcome::UsageOrIo,
                Code::CannotRead,
                format!("cannot read the module folder `{}` given with -I", dir.display()),
            ));
        }
    }
    Ok(())
}

/// Reads an input file named on the command line (trace, starts) into the mission's source
/// map, so that errors in it can point at their line and column.
fn read_input(path: &Path, sources: &mut SourceMap, reporter: &Reporter) -> Result<stlc::source::FileId, Outcome> {
    let bytes = if path.is_dir() {
        Err(std::io::Error::other("it is a folder"))
    } else {
        std::fs::read(path)
    };
    match bytes {
        Ok(b) => Ok(sources.add(path.display().to_string(), String::from_utf8_lossy(&b).into_owned())),
        Err(e) => Err(reporter.fail_plain(
            Outcome::UsageOrIo,
            Code::CannotRead,
            format!("cannot read `{}`: {e}", path.display()),
        )),
    }
}

fn cmd_check(file: &Path, common: &Common, reporter: &Reporter, emit: &EmitArgs, summary: bool) -> Outcome {
    let dest = match Destination::check(emit.output.as_deref(), reporter) {
        Ok(d) => d,
        Err(o) => return o,
    };
    if emit.json && emit.emit != Some(Emit::Ir) {
        return reporter.fail_plain(
            Outcome::UsageOrIo,
            Code::InvalidUsage,
            "`--json` applies to `--emit ir` only",
        );
    }
    let mut front = match load(file, common, reporter) {
        Ok(f) => f,
        Err(o) => return o,
    };
    if emit.emit == Some(Emit::Ast) {
        if reporter.frontend(&front) {
            return Outcome::InvalidInput;
        }
        let Some(mission) = &front.mission else {
            return Outcome::InvalidInput;
        };
        return dest.write(&stlc::check::print_mission(mission), reporter);
    }
    let compiled = front.compile();
    if reporter.frontend(&front) {
        return Outcome::InvalidInput;
    }
    let Some(compiled) = compiled else {
        return Outcome::InvalidInput;
    };
    let outcome = match emit.emit {
        Some(Emit::Rust) => {
            // The same options as `stlc::build`, so both produce the same bytes.
            let Some(opts) = stlc::codegen::CodegenOptions::for_path(file) else {
                return reporter.fail_plain(
                    Outcome::UsageOrIo,
                    Code::InvalidUsage,
                    format!(
                        "`{}` has no file stem to name the generated module after",
                        file.display()
                    ),
                );
            };
            match stlc::codegen::generate(&compiled, &opts) {
                Ok(code) => dest.write(&code, reporter),
                Err(e) => reporter.fail_plain(
                    Outcome::InvalidInput,
                    Code::CodegenFailed,
                    format!("cannot generate Rust for `{}`: {e}", file.display()),
                ),
            }
        }
        Some(Emit::Ir) if emit.json => {
            // Plain data with string keys: serialising cannot fail.
            let doc = serde_json::to_string_pretty(&compiled.ir_document(&front.sources)).unwrap_or_default();
            dest.write(&(doc + "\n"), reporter)
        }
        Some(Emit::Ir) => {
            let text = format!(
                "// φ ({} nodes)\n{}\n// φ_s, strictified ({} nodes)\n{}",
                compiled.phi.len(),
                compiled.phi.display(Some(&front.sources)),
                compiled.phi_s.len(),
                compiled.phi_s.display(Some(&front.sources))
            );
            dest.write(&text, reporter)
        }
        Some(Emit::Ast) => unreachable!("handled before the passes"),
        None if summary => dest.write(&compiled.summary().to_string(), reporter),
        None => Outcome::Success,
    };
    // The process exits next: freeing the trees, the IR and the sources one allocation at a
    // time (a tenth of a multi-mission check) would be work for nothing.
    std::mem::forget((compiled, front));
    outcome
}

fn cmd_eval(file: &Path, trace_path: &Path, json: bool, common: &Common, reporter: &Reporter) -> Outcome {
    use stlc::eval::{EvalError, ReportError};
    let mut front = match load(file, common, reporter) {
        Ok(f) => f,
        Err(o) => return o,
    };
    let compiled = front.compile();
    if reporter.frontend(&front) {
        return Outcome::InvalidInput;
    }
    let Some(compiled) = compiled else {
        return Outcome::InvalidInput;
    };
    let trace_file = match read_input(trace_path, &mut front.sources, reporter) {
        Ok(id) => id,
        Err(o) => return o,
    };
    let names: Vec<String> = compiled.info.drones.iter().map(|d| d.name.clone()).collect();
    let text = front.sources.text(trace_file);
    let limits = common.limits();
    // Rows are counted before the trace is read, so the memory it needs is known first.
    let rows = text.trim_end().bytes().filter(|&b| b == b'\n').count();
    let needed = limits::eval_bytes(&compiled, rows.min(limits.trace_rows), true);
    if needed > limits.memory {
        let d = memory_diagnostic(needed, limits.memory, &front, "evaluating this trace")
            .note(format!("the trace `{}` has {rows} rows", trace_path.display()));
        return reporter.fail(Outcome::InvalidInput, d, &front.sources);
    }
    let trace = match stlc_runtime::trace::parse_trace_limited(
        text,
        &names,
        compiled.info.grid.sample_period(),
        limits.trace_rows,
    ) {
        Ok(t) => t,
        Err(e) => {
            let mut d = Diagnostic::error(trace_code(&e.kind), e.kind.to_string());
            match &e.at {
                Some(at) => {
                    d = d.primary(Span::new(trace_file, at.bytes.start, at.bytes.end), e.kind.label());
                }
                None => d = d.note(format!("in `{}`", trace_path.display())),
            }
            if let stlc_runtime::trace::TraceErrorKind::TooManyRows { rows, .. } = e.kind {
                d = d.help(format!(
                    "a trace is read up to the formula's horizon only; trim it, or raise the limit with `--limit trace-rows={rows}`"
                ));
            }
            return reporter.fail(Outcome::InvalidInput, d, &front.sources);
        }
    };
    let Some(mission) = front.mission.as_ref() else {
        return Outcome::InvalidInput;
    };
    match stlc::eval::eval_report(&compiled, mission, &trace, Some(&front.sources)) {
        Ok(r) => {
            let out = if json {
                serde_json::to_string_pretty(&r).unwrap_or_default() + "\n"
            } else {
                format!("{r}{}", r.margins.table(usize::MAX, Some(&front.sources)))
            };
            match Destination::Stdout.write(&out, reporter) {
                Outcome::Success if !r.satisfied => Outcome::NotCertified,
                o => o,
            }
        }
        Err(e) => {
            let code = match e {
                ReportError::Eval(EvalError::TooFewSamples { .. }) => Code::TraceTooShort,
                ReportError::Eval(EvalError::MissingVelocity) => Code::TraceMissingVelocity,
                _ => Code::EvalFailed,
            };
            let d = Diagnostic::error(code, e.to_string()).note(format!("in `{}`", trace_path.display()));
            reporter.fail(Outcome::InvalidInput, d, &front.sources)
        }
    }
}

/// `memory-limit`: `what` would hold `needed` bytes, more than `limit`; labelled on the
/// specification and the plan, whose sizes make up the estimate.
fn memory_diagnostic(needed: u64, limit: u64, front: &Frontend, what: &str) -> Diagnostic {
    let mut d = Diagnostic::error(
        Code::MemoryLimit,
        format!(
            "{what} needs about {} of memory, more than the limit of {}",
            Bytes(needed),
            Bytes(limit)
        ),
    );
    if let Some(m) = &front.mission {
        d = d.primary(m.spec.span, "this formula is evaluated at every sample of the plan");
        if m.plan.horizon_span != m.plan.span {
            d = d.secondary(m.plan.horizon_span, "the plan's length sets the number of samples");
        }
    }
    d.help(format!(
        "use fewer starts, a shorter plan or a longer sample period, or raise the limit with `--limit memory={}`",
        limits::memory_setting(needed)
    ))
}

/// The diagnostic code of each kind of trace error.
fn trace_code(kind: &stlc_runtime::trace::TraceErrorKind) -> Code {
    use stlc_runtime::trace::TraceErrorKind as K;
    match kind {
        K::Empty => Code::TraceEmpty,
        K::FirstColumnNotTime { .. } => Code::TraceFirstColumn,
        K::UnknownDrone { .. } => Code::TraceUnknownDrone,
        K::UnknownColumn { .. } => Code::TraceUnknownColumn,
        K::DuplicateColumn { .. } => Code::TraceDuplicateColumn,
        K::MissingColumn { .. } => Code::TraceMissingColumn,
        K::FieldCount { .. } => Code::TraceFieldCount,
        K::BadNumber { .. } => Code::TraceBadNumber,
        K::NotFinite { .. } => Code::TraceNotFinite,
        K::NonUniformTime { .. } => Code::TraceTimeStep,
        K::NoRows => Code::TraceNoRows,
        K::BadSamplePeriod(_) => Code::TraceSamplePeriod,
        K::TooManyRows { .. } => Code::TraceTooLong,
    }
}

#[derive(Args, Debug)]
struct PlanArgs {
    /// Robust: maximise robustness to convergence; boolean: stop at the first iterate whose
    /// exact strict robustness ρ(φ_s) is positive (the continuous-time certificate).
    #[arg(long, value_enum, default_value_t = PlanMode::Robust)]
    mode: PlanMode,
    /// Start positions: a JSON object mapping drone names to [x, y, z].
    #[arg(long, value_name = "STARTS.json", conflicts_with = "random_starts")]
    starts: Option<PathBuf>,
    /// Draw start positions at random with this seed.
    #[arg(long, value_name = "SEED")]
    random_starts: Option<u64>,
    /// Warm start: a plan (of this mission or another with the same drone names), sampled at
    /// this mission's waypoint times, is the first start's initial guess. Without --starts or
    /// --random-starts (and without declared starts), the drones start where it starts.
    #[arg(long, value_name = "PLAN.json")]
    guess: Option<PathBuf>,
    /// Optimiser starts run in parallel; the best plan is kept. Start i flies the i-th route
    /// of the initialiser (distinct homotopy classes, orders and either-or choices, best
    /// first), perturbed once the routes are used up. At most 100000.
    #[arg(long, value_name = "N", default_value_t = 1)]
    multistart: usize,
    /// When no parallel start certifies, up to N further starts run one after another until
    /// one does; none start after 30 s of planning, nor when a reachability bound proves the
    /// mission infeasible.
    #[arg(long, value_name = "N", default_value_t = 8)]
    retries: usize,
    /// Worker threads for multi-start and for verifying the plan's conjuncts (0: one per core);
    /// other than 1, the per-(drone, axis) blocks of every step QP are also solved in parallel.
    #[arg(long, value_name = "N", default_value_t = 0)]
    threads: usize,
    /// Seed of the multi-start perturbations.
    #[arg(long, value_name = "SEED", default_value_t = 0)]
    seed: u64,
    /// SQP iteration limit per start.
    #[arg(long, value_name = "N")]
    max_iterations: Option<usize>,
    /// Wall-clock budget in seconds for the search, from the start of the command (reading and
    /// compiling the mission included; the running SQP iteration finishes first). When it runs
    /// out, or on Ctrl-C, the best plan so far is reported and written with -o, marked by its
    /// status and certificate. The dense-time verification of that plan comes after the budget
    /// (--no-verify skips it).
    #[arg(long, value_name = "SECONDS")]
    time_budget: Option<f64>,
    /// Planner options as JSON: any subset of the fields of `PlannerOptions` (trust region,
    /// line search, QP tolerances, continuation, initial guess, ...); the flags above override
    /// the file. Every key and its default: docs/language.md, "Planner options file".
    #[arg(long, value_name = "OPTIONS.json")]
    planner_options: Option<PathBuf>,
    /// Write the plan as JSON to this file, checked before planning and written atomically.
    /// With `-`, the JSON alone goes to stdout and the summary to stderr.
    #[arg(short = 'o', long = "output", value_name = "PLAN.json")]
    output: Option<PathBuf>,
    /// Skip the dense-time verification of the plan's pieces (`verified` is then `null`).
    #[arg(long)]
    no_verify: bool,
}

fn cmd_plan(
    file: &Path,
    args: &PlanArgs,
    common: &Common,
    reporter: &Reporter,
    progress: &std::sync::mpsc::Sender<Watch>,
) -> Outcome {
    use stlc::planning::{self, PlanningError, Starts};
    use stlc_runtime::optimize::{Control, Mode, PlanError, PlannerOptions, Status};
    let started = std::time::Instant::now();
    let dest = match args.output.as_deref().map(|p| Destination::check(Some(p), reporter)) {
        None => None,
        Some(Ok(d)) => Some(d),
        Some(Err(o)) => return o,
    };
    if args.threads > 1024 || args.multistart > stlc_runtime::optimize::MAX_STARTS {
        return reporter.fail_plain(
            Outcome::UsageOrIo,
            Code::InvalidUsage,
            "--threads is at most 1024 and --multistart at most 100000",
        );
    }
    if let Some(t) = args.time_budget
        && !(t.is_finite() && t > 0.0)
    {
        return reporter.fail_plain(
            Outcome::UsageOrIo,
            Code::InvalidUsage,
            "--time-budget must be a positive number of seconds",
        );
    }
    let mut front = match load(file, common, reporter) {
        Ok(f) => f,
        Err(o) => return o,
    };
    let compiled = front.compile();
    if reporter.frontend(&front) {
        return Outcome::InvalidInput;
    }
    let Some(compiled) = compiled else {
        return Outcome::InvalidInput;
    };
    let limits = common.limits();
    let workers = limits::planner_workers(args.multistart, args.threads);
    let evaluation = limits::plan_bytes(&compiled, workers);
    if evaluation > limits.memory {
        let d = memory_diagnostic(evaluation, limits.memory, &front, "planning this mission").note(format!(
            "{} for each of {} evaluators held at once: one per planner worker ({workers}) and the planner's own",
            Bytes(limits::start_bytes(&compiled)),
            workers + 1,
        ));
        return reporter.fail(Outcome::InvalidInput, d, &front.sources);
    }
    let names: Vec<String> = compiled.info.drones.iter().map(|d| d.name.clone()).collect();
    let guess = match &args.guess {
        Some(path) => match flight::read_plan(path, &limits, &[], reporter) {
            Ok(p) => Some(p),
            Err(o) => return o,
        },
        None => None,
    };
    let declared = front
        .mission
        .as_ref()
        .is_some_and(|m| m.drones.iter().all(|d| d.start.is_some()));
    let mut starts_file = None;
    let starts = match (&args.starts, args.random_starts) {
        (Some(path), _) => {
            let id = match read_input(path, &mut front.sources, reporter) {
                Ok(id) => id,
                Err(o) => return o,
            };
            starts_file = Some(id);
            let text = front.sources.text(id);
            match planning::parse_starts(text, &names) {
                Ok(s) => Starts::Given(s),
                Err(e) => {
                    let d = Diagnostic::error(e.code(), e.to_string());
                    let d = match e.locate(text) {
                        Some(r) => d.primary(Span::new(id, r.start, r.end), e.label()),
                        None => d.note(format!("in `{}`", path.display())),
                    };
                    return reporter.fail(Outcome::InvalidInput, d, &front.sources);
                }
            }
        }
        (None, Some(seed)) => Starts::Random(seed),
        (None, None) => match &guess {
            Some(g) if !declared => {
                let by_name = names
                    .iter()
                    .map(|n| g.drones.iter().find(|d| &d.name == n).map(|d| d.start))
                    .collect::<Option<Vec<_>>>();
                match by_name {
                    Some(s) => Starts::Given(s),
                    None => Starts::Declared,
                }
            }
            _ => Starts::Declared,
        },
    };
    let Some(mission) = front.mission.as_ref() else {
        return Outcome::InvalidInput;
    };
    let planning_failed = |e: PlanningError| {
        let code = match &e {
            PlanningError::NoDeclaredStart(_) => Code::NoStart,
            PlanningError::Planner(PlanError::StartOutsideWorld { .. }) => Code::StartOutsideWorld,
            PlanningError::Planner(PlanError::TooLarge { megabytes, .. }) => {
                let needed = (megabytes + 1) << 20;
                let d = memory_diagnostic(needed + evaluation, limits.memory, &front, "planning this mission")
                    .note(format!(
                        "the planner's QP blocks and feasibility rows take about {} (they grow with the square of the segments up to 32 waypoints per drone, linearly beyond), the evaluators {}",
                        Bytes(needed),
                        Bytes(evaluation)
                    ));
                return reporter.fail(Outcome::InvalidInput, d, &front.sources);
            }
            PlanningError::StartViolatesSpec { drones, span, value } => {
                let how = match &starts {
                    Starts::Given(_) => "given in the starts file",
                    Starts::Random(_) => "drawn at random",
                    Starts::Declared => "declared",
                };
                let mut d = Diagnostic::error(Code::StartViolatesSpec, e.to_string()).primary(
                    *span,
                    format!("required at t = 0; robustness {value:.4} at the start ({how})"),
                );
                // Point at the drones' entries in the starts file.
                if let Some(id) = starts_file {
                    let text = front.sources.text(id);
                    for name in drones {
                        let quoted = format!("\"{name}\"");
                        if let Some(at) = text.find(&quoted) {
                            d = d.secondary(Span::new(id, at, at + quoted.len()), format!("the start of {name}"));
                        }
                    }
                }
                let d = d.help("move the start, or start the window later than 0");
                return reporter.fail(Outcome::InvalidInput, d, &front.sources);
            }
            // Planner failures, and any failure added later, are reported by their message.
            _ => Code::PlanningFailed,
        };
        reporter.fail_plain(Outcome::InvalidInput, code, e.to_string())
    };
    let positions = match planning::start_positions(&compiled, mission, &starts) {
        Ok(p) => p,
        Err(e) => return planning_failed(e),
    };
    let mut options = match &args.planner_options {
        Some(path) => {
            let parsed = std::fs::read_to_string(path)
                .map_err(|e| format!("cannot read `{}`: {e}", path.display()))
                .and_then(|t| {
                    serde_json::from_str::<PlannerOptions>(&t).map_err(|e| format!("{}: {e}", path.display()))
                });
            match parsed {
                Ok(o) => o,
                Err(e) => return reporter.fail_plain(Outcome::UsageOrIo, Code::InvalidUsage, e),
            }
        }
        None => PlannerOptions::default(),
    };
    options.mode = match args.mode {
        PlanMode::Robust => Mode::Robust,
        PlanMode::Boolean => Mode::Boolean,
    };
    options.starts = args.multistart.max(1);
    // What the evaluators leave of `--limit memory` is the planner's own budget (a planner
    // options file may ask for less).
    let left_mb = ((limits.memory - evaluation) >> 20).max(1);
    options.max_memory_mb = if args.planner_options.is_some() {
        options.max_memory_mb.min(left_mb)
    } else {
        left_mb
    };
    options.seed = args.seed;
    options.threads = args.threads;
    options.retries = args.retries;
    if let Some(n) = args.max_iterations {
        options.max_iterations = n;
    }
    if let Some(t) = args.time_budget {
        // The budget runs from the command's start: what reading and compiling took is spent.
        let left = (t - started.elapsed().as_secs_f64()).max(1e-3);
        options.time_budget = Some(std::time::Duration::from_secs_f64(left));
    }
    if let Err(e) = options.validate() {
        return reporter.fail_plain(Outcome::UsageOrIo, Code::InvalidUsage, e.to_string());
    }
    let control = std::sync::Arc::new(Control::new());
    // Ctrl-C (or SIGTERM, SIGHUP) stops the search; the best plan so far is still reported and
    // written. The signal handler itself sets the planner's cancel flag, so no thread waits for
    // signals; a second signal finds the flag set and exits at once.
    let cancel = control.cancel_flag();
    for signal in TERMINATION_SIGNALS {
        let _ = signal_hook::flag::register_conditional_shutdown(signal, 130, cancel.clone());
        let _ = signal_hook::flag::register(signal, cancel.clone());
    }
    let _ = progress.send(Watch::Start {
        control: control.clone(),
        mission: mission.name.clone(),
        drones: names.len(),
    });
    let result = planning::plan_guided(&compiled, mission, &positions, guess.as_ref(), options, &control);
    // The progress display is cleared before the summary is printed.
    let (cleared, wait_cleared) = std::sync::mpsc::channel();
    if progress.send(Watch::Stop(cleared)).is_ok() {
        let _ = wait_cleared.recv();
    }
    let mut plan = match result {
        Ok(p) => p,
        Err(e) => return planning_failed(e),
    };
    plan.mission_file = Some(file.display().to_string());
    match plan.status {
        Status::Interrupted => {
            eprintln!("interrupted: reporting the best plan found so far (status `interrupted`)")
        }
        Status::TimeBudget => {
            eprintln!("time budget exhausted: reporting the best plan found so far (status `time_budget`)")
        }
        _ => {}
    }
    let check = if args.no_verify {
        None
    } else {
        match verification::check_plan(&compiled, mission, &plan, &front.sources, args.threads) {
            Ok(v) => Some(v),
            Err(e) => {
                return reporter.fail_plain(
                    Outcome::InvalidInput,
                    Code::VerifyFailed,
                    format!("verifying the plan failed: {e}"),
                );
            }
        }
    };
    // With `-o -` stdout carries the JSON alone, so the summary goes to stderr.
    let json_on_stdout = dest.as_ref().is_some_and(Destination::is_stdout);
    let mut summary = plan_summary(&plan, args.mode, started.elapsed().as_secs_f64());
    if !plan.certified() {
        summary.push_str(&plan_failure(&compiled, &plan, &front.sources));
    }
    if let Some(v) = &check {
        summary += &v.to_string();
        if v.verdict == stlc::verify::Verdict::Violated
            && compiled.info.guarantee == stlc_runtime::mission::Guarantee::Samples
        {
            summary += "  (guarantee = samples: the plan is certified at the samples only, and the pieces violate φ between them)\n";
        }
        summary += &v.margins.table(verification::PLAN_MARGIN_ROWS, Some(&front.sources));
    }
    let summary_written = if json_on_stdout {
        let _ = std::io::stderr().lock().write_all(summary.as_bytes());
        Outcome::Success
    } else {
        Destination::Stdout.write(&summary, reporter)
    };
    verification::record(&mut plan, check.as_ref());
    if let Some(dest) = &dest {
        let json = serde_json::to_string_pretty(&plan).unwrap_or_default() + "\n";
        let written = dest.write(&json, reporter);
        if written != Outcome::Success {
            return written;
        }
    }
    // Without -o the summary was the only output.
    if dest.is_none() && summary_written != Outcome::Success {
        return summary_written;
    }
    // A plan the dense-time check finds violated is not certified, whatever the samples say;
    // except when the mission asks for the samples only (`guarantee = samples`): then the
    // certificate never covered the time between samples, as the summary says.
    let violated = check
        .as_ref()
        .is_some_and(|v| v.verdict == stlc::verify::Verdict::Violated);
    let sampled_only = compiled.info.guarantee == stlc_runtime::mission::Guarantee::Samples;
    if plan.certified() && (!violated || sampled_only) {
        Outcome::Success
    } else {
        Outcome::NotCertified
    }
}

/// "1 drone", "4 drones": a fleet's size in a report's first line.
fn drone_count(n: usize) -> String {
    format!("{n} drone{}", if n == 1 { "" } else { "s" })
}

/// The human summary of a plan: robustness, result, timing, each drone's start and end.
fn plan_summary(plan: &stlc_runtime::optimize::Plan, mode: PlanMode, total_s: f64) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let r = &plan.robustness;
    let _ = writeln!(
        s,
        "mission {}: {}, {} mode, {}",
        plan.mission,
        drone_count(plan.drones.len()),
        mode.as_str(),
        plan.motion.as_str()
    );
    let _ = writeln!(
        s,
        "robustness: sampled ρ(φ) = {:.4}, strict ρ(φ_s) = {:.4}, smooth ρ̃(φ_s) = {:.4} (k = {:.1})",
        r.sampled, r.strict, r.smooth, r.k
    );
    let sampled_only = plan.guarantee == stlc_runtime::mission::Guarantee::Samples;
    let _ = writeln!(
        s,
        "result: {} — {}",
        plan.status,
        if r.certified && sampled_only {
            "certified at the samples only (guarantee = samples)"
        } else if r.certified {
            "certified: the spline satisfies φ in continuous time"
        } else if r.satisfied {
            "satisfied at the samples only, not certified"
        } else {
            "NOT satisfied"
        }
    );
    if let Some(w) = plan.guarantee.warning() {
        let _ = writeln!(s, "{w}");
    }
    if let Some(o) = &plan.objective {
        let _ = writeln!(
            s,
            "objective: {} = {:.4} {} ({})",
            o.cost.as_str(),
            o.value,
            o.cost.unit(),
            match o.weight {
                Some(w) => format!("weighted {w} against robustness"),
                None => "tie-breaker among certified plans".to_string(),
            }
        );
    }
    // Name the attempt whose plan was kept: one of the parallel starts, or a later retry.
    let parallel = plan.starts - plan.retries;
    let plural = |n: usize, one: &str, many: &str| format!("{n} {}", if n == 1 { one } else { many });
    let kept = if plan.start_index < parallel {
        let retries = if plan.retries > 0 {
            format!(" (+{})", plural(plan.retries, "retry", "retries"))
        } else {
            String::new()
        };
        format!("start {} of {parallel}{retries}", plan.start_index + 1)
    } else {
        format!(
            "retry {} of {}, after {}",
            plan.start_index - parallel + 1,
            plan.retries,
            plural(parallel, "start", "starts")
        )
    };
    let _ = writeln!(
        s,
        "time: {:.1} ms solving, {:.1} ms in all; {} SQP iterations ({kept})",
        plan.solve_time_s * 1e3,
        total_s * 1e3,
        plan.iterations,
    );
    for d in &plan.drones {
        let last = d.waypoints.last().copied().unwrap_or(d.start);
        let _ = writeln!(
            s,
            "  {:<14} start ({:.2}, {:.2}, {:.2}) → end ({:.2}, {:.2}, {:.2}), feasibility margin {:.3}",
            d.name, d.start[0], d.start[1], d.start[2], last[0], last[1], last[2], d.min_slack
        );
    }
    if let Some(reason) = &plan.reason {
        let _ = writeln!(s, "note: {reason}");
    }
    s
}

/// Why a plan is not certified: the conjunct, predicate, drones and time that decide its exact
/// ρ(φ_s), and either a reachability proof that no plan exists or the note that the search gave
/// up.
fn plan_failure(
    compiled: &stlc::passes::Compiled,
    plan: &stlc_runtime::optimize::Plan,
    sources: &stlc::source::SourceMap,
) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    if let Some(a) = stlc::planning::failure(compiled, plan, Some(sources)) {
        let at = match (a.span.line, a.span.column) {
            (Some(l), Some(c)) => format!(" ({}:{l}:{c})", sources.name(a.span.span().file)),
            _ => String::new(),
        };
        let _ = writeln!(
            s,
            "fails: conjunct {} of {}, `{}`: {} ({}) = {:+.4} at t = {} s{at}",
            a.conjunct + 1,
            a.conjuncts,
            a.conjunct_text,
            a.predicate,
            a.drones.join(", "),
            a.value,
            stlc::ir::fmt_secs(a.time)
        );
    }
    let parallel = plan.starts - plan.retries;
    let ran = format!(
        "{parallel} start{} + {} retr{}",
        if parallel == 1 { "" } else { "s" },
        plan.retries,
        if plan.retries == 1 { "y" } else { "ies" }
    );
    // Whether the search ended on its own or was cut short decides what to try next.
    use stlc_runtime::optimize::Status;
    let ended = match plan.status {
        Status::Interrupted => format!("the search was interrupted ({ran})"),
        Status::TimeBudget => format!("the time budget ran out ({ran})"),
        _ => format!("the search gave up ({ran})"),
    };
    let _ = match &plan.unreachable {
        Some(u) => writeln!(s, "infeasible: {u}; no plan exists from these starts"),
        None => writeln!(
            s,
            "{ended}; the reachability bound does not prove the mission infeasible: try --multistart N, \
             --retries N or a longer --time-budget"
        ),
    };
    s
}

/// The signals that stop a planner (`stlc plan`, Ctrl-C and the like).
#[cfg(unix)]
const TERMINATION_SIGNALS: [i32; 3] = [
    signal_hook::consts::SIGINT,
    signal_hook::consts::SIGTERM,
    signal_hook::consts::SIGHUP,
];
#[cfg(not(unix))]
const TERMINATION_SIGNALS: [i32; 2] = [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM];

/// What `cmd_plan` tells the main thread, which shows the planner's progress.
enum Watch {
    /// A planner runs: show its progress once it has run a second.
    Start {
        control: std::sync::Arc<stlc_runtime::optimize::Control>,
        mission: String,
        drones: usize,
    },
    /// It returned: clear the display, then answer.
    Stop(std::sync::mpsc::Sender<()>),
}

/// The main thread's work while the compiler thread runs: the progress of every planner it
/// starts, until the compiler thread drops its sender.
fn show_progress(watches: &std::sync::mpsc::Receiver<Watch>) {
    while let Ok(w) = watches.recv() {
        match w {
            Watch::Start {
                control,
                mission,
                drones,
            } => match progress(watches, &control, &mission, drones) {
                Some(cleared) => {
                    let _ = cleared.send(());
                }
                None => return,
            },
            Watch::Stop(cleared) => {
                let _ = cleared.send(());
            }
        }
    }
}

/// One progress report: time, starts finished of those begun, iterations, the best exact
/// ρ(φ_s) so far.
fn progress_line(
    mission: &str,
    drones: usize,
    seconds: f64,
    (finished, begun): (usize, usize),
    iterations: usize,
    best: Option<f64>,
) -> String {
    let best = best.map_or("none yet".to_string(), |v| format!("{v:+.4}"));
    // Before the first start begins (routes, initial guess) a count of 0/0 says nothing.
    let starts = if begun == 0 {
        "preparing the first start".to_string()
    } else {
        format!("{finished}/{begun} starts done")
    };
    format!(
        "planning {mission} ({}): {seconds:.1} s, {starts}, {iterations} SQP iterations, best exact ρ(φ_s) {best}",
        drone_count(drones)
    )
}

/// Progress on stderr while the planner runs longer than a second: a spinner on a terminal,
/// otherwise a line every 5 s. Shows the best exact strict robustness ρ(φ_s) so far. Returns
/// the planner's [`Watch::Stop`] answer, `None` when the compiler thread is gone.
fn progress(
    watches: &std::sync::mpsc::Receiver<Watch>,
    control: &stlc_runtime::optimize::Control,
    mission: &str,
    drones: usize,
) -> Option<std::sync::mpsc::Sender<()>> {
    use std::sync::mpsc::RecvTimeoutError;
    use std::time::{Duration, Instant};
    let t0 = Instant::now();
    let mut tty = None;
    let mut spinner: Option<indicatif::ProgressBar> = None;
    let mut last_line = t0;
    // Nothing is shown in the first second, then every 50 ms.
    let mut wait = Duration::from_secs(1);
    let answer = loop {
        match watches.recv_timeout(wait) {
            Ok(Watch::Stop(cleared)) => break Some(cleared),
            // One planner at a time: a second start cannot come before this one's stop.
            Ok(Watch::Start { .. }) => continue,
            Err(RecvTimeoutError::Disconnected) => break None,
            Err(RecvTimeoutError::Timeout) => {}
        }
        wait = Duration::from_millis(50);
        let elapsed = t0.elapsed();
        if elapsed < Duration::from_secs(1) {
            continue;
        }
        // From now on every iterate's exact value feeds the display, not only the sign.
        control.watch();
        let tty = *tty.get_or_insert_with(|| std::io::IsTerminal::is_terminal(&std::io::stderr()));
        let msg = progress_line(
            mission,
            drones,
            elapsed.as_secs_f64(),
            control.starts(),
            control.iterations(),
            control.best_strict(),
        );
        if tty {
            let s = spinner.get_or_insert_with(|| {
                let s = indicatif::ProgressBar::new_spinner();
                s.enable_steady_tick(Duration::from_millis(120));
                s
            });
            s.set_message(msg);
        } else if last_line == t0 || last_line.elapsed() >= Duration::from_secs(5) {
            eprintln!("{msg}");
            last_line = Instant::now();
        }
    };
    if let Some(s) = spinner {
        s.finish_and_clear();
    }
    answer
}

impl PlanMode {
    fn as_str(self) -> &'static str {
        match self {
            PlanMode::Robust => "robust",
            PlanMode::Boolean => "boolean",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn progress_before_the_first_start_shows_no_empty_count() {
        let line = progress_line("reach_avoid", 4, 1.0, (0, 0), 0, None);
        assert_eq!(
            line,
            "planning reach_avoid (4 drones): 1.0 s, preparing the first start, 0 SQP iterations, best exact ρ(φ_s) none yet"
        );
        let line = progress_line("keys_doors_2d", 1, 6.04, (1, 3), 55, Some(0.1038));
        assert_eq!(
            line,
            "planning keys_doors_2d (1 drone): 6.0 s, 1/3 starts done, 55 SQP iterations, best exact ρ(φ_s) +0.1038"
        );
    }

    fn argv(line: &str) -> Vec<OsString> {
        std::iter::once("stlc")
            .chain(line.split_whitespace())
            .map(OsString::from)
            .collect()
    }

    /// What the whole command makes of the line (`None`: an error, help or version).
    fn whole(args: &[OsString]) -> Option<Cli> {
        cli_command()
            .try_get_matches_from(args)
            .and_then(|m| Cli::from_arg_matches(&m))
            .ok()
    }

    /// Lines the short parse must read, each exactly as the whole command does.
    #[test]
    fn one_subcommand_reads_what_the_whole_command_reads() {
        for line in [
            "check m.fbl",
            "check m.fbl --set D=1",
            "check m.fbl --set D=3 --set delta=0.2m --set D=5 -I lib --include other",
            "check --emit ir --json m.fbl -o out.txt --message-format json --color never",
            "check m.fbl --emit=rust --limit samples=2e7 --limit memory=16GiB",
            "check -- m.fbl",
            "eval m.fbl --trace t.csv",
            "eval m.fbl --trace=t.csv --json --set D=2",
            "plan m.fbl",
            "plan m.fbl --set D=1 --random-starts 0 --mode boolean",
            "plan m.fbl --starts s.json --multistart 4 --threads 2 --seed 7 --retries 0",
            "plan m.fbl --guess g.json --max-iterations 50 --time-budget 2.5 -o plan.json --no-verify",
            "plan m.fbl --planner-options o.json --color always --limit nodes=100",
            "verify plan.json",
            "verify plan.json --mission m.fbl --set D=2 --json",
        ] {
            let args = argv(line);
            let one = parse_one_subcommand(&args).unwrap_or_else(|| panic!("`{line}`: not read"));
            let full = whole(&args).unwrap_or_else(|| panic!("`{line}`: the whole command rejects it"));
            assert_eq!(format!("{one:?}"), format!("{full:?}"), "`{line}`");
        }
    }

    /// Lines the short parse leaves to the whole command: help, errors, flags before the
    /// subcommand, other subcommands, no subcommand.
    #[test]
    fn one_subcommand_leaves_the_rest_to_the_whole_command() {
        for line in [
            "check",
            "check --help",
            "check m.fbl -h",
            "check m.fbl --version",
            "check m.fbl --json",
            "check m.fbl --set D",
            "check m.fbl --limit bogus=1",
            "check m.fbl extra.fbl",
            "eval m.fbl",
            "plan m.fbl --mode fast",
            "plan m.fbl --starts s.json --random-starts 1",
            "plan m.fbl --multistart many",
            "verify",
            "--set D=1 check m.fbl",
            "chek m.fbl",
            "render plan.json --svg out.svg",
            "m.fbl --emit ast",
            "--version",
            "",
        ] {
            let args = argv(line);
            assert!(
                parse_one_subcommand(&args).is_none(),
                "`{line}`: read by the short parse"
            );
        }
    }
}
