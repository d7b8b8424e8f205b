//! The `analysis` job document: a `modes` job plus the flight condition and model switches
//! (DESIGN.md §3.2; the forward-flight issue's contract), and its conversion to the
//! nondimensional [`Case`](crate::analysis::Case) of the pipeline.
//!
//! ```json
//! {"kind": "analysis",
//!  "rotor": {"blades": 4, "radius": 4.93776, "tip_speed": 198.12, "chord": 0.395, "lock_number": 6.34, …},
//!  "blade": {"spar": {…}, "mass_per_length": 6.4638, "radius_of_gyration": 0.107},
//!  "flight": {"advance_ratio": 0.3, "thrust_coefficient_over_solidity": 0.07,
//!             "fuselage_flat_plate_area_over_disk_area": 0.01},
//!  "aero": {…}, "inflow": {"model": "drees"}, "discretization": {"space_elements": 5, "time_elements": 8}}
//! ```
//!
//! The Lock number is taken as given, or computed from the air density as γ = 3ρacR/m₀ (uniform
//! blade, I_b = m₀R³/3, §0.2). The tip Mach number is ΩR over the speed of sound.

use super::blade::{BladeSpec, DiscretizationSpec};
use super::flight::{AeroSwitches, FlightSpec};
use super::rotor::RotorSpec;
use super::{from_value, ValidationErrors};
use crate::aero::airfoil::AirfoilSettings;
use crate::aero::inflow::InflowModel;
use crate::aero::strip::AeroConstants;
use crate::analysis::{AnalysisSettings, Case};
use crate::spec::rotor::Nondim;
use crate::trim::Vehicle;
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// Default number of time elements. The hub-load convergence study of PHYSICS.md T5.3
/// (tests/analysis_convergence.rs) finds the paper's N_t = 4 off by 71 % in F_z4, N_t = 8 by
/// 1.2 %, N_t = 12 by 0.06 % against N_t = 16 at the paper's design. But N_t = 12 has a
/// spurious eigenvalue of the periodic mesh at 25.9/rev, where the axial mode 1A of the trim
/// basis sits for some layups: near it the 4/rev hub loads get a false resonance, narrow spikes
/// of J (+2.9 % within 0.1° of θ₁ = 28.10° on the uncoupled layup) and failed cold trims
/// (docs/forward_flight.md, "A false resonance of the time mesh"). N_t = 16 has no such
/// eigenvalue between 22.6 and 33/rev and costs the same. Run the paper's value with
/// `time_elements: 4`.
pub const DEFAULT_TIME_ELEMENTS: usize = 16;

/// Largest number of time elements accepted (cost grows linearly; 32 is far past convergence).
pub const MAX_TIME_ELEMENTS: usize = 32;

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AnalysisJob {
    pub kind: String,
    pub rotor: RotorSpec,
    pub blade: BladeSpec,
    pub flight: FlightSpec,
    #[serde(default)]
    pub discretization: DiscretizationSpec,
    #[serde(default)]
    pub aero: AeroSwitches,
    #[serde(default)]
    pub inflow: InflowModel,
    /// Numerical settings (trim and FET tolerances, azimuth samples, mode names).
    #[serde(default)]
    pub settings: Option<AnalysisSettings>,
    /// Report exact sensitivities with respect to the design variables.
    #[serde(default)]
    pub sensitivities: bool,
}

/// The sizes that drive an analysis's cost ([`crate::job::cost`]).
pub fn analysis_size(job: &AnalysisJob, case: &Case) -> crate::job::cost::AnalysisSize {
    let s = &case.settings;
    let design_variables = job
        .blade
        .spar
        .as_ref()
        .and_then(|s| s.get("design_variables"))
        .and_then(Value::as_object)
        .map_or(0, |m| m.len());
    crate::job::cost::AnalysisSize {
        n_elements: case.blade.n_elements(),
        time_elements: s.fet.time_elements,
        gauss_points: s.fet.gauss_points,
        span_points_per_element: s.span_points_per_element,
        trim_modes: s.trim_modes.len(),
        stability_modes: s.stability_modes.len(),
        floquet_steps: s.floquet.steps_per_period,
        azimuth_samples: s.azimuth_samples,
        sensitivity_variables: if job.sensitivities {
            design_variables
        } else {
            0
        },
    }
}

