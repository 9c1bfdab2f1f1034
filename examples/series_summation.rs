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
//! 3. **The same steps re-expanded by the slit map** around the nearest pair of the
//!    compliance's zeros (near the buntons below and above each loaded plate, at the step's
//!    start tension): the rule's step in `σ` against the power series' in `τ` at the step's own
//!    tolerance, split by the distance to a bunton, and the re-expansion's position at its step
//!    against the run's. `GUIDE_MODEL=linear` runs the datum skip without secondary stiffening.

use shaftslam::engine::compliance::{GuideSeries, Station};
use shaftslam::engine::force::ForceLaw;
use shaftslam::sustained::run::{run, Run};
use shaftslam::sustained::sides::FACES;
use shaftslam::sustained::{SustainedLimits, SustainedRequest};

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
    let map = SlitMap::new(-t0, D);
    power_sum(&map.reexpand(c), map.sigma(h))
}

/// The slit map for singularities at `x0 ± i·d` from a step's start (at 0): `w = (t − x0)/d =
/// 2z/(1 − z²)` takes the unit disk onto the plane less the two rays from the singularities
/// away from the real axis, and `z = (σ + z0)/(1 + z0·σ)` puts the start at `σ = 0`. A series
/// in `σ` converges up to the nearest singularity the rays do not cover.
struct SlitMap {
    x0: f64,
    d: f64,
    z0: f64,
    /// `t(σ)` to order 14 (`u[0] = 0`).
    u: Vec<f64>,
}

fn z_of(w: f64) -> f64 {
    if w == 0.0 {
        0.0
    } else {
        ((1.0 + w * w).sqrt() - 1.0) / w
    }
}

fn multiply(p: &[f64], q: &[f64]) -> Vec<f64> {
    let n = p.len() - 1;
    let mut out = vec![0.0; n + 1];
    for i in 0..=n {
        for j in 0..=n - i {
            out[i + j] += p[i] * q[j];
        }
    }
    out
}

impl SlitMap {
    fn new(x0: f64, d: f64) -> SlitMap {
        let n = 14;
        let w0 = -x0 / d;
        let z0 = z_of(w0);
        let mut z = vec![0.0; n + 1];
        z[0] = z0;
        for (m, zm) in z.iter_mut().enumerate().skip(1) {
            *zm = (1.0 - z0 * z0) * (-z0).powi(m as i32 - 1);
        }
        let z2 = multiply(&z, &z);
        let denominator: Vec<f64> =
            z2.iter().enumerate().map(|(k, x)| if k == 0 { 1.0 - x } else { -x }).collect();
        let mut w = vec![0.0; n + 1];
        for k in 0..=n {
            let s: f64 = (1..=k).map(|j| denominator[j] * w[k - j]).sum();
            w[k] = (2.0 * z[k] - s) / denominator[0];
        }
        let mut u: Vec<f64> = w.iter().map(|x| d * x).collect();
        u[0] = 0.0;
        SlitMap { x0, d, z0, u }
    }

    /// `b_m` of `Σ c_k·t^k = Σ b_m·σ^m`.
    fn reexpand(&self, c: &[f64]) -> Vec<f64> {
        let n = self.u.len() - 1;
        let mut b = vec![0.0; n + 1];
        let mut power = vec![0.0; n + 1];
        power[0] = 1.0;
        for ck in c.iter().take(n + 1) {
            for m in 0..=n {
                b[m] += ck * power[m];
            }
            power = multiply(&power, &self.u);
        }
        b
    }

    /// `σ` at `t` (exactly, not by the series).
    fn sigma(&self, t: f64) -> f64 {
        let z = z_of((t - self.x0) / self.d);
        (z - self.z0) / (1.0 - self.z0 * z)
    }

