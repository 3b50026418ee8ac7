//! Certified interval arithmetic on `f64`.
//!
//! Every operation rounds to nearest and then widens the result by one unit in the last place
//! on each side. A correctly rounded result lies within half an ulp of the exact one, so the
//! widened interval always contains the exact result of the operation on any points of the
//! operand intervals (inclusion monotonicity). That is all the verifier needs to turn
//! floating-point polynomial bounds into statements about the real polynomials of a plan.

use std::ops::{Add, Mul, Neg, Sub};

/// A closed interval `[lo, hi]` of reals, `lo ≤ hi`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Iv {
    pub(crate) lo: f64,
    pub(crate) hi: f64,
}

#[inline]
fn widen(lo: f64, hi: f64) -> Iv {
    Iv {
        lo: lo.next_down(),
        hi: hi.next_up(),
    }
}

impl Iv {
    pub(crate) const ZERO: Iv = Iv { lo: 0.0, hi: 0.0 };

    /// The exact point `x` (an `f64` is a real number; nothing to widen).
    #[inline]
    pub(crate) fn point(x: f64) -> Iv {
        Iv { lo: x, hi: x }
    }
    /// Certainly positive.
    #[inline]
    pub(crate) fn is_pos(self) -> bool {
        self.lo > 0.0
    }
    /// Certainly negative.
    #[inline]
    pub(crate) fn is_neg(self) -> bool {
        self.hi < 0.0
    }
    pub(crate) fn is_finite(self) -> bool {
        self.lo.is_finite() && self.hi.is_finite()
    }
    /// Multiplication by an exact power of two is exact (barring overflow and underflow,
    /// which the widening then covers).
    #[inline]
    pub(crate) fn scale(self, c: f64) -> Iv {
        let (a, b) = (self.lo * c, self.hi * c);
        widen(a.min(b), a.max(b))
    }
    /// √ of the non-negative part (a squared distance's enclosure may dip below zero).
    pub(crate) fn sqrt(self) -> Iv {
        let lo = self.lo.max(0.0).sqrt();
        let hi = self.hi.max(0.0).sqrt();
        Iv {
            lo: lo.next_down().max(0.0),
            hi: hi.next_up(),
        }
    }
    /// self·x for x ≥ 0 (local times are never negative): two products instead of four.
    #[inline]
    pub(crate) fn mul_nonneg(self, x: Iv) -> Iv {
        debug_assert!(x.lo >= 0.0);
        let lo = if self.lo >= 0.0 { self.lo * x.lo } else { self.lo * x.hi };
        let hi = if self.hi >= 0.0 { self.hi * x.hi } else { self.hi * x.lo };
        widen(lo, hi)
    }
    /// The union hull of two intervals.
    pub(crate) fn join(self, o: Iv) -> Iv {
        Iv {
            lo: self.lo.min(o.lo),
            hi: self.hi.max(o.hi),
        }
    }
}

impl Add for Iv {
    type Output = Iv;
    #[inline]
    fn add(self, o: Iv) -> Iv {
        widen(self.lo + o.lo, self.hi + o.hi)
    }
}

impl Sub for Iv {
    type Output = Iv;
    #[inline]
    fn sub(self, o: Iv) -> Iv {
        widen(self.lo - o.hi, self.hi - o.lo)
    }
}

impl Neg for Iv {
    type Output = Iv;
    #[inline]
    fn neg(self) -> Iv {
        Iv {
            lo: -self.hi,
            hi: -self.lo,
        }
    }
}

impl Mul for Iv {
    type Output = Iv;
    #[inline]
    fn mul(self, o: Iv) -> Iv {
        let p = [self.lo * o.lo, self.lo * o.hi, self.hi * o.lo, self.hi * o.hi];
        let lo = p.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = p.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        widen(lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn operations_enclose_the_exact_result() {
        // 0.1 + 0.2 is not 0.3 in floating point; the enclosure holds the real sum of the two
        // doubles, which lies strictly between the neighbours of the rounded result.
        let s = Iv::point(0.1) + Iv::point(0.2);
        assert!(s.lo < 0.1 + 0.2 && 0.1 + 0.2 < s.hi);
        let p = Iv { lo: -1.0, hi: 2.0 } * Iv { lo: -3.0, hi: 0.5 };
        assert!(p.lo <= -6.0 && p.hi >= 3.0);
        assert!(p.lo > -6.0 - 1e-14 && p.hi < 3.0 + 1e-14);
        let d = Iv::point(1.0) - Iv { lo: 0.25, hi: 0.5 };
        assert!(d.lo <= 0.5 && d.hi >= 0.75);
        assert_eq!(-Iv { lo: 1.0, hi: 2.0 }, Iv { lo: -2.0, hi: -1.0 });
        let r = Iv { lo: -1e-20, hi: 4.0 }.sqrt();
        assert_eq!(r.lo, 0.0);
        assert!(r.hi >= 2.0);
        assert!(Iv::point(1e-300).is_pos() && !Iv { lo: -1.0, hi: 1.0 }.is_pos());
        // The non-negative product agrees with the general one.
        for a in [
            Iv { lo: -2.0, hi: -1.0 },
            Iv { lo: -1.0, hi: 3.0 },
            Iv { lo: 0.5, hi: 4.0 },
        ] {
            let x = Iv { lo: 0.25, hi: 2.0 };
            assert_eq!(a.mul_nonneg(x), a * x);
        }
    }
}
