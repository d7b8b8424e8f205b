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

/// How many stage matrices are evaluated per batch (two per RK4 step): enough to keep the
/// threads of [`PeriodicSystem::fill_all`] busy, few enough to bound the memory (≈ 1.5 KB each
/// for the paper's 14 states, two batches held) for any step count.
const TABLE_BATCH: usize = 256;

/// One batch of stage matrices: A (and ∂A/∂D_k) at the azimuths `psis`, the stages
/// ψ_i + h/2, ψ_i + h of consecutive steps i, evaluated by [`PeriodicSystem::fill_all`] or
/// [`PeriodicSystemSensitivity::fill_all_with_derivatives`].
struct StageBatch {
    /// The first step the batch serves.
    first_step: usize,
    psis: Vec<f64>,
    a: Vec<DMatrix<f64>>,
    da: Vec<Vec<DMatrix<f64>>>,
}

impl StageBatch {
    fn new(n: usize, np: usize, len: usize) -> Self {
        Self {
            first_step: 0,
            psis: Vec::with_capacity(len),
            a: vec![DMatrix::zeros(n, n); len],
            da: vec![vec![DMatrix::zeros(n, n); np]; if np == 0 { 0 } else { len }],
        }
    }

    /// Set the batch to steps `first..last`: stage indices 2·first + 1 … 2·last of
    /// [`stage_azimuth`].
    fn set_steps(&mut self, first: usize, last: usize, h: f64) {
        self.first_step = first;
        self.psis.clear();
        self.psis
            .extend((2 * first + 1..=2 * last).map(|k| stage_azimuth(k, h)));
    }

    /// The filled part: (azimuths, A, ∂A/∂D) for the batch's steps.
    #[allow(clippy::type_complexity)]
    fn parts(&mut self) -> (&[f64], &mut [DMatrix<f64>], &mut [Vec<DMatrix<f64>>]) {
        let len = self.psis.len();
        let da_len = if self.da.is_empty() { 0 } else { len };
        (&self.psis, &mut self.a[..len], &mut self.da[..da_len])
    }

