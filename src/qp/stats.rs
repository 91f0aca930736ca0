//! Solve statistics: counts and a preallocated solve-time histogram.

/// Solve statistics.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct QpStats {
    /// Ticks solved.
    pub solves: u64,
    /// Ticks that fell back.
    pub fallbacks: u64,
    /// Median solve time, µs.
    pub median_us: f64,
    /// 99th-percentile solve time, µs.
    pub p99_us: f64,
    /// Largest solve time, µs.
    pub max_us: f64,
}

/// Solve-time histogram: 1 µs bins up to 10 ms, preallocated.
#[derive(Clone, Debug)]
pub(super) struct Histogram {
    bins: Vec<u64>,
    pub(super) max_us: f64,
}

impl Histogram {
    pub(super) fn new() -> Self {
        Self {
            bins: vec![0; 10_000],
            max_us: 0.0,
        }
    }
    pub(super) fn add(&mut self, us: f64) {
        let i = (us.max(0.0) as usize).min(self.bins.len() - 1);
        self.bins[i] += 1;
        self.max_us = self.max_us.max(us);
    }
    /// The `p` quantile (0..1), µs, to the bin width.
    pub(super) fn quantile(&self, p: f64) -> f64 {
        let n: u64 = self.bins.iter().sum();
        if n == 0 {
            return 0.0;
        }
        let target = (p * n as f64).ceil().max(1.0) as u64;
        let mut acc = 0;
        for (i, c) in self.bins.iter().enumerate() {
            acc += c;
            if acc >= target {
                return i as f64 + 0.5;
            }
        }
        self.max_us
    }
}
