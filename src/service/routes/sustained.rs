//! `POST /v1/sustained-slamming`: one sustained-slamming run (sustained.md), and
//! `POST /v1/studies/sustained-monte-carlo`: the same run over many misalignment seeds. A run
//! is planned like a
//! study of one unit (see [`crate::service::studies`]): cached by its id, answered at once
//! when small, a job when expected to need more than `studies.max_sync_events` single
//! events' worth of work (or when `async` is asked for), its job result and CSV at
//! `/v1/jobs/{id}`.

use axum::body::Body;
use axum::extract::rejection::{BytesRejection, QueryRejection};
use axum::extract::{Query, State};
use axum::http::{HeaderMap, Response};
use bytes::Bytes;

use super::studies::{study, IfNoneMatch, StudyBody, StudyQuery, StudyResponses, StudyRoute};
use crate::service::problem::ApiError;
use crate::service::state::AppState;
use crate::service::studies::StudyRequest;
use crate::sustained::{MonteCarloRequest, MonteCarloResult, SustainedRequest, SustainedResult};

impl StudyRoute for SustainedRequest {
    fn into_request(self) -> StudyRequest {
        StudyRequest::SustainedSlamming(self)
    }
}

impl StudyRoute for MonteCarloRequest {
    fn into_request(self) -> StudyRequest {
        StudyRequest::SustainedMonteCarlo(self)
    }
}

/// The body of `POST /v1/sustained-slamming`.
pub type SustainedBody = StudyBody<SustainedRequest>;
/// The body of `POST /v1/studies/sustained-monte-carlo`.
pub type MonteCarloBody = StudyBody<MonteCarloRequest>;

/// Simulate sustained slamming: the skip slamming from guide to guide up the shaft.
///
/// After one slam the skip crosses its free play and strikes the opposite guide, and so on up
/// the shaft (sustained.md). The `corner` model carries the thesis' one-degree-of-freedom
/// event (effective mass) across many contacts; `rigid_skip` (default) moves the skip as a
/// rigid body, its top and bottom slipper plates each facing guides A and B. Every span
/// behaves as a single event's span (the same force law). Answers the contact table (one row
/// per contact), envelopes per bunton level and span, the regime (energy trend, return map,
/// classification with its criterion), resampled histories — SI throughout. The contact
/// table as CSV and a printable report: `GET /v1/studies/{id}/csv`, `…/report` (with the
/// answer's `id`); `Accept: text/csv` here answers the CSV at once (for curl users; not in this
/// operation's documented answers, so that a generated client types its 200 as the document).
///
/// The run covers exactly its distance: a contact still in progress there is cut
/// (`contacts.ended` false). The example is the datum skip of sustained.md §6 (100 spans,
/// straight guides). A run that does not finish within its bounds (`[sustained]` contacts
/// and steps per span asked for, at most their totals; `solver.max_spans` per contact) is
/// answered 422 naming the bound, never truncated. The result stays fetchable by its `id` at
/// `GET /v1/studies/{id}` (…/csv, …/report) while the cache keeps it.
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
             ("location" = String, description = "`/v1/studies/<id>`, where the cached result can be fetched again (…/csv, …/report)."),
         ),
         body = SustainedResult, content_type = "application/json"),
        StudyResponses,
    )
)]
pub async fn create(
    State(state): State<AppState>,
    query: Result<Query<StudyQuery>, QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response<Body>, ApiError> {
    study::<SustainedRequest>(state, query, headers, body).await
}

/// Run sustained slamming over many misalignment seeds (Monte Carlo).
///
/// The same shaft and run (`run`, without its own `misalignment`) with a generated
/// misalignment of RMS `rms_m` for each seed (`seeds`: a count, the seeds `0..count`, or a
/// list): the distribution of the largest bunton force of each run (quantiles, histogram) and
/// the fraction of runs whose lateral energy grows. One seed is one unit of work, so a job's
/// seeds are spread over every replica's job pool in a shared deployment. Its size is counted
/// in single events' worth of work against `studies.max_events` and `studies.max_sync_events`
/// like any study. One line per seed as CSV, and a report: `GET /v1/studies/{id}/csv`,
/// `…/report`; `Accept: text/csv` here answers the CSV too.
#[utoipa::path(
    post,
    path = "/v1/studies/sustained-monte-carlo",
    tag = "sustained",
    operation_id = "runSustainedMonteCarlo",
    params(StudyQuery, IfNoneMatch),
    request_body(content = MonteCarloBody, content_type = "application/json",
        description = "The study. Unknown fields are rejected."),
    responses(
        (status = 200, description = "The distribution over seeds.", headers(
             ("etag" = String, description = "`\"<id>\"` (`\"<id>.csv\"` for CSV)."),
             ("x-cache" = String, description = "`hit` if answered from the cache, else `miss`."),
             ("location" = String, description = "`/v1/studies/<id>`, where the cached result can be fetched again (…/csv, …/report)."),
         ),
         body = MonteCarloResult, content_type = "application/json"),
        StudyResponses,
    )
)]
pub async fn monte_carlo(
    State(state): State<AppState>,
    query: Result<Query<StudyQuery>, QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response<Body>, ApiError> {
    study::<MonteCarloRequest>(state, query, headers, body).await
}
