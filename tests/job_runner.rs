//! The job runner shared by the CLI and the service workers (src/job.rs): section and sweep
//! jobs, presets, resume without gaps or duplicates, cancellation, and validation paths.

use rotoropt::job::{self, JobError, JobObserver, ObserverError, ResumeFrom};
use serde_json::{json, Value};

#[derive(Default)]
struct Recorder {
    iterations: Vec<(u64, Value, Value)>,
    cancel_after: Option<usize>,
}

impl JobObserver for Recorder {
    fn on_iteration(&mut self, i: u64, record: &Value, state: &Value) -> Result<(), ObserverError> {
        self.iterations.push((i, record.clone(), state.clone()));
        Ok(())
    }
    fn on_progress(&mut self, _: f64, _: &str) {}
    fn is_cancelled(&self) -> bool {
        self.cancel_after
            .is_some_and(|n| self.iterations.len() >= n)
    }
}

fn sweep_job() -> Value {
    json!({"preset": "baseline-b", "kind": "sweep", "of": "section",
           "sweep": {"variable": "theta1", "values": [0.0, 15.0, 30.0, 45.0, 60.0]}})
}

#[test]
fn section_job_prints_the_contract_keys() {
    let r = job::run(
        &json!({"preset": "baseline-a", "derivatives": false}),
        None,
        &mut Recorder::default(),
    )
    .unwrap();
    for k in [
        "EA",
        "GJ",
        "EIy",
        "EIz",
        "GAy",
        "GAz",
        "K12",
        "K13",
        "K14",
        "K25",
        "K36",
        "K45",
        "K46",
        "stiffness_matrix",
        "mass_per_length",
    ] {
        assert!(r.get(k).is_some(), "missing {k}");
    }
    // Baseline A is balanced: no elastic coupling (PHYSICS.md §11.3), exactly.
    assert_eq!(r["K45"].as_f64(), Some(0.0));
    assert!(r.get("derivatives").is_none());
}

#[test]
fn sweep_stores_one_record_per_point_and_resumes_without_gap_or_duplicate() {
    let mut full = Recorder::default();
    let all = job::run(&sweep_job(), None, &mut full).unwrap();
    assert_eq!(full.iterations.len(), 5);
    assert_eq!(all["points"].as_array().unwrap().len(), 5);
    for (k, (i, rec, state)) in full.iterations.iter().enumerate() {
        assert_eq!(*i as usize, k);
        assert_eq!(rec["iteration"], k);
        assert_eq!(state["next_index"], k + 1);
    }
    // GJ grows from θ1 = 0 to 45° as the ±θ plies carry shear (paper Fig. 2 trend).
    let gj = |k: usize| all["points"][k]["result"]["GJ"].as_f64().unwrap();
    assert!(gj(3) > gj(0));

    let mut resumed = Recorder::default();
    let r = job::run(
        &sweep_job(),
        Some(ResumeFrom {
            iteration: 2,
            state: json!({"next_index": 3}),
            history: vec![],
        }),
        &mut resumed,
    )
    .unwrap();
    let idx: Vec<u64> = resumed.iterations.iter().map(|(i, _, _)| *i).collect();
    assert_eq!(idx, [3, 4]);
    assert_eq!(
        r, all,
        "a resumed sweep gives the same result as an uninterrupted one"
    );
    assert_eq!(resumed.iterations[0].1, full.iterations[3].1);
}

#[test]
fn cancellation_stops_between_iterations() {
    let mut obs = Recorder {
        cancel_after: Some(2),
        ..Default::default()
    };
    match job::run(&sweep_job(), None, &mut obs) {
        Err(JobError::Cancelled) => assert_eq!(obs.iterations.len(), 2),
        other => panic!("expected cancellation, got {other:?}"),
    }
}

#[test]
fn validation_errors_name_json_paths() {
    let path_of = |doc: Value| -> String {
        match job::validate(&doc) {
            Err(e) => e.errors[0].path.clone(),
            Ok(_) => panic!("accepted {doc}"),
        }
    };
    assert_eq!(path_of(json!({"kind": "nope"})), "/kind");
    assert_eq!(path_of(json!({})), "/kind");
    assert_eq!(
        path_of(json!({"preset": "baseline-a", "spar": {"ply_thickness": -1.0}})),
        "/spar/ply_thickness"
    );
    assert_eq!(
        path_of(json!({"preset": "baseline-a", "extra": 1})),
        "/extra"
    );
    assert_eq!(
        path_of(json!({"preset": "baseline-b", "kind": "sweep", "of": "section"})),
        "/sweep"
    );
    // A variable the layup does not declare would give a silently constant sweep.
    assert_eq!(
        path_of(
            json!({"preset": "baseline-b", "kind": "sweep", "of": "section",
                       "sweep": {"variable": "theta9", "values": [1.0]}})
        ),
        "/sweep/variable"
    );
    assert_eq!(
        path_of(
            json!({"preset": "baseline-b", "kind": "sweep", "of": "section",
                       "sweep": {"variable": "theta1", "values": []}})
        ),
        "/sweep/values"
    );
    assert_eq!(
        path_of(
            json!({"preset": "baseline-b", "kind": "sweep", "of": "optimization",
                              "sweep": {"variable": "theta1", "values": [1.0]}})
        ),
        "/of"
    );
}

#[test]
fn every_preset_runs() {
    for name in rotoropt::spec::presets::names() {
        let r = job::run(&json!({"preset": name}), None, &mut Recorder::default());
        assert!(r.is_ok(), "{name}: {r:?}");
    }
}

/// The modes contract of the blade issue: ascending frequencies with mode names, per rev and Hz.
#[test]
fn modes_job_contract_and_spar_blade() {
    let doc: Value = serde_json::from_str(include_str!("../examples/modes_paper.json")).unwrap();
    let r = job::run(&doc, None, &mut Recorder::default()).unwrap();
    let f = r["frequencies"].as_array().unwrap();
    assert!(f.len() >= 6);
    let per_rev: Vec<f64> = f.iter().map(|m| m["per_rev"].as_f64().unwrap()).collect();
    assert!(per_rev.windows(2).all(|w| w[0] <= w[1]), "{per_rev:?}");
    // Hz = per_rev · Ω/2π with Ω = 198.12/4.93776 rad/s (unit conversion, 1e-12).
    let omega = 198.12 / 4.93776;
    let hz = f[0]["hz"].as_f64().unwrap();
    assert!((hz - per_rev[0] * omega / (2.0 * std::f64::consts::PI)).abs() < 1e-9 * hz);
    assert_eq!(
        f[0]["mode"], "1L",
        "a soft in-plane blade's lowest mode is the first lag mode"
    );

    // The same blade given by its spar (baseline A preset) runs the section stage first.
    let spar = rotoropt::spec::presets::get("baseline-a").unwrap()["spar"].clone();
    let mut doc2 = doc.clone();
    doc2["blade"] = json!({"spar": spar, "mass_per_length": 6.4638, "radius_of_gyration": 0.109});
    let r2 = job::run(&doc2, None, &mut Recorder::default()).unwrap();
    assert_eq!(r2["frequencies"][0]["mode"], "1L");
    // A bad spar field is reported under the blade's path.
    doc2["blade"]["spar"]["ply_thickness"] = json!(-1.0);
    let e = job::validate(&doc2).unwrap_err();
    assert_eq!(e.errors[0].path, "/blade/spar/ply_thickness");
}
