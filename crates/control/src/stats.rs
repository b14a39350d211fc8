//! Timing statistics of the real-time loop: a bounded window of samples
//! with exact all-time count, mean and maximum, and nearest-rank
//! percentiles over the window.
//!
//! Memory is fixed at construction: [`Samples::new`] keeps the most recent
//! `capacity` samples (default [`DEFAULT_CAPACITY`] = 15 000, ten minutes of
//! a 25 Hz loop) in a ring of `u32` microseconds (60 kB), so a loop that
//! runs for hours never grows. The count, sum and maximum cover every sample
//! ever recorded; p50 and p99 cover the window (all samples of a run up to
//! `capacity` cycles long, the most recent ones after that).

use std::time::Duration;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Default window: ten minutes of cycles at 25 Hz.
pub const DEFAULT_CAPACITY: usize = 15_000;

/// A fixed-capacity window of duration samples (µs).
#[derive(Debug, Clone, PartialEq)]
pub struct Samples {
    ring: Vec<u32>,
    capacity: usize,
    next: usize,
    count: u64,
    sum_us: u128,
    max_us: u64,
}

impl Default for Samples {
    fn default() -> Self {
        Self::new(DEFAULT_CAPACITY)
    }
}

impl Samples {
    /// An empty window keeping the last `capacity` samples (at least 1).
    pub fn new(capacity: usize) -> Self {
        let capacity = capacity.max(1);
        Samples {
            ring: Vec::with_capacity(capacity),
            capacity,
            next: 0,
            count: 0,
            sum_us: 0,
            max_us: 0,
        }
    }

    /// The window's capacity (samples).
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Records one sample. Durations above `u32::MAX` µs (71 minutes) are
    /// kept as that in the window; the maximum and the mean stay exact.
    pub fn record(&mut self, d: Duration) {
        let us = u64::try_from(d.as_micros()).unwrap_or(u64::MAX);
        self.record_us(us);
    }

    /// Records one sample given in microseconds.
    pub fn record_us(&mut self, us: u64) {
        let v = u32::try_from(us).unwrap_or(u32::MAX);
        if self.ring.len() < self.capacity {
            self.ring.push(v);
        } else if let Some(slot) = self.ring.get_mut(self.next) {
            *slot = v;
        }
        self.next = (self.next + 1) % self.capacity;
        self.count += 1;
        self.sum_us += u128::from(us);
        self.max_us = self.max_us.max(us);
    }

    /// Samples recorded since the start (not only those in the window).
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Samples currently in the window.
    pub fn len(&self) -> usize {
        self.ring.len()
    }

    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The largest sample since the start (µs), 0 when empty.
    pub fn max_us(&self) -> u64 {
        self.max_us
    }

    /// The mean of every sample since the start (µs), 0 when empty.
    pub fn mean_us(&self) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            self.sum_us as f64 / self.count as f64
        }
    }

    /// Nearest-rank percentile of the window (µs): the smallest sample such
    /// that at least `p` % of the window is at most it (`p` is clamped into
    /// [0, 100]; p = 0 gives the minimum). `None` when empty.
    pub fn percentile_us(&self, p: f64) -> Option<u64> {
        let mut v = self.ring.clone();
        v.sort_unstable();
        percentile_sorted(&v, p)
    }

    /// p50, p99, max, mean and count in one value (one sort).
    pub fn summary(&self) -> StatSummary {
        let mut v = self.ring.clone();
        v.sort_unstable();
        StatSummary {
            count: self.count,
            p50_us: percentile_sorted(&v, 50.0).unwrap_or(0),
            p99_us: percentile_sorted(&v, 99.0).unwrap_or(0),
            max_us: self.max_us,
            mean_us: self.mean_us(),
        }
    }
}

fn percentile_sorted(v: &[u32], p: f64) -> Option<u64> {
    if v.is_empty() {
        return None;
    }
    let p = if p.is_nan() {
        50.0
    } else {
        p.clamp(0.0, 100.0)
    };
    let rank = (p / 100.0 * v.len() as f64).ceil() as usize;
    let k = rank.clamp(1, v.len()) - 1;
    v.get(k).map(|&x| u64::from(x))
}

/// A summary of one timing statistic (µs).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct StatSummary {
    /// Samples since the start.
    pub count: u64,
    /// Median of the window (nearest rank), µs.
    pub p50_us: u64,
    /// 99th percentile of the window (nearest rank), µs.
    pub p99_us: u64,
    /// Largest sample since the start, µs.
    pub max_us: u64,
    /// Mean since the start, µs.
    pub mean_us: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_percentiles_of_one_to_a_hundred() {
        let mut s = Samples::new(1000);
        for k in (1..=100).rev() {
            s.record_us(k);
        }
        let m = s.summary();
        assert_eq!((m.count, m.p50_us, m.p99_us, m.max_us), (100, 50, 99, 100));
        assert_eq!(s.percentile_us(0.0), Some(1));
        assert_eq!(s.percentile_us(100.0), Some(100));
        assert!((m.mean_us - 50.5).abs() < 1e-12);
        assert_eq!(Samples::new(4).percentile_us(50.0), None);
    }

    #[test]
    fn the_window_is_bounded_and_max_is_all_time() {
        let mut s = Samples::new(10);
        s.record_us(1_000_000);
        for _ in 0..100 {
            s.record(Duration::from_micros(5));
        }
        assert_eq!(s.len(), 10);
        assert_eq!(s.count(), 101);
        assert_eq!(s.max_us(), 1_000_000);
        assert_eq!(s.summary().p99_us, 5);
        assert_eq!(s.ring.capacity(), 10);
    }
}
