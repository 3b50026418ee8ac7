//! Pretty-printing of the elaborated mission (`--emit ast`).

use super::formula::*;
use std::fmt::Write;

fn num(v: f64) -> String {
    if v == 0.0 { "0".into() } else { format!("{v}") }
}

fn point(p: [f64; 3]) -> String {
    format!("({}, {}, {})", num(p[0]), num(p[1]), num(p[2]))
}

fn axes(p: [f64; 3]) -> String {
    if p[0] == p[1] && p[1] == p[2] {
        num(p[0])
    } else {
        point(p)
    }
}

fn z_text(z: Option<[f64; 2]>) -> String {
    match z {
        Some([lo, hi]) => format!("[{}, {}]", num(lo), num(hi)),
        None => "any".into(),
    }
}

pub fn shape_text(s: &Shape) -> String {
    match s {
        Shape::Box(b) => format!(
            "box(x: [{}, {}], y: [{}, {}], z: [{}, {}])",
            num(b.lo[0]),
            num(b.hi[0]),
            num(b.lo[1]),
            num(b.hi[1]),
            num(b.lo[2]),
            num(b.hi[2])
        ),
        Shape::PlanarBox { lo, hi } => format!(
            "box(x: [{}, {}], y: [{}, {}], z: any)",
            num(lo[0]),
            num(hi[0]),
            num(lo[1]),
            num(hi[1])
        ),
        Shape::Ball { center, radius } => format!("ball(center: {}, radius: {})", point(*center), num(*radius)),
        Shape::Cylinder { center, radius, z } => format!(
            "cylinder(center: ({}, {}), radius: {}, z: {})",
            num(center[0]),
            num(center[1]),
            num(*radius),
            z_text(*z)
        ),
        Shape::Prism { points, z } => {
            let pts: Vec<String> = points
                .iter()
                .map(|p| format!("({}, {})", num(p[0]), num(p[1])))
                .collect();
            format!("prism(points: [{}], z: {})", pts.join(", "), z_text(*z))
        }
        Shape::Polytope { normals, offsets } => {
            let rows: Vec<String> = normals
                .iter()
                .zip(offsets)
                .map(|(n, b)| {
                    let mut t = String::new();
                    for (a, c) in n.iter().enumerate() {
                        if *c == 0.0 {
                            continue;
                        }
                        let var = ["x", "y", "z"][a];
                        if t.is_empty() {
                            t = if *c == 1.0 {
                                var.to_string()
                            } else {
                                format!("{}*{var}", num(*c))
                            };
                        } else if *c < 0.0 {
                            t += &format!(" - {}*{var}", num(-c));
                        } else {
                            t += &format!(" + {}*{var}", num(*c));
                        }
                    }
                    format!("{t} <= {}", num(*b))
                })
                .collect();
            format!("polytope({})", rows.join(", "))
        }
    }
}

fn interval(i: &Interval) -> String {
    format!(
        "{}{}, {}{}",
        if i.lo_open { "(" } else { "[" },
        num(i.lo),
        num(i.hi),
        if i.hi_open { ")" } else { "]" }
    )
}

struct Printer<'m> {
    m: &'m Mission,
}

