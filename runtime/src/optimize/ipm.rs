//! A dense primal-dual interior-point method (Mehrotra predictor–corrector) for the small QPs
//! of one (drone, axis) block:
//!
//! minimise ½dᵀPd + qᵀd subject to G·d ≤ h (dense rows), ±d_i ≤ b (bounds), E·d = e.
//!
//! The blocks have a few dozen variables, so the normal matrix P + GᵀWG (W = Z·S⁻¹) is formed
//! and factored densely (Cholesky) at every iteration; equalities (at most a handful) go
//! through its Schur complement. Bound rows only touch the diagonal. Infeasible starts are
//! fine: s and z start positive and the residuals are driven to zero together with the gap.
//!
//! A two-sided row l ≤ a·d ≤ u is two inequalities on one stored row ([`Side`]): products
//! with G and Gᵀ touch the row once, and its share of GᵀWG is (w_u + w_l)·aaᵀ, formed once.
//! Forming GᵀWG is most of an iteration's work, and the velocity and acceleration rows of a
//! step QP usually keep both sides, so this halves it.

/// One bound row: `sign · d[index] ≤ h`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Bound {
    pub(crate) index: usize,
    pub(crate) sign: f64,
    pub(crate) h: f64,
}

/// One inequality on a stored dense row: `sign · (g_row · d) ≤ h`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Side {
    pub(crate) row: usize,
    pub(crate) sign: f64,
}

/// The QP's data; rows are dense, row-major, `n` wide.
pub(crate) struct Problem<'a> {
    pub(crate) n: usize,
    /// n × n, symmetric positive definite.
    pub(crate) p: &'a [f64],
    pub(crate) q: &'a [f64],
    /// The stored rows, each used by one or two [`Side`]s.
    pub(crate) g: &'a [f64],
    /// Per stored row, the columns `lo..hi` outside which it is zero (the rows of a block are
    /// prefixes: a waypoint's velocity depends on the waypoints before it only).
    pub(crate) spans: &'a [(usize, usize)],
    /// The inequalities on the stored rows, and their right-hand sides.
    pub(crate) sides: &'a [Side],
    pub(crate) h: &'a [f64],
    pub(crate) bounds: &'a [Bound],
    pub(crate) e_rows: &'a [f64],
    pub(crate) e: &'a [f64],
}

/// Tolerances and limits of [`solve`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct Settings {
    pub(crate) max_iterations: u32,
    /// Relative tolerance on the residuals and the duality gap.
    pub(crate) tolerance: f64,
    /// Fraction to the boundary τ of every step (`QpOptions::step_fraction`).
    pub(crate) step_fraction: f64,
}

/// Relative nudge of the normal matrix's diagonal before its Cholesky factorisation: keeps
/// pivots that rounding drove to zero positive. A numerical guard of the factorisation, not a
/// tuning of the method, so not an option.
pub(super) const DIAGONAL_NUDGE: f64 = 1e-13;

/// Floors of the initial slacks: the interior-point start must be strictly inside, even for a
/// row that is active (or violated) at d = 0. They set where the first iterate starts, not
/// what the method converges to: a guard of the start, not a tuning of the search.
pub(super) const INITIAL_SLACK: f64 = 1e-2;
pub(super) const MIN_INITIAL_SLACK: f64 = 1e-8;

/// Why a solve failed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Failure {
    MaxIterations,
    /// The normal matrix lost definiteness (rounding) or a value became non-finite.
    Numerical,
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::MaxIterations => write!(f, "interior point: iteration limit"),
            Failure::Numerical => write!(f, "interior point: numerical failure"),
        }
    }
}

