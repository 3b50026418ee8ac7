//! `stlc export` and `stlc fly`: what reads a PLAN.json and turns it into something a drone
//! flies (or a simulated one).

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use stlc::flight::{FlightError, flown_robustness, mission_for_plan};
use stlc_runtime::crazyflie::WireError;
use stlc_runtime::crazyflie::script::{ScriptError, ScriptOptions, Via, script};
use stlc_runtime::crazyflie::{Firmware, crazyswarm};
use stlc_runtime::plan::Plan;
use stlc_runtime::sim::{Noise, SimError, SimOptions, Wind};

use super::{Outcome, Reporter};
use stlc::diag::{Code, Diagnostic};
use stlc::limits::Limits;
use stlc::source::SourceMap;

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum ExportFormat {
    /// One uav_trajectories CSV per drone (33 columns) and starts.json, for Crazyswarm2.
    Crazyswarm,
    /// A command log per drone for upload-and-run with the high-level commander.
    Hl,
    /// A command log per drone of full-state setpoints at --rate Hz.
    Stream,
    /// The plan sampled at the mission's sample period, in the trace format `stlc eval` reads.
    Csv,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum FirmwareArg {
    /// Firmware 2024.10 or later (31 trajectory ids).
    Current,
    /// Firmware before 2024.10 (10 trajectory ids).
    #[value(name = "before-2024.10")]
    Before2024_10,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum ViaArg {
    /// Upload the pieces and run them onboard with the high-level commander.
    Hl,
    /// Stream full-state setpoints.
    Stream,
}

impl ViaArg {
    fn via(self) -> Via {
        match self {
            ViaArg::Hl => Via::Hl,
            ViaArg::Stream => Via::Stream,
        }
    }
}

/// The timeline and firmware options shared by `export` and `fly`.
#[derive(Args, Debug, Clone)]
pub struct ScriptArgs {
    /// Setpoints per second when streaming (more than 2: the firmware's watchdog trips at 500 ms).
    #[arg(long, value_name = "HZ", default_value_t = 20.0)]
    rate: f64,
    /// The drones' firmware (bounds the trajectory id).
    #[arg(long, value_enum, default_value_t = FirmwareArg::Current)]
    firmware: FirmwareArg,
    /// Trajectory id of the upload (hl).
    #[arg(long, value_name = "ID", default_value_t = 1)]
    trajectory_id: u8,
    /// Seconds for the take-off to the start's height.
    #[arg(long, value_name = "SECONDS", default_value_t = 2.0)]
    takeoff_duration: f64,
    /// Seconds for the go-to from the take-off point to the start.
    #[arg(long, value_name = "SECONDS", default_value_t = 2.0)]
    goto_duration: f64,
    /// Seconds of hover at the start before mission time 0.
    #[arg(long, value_name = "SECONDS", default_value_t = 1.0)]
    hover: f64,
    /// Seconds for the landing.
    #[arg(long, value_name = "SECONDS", default_value_t = 2.0)]
    land_duration: f64,
}

impl ScriptArgs {
    /// The flags a flight script reads, checked before the plan is read: a bad value is a usage
    /// error that names its flag (the script builder would name an option of its own and blame
    /// the plan file).
    fn check(&self) -> Result<(), String> {
        for (flag, v) in [
            ("--takeoff-duration", self.takeoff_duration),
            ("--goto-duration", self.goto_duration),
            ("--land-duration", self.land_duration),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{flag} must be a positive number of seconds, got {v}"));
            }
        }
        if !(self.hover.is_finite() && self.hover >= 0.0) {
            return Err(format!(
                "--hover must be a non-negative number of seconds, got {}",
                self.hover
            ));
        }
        // The script builder's own rule (setpoints less than 500 ms apart), stated as a rate.
        if !(self.rate.is_finite() && self.rate > 2.0) {
            return Err(format!(
                "--rate must be more than 2 Hz: the firmware's watchdog levels the drone after 500 ms without a setpoint, got {}",
                self.rate
            ));
        }
        let ids = self.options().firmware.trajectory_ids();
        if self.trajectory_id >= ids {
            return Err(format!(
                "--trajectory-id {} is not below {ids}, the number of trajectory ids of --firmware {}",
                self.trajectory_id,
                self.firmware
                    .to_possible_value()
                    .map(|v| v.get_name().to_string())
                    .unwrap_or_default()
            ));
        }
        Ok(())
    }

    /// Seconds a script flies besides the plan: take-off, go-to, hover and landing.
    fn seconds(&self) -> f64 {
        self.takeoff_duration + self.goto_duration + self.hover + self.land_duration
    }

    fn options(&self) -> ScriptOptions {
        ScriptOptions {
            firmware: match self.firmware {
                FirmwareArg::Current => Firmware::Current,
                FirmwareArg::Before2024_10 => Firmware::Before2024_10,
            },
            trajectory_id: self.trajectory_id,
            stream_rate: self.rate,
            takeoff_duration: self.takeoff_duration,
            goto_duration: self.goto_duration,
            hover: self.hover,
            land_duration: self.land_duration,
            ..ScriptOptions::default()
        }
    }
}

#[derive(Args, Debug)]
pub struct ExportArgs {
    /// The plan (`stlc plan -o PLAN.json`).
    plan: PathBuf,
    /// What to write.
    #[arg(long, value_enum)]
    format: ExportFormat,
    /// Directory to write into (created if missing).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    #[command(flatten)]
    script: ScriptArgs,
}

#[derive(Args, Debug)]
pub struct FlyArgs {
    /// The plan (`stlc plan -o PLAN.json`).
    plan: PathBuf,
    /// Fly in the simulator and report tracking errors and the flown robustness.
    #[arg(long, conflicts_with = "uri", required_unless_present = "uri")]
    sim: bool,
    /// Fly a real drone: `DRONE=URI`, once per drone of the plan, e.g.
    /// `drones[0]=radio://0/80/2M/E7E7E7E7E7` (needs a build with `--features crazyflie`).
    #[arg(long, value_name = "DRONE=URI")]
    uri: Vec<String>,
    /// How to fly: upload and run onboard (hl) or stream setpoints (stream).
    #[arg(long, value_enum, default_value_t = ViaArg::Hl)]
    via: ViaArg,
    /// The mission file (default: the one the plan records).
    #[arg(long, value_name = "FILE")]
    mission: Option<PathBuf>,
    /// Simulator: mean wind `VX,VY,VZ` in m/s (adds drag toward the air velocity).
    #[arg(long, value_name = "VX,VY,VZ", value_parser = parse_vector)]
    wind: Option<[f64; 3]>,
    /// Simulator: standard deviation of wind gusts, m/s.
    #[arg(long, value_name = "M/S", default_value_t = 0.0)]
    gust: f64,
    /// Simulator: sensor noise `POSITION[,VELOCITY]` standard deviations (m, m/s).
    #[arg(long, value_name = "M[,M/S]", value_parser = parse_noise)]
    noise: Option<[f64; 2]>,
    /// Simulator: seed of wind gusts and sensor noise.
    #[arg(long, value_name = "SEED", default_value_t = 0)]
    seed: u64,
    /// Simulator: write the flown trajectories (trace format, positions and velocities).
    #[arg(long, value_name = "FLOWN.csv")]
    flown: Option<PathBuf>,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    script: ScriptArgs,
}

fn parse_vector(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|c| c.trim().parse::<f64>().map_err(|_| format!("`{c}` is not a number")))
        .collect::<Result<_, _>>()?;
    match v[..] {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok([x, y, z]),
        _ => Err(format!("expected three finite numbers VX,VY,VZ, got `{s}`")),
    }
}

