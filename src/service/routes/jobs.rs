//! `GET /v1/jobs/{id}`, `DELETE /v1/jobs/{id}`, `GET /v1/jobs/{id}/result` (and its `/csv`),
//! `GET /v1/jobs/{id}/report`.

use axum::body::Body;
use axum::extract::{Path, State};
use axum::http::{header, HeaderMap, HeaderValue, Response, StatusCode};

use crate::service::jobs::{is_job_id, JobResult, JobStatus};
use crate::service::negotiate;
use crate::service::problem::{ApiError, Problem};
use crate::service::state::AppState;

use super::{csv_answer, etag, not_modified, report_answer, represent};

/// 410 for an id of the form this service issues whose job is no longer held (pruned by the
/// retention bounds, or forgotten by a server without a data directory), else 404.
fn unknown(state: &AppState, id: &str) -> ApiError {
    if is_job_id(id) {
        let j = &state.settings.jobs;
        ApiError::new(
            StatusCode::GONE,
            "job-gone",
            "Job no longer held",
            format!(
                "job {id} is no longer held: it was deleted, or finished jobs are kept at most {} s \
                 after they finish, {} at most (jobs.keep_finished_s, jobs.keep_finished), and a \
                 server without a data directory forgets its jobs when it restarts. POST the study again (a \
                 study still in the cache is answered at once).",
                j.keep_finished_s, j.keep_finished
            ),
        )
    } else {
        ApiError::new(
            StatusCode::NOT_FOUND,
            "unknown-job",
            "Unknown job",
            format!("no job with id {id:?} was ever issued by this service"),
        )
    }
}

fn status_response(status: &JobStatus, code: StatusCode) -> Response<Body> {
    let mut res = Response::new(Body::from(serde_json::to_vec(status).expect("a status serialises")));
    *res.status_mut() = code;
    res.headers_mut().insert(header::CONTENT_TYPE, HeaderValue::from_static("application/json"));
    res.headers_mut().insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    res
}

/// The status of a job: state, progress and, once succeeded, where its result is.
///
/// States: `queued`, `running`, `succeeded`, `failed`, `cancelled`, `interrupted` (the server
/// stopped while the job was queued or running; it will not finish — submit the study again).
/// Progress counts events done against the study's expected and maximum count, with the time
/// spent and an estimate of the time remaining. Job records are kept in the server's embedded
/// store, so an id it issued stays valid across restarts, until the job has been finished for
/// longer than the retention bounds allow (`jobs.keep_finished*`): then 410 Gone.
#[utoipa::path(
    get,
    path = "/v1/jobs/{id}",
    tag = "studies",
    operation_id = "getJob",
    params(("id" = String, Path, description = "The job id from the `Location` of a 202.")),
    responses(
        (status = 200, description = "The job's status.", body = JobStatus),
        (status = 404, description = "No such job was ever issued by this service.", body = Problem, content_type = "application/problem+json"),
        (status = 410, description = "The id has the form of a job id this service issues, but the job is no longer held: finished jobs are removed after `jobs.keep_finished_s` seconds or beyond `jobs.keep_finished` jobs (see the API description).", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "Jobs live in the shared store (Redis) of a multi-replica deployment, and this replica cannot reach it now; retry after `Retry-After` seconds.", body = Problem, content_type = "application/problem+json",
         headers(("retry-after" = u64, description = "Seconds to wait before retrying."))),
    )
)]
pub async fn get(State(state): State<AppState>, Path(id): Path<String>) -> Result<Response<Body>, ApiError> {
    let status = state.jobs.status(&id).await?.ok_or_else(|| unknown(&state, &id))?;
    Ok(status_response(&status, StatusCode::OK))
}

