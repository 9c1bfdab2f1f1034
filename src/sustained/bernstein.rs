//! Where a step's path can change sign: the Bernstein form of a plate's path along a step (a
//! Runge–Kutta step's quintic Hermite, or a Taylor step's own polynomial).
//!
//! The integrator checks a face's penetration at the quarter points of each step; a grazing
//! contact that begins and ends between two of them (or a contact that lets go and strikes
//! again between them) would be stepped over. Written in the Bernstein basis on `[0, 1]`, a
//! polynomial lies within the convex hull of its control points: if every control point of
//! the penetration is ≤ 0, so is the penetration along the whole piece. Halving a piece (de
//! Casteljau) gives the control points of each half, which close in on the polynomial, so a
//! search from the left finds the first piece on which it becomes positive, or proves there is
//! none — down to pieces of `2^−MAX_DEPTH` of a step, below which a touch is not resolved
//! (its penetration is then below ~1e-8 of the plate's excursion along the step).

/// Halvings before a piece is too short to look into (1/4096 of a step).
pub(crate) const MAX_DEPTH: u32 = 12;

/// The Bernstein coefficients on `[0, 1]` of the quintic Hermite with value, first and second
/// derivative `p0, d0, a0` at 0 and `p1, d1, a1` at 1 (derivatives with respect to `s`).
pub(crate) fn quintic_hermite(p0: f64, d0: f64, a0: f64, p1: f64, d1: f64, a1: f64) -> [f64; 6] {
    // P'(0) = 5(b1 − b0), P''(0) = 20(b2 − 2b1 + b0), and the mirror images at 1.
    [p0, p0 + d0 / 5.0, p0 + 2.0 * d0 / 5.0 + a0 / 20.0, p1 - 2.0 * d1 / 5.0 + a1 / 20.0, p1 - d1 / 5.0, p1]
}

/// The Bernstein coefficients on `[0, 1]` of the polynomial `Σ c_k·s^k` of degree `M − 1`:
/// `b_i = Σ_{k ≤ i} C(i, k)/C(M−1, k)·c_k`, the weights from [`power_to_bernstein`].
pub(crate) fn from_power<const M: usize>(c: &[f64; M], weights: &[[f64; M]; M]) -> [f64; M] {
    std::array::from_fn(|i| weights[i][..=i].iter().zip(&c[..=i]).map(|(w, x)| w * x).sum())
}

/// The weights `C(i, k)/C(M−1, k)` of [`from_power`] (row `i`, column `k ≤ i`).
pub(crate) const fn power_to_bernstein<const M: usize>() -> [[f64; M]; M] {
    let degree = M - 1;
    let mut weights = [[0.0; M]; M];
    let mut i = 0;
    while i < M {
        // C(i, k)/C(degree, k) = Π_{m<k} (i − m)/(degree − m).
        let mut k = 0;
        let mut ratio = 1.0;
        while k <= i {
            weights[i][k] = ratio;
            ratio = ratio * (i - k) as f64 / (degree - k) as f64;
            k += 1;
        }
        i += 1;
    }
    weights
}

/// The control points of the polynomial on `[0, s]` and on `[s, 1]` (de Casteljau).
pub(crate) fn split<const M: usize>(b: &[f64; M], s: f64) -> ([f64; M], [f64; M]) {
    let mut work = *b;
    let mut left = [0.0; M];
    let mut right = [0.0; M];
    for level in 0..M {
        left[level] = work[0];
        right[M - 1 - level] = work[M - 1 - level];
        for i in 0..M - 1 - level {
            work[i] = work[i] + s * (work[i + 1] - work[i]);
        }
    }
    (left, right)
}