/// Reusable buffers, so that a block solves without allocating after its first call.
#[derive(Default)]
pub(crate) struct Workspace {
    k: Vec<f64>,
    s: Vec<f64>,
    z: Vec<f64>,
    y: Vec<f64>,
    rd: Vec<f64>,
    rp: Vec<f64>,
    re: Vec<f64>,
    rhs: Vec<f64>,
    dd: Vec<f64>,
    ds: Vec<f64>,
    dz: Vec<f64>,
    dy: Vec<f64>,
    gd: Vec<f64>,
    kinv_et: Vec<f64>,
    schur: Vec<f64>,
    tmp: Vec<f64>,
    best: Vec<f64>,
    /// Per stored row: a·v, or the summed weights of its sides.
    row_acc: Vec<f64>,
    /// Per inequality, z/s, 1/s and 1/z of the current iterate: the predictor and the corrector
    /// both need them, and divisions dominate the per-row work.
    w: Vec<f64>,
    inv_s: Vec<f64>,
    inv_z: Vec<f64>,
    /// Per inequality, its right-hand side (the dense rows', then the bounds').
    hv: Vec<f64>,
}

fn resize(v: &mut Vec<f64>, n: usize) {
    v.clear();
    v.resize(n, 0.0);
}

/// In-place Cholesky of the n × n row-major `a` (lower triangle); false if not positive
/// definite.
fn cholesky(a: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        // Rows 0..=j, and the rows below whose column j this pivot finishes.
        let (head, tail) = a.split_at_mut((j + 1) * n);
        let rj = &mut head[j * n..(j + 1) * n];
        let d = rj[..j].iter().fold(rj[j], |v, x| v - x * x);
        if d.is_nan() || d <= 0.0 || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        rj[j] = d;
        let inv = 1.0 / d;
        let rj = &rj[..j];
        for ri in tail.chunks_exact_mut(n) {
            let v = ri[..j].iter().zip(rj).fold(ri[j], |v, (x, y)| v - x * y);
            ri[j] = v * inv;
        }
    }
    true
}

/// Solves L·Lᵀ·x = b in place.
fn chol_solve(l: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        let row = &l[i * n..i * n + i];
        let v = row.iter().zip(&b[..i]).fold(b[i], |v, (x, y)| v - x * y);
        b[i] = v / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut v = b[i];
        for k in i + 1..n {
            v -= l[k * n + i] * b[k];
        }
        b[i] = v / l[i * n + i];
    }
}

/// The largest α ≤ 1 with v + α·dv ≥ (1 − τ)·v componentwise (τ of the way to 0).
///
/// The smallest ratio τ·v/(−dv) is found by cross-multiplying (both denominators are
/// positive), so that only the winner is divided: a division costs as much as a dozen
/// multiplications, and this runs four times per iteration over every row.
fn step_to_boundary(v: &[f64], dv: &[f64], tau: f64) -> f64 {
    let (mut num, mut den) = (1.0f64, 1.0f64);
    for (&x, &dx) in v.iter().zip(dv) {
        if dx < 0.0 && tau * x * den < num * -dx {
            (num, den) = (tau * x, -dx);
        }
    }
    num / den
}

/// Mehrotra's centring target σμ, σ = (μ_aff/μ)³ capped at 1, from the affine direction
/// (ds, dz) taken to the boundary (both solvers, [`solve`] and `ipm_chain::solve`).
pub(super) fn centring(s: &[f64], z: &[f64], ds: &[f64], dz: &[f64], tau: f64, mu: f64) -> f64 {
    let m = s.len();
    let a = step_to_boundary(s, ds, tau).min(step_to_boundary(z, dz, tau));
    let mu_aff = if m > 0 {
        (0..m).map(|i| (s[i] + a * ds[i]) * (z[i] + a * dz[i])).sum::<f64>() / m as f64
    } else {
        0.0
    };
    let sigma = if mu > 0.0 { (mu_aff / mu).powi(3).min(1.0) } else { 0.0 };
    sigma * mu
}

