//! `rotoropt`: thin CLI over the library (DESIGN.md §3.4).
//!
//! `serve` (API + workers), `worker` (workers only), `run JOB.json` (local run: progress on
//! stderr, result JSON on stdout), `section SPEC.json [--derivatives]`, `presets [NAME]`,
//! `migrate`. Every failure is a message on stderr and a non-zero exit code, never a panic.

use clap::{Args, Parser, Subcommand};
use rotoropt::job::{self, JobObserver, ObserverError};
use rotoropt::service::{Application, Config};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

#[derive(Parser)]
#[command(
    name = "rotoropt",
    version,
    about = "Aeroelastic optimization of composite helicopter rotors (Ganguli & Chopra 1995)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Serve the HTTP API and run workers.
    Serve {
        #[arg(long, env = "ROTOROPT_BIND", default_value = "127.0.0.1:8080")]
        bind: String,
        #[arg(
            long,
            env = "ROTOROPT_DATABASE_URL",
            default_value = "sqlite://rotoropt.db"
        )]
        database_url: String,
        #[command(flatten)]
        limits: HttpArgs,
        #[command(flatten)]
        work: WorkArgs,
    },
    /// Run workers only, against a shared database.
    Worker {
        #[arg(long, env = "ROTOROPT_DATABASE_URL")]
        database_url: String,
        #[command(flatten)]
        work: WorkArgs,
    },
    /// Run a job file locally and print its result JSON.
    Run {
        job: PathBuf,
        /// Write the result here instead of stdout.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Evaluate a spar section (the `section` job) and print its constants.
    Section {
        spec: PathBuf,
        /// Also print dD/dθ.
        #[arg(long)]
        derivatives: bool,
    },
    /// List the built-in designs, or print one as a job document.
    Presets { name: Option<String> },
    /// Apply the database migrations and exit.
    Migrate {
        #[arg(long, env = "ROTOROPT_DATABASE_URL")]
        database_url: String,
    },
    /// Manage API keys (they authenticate requests; docs/service.md, "Security model").
    Keys {
        #[command(subcommand)]
        command: KeysCommand,
    },
}

#[derive(Subcommand)]
enum KeysCommand {
    /// Create a key for a tenant (the tenant is created with its webhook secret if new). The
    /// key is printed once, as the last line of standard output; only its hash is stored.
    Create {
        /// The tenant the key acts for (letters, digits, `-`, `_`).
        #[arg(long)]
        tenant: String,
        /// An admin key: every tenant's jobs, the metrics and the audit trail.
        #[arg(long)]
        admin: bool,
        /// The tenant's CPU budget for one job, estimated seconds (larger jobs get 429).
        #[arg(long)]
        job_budget_s: Option<f64>,
        #[arg(
            long,
            env = "ROTOROPT_DATABASE_URL",
            default_value = "sqlite://rotoropt.db"
        )]
        database_url: String,
    },
    /// List the keys: id, tenant, role, created, last used, revoked.
    List {
        #[arg(
            long,
            env = "ROTOROPT_DATABASE_URL",
            default_value = "sqlite://rotoropt.db"
        )]
        database_url: String,
    },
    /// Revoke a key by its id (the 12 hex digits after `rk_`).
    Revoke {
        /// The key's id.
        id: String,
        #[arg(
            long,
            env = "ROTOROPT_DATABASE_URL",
            default_value = "sqlite://rotoropt.db"
        )]
        database_url: String,
    },
    /// Print a tenant's webhook signing secret (hex).
    WebhookSecret {
        #[arg(long)]
        tenant: String,
        #[arg(
            long,
            env = "ROTOROPT_DATABASE_URL",
            default_value = "sqlite://rotoropt.db"
        )]
        database_url: String,
    },
}

