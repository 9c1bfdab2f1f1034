//! Whether a Taylor step's coefficients, summed otherwise than as a power series, would bear
//! longer steps: the measuring tool behind the twenty-second session's entry in BENCHMARKS.md
//! ("Sustained slamming"). `cargo run --release --example series_summation`.
//!
//! The sustained run's Taylor steps are bounded by the path's radius of convergence, shortest
//! near a bunton, where the total compliance `c_b + g` has zeros ~0.035 of a span off the real
//! axis (`sustained::taylor`). Two ways of using the same coefficients `c_0..c_14` past that
//! disk are measured here:
//!
//! 1. **A model of the bunton**: `C(τ)·y'' = −y` with `C = c_b + a·τ²` (the stiffness peak of a
//!    bunton at `τ = 0`, its singularities at `±i·d`, `d = 0.11` as the datum skip's in `τ`),
//!    whose coefficients follow from a recurrence and whose sums far inside the disk are exact.
//!    At each start `τ0` it prints the longest step at tolerance 1e-8 by the engine's rule (the
//!    last two terms, safety 0.8) for the power series, for the Padé approximant [10/2] (its
//!    error estimated from the next two terms of `Q·y − P`, the same rule), and the errors of
//!    each at its step; then the power series against its conformal re-expansion (the slit map
//!    `w = 2σ/(1 − σ²)`, which keeps the two singularities on the unit circle) at equal steps.
//! 2. **The datum skip itself**: every Taylor segment of the 100-span run, its plates' own
//!    coefficients (scaled to the step), and the step the Padé [10/2] rule would take against
//!    the step the run took (the ratio of their velocity bounds, which bind: `14·c·h^13`).

use shaftslam::sustained::{run::run, SustainedLimits, SustainedRequest};

/// Singularities' distance from the real axis, and the bunton's stiffness ratio `r`.
const D: f64 = 0.11;
const R: f64 = 61.663;
/// Coefficients of the model's path at `t0`, to order `n`.
fn model_coefficients(t0: f64, n: usize) -> Vec<f64> {
    let c0 = 1.0 / R;
    let a = c0 / (D * D);
    // C(t0 + s) = A0 + A1·s + A2·s².
    let c = [c0 + a * t0 * t0, 2.0 * a * t0, a];
    let mut y = vec![0.0; n + 1];
    y[0] = 1.0;
    y[1] = 0.3;
    // Order k of C·y'' + y = 0: A0·(k+2)(k+1)·y_{k+2} + A1·(k+1)k·y_{k+1} + A2·k(k−1)·y_k + y_k = 0.
    for k in 0..n - 1 {
        let kf = k as f64;
        let rest = y[k] + c[1] * (kf + 1.0) * kf * y[k + 1] + c[2] * kf * (kf - 1.0) * y[k];
        y[k + 2] = -rest / (c[0] * (kf + 2.0) * (kf + 1.0));
    }
    y
}

fn power_sum(c: &[f64], s: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &x| acc * s + x)
}

/// Padé [10/2] of `c_0..c_12`: the numerator, the denominator's `q1, q2`, and the next two terms
/// of `Q·y − P` (from `c_13`, `c_14`), the approximant's error estimate.
fn pade_10_2(c: &[f64]) -> (Vec<f64>, f64, f64, [f64; 2]) {
    let det = c[10] * c[10] - c[9] * c[11];
    let q1 = (-c[11] * c[10] + c[9] * c[12]) / det;
    let q2 = (-c[10] * c[12] + c[11] * c[11]) / det;
    let numerator = (0..=10)
        .map(|k| c[k] + if k >= 1 { q1 * c[k - 1] } else { 0.0 } + if k >= 2 { q2 * c[k - 2] } else { 0.0 })
        .collect();
    let next = [13, 14].map(|k| c[k] + q1 * c[k - 1] + q2 * c[k - 2]);
    (numerator, q1, q2, next)
}

/// The engine's rule: the longest `h` with both terms' `|t_k|·h^k ≤ tolerance`, times 0.8.
fn bound(terms: [(usize, f64); 2], tolerance: f64) -> f64 {
    0.8 * terms.iter().map(|&(k, t)| (tolerance / t.abs()).powf(1.0 / k as f64)).fold(f64::INFINITY, f64::min)
}

/// The power series re-expanded in `σ` by the slit map around singularities at `t = ±i·D`
/// (relative to the bunton; the start is at `t0`), summed at `h`.
fn conformal_sum(c: &[f64], t0: f64, h: f64) -> f64 {
    let n = 14;
    let w_of = |t: f64| t / D;
    let z_of = |w: f64| if w == 0.0 { 0.0 } else { ((1.0 + w * w).sqrt() - 1.0) / w };
    let z0 = z_of(w_of(t0));
    // z(σ) = (σ + z0)/(1 + z0·σ) as a series, then w = 2z/(1 − z²), then t − t0 = D·(w − w0).
    let mut z = vec![0.0; n + 1];
    z[0] = z0;
    for (m, zm) in z.iter_mut().enumerate().skip(1) {
        *zm = (1.0 - z0 * z0) * (-z0).powi(m as i32 - 1);
    }
    let multiply = |p: &[f64], q: &[f64]| {
        let mut out = vec![0.0; n + 1];
        for i in 0..=n {
            for j in 0..=n - i {
                out[i + j] += p[i] * q[j];
            }
        }
        out
    };
    let z2 = multiply(&z, &z);
    let denominator: Vec<f64> =
        z2.iter().enumerate().map(|(k, x)| if k == 0 { 1.0 - x } else { -x }).collect();
    let mut w = vec![0.0; n + 1];
    for k in 0..=n {
        let s: f64 = (1..=k).map(|j| denominator[j] * w[k - j]).sum();
        w[k] = (2.0 * z[k] - s) / denominator[0];
    }
    let mut u: Vec<f64> = w.iter().map(|x| D * x).collect();
    u[0] = 0.0;
    let mut b = vec![0.0; n + 1];
    let mut power = vec![0.0; n + 1];
    power[0] = 1.0;
    for ck in c.iter().take(15) {
        for m in 0..=n {
            b[m] += ck * power[m];
        }
        power = multiply(&power, &u);
    }
    let z_end = z_of(w_of(t0 + h));
    let sigma = (z_end - z0) / (1.0 - z0 * z_end);
    power_sum(&b, sigma)
}

