//! A hand-coded reach-avoid specification for the planner's tests and benchmark, written as
//! plain loops so that it checks the planner independently of the compiler's evaluator:
//!
//! φ = ⋀_d (□ ¬(p_d ∈ Unsafe) ∧ ◇ (p_d ∈ Goal)) ∧ ⋀_{d<e} □ (‖p_d − p_e‖ ≥ δ)
//!
//! with φ_s tightening every predicate by `margin` and narrowing ◇ by one sample at each end.
//! Smooth robustness is the sound kind (SMIN for min, LME for max) over one flat root min.
#![allow(dead_code)]

use stlc_runtime::mission::{
    Aabb, DroneInfo, MissionInfo, Motion, RegionInfo, SampleGrid, Shape, SmoothingInfo, SmoothingKind,
};
use stlc_runtime::spec::{SampleGradient, Samples, Specification};

pub const GOAL: Aabb = Aabb {
    lo: [1.5, 1.5, 0.5],
    hi: [2.0, 2.0, 1.0],
};
pub const UNSAFE: Aabb = Aabb {
    lo: [-1.0, -1.0, 0.0],
    hi: [1.0, 1.0, 1.5],
};
pub const WORLD: Aabb = Aabb {
    lo: [-2.0, -2.0, 0.0],
    hi: [2.0, 2.0, 2.0],
};

#[derive(Clone, Debug)]
pub struct ReachAvoid {
    pub info: MissionInfo,
    pub separation: f64,
    /// Predicate tightening of φ_s (m).
    pub margin: f64,
}

/// The paper's reach-avoid: N = 6, Tf = 1 s, free velocity, v̄ = 1, ā = 2.
pub fn mission(drones: usize, sample_period: f64) -> ReachAvoid {
    mission_over(drones, sample_period, 6.0)
}

/// The same mission over `horizon` seconds (N = horizon / 1 s segments).
pub fn mission_over(drones: usize, sample_period: f64, horizon: f64) -> ReachAvoid {
    let samples = (horizon / sample_period).round() as usize + 1;
    let terms = 2 * drones + drones * (drones - 1) / 2;
    let path = (terms as f64).ln() + (samples as f64).ln() + 6f64.ln();
    let grid = SampleGrid::new(1.0, sample_period, horizon).expect("a valid grid");
    let drone_infos = (0..drones)
        .map(|d| DroneInfo::new(format!("drones[{d}]"), [1.0; 3], [2.0; 3]))
        .collect();
    let smoothing = SmoothingInfo {
        kind: SmoothingKind::Sound,
        k: path / 0.05,
        lower_path: path,
        upper_path: 0.0,
    };
    let info = MissionInfo::new(
        format!("reach_avoid_{drones}"),
        drone_infos,
        WORLD,
        grid,
        Motion::FreeVelocity,
        smoothing,
    )
    .with_regions(vec![
        RegionInfo {
            name: "Goal".into(),
            shape: Shape::Box(GOAL),
        },
        RegionInfo {
            name: "Unsafe".into(),
            shape: Shape::Box(UNSAFE),
        },
    ])
    .with_max_separation(0.1);
    ReachAvoid {
        info,
        separation: 0.1,
        margin: sample_period,
    }
}

/// Signed distance-like margins of p to the box faces: `inside` = min over faces of the
/// depth, `outside` = max over faces of the excess. Per face: (value, axis, sign).
fn faces(b: &Aabb, p: &[f64], inside: bool) -> [(f64, usize, f64); 6] {
    std::array::from_fn(|f| {
        let (a, upper) = (f / 2, f % 2 == 1);
        let (v, s) = match (inside, upper) {
            (true, false) => (p[a] - b.lo[a], 1.0),
            (true, true) => (b.hi[a] - p[a], -1.0),
            (false, false) => (b.lo[a] - p[a], -1.0),
            (false, true) => (p[a] - b.hi[a], 1.0),
        };
        (v, a, s)
    })
}

/// SMIN (`max = false`) or LME (`max = true`) at sharpness k, with its softmax weights; the
/// exact min/max with a one-hot weight when k is infinite.
fn soft(vals: &[f64], k: f64, max: bool, w: &mut Vec<f64>) -> f64 {
    w.clear();
    let sign = if max { 1.0 } else { -1.0 };
    let m = vals.iter().map(|v| sign * v).fold(f64::NEG_INFINITY, f64::max);
    if k.is_infinite() {
        let i = vals.iter().position(|v| sign * v == m).unwrap();
        w.extend((0..vals.len()).map(|j| if j == i { 1.0 } else { 0.0 }));
        return sign * m;
    }
    let mut s = 0.0;
    for v in vals {
        let e = (k * (sign * v - m)).exp();
        w.push(e);
        s += e;
    }
    w.iter_mut().for_each(|e| *e /= s);
    let lse = m + s.ln() / k;
    if max { lse - (vals.len() as f64).ln() / k } else { -lse }
}

