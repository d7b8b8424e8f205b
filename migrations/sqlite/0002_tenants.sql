-- Tenants, API keys, audit and webhooks (the tenants issue, #22). Keep in step with
-- migrations/postgres/0002_tenants.sql.
CREATE TABLE tenants (
    name                TEXT PRIMARY KEY,
    -- The HMAC-SHA256 key webhook deliveries of this tenant are signed with (hex).
    webhook_secret      TEXT NOT NULL,
    -- Largest estimated CPU seconds of one job of this tenant (NULL: the server's limit).
    max_job_cpu_seconds REAL,
    created_at          INTEGER NOT NULL
);

-- A key is `rk_<id>_<secret>`; only the id and a salted HMAC-SHA256 of the secret are stored.
CREATE TABLE api_keys (
    id           TEXT PRIMARY KEY,
    tenant       TEXT NOT NULL REFERENCES tenants (name),
    role         TEXT NOT NULL CHECK (role IN ('member', 'admin')),
    salt         TEXT NOT NULL,
    hash         TEXT NOT NULL,
    created_at   INTEGER NOT NULL,
    last_used_at INTEGER,
    revoked_at   INTEGER
);

ALTER TABLE jobs ADD COLUMN tenant TEXT;
ALTER TABLE jobs ADD COLUMN key_id TEXT;
ALTER TABLE jobs ADD COLUMN notify_url TEXT;
-- NULL (no webhook), 'pending', 'delivered' or 'failed'.
ALTER TABLE jobs ADD COLUMN webhook_state TEXT;
ALTER TABLE jobs ADD COLUMN webhook_attempts INTEGER NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN webhook_next_at INTEGER;
CREATE INDEX jobs_tenant ON jobs (tenant, state, id);
CREATE INDEX jobs_webhook ON jobs (webhook_state, webhook_next_at);

-- Who submitted, cancelled or deleted what, and when (kept after a job is deleted).
CREATE TABLE job_audit (
    seq     INTEGER PRIMARY KEY AUTOINCREMENT,
    job_id  TEXT NOT NULL,
    tenant  TEXT,
    key_id  TEXT,
    action  TEXT NOT NULL,
    at      INTEGER NOT NULL
);
CREATE INDEX job_audit_job ON job_audit (job_id, seq);

-- One row per webhook delivery attempt.
CREATE TABLE webhook_deliveries (
    seq         INTEGER PRIMARY KEY AUTOINCREMENT,
    job_id      TEXT NOT NULL,
    attempt     INTEGER NOT NULL,
    url         TEXT NOT NULL,
    status_code INTEGER,
    error       TEXT,
    at          INTEGER NOT NULL
);
CREATE INDEX webhook_deliveries_job ON webhook_deliveries (job_id, seq);
