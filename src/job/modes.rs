//! The `modes` job kind: SI job document → nondimensional blade (§0.5) → rotating modes at the
//! frequency-constraint pitch θ = θ_tw·x (no collective, PHYSICS.md §3.6) → JSON result
//! `{"frequencies": [{"mode", "per_rev", "hz", "energy"}], "shapes": …, "fan_plot": …}`.

use crate::blade::fan::FanSettings;
use crate::blade::modes::ModeSettings;
use crate::blade::{BladeError, BladeModel};
use crate::cancel::CancelFlag;
use crate::json::{num, to_value as explicit};
use crate::spec::blade::{BladeSpec, DiscretizationSpec};
use crate::spec::rotor::{Nondim, RotorSpec};
use crate::spec::{from_value, ValidationErrors};
use serde::Deserialize;
use serde_json::{json, Value};

/// Why a modes job failed: bad input (with JSON Pointer paths) or a numerical failure.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModesJobError {
    #[error("invalid job: {0}")]
    Invalid(#[from] ValidationErrors),
    #[error("blade analysis failed: {0}")]
    Numerical(#[from] BladeError),
    #[error("cancelled")]
    Cancelled,
}

impl From<ModesJobError> for crate::job::JobError {
    fn from(e: ModesJobError) -> Self {
        match e {
            ModesJobError::Invalid(v) => crate::job::JobError::Invalid(v),
            ModesJobError::Numerical(b) => crate::job::JobError::Numerical {
                code: "blade-numerical".into(),
                message: b.to_string(),
                details: json!({}),
            },
            ModesJobError::Cancelled => crate::job::JobError::Cancelled,
        }
    }
}

/// Optional output controls of a modes job.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct OutputSpec {
    /// Number of modes reported (default 8).
    #[serde(default = "default_n_modes")]
    modes: usize,
    /// Span stations for the sampled shapes (default 21).
    #[serde(default = "default_stations")]
    shape_stations: usize,
    /// Fan-plot speeds Ω/Ω_ref (default 0, 0.1, …, 1.2).
    #[serde(default)]
    fan_omega_ratios: Option<Vec<f64>>,
}

