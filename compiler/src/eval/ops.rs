//! Numerically stable smooth min/max and their softmax weights (`semantics.md` §6.6).
//!
//! Every sum of exponentials is shifted by the extreme argument, so exponents are ≤ 0 and
//! nothing overflows for any k and any magnitude; the extreme term itself contributes exactly 1,
//! which `ln_1p` of the remaining sum keeps accurate. Weights are computed from the output
//! value: for LSE, e^{k·v} = Σ e^{k·aᵢ}, so wᵢ = e^{k(aᵢ − v)} ≤ 1 without any division.

/// Smooth minimum SMIN_k(a) = −(1/k)·ln Σ e^{−k·aᵢ}, with min a − ln(m)/k ≤ SMIN ≤ min a.
#[inline]
pub fn smin(k: f64, a: &[f64]) -> f64 {
    let m = a.iter().copied().fold(f64::INFINITY, f64::min);
    let mut s = 0.0;
    let mut skipped = false;
    for &x in a {
        if !skipped && x == m {
            skipped = true;
            continue;
        }
        s += (-k * (x - m)).exp();
    }
    m - s.ln_1p() / k
}

/// LSE_k(a) = (1/k)·ln Σ e^{k·aᵢ}, with max a ≤ LSE ≤ max a + ln(m)/k.
#[inline]
pub fn lse(k: f64, a: &[f64]) -> f64 {
    let m = a.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut s = 0.0;
    let mut skipped = false;
    for &x in a {
        if !skipped && x == m {
            skipped = true;
            continue;
        }
        s += (k * (x - m)).exp();
    }
    m + s.ln_1p() / k
}

/// Log-mean-exp LME_k(a) = LSE_k(a) − ln(m)/k, with max a − ln(m)/k ≤ LME ≤ max a.
#[inline]
pub fn lme(k: f64, a: &[f64]) -> f64 {
    lse(k, a) - (a.len() as f64).ln() / k
}

/// Beyond this exponent e^{−x} < 2e-22: far below one ulp of a sum that is ≥ 1 even after a
/// million such terms, so skipping the exponential changes nothing but the time.
const NEGLIGIBLE: f64 = 50.0;

/// SMIN_k(a), writing the softmin weights ∂SMIN/∂aᵢ into `w` (which they fill exactly).
#[inline]
pub fn smin_weights(k: f64, a: &[f64], w: &mut [f64]) -> f64 {
    let m = a.iter().copied().fold(f64::INFINITY, f64::min);
    let mut s = 0.0;
    for (x, wi) in a.iter().zip(w.iter_mut()) {
        let d = k * (x - m);
        *wi = if d > NEGLIGIBLE { 0.0 } else { (-d).exp() };
        s += *wi;
    }
    let inv = 1.0 / s;
    w[..a.len()].iter_mut().for_each(|wi| *wi *= inv);
    // s ≥ 1 (the minimum contributes exactly 1), so ln_1p(s − 1) keeps the small-s accuracy.
    m - (s - 1.0).ln_1p() / k
}

/// LSE_k(a), writing the softmax weights into `w` (also LME's weights).
#[inline]
pub fn lse_weights(k: f64, a: &[f64], w: &mut [f64]) -> f64 {
    let m = a.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut s = 0.0;
    for (x, wi) in a.iter().zip(w.iter_mut()) {
        let d = k * (m - x);
        *wi = if d > NEGLIGIBLE { 0.0 } else { (-d).exp() };
        s += *wi;
    }
    let inv = 1.0 / s;
    w[..a.len()].iter_mut().for_each(|wi| *wi *= inv);
    m + (s - 1.0).ln_1p() / k
}

/// Binary SMIN.
#[inline]
pub fn smin2(k: f64, a: f64, b: f64) -> f64 {
    a.min(b) - (-k * (a - b).abs()).exp().ln_1p() / k
}

