//! A cheap proof that a mission cannot be satisfied from given starts: a region the formula
//! requires a drone to be in by time t lies farther from its start, along some axis, than the
//! drone's speed bound lets it fly in t (|p_a(t) − p_a(0)| ≤ v̄_a·t holds in continuous time
//! for every feasible plan; with stop-and-go motion the step rows bound it by about
//! v̄_a·t/1.875, see [`reach`]).
//!
//! The bound reads the formula's structure ([`crate::structure`]): a requirement under an
//! `all` proves infeasibility alone, one under an `any` only if every alternative is proved
//! infeasible; `eventually[a, b]` and `until[a, b]` add b to the latest evaluation time,
//! `always[a, b]` adds a (its first instant must hold). Shapes are bounded by their bounding
//! boxes within the world, so a proof is always sound; a mission the bound cannot refute may still be infeasible.

use crate::mission::{MissionInfo, Motion};
use crate::plan::Unreachable;
use crate::structure::Task;
use crate::trajectory::{FeasibilityConstants, InitialState};

/// A proof that the mission is infeasible from `starts`, if the bound finds one.
pub(crate) fn unreachable(info: &MissionInfo, starts: &[InitialState]) -> Option<Unreachable> {
    let task = info.structure.task.as_ref()?;
    proof(info, starts, task, 0.0)
}

fn proof(info: &MissionInfo, starts: &[InitialState], task: &Task, by: f64) -> Option<Unreachable> {
    match task {
        Task::In { drone, region } => {
            let start = starts.get(*drone)?.pos;
            let shape = info.structure.regions.get(*region)?;
            // Every point of the shape is in its bounding box (within the world, where every
            // feasible trajectory stays), so the box's distance bounds the shape's.
            let b = shape.bounds_within(&info.world)?;
            let (lo, hi) = (b.lo, b.hi);
            let d = info.drones.get(*drone)?;
            (0..3).find_map(|a| {
                let distance = (lo[a] - start[a]).max(start[a] - hi[a]).max(0.0);
                let (reach, slack) = reach(info, d.vmax[a], d.amax[a], by);
                (distance > reach + slack).then(|| Unreachable {
                    drone: d.name.clone(),
                    region: info.regions.iter().find(|r| r.shape == *shape).map(|r| r.name.clone()),
                    by,
                    axis: a,
                    distance,
                    reach,
                    stop_and_go: info.motion == Motion::StopAndGo,
                })
            })
        }
        Task::Out { .. } | Task::Other => None,
        Task::All(ts) => ts.iter().find_map(|t| proof(info, starts, t, by)),
        Task::Any(ts) => {
            let proofs: Vec<Unreachable> = ts.iter().map_while(|t| proof(info, starts, t, by)).collect();
            (proofs.len() == ts.len()).then(|| proofs.into_iter().next()).flatten()
        }
        Task::Eventually { hi, task, .. } => proof(info, starts, task, by + hi),
        Task::Always { lo, task, .. } => proof(info, starts, task, by + lo),
        Task::Until { hi, reach, .. } => proof(info, starts, reach, by + hi),
    }
}

