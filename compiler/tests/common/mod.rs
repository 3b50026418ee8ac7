//! Helpers shared by the integration tests and the benchmark: programmatic missions, formula
//! constructors, and the oracle — a direct evaluator of the un-normalised [`Formula`] written as
//! plain loops over the `docs/semantics.md` §3 table, independent of the IR.
#![allow(dead_code)]

pub mod random;

use stlc::check::formula::*;
use stlc::source::Span;

pub fn iv(lo: f64, hi: f64, lo_open: bool, hi_open: bool) -> Interval {
    Interval {
        lo,
        hi,
        lo_open,
        hi_open,
        span: Span::new(0, (lo * 100.0) as usize, (hi * 100.0) as usize + 1),
    }
}
pub fn closed(lo: f64, hi: f64) -> Interval {
    iv(lo, hi, false, false)
}
pub fn f(kind: FormulaKind) -> Formula {
    Formula {
        kind,
        span: Span::default(),
        call: None,
    }
}
pub fn tt() -> Formula {
    f(FormulaKind::True)
}
pub fn ff() -> Formula {
    f(FormulaKind::False)
}
pub fn not(a: Formula) -> Formula {
    f(FormulaKind::Not(Box::new(a)))
}
pub fn and(v: Vec<Formula>) -> Formula {
    f(FormulaKind::And(v))
}
pub fn or(v: Vec<Formula>) -> Formula {
    f(FormulaKind::Or(v))
}
pub fn implies(a: Formula, b: Formula) -> Formula {
    f(FormulaKind::Implies(Box::new(a), Box::new(b)))
}
pub fn always(i: Interval, a: Formula) -> Formula {
    f(FormulaKind::Always(i, Box::new(a)))
}
pub fn eventually(i: Interval, a: Formula) -> Formula {
    f(FormulaKind::Eventually(i, Box::new(a)))
}
pub fn until(i: Interval, a: Formula, b: Formula) -> Formula {
    f(FormulaKind::Until(i, Box::new(a), Box::new(b)))
}
pub fn pred(p: Predicate) -> Formula {
    f(FormulaKind::Pred(p))
}
/// `c·(drone.axis) + constant >= 0`.
pub fn axis_ge(drone: usize, axis: u8, c: f64, constant: f64) -> Formula {
    pred(Predicate::Affine(Affine {
        terms: vec![(
            Signal {
                drone,
                kind: SignalKind::Pos(axis),
            },
            c,
        )],
        constant,
        dim: Dim::Length,
    }))
}
pub fn in_box(drone: usize, name: &str, lo: [f64; 3], hi: [f64; 3]) -> Formula {
    pred(Predicate::In {
        drone,
        region: Region {
            name: Some(name.into()),
            shape: Shape::Box(Aabb { lo, hi }),
        },
    })
}
pub fn in_ball(drone: usize, center: [f64; 3], radius: f64) -> Formula {
    pred(Predicate::In {
        drone,
        region: Region {
            name: None,
            shape: Shape::Ball { center, radius },
        },
    })
}
pub fn in_shape(drone: usize, shape: Shape) -> Formula {
    pred(Predicate::In {
        drone,
        region: Region { name: None, shape },
    })
}
pub fn separation(d: usize, e: usize, bound: f64) -> Formula {
    pred(Predicate::Dist {
        drone: d,
        target: DistTarget::Drone(e),
        op: DistOp::AtLeast,
        bound,
    })
}

pub fn drone(i: usize, vmax: f64, amax: f64) -> Drone {
    Drone {
        name: format!("drones[{i}]"),
        fleet: 0,
        vmax: [vmax; 3],
        amax: [amax; 3],
        start: None,
        speed: None,
        accel: None,
        altitude: None,
    }
}

pub fn mission(
    drones: usize,
    spec: Formula,
    horizon: f64,
    tf: f64,
    h: f64,
    kind: SmoothingKind,
    k: Option<f64>,
) -> Mission {
    Mission {
        name: "test".into(),
        file: 0,
        params: vec![],
        world: Aabb {
            lo: [-2.0, -2.0, 0.0],
            hi: [2.0, 2.0, 2.0],
        },
        world_span: Span::default(),
        regions: vec![],
        region_sets: vec![],
        drones: (0..drones).map(|i| drone(i, 1.0, 2.0)).collect(),
        fleets: vec![Fleet {
            name: "drones".into(),
            first: 0,
            count: drones,
            indexed: true,
            span: Span::default(),
        }],
        plan: PlanSettings {
            horizon,
            horizon_span: Span::new(0, 1, 2),
            waypoint_period: tf,
            sample_period: h,
            motion: Motion::StopAndGo,
            smoothing: Smoothing { kind, k },
            terminal_velocity_zero: false,
            guarantee: Guarantee::Continuous,
            span: Span::default(),
        },
        spec,
        objective: None,
        hints: vec![],
    }
}

