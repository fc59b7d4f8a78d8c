//! Samples: uploaded walks (skeleton and motion bytes as received) with their quality report.

use super::{Store, StoreError};
use sqlx::Row;
use sqlx::any::AnyRow;

/// A sample's metadata (no motion bytes).
#[derive(Debug, Clone, PartialEq)]
pub struct SampleRow {
    /// Sample id.
    pub id: String,
    /// Owner.
    pub subject_id: String,
    /// Upload time, Unix milliseconds.
    pub created_at: i64,
    /// Frames in the motion.
    pub frames: i64,
    /// The quality report, JSON.
    pub quality_json: String,
    /// SHA-256 (hex) of the motion's values; `None` for samples stored before it was kept.
    pub content_sha256: Option<String>,
}

/// A sample's bytes, for training.
#[derive(Debug, Clone)]
pub struct SampleBlob {
    /// Sample id.
    pub id: String,
    /// The ASF the motion was read against.
    pub skeleton_asf: Vec<u8>,
    /// The AMC as uploaded (possibly gzip).
    pub amc: Vec<u8>,
}

fn from_row(row: &AnyRow) -> Result<SampleRow, sqlx::Error> {
    Ok(SampleRow {
        id: row.try_get("id")?,
        subject_id: row.try_get("subject_id")?,
        created_at: row.try_get("created_at")?,
        frames: row.try_get("frames")?,
        quality_json: row.try_get("quality_json")?,
        content_sha256: row.try_get("content_sha256")?,
    })
}

impl Store {
    /// Stores a sample; [`StoreError::NotFound`] when the subject does not exist.
    pub async fn insert_sample(
        &self,
        row: &SampleRow,
        skeleton_asf: &[u8],
        amc: &[u8],
    ) -> Result<(), StoreError> {
        let done = sqlx::query(
            "INSERT INTO samples (id, subject_id, created_at, frames, skeleton_asf, amc, quality_json, content_sha256) \
             SELECT $1, $2, $3, $4, $5, $6, $7, $8 WHERE EXISTS (SELECT 1 FROM subjects WHERE id = $2)",
        )
        .bind(&row.id)
        .bind(&row.subject_id)
        .bind(row.created_at)
        .bind(row.frames)
        .bind(skeleton_asf)
        .bind(amc)
        .bind(&row.quality_json)
        .bind(&row.content_sha256)
        .execute(self.pool())
        .await?;
        if done.rows_affected() == 0 {
            return Err(StoreError::NotFound);
        }
        Ok(())
    }

    /// Stores one upload in one transaction: the subject's skeleton (when given) and every
    /// sample, or nothing; [`StoreError::NotFound`] when the subject does not exist.
    pub async fn insert_upload(
        &self,
        subject_id: &str,
        skeleton_asf: Option<&[u8]>,
        samples: &[(SampleRow, &[u8], &[u8])],
    ) -> Result<(), StoreError> {
        let mut tx = self.pool().begin().await?;
        let exists = sqlx::query("SELECT id FROM subjects WHERE id = $1")
            .bind(subject_id)
            .fetch_optional(&mut *tx)
            .await?;
        if exists.is_none() {
            tx.rollback().await?;
            return Err(StoreError::NotFound);
        }
        if let Some(asf) = skeleton_asf {
            sqlx::query("UPDATE subjects SET skeleton_asf = $1 WHERE id = $2")
                .bind(super::deflated::deflate(asf))
                .bind(subject_id)
                .execute(&mut *tx)
                .await?;
        }
        for (row, asf, amc) in samples {
            sqlx::query(
                "INSERT INTO samples (id, subject_id, created_at, frames, skeleton_asf, amc, quality_json, content_sha256) \
                 VALUES ($1, $2, $3, $4, $5, $6, $7, $8)",
            )
            .bind(&row.id)
            .bind(subject_id)
            .bind(row.created_at)
            .bind(row.frames)
            .bind(*asf)
            .bind(*amc)
            .bind(&row.quality_json)
            .bind(&row.content_sha256)
            .execute(&mut *tx)
            .await?;
        }
        tx.commit().await?;
        Ok(())
    }

    /// The samples of a subject, oldest first.
    pub async fn samples_of(&self, subject_id: &str) -> Result<Vec<SampleRow>, StoreError> {
        let rows = sqlx::query(
            "SELECT id, subject_id, created_at, frames, quality_json, content_sha256 FROM samples \
             WHERE subject_id = $1 ORDER BY created_at, id",
        )
        .bind(subject_id)
        .fetch_all(self.pool())
        .await?;
        Ok(rows.iter().map(from_row).collect::<Result<_, _>>()?)
    }

    /// The bytes of every sample of a subject, oldest first.
    pub async fn sample_blobs(&self, subject_id: &str) -> Result<Vec<SampleBlob>, StoreError> {
        let rows = sqlx::query(
            "SELECT id, skeleton_asf, amc FROM samples WHERE subject_id = $1 ORDER BY created_at, id",
        )
        .bind(subject_id)
        .fetch_all(self.pool())
        .await?;
        rows.iter()
            .map(|row| {
                Ok(SampleBlob {
                    id: row.try_get("id")?,
                    skeleton_asf: row.try_get("skeleton_asf")?,
                    amc: row.try_get("amc")?,
                })
            })
            .collect::<Result<_, sqlx::Error>>()
            .map_err(StoreError::from)
    }

    /// The bytes of one sample of a subject; [`StoreError::NotFound`] when it has no such sample.
    pub async fn sample_blob(&self, subject_id: &str, id: &str) -> Result<SampleBlob, StoreError> {
        let row = sqlx::query(
            "SELECT id, skeleton_asf, amc FROM samples WHERE subject_id = $1 AND id = $2",
        )
        .bind(subject_id)
        .bind(id)
        .fetch_optional(self.pool())
        .await?
        .ok_or(StoreError::NotFound)?;
        Ok(SampleBlob {
            id: row.try_get("id")?,
            skeleton_asf: row.try_get("skeleton_asf")?,
            amc: row.try_get("amc")?,
        })
    }

    /// Deletes one sample of a subject and purges its bytes from the store's files.
    pub async fn delete_sample(&self, subject_id: &str, id: &str) -> Result<(), StoreError> {
        let done = sqlx::query("DELETE FROM samples WHERE subject_id = $1 AND id = $2")
            .bind(subject_id)
            .bind(id)
            .execute(self.pool())
            .await?;
        if done.rows_affected() == 0 {
            return Err(StoreError::NotFound);
        }
        self.purge_erased().await
    }

    /// Number of samples a subject has.
    pub async fn sample_count(&self, subject_id: &str) -> Result<i64, StoreError> {
        let row = sqlx::query("SELECT COUNT(*) AS n FROM samples WHERE subject_id = $1")
            .bind(subject_id)
            .fetch_one(self.pool())
            .await?;
        Ok(row.try_get("n")?)
    }
}
