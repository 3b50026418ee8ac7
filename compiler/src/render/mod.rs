//! Pictures of a plan: `stlc render PLAN.json --svg/--png/--html`.
//!
//! A [`Scene`](crate::render::Scene) gathers what every picture shows — the world, the regions coloured by their role
//! in the mission ([`roles`](crate::render::roles)), each drone's trajectory with its waypoints and start, and the
//! robustness over time of the critical conjuncts (the verifier's certified lower bound of each
//! conjunct's body, on its grid). [`plot`](crate::render::plot) draws it with plotters (top and side views and the
//! robustness panel, as SVG or PNG); [`html`](crate::render::html) writes one self-contained page with an
//! interactive 3-D view (all script and data inline, no network access).

pub(crate) mod geometry;
pub mod html;
pub mod plot;
pub mod roles;

pub use roles::Role;

use crate::check::formula::Mission;
use crate::ir::NodeKind;
use crate::margins::{Conjunct, Margins};
use crate::verify::{Bounds, Fleet, Options, VerifyError};
use serde::Serialize;
use stlc_runtime::mission::{Aabb, Shape};
use stlc_runtime::trajectory::Trajectory;

/// Seconds between the path points a scene stores per drone.
pub(crate) const PATH_STEP: f64 = 0.02;

/// How many critical conjuncts the robustness panel shows.
pub(crate) const CRITICAL: usize = 4;

/// A named region as drawn, coloured by its role.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SceneRegion {
    /// The region's name.
    pub name: String,
    /// Whether the mission reaches it, avoids it, or neither.
    pub role: Role,
    pub(crate) shape: Shape,
    /// The region clipped to the world, as a polyhedron (for the 3-D view).
    pub(crate) vertices: Vec<[f64; 3]>,
    pub(crate) faces: Vec<Vec<usize>>,
}

/// A drone as drawn: start, waypoints and sampled path.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SceneDrone {
    pub(crate) name: String,
    pub(crate) start: [f64; 3],
    /// The plan's waypoints.
    pub waypoints: Vec<[f64; 3]>,
    /// The trajectory every [`PATH_STEP`] seconds, from 0 to the horizon.
    pub(crate) path: Vec<[f64; 3]>,
}

/// One curve of the robustness panel.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Series {
    /// The conjunct the curve belongs to.
    pub label: String,
    /// (t, certified lower bound of ρ at t).
    pub(crate) points: Vec<[f64; 2]>,
}

/// Everything a picture of a plan shows, and the JSON the HTML page embeds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Scene {
    pub(crate) mission: String,
    /// One line on the plan's standing, e.g. `verified: satisfied, ρ^c ≥ 0.0412 m`.
    pub(crate) headline: String,
    pub(crate) world: Aabb,
    pub(crate) horizon: f64,
    pub(crate) path_step: f64,
    /// The named regions.
    pub regions: Vec<SceneRegion>,
    /// The drones.
    pub drones: Vec<SceneDrone>,
    /// The robustness curves of the most critical conjuncts.
    pub series: Vec<Series>,
}

/// One drone of the plan to draw.
#[derive(Clone, Debug)]
pub struct PlanDrone {
    /// The drone's name.
    pub name: String,
    /// The plan's waypoints.
    pub waypoints: Vec<[f64; 3]>,
    /// The plan's trajectory through them.
    pub trajectory: Trajectory,
}

/// The scene of a plan for `mission`. `conjuncts` and `margins` are the plan's margins (the
/// lowest `CRITICAL` rows get a curve).
pub fn scene(
    mission: &Mission,
    drones: &[PlanDrone],
    conjuncts: &[Conjunct],
    margins: &Margins,
    headline: String,
) -> Result<Scene, VerifyError> {
    let roles = roles::region_roles(mission);
    let world = mission.world;
    let regions = mission
        .regions
        .iter()
        .zip(roles)
        .map(|(r, role)| {
            let p = geometry::shape_polyhedron(&r.shape, &world);
            SceneRegion {
                name: r.name.clone(),
                role,
                shape: r.shape.clone(),
                vertices: p.vertices,
                faces: p.faces,
            }
        })
        .collect();
    let horizon = drones.iter().map(|d| d.trajectory.duration()).fold(0.0, f64::max);
    let steps = (horizon / PATH_STEP).round() as usize;
    let scene_drones = drones
        .iter()
        .map(|d| SceneDrone {
            name: d.name.clone(),
            start: d.waypoints.first().copied().unwrap_or_default(),
            waypoints: d.waypoints.clone(),
            path: (0..=steps)
                .filter_map(|i| d.trajectory.eval((i as f64 * PATH_STEP).min(horizon)).ok())
                .map(|s| s.pos)
                .collect(),
        })
        .collect();
    let trajectories: Vec<Trajectory> = drones.iter().map(|d| d.trajectory.clone()).collect();
    let fleet = Fleet::new(&trajectories)?;
    let mut series = Vec::new();
    for row in margins.lowest(CRITICAL) {
        let c = &conjuncts[row.conjunct - 1];
        let polys = crate::verify::signal::PredPolys::new(&c.phi, &fleet)?;
        let b = Bounds::of(&c.phi, &fleet, &polys, &Options::default())?;
        let root = c.phi.root();
        // The body of a root □ or ◇ is what changes over time (a distance, a depth).
        let node = match &c.phi.node(root).kind {
            NodeKind::Always(_, body) | NodeKind::Eventually(_, body) => *body,
            _ => root,
        };
        let points = b
            .series(node)
            .into_iter()
            .filter(|(_, _, v)| v.is_finite())
            .map(|(lo, hi, v)| [0.5 * (lo + hi), v])
            .collect();
        series.push(Series {
            label: format!("#{} {}", row.conjunct, row.text),
            points,
        });
    }
    Ok(Scene {
        mission: mission.name.clone(),
        headline,
        world,
        horizon,
        path_step: PATH_STEP,
        regions,
        drones: scene_drones,
        series,
    })
}

/// Distinct colours for drones (RGB), cycled.
pub(crate) const DRONE_COLORS: [(u8, u8, u8); 10] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
    (214, 39, 40),
];

/// Fill colour of a region by role (RGB).
pub(crate) fn role_color(role: Role) -> (u8, u8, u8) {
    match role {
        Role::Avoided => (220, 60, 60),
        Role::Reached => (60, 170, 90),
        Role::Other => (90, 120, 200),
    }
}
