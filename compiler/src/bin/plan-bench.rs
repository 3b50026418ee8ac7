//! The planning benchmark: user-style missions (`examples/bench/*.fbl`, or `DIR/*.fbl` with
//! `--dir`), not the paper's.
//!
//! `cargo run --release -p stlc --bin plan-bench -- [--runs R] [--mode boolean|robust|both]
//! [--multistart N] [--search mission|lse-stages] [--qp auto|clarabel|dense-ipm|both] [--dir DIR] [--only NAME]...`
//!
//! Every mission is planned R times with the default planner settings (plus the flags given),
//! single-threaded. Run r starts from: the mission's `NAME.starts.json` or the drones' declared
//! starts, moved by seeded noise of up to ±0.25 m in x and y for r > 0 (redrawn while inside a
//! region; z is kept because altitude bands pin it at t = 0); or, when neither exists, `random_starts` with seed r. Printed
//! per mission and mode: certified runs (exact ρ(φ_s) > 0, the continuous-time certificate),
//! median and largest in-process time (compile + plan), mean exact sampled ρ(φ) (ρ*), and how
//! many plans stay inside the world box on a 1 ms grid.
//!
//! `--qp both` plans every run once per QP solver, alternating within the run so that both see
//! the same load, and ends with the ratio of the solvers' median times per mission and mode
//! (Clarabel / dense IPM). A mission the dense IPM refuses (Euclidean bounds) is skipped for it.

use std::path::{Path, PathBuf};
use std::time::Instant;
use stlc_runtime::mission::MissionInfo;
use stlc_runtime::optimize::{
    Mode, Plan, PlannerOptions, QpSolver, SearchSmoothing, SplitMix64, StartOptions, random_starts,
};
use stlc_runtime::trajectory::{Piece, Trajectory};

struct Run {
    seconds: f64,
    certified: bool,
    rho: f64,
    inside: bool,
}

fn starts_for(dir: &Path, stem: &str, info: &MissionInfo, run: u64) -> Result<Vec<[f64; 3]>, String> {
    let names: Vec<String> = info.drones.iter().map(|d| d.name.clone()).collect();
    let file = dir.join(format!("{stem}.starts.json"));
    let base: Option<Vec<[f64; 3]>> = if file.exists() {
        let text = std::fs::read_to_string(&file).map_err(|e| e.to_string())?;
        Some(stlc::planning::parse_starts(&text, &names).map_err(|e| format!("{}: {e}", file.display()))?)
    } else {
        info.drones.iter().map(|d| d.start).collect()
    };
    let Some(base) = base else {
        return random_starts(info, run, &StartOptions::default()).map_err(|e| e.to_string());
    };
    if run == 0 {
        return Ok(base);
    }
    let mut rng = SplitMix64::stream(0x5eed, run);
    let w = info.world;
    Ok(base
        .iter()
        .map(|p| {
            for _ in 0..50 {
                // Horizontal only: altitude bands often pin z at t = 0.
                let q: [f64; 3] = std::array::from_fn(|a| match a {
                    2 => p[a],
                    _ => (p[a] + rng.uniform(-0.25, 0.25)).clamp(w.lo[a], w.hi[a]),
                });
                if !info.regions.iter().any(|r| r.shape.contains(q)) {
                    return q;
                }
            }
            *p
        })
        .collect())
}

/// Whether every drone's pieces stay inside the world box on a 1 ms grid.
fn inside_world(info: &MissionInfo, plan: &Plan) -> bool {
    let w = info.world;
    plan.drones.iter().all(|d| {
        let pieces = d
            .pieces
            .iter()
            .map(|p| Piece {
                duration: p.duration,
                coeffs: [p.x, p.y, p.z],
            })
            .collect();
        let Ok(t) = Trajectory::new(pieces) else { return false };
        let n = (info.horizon() / 1e-3).round() as usize;
        (0..=n).all(|i| {
            t.eval(i as f64 * 1e-3)
                .map(|s| (0..3).all(|a| s.pos[a] >= w.lo[a] - 1e-6 && s.pos[a] <= w.hi[a] + 1e-6))
                .unwrap_or(false)
        })
    })
}