#[derive(Args)]
struct WorkArgs {
    /// Worker threads (default: one per core; 0 = none).
    #[arg(long, env = "ROTOROPT_WORKERS")]
    workers: Option<usize>,
    /// Lease duration in ms: a job whose worker stops heartbeating is retried after this.
    #[arg(long, env = "ROTOROPT_LEASE_MS", default_value_t = 30_000)]
    lease_ms: u64,
    /// Heartbeat interval in ms (must be shorter than the lease).
    #[arg(long, env = "ROTOROPT_HEARTBEAT_MS", default_value_t = 5_000)]
    heartbeat_ms: u64,
    /// How often expired leases are swept, in ms.
    #[arg(long, env = "ROTOROPT_SWEEP_MS", default_value_t = 5_000)]
    sweep_ms: u64,
    /// Idle queue poll interval in ms.
    #[arg(long, env = "ROTOROPT_POLL_MS", default_value_t = 500)]
    poll_ms: u64,
    /// Claims per job before a lost lease fails it.
    #[arg(long, env = "ROTOROPT_MAX_ATTEMPTS", default_value_t = 3)]
    max_attempts: i64,
    /// Back-off before a retried job can be claimed again, in ms.
    #[arg(long, env = "ROTOROPT_RETRY_BACKOFF_MS", default_value_t = 1_000)]
    retry_backoff_ms: u64,
    /// Sleep after each stored iteration, in ms (throttle for tests/demos; 0 = off).
    #[arg(long, env = "ROTOROPT_ITERATION_DELAY_MS", default_value_t = 0)]
    iteration_delay_ms: u64,
    /// How often a running job's cancel flag is read from the database, in ms.
    #[arg(long, env = "ROTOROPT_CANCEL_POLL_MS", default_value_t = 500)]
    cancel_poll_ms: u64,
    /// Longest wait for a pooled database connection, in ms (then 503).
    #[arg(long, env = "ROTOROPT_DB_ACQUIRE_TIMEOUT_MS", default_value_t = 5_000)]
    db_acquire_timeout_ms: u64,
    /// SQLite: how long a writer waits for the write lock, in ms (then 503).
    #[arg(long, env = "ROTOROPT_DB_BUSY_TIMEOUT_MS", default_value_t = 5_000)]
    db_busy_timeout_ms: u64,
    /// PostgreSQL statement_timeout, in ms.
    #[arg(
        long,
        env = "ROTOROPT_DB_STATEMENT_TIMEOUT_MS",
        default_value_t = 30_000
    )]
    db_statement_timeout_ms: u64,
    /// PostgreSQL lock_timeout, in ms.
    #[arg(long, env = "ROTOROPT_DB_LOCK_TIMEOUT_MS", default_value_t = 3_000)]
    db_lock_timeout_ms: u64,
    /// PostgreSQL idle_in_transaction_session_timeout, in ms.
    #[arg(
        long,
        env = "ROTOROPT_DB_IDLE_IN_TRANSACTION_TIMEOUT_MS",
        default_value_t = 10_000
    )]
    db_idle_in_transaction_timeout_ms: u64,
    /// Database connections per pool.
    #[arg(long, env = "ROTOROPT_DB_MAX_CONNECTIONS", default_value_t = 10)]
    db_max_connections: u32,
    /// Running jobs per tenant at most (0 = no limit; the others wait in the queue).
    #[arg(long, env = "ROTOROPT_MAX_RUNNING_PER_TENANT", default_value_t = 0)]
    max_running_per_tenant: i64,
    /// Wall time one attempt of a job may run, s; then it fails with code `timeout` (0 = none).
    #[arg(long, env = "ROTOROPT_JOB_TIMEOUT_S", default_value_t = 0.0)]
    job_timeout_s: f64,
    /// Delay before the first webhook retry, ms (doubled each attempt).
    #[arg(long, env = "ROTOROPT_WEBHOOK_RETRY_MS", default_value_t = 2_000)]
    webhook_retry_ms: u64,
    /// Webhook delivery attempts.
    #[arg(long, env = "ROTOROPT_WEBHOOK_ATTEMPTS", default_value_t = 5)]
    webhook_attempts: i64,
}

