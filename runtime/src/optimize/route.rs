//! The global initialiser: per-drone routes from the formula's structure
//! ([`crate::structure`]), time-parametrised to its windows.
//!
//! # From the formula to obligations
//!
//! The task tree is *strengthened* into plain obligations per drone, one set per combination
//! of choices:
//! - `eventually[a, b] (d in R)` → a **visit**: be at a point of R at some t ∈ [a, b];
//!   `eventually[a, b] always[0, h] (d in R)` a visit that **holds** h seconds;
//! - `always[a, b] !(d in R)` → **avoid** R during [a, b]; `always[a, b] (d in R)` → **stay**
//!   inside R during [a, b] (an altitude band, a corridor);
//! - `φ until[a, b] ψ` → ψ's visit, and φ's avoids last *until that visit*, whenever the
//!   schedule puts it (keys before doors);
//! - `always[a, b] eventually[c, d] ψ` (a patrol) → visits in consecutive windows of half the
//!   inner length, so that no gap between two visits exceeds d − c;
//! - a disjunction (either-or targets, `exists`, an implication) → one obligation set per
//!   branch, in the formula's order (each is a different start); `always` over a disjunction
//!   is strengthened to a disjunction of `always`s.
//!
//! Conditions the structure marks as "other" (separation, velocity bounds) are left to the
//! optimiser.
//!
//! # Routes: graph search on a rectilinear decomposition
//!
//! The world box is cut along every face of every avoided or stayed-in region (inflated by
//! `clearance`), and large cells are split further, into a non-uniform 3-D grid whose cells are
//! each entirely free or entirely inside an avoided box. A* over free cells finds an
//! obstacle-free corridor between two points; string pulling shortens it to a few straight
//! legs. In Robust mode, for fleets of at most `GuessOptions::timed_route_drones` drones, a
//! drone's first route searches for the corridor fastest to fly, not the shortest: a step
//! goes to any of the 26 neighbouring cells through free cells and costs its flight time at
//! the drone's top speed (per axis the displacement over the axis's bound, the largest of the
//! three, or the length over a Euclidean speed bound), ties going to the shorter corridor.
//! With per-axis bounds the two sides of an obstacle on the straight line can differ by
//! seconds, which decides whether a deadline is met with room to spare (on the paper's
//! multi-mission, the couriers' and scouts' margins), and face-adjacent steps alone could not
//! tell them apart: every staircase between two cells has the same length. We chose this over
//! sampling-based planners (RRT*, PRM) because the missions' regions
//! are boxes: the decomposition is exact for them, deterministic, and small (a few hundred
//! cells), so a search costs microseconds and needs no seed. Polytopes and prisms that every
//! choice avoids are kept out of by their own faces: the grid is cut finer across their
//! bounding box along the axes their faces lean along, a cell is blocked when it may meet the
//! grown shape (conservatively), and legs are clipped against the faces exactly, so that a
//! slanted wall blocks a band, not the box around it (which can cover the targets beside it).
//! Balls, cylinders, regions unbounded in z, and a polytope or prism only some choices avoid
//! (an implication's antecedent) are planned around through their bounding boxes within the
//! world (a polytope's: not at all), which is conservative; regions are visited or stayed in
//! through a box inside them ([`crate::mission::Shape::inner_box_within`]), and an aim in that
//! box that an avoided region covers moves to the nearest free point of the box (a goal with
//! furniture in it). Alternative routes in other homotopy classes
//! (left, right or over an obstacle) come from re-running the search with the cells of the
//! routes found so far penalised; these searches step between face neighbours and count
//! lengths, since a penalised search crosses most of the grid and its route is only meant to
//! differ.
//!
//! # Schedules
//!
//! Each drone's visits are taken earliest deadline first; visits with equal windows (targets
//! "in any order") nearest first, skipping those not reachable yet (a door still avoided).
//! Routes live on the plan's waypoint grid and are built from straight rest-to-rest moves whose
//! waypoints meet the feasibility rows by construction (`docs/trajectories.md` §4–§7): with
//! free velocity, a move's waypoint velocities follow a trapezoid in the per-axis speed bound
//! and the per-segment velocity change the acceleration row allows, taken as early as possible,
//! so that the spline between the waypoints runs exactly along the route's obstacle-free
//! polyline and phase 1 has nothing to project. A drone arrives at the first waypoint inside a
//! visit's window (less `GuessOptions::window_margin`), leaving the previous aim as late as that
//! allows, holds as long as asked, and waits there. A visit counts as made when a sample in its
//! window (narrowed as strictification narrows it) is inside the region by half the clearance.
//! A visit that would be late is flown through instead: on past the aim (along the way in, or
//! toward the next aim) with consecutive moves overlapped in time (the waypoints are linear in
//! the velocities, so overlapping moves add up), as long as the bounds hold, the overlapped
//! route keeps clear of the avoided regions by the strictification margin and the visits
//! before stay made.
//!
//! Each drone aims at the point of its visit's region nearest to halfway to its next visit
//! (else, when that is late, the point nearest to it), inside the region by the clearance;
//! drones sharing a region aim into disjoint cells of it, apart by the separation and its
//! strictification margin.
//!
//! Candidates (choice × route variant) are ranked by exact ρ(φ_s), then by ρ̃ at the first
//! continuation stage; the planner's start i flies candidate i. Without a caller's guess the
//! planner first builds only the first route of each choice ([`Effort::FirstCertified`]): a
//! guess whose exact ρ(φ_s) is already positive certifies at once in Boolean mode, and the
//! alternative routes are built only when a later start asks for them, going on from the first
//! routes already built ([`FirstRoutes`]). When none certifies,
//! Boolean mode's first start flies the best of those first routes (by exact ρ(φ_s)) whose
//! drones keep the separation along their routes (or whose exact ρ(φ_s) is lower than any
//! separation predicate can be, so that it fails elsewhere), rather than wait for the
//! alternatives: on
//! the paper's multi-mission the first route is then the best-ranked candidate or close to
//! it, and the alternatives cost several times the SQP iterations that follow (their A*
//! detours and string pulling for every drone and variant). Where the first routes come
//! closer than the separation (drones swapping sides through a shared centre), the
//! deconflicted choice among the alternatives is usually far better, so all are ranked first.

use std::collections::{BinaryHeap, HashMap};
use std::time::Instant;

use super::GuessOptions;
use super::sqp::Evaluator;
use crate::mission::{Aabb, MissionInfo, Motion, Shape, polygon_edges, polytope_vertices};
use crate::spec::Specification;
use crate::structure::Task;
use crate::trajectory::{FeasibilityConstants, InitialState, Layout};

/// Times or coordinates closer than this are the same (s or m): float noise in window bounds
/// and grid lines, not a tuning choice.
const SAME: f64 = 1e-9;
/// Segments are sampled at this fraction of the smallest grid cell to find the cells they
/// cross, which makes the crossing test exact up to corner-cutting within a quarter cell; a
/// resolution of the geometry, not of the search.
const CROSSING_SAMPLES_PER_CELL: f64 = 4.0;
/// Floor on the smallest cell for that sampling (m), and a cap on the samples of one segment:
/// guards against degenerate grids, never reached by a real mission.
const SMALLEST_CELL: f64 = 1e-3;
const MAX_CROSSING_SAMPLES: usize = 10_000;
/// Grid spacing (m) across the bounding box of a polytope or prism obstacle, along the axes its
/// faces lean along: cells blocked when they may meet the slanted face then waste at most this
/// much room beside it; a resolution of the geometry. At most this many parts per axis (the
/// grid, and every A* over it, grows with their product).
const SLANTED_CELL: f64 = 0.25;
const MAX_SLANTED_PARTS: f64 = 32.0;
/// A segment whose extent along an axis is below this (m) is parallel to that axis's slabs:
/// a division-by-zero guard of the slab test.
const PARALLEL: f64 = 1e-12;

#[derive(Clone, Debug)]
struct Visit {
    id: usize,
    drone: usize,
    region: usize,
    lo: f64,
    hi: f64,
    hold: f64,
    /// A patrol: after each visit the next is due within `.0` s, until one is made at or after
    /// `.1`.
    period: Option<(f64, f64)>,
}

#[derive(Clone, Debug)]
struct Avoid {
    drone: usize,
    region: usize,
    lo: f64,
    hi: f64,
    /// The avoid ends when this visit is made (an `until`), if before `hi`.
    until: Option<usize>,
}

#[derive(Clone, Debug)]
struct Stay {
    drone: usize,
    region: usize,
    lo: f64,
    hi: f64,
}

#[derive(Clone, Debug, Default)]
struct Obligations {
    visits: Vec<Visit>,
    avoids: Vec<Avoid>,
    stays: Vec<Stay>,
}

impl Obligations {
    fn merge(&mut self, o: &Obligations) {
        self.visits.extend(o.visits.iter().cloned());
        self.avoids.extend(o.avoids.iter().cloned());
        self.stays.extend(o.stays.iter().cloned());
    }
    fn is_empty(&self) -> bool {
        self.visits.is_empty() && self.avoids.is_empty() && self.stays.is_empty()
    }
}

/// Strengthens `task` (evaluated at some t ∈ [lo, hi] when `!forall`, at every t when
/// `forall`) into alternative obligation sets.
struct Instantiate {
    next_id: usize,
    /// `GuessOptions::max_choices`.
    max_choices: usize,
    /// `GuessOptions::max_patrol_windows`.
    max_patrol_windows: usize,
}

impl Instantiate {
    fn new(options: &GuessOptions) -> Self {
        Self {
            next_id: 0,
            max_choices: options.max_choices,
            max_patrol_windows: options.max_patrol_windows,
        }
    }

