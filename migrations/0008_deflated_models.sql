-- gaitkeeper service schema, version 8: a model version's JSON is stored deflated (about 40% of
-- its text) in `model_deflated`, and `model_json` is then left empty. Rows written before keep
-- their text and are read as they are. A subject's skeleton may likewise be stored deflated in
-- `subjects.skeleton_asf` (told apart from ASF text by the zlib header it starts with).

ALTER TABLE models ADD COLUMN model_deflated BYTEA;
