//! The directed initial guess: per drone, the best of hovering and flying to a point of each
//! named region (directly, or over the top at a cruise altitude), chosen by the specification
//! itself.
//!
//! The planner does not know which region is a goal and which an obstacle, so it asks the
//! specification: starting from every drone hovering, it sweeps the drones in order and gives
//! each one the candidate path that maximises the smooth robustness at the first (softest)
//! continuation stage, the others held fixed. Hover is always a candidate, so the guess is
//! never worse than hover at that k. Targets are spread on a small lattice inside the region
//! so that drones sharing a region do not share a point. Every path is a smooth-step
//! interpolation along a polyline, arriving at the earliest waypoint the per-axis speed bound
//! allows (plus one for the acceleration), then holding. Phase 1 makes the guess feasible.
//! Deterministic: no randomness, fixed sweep order, ties keep the earlier candidate.
//!
//! [`sequenced`] is the retry guess for missions that visit regions in turn: per drone a
//! schedule of legs (depart at waypoint j from the last target, fly to a region target,
//! hold), grown greedily at a soft k from the best few first legs.

use super::GuessOptions;
use super::sqp::Evaluator;
use crate::mission::{Aabb, MissionInfo, Shape};
use crate::spec::Specification;
use crate::trajectory::{InitialState, Layout};

/// A point of `shape` (its part inside `world`) for drone `d` of `drones`: for boxes the
/// centre plus a lattice offset of at most `spread` of the half-size per axis
/// (`GuessOptions::target_spread`); balls, cylinders and prisms: the centre (the vertex mean
/// of a prism's polygon); polytopes: none.
fn target(shape: &Shape, world: &Aabb, d: usize, drones: usize, spread: f64) -> Option<[f64; 3]> {
    match shape {
        Shape::Box(_) | Shape::PlanarBox { .. } => {
            let b = shape.bounds_within(world)?;
            let c: [f64; 3] = std::array::from_fn(|a| 0.5 * (b.lo[a] + b.hi[a]));
            if drones == 1 {
                return Some(c);
            }
            // 3×3×3 lattice, centre first, then faces, edges, corners; wraps after 27.
            const ORDER: [[i8; 3]; 27] = lattice();
            let o = ORDER[d % 27];
            Some(std::array::from_fn(|a| {
                c[a] + spread * 0.5 * (b.hi[a] - b.lo[a]) * f64::from(o[a])
            }))
        }
        Shape::Ball { .. } | Shape::Cylinder { .. } | Shape::Prism { .. } => shape.center_within(world),
        Shape::Polytope { .. } => None,
    }
}

const fn lattice() -> [[i8; 3]; 27] {
    let mut out = [[0i8; 3]; 27];
    let mut n = 0;
    let mut ones = 0;
    while ones <= 3 {
        let mut c = 0;
        while c < 27 {
            let p = [(c % 3) as i8 - 1, (c / 3 % 3) as i8 - 1, (c / 9) as i8 - 1];
            let nz = (p[0] != 0) as i32 + (p[1] != 0) as i32 + (p[2] != 0) as i32;
            if nz == ones {
                out[n] = p;
                n += 1;
            }
            c += 1;
        }
        ones += 1;
    }
    out
}

