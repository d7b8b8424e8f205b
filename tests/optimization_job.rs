//! The `optimization` job on the paper's uncoupled layup from (15°, 30°, 15°) (PHYSICS.md
//! §11.7 run 3): records, constraint bookkeeping, the move limit of the first cycle, and
//! validation of the optimization members. One cycle only, at N_t = 6; the full study is
//! examples/optimization_uncoupled.json.

use rotoropt::job::{self, JobObserver, ObserverError};
use serde_json::{json, Value};

#[derive(Default)]
struct Recorder {
    records: Vec<(u64, Value, Value)>,
}
impl JobObserver for Recorder {
    fn on_iteration(&mut self, i: u64, r: &Value, s: &Value) -> Result<(), ObserverError> {
        self.records.push((i, r.clone(), s.clone()));
        Ok(())
    }
    fn on_progress(&mut self, _: f64, _: &str) {}
    fn is_cancelled(&self) -> bool {
        false
    }
}

fn job_doc() -> Value {
    let mut d: Value =
        serde_json::from_str(include_str!("../examples/optimization_uncoupled.json")).unwrap();
    d["discretization"]["time_elements"] = json!(6);
    d["optimizer"]["max_cycles"] = json!(1);
    d
}

#[test]
fn one_cycle_of_the_uncoupled_study() {
    let mut rec = Recorder::default();
    let r = job::run(&job_doc(), None, &mut rec).unwrap();
    assert!(rec.records.len() >= 2, "start record plus one cycle");
    let start = &rec.records[0].1;
    // The paper's start is feasible (PHYSICS.md §11.5): every g ≤ 0.
    assert!(start["max_constraint"].as_f64().unwrap() <= 0.0, "{start}");
    for k in [
        "1L_lower",
        "1L_upper",
        "1F_lower",
        "1F_upper",
        "1T_lower",
        "1T_upper",
        "1L_damping",
    ] {
        assert!(start["constraints"].get(k).is_some(), "missing {k}");
    }
    // First cycle: move limit Δ₁ = 15° (the paper's schedule), halved once per rejected trial
    // (the project's safeguard, §10.3 step 5); the step stays within it.
    let c1 = &rec.records[1].1;
    let delta = 15.0 * 0.5f64.powi(c1["halvings"].as_i64().unwrap() as i32);
    assert!(
        (c1["move_limit"].as_f64().unwrap() - delta).abs() < 1e-12,
        "{c1}"
    );
    for v in ["theta1", "theta2", "theta3"] {
        assert!(c1["step"][v].as_f64().unwrap().abs() <= delta + 1e-9);
    }
    // An accepted cycle from a feasible design lowers J (acceptance rule, §10.3 step 5).
    if c1["accepted"].as_bool() == Some(true) {
        assert!(c1["objective"].as_f64().unwrap() < start["objective"].as_f64().unwrap());
    }
    assert!(r["optimum"]["analysis"]["objective"].as_f64().is_some());
    assert!(["converged", "iteration_limit", "infeasible"].contains(&r["status"].as_str().unwrap()));
    // Exact gradients: the lag-damping constraint far from active (g ≈ −0.93 < −0.5, the default
    // threshold) is modeled as constant over the cycle, and the record says so; the frequency
    // constraints always carry their exact gradients.
    let constant = start["gradients_modeled_constant"].as_array().unwrap();
    assert_eq!(constant, &vec![json!("1L_damping")], "{start}");
    assert!(
        start["constraint_gradients"]["1T_lower"]["theta2"]
            .as_f64()
            .unwrap()
            .abs()
            > 0.0
    );
    assert_eq!(
        r["iterations"][0]["gradients_modeled_constant"],
        start["gradients_modeled_constant"]
    );
    // Every stored record carries a resume state.
    assert!(rec.records.iter().all(|(_, _, s)| s.is_object()));
}

#[test]
fn optimization_members_are_validated_with_paths() {
    let path = |d: Value| job::validate(&d).unwrap_err().errors[0].path.clone();
    let mut d = job_doc();
    d["design_variables"]["theta9"] = json!({"lower": 0, "upper": 10});
    assert_eq!(path(d), "/design_variables/theta9");
    let mut d = job_doc();
    d["design_variables"]["theta1"] = json!({"lower": 20, "upper": 30});
    assert_eq!(path(d), "/design_variables/theta1");
    let mut d = job_doc();
    d["optimizer"]["fd_step_deg"] = json!(0.0);
    assert_eq!(path(d), "/optimizer/fd_step_deg");
    let mut d = job_doc();
    d["constraints"]["frequencies"]["1L"] = json!([0.8, 0.6]);
    assert_eq!(path(d), "/constraints/frequencies/1L");
    let mut d = job_doc();
    d["optimizer"]["colour"] = json!(1);
    assert_eq!(path(d), "/optimizer/colour");
    assert!(job::validate(&job_doc()).is_ok());
}
