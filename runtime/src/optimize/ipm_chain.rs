//! The interior-point method of [`super::ipm`] for long blocks (more than
//! [`super::bfgs::LONG_BLOCK`] waypoints), with the structure of the block kept instead of
//! dense matrices:
//!
//! minimise ½dᵀPd + qᵀd subject to G·d ≤ h (chain rows), ±d_i ≤ b (bounds), E·d = e,
//!
//! where P = σI + Σ_t c_t·u_t·u_tᵀ (the limited-memory model of [`super::bfgs`]) and every row
//! reads α·z_{s−1} + β·w_{s−1} + γ·z_s on one segment s, w being the free-velocity recursion
//! w_j = k3·(z_j − z_{j−1}) + gain·w_{j−1} from z_0 = w_0 = 0 ([`super::reduce::ChainRows`]).
//!
//! The same Mehrotra iteration as the dense method; only its linear algebra differs. The normal
//! matrix K = P + GᵀWG is never formed: σI + diag + GᵀWG is a chain-structured quadratic in the
//! state (z_j, w_j), whose exact solve is a backward Riccati recursion with 3 × 3 stages (each
//! pivot ≥ σ > 0, so no pivoting is needed), and the low-rank part of P enters by the
//! Sherman–Morrison–Woodbury identity. Per iteration that costs O(n·(rank + equalities)) time and
//! O(n·rank) memory, against O(n³) and O(n²) for the dense method.

use super::ipm::{Bound, DIAGONAL_NUDGE, Failure, INITIAL_SLACK, MIN_INITIAL_SLACK, Settings, centring, take_step};

/// One linear form on segment `segment` (1 … n): coef · (z_{s−1}, w_{s−1}, z_s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ChainForm {
    pub(crate) segment: usize,
    pub(crate) coef: [f64; 3],
}

impl ChainForm {
    /// The form at `z` with velocities `w` (both indexed 0 … n, entry 0 the fixed state, zero).
    #[inline]
    fn eval(&self, z: &[f64], w: &[f64]) -> f64 {
        let s = self.segment;
        self.coef[0] * z[s - 1] + self.coef[1] * w[s - 1] + self.coef[2] * z[s]
    }
}

/// The QP's data.
pub(crate) struct ChainProblem<'a> {
    pub(crate) n: usize,
    pub(crate) k3: f64,
    pub(crate) gain: f64,
    /// σ of P = σI + Σ c_t u_t u_tᵀ.
    pub(crate) sigma: f64,
    /// The u_t, `n` each, concatenated.
    pub(crate) low_rank: &'a [f64],
    /// The c_t (any sign; P must be positive definite).
    pub(crate) low_rank_weights: &'a [f64],
    pub(crate) q: &'a [f64],
    pub(crate) g: &'a [ChainForm],
    pub(crate) h: &'a [f64],
    pub(crate) bounds: &'a [Bound],
    pub(crate) e_rows: &'a [ChainForm],
    pub(crate) e: &'a [f64],
}

impl ChainProblem<'_> {
    /// The state (z_j, w_j), j = 0 … n, of `d` (d_j = z_{j+1}).
    fn states(&self, d: &[f64], z: &mut [f64], w: &mut [f64]) {
        z[0] = 0.0;
        w[0] = 0.0;
        for j in 1..=self.n {
            z[j] = d[j - 1];
            w[j] = self.k3 * (z[j] - z[j - 1]) + self.gain * w[j - 1];
        }
    }

    /// `out += Σ_r y_r·∂form_r/∂d`: the adjoint of [`states`](Self::states) applied to the
    /// forms' gradients; `gz`, `gw` are scratch of length n + 1.
    fn pull(&self, forms: &[ChainForm], y: &[f64], gz: &mut [f64], gw: &mut [f64], out: &mut [f64]) {
        gz.fill(0.0);
        gw.fill(0.0);
        for (f, &yr) in forms.iter().zip(y) {
            if yr != 0.0 {
                let s = f.segment;
                gz[s - 1] += f.coef[0] * yr;
                gw[s - 1] += f.coef[1] * yr;
                gz[s] += f.coef[2] * yr;
            }
        }
        let mut lambda = 0.0;
        for j in (1..=self.n).rev() {
            lambda = gw[j] + self.gain * lambda;
            gz[j] += self.k3 * lambda;
            gz[j - 1] -= self.k3 * lambda;
        }
        for (o, g) in out.iter_mut().zip(&gz[1..]) {
            *o += g;
        }
    }

    /// `out = P·d`.
    fn apply_p(&self, d: &[f64], out: &mut [f64]) {
        for (o, v) in out.iter_mut().zip(d) {
            *o = self.sigma * v;
        }
        for (u, &c) in self.low_rank.chunks_exact(self.n).zip(self.low_rank_weights) {
            let t = c * u.iter().zip(d).map(|(a, b)| a * b).sum::<f64>();
            for (o, a) in out.iter_mut().zip(u) {
                *o += t * a;
            }
        }
    }

    fn rank(&self) -> usize {
        self.low_rank_weights.len()
    }
}