/// Delete a job.
///
/// A queued job is cancelled; a running one is cancelled and stops before its next event
/// (events already running finish in the background). Then the job is forgotten: its id
/// answers 410 Gone from now on, its result is no longer served (the study itself stays in
/// the result cache). Answers the job's last status.
#[utoipa::path(
    delete,
    path = "/v1/jobs/{id}",
    tag = "studies",
    operation_id = "deleteJob",
    params(("id" = String, Path, description = "The job id.")),
    responses(
        (status = 200, description = "The job is deleted; its last status (`cancelled` if it had not finished).", body = JobStatus),
        (status = 404, description = "No such job.", body = Problem, content_type = "application/problem+json"),
        (status = 410, description = "The id has the form of a job id this service issues, but the job is no longer held: it was deleted, or finished jobs are removed after `jobs.keep_finished_s` seconds or beyond `jobs.keep_finished` jobs (see the API description).", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "Jobs live in the shared store (Redis) of a multi-replica deployment, and this replica cannot reach it now; retry after `Retry-After` seconds.", body = Problem, content_type = "application/problem+json",
         headers(("retry-after" = u64, description = "Seconds to wait before retrying."))),
    )
)]
pub async fn delete(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response<Body>, ApiError> {
    let last = state.jobs.delete(&id).await?.ok_or_else(|| unknown(&state, &id))?;
    Ok(status_response(&last, StatusCode::OK))
}

/// The schema of a job's result: one of the study results, a sustained-slamming run or its
/// Monte Carlo study (the job's `kind` says which). Only for the OpenAPI document; the
/// handler serves the stored bytes.
#[derive(serde::Serialize, utoipa::ToSchema)]
#[serde(untagged)]
#[allow(dead_code)]
pub enum StudyResultDocument {
    /// `kind: impact_sweep`.
    ImpactSweep(crate::studies::ImpactSweepResult),
    /// `kind: worst_case`.
    WorstCase(crate::studies::WorstCaseResult),
    /// `kind: parametric`.
    Parametric(crate::studies::ParametricResult),
    /// `kind: sustained-slamming`.
    SustainedSlamming(crate::sustained::SustainedResult),
    /// `kind: sustained-monte-carlo`.
    SustainedMonteCarlo(crate::sustained::MonteCarloResult),
}

/// The result of a succeeded job: the study's result document.
///
/// CSV: `GET /v1/jobs/{id}/result/csv`; a printable report: `GET /v1/jobs/{id}/report`.
/// `Accept: text/csv` here still answers the CSV (for curl users), but this operation
/// documents its JSON answer only, so that a generated client types it as the document.
#[utoipa::path(
    get,
    path = "/v1/jobs/{id}/result",
    tag = "studies",
    operation_id = "getJobResult",
    params(
        ("id" = String, Path, description = "The job id."),
        ("if-none-match" = Option<String>, Header, description = "Entity tag(s) the client holds; when one matches, 304."),
    ),
    responses(
        (status = 200, description = "The result: an impact sweep, worst-case, parametric, sustained-slamming or Monte Carlo result as the job's `kind` says.",
         headers(("etag" = String, description = "`\"<study id>\"` (`\"<study id>.csv\"` for CSV).")),
         body = StudyResultDocument, content_type = "application/json"),
        (status = 304, description = "Not modified."),
        (status = 404, description = "No such job.", body = Problem, content_type = "application/problem+json"),
        (status = 410, description = "The id has the form of a job id this service issues, but the job is no longer held: finished jobs are removed after `jobs.keep_finished_s` seconds or beyond `jobs.keep_finished` jobs (see the API description).", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "The job has no result (yet): it is queued, running, failed, cancelled or interrupted.", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "Jobs live in the shared store (Redis) of a multi-replica deployment, and this replica cannot reach it now; retry after `Retry-After` seconds.", body = Problem, content_type = "application/problem+json",
         headers(("retry-after" = u64, description = "Seconds to wait before retrying."))),
    )
)]
pub async fn result(
    State(state): State<AppState>,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> Result<Response<Body>, ApiError> {
    let format = negotiate::format(&headers)?;
    let (job, json) = finished(&state, &id).await?;
    let kind = job.kind;
    let tag = etag(&job.study_id, format);
    if negotiate::if_none_match(&headers, &tag) {
        return Ok(not_modified(&tag));
    }
    let mut res = represent(&state, format, json, kind.csv()).await?;
    if let Ok(v) = HeaderValue::from_str(&tag) {
        res.headers_mut().insert(header::ETAG, v);
    }
    Ok(res)
}

/// The job `id` with its result JSON: 404/410 when no such job is held, 409 while it has no
/// result (queued, running, failed, cancelled, interrupted).
async fn finished(state: &AppState, id: &str) -> Result<(JobResult, bytes::Bytes), ApiError> {
    let mut job = state.jobs.result(id).await?.ok_or_else(|| unknown(state, id))?;
    let Some(json) = job.json.take() else {
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            "job-has-no-result",
            "The job has no result",
            format!(
                "job {id} is {}; only a succeeded job has a result (and a report): poll /v1/jobs/{id} \
                 until its state is succeeded",
                serde_json::to_value(job.state)
                    .ok()
                    .and_then(|v| v.as_str().map(String::from))
                    .unwrap_or_default()
            ),
        ));
    };
    Ok((job, json))
}

