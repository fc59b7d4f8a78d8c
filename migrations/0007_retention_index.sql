-- gaitkeeper service schema, version 7: the retention sweep (every start, then hourly) finds the
-- subjects past their retention date through an index instead of scanning `subjects`, whose rows
-- hold the skeleton (about 7 KB): on SQLite the scan read one page per subject, 100,000 random
-- reads from a cold file, holding the store's only connection while `/health/ready` waited.
-- Partial: subjects kept without a date are not in it.

CREATE INDEX subjects_by_retention ON subjects (retain_until) WHERE retain_until IS NOT NULL;
