//! Sines and cosines of several angles at once, for the joint angles of a pose.
//!
//! The library's `sin_cos` handles one argument at a time with branches on its size; a pose needs
//! one per joint, and a parameter Jacobian spends a third of its time there. [`sin_cos_batch`]
//! evaluates up to eight arguments side by side with the same arithmetic for each (no branch, no
//! table), compiled with the processor's vector instructions (`lanes::Isa`):
//!
//! * reduction by `k = round(x · 2/π)`: `r = x − k·π/2` with π/2 split into three parts of 33
//!   significant bits or fewer, so that each product with `k` is exact for `|k| < 2²⁰`
//!   (Cody and Waite), leaving `|r| ≤ π/4`;
//! * the Taylor series of `sin r` to `r¹⁷` and of `cos r` to `r¹⁸`: the first terms left out are
//!   below `10⁻¹⁹` on `|r| ≤ π/4`, far under the rounding of the result;
//! * the quadrant `k mod 4` swaps and negates the two.
//!
//! The results agree with the library's to a few units in the last place (tests); arguments of
//! magnitude above [`REDUCED`] (or not finite) are left to the library.
//!
//! [`sin_cos_small`] is the scalar series for the small angles of errors (joint errors of a
//! simulated robot), where the library's branches cost more than the few terms needed.

use super::lanes::{Isa, LaneKernel, Simd};

/// The largest argument magnitude reduced here (rad); larger ones go to `f64::sin_cos`.
pub const REDUCED: f64 = 1.0e5;

/// π/2 in three parts: the first two have 33 significant bits, so `k·PIO2_1` and `k·PIO2_2` are
/// exact for `|k| < 2²⁰`.
const PIO2_1: f64 = 1.570_796_326_734_125_6;
const PIO2_2: f64 = 6.077_100_506_506_192e-11;
const PIO2_3: f64 = 2.022_266_248_795_950_6e-21;

/// Adding and subtracting `1.5·2⁵²` rounds to the nearest integer (ties to even) for magnitudes
/// below `2⁵¹`.
const ROUND: f64 = 6_755_399_441_055_744.0;

/// Arguments evaluated side by side.
pub const BATCH: usize = 8;

/// The Taylor coefficients of `(sin r − r) / r³` in `z = r²`, highest power first (to `r¹⁷`).
const SIN: [f64; 8] = [
    1.0 / 355_687_428_096_000.0,
    -1.0 / 1_307_674_368_000.0,
    1.0 / 6_227_020_800.0,
    -1.0 / 39_916_800.0,
    1.0 / 362_880.0,
    -1.0 / 5040.0,
    1.0 / 120.0,
    -1.0 / 6.0,
];

/// The Taylor coefficients of `(cos r − 1) / r²` in `z = r²`, highest power first (to `r¹⁸`).
const COS: [f64; 9] = [
    -1.0 / 6_402_373_705_728_000.0,
    1.0 / 20_922_789_888_000.0,
    -1.0 / 87_178_291_200.0,
    1.0 / 479_001_600.0,
    -1.0 / 3_628_800.0,
    1.0 / 40_320.0,
    -1.0 / 720.0,
    1.0 / 24.0,
    -0.5,
];

/// `(sin r, cos r)` by the last `terms` coefficients of [`SIN`] and `terms + 1` of [`COS`]
/// (Horner's rule in `r²`).
#[inline(always)]
fn series(r: f64, terms: usize) -> (f64, f64) {
    let z = r * r;
    let s = horner(z, &SIN[SIN.len() - terms..]);
    let c = horner(z, &COS[COS.len() - terms - 1..]);
    (r + r * (z * s), 1.0 + z * c)
}

/// `Σ cₖ z^(n−k)` for coefficients `c` highest power first, by Horner's rule. A function of its
/// own, not a closure, so that it is inlined into every kernel that calls it.
#[inline(always)]
fn horner(z: f64, c: &[f64]) -> f64 {
    c[1..].iter().fold(c[0], |acc, &c| z * acc + c)
}

/// `x.sin_cos()` for the small angles of joint errors, by the Taylor series to x⁹ (sine) and
/// x¹⁰ (cosine): for |x| ≤ 0.1 the first omitted terms are below 3·10⁻¹⁹ x and 3·10⁻²¹, far under
/// the rounding of the result, so this agrees with the library function to an ulp or two;
/// larger angles go to the library function.
#[inline]
pub fn sin_cos_small(x: f64) -> (f64, f64) {
    if x.abs() > 0.1 {
        return x.sin_cos();
    }
    series(x, 4)
}

/// `(sin, cos)` of one reduced argument `|r| ≤ π/4`.
#[inline(always)]
fn kernel(r: f64) -> (f64, f64) {
    series(r, SIN.len())
}

