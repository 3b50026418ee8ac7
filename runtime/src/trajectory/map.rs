//! The affine map from the decision vector and initial states to every high-rate sample
//! (`docs/trajectories.md` §8): samples = L·x + offset(p₀, v₀).
//!
//! Per segment k and local sample j = 1 … H (s_j = j/H), one axis reads
//! q = A_j·p_{k−1} + B_j·p_k + C_j·v_{k−1}, with per-sample scalars that depend only on the
//! motion, Tf and H. They are tabulated once, so applying L or Lᵀ is a few multiply-adds per
//! sample and axis and no matrix is ever formed.

use super::constants::{FREE_VELOCITY_BASIS, STOP_AND_GO_BASIS, derivative, eval};
use super::error::TrajectoryError;
use super::layout::{Layout, expect_len};
use super::spline::{InitialState, Piece, Trajectory};
use crate::mission::Motion;

/// The weights of (p_{k−1}, p_k, v_{k−1}) in one sampled quantity at local sample
/// j = 1 … H, stored as q = carry·p_{k−1} + B_j·(p_k − p_{k−1}) + C_j·v_{k−1}: every
/// quantity's p_{k−1} weight is `carry − B_j` (carry = 1 for positions, 0 for derivatives),
/// and this form costs two multiply-adds per axis instead of three.
///
/// B and C are stored once per sample *coordinate* (each value three times, for x, y, z), so
/// the inner loops run over the segment's 3H contiguous coordinates in chunks of six (two
/// samples): element-wise, with no shuffling between axes, which is what SIMD wants.
#[derive(Clone, Debug)]
struct Table {
    carries: bool,
    b: Vec<f64>,
    c: Vec<f64>,
}

impl Table {
    fn with_capacity(carries: bool, h: usize) -> Self {
        Self {
            carries,
            b: Vec::with_capacity(3 * h),
            c: Vec::with_capacity(3 * h),
        }
    }
    fn push(&mut self, b: f64, c: f64) {
        self.b.extend([b; 3]);
        self.c.extend([c; 3]);
    }
}

/// L: the one definition of the waypoint-to-sample map, shared by the planner, the verifier and
/// generated code. Output slices follow [`crate::spec::SampleLayout`].
#[derive(Clone, Debug)]
pub struct SplineMap {
    layout: Layout,
    pos: Table,
    vel: Table,
    acc: Table,
}

impl SplineMap {
    /// Tabulates the basis at every sample offset of a segment, once, for `layout`.
    pub fn new(layout: Layout) -> Self {
        let h = layout.samples_per_segment();
        let tf = layout.waypoint_period();
        let basis = match layout.motion() {
            Motion::StopAndGo => STOP_AND_GO_BASIS,
            Motion::FreeVelocity => FREE_VELOCITY_BASIS,
        };
        let d1 = derivative(&basis);
        let d2 = derivative(&d1);
        let free = layout.motion() == Motion::FreeVelocity;
        let (mut pos, mut vel, mut acc) = (
            Table::with_capacity(true, h),
            Table::with_capacity(false, h),
            Table::with_capacity(false, h),
        );
        for j in 1..=h {
            // j/H rather than j·dt': the last sample of a segment is then exactly s = 1.
            let s = j as f64 / h as f64;
            let (p, dp, ddp) = (eval(&basis, s), eval(&d1, s) / tf, eval(&d2, s) / (tf * tf));
            if free {
                // p = p₀ + v₀t + P(s)(p_f − p₀ − v₀Tf), and its derivatives.
                pos.push(p, s * tf - tf * p);
                vel.push(dp, 1.0 - tf * dp);
                acc.push(ddp, -tf * ddp);
            } else {
                pos.push(p, 0.0);
                vel.push(dp, 0.0);
                acc.push(ddp, 0.0);
            }
        }
        Self { layout, pos, vel, acc }
    }

    /// The layout of the decision vector it maps.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Length of one output slice (positions, velocities or accelerations).
    pub fn output_len(&self) -> usize {
        self.layout.sample_layout().len()
    }

    /// Samples of positions (and optionally velocities and accelerations) of every drone:
    /// `pos_out = L_p·x + offset_p(init)`, likewise for the others. Slices are overwritten.
    ///
    /// Stop-and-go ignores `init[d].vel`: its splines start at rest (the feasibility rows reject
    /// a moving start). Sample 0 of each drone is its initial state.
    pub fn apply(
        &self,
        x: &[f64],
        init: &[InitialState],
        pos_out: &mut [f64],
        vel_out: Option<&mut [f64]>,
        acc_out: Option<&mut [f64]>,
    ) -> Result<(), TrajectoryError> {
        let l = &self.layout;
        l.check_x(x.len())?;
        l.check_init(init)?;
        let n = self.output_len();
        expect_len("position samples", n, pos_out.len())?;
        if let Some(v) = &vel_out {
            expect_len("velocity samples", n, v.len())?;
        }
        if let Some(a) = &acc_out {
            expect_len("acceleration samples", n, a.len())?;
        }
        let free = l.motion() == Motion::FreeVelocity;
        let start_vel = |d: usize| if free { init[d].vel } else { [0.0; 3] };
        self.fill(x, init, pos_out, &self.pos, |d| init[d].pos);
        if let Some(v) = vel_out {
            self.fill(x, init, v, &self.vel, start_vel);
        }
        if let Some(a) = acc_out {
            self.fill(x, init, a, &self.acc, |_| [0.0; 3]);
        }
        Ok(())
    }