/// The factorisation of K = σI + diag + GᵀWG + U·C·Uᵀ: the Riccati stages of the chain part,
/// then the Woodbury capacitance of the low-rank part.
#[derive(Default)]
struct Factor {
    /// Per stage: A_uz, A_uw and A_uu of the stage's 3 × 3 matrix after the cost-to-go is added.
    stages: Vec<[f64; 3]>,
    /// Per stage, the 3 × 3 (upper triangle: 00 01 02 11 12 22) from the rows and the diagonal.
    hess: Vec<[f64; 6]>,
    /// K_chain⁻¹·u_t, n each.
    x: Vec<f64>,
    /// The capacitance C⁻¹ + UᵀK_chain⁻¹U, LU-factored with partial pivoting (row-major).
    cap: Vec<f64>,
    perm: Vec<usize>,
    b_u: Vec<f64>,
    t: Vec<f64>,
    diag: Vec<f64>,
}

impl Factor {
    /// Factors for row weights `wg` (per chain row) and bound weights `wb` (per bound row).
    fn factor(&mut self, pr: &ChainProblem<'_>, wg: &[f64], wb: &[f64]) -> bool {
        let n = pr.n;
        self.hess.clear();
        self.hess.resize(n + 1, [0.0; 6]);
        for (f, &w) in pr.g.iter().zip(wg) {
            let h = &mut self.hess[f.segment];
            let a = f.coef;
            h[0] += w * a[0] * a[0];
            h[1] += w * a[0] * a[1];
            h[2] += w * a[0] * a[2];
            h[3] += w * a[1] * a[1];
            h[4] += w * a[1] * a[2];
            h[5] += w * a[2] * a[2];
        }
        self.diag.clear();
        self.diag.resize(n + 1, pr.sigma);
        for (b, &w) in pr.bounds.iter().zip(wb) {
            self.diag[b.index + 1] += w;
        }
        for (h, d) in self.hess.iter_mut().zip(&self.diag).skip(1) {
            // The same relative nudge as the dense method's diagonal.
            h[5] = (h[5] + d) * (1.0 + DIAGONAL_NUDGE);
        }
        self.stages.clear();
        self.stages.resize(n + 1, [0.0; 3]);
        // Cost-to-go ½sᵀPs of the state s = (z, w) after each stage; zero after the last.
        let (mut p00, mut p01, mut p11) = (0.0, 0.0, 0.0);
        let (k3, g) = (pr.k3, pr.gain);
        for k in (1..=n).rev() {
            let h = self.hess[k];
            // A = H + JᵀPJ with J = [[0, 0, 1], [−k3, g, k3]] (rows: z_k, w_k).
            let (j0, j1) = ([0.0, 0.0, 1.0], [-k3, g, k3]);
            let pj = |a: usize, b: usize| {
                let (ja, jb) = ([j0[a], j1[a]], [j0[b], j1[b]]);
                ja[0] * (p00 * jb[0] + p01 * jb[1]) + ja[1] * (p01 * jb[0] + p11 * jb[1])
            };
            let a00 = h[0] + pj(0, 0);
            let a01 = h[1] + pj(0, 1);
            let a02 = h[2] + pj(0, 2);
            let a11 = h[3] + pj(1, 1);
            let a12 = h[4] + pj(1, 2);
            let a22 = h[5] + pj(2, 2);
            if !(a22 > 0.0 && a22.is_finite()) {
                return false;
            }
            self.stages[k] = [a02, a12, a22];
            p00 = a00 - a02 * a02 / a22;
            p01 = a01 - a02 * a12 / a22;
            p11 = a11 - a12 * a12 / a22;
        }
        // Woodbury: X = K_chain⁻¹U, capacitance C⁻¹ + UᵀX.
        let r = pr.rank();
        self.x.clear();
        self.x.extend_from_slice(pr.low_rank);
        for t in 0..r {
            let mut col = std::mem::take(&mut self.x);
            self.solve_chain(pr, &mut col[t * n..(t + 1) * n]);
            self.x = col;
        }
        self.cap.clear();
        self.cap.resize(r * r, 0.0);
        for a in 0..r {
            for b in 0..r {
                let ua = &pr.low_rank[a * n..(a + 1) * n];
                let xb = &self.x[b * n..(b + 1) * n];
                self.cap[a * r + b] = ua.iter().zip(xb).map(|(p, q)| p * q).sum();
            }
            self.cap[a * r + a] += 1.0 / pr.low_rank_weights[a];
        }
        lu(&mut self.cap, &mut self.perm, r)
    }

