//! `stlc`: check, analyse, evaluate, plan and compile Fly-by-Logic missions.
//!
//! Exit codes: 0 success, 1 the mission (or trace, or plan) has errors, 2 usage or I/O errors.

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use stlc::check::Override;
use stlc::driver::{self, Frontend};

#[derive(Parser, Debug)]
#[command(
    name = "stlc",
    version,
    about = "Compiler and planner for Fly-by-Logic drone missions (Signal Temporal Logic)",
    long_about = "Checks .fbl missions, prints their elaborated formula, evaluates recorded \
                  trajectories against them and plans fleet trajectories that satisfy them.\n\n\
                  Exit codes: 0 success, 1 errors in the mission or its inputs, 2 usage or I/O errors.",
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true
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
    /// Override a mission parameter, e.g. `--set D=16` or `--set delta=0.2m` (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_override, global = true)]
    set: Vec<Override>,
    /// How to print diagnostics: rustc-style text on stderr, or one JSON object per line.
    #[arg(long, value_enum, default_value_t = MessageFormat::Human, global = true)]
    message_format: MessageFormat,
    /// When to colour human-readable diagnostics.
    #[arg(long, value_enum, default_value_t = ColorChoice::Auto, global = true)]
    color: ColorChoice,
}

#[derive(Args, Debug, Clone, Default)]
struct EmitArgs {
    /// Print a stage of the compilation: the elaborated formula (`ast`) or the STL IR of φ and
    /// of its strictification φ_s (`ir`).
    #[arg(long, value_enum)]
    emit: Option<Emit>,
    /// Write the emitted output to this file instead of stdout.
    #[arg(short = 'o', long = "output", value_name = "OUT")]
    output: Option<PathBuf>,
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
    /// sample at exactly the mission's sample period from t = 0, at least hrz(φ) long.
    /// Exit 0 when the trace was evaluated (satisfied or not), 1 on errors in the mission or
    /// the trace.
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
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
enum Emit {
    /// The elaborated formula over named drones.
    Ast,
    /// The STL IR (negation normal form, windows in samples) of φ and φ_s.
    Ir,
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

/// How a command ended, mapped onto the exit codes.
enum Outcome {
    Ok,
    /// Errors in the mission or its inputs (already printed).
    Failed,
    /// Usage or I/O error (already printed).
    Usage,
}

fn main() -> ExitCode {
    // Deeply nested missions are rejected by the parser, but templates and quantifiers can
    // still build deep trees; a large stack keeps every pass comfortable.
    let child = std::thread::Builder::new().stack_size(256 << 20).spawn(run);
    match child.map(|h| h.join()) {
        Ok(Ok(Outcome::Ok)) => ExitCode::SUCCESS,
        Ok(Ok(Outcome::Failed)) => ExitCode::from(1),
        Ok(Ok(Outcome::Usage)) => ExitCode::from(2),
        Ok(Err(_)) => {
            eprintln!("error: internal compiler error (a panic); please report this with the mission that caused it");
            ExitCode::from(101)
        }
        Err(e) => {
            eprintln!("error: cannot start the compiler thread: {e}");
            ExitCode::from(2)
        }
    }
}

fn run() -> Outcome {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { Outcome::Usage } else { Outcome::Ok };
        }
    };
    let common = cli.common.clone();
    match cli.command {
        Some(Command::Check { file, emit }) => cmd_check(&file, &common, &emit, true),
        Some(Command::Eval { file, trace, json }) => cmd_eval(&file, &trace, json, &common),
        None => {
            let Some(file) = cli.file else {
                eprintln!("error: no mission file given (try `stlc --help`)");
                return Outcome::Usage;
            };
            if cli.emit.emit.is_none() {
                eprintln!(
                    "error: nothing to do: give `--emit ast`, or use a subcommand such as `stlc check {}`",
                    file.display()
                );
                return Outcome::Usage;
            }
            cmd_check(&file, &common, &cli.emit, false)
        }
    }
}

fn use_color(c: ColorChoice) -> bool {
    match c {
        ColorChoice::Always => true,
        ColorChoice::Never => false,
        ColorChoice::Auto => {
            std::io::IsTerminal::is_terminal(&std::io::stderr()) && std::env::var_os("NO_COLOR").is_none()
        }
    }
}

