//! The committed openapi/openapi.json is exactly what the server serves.
//! Regenerate it with: SHAFTSLAM_UPDATE_OPENAPI=1 cargo test --release --test api_openapi

mod api_support;

use api_support::*;

#[tokio::test]
async fn committed_openapi_matches_served() {
    let s = start(settings()).await;
    let served = s.client.get(s.url("/openapi.json")).send().await.unwrap().text().await.unwrap();
    s.stop().await.unwrap();
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/openapi/openapi.json");
    if std::env::var_os("SHAFTSLAM_UPDATE_OPENAPI").is_some() {
        // Written beside it and renamed over it: the other tests read the committed document
        // meanwhile, and a half-written one failed to parse.
        let fresh = format!("{path}.new");
        std::fs::write(&fresh, &served).unwrap();
        std::fs::rename(&fresh, path).unwrap();
        return;
    }
    let committed = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        committed == served,
        "openapi/openapi.json differs from what the server serves; regenerate it with\n  \
         SHAFTSLAM_UPDATE_OPENAPI=1 cargo test --release --test api_openapi"
    );
}

fn committed() -> serde_json::Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/openapi/openapi.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn refs(one_of: &serde_json::Value) -> Vec<String> {
    one_of.as_array().unwrap().iter().map(|b| b["$ref"].as_str().unwrap().to_string()).collect()
}

/// The two branches of "exactly one of `own` or `other`": `own` required, `other` absent (no
/// property in a closed object: a null-only member is typed `never` by openapi-fetch, see
/// `openapi.rs`, `absent`).
fn assert_branch(schemas: &serde_json::Value, name: &str, own: &str, other: &str) {
    let branch = &schemas[name];
    assert_eq!(branch["type"], "object", "{name}");
    assert_eq!(branch["additionalProperties"], false, "{name}");
    assert!(branch["required"].as_array().unwrap().iter().any(|r| r == own), "{name} requires {own}");
    assert!(branch["properties"].get(other).is_none(), "{name} forbids {other}");
    assert!(branch["properties"][own]["allOf"].is_array(), "{name}.{own} adds its required members");
}

/// A structural stand-in for a JSON Schema validator (none is a dependency): the example and
/// every file in cases/ have exactly one of the two members, as the branches require.
fn matching_branch(case: &serde_json::Value) -> &'static str {
    let given = |m: &str| !case.get(m).unwrap_or(&serde_json::Value::Null).is_null();
    match (given("dimensionless"), given("physical")) {
        (true, false) => "DimensionlessCase",
        (false, true) => "PhysicalCase",
        _ => panic!("neither branch matches {case}"),
    }
}

#[test]
fn case_schema_is_one_of_dimensionless_or_physical() {
    let doc = committed();
    let schemas = &doc["components"]["schemas"];
    assert_eq!(
        refs(&schemas["Case"]["oneOf"]),
        ["#/components/schemas/DimensionlessCase", "#/components/schemas/PhysicalCase"]
    );
    assert_branch(schemas, "DimensionlessCase", "dimensionless", "physical");
    assert_branch(schemas, "PhysicalCase", "physical", "dimensionless");
    // The datum-shaft example is a physical case whose members the PhysicalCase branch knows.
    let example = &schemas["Case"]["example"];
    assert_eq!(matching_branch(example), "PhysicalCase");
    let physical_members = schemas["PhysicalInput"]["properties"].as_object().unwrap();
    for member in example["physical"].as_object().unwrap().keys() {
        assert!(physical_members.contains_key(member), "example member {member}");
    }
    let datum: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/cases/datum-shaft.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(matching_branch(&datum), "PhysicalCase");
    for (member, value) in datum["physical"].as_object().unwrap() {
        assert_eq!(
            value.as_f64(),
            example["physical"][member].as_f64(),
            "the example is the datum shaft: {member}"
        );
    }
}

/// A study base is a case without what the study sets: exactly one of its two members, and
/// the impact position (`xi0`, `impact_position`, `impact_height_m`) only absent or null.
/// Every route that can answer with a job documents `async` in its body's schema, and a
/// Monte Carlo study's `run`, which is never a job of its own, does not: the two are separate
/// components (sharing one name, the sustained route's `async` was lost).
#[test]
fn a_body_that_can_ask_for_a_job_documents_async() {
    let doc = committed();
    let schemas = &doc["components"]["schemas"];
    let component = |r: &serde_json::Value| {
        let name = r["$ref"].as_str().unwrap().rsplit('/').next().unwrap().to_string();
        schemas[&name].clone()
    };
    let mut routes = 0;
    for (path, item) in doc["paths"].as_object().unwrap() {
        let Some(post) = item.get("post") else { continue };
        let takes_async =
            post["parameters"].as_array().is_some_and(|ps| ps.iter().any(|p| p["name"] == "async"));
        if !takes_async {
            continue;
        }
        let body = component(&post["requestBody"]["content"]["application/json"]["schema"]);
        assert_eq!(body["properties"]["async"]["type"], "boolean", "{path}");
        assert_eq!(body["additionalProperties"], false, "{path}");
        routes += 1;
    }
    assert!(routes >= 5, "the study routes, the sustained run and its Monte Carlo: {routes}");
    let run = &schemas["MonteCarloRequest"]["properties"]["run"]["oneOf"][1];
    let run = component(run);
    assert!(run["properties"].get("async").is_none() && run["properties"]["physical"].is_object());
}

