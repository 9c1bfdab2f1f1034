//! Sustained-slamming benchmarks: the datum skip of sustained.md §6 (rigid skip, p = 0,
//! c = 10 mm, 100 spans, no misalignment) and one corner run of the same length.
//!
//! Run with `cargo bench --bench sustained`; figures and the command are recorded in the
//! "Sustained slamming" section of BENCHMARKS.md.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use shaftslam::sustained::{simulate, NormalisedSustained, SustainedLimits, SustainedRequest};

fn datum(model: &str) -> NormalisedSustained {
    let mut document: serde_json::Value =
        serde_json::from_str(include_str!("../cases/datum-skip.json")).expect("the datum skip parses");
    document["model"] = model.into();
    document["history"] = serde_json::json!({ "points": 0 });
    let request: SustainedRequest = serde_json::from_value(document).expect("a request");
    request.normalise(&SustainedLimits::default()).expect("valid")
}

fn sustained(c: &mut Criterion) {
    let mut group = c.benchmark_group("datum skip 100 spans");
    group.sample_size(20);
    for model in ["rigid_skip", "corner"] {
        let case = datum(model);
        group.bench_function(model, |b| b.iter(|| simulate(black_box(&case), &|_| true).unwrap().summary));
    }
    group.finish();
}

criterion_group!(benches, sustained);
criterion_main!(benches);