/// The first piece `(s_a, s_b)` of `[0, 1]`, found by halving from the left, at whose end the
/// polynomial is positive while it is ≤ 0 everywhere before the piece and that `accept` takes,
/// or `None` if there is none (pieces of `2^−MAX_DEPTH` whose ends are both ≤ 0 are taken as
/// ≤ 0). The caller locates the root inside the piece; a piece it refuses (its own evaluation
/// disagrees at a rounding level) does not stop the search.
pub(crate) fn first_positive<const M: usize>(
    b: &[f64; M],
    accept: &mut impl FnMut(f64, f64) -> bool,
) -> Option<(f64, f64)> {
    fn search<const M: usize>(
        b: &[f64; M],
        from: f64,
        to: f64,
        depth: u32,
        accept: &mut impl FnMut(f64, f64) -> bool,
    ) -> Option<(f64, f64)> {
        if b.iter().all(|&c| c <= 0.0) {
            return None;
        }
        if depth == MAX_DEPTH {
            return (b[M - 1] > 0.0 && accept(from, to)).then_some((from, to));
        }
        let middle = 0.5 * (from + to);
        let (left, right) = split(b, 0.5);
        search(&left, from, middle, depth + 1, accept)
            .or_else(|| search(&right, middle, to, depth + 1, accept))
    }
    search(b, 0.0, 1.0, 0, accept)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The polynomial of control points `b` at `s` (de Casteljau).
    fn value<const M: usize>(b: &[f64; M], s: f64) -> f64 {
        split(b, s).1[0]
    }

    #[test]
    fn the_hermite_form_interpolates_its_data() {
        let b = quintic_hermite(0.3, -1.2, 4.0, -0.7, 2.5, -3.0);
        let h = 1e-5;
        assert!((value(&b, 0.0) - 0.3).abs() < 1e-15 && (value(&b, 1.0) + 0.7).abs() < 1e-15);
        let slope0 = (value(&b, h) - value(&b, 0.0)) / h;
        let slope1 = (value(&b, 1.0) - value(&b, 1.0 - h)) / h;
        assert!((slope0 + 1.2).abs() < 1e-3 && (slope1 - 2.5).abs() < 1e-3, "{slope0} {slope1}");
        let curvature0 = (value(&b, 2.0 * h) - 2.0 * value(&b, h) + value(&b, 0.0)) / (h * h);
        assert!((curvature0 - 4.0).abs() < 1e-2, "{curvature0}");
    }

    #[test]
    fn the_power_form_converts_to_the_same_polynomial() {
        let c = [0.3, -1.0, 2.5, 0.7, -4.0, 1.5, 0.25, -0.125];
        let b = from_power(&c, &power_to_bernstein());
        for k in 0..=10 {
            let s = k as f64 / 10.0;
            let expected = c.iter().rev().fold(0.0, |acc, &x| acc * s + x);
            assert!((split(&b, s).1[0] - expected).abs() < 1e-13, "{s}");
        }
    }

    #[test]
    fn halves_describe_the_same_polynomial() {
        let b = [0.1, -2.0, 3.0, 0.5, -1.0, 0.2];
        let (left, right) = split(&b, 0.3);
        for k in 0..=10 {
            let s = k as f64 / 10.0;
            assert!((value(&left, s) - value(&b, 0.3 * s)).abs() < 1e-14);
            assert!((value(&right, s) - value(&b, 0.3 + 0.7 * s)).abs() < 1e-14);
        }
    }

    #[test]
    fn a_touch_between_the_quarter_points_is_found_and_a_miss_is_proved() {
        // Negative at 0, ¼, ½, ¾ and 1, positive only around s = 0.6: −(s − 0.6)² + 0.001.
        let p = |s: f64| -(s - 0.6) * (s - 0.6) + 0.001;
        assert!([0.0, 0.25, 0.5, 0.75, 1.0].iter().all(|&s| p(s) < 0.0));
        // As a quintic Hermite: the data at both ends.
        let b = quintic_hermite(p(0.0), 1.2, -2.0, p(1.0), -0.8, -2.0);
        let (from, to) = first_positive(&b, &mut |_, _| true).expect("the touch is seen");
        assert!(value(&b, from) <= 0.0 && value(&b, to) > 0.0);
        let root = 0.6 - 0.001f64.sqrt();
        assert!(from <= root && root <= to && to - from <= 1.0 / 4096.0 + 1e-15, "{from} {to}");
        // 0.001 lower and the parabola never reaches 0: nothing.
        let b = quintic_hermite(p(0.0) - 0.002, 1.2, -2.0, p(1.0) - 0.002, -0.8, -2.0);
        assert_eq!(first_positive(&b, &mut |_, _| true), None);
        // A refused piece does not end the search: the next one is offered.
        let b = quintic_hermite(p(0.0), 1.2, -2.0, p(1.0), -0.8, -2.0);
        let mut offered = 0;
        let found = first_positive(&b, &mut |_, _| {
            offered += 1;
            offered == 2
        });
        let (from, _) = found.expect("the second piece");
        assert!(offered == 2 && from > root, "{from}");
    }
}
