//! The `optimization` job on the paper's uncoupled layup from (15°, 30°, 15°) (PHYSICS.md
//! §11.7 run 3) with the paper's method: records, constraint bookkeeping, the move limit of the
//! first cycle, and validation of the optimization members. One cycle only, at N_t = 6; the
//! full study is examples/optimization_uncoupled.json.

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
    d["optimizer"]["method"] = json!("paper");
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
    assert!(["converged", "stalled", "iteration_limit", "infeasible"]
        .contains(&r["status"].as_str().unwrap()));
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

/// Records the job's iterations; with `stop_after`, refuses the record after that one (the
/// worker died right after storing it: the service resumes from the state stored with it).
#[derive(Default)]
struct Killable {
    records: Vec<(u64, Value, Value)>,
    stop_after: Option<u64>,
}
impl JobObserver for Killable {
    fn on_iteration(&mut self, i: u64, r: &Value, s: &Value) -> Result<(), ObserverError> {
        if self.stop_after.is_some_and(|k| i > k) {
            return Err(ObserverError("killed".into()));
        }
        self.records.push((i, r.clone(), s.clone()));
        Ok(())
    }
    fn on_progress(&mut self, _: f64, _: &str) {}
    fn is_cancelled(&self) -> bool {
        false
    }
}

/// The result without the wall-clock times (the only thing a resumed run cannot repeat).
fn without_clock(mut v: Value) -> Value {
    fn strip(v: &mut Value) {
        match v {
            Value::Object(m) => {
                m.remove("wall_time_s");
                m.values_mut().for_each(strip);
            }
            Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    strip(&mut v);
    v
}

fn sqp_doc(starts: Value) -> Value {
    let mut d: Value =
        serde_json::from_str(include_str!("../examples/optimization_uncoupled.json")).unwrap();
    d["discretization"]["time_elements"] = json!(6);
    d["optimizer"] = json!({"method": "sqp", "max_cycles": 6, "starts": starts, "seed": 7});
    d
}

/// A job killed after any stored iteration and resumed from what was stored (the record, its
/// resume state and the history before it) ends with the result of the uninterrupted run:
/// the full history and the same records, bit for bit but for the wall times. The resume state
/// carries the warm trim, without which the resumed trims would start elsewhere and the
/// records would differ in the last digits. Two starts, cut inside the first, at the boundary
/// and inside the second.
#[test]
fn a_resumed_optimization_equals_the_uninterrupted_one() {
    let doc = sqp_doc(json!(2));
    let mut full = Killable::default();
    let all = without_clock(job::run(&doc, None, &mut full).unwrap());
    let n = full.records.len() as u64;
    assert!(n >= 4, "{n} records");
    let first_start_len = all["starts"][0]["iterations"].as_u64().unwrap();
    for cut in [1, first_start_len - 1, first_start_len + 1] {
        let mut killed = Killable {
            stop_after: Some(cut),
            ..Default::default()
        };
        assert!(job::run(&doc, None, &mut killed).is_err());
        assert_eq!(killed.records.len() as u64, cut + 1);
        let (i, _, state) = killed.records.last().unwrap().clone();
        let history = killed.records.iter().map(|(_, r, _)| r.clone()).collect();
        let mut rest = Killable::default();
        let resumed = job::run(
            &doc,
            Some(job::ResumeFrom {
                iteration: i,
                state,
                history,
            }),
            &mut rest,
        )
        .unwrap();
        let resumed = without_clock(resumed);
        if resumed != all {
            for k in ["starts", "optimum", "optima", "status", "message"] {
                if resumed[k] != all[k] {
                    eprintln!("{k}: {} against {}", resumed[k], all[k]);
                }
            }
        }
        assert_eq!(resumed, all, "resumed after iteration {cut}");
        let tail: Vec<Value> = full.records[(cut + 1) as usize..]
            .iter()
            .map(|(_, r, _)| without_clock(r.clone()))
            .collect();
        let got: Vec<Value> = rest
            .records
            .iter()
            .map(|(_, r, _)| without_clock(r.clone()))
            .collect();
        assert_eq!(got, tail, "the records after {cut}");
    }
}

/// A multi-start run is deterministic for its seed: the same starts (a Latin hypercube of the
/// folded box after the document's own start), the same iterations, the same optima; every
/// record names its start; a different seed gives other starts.
#[test]
fn multi_start_runs_are_deterministic_for_a_seed() {
    let doc = sqp_doc(json!(3));
    let a = without_clock(job::run(&doc, None, &mut Killable::default()).unwrap());
    let b = without_clock(job::run(&doc, None, &mut Killable::default()).unwrap());
    assert_eq!(a, b);
    let starts = a["starts"].as_array().unwrap();
    assert_eq!(starts.len(), 3);
    assert_eq!(
        starts[0]["initial_design"],
        json!({"theta1": 15.0, "theta2": 30.0, "theta3": 15.0})
    );
    for s in starts {
        for v in s["initial_design"].as_object().unwrap().values() {
            let v = v.as_f64().unwrap();
            assert!(
                (0.0..=90.0).contains(&v),
                "the balanced angles search [0, 90]: {v}"
            );
        }
    }
    let mut seen = std::collections::BTreeSet::new();
    for r in a["iterations"].as_array().unwrap() {
        seen.insert(r["start"].as_u64().unwrap());
    }
    assert_eq!(seen.len(), 3, "every start's records are stored");
    // The best start is the optimum, and every optimum lists the starts that found it.
    let best = a["optimum"]["start"].as_u64().unwrap() as usize;
    let best_j = starts[best]["objective"].as_f64().unwrap();
    assert!(starts
        .iter()
        .all(|s| !s["feasible"].as_bool().unwrap() || s["objective"].as_f64().unwrap() >= best_j));
    assert!(!a["optima"].as_array().unwrap().is_empty());
    let mut other = doc.clone();
    other["optimizer"]["seed"] = json!(8);
    let c = without_clock(job::run(&other, None, &mut Killable::default()).unwrap());
    assert_ne!(
        c["starts"][1]["initial_design"],
        a["starts"][1]["initial_design"]
    );
}

/// J is even in a balanced ply angle (as many +θ as −θ plies in every wall): the reason the
/// optimizer searches such a variable over [0, 90] only. Checked on the uncoupled layup to
/// rounding (1e-12 relative: the membrane model sees the multiset of ply angles, and only the
/// order of the floating-point sums differs).
#[test]
fn j_is_even_in_a_balanced_angle() {
    let mut d: Value =
        serde_json::from_str(include_str!("../examples/optimization_uncoupled.json")).unwrap();
    for k in ["design_variables", "constraints", "optimizer"] {
        d.as_object_mut().unwrap().remove(k);
    }
    d["kind"] = json!("analysis");
    d["discretization"]["time_elements"] = json!(6);
    let at = |t1: f64, t2: f64, t3: f64| {
        let mut a = d.clone();
        a["blade"]["spar"]["design_variables"] = json!({"theta1": t1, "theta2": t2, "theta3": t3});
        job::run(&a, None, &mut Killable::default()).unwrap()["objective"]
            .as_f64()
            .unwrap()
    };
    let j = at(25.0, 40.0, 10.0);
    for other in [
        at(-25.0, 40.0, 10.0),
        at(25.0, -40.0, 10.0),
        at(25.0, 40.0, -10.0),
    ] {
        assert!((other - j).abs() <= 1e-12 * j, "{other} against {j}");
    }
}

/// The uncoupled study from the paper's start (15°, 30°, 15°) with the default method and
/// discretization, one start: it used to stop at J = 1.70146e-3 (−50 %) reporting `converged`
/// where the Kuhn–Tucker conditions did not hold (∂J/∂θ₁ = 8.7e-6 per degree, no constraint
/// active). Now it must go on to a Kuhn–Tucker point below 1.6e-3 (scipy's COBYLA from the same
/// start: 1.55487e-3 at (90°, 90°, 12.4°), tools/peer_optimizers.py), feasible to 1e-6.
#[test]
fn the_uncoupled_study_no_longer_stops_short() {
    let mut d: Value =
        serde_json::from_str(include_str!("../examples/optimization_uncoupled.json")).unwrap();
    d["optimizer"]["starts"] = json!(1);
    let r = job::run(&d, None, &mut Killable::default()).unwrap();
    assert_eq!(r["status"], "converged", "{}", r["message"]);
    let kkt = &r["optimum"]["kkt"];
    assert!(kkt["satisfied"].as_bool().unwrap(), "{kkt}");
    let j = r["optimum"]["analysis"]["objective"].as_f64().unwrap();
    assert!(j < 1.6e-3, "J = {j}");
    assert!(r["starts"][0]["max_constraint"].as_f64().unwrap() <= 1e-6);
}
