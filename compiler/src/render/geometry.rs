//! Region shapes as drawable geometry: polytopes (and boxes) as convex polyhedra clipped to the
//! world box, with their vertices and faces; 2-D outlines of their projections.

use crate::check::geometry::{cross, dot, sub};
use stlc_runtime::mission::{Aabb, Shape, polygon_edges};

/// A convex polyhedron: vertices and faces (each a vertex loop in order around the face).
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Polyhedron {
    pub(crate) vertices: Vec<[f64; 3]>,
    pub(crate) faces: Vec<Vec<usize>>,
}

/// The half-spaces n·p ≤ b of an axis-aligned box.
fn box_rows(b: &Aabb) -> Vec<([f64; 3], f64)> {
    let mut rows = Vec::with_capacity(6);
    for a in 0..3 {
        let mut n = [0.0; 3];
        n[a] = 1.0;
        rows.push((n, b.hi[a]));
        n[a] = -1.0;
        rows.push((n, -b.lo[a]));
    }
    rows
}

/// The polyhedron {p : n_j·p ≤ b_j} ∩ world, by vertex enumeration (fine for the handful of
/// rows a region has).
pub(crate) fn polyhedron(rows: &[([f64; 3], f64)], world: &Aabb) -> Polyhedron {
    let mut all: Vec<([f64; 3], f64)> = rows.to_vec();
    all.extend(box_rows(world));
    let scale = world.hi.iter().zip(&world.lo).map(|(h, l)| h - l).fold(1.0, f64::max);
    let eps = 1e-9 * scale;
    let mut vertices: Vec<[f64; 3]> = Vec::new();
    let n = all.len();
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                let (a, b, c) = (all[i].0, all[j].0, all[k].0);
                let det = dot(a, cross(b, c));
                if det.abs() < 1e-12 {
                    continue;
                }
                // Cramer's rule in vector form.
                let (bc, ca, ab) = (cross(b, c), cross(c, a), cross(a, b));
                // Rounded to a nanometre: Cramer's rule leaves last-bit noise that would make one
                // corner of a drawing two nearly equal points.
                let p: [f64; 3] = std::array::from_fn(|x| {
                    let v = (all[i].1 * bc[x] + all[j].1 * ca[x] + all[k].1 * ab[x]) / det;
                    (v * 1e9).round() / 1e9 + 0.0
                });
                if all.iter().all(|(m, o)| dot(*m, p) <= o + eps)
                    && !vertices.iter().any(|v| sub(*v, p).iter().all(|d| d.abs() <= eps))
                {
                    vertices.push(p);
                }
            }
        }
    }
    let mut faces = Vec::new();
    for (m, o) in &all {
        let on: Vec<usize> = (0..vertices.len())
            .filter(|&v| (dot(*m, vertices[v]) - o).abs() <= eps * 10.0)
            .collect();
        if on.len() < 3 {
            continue;
        }
        // Order the face's vertices by angle around its centroid, in the plane's frame.
        let c: [f64; 3] = std::array::from_fn(|x| on.iter().map(|&v| vertices[v][x]).sum::<f64>() / on.len() as f64);
        let u = sub(vertices[on[0]], c);
        let w = cross(*m, u);
        let mut ordered = on.clone();
        ordered.sort_by(|&p, &q| {
            let ang = |v: usize| {
                let d = sub(vertices[v], c);
                dot(d, w).atan2(dot(d, u))
            };
            ang(p).total_cmp(&ang(q))
        });
        let dup = faces.iter().any(|f: &Vec<usize>| {
            let mut a = f.clone();
            let mut b = ordered.clone();
            a.sort_unstable();
            b.sort_unstable();
            a == b
        });
        if !dup {
            faces.push(ordered);
        }
    }
    Polyhedron { vertices, faces }
}

/// The half-spaces of a vertical shape: its outline's edges in x and y, and its z range if it
/// has one (without, the world box clips it).
fn vertical_rows(outline: &[([f64; 2], f64)], z: &Option<[f64; 2]>) -> Vec<([f64; 3], f64)> {
    let mut rows: Vec<([f64; 3], f64)> = outline.iter().map(|(n, b)| ([n[0], n[1], 0.0], *b)).collect();
    if let Some([lo, hi]) = z {
        rows.push(([0.0, 0.0, -1.0], -lo));
        rows.push(([0.0, 0.0, 1.0], *hi));
    }
    rows
}

