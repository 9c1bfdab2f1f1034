//! `POST /v1/studies/impact-sweep`, `/v1/studies/worst-case`, `/v1/studies/parametric`.

use std::sync::Arc;

use axum::body::Body;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Query, State};
use axum::http::{HeaderMap, HeaderValue, Response, StatusCode};
use bytes::Bytes;
use serde::Deserialize;
use serde_json::Value;

use crate::service::body;
use crate::service::domain::FieldError;
use crate::service::negotiate;
use crate::service::problem::{ApiError, Problem};
use crate::service::state::AppState;
use crate::service::studies::{Plan, RunError, StudyRequest};
use crate::studies::{
    ImpactSweepRequest, ImpactSweepResult, ParametricRequest, ParametricResult, Progress, StudyError,
    WorstCaseRequest, WorstCaseResult,
};

use super::simulations::{invalid_case, X_CACHE};
use super::{etag, not_modified, represent};

/// Query parameters of the study routes.
#[derive(Debug, Default, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct StudyQuery {
    /// `true`: run the study as a job whatever its size (202 with `Location: /v1/jobs/{id}`).
    /// The same as `"async": true` at the top level of the body.
    #[serde(rename = "async")]
    #[param(rename = "async")]
    pub run_async: Option<bool>,
}

/// Run an impact-position sweep (thesis figs 4.1–4.11).
///
/// Every summary (rebound position, contact time, rebound velocity, every maximum and where it
/// occurs; SI for a physical base) over a grid of impact positions `ξ0` (default 0 to 0.95 by
/// 0.05) for each axial load ratio `p` of a family (default 0, 0.3, 0.6, 0.9), as a columnar
/// table, rows `p` major. Optional amplification factors (each result over the result at
/// `p = 0`, tables 4.1–4.5) and comparison with the linear guide with a continuity factor
/// (figs 4.12–4.19).
///
/// The example is the thesis' datum-shaft sweep: 80 events, answered in milliseconds.
/// See the description of the API for the study limits, caching and jobs.
#[utoipa::path(
    post,
    path = "/v1/studies/impact-sweep",
    tag = "studies",
    operation_id = "runImpactSweep",
    params(StudyQuery,
        ("if-none-match" = Option<String>, Header, description = "Entity tag(s) the client holds (`\"<id>\"`); when one matches, 304."),
    ),
    request_body(content = ImpactSweepRequest, content_type = "application/json",
        description = "The sweep. Unknown fields are rejected, except a top-level `\"async\": true|false` (run as a job)."),
    responses(
        (status = 200, description = "The sweep.", headers(
             ("etag" = String, description = "`\"<id>\"` (`\"<id>.csv\"` for CSV)."),
             ("x-cache" = String, description = "`hit` if answered from the cache, else `miss`."),
         ),
         content((ImpactSweepResult = "application/json"), (String = "text/csv"))),
        (status = 202, description = "Accepted as a job (too large to answer at once, or `async` asked for); poll `Location`.", body = crate::service::jobs::JobStatus,
         headers(("location" = String, description = "`/v1/jobs/<job id>`."))),
        (status = 304, description = "Not modified: `If-None-Match` matched."),
        (status = 400, description = "The body is not JSON.", body = Problem, content_type = "application/problem+json"),
        (status = 406, description = "`Accept` allows neither JSON nor CSV.", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "The body is not declared `application/json`.", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "The study is invalid or too large (each offending field named by JSON pointer; pointer `\"\"` for a study over `studies.max_events` events), or one of its events did not complete.", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "Too many jobs queued or running; retry after `Retry-After` seconds.", body = Problem, content_type = "application/problem+json",
         headers(("retry-after" = u64, description = "Seconds to wait before retrying."))),
        (status = 503, description = "Busy: every slot for synchronous studies is taken, or the request timed out.", body = Problem, content_type = "application/problem+json",
         headers(("retry-after" = u64, description = "Seconds to wait before retrying."))),
    )
)]
pub async fn impact_sweep(
    State(state): State<AppState>,
    query: Query<StudyQuery>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response<Body>, ApiError> {
    let (body, run_async) = split_async(body, query.run_async)?;
    let request = StudyRequest::ImpactSweep(body::parse_document(&headers, body)?);
    handle(state, headers, request, run_async).await
}

/// Find the worst impact positions (thesis §4.3).
///
/// For each `p` of a family and each target (bunton force, rebound velocity, skip force,
/// bending moment, displacement), the impact position maximising it: a coarse scan on the
/// periodic interval [0, 1) followed by a bracketing (Brent) refinement of the best local
/// maxima until the maximiser is within `search.tolerance` — not just the best grid point.
/// Reports the maximising `ξ0`, the value and the whole event summary there.
///
/// The example: the datum shaft's worst bunton force and rebound velocity at p = 0, 0.3,
/// 0.6, 0.9 with amplification factors (thesis tables 4.1–4.5).
#[utoipa::path(
    post,
    path = "/v1/studies/worst-case",
    tag = "studies",
    operation_id = "runWorstCase",
    params(StudyQuery,
        ("if-none-match" = Option<String>, Header, description = "Entity tag(s) the client holds (`\"<id>\"`); when one matches, 304."),
    ),
    request_body(content = WorstCaseRequest, content_type = "application/json",
        description = "The search. Unknown fields are rejected, except a top-level `\"async\": true|false` (run as a job)."),
    responses(
        (status = 200, description = "The worst cases.", headers(
             ("etag" = String, description = "`\"<id>\"` (`\"<id>.csv\"` for CSV)."),
             ("x-cache" = String, description = "`hit` if answered from the cache, else `miss`."),
         ),
         content((WorstCaseResult = "application/json"), (String = "text/csv"))),
        (status = 202, description = "Accepted as a job; poll `Location`.", body = crate::service::jobs::JobStatus,
         headers(("location" = String, description = "`/v1/jobs/<job id>`."))),
        (status = 304, description = "Not modified: `If-None-Match` matched."),
        (status = 400, description = "The body is not JSON.", body = Problem, content_type = "application/problem+json"),
        (status = 406, description = "`Accept` allows neither JSON nor CSV.", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "The body is not declared `application/json`.", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "The study is invalid or too large, or one of its events did not complete.", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "Too many jobs queued or running.", body = Problem, content_type = "application/problem+json",
         headers(("retry-after" = u64, description = "Seconds to wait before retrying."))),
        (status = 503, description = "Busy, or the request timed out.", body = Problem, content_type = "application/problem+json",
         headers(("retry-after" = u64, description = "Seconds to wait before retrying."))),
    )
)]
pub async fn worst_case(
    State(state): State<AppState>,
    query: Query<StudyQuery>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response<Body>, ApiError> {
    let (body, run_async) = split_async(body, query.run_async)?;
    let request = StudyRequest::WorstCase(body::parse_document(&headers, body)?);
    handle(state, headers, request, run_async).await
}

/// Run a parametric study (thesis figs 4.20–4.31).
///
/// One physical parameter of a physical base — effective mass, guide midspan stiffness,
/// bunton stiffness, bunton spacing (which changes k_g = 48EI/l³, k̄ and V̄s together),
/// hoisting speed, axial spring stiffness (0: no secondary stiffening) — over a range, for
/// each `p` of a family, each point at its worst impact position (searched as in
/// `/v1/studies/worst-case`).
///
/// The example: the datum shaft with skip masses 3 to 12 t (20 values) at p = 0, 0.3, 0.6,
/// 0.9, worst bunton force, with amplification factors: about 3 700 events (fewer than
/// `studies.max_sync_events` expected, so answered at once, in well under a second).
#[utoipa::path(
    post,
    path = "/v1/studies/parametric",
    tag = "studies",
    operation_id = "runParametric",
    params(StudyQuery,
        ("if-none-match" = Option<String>, Header, description = "Entity tag(s) the client holds (`\"<id>\"`); when one matches, 304."),
    ),
    request_body(content = ParametricRequest, content_type = "application/json",
        description = "The study. Unknown fields are rejected, except a top-level `\"async\": true|false` (run as a job)."),
    responses(
        (status = 200, description = "The study.", headers(
             ("etag" = String, description = "`\"<id>\"` (`\"<id>.csv\"` for CSV)."),
             ("x-cache" = String, description = "`hit` if answered from the cache, else `miss`."),
         ),
         content((ParametricResult = "application/json"), (String = "text/csv"))),
        (status = 202, description = "Accepted as a job; poll `Location`.", body = crate::service::jobs::JobStatus,
         headers(("location" = String, description = "`/v1/jobs/<job id>`."))),
        (status = 304, description = "Not modified: `If-None-Match` matched."),
        (status = 400, description = "The body is not JSON.", body = Problem, content_type = "application/problem+json"),
        (status = 406, description = "`Accept` allows neither JSON nor CSV.", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "The body is not declared `application/json`.", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "The study is invalid or too large, or one of its events did not complete.", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "Too many jobs queued or running.", body = Problem, content_type = "application/problem+json",
         headers(("retry-after" = u64, description = "Seconds to wait before retrying."))),
        (status = 503, description = "Busy, or the request timed out.", body = Problem, content_type = "application/problem+json",
         headers(("retry-after" = u64, description = "Seconds to wait before retrying."))),
    )
)]
pub async fn parametric(
    State(state): State<AppState>,
    query: Query<StudyQuery>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response<Body>, ApiError> {
    let (body, run_async) = split_async(body, query.run_async)?;
    let request = StudyRequest::Parametric(body::parse_document(&headers, body)?);
    handle(state, headers, request, run_async).await
}

/// Takes the service-level `"async"` member off the top of a JSON object body (the library's
/// request types reject unknown fields); the body is otherwise passed on untouched, so every
/// other error keeps its pointer. `?async=` wins when both are given.
#[allow(clippy::result_large_err)]
fn split_async(
    body: Result<Bytes, BytesRejection>,
    query: Option<bool>,
) -> Result<(Result<Bytes, BytesRejection>, bool), ApiError> {
    let Ok(bytes) = body else {
        return Ok((body, query.unwrap_or(false)));
    };
    let Ok(Value::Object(mut doc)) = serde_json::from_slice::<Value>(&bytes) else {
        return Ok((Ok(bytes), query.unwrap_or(false)));
    };
    let Some(flag) = doc.remove("async") else {
        return Ok((Ok(bytes), query.unwrap_or(false)));
    };
    let Value::Bool(flag) = flag else {
        return Err(ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "invalid-document",
            "Request body does not match the schema",
            "`async` must be true or false (at /async)",
        )
        .with_errors(vec![FieldError {
            pointer: "/async".into(),
            value: flag,
            allowed: "true or false".into(),
            message: "async must be a boolean".into(),
        }]));
    };
    let bytes = Bytes::from(serde_json::to_vec(&Value::Object(doc)).expect("JSON serialises"));
    Ok((Ok(bytes), query.unwrap_or(flag)))
}

