//! Transition (monodromy) matrix by classical RK4, with exact sensitivities (PHYSICS.md §8.2,
//! §9.4).
//!
//! Φ̇ = A(ψ) Φ,  Φ(0) = I, integrated over one period 2π as a matrix ODE (all 2n columns at
//! once) with N_step equal steps h = 2π/N_step:
//!
//! ```text
//! K1 = A(ψ) Φ,            K2 = A(ψ+h/2)(Φ + h/2 K1),
//! K3 = A(ψ+h/2)(Φ + h/2 K2),  K4 = A(ψ+h)(Φ + h K3),   Φ ← Φ + h/6 (K1 + 2K2 + 2K3 + K4)
//! ```
//!
//! With design parameters D_k the sensitivity S_k = ∂Φ/∂D_k obeys
//! Ṡ_k = A S_k + (∂A/∂D_k) Φ, S_k(0) = 0. It is integrated on the same stages, each stage of
//! S_k using the stage value of Φ. That is exactly the derivative of the discrete RK4
//! recursion above, so dΦ(2π)/dD is exact for the discrete Φ(2π) (no truncation mismatch
//! between the value and its derivative).
//!
//! A(ψ) is evaluated twice per step (ψ + h/2 serves K2 and K3; A(ψ + h) is reused as the next
//! step's A(ψ)).

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::error::StabilityError;
use super::PERIOD;

/// A linear periodic system ż = A(ψ) z with period 2π.
pub trait PeriodicSystem {
    /// State dimension (2n for n second-order modal coordinates).
    fn dim(&self) -> usize;
    /// Write A(ψ) into `a` (dim × dim, preallocated; previous contents are arbitrary).
    fn fill(&mut self, psi: f64, a: &mut DMatrix<f64>);
    /// Write A(ψ_k) into `out[k]` for every azimuth of `psis` (as many as `out`). The default
    /// calls [`Self::fill`] in order; a system whose evaluations are independent of each other
    /// (the linearized rotor) may spread them over threads, as long as every A(ψ_k) is the
    /// value `fill` would give: [`monodromy`] takes its stage values from here.
    fn fill_all(&mut self, psis: &[f64], out: &mut [DMatrix<f64>]) {
        for (&psi, a) in psis.iter().zip(out.iter_mut()) {
            self.fill(psi, a);
        }
    }
}

/// A periodic system that also provides ∂A/∂D_k for n_params design parameters.
pub trait PeriodicSystemSensitivity: PeriodicSystem {
    /// Number of design parameters D_k.
    fn n_params(&self) -> usize;
    /// Write A(ψ) into `a` and ∂A/∂D_k (ψ) into `da[k]` (all preallocated, dim × dim).
    fn fill_with_derivatives(&mut self, psi: f64, a: &mut DMatrix<f64>, da: &mut [DMatrix<f64>]);
    /// [`Self::fill_with_derivatives`] at every azimuth of `psis`, into `a[j]` and `da[j]`; as
    /// [`PeriodicSystem::fill_all`], the default evaluates them in order.
    fn fill_all_with_derivatives(
        &mut self,
        psis: &[f64],
        a: &mut [DMatrix<f64>],
        da: &mut [Vec<DMatrix<f64>>],
    ) {
        for ((&psi, aj), daj) in psis.iter().zip(a.iter_mut()).zip(da.iter_mut()) {
            self.fill_with_derivatives(psi, aj, daj);
        }
    }
}

/// The RK4 stage azimuths of [`integrate`], in its evaluation order: 0, then ψ_i + h/2 and
/// ψ_i + h for every step i (ψ_i = i·h), computed with the same expressions so that the values
/// are the same to the bit.
fn stage_azimuth(k: usize, h: f64) -> f64 {
    if k == 0 {
        return 0.0;
    }
    let i = (k - 1) / 2;
    let psi = i as f64 * h;
    if k % 2 == 1 {
        psi + 0.5 * h
    } else {
        psi + h
    }
}

