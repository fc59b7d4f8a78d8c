//! Imported subjects (from bundles): one at a time, or many in one transaction.

use super::models::{ModelRow, insert_version, set_active_entry};
use super::{Store, StoreError};

/// A subject to create from a bundle: its record, skeleton, model versions and active version.
#[derive(Debug, Clone)]
pub struct ImportedSubject {
    /// The subject.
    pub subject: super::NewSubject,
    /// Its skeleton (ASF text), when the bundle carries one.
    pub skeleton_asf: Option<Vec<u8>>,
    /// Every model version, with its number.
    pub models: Vec<ModelRow>,
    /// The active version (one of `models`), when there is one.
    pub active_version: Option<i64>,
}

/// An imported subject's skeleton and model JSON, deflated.
struct Deflated {
    skeleton: Option<Vec<u8>>,
    models: Vec<Vec<u8>>,
}

/// The deflated texts of every subject of `batch`, computed on a blocking thread.
async fn deflate_batch(batch: &[ImportedSubject]) -> Result<Vec<Deflated>, StoreError> {
    let mut texts = Vec::new();
    for imported in batch {
        texts.extend(imported.skeleton_asf.clone());
        texts.extend(
            imported
                .models
                .iter()
                .map(|row| row.model_json.clone().into_bytes()),
        );
    }
    let mut deflated = super::deflated::deflate_all(texts).await?.into_iter();
    Ok(batch
        .iter()
        .map(|imported| Deflated {
            skeleton: imported.skeleton_asf.as_ref().and_then(|_| deflated.next()),
            models: deflated.by_ref().take(imported.models.len()).collect(),
        })
        .collect())
}

/// Inside a transaction: writes an imported subject and its versions.
async fn insert_imported(
    conn: &mut sqlx::AnyConnection,
    imported: &ImportedSubject,
    deflated: &Deflated,
) -> Result<(), StoreError> {
    let subject = &imported.subject;
    sqlx::query(
        "INSERT INTO subjects (id, display_name, consent_ref, retain_until, created_at, \
         active_version, skeleton_asf) VALUES ($1, $2, $3, $4, $5, $6, $7)",
    )
    .bind(&subject.id)
    .bind(&subject.display_name)
    .bind(&subject.consent_ref)
    .bind(&subject.retain_until)
    .bind(subject.created_at)
    .bind(imported.active_version)
    .bind(deflated.skeleton.as_deref())
    .execute(&mut *conn)
    .await?;
    for (row, model) in imported.models.iter().zip(&deflated.models) {
        insert_version(&mut *conn, row, row.version, model).await?;
    }
    Ok(())
}

/// Inside a transaction: the imported subject's entry in `active_models`.
async fn insert_active(
    conn: &mut sqlx::AnyConnection,
    imported: &ImportedSubject,
) -> Result<(), StoreError> {
    if let Some(version) = imported.active_version {
        let compact = imported
            .models
            .iter()
            .find(|row| row.version == version)
            .and_then(|row| row.compact.as_deref());
        set_active_entry(conn, &imported.subject.id, version, compact).await?;
    }
    Ok(())
}

/// Why a batch import failed: the item (0-based, within the batch) and the cause.
#[derive(Debug, thiserror::Error)]
#[error("{source}")]
pub struct BatchError {
    /// The failing item's index in the batch, when one item caused it.
    pub item: Option<usize>,
    /// What failed.
    #[source]
    pub source: StoreError,
}

impl Store {
    /// Creates a subject with its skeleton and model versions (an imported bundle), in one
    /// transaction.
    pub async fn import_subject(&self, imported: &ImportedSubject) -> Result<(), StoreError> {
        let deflated = deflate_batch(std::slice::from_ref(imported)).await?;
        let mut tx = self.pool().begin().await?;
        insert_imported(&mut tx, imported, &deflated[0]).await?;
        insert_active(&mut tx, imported).await?;
        self.announce(&mut tx, &imported.subject.id).await?;
        tx.commit().await?;
        Ok(())
    }

    /// Creates every subject of `batch` and appends `audit`, in one transaction: all of it, or
    /// nothing (the error names the first item that failed). The scoring entries are written
    /// after all the model rows, so that on SQLite a batch's entries lie together in the file.
    pub async fn import_subjects(
        &self,
        batch: &[ImportedSubject],
        audit: &[super::AuditRow],
    ) -> Result<(), BatchError> {
        let whole = |source: StoreError| BatchError { item: None, source };
        let deflated = deflate_batch(batch).await.map_err(whole)?;
        let mut tx = self.pool().begin().await.map_err(|e| whole(e.into()))?;
        for (item, (imported, deflated)) in batch.iter().zip(&deflated).enumerate() {
            let step = async {
                insert_imported(&mut tx, imported, deflated).await?;
                self.announce(&mut tx, &imported.subject.id).await
            };
            if let Err(source) = step.await {
                tx.rollback().await.ok();
                return Err(BatchError {
                    item: Some(item),
                    source,
                });
            }
        }
        for (item, imported) in batch.iter().enumerate() {
            if let Err(source) = insert_active(&mut tx, imported).await {
                tx.rollback().await.ok();
                return Err(BatchError {
                    item: Some(item),
                    source,
                });
            }
        }
        for event in audit {
            if let Err(source) = super::audit::insert_audit_on(&mut tx, event).await {
                tx.rollback().await.ok();
                return Err(whole(source));
            }
        }
        tx.commit().await.map_err(|e| whole(e.into()))?;
        Ok(())
    }
}
