//! Sustained-slamming requests: every bad field answered with its pointer and allowed range,
//! stable ids, the misalignment generator's reproducibility, bounds named, cancellation, and
//! the command line's exit codes.

mod sustained_support;

use serde_json::json;
use shaftslam::sustained::{simulate, SustainedError, SustainedLimits, SustainedRequest};
use sustained_support::{datum_json, normalised};

fn problems(document: serde_json::Value) -> Vec<shaftslam::case::FieldError> {
    let request: SustainedRequest = serde_json::from_value(document).expect("parses");
    request.normalise(&SustainedLimits::default()).expect_err("invalid")
}

#[test]
fn every_bad_field_is_reported_with_its_range() {
    let mut document = datum_json("rigid_skip", 0.3, 0.01, 100.0);
    document["physical"]["clearance_a_m"] = (-0.01).into();
    document["physical"]["skip"]["mass_kg"] = 0.0.into();
    document["physical"]["skip"]["bottom_plate_below_cg_m"] = 0.0.into();
    document["spans"] = 5000.0.into();
    document["contact_damping_ratio"] = (-1.0).into();
    document["misalignment"] = json!({ "rms_m": 0.002 });
    let errors = problems(document);
    let expect = |pointer: &str, allowed_contains: &str| {
        let e = errors
            .iter()
            .find(|e| e.pointer == pointer)
            .unwrap_or_else(|| panic!("no error at {pointer}: {errors:#?}"));
        assert!(e.allowed.contains(allowed_contains), "{pointer}: allowed {:?}", e.allowed);
    };
    expect("/physical/clearance_a_m", "0 < clearance_a_m");
    expect("/physical/skip/mass_kg", "> 0");
    expect("/physical/skip/bottom_plate_below_cg_m", "> 0");
    expect("/spans", "1000");
    expect("/contact_damping_ratio", "0 ≤");
    expect("/misalignment/seed", "integer");
    assert_eq!(errors.len(), 6, "{errors:#?}");
    let clearance = errors.iter().find(|e| e.pointer == "/physical/clearance_a_m").unwrap();
    assert_eq!(clearance.value, json!(-0.01));

    // Values no skip has, which used to be answered 200 with meaningless forces (1e20 m/s
    // gave 4e25 N) or, for a free play of 1e16 m, a contact of no force at all.
    let mut document = datum_json("rigid_skip", 0.3, 0.01, 10.0);
    document["physical"]["clearance_b_m"] = 1e16.into();
    document["physical"]["impact_velocity_m_s"] = 1e20.into();
    document["initial"] = json!({ "bottom_plate_velocity_m_s": -1e20 });
    let errors = problems(document);
    let expect = |pointer: &str, allowed: &str| {
        let e =
            errors.iter().find(|e| e.pointer == pointer).unwrap_or_else(|| panic!("{pointer}: {errors:#?}"));
        assert_eq!(e.allowed, allowed, "{pointer}");
    };
    expect("/physical/clearance_b_m", "0 < clearance_b_m ≤ 1000");
    expect("/physical/impact_velocity_m_s", "0 < impact_velocity_m_s ≤ 100");
    expect("/initial/bottom_plate_velocity_m_s", "−100 ≤ bottom_plate_velocity_m_s ≤ 100");
    assert_eq!(errors.len(), 3, "{errors:#?}");
}

#[test]
fn tables_of_the_wrong_length_say_how_many_are_needed() {
    let mut document = datum_json("rigid_skip", 0.0, 0.01, 10.0);
    document["misalignment"] = json!({ "a_m": [0.0, 0.001], "b_m": [0.0, 0.001, f64::MAX] });
    let errors = problems(document);
    // Levels −2 (below the bottom plate at the start) to 11 (above the top plate after 10 spans).
    let a = errors.iter().find(|e| e.pointer == "/misalignment/a_m").expect("a_m's length");
    assert!(a.allowed.contains("exactly 14 entries"), "{}", a.allowed);
    assert!(a.allowed.contains("levels -2 to 11"), "{}", a.allowed);
    assert!(errors.iter().any(|e| e.pointer == "/misalignment/b_m/2"), "{errors:#?}");
}

