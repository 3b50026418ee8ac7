//! Differential tests: the code `stlc::build` generated (compiled into this test) against the
//! reference evaluator `stlc::eval::Evaluator`, on random trajectories, for the repository's
//! example missions (small fleets), this crate's four missions (one importing local modules,
//! one with a planar fleet under Euclidean bounds, `minimize` and `via`) and 24 random
//! missions, which draw planar boxes, cylinders, prisms, region arrays and sets with `any()`
//! and quantifiers over regions.
//!
//! Agreement: exact robustness of φ and φ_s, smooth robustness of φ_s and every gradient entry
//! to a relative 1e-9. The absolute floor is 1e-12 m for values and 1e-12 × the largest
//! gradient entry for gradients. Both sides call the same kernels (`stlc_runtime::kernels`), so
//! what this checks is the code generator: schedule, buffer offsets, windows, folded constants.

use std::path::Path;
use stlc::check::Override;
use stlc::eval::Evaluator;
use stlc_runtime::spec::{SampleGradient, Samples, Specification};

mod generated {
    stlc_runtime::include_mission!("reach_avoid");
    stlc_runtime::include_mission!("multi_mission");
    stlc_runtime::include_mission!("corridor");
    stlc_runtime::include_mission!("package_delivery");
    stlc_runtime::include_mission!("surveillance_loop");
    stlc_runtime::include_mission!("keys_doors_2d");
    stlc_runtime::include_mission!("stepping_stones");
    stlc_runtime::include_mission!("planar_fleet");
    include!(concat!(env!("OUT_DIR"), "/random.rs"));
    // The benchmark sizes: runs of separation pairs (table loops) only appear with D >= 3.
    stlc_runtime::include_mission!("ra_d4");
    stlc_runtime::include_mission!("ra_d16");
    stlc_runtime::include_mission!("mm_d8");
}

fn overrides(list: &[(&str, &str)]) -> Vec<Override> {
    list.iter()
        .map(|(n, v)| Override {
            name: n.to_string(),
            value: v.to_string(),
        })
        .collect()
}

fn reference_from(name: &str, bytes: &[u8], params: &[(&str, &str)]) -> Evaluator {
    let mut front = stlc::driver::check_bytes(name, bytes, &overrides(params));
    let compiled = front.compile();
    let Some(c) = compiled else {
        panic!(
            "{name} does not compile:\n{}",
            front.diagnostics.render(&front.sources, false)
        );
    };
    Evaluator::new(&c)
}

fn reference(path: &str, params: &[(&str, &str)]) -> Evaluator {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    reference_from(path, &std::fs::read(&p).unwrap(), params)
}

/// The reference for a mission importing local modules from `include` (relative to the crate).
fn reference_with_modules(path: &str, include: &str) -> Evaluator {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut front = stlc::driver::check_path_with(&dir.join(path), &[], &[dir.join(include)]).unwrap();
    let compiled = front.compile();
    assert!(
        !front.diagnostics.has_errors(),
        "{path}: {}",
        front.diagnostics.render(&front.sources, false)
    );
    Evaluator::new(&compiled.unwrap())
}

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A random trajectory: a random walk inside the world box (smooth enough that windows see
/// both near-ties and large gaps), or independent uniform samples.
fn trajectory(spec: &dyn Specification, rng: &mut Rng, walk: bool) -> (Vec<f64>, Vec<f64>) {
    let info = spec.info();
    let layout = spec.layout();
    let (lo, hi) = (info.world.lo, info.world.hi);
    let mut pos = vec![0.0; layout.len()];
    for d in 0..layout.drones {
        let mut p: [f64; 3] = std::array::from_fn(|a| lo[a] + rng.next() * (hi[a] - lo[a]));
        for i in 0..layout.samples {
            for a in 0..3 {
                if walk {
                    p[a] = (p[a] + (rng.next() - 0.5) * 0.3).clamp(lo[a], hi[a]);
                } else {
                    p[a] = lo[a] + rng.next() * (hi[a] - lo[a]);
                }
                pos[layout.index(d, i, a)] = p[a];
            }
        }
    }
    let vel = if info.uses_velocity {
        (0..layout.len()).map(|_| (rng.next() - 0.5) * 2.0).collect()
    } else {
        vec![]
    };
    (pos, vel)
}

fn close(a: f64, b: f64, floor: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()) + floor
}