/// The result of a succeeded job as CSV.
///
/// The study's table as CSV, one row per table row (`p` major), SI columns too for a physical
/// base. The same as `Accept: text/csv` on `GET /v1/jobs/{id}/result`, as an operation of its
/// own so that every operation has one representation.
#[utoipa::path(
    get,
    path = "/v1/jobs/{id}/result/csv",
    tag = "studies",
    operation_id = "getJobResultCsv",
    params(
        ("id" = String, Path, description = "The job id."),
        ("if-none-match" = Option<String>, Header, description = "Entity tag(s) the client holds (`\"<study id>.csv\"`); when one matches, 304."),
    ),
    responses(
        (status = 200, description = "The result as CSV (`header=present`).",
         headers(("etag" = String, description = "`\"<study id>.csv\"`.")),
         body = String, content_type = "text/csv"),
        (status = 304, description = "Not modified."),
        (status = 404, description = "No such job.", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "The job has no result (yet): it is queued, running, failed, cancelled or interrupted.", body = Problem, content_type = "application/problem+json"),
        (status = 410, description = "The id has the form of a job id this service issues, but the job is no longer held.", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "The shared store is unreachable, or the server is busy; retry after `Retry-After` seconds.", body = Problem, content_type = "application/problem+json",
         headers(("retry-after" = u64, description = "Seconds to wait before retrying."))),
    )
)]
pub async fn result_csv(
    State(state): State<AppState>,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> Result<Response<Body>, ApiError> {
    let (job, json) = finished(&state, &id).await?;
    let tag = etag(&job.study_id, negotiate::Format::Csv);
    if negotiate::if_none_match(&headers, &tag) {
        return Ok(not_modified(&tag));
    }
    csv_answer(&state, json, job.kind.csv(), &tag).await
}

/// A printable report of a finished job.
///
/// One self-contained HTML document laid out for A4. For a study: the shared parameters
/// and settings, families of curves per axial load ratio `p` (inline SVG), the tables; for a
/// sustained-slamming run: its inputs, the plates' paths across the free play with the
/// contacts marked, the envelope per bunton level, the return map, the contact table and the
/// regime; for a Monte Carlo study the distribution over seeds. Always the model's
/// assumptions, engine version, ids and date. 409 while the job has no result.
#[utoipa::path(
    get,
    path = "/v1/jobs/{id}/report",
    tag = "reports",
    operation_id = "getJobReport",
    params(
        ("id" = String, Path, description = "The job id."),
        ("if-none-match" = Option<String>, Header, description = "Entity tag(s) the client holds (`W/\"<study id>.html\"`); when one matches, 304."),
    ),
    responses(
        (status = 200, description = "The report, HTML.",
         headers(("etag" = String, description = "`W/\"<study id>.html\"` (weak: the report prints the date it was made).")),
         body = String, content_type = "text/html"),
        (status = 304, description = "Not modified."),
        (status = 404, description = "No such job.", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "The job has no result (yet): it is queued, running, failed, cancelled or interrupted; poll `/v1/jobs/{id}`.", body = Problem, content_type = "application/problem+json"),
        (status = 410, description = "The id has the form of a job id this service issues, but the job is no longer held.", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "The shared store is unreachable, or the server is busy; retry after `Retry-After` seconds.", body = Problem, content_type = "application/problem+json",
         headers(("retry-after" = u64, description = "Seconds to wait before retrying."))),
    )
)]
pub async fn report(
    State(state): State<AppState>,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> Result<Response<Body>, ApiError> {
    let (job, json) = finished(&state, &id).await?;
    report_answer(&state, &headers, &job.study_id, json, job.kind.report()).await
}