    fn steps(&self) -> usize {
        self.psis.len() / 2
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
    /// RK4 steps per rotor revolution (default 360); the rotor analysis raises it where the
    /// highest retained mode needs more ([`crate::analysis::floquet_settings`]).
    pub steps_per_period: usize,
    /// The most steps the analysis may raise it to (default and largest
    /// [`MAX_STEPS_PER_PERIOD`]); a mode that needs more is refused with its name.
    pub max_steps_per_period: usize,
}

impl Default for TransitionSettings {
    fn default() -> Self {
        Self {
            steps_per_period: 360,
            max_steps_per_period: MAX_STEPS_PER_PERIOD,
        }
    }
}

impl TransitionSettings {
    pub fn with_steps(steps_per_period: usize) -> Self {
        Self {
            steps_per_period,
            ..Self::default()
        }
    }
}

/// Most RK4 steps per period the analysis takes (a mode at ≈ 1600/rev at h·ω = 0.5).
pub const MAX_STEPS_PER_PERIOD: usize = 20_000;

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
pub fn monodromy<S: PeriodicSystem + Send + ?Sized>(
    system: &mut S,
    settings: &TransitionSettings,
) -> Result<Monodromy, StabilityError> {
    let n = system.dim();
    let (phi, _, h) = integrate(system, n, 0, settings, |sys, psis, a, _| {
        sys.fill_all(psis, a)
    })?;
    Ok(Monodromy {
        phi,
        steps: settings.steps_per_period,
        step_size: h,
    })
}

/// Φ(2π) and dΦ(2π)/dD_k by RK4 on the augmented (value, sensitivity) system (§9.4).
pub fn monodromy_with_sensitivities<S: PeriodicSystemSensitivity + Send + ?Sized>(
    system: &mut S,
    settings: &TransitionSettings,
) -> Result<MonodromySensitivity, StabilityError> {
    let n = system.dim();
    let np = system.n_params();
    let (phi, dphi, h) = integrate(system, n, np, settings, |sys, psis, a, da| {
        sys.fill_all_with_derivatives(psis, a, da)
    })?;
    Ok(MonodromySensitivity {
        phi,
        dphi,
        steps: settings.steps_per_period,
        step_size: h,
    })
}

/// Check a filled stage matrix (or derivative): its size, and every entry finite.
fn check(m: &DMatrix<f64>, n: usize, psi: f64) -> Result<(), StabilityError> {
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

/// Φ(2π) and dΦ/dD (`np` parameters) by RK4 over one period, the stage matrices from
/// `fill(system, azimuths, A, ∂A/∂D)` in batches of [`TABLE_BATCH`]. Each batch is evaluated
/// while the previous one is integrated ([`crate::parallel::join`]): the integration is
/// sequential, the evaluations are spread over the pool by `fill`. The values are those of a
/// step-by-step evaluation: the same stage matrices, the same RK4 operations in the same order.
#[allow(clippy::type_complexity)]
fn integrate<S, F>(
    system: &mut S,
    n: usize,
    np: usize,
    settings: &TransitionSettings,
    fill: F,
) -> Result<(DMatrix<f64>, Vec<DMatrix<f64>>, f64), StabilityError>
where
    S: Send + ?Sized,
    F: Fn(&mut S, &[f64], &mut [DMatrix<f64>], &mut [Vec<DMatrix<f64>>]) + Sync,
{
    if n == 0 {
        return Err(StabilityError::EmptySystem);
    }
    let steps = settings.steps_per_period;
    if steps == 0 {
        return Err(StabilityError::InvalidSteps { steps });
    }
    let h = PERIOD / steps as f64;
    let mut rk = Rk4::new(n, np, h);
    let mut start = StageBatch::new(n, np, 1);
    start.psis.push(0.0);
    let (psis, a, da) = start.parts();
    fill(system, psis, a, da);
    rk.begin(
        &start.a[0],
        start.da.first().map_or(&[][..], |d| d.as_slice()),
    )?;

    let per_batch = (TABLE_BATCH / 2).min(steps);
    let mut current = StageBatch::new(n, np, 2 * per_batch);
    let mut next = StageBatch::new(n, np, 2 * per_batch);
    current.set_steps(0, per_batch, h);
    let (psis, a, da) = current.parts();
    fill(system, psis, a, da);
    loop {
        let done = current.first_step + current.steps();
        let more = done < steps;
        if more {
            next.set_steps(done, steps.min(done + per_batch), h);
        }
        let (integrated, ()) = crate::parallel::join(
            || rk.run(&current),
            || {
                if more {
                    let (psis, a, da) = next.parts();
                    fill(system, psis, a, da);
                }
            },
        );
        integrated?;
        if !more {
            break;
        }
        std::mem::swap(&mut current, &mut next);
    }
    Ok((rk.phi, rk.s, h))
}

/// The RK4 recursion of the module docs for Φ and the S_k, one step at a time.
struct Rk4 {
    np: usize,
    h: f64,
    n: usize,
    phi: DMatrix<f64>,
    s: Vec<DMatrix<f64>>,
    /// A and ∂A/∂D at the current step's start ψ_i, and its first-order half.
    a0: DMatrix<f64>,
    da0: Vec<DMatrix<f64>>,
    half0: Option<usize>,
    /// Stage slopes and stage states for Φ and each S_k.
    k: [DMatrix<f64>; 4],
    y: DMatrix<f64>,
    ks: [Vec<DMatrix<f64>>; 4],
    ys: DMatrix<f64>,
}

impl Rk4 {
    fn new(n: usize, np: usize, h: f64) -> Self {
        let z = || DMatrix::<f64>::zeros(n, n);
        let zs = || vec![DMatrix::<f64>::zeros(n, n); np];
        Self {
            np,
            h,
            n,
            phi: DMatrix::identity(n, n),
            s: zs(),
            a0: z(),
            da0: zs(),
            half0: None,
            k: std::array::from_fn(|_| z()),
            y: z(),
            ks: std::array::from_fn(|_| zs()),
            ys: z(),
        }
    }

    /// A(0) and ∂A/∂D(0), checked.
    fn begin(&mut self, a0: &DMatrix<f64>, da0: &[DMatrix<f64>]) -> Result<(), StabilityError> {
        check(a0, self.n, 0.0)?;
        self.a0.copy_from(a0);
        for (dst, src) in self.da0.iter_mut().zip(da0) {
            check(src, self.n, 0.0)?;
            dst.copy_from(src);
        }
        self.half0 = first_order_half(&self.a0);
        Ok(())
    }

    /// The steps of `batch`, in order.
    fn run(&mut self, batch: &StageBatch) -> Result<(), StabilityError> {
        let none: &[DMatrix<f64>] = &[];
        for j in 0..batch.steps() {
            let i = batch.first_step + j;
            let (ah, a1) = (&batch.a[2 * j], &batch.a[2 * j + 1]);
            let (dah, da1) = match batch.da.get(2 * j..2 * j + 2) {
                Some([dh, d1]) => (dh.as_slice(), d1.as_slice()),
                _ => (none, none),
            };
            self.step(i, ah, dah, a1, da1)?;
        }
        Ok(())
    }

    /// Step i from ψ_i = i·h with A(ψ_i + h/2), A(ψ_i + h) and their derivatives.
    fn step(
        &mut self,
        i: usize,
        ah: &DMatrix<f64>,
        dah: &[DMatrix<f64>],
        a1: &DMatrix<f64>,
        da1: &[DMatrix<f64>],
    ) -> Result<(), StabilityError> {
        let (n, np, h) = (self.n, self.np, self.h);
        let psi = i as f64 * h;
        check(ah, n, psi + 0.5 * h)?;
        for d in dah.iter().take(np) {
            check(d, n, psi + 0.5 * h)?;
        }
        check(a1, n, psi + h)?;
        for d in da1.iter().take(np) {
            check(d, n, psi + h)?;
        }
        let (halfh, half1) = (first_order_half(ah), first_order_half(a1));
        let Self {
            phi,
            s,
            a0,
            da0,
            half0,
            k: [k1, k2, k3, k4],
            y,
            ks: [ks1, ks2, ks3, ks4],
            ys,
            ..
        } = self;
        // Stage 1 at ψ.
        stage(k1, a0, *half0, phi);
        for k in 0..np {
            stage(&mut ks1[k], a0, *half0, &s[k]);
            ks1[k].gemm(1.0, &da0[k], phi, 1.0);
        }
        // Stage 2 at ψ + h/2 from Y2 = Φ + h/2 K1.
        stage_state(y, phi, 0.5 * h, k1);
        stage(k2, ah, halfh, y);
        for k in 0..np {
            stage_state(ys, &s[k], 0.5 * h, &ks1[k]);
            stage(&mut ks2[k], ah, halfh, ys);
            ks2[k].gemm(1.0, &dah[k], y, 1.0);
        }
        // Stage 3 at ψ + h/2 from Y3 = Φ + h/2 K2.
        stage_state(y, phi, 0.5 * h, k2);
        stage(k3, ah, halfh, y);
        for k in 0..np {
            stage_state(ys, &s[k], 0.5 * h, &ks2[k]);
            stage(&mut ks3[k], ah, halfh, ys);
            ks3[k].gemm(1.0, &dah[k], y, 1.0);
        }
        // Stage 4 at ψ + h from Y4 = Φ + h K3.
        stage_state(y, phi, h, k3);
        stage(k4, a1, half1, y);
        for k in 0..np {
            stage_state(ys, &s[k], h, &ks3[k]);
            stage(&mut ks4[k], a1, half1, ys);
            ks4[k].gemm(1.0, &da1[k], y, 1.0);
        }
        // Update.
        let w = h / 6.0;
        rk4_update(phi, w, [k1, k2, k3, k4]);
        for k in 0..np {
            rk4_update(&mut s[k], w, [&ks1[k], &ks2[k], &ks3[k], &ks4[k]]);
        }
        if !all_finite(phi) || !s.iter().all(all_finite) {
            return Err(StabilityError::NonFinite { psi: psi + h });
        }
        // A(ψ + h) is the next step's A(ψ).
        a0.copy_from(a1);
        for (dst, src) in da0.iter_mut().zip(da1) {
            dst.copy_from(src);
        }
        *half0 = half1;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A periodic 2-state system with a parameter d: the damped Mathieu-type
    /// A(ψ; d) = [0, 1; −(1 + d cos ψ + 0.3 sin 2ψ), −0.1], and ∂A/∂d.
    fn mathieu_like(psi: f64, d: f64, a: &mut DMatrix<f64>, da: &mut [DMatrix<f64>]) {
        a.copy_from_slice(&[
            0.0,
            -(1.0 + d * psi.cos() + 0.3 * (2.0 * psi).sin()),
            1.0,
            -0.1,
        ]);
        if let Some(da) = da.first_mut() {
            da.copy_from_slice(&[0.0, -psi.cos(), 0.0, 0.0]);
        }
    }

    /// Plain classical RK4 of Φ̇ = AΦ, step by step with A evaluated at each stage time.
    fn plain_rk4(steps: usize, d: f64) -> DMatrix<f64> {
        let h = PERIOD / steps as f64;
        let a = |psi: f64| {
            let mut m = DMatrix::zeros(2, 2);
            mathieu_like(psi, d, &mut m, &mut []);
            m
        };
        let mut phi = DMatrix::<f64>::identity(2, 2);
        for i in 0..steps {
            let psi = i as f64 * h;
            let k1 = a(psi) * &phi;
            let k2 = a(psi + 0.5 * h) * (&phi + &k1 * (0.5 * h));
            let k3 = a(psi + 0.5 * h) * (&phi + &k2 * (0.5 * h));
            let k4 = a(psi + h) * (&phi + &k3 * h);
            phi += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        phi
    }

    /// The batched, pipelined integration hands every stage matrix to the right stage: 300
    /// steps are three batches (128, 128 and a partial 44). Reference: the plain step-by-step
    /// RK4 above, to rounding (1e-13 relative); dΦ/dd against its central difference
    /// (step 1e-5, truncation ≈ 1e-10).
    #[test]
    fn batched_integration_equals_plain_rk4_across_batches() {
        let d = 0.4;
        let settings = TransitionSettings::with_steps(300);
        let mut sys = FnSystemSensitivity::new(2, 1, |psi, a, da| mathieu_like(psi, d, a, da));
        let ms = monodromy_with_sensitivities(&mut sys, &settings).unwrap();
        let reference = plain_rk4(300, d);
        let diff = (&ms.phi - &reference).amax() / reference.amax();
        assert!(diff < 1e-13, "Φ: {diff:e}");
        let e = 1e-5;
        let fd = (plain_rk4(300, d + e) - plain_rk4(300, d - e)) / (2.0 * e);
        let ddiff = (&ms.dphi[0] - &fd).amax() / fd.amax();
        assert!(ddiff < 1e-8, "dΦ/dd: {ddiff:e}");
        let mut plain = FnSystem::new(2, |psi, a: &mut DMatrix<f64>| {
            mathieu_like(psi, d, a, &mut [])
        });
        assert_eq!(monodromy(&mut plain, &settings).unwrap().phi, ms.phi);
    }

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