    /// v ← K_chain⁻¹·v: the backward pass of the right-hand side, then the forward pass.
    fn solve_chain(&mut self, pr: &ChainProblem<'_>, v: &mut [f64]) {
        let n = pr.n;
        let (k3, g) = (pr.k3, pr.gain);
        self.b_u.clear();
        self.b_u.resize(n + 1, 0.0);
        let (mut q0, mut q1) = (0.0, 0.0);
        for k in (1..=n).rev() {
            // b = r_k·e₃ + Jᵀq.
            let b0 = -k3 * q1;
            let b1 = g * q1;
            let b2 = v[k - 1] + q0 + k3 * q1;
            let [a02, a12, a22] = self.stages[k];
            self.b_u[k] = b2;
            q0 = b0 - a02 * b2 / a22;
            q1 = b1 - a12 * b2 / a22;
        }
        let (mut z, mut w) = (0.0, 0.0);
        for k in 1..=n {
            let [a02, a12, a22] = self.stages[k];
            let u = (self.b_u[k] - a02 * z - a12 * w) / a22;
            w = k3 * (u - z) + g * w;
            z = u;
            v[k - 1] = u;
        }
    }

    /// v ← K⁻¹·v.
    fn solve(&mut self, pr: &ChainProblem<'_>, v: &mut [f64]) {
        self.solve_chain(pr, v);
        let (n, r) = (pr.n, pr.rank());
        if r == 0 {
            return;
        }
        self.t.clear();
        for u in pr.low_rank.chunks_exact(n) {
            self.t.push(u.iter().zip(v.iter()).map(|(a, b)| a * b).sum());
        }
        lu_solve(&self.cap, &self.perm, r, &mut self.t);
        for (x, &tau) in self.x.chunks_exact(n).zip(&self.t) {
            for (o, a) in v.iter_mut().zip(x) {
                *o -= tau * a;
            }
        }
    }
}

/// In-place LU with partial pivoting of the r × r row-major `a`; false if singular.
fn lu(a: &mut [f64], perm: &mut Vec<usize>, r: usize) -> bool {
    perm.clear();
    perm.extend(0..r);
    for c in 0..r {
        let p = (c..r)
            .max_by(|&i, &j| a[i * r + c].abs().total_cmp(&a[j * r + c].abs()))
            .unwrap_or(c);
        let pivot = a[p * r + c];
        if !(pivot != 0.0 && pivot.is_finite()) {
            return false;
        }
        if p != c {
            for k in 0..r {
                a.swap(p * r + k, c * r + k);
            }
            perm.swap(p, c);
        }
        for i in c + 1..r {
            let f = a[i * r + c] / pivot;
            a[i * r + c] = f;
            for k in c + 1..r {
                a[i * r + k] -= f * a[c * r + k];
            }
        }
    }
    true
}

