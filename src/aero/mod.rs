//! Aerodynamics: quasi-steady strip theory in forward flight (PHYSICS.md §4).
//!
//! * [`airfoil`]: C_l = a f(α_e)/β_PG, C_d = C_d0 + d₁|α_e| + d₂α_e², reverse-flow branch (§4.2);
//! * [`inflow`]: Glauert momentum inflow and the Drees distribution (§4.4);
//! * [`strip`]: section loads per unit length at the elastic axis in frame R, with
//!   noncirculatory terms and the constant apparent mass (§4.1–§4.3);
//! * [`strip_tangent`]: the same loads with their exact gradients over the local blade state,
//!   chained by hand through the few intermediates each step depends on.
//!
//! Everything is nondimensional (§0.2) and, in [`strip`], generic over
//! `T: num_dual::DualNum<Primitive = f64> + Copy` so that callers obtain exact tangents with dual numbers.
//! The module depends on no other stage.

pub mod airfoil;
pub mod inflow;
pub mod strip;
pub mod strip_tangent;

pub use airfoil::{AirfoilSettings, Coefficients, LiftLaw};
pub use inflow::{
    drees_coefficients, glauert_inflow, GlauertInflow, InflowError, InflowField, InflowModel,
};
pub use strip::{
    apparent_mass, circulatory_loads, linearized_loads, section_loads, velocities, AeroConstants,
    ApparentMass, DFrameLoads, FlightState, SectionKinematics, SectionLoads, Velocities,
};