/// How many stage matrices [`Tabulated`] evaluates per batch: enough to keep the threads of
/// [`PeriodicSystem::fill_all`] busy, few enough to bound the memory (≈ 1.5 KB each for the
/// paper's 14 states) for any step count.
const TABLE_BATCH: usize = 256;

/// The stage matrices of [`integrate`] (and their parameter derivatives, `np` of them)
/// evaluated ahead in batches by [`PeriodicSystem::fill_all`] or
/// [`PeriodicSystemSensitivity::fill_all_with_derivatives`], then handed out in evaluation order.
struct Tabulated {
    h: f64,
    total: usize,
    start: usize,
    next: usize,
    psis: Vec<f64>,
    table: Vec<DMatrix<f64>>,
    d_table: Vec<Vec<DMatrix<f64>>>,
}

impl Tabulated {
    fn new(n: usize, np: usize, steps: usize) -> Self {
        let h = PERIOD / steps as f64;
        let total = 2 * steps + 1;
        let batch = TABLE_BATCH.min(total);
        Self {
            h,
            total,
            start: 0,
            next: 0,
            psis: Vec::with_capacity(batch),
            table: vec![DMatrix::zeros(n, n); batch],
            d_table: if np == 0 {
                Vec::new()
            } else {
                vec![vec![DMatrix::zeros(n, n); np]; batch]
            },
        }
    }

    /// Set up the azimuths of the next batch when the current one is used up; its length.
    fn refill(&mut self) -> Option<usize> {
        let k = self.next;
        if k < self.start + self.psis.len() {
            return None;
        }
        let len = self.table.len().min(self.total.saturating_sub(k)).max(1);
        self.start = k;
        self.psis.clear();
        self.psis
            .extend((k..k + len).map(|j| stage_azimuth(j, self.h)));
        Some(len)
    }

    /// The next stage matrix into `a` and its derivatives into `da` (its azimuth is
    /// `stage_azimuth(next)`).
    fn hand_out(&mut self, a: &mut DMatrix<f64>, da: &mut [DMatrix<f64>]) {
        let j = self.next - self.start;
        copy_or_replace(a, &self.table[j]);
        if let Some(d) = self.d_table.get(j) {
            for (dst, src) in da.iter_mut().zip(d) {
                copy_or_replace(dst, src);
            }
        }
        self.next += 1;
    }

    fn next_value<S: PeriodicSystem + ?Sized>(&mut self, system: &mut S, a: &mut DMatrix<f64>) {
        if let Some(len) = self.refill() {
            system.fill_all(&self.psis, &mut self.table[..len]);
        }
        self.hand_out(a, &mut []);
    }

    fn next_with_derivatives<S: PeriodicSystemSensitivity + ?Sized>(
        &mut self,
        system: &mut S,
        a: &mut DMatrix<f64>,
        da: &mut [DMatrix<f64>],
    ) {
        if let Some(len) = self.refill() {
            system.fill_all_with_derivatives(
                &self.psis,
                &mut self.table[..len],
                &mut self.d_table[..len],
            );
        }
        self.hand_out(a, da);
    }
}

/// dst ← src; a system that resized its matrix hands the wrong shape on for `eval` to report.
fn copy_or_replace(dst: &mut DMatrix<f64>, src: &DMatrix<f64>) {
    if dst.shape() == src.shape() {
        dst.copy_from(src);
    } else {
        *dst = src.clone();
    }
}

/// A [`PeriodicSystem`] from a closure `f(ψ, &mut A)`.
pub struct FnSystem<F> {
    dim: usize,
    f: F,
}

impl<F: FnMut(f64, &mut DMatrix<f64>)> FnSystem<F> {
    pub fn new(dim: usize, f: F) -> Self {
        Self { dim, f }
    }
}