#[test]
fn study_base_schema_leaves_the_impact_position_to_the_study() {
    let doc = committed();
    let schemas = &doc["components"]["schemas"];
    assert_eq!(
        refs(&schemas["StudyBase"]["oneOf"]),
        ["#/components/schemas/DimensionlessStudyBase", "#/components/schemas/PhysicalStudyBase"]
    );
    assert_branch(schemas, "DimensionlessStudyBase", "dimensionless", "physical");
    assert_branch(schemas, "PhysicalStudyBase", "physical", "dimensionless");
    // The members of the inline closed object of the base (the allOf's first item).
    let absent_in_base = |branch: &str, own: &str, member: &str| {
        let base = &schemas[branch]["properties"][own]["allOf"][0];
        base["additionalProperties"] == false
            && base["properties"].is_object()
            && base["properties"].get(member).is_none()
    };
    assert!(absent_in_base("DimensionlessStudyBase", "dimensionless", "xi0"));
    assert!(!absent_in_base("DimensionlessStudyBase", "dimensionless", "r"));
    for member in ["impact_position", "impact_height_m"] {
        assert!(absent_in_base("PhysicalStudyBase", "physical", member), "{member}");
    }
    // The axial load stays optional (a study may give `p_values`): no overlay requires it.
    let requires = |branch: &str, own: &str, member: &str| {
        schemas[branch]["properties"][own]["allOf"]
            .as_array()
            .unwrap()
            .iter()
            .any(|overlay| overlay["required"].as_array().is_some_and(|r| r.iter().any(|m| m == member)))
    };
    assert!(!requires("DimensionlessStudyBase", "dimensionless", "p"));
    assert!(requires("DimensionlessStudyBase", "dimensionless", "r"));
    assert!(requires("PhysicalStudyBase", "physical", "span_m"));
    // The arrays as the server checks them: 1…32 p values in [−100, 1), 1…5 distinct targets.
    for request in ["ImpactSweepRequest", "WorstCaseRequest", "ParametricRequest"] {
        let p_values = &schemas[request]["properties"]["p_values"];
        assert_eq!((p_values["minItems"].as_u64(), p_values["maxItems"].as_u64()), (Some(1), Some(32)));
        assert_eq!(
            (p_values["items"]["minimum"].as_f64(), p_values["items"]["exclusiveMaximum"].as_f64()),
            (Some(-100.0), Some(1.0))
        );
    }
    for request in ["WorstCaseRequest", "ParametricRequest"] {
        let targets = &schemas[request]["properties"]["targets"];
        assert_eq!(
            (targets["minItems"].as_u64(), targets["uniqueItems"].as_bool()),
            (Some(1), Some(true)),
            "{request}"
        );
    }
    let example = &schemas["StudyBase"]["example"];
    assert!(example["physical"].is_object() && example.get("dimensionless").is_none());
    assert!(example["physical"].get("impact_position").is_none());
}

#[test]
fn solver_and_force_deflection_schemas_state_the_servers_rules() {
    let doc = committed();
    let schemas = &doc["components"]["schemas"];
    assert_eq!(
        refs(&schemas["SolverInput"]["oneOf"]),
        ["#/components/schemas/AdaptiveSolverInput", "#/components/schemas/NewmarkSolverInput"]
    );
    assert!(schemas["AdaptiveSolverInput"]["properties"].get("time_step").is_none());
    assert!(schemas["NewmarkSolverInput"]["properties"].get("tolerance").is_none());
    assert_eq!(schemas["AdaptiveSolverInput"]["additionalProperties"], false);
    assert_eq!(schemas["NewmarkSolverInput"]["properties"]["method"]["enum"], serde_json::json!(["newmark"]));
    assert_eq!(
        refs(&schemas["ForceDeflectionRequest"]["oneOf"]),
        ["#/components/schemas/ForceDeflectionDimensionless", "#/components/schemas/ForceDeflectionPhysical"]
    );
    for branch in ["ForceDeflectionDimensionless", "ForceDeflectionPhysical"] {
        let points = &schemas[branch]["properties"]["points"];
        assert_eq!(
            (points["minimum"].as_u64(), points["maximum"].as_u64()),
            (Some(2), Some(10_000)),
            "{branch}"
        );
    }
    let count = &schemas["FourierTermsInput"]["oneOf"][0];
    assert_eq!((count["minimum"].as_u64(), count["maximum"].as_u64()), (Some(1), Some(1000)));
}

/// The bounds in the schemas follow the running server's limits, not only its description.
#[tokio::test]
async fn served_schema_bounds_follow_the_limits() {
    let mut settings = settings();
    settings.limits.max_history_points = 500;
    settings.limits.max_fourier_terms = 50;
    let s = start(settings).await;
    let doc: serde_json::Value =
        s.client.get(s.url("/openapi.json")).send().await.unwrap().json().await.unwrap();
    s.stop().await.unwrap();
    let schemas = &doc["components"]["schemas"];
    assert_eq!(schemas["HistoryInput"]["properties"]["points"]["maximum"], 500);
    assert_eq!(schemas["ForceDeflectionPhysical"]["properties"]["points"]["maximum"], 500);
    assert_eq!(schemas["FourierTermsInput"]["oneOf"][0]["maximum"], 50);
}
