//! Rotating natural modes (PHYSICS.md §3.6): the symmetric-definite generalized eigenproblem
//! `K φ = ω² M φ` in the reduced DOF set (Coriolis omitted), solved with faer after a Cholesky
//! reduction to standard form. K is factored when it is positive definite (every stable blade):
//! `K = L Lᵀ`, `(L⁻¹ M L⁻ᵀ) y = μ y` with μ = 1/ω², `φ = L⁻ᵀ y / √μ`, so `ΦᵀMΦ = I`. The lowest
//! modes are then the largest μ, computed to a relative accuracy of about ε ω_i²/ω_1² rather
//! than ε ω_max²/ω_i² (the stiff axial and shear modes set ω_max). For an indefinite K the mass
//! is factored instead: `M = L Lᵀ`, `(L⁻¹ K L⁻ᵀ) y = ω² y`, `φ = L⁻ᵀ y`.
//!
//! Only the wanted eigenpairs are computed, as LAPACK's `dsyevx` does for a subset: Householder
//! tridiagonalization `L⁻¹ B L⁻ᵀ = Q T Qᵀ` (faer), the wanted eigenvalues of T by bisection on
//! Sturm counts (`dstebz`), their eigenvectors by inverse iteration on T (`dstein`: pivoted
//! tridiagonal LU, re-orthogonalization within clusters), then `y = Q z`.
//!
//! Frequencies are ω/Ω_ref (per rev at the reference speed). Modes are identified by the dominant
//! kinetic-energy fraction of (u, v, w, φ): `E_f = q_fᵀ M q_f` with `q = R φ` the full shape
//! restricted to field f (the field blocks of M carry no e_g cross terms, so the fractions are the
//! exact kinetic energies of each field), summed element by element over the element mass
//! matrices; numbered within each type by ascending frequency.

use super::assembly::Assembled;
use super::element::{EMat, PHI, U, V, W};
use super::error::BladeError;
use super::model::BladeModel;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::{evd, householder, triangular_solve};
use faer::{Mat, MatRef, Par};
use nalgebra::{DMatrix, DVectorView};

/// What to compute.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeSettings {
    /// Number of modes returned (lowest first).
    pub n_modes: usize,
    /// Collective pitch (rad) added to the built-in twist. The frequency constraints use 0
    /// (θ = θ_tw·x, §3.6 [PROJECT CHOICE]).
    pub pitch: f64,
    /// Ω/Ω_ref; 1 for the rotor at its reference speed.
    pub omega_ratio: f64,
}

impl Default for ModeSettings {
    fn default() -> Self {
        Self {
            n_modes: 8,
            pitch: 0.0,
            omega_ratio: 1.0,
        }
    }
}

/// Natural modes of the blade.
#[derive(Debug, Clone)]
pub struct Modes {
    /// ω/Ω_ref (/rev at the reference speed), ascending.
    pub frequencies: Vec<f64>,
    /// Reduced-DOF shapes, one column per mode, ΦᵀMΦ = I.
    pub shapes: DMatrix<f64>,
    /// "1L", "1F", "1T", "1A", … in frequency order.
    pub labels: Vec<String>,
    /// Kinetic-energy fractions (u, v, w, φ) per mode, summing to 1.
    pub energy: Vec<[f64; 4]>,
}

impl Modes {
    /// Frequencies in Hz for a reference rotor speed Ω_ref (rad/s).
    pub fn hz(&self, omega_ref: f64) -> Vec<f64> {
        self.frequencies
            .iter()
            .map(|w| w * omega_ref / (2.0 * std::f64::consts::PI))
            .collect()
    }
}

/// Kinetic-energy fractions (u, v, w, φ) of the full shape q, from the element mass matrices
/// (root to tip): `E_f = Σ_e q_e,fᵀ M_e,ff q_e,f` over each field's local DOFs.
pub(crate) fn energy_fractions(element_mass: &[EMat], q: DVectorView<'_, f64>) -> [f64; 4] {
    let fields: [&[usize]; 4] = [&U, &V, &W, &PHI];
    let mut e = [0.0; 4];
    for (k, f) in fields.iter().enumerate() {
        let mut s = 0.0;
        for (el, me) in element_mass.iter().enumerate() {
            for &a in f.iter() {
                let qa = q[BladeModel::global_dof(el, a)];
                for &b in f.iter() {
                    s += qa * me[(a, b)] * q[BladeModel::global_dof(el, b)];
                }
            }
        }
        e[k] = s.max(0.0);
    }
    let tot: f64 = e.iter().sum();
    if tot > 0.0 {
        for v in &mut e {
            *v /= tot;
        }
    }
    e
}

