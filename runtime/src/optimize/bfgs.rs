//! A block-diagonal damped BFGS model, one block per drone and axis.
//!
//! The feasibility rows never couple drones or axes, so with a Hessian model over the same
//! blocks every QP splits into 3·D independent small problems ([`super::qp`]). Coupling
//! through the objective (separation, distances, polytopes) is still seen by the gradient;
//! only its curvature across blocks is dropped.
//!
//! Blocks of at most [`LONG_BLOCK`] variables are dense matrices. Longer blocks (long horizons)
//! keep the last [`MEMORY`] damped pairs instead, B = σI + Σᵢ (rᵢrᵢᵀ/sᵢᵀrᵢ − bᵢbᵢᵀ/sᵢᵀbᵢ) with
//! bᵢ = Bᵢ₋₁sᵢ (the unrolled limited-memory BFGS, Nocedal and Wright §7.2): O(n) memory and
//! time per block instead of O(n²), and the σI + low-rank form the chain QPs of
//! [`super::ipm_chain`] solve in O(n).

use std::borrow::Cow;

use super::HessianOptions;

/// Blocks with more variables than this use the limited-memory model, and their QPs the chain
/// rows and solver ([`super::reduce::ChainRows`], [`super::ipm_chain`]). Below it the dense model
/// and QPs are cheap (the paper's missions have at most 20 waypoints per axis) and keep
/// the full curvature history.
pub(crate) const LONG_BLOCK: usize = 32;

/// Pairs a limited-memory block keeps.
const MEMORY: usize = 8;

/// One limited-memory block.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Limited {
    n: usize,
    sigma: f64,
    /// Pairs (sᵢ, rᵢ), oldest first, with bᵢ = Bᵢ₋₁sᵢ and the two curvatures.
    s: Vec<Vec<f64>>,
    r: Vec<Vec<f64>>,
    b: Vec<Vec<f64>>,
    sr: Vec<f64>,
    sb: Vec<f64>,
}

impl Limited {
    fn new(n: usize, sigma: f64) -> Self {
        Self {
            n,
            sigma,
            s: Vec::new(),
            r: Vec::new(),
            b: Vec::new(),
            sr: Vec::new(),
            sb: Vec::new(),
        }
    }

    /// out = B·v using the first `pairs` pairs.
    fn apply_first(&self, pairs: usize, v: &[f64], out: &mut [f64]) {
        for (o, x) in out.iter_mut().zip(v) {
            *o = self.sigma * x;
        }
        for i in 0..pairs {
            let tr = dot(&self.r[i], v) / self.sr[i];
            let tb = dot(&self.b[i], v) / self.sb[i];
            for ((o, r), b) in out.iter_mut().zip(&self.r[i]).zip(&self.b[i]) {
                *o += tr * r - tb * b;
            }
        }
    }

    /// Recomputes every bᵢ = Bᵢ₋₁sᵢ (after σ changed or the oldest pair was dropped). Each
    /// stored pair has sᵢᵀrᵢ > 0, so every Bᵢ stays positive definite.
    fn rebuild(&mut self) {
        let mut b = vec![0.0; self.n];
        for i in 0..self.s.len() {
            self.apply_first(i, &self.s[i], &mut b);
            self.sb[i] = dot(&self.s[i], &b);
            self.b[i].clone_from(&b);
        }
    }

    fn push(&mut self, s: &[f64], r: &[f64], sr: f64) {
        if self.s.len() == MEMORY {
            for v in [&mut self.s, &mut self.r, &mut self.b] {
                v.remove(0);
            }
            self.sr.remove(0);
            self.sb.remove(0);
        }
        self.s.push(s.to_vec());
        self.r.push(r.to_vec());
        self.b.push(vec![0.0; self.n]);
        self.sr.push(sr);
        self.sb.push(0.0);
    }

    /// σ of B = σI + Σ c_t u_t u_tᵀ.
    pub(crate) fn sigma(&self) -> f64 {
        self.sigma
    }