    fn task(&mut self, task: &Task, lo: f64, hi: f64, forall: bool) -> Vec<Obligations> {
        match task {
            Task::Other => vec![Obligations::default()],
            Task::In { drone, region } => {
                let mut o = Obligations::default();
                if forall && hi > lo {
                    o.stays.push(Stay {
                        drone: *drone,
                        region: *region,
                        lo,
                        hi,
                    });
                } else {
                    o.visits.push(self.visit(*drone, *region, lo, hi, 0.0));
                }
                vec![o]
            }
            Task::Out { drone, region } => {
                let mut o = Obligations::default();
                // Being outside at one instant of a window is not worth planning for.
                if forall || hi <= lo {
                    o.avoids.push(Avoid {
                        drone: *drone,
                        region: *region,
                        lo,
                        hi,
                        until: None,
                    });
                }
                vec![o]
            }
            Task::All(ts) => {
                let mut acc = vec![Obligations::default()];
                for t in ts {
                    let alts = self.task(t, lo, hi, forall);
                    let mut next = Vec::new();
                    'outer: for a in &acc {
                        for b in &alts {
                            let mut m = a.clone();
                            m.merge(b);
                            next.push(m);
                            if next.len() >= self.max_choices {
                                break 'outer;
                            }
                        }
                    }
                    acc = next;
                }
                acc
            }
            Task::Any(ts) => {
                let mut out = Vec::new();
                for t in ts {
                    out.extend(self.task(t, lo, hi, forall));
                    if out.len() >= self.max_choices {
                        out.truncate(self.max_choices);
                        break;
                    }
                }
                out
            }
            Task::Always { lo: a, hi: b, task } => {
                if forall || hi <= lo {
                    return self.task(task, lo + a, hi + b, true);
                }
                // Some t ∈ [lo, hi] with `task` on [t + a, t + b]: a visit that holds, when it
                // is a plain membership; otherwise the earliest t.
                if let Task::In { drone, region } = **task {
                    let mut o = Obligations::default();
                    o.visits.push(self.visit(drone, region, lo + a, hi + a, b - a));
                    return vec![o];
                }
                self.task(task, lo + a, lo + b, true)
            }
            Task::Eventually { lo: a, hi: b, task } => {
                if !forall || hi <= lo {
                    return self.task(task, lo + a, hi + b, false);
                }
                let len = b - a;
                if len <= 0.0 {
                    return self.task(task, lo + a, hi + a, true);
                }
                // A patrol: every t ∈ [lo, hi] needs an occurrence in [t + a, t + b], i.e. a first
                // one by lo + b and no gap longer than b − a up to hi + a. A plain membership is
                // a recurring visit the scheduler renews; anything else is strengthened to
                // occurrences in consecutive windows of half the inner length.
                if let Task::In { drone, region } = **task {
                    let mut v = self.visit(drone, region, lo + a, lo + b, 0.0);
                    v.period = Some((len, hi + a));
                    return vec![Obligations {
                        visits: vec![v],
                        ..Obligations::default()
                    }];
                }
                let step = 0.5 * len;
                let mut acc = vec![Obligations::default()];
                let mut start = lo + a;
                let mut count = 0;
                while start <= hi + a && count < self.max_patrol_windows {
                    let alts = self.task(task, start, (start + step).min(hi + b), false);
                    let first = alts.into_iter().next().unwrap_or_default();
                    acc.iter_mut().for_each(|o| o.merge(&first));
                    start += step;
                    count += 1;
                }
                acc
            }
            Task::Until {
                lo: a,
                hi: b,
                hold,
                reach,
            } => {
                let reaches = self.task(reach, lo + a, lo + b, false);
                let holds = self.task(hold, lo, lo + b, true);
                let mut out = Vec::new();
                'outer: for r in &reaches {
                    let until = r.visits.first().map(|v| v.id);
                    for h in &holds {
                        let mut m = r.clone();
                        let mut h = h.clone();
                        for av in &mut h.avoids {
                            av.until = until;
                        }
                        m.merge(&h);
                        out.push(m);
                        if out.len() >= self.max_choices {
                            break 'outer;
                        }
                    }
                }
                out
            }
        }
    }

    fn visit(&mut self, drone: usize, region: usize, lo: f64, hi: f64, hold: f64) -> Visit {
        self.next_id += 1;
        Visit {
            id: self.next_id,
            drone,
            region,
            lo,
            hi,
            hold,
            period: None,
        }
    }
}

fn inflate(b: &Aabb, c: f64) -> Aabb {
    Aabb {
        lo: std::array::from_fn(|a| b.lo[a] - c),
        hi: std::array::from_fn(|a| b.hi[a] + c),
    }
}