/// Labels from energy fractions: dominant field → A/L/F/T, numbered by ascending frequency.
pub(crate) fn label_modes(energy: &[[f64; 4]]) -> Vec<String> {
    let letters = ['A', 'L', 'F', 'T'];
    let mut count = [0usize; 4];
    energy
        .iter()
        .map(|e| {
            let k = (0..4).max_by(|&a, &b| e[a].total_cmp(&e[b])).unwrap_or(0);
            count[k] += 1;
            format!("{}{}", count[k], letters[k])
        })
        .collect()
}

/// The lowest `n_wanted` eigenpairs (ω², shapes with ΦᵀMΦ = I) of K φ = ω² M φ, ascending
/// (see the module docs for the method).
pub(crate) fn generalized_eigen(
    k: &DMatrix<f64>,
    m: &DMatrix<f64>,
    n_wanted: usize,
) -> Result<(Vec<f64>, DMatrix<f64>), BladeError> {
    crate::linalg::sequential();
    let n = k.nrows();
    let nw = n_wanted.min(n);
    let kr = MatRef::from_column_major_slice(k.as_slice(), n, n);
    let mr = MatRef::from_column_major_slice(m.as_slice(), n, n);
    if let Ok(llt) = kr.llt(faer::Side::Lower) {
        // K = L Lᵀ: μ = 1/ω² of L⁻¹ M L⁻ᵀ, the largest first; φ = L⁻ᵀ y / √μ.
        let l = llt.L();
        let (mu, mut z) = standard_eigen(l, mr, nw, true)?;
        if let Some(j) = mu.iter().position(|&v| v <= 0.0) {
            return Err(BladeError::NotPositiveDefinite {
                what: format!("reduced mass matrix (mode {j})"),
            });
        }
        triangular_solve::solve_upper_triangular_in_place(l.transpose(), z.as_mut(), Par::Seq);
        let lam = mu.iter().map(|v| 1.0 / v).collect();
        let scale: Vec<f64> = mu.iter().map(|v| 1.0 / v.sqrt()).collect();
        Ok((lam, DMatrix::from_fn(n, nw, |i, j| z[(i, j)] * scale[j])))
    } else {
        // K indefinite (an unstable blade): M = L Lᵀ, ω² of L⁻¹ K L⁻ᵀ, φ = L⁻ᵀ y.
        let llt = mr
            .llt(faer::Side::Lower)
            .map_err(|_| BladeError::NotPositiveDefinite {
                what: "reduced mass matrix".into(),
            })?;
        let l = llt.L();
        let (lam, mut z) = standard_eigen(l, kr, nw, false)?;
        triangular_solve::solve_upper_triangular_in_place(l.transpose(), z.as_mut(), Par::Seq);
        Ok((lam, DMatrix::from_fn(n, nw, |i, j| z[(i, j)])))
    }
}

