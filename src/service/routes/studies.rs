//! `POST /v1/studies/impact-sweep`, `/v1/studies/worst-case`, `/v1/studies/parametric`.

use std::borrow::Cow;
use std::sync::Arc;

use axum::body::Body;
use axum::extract::rejection::{BytesRejection, QueryRejection};
use axum::extract::{Query, State};
use axum::http::{HeaderMap, HeaderValue, Response, StatusCode};
use bytes::Bytes;
use serde::de::DeserializeOwned;
use serde::Deserialize;
use serde_json::Value;
use utoipa::openapi::schema::{ObjectBuilder, Schema, Type};
use utoipa::openapi::RefOr;
use utoipa::{PartialSchema, ToSchema};

use crate::service::body;
use crate::service::domain::FieldError;
use crate::service::jobs::{JobSpec, JobStatus};
use crate::service::negotiate;
use crate::service::problem::{ApiError, Problem};
use crate::service::state::AppState;
use crate::service::studies::{RunError, StudyRequest};
use crate::studies::{
    ImpactSweepRequest, ImpactSweepResult, ParametricRequest, ParametricResult, Progress, WorstCaseRequest,
    WorstCaseResult,
};

use super::{csv_answer, decorate, etag, not_modified, report_answer, represent};
use crate::service::studies::{CachedDocument, StudyKind};

/// The `If-None-Match` header of the study routes.
#[derive(utoipa::IntoParams)]
#[into_params(parameter_in = Header)]
#[allow(dead_code)]
pub struct IfNoneMatch {
    /// Entity tag(s) the client holds (`"<id>"`); when one matches, 304.
    #[param(rename = "if-none-match")]
    pub if_none_match: Option<String>,
}

/// Query parameters of the study routes.
#[derive(Debug, Default, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct StudyQuery {
    /// `true`: run the study as a job whatever its size (202 with `Location: /v1/jobs/{id}`).
    /// The same as `"async": true` at the top level of the body. A study whose result is
    /// already held is answered at once either way (200, `X-Cache: hit`).
    #[serde(rename = "async")]
    #[param(rename = "async")]
    pub run_async: Option<bool>,
}

/// The answers every study route shares besides its 200 (the 400s, 429 and 503), and the
/// sustained-slamming route's too.
#[derive(utoipa::IntoResponses)]
#[allow(dead_code)]
pub enum StudyResponses {
    /// Accepted as a job (too large to answer at once, or `async` asked for); poll `Location`.
    #[response(status = 202, headers(("location" = String, description = "`/v1/jobs/<job id>`.")))]
    Accepted(JobStatus),
    /// Not modified: `If-None-Match` matched.
    #[response(status = 304)]
    NotModified,
    /// The body is not JSON.
    #[response(status = 400, content_type = "application/problem+json")]
    NotJson(Problem),
    /// `Accept` allows neither JSON nor CSV.
    #[response(status = 406, content_type = "application/problem+json")]
    NotAcceptable(Problem),
    /// The body exceeds the server's limit.
    #[response(status = 413, content_type = "application/problem+json")]
    TooLarge(Problem),
    /// The body is not declared `application/json`.
    #[response(status = 415, content_type = "application/problem+json")]
    UnsupportedMediaType(Problem),
    /// The request is invalid or too large (each offending field named by JSON pointer; pointer
    /// `""` for a study over `studies.max_events` events), or one of its events or runs did not
    /// complete (`run-not-completed`), or the model does not apply to it
    /// (`model-not-applicable`).
    #[response(status = 422, content_type = "application/problem+json")]
    Invalid(Problem),
    /// Too many jobs queued or running; retry after `Retry-After` seconds.
    #[response(status = 429, content_type = "application/problem+json",
        headers(("retry-after" = u64, description = "Seconds to wait before retrying.")))]
    TooManyJobs(Problem),
    /// The study failed unexpectedly.
    #[response(status = 500, content_type = "application/problem+json")]
    Internal(Problem),
    /// Busy: every slot for synchronous studies is taken, or the request timed out.
    #[response(status = 503, content_type = "application/problem+json",
        headers(("retry-after" = u64, description = "Seconds to wait before retrying.")))]
    Busy(Problem),
}