fn run_one(path: &Path, mode: Mode, run: u64, base: &PlannerOptions) -> Result<Run, String> {
    let t0 = Instant::now();
    let mut front = stlc::driver::check_path(path, &[]).map_err(|e| e.to_string())?;
    let compiled = front
        .compile()
        .ok_or_else(|| front.diagnostics.render(&front.sources, false))?;
    let mission = front.mission.as_ref().ok_or("no mission")?;
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or_default();
    let starts = starts_for(path.parent().unwrap_or(Path::new(".")), stem, &compiled.info, run)?;
    let options = PlannerOptions {
        mode,
        threads: 1,
        ..base.clone()
    };
    let plan = stlc::planning::plan(&compiled, mission, &starts, options).map_err(|e| e.to_string())?;
    let seconds = t0.elapsed().as_secs_f64();
    Ok(Run {
        seconds,
        certified: plan.robustness.certified,
        rho: plan.robustness.sampled,
        inside: inside_world(&compiled.info, &plan),
    })
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

const USAGE: &str = "\
plan-bench [--runs R (5)] [--mode boolean|robust|both (both)] [--multistart N (1)]
           [--search mission|lse-stages] [--qp auto|clarabel|dense-ipm|both] [--dir DIR] [--only NAME]...
Plans every mission of examples/bench/ (or DIR) R times, single-threaded, and prints per mission
and mode the certified runs, the median and largest time, the mean robustness and the plans that
stay in the world box; --qp both also prints the solvers' time ratios.";

/// A flag's count, or a usage error: a typo must not silently run the default.
fn number<T: std::str::FromStr>(flag: &str, value: &str) -> T {
    value
        .parse()
        .unwrap_or_else(|_| usage_error(&format!("{flag} takes a whole number, not `{value}`")))
}

fn usage_error(message: &str) -> ! {
    eprintln!("error: {message} (try --help)");
    std::process::exit(2)
}

fn main() {
    let mut runs = 5u64;
    let mut modes = vec![Mode::Boolean, Mode::Robust];
    let mut only: Vec<String> = Vec::new();
    let mut options = PlannerOptions::default();
    let mut solvers = vec![options.qp.solver];
    let mut dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../examples/bench");
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().unwrap_or_default();
        match a.as_str() {
            "--runs" => runs = number(&a, &value()),
            "--multistart" => options.starts = number(&a, &value()),
            "--mode" => {
                modes = match value().as_str() {
                    "boolean" => vec![Mode::Boolean],
                    "robust" => vec![Mode::Robust],
                    "both" => vec![Mode::Boolean, Mode::Robust],
                    other => usage_error(&format!("--mode takes boolean, robust or both, not `{other}`")),
                }
            }
            "--search" => {
                options.search = match value().as_str() {
                    "lse-stages" => SearchSmoothing::LseStages,
                    "mission" => SearchSmoothing::Mission,
                    other => usage_error(&format!("--search takes mission or lse-stages, not `{other}`")),
                }
            }
            "--qp" => {
                solvers = match value().as_str() {
                    "auto" => vec![QpSolver::Auto],
                    "clarabel" => vec![QpSolver::Clarabel],
                    "dense-ipm" => vec![QpSolver::DenseIpm],
                    "both" => vec![QpSolver::Clarabel, QpSolver::DenseIpm],
                    other => usage_error(&format!("--qp takes auto, clarabel, dense-ipm or both, not `{other}`")),
                }
            }
            "--only" => only.push(value()),
            "--dir" => dir = PathBuf::from(value()),
            "--help" | "-h" => {
                println!("{USAGE}");
                return;
            }
            other => usage_error(&format!("unknown argument `{other}`")),
        }
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.retain(|p| p.extension().is_some_and(|e| e == "fbl"));
    files.sort();
    println!(
        "runs {runs}, multistart {}, search {:?}, retries {} (defaults otherwise)\n",
        options.starts, options.search, options.retries
    );
    println!("| mission | mode | QP | certified | median time (s) | max time (s) | mean ρ* | inside world at 1 ms |");
    println!("|---|---|---|---|---|---|---|---|");
    let mut ratios = Vec::new();
    for path in &files {
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or_default()
            .to_string();
        if !only.is_empty() && !only.contains(&stem) {
            continue;
        }
        for &mode in &modes {
            let mut results: Vec<Vec<Run>> = solvers.iter().map(|_| Vec::new()).collect();
            for r in 0..runs {
                for (i, &solver) in solvers.iter().enumerate() {
                    let mut o = options.clone();
                    o.qp.solver = solver;
                    match run_one(path, mode, r, &o) {
                        Ok(x) => results[i].push(x),
                        Err(e) => eprintln!("{stem} {solver:?} run {r}: {e}"),
                    }
                }
            }
            let mut medians = Vec::new();
            for (results, solver) in results.iter().zip(&solvers) {
                let ok = results.iter().filter(|r| r.certified).count();
                let inside = results.iter().filter(|r| r.inside).count();
                let times: Vec<f64> = results.iter().map(|r| r.seconds).collect();
                let max = times.iter().copied().fold(0.0, f64::max);
                let rho = results.iter().map(|r| r.rho).sum::<f64>() / results.len().max(1) as f64;
                let med = median(times);
                medians.push(med);
                println!(
                    "| {stem} | {} | {} | {ok}/{} | {med:.4} | {max:.4} | {rho:.3} | {inside}/{} |",
                    if mode == Mode::Boolean { "boolean" } else { "robust" },
                    solver_name(*solver),
                    results.len(),
                    results.len()
                );
            }
            if let [clarabel, ipm] = medians.as_slice() {
                ratios.push((stem.clone(), mode, clarabel / ipm));
            }
        }
    }
    if !ratios.is_empty() {
        println!("\n| mission | mode | median Clarabel / median dense IPM |\n|---|---|---|");
        for (stem, mode, r) in &ratios {
            println!("| {stem} | {mode:?} | {r:.2} |");
        }
        let finite: Vec<f64> = ratios.iter().map(|r| r.2).filter(|r| r.is_finite()).collect();
        println!("\nmedian ratio over missions and modes: {:.2}", median(finite));
    }
}

fn solver_name(s: QpSolver) -> &'static str {
    match s {
        QpSolver::Auto => "auto",
        QpSolver::Clarabel => "clarabel",
        QpSolver::DenseIpm => "dense-ipm",
    }
}