impl<F: FnMut(f64, &mut DMatrix<f64>)> PeriodicSystem for FnSystem<F> {
    fn dim(&self) -> usize {
        self.dim
    }
    fn fill(&mut self, psi: f64, a: &mut DMatrix<f64>) {
        (self.f)(psi, a)
    }
}

/// A [`PeriodicSystemSensitivity`] from a closure `f(ψ, &mut A, &mut [∂A/∂D_k])`.
pub struct FnSystemSensitivity<F> {
    dim: usize,
    n_params: usize,
    f: F,
    scratch: Vec<DMatrix<f64>>,
}

impl<F: FnMut(f64, &mut DMatrix<f64>, &mut [DMatrix<f64>])> FnSystemSensitivity<F> {
    pub fn new(dim: usize, n_params: usize, f: F) -> Self {
        Self {
            dim,
            n_params,
            f,
            scratch: vec![DMatrix::zeros(dim, dim); n_params],
        }
    }
}

impl<F: FnMut(f64, &mut DMatrix<f64>, &mut [DMatrix<f64>])> PeriodicSystem
    for FnSystemSensitivity<F>
{
    fn dim(&self) -> usize {
        self.dim
    }
    fn fill(&mut self, psi: f64, a: &mut DMatrix<f64>) {
        // The closure always computes the derivatives too; discard them.
        (self.f)(psi, a, &mut self.scratch)
    }
}

impl<F: FnMut(f64, &mut DMatrix<f64>, &mut [DMatrix<f64>])> PeriodicSystemSensitivity
    for FnSystemSensitivity<F>
{
    fn n_params(&self) -> usize {
        self.n_params
    }
    fn fill_with_derivatives(&mut self, psi: f64, a: &mut DMatrix<f64>, da: &mut [DMatrix<f64>]) {
        (self.f)(psi, a, da)
    }
}

/// Integration settings (PHYSICS.md §8.2: N_step ≥ 360 and h·ω_max < 0.5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TransitionSettings {
    /// RK4 steps per rotor revolution (default 360).
    pub steps_per_period: usize,
}

impl Default for TransitionSettings {
    fn default() -> Self {
        Self {
            steps_per_period: 360,
        }
    }
}

impl TransitionSettings {
    pub fn with_steps(steps_per_period: usize) -> Self {
        Self { steps_per_period }
    }
}

/// Φ(2π) and the integration it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Monodromy {
    /// Φ(2π), dim × dim.
    pub phi: DMatrix<f64>,
    /// RK4 steps used.
    pub steps: usize,
    /// Step h = 2π/steps (rad).
    pub step_size: f64,
}

/// Φ(2π) with its exact derivatives dΦ(2π)/dD_k.
#[derive(Debug, Clone, PartialEq)]
pub struct MonodromySensitivity {
    pub phi: DMatrix<f64>,
    /// dΦ(2π)/dD_k, one matrix per parameter.
    pub dphi: Vec<DMatrix<f64>>,
    pub steps: usize,
    pub step_size: f64,
}

/// Φ(2π) of `system` by RK4 (§8.2).
pub fn monodromy<S: PeriodicSystem + ?Sized>(
    system: &mut S,
    settings: &TransitionSettings,
) -> Result<Monodromy, StabilityError> {
    let n = system.dim();
    // The stage matrices come from `fill_all` in batches (possibly in parallel), in the order
    // `integrate` asks for them.
    let mut table = Tabulated::new(n, 0, settings.steps_per_period.max(1));
    let (phi, _, h) = integrate(n, 0, settings, |_, a, _| table.next_value(system, a))?;
    Ok(Monodromy {
        phi,
        steps: settings.steps_per_period,
        step_size: h,
    })
}