async fn handle(
    state: AppState,
    headers: HeaderMap,
    request: StudyRequest,
    run_async: bool,
) -> Result<Response<Body>, ApiError> {
    let format = negotiate::format(&headers)?;
    let plan = request.normalise(&state.study_limits).map_err(invalid_case)?;
    let id = plan.id();
    let kind = plan.kind();
    let tag = etag(&id, format);
    if negotiate::if_none_match(&headers, &tag) {
        return Ok(not_modified(&tag));
    }
    if let Some(json) = state.cache.get(&id).await {
        state.metrics.cache_hits.inc();
        let mut res = represent(&state, format, json, kind.csv()).await?;
        decorate(&mut res, &tag, true);
        return Ok(res);
    }
    state.metrics.cache_misses.inc();
    if run_async || plan.cost().expected_events > state.settings.studies.max_sync_events {
        return crate::service::jobs::submit(&state, plan).await;
    }
    let json = run_sync(&state, id, plan).await?;
    let mut res = represent(&state, format, json, kind.csv()).await?;
    decorate(&mut res, &tag, false);
    Ok(res)
}

/// Runs a study on the study pool, once however many ask at once, in a task of its own (a
/// request that times out still leaves the result in the cache for the retry).
async fn run_sync(state: &AppState, id: String, plan: Plan) -> Result<Bytes, ApiError> {
    let st = state.clone();
    let (json, computed) = tokio::spawn(async move {
        let st = &st;
        st.flights
            .run(&id, || async {
                if let Some(json) = st.cache.get(&id).await {
                    return Ok(json);
                }
                let out = st.study_pool.run(Arc::new(plan), Arc::new(Progress::new())).await;
                let json = out.map_err(|e| run_error(st, e))?;
                st.cache.insert(id.clone(), json.clone()).await;
                Ok(json)
            })
            .await
    })
    .await
    .map_err(|e| ApiError::internal(format!("the study task failed: {e}")))?;
    if !computed {
        state.metrics.cache_coalesced.inc();
    }
    json
}

