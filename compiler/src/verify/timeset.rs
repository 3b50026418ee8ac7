//! Sets of instants as finite unions of intervals with open or closed ends, and the dense-time
//! operators of Maler and Ničković on them.
//!
//! The verifier computes two sets per subformula: an *inner* one, contained in the true
//! satisfaction set, and an *outer* one, containing it. The operators are monotone, so
//! applying them to inner (outer) operands gives inner (outer) results, provided every
//! computed endpoint is rounded the right way: inward for inner sets, outward for outer ones
//! ([`Dir`]). Complement swaps the two.

use crate::ir::Interval;

/// An interval of time, possibly a single instant; empty ones never appear in a [`TimeSet`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Span {
    pub(crate) lo: f64,
    pub(crate) hi: f64,
    pub(crate) lo_closed: bool,
    pub(crate) hi_closed: bool,
}

impl Span {
    pub(crate) fn closed(lo: f64, hi: f64) -> Span {
        Span {
            lo,
            hi,
            lo_closed: true,
            hi_closed: true,
        }
    }
    pub(crate) fn is_empty(&self) -> bool {
        !(self.lo < self.hi || (self.lo == self.hi && self.lo_closed && self.hi_closed))
    }
    pub(crate) fn contains(&self, t: f64) -> bool {
        (self.lo < t || (self.lo == t && self.lo_closed)) && (t < self.hi || (t == self.hi && self.hi_closed))
    }
}

/// Which side an approximation errs on, and so which way its endpoints round.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Dir {
    /// Contained in the true set: endpoints round inward.
    Inner,
    /// Contains the true set: endpoints round outward.
    Outer,
}

impl Dir {
    pub(crate) fn flip(self) -> Dir {
        match self {
            Dir::Inner => Dir::Outer,
            Dir::Outer => Dir::Inner,
        }
    }
}

/// a − b rounded down and up: the neighbours of the nearest result unless it is exact
/// (Knuth's two-sum gives the rounding error exactly).
fn sub_bounds(a: f64, b: f64) -> (f64, f64) {
    let s = a - b;
    let bb = s - a;
    let err = (a - (s - bb)) + (-b - bb);
    if !s.is_finite() || err == 0.0 {
        (s, s)
    } else if err < 0.0 {
        (s.next_down(), s)
    } else {
        (s, s.next_up())
    }
}

/// A finite union of disjoint, non-touching intervals in increasing order.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct TimeSet {
    spans: Vec<Span>,
}

