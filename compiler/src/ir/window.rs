//! Interval endpoints (seconds) to integer sample offsets, once, at compile time.
//!
//! W(I) = { j ∈ ℕ : j·h ∈ I }. An endpoint whose ratio to h is within a relative 1e-9 of an
//! integer counts as that integer, so `0.3 / 0.05 = 5.999999999999999` is offset 6 and open/closed
//! ends are honoured exactly; other endpoints round inward (ceiling for the lower end, floor for
//! the upper end), which is exactly W(I) for a non-aligned end.

use super::Interval;

/// Relative tolerance for "this endpoint is a multiple of dt'": the sample grid's one
/// tolerance for "this ratio is an integer".
pub(crate) const ALIGN_TOL: f64 = stlc_runtime::mission::GRID_TOLERANCE;

/// Windows longer than this many samples are rejected before any arithmetic can overflow.
const MAX_OFFSET: f64 = 1e9;

/// Whether a window quantifies universally (□, the outer window of R) or existentially (◇, the
/// outer window of U); strictification treats the two differently (`docs/semantics.md` §8).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// ◇, or the outer window of an Until: some sample must satisfy.
    Existential,
    /// □, or the outer window of a Release: every sample must satisfy.
    Universal,
}

/// Why an interval has no usable sample window.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum WindowError {
    /// No sample time lies in the interval.
    NoSamples,
    /// Narrowing by one sample at each end left nothing.
    EmptyAfterStrictification,
    /// The interval is absurdly long for the sample period.
    TooLong,
}

/// A window in offsets, with whether each end fell on a sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Offsets {
    /// First offset.
    pub lo: usize,
    /// Last offset (inclusive).
    pub hi: usize,
    pub(crate) lo_aligned: bool,
    pub(crate) hi_aligned: bool,
}

fn snap(x: f64) -> Option<f64> {
    let r = x.round();
    ((x - r).abs() <= ALIGN_TOL * r.abs().max(1.0)).then_some(r)
}

/// The smallest integer j with j ≥ x (closed) or j > x (open).
fn first_index(x: f64, open: bool) -> f64 {
    match snap(x) {
        Some(r) if open => r + 1.0,
        Some(r) => r,
        None => x.ceil(),
    }
}

/// The largest integer j with j ≤ x (closed) or j < x (open).
fn last_index(x: f64, open: bool) -> f64 {
    match snap(x) {
        Some(r) if open => r - 1.0,
        Some(r) => r,
        None => x.floor(),
    }
}

fn to_offsets(lo: f64, hi: f64, lo_x: f64, hi_x: f64, empty: WindowError) -> Result<Offsets, WindowError> {
    let lo = lo.max(0.0);
    if !(lo.is_finite() && hi.is_finite()) || hi > MAX_OFFSET {
        return Err(WindowError::TooLong);
    }
    if hi < lo {
        return Err(empty);
    }
    Ok(Offsets {
        lo: lo as usize,
        hi: hi as usize,
        lo_aligned: snap(lo_x).is_some(),
        hi_aligned: snap(hi_x).is_some(),
    })
}

/// W(I) at sample period `h`.
pub fn exact_window(iv: &Interval, h: f64) -> Result<Offsets, WindowError> {
    let (a, b) = (iv.lo / h, iv.hi / h);
    to_offsets(
        first_index(a, iv.lo_open),
        last_index(b, iv.hi_open),
        a,
        b,
        WindowError::NoSamples,
    )
}

/// Whether offset 0 is in W(I), i.e. t itself is in t + I (used to fold Until/Release with a
/// constant operand, an equivalence that holds in both sampled and continuous time).
pub(crate) fn contains_zero(iv: &Interval, h: f64) -> bool {
    first_index(iv.lo / h, iv.lo_open) <= 0.0
}