/// The paper's reach-avoid (Fly-by-Logic §VI): world [-2,2]²×[0,2], goal [1.5,2]²×[0.5,1],
/// unsafe [-1,1]²×[0,1]; per drone □[0,6]¬unsafe ∧ ◇[0,6]goal; separation 0.1 m for all pairs;
/// T = 6, Tf = 1, dt' = 0.05, vmax 1, amax 2.
pub fn reach_avoid(d: usize) -> Mission {
    let goal = ([1.5, 1.5, 0.5], [2.0, 2.0, 1.0]);
    let unsafe_ = ([-1.0, -1.0, 0.0], [1.0, 1.0, 1.0]);
    let t = closed(0.0, 6.0);
    let mut per_drone = Vec::new();
    for i in 0..d {
        per_drone.push(and(vec![
            always(t, not(in_box(i, "unsafe", unsafe_.0, unsafe_.1))),
            eventually(t, in_box(i, "goal", goal.0, goal.1)),
        ]));
    }
    let mut pairs = Vec::new();
    for i in 0..d {
        for j in i + 1..d {
            pairs.push(always(t, separation(i, j, 0.1)));
        }
    }
    let mut all = vec![and(per_drone)];
    if !pairs.is_empty() {
        all.push(and(pairs));
    }
    let mut m = mission(d, and(all), 6.0, 1.0, 0.05, SmoothingKind::Sound, None);
    m.name = "reach_avoid".into();
    m.regions = vec![
        NamedRegion {
            name: "goal".into(),
            shape: Shape::Box(Aabb { lo: goal.0, hi: goal.1 }),
            span: Span::default(),
        },
        NamedRegion {
            name: "unsafe".into(),
            shape: Shape::Box(Aabb {
                lo: unsafe_.0,
                hi: unsafe_.1,
            }),
            span: Span::default(),
        },
    ];
    m
}

/// A small deterministic generator (splitmix64) for structured random cases.
#[derive(Clone, Debug)]
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
    pub fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
}

/// A sampled signal for the oracle: positions and velocities per drone and sample.
pub struct Signal2 {
    pub pos: Vec<Vec<[f64; 3]>>,
    pub vel: Vec<Vec<[f64; 3]>>,
}

impl Signal2 {
    pub fn from_flat(drones: usize, samples: usize, pos: &[f64], vel: &[f64]) -> Signal2 {
        let get = |v: &[f64], d: usize, i: usize| {
            let b = (d * samples + i) * 3;
            if v.is_empty() {
                [0.0; 3]
            } else {
                [v[b], v[b + 1], v[b + 2]]
            }
        };
        Signal2 {
            pos: (0..drones)
                .map(|d| (0..samples).map(|i| get(pos, d, i)).collect())
                .collect(),
            vel: (0..drones)
                .map(|d| (0..samples).map(|i| get(vel, d, i)).collect())
                .collect(),
        }
    }
}

/// j·h ∈ I, with endpoints equal within a relative 1e-9 of the sample index.
pub fn in_interval(j: usize, h: f64, i: &Interval) -> bool {
    let x = j as f64;
    let (a, b) = (i.lo / h, i.hi / h);
    let eq = |y: f64| (x - y).abs() <= 1e-9 * y.abs().max(1.0);
    let lo_ok = if eq(a) { !i.lo_open } else { x > a };
    let hi_ok = if eq(b) { !i.hi_open } else { x < b };
    lo_ok && hi_ok
}

