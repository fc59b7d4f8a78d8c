//! Importing a gallery: many bundles in one request, in batches. Every bundle of a batch passes
//! every check a single import applies (signature, payload, every model as a trained one); then
//! the batch is stored in one transaction (subjects, model versions, scoring entries and audit
//! events) and joins the registry as one change. A bad bundle stops the import: the batches
//! before it stay stored, nothing of its batch is.

use super::bundle::Bundle;
use super::bundle_import::{Checked, check_bundle, trust_label};
use super::error::ServiceError;
use super::time::{now_ms, random_hex};
use super::{Principal, RegisteredModel, Scope, Service};
use crate::store::{AuditRow, ImportedSubject, StoreError};
use futures_util::{Stream, StreamExt};
use rayon::prelude::*;
use std::collections::HashSet;
use std::sync::Arc;

/// Most bundles stored in one transaction.
pub const IMPORT_BATCH: usize = 256;
/// Most bytes of bundle text held for one batch (a batch closes early when it reaches them).
pub const IMPORT_BATCH_BYTES: usize = 64 << 20;

/// What a bulk import stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImportSummary {
    /// Subjects created.
    pub imported: usize,
    /// Transactions they were stored in.
    pub batches: usize,
}

/// A checked batch: what to store, the registry entries and the audit events.
struct Prepared {
    imported: Vec<ImportedSubject>,
    entries: Vec<RegisteredModel>,
    audit: Vec<AuditRow>,
}

/// The subject a bundle names, for an error message (only when its payload parses).
fn subject_of(line: &[u8]) -> Option<String> {
    let bundle: Bundle = serde_json::from_slice(line).ok()?;
    let payload: serde_json::Value = serde_json::from_str(&bundle.payload).ok()?;
    Some(payload.get("subject")?.get("id")?.as_str()?.to_string())
}

impl Service {
    /// Imports bundles, one per item of `lines` (the JSON text of a [`Bundle`] each), in
    /// batches of at most [`IMPORT_BATCH`] bundles or [`IMPORT_BATCH_BYTES`]. Each new subject
    /// is audited as `subject.import`. Stops at the first bad item with
    /// [`ServiceError::ImportStopped`], naming it and how many bundles earlier batches stored.
    pub async fn import_bundles<S>(
        &self,
        who: &Principal,
        lines: S,
        allow_unsigned: bool,
        request_id: Option<&str>,
    ) -> Result<ImportSummary, ServiceError>
    where
        S: Stream<Item = Result<Vec<u8>, ServiceError>>,
    {
        who.require(Scope::Enroll)?;
        if allow_unsigned {
            who.require(Scope::Admin)?;
        }
        let mut lines = std::pin::pin!(lines.fuse());
        let mut summary = ImportSummary {
            imported: 0,
            batches: 0,
        };
        let stopped = |item: usize, subject_id: Option<String>, imported: usize, source| {
            ServiceError::ImportStopped {
                item,
                subject_id,
                imported,
                source: Box::new(source),
            }
        };
        let mut next_item = 0;
        // The batch checked and waiting to be stored: while one batch is written, the next is
        // read and checked.
        let mut pending: Option<(usize, Prepared)> = None;
        loop {
            let first = next_item;
            let mut batch = Vec::new();
            let mut bytes = 0;
            let mut read_error = None;
            while batch.len() < IMPORT_BATCH && bytes < IMPORT_BATCH_BYTES {
                match lines.next().await {
                    None => break,
                    Some(Err(error)) => {
                        read_error = Some(error);
                        break;
                    }
                    Some(Ok(line)) => {
                        bytes += line.len();
                        batch.push(line);
                        next_item += 1;
                    }
                }
            }
            let check = async {
                if batch.is_empty() || read_error.is_some() {
                    return None;
                }
                Some(
                    self.prepare_batch(who, batch, allow_unsigned, request_id)
                        .await,
                )
            };
            let write = async {
                match pending.take() {
                    Some((at, prepared)) => self.store_batch(at, prepared).await.map(Some),
                    None => Ok(None),
                }
            };
            let (checked, written) = tokio::join!(check, write);
            match written {
                Ok(Some(count)) => {
                    summary.imported += count;
                    summary.batches += 1;
                }
                Ok(None) => {}
                Err((item, subject, error)) => {
                    return Err(stopped(item, subject, summary.imported, error));
                }
            }
            if let Some(error) = read_error {
                return Err(stopped(next_item, None, summary.imported, error));
            }
            match checked {
                None => return Ok(summary),
                Some(Ok(prepared)) => pending = Some((first, prepared)),
                Some(Err((index, subject, error))) => {
                    return Err(stopped(first + index, subject, summary.imported, error));
                }
            }
        }
    }

