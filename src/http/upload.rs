//! Reading multipart uploads of walks: an optional `asf` part and one or more `amc` parts.

use super::error::ApiError;
use crate::service::ServiceError;
use axum::extract::Multipart;
use axum::extract::multipart::MultipartError;
use axum::http::StatusCode;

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
    /// The ASF skeleton (plain or gzip). Optional when the subject has a stored skeleton.
    #[schema(value_type = Option<String>, format = Binary)]
    asf: Option<Vec<u8>>,
    /// The AMC motion (plain or gzip). Sample uploads may repeat this part.
    #[schema(value_type = String, format = Binary)]
    amc: Vec<u8>,
}

fn multipart_error(error: MultipartError) -> ApiError {
    if error.status() == StatusCode::PAYLOAD_TOO_LARGE {
        // Re-raised as a bare 413 so the problem layer gives it its stable type.
        return ApiError(ServiceError::invalid("body", "payload-too-large"));
    }
    ApiError(ServiceError::invalid(
        "body",
        format!("malformed multipart body: {error}"),
    ))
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
        let file_name = field.file_name().map_or_else(
            || format!("{name}-{}", parts.amcs.len() + 1),
            str::to_string,
        );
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
            "amc" => parts.amcs.push((file_name, bytes.to_vec())),
            other => {
                return Err(UploadRejection::Api(ApiError(ServiceError::invalid(
                    other,
                    "unknown part: expected `asf` and `amc`",
                ))));
            }
        }
    }
    Ok(parts)
}

/// Why an upload could not be read.
#[derive(Debug)]
pub enum UploadRejection {
    /// The body exceeded the route's limit.
    TooLarge,
    /// Anything else.
    Api(ApiError),
}

impl UploadRejection {
    fn from_multipart(error: MultipartError) -> UploadRejection {
        if error.status() == StatusCode::PAYLOAD_TOO_LARGE {
            UploadRejection::TooLarge
        } else {
            UploadRejection::Api(multipart_error(error))
        }
    }
}

impl axum::response::IntoResponse for UploadRejection {
    fn into_response(self) -> axum::response::Response {
        match self {
            UploadRejection::TooLarge => {
                super::error::Problem::for_status(StatusCode::PAYLOAD_TOO_LARGE)
                    .detail("the upload exceeds this route's body limit")
                    .into_response()
            }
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
