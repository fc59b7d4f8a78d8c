//! `/v1/subjects`: create, list, get, erase; samples; model versions.

use super::AppState;
use super::auth::{Auth, RequestId};
use super::error::{ApiResult, Problem, problem_for};
use super::idempotent::{self, Created};
use super::upload::{UploadRejection, WalkForm, WalkParts, WalkUpload};
use crate::service::{CreateSubject, Fingerprint, Quality, SampleUpload, Scope, rfc3339};
use crate::store::{SampleRow, SubjectRow};
use axum::Json;
use axum::extract::{Path, Query, State};
use axum::http::{HeaderMap, StatusCode};
use axum::response::Response;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// Subject routes.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(create_subject, list_subjects))
        .routes(routes!(get_subject, delete_subject))
        .merge(super::models::router())
}

/// Sample routes (their own body limit).
pub fn samples_router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(upload_samples, list_samples))
        .routes(routes!(delete_sample))
}

/// A subject to enroll.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
struct NewSubjectBody {
    /// Caller-chosen id: 1 to 64 of `A-Z a-z 0-9 . _ -`.
    #[schema(min_length = 1, max_length = 64, pattern = "^[A-Za-z0-9._-]{1,64}$")]
    id: String,
    /// Display name.
    #[schema(min_length = 1, max_length = 200)]
    display_name: String,
    /// Reference to the consent record held by the operator.
    #[schema(min_length = 1, max_length = 200)]
    consent_ref: String,
    /// Date after which the subject is erased automatically.
    #[schema(format = Date)]
    retain_until: Option<String>,
}

/// An enrolled subject.
#[derive(Debug, Serialize, ToSchema)]
pub(super) struct SubjectView {
    id: String,
    display_name: String,
    consent_ref: String,
    #[schema(format = Date)]
    retain_until: Option<String>,
    #[schema(format = DateTime)]
    created_at: String,
    /// Stored samples.
    samples: i64,
    /// Whether a skeleton is stored (AMC-only uploads possible).
    has_skeleton: bool,
    /// The model version that serves, when trained.
    active_version: Option<i64>,
}

impl From<SubjectRow> for SubjectView {
    fn from(row: SubjectRow) -> Self {
        SubjectView {
            id: row.id,
            display_name: row.display_name,
            consent_ref: row.consent_ref,
            retain_until: row.retain_until,
            created_at: rfc3339(row.created_at),
            samples: row.samples,
            has_skeleton: row.has_skeleton,
            active_version: row.active_version,
        }
    }
}

/// One page of subjects.
#[derive(Debug, Serialize, ToSchema)]
struct SubjectList {
    subjects: Vec<SubjectView>,
    /// Pass as `cursor` for the next page; absent on the last page.
    next_cursor: Option<String>,
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
struct ListQuery {
    /// `next_cursor` of the previous page.
    cursor: Option<String>,
    /// Page size, 1 to 100 (default 20).
    #[param(minimum = 1, maximum = 100)]
    limit: Option<u32>,
}

/// What an erasure removed.
#[derive(Debug, Serialize, ToSchema)]
struct ErasureView {
    subject_id: String,
    /// Samples deleted.
    samples: u64,
    /// Model versions deleted.
    model_versions: u64,
    /// Training jobs deleted (running ones are cancelled).
    jobs: u64,
    /// Whether the active model was dropped from the in-memory registry.
    registry_entry: bool,
}

#[utoipa::path(post, path = "/v1/subjects", tag = "subjects",
    request_body = NewSubjectBody,
    params(("Idempotency-Key" = Option<String>, Header, description = "Makes retries safe")),
    responses(
        (status = 201, description = "Enrolled", body = SubjectView,
            headers(("location" = String, description = "The subject's URL"))),
        (status = 409, description = "The id is taken", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid fields", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["enroll"])))]
async fn create_subject(
    State(state): State<AppState>,
    Auth(who): Auth,
    request_id: RequestId,
    headers: HeaderMap,
    Json(body): Json<NewSubjectBody>,
) -> ApiResult<Response> {
    who.require(Scope::Enroll)?;
    let fingerprint = Fingerprint::new("POST /v1/subjects")
        .field("id", body.id.as_bytes())
        .field("display_name", body.display_name.as_bytes())
        .field("consent_ref", body.consent_ref.as_bytes())
        .optional(
            "retain_until",
            body.retain_until.as_deref().map(str::as_bytes),
        );
    let key = idempotent::key_of(&headers);
    let subject_id = body.id.clone();
    idempotent::run(
        &state,
        &who,
        key,
        fingerprint,
        Some(&subject_id),
        || async {
            let row = state
                .service
                .create_subject(
                    &who,
                    CreateSubject {
                        id: body.id,
                        display_name: body.display_name,
                        consent_ref: body.consent_ref,
                        retain_until: body.retain_until,
                    },
                    request_id.as_deref(),
                )
                .await?;
            let location = format!("/v1/subjects/{}", row.id);
            let id = row.id.clone();
            Ok(Created::json(StatusCode::CREATED, &SubjectView::from(row))
                .at(location)
                .about(&id))
        },
    )
    .await
}

#[utoipa::path(get, path = "/v1/subjects", tag = "subjects", params(ListQuery),
    responses((status = 200, description = "A page of subjects in id order", body = SubjectList)),
    security(("bearer" = ["read"])))]
async fn list_subjects(
    State(state): State<AppState>,
    Auth(who): Auth,
    Query(query): Query<ListQuery>,
) -> ApiResult<Json<SubjectList>> {
    let page = state
        .service
        .subjects(
            &who,
            query.cursor.as_deref(),
            query.limit.unwrap_or(20) as usize,
        )
        .await?;
    Ok(Json(SubjectList {
        subjects: page.subjects.into_iter().map(SubjectView::from).collect(),
        next_cursor: page.next_cursor,
    }))
}

#[utoipa::path(get, path = "/v1/subjects/{subject_id}", tag = "subjects",
    params(("subject_id" = String, Path)),
    responses(
        (status = 200, description = "The subject", body = SubjectView),
        (status = 404, description = "No such subject", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["read"])))]
