//! Rank-revealing least squares, generic over [`Scalar`] so that derivatives pass through it.
//! Closure constraints of planar loops in 3-D have redundant rows, so `A x = b` is solved in the
//! least-squares sense by Householder QR with column pivoting; a rank below the number of
//! unknowns (a singular loop) is reported, never divided through.

use nalgebra::DMatrix;

use crate::scalar::Scalar;

/// Scratch for [`lstsq`], sized once.
#[derive(Clone, Debug)]
pub struct Lstsq<S: Scalar> {
    a: DMatrix<S>,
    b: DMatrix<S>,
    perm: Vec<usize>,
    norms: Vec<f64>,
}

/// `A` lost rank: `|R_kk| / |R_00|` at the first dropped pivot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RankDeficient {
    pub rank: usize,
    pub ratio: f64,
}

/// Relative pivot size below which a column counts as dependent.
pub const RANK_TOL: f64 = 1e-9;

impl<S: Scalar> Lstsq<S> {
    pub fn new(rows: usize, cols: usize, rhs: usize) -> Self {
        Lstsq {
            a: DMatrix::zeros(rows, cols),
            b: DMatrix::zeros(rows, rhs),
            perm: vec![0; cols],
            norms: vec![0.0; cols],
        }
    }

    /// Solves `a x = b` in the least-squares sense (`a` is rows × cols with full column rank),
    /// writing `x` (cols × rhs) into `x`.
    pub fn solve(
        &mut self,
        a: &DMatrix<S>,
        b: &DMatrix<S>,
        x: &mut DMatrix<S>,
    ) -> Result<(), RankDeficient> {
        let (m, n) = a.shape();
        let k = b.ncols();
        self.a.copy_from(a);
        self.b.copy_from(b);
        let (qa, qb) = (&mut self.a, &mut self.b);
        for j in 0..n {
            self.perm[j] = j;
        }
        let mut r00 = 0.0;
        for j in 0..n {
            // Pivot: the remaining column with the largest norm below row j.
            for c in j..n {
                self.norms[c] = (j..m)
                    .map(|r| qa[(r, c)].re() * qa[(r, c)].re())
                    .sum::<f64>();
            }
            let p = (j..n)
                .max_by(|&x, &y| self.norms[x].total_cmp(&self.norms[y]))
                .unwrap_or(j);
            if p != j {
                qa.swap_columns(j, p);
                self.perm.swap(j, p);
            }
            let mut sq = S::zero();
            for r in j..m {
                sq += qa[(r, j)] * qa[(r, j)];
            }
            let norm = sq.sqrt();
            if j == 0 {
                r00 = norm.re();
            }
            if j >= m
                || r00 == 0.0
                || norm.re().partial_cmp(&(RANK_TOL * r00)) != Some(std::cmp::Ordering::Greater)
            {
                return Err(RankDeficient {
                    rank: j,
                    ratio: if r00 > 0.0 { norm.re() / r00 } else { 0.0 },
                });
            }
            // Householder reflector v = x − α e1 with α = −sign(x0)‖x‖ (no cancellation).
            let alpha = if qa[(j, j)].re() >= 0.0 { -norm } else { norm };
            qa[(j, j)] -= alpha;
            let mut vtv = S::zero();
            for r in j..m {
                vtv += qa[(r, j)] * qa[(r, j)];
            }
            for c in j + 1..n {
                let mut dot = S::zero();
                for r in j..m {
                    dot += qa[(r, j)] * qa[(r, c)];
                }
                let s = dot * S::from_f64(2.0) / vtv;
                for r in j..m {
                    let vr = qa[(r, j)];
                    qa[(r, c)] -= vr * s;
                }
            }
            for c in 0..k {
                let mut dot = S::zero();
                for r in j..m {
                    dot += qa[(r, j)] * qb[(r, c)];
                }
                let s = dot * S::from_f64(2.0) / vtv;
                for r in j..m {
                    let vr = qa[(r, j)];
                    qb[(r, c)] -= vr * s;
                }
            }
            qa[(j, j)] = alpha;
        }
        // Back substitution R y = Qᵀb, then undo the pivoting.
        for c in 0..k {
            for j in (0..n).rev() {
                let mut s = qb[(j, c)];
                for l in j + 1..n {
                    s -= qa[(j, l)] * qb[(l, c)];
                }
                qb[(j, c)] = s / qa[(j, j)];
            }
            for j in 0..n {
                x[(self.perm[j], c)] = qb[(j, c)];
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn redundant_rows_are_fine_and_rank_loss_is_reported() {
        // Third row = first + second: consistent, rank 2 = cols.
        let a = DMatrix::from_row_slice(3, 2, &[1.0, 2.0, 3.0, -1.0, 4.0, 1.0]);
        let x_true = DMatrix::from_row_slice(2, 1, &[0.5, -2.0]);
        let b = &a * &x_true;
        let mut ls = Lstsq::new(3, 2, 1);
        let mut x = DMatrix::zeros(2, 1);
        ls.solve(&a, &b, &mut x).unwrap();
        assert!((&x - &x_true).norm() < 1e-14);
        let dep = DMatrix::from_row_slice(3, 2, &[1.0, 2.0, 2.0, 4.0, -1.0, -2.0]);
        let err = ls.solve(&dep, &b, &mut x).unwrap_err();
        assert_eq!(err.rank, 1);
    }
}
