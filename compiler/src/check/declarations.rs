//! Declarations: `let`, `region`, `fleet`, `group` and `def`, and the world.
//!
//! Declarations are order-independent: each is evaluated on first use and memoised, with cycle
//! detection (`cyclic-definition`). Fleets are declared before anything else is evaluated,
//! because quantifiers and drone names need the full drone list; this module owns the fleet
//! rules (size, `vmax`/`amax`/`start`, the [`MAX_DRONES`] limit), the rule that regions
//! overlap the world, and the warning for declarations the specification never reaches.

use super::context::{Checker, Env};
use super::formula::{Aabb, Drone, Fleet, Shape};
use super::geometry::{Room, room};
use super::units::Dimension;
use super::value::{RegionSet, TemplateRef, Val, describe};
use crate::diag::{Code, Diagnostic, closest_name};
use crate::source::Span;
use crate::syntax::ast::{self, ItemKind};

/// The largest fleet (and fleet total) the compiler accepts; larger missions are rejected
/// before any expansion so that `--set D=100000` cannot hang the compiler.
pub(crate) const MAX_DRONES: usize = 1024;

fn item_name(it: &ast::Item) -> Option<&str> {
    match &it.kind {
        ItemKind::Param { name, .. }
        | ItemKind::Let { name, .. }
        | ItemKind::Region { name, .. }
        | ItemKind::Regions { name, .. }
        | ItemKind::Fleet { name, .. }
        | ItemKind::Group { name, .. }
        | ItemKind::Def { name, .. } => Some(&name.name),
        _ => None,
    }
}

