//! Streaming statistics of one error quantity: memory fixed in advance, whatever the sample
//! count.
//!
//! Mean and RMS come from running sums, the maximum is exact, and percentiles come from a
//! histogram of fixed bins on `[0, hi)` chosen before sampling (the linear worst-case bound times a
//! margin, see [`super::range_factor`]). Values at or beyond `hi` are counted as overflow. A
//! percentile is read off by linear interpolation of the cumulative count inside the bin where it
//! falls, so it is within one bin width (`hi / bins`) of the sample percentile; one that falls in
//! the overflow is reported as the exact maximum, an upper bound.

use super::ErrorStats;
use super::robot::{LANES, Simd};

/// Exact running moments and maximum of one quantity.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Moments {
    sum: f64,
    sum_sq: f64,
    max: f64,
}

impl Moments {
    /// Adds one value (≥ 0).
    #[inline(always)]
    pub fn push(&mut self, x: f64) {
        self.sum += x;
        self.sum_sq += x * x;
        // Not `f64::max`, whose NaN handling costs three instructions: NaN is never the maximum
        // either way.
        self.max = if x > self.max { x } else { self.max };
    }

    /// Adds another run's moments. Sums are floating-point, so the result depends on the order of
    /// merging; callers merge in a fixed order.
    pub fn merge(&mut self, other: &Moments) {
        self.sum += other.sum;
        self.sum_sq += other.sum_sq;
        self.max = self.max.max(other.max);
    }
}

/// A histogram of fixed bins on `[0, hi)` plus one overflow bin.
#[derive(Clone, Debug)]
pub(super) struct Bins {
    width: f64,
    inv_width: f64,
    /// The overflow slot's index, as a float.
    last: f64,
    /// `bins + 1` counts, the last one the overflow.
    counts: Vec<u64>,
}

impl Bins {
    /// `bins` empty bins on `[0, hi)`; `hi` must be finite and > 0.
    pub fn new(hi: f64, bins: usize) -> Self {
        debug_assert!(hi.is_finite() && hi > 0.0);
        let width = hi / bins as f64;
        Bins {
            width,
            inv_width: 1.0 / width,
            last: bins as f64,
            counts: vec![0; bins + 1],
        }
    }

    /// Counts one value (≥ 0; NaN counts as overflow).
    #[inline(always)]
    pub fn push(&mut self, x: f64) {
        // The same operations as `push_lanes`, one lane.
        let v = x * self.inv_width;
        let v = if v < self.last { v } else { self.last };
        let v = if v > 0.0 { v } else { 0.0 };
        self.counts[v as usize] += 1;
    }

    /// Counts every lane of `x` (each ≥ 0; NaN counts as overflow).
    #[inline(always)]
    pub fn push_lanes<V: Simd>(&mut self, x: V) {
        // Clamped to [0, last] in floating point, where the comparisons are vector instructions,
        // the bin index is a plain truncation.
        let v = (x * V::splat(self.inv_width))
            .min(V::splat(self.last))
            .max(V::splat(0.0));
        let bins: [u32; LANES] = v.truncate();
        for i in bins {
            // SAFETY: `v` lies in [0, last], so `i` does too, and `counts` has `last + 1` slots.
            unsafe { *self.counts.get_unchecked_mut(i as usize) += 1 };
        }
    }

    /// Adds another histogram with the same bins (integer counts: order does not matter).
    pub fn merge(&mut self, other: &Bins) {
        debug_assert_eq!(self.counts.len(), other.counts.len());
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            *a += b;
        }
    }

    /// Bin width (the percentile resolution).
    pub fn width(&self) -> f64 {
        self.width
    }

    /// The in-range bin counts and the overflow count.
    pub fn counts(&self) -> (&[u64], u64) {
        let (last, bins) = self.counts.split_last().expect("an overflow slot");
        (bins, *last)
    }

    /// The `q`-quantile (0 < q ≤ 1) of `count` values whose maximum is `max`, interpolated inside
    /// its bin; `max` if it falls in the overflow.
    #[cfg(test)]
    pub fn quantile(&self, q: f64, count: u64, max: f64) -> f64 {
        self.quantiles([q], count, max)[0]
    }

    /// [`Self::quantile`] of each of `qs` (ascending), in one pass over the bins.
    pub fn quantiles<const K: usize>(&self, qs: [f64; K], count: u64, max: f64) -> [f64; K] {
        debug_assert!(qs.is_sorted());
        let ranks = qs.map(|q| q * count as f64);
        let mut out = [max; K];
        let mut next = 0;
        let mut below = 0.0;
        for (i, &c) in self.counts().0.iter().enumerate() {
            if next == K {
                break;
            }
            let c = c as f64;
            while next < K && c > 0.0 && below + c >= ranks[next] {
                let x = (i as f64 + (ranks[next] - below) / c) * self.width;
                out[next] = x.min(max);
                next += 1;
            }
            below += c;
        }
        out
    }
}

/// The summary statistics of `count` values with these moments and bins.
pub(super) fn stats(m: &Moments, bins: &Bins, count: u64) -> ErrorStats {
    let n = count.max(1) as f64;
    let [p95, p99, p99_73] = bins.quantiles([0.95, 0.99, 0.9973], count, m.max);
    ErrorStats {
        max: m.max,
        p99_73,
        p99,
        p95,
        mean: m.sum / n,
        rms: (m.sum_sq / n).sqrt(),
        resolution: bins.width,
        overflow: bins.counts().1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(values: impl Iterator<Item = f64>, hi: f64, bins: usize) -> (Moments, Bins, u64) {
        let (mut m, mut b, mut n) = (Moments::default(), Bins::new(hi, bins), 0);
        for x in values {
            m.push(x);
            b.push(x);
            n += 1;
        }
        (m, b, n)
    }

    /// 0, 1, ..., 9999 (scaled): the exact q-quantile of a uniform grid is q · 10⁴, and the
    /// histogram value must lie within one bin width of it.
    #[test]
    fn quantiles_are_within_one_bin() {
        let (m, b, n) = run((0..10_000).map(|i| i as f64 * 1e-4), 1.5, 512);
        for q in [0.5, 0.95, 0.99, 0.9973] {
            let x = b.quantile(q, n, m.max);
            assert!((x - q).abs() <= b.width(), "q = {q}: {x}");
        }
        let st = stats(&m, &b, n);
        assert_eq!(st.max, 0.9999);
        assert!((st.mean - 0.49995).abs() < 1e-12);
        assert_eq!(st.overflow, 0);
    }

    /// A quantile that falls in the overflow is reported as the exact maximum.
    #[test]
    fn overflow_quantile_is_the_max() {
        let (m, b, n) = run([0.1, 5.0, 7.0, 9.0, f64::INFINITY].into_iter(), 1.0, 10);
        let st = stats(&m, &b, n);
        assert_eq!(st.overflow, 4);
        assert_eq!(st.p99, f64::INFINITY);
        assert_eq!(b.counts().0[1], 1);
    }
}