/// Φ(2π) and dΦ(2π)/dD_k by RK4 on the augmented (value, sensitivity) system (§9.4).
pub fn monodromy_with_sensitivities<S: PeriodicSystemSensitivity + ?Sized>(
    system: &mut S,
    settings: &TransitionSettings,
) -> Result<MonodromySensitivity, StabilityError> {
    let n = system.dim();
    let np = system.n_params();
    let mut table = Tabulated::new(n, np, settings.steps_per_period.max(1));
    let (phi, dphi, h) = integrate(n, np, settings, |_, a, da| {
        table.next_with_derivatives(system, a, da)
    })?;
    Ok(MonodromySensitivity {
        phi,
        dphi,
        steps: settings.steps_per_period,
        step_size: h,
    })
}

/// Evaluate A (and ∂A/∂D) at ψ and check size and finiteness.
fn eval<F>(
    fill: &mut F,
    psi: f64,
    n: usize,
    a: &mut DMatrix<f64>,
    da: &mut [DMatrix<f64>],
) -> Result<(), StabilityError>
where
    F: FnMut(f64, &mut DMatrix<f64>, &mut [DMatrix<f64>]),
{
    fill(psi, a, da);
    for m in std::iter::once(&*a).chain(da.iter()) {
        if m.nrows() != n || m.ncols() != n {
            return Err(StabilityError::DimensionMismatch {
                what: "A(psi) rows/cols filled by the periodic system",
                expected: n,
                found: if m.nrows() != n { m.nrows() } else { m.ncols() },
            });
        }
        if !all_finite(m) {
            return Err(StabilityError::NonFinite { psi });
        }
    }
    Ok(())
}

/// Every entry finite, over the contiguous storage: a branch-free pass the compiler
/// vectorizes (the matrix iterator's per-entry stride bookkeeping cost more than the test; this
/// runs on A(ψ) and Φ at every step).
fn all_finite(m: &DMatrix<f64>) -> bool {
    m.as_slice().iter().fold(true, |ok, x| ok & x.is_finite())
}

/// y ← base + c·x (element-wise): a stage state in one pass, the same values as copying
/// `base` and then adding c·x.
fn stage_state(y: &mut DMatrix<f64>, base: &DMatrix<f64>, c: f64, x: &DMatrix<f64>) {
    for ((yi, bi), xi) in y
        .as_mut_slice()
        .iter_mut()
        .zip(base.as_slice())
        .zip(x.as_slice())
    {
        *yi = bi + c * xi;
    }
}

/// Φ ← Φ + w K1 + 2w K2 + 2w K3 + w K4 in one pass, added term by term in that order (the
/// values of four successive element-wise axpy passes).
fn rk4_update(phi: &mut DMatrix<f64>, w: f64, k: [&DMatrix<f64>; 4]) {
    let phi = phi.as_mut_slice();
    let len = phi.len();
    let [k1, k2, k3, k4] = k.map(|m| &m.as_slice()[..len]);
    let w2 = 2.0 * w;
    for (i, p) in phi.iter_mut().enumerate() {
        *p += w * k1[i];
        *p += w2 * k2[i];
        *p += w2 * k3[i];
        *p += w * k4[i];
    }
}

/// Below this half size the block product of [`stage`] is not used: nalgebra multiplies
/// matrices with a dimension of 5 or less by its own loops instead of `matrixmultiply`, so the
/// n × 2n block product would round differently from the full 2n × 2n one (and saves little).
const MIN_BLOCK_HALF: usize = 6;

/// `Some(n)` when A (2n × 2n) has the first-order form [0, I; X, Y] of a second-order system,
/// as the linearized rotor's A(ψ) = [0, I; M̄⁻¹∂F/∂p, M̄⁻¹∂F/∂ṗ] has, and n ≥
/// [`MIN_BLOCK_HALF`]. Then half of every stage product A·Y is a copy, which [`stage`] uses;
/// checked on the matrix itself so that [`PeriodicSystem`] needs no extra declaration.
fn first_order_half(a: &DMatrix<f64>) -> Option<usize> {
    let dim = a.nrows();
    let n = dim / 2;
    if dim % 2 != 0 || a.ncols() != dim || n < MIN_BLOCK_HALF {
        return None;
    }
    for j in 0..n {
        for i in 0..n {
            if a[(i, j)] != 0.0 || a[(i, n + j)] != if i == j { 1.0 } else { 0.0 } {
                return None;
            }
        }
    }
    Some(n)
}