fn parse_noise(s: &str) -> Result<[f64; 2], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|c| c.trim().parse::<f64>().map_err(|_| format!("`{c}` is not a number")))
        .collect::<Result<_, _>>()?;
    let ok = |x: f64| x.is_finite() && x >= 0.0;
    match v[..] {
        [p] if ok(p) => Ok([p, 0.0]),
        [p, v] if ok(p) && ok(v) => Ok([p, v]),
        _ => Err(format!(
            "expected POSITION[,VELOCITY] standard deviations ≥ 0, got `{s}`"
        )),
    }
}

/// Reads and validates a plan file, and checks that sampling it stays within `--limit samples`:
/// at its sample period (the CSV export, the flown trace of `fly --sim`, the margins of `verify`
/// and `render`) and at each of `rates` (setpoints streamed, simulator steps: what, Hz, and
/// the seconds of flight script beyond the plan that are sampled at that rate), before
/// anything is sampled.
pub(super) fn read_plan(
    path: &Path,
    limits: &Limits,
    rates: &[(&str, f64, f64)],
    reporter: &Reporter,
) -> Result<Plan, Outcome> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        reporter.fail_plain(
            Outcome::UsageOrIo,
            Code::CannotRead,
            format!("cannot read `{}`: {e}", path.display()),
        )
    })?;
    let plan = Plan::from_json(&text).map_err(|e| {
        reporter.fail_plain(
            Outcome::InvalidInput,
            Code::PlanFile,
            format!("{}: {e}", path.display()),
        )
    })?;
    let at_period = [("at its sample period", 1.0 / plan.sample_period, 0.0)];
    for (what, hz, extra) in at_period.into_iter().chain(rates.iter().copied()) {
        let samples = (plan.horizon + extra) * hz + 1.0;
        if samples > limits.samples as f64 {
            let script = if extra > 0.0 {
                format!(" and its {} s of take-off, go-to, hover and landing", extra)
            } else {
                String::new()
            };
            let d = stlc::diag::Diagnostic::error(
                Code::PlanTooLong,
                format!(
                    "{}: sampling this {} s plan{script} {what} gives {} samples per drone, more than the limit of {}",
                    path.display(),
                    plan.horizon,
                    stlc::limits::count(samples),
                    limits.samples
                ),
            )
            .help(stlc::limits::raise("samples", samples));
            return Err(reporter.fail(Outcome::InvalidInput, d, &stlc::source::SourceMap::new()));
        }
    }
    Ok(plan)
}

