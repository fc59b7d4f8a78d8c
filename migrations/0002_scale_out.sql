-- gaitkeeper service schema, version 2: training jobs as a shared queue for several replicas.
-- A job is claimed by one replica (`owner`) for a lease (`lease_until`, Unix milliseconds) that
-- the owner renews while it trains; a job whose lease ran out is claimed again by another replica.

ALTER TABLE jobs ADD COLUMN owner TEXT;
ALTER TABLE jobs ADD COLUMN lease_until BIGINT;
ALTER TABLE jobs ADD COLUMN attempts BIGINT NOT NULL DEFAULT 0;

-- At most one queued or running job per subject: a second request joins the first.
CREATE UNIQUE INDEX jobs_one_open_per_subject ON jobs (subject_id) WHERE state IN ('queued', 'running');
CREATE INDEX jobs_by_state ON jobs (state, created_at);