async fn get_subject(
    State(state): State<AppState>,
    Auth(who): Auth,
    Path(subject_id): Path<String>,
) -> ApiResult<Json<SubjectView>> {
    Ok(Json(state.service.subject(&who, &subject_id).await?.into()))
}

#[utoipa::path(delete, path = "/v1/subjects/{subject_id}", tag = "subjects",
    params(("subject_id" = String, Path)),
    responses(
        (status = 200, description = "Erased: samples, every model version, jobs, cached state", body = ErasureView),
        (status = 404, description = "No such subject", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["enroll"])))]
async fn delete_subject(
    State(state): State<AppState>,
    Auth(who): Auth,
    request_id: RequestId,
    Path(subject_id): Path<String>,
) -> ApiResult<Json<ErasureView>> {
    let (erased, cached) = state
        .service
        .delete_subject(&who, &subject_id, request_id.as_deref())
        .await?;
    Ok(Json(ErasureView {
        subject_id,
        samples: erased.samples,
        model_versions: erased.models,
        jobs: erased.jobs,
        registry_entry: cached,
    }))
}

/// A stored sample and its quality report.
#[derive(Debug, Serialize, ToSchema)]
struct SampleView {
    id: String,
    subject_id: String,
    #[schema(format = DateTime)]
    created_at: String,
    frames: i64,
    quality: Quality,
    /// The uploaded file's name (uploads only).
    #[serde(skip_serializing_if = "Option::is_none")]
    file_name: Option<String>,
}

fn sample_view(row: SampleRow, file_name: Option<String>) -> SampleView {
    let quality = serde_json::from_str(&row.quality_json).unwrap_or(Quality {
        frames: row.frames as usize,
        duration_s: 0.0,
        frame_rate_hz: 0.0,
        channels: 0,
        layout_ok: true,
        warnings: Vec::new(),
    });
    SampleView {
        id: row.id,
        subject_id: row.subject_id,
        created_at: rfc3339(row.created_at),
        frames: row.frames,
        quality,
        file_name,
    }
}

/// A file that was not stored, and why.
#[derive(Debug, Serialize, ToSchema)]
struct RejectedFile {
    file_name: String,
    problem: Problem,
}

/// Per-file results of an upload.
#[derive(Debug, Serialize, ToSchema)]
struct UploadResult {
    /// Files stored as samples.
    samples: Vec<SampleView>,
    /// Files refused.
    rejected: Vec<RejectedFile>,
}

#[derive(Debug, Serialize, ToSchema)]
struct SampleList {
    samples: Vec<SampleView>,
}

#[utoipa::path(post, path = "/v1/subjects/{subject_id}/samples", tag = "samples",
    params(("subject_id" = String, Path),
        ("Idempotency-Key" = Option<String>, Header, description = "Makes retries safe")),
    request_body(content = WalkForm, content_type = "multipart/form-data",
        description = "`asf` (optional when a skeleton is stored) and one or more `amc` parts, or one or more \
            BVH walks (`bvh` or `amc` parts) and no `asf`; plain or gzip. A subject's walks are all AMC on its \
            ASF or all BVH on one rig"),
    responses(
        (status = 201, description = "At least one sample stored; per-file results", body = UploadResult),
        (status = 404, description = "No such subject", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "No skeleton to read the walks with, the subject has as many samples as it may, \
            or (type `duplicate-walk`) every walk sent is one the subject holds already: the same motion values, \
            whatever the compression, comments or line endings. Such files are listed in `rejected` when others \
            were stored", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "Body too large, or its files decompress to more than the request's budget", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "Not multipart/form-data", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "No file could be stored; `line`/`column` locate the error. Type \
            `layout-mismatch`: the walks are on another rig or format than the subject's stored walks", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["enroll"])))]
