//! [`Simd`] in x86-64 vector registers, and the entry points that compile a kernel for them.
//!
//! Values of [`Avx`] and [`Avx512`] exist only inside [`run_avx`] and [`run_avx512`], which are
//! compiled with the instructions they need and entered only after the processor has been checked
//! ([`super::Isa::run`]). Every method is `inline(always)`, so each intrinsic is compiled into
//! such a function. That is the safety argument of every `unsafe` block in this file.

use super::{LaneKernel, Simd};
use std::arch::x86_64::*;
use std::ops::{Add, Mul, Neg, Sub};

/// `kernel` with [`Avx`] lanes.
///
/// # Safety
/// The processor must support AVX and FMA.
#[target_feature(enable = "avx,fma")]
pub(super) unsafe fn run_avx<K: LaneKernel>(kernel: K) -> K::Output {
    kernel.run::<4, Avx>()
}

/// `kernel` with [`Avx512`] lanes.
///
/// # Safety
/// The processor must support AVX-512F.
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn run_avx512<K: LaneKernel>(kernel: K) -> K::Output {
    kernel.run::<8, Avx512>()
}

/// Modules `$avx` and `$avx512` of the intrinsics of [`Avx`] and [`Avx512`] under the names
/// [`lanes!`] uses: one row per name, the AVX intrinsic then the AVX-512 one.
macro_rules! intrinsics {
    ($avx:ident, $avx512:ident; $($name:ident: $a:ident, $b:ident;)*) => {
        mod $avx {
            $(pub(super) use std::arch::x86_64::$a as $name;)*
        }
        mod $avx512 {
            $(pub(super) use std::arch::x86_64::$b as $name;)*
        }
    };
}

intrinsics! {
    avx, avx512;
    Register: __m256d, __m512d;
    add: _mm256_add_pd, _mm512_add_pd;
    sub: _mm256_sub_pd, _mm512_sub_pd;
    mul: _mm256_mul_pd, _mm512_mul_pd;
    sqrt: _mm256_sqrt_pd, _mm512_sqrt_pd;
    fmadd: _mm256_fmadd_pd, _mm512_fmadd_pd;
    fmsub: _mm256_fmsub_pd, _mm512_fmsub_pd;
    fnmadd: _mm256_fnmadd_pd, _mm512_fnmadd_pd;
    min: _mm256_min_pd, _mm512_min_pd;
    max: _mm256_max_pd, _mm512_max_pd;
    set1: _mm256_set1_pd, _mm512_set1_pd;
    loadu: _mm256_loadu_pd, _mm512_loadu_pd;
    storeu: _mm256_storeu_pd, _mm512_storeu_pd;
    truncate: _mm256_cvttpd_epi32, _mm512_cvttpd_epi32;
    store_integers: _mm_storeu_si128, _mm256_storeu_si256;
}

