//! Mixtures in the built-in scenes and the pour: per material a fraction
//! (by number or by mass) and a radius distribution (uniform, normal,
//! log-normal, a discrete list), drawn on the CPU from the run's seed, so
//! every engine starts from the same spheres.
//!
//! A sphere's material is drawn first (one uniform number against the
//! cumulative number fractions), then its radius from that material's
//! distribution. Fractions by mass become fractions by number through each
//! material's mean sphere mass, ρ·4/3·π·E[r³] (E[r³] exact for uniform
//! and discrete radii, by quadrature over the truncated normal and
//! log-normal). A run without fractions draws every sphere of its first
//! material, as before (the same random sequence, sphere for sphere).

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::Error;

/// The most radii a discrete distribution lists.
pub const MAX_DISCRETE: usize = 8;

/// The most materials a mixture draws from (all the pair table holds).
pub const MAX_MIXED: usize = super::contact::MAX_MATERIALS;

/// How one material's radii are drawn, m. Normal and log-normal radii are
/// cut at three standard deviations (drawn again outside them), so every
/// scene knows its largest sphere.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum RadiusDistribution {
    /// Every sphere the same radius.
    Fixed { radius: f32 },
    /// Uniform in [min, max].
    Uniform { min: f32, max: f32 },
    /// Normal, mean and standard deviation, within mean ± 3σ (and > 0).
    Normal { mean: f32, std: f32 },
    /// Log-normal: ln r normal around ln `median` with deviation `sigma`,
    /// within e^{±3σ} of the median.
    LogNormal { median: f32, sigma: f32 },
    /// One of a list of radii, with weights by number (equal when none
    /// are given); at most [`MAX_DISCRETE`].
    Discrete {
        radii: Vec<f32>,
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        weights: Vec<f32>,
    },
}

/// [`RadiusDistribution`] in a fixed size, so scenes and pours that hold
/// it stay `Copy`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Radii {
    Uniform(f32, f32),
    Normal(f32, f32),
    LogNormal(f32, f32),
    Discrete {
        radii: [f32; MAX_DISCRETE],
        /// Cumulative weights, the last 1.
        cumulative: [f32; MAX_DISCRETE],
        count: u8,
    },
}

impl RadiusDistribution {
    /// Checks the numbers; `what` names the material in the message.
    pub fn validate(&self, what: &str) -> Result<(), Error> {
        let bad = |m: String| Err(Error::invalid(format!("{what}: radius {m}")));
        let positive = |v: f32| v.is_finite() && v > 0.0;
        match self {
            RadiusDistribution::Fixed { radius } if !positive(*radius) => {
                bad(format!("{radius} must be positive and finite"))
            }
            RadiusDistribution::Uniform { min, max }
                if !(positive(*min) && min <= max && max.is_finite()) =>
            {
                bad(format!(
                    "uniform min = {min}, max = {max}: give 0 < min ≤ max"
                ))
            }
            RadiusDistribution::Normal { mean, std }
                if !(positive(*mean) && std.is_finite() && *std >= 0.0) =>
            {
                bad(format!(
                    "normal mean = {mean}, std = {std}: give mean > 0 and std ≥ 0"
                ))
            }
            RadiusDistribution::LogNormal { median, sigma }
                if !(positive(*median) && sigma.is_finite() && *sigma >= 0.0) =>
            {
                bad(format!(
                    "log-normal median = {median}, sigma = {sigma}: give median > 0 and sigma ≥ 0"
                ))
            }
            RadiusDistribution::Discrete { radii, weights } => {
                if radii.is_empty() || radii.len() > MAX_DISCRETE {
                    return bad(format!(
                        "discrete list of {} radii: give 1 to {MAX_DISCRETE}",
                        radii.len()
                    ));
                }
                if let Some(r) = radii.iter().find(|r| !positive(**r)) {
                    return bad(format!("discrete radius {r} must be positive and finite"));
                }
                if !weights.is_empty() && weights.len() != radii.len() {
                    return bad(format!(
                        "discrete: {} weights for {} radii",
                        weights.len(),
                        radii.len()
                    ));
                }
                if let Some(w) = weights.iter().find(|w| !(w.is_finite() && **w >= 0.0)) {
                    return bad(format!("discrete weight {w} must be zero or positive"));
                }
                if !weights.is_empty() && weights.iter().sum::<f32>() <= 0.0 {
                    return bad("discrete weights sum to 0".into());
                }
                Ok(())
            }
            _ => Ok(()),
        }
    }