    /// Stores a checked batch whose first item is `first` and registers it; its size, or the
    /// failing item, its subject and the error.
    async fn store_batch(
        &self,
        first: usize,
        prepared: Prepared,
    ) -> Result<usize, (usize, Option<String>, ServiceError)> {
        let count = prepared.imported.len();
        let _writes = self.registry_writes.lock().await;
        if let Err(failure) = self
            .store()
            .import_subjects(&prepared.imported, &prepared.audit)
            .await
        {
            let subject = failure
                .item
                .map(|i| prepared.imported[i].subject.id.clone());
            let error = match failure.source {
                StoreError::Conflict => ServiceError::Conflict(match &subject {
                    Some(id) => format!("subject `{id}` exists already"),
                    None => "a subject of the batch exists already".into(),
                }),
                other => other.into(),
            };
            return Err((first + failure.item.unwrap_or(0), subject, error));
        }
        self.registry().upsert_all(prepared.entries);
        Ok(count)
    }

    /// Checks a batch on the CPU pool (bundles in parallel); the first bad one's index,
    /// subject and error.
    async fn prepare_batch(
        &self,
        who: &Principal,
        batch: Vec<Vec<u8>>,
        allow_unsigned: bool,
        request_id: Option<&str>,
    ) -> Result<Prepared, (usize, Option<String>, ServiceError)> {
        let limits = self.config().walks.clone();
        let layouts = Arc::clone(self.registry().layouts());
        let keys = self.bundle_keys().clone();
        let actor = who.key_id.clone();
        let request_id = request_id.map(str::to_string);
        self.cpu
            .run(move || {
                let checked: Vec<Result<Checked, ServiceError>> = batch
                    .par_iter()
                    .map(|line| {
                        let bundle: Bundle = serde_json::from_slice(line).map_err(|e| {
                            ServiceError::invalid("bundle", format!("not a bundle: {e}"))
                        })?;
                        check_bundle(&bundle, allow_unsigned, &keys, &limits, &layouts)
                    })
                    .collect();
                let mut prepared = Prepared {
                    imported: Vec::with_capacity(checked.len()),
                    entries: Vec::new(),
                    audit: Vec::with_capacity(checked.len()),
                };
                let mut ids = HashSet::new();
                let mut active = Vec::with_capacity(checked.len());
                let at = now_ms();
                for (index, result) in checked.into_iter().enumerate() {
                    let checked = result.map_err(|e| (index, subject_of(&batch[index]), e))?;
                    let id = checked.imported.subject.id.clone();
                    if !ids.insert(id.clone()) {
                        let error = ServiceError::Conflict(format!(
                            "subject `{id}` appears twice in the batch"
                        ));
                        return Err((index, Some(id), error));
                    }
                    prepared.audit.push(AuditRow {
                        id: random_hex(12),
                        at,
                        actor: actor.clone(),
                        action: "subject.import".into(),
                        subject_id: Some(id.clone()),
                        request_id: request_id.clone(),
                        outcome: format!(
                            "models={} {} batch",
                            checked.imported.models.len(),
                            trust_label(&checked.signer)
                        ),
                    });
                    if let Some((version, pipeline, mut model)) = checked.active {
                        model.rename(&id);
                        active.push((id, version, pipeline, Arc::new(model)));
                    }
                    prepared.imported.push(checked.imported);
                }
                prepared.entries = RegisteredModel::from_models(active, &layouts);
                Ok(prepared)
            })
            .await
            .map_err(|e| (0, None, e))?
    }
}
