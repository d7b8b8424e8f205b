//! Hostile and careless clients against the real binary (`rotoropt serve` as a child process),
//! on SQLite and PostgreSQL: each item of the hardening issue as a test that would fail on the
//! unhardened server. Latencies are measured around the requests (bounds far above what a
//! healthy server needs on a loaded 2-core machine, far below what the defect took), never
//! slept.

mod common;

use common::{assert_problem, signal, Backend, ServeProcess, TestDb, WorkerProcess};
use serde_json::{json, Value};
use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

/// The latency bounds of some tests are measured; they take the machine for themselves
/// (`exclusive`) while the others share it. Different test binaries still run one after another.
static MACHINE: tokio::sync::RwLock<()> = tokio::sync::RwLock::const_new(());

async fn exclusive() -> tokio::sync::RwLockWriteGuard<'static, ()> {
    MACHINE.write().await
}

async fn shared() -> tokio::sync::RwLockReadGuard<'static, ()> {
    MACHINE.read().await
}

fn analysis_doc() -> Value {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/analysis_paper.json"
    ))
    .expect("example");
    serde_json::from_str(&text).expect("json")
}

fn modes_doc(space_elements: usize) -> Value {
    let mut v = analysis_doc();
    let m = v.as_object_mut().unwrap();
    m.insert("kind".into(), json!("modes"));
    m.remove("flight");
    v["discretization"] = json!({ "space_elements": space_elements });
    v
}

async fn post(srv: &ServeProcess, path: &str, body: &Value) -> reqwest::Response {
    srv.client
        .post(srv.url(path))
        .json(body)
        .send()
        .await
        .expect("request")
}

async fn get(srv: &ServeProcess, path: &str) -> reqwest::Response {
    srv.client.get(srv.url(path)).send().await.expect("request")
}

async fn get_json(srv: &ServeProcess, path: &str) -> Value {
    let r = get(srv, path).await;
    assert!(r.status().is_success(), "GET {path}: {}", r.status());
    r.json().await.expect("json")
}

async fn submit(srv: &ServeProcess, body: &Value) -> String {
    let r = post(srv, "/v1/jobs", body).await;
    let status = r.status();
    let v: Value = r.json().await.expect("json");
    assert_eq!(status, 202, "{v}");
    v["id"].as_str().unwrap().to_string()
}

