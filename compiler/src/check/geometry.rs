//! Exact questions about regions and the world box, for the checks that a region has room in
//! the world and that a predicate on it can hold (`feasibility`).
//!
//! Boxes, balls and cylinders are answered in closed form; planar boxes and prisms as the
//! polytopes they are. A polytope is intersected with a box by
//! vertex enumeration: every vertex of {aᵢᵀp ≤ bᵢ} ∩ box is the solution of three of its planes
//! that satisfies all the others, and the intersection has an interior point exactly when its
//! vertices span three dimensions. That is O(m⁴) in the m half-spaces, so polytopes of more than
//! [`MAX_POLYTOPE_ROWS`] half-spaces are not tested (treated as overlapping the world).

use super::formula::{Aabb, Shape};
use stlc_runtime::mission::{polygon_edges, polytope_vertices as vertices};

/// Polytopes with more half-spaces than this are not tested.
pub(crate) const MAX_POLYTOPE_ROWS: usize = 60;

/// How a region sits in a box.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Room {
    /// Some interior point of the region is an interior point of the box.
    Inside,
    /// The region and the box share no interior point (they may touch).
    Outside,
    /// The region has no interior point at all (a polytope whose half-spaces exclude each
    /// other).
    Empty,
}

/// The four edge rows of a planar box's rectangle.
fn rectangle_edges(lo: &[f64; 2], hi: &[f64; 2]) -> Vec<([f64; 2], f64)> {
    vec![
        ([-1.0, 0.0], -lo[0]),
        ([1.0, 0.0], hi[0]),
        ([0.0, -1.0], -lo[1]),
        ([0.0, 1.0], hi[1]),
    ]
}

/// A vertical shape with straight sides (a planar box, a prism) as the polytope it is: its edge
/// rows in x and y, and its z range.
fn vertical_polytope(edges: Vec<([f64; 2], f64)>, z: Option<[f64; 2]>) -> Shape {
    let mut normals: Vec<[f64; 3]> = edges.iter().map(|(n, _)| [n[0], n[1], 0.0]).collect();
    let mut offsets: Vec<f64> = edges.iter().map(|(_, b)| *b).collect();
    if let Some([lo, hi]) = z {
        normals.extend([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]]);
        offsets.extend([-lo, hi]);
    }
    Shape::Polytope { normals, offsets }
}

/// The distance in x and y from a point of the plane to the box's rectangle (0 over it), and
/// the largest such distance to a point of the rectangle.
fn plane_distances(c: [f64; 2], b: &Aabb) -> (f64, f64) {
    let near = (0..2)
        .map(|a| (b.lo[a] - c[a]).max(c[a] - b.hi[a]).max(0.0).powi(2))
        .sum::<f64>();
    let far = (0..2)
        .map(|a| (c[a] - b.lo[a]).abs().max((b.hi[a] - c[a]).abs()).powi(2))
        .sum::<f64>();
    (near.sqrt(), far.sqrt())
}

/// Whether `shape` has room in `world`.
pub(crate) fn room(shape: &Shape, world: &Aabb) -> Room {
    match shape {
        Shape::PlanarBox { lo, hi } => room(&vertical_polytope(rectangle_edges(lo, hi), None), world),
        Shape::Prism { points, z } => room(&vertical_polytope(polygon_edges(points), *z), world),
        Shape::Cylinder { center, radius, z } => {
            let z_apart = z.is_some_and(|[lo, hi]| hi <= world.lo[2] || lo >= world.hi[2]);
            if z_apart || plane_distances(*center, world).0 >= *radius {
                Room::Outside
            } else {
                Room::Inside
            }
        }
        Shape::Box(b) => {
            if (0..3).any(|a| b.hi[a] <= world.lo[a] || b.lo[a] >= world.hi[a]) {
                Room::Outside
            } else {
                Room::Inside
            }
        }
        Shape::Ball { center, radius } => {
            if distance_to_box(*center, world) >= *radius {
                Room::Outside
            } else {
                Room::Inside
            }
        }
        Shape::Polytope { normals, offsets } => {
            let Some(rows) = unit_rows(normals, offsets) else {
                return Room::Inside;
            };
            if has_interior(&rows, world) {
                return Room::Inside;
            }
            // Empty, or somewhere else: look again in a box a thousand times the world's size.
            // (A polytope thinner than about 10⁻⁹ of that box counts as empty there.)
            let far = Aabb {
                lo: std::array::from_fn(|a| centre(world, a) - 1000.0 * half(world, a)),
                hi: std::array::from_fn(|a| centre(world, a) + 1000.0 * half(world, a)),
            };
            if has_interior(&rows, &far) {
                Room::Outside
            } else {
                Room::Empty
            }
        }
    }
}

