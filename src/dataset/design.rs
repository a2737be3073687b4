//! Sampling: distributions over declared parameters, the campaign design (i.i.d., Latin
//! hypercube, scrambled Sobol) and per-sample random streams.
//!
//! Every random number a sample uses comes from ChaCha20 seeded by SHA-256 of
//! (campaign seed, sample index, purpose), so a row is reproducible from those two
//! numbers on any machine, thread count or shard layout.

use rand_chacha::ChaCha20Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use sha2::{Digest, Sha256};

/// The stream for one purpose of one sample.
pub fn stream(campaign_seed: u64, index: u64, purpose: &str) -> ChaCha20Rng {
    let mut h = Sha256::new();
    h.update(b"morphgen-v1");
    h.update(campaign_seed.to_le_bytes());
    h.update(index.to_le_bytes());
    h.update(purpose.as_bytes());
    let digest: [u8; 32] = h.finalize().into();
    ChaCha20Rng::from_seed(digest)
}

/// The 64-bit seed reported for a sample (its design stream's first word).
pub fn sample_seed(campaign_seed: u64, index: u64) -> u64 {
    stream(campaign_seed, index, "seed").next_u64()
}

/// Uniform in [0, 1) with 53 random bits.
pub fn unit(rng: &mut ChaCha20Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Design {
    Iid,
    Lhs,
    Sobol,
    /// One row of a design table per sample (no random numbers).
    Table,
}

impl Design {
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "iid" => Some(Design::Iid),
            "lhs" => Some(Design::Lhs),
            "sobol" => Some(Design::Sobol),
            "table" => Some(Design::Table),
            _ => None,
        }
    }
}

/// Voxels a voxel-map sampler ties together.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Symmetry {
    None,
    /// Row j equals row n_y − 1 − j (mirror about mid-thickness).
    Thickness,
    /// Column i equals column n_x − 1 − i (mirror about mid-length).
    Length,
}

/// Letters and their probabilities (summing to 1) of a voxel-map sampler.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Letters {
    pub letters: Vec<char>,
    pub probs: Vec<f64>,
}

impl Letters {
    /// The letter of u ∈ [0, 1) through the cumulative probabilities.
    pub fn pick(&self, u: f64) -> char {
        let mut acc = 0.0;
        for (c, p) in self.letters.iter().zip(&self.probs) {
            acc += p;
            if u < acc {
                return *c;
            }
        }
        // Round-off can leave the sum a little below 1: the last letter with p > 0.
        self.letters.iter().zip(&self.probs).rev().find(|(_, p)| **p > 0.0).map_or(self.letters[0], |(c, _)| *c)
    }

    /// A letter other than `prev`, from the others' renormalised probabilities (`prev`
    /// itself when no other letter has p > 0).
    pub fn pick_other(&self, prev: char, u: f64) -> char {
        let rest: f64 = self.letters.iter().zip(&self.probs).filter(|(c, _)| **c != prev).map(|(_, p)| p).sum();
        if rest <= 0.0 {
            return prev;
        }
        let mut acc = 0.0;
        let mut last = prev;
        for (c, p) in self.letters.iter().zip(&self.probs).filter(|(c, p)| **c != prev && **p > 0.0) {
            acc += p / rest;
            last = *c;
            if u < acc {
                return *c;
            }
        }
        last
    }
}