/// Moves (d, s, z, y) along the corrected direction, τ of the way to the boundary at most
/// (both solvers).
#[allow(clippy::too_many_arguments)]
pub(super) fn take_step(
    tau: f64,
    d: &mut [f64],
    dd: &[f64],
    s: &mut [f64],
    ds: &[f64],
    z: &mut [f64],
    dz: &[f64],
    y: &mut [f64],
    dy: &[f64],
) {
    let a = step_to_boundary(s, ds, tau).min(step_to_boundary(z, dz, tau));
    for (di, v) in d.iter_mut().zip(dd) {
        *di += a * v;
    }
    for (si, v) in s.iter_mut().zip(ds) {
        *si += a * v;
    }
    for (zi, v) in z.iter_mut().zip(dz) {
        *zi += a * v;
    }
    for (yi, v) in y.iter_mut().zip(dy) {
        *yi += a * v;
    }
}

// The elementwise loops of an interior-point iteration, over every inequality, as zipped slices:
// no bounds checks, so the compiler vectorises them (each entry's arithmetic is unchanged).

/// 1/s, 1/z and w = z·(1/s).
fn reciprocals(s: &[f64], z: &[f64], inv_s: &mut [f64], inv_z: &mut [f64], w: &mut [f64]) {
    for ((((is, iz), w), &s), &z) in inv_s.iter_mut().zip(inv_z.iter_mut()).zip(w.iter_mut()).zip(s).zip(z) {
        *is = 1.0 / s;
        *iz = 1.0 / z;
        *w = z * *is;
    }
}

/// r_c = s∘z (+ Δs_aff∘Δz_aff − σμ for the corrector, `sigma_mu` given; Δs_aff is in `ds` on
/// entry) into `ds`, and W r_p − r_c/s into `gd`.
fn complementarity(sigma_mu: Option<f64>, [s, z, w, rp, inv_s, dz]: [&[f64]; 6], ds: &mut [f64], gd: &mut [f64]) {
    let it = ds
        .iter_mut()
        .zip(gd.iter_mut())
        .zip(s)
        .zip(z)
        .zip(w)
        .zip(rp)
        .zip(inv_s)
        .zip(dz);
    match sigma_mu {
        Some(sm) => {
            for (((((((ds, gd), &s), &z), &w), &rp), &is), &dz) in it {
                let rc = s * z + (*ds * dz - sm);
                *gd = w * rp - rc * is;
                *ds = rc;
            }
        }
        None => {
            for (((((((ds, gd), &s), &z), &w), &rp), &is), _) in it {
                let rc = s * z + 0.0;
                *gd = w * rp - rc * is;
                *ds = rc;
            }
        }
    }
}

/// Δz = W(GΔd + r_p) − r_c/s (GΔd in `dz` on entry) and Δs = −(r_c + sΔz)/z (r_c in `ds`).
fn recover_dual([w, rp, inv_s, s, inv_z]: [&[f64]; 5], dz: &mut [f64], ds: &mut [f64]) {
    let it = dz
        .iter_mut()
        .zip(ds.iter_mut())
        .zip(w)
        .zip(rp)
        .zip(inv_s)
        .zip(s)
        .zip(inv_z);
    for ((((((dz, ds), &w), &rp), &is), &s), &iz) in it {
        let gdd = *dz;
        let rc = *ds;
        let v = w * (gdd + rp) - rc * is;
        *dz = v;
        *ds = -(rc + s * v) * iz;
    }
}

/// max(0, max |v_i|) over the non-NaN entries, in four independent lanes (a maximum of a set
/// does not depend on the order it is taken in, and after `abs` every zero is +0, so this is
/// the sequential fold's value); one chain of dependent `max`es costs a few cycles per entry.
fn inf_norm(v: &[f64]) -> f64 {
    let mut m = [0.0f64; 4];
    let mut chunks = v.chunks_exact(4);
    for c in &mut chunks {
        for l in 0..4 {
            m[l] = m[l].max(c[l].abs());
        }
    }
    let mut r = m[0].max(m[1]).max(m[2].max(m[3]));
    for x in chunks.remainder() {
        r = r.max(x.abs());
    }
    r
}