#[test]
fn non_finite_and_missing_values_are_named() {
    let mut document = datum_json("corner", 0.3, 0.01, 10.0);
    // JSON has no NaN: a missing value and an out-of-domain load instead, and the model's
    // domain reached through the reduction (p ≥ 1: buckled).
    document["physical"].as_object_mut().unwrap().remove("hoisting_speed_m_s");
    document["physical"]["axial_load_ratio"] = 1.0.into();
    document["initial"] = json!({ "bottom_plate_offset_m": 0.0 });
    let errors = problems(document);
    assert!(errors.iter().any(|e| e.pointer == "/physical/hoisting_speed_m_s" && e.message == "required"));
    assert!(errors.iter().any(|e| e.pointer == "/physical/axial_load_ratio" && e.allowed.contains("< 1")));
    assert!(errors.iter().any(|e| e.pointer == "/initial"), "the corner has no bottom plate: {errors:#?}");
}

#[test]
fn unknown_fields_are_rejected() {
    let mut document = datum_json("rigid_skip", 0.3, 0.01, 10.0);
    document["physical"]["clearance_m"] = 0.01.into();
    let parsed: Result<SustainedRequest, _> = serde_json::from_value(document);
    assert!(parsed.unwrap_err().to_string().contains("clearance_m"));
}

#[test]
fn ids_are_stable_and_distinguish_requests() {
    let a = normalised(datum_json("rigid_skip", 0.3, 0.01, 10.0));
    let b = normalised(datum_json("rigid_skip", 0.3, 0.01, 10.0));
    assert_eq!(a.id(), b.id());
    assert_eq!(a.id().len(), 64);
    // Defaults written out give the same normalised request.
    let mut explicit = datum_json("rigid_skip", 0.3, 0.01, 10.0);
    explicit["contact_damping_ratio"] = 0.0.into();
    explicit["initial"] = json!({ "bottom_plate_offset_m": 0.0, "bottom_plate_velocity_m_s": 0.0 });
    assert_eq!(normalised(explicit).id(), a.id());
    // −0 is 0 (the same run; the ids hash bits): offsets, velocities, damping, table entries.
    let mut negative_zeros = datum_json("rigid_skip", 0.3, 0.01, 10.0);
    negative_zeros["contact_damping_ratio"] = json!(-0.0);
    negative_zeros["initial"] = json!({ "bottom_plate_offset_m": -0.0, "bottom_plate_velocity_m_s": -0.0 });
    assert!(negative_zeros.to_string().contains("-0.0"), "the document carries −0: {negative_zeros}");
    assert_eq!(normalised(negative_zeros).id(), a.id());
    // An RMS of 0 is straight guides, whatever its seed.
    for seed in [1, 2] {
        let mut unmisaligned = datum_json("rigid_skip", 0.3, 0.01, 10.0);
        unmisaligned["misalignment"] = json!({ "rms_m": 0.0, "seed": seed });
        assert_eq!(normalised(unmisaligned).id(), a.id(), "seed {seed}");
    }
    for changed in [datum_json("corner", 0.3, 0.01, 10.0), datum_json("rigid_skip", 0.3, 0.011, 10.0)] {
        assert_ne!(normalised(changed).id(), a.id());
    }
    let mut seeded = datum_json("rigid_skip", 0.3, 0.01, 10.0);
    seeded["misalignment"] = json!({ "rms_m": 0.002, "seed": 1 });
    let mut other_seed = seeded.clone();
    other_seed["misalignment"]["seed"] = 2.into();
    assert_ne!(normalised(seeded).id(), normalised(other_seed).id());
    assert!(a.cost().expected_force_solves > 0.0);
    assert_eq!(a.cost().plates, 2);
}