/// Whether every point of `world` is strictly inside `shape` (then `d in shape` always holds).
pub(crate) fn covers_strictly(shape: &Shape, world: &Aabb) -> bool {
    match shape {
        Shape::PlanarBox { lo, hi } => covers_strictly(&vertical_polytope(rectangle_edges(lo, hi), None), world),
        Shape::Prism { points, z } => covers_strictly(&vertical_polytope(polygon_edges(points), *z), world),
        Shape::Cylinder { center, radius, z } => {
            plane_distances(*center, world).1 < *radius && z.is_none_or(|[lo, hi]| lo < world.lo[2] && world.hi[2] < hi)
        }
        Shape::Box(b) => (0..3).all(|a| b.lo[a] < world.lo[a] && world.hi[a] < b.hi[a]),
        Shape::Ball { center, radius } => farthest_in_box(*center, world) < *radius,
        Shape::Polytope { normals, offsets } => {
            corners(world).all(|c| normals.iter().zip(offsets).all(|(n, b)| dot(*n, c) < *b))
        }
    }
}

/// Whether every point of `world` is in the closed `shape` (then `!(d in shape)` never holds).
pub(crate) fn covers(shape: &Shape, world: &Aabb) -> bool {
    match shape {
        Shape::PlanarBox { lo, hi } => covers(&vertical_polytope(rectangle_edges(lo, hi), None), world),
        Shape::Prism { points, z } => covers(&vertical_polytope(polygon_edges(points), *z), world),
        Shape::Cylinder { center, radius, z } => {
            plane_distances(*center, world).1 <= *radius
                && z.is_none_or(|[lo, hi]| lo <= world.lo[2] && world.hi[2] <= hi)
        }
        Shape::Box(b) => (0..3).all(|a| b.lo[a] <= world.lo[a] && world.hi[a] <= b.hi[a]),
        Shape::Ball { center, radius } => farthest_in_box(*center, world) <= *radius,
        Shape::Polytope { normals, offsets } => {
            corners(world).all(|c| normals.iter().zip(offsets).all(|(n, b)| dot(*n, c) <= *b))
        }
    }
}

/// Whether the closed `shape` and the closed `world` share no point (then `!(d in shape)` always
/// holds).
pub(crate) fn disjoint(shape: &Shape, world: &Aabb) -> bool {
    match shape {
        Shape::PlanarBox { lo, hi } => disjoint(&vertical_polytope(rectangle_edges(lo, hi), None), world),
        Shape::Prism { points, z } => disjoint(&vertical_polytope(polygon_edges(points), *z), world),
        Shape::Cylinder { center, radius, z } => {
            plane_distances(*center, world).0 > *radius
                || z.is_some_and(|[lo, hi]| hi < world.lo[2] || lo > world.hi[2])
        }
        Shape::Box(b) => (0..3).any(|a| b.hi[a] < world.lo[a] || b.lo[a] > world.hi[a]),
        Shape::Ball { center, radius } => distance_to_box(*center, world) > *radius,
        Shape::Polytope { normals, offsets } => match unit_rows(normals, offsets) {
            Some(rows) => vertices(&rows, world).is_empty(),
            None => false,
        },
    }
}