/// The body of a study route: the library's request of its kind, and the one member the
/// service adds, a top-level `"async"` (run as a job).
///
/// Parsing takes `async` off the top of the object first — the library's request types reject
/// unknown fields, and should: `async` means nothing to a study — and then parses the rest as
/// the request, so every other error keeps its JSON pointer. The schema is the request's
/// schema, under the request's name, with `async` added, so the OpenAPI document describes
/// exactly what the route accepts.
pub struct StudyBody<R> {
    /// The study.
    pub request: R,
    /// `"async"`, when given.
    pub run_async: Option<bool>,
}

impl<R: DeserializeOwned + serde::Serialize> StudyBody<R> {
    #[allow(clippy::result_large_err)]
    fn parse(headers: &HeaderMap, body: Result<Bytes, BytesRejection>) -> Result<Self, ApiError> {
        let (body, run_async) = split_async(body)?;
        let request = body::parse_document(headers, body).map_err(with_async_listed)?;
        Ok(StudyBody { request, run_async })
    }
}

/// An unknown member at the top of a study's body is answered with the members the route
/// accepts: the request's, which serde lists, and `async`, which parsing took off first and
/// serde never saw (a client that misspelt `async` would not learn its name).
fn with_async_listed(mut error: ApiError) -> ApiError {
    let top_level = |pointer: &str| pointer.len() > 1 && !pointer[1..].contains('/');
    let list_async = |text: &mut String| {
        if text.starts_with("unknown field") && text.contains(", expected one of ") {
            // The list ends the message; the detail adds ` (at /…)` after it.
            let end = text.find(" (at /").unwrap_or(text.len());
            text.insert_str(end, ", `async`");
        }
    };
    let problem = &mut *error.problem;
    if let Some([only]) = problem.errors.as_deref_mut() {
        if top_level(&only.pointer) {
            list_async(&mut only.message);
            list_async(&mut problem.detail);
        }
    }
    error
}

impl<R: ToSchema> PartialSchema for StudyBody<R> {
    fn schema() -> RefOr<Schema> {
        let mut schema = R::schema();
        if let RefOr::T(Schema::Object(object)) = &mut schema {
            let flag = ObjectBuilder::new()
                .schema_type(Type::Boolean)
                .description(Some(
                    "Run the study as a job whatever its size: 202 with `Location: /v1/jobs/<id>` \
                     (default false: a job only when the study is expected to need more than \
                     `studies.max_sync_events` events). The same as `?async=true`; the query wins. \
                     A study whose result is already held is answered at once either way (200, \
                     `X-Cache: hit`): there is nothing left to run.",
                ))
                .build();
            object.properties.insert("async".to_string(), flag.into());
        }
        schema
    }
}

impl<R: ToSchema> ToSchema for StudyBody<R> {
    fn name() -> Cow<'static, str> {
        R::name()
    }

    fn schemas(schemas: &mut Vec<(String, RefOr<Schema>)>) {
        R::schemas(schemas)
    }
}

/// The body of `POST /v1/studies/impact-sweep` (named for the OpenAPI derive, which wants a
/// plain path).
pub type ImpactSweepBody = StudyBody<ImpactSweepRequest>;
/// The body of `POST /v1/studies/worst-case`.
pub type WorstCaseBody = StudyBody<WorstCaseRequest>;
/// The body of `POST /v1/studies/parametric`.
pub type ParametricBody = StudyBody<ParametricRequest>;

/// A library request that a study route accepts.
pub trait StudyRoute: DeserializeOwned + serde::Serialize {
    /// The request as the service's [`StudyRequest`].
    fn into_request(self) -> StudyRequest;
}

impl StudyRoute for ImpactSweepRequest {
    fn into_request(self) -> StudyRequest {
        StudyRequest::ImpactSweep(self)
    }
}

impl StudyRoute for WorstCaseRequest {
    fn into_request(self) -> StudyRequest {
        StudyRequest::WorstCase(self)
    }
}

impl StudyRoute for ParametricRequest {
    fn into_request(self) -> StudyRequest {
        StudyRequest::Parametric(self)
    }
}

