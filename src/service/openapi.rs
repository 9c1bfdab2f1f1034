//! The OpenAPI 3.1 document, derived with utoipa from the real request and response types.
//! The committed `openapi/openapi.json` is this document for the default settings; a test
//! fails when they drift (regenerate: see README, "Service").

use utoipa::OpenApi;

use super::config::Settings;
use super::domain::{
    Case, FieldError, ForceDeflectionCurve, ForceDeflectionRequest, InvalidCase, SimulationResult,
};
use super::jobs;
use super::problem::Problem;
use super::routes;
use crate::studies;

#[derive(OpenApi)]
#[openapi(
    info(
        title = "shaftslam",
        description = "Slamming of mine-shaft skips on guides with secondary stiffening: one \
                       slamming event per request, its maxima and its time histories; \
                       studies of many events (impact sweeps, worst cases, parametric studies).",
        license(name = "MIT", identifier = "MIT"),
    ),
    paths(
        routes::simulations::create,
        routes::simulations::get,
        routes::studies::impact_sweep,
        routes::studies::worst_case,
        routes::studies::parametric,
        routes::jobs::get,
        routes::jobs::cancel,
        routes::jobs::result,
        routes::force_deflection::create,
        routes::health::healthz,
        routes::health::readyz,
        routes::meta::metrics,
        routes::meta::openapi,
    ),
    components(schemas(
        Case,
        SimulationResult,
        ForceDeflectionRequest,
        ForceDeflectionCurve,
        Problem,
        FieldError,
        InvalidCase,
        routes::health::Health,
        studies::ImpactSweepResult,
        studies::WorstCaseResult,
        studies::ParametricResult,
        jobs::JobStatus,
        jobs::JobState,
        jobs::JobProgress,
        jobs::JobError,
        super::studies::StudyKind,
    )),
    tags(
        (name = "simulations", description = "Slamming simulations, cached by case id."),
        (name = "studies", description = "Many events of one base case: impact-position sweeps, \
                 worst cases, parametric studies, amplification factors; large ones run as jobs."),
        (name = "guide", description = "Static behaviour of the guide."),
        (name = "operations", description = "Health, readiness, metrics and this document."),
    )
)]
struct ApiDoc;

/// The OpenAPI document as this server serves it: the bounds it enforces are those of
/// `settings`.
pub fn document(settings: &Settings) -> utoipa::openapi::OpenApi {
    let mut doc = ApiDoc::openapi();
    let l = &settings.limits;
    let limits = format!(
        "\n\n## Limits of this server\n\
         Work per request is bounded; beyond a bound the answer is 422 naming the field.\n\
         - `history.points` ≤ {} (setting `limits.max_history_points`)\n\
         - `solver.fourier_terms` ≤ {} (setting `limits.max_fourier_terms`)\n\
         - `solver.max_spans` ≤ {} (setting `limits.max_spans`)\n\
         - a step budget of {} integration steps per simulation (setting `limits.max_steps`)\n\
         - request body ≤ {} bytes (413 beyond; setting `server.body_limit_bytes`)\n\
         - {} ms per request (503 beyond; setting `server.request_timeout_ms`)\n\n\
         ## Studies and jobs\n\
         - a study may need at most {} events (422 beyond, pointer `\"\"`; setting `studies.max_events`), \
           at most {} `p` values, {} impact positions in a sweep grid, {} parameter values, {} scan points\n\
         - a study expected to need more than {} events (setting `studies.max_sync_events`), or sent with \
           `\"async\": true` (top level of the body) or `?async=true`, runs as a job: 202 with \
           `Location: /v1/jobs/<id>`\n\
         - at most {} synchronous studies run or wait at once (503 with Retry-After beyond; setting \
           `studies.max_concurrent`); they run on a thread pool of their own, apart from single simulations\n\
         - at most {} jobs queued or running (429 with Retry-After beyond; setting `jobs.max_active`), \
           {} running at once (setting `jobs.max_running`)\n\
         - finished jobs are kept at most {} s after they finish, {} at most (settings \
           `jobs.keep_finished_s`, `jobs.keep_finished`, `jobs.keep_finished_bytes`); the id of a removed \
           job answers 410 Gone, an id never issued 404\n\
         - each event of a study is first looked up in the case cache under the id of the same \
           summary-only single case\n\
         - studies are cached by their id like single cases (`x-cache`, `ETag`)\n\n\
         Errors are `application/problem+json` (RFC 9457).",
        l.max_history_points,
        l.max_fourier_terms,
        l.max_spans,
        l.max_steps,
        settings.server.body_limit_bytes,
        settings.server.request_timeout_ms,
        settings.studies.max_events,
        settings.studies.max_p_values,
        settings.studies.max_grid_points,
        settings.studies.max_parameter_values,
        settings.studies.max_scan_points,
        settings.studies.max_sync_events,
        settings.studies.max_concurrent,
        settings.jobs.max_active,
        settings.jobs.max_running,
        settings.jobs.keep_finished_s,
        settings.jobs.keep_finished,
    );
    let description = doc.info.description.get_or_insert_with(String::new);
    description.push_str(&limits);
    doc
}

/// The document as pretty JSON with a trailing newline, exactly as committed and served.
pub fn json(settings: &Settings) -> String {
    let mut s = document(settings).to_pretty_json().expect("the OpenAPI document serialises");
    s.push('\n');
    s
}
