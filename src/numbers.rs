//! How numbers are written for people (in reports and in the messages of invalid inputs), and
//! how an input number is made canonical before it is hashed into an id.

/// `v` to six significant digits, trailing zeros dropped, in exponent form outside [1e-3, 1e6)
/// (`1.23400e5` → `1.234e5`). For finite `v`; the callers say what a non-finite value reads as
/// (a report's dash, a message's `inf`).
pub fn six_significant(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e6).contains(&a) {
        let s = format!("{v:.5e}");
        return match s.split_once('e') {
            Some((m, e)) if m.contains('.') => {
                format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
            }
            _ => s,
        };
    }
    let decimals = (5 - a.log10().floor() as i32).clamp(0, 8) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// `v` with −0 folded into +0 (every other value, NaN included, unchanged: `x + 0.0` is `x`
/// for every `x` but −0). An input of −0 is the input 0 — the same shaft, the same run — but
/// the two differ in their bits, which is what a stable id hashes; so every accepted input
/// number is folded once, where it is checked, and the two requests get one id and one
/// cached result.
#[inline]
pub fn fold_negative_zero(v: f64) -> f64 {
    v + 0.0
}