fn compare(name: &str, generated: &mut dyn Specification, reference: &mut Evaluator, seed: u64) {
    assert_eq!(generated.info(), reference.info(), "{name}: MissionInfo differs");
    let mut rng = Rng(seed);
    let info = generated.info().clone();
    for trial in 0..6 {
        let (pos, vel) = trajectory(generated, &mut rng, trial % 3 != 2);
        let s = Samples { pos: &pos, vel: &vel };
        let (g, r) = (generated.robustness(s), reference.robustness(s));
        assert!(
            close(g, r, 1e-12),
            "{name} trial {trial}: ρ(φ) generated {g} vs reference {r}"
        );
        let (g, r) = (generated.strict_robustness(s), reference.strict_robustness(s));
        assert!(
            close(g, r, 1e-12),
            "{name} trial {trial}: ρ(φ_s) generated {g} vs reference {r}"
        );
        for k in [info.smoothing.k, info.smoothing.k / 25.0, 3.0] {
            let (g, r) = (generated.smooth_robustness(s, k), reference.smooth_robustness(s, k));
            assert!(
                close(g, r, 1e-12),
                "{name} trial {trial} k {k}: ρ̃ generated {g} vs reference {r}"
            );
            let n = pos.len();
            let nv = vel.len();
            let (mut gp, mut gv, mut rp, mut rv) = (vec![f64::NAN; n], vec![f64::NAN; nv], vec![0.0; n], vec![0.0; nv]);
            let g = generated.smooth_gradient(
                s,
                k,
                SampleGradient {
                    pos: &mut gp,
                    vel: &mut gv,
                },
            );
            let r = reference.smooth_gradient(
                s,
                k,
                SampleGradient {
                    pos: &mut rp,
                    vel: &mut rv,
                },
            );
            assert!(
                close(g, r, 1e-12),
                "{name} trial {trial} k {k}: ρ̃ (gradient call) {g} vs {r}"
            );
            let scale = rp.iter().chain(&rv).fold(0.0f64, |m, x| m.max(x.abs()));
            assert!(scale > 0.0, "{name}: the reference gradient is zero");
            for (i, (a, b)) in gp.iter().zip(&rp).chain(gv.iter().zip(&rv)).enumerate() {
                assert!(
                    close(*a, *b, 1e-12 * scale),
                    "{name} trial {trial} k {k}: gradient entry {i}: generated {a} vs reference {b}"
                );
            }
        }
    }
}

#[test]
fn examples_agree_with_the_reference_evaluator() {
    let cases: Vec<(&str, Box<dyn Specification>, Evaluator)> = vec![
        (
            "reach_avoid",
            Box::new(generated::reach_avoid::Mission::new()),
            reference("../reach_avoid.fbl", &[("D", "2")]),
        ),
        (
            "multi_mission",
            Box::new(generated::multi_mission::Mission::new()),
            reference("../multi_mission.fbl", &[("D", "2")]),
        ),
        (
            "corridor",
            Box::new(generated::corridor::Mission::new()),
            reference("../corridor.fbl", &[("n", "1")]),
        ),
        (
            "package_delivery",
            Box::new(generated::package_delivery::Mission::new()),
            reference("../package_delivery.fbl", &[("couriers_n", "1")]),
        ),
        (
            "surveillance_loop",
            Box::new(generated::surveillance_loop::Mission::new()),
            reference("../surveillance_loop.fbl", &[]),
        ),
        (
            "keys_doors_2d",
            Box::new(generated::keys_doors_2d::Mission::new()),
            reference("../keys_doors_2d.fbl", &[]),
        ),
        (
            "stepping_stones",
            Box::new(generated::stepping_stones::Mission::new()),
            reference("../stepping_stones.fbl", &[]),
        ),
        (
            "planar_fleet",
            Box::new(generated::planar_fleet::Mission::new()),
            reference("../planar_fleet.fbl", &[]),
        ),
        (
            "planar_pair",
            Box::new(stlc_downstream::PlanarPair::new()),
            reference("missions/planar_pair.fbl", &[]),
        ),
        (
            "arena_visit",
            Box::new(stlc_downstream::ArenaVisit::new()),
            reference_with_modules("missions/arena_visit.fbl", "modules"),
        ),
        (
            "reach_avoid_small",
            Box::new(stlc_downstream::ReachAvoid::new()),
            reference("missions/reach_avoid_small.fbl", &[]),
        ),
        (
            "patrol_pair",
            Box::new(stlc_downstream::PatrolPair::new()),
            reference("missions/patrol_pair.fbl", &[]),
        ),
    ];
    for (i, (name, mut g, mut r)) in cases.into_iter().enumerate() {
        compare(name, g.as_mut(), &mut r, 17 + i as u64);
    }
}

#[test]
fn benchmark_sizes_agree_with_the_reference_evaluator() {
    let cases: Vec<(&str, Box<dyn Specification>, Evaluator)> = vec![
        (
            "ra_d4",
            Box::new(generated::ra_d4::Mission::new()),
            reference("../reach_avoid.fbl", &[("D", "4")]),
        ),
        (
            "ra_d16",
            Box::new(generated::ra_d16::Mission::new()),
            reference("../reach_avoid.fbl", &[("D", "16")]),
        ),
        (
            "mm_d8",
            Box::new(generated::mm_d8::Mission::new()),
            reference("../multi_mission.fbl", &[("D", "8")]),
        ),
    ];
    for (i, (name, mut g, mut r)) in cases.into_iter().enumerate() {
        compare(name, g.as_mut(), &mut r, 41 + i as u64);
    }
}

