//! Service settings with documented defaults (the CLI maps flags and `ROTOROPT_*` environment
//! variables onto this struct; tests build it directly with short leases).

use std::time::Duration;

/// Settings of one `serve` or `worker` process.
#[derive(Debug, Clone)]
pub struct Config {
    /// `sqlite:PATH` / `sqlite://PATH` (created if missing) or `postgres://…`.
    pub database_url: String,
    /// Address the API listens on; `None` = workers only (`rotoropt worker`).
    pub bind: Option<String>,
    /// Worker threads running jobs (0 = API only). Default: one per core.
    pub workers: usize,
    /// How long a claim is valid without a heartbeat (default 30 s).
    pub lease: Duration,
    /// How often the heartbeat renews the lease and reads the cancel flag (default 5 s).
    pub heartbeat: Duration,
    /// How often the sweeper looks for expired leases (default 5 s).
    pub sweep_interval: Duration,
    /// How often an idle worker polls the queue (default 500 ms; submissions in the same process
    /// wake workers at once).
    pub poll_interval: Duration,
    /// Claims per job before a lost lease fails it (default 3).
    pub max_attempts: i64,
    /// Delay before a `retrying` job may be claimed again (default 1 s).
    pub retry_backoff: Duration,
    /// Sleep after every stored iteration (default 0). A real throttle for tests and demos that
    /// need slow jobs (`--iteration-delay-ms`); it does not change any result.
    pub iteration_delay: Duration,
    /// Largest accepted `POST /v1/jobs` body (default 8 MiB; larger → 413). Huge arrays below
    /// this limit reach the job validator, which answers 422.
    pub max_body_bytes: usize,
    /// Largest accepted `POST /v1/sections/evaluate` body (default 64 KiB).
    pub max_section_body_bytes: usize,
    /// Largest estimated CPU time of one job, seconds (default 3600; [`crate::job::cost`]).
    pub max_job_cpu_seconds: f64,
    /// Largest estimated result of one job, bytes (default 64 MiB).
    pub max_result_bytes: f64,
    /// Longest a client may take to send a request's headers (default 10 s).
    pub header_read_timeout: Duration,
    /// Longest a client may take to send a request body (default 30 s).
    pub body_read_timeout: Duration,
    /// Longest a request may take before it is answered 503 (default 30 s; event streams
    /// count until their headers are sent).
    pub request_timeout: Duration,
    /// Open connections at most; more are closed at once (default 1024).
    pub max_connections: usize,
    /// Open event streams at most; more are answered 503 (default 256).
    pub max_event_streams: usize,
    /// How long shutdown waits for open requests and streams (default 10 s).
    pub shutdown_grace: Duration,
    /// How often a running job's cancel flag is read from the database, besides the
    /// heartbeat (default 500 ms; a cancel in the same process lands at once).
    pub cancel_poll: Duration,
    /// Database timeouts.
    pub db: DbSettings,
    /// When requests need an API key (default `auto`: off a loopback bind, or once a key exists).
    pub auth: crate::service::auth::AuthMode,
    /// Browser origins allowed by CORS (none by default).
    pub cors_origins: Vec<String>,
    /// Hosts a webhook may be delivered to (none by default: webhooks are refused).
    pub webhook_allow: Vec<String>,
    /// Delay before the first webhook retry; doubled each attempt (default 2 s).
    pub webhook_retry: Duration,
    /// Delivery attempts per webhook (default 5).
    pub webhook_attempts: i64,
    /// Queued or retrying jobs per tenant at most (default 1000; more → 429).
    pub max_queued_per_tenant: i64,
    /// Running jobs per tenant at most (0 = no limit); the others wait in the queue.
    pub max_running_per_tenant: i64,
    /// Requests per second per key, sustained (0 = no limit; default 50) …
    pub rate_limit_per_s: f64,
    /// … with bursts up to this many (default 100).
    pub rate_limit_burst: f64,
    /// Wall time a job may run before it fails with code `timeout` (None = no limit).
    pub job_timeout: Option<Duration>,
}

/// Timeouts of the database sessions: no request waits long on a busy or stuck store; it gets
/// 503 with `Retry-After` instead.
#[derive(Debug, Clone, PartialEq)]
pub struct DbSettings {
    /// Longest wait for a pooled connection (default 5 s).
    pub acquire_timeout: Duration,
    /// SQLite: how long a writer waits for the write lock (default 5 s).
    pub busy_timeout: Duration,
    /// PostgreSQL `statement_timeout` (default 30 s).
    pub statement_timeout: Duration,
    /// PostgreSQL `lock_timeout`: the longest a statement waits for a row lock (default 3 s).
    pub lock_timeout: Duration,
    /// PostgreSQL `idle_in_transaction_session_timeout`: a session that holds a transaction
    /// open this long without a statement (a stopped worker) is ended, and its locks released
    /// (default 10 s).
    pub idle_in_transaction_timeout: Duration,
    /// Connections per pool (default 10).
    pub max_connections: u32,
}

