//! Tenants, API keys, quotas, webhooks and CORS against the real binary (`rotoropt serve` and
//! `rotoropt keys` as child processes), on SQLite and PostgreSQL (the tenants issue, #22).

mod common;

use common::{assert_problem, Backend, ServeProcess, TestDb, WorkerProcess};
use serde_json::{json, Value};
use std::time::{Duration, Instant};

/// `rotoropt keys create`: the key is the last line of stdout.
fn create_key(db: &TestDb, tenant: &str, admin: bool) -> String {
    let mut args = vec![
        "keys",
        "create",
        "--tenant",
        tenant,
        "--database-url",
        &db.url,
    ];
    if admin {
        args.push("--admin");
    }
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_rotoropt"))
        .args(&args)
        .output()
        .expect("rotoropt keys create");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .last()
        .unwrap()
        .to_string()
}

fn keys_cli(db: &TestDb, args: &[&str]) -> std::process::Output {
    let mut all = vec!["keys"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--database-url", &db.url]);
    std::process::Command::new(env!("CARGO_BIN_EXE_rotoropt"))
        .args(&all)
        .output()
        .expect("rotoropt keys")
}

fn key_id(token: &str) -> &str {
    &token[3..15]
}

struct Client<'a> {
    srv: &'a ServeProcess,
    key: Option<String>,
}

impl Client<'_> {
    fn req(&self, m: reqwest::Method, path: &str) -> reqwest::RequestBuilder {
        let r = self.srv.client.request(m, self.srv.url(path));
        match &self.key {
            Some(k) => r.bearer_auth(k),
            None => r,
        }
    }
    async fn get(&self, path: &str) -> reqwest::Response {
        self.req(reqwest::Method::GET, path).send().await.unwrap()
    }
    async fn post(&self, path: &str, body: &Value) -> reqwest::Response {
        self.req(reqwest::Method::POST, path)
            .json(body)
            .send()
            .await
            .unwrap()
    }
    async fn delete(&self, path: &str) -> reqwest::Response {
        self.req(reqwest::Method::DELETE, path)
            .send()
            .await
            .unwrap()
    }
    async fn submit(&self, body: &Value) -> String {
        let r = self.post("/v1/jobs", body).await;
        let status = r.status();
        let v: Value = r.json().await.unwrap();
        assert_eq!(status, 202, "{v}");
        v["id"].as_str().unwrap().to_string()
    }
    async fn wait_terminal(&self, id: &str, within: Duration) -> Value {
        let start = Instant::now();
        loop {
            let j: Value = self
                .get(&format!("/v1/jobs/{id}"))
                .await
                .json()
                .await
                .unwrap();
            if ["succeeded", "failed", "cancelled"].contains(&j["state"].as_str().unwrap_or("")) {
                return j;
            }
            assert!(start.elapsed() < within, "{j}");
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }
}

async fn keys_authenticate_and_can_be_revoked(db: TestDb) {
    let member = create_key(&db, "team-a", false);
    let admin = create_key(&db, "ops", true);
    let srv = ServeProcess::spawn(&db.url, &["--workers", "0"]);
    let anon = Client {
        srv: &srv,
        key: None,
    };
    let r = anon.get("/v1/jobs").await;
    assert!(r.headers().get("www-authenticate").is_some());
    assert_problem(r, 401, "unauthorized").await;
    let forged = Client {
        srv: &srv,
        key: Some(format!("rk_{}_{}", key_id(&member), "0".repeat(64))),
    };
    assert_problem(forged.get("/v1/jobs").await, 401, "unauthorized").await;
    let a = Client {
        srv: &srv,
        key: Some(member.clone()),
    };
    assert_eq!(a.get("/v1/jobs").await.status(), 200);
    // Open routes stay open; the metrics need an admin.
    assert_eq!(anon.get("/healthz").await.status(), 200);
    assert_eq!(anon.get("/readyz").await.status(), 200);
    assert_eq!(anon.get("/openapi.json").await.status(), 200);
    assert_problem(a.get("/metrics").await, 403, "forbidden").await;
    let ops = Client {
        srv: &srv,
        key: Some(admin),
    };
    assert_eq!(ops.get("/metrics").await.status(), 200);
    // Revoked: refused at once (the cache only covers whether keys exist).
    let out = keys_cli(&db, &["revoke", key_id(&member)]);
    assert!(out.status.success());
    assert_problem(a.get("/v1/jobs").await, 401, "unauthorized").await;
    let listed = String::from_utf8(keys_cli(&db, &["list"]).stdout).unwrap();
    assert!(
        listed.contains(key_id(&member)) && listed.contains("team-a"),
        "{listed}"
    );
    assert!(!listed.contains(&member[16..]), "the list shows no secret");
}

