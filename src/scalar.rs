//! The scalar types the response, loads and stability stages are generic over (PHYSICS.md §9.5).
//!
//! `f64` for the solves, [`Dual64`] for one directional derivative at a converged solution: the
//! ε part carries d/dD of every model quantity (modal matrices, shapes, controls, inflow, state)
//! along one direction, so a single evaluation of the residual or of the hub loads in `Dual64`
//! gives its exact directional derivative; [`DualSVec64`] carries N directions in one evaluation
//! (the six trim unknowns of the sensitivities). Iterative solvers are never differentiated
//! through (rule 2 of §9.5): the derivatives of converged states come from the implicit-function
//! theorem.

use nalgebra::{ClosedAddAssign, ClosedMulAssign, ClosedSubAssign, DMatrix, DVector, SVector};
use num_dual::{Derivative, Dual64, DualNum, DualSVec64};

/// A real scalar with an optional first-order tangent.
pub trait Scalar:
    DualNum<Primitive = f64>
    + Copy
    + nalgebra::Scalar
    + ClosedAddAssign
    + ClosedSubAssign
    + ClosedMulAssign
    + num_traits::Zero
    + num_traits::One
{
    /// The number with value `value` and tangent `slope` (the tangent is dropped for `f64`).
    fn lift(value: f64, slope: f64) -> Self;
    /// The tangent part (0 for `f64`).
    fn slope(&self) -> f64;
    /// The value part.
    fn value(&self) -> f64 {
        self.re()
    }
    /// c += a·b. Dual numbers split the product into f64 products (value: a·b; tangent:
    /// a·ḃ + ȧ·b) so that nalgebra's optimized f64 kernel does the work instead of the generic
    /// triple loop.
    fn gemm_acc(c: &mut DMatrix<Self>, a: &DMatrix<Self>, b: &DMatrix<Self>);
}

impl Scalar for f64 {
    #[inline]
    fn lift(value: f64, _slope: f64) -> Self {
        value
    }
    #[inline]
    fn slope(&self) -> f64 {
        0.0
    }
    fn gemm_acc(c: &mut DMatrix<Self>, a: &DMatrix<Self>, b: &DMatrix<Self>) {
        c.gemm(1.0, a, b, 1.0);
    }
}

impl Scalar for Dual64 {
    #[inline]
    fn lift(value: f64, slope: f64) -> Self {
        Dual64::new(value, slope)
    }
    #[inline]
    fn slope(&self) -> f64 {
        self.eps
    }
    /// The three f64 products run on the dual matrices' own storage: a column-major matrix of
    /// [`Dual64`] is, as f64s, its value parts at even and its tangent parts at odd offsets, so
    /// the value (tangent) matrix is the f64 matrix with row stride 2 and column stride 2·nrows
    /// starting at offset 0 (1), which matrixmultiply's strided kernel takes directly: no copies
    /// of the parts, no allocations.
    fn gemm_acc(c: &mut DMatrix<Self>, a: &DMatrix<Self>, b: &DMatrix<Self>) {
        // The layout the strides rely on, checked at compile time.
        const _: () = assert!(
            std::mem::size_of::<Dual64>() == 16
                && std::mem::offset_of!(Dual64, re) == 0
                && std::mem::offset_of!(Dual64, eps) == 8
        );
        let (m, k) = a.shape();
        let n = b.ncols();
        assert!(
            b.nrows() == k && c.shape() == (m, n),
            "gemm_acc: dimension mismatch"
        );
        if m == 0 || n == 0 || k == 0 {
            return;
        }
        let (ap, bp) = (a.as_ptr() as *const f64, b.as_ptr() as *const f64);
        let cp = c.as_mut_ptr() as *mut f64;
        let stride = |rows: usize| (2isize, 2 * rows as isize);
        let ((rsa, csa), (rsb, csb), (rsc, csc)) = (stride(m), stride(k), stride(m));
        // SAFETY: the pointers cover the matrices' m·k, k·n and m·n Dual64 entries (2 f64 each,
        // layout asserted above); every strided index stays inside them; c is borrowed mutably,
        // so it aliases neither a nor b, and its strides address distinct f64s.
        unsafe {
            // value: C.re += A.re B.re
            matrixmultiply::dgemm(m, k, n, 1.0, ap, rsa, csa, bp, rsb, csb, 1.0, cp, rsc, csc);
            // tangent: C.eps += A.re B.eps + A.eps B.re
            let (ape, bpe, cpe) = (ap.add(1), bp.add(1), cp.add(1));
            matrixmultiply::dgemm(
                m, k, n, 1.0, ap, rsa, csa, bpe, rsb, csb, 1.0, cpe, rsc, csc,
            );
            matrixmultiply::dgemm(
                m, k, n, 1.0, ape, rsa, csa, bp, rsb, csb, 1.0, cpe, rsc, csc,
            );
        }
    }
}

