//! Subjects and their samples: creation, listing, uploads with quality reports, erasure.

use super::error::ServiceError;
use super::subject_models::{STORED_RIG, STORED_SKELETON, same_layout};
use super::time::{is_date, now_ms, random_hex, today};
use super::walks::{self, Quality};
use super::{Principal, Scope, Service};
use crate::store::{Erasure, NewSubject, SampleRow, StoreError, SubjectRow};

/// A subject to create.
#[derive(Debug, Clone)]
pub struct CreateSubject {
    /// Caller-chosen id: 1 to 64 of `A-Z a-z 0-9 . _ -`.
    pub id: String,
    /// Display name.
    pub display_name: String,
    /// Reference to the consent record.
    pub consent_ref: String,
    /// `YYYY-MM-DD` after which the subject is erased automatically.
    pub retain_until: Option<String>,
}

/// One page of subjects.
#[derive(Debug, Clone)]
pub struct SubjectPage {
    /// The subjects.
    pub subjects: Vec<SubjectRow>,
    /// Cursor of the next page, when there may be one.
    pub next_cursor: Option<String>,
}

/// One uploaded file set: an optional skeleton and named motions.
#[derive(Debug, Clone, Default)]
pub struct SampleUpload {
    /// ASF bytes (plain or gzip); without it the subject's stored skeleton is used.
    pub asf: Option<Vec<u8>>,
    /// `(file name, AMC bytes)` pairs.
    pub amcs: Vec<(String, Vec<u8>)>,
}

/// A sample created from an upload.
#[derive(Debug, Clone)]
pub struct UploadedSample {
    /// The stored row.
    pub row: SampleRow,
    /// The uploaded file's name.
    pub file_name: String,
    /// Its quality report.
    pub quality: Quality,
}

/// Per-file results of an upload.
#[derive(Debug)]
pub struct UploadOutcome {
    /// Files stored.
    pub created: Vec<UploadedSample>,
    /// Files refused, with why.
    pub rejected: Vec<(String, ServiceError)>,
}

/// Checks a subject id.
pub fn check_subject_id(id: &str) -> Result<(), ServiceError> {
    let ok = (1..=64).contains(&id.len())
        && id
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'-'));
    if ok {
        Ok(())
    } else {
        Err(ServiceError::invalid(
            "id",
            "1 to 64 characters from A-Z a-z 0-9 . _ -",
        ))
    }
}

/// Checks what creating a subject and importing one both require: the id, a display name and a
/// consent reference of 1 to 200 printable characters, and a retention date (when given) that
/// is a real `YYYY-MM-DD` date not yet passed.
pub fn check_subject(request: &CreateSubject) -> Result<(), ServiceError> {
    check_subject_id(&request.id)?;
    check_text("display_name", &request.display_name, 200)?;
    check_text("consent_ref", &request.consent_ref, 200)?;
    if let Some(date) = &request.retain_until {
        if !is_date(date) {
            return Err(ServiceError::invalid("retain_until", "a date YYYY-MM-DD"));
        }
        if date.as_str() < today().as_str() {
            return Err(ServiceError::invalid("retain_until", "the date has passed"));
        }
    }
    Ok(())
}

fn check_text(field: &str, value: &str, max: usize) -> Result<(), ServiceError> {
    if value.trim().is_empty() || value.chars().count() > max || value.chars().any(char::is_control)
    {
        return Err(ServiceError::invalid(
            field,
            format!("1 to {max} printable characters"),
        ));
    }
    Ok(())
}

/// Frames, quality report and motion digest of a walk read from an upload.
type ReadWalk = (usize, Quality, String);

/// One uploaded file: its name, bytes, and what reading it gave.
type UploadedFile = (String, Vec<u8>, Result<ReadWalk, ServiceError>);

fn read_result(walk: &walks::Walk) -> ReadWalk {
    (
        walk.motion.frames(),
        walks::quality(walk, None),
        walks::content_sha256(&walk.motion),
    )
}