/// The strictified window W_s(I) (`docs/semantics.md` §8, S2 and S3). Open and closed ends use the
/// same inequalities: the one-sample shift dominates the difference.
///
/// - existential: { j : a + h ≤ j·h ≤ b − h };
/// - universal: { j ≥ 0 : a − h ≤ j·h ≤ b + h }.
pub(crate) fn strict_window(iv: &Interval, h: f64, role: Role) -> Result<Offsets, WindowError> {
    let (a, b) = (iv.lo / h, iv.hi / h);
    match role {
        Role::Existential => to_offsets(
            first_index(a + 1.0, false),
            last_index(b - 1.0, false),
            a,
            b,
            WindowError::EmptyAfterStrictification,
        ),
        Role::Universal => to_offsets(
            first_index(a - 1.0, false),
            last_index(b + 1.0, false),
            a,
            b,
            WindowError::NoSamples,
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::Span;

    fn iv(lo: f64, hi: f64, lo_open: bool, hi_open: bool) -> Interval {
        Interval {
            lo,
            hi,
            lo_open,
            hi_open,
            span: Span::default(),
        }
    }
    fn w(o: Result<Offsets, WindowError>) -> (usize, usize) {
        let o = o.unwrap();
        (o.lo, o.hi)
    }

    #[test]
    fn exact_windows_honour_open_and_closed_ends() {
        let h = 0.05;
        assert_eq!(w(exact_window(&iv(0.0, 10.0, false, false), h)), (0, 200));
        assert_eq!(w(exact_window(&iv(10.0, 20.0, true, false), h)), (201, 400));
        assert_eq!(w(exact_window(&iv(10.0, 20.0, true, true), h)), (201, 399));
        assert_eq!(w(exact_window(&iv(10.0, 15.0, false, false), h)), (200, 300));
        assert_eq!(w(exact_window(&iv(10.0, 15.0, true, false), h)), (201, 300));
        // 0.3/0.05 is 5.999999999999999 in floating point.
        assert_eq!(w(exact_window(&iv(0.3, 0.7, false, false), h)), (6, 14));
        assert_eq!(w(exact_window(&iv(0.3, 0.7, true, true), h)), (7, 13));
    }

    #[test]
    fn non_aligned_ends_round_inward() {
        let o = exact_window(&iv(0.52, 1.01, false, false), 0.05).unwrap();
        assert_eq!((o.lo, o.hi), (11, 20));
        assert!(!o.lo_aligned && !o.hi_aligned);
        // Open or closed does not matter when no sample sits on the end.
        assert_eq!(w(exact_window(&iv(0.52, 1.01, true, true), 0.05)), (11, 20));
    }

    #[test]
    fn interval_between_samples_has_no_samples() {
        assert_eq!(
            exact_window(&iv(0.51, 0.54, false, false), 0.05),
            Err(WindowError::NoSamples)
        );
        assert_eq!(
            exact_window(&iv(0.5, 0.55, true, true), 0.05),
            Err(WindowError::NoSamples)
        );
        assert_eq!(w(exact_window(&iv(0.5, 0.55, true, false), 0.05)), (11, 11));
    }

    #[test]
    fn strict_windows_narrow_existential_and_widen_universal() {
        let h = 0.05;
        let i = iv(0.0, 6.0, false, false);
        assert_eq!(w(strict_window(&i, h, Role::Existential)), (1, 119));
        assert_eq!(w(strict_window(&i, h, Role::Universal)), (0, 121));
        let i = iv(10.0, 20.0, true, true);
        assert_eq!(w(strict_window(&i, h, Role::Existential)), (201, 399));
        assert_eq!(w(strict_window(&i, h, Role::Universal)), (199, 401));
        // Non-aligned: a + h ≤ j·h ≤ b − h with a = 0.52, b = 1.01.
        assert_eq!(
            w(strict_window(&iv(0.52, 1.01, false, false), h, Role::Existential)),
            (12, 19)
        );
        assert_eq!(
            w(strict_window(&iv(0.52, 1.01, false, false), h, Role::Universal)),
            (10, 21)
        );
        // Shorter than two periods: nothing survives.
        assert_eq!(
            strict_window(&iv(1.0, 1.09, false, false), h, Role::Existential),
            Err(WindowError::EmptyAfterStrictification)
        );
        assert_eq!(
            w(strict_window(&iv(1.0, 1.1, false, false), h, Role::Existential)),
            (21, 21)
        );
    }

    #[test]
    fn huge_intervals_are_rejected_not_overflowed() {
        assert_eq!(
            exact_window(&iv(0.0, 1e300, false, false), 0.05),
            Err(WindowError::TooLong)
        );
        assert_eq!(
            exact_window(&iv(0.0, f64::INFINITY, false, false), 0.05),
            Err(WindowError::TooLong)
        );
    }
}