impl TimeSet {
    #[cfg(test)]
    pub(crate) fn empty() -> TimeSet {
        TimeSet::default()
    }
    pub(crate) fn from_spans(mut spans: Vec<Span>) -> TimeSet {
        spans.retain(|s| !s.is_empty());
        spans.sort_by(|a, b| a.lo.total_cmp(&b.lo).then(b.lo_closed.cmp(&a.lo_closed)));
        let mut out: Vec<Span> = Vec::with_capacity(spans.len());
        for s in spans {
            match out.last_mut() {
                Some(c) if s.lo < c.hi || (s.lo == c.hi && (c.hi_closed || s.lo_closed)) => {
                    if s.hi > c.hi {
                        c.hi = s.hi;
                        c.hi_closed = s.hi_closed;
                    } else if s.hi == c.hi {
                        c.hi_closed |= s.hi_closed;
                    }
                }
                _ => out.push(s),
            }
        }
        TimeSet { spans: out }
    }
    pub(crate) fn spans(&self) -> &[Span] {
        &self.spans
    }
    #[cfg(test)]
    pub(crate) fn is_empty(&self) -> bool {
        self.spans.is_empty()
    }
    pub(crate) fn contains(&self, t: f64) -> bool {
        let i = self.spans.partition_point(|s| s.hi < t);
        self.spans.get(i).is_some_and(|s| s.contains(t))
    }
    pub(crate) fn union(&self, o: &TimeSet) -> TimeSet {
        let mut v = self.spans.clone();
        v.extend_from_slice(&o.spans);
        TimeSet::from_spans(v)
    }
    pub(crate) fn intersect(&self, o: &TimeSet) -> TimeSet {
        let (mut i, mut j) = (0, 0);
        let mut out = Vec::new();
        while i < self.spans.len() && j < o.spans.len() {
            let (a, b) = (self.spans[i], o.spans[j]);
            let (lo, lo_closed) = if a.lo > b.lo {
                (a.lo, a.lo_closed)
            } else if b.lo > a.lo {
                (b.lo, b.lo_closed)
            } else {
                (a.lo, a.lo_closed && b.lo_closed)
            };
            let (hi, hi_closed) = if a.hi < b.hi {
                (a.hi, a.hi_closed)
            } else if b.hi < a.hi {
                (b.hi, b.hi_closed)
            } else {
                (a.hi, a.hi_closed && b.hi_closed)
            };
            let s = Span {
                lo,
                hi,
                lo_closed,
                hi_closed,
            };
            if !s.is_empty() {
                out.push(s);
            }
            let a_first = a.hi < b.hi || (a.hi == b.hi && !a.hi_closed);
            let b_first = b.hi < a.hi || (a.hi == b.hi && !b.hi_closed);
            match (a_first, b_first) {
                (true, false) => i += 1,
                (false, true) => j += 1,
                _ => {
                    i += 1;
                    j += 1;
                }
            }
        }
        TimeSet::from_spans(out)
    }
    /// The complement within `domain`.
    pub(crate) fn complement(&self, domain: Span) -> TimeSet {
        let inside = self.intersect(&TimeSet::from_spans(vec![domain]));
        let mut out = Vec::with_capacity(inside.spans.len() + 1);
        let (mut lo, mut lo_closed) = (domain.lo, domain.lo_closed);
        for s in &inside.spans {
            out.push(Span {
                lo,
                hi: s.lo,
                lo_closed,
                hi_closed: !s.lo_closed,
            });
            lo = s.hi;
            lo_closed = !s.hi_closed;
        }
        out.push(Span {
            lo,
            hi: domain.hi,
            lo_closed,
            hi_closed: domain.hi_closed,
        });
        TimeSet::from_spans(out)
    }
    /// { t : (t + I) ∩ self ≠ ∅ }, the satisfaction set of ◇_I: each interval J becomes the
    /// Minkowski difference J − I, closed at an end only where both J and I are.
    pub(crate) fn eventually(&self, iv: &Interval, dir: Dir) -> TimeSet {
        let spans = self
            .spans
            .iter()
            .map(|j| {
                let (lo_d, lo_u) = sub_bounds(j.lo, iv.hi);
                let (hi_d, hi_u) = sub_bounds(j.hi, iv.lo);
                let closed_lo = j.lo_closed && !iv.hi_open;
                let closed_hi = j.hi_closed && !iv.lo_open;
                match dir {
                    Dir::Outer => Span {
                        lo: lo_d,
                        hi: hi_u,
                        lo_closed: closed_lo || lo_d < lo_u,
                        hi_closed: closed_hi || hi_d < hi_u,
                    },
                    Dir::Inner => Span {
                        lo: lo_u,
                        hi: hi_d,
                        lo_closed: closed_lo && lo_d == lo_u,
                        hi_closed: closed_hi && hi_d == hi_u,
                    },
                }
            })
            .collect();
        TimeSet::from_spans(spans)
    }
    /// { t : t + I ⊆ self } within `domain` (instants whose window leaves the domain count
    /// as satisfied; the horizon check keeps them out of every evaluation from t = 0).
    pub(crate) fn always(&self, iv: &Interval, dir: Dir, domain: Span) -> TimeSet {
        self.complement(domain).eventually(iv, dir.flip()).complement(domain)
    }
    /// The satisfaction set of `self U_I rhs` with the Until convention of the paper's
    /// Definition 2.2: rhs at some t' ∈ t + I and self on [t, t').
    ///
    /// For a maximal interval J of `self` and t ∈ J, [t, t') ⊆ `self` exactly when
    /// t' ≤ sup J, so the instants of J that satisfy the Until are J ∩ ◇_I(rhs ∩ J̄), with J̄ the
    /// interval J closed at its right end. Outside `self` only t' = t can work, which needs
    /// 0 ∈ I and rhs at t.
    pub(crate) fn until(&self, rhs: &TimeSet, iv: &Interval, dir: Dir) -> TimeSet {
        let mut out = Vec::new();
        for j in &self.spans {
            let jbar = TimeSet::from_spans(vec![Span { hi_closed: true, ..*j }]);
            let reach = rhs.intersect(&jbar).eventually(iv, dir);
            out.extend(reach.intersect(&TimeSet::from_spans(vec![*j])).spans);
        }
        if iv.lo == 0.0 && !iv.lo_open {
            out.extend_from_slice(&rhs.spans);
        }
        TimeSet::from_spans(out)
    }
    /// `self R_I rhs` = ¬(¬self U_I ¬rhs), within `domain`.
    pub(crate) fn release(&self, rhs: &TimeSet, iv: &Interval, dir: Dir, domain: Span) -> TimeSet {
        let (a, b) = (self.complement(domain), rhs.complement(domain));
        a.until(&b, iv, dir.flip()).complement(domain)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sec(lo: f64, hi: f64, lo_open: bool, hi_open: bool) -> Interval {
        Interval {
            lo,
            hi,
            lo_open,
            hi_open,
            span: crate::source::Span::default(),
        }
    }
    fn sp(lo: f64, hi: f64, lo_closed: bool, hi_closed: bool) -> Span {
        Span {
            lo,
            hi,
            lo_closed,
            hi_closed,
        }
    }

    #[test]
    fn normalisation_merges_touching_intervals_only_when_a_point_joins_them() {
        let s = TimeSet::from_spans(vec![
            sp(2.0, 3.0, true, false),
            sp(0.0, 1.0, true, false),
            sp(1.0, 2.0, false, true),
        ]);
        // [0,1) and (1,2] do not touch (1 is missing); (1,2] and [2,3) merge.
        assert_eq!(s.spans(), &[sp(0.0, 1.0, true, false), sp(1.0, 3.0, false, false)]);
        assert!(!s.contains(1.0) && s.contains(2.0) && !s.contains(3.0));
        let p = TimeSet::from_spans(vec![sp(1.0, 1.0, true, true), sp(0.0, 1.0, true, false)]);
        assert_eq!(p.spans(), &[sp(0.0, 1.0, true, true)]);
        assert!(TimeSet::from_spans(vec![sp(1.0, 1.0, true, false)]).is_empty());
    }

    #[test]
    fn intersection_and_complement_respect_ends() {
        let a = TimeSet::from_spans(vec![sp(0.0, 2.0, true, true), sp(3.0, 5.0, false, true)]);
        let b = TimeSet::from_spans(vec![sp(2.0, 4.0, true, false)]);
        assert_eq!(
            a.intersect(&b).spans(),
            &[sp(2.0, 2.0, true, true), sp(3.0, 4.0, false, false)]
        );
        let c = a.complement(Span::closed(0.0, 6.0));
        assert_eq!(c.spans(), &[sp(2.0, 3.0, false, true), sp(5.0, 6.0, false, true)]);
        assert_eq!(c.complement(Span::closed(0.0, 6.0)), a);
    }

    #[test]
    fn eventually_is_the_minkowski_difference() {
        let goal = TimeSet::from_spans(vec![sp(3.0, 4.0, true, true)]);
        // ◇_[0,6] from [3,4]: [−3, 4].
        let e = goal.eventually(&sec(0.0, 6.0, false, false), Dir::Outer);
        assert!(e.contains(0.0) && e.contains(4.0) && !e.contains(4.0 + 1e-9));
        // ◇_(5,10) from [3,4]: (−7, −1).
        let e = goal.eventually(&sec(5.0, 10.0, true, true), Dir::Inner);
        assert!(!e.contains(-1.0) && e.contains(-1.0 - 1e-9) && !e.contains(-7.0));
        // An open witness interval and a closed window: (3,4) − [0,3] = (0, 4).
        let open = TimeSet::from_spans(vec![sp(3.0, 4.0, false, false)]);
        let e = open.eventually(&sec(0.0, 3.0, false, false), Dir::Inner);
        assert!(!e.contains(0.0) && e.contains(1e-12));
    }

    #[test]
    fn always_needs_the_whole_window() {
        let dom = Span::closed(0.0, 10.0);
        let s = TimeSet::from_spans(vec![sp(0.0, 5.0, true, false)]);
        let a = s.always(&sec(0.0, 2.0, false, false), Dir::Inner, dom);
        // t + [0,2] ⊆ [0,5) ⇔ t < 3.
        assert!(a.contains(0.0) && a.contains(2.999) && !a.contains(3.0));
        let a = s.always(&sec(0.0, 2.0, false, true), Dir::Outer, dom);
        // t + [0,2) ⊆ [0,5) ⇔ t ≤ 3.
        assert!(a.contains(3.0) && !a.contains(3.0 + 1e-9));
    }

    #[test]
    fn until_follows_the_closed_open_convention() {
        let iv = sec(0.0, 1.0, false, false);
        // φ₁ false only at t = 0, φ₂ true only at t = 0.5: violated at 0 (φ₁ must hold at t).
        let p = TimeSet::from_spans(vec![sp(0.0, 10.0, false, true)]);
        let q = TimeSet::from_spans(vec![sp(0.5, 0.5, true, true)]);
        assert!(!p.until(&q, &iv, Dir::Outer).contains(0.0));
        // φ₁ true on [0, 0.5) and false at 0.5, where φ₂ holds: satisfied.
        let p = TimeSet::from_spans(vec![sp(0.0, 0.5, true, false)]);
        assert!(p.until(&q, &iv, Dir::Inner).contains(0.0));
        // ... but not if φ₁ stops earlier.
        let p = TimeSet::from_spans(vec![sp(0.0, 0.4, true, true)]);
        assert!(!p.until(&q, &iv, Dir::Outer).contains(0.0));
        // 0 ∈ I: φ₂ at t is enough.
        let q0 = TimeSet::from_spans(vec![sp(0.0, 0.0, true, true)]);
        assert!(TimeSet::empty().until(&q0, &iv, Dir::Inner).contains(0.0));
        assert!(
            !TimeSet::empty()
                .until(&q0, &sec(0.0, 1.0, true, false), Dir::Outer)
                .contains(0.0)
        );
    }

    #[test]
    fn release_is_the_dual_of_until() {
        let dom = Span::closed(0.0, 10.0);
        let iv = sec(1.0, 3.0, false, false);
        // φ₂ fails at 2, φ₁ holds at 1.5 (before it): the release holds at 0.
        let p = TimeSet::from_spans(vec![sp(1.5, 1.5, true, true)]);
        let q = TimeSet::from_spans(vec![sp(0.0, 2.0, true, false), sp(2.0, 10.0, false, true)]);
        assert!(p.release(&q, &iv, Dir::Inner, dom).contains(0.0));
        // Without φ₁ it fails.
        assert!(!TimeSet::empty().release(&q, &iv, Dir::Outer, dom).contains(0.0));
    }

    #[test]
    fn rounding_goes_the_right_way() {
        // 1 − 1e-20 rounds to 1; the true difference lies just below.
        assert_eq!(sub_bounds(1.0, 1e-20), (1.0f64.next_down(), 1.0));
        // −1 − 1e-20 rounds to −1; the true difference lies just below.
        assert_eq!(sub_bounds(-1.0, 1e-20), ((-1.0f64).next_down(), -1.0));
        // Sterbenz: 0.3 − 0.2 is exact.
        let (d, u) = sub_bounds(0.3, 0.2);
        assert_eq!(d, u);
        let s = TimeSet::from_spans(vec![sp(1.0, 2.0, true, true)]);
        let iv = sec(1e-20, 3.0, false, false);
        let inner = s.eventually(&iv, Dir::Inner).spans()[0];
        let outer = s.eventually(&iv, Dir::Outer).spans()[0];
        assert_eq!((inner.lo, outer.lo), (-2.0, -2.0));
        assert!(outer.hi > inner.hi && inner.hi < 2.0 && !inner.hi_closed);
    }
}
