//! Rank-revealing least squares, generic over [`Scalar`] so that derivatives pass through it.
//! Closure constraints of planar loops in 3-D have redundant rows, so `A x = b` is solved in the
//! least-squares sense by Householder QR with column pivoting; a rank below the number of
//! unknowns (a singular loop) is reported, never divided through.
//!
//! For the small symmetric matrices of forward dynamics (D_c): Cholesky and Jacobi eigenvalues
//! that work in place, so that no sample allocates.

use std::cmp::Ordering::Greater;

use nalgebra::DMatrix;

use crate::scalar::Scalar;

/// An `r × c` zero matrix in memory the allocator hands over zeroed (nalgebra's `zeros` writes
/// every entry): a large one is fresh pages, which the kernel zeroes only when first touched.
/// A 1000-joint tree's W and η are 8 MB each, and every sample overwrites all of η before
/// anything reads it, so zeroing them at load would only add page faults to the load.
pub(crate) fn zeros<S: Scalar>(r: usize, c: usize) -> DMatrix<S> {
    DMatrix::from_vec(r, c, vec![S::zero(); r * c])
}

/// Scratch for [`Lstsq::solve`], sized once. After a solve it keeps the factorization, so that
/// more right-hand sides for the same matrix cost only [`Lstsq::solve_again`].
#[derive(Clone, Debug)]
pub struct Lstsq<S: Scalar> {
    /// R above the diagonal, the Householder vectors on and below it.
    a: DMatrix<S>,
    b: DMatrix<S>,
    r_diag: Vec<S>,
    /// 1 / `r_diag`: back substitution multiplies (a division's latency, per unknown and
    /// right-hand side, would dominate these small solves).
    r_inv: Vec<S>,
    perm: Vec<usize>,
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
    /// For `rows × cols` matrices and up to `rhs` right-hand sides at once.
    pub fn new(rows: usize, cols: usize, rhs: usize) -> Self {
        Lstsq {
            a: DMatrix::zeros(rows, cols),
            b: DMatrix::zeros(rows, rhs),
            r_diag: vec![S::zero(); cols],
            r_inv: vec![S::zero(); cols],
            perm: vec![0; cols],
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
        self.factor(a)?;
        self.solve_again(b, x);
        Ok(())
    }

    /// Householder QR with column pivoting of `a`, kept for [`Lstsq::solve_again`]. Works on
    /// the column-major storage directly, in plain index loops: these matrices are small (a
    /// loop's 2 × 2 to 6 × n_p), so iterator adaptors and per-entry index arithmetic would
    /// cost more than the flops.
    pub fn factor(&mut self, a: &DMatrix<S>) -> Result<(), RankDeficient> {
        // The sizes as constants for the common small systems (a planar loop's 2 × 2, a
        // spatial one's 6 × 6): the loops below then unroll, with no set-up for trip counts.
        match a.shape() {
            (2, 2) => self.factor_sized(a, 2, 2),
            (3, 3) => self.factor_sized(a, 3, 3),
            (6, 6) => self.factor_sized(a, 6, 6),
            (m, n) => self.factor_sized(a, m, n),
        }
    }

    #[inline(always)]
    fn factor_sized(&mut self, a: &DMatrix<S>, m: usize, n: usize) -> Result<(), RankDeficient> {
        let qa = self.a.as_mut_slice();
        qa.copy_from_slice(a.as_slice());
        for (j, p) in self.perm[..n].iter_mut().enumerate() {
            *p = j;
        }
        let mut r00 = 0.0;
        for j in 0..n {
            // Pivot: the remaining column with the largest norm below row j (the last of equals).
            let mut p = j;
            let mut best = f64::NEG_INFINITY;
            for c in j..n {
                let mut sq = 0.0;
                for x in &qa[c * m + j..(c + 1) * m] {
                    sq += x.re() * x.re();
                }
                if sq.is_nan() || sq >= best {
                    (best, p) = (sq, c);
                }
            }
            if p != j {
                let (left, right) = qa.split_at_mut(p * m);
                left[j * m..(j + 1) * m].swap_with_slice(&mut right[..m]);
                self.perm.swap(j, p);
            }
            let (done, rest) = qa.split_at_mut((j + 1) * m);
            let v = &mut done[j * m + j..];
            let mut sq = S::zero();
            for x in v.iter() {
                sq += *x * *x;
            }
            let norm = sq.sqrt();
            if j == 0 {
                r00 = norm.re();
            }
            if j >= m || r00 == 0.0 || norm.re().partial_cmp(&(RANK_TOL * r00)) != Some(Greater) {
                return Err(RankDeficient {
                    rank: j,
                    ratio: if r00 > 0.0 { norm.re() / r00 } else { 0.0 },
                });
            }
            // Householder reflector v = x − α e1 with α = −sign(x0)‖x‖ (no cancellation),
            // scaled so that H = 1 − v vᵀ (v's squared norm is 2): vᵀv = 2‖x‖(‖x‖ + |x0|).
            let alpha = if v[0].re() >= 0.0 { -norm } else { norm };
            let vtv = (sq - v[0] * alpha) * S::from_f64(2.0);
            v[0] -= alpha;
            let k = (S::from_f64(2.0) / vtv).sqrt();
            for x in v.iter_mut() {
                *x *= k;
            }
            for col in rest.chunks_exact_mut(m) {
                reflect(v, &mut col[j..]);
            }
            self.r_diag[j] = alpha;
            self.r_inv[j] = S::one() / alpha;
        }
        Ok(())
    }

    /// `|R_00| / |R_nn|` of the matrix last factored: an estimate of its condition number
    /// (within a small factor, for column-pivoted QR); infinite before any factorization, 1
    /// for a matrix without columns.
    pub fn condition(&self) -> f64 {
        match (self.r_diag.first(), self.r_diag.last()) {
            (Some(first), Some(last)) if last.re() != 0.0 => first.re().abs() / last.re().abs(),
            (Some(_), Some(_)) => f64::INFINITY,
            _ => 1.0,
        }
    }

    /// Smallest `|R_kk|` of the matrix last factored: about its smallest singular value, so
    /// that `‖residual‖ / smallest_pivot` is about the size of a least-squares step; 0 before
    /// any factorization.
    pub fn smallest_pivot(&self) -> f64 {
        self.r_diag.last().map_or(f64::INFINITY, |r| r.re().abs())
    }

    /// `x` for another right-hand side `b` of the matrix last solved.
    pub fn solve_again(&mut self, b: &DMatrix<S>, x: &mut DMatrix<S>) {
        match self.a.shape() {
            (2, 2) => self.solve_sized(b, x, 2, 2),
            (3, 3) => self.solve_sized(b, x, 3, 3),
            (6, 6) => self.solve_sized(b, x, 6, 6),
            (m, n) => self.solve_sized(b, x, m, n),
        }
    }

    #[inline(always)]
    fn solve_sized(&mut self, b: &DMatrix<S>, x: &mut DMatrix<S>, m: usize, n: usize) {
        let k = b.ncols();
        let (qa, qb) = (self.a.as_slice(), self.b.as_mut_slice());
        let b = b.as_slice();
        for c in 0..k {
            let col = &mut qb[c * m..(c + 1) * m];
            col.copy_from_slice(&b[c * m..(c + 1) * m]);
            for j in 0..n {
                reflect(&qa[j * m + j..(j + 1) * m], &mut col[j..]);
            }
            // Back substitution R y = Qᵀb, then undo the pivoting.
            for j in (0..n).rev() {
                let mut s = col[j];
                for l in j + 1..n {
                    s -= qa[l * m + j] * col[l];
                }
                col[j] = s * self.r_inv[j];
            }
            for j in 0..n {
                x[(self.perm[j], c)] = col[j];
            }
        }
    }
}

/// `y ← (1 − v vᵀ) y`.
#[inline]
fn reflect<S: Scalar>(v: &[S], y: &mut [S]) {
    let mut dot = S::zero();
    for (a, b) in v.iter().zip(y.iter()) {
        dot += *a * *b;
    }
    for (a, b) in v.iter().zip(y.iter_mut()) {
        *b -= *a * dot;
    }
}

/// A Cholesky pivot was not positive: the matrix is not positive definite (to rounding).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NotPositiveDefinite;

/// A = L Lᵀ in place: the lower triangle of the symmetric `a` becomes L (the upper is left).
pub fn cholesky_in_place(a: &mut DMatrix<f64>) -> Result<(), NotPositiveDefinite> {
    let n = a.nrows();
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if d.is_nan() || d <= 0.0 {
            return Err(NotPositiveDefinite);
        }
        let d = d.sqrt();
        a[(j, j)] = d;
        for i in j + 1..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / d;
        }
    }
    Ok(())
}

