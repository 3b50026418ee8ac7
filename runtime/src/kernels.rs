//! The one copy of evaluation arithmetic: exact and smooth min/max, their softmax weights, the
//! Until/Release running prefix and its reverse, norms with their gradient guard, and window
//! clipping.
//!
//! The compiler's reference evaluator calls these functions directly, and the code it
//! generates calls them by path (`::stlc_runtime::kernels::…`) instead of carrying its own
//! copies, so the two can only differ in what is specialised around the calls (loops, buffer
//! offsets and constants folded into literals). Everything is `#[inline]`: generated code
//! inlines the kernels across the crate boundary and sees the same code it would have emitted.
//!
//! Smooth operators (`docs/semantics.md` §7):
//! - SMIN_k(a) = −(1/k)·ln Σ e^{−k·aᵢ} with min a − ln(m)/k ≤ SMIN ≤ min a;
//! - LSE_k(a) = (1/k)·ln Σ e^{k·aᵢ} with max a ≤ LSE ≤ max a + ln(m)/k;
//! - LME_k(a) = LSE_k(a) − ln(m)/k (log-mean-exp), with max a − ln(m)/k ≤ LME ≤ max a.
//!
//! Every sum is shifted by the extreme argument, so exponents are ≤ 0 and nothing overflows
//! for any k and magnitude; the extreme term contributes exactly 1, which `ln_1p` of the other
//! terms' sum keeps accurate. Terms whose shifted exponent is below −[`CUTOFF`] are skipped.

/// Terms e^{−d} with d > CUTOFF are dropped from smooth sums, and softmax weights below
/// e^{−CUTOFF} are exactly 0.
///
/// e^{−40} ≈ 4.2e−18 < 2^{−57}: one such term is below 1/16 of an ulp of the sum it would join
/// (which is ≥ 1, the extreme term's own contribution), so it cannot change the sum; even 10⁴
/// of them (the longest windows) change ln(1 + s)/k by less than 4.3e−14/k, and a dropped
/// weight changes a gradient entry by less than 4.2e−18 of its parent's adjoint. (A term first
/// falls below one ulp of 1, 2^{−53}, at an exponent of about −36.7; 40 keeps a margin of 20.)
/// One constant serves the evaluator and generated code alike. Dropping these
/// terms is where most of the speed of smooth evaluation comes from: a far-from-extreme term
/// costs one comparison instead of an exponential.
pub const CUTOFF: f64 = 40.0;

/// Below this distance (m) a norm's gradient is undefined; the zero subgradient is used.
pub const NORM_GUARD: f64 = 1e-12;

// ------------------------------------------------------------------------------- exact folds

/// One direction of the extremum, so that min and max share every formula below.
trait Extreme {
    /// Whether `x` is strictly better (smaller for min, larger for max) than `y`.
    fn better(x: f64, y: f64) -> bool;
    /// x − m for min and m − x for max: how far `x` is from the extreme `m` (≥ 0).
    fn gap(x: f64, m: f64) -> f64;
    /// The extreme `m` moved `by` ≥ 0 away from the extremum (m + by for min, m − by for max).
    fn toward_inside(m: f64, by: f64) -> f64;
    /// `m ∓ ln(1 + s)/k`: min subtracts, max adds.
    fn shift(m: f64, by: f64) -> f64;
}

struct Min;
struct Max;

impl Extreme for Min {
    #[inline(always)]
    fn better(x: f64, y: f64) -> bool {
        x < y
    }
    #[inline(always)]
    fn gap(x: f64, m: f64) -> f64 {
        x - m
    }
    #[inline(always)]
    fn toward_inside(m: f64, by: f64) -> f64 {
        m + by
    }
    #[inline(always)]
    fn shift(m: f64, by: f64) -> f64 {
        m - by
    }
}

impl Extreme for Max {
    #[inline(always)]
    fn better(x: f64, y: f64) -> bool {
        x > y
    }
    #[inline(always)]
    fn gap(x: f64, m: f64) -> f64 {
        m - x
    }
    #[inline(always)]
    fn toward_inside(m: f64, by: f64) -> f64 {
        m - by
    }
    #[inline(always)]
    fn shift(m: f64, by: f64) -> f64 {
        m + by
    }
}