fn model() {
    println!("model C·y'' = −y, singularities at ±{D} i; tolerance 1e-8");
    for t0 in [-0.3, -0.15, -0.05, 0.0, 0.05, 0.15, 0.3, 0.6] {
        let c = model_coefficients(t0, 120);
        let radius = (t0 * t0 + D * D).sqrt();
        let exact = |h: f64| power_sum(&c, h);
        let taylor = bound([(13, c[13]), (14, c[14])], 1e-8);
        let (numerator, q1, q2, next) = pade_10_2(&c);
        let pade = bound([(13, next[0]), (14, next[1])], 1e-8);
        let pade_at = |h: f64| power_sum(&numerator, h) / (1.0 + q1 * h + q2 * h * h);
        let taylor_error = (power_sum(&c[..15], taylor) - exact(taylor)).abs();
        let pade_error = (pade_at(pade) - exact(pade)).abs();
        // The conformal sum at the longer step.
        let conformal_error = (conformal_sum(&c, t0, pade) - exact(pade)).abs();
        let taylor_at_pade = (power_sum(&c[..15], pade) - exact(pade)).abs();
        // The longest step (within 0.9 of the radius, where the reference sums) at which the
        // conformal re-expansion errs no more than the power series at its own step.
        let mut conformal_step = taylor;
        let steps = 400;
        for i in 0..=steps {
            let h = taylor + (0.9 * radius - taylor) * i as f64 / steps as f64;
            if (conformal_sum(&c, t0, h) - exact(h)).abs() <= taylor_error.max(1e-14) {
                conformal_step = h;
            } else {
                break;
            }
        }
        println!(
            "t0 {t0:+.2} radius {radius:.3}: power series h {taylor:.4} (error {taylor_error:.1e}); \
             Padé [10/2] h {pade:.4} (error {pade_error:.1e}), {:.2}×; at that h the power series errs \
             {taylor_at_pade:.1e}, its conformal re-expansion {conformal_error:.1e}",
            pade / taylor
        );
        println!(
            "  the conformal re-expansion as accurate as the power series up to h {conformal_step:.4} ({:.2}×{})",
            conformal_step / taylor,
            if conformal_step >= 0.9 * radius * 0.999 { ", the reference's reach" } else { "" }
        );
    }
}

fn datum_skip() {
    let mut document: serde_json::Value =
        serde_json::from_str(include_str!("../cases/datum-skip.json")).expect("the datum skip parses");
    document["history"] = serde_json::json!({ "points": 0 });
    let request: SustainedRequest = serde_json::from_value(document).expect("a request");
    let case = request.normalise(&SustainedLimits::default()).expect("valid");
    let result = run(&case, &|_| true).expect("the datum skip runs");
    let mut ratios = Vec::new();
    let mut poles = 0;
    for segment in &result.segments {
        let Some(paths) = &segment.path else { continue };
        // Both plates' coefficients, scaled to the step (s = 1 at the step's end): the ratio
        // of the Padé rule's step to the run's, by the velocity bound `k·|t_k|·s^(k−1)`.
        let mut ratio = f64::INFINITY;
        for path in paths.iter() {
            if path.iter().skip(2).all(|&c| c == 0.0) {
                continue; // a plate with no coefficients of its own (none loaded)
            }
            let (_, q1, q2, next) = pade_10_2(path);
            let taylor = [(13, path[13]), (14, path[14])];
            let scale = |terms: [(usize, f64); 2]| {
                terms
                    .iter()
                    .map(|&(k, t)| (1.0 / (k as f64 * t.abs())).powf(1.0 / (k - 1) as f64))
                    .fold(f64::INFINITY, f64::min)
            };
            ratio = ratio.min(scale([(13, next[0]), (14, next[1])]) / scale(taylor));
            let s = ratio.min(4.0);
            if (0..=10).any(|i| {
                let x = s * i as f64 / 10.0;
                1.0 + q1 * x + q2 * x * x < 0.5
            }) {
                poles += 1;
            }
        }
        if ratio.is_finite() {
            ratios.push(ratio);
        }
    }
    ratios.sort_by(f64::total_cmp);
    let geometric_mean = (ratios.iter().map(|r| r.ln()).sum::<f64>() / ratios.len() as f64).exp();
    let shorter = ratios.iter().filter(|&&r| r < 1.0).count();
    println!(
        "datum skip, 100 spans: {} Taylor steps; Padé [10/2] step over the run's: geometric mean {geometric_mean:.3}, \
         median {:.3}, quartiles {:.3}–{:.3}; {shorter} steps shorter, {poles} with the denominator below 0.5 on its step",
        ratios.len(),
        ratios[ratios.len() / 2],
        ratios[ratios.len() / 4],
        ratios[3 * ratios.len() / 4],
    );
}

fn main() {
    model();
    datum_skip();
}
