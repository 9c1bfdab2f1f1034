//! Guide compliance at the load point as a function of the induced axial tension.
//!
//! Model.md §4 reduces the guide's N nonlinear Fourier equations to one scalar unknown, the
//! induced tension ratio `q = N/P_cr`: for a fixed `q` the guide is a *linear* beam under net
//! compression `p − q`. Everything the force solver needs is then three numbers at the current
//! load position `ξ`:
//!
//! * `g(q)`  — guide compliance at the load point, `Σ s_n² / (c_n λ_n)`, `λ_n = n² − p + q`;
//! * `h(q)`  — `Σ n² s_n² / (c_n² λ_n²) = (96/π⁴)·(−∂g/∂q)`, so that `q = β·T̄²·h`;
//! * `h'(q)` — its derivative, for Newton's method on the tension equation.
//!
//! Two representations are offered: the truncated Fourier sum of the thesis (N terms) and the
//! exact closed form of the N → ∞ limit (the beam-column point-load solution). The closed form
//! is evaluated through power series where it would cancel catastrophically (|p − q| small).

use std::f64::consts::PI;

use super::lanes::{Lane, Pair};

/// `96/π⁴`: the factor relating the Fourier weights `n²/c_n`.
pub(crate) const NINETY_SIX_OVER_PI4: f64 = 96.0 / (PI * PI * PI * PI);
/// `π⁴/96`, so that `∂g/∂q = −(π⁴/96)·h` is a multiplication.
pub(crate) const PI4_OVER_NINETY_SIX: f64 = PI * PI * PI * PI / 96.0;

/// How the guide's deflected shape is represented.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GuideSeries {
    /// The thesis' Fourier sine series truncated to this many terms (≥ 1).
    Fourier(usize),
    /// The exact beam-column solution (the limit N → ∞).
    Exact,
}

/// `Some(body)` with the constant `N` bound to a Fourier guide's number of terms, where the
/// code generic in `N` is compiled for it (1 to 8: the side-by-side solves and the Taylor
/// series), `None` otherwise (more terms, or the exact guide), which the callers answer by
/// their general path. The one list of the terms compiled for: `with_fixed_terms!(series, N =>
/// body)`.
macro_rules! with_fixed_terms {
    ($series:expr, $n:ident => $body:expr) => {{
        macro_rules! arm {
            ($terms:literal) => {{
                const $n: usize = $terms;
                Some($body)
            }};
        }
        match $series {
            $crate::engine::compliance::GuideSeries::Fourier(1) => arm!(1),
            $crate::engine::compliance::GuideSeries::Fourier(2) => arm!(2),
            $crate::engine::compliance::GuideSeries::Fourier(3) => arm!(3),
            $crate::engine::compliance::GuideSeries::Fourier(4) => arm!(4),
            $crate::engine::compliance::GuideSeries::Fourier(5) => arm!(5),
            $crate::engine::compliance::GuideSeries::Fourier(6) => arm!(6),
            $crate::engine::compliance::GuideSeries::Fourier(7) => arm!(7),
            $crate::engine::compliance::GuideSeries::Fourier(8) => arm!(8),
            _ => None,
        }
    }};
}
pub(crate) use with_fixed_terms;

/// `g`, `h` and `∂h/∂q` of one load position at one tension (or of two, side by side: see
/// `engine::lanes`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Compliance<L = f64> {
    /// Guide compliance at the load point (dimensionless, per unit dimensionless force).
    pub g: L,
    /// `(96/π⁴)·(−∂g/∂q)`: the stretching measure `S = Σ n² ā_n²` per unit `T̄²`.
    pub h: L,
    /// `∂h/∂q`.
    pub dh_dq: L,
    /// `∂²h/∂q²` where it is cheap (Fourier sums); NaN for the exact guide. It lets the
    /// tension solve take Halley steps (cubic convergence) instead of Newton steps.
    pub d2h_dq2: L,
    /// `∂g/∂ξ` at fixed `q` (Fourier sums; NaN for the exact guide). Only used to predict
    /// how the tension moves with the load position, for the next solve's warm start.
    pub dg_dxi: L,
    /// `∂h/∂ξ` at fixed `q` (Fourier sums; NaN for the exact guide), for the same purpose.
    pub dh_dxi: L,
}

/// Positions closer than this to the bunton are taken as on it (see [`Station::new`]).
pub const XI_ON_BUNTON: f64 = 1e-100;