/// Solves L Lᵀ x = b in place (`l` from [`cholesky_in_place`]).
pub fn cholesky_solve_in_place(l: &DMatrix<f64>, b: &mut [f64]) {
    let n = b.len();
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[(i, k)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[(k, i)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
}

/// A pivot of [`lu_in_place`] was zero (or not finite): the matrix is singular.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SingularMatrix;

/// P A = L U in place with partial pivoting (L unit lower, below the diagonal; U on and above
/// it), the row swaps in `perm`.
pub fn lu_in_place(a: &mut DMatrix<f64>, perm: &mut [usize]) -> Result<(), SingularMatrix> {
    let n = a.nrows();
    for k in 0..n {
        let column = &a.as_slice()[k * n..(k + 1) * n];
        let mut p = k;
        for i in k + 1..n {
            if column[i].abs() > column[p].abs() {
                p = i;
            }
        }
        perm[k] = p;
        if p != k {
            a.swap_rows(p, k);
        }
        let m = a.as_mut_slice();
        let d = m[k * n + k];
        if d == 0.0 || !d.is_finite() {
            return Err(SingularMatrix);
        }
        for l in &mut m[k * n + k + 1..(k + 1) * n] {
            *l /= d;
        }
        // Column by column (contiguous): the trailing block less l u_k.
        let (left, right) = m.split_at_mut((k + 1) * n);
        let l = &left[k * n + k + 1..];
        for column in right.chunks_exact_mut(n) {
            let ukj = column[k];
            for (x, lik) in column[k + 1..].iter_mut().zip(l) {
                *x -= lik * ukj;
            }
        }
    }
    Ok(())
}

/// Solves A X = B in place for many right-hand sides, given as `bt` = Bᵀ (one row per
/// right-hand side; X ᵀ on return), from [`lu_in_place`]'s `lu` and `perm`: each step of the
/// substitutions is then one contiguous axpy over all of them.
pub fn lu_solve_transposed_in_place(lu: &DMatrix<f64>, perm: &[usize], bt: &mut DMatrix<f64>) {
    let n = lu.nrows();
    let rhs = bt.nrows();
    for k in 0..n {
        if perm[k] != k {
            bt.swap_columns(perm[k], k);
        }
    }
    let m = lu.as_slice();
    let x = bt.as_mut_slice();
    for k in 0..n {
        let (head, tail) = x.split_at_mut((k + 1) * rhs);
        let xk = &head[k * rhs..];
        for (xi, lik) in tail
            .chunks_exact_mut(rhs)
            .zip(&m[k * n + k + 1..(k + 1) * n])
        {
            for (a, b) in xi.iter_mut().zip(xk) {
                *a -= lik * b;
            }
        }
    }
    for k in (0..n).rev() {
        let (head, tail) = x.split_at_mut(k * rhs);
        let xk = &mut tail[..rhs];
        let d = m[k * n + k];
        for v in xk.iter_mut() {
            *v /= d;
        }
        for (xi, uik) in head.chunks_exact_mut(rhs).zip(&m[k * n..k * n + k]) {
            for (a, b) in xi.iter_mut().zip(&*xk) {
                *a -= uik * b;
            }
        }
    }
}

/// The eigenvalues of the symmetric `a` into `ev`, by cyclic Jacobi rotations on `work` (a
/// copy, same size): no allocation, and accurate for the small matrices here (D_c is n_a × n_a).
pub fn symmetric_eigenvalues(a: &DMatrix<f64>, work: &mut DMatrix<f64>, ev: &mut [f64]) {
    let n = a.nrows();
    work.copy_from(a);
    let w = work;
    for _sweep in 0..64 {
        let (mut off, mut diag) = (0.0, 0.0);
        for p in 0..n {
            diag += w[(p, p)] * w[(p, p)];
            for q in p + 1..n {
                off += w[(p, q)] * w[(p, q)];
            }
        }
        if off.is_nan() || off <= f64::EPSILON * f64::EPSILON * diag {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = w[(p, q)];
                if apq == 0.0 {
                    continue;
                }
                // The rotation (c, s) = (cos φ, sin φ) that zeroes the (p, q) entry:
                // t = tan φ is the smaller root of t² + 2θt − 1 = 0, θ = cot 2φ.
                let theta = (w[(q, q)] - w[(p, p)]) / (2.0 * apq);
                let t = if theta.abs() > 1e150 {
                    0.5 / theta
                } else {
                    theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt())
                };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let (kp, kq) = (w[(k, p)], w[(k, q)]);
                    w[(k, p)] = c * kp - s * kq;
                    w[(k, q)] = s * kp + c * kq;
                }
                for k in 0..n {
                    let (pk, qk) = (w[(p, k)], w[(q, k)]);
                    w[(p, k)] = c * pk - s * qk;
                    w[(q, k)] = s * pk + c * qk;
                }
            }
        }
    }
    for (i, e) in ev.iter_mut().enumerate() {
        *e = w[(i, i)];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_and_jacobi_eigenvalues_match_nalgebra() {
        // A random symmetric positive definite matrix: B Bᵀ + 0.1·1.
        let b = DMatrix::from_fn(4, 4, |i, j| ((3 * i + 7 * j) as f64 * 0.37).sin());
        let a = &b * b.transpose() + DMatrix::identity(4, 4) * 0.1;
        let mut l = a.clone();
        cholesky_in_place(&mut l).unwrap();
        let mut x = [1.0, -2.0, 0.5, 3.0];
        cholesky_solve_in_place(&l, &mut x);
        let back = &a * nalgebra::DVector::from_column_slice(&x);
        for (i, want) in [1.0, -2.0, 0.5, 3.0].iter().enumerate() {
            assert!((back[i] - want).abs() < 1e-12);
        }
        let mut ev = [0.0; 4];
        symmetric_eigenvalues(&a, &mut DMatrix::zeros(4, 4), &mut ev);
        ev.sort_by(f64::total_cmp);
        let mut want: Vec<f64> = a.clone().symmetric_eigenvalues().iter().copied().collect();
        want.sort_by(f64::total_cmp);
        for (g, w) in ev.iter().zip(&want) {
            assert!((g - w).abs() < 1e-12 * want[3], "{ev:?} vs {want:?}");
        }
        let mut not_pd = a.clone();
        not_pd[(2, 2)] = -1.0;
        assert_eq!(cholesky_in_place(&mut not_pd), Err(NotPositiveDefinite));
    }

    #[test]
    fn lu_solves_a_general_matrix_and_reports_a_singular_one() {
        // Not symmetric, and a small first pivot: the rows must be swapped.
        let a = DMatrix::from_fn(5, 5, |i, j| {
            ((3 * i + 7 * j + i * j) as f64 * 0.37).sin() + if i == j && i > 0 { 2.0 } else { 0.0 }
        });
        let x_true = DMatrix::from_fn(5, 3, |i, j| (i as f64) - 0.5 * j as f64);
        let b = &a * &x_true;
        let (mut lu, mut perm) = (a.clone(), [0; 5]);
        lu_in_place(&mut lu, &mut perm).unwrap();
        let mut bt = b.transpose();
        lu_solve_transposed_in_place(&lu, &perm, &mut bt);
        assert!(
            (&bt.transpose() - &x_true).amax() < 1e-12,
            "{bt} vs {x_true}"
        );
        let mut singular = a.clone();
        singular.column_mut(2).fill(0.0);
        assert_eq!(lu_in_place(&mut singular, &mut perm), Err(SingularMatrix));
    }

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
        let b2 = &a * DMatrix::from_row_slice(2, 1, &[3.0, 0.25]);
        ls.solve_again(&b2, &mut x);
        assert!((&x - DMatrix::from_row_slice(2, 1, &[3.0, 0.25])).norm() < 1e-14);
        let dep = DMatrix::from_row_slice(3, 2, &[1.0, 2.0, 2.0, 4.0, -1.0, -2.0]);
        let err = ls.solve(&dep, &b, &mut x).unwrap_err();
        assert_eq!(err.rank, 1);
    }
}
