//! `stlc verify` and `stlc render`, and the verification `stlc plan` runs on its result: a
//! plan file back to its mission, checked on its pieces in dense time, drawn.

use super::{Common, Destination, Outcome, Reporter};
use std::path::{Path, PathBuf};
use stlc::check::formula::Mission;
use stlc::diag::Code;
use stlc::driver::{self, Frontend};
use stlc::output::OutputFile;
use stlc::passes::Compiled;
use stlc::render::{self, PlanDrone};
use stlc::source::SourceMap;
use stlc::verify::{self, Options, PlanVerification, Verdict};
use stlc_runtime::plan::{self, Plan};
use stlc_runtime::trajectory::Trajectory;

/// Rows of the margins table `stlc plan` prints.
pub const PLAN_MARGIN_ROWS: usize = 5;

/// Verifies a plan the planner just made, on `threads` threads (0: one per core), as many as
/// the planner was given.
pub fn check_plan(
    compiled: &Compiled,
    mission: &Mission,
    plan: &Plan,
    sources: &SourceMap,
    threads: usize,
) -> Result<PlanVerification, String> {
    let trajs = plan.trajectories().map_err(|e| e.to_string())?;
    let opts = Options::default().with_threads(threads);
    verify::verify_plan(compiled, mission, &trajs, Some(sources), &opts).map_err(|e| e.to_string())
}

/// Records the verification in the plan: `verified` (`None` when skipped),
/// `robustness.continuous_lower_bound` (`None` when skipped or unbounded) and `verification`.
pub fn record(plan: &mut Plan, v: Option<&PlanVerification>) {
    plan.verified = v.map(|v| v.verified);
    plan.robustness.continuous_lower_bound =
        v.and_then(|v| v.continuous_lower_bound.is_finite().then_some(v.continuous_lower_bound));
    plan.verification = v.map(|v| plan::Verification {
        verdict: v.verdict.as_str().to_string(),
        grid_cell: v.grid_cell,
        first_violation: v.first_violation.as_ref().map(|f| plan::FirstViolation {
            time: f.time,
            subformula: f.subformula.clone(),
            drones: f.drones.clone(),
            conjunct: f.conjunct,
        }),
    });
}

/// `stlc verify PLAN.json`.
#[derive(clap::Args, Debug)]
pub struct VerifyArgs {
    /// The plan (PLAN.json as `stlc plan -o` writes it).
    #[arg(value_name = "PLAN.json")]
    pub plan: PathBuf,
    /// The mission to verify against (default: the file the plan records, with its parameters;
    /// `--set` overrides them).
    #[arg(long, value_name = "FILE")]
    pub mission: Option<PathBuf>,
    /// Print the report as JSON (`verdict`, `verified`, `continuous_lower_bound`,
    /// `first_violation`, `margins`).
    #[arg(long)]
    pub json: bool,
}

/// `stlc render PLAN.json`.
#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// The plan (PLAN.json as `stlc plan -o` writes it).
    #[arg(value_name = "PLAN.json")]
    pub plan: PathBuf,
    /// The mission the plan is for (default: the file the plan records, with its parameters;
    /// `--set` overrides them).
    #[arg(long, value_name = "FILE")]
    pub mission: Option<PathBuf>,
    /// Top and side views with the robustness panel, as SVG.
    #[arg(long, value_name = "OUT.svg")]
    pub svg: Option<PathBuf>,
    /// The same picture as PNG.
    #[arg(long, value_name = "OUT.png")]
    pub png: Option<PathBuf>,
    /// One self-contained HTML page with an interactive 3-D view (works offline).
    #[arg(long, value_name = "OUT.html")]
    pub html: Option<PathBuf>,
}

/// A plan file read back with the mission it is checked against.
struct Loaded {
    plan: Plan,
    front: Frontend,
    compiled: Compiled,
    trajectories: Vec<Trajectory>,
}

