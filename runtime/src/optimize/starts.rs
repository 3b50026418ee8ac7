//! Seeded randomness: random start positions for benchmarks, and multi-start perturbations.
//!
//! # Random start rule
//!
//! [`random_starts`] draws each drone's position uniformly in the world box shrunk by
//! `margin` on every side (a planar drone's z is its altitude), and rejects a draw when
//! - any region of the mission contains one of the 27 points p + margin·{−1, 0, 1}³ (a grid
//!   test of "within `margin` of the region", exact for boxes whose sides are longer than
//!   `margin`), or
//! - it lies closer than `max_separation + strict + separation_margin` (Euclidean) to a drone
//!   placed before it, where `strict` = max over drones of ‖v̄‖₂ · dt' bounds the margin the
//!   strictified separation adds (R·dt'/2 with R = ‖v̄_d + v̄_e‖₂): starts are pinned at t = 0, so
//!   two drones placed closer than that could never certify, whatever the plan (0 when the
//!   mission has no separation).
//!
//! A mission that constrains the starts (what its specification requires at t = 0, such as an
//! altitude band) gives each drone a box to draw in ([`StartOptions::within`]) and, to
//! [`random_starts_where`], a test every placed drone must pass; a region containing a drone's
//! whole box is one it must start in, and is not avoided.
//!
//! Drones are placed in order. A drone that cannot be placed within `tries_per_drone` draws
//! restarts the whole placement; after `restarts` restarts the call fails with
//! [`PlanError::NoPlacement`]. The generator is SplitMix64 (no dependency), so a seed gives
//! the same starts on every platform.

use super::PlanError;
use crate::mission::{Aabb, MissionInfo};

/// SplitMix64 (Steele, Lea and Flood 2014): tiny, fast, and good enough for sampling starts.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// The generator seeded with `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    /// A generator for stream `index` of `seed`: streams of nearby indices are unrelated.
    pub fn stream(seed: u64, index: u64) -> Self {
        let mut g = Self(seed ^ index.wrapping_mul(0xD1B5_4A32_D192_ED03));
        g.next_u64();
        g
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

/// Parameters of [`random_starts`].
#[derive(Clone, Debug, PartialEq)]
pub struct StartOptions {
    /// Clearance from every region and from the world box's faces (m).
    pub margin: f64,
    /// Added to the mission's `max_separation` for the pairwise distance (m).
    pub separation_margin: f64,
    /// Draws per drone before the whole placement restarts.
    pub tries_per_drone: usize,
    /// Restarts of the whole placement before [`PlanError::NoPlacement`].
    pub restarts: usize,
    /// Per drone (by index), a box its start must lie in besides the world; missing or `None`
    /// entries leave the drone anywhere in the world.
    pub within: Vec<Option<Aabb>>,
}

impl Default for StartOptions {
    fn default() -> Self {
        Self {
            margin: 0.05,
            separation_margin: 0.05,
            tries_per_drone: 2000,
            restarts: 50,
            within: Vec::new(),
        }
    }
}

/// Random start positions for every drone of `info`, by the rule in the module docs.
pub fn random_starts(info: &MissionInfo, seed: u64, options: &StartOptions) -> Result<Vec<[f64; 3]>, PlanError> {
    random_starts_where(info, seed, options, |_, _| true)
}

/// [`random_starts`] where drone `placed.len()` may start at `p` only if
/// `admits(placed, p)`, given the starts `placed` of the drones before it.
pub fn random_starts_where(
    info: &MissionInfo,
    seed: u64,
    options: &StartOptions,
    admits: impl Fn(&[[f64; 3]], [f64; 3]) -> bool,
) -> Result<Vec<[f64; 3]>, PlanError> {
    let m = options.margin;
    let strict = if info.max_separation > 0.0 {
        let fastest = info
            .drones
            .iter()
            .map(|d| d.vmax.iter().map(|v| v * v).sum::<f64>().sqrt())
            .fold(0.0, f64::max);
        fastest * info.grid.sample_period()
    } else {
        0.0
    };
    let sep = info.max_separation + strict + options.separation_margin;
    let drones = info.drones.len();
    let (lo, hi): ([f64; 3], [f64; 3]) = (
        std::array::from_fn(|a| info.world.lo[a] + m),
        std::array::from_fn(|a| info.world.hi[a] - m),
    );
    if !(m >= 0.0 && sep.is_finite()) || (0..3).any(|a| lo[a].partial_cmp(&hi[a]).is_none_or(|o| o.is_gt())) {
        return Err(PlanError::NoPlacement {
            drones,
            reason: format!("the world box leaves no room inside a margin of {m} m"),
        });
    }
    // Where each drone draws, and the regions it avoids (not those it must start in).
    let mut draw = Vec::with_capacity(drones);
    for d in 0..drones {
        let (mut dlo, mut dhi) = (lo, hi);
        let within = options.within.get(d).copied().flatten();
        if let Some(b) = within {
            for a in 0..3 {
                dlo[a] = dlo[a].max(b.lo[a]);
                dhi[a] = dhi[a].min(b.hi[a]);
            }
        }
        if (0..3).any(|a| dlo[a].partial_cmp(&dhi[a]).is_none_or(|o| o.is_gt())) {
            return Err(PlanError::NoPlacement {
                drones,
                reason: format!(
                    "what the mission requires of {} at t = 0 leaves no room inside the world (margin {m} m)",
                    info.drones[d].name
                ),
            });
        }
        let must_start_in = |r: &crate::mission::RegionInfo| {
            within.is_some_and(|b| {
                (0..8).all(|c| {
                    r.shape
                        .contains(std::array::from_fn(|a| if c >> a & 1 == 1 { b.hi[a] } else { b.lo[a] }))
                })
            })
        };
        let avoided: Vec<usize> = (0..info.regions.len())
            .filter(|&i| !must_start_in(&info.regions[i]))
            .collect();
        draw.push((dlo, dhi, avoided));
    }
    let near_region = |p: [f64; 3], avoided: &[usize]| {
        avoided.iter().map(|&i| &info.regions[i]).any(|r| {
            (0..27).any(|c| {
                let q = [
                    p[0] + m * ((c % 3) as f64 - 1.0),
                    p[1] + m * ((c / 3 % 3) as f64 - 1.0),
                    p[2] + m * ((c / 9) as f64 - 1.0),
                ];
                r.shape.contains(q)
            })
        })
    };
    let mut rng = SplitMix64::new(seed);
    'restart: for _ in 0..=options.restarts {
        let mut placed: Vec<[f64; 3]> = Vec::with_capacity(drones);
        while placed.len() < drones {
            let mut ok = None;
            let (dlo, dhi, avoided) = &draw[placed.len()];
            for _ in 0..options.tries_per_drone {
                let mut p: [f64; 3] = std::array::from_fn(|a| rng.uniform(dlo[a], dhi[a]));
                // A planar drone starts at its altitude.
                if let Some(h) = info.drones[placed.len()].altitude {
                    p[2] = h;
                }
                let far = placed
                    .iter()
                    .all(|q| (0..3).map(|a| (p[a] - q[a]).powi(2)).sum::<f64>().sqrt() >= sep);
                if far && !near_region(p, avoided) && admits(&placed, p) {
                    ok = Some(p);
                    break;
                }
            }
            match ok {
                Some(p) => placed.push(p),
                None => continue 'restart,
            }
        }
        return Ok(placed);
    }
    Err(PlanError::NoPlacement {
        drones,
        reason: format!(
            "no placement outside every region (margin {m} m) with pairwise distance ≥ {sep} m that meets the mission's constraints at t = 0, after {} restarts",
            options.restarts
        ),
    })
}
