//! Rotating composite blade: 19-DOF shear-flexible beam finite elements, natural modes and the
//! fan plot (PHYSICS.md §3; the Ganguli & Chopra 1995 structural model).
//!
//! * [`element`] — the 19-DOF element: `K_e = ∫ Bᵀ K_sec B dx` with the full 6×6 section matrix
//!   (§3.1–§3.2), Option B centrifugal terms (§3.3), mass (§3.4), Coriolis G.
//! * [`model`] — [`BladeModel`]: nondimensional elements (§0.2), quadrature, field recovery.
//! * [`assembly`] — clamped root with the rotated master–slave condition (§3.5), static
//!   condensation of the shear DOFs → [`Assembled`].
//! * [`moderate`] — pitch-free strains and slope integrals for the moderate-deflection terms of
//!   the response (§3.7).
//! * [`modes`] — `K φ = ω² M φ` (§3.6), labels by kinetic-energy fractions.
//! * [`fan`] — fan plot with MAC tracking (§3.6).
//! * [`derivatives`] — exact dω/dK_sec (§9.2).

pub mod assembly;
pub mod derivatives;
pub mod element;
pub mod error;
pub mod fan;
pub mod model;
pub mod moderate;
pub mod modes;
pub mod tangent;

pub use assembly::Assembled;
pub use derivatives::{FrequencyDerivatives, StiffnessDerivative};
pub use element::SectionProps;
pub use error::BladeError;
pub use fan::{FanBranch, FanPlot, FanSettings};
pub use model::{BladeElement, BladeModel, MAX_ELEMENTS};
pub use modes::{ModeSettings, Modes};
pub use tangent::{mode_tangents, ReducedTangent};