/// Solves A·x = b with the factors of [`lu`], in place.
fn lu_solve(a: &[f64], perm: &[usize], r: usize, b: &mut [f64]) {
    let mut x: Vec<f64> = perm.iter().map(|&p| b[p]).collect();
    for i in 0..r {
        for k in 0..i {
            x[i] -= a[i * r + k] * x[k];
        }
    }
    for i in (0..r).rev() {
        for k in i + 1..r {
            x[i] -= a[i * r + k] * x[k];
        }
        x[i] /= a[i * r + i];
    }
    b.copy_from_slice(&x);
}

/// Reusable buffers, so that a block solves without allocating after its first call.
#[derive(Default)]
pub(crate) struct ChainWorkspace {
    factor: Factor,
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
    wg: Vec<f64>,
    wb: Vec<f64>,
    sz: Vec<f64>,
    sw: Vec<f64>,
    unit: Vec<f64>,
    e_dense: Vec<f64>,
    schur_perm: Vec<usize>,
}

fn resize(v: &mut Vec<f64>, n: usize) {
    v.clear();
    v.resize(n, 0.0);
}

/// Minimises the QP; the solution is written into `d` (length n). The iteration is that of
/// [`super::ipm::solve`], step for step.
pub(crate) fn solve(
    pr: &ChainProblem<'_>,
    settings: Settings,
    ws: &mut ChainWorkspace,
    d: &mut [f64],
) -> Result<u32, Failure> {
    let n = pr.n;
    let mg = pr.h.len();
    let mb = pr.bounds.len();
    let m = mg + mb;
    let me = pr.e.len();
    for v in [&mut ws.s, &mut ws.z, &mut ws.rp, &mut ws.ds, &mut ws.dz, &mut ws.gd] {
        resize(v, m);
    }
    for v in [&mut ws.rd, &mut ws.rhs, &mut ws.dd, &mut ws.tmp] {
        resize(v, n);
    }
    for v in [&mut ws.sz, &mut ws.sw] {
        resize(v, n + 1);
    }
    for v in [&mut ws.y, &mut ws.re, &mut ws.dy] {
        resize(v, me);
    }
    resize(&mut ws.wg, mg);
    resize(&mut ws.wb, mb);
    resize(&mut ws.kinv_et, me * n);
    resize(&mut ws.schur, me * me);
    d.fill(0.0);
    let hval = |i: usize| if i < mg { pr.h[i] } else { pr.bounds[i - mg].h };
    let scale_h = (0..m).map(|i| hval(i).abs()).fold(1.0f64, f64::max);
    for i in 0..m {
        ws.s[i] = hval(i).max(INITIAL_SLACK * scale_h.min(1.0)).max(MIN_INITIAL_SLACK);
        ws.z[i] = 1.0;
    }
    // Each equality row as a dense n-vector Eⱼᵀ, for the Schur complement.
    resize(&mut ws.unit, me);
    let mut e_dense = std::mem::take(&mut ws.e_dense);
    resize(&mut e_dense, me * n);
    for j in 0..me {
        ws.unit.fill(0.0);
        ws.unit[j] = 1.0;
        pr.pull(
            pr.e_rows,
            &ws.unit,
            &mut ws.sz,
            &mut ws.sw,
            &mut e_dense[j * n..(j + 1) * n],
        );
    }
    let result = iterate(pr, settings, ws, d, &e_dense);
    ws.e_dense = e_dense;
    result
}