/// A distribution on one parameter, in SI.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub enum Distribution {
    Uniform {
        low: f64,
        high: f64,
    },
    LogUniform {
        low: f64,
        high: f64,
    },
    /// Normal(mean, std) truncated to [low, high].
    TruncatedNormal {
        mean: f64,
        std: f64,
        low: f64,
        high: f64,
    },
    /// One of the listed values (reals, integers or strings: kept as TOML values).
    Choice(Vec<toml::Value>),
    /// Integers in [low, high], equally likely.
    Integer {
        low: i64,
        high: i64,
    },
    /// `n` equally spaced reals from low to high (both included).
    Grid {
        low: f64,
        high: f64,
        n: usize,
    },
    /// A voxel map of `rows` × `cols` voxels, each free voxel drawn from `letters` with
    /// one design coordinate (so Sobol/LHS stratify over all of them); `symmetry` ties
    /// voxels, `uniform_rows` makes each row one letter.
    CategoricalGrid {
        letters: Letters,
        rows: usize,
        cols: usize,
        symmetry: Symmetry,
        uniform_rows: bool,
    },
    /// A voxel map whose rows are runs of equal voxels along x: run lengths geometric
    /// with mean `mean_run` voxels (cut at the row's end); the first run's letter drawn
    /// from `letters`, each next one from the other letters in proportion to their
    /// probabilities, so a run ends where its letter changes. Drawn from the sample's own
    /// stream.
    CategoricalRuns {
        letters: Letters,
        rows: usize,
        cols: usize,
        mean_run: f64,
        symmetry: Symmetry,
    },
    /// One real per voxel, each drawn from `element` with its own design coordinate.
    PerVoxel {
        element: Box<Distribution>,
        len: usize,
    },
}

/// Output of a distribution: a real or a TOML value for choices/integers; a voxel map
/// (rows bottom first) or one real per voxel.
#[derive(Clone, Debug, PartialEq)]
pub enum Draw {
    Real(f64),
    Value(toml::Value),
    Codes(Vec<String>),
    Reals(Vec<f64>),
}

/// Free rows and columns of a map under `symmetry` (the others are mirrors).
fn free(rows: usize, cols: usize, symmetry: Symmetry) -> (usize, usize) {
    match symmetry {
        Symmetry::None => (rows, cols),
        Symmetry::Thickness => (rows.div_ceil(2), cols),
        Symmetry::Length => (rows, cols.div_ceil(2)),
    }
}

/// The full map from its free part (`free[j][i]`, j < free rows, i < free columns).
fn mirrored(free_part: Vec<Vec<char>>, rows: usize, cols: usize, symmetry: Symmetry) -> Vec<String> {
    (0..rows)
        .map(|j| {
            let fj = if symmetry == Symmetry::Thickness { j.min(rows - 1 - j) } else { j };
            (0..cols)
                .map(|i| {
                    let fi = if symmetry == Symmetry::Length { i.min(cols - 1 - i) } else { i };
                    free_part[fj][fi.min(free_part[fj].len() - 1)]
                })
                .collect()
        })
        .collect()
}

impl Distribution {
    /// Design coordinates the distribution consumes.
    pub fn dims(&self) -> usize {
        match self {
            Distribution::CategoricalGrid { rows, cols, symmetry, uniform_rows, .. } => {
                let (r, c) = free(*rows, *cols, *symmetry);
                if *uniform_rows { r } else { r * c }
            }
            Distribution::CategoricalRuns { .. } => 0,
            Distribution::PerVoxel { len, .. } => *len,
            _ => 1,
        }
    }

    /// The draw at design coordinates `u` (`dims()` of them); `rng` is the sample's own
    /// stream for the distributions that draw beyond them.
    pub fn draw(&self, u: &[f64], rng: &mut dyn FnMut() -> f64) -> Draw {
        match self {
            Distribution::CategoricalGrid { letters, rows, cols, symmetry, uniform_rows } => {
                let (r, c) = free(*rows, *cols, *symmetry);
                let part = (0..r)
                    .map(|j| {
                        if *uniform_rows {
                            vec![letters.pick(u[j]); c]
                        } else {
                            (0..c).map(|i| letters.pick(u[j * c + i])).collect()
                        }
                    })
                    .collect();
                Draw::Codes(mirrored(part, *rows, *cols, *symmetry))
            }
            Distribution::CategoricalRuns { letters, rows, cols, mean_run, symmetry } => {
                let (r, c) = free(*rows, *cols, *symmetry);
                // P(run = k) = (1 − q)^(k−1) q with q = 1/mean_run: mean `mean_run`.
                let q = 1.0 / mean_run;
                let part = (0..r)
                    .map(|_| {
                        let mut row: Vec<char> = Vec::with_capacity(c);
                        while row.len() < c {
                            let letter = match row.last() {
                                Some(prev) => letters.pick_other(*prev, rng()),
                                None => letters.pick(rng()),
                            };
                            let len = if q >= 1.0 {
                                1
                            } else {
                                1 + ((1.0 - rng()).ln() / (1.0 - q).ln()).floor().min(c as f64) as usize
                            };
                            row.extend(std::iter::repeat_n(letter, len.min(c - row.len())));
                        }
                        row
                    })
                    .collect();
                Draw::Codes(mirrored(part, *rows, *cols, *symmetry))
            }
            Distribution::PerVoxel { element, .. } => Draw::Reals(
                u.iter()
                    .map(|&x| match element.quantile(x) {
                        Draw::Real(v) => v,
                        _ => f64::NAN,
                    })
                    .collect(),
            ),
            d => d.quantile(u[0]),
        }
    }

