//! The two guide strings: where each guide's face is at every height (sustained.md §2).
//!
//! A guide face is offset from its nominal line by `e(k)` at bunton level `k` and is straight
//! between levels, as installed. Offsets are positive towards the skip's `+y` (towards guide
//! A) for both guides, so a positive `e_A` moves A away from the skip and a positive `e_B`
//! moves B towards it: `δ_A = y − c_A − e_A`, `δ_B = −y − c_B + e_B`.
//!
//! Generated offsets are independent Gaussians of the given RMS, guide A then guide B, drawn
//! from the ChaCha8 stream numbered by the level (the level's two's-complement bits) of a
//! generator seeded with the request's seed: the offset of a level depends only on the seed
//! and the level, so a longer run or the other model sees the same shaft. The crates are
//! pinned exactly in Cargo.toml: their documented value stability holds within a version.

use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::request::Misalignment;
use super::sides::Guide;

/// The guide faces' offsets, in units of the length scale `sqrt(I/A)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Shaft {
    /// Level of the first entries.
    first_level: i64,
    /// Offsets of guide A at the levels `first_level..`, dimensionless.
    a: Vec<f64>,
    /// Offsets of guide B.
    b: Vec<f64>,
}

/// The offsets in metres at levels `lowest..=highest` of a generated shaft (guide A, guide B).
pub fn generated_offsets(rms_m: f64, seed: u64, lowest: i64, highest: i64) -> (Vec<f64>, Vec<f64>) {
    let mut a = Vec::new();
    let mut b = Vec::new();
    let normal = Normal::new(0.0, rms_m).ok();
    for level in lowest..=highest {
        match normal {
            Some(normal) if rms_m > 0.0 => {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                rng.set_stream(level as u64);
                a.push(normal.sample(&mut rng));
                b.push(normal.sample(&mut rng));
            }
            _ => {
                a.push(0.0);
                b.push(0.0);
            }
        }
    }
    (a, b)
}

impl Shaft {
    /// The shaft of `misalignment` over levels `lowest..=highest`, scaled by `length_m`.
    pub fn new(misalignment: &Misalignment, lowest: i64, highest: i64, length_m: f64) -> Self {
        let (first_level, a, b) = match misalignment {
            Misalignment::None => (lowest, Vec::new(), Vec::new()),
            Misalignment::Generated { rms_m, seed } => {
                let (a, b) = generated_offsets(*rms_m, *seed, lowest, highest);
                (lowest, a, b)
            }
            Misalignment::Table { first_level, a_m, b_m } => (*first_level, a_m.clone(), b_m.clone()),
        };
        let scale = |v: Vec<f64>| v.into_iter().map(|e| e / length_m).collect();
        Shaft { first_level, a: scale(a), b: scale(b) }
    }

    /// Whether every offset is zero (straight guides).
    pub fn is_straight(&self) -> bool {
        self.a.iter().chain(&self.b).all(|&e| e == 0.0)
    }

    /// The offset of `guide` at bunton level `level` (the table's end values held beyond it).
    pub fn at_level(&self, guide: Guide, level: i64) -> f64 {
        let values = match guide {
            Guide::A => &self.a,
            Guide::B => &self.b,
        };
        if values.is_empty() {
            return 0.0;
        }
        let index = (level - self.first_level).clamp(0, values.len() as i64 - 1) as usize;
        values[index]
    }

    /// The offset of `guide` at position `xi` (spans above level 0) on span `span`'s straight
    /// piece, and its slope `de/dξ` there. `span` is given, not taken from `xi`, so that a
    /// step lying in one span uses that span's piece even where round-off puts its end a hair
    /// beyond the bunton.
    #[inline]
    pub fn on_span(&self, guide: Guide, span: i64, xi: f64) -> (f64, f64) {
        if self.a.is_empty() {
            return (0.0, 0.0);
        }
        let below = self.at_level(guide, span);
        let slope = self.at_level(guide, span + 1) - below;
        (below + slope * (xi - span as f64), slope)
    }

    /// The largest `|de/dξ|` of `guide` over spans `first..=last` (0 for straight guides;
    /// infinite for more than a few spans, which no bound is wanted for).
    pub fn slope_bound(&self, guide: Guide, first: i64, last: i64) -> f64 {
        if self.a.is_empty() {
            return 0.0;
        }
        if last < first || last - first > 4 {
            return f64::INFINITY;
        }
        (first..=last)
            .map(|span| (self.at_level(guide, span + 1) - self.at_level(guide, span)).abs())
            .fold(0.0, f64::max)
    }

    /// The narrowest free play between the two guides' faces at levels `levels`: the level and
    /// `C_A + C_B + e_A − e_B` there (dimensionless; `clearance` is `[C_A, C_B]`), the distance
    /// from guide B's face to guide A's. The faces are straight between levels, so nowhere
    /// between two levels is it narrower than at one of them. `None` for no levels.
    pub fn narrowest_free_play(
        &self,
        clearance: [f64; 2],
        levels: impl IntoIterator<Item = i64>,
    ) -> Option<(i64, f64)> {
        levels
            .into_iter()
            .map(|level| {
                let free_play = clearance[0] + clearance[1] + self.at_level(Guide::A, level)
                    - self.at_level(Guide::B, level);
                (level, free_play)
            })
            .reduce(|narrowest, this| if this.1 < narrowest.1 { this } else { narrowest })
    }

    /// The offset at `xi` on the span containing it.
    #[inline]
    pub fn at(&self, guide: Guide, xi: f64) -> (f64, f64) {
        self.on_span(guide, super::floor_to_i64(xi), xi)
    }
}