fn intersect(a: &Aabb, b: &Aabb) -> Aabb {
    Aabb {
        lo: std::array::from_fn(|i| a.lo[i].max(b.lo[i])),
        hi: std::array::from_fn(|i| a.hi[i].min(b.hi[i])),
    }
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

/// Whether the segment a→b meets the open box `b` (slab test).
fn segment_hits(p: [f64; 3], q: [f64; 3], b: &Aabb) -> bool {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for i in 0..3 {
        let d = q[i] - p[i];
        if d.abs() < PARALLEL {
            if p[i] <= b.lo[i] || p[i] >= b.hi[i] {
                return false;
            }
            continue;
        }
        let (mut a, mut c) = ((b.lo[i] - p[i]) / d, (b.hi[i] - p[i]) / d);
        if a > c {
            std::mem::swap(&mut a, &mut c);
        }
        t0 = t0.max(a);
        t1 = t1.min(c);
        if t0 >= t1 {
            return false;
        }
    }
    true
}

/// Unit-normal rows n·p ≤ o of a convex region that is not a box.
type Rows = Vec<([f64; 3], f64)>;

/// The rows of a polytope or a prism, normalised so that offsetting a row by c moves its plane
/// by c metres; `None` for the other shapes, which are kept out of through their bounding box.
fn convex_rows(shape: &Shape) -> Option<Rows> {
    let unit = |n: [f64; 3], o: f64| {
        let l = norm(n);
        (l > PARALLEL).then(|| (n.map(|c| c / l), o / l))
    };
    match shape {
        Shape::Polytope { normals, offsets } => {
            Some(normals.iter().zip(offsets).filter_map(|(n, o)| unit(*n, *o)).collect())
        }
        Shape::Prism { points, z } => {
            let mut rows: Rows = polygon_edges(points)
                .into_iter()
                .filter_map(|(n, o)| unit([n[0], n[1], 0.0], o))
                .collect();
            if let Some([lo, hi]) = z {
                rows.push(([0.0, 0.0, -1.0], -lo));
                rows.push(([0.0, 0.0, 1.0], *hi));
            }
            Some(rows)
        }
        _ => None,
    }
}

/// The bounding box of { p ∈ world : every row holds }, from the vertices of that polytope;
/// `None` when it has no part inside the world.
fn convex_bounds(rows: &[([f64; 3], f64)], world: &Aabb) -> Option<Aabb> {
    let v = polytope_vertices(rows, world);
    let first = *v.first()?;
    Some(v.iter().fold(Aabb { lo: first, hi: first }, |b, p| Aabb {
        lo: std::array::from_fn(|a| b.lo[a].min(p[a])),
        hi: std::array::from_fn(|a| b.hi[a].max(p[a])),
    }))
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// An avoided region as the router keeps out of it: its bounding box within the world (raw and
/// grown by the clearance) and, for a polytope or prism, its rows, so that a slanted wall
/// blocks its own cells only and not its whole bounding box.
#[derive(Clone, Debug)]
struct Obstacle {
    inflated: Aabb,
    raw: Aabb,
    rows: Option<Rows>,
}

impl Obstacle {
    /// Whether p lies strictly inside the obstacle grown by `by` (`inflated` is the box grown
    /// by the clearance `c`, passed as `by` = `c` with `grown`).
    fn strictly_contains(&self, p: [f64; 3], grown: Option<f64>, by: f64) -> bool {
        let b = match grown {
            Some(_) => self.inflated,
            None => inflate(&self.raw, by),
        };
        let by = grown.unwrap_or(by);
        strictly_in(&b, p)
            && self
                .rows
                .as_ref()
                .is_none_or(|rows| rows.iter().all(|(n, o)| dot(*n, p) < o + by))
    }
    /// Whether the segment a→b meets the open obstacle (grown as in `strictly_contains`).
    fn segment_hits(&self, a: [f64; 3], b: [f64; 3], grown: Option<f64>) -> bool {
        let bx = if grown.is_some() { self.inflated } else { self.raw };
        let Some(rows) = &self.rows else {
            return segment_hits(a, b, &bx);
        };
        let by = grown.unwrap_or(0.0);
        // Cyrus–Beck: clip the segment's parameter range by the box's slabs and the rows.
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        let d: [f64; 3] = std::array::from_fn(|i| b[i] - a[i]);
        let mut clip = |n: [f64; 3], o: f64| -> bool {
            let (den, num) = (dot(n, d), o - dot(n, a));
            if den.abs() < PARALLEL {
                return num > 0.0;
            }
            let t = num / den;
            if den > 0.0 {
                t1 = t1.min(t);
            } else {
                t0 = t0.max(t);
            }
            t0 < t1
        };
        for i in 0..3 {
            let mut n = [0.0; 3];
            n[i] = 1.0;
            if !clip(n, bx.hi[i]) {
                return false;
            }
            n[i] = -1.0;
            if !clip(n, -bx.lo[i]) {
                return false;
            }
        }
        rows.iter().all(|(n, o)| clip(*n, o + by))
    }
    /// Whether the closed cell might meet the grown obstacle: the cell meets its grown box
    /// and lies on the inner side of no row entirely outside it. Conservative (a cell near a
    /// slanted edge can count as blocked), never the other way; boxes are tested by their
    /// cells' centres instead, which the grid along their faces makes exact.
    fn may_meet_cell(&self, cell: &Aabb) -> bool {
        let Some(rows) = &self.rows else { return false };
        let c = intersect(cell, &self.inflated);
        if (0..3).any(|a| c.lo[a] >= c.hi[a]) {
            return false;
        }
        let by = self.inflated.hi[0] - self.raw.hi[0];
        rows.iter().all(|(n, o)| {
            let low: f64 = (0..3)
                .map(|a| n[a] * if n[a] > 0.0 { cell.lo[a] } else { cell.hi[a] })
                .sum();
            low < o + by
        })
    }
}

/// The free space of one leg: the world (or the stays' intersection) minus the active avoids.
struct Space {
    inside: Aabb,
    /// The regions to keep out of.
    obstacles: Vec<Obstacle>,
    /// The clearance the obstacles are grown by.
    clearance: f64,
}

impl Space {
    fn blocks(&self, p: [f64; 3]) -> bool {
        !self.inside.contains(p)
            || self
                .obstacles
                .iter()
                .any(|o| o.strictly_contains(p, Some(self.clearance), 0.0))
    }
    /// Whether a grid cell might meet a polytope or prism obstacle (boxes: see
    /// [`Obstacle::may_meet_cell`]).
    fn blocks_cell(&self, cell: &Aabb) -> bool {
        self.obstacles.iter().any(|o| o.may_meet_cell(cell))
    }
    fn has_convex(&self) -> bool {
        self.obstacles.iter().any(|o| o.rows.is_some())
    }
    /// Whether a→b is free; an endpoint inside an inflated obstacle is tested against the raw
    /// one.
    fn segment_free(&self, a: [f64; 3], b: [f64; 3]) -> bool {
        let grown = inflate(&self.inside, SAME);
        if !grown.contains(a) || !grown.contains(b) {
            return false;
        }
        let c = Some(self.clearance);
        self.obstacles.iter().all(|o| {
            let g = if o.strictly_contains(a, c, 0.0) || o.strictly_contains(b, c, 0.0) {
                None
            } else {
                c
            };
            !o.segment_hits(a, b, g)
        })
    }
    /// The point of `b` nearest to `p` that no obstacle blocks, on a lattice of `b`; `None`
    /// when every lattice point is blocked. An aim inside an avoided region (a goal that
    /// touches a wall, a ball half behind a slanted one) would leave A* nowhere to go.
    fn free_point_in(&self, b: &Aabb, p: [f64; 3]) -> Option<[f64; 3]> {
        const N: usize = 8;
        let mut best: Option<(f64, [f64; 3])> = None;
        for i in 0..=N {
            for j in 0..=N {
                for k in 0..=N {
                    let u = [i, j, k].map(|t| t as f64 / N as f64);
                    let q: [f64; 3] = std::array::from_fn(|a| b.lo[a] + u[a] * (b.hi[a] - b.lo[a]));
                    if !self.blocks(q) {
                        let d = dist(p, q);
                        if best.is_none_or(|(bd, _)| d < bd) {
                            best = Some((d, q));
                        }
                    }
                }
            }
        }
        best.map(|(_, q)| q)
    }
}

/// `l.partition_point(|&x| x <= p)` for a sorted `l`, walked from `hint` (any index up to
/// `l.len()`): the same index, in as many steps as it lies from the hint.
fn partition_point_from(l: &[f64], p: f64, hint: usize) -> usize {
    if p.is_nan() {
        // No x ≤ NaN: every line is on the far side.
        return 0;
    }
    let mut j = hint.min(l.len());
    while j < l.len() && l[j] <= p {
        j += 1;
    }
    while j > 0 && l[j - 1] > p {
        j -= 1;
    }
    j
}

fn strictly_in(b: &Aabb, p: [f64; 3]) -> bool {
    (0..3).all(|i| b.lo[i] < p[i] && p[i] < b.hi[i])
}

/// One of the A* search's steps between neighbouring cells, tabulated for a grid's strides.
struct Step {
    /// The axes it moves down along, and up along (bit a: axis a).
    down: u8,
    up: u8,
    /// The change of the cell index.
    delta: isize,
    /// The index changes to the other cells of the box the step spans: the cell moved along
    /// every proper, non-empty subset of its axes (a diagonal's corners).
    vias: [isize; 6],
    nvias: usize,
}

impl Step {
    fn new(offset: [i64; 3], strides: [usize; 3]) -> Self {
        let along = |m: usize| -> isize {
            (0..3)
                .filter(|&a| m >> a & 1 == 1)
                .map(|a| offset[a] as isize * strides[a] as isize)
                .sum()
        };
        let moved: usize = (0..3).filter(|&a| offset[a] != 0).map(|a| 1 << a).sum();
        let mut vias = [0; 6];
        let mut nvias = 0;
        for m in (1..moved).filter(|m| m & !moved == 0) {
            vias[nvias] = along(m);
            nvias += 1;
        }
        let bits = |sign: i64| (0..3).filter(|&a| offset[a] == sign).map(|a| 1u8 << a).sum();
        Self {
            down: bits(-1),
            up: bits(1),
            delta: along(moved),
            vias,
            nvias,
        }
    }
}

/// A rectilinear grid over the world along every obstacle face.
struct Grid {
    lines: [Vec<f64>; 3],
    /// Every cell's centre, by index ([`center`](Self::center) of [`cell`](Self::cell)):
    /// computed once for the many searches over one grid.
    centers: Vec<[f64; 3]>,
    /// The spacing of the samples by which a segment's cells are found: a quarter of the
    /// smallest cell ([`CROSSING_SAMPLES_PER_CELL`]).
    sample_step: f64,
}

impl Grid {
    /// `divisions`: `GuessOptions::grid_divisions`.
    /// `fine`: boxes of slanted obstacles with the axes their rows lean along, cut every
    /// [`SLANTED_CELL`] along those, so that their cells hug the slanted faces.
    fn new(world: &Aabb, boxes: &[Aabb], fine: &[(Aabb, [bool; 3])], divisions: usize) -> Self {
        let lines = std::array::from_fn(|a| {
            let (lo, hi) = (world.lo[a], world.hi[a]);
            let mut v = vec![lo, hi];
            for b in boxes {
                for x in [b.lo[a], b.hi[a]] {
                    if x > lo && x < hi {
                        v.push(x);
                    }
                }
            }
            for (b, axes) in fine.iter().filter(|f| f.1[a]) {
                let parts = ((b.hi[a] - b.lo[a]) / SLANTED_CELL)
                    .ceil()
                    .clamp(1.0, MAX_SLANTED_PARTS) as usize;
                for j in 1..parts {
                    let x = b.lo[a] + (b.hi[a] - b.lo[a]) * j as f64 / parts as f64;
                    if x > lo && x < hi && axes[a] {
                        v.push(x);
                    }
                }
            }
            v.sort_by(f64::total_cmp);
            v.dedup_by(|a, b| (*a - *b).abs() < SAME);
            // Split long cells so that routes may bend inside them.
            let max = (hi - lo) / divisions as f64;
            let mut out = vec![v[0]];
            for w in v.windows(2) {
                let parts = ((w[1] - w[0]) / max).ceil().max(1.0) as usize;
                for j in 1..=parts {
                    out.push(w[0] + (w[1] - w[0]) * j as f64 / parts as f64);
                }
            }
            out
        });
        let smallest = (0..3)
            .flat_map(|ax| lines[ax].windows(2).map(|w| w[1] - w[0]))
            .fold(f64::INFINITY, f64::min)
            .max(SMALLEST_CELL);
        let mut grid = Self {
            lines,
            centers: Vec::new(),
            sample_step: smallest / CROSSING_SAMPLES_PER_CELL,
        };
        grid.centers = (0..grid.len()).map(|i| grid.center(grid.cell(i))).collect();
        grid
    }
    fn dims(&self) -> [usize; 3] {
        std::array::from_fn(|a| self.lines[a].len() - 1)
    }
    fn len(&self) -> usize {
        self.dims().iter().product()
    }
    fn index(&self, c: [usize; 3]) -> usize {
        let n = self.dims();
        (c[2] * n[1] + c[1]) * n[0] + c[0]
    }
    fn cell(&self, i: usize) -> [usize; 3] {
        let n = self.dims();
        [i % n[0], i / n[0] % n[1], i / (n[0] * n[1])]
    }
    fn cell_box(&self, i: usize) -> Aabb {
        let c = self.cell(i);
        Aabb {
            lo: std::array::from_fn(|a| self.lines[a][c[a]]),
            hi: std::array::from_fn(|a| self.lines[a][c[a] + 1]),
        }
    }
    fn center(&self, c: [usize; 3]) -> [f64; 3] {
        std::array::from_fn(|a| 0.5 * (self.lines[a][c[a]] + self.lines[a][c[a] + 1]))
    }
    /// Calls `f` with the cell of every sample of the segment a→b, in order (sampled at a
    /// quarter of the smallest cell); consecutive samples may share a cell.
    fn for_each_sample_cell(&self, a: [f64; 3], b: [f64; 3], mut f: impl FnMut(usize)) {
        let steps = ((dist(a, b) / self.sample_step).ceil() as usize).clamp(1, MAX_CROSSING_SAMPLES);
        // Each sample's partition points start from the previous sample's: consecutive samples
        // share a cell or sit next to it, and the walk ends where a binary search would.
        let mut at = [0usize; 3];
        for i in 0..=steps {
            let u = i as f64 / steps as f64;
            let p: [f64; 3] = std::array::from_fn(|ax| a[ax] + u * (b[ax] - a[ax]));
            let c = std::array::from_fn(|ax| {
                let l = &self.lines[ax];
                at[ax] = partition_point_from(l, p[ax], at[ax]);
                at[ax].saturating_sub(1).min(l.len() - 2)
            });
            f(self.index(c));
        }
    }

    /// The cells the segment a→b passes through, in order.
    fn crossed(&self, a: [f64; 3], b: [f64; 3]) -> Vec<usize> {
        let mut out: Vec<usize> = Vec::new();
        self.for_each_sample_cell(a, b, |c| {
            if out.last() != Some(&c) {
                out.push(c);
            }
        });
        out
    }

    fn locate(&self, p: [f64; 3]) -> [usize; 3] {
        std::array::from_fn(|a| {
            let l = &self.lines[a];
            let j = l.partition_point(|&x| x <= p[a]);
            j.saturating_sub(1).min(l.len() - 2)
        })
    }

    /// A* from a to b over free cells, cost scaled by `penalty`; the corridor as points.
    ///
    /// With a `pace`, a step goes to any of the 26 neighbouring cells whose connecting box of
    /// cells is free and costs its flight time at the drone's top speed ([`Pace`]): with
    /// per-axis speed bounds a diagonal costs no more than its longest axis part, so the
    /// corridor found is the fastest to fly. Steps between face neighbours alone add up to
    /// the same Manhattan length for every staircase between two cells, and could not tell
    /// apart the two sides of an obstacle when one of them is seconds faster to fly. Without,
    /// steps go to the 6 face neighbours and cost their length: the alternative routes'
    /// searches, whose penalties push them into other homotopy classes and across most of the
    /// grid (where 26 neighbours would cost four times as much for routes that are only
    /// meant to differ).
    fn search(
        &self,
        space: &Space,
        a: [f64; 3],
        b: [f64; 3],
        penalty: &[f64],
        pace: Option<&Pace>,
    ) -> Option<Vec<[f64; 3]>> {
        let n = self.len();
        let (start, goal) = (self.index(self.locate(a)), self.index(self.locate(b)));
        if start == goal {
            return Some(vec![a, b]);
        }
        let centers = &self.centers;
        let convex = space.has_convex();
        let free: Vec<bool> = (0..n)
            .map(|i| {
                i == start || i == goal || !(space.blocks(centers[i]) || convex && space.blocks_cell(&self.cell_box(i)))
            })
            .collect();
        // Costs are pairs compared in order: timed, (flight time, length), so that among
        // corridors equally fast to fly (with per-axis bounds many are, every one in the
        // slowest axis's shadow) the shortest is taken; untimed, (length, 0).
        let cost_of = |p: [f64; 3], q: [f64; 3]| match pace {
            Some(pace) => (pace.time(p, q), dist(p, q)),
            None => (dist(p, q), 0.0),
        };
        let add = |x: (f64, f64), y: (f64, f64)| (x.0 + y.0, x.1 + y.1);
        let less = |x: (f64, f64), y: (f64, f64)| x.0.total_cmp(&y.0).then(x.1.total_cmp(&y.1)).is_lt();
        let dims = self.dims();
        let strides = [1, dims[0], dims[0] * dims[1]];
        // The steps, as offsets (dx, dy, dz) in {-1, 0, 1}: the face neighbours, or all 26; each
        // with what the search reads of it, tabulated once (see `Step`).
        let steps: Vec<Step> = (0..27usize)
            .map(|k| [k % 3, k / 3 % 3, k / 9].map(|o| o as i64 - 1))
            .filter(|o| {
                let moved = o.iter().filter(|&&x| x != 0).count();
                moved == 1 || (pace.is_some() && moved > 1)
            })
            .map(|o| Step::new(o, strides))
            .collect();
        let mut g = vec![(f64::INFINITY, f64::INFINITY); n];
        let mut from = vec![usize::MAX; n];
        let mut closed = vec![false; n];
        // (estimated total cost, cell), the smallest estimate first, ties to the lower index.
        #[derive(PartialEq)]
        struct Entry((f64, f64), usize);
        impl Eq for Entry {}
        impl PartialOrd for Entry {
            fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
                Some(self.cmp(o))
            }
        }
        impl Ord for Entry {
            fn cmp(&self, o: &Self) -> std::cmp::Ordering {
                (o.0)
                    .0
                    .total_cmp(&(self.0).0)
                    .then((o.0).1.total_cmp(&(self.0).1))
                    .then(o.1.cmp(&self.1))
            }
        }
        let mut open = BinaryHeap::new();
        g[start] = (0.0, 0.0);
        let goal_c = centers[goal];
        open.push(Entry(cost_of(centers[start], goal_c), start));
        while let Some(Entry(_, i)) = open.pop() {
            if i == goal {
                break;
            }
            // The estimate is consistent (time and length obey the triangle inequality, and
            // penalties only raise step costs), so a cell popped once is final.
            if std::mem::replace(&mut closed[i], true) {
                continue;
            }
            let c = self.cell(i);
            let pc = centers[i];
            // The axes along which this cell has a neighbour below, and above.
            let (mut below, mut above) = (0u8, 0u8);
            for axis in 0..3 {
                below |= u8::from(c[axis] > 0) << axis;
                above |= u8::from(c[axis] + 1 < dims[axis]) << axis;
            }
            for step in &steps {
                if step.down & !below != 0 || step.up & !above != 0 {
                    continue;
                }
                let ni = i.wrapping_add_signed(step.delta);
                if !free[ni] || closed[ni] {
                    continue;
                }
                // The straight line between the centres stays in the box of cells the step
                // spans (each entirely free or entirely blocked): a diagonal step is taken
                // when every cell of that box is free, not only its ends.
                if step.vias[..step.nvias].iter().any(|&d| !free[i.wrapping_add_signed(d)]) {
                    continue;
                }
                let q = centers[ni];
                let leg = cost_of(pc, q);
                let cost = add(g[i], (leg.0 * penalty[ni], leg.1 * penalty[ni]));
                if less(cost, g[ni]) {
                    g[ni] = cost;
                    from[ni] = i;
                    open.push(Entry(add(cost, cost_of(q, goal_c)), ni));
                }
            }
        }
        if !g[goal].0.is_finite() {
            return None;
        }
        let mut cells = vec![goal];
        while let Some(&c) = cells.last() {
            if c == start {
                break;
            }
            cells.push(from[c]);
        }
        cells.reverse();
        let mut pts = vec![a];
        pts.extend(cells[1..cells.len().saturating_sub(1)].iter().map(|&c| centers[c]));
        pts.push(b);
        Some(pts)
    }
}

/// The time a drone takes to fly a displacement at top speed: per axis its part over the axis's
/// speed bound, and with a Euclidean speed bound its length over that bound, whichever is
/// longest. A norm, so A*'s estimate (the time straight to the goal) never overestimates.
struct Pace {
    vmax: [f64; 3],
    speed: Option<f64>,
}

impl Pace {
    fn of(kin: &Kinematics) -> Self {
        Self {
            vmax: kin.vmax,
            speed: kin.speed,
        }
    }
    fn time(&self, a: [f64; 3], b: [f64; 3]) -> f64 {
        // An axis the drone does not move along costs nothing, whatever its bound (a planar
        // drone's z); one it cannot move along at all, forever.
        let axes = (0..3)
            .map(|i| match (b[i] - a[i]).abs() {
                0.0 => 0.0,
                d if self.vmax[i] > 0.0 => d / self.vmax[i],
                _ => f64::INFINITY,
            })
            .fold(0.0, f64::max);
        self.speed.map_or(axes, |s| axes.max(dist(a, b) / s))
    }
}

/// Shortens a corridor to the fewest straight legs that stay free (greedy string pulling),
/// never through cells more penalised than the corridor itself (so an alternative route does
/// not collapse back onto the routes found before it).
fn pull(space: &Space, grid: &Grid, penalty: &[f64], pts: &[[f64; 3]]) -> Vec<[f64; 3]> {
    // The ends' own cells are shared by every route between them: they do not count.
    let ends = [
        grid.index(grid.locate(pts[0])),
        grid.index(grid.locate(pts[pts.len() - 1])),
    ];
    let worst = |a: [f64; 3], b: [f64; 3]| {
        let mut w = 1.0f64;
        grid.for_each_sample_cell(a, b, |c| {
            if !ends.contains(&c) {
                w = w.max(penalty[c]);
            }
        });
        w
    };
    // The corridor's own legs, measured once: a shortcut from i to j is compared with the
    // worst of legs i … j − 1.
    let legs: Vec<f64> = pts.windows(2).map(|w| worst(w[0], w[1])).collect();
    let mut out = vec![pts[0]];
    let mut i = 0;
    while i + 1 < pts.len() {
        let mut j = pts.len() - 1;
        while j > i + 1 {
            let own = legs[i..j].iter().copied().fold(1.0, f64::max);
            if space.segment_free(pts[i], pts[j]) && worst(pts[i], pts[j]) <= own {
                break;
            }
            j -= 1;
        }
        out.push(pts[j]);
        i = j;
    }
    out
}

/// Bounds are used at this fraction, so that a guess built on them passes the feasibility
/// rows' check despite rounding (phase 1 is skipped only for a guess inside every row).
const BOUND_USE: f64 = 0.999;
/// Legs of a move per waypoint profile search at most: a guard against a degenerate bound,
/// never reached by a real mission (a leg longer than this many waypoint periods).
const MAX_LEG_SEGMENTS: usize = 100_000;

/// What the feasibility rows of `docs/trajectories.md` §4–§7 allow one drone per segment.
struct Kinematics {
    motion: Motion,
    constants: FeasibilityConstants,
    vmax: [f64; 3],
    amax: [f64; 3],
    speed: Option<f64>,
    accel: Option<f64>,
    altitude: Option<f64>,
}

impl Kinematics {
    fn new(info: &MissionInfo, drone: usize) -> Self {
        let d = &info.drones[drone];
        Self {
            motion: info.motion,
            constants: FeasibilityConstants::new(info.grid.waypoint_period()),
            vmax: d.vmax,
            amax: d.amax,
            speed: d.speed,
            accel: d.accel,
            altitude: d.altitude,
        }
    }
    fn tf(&self) -> f64 {
        self.constants.tf
    }
    /// `p` with a planar drone's z at its altitude.
    fn level(&self, mut p: [f64; 3]) -> [f64; 3] {
        if let Some(h) = self.altitude {
            p[2] = h;
        }
        p
    }
    /// Free velocity: the largest change of a waypoint velocity per segment along direction
    /// `d` (m/s per unit of `d`), from the acceleration row (A): |p_k − p_{k−1} − Tf·v_{k−1}| =
    /// |v_k − v_{k−1}|/K₃(Tf) ≤ ā/K₄(t') under the consistency equality (E).
    fn velocity_step(&self, d: [f64; 3]) -> f64 {
        let c = &self.constants;
        let mut w = f64::INFINITY;
        for (x, amax) in d.iter().zip(self.amax) {
            if x.abs() > 0.0 {
                w = w.min(c.free_velocity_deviation(amax) * c.k3_end / x.abs());
            }
        }
        if let Some(acc) = self.accel {
            w = w.min(c.free_velocity_deviation(acc) * c.k3_end / norm(d));
        }
        BOUND_USE * w
    }
    /// The largest speed along `d` (per unit of `d`), from the rows (V) and the speed cone.
    fn top_speed(&self, d: [f64; 3]) -> f64 {
        let mut u = f64::INFINITY;
        for (x, vmax) in d.iter().zip(self.vmax) {
            if x.abs() > 0.0 {
                u = u.min(vmax / x.abs());
            }
        }
        if let Some(s) = self.speed {
            u = u.min(s / norm(d));
        }
        BOUND_USE * u
    }
    /// Stop-and-go: segments to step along `d` (Theorem 4.1's per-axis step, the cone's).
    fn stop_and_go_segments(&self, d: [f64; 3]) -> usize {
        let c = &self.constants;
        let mut need = 0.0f64;
        for ((x, vmax), amax) in d.iter().zip(self.vmax).zip(self.amax) {
            need = need.max(x.abs() / (BOUND_USE * c.stop_and_go_step(vmax, amax)));
        }
        let cone = match (self.speed, self.accel) {
            (None, None) => f64::INFINITY,
            (s, a) => (s.unwrap_or(f64::INFINITY) / c.k1_star).min(a.unwrap_or(f64::INFINITY) / c.k2_star),
        };
        need = need.max(norm(d) / (BOUND_USE * cone));
        (need.ceil() as usize).clamp(1, MAX_LEG_SEGMENTS)
    }
    /// Free velocity: the fewest segments of a rest-to-rest move along `d`, and the waypoint
    /// speeds (per unit of `d`, interior waypoints only) that cover exactly `d`. With
    /// v₀ = v_n = 0 the move covers Tf·Σ interior speeds (sum the consistency equality over the
    /// segments), so the time-optimal profile is the trapezoid min(U, k·W, (n − k)·W), less
    /// what it covers too much, taken from its end ([`front_loaded`]): the drone is as far
    /// along as it can be at every waypoint, and enters a region early.
    fn free_velocity_profile(&self, d: [f64; 3]) -> Vec<f64> {
        let (u, w) = (self.top_speed(d), self.velocity_step(d));
        let tf = self.tf();
        let mut n = 2;
        loop {
            let speeds: Vec<f64> = (1..n).map(|k| u.min(k as f64 * w).min((n - k) as f64 * w)).collect();
            let covered = tf * speeds.iter().sum::<f64>();
            if covered >= 1.0 || n >= MAX_LEG_SEGMENTS {
                return front_loaded(speeds, (covered - 1.0) / tf, w)
                    .unwrap_or_else(|s| s.into_iter().map(|x| x / covered.max(SAME)).collect());
            }
            n += 1;
        }
    }
    /// Segments of the rest-to-rest straight move from `a` to `b` (0 when they coincide).
    fn segments(&self, a: [f64; 3], b: [f64; 3]) -> usize {
        let d: [f64; 3] = std::array::from_fn(|i| b[i] - a[i]);
        if norm(d) <= SAME {
            return 0;
        }
        match self.motion {
            Motion::StopAndGo => self.stop_and_go_segments(d),
            Motion::FreeVelocity => self.free_velocity_profile(d).len() + 1,
        }
    }
    /// Segments of the moves along `path`, resting at every corner.
    fn path_segments(&self, path: &[[f64; 3]]) -> usize {
        path.windows(2).map(|w| self.segments(w[0], w[1])).sum()
    }
}

/// `speeds` less `excess` (their sum's surplus), taken from the last speeds first while
/// consecutive speeds (and the last and rest) stay within `w` of each other; `Err(speeds)`
/// when that cannot take it all (the caller scales instead).
fn front_loaded(mut speeds: Vec<f64>, mut excess: f64, w: f64) -> Result<Vec<f64>, Vec<f64>> {
    let n = speeds.len();
    for _ in 0..=n {
        if excess <= SAME {
            return Ok(speeds);
        }
        for k in (0..n).rev() {
            // Lowering u_k keeps u_k − u_{k+1} ≤ w; the step from u_{k−1} must stay ≤ w.
            let before = if k == 0 { 0.0 } else { speeds[k - 1] };
            let floor = (before - w).max(0.0);
            let cut = excess.min(speeds[k] - floor).max(0.0);
            speeds[k] -= cut;
            excess -= cut;
            if excess <= SAME {
                break;
            }
        }
    }
    if excess <= SAME { Ok(speeds) } else { Err(speeds) }
}

/// The unit vector from `a` toward `b`, if they differ.
fn unit(a: [f64; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let l = dist(a, b);
    (l > SAME).then(|| std::array::from_fn(|i| (b[i] - a[i]) / l))
}

fn norm(d: [f64; 3]) -> f64 {
    (0..3).map(|i| d[i] * d[i]).sum::<f64>().sqrt()
}

/// A drone's waypoints p_0 … p_m (p_0 its start) and their velocities, built move by move so
/// that every segment meets its feasibility rows by construction; past p_m the drone holds.
/// Moves are straight and rest-to-rest, so the spline between the waypoints runs exactly
/// along the route's obstacle-free polyline, except where a late visit overlaps consecutive
/// moves in time ([`Route::superpose`]), which is checked against the obstacles.
#[derive(Clone, Debug)]
struct Route {
    pos: Vec<[f64; 3]>,
    vel: Vec<[f64; 3]>,
    /// Late visits: seconds past their windows (less the margin), summed.
    lateness: f64,
    /// The visits made so far, as (box the drone must be in, first and last sample index):
    /// overlapping a later move must keep them made.
    made: Vec<(Aabb, i64, i64)>,
}

impl Route {
    /// From `start` at velocity `v0`; a moving start first brakes to rest axis by axis.
    fn new(kin: &Kinematics, start: [f64; 3], v0: [f64; 3]) -> Self {
        let mut r = Route {
            pos: vec![start],
            vel: vec![v0],
            lateness: 0.0,
            made: Vec::new(),
        };
        if kin.motion == Motion::FreeVelocity {
            let mut guard = 0;
            while r.vel.last().is_some_and(|v| norm(*v) > 0.0) && guard < MAX_LEG_SEGMENTS {
                guard += 1;
                let v = *r.vel.last().expect("non-empty");
                let w = kin.velocity_step(v.map(|x| x / norm(v).max(SAME)));
                let slow = norm(v);
                let next: [f64; 3] = v.map(|x| x * (slow - w).max(0.0) / slow);
                r.step(kin, next);
            }
        }
        r
    }
    /// The last waypoint's index (the route's current time in waypoint periods).
    fn now(&self) -> usize {
        self.pos.len() - 1
    }
    fn last(&self) -> [f64; 3] {
        *self.pos.last().expect("a route has its start")
    }
    /// Appends the waypoint reached with end velocity `v` (the consistency equality (E)).
    fn step(&mut self, kin: &Kinematics, v: [f64; 3]) {
        let c = &kin.constants;
        let (p, v0) = (self.last(), *self.vel.last().expect("non-empty"));
        let next = std::array::from_fn(|a| p[a] + (v[a] - c.v0_end_gain * v0[a]) / c.k3_end);
        self.pos.push(next);
        self.vel.push(v);
    }
    /// Holds at rest until waypoint `k`.
    fn hold_until(&mut self, k: usize) {
        let p = self.last();
        while self.pos.len() <= k {
            self.pos.push(p);
            self.vel.push([0.0; 3]);
        }
    }
    /// Flies straight to `b`, rest to rest, in the fewest segments.
    fn fly(&mut self, kin: &Kinematics, b: [f64; 3]) {
        let a = self.last();
        let d: [f64; 3] = std::array::from_fn(|i| b[i] - a[i]);
        if norm(d) <= SAME {
            return;
        }
        match kin.motion {
            Motion::StopAndGo => {
                let n = kin.stop_and_go_segments(d);
                for k in 1..=n {
                    let s = k as f64 / n as f64;
                    self.pos.push(std::array::from_fn(|i| a[i] + s * d[i]));
                    self.vel.push([0.0; 3]);
                }
            }
            Motion::FreeVelocity => {
                for u in kin.free_velocity_profile(d) {
                    self.step(kin, d.map(|x| u * x));
                }
                self.step(kin, [0.0; 3]);
            }
        }
        // The profile covers `d` up to rounding; the last waypoint is the target itself.
        *self.pos.last_mut().expect("non-empty") = b;
    }
    /// Free velocity: adds the rest-to-rest move along `d` starting at waypoint `start` (at
    /// most the last) to the route, overlapping what it does after `start`. The waypoints are
    /// linear in the velocities (the consistency equality), so the sum of two moves is a
    /// trajectory that flies both displacements; its bounds are checked by
    /// [`Route::within_bounds`].
    fn superpose(&mut self, kin: &Kinematics, start: usize, d: [f64; 3]) {
        let speeds = kin.free_velocity_profile(d);
        let end = start + speeds.len() + 1;
        self.hold_until(end);
        for (j, u) in speeds.iter().enumerate() {
            let v = &mut self.vel[start + 1 + j];
            for a in 0..3 {
                v[a] += u * d[a];
            }
        }
        let c = &kin.constants;
        for k in start + 1..self.pos.len() {
            let (p, v0, v) = (self.pos[k - 1], self.vel[k - 1], self.vel[k]);
            self.pos[k] = std::array::from_fn(|a| p[a] + (v[a] - c.v0_end_gain * v0[a]) / c.k3_end);
        }
    }
    /// Whether every waypoint velocity and velocity change is within the bounds the moves are
    /// built to (free velocity; [`Kinematics::top_speed`], [`Kinematics::velocity_step`]).
    fn within_bounds(&self, kin: &Kinematics) -> bool {
        let c = &kin.constants;
        let ok = |v: [f64; 3], dv: [f64; 3]| {
            (0..3).all(|a| {
                v[a].abs() <= BOUND_USE * kin.vmax[a] + SAME
                    && dv[a].abs() <= BOUND_USE * c.free_velocity_deviation(kin.amax[a]) * c.k3_end + SAME
            }) && kin.speed.is_none_or(|s| norm(v) <= BOUND_USE * s + SAME)
                && kin
                    .accel
                    .is_none_or(|acc| norm(dv) <= BOUND_USE * c.free_velocity_deviation(acc) * c.k3_end + SAME)
        };
        self.vel
            .windows(2)
            .all(|w| ok(w[1], std::array::from_fn(|a| w[1][a] - w[0][a])))
    }
    /// Where the spline is at time `t` (`docs/trajectories.md` §1), holding after the last
    /// waypoint.
    fn position(&self, kin: &Kinematics, t: f64) -> [f64; 3] {
        let tf = kin.tf();
        let k = (t / tf).floor();
        if k < 0.0 {
            return self.pos[0];
        }
        let k = k as usize;
        if k + 1 >= self.pos.len() {
            return self.last();
        }
        let s = (t - k as f64 * tf) / tf;
        let (p0, p1, v0) = (self.pos[k], self.pos[k + 1], self.vel[k]);
        match kin.motion {
            Motion::StopAndGo => {
                let w = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
                std::array::from_fn(|a| p0[a] + w * (p1[a] - p0[a]))
            }
            Motion::FreeVelocity => {
                let w = s * s * s * (2.5 - 1.875 * s + 0.375 * s * s);
                std::array::from_fn(|a| p0[a] + v0[a] * s * tf + w * (p1[a] - p0[a] - tf * v0[a]))
            }
        }
    }
}

/// A visit scheduled on a route: whether it is made, the path's length, the route after it,
/// the arrival waypoint and the path flown.
struct Scheduled {
    made: bool,
    len: f64,
    route: Route,
    arrive: usize,
    path: Vec<[f64; 3]>,
}

/// Per-drone routing context for one obligation set.
struct Router<'a> {
    info: &'a MissionInfo,
    grid: &'a Grid,
    /// Per region, a box inside it (visits aim there, stays keep to it).
    inner: &'a [Option<Aabb>],
    /// Per region, its bounding box (avoids keep out of it).
    outer: &'a [Option<Aabb>],
    /// Per region, the rows of a polytope or prism (avoids keep out of those too).
    rows: &'a [Option<Rows>],
    options: &'a GuessOptions,
    /// How far overlapped (corner-cutting) moves keep from avoided regions (m): the margin
    /// strictification adds to a region predicate (at most max ‖v̄‖·h/2, `docs/semantics.md`
    /// §8) and a tenth of the clearance.
    keep_out: f64,
    /// Whether the first routes search for the corridor fastest to fly ([`Grid::search`] with
    /// a [`Pace`]) rather than the shortest (`GuessOptions::timed_route_drones`).
    timed: bool,
}

impl Router<'_> {
    fn space(&self, drone: usize, ob: &Obligations, t0: f64, t1: f64, done: &[(usize, f64)]) -> Space {
        let c = self.options.clearance;
        let mut inside = self.info.world;
        for s in ob.stays.iter().filter(|s| s.drone == drone && s.lo < t1 && s.hi > t0) {
            if let Some(b) = self.inner[s.region] {
                inside = intersect(&inside, &b);
            }
        }
        let mut obstacles = Vec::new();
        for av in ob.avoids.iter().filter(|a| a.drone == drone) {
            let end = match av.until {
                Some(id) => done.iter().find(|d| d.0 == id).map_or(av.hi, |d| d.1.min(av.hi)),
                None => av.hi,
            };
            if av.lo < t1
                && end > t0
                && let Some(b) = self.outer[av.region]
            {
                obstacles.push(Obstacle {
                    inflated: inflate(&b, c),
                    raw: b,
                    rows: self.rows[av.region].clone(),
                });
            }
        }
        Space {
            inside,
            obstacles,
            clearance: c,
        }
    }

    fn path(
        &self,
        kin: &Kinematics,
        space: &Space,
        a: [f64; 3],
        b: [f64; 3],
        penalty: &[f64],
        detour: bool,
    ) -> Option<Vec<[f64; 3]>> {
        if !detour && space.segment_free(a, b) {
            return Some(vec![a, b]);
        }
        self.grid
            .search(
                space,
                a,
                b,
                penalty,
                (self.timed && !detour).then(|| Pace::of(kin)).as_ref(),
            )
            .map(|pts| pull(space, self.grid, penalty, &pts))
    }

    /// `route` extended by the visit `v` along `path` (from its last waypoint to the aim): on
    /// the waypoint grid, arriving at the first waypoint inside the window less `margin`
    /// (leaving the previous aim as late as that allows, or at once when that is too late),
    /// then holding as long as asked. Returns the route, the arrival waypoint and whether the
    /// visit is made: a sample inside the region (by half the clearance) in its window as
    /// strictification narrows it.
    ///
    /// A visit still late with free velocity is flown through: the path continues from the
    /// aim toward `toward` (the next visit's aim) by a growing distance, its corner overlapped,
    /// so that the drone crosses the region at speed instead of braking into it.
    #[allow(clippy::too_many_arguments)]
    fn visit(
        &self,
        kin: &Kinematics,
        route: &Route,
        path: &[[f64; 3]],
        v: &Visit,
        margin: f64,
        space: &Space,
        toward: Option<[f64; 3]>,
    ) -> (Route, usize, bool) {
        let plain = self.visit_at(kin, route, path, v, margin, space);
        let (Some(q), Motion::FreeVelocity, false) = (toward, kin.motion, plain.2) else {
            return plain;
        };
        let x = *path.last().expect("a path has an aim");
        let from = path[path.len().saturating_sub(2)];
        // On along the way in (so the last leg is flown at cruise speed), or on toward the next
        // aim (the corner is overlapped).
        for dir in [unit(from, x), unit(x, q)].into_iter().flatten() {
            for e in [0.25f64, 0.5, 0.75, 1.0, 1.5, 2.0] {
                let beyond = kin.level(std::array::from_fn(|a| x[a] + e * dir[a]));
                if !space.segment_free(x, beyond) {
                    break;
                }
                let mut through = path.to_vec();
                through.push(beyond);
                let r = self.visit_at(kin, route, &through, v, margin, space);
                if r.2 {
                    return r;
                }
            }
        }
        plain
    }

    fn visit_at(
        &self,
        kin: &Kinematics,
        route: &Route,
        path: &[[f64; 3]],
        v: &Visit,
        margin: f64,
        space: &Space,
    ) -> (Route, usize, bool) {
        let tf = kin.tf();
        let h = self.info.grid.sample_period();
        let aim = self.inner[v.region].map(|b| {
            let b = inflate(&intersect(&b, &self.info.world), -0.5 * self.options.clearance);
            let (i0, i1) = (
                ((v.lo + h) / h - SAME).ceil() as i64,
                ((v.hi - h) / h + SAME).floor() as i64,
            );
            (b, i0, i1)
        });
        let made = |r: &Route, (b, i0, i1): &(Aabb, i64, i64)| {
            // Backwards: the drone holds at its aim after arriving.
            (*i0..=*i1).rev().any(|i| b.contains(r.position(kin, i as f64 * h)))
        };
        let hold = (v.hold / tf - SAME).ceil().max(0.0) as usize;
        let n = kin.path_segments(path);
        let first = ((v.lo + margin) / tf - SAME).ceil().max(0.0) as usize;
        let depart = route.now().max(first.saturating_sub(n));
        let arrive = depart + n;
        let mut r = route.clone();
        r.hold_until(depart);
        for q in &path[1..] {
            r.fly(kin, *q);
        }
        r.hold_until(arrive + hold);
        let ok = aim.as_ref().is_none_or(|a| made(&r, a));
        // Late, with free velocity: overlap the moves (each with the one before it) by one
        // more segment at a time, while the bounds hold, the route keeps clear of the
        // obstacles and the visits before stay made, until this one is made.
        if !ok && kin.motion == Motion::FreeVelocity && depart == route.now() {
            let legs: Vec<(usize, [f64; 3])> = path
                .windows(2)
                .map(|w| (kin.segments(w[0], w[1]), std::array::from_fn(|a| w[1][a] - w[0][a])))
                .filter(|l| l.0 > 0)
                .collect();
            let clear = |r: &Route, from: usize| {
                let (t0, t1) = (from as f64 * tf, r.now() as f64 * tf);
                let steps = ((t1 - t0) / h).ceil() as usize;
                (0..=steps).all(|i| {
                    let p = r.position(kin, t0 + i as f64 * h);
                    inflate(&self.info.world, SAME).contains(p)
                        && space
                            .obstacles
                            .iter()
                            .all(|o| !o.strictly_contains(p, None, self.keep_out))
                })
            };
            let longest = legs.iter().map(|l| l.0).max().unwrap_or(0);
            for m in 1..longest {
                let mut t = route.clone();
                let mut at = route.now();
                let mut fits = true;
                for (i, &(len, d)) in legs.iter().enumerate() {
                    // The first move overlaps the route's last move (if it ends here).
                    let back = if i == 0 {
                        m.min(route.now())
                    } else {
                        m.min(legs[i - 1].0 - 1)
                    };
                    let back = back.min(len - 1);
                    at -= back;
                    if at < route.now().saturating_sub(m) {
                        fits = false;
                        break;
                    }
                    t.superpose(kin, at, d);
                    at += len;
                }
                if !fits {
                    break;
                }
                let end = at;
                t.hold_until(end + hold);
                let from = route.now().saturating_sub(m);
                if !(t.within_bounds(kin) && clear(&t, from) && t.made.iter().all(|a| made(&t, a))) {
                    break;
                }
                let done = aim.as_ref().is_none_or(|a| made(&t, a));
                r = t;
                if done {
                    break;
                }
            }
        }
        let arrive = r.now() - hold;
        let ok = aim.as_ref().is_none_or(|a| made(&r, a));
        r.lateness = route.lateness + (arrive as f64 * tf - (v.hi - margin)).max(0.0);
        if ok && let Some(a) = aim {
            r.made.push(a);
        }
        (r, arrive, ok)
    }

    /// Penalises the grid cells `path` crosses, so that the next variant's search prefers
    /// other cells.
    fn mark(&self, penalty: &mut [f64], path: &[[f64; 3]]) {
        let mut used: Vec<usize> = path.windows(2).flat_map(|w| self.grid.crossed(w[0], w[1])).collect();
        used.sort_unstable();
        used.dedup();
        for c in used {
            penalty[c] *= self.options.route_penalty;
        }
    }

    /// The schedule of `drone`, or `None` if it has nothing to do.
    #[allow(clippy::too_many_arguments)]
    fn route(
        &self,
        drone: usize,
        start: &InitialState,
        ob: &Obligations,
        targets: &Targets,
        penalty: &mut [f64],
        variant: usize,
    ) -> Option<Route> {
        let mut pending: Vec<Visit> = ob.visits.iter().filter(|v| v.drone == drone).cloned().collect();
        let has_space = ob.avoids.iter().any(|a| a.drone == drone) || ob.stays.iter().any(|s| s.drone == drone);
        if pending.is_empty() && !has_space {
            return None;
        }
        let kin = Kinematics::new(self.info, drone);
        let tf = kin.tf();
        let margin = self.options.window_margin * tf;
        let world = &self.info.world;
        let p0 = kin.level(std::array::from_fn(|a| start.pos[a].clamp(world.lo[a], world.hi[a])));
        let mut route = Route::new(&kin, p0, start.vel);
        let mut done: Vec<(usize, f64)> = Vec::new();
        // Entering a stay (id 0) aims at the centre of the stay inside the world.
        // Candidate aims in a visit's cell: the point nearest to halfway between here and the
        // next visit's cell (least flying over both legs), then the point nearest to here.
        let goals_of = |v: &Visit, p: [f64; 3], next: Option<&Visit>| -> Vec<[f64; 3]> {
            match (v.id, self.inner[v.region]) {
                (0, Some(b)) => vec![kin.level(cell(&intersect(&b, world), 0, 1, f64::INFINITY, 0.0).lo)],
                _ => match targets.get(&(v.drone, v.region)) {
                    None => vec![[f64::NAN; 3]],
                    Some(b) => {
                        let near = kin.level(nearest(b, p));
                        let toward = next.and_then(|n| targets.get(&(n.drone, n.region)));
                        match toward {
                            Some(nb) => {
                                let q = cell(nb, 0, 1, f64::INFINITY, 0.0).lo;
                                let mid = kin.level(nearest(b, std::array::from_fn(|a| 0.5 * (p[a] + q[a]))));
                                if dist(mid, near) > SAME {
                                    vec![mid, near]
                                } else {
                                    vec![near]
                                }
                            }
                            None => vec![near],
                        }
                    }
                },
            }
        };
        // Ids of renewed patrol visits, above every id the formula produced.
        let mut next_id = usize::MAX / 2;
        // A stay that does not contain the start is entered first.
        let enter = ob.stays.iter().filter(|s| s.drone == drone).filter_map(|s| {
            let b = self.inner[s.region]?;
            (!b.contains(p0)).then_some(Visit {
                id: 0,
                drone,
                region: s.region,
                lo: 0.0,
                hi: s.lo,
                hold: s.hi - s.lo,
                period: None,
            })
        });
        pending.extend(enter);
        let mut rounds = 0;
        while !pending.is_empty() && rounds < 4 * self.options.max_patrol_windows {
            rounds += 1;
            let (p, t) = (route.last(), route.now() as f64 * tf);
            pending.sort_by(|a, b| a.hi.total_cmp(&b.hi).then(a.lo.total_cmp(&b.lo)));
            // The earliest deadline first; among equal windows the nearest; a visit that is not
            // reachable yet (behind a door still avoided) gives way to the next window.
            let mut best: Option<(usize, Scheduled)> = None;
            let mut g = 0;
            while g < pending.len() && best.is_none() {
                let (lo, hi) = (pending[g].lo, pending[g].hi);
                let mut h = g;
                while h < pending.len() && (pending[h].hi - hi).abs() < SAME && (pending[h].lo - lo).abs() < SAME {
                    let next = (0..pending.len())
                        .find(|&j| j != h && pending[j].hi >= pending[h].hi)
                        .map(|j| &pending[j]);
                    // The first aim whose visit is made in its window; else the last.
                    let mut chosen: Option<Scheduled> = None;
                    for goal in goals_of(&pending[h], p, next) {
                        let est = dist(p, goal) / self.info.drones[drone].vmax[0];
                        let space = self.space(drone, ob, t, t + est.max(tf), &done);
                        if !goal.iter().all(|c| c.is_finite()) {
                            continue;
                        }
                        let goal = match targets.get(&(drone, pending[h].region)) {
                            Some(b) if pending[h].id != 0 && space.blocks(goal) => {
                                space.free_point_in(b, goal).map_or(goal, |q| kin.level(q))
                            }
                            _ => goal,
                        };
                        let Some(path) = self.path(&kin, &space, p, goal, penalty, variant > 0) else {
                            continue;
                        };
                        let path: Vec<[f64; 3]> = path.into_iter().map(|q| kin.level(q)).collect();
                        let toward = next
                            .and_then(|n| targets.get(&(n.drone, n.region)))
                            .map(|b| kin.level(nearest(b, goal)));
                        let (next_route, arrive, made) =
                            self.visit(&kin, &route, &path, &pending[h], margin, &space, toward);
                        if made || chosen.as_ref().is_none_or(|c| !c.made) {
                            let len: f64 = path.windows(2).map(|w| dist(w[0], w[1])).sum();
                            chosen = Some(Scheduled {
                                made,
                                len,
                                route: next_route,
                                arrive,
                                path,
                            });
                        }
                        if made {
                            break;
                        }
                    }
                    if let Some(c) = chosen {
                        let better = best.as_ref().is_none_or(|(_, b)| (c.made, -c.len) > (b.made, -b.len));
                        if better {
                            best = Some((h, c));
                        }
                    }
                    h += 1;
                }
                g = h;
            }
            let Some((
                i,
                Scheduled {
                    route: next_route,
                    arrive,
                    path,
                    ..
                },
            )) = best
            else {
                // No finite aim, or no free path to any: this visit is left to the optimiser.
                pending.remove(0);
                continue;
            };
            let v = pending.remove(i);
            self.mark(penalty, &path);
            route = next_route;
            let arrived = arrive as f64 * tf;
            done.push((v.id, arrived));
            if let Some((period, until)) = v.period
                && arrived < until
            {
                next_id += 1;
                pending.push(Visit {
                    id: next_id,
                    lo: arrived + tf,
                    hi: arrived + period,
                    ..v
                });
            }
        }
        Some(route)
    }
}