    /// One quantity for all drones; `first` is its value at sample 0.
    fn fill(&self, x: &[f64], init: &[InitialState], out: &mut [f64], t: &Table, first: impl Fn(usize) -> [f64; 3]) {
        match (self.layout.motion(), t.carries) {
            (Motion::FreeVelocity, true) => self.fill_with::<true, true>(x, init, out, t, first),
            (Motion::FreeVelocity, false) => self.fill_with::<true, false>(x, init, out, t, first),
            (Motion::StopAndGo, true) => self.fill_with::<false, true>(x, init, out, t, first),
            (Motion::StopAndGo, false) => self.fill_with::<false, false>(x, init, out, t, first),
        }
    }

    // Monomorphised so that stop-and-go, whose C_j are zero, and derivatives, which carry no
    // p_{k−1}, skip those terms.
    #[inline(always)]
    fn fill_with<const FREE: bool, const CARRY: bool>(
        &self,
        x: &[f64],
        init: &[InitialState],
        out: &mut [f64],
        t: &Table,
        first: impl Fn(usize) -> [f64; 3],
    ) {
        let l = &self.layout;
        let (h, nseg, samples) = (l.samples_per_segment(), l.segments(), l.samples());
        let per = l.per_drone();
        for (d, (xd, od)) in x.chunks_exact(per).zip(out.chunks_exact_mut(3 * samples)).enumerate() {
            od[..3].copy_from_slice(&first(d));
            let (pd, vd) = xd.split_at(3 * nseg);
            let mut p0 = init[d].pos;
            let mut v0 = init[d].vel;
            for (k, (oseg, p1)) in od[3..].chunks_exact_mut(3 * h).zip(pd.chunks_exact(3)).enumerate() {
                let step: [f64; 6] = std::array::from_fn(|i| p1[i % 3] - p0[i % 3]);
                let base: [f64; 6] = std::array::from_fn(|i| if CARRY { p0[i % 3] } else { 0.0 });
                let vel: [f64; 6] = std::array::from_fn(|i| v0[i % 3]);
                let mut o6 = oseg.chunks_exact_mut(6);
                let mut b6 = t.b.chunks_exact(6);
                let mut c6 = t.c.chunks_exact(6);
                for ((o, b), c) in (&mut o6).zip(&mut b6).zip(&mut c6) {
                    for i in 0..6 {
                        o[i] = base[i] + b[i] * step[i];
                        if FREE {
                            o[i] += c[i] * vel[i];
                        }
                    }
                }
                // An odd H leaves one sample.
                let (o, b, c) = (o6.into_remainder(), b6.remainder(), c6.remainder());
                for i in 0..o.len() {
                    o[i] = base[i] + b[i] * step[i];
                    if FREE {
                        o[i] += c[i] * vel[i];
                    }
                }
                p0.copy_from_slice(p1);
                if FREE {
                    v0.copy_from_slice(&vd[3 * k..3 * k + 3]);
                }
            }
        }
    }

    /// `gx_out = Lᵀ·(gpos, gvel, gacc)`: the gradient of a function of the samples pulled back
    /// to the decision vector. Written, not added. The offset has no transpose, and sample 0
    /// (pure data) contributes nothing.
    pub fn apply_transpose(
        &self,
        gpos: &[f64],
        gvel: Option<&[f64]>,
        gacc: Option<&[f64]>,
        gx_out: &mut [f64],
    ) -> Result<(), TrajectoryError> {
        let l = &self.layout;
        l.check_x(gx_out.len())?;
        let n = self.output_len();
        expect_len("position gradient", n, gpos.len())?;
        if let Some(g) = gvel {
            expect_len("velocity gradient", n, g.len())?;
        }
        if let Some(g) = gacc {
            expect_len("acceleration gradient", n, g.len())?;
        }
        gx_out.fill(0.0);
        self.pull(gpos, &self.pos, gx_out);
        if let Some(g) = gvel {
            self.pull(g, &self.vel, gx_out);
        }
        if let Some(g) = gacc {
            self.pull(g, &self.acc, gx_out);
        }
        Ok(())
    }