/// Prints every diagnostic in the chosen format; returns whether any was an error.
fn report(front: &Frontend, common: &Common) -> bool {
    let mut err = std::io::stderr().lock();
    for d in front.diagnostics.iter() {
        match common.message_format {
            MessageFormat::Human => {
                let _ = write!(err, "{}", d.render(&front.sources, use_color(common.color)));
            }
            MessageFormat::Json => {
                let _ = writeln!(
                    err,
                    "{}",
                    serde_json::to_string(&d.to_json(&front.sources)).unwrap_or_default()
                );
            }
        }
    }
    let errors = front.diagnostics.error_count();
    if errors > 0 && common.message_format == MessageFormat::Human {
        let _ = writeln!(
            err,
            "error: could not check `{}` due to {errors} previous error{}",
            front.sources.name(front.file),
            if errors == 1 { "" } else { "s" }
        );
    }
    errors > 0
}

fn load(file: &Path, common: &Common) -> Result<Frontend, Outcome> {
    match driver::check_path(file, &common.set) {
        Ok(f) => Ok(f),
        Err(e) => {
            eprintln!("error: {e}");
            Err(Outcome::Usage)
        }
    }
}

fn write_output(text: &str, out: Option<&Path>) -> Outcome {
    match out {
        Some(path) => match std::fs::write(path, text) {
            Ok(()) => Outcome::Ok,
            Err(e) => {
                eprintln!("error: cannot write `{}`: {e}", path.display());
                Outcome::Usage
            }
        },
        None => {
            let mut out = std::io::stdout().lock();
            if out.write_all(text.as_bytes()).and_then(|_| out.flush()).is_err() {
                return Outcome::Usage;
            }
            Outcome::Ok
        }
    }
}

fn cmd_check(file: &Path, common: &Common, emit: &EmitArgs, summary: bool) -> Outcome {
    let mut front = match load(file, common) {
        Ok(f) => f,
        Err(o) => return o,
    };
    if emit.emit == Some(Emit::Ast) {
        if report(&front, common) {
            return Outcome::Failed;
        }
        let Some(mission) = &front.mission else {
            return Outcome::Failed;
        };
        return write_output(&stlc::check::print_mission(mission), emit.output.as_deref());
    }
    let compiled = front.compile();
    if report(&front, common) {
        return Outcome::Failed;
    }
    let Some(compiled) = compiled else {
        return Outcome::Failed;
    };
    if emit.emit == Some(Emit::Ir) {
        let text = format!(
            "// φ ({} nodes)\n{}\n// φ_s, strictified ({} nodes)\n{}",
            compiled.phi.len(),
            compiled.phi.display(Some(&front.sources)),
            compiled.phi_s.len(),
            compiled.phi_s.display(Some(&front.sources))
        );
        return write_output(&text, emit.output.as_deref());
    }
    if summary {
        print!("{}", compiled.summary());
    }
    Outcome::Ok
}

fn cmd_eval(file: &Path, trace_path: &Path, json: bool, common: &Common) -> Outcome {
    let mut front = match load(file, common) {
        Ok(f) => f,
        Err(o) => return o,
    };
    let compiled = front.compile();
    if report(&front, common) {
        return Outcome::Failed;
    }
    let Some(compiled) = compiled else {
        return Outcome::Failed;
    };
    let text = match std::fs::read(trace_path) {
        Ok(bytes) => String::from_utf8_lossy(&bytes).into_owned(),
        Err(e) => {
            eprintln!("error: cannot read `{}`: {e}", trace_path.display());
            return Outcome::Usage;
        }
    };
    let names: Vec<String> = compiled.info.drones.iter().map(|d| d.name.clone()).collect();
    let trace = match stlc_runtime::trace::parse_trace(&text, &names, compiled.info.sample_period) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {}: {e}", trace_path.display());
            return Outcome::Failed;
        }
    };
    match stlc::eval::eval_report(&compiled, &trace, Some(&front.sources)) {
        Ok(r) => {
            let out = if json {
                serde_json::to_string_pretty(&r).unwrap_or_default() + "\n"
            } else {
                r.to_string()
            };
            write_output(&out, None)
        }
        Err(e) => {
            eprintln!("error: {}: {e}", trace_path.display());
            Outcome::Failed
        }
    }
}