fn smoothstep(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

/// Writes drone `d`'s waypoints: along `via` (start first, target last), arriving at the
/// earliest feasible waypoint, then holding.
fn write_path(layout: &Layout, info: &MissionInfo, d: usize, via: &[[f64; 3]], x: &mut [f64]) {
    write_schedule(layout, info, d, &[(0, via.to_vec())], x);
}

/// One leg of a schedule: the departure waypoint and the polyline flown (from first).
type Leg = (usize, Vec<[f64; 3]>);

/// Writes drone `d`'s waypoints from a schedule of legs `(depart, via)`: leg `i` leaves
/// `via[0]` (the previous leg's target) at waypoint `depart`, arrives at the earliest feasible
/// waypoint after it, then holds until the next leg departs. Returns the last leg's arrival.
fn write_schedule(layout: &Layout, info: &MissionInfo, d: usize, legs: &[Leg], x: &mut [f64]) -> usize {
    let n = layout.segments();
    let mut last_arrival = 0;
    for (i, (depart, via)) in legs.iter().enumerate() {
        let end = legs.get(i + 1).map_or(n, |l| l.0.min(n));
        let arrive = leg_duration(info, d, via, layout);
        last_arrival = (depart + arrive).min(n);
        let total_legs: Vec<f64> = via
            .windows(2)
            .map(|w| (0..3).map(|a| (w[1][a] - w[0][a]).powi(2)).sum::<f64>().sqrt())
            .collect();
        let total: f64 = total_legs.iter().sum();
        for k in (depart + 1)..=end {
            let s = smoothstep((k - depart) as f64 / arrive as f64) * total;
            let mut p = *via.last().expect("a path has a target");
            let mut acc = 0.0;
            for (j, &len) in total_legs.iter().enumerate() {
                if s <= acc + len && len > 0.0 {
                    let u = (s - acc) / len;
                    p = std::array::from_fn(|a| via[j][a] + u * (via[j + 1][a] - via[j][a]));
                    break;
                }
                acc += len;
            }
            for (a, &v) in p.iter().enumerate() {
                x[layout.pos(d, k, a)] = v.clamp(info.world.lo[a], info.world.hi[a]);
            }
        }
    }
    last_arrival
}

/// Waypoints drone `d` needs to fly `via` (at least one): per-axis travel against the
/// per-axis speed, plus one speed-up time for the acceleration.
fn leg_duration(info: &MissionInfo, d: usize, via: &[[f64; 3]], layout: &Layout) -> usize {
    let n = layout.segments();
    let tf = info.grid.waypoint_period();
    let vmax = info.drones[d].vmax;
    let amax = info.drones[d].amax;
    let need = (0..3)
        .map(|a| {
            let dist: f64 = via.windows(2).map(|w| (w[1][a] - w[0][a]).abs()).sum();
            dist / vmax[a].max(1e-9) + vmax[a] / amax[a].max(1e-9)
        })
        .fold(0.0f64, f64::max);
    ((need / tf).ceil() as usize).clamp(1, n)
}

/// The candidate paths of drone `d`: its hover path first, then per region a direct path and,
/// when the cruise altitude is above both ends, a path over the top.
fn candidates(info: &MissionInfo, d: usize, start: [f64; 3], options: &GuessOptions) -> Vec<Vec<[f64; 3]>> {
    let drones = info.drones.len();
    let mut out = vec![vec![start]];
    // Cruise above every region's top if the world allows, else at `cruise_fraction` of the
    // world height.
    let (wlo, whi) = (info.world.lo[2], info.world.hi[2]);
    let top = info
        .regions
        .iter()
        .filter_map(|r| match &r.shape {
            // A region unbounded in z reaches the world's top: no cruise altitude clears it.
            Shape::PlanarBox { .. }
            | Shape::Cylinder { z: None, .. }
            | Shape::Prism { z: None, .. }
            | Shape::Polytope { .. } => None,
            shape => shape.bounds_within(&info.world).map(|b| b.hi[2]),
        })
        .fold(wlo, f64::max);
    let cruise = if top < whi {
        0.5 * (top + whi)
    } else {
        wlo + options.cruise_fraction * (whi - wlo)
    };
    for r in &info.regions {
        let Some(t) = target(&r.shape, &info.world, d, drones, options.target_spread) else {
            continue;
        };
        out.push(vec![start, t]);
        if cruise > start[2] && cruise > t[2] {
            out.push(vec![start, [start[0], start[1], cruise], [t[0], t[1], cruise], t]);
        }
    }
    out
}

/// The directed guess from `hover` (every drone hovering), chosen at sharpness `k`.
pub(crate) fn directed<S: Specification>(
    ev: &mut Evaluator<S>,
    layout: &Layout,
    starts: &[InitialState],
    hover: Vec<f64>,
    k: f64,
    options: &GuessOptions,
) -> Vec<f64> {
    let info = ev.spec.info().clone();
    if info.regions.is_empty() {
        return hover;
    }
    let mut x = hover;
    let Ok(mut best) = ev.smooth(&x, k) else { return x };
    let mut trial = x.clone();
    for (d, s) in starts.iter().enumerate() {
        let start = std::array::from_fn(|a| s.pos[a].clamp(info.world.lo[a], info.world.hi[a]));
        let mut chosen: Option<Vec<[f64; 3]>> = None;
        for via in candidates(&info, d, start, options).into_iter().skip(1) {
            write_path(layout, &info, d, &via, &mut trial);
            match ev.smooth(&trial, k) {
                Ok(v) if v > best => {
                    best = v;
                    chosen = Some(via);
                }
                _ => {}
            }
        }
        let via = chosen.unwrap_or_else(|| vec![start]);
        write_path(layout, &info, d, &via, &mut x);
        trial.copy_from_slice(&x);
    }
    x
}

/// Sequenced missions (visit A, then B, then A again in given windows): per drone, a schedule
/// of at most `options.sequence_legs` legs built greedily from hover (from the
/// `options.sequence_first_legs` best first legs), each round appending the leg to a region
/// target, departing at any waypoint after the last arrival, that most improves ρ̃ at
/// `options.sequence_k`. Replaces `x` only if the result scores better there.
pub(crate) fn sequenced<S: Specification>(
    ev: &mut Evaluator<S>,
    layout: &Layout,
    starts: &[InitialState],
    x: Vec<f64>,
    options: &GuessOptions,
) -> Vec<f64> {
    let info = &ev.spec.info().clone();
    if info.regions.is_empty() {
        return x;
    }
    let k = options.sequence_k;
    let Ok(base) = ev.smooth(&x, k) else { return x };
    let drones = info.drones.len();
    let mut y = x.clone();
    let mut trial = x.clone();
    for (d, s) in starts.iter().enumerate() {
        let start = std::array::from_fn(|a| s.pos[a].clamp(info.world.lo[a], info.world.hi[a]));
        let targets: Vec<[f64; 3]> = info
            .regions
            .iter()
            .filter_map(|r| target(&r.shape, &info.world, d, drones, options.target_spread))
            .collect();
        // First legs: every target, scored alone; the best few are extended greedily.
        let mut firsts: Vec<(f64, Vec<Leg>, usize)> = Vec::new();
        let hover = vec![(0, vec![start])];
        let arr = write_schedule(layout, info, d, &hover, &mut trial);
        let Ok(v) = ev.smooth(&trial, k) else { return x };
        firsts.push((v, hover, arr));
        for &t in &targets {
            let legs = vec![(0, vec![start, t])];
            let arr = write_schedule(layout, info, d, &legs, &mut trial);
            let Ok(v) = ev.smooth(&trial, k) else { return x };
            firsts.push((v, legs, arr));
        }
        // Stable sort, best first: ties keep the earlier candidate.
        firsts.sort_by(|a, b| b.0.total_cmp(&a.0));
        firsts.truncate(options.sequence_first_legs);
        let mut overall: Option<(f64, Vec<Leg>)> = None;
        for (mut best, mut legs, mut arrival) in firsts {
            for _ in 1..options.sequence_legs {
                let from = *legs.last().and_then(|l| l.1.last()).expect("a leg has a target");
                let mut pick: Option<(usize, [f64; 3], usize)> = None;
                for &t in &targets {
                    if (0..3).all(|a| (t[a] - from[a]).abs() < 1e-9) {
                        continue;
                    }
                    for depart in arrival..layout.segments() {
                        legs.push((depart, vec![from, t]));
                        let arr = write_schedule(layout, info, d, &legs, &mut trial);
                        legs.pop();
                        match ev.smooth(&trial, k) {
                            Ok(v) if v > best => {
                                best = v;
                                pick = Some((depart, t, arr));
                            }
                            _ => {}
                        }
                    }
                }
                match pick {
                    Some((depart, t, arr)) => {
                        legs.push((depart, vec![from, t]));
                        arrival = arr;
                    }
                    None => break,
                }
            }
            if overall.as_ref().is_none_or(|o| best > o.0) {
                overall = Some((best, legs));
            }
        }
        let (_, legs) = overall.expect("hover is a candidate");
        write_schedule(layout, info, d, &legs, &mut y);
        trial.copy_from_slice(&y);
    }
    match ev.smooth(&y, k) {
        Ok(v) if v > base => y,
        _ => x,
    }
}