/// The load position, with everything about it that does not depend on the tension.
///
/// Built once per position and reused by every Newton iteration of the tension solve.
#[derive(Debug, Clone, Copy)]
pub struct Station {
    /// Fractional position within the span, in `[0, 1]`.
    pub xi: f64,
    /// `sin(πξ)`, the seed of the sine recurrence.
    sin1: f64,
    /// `cos(πξ)`.
    cos1: f64,
}

impl Station {
    /// The station on the bunton (`Station::new(0.0)`), for positions no solve will use.
    pub const BUNTON: Station = Station { xi: 0.0, sin1: 0.0, cos1: 1.0 };

    /// A station at fractional position `xi` (clamped into `[0, 1]`).
    ///
    /// A position within `XI_ON_BUNTON` of the bunton is the bunton itself: there the guide's
    /// share of the compliance is `g ~ ξ² < 1e-190·c_b`, far below the last digit, while the
    /// sines `sin(nπξ)` and their squares would fall into subnormal numbers, whose arithmetic
    /// is about a hundred times slower. (A case hoisted at `V̄s = 5e-324` from `ξ0 = 0` sat at
    /// subnormal ξ for its whole contact and spent ~275 µs per solve of a 999-term sum.)
    pub fn new(xi: f64) -> Self {
        let xi = Self::position(xi);
        let (sin1, cos1) = sin_cos_pi(xi);
        Station { xi, sin1, cos1 }
    }

    /// The stations at `xi[0]` and `xi[1]`: `[Station::new(xi[0]), Station::new(xi[1])]` to the
    /// bit, their sines and cosines computed side by side (see `engine::lanes`).
    #[inline]
    pub fn pair(xi: [f64; 2]) -> [Self; 2] {
        let xi = xi.map(Self::position);
        let (sin1, cos1) = sin_cos_pi(Pair::new(xi[0], xi[1]));
        let (sin1, cos1) = (sin1.lanes(), cos1.lanes());
        [0, 1].map(|i| Station { xi: xi[i], sin1: sin1[i], cos1: cos1[i] })
    }

    /// `xi` clamped into `[0, 1]`, and 0 within `XI_ON_BUNTON` of it: the station's `xi`
    /// (`Station::new(a)` and `Station::new(b)` are the same station when their positions are).
    #[inline(always)]
    pub(crate) fn position(xi: f64) -> f64 {
        let xi = xi.clamp(0.0, 1.0);
        if xi < XI_ON_BUNTON {
            0.0
        } else {
            xi
        }
    }

    /// `(sin πξ, cos πξ)`, the seeds of the Fourier sums' recurrences.
    #[inline(always)]
    pub(crate) fn sin_cos(&self) -> (f64, f64) {
        (self.sin1, self.cos1)
    }

    /// `sin(nπξ)` for `n = 1..=terms`, by the Chebyshev recurrence
    /// `s_{n+1} = 2 cos(πξ) s_n − s_{n−1}` (error grows only linearly with n).
    pub fn sines(&self, terms: usize) -> impl Iterator<Item = f64> {
        let two_cos = 2.0 * self.cos1;
        let mut previous = 0.0;
        let mut current = self.sin1;
        (0..terms).map(move |_| {
            let s = current;
            let next = two_cos * current - previous;
            previous = current;
            current = next;
            s
        })
    }
}

/// `(sin πx, cos πx)` for `x` in `[0, 1]`, to within a few ulp of the library functions.
///
/// Every force-law solve starts here, so this replaces the general `sin_cos` (which must
/// reduce arbitrary arguments) by exact reductions to `[0, 1/4]` — `1 − x` and `1/2 − y` are
/// exact in floating point — and Taylor polynomials in `t = πy ≤ π/4`, truncated where the
/// next term is below 1e-19.
///
/// Over [`Lane`], so that two positions take one pass (the reductions become selections).
#[inline]
pub(crate) fn sin_cos_pi<L: Lane>(x: L) -> (L, L) {
    let splat = L::splat;
    // sin(π(1−x)) = sin(πx), cos(π(1−x)) = −cos(πx).
    let first_half = x.le(splat(0.5));
    let y = L::select(first_half, x, splat(1.0) - x);
    let cos_sign = L::select(first_half, splat(1.0), splat(-1.0));
    // y ∈ [0, 1/2]; beyond 1/4 use the complement z = 1/2 − y: sin(πy) = cos(πz).
    let first_quarter = y.le(splat(0.25));
    let z = L::select(first_quarter, y, splat(0.5) - y);
    let t = splat(PI) * z;
    let t2 = t * t;
    let sin = t * horner(&SIN_OVER_T, t2);
    let cos = horner(&COS, t2);
    (L::select(first_quarter, sin, cos), cos_sign * L::select(first_quarter, cos, sin))
}