#[test]
fn a_hoisting_time_is_the_run_of_that_distance() {
    // sustained.md §3: "Run for a given hoisting distance (spans) or time".
    let mut by_time = datum_json("rigid_skip", 0.3, 0.01, 10.0);
    by_time.as_object_mut().unwrap().remove("spans");
    let duration = 2.5;
    by_time["duration_s"] = duration.into();
    let (speed, span) = (by_time["physical"]["hoisting_speed_m_s"].as_f64().unwrap(), 6.1);
    assert_eq!(by_time["physical"]["span_m"].as_f64(), Some(span));
    let by_distance = datum_json("rigid_skip", 0.3, 0.01, duration * speed / span);
    let (time_run, distance_run) = (normalised(by_time.clone()), normalised(by_distance));
    assert_eq!(time_run.id(), distance_run.id(), "the same run, the same id");
    let (a, b) = (simulate(&time_run, &|_| true).unwrap(), simulate(&distance_run, &|_| true).unwrap());
    assert_eq!(serde_json::to_value(&a).unwrap(), serde_json::to_value(&b).unwrap());
    assert!(a.contacts.start_height_m.iter().all(|&h| h <= duration * speed), "contacts start within v_s·t");
    // A time that is a whole number of spans is that number's run, whatever the rounding of
    // `t·v_s/l` (5 · 6.1 / 15.24 · 15.24 / 6.1 is 5.000000000000001 in floating point).
    let mut five_spans_of_time = by_time.clone();
    five_spans_of_time["duration_s"] = (5.0 * span / speed).into();
    assert_eq!(
        normalised(five_spans_of_time).id(),
        normalised(datum_json("rigid_skip", 0.3, 0.01, 5.0)).id()
    );

    // Both, neither, or a time beyond max_spans at this speed: the field and its range.
    let mut both = by_time.clone();
    both["spans"] = 10.0.into();
    let errors = problems(both);
    assert!(
        errors.iter().any(|e| e.pointer == "/duration_s" && e.allowed.contains("exactly one")),
        "{errors:#?}"
    );
    let mut neither = by_time.clone();
    neither.as_object_mut().unwrap().remove("duration_s");
    let errors = problems(neither);
    assert!(errors.iter().any(|e| e.pointer == "/spans" && e.allowed.contains("duration_s")), "{errors:#?}");
    let mut too_long = by_time.clone();
    too_long["duration_s"] = 1e4.into();
    let errors = problems(too_long);
    let error = errors.iter().find(|e| e.pointer == "/duration_s").expect("an error at /duration_s");
    assert!(error.allowed.contains("1000 spans") && error.allowed.contains("400.26"), "{}", error.allowed);
    let mut negative = by_time;
    negative["duration_s"] = (-1.0).into();
    assert!(problems(negative).iter().any(|e| e.pointer == "/duration_s"));
}

#[test]
fn the_same_seed_gives_the_same_shaft_whatever_the_run_length() {
    use shaftslam::sustained::shaft::generated_offsets;
    let (a_long, b_long) = generated_offsets(0.002, 7, -2, 200);
    let (a_short, b_short) = generated_offsets(0.002, 7, 0, 20);
    assert_eq!(&a_long[2..23], &a_short[..]);
    assert_eq!(&b_long[2..23], &b_short[..]);
    let (a_other, _) = generated_offsets(0.002, 8, 0, 20);
    assert_ne!(a_other, a_short);
    // The sample RMS over 203 levels and two guides is near the asked 2 mm.
    let all: Vec<f64> = a_long.iter().chain(&b_long).copied().collect();
    let rms = (all.iter().map(|e| e * e).sum::<f64>() / all.len() as f64).sqrt();
    assert!((rms / 0.002 - 1.0).abs() < 0.15, "sample RMS {rms}");
}

#[test]
fn a_run_beyond_its_bounds_is_an_error_naming_the_bound() {
    let case = normalised(datum_json("rigid_skip", 0.3, 0.01, 50.0));
    let mut small = case.clone();
    small.settings.max_contacts = 10;
    match simulate(&small, &|_| true) {
        Err(e @ SustainedError::TooManyContacts { max_contacts: 10, .. }) => {
            assert!(e.to_string().contains("max_contacts"))
        }
        other => panic!("{other:?}"),
    }
    let mut small = case.clone();
    small.settings.max_steps = 100;
    match simulate(&small, &|_| true) {
        Err(e @ SustainedError::TooManySteps { max_steps: 100, .. }) => {
            assert!(e.to_string().contains("max_steps"))
        }
        other => panic!("{other:?}"),
    }
    let mut short = case.clone();
    short.settings.max_contact_spans = 0.01;
    assert!(matches!(simulate(&short, &|_| true), Err(SustainedError::ContactDidNotEnd { .. })));
}