/// The part of each region each drone aims at: the drone flies to the point of it nearest to
/// where it comes from.
type Targets = HashMap<(usize, usize), Aabb>;

/// Per visited region and drone, a box inside the region (and inside the drone's stays) kept
/// `clearance` from its faces, so that a drone at any point of it is that deep inside; drones
/// sharing a region get disjoint cells of a lattice over it, `gap` apart, so that their targets
/// stay apart whatever directions they come from.
fn targets(info: &MissionInfo, ob: &Obligations, boxes: &[Option<Aabb>], clearance: f64, gap: f64) -> Targets {
    let mut out = Targets::new();
    let drones_of = |region: usize| -> Vec<usize> {
        let mut ds: Vec<usize> = ob
            .visits
            .iter()
            .filter(|v| v.region == region)
            .map(|v| v.drone)
            .collect();
        ds.sort_unstable();
        ds.dedup();
        ds
    };
    for v in &ob.visits {
        let Some(b) = boxes[v.region] else { continue };
        let mut b = intersect(&b, &info.world);
        for s in ob.stays.iter().filter(|s| s.drone == v.drone) {
            if let Some(sb) = boxes[s.region] {
                let i = intersect(&b, &sb);
                if (0..3).all(|a| i.lo[a] <= i.hi[a]) {
                    b = i;
                }
            }
        }
        let sharing = drones_of(v.region);
        let rank = sharing.iter().position(|&d| d == v.drone).unwrap_or(0);
        out.insert((v.drone, v.region), cell(&b, rank, sharing.len(), clearance, gap));
    }
    out
}