/// Taylor coefficients of `sin(t)/t` in powers of `t²`: `(−1)^k/(2k+1)!`, k = 0..=8.
const SIN_OVER_T: [f64; 9] = [
    1.0,
    -1.0 / 6.0,
    1.0 / 120.0,
    -1.0 / 5040.0,
    1.0 / 362_880.0,
    -1.0 / 39_916_800.0,
    1.0 / 6_227_020_800.0,
    -1.0 / 1_307_674_368_000.0,
    1.0 / 355_687_428_096_000.0,
];

/// Taylor coefficients of `cos(t)` in powers of `t²`: `(−1)^k/(2k)!`, k = 0..=9.
const COS: [f64; 10] = [
    1.0,
    -0.5,
    1.0 / 24.0,
    -1.0 / 720.0,
    1.0 / 40_320.0,
    -1.0 / 3_628_800.0,
    1.0 / 479_001_600.0,
    -1.0 / 87_178_291_200.0,
    1.0 / 20_922_789_888_000.0,
    -1.0 / 6_402_373_705_728_000.0,
];

/// `Σ c_k x^k` by Horner's rule.
#[inline(always)]
pub(crate) fn horner<L: Lane>(coefficients: &[f64], x: L) -> L {
    coefficients.iter().rev().fold(L::splat(0.0), |acc, &c| acc * x + L::splat(c))
}

impl GuideSeries {
    /// `g`, `h`, `∂h/∂q` at `station` for axial compression ratio `p` and tension ratio `q`.
    ///
    /// Requires `p − q < 1` (the guide has not buckled), which holds for every `q ≥ 0` when
    /// `p < 1`.
    #[inline]
    pub fn compliance(&self, station: &Station, p: f64, q: f64) -> Compliance {
        match *self {
            GuideSeries::Fourier(terms) => fourier_compliance(station, terms, p, q),
            GuideSeries::Exact => exact_compliance(station.xi, p - q),
        }
    }
}

/// Truncated Fourier sum. The thesis' N = 3 and other small N are dispatched to a version
/// with the term count known at compile time (unrolled, `1/n²` folded to constants): this
/// function is the innermost loop of every event.
#[inline]
fn fourier_compliance(station: &Station, terms: usize, p: f64, q: f64) -> Compliance {
    // λ_n = n² − p + q, written as n² + (q − p) so that p ≈ 1 keeps its digits in λ_1.
    let shift = q - p;
    match terms {
        1 => fourier_fixed::<1, f64>(station.sin1, station.cos1, shift),
        2 => fourier_fixed::<2, f64>(station.sin1, station.cos1, shift),
        3 => fourier_fixed::<3, f64>(station.sin1, station.cos1, shift),
        4 => fourier_fixed::<4, f64>(station.sin1, station.cos1, shift),
        5 => fourier_fixed::<5, f64>(station.sin1, station.cos1, shift),
        6 => fourier_fixed::<6, f64>(station.sin1, station.cos1, shift),
        7 => fourier_fixed::<7, f64>(station.sin1, station.cos1, shift),
        8 => fourier_fixed::<8, f64>(station.sin1, station.cos1, shift),
        _ => fourier_any(station, terms, shift),
    }
}

/// The sums of the Fourier compliance, assembled: with `w_n = s_n²/n²`, `c_n = π⁴n²/96` and
/// `k = 96/π⁴`, `g = kΣw/λ`, `h = k²Σw/λ²`, `h' = −2k²Σw/λ³`, `h'' = 6k²Σw/λ⁴`, and with
/// `w'_n = ∂w_n/∂ξ = 2π s_n cos(nπξ)/n`, `∂g/∂ξ = kΣw'/λ`, `∂h/∂ξ = k²Σw'/λ²`.
struct FourierSums<L> {
    by_power: [L; 4],
    xi_by_power: [L; 2],
}

impl<L: Lane> FourierSums<L> {
    #[inline(always)]
    fn new() -> Self {
        FourierSums { by_power: [L::splat(0.0); 4], xi_by_power: [L::splat(0.0); 2] }
    }

    /// Adds term `n`: weight `w = s²/n²`, its ξ-derivative, and `1/λ_n`.
    #[inline(always)]
    fn add(&mut self, weight: L, weight_xi: L, inv_lambda: L) {
        let t1 = weight * inv_lambda;
        let t2 = t1 * inv_lambda;
        let t3 = t2 * inv_lambda;
        self.by_power[0] = self.by_power[0] + t1;
        self.by_power[1] = self.by_power[1] + t2;
        self.by_power[2] = self.by_power[2] + t3;
        self.by_power[3] = self.by_power[3] + t3 * inv_lambda;
        let x1 = weight_xi * inv_lambda;
        self.xi_by_power[0] = self.xi_by_power[0] + x1;
        self.xi_by_power[1] = self.xi_by_power[1] + x1 * inv_lambda;
    }

