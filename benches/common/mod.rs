//! Shared set-up of the benches: the paper's case as an `analysis` job.

use serde_json::{json, Value};

/// examples/optimization_uncoupled.json as an `analysis` job (Table 1 rotor, μ = 0.3,
/// C_T/σ = 0.07) with the spar's ply angles (θ₁, θ₂, θ₃) in degrees.
pub fn analysis_job(theta: [f64; 3]) -> Value {
    let mut v: Value =
        serde_json::from_str(include_str!("../../examples/optimization_uncoupled.json")).unwrap();
    let o = v.as_object_mut().unwrap();
    for k in ["design_variables", "constraints", "optimizer"] {
        o.remove(k);
    }
    o.insert("kind".into(), json!("analysis"));
    for (n, t) in ["theta1", "theta2", "theta3"].iter().zip(theta) {
        v["blade"]["spar"]["design_variables"][n] = json!(t);
    }
    v
}
