//! The fleet as polynomial pieces, and each IR predicate as a polynomial per piece.
//!
//! Along one piece every predicate the IR has is polynomial in local time, or the square root
//! of one: an affine predicate is a combination of position (degree 5) or velocity (degree 4)
//! polynomials; a ball, a point distance or a separation compares ‖p_d − q‖ with a bound, whose
//! sign is that of the squared distance (degree 10) minus the squared bound.

use super::VerifyError;
use super::interval::Iv;
use super::poly::{IPoly, split_half};
use crate::check::formula::SignalKind;
use crate::ir::{NormTarget, PredFn, Predicate};
use std::cell::OnceCell;
use std::sync::OnceLock;
use stlc_runtime::trajectory::{Piece, Trajectory};

/// Relative tolerance for "the drones' pieces start and end together".
const JOINT_TOLERANCE: f64 = 1e-9;

/// Every drone's pieces, on one common sequence of segments.
#[derive(Clone, Debug)]
pub struct Fleet {
    pieces: Vec<Vec<Piece>>,
    /// Global start time of each segment, and the end of the last one.
    starts: Vec<f64>,
    /// Per drone, signal (position x, y, z, velocity x, y, z) and segment: the hull of the
    /// signal's Bernstein coefficients on the whole piece, when first read (see
    /// [`Fleet::signal_hull`]); every conjunct's predicates of one signal share it.
    hulls: Vec<OnceLock<Iv>>,
}

/// Signals per drone in [`Fleet`]'s hull table: three positions, three velocities.
const SIGNALS: usize = 6;

impl Fleet {
    /// The fleet of `trajectories` (one per drone, in the mission's drone order). All drones
    /// must have the same number of pieces with the same durations.
    pub fn new(trajectories: &[Trajectory]) -> Result<Fleet, VerifyError> {
        let first = trajectories.first().ok_or(VerifyError::NoDrones)?;
        let mut starts = vec![0.0];
        for p in first.pieces() {
            let t = starts.last().copied().unwrap_or(0.0) + p.duration;
            starts.push(t);
        }
        for (d, t) in trajectories.iter().enumerate() {
            if t.pieces().len() != first.pieces().len() {
                return Err(VerifyError::UnalignedPieces {
                    drone: d,
                    detail: format!("{} pieces, drone 0 has {}", t.pieces().len(), first.pieces().len()),
                });
            }
            for (k, (p, q)) in t.pieces().iter().zip(first.pieces()).enumerate() {
                if (p.duration - q.duration).abs() > JOINT_TOLERANCE * q.duration.max(1.0) {
                    return Err(VerifyError::UnalignedPieces {
                        drone: d,
                        detail: format!("piece {k} lasts {} s, drone 0's lasts {} s", p.duration, q.duration),
                    });
                }
                if p.coeffs.iter().flatten().any(|c| !c.is_finite()) {
                    return Err(VerifyError::NonFinite { drone: d, piece: k });
                }
            }
        }
        let segments = starts.len() - 1;
        Ok(Fleet {
            pieces: trajectories.iter().map(|t| t.pieces().to_vec()).collect(),
            starts,
            hulls: (0..trajectories.len() * SIGNALS * segments)
                .map(|_| OnceLock::new())
                .collect(),
        })
    }
    pub(crate) fn drones(&self) -> usize {
        self.pieces.len()
    }
    pub(crate) fn segments(&self) -> usize {
        self.starts.len() - 1
    }
    /// Global start of segment `k` (k = segments() gives the end of the plan).
    pub(crate) fn start(&self, k: usize) -> f64 {
        self.starts[k]
    }
    pub(crate) fn duration(&self) -> f64 {
        self.starts[self.segments()]
    }
    pub(crate) fn segment_duration(&self, k: usize) -> f64 {
        self.pieces[0][k].duration
    }
    fn axis(&self, drone: usize, k: usize, kind: SignalKind) -> IPoly {
        let c = &self.pieces[drone][k].coeffs;
        match kind {
            SignalKind::Pos(a) => IPoly::from_f64(&c[a as usize]),
            SignalKind::Vel(a) => IPoly::from_f64(&c[a as usize]).derivative(),
        }
    }
    /// An enclosure of signal `kind` of `drone` over the whole of segment `k` (the hull of its
    /// Bernstein coefficients there), computed once per fleet; `None` for an axis past z.
    pub(crate) fn signal_hull(&self, drone: usize, k: usize, kind: SignalKind) -> Option<Iv> {
        let s = match kind {
            SignalKind::Pos(a) if a < 3 => a as usize,
            SignalKind::Vel(a) if a < 3 => 3 + a as usize,
            _ => return None,
        };
        let slot = self.hulls.get((drone * SIGNALS + s) * self.segments() + k)?;
        Some(*slot.get_or_init(|| {
            let d = self.segment_duration(k);
            let whole = Iv {
                lo: d.next_down(),
                hi: d.next_up(),
            };
            self.axis(drone, k, kind).range_on(Iv::ZERO, whole)
        }))
    }
    fn position(&self, drone: usize, k: usize) -> [IPoly; 3] {
        std::array::from_fn(|a| IPoly::from_f64(&self.pieces[drone][k].coeffs[a]))
    }
}