/// Cell `rank` of `count` of `b`: `b` shrunk by `clearance` (at most a quarter of its extent,
/// so small regions keep room), then per axis cut into parts whose points lie `gap` apart (the
/// parts' centres spread over the whole shrunk extent, each part as wide as the gap allows).
/// The lattice cuts z first, then the longer horizontal axis, then the other, into as many
/// parts as fit: drones mostly approach a region horizontally, and a cell that spans the
/// region horizontally lets each drone aim at the region's near side. With `count` ≤ 1 the
/// cell is the whole shrunk box.
fn cell(b: &Aabb, rank: usize, count: usize, clearance: f64, gap: f64) -> Aabb {
    let inner: [(f64, f64); 3] = std::array::from_fn(|a| {
        let by = clearance.min(0.25 * (b.hi[a] - b.lo[a]).max(0.0));
        let c = 0.5 * (b.lo[a] + b.hi[a]);
        ((b.lo[a] + by).min(c), (b.hi[a] - by).max(c))
    });
    let extent = |a: usize| inner[a].1 - inner[a].0;
    let order = if extent(0) >= extent(1) { [2, 0, 1] } else { [2, 1, 0] };
    let mut parts = [1usize; 3];
    let mut left = count.max(1);
    for &a in &order {
        if left <= 1 {
            break;
        }
        let fit = (extent(a) / gap.max(SAME)).floor() as usize + 1;
        parts[a] = fit.min(left);
        left = left.div_ceil(parts[a]);
    }
    // Not enough room for points `gap` apart: the last axis takes the rest, closer (the
    // optimiser separates the drones).
    if left > 1 {
        parts[order[2]] *= left;
    }
    let mut r = rank;
    let mut out = *b;
    for a in 0..3 {
        let idx = r % parts[a];
        r /= parts[a];
        let (lo, hi) = inner[a];
        (out.lo[a], out.hi[a]) = if parts[a] == 1 {
            (lo, hi)
        } else {
            let spacing = (hi - lo) / (parts[a] - 1) as f64;
            let half = (0.5 * (spacing - gap)).max(0.0);
            let c = lo + spacing * idx as f64;
            ((c - half).max(lo), (c + half).min(hi))
        };
    }
    out
}

