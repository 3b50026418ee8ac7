//! Polynomials with interval coefficients (ascending powers), their Bernstein form, and
//! certified range enclosures.
//!
//! A plan's pieces have `f64` coefficients, which are exact real numbers; everything computed
//! from them (sums of axes, products for squared distances, reparametrisations) carries
//! interval coefficients so that each result encloses the true polynomial. On u ∈ [0, 1] the
//! Bernstein coefficients b₀…bₙ of a polynomial bound it: min bₖ ≤ p(u) ≤ max bₖ, with equality
//! at the ends (b₀ = p(0), bₙ = p(1)), and de Casteljau subdivision tightens the bound
//! quadratically in the width.

use super::interval::Iv;
use std::ops::{Deref, DerefMut};

/// Coefficients held inline up to this many: a squared distance of two quintics has 11, and
/// the verifier builds and drops a great many such short polynomials and Bernstein forms, for
/// which a heap allocation each was a large share of its time.
const INLINE: usize = 11;

/// A short list of interval coefficients, inline up to [`INLINE`] of them, on the heap beyond.
#[derive(Clone)]
pub(crate) enum Coeffs {
    Inline(usize, [Iv; INLINE]),
    Heap(Vec<Iv>),
}

impl Coeffs {
    fn new() -> Coeffs {
        Coeffs::Inline(0, [Iv::ZERO; INLINE])
    }
    /// `f(0), …, f(n − 1)`, in that order.
    #[inline]
    fn from_fn(n: usize, mut f: impl FnMut(usize) -> Iv) -> Coeffs {
        if n <= INLINE {
            let mut a = [Iv::ZERO; INLINE];
            for (i, slot) in a[..n].iter_mut().enumerate() {
                *slot = f(i);
            }
            Coeffs::Inline(n, a)
        } else {
            Coeffs::Heap((0..n).map(f).collect())
        }
    }
    /// `n` zero coefficients.
    #[inline]
    fn zeros(n: usize) -> Coeffs {
        if n <= INLINE {
            Coeffs::Inline(n, [Iv::ZERO; INLINE])
        } else {
            Coeffs::Heap(vec![Iv::ZERO; n])
        }
    }
    #[inline]
    fn push(&mut self, x: Iv) {
        match self {
            Coeffs::Inline(n, a) if *n < INLINE => {
                a[*n] = x;
                *n += 1;
            }
            Coeffs::Inline(n, a) => {
                let mut v = a[..*n].to_vec();
                v.push(x);
                *self = Coeffs::Heap(v);
            }
            Coeffs::Heap(v) => v.push(x),
        }
    }
    fn pop(&mut self) {
        match self {
            Coeffs::Inline(n, _) => *n = n.saturating_sub(1),
            Coeffs::Heap(v) => {
                v.pop();
            }
        }
    }
}

impl Deref for Coeffs {
    type Target = [Iv];
    #[inline]
    fn deref(&self) -> &[Iv] {
        match self {
            Coeffs::Inline(n, a) => &a[..*n],
            Coeffs::Heap(v) => v,
        }
    }
}

impl DerefMut for Coeffs {
    #[inline]
    fn deref_mut(&mut self) -> &mut [Iv] {
        match self {
            Coeffs::Inline(n, a) => &mut a[..*n],
            Coeffs::Heap(v) => v,
        }
    }
}

impl FromIterator<Iv> for Coeffs {
    fn from_iter<I: IntoIterator<Item = Iv>>(it: I) -> Coeffs {
        let mut c = Coeffs::new();
        for x in it {
            c.push(x);
        }
        c
    }
}

impl From<&[Iv]> for Coeffs {
    fn from(s: &[Iv]) -> Coeffs {
        s.iter().copied().collect()
    }
}

impl PartialEq for Coeffs {
    fn eq(&self, o: &Coeffs) -> bool {
        self[..] == o[..]
    }
}

impl std::fmt::Debug for Coeffs {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

/// Σ cᵢ xⁱ with interval coefficients.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct IPoly {
    pub(crate) c: Coeffs,
}