    #[inline(always)]
    fn assemble(&self) -> Compliance<L> {
        let k = NINETY_SIX_OVER_PI4;
        let k2 = k * k;
        let [s1, s2, s3, s4] = self.by_power;
        Compliance {
            g: L::splat(k) * s1,
            h: L::splat(k2) * s2,
            dh_dq: L::splat(-2.0 * k2) * s3,
            d2h_dq2: L::splat(6.0 * k2) * s4,
            dg_dxi: L::splat(k) * self.xi_by_power[0],
            dh_dxi: L::splat(k2) * self.xi_by_power[1],
        }
    }
}

/// The sum for a term count known at compile time: unrolled, `1/n²` folded to constants, and
/// all `N` reciprocals `1/λ_n` from one division (inverting the product `λ_1⋯λ_N` and peeling
/// the factors off again). Divisions, not multiplications, set the pace of the tension solve,
/// whose every iteration starts here.
///
/// Over [`Lane`]: for two stations side by side as for one (`sin1`, `cos1` are `sin πξ` and
/// `cos πξ`, `shift` is `q − p`).
#[inline(always)]
pub(crate) fn fourier_fixed<const N: usize, L: Lane>(sin1: L, cos1: L, shift: L) -> Compliance<L> {
    let mut lambda = [L::splat(0.0); N];
    let mut prefix = [L::splat(1.0); N]; // prefix[i] = λ_1⋯λ_i (empty product first)
    let mut product = L::splat(1.0);
    for index in 0..N {
        let n = (index + 1) as f64;
        lambda[index] = L::splat(n * n) + shift;
        prefix[index] = product;
        product = product * lambda[index];
    }
    let mut inv_lambda = [L::splat(0.0); N];
    // All λ_n > 0 (p < 1, q ≥ 0); the product only leaves the normal range for absurd
    // tensions, where the terms are divided one by one (lane by lane: a pair may have one of
    // each).
    let normal = L::and(product.is_normal(), product.lt(L::splat(1e300)));
    let mut inv_rest = L::splat(1.0) / product; // 1/(λ_1⋯λ_i) as i falls
    for index in (0..N).rev() {
        inv_lambda[index] = inv_rest * prefix[index];
        inv_rest = inv_rest * lambda[index];
    }
    if !L::all(normal) {
        for (inv, &value) in inv_lambda.iter_mut().zip(&lambda) {
            *inv = L::select(normal, *inv, L::splat(1.0) / value);
        }
    }
    let two_cos = L::splat(2.0) * cos1;
    let (mut sin_previous, mut sin_current) = (L::splat(0.0), sin1);
    let (mut cos_previous, mut cos_current) = (L::splat(1.0), cos1);
    let mut sums = FourierSums::new();
    for (index, &inv) in inv_lambda.iter().enumerate() {
        let n = (index + 1) as f64;
        let weight = sin_current * sin_current * L::splat(1.0 / (n * n));
        let weight_xi = sin_current * cos_current * L::splat(2.0 * PI / n);
        sums.add(weight, weight_xi, inv);
        let sin_next = two_cos * sin_current - sin_previous;
        let cos_next = two_cos * cos_current - cos_previous;
        (sin_previous, sin_current) = (sin_current, sin_next);
        (cos_previous, cos_current) = (cos_current, cos_next);
    }
    sums.assemble()
}

fn fourier_any(station: &Station, terms: usize, shift: f64) -> Compliance {
    let two_cos = 2.0 * station.cos1;
    let (mut cos_previous, mut cos_current) = (1.0, station.cos1);
    let mut sums = FourierSums::new();
    for (index, s) in station.sines(terms).enumerate() {
        let n = (index + 1) as f64;
        let n2 = n * n;
        sums.add(s * s / n2, s * cos_current * (2.0 * PI / n), 1.0 / (n2 + shift));
        let cos_next = two_cos * cos_current - cos_previous;
        (cos_previous, cos_current) = (cos_current, cos_next);
    }
    sums.assemble()
}

