//! Units and dimensions.
//!
//! Values carry a dimension as exponents of length and time, so products and quotients of
//! units work out (`m / s` is a speed, `s * m/s` a length). A number written without a unit is
//! *unit-polymorphic*: it takes the dimension its context expects, which is what lets
//! `box(x: [-2, 2])` mean metres and `always[0, 5]` mean seconds.

use super::formula::Dim;
use std::fmt;

/// Length and time exponents: m^length · s^time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) struct Dimension {
    pub(crate) length: i8,
    pub(crate) time: i8,
}

impl Dimension {
    pub(crate) const NONE: Dimension = Dimension { length: 0, time: 0 };
    pub(crate) const TIME: Dimension = Dimension { length: 0, time: 1 };
    pub(crate) const LENGTH: Dimension = Dimension { length: 1, time: 0 };
    pub(crate) const SPEED: Dimension = Dimension { length: 1, time: -1 };
    pub(crate) const ACCELERATION: Dimension = Dimension { length: 1, time: -2 };

    pub(crate) fn times(self, o: Dimension) -> Dimension {
        Dimension {
            length: self.length.saturating_add(o.length),
            time: self.time.saturating_add(o.time),
        }
    }
    pub(crate) fn per(self, o: Dimension) -> Dimension {
        Dimension {
            length: self.length.saturating_sub(o.length),
            time: self.time.saturating_sub(o.time),
        }
    }
    /// The named dimension, if this is one the language knows.
    pub(crate) fn known(self) -> Option<Dim> {
        Some(match self {
            Dimension::NONE => Dim::Dimensionless,
            Dimension::TIME => Dim::Time,
            Dimension::LENGTH => Dim::Length,
            Dimension::SPEED => Dim::Speed,
            Dimension::ACCELERATION => Dim::Acceleration,
            _ => return None,
        })
    }
}

impl fmt::Display for Dimension {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(d) = self.known() {
            return match d {
                Dim::Dimensionless => write!(f, "dimensionless"),
                _ => write!(f, "{} ({})", d.name(), d.unit()),
            };
        }
        let part = |name: &str, e: i8| match e {
            0 => String::new(),
            1 => name.to_string(),
            e => format!("{name}^{e}"),
        };
        write!(f, "{}", [part("m", self.length), part("s", self.time)].join(" ").trim())
    }
}

/// Scale to SI of a simple unit name, and its dimension.
fn simple_unit(name: &str) -> Option<(f64, Dimension)> {
    Some(match name {
        "s" => (1.0, Dimension::TIME),
        "ms" => (1e-3, Dimension::TIME),
        "min" => (60.0, Dimension::TIME),
        "m" => (1.0, Dimension::LENGTH),
        "cm" => (1e-2, Dimension::LENGTH),
        "mm" => (1e-3, Dimension::LENGTH),
        "km" => (1e3, Dimension::LENGTH),
        _ => return None,
    })
}

/// The units a number may carry, for messages.
pub(crate) const KNOWN_UNITS: &str = "s, ms, min, m, cm, mm, km, and quotients such as m/s and m/s^2";

/// Parses a unit as the lexer merged it (`m`, `m/s`, `m/s^2`): its SI scale and dimension.
pub(crate) fn parse_unit(text: &str) -> Option<(f64, Dimension)> {
    let (num, den) = match text.split_once('/') {
        Some((n, d)) => (n, Some(d)),
        None => (text, None),
    };
    let (scale, dim) = simple_unit(num.trim())?;
    let Some(den) = den else { return Some((scale, dim)) };
    let (base, power) = match den.split_once('^') {
        Some((b, p)) => (b.trim(), p.trim().parse::<i32>().ok()?),
        None => (den.trim(), 1),
    };
    if !(1..=4).contains(&power) {
        return None;
    }
    let (dscale, ddim) = simple_unit(base)?;
    let mut out_dim = dim;
    for _ in 0..power {
        out_dim = out_dim.per(ddim);
    }
    Some((scale / dscale.powi(power), out_dim))
}

/// The dimension of a sum or comparison: a unit-less operand adopts the other's unit;
/// `Err` when both have different units.
pub(super) fn unify_dim(a: Option<Dimension>, b: Option<Dimension>) -> Result<Option<Dimension>, ()> {
    match (a, b) {
        (None, x) | (x, None) => Ok(x),
        (Some(x), Some(y)) if x == y => Ok(Some(x)),
        _ => Err(()),
    }
}

/// The dimension of a product (`None` only when both operands are unit-less).
pub(super) fn mul_dim(a: Option<Dimension>, b: Option<Dimension>) -> Option<Dimension> {
    match (a, b) {
        (None, None) => None,
        (a, b) => Some(a.unwrap_or(Dimension::NONE).times(b.unwrap_or(Dimension::NONE))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_convert_to_si() {
        assert_eq!(parse_unit("ms"), Some((1e-3, Dimension::TIME)));
        assert_eq!(parse_unit("m/s"), Some((1.0, Dimension::SPEED)));
        assert_eq!(parse_unit("m/s^2"), Some((1.0, Dimension::ACCELERATION)));
        let (scale, dim) = parse_unit("cm/ms").unwrap();
        assert!((scale - 10.0).abs() < 1e-12);
        assert_eq!(dim, Dimension::SPEED);
        assert_eq!(parse_unit("furlong"), None);
        assert_eq!(parse_unit("m/s^9"), None);
    }

    #[test]
    fn dimensions_multiply() {
        assert_eq!(Dimension::SPEED.times(Dimension::TIME), Dimension::LENGTH);
        assert_eq!(
            Dimension::LENGTH.per(Dimension::TIME).per(Dimension::TIME),
            Dimension::ACCELERATION
        );
        assert_eq!(Dimension { length: 2, time: 0 }.to_string(), "m^2");
    }
}