fn default_n_modes() -> usize {
    8
}
fn default_stations() -> usize {
    21
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModesJob {
    kind: String,
    rotor: RotorSpec,
    blade: BladeSpec,
    #[serde(default)]
    discretization: DiscretizationSpec,
    #[serde(default)]
    output: Option<OutputSpec>,
}

/// A `modes` job that passed validation: its model and output controls. Building it parses
/// the document and evaluates the section constants, but solves nothing (no assembly, no
/// eigenproblem), so it is cheap enough to run before a job is queued.
pub struct ModesPlan {
    model: BladeModel,
    nd: Nondim,
    out: OutputSpec,
}

/// Validate a `modes` job document and build its model.
pub fn plan(spec: &Value) -> Result<ModesPlan, ValidationErrors> {
    let job: ModesJob = from_value(spec)?;
    if job.kind != "modes" {
        return Err(ValidationErrors::single("/kind", "expected `modes`"));
    }
    let out = job.output.unwrap_or(OutputSpec {
        modes: default_n_modes(),
        shape_stations: default_stations(),
        fan_omega_ratios: None,
    });
    let mut e = ValidationErrors::new();
    if !(1..=MAX_MODES).contains(&out.modes) {
        e.push(
            "/output/modes",
            format!("must be between 1 and {MAX_MODES}"),
        );
    }
    if !(2..=MAX_STATIONS).contains(&out.shape_stations) {
        e.push(
            "/output/shape_stations",
            format!("must be between 2 and {MAX_STATIONS}"),
        );
    }
    if let Some(r) = &out.fan_omega_ratios {
        if r.is_empty()
            || r.len() > MAX_FAN_SPEEDS
            || r.iter().any(|v| !(v.is_finite() && *v >= 0.0))
        {
            e.push(
                "/output/fan_omega_ratios",
                format!("a list of 1 to {MAX_FAN_SPEEDS} non-negative speeds"),
            );
        }
    }
    e.into_result()?;
    let (model, nd) = job.blade.to_model(&job.rotor, &job.discretization)?;
    Ok(ModesPlan { model, nd, out })
}

impl ModesPlan {
    /// Modes reported.
    pub fn n_modes(&self) -> usize {
        self.out.modes
    }
    /// Span stations of the sampled shapes.
    pub fn shape_stations(&self) -> usize {
        self.out.shape_stations
    }
    /// Rotor speeds of the fan plot.
    pub fn fan_speeds(&self) -> usize {
        self.out
            .fan_omega_ratios
            .as_ref()
            .map_or(FanSettings::default().omega_ratios.len(), Vec::len)
    }
    /// Space elements of the blade model.
    pub fn n_elements(&self) -> usize {
        self.model.n_elements()
    }
}

/// Most modes a `modes` job reports.
pub const MAX_MODES: usize = 40;
/// Most span stations of the sampled shapes.
pub const MAX_STATIONS: usize = 201;
/// Most rotor speeds of a fan plot.
pub const MAX_FAN_SPEEDS: usize = 101;

/// Run a `modes` job document (see the module doc for the result layout).
pub fn run_modes_job(spec: &Value) -> Result<Value, ModesJobError> {
    run(plan(spec)?, &CancelFlag::never())
}

/// Run a validated `modes` job; `cancel` is read between the eigenproblems.
pub fn run(plan: ModesPlan, cancel: &CancelFlag) -> Result<Value, ModesJobError> {
    let ModesPlan { model, nd, out } = plan;
    let settings = ModeSettings {
        n_modes: out.modes,
        pitch: 0.0,
        omega_ratio: 1.0,
    };
    let assembled = model.assemble(settings.pitch, settings.omega_ratio)?;
    let n_red = assembled.k.nrows();
    if out.modes > n_red {
        return Err(ValidationErrors::single(
            "/output/modes",
            format!("at most {n_red} modes for this mesh"),
        )
        .into());
    }
    let modes = crate::blade::modes::modes_of(&assembled, settings.n_modes)?;

    let frequencies: Vec<Value> = modes
        .frequencies
        .iter()
        .zip(&modes.labels)
        .zip(&modes.energy)
        .map(|((w, l), e)| {
            json!({"mode": l, "per_rev": num(*w), "hz": num(nd.hz(*w)),
                   "energy": {"u": num(e[0]), "v": num(e[1]), "w": num(e[2]), "phi": num(e[3])}})
        })
        .collect();

    // Shapes sampled along the span, each scaled so its largest |u|, |v|, |w|, |φ| is 1.
    let e = model.root_offset();
    let ns = out.shape_stations;
    let xs: Vec<f64> = (0..ns)
        .map(|i| e + (1.0 - e) * i as f64 / (ns - 1) as f64)
        .collect();
    let fms: Vec<_> = xs
        .iter()
        .map(|&x| model.field_matrix(&assembled, x))
        .collect();
    let mut shapes = Vec::with_capacity(modes.labels.len());
    for (j, label) in modes.labels.iter().enumerate() {
        let phi = modes.shapes.column(j);
        let mut f = [vec![], vec![], vec![], vec![]];
        for fm in &fms {
            let vals = fm * phi;
            f[0].push(vals[0]);
            f[1].push(vals[2]);
            f[2].push(vals[5]);
            f[3].push(vals[8]);
        }
        let amax = f
            .iter()
            .flat_map(|c| c.iter())
            .fold(0.0f64, |a, v| a.max(v.abs()));
        let scale = if amax > 0.0 { 1.0 / amax } else { 1.0 };
        for c in &mut f {
            for v in c.iter_mut() {
                *v *= scale;
            }
        }
        shapes.push(
            json!({"mode": label, "u": explicit(&f[0]), "v": explicit(&f[1]),
                           "w": explicit(&f[2]), "phi": explicit(&f[3])}),
        );
    }

    if cancel.is_raised() {
        return Err(ModesJobError::Cancelled);
    }
    let mut fan_settings = FanSettings {
        n_modes: out.modes.min(n_red),
        ..FanSettings::default()
    };
    if let Some(r) = out.fan_omega_ratios {
        fan_settings.omega_ratios = r;
    }
    let fan = model.fan_plot(&fan_settings)?;
    Ok(json!({
        "frequencies": frequencies,
        "shapes": {"x_over_r": explicit(&xs), "normalization": "max_abs_component_unit", "modes": shapes},
        "fan_plot": {
            "omega_ratio": fan.omega_ratios,
            "branches": fan.branches.iter().map(|b| json!({"mode": b.label, "per_rev_ref": explicit(&b.frequencies)})).collect::<Vec<_>>(),
            "min_mac": explicit(&fan.min_mac),
            "units": "omega / omega_ref against Omega / Omega_ref",
        },
        "settings": {"space_elements": model.n_elements(), "pitch": "twist only (no collective)",
                      "omega_rad_s": nd.omega, "reference_mass_per_length": nd.m0},
    }))
}