    /// The fixed-size form (checked first).
    pub fn radii(&self) -> Radii {
        match self {
            RadiusDistribution::Fixed { radius } => Radii::Uniform(*radius, *radius),
            RadiusDistribution::Uniform { min, max } => Radii::Uniform(*min, *max),
            RadiusDistribution::Normal { mean, std } => Radii::Normal(*mean, *std),
            RadiusDistribution::LogNormal { median, sigma } => Radii::LogNormal(*median, *sigma),
            RadiusDistribution::Discrete { radii, weights } => {
                let n = radii.len().min(MAX_DISCRETE);
                let w: Vec<f64> = if weights.is_empty() {
                    vec![1.0; n]
                } else {
                    weights.iter().map(|&w| f64::from(w)).collect()
                };
                let total: f64 = w.iter().sum();
                let mut out = [0.0; MAX_DISCRETE];
                let mut cumulative = [1.0; MAX_DISCRETE];
                let mut sum = 0.0;
                for k in 0..n {
                    out[k] = radii[k];
                    sum += w[k];
                    cumulative[k] = (sum / total) as f32;
                }
                cumulative[n - 1] = 1.0;
                Radii::Discrete {
                    radii: out,
                    cumulative,
                    count: n as u8,
                }
            }
        }
    }
}

impl Radii {
    /// The smallest and largest radius it draws.
    pub fn bounds(&self) -> (f32, f32) {
        match *self {
            Radii::Uniform(lo, hi) => (lo, hi),
            Radii::Normal(m, s) => ((m - 3.0 * s).max(0.01 * m), m + 3.0 * s),
            Radii::LogNormal(m, s) => (m * (-3.0 * s).exp(), m * (3.0 * s).exp()),
            Radii::Discrete { radii, count, .. } => {
                let r = &radii[..count as usize];
                (
                    r.iter().copied().fold(f32::INFINITY, f32::min),
                    r.iter().copied().fold(0.0, f32::max),
                )
            }
        }
    }

    /// One radius.
    pub fn sample(&self, rng: &mut ChaCha8Rng) -> f32 {
        let (lo, hi) = self.bounds();
        match *self {
            Radii::Uniform(lo, hi) if hi > lo => rng.random_range(lo..=hi),
            Radii::Uniform(lo, _) => lo,
            Radii::Normal(m, s) => loop {
                let r = m + s * standard_normal(rng);
                if (lo..=hi).contains(&r) {
                    return r;
                }
            },
            Radii::LogNormal(m, s) => loop {
                let r = m * (s * standard_normal(rng)).exp();
                if (lo..=hi).contains(&r) {
                    return r;
                }
            },
            Radii::Discrete {
                radii,
                cumulative,
                count,
            } => {
                let u: f32 = rng.random();
                let k = cumulative[..count as usize]
                    .iter()
                    .position(|&c| u < c)
                    .unwrap_or(count as usize - 1);
                radii[k]
            }
        }
    }

    /// E[r³], m³: exact for uniform and discrete radii, by Simpson's rule
    /// (400 intervals) over the truncated normal and log-normal.
    pub fn mean_cube(&self) -> f64 {
        match *self {
            Radii::Uniform(lo, hi) => {
                let (a, b) = (f64::from(lo), f64::from(hi));
                if b > a {
                    (b.powi(4) - a.powi(4)) / (4.0 * (b - a))
                } else {
                    a.powi(3)
                }
            }
            Radii::Discrete {
                radii,
                cumulative,
                count,
            } => {
                let mut prev = 0.0;
                let mut sum = 0.0;
                for k in 0..count as usize {
                    let w = f64::from(cumulative[k]) - prev;
                    prev = f64::from(cumulative[k]);
                    sum += w * f64::from(radii[k]).powi(3);
                }
                sum
            }
            Radii::Normal(m, s) | Radii::LogNormal(m, s) if s == 0.0 => f64::from(m).powi(3),
            Radii::Normal(m, s) => {
                let (m, s) = (f64::from(m), f64::from(s));
                let (lo, hi) = self.bounds();
                simpson(f64::from(lo), f64::from(hi), |r| {
                    (-(r - m).powi(2) / (2.0 * s * s)).exp()
                })
            }
            Radii::LogNormal(m, s) => {
                let (m, s) = (f64::from(m), f64::from(s));
                let (lo, hi) = self.bounds();
                simpson(f64::from(lo), f64::from(hi), |r| {
                    (-(r / m).ln().powi(2) / (2.0 * s * s)).exp() / r
                })
            }
        }
    }
}

