//! Parameters and `--set` overrides: the rule that a parameter has one value, its default or
//! the override, of its declared type.
//!
//! Overrides are checked against the mission's parameters before anything is evaluated
//! (`unknown-parameter`); an override's text is read as a number with an optional unit or a
//! bool and replaces the default (`invalid-override` when it cannot be read or does not fit the
//! declared type). The resulting values are reported in [`Mission::params`](super::formula::Mission::params).

use super::context::{Checker, Env, GlobalKind};
use super::formula::{Dim, ParamValue, Value};
use super::units::{Dimension, KNOWN_UNITS, parse_unit};
use super::value::Val;
use crate::diag::{Code, Diagnostic, closest_name};
use crate::syntax::ast::{self, ItemKind};

/// A parameter override from the command line or the library API: `--set NAME=VALUE`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Override {
    /// The parameter's name.
    pub name: String,
    /// The value as written, parsed like source text (`16`, `0.2 m`, `true`).
    pub value: String,
}

impl Override {
    /// Parses `NAME=VALUE`.
    pub fn parse(text: &str) -> Result<Override, String> {
        match text.split_once('=') {
            Some((n, v)) if !n.trim().is_empty() => Ok(Override {
                name: n.trim().to_string(),
                value: v.trim().to_string(),
            }),
            _ => Err(format!("expected NAME=VALUE, found `{text}`")),
        }
    }
}

#[derive(Clone, Copy)]
enum ParamType {
    Int,
    Real(Option<Dimension>),
    Bool,
}

impl ParamType {
    fn name(self) -> &'static str {
        match self {
            ParamType::Int => "int",
            ParamType::Bool => "bool",
            ParamType::Real(None) => "real",
            ParamType::Real(Some(d)) => match d.known() {
                Some(Dim::Time) => "time",
                Some(Dim::Length) => "length",
                Some(Dim::Speed) => "speed",
                Some(Dim::Acceleration) => "acceleration",
                _ => "real",
            },
        }
    }
}

fn param_type(name: &str) -> Option<ParamType> {
    Some(match name {
        "int" => ParamType::Int,
        "real" | "number" => ParamType::Real(None),
        "time" => ParamType::Real(Some(Dimension::TIME)),
        "length" => ParamType::Real(Some(Dimension::LENGTH)),
        "speed" => ParamType::Real(Some(Dimension::SPEED)),
        "acceleration" => ParamType::Real(Some(Dimension::ACCELERATION)),
        "bool" => ParamType::Bool,
        _ => return None,
    })
}

fn coerce_param(v: &Val, t: ParamType) -> Option<Val> {
    match (t, v) {
        (
            ParamType::Int,
            Val::Num {
                v,
                dim: None,
                int: true,
            },
        ) => Some(Val::Num {
            v: *v,
            dim: None,
            int: true,
        }),
        (ParamType::Real(None), Val::Num { v, dim: None, .. }) => Some(Val::Num {
            v: *v,
            dim: None,
            int: false,
        }),
        (ParamType::Real(Some(d)), Val::Num { v, dim, .. }) if dim.is_none() || *dim == Some(d) => Some(Val::Num {
            v: *v,
            dim: Some(d),
            int: false,
        }),
        (ParamType::Bool, Val::Bool(b)) => Some(Val::Bool(*b)),
        _ => None,
    }
}

/// Reads a `--set` value: a number with an optional unit, or `true`/`false`.
fn parse_override_value(text: &str) -> Option<Val> {
    let t = text.trim();
    match t {
        "true" => return Some(Val::Bool(true)),
        "false" => return Some(Val::Bool(false)),
        _ => {}
    }
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E')))
        .unwrap_or(t.len());
    // An exponent marker followed by a unit letter ("5em") is not a number; back off.
    let (mut num, mut unit) = t.split_at(split);
    while num.ends_with(['e', 'E']) {
        num = &t[..num.len() - 1];
        unit = &t[num.len()..];
    }
    let unit = unit.trim();
    let is_int = !num.contains(['.', 'e', 'E']);
    let v: f64 = num.parse().ok()?;
    if !v.is_finite() {
        return None;
    }
    if unit.is_empty() {
        if is_int && v.abs() < 9e15 {
            return Some(Val::Num {
                v,
                dim: None,
                int: true,
            });
        }
        return Some(Val::Num {
            v,
            dim: None,
            int: false,
        });
    }
    let (scale, dim) = parse_unit(unit)?;
    Some(Val::Num {
        v: v * scale,
        dim: Some(dim),
        int: false,
    })
}