/// A file-name stem for a drone: `drones[0]` → `drones_0`.
fn slug(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' })
        .collect();
    while s.contains("__") {
        s = s.replace("__", "_");
    }
    s.trim_matches('_').to_string()
}

/// Unique file stems for the drones, in plan order.
fn stems(plan: &Plan) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for (i, d) in plan.drones.iter().enumerate() {
        let mut s = slug(&d.name);
        if s.is_empty() || out.contains(&s) {
            s = format!("{s}_{i}");
        }
        out.push(s);
    }
    out
}

/// Warns when a plan leaves its world box (the waypoints are bounded, the spline between them
/// is not unless the mission says so): a simulated or real drone would hit the floor.
fn warn_outside_world(plan: &Plan) {
    let Ok(trajectories) = plan.trajectories() else {
        return;
    };
    for (d, traj) in plan.drones.iter().zip(&trajectories) {
        let steps = (plan.horizon * 100.0).ceil() as usize;
        let worst = (0..=steps)
            .filter_map(|i| {
                let t = (i as f64 * 0.01).min(plan.horizon);
                let p = traj.eval(t).ok()?.pos;
                let out = (0..3)
                    .map(|a| (plan.world.lo[a] - p[a]).max(p[a] - plan.world.hi[a]))
                    .fold(f64::NEG_INFINITY, f64::max);
                Some((out, t, p))
            })
            .max_by(|a, b| a.0.total_cmp(&b.0));
        if let Some((out, t, p)) = worst
            && out > 0.0
        {
            eprintln!(
                "warning: {} leaves the world box by {:.3} m at t = {:.2} s (at ({:.3}, {:.3}, {:.3})){}",
                d.name,
                out,
                t,
                p[0],
                p[1],
                p[2],
                if p[2] < 0.0 { ": below the floor" } else { "" }
            );
        }
    }
}