#[test]
fn random_missions_agree_with_the_reference_evaluator() {
    let missions = generated::random_missions();
    assert_eq!(missions.len(), 24);
    let mut kinds = std::collections::BTreeSet::new();
    // The seed list draws every region construct at least once (see `build.rs`).
    let texts: Vec<&str> = missions.iter().map(|(t, _)| *t).collect();
    for construct in [
        "in r3)",
        "in r4)",
        "in r5)",
        "in r6)",
        "in any(pads)",
        "exists r in pads:",
        "forall r in others:",
        "exists r in others, r != r1:",
    ] {
        assert!(
            texts
                .iter()
                .any(|t| t.split("spec = ").nth(1).is_some_and(|f| f.contains(construct))),
            "no random mission uses `{construct}`"
        );
    }
    for (i, (text, mut g)) in missions.into_iter().enumerate() {
        let name = format!("rand_{i}");
        let mut r = reference_from(&name, text.as_bytes(), &[]);
        kinds.insert(format!("{:?}", g.info().smoothing.kind));
        compare(&format!("{name}:\n{text}"), g.as_mut(), &mut r, 1000 + i as u64);
    }
    // The seed list exercises both smoothing modes.
    assert_eq!(kinds.len(), 2, "{kinds:?}");
}

/// Bit for bit: generated code and the evaluator run the same kernels on the same schedule,
/// with the same operations in the same order (predicate constants folded the same way), so
/// they agree exactly, not just to 1e-9. This is what makes planning with the reference
/// evaluator a faithful stand-in for planning with generated code.
fn same_bits(name: &str, generated: &mut dyn Specification, reference: &mut Evaluator, seed: u64) {
    let mut rng = Rng(seed);
    let k = generated.info().smoothing.k;
    for trial in 0..3 {
        let (pos, vel) = trajectory(generated, &mut rng, trial != 2);
        let s = Samples { pos: &pos, vel: &vel };
        let pairs = [
            (generated.robustness(s), reference.robustness(s)),
            (generated.strict_robustness(s), reference.strict_robustness(s)),
            (generated.smooth_robustness(s, k), reference.smooth_robustness(s, k)),
        ];
        for (what, (g, r)) in ["ρ(φ)", "ρ(φ_s)", "ρ̃"].iter().zip(pairs) {
            assert_eq!(
                g.to_bits(),
                r.to_bits(),
                "{name} trial {trial}: {what} generated {g} vs reference {r}"
            );
        }
        let (mut gp, mut gv) = (vec![0.0; pos.len()], vec![0.0; vel.len()]);
        let (mut rp, mut rv) = (gp.clone(), gv.clone());
        let g = generated.smooth_gradient(
            s,
            k,
            SampleGradient {
                pos: &mut gp,
                vel: &mut gv,
            },
        );
        let r = reference.smooth_gradient(
            s,
            k,
            SampleGradient {
                pos: &mut rp,
                vel: &mut rv,
            },
        );
        assert_eq!(g.to_bits(), r.to_bits(), "{name} trial {trial}: ρ̃ (gradient call)");
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert!(
            bits(&gp) == bits(&rp) && bits(&gv) == bits(&rv),
            "{name} trial {trial}: gradients differ"
        );
    }
}

#[test]
fn generated_code_and_the_evaluator_compute_the_same_bits() {
    let cases: Vec<(&str, Box<dyn Specification>, Evaluator)> = vec![
        (
            "corridor",
            Box::new(generated::corridor::Mission::new()),
            reference("../corridor.fbl", &[("n", "1")]),
        ),
        (
            "package_delivery",
            Box::new(generated::package_delivery::Mission::new()),
            reference("../package_delivery.fbl", &[("couriers_n", "1")]),
        ),
        (
            "ra_d16",
            Box::new(generated::ra_d16::Mission::new()),
            reference("../reach_avoid.fbl", &[("D", "16")]),
        ),
        (
            "mm_d8",
            Box::new(generated::mm_d8::Mission::new()),
            reference("../multi_mission.fbl", &[("D", "8")]),
        ),
    ];
    for (i, (name, mut g, mut r)) in cases.into_iter().enumerate() {
        same_bits(name, g.as_mut(), &mut r, 77 + i as u64);
    }
    for (i, (text, mut g)) in generated::random_missions().into_iter().enumerate() {
        let name = format!("rand_{i}");
        let mut r = reference_from(&name, text.as_bytes(), &[]);
        same_bits(&format!("{name}:\n{text}"), g.as_mut(), &mut r, 2000 + i as u64);
    }
}