/// ∫ r³·w(r) dr / ∫ w(r) dr over [a, b], by Simpson's rule.
fn simpson(a: f64, b: f64, w: impl Fn(f64) -> f64) -> f64 {
    let n = 400;
    let h = (b - a) / f64::from(n);
    let (mut num, mut den) = (0.0, 0.0);
    for k in 0..=n {
        let r = a + f64::from(k) * h;
        let c = if k == 0 || k == n {
            1.0
        } else if k % 2 == 1 {
            4.0
        } else {
            2.0
        };
        let wr = w(r) * c;
        num += wr * r.powi(3);
        den += wr;
    }
    num / den
}

/// A standard normal number (Box–Muller; its own, so the stream of
/// numbers is the same on every platform).
fn standard_normal(rng: &mut ChaCha8Rng) -> f32 {
    let u1: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
    let u2: f64 = rng.random();
    ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
}

/// What a fraction counts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum FractionBy {
    /// Of the spheres.
    #[default]
    Number,
    /// Of the mass.
    Mass,
}

/// The materials a scene draws its spheres from, in fixed size (scenes and
/// pours stay `Copy`): for each material (by type) its fraction by number,
/// cumulated, its radii and its density.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mixture {
    pub types: u8,
    /// Cumulative fractions by number, the last 1.
    pub cumulative: [f32; MAX_MIXED],
    pub radii: [Radii; MAX_MIXED],
    pub density: [f32; MAX_MIXED],
}

impl Mixture {
    /// The mixture of `parts` (per type: fraction, radii, density), the
    /// fractions counting `by`. The fractions must sum to 1 (within 1e-4).
    pub fn new(parts: &[(f32, Radii, f32)], by: FractionBy) -> Result<Self, Error> {
        if parts.is_empty() || parts.len() > MAX_MIXED {
            return Err(Error::invalid(format!(
                "a mixture of {} materials: give 1 to {MAX_MIXED}",
                parts.len()
            )));
        }
        let sum: f64 = parts.iter().map(|p| f64::from(p.0)).sum();
        if let Some(f) = parts.iter().find(|p| !(p.0.is_finite() && p.0 >= 0.0)) {
            return Err(Error::invalid(format!(
                "a material's fraction {} must be zero or positive",
                f.0
            )));
        }
        if (sum - 1.0).abs() > 1e-4 {
            return Err(Error::invalid(format!(
                "the materials' fractions sum to {sum}, not 1: make them add up to 1"
            )));
        }
        // Fractions by number: by mass over each material's mean mass.
        let numbers: Vec<f64> = parts
            .iter()
            .map(|&(f, radii, rho)| match by {
                FractionBy::Number => f64::from(f),
                FractionBy::Mass => f64::from(f) / (f64::from(rho) * radii.mean_cube()),
            })
            .collect();
        let total: f64 = numbers.iter().sum();
        let mut m = Mixture {
            types: parts.len() as u8,
            cumulative: [1.0; MAX_MIXED],
            radii: [Radii::Uniform(0.0, 0.0); MAX_MIXED],
            density: [0.0; MAX_MIXED],
        };
        let mut acc = 0.0;
        for (k, &(_, radii, rho)) in parts.iter().enumerate() {
            acc += numbers[k];
            m.cumulative[k] = (acc / total) as f32;
            m.radii[k] = radii;
            m.density[k] = rho;
        }
        m.cumulative[parts.len() - 1] = 1.0;
        Ok(m)
    }