pub fn cmd_export(args: &ExportArgs, limits: &Limits, reporter: &Reporter) -> Outcome {
    if matches!(args.format, ExportFormat::Hl | ExportFormat::Stream)
        && let Err(e) = args.script.check()
    {
        return reporter.fail_plain(Outcome::UsageOrIo, Code::InvalidUsage, e);
    }
    let rates = match args.format {
        // Setpoints are streamed over the plan only; take-off, go-to and landing are
        // high-level commands.
        ExportFormat::Stream => vec![("at the stream rate", args.script.rate, 0.0)],
        _ => vec![],
    };
    let plan = match read_plan(&args.plan, limits, &rates, reporter) {
        Ok(p) => p,
        Err(o) => return o,
    };
    let options = args.script.options();
    let stems = stems(&plan);
    // Everything is built before anything is written: an error leaves the directory as it was.
    let mut files: Vec<(String, Vec<u8>, String)> = Vec::new();
    match args.format {
        ExportFormat::Crazyswarm => {
            let mut starts = serde_json::Map::new();
            for (d, stem) in plan.drones.iter().zip(&stems) {
                let pieces: Vec<_> = d.pieces.iter().map(|p| p.to_piece()).collect();
                files.push((
                    format!("{stem}.csv"),
                    crazyswarm::csv(&pieces).into_bytes(),
                    format!("{} pieces", pieces.len()),
                ));
                starts.insert(d.name.clone(), serde_json::json!(d.start));
            }
            let json = serde_json::to_string_pretty(&starts).unwrap_or_default() + "\n";
            files.push(("starts.json".into(), json.into_bytes(), "start positions".into()));
        }
        ExportFormat::Hl | ExportFormat::Stream => {
            let via = if args.format == ExportFormat::Hl {
                Via::Hl
            } else {
                Via::Stream
            };
            for (d, stem) in stems.iter().enumerate() {
                let s = match script(&plan, d, via, &options) {
                    Ok(s) => s,
                    Err(e) => {
                        let mut diag = Diagnostic::error(Code::ExportFailed, format!("{}: {e}", args.plan.display()));
                        if too_long_for_memory(&e) {
                            diag =
                                diag.help("`--format stream` (setpoints streamed from the laptop) has no such limit");
                        }
                        return reporter.fail(Outcome::InvalidInput, diag, &SourceMap::new());
                    }
                };
                let what = match s.image() {
                    Some(i) => format!(
                        "{} image {} B of 4096 ({} pieces), {} packets",
                        serde_json::to_value(i.kind)
                            .ok()
                            .and_then(|v| v.as_str().map(String::from))
                            .unwrap_or_default(),
                        i.bytes.len(),
                        i.pieces,
                        s.steps.iter().filter(|st| st.packet.is_some()).count()
                    ),
                    None => format!("{} packets over {:.2} s", s.steps.len(), s.end),
                };
                files.push((
                    format!("{stem}.{}.jsonl", via.as_str()),
                    s.to_jsonl(&plan).into_bytes(),
                    what,
                ));
            }
        }
        ExportFormat::Csv => {
            let trace = match plan.sample_trace(plan.sample_period, true) {
                Ok(t) => t,
                Err(e) => {
                    return reporter.fail_plain(
                        Outcome::InvalidInput,
                        Code::ExportFailed,
                        format!("{}: {e}", args.plan.display()),
                    );
                }
            };
            let text = stlc_runtime::trace::write_trace(&trace, &plan.drone_names());
            files.push((
                "trace.csv".into(),
                text.into_bytes(),
                format!("{} samples per drone at {} s", trace.layout.samples, plan.sample_period),
            ));
        }
    }
    if let Err(e) = std::fs::create_dir_all(&args.out) {
        return reporter.fail_plain(
            Outcome::UsageOrIo,
            Code::CannotWrite,
            format!("cannot create `{}`: {e}", args.out.display()),
        );
    }
    let manifest = serde_json::json!({
        "format": format!("{:?}", args.format).to_lowercase(),
        "mission": plan.mission,
        "mission_hash": plan.mission_hash,
        "plan": args.plan.display().to_string(),
        "files": files.iter().map(|(name, bytes, what)| serde_json::json!({"file": name, "bytes": bytes.len(), "content": what})).collect::<Vec<_>>(),
    });
    files.push((
        "manifest.json".into(),
        (serde_json::to_string_pretty(&manifest).unwrap_or_default() + "\n").into_bytes(),
        "what was written".into(),
    ));
    for (name, bytes, what) in &files {
        if let Err(e) = stlc::output::write_atomic(&args.out.join(name), bytes) {
            return reporter.fail_plain(Outcome::UsageOrIo, Code::CannotWrite, e.to_string());
        }
        outln!(
            "wrote {} ({} bytes: {what})",
            args.out.join(name).display(),
            bytes.len()
        );
    }
    warn_outside_world(&plan);
    Outcome::Success
}