/// The extremum of a non-empty slice of finite values, folded in four independent lanes
/// without NaN handling, which the compiler keeps in vector registers.
#[inline(always)]
fn fold<E: Extreme>(a: &[f64]) -> f64 {
    let mut m = [a[0]; 4];
    let mut chunks = a.chunks_exact(4);
    for c in &mut chunks {
        for l in 0..4 {
            m[l] = if E::better(c[l], m[l]) { c[l] } else { m[l] };
        }
    }
    let x = if E::better(m[1], m[0]) { m[1] } else { m[0] };
    let y = if E::better(m[3], m[2]) { m[3] } else { m[2] };
    let mut r = if E::better(y, x) { y } else { x };
    for &x in chunks.remainder() {
        r = if E::better(x, r) { x } else { r };
    }
    r
}

/// The minimum of a non-empty slice of finite values.
#[inline]
pub fn min_of(a: &[f64]) -> f64 {
    fold::<Min>(a)
}

/// The maximum of a non-empty slice of finite values.
#[inline]
pub fn max_of(a: &[f64]) -> f64 {
    fold::<Max>(a)
}

// ------------------------------------------------------------------------------ smooth forms

/// The smooth extreme from the exact one `m` and the sum `s` of the other terms' shifted
/// exponentials: m − ln(1 + s)/k (SMIN) or m + ln(1 + s)/k (LSE). The only place this formula is
/// written; `s == 0` (every other term skipped) avoids the libm call, ln(1 + 0) = 0 exactly.
#[inline(always)]
fn finish<E: Extreme>(k: f64, m: f64, s: f64) -> f64 {
    if s == 0.0 { m } else { E::shift(m, s.ln_1p() / k) }
}

/// SMIN_k or LSE_k of a non-empty slice, with the max shift and the [`CUTOFF`] skip.
#[inline(always)]
fn smooth<E: Extreme>(k: f64, a: &[f64]) -> f64 {
    let m = fold::<E>(a);
    // k·gap < CUTOFF as one comparison on x (equal up to rounding at the boundary, where the
    // term is ~e^−40); m itself passes it (CUTOFF/k > 0), so the common case, a skipped term,
    // is one comparison.
    let edge = E::toward_inside(m, CUTOFF / k);
    let mut s = 0.0;
    let mut skipped = false;
    for &x in a {
        if E::better(x, edge) {
            if !skipped && x == m {
                skipped = true;
                continue;
            }
            s += (-(k * E::gap(x, m))).exp();
        }
    }
    finish::<E>(k, m, s)
}

/// Smooth minimum SMIN_k(a) of a non-empty slice.
#[inline]
pub fn smin(k: f64, a: &[f64]) -> f64 {
    smooth::<Min>(k, a)
}

/// LSE_k(a) of a non-empty slice.
#[inline]
pub fn lse(k: f64, a: &[f64]) -> f64 {
    smooth::<Max>(k, a)
}

/// LSE_k(a) − ln_m/k: log-mean-exp with `ln_m` = ln(a.len()) (sound mode), plain LSE with
/// `ln_m` = 0 (paper mode). The constant is an argument so that callers fold it.
#[inline]
pub fn lme(k: f64, a: &[f64], ln_m: f64) -> f64 {
    lse(k, a) - ln_m / k
}

/// Binary SMIN_k(a, b), exact (no skip): the Until's running prefix is built from it.
#[inline]
pub fn smin2(k: f64, a: f64, b: f64) -> f64 {
    finish::<Min>(k, a.min(b), (-k * (a - b).abs()).exp())
}

/// Binary LSE_k(a, b), exact (no skip).
#[inline]
pub fn lse2(k: f64, a: f64, b: f64) -> f64 {
    finish::<Max>(k, a.max(b), (-k * (a - b).abs()).exp())
}

/// ∂SMIN/∂a given the SMIN value `v` (≤ a): e^{−k(a − v)}, or 0 beyond the cutoff.
#[inline]
pub fn wmin(k: f64, a: f64, v: f64) -> f64 {
    weight(k * (a - v))
}

/// ∂LSE/∂a given the LSE value `v` (≥ a): e^{−k(v − a)}, or 0 beyond the cutoff. Also LME's
/// weight, with v = LME + ln(m)/k.
#[inline]
pub fn wmax(k: f64, a: f64, v: f64) -> f64 {
    weight(k * (v - a))
}

#[inline(always)]
fn weight(e: f64) -> f64 {
    if e > CUTOFF { 0.0 } else { (-e).exp() }
}

// ------------------------------------------------------------------------------- semantics