/// Euclidean distance from `p` to the closed box (0 inside).
pub(crate) fn distance_to_box(p: [f64; 3], b: &Aabb) -> f64 {
    (0..3)
        .map(|a| (b.lo[a] - p[a]).max(p[a] - b.hi[a]).max(0.0).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The largest distance from `p` to a point of the box (at a corner).
pub(crate) fn farthest_in_box(p: [f64; 3], b: &Aabb) -> f64 {
    (0..3)
        .map(|a| (p[a] - b.lo[a]).abs().max((b.hi[a] - p[a]).abs()).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The length of the box's diagonal: the largest distance between two of its points.
pub(crate) fn diagonal(b: &Aabb) -> f64 {
    (0..3).map(|a| (b.hi[a] - b.lo[a]).powi(2)).sum::<f64>().sqrt()
}

fn centre(b: &Aabb, a: usize) -> f64 {
    0.5 * (b.lo[a] + b.hi[a])
}

fn half(b: &Aabb, a: usize) -> f64 {
    (0.5 * (b.hi[a] - b.lo[a])).max(1.0)
}

fn corners(b: &Aabb) -> impl Iterator<Item = [f64; 3]> + '_ {
    (0..8).map(move |c| std::array::from_fn(|a| if c >> a & 1 == 1 { b.hi[a] } else { b.lo[a] }))
}

pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// The rows aᵀp ≤ b with ‖a‖ = 1; `None` when there are too many to test. Rows with a zero or
/// non-finite normal are left out (the passes report them as `degenerate-polytope`).
fn unit_rows(normals: &[[f64; 3]], offsets: &[f64]) -> Option<Vec<([f64; 3], f64)>> {
    if normals.len() > MAX_POLYTOPE_ROWS {
        return None;
    }
    Some(
        normals
            .iter()
            .zip(offsets)
            .filter_map(|(n, b)| {
                let l = norm(*n);
                (l > 0.0 && l.is_finite() && b.is_finite()).then(|| (n.map(|c| c / l), b / l))
            })
            .collect(),
    )
}

/// Whether {aᵢᵀp ≤ bᵢ} ∩ `bx` has an interior point: its vertices span three dimensions.
fn has_interior(rows: &[([f64; 3], f64)], bx: &Aabb) -> bool {
    let v = vertices(rows, bx);
    let scale = (0..3).map(|a| bx.lo[a].abs().max(bx.hi[a].abs())).fold(1.0, f64::max);
    let tol = 1e-9 * scale;
    let Some(&v0) = v.first() else { return false };
    // The farthest vertex from v0, then from the line through both, then from their plane.
    let Some(v1) = v
        .iter()
        .copied()
        .max_by(|a, b| norm(sub(*a, v0)).total_cmp(&norm(sub(*b, v0))))
    else {
        return false;
    };
    let u = sub(v1, v0);
    if norm(u) <= tol {
        return false;
    }
    let off_line = |p: [f64; 3]| norm(cross(u, sub(p, v0))) / norm(u);
    let Some(v2) = v.iter().copied().max_by(|a, b| off_line(*a).total_cmp(&off_line(*b))) else {
        return false;
    };
    if off_line(v2) <= tol {
        return false;
    }
    let n = cross(u, sub(v2, v0));
    let off_plane = |p: [f64; 3]| dot(n, sub(p, v0)).abs() / norm(n);
    v.iter().any(|p| off_plane(*p) > tol)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world() -> Aabb {
        Aabb {
            lo: [-2.0, -2.0, 0.0],
            hi: [2.0, 2.0, 2.0],
        }
    }

    fn poly(rows: &[([f64; 3], f64)]) -> Shape {
        Shape::Polytope {
            normals: rows.iter().map(|r| r.0).collect(),
            offsets: rows.iter().map(|r| r.1).collect(),
        }
    }

    #[test]
    fn polytopes_inside_outside_and_empty() {
        let w = world();
        // 0.5 <= x <= 1: a slab through the world.
        let slab = poly(&[([1.0, 0.0, 0.0], 1.0), ([-1.0, 0.0, 0.0], -0.5)]);
        assert_eq!(room(&slab, &w), Room::Inside);
        // x >= 1 and x <= 0: empty everywhere.
        let empty = poly(&[([-1.0, 0.0, 0.0], -1.0), ([1.0, 0.0, 0.0], 0.0)]);
        assert_eq!(room(&empty, &w), Room::Empty);
        // x + y >= 10: a half-space beyond the world's corner.
        let far = poly(&[([-1.0, -1.0, 0.0], -10.0)]);
        assert_eq!(room(&far, &w), Room::Outside);
        // Touching the world only along its face x = 2 is no room.
        let touching = poly(&[([-1.0, 0.0, 0.0], -2.0)]);
        assert_eq!(room(&touching, &w), Room::Outside);
        assert!(!disjoint(&touching, &w));
        assert!(disjoint(&far, &w));
        // A slanted empty wedge: x + y <= 0, x + y >= 0.1 … and a thin but real one.
        let wedge = poly(&[([1.0, 1.0, 0.0], 0.0), ([-1.0, -1.0, 0.0], -0.1)]);
        assert_eq!(room(&wedge, &w), Room::Empty);
        let thin = poly(&[([1.0, 1.0, 0.0], 0.001), ([-1.0, -1.0, 0.0], 0.0)]);
        assert_eq!(room(&thin, &w), Room::Inside);
        // A tetrahedron x, y, z >= 0.1, x + y + z <= 0.4.
        let tet = poly(&[
            ([-1.0, 0.0, 0.0], -0.1),
            ([0.0, -1.0, 0.0], -0.1),
            ([0.0, 0.0, -1.0], -0.1),
            ([1.0, 1.0, 1.0], 0.4),
        ]);
        assert_eq!(room(&tet, &w), Room::Inside);
        // … that is a single point at x + y + z <= 0.3.
        let point = poly(&[
            ([-1.0, 0.0, 0.0], -0.1),
            ([0.0, -1.0, 0.0], -0.1),
            ([0.0, 0.0, -1.0], -0.1),
            ([1.0, 1.0, 1.0], 0.3),
        ]);
        assert_eq!(room(&point, &w), Room::Empty);
        assert!(!disjoint(&point, &w));
    }

    #[test]
    fn balls_and_boxes_against_the_world() {
        let w = world();
        // Near the corner (2, 2, 2) of the world: the ball's box overlaps, the ball does not.
        let corner = Shape::Ball {
            center: [2.6, 2.6, 2.6],
            radius: 1.0,
        };
        assert_eq!(room(&corner, &w), Room::Outside);
        let inside = Shape::Ball {
            center: [2.5, 0.0, 1.0],
            radius: 1.0,
        };
        assert_eq!(room(&inside, &w), Room::Inside);
        let big = Shape::Box(Aabb {
            lo: [-3.0; 3],
            hi: [3.0; 3],
        });
        assert!(covers_strictly(&big, &w) && covers(&big, &w));
        assert!(!covers_strictly(&Shape::Box(w), &w) && covers(&Shape::Box(w), &w));
        assert!((diagonal(&w) - 6.0).abs() < 1e-12);
        assert!((farthest_in_box([0.0, 0.0, 0.0], &w) - 12f64.sqrt()).abs() < 1e-12);
        assert_eq!(distance_to_box([0.0, 0.0, 1.0], &w), 0.0);
    }
}