impl IPoly {
    pub(crate) fn from_f64(c: &[f64]) -> IPoly {
        let mut p = IPoly {
            c: Coeffs::from_fn(c.len(), |i| Iv::point(c[i])),
        };
        p.trim();
        p
    }
    pub(crate) fn constant(c: Iv) -> IPoly {
        IPoly {
            c: std::iter::once(c).collect(),
        }
    }
    /// Drops exactly-zero leading coefficients (keeps at least one).
    fn trim(&mut self) {
        while self.c.len() > 1 && self.c.last() == Some(&Iv::ZERO) {
            self.c.pop();
        }
        if self.c.is_empty() {
            self.c.push(Iv::ZERO);
        }
    }
    pub(crate) fn degree(&self) -> usize {
        self.c.len() - 1
    }
    pub(crate) fn add(&self, o: &IPoly) -> IPoly {
        let n = self.c.len().max(o.c.len());
        let get = |p: &IPoly, i: usize| p.c.get(i).copied().unwrap_or(Iv::ZERO);
        let mut p = IPoly {
            c: Coeffs::from_fn(n, |i| get(self, i) + get(o, i)),
        };
        p.trim();
        p
    }
    pub(crate) fn scale(&self, k: Iv) -> IPoly {
        let mut p = IPoly {
            c: Coeffs::from_fn(self.c.len(), |i| self.c[i] * k),
        };
        p.trim();
        p
    }
    pub(crate) fn mul(&self, o: &IPoly) -> IPoly {
        let mut c = Coeffs::zeros(self.c.len() + o.c.len() - 1);
        for (i, &a) in self.c.iter().enumerate() {
            for (j, &b) in o.c.iter().enumerate() {
                c[i + j] = c[i + j] + a * b;
            }
        }
        let mut p = IPoly { c };
        p.trim();
        p
    }
    pub(crate) fn derivative(&self) -> IPoly {
        if self.c.len() == 1 {
            return IPoly::constant(Iv::ZERO);
        }
        let mut p = IPoly {
            c: Coeffs::from_fn(self.c.len() - 1, |i| self.c[i + 1] * Iv::point((i + 1) as f64)),
        };
        p.trim();
        p
    }
    /// An enclosure of p(x) for every x in `x` (Horner's rule in interval arithmetic).
    pub(crate) fn eval(&self, x: Iv) -> Iv {
        let mut acc = *self.c.last().expect("a polynomial has a coefficient");
        if x.lo >= 0.0 {
            for &c in self.c.iter().rev().skip(1) {
                acc = acc.mul_nonneg(x) + c;
            }
        } else {
            for &c in self.c.iter().rev().skip(1) {
                acc = acc * x + c;
            }
        }
        acc
    }
    /// q(u) = p(x₀ + w·u): a Taylor shift by x₀, then scaling by w. With interval x₀ and w the
    /// result encloses every such reparametrisation, so a bound of q on [0, 1] bounds p on
    /// [x₀, x₀ + w] even when x₀ and w are rounded.
    pub(crate) fn reparam(&self, x0: Iv, w: Iv) -> IPoly {
        let mut a = self.c.clone();
        let n = a.len() - 1;
        if x0 != Iv::ZERO {
            for i in 0..n {
                for j in (i..n).rev() {
                    a[j] = a[j] + x0 * a[j + 1];
                }
            }
        }
        let mut wp = Iv::point(1.0);
        for c in a.iter_mut().skip(1) {
            wp = wp * w;
            *c = *c * wp;
        }
        IPoly { c: a }
    }
    /// Bernstein coefficients on u ∈ [0, 1]: b_k = Σ_{i ≤ k} C(k, i)/C(n, i)·a_i.
    pub(crate) fn bernstein(&self) -> Coeffs {
        let n = self.degree();
        let table = ratios(n);
        Coeffs::from_fn(n + 1, |k| {
            let mut b = self.c[0];
            for i in 1..=k {
                b = b + table[k * (n + 1) + i] * self.c[i];
            }
            b
        })
    }
    /// An enclosure of the range of p on [x₀, x₀ + w].
    pub(crate) fn range_on(&self, x0: Iv, w: Iv) -> Iv {
        bernstein_hull(&self.reparam(x0, w).bernstein())
    }
}

/// Degrees up to this have a cached conversion table (pieces are quintics, squared distances
/// of degree 10).
const TABLED: usize = 12;

/// C(k, i)/C(n, i) for k, i ≤ n, row-major with stride n + 1.
fn ratios(n: usize) -> std::borrow::Cow<'static, [Iv]> {
    static TABLES: std::sync::OnceLock<Vec<Vec<Iv>>> = std::sync::OnceLock::new();
    let build = |n: usize| {
        let mut t = vec![Iv::ZERO; (n + 1) * (n + 1)];
        for k in 0..=n {
            for i in 0..=k {
                t[k * (n + 1) + i] = ratio(binom(k, i), binom(n, i));
            }
        }
        t
    };
    if n <= TABLED {
        let all = TABLES.get_or_init(|| (0..=TABLED).map(build).collect());
        std::borrow::Cow::Borrowed(&all[n])
    } else {
        std::borrow::Cow::Owned(build(n))
    }
}