/// Exact or smooth min/max behind one interface, so that one forward sweep serves both
/// semantics (monomorphised for each).
pub trait Semantics {
    /// min (exact) or SMIN_k (smooth) of a non-empty slice.
    fn min(&self, a: &[f64]) -> f64;
    /// max (exact) or LSE_k − ln_m/k (smooth; `ln_m` = 0 in paper mode, ln(m) in sound mode).
    fn lme(&self, a: &[f64], ln_m: f64) -> f64;
    /// Binary min or SMIN.
    fn min2(&self, a: f64, b: f64) -> f64;
    /// Binary max or LSE, without LME's offset (that depends on the final count).
    fn max2(&self, a: f64, b: f64) -> f64;
    /// LME's offset ln_m/k (0 when exact).
    fn off(&self, ln_m: f64) -> f64;
}

/// The exact robust semantics (`docs/semantics.md` §3).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Exact;

/// The smooth semantics at sharpness `k` (> 0, finite).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Smooth {
    /// The sharpness: larger is closer to exact min/max.
    pub k: f64,
}

impl Semantics for Exact {
    #[inline]
    fn min(&self, a: &[f64]) -> f64 {
        min_of(a)
    }
    #[inline]
    fn lme(&self, a: &[f64], _ln_m: f64) -> f64 {
        max_of(a)
    }
    #[inline]
    fn min2(&self, a: f64, b: f64) -> f64 {
        a.min(b)
    }
    #[inline]
    fn max2(&self, a: f64, b: f64) -> f64 {
        a.max(b)
    }
    #[inline]
    fn off(&self, _ln_m: f64) -> f64 {
        0.0
    }
}

impl Semantics for Smooth {
    #[inline]
    fn min(&self, a: &[f64]) -> f64 {
        smin(self.k, a)
    }
    #[inline]
    fn lme(&self, a: &[f64], ln_m: f64) -> f64 {
        lme(self.k, a, ln_m)
    }
    #[inline]
    fn min2(&self, a: f64, b: f64) -> f64 {
        smin2(self.k, a, b)
    }
    #[inline]
    fn max2(&self, a: f64, b: f64) -> f64 {
        lse2(self.k, a, b)
    }
    #[inline]
    fn off(&self, ln_m: f64) -> f64 {
        ln_m / self.k
    }
}

// --------------------------------------------------------------------------- Until, Release

/// One Until or Release at one evaluation time t: where its operands' values are in the value
/// buffer, the outer offsets and the inner shape.
///
/// `lhs` is the buffer index the lhs value at time t *would* have (its base + t) and `lhs_lo`
/// the first time stored, so the value at t + l is `v[lhs + l − lhs_lo]`; likewise for `rhs`.
/// Keeping the two apart avoids underflow when an operand's first stored time is after t.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Chain {
    /// Buffer index of the lhs value at time t (see above).
    pub lhs: usize,
    /// First time whose lhs value is stored.
    pub lhs_lo: usize,
    /// Buffer index of the rhs value at time t.
    pub rhs: usize,
    /// First time whose rhs value is stored.
    pub rhs_lo: usize,
    /// First outer offset at t (after clipping).
    pub jlo: usize,
    /// Last outer offset at t (after clipping).
    pub jhi: usize,
    /// 0 for the inner window 0 ≤ l < j (the paper's [t, t')), 1 for 0 ≤ l ≤ j (strictified).
    pub extra: usize,
    /// Until (max over j of min(rhs, inner min)) or Release (min over j of max(rhs, inner max)).
    pub until: bool,
    /// Sound mode: the Release's inner max is an LME (its ln(count)/k offset is subtracted).
    pub sound: bool,
}

/// The running-prefix buffers of [`chain`] and [`chain_back`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ChainScratch {
    /// `prefix[n]`: running min (Until) or offset-free max (Release) of the first n lhs samples.
    pub prefix: Vec<f64>,
    /// The adjoint of `prefix`, for [`chain_back`].
    pub prefix_adj: Vec<f64>,
    /// inner[j − jlo]: the inner value at outer offset j.
    pub inner: Vec<f64>,
}

impl ChainScratch {
    /// Buffers for windows whose largest end offset is below `longest` − 1.
    pub fn new(longest: usize) -> ChainScratch {
        ChainScratch {
            prefix: vec![0.0; longest],
            prefix_adj: vec![0.0; longest],
            inner: vec![0.0; longest],
        }
    }
}

