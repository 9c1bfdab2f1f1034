//! Engine benchmarks (issue: the datum-shaft case of model.md §9 at p = 0.5, ξ0 = 0.5).
//!
//! Run with `cargo bench --bench engine`; figures and the command are recorded in
//! BENCHMARKS.md.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use shaftslam::engine::{simulate_event, GuideSeries, Method, Parameters, Settings};

/// The datum shaft (President Steyn no. 4) at p = 0.5, ξ0 = 0.5, reduced exactly.
fn datum() -> Parameters {
    Parameters {
        r: 61.662763466,
        k_bar: Some(4.812123375),
        p: 0.5,
        v_bar: 0.318737819,
        xi0: 0.5,
        y_dot0: 3.410070497,
    }
}

fn engine(c: &mut Criterion) {
    let parameters = datum();
    let mut group = c.benchmark_group("datum p=0.5 xi0=0.5 summary");
    group.bench_function("adaptive N=3 (default, converged)", |b| {
        let settings = Settings::default();
        b.iter(|| simulate_event(black_box(&parameters), black_box(&settings)).unwrap().summary)
    });
    group.bench_function("adaptive exact guide", |b| {
        let settings = Settings { series: GuideSeries::Exact, ..Settings::default() };
        b.iter(|| simulate_event(black_box(&parameters), black_box(&settings)).unwrap().summary)
    });
    group.bench_function("newmark dt=0.01 N=3 (thesis)", |b| {
        let settings = Settings { method: Method::Newmark { time_step: 0.01 }, ..Settings::default() };
        b.iter(|| simulate_event(black_box(&parameters), black_box(&settings)).unwrap().summary)
    });
    group.finish();

    let case: shaftslam::Case = serde_json::from_value(serde_json::json!({
        "dimensionless": {"r": 61.662763466, "k_bar": 4.812123375, "p": 0.5, "v_bar": 0.318737819, "xi0": 0.5, "y_dot0": 3.410070497},
        "history": {"points": 200}
    }))
    .unwrap();
    let normalised = case.normalise(&shaftslam::Limits::default()).unwrap();
    c.bench_function("document: datum with 200-point history", |b| {
        b.iter(|| shaftslam::simulate(black_box(&normalised)).unwrap())
    });
}

criterion_group!(benches, engine);
criterion_main!(benches);