#[test]
fn a_cancelled_run_stops_and_progress_rises_to_one() {
    let case = normalised(datum_json("corner", 0.3, 0.01, 20.0));
    let seen = std::cell::RefCell::new(Vec::new());
    simulate(&case, &|f| {
        seen.borrow_mut().push(f);
        true
    })
    .unwrap();
    let seen = seen.into_inner();
    assert!(seen.windows(2).all(|w| w[0] <= w[1]), "progress never goes back");
    assert_eq!(*seen.last().unwrap(), 1.0);
    let calls = std::cell::Cell::new(0);
    let cancelled = simulate(&case, &|_| {
        calls.set(calls.get() + 1);
        calls.get() < 5
    });
    assert_eq!(cancelled, Err(SustainedError::Cancelled));
}

#[test]
fn plates_closer_than_a_span_on_one_guide_are_an_error_not_a_number() {
    // Plates 1 m apart on 6.1 m spans: both plates end up on the same span of one guide.
    let mut document = datum_json("rigid_skip", 0.0, 0.01, 20.0);
    document["physical"]["skip"]["top_plate_above_cg_m"] = 0.5.into();
    document["physical"]["skip"]["bottom_plate_below_cg_m"] = 0.5.into();
    let case = normalised(document);
    assert!(case.warnings.iter().any(|w| w.contains("same span")));
    match simulate(&case, &|_| true) {
        Err(e @ SustainedError::TwoPlatesOnOneSpan { .. }) => {
            assert!(e.to_string().contains("single-load law"))
        }
        other => panic!("expected the same-span error, got {other:?}"),
    }
}

/// A misaligned guide B 25 mm towards the skip at the first two levels, against 10 mm of free
/// play a side: the top plate, touching A at the start, is 5 mm inside B. Engine 0.8.1 checked
/// the bottom plate's start alone and ran such a case with the top plate inside B and no
/// force on it (found by a review). Both models, and the check a Monte Carlo study makes of
/// every seed before it runs (`check_start`), refuse it naming the plate and the guide.
/// Guides whose offsets close the free play at a level the plates reach later in the run (the
/// faces would cross there: no plate passes between them) are refused before the run, at
/// that level's entry of the table; narrowed but open, the run goes through.
#[test]
fn guides_that_close_the_free_play_along_the_run_are_an_error() {
    // (The rigid skip's table starts two levels lower, at its bottom plate's.)
    for (model, levels, level_0) in [("rigid_skip", 14, 2), ("corner", 12, 0)] {
        let shaft = |b_m_at_level_6: f64| {
            let mut document = datum_json(model, 0.0, 0.01, 10.0);
            let mut b_m = vec![0.0; levels];
            b_m[level_0 + 6] = b_m_at_level_6;
            document["misalignment"] = json!({ "a_m": vec![0.0; levels], "b_m": b_m });
            document
        };
        // 20 mm of free play, guide B 21 mm towards A at level 6.
        let closed = normalised(shaft(0.021));
        let refused = |e: &SustainedError| {
            matches!(e, SustainedError::FreePlayClosed { level: 6, free_play_m }
                if (free_play_m + 0.001).abs() < 1e-12)
        };
        let checked = shaftslam::sustained::run::check_start(&closed).unwrap_err();
        assert!(refused(&checked), "{model}: {checked:?}");
        let ran = simulate(&closed, &|_| true).unwrap_err();
        assert!(refused(&ran), "{model}: {ran:?}");
        assert!(ran.is_model_limit());
        let request: SustainedRequest = serde_json::from_value(shaft(0.021)).unwrap();
        let errors = shaftslam::sustained::normalise(&request, &SustainedLimits::default()).unwrap_err();
        assert_eq!(errors.len(), 1, "{model}: {errors:?}");
        assert_eq!(errors[0].pointer, format!("/misalignment/b_m/{}", level_0 + 6), "{model}");
        assert_eq!(errors[0].value, json!(0.021), "{model}");
        assert!(errors[0].message.contains("close the free play at bunton level 6"), "{errors:?}");
        // Narrowed to 5 mm there, the run passes it.
        let narrowed = normalised(shaft(0.015));
        let result = simulate(&narrowed, &|_| true).unwrap();
        assert!(result.summary.contacts > 0, "{model}");
    }
}