/// The iterations of [`solve`] from its start, with the equality rows as dense vectors
/// `e_dense`.
fn iterate(
    pr: &ChainProblem<'_>,
    settings: Settings,
    ws: &mut ChainWorkspace,
    d: &mut [f64],
    e_dense: &[f64],
) -> Result<u32, Failure> {
    let n = pr.n;
    let mg = pr.h.len();
    let mb = pr.bounds.len();
    let m = mg + mb;
    let me = pr.e.len();
    let tau = settings.step_fraction;
    let hval = |i: usize| if i < mg { pr.h[i] } else { pr.bounds[i - mg].h };
    let scale_h = (0..m).map(|i| hval(i).abs()).fold(1.0f64, f64::max);
    let scale_q = pr.q.iter().fold(1.0f64, |a, v| a.max(v.abs()));
    let tol = settings.tolerance;
    let mut best = (f64::INFINITY, 0u32);
    let mut failure = Failure::MaxIterations;
    let gmax = pr.g.iter().flat_map(|f| f.coef).fold(1.0f64, |a, v| a.max(v.abs()));
    // G·v for the chain and bound rows together.
    let apply_g = |v: &[f64], out: &mut [f64], sz: &mut [f64], sw: &mut [f64]| {
        pr.states(v, sz, sw);
        for (o, f) in out.iter_mut().zip(pr.g) {
            *o = f.eval(sz, sw);
        }
        for (i, b) in pr.bounds.iter().enumerate() {
            out[mg + i] = b.sign * v[b.index];
        }
    };
    // E·v.
    let apply_e = |v: &[f64], out: &mut [f64], sz: &mut [f64], sw: &mut [f64]| {
        pr.states(v, sz, sw);
        for (o, f) in out.iter_mut().zip(pr.e_rows) {
            *o = f.eval(sz, sw);
        }
    };
    // out += Gᵀ·w.
    let apply_gt = |w: &[f64], out: &mut [f64], sz: &mut [f64], sw: &mut [f64]| {
        pr.pull(pr.g, &w[..mg], sz, sw, out);
        for (i, b) in pr.bounds.iter().enumerate() {
            out[b.index] += b.sign * w[mg + i];
        }
    };
    for it in 0..settings.max_iterations {
        // Residuals: r_d = P d + q + Gᵀz + Eᵀy, r_p = G d + s − h, r_e = E d − e.
        pr.apply_p(d, &mut ws.rd);
        for (r, q) in ws.rd.iter_mut().zip(pr.q) {
            *r += q;
        }
        apply_gt(&ws.z, &mut ws.rd, &mut ws.sz, &mut ws.sw);
        for j in 0..me {
            for (o, a) in ws.rd.iter_mut().zip(&e_dense[j * n..(j + 1) * n]) {
                *o += a * ws.y[j];
            }
        }
        apply_e(d, &mut ws.re, &mut ws.sz, &mut ws.sw);
        for (r, e) in ws.re.iter_mut().zip(pr.e) {
            *r -= e;
        }
        apply_g(d, &mut ws.gd, &mut ws.sz, &mut ws.sw);
        for i in 0..m {
            ws.rp[i] = ws.gd[i] + ws.s[i] - hval(i);
        }
        let mu = if m > 0 {
            ws.s.iter().zip(&ws.z).map(|(a, b)| a * b).sum::<f64>() / m as f64
        } else {
            0.0
        };
        let inf = |v: &[f64]| v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let (nd, np, ne) = (inf(&ws.rd), inf(&ws.rp), inf(&ws.re));
        if !(nd.is_finite() && np.is_finite() && ne.is_finite() && mu.is_finite()) {
            failure = Failure::Numerical;
            break;
        }
        let zmax = inf(&ws.z);
        let scale_d = scale_q + zmax * gmax;
        let primal_ok = np <= tol * scale_h && ne <= tol * scale_h;
        if primal_ok && nd <= tol * scale_d && mu <= tol * scale_h {
            return Ok(it);
        }
        let merit = (nd / scale_d).max(mu / scale_h);
        if primal_ok && merit < best.0 {
            best = (merit, it);
            ws.best.clear();
            ws.best.extend_from_slice(d);
        }
        // K = P + GᵀWG, W = z/s, factored once for both the predictor and the corrector.
        for r in 0..mg {
            ws.wg[r] = ws.z[r] / ws.s[r];
        }
        for i in 0..mb {
            ws.wb[i] = ws.z[mg + i] / ws.s[mg + i];
        }
        if !ws.factor.factor(pr, &ws.wg, &ws.wb) {
            failure = Failure::Numerical;
            break;
        }
        // Schur complement of the equalities: S_e = E K⁻¹ Eᵀ.
        for j in 0..me {
            let col = &mut ws.kinv_et[j * n..(j + 1) * n];
            col.copy_from_slice(&e_dense[j * n..(j + 1) * n]);
            ws.factor.solve(pr, col);
        }
        for a in 0..me {
            for b in 0..me {
                let ea = &e_dense[a * n..(a + 1) * n];
                ws.schur[a * me + b] = ea.iter().zip(&ws.kinv_et[b * n..(b + 1) * n]).map(|(x, y)| x * y).sum();
            }
        }
        if me > 0 && !lu(&mut ws.schur, &mut ws.schur_perm, me) {
            failure = Failure::Numerical;
            break;
        }
        let mut sigma_mu = 0.0;
        let mut corrector = false;
        loop {
            for i in 0..m {
                let rc = ws.s[i] * ws.z[i] + if corrector { ws.ds[i] * ws.dz[i] - sigma_mu } else { 0.0 };
                ws.gd[i] = (ws.z[i] * ws.rp[i] - rc) / ws.s[i];
                ws.ds[i] = rc;
            }
            ws.tmp.fill(0.0);
            apply_gt(&ws.gd, &mut ws.tmp, &mut ws.sz, &mut ws.sw);
            for i in 0..n {
                ws.rhs[i] = -ws.rd[i] - ws.tmp[i];
            }
            ws.dd.copy_from_slice(&ws.rhs);
            ws.factor.solve(pr, &mut ws.dd);
            if me > 0 {
                for j in 0..me {
                    let ej = &e_dense[j * n..(j + 1) * n];
                    ws.dy[j] = ej.iter().zip(&ws.dd).map(|(a, b)| a * b).sum::<f64>() + ws.re[j];
                }
                lu_solve(&ws.schur, &ws.schur_perm, me, &mut ws.dy);
                for j in 0..me {
                    let c = &ws.kinv_et[j * n..(j + 1) * n];
                    for (o, v) in ws.dd.iter_mut().zip(c) {
                        *o -= v * ws.dy[j];
                    }
                }
            }
            apply_g(&ws.dd, &mut ws.dz, &mut ws.sz, &mut ws.sw);
            for i in 0..m {
                let gdd = ws.dz[i];
                let rc = ws.ds[i];
                let dz = ws.z[i] / ws.s[i] * (gdd + ws.rp[i]) - rc / ws.s[i];
                ws.dz[i] = dz;
                ws.ds[i] = -(rc + ws.s[i] * dz) / ws.z[i];
            }
            if corrector {
                break;
            }
            sigma_mu = centring(&ws.s, &ws.z, &ws.ds, &ws.dz, tau, mu);
            corrector = true;
        }
        take_step(tau, d, &ws.dd, &mut ws.s, &ws.ds, &mut ws.z, &ws.dz, &mut ws.y, &ws.dy);
    }
    if best.0 <= tol.sqrt() {
        d.copy_from_slice(&ws.best);
        return Ok(best.1);
    }
    Err(failure)
}