/// The point of `b` nearest to `p`.
fn nearest(b: &Aabb, p: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|a| p[a].clamp(b.lo[a], b.hi[a]))
}

/// Per drone, in order, the route variant that comes least close to the drones already chosen
/// (summed shortfall below `clearance` every `period` seconds); ties keep the lower variant.
fn deconflict(info: &MissionInfo, routes: &[Vec<Option<Route>>], clearance: f64, period: f64) -> Vec<usize> {
    let times: Vec<f64> = (0..=(info.horizon() / period) as usize)
        .map(|i| i as f64 * period)
        .collect();
    let mut chosen: Vec<Vec<[f64; 3]>> = Vec::new();
    let mut out = Vec::new();
    for (d, variants) in routes.iter().enumerate() {
        let kin = Kinematics::new(info, d);
        let mut best = (f64::INFINITY, 0, Vec::new());
        for (j, r) in variants.iter().enumerate() {
            let Some(r) = r else { continue };
            let track: Vec<[f64; 3]> = times.iter().map(|&t| r.position(&kin, t)).collect();
            let shortfall: f64 = chosen
                .iter()
                .map(|other| {
                    track
                        .iter()
                        .zip(other)
                        .map(|(p, q)| (clearance - dist(*p, *q)).max(0.0))
                        .sum::<f64>()
                })
                .sum();
            if shortfall < best.0 {
                best = (shortfall, j, track);
            }
        }
        if !best.2.is_empty() {
            chosen.push(best.2);
        }
        out.push(best.1);
    }
    out
}