/// `nw` extreme eigenpairs of `A = L⁻¹ B L⁻ᵀ` (B symmetric, L lower triangular): the smallest in
/// ascending order, or with `largest` the largest in descending order; orthonormal vectors.
fn standard_eigen(
    l: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    nw: usize,
    largest: bool,
) -> Result<(Vec<f64>, Mat<f64>), BladeError> {
    let n = b.nrows();
    // A = L⁻¹ B L⁻ᵀ: Y = L⁻¹ B, then A = L⁻¹ Yᵀ (Yᵀ = B L⁻ᵀ); its lower triangle symmetrized.
    let mut y = b.to_owned();
    triangular_solve::solve_lower_triangular_in_place(l, y.as_mut(), Par::Seq);
    let mut a = y.transpose().to_owned();
    triangular_solve::solve_lower_triangular_in_place(l, a.as_mut(), Par::Seq);
    for j in 0..n {
        for i in j + 1..n {
            a[(i, j)] = 0.5 * (a[(i, j)] + a[(j, i)]);
        }
    }
    if (0..n).any(|j| (j..n).any(|i| !a[(i, j)].is_finite())) {
        return Err(BladeError::Eigen("non-finite reduced matrix".into()));
    }

    // A = Q T Qᵀ (Householder vectors below the sub-diagonal of `a`, factors in `hh`).
    let bs = faer::linalg::qr::no_pivoting::factor::recommended_block_size::<f64>(n, n);
    let mut hh = Mat::<f64>::zeros(bs, n.saturating_sub(1));
    let mut buf = MemBuffer::new(StackReq::any_of(&[
        evd::tridiag::tridiag_in_place_scratch::<f64>(n, Par::Seq, Default::default()),
        householder::apply_block_householder_sequence_on_the_left_in_place_scratch::<f64>(
            n.saturating_sub(1),
            bs,
            nw,
        ),
    ]));
    let stack = MemStack::new(&mut buf);
    evd::tridiag::tridiag_in_place(a.as_mut(), hh.as_mut(), Par::Seq, stack, Default::default());
    let diag: Vec<f64> = (0..n).map(|i| a[(i, i)]).collect();
    let sub: Vec<f64> = (0..n - 1).map(|i| a[(i + 1, i)]).collect();
    // The wanted eigenvalues of T, in ascending order (inverse iteration expects it).
    let first = if largest { n - nw } else { 0 };
    let ev = tridiagonal_eigenvalues(&diag, &sub, first, nw);
    if ev.iter().any(|v| !v.is_finite()) {
        return Err(BladeError::Eigen("non-finite eigenvalue".into()));
    }
    let mut z = tridiagonal_eigenvectors(&diag, &sub, &ev)?;
    if n > 1 {
        householder::apply_block_householder_sequence_on_the_left_in_place_with_conj(
            a.as_ref().submatrix(1, 0, n - 1, n - 1),
            hh.as_ref(),
            faer::Conj::No,
            z.as_mut().subrows_mut(1, n - 1),
            Par::Seq,
            stack,
        );
    }
    if largest {
        let z = Mat::from_fn(n, nw, |i, j| z[(i, nw - 1 - j)]);
        Ok((ev.into_iter().rev().collect(), z))
    } else {
        Ok((ev, z))
    }
}

/// Eigenvalues with ascending indices `first..first + count` of the symmetric tridiagonal T
/// (diagonal `d`, sub-diagonal `e`) by bisection on Sturm counts, as LAPACK's `dstebz` (default
/// tolerance: max(ε‖T‖, 2ε|λ|)), [`LANES`] eigenvalues at a time.
fn tridiagonal_eigenvalues(d: &[f64], e: &[f64], first: usize, count: usize) -> Vec<f64> {
    let n = d.len();
    let e2: Vec<f64> = e.iter().map(|v| v * v).collect();
    let pivmin = f64::MIN_POSITIVE * e2.iter().copied().fold(1.0, f64::max);
    // Gershgorin bounds, widened as in dstebz.
    let (mut gl, mut gu) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..n {
        let r = if i > 0 { e[i - 1].abs() } else { 0.0 } + e.get(i).map_or(0.0, |v| v.abs());
        gl = gl.min(d[i] - r);
        gu = gu.max(d[i] + r);
    }
    let tnorm = gl.abs().max(gu.abs());
    let fudge = 2.1 * (f64::EPSILON * tnorm * n as f64 + 2.0 * pivmin);
    gl -= fudge;
    gu += fudge;
    let atol = (f64::EPSILON * tnorm).max(pivmin);
    let mut out = Vec::with_capacity(count);
    let end = first + count;
    let mut start = first;
    while start < end {
        let m = LANES.min(end - start);
        // Lane l bisects for eigenvalue `start + l` (spare lanes repeat the last one).
        let idx: [usize; LANES] = std::array::from_fn(|l| start + l.min(m - 1));
        let mut lo = [gl; LANES];
        let mut hi = [gu; LANES];
        // The width halves each step: 2‖T‖ → ε‖T‖ takes about 54 steps.
        for _ in 0..128 {
            let x: [f64; LANES] = std::array::from_fn(|l| 0.5 * (lo[l] + hi[l]));
            let below = sturm_counts(d, &e2, pivmin, &x);
            for l in 0..LANES {
                if below[l] <= idx[l] as u64 {
                    lo[l] = x[l];
                } else {
                    hi[l] = x[l];
                }
            }
            let done = (0..LANES).all(|l| {
                hi[l] - lo[l] <= atol.max(2.0 * f64::EPSILON * lo[l].abs().max(hi[l].abs()))
            });
            if done {
                break;
            }
        }
        out.extend((0..m).map(|l| 0.5 * (lo[l] + hi[l])));
        start += m;
    }
    out
}