/// Closed-form compliance of the exact beam-column, `net = p − q` the net compression ratio.
///
/// With `u = π²·net` (so `√u` is the usual `kl` of beam-column theory),
/// `g = G(u)`, `h = (96/π²)·G'(u)`, `∂h/∂q = −96·G''(u)`.
pub(crate) fn exact_compliance(xi: f64, net: f64) -> Compliance {
    let u = PI * PI * net;
    let (value, d1, d2) = if u.abs() < 1.0 {
        exact_series(xi, u)
    } else if u > 0.0 {
        exact_compression(xi, u.sqrt())
    } else {
        exact_tension(xi, (-u).sqrt())
    };
    Compliance {
        g: value,
        h: 96.0 / (PI * PI) * d1,
        dh_dq: -96.0 * d2,
        d2h_dq2: f64::NAN,
        dg_dxi: f64::NAN,
        dh_dxi: f64::NAN,
    }
}

/// Number of power-series terms for |u| < 1; the k-th term is below 1/(2k+4)!, so 12 terms
/// leave less than 1e-30 relative.
const SERIES_TERMS: usize = 12;

/// `G = 48·Ñ(u)/D(u)` with both numerator and denominator entire power series in `u`:
/// `D(u) = 2 sin√u/√u` and `Ñ_k = (−1)^k B_{k+2}(e)/(2k+4)!`, `e = 4ξ(1−ξ)`, where
/// `B_m = (1−e)^m − 1 + m·e` obeys `B_{m+1} = (1−e)·B_m + m·e²` — a recurrence of positive
/// terms, so the series has no cancellation even for ξ near a bunton.
fn exact_series(xi: f64, u: f64) -> (f64, f64, f64) {
    let e = 4.0 * xi * (1.0 - xi);
    let one_minus_e = 1.0 - e;
    let e2 = e * e;
    // Coefficients of Ñ and D, then Horner for value and two derivatives.
    let mut num = [0.0; SERIES_TERMS];
    let mut den = [0.0; SERIES_TERMS];
    let mut b_m = 0.0; // B_1 = 0
    let mut factorial_odd = 1.0; // (2k+1)!
    let mut factorial_num = 24.0; // (2k+4)!
    let mut sign = 1.0;
    for k in 0..SERIES_TERMS {
        let m = (k + 1) as f64; // advance B_m → B_{m+1} = B_{k+2}
        b_m = one_minus_e * b_m + m * e2;
        num[k] = sign * b_m / factorial_num;
        den[k] = 2.0 * sign / factorial_odd;
        let kf = k as f64;
        factorial_odd *= (2.0 * kf + 2.0) * (2.0 * kf + 3.0);
        factorial_num *= (2.0 * kf + 5.0) * (2.0 * kf + 6.0);
        sign = -sign;
    }
    let (n0, n1, n2) = horner_with_derivatives(&num, u);
    let (d0, d1, d2) = horner_with_derivatives(&den, u);
    quotient_with_derivatives(48.0, (n0, n1, n2), (d0, d1, d2))
}

/// Value, first and second derivative of `Σ c_k u^k`.
fn horner_with_derivatives(coefficients: &[f64], u: f64) -> (f64, f64, f64) {
    let (mut value, mut first, mut second) = (0.0, 0.0, 0.0);
    for &c in coefficients.iter().rev() {
        second = second * u + 2.0 * first;
        first = first * u + value;
        value = value * u + c;
    }
    (value, first, second)
}

/// `scale·N/D` and its first two derivatives from those of N and D (same variable).
fn quotient_with_derivatives(
    scale: f64,
    (n0, n1, n2): (f64, f64, f64),
    (d0, d1, d2): (f64, f64, f64),
) -> (f64, f64, f64) {
    let value = n0 / d0;
    let first = (n1 * d0 - n0 * d1) / (d0 * d0);
    let second = (n2 * d0 - n0 * d2) / (d0 * d0) - 2.0 * d1 * first / d0;
    (scale * value, scale * first, scale * second)
}

/// Net compression, `θ = √u ∈ [1, π)`: `G = 24·P(θ)/R(θ)` with
/// `P = 2 sin(θξ) sin(θη) − 2ξη θ sin θ`, `R = θ³ sin θ`, `η = 1 − ξ`.
fn exact_compression(xi: f64, theta: f64) -> (f64, f64, f64) {
    let eta = 1.0 - xi;
    let (sa, ca) = (theta * xi).sin_cos();
    let (sb, cb) = (theta * eta).sin_cos();
    let (s, c) = theta.sin_cos();
    let xe = xi * eta;
    let p0 = 2.0 * sa * sb - 2.0 * xe * theta * s;
    let p1 = 2.0 * xi * ca * sb + 2.0 * eta * sa * cb - 2.0 * xe * (s + theta * c);
    let p2 = -2.0 * (xi * xi + eta * eta) * sa * sb + 4.0 * xe * ca * cb - 2.0 * xe * (2.0 * c - theta * s);
    let t2 = theta * theta;
    let r0 = t2 * theta * s;
    let r1 = 3.0 * t2 * s + t2 * theta * c;
    let r2 = 6.0 * theta * s + 6.0 * t2 * c - t2 * theta * s;
    let (g, g_theta, g_theta2) = quotient_with_derivatives(24.0, (p0, p1, p2), (r0, r1, r2));
    // u = θ²: d/du = (1/2θ) d/dθ.
    let first = g_theta / (2.0 * theta);
    let second = (g_theta2 - g_theta / theta) / (4.0 * t2);
    (g, first, second)
}