/// Whether two of the drones' routes come closer than `clearance` at a time of the
/// `period` grid (drones without a route are left out, as [`deconflict`] leaves them).
fn conflict(info: &MissionInfo, routes: &[Option<&Route>], clearance: f64, period: f64) -> bool {
    let times: Vec<f64> = (0..=(info.horizon() / period) as usize)
        .map(|i| i as f64 * period)
        .collect();
    let tracks: Vec<Vec<[f64; 3]>> = routes
        .iter()
        .enumerate()
        .filter_map(|(d, r)| {
            let kin = Kinematics::new(info, d);
            r.map(|r| times.iter().map(|&t| r.position(&kin, t)).collect())
        })
        .collect();
    tracks.iter().enumerate().any(|(i, a)| {
        tracks[..i]
            .iter()
            .any(|b| a.iter().zip(b).any(|(p, q)| dist(*p, *q) < clearance))
    })
}

/// Writes drone `d`'s waypoints from its route (held at its last waypoint past its end).
fn write(layout: &Layout, info: &MissionInfo, d: usize, route: &Route, x: &mut [f64]) {
    for k in 1..=layout.segments() {
        let p = route.pos.get(k).copied().unwrap_or_else(|| route.last());
        for (a, &v) in p.iter().enumerate() {
            x[layout.pos(d, k, a)] = v.clamp(info.world.lo[a], info.world.hi[a]);
        }
    }
}

/// How much of the initialiser [`guesses`] runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Effort {
    /// The first route variant of each obligation set, in the formula's order, up to the first
    /// guess whose exact ρ(φ_s) is positive: that guess alone; else the sets' first variants
    /// whose routes keep the separation (on the deconfliction's time grid) or whose deciding
    /// failure cannot be a separation, highest exact ρ(φ_s) first (stable). One exact evaluation per set, no alternative routes: what a
    /// start that certifies at once needs, and in Boolean mode the first start's guess when
    /// none does.
    FirstCertified,
    /// Every obligation set and route variant, ranked.
    All,
}

/// The first route variant of every drone per obligation set, as an [`Effort::FirstCertified`]
/// pass built them, kept for an [`Effort::All`] pass of the same solve (same layout, starts,
/// options and `timed`), which goes on from them instead of routing every drone again.
/// Variant 0 starts from a flat penalty in both passes, so the routes, the penalties they
/// leave and the first guess's exact ρ(φ_s) are the same bits either way.
#[derive(Default)]
pub(crate) struct FirstRoutes {
    /// Per obligation set, in order, up to where the first pass stopped (a certified guess or
    /// the deadline).
    sets: Vec<FirstSet>,
}

struct FirstSet {
    /// Per drone: its variant-0 route and the grid penalty after it.
    drones: Vec<(Option<Route>, Vec<f64>)>,
    /// The guess of every drone's variant 0 and its exact ρ(φ_s), once evaluated.
    evaluated: Option<(Vec<f64>, f64)>,
}

