//! Small allocation-free linear-algebra kernels for the control loops and
//! the DRC (Cholesky, damped least squares, 6 × n products).

use nalgebra::{DMatrix, Matrix6, Matrix6xX, Vector3, Vector6};

use super::Se3;

/// In-place Cholesky factorisation `A = L Lᵀ` of a symmetric positive
/// definite matrix (the lower triangle is overwritten by `L`). `false` if
/// `A` is not positive definite.
#[inline]
pub(crate) fn cholesky_in_place(a: &mut DMatrix<f64>) -> bool {
    let n = a.nrows();
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if d.is_nan() || d <= 0.0 || d.is_infinite() {
            return false;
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
    true
}

/// Solves `L Lᵀ x = b` in place with the factor of [`cholesky_in_place`].
#[inline]
pub(crate) fn cholesky_solve_in_place(l: &DMatrix<f64>, b: &mut [f64]) {
    let n = l.nrows();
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

/// `X ← A⁻¹ X` for `A = L Lᵀ` (the factor of [`cholesky_in_place`]), every
/// column of `x` a right-hand side, in one call; with `X = I` on entry it
/// leaves `A⁻¹`. Each column gives the same bits as
/// [`cholesky_solve_in_place`] on that column.
#[inline]
pub(crate) fn cholesky_solve_columns_in_place(l: &DMatrix<f64>, x: &mut DMatrix<f64>) {
    let n = l.nrows();
    for column in x.as_mut_slice().chunks_exact_mut(n) {
        cholesky_solve_in_place(l, column);
    }
}

/// `x ← x A⁻¹` for `A = L Lᵀ` (the factor of [`cholesky_in_place`]): the
/// six rows of `x` are six right-hand sides, solved together so that their
/// substitution chains run side by side instead of one after another.
#[inline]
pub(crate) fn cholesky_right_solve_in_place(l: &DMatrix<f64>, x: &mut Matrix6xX<f64>) {
    let n = l.nrows();
    // x A⁻¹ = (A⁻¹ xᵀ)ᵀ: column i of x is row i of the solution.
    for i in 0..n {
        let mut s: Vector6<f64> = x.column(i).into_owned();
        for k in 0..i {
            s -= x.column(k) * l[(i, k)];
        }
        x.set_column(i, &(s / l[(i, i)]));
    }
    for i in (0..n).rev() {
        let mut s: Vector6<f64> = x.column(i).into_owned();
        for k in i + 1..n {
            s -= x.column(k) * l[(k, i)];
        }
        x.set_column(i, &(s / l[(i, i)]));
    }
}

/// The 6-vector pose error `[p_d − p; log(R_d Rᵀ)]` (world frame).
#[inline]
pub(crate) fn pose_error(
    desired_p: &Vector3<f64>,
    desired_r: &nalgebra::Matrix3<f64>,
    x: &Se3,
) -> Vector6<f64> {
    let e = desired_p - x.translation;
    let w = super::rotation_log(&(desired_r * x.rotation.transpose()));
    Vector6::new(e.x, e.y, e.z, w.x, w.y, w.z)
}

/// `Jᵀ (J Jᵀ + λ² I)⁻¹ y` (damped least squares), or `None` if the damped
/// matrix is not positive definite (only with λ = 0 at a singularity).
#[inline]
pub(crate) fn dls_solve(
    j: &Matrix6xX<f64>,
    lambda: f64,
    y: &Vector6<f64>,
    out: &mut [f64],
) -> Option<()> {
    let mut a = product_transpose(j, j);
    for k in 0..6 {
        a[(k, k)] += lambda * lambda;
    }
    let z = a.cholesky()?.solve(y);
    transpose_mul(j, &z, out);
    Some(())
}

/// `A Bᵀ` for two 6 × n matrices, without allocating.
#[inline]
pub(crate) fn product_transpose(a: &Matrix6xX<f64>, b: &Matrix6xX<f64>) -> Matrix6<f64> {
    let mut out = Matrix6::zeros();
    for k in 0..a.ncols() {
        let (ca, cb) = (a.column(k), b.column(k));
        for c in 0..6 {
            for r in 0..6 {
                out[(r, c)] += ca[r] * cb[c];
            }
        }
    }
    out
}

/// `out = Aᵀ x` for a 6 × n matrix `A`.
#[inline]
pub(crate) fn transpose_mul(a: &Matrix6xX<f64>, x: &Vector6<f64>, out: &mut [f64]) {
    for (c, o) in out.iter_mut().enumerate() {
        *o = a.column(c).dot(x);
    }
}

/// `A x` for a 6 × n matrix `A` and an n-slice.
#[inline]
pub(crate) fn mul_slice(a: &Matrix6xX<f64>, x: &[f64]) -> Vector6<f64> {
    let mut out = Vector6::zeros();
    for (c, xc) in x.iter().enumerate() {
        out += a.column(c) * *xc;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn right_solve_equals_the_product_with_the_inverse() {
        let n = 7;
        let b = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 11) as f64 * 0.1 - 0.4);
        let a = &b * b.transpose() + DMatrix::identity(n, n) * 0.5;
        let mut l = a.clone();
        assert!(cholesky_in_place(&mut l));
        let x0 = Matrix6xX::from_fn(n, |r, c| (r as f64 - 2.0) * 0.3 + c as f64 * 0.05);
        let mut x = x0.clone();
        cholesky_right_solve_in_place(&l, &mut x);
        let expect = &x0 * a.clone().try_inverse().unwrap();
        assert!((x - expect).amax() < 1e-12);
    }
}