pub fn cmd_fly(args: &FlyArgs, include: &[PathBuf], limits: &Limits, reporter: &Reporter) -> Outcome {
    if !(args.gust.is_finite() && args.gust >= 0.0) {
        return reporter.fail_plain(
            Outcome::UsageOrIo,
            Code::InvalidUsage,
            "--gust must be a non-negative number of m/s",
        );
    }
    if let Err(e) = args.script.check() {
        return reporter.fail_plain(Outcome::UsageOrIo, Code::InvalidUsage, e);
    }
    // An unwritable --flown file stops the command before the flight.
    let flown = match args.flown.as_deref().map(stlc::output::OutputFile::check) {
        None => None,
        Some(Ok(f)) => Some(f),
        Some(Err(e)) => return reporter.fail_plain(Outcome::UsageOrIo, Code::CannotWrite, e.to_string()),
    };
    let mut rates = vec![];
    if args.via == ViaArg::Stream {
        rates.push(("at the stream rate", args.script.rate, 0.0));
    }
    if args.sim {
        // The simulator flies the whole script, as long as its flags make it: a long `--hover`
        // is as many more physics steps.
        rates.push((
            "at the simulator's physics rate",
            SimOptions::default().physics_rate,
            args.script.seconds(),
        ));
    }
    let plan = match read_plan(&args.plan, limits, &rates, reporter) {
        Ok(p) => p,
        Err(o) => return o,
    };
    warn_outside_world(&plan);
    if args.sim {
        return fly_sim(&plan, args, include, flown.as_ref(), reporter);
    }
    fly_live(&plan, args, reporter)
}