/// Fills the running prefix and the inner value per outer offset of one Until/Release at one
/// time, and returns the number of outer offsets m: the node's value is then `lme(inner[..m])`
/// (Until) or `min(inner[..m])` (Release). Linear in the window (`docs/semantics.md` §7): each
/// prefix extends the previous one by one sample, exactly, because SMIN and LSE are associative.
#[inline]
pub fn chain<S: Semantics>(o: &S, v: &[f64], c: &Chain, sc: &mut ChainScratch) -> usize {
    let n_lhs = c.jhi + c.extra;
    for n in 1..=n_lhs {
        let x = v[c.lhs + n - 1 - c.lhs_lo];
        sc.prefix[n] = if n == 1 {
            x
        } else if c.until {
            o.min2(sc.prefix[n - 1], x)
        } else {
            o.max2(sc.prefix[n - 1], x)
        };
    }
    for j in c.jlo..=c.jhi {
        let cnt = j + c.extra;
        let r = v[c.rhs + j - c.rhs_lo];
        sc.inner[j - c.jlo] = if cnt == 0 {
            r
        } else if c.until {
            o.min2(sc.prefix[cnt], r)
        } else {
            let off = if c.sound { o.off(((cnt + 1) as f64).ln()) } else { 0.0 };
            o.max2(sc.prefix[cnt], r) - off
        };
    }
    c.jhi - c.jlo + 1
}

/// The reverse of [`chain`] and of the outer fold at sharpness `k`: adds the softmax-weighted
/// share of adjoint `g` of the node's value `val` into the operands' adjoints. Linear too.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn chain_back(k: f64, v: &[f64], adj: &mut [f64], c: &Chain, g: f64, val: f64, sc: &mut ChainScratch) {
    let m = chain(&Smooth { k }, v, c, sc);
    let lme_off = |m: usize| if c.sound { (m as f64).ln() / k } else { 0.0 };
    let outer = if c.until { val + lme_off(m) } else { val };
    let n_lhs = c.jhi + c.extra;
    sc.prefix_adj[..=n_lhs].fill(0.0);
    for j in c.jlo..=c.jhi {
        let cnt = j + c.extra;
        let iv = sc.inner[j - c.jlo];
        let gj = g * if c.until {
            wmax(k, iv, outer)
        } else {
            wmin(k, iv, outer)
        };
        let ri = c.rhs + j - c.rhs_lo;
        if cnt == 0 {
            adj[ri] += gj;
            continue;
        }
        let (r, p) = (v[ri], sc.prefix[cnt]);
        if c.until {
            adj[ri] += gj * wmin(k, r, iv);
            sc.prefix_adj[cnt] += gj * wmin(k, p, iv);
        } else {
            let free = iv + lme_off(cnt + 1);
            adj[ri] += gj * wmax(k, r, free);
            sc.prefix_adj[cnt] += gj * wmax(k, p, free);
        }
    }
    for n in (1..=n_lhs).rev() {
        let pa = sc.prefix_adj[n];
        if pa == 0.0 {
            continue;
        }
        let li = c.lhs + n - 1 - c.lhs_lo;
        if n == 1 {
            adj[li] += pa;
            continue;
        }
        let (x, out, prev) = (v[li], sc.prefix[n], sc.prefix[n - 1]);
        let (wx, wp) = if c.until {
            (wmin(k, x, out), wmin(k, prev, out))
        } else {
            (wmax(k, x, out), wmax(k, prev, out))
        };
        adj[li] += pa * wx;
        sc.prefix_adj[n - 1] += pa * wp;
    }
}

// ------------------------------------------------------------------------------ predicates

/// ‖d‖₂ of a difference vector.
#[inline]
pub fn norm(d: [f64; 3]) -> f64 {
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
}

/// g·d/‖d‖, the gradient of g·‖d‖ with respect to d, or `None` (the zero subgradient) when
/// ‖d‖ = `n` is below [`NORM_GUARD`], where the gradient is undefined.
#[inline]
pub fn norm_gradient(d: [f64; 3], n: f64, g: f64) -> Option<[f64; 3]> {
    if n >= NORM_GUARD {
        Some([g * d[0] / n, g * d[1] / n, g * d[2] / n])
    } else {
        None
    }
}

// --------------------------------------------------------------------------------- windows

