//! `stlc`: check, analyse, evaluate, plan and compile Fly-by-Logic missions.
//!
//! Exit codes: 0 success, 1 the mission (or trace, or plan) has errors, 2 usage or I/O errors.

use clap::{Args, Parser, Subcommand, ValueEnum};

/// `print!` that ignores a closed stdout (`stlc check x | head`) instead of panicking.
macro_rules! out {
    ($($arg:tt)*) => {{
        let _ = write!(std::io::stdout().lock(), $($arg)*);
    }};
}

/// `println!` that ignores a closed stdout.
macro_rules! outln {
    ($($arg:tt)*) => {{
        let _ = writeln!(std::io::stdout().lock(), $($arg)*);
    }};
}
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
    /// Plan trajectories that satisfy the mission (SQP on Clarabel QPs).
    ///
    /// Starts come from --starts (a JSON object mapping drone names to [x, y, z], at rest),
    /// --random-starts SEED (uniform in the world, outside every region the mission names,
    /// pairwise at least the largest separation bound + 5 cm apart), or, when neither is given,
    /// the `start` each drone declares. Exit 0 when the plan carries the continuous-time
    /// certificate, 1 when it does not (the plan found is still written with -o) or the mission
    /// has errors, 2 on usage or I/O errors.
    Plan {
        /// The mission file.
        file: PathBuf,
        #[command(flatten)]
        args: PlanArgs,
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
        Some(Command::Plan { file, args }) => cmd_plan(&file, &args, &common),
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
    if emit.emit == Some(Emit::Rust) {
        // The same options as `stlc::build`, so both produce the same bytes.
        let Some(opts) = stlc::codegen::CodegenOptions::for_path(file) else {
            eprintln!(
                "error: `{}` has no file stem to name the generated module after",
                file.display()
            );
            return Outcome::Usage;
        };
        return match stlc::codegen::generate(&compiled, &opts) {
            Ok(code) => write_output(&code, emit.output.as_deref()),
            Err(e) => {
                eprintln!("error: cannot generate Rust for `{}`: {e}", file.display());
                Outcome::Failed
            }
        };
    }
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
        out!("{}", compiled.summary());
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
    let Some(mission) = front.mission.as_ref() else {
        return Outcome::Failed;
    };
    match stlc::eval::eval_report(&compiled, mission, &trace, Some(&front.sources)) {
        Ok(r) => {
            let out = if json {
                serde_json::to_string_pretty(&r).unwrap_or_default() + "\n"
            } else {
                format!("{r}{}", r.margins.table(usize::MAX, Some(&front.sources)))
            };
            write_output(&out, None)
        }
        Err(e) => {
            eprintln!("error: {}: {e}", trace_path.display());
            Outcome::Failed
        }
    }
}

#[derive(Args, Debug)]
struct PlanArgs {
    /// Robust: maximise robustness to convergence; boolean: stop once the certificate holds.
    #[arg(long, value_enum, default_value_t = PlanMode::Robust)]
    mode: PlanMode,
    /// Start positions: a JSON object mapping drone names to [x, y, z].
    #[arg(long, value_name = "STARTS.json", conflicts_with = "random_starts")]
    starts: Option<PathBuf>,
    /// Draw start positions at random with this seed.
    #[arg(long, value_name = "SEED")]
    random_starts: Option<u64>,
    /// Number of optimiser starts run in parallel (perturbed initial guesses); the best is kept.
    #[arg(long, value_name = "N", default_value_t = 1)]
    multistart: usize,
    /// Worker threads for multi-start (0: one per core).
    #[arg(long, value_name = "N", default_value_t = 0)]
    threads: usize,
    /// Seed of the multi-start perturbations.
    #[arg(long, value_name = "SEED", default_value_t = 0)]
    seed: u64,
    /// SQP iteration limit per start.
    #[arg(long, value_name = "N")]
    max_iterations: Option<usize>,
    /// Wall-clock budget in seconds.
    #[arg(long, value_name = "SECONDS")]
    time_budget: Option<f64>,
    /// Write the plan as JSON to this file (`-` for stdout).
    #[arg(short = 'o', long = "output", value_name = "PLAN.json")]
    output: Option<PathBuf>,
}

