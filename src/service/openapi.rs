//! The OpenAPI 3.1 document, derived with utoipa from the real request and response types.
//! The committed `openapi/openapi.json` is this document for the default settings; a test
//! fails when they drift (regenerate: see README, "Service").

use serde_json::json;
use utoipa::openapi::schema::{AllOfBuilder, Object, ObjectBuilder, OneOfBuilder, Schema, SchemaType, Type};
use utoipa::openapi::{Ref, RefOr};
use utoipa::{Modify, OpenApi};

use super::config::Settings;
use super::domain::{
    Case, FieldError, ForceDeflectionCurve, ForceDeflectionRequest, InvalidCase, Limits, SimulationResult,
};
use super::jobs;
use super::problem::Problem;
use super::routes;
use crate::engine::domain;
use crate::studies;

#[derive(OpenApi)]
#[openapi(
    modifiers(&RequestRules),
    info(
        title = "shaftslam",
        description = "Slamming of mine-shaft skips on guides with secondary stiffening: one \
                       slamming event per request, its maxima and its time histories; \
                       studies of many events (impact sweeps, worst cases, parametric studies); \
                       sustained slamming over many spans.",
        license(name = "MIT", identifier = "MIT"),
    ),
    paths(
        routes::simulations::create,
        routes::simulations::get,
        routes::simulations::get_csv,
        routes::simulations::report,
        routes::studies::impact_sweep,
        routes::studies::worst_case,
        routes::studies::parametric,
        routes::studies::get,
        routes::studies::get_csv,
        routes::studies::report,
        routes::sustained::create,
        routes::sustained::monte_carlo,
        routes::jobs::get,
        routes::jobs::delete,
        routes::jobs::result,
        routes::jobs::result_csv,
        routes::jobs::report,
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
        crate::sustained::SustainedResult,
        crate::sustained::MonteCarloResult,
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
        (name = "reports", description = "Printable reports (HTML for A4, self-contained, inline \
                 SVG plots) of results computed earlier."),
        (name = "sustained", description = "Sustained slamming: the skip slamming from guide to guide \
                 up the shaft over many spans; long runs as jobs."),
        (name = "guide", description = "Static behaviour of the guide."),
        (name = "operations", description = "Health, readiness, metrics and this document."),
    )
)]
struct ApiDoc;

