//! Streaming statistics for long sweeps (section 6.4.2): means with
//! confidence intervals, accumulated without storing traces.
//!
//! The unit of a confidence interval is the *run*: tasks within one
//! evolution are strongly autocorrelated (the personalities carry over), so
//! an interval computed over tasks would be far too narrow. Each run
//! contributes its time-average; runs are independent.

use serde::Serialize;

/// Welford's streaming mean and variance, mergeable (Chan et al.), so a
/// sweep never keeps more than one accumulator per quantity and point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StreamingMean {
    count: u64,
    mean: f64,
    m2: f64,
}

impl StreamingMean {
    /// An empty accumulator.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds one observation.
    pub fn push(&mut self, x: f64) {
        self.count += 1;
        let d = x - self.mean;
        self.mean += d / self.count as f64;
        self.m2 += d * (x - self.mean);
    }

    /// Merges another accumulator (order-dependent in the last bits only;
    /// the engine always merges in run order).
    pub fn merge(&mut self, other: &Self) {
        if other.count == 0 {
            return;
        }
        if self.count == 0 {
            *self = *other;
            return;
        }
        let n = (self.count + other.count) as f64;
        let d = other.mean - self.mean;
        self.mean += d * other.count as f64 / n;
        self.m2 += other.m2 + d * d * self.count as f64 * other.count as f64 / n;
        self.count += other.count;
    }

    /// Number of observations.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The mean (0 when empty).
    pub fn mean(&self) -> f64 {
        self.mean
    }

    /// Unbiased sample variance (0 with fewer than two observations).
    pub fn variance(&self) -> f64 {
        if self.count < 2 {
            0.0
        } else {
            self.m2 / (self.count - 1) as f64
        }
    }

    /// Standard error of the mean.
    pub fn std_error(&self) -> f64 {
        if self.count < 2 {
            0.0
        } else {
            (self.variance() / self.count as f64).sqrt()
        }
    }

    /// The 95 % confidence interval of the mean (Student t).
    pub fn estimate(&self) -> Estimate {
        let half = if self.count < 2 {
            f64::INFINITY
        } else {
            student_t_975(self.count - 1) * self.std_error()
        };
        Estimate {
            mean: self.mean,
            half_width: half,
            n: self.count,
        }
    }
}

/// A mean with its 95 % confidence half-width over `n` independent runs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Estimate {
    /// The mean.
    pub mean: f64,
    /// Half-width of the 95 % confidence interval (inf for n < 2).
    pub half_width: f64,
    /// Number of runs.
    pub n: u64,
}

impl Estimate {
    /// Lower end of the interval.
    pub fn lo(&self) -> f64 {
        self.mean - self.half_width
    }

    /// Upper end of the interval.
    pub fn hi(&self) -> f64 {
        self.mean + self.half_width
    }

    /// The estimate scaled by a constant (e.g. n_C -> n_C / N).
    pub fn scaled(&self, k: f64) -> Self {
        Self {
            mean: self.mean * k,
            half_width: self.half_width * k.abs(),
            n: self.n,
        }
    }
}

/// The 0.975 quantile of Student's t with `df` degrees of freedom: exact
/// table for df <= 30, then the Cornish-Fisher expansion (error < 1e-4).
pub fn student_t_975(df: u64) -> f64 {
    const TABLE: [f64; 30] = [
        12.7062, 4.3027, 3.1824, 2.7764, 2.5706, 2.4469, 2.3646, 2.3060, 2.2622, 2.2281, 2.2010,
        2.1788, 2.1604, 2.1448, 2.1314, 2.1199, 2.1098, 2.1009, 2.0930, 2.0860, 2.0796, 2.0739,
        2.0687, 2.0639, 2.0595, 2.0555, 2.0518, 2.0484, 2.0452, 2.0423,
    ];
    match df {
        0 => f64::INFINITY,
        1..=30 => TABLE[(df - 1) as usize],
        _ => {
            let z: f64 = 1.959_963_984_540_054;
            let v = df as f64;
            let z3 = z.powi(3);
            let z5 = z.powi(5);
            let z7 = z.powi(7);
            z + (z3 + z) / (4.0 * v)
                + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * v * v)
                + (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / (384.0 * v * v * v)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn welford_matches_two_pass_and_merge() {
        let xs: Vec<f64> = (0..1000)
            .map(|i| ((i * 7919) % 1000) as f64 / 37.0)
            .collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (xs.len() - 1) as f64;
        let mut a = StreamingMean::new();
        xs.iter().for_each(|&x| a.push(x));
        assert!((a.mean() - mean).abs() < 1e-12);
        assert!((a.variance() - var).abs() < 1e-9);
        let mut b = StreamingMean::new();
        let mut c = StreamingMean::new();
        xs[..300].iter().for_each(|&x| b.push(x));
        xs[300..].iter().for_each(|&x| c.push(x));
        b.merge(&c);
        assert!((b.mean() - mean).abs() < 1e-12);
        assert!((b.variance() - var).abs() < 1e-9);
    }

    #[test]
    fn t_quantiles() {
        assert!((student_t_975(31) - 2.0395).abs() < 2e-4);
        assert!((student_t_975(99) - 1.9842).abs() < 2e-4);
        assert!((student_t_975(1_000_000) - 1.96).abs() < 1e-3);
    }
}