fn binom(n: usize, k: usize) -> f64 {
    let mut r = 1.0;
    for i in 0..k {
        r = r * (n - i) as f64 / (i + 1) as f64;
    }
    r.round()
}

/// a/b for integers a, b (exact in f64 at the degrees used here), as a certified interval.
fn ratio(a: f64, b: f64) -> Iv {
    let q = a / b;
    if q * b == a {
        Iv::point(q)
    } else {
        Iv {
            lo: q.next_down(),
            hi: q.next_up(),
        }
    }
}

/// The hull of Bernstein coefficients: an enclosure of the polynomial on their interval.
pub(crate) fn bernstein_hull(b: &[Iv]) -> Iv {
    b.iter().skip(1).fold(b[0], |acc, &x| acc.join(x))
}

/// De Casteljau subdivision at u = 1/2: the Bernstein coefficients of both halves.
pub(crate) fn split_half(b: &[Iv]) -> (Coeffs, Coeffs) {
    let n = b.len();
    let mut w = Coeffs::from(b);
    let mut left = Coeffs::zeros(n);
    let mut right = Coeffs::zeros(n);
    left[0] = w[0];
    right[n - 1] = w[n - 1];
    for r in 1..n {
        for i in 0..n - r {
            w[i] = (w[i] + w[i + 1]).scale(0.5);
        }
        left[r] = w[0];
        right[n - 1 - r] = w[n - 1 - r];
    }
    (left, right)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn contains(iv: Iv, x: f64) -> bool {
        iv.lo <= x && x <= iv.hi
    }

    #[test]
    fn arithmetic_matches_plain_evaluation() {
        let p = IPoly::from_f64(&[1.0, -2.0, 0.5, 0.25]);
        let q = IPoly::from_f64(&[0.0, 3.0]);
        let f = |x: f64| 1.0 - 2.0 * x + 0.5 * x * x + 0.25 * x * x * x;
        for x in [-1.5, 0.0, 0.3, 2.0] {
            assert!(contains(p.eval(Iv::point(x)), f(x)));
            assert!(contains(p.mul(&q).eval(Iv::point(x)), f(x) * 3.0 * x));
            assert!(contains(p.add(&q).eval(Iv::point(x)), f(x) + 3.0 * x));
            let d = -2.0 + x + 0.75 * x * x;
            assert!((p.derivative().eval(Iv::point(x)).lo - d).abs() < 1e-12);
        }
        // Reparametrisation: p(0.5 + 0.25u) at u = 0.4 is p(0.6).
        let r = p.reparam(Iv::point(0.5), Iv::point(0.25));
        let v = r.eval(Iv::point(0.4));
        assert!((v.lo - f(0.6)).abs() < 1e-12 && (v.hi - f(0.6)).abs() < 1e-12);
    }

    #[test]
    fn bernstein_hull_encloses_the_range_and_ends_are_exact() {
        let p = IPoly::from_f64(&[0.2, -3.0, 4.0, 1.0, -2.0, 0.5]);
        let f = |x: f64| {
            let c = [0.2, -3.0, 4.0, 1.0, -2.0, 0.5];
            c.iter().rev().fold(0.0, |a, &c| a * x + c)
        };
        let b = p.reparam(Iv::point(-1.0), Iv::point(2.0)).bernstein();
        assert!(contains(b[0], f(-1.0)) && contains(b[5], f(1.0)));
        let hull = bernstein_hull(&b);
        let (lo, hi) = (0..=1000)
            .map(|i| f(-1.0 + 2.0 * i as f64 / 1000.0))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        assert!(hull.lo <= lo && hi <= hull.hi);
        // Subdivision tightens it; the halves still enclose their parts.
        let (l, r) = split_half(&b);
        let (hl, hr) = (bernstein_hull(&l), bernstein_hull(&r));
        assert!(hl.lo >= hull.lo - 1e-12 && hr.hi <= hull.hi + 1e-12);
        assert!(contains(l[5], f(0.0)) && contains(r[0], f(0.0)));
        let small = p.range_on(Iv::point(0.3), Iv::point(0.01));
        assert!(small.hi - small.lo < 0.05);
        assert!(contains(small, f(0.305)));
    }
}