#[cfg(test)]
mod tests {
    use super::super::ipm::{self, Problem, Side, Workspace};
    use super::*;
    use crate::optimize::starts::SplitMix64;

    /// A random chain QP with every kind of row, and its dense twin for [`ipm::solve`].
    struct Case {
        n: usize,
        u: Vec<f64>,
        c: Vec<f64>,
        q: Vec<f64>,
        g: Vec<ChainForm>,
        h: Vec<f64>,
        bounds: Vec<Bound>,
        e_rows: Vec<ChainForm>,
        e: Vec<f64>,
    }

    impl Case {
        fn new(seed: u64, n: usize) -> Self {
            let mut rng = SplitMix64::new(seed);
            let form = |rng: &mut SplitMix64| ChainForm {
                segment: 1 + (rng.uniform(0.0, n as f64) as usize).min(n - 1),
                coef: [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(0.2, 1.5)],
            };
            let g: Vec<ChainForm> = (0..3 * n).map(|_| form(&mut rng)).collect();
            let h = (0..g.len()).map(|_| rng.uniform(0.05, 0.5)).collect();
            let bounds = (0..n)
                .flat_map(|i| [1.0, -1.0].map(|sign| Bound { index: i, sign, h: 0.8 }))
                .collect();
            let e_rows = vec![form(&mut rng)];
            let u: Vec<f64> = (0..3 * n).map(|_| rng.uniform(-1.0, 1.0)).collect();
            Self {
                n,
                u,
                // Two positive terms and a small negative one: P stays positive definite.
                c: vec![0.7, 0.3, -0.005],
                q: (0..n).map(|_| rng.uniform(-3.0, 3.0)).collect(),
                g,
                h,
                bounds,
                e_rows,
                e: vec![0.05],
            }
        }

