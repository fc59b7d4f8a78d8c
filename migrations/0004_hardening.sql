-- gaitkeeper service schema, version 4: idempotency records that belong to an API key and a
-- creating route, hold no secret, carry the subject they concern (so erasure removes them) and
-- a lease that lets a retry take over after a crash; and the keys that sign exported bundles.

-- The old records stored whole answers (secrets among them): they are dropped, not migrated.
DROP TABLE idempotency;

CREATE TABLE idempotency_records (
    key_id TEXT NOT NULL,
    idem_key TEXT NOT NULL,
    route TEXT NOT NULL,
    fingerprint TEXT NOT NULL,
    subject_id TEXT,
    created_at BIGINT NOT NULL,
    lease_until BIGINT,
    status BIGINT,
    location TEXT,
    body BYTEA,
    PRIMARY KEY (key_id, idem_key)
);
CREATE INDEX idempotency_by_subject ON idempotency_records (subject_id);
CREATE INDEX idempotency_by_time ON idempotency_records (created_at);

-- One row per slot: `signing` holds this deployment's bundle signing key.
CREATE TABLE bundle_keys (
    slot TEXT PRIMARY KEY,
    key_id TEXT NOT NULL,
    secret BYTEA NOT NULL,
    created_at BIGINT NOT NULL
);