    /// The smallest and largest radius of any material drawn (fraction > 0).
    pub fn bounds(&self) -> (f32, f32) {
        let mut prev = 0.0;
        let (mut lo, mut hi) = (f32::INFINITY, 0.0f32);
        for k in 0..self.types as usize {
            if self.cumulative[k] > prev {
                let (a, b) = self.radii[k].bounds();
                lo = lo.min(a);
                hi = hi.max(b);
            }
            prev = self.cumulative[k];
        }
        (lo, hi)
    }

    /// One sphere: its type, radius and mass.
    pub fn sample(&self, rng: &mut ChaCha8Rng) -> (u32, f32, f32) {
        let u: f32 = rng.random();
        let n = self.types as usize;
        let t = self.cumulative[..n]
            .iter()
            .position(|&c| u < c)
            .unwrap_or(n - 1);
        let r = self.radii[t].sample(rng);
        let m = self.density[t] * 4.0 / 3.0 * std::f32::consts::PI * r * r * r;
        (t as u32, r, m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn each_distribution_draws_within_its_bounds_with_its_mean_cube() {
        let cases = [
            RadiusDistribution::Uniform {
                min: 0.01,
                max: 0.03,
            },
            RadiusDistribution::Normal {
                mean: 0.02,
                std: 0.003,
            },
            RadiusDistribution::LogNormal {
                median: 0.02,
                sigma: 0.2,
            },
            RadiusDistribution::Discrete {
                radii: vec![0.01, 0.03],
                weights: vec![3.0, 1.0],
            },
            RadiusDistribution::Fixed { radius: 0.02 },
        ];
        for d in cases {
            d.validate("test").unwrap();
            let radii = d.radii();
            let (lo, hi) = radii.bounds();
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            let n = 200_000;
            let mut cube = 0.0f64;
            for _ in 0..n {
                let r = radii.sample(&mut rng);
                assert!(r >= lo && r <= hi, "{d:?}: {r} outside [{lo}, {hi}]");
                cube += f64::from(r).powi(3);
            }
            let want = radii.mean_cube();
            assert!(
                (cube / f64::from(n) / want - 1.0).abs() < 0.01,
                "{d:?}: {} vs {want}",
                cube / f64::from(n)
            );
        }
    }

    #[test]
    fn fractions_by_number_and_by_mass() {
        let small = RadiusDistribution::Fixed { radius: 0.01 }.radii();
        let large = RadiusDistribution::Fixed { radius: 0.02 }.radii();
        let parts = [(0.5, small, 1000.0), (0.5, large, 1000.0)];
        for by in [FractionBy::Number, FractionBy::Mass] {
            let m = Mixture::new(&parts, by).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(3);
            let (mut count, mut mass) = ([0.0f64; 2], [0.0f64; 2]);
            for _ in 0..100_000 {
                let (t, _, m) = m.sample(&mut rng);
                count[t as usize] += 1.0;
                mass[t as usize] += f64::from(m);
            }
            let share = match by {
                FractionBy::Number => count[0] / (count[0] + count[1]),
                FractionBy::Mass => mass[0] / (mass[0] + mass[1]),
            };
            assert!((share - 0.5).abs() < 0.01, "{by:?}: {share}");
        }
        let err = Mixture::new(&[(0.5, small, 1.0), (0.3, large, 1.0)], FractionBy::Number)
            .unwrap_err()
            .to_string();
        assert!(err.contains("sum to 0.8"), "{err}");
    }

    #[test]
    fn bad_distributions_are_refused() {
        for (d, needle) in [
            (
                RadiusDistribution::Uniform {
                    min: 0.03,
                    max: 0.01,
                },
                "0 < min ≤ max",
            ),
            (
                RadiusDistribution::Normal {
                    mean: -1.0,
                    std: 0.1,
                },
                "mean > 0",
            ),
            (
                RadiusDistribution::Discrete {
                    radii: vec![],
                    weights: vec![],
                },
                "1 to 8",
            ),
            (
                RadiusDistribution::Discrete {
                    radii: vec![0.1],
                    weights: vec![1.0, 2.0],
                },
                "2 weights",
            ),
        ] {
            let msg = d.validate("material \"a\"").unwrap_err().to_string();
            assert!(msg.contains(needle), "{msg}");
        }
    }
}
