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
        let body = object(&component(&post["requestBody"]["content"]["application/json"]["schema"]));
        assert_eq!(body["properties"]["async"]["type"], "boolean", "{path}");
        assert_eq!(body["additionalProperties"], false, "{path}");
        routes += 1;
    }
    assert!(routes >= 5, "the study routes, the sustained run and its Monte Carlo: {routes}");
    let run = object(&component(&schemas["MonteCarloRequest"]["properties"]["run"]));
    assert!(run["properties"].get("async").is_none() && run["properties"]["physical"].is_object());
}

/// Every 200 documents one media type, so that a generated client types the answer as the
/// document rather than `string | document` (ARCHITECTURE.md, "Representations"); CSV is an
/// operation of its own (`…/csv`). The one exception is the force–deflection curve, which is
/// not cached by id and so has no CSV operation: its CSV is only this POST's, by `Accept`.
#[test]
fn every_answer_documents_one_media_type() {
    let doc = committed();
    let mut checked = 0;
    for (path, item) in doc["paths"].as_object().unwrap() {
        for (method, operation) in item.as_object().unwrap() {
            let Some(content) = operation["responses"]["200"]["content"].as_object() else { continue };
            let types: Vec<&String> = content.keys().collect();
            if path == "/v1/force-deflection" {
                assert_eq!(types, ["application/json", "text/csv"], "{method} {path}");
            } else {
                assert_eq!(types.len(), 1, "{method} {path}: {types:?}");
            }
            checked += 1;
        }
    }
    assert!(checked >= 20, "{checked} operations");
}

/// The object of a schema that is an object or an `allOf` of an object and its rules.
fn object(schema: &serde_json::Value) -> serde_json::Value {
    match schema.get("allOf") {
        Some(all) => all[0].clone(),
        None => schema.clone(),
    }
}

/// The members an object schema (or the object of an `allOf`) lists as required.
fn required_members(schema: &serde_json::Value) -> Vec<String> {
    object(schema)["required"]
        .as_array()
        .map(|r| r.iter().map(|m| m.as_str().unwrap().to_string()).collect())
        .unwrap_or_default()
}

/// The pairs of an `allOf`'s "exactly one of" rules (`oneOf` of two `required` lists).
fn alternatives(schema: &serde_json::Value) -> Vec<[String; 2]> {
    let Some(all) = schema["allOf"].as_array() else { return Vec::new() };
    all.iter()
        .filter_map(|rule| rule["oneOf"].as_array())
        .map(|pair| [0, 1].map(|i| pair[i]["required"][0].as_str().unwrap().to_string()))
        .collect()
}