fn mission_mismatch(plan: &Plan, file: &Path, found: &str, reporter: &Reporter) -> Outcome {
    reporter.fail_plain(
        Outcome::InvalidInput,
        Code::PlanMissionMismatch,
        format!(
            "the plan is for mission `{}`, `{}` is mission `{found}`",
            plan.mission,
            file.display()
        ),
    )
}

/// Reads PLAN.json and elaborates its mission (`--mission`, or the recorded file, with the
/// plan's parameters and then `--set`). Without `--mission` and `--set` it must be the mission
/// the plan was made for (name and hash); with them a different hash is a warning, since a
/// plan may be checked against a changed mission on purpose.
fn load_plan(path: &Path, mission: Option<&Path>, common: &Common, reporter: &Reporter) -> Result<Loaded, Outcome> {
    let plan = super::flight::read_plan(path, &common.limits(), &[], reporter)?;
    let file = match (mission, &plan.mission_file) {
        (Some(m), _) => m.to_path_buf(),
        (None, Some(f)) => PathBuf::from(f),
        (None, None) => {
            return Err(reporter.fail_plain(
                Outcome::UsageOrIo,
                Code::InvalidUsage,
                format!(
                    "`{}` does not record its mission file: give --mission FILE",
                    path.display()
                ),
            ));
        }
    };
    let mut overrides = stlc::flight::plan_overrides(&plan);
    overrides.extend(common.set.iter().cloned());
    let mut front = driver::check_path_with(&file, &overrides, &common.include)
        .map_err(|e| reporter.fail_plain(Outcome::UsageOrIo, Code::CannotRead, e.to_string()))?;
    let compiled = front.compile();
    if front.diagnostics.error_count() > 0
        && let Some(found) = stlc::flight::other_mission(&plan, &file, &common.include)
    {
        return Err(mission_mismatch(&plan, &file, &found, reporter));
    }
    if reporter.frontend(&front) {
        return Err(Outcome::InvalidInput);
    }
    let (Some(compiled), Some(m)) = (compiled, front.mission.as_ref()) else {
        return Err(Outcome::InvalidInput);
    };
    if m.name != plan.mission {
        return Err(mission_mismatch(&plan, &file, &m.name, reporter));
    }
    if let Some(recorded) = &plan.mission_hash {
        let found = stlc::planning::mission_hash(m);
        if &found != recorded {
            let message = format!(
                "the plan was made for another version of `{}` (it records {recorded}, the mission elaborates to {found})",
                file.display()
            );
            if mission.is_none() && common.set.is_empty() {
                return Err(reporter.fail_plain(
                    Outcome::InvalidInput,
                    Code::PlanMissionMismatch,
                    message + "; re-plan, or give --mission FILE to check against it anyway",
                ));
            }
            eprintln!("warning: {message}; checking the plan against the mission as given");
        }
    }
    let trajectories = plan.trajectories().map_err(|e| {
        reporter.fail_plain(
            Outcome::InvalidInput,
            Code::PlanFile,
            format!("{}: {e}", path.display()),
        )
    })?;
    Ok(Loaded {
        plan,
        front,
        compiled,
        trajectories,
    })
}

fn verify_loaded(l: &Loaded, reporter: &Reporter) -> Result<PlanVerification, Outcome> {
    let mission = l.front.mission.as_ref().ok_or(Outcome::InvalidInput)?;
    verify::verify_plan(
        &l.compiled,
        mission,
        &l.trajectories,
        Some(&l.front.sources),
        &Options::default(),
    )
    .map_err(|e| {
        reporter.fail_plain(
            Outcome::InvalidInput,
            Code::VerifyFailed,
            format!("cannot verify the plan against its mission: {e}"),
        )
    })
}

