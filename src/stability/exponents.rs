//! Floquet multipliers, characteristic exponents, damping and mode identification
//! (PHYSICS.md §8.3).
//!
//! With Λ_k the eigenvalues of Φ(2π) and T = 2π:
//!
//! ```text
//! σ_k = ln|Λ_k| / (2π)                       real part of the exponent, per rev
//! ω_k = ±arg(Λ_k)/(2π) + n,  n ∈ ℤ           frequency, /rev
//! ζ_k = −σ_k / √(σ_k² + ω_k²)                damping ratio
//! ```
//!
//! The integer n (and the sign) are not determined by Φ(2π). They are fixed from the
//! eigenvector: the displacement half of r_k (the first n of the 2n states, z = [p; ṗ]) gives
//! each modal coordinate's share |r_ki|²/Σ_j |r_kj|²; the mode takes the label of the dominant
//! coordinate, and ω is the candidate ±f + n (f = arg(Λ)/(2π), every integer n, both signs)
//! closest to that coordinate's nominal frequency ν, reported as |ω|. The target is the damped
//! value √(ν² − σ²) with the mode's own σ, which breaks the exact tie ν ± f that an integer ν
//! produces (T8.1). A real negative Λ gives
//! f = ½, a real positive Λ gives f = 0, so the same rule yields ½ + n and n.
//!
//! Each complex-conjugate pair is reported once (the member with Im Λ > 0).

use faer::{c64, Mat};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::error::StabilityError;
use super::PERIOD;

/// The label of a mode whose eigenvector has no displacement content to identify it by.
pub const UNIDENTIFIED: &str = "unidentified";

/// One displacement coordinate of the state z = [p; ṗ]: its name and nominal frequency.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModalCoordinate {
    /// Mode label, e.g. "1L", "1F", "1T".
    pub label: String,
    /// Nominal (rotating natural) frequency of the coordinate, /rev.
    pub nominal_frequency_per_rev: f64,
}

impl ModalCoordinate {
    pub fn new(label: impl Into<String>, nominal_frequency_per_rev: f64) -> Self {
        Self {
            label: label.into(),
            nominal_frequency_per_rev,
        }
    }
}

/// Eigen-decomposition of the monodromy matrix.
#[derive(Debug, Clone)]
pub struct FloquetEigen {
    /// Multipliers Λ_k.
    pub multipliers: Vec<c64>,
    /// Right eigenvectors r_k (columns): Φ r_k = Λ_k r_k.
    pub right: Mat<c64>,
    /// W = R⁻¹; its row k is l_kᴴ (l_kᴴ Φ = Λ_k l_kᴴ), normalized so that l_kᴴ r_k = 1.
    /// Non-finite if R is singular (a defective Φ).
    pub left_h: Mat<c64>,
}

impl FloquetEigen {
    /// State dimension.
    pub fn dim(&self) -> usize {
        self.multipliers.len()
    }
}

/// One identified Floquet mode.
///
/// Serialized keys `mode, frequency_per_rev, real_part, damping_ratio` are fixed by
/// DESIGN.md §3.3; the others are extra information.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FloquetMode {
    /// Label of the dominant modal coordinate (or [`UNIDENTIFIED`]).
    pub mode: String,
    /// |ω|, /rev, with the integer ambiguity resolved (§8.3).
    pub frequency_per_rev: f64,
    /// σ = ln|Λ|/(2π), per rev; negative is stable.
    pub real_part: f64,
    /// ζ = −σ/√(σ² + ω²).
    pub damping_ratio: f64,
    pub multiplier_re: f64,
    pub multiplier_im: f64,
    /// Share of each displacement coordinate in the displacement half of r_k (sums to 1).
    pub modal_content: Vec<f64>,
    /// Index k of this mode's multiplier in [`FloquetEigen::multipliers`].
    #[serde(skip)]
    pub multiplier_index: usize,
    /// d frequency_per_rev / d(arg Λ/2π): ±1 for a complex multiplier, 0 for a real one.
    #[serde(skip)]
    pub frequency_sign: f64,
}

impl FloquetMode {
    /// |Λ| < 1.
    pub fn is_stable(&self) -> bool {
        self.real_part < 0.0
    }
}

