//! Model versions: immutable, numbered per subject, one of them active.

use super::deflated::{corrupt, deflate_all, inflate_text};
use super::{Store, StoreError};
use sqlx::Row;
use sqlx::any::AnyRow;

/// One stored model version.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelRow {
    /// Owner.
    pub subject_id: String,
    /// Version number, 1 upwards.
    pub version: i64,
    /// Creation time, Unix milliseconds.
    pub created_at: i64,
    /// Pipeline identifier (feature extraction + HMM settings).
    pub pipeline: String,
    /// Ids of the samples it was trained on, JSON array.
    pub sample_ids: String,
    /// The model, JSON.
    pub model_json: String,
    /// The fit report, JSON.
    pub fit_report_json: String,
    /// The compact scoring form (`CompactModel::to_bytes`), when the model has one: written to
    /// `active_models` while this version is active, and read back only by
    /// [`Store::active_model`] (`None` in every other read).
    pub compact: Option<Vec<u8>>,
}

/// What the registry needs of one subject's active model at start-up.
#[derive(Debug, Clone, PartialEq)]
pub struct ScoringRow {
    /// Owner.
    pub subject_id: String,
    /// Active version.
    pub version: i64,
    /// Pipeline identifier.
    pub pipeline: String,
    /// The compact scoring form.
    pub compact: Option<Vec<u8>>,
    /// The model's JSON as stored, only when there is no compact form.
    pub model: Option<StoredModel>,
}

/// A model's JSON as the store holds it; [`StoredModel::into_text`] reads it (inflating is CPU
/// work: do it off the async runtime).
#[derive(Debug, Clone, PartialEq)]
pub enum StoredModel {
    /// Deflated (every version written since migration 8).
    Deflated(Vec<u8>),
    /// As text (versions written before).
    Text(String),
}

fn from_row(row: &AnyRow) -> Result<ModelRow, StoreError> {
    Ok(ModelRow {
        subject_id: row.try_get("subject_id")?,
        version: row.try_get("version")?,
        created_at: row.try_get("created_at")?,
        pipeline: row.try_get("pipeline")?,
        sample_ids: row.try_get("sample_ids")?,
        model_json: stored_model(row)?.map_or(Ok(String::new()), StoredModel::into_text)?,
        fit_report_json: row.try_get("fit_report_json")?,
        compact: None,
    })
}

/// Model rows from query rows, on a blocking thread: each model's JSON is inflated.
async fn from_rows(rows: Vec<AnyRow>) -> Result<Vec<ModelRow>, StoreError> {
    tokio::task::spawn_blocking(move || rows.iter().map(from_row).collect())
        .await
        .map_err(|e| corrupt(format!("reading model rows was interrupted: {e}")))?
}

/// The model of a row with `model_json` and `model_deflated` (both `NULL` in a scoring entry
/// that has a compact form).
fn stored_model(row: &AnyRow) -> Result<Option<StoredModel>, sqlx::Error> {
    Ok(match row.try_get::<Option<Vec<u8>>, _>("model_deflated")? {
        Some(deflated) => Some(StoredModel::Deflated(deflated)),
        None => row
            .try_get::<Option<String>, _>("model_json")?
            .map(StoredModel::Text),
    })
}

impl StoredModel {
    /// The model's JSON text.
    pub fn into_text(self) -> Result<String, StoreError> {
        match self {
            StoredModel::Text(text) => Ok(text),
            StoredModel::Deflated(deflated) => inflate_text(&deflated),
        }
    }
}

/// Which table holds the scoring entries to read at start-up.
enum ScoringSource {
    /// `scoring.mirror_entries` (a SQLite file).
    Mirror,
    /// `active_models` (PostgreSQL, SQLite in memory).
    Table,
}