/// N directional derivatives at once: the value is computed once, the N tangents beside it;
/// a quantity that depends on none of the directions carries no tangent at all (`None` in
/// num-dual's [`Derivative`]), so its arithmetic costs what f64's does. The sensitivities use it
/// for the six trim unknowns, whose directions leave the modal model unchanged
/// ([`crate::sensitivity::response`]). As a [`Scalar`], `lift` puts the slope on the first
/// direction and `slope` reads that one.
impl<const N: usize> Scalar for DualSVec64<N> {
    #[inline]
    fn lift(value: f64, slope: f64) -> Self {
        if slope == 0.0 {
            DualSVec64::from_re(value)
        } else {
            let mut eps = SVector::<f64, N>::zeros();
            eps[0] = slope;
            DualSVec64::new(value, Derivative::some(eps))
        }
    }
    #[inline]
    fn slope(&self) -> f64 {
        self.eps.0.as_ref().map_or(0.0, |e| e[0])
    }
    fn gemm_acc(c: &mut DMatrix<Self>, a: &DMatrix<Self>, b: &DMatrix<Self>) {
        c.gemm(Self::from_re(1.0), a, b, Self::from_re(1.0));
    }
}

/// The N tangents of a [`DualSVec64`] (zeros when it has none).
pub fn tangents_of<const N: usize>(v: &DualSVec64<N>) -> [f64; N] {
    match &v.eps.0 {
        Some(e) => std::array::from_fn(|i| e[i]),
        None => [0.0; N],
    }
}

/// `value + Σ_i ε_i slopes[i]` (the value with one tangent per direction).
pub fn with_tangents<const N: usize>(value: f64, slopes: [f64; N]) -> DualSVec64<N> {
    DualSVec64::new(value, Derivative::some(SVector::from(slopes)))
}

/// `value + ε·slope` entry by entry (the slope may be absent: zero tangent).
pub fn lift_matrix<T: Scalar>(value: &DMatrix<f64>, slope: Option<&DMatrix<f64>>) -> DMatrix<T> {
    match slope {
        Some(s) => value.zip_map(s, T::lift),
        None => value.map(|v| T::lift(v, 0.0)),
    }
}

/// `value + ε·slope` for a vector.
pub fn lift_vector<T: Scalar>(value: &DVector<f64>, slope: Option<&DVector<f64>>) -> DVector<T> {
    match slope {
        Some(s) => value.zip_map(s, T::lift),
        None => value.map(|v| T::lift(v, 0.0)),
    }
}

/// The value and tangent parts of a matrix.
pub fn split_matrix<T: Scalar>(m: &DMatrix<T>) -> (DMatrix<f64>, DMatrix<f64>) {
    (m.map(|v| v.value()), m.map(|v| v.slope()))
}