/// out = A·Y. With A = [0, I; X, Y] (`half` = `Some(n)` from [`first_order_half`]) the top n
/// rows are the bottom n rows of Y, and only [X, Y]·Y is multiplied: half the work of the full
/// product, and the same numbers, since `gemm`'s sum for a top row is 0 + 1·y plus exact zeros
/// (`+ 0.0` reproduces its +0 for a −0 entry) and the bottom rows are the same sums in the
/// same order.
fn stage(out: &mut DMatrix<f64>, a: &DMatrix<f64>, half: Option<usize>, y: &DMatrix<f64>) {
    let Some(n) = half else {
        out.gemm(1.0, a, y, 0.0);
        return;
    };
    let dim = 2 * n;
    for (o, yc) in out
        .as_mut_slice()
        .chunks_exact_mut(dim)
        .zip(y.as_slice().chunks_exact(dim))
    {
        for (oi, yi) in o[..n].iter_mut().zip(&yc[n..]) {
            *oi = yi + 0.0;
        }
    }
    out.rows_mut(n, n).gemm(1.0, &a.rows(n, n), y, 0.0);
}

#[allow(clippy::type_complexity)]
fn integrate<F>(
    n: usize,
    np: usize,
    settings: &TransitionSettings,
    mut fill: F,
) -> Result<(DMatrix<f64>, Vec<DMatrix<f64>>, f64), StabilityError>
where
    F: FnMut(f64, &mut DMatrix<f64>, &mut [DMatrix<f64>]),
{
    if n == 0 {
        return Err(StabilityError::EmptySystem);
    }
    let steps = settings.steps_per_period;
    if steps == 0 {
        return Err(StabilityError::InvalidSteps { steps });
    }
    let h = PERIOD / steps as f64;
    let z = || DMatrix::<f64>::zeros(n, n);
    let zs = || vec![DMatrix::<f64>::zeros(n, n); np];

    let mut phi = DMatrix::<f64>::identity(n, n);
    let mut s = zs();
    // A and ∂A/∂D at ψ, ψ + h/2, ψ + h.
    let (mut a0, mut ah, mut a1) = (z(), z(), z());
    let (mut da0, mut dah, mut da1) = (zs(), zs(), zs());
    // Stage slopes and stage states for Φ and each S_k.
    let (mut k1, mut k2, mut k3, mut k4, mut y) = (z(), z(), z(), z(), z());
    let (mut ks1, mut ks2, mut ks3, mut ks4, mut ys) = (zs(), zs(), zs(), zs(), z());

    eval(&mut fill, 0.0, n, &mut a0, &mut da0)?;
    let mut half0 = first_order_half(&a0);
    for i in 0..steps {
        let psi = i as f64 * h;
        eval(&mut fill, psi + 0.5 * h, n, &mut ah, &mut dah)?;
        eval(&mut fill, psi + h, n, &mut a1, &mut da1)?;
        let (halfh, half1) = (first_order_half(&ah), first_order_half(&a1));

        // Stage 1 at ψ.
        stage(&mut k1, &a0, half0, &phi);
        for k in 0..np {
            stage(&mut ks1[k], &a0, half0, &s[k]);
            ks1[k].gemm(1.0, &da0[k], &phi, 1.0);
        }
        // Stage 2 at ψ + h/2 from Y2 = Φ + h/2 K1.
        stage_state(&mut y, &phi, 0.5 * h, &k1);
        stage(&mut k2, &ah, halfh, &y);
        for k in 0..np {
            stage_state(&mut ys, &s[k], 0.5 * h, &ks1[k]);
            stage(&mut ks2[k], &ah, halfh, &ys);
            ks2[k].gemm(1.0, &dah[k], &y, 1.0);
        }
        // Stage 3 at ψ + h/2 from Y3 = Φ + h/2 K2.
        stage_state(&mut y, &phi, 0.5 * h, &k2);
        stage(&mut k3, &ah, halfh, &y);
        for k in 0..np {
            stage_state(&mut ys, &s[k], 0.5 * h, &ks2[k]);
            stage(&mut ks3[k], &ah, halfh, &ys);
            ks3[k].gemm(1.0, &dah[k], &y, 1.0);
        }
        // Stage 4 at ψ + h from Y4 = Φ + h K3.
        stage_state(&mut y, &phi, h, &k3);
        stage(&mut k4, &a1, half1, &y);
        for k in 0..np {
            stage_state(&mut ys, &s[k], h, &ks3[k]);
            stage(&mut ks4[k], &a1, half1, &ys);
            ks4[k].gemm(1.0, &da1[k], &y, 1.0);
        }
        // Update.
        let w = h / 6.0;
        rk4_update(&mut phi, w, [&k1, &k2, &k3, &k4]);
        for k in 0..np {
            rk4_update(&mut s[k], w, [&ks1[k], &ks2[k], &ks3[k], &ks4[k]]);
        }
        if !all_finite(&phi) || !s.iter().all(all_finite) {
            return Err(StabilityError::NonFinite { psi: psi + h });
        }
        // A(ψ + h) is the next step's A(ψ).
        std::mem::swap(&mut a0, &mut a1);
        std::mem::swap(&mut da0, &mut da1);
        half0 = half1;
    }
    Ok((phi, s, h))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ẋ = c x: Φ(2π) = exp(2πc); RK4 error per period ≈ N·h⁵c⁵/120, i.e. < 1e-9 at
    /// c = −0.1, N = 360 (closed form).
    #[test]
    fn scalar_exponential() {
        let mut sys = FnSystem::new(1, |_, a: &mut DMatrix<f64>| a[(0, 0)] = -0.1);
        let m = monodromy(&mut sys, &TransitionSettings::default()).unwrap();
        let exact = (-0.2 * std::f64::consts::PI).exp();
        assert!((m.phi[(0, 0)] - exact).abs() < 1e-9);
    }

    #[test]
    fn non_finite_is_reported_with_psi() {
        let mut sys = FnSystem::new(1, |psi, a: &mut DMatrix<f64>| {
            a[(0, 0)] = if psi > 1.0 { f64::NAN } else { 0.0 }
        });
        match monodromy(&mut sys, &TransitionSettings::with_steps(10)) {
            Err(StabilityError::NonFinite { psi }) => assert!(psi > 1.0 && psi < 1.0 + 0.7),
            other => panic!("expected NonFinite, got {other:?}"),
        }
    }

    #[test]
    fn zero_steps_and_empty_system_are_errors() {
        let mut sys = FnSystem::new(1, |_, a: &mut DMatrix<f64>| a[(0, 0)] = 0.0);
        assert_eq!(
            monodromy(&mut sys, &TransitionSettings::with_steps(0)),
            Err(StabilityError::InvalidSteps { steps: 0 })
        );
        let mut empty = FnSystem::new(0, |_, _: &mut DMatrix<f64>| {});
        assert_eq!(
            monodromy(&mut empty, &TransitionSettings::default()),
            Err(StabilityError::EmptySystem)
        );
    }

    #[test]
    fn resized_matrix_is_a_dimension_error() {
        let mut sys = FnSystem::new(2, |_, a: &mut DMatrix<f64>| *a = DMatrix::zeros(3, 3));
        assert!(matches!(
            monodromy(&mut sys, &TransitionSettings::default()),
            Err(StabilityError::DimensionMismatch { .. })
        ));
    }
}
