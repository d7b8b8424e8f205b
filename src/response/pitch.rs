//! Modal stiffness as a smooth function of the control pitch (PHYSICS.md §5.1).
//!
//! The modal basis is computed once per design at the pitch of §3.6 (θ = θ_tw·x, no collective).
//! In forward flight the blade's structural stiffness depends on the control pitch
//! θ_c(ψ) = θ₀ + θ_1c cosψ + θ_1s sinψ through the rotation of the bending axes (the
//! (EI_lag − EI_flap) sinθ cosθ flap–lag coupling), the propeller term and the root condition of
//! §3.5; projecting K(θ_c) on the fixed basis restores these pitch effects:
//! K̄(θ_c) = Φᵀ K(θ_c) Φ.
//!
//! K(θ) is an analytic function of θ (trigonometric, with the static condensation of the shear
//! strains), so a Chebyshev interpolant on a fixed pitch range converges geometrically. It is
//! built once per design from a few assemblies, and then K̄ and dK̄/dθ cost a handful of matrix
//! additions at every time point of the finite element in time. The interpolation error is a
//! tested quantity (see the tests: below 1e-10 relative to direct projection).

use crate::scalar::{lift_matrix, Scalar};
use nalgebra::DMatrix;

/// Chebyshev (second kind, Lobatto) interpolant of a matrix-valued function on [lo, hi].
/// Generic over the entries' scalar (`f64`, or a dual number carrying d/dD of every nodal value).
#[derive(Debug, Clone)]
pub struct PitchInterpolant<T: Scalar = f64> {
    lo: f64,
    hi: f64,
    nodes: Vec<f64>,
    weights: Vec<f64>,
    values: Vec<DMatrix<T>>,
    /// The nodal values stacked column by column: node j's matrix (column-major) occupies
    /// `stacked[j·len..(j+1)·len]`, `len` = rows × columns, so that Σ_j c_j f_j is one
    /// contiguous matrix–vector product.
    stacked: Vec<T>,
}

/// The nodal matrices flattened (column-major) one after another.
fn stack<T: Scalar>(values: &[DMatrix<T>]) -> Vec<T> {
    values
        .iter()
        .flat_map(|v| v.as_slice().iter().copied())
        .collect()
}

/// Default pitch range of the interpolant, radians: wide enough for any trimmed control pitch
/// of a conventional rotor (collective plus cyclic within −30°…+45°).
pub const DEFAULT_PITCH_RANGE: (f64, f64) = (
    -30.0 * std::f64::consts::PI / 180.0,
    45.0 * std::f64::consts::PI / 180.0,
);

/// Default number of Chebyshev nodes.
pub const DEFAULT_NODES: usize = 17;

impl PitchInterpolant {
    /// Sample `f` at `n` Chebyshev–Lobatto nodes on [lo, hi].
    pub fn build<E>(
        lo: f64,
        hi: f64,
        n: usize,
        mut f: impl FnMut(f64) -> Result<DMatrix<f64>, E>,
    ) -> Result<Self, E> {
        let n = n.max(2);
        let mut nodes = Vec::with_capacity(n);
        let mut weights = Vec::with_capacity(n);
        let mut values = Vec::with_capacity(n);
        for j in 0..n {
            let t = (std::f64::consts::PI * j as f64 / (n - 1) as f64).cos();
            let theta = 0.5 * (lo + hi) + 0.5 * (hi - lo) * t;
            let mut w = if j % 2 == 0 { 1.0 } else { -1.0 };
            if j == 0 || j == n - 1 {
                w *= 0.5;
            }
            nodes.push(theta);
            weights.push(w);
            values.push(f(theta)?);
        }
        Ok(Self {
            lo,
            hi,
            nodes,
            weights,
            stacked: stack(&values),
            values,
        })
    }

    /// The Chebyshev nodes (rad), in the order of [`Self::node_values`].
    pub fn nodes(&self) -> &[f64] {
        &self.nodes
    }

    /// The sampled matrices at the nodes.
    pub fn node_values(&self) -> &[DMatrix<f64>] {
        &self.values
    }

    /// The same interpolant with nodal values `value + ε·slope` (`slopes` one per node, or
    /// `None` for a zero tangent).
    pub fn lift<T: Scalar>(&self, slopes: Option<&[DMatrix<f64>]>) -> PitchInterpolant<T> {
        let values: Vec<DMatrix<T>> = self
            .values
            .iter()
            .enumerate()
            .map(|(j, v)| lift_matrix(v, slopes.map(|s| &s[j])))
            .collect();
        PitchInterpolant {
            lo: self.lo,
            hi: self.hi,
            nodes: self.nodes.clone(),
            weights: self.weights.clone(),
            stacked: stack(&values),
            values,
        }
    }