/// The OpenAPI document as this server serves it: the bounds it enforces are those of
/// `settings`.
pub fn document(settings: &Settings) -> utoipa::openapi::OpenApi {
    let mut doc = ApiDoc::openapi();
    apply_limits(&mut doc, &settings.engine_limits());
    apply_study_limits(&mut doc, settings.studies.max_p_values, settings.studies.max_scan_points);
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

/// The rules of the request documents that `#[derive(ToSchema)]` cannot state, applied to the
/// derived schemas: which of two alternative members must be given, and the members that one
/// solver method forbids. The derived object schemas stay the single source of every field's
/// description and range; each rule clones the derived object into the branches of a `oneOf`,
/// so a generated client gets one type per branch and a validator refuses exactly what the
/// server refuses (`Case::normalise`, `force_deflection`). The branch components are used
/// only by these requests; the shared member schemas (`DimensionlessInput`, `PhysicalInput`)
/// keep no `required` list, since a study base omits members a case needs.
struct RequestRules;

impl Modify for RequestRules {
    fn modify(&self, doc: &mut utoipa::openapi::OpenApi) {
        let schemas = &mut doc.components.as_mut().expect("the document has components").schemas;
        case_rules(schemas);
        study_base_rules(schemas);
        force_deflection_rules(schemas);
        sustained_rules(schemas);
        solver_rules(schemas);
    }
}

type Schemas = std::collections::BTreeMap<String, RefOr<Schema>>;

/// The derived object schema `name`.
fn derived_object(schemas: &Schemas, name: &str) -> Object {
    match schemas.get(name) {
        Some(RefOr::T(Schema::Object(object))) => object.clone(),
        _ => panic!("{name} is a derived object schema"),
    }
}

/// Removes `member` from the properties of a closed object (`additionalProperties: false`):
/// the member must be absent.
///
/// Why absent rather than `{"type": "null"}` (the server reads `null` as absent, so null-only
/// would be the letter of it): openapi-fetch's request-body type (`Writable`, in
/// openapi-typescript-helpers) treats a member whose only non-null type is nothing as a
/// read-only one and types it `never`, so the generated `Case`'s own `time_step?: null` was not
/// assignable to the request body and a `Case` value was refused by `client.POST` in strict
/// mode (issue 14). A removed member has no type for it to mangle, and a literal that gives it
/// fails to compile, as it should. The price: a validator refuses an explicit `null` that the
/// server would accept; clients generated from the document never send one.
fn absent(object: &mut Object, member: &str) {
    object.properties.shift_remove(member);
    object.required.retain(|m| m != member);
}

/// A constraint without a type of its own: `members` are present (`{"required": [...]}`), the
/// form a `oneOf` branch or an `allOf` overlay on a shared schema takes.
///
/// Only `required`, deliberately no property schemas: client generators merge the members of
/// an `allOf`, and a property restated as `number` over the shared schema's `number | null`
/// is a conflict they refuse (openapi-python-client dropped every case schema over it). So a
/// required member may still be sent as `null` by the letter of the schema; the server reads
/// `null` as absent and answers 422 naming it.
fn present(members: &[&str]) -> Schema {
    let mut object = ObjectBuilder::new().schema_type(SchemaType::AnyValue);
    for name in members {
        object = object.required(*name);
    }
    object.build().into()
}

/// Exactly one of two alternative members present (`Problems::one_of`).
fn exactly_one(a: &str, b: &str) -> Schema {
    OneOfBuilder::new().item(present(&[a])).item(present(&[b])).into()
}

/// `shared` (a `$ref`) with `overlays` that must hold too, as one `allOf`.
fn with_rules(shared: &str, description: &str, overlays: Vec<Schema>) -> RefOr<Schema> {
    all_of(Ref::from_schema_name(shared).into(), description, overlays)
}

/// `base` with `overlays` that must hold too, as one `allOf`.
fn all_of(base: RefOr<Schema>, description: &str, overlays: Vec<Schema>) -> RefOr<Schema> {
    let mut all = AllOfBuilder::new().item(base).description(Some(description));
    for overlay in overlays {
        all = all.item(overlay);
    }
    all.into()
}

/// The derived object `shared` with `members` absent (see [`absent`]), inline: the form a
/// generator can merge; `why` is added to its description.
fn without(schemas: &Schemas, shared: &str, members: &[&str], why: &str) -> RefOr<Schema> {
    let mut object = derived_object(schemas, shared);
    object.example = None;
    for member in members {
        absent(&mut object, member);
    }
    object.description = Some(format!("{} {why}", object.description.unwrap_or_default()).trim().to_string());
    RefOr::T(Schema::Object(object))
}

/// The derived object `shared` inline with `members` required and typed without `null`: the
/// members a case must give, stated so that a generated client types them as required
/// numbers (openapi-typescript: `r: number`, not `r?: number | null`), so that a case literal
/// missing one fails to compile. Inline rather than an overlay on the shared schema, which
/// generators cannot merge (see [`present`]); the `present` overlay stays beside it for
/// validators that read only `allOf`'s `required` lists.
fn required_inline(schemas: &Schemas, shared: &str, members: &[&str]) -> RefOr<Schema> {
    let mut object = derived_object(schemas, shared);
    object.example = None;
    require_numbers(&mut object, shared, members);
    RefOr::T(Schema::Object(object))
}

/// `members` of the derived object `object` (named `name`) required and typed as numbers
/// without `null` (see [`required_inline`]).
fn require_numbers(object: &mut Object, name: &str, members: &[&str]) {
    for member in members {
        object.required.push(member.to_string());
        match object.properties.get_mut(*member) {
            Some(RefOr::T(Schema::Object(property))) => property.schema_type = SchemaType::new(Type::Number),
            _ => panic!("{name}.{member} is a derived number"),
        }
    }
}

/// `member` of the derived object `object` (named `name`) required, its `oneOf` of `null` and
/// a reference narrowed to the reference (which keeps the member's description).
fn require_reference(object: &mut Object, name: &str, member: &str) {
    object.required.push(member.to_string());
    let property = object.properties.get_mut(member);
    let Some(RefOr::T(Schema::OneOf(one_of))) = property else {
        panic!("{name}.{member} is a derived optional reference");
    };
    let reference = one_of
        .items
        .iter()
        .find(|item| matches!(item, RefOr::Ref(_)))
        .unwrap_or_else(|| panic!("{name}.{member} refers to a component"))
        .clone();
    object.properties.insert(member.to_string(), reference);
}

/// One branch of "exactly one of `own` or `other`": the derived object with `own` required
/// (and given the stricter schema `own_schema`) and `other` absent (see [`absent`]).
fn branch(
    object: &Object,
    title: &str,
    description: &str,
    own: &str,
    own_schema: RefOr<Schema>,
    other: &str,
) -> RefOr<Schema> {
    let mut branch = object.clone();
    branch.title = Some(title.to_string());
    branch.description = Some(description.to_string());
    branch.example = None;
    branch.required.push(own.to_string());
    branch.properties.insert(own.to_string(), own_schema);
    absent(&mut branch, other);
    RefOr::T(Schema::Object(branch))
}

/// Replaces `name` by a `oneOf` of references to `branches` (added as components), keeping
/// the derived description and example.
#[allow(deprecated)] // `example`, like every derived schema of this document
fn one_of_components(schemas: &mut Schemas, name: &str, branches: Vec<(&str, RefOr<Schema>)>) {
    let object = derived_object(schemas, name);
    let mut one_of =
        OneOfBuilder::new().description(object.description.clone()).example(object.example.clone());
    for (branch_name, schema) in branches {
        one_of = one_of.item(Ref::from_schema_name(branch_name));
        schemas.insert(branch_name.to_string(), schema);
    }
    schemas.insert(name.to_string(), one_of.into());
}

/// The structural members of a physical description that `case::reduce_structure` requires,
/// and its two alternatives.
fn structure_rules(required: &mut Vec<&'static str>) -> Vec<Schema> {
    required.extend(["span_m", "youngs_modulus_pa", "area_m2", "bunton_stiffness_n_per_m"]);
    vec![
        exactly_one("second_moment_m4", "midspan_stiffness_n_per_m"),
        exactly_one("axial_load_ratio", "axial_force_n"),
    ]
}

/// What a physical case and a physical study base both need beyond the structure: the two
/// speeds, and exactly one of effective mass or rigid-body skip. The members required so far
/// become the first rule.
fn skip_and_speed_rules(required: &mut Vec<&'static str>, rules: &mut Vec<Schema>) {
    required.extend(["hoisting_speed_m_s", "impact_velocity_m_s"]);
    rules.insert(0, present(required));
    rules.push(exactly_one("effective_mass_kg", "skip"));
}

/// Case: exactly one of `dimensionless` (all of its members but `k_bar` required) or
/// `physical` (its required members and one of each pair of alternatives), as
/// `Case::normalise` and `reduce_physical` check them.
fn case_rules(schemas: &mut Schemas) {
    let case = derived_object(schemas, "Case");
    let members = ["r", "p", "v_bar", "xi0", "y_dot0"];
    let dimensionless = all_of(
        required_inline(schemas, "DimensionlessInput", &members),
        "The six dimensionless parameters of model.md §3; all but `k_bar` required.",
        vec![present(&members)],
    );
    let mut required = Vec::new();
    let mut rules = structure_rules(&mut required);
    skip_and_speed_rules(&mut required, &mut rules);
    rules.push(exactly_one("impact_position", "impact_height_m"));
    let physical = with_rules(
        "PhysicalInput",
        "A physical description in SI units: span, E, A, buntons and speeds required; exactly one \
         of each pair of alternatives (effective mass or skip, second moment or midspan stiffness, \
         axial load ratio or force, impact position or height).",
        rules,
    );
    one_of_components(
        schemas,
        "Case",
        vec![
            (
                "DimensionlessCase",
                branch(
                    &case,
                    "DimensionlessCase",
                    "A case given by its dimensionless parameters (`physical` absent).",
                    "dimensionless",
                    dimensionless,
                    "physical",
                ),
            ),
            (
                "PhysicalCase",
                branch(
                    &case,
                    "PhysicalCase",
                    "A case given by its physical description in SI units (`dimensionless` absent).",
                    "physical",
                    physical,
                    "dimensionless",
                ),
            ),
        ],
    );
}

/// Study base: a case without the members the study sets itself (`StudyBase::normalise_into`
/// refuses them): exactly one of `dimensionless` (`r`, `v_bar`, `y_dot0` required, `xi0`
/// absent) or `physical` (as a case's, without impact position or height, and at most one of
/// the axial load members — none when the study gives `p_values`, which the schema of the
/// base alone cannot state, so `p` and the axial load stay optional here).
fn study_base_rules(schemas: &mut Schemas) {
    let base = derived_object(schemas, "StudyBase");
    let set_by_study = "The impact position is absent: the study sets it.";
    let dimensionless = all_of(
        without(schemas, "DimensionlessInput", &["xi0"], set_by_study),
        "The dimensionless parameters without `xi0`; `r`, `v_bar` and `y_dot0` required, `p` only \
         when the study has no `p_values`.",
        vec![present(&["r", "v_bar", "y_dot0"])],
    );
    let mut required = Vec::new();
    let mut rules = structure_rules(&mut required);
    // The axial load is optional in a base ("not both" is left to the server: a null-only
    // overlay is what generators cannot merge).
    rules.pop();
    skip_and_speed_rules(&mut required, &mut rules);
    let physical = all_of(
        without(schemas, "PhysicalInput", &["impact_position", "impact_height_m"], set_by_study),
        "A physical description as in a case, without impact position or height: span, E, A, \
         buntons and speeds required; exactly one of effective mass or skip and of second moment \
         or midspan stiffness; at most one of axial load ratio or force (none when the study has \
         `p_values`).",
        rules,
    );
    one_of_components(
        schemas,
        "StudyBase",
        vec![
            (
                "DimensionlessStudyBase",
                branch(
                    &base,
                    "DimensionlessStudyBase",
                    "A study base given by its dimensionless parameters (`physical` absent).",
                    "dimensionless",
                    dimensionless,
                    "physical",
                ),
            ),
            (
                "PhysicalStudyBase",
                branch(
                    &base,
                    "PhysicalStudyBase",
                    "A study base given by its physical description in SI units (`dimensionless` \
                     absent).",
                    "physical",
                    physical,
                    "dimensionless",
                ),
            ),
        ],
    );
}

/// Force–deflection request: exactly one of `dimensionless` (`r` and `p` required) or
/// `physical` (the structural members `reduce_structure` requires).
fn force_deflection_rules(schemas: &mut Schemas) {
    let request = derived_object(schemas, "ForceDeflectionRequest");
    let dimensionless = with_rules(
        "GuideDimensionless",
        "The guide, dimensionless; `r` and `p` required.",
        vec![present(&["r", "p"])],
    );
    let mut required = Vec::new();
    let mut rules = structure_rules(&mut required);
    rules.insert(0, present(&required));
    let physical = with_rules(
        "PhysicalInput",
        "The guide, physical: span, E, A and buntons required, exactly one of second moment or \
         midspan stiffness and one of axial load ratio or force; skip, speed and impact members \
         are not used.",
        rules,
    );
    one_of_components(
        schemas,
        "ForceDeflectionRequest",
        vec![
            (
                "ForceDeflectionDimensionless",
                branch(
                    &request,
                    "ForceDeflectionDimensionless",
                    "Static curves of a guide given dimensionless (`physical` absent).",
                    "dimensionless",
                    dimensionless,
                    "physical",
                ),
            ),
            (
                "ForceDeflectionPhysical",
                branch(
                    &request,
                    "ForceDeflectionPhysical",
                    "Static curves of a guide given in SI units (`dimensionless` absent).",
                    "physical",
                    physical,
                    "dimensionless",
                ),
            ),
        ],
    );
}

/// Sustained-slamming requests, as `SustainedRequest::normalise` and
/// `MonteCarloRequest::normalise` check them: a run (`SustainedRequest`, and a Monte Carlo
/// study's `MonteCarloRun`, which has no `misalignment` or `convergence_check`) needs `physical`
/// and exactly one of `spans` or `duration_s`; its
/// physical description needs the structure a case needs (`structure_rules`), the skip, both
/// speeds, the impact position and both clearances; the skip needs its mass, its inertia and
/// the top plate's lever arm. A study needs `run`, `seeds` and `rms_m`. The bottom plate's
/// lever arm is the one member left to the server and its description: the rigid skip needs
/// it, the corner model ignores it, and which applies is another member's value (`model`).
///
/// Unlike a case's, these member schemas belong to these requests alone, so the rules are
/// stated on the components themselves: a generated client's `SustainedPhysicalInput` has
/// `span_m: number`, not `span_m?: number | null`.
fn sustained_rules(schemas: &mut Schemas) {
    let mut skip = derived_object(schemas, "SustainedSkipInput");
    require_numbers(&mut skip, "SustainedSkipInput", &["mass_kg", "inertia_kg_m2", "top_plate_above_cg_m"]);
    schemas.insert("SustainedSkipInput".into(), RefOr::T(Schema::Object(skip)));

    let mut physical = derived_object(schemas, "SustainedPhysicalInput");
    let mut required = Vec::new();
    let rules = structure_rules(&mut required);
    required.extend([
        "hoisting_speed_m_s",
        "impact_velocity_m_s",
        "impact_position",
        "clearance_a_m",
        "clearance_b_m",
    ]);
    require_numbers(&mut physical, "SustainedPhysicalInput", &required);
    require_reference(&mut physical, "SustainedPhysicalInput", "skip");
    let physical = all_of(
        RefOr::T(Schema::Object(physical)),
        "The skip, the guides and the hoisting in SI units: span, E, A, buntons, the skip, both \
         speeds, the impact position and both clearances required; exactly one of second moment \
         or midspan stiffness and one of axial load ratio or force.",
        rules,
    );
    schemas.insert("SustainedPhysicalInput".into(), physical);

    for run in ["SustainedRequest", "MonteCarloRun"] {
        let mut object = derived_object(schemas, run);
        require_reference(&mut object, run, "physical");
        if run == "MonteCarloRun" {
            // Each seed supplies the misalignment, and a study's runs are not checked one by
            // one: the study refuses both (`MonteCarloRequest::normalise`), so they are absent.
            absent(&mut object, "misalignment");
            absent(&mut object, "convergence_check");
        }
        let description = object.description.clone().unwrap_or_default();
        let rules = vec![exactly_one("spans", "duration_s")];
        schemas.insert(run.into(), all_of(RefOr::T(Schema::Object(object)), &description, rules));
    }

    let mut study = derived_object(schemas, "MonteCarloRequest");
    require_reference(&mut study, "MonteCarloRequest", "run");
    require_reference(&mut study, "MonteCarloRequest", "seeds");
    require_numbers(&mut study, "MonteCarloRequest", &["rms_m"]);
    schemas.insert("MonteCarloRequest".into(), RefOr::T(Schema::Object(study)));
}

/// Solver settings: `tolerance` belongs to method `adaptive` (the default) and `time_step` to
/// `newmark`; the server refuses the other method's member (`Case::settings`). Stated as a
/// `oneOf` on the method rather than only in prose, because it is one member's value deciding
/// which other member may appear — two small branches, and the generated clients get an
/// adaptive and a Newmark solver type instead of a bag of fields of which some combinations
/// fail.
fn solver_rules(schemas: &mut Schemas) {
    let solver = derived_object(schemas, "SolverInput");
    let method = |values: Vec<serde_json::Value>, ty: SchemaType, description: &str| -> RefOr<Schema> {
        ObjectBuilder::new().schema_type(ty).enum_values(Some(values)).description(Some(description)).into()
    };
    let mut adaptive = solver.clone();
    adaptive.title = Some("AdaptiveSolverInput".into());
    adaptive.description =
        Some("Numerical choices with method `adaptive` (the default): `tolerance`, not `time_step`.".into());
    adaptive.properties.insert(
        "method".into(),
        method(
            vec![json!("adaptive"), serde_json::Value::Null],
            SchemaType::from_iter([Type::String, Type::Null]),
            "`adaptive`, or absent (the default).",
        ),
    );
    absent(&mut adaptive, "time_step");
    let mut newmark = solver.clone();
    newmark.title = Some("NewmarkSolverInput".into());
    newmark.description =
        Some("Numerical choices with method `newmark`: `time_step`, not `tolerance`.".into());
    newmark.required.push("method".into());
    newmark
        .properties
        .insert("method".into(), method(vec![json!("newmark")], SchemaType::new(Type::String), "`newmark`."));
    absent(&mut newmark, "tolerance");
    one_of_components(
        schemas,
        "SolverInput",
        vec![
            ("AdaptiveSolverInput", RefOr::T(Schema::Object(adaptive))),
            ("NewmarkSolverInput", RefOr::T(Schema::Object(newmark))),
        ],
    );
}

/// The study requests' arrays as the server checks them (`resolve_p_values`,
/// `resolve_targets`, `SearchInput::resolve`): at most `max_p_values` axial load ratios and
/// `max_scan_points` scan points (settings), and targets without repeats (utoipa's derive has
/// no attribute for `uniqueItems`).
fn apply_study_limits(doc: &mut utoipa::openapi::OpenApi, max_p_values: usize, max_scan_points: usize) {
    fn array<'a>(
        schemas: &'a mut Schemas,
        schema: &str,
        member: &str,
    ) -> &'a mut utoipa::openapi::schema::Array {
        match schemas.get_mut(schema) {
            Some(RefOr::T(Schema::Object(object))) => match object.properties.get_mut(member) {
                Some(RefOr::T(Schema::Array(array))) => array,
                _ => panic!("{schema}.{member} is a derived array"),
            },
            _ => panic!("{schema} is an object schema"),
        }
    }
    let schemas = &mut doc.components.as_mut().expect("the document has components").schemas;
    for request in ["ImpactSweepRequest", "WorstCaseRequest", "ParametricRequest"] {
        let p_values = array(schemas, request, "p_values");
        p_values.max_items = Some(max_p_values);
        if let utoipa::openapi::schema::ArrayItems::RefOrSchema(item) = &mut p_values.items {
            if let RefOr::T(Schema::Object(ratio)) = item.as_mut() {
                ratio.minimum = Some(domain::P_MIN.into());
                ratio.exclusive_maximum = Some(1.0.into());
            }
        }
    }
    for request in ["WorstCaseRequest", "ParametricRequest"] {
        array(schemas, request, "targets").unique_items = true;
    }
    match schemas.get_mut("SearchInput") {
        Some(RefOr::T(Schema::Object(search))) => match search.properties.get_mut("scan_points") {
            Some(RefOr::T(Schema::Object(points))) => points.maximum = Some(max_scan_points.into()),
            _ => panic!("SearchInput.scan_points is a derived integer"),
        },
        _ => panic!("SearchInput is an object schema"),
    }
}