/// A predicate along one segment, in local time.
#[derive(Clone, Debug)]
pub(crate) struct PredPoly {
    pub(crate) form: PredForm,
    /// The segment's duration.
    duration: f64,
    /// Computed when first read (the whole-piece hulls do not need it): the derivative of the
    /// polynomial whose monotonicity is μ's (the affine polynomial, or the squared distance),
    /// and a bound on its own derivative over the segment.
    shape: OnceCell<Shape>,
}

#[derive(Clone, Debug)]
struct Shape {
    slope: IPoly,
    curvature: f64,
}

/// The shape of μ along a segment.
#[derive(Clone, Debug)]
pub(crate) enum PredForm {
    /// μ(τ) is this polynomial (margin included).
    Affine(IPoly),
    /// μ(τ) = sign·√sq(τ) + offset (margin included in the offset).
    Norm { sq: IPoly, sign: f64, offset: Iv },
}

impl PredPoly {
    /// Whether `fleet` has every drone `p` reads.
    fn check(p: &Predicate, fleet: &Fleet) -> Result<(), VerifyError> {
        for d in p.drones() {
            if d >= fleet.drones() {
                return Err(VerifyError::MissingDrone {
                    drone: d,
                    drones: fleet.drones(),
                });
            }
        }
        Ok(())
    }

    /// `p` on segment `k`; the fleet must have its drones ([`PredPoly::check`]).
    fn of(p: &Predicate, fleet: &Fleet, k: usize) -> PredPoly {
        let form = match &p.func {
            PredFn::Affine { terms, constant } => {
                let mut acc = IPoly::constant(Iv::point(*constant) - Iv::point(p.margin));
                for (sig, c) in terms {
                    acc = acc.add(&fleet.axis(sig.drone, k, sig.kind).scale(Iv::point(*c)));
                }
                PredForm::Affine(acc)
            }
            PredFn::Norm {
                drone,
                target,
                sign,
                offset,
                planar,
            } => {
                let p_d = fleet.position(*drone, k);
                let diff: [IPoly; 3] = match target {
                    NormTarget::Drone(e) => {
                        let p_e = fleet.position(*e, k);
                        std::array::from_fn(|a| p_d[a].add(&p_e[a].scale(Iv::point(-1.0))))
                    }
                    NormTarget::Point(q) => std::array::from_fn(|a| p_d[a].add(&IPoly::constant(Iv::point(-q[a])))),
                };
                // A cylinder's side is the distance in the plane: z left out.
                let axes = if *planar { &diff[..2] } else { &diff[..] };
                let sq = axes.iter().fold(IPoly::constant(Iv::ZERO), |acc, d| acc.add(&d.mul(d)));
                PredForm::Norm {
                    sq,
                    sign: *sign,
                    offset: Iv::point(*offset) - Iv::point(p.margin),
                }
            }
        };
        PredPoly {
            form,
            duration: fleet.segment_duration(k),
            shape: OnceCell::new(),
        }
    }

    /// The polynomial whose monotonicity is μ's: the affine form, or the squared distance.
    fn base(&self) -> &IPoly {
        match &self.form {
            PredForm::Affine(p) => p,
            PredForm::Norm { sq, .. } => sq,
        }
    }

    fn shape(&self) -> &Shape {
        self.shape.get_or_init(|| {
            let slope = self.base().derivative();
            let bend = slope.derivative().range_on(Iv::ZERO, Iv::point(self.duration));
            Shape {
                curvature: bend.lo.abs().max(bend.hi.abs()),
                slope,
            }
        })
    }

