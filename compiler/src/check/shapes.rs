//! The region built-ins: `box`, `ball`, `polytope`, `cylinder` and `prism`.
//!
//! Owns each shape's argument forms (named arguments, the three box forms, an optional or
//! explicit `z: any` vertical range), the rules for a region to have volume (or area, for a
//! planar one: `empty-region`), and the rule that a prism's polygon is convex
//! (`non-convex-polygon`): a non-convex outline is written as a union of convex prisms, whose
//! parts the author chooses to overlap (see `docs/language.md` §3.6).

use super::context::{Checker, Env};
use super::formula::{Aabb, Region, Shape};
use super::units::Dimension;
use super::value::{Lin, Term, Val, fmt_num};
use crate::diag::{Code, Diagnostic};
use crate::source::Span;
use crate::syntax::ast;

/// Why a list of vertices is not a convex polygon.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum PolygonError {
    TooFew,
    /// Vertex i equals the next one.
    Repeated(usize),
    /// All vertices on one line.
    ZeroArea,
    /// The outline turns the other way at vertex i.
    Reflex(usize),
    /// Every turn has the same direction, but the outline winds around more than once.
    SelfIntersecting,
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - a[1]) - (a[1] - o[1]) * (b[0] - a[0])
}

/// The vertices of a convex polygon, counter-clockwise, with collinear vertices dropped; or
/// why `points` (in order, either orientation) is not one.
pub(super) fn convex_polygon(points: &[[f64; 2]]) -> Result<Vec<[f64; 2]>, PolygonError> {
    let n = points.len();
    if n < 3 {
        return Err(PolygonError::TooFew);
    }
    let at = |i: usize| points[i % n];
    if let Some(i) = (0..n).find(|&i| at(i) == at(i + 1)) {
        return Err(PolygonError::Repeated(i));
    }
    // Per vertex i: the turn from edge (i−1, i) to edge (i, i+1), as cross and dot products.
    let turn = |i: usize| {
        let (p, q, r) = (at(i + n - 1), at(i), at(i + 1));
        let (e1, e2) = ([q[0] - p[0], q[1] - p[1]], [r[0] - q[0], r[1] - q[1]]);
        let scale = (e1[0].hypot(e1[1])) * (e2[0].hypot(e2[1]));
        (cross(p, q, r), e1[0] * e2[0] + e1[1] * e2[1], scale)
    };
    if (0..n).all(|i| {
        let (c, _, scale) = turn(i);
        c.abs() <= 1e-12 * scale
    }) {
        return Err(PolygonError::ZeroArea);
    }
    let mut turn_sign = 0.0;
    let mut winding = 0.0;
    let mut keep = Vec::with_capacity(n);
    for i in 0..n {
        let (c, dot, scale) = turn(i);
        winding += c.atan2(dot);
        if c.abs() <= 1e-12 * scale {
            if dot < 0.0 {
                // The outline doubles back on itself along a line.
                return Err(PolygonError::Reflex(i));
            }
            continue;
        }
        if turn_sign == 0.0 {
            turn_sign = c.signum();
        } else if c.signum() != turn_sign {
            return Err(PolygonError::Reflex(i));
        }
        keep.push(at(i));
    }
    if turn_sign == 0.0 || keep.len() < 3 {
        return Err(PolygonError::ZeroArea);
    }
    if (winding.abs() - std::f64::consts::TAU).abs() > 1e-6 {
        return Err(PolygonError::SelfIntersecting);
    }
    if turn_sign < 0.0 {
        keep.reverse();
    }
    Ok(keep)
}

