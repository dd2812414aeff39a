//! The configurations: a full grid, or a seeded Monte-Carlo sample with one random
//! stream per configuration index (so that values do not depend on threads, shards or
//! resumption).

use super::spec::{Design, Draw};

/// SplitMix64: a small, well-mixed generator; one stream per configuration index so
/// a configuration's values do not depend on threads, shards or resumption.
pub(crate) struct SplitMix(u64);

impl SplitMix {
    pub(crate) fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// uniform on [0, 1)
    pub(crate) fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// standard normal (Box-Muller)
    pub(crate) fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.unit();
        let u2 = self.unit();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

impl Design {
    pub fn count(&self) -> usize {
        match self {
            Design::Grid { axes } => axes.iter().map(Vec::len).product(),
            Design::MonteCarlo { samples, .. } => *samples,
        }
    }

    /// The parameter values of configuration `index`.
    pub fn values(&self, index: usize) -> Vec<f64> {
        match self {
            Design::Grid { axes } => {
                let mut rest = index;
                let mut out = vec![0.0; axes.len()];
                for (i, axis) in axes.iter().enumerate().rev() {
                    out[i] = axis[rest % axis.len()];
                    rest /= axis.len();
                }
                out
            }
            Design::MonteCarlo { seed, draws, .. } => {
                let mut rng = SplitMix(seed ^ (index as u64).wrapping_mul(0xD1B5_4A32_D192_ED03));
                rng.next();
                draws
                    .iter()
                    .map(|d| match d {
                        Draw::Uniform { low, high } => low + (high - low) * rng.unit(),
                        Draw::Normal { mean, sd } => mean + sd * rng.normal(),
                    })
                    .collect()
            }
        }
    }
}
