//! Blade root loads by force summation (PHYSICS.md §6.1).
//!
//! The blade is in dynamic equilibrium under its aerodynamic loads, its d'Alembert inertial loads
//! and the root reaction, so the load it applies to the hub is the integral of the first two:
//!
//! ```text
//! F^R(ψ) = ∫ [p_A − m a_cg] dx,    M^R(ψ) = ∫ {(r − r_root) × (p_A − m a_cg) + (q_A + q_I) e_x} dx
//! a_cg = (ü − 2v̇ − (x + u),  v̈ + 2u̇ − v,  ẅ)          (frame R, Ω = 1, e_g = 0)
//! q_I  = −m k_m² θ̈₁ − ½ m (k_m2² − k_m1²) sin2θ₁         (section inertia and propeller moment)
//! ```
//!
//! with r = (x + u, v, w) the deformed elastic-axis position (the large centrifugal force acting
//! through the flap and lag deflections gives the important moment terms), and then moved to the
//! hub centre: M_hub = (M_x, M_y − e F_z, M_z + e F_y). The accelerations come from the modal
//! equation of motion p̈ = M̄⁻¹F (the default route of §5.3), never from the second derivative of
//! the time-element polynomials. The apparent-mass part of the aerodynamic loads, which the modal
//! equations carry in M̄, is added back here from ẅ and φ̈. With the moderate-deflection model
//! (§3.7) u is the total axial displacement u_e + u_fs, u_fs = −½ pᵀA p, in both the position
//! and the acceleration (its rate carries the flap–lag Coriolis load −2m u̇_fs).

use super::hub::RootLoads;
use crate::aero::strip::apparent_mass;
use crate::response::rotor::{field_rows, row, PointSample, RotorSystem};
use crate::scalar::Scalar;
use nalgebra::DVector;

/// Root loads of the reference blade at azimuth ψ from its modal state (p, ṗ, p̈), about the hub
/// centre, for a blade root at radius `root_offset`.
pub fn root_loads(
    system: &RotorSystem<'_>,
    psi: f64,
    p: &DVector<f64>,
    pdot: &DVector<f64>,
    pddot: &DVector<f64>,
    root_offset: f64,
) -> RootLoads {
    let (force, moment) = root_loads_generic(system, psi, p, pdot, pddot, root_offset);
    RootLoads { force, moment }
}

/// [`root_loads`] in the generic scalar: (force, moment) in frame R about the hub centre.
pub fn root_loads_generic<T: Scalar>(
    system: &RotorSystem<'_, T>,
    psi: f64,
    p: &DVector<T>,
    pdot: &DVector<T>,
    pddot: &DVector<T>,
    root_offset: f64,
) -> ([T; 3], [T; 3]) {
    let samples: Vec<PointSample<T>> = system
        .model
        .points
        .iter()
        .map(|pt| system.point_sample(pt, psi, p, pdot))
        .collect();
    root_loads_with_aero(system, psi, pddot, &samples, root_offset)
}

/// [`root_loads_generic`] with the field values, rates and aerodynamic loads at the span points
/// already evaluated at this state (by [`RotorSystem::force_value_with_aero`], which p̈ needs
/// anyway): `samples[k]` belongs to `system.model.points[k]`.
pub fn root_loads_with_aero<T: Scalar>(
    system: &RotorSystem<'_, T>,
    psi: f64,
    pddot: &DVector<T>,
    samples: &[PointSample<T>],
    root_offset: f64,
) -> ([T; 3], [T; 3]) {
    let model = system.model;
    let flight = system.flight;
    let am = apparent_mass(&flight.airfoil, &flight.aero);
    let (tc, _, tc_ddot) = flight.control_pitch(psi);
    let mut force = [T::zero(); 3];
    let mut moment = [T::zero(); 3];
    for (pt, sample) in model.points.iter().zip(samples) {
        let (y, yd, a) = (&sample.y, &sample.ydot, &sample.aero);
        let (u, v, w, phi) = (y[row::U], y[row::V], y[row::W], y[row::PHI]);
        let (ud, vd) = (yd[row::U], yd[row::V]);
        // Only the four rows the summation reads (the values of those rows of S p̈).
        let [udd, vdd, wdd, phidd] =
            field_rows(&pt.shapes, pddot, [row::U, row::V, row::W, row::PHI]);
        // Aerodynamic loads including the apparent mass carried by M̄.
        let pz_aero = a[2] - (wdd * am.m_ww + phidd * am.m_wt);
        let q_aero = a[3] - (wdd * am.m_tw + phidd * am.m_tt);
        let m = pt.mass;
        let x = pt.x;
        // The total axial displacement u_e + u_fs of the moderate-deflection model (§3.3).
        let (u, ud, udd) = match &sample.foreshortening {
            Some(fs) => (u + fs.u, ud + fs.u_dot, udd + fs.u_ddot(pddot)),
            None => (u, ud, udd),
        };
        let acc = [udd - vd * 2.0 - (u + x), vdd + ud * 2.0 - v, wdd];
        let f = [a[0] - acc[0] * m, a[1] - acc[1] * m, pz_aero - acc[2] * m];
        let theta1 = tc + pt.builtin_pitch + phi;
        let q_inertia =
            -(tc_ddot + phidd) * (m * pt.km_sq) - (theta1 * 2.0).sin() * (0.5 * m * pt.km_diff);
        let arm = [u + (x - root_offset), v, w];
        let wt = pt.weight;
        for k in 0..3 {
            force[k] += f[k] * wt;
        }
        moment[0] += (arm[1] * f[2] - arm[2] * f[1] + q_aero + q_inertia) * wt;
        moment[1] += (arm[2] * f[0] - arm[0] * f[2]) * wt;
        moment[2] += (arm[0] * f[1] - arm[1] * f[0]) * wt;
    }
    // About the hub centre.
    moment[1] -= force[2] * root_offset;
    moment[2] += force[1] * root_offset;
    (force, moment)
}
