//! Test helpers (zero2prod style): a fresh database per test on SQLite (a temp file) or
//! PostgreSQL (`CREATE DATABASE rotoropt_test_<uuid>` on the server named by
//! `ROTOROPT_TEST_POSTGRES_URL`, dropped afterwards), and `spawn_app` on a random port.
//!
//! When PostgreSQL is unreachable the PostgreSQL variant prints `SKIPPED (no PostgreSQL)` and
//! passes, unless `ROTOROPT_REQUIRE_POSTGRES=1`, when it fails.
#![allow(dead_code)]

use rotoropt::service::{Application, Config, RunningApp};
use serde_json::Value;
use sqlx::Connection;
use std::time::{Duration, Instant};

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Backend {
    Sqlite,
    Postgres,
}

/// A database that exists for one test.
pub struct TestDb {
    pub url: String,
    pub backend: Backend,
    dir: Option<tempfile::TempDir>,
    pg: Option<(String, String)>,
}

fn pg_admin_url() -> String {
    std::env::var("ROTOROPT_TEST_POSTGRES_URL")
        .unwrap_or_else(|_| "postgres://postgres@127.0.0.1:5432/postgres".to_string())
}

fn with_database(url: &str, name: &str) -> String {
    let (base, query) = match url.split_once('?') {
        Some((b, q)) => (b, Some(q)),
        None => (url, None),
    };
    let cut = base
        .rfind('/')
        .filter(|&i| i > "postgres://".len())
        .unwrap_or(base.len());
    let mut out = format!("{}/{}", &base[..cut], name);
    if let Some(q) = query {
        out.push('?');
        out.push_str(q);
    }
    out
}

impl TestDb {
    /// `None` (after printing SKIPPED) when PostgreSQL is wanted but unreachable.
    pub async fn new(backend: Backend) -> Option<TestDb> {
        match backend {
            Backend::Sqlite => {
                let dir = tempfile::tempdir().expect("temp dir");
                let url = format!("sqlite://{}", dir.path().join("rotoropt.db").display());
                Some(TestDb {
                    url,
                    backend,
                    dir: Some(dir),
                    pg: None,
                })
            }
            Backend::Postgres => {
                let admin = pg_admin_url();
                let conn = tokio::time::timeout(
                    Duration::from_secs(5),
                    sqlx::PgConnection::connect(&admin),
                )
                .await;
                let mut conn = match conn {
                    Ok(Ok(c)) => c,
                    other => {
                        let why = match other {
                            Ok(Err(e)) => e.to_string(),
                            _ => "timeout".to_string(),
                        };
                        if std::env::var("ROTOROPT_REQUIRE_POSTGRES").as_deref() == Ok("1") {
                            panic!("PostgreSQL required but unreachable at {admin}: {why}");
                        }
                        eprintln!("SKIPPED (no PostgreSQL): {why}");
                        return None;
                    }
                };
                let name = format!("rotoropt_test_{}", uuid::Uuid::new_v4().simple());
                sqlx::query(sqlx::AssertSqlSafe(format!("CREATE DATABASE {name}")))
                    .execute(&mut conn)
                    .await
                    .expect("create test database");
                let _ = conn.close().await;
                Some(TestDb {
                    url: with_database(&admin, &name),
                    backend,
                    dir: None,
                    pg: Some((admin, name)),
                })
            }
        }
    }

    pub fn sqlite_dir(&self) -> Option<&std::path::Path> {
        self.dir.as_ref().map(|d| d.path())
    }
}

impl Drop for TestDb {
    fn drop(&mut self) {
        if let Some((admin, name)) = self.pg.take() {
            // Drop runs outside async: use a private runtime on its own thread.
            let _ = std::thread::spawn(move || {
                let rt = tokio::runtime::Builder::new_current_thread()
                    .enable_all()
                    .build()
                    .expect("runtime");
                rt.block_on(async {
                    if let Ok(mut c) = sqlx::PgConnection::connect(&admin).await {
                        let _ = sqlx::query(sqlx::AssertSqlSafe(format!(
                            "DROP DATABASE IF EXISTS {name} WITH (FORCE)"
                        )))
                        .execute(&mut c)
                        .await;
                    }
                });
            })
            .join();
        }
    }
}

/// Run `$test(db: TestDb)` once per back end: `mod $test { fn sqlite(); fn postgres(); }`.
#[macro_export]
macro_rules! on_both_backends {
    ($($test:ident),* $(,)?) => {
        $(
            mod $test {
                #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
                async fn sqlite() {
                    if let Some(db) = $crate::common::TestDb::new($crate::common::Backend::Sqlite).await {
                        // A hung test fails instead of holding CI until its hard limit.
                        tokio::time::timeout(std::time::Duration::from_secs(300), super::$test(db))
                            .await
                            .expect("the test did not finish within 300 s");
                    }
                }
                #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
                async fn postgres() {
                    if let Some(db) = $crate::common::TestDb::new($crate::common::Backend::Postgres).await {
                        tokio::time::timeout(std::time::Duration::from_secs(300), super::$test(db))
                            .await
                            .expect("the test did not finish within 300 s");
                    }
                }
            }
        )*
    };
}

