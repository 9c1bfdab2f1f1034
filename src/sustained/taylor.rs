//! The contacts' Taylor-series steps: the plates' paths as power series in time.
//!
//! In contact (undamped, a Fourier guide) a plate obeys `Y_j'' = Σ_k G_jk·F_k(τ)` with each
//! face's force `F = T̄(δ, ξ)` a smooth function of its penetration and position between events.
//! Written as series in `τ` about a step's start, `Y_j,k+2 = (G·F_k)_j / ((k+1)(k+2))`, and the
//! face's force series [`FaceSeries`] takes its order `k` from the penetration's order `k`,
//! which `Y` already has: the series of every plate and face follow order by order. A step is
//! then the series summed at its length, chosen from the last two coefficients so that the
//! next terms are below the tolerance; nothing is rejected, and every event is found on the
//! step's own polynomial (see [`Expansion::path`]).
//!
//! Against the Runge–Kutta–Nyström pair RKN6(4) at the same tolerance this takes 2.3× fewer
//! steps on the datum skip, and errs 2–8× less (BENCHMARKS.md): the path's radius of
//! convergence (set by the force law's complex singularities, short near a bunton, where the
//! total compliance `c_b + g` has zeros at complex `ξ` ~0.04 off the real axis) bounds the
//! step, not a method's error constants, and the step's error estimate is its own truncation,
//! not a lower-order companion's. It is used where the law's series exist: undamped contacts
//! (a dashpot's force needs the plate's velocity, which the Dormand–Prince path keeps) on a
//! Fourier guide (the exact guide's closed form has no recurrences here).

use crate::engine::compliance::{with_fixed_terms, Station};
use crate::engine::force::ForceLaw;
use crate::engine::force_series::{FaceSeries, Lane, Pair, SeriesStart};

/// The order of the plates' series (the faces' forces are taken to order `ORDER − 2`).
///
/// Higher orders lengthen a step only slowly (the radius of convergence bounds it) while a
/// step's cost grows like the square of the order: 12–16 took the fewest instructions per run
/// on the datum skip, 14 the fewest of those, and with the orders written out (`Kernel::order`)
/// 14 is still the fewest and the fastest, 16 within 1 % (BENCHMARKS.md).
pub(super) const ORDER: usize = 14;
/// The method's name in a result's `accuracy.method`, which carries the order.
pub(super) const METHOD: &str = "taylor_14";
const _: () = assert!(ORDER == 14, "METHOD names the order");

/// Coefficients of a plate's path over a step: `y(s) = Σ c_k·s^k`, `s = (τ − τ0)/h ∈ [0, 1]`.
pub type PathCoefficients = [f64; ORDER + 1];

/// `Σ c_k·s^k` and its derivative `Σ k·c_k·s^(k−1)`, by Horner's rule (a path and its rate).
#[inline(always)]
pub(super) fn power_sum_with_rate(c: &PathCoefficients, s: f64) -> (f64, f64) {
    let (mut value, mut rate) = (c[ORDER], ORDER as f64 * c[ORDER]);
    for k in (1..ORDER).rev() {
        value = value * s + c[k];
        rate = rate * s + k as f64 * c[k];
    }
    // (The rate was built one power short of the value.)
    (value * s + c[0], rate)
}

/// A loaded face at the step's start: what its series starts from.
#[derive(Clone, Copy)]
pub(super) struct FaceStart {
    /// The plate.
    pub plate: usize,
    /// `+1` towards guide A (`δ = Y − …`), `−1` towards B.
    pub sign: f64,
    /// Its load position in its span.
    pub station: Station,
    /// `δ` and `δ'`.
    pub penetration: f64,
    pub penetration_rate: f64,
    /// The tension ratio `q` of the law's solve there (order 0 of its series).
    pub tension: f64,
}

impl FaceStart {
    /// A slot no face fills (the lanes past a step's loaded faces are never read).
    pub const UNUSED: FaceStart = FaceStart {
        plate: 0,
        sign: 1.0,
        station: Station::BUNTON,
        penetration: 0.0,
        penetration_rate: 0.0,
        tension: 0.0,
    };
}

/// The series of a step from its start: the plates' paths in powers of `τ − τ0`.
pub(super) struct Expansion {
    /// `τ0`.
    pub tau: f64,
    /// `Y_j,k`, unscaled.
    pub plates: [[f64; ORDER + 1]; 2],
}