impl Printer<'_> {
    fn drone(&self, d: usize) -> &str {
        self.m.drones.get(d).map_or("?", |d| d.name.as_str())
    }

    fn signal(&self, s: &Signal) -> String {
        let (f, a) = match s.kind {
            SignalKind::Pos(a) => ("", a),
            SignalKind::Vel(a) => ("v", a),
        };
        format!("{}.{f}{}", self.drone(s.drone), ["x", "y", "z"][a as usize])
    }

    fn pred(&self, p: &Predicate) -> String {
        match p {
            Predicate::In { drone, region } => match &region.name {
                Some(n) => format!("{} in {n}", self.drone(*drone)),
                None => format!("{} in {}", self.drone(*drone), shape_text(&region.shape)),
            },
            Predicate::Affine(a) => {
                let mut t = String::new();
                for (s, c) in &a.terms {
                    let sig = self.signal(s);
                    let mag = c.abs();
                    let term = if mag == 1.0 { sig } else { format!("{}*{sig}", num(mag)) };
                    if t.is_empty() {
                        t = if *c < 0.0 { format!("-{term}") } else { term };
                    } else {
                        t += if *c < 0.0 { " - " } else { " + " };
                        t += &term;
                    }
                }
                format!("{t} >= {}", num(-a.constant))
            }
            Predicate::Dist {
                drone,
                target,
                op,
                bound,
            } => {
                let tgt = match target {
                    DistTarget::Drone(e) => self.drone(*e).to_string(),
                    DistTarget::Point(p) => point(*p),
                };
                let op = match op {
                    DistOp::AtLeast => ">=",
                    DistOp::AtMost => "<=",
                };
                format!("dist({}, {tgt}) {op} {}", self.drone(*drone), num(*bound))
            }
        }
    }

    /// Appends the one-line form of `f` to `out`, compound operands parenthesised. Gives up
    /// (false, `out` cut anywhere) once `out` is longer than `end` bytes: [`Printer::block`]
    /// only asks whether a line fits, and writing all of a large formula at every level of its
    /// tree made printing quadratic (1 M instructions of a multi-mission `stlc plan`, which
    /// prints the mission for its hash).
    fn inline_into(&self, f: &Formula, out: &mut String, end: usize) -> bool {
        match &f.kind {
            FormulaKind::True => out.push_str("true"),
            FormulaKind::False => out.push_str("false"),
            FormulaKind::Pred(p) => out.push_str(&self.pred(p)),
            FormulaKind::Not(a) => {
                out.push('!');
                if !self.operand(a, out, end) {
                    return false;
                }
            }
            FormulaKind::And(v) | FormulaKind::Or(v) => {
                let op = if matches!(f.kind, FormulaKind::And(_)) {
                    " && "
                } else {
                    " || "
                };
                for (k, c) in v.iter().enumerate() {
                    if k > 0 {
                        out.push_str(op);
                    }
                    if !self.operand(c, out, end) {
                        return false;
                    }
                }
            }
            FormulaKind::Implies(a, b) => {
                if !self.operand(a, out, end) {
                    return false;
                }
                out.push_str(" -> ");
                if !self.operand(b, out, end) {
                    return false;
                }
            }
            FormulaKind::Always(i, a) | FormulaKind::Eventually(i, a) => {
                out.push_str(if matches!(f.kind, FormulaKind::Always(..)) {
                    "always"
                } else {
                    "eventually"
                });
                out.push_str(&interval(i));
                out.push(' ');
                if !self.operand(a, out, end) {
                    return false;
                }
            }
            FormulaKind::Until(i, a, b) => {
                if !self.operand(a, out, end) {
                    return false;
                }
                out.push_str(" until");
                out.push_str(&interval(i));
                out.push(' ');
                if !self.operand(b, out, end) {
                    return false;
                }
            }
        }
        out.len() <= end
    }

    /// An operand of [`Printer::inline_into`], in parentheses when compound.
    fn operand(&self, f: &Formula, out: &mut String, end: usize) -> bool {
        let wrap = matches!(
            f.kind,
            FormulaKind::And(_)
                | FormulaKind::Or(_)
                | FormulaKind::Implies(..)
                | FormulaKind::Until(..)
                | FormulaKind::Pred(_)
        );
        if wrap {
            out.push('(');
        }
        if !self.inline_into(f, out, end) {
            return false;
        }
        if wrap {
            out.push(')');
        }
        out.len() <= end
    }

    fn block(&self, f: &Formula, indent: usize, out: &mut String) {
        // The one-line form when it fits in 96 columns with the indent.
        let start = out.len();
        if indent <= 96 && self.inline_into(f, out, start + 96 - indent) {
            return;
        }
        out.truncate(start);
        let pad = " ".repeat(indent + 2);
        match &f.kind {
            FormulaKind::And(v) | FormulaKind::Or(v) => {
                out.push_str(if matches!(f.kind, FormulaKind::And(_)) {
                    "and(\n"
                } else {
                    "or(\n"
                });
                for c in v {
                    out.push_str(&pad);
                    self.block(c, indent + 2, out);
                    out.push_str(",\n");
                }
                out.push_str(&" ".repeat(indent));
                out.push(')');
            }
            FormulaKind::Always(i, a) | FormulaKind::Eventually(i, a) => {
                let op = if matches!(f.kind, FormulaKind::Always(..)) {
                    "always"
                } else {
                    "eventually"
                };
                let _ = write!(out, "{op}{} ", interval(i));
                self.block(a, indent, out);
            }
            FormulaKind::Not(a) => {
                out.push_str("!(");
                self.block(a, indent, out);
                out.push(')');
            }
            FormulaKind::Implies(a, b) | FormulaKind::Until(_, a, b) => {
                let op = match &f.kind {
                    FormulaKind::Until(i, ..) => format!("until{}", interval(i)),
                    _ => "->".into(),
                };
                out.push_str("(\n");
                out.push_str(&pad);
                self.block(a, indent + 2, out);
                let _ = write!(out, "\n{pad}{op}\n{pad}");
                self.block(b, indent + 2, out);
                let _ = write!(out, "\n{})", " ".repeat(indent));
            }
            _ => {
                self.inline_into(f, out, usize::MAX);
            }
        }
    }
}

