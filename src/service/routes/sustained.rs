//! `POST /v1/sustained-slamming`: one sustained-slamming run (sustained.md), planned like a
//! study of one unit (see [`crate::service::studies`]): cached by its id, answered at once
//! when small, a job when expected to need more than `studies.max_sync_events` single
//! events' worth of work (or when `async` is asked for), its job result and CSV at
//! `/v1/jobs/{id}`.

use axum::body::Body;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Query, State};
use axum::http::{HeaderMap, Response};
use bytes::Bytes;

use super::studies::{study, IfNoneMatch, StudyBody, StudyQuery, StudyResponses, StudyRoute};
use crate::service::problem::ApiError;
use crate::service::state::AppState;
use crate::service::studies::StudyRequest;
use crate::sustained::{SustainedRequest, SustainedResult};

impl StudyRoute for SustainedRequest {
    fn into_request(self) -> StudyRequest {
        StudyRequest::SustainedSlamming(self)
    }
}

/// The body of `POST /v1/sustained-slamming`.
pub type SustainedBody = StudyBody<SustainedRequest>;

/// Simulate sustained slamming: the skip slamming from guide to guide up the shaft.
///
/// After one slam the skip crosses its free play and strikes the opposite guide, and so on up
/// the shaft (sustained.md). The `corner` model carries the thesis' one-degree-of-freedom
/// event (effective mass) across many contacts; `rigid_skip` (default) moves the skip as a
/// rigid body, its top and bottom slipper plates each facing guides A and B. Every span
/// behaves as a single event's span (the same force law). Answers the contact table (one row
/// per contact), envelopes per bunton level and span, the regime (energy trend, return map,
/// classification with its criterion), resampled histories — SI throughout. `Accept:
/// text/csv` gives the contact table as CSV.
///
/// The example is the datum skip of sustained.md §6 over 100 spans with a seeded 2 mm RMS
/// misalignment. A run that does not finish within its bounds (`[sustained]` contacts and
/// steps, `solver.max_spans` per contact) is answered 422 naming the bound, never truncated.
#[utoipa::path(
    post,
    path = "/v1/sustained-slamming",
    tag = "sustained",
    operation_id = "runSustainedSlamming",
    params(StudyQuery, IfNoneMatch),
    request_body(content = SustainedBody, content_type = "application/json",
        description = "The run. Unknown fields are rejected."),
    responses(
        (status = 200, description = "The run.", headers(
             ("etag" = String, description = "`\"<id>\"` (`\"<id>.csv\"` for CSV)."),
             ("x-cache" = String, description = "`hit` if answered from the cache, else `miss`."),
         ),
         content((SustainedResult = "application/json"), (String = "text/csv"))),
        StudyResponses,
    )
)]
pub async fn create(
    State(state): State<AppState>,
    Query(query): Query<StudyQuery>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response<Body>, ApiError> {
    study::<SustainedRequest>(state, query, headers, body).await
}