/// Eigenvalues and right/left eigenvectors of the real matrix Φ(2π), by faer.
pub fn floquet_eigen(phi: &DMatrix<f64>) -> Result<FloquetEigen, StabilityError> {
    let n = phi.nrows();
    if n == 0 {
        return Err(StabilityError::EmptySystem);
    }
    if phi.ncols() != n {
        return Err(StabilityError::DimensionMismatch {
            what: "monodromy matrix columns",
            expected: n,
            found: phi.ncols(),
        });
    }
    if phi.iter().any(|x| !x.is_finite()) {
        return Err(StabilityError::NonFinite { psi: PERIOD });
    }
    let a = Mat::<f64>::from_fn(n, n, |i, j| phi[(i, j)]);
    crate::linalg::sequential();
    let eig = faer::linalg::solvers::Eigen::new_from_real(a.as_ref())
        .map_err(|_| StabilityError::EigenNoConvergence)?;
    let s = eig.S();
    let multipliers: Vec<c64> = (0..n).map(|i| s[i]).collect();
    let right = eig.U().to_owned();
    // Left eigenvectors as the rows of R⁻¹: W Φ = Λ W and W R = I, so l_kᴴ r_k = 1 and
    // every left vector is paired with its right vector without eigenvalue matching.
    let lu = right.partial_piv_lu();
    let left_h = {
        use faer::linalg::solvers::DenseSolveCore;
        lu.inverse()
    };
    Ok(FloquetEigen {
        multipliers,
        right,
        left_h,
    })
}

/// Exponents, frequencies, damping and labels of every mode (one per conjugate pair).
///
/// `coordinates` names the n displacement coordinates of the 2n-state system, in state order.
pub fn identify_modes(
    eig: &FloquetEigen,
    coordinates: &[ModalCoordinate],
) -> Result<Vec<FloquetMode>, StabilityError> {
    let dim = eig.dim();
    let n = coordinates.len();
    if 2 * n != dim {
        return Err(StabilityError::DimensionMismatch {
            what: "2 x number of modal coordinates vs state dimension",
            expected: dim,
            found: 2 * n,
        });
    }
    for (index, c) in coordinates.iter().enumerate() {
        if !c.nominal_frequency_per_rev.is_finite() {
            return Err(StabilityError::InvalidCoordinate {
                index,
                label: c.label.clone(),
            });
        }
    }
    // Pass 1: exponent and energy content of one member of each conjugate pair (real
    // multipliers, Im = 0 exactly from the real Schur form, are all kept).
    struct Candidate {
        k: usize,
        sigma: f64,
        f: f64,
        real: bool,
        content: Option<Vec<f64>>,
    }
    let mut candidates = Vec::new();
    for (k, lam) in eig.multipliers.iter().enumerate() {
        if lam.im < 0.0 {
            continue;
        }
        let sigma = lam.norm().ln() / PERIOD;
        let f = lam.arg() / PERIOD; // in [0, ½] for Im Λ ≥ 0
                                    // Modal energy of each coordinate, ½(ν_i²|Δp_i|² + |Δṗ_i|²): plain displacement shares
                                    // under-weight the stiff, heavily coupled modes (a 4.6/rev torsion mode whose
                                    // eigenvector carries a large flap displacement through the aerodynamic pitch–flap
                                    // coupling would be named "1F"); the energy weights name it by where its energy is.
        let weights: Vec<f64> = (0..n)
            .map(|i| {
                let nu = coordinates[i].nominal_frequency_per_rev;
                nu * nu * eig.right[(i, k)].norm_sqr() + eig.right[(n + i, k)].norm_sqr()
            })
            .collect();
        let disp: f64 = weights.iter().sum();
        let total: f64 = (0..dim).map(|i| eig.right[(i, k)].norm_sqr()).sum();
        let identifiable = disp > 1e-24 * total && disp.is_finite();
        let content = identifiable.then(|| weights.iter().map(|w| w / disp).collect::<Vec<f64>>());
        candidates.push(Candidate {
            k,
            sigma,
            f,
            real: lam.im == 0.0,
            content,
        });
    }
    // Pass 2: one mode per coordinate. The most clearly identified modes choose first; each
    // takes the free coordinate with the largest energy share (a complex pair takes its
    // coordinate alone, two real multipliers — a pair split by frequency lock-in — may share
    // one). A mode finding no free coordinate keeps its dominant one.
    let mut order: Vec<usize> = (0..candidates.len()).collect();
    let peak = |c: &Candidate| {
        c.content
            .as_ref()
            .map_or(0.0, |v| v.iter().cloned().fold(0.0, f64::max))
    };
    order.sort_by(|&a, &b| peak(&candidates[b]).total_cmp(&peak(&candidates[a])));
    let mut taken = vec![0.0f64; n]; // 1 per complex mode, ½ per real multiplier
    let mut assigned = vec![n; candidates.len()];
    for &c in &order {
        let Some(content) = &candidates[c].content else {
            continue;
        };
        let need = if candidates[c].real { 0.5 } else { 1.0 };
        let dominant = (0..n).fold(
            0,
            |best, i| if content[i] > content[best] { i } else { best },
        );
        let free = (0..n).filter(|&i| taken[i] + need <= 1.0 + 1e-12).fold(
            None,
            |best: Option<usize>, i| match best {
                Some(b) if content[b] >= content[i] => Some(b),
                _ => Some(i),
            },
        );
        let i = free.unwrap_or(dominant);
        taken[i] += need;
        assigned[c] = i;
    }
    let mut modes: Vec<(usize, FloquetMode)> = Vec::new();
    for (c, cand) in candidates.iter().enumerate() {
        let (k, sigma, f) = (cand.k, cand.sigma, cand.f);
        let lam = eig.multipliers[k];
        let (label, dominant, omega, sign, content) = match &cand.content {
            Some(content) => {
                let dominant = assigned[c];
                // Target: the damped frequency √(ν² − σ²) of the coordinate with the measured
                // decay rate. With the undamped ν alone the two candidates ν ± f are
                // equidistant whenever ν is an integer (T8.1: 1 ± 0.134), a tie decided by
                // rounding; the damped target picks 0.866 as the exact solution does.
                let nu = coordinates[dominant].nominal_frequency_per_rev;
                let target = (nu * nu - sigma * sigma).max(0.0).sqrt();
                let (omega, sign) = closest_frequency(f, target);
                (
                    coordinates[dominant].label.clone(),
                    dominant,
                    omega,
                    sign,
                    content.clone(),
                )
            }
            None => (UNIDENTIFIED.to_string(), n, f, 1.0, vec![0.0; n]),
        };
        let real = cand.real;
        let r = (sigma * sigma + omega * omega).sqrt();
        let zeta = if r > 0.0 { -sigma / r } else { 0.0 };
        modes.push((
            dominant,
            FloquetMode {
                mode: label,
                frequency_per_rev: omega,
                real_part: sigma,
                damping_ratio: zeta,
                multiplier_re: lam.re,
                multiplier_im: lam.im,
                modal_content: content,
                multiplier_index: k,
                frequency_sign: if real { 0.0 } else { sign },
            },
        ));
    }
    // Coordinate order, then frequency: a stable, predictable listing.
    modes.sort_by(|a, b| {
        a.0.cmp(&b.0)
            .then(a.1.frequency_per_rev.total_cmp(&b.1.frequency_per_rev))
    });
    Ok(modes.into_iter().map(|(_, m)| m).collect())
}

