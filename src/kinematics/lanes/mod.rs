//! The same arithmetic on several chains at once, one chain per lane of a vector register.
//!
//! [`Simd`] is the set of lane operations the batched kernels are written in. Every operation is
//! the IEEE 754 operation applied lane by lane, each fused multiply-add rounded once, with no
//! reassociation, so its three implementations give the same bits (but for the payload of a NaN,
//! which IEEE 754 leaves open):
//!
//! * [`Portable`], plain arrays for any processor (its fused multiply-add is `f64::mul_add`, a
//!   library call where the target has no FMA instruction);
//! * `Avx`, 4 lanes in a 256-bit register, with the AVX and FMA instructions;
//! * `Avx512`, 8 lanes in a 512-bit register, with the AVX-512F instructions.
//!
//! A kernel that treats its lanes independently therefore gives the same result whatever its
//! lane width and whatever the processor. A kernel is written once, generic over the lane type,
//! as a [`LaneKernel`]; [`Isa::run`] runs it with the lanes [`Isa::detect`] finds (the widest the
//! processor has, checked at run time), inside a function compiled for those instructions.
//!
//! The kernels of the DH chain are in [`dh`], those of the URDF-style frame chain in [`frames`];
//! nothing else here assumes a chain model.

pub(crate) mod dh;
pub(crate) mod frames;
#[cfg(test)]
mod tests;
#[cfg(target_arch = "x86_64")]
mod x86;

use std::ops::{Add, Mul, Neg, Sub};

/// `N` values operated on together (see the module docs for the rounding guarantee).
///
/// Implementations other than [`Portable`] hold a processor register, and their values may only
/// be made and used inside a kernel entered through [`Isa::run`]; kernels are therefore written
/// as `#[inline(always)]` functions without closures, so that every operation is compiled into
/// the function that enables the instructions.
pub(crate) trait Simd<const N: usize>:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Neg<Output = Self>
{
    /// Every lane `x`.
    fn splat(x: f64) -> Self;
    /// Lane `l` from `x[l]`.
    fn load(x: &[f64; N]) -> Self;
    /// The lanes, in memory.
    fn store(self) -> [f64; N];
    /// The correctly rounded square root.
    fn sqrt(self) -> Self;
    /// `self · b + c`, rounded once.
    fn mul_add(self, b: Self, c: Self) -> Self;
    /// `self · b − c`, rounded once.
    fn mul_sub(self, b: Self, c: Self) -> Self;
    /// `c − self · b`, rounded once.
    fn neg_mul_add(self, b: Self, c: Self) -> Self;
    /// `if self < hi { self } else { hi }` per lane, so a NaN lane gives `hi`.
    fn min(self, hi: Self) -> Self;
    /// `if self > lo { self } else { lo }` per lane.
    fn max(self, lo: Self) -> Self;
    /// The lanes truncated toward zero, as unsigned integers; each must lie in `[0, 2³¹)`.
    fn truncate(self) -> [u32; N];
    /// Bit `l` set where lane `l` of `self` is `< other`.
    fn lt(self, other: Self) -> u32;
    /// Bit `l` set where lane `l` of `self` is `≤ other`.
    fn le(self, other: Self) -> u32;
}

/// The plain-array implementation of [`Simd`], for any processor and any lane count.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Portable<const N: usize>(pub [f64; N]);

impl<const N: usize> Portable<N> {
    #[inline(always)]
    fn zip(mut self, o: Self, f: fn(f64, f64) -> f64) -> Self {
        for l in 0..N {
            self.0[l] = f(self.0[l], o.0[l]);
        }
        self
    }

    #[inline(always)]
    fn zip3(mut self, b: Self, c: Self, f: fn(f64, f64, f64) -> f64) -> Self {
        for l in 0..N {
            self.0[l] = f(self.0[l], b.0[l], c.0[l]);
        }
        self
    }

    #[inline(always)]
    fn mask(self, o: Self, f: fn(f64, f64) -> bool) -> u32 {
        let mut m = 0;
        for l in 0..N {
            m |= u32::from(f(self.0[l], o.0[l])) << l;
        }
        m
    }
}

impl<const N: usize> Add for Portable<N> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self.zip(o, |a, b| a + b)
    }
}

impl<const N: usize> Sub for Portable<N> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self.zip(o, |a, b| a - b)
    }
}

impl<const N: usize> Mul for Portable<N> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        self.zip(o, |a, b| a * b)
    }
}

impl<const N: usize> Neg for Portable<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(mut self) -> Self {
        for x in &mut self.0 {
            *x = -*x;
        }
        self
    }
}