    /// The pitch range the interpolant covers.
    pub fn range(&self) -> (f64, f64) {
        (self.lo, self.hi)
    }

    /// True when θ lies inside the interpolation range.
    pub fn covers(&self, theta: f64) -> bool {
        theta >= self.lo && theta <= self.hi
    }

    /// K̄(θ) and dK̄/dθ by the barycentric formula and its derivative.
    pub fn eval(&self, theta: f64) -> (DMatrix<f64>, DMatrix<f64>) {
        let (r, c) = self.values[0].shape();
        // Exactly on a node: value there; derivative from the differentiation-matrix row.
        // (Within 1e-9 of the range width counts as on the node: the barycentric derivative formula
        // loses all accuracy as θ − θ_j → 0.)
        let snap = 1e-9 * (self.hi - self.lo);
        if let Some(k) = self.nodes.iter().position(|&t| (t - theta).abs() <= snap) {
            let mut d = DMatrix::zeros(r, c);
            let mut diag = 0.0;
            for j in 0..self.nodes.len() {
                if j != k {
                    let dkj = (self.weights[j] / self.weights[k]) / (self.nodes[k] - self.nodes[j]);
                    d += &self.values[j] * dkj;
                    diag -= dkj;
                }
            }
            d += &self.values[k] * diag;
            return (self.values[k].clone(), d);
        }
        // p(θ) = Σ a_j f_j / Σ a_j with a_j = w_j/(θ − θ_j);
        // p′(θ) = [Σ b_j f_j · Σ a_j − Σ a_j f_j · Σ b_j] / (Σ a_j)², b_j = −w_j/(θ − θ_j)².
        let mut num = DMatrix::zeros(r, c);
        let mut dnum = DMatrix::zeros(r, c);
        let mut den = 0.0;
        let mut dden = 0.0;
        for j in 0..self.nodes.len() {
            let d = theta - self.nodes[j];
            let a = self.weights[j] / d;
            let b = -a / d;
            num += &self.values[j] * a;
            dnum += &self.values[j] * b;
            den += a;
            dden += b;
        }
        let value = &num / den;
        let deriv = (dnum * den - num * dden) / (den * den);
        (value, deriv)
    }
}

impl<T: Scalar> PitchInterpolant<T> {
    /// K̄(θ) alone, in the generic scalar (θ may carry a tangent too): the barycentric formula
    /// p(θ) = Σ a_j f_j / Σ a_j, a_j = w_j/(θ − θ_j); on a node (within 1e-9 of the range) the
    /// first-order expansion f_k + (θ − θ_k)·(D f)_k with the differentiation-matrix row.
    ///
    /// The nodal coefficients are formed once, then Σ_j c_j f_j is accumulated over the stacked
    /// nodal values (one pass per node over a contiguous slice, into the output's own storage),
    /// in the same order and with the same operations as the term-by-term sum, so the result
    /// agrees with it to the last bit up to the compiler's vectorization (tested against
    /// `value_reference` to 1e-14).
    pub fn value(&self, theta: T) -> DMatrix<T> {
        let (r, c) = self.values[0].shape();
        let mut out = DMatrix::zeros(r, c);
        self.value_into(theta, &mut out);
        out
    }