/// The scoring entries from the mirror, with the model JSON of an entry without a compact form.
const MIRROR_SCORING: &str = "SELECT a.subject_id, a.version, a.pipeline, a.compact, \
     CASE WHEN a.compact IS NULL THEN (SELECT m.model_json FROM main.models m \
     WHERE m.subject_id = a.subject_id AND m.version = a.version) ELSE NULL END AS model_json, \
     CASE WHEN a.compact IS NULL THEN (SELECT m.model_deflated FROM main.models m \
     WHERE m.subject_id = a.subject_id AND m.version = a.version) ELSE NULL END AS model_deflated \
     FROM scoring.mirror_entries a";

/// The scoring entries from `active_models`, likewise.
const TABLE_SCORING: &str = "SELECT a.subject_id, a.version, a.pipeline, a.compact, \
     CASE WHEN a.compact IS NULL THEN (SELECT m.model_json FROM models m \
     WHERE m.subject_id = a.subject_id AND m.version = a.version) ELSE NULL END AS model_json, \
     CASE WHEN a.compact IS NULL THEN (SELECT m.model_deflated FROM models m \
     WHERE m.subject_id = a.subject_id AND m.version = a.version) ELSE NULL END AS model_deflated \
     FROM active_models a";

/// The columns a model version is read with.
const COLUMNS: &str = "subject_id, version, created_at, pipeline, sample_ids, model_json, \
     model_deflated, fit_report_json";

/// Inside a transaction: records `version` as the subject's active model in `active_models`,
/// with the pipeline of its `models` row and its compact form.
pub(super) async fn set_active_entry(
    conn: &mut sqlx::AnyConnection,
    subject_id: &str,
    version: i64,
    compact: Option<&[u8]>,
) -> Result<(), StoreError> {
    sqlx::query("DELETE FROM active_models WHERE subject_id = $1")
        .bind(subject_id)
        .execute(&mut *conn)
        .await?;
    sqlx::query(
        "INSERT INTO active_models (subject_id, version, pipeline, compact) \
         SELECT subject_id, version, pipeline, $3 FROM models WHERE subject_id = $1 AND version = $2",
    )
    .bind(subject_id)
    .bind(version)
    .bind(compact)
    .execute(&mut *conn)
    .await?;
    Ok(())
}

/// Inside a transaction: inserts one model version (not made active), with its JSON deflated
/// ([`super::deflated::deflate`]) as `deflated`.
pub(super) async fn insert_version(
    conn: &mut sqlx::AnyConnection,
    row: &ModelRow,
    version: i64,
    deflated: &[u8],
) -> Result<(), StoreError> {
    sqlx::query(
        "INSERT INTO models (subject_id, version, created_at, pipeline, sample_ids, model_json, \
         model_deflated, fit_report_json) VALUES ($1, $2, $3, $4, $5, '', $6, $7)",
    )
    .bind(&row.subject_id)
    .bind(version)
    .bind(row.created_at)
    .bind(&row.pipeline)
    .bind(&row.sample_ids)
    .bind(deflated)
    .bind(&row.fit_report_json)
    .execute(conn)
    .await?;
    Ok(())
}

impl Store {
    /// Adds a model version (numbered after the highest) and makes it active, in one transaction.
    /// Returns the version; [`StoreError::NotFound`] when the subject is gone.
    pub async fn insert_active_model(&self, row: &ModelRow) -> Result<i64, StoreError> {
        self.commit_model(row, None).await
    }

    /// Like [`Store::insert_active_model`], for a training job: in the same transaction the job
    /// must still be running under `owner` (else [`StoreError::LeaseLost`] and nothing is
    /// written), and it is marked succeeded with the new version. A model is therefore produced
    /// once per job even when a replica lost its lease and another one trained again.
    pub async fn commit_job_model(
        &self,
        row: &ModelRow,
        job_id: &str,
        owner: &str,
        now: i64,
    ) -> Result<i64, StoreError> {
        self.commit_model(row, Some((job_id, owner, now))).await
    }