async fn tenants_see_only_their_own_jobs(db: TestDb) {
    let a_key = create_key(&db, "team-a", false);
    let b_key = create_key(&db, "team-b", false);
    let admin = create_key(&db, "ops", true);
    let srv = ServeProcess::spawn(&db.url, &["--workers", "1"]);
    let a = Client {
        srv: &srv,
        key: Some(a_key.clone()),
    };
    let b = Client {
        srv: &srv,
        key: Some(b_key),
    };
    let ops = Client {
        srv: &srv,
        key: Some(admin),
    };
    let ja = a.submit(&common::sweep_job(2)).await;
    let jb = b.submit(&common::sweep_job(2)).await;
    a.wait_terminal(&ja, Duration::from_secs(60)).await;
    // B cannot see, stream, cancel or delete A's job: 404 on every route.
    for path in [
        format!("/v1/jobs/{ja}"),
        format!("/v1/jobs/{ja}/iterations"),
        format!("/v1/jobs/{ja}/events"),
    ] {
        assert_problem(b.get(&path).await, 404, "not-found").await;
    }
    assert_problem(
        b.post(&format!("/v1/jobs/{ja}/cancel"), &json!({})).await,
        404,
        "not-found",
    )
    .await;
    assert_problem(b.delete(&format!("/v1/jobs/{ja}")).await, 404, "not-found").await;
    let listed: Value = b.get("/v1/jobs").await.json().await.unwrap();
    let ids: Vec<&str> = listed["jobs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j["id"].as_str().unwrap())
        .collect();
    assert_eq!(ids, vec![jb.as_str()]);
    assert_problem(b.get("/v1/jobs?tenant=team-a").await, 403, "forbidden").await;
    // The admin sees both, filters by tenant, and reads the audit trail.
    let all: Value = ops.get("/v1/jobs").await.json().await.unwrap();
    assert_eq!(all["jobs"].as_array().unwrap().len(), 2);
    let only_a: Value = ops
        .get("/v1/jobs?tenant=team-a")
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(only_a["jobs"][0]["id"], json!(ja));
    assert_eq!(only_a["jobs"].as_array().unwrap().len(), 1);
    let seen: Value = ops
        .get(&format!("/v1/jobs/{ja}"))
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(seen["tenant"], "team-a");
    assert_eq!(seen["audit"][0]["action"], "submitted");
    assert_eq!(seen["audit"][0]["key_id"], json!(key_id(&a_key)));
    // A deletes its finished job; the audit keeps the deletion.
    assert_eq!(a.delete(&format!("/v1/jobs/{ja}")).await.status(), 204);
    assert_problem(a.get(&format!("/v1/jobs/{ja}")).await, 404, "not-found").await;
    // Idempotency keys are per tenant: the same key in two tenants makes two jobs.
    let with_key = |c: &Client<'_>| {
        c.req(reqwest::Method::POST, "/v1/jobs")
            .header("idempotency-key", "nightly-1")
            .json(&common::sweep_job(3))
    };
    let ra: Value = with_key(&a).send().await.unwrap().json().await.unwrap();
    let rb: Value = with_key(&b).send().await.unwrap().json().await.unwrap();
    assert_ne!(ra["id"], rb["id"]);
    let again: Value = with_key(&a).send().await.unwrap().json().await.unwrap();
    assert_eq!(again["id"], ra["id"]);
}

async fn quotas_and_rate_limits_answer_429(db: TestDb) {
    let key = create_key(&db, "team-a", false);
    let srv = ServeProcess::spawn(
        &db.url,
        &[
            "--workers",
            "0",
            "--max-queued-per-tenant",
            "2",
            "--rate-limit-per-s",
            "2",
            "--rate-limit-burst",
            "6",
        ],
    );
    let a = Client {
        srv: &srv,
        key: Some(key),
    };
    a.submit(&common::sweep_job(2)).await;
    a.submit(&common::sweep_job(2)).await;
    let r = a.post("/v1/jobs", &common::sweep_job(2)).await;
    assert!(r.headers().get("retry-after").is_some());
    let p = assert_problem(r, 429, "too-many-requests").await;
    assert!(p["detail"].as_str().unwrap().contains("queued"), "{p}");
    // The bucket (6 tokens, 2/s) runs dry within a quick burst.
    let mut limited = None;
    for _ in 0..10 {
        let r = a.get("/v1/jobs").await;
        if r.status() == 429 {
            limited = Some(r);
            break;
        }
    }
    let r = limited.expect("the rate limit answered 429");
    assert!(r.headers().get("retry-after").is_some());
    assert_problem(r, 429, "too-many-requests").await;
}

