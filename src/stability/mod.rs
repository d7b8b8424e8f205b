//! Floquet stability of linear periodic systems (PHYSICS.md §8, §9.4, §10.2, §11.4).
//!
//! For ż = A(ψ) z with A(ψ + 2π) = A(ψ) (ψ the nondimensional azimuth, period T = 2π):
//!
//! 1. [`transition`]: the monodromy matrix Φ(2π) from Φ̇ = A(ψ)Φ, Φ(0) = I, by classical RK4
//!    (§8.2), optionally with dΦ/dD_k from d/dψ(dΦ_k) = A dΦ_k + (∂A/∂D_k) Φ on the same stages
//!    (§9.4).
//! 2. [`exponents`]: the multipliers Λ_k = eig Φ(2π), the exponents σ_k = ln|Λ_k|/(2π), the
//!    frequency arg(Λ_k)/(2π) + n with n fixed from the eigenvector's modal content, and
//!    ζ_k = −σ_k/√(σ_k² + ω_k²) (§8.3).
//! 3. [`sensitivity`]: dΛ_k = l_kᴴ dΦ r_k/(l_kᴴ r_k) and dσ_k = Re(dΛ_k/Λ_k)/(2π) (§9.4).
//! 4. [`constraint`]: the stability constraint readings of §10.2 and §11.4.
//!
//! The module knows nothing about the rotor: the aeroelastic linearization about the trim is a
//! [`PeriodicSystem`] supplied by the caller.

pub mod constraint;
pub mod error;
pub mod exponents;
pub mod sensitivity;
pub mod transition;

pub use constraint::{evaluate_constraint, DampingMargin, StabilityConstraint};
pub use error::StabilityError;
pub use exponents::{
    floquet_eigen, identify_modes, FloquetEigen, FloquetMode, ModalCoordinate, UNIDENTIFIED,
};
pub use sensitivity::{mode_sensitivities, multiplier_derivative, ModeSensitivity};
pub use transition::{
    monodromy, monodromy_with_sensitivities, FnSystem, FnSystemSensitivity, Monodromy,
    MonodromySensitivity, PeriodicSystem, PeriodicSystemSensitivity, TransitionSettings,
    MAX_STEPS_PER_PERIOD,
};

use std::f64::consts::PI;

/// The period of every system handled here: one rotor revolution in nondimensional time ψ.
pub const PERIOD: f64 = 2.0 * PI;

/// One Floquet analysis: monodromy, eigen-analysis and identified modes.
///
/// Convenience wrapper around [`monodromy`], [`floquet_eigen`] and [`identify_modes`].
pub fn analyze<S: PeriodicSystem + Send + ?Sized>(
    system: &mut S,
    coordinates: &[ModalCoordinate],
    settings: &TransitionSettings,
) -> Result<Vec<FloquetMode>, StabilityError> {
    let m = monodromy(system, settings)?;
    let eig = floquet_eigen(&m.phi)?;
    identify_modes(&eig, coordinates)
}
