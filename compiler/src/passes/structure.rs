//! Extracts the formula's task structure for the planner's initialiser
//! ([`stlc_runtime::structure`]): the elaborated formula in negation normal form with region
//! membership as its only atoms.
//!
//! - `d in R` and `!(d in R)` become [`Task::In`] / [`Task::Out`] on a deduplicated region list;
//! - a bound on one position axis of one drone (`d.z >= 0.9`) becomes a box region (the world
//!   box cut at the bound), `dist(d, p) <= r` a ball, `dist(d, p) >= r` the outside of one;
//! - negations are pushed inward (¬◇ = □¬, ¬(a ∧ b) = ¬a ∨ ¬b, a → b = ¬a ∨ b);
//! - a negated `until` (a release) becomes the choice between the until that orders its sides
//!   and the plain always;
//! - everything else (separation between drones, velocities, affine terms over several signals)
//!   is [`Task::Other`].
//!
//! `via` hints are extracted the same way into [`MissionStructure::hints`].
//!
//! The result is plain data in [`MissionInfo`](stlc_runtime::mission::MissionInfo); the
//! initialiser reads it as a *guide*: the certificate is still the exact robustness of φ_s.

use crate::check::formula::{Affine, DistOp, DistTarget, Formula, FormulaKind, Mission, Predicate, SignalKind};
use stlc_runtime::mission::{Aabb, Shape};
use stlc_runtime::structure::{MissionStructure, Task};

/// The structure of `mission`'s formula.
pub(crate) fn extract(mission: &Mission) -> MissionStructure {
    let mut x = Extractor {
        world: mission.world,
        regions: Vec::new(),
    };
    let task = x.task(&mission.spec, false);
    let hints: Vec<Task> = mission.hints.iter().map(|h| x.task(h, false)).collect();
    MissionStructure {
        regions: x.regions,
        task: Some(task),
        hints: (!hints.is_empty()).then_some(Task::All(hints)),
    }
}

struct Extractor {
    world: Aabb,
    regions: Vec<Shape>,
}

impl Extractor {
    fn region(&mut self, shape: Shape) -> usize {
        if let Some(i) = self.regions.iter().position(|s| *s == shape) {
            return i;
        }
        self.regions.push(shape);
        self.regions.len() - 1
    }

    fn member(&mut self, drone: usize, shape: Shape, inside: bool) -> Task {
        let region = self.region(shape);
        if inside {
            Task::In { drone, region }
        } else {
            Task::Out { drone, region }
        }
    }

    /// The task of `f`, negated when `neg`.
    fn task(&mut self, f: &Formula, neg: bool) -> Task {
        match &f.kind {
            FormulaKind::True if neg => Task::Any(Vec::new()),
            FormulaKind::True => Task::All(Vec::new()),
            FormulaKind::False if neg => Task::All(Vec::new()),
            FormulaKind::False => Task::Any(Vec::new()),
            FormulaKind::Pred(p) => self.predicate(p, neg),
            FormulaKind::Not(a) => self.task(a, !neg),
            FormulaKind::And(fs) | FormulaKind::Or(fs) => {
                let all = matches!(f.kind, FormulaKind::And(_)) != neg;
                let ts = fs.iter().map(|a| self.task(a, neg)).collect();
                if all { Task::All(ts) } else { Task::Any(ts) }
            }
            FormulaKind::Implies(a, b) => {
                let (a, b) = (self.task(a, !neg), self.task(b, neg));
                if neg {
                    Task::All(vec![a, b])
                } else {
                    Task::Any(vec![a, b])
                }
            }
            FormulaKind::Always(iv, a) | FormulaKind::Eventually(iv, a) => {
                let always = matches!(f.kind, FormulaKind::Always(..)) != neg;
                let task = Box::new(self.task(a, neg));
                let (lo, hi) = (iv.lo, iv.hi);
                if always {
                    Task::Always { lo, hi, task }
                } else {
                    Task::Eventually { lo, hi, task }
                }
            }
            // ¬(a U_I b) = ¬a R_I ¬b: ¬b on I up to the first ¬a, or on all of I. As a guide,
            // the first alternative is the until that orders them (¬b kept until ¬a is
            // reached, as a door is avoided until its key), the second the plain always;
            // `!(!key until door)` then routes through the key like `!door until key` does.
            FormulaKind::Until(iv, a, b) if neg => {
                let (not_a, not_b) = (self.task(a, true), self.task(b, true));
                Task::Any(vec![
                    Task::Until {
                        lo: 0.0,
                        hi: iv.hi,
                        hold: Box::new(not_b.clone()),
                        reach: Box::new(not_a),
                    },
                    Task::Always {
                        lo: iv.lo,
                        hi: iv.hi,
                        task: Box::new(not_b),
                    },
                ])
            }
            FormulaKind::Until(iv, a, b) => Task::Until {
                lo: iv.lo,
                hi: iv.hi,
                hold: Box::new(self.task(a, false)),
                reach: Box::new(self.task(b, false)),
            },
        }
    }

    fn predicate(&mut self, p: &Predicate, neg: bool) -> Task {
        match p {
            Predicate::In { drone, region } => self.member(*drone, region.shape.clone(), !neg),
            Predicate::Dist {
                drone,
                target: DistTarget::Point(center),
                op,
                bound,
            } if *bound > 0.0 => {
                let ball = Shape::Ball {
                    center: *center,
                    radius: *bound,
                };
                self.member(*drone, ball, (*op == DistOp::AtMost) != neg)
            }
            Predicate::Affine(a) => match self.half_space(a, neg) {
                Some((drone, shape)) => self.member(drone, shape, true),
                None => Task::Other,
            },
            Predicate::Dist { .. } => Task::Other,
        }
    }

