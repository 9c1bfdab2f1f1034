use shaftslam::engine::{simulate_event, Parameters, Settings};
fn main() {
    let parameters = Parameters { r: 61.662763466, k_bar: Some(4.812123375), p: 0.5, v_bar: 0.318737819, xi0: 0.5, y_dot0: 3.410070497 };
    let e = simulate_event(&parameters, &Settings::default()).unwrap();
    #[cfg(debug_count)]
    println!("solves {} evals {} integ {:?}", shaftslam::engine::force::SOLVES.load(std::sync::atomic::Ordering::Relaxed), shaftslam::engine::force::EVALS.load(std::sync::atomic::Ordering::Relaxed), e.effort);
}