    /// Maps u ∈ [0, 1) through the inverse CDF (one-coordinate distributions).
    pub fn quantile(&self, u: f64) -> Draw {
        match self {
            Distribution::Uniform { low, high } => Draw::Real(low + u * (high - low)),
            Distribution::LogUniform { low, high } => Draw::Real((low.ln() + u * (high.ln() - low.ln())).exp()),
            Distribution::TruncatedNormal { mean, std, low, high } => {
                let (a, b) = (normal_cdf((low - mean) / std), normal_cdf((high - mean) / std));
                let p = (a + u * (b - a)).clamp(1e-300, 1.0 - 1e-16);
                Draw::Real((mean + std * normal_quantile(p)).clamp(*low, *high))
            }
            Distribution::Choice(v) => Draw::Value(v[((u * v.len() as f64) as usize).min(v.len() - 1)].clone()),
            Distribution::Integer { low, high } => {
                let n = (high - low + 1) as f64;
                Draw::Value(toml::Value::Integer(low + ((u * n) as i64).min(high - low)))
            }
            Distribution::Grid { low, high, n } => {
                let k = ((u * *n as f64) as usize).min(n - 1);
                let t = if *n == 1 { 0.0 } else { k as f64 / (*n - 1) as f64 };
                Draw::Real(low + t * (high - low))
            }
            // A voxel map at one corner of its box (every coordinate u), for checks that
            // try the ends of each sampled range.
            d => d.draw(&vec![u; d.dims()], &mut || u),
        }
    }
}

/// Standard normal CDF, Φ(x) = erfc(−x/√2)/2 with libm's erfc (accurate in the tails,
/// where 1 − erf would cancel).
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
}

