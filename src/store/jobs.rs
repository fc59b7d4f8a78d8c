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

const COLUMNS: &str =
    "id, subject_id, state, progress, created_at, updated_at, model_version, error";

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

    /// Records a running job's progress, provided `owner` still holds it and it is still running
    /// (a late report never overwrites the outcome); whether it did.
    pub async fn set_job_progress(
        &self,
        job_id: &str,
        owner: &str,
        progress: f64,
        now: i64,
    ) -> Result<bool, StoreError> {
        let done = sqlx::query(
            "UPDATE jobs SET progress = $1, updated_at = $2 \
             WHERE id = $3 AND owner = $4 AND state = 'running' AND progress < $1",
        )
        .bind(progress)
        .bind(now)
        .bind(job_id)
        .bind(owner)
        .execute(self.pool())
        .await?;
        Ok(done.rows_affected() > 0)
    }

    /// Updates a job's state and progress, provided `owner` still holds it; whether it did.
    /// A job erased meanwhile, or claimed again by another replica, is left alone.
    pub async fn update_job(&self, job: &JobRow, owner: &str) -> Result<bool, StoreError> {
        let done = sqlx::query(
            "UPDATE jobs SET state = $1, progress = $2, updated_at = $3, model_version = $4, error = $5, \
             lease_until = CASE WHEN $1 IN ('queued', 'running') THEN lease_until ELSE NULL END \
             WHERE id = $6 AND owner = $7",
        )
        .bind(&job.state)
        .bind(job.progress)
        .bind(job.updated_at)
        .bind(job.model_version)
        .bind(&job.error)
        .bind(&job.id)
        .bind(owner)
        .execute(self.pool())
        .await?;
        Ok(done.rows_affected() > 0)
    }

    /// The queued or running job of a subject, when there is one.
    pub async fn open_job_of(&self, subject_id: &str) -> Result<Option<JobRow>, StoreError> {
        let row = sqlx::query(sqlx::AssertSqlSafe(format!(
            "SELECT {COLUMNS} FROM jobs WHERE subject_id = $1 AND state IN ('queued', 'running')"
        )))
        .bind(subject_id)
        .fetch_optional(self.pool())
        .await?;
        Ok(row.as_ref().map(from_row).transpose()?)
    }

    /// Claims the oldest job that is queued, or running under a lease that ran out before
    /// `now`, for `owner` until `lease_until`. At most one caller gets a given job: PostgreSQL
    /// locks the row (`FOR UPDATE SKIP LOCKED`, so replicas do not wait on each other); SQLite
    /// runs the statement under its single writer. Jobs abandoned `max_attempts` times fail.
    pub async fn claim_job(
        &self,
        owner: &str,
        now: i64,
        lease_until: i64,
        max_attempts: i64,
    ) -> Result<Option<JobRow>, StoreError> {
        sqlx::query(
            "UPDATE jobs SET state = 'failed', error = 'abandoned: its server stopped while training', \
             updated_at = $1, lease_until = NULL \
             WHERE state = 'running' AND lease_until < $1 AND attempts >= $2",
        )
        .bind(now)
        .bind(max_attempts)
        .execute(self.pool())
        .await?;
        let lock = match self.backend() {
            super::Backend::Postgres => " FOR UPDATE SKIP LOCKED",
            super::Backend::Sqlite => "",
        };
        let row = sqlx::query(sqlx::AssertSqlSafe(format!(
            "UPDATE jobs SET state = 'running', owner = $1, lease_until = $2, updated_at = $3, \
             attempts = attempts + 1 WHERE id = (SELECT id FROM jobs \
             WHERE state = 'queued' OR (state = 'running' AND lease_until < $3) \
             ORDER BY created_at, id LIMIT 1{lock}) RETURNING {COLUMNS}"
        )))
        .bind(owner)
        .bind(lease_until)
        .bind(now)
        .fetch_optional(self.pool())
        .await?;
        Ok(row.as_ref().map(from_row).transpose()?)
    }

    /// Hands every job `owner` is running back to the queue (a graceful stop): another replica
    /// takes them at once, and the interrupted attempt is not counted. Returns how many.
    pub async fn release_jobs(&self, owner: &str, now: i64) -> Result<u64, StoreError> {
        let done = sqlx::query(
            "UPDATE jobs SET state = 'queued', owner = NULL, lease_until = NULL, progress = 0, \
             updated_at = $1, attempts = CASE WHEN attempts > 0 THEN attempts - 1 ELSE 0 END \
             WHERE owner = $2 AND state = 'running'",
        )
        .bind(now)
        .bind(owner)
        .execute(self.pool())
        .await?;
        Ok(done.rows_affected())
    }

    /// Extends `owner`'s lease on a running job; false when the job is no longer its own.
    pub async fn renew_lease(
        &self,
        id: &str,
        owner: &str,
        lease_until: i64,
    ) -> Result<bool, StoreError> {
        let done = sqlx::query(
            "UPDATE jobs SET lease_until = $1 WHERE id = $2 AND owner = $3 AND state = 'running'",
        )
        .bind(lease_until)
        .bind(id)
        .bind(owner)
        .execute(self.pool())
        .await?;
        Ok(done.rows_affected() > 0)
    }

    /// Who holds a job and until when (for operators and tests).
    pub async fn job_lease(
        &self,
        id: &str,
    ) -> Result<(Option<String>, Option<i64>, i64), StoreError> {
        let row = sqlx::query("SELECT owner, lease_until, attempts FROM jobs WHERE id = $1")
            .bind(id)
            .fetch_optional(self.pool())
            .await?
            .ok_or(StoreError::NotFound)?;
        Ok((
            row.try_get("owner")?,
            row.try_get("lease_until")?,
            row.try_get("attempts")?,
        ))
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
}
