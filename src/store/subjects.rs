//! Subjects: the people enrolled, with their consent reference and retention date; erasure.

use super::{Store, StoreError};
use sqlx::Row;
use sqlx::any::AnyRow;

/// A subject as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct SubjectRow {
    /// Caller-chosen id.
    pub id: String,
    /// Display name.
    pub display_name: String,
    /// Reference to the consent record held by the operator.
    pub consent_ref: String,
    /// Date (`YYYY-MM-DD`) after which the subject must be erased, when set.
    pub retain_until: Option<String>,
    /// Creation time, Unix milliseconds.
    pub created_at: i64,
    /// Whether a skeleton (ASF) is stored for AMC-only uploads.
    pub has_skeleton: bool,
    /// The active model version, when one is trained.
    pub active_version: Option<i64>,
    /// Number of stored samples.
    pub samples: i64,
}

/// A subject to create.
#[derive(Debug, Clone)]
pub struct NewSubject {
    /// Caller-chosen id.
    pub id: String,
    /// Display name.
    pub display_name: String,
    /// Consent reference.
    pub consent_ref: String,
    /// Retention date.
    pub retain_until: Option<String>,
    /// Creation time, Unix milliseconds.
    pub created_at: i64,
}

/// What an erasure removed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Erasure {
    /// Samples deleted.
    pub samples: u64,
    /// Model versions deleted.
    pub models: u64,
    /// Training jobs deleted.
    pub jobs: u64,
}

const SELECT: &str = "SELECT s.id, s.display_name, s.consent_ref, s.retain_until, s.created_at, \
     CASE WHEN s.skeleton_asf IS NULL THEN 0 ELSE 1 END AS has_skeleton, s.active_version, \
     (SELECT COUNT(*) FROM samples x WHERE x.subject_id = s.id) AS samples FROM subjects s";

fn from_row(row: &AnyRow) -> Result<SubjectRow, sqlx::Error> {
    Ok(SubjectRow {
        id: row.try_get("id")?,
        display_name: row.try_get("display_name")?,
        consent_ref: row.try_get("consent_ref")?,
        retain_until: row.try_get("retain_until")?,
        created_at: row.try_get("created_at")?,
        has_skeleton: row.try_get::<i32, _>("has_skeleton")? != 0,
        active_version: row.try_get("active_version")?,
        samples: row.try_get("samples")?,
    })
}

impl Store {
    /// Creates a subject; [`StoreError::Conflict`] when the id is taken.
    pub async fn insert_subject(&self, subject: &NewSubject) -> Result<(), StoreError> {
        sqlx::query(
            "INSERT INTO subjects (id, display_name, consent_ref, retain_until, created_at) \
             VALUES ($1, $2, $3, $4, $5)",
        )
        .bind(&subject.id)
        .bind(&subject.display_name)
        .bind(&subject.consent_ref)
        .bind(&subject.retain_until)
        .bind(subject.created_at)
        .execute(self.pool())
        .await?;
        Ok(())
    }

    /// One subject.
    pub async fn subject(&self, id: &str) -> Result<SubjectRow, StoreError> {
        let sql = format!("{SELECT} WHERE s.id = $1");
        let row = sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(id)
            .fetch_optional(self.pool())
            .await?
            .ok_or(StoreError::NotFound)?;
        Ok(from_row(&row)?)
    }

    /// Subjects in id order after `after` (exclusive), at most `limit`.
    pub async fn subjects_page(
        &self,
        after: Option<&str>,
        limit: i64,
    ) -> Result<Vec<SubjectRow>, StoreError> {
        let sql = format!("{SELECT} WHERE s.id > $1 ORDER BY s.id LIMIT $2");
        let rows = sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(after.unwrap_or(""))
            .bind(limit)
            .fetch_all(self.pool())
            .await?;
        Ok(rows.iter().map(from_row).collect::<Result<_, _>>()?)
    }

    /// Ids of subjects whose retention date is before `today` (`YYYY-MM-DD`).
    pub async fn expired_subjects(&self, today: &str) -> Result<Vec<String>, StoreError> {
        let rows = sqlx::query(
            "SELECT id FROM subjects WHERE retain_until IS NOT NULL AND retain_until < $1",
        )
        .bind(today)
        .fetch_all(self.pool())
        .await?;
        Ok(rows
            .iter()
            .map(|row| row.try_get("id"))
            .collect::<Result<_, _>>()?)
    }

    /// Stores the skeleton used for AMC-only uploads.
    pub async fn set_subject_skeleton(&self, id: &str, asf: &[u8]) -> Result<(), StoreError> {
        let done = sqlx::query("UPDATE subjects SET skeleton_asf = $1 WHERE id = $2")
            .bind(super::deflated::deflate(asf))
            .bind(id)
            .execute(self.pool())
            .await?;
        if done.rows_affected() == 0 {
            return Err(StoreError::NotFound);
        }
        Ok(())
    }

    /// The stored skeleton of a subject, when there is one.
    pub async fn subject_skeleton(&self, id: &str) -> Result<Option<Vec<u8>>, StoreError> {
        let row = sqlx::query("SELECT skeleton_asf FROM subjects WHERE id = $1")
            .bind(id)
            .fetch_optional(self.pool())
            .await?
            .ok_or(StoreError::NotFound)?;
        let stored: Option<Vec<u8>> = row.try_get("skeleton_asf")?;
        Ok(stored.map(super::deflated::skeleton_text))
    }

    /// Deletes a subject and everything derived from it, in one transaction, then purges the
    /// deleted bytes from the store's files ([`Store::purge_erased`]).
    pub async fn erase_subject(&self, id: &str) -> Result<Erasure, StoreError> {
        let mut tx = self.pool().begin().await?;
        let samples = sqlx::query("DELETE FROM samples WHERE subject_id = $1")
            .bind(id)
            .execute(&mut *tx)
            .await?
            .rows_affected();
        sqlx::query("DELETE FROM active_models WHERE subject_id = $1")
            .bind(id)
            .execute(&mut *tx)
            .await?;
        let models = sqlx::query("DELETE FROM models WHERE subject_id = $1")
            .bind(id)
            .execute(&mut *tx)
            .await?
            .rows_affected();
        let jobs = sqlx::query("DELETE FROM jobs WHERE subject_id = $1")
            .bind(id)
            .execute(&mut *tx)
            .await?
            .rows_affected();
        let subjects = sqlx::query("DELETE FROM subjects WHERE id = $1")
            .bind(id)
            .execute(&mut *tx)
            .await?
            .rows_affected();
        if subjects == 0 {
            tx.rollback().await?;
            return Err(StoreError::NotFound);
        }
        // Idempotency records of requests about the subject (its creation, uploads, import).
        sqlx::query("DELETE FROM idempotency_records WHERE subject_id = $1")
            .bind(id)
            .execute(&mut *tx)
            .await?;
        self.announce(&mut tx, id).await?;
        tx.commit().await?;
        self.purge_erased().await?;
        Ok(Erasure {
            samples,
            models,
            jobs,
        })
    }
}