/// Solve A x = b for symmetric positive definite A by an unpivoted Cholesky factorization in
/// the generic scalar (small modal mass matrices). `None` if A is not positive definite.
pub fn cholesky_solve<T: Scalar>(a: &DMatrix<T>, b: &DMatrix<T>) -> Option<DMatrix<T>> {
    let n = a.nrows();
    let mut l = DMatrix::<T>::zeros(n, n);
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        // Not `d <= 0`: a NaN pivot must fail too.
        if d.value().is_nan() || d.value() <= 0.0 {
            return None;
        }
        let djj = d.sqrt();
        l[(j, j)] = djj;
        for i in (j + 1)..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = s / djj;
        }
    }
    let mut x = b.clone();
    for c in 0..x.ncols() {
        for i in 0..n {
            let mut s = x[(i, c)];
            for k in 0..i {
                s -= l[(i, k)] * x[(k, c)];
            }
            x[(i, c)] = s / l[(i, i)];
        }
        for i in (0..n).rev() {
            let mut s = x[(i, c)];
            for k in (i + 1)..n {
                s -= l[(k, i)] * x[(k, c)];
            }
            x[(i, c)] = s / l[(i, i)];
        }
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The split dual matrix product (three strided f64 products on the dual storage) equals
    /// nalgebra's generic one (the same sums of products, reordered; tolerance 1e-13 relative to
    /// the entry scale) in value and tangent parts, for a small product, the stage-matrix shape
    /// of the Floquet sensitivities (n × 4P · 4P × 2n = 8 × 80 · 80 × 16) and a 1 × 1 one.
    #[test]
    fn split_dual_gemm_matches_generic_product() {
        for (m, k, n) in [(5, 3, 4), (8, 80, 16), (1, 1, 1)] {
            let a = DMatrix::from_fn(m, k, |i, j| {
                Dual64::new(
                    (i as f64 + 1.3 * j as f64).sin(),
                    (0.7 * i as f64 - j as f64).cos(),
                )
            });
            let b = DMatrix::from_fn(k, n, |i, j| {
                Dual64::new((i as f64 * 0.4 + j as f64).cos(), 0.1 * (i + j) as f64)
            });
            let mut c = DMatrix::from_element(m, n, Dual64::new(0.25, -0.5));
            let c_ref = &c + &a * &b;
            Dual64::gemm_acc(&mut c, &a, &b);
            let scale = k as f64 * 10.0;
            for (u, v) in c.iter().zip(c_ref.iter()) {
                assert!(
                    (u.re - v.re).abs() < 1e-13 * scale && (u.eps - v.eps).abs() < 1e-13 * scale,
                    "{m}×{k}·{k}×{n}: {u:?} vs {v:?}"
                );
            }
        }
    }

    /// Cholesky solve against nalgebra's (f64) and the closed-form derivative of A⁻¹b along
    /// dA: d(A⁻¹b) = −A⁻¹ dA A⁻¹ b (tolerance 1e-12).
    #[test]
    fn cholesky_solve_value_and_tangent() {
        let a = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
        let da = DMatrix::from_row_slice(3, 3, &[1.0, 0.3, 0.0, 0.3, 0.0, 0.1, 0.0, 0.1, 0.5]);
        let b = DMatrix::from_column_slice(3, 1, &[1.0, -2.0, 0.5]);
        let ad: DMatrix<Dual64> = lift_matrix(&a, Some(&da));
        let bd: DMatrix<Dual64> = lift_matrix(&b, None);
        let x = cholesky_solve(&ad, &bd).unwrap();
        let (xv, xd) = split_matrix(&x);
        let inv = a.clone().try_inverse().unwrap();
        let x_ref = &inv * &b;
        let dx_ref = -(&inv * &da * &x_ref);
        assert!((xv - x_ref).amax() < 1e-12);
        assert!((xd - dx_ref).amax() < 1e-12);
        let not_pd = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(cholesky_solve::<f64>(&not_pd, &DMatrix::identity(2, 2)).is_none());
    }

    /// Several directions at once give what one Dual64 evaluation per direction gives: for
    /// f(x, y) = x² sin y at (1.3, 0.4) along (1, 0), (0, 1) and (0.5, −2) the tangents are the
    /// closed-form directional derivatives (2x sin y, x² cos y, and their combination), to
    /// 1e-15; a quantity without tangents keeps none, and `lift`/`slope` act on direction 0.
    #[test]
    fn vector_duals_carry_one_tangent_per_direction() {
        let (x0, y0) = (1.3f64, 0.4f64);
        let x = with_tangents::<3>(x0, [1.0, 0.0, 0.5]);
        let y = with_tangents::<3>(y0, [0.0, 1.0, -2.0]);
        let c = DualSVec64::<3>::lift(2.0, 0.0);
        let f = x * x * y.sin() * c;
        let (fx, fy) = (2.0 * x0 * y0.sin() * 2.0, x0 * x0 * y0.cos() * 2.0);
        let t = tangents_of(&f);
        let expect = [fx, fy, 0.5 * fx - 2.0 * fy];
        for (a, b) in t.iter().zip(expect) {
            assert!((a - b).abs() < 1e-15, "{t:?} vs {expect:?}");
        }
        assert_eq!(f.re, x0 * x0 * y0.sin() * 2.0);
        assert!(c.eps.0.is_none());
        assert_eq!(tangents_of(&c), [0.0; 3]);
        assert_eq!(DualSVec64::<3>::lift(1.0, 0.25).slope(), 0.25);
        assert_eq!(
            tangents_of(&DualSVec64::<3>::lift(1.0, 0.25)),
            [0.25, 0.0, 0.0]
        );
    }
}