/// Limits of the HTTP API (docs/service.md lists each with its default).
#[derive(Args)]
struct HttpArgs {
    /// Largest estimated CPU time of one job, seconds (larger → 422).
    #[arg(long, env = "ROTOROPT_MAX_JOB_CPU_SECONDS", default_value_t = 3600.0)]
    max_job_cpu_seconds: f64,
    /// Largest estimated result of one job, bytes (larger → 422).
    #[arg(long, env = "ROTOROPT_MAX_RESULT_BYTES", default_value_t = 64 << 20)]
    max_result_bytes: u64,
    /// Largest POST /v1/jobs body, bytes (larger → 413).
    #[arg(long, env = "ROTOROPT_MAX_BODY_BYTES", default_value_t = 8 << 20)]
    max_body_bytes: usize,
    /// Longest time to receive a request's headers, ms (then the connection is closed).
    #[arg(
        long,
        env = "ROTOROPT_HEADER_READ_TIMEOUT_MS",
        default_value_t = 10_000
    )]
    header_read_timeout_ms: u64,
    /// Longest pause while receiving a request body, ms (then 408).
    #[arg(long, env = "ROTOROPT_BODY_READ_TIMEOUT_MS", default_value_t = 30_000)]
    body_read_timeout_ms: u64,
    /// Longest time to answer a request, ms (then 503).
    #[arg(long, env = "ROTOROPT_REQUEST_TIMEOUT_MS", default_value_t = 30_000)]
    request_timeout_ms: u64,
    /// Most open connections (more are closed at once).
    #[arg(long, env = "ROTOROPT_MAX_CONNECTIONS", default_value_t = 1024)]
    max_connections: usize,
    /// Most open event streams (more get 503).
    #[arg(long, env = "ROTOROPT_MAX_EVENT_STREAMS", default_value_t = 256)]
    max_event_streams: usize,
    /// How long shutdown waits for open requests and streams, ms.
    #[arg(long, env = "ROTOROPT_SHUTDOWN_GRACE_MS", default_value_t = 10_000)]
    shutdown_grace_ms: u64,
    /// When requests need an API key: auto (off a loopback bind, or once any key exists),
    /// required, or off.
    #[arg(long, env = "ROTOROPT_AUTH", default_value = "auto")]
    auth: rotoropt::service::auth::AuthMode,
    /// A browser origin allowed by CORS, e.g. https://portal.example.com (repeatable).
    #[arg(
        long = "cors-origin",
        env = "ROTOROPT_CORS_ORIGINS",
        value_delimiter = ','
    )]
    cors_origins: Vec<String>,
    /// A host webhooks may be delivered to (repeatable; none = webhooks refused).
    #[arg(
        long = "webhook-allow",
        env = "ROTOROPT_WEBHOOK_ALLOW",
        value_delimiter = ','
    )]
    webhook_allow: Vec<String>,
    /// Queued jobs per tenant at most (more → 429).
    #[arg(long, env = "ROTOROPT_MAX_QUEUED_PER_TENANT", default_value_t = 1000)]
    max_queued_per_tenant: i64,
    /// Requests per second per key (0 = no limit; more → 429).
    #[arg(long, env = "ROTOROPT_RATE_LIMIT_PER_S", default_value_t = 50.0)]
    rate_limit_per_s: f64,
    /// Burst size of the per-key rate limit.
    #[arg(long, env = "ROTOROPT_RATE_LIMIT_BURST", default_value_t = 100.0)]
    rate_limit_burst: f64,
}

impl HttpArgs {
    fn apply(&self, c: &mut Config) {
        c.max_job_cpu_seconds = self.max_job_cpu_seconds;
        c.max_result_bytes = self.max_result_bytes as f64;
        c.max_body_bytes = self.max_body_bytes;
        c.header_read_timeout = Duration::from_millis(self.header_read_timeout_ms);
        c.body_read_timeout = Duration::from_millis(self.body_read_timeout_ms);
        c.request_timeout = Duration::from_millis(self.request_timeout_ms);
        c.max_connections = self.max_connections;
        c.max_event_streams = self.max_event_streams;
        c.shutdown_grace = Duration::from_millis(self.shutdown_grace_ms);
        c.auth = self.auth;
        c.cors_origins = self.cors_origins.clone();
        c.webhook_allow = self.webhook_allow.clone();
        c.max_queued_per_tenant = self.max_queued_per_tenant;
        c.rate_limit_per_s = self.rate_limit_per_s;
        c.rate_limit_burst = self.rate_limit_burst;
    }
}