    /// `c·p_axis + k ≥ 0` (or its negation) on one position signal, as the world box cut at
    /// the bound; `None` for anything else.
    fn half_space(&self, a: &Affine, neg: bool) -> Option<(usize, Shape)> {
        let [(sig, c)] = a.terms.as_slice() else { return None };
        let SignalKind::Pos(axis) = sig.kind else { return None };
        if *c == 0.0 || !c.is_finite() || !a.constant.is_finite() {
            return None;
        }
        let axis = axis as usize;
        let bound = -a.constant / c;
        // c > 0: p ≥ bound; c < 0: p ≤ bound; a negation flips the side.
        let above = (*c > 0.0) != neg;
        let mut b = self.world;
        if above {
            b.lo[axis] = bound.max(self.world.lo[axis]);
        } else {
            b.hi[axis] = bound.min(self.world.hi[axis]);
        }
        if b.lo[axis] > b.hi[axis] {
            // Outside the world: an empty region, never plannable; leave it to the optimiser.
            return None;
        }
        Some((sig.drone, Shape::Box(b)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::driver::check_bytes;

    fn structure(src: &str) -> MissionStructure {
        let front = check_bytes("t.fbl", src.as_bytes(), &[]);
        assert!(!front.diagnostics.has_errors(), "{:?}", front.diagnostics);
        extract(front.mission.as_ref().unwrap())
    }

    const HEAD: &str = "mission t\nworld box(x: [0, 10], y: [0, 10], z: [0, 3])\n\
        region goal = box(x: [7, 8], y: [8, 9], z: [1, 2])\n\
        region wall = box(x: [3, 5], y: [4, 6], z: [0, 3])\n\
        region door = box(x: [5, 6], y: [0, 1], z: [0, 3])\n\
        fleet drones[2] { vmax = 1 m/s  amax = 2 m/s^2 }\n\
        plan { horizon = 15 s  waypoint_period = 1 s  sample_period = 50 ms }\n";

    #[test]
    fn reach_avoid_until_and_bands_become_tasks() {
        let s = structure(&format!(
            "{HEAD}spec = eventually[0, 15] (drones[0] in goal) && always[0, 15] !(drones[0] in wall) \
             && (!(drones[1] in door) until[0, 10] (drones[1] in goal)) \
             && always[0, 15] (drones[0].z >= 0.9) && dist(drones[0], drones[1]) >= 0.2"
        ));
        let Some(Task::All(ts)) = &s.task else { panic!("{s:?}") };
        assert_eq!(
            ts[0],
            Task::Eventually {
                lo: 0.0,
                hi: 15.0,
                task: Box::new(Task::In { drone: 0, region: 0 })
            }
        );
        let Task::Always { task, .. } = &ts[1] else { panic!() };
        assert_eq!(**task, Task::Out { drone: 0, region: 1 });
        let Task::Until { hold, reach, hi, .. } = &ts[2] else {
            panic!()
        };
        assert_eq!((**hold).clone(), Task::Out { drone: 1, region: 2 });
        assert_eq!((**reach).clone(), Task::In { drone: 1, region: 0 });
        assert_eq!(*hi, 10.0);
        let Task::Always { task, .. } = &ts[3] else { panic!() };
        let Task::In { region, .. } = **task else { panic!() };
        assert_eq!(
            s.regions[region],
            Shape::Box(Aabb {
                lo: [0.0, 0.0, 0.9],
                hi: [10.0, 10.0, 3.0]
            })
        );
        assert_eq!(ts[4], Task::Other);
        // The same region used twice is one entry.
        assert_eq!(s.regions.len(), 4);
    }

    #[test]
    fn negations_are_pushed_inward() {
        let s = structure(&format!(
            "{HEAD}spec = !(eventually[0, 5] (drones[0] in wall || drones[1] in wall)) \
             && (drones[0] in goal -> eventually[0, 2] (drones[0] in door))"
        ));
        let Some(Task::All(ts)) = &s.task else { panic!("{s:?}") };
        let Task::Always { task, .. } = &ts[0] else {
            panic!("{:?}", ts[0])
        };
        assert_eq!(
            **task,
            Task::All(vec![
                Task::Out { drone: 0, region: 0 },
                Task::Out { drone: 1, region: 0 }
            ])
        );
        let Task::Any(alts) = &ts[1] else { panic!("{:?}", ts[1]) };
        assert_eq!(alts[0], Task::Out { drone: 0, region: 1 });
    }

    #[test]
    fn a_release_orders_its_sides_like_an_until() {
        // `!(!(d in goal) until[0, 12] (d in door))`: the door is avoided until the goal is
        // visited (or for the whole window).
        let s = structure(&format!(
            "{HEAD}spec = !((!(drones[0] in goal)) until[2, 12] (drones[0] in door))"
        ));
        let Some(Task::Any(alts)) = &s.task else {
            panic!("{s:?}")
        };
        let out = Task::Out { drone: 0, region: 1 };
        assert_eq!(
            alts[0],
            Task::Until {
                lo: 0.0,
                hi: 12.0,
                hold: Box::new(out.clone()),
                reach: Box::new(Task::In { drone: 0, region: 0 }),
            }
        );
        assert_eq!(
            alts[1],
            Task::Always {
                lo: 2.0,
                hi: 12.0,
                task: Box::new(out)
            }
        );
    }
}
