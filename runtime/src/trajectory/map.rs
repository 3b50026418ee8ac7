//! The affine map from the decision vector and initial states to every high-rate sample
//! (trajectories.md §7): samples = L·x + offset(p₀, v₀).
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

/// Weights of (p_{k−1}, p_k, v_{k−1}) in one sampled quantity.
#[derive(Clone, Debug, Default)]
struct Table {
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
}

impl Table {
    fn with_capacity(h: usize) -> Self {
        Self {
            a: Vec::with_capacity(h),
            b: Vec::with_capacity(h),
            c: Vec::with_capacity(h),
        }
    }
    fn push(&mut self, a: f64, b: f64, c: f64) {
        self.a.push(a);
        self.b.push(b);
        self.c.push(c);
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
            Table::with_capacity(h),
            Table::with_capacity(h),
            Table::with_capacity(h),
        );
        for j in 1..=h {
            // j/H rather than j·dt': the last sample of a segment is then exactly s = 1.
            let s = j as f64 / h as f64;
            let (p, dp, ddp) = (eval(&basis, s), eval(&d1, s) / tf, eval(&d2, s) / (tf * tf));
            if free {
                // p = p₀ + v₀t + P(s)(p_f − p₀ − v₀Tf), and its derivatives.
                pos.push(1.0 - p, p, s * tf - tf * p);
                vel.push(-dp, dp, 1.0 - tf * dp);
                acc.push(-ddp, ddp, -tf * ddp);
            } else {
                pos.push(1.0 - p, p, 0.0);
                vel.push(-dp, dp, 0.0);
                acc.push(-ddp, ddp, 0.0);
            }
        }
        Self {
            layout,
            pos,
            vel,
            acc,
        }
    }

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
    #[inline]
    fn fill(
        &self,
        x: &[f64],
        init: &[InitialState],
        out: &mut [f64],
        t: &Table,
        first: impl Fn(usize) -> [f64; 3],
    ) {
        let l = &self.layout;
        let (h, nseg, samples) = (l.samples_per_segment(), l.segments(), l.samples());
        let free = l.motion() == Motion::FreeVelocity;
        let per = l.per_drone();
        let vel_base = 3 * nseg;
        for (d, (xd, od)) in x
            .chunks_exact(per)
            .zip(out.chunks_exact_mut(3 * samples))
            .enumerate()
        {
            od[..3].copy_from_slice(&first(d));
            let mut p0 = init[d].pos;
            let mut v0 = if free { init[d].vel } else { [0.0; 3] };
            for (k, oseg) in od[3..].chunks_exact_mut(3 * h).enumerate() {
                let p1: [f64; 3] = xd[3 * k..3 * k + 3].try_into().expect("chunk of 3");
                for (j, o) in oseg.chunks_exact_mut(3).enumerate() {
                    let (a, b, c) = (t.a[j], t.b[j], t.c[j]);
                    o[0] = a * p0[0] + b * p1[0] + c * v0[0];
                    o[1] = a * p0[1] + b * p1[1] + c * v0[1];
                    o[2] = a * p0[2] + b * p1[2] + c * v0[2];
                }
                p0 = p1;
                if free {
                    v0 = xd[vel_base + 3 * k..vel_base + 3 * k + 3]
                        .try_into()
                        .expect("chunk of 3");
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

    #[inline]
    fn pull(&self, g: &[f64], t: &Table, gx: &mut [f64]) {
        let l = &self.layout;
        let (h, nseg, samples) = (l.samples_per_segment(), l.segments(), l.samples());
        let free = l.motion() == Motion::FreeVelocity;
        let per = l.per_drone();
        let vel_base = 3 * nseg;
        for (gd, xd) in g.chunks_exact(3 * samples).zip(gx.chunks_exact_mut(per)) {
            for (k, gseg) in gd[3..].chunks_exact(3 * h).enumerate() {
                let (mut sa, mut sb, mut sc) = ([0.0; 3], [0.0; 3], [0.0; 3]);
                for (j, gj) in gseg.chunks_exact(3).enumerate() {
                    let (a, b, c) = (t.a[j], t.b[j], t.c[j]);
                    for ax in 0..3 {
                        sa[ax] += a * gj[ax];
                        sb[ax] += b * gj[ax];
                        sc[ax] += c * gj[ax];
                    }
                }
                // Segment k (0-based) runs from waypoint k to k + 1; waypoint 0 is data.
                for ax in 0..3 {
                    xd[3 * k + ax] += sb[ax];
                    if k > 0 {
                        xd[3 * (k - 1) + ax] += sa[ax];
                        if free {
                            xd[vel_base + 3 * (k - 1) + ax] += sc[ax];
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
    pub fn trajectories(
        &self,
        x: &[f64],
        init: &[InitialState],
    ) -> Result<Vec<Trajectory>, TrajectoryError> {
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
