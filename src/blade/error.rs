//! Typed failures of the blade stage (bad model input, numerical breakdown). Never a panic.

/// What went wrong in the blade stage.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BladeError {
    /// A model input is out of range; `field` names it (e.g. `elements/2/stiffness`).
    #[error("{field}: {message}")]
    InvalidInput { field: String, message: String },
    /// A matrix that must be symmetric positive definite is not (e.g. the condensed shear block
    /// or the reduced mass matrix).
    #[error("{what} is not positive definite")]
    NotPositiveDefinite { what: String },
    /// The eigen solver did not converge.
    #[error("eigen solver failed: {0}")]
    Eigen(String),
    /// A mode with ω² ≤ 0: a rigid-body mode or a divergence (the blade is not a stable
    /// cantilever at this speed).
    #[error("mode {index} has omega^2 = {omega_squared:e} <= 0")]
    NonPositiveEigenvalue { index: usize, omega_squared: f64 },
    /// A mode whose frequency is (numerically) repeated has no shape derivative.
    #[error("mode {index} has a repeated frequency: its shape derivative does not exist")]
    RepeatedEigenvalue { index: usize },
}

impl BladeError {
    pub fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        BladeError::InvalidInput {
            field: field.into(),
            message: message.into(),
        }
    }
}
