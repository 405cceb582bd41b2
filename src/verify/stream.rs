//! Streaming statistics of one error quantity: memory fixed in advance, whatever the sample count.
//!
//! Mean and RMS come from running sums, the maximum is exact, and percentiles come from a
//! histogram of fixed bins on `[0, hi)` chosen before sampling (the linear worst-case bound times a
//! margin, see [`super::range_factor`]). Values at or beyond `hi` are counted as overflow. A
//! percentile is read off by linear interpolation of the cumulative count inside the bin where it
//! falls, so it is within one bin width (`hi / bins`) of the sample percentile; one that falls in
//! the overflow is reported as the exact maximum, an upper bound.

use super::ErrorStats;

/// Running statistics of one quantity.
#[derive(Clone, Debug)]
pub(super) struct Stream {
    count: u64,
    sum: f64,
    sum_sq: f64,
    max: f64,
    width: f64,
    inv_width: f64,
    bins: Vec<u64>,
    overflow: u64,
}

impl Stream {
    /// Empty statistics with `bins` bins on `[0, hi)`; `hi` must be finite and > 0.
    pub fn new(hi: f64, bins: usize) -> Self {
        debug_assert!(hi.is_finite() && hi > 0.0);
        let width = hi / bins as f64;
        Stream {
            count: 0,
            sum: 0.0,
            sum_sq: 0.0,
            max: 0.0,
            width,
            inv_width: 1.0 / width,
            bins: vec![0; bins],
            overflow: 0,
        }
    }

    /// Adds one value (≥ 0).
    #[inline]
    pub fn push(&mut self, x: f64) {
        self.count += 1;
        self.sum += x;
        self.sum_sq += x * x;
        self.max = self.max.max(x);
        // The cast saturates, so huge values land past the end and count as overflow.
        let i = (x * self.inv_width) as usize;
        match self.bins.get_mut(i) {
            Some(b) => *b += 1,
            None => self.overflow += 1,
        }
    }

    /// Adds another stream with the same bins. Sums are floating-point, so the result depends on
    /// the order of merging; callers merge in a fixed order.
    pub fn merge(&mut self, other: &Stream) {
        debug_assert_eq!(self.bins.len(), other.bins.len());
        self.count += other.count;
        self.sum += other.sum;
        self.sum_sq += other.sum_sq;
        self.max = self.max.max(other.max);
        for (a, b) in self.bins.iter_mut().zip(&other.bins) {
            *a += b;
        }
        self.overflow += other.overflow;
    }

    /// The `q`-quantile (0 < q ≤ 1), interpolated inside its bin.
    pub fn quantile(&self, q: f64) -> f64 {
        let rank = q * self.count as f64;
        let mut below = 0.0;
        for (i, &c) in self.bins.iter().enumerate() {
            let c = c as f64;
            if c > 0.0 && below + c >= rank {
                let x = (i as f64 + (rank - below) / c) * self.width;
                return x.min(self.max);
            }
            below += c;
        }
        self.max
    }

    /// Bin width (the percentile resolution).
    pub fn width(&self) -> f64 {
        self.width
    }

    /// The bin counts and the overflow count.
    pub fn bins(&self) -> (&[u64], u64) {
        (&self.bins, self.overflow)
    }

    /// The summary statistics.
    pub fn stats(&self) -> ErrorStats {
        let n = self.count.max(1) as f64;
        ErrorStats {
            max: self.max,
            p99_73: self.quantile(0.9973),
            p99: self.quantile(0.99),
            p95: self.quantile(0.95),
            mean: self.sum / n,
            rms: (self.sum_sq / n).sqrt(),
            resolution: self.width,
            overflow: self.overflow,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 0, 1, ..., 9999 (scaled): the exact q-quantile of a uniform grid is q · 10⁴, and the
    /// histogram value must lie within one bin width of it.
    #[test]
    fn quantiles_are_within_one_bin() {
        let mut s = Stream::new(1.5, 512);
        for i in 0..10_000 {
            s.push(i as f64 * 1e-4);
        }
        for q in [0.5, 0.95, 0.99, 0.9973] {
            assert!(
                (s.quantile(q) - q).abs() <= s.width(),
                "q = {q}: {}",
                s.quantile(q)
            );
        }
        let st = s.stats();
        assert_eq!(st.max, 0.9999);
        assert!((st.mean - 0.49995).abs() < 1e-12);
        assert_eq!(st.overflow, 0);
    }

    /// A quantile that falls in the overflow is reported as the exact maximum.
    #[test]
    fn overflow_quantile_is_the_max() {
        let mut s = Stream::new(1.0, 10);
        for x in [0.1, 5.0, 7.0, 9.0] {
            s.push(x);
        }
        assert_eq!(s.stats().overflow, 3);
        assert_eq!(s.quantile(0.99), 9.0);
    }
}