fn fly_sim(
    plan: &Plan,
    args: &FlyArgs,
    include: &[PathBuf],
    flown: Option<&stlc::output::OutputFile>,
    reporter: &Reporter,
) -> Outcome {
    // The mission first: a wrong mission file is an error before minutes of simulation.
    let (front, compiled) = match mission_for_plan(plan, args.mission.as_deref(), include) {
        Ok(m) => m,
        Err(FlightError::MissionErrors { diagnostics, path }) => {
            eprint!("{diagnostics}");
            return reporter.fail_plain(
                Outcome::InvalidInput,
                Code::PlanMissionMismatch,
                format!("`{}` has errors with the plan's parameters", path.display()),
            );
        }
        Err(e @ FlightError::Load(_)) => {
            return reporter.fail_plain(Outcome::UsageOrIo, Code::CannotRead, e.to_string());
        }
        Err(e) => return reporter.fail_plain(Outcome::InvalidInput, Code::PlanMissionMismatch, e.to_string()),
    };
    let options = SimOptions {
        via: args.via.via(),
        script: args.script.options(),
        wind: (args.wind.is_some() || args.gust > 0.0).then(|| Wind {
            mean: args.wind.unwrap_or([0.0; 3]),
            gust: args.gust,
            ..Wind::default()
        }),
        noise: args.noise.map(|[position, velocity]| Noise { position, velocity }),
        seed: args.seed,
        ..SimOptions::default()
    };
    let flight = match stlc_runtime::sim::fly(plan, &options) {
        Ok(f) => f,
        Err(e) => {
            let mut diag = Diagnostic::error(Code::SimulationFailed, format!("simulation: {e}"));
            if matches!(&e, SimError::Script(e) if too_long_for_memory(e)) {
                diag = diag.help("fly it with `--via stream`: streamed setpoints have no size limit");
            }
            return reporter.fail(Outcome::InvalidInput, diag, &SourceMap::new());
        }
    };
    let report = match flown_robustness(&compiled, &flight.flown, &front) {
        Ok(r) => r,
        Err(e) => return reporter.fail_plain(Outcome::InvalidInput, Code::SimulationFailed, e.to_string()),
    };
    if let Some(file) = flown {
        let text = stlc_runtime::trace::write_trace(&flight.flown, &plan.drone_names());
        if let Err(e) = file.write(text.as_bytes()) {
            return reporter.fail_plain(Outcome::UsageOrIo, Code::CannotWrite, e.to_string());
        }
    }
    if args.json {
        let json = serde_json::json!({
            "mission": plan.mission,
            "via": options.via.as_str(),
            "drones": flight.drones,
            "flown": {
                "robustness": report.robustness,
                "strict_robustness": report.strict_robustness,
                "satisfied": report.satisfied,
            },
            "plan": {
                "robustness": plan.robustness.sampled,
                "strict_robustness": plan.robustness.strict,
            },
        });
        outln!("{}", serde_json::to_string_pretty(&json).unwrap_or_default());
    } else {
        outln!(
            "simulated {} ({}, {}, {})",
            plan.mission,
            super::drone_count(plan.drones.len()),
            sim_path(&options),
            sim_disturbances(&options)
        );
        for d in &flight.drones {
            let t = &d.tracking;
            outln!(
                "  {:<14} position error max {:.4} m (t = {:.2} s), RMS {:.4} m; velocity error max {:.4} m/s, RMS {:.4} m/s{}",
                d.name,
                t.position_max,
                t.position_max_at,
                t.position_rms,
                t.velocity_max,
                t.velocity_rms,
                if d.landed { "" } else { "; did NOT land" }
            );
        }
        outln!(
            "flown: ρ(φ) = {:.4}, strict ρ(φ_s) = {:.4} (plan: {:.4}, {:.4}) — {}",
            report.robustness,
            report.strict_robustness,
            plan.robustness.sampled,
            plan.robustness.strict,
            if report.satisfied {
                "the flown trajectories satisfy the mission"
            } else {
                "the flown trajectories do NOT satisfy the mission"
            }
        );
    }
    if report.satisfied {
        Outcome::Success
    } else {
        Outcome::NotCertified
    }
}

/// How the simulated drones were flown, for the report's first line: the stream rate only
/// where setpoints are streamed (onboard playback never uses it).
fn sim_path(options: &SimOptions) -> String {
    match options.via {
        Via::Hl => "via hl".to_string(),
        Via::Stream => format!("via stream at {} Hz", options.script.stream_rate),
    }
}

/// The wind and noise the simulation ran with, in the flags' own units.
fn sim_disturbances(options: &SimOptions) -> String {
    let wind = match &options.wind {
        None => "no wind".to_string(),
        Some(w) => format!(
            "wind ({}, {}, {}) m/s with gusts of {} m/s",
            w.mean[0], w.mean[1], w.mean[2], w.gust
        ),
    };
    let noise = match &options.noise {
        None => "no sensor noise".to_string(),
        Some(n) => format!("sensor noise {} m position, {} m/s velocity", n.position, n.velocity),
    };
    format!("{wind}, {noise}")
}

#[cfg(not(feature = "crazyflie"))]
fn fly_live(_plan: &Plan, _args: &FlyArgs, reporter: &Reporter) -> Outcome {
    reporter.fail_plain(
        Outcome::UsageOrIo,
        Code::InvalidUsage,
        "this stlc was built without live flight; rebuild with `cargo build --release -p stlc --features crazyflie` (or use --sim)",
    )
}

#[cfg(feature = "crazyflie")]
fn fly_live(plan: &Plan, args: &FlyArgs, reporter: &Reporter) -> Outcome {
    super::live::fly(
        plan,
        args.via.via(),
        &args.script.options(),
        &args.uri,
        args.json,
        reporter,
    )
}

/// Whether the upload image of a plan does not fit the drone's trajectory memory: a plan too
/// long for `hl`, which the stream (and Crazyswarm's own upload) still carries.
fn too_long_for_memory(e: &ScriptError) -> bool {
    matches!(
        e,
        ScriptError::Wire {
            source: WireError::DoesNotFit { .. },
            ..
        }
    )
}
