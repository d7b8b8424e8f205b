//! Webhook deliveries: when a job that carries `notify: {"url": …}` ends, its summary (what
//! `GET /v1/jobs` lists for it: state, progress, error, times; no spec or result) is POSTed to
//! the URL, signed with the tenant's secret ([`crate::service::auth::sign`]):
//!
//! ```text
//! POST <url>                         Content-Type: application/json
//! X-Rotoropt-Event: job.finished     X-Rotoropt-Delivery: <job id>.<attempt>
//! X-Rotoropt-Timestamp: <unix s>     X-Rotoropt-Signature: sha256=<HMAC-SHA256(secret, "<ts>.<body>")>
//! ```
//!
//! A dispatcher runs in every `serve` and `worker` process. It leases the next due delivery in
//! the database (so several processes never send the same attempt twice), sends it with a 10 s
//! timeout, records the attempt, and on failure (no answer, or a status other than 2xx)
//! retries after `webhook_retry · 2^(attempt−1)`, up to `webhook_attempts` attempts. Only
//! hosts on `--webhook-allow` are contacted (checked at submit and again before sending).
//! Plain `http://` only: put a TLS-terminating proxy on the allow list for `https`.

use crate::service::db::{Store, WebhookDue, WebhookOutcome};
use std::time::Duration;
use tokio::sync::watch;

/// The host of an `http://host[:port]/…` URL (lowercase), if it is one.
pub fn host_of(url: &str) -> Option<String> {
    let rest = url.strip_prefix("http://")?;
    let authority = rest.split(['/', '?', '#']).next()?;
    if authority.contains('@') {
        return None;
    }
    let host = if let Some(v6) = authority.strip_prefix('[') {
        v6.split(']').next()?
    } else {
        authority.split(':').next()?
    };
    (!host.is_empty()).then(|| host.to_ascii_lowercase())
}

/// The dispatcher's settings.
#[derive(Debug, Clone)]
pub struct Dispatcher {
    pub store: Store,
    pub allow: Vec<String>,
    pub retry: Duration,
    pub attempts: i64,
    pub poll: Duration,
}

impl Dispatcher {
    /// Deliver due webhooks until `stop` turns true.
    pub async fn run(self, mut stop: watch::Receiver<bool>) {
        let client = match reqwest::Client::builder()
            .timeout(Duration::from_secs(10))
            .redirect(reqwest::redirect::Policy::none())
            .build()
        {
            Ok(c) => c,
            Err(e) => {
                tracing::error!(error = %e, "no HTTP client: webhooks are not delivered");
                return;
            }
        };
        loop {
            if *stop.borrow() {
                break;
            }
            let mut idle = true;
            match self.store.claim_webhook(30_000).await {
                Ok(Some(due)) => {
                    idle = false;
                    self.deliver(&client, due).await;
                }
                Ok(None) => {}
                Err(e) => tracing::warn!(error = %e, "webhook claim failed"),
            }
            if idle {
                tokio::select! {
                    _ = tokio::time::sleep(self.poll) => {}
                    _ = stop.changed() => {}
                }
            }
        }
    }

    /// Record a failed attempt and schedule the next, or give up after the last.
    async fn failed(&self, due: &WebhookDue, status: Option<i64>, error: String) {
        let outcome = if due.attempt >= self.attempts {
            WebhookOutcome::GaveUp
        } else {
            let factor = 1u32 << (due.attempt.clamp(1, 20) - 1) as u32;
            WebhookOutcome::RetryAfterMs((self.retry * factor).as_millis() as i64)
        };
        tracing::warn!(job = %due.job_id, attempt = due.attempt, %error, "webhook delivery failed");
        let _ = self
            .store
            .record_delivery(
                &due.job_id,
                due.attempt,
                &due.url,
                status,
                Some(&error),
                outcome,
            )
            .await;
    }

    async fn deliver(&self, client: &reqwest::Client, due: WebhookDue) {
        let allowed = host_of(&due.url)
            .is_some_and(|h| self.allow.iter().any(|a| a.eq_ignore_ascii_case(&h)));
        if !allowed {
            let _ = self
                .store
                .record_delivery(
                    &due.job_id,
                    due.attempt,
                    &due.url,
                    None,
                    Some("the host is no longer on --webhook-allow"),
                    WebhookOutcome::GaveUp,
                )
                .await;
            return;
        }
        let (job, secret) = match (
            self.store.get_job(&due.job_id).await,
            match &due.tenant {
                Some(t) => self.store.tenant(t).await,
                None => Ok(None),
            },
        ) {
            (Ok(Some(j)), Ok(Some(t))) => (j, t.webhook_secret),
            (Ok(None), _) => return, // deleted meanwhile
            (_, Ok(None)) => {
                return self
                    .failed(&due, None, "the job's tenant has no webhook secret".into())
                    .await
            }
            (Err(e), _) | (_, Err(e)) => {
                return self
                    .failed(&due, None, format!("reading the job: {e}"))
                    .await
            }
        };
        let body = crate::service::http::job_view(&job, false).to_string();
        let ts = chrono::Utc::now().timestamp();
        let signature = crate::service::auth::sign(&secret, ts, body.as_bytes());
        let sent = client
            .post(&due.url)
            .header("content-type", "application/json")
            .header("x-rotoropt-event", "job.finished")
            .header(
                "x-rotoropt-delivery",
                format!("{}.{}", due.job_id, due.attempt),
            )
            .header("x-rotoropt-timestamp", ts.to_string())
            .header("x-rotoropt-signature", signature)
            .body(body)
            .send()
            .await;
        match sent {
            Ok(r) if r.status().is_success() => {
                let _ = self
                    .store
                    .record_delivery(
                        &due.job_id,
                        due.attempt,
                        &due.url,
                        Some(r.status().as_u16() as i64),
                        None,
                        WebhookOutcome::Delivered,
                    )
                    .await;
                metrics::counter!("rotoropt_webhooks_delivered_total").increment(1);
            }
            Ok(r) => {
                let code = r.status().as_u16() as i64;
                self.failed(&due, Some(code), format!("the receiver answered {code}"))
                    .await
            }
            Err(e) => self.failed(&due, None, e.to_string()).await,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hosts_are_read_from_http_urls_only() {
        assert_eq!(
            host_of("http://Example.com:8080/hook?x=1").as_deref(),
            Some("example.com")
        );
        assert_eq!(
            host_of("http://127.0.0.1/hook").as_deref(),
            Some("127.0.0.1")
        );
        assert_eq!(host_of("http://[::1]:9/h").as_deref(), Some("::1"));
        assert_eq!(host_of("https://example.com/"), None);
        assert_eq!(host_of("http://user@evil.com/"), None);
        assert_eq!(host_of("ftp://x/"), None);
    }
}