async fn a_job_over_its_time_limit_fails_with_timeout(db: TestDb) {
    let key = create_key(&db, "team-a", false);
    let srv = ServeProcess::spawn(&db.url, &["--workers", "0"]);
    let a = Client {
        srv: &srv,
        key: Some(key),
    };
    let id = a.submit(&common::sweep_job(40)).await;
    let _w = WorkerProcess::spawn_with(&db.url, 200, &["--job-timeout-s", "1.5"]);
    let j = a.wait_terminal(&id, Duration::from_secs(60)).await;
    assert_eq!(j["state"], "failed", "{j}");
    assert_eq!(j["error"]["code"], "timeout", "{j}");
    let its: Value = a
        .get(&format!("/v1/jobs/{id}/iterations"))
        .await
        .json()
        .await
        .unwrap();
    let n = its["iterations"].as_array().unwrap().len();
    assert!(
        (1..40).contains(&n),
        "the iterations before the limit are kept: {n}"
    );
}

/// A receiver that answers 500 to its first delivery and 200 after, recording each request.
async fn receiver() -> (
    String,
    std::sync::Arc<std::sync::Mutex<Vec<(axum::http::HeaderMap, String)>>>,
) {
    use axum::routing::post;
    let seen = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let log = seen.clone();
    let app = axum::Router::new().route(
        "/hook",
        post(move |headers: axum::http::HeaderMap, body: String| {
            let log = log.clone();
            async move {
                let mut l = log.lock().unwrap();
                l.push((headers, body));
                if l.len() == 1 {
                    axum::http::StatusCode::INTERNAL_SERVER_ERROR
                } else {
                    axum::http::StatusCode::OK
                }
            }
        }),
    );
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    tokio::spawn(async move { axum::serve(listener, app).await.unwrap() });
    (format!("http://127.0.0.1:{}/hook", addr.port()), seen)
}

