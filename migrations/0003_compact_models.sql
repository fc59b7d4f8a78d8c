-- gaitkeeper service schema, version 3: each model version's compact single-precision scoring
-- form (NULL for models that have none: full or PPCA covariance, PCA features), so a replica
-- loads its registry without parsing every model's JSON.

ALTER TABLE models ADD COLUMN compact BYTEA;