/// Net tension, `θ = √(−u) ≥ 1`: `G = 24·P/R` with
/// `P = 2ξη θ sinh θ − 2 sinh(θξ) sinh(θη)`, `R = θ³ sinh θ`. Every hyperbolic product is
/// scaled by `e^{−θ}` (numerator and denominator alike), so huge tensions cannot overflow.
fn exact_tension(xi: f64, theta: f64) -> (f64, f64, f64) {
    let eta = 1.0 - xi;
    // e^{−θ}·sinh(θξ)·sinh(θη) etc. with ξ + η = 1: products of (1 ∓ e^{−2θξ})(1 ∓ e^{−2θη})/4.
    let ea = (-2.0 * theta * xi).exp();
    let eb = (-2.0 * theta * eta).exp();
    let sa_m = -(-2.0 * theta * xi).exp_m1(); // 1 − e^{−2θξ}
    let sb_m = -(-2.0 * theta * eta).exp_m1();
    let ss = 0.25 * sa_m * sb_m; // sinh(θξ) sinh(θη) e^{−θ}
    let cs = 0.25 * (1.0 + ea) * sb_m; // cosh(θξ) sinh(θη) e^{−θ}
    let sc = 0.25 * sa_m * (1.0 + eb); // sinh(θξ) cosh(θη) e^{−θ}
    let cc = 0.25 * (1.0 + ea) * (1.0 + eb); // cosh(θξ) cosh(θη) e^{−θ}
    let e1 = (-2.0 * theta).exp();
    let sh = -0.5 * (-2.0 * theta).exp_m1(); // sinh θ e^{−θ}
    let ch = 0.5 * (1.0 + e1); // cosh θ e^{−θ}
    let xe = xi * eta;
    let p0 = 2.0 * xe * theta * sh - 2.0 * ss;
    let p1 = 2.0 * xe * (sh + theta * ch) - 2.0 * xi * cs - 2.0 * eta * sc;
    let p2 = 2.0 * xe * (2.0 * ch + theta * sh) - 2.0 * (xi * xi + eta * eta) * ss - 4.0 * xe * cc;
    let t2 = theta * theta;
    let r0 = t2 * theta * sh;
    let r1 = 3.0 * t2 * sh + t2 * theta * ch;
    let r2 = 6.0 * theta * sh + 6.0 * t2 * ch + t2 * theta * sh;
    let (g, g_theta, g_theta2) = quotient_with_derivatives(24.0, (p0, p1, p2), (r0, r1, r2));
    // u = −θ²: d/du = −(1/2θ) d/dθ, d²/du² = (G_θθ − G_θ/θ)/(4θ²).
    let first = -g_theta / (2.0 * theta);
    let second = (g_theta2 - g_theta / theta) / (4.0 * t2);
    (g, first, second)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fixed_terms_are_one_to_eight() {
        for terms in 1..=8 {
            assert_eq!(with_fixed_terms!(GuideSeries::Fourier(terms), N => N), Some(terms));
        }
        assert_eq!(with_fixed_terms!(GuideSeries::Fourier(9), N => N), None);
        assert_eq!(with_fixed_terms!(GuideSeries::Exact, N => N), None);
    }

    /// Near the bunton the sums stay in normal numbers (or exact zeros): a load point within
    /// 1e-100 of it is the bunton. Without that, at ξ ~ 1e-160 the squared sines are subnormal
    /// and every operation on them ~100× slower.
    #[test]
    fn sums_near_the_bunton_stay_in_normal_numbers() {
        for xi in [5e-324, 1e-310, 1e-200, 1e-160, 1e-155, 1e-101] {
            let station = Station::new(xi);
            for series in [GuideSeries::Fourier(3), GuideSeries::Fourier(999), GuideSeries::Exact] {
                let c = series.compliance(&station, 0.5, 0.1);
                for value in [c.g, c.h, c.dh_dq] {
                    assert!(value == 0.0 || value.is_normal(), "ξ = {xi:e}, {series:?}: {c:?}");
                }
            }
        }
        let near = GuideSeries::Fourier(3).compliance(&Station::new(1e-99), 0.5, 0.1);
        assert!(near.g > 0.0 && near.g.is_normal());
    }

    fn relative(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs().max(1e-300)
    }

    /// The N → ∞ closed form must agree with a long Fourier sum. The sum's truncation error
    /// is below Σ_{n>N} (96/π⁴)/n⁴ ≈ 0.33/N³ for g (and smaller for h), so N = 20 000 leaves
    /// ≈ 4e-14 absolute; 1e-10 relative is far above that and far below any physics effect.
    #[test]
    fn exact_agrees_with_long_fourier_sum_across_branches() {
        for &xi in &[0.05, 0.2, 0.37, 0.5, 0.81, 0.97] {
            let station = Station::new(xi);
            // net = p − q spans tension beyond the series edge, the series, and compression.
            for &(p, q) in &[
                (0.0, 0.0),
                (0.05, 0.0),
                (0.0, 0.09),
                (0.5, 0.0),
                (0.95, 0.0),
                (0.3, 2.0),
                (-5.0, 40.0),
                (0.9, 0.12),
            ] {
                let exact = GuideSeries::Exact.compliance(&station, p, q);
                let sum = GuideSeries::Fourier(20_000).compliance(&station, p, q);
                assert!(
                    relative(exact.g, sum.g) < 1e-10,
                    "g at ξ={xi} p={p} q={q}: {} vs {}",
                    exact.g,
                    sum.g
                );
                assert!(relative(exact.h, sum.h) < 1e-9, "h at ξ={xi} p={p} q={q}: {} vs {}", exact.h, sum.h);
                assert!(
                    relative(exact.dh_dq, sum.dh_dq) < 1e-7,
                    "h' at ξ={xi} p={p} q={q}: {} vs {}",
                    exact.dh_dq,
                    sum.dh_dq
                );
            }
        }
    }

    /// At zero net axial force the exact compliance is the textbook `16ξ²(1−ξ)²` (= ξ²η²l³/3EI).
    #[test]
    fn exact_limit_at_zero_net_force() {
        for &xi in &[0.1, 0.5, 0.73] {
            let c = exact_compliance(xi, 0.0);
            let expected = 16.0 * xi * xi * (1.0 - xi) * (1.0 - xi);
            assert!(relative(c.g, expected) < 1e-14);
        }
    }

    /// The branches of the closed form must join continuously at |u| = 1.
    #[test]
    fn exact_branches_join_at_series_edge() {
        for &xi in &[0.15, 0.5] {
            for &u in &[1.0f64, -1.0] {
                let net_inside = u * (1.0 - 1e-12) / (PI * PI);
                let net_outside = u * (1.0 + 1e-12) / (PI * PI);
                let a = exact_compliance(xi, net_inside);
                let b = exact_compliance(xi, net_outside);
                assert!(relative(a.g, b.g) < 1e-12);
                assert!(relative(a.h, b.h) < 1e-11);
                assert!(relative(a.dh_dq, b.dh_dq) < 1e-8);
            }
        }
    }

    /// Huge tension must neither overflow nor lose the answer: g → (48/θ²)·ξη as θ → ∞.
    #[test]
    fn exact_survives_huge_tension() {
        let c = exact_compliance(0.4, -1.0e7);
        assert!(c.g.is_finite() && c.h.is_finite() && c.dh_dq.is_finite());
        let theta2 = PI * PI * 1.0e7;
        let asymptote = 48.0 / theta2 * 0.4 * 0.6;
        assert!(relative(c.g, asymptote) < 1e-3);
    }

    /// `(sin πx, cos πx)` to ~1e-17: `πx` as a double-double (`π = PI + PI_LO`, the product's
    /// rounding error recovered exactly by a fused multiply-add), then the library's sine and
    /// cosine of the leading part, corrected to first order by the trailing part. (The plain
    /// `(PI * x).sin_cos()` carries the rounding of `PI * x`, up to ~3.5e-16 near x = 1.)
    fn accurate_sin_cos_pi(x: f64) -> (f64, f64) {
        const PI_LO: f64 = 1.224_646_799_147_353_2e-16;
        let hi = PI * x;
        let lo = PI.mul_add(x, -hi) + PI_LO * x;
        let (s, c) = hi.sin_cos();
        (s + c * lo, c - s * lo)
    }

    /// The reduced-range sine and cosine are within 2.5e-16 absolute (about two ulp of values
    /// ≤ 1; observed 2.2e-16) of an accurate reference over a dense grid of [0, 1] including
    /// the reduction boundaries.
    #[test]
    fn sin_cos_pi_matches_an_accurate_reference() {
        let mut points: Vec<f64> = (0..=100_000).map(|i| i as f64 / 100_000.0).collect();
        for edge in [1.0 / 32.0, 3.0 / 32.0, 0.25f64, 0.5, 0.75, 29.0 / 32.0] {
            points.extend([edge.next_down(), edge, edge.next_up()]);
        }
        for x in points {
            let (s, c) = sin_cos_pi(x);
            let (rs, rc) = accurate_sin_cos_pi(x);
            assert!((s - rs).abs() <= 2.5e-16 && (c - rc).abs() <= 2.5e-16, "x = {x}: {s} {c} vs {rs} {rc}");
        }
    }

    #[test]
    fn position_derivatives_match_central_differences() {
        // ∂g/∂ξ and ∂h/∂ξ at fixed q, for the unrolled sums (N = 3) and the general loop
        // (N = 12), at points away from the ends where ξ is clamped. δξ = 1e-6: truncation
        // ~1e-12, round-off ~1e-10 relative.
        for terms in [3, 12] {
            let series = GuideSeries::Fourier(terms);
            for &xi in &[0.1, 0.37, 0.5, 0.81] {
                let (p, q, dxi) = (0.4, 0.7, 1e-6);
                let up = series.compliance(&Station::new(xi + dxi), p, q);
                let down = series.compliance(&Station::new(xi - dxi), p, q);
                let mid = series.compliance(&Station::new(xi), p, q);
                let numeric_dg = (up.g - down.g) / (2.0 * dxi);
                let numeric_dh = (up.h - down.h) / (2.0 * dxi);
                let scale_g = mid.g / xi.min(1.0 - xi); // ∂g/∂ξ passes through 0 at midspan
                assert!((mid.dg_dxi - numeric_dg).abs() < 1e-8 * scale_g, "N={terms} ξ={xi}");
                let scale_h = mid.h / xi.min(1.0 - xi);
                assert!((mid.dh_dxi - numeric_dh).abs() < 1e-8 * scale_h, "N={terms} ξ={xi}");
            }
        }
    }

    /// Two stations computed side by side are the two computed alone, to the bit, across
    /// the branches of the reduction (each quarter of the span, its ends, the clamped outside).
    #[test]
    fn a_pair_of_stations_is_two_stations() {
        let positions = [
            -0.5,
            0.0,
            1e-101,
            1e-9,
            0.1,
            0.25,
            0.2500001,
            0.4,
            0.5,
            0.50001,
            0.75,
            0.9,
            1.0 - 1e-12,
            1.0,
            1.7,
        ];
        for &a in &positions {
            for &b in &positions {
                let pair = Station::pair([a, b]);
                for (station, xi) in pair.iter().zip([a, b]) {
                    let alone = Station::new(xi);
                    assert_eq!(
                        [station.xi, station.sin1, station.cos1].map(f64::to_bits),
                        [alone.xi, alone.sin1, alone.cos1].map(f64::to_bits),
                        "ξ = {xi} beside {a}, {b}"
                    );
                }
            }
        }
    }

    #[test]
    fn one_division_sums_equal_term_by_term_sums() {
        // The unrolled N ≤ 8 path inverts all λ_n from one product; the general path divides
        // term by term. Both must give the same compliance to round-off.
        let station = Station::new(0.2718);
        for q in [0.0, 0.3, 17.0, 1e9] {
            let fixed = fourier_fixed::<8, f64>(station.sin1, station.cos1, q - 0.6);
            let any = fourier_any(&station, 8, q - 0.6);
            for (a, b) in
                [(fixed.g, any.g), (fixed.h, any.h), (fixed.dh_dq, any.dh_dq), (fixed.dg_dxi, any.dg_dxi)]
            {
                assert!(relative(a, b) < 1e-14, "q={q}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn h_is_the_scaled_derivative_of_g() {
        // h = (96/π⁴)·(−∂g/∂q), checked by central differences for both representations.
        for series in [GuideSeries::Fourier(3), GuideSeries::Exact] {
            let station = Station::new(0.3);
            let (p, q, dq) = (0.4, 0.7, 1e-6);
            let up = series.compliance(&station, p, q + dq);
            let down = series.compliance(&station, p, q - dq);
            let mid = series.compliance(&station, p, q);
            let numeric_h = -NINETY_SIX_OVER_PI4 * (up.g - down.g) / (2.0 * dq);
            let numeric_dh = (up.h - down.h) / (2.0 * dq);
            assert!(relative(mid.h, numeric_h) < 1e-7);
            assert!(relative(mid.dh_dq, numeric_dh) < 1e-6);
        }
    }
}