/// How far a drone can fly along one axis in `t` seconds, and the slack a proof must exceed
/// it by (the feasibility rows hold to a tolerance, so a plan may overshoot by as much).
///
/// Free velocity: v̄·t. Stop-and-go: every segment is the rest-to-rest quintic
/// p₀ + d·(10s³ − 15s⁴ + 6s⁵) with |d| ≤ σ = min(v̄/K₁*, ā/K₂*) (the step rows), so m whole
/// segments and a fraction s of the next cover at most σ·(m + 10s³ − 15s⁴ + 6s⁵): about
/// v̄·t/1.875, because a drone that stops at every waypoint averages at most 1/1.875 of its
/// top speed.
fn reach(info: &MissionInfo, vmax: f64, amax: f64, t: f64) -> (f64, f64) {
    match info.motion {
        Motion::FreeVelocity => (vmax * t, 1e-9),
        Motion::StopAndGo => {
            let tf = info.grid.waypoint_period();
            let sigma = FeasibilityConstants::new(tf).stop_and_go_step(vmax, amax);
            let whole = (t / tf).floor();
            let s = (t / tf - whole).clamp(0.0, 1.0);
            let partial = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
            (sigma * (whole + partial), 1e-6 * (whole + 1.0))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::{Aabb, DroneInfo, Motion, RegionInfo, SampleGrid, Shape, SmoothingInfo, SmoothingKind};
    use crate::structure::MissionStructure;

    fn info(task: Task) -> MissionInfo {
        info_with(task, Motion::FreeVelocity)
    }

    fn info_with(task: Task, motion: Motion) -> MissionInfo {
        let goal = Shape::Box(Aabb {
            lo: [13.0, 1.5, 0.5],
            hi: [14.0, 2.5, 1.5],
        });
        let drones = vec![DroneInfo::new("drone", [1.0; 3], [2.0; 3])];
        let world = Aabb {
            lo: [0.0; 3],
            hi: [14.0, 4.0, 2.0],
        };
        let smoothing = SmoothingInfo {
            kind: SmoothingKind::Sound,
            k: 100.0,
            lower_path: 1.0,
            upper_path: 0.0,
        };
        let grid = SampleGrid::new(1.0, 0.05, 6.0).unwrap();
        MissionInfo::new("t", drones, world, grid, motion, smoothing)
            .with_regions(vec![RegionInfo {
                name: "goal".into(),
                shape: goal.clone(),
            }])
            .with_structure(MissionStructure {
                regions: vec![goal],
                task: Some(task),
                hints: None,
            })
    }

    fn reach(hi: f64) -> Task {
        Task::Eventually {
            lo: 0.0,
            hi,
            task: Box::new(Task::In { drone: 0, region: 0 }),
        }
    }

    #[test]
    fn a_goal_beyond_vmax_times_t_is_proved_unreachable() {
        let start = [InitialState::at_rest([1.0, 2.0, 1.0])];
        let p = unreachable(&info(reach(6.0)), &start).unwrap();
        assert_eq!((p.axis, p.distance, p.reach, p.by), (0, 12.0, 6.0, 6.0));
        assert_eq!(p.region.as_deref(), Some("goal"));
        assert!(p.to_string().contains("must be in `goal` by t = 6 s"), "{p}");
        assert_eq!(unreachable(&info(reach(13.0)), &start), None);
        // One reachable alternative is enough to refute the proof; none under `all` is not.
        let any = Task::Any(vec![reach(6.0), reach(20.0)]);
        assert_eq!(unreachable(&info(any), &start), None);
        let all = Task::All(vec![reach(20.0), Task::Other, reach(6.0)]);
        assert!(unreachable(&info(all), &start).is_some());
    }

    #[test]
    fn stop_and_go_reach_is_the_sum_of_the_step_bounds() {
        // vmax 1 m/s, amax 2 m/s², Tf = 1 s: σ = min(1/1.875, 2/5.7735) = 0.3464 m per segment,
        // so 12 m of x is out of reach in 13 s (4.5 m) although v̄·t = 13 m covers it.
        let start = [InitialState::at_rest([1.0, 2.0, 1.0])];
        let p = unreachable(&info_with(reach(13.0), Motion::StopAndGo), &start).unwrap();
        let sigma = 2.0 / (10.0 / 3f64.sqrt());
        assert!((p.reach - 13.0 * sigma).abs() < 1e-9, "{p:?}");
        assert!(
            p.stop_and_go && p.to_string().contains("stopping at every waypoint"),
            "{p}"
        );
        assert_eq!(unreachable(&info(reach(13.0)), &start), None);
        // 2.5 segments: two whole steps and the quintic's half-way point (exactly half a step).
        let (r, _) = super::reach(&info_with(Task::Other, Motion::StopAndGo), 1.0, 2.0, 2.5);
        assert!((r - 2.5 * sigma).abs() < 1e-12, "{r}");
        // 35 segments reach 12.12 m: no proof.
        assert_eq!(unreachable(&info_with(reach(35.0), Motion::StopAndGo), &start), None);
    }
}
