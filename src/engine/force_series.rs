//! The force law's Taylor series in time along a load path.
//!
//! A skip plate in contact loads its guide at a penetration `δ(τ)` and a position
//! `ξ(τ) = ξ0 + V̄s·τ` that are both smooth between the integrator's events (contact starts
//! and ends, bunton crossings). Along such a path the equilibrium of model.md §4 — the same
//! two equations [`ForceLaw`] solves, `δ = T̄·(c_b + g(q))` and `q = β·T̄²·h(q)` — has a
//! Taylor series in `τ`, and so has the force. This module computes it order by order, so
//! that an integrator can take the plate's motion as a series too (`Y'' = G·F` gives
//! `Y_{k+2}` from `F_k`): a Taylor-series method, whose steps are bounded by the radius of
//! convergence of the path rather than by a Runge–Kutta method's stability and error
//! constants (see the sustained integrator and BENCHMARKS.md).
//!
//! ## One guide, two forms
//! Order 0 is the force law's own solve ([`ForceLaw::solve_counted`]): its `q` is the
//! root of the tension equation. The higher orders follow from the same equations by the
//! standard recurrences of series arithmetic, written in the unknowns of the Fourier sums:
//! with `w_n = sin²(nπξ)/n²`, `λ_n = n² − p + q` and `κ = 96/π⁴` (as [`super::compliance`]),
//!
//! ```text
//! u_n·λ_n = w_n,   v_n·λ_n = u_n,   C = c_b + κ·Σu_n,   h = κ²·Σv_n,   T̄·C = δ,   q = β·T̄²·h.
//! ```
//!
//! At order `k` every one of these is linear in the new coefficient `q_k` (the products bring
//! in `q_k` only with order-0 factors), so `q_k` comes from one scalar linear equation whose
//! coefficient depends on order 0 alone. Each order costs a few convolutions of length `k`,
//! `2N + 3` of them; a series to order `K` costs O(N·K²) multiply-adds and no division
//! beyond order 0's. The caller names each order as a constant (`FaceSeries::next_order`),
//! so that every convolution is a loop of known length the compiler writes out; the weights'
//! magnitudes, which depend only on the hoisting speed, are made once per run. The test
//! `the_series_is_the_law_along_a_path` holds the sums of the series to the law's own solves
//! along a path.
//!
//! The series is the law's analytic continuation in `δ` (odd in `δ`, `q` even), as the
//! integrators use it: smooth through `δ = 0`.

use super::compliance::NINETY_SIX_OVER_PI4;
use super::force::ForceLaw;
pub(crate) use super::lanes::Lane;
pub(crate) use super::lanes::Pair;

/// The highest order a series is computed to.
pub const MAX_ORDER: usize = 24;
/// Coefficients per series.
const LEN: usize = MAX_ORDER + 1;

/// `1/k` for `k = 1..=MAX_ORDER` (index 0 unused): the weights' `ω^k/k!` by multiplications.
const INVERSES: [f64; LEN] = {
    let mut table = [0.0; LEN];
    let mut k = 1;
    while k < LEN {
        table[k] = 1.0 / k as f64;
        k += 1;
    }
    table
};

/// Where a face's series starts: its load position and penetration, and the law's solved
/// tension there, for one face (`f64`) or two side by side ([`Pair`]).
#[derive(Clone, Copy)]
pub(crate) struct SeriesStart<L> {
    /// Fractional position in the span `ξ0`, and `sin πξ0`, `cos πξ0` (a [`super::compliance::Station`]'s).
    pub xi: L,
    pub sin1: L,
    pub cos1: L,
    /// `δ` at the start.
    pub penetration: L,
    /// The law's solved `q` there.
    pub tension: L,
}