#[test]
fn a_top_plate_that_would_start_inside_the_opposite_guide_is_an_error() {
    // (The rigid skip's table starts two levels lower, at its bottom plate's.)
    for (model, levels, level_0) in [("rigid_skip", 14, 2), ("corner", 12, 0)] {
        let mut document = datum_json(model, 0.0, 0.01, 10.0);
        let mut b_m = vec![0.0; levels];
        b_m[level_0] = 0.025;
        b_m[level_0 + 1] = 0.025;
        document["misalignment"] = json!({ "a_m": vec![0.0; levels], "b_m": b_m });
        let case = normalised(document.clone());
        let refused = |e: &SustainedError| {
            matches!(e, SustainedError::StartsInContact { plate, guide, penetration_m }
                if plate == "top" && guide == "B" && (penetration_m - 0.005).abs() < 1e-12)
        };
        let checked = shaftslam::sustained::run::check_start(&case).unwrap_err();
        assert!(refused(&checked), "{model}: {checked:?}");
        let ran = simulate(&case, &|_| true).unwrap_err();
        assert!(refused(&ran), "{model}: {ran:?}");
        assert!(ran.to_string().starts_with("the top plate starts"), "{ran}");
        // A request's normalisation through the library's entry point names the table of the
        // guide the plate would be inside.
        let request: SustainedRequest = serde_json::from_value(document).unwrap();
        let errors = shaftslam::sustained::normalise(&request, &SustainedLimits::default()).unwrap_err();
        assert_eq!(errors.len(), 1, "{model}: {errors:?}");
        assert_eq!(errors[0].pointer, "/misalignment/b_m", "{model}: {errors:?}");
        assert!(errors[0].message.starts_with("the top plate starts"), "{model}: {errors:?}");
    }
}

#[test]
fn the_command_line_prints_the_result_or_the_fields_with_exit_codes() {
    let binary = env!("CARGO_BIN_EXE_shaftslam");
    let directory = std::env::temp_dir().join(format!("shaftslam-sustained-{}", std::process::id()));
    std::fs::create_dir_all(&directory).unwrap();
    let write = |name: &str, document: &serde_json::Value| {
        let path = directory.join(name);
        std::fs::write(&path, document.to_string()).unwrap();
        path
    };
    let good = write("good.json", &datum_json("corner", 0.3, 0.01, 2.0));
    let out = std::process::Command::new(binary).arg("sustained").arg(&good).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let result: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(result["contacts"]["guide"].as_array().unwrap().len() >= 2);
    let mut bad = datum_json("corner", 0.3, 0.01, 2.0);
    bad["physical"]["clearance_b_m"] = 0.0.into();
    let bad = write("bad.json", &bad);
    let out = std::process::Command::new(binary).arg("sustained").arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/physical/clearance_b_m"));
    let mut bounded = datum_json("corner", 0.3, 0.01, 2.0);
    bounded["solver"] = json!({ "max_spans": 0.001 });
    let bounded = write("bounded.json", &bounded);
    let out = std::process::Command::new(binary).arg("sustained").arg(&bounded).output().unwrap();
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stderr).contains("solver.max_spans"));
    // A reader that stops early (`| head`): a quiet success, not a panic. The result of a long
    // run (~2 MB of history) outgrows the pipe's buffer, so the write meets the closed end.
    let mut long = datum_json("rigid_skip", 0.0, 0.01, 100.0);
    long["history"] = json!({ "points": 10000 });
    let long = write("long.json", &long);
    let mut child = std::process::Command::new(binary)
        .arg("sustained")
        .arg(&long)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{:?}: {}", out.status, String::from_utf8_lossy(&out.stderr));
    assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"));
    // And `--help` is help, not a file name.
    let out = std::process::Command::new(binary).args(["sustained", "--help"]).output().unwrap();
    assert!(out.status.success() && String::from_utf8_lossy(&out.stdout).contains("usage: shaftslam"));
    let datum = concat!(env!("CARGO_MANIFEST_DIR"), "/cases/datum-skip.json");
    let request: SustainedRequest = serde_json::from_str(&std::fs::read_to_string(datum).unwrap()).unwrap();
    assert!(request.normalise(&SustainedLimits::default()).is_ok(), "cases/datum-skip.json is valid");
    std::fs::remove_dir_all(&directory).ok();
}