/// Binary LSE.
#[inline]
pub fn lse2(k: f64, a: f64, b: f64) -> f64 {
    a.max(b) + (-k * (a - b).abs()).exp().ln_1p() / k
}

/// ∂SMIN/∂aᵢ given the SMIN value `v`.
#[inline]
pub fn smin_weight(k: f64, a: f64, v: f64) -> f64 {
    (-k * (a - v)).exp()
}

/// ∂LSE/∂aᵢ given the LSE value `v` (also LME's, with v = LME + ln(m)/k).
#[inline]
pub fn lse_weight(k: f64, a: f64, v: f64) -> f64 {
    (k * (a - v)).exp()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_hold_and_single_argument_is_identity() {
        let a = [0.3, -1.2, 0.29, 4.0];
        for k in [1.0, 10.0, 1e3, 1e4] {
            let m = (a.len() as f64).ln() / k;
            let (lo, hi) = (-1.2, 4.0);
            assert!(smin(k, &a) <= lo && smin(k, &a) >= lo - m - 1e-15);
            assert!(lse(k, &a) >= hi && lse(k, &a) <= hi + m + 1e-15);
            assert!(lme(k, &a) <= hi + 1e-15 && lme(k, &a) >= hi - m - 1e-15);
        }
        assert_eq!(smin(5.0, &[2.5]), 2.5);
        assert_eq!(lse(5.0, &[2.5]), 2.5);
        assert_eq!(lme(5.0, &[2.5]), 2.5);
    }

    #[test]
    fn no_overflow_at_large_k_times_a() {
        // k·a up to 1e4·1e3 = 1e7, far past exp's overflow at 709.8.
        let a = [1e3, 999.0, -1e3];
        let v = lse(1e4, &a);
        assert!(v.is_finite() && (v - 1e3).abs() < 1e-12);
        let v = smin(1e4, &a);
        assert!(v.is_finite() && (v + 1e3).abs() < 1e-12);
        let w: f64 = a.iter().map(|&x| lse_weight(1e4, x, lse(1e4, &a))).sum();
        assert!((w - 1.0).abs() < 1e-12);
    }

    #[test]
    fn binary_forms_agree_with_n_ary_and_weights_sum_to_one() {
        let (k, a, b) = (7.0, 0.4, 0.1);
        assert!((smin2(k, a, b) - smin(k, &[a, b])).abs() < 1e-15);
        assert!((lse2(k, a, b) - lse(k, &[a, b])).abs() < 1e-15);
        let v = smin(k, &[a, b, 0.2]);
        let s: f64 = [a, b, 0.2].iter().map(|&x| smin_weight(k, x, v)).sum();
        assert!((s - 1.0).abs() < 1e-14);
    }

    #[test]
    fn weighted_forms_agree_with_plain_ones() {
        let a = [0.3, -1.2, 0.29, 4.0, -1.2];
        let mut w = [0.0; 5];
        for k in [0.5, 7.0, 1e4] {
            assert!((smin_weights(k, &a, &mut w) - smin(k, &a)).abs() < 1e-13);
            let v = smin(k, &a);
            for (x, wi) in a.iter().zip(&w) {
                assert!((wi - smin_weight(k, *x, v)).abs() < 1e-12);
            }
            assert!((lse_weights(k, &a, &mut w) - lse(k, &a)).abs() < 1e-13);
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-14);
        }
    }

    #[test]
    fn matches_naive_formula_where_naive_is_finite() {
        let a = [0.5, 0.1, -0.3];
        let k: f64 = 20.0;
        let naive = (a.iter().map(|x: &f64| (k * x).exp()).sum::<f64>()).ln() / k;
        assert!((lse(k, &a) - naive).abs() < 1e-14);
        let naive = -(a.iter().map(|x: &f64| (-k * x).exp()).sum::<f64>()).ln() / k;
        assert!((smin(k, &a) - naive).abs() < 1e-14);
    }
}