impl Checker<'_> {
    /// Every override must name a parameter of the mission file.
    pub(super) fn check_overrides(&mut self, main: usize) {
        let params: Vec<String> = self.modules[main]
            .globals
            .iter()
            .filter(|(_, g)| g.kind == GlobalKind::Param)
            .map(|(n, _)| n.clone())
            .collect();
        for o in self.overrides.clone() {
            if !params.contains(&o.name) {
                let mut d = Diagnostic::error(
                    Code::UnknownParameter,
                    format!("`--set {}={}` names no parameter of this mission", o.name, o.value),
                );
                // A declaration of another kind under that name is what the user meant.
                let other = self.modules[main].globals.get(&o.name).map(|g| (g.kind, g.name_span));
                if let Some((kind, span)) = other {
                    let what = match kind {
                        GlobalKind::Let => "a `let` constant",
                        GlobalKind::Region => "a region",
                        GlobalKind::Regions => "a region set",
                        GlobalKind::Fleet => "a fleet",
                        GlobalKind::Group => "a group",
                        GlobalKind::Def => "a template",
                        GlobalKind::Param => unreachable!("parameters are accepted"),
                    };
                    d = d
                        .primary(span, format!("`{}` is {what}, not a `param`", o.name))
                        .note("only parameters can be set from the command line");
                    if kind == GlobalKind::Let {
                        d = d.help(format!(
                            "to make it settable, declare it `param {} = …` instead of `let`",
                            o.name
                        ));
                    }
                } else if let Some(c) = closest_name(&o.name, params.iter().map(String::as_str)) {
                    d = d.help(format!("did you mean `{c}`?"));
                }
                if params.is_empty() {
                    d = d.note("this mission declares no parameters");
                } else {
                    let mut sorted = params.clone();
                    sorted.sort();
                    d = d.note(format!("its parameters are: {}", sorted.join(", ")));
                }
                self.diags.push(d);
            }
        }
    }

    /// The mission file's parameters with their final values, for [`Mission::params`](super::formula::Mission::params).
    pub(super) fn param_values(&mut self, main: usize) -> Vec<ParamValue> {
        let ast = self.modules[main].ast.clone();
        let mut out = Vec::new();
        for (i, item) in ast.items.iter().enumerate() {
            let ItemKind::Param { name, .. } = &item.kind else {
                continue;
            };
            let value = match self.global_value(main, i) {
                Val::Num {
                    v,
                    int: true,
                    dim: None,
                } => Value::Int(v as i64),
                Val::Num { v, dim, .. } => Value::Real(v, dim.and_then(Dimension::known).unwrap_or(Dim::Dimensionless)),
                Val::Bool(b) => Value::Bool(b),
                _ => continue,
            };
            let overridden = self.overrides.iter().any(|o| o.name == name.name);
            out.push(ParamValue {
                name: name.name.clone(),
                value,
                overridden,
            });
        }
        out
    }

    /// A parameter's value: its override (module 0 only) or its default, checked against its
    /// declared type.
    pub(super) fn eval_param(&mut self, module: usize, item: &ast::Item) -> Val {
        let ItemKind::Param { name, ty, default } = &item.kind else {
            unreachable!()
        };
        let env = Env::top(module);
        let declared = ty.as_ref().map(|t| (param_type(&t.name), t));
        if let Some((None, t)) = &declared {
            return self.err(
                Diagnostic::error(Code::UnknownType, format!("unknown parameter type `{}`", t.name))
                    .primary(t.span, "not a type")
                    .help("parameter types are: int, real, time, length, speed, acceleration, bool"),
            );
        }
        let expected = declared.and_then(|(t, _)| t);
        let over = if module == 0 {
            self.overrides.iter().find(|o| o.name == name.name).cloned()
        } else {
            None
        };
        let (val, span) = match &over {
            Some(o) => {
                match parse_override_value(&o.value) {
                    Some(v) => (v, None),
                    None => {
                        return self.err(
                        Diagnostic::error(Code::InvalidOverride, format!("cannot read `{}` as a value for parameter `{}`", o.value, o.name))
                            .secondary(name.span, "parameter declared here")
                            .help(format!("write a number with an optional unit ({KNOWN_UNITS}), or true/false, e.g. `--set {}=4`", o.name)),
                    );
                    }
                }
            }
            None => (self.eval(&env, default), Some(default.span)),
        };
        if matches!(val, Val::Error) {
            return Val::Error;
        }
        let Some(expected) = expected else {
            return match val {
                Val::Num { .. } | Val::Bool(_) => val,
                other => self.err(
                    Diagnostic::error(
                        Code::WrongType,
                        format!("a parameter must be a number or a bool, found {}", other.type_name()),
                    )
                    .primary(span.unwrap_or(name.span), "not a number")
                    .help("use `let` for other values"),
                ),
            };
        };
        match coerce_param(&val, expected) {
            Some(v) => v,
            None => {
                let what = format!(
                    "parameter `{}` is declared `{}`, found {}",
                    name.name,
                    expected.name(),
                    val.type_name()
                );
                let mut d = Diagnostic::error(
                    if over.is_some() {
                        Code::InvalidOverride
                    } else {
                        Code::WrongType
                    },
                    what,
                );
                d = match span {
                    Some(s) => d
                        .primary(s, format!("expected {}", expected.name()))
                        .secondary(ty.as_ref().map_or(name.span, |t| t.span), "declared type"),
                    None => d.secondary(name.span, "parameter declared here"),
                };
                self.err(d)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn override_values_parse_with_units() {
        assert_eq!(
            parse_override_value("16"),
            Some(Val::Num {
                v: 16.0,
                dim: None,
                int: true
            })
        );
        assert_eq!(
            parse_override_value("0.2 m"),
            Some(Val::Num {
                v: 0.2,
                dim: Some(Dimension::LENGTH),
                int: false
            })
        );
        assert_eq!(
            parse_override_value("50ms"),
            Some(Val::Num {
                v: 0.05,
                dim: Some(Dimension::TIME),
                int: false
            })
        );
        assert_eq!(parse_override_value("true"), Some(Val::Bool(true)));
        assert_eq!(parse_override_value("abc"), None);
        assert_eq!(parse_override_value("1e999"), None);
        assert_eq!(parse_override_value("3 parsecs"), None);
    }
}