impl<const N: usize> Simd<N> for Portable<N> {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Portable([x; N])
    }
    #[inline(always)]
    fn load(x: &[f64; N]) -> Self {
        Portable(*x)
    }
    #[inline(always)]
    fn store(self) -> [f64; N] {
        self.0
    }
    #[inline(always)]
    fn sqrt(mut self) -> Self {
        for x in &mut self.0 {
            *x = x.sqrt();
        }
        self
    }
    #[inline(always)]
    fn mul_add(self, b: Self, c: Self) -> Self {
        self.zip3(b, c, f64::mul_add)
    }
    #[inline(always)]
    fn mul_sub(self, b: Self, c: Self) -> Self {
        self.zip3(b, c, |a, b, c| a.mul_add(b, -c))
    }
    #[inline(always)]
    fn neg_mul_add(self, b: Self, c: Self) -> Self {
        self.zip3(b, c, |a, b, c| (-a).mul_add(b, c))
    }
    #[inline(always)]
    fn min(self, hi: Self) -> Self {
        self.zip(hi, |a, b| if a < b { a } else { b })
    }
    #[inline(always)]
    fn max(self, lo: Self) -> Self {
        self.zip(lo, |a, b| if a > b { a } else { b })
    }
    #[inline(always)]
    fn truncate(self) -> [u32; N] {
        let mut out = [0; N];
        for (o, &x) in out.iter_mut().zip(&self.0) {
            *o = x as u32;
        }
        out
    }
    #[inline(always)]
    fn lt(self, o: Self) -> u32 {
        self.mask(o, |a, b| a < b)
    }
    #[inline(always)]
    fn le(self, o: Self) -> u32 {
        self.mask(o, |a, b| a <= b)
    }
}

/// A computation written once for any lane type, run by [`Isa::run`].
///
/// `run` must be `#[inline(always)]`, and so must everything it calls on lane values (see
/// [`Simd`]).
pub(crate) trait LaneKernel {
    /// What the kernel returns.
    type Output;
    /// The kernel with `N` lanes of type `V`.
    fn run<const N: usize, V: Simd<N>>(self) -> Self::Output;
}

/// The lane instructions a kernel runs with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Isa {
    /// [`Portable`] with 4 lanes.
    Portable,
    /// 4 lanes with the AVX and FMA instructions (x86-64 only).
    Avx,
    /// 8 lanes with the AVX-512F instructions (x86-64 only).
    Avx512,
}

impl Isa {
    /// Every implementation, narrowest first.
    #[cfg(test)]
    pub const ALL: [Isa; 3] = [Isa::Portable, Isa::Avx, Isa::Avx512];

    /// The implementations other than [`Isa::Portable`] that this processor runs, for tests
    /// that compare them with it; each one it does not run is reported as skipped.
    #[cfg(test)]
    pub fn vector_or_skip() -> Vec<Isa> {
        Isa::ALL
            .into_iter()
            .filter(|&isa| isa != Isa::Portable)
            .filter(|&isa| {
                let ok = isa.is_supported();
                if !ok {
                    eprintln!("skipped: this processor has no {isa:?} lanes");
                }
                ok
            })
            .collect()
    }

    /// The widest lanes this processor runs.
    pub fn detect() -> Isa {
        if Isa::Avx512.is_supported() {
            Isa::Avx512
        } else if Isa::Avx.is_supported() {
            Isa::Avx
        } else {
            Isa::Portable
        }
    }

    /// Whether this processor runs these instructions (the answer is cached by the standard
    /// library after the first question).
    pub fn is_supported(self) -> bool {
        match self {
            Isa::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx => {
                std::arch::is_x86_feature_detected!("avx")
                    && std::arch::is_x86_feature_detected!("fma")
            }
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            Isa::Avx | Isa::Avx512 => false,
        }
    }

    /// Runs `kernel` with these lanes.
    ///
    /// # Panics
    /// If the processor does not run them ([`Isa::is_supported`]).
    pub fn run<K: LaneKernel>(self, kernel: K) -> K::Output {
        assert!(self.is_supported(), "this processor has no {self:?} lanes");
        match self {
            Isa::Portable => kernel.run::<4, Portable<4>>(),
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the processor supports AVX and FMA, asserted above.
            Isa::Avx => unsafe { x86::run_avx(kernel) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the processor supports AVX-512F, asserted above.
            Isa::Avx512 => unsafe { x86::run_avx512(kernel) },
            #[cfg(not(target_arch = "x86_64"))]
            Isa::Avx | Isa::Avx512 => unreachable!("never supported"),
        }
    }
}