/// Fast settings for tests: short leases and polls.
pub fn test_config(db: &TestDb) -> Config {
    let mut c = Config::new(db.url.clone());
    c.bind = Some("127.0.0.1:0".into());
    c.workers = 2;
    c.lease = Duration::from_millis(1500);
    c.heartbeat = Duration::from_millis(200);
    c.sweep_interval = Duration::from_millis(200);
    c.poll_interval = Duration::from_millis(50);
    c.retry_backoff = Duration::from_millis(50);
    c
}

pub struct TestApp {
    pub address: String,
    pub client: reqwest::Client,
    pub running: Option<RunningApp>,
}

/// Start the service on a random port against `db`, with `tweak` applied to the test config.
pub async fn spawn_app(db: &TestDb, tweak: impl FnOnce(&mut Config)) -> TestApp {
    let mut c = test_config(db);
    tweak(&mut c);
    let app = Application::build(c).await.expect("build app");
    let port = app.port().expect("bound");
    let running = app.spawn();
    TestApp {
        address: format!("http://127.0.0.1:{port}"),
        client: reqwest::Client::new(),
        running: Some(running),
    }
}

impl TestApp {
    pub fn url(&self, path: &str) -> String {
        format!("{}{}", self.address, path)
    }

    pub async fn post_json(&self, path: &str, body: &Value) -> reqwest::Response {
        self.client
            .post(self.url(path))
            .json(body)
            .send()
            .await
            .expect("request")
    }

    pub async fn post_raw(&self, path: &str, body: impl Into<reqwest::Body>) -> reqwest::Response {
        self.client
            .post(self.url(path))
            .header("content-type", "application/json")
            .body(body)
            .send()
            .await
            .expect("request")
    }

    pub async fn get(&self, path: &str) -> reqwest::Response {
        self.client
            .get(self.url(path))
            .send()
            .await
            .expect("request")
    }

    pub async fn get_json(&self, path: &str) -> Value {
        let r = self.get(path).await;
        assert!(r.status().is_success(), "GET {path}: {}", r.status());
        r.json().await.expect("json")
    }

    /// Submit a job; returns its id.
    pub async fn submit(&self, spec: &Value) -> String {
        let r = self.post_json("/v1/jobs", spec).await;
        let status = r.status();
        let body: Value = r.json().await.expect("json");
        assert_eq!(status, 202, "submit: {body}");
        body["id"].as_str().expect("id").to_string()
    }