/// Largest values of the numerical settings (far past convergence; they bound a job's cost).
pub const MAX_MODES_COMPUTED: usize = 60;
pub const MAX_SPAN_POINTS: usize = 32;
pub const MAX_AZIMUTH_SAMPLES: usize = 4096;
pub const MAX_FLOQUET_STEPS: usize = crate::stability::MAX_STEPS_PER_PERIOD;
pub const MAX_NAMED_MODES: usize = 24;

/// Range checks of the numerical settings that no stage checks itself.
fn check_settings(s: &AnalysisSettings, blades: usize, e: &mut ValidationErrors) {
    let within = |v: usize, lo: usize, hi: usize| (lo..=hi).contains(&v);
    if !within(s.modes_computed, 1, MAX_MODES_COMPUTED) {
        e.push(
            "/settings/modes_computed",
            format!("must be between 1 and {MAX_MODES_COMPUTED}"),
        );
    }
    if !within(s.span_points_per_element, 1, MAX_SPAN_POINTS) {
        e.push(
            "/settings/span_points_per_element",
            format!("must be between 1 and {MAX_SPAN_POINTS}"),
        );
    }
    let nb = blades.max(1);
    // The hub transformation needs whole revolutions of every blade and more than 2·N_b
    // fixed-frame samples ([`crate::loads::hub::hub_harmonics`]).
    if !within(s.azimuth_samples, 1, MAX_AZIMUTH_SAMPLES)
        || s.azimuth_samples % nb != 0
        || s.azimuth_samples <= 2 * nb
    {
        e.push(
            "/settings/azimuth_samples",
            format!(
                "must be a multiple of the {nb} blades, above {} and at most {MAX_AZIMUTH_SAMPLES}",
                2 * nb
            ),
        );
    }
    if !within(s.floquet.steps_per_period, 1, MAX_FLOQUET_STEPS) {
        e.push(
            "/settings/floquet/steps_per_period",
            format!("must be between 1 and {MAX_FLOQUET_STEPS}"),
        );
    }
    if !within(s.floquet.max_steps_per_period, 1, MAX_FLOQUET_STEPS) {
        e.push(
            "/settings/floquet/max_steps_per_period",
            format!("must be between 1 and {MAX_FLOQUET_STEPS}"),
        );
    }
    for (field, list) in [
        ("trim_modes", &s.trim_modes),
        ("stability_modes", &s.stability_modes),
    ] {
        if list.is_empty() || list.len() > MAX_NAMED_MODES {
            e.push(
                format!("/settings/{field}"),
                format!("name 1 to {MAX_NAMED_MODES} modes"),
            );
        }
    }
}