        fn problem(&self) -> ChainProblem<'_> {
            ChainProblem {
                n: self.n,
                k3: 1.875,
                gain: -0.875,
                sigma: 0.9,
                low_rank: &self.u,
                low_rank_weights: &self.c,
                q: &self.q,
                g: &self.g,
                h: &self.h,
                bounds: &self.bounds,
                e_rows: &self.e_rows,
                e: &self.e,
            }
        }
    }

    /// The forms as dense rows over d.
    fn dense_rows(pr: &ChainProblem<'_>, forms: &[ChainForm]) -> Vec<f64> {
        let n = pr.n;
        let (mut gz, mut gw) = (vec![0.0; n + 1], vec![0.0; n + 1]);
        let mut out = vec![0.0; forms.len() * n];
        for (r, f) in forms.iter().enumerate() {
            pr.pull(
                std::slice::from_ref(f),
                &[1.0],
                &mut gz,
                &mut gw,
                &mut out[r * n..(r + 1) * n],
            );
        }
        out
    }

    fn dense_p(pr: &ChainProblem<'_>) -> Vec<f64> {
        let n = pr.n;
        let mut p = vec![0.0; n * n];
        let mut e = vec![0.0; n];
        for j in 0..n {
            e.fill(0.0);
            e[j] = 1.0;
            pr.apply_p(&e, &mut p[j * n..(j + 1) * n]);
        }
        p
    }

    #[test]
    fn pull_is_the_adjoint_of_the_forms() {
        let case = Case::new(3, 50);
        let pr = case.problem();
        let mut rng = SplitMix64::new(4);
        let d: Vec<f64> = (0..pr.n).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let y: Vec<f64> = (0..pr.g.len()).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let (mut z, mut w) = (vec![0.0; pr.n + 1], vec![0.0; pr.n + 1]);
        pr.states(&d, &mut z, &mut w);
        let gd: f64 = pr.g.iter().zip(&y).map(|(f, yr)| f.eval(&z, &w) * yr).sum();
        let mut gty = vec![0.0; pr.n];
        pr.pull(pr.g, &y, &mut z, &mut w, &mut gty);
        let dg: f64 = d.iter().zip(&gty).map(|(a, b)| a * b).sum();
        assert!((gd - dg).abs() <= 1e-12 * gd.abs().max(1.0), "{gd} vs {dg}");
    }

    /// The Riccati and Woodbury solve inverts K = P + GᵀWG + diag exactly.
    #[test]
    fn the_factor_inverts_the_normal_matrix() {
        let case = Case::new(5, 60);
        let pr = case.problem();
        let n = pr.n;
        let mut rng = SplitMix64::new(6);
        // Weights spanning the range an interior-point method meets near a solution.
        let wg: Vec<f64> = (0..pr.g.len()).map(|_| 10f64.powf(rng.uniform(-6.0, 6.0))).collect();
        let wb: Vec<f64> = (0..pr.bounds.len())
            .map(|_| 10f64.powf(rng.uniform(-6.0, 3.0)))
            .collect();
        let mut f = Factor::default();
        assert!(f.factor(&pr, &wg, &wb));
        let rows = dense_rows(&pr, pr.g);
        let mut k = dense_p(&pr);
        for (r, &w) in wg.iter().enumerate() {
            let a = &rows[r * n..(r + 1) * n];
            for i in 0..n {
                for j in 0..n {
                    k[i * n + j] += w * a[i] * a[j];
                }
            }
        }
        for (b, &w) in pr.bounds.iter().zip(&wb) {
            k[b.index * n + b.index] += w;
        }
        let v: Vec<f64> = (0..n).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let mut x = v.clone();
        f.solve(&pr, &mut x);
        for i in 0..n {
            let kx: f64 = (0..n).map(|j| k[i * n + j] * x[j]).sum();
            let scale: f64 = (0..n).map(|j| (k[i * n + j] * x[j]).abs()).sum::<f64>().max(1.0);
            assert!((kx - v[i]).abs() <= 1e-8 * scale, "row {i}: {kx} vs {}", v[i]);
        }
    }

    /// The chain method and the dense method reach the same minimiser.
    #[test]
    fn agrees_with_the_dense_method() {
        let settings = Settings {
            max_iterations: 80,
            tolerance: 1e-10,
            step_fraction: 0.99,
        };
        let mut solved = 0;
        for (seed, n) in [(1, 40), (2, 77), (9, 33), (10, 34), (11, 120)] {
            let case = Case::new(seed, n);
            let pr = case.problem();
            let mut d = vec![0.0; n];
            let chain = solve(&pr, settings, &mut ChainWorkspace::default(), &mut d);
            let g = dense_rows(&pr, pr.g);
            let e_rows = dense_rows(&pr, pr.e_rows);
            let p = dense_p(&pr);
            let spans = vec![(0, n); pr.g.len()];
            // Every chain inequality is one stored row, on its + side.
            let sides: Vec<Side> = (0..pr.g.len()).map(|row| Side { row, sign: 1.0 }).collect();
            let dense = Problem {
                n,
                p: &p,
                q: pr.q,
                g: &g,
                spans: &spans,
                sides: &sides,
                h: pr.h,
                bounds: pr.bounds,
                e_rows: &e_rows,
                e: pr.e,
            };
            let mut reference = vec![0.0; n];
            let dres = ipm::solve(&dense, settings, &mut Workspace::default(), &mut reference);
            // Both succeed or both fail (a random case can be infeasible).
            assert_eq!(chain.is_ok(), dres.is_ok(), "seed {seed}: {chain:?} vs {dres:?}");
            if chain.is_err() {
                continue;
            }
            solved += 1;
            // The minimiser is unique (P ≻ 0, its smallest eigenvalue above 0.5 here); both methods
            // stop within their tolerance of it, which bounds the objective gap more tightly than
            // the distance.
            for (a, b) in d.iter().zip(&reference) {
                assert!((a - b).abs() < 1e-3, "seed {seed}: {a} vs {b}");
            }
            let objective = |d: &[f64]| {
                let mut pd = vec![0.0; n];
                pr.apply_p(d, &mut pd);
                d.iter()
                    .zip(&pd)
                    .zip(pr.q)
                    .map(|((x, p), q)| 0.5 * x * p + q * x)
                    .sum::<f64>()
            };
            assert!((objective(&d) - objective(&reference)).abs() < 1e-7 * objective(&reference).abs().max(1.0));
            // And it is feasible: every row and bound holds.
            let (mut z, mut w) = (vec![0.0; n + 1], vec![0.0; n + 1]);
            pr.states(&d, &mut z, &mut w);
            for (f, h) in pr.g.iter().zip(pr.h) {
                assert!(f.eval(&z, &w) <= h + 1e-8);
            }
            assert!((pr.e_rows[0].eval(&z, &w) - pr.e[0]).abs() < 1e-8);
        }
        assert!(solved >= 3, "only {solved} cases were feasible");
    }
}