    async fn commit_model(
        &self,
        row: &ModelRow,
        job: Option<(&str, &str, i64)>,
    ) -> Result<i64, StoreError> {
        let deflated = deflate_all(vec![row.model_json.clone().into_bytes()]).await?;
        let mut tx = self.pool().begin().await?;
        // Lock the subject row on PostgreSQL so an erasure or another commit waits for us;
        // SQLite transactions are serialised by its single writer.
        let lock = match self.backend() {
            super::Backend::Postgres => "SELECT id FROM subjects WHERE id = $1 FOR UPDATE",
            super::Backend::Sqlite => "SELECT id FROM subjects WHERE id = $1",
        };
        let exists = sqlx::query(lock)
            .bind(&row.subject_id)
            .fetch_optional(&mut *tx)
            .await?;
        if exists.is_none() {
            tx.rollback().await?;
            return Err(StoreError::NotFound);
        }
        let version: i64 = sqlx::query(
            "SELECT COALESCE(MAX(version), 0) + 1 AS next FROM models WHERE subject_id = $1",
        )
        .bind(&row.subject_id)
        .fetch_one(&mut *tx)
        .await?
        .try_get("next")?;
        if let Some((job_id, owner, now)) = job {
            let done = sqlx::query(
                "UPDATE jobs SET state = 'succeeded', progress = 1.0, updated_at = $1, \
                 model_version = $2, lease_until = NULL WHERE id = $3 AND owner = $4 AND state = 'running'",
            )
            .bind(now)
            .bind(version)
            .bind(job_id)
            .bind(owner)
            .execute(&mut *tx)
            .await?;
            if done.rows_affected() == 0 {
                tx.rollback().await?;
                return Err(StoreError::LeaseLost);
            }
        }
        insert_version(&mut tx, row, version, &deflated[0]).await?;
        sqlx::query("UPDATE subjects SET active_version = $1 WHERE id = $2")
            .bind(version)
            .bind(&row.subject_id)
            .execute(&mut *tx)
            .await?;
        set_active_entry(&mut tx, &row.subject_id, version, row.compact.as_deref()).await?;
        self.announce(&mut tx, &row.subject_id).await?;
        tx.commit().await?;
        Ok(version)
    }

    /// Every version of a subject's model, oldest first.
    pub async fn models_of(&self, subject_id: &str) -> Result<Vec<ModelRow>, StoreError> {
        let rows = sqlx::query(sqlx::AssertSqlSafe(format!(
            "SELECT {COLUMNS} FROM models WHERE subject_id = $1 ORDER BY version"
        )))
        .bind(subject_id)
        .fetch_all(self.pool())
        .await?;
        from_rows(rows).await
    }

    /// One version.
    pub async fn model(&self, subject_id: &str, version: i64) -> Result<ModelRow, StoreError> {
        let row = sqlx::query(sqlx::AssertSqlSafe(format!(
            "SELECT {COLUMNS} FROM models WHERE subject_id = $1 AND version = $2"
        )))
        .bind(subject_id)
        .bind(version)
        .fetch_optional(self.pool())
        .await?
        .ok_or(StoreError::NotFound)?;
        from_rows(vec![row]).await.map(|mut rows| rows.remove(0))
    }

