//! Study benchmarks through the library (request → normalise → run), on the rayon pool.
//!
//! * The datum-shaft impact sweep of the thesis: 4 p × 20 ξ0 = 80 events, N = 3, converged
//!   default integrator. Target ≤ 5 ms wall time.
//! * A parametric study of 20 skip masses × 4 p, each at its worst impact position for the
//!   bunton force (default search: 40-point scan, 3 refinements, tolerance 1e-4). Target
//!   ≤ 0.5 s. Also with both default targets (bunton force and rebound velocity).
//! * The datum sweep with every event looked up in an empty `EventCache` first: the cost of
//!   the service's lookups (hashing each event's single-case id) when nothing is cached.

use criterion::{criterion_group, criterion_main, Criterion};
use serde_json::{json, Value};
use shaftslam::engine::Summary;
use shaftslam::studies::{EventCache, Events, ImpactSweepRequest, ParametricRequest, Progress, StudyLimits};
use std::hint::black_box;
use std::time::Duration;

fn datum() -> Value {
    json!({"physical": {
        "effective_mass_kg": 6950.0, "span_m": 6.1, "youngs_modulus_pa": 2.0e11, "area_m2": 7.213e-3,
        "midspan_stiffness_n_per_m": 427e3, "bunton_stiffness_n_per_m": 26_330e3,
        "axial_spring_stiffness_n_per_m": 49_145e3, "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0
    }})
}

fn impact_sweep(c: &mut Criterion) {
    let request: ImpactSweepRequest = serde_json::from_value(json!({"base": datum()})).unwrap();
    let limits = StudyLimits::default();
    c.bench_function("datum impact sweep 4 p x 20 xi0 (80 events)", |b| {
        b.iter(|| black_box(request.normalise(&limits).unwrap().run().unwrap()))
    });
}

/// A cache that never holds anything.
struct Empty;

impl EventCache for Empty {
    fn summary(&self, case_id: &str) -> Option<Summary> {
        black_box(case_id);
        None
    }
}

fn impact_sweep_with_lookups(c: &mut Criterion) {
    let request: ImpactSweepRequest = serde_json::from_value(json!({"base": datum()})).unwrap();
    let limits = StudyLimits::default();
    c.bench_function("datum impact sweep, 80 misses of an empty event cache", |b| {
        b.iter(|| {
            let progress = Progress::new();
            let sweep = request.normalise(&limits).unwrap();
            black_box(sweep.run_using(Events::with_cache(&progress, &Empty)).unwrap())
        })
    });
}

fn parametric(c: &mut Criterion) {
    let limits = StudyLimits::default();
    let mut group = c.benchmark_group("parametric");
    group.sample_size(10).measurement_time(Duration::from_secs(10));
    for targets in [json!(["bunton_force"]), json!(["bunton_force", "rebound_velocity"])] {
        let request: ParametricRequest = serde_json::from_value(json!({
            "base": datum(), "parameter": "effective_mass_kg",
            "values": {"start": 3000.0, "stop": 12000.0, "points": 20}, "targets": targets
        }))
        .unwrap();
        let name = format!("20 masses x 4 p worst case, targets {targets}");
        group.bench_function(name, |b| {
            b.iter(|| black_box(request.normalise(&limits).unwrap().run().unwrap()))
        });
    }
    group.finish();
}

criterion_group!(benches, impact_sweep, impact_sweep_with_lookups, parametric);
criterion_main!(benches);
