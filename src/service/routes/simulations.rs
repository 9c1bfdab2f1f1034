//! `POST /v1/simulations`, `GET /v1/simulations/{id}` and its `/csv` and `/report`.

use std::time::Instant;

use axum::body::Body;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Path, State};
use axum::http::{header, HeaderMap, HeaderValue, Response, StatusCode};
use bytes::Bytes;

use crate::service::body;
use crate::service::csv;
use crate::service::domain::{Case, NormalisedCase, SimulationResult};
use crate::service::metrics::OutcomeLabels;
use crate::service::negotiate;
use crate::service::problem::{ApiError, Problem};
use crate::service::state::AppState;
use crate::service::studies::CachedDocument;

use super::{csv_answer, decorate, etag, not_modified, pool_error, report_answer, represent};

/// Run one slamming simulation (or answer it from the cache).
///
/// The body is a case: exactly one of `dimensionless` or `physical`, with optional
/// `guide_model`, `solver` and `history`. The answer's `id` is a stable hash of the normalised
/// case and the engine version; the same case always gets the same id, and the result is
/// cached under it (`x-cache: hit|miss`, `ETag` = `"<id>"`). Identical requests that arrive
/// while the first is computing wait for it and share its answer.
///
/// CSV: `GET /v1/simulations/{id}/csv` (the `Location` of this answer + `/csv`) answers the
/// history as CSV (one row per point; SI columns too for physical cases; a summary-only case
/// gives one summary row); a printable HTML report is at `…/{id}/report`. `Accept: text/csv`
/// on this request still answers CSV at once (for curl users; `ETag` `"<id>.csv"`), but this
/// operation documents its JSON answer only, so that a generated client types its 200 as the
/// result document.
#[utoipa::path(
    post,
    path = "/v1/simulations",
    tag = "simulations",
    operation_id = "runSimulation",
    request_body(
        content = Case,
        content_type = "application/json",
        description = "The case. Unknown fields are rejected.",
        example = json!({
            "physical": {
                "effective_mass_kg": 6950,
                "span_m": 6.1,
                "youngs_modulus_pa": 2.0e11,
                "area_m2": 7.213e-3,
                "second_moment_m4": 1.0096e-5,
                "bunton_stiffness_n_per_m": 2.633e7,
                "axial_spring_stiffness_n_per_m": 4.9145e7,
                "axial_load_ratio": 0.5,
                "hoisting_speed_m_s": 15.24,
                "impact_velocity_m_s": 1.0,
                "impact_position": 0.5
            },
            "history": { "points": 200 }
        })
    ),
    params(
        ("if-none-match" = Option<String>, Header,
         description = "Entity tag(s) of a result the client holds (`\"<id>\"`); when it matches, 304."),
    ),
    responses(
        (status = 200, description = "The result.",
         headers(
             ("etag" = String, description = "`\"<id>\"` (`\"<id>.csv\"` for CSV)."),
             ("x-cache" = String, description = "`hit` if answered from the cache, else `miss`."),
             ("location" = String, description = "`/v1/simulations/<id>`, where the cached result can be fetched again."),
         ),
         body = SimulationResult, content_type = "application/json"),
        (status = 304, description = "Not modified: `If-None-Match` matched the result's entity tag."),
        (status = 400, description = "The body is not JSON.", body = Problem, content_type = "application/problem+json"),
        (status = 406, description = "`Accept` allows neither JSON nor CSV (`Accept: text/csv` answers the CSV of `GET /v1/simulations/{id}/csv`).", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "The body exceeds the server's limit.", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "The body is not declared `application/json`.", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "The case is invalid (each offending field named in `errors` by JSON pointer, with its value and allowed range), or the simulation could not complete.", body = Problem, content_type = "application/problem+json"),
        (status = 500, description = "The simulation failed unexpectedly.", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "Busy: all simulation threads and the wait queue are full, or the request timed out; retry after `Retry-After` seconds.", body = Problem, content_type = "application/problem+json",
         headers(("retry-after" = u64, description = "Seconds to wait before retrying."))),
    )
)]
pub async fn create(
    State(state): State<AppState>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response<Body>, ApiError> {
    let format = negotiate::format(&headers)?;
    let case: Case = body::parse_document(&headers, body)?;
    let normalised = case.normalise(&state.limits).map_err(ApiError::invalid_case)?;
    let id = normalised.id();
    let tag = etag(&id, format);
    if negotiate::if_none_match(&headers, &tag) {
        return Ok(not_modified(&tag));
    }
    let (json, hit) = result(&state, id.clone(), normalised, case).await?;
    let mut res = represent(&state, format, json, csv::simulation).await?;
    decorate(&mut res, &tag, hit);
    if let Ok(v) = HeaderValue::from_str(&format!("/v1/simulations/{id}")) {
        res.headers_mut().insert(header::LOCATION, v);
    }
    Ok(res)
}

/// A result computed earlier, by its id.
///
/// Results live in a bounded in-memory cache: an id that was never computed by this server, or
/// whose result was evicted (or lost in a restart), answers 404; POST the case again to
/// recompute it (same case, same id). `Accept: text/csv` answers the CSV of
/// `GET /v1/simulations/{id}/csv` (for curl users; documented there).
#[utoipa::path(
    get,
    path = "/v1/simulations/{id}",
    tag = "simulations",
    operation_id = "getSimulation",
    params(
        ("id" = String, Path, description = "The result id returned by `POST /v1/simulations`."),
        ("if-none-match" = Option<String>, Header, description = "Entity tag(s) the client holds; when one matches, 304."),
    ),
    responses(
        (status = 200, description = "The result.",
         headers(
             ("etag" = String, description = "`\"<id>\"` (`\"<id>.csv\"` for CSV)."),
             ("x-cache" = String, description = "Always `hit`."),
         ),
         body = SimulationResult, content_type = "application/json"),
        (status = 304, description = "Not modified."),
        (status = 404, description = "No result with this id is held (never computed here, or evicted).", body = Problem, content_type = "application/problem+json"),
        (status = 406, description = "`Accept` allows neither JSON nor CSV.", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn get(
    State(state): State<AppState>,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> Result<Response<Body>, ApiError> {
    let format = negotiate::format(&headers)?;
    let tag = etag(&id, format);
    if negotiate::if_none_match(&headers, &tag) {
        return Ok(not_modified(&tag));
    }
    let json = cached(&state, &id).await?;
    let mut res = represent(&state, format, json, csv::simulation).await?;
    decorate(&mut res, &tag, true);
    res.headers_mut()
        .insert(header::CACHE_CONTROL, HeaderValue::from_static("public, max-age=86400, immutable"));
    Ok(res)
}

/// The cached result JSON of simulation `id`, or the 404 problem saying how to recompute it.
async fn cached(state: &AppState, id: &str) -> Result<Bytes, ApiError> {
    // The cache is shared with studies and sustained runs: only a simulation result is one
    // here, anything else under this id is unknown to this resource.
    state
        .results
        .cache()
        .get(id)
        .await
        .filter(|json| CachedDocument::of(json) == Some(CachedDocument::Simulation))
        .ok_or_else(|| {
            ApiError::new(
                StatusCode::NOT_FOUND,
                "unknown-result",
                "Unknown result",
                format!(
                    "no result with id {id:?} is held: it was never computed by this server, or it \
                 was evicted from the bounded in-memory cache (or lost in a restart). POST the \
                 case to /v1/simulations to compute it again; it gets the same id."
                ),
            )
        })
}

/// A result computed earlier, as CSV.
///
/// The histories as CSV: one row per history point, a column per quantity (dimensionless
/// `tau`, `xi`, …, and for physical cases the SI columns `time_s`, `position_m`, …); a
/// summary-only result gives one summary row. The same as `Accept: text/csv` on
/// `GET /v1/simulations/{id}` or `POST /v1/simulations` (kept for curl users), as an
/// operation of its own so that every operation has one representation.
#[utoipa::path(
    get,
    path = "/v1/simulations/{id}/csv",
    tag = "simulations",
    operation_id = "getSimulationCsv",
    params(
        ("id" = String, Path, description = "The result id returned by `POST /v1/simulations`."),
        ("if-none-match" = Option<String>, Header, description = "Entity tag(s) the client holds (`\"<id>.csv\"`); when one matches, 304."),
    ),
    responses(
        (status = 200, description = "The result as CSV (`header=present`).",
         headers(("etag" = String, description = "`\"<id>.csv\"`.")),
         body = String, content_type = "text/csv"),
        (status = 304, description = "Not modified."),
        (status = 404, description = "No result with this id is held (never computed here, or evicted): POST the case again.", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn get_csv(
    State(state): State<AppState>,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> Result<Response<Body>, ApiError> {
    let tag = etag(&id, negotiate::Format::Csv);
    if negotiate::if_none_match(&headers, &tag) {
        return Ok(not_modified(&tag));
    }
    let json = cached(&state, &id).await?;
    let mut res = csv_answer(&state, json, csv::simulation, &tag).await?;
    res.headers_mut()
        .insert(header::CACHE_CONTROL, HeaderValue::from_static("public, max-age=86400, immutable"));
    Ok(res)
}

/// A printable report of a result computed earlier.
///
/// One self-contained HTML document (inline style and SVG plots; it references nothing
/// outside itself), laid out for A4: the inputs with their units, the derived dimensionless
/// parameters and scales, the summary (dimensionless and SI, where each maximum occurs), the
/// accuracy achieved, the model's assumptions, and plots of displacement, skip force, bunton
/// forces, bending moment and axial tension against position and time (thesis figs 3.3–3.6).
/// Print it, or save it as PDF from the browser's print dialogue. 404 when the result is not
/// held (POST the case again: same case, same id).
#[utoipa::path(
    get,
    path = "/v1/simulations/{id}/report",
    tag = "reports",
    operation_id = "getSimulationReport",
    params(
        ("id" = String, Path, description = "The result id returned by `POST /v1/simulations`."),
        ("if-none-match" = Option<String>, Header, description = "Entity tag(s) the client holds (`W/\"<id>.html\"`); when one matches, 304."),
    ),
    responses(
        (status = 200, description = "The report, HTML.",
         headers(("etag" = String, description = "`W/\"<id>.html\"` (weak: the report prints the date it was made).")),
         body = String, content_type = "text/html"),
        (status = 304, description = "Not modified."),
        (status = 404, description = "No result with this id is held (never computed here, or evicted): POST the case again to recompute it, then ask for the report.", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "Busy: all simulation threads and the wait queue are full; retry after `Retry-After` seconds.", body = Problem, content_type = "application/problem+json",
         headers(("retry-after" = u64, description = "Seconds to wait before retrying."))),
    )
)]
pub async fn report(
    State(state): State<AppState>,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> Result<Response<Body>, ApiError> {
    let json = cached(&state, &id).await?;
    report_answer(&state, &headers, &id, json, |json, generated| {
        let result: SimulationResult =
            serde_json::from_slice(json).map_err(|e| format!("a stored result does not parse: {e}"))?;
        Ok(crate::report::simulation(&result, generated))
    })
    .await
}

/// The result JSON for a case: from the cache, or computed once however many ask at once.
/// Returns the JSON and whether it was a cache hit.
async fn result(
    state: &AppState,
    id: String,
    case: NormalisedCase,
    inputs: Case,
) -> Result<(Bytes, bool), ApiError> {
    if let Some(json) = state.results.lookup(&id).await {
        return Ok((json, true));
    }
    // Single cases take microseconds: coalesced within the process only, never claimed across
    // replicas (a claim would cost more round trips than the event).
    let st = state.clone();
    let json =
        state.results.compute(id, None, move || async move { simulate(&st, case, inputs).await }).await?;
    Ok((json, false))
}

/// Simulates `case` on the blocking pool (serialising its result there too, with the case
/// as given echoed in `inputs`), counted.
async fn simulate(state: &AppState, case: NormalisedCase, inputs: Case) -> Result<Bytes, ApiError> {
    let engine = state.engine.clone();
    let metrics = state.metrics.clone();
    let outcome = state
        .pool
        .run(move || {
            let start = Instant::now();
            let out = engine.simulate(&case).map(|mut r: SimulationResult| {
                r.inputs = Some(inputs);
                serde_json::to_vec(&r)
            });
            metrics.simulation_duration.observe(start.elapsed().as_secs_f64());
            out
        })
        .await;
    let count = |outcome: &'static str| {
        state.metrics.simulations.get_or_create(&OutcomeLabels { outcome }).inc();
    };
    match outcome {
        Ok(Ok(Ok(json))) => {
            count("ok");
            Ok(Bytes::from(json))
        }
        Ok(Ok(Err(e))) => {
            count("failed");
            Err(ApiError::internal(format!("the result could not be serialised: {e}")))
        }
        Ok(Err(e)) => {
            count("failed");
            Err(ApiError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                "simulation-failed",
                "Simulation did not complete",
                e.to_string(),
            ))
        }
        Err(e) => {
            if matches!(e, crate::service::pool::PoolError::Panicked(_)) {
                count("panicked");
            }
            Err(pool_error(state, e))
        }
    }
}