impl Expansion {
    /// Plate `j`'s position and velocity at `τ0 + t`.
    pub fn state_at(&self, j: usize, t: f64) -> (f64, f64) {
        power_sum_with_rate(&self.plates[j], t)
    }

    /// The plates' paths over `[τ0, τ0 + h]` in the step's own variable `s = t/h`, written
    /// into `paths` (a segment's own storage: the 240 bytes are not built elsewhere and copied).
    pub fn write_paths(&self, h: f64, paths: &mut [PathCoefficients; 2]) {
        for (path, plate) in paths.iter_mut().zip(&self.plates) {
            let mut scale = 1.0;
            path[0] = plate[0];
            for (c, &unscaled) in path.iter_mut().zip(plate).skip(1) {
                scale *= h;
                *c = unscaled * scale;
            }
        }
    }

    /// The longest step whose truncation errs by at most `position_tolerance` in each
    /// plate's position and `velocity_tolerance` in its velocity, judged by the last two
    /// terms (the next ones are smaller still once the terms fall geometrically, which they
    /// do within the radius of convergence), with a safety factor; and the error estimate of
    /// a step of length `h` in the same terms.
    pub fn step_bound(&self, plates: usize, position_tolerance: f64, velocity_tolerance: f64) -> f64 {
        // The plates share the tolerances: their largest coefficients decide.
        let largest = |k: usize| (0..plates).map(|j| self.plates[j][k].abs()).fold(0.0, f64::max);
        // The smallest of the four bounds, compared by their logarithms: one power taken.
        let mut log_bound = f64::INFINITY;
        for k in [ORDER - 1, ORDER] {
            let c = largest(k);
            if c > 0.0 {
                let kf = k as f64;
                // Position: c·h^k ≤ tolerance; velocity: k·c·h^(k−1) ≤ tolerance.
                let position = log2(position_tolerance / c) / kf;
                let velocity = log2(velocity_tolerance / (kf * c)) / (kf - 1.0);
                log_bound = log_bound.min(position).min(velocity);
            }
        }
        let bound = if log_bound.is_finite() { exp2(log_bound) } else { log_bound.max(0.0) };
        STEP_SAFETY * bound
    }

    /// The last term's size at `h` for plate `j`: position and velocity.
    pub fn truncation(&self, j: usize, h: f64) -> (f64, f64) {
        let c = self.plates[j][ORDER].abs() * h.powi(ORDER as i32 - 1);
        (c * h, ORDER as f64 * c)
    }
}

// The step bound's powers, `2^(log₂x / k)`, to ~1e-5 relative: a bound's precision (it is a
// judgement of where the terms fall below the tolerance, with a safety factor), at a fraction
// of `powf`'s cost, and arithmetic only, so the same on every machine.

/// `log₂ x` for `x > 0` (normal), to ~1e-5 absolute; −∞ for `x ≤ 0` (or subnormal), +∞ for
/// `x = ∞`, NaN for NaN.
fn log2(x: f64) -> f64 {
    if !(x >= f64::MIN_POSITIVE && x.is_finite()) {
        return if x.is_nan() {
            f64::NAN
        } else if x > 1.0 {
            f64::INFINITY
        } else {
            f64::NEG_INFINITY
        };
    }
    let bits = x.to_bits();
    let exponent = ((bits >> 52) & 0x7ff) as i64 - 1023;
    // The mantissa m ∈ [1, 2), centred: m = √2·(1 + t)/(1 − t) ⇒ ln m = ln √2 + 2·atanh t.
    let m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
    let t = (m - std::f64::consts::SQRT_2) / (m + std::f64::consts::SQRT_2);
    let t2 = t * t;
    let atanh = t * (1.0 + t2 * (1.0 / 3.0 + t2 * (0.2 + t2 / 7.0)));
    exponent as f64 + 0.5 + 2.0 * atanh * std::f64::consts::LOG2_E
}

/// `2^y`, to ~1e-7 relative, for |y| < 1000.
fn exp2(y: f64) -> f64 {
    // (Beyond ±1100 the answer is 0 or the largest power either way.)
    let y = y.clamp(-1100.0, 1100.0);
    let whole = super::floor_to_i64(y) as f64;
    let fraction = (y - whole) * std::f64::consts::LN_2; // e^fraction ∈ [1, 2)
                                                         // e^x = Σ x^n/n! to n = 10 (the rest < 5e-10 for x < ln 2), by Horner's rule.
    const INVERSE_FACTORIALS: [f64; 11] = {
        let mut table = [1.0; 11];
        let mut n = 1;
        while n < 11 {
            table[n] = table[n - 1] / n as f64;
            n += 1;
        }
        table
    };
    let sum = INVERSE_FACTORIALS.iter().rev().fold(0.0, |acc, &c| acc * fraction + c);
    let whole = whole.clamp(-1020.0, 1020.0) as i64;
    sum * f64::from_bits(((whole + 1023) as u64) << 52)
}