/// Eigenvalues bisected together by [`tridiagonal_eigenvalues`].
const LANES: usize = 8;

/// For each shift x: the number of eigenvalues of T below x, from the signs of the pivots of
/// the LDLᵀ factorization of T − xI (tiny pivots replaced by −pivmin, as in LAPACK's `dlaebz`).
fn sturm_counts(d: &[f64], e2: &[f64], pivmin: f64, x: &[f64; LANES]) -> [u64; LANES] {
    let guard = |q: f64| if q.abs() < pivmin { -pivmin } else { q };
    let mut q: [f64; LANES] = std::array::from_fn(|l| guard(d[0] - x[l]));
    let mut below: [u64; LANES] = std::array::from_fn(|l| u64::from(q[l] <= 0.0));
    for (&di, &e2i) in d[1..].iter().zip(e2) {
        for l in 0..LANES {
            q[l] = guard(di - e2i / q[l] - x[l]);
            below[l] += u64::from(q[l] <= 0.0);
        }
    }
    below
}

/// Eigenvectors (orthonormal columns) of the symmetric tridiagonal T with diagonal `d` and
/// sub-diagonal `e` for its eigenvalues `lam` (ascending, accurate to O(ε‖T‖)), by inverse
/// iteration after LAPACK's `dstein`: a random start, `(T − λI) x_new = x` by pivoted LU with
/// tiny pivots raised to ε‖T‖₁, Gram–Schmidt against the earlier vectors of the same cluster
/// (eigenvalues within 10⁻³‖T‖₁ of each other, with coincident ones separated by 10ε|λ|),
/// accepted two iterations after the growth test `‖x_new‖∞ ≥ √(0.1/n)` (for ‖x‖₁ scaled to
/// n‖T‖₁ max(ε, |u_nn|)) first passes.
fn tridiagonal_eigenvectors(d: &[f64], e: &[f64], lam: &[f64]) -> Result<Mat<f64>, BladeError> {
    const MAX_ITS: usize = 5;
    const EXTRA: usize = 2;
    let n = d.len();
    let k = lam.len();
    if n == 1 {
        return Ok(Mat::from_fn(1, k, |_, _| 1.0));
    }
    let eps = f64::EPSILON;
    let onenrm = (0..n)
        .map(|i| {
            d[i].abs()
                + if i > 0 { e[i - 1].abs() } else { 0.0 }
                + e.get(i).map_or(0.0, |v| v.abs())
        })
        .fold(0.0, f64::max);
    let ortol = 1e-3 * onenrm;
    let dtpcrt = (0.1 / n as f64).sqrt();
    let tol = eps * onenrm;
    // Deterministic pseudo-random start vectors in (−1, 1) (xorshift64).
    let mut seed: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut uniform = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    };
    // Pivoted LU of T − λI: `dd` the diagonal of U (then with tiny pivots raised), `du`/`du2`
    // its two super-diagonals, `dl` the multipliers, `swap[i]` whether rows i and i+1 were
    // interchanged.
    let (mut dd, mut du, mut du2, mut dl) = (
        vec![0.0; n],
        vec![0.0; n - 1],
        vec![0.0; n],
        vec![0.0; n - 1],
    );
    let mut swap = vec![false; n - 1];
    let mut zs = vec![0.0; n * k];
    let mut x = vec![0.0; n];
    let mut group_start = 0;
    let mut xj_prev = 0.0;
    for (j, &lj) in lam.iter().enumerate() {
        let mut xj = lj;
        if j > 0 {
            let pertol = 10.0 * (eps * xj).abs();
            if xj - xj_prev < pertol {
                xj = xj_prev + pertol;
            }
            if (xj - xj_prev).abs() > ortol {
                group_start = j;
            }
        }
        for i in 0..n {
            dd[i] = d[i] - xj;
        }
        du.copy_from_slice(e);
        dl.copy_from_slice(e);
        for i in 0..n - 1 {
            du2[i] = 0.0;
            if dd[i].abs() >= dl[i].abs() {
                swap[i] = false;
                let f = if dd[i] != 0.0 { dl[i] / dd[i] } else { 0.0 };
                dl[i] = f;
                dd[i + 1] -= f * du[i];
            } else {
                swap[i] = true;
                let f = dd[i] / dl[i];
                dd[i] = dl[i];
                dl[i] = f;
                let t = du[i];
                du[i] = dd[i + 1];
                dd[i + 1] = t - f * dd[i + 1];
                if i + 2 < n {
                    du2[i] = du[i + 1];
                    du[i + 1] *= -f;
                }
            }
        }
        let unn = dd[n - 1].abs();
        for p in dd.iter_mut() {
            if p.abs() < tol {
                *p = tol.copysign(*p);
            }
        }
        for v in x.iter_mut() {
            *v = uniform();
        }
        let (done, current) = zs.split_at_mut(j * n);
        let group = &done[group_start * n..];
        let mut checks = 0;
        let mut its = 0;
        loop {
            its += 1;
            if its > MAX_ITS {
                return Err(BladeError::Eigen(format!(
                    "inverse iteration for eigenvector {j} did not converge"
                )));
            }
            let asum: f64 = x.iter().map(|v| v.abs()).sum();
            let scale = n as f64 * onenrm * eps.max(unn) / asum;
            for v in x.iter_mut() {
                *v *= scale;
            }
            for i in 0..n - 1 {
                if swap[i] {
                    let t = x[i];
                    x[i] = x[i + 1];
                    x[i + 1] = t - dl[i] * x[i];
                } else {
                    x[i + 1] -= dl[i] * x[i];
                }
            }
            x[n - 1] /= dd[n - 1];
            x[n - 2] = (x[n - 2] - du[n - 2] * x[n - 1]) / dd[n - 2];
            for i in (0..n - 2).rev() {
                x[i] = (x[i] - du[i] * x[i + 1] - du2[i] * x[i + 2]) / dd[i];
            }
            for zc in group.chunks_exact(n) {
                let dot: f64 = zc.iter().zip(&x).map(|(a, b)| a * b).sum();
                for (v, zi) in x.iter_mut().zip(zc) {
                    *v -= dot * zi;
                }
            }
            let nrm = x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if !nrm.is_finite() {
                return Err(BladeError::Eigen(format!(
                    "inverse iteration for eigenvector {j} overflowed"
                )));
            }
            if nrm < dtpcrt {
                continue;
            }
            checks += 1;
            if checks > EXTRA {
                break;
            }
        }
        let norm2 = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        for (zi, v) in current[..n].iter_mut().zip(&x) {
            *zi = v / norm2;
        }
        xj_prev = xj;
    }
    Ok(Mat::from_fn(n, k, |i, j| zs[i + j * n]))
}