/// The sustained schemas require what the server requires, no more and no less: removing
/// from the datum skip (cases/datum-skip.json, one span) a member the schema requires, or one
/// of an "exactly one of" pair, is answered 422 at that member's pointer (or its pair's);
/// removing any other member it gives is answered 200. The one member left to the server is
/// the bottom plate's lever arm, which the rigid skip needs and the corner model ignores
/// (`openapi.rs`, `sustained_rules`). The same for a Monte Carlo study's own members.
#[tokio::test]
async fn sustained_schemas_require_what_the_server_requires() {
    let doc = committed();
    let schemas = &doc["components"]["schemas"];
    let run_schema = &schemas["SustainedRequest"];
    let physical_schema = &schemas["SustainedPhysicalInput"];
    let skip_schema = &schemas["SustainedSkipInput"];
    assert_eq!(required_members(run_schema), ["physical"]);
    assert_eq!(alternatives(run_schema), [["spans".to_string(), "duration_s".to_string()]]);
    assert_eq!(required_members(&schemas["MonteCarloRun"]), ["physical"]);
    assert_eq!(alternatives(&schemas["MonteCarloRun"]), alternatives(run_schema));
    assert_eq!(required_members(&schemas["MonteCarloRequest"]), ["run", "seeds", "rms_m"]);
    // What the study refuses in its run is absent from the run's schema.
    let study_run = object(&schemas["MonteCarloRun"]);
    for refused in ["misalignment", "convergence_check", "async"] {
        assert!(study_run["properties"].get(refused).is_none(), "MonteCarloRun.{refused}");
    }
    assert_eq!(study_run["additionalProperties"], false);

    let mut datum: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/cases/datum-skip.json")).unwrap(),
    )
    .unwrap();
    datum["spans"] = serde_json::json!(1);
    datum["history"] = serde_json::json!({ "points": 0 });

    // (pointer, the member's object schema) of every member the datum skip gives.
    let mut members = Vec::new();
    for (name, schema, base) in [
        ("", run_schema, &datum),
        ("/physical", physical_schema, &datum["physical"]),
        ("/physical/skip", skip_schema, &datum["physical"]["skip"]),
    ] {
        for member in base.as_object().unwrap().keys() {
            members.push((format!("{name}/{member}"), schema));
        }
    }
    let s = start(settings()).await;
    let answer = |body: serde_json::Value, route: &'static str| {
        let request = s.post_json(route, &body);
        async move {
            let response = request.send().await.unwrap();
            let status = response.status().as_u16();
            let problem: serde_json::Value = response.json().await.unwrap();
            let pointers: Vec<String> = problem["errors"]
                .as_array()
                .map(|e| e.iter().map(|e| e["pointer"].as_str().unwrap().to_string()).collect())
                .unwrap_or_default();
            (status, pointers)
        }
    };
    assert_eq!(answer(datum.clone(), "/v1/sustained-slamming").await.0, 200, "the datum skip itself");
    for (pointer, schema) in members {
        let (parent, member) = pointer.rsplit_once('/').unwrap();
        let mut body = datum.clone();
        body.pointer_mut(if parent.is_empty() { "" } else { parent })
            .unwrap()
            .as_object_mut()
            .unwrap()
            .remove(member);
        let pair = alternatives(schema).into_iter().find(|pair| pair.iter().any(|m| m == member));
        let expected: Vec<String> = match pair {
            Some(pair) => pair.iter().map(|m| format!("{parent}/{m}")).collect(),
            None if required_members(schema).iter().any(|m| m == member) => vec![pointer.clone()],
            None if pointer == "/physical/skip/bottom_plate_below_cg_m" => vec![pointer.clone()],
            None => Vec::new(),
        };
        let (status, pointers) = answer(body, "/v1/sustained-slamming").await;
        if expected.is_empty() {
            assert_eq!(status, 200, "{pointer} is optional in the schema: {pointers:?}");
        } else {
            assert_eq!(status, 422, "without {pointer}");
            assert!(pointers.iter().any(|p| expected.contains(p)), "without {pointer}: {pointers:?}");
        }
    }
    // The lever arm the schema leaves to the server: the corner model does without it.
    let mut corner = datum.clone();
    corner["model"] = serde_json::json!("corner");
    corner["physical"]["skip"].as_object_mut().unwrap().remove("bottom_plate_below_cg_m");
    assert_eq!(answer(corner.clone(), "/v1/sustained-slamming").await.0, 200, "the corner model without l_2");
    // The schema's bound on it (≥ 0) is the corner model's; the rigid skip's (> 0) is the
    // server's.
    assert_eq!(skip_schema["properties"]["bottom_plate_below_cg_m"]["minimum"], 0.0);
    corner["physical"]["skip"]["bottom_plate_below_cg_m"] = serde_json::json!(0.0);
    assert_eq!(answer(corner, "/v1/sustained-slamming").await.0, 200, "the corner model with l_2 = 0");
    let mut rigid = datum.clone();
    rigid["physical"]["skip"]["bottom_plate_below_cg_m"] = serde_json::json!(0.0);
    let pointer = "/physical/skip/bottom_plate_below_cg_m".to_string();
    assert_eq!(
        answer(rigid, "/v1/sustained-slamming").await,
        (422, vec![pointer]),
        "the rigid skip with l_2 = 0"
    );

    let mut run = datum.clone();
    run.as_object_mut().unwrap().remove("history");
    let study = serde_json::json!({ "run": run, "seeds": 2, "rms_m": 0.001 });
    assert_eq!(answer(study.clone(), "/v1/studies/sustained-monte-carlo").await.0, 200, "the study itself");
    for member in ["run", "seeds", "rms_m"] {
        let mut body = study.clone();
        body.as_object_mut().unwrap().remove(member);
        let (status, pointers) = answer(body, "/v1/studies/sustained-monte-carlo").await;
        assert_eq!(
            (status, pointers.contains(&format!("/{member}"))),
            (422, true),
            "without {member}: {pointers:?}"
        );
    }
    s.stop().await.unwrap();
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