/// `(sin x, cos x)` of every lane of `x`, each loop over the lanes one vector operation where
/// the instructions allow; lanes above [`REDUCED`] (or not finite) are the library's. Inlined,
/// so a lane kernel that calls it compiles it with its own instructions; [`sin_cos_batch`]
/// chooses them elsewhere.
#[inline(always)]
pub(crate) fn batch(x: &[f64; BATCH], out: &mut [(f64, f64); BATCH]) {
    let mut r = [0.0; BATCH];
    let mut quadrant = [0u64; BATCH];
    for i in 0..BATCH {
        let x = if x[i].abs() <= REDUCED { x[i] } else { 0.0 };
        let shifted = x * std::f64::consts::FRAC_2_PI + ROUND;
        let k = shifted - ROUND;
        r[i] = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3;
        // The last bits of the shifted sum are k in two's complement.
        quadrant[i] = shifted.to_bits() & 3;
    }
    let mut sin = [0.0; BATCH];
    let mut cos = [0.0; BATCH];
    for i in 0..BATCH {
        (sin[i], cos[i]) = kernel(r[i]);
    }
    for i in 0..BATCH {
        let (s, c) = (sin[i], cos[i]);
        let (s, c) = if quadrant[i] & 1 == 1 {
            (c, -s)
        } else {
            (s, c)
        };
        out[i] = if quadrant[i] & 2 == 2 {
            (-s, -c)
        } else {
            (s, c)
        };
    }
    for i in 0..BATCH {
        let inside = x[i].abs() <= REDUCED; // false for NaN
        if !inside {
            out[i] = x[i].sin_cos();
        }
    }
}

/// [`batch`] as a lane kernel, compiled with the widest instructions of the processor (the
/// arithmetic is the same in every case: the results do not depend on the processor).
struct Batch<'a> {
    x: &'a [f64; BATCH],
    out: &'a mut [(f64, f64); BATCH],
}

impl LaneKernel for Batch<'_> {
    type Output = ();

    #[inline(always)]
    fn run<const N: usize, V: Simd<N>>(self) {
        batch(self.x, self.out)
    }
}

/// `(sin x, cos x)` of each argument (up to [`BATCH`]) to a few units in the last place; the
/// other entries of the result are `(0, 1)`.
///
/// # Panics
/// If there are more than [`BATCH`] arguments.
pub fn sin_cos_batch(x: &[f64]) -> [(f64, f64); BATCH] {
    let mut args = [0.0; BATCH];
    args[..x.len()].copy_from_slice(x);
    let mut out = [(0.0, 1.0); BATCH];
    Isa::detect().run(Batch {
        x: &args,
        out: &mut out,
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// `out[i] = x[i].sin_cos()` by [`sin_cos_batch`], [`BATCH`] arguments at a time.
    fn sin_cos_into(x: &[f64], out: &mut [(f64, f64)]) {
        assert_eq!(x.len(), out.len(), "one result per argument");
        for (x, out) in x.chunks(BATCH).zip(out.chunks_mut(BATCH)) {
            out.copy_from_slice(&sin_cos_batch(x)[..x.len()]);
        }
    }

    /// Units in the last place between `a` and the library's `b`, counted at `b`'s magnitude
    /// (at least that of 1/4, where the results near a zero of the function are absolute).
    fn ulps(a: f64, b: f64) -> f64 {
        (a - b).abs() / (f64::EPSILON * b.abs().max(0.25))
    }

    fn worst_over(xs: &[f64]) -> f64 {
        let mut out = vec![(0.0, 0.0); xs.len()];
        sin_cos_into(xs, &mut out);
        xs.iter()
            .zip(&out)
            .map(|(&x, &(s, c))| {
                let (es, ec) = x.sin_cos();
                ulps(s, es).max(ulps(c, ec))
            })
            .fold(0.0, f64::max)
    }

    /// Joint angles (a few turns), multiples of π/4 and their neighbours, and arguments up to
    /// the reduction limit: within 2 units in the last place of the library (4 near the limit,
    /// where the reduced argument carries the rounding of `x − k·π/2` for `k` near 6·10⁴).
    #[test]
    fn agrees_with_the_library() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let joints: Vec<f64> = (0..100_003)
            .map(|_| rng.random_range(-20.0..20.0))
            .collect();
        assert!(worst_over(&joints) <= 2.0, "{}", worst_over(&joints));
        let octants: Vec<f64> = (-64..=64)
            .flat_map(|k| {
                let x = k as f64 * std::f64::consts::FRAC_PI_4;
                [x.next_down(), x, x.next_up()]
            })
            .collect();
        assert!(worst_over(&octants) <= 2.0, "{}", worst_over(&octants));
        let large: Vec<f64> = (0..10_001)
            .map(|_| rng.random_range(-REDUCED..REDUCED))
            .collect();
        assert!(worst_over(&large) <= 4.0, "{}", worst_over(&large));
    }

    /// Tiny, zero, signed zero and the limits of the reduction.
    #[test]
    fn edge_arguments() {
        assert!(worst_over(&[0.0, -0.0, 1e-300, -1e-20]) <= 1.0);
        assert!(worst_over(&[REDUCED, -REDUCED]) <= 4.0);
        let mut out = [(1.0, 1.0); 2];
        sin_cos_into(&[0.0, -0.0], &mut out);
        assert_eq!(out, [(0.0, 1.0), (0.0, 1.0)]);
    }

    /// Beyond the reduction, and not finite: the library's results, bit for bit (NaN for NaN and
    /// the infinities).
    #[test]
    fn beyond_the_reduction_is_the_library() {
        let xs = [
            REDUCED * 1.5,
            -3.0e9,
            1e300,
            f64::INFINITY,
            f64::NAN,
            0.5,
            1.0,
        ];
        let mut out = vec![(0.0, 0.0); xs.len()];
        sin_cos_into(&xs, &mut out);
        for (&x, &(s, c)) in xs.iter().zip(&out).take(5) {
            let (es, ec) = x.sin_cos();
            assert_eq!(s.to_bits(), es.to_bits(), "{x}");
            assert_eq!(c.to_bits(), ec.to_bits(), "{x}");
        }
    }
}