/// Lowest `n` modes of an assembled blade (frequencies, shapes, labels, energies).
pub fn modes_of(assembled: &Assembled, n_modes: usize) -> Result<Modes, BladeError> {
    let n = assembled.k.nrows();
    if n_modes < 1 || n_modes > n {
        return Err(BladeError::invalid(
            "n_modes",
            format!("must be between 1 and {n} (the reduced DOF count)"),
        ));
    }
    let (lam, mut shapes) = generalized_eigen(&assembled.k, &assembled.m, n_modes)?;
    if let Some(i) = lam.iter().position(|&l2| l2 <= 0.0) {
        return Err(BladeError::NonPositiveEigenvalue {
            index: i,
            omega_squared: lam[i],
        });
    }
    let freqs: Vec<f64> = lam.iter().map(|l2| l2.sqrt()).collect();
    let full = &assembled.recovery * &shapes;
    let mut energy = Vec::with_capacity(n_modes);
    for j in 0..n_modes {
        let q = full.column(j);
        energy.push(energy_fractions(&assembled.element_mass, q));
        // Sign convention: the largest full-shape component of each mode is positive.
        if q[q.iamax()] < 0.0 {
            shapes.column_mut(j).neg_mut();
        }
    }
    Ok(Modes {
        frequencies: freqs,
        shapes,
        labels: label_modes(&energy),
        energy,
    })
}