/// The series of one loaded face along a path (or of two side by side, on the lanes of a
/// [`Pair`]: the rigid skip's two plates, the same arithmetic on different numbers), for a
/// guide of `N` Fourier terms.
#[derive(Clone)]
pub(crate) struct FaceSeries<const N: usize, L> {
    /// `w_n = sin²(nπξ)/n²` along the path.
    weights: [[L; N]; LEN],
    /// `u_n = w_n/λ_n`.
    u: [[L; N]; LEN],
    /// `v_n = u_n/λ_n`.
    v: [[L; N]; LEN],
    /// `1/λ_n` at order 0.
    inv_lambda0: [L; N],
    /// Bunton compliance `c_b` along the path (a quadratic in `τ`).
    bunton: [L; 3],
    /// The tension ratio `q`.
    tension: [L; LEN],
    /// The total compliance `C = c_b + g`.
    compliance: [L; LEN],
    /// `h`.
    h: [L; LEN],
    /// The force `T̄`.
    force: [L; LEN],
    /// `T̄²`.
    force2: [L; LEN],
    /// `∂g/∂q`, `∂h/∂q` at order 0, `1/C_0`, `∂T̄_k/∂q_k = −T̄_0·(∂g/∂q)/C_0`, and
    /// `β/(1 − β·(T̄_0²·∂h/∂q + 2·T̄_0·∂T̄_k/∂q_k·h_0))`, the factor of `q_k`'s linear equation.
    dg_dq: L,
    dh_dq: L,
    inv_compliance0: L,
    force_per_tension: L,
    tension_factor: L,
    /// `ω_n^k/k!/(2n²)` with `ω_n = 2nπ·dξ/dτ`, the weights' magnitudes: the same at every
    /// start of a run (one hoisting speed), so kept for the `(dξ/dτ, order)` they were made for.
    powers: [[f64; N]; LEN],
    powers_for: (f64, usize),
}

impl<const N: usize, L: Lane> Default for FaceSeries<N, L> {
    fn default() -> Self {
        let zero = L::splat(0.0);
        FaceSeries {
            weights: [[zero; N]; LEN],
            u: [[zero; N]; LEN],
            v: [[zero; N]; LEN],
            inv_lambda0: [zero; N],
            bunton: [zero; 3],
            tension: [zero; LEN],
            compliance: [zero; LEN],
            h: [zero; LEN],
            force: [zero; LEN],
            force2: [zero; LEN],
            dg_dq: zero,
            dh_dq: zero,
            inv_compliance0: zero,
            force_per_tension: zero,
            tension_factor: zero,
            powers: [[0.0; N]; LEN],
            powers_for: (f64::NAN, 0),
        }
    }
}

/// `Σ_{j=1}^{k-1} a_j·b_{k−j}`: the part of the order-`k` coefficient of `a·b` that involves
/// neither order 0 nor order `k`.
#[inline(always)]
fn inner<L: Lane>(a: &[L; LEN], b: &[L; LEN], k: usize) -> L {
    if k < 2 {
        return L::splat(0.0);
    }
    // a_1..a_{k−1} against b_{k−1}..b_1; two accumulators, so that the sum's chain of
    // additions runs twice as wide.
    let (a, b) = (&a[1..k], &b[1..k]);
    let (mut even, mut odd) = (L::splat(0.0), L::splat(0.0));
    let mut forward = a.chunks_exact(2);
    let mut backward = b.rchunks_exact(2);
    for (x, y) in (&mut forward).zip(&mut backward) {
        even = even + x[0] * y[1];
        odd = odd + x[1] * y[0];
    }
    if let [x] = forward.remainder() {
        even = even + *x * b[0];
    }
    even + odd
}

/// `Σ_{j=1}^{k-1} a_j·a_{k−j}`, [`inner`] of a series with itself: each product twice but the
/// middle one.
#[inline(always)]
fn inner_square<L: Lane>(a: &[L; LEN], k: usize) -> L {
    if k < 2 {
        return L::splat(0.0);
    }
    let half = (k - 1) / 2;
    let mut sum = L::splat(0.0);
    for (x, y) in a[1..=half].iter().zip(a[k - half..k].iter().rev()) {
        sum = sum + *x * *y;
    }
    let sum = sum + sum;
    if k.is_multiple_of(2) {
        sum + a[k / 2] * a[k / 2]
    } else {
        sum
    }
}