pub fn oracle_pred(p: &Predicate, s: &Signal2, t: usize) -> f64 {
    match p {
        Predicate::In { drone, region } => {
            let q = s.pos[*drone][t];
            match &region.shape {
                Shape::Box(b) => (0..3)
                    .map(|a| (q[a] - b.lo[a]).min(b.hi[a] - q[a]))
                    .fold(f64::INFINITY, f64::min),
                Shape::PlanarBox { lo, hi } => (0..2)
                    .map(|a| (q[a] - lo[a]).min(hi[a] - q[a]))
                    .fold(f64::INFINITY, f64::min),
                Shape::Ball { center, radius } => radius - dist(q, *center),
                Shape::Cylinder { center, radius, z } => {
                    let side = radius - ((q[0] - center[0]).powi(2) + (q[1] - center[1]).powi(2)).sqrt();
                    side.min(z_depth(*z, q[2]))
                }
                // Counter-clockwise vertices: the depth behind edge (a, b) is cross(b − a, q − a)/|b − a|.
                Shape::Prism { points, z } => (0..points.len())
                    .map(|i| {
                        let (a, b) = (points[i], points[(i + 1) % points.len()]);
                        let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
                        (ex * (q[1] - a[1]) - ey * (q[0] - a[0])) / (ex * ex + ey * ey).sqrt()
                    })
                    .fold(z_depth(*z, q[2]), f64::min),
                Shape::Polytope { normals, offsets } => normals
                    .iter()
                    .zip(offsets)
                    .map(|(n, b)| (b - (n[0] * q[0] + n[1] * q[1] + n[2] * q[2])) / dist(*n, [0.0; 3]))
                    .fold(f64::INFINITY, f64::min),
            }
        }
        Predicate::Affine(a) => {
            a.terms
                .iter()
                .map(|(sig, c)| {
                    c * match sig.kind {
                        SignalKind::Pos(ax) => s.pos[sig.drone][t][ax as usize],
                        SignalKind::Vel(ax) => s.vel[sig.drone][t][ax as usize],
                    }
                })
                .sum::<f64>()
                + a.constant
        }
        Predicate::Dist {
            drone,
            target,
            op,
            bound,
        } => {
            let q = match target {
                DistTarget::Drone(e) => s.pos[*e][t],
                DistTarget::Point(p) => *p,
            };
            let d = dist(s.pos[*drone][t], q);
            match op {
                DistOp::AtLeast => d - bound,
                DistOp::AtMost => bound - d,
            }
        }
    }
}

/// min(z − lo, hi − z), or +∞ without a vertical range.
fn z_depth(z: Option<[f64; 2]>, q: f64) -> f64 {
    z.map_or(f64::INFINITY, |[lo, hi]| (q - lo).min(hi - q))
}

pub fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The oracle: ρ(φ, t) on samples at period `h`, straight from the `docs/semantics.md` §3 table
/// (with ±∞ for ⊤/⊥).
/// `last` is the last sample index; reading past it panics, so horizon bugs surface.
pub fn oracle(phi: &Formula, s: &Signal2, h: f64, t: usize) -> f64 {
    let last = s.pos[0].len() - 1;
    let window = |i: &Interval| -> Vec<usize> {
        let max = (i.hi / h).ceil() as usize + 1;
        (0..=max).filter(|&j| in_interval(j, h, i)).collect()
    };
    match &phi.kind {
        FormulaKind::True => f64::INFINITY,
        FormulaKind::False => f64::NEG_INFINITY,
        FormulaKind::Pred(p) => {
            assert!(t <= last, "read past the trace: {t} > {last}");
            oracle_pred(p, s, t)
        }
        FormulaKind::Not(a) => -oracle(a, s, h, t),
        FormulaKind::And(v) => v.iter().map(|a| oracle(a, s, h, t)).fold(f64::INFINITY, f64::min),
        FormulaKind::Or(v) => v.iter().map(|a| oracle(a, s, h, t)).fold(f64::NEG_INFINITY, f64::max),
        FormulaKind::Implies(a, b) => (-oracle(a, s, h, t)).max(oracle(b, s, h, t)),
        FormulaKind::Always(i, a) => window(i)
            .iter()
            .map(|j| oracle(a, s, h, t + j))
            .fold(f64::INFINITY, f64::min),
        FormulaKind::Eventually(i, a) => window(i)
            .iter()
            .map(|j| oracle(a, s, h, t + j))
            .fold(f64::NEG_INFINITY, f64::max),
        FormulaKind::Until(i, a, b) => {
            let mut best = f64::NEG_INFINITY;
            for j in window(i) {
                let mut inner = oracle(b, s, h, t + j);
                for l in 0..j {
                    inner = inner.min(oracle(a, s, h, t + l));
                }
                best = best.max(inner);
            }
            best
        }
    }
}
