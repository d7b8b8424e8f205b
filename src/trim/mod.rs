//! Coupled propulsive trim (PHYSICS.md §7): collective, cyclics and shaft tilts solved together
//! with the periodic blade response so that the rotor balances weight and fuselage drag and its
//! steady hub moments vanish about the CG.
//!
//! - [`equilibrium`]: the five equilibrium residuals and the frames.
//! - [`newton`]: the bounded modified-Newton iteration with typed failures (nested method).
//! - [`coupled`]: the response and the trim iterated together (default method).

pub mod coupled;
pub mod equilibrium;
pub mod newton;

pub use equilibrium::{residual, TrimVariables, Vehicle};
pub use newton::{
    solve, solve_with_jacobian, InvalidTrimSetting, TrimError, TrimInfo, TrimMethod, TrimSettings,
};
