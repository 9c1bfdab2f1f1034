//! Runs the datum benchmark event in a loop, for profilers (`perf record`, callgrind).
use shaftslam::engine::{simulate_event, Parameters, Settings};
fn main() {
    let parameters = Parameters {
        r: 61.662763466,
        k_bar: Some(4.812123375),
        p: 0.5,
        v_bar: 0.318737819,
        xi0: 0.5,
        y_dot0: 3.410070497,
    };
    let runs: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(20_000);
    let mut total = 0.0;
    for _ in 0..runs {
        total += simulate_event(std::hint::black_box(&parameters), &Settings::default())
            .unwrap()
            .summary
            .max_skip_force
            .value;
    }
    println!("{total}");
}