fn cmd_plan(file: &Path, args: &PlanArgs, common: &Common) -> Outcome {
    use stlc::planning::{self, Starts};
    use stlc_runtime::optimize::{Mode, PlannerOptions};
    let started = std::time::Instant::now();
    let mut front = match load(file, common) {
        Ok(f) => f,
        Err(o) => return o,
    };
    let compiled = front.compile();
    if report(&front, common) {
        return Outcome::Failed;
    }
    let (Some(compiled), Some(mission)) = (compiled, front.mission.as_ref()) else {
        return Outcome::Failed;
    };
    let names: Vec<String> = compiled.info.drones.iter().map(|d| d.name.clone()).collect();
    let starts = match (&args.starts, args.random_starts) {
        (Some(path), _) => {
            let text = match std::fs::read_to_string(path) {
                Ok(t) => t,
                Err(e) => {
                    eprintln!("error: cannot read `{}`: {e}", path.display());
                    return Outcome::Usage;
                }
            };
            match planning::parse_starts(&text, &names) {
                Ok(s) => Starts::Given(s),
                Err(e) => {
                    eprintln!("error: {}: {e}", path.display());
                    return Outcome::Failed;
                }
            }
        }
        (None, Some(seed)) => Starts::Random(seed),
        (None, None) => Starts::Declared,
    };
    let positions = match planning::start_positions(&compiled, mission, &starts) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            return Outcome::Failed;
        }
    };
    let mut options = PlannerOptions {
        mode: match args.mode {
            PlanMode::Robust => Mode::Robust,
            PlanMode::Boolean => Mode::Boolean,
        },
        starts: args.multistart.max(1),
        seed: args.seed,
        threads: args.threads,
        ..PlannerOptions::default()
    };
    if args.threads > 1024 || args.multistart > 100_000 {
        eprintln!("error: --threads is at most 1024 and --multistart at most 100000");
        return Outcome::Usage;
    }
    if let Some(n) = args.max_iterations {
        options.max_iterations = n;
    }
    if let Some(t) = args.time_budget {
        if !(t.is_finite() && t > 0.0) {
            eprintln!("error: --time-budget must be a positive number of seconds");
            return Outcome::Usage;
        }
        options.time_budget = Some(std::time::Duration::from_secs_f64(t));
    }
    let spinner = indicatif::ProgressBar::new_spinner();
    spinner.set_message(format!(
        "planning {} ({} drones, {} start(s))",
        mission.name,
        names.len(),
        options.starts
    ));
    spinner.enable_steady_tick(std::time::Duration::from_millis(120));
    let result = planning::plan(&compiled, mission, &positions, options);
    spinner.finish_and_clear();
    let plan = match result {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: planning failed: {e}");
            return Outcome::Failed;
        }
    };
    let total = started.elapsed().as_secs_f64();
    let r = &plan.robustness;
    outln!(
        "mission {}: {} drones, {} mode, {}",
        plan.mission,
        plan.drones.len(),
        args.mode.as_str(),
        plan.motion.as_str()
    );
    outln!(
        "robustness: sampled ρ(φ) = {:.4}, strict ρ(φ_s) = {:.4}, smooth ρ̃(φ_s) = {:.4} (k = {:.1})",
        r.sampled,
        r.strict,
        r.smooth,
        r.k
    );
    outln!(
        "result: {} — {}",
        plan.status,
        if r.certified {
            "certified: the spline satisfies φ in continuous time"
        } else if r.satisfied {
            "satisfied at the samples only, not certified"
        } else {
            "NOT satisfied"
        }
    );
    outln!(
        "time: {:.1} ms solving, {:.1} ms in all; {} SQP iterations (start {} of {})",
        plan.solve_time_s * 1e3,
        total * 1e3,
        plan.iterations,
        plan.start_index + 1,
        plan.starts
    );
    for d in &plan.drones {
        let last = d.waypoints.last().copied().unwrap_or(d.start);
        outln!(
            "  {:<14} start ({:.2}, {:.2}, {:.2}) → end ({:.2}, {:.2}, {:.2}), feasibility margin {:.3}",
            d.name,
            d.start[0],
            d.start[1],
            d.start[2],
            last[0],
            last[1],
            last[2],
            d.min_slack
        );
    }
    if let Some(reason) = &plan.reason {
        outln!("note: {reason}");
    }
    if let Some(out) = &args.output {
        let json = serde_json::to_string_pretty(&plan).unwrap_or_default() + "\n";
        let written = if out.as_os_str() == "-" {
            write_output(&json, None)
        } else {
            write_output(&json, Some(out))
        };
        if !matches!(written, Outcome::Ok) {
            return written;
        }
    }
    if plan.certified() { Outcome::Ok } else { Outcome::Failed }
}

impl PlanMode {
    fn as_str(self) -> &'static str {
        match self {
            PlanMode::Robust => "robust",
            PlanMode::Boolean => "boolean",
        }
    }
}