impl Checker<'_> {
    /// An optional vertical range: absent or `z: any` is `None` (no bound in z).
    fn z_range(&mut self, env: &Env, arg: Option<&ast::Arg>) -> Result<Option<(f64, f64)>, ()> {
        let Some(arg) = arg else { return Ok(None) };
        if let ast::ExprKind::Name(id) = &arg.value.kind
            && id.name == "any"
            && self.lookup(env, "any").is_none()
        {
            return Ok(None);
        }
        let Some((lo, hi)) = self.length_range(env, arg) else {
            return Err(());
        };
        if hi <= lo {
            self.diags.push(
                Diagnostic::error(Code::EmptyRegion, "this region has zero height")
                    .primary(arg.value.span, "its z extent is empty")
                    .help("give it a positive height, or `z: any` for no bound in z"),
            );
            return Err(());
        }
        Ok(Some((lo, hi)))
    }

    fn planar_box(&mut self, e: &ast::Expr, lo: [f64; 2], hi: [f64; 2]) -> Val {
        if let Some(axis) = (0..2).find(|&a| hi[a] <= lo[a]) {
            return self.err(
                Diagnostic::error(Code::EmptyRegion, "this box has zero area")
                    .primary(e.span, format!("its {} extent is empty", ["x", "y"][axis]))
                    .help("a region needs a positive extent on every axis it bounds"),
            );
        }
        Val::Region(Region {
            name: None,
            shape: Shape::PlanarBox { lo, hi },
        })
    }

    /// A point `(x, y)` of lengths in the plane.
    fn as_point2(&mut self, v: Val, span: Span, what: &str) -> Option<[f64; 2]> {
        match v {
            Val::Tuple(items) if items.len() == 2 => self.lengths(items, span, what),
            Val::Error => None,
            Val::Tuple(items) if items.len() == 3 => {
                self.diags.push(
                    Diagnostic::error(Code::WrongType, format!("{what} is a point `(x, y)` in the plane"))
                        .primary(span, "a point in space")
                        .help("give the vertical extent with `z: [lo, hi]`"),
                );
                None
            }
            other => {
                self.diags.push(
                    Diagnostic::error(
                        Code::WrongType,
                        format!("{what} is a point `(x, y)`, found {}", other.type_name()),
                    )
                    .primary(span, "expected `(x, y)`"),
                );
                None
            }
        }
    }

    /// `cylinder(center: (x, y), radius: r [, z: [lo, hi] | any])`.
    pub(super) fn builtin_cylinder(&mut self, env: &Env, e: &ast::Expr, args: &[ast::Arg]) -> Val {
        let Some(named) = self.named_args("cylinder", args, &["center", "radius", "z"]) else {
            return Val::Error;
        };
        let (Some(c), Some(r)) = (named.get("center"), named.get("radius")) else {
            return self.err(
                Diagnostic::error(Code::MissingArgument, "`cylinder` needs `center` and `radius`")
                    .primary(e.span, "incomplete cylinder")
                    .help("write `cylinder(center: (0, 0), radius: 0.5 m)`, optionally with `z: [0, 1]`"),
            );
        };
        let cv = self.eval(env, &c.value);
        let Some(center) = self.as_point2(cv, c.value.span, "a cylinder's centre") else {
            return Val::Error;
        };
        let Some(radius) = self.radius(env, &r.value, "a cylinder", "area") else {
            return Val::Error;
        };
        let Ok(z) = self.z_range(env, named.get("z").copied()) else {
            return Val::Error;
        };
        Val::Region(Region {
            name: None,
            shape: Shape::Cylinder {
                center,
                radius,
                z: z.map(|(l, h)| [l, h]),
            },
        })
    }

    /// `prism(points: [(x, y), ...] [, z: [lo, hi] | any])` over a convex polygon.
    pub(super) fn builtin_prism(&mut self, env: &Env, e: &ast::Expr, args: &[ast::Arg]) -> Val {
        let Some(named) = self.named_args("prism", args, &["points", "z"]) else {
            return Val::Error;
        };
        let Some(p) = named.get("points") else {
            return self.err(
                Diagnostic::error(Code::MissingArgument, "`prism` needs its `points`")
                    .primary(e.span, "incomplete prism")
                    .help("write `prism(points: [(0, 0), (1, 0), (0, 1)], z: [0, 1])`"),
            );
        };
        let items = match self.eval(env, &p.value) {
            Val::List(items) => items,
            Val::Error => return Val::Error,
            other => {
                return self.err(
                    Diagnostic::error(
                        Code::WrongType,
                        format!(
                            "a prism's points are a list `[(x, y), ...]`, found {}",
                            other.type_name()
                        ),
                    )
                    .primary(p.value.span, "expected a list of points"),
                );
            }
        };
        let mut points = Vec::with_capacity(items.len());
        for it in items {
            match self.as_point2(it, p.value.span, "a prism's vertex") {
                Some(q) => points.push(q),
                None => return Val::Error,
            }
        }
        let points = match convex_polygon(&points) {
            Ok(ccw) => ccw,
            Err(err) => return self.polygon_error(err, &points, p.value.span),
        };
        let Ok(z) = self.z_range(env, named.get("z").copied()) else {
            return Val::Error;
        };
        Val::Region(Region {
            name: None,
            shape: Shape::Prism {
                points,
                z: z.map(|(l, h)| [l, h]),
            },
        })
    }

    fn polygon_error(&mut self, err: PolygonError, points: &[[f64; 2]], span: Span) -> Val {
        let vertex = |i: usize| {
            let q = points[i % points.len()];
            format!("vertex {i} ({}, {})", fmt_num(q[0]), fmt_num(q[1]))
        };
        let union_help = "split the outline into convex parts that overlap, declare them as an array \
            (`region wall = [prism(...), prism(...)]`) and use `d in any(wall)` or `forall r in wall: !(d in r)`";
        let d = match err {
            PolygonError::TooFew => Diagnostic::error(
                Code::EmptyRegion,
                format!("a prism needs at least 3 points, found {}", points.len()),
            )
            .primary(span, "not a polygon"),
            PolygonError::Repeated(i) => Diagnostic::error(Code::EmptyRegion, format!("{} is repeated", vertex(i)))
                .primary(span, "two consecutive vertices are the same point")
                .help("remove the repeated vertex"),
            PolygonError::ZeroArea => Diagnostic::error(Code::EmptyRegion, "this prism's polygon has zero area")
                .primary(span, "all its vertices lie on one line"),
            PolygonError::Reflex(i) => Diagnostic::error(Code::NonConvexPolygon, "this polygon is not convex")
                .primary(span, format!("the outline turns the other way at {}", vertex(i)))
                .note(
                    "a prism's robustness is the depth of a convex polygon: the smallest distance to its edges' lines",
                )
                .help(union_help),
            PolygonError::SelfIntersecting => Diagnostic::error(Code::NonConvexPolygon, "this polygon crosses itself")
                .primary(span, "the outline winds around more than once")
                .help("list the vertices in order around the polygon"),
        };
        self.err(d)
    }

    pub(super) fn length_range(&mut self, env: &Env, a: &ast::Arg) -> Option<(f64, f64)> {
        match self.eval(env, &a.value) {
            Val::Range { lo, hi, dim } if dim.is_none() || dim == Some(Dimension::LENGTH) => {
                if hi < lo {
                    self.diags.push(
                        Diagnostic::error(Code::InvertedRange, format!("the range [{lo}, {hi}] is inverted"))
                            .primary(a.value.span, "lower bound above upper bound")
                            .help(format!("did you mean `[{}, {}]`?", fmt_num(hi), fmt_num(lo))),
                    );
                    return None;
                }
                Some((lo, hi))
            }
            Val::Error => None,
            other => {
                self.diags.push(
                    Diagnostic::error(
                        Code::WrongType,
                        format!("expected a range of lengths, found {}", other.type_name()),
                    )
                    .primary(a.value.span, "expected `[lo, hi]` in metres"),
                );
                None
            }
        }
    }

    pub(super) fn builtin_box(&mut self, env: &Env, e: &ast::Expr, args: &[ast::Arg]) -> Val {
        let named = match self.named_args("box", args, &["x", "y", "z", "center", "half", "lo", "hi"]) {
            Some(n) => n,
            None => return Val::Error,
        };
        let has = |k: &str| named.contains_key(k);
        let (lo, hi) = if has("x") || has("y") || has("z") {
            if has("center") || has("half") || has("lo") || has("hi") {
                return self.err(
                    Diagnostic::error(Code::WrongArity, "mix of box forms")
                        .primary(e.span, "use either x/y/z ranges, center/half, or lo/hi"),
                );
            }
            let mut lo = [0.0; 3];
            let mut hi = [0.0; 3];
            for (a, k) in ["x", "y"].iter().enumerate() {
                let Some(arg) = named.get(*k) else {
                    return self.err(
                        Diagnostic::error(Code::MissingArgument, format!("`box` needs a `{k}` range"))
                            .primary(e.span, format!("`{k}` missing"))
                            .help(
                                "write `box(x: [..], y: [..], z: [..])`, or `box(x: [..], y: [..])` for no bound in z",
                            ),
                    );
                };
                let Some((l, h)) = self.length_range(env, arg) else {
                    return Val::Error;
                };
                lo[a] = l;
                hi[a] = h;
            }
            match self.z_range(env, named.get("z").copied()) {
                Err(()) => return Val::Error,
                Ok(None) => return self.planar_box(e, [lo[0], lo[1]], [hi[0], hi[1]]),
                Ok(Some((l, h))) => {
                    lo[2] = l;
                    hi[2] = h;
                }
            }
            (lo, hi)
        } else if has("center") || has("half") {
            let (Some(c), Some(h)) = (named.get("center"), named.get("half")) else {
                return self.err(
                    Diagnostic::error(
                        Code::MissingArgument,
                        "`box(center: ..)` needs both `center` and `half`",
                    )
                    .primary(e.span, "incomplete box"),
                );
            };
            let cv = self.eval(env, &c.value);
            let Some(center) = self.as_point(cv, c.value.span, "a box centre") else {
                return Val::Error;
            };
            let hv = self.eval(env, &h.value);
            let half = match hv {
                Val::Tuple(_) => match self.as_point(hv, h.value.span, "box half-widths") {
                    Some(p) => p,
                    None => return Val::Error,
                },
                Val::Num { v, dim, .. } if dim.is_none() || dim == Some(Dimension::LENGTH) => [v; 3],
                Val::Error => return Val::Error,
                other => {
                    return self.err(
                        Diagnostic::error(
                            Code::WrongType,
                            format!("a half-width is a length, found {}", other.type_name()),
                        )
                        .primary(h.value.span, "expected a length"),
                    );
                }
            };
            if half.iter().any(|h| *h < 0.0) {
                return self.err(
                    Diagnostic::error(Code::InvertedRange, "a half-width is negative")
                        .primary(h.value.span, "must be positive"),
                );
            }
            (
                [center[0] - half[0], center[1] - half[1], center[2] - half[2]],
                [center[0] + half[0], center[1] + half[1], center[2] + half[2]],
            )
        } else if has("lo") || has("hi") {
            let (Some(l), Some(h)) = (named.get("lo"), named.get("hi")) else {
                return self.err(
                    Diagnostic::error(Code::MissingArgument, "`box(lo: .., hi: ..)` needs both corners")
                        .primary(e.span, "incomplete box"),
                );
            };
            let lv = self.eval(env, &l.value);
            let hv = self.eval(env, &h.value);
            let (Some(lo), Some(hi)) = (
                self.as_point(lv, l.value.span, "a corner"),
                self.as_point(hv, h.value.span, "a corner"),
            ) else {
                return Val::Error;
            };
            if (0..3).any(|a| hi[a] < lo[a]) {
                return self.err(
                    Diagnostic::error(Code::InvertedRange, "the box's `hi` corner is below its `lo` corner")
                        .primary(e.span, "inverted box"),
                );
            }
            (lo, hi)
        } else {
            return self.err(
                Diagnostic::error(Code::MissingArgument, "`box` needs its extent")
                    .primary(e.span, "no arguments")
                    .help("write `box(x: [..], y: [..], z: [..])` or `box(center: (..), half: ..)`"),
            );
        };
        if (0..3).any(|a| hi[a] <= lo[a]) {
            let axis = (0..3).find(|a| hi[*a] <= lo[*a]).unwrap_or(0);
            return self.err(
                Diagnostic::error(Code::EmptyRegion, "this box has zero volume")
                    .primary(e.span, format!("its {} extent is empty", ["x", "y", "z"][axis]))
                    .help("a region needs a positive extent on every axis"),
            );
        }
        Val::Region(Region {
            name: None,
            shape: Shape::Box(Aabb { lo, hi }),
        })
    }

    pub(super) fn builtin_ball(&mut self, env: &Env, e: &ast::Expr, args: &[ast::Arg]) -> Val {
        let Some(named) = self.named_args("ball", args, &["center", "radius"]) else {
            return Val::Error;
        };
        let (Some(c), Some(r)) = (named.get("center"), named.get("radius")) else {
            return self.err(
                Diagnostic::error(Code::MissingArgument, "`ball` needs `center` and `radius`")
                    .primary(e.span, "incomplete ball")
                    .help("write `ball(center: (0, 0, 1), radius: 0.5 m)`"),
            );
        };
        let cv = self.eval(env, &c.value);
        let Some(center) = self.as_point(cv, c.value.span, "a ball centre") else {
            return Val::Error;
        };
        let Some(radius) = self.radius(env, &r.value, "a ball", "volume") else {
            return Val::Error;
        };
        Val::Region(Region {
            name: None,
            shape: Shape::Ball { center, radius },
        })
    }

    /// The radius of a ball or cylinder: a positive, finite length (bare numbers take metres);
    /// `None` after a diagnostic that names the shape and what a zero radius leaves it without.
    fn radius(&mut self, env: &Env, value: &ast::Expr, shape: &str, extent: &str) -> Option<f64> {
        let radius = match self.eval(env, value) {
            Val::Num { v, dim, .. } if dim.is_none() || dim == Some(Dimension::LENGTH) => v,
            Val::Error => return None,
            other => {
                self.err(
                    Diagnostic::error(
                        Code::UnitMismatch,
                        format!("a radius is a length, found {}", other.type_name()),
                    )
                    .primary(value.span, "expected a length"),
                );
                return None;
            }
        };
        if !(radius > 0.0 && radius.is_finite()) {
            self.err(
                Diagnostic::error(Code::EmptyRegion, format!("{shape} of radius {radius} has no {extent}"))
                    .primary(value.span, "radius must be positive"),
            );
            return None;
        }
        Some(radius)
    }

    pub(super) fn builtin_polytope(&mut self, env: &Env, e: &ast::Expr, args: &[ast::Arg]) -> Val {
        let mut inner = env.clone();
        for (a, n) in ["x", "y", "z"].iter().enumerate() {
            inner = inner.with(n, Val::Lin(Lin::term(Term::Coord(a as u8), Dimension::LENGTH)));
        }
        let mut normals = Vec::new();
        let mut offsets = Vec::new();
        for a in args {
            if let Some(n) = &a.name {
                return self.err(
                    Diagnostic::error(
                        Code::UnknownArgument,
                        "`polytope` takes inequalities, not named arguments",
                    )
                    .primary(n.span, "unexpected name"),
                );
            }
            match self.eval(&inner, &a.value) {
                Val::HalfSpace { normal, offset } => {
                    if normal.iter().all(|c| *c == 0.0) {
                        return self.err(
                            Diagnostic::error(Code::WrongType, "this inequality does not mention x, y or z")
                                .primary(a.value.span, "not a half-space"),
                        );
                    }
                    normals.push(normal);
                    offsets.push(offset);
                }
                Val::Error => return Val::Error,
                other => {
                    return self.err(
                        Diagnostic::error(
                            Code::WrongType,
                            format!(
                                "`polytope` takes linear inequalities in x, y, z, found {}",
                                other.type_name()
                            ),
                        )
                        .primary(a.value.span, "expected e.g. `x + y <= 1`"),
                    );
                }
            }
        }
        if normals.is_empty() {
            return self.err(
                Diagnostic::error(Code::MissingArgument, "`polytope` needs at least one inequality")
                    .primary(e.span, "e.g. `polytope(x + y <= 1, z <= 2)`"),
            );
        }
        Val::Region(Region {
            name: None,
            shape: Shape::Polytope { normals, offsets },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn convex_polygons_come_back_counter_clockwise_without_collinear_vertices() {
        let ccw = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        assert_eq!(convex_polygon(&ccw).unwrap(), ccw);
        let mut cw = ccw;
        cw.reverse();
        let got = convex_polygon(&cw).unwrap();
        assert_eq!(got.len(), 4);
        let area: f64 = (0..4).map(|i| cross([0.0, 0.0], got[i], got[(i + 1) % 4])).sum();
        assert!(area > 0.0, "{got:?}");
        // A midpoint on an edge is dropped.
        let with_mid = [[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [0.0, 1.0]];
        assert_eq!(convex_polygon(&with_mid).unwrap(), [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]);
    }

    #[test]
    fn non_convex_and_degenerate_outlines_are_rejected_with_the_vertex() {
        let l_shape = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0]];
        assert_eq!(convex_polygon(&l_shape), Err(PolygonError::Reflex(3)));
        assert_eq!(convex_polygon(&[[0.0, 0.0], [1.0, 0.0]]), Err(PolygonError::TooFew));
        assert_eq!(
            convex_polygon(&[[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 1.0]]),
            Err(PolygonError::Repeated(1))
        );
        assert_eq!(
            convex_polygon(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]),
            Err(PolygonError::ZeroArea)
        );
        // A pentagram turns the same way at every vertex but winds twice.
        let star: Vec<[f64; 2]> = (0..5)
            .map(|k| {
                let a = std::f64::consts::TAU * (2 * k) as f64 / 5.0;
                [a.cos(), a.sin()]
            })
            .collect();
        assert_eq!(convex_polygon(&star), Err(PolygonError::SelfIntersecting));
        // Doubling back along a line.
        assert!(matches!(
            convex_polygon(&[[0.0, 0.0], [2.0, 0.0], [1.0, 0.0], [1.0, 1.0]]),
            Err(PolygonError::Reflex(_))
        ));
    }
}