    /// Poll until the job's state satisfies `pred` (panics after `timeout`).
    pub async fn wait_for(
        &self,
        id: &str,
        timeout: Duration,
        pred: impl Fn(&Value) -> bool,
    ) -> Value {
        let start = Instant::now();
        loop {
            let j = self.get_json(&format!("/v1/jobs/{id}")).await;
            if pred(&j) {
                return j;
            }
            assert!(start.elapsed() < timeout, "timed out waiting; last: {j}");
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    pub async fn wait_terminal(&self, id: &str, timeout: Duration) -> Value {
        self.wait_for(id, timeout, |j| {
            matches!(
                j["state"].as_str(),
                Some("succeeded" | "failed" | "cancelled")
            )
        })
        .await
    }

    /// Every stored iteration of a job, following `next_after`.
    pub async fn all_iterations(&self, id: &str) -> Vec<Value> {
        let mut out = Vec::new();
        let mut after: Option<i64> = None;
        loop {
            let q = match after {
                Some(a) => format!("/v1/jobs/{id}/iterations?limit=7&after={a}"),
                None => format!("/v1/jobs/{id}/iterations?limit=7"),
            };
            let page = self.get_json(&q).await;
            out.extend(
                page["iterations"]
                    .as_array()
                    .expect("array")
                    .iter()
                    .cloned(),
            );
            match page["next_after"].as_i64() {
                Some(n) => after = Some(n),
                None => return out,
            }
        }
    }

    pub async fn stop(mut self) {
        if let Some(r) = self.running.take() {
            r.stop().await.expect("clean stop");
        }
    }
}

/// Assert a problem+json response with `status` and `code`; returns the body.
pub async fn assert_problem(r: reqwest::Response, status: u16, code: &str) -> Value {
    assert_eq!(r.status().as_u16(), status, "status");
    let ct = r
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or_default()
        .to_string();
    assert_eq!(ct, "application/problem+json");
    let body: Value = r.json().await.expect("problem json");
    assert_eq!(body["code"], code, "{body}");
    assert_eq!(body["status"], status, "{body}");
    body
}

/// The spar of the paper's box (section brief's JSON contract), with θ1 as design variable.
pub fn spar() -> Value {
    serde_json::json!({
        "box": {"outer_width": 0.10668, "outer_height": 0.05588},
        "material": {"e1": 1.4196e11, "e2": 9.79e9, "g12": 6.0e9, "nu12": 0.42, "density": 1600},
        "ply_thickness": 0.000127,
        "angle_convention": "contour",
        "walls": {
            "top": "[0_3/(theta1/-theta1)_3/(45/-45)_2]_s",
            "bottom": "[0_3/(theta1/-theta1)_3/(45/-45)_2]_s",
            "left": "[0_3/(15/-15)_3/(45/-45)_2]_s",
            "right": "[0_3/(15/-15)_3/(45/-45)_2]_s"
        },
        "design_variables": {"theta1": 15.0}
    })
}

/// A sweep of the section over `n` values of θ1: `n` iterations, one per grid point.
pub fn sweep_job(n: usize) -> Value {
    let values: Vec<f64> = (0..n).map(|i| 90.0 * i as f64 / n.max(1) as f64).collect();
    serde_json::json!({
        "kind": "sweep",
        "of": "section",
        "spar": spar(),
        "sweep": {"variable": "theta1", "values": values}
    })
}

/// A `rotoropt worker` child process, killed (SIGKILL) when dropped.
pub struct WorkerProcess {
    pub child: std::process::Child,
}

impl WorkerProcess {
    pub fn spawn(db_url: &str, iteration_delay_ms: u64) -> WorkerProcess {
        Self::spawn_with(db_url, iteration_delay_ms, &[])
    }

    /// [`Self::spawn`] with further command-line arguments.
    pub fn spawn_with(db_url: &str, iteration_delay_ms: u64, extra: &[&str]) -> WorkerProcess {
        let child = std::process::Command::new(env!("CARGO_BIN_EXE_rotoropt"))
            .args([
                "worker",
                "--database-url",
                db_url,
                "--workers",
                "1",
                "--lease-ms",
                "1500",
                "--heartbeat-ms",
                "200",
                "--sweep-ms",
                "200",
                "--poll-ms",
                "50",
                "--retry-backoff-ms",
                "50",
                "--iteration-delay-ms",
                &iteration_delay_ms.to_string(),
            ])
            .args(extra)
            .env("ROTOROPT_LOG", "warn")
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::inherit())
            .spawn()
            .expect("spawn rotoropt worker");
        WorkerProcess { child }
    }

    /// `kill -9`: no chance to release the lease.
    pub fn kill9(&mut self) {
        self.child.kill().expect("SIGKILL");
        let _ = self.child.wait();
    }
}

impl Drop for WorkerProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A `rotoropt serve` child process on a random port (`--bind 127.0.0.1:0`), killed when
/// dropped. Its stderr is read on a thread (the port comes from the "listening" line) and kept
/// for assertions.
pub struct ServeProcess {
    pub child: std::process::Child,
    pub address: String,
    pub client: reqwest::Client,
    pub log: std::sync::Arc<std::sync::Mutex<String>>,
}

impl ServeProcess {
    pub fn spawn(db_url: &str, extra: &[&str]) -> ServeProcess {
        use std::io::BufRead;
        let mut args = vec![
            "serve",
            "--bind",
            "127.0.0.1:0",
            "--database-url",
            db_url,
            "--lease-ms",
            "1500",
            "--heartbeat-ms",
            "200",
            "--sweep-ms",
            "200",
            "--poll-ms",
            "50",
            "--retry-backoff-ms",
            "50",
        ];
        args.extend_from_slice(extra);
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_rotoropt"))
            .args(&args)
            .env("ROTOROPT_LOG", "info")
            .env("NO_COLOR", "1")
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("spawn rotoropt serve");
        let stderr = child.stderr.take().expect("stderr");
        let log = std::sync::Arc::new(std::sync::Mutex::new(String::new()));
        let (tx, rx) = std::sync::mpsc::channel::<u16>();
        let sink = log.clone();
        std::thread::spawn(move || {
            for line in std::io::BufReader::new(stderr)
                .lines()
                .map_while(Result::ok)
            {
                if line.contains("listening") {
                    if let Some(p) = line
                        .split("port=")
                        .nth(1)
                        .and_then(|t| t.split(|c: char| !c.is_ascii_digit()).next())
                        .and_then(|d| d.parse().ok())
                    {
                        let _ = tx.send(p);
                    }
                }
                if let Ok(mut l) = sink.lock() {
                    l.push_str(&line);
                    l.push('\n');
                }
            }
        });
        let port = rx
            .recv_timeout(Duration::from_secs(60))
            .unwrap_or_else(|_| panic!("rotoropt serve did not start: {}", log.lock().unwrap()));
        ServeProcess {
            child,
            address: format!("http://127.0.0.1:{port}"),
            client: reqwest::Client::new(),
            log,
        }
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{}", self.address, path)
    }

    /// Is the process still running?
    pub fn alive(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }

    /// SIGTERM, then wait up to `within` for the process to exit; its exit status.
    pub fn terminate(&mut self, within: Duration) -> Option<std::process::ExitStatus> {
        signal(&self.child, "TERM");
        let start = Instant::now();
        while start.elapsed() < within {
            if let Ok(Some(s)) = self.child.try_wait() {
                return Some(s);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        None
    }
}

impl Drop for ServeProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Send a signal (`TERM`, `STOP`, `CONT`) to a child process with kill(1).
pub fn signal(child: &std::process::Child, name: &str) {
    let _ = std::process::Command::new("kill")
        .args([format!("-{name}"), child.id().to_string()])
        .status();
}
