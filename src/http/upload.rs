//! Reading multipart uploads of walks: an optional `asf` part and one or more `amc` parts.

use super::AppState;
use super::error::{ApiError, Problem};
use crate::service::ServiceError;
use axum::extract::multipart::MultipartError;
use axum::extract::{FromRequest, Multipart, Request};
use axum::http::{StatusCode, header};

/// The parts of a walk upload.
#[derive(Debug, Default)]
pub struct WalkParts {
    /// The skeleton, when sent.
    pub asf: Option<Vec<u8>>,
    /// `(file name, bytes)` of every `amc` part.
    pub amcs: Vec<(String, Vec<u8>)>,
}

/// The multipart form of a walk upload, for the API description.
#[derive(Debug, utoipa::ToSchema)]
#[allow(dead_code)]
pub struct WalkForm {
    /// The ASF skeleton (plain or gzip). Optional when the subject has a stored skeleton, and
    /// not needed with a BVH walk.
    #[schema(value_type = Option<String>, format = Binary)]
    asf: Option<Vec<u8>>,
    /// The AMC motion (plain or gzip). Sample uploads may repeat this part. A BVH is also taken
    /// here (recognised by its `HIERARCHY` start).
    #[schema(value_type = Option<String>, format = Binary)]
    amc: Option<Vec<u8>>,
    /// A BVH walk (plain or gzip), which carries its own skeleton, instead of `asf` + `amc`.
    /// Sample uploads may repeat this part.
    #[schema(value_type = Option<String>, format = Binary)]
    bvh: Option<Vec<u8>>,
}

fn multipart_error(error: MultipartError) -> ApiError {
    ApiError(ServiceError::invalid(
        "body",
        format!("malformed multipart body: {error}"),
    ))
}

/// Whether a body error comes from the route's size limit (also when the body was chunked and
/// the limit was hit while streaming).
fn hit_size_limit(error: &MultipartError) -> bool {
    if error.status() == StatusCode::PAYLOAD_TOO_LARGE {
        return true;
    }
    let mut source: Option<&(dyn std::error::Error + 'static)> = Some(error);
    while let Some(current) = source {
        if current.to_string().contains("length limit exceeded") {
            return true;
        }
        source = current.source();
    }
    false
}

/// A printable file name of at most 200 characters.
fn clean_name(name: &str) -> String {
    name.chars().filter(|c| !c.is_control()).take(200).collect()
}

/// A walk upload: `multipart/form-data` (else 415), every part read within the route's limit.
#[derive(Debug)]
pub struct WalkUpload(pub WalkParts);

impl FromRequest<AppState> for WalkUpload {
    type Rejection = UploadRejection;

    async fn from_request(request: Request, state: &AppState) -> Result<Self, UploadRejection> {
        let multipart_type = request
            .headers()
            .get(header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .is_some_and(|v| {
                v.trim_start()
                    .to_ascii_lowercase()
                    .starts_with("multipart/form-data")
            });
        if !multipart_type {
            return Err(UploadRejection::WrongType);
        }
        let multipart = Multipart::from_request(request, state)
            .await
            .map_err(|rejection| {
                UploadRejection::Api(ApiError(ServiceError::invalid(
                    "body",
                    format!("not a multipart body: {}", rejection.body_text()),
                )))
            })?;
        Ok(WalkUpload(read_walk_parts(multipart).await?))
    }
}

/// Reads every part; unknown part names are refused.
pub async fn read_walk_parts(mut multipart: Multipart) -> Result<WalkParts, UploadRejection> {
    let mut parts = WalkParts::default();
    loop {
        let field = match multipart.next_field().await {
            Ok(Some(field)) => field,
            Ok(None) => break,
            Err(error) => return Err(UploadRejection::from_multipart(error)),
        };
        let name = field.name().unwrap_or_default().to_string();
        let file_name = field
            .file_name()
            .map_or_else(|| format!("{name}-{}", parts.amcs.len() + 1), clean_name);
        let bytes = field
            .bytes()
            .await
            .map_err(UploadRejection::from_multipart)?;
        match name.as_str() {
            "asf" if parts.asf.is_none() => parts.asf = Some(bytes.to_vec()),
            "asf" => {
                return Err(UploadRejection::Api(ApiError(ServiceError::invalid(
                    "asf",
                    "send at most one `asf` part",
                ))));
            }
            // A walk: AMC (with the `asf` part) or BVH; the content decides which.
            "amc" | "bvh" => parts.amcs.push((file_name, bytes.to_vec())),
            other => {
                return Err(UploadRejection::Api(ApiError(ServiceError::invalid(
                    &clean_name(other),
                    "unknown part: expected `asf` and `amc` (or `bvh`)",
                ))));
            }
        }
    }
    Ok(parts)
}

/// Why an upload could not be read.
#[derive(Debug)]
pub enum UploadRejection {
    /// Not `multipart/form-data`.
    WrongType,
    /// The body exceeded the route's limit.
    TooLarge,
    /// Anything else.
    Api(ApiError),
}

impl UploadRejection {
    fn from_multipart(error: MultipartError) -> UploadRejection {
        if hit_size_limit(&error) {
            UploadRejection::TooLarge
        } else {
            UploadRejection::Api(multipart_error(error))
        }
    }
}

impl axum::response::IntoResponse for UploadRejection {
    fn into_response(self) -> axum::response::Response {
        match self {
            UploadRejection::WrongType => Problem::for_status(StatusCode::UNSUPPORTED_MEDIA_TYPE)
                .detail("send the walk as multipart/form-data with `asf` and `amc` parts")
                .into_response(),
            UploadRejection::TooLarge => Problem::for_status(StatusCode::PAYLOAD_TOO_LARGE)
                .detail("the upload exceeds this route's body limit")
                .into_response(),
            UploadRejection::Api(error) => error.into_response(),
        }
    }
}

impl From<ApiError> for UploadRejection {
    fn from(error: ApiError) -> Self {
        UploadRejection::Api(error)
    }
}

impl From<ServiceError> for UploadRejection {
    fn from(error: ServiceError) -> Self {
        UploadRejection::Api(ApiError(error))
    }
}
