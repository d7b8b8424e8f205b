//! Service benchmarks (SQLite, all in one process on loopback):
//! - `GET /v1/jobs/{id}` with 1,000 stored jobs, single request latency (criterion), and a
//!   bounded load phase (8 concurrent keep-alive clients, 3 s) reporting req/s and p50/p99,
//!   beside an axum hello-world served the same way as the ceiling;
//! - iteration append rate (one fenced transaction per iteration, criterion);
//! - submit-to-start latency: `started_at − created_at` over 30 one-point sweep jobs with one
//!   idle worker (skipped when this build cannot run sweeps).
//!
//! Targets (issue 3): ≥ 5,000 req/s, p99 ≤ 10 ms, submit-to-start ≤ 20 ms.

use criterion::{criterion_group, criterion_main, Criterion};
use rotoropt::service::db::{Inserted, NewJob};
use rotoropt::service::{Application, Config};
use serde_json::json;
use std::sync::atomic::{AtomicI64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

fn config(url: &str, workers: usize) -> Config {
    let mut c = Config::new(url);
    c.bind = Some("127.0.0.1:0".into());
    c.workers = workers;
    c.poll_interval = Duration::from_millis(200);
    c
}

/// Bounded load: `conc` clients hammer `url` for `secs`; returns (req/s, p50 ms, p99 ms).
async fn load(url: String, conc: usize, secs: f64) -> (f64, f64, f64) {
    let client = reqwest::Client::new();
    let end = Instant::now() + Duration::from_secs_f64(secs);
    let mut tasks = Vec::new();
    for _ in 0..conc {
        let (client, url) = (client.clone(), url.clone());
        tasks.push(tokio::spawn(async move {
            let mut lat = Vec::new();
            while Instant::now() < end {
                let t = Instant::now();
                let r = client.get(&url).send().await.expect("request");
                assert!(r.status().is_success());
                let _ = r.bytes().await;
                lat.push(t.elapsed().as_secs_f64() * 1e3);
            }
            lat
        }));
    }
    let mut all = Vec::new();
    for t in tasks {
        all.extend(t.await.unwrap());
    }
    all.sort_by(|a, b| a.total_cmp(b));
    let pct = |p: f64| all[((all.len() as f64 - 1.0) * p) as usize];
    (all.len() as f64 / secs, pct(0.5), pct(0.99))
}

fn service(c: &mut Criterion) {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let url = format!("sqlite://{}", dir.path().join("bench.db").display());

    let (port, ids, store, _running, hello_port) = rt.block_on(async {
        let app = Application::build(config(&url, 0)).await.unwrap();
        let port = app.port().unwrap();
        let store = app.store().clone();
        let mut ids = Vec::new();
        for i in 0..1000 {
            let j = NewJob {
                id: uuid::Uuid::now_v7().to_string(),
                kind: "sweep".into(),
                spec: json!({"kind": "sweep", "n": i}),
                idempotency_key: None,
                max_attempts: 3,
                ..Default::default()
            };
            if let Inserted::Created(r) = store.insert_job(&j).await.unwrap() {
                ids.push(r.id);
            }
        }
        let running = app.spawn();
        let hello = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let hello_port = hello.local_addr().unwrap().port();
        tokio::spawn(async move {
            let r = axum::Router::new().route("/", axum::routing::get(|| async { "hello" }));
            axum::serve(hello, r).await.unwrap();
        });
        (port, ids, store, running, hello_port)
    });

    let client = reqwest::Client::new();
    let job_url = format!("http://127.0.0.1:{port}/v1/jobs/{}", ids[500]);
    let hello_url = format!("http://127.0.0.1:{hello_port}/");
    c.bench_function("get_job_sqlite_1000_jobs", |b| {
        b.iter(|| {
            rt.block_on(async {
                client
                    .get(&job_url)
                    .send()
                    .await
                    .unwrap()
                    .bytes()
                    .await
                    .unwrap()
            })
        })
    });
    c.bench_function("axum_hello_world_ceiling", |b| {
        b.iter(|| {
            rt.block_on(async {
                client
                    .get(&hello_url)
                    .send()
                    .await
                    .unwrap()
                    .bytes()
                    .await
                    .unwrap()
            })
        })
    });

    // Iteration appends on one claimed job with a long lease.
    let claimed = rt
        .block_on(store.claim("bench", 3_600_000, 0))
        .unwrap()
        .unwrap();
    let next = AtomicI64::new(0);
    let record = json!({"theta1": 15.0, "objective": 0.123, "constraints": [0.1, -0.2, 0.3]});
    let state = json!({"design": [15.0, 30.0, 15.0], "move_limit": 13.5});
    c.bench_function("append_iteration_sqlite", |b| {
        b.iter(|| {
            let i = next.fetch_add(1, Ordering::Relaxed);
            rt.block_on(store.append_iteration(
                &claimed.id,
                &claimed.lease_token,
                i,
                &record,
                &state,
                "bench",
                1,
            ))
            .unwrap()
        })
    });

    let (rps, p50, p99) = rt.block_on(load(job_url.clone(), 8, 3.0));
    eprintln!("LOAD GET /v1/jobs/{{id}} (SQLite, 1000 jobs, 8 clients, 3 s): {rps:.0} req/s, p50 {p50:.2} ms, p99 {p99:.2} ms");
    let (rps, p50, p99) = rt.block_on(load(hello_url.clone(), 8, 3.0));
    eprintln!("LOAD axum hello-world ceiling (8 clients, 3 s): {rps:.0} req/s, p50 {p50:.2} ms, p99 {p99:.2} ms");

    // Submit-to-start with one idle worker (woken by the submission in the same process).
    let job = json!({"kind": "sweep", "of": "section", "spar": spar(), "sweep": {"variable": "theta1", "values": [10.0]}});
    if rotoropt::job::validate(&job).is_err() {
        eprintln!("SUBMIT-TO-START skipped: this build cannot run sweep jobs");
        return;
    }
    rt.block_on(async {
        let dir2 = tempfile::tempdir().unwrap();
        let url2 = format!("sqlite://{}", dir2.path().join("s2s.db").display());
        let app = Application::build(config(&url2, 1)).await.unwrap();
        let port = app.port().unwrap();
        let store = app.store().clone();
        let running = app.spawn();
        let client = Arc::new(reqwest::Client::new());
        let mut lat = Vec::new();
        for _ in 0..30 {
            let r: serde_json::Value = client
                .post(format!("http://127.0.0.1:{port}/v1/jobs"))
                .json(&job)
                .send()
                .await
                .unwrap()
                .json()
                .await
                .unwrap();
            let id = r["id"].as_str().unwrap().to_string();
            loop {
                let j = store.get_job(&id).await.unwrap().unwrap();
                if j.state.is_terminal() {
                    lat.push((j.started_at.unwrap() - j.created_at) as f64);
                    break;
                }
                tokio::time::sleep(Duration::from_millis(5)).await;
            }
        }
        lat.sort_by(|a, b| a.total_cmp(b));
        eprintln!(
            "SUBMIT-TO-START (SQLite, 1 idle worker, 30 jobs): median {} ms, max {} ms",
            lat[lat.len() / 2],
            lat[lat.len() - 1]
        );
        running.stop().await.unwrap();
    });
}

fn spar() -> serde_json::Value {
    json!({
        "box": {"outer_width": 0.10668, "outer_height": 0.05588},
        "material": {"e1": 1.4196e11, "e2": 9.79e9, "g12": 6.0e9, "nu12": 0.42, "density": 1600},
        "ply_thickness": 0.000127,
        "walls": {
            "top": "[0_3/(theta1/-theta1)_3/(45/-45)_2]_s",
            "bottom": "[0_3/(theta1/-theta1)_3/(45/-45)_2]_s",
            "left": "[0_3/(15/-15)_3/(45/-45)_2]_s",
            "right": "[0_3/(15/-15)_3/(45/-45)_2]_s"
        },
        "design_variables": {"theta1": 15.0}
    })
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_secs(1));
    targets = service
}
criterion_main!(benches);