/// The problem of a study that returned no result.
pub(crate) fn run_error(state: &AppState, e: RunError) -> ApiError {
    match e {
        RunError::Busy => ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "busy",
            "Server busy",
            format!(
                "{} studies are already running or waiting (studies.max_concurrent); retry later, \
                 or send the study with \"async\": true to run it as a job",
                state.settings.studies.max_concurrent
            ),
        )
        .with_retry_after(state.settings.studies.retry_after_s),
        RunError::Study(e) => study_error(e),
        RunError::Panicked(msg) => {
            tracing::error!(panic = %msg, "a study panicked");
            ApiError::internal(
                "the study failed unexpectedly (it panicked); this is a bug, please report the \
                 request. The server keeps serving.",
            )
        }
    }
}

/// The problem of a failed study.
pub(crate) fn study_error(e: StudyError) -> ApiError {
    match e {
        StudyError::Invalid(invalid) => invalid_case(invalid),
        e @ StudyError::Event { .. } => ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "study-event-failed",
            "A study event did not complete",
            e.to_string(),
        ),
        e @ StudyError::Cancelled { .. } => {
            ApiError::new(StatusCode::CONFLICT, "study-cancelled", "Study cancelled", e.to_string())
        }
    }
}

/// Sets `ETag` and `x-cache`.
fn decorate(res: &mut Response<Body>, tag: &str, hit: bool) {
    if let Ok(v) = HeaderValue::from_str(tag) {
        res.headers_mut().insert(axum::http::header::ETAG, v);
    }
    res.headers_mut().insert(X_CACHE, HeaderValue::from_static(if hit { "hit" } else { "miss" }));
}