/// `1/((k + 1)(k + 2))`, which turns the force's order `k` into the path's order `k + 2`.
const DIVISORS: [f64; ORDER - 1] = {
    let mut table = [0.0; ORDER - 1];
    let mut k = 1;
    while k < ORDER - 1 {
        table[k] = 1.0 / ((k + 1) * (k + 2)) as f64;
        k += 1;
    }
    table
};

/// The factor a step's bound from its last two terms is taken at. Below 1 by a margin the
/// run relies on: a Taylor step is never rejected by its own error check (at 1 the bound's
/// rounding rejects it, and the next expansion sets the same bound again). 0.9 took 10 %
/// fewer steps on the datum skip for errors ~4× larger (BENCHMARKS.md).
const STEP_SAFETY: f64 = 0.8;

/// The series arithmetic of a guide of `N` Fourier terms: the loaded faces two by two on the
/// lanes of a [`Pair`] (the rigid skip's two plates in contact at once, 85 % of the datum
/// skip's steps; a face alone shares a pair with a copy of itself).
struct Kernel<const N: usize> {
    pairs: Box<[FaceSeries<N, Pair>; 2]>,
    /// Whether this processor has AVX2, which the kernel's copy for it needs (see
    /// [`Kernel::expand_avx2`]).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    avx2: bool,
}

/// Where a step's series start: the state `z` (`[y_top, y_bot, v_top, v_bot]`) and its
/// acceleration `a0` at `tau`, the loaded `faces`, the mobility `G` and the plates' `dξ/dτ`.
pub(super) struct StepStart<'a> {
    pub law: &'a ForceLaw,
    pub tau: f64,
    pub z: &'a [f64; 4],
    pub a0: [f64; 2],
    pub faces: &'a [FaceStart],
    pub mobility: &'a [[f64; 2]; 2],
    pub xi_rate: f64,
}

/// Where a step's loaded faces sit on the kernel's lanes: pair `i`, lane `l` is face
/// `2i + l`, or the pair's first face again (`counted` 0, so that its force is not added twice).
struct Lanes {
    pairs: usize,
    /// The face's plate, and the sign of its penetration (`+1` towards A; its force on the
    /// plate is opposite).
    plate_of: [[usize; 2]; 2],
    sign_of: [[f64; 2]; 2],
    counted: [[f64; 2]; 2],
    /// `δ'` at the start: the penetration's order 1.
    rates: [Pair; 2],
}

impl<const N: usize> Kernel<N> {
    /// Order `K` of every loaded face's force, from the penetration's order `K` (the plates'
    /// order `K`, found two orders before), and from it the plates' order `K + 2`.
    #[inline(always)]
    fn order<const K: usize>(
        &mut self,
        lanes: &Lanes,
        mobility: &[[f64; 2]; 2],
        y: &mut [[f64; ORDER + 1]; 2],
    ) {
        let mut plate_force = [0.0; 2];
        for i in 0..lanes.pairs {
            let [plate0, plate1] = lanes.plate_of[i];
            let [sign0, sign1] = lanes.sign_of[i];
            let penetration =
                if K == 1 { lanes.rates[i] } else { Pair::new(sign0 * y[plate0][K], sign1 * y[plate1][K]) };
            let [force0, force1] = self.pairs[i].next_order::<K>(penetration).lanes();
            // A face towards A pushes its plate towards −y, one towards B towards +y.
            plate_force[plate0] -= sign0 * force0;
            plate_force[plate1] -= lanes.counted[i][1] * sign1 * force1;
        }
        let divisor = DIVISORS[K];
        for j in 0..2 {
            let a = mobility[j][0] * plate_force[0] + mobility[j][1] * plate_force[1];
            y[j][K + 2] = a * divisor;
        }
    }
}

