//! Queue semantics at the storage layer, on SQLite and PostgreSQL (DESIGN.md §3.6): exclusive
//! claims, lease fencing, terminal immutability, sweeping of expired leases with bounded
//! attempts, cancellation, idempotency keys, append-only iterations and the event log.

mod common;

use common::TestDb;
use rotoropt::service::db::{CancelOutcome, Inserted, JobState, NewJob, Store};
use serde_json::json;
use std::collections::HashSet;
use std::time::Duration;

async fn store(db: &TestDb) -> Store {
    let s = Store::connect(&db.url).await.expect("connect");
    s.migrate().await.expect("migrate");
    // Migrating twice is a no-op (every process migrates on start).
    s.migrate().await.expect("migrate again");
    s
}

fn new_job(key: Option<&str>, max_attempts: i64) -> NewJob {
    NewJob {
        id: uuid::Uuid::now_v7().to_string(),
        kind: "sweep".into(),
        spec: json!({"kind": "sweep", "n": 3}),
        idempotency_key: key.map(str::to_string),
        max_attempts,
        ..Default::default()
    }
}

async fn insert(s: &Store, j: &NewJob) -> String {
    match s.insert_job(j).await.expect("insert") {
        Inserted::Created(r) => r.id,
        Inserted::Existing(_) => panic!("unexpected existing job"),
        Inserted::QuotaExceeded { .. } => panic!("no quota here"),
    }
}

