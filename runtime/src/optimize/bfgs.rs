//! A block-diagonal damped BFGS model, one dense block per drone and axis.
//!
//! The feasibility rows never couple drones or axes, so with a Hessian model over the same
//! blocks every QP splits into 3·D independent small problems ([`super::qp`]). Coupling
//! through the objective (separation, distances, polytopes) is still seen by the gradient;
//! only its curvature across blocks is dropped.

/// B = blockdiag(B₀, …, B_{D−1}), each symmetric positive definite, stored full row-major.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct BlockBfgs {
    block: usize,
    blocks: usize,
    mats: Vec<f64>,
    /// Whether a block has seen an accepted update (its first one rescales it).
    updated: Vec<bool>,
    bs: Vec<f64>,
    r: Vec<f64>,
}

use super::HessianOptions;

impl BlockBfgs {
    /// `blocks` identity blocks of size `block`, scaled by `scale`.
    pub(crate) fn new(blocks: usize, block: usize, scale: f64) -> Self {
        let mut b = Self {
            block,
            blocks,
            mats: vec![0.0; blocks * block * block],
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
        for blk in 0..self.blocks {
            for i in 0..m {
                self.mats[blk * m * m + i * m + i] = scale;
            }
        }
        self.updated.fill(false);
    }

    /// Each block without its first `drop` rows and columns (the model restricted to the
    /// trailing variables, as when a shrinking-horizon re-plan fixes leading waypoints).
    pub(crate) fn trailing(&self, drop: usize) -> Self {
        let (m, k) = (self.block, self.block - drop.min(self.block));
        let mut out = Self::new(self.blocks, k, 1.0);
        for blk in 0..self.blocks {
            let a = &self.mats[blk * m * m..(blk + 1) * m * m];
            for i in 0..k {
                for j in 0..k {
                    out.mats[blk * k * k + i * k + j] = a[(i + m - k) * m + j + m - k];
                }
            }
        }
        out.updated.copy_from_slice(&self.updated);
        out
    }

    /// Block `b`, full and row-major.
    pub(crate) fn matrix(&self, b: usize) -> &[f64] {
        let m = self.block;
        &self.mats[b * m * m..(b + 1) * m * m]
    }

    /// dᵀBd.
    pub(crate) fn quad(&self, d: &[f64]) -> f64 {
        let m = self.block;
        let mut total = 0.0;
        for (blk, db) in d.chunks_exact(m).enumerate() {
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
            let sy: f64 = sb.iter().zip(yb).map(|(a, b)| a * b).sum();
            if !self.updated[blk] && sy > 0.0 {
                let yy: f64 = yb.iter().map(|v| v * v).sum();
                let scale = (yy / sy).clamp(options.first_scale_min, options.first_scale_max);
                let a = &mut self.mats[blk * m * m..(blk + 1) * m * m];
                a.fill(0.0);
                for i in 0..m {
                    a[i * m + i] = scale;
                }
            }
            self.updated[blk] = true;
            let a = &mut self.mats[blk * m * m..(blk + 1) * m * m];
            for i in 0..m {
                self.bs[i] = a[i * m..(i + 1) * m].iter().zip(sb).map(|(x, y)| x * y).sum();
            }
            let sbs: f64 = sb.iter().zip(&self.bs).map(|(a, b)| a * b).sum();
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
            let sr: f64 = sb.iter().zip(&self.r).map(|(a, b)| a * b).sum();
            if !(sr > 0.0 && sr.is_finite()) {
                continue;
            }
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
}
