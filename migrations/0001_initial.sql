-- gaitkeeper service schema, version 1.
-- Portable between SQLite and PostgreSQL through the sqlx Any driver:
-- TEXT ids, BIGINT timestamps (Unix milliseconds), BYTEA blobs, DOUBLE PRECISION reals.

CREATE TABLE subjects (
    id TEXT PRIMARY KEY,
    display_name TEXT NOT NULL,
    consent_ref TEXT NOT NULL,
    retain_until TEXT,
    created_at BIGINT NOT NULL,
    skeleton_asf BYTEA,
    active_version BIGINT
);

CREATE TABLE samples (
    id TEXT PRIMARY KEY,
    subject_id TEXT NOT NULL REFERENCES subjects (id) ON DELETE CASCADE,
    created_at BIGINT NOT NULL,
    frames BIGINT NOT NULL,
    skeleton_asf BYTEA NOT NULL,
    amc BYTEA NOT NULL,
    quality_json TEXT NOT NULL
);
CREATE INDEX samples_by_subject ON samples (subject_id, created_at);

CREATE TABLE models (
    subject_id TEXT NOT NULL REFERENCES subjects (id) ON DELETE CASCADE,
    version BIGINT NOT NULL,
    created_at BIGINT NOT NULL,
    pipeline TEXT NOT NULL,
    sample_ids TEXT NOT NULL,
    model_json TEXT NOT NULL,
    fit_report_json TEXT NOT NULL,
    PRIMARY KEY (subject_id, version)
);

CREATE TABLE jobs (
    id TEXT PRIMARY KEY,
    subject_id TEXT NOT NULL,
    state TEXT NOT NULL,
    progress DOUBLE PRECISION NOT NULL,
    created_at BIGINT NOT NULL,
    updated_at BIGINT NOT NULL,
    model_version BIGINT,
    error TEXT
);
CREATE INDEX jobs_by_subject ON jobs (subject_id);

CREATE TABLE api_keys (
    id TEXT PRIMARY KEY,
    name TEXT NOT NULL,
    scopes TEXT NOT NULL,
    key_hash TEXT NOT NULL,
    created_at BIGINT NOT NULL,
    expires_at BIGINT,
    revoked_at BIGINT
);

CREATE TABLE audit_events (
    id TEXT PRIMARY KEY,
    at BIGINT NOT NULL,
    actor TEXT NOT NULL,
    action TEXT NOT NULL,
    subject_id TEXT,
    request_id TEXT,
    outcome TEXT NOT NULL
);
CREATE INDEX audit_by_time ON audit_events (at);

CREATE TABLE idempotency (
    scope TEXT NOT NULL,
    idem_key TEXT NOT NULL,
    fingerprint TEXT NOT NULL,
    created_at BIGINT NOT NULL,
    status BIGINT,
    content_type TEXT,
    body BYTEA,
    PRIMARY KEY (scope, idem_key)
);