/// Reads BVH walks, each on its own rig, which must be the rig of the subject's stored walks (or,
/// for a subject with none, of the upload's first readable walk).
fn read_bvh_walks(
    files: Vec<(String, Vec<u8>)>,
    mut rig: Option<crate::mocap::Skeleton>,
    limits: &walks::WalkLimits,
) -> Result<Vec<UploadedFile>, ServiceError> {
    let mut budget = walks::Budget::new(limits);
    let mut results = Vec::with_capacity(files.len());
    for (name, bytes) in files {
        let read = match walks::read_any_walk(None, &bytes, limits, &mut budget) {
            Err(error @ ServiceError::PayloadTooLarge(_)) => return Err(error),
            Err(error) => Err(error),
            Ok(walk) => match &rig {
                Some(rig) => {
                    same_layout(rig, &walk.skeleton, STORED_RIG).map(|()| read_result(&walk))
                }
                None => {
                    rig = Some(walk.skeleton.clone());
                    Ok(read_result(&walk))
                }
            },
        };
        results.push((name, bytes, read));
    }
    Ok(results)
}

impl Service {
    /// Creates a subject.
    pub async fn create_subject(
        &self,
        who: &Principal,
        request: CreateSubject,
        request_id: Option<&str>,
    ) -> Result<SubjectRow, ServiceError> {
        who.require(Scope::Enroll)?;
        check_subject(&request)?;
        let new = NewSubject {
            id: request.id.clone(),
            display_name: request.display_name,
            consent_ref: request.consent_ref,
            retain_until: request.retain_until,
            created_at: now_ms(),
        };
        match self.store().insert_subject(&new).await {
            Err(StoreError::Conflict) => {
                return Err(ServiceError::Conflict(format!(
                    "subject `{}` exists already",
                    request.id
                )));
            }
            other => other?,
        }
        self.audit(
            &who.key_id,
            "subject.create",
            Some(&new.id),
            request_id,
            "ok",
        )
        .await;
        // The creator sees what it made, whether or not its key may read subjects.
        self.store()
            .subject(&new.id)
            .await
            .map_err(|e| ServiceError::from_store(e, "subject", &new.id))
    }

    /// One subject.
    pub async fn subject(&self, who: &Principal, id: &str) -> Result<SubjectRow, ServiceError> {
        who.require(Scope::Read)?;
        self.store()
            .subject(id)
            .await
            .map_err(|e| ServiceError::from_store(e, "subject", id))
    }

    /// A page of subjects in id order.
    pub async fn subjects(
        &self,
        who: &Principal,
        cursor: Option<&str>,
        limit: usize,
    ) -> Result<SubjectPage, ServiceError> {
        who.require(Scope::Read)?;
        let limit = limit.clamp(1, 100);
        let subjects = self.store().subjects_page(cursor, limit as i64).await?;
        let next_cursor = (subjects.len() == limit)
            .then(|| subjects.last().map(|s| s.id.clone()))
            .flatten();
        Ok(SubjectPage {
            subjects,
            next_cursor,
        })
    }

    /// Erases a subject: samples, every model version, jobs, the registry entry, and answers with
    /// what was removed. `actor` is a key id or `retention`.
    pub async fn erase_subject(
        &self,
        actor: &str,
        id: &str,
        request_id: Option<&str>,
    ) -> Result<(Erasure, bool), ServiceError> {
        let _writes = self.registry_writes.lock().await;
        let erased = self
            .store()
            .erase_subject(id)
            .await
            .map_err(|e| ServiceError::from_store(e, "subject", id))?;
        let cached = self.unregister(id);
        let outcome = format!(
            "samples={} models={} jobs={} registry={}",
            erased.samples, erased.models, erased.jobs, cached
        );
        self.audit(actor, "subject.erase", Some(id), request_id, &outcome)
            .await;
        Ok((erased, cached))
    }

    /// Erasure on behalf of a caller.
    pub async fn delete_subject(
        &self,
        who: &Principal,
        id: &str,
        request_id: Option<&str>,
    ) -> Result<(Erasure, bool), ServiceError> {
        who.require(Scope::Enroll)?;
        self.erase_subject(&who.key_id, id, request_id).await
    }