/// A lane type: `$name`, `$n` lanes in a register of the intrinsics module `$m` (see [`avx`]),
/// with the arithmetic operators and the methods of [`Simd`] that are one intrinsic each, and
/// the truncation to 32-bit integers (`$bytes` of them); the methods that differ between widths
/// (`$rest`: comparisons) are written where the type is made, and so is its negation.
macro_rules! lanes {
    (
        $(#[$doc:meta])*
        $name:ident, $n:literal, $m:ident, $bytes:literal;
        $($rest:tt)*
    ) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug)]
        pub(super) struct $name($m::Register);

        impl Add for $name {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                // SAFETY: see the module docs.
                $name(unsafe { $m::add(self.0, o.0) })
            }
        }

        impl Sub for $name {
            type Output = Self;
            #[inline(always)]
            fn sub(self, o: Self) -> Self {
                // SAFETY: see the module docs.
                $name(unsafe { $m::sub(self.0, o.0) })
            }
        }

        impl Mul for $name {
            type Output = Self;
            #[inline(always)]
            fn mul(self, o: Self) -> Self {
                // SAFETY: see the module docs.
                $name(unsafe { $m::mul(self.0, o.0) })
            }
        }

        impl Simd<$n> for $name {
            #[inline(always)]
            fn splat(x: f64) -> Self {
                // SAFETY: see the module docs.
                $name(unsafe { $m::set1(x) })
            }
            #[inline(always)]
            fn load(x: &[f64; $n]) -> Self {
                // SAFETY: see the module docs; `x` is `$n` readable f64.
                $name(unsafe { $m::loadu(x.as_ptr()) })
            }
            #[inline(always)]
            fn store(self) -> [f64; $n] {
                let mut out = [0.0; $n];
                // SAFETY: see the module docs; `out` is `$n` writable f64.
                unsafe { $m::storeu(out.as_mut_ptr(), self.0) };
                out
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                // SAFETY: see the module docs.
                $name(unsafe { $m::sqrt(self.0) })
            }
            #[inline(always)]
            fn mul_add(self, b: Self, c: Self) -> Self {
                // SAFETY: see the module docs.
                $name(unsafe { $m::fmadd(self.0, b.0, c.0) })
            }
            #[inline(always)]
            fn mul_sub(self, b: Self, c: Self) -> Self {
                // SAFETY: see the module docs.
                $name(unsafe { $m::fmsub(self.0, b.0, c.0) })
            }
            #[inline(always)]
            fn neg_mul_add(self, b: Self, c: Self) -> Self {
                // SAFETY: see the module docs.
                $name(unsafe { $m::fnmadd(self.0, b.0, c.0) })
            }
            #[inline(always)]
            fn min(self, hi: Self) -> Self {
                // `vminpd a, b` is `a < b ? a : b`, NaN included, at every width.
                // SAFETY: see the module docs.
                $name(unsafe { $m::min(self.0, hi.0) })
            }
            #[inline(always)]
            fn max(self, lo: Self) -> Self {
                // SAFETY: see the module docs.
                $name(unsafe { $m::max(self.0, lo.0) })
            }
            #[inline(always)]
            fn truncate(self) -> [u32; $n] {
                let mut out = [0; $n];
                // SAFETY: see the module docs; `out` is `$bytes` writable bytes.
                unsafe { $m::store_integers(out.as_mut_ptr().cast(), $m::truncate(self.0)) };
                out
            }
            $($rest)*
        }
    };
}

lanes! {
    /// Four lanes in a `ymm` register (see the module docs).
    Avx, 4, avx, 16;
    #[inline(always)]
    fn lt(self, o: Self) -> u32 {
        // SAFETY: see the module docs.
        unsafe { _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(self.0, o.0)) as u32 }
    }
    #[inline(always)]
    fn le(self, o: Self) -> u32 {
        // SAFETY: see the module docs.
        unsafe { _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LE_OQ>(self.0, o.0)) as u32 }
    }
}

impl Neg for Avx {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        // Flipping the sign bit is what `-x` does to an f64.
        // SAFETY: see the module docs.
        Avx(unsafe { _mm256_xor_pd(self.0, _mm256_set1_pd(-0.0)) })
    }
}

lanes! {
    /// Eight lanes in a `zmm` register (see the module docs).
    Avx512, 8, avx512, 32;
    #[inline(always)]
    fn lt(self, o: Self) -> u32 {
        // SAFETY: see the module docs.
        u32::from(unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.0, o.0) })
    }
    #[inline(always)]
    fn le(self, o: Self) -> u32 {
        // SAFETY: see the module docs.
        u32::from(unsafe { _mm512_cmp_pd_mask::<_CMP_LE_OQ>(self.0, o.0) })
    }
}

impl Neg for Avx512 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        // Flipping the sign bit, as integers: the floating-point xor is AVX-512DQ.
        // SAFETY: see the module docs.
        Avx512(unsafe {
            _mm512_castsi512_pd(_mm512_xor_si512(
                _mm512_castpd_si512(self.0),
                _mm512_set1_epi64(i64::MIN),
            ))
        })
    }
}