    /// Whether μ is certainly monotone on local times `x0 + w·u`, u ∈ [0, 1]: its (base
    /// polynomial's) slope at the middle exceeds what the curvature bound lets it change over
    /// half the cell. Then μ's minimum over the closed cell is at one of its ends.
    pub(crate) fn monotone_on(&self, x0: Iv, w: Iv) -> bool {
        let shape = self.shape();
        let mid = x0 + w.scale(0.5);
        let s = shape.slope.eval(mid);
        let change = (Iv::point(shape.curvature) * w.scale(0.5)).hi;
        s.lo > change || s.hi < -change
    }

    /// A polynomial with the sign of μ, or the constant sign of μ on the whole segment.
    pub(crate) fn sign_poly(&self) -> SignSource {
        match &self.form {
            PredForm::Affine(p) => SignSource::Poly(p.clone()),
            // μ = √sq + r ≥ 0 ⇔ √sq ≥ −r: always when −r < 0, else sq − r² ≥ 0.
            PredForm::Norm { sq, sign, offset } if *sign > 0.0 => {
                if offset.is_pos() {
                    SignSource::Positive
                } else {
                    // An r straddling 0 gives r² ∋ 0 with a negative lower end: sq − r² can then
                    // be certified negative only where sq < 0, which never happens.
                    SignSource::Poly(sq.add(&IPoly::constant(-(*offset * *offset))))
                }
            }
            // μ = r − √sq ≥ 0 ⇔ √sq ≤ r: never when r < 0, else r² − sq ≥ 0.
            PredForm::Norm { sq, offset, .. } => {
                if offset.is_neg() {
                    SignSource::Negative
                } else {
                    SignSource::Poly(IPoly::constant(*offset * *offset).add(&sq.scale(Iv::point(-1.0))))
                }
            }
        }
    }

    /// An enclosure of μ at every local time in `x`.
    pub(crate) fn value_at(&self, x: Iv) -> Iv {
        match &self.form {
            PredForm::Affine(p) => p.eval(x),
            PredForm::Norm { sq, sign, offset } => {
                let n = sq.eval(x).sqrt();
                (if *sign > 0.0 { n } else { -n }) + *offset
            }
        }
    }

    /// A cheap enclosure of μ over local times `x0 + w·u`, u ∈ [0, 1]: the base polynomial
    /// (affine form or squared distance) by Taylor's theorem about the middle c,
    /// base(c) ± (|base′(c)|·r + K·r²/2) with r = w/2 and K the segment's curvature bound, then
    /// μ from it. Two Horner evaluations instead of one per grid element: the bound's pruning
    /// pass uses it to see which elements can matter.
    pub(crate) fn enclosure_on(&self, x0: Iv, w: Iv) -> Iv {
        let shape = self.shape();
        let r = w.scale(0.5);
        let c = x0 + r;
        let s = shape.slope.eval(c);
        let steep = Iv::point(s.lo.abs().max(s.hi.abs()));
        let rad = (steep * r + (Iv::point(shape.curvature) * (r * r)).scale(0.5)).hi;
        let enc = self.base().eval(c) + Iv { lo: -rad, hi: rad };
        match &self.form {
            PredForm::Affine(_) => enc,
            PredForm::Norm { sign, offset, .. } => {
                let n = enc.sqrt();
                (if *sign > 0.0 { n } else { -n }) + *offset
            }
        }
    }

    /// An enclosure of μ over local times `x0 + w·u`, u ∈ [0, 1], from the hull of the base
    /// polynomial's Bernstein coefficients: tighter than [`PredPoly::enclosure_on`] on long
    /// intervals (a whole piece), at the price of a reparametrisation.
    pub(crate) fn hull_on(&self, x0: Iv, w: Iv) -> Iv {
        match &self.form {
            PredForm::Affine(p) => p.range_on(x0, w),
            PredForm::Norm { sq, sign, offset } => {
                let n = sq.range_on(x0, w).sqrt();
                (if *sign > 0.0 { n } else { -n }) + *offset
            }
        }
    }

    /// A lower bound of μ over local times `x0 + w·u`, u ∈ [0, 1].
    pub(crate) fn lower_on(&self, x0: Iv, w: Iv) -> f64 {
        match &self.form {
            PredForm::Affine(p) => refined(&p.reparam(x0, w).bernstein(), true, REFINE),
            PredForm::Norm { sq, sign, offset } => {
                let b = sq.reparam(x0, w).bernstein();
                if *sign > 0.0 {
                    (Iv::point(refined(&b, true, REFINE)).sqrt() + *offset).lo
                } else {
                    (-Iv::point(refined(&b, false, REFINE)).sqrt() + *offset).lo
                }
            }
        }
    }
}