    /// The u_t (`n` each, concatenated) and c_t of B = σI + Σ c_t u_t u_tᵀ.
    pub(crate) fn low_rank(&self, u: &mut Vec<f64>, c: &mut Vec<f64>) {
        u.clear();
        c.clear();
        for i in 0..self.s.len() {
            u.extend_from_slice(&self.r[i]);
            c.push(1.0 / self.sr[i]);
            u.extend_from_slice(&self.b[i]);
            c.push(-1.0 / self.sb[i]);
        }
    }

    /// The block without its first `drop` variables: the pairs restricted to the rest (a
    /// pair whose restriction has lost its positive curvature is left out).
    fn trailing(&self, drop: usize) -> Self {
        let k = self.n - drop;
        let mut out = Self::new(k, self.sigma);
        for i in 0..self.s.len() {
            let (s, r) = (&self.s[i][drop..], &self.r[i][drop..]);
            let sr = dot(s, r);
            if sr > 0.0 && sr.is_finite() {
                out.push(s, r, sr);
            }
        }
        out.rebuild();
        out
    }

    fn dense(&self) -> Vec<f64> {
        let n = self.n;
        let mut a = vec![0.0; n * n];
        let mut e = vec![0.0; n];
        for j in 0..n {
            e.fill(0.0);
            e[j] = 1.0;
            self.apply_first(self.s.len(), &e, &mut a[j * n..(j + 1) * n]);
        }
        a
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// B = blockdiag(B₀, …, B_{D−1}), each symmetric positive definite: dense row-major blocks,
/// or limited-memory ones for blocks longer than [`LONG_BLOCK`].
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct BlockBfgs {
    block: usize,
    blocks: usize,
    /// The dense blocks (empty when the blocks are limited-memory).
    mats: Vec<f64>,
    /// The limited-memory blocks (empty when the blocks are dense).
    limited: Vec<Limited>,
    /// Whether a block has seen an accepted update (its first one rescales it).
    updated: Vec<bool>,
    bs: Vec<f64>,
    r: Vec<f64>,
}

impl BlockBfgs {
    /// `blocks` identity blocks of size `block`, scaled by `scale`.
    pub(crate) fn new(blocks: usize, block: usize, scale: f64) -> Self {
        let long = block > LONG_BLOCK;
        let mut b = Self {
            block,
            blocks,
            mats: if long {
                Vec::new()
            } else {
                vec![0.0; blocks * block * block]
            },
            limited: if long {
                vec![Limited::new(block, scale); blocks]
            } else {
                Vec::new()
            },
            updated: vec![false; blocks],
            bs: vec![0.0; block],
            r: vec![0.0; block],
        };
        b.reset(scale);
        b
    }

    pub(crate) fn block(&self) -> usize {
        self.block
    }

    /// Back to `scale`·I, as after a QP failure.
    pub(crate) fn reset(&mut self, scale: f64) {
        let m = self.block;
        self.mats.fill(0.0);
        if !self.mats.is_empty() {
            for blk in 0..self.blocks {
                for i in 0..m {
                    self.mats[blk * m * m + i * m + i] = scale;
                }
            }
        }
        for l in &mut self.limited {
            *l = Limited::new(m, scale);
        }
        self.updated.fill(false);
    }

    /// Each block without its first `drop` rows and columns (the model restricted to the
    /// trailing variables, as when a shrinking-horizon re-plan fixes leading waypoints).
    pub(crate) fn trailing(&self, drop: usize) -> Self {
        let (m, k) = (self.block, self.block - drop.min(self.block));
        let mut out = Self::new(self.blocks, k, 1.0);
        for blk in 0..self.blocks {
            match (self.limited.get(blk), k > LONG_BLOCK) {
                (Some(l), true) => out.limited[blk] = l.trailing(m - k),
                _ => {
                    let a = self.matrix(blk);
                    for i in 0..k {
                        for j in 0..k {
                            out.mats[blk * k * k + i * k + j] = a[(i + m - k) * m + j + m - k];
                        }
                    }
                }
            }
        }
        out.updated.copy_from_slice(&self.updated);
        out
    }

    /// Block `b`, full and row-major (formed on the fly for a limited-memory block).
    pub(crate) fn matrix(&self, b: usize) -> Cow<'_, [f64]> {
        match self.limited.get(b) {
            Some(l) => Cow::Owned(l.dense()),
            None => {
                let m = self.block;
                Cow::Borrowed(&self.mats[b * m * m..(b + 1) * m * m])
            }
        }
    }

    /// Block `b` in limited-memory form, if it is one.
    pub(crate) fn limited(&self, b: usize) -> Option<&Limited> {
        self.limited.get(b)
    }

    /// dᵀBd.
    pub(crate) fn quad(&self, d: &[f64]) -> f64 {
        let m = self.block;
        let mut total = 0.0;
        let mut bd = vec![0.0; if self.limited.is_empty() { 0 } else { m }];
        for (blk, db) in d.chunks_exact(m).enumerate() {
            if let Some(l) = self.limited.get(blk) {
                l.apply_first(l.s.len(), db, &mut bd);
                total += dot(db, &bd);
                continue;
            }
            let a = &self.mats[blk * m * m..(blk + 1) * m * m];
            for i in 0..m {
                let row = &a[i * m..(i + 1) * m];
                let bi: f64 = row.iter().zip(db).map(|(x, y)| x * y).sum();
                total += db[i] * bi;
            }
        }
        total
    }

    /// Powell-damped BFGS update of each block with its slice of (s, y) (Nocedal and Wright,
    /// Procedure 18.2): the damping keeps every block positive definite, which the
    /// interior-point QP needs, even where the smooth robustness is locally concave.
    pub(crate) fn update(&mut self, s: &[f64], y: &[f64], options: &HessianOptions) {
        let m = self.block;
        for blk in 0..self.blocks {
            let (sb, yb) = (&s[blk * m..(blk + 1) * m], &y[blk * m..(blk + 1) * m]);
            let ss: f64 = sb.iter().map(|v| v * v).sum();
            if ss < 1e-24 {
                continue;
            }
            let sy: f64 = dot(sb, yb);
            let first = !self.updated[blk] && sy > 0.0;
            let first_scale = || (dot(yb, yb) / sy).clamp(options.first_scale_min, options.first_scale_max);
            if let Some(l) = self.limited.get_mut(blk) {
                if first {
                    *l = Limited::new(m, first_scale());
                }
                l.apply_first(l.s.len(), sb, &mut self.bs);
            } else {
                let a = &mut self.mats[blk * m * m..(blk + 1) * m * m];
                if first {
                    a.fill(0.0);
                    let scale = first_scale();
                    for i in 0..m {
                        a[i * m + i] = scale;
                    }
                }
                for i in 0..m {
                    self.bs[i] = dot(&a[i * m..(i + 1) * m], sb);
                }
            }
            self.updated[blk] = true;
            let sbs: f64 = dot(sb, &self.bs);
            if !(sbs > 0.0 && sbs.is_finite() && sy.is_finite()) {
                continue;
            }
            let damp = options.damping;
            let theta = if sy >= damp * sbs {
                1.0
            } else {
                (1.0 - damp) * sbs / (sbs - sy)
            };
            for ((r, &yi), &bsi) in self.r.iter_mut().zip(yb).zip(&self.bs) {
                *r = theta * yi + (1.0 - theta) * bsi;
            }
            let sr: f64 = dot(sb, &self.r);
            if !(sr > 0.0 && sr.is_finite()) {
                continue;
            }
            if let Some(l) = self.limited.get_mut(blk) {
                // With few pairs kept, σ carries the curvature the dropped pairs held: the
                // newest pair's rᵀr/sᵀr (Nocedal and Wright eq. 7.20), within the first scale's
                // bounds.
                l.sigma = (dot(&self.r, &self.r) / sr).clamp(options.first_scale_min, options.first_scale_max);
                l.push(sb, &self.r, sr);
                l.rebuild();
                continue;
            }
            let a = &mut self.mats[blk * m * m..(blk + 1) * m * m];
            for i in 0..m {
                for j in 0..m {
                    a[i * m + j] += self.r[i] * self.r[j] / sr - self.bs[i] * self.bs[j] / sbs;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn damped_update_stays_positive_definite_on_negative_curvature() {
        let mut b = BlockBfgs::new(2, 2, 1.0);
        // sᵀy < 0 on block 0: undamped BFGS would lose definiteness.
        b.update(
            &[1.0, 0.0, 0.5, 0.5],
            &[-1.0, 0.2, 1.0, 0.3],
            &HessianOptions::default(),
        );
        for d in [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [1.0, -1.0, 1.0, -1.0],
            [0.3, 0.7, -2.0, 1.0],
        ] {
            assert!(b.quad(&d) > 0.0, "{d:?}");
        }
    }

    #[test]
    fn secant_condition_holds_without_damping() {
        let mut b = BlockBfgs::new(1, 3, 1.0);
        let (s, y) = ([0.1, -0.2, 0.3], [0.3, -0.1, 0.5]);
        let o = HessianOptions::default();
        b.update(&[0.0; 3], &[0.0; 3], &o);
        b.updated[0] = true;
        b.update(&s, &y, &o);
        let bs: Vec<f64> = (0..3).map(|i| (0..3).map(|j| b.mats[i * 3 + j] * s[j]).sum()).collect();
        for i in 0..3 {
            assert!((bs[i] - y[i]).abs() < 1e-12, "{bs:?} vs {y:?}");
        }
    }

    fn random_pairs(n: usize, count: usize) -> Vec<(Vec<f64>, Vec<f64>)> {
        let mut rng = crate::optimize::starts::SplitMix64::new(21);
        (0..count)
            .map(|_| {
                let s: Vec<f64> = (0..n).map(|_| rng.uniform(-1.0, 1.0)).collect();
                // Curvature of either sign, so that some updates are damped.
                let y: Vec<f64> = s
                    .iter()
                    .map(|v| v * rng.uniform(-0.5, 3.0) + rng.uniform(-0.1, 0.1))
                    .collect();
                (s, y)
            })
            .collect()
    }

    /// A long block keeps the secant condition of its newest (damped) pair, stays positive
    /// definite through damped updates and more pairs than it keeps, and its low-rank form is
    /// the matrix it applies.
    #[test]
    fn limited_memory_blocks_are_secant_and_positive_definite() {
        let n = LONG_BLOCK + 7;
        let o = HessianOptions::default();
        let mut b = BlockBfgs::new(2, n, 1.0);
        assert!(b.mats.is_empty() && b.limited.len() == 2);
        for (s, y) in random_pairs(n, 3 * MEMORY) {
            let (s2, y2): (Vec<f64>, Vec<f64>) = (
                s.iter().chain(&s).copied().collect(),
                y.iter().chain(&y).copied().collect(),
            );
            b.update(&s2, &y2, &o);
            let l = &b.limited[0];
            let last = l.s.len() - 1;
            let mut bs = vec![0.0; n];
            l.apply_first(l.s.len(), &l.s[last], &mut bs);
            for (a, r) in bs.iter().zip(&l.r[last]) {
                assert!((a - r).abs() <= 1e-9 * r.abs().max(1.0), "B·s = {a}, r = {r}");
            }
            assert!(b.quad(&s2) > 0.0);
        }
        assert_eq!(b.limited[0].s.len(), MEMORY);
        let l = b.limited(0).unwrap();
        let dense = b.matrix(0);
        let (mut u, mut c) = (Vec::new(), Vec::new());
        l.low_rank(&mut u, &mut c);
        for i in 0..n {
            for j in 0..n {
                let lr: f64 = u.chunks_exact(n).zip(&c).map(|(v, w)| w * v[i] * v[j]).sum();
                let expect = lr + if i == j { l.sigma() } else { 0.0 };
                assert!((dense[i * n + j] - expect).abs() < 1e-9 * expect.abs().max(1.0));
            }
        }
        // Restricted to the trailing variables it stays a positive definite model, dense
        // once the block is short.
        for drop in [3, n - LONG_BLOCK] {
            let t = b.trailing(drop);
            assert_eq!(t.limited.is_empty(), n - drop <= LONG_BLOCK);
            let d: Vec<f64> = (0..2 * (n - drop)).map(|i| ((i * 7) % 5) as f64 - 2.0).collect();
            assert!(t.quad(&d) > 0.0);
        }
    }
}