impl ReachAvoid {
    /// ρ (k = ∞) or ρ̃_k of φ (`strict = false`) or φ_s, with the position gradient if asked.
    pub fn eval(&self, pos: &[f64], k: f64, strict: bool, grad: Option<&mut [f64]>) -> f64 {
        let d_count = self.info.drones.len();
        let n = self.info.samples();
        let c = if strict { self.margin } else { 0.0 };
        let window = if strict { 1..n - 1 } else { 0..n };
        let p = |d: usize, i: usize| &pos[(d * n + i) * 3..(d * n + i) * 3 + 3];
        let mut w = Vec::new();
        // Each term: value, and the (sample coordinate, weight) list of its gradient.
        let mut terms: Vec<(f64, Vec<(usize, f64)>)> = Vec::new();
        for d in 0..d_count {
            for (region, inside) in [(&UNSAFE, false), (&GOAL, true)] {
                let samples: Vec<usize> = if inside {
                    window.clone().collect()
                } else {
                    (0..n).collect()
                };
                let mut per = Vec::with_capacity(samples.len());
                let mut per_grad = Vec::with_capacity(samples.len());
                for &i in &samples {
                    let f = faces(region, p(d, i), inside);
                    let vals: Vec<f64> = f.iter().map(|x| x.0 - c).collect();
                    let v = soft(&vals, k, !inside, &mut w);
                    per.push(v);
                    per_grad.push(
                        f.iter()
                            .zip(&w)
                            .map(|(&(_, a, s), &wf)| ((d * n + i) * 3 + a, s * wf))
                            .collect::<Vec<_>>(),
                    );
                }
                // □ over samples is a min; ◇ a max.
                let v = soft(&per, k, inside, &mut w);
                let g = per_grad
                    .iter()
                    .zip(&w)
                    .flat_map(|(gs, &wi)| gs.iter().map(move |&(j, x)| (j, x * wi)))
                    .collect();
                terms.push((v, g));
            }
        }
        for d in 0..d_count {
            for e in d + 1..d_count {
                let mut per = Vec::with_capacity(n);
                let mut per_grad = Vec::with_capacity(n);
                for i in 0..n {
                    let (a, b) = (p(d, i), p(e, i));
                    let diff = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
                    let dist = (diff[0] * diff[0] + diff[1] * diff[1] + diff[2] * diff[2])
                        .sqrt()
                        .max(1e-12);
                    per.push(dist - self.separation - c);
                    let mut g = Vec::with_capacity(6);
                    for (ax, &dx) in diff.iter().enumerate() {
                        g.push(((d * n + i) * 3 + ax, dx / dist));
                        g.push(((e * n + i) * 3 + ax, -dx / dist));
                    }
                    per_grad.push(g);
                }
                let v = soft(&per, k, false, &mut w);
                let g = per_grad
                    .iter()
                    .zip(&w)
                    .flat_map(|(gs, &wi)| gs.iter().map(move |&(j, x)| (j, x * wi)))
                    .collect();
                terms.push((v, g));
            }
        }
        let vals: Vec<f64> = terms.iter().map(|t| t.0).collect();
        let root = soft(&vals, k, false, &mut w);
        if let Some(g) = grad {
            g.fill(0.0);
            for ((_, tg), &wt) in terms.iter().zip(&w) {
                for &(j, x) in tg {
                    g[j] += wt * x;
                }
            }
        }
        root
    }
}

impl Specification for ReachAvoid {
    fn info(&self) -> &MissionInfo {
        &self.info
    }
    fn robustness(&mut self, s: Samples<'_>) -> f64 {
        self.eval(s.pos, f64::INFINITY, false, None)
    }
    fn strict_robustness(&mut self, s: Samples<'_>) -> f64 {
        self.eval(s.pos, f64::INFINITY, true, None)
    }
    fn smooth_robustness(&mut self, s: Samples<'_>, k: f64) -> f64 {
        self.eval(s.pos, k, true, None)
    }
    fn smooth_gradient(&mut self, s: Samples<'_>, k: f64, grad: SampleGradient<'_>) -> f64 {
        self.eval(s.pos, k, true, Some(grad.pos))
    }
}