    fn pull(&self, g: &[f64], t: &Table, gx: &mut [f64]) {
        match (self.layout.motion(), t.carries) {
            (Motion::FreeVelocity, true) => self.pull_with::<true, true>(g, t, gx),
            (Motion::FreeVelocity, false) => self.pull_with::<true, false>(g, t, gx),
            (Motion::StopAndGo, true) => self.pull_with::<false, true>(g, t, gx),
            (Motion::StopAndGo, false) => self.pull_with::<false, false>(g, t, gx),
        }
    }

    #[inline(always)]
    fn pull_with<const FREE: bool, const CARRY: bool>(&self, g: &[f64], t: &Table, gx: &mut [f64]) {
        let l = &self.layout;
        let (h, nseg, samples) = (l.samples_per_segment(), l.segments(), l.samples());
        for (gd, xd) in g.chunks_exact(3 * samples).zip(gx.chunks_exact_mut(l.per_drone())) {
            let (pd, vd) = xd.split_at_mut(3 * nseg);
            for (k, gseg) in gd[3..].chunks_exact(3 * h).enumerate() {
                // sg = Σ g (the carried p_{k−1}), sb = Σ B·g, sc = Σ C·g, as two samples' worth
                // of lanes that are folded per axis at the end.
                let mut sums = [[0.0; 6]; 3];
                let mut g6 = gseg.chunks_exact(6);
                let mut b6 = t.b.chunks_exact(6);
                let mut c6 = t.c.chunks_exact(6);
                for ((g, b), c) in (&mut g6).zip(&mut b6).zip(&mut c6) {
                    accumulate::<FREE, CARRY>(&mut sums, g, b, c);
                }
                accumulate::<FREE, CARRY>(&mut sums, g6.remainder(), b6.remainder(), c6.remainder());
                let [sg, sb, sc] = sums.map(|s| [s[0] + s[3], s[1] + s[4], s[2] + s[5]]);
                // Segment k (0-based) runs from waypoint k to k + 1; waypoint 0 is data.
                for ax in 0..3 {
                    pd[3 * k + ax] += sb[ax];
                    if k > 0 {
                        pd[3 * (k - 1) + ax] += sg[ax] - sb[ax];
                        if FREE {
                            vd[3 * (k - 1) + ax] += sc[ax];
                        }
                    }
                }
            }
        }
    }

    /// The waypoints of `drone` from the decision vector: (p_k, v_k), k = 0 … N, with the
    /// initial state first; velocities are zero for stop-and-go.
    pub fn waypoints(
        &self,
        x: &[f64],
        init: &[InitialState],
        drone: usize,
    ) -> Result<Vec<InitialState>, TrajectoryError> {
        let l = &self.layout;
        l.check_x(x.len())?;
        l.check_init(init)?;
        if drone >= l.drones() {
            return Err(TrajectoryError::IndexOutOfRange {
                what: "drone",
                index: drone,
                max: l.drones() - 1,
            });
        }
        let free = l.motion() == Motion::FreeVelocity;
        let mut w = Vec::with_capacity(l.segments() + 1);
        w.push(if free {
            init[drone]
        } else {
            InitialState::at_rest(init[drone].pos)
        });
        for k in 1..=l.segments() {
            let pos = std::array::from_fn(|a| x[l.pos(drone, k, a)]);
            let vel = std::array::from_fn(|a| l.vel(drone, k, a).map_or(0.0, |i| x[i]));
            w.push(InitialState { pos, vel });
        }
        Ok(w)
    }

    /// Each drone's spline as polynomial pieces: the same curve L samples.
    ///
    /// Segment k starts from the decision vector's v_{k−1}, as L does; if that disagrees with
    /// the previous segment's end velocity (consistency rows violated), the velocity jumps.
    pub fn trajectories(&self, x: &[f64], init: &[InitialState]) -> Result<Vec<Trajectory>, TrajectoryError> {
        let l = &self.layout;
        (0..l.drones())
            .map(|d| {
                let w = self.waypoints(x, init, d)?;
                let pieces = w
                    .windows(2)
                    .map(|s| Piece::segment(l.motion(), &s[0], s[1].pos, l.waypoint_period()))
                    .collect();
                Trajectory::new(pieces)
            })
            .collect()
    }
}

/// Adds one chunk (six coordinates, or the three of a last odd sample) into the lane sums.
#[inline(always)]
fn accumulate<const FREE: bool, const CARRY: bool>(s: &mut [[f64; 6]; 3], g: &[f64], b: &[f64], c: &[f64]) {
    for i in 0..g.len().min(6) {
        if CARRY {
            s[0][i] += g[i];
        }
        s[1][i] += b[i] * g[i];
        if FREE {
            s[2][i] += c[i] * g[i];
        }
    }
}