/// The candidate |s·f + n| (s = ±1, n ∈ ℤ) closest to ν, with d|ω|/df.
fn closest_frequency(f: f64, nu: f64) -> (f64, f64) {
    let mut best = (f64::INFINITY, 0.0, 1.0);
    for s in [1.0, -1.0] {
        let n = (nu - s * f).round();
        let omega = s * f + n;
        let d = (omega - nu).abs();
        if d < best.0 {
            best = (d, omega, s);
        }
    }
    let (_, omega, s) = best;
    let sign = if omega < 0.0 { -s } else { s };
    (omega.abs(), sign)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// §8.3: f = 0.134, damped target √(1 − 0.25) → 1 − 0.134 = 0.866 (the T8.1 trap).
    #[test]
    fn both_signs_are_searched() {
        let (w, s) = closest_frequency(0.134, 0.75f64.sqrt());
        assert!((w - 0.866).abs() < 1e-12);
        assert_eq!(s, -1.0);
        let (w, s) = closest_frequency(0.3, 2.2);
        assert!((w - 2.3).abs() < 1e-12);
        assert_eq!(s, 1.0);
        let (w, _) = closest_frequency(0.5, 1.4);
        assert!((w - 1.5).abs() < 1e-12);
        let (w, _) = closest_frequency(0.0, 2.8);
        assert!((w - 3.0).abs() < 1e-12);
    }

    #[test]
    fn wrong_coordinate_count_is_an_error() {
        let phi = DMatrix::<f64>::identity(4, 4);
        let eig = floquet_eigen(&phi).unwrap();
        let r = identify_modes(&eig, &[ModalCoordinate::new("1F", 1.0)]);
        assert!(matches!(r, Err(StabilityError::DimensionMismatch { .. })));
    }

    #[test]
    fn non_finite_monodromy_is_an_error() {
        let mut phi = DMatrix::<f64>::identity(2, 2);
        phi[(0, 1)] = f64::INFINITY;
        assert!(matches!(
            floquet_eigen(&phi),
            Err(StabilityError::NonFinite { .. })
        ));
    }
}