    /// [`Self::value`] written into `out` (resized to the interpolant's shape if needed), with
    /// the same operations in the same order, so the result is bitwise the same. The Floquet
    /// transition evaluates K̄(θ_c) at every RK4 stage point; a caller that keeps `out` between
    /// calls allocates nothing.
    pub fn value_into(&self, theta: T, out: &mut DMatrix<T>) {
        let (r, c) = self.values[0].shape();
        if out.shape() != (r, c) {
            *out = DMatrix::zeros(r, c);
        }
        let len = r * c;
        if len == 0 {
            return;
        }
        let dst = out.as_mut_slice();
        dst.iter_mut().for_each(|v| *v = T::zero());
        let snap = 1e-9 * (self.hi - self.lo);
        let t = theta.value();
        if let Some(k) = self.nodes.iter().position(|&n| (n - t).abs() <= snap) {
            // (D f)_k = Σ_{j≠k} d_kj f_j + d_kk f_k, d_kk = −Σ_{j≠k} d_kj.
            let mut diag = 0.0;
            let wk = self.weights[k];
            let tk = self.nodes[k];
            for (j, col) in self.stacked.chunks_exact(len).enumerate() {
                if j != k {
                    let dkj = (self.weights[j] / wk) / (tk - self.nodes[j]);
                    for (d, &v) in dst.iter_mut().zip(col) {
                        *d += v * dkj;
                    }
                    diag -= dkj;
                }
            }
            let offset = theta - tk;
            let fk = &self.stacked[k * len..(k + 1) * len];
            for (d, &v) in dst.iter_mut().zip(fk) {
                *d = v + (*d + v * diag) * offset;
            }
            return;
        }
        let mut den = T::zero();
        for (j, col) in self.stacked.chunks_exact(len).enumerate() {
            let a = (theta - self.nodes[j]).recip() * self.weights[j];
            for (d, &v) in dst.iter_mut().zip(col) {
                *d += v * a;
            }
            den += a;
        }
        let inv = den.recip();
        dst.iter_mut().for_each(|v| *v *= inv);
    }