    /// `t` at `σ` (exactly).
    fn t(&self, sigma: f64) -> f64 {
        let z = (sigma + self.z0) / (1.0 + self.z0 * sigma);
        self.x0 + self.d * 2.0 * z / (1.0 - z * z)
    }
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

fn datum_skip_run() -> Run {
    let mut document: serde_json::Value =
        serde_json::from_str(include_str!("../cases/datum-skip.json")).expect("the datum skip parses");
    document["history"] = serde_json::json!({ "points": 0 });
    if let Ok(model) = std::env::var("GUIDE_MODEL") {
        document["guide_model"] = model.into();
    }
    let request: SustainedRequest = serde_json::from_value(document).expect("a request");
    let case = request.normalise(&SustainedLimits::default()).expect("valid");
    run(&case, &|_| true).expect("the datum skip runs")
}

fn datum_skip_pade(result: &Run) {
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

/// A complex number: the compliance's zeros.
#[derive(Clone, Copy, Debug)]
struct Complex {
    re: f64,
    im: f64,
}

impl Complex {
    fn add(self, o: Complex) -> Complex {
        Complex { re: self.re + o.re, im: self.im + o.im }
    }
    fn scale(self, x: f64) -> Complex {
        Complex { re: self.re * x, im: self.im * x }
    }
    fn mul(self, o: Complex) -> Complex {
        Complex { re: self.re * o.re - self.im * o.im, im: self.re * o.im + self.im * o.re }
    }
    fn div(self, o: Complex) -> Complex {
        let n = o.re * o.re + o.im * o.im;
        Complex { re: (self.re * o.re + self.im * o.im) / n, im: (self.im * o.re - self.re * o.im) / n }
    }
    fn sin(self) -> Complex {
        Complex { re: self.re.sin() * self.im.cosh(), im: self.re.cos() * self.im.sinh() }
    }
}

/// The zero of the total compliance `C(ξ) = (ξ² + (1 − ξ)²)/r + κ·Σ sin²(nπξ)/(n²·(n² − p + q))`
/// near `bunton` (0 or 1) with a positive imaginary part (its conjugate is the other), by
/// Newton's method from the quadratic's.
fn compliance_zero(law: &ForceLaw, q: f64, bunton: f64) -> Complex {
    let GuideSeries::Fourier(terms) = law.series else { panic!("a Fourier guide") };
    let kappa = 96.0 / std::f64::consts::PI.powi(4);
    let pi = std::f64::consts::PI;
    let value_and_slope = |xi: Complex| {
        let one_minus = Complex { re: 1.0 - xi.re, im: -xi.im };
        let mut value = xi.mul(xi).add(one_minus.mul(one_minus)).scale(1.0 / law.r);
        let mut slope = Complex { re: (4.0 * xi.re - 2.0) / law.r, im: 4.0 * xi.im / law.r };
        for n in 1..=terms {
            let nf = n as f64;
            let lambda = nf * nf - law.p + q;
            let sine = xi.scale(nf * pi).sin();
            value = value.add(sine.mul(sine).scale(kappa / (nf * nf * lambda)));
            slope = slope.add(xi.scale(2.0 * nf * pi).sin().scale(kappa * pi / (nf * lambda)));
        }
        (value, slope)
    };
    let mut xi = Complex { re: bunton, im: 0.035 };
    for _ in 0..50 {
        let (value, slope) = value_and_slope(xi);
        let step = value.div(slope);
        xi = Complex { re: xi.re - step.re, im: xi.im - step.im };
        if step.re.hypot(step.im) < 1e-15 {
            break;
        }
    }
    xi
}

/// Every Taylor step of the datum skip re-expanded by the slit map around the nearest
/// singularity pair of either plate's law (the compliance's zeros near the buntons below and
/// above each loaded plate, at the step's start tension), and the step the engine's rule
/// would then take against the power series' own, both at the step's own tolerance.
fn datum_skip_conformal(result: &Run) {
    let law = result.law;
    let v_bar = result.v_bar;
    let mut near = Vec::new();
    let mut far = Vec::new();
    let mut errors = [Vec::new(), Vec::new()];
    for (i, segment) in result.segments.iter().enumerate() {
        let Some(paths) = &segment.path else { continue };
        let tau0 = segment.tau[0];
        let h = segment.tau[1] - tau0;
        if h <= 0.0 {
            continue;
        }
        // The singularities, in τ relative to the step's start.
        let mut nearest: Option<(f64, f64)> = None;
        let mut bunton_distance = f64::INFINITY;
        for j in 0..result.plates {
            let Some(f) = (0..2).map(|g| 2 * j + g).find(|&f| segment.active[f]) else { continue };
            let xi_in_span = result.xi(j, tau0) - segment.span[j] as f64;
            bunton_distance = bunton_distance.min(xi_in_span.min(1.0 - xi_in_span));
            let k =
                result.kinematics(FACES[f], segment.y[0][j], segment.v[0][j], tau0, Some(segment.span[j]));
            let q = law.solve(&Station::new(k.xi_in_span), k.penetration, &mut 0.0).tension;
            for bunton in [0.0, 1.0] {
                let zero = compliance_zero(&law, q, bunton);
                let (x0, d) = ((zero.re - xi_in_span) / v_bar, zero.im.abs() / v_bar);
                if nearest.is_none_or(|(nx, nd)| x0.hypot(d) < nx.hypot(nd)) {
                    nearest = Some((x0, d));
                }
            }
        }
        let Some((x0, d)) = nearest else { continue };
        let map = SlitMap::new(x0, d);
        // Unscaled coefficients of each loaded plate, and the step's own tolerance: the size of
        // its last terms by the velocity rule `k·|c_k|·h^(k−1)` (which binds).
        let loaded: Vec<usize> =
            (0..result.plates).filter(|&j| segment.active[2 * j] || segment.active[2 * j + 1]).collect();
        let unscaled: Vec<Vec<f64>> = loaded
            .iter()
            .map(|&j| paths[j].iter().enumerate().map(|(k, &c)| c / h.powi(k as i32)).collect())
            .collect();
        let mut tolerance: f64 = 0.0;
        for c in &unscaled {
            for k in [13usize, 14] {
                tolerance = tolerance.max(k as f64 * c[k].abs() * h.powi(k as i32 - 1));
            }
        }
        let rule = |terms: &[Vec<f64>], rate: f64| {
            let mut bound = f64::INFINITY;
            for c in terms {
                for k in [13usize, 14] {
                    bound =
                        bound.min((tolerance * rate / (k as f64 * c[k].abs())).powf(1.0 / (k - 1) as f64));
                }
            }
            0.8 * bound
        };
        let taylor = rule(&unscaled, 1.0);
        let reexpanded: Vec<Vec<f64>> = unscaled.iter().map(|c| map.reexpand(c)).collect();
        // (dt/dσ at the start: the σ-series' velocity error over it is the velocity's.)
        let sigma = rule(&reexpanded, map.u[1]).min(0.95);
        let conformal = map.t(sigma);
        let ratio = conformal / taylor;
        if bunton_distance < 0.05 {
            near.push(ratio);
        } else {
            far.push(ratio);
        }
        // The re-expansion's position at its step against the run's own, where the run keeps
        // this step's contacts and spans that far.
        let end = tau0 + conformal;
        let same = result.segments[i..]
            .iter()
            .take_while(|s| s.tau[0] < end)
            .all(|s| s.active == segment.active && s.span == segment.span);
        if same && end <= result.tau_distance {
            let (y, _) = result.state_at(end);
            let position_tolerance = tolerance * h / 14.0;
            for (c, &j) in reexpanded.iter().zip(&loaded) {
                errors[usize::from(bunton_distance >= 0.05)]
                    .push((power_sum(c, sigma) - y[j]).abs() / position_tolerance);
            }
        }
    }
    let summary = |name: &str, ratios: &mut Vec<f64>| {
        ratios.sort_by(f64::total_cmp);
        let mean = (ratios.iter().map(|r| r.ln()).sum::<f64>() / ratios.len() as f64).exp();
        println!(
            "  {name}: {} steps, conformal step over the power series' {mean:.3} (geometric mean), \
             quartiles {:.3}–{:.3}",
            ratios.len(),
            ratios[ratios.len() / 4],
            ratios[3 * ratios.len() / 4]
        );
    };
    println!("datum skip, 100 spans, the slit map around the nearest singularities:");
    summary("within 0.05 of a span of a bunton", &mut near);
    summary("farther", &mut far);
    for (errors, name) in errors.iter_mut().zip(["near a bunton", "farther"]) {
        errors.sort_by(f64::total_cmp);
        println!(
            "  {name}, the position at the conformal step against the run's, over the step's last-term \
             tolerance: median {:.2e}, 90 % {:.2e}, largest {:.2e} ({} plates' steps)",
            errors[errors.len() / 2],
            errors[9 * errors.len() / 10],
            errors[errors.len() - 1],
            errors.len()
        );
    }
}

fn main() {
    model();
    let result = datum_skip_run();
    datum_skip_pade(&result);
    datum_skip_conformal(&result);
}