#[test]
fn odd_but_valid_inputs_give_a_finite_result_or_a_named_error() {
    let variants: Vec<(&str, serde_json::Value)> = vec![
        ("tiny clearance", json!({ "physical": { "clearance_a_m": 1e-6, "clearance_b_m": 1e-6 } })),
        (
            "exact guide, linear model",
            json!({ "solver": { "fourier_terms": "exact" }, "guide_model": "linear" }),
        ),
        ("near buckling", json!({ "physical": { "axial_load_ratio": 0.97 } })),
        ("heavy damping", json!({ "contact_damping_ratio": 10.0 })),
        ("misalignment larger than the free play", json!({ "misalignment": { "rms_m": 0.05, "seed": 5 } })),
        ("impact at a bunton", json!({ "physical": { "impact_position": 0.0 } })),
        ("many Fourier terms", json!({ "solver": { "fourier_terms": 200 } })),
        ("fast impact", json!({ "physical": { "impact_velocity_m_s": 20.0 } })),
        (
            "first impact on B, tension",
            json!({ "first_impact_guide": "B", "physical": { "axial_load_ratio": -2.0 } }),
        ),
    ];
    for model in ["corner", "rigid_skip"] {
        for (name, patch) in &variants {
            let mut document = datum_json(model, 0.3, 0.01, 5.0);
            document["history"] = json!({ "points": 50 });
            merge(&mut document, patch);
            let mut case = normalised(document);
            case.settings.max_steps = 200_000;
            match simulate(&case, &|_| true) {
                Ok(result) => {
                    let text = serde_json::to_string(&result).unwrap();
                    assert!(!text.contains("NaN") && !text.contains("null,"), "{model} {name}");
                    assert!(result.summary.contacts >= 1, "{model} {name}");
                    println!(
                        "{model} {name}: {} contacts, {}",
                        result.summary.contacts, result.regime.classification
                    );
                }
                Err(e) => {
                    println!("{model} {name}: {e}");
                    assert!(!e.to_string().is_empty(), "{model} {name}: {e}")
                }
            }
        }
    }
}

fn merge(target: &mut serde_json::Value, patch: &serde_json::Value) {
    match (target, patch) {
        (serde_json::Value::Object(t), serde_json::Value::Object(p)) => {
            for (k, v) in p {
                merge(t.entry(k.clone()).or_insert(serde_json::Value::Null), v);
            }
        }
        (t, p) => *t = p.clone(),
    }
}

#[test]
fn a_runs_step_and_contact_bounds_follow_its_length() {
    // A skip of almost no effective mass (plates a thousand kilometres from its centre of
    // gravity) is valid but needs millions of steps per span. Its bound is 20 000 steps per
    // span asked for, so 5 spans fail after 100 000 steps (a tenth of a second), naming the
    // bound; the total of 10 000 000 would have taken ~15 s.
    let mut document = datum_json("rigid_skip", 0.0, 0.01, 5.0);
    document["physical"]["skip"]["top_plate_above_cg_m"] = 1e6.into();
    document["physical"]["skip"]["bottom_plate_below_cg_m"] = 1e6.into();
    let case = normalised(document);
    assert_eq!((case.settings.max_steps, case.settings.max_contacts), (100_000, 5_000));
    match simulate(&case, &|_| true) {
        Err(e @ SustainedError::TooManySteps { max_steps: 100_000, .. }) => {
            assert!(e.to_string().contains("max_steps_per_span"), "{e}")
        }
        other => panic!("expected the step bound, got {other:?}"),
    }
    // The totals still cap a long run.
    let long = normalised(datum_json("rigid_skip", 0.0, 0.01, 1000.0));
    assert_eq!((long.settings.max_steps, long.settings.max_contacts), (10_000_000, 200_000));
}