/// Minimises the QP; the solution is written into `d` (length n).
pub(crate) fn solve(pr: &Problem<'_>, settings: Settings, ws: &mut Workspace, d: &mut [f64]) -> Result<u32, Failure> {
    let n = pr.n;
    let mg = pr.h.len();
    let mb = pr.bounds.len();
    let m = mg + mb;
    let mr = pr.spans.len();
    let me = pr.e.len();
    let tau = settings.step_fraction;
    for v in [
        &mut ws.s,
        &mut ws.z,
        &mut ws.rp,
        &mut ws.ds,
        &mut ws.dz,
        &mut ws.gd,
        &mut ws.w,
        &mut ws.inv_s,
        &mut ws.inv_z,
        &mut ws.hv,
    ] {
        resize(v, m);
    }
    for v in [&mut ws.rd, &mut ws.rhs, &mut ws.dd, &mut ws.tmp] {
        resize(v, n);
    }
    for v in [&mut ws.y, &mut ws.re, &mut ws.dy] {
        resize(v, me);
    }
    resize(&mut ws.k, n * n);
    resize(&mut ws.row_acc, mr);
    resize(&mut ws.kinv_et, me * n);
    resize(&mut ws.schur, me * me);
    d.fill(0.0);
    let hval = |i: usize| if i < mg { pr.h[i] } else { pr.bounds[i - mg].h };
    let scale_h = (0..m).map(|i| hval(i).abs()).fold(1.0f64, f64::max);
    let scale_q = pr.q.iter().fold(1.0f64, |a, v| a.max(v.abs()));
    for i in 0..m {
        ws.hv[i] = hval(i);
        ws.s[i] = hval(i).max(INITIAL_SLACK * scale_h.min(1.0)).max(MIN_INITIAL_SLACK);
        ws.z[i] = 1.0;
    }
    // Loop-invariant: the largest entry of the rows, for the dual residual's scale.
    let gmax = inf_norm(pr.g).max(1.0);
    let tol = settings.tolerance;
    let mut best = (f64::INFINITY, 0u32);
    let mut failure = Failure::MaxIterations;
    // G·v for the dense and bound rows together (`acc`: scratch of one value per stored row).
    let apply_g = |v: &[f64], out: &mut [f64], acc: &mut [f64]| {
        for (r, (a, &(lo, hi))) in acc.iter_mut().zip(pr.spans).enumerate() {
            let row = &pr.g[r * n + lo..r * n + hi];
            *a = row.iter().zip(&v[lo..hi]).map(|(a, b)| a * b).sum();
        }
        for (o, side) in out.iter_mut().zip(pr.sides) {
            *o = side.sign * acc[side.row];
        }
        for (i, b) in pr.bounds.iter().enumerate() {
            out[mg + i] = b.sign * v[b.index];
        }
    };
    // out += Gᵀ·w.
    let apply_gt = |w: &[f64], out: &mut [f64], acc: &mut [f64]| {
        acc.fill(0.0);
        for (&wi, side) in w.iter().zip(pr.sides) {
            acc[side.row] += side.sign * wi;
        }
        for (r, (&wr, &(lo, hi))) in acc.iter().zip(pr.spans).enumerate() {
            if wr != 0.0 {
                let row = &pr.g[r * n + lo..r * n + hi];
                for (o, a) in out[lo..hi].iter_mut().zip(row) {
                    *o += a * wr;
                }
            }
        }
        for (i, b) in pr.bounds.iter().enumerate() {
            out[b.index] += b.sign * w[mg + i];
        }
    };
    for it in 0..settings.max_iterations {
        // Residuals: r_d = P d + q + Gᵀz + Eᵀy, r_p = G d + s − h, r_e = E d − e.
        for i in 0..n {
            let row = &pr.p[i * n..(i + 1) * n];
            ws.rd[i] = pr.q[i] + row.iter().zip(d.iter()).map(|(a, b)| a * b).sum::<f64>();
        }
        apply_gt(&ws.z, &mut ws.rd, &mut ws.row_acc);
        for j in 0..me {
            let row = &pr.e_rows[j * n..(j + 1) * n];
            for (o, a) in ws.rd.iter_mut().zip(row) {
                *o += a * ws.y[j];
            }
            ws.re[j] = row.iter().zip(d.iter()).map(|(a, b)| a * b).sum::<f64>() - pr.e[j];
        }
        apply_g(d, &mut ws.gd, &mut ws.row_acc);
        for (((r, &g), &s), &h) in ws.rp.iter_mut().zip(&ws.gd).zip(&ws.s).zip(&ws.hv) {
            *r = g + s - h;
        }
        let mu = if m > 0 {
            ws.s.iter().zip(&ws.z).map(|(a, b)| a * b).sum::<f64>() / m as f64
        } else {
            0.0
        };
        let inf = inf_norm;
        let (nd, np, ne) = (inf(&ws.rd), inf(&ws.rp), inf(&ws.re));
        if !(nd.is_finite() && np.is_finite() && ne.is_finite() && mu.is_finite()) {
            failure = Failure::Numerical;
            break;
        }
        // The dual residual is judged against the size of the terms it sums (Gᵀz can be large
        // near a degenerate vertex, and rounding then sets its floor).
        let zmax = inf(&ws.z);
        let scale_d = scale_q + zmax * gmax;
        let primal_ok = np <= tol * scale_h && ne <= tol * scale_h;
        if primal_ok && nd <= tol * scale_d && mu <= tol * scale_h {
            return Ok(it);
        }
        // The best nearly converged iterate, in case rounding stalls the last digits.
        let merit = (nd / scale_d).max(mu / scale_h);
        if primal_ok && merit < best.0 {
            best = (merit, it);
            ws.best.clear();
            ws.best.extend_from_slice(d);
        }
        reciprocals(&ws.s, &ws.z, &mut ws.inv_s, &mut ws.inv_z, &mut ws.w);
        // K = P + GᵀWG, W = z/s, factored once for both the predictor and the corrector.
        ws.k.copy_from_slice(pr.p);
        ws.row_acc.fill(0.0);
        for (side, &w) in pr.sides.iter().zip(&ws.w) {
            ws.row_acc[side.row] += w;
        }
        for r in 0..mr {
            let w = ws.row_acc[r];
            let row = &pr.g[r * n..(r + 1) * n];
            let (lo, hi) = pr.spans[r];
            for i in lo..hi {
                let wi = w * row[i];
                if wi == 0.0 {
                    continue;
                }
                let krow = &mut ws.k[i * n..(i + 1) * n];
                for (kv, a) in krow[lo..=i].iter_mut().zip(&row[lo..=i]) {
                    *kv += wi * a;
                }
            }
        }
        for (i, b) in pr.bounds.iter().enumerate() {
            ws.k[b.index * n + b.index] += ws.w[mg + i];
        }
        // A relative nudge of the diagonal only: an absolute one scaled by the largest entry
        // would swamp the small pivots once W grows near the solution.
        for i in 0..n {
            ws.k[i * n + i] *= 1.0 + DIAGONAL_NUDGE;
        }
        if !cholesky(&mut ws.k, n) {
            failure = Failure::Numerical;
            break;
        }
        // Schur complement of the equalities: S_e = E K⁻¹ Eᵀ.
        for j in 0..me {
            let col = &mut ws.kinv_et[j * n..(j + 1) * n];
            col.copy_from_slice(&pr.e_rows[j * n..(j + 1) * n]);
            chol_solve(&ws.k, n, col);
        }
        for a in 0..me {
            for b in 0..me {
                let ea = &pr.e_rows[a * n..(a + 1) * n];
                ws.schur[a * me + b] = ea.iter().zip(&ws.kinv_et[b * n..(b + 1) * n]).map(|(x, y)| x * y).sum();
            }
        }
        if me > 0 && !cholesky(&mut ws.schur, me) {
            failure = Failure::Numerical;
            break;
        }
        let mut sigma_mu = 0.0;
        let mut corrector = false;
        loop {
            // r_c = s∘z (+ Δs_aff∘Δz_aff − σμ for the corrector); Δz = W(GΔd + r_p) − r_c/s.
            // rhs = −r_d − Gᵀ(W r_p − r_c/s).
            complementarity(
                corrector.then_some(sigma_mu),
                [&ws.s, &ws.z, &ws.w, &ws.rp, &ws.inv_s, &ws.dz],
                &mut ws.ds,
                &mut ws.gd,
            );
            for i in 0..n {
                ws.rhs[i] = -ws.rd[i];
            }
            ws.tmp.fill(0.0);
            apply_gt(&ws.gd, &mut ws.tmp, &mut ws.row_acc);
            for i in 0..n {
                ws.rhs[i] -= ws.tmp[i];
            }
            ws.dd.copy_from_slice(&ws.rhs);
            chol_solve(&ws.k, n, &mut ws.dd);
            if me > 0 {
                // E Δd = −r_e: Δy = S_e⁻¹(E K⁻¹ rhs + r_e), Δd = K⁻¹(rhs − EᵀΔy).
                for j in 0..me {
                    let ej = &pr.e_rows[j * n..(j + 1) * n];
                    ws.dy[j] = ej.iter().zip(&ws.dd).map(|(a, b)| a * b).sum::<f64>() + ws.re[j];
                }
                chol_solve(&ws.schur, me, &mut ws.dy);
                for j in 0..me {
                    let c = &ws.kinv_et[j * n..(j + 1) * n];
                    for (o, v) in ws.dd.iter_mut().zip(c) {
                        *o -= v * ws.dy[j];
                    }
                }
            }
            apply_g(&ws.dd, &mut ws.dz, &mut ws.row_acc);
            recover_dual([&ws.w, &ws.rp, &ws.inv_s, &ws.s, &ws.inv_z], &mut ws.dz, &mut ws.ds);
            if corrector {
                break;
            }
            sigma_mu = centring(&ws.s, &ws.z, &ws.ds, &ws.dz, tau, mu);
            corrector = true;
        }
        take_step(tau, d, &ws.dd, &mut ws.s, &ws.ds, &mut ws.z, &ws.dz, &mut ws.y, &ws.dy);
    }
    // Feasible to the tolerance and within √tol of optimal: good enough for a step or a
    // projection (the caller checks feasibility again).
    if best.0 <= tol.sqrt() {
        d.copy_from_slice(&ws.best);
        return Ok(best.1);
    }
    Err(failure)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_box_and_row_constrained_qp_to_its_kkt_point() {
        // min ½‖d − (2, −1.5, 0.5)‖² s.t. d₀ + d₁ ≤ 0.5, |d_i| ≤ 1, d₂ = 0.2.
        let n = 3;
        let p = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let q = [-2.0, 1.5, -0.5];
        let g = [1.0, 1.0, 0.0];
        let spans = [(0, 2)];
        let sides = [Side { row: 0, sign: 1.0 }];
        let h = [0.5];
        let bounds: Vec<Bound> = (0..3)
            .flat_map(|i| [1.0, -1.0].map(|sign| Bound { index: i, sign, h: 1.0 }))
            .collect();
        let (e_rows, e) = ([0.0, 0.0, 1.0], [0.2]);
        let pr = Problem {
            n,
            p: &p,
            q: &q,
            g: &g,
            spans: &spans,
            sides: &sides,
            h: &h,
            bounds: &bounds,
            e_rows: &e_rows,
            e: &e,
        };
        let mut d = [0.0; 3];
        let settings = Settings {
            max_iterations: 50,
            tolerance: 1e-10,
            step_fraction: 0.99,
        };
        solve(&pr, settings, &mut Workspace::default(), &mut d).unwrap();
        // d₀ = 1 (bound), d₁ = −1 (bound; the row d₀ + d₁ ≤ 0.5 is inactive), d₂ = 0.2.
        for (a, b) in d.iter().zip([1.0, -1.0, 0.2]) {
            assert!((a - b).abs() < 1e-7, "{d:?}");
        }
        // Pulled toward (2, 1) the row binds: the projection of (2, 1) onto d₀ + d₁ = 0.5 is
        // (0.75, −0.25), inside the bounds.
        let q2 = [-2.0, -1.0, -0.5];
        let pr = Problem { q: &q2, ..pr };
        solve(&pr, settings, &mut Workspace::default(), &mut d).unwrap();
        for (a, b) in d.iter().zip([0.75, -0.25, 0.2]) {
            assert!((a - b).abs() < 1e-7, "{d:?}");
        }
    }

    #[test]
    fn a_two_sided_row_stored_once_solves_as_two_stored_rows() {
        // min ½‖d − c‖² s.t. −0.3 ≤ d₀ + 2d₁ − d₂ ≤ 0.5 and |d_i| ≤ 1, pulled past either side.
        let n = 3;
        let p = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let a = [1.0, 2.0, -1.0];
        let bounds: Vec<Bound> = (0..3)
            .flat_map(|i| [1.0, -1.0].map(|sign| Bound { index: i, sign, h: 1.0 }))
            .collect();
        let settings = Settings {
            max_iterations: 50,
            tolerance: 1e-10,
            step_fraction: 0.99,
        };
        let once_sides = [Side { row: 0, sign: 1.0 }, Side { row: 0, sign: -1.0 }];
        let twice_rows = [1.0, 2.0, -1.0, -1.0, -2.0, 1.0];
        let twice_sides = [Side { row: 0, sign: 1.0 }, Side { row: 1, sign: 1.0 }];
        let h = [0.5, 0.3];
        for c in [[2.0, 1.0, 0.0], [-1.0, -2.0, 0.5], [0.1, 0.0, 0.0]] {
            let q = c.map(|v| -v);
            let solve_with = |g: &[f64], spans: &[(usize, usize)], sides: &[Side]| {
                let pr = Problem {
                    n,
                    p: &p,
                    q: &q,
                    g,
                    spans,
                    sides,
                    h: &h,
                    bounds: &bounds,
                    e_rows: &[],
                    e: &[],
                };
                let mut d = [0.0; 3];
                solve(&pr, settings, &mut Workspace::default(), &mut d).unwrap();
                d
            };
            let once = solve_with(&a, &[(0, 3)], &once_sides);
            let twice = solve_with(&twice_rows, &[(0, 3), (0, 3)], &twice_sides);
            let ad: f64 = a.iter().zip(&once).map(|(x, y)| x * y).sum();
            assert!((-0.3 - 1e-8..=0.5 + 1e-8).contains(&ad), "{once:?}");
            for (x, y) in once.iter().zip(&twice) {
                assert!((x - y).abs() < 1e-7, "{once:?} vs {twice:?}");
            }
        }
        // The first pull is cut by the upper side, the second by the lower one.
        let q = [-2.0, -1.0, 0.0];
        let pr = Problem {
            n,
            p: &p,
            q: &q,
            g: &a,
            spans: &[(0, 3)],
            sides: &once_sides,
            h: &h,
            bounds: &bounds,
            e_rows: &[],
            e: &[],
        };
        let mut d = [0.0; 3];
        solve(&pr, settings, &mut Workspace::default(), &mut d).unwrap();
        assert!(
            (a.iter().zip(&d).map(|(x, y)| x * y).sum::<f64>() - 0.5).abs() < 1e-7,
            "{d:?}"
        );
    }

    #[test]
    fn an_infeasible_qp_fails_instead_of_returning_a_point() {
        let p = [1.0];
        let bounds = [
            Bound {
                index: 0,
                sign: 1.0,
                h: -1.0,
            },
            Bound {
                index: 0,
                sign: -1.0,
                h: -1.0,
            },
        ];
        let pr = Problem {
            n: 1,
            p: &p,
            q: &[0.0],
            g: &[],
            spans: &[],
            sides: &[],
            h: &[],
            bounds: &bounds,
            e_rows: &[],
            e: &[],
        };
        let settings = Settings {
            max_iterations: 60,
            tolerance: 1e-9,
            step_fraction: 0.99,
        };
        assert!(solve(&pr, settings, &mut Workspace::default(), &mut [0.0]).is_err());
    }
}
