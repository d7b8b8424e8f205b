//! The job service (DESIGN.md §2–3): REST API ([`http`]), queue and workers ([`jobs`]),
//! storage on SQLite or PostgreSQL ([`db`]). Only this module and the binary touch tokio, sqlx
//! and axum; the numerics are reached through one pure entry point, [`crate::job`].
//!
//! [`Application::build`] connects, migrates and binds (port 0 → a random port, as the tests
//! use); [`Application::run_until`] serves the API (if bound) and runs the worker pool and the
//! sweeper until the shutdown future resolves, then stops workers gracefully (a running job is
//! handed back to the queue with its attempt refunded).

pub mod config;
pub mod db;
pub mod http;
pub mod jobs;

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
        };
        let mut tasks = Vec::new();
        for i in 0..self.config.workers {
            tasks.push(tokio::spawn(jobs::worker::run(
                ctx.clone(),
                i,
                stop_rx.clone(),
            )));
        }
        tasks.push(tokio::spawn(jobs::sweeper::run(
            self.store.clone(),
            self.config.sweep_interval,
            self.config.retry_backoff,
            stop_rx.clone(),
        )));

        let server = self.listener.map(|listener| {
            let state = http::AppState {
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
