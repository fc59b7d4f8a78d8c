-- gaitkeeper service schema, version 5: each sample carries the SHA-256 of its motion's values
-- (hex), so that a walk a subject already holds is recognised instead of being stored twice.
-- Samples stored before this version have none and are not compared.

ALTER TABLE samples ADD COLUMN content_sha256 TEXT;
CREATE UNIQUE INDEX samples_one_per_content ON samples (subject_id, content_sha256);
