-- gaitkeeper service schema, version 6: what scoring needs of each subject's active model, in a
-- table of its own. A model row holds the model's JSON (tens of kilobytes with its generation
-- style), so reading the compact form from `models` made SQLite walk every row's overflow pages;
-- a start-up now reads only this table. Kept in step with `subjects.active_version` by every
-- transaction that changes it (training, activation, import, erasure). `compact` is NULL for
-- models without a compact form (full or PPCA covariance, PCA features).
--
-- `models.compact` is no longer written or read. It is left in place: clearing it would rewrite
-- every model row. Erasure deletes those rows as before.

CREATE TABLE active_models (
    subject_id TEXT PRIMARY KEY REFERENCES subjects (id) ON DELETE CASCADE,
    version BIGINT NOT NULL,
    pipeline TEXT NOT NULL,
    compact BYTEA
);

INSERT INTO active_models (subject_id, version, pipeline, compact)
SELECT m.subject_id, m.version, m.pipeline, m.compact
FROM models m JOIN subjects s ON s.id = m.subject_id AND s.active_version = m.version;
