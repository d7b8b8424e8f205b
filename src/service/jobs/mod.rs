//! The queue's moving parts (DESIGN.md §3.6): worker pool ([`worker`]), lease heartbeat (inside
//! each running job), and the sweeper returning expired leases ([`sweeper`]).
//!
//! Life of a job: `queued` → claimed (`running`, lease token, attempt + 1) → every iteration
//! appended with its resume state, fenced by the token → `succeeded` | `failed` | `cancelled`.
//! A lost lease (worker killed, partitioned, too slow to heartbeat) → the sweeper moves the job
//! to `retrying` (or `failed` once `max_attempts` claims were used) and the next worker resumes
//! from the last stored iteration.

pub mod sweeper;
pub mod worker;

use crate::job::{JobError, JobObserver, ResumeFrom, Validated};
use crate::spec::ValidationErrors;
use serde_json::Value;
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// What workers run. Production uses [`PipelineRunner`] (= [`crate::job`]); the seam exists so
/// the worker's failure isolation can be tested against a runner that panics.
pub trait JobRunner: Send + Sync + 'static {
    /// Check a document before it is queued: bounded work (no solve), on a blocking thread.
    fn validate(&self, spec: &Value) -> Result<Validated, ValidationErrors>;
    fn run(
        &self,
        spec: &Value,
        resume: Option<ResumeFrom>,
        observer: &mut dyn JobObserver,
    ) -> Result<Value, JobError>;
}

/// The numerical pipeline: [`crate::job::validate`] and [`crate::job::run`].
#[derive(Debug, Default, Clone, Copy)]
pub struct PipelineRunner;

impl JobRunner for PipelineRunner {
    fn validate(&self, spec: &Value) -> Result<Validated, ValidationErrors> {
        crate::job::validate(spec)
    }
    fn run(
        &self,
        spec: &Value,
        resume: Option<ResumeFrom>,
        observer: &mut dyn JobObserver,
    ) -> Result<Value, JobError> {
        crate::job::run(spec, resume, observer)
    }
}

/// The cancel flags of the jobs this process is running, by job id. A cancel request answered
/// by this process raises the flag at once; a cancel sent to another process reaches the
/// worker through the database (its cancel poll, [`crate::service::Config::cancel_poll`]).
#[derive(Debug, Clone, Default)]
pub struct RunningJobs {
    flags: Arc<Mutex<HashMap<String, Arc<AtomicBool>>>>,
}

impl RunningJobs {
    /// Register a running job's cancel flag (until the returned guard is dropped).
    pub fn register(&self, id: &str, flag: Arc<AtomicBool>) -> RunningGuard {
        if let Ok(mut m) = self.flags.lock() {
            m.insert(id.to_string(), flag);
        }
        RunningGuard {
            jobs: self.clone(),
            id: id.to_string(),
        }
    }
    /// Raise the cancel flag of job `id` if this process runs it.
    pub fn cancel(&self, id: &str) -> bool {
        match self.flags.lock() {
            Ok(m) => m.get(id).map(|f| f.store(true, Ordering::SeqCst)).is_some(),
            Err(_) => false,
        }
    }
}

/// Removes a job from [`RunningJobs`] when dropped.
pub struct RunningGuard {
    jobs: RunningJobs,
    id: String,
}

impl Drop for RunningGuard {
    fn drop(&mut self) {
        if let Ok(mut m) = self.jobs.flags.lock() {
            m.remove(&self.id);
        }
    }
}

/// The stored/returned form of a job error: `{code, message, details}`.
pub fn error_json(e: &JobError) -> Value {
    e.to_json()
}