impl<const N: usize, L: Lane> FaceSeries<N, L> {
    /// Order 0 at the path's start `at`, the load moving along the guide at `xi_rate`
    /// (`dξ/dτ`); `order` bounds the orders later asked for.
    // (Not inlined into the step: inlined, its values crowded the orders' registers and the
    // kernel spilled more — BENCHMARKS.md, seventeenth session.)
    #[inline(never)]
    pub fn start(&mut self, law: &ForceLaw, at: &SeriesStart<L>, xi_rate: f64, order: usize) {
        self.start_here(law, at, xi_rate, order);
    }

    /// [`FaceSeries::start`] compiled for AVX2 (the same arithmetic in VEX encoding: the same
    /// bits, see `sustained::taylor`'s dispatch).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx,avx2")]
    #[inline(never)]
    pub fn start_avx2(&mut self, law: &ForceLaw, at: &SeriesStart<L>, xi_rate: f64, order: usize) {
        self.start_here(law, at, xi_rate, order);
    }

    /// The body of [`FaceSeries::start`], compiled into each caller's instruction set.
    #[inline(always)]
    fn start_here(&mut self, law: &ForceLaw, at: &SeriesStart<L>, xi_rate: f64, order: usize) {
        assert!(order <= MAX_ORDER);
        let splat = L::splat;
        let SeriesStart { xi: x0, sin1, cos1, penetration, tension: q0 } = *at;
        // w_n = (1 − cos 2nπξ)/(2n²): order 0 from the sines themselves (the law's weights to
        // the bit), orders ≥ 1 from the doubled angle's phases, cos(θ + kπ/2)·ω^k/k!.
        let one = splat(1.0);
        let (cos2, sin2) = (one - splat(2.0) * sin1 * sin1, splat(2.0) * sin1 * cos1);
        let (mut cos_n, mut sin_n) = (one, splat(0.0));
        let (mut sin_previous, mut sin_current) = (splat(0.0), sin1);
        self.prepare_powers(xi_rate, order);
        let powers = &self.powers;
        for n in 0..N {
            let terms = (n + 1) as f64;
            (cos_n, sin_n) = (cos_n * cos2 - sin_n * sin2, sin_n * cos2 + cos_n * sin2);
            let inv_2n2 = 0.5 / (terms * terms);
            self.weights[0][n] = sin_current * sin_current * splat(2.0 * inv_2n2);
            // cos(θ + kπ/2) is cos, −sin, −cos, sin as k runs on: w_k = −cos(θ + kπ/2)·ω^k/k!/(2n²),
            // the phase of order k being `phases[(k − 1) % 4]`, written out four orders at a time.
            let phases = [sin_n, cos_n, -sin_n, -cos_n];
            let mut rows = self.weights[1..=order].chunks_exact_mut(4);
            let mut k = 1;
            for four in &mut rows {
                for (row, phase) in four.iter_mut().zip(phases) {
                    row[n] = phase * splat(powers[k][n]);
                    k += 1;
                }
            }
            for (row, phase) in rows.into_remainder().iter_mut().zip(phases) {
                row[n] = phase * splat(powers[k][n]);
                k += 1;
            }
            let sin_next = splat(2.0) * cos1 * sin_current - sin_previous;
            (sin_previous, sin_current) = (sin_current, sin_next);
        }
        let r = splat(1.0 / law.r);
        self.bunton = [
            (x0 * x0 + (one - x0) * (one - x0)) * r,
            (splat(4.0) * x0 - splat(2.0)) * splat(xi_rate) * r,
            splat(2.0 * xi_rate * xi_rate) * r,
        ];
        let kappa = splat(NINETY_SIX_OVER_PI4);
        let zero = splat(0.0);
        let (mut sum_u, mut sum_v, mut sum_v_over) = (zero, zero, zero);
        let shift = q0 - splat(law.p);
        for n in 0..N {
            let terms = (n + 1) as f64;
            let inv = one / (splat(terms * terms) + shift);
            self.inv_lambda0[n] = inv;
            let u = self.weights[0][n] * inv;
            let v = u * inv;
            self.u[0][n] = u;
            self.v[0][n] = v;
            sum_u = sum_u + u;
            sum_v = sum_v + v;
            sum_v_over = sum_v_over + v * inv;
        }
        let compliance0 = self.bunton[0] + kappa * sum_u;
        let h0 = kappa * kappa * sum_v;
        let inv_compliance0 = one / compliance0;
        let force0 = penetration * inv_compliance0;
        self.tension[0] = q0;
        self.compliance[0] = compliance0;
        self.h[0] = h0;
        self.force[0] = force0;
        self.force2[0] = force0 * force0;
        self.dg_dq = -kappa * sum_v;
        self.dh_dq = splat(-2.0) * kappa * kappa * sum_v_over;
        self.inv_compliance0 = inv_compliance0;
        self.force_per_tension = -force0 * self.dg_dq * inv_compliance0;
        let beta = splat(law.beta);
        self.tension_factor = beta
            / (one
                - beta * (force0 * force0 * self.dh_dq + splat(2.0) * force0 * self.force_per_tension * h0));
    }