/// Inverse standard normal CDF (Acklam's rational approximation, relative error
/// < 1.2e-9).
#[allow(clippy::excessive_precision)] // published coefficients, kept as printed
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383577518672690e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] =
        [-5.447609879822406e1, 1.615858368580409e2, -1.556989798598866e2, 6.680131188771972e1, -1.328068155288572e1];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [7.784695709041462e-3, 3.224671290700398e-1, 2.445134137142996, 3.754408661907416];
    let pl = 0.02425;
    if p < pl {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - pl {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        let q = (-2.0 * (1.0 - p).ln()).sqrt();
        -(((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    }
}

/// The design coordinates u ∈ [0, 1)^d of sample `index` out of `n`.
pub fn coordinates(design: Design, campaign_seed: u64, index: u64, n: u64, dims: usize) -> Vec<f64> {
    match design {
        Design::Iid => {
            let mut rng = stream(campaign_seed, index, "design");
            (0..dims).map(|_| unit(&mut rng)).collect()
        }
        Design::Lhs => {
            let mut jitter = stream(campaign_seed, index, "design");
            (0..dims)
                .map(|d| {
                    let stratum = lhs_permutation_value(campaign_seed, d, index, n);
                    (stratum as f64 + unit(&mut jitter)) / n as f64
                })
                .collect()
        }
        Design::Table => Vec::new(),
        Design::Sobol => {
            // Owen-scrambled Sobol (sobol_burley) needs a 32-bit index and seed.
            let seed = (campaign_seed ^ (campaign_seed >> 32)) as u32;
            (0..dims).map(|d| sobol_burley::sample(index as u32, d as u32, seed) as f64).collect()
        }
    }
}

/// π_d(index) for a random permutation π_d of 0..n, evaluated without building π:
/// a keyed bijection on [0, n) by cycle-walking a 4-round Feistel network over the next
/// power of four. The permutation depends only on (seed, dimension, n).
fn lhs_permutation_value(seed: u64, dim: usize, index: u64, n: u64) -> u64 {
    let bits = (64 - (n.max(2) - 1).leading_zeros()).div_ceil(2) * 2;
    let half = bits / 2;
    let mask = (1u64 << half) - 1;
    let keys: Vec<u64> = {
        let mut rng = stream(seed, dim as u64, "lhs");
        (0..4).map(|_| rng.next_u64()).collect()
    };
    let mut x = index;
    loop {
        let (mut l, mut r) = (x >> half, x & mask);
        for k in &keys {
            let f = mix(r ^ k) & mask;
            let nl = r;
            r = l ^ f;
            l = nl;
        }
        x = (l << half) | r;
        if x < n {
            return x;
        }
    }
}

fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
    z ^ (z >> 31)
}

/// Train/val/test assignment from the sample's own stream.
pub fn split(campaign_seed: u64, index: u64, fractions: [f64; 3]) -> &'static str {
    let u = unit(&mut stream(campaign_seed, index, "split"));
    if u < fractions[0] {
        "train"
    } else if u < fractions[0] + fractions[1] {
        "val"
    } else {
        "test"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lhs_is_one_point_per_stratum_in_every_dimension() {
        for n in [1u64, 7, 64, 200, 1000] {
            for d in 0..3 {
                let mut seen = vec![false; n as usize];
                for i in 0..n {
                    let v = lhs_permutation_value(42, d, i, n);
                    assert!(!seen[v as usize], "n={n} d={d}");
                    seen[v as usize] = true;
                }
            }
        }
        let u = coordinates(Design::Lhs, 1, 3, 10, 2);
        assert!(u.iter().all(|x| (0.0..1.0).contains(x)));
    }

    #[test]
    fn streams_are_reproducible_and_distinct() {
        assert_eq!(sample_seed(7, 3), sample_seed(7, 3));
        assert_ne!(sample_seed(7, 3), sample_seed(7, 4));
        assert_ne!(sample_seed(7, 3), sample_seed(8, 3));
    }

    #[test]
    fn normal_quantile_inverts_cdf() {
        for p in [1e-10, 0.001, 0.02, 0.3, 0.5, 0.9, 0.999] {
            let x = normal_quantile(p);
            assert!((normal_cdf(x) - p).abs() < 2e-7 * p.max(1e-3), "p={p}");
        }
        // Reference value Φ⁻¹(0.975) = 1.959963984540054.
        assert!((normal_quantile(0.975) - 1.959963984540054).abs() < 1e-8);
    }

    #[test]
    fn distributions_stay_in_their_bounds() {
        let ds = [
            Distribution::Uniform { low: 1.0, high: 2.0 },
            Distribution::LogUniform { low: 1e-3, high: 10.0 },
            Distribution::TruncatedNormal { mean: 0.0, std: 1.0, low: -0.5, high: 3.0 },
            Distribution::Grid { low: 0.0, high: 1.0, n: 5 },
        ];
        for d in &ds {
            for k in 0..1000 {
                let Draw::Real(v) = d.quantile(k as f64 / 1000.0) else { panic!() };
                let (lo, hi) = match d {
                    Distribution::Uniform { low, high }
                    | Distribution::LogUniform { low, high }
                    | Distribution::TruncatedNormal { low, high, .. }
                    | Distribution::Grid { low, high, .. } => (*low, *high),
                    _ => unreachable!(),
                };
                assert!(v >= lo && v <= hi, "{d:?}: {v}");
            }
        }
        let i = Distribution::Integer { low: 2, high: 4 };
        let vals: Vec<_> = (0..30).map(|k| i.quantile(k as f64 / 30.0)).collect();
        for want in 2..=4 {
            assert!(vals.contains(&Draw::Value(toml::Value::Integer(want))));
        }
    }
}