async fn wait_state(srv: &ServeProcess, id: &str, within: Duration, want: &[&str]) -> Value {
    let start = Instant::now();
    loop {
        let j = get_json(srv, &format!("/v1/jobs/{id}")).await;
        if want.iter().any(|w| j["state"] == *w) {
            return j;
        }
        assert!(start.elapsed() < within, "waiting for {want:?}: {j}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// Item 1: a wall string of 4,000 nested groups used to overflow a tokio worker's stack and
/// abort the process. Now: 422 naming the field, on both routes, and the server lives on.
async fn deep_nesting_is_refused_and_the_server_lives(db: TestDb) {
    let _machine = shared().await;
    let mut srv = ServeProcess::spawn(&db.url, &["--workers", "0"]);
    let deep = format!("{}0{}", "(".repeat(4000), ")".repeat(4000));
    let nested = format!("{}0{}", "(".repeat(1000), ")".repeat(1000));
    for wall in [&deep, &nested] {
        let mut spar = common::spar();
        spar["walls"]["top"] = json!(wall);
        let job = json!({"kind": "section", "spar": spar});
        let p = assert_problem(post(&srv, "/v1/jobs", &job).await, 422, "validation-failed").await;
        assert_eq!(p["errors"][0]["path"], "/spar/walls/top", "{p}");
        let p = assert_problem(
            post(&srv, "/v1/sections/evaluate", &json!({"spar": spar})).await,
            422,
            "validation-failed",
        )
        .await;
        assert_eq!(p["errors"][0]["path"], "/spar/walls/top", "{p}");
    }
    // A long design-variable name is refused by the document limits, at its pointer.
    let mut spar = common::spar();
    spar["design_variables"] = json!({ "t".repeat(300): 1.0 });
    let p = assert_problem(
        post(&srv, "/v1/jobs", &json!({"kind": "section", "spar": spar})).await,
        422,
        "validation-failed",
    )
    .await;
    assert_eq!(p["errors"][0]["path"], "/spar/design_variables", "{p}");
    assert!(srv.alive(), "the server survived");
    assert_eq!(get(&srv, "/healthz").await.status(), 200);
}

/// Item 2: validation used to solve the modes (and the fan plot) inside the async handler: a
/// 200-element modes job took ~20 s to POST and froze every request. Now the POST is answered
/// at once and `/healthz` stays fast while several such documents arrive.
async fn expensive_documents_do_not_stall_the_api(db: TestDb) {
    let _machine = exclusive().await;
    let srv = ServeProcess::spawn(&db.url, &["--workers", "0"]);
    let heavy = modes_doc(200);
    let sweep = {
        let mut v = modes_doc(200);
        v["kind"] = json!("sweep");
        v["of"] = json!("modes");
        v["sweep"] = json!({"variable": "/rotor/tip_speed", "values": [190.0, 198.12]});
        v
    };
    let client = srv.client.clone();
    let url = srv.url("/v1/jobs");
    let posts: Vec<_> = (0..4)
        .map(|i| {
            let (client, url) = (client.clone(), url.clone());
            let body = if i % 2 == 0 {
                heavy.clone()
            } else {
                sweep.clone()
            };
            tokio::spawn(async move {
                let start = Instant::now();
                let r = client.post(url).json(&body).send().await.expect("post");
                (r.status().as_u16(), start.elapsed())
            })
        })
        .collect();
    let mut worst_health = Duration::ZERO;
    let probe_start = Instant::now();
    while probe_start.elapsed() < Duration::from_millis(1500) {
        let t = Instant::now();
        assert_eq!(get(&srv, "/healthz").await.status(), 200);
        worst_health = worst_health.max(t.elapsed());
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    for p in posts {
        let (status, took) = p.await.unwrap();
        assert_eq!(status, 202);
        assert!(took < Duration::from_secs(3), "POST took {took:?}");
    }
    assert!(
        worst_health < Duration::from_millis(1000),
        "/healthz took {worst_health:?} while expensive documents were posted"
    );
}

/// Item 6: a job whose estimated cost or result exceeds the limits is refused at submit,
/// naming the fields that drive it (a 10,000-point modes sweep grew the database by 786 MB).
async fn costly_jobs_are_refused_at_submit(db: TestDb) {
    let _machine = shared().await;
    let srv = ServeProcess::spawn(&db.url, &["--workers", "0"]);
    let mut v = modes_doc(5);
    v["kind"] = json!("sweep");
    v["of"] = json!("modes");
    let speeds: Vec<f64> = (0..10_000).map(|i| 150.0 + 0.01 * i as f64).collect();
    v["sweep"] = json!({"variable": "/rotor/tip_speed", "values": speeds});
    let p = assert_problem(post(&srv, "/v1/jobs", &v).await, 422, "validation-failed").await;
    let paths: Vec<&str> = p["errors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["path"].as_str().unwrap())
        .collect();
    assert!(paths.contains(&"/sweep/values"), "{p}");
    assert!(p["detail"].as_str().unwrap().contains("MB"), "{p}");
    // A long optimization is refused by the CPU limit of a stricter server.
    let strict = ServeProcess::spawn(&db.url, &["--workers", "0", "--max-job-cpu-seconds", "1"]);
    let mut a = analysis_doc();
    a["discretization"]["space_elements"] = json!(100);
    a["discretization"]["time_elements"] = json!(32);
    let p = assert_problem(
        post(&strict, "/v1/jobs", &a).await,
        422,
        "validation-failed",
    )
    .await;
    assert!(
        p["errors"][0]["message"]
            .as_str()
            .unwrap()
            .contains("CPU seconds"),
        "{p}"
    );
    // Nothing was queued, and listings never carry documents.
    let list = get_json(&srv, "/v1/jobs").await;
    assert_eq!(list["jobs"].as_array().unwrap().len(), 0);
}

/// Item 5: an EventSource reconnecting after the end (`Last-Event-ID` at or past a finished
/// job's last event) used to hang forever, polling ten times a second. Now the stream ends.
async fn event_streams_end_after_the_last_event(db: TestDb) {
    let _machine = shared().await;
    let srv = ServeProcess::spawn(&db.url, &["--workers", "1"]);
    let id = submit(&srv, &common::sweep_job(3)).await;
    wait_state(&srv, &id, Duration::from_secs(60), &["succeeded"]).await;
    let read_all = |last: Option<i64>| {
        let (client, url) = (
            srv.client.clone(),
            srv.url(&format!("/v1/jobs/{id}/events")),
        );
        async move {
            let mut req = client.get(url);
            if let Some(l) = last {
                req = req.header("last-event-id", l.to_string());
            }
            let r = tokio::time::timeout(Duration::from_secs(10), async {
                req.send()
                    .await
                    .expect("events")
                    .text()
                    .await
                    .expect("body")
            })
            .await;
            r.expect("the stream ended")
        }
    };
    let all = read_all(None).await;
    let ids: Vec<i64> = all
        .lines()
        .filter_map(|l| l.strip_prefix("id:"))
        .map(|v| v.trim().parse().unwrap())
        .collect();
    assert!(all.contains("succeeded"), "{all}");
    let last = *ids.last().expect("events");
    for after in [last, last + 1000] {
        let start = Instant::now();
        let rest = read_all(Some(after)).await;
        assert!(!rest.contains("id:"), "nothing after the end: {rest}");
        assert!(start.elapsed() < Duration::from_secs(5));
    }
}

/// Item 7: the `method` label used to copy the request's method: 20,000 made-up methods grew
/// `/metrics` to 18.7 MB. Now the label set is closed.
async fn metrics_labels_are_a_closed_set(db: TestDb) {
    let _machine = shared().await;
    let srv = ServeProcess::spawn(&db.url, &["--workers", "0"]);
    for i in 0..40 {
        let m = reqwest::Method::from_bytes(format!("BOGUS{i}").as_bytes()).unwrap();
        let _ = srv
            .client
            .request(m, srv.url(&format!("/v1/jobs/x{i}")))
            .send()
            .await;
    }
    let text = get(&srv, "/metrics").await.text().await.unwrap();
    assert!(!text.contains("BOGUS"), "made-up methods reached /metrics");
    assert!(!text.contains("/v1/jobs/x1"), "raw paths reached /metrics");
    for line in text.lines().filter(|l| l.contains("method=\"")) {
        let m = line
            .split("method=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap();
        assert!(
            ["GET", "POST", "PUT", "DELETE", "PATCH", "HEAD", "OPTIONS", "other"].contains(&m),
            "{line}"
        );
    }
    assert!(text.contains("method=\"other\""), "{text}");
}

/// Item 8: connections sending partial headers or bodies used to stay open past 40 s. Now the
/// header read timeout closes them and a stalled body gets 408.
async fn slow_clients_are_cut_off(db: TestDb) {
    let _machine = exclusive().await;
    let srv = ServeProcess::spawn(
        &db.url,
        &[
            "--workers",
            "0",
            "--header-read-timeout-ms",
            "1000",
            "--body-read-timeout-ms",
            "1000",
        ],
    );
    let addr = srv.address.trim_start_matches("http://").to_string();
    let start = Instant::now();
    let slow: Vec<std::thread::JoinHandle<Duration>> = (0..50)
        .map(|_| {
            let addr = addr.clone();
            std::thread::spawn(move || {
                let mut s = TcpStream::connect(&addr).expect("connect");
                s.set_read_timeout(Some(Duration::from_secs(15))).unwrap();
                s.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")
                    .unwrap();
                let t = Instant::now();
                let mut buf = [0u8; 512];
                // EOF (or a 408 and then EOF) once the server gives up on the headers.
                while let Ok(n) = s.read(&mut buf) {
                    if n == 0 {
                        break;
                    }
                }
                t.elapsed()
            })
        })
        .collect();
    // Other clients are served meanwhile.
    assert_eq!(get(&srv, "/healthz").await.status(), 200);
    for h in slow {
        let took = h.join().unwrap();
        assert!(
            took < Duration::from_secs(8),
            "partial headers held {took:?}"
        );
    }
    assert!(start.elapsed() < Duration::from_secs(12));
    // A body that stops arriving.
    let mut s = TcpStream::connect(&addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(15))).unwrap();
    s.write_all(
        b"POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: 100\r\n\r\n{\"kind\"",
    )
    .unwrap();
    let t = Instant::now();
    let mut answer = String::new();
    let _ = s.read_to_string(&mut answer);
    assert!(t.elapsed() < Duration::from_secs(8), "{:?}", t.elapsed());
    assert!(answer.starts_with("HTTP/1.1 408"), "{answer}");
    assert!(answer.contains("application/problem+json"), "{answer}");
}

/// Item 8 (shutdown): SIGTERM with an event stream open ends the stream and the process within
/// the grace period.
async fn shutdown_closes_event_streams(db: TestDb) {
    let _machine = exclusive().await;
    let mut srv = ServeProcess::spawn(&db.url, &["--workers", "0", "--shutdown-grace-ms", "2000"]);
    let id = submit(&srv, &common::sweep_job(3)).await;
    let r = get(&srv, &format!("/v1/jobs/{id}/events")).await;
    assert_eq!(r.status(), 200);
    let body = tokio::spawn(async move { r.text().await });
    tokio::time::sleep(Duration::from_millis(200)).await;
    let start = Instant::now();
    let status = tokio::task::spawn_blocking(move || {
        let s = srv.terminate(Duration::from_secs(10));
        (s, srv)
    })
    .await
    .unwrap();
    assert!(status.0.is_some_and(|s| s.success()), "exited cleanly");
    assert!(
        start.elapsed() < Duration::from_secs(5),
        "{:?}",
        start.elapsed()
    );
    let text = tokio::time::timeout(Duration::from_secs(5), body)
        .await
        .expect("the stream ended")
        .unwrap()
        .expect("the stream ended cleanly");
    assert!(text.contains("queued"), "{text}");
}

/// Item 9: a cancel used to take effect only between sweep points (7.9 s for one large
/// analysis). Now it lands within about a second: at once when this process runs the job, and
/// through the cancel poll when another process does.
async fn cancel_lands_inside_a_long_analysis(db: TestDb) {
    let _machine = exclusive().await;
    let mut long = analysis_doc();
    long["discretization"]["space_elements"] = json!(100);
    long["discretization"]["time_elements"] = json!(32);
    // The same process runs the job.
    let srv = ServeProcess::spawn(&db.url, &["--workers", "1"]);
    let id = submit(&srv, &long).await;
    wait_state(&srv, &id, Duration::from_secs(60), &["running"]).await;
    tokio::time::sleep(Duration::from_millis(1000)).await;
    let start = Instant::now();
    let r = post(&srv, &format!("/v1/jobs/{id}/cancel"), &json!({})).await;
    assert_eq!(r.status(), 202);
    let j = wait_state(
        &srv,
        &id,
        Duration::from_secs(30),
        &["cancelled", "succeeded"],
    )
    .await;
    assert_eq!(j["state"], "cancelled", "the analysis outran the test: {j}");
    let in_process = start.elapsed();
    // Another process runs it: the flag arrives through the database.
    let api = ServeProcess::spawn(&db.url, &["--workers", "0"]);
    let id = submit(&api, &long).await;
    let _worker = WorkerProcess::spawn(&db.url, 0);
    wait_state(&api, &id, Duration::from_secs(60), &["running"]).await;
    tokio::time::sleep(Duration::from_millis(1000)).await;
    let start = Instant::now();
    post(&api, &format!("/v1/jobs/{id}/cancel"), &json!({})).await;
    let j = wait_state(
        &api,
        &id,
        Duration::from_secs(30),
        &["cancelled", "succeeded"],
    )
    .await;
    assert_eq!(j["state"], "cancelled", "{j}");
    let across = start.elapsed();
    assert!(in_process < Duration::from_millis(1500), "{in_process:?}");
    assert!(across < Duration::from_millis(2500), "{across:?}");
}

/// Item 11: what schemathesis found besides 5xx.
async fn requests_that_do_not_fit_the_contract(db: TestDb) {
    let _machine = shared().await;
    let srv = ServeProcess::spawn(&db.url, &["--workers", "0"]);
    // A preset document: its kind comes from the preset (the CLI accepted it, the API said
    // "/kind missing").
    let r = post(&srv, "/v1/jobs", &json!({"preset": "baseline-a"})).await;
    let v: Value = r.json().await.unwrap();
    assert_eq!(v["kind"], "section", "{v}");
    // No Content-Type, or one that merely contains "json".
    let r = srv
        .client
        .post(srv.url("/v1/jobs"))
        .body(json!({"preset": "baseline-a"}).to_string())
        .send()
        .await
        .unwrap();
    assert_problem(r, 415, "unsupported-media-type").await;
    let r = srv
        .client
        .post(srv.url("/v1/jobs"))
        .header("content-type", "text/jsonish")
        .body("{}")
        .send()
        .await
        .unwrap();
    assert_problem(r, 415, "unsupported-media-type").await;
    // An Accept the route cannot satisfy.
    let r = srv
        .client
        .get(srv.url("/v1/jobs"))
        .header("accept", "text/html")
        .send()
        .await
        .unwrap();
    assert_problem(r, 406, "not-acceptable").await;
    let r = srv
        .client
        .get(srv.url("/v1/jobs"))
        .header("accept", "text/html, application/json;q=0.1")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    // A request target past the limit is a problem document too.
    let r = get(&srv, &format!("/v1/jobs?kind={}", "k".repeat(9000))).await;
    assert_problem(r, 414, "uri-too-long").await;
    // Integers past 64 bits are malformed JSON for this API (documented).
    let r = srv
        .client
        .post(srv.url("/v1/jobs"))
        .header("content-type", "application/json")
        .body(r#"{"kind": "section", "derivatives": 123456789012345678901234567890}"#)
        .send()
        .await
        .unwrap();
    assert!(r.status().is_client_error());
}

/// Item 3 on PostgreSQL: a worker stopped (SIGSTOP) inside a write transaction holds the job's
/// row lock. Cancels of that job used to hang > 15 s and exhaust the pool, and the sweeper
/// never took the job over. Now: the API answers within its lock timeout (503 + Retry-After,
/// never 500), other requests are served, and once the server ends the idle transaction the
/// cancel and the sweeper go through.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stuck_transactions_postgres() {
    let _machine = exclusive().await;
    let Some(db) = TestDb::new(Backend::Postgres).await else {
        return;
    };
    let api = ServeProcess::spawn(
        &db.url,
        &[
            "--workers",
            "0",
            "--db-lock-timeout-ms",
            "1000",
            "--db-acquire-timeout-ms",
            "2000",
        ],
    );
    let id = submit(&api, &common::sweep_job(5000)).await;
    let other = submit(&api, &common::sweep_job(2)).await;
    let mut worker =
        WorkerProcess::spawn_with(&db.url, 0, &["--db-idle-in-transaction-timeout-ms", "3000"]);
    wait_state(&api, &id, Duration::from_secs(60), &["running"]).await;
    let probe = sqlx::PgPool::connect(&db.url).await.unwrap();
    // Stop the worker until it is caught inside a transaction (its session shows as idle in
    // transaction with the job row locked).
    let mut caught = false;
    for _ in 0..400 {
        signal(&worker.child, "STOP");
        tokio::time::sleep(Duration::from_millis(30)).await;
        let n: i64 = sqlx::query_scalar(
            "SELECT COUNT(*) FROM pg_stat_activity WHERE application_name = 'rotoropt' \
             AND state = 'idle in transaction' AND datname = current_database()",
        )
        .fetch_one(&probe)
        .await
        .unwrap();
        if n > 0 {
            caught = true;
            break;
        }
        signal(&worker.child, "CONT");
        tokio::time::sleep(Duration::from_millis(7)).await;
    }
    assert!(caught, "never caught the worker inside a transaction");
    // Twelve concurrent cancels: each is answered within the lock timeout, none with 500.
    let cancels: Vec<_> = (0..12)
        .map(|_| {
            let (client, url) = (
                api.client.clone(),
                api.url(&format!("/v1/jobs/{id}/cancel")),
            );
            tokio::spawn(async move {
                let t = Instant::now();
                let r = client.post(url).send().await.unwrap();
                let retry = r.headers().get("retry-after").is_some();
                (r.status().as_u16(), retry, t.elapsed())
            })
        })
        .collect();
    for c in cancels {
        let (status, retry, took) = c.await.unwrap();
        assert!(status == 202 || (status == 503 && retry), "{status}");
        assert!(took < Duration::from_secs(6), "{took:?}");
    }
    // Meanwhile other requests are served.
    assert_eq!(get(&api, &format!("/v1/jobs/{other}")).await.status(), 200);
    assert_eq!(
        post(&api, "/v1/jobs", &common::sweep_job(2)).await.status(),
        202
    );
    assert_eq!(get(&api, "/readyz").await.status(), 200);
    // The server ends the stopped session's transaction; the cancel then goes through and the
    // sweeper takes the job over from the stopped worker once its lease expires.
    let start = Instant::now();
    loop {
        let r = post(&api, &format!("/v1/jobs/{id}/cancel"), &json!({})).await;
        if r.status() == 202 {
            break;
        }
        assert_eq!(r.status(), 503);
        assert!(
            start.elapsed() < Duration::from_secs(15),
            "the lock was never released"
        );
    }
    let j = wait_state(&api, &id, Duration::from_secs(15), &["cancelled"]).await;
    assert_eq!(j["state"], "cancelled");
    signal(&worker.child, "CONT");
    worker.kill9();
}

/// Item 3 on SQLite: a worker stopped inside `BEGIN IMMEDIATE` holds the database's write lock,
/// which SQLite cannot take back. Submissions used to answer 500 "database is locked" after
/// 10 s; now 503 with `Retry-After` after the busy timeout, while reads are served.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stuck_transactions_sqlite() {
    let _machine = exclusive().await;
    use sqlx::ConnectOptions;
    use std::str::FromStr;
    let db = TestDb::new(Backend::Sqlite).await.unwrap();
    let api = ServeProcess::spawn(&db.url, &["--workers", "0", "--db-busy-timeout-ms", "1000"]);
    let id = submit(&api, &common::sweep_job(5000)).await;
    let mut worker = WorkerProcess::spawn(&db.url, 0);
    wait_state(&api, &id, Duration::from_secs(60), &["running"]).await;
    let opts = sqlx::sqlite::SqliteConnectOptions::from_str(&db.url)
        .unwrap()
        .busy_timeout(Duration::ZERO);
    let mut probe = opts.connect().await.unwrap();
    let mut caught = false;
    for _ in 0..400 {
        signal(&worker.child, "STOP");
        tokio::time::sleep(Duration::from_millis(30)).await;
        match sqlx::query("BEGIN IMMEDIATE").execute(&mut probe).await {
            Err(_) => {
                caught = true;
                break;
            }
            Ok(_) => {
                sqlx::query("ROLLBACK").execute(&mut probe).await.unwrap();
            }
        }
        signal(&worker.child, "CONT");
        tokio::time::sleep(Duration::from_millis(7)).await;
    }
    assert!(caught, "never caught the worker holding the write lock");
    let t = Instant::now();
    let r = post(&api, "/v1/jobs", &common::sweep_job(2)).await;
    assert_eq!(r.status(), 503, "{:?}", r.text().await);
    let took = t.elapsed();
    assert!(took < Duration::from_secs(5), "{took:?}");
    let r = post(&api, "/v1/jobs", &common::sweep_job(2)).await;
    assert!(r.headers().get("retry-after").is_some());
    assert_eq!(get(&api, &format!("/v1/jobs/{id}")).await.status(), 200);
    assert_eq!(get(&api, "/readyz").await.status(), 200);
    signal(&worker.child, "CONT");
    let start = Instant::now();
    loop {
        if post(&api, "/v1/jobs", &common::sweep_job(2)).await.status() == 202 {
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(10), "never recovered");
    }
    worker.kill9();
}

on_both_backends!(
    deep_nesting_is_refused_and_the_server_lives,
    expensive_documents_do_not_stall_the_api,
    costly_jobs_are_refused_at_submit,
    event_streams_end_after_the_last_event,
    metrics_labels_are_a_closed_set,
    slow_clients_are_cut_off,
    shutdown_closes_event_streams,
    cancel_lands_inside_a_long_analysis,
    requests_that_do_not_fit_the_contract,
);