async fn upload_samples(
    State(state): State<AppState>,
    Auth(who): Auth,
    request_id: RequestId,
    Path(subject_id): Path<String>,
    headers: HeaderMap,
    WalkUpload(parts): WalkUpload,
) -> Result<Response, UploadRejection> {
    who.require(Scope::Enroll)?;
    let key = idempotent::key_of(&headers);
    let (fingerprint, parts) =
        upload_fingerprint(&state, &subject_id, parts, key.is_some()).await?;
    let response = idempotent::run(
        &state,
        &who,
        key,
        fingerprint,
        Some(&subject_id),
        || async {
            let outcome = state
                .service
                .upload_samples(
                    &who,
                    &subject_id,
                    SampleUpload {
                        asf: parts.asf,
                        amcs: parts.amcs,
                    },
                    request_id.as_deref(),
                )
                .await?;
            Ok(Created::json(StatusCode::CREATED, &upload_result(outcome)?).about(&subject_id))
        },
    )
    .await?;
    Ok(response)
}

/// The fingerprint of an upload: the path, each part's name and its bytes' SHA-256 (not the raw
/// multipart body, whose boundary changes on every retry). Hashing runs on the CPU pool, and only
/// when the request has an Idempotency-Key.
async fn upload_fingerprint(
    state: &AppState,
    subject_id: &str,
    parts: WalkParts,
    needed: bool,
) -> Result<(Fingerprint, WalkParts), super::error::ApiError> {
    let fingerprint = Fingerprint::new("POST /v1/subjects/{subject_id}/samples")
        .field("subject", subject_id.as_bytes());
    if !needed {
        return Ok((fingerprint, parts));
    }
    Ok(state
        .service
        .cpu_pool()
        .run(move || {
            let asf = parts.asf.as_ref().map(|b| Sha256::digest(b).to_vec());
            let mut fingerprint = fingerprint.optional("asf", asf.as_deref());
            for (name, bytes) in &parts.amcs {
                fingerprint = fingerprint
                    .field("amc", name.as_bytes())
                    .field("bytes", &Sha256::digest(bytes));
            }
            (fingerprint, parts)
        })
        .await?)
}

/// The per-file results of an upload; an upload that stored nothing is the first file's error.
fn upload_result(
    mut outcome: crate::service::UploadOutcome,
) -> Result<UploadResult, super::error::ApiError> {
    if outcome.created.is_empty() && !outcome.rejected.is_empty() {
        let (_, error) = outcome.rejected.remove(0);
        return Err(error.into());
    }
    let result = UploadResult {
        samples: outcome
            .created
            .into_iter()
            .map(|s| {
                let mut view = sample_view(s.row, Some(s.file_name));
                view.quality = s.quality;
                view
            })
            .collect(),
        rejected: outcome
            .rejected
            .into_iter()
            .map(|(file_name, error)| RejectedFile {
                file_name,
                problem: problem_for(&error),
            })
            .collect(),
    };
    Ok(result)
}

#[utoipa::path(get, path = "/v1/subjects/{subject_id}/samples", tag = "samples",
    params(("subject_id" = String, Path)),
    responses(
        (status = 200, description = "The subject's samples, oldest first", body = SampleList),
        (status = 404, description = "No such subject", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["read"])))]
async fn list_samples(
    State(state): State<AppState>,
    Auth(who): Auth,
    Path(subject_id): Path<String>,
) -> ApiResult<Json<SampleList>> {
    let rows = state.service.samples(&who, &subject_id).await?;
    Ok(Json(SampleList {
        samples: rows.into_iter().map(|r| sample_view(r, None)).collect(),
    }))
}

#[utoipa::path(delete, path = "/v1/subjects/{subject_id}/samples/{sample_id}", tag = "samples",
    params(("subject_id" = String, Path), ("sample_id" = String, Path)),
    responses(
        (status = 204, description = "Deleted"),
        (status = 404, description = "No such sample", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["enroll"])))]
async fn delete_sample(
    State(state): State<AppState>,
    Auth(who): Auth,
    request_id: RequestId,
    Path((subject_id, sample_id)): Path<(String, String)>,
) -> ApiResult<StatusCode> {
    state
        .service
        .delete_sample(&who, &subject_id, &sample_id, request_id.as_deref())
        .await?;
    Ok(StatusCode::NO_CONTENT)
}