    /// The active model of every subject that has one, streamed (the registry at start-up): the
    /// compact form, or the JSON where there is none. Reads the scoring entries in storage order
    /// (not sorted), and a model row only for an entry without a compact form. On a SQLite file
    /// the entries come from the scoring mirror, checked (and rebuilt when it is not in step)
    /// and read ahead in one sequential pass beside the scan; elsewhere from `active_models`.
    pub fn active_scoring(
        &self,
    ) -> impl futures_util::Stream<Item = Result<ScoringRow, StoreError>> + '_ {
        use futures_util::{StreamExt, TryStreamExt};
        futures_util::stream::once(self.scoring_source())
            .map_ok(move |table| {
                let sql = match table {
                    ScoringSource::Mirror => MIRROR_SCORING,
                    ScoringSource::Table => TABLE_SCORING,
                };
                sqlx::query(sql).fetch(self.pool()).map(|row| {
                    let row = row?;
                    Ok(ScoringRow {
                        subject_id: row.try_get("subject_id")?,
                        version: row.try_get("version")?,
                        pipeline: row.try_get("pipeline")?,
                        compact: row.try_get("compact")?,
                        model: stored_model(&row)?,
                    })
                })
            })
            .try_flatten()
    }

    /// Where [`Store::active_scoring`] reads from; brings the mirror in step first.
    async fn scoring_source(&self) -> Result<ScoringSource, StoreError> {
        let Some(mirror) = self.scoring_mirror_file() else {
            return Ok(ScoringSource::Table);
        };
        match super::scoring_mirror::ensure_in_step(self.pool()).await? {
            None => {}
            // A new store (or one without a model): nothing to say.
            Some(0) => tracing::info!("scoring mirror started"),
            Some(entries) => tracing::warn!(
                entries,
                "the scoring mirror was not in step with the database: rebuilt"
            ),
        }
        // Beside the scan, not before it: reading runs ahead of decoding (which takes longer), so
        // the scan finds its pages in the page cache and a cold start waits for the slower of
        // the two instead of both.
        let started = std::time::Instant::now();
        tokio::spawn(async move {
            match super::scoring_mirror::read_ahead(&mirror).await {
                Ok(bytes) => tracing::info!(
                    bytes,
                    seconds = started.elapsed().as_secs_f64(),
                    "scoring mirror read ahead"
                ),
                // Only a speed-up: the scan reads what it needs anyway.
                Err(error) => tracing::warn!(%error, "cannot read the scoring mirror ahead"),
            }
        });
        Ok(ScoringSource::Mirror)
    }

    /// Stores the compact form of an existing version (for versions written before it existed).
    pub async fn set_compact(
        &self,
        subject_id: &str,
        version: i64,
        compact: &[u8],
    ) -> Result<(), StoreError> {
        sqlx::query("UPDATE active_models SET compact = $1 WHERE subject_id = $2 AND version = $3")
            .bind(compact)
            .bind(subject_id)
            .bind(version)
            .execute(self.pool())
            .await?;
        Ok(())
    }

    /// The active version of one subject, when it has one, with its compact form.
    pub async fn active_model(&self, subject_id: &str) -> Result<Option<ModelRow>, StoreError> {
        let row = sqlx::query(
            "SELECT m.subject_id, m.version, m.created_at, m.pipeline, m.sample_ids, m.model_json, \
             m.model_deflated, m.fit_report_json, a.compact FROM models m JOIN active_models a \
             ON a.subject_id = m.subject_id AND a.version = m.version WHERE a.subject_id = $1",
        )
        .bind(subject_id)
        .fetch_optional(self.pool())
        .await?;
        let Some(row) = row else {
            return Ok(None);
        };
        let compact = row.try_get("compact")?;
        let mut model = from_rows(vec![row]).await?.remove(0);
        model.compact = compact;
        Ok(Some(model))
    }

    /// A value that changes with every committed change of `active_models` (by any process),
    /// where the store keeps one: a SQLite file. `None` elsewhere.
    pub async fn scoring_generation(&self) -> Result<Option<(i64, String)>, StoreError> {
        if self.scoring_mirror_file().is_none() {
            return Ok(None);
        }
        let row: Option<(i64, String)> =
            sqlx::query_as("SELECT generation, lineage FROM main.active_models_generation")
                .fetch_optional(self.pool())
                .await?;
        Ok(row)
    }

    /// `(subject id, active version)` of every subject with a model, in id order: what a
    /// replica compares with its registry to catch up on changes it may have missed.
    pub async fn active_versions(&self) -> Result<Vec<(String, i64)>, StoreError> {
        // On a SQLite file the mirror, when it is in step: the same pairs from a small file (a
        // scan of `active_models` reads a page per subject there).
        let mirrored = self.scoring_mirror_file().is_some()
            && super::scoring_mirror::in_step(&mut *self.pool().acquire().await?).await?;
        let sql = if mirrored {
            "SELECT subject_id, version FROM scoring.mirror_entries ORDER BY subject_id"
        } else {
            "SELECT subject_id, version FROM active_models ORDER BY subject_id"
        };
        let rows = sqlx::query(sql).fetch_all(self.pool()).await?;
        rows.iter()
            .map(|row| Ok((row.try_get("subject_id")?, row.try_get("version")?)))
            .collect::<Result<_, sqlx::Error>>()
            .map_err(StoreError::from)
    }

    /// Makes an existing version the active one, with its compact form (when it has one).
    pub async fn activate_model(
        &self,
        subject_id: &str,
        version: i64,
        compact: Option<&[u8]>,
    ) -> Result<(), StoreError> {
        let mut tx = self.pool().begin().await?;
        let done = sqlx::query(
            "UPDATE subjects SET active_version = $1 WHERE id = $2 AND EXISTS \
             (SELECT 1 FROM models WHERE subject_id = $2 AND version = $1)",
        )
        .bind(version)
        .bind(subject_id)
        .execute(&mut *tx)
        .await?;
        if done.rows_affected() == 0 {
            tx.rollback().await?;
            return Err(StoreError::NotFound);
        }
        set_active_entry(&mut tx, subject_id, version, compact).await?;
        self.announce(&mut tx, subject_id).await?;
        tx.commit().await?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::NewSubject;

    /// Rows written before models were deflated (text in `model_json`, plain skeletons) read as
    /// they were; new ones are deflated and read back the same.
    #[tokio::test]
    async fn text_written_before_deflation_reads_as_it_was() {
        let store = Store::connect("sqlite::memory:").await.unwrap();
        store.migrate().await.unwrap();
        let subject = NewSubject {
            id: "s".into(),
            display_name: "S".into(),
            consent_ref: "c".into(),
            retain_until: None,
            created_at: 1,
        };
        store.insert_subject(&subject).await.unwrap();
        sqlx::query(
            "INSERT INTO models (subject_id, version, created_at, pipeline, sample_ids, \
             model_json, fit_report_json) VALUES ('s', 1, 2, 'p', '[]', '{\"old\":1}', '{}')",
        )
        .execute(store.pool())
        .await
        .unwrap();
        sqlx::query("UPDATE subjects SET skeleton_asf = $1 WHERE id = 's'")
            .bind(b":version 1.10\n".to_vec())
            .execute(store.pool())
            .await
            .unwrap();
        assert_eq!(store.model("s", 1).await.unwrap().model_json, "{\"old\":1}");
        assert_eq!(
            store.subject_skeleton("s").await.unwrap().unwrap(),
            b":version 1.10\n"
        );

        let json = format!("{{\"new\":[{}]}}", ["1.25"; 400].join(","));
        let row = ModelRow {
            subject_id: "s".into(),
            version: 0,
            created_at: 3,
            pipeline: "p".into(),
            sample_ids: "[]".into(),
            model_json: json.clone(),
            fit_report_json: "{}".into(),
            compact: None,
        };
        assert_eq!(store.insert_active_model(&row).await.unwrap(), 2);
        let stored: (String, Vec<u8>) = sqlx::query_as(
            "SELECT model_json, model_deflated FROM models WHERE subject_id = 's' AND version = 2",
        )
        .fetch_one(store.pool())
        .await
        .unwrap();
        assert!(stored.0.is_empty() && stored.1.len() < json.len() / 10);
        assert_eq!(store.model("s", 2).await.unwrap().model_json, json);
        assert_eq!(store.models_of("s").await.unwrap().len(), 2);
    }
}
