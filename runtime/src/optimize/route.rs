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
//! each entirely free or entirely inside an avoided box. A* over face-adjacent free cells finds
//! an obstacle-free corridor between two points; string pulling shortens it to a few straight
//! legs. We chose this over sampling-based planners (RRT*, PRM) because the missions' regions
//! are boxes: the decomposition is exact for them, deterministic, and small (a few hundred
//! cells), so a search costs microseconds and needs no seed; other shapes (balls, cylinders,
//! prisms, regions unbounded in z) are planned around through their bounding boxes within the
//! world, which is conservative, and visited or stayed in through a box inside them
//! ([`crate::mission::Shape::inner_box_within`]). Alternative routes in other homotopy classes
//! (left, right or over an obstacle) come from re-running the search with the cells of the
//! routes found so far penalised.
//!
//! # Schedules
//!
//! Each drone's visits are taken earliest deadline first; visits with equal windows (targets
//! "in any order") nearest first, skipping those not reachable yet (a door still avoided). A
//! drone flies to each target as soon as the window allows (arriving no earlier than its
//! start), holds as long as asked, and waits there until it must leave for the next one. Legs
//! are flown along their polyline with a smooth-step profile whose duration respects the
//! per-axis speed and acceleration bounds, so sampling the route at the waypoint times gives a
//! guess the phase-1 projection changes little. Drones sharing a target region get distinct
//! points of it.
//!
//! Candidates (choice × route variant) are ranked by exact ρ(φ_s), then by ρ̃ at the first
//! continuation stage; the planner's start i flies candidate i.

use std::collections::{BinaryHeap, HashMap};
use std::time::Instant;

use super::GuessOptions;
use super::sqp::Evaluator;
use crate::mission::{Aabb, MissionInfo};
use crate::spec::Specification;
use crate::structure::Task;
use crate::trajectory::{InitialState, Layout};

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

/// The free space of one leg: the world (or the stays' intersection) minus the active avoids.
struct Space {
    inside: Aabb,
    /// (inflated, raw) boxes to keep out of.
    obstacles: Vec<(Aabb, Aabb)>,
}

impl Space {
    fn blocks(&self, p: [f64; 3]) -> bool {
        !self.inside.contains(p) || self.obstacles.iter().any(|(inf, _)| strictly_in(inf, p))
    }
    /// Whether a→b is free; an endpoint inside an inflated box is tested against the raw box.
    fn segment_free(&self, a: [f64; 3], b: [f64; 3]) -> bool {
        let grown = inflate(&self.inside, SAME);
        if !grown.contains(a) || !grown.contains(b) {
            return false;
        }
        self.obstacles.iter().all(|(inf, raw)| {
            let test = if strictly_in(inf, a) || strictly_in(inf, b) {
                raw
            } else {
                inf
            };
            !segment_hits(a, b, test)
        })
    }
}

fn strictly_in(b: &Aabb, p: [f64; 3]) -> bool {
    (0..3).all(|i| b.lo[i] < p[i] && p[i] < b.hi[i])
}

/// A rectilinear grid over the world along every obstacle face.
struct Grid {
    lines: [Vec<f64>; 3],
}