pub fn cmd_verify(args: &VerifyArgs, common: &Common, reporter: &Reporter) -> Outcome {
    let loaded = match load_plan(&args.plan, args.mission.as_deref(), common, reporter) {
        Ok(l) => l,
        Err(o) => return o,
    };
    let v = match verify_loaded(&loaded, reporter) {
        Ok(v) => v,
        Err(o) => return o,
    };
    let text = if args.json {
        serde_json::to_string_pretty(&v).unwrap_or_default() + "\n"
    } else {
        format!(
            "plan `{}` for mission {} ({}, {} s)\n{v}{}",
            args.plan.display(),
            loaded.plan.mission,
            super::drone_count(loaded.plan.drones.len()),
            stlc::ir::fmt_secs(loaded.plan.horizon),
            v.margins.table(usize::MAX, Some(&loaded.front.sources))
        )
    };
    match Destination::Stdout.write(&text, reporter) {
        Outcome::Success if !v.verified => Outcome::NotCertified,
        o => o,
    }
}

/// The one-line standing of a plan shown above its pictures.
fn headline(v: &PlanVerification) -> String {
    match (v.verdict, &v.first_violation) {
        (Verdict::Satisfied, _) => format!(
            "verified: satisfied in continuous time, ρ^c ≥ {:.4} m",
            v.continuous_lower_bound
        ),
        (Verdict::Violated, Some(f)) => format!("VIOLATED from t = {:.3} s: {}", f.time, f.subformula),
        (Verdict::Violated, None) => "VIOLATED".into(),
        (Verdict::Undecided, _) => "undecided: robustness is zero up to rounding".into(),
    }
}

pub fn cmd_render(args: &RenderArgs, common: &Common, reporter: &Reporter) -> Outcome {
    let wanted: Vec<(&PathBuf, &str)> = [(&args.svg, "svg"), (&args.png, "png"), (&args.html, "html")]
        .into_iter()
        .filter_map(|(p, k)| p.as_ref().map(|p| (p, k)))
        .collect();
    if wanted.is_empty() {
        return reporter.fail_plain(
            Outcome::UsageOrIo,
            Code::InvalidUsage,
            "nothing to draw: give --svg OUT.svg, --png OUT.png or --html OUT.html",
        );
    }
    // Every output is checked before any work.
    let mut outs = Vec::with_capacity(wanted.len());
    for (p, kind) in &wanted {
        match OutputFile::check(p) {
            Ok(f) => outs.push((f, *kind)),
            Err(e) => return reporter.fail_plain(Outcome::UsageOrIo, Code::CannotWrite, e.to_string()),
        }
    }
    let loaded = match load_plan(&args.plan, args.mission.as_deref(), common, reporter) {
        Ok(l) => l,
        Err(o) => return o,
    };
    let v = match verify_loaded(&loaded, reporter) {
        Ok(v) => v,
        Err(o) => return o,
    };
    let Some(mission) = loaded.front.mission.as_ref() else {
        return Outcome::InvalidInput;
    };
    let failed = |e: String| reporter.fail_plain(Outcome::InvalidInput, Code::RenderFailed, e);
    let conjuncts = match stlc::margins::conjuncts(mission, &loaded.compiled, Some(&loaded.front.sources)) {
        Ok(c) => c,
        Err(e) => return failed(e.to_string()),
    };
    let drones: Vec<PlanDrone> = loaded
        .plan
        .drones
        .iter()
        .zip(&loaded.trajectories)
        .map(|(d, t)| PlanDrone {
            name: d.name.clone(),
            waypoints: d.waypoints.clone(),
            trajectory: t.clone(),
        })
        .collect();
    let scene = match render::scene(mission, &drones, &conjuncts, &v.margins, headline(&v)) {
        Ok(s) => s,
        Err(e) => return failed(e.to_string()),
    };
    for (out, kind) in outs {
        let bytes = match kind {
            "svg" => render::plot::svg(&scene).map(String::into_bytes),
            "png" => render::plot::png(&scene),
            _ => Ok(render::html::html(&scene).into_bytes()),
        };
        let bytes = match bytes {
            Ok(b) => b,
            Err(e) => return failed(e.to_string()),
        };
        if let Err(e) = out.write(&bytes) {
            return reporter.fail_plain(Outcome::UsageOrIo, Code::CannotWrite, e.to_string());
        }
        let _ = std::io::Write::write_all(
            &mut std::io::stdout().lock(),
            format!("wrote {}\n", out.path().display()).as_bytes(),
        );
    }
    Outcome::Success
}
