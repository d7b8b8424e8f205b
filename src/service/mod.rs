//! The job service (DESIGN.md §2–3): REST API ([`http`]), queue and workers ([`jobs`]),
//! storage on SQLite or PostgreSQL ([`db`]). Only this module and the binary touch tokio, sqlx
//! and axum; the numerics are reached through one pure entry point, [`crate::job`].
//!
//! [`Application::build`] connects, migrates and binds (port 0 → a random port, as the tests
//! use); [`Application::run_until`] serves the API (if bound) and runs the worker pool and the
//! sweeper until the shutdown future resolves, then stops workers gracefully (a running job is
//! handed back to the queue with its attempt refunded).

pub mod auth;
pub mod config;
pub mod db;
pub mod http;
pub mod jobs;
pub mod webhooks;

pub use config::Config;

use db::Store;
use jobs::{JobRunner, PipelineRunner, RunningJobs};
use std::future::Future;
use std::sync::Arc;
use tokio::net::TcpListener;
use tokio::sync::{watch, Notify, Semaphore};

/// A configured, migrated, bound service process.
pub struct Application {
    config: Arc<Config>,
    store: Store,
    runner: Arc<dyn JobRunner>,
    listener: Option<TcpListener>,
    port: Option<u16>,
}

impl Application {
    /// Build with the numerical pipeline as the job runner.
    pub async fn build(config: Config) -> anyhow::Result<Self> {
        Self::build_with_runner(config, Arc::new(PipelineRunner)).await
    }

    pub async fn build_with_runner(
        config: Config,
        runner: Arc<dyn JobRunner>,
    ) -> anyhow::Result<Self> {
        config.validate().map_err(anyhow::Error::msg)?;
        let store = Store::connect_with(&config.database_url, &config.db).await?;
        store.migrate().await?;
        // Secure by default: an API reachable from the network needs keys (docs/service.md).
        if let Some(addr) = &config.bind {
            let open = !config.binds_loopback();
            match config.auth {
                auth::AuthMode::Off if open => tracing::warn!(
                    bind = %addr,
                    "authentication is off on a non-loopback address: anyone who reaches the port can read, submit and cancel every job"
                ),
                auth::AuthMode::Auto | auth::AuthMode::Required
                    if open && store.active_keys().await? == 0 =>
                {
                    anyhow::bail!(
                        "refusing to serve {addr} without API keys: create one with \
                         `rotoropt keys create --tenant NAME --database-url …`, or pass --auth off \
                         to serve without authentication"
                    );
                }
                _ => {}
            }
        }
        let (listener, port) = match &config.bind {
            Some(addr) => {
                let l = TcpListener::bind(addr)
                    .await
                    .map_err(|e| anyhow::anyhow!("cannot listen on {addr}: {e}"))?;
                let port = l.local_addr()?.port();
                (Some(l), Some(port))
            }
            None => (None, None),
        };
        Ok(Self {
            config: Arc::new(config),
            store,
            runner,
            listener,
            port,
        })
    }

    /// The bound port (`None` for a workers-only process).
    pub fn port(&self) -> Option<u16> {
        self.port
    }

    pub fn store(&self) -> &Store {
        &self.store
    }

    /// Serve and work until `shutdown` resolves.
    pub async fn run_until(
        self,
        shutdown: impl Future<Output = ()> + Send + 'static,
    ) -> anyhow::Result<()> {
        let (stop_tx, stop_rx) = watch::channel(false);
        let wake = Arc::new(Notify::new());
        let process_id = format!(
            "{}-{}",
            std::process::id(),
            &uuid::Uuid::new_v4().simple().to_string()[..8]
        );
        let running = RunningJobs::default();
        let ctx = jobs::worker::WorkerContext {
            store: self.store.clone(),
            runner: self.runner.clone(),
            lease: self.config.lease,
            heartbeat: self.config.heartbeat,
            poll_interval: self.config.poll_interval,
            retry_backoff: self.config.retry_backoff,
            iteration_delay: self.config.iteration_delay,
            wake: wake.clone(),
            process_id,
            cancel_poll: self.config.cancel_poll,
            running: running.clone(),
            max_running_per_tenant: self.config.max_running_per_tenant,
            job_timeout: self.config.job_timeout,
        };
        let mut tasks = Vec::new();
        for i in 0..self.config.workers {
            tasks.push(tokio::spawn(jobs::worker::run(
                ctx.clone(),
                i,
                stop_rx.clone(),
            )));
        }
        tasks.push(tokio::spawn(
            webhooks::Dispatcher {
                store: self.store.clone(),
                allow: self.config.webhook_allow.clone(),
                retry: self.config.webhook_retry,
                attempts: self.config.webhook_attempts,
                poll: self
                    .config
                    .poll_interval
                    .max(std::time::Duration::from_millis(200)),
            }
            .run(stop_rx.clone()),
        ));
        tasks.push(tokio::spawn(jobs::sweeper::run(
            self.store.clone(),
            self.config.sweep_interval,
            self.config.retry_backoff,
            stop_rx.clone(),
        )));

        let server = self.listener.map(|listener| {
            let (auth, limiter) = http::AppState::access(&self.config);
            let state = http::AppState {
                auth,
                limiter,
                store: self.store.clone(),
                runner: self.runner.clone(),
                config: self.config.clone(),
                wake,
                inline_slots: Arc::new(Semaphore::new(config::default_workers())),
                event_streams: Arc::new(Semaphore::new(self.config.max_event_streams)),
                running,
                shutdown: stop_rx.clone(),
                metrics: http::metrics_handle(),
            };
            let app = http::router(state);
            tokio::spawn(http::server::serve(
                listener,
                app,
                self.config.clone(),
                stop_rx.clone(),
            ))
        });

        shutdown.await;
        tracing::info!("shutting down");
        let _ = stop_tx.send(true);
        if let Some(s) = server {
            // Event streams end on the stop signal; the server waits at most its grace period.
            let _ = s.await;
        }
        for t in tasks {
            let _ = t.await;
        }
        self.store.close().await;
        Ok(())
    }

    /// Run on the current runtime until [`RunningApp::stop`] (or drop); for tests and embedding.
    pub fn spawn(self) -> RunningApp {
        let (tx, rx) = tokio::sync::oneshot::channel::<()>();
        let port = self.port;
        let join = tokio::spawn(self.run_until(async move {
            let _ = rx.await;
        }));
        RunningApp {
            port,
            stop: Some(tx),
            join: Some(join),
        }
    }
}

/// A service running in the background of the current runtime.
pub struct RunningApp {
    pub port: Option<u16>,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    join: Option<tokio::task::JoinHandle<anyhow::Result<()>>>,
}

impl RunningApp {
    /// Stop gracefully and wait until workers have handed back their jobs.
    pub async fn stop(mut self) -> anyhow::Result<()> {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
        match self.join.take() {
            Some(j) => j.await?,
            None => Ok(()),
        }
    }
}

impl Drop for RunningApp {
    fn drop(&mut self) {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
    }
}
