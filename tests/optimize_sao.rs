//! Sequential approximate optimization with move limits (PHYSICS.md §10.3) and the observer,
//! cancel and resume contract (DESIGN.md §1, §3.6).

use rotoropt::optimize::record::RecordStatus;
use rotoropt::optimize::{
    move_limit, resume, run, DesignSpace, Evaluation, IterationRecord, NoObserver, ObserverStop,
    OptimizerState, Problem, ProblemError, RunOptions, SaoSettings, Termination,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// T10.3: Δ_i = 15°·0.9^(i−1) gives Δ1 = 15°, Δ2 = 13.5°, Δ5 = 9.84°, Δ10 = 5.81° (PHYSICS.md
/// §10.6, printed to two decimals: tolerance 0.005°).
#[test]
fn move_limit_schedule_t10_3() {
    for (i, d) in [(1, 15.0), (2, 13.5), (5, 9.84), (10, 5.81)] {
        let v = move_limit(i, 15.0, 0.9);
        assert!((v - d).abs() < 0.005, "Δ{i} = {v}");
    }
}

/// Ply-angle-like test problem (variables in degrees): minimize J = (x1² + 2·x2²)/100 subject
/// to g = 1 − x1·x2/400 ≤ 0, side constraints ±90°. Closed-form KKT point (Lagrange:
/// 2x1 = λx2, 4x2 = λx1, x1x2 = 400): x* = (20·2^¼, 20·2^−¼) = (23.784°, 16.818°),
/// J* = 8√2 = 11.3137. The start (5°, 5°) has J = 0.75 and g = 0.9375: the optimizer must
/// raise J fifteen-fold to become feasible, as the paper's 3 % margin runs do (§11.6).
#[derive(Clone, Default)]
struct Hyperbola {
    calls: u64,
}

impl Problem for Hyperbola {
    fn evaluate(&mut self, x: &[f64]) -> Result<Evaluation, ProblemError> {
        self.calls += 1;
        Ok(Evaluation {
            objective: (x[0] * x[0] + 2.0 * x[1] * x[1]) / 100.0,
            constraints: vec![1.0 - x[0] * x[1] / 400.0],
            objective_gradient: vec![2.0 * x[0] / 100.0, 4.0 * x[1] / 100.0],
            constraint_gradients: vec![vec![-x[1] / 400.0, -x[0] / 400.0]],
            constraint_names: vec!["product".into()],
        })
    }
}

fn space() -> DesignSpace {
    DesignSpace::new(
        vec!["theta1".into(), "theta2".into()],
        vec![-90.0; 2],
        vec![90.0; 2],
    )
    .unwrap()
}

struct Collect {
    records: Vec<IterationRecord>,
    states: Vec<OptimizerState>,
    stop_at: Option<usize>,
    raise: Option<(usize, Arc<AtomicBool>)>,
}

impl rotoropt::optimize::Observer for Collect {
    fn on_iteration(
        &mut self,
        r: &IterationRecord,
        s: &OptimizerState,
    ) -> Result<(), ObserverStop> {
        self.records.push(r.clone());
        self.states.push(s.clone());
        if let Some((k, flag)) = &self.raise {
            if r.iteration == *k {
                flag.store(true, Ordering::SeqCst);
            }
        }
        if self.stop_at == Some(r.iteration) {
            return Err(ObserverStop {
                reason: "test stop".into(),
            });
        }
        Ok(())
    }
}

fn collect() -> Collect {
    Collect {
        records: vec![],
        states: vec![],
        stop_at: None,
        raise: None,
    }
}

/// Test-problem gradients against central differences (h = 1e-5; tolerance 1e-8, exact for
/// these quadratics up to rounding).
#[test]
fn gradients_match_central_differences() {
    let mut p = Hyperbola::default();
    let x = [12.0, -7.0];
    let e = p.evaluate(&x).unwrap();
    let h = 1e-5;
    for i in 0..2 {
        let (mut xp, mut xm) = (x, x);
        xp[i] += h;
        xm[i] -= h;
        let (ep, em) = (p.evaluate(&xp).unwrap(), p.evaluate(&xm).unwrap());
        assert!(((ep.objective - em.objective) / (2.0 * h) - e.objective_gradient[i]).abs() < 1e-8);
        let fd = (ep.constraints[0] - em.constraints[0]) / (2.0 * h);
        assert!((fd - e.constraint_gradients[0][i]).abs() < 1e-8);
    }
}

/// SAO from the infeasible start reaches the closed-form KKT point to engineering accuracy.
/// Tolerances: J within 1 % of 8√2 and x within 1° (the stop rule is |ΔJ|/|J| < 0.5 % twice,
/// so J is known to about that level; the final true g ≤ 0.005 by the stop rule). The status
/// is the Kuhn–Tucker check's: `converged` only if the conditions hold, else `stalled`.
#[test]
fn sao_converges_from_infeasible_start() {
    let mut obs = collect();
    let r = run(
        Hyperbola::default(),
        &space(),
        &[5.0, 5.0],
        &SaoSettings::default(),
        RunOptions::new(&mut obs),
    )
    .unwrap();
    let jstar = 8.0 * 2f64.sqrt();
    let xstar = [20.0 * 2f64.powf(0.25), 20.0 / 2f64.powf(0.25)];
    for rec in &r.records {
        eprintln!(
            "{} J={:.5} g={:.4} Δ={:?} step={:.3} acc={} halv={} evals={} {:?} {:?}",
            rec.iteration,
            rec.objective,
            rec.max_constraint,
            rec.move_limit,
            rec.step_norm,
            rec.accepted,
            rec.halvings,
            rec.evaluations,
            rec.design,
            rec.status
        );
    }
    // The paper's stop rule fires at about 1 % of J*; whether that is `converged` is decided
    // by the Kuhn–Tucker check of the true problem (here it is not: `stalled`).
    let report = r
        .records
        .last()
        .unwrap()
        .kkt
        .clone()
        .expect("the last record has the check");
    assert_eq!(
        r.termination,
        if report.satisfied {
            Termination::Converged
        } else {
            Termination::Stalled
        },
        "{}",
        r.message
    );
    assert!(
        (r.evaluation.objective - jstar).abs() < 0.01 * jstar,
        "J = {}",
        r.evaluation.objective
    );
    assert!(
        (r.x[0] - xstar[0]).abs() < 1.0 && (r.x[1] - xstar[1]).abs() < 1.0,
        "x = {:?}",
        r.x
    );
    assert!(r.evaluation.max_constraint() <= 0.005);
    // J had to increase: the start is far cheaper than the optimum.
    assert!(r.records[0].objective < 0.1 * jstar);

    // One record per cycle (0 = start), all delivered to the observer, numbered in order.
    assert_eq!(obs.records, r.records);
    for (k, rec) in r.records.iter().enumerate() {
        assert_eq!(rec.iteration, k);
    }
    let last = r.records.last().unwrap();
    assert_eq!(last.status, RecordStatus::from(r.termination));
    assert!(r.records[..r.records.len() - 1]
        .iter()
        .all(|x| x.status == RecordStatus::Running));
    // Move limits follow the schedule (halved at most 4 times), and accepted steps respect them.
    for rec in &r.records[1..] {
        let scheduled = move_limit(rec.iteration, 15.0, 0.9);
        let d = rec.move_limit.unwrap();
        assert!((d - scheduled / 2f64.powi(rec.halvings as i32)).abs() < 1e-12);
        assert!(rec.step_norm <= d * (1.0 + 1e-12));
        for (name, lim) in &rec.move_limits {
            let x = rec.design[name];
            assert!(x >= lim.lower - 1e-9 && x <= lim.upper + 1e-9);
        }
        assert!(rec.evaluations > rec.iteration as u64);
    }
    // The first cycle moves the full 15° on both variables (linearized g cannot be satisfied
    // within the box, so the MFD minimizes the violation at the corner (20°, 20°)).
    assert!((r.records[1].design["theta1"] - 20.0).abs() < 1e-9);
    assert!((r.records[1].design["theta2"] - 20.0).abs() < 1e-9);
    // Records serialize to JSON (the service stores them).
    let js = serde_json::to_value(&r.records).unwrap();
    assert_eq!(js[1]["status"], "running");
    let last = js.as_array().unwrap().last().unwrap();
    let satisfied = last["kkt"]["satisfied"].as_bool().unwrap();
    assert_eq!(
        last["status"],
        if satisfied { "converged" } else { "stalled" }
    );
}

/// Cancel by the observer after iteration k, then resume from the saved state (after a JSON
/// round trip, as the service does): the remaining records equal those of the uninterrupted
/// run exactly, and the evaluation counts continue.
#[test]
fn observer_stop_and_resume_are_identical() {
    let settings = SaoSettings::default();
    let mut full = collect();
    let rf = run(
        Hyperbola::default(),
        &space(),
        &[5.0, 5.0],
        &settings,
        RunOptions::new(&mut full),
    )
    .unwrap();
    assert!(rf.records.len() >= 4, "need a few cycles to test resume");
    let k = 2;
    let mut part = collect();
    part.stop_at = Some(k);
    let rp = run(
        Hyperbola::default(),
        &space(),
        &[5.0, 5.0],
        &settings,
        RunOptions::new(&mut part),
    )
    .unwrap();
    assert_eq!(rp.termination, Termination::Cancelled);
    assert_eq!(rp.records, rf.records[..=k]);
    let saved = serde_json::to_string(&part.states[k]).unwrap();
    let state: OptimizerState = serde_json::from_str(&saved).unwrap();
    let mut problem = Hyperbola::default();
    let rr = resume(&mut problem, state, RunOptions::new(&mut NoObserver)).unwrap();
    assert_eq!(rr.records, rf.records[k + 1..]);
    assert_eq!(rr.termination, rf.termination);
    assert_eq!(rr.x, rf.x);
    // Resuming re-uses the saved evaluation: only the remaining cycles' evaluations are made.
    assert_eq!(
        problem.calls,
        rf.state.evaluations - part.states[k].evaluations
    );
}

/// The cancel flag is checked before every cycle: raised during iteration k's report, the run
/// stops as `cancelled` with records 0..=k, and its state resumes to the same end.
#[test]
fn cancel_flag_stops_before_the_next_cycle() {
    let flag = Arc::new(AtomicBool::new(false));
    let mut obs = collect();
    obs.raise = Some((1, flag.clone()));
    let mut opts = RunOptions::new(&mut obs);
    opts.cancel = Some(flag.clone());
    let r = run(
        Hyperbola::default(),
        &space(),
        &[5.0, 5.0],
        &SaoSettings::default(),
        opts,
    )
    .unwrap();
    assert_eq!(r.termination, Termination::Cancelled);
    assert_eq!(r.records.len(), 2);
    assert_eq!(r.state.cycle, 1);
    let full = run(
        Hyperbola::default(),
        &space(),
        &[5.0, 5.0],
        &SaoSettings::default(),
        RunOptions::new(&mut NoObserver),
    )
    .unwrap();
    let rr = resume(
        Hyperbola::default(),
        r.state,
        RunOptions::new(&mut NoObserver),
    )
    .unwrap();
    assert_eq!(rr.records, full.records[2..]);
}

/// A clock injected by the caller fills `wall_time_s`; the core never reads one itself.
#[test]
fn injected_clock_sets_wall_time() {
    fn clock() -> f64 {
        42.0
    }
    let mut none = NoObserver;
    let mut opts = RunOptions::new(&mut none);
    opts.clock = Some(clock);
    let r = run(
        Hyperbola::default(),
        &space(),
        &[5.0, 5.0],
        &SaoSettings::default(),
        opts,
    )
    .unwrap();
    assert!(r.records.iter().all(|x| x.wall_time_s == Some(42.0)));
}

/// Bad settings and inconsistent states are typed errors.
#[test]
fn invalid_settings_and_states_are_errors() {
    let bad = SaoSettings {
        move_limit_factor: 1.5,
        ..SaoSettings::default()
    };
    let e = run(
        Hyperbola::default(),
        &space(),
        &[5.0, 5.0],
        &bad,
        RunOptions::new(&mut NoObserver),
    );
    assert!(matches!(
        e,
        Err(rotoropt::optimize::OptimizeError::InvalidSettings {
            field: "move_limit_factor",
            ..
        })
    ));
    let mut obs = collect();
    obs.stop_at = Some(0);
    let r = run(
        Hyperbola::default(),
        &space(),
        &[5.0, 5.0],
        &SaoSettings::default(),
        RunOptions::new(&mut obs),
    )
    .unwrap();
    let mut st = r.state;
    st.x.push(1.0);
    let e = resume(Hyperbola::default(), st, RunOptions::new(&mut NoObserver));
    assert!(matches!(
        e,
        Err(rotoropt::optimize::OptimizeError::InvalidState(_))
    ));
    // Unknown fields in a saved state are rejected.
    let js = r#"{"settings":{"max_cycles":3,"bogus":1}}"#;
    assert!(serde_json::from_str::<SaoSettings>(r#"{"bogus":1}"#).is_err());
    assert!(serde_json::from_str::<OptimizerState>(js).is_err());
}