/// [`Kernel`] for any `N`: one virtual call per step.
pub(super) trait Expand {
    /// The series of a step from `start` into `expansion`.
    fn expand(&mut self, start: &StepStart<'_>, expansion: &mut Expansion);
    /// The tensions of the last expansion's `faces` loaded faces (in the order given) at
    /// `τ0 + t`, by their series: the warm starts of the solves at the step's end.
    fn tensions_at(&self, faces: usize, t: f64) -> [f64; 4];
}

impl<const N: usize> Expand for Kernel<N> {
    fn expand(&mut self, start: &StepStart<'_>, expansion: &mut Expansion) {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is set only where the processor has AVX2 (see `expander`).
            unsafe { self.expand_avx2(start, expansion) };
            return;
        }
        self.expand_here::<false>(start, expansion);
    }

    fn tensions_at(&self, faces: usize, t: f64) -> [f64; 4] {
        let t = Pair::splat(t);
        let mut tensions = [0.0; 4];
        for (pair, lanes) in self.pairs.iter().zip(tensions.chunks_exact_mut(2)).take(faces.div_ceil(2)) {
            let series = pair.tension(ORDER - 2);
            lanes.copy_from_slice(&series.iter().rev().fold(Pair::splat(0.0), |acc, &c| acc * t + c).lanes());
        }
        tensions
    }
}

impl<const N: usize> Kernel<N> {
    /// A kernel with no series yet; `avx2` only where the processor has AVX2.
    fn new(avx2: bool) -> Self {
        Kernel { pairs: Box::new(std::array::from_fn(|_| FaceSeries::default())), avx2 }
    }

    /// [`Expand::expand`] compiled for AVX2: the same operations, each its scalar or SSE2
    /// operation in the VEX encoding (three operands, so fewer register copies; nothing is
    /// fused or reordered), so the same bits to the last. ~15 % fewer instructions in the
    /// kernel (BENCHMARKS.md, eighteenth session).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx,avx2")]
    fn expand_avx2(&mut self, start: &StepStart<'_>, expansion: &mut Expansion) {
        self.expand_here::<true>(start, expansion);
    }

    /// The body of [`Expand::expand`], compiled into each caller's instruction set; `AVX2`
    /// picks the series' start compiled for the same.
    #[inline(always)]
    fn expand_here<const AVX2: bool>(&mut self, start: &StepStart<'_>, expansion: &mut Expansion) {
        let StepStart { law, tau, z, a0, faces, mobility, xi_rate } = *start;
        debug_assert!((1..=4).contains(&faces.len()));
        expansion.tau = tau;
        let y = &mut expansion.plates;
        for j in 0..2 {
            y[j][0] = z[j];
            y[j][1] = z[2 + j];
            // The start's acceleration is the node's own (the force law's solve there).
            y[j][2] = 0.5 * a0[j];
        }
        // Lane l of pair i is face 2i + l (or the pair's first face again).
        let pairs = faces.len().div_ceil(2);
        let lane_face = |i: usize, lane: usize| &faces[(2 * i + lane).min(faces.len() - 1)];
        for (i, series) in self.pairs.iter_mut().take(pairs).enumerate() {
            let pick =
                |field: fn(&FaceStart) -> f64| Pair::new(field(lane_face(i, 0)), field(lane_face(i, 1)));
            let at = SeriesStart {
                xi: pick(|f| f.station.xi),
                sin1: pick(|f| f.station.sin_cos().0),
                cos1: pick(|f| f.station.sin_cos().1),
                penetration: pick(|f| f.penetration),
                tension: pick(|f| f.tension),
            };
            #[cfg(target_arch = "x86_64")]
            if AVX2 {
                // SAFETY: `AVX2` is true only in the kernel's copy for AVX2 (`expand_avx2`),
                // which runs only where the processor has it.
                unsafe { series.start_avx2(law, &at, xi_rate, ORDER - 2) };
                continue;
            }
            series.start(law, &at, xi_rate, ORDER - 2);
        }
        // Per lane of each pair: its face's plate, the sign of its penetration (and of its force
        // on the plate, opposite), and whether it is a face of its own (not a copy).
        let lanes = Lanes {
            pairs,
            plate_of: std::array::from_fn(|i| std::array::from_fn(|l| lane_face(i, l).plate)),
            sign_of: std::array::from_fn(|i| std::array::from_fn(|l| lane_face(i, l).sign)),
            counted: std::array::from_fn(|i| {
                std::array::from_fn(|l| if 2 * i + l < faces.len() { 1.0 } else { 0.0 })
            }),
            rates: std::array::from_fn(|i| {
                Pair::new(lane_face(i, 0).penetration_rate, lane_face(i, 1).penetration_rate)
            }),
        };
        // The orders one after the other, each with its own constant (see `next_order`).
        macro_rules! orders {
            ($($order:literal)+) => { $(self.order::<$order>(&lanes, mobility, y);)+ };
        }
        const _: () = assert!(ORDER - 2 == 12, "the orders written out are the force's 1..=ORDER − 2");
        orders!(1 2 3 4 5 6 7 8 9 10 11 12);
    }
}

