//! The paper's experiments (Tables I–III) as a benchmark program.
//!
//! `cargo run --release -p stlc --bin paper-tables -- [--runs R] [--table NAME]... [--paper-amax]`
//!
//! For every fleet size of every table it plans the mission from R seeded random starts
//! (`stlc_runtime::optimize::random_starts`, seed = run index) in Boolean and Robust mode, and
//! prints mean ± sd of the whole run time (compile + plan, as `stlc plan` does it minus process
//! start-up), mean ± sd of the exact sampled robustness ρ* of the Robust-mode plans, and the
//! success rate (exact sampled ρ(φ) > 0 *and* the continuous-time certificate), next to the
//! paper's own numbers. `--paper-amax` reproduces the looser acceleration bound the paper's
//! tables were most likely produced with (docs/trajectories.md §10: ≈ 3.73 × ā).

use std::path::PathBuf;
use std::time::Instant;
use stlc::check::Override;
use stlc_runtime::optimize::{Mode, PlannerOptions};

struct Row {
    d: usize,
    /// The paper's Boolean time, Robust time and ρ* (mean, sd).
    paper: [(f64, f64); 3],
}

struct Table {
    name: &'static str,
    title: &'static str,
    file: &'static str,
    stop_and_go: bool,
    rows: Vec<Row>,
}

fn r(d: usize, b: (f64, f64), rob: (f64, f64), rho: (f64, f64)) -> Row {
    Row {
        d,
        paper: [b, rob, rho],
    }
}

fn tables() -> Vec<Table> {
    vec![
        Table {
            name: "I",
            title: "Table I: reach-avoid, stop-and-go, T = 6 s",
            file: "reach_avoid.fbl",
            stop_and_go: true,
            rows: vec![
                r(1, (0.078, 0.004), (0.40, 0.018), (0.244, 0.0)),
                r(2, (0.099, 0.007), (1.313, 0.272), (0.198, 0.015)),
                r(3, (0.134, 0.015), (2.364, 0.354), (0.176, 0.018)),
                r(4, (0.181, 0.024), (3.423, 0.370), (0.160, 0.031)),
                r(5, (0.214, 0.023), (7.009, 3.177), (0.122, 0.058)),
            ],
        },
        Table {
            name: "II",
            title: "Table II: reach-avoid, free endpoint velocity, T = 6 s",
            file: "reach_avoid.fbl",
            stop_and_go: false,
            rows: vec![
                r(1, (0.081, 0.005), (0.32, 0.18), (0.247, 0.0)),
                r(2, (0.112, 0.016), (0.86, 0.15), (0.188, 0.026)),
                r(4, (0.244, 0.017), (1.88, 0.17), (0.149, 0.040)),
                r(5, (0.307, 0.056), (3.48, 0.56), (0.137, 0.018)),
                r(6, (0.439, 0.073), (9.08, 0.85), (0.102, 0.032)),
                r(8, (0.651, 0.042), (15.86, 2.15), (0.0734, 0.018)),
                r(10, (0.843, 0.077), (16.64, 1.30), (0.051, 0.017)),
                r(12, (1.123, 0.096), (23.99, 5.81), (0.033, 0.003)),
                r(16, (1.575, 0.114), (32.21, 6.25), (0.028, 0.005)),
            ],
        },
        Table {
            name: "III",
            title: "Table III: multi-mission, free endpoint velocity, T = 20 s",
            file: "multi_mission.fbl",
            stop_and_go: false,
            rows: vec![
                r(2, (0.33, 0.08), (4.93, 0.18), (0.2414, 0.0)),
                r(4, (0.65, 0.10), (16.11, 4.05), (0.2158, 0.0658)),
                r(6, (2.38, 0.28), (24.83, 7.50), (0.1531, 0.0497)),
                r(8, (20.82, 4.23), (32.87, 2.26), (0.0845, 0.0025)),
            ],
        },
    ]
}

#[derive(Default)]
struct Stats {
    values: Vec<f64>,
}