    /// Makes the weights' magnitudes `ω_n^k/k!/(2n²)` for `k ≤ order`, unless they are made
    /// for this hoisting speed and order already.
    #[inline]
    fn prepare_powers(&mut self, xi_rate: f64, order: usize) {
        if self.powers_for != (xi_rate, order) {
            for n in 0..N {
                let terms = (n + 1) as f64;
                let omega = 2.0 * std::f64::consts::PI * terms * xi_rate;
                let mut power = 0.5 / (terms * terms);
                for (row, inverse) in self.powers[1..=order].iter_mut().zip(&INVERSES[1..]) {
                    power *= omega * inverse;
                    row[n] = power;
                }
            }
            self.powers_for = (xi_rate, order);
        }
    }

    /// Order `k ≥ 1` (`1..=MAX_ORDER`), given the penetration's order-`k` coefficient: every
    /// series' order `k`. Returns the force's. [`FaceSeries::next_order`] for an order known
    /// only at run time (the tests).
    #[cfg(test)]
    pub fn next(&mut self, k: usize, penetration: L) -> L {
        macro_rules! dispatch {
            ($($order:literal)+) => {
                match k {
                    $($order => self.next_order::<$order>(penetration),)+
                    _ => panic!("order {k} is not in 1..={MAX_ORDER}"),
                }
            };
        }
        const _: () = assert!(MAX_ORDER == 24, "dispatch lists every order");
        dispatch!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24)
    }

    /// Order `K ≥ 1`, given the penetration's order-`K` coefficient: every series' order `K`.
    /// Returns the force's.
    ///
    /// The order is a constant so that each order's convolutions (`K − 1` terms) are loops of
    /// known length, which the compiler writes out: the integrator calls the orders one after
    /// the other (half the instructions of a loop over the orders, BENCHMARKS.md).
    #[inline(always)]
    pub fn next_order<const K: usize>(&mut self, penetration: L) -> L {
        const { assert!(K >= 1 && K < LEN, "an order of the series") };
        let k = K;
        let splat = L::splat;
        let kappa = splat(NINETY_SIX_OVER_PI4);
        // The parts of u_n and v_n without q_k: (w − Σ_{1..k−1} q_j·u_{k−j})/λ_0.
        let mut spread_u = [splat(0.0); N];
        let mut spread_v = [splat(0.0); N];
        // (j = 1..k−1 against k − j = k−1..1.)
        let earlier = self.tension[1..k].iter().zip(self.u[1..k].iter().rev().zip(self.v[1..k].iter().rev()));
        for (&q, (u, v)) in earlier {
            for n in 0..N {
                spread_u[n] = spread_u[n] + q * u[n];
                spread_v[n] = spread_v[n] + q * v[n];
            }
        }
        let (mut sum_u, mut sum_v) = (splat(0.0), splat(0.0));
        let mut partial_u = [splat(0.0); N];
        let mut partial_v = [splat(0.0); N];
        for n in 0..N {
            let inv = self.inv_lambda0[n];
            let u = (self.weights[k][n] - spread_u[n]) * inv;
            let v = (u - spread_v[n]) * inv;
            partial_u[n] = u;
            partial_v[n] = v;
            sum_u = sum_u + u;
            sum_v = sum_v + v;
        }
        let bunton = if k < 3 { self.bunton[k] } else { splat(0.0) };
        let compliance = bunton + kappa * sum_u;
        let h = kappa * kappa * sum_v;
        let force0 = self.force[0];
        let force = (penetration - compliance * force0 - inner(&self.compliance, &self.force, k))
            * self.inv_compliance0;
        let force2 = splat(2.0) * force0 * force + inner_square(&self.force, k);
        let stretch = self.force2[0] * h + force2 * self.h[0] + inner(&self.force2, &self.h, k);
        let q = self.tension_factor * stretch;
        self.tension[k] = q;
        for n in 0..N {
            let v0 = self.v[0][n];
            self.u[k][n] = partial_u[n] - q * v0;
            self.v[k][n] = partial_v[n] - splat(2.0) * q * v0 * self.inv_lambda0[n];
        }
        self.compliance[k] = compliance + q * self.dg_dq;
        self.h[k] = h + q * self.dh_dq;
        let force = force + q * self.force_per_tension;
        self.force[k] = force;
        self.force2[k] = force2 + splat(2.0) * force0 * self.force_per_tension * q;
        force
    }

    /// The force's coefficients `T̄_0..=T̄_order` (the integrator reads its plates' series; the
    /// tests read this).
    #[cfg(test)]
    pub fn force(&self, order: usize) -> &[L] {
        &self.force[..=order]
    }

    /// The tension's coefficients `q_0..=q_order`.
    pub fn tension(&self, order: usize) -> &[L] {
        &self.tension[..=order]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::compliance::{GuideSeries, Station};
    use crate::engine::force::beta_from_k_bar;

    /// The datum skip's `V̄s` (model.md §9), about 0.318.
    const DATUM_XI_RATE: f64 = 0.3176;

    fn value(coefficients: &[f64], t: f64) -> f64 {
        coefficients.iter().rev().fold(0.0, |acc, &c| acc * t + c)
    }

    /// A prescribed path `δ(τ)` (a cubic), `ξ(τ) = ξ0 + Vτ`: the series' sums against the
    /// law's solves at points along it.
    fn check_path<const N: usize>(law: ForceLaw, xi0: f64, rate: f64, path: [f64; 4], reach: f64) {
        let order = 20;
        let station = Station::new(xi0);
        let mut hint = 0.0;
        let state = law.solve(&station, path[0], &mut hint);
        let mut series = FaceSeries::<N, f64>::default();
        let (sin1, cos1) = station.sin_cos();
        let at = SeriesStart { xi: station.xi, sin1, cos1, penetration: path[0], tension: state.tension };
        series.start(&law, &at, rate, order);
        assert!((series.force(0)[0] - state.skip_force).abs() <= 1e-14 * state.skip_force.abs().max(1e-300));
        for k in 1..=order {
            series.next(k, path.get(k).copied().unwrap_or(0.0));
        }
        for i in 1..=8 {
            let t = reach * i as f64 / 8.0;
            let y = value(&path, t);
            let mut hint = 0.0;
            let expected = law.solve(&Station::new(xi0 + rate * t), y, &mut hint);
            let force = value(series.force(order), t);
            let tension = value(series.tension(order), t);
            let scale = expected.skip_force.abs().max(1e-300);
            assert!(
                (force - expected.skip_force).abs() <= 1e-11 * scale,
                "t {t}: force {force} against {} ({:e})",
                expected.skip_force,
                (force - expected.skip_force) / scale
            );
            assert!(
                (tension - expected.tension).abs() <= 1e-10 * expected.tension.abs().max(1e-300) + 1e-300,
                "t {t}: tension {tension} against {}",
                expected.tension
            );
        }
    }

    #[test]
    fn the_series_is_the_law_along_a_path() {
        let datum = ForceLaw {
            r: 61.663,
            p: 0.0,
            beta: beta_from_k_bar(Some(4.812)),
            series: GuideSeries::Fourier(3),
        };
        // Loading, near midspan, hoisted at the datum's V̄s.
        check_path::<3>(datum, 0.45, DATUM_XI_RATE, [2.0, 3.0, -1.5, 0.2], 0.1);
        // Deep in, riding towards the bunton above, unloading.
        check_path::<3>(datum, 0.8, DATUM_XI_RATE, [40.0, -5.0, -20.0, 3.0], 0.05);
        // High compression, more terms; from the contact's start (δ = 0).
        let compressed = ForceLaw { p: 0.9, ..datum };
        check_path::<5>(
            ForceLaw { series: GuideSeries::Fourier(5), ..compressed },
            0.2,
            0.2,
            [0.0, 4.0, -3.0, 0.5],
            0.1,
        );
        // The linear guide (β = 0): q stays 0.
        check_path::<3>(ForceLaw { beta: 0.0, ..datum }, 0.3, DATUM_XI_RATE, [1.0, 2.0, -1.0, 0.0], 0.1);
        // Just off the bunton, where the series' radius of convergence is short (~0.03 here:
        // the steps there are short too).
        check_path::<3>(datum, 1e-6, DATUM_XI_RATE, [0.5, 3.0, -2.0, 0.0], 0.012);
    }

    /// Two faces side by side on a pair's lanes are each what one face alone is, to the bit.
    #[test]
    fn a_pair_of_series_is_two_series() {
        let law = ForceLaw {
            r: 61.663,
            p: 0.3,
            beta: beta_from_k_bar(Some(4.812)),
            series: GuideSeries::Fourier(3),
        };
        let faces = [(0.45, 2.0, [3.0, -1.5]), (0.8, 40.0, [-5.0, -20.0])];
        let start = |(xi, y, _): (f64, f64, [f64; 2])| {
            let station = Station::new(xi);
            let mut hint = 0.0;
            let state = law.solve(&station, y, &mut hint);
            let (sin1, cos1) = station.sin_cos();
            SeriesStart { xi: station.xi, sin1, cos1, penetration: y, tension: state.tension }
        };
        let [a, b] = faces.map(start);
        let mut pair = FaceSeries::<3, Pair>::default();
        let pick = |f: fn(&SeriesStart<f64>) -> f64| Pair::new(f(&a), f(&b));
        let at = SeriesStart {
            xi: pick(|s| s.xi),
            sin1: pick(|s| s.sin1),
            cos1: pick(|s| s.cos1),
            penetration: pick(|s| s.penetration),
            tension: pick(|s| s.tension),
        };
        let order = 14;
        pair.start(&law, &at, DATUM_XI_RATE, order);
        let mut alone = [FaceSeries::<3, f64>::default(), FaceSeries::<3, f64>::default()];
        alone[0].start(&law, &a, DATUM_XI_RATE, order);
        alone[1].start(&law, &b, DATUM_XI_RATE, order);
        for k in 1..=order {
            let rate = |i: usize| if k < 3 { faces[i].2[k - 1] } else { 0.0 };
            let [first, second] = pair.next(k, Pair::new(rate(0), rate(1))).lanes();
            assert_eq!(first.to_bits(), alone[0].next(k, rate(0)).to_bits(), "order {k}");
            assert_eq!(second.to_bits(), alone[1].next(k, rate(1)).to_bits(), "order {k}");
        }
    }
}