/// The elaborated mission as text: declarations, drones, plan and the explicit formula.
pub fn print_mission(m: &Mission) -> String {
    let p = Printer { m };
    let mut out = String::new();
    let _ = writeln!(out, "mission {}", m.name);
    for param in &m.params {
        let v = match param.value {
            Value::Int(i) => i.to_string(),
            Value::Real(v, d) => format!("{} {}", num(v), d.unit()).trim_end().to_string(),
            Value::Bool(b) => b.to_string(),
        };
        let _ = writeln!(
            out,
            "param {} = {v}{}",
            param.name,
            if param.overridden { "  // --set" } else { "" }
        );
    }
    let _ = writeln!(out, "world {}", shape_text(&Shape::Box(m.world)));
    for r in &m.regions {
        let _ = writeln!(out, "region {} = {}", r.name, shape_text(&r.shape));
    }
    for set in &m.region_sets {
        let (kw, open, close) = if set.set {
            ("regions", '{', '}')
        } else {
            ("region", '[', ']')
        };
        let _ = writeln!(out, "{kw} {} = {open}{}{close}", set.name, set.members.join(", "));
    }
    for f in &m.fleets {
        let d = &m.drones[f.first];
        let members: Vec<&str> = m.drones[f.first..f.first + f.count]
            .iter()
            .map(|d| d.name.as_str())
            .collect();
        let mut extra = String::new();
        if let Some(s) = d.speed {
            let _ = write!(extra, "  speed <= {} m/s", num(s));
        }
        if let Some(a) = d.accel {
            let _ = write!(extra, "  accel <= {} m/s^2", num(a));
        }
        if let Some(h) = d.altitude {
            let _ = write!(extra, "  altitude = {} m", num(h));
        }
        let _ = writeln!(
            out,
            "fleet {} = {{{}}}  vmax = {} m/s  amax = {} m/s^2{extra}",
            f.name,
            members.join(", "),
            axes(d.vmax),
            axes(d.amax)
        );
    }
    if let Some(o) = &m.objective {
        match o.weight {
            Some(w) => {
                let _ = writeln!(out, "minimize {} * {}", num(w), o.cost.as_str());
            }
            None => {
                let _ = writeln!(out, "minimize {}", o.cost.as_str());
            }
        }
    }
    let pl = &m.plan;
    let k = pl.smoothing.k.map_or("auto".to_string(), num);
    let _ = writeln!(
        out,
        "plan {{ horizon = {}  waypoint_period = {} s  sample_period = {} s  motion = {}  smoothing = {}(k: {k}){}{} }}",
        if pl.horizon.is_nan() {
            "auto".to_string()
        } else {
            format!("{} s", num(pl.horizon))
        },
        num(pl.waypoint_period),
        num(pl.sample_period),
        pl.motion.as_str(),
        match pl.smoothing.kind {
            SmoothingKind::Sound => "sound",
            SmoothingKind::LogSumExp => "lse",
        },
        if pl.terminal_velocity_zero {
            "  terminal_velocity = zero"
        } else {
            ""
        },
        match pl.guarantee {
            Guarantee::Continuous => "",
            Guarantee::Samples => "  guarantee = samples",
        }
    );
    for h in &m.hints {
        out.push_str("via ");
        p.block(h, 2, &mut out);
        out.push('\n');
    }
    out.push_str("spec =\n  ");
    p.block(&m.spec, 2, &mut out);
    out.push('\n');
    out
}
