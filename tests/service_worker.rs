//! Worker failure isolation (DESIGN.md §3.6: "a panic … fails the job with a clear error and
//! never takes the worker down"). No real job panics on purpose, so this test plugs a runner
//! into the `JobRunner` seam whose `run` panics for documents marked `"panic": true` and
//! otherwise stores one iteration and returns its input; with a single worker, the job after the
//! panicking one must still run.

mod common;

use common::{Backend, TestDb};
use rotoropt::job::{JobCost, JobError, JobObserver, ResumeFrom, Validated};
use rotoropt::service::jobs::JobRunner;
use rotoropt::service::Application;
use rotoropt::spec::ValidationErrors;
use serde_json::{json, Value};
use std::sync::Arc;
use std::time::Duration;

struct PanicOnDemand;

impl JobRunner for PanicOnDemand {
    fn validate(&self, spec: &Value) -> Result<Validated, ValidationErrors> {
        match spec.get("kind") {
            Some(Value::String(k)) => Ok(Validated {
                kind: k.clone(),
                cost: JobCost::default(),
            }),
            _ => Err(ValidationErrors::single("/kind", "missing")),
        }
    }
    fn run(
        &self,
        spec: &Value,
        _resume: Option<ResumeFrom>,
        observer: &mut dyn JobObserver,
    ) -> Result<Value, JobError> {
        if spec["panic"] == json!(true) {
            panic!("deliberate test panic");
        }
        observer.on_iteration(0, &json!({"echo": true}), &json!({}))?;
        Ok(spec.clone())
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_panicking_job_fails_and_the_worker_lives_on() {
    let db = TestDb::new(Backend::Sqlite).await.unwrap();
    let mut c = common::test_config(&db);
    c.workers = 1;
    let app = Application::build_with_runner(c, Arc::new(PanicOnDemand))
        .await
        .unwrap();
    let port = app.port().unwrap();
    let running = app.spawn();
    let t = common::TestApp {
        address: format!("http://127.0.0.1:{port}"),
        client: reqwest::Client::new(),
        running: Some(running),
    };
    // The sweep kind name is only used as a label here; the runner decides what happens.
    let bad = t.submit(&json!({"kind": "sweep", "panic": true})).await;
    let good = t.submit(&json!({"kind": "sweep", "panic": false})).await;
    let b = t.wait_terminal(&bad, Duration::from_secs(30)).await;
    assert_eq!(b["state"], "failed");
    assert_eq!(b["error"]["code"], "worker-panic");
    assert!(b["error"]["message"]
        .as_str()
        .unwrap()
        .contains("deliberate test panic"));
    let g = t.wait_terminal(&good, Duration::from_secs(30)).await;
    assert_eq!(g["state"], "succeeded", "{g}");
    assert_eq!(g["result"], json!({"kind": "sweep", "panic": false}));
    assert_eq!(t.all_iterations(&good).await.len(), 1);
    t.stop().await;
}