    /// Stores uploaded walks as samples of `subject_id`, each with its quality report.
    pub async fn upload_samples(
        &self,
        who: &Principal,
        subject_id: &str,
        upload: SampleUpload,
        request_id: Option<&str>,
    ) -> Result<UploadOutcome, ServiceError> {
        who.require(Scope::Enroll)?;
        if upload.amcs.is_empty() {
            return Err(ServiceError::invalid(
                "amc",
                "at least one AMC file is needed",
            ));
        }
        let stored_asf = self
            .store()
            .subject_skeleton(subject_id)
            .await
            .map_err(|e| ServiceError::from_store(e, "subject", subject_id))?;
        let stored = self.store().sample_count(subject_id).await?;
        let most = self.config().max_samples_per_subject;
        if stored as usize + upload.amcs.len() > most {
            return Err(ServiceError::Conflict(format!(
                "the subject has {stored} samples and may have at most {most}; delete some first"
            )));
        }
        let limits = self.config().walks.clone();
        let new_asf = upload.asf.clone();
        let amcs = upload.amcs;
        // A subject's walks are all on one rig: the first stored walk says which.
        let first_stored = match self.store().samples_of(subject_id).await?.first() {
            Some(sample) => Some(self.store().sample_blob(subject_id, &sample.id).await?),
            None => None,
        };
        // Parse on the CPU pool: the skeleton once, then the motions one at a time (each is
        // dropped once its quality is known), all within the request's decompression budget.
        let parsed = self
            .cpu
            .run(move || -> Result<_, ServiceError> {
                let bvh = amcs.iter().filter(|(_, bytes)| walks::is_bvh(bytes)).count();
                if bvh > 0 {
                    if bvh < amcs.len() {
                        return Err(ServiceError::invalid(
                            "amc",
                            "an upload holds AMC walks or BVH walks, not both",
                        ));
                    }
                    if new_asf.is_some() {
                        return Err(ServiceError::invalid(
                            "asf",
                            "BVH walks carry their own skeleton: send them without an `asf` part",
                        ));
                    }
                    let stored_rig = match &first_stored {
                        Some(blob) if !blob.skeleton_asf.is_empty() => {
                            return Err(ServiceError::LayoutMismatch(
                                "the subject's walks are AMC on its ASF skeleton; a subject's \
                                 walks are all AMC or all BVH of one rig"
                                    .into(),
                            ));
                        }
                        Some(blob) => Some(
                            walks::read_any_motion(
                                None,
                                &blob.amc,
                                &limits,
                                &mut walks::Budget::new(&limits),
                            )?
                            .0,
                        ),
                        None if stored_asf.is_some() => {
                            return Err(ServiceError::LayoutMismatch(
                                "the subject has an ASF skeleton: its walks are AMC on it".into(),
                            ));
                        }
                        None => None,
                    };
                    let results = read_bvh_walks(amcs, stored_rig, &limits)?;
                    return Ok((Vec::new(), results));
                }
                if first_stored
                    .as_ref()
                    .is_some_and(|blob| blob.skeleton_asf.is_empty())
                {
                    return Err(ServiceError::LayoutMismatch(
                        "the subject's walks are BVH; a subject's walks are all AMC or all BVH \
                         of one rig"
                            .into(),
                    ));
                }
                let mut budget = walks::Budget::new(&limits);
                let stored = match &stored_asf {
                    Some(bytes) => Some(walks::read_skeleton(
                        bytes,
                        &limits,
                        &mut walks::Budget::new(&limits),
                    )?),
                    None => None,
                };
                let (skeleton, asf_bytes) = match (&new_asf, stored) {
                    (Some(bytes), stored) => {
                        let skeleton = walks::read_skeleton(bytes, &limits, &mut budget)?;
                        if let Some(stored) = &stored {
                            same_layout(stored, &skeleton, STORED_SKELETON)?;
                        }
                        (skeleton, bytes.clone())
                    }
                    (None, Some(stored)) => (stored, stored_asf.clone().unwrap_or_default()),
                    (None, None) => {
                        return Err(ServiceError::NotReady(
                            "the subject has no stored skeleton: upload an `asf` part with the motion"
                                .into(),
                        ));
                    }
                };
                let mut results = Vec::with_capacity(amcs.len());
                for (name, bytes) in amcs {
                    let read = match walks::read_walk(skeleton.clone(), &bytes, &limits, &mut budget)
                    {
                        Ok(walk) => Ok(read_result(&walk)),
                        Err(error @ ServiceError::PayloadTooLarge(_)) => return Err(error),
                        Err(error) => Err(error),
                    };
                    results.push((name, bytes, read));
                }
                Ok((asf_bytes, results))
            })
            .await??;
        let (asf_bytes, results) = parsed;
        let mut outcome = UploadOutcome {
            created: Vec::new(),
            rejected: Vec::new(),
        };
        // A walk the subject holds already (or that came twice in this upload) is refused.
        let mut held: Vec<(String, String)> = self
            .store()
            .samples_of(subject_id)
            .await?
            .into_iter()
            .filter_map(|s| s.content_sha256.map(|hash| (hash, s.id)))
            .collect();
        let mut accepted = Vec::new();
        for (name, bytes, read) in results {
            let (frames, quality, hash) = match read {
                Ok(read) => read,
                Err(error) => {
                    outcome.rejected.push((name, error));
                    continue;
                }
            };
            if let Some((_, sample_id)) = held.iter().find(|(h, _)| *h == hash) {
                outcome.rejected.push((
                    name,
                    ServiceError::DuplicateWalk {
                        sample_id: sample_id.clone(),
                    },
                ));
                continue;
            }
            let row = SampleRow {
                id: random_hex(8),
                subject_id: subject_id.to_string(),
                created_at: now_ms(),
                frames: frames as i64,
                quality_json: serde_json::to_string(&quality).unwrap_or_default(),
                content_sha256: Some(hash.clone()),
            };
            held.push((hash, row.id.clone()));
            accepted.push((row, bytes, name, quality));
        }
        // The skeleton and every accepted walk in one transaction: all stored, or none.
        let writes: Vec<(SampleRow, &[u8], &[u8])> = accepted
            .iter()
            .map(|(row, bytes, _, _)| (row.clone(), asf_bytes.as_slice(), bytes.as_slice()))
            .collect();
        self.store()
            .insert_upload(
                subject_id,
                upload.asf.is_some().then_some(asf_bytes.as_slice()),
                &writes,
            )
            .await
            .map_err(|e| ServiceError::from_store(e, "subject", subject_id))?;
        for (row, _, name, quality) in accepted {
            self.audit(
                &who.key_id,
                "sample.enroll",
                Some(subject_id),
                request_id,
                &format!("sample={} frames={}", row.id, row.frames),
            )
            .await;
            outcome.created.push(UploadedSample {
                row,
                file_name: name,
                quality,
            });
        }
        Ok(outcome)
    }

    /// The samples of a subject.
    pub async fn samples(
        &self,
        who: &Principal,
        subject_id: &str,
    ) -> Result<Vec<SampleRow>, ServiceError> {
        self.subject(who, subject_id).await?;
        Ok(self.store().samples_of(subject_id).await?)
    }

    /// Deletes one sample (models trained on it keep existing until retrained or erased).
    pub async fn delete_sample(
        &self,
        who: &Principal,
        subject_id: &str,
        sample_id: &str,
        request_id: Option<&str>,
    ) -> Result<(), ServiceError> {
        who.require(Scope::Enroll)?;
        self.store()
            .delete_sample(subject_id, sample_id)
            .await
            .map_err(|e| ServiceError::from_store(e, "sample", sample_id))?;
        self.audit(
            &who.key_id,
            "sample.delete",
            Some(subject_id),
            request_id,
            &format!("sample={sample_id}"),
        )
        .await;
        Ok(())
    }
}
