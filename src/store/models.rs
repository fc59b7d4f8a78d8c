//! Model versions: immutable, numbered per subject, one of them active.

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
}

fn from_row(row: &AnyRow) -> Result<ModelRow, sqlx::Error> {
    Ok(ModelRow {
        subject_id: row.try_get("subject_id")?,
        version: row.try_get("version")?,
        created_at: row.try_get("created_at")?,
        pipeline: row.try_get("pipeline")?,
        sample_ids: row.try_get("sample_ids")?,
        model_json: row.try_get("model_json")?,
        fit_report_json: row.try_get("fit_report_json")?,
    })
}

const COLUMNS: &str =
    "subject_id, version, created_at, pipeline, sample_ids, model_json, fit_report_json";

impl Store {
    /// Adds a model version (numbered after the highest) and makes it active, in one transaction.
    /// Returns the version; [`StoreError::NotFound`] when the subject is gone.
    pub async fn insert_active_model(&self, row: &ModelRow) -> Result<i64, StoreError> {
        let mut tx = self.pool().begin().await?;
        let exists = sqlx::query("SELECT id FROM subjects WHERE id = $1")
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
        sqlx::query(sqlx::AssertSqlSafe(format!(
            "INSERT INTO models ({COLUMNS}) VALUES ($1, $2, $3, $4, $5, $6, $7)"
        )))
        .bind(&row.subject_id)
        .bind(version)
        .bind(row.created_at)
        .bind(&row.pipeline)
        .bind(&row.sample_ids)
        .bind(&row.model_json)
        .bind(&row.fit_report_json)
        .execute(&mut *tx)
        .await?;
        sqlx::query("UPDATE subjects SET active_version = $1 WHERE id = $2")
            .bind(version)
            .bind(&row.subject_id)
            .execute(&mut *tx)
            .await?;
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
        Ok(rows.iter().map(from_row).collect::<Result<_, _>>()?)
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
        Ok(from_row(&row)?)
    }

    /// The active version of every subject that has one (the registry at start-up).
    pub async fn active_models(&self) -> Result<Vec<ModelRow>, StoreError> {
        let rows = sqlx::query(
            "SELECT m.subject_id, m.version, m.created_at, m.pipeline, m.sample_ids, m.model_json, \
             m.fit_report_json FROM models m JOIN subjects s \
             ON s.id = m.subject_id AND s.active_version = m.version ORDER BY m.subject_id",
        )
        .fetch_all(self.pool())
        .await?;
        Ok(rows.iter().map(from_row).collect::<Result<_, _>>()?)
    }

    /// Makes an existing version the active one.
    pub async fn activate_model(&self, subject_id: &str, version: i64) -> Result<(), StoreError> {
        let done = sqlx::query(
            "UPDATE subjects SET active_version = $1 WHERE id = $2 AND EXISTS \
             (SELECT 1 FROM models WHERE subject_id = $2 AND version = $1)",
        )
        .bind(version)
        .bind(subject_id)
        .execute(self.pool())
        .await?;
        if done.rows_affected() == 0 {
            return Err(StoreError::NotFound);
        }
        Ok(())
    }

    /// Creates a subject with its model versions (an imported bundle), in one transaction.
    pub async fn import_subject(
        &self,
        subject: &super::NewSubject,
        models: &[ModelRow],
        active_version: Option<i64>,
    ) -> Result<(), StoreError> {
        let mut tx = self.pool().begin().await?;
        sqlx::query(
            "INSERT INTO subjects (id, display_name, consent_ref, retain_until, created_at, active_version) \
             VALUES ($1, $2, $3, $4, $5, $6)",
        )
        .bind(&subject.id)
        .bind(&subject.display_name)
        .bind(&subject.consent_ref)
        .bind(&subject.retain_until)
        .bind(subject.created_at)
        .bind(active_version)
        .execute(&mut *tx)
        .await?;
        for row in models {
            sqlx::query(sqlx::AssertSqlSafe(format!(
                "INSERT INTO models ({COLUMNS}) VALUES ($1, $2, $3, $4, $5, $6, $7)"
            )))
            .bind(&subject.id)
            .bind(row.version)
            .bind(row.created_at)
            .bind(&row.pipeline)
            .bind(&row.sample_ids)
            .bind(&row.model_json)
            .bind(&row.fit_report_json)
            .execute(&mut *tx)
            .await?;
        }
        tx.commit().await?;
        Ok(())
    }
}