/// The bounds of the running server in the schemas themselves, not only in the description:
/// the largest Fourier term count, history length, span bound and curve length the server
/// accepts with these `limits` (the same expressions as `Case::settings`,
/// `Case::history_request` and `force_deflection`), so that a schema-valid request is not
/// refused for a configured bound.
fn apply_limits(doc: &mut utoipa::openapi::OpenApi, limits: &Limits) {
    let schemas = &mut doc.components.as_mut().expect("the document has components").schemas;
    let terms = limits.max_fourier_terms.min(domain::FOURIER_TERMS_MAX);
    if let Some(RefOr::T(Schema::OneOf(one_of))) = schemas.get_mut("FourierTermsInput") {
        if let Some(RefOr::T(Schema::Object(count))) = one_of.items.first_mut() {
            count.minimum = Some(1.into());
            count.maximum = Some(terms.into());
        }
    }
    let mut set_maximum = |schema: &str, member: &str, maximum: utoipa::Number| match schemas.get_mut(schema)
    {
        Some(RefOr::T(Schema::Object(object))) => match object.properties.get_mut(member) {
            Some(RefOr::T(Schema::Object(property))) => property.maximum = Some(maximum),
            _ => panic!("{schema}.{member} is a derived number"),
        },
        _ => panic!("{schema} is an object schema"),
    };
    set_maximum("HistoryInput", "points", limits.max_history_points.into());
    let spans = limits.max_spans.min(domain::MAX_SPANS_MAX);
    set_maximum("AdaptiveSolverInput", "max_spans", spans.into());
    set_maximum("NewmarkSolverInput", "max_spans", spans.into());
    let curve_points = limits.max_history_points.clamp(2, 10_000);
    set_maximum("ForceDeflectionDimensionless", "points", curve_points.into());
    set_maximum("ForceDeflectionPhysical", "points", curve_points.into());
}