/// A derived parameter out of the model's domain is answered at the input it follows, with the
/// value given there and that input's own range in its unit (the other inputs as given) — not
/// the dimensionless value under the input's name.
#[test]
fn a_derived_parameter_out_of_domain_names_the_input_its_value_and_its_range() {
    let mut document = datum_json("rigid_skip", 0.0, 0.01, 10.0);
    document["physical"]["bunton_stiffness_n_per_m"] = 1e15.into();
    let errors = problems(document);
    let bunton = errors.iter().find(|e| e.pointer == "/physical/bunton_stiffness_n_per_m").expect("blamed");
    assert_eq!(bunton.value, json!(1e15), "the value sent, not r");
    // r = k_b/k_g ≤ 1e6 with the datum's k_g = 427 000 N/m: k_b ≤ 4.27e11 N/m.
    assert!(
        bunton
            .allowed
            .starts_with("0.427 ≤ bunton_stiffness_n_per_m ≤ 4.27e11 N/m with the other inputs as given"),
        "{}",
        bunton.allowed
    );
    assert!(bunton.message.contains("r = 2.34192e9"), "{}", bunton.message);

    // k̄ = EA/(k_a·l) falls as k_a grows: a lower bound only.
    let mut document = datum_json("rigid_skip", 0.0, 0.01, 10.0);
    document["physical"]["axial_spring_stiffness_n_per_m"] = 1e-9.into();
    let errors = problems(document);
    let spring =
        errors.iter().find(|e| e.pointer == "/physical/axial_spring_stiffness_n_per_m").expect("blamed");
    assert!(spring.allowed.starts_with("axial_spring_stiffness_n_per_m ≥ "), "{}", spring.allowed);

    // A span of a micrometre makes V̄s and Ẏ0 huge: their inputs' ranges, and what else they
    // depend on (the span among them), are named.
    let mut document = datum_json("rigid_skip", 0.0, 0.01, 10.0);
    document["physical"]["span_m"] = 1e-6.into();
    let errors = problems(document);
    let speed = errors.iter().find(|e| e.pointer == "/physical/hoisting_speed_m_s").expect("blamed");
    assert_eq!(speed.value, json!(15.24));
    assert!(speed.allowed.starts_with("hoisting_speed_m_s ≤ "), "{}", speed.allowed);
    assert!(speed.allowed.contains("the span"), "{}", speed.allowed);
}

/// Plates closer together than a span can load one span of a guide at once, which the
/// single-load law does not describe: the run says the model does not apply (not that a bound
/// of its work was met) and names the geometry.
#[test]
fn two_plates_on_one_span_are_a_limit_of_the_model() {
    let mut document = datum_json("rigid_skip", 0.0, 0.01, 20.0);
    document["physical"]["skip"]["top_plate_above_cg_m"] = 2.5.into();
    document["physical"]["skip"]["bottom_plate_below_cg_m"] = 2.5.into();
    let case = normalised(document);
    assert!(case.warnings.iter().any(|w| w.contains("less than a span")), "{:?}", case.warnings);
    let error = simulate(&case, &|_| true).expect_err("both plates on one span");
    assert!(matches!(error, SustainedError::TwoPlatesOnOneSpan { .. }), "{error}");
    assert!(error.is_model_limit());
    assert!(error.to_string().contains("top_plate_above_cg_m + bottom_plate_below_cg_m"), "{error}");
    assert!(!SustainedError::TooManySteps { max_steps: 1, height_m: 0.0 }.is_model_limit());
}