impl BladeModel {
    /// Natural modes at the settings' pitch and rotor speed.
    pub fn modes(&self, settings: &ModeSettings) -> Result<Modes, BladeError> {
        let a = self.assemble(settings.pitch, settings.omega_ratio)?;
        modes_of(&a, settings.n_modes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A symmetric positive definite n×n matrix with eigenvalues spread over `decades` decades
    /// (deterministic: Q diag Qᵀ with Q from a QR of a pseudo-random matrix).
    fn spd(n: usize, decades: f64, seed: u64) -> DMatrix<f64> {
        let mut s = seed;
        let a = DMatrix::from_fn(n, n, |_, _| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        });
        let q = a.qr().q();
        let d = DMatrix::from_diagonal(&nalgebra::DVector::from_fn(n, |i, _| {
            10f64.powf(decades * i as f64 / (n - 1) as f64)
        }));
        let k = &q * d * q.transpose();
        (&k + k.transpose()) * 0.5
    }

    /// Checks (λ, Φ) against K, M: ΦᵀMΦ = I (1e-12), residual ‖Kφ − λMφ‖ ≤ 1e-12 ‖K‖ ‖φ‖, and
    /// λ against the eigenvalues of the full dense decomposition (faer, all pairs) of
    /// L⁻¹ K L⁻ᵀ to 1e-12 of the largest.
    fn check(k: &DMatrix<f64>, m: &DMatrix<f64>, lam: &[f64], phi: &DMatrix<f64>) {
        let n = k.nrows();
        let orth = phi.transpose() * m * phi - DMatrix::identity(lam.len(), lam.len());
        assert!(orth.amax() < 1e-12, "ΦᵀMΦ − I = {:e}", orth.amax());
        for (j, &l) in lam.iter().enumerate() {
            let r = k * phi.column(j) - m * phi.column(j) * l;
            assert!(r.amax() <= 1e-12 * k.amax() * phi.column(j).amax() * n as f64);
        }
        let l = m.clone().cholesky().unwrap().l();
        let y = l.solve_lower_triangular(k).unwrap();
        let a = l.solve_lower_triangular(&y.transpose()).unwrap();
        let a = faer::Mat::<f64>::from_fn(n, n, |i, j| 0.5 * (a[(i, j)] + a[(j, i)]));
        let full = a.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
        let top = full.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        for (j, &l) in lam.iter().enumerate() {
            assert!(
                (l - full[j]).abs() <= 1e-12 * top,
                "λ_{j}: {l} vs {}",
                full[j]
            );
        }
    }

    /// The lowest eigenpairs of a pencil with a spectrum over eight decades (the blade's K is
    /// similarly stiff) through the K-Cholesky path.
    #[test]
    fn lowest_eigenpairs_of_a_stiff_pencil() {
        let (k, m) = (spd(40, 8.0, 1), spd(40, 1.0, 2));
        let (lam, phi) = generalized_eigen(&k, &m, 7).unwrap();
        assert!(lam.windows(2).all(|w| w[0] <= w[1]));
        check(&k, &m, &lam, &phi);
    }

    /// Exactly repeated eigenvalues, and a tridiagonal form that splits into blocks (K and M
    /// diagonal): the vectors still come out M-orthonormal.
    #[test]
    fn repeated_eigenvalues_get_an_orthonormal_basis() {
        let d = [2.0, 2.0, 5.0, 2.0, 9.0, 5.0, 30.0, 2.0];
        let k = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&d));
        let m = DMatrix::identity(8, 8) * 2.0;
        let (lam, phi) = generalized_eigen(&k, &m, 6).unwrap();
        for (l, want) in lam.iter().zip([1.0, 1.0, 1.0, 1.0, 2.5, 2.5]) {
            assert!((l - want).abs() < 1e-14, "{lam:?}");
        }
        check(&k, &m, &lam, &phi);
    }

    /// An indefinite K (a negative eigenvalue) takes the M-Cholesky path and returns it first.
    #[test]
    fn indefinite_stiffness_takes_the_mass_path() {
        let m = spd(12, 1.0, 3);
        let k = spd(12, 3.0, 4) - DMatrix::identity(12, 12) * 2.0;
        let (lam, phi) = generalized_eigen(&k, &m, 4).unwrap();
        assert!(lam[0] < 0.0);
        check(&k, &m, &lam, &phi);
    }
}