    /// The term-by-term implementation [`Self::value`] replaced (kept as its test reference).
    #[cfg(test)]
    fn value_reference(&self, theta: T) -> DMatrix<T> {
        let (r, c) = self.values[0].shape();
        let snap = 1e-9 * (self.hi - self.lo);
        let t = theta.value();
        if let Some(k) = self.nodes.iter().position(|&n| (n - t).abs() <= snap) {
            let mut d = DMatrix::<T>::zeros(r, c);
            let mut diag = 0.0;
            for j in 0..self.nodes.len() {
                if j != k {
                    let dkj = (self.weights[j] / self.weights[k]) / (self.nodes[k] - self.nodes[j]);
                    d += self.values[j].map(|v| v * dkj);
                    diag -= dkj;
                }
            }
            d += self.values[k].map(|v| v * diag);
            let offset = theta - self.nodes[k];
            return &self.values[k] + d.map(|v| v * offset);
        }
        let mut num = DMatrix::<T>::zeros(r, c);
        let mut den = T::zero();
        for j in 0..self.nodes.len() {
            let a = (theta - self.nodes[j]).recip() * self.weights[j];
            for (dst, v) in num.iter_mut().zip(self.values[j].iter()) {
                *dst += *v * a;
            }
            den += a;
        }
        let inv = den.recip();
        num.iter_mut().for_each(|v| *v *= inv);
        num
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scalar::split_matrix;
    use num_dual::Dual64;

    /// A matrix with the trigonometric pitch dependence of a rotated bending pair plus a
    /// rational (condensation-like) term: the interpolant reproduces it and its derivative
    /// (exact closed form) to 1e-10 with the default 17 nodes over −30°…45°.
    #[test]
    fn interpolates_smooth_pitch_dependence() {
        let f = |t: f64| -> DMatrix<f64> {
            let (s, c) = t.sin_cos();
            DMatrix::from_row_slice(
                2,
                2,
                &[
                    c * c + 3.0 * s * s,
                    2.0 * s * c,
                    2.0 * s * c,
                    1.0 / (2.0 + c),
                ],
            )
        };
        let df = |t: f64| -> DMatrix<f64> {
            let (s, c) = t.sin_cos();
            let c2 = (2.0 * t).cos();
            DMatrix::from_row_slice(
                2,
                2,
                &[4.0 * s * c, 2.0 * c2, 2.0 * c2, s / (2.0 + c).powi(2)],
            )
        };
        let (lo, hi) = DEFAULT_PITCH_RANGE;
        let p = PitchInterpolant::build(lo, hi, DEFAULT_NODES, |t| Ok::<_, ()>(f(t))).unwrap();
        for k in 0..=40 {
            let t = lo + (hi - lo) * k as f64 / 40.0;
            let (v, d) = p.eval(t);
            assert!((v - f(t)).abs().max() < 1e-10, "value at {t}");
            assert!((d - df(t)).abs().max() < 1e-8, "derivative at {t}");
        }
        assert!(p.covers(0.1) && !p.covers(1.0));
    }

    /// An 8 × 8 nodal function with entries of mixed size and sign (trigonometric plus
    /// rational pitch dependence, as for K̄), its slope for the Dual64 lift, and the θ values
    /// of the comparison: a uniform sweep, every node, points inside the snapping band (±0.5
    /// of the 1e-9·range width) and just outside it (±2, ±10 widths, where the barycentric
    /// weights are largest), ±1e-6 off each node and slightly outside the range.
    fn comparison_case() -> (PitchInterpolant, Vec<DMatrix<f64>>, Vec<f64>) {
        let f = |t: f64, scale: f64| -> DMatrix<f64> {
            DMatrix::from_fn(8, 8, |i, j| {
                let (a, b) = ((i + 1) as f64, (j + 1) as f64);
                let sym = (a * b).sqrt();
                scale
                    * (10f64.powi(i.min(j) as i32 - 3) * (sym * t + 0.3 * a).cos()
                        + 1.0 / (2.0 + (b * t).sin()) * if (i + j) % 2 == 0 { 1.0 } else { -1.0 })
            })
        };
        let (lo, hi) = DEFAULT_PITCH_RANGE;
        let p = PitchInterpolant::build(lo, hi, DEFAULT_NODES, |t| Ok::<_, ()>(f(t, 1.0))).unwrap();
        let slopes: Vec<_> = p.nodes().iter().map(|&t| f(t + 0.7, -0.4)).collect();
        let snap = 1e-9 * (hi - lo);
        let mut thetas: Vec<f64> = (0..=400)
            .map(|k| lo + (hi - lo) * k as f64 / 400.0)
            .collect();
        for &t in p.nodes() {
            for d in [0.0, 0.5, -0.5, 1.0, 2.0, -2.0, 10.0, -10.0] {
                thetas.push(t + d * snap);
            }
            thetas.push(t + 1e-6);
            thetas.push(t - 1e-6);
        }
        thetas.extend([lo - 0.01, hi + 0.01, 0.0, 0.1234567]);
        (p, slopes, thetas)
    }

    /// `value` (stacked accumulation) against `value_reference` (the former term-by-term
    /// implementation, kept under `#[cfg(test)]`) at every θ of [`comparison_case`]: the
    /// largest entry difference must be ≤ 1e-14 relative to the largest entry of the reference
    /// matrix, in f64 and in Dual64 (value part and ε part separately, with tangents on the
    /// nodal values and on θ), on and off the snapping branch.
    #[test]
    fn value_matches_reference() {
        let (p, slopes, thetas) = comparison_case();
        let pd = p.lift::<Dual64>(Some(&slopes));
        let tol = 1e-14;
        let rel = |new: &DMatrix<f64>, old: &DMatrix<f64>| (new - old).amax() / old.amax();
        let (mut worst_f64, mut worst_re, mut worst_eps) = (0.0f64, 0.0f64, 0.0f64);
        for &t in &thetas {
            let e = rel(&p.value(t), &p.value_reference(t));
            assert!(e <= tol, "f64 at θ = {t}: {e:e}");
            worst_f64 = worst_f64.max(e);
            for slope in [0.0, 0.3] {
                let td = Dual64::new(t, slope);
                let (nv, ne) = split_matrix(&pd.value(td));
                let (ov, oe) = split_matrix(&pd.value_reference(td));
                let (er, ee) = (rel(&nv, &ov), rel(&ne, &oe));
                assert!(er <= tol && ee <= tol, "Dual64 at θ = {t}: {er:e}, {ee:e}");
                worst_re = worst_re.max(er);
                worst_eps = worst_eps.max(ee);
            }
        }
        println!(
            "{} θ values; max relative difference f64 {worst_f64:e}, Dual64 value {worst_re:e}, \
             Dual64 ε {worst_eps:e}",
            thetas.len()
        );
    }

    /// `value_into` on a reused buffer with stale contents is bitwise `value`, on and off the
    /// snapping branch, in f64 and Dual64.
    #[test]
    fn value_into_is_bitwise_value() {
        let (p, slopes, thetas) = comparison_case();
        let pd = p.lift::<Dual64>(Some(&slopes));
        let mut out = DMatrix::from_element(1, 1, 7.0);
        let mut out_d = DMatrix::from_element(3, 2, Dual64::new(1.0, 2.0));
        for &t in &thetas {
            p.value_into(t, &mut out);
            assert_eq!(out, p.value(t), "f64 at θ = {t}");
            let td = Dual64::new(t, 0.3);
            pd.value_into(td, &mut out_d);
            let (a, b) = (pd.value(td), &out_d);
            assert!(a.iter().zip(b.iter()).all(
                |(x, y)| x.re.to_bits() == y.re.to_bits() && x.eps.to_bits() == y.eps.to_bits()
            ));
        }
    }
}
