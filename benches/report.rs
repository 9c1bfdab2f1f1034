//! Report rendering: the datum shaft's physical case (`cases/datum-shaft.json`, 200 history
//! points, ten plots) from its result document to the HTML string; the budget is 20 ms.
//!
//! Run with `cargo bench --bench report`; the figure and the command are in BENCHMARKS.md.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use shaftslam::case::{Case, Limits};

fn report(c: &mut Criterion) {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/cases/datum-shaft.json"))
        .expect("cases/datum-shaft.json");
    let case: Case = serde_json::from_str(&text).expect("the datum case parses");
    let normalised = case.normalise(&Limits::default()).expect("the datum case is valid");
    let mut result = shaftslam::result::simulate(&normalised).expect("the datum case simulates");
    result.inputs = Some(case);
    let json = serde_json::to_vec(&result).unwrap();
    let mut group = c.benchmark_group("report");
    group.bench_function("single event, datum shaft, 200 points (document → HTML)", |b| {
        b.iter(|| shaftslam::report::simulation(black_box(&result), "2026-01-01 00:00 UTC"))
    });
    group.bench_function("single event from cached JSON bytes (parse + HTML)", |b| {
        b.iter(|| {
            let r: shaftslam::SimulationResult = serde_json::from_slice(black_box(&json)).unwrap();
            shaftslam::report::simulation(&r, "2026-01-01 00:00 UTC")
        })
    });
    group.finish();
}

criterion_group!(benches, report);
criterion_main!(benches);