impl Grid {
    /// `divisions`: `GuessOptions::grid_divisions`.
    fn new(world: &Aabb, boxes: &[Aabb], divisions: usize) -> Self {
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
        Self { lines }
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
    fn center(&self, c: [usize; 3]) -> [f64; 3] {
        std::array::from_fn(|a| 0.5 * (self.lines[a][c[a]] + self.lines[a][c[a] + 1]))
    }
    /// The cells the segment a→b passes through (sampled at a quarter of the smallest cell).
    fn crossed(&self, a: [f64; 3], b: [f64; 3]) -> Vec<usize> {
        let smallest = (0..3)
            .flat_map(|ax| self.lines[ax].windows(2).map(|w| w[1] - w[0]))
            .fold(f64::INFINITY, f64::min)
            .max(SMALLEST_CELL);
        let steps =
            ((dist(a, b) / (smallest / CROSSING_SAMPLES_PER_CELL)).ceil() as usize).clamp(1, MAX_CROSSING_SAMPLES);
        let mut out: Vec<usize> = (0..=steps)
            .map(|i| {
                let u = i as f64 / steps as f64;
                self.index(self.locate(std::array::from_fn(|ax| a[ax] + u * (b[ax] - a[ax]))))
            })
            .collect();
        out.dedup();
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
    fn search(&self, space: &Space, a: [f64; 3], b: [f64; 3], penalty: &[f64]) -> Option<Vec<[f64; 3]>> {
        let n = self.len();
        let (start, goal) = (self.index(self.locate(a)), self.index(self.locate(b)));
        if start == goal {
            return Some(vec![a, b]);
        }
        let free: Vec<bool> = (0..n)
            .map(|i| i == start || i == goal || !space.blocks(self.center(self.cell(i))))
            .collect();
        let mut g = vec![f64::INFINITY; n];
        let mut from = vec![usize::MAX; n];
        #[derive(PartialEq)]
        struct Entry(f64, usize);
        impl Eq for Entry {}
        impl PartialOrd for Entry {
            fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
                Some(self.cmp(o))
            }
        }
        impl Ord for Entry {
            fn cmp(&self, o: &Self) -> std::cmp::Ordering {
                o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
            }
        }
        let mut open = BinaryHeap::new();
        g[start] = 0.0;
        let goal_c = self.center(self.cell(goal));
        open.push(Entry(dist(self.center(self.cell(start)), goal_c), start));
        let dims = self.dims();
        while let Some(Entry(_, i)) = open.pop() {
            if i == goal {
                break;
            }
            let c = self.cell(i);
            let pc = self.center(c);
            for a in 0..3 {
                for step in [-1i64, 1] {
                    let j = c[a] as i64 + step;
                    if j < 0 || j >= dims[a] as i64 {
                        continue;
                    }
                    let mut nc = c;
                    nc[a] = j as usize;
                    let ni = self.index(nc);
                    if !free[ni] {
                        continue;
                    }
                    let q = self.center(nc);
                    let cost = g[i] + dist(pc, q) * penalty[ni];
                    if cost < g[ni] {
                        g[ni] = cost;
                        from[ni] = i;
                        open.push(Entry(cost + dist(q, goal_c), ni));
                    }
                }
            }
        }
        if !g[goal].is_finite() {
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
        pts.extend(
            cells[1..cells.len().saturating_sub(1)]
                .iter()
                .map(|&c| self.center(self.cell(c))),
        );
        pts.push(b);
        Some(pts)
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
        grid.crossed(a, b)
            .into_iter()
            .filter(|c| !ends.contains(c))
            .map(|c| penalty[c])
            .fold(1.0, f64::max)
    };
    let mut out = vec![pts[0]];
    let mut i = 0;
    while i + 1 < pts.len() {
        let mut j = pts.len() - 1;
        while j > i + 1 {
            let own = pts[i..=j].windows(2).map(|w| worst(w[0], w[1])).fold(1.0, f64::max);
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

/// One timed move: wait at `path[0]` until `depart`, then fly `path` in `duration` seconds.
#[derive(Clone, Debug)]
struct Move {
    depart: f64,
    duration: f64,
    path: Vec<[f64; 3]>,
}

/// A drone's schedule: its moves and how late its visits were (s, summed).
#[derive(Clone, Debug)]
struct Route {
    start: [f64; 3],
    moves: Vec<Move>,
    lateness: f64,
}

impl Route {
    fn position(&self, t: f64) -> [f64; 3] {
        let mut p = self.start;
        for m in &self.moves {
            if t < m.depart {
                return p;
            }
            let s = ((t - m.depart) / m.duration.max(SAME)).clamp(0.0, 1.0);
            let s = s * s * (3.0 - 2.0 * s);
            let lens: Vec<f64> = m.path.windows(2).map(|w| dist(w[0], w[1])).collect();
            let total: f64 = lens.iter().sum();
            let mut target = s * total;
            p = *m.path.last().expect("a move has a target");
            for (w, &l) in m.path.windows(2).zip(&lens) {
                if target <= l && l > 0.0 {
                    let u = target / l;
                    p = std::array::from_fn(|a| w[0][a] + u * (w[1][a] - w[0][a]));
                    break;
                }
                target -= l;
            }
            if s < 1.0 {
                return p;
            }
        }
        p
    }
}

/// Per-drone routing context for one obligation set.
struct Router<'a> {
    info: &'a MissionInfo,
    grid: &'a Grid,
    /// Per region, a box inside it (visits aim there, stays keep to it).
    inner: &'a [Option<Aabb>],
    /// Per region, its bounding box (avoids keep out of it).
    outer: &'a [Option<Aabb>],
    options: &'a GuessOptions,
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
                obstacles.push((inflate(&b, c), b));
            }
        }
        Space { inside, obstacles }
    }

    /// Seconds to fly `path` from rest to rest under the smooth-step profile.
    fn duration(&self, drone: usize, path: &[[f64; 3]]) -> f64 {
        let d = &self.info.drones[drone];
        (0..3)
            .map(|a| {
                let len: f64 = path.windows(2).map(|w| (w[1][a] - w[0][a]).abs()).sum();
                // Smooth step: peak speed 1.5·len/τ, peak acceleration 6·len/τ².
                (1.5 * len / d.vmax[a]).max((6.0 * len / d.amax[a]).sqrt())
            })
            .fold(0.0, f64::max)
    }

    fn path(&self, space: &Space, a: [f64; 3], b: [f64; 3], penalty: &[f64], detour: bool) -> Option<Vec<[f64; 3]>> {
        if !detour && space.segment_free(a, b) {
            return Some(vec![a, b]);
        }
        self.grid
            .search(space, a, b, penalty)
            .map(|pts| pull(space, self.grid, penalty, &pts))
    }

    /// The schedule of `drone`, or `None` if it has nothing to do.
    fn route(
        &self,
        drone: usize,
        start: [f64; 3],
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
        let tf = self.info.grid.waypoint_period();
        let margin = self.options.window_margin * tf;
        let horizon = self.info.horizon();
        let mut route = Route {
            start,
            moves: Vec::new(),
            lateness: 0.0,
        };
        let mut done: Vec<(usize, f64)> = Vec::new();
        let (mut t, mut p) = (0.0, start);
        // Entering a stay (id 0) aims at the centre of the stay inside the world.
        let goal_of = |v: &Visit| match (v.id, self.inner[v.region]) {
            (0, Some(b)) => spread(&intersect(&b, &self.info.world), 0, 1, 0.0),
            _ => targets.get(&(v.drone, v.region)).copied().unwrap_or([f64::NAN; 3]),
        };
        // Ids of renewed patrol visits, above every id the formula produced.
        let mut next_id = usize::MAX / 2;
        // A stay that does not contain the start is entered first.
        let enter = ob.stays.iter().filter(|s| s.drone == drone).filter_map(|s| {
            let b = self.inner[s.region]?;
            (!b.contains(start)).then_some(Visit {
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
            pending.sort_by(|a, b| a.hi.total_cmp(&b.hi).then(a.lo.total_cmp(&b.lo)));
            // The earliest deadline first; among equal windows the nearest; a visit that is not
            // reachable yet (behind a door still avoided) gives way to the next window.
            let mut best: Option<(f64, usize, Vec<[f64; 3]>)> = None;
            let mut g = 0;
            while g < pending.len() && best.is_none() {
                let (lo, hi) = (pending[g].lo, pending[g].hi);
                let mut h = g;
                while h < pending.len() && (pending[h].hi - hi).abs() < SAME && (pending[h].lo - lo).abs() < SAME {
                    let goal = goal_of(&pending[h]);
                    let est = dist(p, goal) / self.info.drones[drone].vmax[0];
                    let space = self.space(drone, ob, t, t + est.max(tf), &done);
                    if goal.iter().all(|c| c.is_finite())
                        && let Some(path) = self.path(&space, p, goal, penalty, variant > 0)
                    {
                        let len: f64 = path.windows(2).map(|w| dist(w[0], w[1])).sum();
                        if best.as_ref().is_none_or(|b| len < b.0) {
                            best = Some((len, h, path));
                        }
                    }
                    h += 1;
                }
                g = h;
            }
            let (len, i, path) = match best {
                Some(b) => b,
                None => {
                    let goal = goal_of(&pending[0]);
                    (dist(p, goal), 0, vec![p, goal])
                }
            };
            let v = pending.remove(i);
            if path.iter().flatten().any(|c| !c.is_finite()) {
                continue;
            }
            let mut used: Vec<usize> = path.windows(2).flat_map(|w| self.grid.crossed(w[0], w[1])).collect();
            used.sort_unstable();
            used.dedup();
            for c in used {
                penalty[c] *= self.options.route_penalty;
            }
            let duration = self.duration(drone, &path);
            let depart = t.max(v.lo + margin - duration);
            let arrive = depart + duration;
            route.lateness += (arrive - (v.hi - margin)).max(0.0);
            if len > SAME {
                route.moves.push(Move { depart, duration, path });
            }
            done.push((v.id, arrive));
            t = (arrive + v.hold + tf).min(horizon);
            p = goal_of(&v);
            if let Some((period, until)) = v.period
                && arrive < until
            {
                next_id += 1;
                pending.push(Visit {
                    id: next_id,
                    lo: arrive + tf,
                    hi: arrive + period,
                    ..v
                });
            }
        }
        Some(route)
    }
}

/// The point each drone aims at in each region it visits.
type Targets = HashMap<(usize, usize), [f64; 3]>;

/// Points of each visited region for each of its drones (distinct points for drones sharing a
/// region), inside the drone's stays.
fn targets(info: &MissionInfo, ob: &Obligations, boxes: &[Option<Aabb>], clearance: f64) -> Targets {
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
        out.insert((v.drone, v.region), spread(&b, rank, sharing.len(), clearance));
    }
    out
}

/// Point `rank` of `count` inside `b`: the centre for one, else a lattice over the box's
/// interior (kept `clearance` inside where the box allows).
fn spread(b: &Aabb, rank: usize, count: usize, clearance: f64) -> [f64; 3] {
    let c: [f64; 3] = std::array::from_fn(|a| 0.5 * (b.lo[a] + b.hi[a]));
    if count <= 1 {
        return c;
    }
    let per = (count as f64).cbrt().ceil() as usize;
    let idx = [rank % per, rank / per % per, rank / (per * per)];
    std::array::from_fn(|a| {
        let half = (0.5 * (b.hi[a] - b.lo[a]) - clearance).max(0.0);
        if per == 1 || half == 0.0 {
            return c[a];
        }
        c[a] - half + 2.0 * half * idx[a] as f64 / (per - 1) as f64
    })
}

/// Per drone, in order, the route variant that comes least close to the drones already chosen
/// (summed shortfall below `clearance` every `period` seconds); ties keep the lower variant.
fn deconflict(routes: &[Vec<Option<Route>>], clearance: f64, horizon: f64, period: f64) -> Vec<usize> {
    let times: Vec<f64> = (0..=(horizon / period) as usize).map(|i| i as f64 * period).collect();
    let mut chosen: Vec<Vec<[f64; 3]>> = Vec::new();
    let mut out = Vec::new();
    for variants in routes {
        let mut best = (f64::INFINITY, 0, Vec::new());
        for (j, r) in variants.iter().enumerate() {
            let Some(r) = r else { continue };
            let track: Vec<[f64; 3]> = times.iter().map(|&t| r.position(t)).collect();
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

/// Writes drone `d`'s waypoints from its route.
fn write(layout: &Layout, info: &MissionInfo, d: usize, route: &Route, x: &mut [f64]) {
    let tf = info.grid.waypoint_period();
    for k in 1..=layout.segments() {
        let p = route.position(k as f64 * tf);
        for (a, &v) in p.iter().enumerate() {
            x[layout.pos(d, k, a)] = v.clamp(info.world.lo[a], info.world.hi[a]);
        }
    }
}

/// The initialiser's guesses, best first (empty when the structure gives nothing to plan).
pub(crate) fn guesses<S: Specification>(
    ev: &mut Evaluator<S>,
    layout: &Layout,
    starts: &[InitialState],
    options: &GuessOptions,
    k0: f64,
    deadline: Option<Instant>,
) -> Vec<Vec<f64>> {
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
    let outer: Vec<Option<Aabb>> = regions.iter().map(|s| s.bounds_within(&info.world)).collect();
    let c = options.clearance;
    let mut grid_boxes: Vec<Aabb> = Vec::new();
    for o in &sets {
        let avoided = o.avoids.iter().map(|a| outer[a.region]);
        let stayed = o.stays.iter().map(|s| inner[s.region]);
        for b in avoided.chain(stayed).flatten() {
            grid_boxes.push(inflate(&b, c));
            grid_boxes.push(b);
        }
    }
    let grid = Grid::new(&info.world, &grid_boxes, options.grid_divisions);
    let router = Router {
        info: &info,
        grid: &grid,
        inner: &inner,
        outer: &outer,
        options,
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
    let mut scored: Vec<(bool, f64, f64, Vec<f64>)> = Vec::new();
    let variants = options.alternatives.max(1);
    let drones = starts.len();
    let sep = info.max_separation;
    for ob in &sets {
        if deadline.is_some_and(|d| Instant::now() >= d) {
            break;
        }
        let tg = targets(&info, ob, &inner, c);
        // routes[d][j]: drone d's route variant j (None: nothing to plan, or no finite target).
        let routes: Vec<Vec<Option<Route>>> = starts
            .iter()
            .enumerate()
            .map(|(d, s)| {
                let start = std::array::from_fn(|a| s.pos[a].clamp(info.world.lo[a], info.world.hi[a]));
                let mut penalty = vec![1.0; grid.len()];
                (0..variants)
                    .map(|j| router.route(d, start, ob, &tg, &mut penalty, j))
                    .collect()
            })
            .collect();
        // The same variant for every drone, and (with separation) a greedy choice per drone
        // that keeps clear of the drones chosen before it.
        let mut combos: Vec<Vec<usize>> = (0..variants).map(|j| vec![j; drones]).collect();
        if drones > 1 && sep > 0.0 {
            combos.insert(
                0,
                deconflict(&routes, sep + c, info.horizon(), options.deconflict_period),
            );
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
            let strict = ev.exact(&x).map(|e| e.1).unwrap_or(f64::NEG_INFINITY);
            let smooth = ev.smooth(&x, k0).unwrap_or(f64::NEG_INFINITY);
            scored.push((strict > 0.0, smooth, lateness, x));
        }
    }
    // Certified-looking first, then by smooth robustness; stable, so ties keep the order of
    // choices and variants.
    scored.sort_by(|a, b| b.0.cmp(&a.0).then(b.1.total_cmp(&a.1)).then(a.2.total_cmp(&b.2)));
    scored.into_iter().map(|s| s.3).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let grid = Grid::new(&world, &[inflated, wall], GuessOptions::default().grid_divisions);
        let space = Space {
            inside: world,
            obstacles: vec![(inflated, wall)],
        };
        let (a, b) = ([1.0, 2.0, 1.0], [7.5, 8.5, 1.0]);
        assert!(!space.segment_free(a, b));
        let flat = vec![1.0; grid.len()];
        let pts = pull(&space, &grid, &flat, &grid.search(&space, a, b, &flat).unwrap());
        assert!(pts.len() >= 3, "{pts:?}");
        for w in pts.windows(2) {
            assert!(space.segment_free(w[0], w[1]), "{pts:?}");
        }
        assert_eq!(pts[0], a);
        assert_eq!(*pts.last().unwrap(), b);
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