/// Bisections spent on a cell whose Bernstein bound is not attained at an end.
const REFINE: u32 = 3;

/// The lowest (`lower`) or highest Bernstein coefficient end, refined by de Casteljau where
/// the extreme coefficient is interior: the end coefficients are the polynomial's values, so
/// a bound set by them is already tight, and each halving cuts the rest by about four.
fn refined(b: &[Iv], lower: bool, depth: u32) -> f64 {
    let key = |c: &Iv| if lower { c.lo } else { -c.hi };
    let m = min_key(b, &key, depth);
    if lower { m } else { -m }
}

fn min_key(b: &[Iv], key: &impl Fn(&Iv) -> f64, depth: u32) -> f64 {
    let n = b.len() - 1;
    let ends = key(&b[0]).min(key(&b[n]));
    let inner = b.iter().map(key).fold(f64::INFINITY, f64::min);
    if inner >= ends || depth == 0 {
        return inner;
    }
    let (l, r) = split_half(b);
    min_key(&l, key, depth - 1).min(min_key(&r, key, depth - 1))
}

/// Every predicate node of `ir` as polynomials, one per segment, each built when first read
/// and then kept: read by both the exact satisfaction sets and the robustness bound, which
/// (through the windows and the pruning of the bound) often reads a predicate on only some
/// of the segments.
pub(crate) struct PredPolys<'a> {
    fleet: &'a Fleet,
    /// Per node: its predicate (`None` for other nodes) and its polynomials so far.
    nodes: Vec<(Option<&'a Predicate>, Vec<OnceCell<PredPoly>>)>,
}

/// One predicate node's polynomials, segment by segment.
#[derive(Clone, Copy)]
pub(crate) struct NodePolys<'p> {
    fleet: &'p Fleet,
    pred: Option<&'p Predicate>,
    polys: &'p [OnceCell<PredPoly>],
}

impl<'p> NodePolys<'p> {
    /// Segments (0 for a node that is not a predicate).
    pub(crate) fn len(&self) -> usize {
        self.polys.len()
    }
    /// An enclosure of μ over the whole of segment `k` without μ's own polynomial, for an
    /// affine predicate of one signal, c·s + r: c·S + r from the signal's hull S
    /// ([`Fleet::signal_hull`], shared by every predicate that reads the signal). `None` for
    /// other predicates.
    pub(crate) fn segment_enclosure(&self, k: usize) -> Option<Iv> {
        let p = self.pred?;
        match &p.func {
            PredFn::Affine { terms, constant } if terms.len() == 1 => {
                let (sig, c) = &terms[0];
                let hull = self.fleet.signal_hull(sig.drone, k, sig.kind)?;
                Some(hull * Iv::point(*c) + (Iv::point(*constant) - Iv::point(p.margin)))
            }
            _ => None,
        }
    }
    /// The predicate on segment `k`.
    pub(crate) fn get(&self, k: usize) -> &'p PredPoly {
        let pred = self.pred.expect("only predicate nodes have polynomials");
        self.polys[k].get_or_init(|| PredPoly::of(pred, self.fleet, k))
    }
}

impl<'a> PredPolys<'a> {
    /// The predicates of `ir` on `fleet`; an error when one reads a drone the fleet lacks
    /// (the first such predicate node).
    pub(crate) fn new(ir: &'a crate::ir::Ir, fleet: &'a Fleet) -> Result<PredPolys<'a>, VerifyError> {
        let nodes = ir
            .nodes
            .iter()
            .map(|n| match &n.kind {
                crate::ir::NodeKind::Pred(p) => {
                    // No segments, nothing read: as when every piece's polynomial was built
                    // at once, which checked the drones on the first.
                    if fleet.segments() > 0 {
                        PredPoly::check(p, fleet)?;
                    }
                    Ok((Some(p), (0..fleet.segments()).map(|_| OnceCell::new()).collect()))
                }
                _ => Ok((None, Vec::new())),
            })
            .collect::<Result<_, VerifyError>>()?;
        Ok(PredPolys { fleet, nodes })
    }

    /// Node `id`'s polynomials.
    pub(crate) fn node(&self, id: usize) -> NodePolys<'_> {
        let (pred, polys) = &self.nodes[id];
        NodePolys {
            fleet: self.fleet,
            pred: *pred,
            polys,
        }
    }
}

/// Where the sign of a predicate on a segment comes from.
#[derive(Clone, Debug)]
pub(crate) enum SignSource {
    Poly(IPoly),
    Positive,
    Negative,
}