impl Default for DbSettings {
    fn default() -> Self {
        Self {
            acquire_timeout: Duration::from_secs(5),
            busy_timeout: Duration::from_secs(5),
            statement_timeout: Duration::from_secs(30),
            lock_timeout: Duration::from_secs(3),
            idle_in_transaction_timeout: Duration::from_secs(10),
            max_connections: 10,
        }
    }
}

impl Config {
    /// Defaults for `database_url`, API on `bind`.
    pub fn new(database_url: impl Into<String>) -> Self {
        Self {
            database_url: database_url.into(),
            bind: Some("127.0.0.1:8080".to_string()),
            workers: default_workers(),
            lease: Duration::from_secs(30),
            heartbeat: Duration::from_secs(5),
            sweep_interval: Duration::from_secs(5),
            poll_interval: Duration::from_millis(500),
            max_attempts: 3,
            retry_backoff: Duration::from_secs(1),
            iteration_delay: Duration::ZERO,
            max_body_bytes: 8 << 20,
            max_section_body_bytes: 64 << 10,
            max_job_cpu_seconds: 3600.0,
            max_result_bytes: (64u64 << 20) as f64,
            header_read_timeout: Duration::from_secs(10),
            body_read_timeout: Duration::from_secs(30),
            request_timeout: Duration::from_secs(30),
            max_connections: 1024,
            max_event_streams: 256,
            shutdown_grace: Duration::from_secs(10),
            cancel_poll: Duration::from_millis(500),
            db: DbSettings::default(),
            auth: crate::service::auth::AuthMode::Auto,
            cors_origins: Vec::new(),
            webhook_allow: Vec::new(),
            webhook_retry: Duration::from_secs(2),
            webhook_attempts: 5,
            max_queued_per_tenant: 1000,
            max_running_per_tenant: 0,
            rate_limit_per_s: 50.0,
            rate_limit_burst: 100.0,
            job_timeout: None,
        }
    }

    /// Reject settings under which leases could expire while the worker is alive.
    pub fn validate(&self) -> Result<(), String> {
        if self.heartbeat >= self.lease {
            return Err(format!(
                "heartbeat interval ({} ms) must be shorter than the lease ({} ms)",
                self.heartbeat.as_millis(),
                self.lease.as_millis()
            ));
        }
        if self.max_attempts < 1 {
            return Err("max attempts must be at least 1".into());
        }
        if self.poll_interval.is_zero() || self.sweep_interval.is_zero() {
            return Err("poll and sweep intervals must be positive".into());
        }
        if self.cancel_poll.is_zero() {
            return Err("the cancel poll interval must be positive".into());
        }
        if !(self.max_job_cpu_seconds > 0.0 && self.max_result_bytes > 0.0) {
            return Err("the job cost and result limits must be positive".into());
        }
        if self.max_connections == 0 || self.max_event_streams == 0 {
            return Err("the connection and event-stream limits must be positive".into());
        }
        if self.db.max_connections == 0 {
            return Err("the database pool needs at least one connection".into());
        }
        if self.max_queued_per_tenant < 1 || self.max_running_per_tenant < 0 {
            return Err("the per-tenant queue limit must be at least 1 (running: 0 = none)".into());
        }
        if !(self.rate_limit_per_s >= 0.0 && self.rate_limit_burst >= 1.0) {
            return Err("the rate limit must be non-negative with a burst of at least 1".into());
        }
        if self.webhook_attempts < 1 {
            return Err("webhooks need at least one delivery attempt".into());
        }
        for o in &self.cors_origins {
            if axum::http::HeaderValue::from_str(o).is_err()
                || !(o.starts_with("http://") || o.starts_with("https://"))
            {
                return Err(format!("CORS origin `{o}` must be an http(s) origin such as https://portal.example.com"));
            }
        }
        Ok(())
    }
}

impl Config {
    /// Is the bind address a loopback address (127.0.0.0/8, ::1, localhost)?
    pub fn binds_loopback(&self) -> bool {
        let Some(bind) = &self.bind else {
            return true;
        };
        let host = bind
            .rsplit_once(':')
            .map_or(bind.as_str(), |(h, _)| h)
            .trim_start_matches('[')
            .trim_end_matches(']');
        host == "localhost"
            || host
                .parse::<std::net::IpAddr>()
                .is_ok_and(|ip| ip.is_loopback())
    }
}

/// One worker per core.
pub fn default_workers() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}
