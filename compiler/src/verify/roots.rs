//! Certified sign of a polynomial on an interval: root isolation by Bernstein subdivision.
//!
//! On each subinterval the Bernstein coefficients (with interval coefficients, so rounding is
//! accounted for) either all exceed zero — the polynomial is positive on the closed
//! subinterval — or all fall below zero, or the subinterval is split in two by de Casteljau.
//! Subdivision stops at a width of `tolerance` or where the polynomial is certainly within
//! `flat` of zero; such cells are reported as [`Sign::Unknown`]. Every root lies in an unknown
//! cell, and every unknown cell is narrower than the tolerance unless the polynomial is flat
//! there (robustness indistinguishable from zero, which the semantics treats as inconclusive).

use super::interval::Iv;
use super::poly::{IPoly, split_half};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Sign {
    Pos,
    Neg,
    Unknown,
}

/// A closed interval of local time on which the polynomial has a certified sign.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SignCell {
    pub(crate) lo: f64,
    pub(crate) hi: f64,
    pub(crate) sign: Sign,
}

/// Subdivision never goes deeper than this (2⁻⁶⁰ of the interval).
const MAX_DEPTH: u32 = 60;

/// Sign cells covering [0, duration] of `p` (in local time), adjacent cells of one sign
/// merged. Cell ends are dyadic fractions of `duration` rounded outward for unknown cells and
/// inward for signed ones, so each statement holds on the real interval it names.
pub(crate) fn sign_cells(p: &IPoly, duration: f64, tolerance: f64, flat: f64) -> Vec<SignCell> {
    let b = p.reparam(Iv::ZERO, Iv::point(duration)).bernstein();
    let depth_limit = ((duration / tolerance).log2().ceil().max(1.0) as u32).min(MAX_DEPTH);
    let mut raw: Vec<(f64, f64, Sign)> = Vec::new();
    subdivide(&b, 0.0, 1.0, 0, depth_limit, flat, &mut raw);
    let mut out: Vec<SignCell> = Vec::with_capacity(raw.len());
    for (u0, u1, sign) in raw {
        // Map u ∈ [0, 1] to τ = u·duration; the product rounds, so move each end by one ulp
        // the safe way (outward for unknown cells, inward for signed ones).
        let (a, b) = (u0 * duration, u1 * duration);
        let (lo, hi) = match sign {
            Sign::Unknown => (
                if u0 == 0.0 { 0.0 } else { a.next_down() },
                if u1 == 1.0 { duration } else { b.next_up() },
            ),
            _ => (
                if u0 == 0.0 { 0.0 } else { a.next_up() },
                if u1 == 1.0 { duration } else { b.next_down() },
            ),
        };
        match out.last_mut() {
            Some(c) if c.sign == sign => c.hi = hi,
            _ => out.push(SignCell { lo, hi, sign }),
        }
    }
    // Signed cells shrank by an ulp: let an adjacent unknown cell cover the gap.
    for i in 1..out.len() {
        if out[i].lo > out[i - 1].hi {
            if out[i].sign == Sign::Unknown {
                out[i].lo = out[i - 1].hi;
            } else if out[i - 1].sign == Sign::Unknown {
                out[i - 1].hi = out[i].lo;
            }
        }
    }
    out
}

fn subdivide(b: &[Iv], u0: f64, u1: f64, depth: u32, limit: u32, flat: f64, out: &mut Vec<(f64, f64, Sign)>) {
    if b.iter().all(|c| c.is_pos()) {
        out.push((u0, u1, Sign::Pos));
        return;
    }
    if b.iter().all(|c| c.is_neg()) {
        out.push((u0, u1, Sign::Neg));
        return;
    }
    let is_flat = b.iter().all(|c| c.lo >= -flat && c.hi <= flat);
    if depth >= limit || is_flat || !b.iter().all(|c| c.is_finite()) {
        out.push((u0, u1, Sign::Unknown));
        return;
    }
    let mid = 0.5 * (u0 + u1);
    let (l, r) = split_half(b);
    subdivide(&l, u0, mid, depth + 1, limit, flat, out);
    subdivide(&r, mid, u1, depth + 1, limit, flat, out);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_of_a_cubic_are_isolated_to_the_tolerance() {
        // (x − 0.2)(x − 0.5)(x − 0.9) = x³ − 1.6x² + 0.73x − 0.09 on [0, 1].
        let p = IPoly::from_f64(&[-0.09, 0.73, -1.6, 1.0]);
        let cells = sign_cells(&p, 1.0, 1e-12, 0.0);
        let signs: Vec<Sign> = cells.iter().map(|c| c.sign).collect();
        use Sign::*;
        assert_eq!(signs, vec![Neg, Unknown, Pos, Unknown, Neg, Unknown, Pos]);
        for (cell, root) in [(cells[1], 0.2), (cells[3], 0.5), (cells[5], 0.9)] {
            assert!(cell.lo <= root && root <= cell.hi, "{cell:?}");
            assert!(cell.hi - cell.lo < 1e-11, "{cell:?}");
        }
        assert_eq!(cells[0].lo, 0.0);
        assert_eq!(cells.last().unwrap().hi, 1.0);
        for w in cells.windows(2) {
            assert!(w[0].hi >= w[1].lo, "gap between {:?} and {:?}", w[0], w[1]);
        }
    }

    #[test]
    fn longer_durations_scale_local_time() {
        // 4 − τ² on [0, 3]: root at 2.
        let p = IPoly::from_f64(&[4.0, 0.0, -1.0]);
        let cells = sign_cells(&p, 3.0, 1e-12, 0.0);
        assert_eq!(cells.len(), 3);
        assert!(cells[1].lo <= 2.0 && 2.0 <= cells[1].hi && cells[1].hi - cells[1].lo < 3e-12);
    }

    #[test]
    fn a_double_root_is_unknown_and_the_zero_polynomial_is_flat() {
        // (τ − 0.5)² touches zero: a tiny unknown cell, positive elsewhere.
        let p = IPoly::from_f64(&[0.25, -1.0, 1.0]);
        let cells = sign_cells(&p, 1.0, 1e-12, 1e-15);
        assert_eq!(cells.iter().filter(|c| c.sign == Sign::Unknown).count(), 1);
        let u = cells.iter().find(|c| c.sign == Sign::Unknown).unwrap();
        assert!(u.lo <= 0.5 && 0.5 <= u.hi && u.hi - u.lo < 1e-6);
        let zero = IPoly::from_f64(&[0.0]);
        let cells = sign_cells(&zero, 1.0, 1e-12, 1e-12);
        assert_eq!(
            cells,
            vec![SignCell {
                lo: 0.0,
                hi: 1.0,
                sign: Sign::Unknown
            }]
        );
    }
}
