//! Training jobs: state, progress and outcome.

use super::{Store, StoreError};
use sqlx::Row;
use sqlx::any::AnyRow;

/// A training job as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct JobRow {
    /// Job id.
    pub id: String,
    /// The subject being trained.
    pub subject_id: String,
    /// `queued`, `running`, `succeeded`, `failed` or `cancelled`.
    pub state: String,
    /// 0 to 1.
    pub progress: f64,
    /// Creation time, Unix milliseconds.
    pub created_at: i64,
    /// Last change, Unix milliseconds.
    pub updated_at: i64,
    /// The version produced, on success.
    pub model_version: Option<i64>,
    /// Why it failed.
    pub error: Option<String>,
}

fn from_row(row: &AnyRow) -> Result<JobRow, sqlx::Error> {
    Ok(JobRow {
        id: row.try_get("id")?,
        subject_id: row.try_get("subject_id")?,
        state: row.try_get("state")?,
        progress: row.try_get("progress")?,
        created_at: row.try_get("created_at")?,
        updated_at: row.try_get("updated_at")?,
        model_version: row.try_get("model_version")?,
        error: row.try_get("error")?,
    })
}

impl Store {
    /// Records a new job.
    pub async fn insert_job(&self, job: &JobRow) -> Result<(), StoreError> {
        sqlx::query(
            "INSERT INTO jobs (id, subject_id, state, progress, created_at, updated_at, model_version, error) \
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8)",
        )
        .bind(&job.id)
        .bind(&job.subject_id)
        .bind(&job.state)
        .bind(job.progress)
        .bind(job.created_at)
        .bind(job.updated_at)
        .bind(job.model_version)
        .bind(&job.error)
        .execute(self.pool())
        .await?;
        Ok(())
    }

    /// Updates a job's state; a job erased meanwhile is left alone.
    pub async fn update_job(&self, job: &JobRow) -> Result<(), StoreError> {
        sqlx::query(
            "UPDATE jobs SET state = $1, progress = $2, updated_at = $3, model_version = $4, error = $5 \
             WHERE id = $6",
        )
        .bind(&job.state)
        .bind(job.progress)
        .bind(job.updated_at)
        .bind(job.model_version)
        .bind(&job.error)
        .bind(&job.id)
        .execute(self.pool())
        .await?;
        Ok(())
    }

    /// One job.
    pub async fn job(&self, id: &str) -> Result<JobRow, StoreError> {
        let row = sqlx::query(
            "SELECT id, subject_id, state, progress, created_at, updated_at, model_version, error \
             FROM jobs WHERE id = $1",
        )
        .bind(id)
        .fetch_optional(self.pool())
        .await?
        .ok_or(StoreError::NotFound)?;
        Ok(from_row(&row)?)
    }

    /// Marks jobs left queued or running by a previous process as failed; returns how many.
    pub async fn fail_interrupted_jobs(&self, now: i64) -> Result<u64, StoreError> {
        let done = sqlx::query(
            "UPDATE jobs SET state = 'failed', error = 'interrupted by a server restart', updated_at = $1 \
             WHERE state IN ('queued', 'running')",
        )
        .bind(now)
        .execute(self.pool())
        .await?;
        Ok(done.rows_affected())
    }
}