impl WorkArgs {
    fn apply(&self, c: &mut Config) {
        if let Some(w) = self.workers {
            c.workers = w;
        }
        c.lease = Duration::from_millis(self.lease_ms);
        c.heartbeat = Duration::from_millis(self.heartbeat_ms);
        c.sweep_interval = Duration::from_millis(self.sweep_ms);
        c.poll_interval = Duration::from_millis(self.poll_ms);
        c.max_attempts = self.max_attempts;
        c.retry_backoff = Duration::from_millis(self.retry_backoff_ms);
        c.iteration_delay = Duration::from_millis(self.iteration_delay_ms);
        c.cancel_poll = Duration::from_millis(self.cancel_poll_ms);
        c.db.acquire_timeout = Duration::from_millis(self.db_acquire_timeout_ms);
        c.db.busy_timeout = Duration::from_millis(self.db_busy_timeout_ms);
        c.db.statement_timeout = Duration::from_millis(self.db_statement_timeout_ms);
        c.db.lock_timeout = Duration::from_millis(self.db_lock_timeout_ms);
        c.db.idle_in_transaction_timeout =
            Duration::from_millis(self.db_idle_in_transaction_timeout_ms);
        c.db.max_connections = self.db_max_connections;
        c.max_running_per_tenant = self.max_running_per_tenant;
        c.job_timeout = (self.job_timeout_s > 0.0)
            .then(|| Duration::from_secs_f64(self.job_timeout_s.min(1e9)));
        c.webhook_retry = Duration::from_millis(self.webhook_retry_ms);
        c.webhook_attempts = self.webhook_attempts;
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match dispatch(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn init_tracing() {
    let filter = tracing_subscriber::EnvFilter::try_from_env("ROTOROPT_LOG")
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
}

fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    Ok(tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?)
}

async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! { _ = ctrl_c => {}, _ = term => {} }
}

fn dispatch(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Serve {
            bind,
            database_url,
            limits,
            work,
        } => {
            init_tracing();
            let mut c = Config::new(database_url);
            c.bind = Some(bind);
            limits.apply(&mut c);
            work.apply(&mut c);
            runtime()?.block_on(async {
                let app = Application::build(c).await?;
                if let Some(p) = app.port() {
                    tracing::info!(port = p, "listening");
                }
                app.run_until(shutdown_signal()).await
            })?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Worker { database_url, work } => {
            init_tracing();
            let mut c = Config::new(database_url);
            c.bind = None;
            work.apply(&mut c);
            runtime()?.block_on(async {
                let app = Application::build(c).await?;
                app.run_until(shutdown_signal()).await
            })?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Keys { command } => keys(command),
        Command::Migrate { database_url } => {
            runtime()?.block_on(async {
                let store = rotoropt::service::db::Store::connect(&database_url).await?;
                store.migrate().await?;
                store.close().await;
                anyhow::Ok(())
            })?;
            eprintln!("migrations applied");
            Ok(ExitCode::SUCCESS)
        }
        Command::Run { job, out } => {
            let spec = read_json(&job)?;
            run_and_print(&spec, out.as_deref())
        }
        Command::Section { spec, derivatives } => {
            let spar = read_json(&spec)?;
            let doc =
                serde_json::json!({"kind": "section", "spar": spar, "derivatives": derivatives});
            run_and_print(&doc, None)
        }
        Command::Presets { name } => {
            match name {
                None => {
                    for p in rotoropt::spec::presets::all() {
                        println!("{:<24} {}", p.name, p.description);
                    }
                }
                Some(n) => match rotoropt::spec::presets::get(&n) {
                    Some(doc) => println!("{}", serde_json::to_string_pretty(&doc)?),
                    None => {
                        eprintln!(
                            "error: no preset `{n}`; known: {}",
                            rotoropt::spec::presets::names().join(", ")
                        );
                        return Ok(ExitCode::FAILURE);
                    }
                },
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// `rotoropt keys …`: the key store, straight on the database.
fn keys(command: KeysCommand) -> anyhow::Result<ExitCode> {
    use rotoropt::service::auth;
    use rotoropt::service::db::Store;
    let url = match &command {
        KeysCommand::Create { database_url, .. }
        | KeysCommand::List { database_url }
        | KeysCommand::Revoke { database_url, .. }
        | KeysCommand::WebhookSecret { database_url, .. } => database_url.clone(),
    };
    runtime()?.block_on(async move {
        let store = Store::connect(&url).await?;
        store.migrate().await?;
        let code = match command {
            KeysCommand::Create {
                tenant,
                admin,
                job_budget_s,
                ..
            } => {
                if !auth::valid_tenant_name(&tenant) {
                    anyhow::bail!("tenant names are 1 to 64 letters, digits, `-` or `_`");
                }
                if store.ensure_tenant(&tenant, &auth::new_webhook_secret()).await? {
                    eprintln!("created tenant `{tenant}` (its webhook secret: `rotoropt keys webhook-secret --tenant {tenant}`)");
                }
                if let Some(b) = job_budget_s {
                    if !(b.is_finite() && b > 0.0) {
                        anyhow::bail!("--job-budget-s must be a positive number of seconds");
                    }
                    store.set_tenant_budget(&tenant, Some(b)).await?;
                }
                let role = if admin {
                    auth::Role::Admin
                } else {
                    auth::Role::Member
                };
                let key = auth::generate_key(&tenant, role, rotoropt::service::db::now_ms());
                store.insert_key(&key.row).await?;
                eprintln!(
                    "created {} key {} for tenant `{tenant}`; it is shown once, below:",
                    role.as_str(),
                    key.row.id
                );
                println!("{}", key.token);
                ExitCode::SUCCESS
            }
            KeysCommand::List { .. } => {
                let when = |ms: Option<i64>| {
                    ms.and_then(chrono::DateTime::from_timestamp_millis)
                        .map(|t| t.format("%Y-%m-%d %H:%M").to_string())
                        .unwrap_or_else(|| "-".into())
                };
                println!("{:<14} {:<20} {:<7} {:<17} {:<17} revoked", "id", "tenant", "role", "created", "last used");
                for k in store.list_keys().await? {
                    println!(
                        "{:<14} {:<20} {:<7} {:<17} {:<17} {}",
                        k.id,
                        k.tenant,
                        k.role,
                        when(Some(k.created_at)),
                        when(k.last_used_at),
                        when(k.revoked_at)
                    );
                }
                ExitCode::SUCCESS
            }
            KeysCommand::Revoke { id, .. } => {
                if store.revoke_key(&id).await? {
                    eprintln!("revoked key {id}");
                    ExitCode::SUCCESS
                } else {
                    eprintln!("error: no active key {id}");
                    ExitCode::FAILURE
                }
            }
            KeysCommand::WebhookSecret { tenant, .. } => match store.tenant(&tenant).await? {
                Some(t) => {
                    println!("{}", t.webhook_secret);
                    ExitCode::SUCCESS
                }
                None => {
                    eprintln!("error: no tenant `{tenant}`");
                    ExitCode::FAILURE
                }
            },
        };
        store.close().await;
        Ok(code)
    })
}

fn read_json(path: &Path) -> anyhow::Result<Value> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| anyhow::anyhow!("cannot read {}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| {
        anyhow::anyhow!(
            "{} is not valid JSON (line {}, column {}): {e}",
            path.display(),
            e.line(),
            e.column()
        )
    })
}

/// Progress on stderr: one line per iteration (stdout carries only the result).
struct CliObserver {
    started: std::time::Instant,
}

/// A one-line summary of an iteration record: the optimizer's cycle, J, the worst constraint
/// and the design; a sweep point's index and objective; else the record itself.
fn summarize(iteration: u64, record: &Value) -> String {
    let num = |k: &str| record.get(k).and_then(Value::as_f64);
    match (num("objective"), record.get("design")) {
        (Some(j), Some(Value::Object(d))) => {
            let design: Vec<String> = d
                .iter()
                .map(|(k, v)| format!("{k}={:.2}", v.as_f64().unwrap_or(f64::NAN)))
                .collect();
            format!(
                "cycle {iteration}: J = {j:.5e}, max g = {:+.4}, {}{}",
                num("max_constraint").unwrap_or(f64::NAN),
                design.join(" "),
                match record.get("accepted").and_then(Value::as_bool) {
                    Some(false) => " (rejected)",
                    _ => "",
                }
            )
        }
        _ => format!("iteration {iteration}: {record}"),
    }
}

impl JobObserver for CliObserver {
    fn on_iteration(
        &mut self,
        iteration: u64,
        record: &Value,
        _: &Value,
    ) -> Result<(), ObserverError> {
        eprintln!("{}", summarize(iteration, record));
        Ok(())
    }
    fn on_progress(&mut self, fraction: f64, message: &str) {
        eprintln!("[{:>5.1}%] {message}", 100.0 * fraction);
    }
    fn is_cancelled(&self) -> bool {
        false
    }
    fn elapsed_s(&self) -> Option<f64> {
        Some(self.started.elapsed().as_secs_f64())
    }
}

fn run_and_print(spec: &Value, out: Option<&Path>) -> anyhow::Result<ExitCode> {
    if let Err(errors) = job::validate(spec) {
        eprintln!("error: the job is invalid:");
        for e in &errors.errors {
            let path = if e.path.is_empty() { "/" } else { &e.path };
            eprintln!("  {path}: {}", e.message);
        }
        return Ok(ExitCode::from(2));
    }
    let result = std::panic::catch_unwind(|| {
        job::run(
            spec,
            None,
            &mut CliObserver {
                started: std::time::Instant::now(),
            },
        )
    });
    match result {
        Ok(Ok(v)) => {
            let text = serde_json::to_string_pretty(&v)?;
            match out {
                Some(p) => std::fs::write(p, text + "\n")
                    .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", p.display()))?,
                None => println!("{text}"),
            }
            Ok(ExitCode::SUCCESS)
        }
        Ok(Err(e)) => {
            eprintln!("error [{}]: {e}", e.code());
            if let job::JobError::Numerical { details, .. } = &e {
                eprintln!("details: {details}");
            }
            Ok(ExitCode::FAILURE)
        }
        Err(_) => {
            eprintln!("error: the computation panicked (a bug; please report it)");
            Ok(ExitCode::FAILURE)
        }
    }
}