async fn claim_is_exclusive_and_writes_are_fenced(db: TestDb) {
    let s = store(&db).await;
    let id = insert(&s, &new_job(None, 3)).await;
    let c = s.claim("w1", 10_000, 0).await.unwrap().expect("claimed");
    assert_eq!(c.id, id);
    assert_eq!(c.attempt, 1);
    assert!(
        s.claim("w2", 10_000, 0).await.unwrap().is_none(),
        "second claim must find nothing"
    );

    let rec = json!({"x": 1});
    let st = json!({"next": 1});
    assert!(s
        .append_iteration(&id, &c.lease_token, 0, &rec, &st, "w1", 1)
        .await
        .unwrap());
    assert!(!s
        .append_iteration(&id, "not-the-token", 1, &rec, &st, "w1", 1)
        .await
        .unwrap());
    assert!(!s
        .set_progress(&id, "not-the-token", 0.5, "x")
        .await
        .unwrap());
    assert!(s
        .set_progress(&id, &c.lease_token, 0.5, "half")
        .await
        .unwrap());
    assert_eq!(
        s.heartbeat(&id, &c.lease_token, 10_000).await.unwrap(),
        Some(false)
    );
    assert_eq!(
        s.heartbeat(&id, "not-the-token", 10_000).await.unwrap(),
        None
    );

    let result = json!({"ok": true});
    assert!(s
        .finish(
            &id,
            &c.lease_token,
            JobState::Succeeded,
            Some(&result),
            None
        )
        .await
        .unwrap());
    // Terminal jobs are immutable, even for the former lease holder.
    assert!(!s
        .finish(&id, &c.lease_token, JobState::Failed, None, None)
        .await
        .unwrap());
    assert!(!s
        .append_iteration(&id, &c.lease_token, 1, &rec, &st, "w1", 1)
        .await
        .unwrap());
    assert_eq!(
        s.heartbeat(&id, &c.lease_token, 10_000).await.unwrap(),
        None
    );
    let j = s.get_job(&id).await.unwrap().unwrap();
    assert_eq!(j.state, JobState::Succeeded);
    assert_eq!(j.result, Some(result));
    assert_eq!(j.progress, 1.0);
    assert!(matches!(
        s.request_cancel(&id).await.unwrap(),
        CancelOutcome::Finished(_)
    ));
    let j2 = s.get_job(&id).await.unwrap().unwrap();
    assert_eq!(j2.state, JobState::Succeeded);
    assert_eq!(j2.updated_at, j.updated_at, "a finished job never changes");

    // Event log: queued, running, one iteration, succeeded — in order.
    let ev = s.events_after(&id, 0, 100).await.unwrap();
    let kinds: Vec<(String, String)> = ev
        .iter()
        .map(|e| (e.event.clone(), e.data.clone()))
        .collect();
    assert_eq!(kinds.len(), 4, "{kinds:?}");
    assert_eq!(kinds[0].1, r#"{"state":"queued"}"#);
    assert_eq!(kinds[1].1, r#"{"state":"running"}"#);
    assert_eq!(kinds[2].0, "iteration");
    assert_eq!(kinds[3].1, r#"{"state":"succeeded"}"#);
    assert!(ev.windows(2).all(|w| w[0].seq < w[1].seq));
}

async fn expired_leases_are_swept_with_bounded_attempts(db: TestDb) {
    let s = store(&db).await;
    let id = insert(&s, &new_job(None, 2)).await;
    let c1 = s.claim("w1", 1, 0).await.unwrap().expect("claim 1");
    let rec = json!({"x": 0});
    assert!(s
        .append_iteration(&id, &c1.lease_token, 0, &rec, &json!({"s": 0}), "w1", 1)
        .await
        .unwrap());
    tokio::time::sleep(Duration::from_millis(20)).await;
    let swept = s.sweep_expired(0).await.unwrap();
    assert_eq!(swept, vec![(id.clone(), JobState::Retrying)]);
    // The first worker woke up too late: every write it tries is refused.
    assert!(!s
        .append_iteration(&id, &c1.lease_token, 1, &rec, &json!({}), "w1", 1)
        .await
        .unwrap());
    assert!(!s
        .finish(&id, &c1.lease_token, JobState::Succeeded, None, None)
        .await
        .unwrap());

    let c2 = s.claim("w2", 1, 0).await.unwrap().expect("claim 2");
    assert_eq!(c2.attempt, 2);
    // The resume point is the last stored iteration with its state.
    assert_eq!(
        s.last_iteration(&id).await.unwrap(),
        Some((0, json!({"s": 0})))
    );
    tokio::time::sleep(Duration::from_millis(20)).await;
    let swept = s.sweep_expired(0).await.unwrap();
    assert_eq!(
        swept,
        vec![(id.clone(), JobState::Failed)],
        "attempts exhausted"
    );
    let j = s.get_job(&id).await.unwrap().unwrap();
    assert_eq!(j.error.unwrap()["code"], "lease-expired");
    assert!(s.claim("w3", 1000, 0).await.unwrap().is_none());
}

async fn cancellation_paths(db: TestDb) {
    let s = store(&db).await;
    let queued = insert(&s, &new_job(None, 3)).await;
    match s.request_cancel(&queued).await.unwrap() {
        CancelOutcome::Accepted(j) => assert_eq!(j.state, JobState::Cancelled),
        other => panic!("{other:?}"),
    }
    let running = insert(&s, &new_job(None, 3)).await;
    let c = s.claim("w", 10_000, 0).await.unwrap().expect("claim");
    assert_eq!(c.id, running, "the cancelled job must not be claimed");
    match s.request_cancel(&running).await.unwrap() {
        CancelOutcome::Accepted(j) => {
            assert_eq!(j.state, JobState::Running);
            assert!(j.cancel_requested);
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(
        s.heartbeat(&running, &c.lease_token, 10_000).await.unwrap(),
        Some(true)
    );
    assert!(s
        .finish(&running, &c.lease_token, JobState::Cancelled, None, None)
        .await
        .unwrap());
    assert!(matches!(
        s.request_cancel("no-such-job").await.unwrap(),
        CancelOutcome::NotFound
    ));
}

async fn idempotency_keys_return_the_first_job(db: TestDb) {
    let s = store(&db).await;
    let first = insert(&s, &new_job(Some("k-1"), 3)).await;
    match s.insert_job(&new_job(Some("k-1"), 3)).await.unwrap() {
        Inserted::Existing(j) => assert_eq!(j.id, first),
        Inserted::Created(_) => panic!("second insert with the same key created a job"),
        Inserted::QuotaExceeded { .. } => panic!("no quota here"),
    }
    let other = insert(&s, &new_job(Some("k-2"), 3)).await;
    assert_ne!(other, first);
}

async fn concurrent_claimers_never_share_a_job(db: TestDb) {
    let s = store(&db).await;
    let mut ids = HashSet::new();
    for _ in 0..30 {
        ids.insert(insert(&s, &new_job(None, 3)).await);
    }
    let mut tasks = Vec::new();
    for w in 0..6 {
        let s = s.clone();
        tasks.push(tokio::spawn(async move {
            let mut mine = Vec::new();
            while let Some(c) = s.claim(&format!("w{w}"), 60_000, 0).await.expect("claim") {
                mine.push(c.id);
            }
            mine
        }));
    }
    let mut all = Vec::new();
    for t in tasks {
        all.extend(t.await.unwrap());
    }
    let unique: HashSet<String> = all.iter().cloned().collect();
    assert_eq!(all.len(), 30, "every job claimed exactly once");
    assert_eq!(unique, ids);
}

async fn iterations_are_append_only_and_paged(db: TestDb) {
    let s = store(&db).await;
    let id = insert(&s, &new_job(None, 3)).await;
    let c = s.claim("w", 60_000, 0).await.unwrap().unwrap();
    for i in 0..10 {
        let ok = s
            .append_iteration(
                &id,
                &c.lease_token,
                i,
                &json!({"i": i}),
                &json!({"i": i}),
                "w",
                1,
            )
            .await
            .unwrap();
        assert!(ok);
    }
    // Re-writing an iteration is an error (primary key), never an overwrite.
    assert!(s
        .append_iteration(
            &id,
            &c.lease_token,
            3,
            &json!({"i": 99}),
            &json!({}),
            "w",
            1
        )
        .await
        .is_err());
    let p1 = s.list_iterations(&id, None, 4).await.unwrap();
    let p2 = s.list_iterations(&id, Some(3), 4).await.unwrap();
    let p3 = s.list_iterations(&id, Some(7), 4).await.unwrap();
    let got: Vec<i64> = p1
        .iter()
        .chain(&p2)
        .chain(&p3)
        .map(|r| r.iteration)
        .collect();
    assert_eq!(got, (0..10).collect::<Vec<_>>());
    assert_eq!(p2[0].record, json!({"i": 4}));
}

/// DESIGN.md §3.6: non-finite numbers are stored and returned explicitly. A record built by the
/// job core's encoder (`rotoropt::json::to_value`, used for every record and result) carries
/// NaN and ±∞ as the strings "NaN", "Infinity", "-Infinity"; the store gives them back
/// unchanged, never as null.
async fn non_finite_numbers_round_trip_explicitly(db: TestDb) {
    let s = store(&db).await;
    let id = insert(&s, &new_job(None, 3)).await;
    let c = s.claim("w", 60_000, 0).await.unwrap().unwrap();
    #[derive(serde::Serialize)]
    struct Record {
        objective: f64,
        gradient: Vec<f64>,
    }
    let rec = rotoropt::json::to_value(&Record {
        objective: f64::NAN,
        gradient: vec![f64::INFINITY, -1.0, f64::NEG_INFINITY],
    });
    assert!(s
        .append_iteration(&id, &c.lease_token, 0, &rec, &json!({}), "w", 1)
        .await
        .unwrap());
    let got = s.list_iterations(&id, None, 10).await.unwrap();
    assert_eq!(
        got[0].record,
        json!({"objective": "NaN", "gradient": ["Infinity", -1.0, "-Infinity"]})
    );
}

on_both_backends!(
    non_finite_numbers_round_trip_explicitly,
    claim_is_exclusive_and_writes_are_fenced,
    expired_leases_are_swept_with_bounded_attempts,
    cancellation_paths,
    idempotency_keys_return_the_first_job,
    concurrent_claimers_never_share_a_job,
    iterations_are_append_only_and_paged,
);