/// The offsets `(jlo, jhi)` a window `lo ..= hi` with plan-end clipping at sample `last` covers
/// at evaluation time `t`: offsets reading past `last` are dropped.
///
/// When clipping would empty the window (only at sample times no continuous evaluation time
/// rounds to), the last plan sample stands in, so that the value stays finite; soundness does
/// not depend on values at such times.
#[inline]
pub fn clipped_window(t: usize, lo: usize, hi: usize, last: usize) -> (usize, usize) {
    if t + hi > last {
        let room = last - t.min(last);
        (lo.min(room), room)
    } else {
        (lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive_smin(k: f64, a: &[f64]) -> f64 {
        -(a.iter().map(|x| (-k * x).exp()).sum::<f64>()).ln() / k
    }
    fn naive_lse(k: f64, a: &[f64]) -> f64 {
        (a.iter().map(|x| (k * x).exp()).sum::<f64>()).ln() / k
    }

    #[test]
    fn exact_folds_find_the_extremes_at_every_length() {
        let a = [0.3, -1.2, 0.29, 4.0, -1.5, 2.0, 7.5, -0.1, 3.0];
        for n in 1..=a.len() {
            let s = &a[..n];
            assert_eq!(min_of(s), s.iter().copied().fold(f64::INFINITY, f64::min));
            assert_eq!(max_of(s), s.iter().copied().fold(f64::NEG_INFINITY, f64::max));
        }
    }

    #[test]
    fn bounds_hold_and_single_argument_is_identity() {
        let a = [0.3, -1.2, 0.29, 4.0];
        for k in [1.0, 10.0, 1e3, 1e4] {
            let m = (a.len() as f64).ln() / k;
            let (lo, hi) = (-1.2, 4.0);
            assert!(smin(k, &a) <= lo && smin(k, &a) >= lo - m - 1e-15);
            assert!(lse(k, &a) >= hi && lse(k, &a) <= hi + m + 1e-15);
            let v = lme(k, &a, (a.len() as f64).ln());
            assert!(v <= hi + 1e-15 && v >= hi - m - 1e-15);
        }
        assert_eq!(smin(5.0, &[2.5]), 2.5);
        assert_eq!(lse(5.0, &[2.5]), 2.5);
        assert_eq!(lme(5.0, &[2.5], 0.0), 2.5);
    }

    #[test]
    fn matches_the_naive_formula_where_it_is_finite() {
        let a = [0.5, 0.1, -0.3, 0.5];
        for k in [0.5, 20.0, 100.0] {
            assert!((lse(k, &a) - naive_lse(k, &a)).abs() < 1e-13, "k = {k}");
            assert!((smin(k, &a) - naive_smin(k, &a)).abs() < 1e-13, "k = {k}");
        }
    }

    #[test]
    fn no_overflow_at_large_k_times_a() {
        // k·a up to 1e4·1e3 = 1e7, far past exp's overflow at 709.8.
        let a = [1e3, 999.0, -1e3];
        let v = lse(1e4, &a);
        assert!(v.is_finite() && (v - 1e3).abs() < 1e-12);
        let v = smin(1e4, &a);
        assert!(v.is_finite() && (v + 1e3).abs() < 1e-12);
        let w: f64 = a.iter().map(|&x| wmax(1e4, x, lse(1e4, &a))).sum();
        assert!((w - 1.0).abs() < 1e-12);
    }

    #[test]
    fn skipped_terms_change_the_value_by_less_than_the_cutoff_bound() {
        // 10^4 terms just beyond the cutoff, one at the minimum.
        let k = 10.0;
        let mut a = vec![0.0];
        a.extend(std::iter::repeat_n(CUTOFF / k * 1.0001, 10_000));
        let skipped = smin(k, &a);
        assert_eq!(skipped, 0.0);
        let full = -(1.0 + 1e4 * (-CUTOFF * 1.0001f64).exp()).ln() / k;
        assert!((skipped - full).abs() < 4.3e-14 / k);
    }

    #[test]
    fn binary_forms_agree_with_n_ary_and_weights_sum_to_one() {
        let (k, a, b) = (7.0, 0.4, 0.1);
        assert!((smin2(k, a, b) - smin(k, &[a, b])).abs() < 1e-15);
        assert!((lse2(k, a, b) - lse(k, &[a, b])).abs() < 1e-15);
        let v = smin(k, &[a, b, 0.2]);
        let s: f64 = [a, b, 0.2].iter().map(|&x| wmin(k, x, v)).sum();
        assert!((s - 1.0).abs() < 1e-14);
    }

    #[test]
    fn semantics_agree_with_the_free_functions() {
        let a = [0.3, -1.2, 0.29, 4.0];
        let (e, s) = (Exact, Smooth { k: 3.0 });
        assert_eq!(e.min(&a), -1.2);
        assert_eq!(e.lme(&a, 1.0), 4.0);
        assert_eq!(s.min(&a), smin(3.0, &a));
        assert_eq!(s.lme(&a, 2.0), lme(3.0, &a, 2.0));
        assert_eq!(s.off(3.0), 1.0);
        assert_eq!(e.off(3.0), 0.0);
    }

    /// Until by its definition: max over j of min(rhs(j), min over l < j + extra of lhs(l)).
    fn until_naive<S: Semantics>(o: &S, lhs: &[f64], rhs: &[f64], jlo: usize, jhi: usize, extra: usize) -> f64 {
        let inner: Vec<f64> = (jlo..=jhi)
            .map(|j| {
                let mut xs = vec![rhs[j]];
                xs.extend_from_slice(&lhs[..j + extra]);
                o.min(&xs)
            })
            .collect();
        o.lme(&inner, (inner.len() as f64).ln())
    }

    #[test]
    fn chain_is_the_quadratic_definition_in_linear_time() {
        let lhs = [0.5, -0.2, 0.8, 0.1, 0.4, -0.6, 0.9];
        let rhs = [0.3, 0.7, -0.1, 0.6, 0.2, 0.5, -0.3];
        let mut sc = ChainScratch::new(lhs.len() + 2);
        for extra in [0, 1] {
            for (jlo, jhi) in [(0, 3), (2, 5), (1, 1)] {
                let c = Chain {
                    lhs: 0,
                    lhs_lo: 0,
                    rhs: lhs.len(),
                    rhs_lo: 0,
                    jlo,
                    jhi,
                    extra,
                    until: true,
                    sound: true,
                };
                let v: Vec<f64> = lhs.iter().chain(&rhs).copied().collect();
                let m = chain(&Exact, &v, &c, &mut sc);
                assert_eq!(
                    Exact.lme(&sc.inner[..m], 0.0),
                    until_naive(&Exact, &lhs, &rhs, jlo, jhi, extra)
                );
                let o = Smooth { k: 4.0 };
                let m = chain(&o, &v, &c, &mut sc);
                let got = o.lme(&sc.inner[..m], (m as f64).ln());
                let want = until_naive(&o, &lhs, &rhs, jlo, jhi, extra);
                assert!((got - want).abs() < 1e-12, "{got} vs {want}");
            }
        }
    }

    #[test]
    fn chain_back_matches_finite_differences() {
        let k = 3.0;
        let base: Vec<f64> = vec![0.5, -0.2, 0.8, 0.1, 0.4, 0.3, 0.7, -0.1, 0.6, 0.2];
        let mut sc = ChainScratch::new(8);
        for until in [true, false] {
            let c = Chain {
                lhs: 0,
                lhs_lo: 0,
                rhs: 5,
                rhs_lo: 0,
                jlo: 1,
                jhi: 3,
                extra: 1,
                until,
                sound: true,
            };
            let value = |v: &[f64], sc: &mut ChainScratch| {
                let o = Smooth { k };
                let m = chain(&o, v, &c, sc);
                if until {
                    o.lme(&sc.inner[..m], (m as f64).ln())
                } else {
                    o.min(&sc.inner[..m])
                }
            };
            let val = value(&base, &mut sc);
            let mut adj = vec![0.0; base.len()];
            chain_back(k, &base, &mut adj, &c, 1.0, val, &mut sc);
            for i in 0..base.len() {
                let (mut p, mut m) = (base.clone(), base.clone());
                p[i] += 1e-6;
                m[i] -= 1e-6;
                let fd = (value(&p, &mut sc) - value(&m, &mut sc)) / 2e-6;
                assert!((fd - adj[i]).abs() < 1e-7, "until {until}, {i}: {fd} vs {}", adj[i]);
            }
        }
    }

    #[test]
    fn norm_gradient_is_guarded_at_zero() {
        assert_eq!(norm([3.0, 4.0, 0.0]), 5.0);
        assert_eq!(norm_gradient([3.0, 4.0, 0.0], 5.0, 2.0), Some([1.2, 1.6, 0.0]));
        assert_eq!(norm_gradient([0.0; 3], 0.0, 1.0), None);
    }

    #[test]
    fn clipped_windows_never_read_past_the_plan_end() {
        assert_eq!(clipped_window(0, 0, 121, 120), (0, 120));
        assert_eq!(clipped_window(100, 0, 121, 120), (0, 20));
        assert_eq!(clipped_window(120, 0, 121, 120), (0, 0));
        assert_eq!(clipped_window(118, 5, 10, 120), (2, 2));
        assert_eq!(clipped_window(10, 5, 10, 120), (5, 10));
    }
}