/// The initialiser's guesses with their exact ρ(φ_s), best first (empty when the structure
/// gives nothing to plan; an [`Effort::All`] pass gives −∞ for a value it did not need: one
/// that is not positive); `timed`: the first routes are the fastest corridors to fly, not
/// the shortest ([`Grid::search`]). An [`Effort::FirstCertified`] pass records its routes in
/// `first`; an [`Effort::All`] pass takes them from there.
#[allow(clippy::too_many_arguments)]
pub(crate) fn guesses<S: Specification>(
    ev: &mut Evaluator<S>,
    layout: &Layout,
    starts: &[InitialState],
    options: &GuessOptions,
    k0: f64,
    deadline: Option<Instant>,
    effort: Effort,
    timed: bool,
    first: &mut FirstRoutes,
) -> Vec<(Vec<f64>, f64)> {
    let info = ev.spec.info().clone();
    // The formula's task with the mission's `via` hints: routes pass the hinted regions too.
    let Some(task) = info.structure.routed() else {
        return Vec::new();
    };
    let sets: Vec<Obligations> = Instantiate::new(options)
        .task(&task, 0.0, 0.0, false)
        .into_iter()
        .filter(|o| !o.is_empty())
        .collect();
    if sets.is_empty() {
        return Vec::new();
    }
    let regions = &info.structure.regions;
    let inner: Vec<Option<Aabb>> = regions.iter().map(|s| s.inner_box_within(&info.world)).collect();
    // A polytope or prism is routed around by its rows when every choice avoids it. One that
    // only some choices avoid (the antecedent of an implication, `always ((d in corridor) ->
    // ...)`) keeps its bounding box (a prism) or is left to the optimiser (a polytope): the
    // choice that avoids it outright is a strengthening, and kept exactly it can seal a
    // passage the mission means the drones to use (examples/corridor.fbl: certified from
    // fewer starts).
    let rows: Vec<Option<Rows>> = regions
        .iter()
        .enumerate()
        .map(|(r, shape)| {
            let always = sets.iter().all(|o| o.avoids.iter().any(|a| a.region == r));
            always.then(|| convex_rows(shape)).flatten()
        })
        .collect();
    let outer: Vec<Option<Aabb>> = regions
        .iter()
        .zip(&rows)
        .map(|(s, r)| match (s, r) {
            (Shape::Polytope { .. }, Some(r)) => convex_bounds(r, &info.world),
            _ => s.bounds_within(&info.world),
        })
        .collect();
    let c = options.clearance;
    let mut grid_boxes: Vec<Aabb> = Vec::new();
    let mut fine: Vec<(Aabb, [bool; 3])> = Vec::new();
    for o in &sets {
        let avoided = o.avoids.iter().map(|a| outer[a.region]);
        let stayed = o.stays.iter().map(|s| inner[s.region]);
        for b in avoided.chain(stayed).flatten() {
            grid_boxes.push(inflate(&b, c));
            grid_boxes.push(b);
        }
        for a in &o.avoids {
            if let (Some(b), Some(r)) = (outer[a.region], &rows[a.region]) {
                // Axes a row leans along (not one of the box's own faces).
                let axes =
                    std::array::from_fn(|ax| r.iter().any(|(n, _)| n[ax].abs() > SAME && n[ax].abs() < 1.0 - SAME));
                fine.push((inflate(&b, c), axes));
            }
        }
    }
    let grid = Grid::new(&info.world, &grid_boxes, &fine, options.grid_divisions);
    // The fastest drone's speed bound, for the margins strictification adds.
    let fastest = info.drones.iter().map(|d| norm(d.vmax)).fold(0.0, f64::max);
    let router = Router {
        info: &info,
        grid: &grid,
        inner: &inner,
        outer: &outer,
        rows: &rows,
        options,
        keep_out: 0.5 * fastest * info.grid.sample_period() + 0.1 * c,
        timed,
    };
    let hover: Vec<f64> = {
        let mut x = vec![0.0; layout.len()];
        for (d, s) in starts.iter().enumerate() {
            for k in 1..=layout.segments() {
                for a in 0..3 {
                    x[layout.pos(d, k, a)] = s.pos[a].clamp(info.world.lo[a], info.world.hi[a]);
                }
            }
        }
        x
    };
    let mut scored: Vec<(f64, f64, f64, Vec<f64>)> = Vec::new();
    // Effort::FirstCertified's uncertified guesses with their exact ρ(φ_s).
    let mut first_variants: Vec<(Vec<f64>, f64)> = Vec::new();
    let variants = match effort {
        Effort::FirstCertified => 1,
        Effort::All => options.alternatives.max(1),
    };
    let drones = starts.len();
    let sep = info.max_separation;
    // Drones sharing a region aim this far apart: the separation, the margin
    // strictification adds to it (at most max ‖v̄‖·h, `docs/semantics.md` §8), and a tenth of
    // the clearance for rounding and phase 1.
    let gap = if sep > 0.0 {
        sep + fastest * info.grid.sample_period() + 0.1 * c
    } else {
        0.0
    };
    if effort == Effort::FirstCertified {
        first.sets.clear();
    }
    for (i, ob) in sets.iter().enumerate() {
        if deadline.is_some_and(|d| Instant::now() >= d) {
            break;
        }
        let tg = targets(&info, ob, &inner, c, gap);
        // The first pass's routes of this set, if it got this far.
        let mut recorded = match effort {
            Effort::All => first.sets.get_mut(i).map(|f| std::mem::take(&mut f.drones)),
            Effort::FirstCertified => None,
        };
        let mut kept = Vec::new();
        // routes[d][j]: drone d's route variant j (None: nothing to plan, or no finite target).
        let routes: Vec<Vec<Option<Route>>> = starts
            .iter()
            .enumerate()
            .map(|(d, s)| {
                let (mut variant_routes, mut penalty) = match recorded.as_mut().and_then(|r| r.get_mut(d)) {
                    Some((r, p)) => (vec![r.take()], std::mem::take(p)),
                    None => (Vec::new(), vec![1.0; grid.len()]),
                };
                for j in variant_routes.len()..variants {
                    variant_routes.push(router.route(d, s, ob, &tg, &mut penalty, j));
                }
                if effort == Effort::FirstCertified {
                    kept.push((variant_routes[0].clone(), penalty));
                }
                variant_routes
            })
            .collect();
        let known = match effort {
            Effort::All => first.sets.get_mut(i).and_then(|f| f.evaluated.take()),
            Effort::FirstCertified => {
                first.sets.push(FirstSet {
                    drones: kept,
                    evaluated: None,
                });
                None
            }
        };
        // The same variant for every drone, and (with separation, and a choice to make) a
        // greedy choice per drone that keeps clear of the drones chosen before it.
        let mut combos: Vec<Vec<usize>> = (0..variants).map(|j| vec![j; drones]).collect();
        if drones > 1 && sep > 0.0 && variants > 1 {
            combos.insert(0, deconflict(&info, &routes, sep + c, options.deconflict_period));
        }
        for combo in combos {
            let mut x = hover.clone();
            let mut lateness = 0.0;
            for (d, &j) in combo.iter().enumerate() {
                if let Some(r) = &routes[d][j] {
                    lateness += r.lateness;
                    write(layout, &info, d, r, &mut x);
                }
            }
            if scored.iter().any(|s| s.3 == x) {
                continue;
            }
            let strict = match &known {
                Some((g, strict)) if *g == x => *strict,
                // The full ranking reads only whether a guess certifies (its value is not
                // returned to anyone), and the test stops at the first conjunct that fails.
                _ if effort == Effort::All => ev.strict_if_positive(&x).ok().flatten().unwrap_or(f64::NEG_INFINITY),
                _ => ev.strict(&x).unwrap_or(f64::NEG_INFINITY),
            };
            if effort == Effort::FirstCertified {
                if let Some(f) = first.sets.last_mut() {
                    f.evaluated = Some((x.clone(), strict));
                }
                if strict > 0.0 {
                    return vec![(x, strict)];
                }
                // Routes that come closer than the separation are what the alternatives and
                // their deconfliction are for: such a guess is not offered in their place,
                // unless its exact ρ(φ_s) is below −gap. A separation predicate is never below
                // −(bound + strictification margin) ≥ −gap, and the exact value is that of
                // one predicate, so then the deciding failure is not a separation, and
                // deconflicting would not remove it.
                let chosen: Vec<Option<&Route>> =
                    combo.iter().enumerate().map(|(d, &j)| routes[d][j].as_ref()).collect();
                if sep <= 0.0 || strict < -gap || !conflict(&info, &chosen, sep + c, options.deconflict_period) {
                    first_variants.push((x, strict));
                }
                continue;
            }
            let smooth = ev.smooth(&x, k0).unwrap_or(f64::NEG_INFINITY);
            scored.push((strict, smooth, lateness, x));
        }
    }
    if effort == Effort::FirstCertified {
        first_variants.sort_by(|a, b| b.1.total_cmp(&a.1));
        return first_variants;
    }
    // Certified-looking first, then by smooth robustness; stable, so ties keep the order of
    // choices and variants.
    scored.sort_by(|a, b| {
        (b.0 > 0.0)
            .cmp(&(a.0 > 0.0))
            .then(b.1.total_cmp(&a.1))
            .then(a.2.total_cmp(&b.2))
    });
    scored.into_iter().map(|s| (s.3, s.0)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_walked_partition_point_is_the_binary_searched_one() {
        let l = [-5.0, -2.5, -1.0, 0.0, 0.5, 2.0, 4.75, 5.0];
        let probes = [
            -6.0,
            -5.0,
            -3.0,
            -2.5,
            -0.0,
            0.0,
            0.25,
            2.0,
            3.0,
            5.0,
            7.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        for p in probes {
            for hint in 0..=l.len() + 2 {
                assert_eq!(
                    partition_point_from(&l, p, hint),
                    l.partition_point(|&x| x <= p),
                    "p = {p}, hint {hint}"
                );
            }
        }
    }

    /// The band 6 ≤ x + y ≤ 7, 1 ≤ x ≤ 6 across an 8 m × 8 m room, as an obstacle grown by
    /// `c`, with the grid that routes around it.
    fn slanted_slab(c: f64) -> (Aabb, Space, Grid) {
        let world = Aabb {
            lo: [0.0, 0.0, 0.9],
            hi: [8.0, 8.0, 1.1],
        };
        let shape = Shape::Polytope {
            normals: vec![[-1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]],
            offsets: vec![-6.0, 7.0, -1.0, 6.0],
        };
        let rows = convex_rows(&shape).unwrap();
        let raw = convex_bounds(&rows, &world).unwrap();
        let inflated = inflate(&raw, c);
        let grid = Grid::new(&world, &[inflated, raw], &[(inflated, [true, true, false])], 6);
        let space = Space {
            inside: world,
            obstacles: vec![Obstacle {
                inflated,
                raw,
                rows: Some(rows),
            }],
            clearance: c,
        };
        (world, space, grid)
    }

    #[test]
    fn a_slanted_polytope_blocks_its_own_cells_not_its_bounding_box() {
        let (_, space, grid) = slanted_slab(0.15);
        let raw = space.obstacles[0].raw;
        // The box of the polytope's vertices inside the world.
        for (got, want) in raw.lo.iter().chain(&raw.hi).zip([1.0, 0.0, 0.9, 6.0, 6.0, 1.1]) {
            assert!((got - want).abs() < 1e-9, "{raw:?}");
        }
        // Inside the band, and inside its bounding box on either side of it.
        assert!(space.blocks([3.0, 3.5, 1.0]));
        assert!(!space.blocks([2.0, 2.0, 1.0]) && !space.blocks([5.0, 5.0, 1.0]));
        assert!(!space.segment_free([2.0, 2.0, 1.0], [5.0, 5.0, 1.0]));
        assert!(space.segment_free([2.0, 2.0, 1.0], [4.0, 1.5, 1.0]));
        // Around its west end (x < 1), as the routes go: every leg free.
        let (a, b) = ([2.0, 2.0, 1.0], [2.2, 5.3, 1.0]);
        let flat = vec![1.0; grid.len()];
        let pts = pull(&space, &grid, &flat, &grid.search(&space, a, b, &flat, None).unwrap());
        assert!(pts.len() >= 3, "{pts:?}");
        for w in pts.windows(2) {
            assert!(space.segment_free(w[0], w[1]), "{pts:?}");
        }
        assert!(pts.iter().any(|p| p[0] < 1.0 - 0.15), "{pts:?}");
    }

    #[test]
    fn an_aim_inside_an_avoided_region_moves_to_the_nearest_free_point_of_the_target() {
        let (_, space, _) = slanted_slab(0.15);
        // A target box straddling the band's upper face: its corner toward the band is blocked.
        let target = Aabb {
            lo: [1.9, 4.9, 1.0],
            hi: [2.4, 5.4, 1.0],
        };
        let aim = [1.9, 4.9, 1.0];
        assert!(space.blocks(aim));
        let q = space.free_point_in(&target, aim).unwrap();
        assert!(!space.blocks(q) && target.contains(q), "{q:?}");
        // Beyond the grown face x + y ≤ 7 + 0.15·√2, and no farther than the target's far corner.
        assert!(q[0] + q[1] > 7.0 + 0.15 * 2f64.sqrt(), "{q:?}");
        // A target wholly inside leaves nothing to move to.
        let buried = Aabb {
            lo: [3.0, 3.4, 1.0],
            hi: [3.1, 3.5, 1.0],
        };
        assert_eq!(space.free_point_in(&buried, [3.0, 3.4, 1.0]), None);
    }

    #[test]
    fn the_grid_routes_around_an_obstacle_on_the_straight_line() {
        let world = Aabb {
            lo: [0.0, 0.0, 0.9],
            hi: [10.0, 10.0, 1.1],
        };
        let wall = Aabb {
            lo: [3.0, 4.0, 0.0],
            hi: [5.0, 6.0, 3.0],
        };
        let inflated = inflate(&wall, 0.2);
        let grid = Grid::new(&world, &[inflated, wall], &[], GuessOptions::default().grid_divisions);
        let space = Space {
            inside: world,
            obstacles: vec![Obstacle {
                inflated,
                raw: wall,
                rows: None,
            }],
            clearance: 0.2,
        };
        let (a, b) = ([1.0, 2.0, 1.0], [7.5, 8.5, 1.0]);
        assert!(!space.segment_free(a, b));
        let flat = vec![1.0; grid.len()];
        let pts = pull(&space, &grid, &flat, &grid.search(&space, a, b, &flat, None).unwrap());
        assert!(pts.len() >= 3, "{pts:?}");
        for w in pts.windows(2) {
            assert!(space.segment_free(w[0], w[1]), "{pts:?}");
        }
        assert_eq!(pts[0], a);
        assert_eq!(*pts.last().unwrap(), b);
    }

    #[test]
    fn the_timed_search_takes_the_side_of_an_obstacle_that_is_faster_to_fly() {
        // From (0, 0) to (8, 4) at 1 m/s per axis, past a wall across the straight line. Both
        // sides are the same 12 m in steps between face neighbours (monotone staircases), but
        // with the wall at y ∈ [1.2, 3.8] the flight below it takes 5.1 + 3 ≈ 8.1 s and above
        // it at least 3.9 + 5 = 8.9 s; with the wall at y ∈ [0.2, 2.8], the other way round.
        // A fine grid, so that cell centres stand for the points.
        let world = Aabb {
            lo: [-1.0, -1.0, 0.9],
            hi: [9.0, 5.0, 1.1],
        };
        let pace = Pace {
            vmax: [1.0; 3],
            speed: None,
        };
        for (lo, hi) in [(1.2, 3.8), (0.2, 2.8)] {
            let wall = Aabb {
                lo: [3.0, lo, 0.0],
                hi: [5.0, hi, 3.0],
            };
            let inflated = inflate(&wall, 0.1);
            let grid = Grid::new(&world, &[inflated, wall], &[], 40);
            let space = Space {
                inside: world,
                obstacles: vec![Obstacle {
                    inflated,
                    raw: wall,
                    rows: None,
                }],
                clearance: 0.1,
            };
            let (a, b) = ([0.0, 0.0, 1.0], [8.0, 4.0, 1.0]);
            let flat = vec![1.0; grid.len()];
            let corridor = grid.search(&space, a, b, &flat, Some(&pace)).unwrap();
            let pts = pull(&space, &grid, &flat, &corridor);
            for w in pts.windows(2) {
                assert!(space.segment_free(w[0], w[1]), "{pts:?}");
            }
            // The slow side could not take less than 8.9 s.
            let time: f64 = pts.windows(2).map(|w| pace.time(w[0], w[1])).sum();
            assert!(time < 8.5, "wall y ∈ [{lo}, {hi}]: {time} s along {pts:?}");
        }
    }

    #[test]
    fn patrols_become_recurring_visits() {
        let task = Task::Always {
            lo: 0.0,
            hi: 60.0,
            task: Box::new(Task::Eventually {
                lo: 0.0,
                hi: 10.0,
                task: Box::new(Task::In { drone: 0, region: 0 }),
            }),
        };
        let sets = Instantiate::new(&GuessOptions::default()).task(&task, 0.0, 0.0, false);
        assert_eq!(sets.len(), 1);
        let v = &sets[0].visits;
        assert_eq!(v.len(), 1);
        assert_eq!((v[0].lo, v[0].hi), (0.0, 10.0));
        assert_eq!(v[0].period, Some((10.0, 60.0)));
    }

    #[test]
    fn until_ends_the_avoid_at_its_visit_and_choices_multiply() {
        let task = Task::All(vec![
            Task::Until {
                lo: 0.0,
                hi: 40.0,
                hold: Box::new(Task::Out { drone: 0, region: 1 }),
                reach: Box::new(Task::In { drone: 0, region: 2 }),
            },
            Task::Any(vec![
                Task::Eventually {
                    lo: 0.0,
                    hi: 50.0,
                    task: Box::new(Task::In { drone: 0, region: 3 }),
                },
                Task::Eventually {
                    lo: 0.0,
                    hi: 50.0,
                    task: Box::new(Task::In { drone: 0, region: 4 }),
                },
            ]),
        ]);
        let sets = Instantiate::new(&GuessOptions::default()).task(&task, 0.0, 0.0, false);
        assert_eq!(sets.len(), 2);
        for s in &sets {
            assert_eq!(s.avoids[0].until, Some(s.visits[0].id));
            assert_eq!(s.visits[0].region, 2);
        }
        assert_eq!(sets[0].visits[1].region, 3);
        assert_eq!(sets[1].visits[1].region, 4);
    }
}