/// The shape as a polyhedron (balls are approximated by a 3-D grid of latitude bands,
/// cylinders by the prism on their inscribed 32-gon).
pub fn shape_polyhedron(shape: &Shape, world: &Aabb) -> Polyhedron {
    match shape {
        Shape::Box(b) => polyhedron(&box_rows(b), world),
        Shape::PlanarBox { lo, hi } => {
            let outline = [
                ([-1.0, 0.0], -lo[0]),
                ([1.0, 0.0], hi[0]),
                ([0.0, -1.0], -lo[1]),
                ([0.0, 1.0], hi[1]),
            ];
            polyhedron(&vertical_rows(&outline, &None), world)
        }
        Shape::Prism { points, z } => polyhedron(&vertical_rows(&polygon_edges(points), z), world),
        Shape::Cylinder { center, radius, z } => {
            let sides = 32;
            let points: Vec<[f64; 2]> = (0..sides)
                .map(|j| {
                    let a = std::f64::consts::TAU * j as f64 / sides as f64;
                    [center[0] + radius * a.cos(), center[1] + radius * a.sin()]
                })
                .collect();
            polyhedron(&vertical_rows(&polygon_edges(&points), z), world)
        }
        Shape::Polytope { normals, offsets } => {
            let rows: Vec<([f64; 3], f64)> = normals.iter().copied().zip(offsets.iter().copied()).collect();
            polyhedron(&rows, world)
        }
        Shape::Ball { center, radius } => {
            // Latitude-longitude mesh: 8 bands × 16 sectors.
            let (bands, sectors) = (8usize, 16usize);
            let mut vertices = vec![[center[0], center[1], center[2] + radius]];
            for i in 1..bands {
                let th = std::f64::consts::PI * i as f64 / bands as f64;
                for j in 0..sectors {
                    let ph = 2.0 * std::f64::consts::PI * j as f64 / sectors as f64;
                    vertices.push([
                        center[0] + radius * th.sin() * ph.cos(),
                        center[1] + radius * th.sin() * ph.sin(),
                        center[2] + radius * th.cos(),
                    ]);
                }
            }
            vertices.push([center[0], center[1], center[2] - radius]);
            let bottom = vertices.len() - 1;
            let ring = |i: usize, j: usize| 1 + (i - 1) * sectors + j % sectors;
            let mut faces = Vec::new();
            for j in 0..sectors {
                faces.push(vec![0, ring(1, j), ring(1, j + 1)]);
                faces.push(vec![bottom, ring(bands - 1, j + 1), ring(bands - 1, j)]);
            }
            for i in 1..bands - 1 {
                for j in 0..sectors {
                    faces.push(vec![ring(i, j), ring(i + 1, j), ring(i + 1, j + 1), ring(i, j + 1)]);
                }
            }
            Polyhedron { vertices, faces }
        }
    }
}

/// The convex hull (counter-clockwise) of 2-D points: the outline of a projection.
pub(crate) fn hull(pts: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    // + 0.0 turns −0.0 into 0.0, which `total_cmp` would otherwise order apart.
    let mut pts: Vec<(f64, f64)> = pts.into_iter().map(|(x, y)| (x + 0.0, y + 0.0)).collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let turn = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let mut lower: Vec<(f64, f64)> = Vec::new();
    for &p in &pts {
        while lower.len() >= 2 && turn(lower[lower.len() - 2], lower[lower.len() - 1], p) <= 0.0 {
            lower.pop();
        }
        lower.push(p);
    }
    let mut upper: Vec<(f64, f64)> = Vec::new();
    for &p in pts.iter().rev() {
        while upper.len() >= 2 && turn(upper[upper.len() - 2], upper[upper.len() - 1], p) <= 0.0 {
            upper.pop();
        }
        upper.push(p);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vertical_shapes_are_clipped_to_the_world_in_z() {
        let world = Aabb {
            lo: [-5.0, -5.0, 0.0],
            hi: [5.0, 5.0, 2.0],
        };
        let planar = shape_polyhedron(
            &Shape::PlanarBox {
                lo: [0.0, 0.0],
                hi: [1.0, 1.0],
            },
            &world,
        );
        assert_eq!((planar.vertices.len(), planar.faces.len()), (8, 6));
        assert!(planar.vertices.iter().all(|v| v[2] == 0.0 || v[2] == 2.0));
        let prism = Shape::Prism {
            points: vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
            z: Some([0.5, 1.0]),
        };
        let p = shape_polyhedron(&prism, &world);
        assert_eq!((p.vertices.len(), p.faces.len()), (6, 5));
        assert!(p.vertices.iter().all(|v| v[2] == 0.5 || v[2] == 1.0));
        let can = Shape::Cylinder {
            center: [1.0, 1.0],
            radius: 0.5,
            z: None,
        };
        let c = shape_polyhedron(&can, &world);
        assert_eq!((c.vertices.len(), c.faces.len()), (64, 34));
        assert!(
            c.vertices
                .iter()
                .all(|v| ((v[0] - 1.0).hypot(v[1] - 1.0) - 0.5).abs() < 1e-8)
        );
    }

    #[test]
    fn a_box_is_a_cube_with_six_square_faces() {
        let world = Aabb {
            lo: [-5.0; 3],
            hi: [5.0; 3],
        };
        let b = Aabb {
            lo: [0.0; 3],
            hi: [1.0, 2.0, 3.0],
        };
        let p = shape_polyhedron(&Shape::Box(b), &world);
        assert_eq!(p.vertices.len(), 8);
        assert_eq!(p.faces.len(), 6);
        assert!(p.faces.iter().all(|f| f.len() == 4));
        let outline = hull(p.vertices.iter().map(|v| (v[0], v[1])).collect());
        assert_eq!(outline.len(), 4);
    }

    #[test]
    fn an_open_polytope_is_clipped_to_the_world() {
        // x ≤ 1 only: the world box cut at x = 1.
        let world = Aabb {
            lo: [0.0; 3],
            hi: [2.0; 3],
        };
        let p = polyhedron(&[([1.0, 0.0, 0.0], 1.0)], &world);
        assert_eq!(p.vertices.len(), 8);
        assert!(p.vertices.iter().all(|v| v[0] <= 1.0 + 1e-12));
        assert_eq!(p.faces.len(), 6);
    }
}