/// Parse and validate an analysis job and build its case (with the SI → nondimensional scales).
pub fn case_from_job(spec: &Value) -> Result<(AnalysisJob, Case, Nondim), ValidationErrors> {
    let job: AnalysisJob = from_value(spec)?;
    let mut e = ValidationErrors::new();
    if job.kind != "analysis" {
        e.push("/kind", "expected `analysis`");
    }
    if let Err(v) = job.flight.validate() {
        e.extend(v);
    }
    if let Err(v) = job.rotor.validate() {
        e.extend(v.prefixed("/rotor"));
    }
    if job.rotor.chord.is_none() {
        e.push(
            "/rotor/chord",
            "the forward-flight analysis needs the blade chord (m)",
        );
    }
    if job.rotor.lock_number.is_none() && job.rotor.air_density.is_none() {
        e.push("/rotor/lock_number", "give `lock_number` or `air_density`");
    }
    if job.blade.cg_offset != 0.0 {
        e.push(
            "/blade/cg_offset",
            "the forward-flight analysis assumes the mass centre on the elastic axis (e_g = 0, §11.2)",
        );
    }
    let nt = job
        .discretization
        .time_elements
        .unwrap_or(DEFAULT_TIME_ELEMENTS);
    if !(2..=MAX_TIME_ELEMENTS).contains(&nt) {
        e.push(
            "/discretization/time_elements",
            format!("must be between 2 and {MAX_TIME_ELEMENTS}"),
        );
    }
    e.into_result()?;
    let (blade, nd) = job.blade.to_model(&job.rotor, &job.discretization)?;
    let r = &job.rotor;
    let radius = r.radius;
    let chord = r.chord.unwrap_or(0.0);
    let cbar = chord / radius;
    let a = r.airfoil.cl_alpha;
    let lock = match (r.lock_number, r.air_density) {
        (Some(g), _) => g,
        (None, Some(rho)) => 3.0 * rho * a * chord * radius / nd.m0,
        (None, None) => 0.0, // rejected above
    };
    let solidity = r
        .solidity
        .unwrap_or(r.blades as f64 * chord / (std::f64::consts::PI * radius));
    let tip_speed = nd.omega * radius;
    let sw = &job.aero;
    let airfoil = AirfoilSettings {
        cl_alpha: a,
        cd0: r.airfoil.cd0,
        cd1: r.airfoil.cd1,
        cd2: r.airfoil.cd2,
        cm0: r.airfoil.cm0,
        alpha_break_deg: sw.alpha_break_deg,
        lift_law: sw.lift_law,
        compressibility: sw.compressibility,
        reverse_flow: sw.reverse_flow,
        noncirculatory: sw.noncirculatory,
        tip_mach: tip_speed / r.speed_of_sound,
    };
    airfoil.validate().map_err(|v| v.prefixed("/aero"))?;
    let aero = AeroConstants::new(lock, cbar);
    aero.validate().map_err(|v| v.prefixed("/rotor"))?;
    let f = &job.flight;
    let vehicle = Vehicle {
        weight_coefficient: f.thrust_coefficient_over_solidity * solidity,
        flat_plate_area_ratio: f.fuselage_flat_plate_area_over_disk_area,
        hub_height: f.hub_height_over_radius,
        cg_aft: f.cg_aft_over_radius,
        advance_ratio: f.advance_ratio,
        lock_number: lock,
        lift_slope: a,
        chord_over_radius: cbar,
    };
    let mut settings = job.settings.clone().unwrap_or_default();
    settings.fet.time_elements = nt;
    let mut e = ValidationErrors::new();
    check_settings(&settings, r.blades as usize, &mut e);
    e.into_result()?;
    if let Err(crate::response::FetError::InvalidSettings { field, reason }) =
        settings.fet.validate()
    {
        return Err(ValidationErrors::single(
            format!("/settings/fet/{field}"),
            reason,
        ));
    }
    if let Err(crate::trim::InvalidTrimSetting { field, reason }) = settings.trim.validate() {
        return Err(ValidationErrors::single(
            format!("/settings/trim/{field}"),
            reason,
        ));
    }
    if let Some(n) = job.discretization.trim_modes {
        if n == 0 || n > settings.trim_modes.len() {
            return Err(ValidationErrors::single(
                "/discretization/trim_modes",
                format!(
                    "must be between 1 and {} (the named modes of settings.trim_modes)",
                    settings.trim_modes.len()
                ),
            ));
        }
        settings.trim_modes.truncate(n);
    }
    let case = Case {
        blade,
        n_blades: r.blades as usize,
        solidity,
        aero,
        airfoil,
        inflow: job.inflow,
        vehicle,
        settings,
        cancel: crate::cancel::CancelFlag::never(),
    };
    Ok((job, case, nd))
}