/// Whether the processor has AVX2 (the kernel's faster copy; the answers are the same).
fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The expander of `law`'s guide, or `None` where the law has no series here (the exact
/// guide, or more terms than are compiled for).
pub(super) fn expander(law: &ForceLaw) -> Option<Box<dyn Expand>> {
    fn boxed<const N: usize>() -> Box<dyn Expand> {
        Box::new(Kernel::<N>::new(has_avx2()))
    }
    with_fixed_terms!(law.series, N => boxed::<N>())
}

impl Expansion {
    /// An empty expansion (no step yet).
    pub fn new() -> Self {
        Expansion { tau: f64::NAN, plates: [[0.0; ORDER + 1]; 2] }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::compliance::GuideSeries;
    use crate::engine::force::beta_from_k_bar;

    /// The kernel's copy for AVX2 (where this processor has it) and the baseline's give the
    /// same series to the bit: the dispatch changes the speed, never an answer.
    #[test]
    fn the_avx2_kernel_is_the_baseline_to_the_bit() {
        if !has_avx2() {
            return; // (Only the baseline runs here: nothing to compare.)
        }
        let law = ForceLaw {
            r: 61.663,
            p: 0.3,
            beta: beta_from_k_bar(Some(4.812)),
            series: GuideSeries::Fourier(3),
        };
        let face = |plate: usize, sign: f64, xi: f64, penetration: f64, penetration_rate: f64| {
            let station = Station::new(xi);
            let mut hint = 0.0;
            let tension = law.solve(&station, penetration, &mut hint).tension;
            FaceStart { plate, sign, station, penetration, penetration_rate, tension }
        };
        // Two plates in contact (one pair), then a third face (a pair with a copy of itself).
        let faces =
            [face(0, 1.0, 0.47, 0.8, 1.3), face(1, 1.0, 0.503, 0.2, -0.4), face(1, -1.0, 0.503, 0.05, 0.7)];
        let mobility = [[1.0, -0.485], [-0.485, 1.0]];
        for count in 1..=faces.len() {
            let start = StepStart {
                law: &law,
                tau: 3.0,
                z: &[0.1, -0.02, 1.3, -0.4],
                a0: [-0.7, 0.3],
                faces: &faces[..count],
                mobility: &mobility,
                xi_rate: 0.2745,
            };
            let expand = |avx2: bool| {
                let mut kernel = Kernel::<3>::new(avx2);
                let mut expansion = Expansion::new();
                kernel.expand(&start, &mut expansion);
                (expansion.plates, kernel.tensions_at(count, 0.01))
            };
            let ((fast, fast_tensions), (baseline, baseline_tensions)) = (expand(true), expand(false));
            let bits = |plates: &[[f64; ORDER + 1]; 2]| plates.map(|c| c.map(f64::to_bits));
            assert_eq!(bits(&fast), bits(&baseline), "{count} faces");
            assert_eq!(fast_tensions.map(f64::to_bits), baseline_tensions.map(f64::to_bits));
            assert!(fast.iter().flatten().all(|c| c.is_finite()) && fast[0][ORDER] != 0.0);
        }
    }

    #[test]
    fn the_bound_s_powers_are_powf_s_to_their_precision() {
        for &x in &[1e-300, 3.7e-20, 1e-9, 0.5, 1.0, 2.0, 7.3e5, 1e200] {
            for &k in &[13.0, 14.0, 19.0, 20.0] {
                let (fast, exact) = (exp2(log2(x) / k), f64::powf(x, 1.0 / k));
                assert!((fast / exact - 1.0).abs() < 1e-5, "{x} {k}: {fast} against {exact}");
            }
        }
        assert_eq!(log2(0.0), f64::NEG_INFINITY);
        assert_eq!(log2(f64::INFINITY), f64::INFINITY);
        assert!(log2(f64::NAN).is_nan());
    }
}