async fn webhooks_are_signed_and_retried(db: TestDb) {
    use hmac::{KeyInit, Mac};
    let key = create_key(&db, "team-a", false);
    let secret = String::from_utf8(keys_cli(&db, &["webhook-secret", "--tenant", "team-a"]).stdout)
        .unwrap()
        .trim()
        .to_string();
    let (url, seen) = receiver().await;
    let srv = ServeProcess::spawn(
        &db.url,
        &[
            "--workers",
            "1",
            "--webhook-allow",
            "127.0.0.1",
            "--webhook-retry-ms",
            "200",
        ],
    );
    let a = Client {
        srv: &srv,
        key: Some(key),
    };
    // Hosts off the allow list are refused at submit, naming the field.
    let mut bad = common::sweep_job(2);
    bad["notify"] = json!({"url": "http://example.com/hook"});
    let p = assert_problem(a.post("/v1/jobs", &bad).await, 422, "validation-failed").await;
    assert_eq!(p["errors"][0]["path"], "/notify/url");
    let mut job = common::sweep_job(2);
    job["notify"] = json!({ "url": url });
    let id = a.submit(&job).await;
    a.wait_terminal(&id, Duration::from_secs(60)).await;
    let start = Instant::now();
    let j = loop {
        let j: Value = a.get(&format!("/v1/jobs/{id}")).await.json().await.unwrap();
        if j["notify"]["state"] == "delivered" {
            break j;
        }
        assert!(start.elapsed() < Duration::from_secs(30), "{j}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    let deliveries = j["notify"]["deliveries"].as_array().unwrap();
    assert_eq!(deliveries.len(), 2, "{j}");
    assert_eq!(deliveries[0]["status_code"], 500);
    assert_eq!(deliveries[1]["status_code"], 200);
    let got = seen.lock().unwrap().clone();
    assert_eq!(got.len(), 2);
    let (headers, body) = &got[1];
    let summary: Value = serde_json::from_str(body).unwrap();
    assert_eq!(summary["id"], json!(id));
    assert_eq!(summary["state"], "succeeded");
    // Verify the signature as a receiver would: HMAC-SHA256(secret, "<timestamp>.<body>").
    let ts = headers["x-rotoropt-timestamp"].to_str().unwrap();
    let sig = headers["x-rotoropt-signature"].to_str().unwrap();
    let mut mac =
        hmac::Hmac::<sha2::Sha256>::new_from_slice(&hex::decode(&secret).unwrap()).unwrap();
    mac.update(format!("{ts}.{body}").as_bytes());
    let expected = hex::decode(sig.strip_prefix("sha256=").unwrap()).unwrap();
    assert!(mac.verify_slice(&expected).is_ok(), "signature verifies");
}

async fn cors_answers_allowed_origins_only(db: TestDb) {
    let srv = ServeProcess::spawn(
        &db.url,
        &[
            "--workers",
            "0",
            "--cors-origin",
            "https://portal.example.com",
        ],
    );
    let preflight = |origin: &'static str| {
        srv.client
            .request(reqwest::Method::OPTIONS, srv.url("/v1/jobs"))
            .header("origin", origin)
            .header("access-control-request-method", "POST")
            .header(
                "access-control-request-headers",
                "authorization, content-type",
            )
            .send()
    };
    let ok = preflight("https://portal.example.com").await.unwrap();
    assert!(ok.status().is_success(), "{}", ok.status());
    assert_eq!(
        ok.headers()["access-control-allow-origin"],
        "https://portal.example.com"
    );
    let other = preflight("https://evil.example.com").await.unwrap();
    assert!(other.headers().get("access-control-allow-origin").is_none());
}

/// The key string is nowhere in the database or the server's log after it has been used.
async fn the_key_is_stored_nowhere(db: TestDb) {
    let key = create_key(&db, "team-a", false);
    let secret = key[16..].to_string();
    {
        let srv = ServeProcess::spawn(&db.url, &["--workers", "1"]);
        let a = Client {
            srv: &srv,
            key: Some(key.clone()),
        };
        let id = a.submit(&common::sweep_job(2)).await;
        a.wait_terminal(&id, Duration::from_secs(60)).await;
        let log = srv.log.lock().unwrap().clone();
        assert!(!log.contains(&secret), "the log holds the key");
    }
    match db.backend {
        Backend::Sqlite => {
            let dir = db.sqlite_dir().unwrap();
            for entry in std::fs::read_dir(dir).unwrap() {
                let bytes = std::fs::read(entry.unwrap().path()).unwrap();
                let text = String::from_utf8_lossy(&bytes);
                assert!(!text.contains(&secret), "the database file holds the key");
            }
        }
        Backend::Postgres => {
            let pool = sqlx::PgPool::connect(&db.url).await.unwrap();
            for table in [
                "api_keys",
                "tenants",
                "jobs",
                "job_audit",
                "job_events",
                "job_iterations",
            ] {
                let rows: Vec<String> = sqlx::query_scalar(sqlx::AssertSqlSafe(format!(
                    "SELECT t::text FROM {table} t"
                )))
                .fetch_all(&pool)
                .await
                .unwrap();
                assert!(
                    rows.iter().all(|r| !r.contains(&secret)),
                    "{table} holds the key"
                );
            }
        }
    }
}

/// A non-loopback bind without keys refuses to start unless `--auth off` is given.
async fn an_open_bind_needs_keys(db: TestDb) {
    let run = |extra: &[&str]| {
        let mut args = vec![
            "serve",
            "--bind",
            "0.0.0.0:0",
            "--database-url",
            &db.url,
            "--workers",
            "0",
        ];
        args.extend_from_slice(extra);
        std::process::Command::new(env!("CARGO_BIN_EXE_rotoropt"))
            .args(&args)
            .env("ROTOROPT_LOG", "warn")
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let mut refused = run(&[]);
    let start = Instant::now();
    while refused.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(20) {
            let _ = refused.kill();
            panic!("serve on 0.0.0.0 without keys did not refuse to start");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let out = refused.wait_with_output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("refusing") && err.contains("keys create"),
        "{err}"
    );
    // With --auth off it starts (and warns).
    let mut child = run(&["--auth", "off"]);
    std::thread::sleep(Duration::from_millis(1500));
    assert!(child.try_wait().unwrap().is_none(), "it started");
    let _ = child.kill();
    let out = child.wait_with_output().unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("authentication is off"));
    // With a key it starts under authentication.
    create_key(&db, "team-a", false);
    let mut child = run(&[]);
    std::thread::sleep(Duration::from_millis(1500));
    assert!(child.try_wait().unwrap().is_none(), "it started with a key");
    let _ = child.kill();
    let _ = child.wait();
}

on_both_backends!(
    keys_authenticate_and_can_be_revoked,
    tenants_see_only_their_own_jobs,
    quotas_and_rate_limits_answer_429,
    a_job_over_its_time_limit_fails_with_timeout,
    webhooks_are_signed_and_retried,
    cors_answers_allowed_origins_only,
    the_key_is_stored_nowhere,
    an_open_bind_needs_keys,
);