/// The handler of every study route (and of sustained-slamming runs, planned like studies),
/// for the request type `R` of its kind.
pub(super) async fn study<R: StudyRoute>(
    state: AppState,
    query: Result<Query<StudyQuery>, QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response<Body>, ApiError> {
    // axum's own answer would be a bare 400 ("Bad Request"); its message names the parameter.
    let Query(query) = query.map_err(|rejection| {
        ApiError::new(StatusCode::BAD_REQUEST, "invalid-query", "Invalid query string", rejection.body_text())
    })?;
    let body = StudyBody::<R>::parse(&headers, body)?;
    let run_async = query.run_async.or(body.run_async).unwrap_or(false);
    handle(state, headers, body.request.into_request(), run_async).await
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
/// See the description of the API for the study limits, caching and jobs. CSV and a
/// printable report of the answer: `GET /v1/studies/{id}/csv`, `…/report` (with the answer's
/// `id`); `Accept: text/csv` here answers the CSV at once (for curl users; not in this
/// operation's documented answers, so that a generated client types its 200 as the document).
#[utoipa::path(
    post,
    path = "/v1/studies/impact-sweep",
    tag = "studies",
    operation_id = "runImpactSweep",
    params(StudyQuery, IfNoneMatch),
    request_body(content = ImpactSweepBody, content_type = "application/json",
        description = "The sweep. Unknown fields are rejected."),
    responses(
        (status = 200, description = "The sweep.", headers(
             ("etag" = String, description = "`\"<id>\"` (`\"<id>.csv\"` for CSV)."),
             ("x-cache" = String, description = "`hit` if answered from the cache, else `miss`."),
             ("location" = String, description = "`/v1/studies/<id>`, where the cached result can be fetched again (…/csv, …/report)."),
         ),
         body = ImpactSweepResult, content_type = "application/json"),
        StudyResponses,
    )
)]
pub async fn impact_sweep(
    State(state): State<AppState>,
    query: Result<Query<StudyQuery>, QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response<Body>, ApiError> {
    study::<ImpactSweepRequest>(state, query, headers, body).await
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
/// 0.6, 0.9 with amplification factors (thesis tables 4.1–4.5). CSV and report:
/// `GET /v1/studies/{id}/csv`, `…/report`; `Accept: text/csv` here answers CSV too.
#[utoipa::path(
    post,
    path = "/v1/studies/worst-case",
    tag = "studies",
    operation_id = "runWorstCase",
    params(StudyQuery, IfNoneMatch),
    request_body(content = WorstCaseBody, content_type = "application/json",
        description = "The search. Unknown fields are rejected."),
    responses(
        (status = 200, description = "The worst cases.", headers(
             ("etag" = String, description = "`\"<id>\"` (`\"<id>.csv\"` for CSV)."),
             ("x-cache" = String, description = "`hit` if answered from the cache, else `miss`."),
             ("location" = String, description = "`/v1/studies/<id>`, where the cached result can be fetched again (…/csv, …/report)."),
         ),
         body = WorstCaseResult, content_type = "application/json"),
        StudyResponses,
    )
)]
pub async fn worst_case(
    State(state): State<AppState>,
    query: Result<Query<StudyQuery>, QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response<Body>, ApiError> {
    study::<WorstCaseRequest>(state, query, headers, body).await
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
/// `studies.max_sync_events` expected, so answered at once, in well under a second). CSV and
/// report: `GET /v1/studies/{id}/csv`, `…/report`; `Accept: text/csv` here answers CSV too.
#[utoipa::path(
    post,
    path = "/v1/studies/parametric",
    tag = "studies",
    operation_id = "runParametric",
    params(StudyQuery, IfNoneMatch),
    request_body(content = ParametricBody, content_type = "application/json",
        description = "The study. Unknown fields are rejected."),
    responses(
        (status = 200, description = "The study.", headers(
             ("etag" = String, description = "`\"<id>\"` (`\"<id>.csv\"` for CSV)."),
             ("x-cache" = String, description = "`hit` if answered from the cache, else `miss`."),
             ("location" = String, description = "`/v1/studies/<id>`, where the cached result can be fetched again (…/csv, …/report)."),
         ),
         body = ParametricResult, content_type = "application/json"),
        StudyResponses,
    )
)]
pub async fn parametric(
    State(state): State<AppState>,
    query: Result<Query<StudyQuery>, QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response<Body>, ApiError> {
    study::<ParametricRequest>(state, query, headers, body).await
}

/// Takes the service-level `"async"` member off the top of a JSON object body (the library's
/// request types reject unknown fields); the body is otherwise passed on untouched, so every
/// other error keeps its pointer.
#[allow(clippy::result_large_err)]
fn split_async(
    body: Result<Bytes, BytesRejection>,
) -> Result<(Result<Bytes, BytesRejection>, Option<bool>), ApiError> {
    let Ok(bytes) = body else {
        return Ok((body, None));
    };
    let Ok(Value::Object(mut doc)) = serde_json::from_slice::<Value>(&bytes) else {
        return Ok((Ok(bytes), None));
    };
    let Some(flag) = doc.remove("async") else {
        return Ok((Ok(bytes), None));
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
    Ok((Ok(bytes), Some(flag)))
}

async fn handle(
    state: AppState,
    headers: HeaderMap,
    request: StudyRequest,
    run_async: bool,
) -> Result<Response<Body>, ApiError> {
    let format = negotiate::format(&headers)?;
    let plan = request.normalise(&state.work_limits).map_err(ApiError::invalid_case)?;
    let id = plan.id();
    let kind = plan.kind();
    let tag = etag(&id, format);
    if negotiate::if_none_match(&headers, &tag) {
        return Ok(not_modified(&tag));
    }
    if let Some(json) = state.results.lookup(&id).await {
        let mut res = represent(&state, format, json, kind.csv()).await?;
        decorate(&mut res, &tag, true);
        locate(&mut res, &id);
        return Ok(res);
    }
    if run_async || plan.cost().expected_events > state.settings.studies.max_sync_events {
        let status = state.jobs.submit(JobSpec { plan: Arc::new(plan), request }).await?;
        return Ok(accepted(&status));
    }
    let st = state.clone();
    let claim = state.settings.redis.claim_ttl();
    let json = state
        .results
        .compute(id.clone(), claim, move || async move {
            st.study_pool.run(Arc::new(plan), Arc::new(Progress::new())).await.map_err(RunError::into_problem)
        })
        .await?;
    let mut res = represent(&state, format, json, kind.csv()).await?;
    decorate(&mut res, &tag, false);
    locate(&mut res, &id);
    Ok(res)
}

/// `Location` of a result answered at once: where `GET` finds it again (as single cases').
fn locate(res: &mut Response<Body>, id: &str) {
    if let Ok(v) = HeaderValue::from_str(&format!("/v1/studies/{id}")) {
        res.headers_mut().insert(axum::http::header::LOCATION, v);
    }
}

/// 202 Accepted for a job, with its status and `Location`.
fn accepted(status: &JobStatus) -> Response<Body> {
    let mut res = Response::new(Body::from(serde_json::to_vec(status).expect("a status serialises")));
    *res.status_mut() = StatusCode::ACCEPTED;
    res.headers_mut().insert(axum::http::header::CONTENT_TYPE, HeaderValue::from_static("application/json"));
    if let Ok(v) = HeaderValue::from_str(&status.url) {
        res.headers_mut().insert(axum::http::header::LOCATION, v);
    }
    res
}

/// The cached result JSON of study `id` and its kind, or the 404 problem saying how to
/// recompute it.
async fn cached(state: &AppState, id: &str) -> Result<(Bytes, StudyKind), ApiError> {
    let found = state.results.cache().get(id).await.and_then(|json| match CachedDocument::of(&json) {
        Some(CachedDocument::Study(kind)) => Some((json, kind)),
        _ => None,
    });
    found.ok_or_else(|| {
        ApiError::new(
            StatusCode::NOT_FOUND,
            "unknown-study",
            "Unknown study result",
            format!(
                "no study result with id {id:?} is held: it was never computed by this server, or \
                 it was evicted from the bounded result cache (or lost in a restart). POST the study \
                 to its route (/v1/studies/impact-sweep, /worst-case, /parametric, \
                 /sustained-monte-carlo, or /v1/sustained-slamming) to compute it \
                 again; it gets the same id. A job's result stays at /v1/jobs/<job id>/result while \
                 the job is kept."
            ),
        )
    })
}

/// A study result computed earlier, by its id.
///
/// Any study — synchronous or run as a job — is cached under its `id` like a single case;
/// 404 when not held (never computed here, or evicted): POST the study again. `Accept:
/// text/csv` answers the CSV of `GET /v1/studies/{id}/csv` (for curl users).
#[utoipa::path(
    get,
    path = "/v1/studies/{id}",
    tag = "studies",
    operation_id = "getStudy",
    params(
        ("id" = String, Path, description = "The `id` of a study's result."),
        IfNoneMatch,
    ),
    responses(
        (status = 200, description = "The result: an impact sweep, worst-case, parametric, sustained-slamming or Monte Carlo result.",
         headers(("etag" = String, description = "`\"<id>\"`.")),
         body = super::jobs::StudyResultDocument, content_type = "application/json"),
        (status = 304, description = "Not modified."),
        (status = 404, description = "No study result with this id is held: POST the study again.", body = Problem, content_type = "application/problem+json"),
        (status = 406, description = "`Accept` allows neither JSON nor CSV.", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn get(
    State(state): State<AppState>,
    axum::extract::Path(id): axum::extract::Path<String>,
    headers: HeaderMap,
) -> Result<Response<Body>, ApiError> {
    let format = negotiate::format(&headers)?;
    let tag = etag(&id, format);
    if negotiate::if_none_match(&headers, &tag) {
        return Ok(not_modified(&tag));
    }
    let (json, kind) = cached(&state, &id).await?;
    let mut res = represent(&state, format, json, kind.csv()).await?;
    decorate(&mut res, &tag, true);
    Ok(res)
}

/// A study result computed earlier, as CSV.
///
/// The study's table, one row per table row (`p` major), SI columns too for a physical base.
/// The same as `Accept: text/csv` on the study's POST or on `GET /v1/studies/{id}`.
#[utoipa::path(
    get,
    path = "/v1/studies/{id}/csv",
    tag = "studies",
    operation_id = "getStudyCsv",
    params(
        ("id" = String, Path, description = "The `id` of a study's result."),
        IfNoneMatch,
    ),
    responses(
        (status = 200, description = "The result as CSV (`header=present`).",
         headers(("etag" = String, description = "`\"<id>.csv\"`.")),
         body = String, content_type = "text/csv"),
        (status = 304, description = "Not modified."),
        (status = 404, description = "No study result with this id is held: POST the study again.", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn get_csv(
    State(state): State<AppState>,
    axum::extract::Path(id): axum::extract::Path<String>,
    headers: HeaderMap,
) -> Result<Response<Body>, ApiError> {
    let tag = etag(&id, negotiate::Format::Csv);
    if negotiate::if_none_match(&headers, &tag) {
        return Ok(not_modified(&tag));
    }
    let (json, kind) = cached(&state, &id).await?;
    csv_answer(&state, json, kind.csv(), &tag).await
}

/// A printable report of a study result computed earlier.
///
/// The same report as `GET /v1/jobs/{id}/report`, for a study answered at once (or any study
/// still in the cache): families of curves per `p`, tables, model, ids and date, one
/// self-contained HTML document for A4. 404 when not held: POST the study again.
#[utoipa::path(
    get,
    path = "/v1/studies/{id}/report",
    tag = "reports",
    operation_id = "getStudyReport",
    params(
        ("id" = String, Path, description = "The `id` of a study's result."),
        ("if-none-match" = Option<String>, Header, description = "Entity tag(s) the client holds (`W/\"<id>.html\"`); when one matches, 304."),
    ),
    responses(
        (status = 200, description = "The report, HTML.",
         headers(("etag" = String, description = "`W/\"<id>.html\"` (weak: the report prints the date it was made).")),
         body = String, content_type = "text/html"),
        (status = 304, description = "Not modified."),
        (status = 404, description = "No study result with this id is held: POST the study again, then ask for the report.", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "Busy; retry after `Retry-After` seconds.", body = Problem, content_type = "application/problem+json",
         headers(("retry-after" = u64, description = "Seconds to wait before retrying."))),
    )
)]
pub async fn report(
    State(state): State<AppState>,
    axum::extract::Path(id): axum::extract::Path<String>,
    headers: HeaderMap,
) -> Result<Response<Body>, ApiError> {
    let (json, kind) = cached(&state, &id).await?;
    report_answer(&state, &headers, &id, json, kind.report()).await
}