impl Stats {
    fn push(&mut self, v: f64) {
        self.values.push(v);
    }
    fn mean(&self) -> f64 {
        self.values.iter().sum::<f64>() / self.values.len().max(1) as f64
    }
    fn sd(&self) -> f64 {
        let n = self.values.len();
        if n < 2 {
            return 0.0;
        }
        let m = self.mean();
        (self.values.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    }
    fn show(&self, digits: usize) -> String {
        if self.values.is_empty() {
            "—".into()
        } else {
            format!("{:.*} ± {:.*}", digits, self.mean(), digits, self.sd())
        }
    }
}

struct Outcome {
    seconds: f64,
    rho: f64,
    success: bool,
}

fn run_once(
    source: &str,
    d: usize,
    mode: Mode,
    seed: u64,
    paper_amax: bool,
    stop_and_go: bool,
) -> Result<Outcome, String> {
    let started = Instant::now();
    let mut overrides = vec![Override::parse(&format!("D={d}")).map_err(|e| e.to_string())?];
    if paper_amax {
        // ā = 2 m/s² with the authors' constant bug is ≈ 3.73 × 2; stop-and-go's 1 m step is
        // v̄ = 1.875 m/s, ā = 5.77 m/s² (docs/trajectories.md §4).
        let (v, a) = if stop_and_go {
            ("1.875", "5.7735")
        } else {
            ("1", "7.4641")
        };
        overrides.push(Override::parse(&format!("vmax={v}")).map_err(|e| e.to_string())?);
        overrides.push(Override::parse(&format!("amax={a}")).map_err(|e| e.to_string())?);
    }
    let mut front = stlc::driver::check_bytes("mission.fbl", source.as_bytes(), &overrides);
    let compiled = front
        .compile()
        .ok_or_else(|| front.diagnostics.render(&front.sources, false))?;
    let mission = front.mission.as_ref().ok_or("no mission")?;
    let starts = stlc::planning::start_positions(&compiled, mission, &stlc::planning::Starts::Random(seed))
        .map_err(|e| e.to_string())?;
    let options = PlannerOptions {
        mode,
        threads: 1,
        ..PlannerOptions::default()
    };
    let plan = stlc::planning::plan(&compiled, mission, &starts, options).map_err(|e| e.to_string())?;
    Ok(Outcome {
        seconds: started.elapsed().as_secs_f64(),
        rho: plan.robustness.sampled,
        success: plan.robustness.satisfied && plan.robustness.certified,
    })
}

fn main() {
    let mut runs = 100usize;
    let mut only: Vec<String> = Vec::new();
    let mut paper_amax = false;
    let mut max_d = usize::MAX;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--runs" => runs = args.next().and_then(|v| v.parse().ok()).unwrap_or(runs),
            "--table" => only.extend(args.next()),
            "--paper-amax" => paper_amax = true,
            "--max-drones" => max_d = args.next().and_then(|v| v.parse().ok()).unwrap_or(max_d),
            "--help" | "-h" => {
                println!(
                    "paper-tables [--runs R (100)] [--table I|II|III]... [--max-drones D] [--paper-amax]\n\
                     Plans the paper's scenarios from R seeded random starts per fleet size in both modes."
                );
                return;
            }
            other => {
                eprintln!("error: unknown argument `{other}` (try --help)");
                std::process::exit(2);
            }
        }
    }
    let examples = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../examples");
    println!("# stlc on the paper's scenarios");
    println!();
    println!(
        "R = {runs} seeded random starts per row (seed = run index), single-threaded, release build; \
         bounds {}.",
        if paper_amax {
            "as the paper's code effectively used (--paper-amax)"
        } else {
            "v̄ = 1 m/s, ā = 2 m/s² per axis"
        }
    );
    println!("Times are whole runs (compile + plan) in seconds; success = sampled ρ(φ) > 0 and the certificate.");
    for table in tables() {
        if !only.is_empty() && !only.iter().any(|t| t == table.name) {
            continue;
        }
        let path = examples.join(table.file);
        let mut source = match std::fs::read_to_string(&path) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("error: cannot read `{}`: {e}", path.display());
                std::process::exit(2);
            }
        };
        if table.stop_and_go {
            source = source.replace("motion = free_velocity", "motion = stop_and_go");
        }
        println!();
        println!("## {}", table.title);
        println!();
        println!(
            "| D | Boolean time (stlc) | paper | Robust time (stlc) | paper | ρ* (stlc) | paper | success B / R |"
        );
        println!("|---|---|---|---|---|---|---|---|");
        for row in table.rows.iter().filter(|r| r.d <= max_d) {
            let mut b = Stats::default();
            let mut rb = Stats::default();
            let mut rho = Stats::default();
            let (mut ok_b, mut ok_r, mut failures) = (0, 0, Vec::new());
            for run in 0..runs {
                for mode in [Mode::Boolean, Mode::Robust] {
                    match run_once(&source, row.d, mode, run as u64, paper_amax, table.stop_and_go) {
                        Ok(o) => {
                            if mode == Mode::Boolean {
                                b.push(o.seconds);
                                ok_b += o.success as usize;
                            } else {
                                rb.push(o.seconds);
                                rho.push(o.rho);
                                ok_r += o.success as usize;
                            }
                        }
                        Err(e) => failures.push(e),
                    }
                }
            }
            let p = &row.paper;
            println!(
                "| {} | {} | {:.3} ± {:.3} | {} | {:.2} ± {:.2} | {} | {:.3} ± {:.3} | {}% / {}% |",
                row.d,
                b.show(4),
                p[0].0,
                p[0].1,
                rb.show(4),
                p[1].0,
                p[1].1,
                rho.show(3),
                p[2].0,
                p[2].1,
                100 * ok_b / runs.max(1),
                100 * ok_r / runs.max(1)
            );
            if let Some(first) = failures.first() {
                eprintln!("D = {}: {} runs failed; first: {first}", row.d, failures.len());
            }
        }
    }
}