impl Checker<'_> {
    /// The value of declaration `item` of `module`, evaluated on first use and memoised.
    pub(super) fn global_value(&mut self, module: usize, item: usize) -> Val {
        if let Some(v) = self.values.get(&(module, item)) {
            return v.clone();
        }
        let ast = self.modules[module].ast.clone();
        let it = &ast.items[item];
        if self.in_progress.contains(&(module, item)) {
            let name = item_name(it).unwrap_or("?");
            return self.err(
                Diagnostic::error(
                    Code::CyclicDefinition,
                    format!("`{name}` is defined in terms of itself"),
                )
                .primary(it.span, "this definition refers back to itself")
                .help("break the cycle by writing one of the values directly"),
            );
        }
        self.in_progress.insert((module, item));
        let env = Env::top(module);
        let v = match &it.kind {
            ItemKind::Param { .. } => self.eval_param(module, it),
            ItemKind::Let { value, .. } => self.eval(&env, value),
            ItemKind::Region { name, shape } => match self.eval(&env, shape) {
                Val::Region(mut r) => {
                    r.name = Some(name.name.clone());
                    Val::Region(r)
                }
                Val::Regions(set) => self.declared_set(&name.name, set, shape.span),
                Val::List(items) if items.is_empty() => self.declared_set(
                    &name.name,
                    RegionSet {
                        members: vec![],
                        set: false,
                    },
                    shape.span,
                ),
                Val::Error => Val::Error,
                other => self.err(
                    Diagnostic::error(
                        Code::WrongType,
                        format!("a region must be a shape, found {}", other.type_name()),
                    )
                    .primary(
                        shape.span,
                        "expected `box(...)`, `ball(...)`, `cylinder(...)`, `prism(...)`, `polytope(...)` or an array `[...]` of them",
                    ),
                ),
            },
            ItemKind::Regions { name, members } => {
                let v = self.eval(&env, members);
                match v {
                    Val::Region(_) => self.err(
                        Diagnostic::error(Code::WrongType, format!("`regions {}` is one region", name.name))
                            .primary(members.span, "a single region")
                            .help(format!(
                                "declare one region with `region {} = ...`, or list several: `{{a, b}}`",
                                name.name
                            )),
                    ),
                    v => match self.as_region_set(v, members.span, "`regions`") {
                        Some(set) => self.declared_set(&name.name, set, members.span),
                        None => Val::Error,
                    },
                }
            }
            ItemKind::Fleet { .. } => match self.fleet_of_item.get(&item) {
                Some(&f) if module == 0 => {
                    let fl = &self.fleets[f];
                    // A fleet declared without a size is one drone, usable as `solo.x`.
                    if fl.indexed {
                        Val::Group((fl.first..fl.first + fl.count).collect())
                    } else {
                        Val::Drone(fl.first)
                    }
                }
                // The declaration itself was already reported.
                None if module == 0 => Val::Error,
                _ => self.err(
                    Diagnostic::error(Code::MisplacedItem, "fleets can only be declared in the mission file")
                        .primary(it.span, "not allowed in a library module"),
                ),
            },
            ItemKind::Group { members, .. } => match self.eval(&env, members) {
                Val::Group(g) => Val::Group(g),
                Val::Drone(d) => Val::Group(vec![d]),
                Val::Error => Val::Error,
                other => self.err(
                    Diagnostic::error(
                        Code::WrongType,
                        format!("a group is made of fleets and drones, found {}", other.type_name()),
                    )
                    .primary(members.span, "expected e.g. `couriers + scouts`"),
                ),
            },
            ItemKind::Def { .. } => Val::Template(TemplateRef { module, item }),
            _ => Val::Error,
        };
        self.in_progress.remove(&(module, item));
        self.values.insert((module, item), v.clone());
        v
    }

    /// Adds the drones of a `fleet` item, after checking its size and properties.
    pub(super) fn declare_fleet(&mut self, module: usize, item: usize) {
        let ast = self.modules[module].ast.clone();
        let it = &ast.items[item];
        let ItemKind::Fleet { name, size, props } = &it.kind else {
            return;
        };
        let env = Env::top(module);
        let count = match size {
            None => Some(1),
            Some(e) => match self.eval(&env, e) {
                Val::Num {
                    v,
                    dim: None,
                    int: true,
                } => {
                    if v < 1.0 {
                        self.diags.push(
                            Diagnostic::error(Code::EmptyFleet, format!("fleet `{}` has {} drones", name.name, v))
                                .primary(e.span, "a fleet needs at least one drone")
                                .help("check the parameter the size is computed from"),
                        );
                        None
                    } else if v as usize + self.drones.len() > MAX_DRONES {
                        self.diags.push(
                            Diagnostic::error(Code::FleetTooLarge, format!("fleet `{}` has {} drones", name.name, v))
                                .primary(e.span, format!("stlc plans at most {MAX_DRONES} drones in one mission"))
                                .help("split the mission, or lower the fleet size"),
                        );
                        None
                    } else {
                        Some(v as usize)
                    }
                }
                Val::Error => None,
                other => {
                    self.err(
                        Diagnostic::error(
                            Code::WrongType,
                            format!("a fleet size must be a whole number, found {}", describe(&other)),
                        )
                        .primary(e.span, "expected an integer")
                        .help("fleet sizes are integers, e.g. `fleet drones[D]` with `param D: int = 4`"),
                    );
                    None
                }
            },
        };
        let mut vmax = None;
        let mut amax = None;
        let mut start = None;
        let mut speed = None;
        let mut accel = None;
        let mut altitude: Option<(f64, Span)> = None;
        const PROPS: [&str; 6] = ["vmax", "amax", "start", "speed", "accel", "altitude"];
        let mut start_span = None;
        for p in props {
            let name = p.name.name.as_str();
            let is_bound = matches!(name, "speed" | "accel");
            if PROPS.contains(&name) && p.at_most != is_bound {
                let (written, wanted) = if p.at_most { ("<=", "=") } else { ("=", "<=") };
                self.diags.push(
                    Diagnostic::error(
                        Code::PropertyRelation,
                        format!("`{name}` is written with `{wanted}`, not `{written}`"),
                    )
                    .primary(p.span, format!("expected `{name} {wanted} ...`"))
                    .help(if is_bound {
                        "`speed` and `accel` are Euclidean bounds: `speed <= 1 m/s`, `accel <= 2 m/s^2`"
                    } else {
                        "only the Euclidean bounds `speed` and `accel` take `<=`; other properties are set with `=`"
                    }),
                );
                continue;
            }
            match name {
                "vmax" => vmax = self.per_axis(&env, &p.value, Dimension::SPEED, "vmax"),
                "amax" => amax = self.per_axis(&env, &p.value, Dimension::ACCELERATION, "amax"),
                "speed" => speed = self.norm_bound(&env, &p.value, Dimension::SPEED, "speed"),
                "accel" => accel = self.norm_bound(&env, &p.value, Dimension::ACCELERATION, "accel"),
                "altitude" => {
                    let v = self.eval(&env, &p.value);
                    altitude = match v {
                        Val::Num { v, dim, .. } if dim.is_none() || dim == Some(Dimension::LENGTH) => {
                            Some((v, p.value.span))
                        }
                        Val::Error => None,
                        other => {
                            self.diags.push(
                                Diagnostic::error(
                                    Code::UnitMismatch,
                                    format!("`altitude` must be a length, found {}", other.type_name()),
                                )
                                .primary(p.value.span, "expected a length")
                                .help("write e.g. `altitude = 1 m`"),
                            );
                            None
                        }
                    };
                }
                "start" => {
                    let v = self.eval(&env, &p.value);
                    start = self.as_point(v, p.value.span, "a start position");
                    start_span = Some(p.value.span);
                    if start.is_some() && count != Some(1) {
                        self.diags.push(
                            Diagnostic::error(Code::WrongType, "`start` is only allowed on a fleet of one drone")
                                .primary(p.span, "this fleet has several drones")
                                .help("starts of larger fleets come at plan time: `stlc plan --starts FILE`"),
                        );
                    }
                }
                other => {
                    let mut d = Diagnostic::error(Code::UnknownProperty, format!("fleets have no property `{other}`"))
                        .primary(p.name.span, "unknown property");
                    if let Some(c) = closest_name(other, PROPS) {
                        d = d.help(format!("did you mean `{c}`?"));
                    }
                    self.diags
                        .push(d.note("fleet properties are: vmax, amax, start, speed, accel, altitude"));
                }
            }
        }
        if let (Some((h, span)), Some(s)) = (altitude, start)
            && (s[2] - h).abs() > 1e-9 * h.abs().max(1.0)
        {
            self.diags.push(
                Diagnostic::error(
                    Code::InvalidAltitude,
                    format!("the start is at z = {} m, off the fleet's altitude {h} m", s[2]),
                )
                .primary(span, "the fleet flies at this altitude")
                .help("start a planar drone at its altitude"),
            );
            altitude = None;
        }
        for (prop, val, example) in [("vmax", &vmax, "vmax = 1 m/s"), ("amax", &amax, "amax = 2 m/s^2")] {
            if val.is_none() && !props.iter().any(|p| p.name.name == prop) {
                self.diags.push(
                    Diagnostic::error(
                        Code::MissingProperty,
                        format!("fleet `{}` does not declare `{prop}`", name.name),
                    )
                    .primary(name.span, format!("`{prop}` missing"))
                    .help(format!(
                        "add `{example}` inside the braces: the per-axis bound the planner guarantees"
                    )),
                );
            }
        }
        let (Some(count), Some(vmax), Some(amax)) = (count, vmax, amax) else {
            return;
        };
        let fleet = self.fleets.len();
        let first = self.drones.len();
        if let Some((h, span)) = altitude {
            self.altitudes.push((fleet, h, span));
        }
        if let (Some(span), Some(_)) = (start_span, start) {
            self.start_spans.insert(first, span);
        }
        for i in 0..count {
            let dname = if size.is_some() {
                format!("{}[{i}]", name.name)
            } else {
                name.name.clone()
            };
            self.drones.push(Drone {
                name: dname,
                fleet,
                vmax,
                amax,
                start,
                speed,
                accel,
                altitude: altitude.map(|a| a.0),
            });
        }
        self.fleets.push(Fleet {
            name: name.name.clone(),
            first,
            count,
            indexed: size.is_some(),
            span: it.span,
        });
        self.fleet_of_item.insert(item, fleet);
    }

    /// A Euclidean bound: one positive scalar in `dim`.
    fn norm_bound(&mut self, env: &Env, e: &ast::Expr, dim: Dimension, what: &str) -> Option<f64> {
        match self.eval(env, e) {
            Val::Num { v, dim: d, .. } if d.is_none() || d == Some(dim) => {
                if v > 0.0 && v.is_finite() {
                    Some(v)
                } else {
                    self.diags.push(
                        Diagnostic::error(Code::InvalidBound, format!("`{what}` must be positive, found {v}"))
                            .primary(e.span, "not a positive bound")
                            .help("a Euclidean bound limits the norm of the vector: one positive number"),
                    );
                    None
                }
            }
            Val::Error => None,
            other => {
                self.diags.push(
                    Diagnostic::error(
                        Code::UnitMismatch,
                        format!("`{what}` must be {dim}, found {}", other.type_name()),
                    )
                    .primary(e.span, format!("expected {dim}"))
                    .help(if dim == Dimension::SPEED {
                        "write e.g. `speed <= 1 m/s` (one number: the bound on the norm of the velocity)"
                    } else {
                        "write e.g. `accel <= 2 m/s^2` (one number: the bound on the norm of the acceleration)"
                    }),
                );
                None
            }
        }
    }

    /// A per-axis bound: a positive scalar for all axes or a 3-tuple.
    fn per_axis(&mut self, env: &Env, e: &ast::Expr, dim: Dimension, what: &str) -> Option<[f64; 3]> {
        let v = self.eval(env, e);
        let items = match v {
            Val::Tuple(items) if items.len() == 3 => items,
            Val::Error => return None,
            other => vec![other.clone(), other.clone(), other],
        };
        let mut out = [0.0; 3];
        for (a, item) in items.into_iter().enumerate() {
            match item {
                Val::Num { v, dim: d, .. } if d.is_none() || d == Some(dim) => {
                    if !(v > 0.0 && v.is_finite()) {
                        self.diags.push(
                            Diagnostic::error(Code::InvalidBound, format!("`{what}` must be positive, found {v}"))
                                .primary(e.span, "not a positive bound")
                                .help("bounds are magnitudes, applied in both directions of each axis"),
                        );
                        return None;
                    }
                    out[a] = v;
                }
                Val::Error => return None,
                other => {
                    self.diags.push(
                        Diagnostic::error(
                            Code::UnitMismatch,
                            format!("`{what}` must be {}, found {}", dim, other.type_name()),
                        )
                        .primary(e.span, format!("expected {dim}"))
                        .help(if dim == Dimension::SPEED {
                            "write e.g. `vmax = 1 m/s`"
                        } else {
                            "write e.g. `amax = 2 m/s^2`"
                        }),
                    );
                    return None;
                }
            }
        }
        Some(out)
    }

    /// A region must have an interior point inside the world box (one unbounded in z: in x
    /// and y): polytopes whose half-spaces exclude each other are `empty-region`, regions that
    /// only touch the world or miss it are `region-outside-world`.
    pub(super) fn check_region_in_world(&mut self, shape: &Shape, world: &Aabb, span: Span, world_span: Span) {
        match room(shape, world) {
            Room::Inside => {}
            Room::Empty => self.diags.push(
                Diagnostic::error(Code::EmptyRegion, "this polytope is empty")
                    .primary(span, "its half-spaces have no interior point in common")
                    .help("check the directions of the inequalities"),
            ),
            Room::Outside => self.diags.push(
                Diagnostic::error(Code::RegionOutsideWorld, "this region lies outside the world")
                    .primary(span, "no point of it is inside the world box")
                    .secondary(world_span, "the world")
                    .help("move the region, or enlarge the world"),
            ),
        }
    }

    /// Declarations the specification never reaches are usually mistakes (a misspelt use
    /// resolves elsewhere, or a constraint was forgotten).
    pub(super) fn warn_unused(&mut self, main: usize) {
        let ast = self.modules[main].ast.clone();
        for (i, item) in ast.items.iter().enumerate() {
            if self.used.contains(&i) {
                continue;
            }
            let (what, name) = match &item.kind {
                ItemKind::Param { name, .. } => ("parameter", name),
                ItemKind::Let { name, .. } => ("constant", name),
                ItemKind::Region { name, .. } => ("region", name),
                ItemKind::Regions { name, .. } => ("region set", name),
                ItemKind::Group { name, .. } => ("group", name),
                ItemKind::Def { name, .. } => ("template", name),
                ItemKind::Fleet { name, .. } => {
                    self.diags.push(
                        Diagnostic::warning(
                            Code::UnusedDeclaration,
                            format!("fleet `{}` is not mentioned by the spec", name.name),
                        )
                        .primary(name.span, "its drones are planned without any constraint")
                        .help("quantify over it (`forall d in ...`) or remove it"),
                    );
                    continue;
                }
                _ => continue,
            };
            self.diags.push(
                Diagnostic::warning(Code::UnusedDeclaration, format!("{what} `{}` is never used", name.name))
                    .primary(name.span, "declared here")
                    .help("remove it, or refer to it where it was meant to be used"),
            );
        }
    }
}
