//! A small interval type with outward rounding, and the interval vectors, matrices and frames the
//! enclosures of the kinematics need.
//!
//! Every operation returns an interval that contains the exact result of the operation on any
//! points of its operands. Arithmetic is done in round-to-nearest and each bound is then moved one
//! ulp outward (`next_down`/`next_up`): a correctly rounded `+ − ×` is within half an ulp of the
//! exact value, so one ulp outward contains it. Bounds below 1e-150 in magnitude are moved to
//! ±1e-150 instead, which keeps subnormal numbers (and their slow arithmetic) out. `sin`, `cos` and `sqrt` are widened by two ulps:
//! IEEE 754 rounds `sqrt` correctly, and the platform's `sin`/`cos` (glibc's, and Rust's on every
//! tier-1 target) are accurate to within one ulp.

use std::ops::{Add, Mul, Neg, Sub};

/// A closed interval `[lo, hi]` of real numbers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    lo: f64,
    hi: f64,
}

/// Magnitudes below this are rounded outward to `±TINY` instead of by one ulp. An exact zero
/// widened by an ulp becomes a subnormal number, and x86 processors multiply subnormals about a
/// hundred times slower than normal numbers: this keeps every bound 0 or at least `TINY` in
/// magnitude, and `TINY² ≈ 1e-300` is still normal. At the scale of kinematics (lengths and their
/// derivatives are 1e-12 and up) the widening is invisible.
const TINY: f64 = 1e-150;

/// A number at or below `x`, for a rounded `x` within an ulp of the exact value.
#[inline]
fn down(x: f64) -> f64 {
    if x.abs() < TINY { -TINY } else { x.next_down() }
}

/// A number at or above `x`, for a rounded `x` within an ulp of the exact value.
#[inline]
fn up(x: f64) -> f64 {
    if x.abs() < TINY { TINY } else { x.next_up() }
}

/// Whether some `offset + k · period` (k an integer) lies in `[a, b]`, answering yes also when it
/// is just outside: the caller then includes an extremum it may not reach, which widens the
/// enclosure but never loses a value. The slack covers the rounding of `offset + k · period` and
/// of π itself for arguments up to about 10⁶ rad.
fn hits_grid(a: f64, b: f64, offset: f64, period: f64) -> bool {
    let slack = 1e-9 * (1.0 + a.abs().max(b.abs()));
    let k = ((a - slack - offset) / period).ceil();
    offset + k * period <= b + slack
}

impl Interval {
    /// `[lo, hi]`; the bounds are swapped if given in the wrong order.
    #[inline]
    pub fn new(lo: f64, hi: f64) -> Self {
        if lo <= hi {
            Interval { lo, hi }
        } else {
            Interval { lo: hi, hi: lo }
        }
    }

    /// The degenerate interval `[x, x]`: an exactly known number.
    #[inline]
    pub fn point(x: f64) -> Self {
        Interval { lo: x, hi: x }
    }

    /// Lower bound.
    #[inline]
    pub fn lo(self) -> f64 {
        self.lo
    }

    /// Upper bound.
    #[inline]
    pub fn hi(self) -> f64 {
        self.hi
    }

    /// Midpoint (rounded; not an enclosure).
    #[inline]
    pub fn mid(self) -> f64 {
        0.5 * self.lo + 0.5 * self.hi
    }

    /// Width `hi − lo` (rounded up).
    #[inline]
    pub fn width(self) -> f64 {
        up(self.hi - self.lo)
    }

    /// Magnitude: the largest |x| in the interval.
    #[inline]
    pub fn mag(self) -> f64 {
        self.lo.abs().max(self.hi.abs())
    }

    /// Whether `x` lies in the interval.
    #[inline]
    pub fn contains(self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }

    /// The smallest interval holding both.
    #[inline]
    pub fn hull(self, other: Interval) -> Interval {
        Interval {
            lo: self.lo.min(other.lo),
            hi: self.hi.max(other.hi),
        }
    }

    /// `{|x|}`.
    #[inline]
    pub fn abs(self) -> Interval {
        if self.lo >= 0.0 {
            self
        } else if self.hi <= 0.0 {
            -self
        } else {
            Interval {
                lo: 0.0,
                hi: self.mag(),
            }
        }
    }

    /// The sign of every point, with Clarke's generalised derivative of |x| at 0: `[1, 1]` for a
    /// positive interval, `[−1, −1]` for a negative one, `[−1, 1]` if it holds 0.
    #[inline]
    pub fn sign(self) -> Interval {
        if self.lo > 0.0 {
            Interval::point(1.0)
        } else if self.hi < 0.0 {
            Interval::point(-1.0)
        } else {
            Interval { lo: -1.0, hi: 1.0 }
        }
    }

    /// `{w · x}` for a number `w ≥ 0`: two products instead of four.
    #[inline]
    pub fn scale(self, w: f64) -> Interval {
        debug_assert!(w >= 0.0);
        Interval {
            lo: down(self.lo * w),
            hi: up(self.hi * w),
        }
    }

    /// `{σ · x}` for every σ in a sign interval from [`Interval::sign`] (`[1, 1]`, `[−1, −1]` or
    /// `[−1, 1]`); exact.
    #[inline]
    pub fn times_sign(self, sign: Interval) -> Interval {
        if sign.lo == sign.hi {
            if sign.lo > 0.0 { self } else { -self }
        } else {
            let m = self.mag();
            Interval { lo: -m, hi: m }
        }
    }

    /// `{x²}`, tight when the interval holds 0 (unlike `self * self`).
    #[inline]
    pub fn sqr(self) -> Interval {
        let a = self.abs();
        Interval {
            lo: down(a.lo * a.lo).max(0.0),
            hi: up(a.hi * a.hi),
        }
    }

    /// `{√x}` of the non-negative part.
    #[inline]
    pub fn sqrt(self) -> Interval {
        let lo = self.lo.max(0.0);
        let hi = self.hi.max(0.0);
        Interval {
            lo: down(down(lo.sqrt())).max(0.0),
            hi: up(up(hi.sqrt())),
        }
    }

    /// `{sin x}`.
    pub fn sin(self) -> Interval {
        use std::f64::consts::FRAC_PI_2;
        self.periodic(f64::sin, FRAC_PI_2, -FRAC_PI_2)
    }

    /// `{cos x}`.
    pub fn cos(self) -> Interval {
        self.periodic(f64::cos, 0.0, std::f64::consts::PI)
    }

    /// `{f x}` for `f` of period 2π with values in `[−1, 1]`, its maxima of 1 at `peak + 2πk`
    /// and its minima of −1 at `trough + 2πk`, monotone between them (sine and cosine).
    #[inline]
    fn periodic(self, f: fn(f64) -> f64, peak: f64, trough: f64) -> Interval {
        use std::f64::consts::TAU;
        // A width of a turn or more (or NaN) reaches every value.
        if (self.hi - self.lo).partial_cmp(&TAU) != Some(std::cmp::Ordering::Less) {
            return Interval { lo: -1.0, hi: 1.0 };
        }
        let (a, b) = (f(self.lo), f(self.hi));
        let mut lo = down(down(a.min(b)));
        let mut hi = up(up(a.max(b)));
        if hits_grid(self.lo, self.hi, peak, TAU) {
            hi = 1.0;
        }
        if hits_grid(self.lo, self.hi, trough, TAU) {
            lo = -1.0;
        }
        Interval {
            lo: lo.max(-1.0),
            hi: hi.min(1.0),
        }
    }
}

impl Add for Interval {
    type Output = Interval;
    #[inline]
    fn add(self, rhs: Interval) -> Interval {
        Interval {
            lo: down(self.lo + rhs.lo),
            hi: up(self.hi + rhs.hi),
        }
    }
}

impl Sub for Interval {
    type Output = Interval;
    #[inline]
    fn sub(self, rhs: Interval) -> Interval {
        Interval {
            lo: down(self.lo - rhs.hi),
            hi: up(self.hi - rhs.lo),
        }
    }
}

impl Neg for Interval {
    type Output = Interval;
    #[inline]
    fn neg(self) -> Interval {
        // Exact: negation only flips the sign bit.
        Interval {
            lo: -self.hi,
            hi: -self.lo,
        }
    }
}

impl Mul for Interval {
    type Output = Interval;
    #[inline]
    fn mul(self, rhs: Interval) -> Interval {
        let (a, b, c, d) = (
            self.lo * rhs.lo,
            self.lo * rhs.hi,
            self.hi * rhs.lo,
            self.hi * rhs.hi,
        );
        Interval {
            lo: down(a.min(b).min(c).min(d)),
            hi: up(a.max(b).max(c).max(d)),
        }
    }
}

impl Mul<f64> for Interval {
    type Output = Interval;
    #[inline]
    fn mul(self, rhs: f64) -> Interval {
        self * Interval::point(rhs)
    }
}

/// An interval 3-vector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IVec3(pub [Interval; 3]);

impl IVec3 {
    /// The zero vector.
    pub const ZERO: IVec3 = IVec3([Interval { lo: 0.0, hi: 0.0 }; 3]);

    /// The degenerate vector of a point.
    pub fn point(v: &nalgebra::Vector3<f64>) -> IVec3 {
        IVec3([
            Interval::point(v.x),
            Interval::point(v.y),
            Interval::point(v.z),
        ])
    }

    /// `self × rhs`.
    #[inline]
    pub fn cross(&self, rhs: &IVec3) -> IVec3 {
        let (a, b) = (&self.0, &rhs.0);
        IVec3([
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ])
    }

    /// `self + rhs`.
    #[inline]
    pub fn add(&self, rhs: &IVec3) -> IVec3 {
        IVec3([
            self.0[0] + rhs.0[0],
            self.0[1] + rhs.0[1],
            self.0[2] + rhs.0[2],
        ])
    }
}

/// An interval 3 × 3 matrix, row-major.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IMat3(pub [[Interval; 3]; 3]);

impl IMat3 {
    /// The degenerate matrix of a point.
    pub fn point(m: &nalgebra::Matrix3<f64>) -> IMat3 {
        IMat3(std::array::from_fn(|i| {
            std::array::from_fn(|j| Interval::point(m[(i, j)]))
        }))
    }

    /// Column `j` (a frame's axis).
    #[inline]
    pub fn column(&self, j: usize) -> IVec3 {
        IVec3([self.0[0][j], self.0[1][j], self.0[2][j]])
    }

    /// `self · v`.
    #[inline]
    pub fn mul_vec(&self, v: &IVec3) -> IVec3 {
        IVec3(std::array::from_fn(|i| {
            self.0[i][0] * v.0[0] + self.0[i][1] * v.0[1] + self.0[i][2] * v.0[2]
        }))
    }

    /// `self · rhs`.
    #[inline]
    pub fn mul_mat(&self, rhs: &IMat3) -> IMat3 {
        IMat3(std::array::from_fn(|i| {
            std::array::from_fn(|j| {
                self.0[i][0] * rhs.0[0][j] + self.0[i][1] * rhs.0[1][j] + self.0[i][2] * rhs.0[2][j]
            })
        }))
    }
}

/// An interval rigid transform `x ↦ r·x + p`: every frame whose rotation and origin lie in the
/// boxes (a superset of the rigid transforms it encloses).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IFrame {
    /// Rotation.
    pub r: IMat3,
    /// Origin.
    pub p: IVec3,
}

impl IFrame {
    /// The degenerate interval frame of a point frame.
    pub fn point(f: &crate::kinematics::Frame) -> IFrame {
        IFrame {
            r: IMat3::point(&f.r),
            p: IVec3::point(&f.p),
        }
    }

    /// `self · rhs`.
    #[inline]
    pub fn compose(&self, rhs: &IFrame) -> IFrame {
        IFrame {
            r: self.r.mul_mat(&rhs.r),
            p: self.p.add(&self.r.mul_vec(&rhs.p)),
        }
    }

    /// The image of a point: `r·v + p`.
    #[inline]
    pub fn apply(&self, v: &IVec3) -> IVec3 {
        self.p.add(&self.r.mul_vec(v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn interval() -> impl Strategy<Value = Interval> {
        (-10.0..10.0f64, 0.0..7.0f64).prop_map(|(lo, w)| Interval::new(lo, lo + w))
    }

    fn inside(i: Interval, u: f64) -> f64 {
        (i.lo + u * (i.hi - i.lo)).clamp(i.lo, i.hi)
    }

    proptest! {
        /// Every operation's result holds the operation applied to points of its operands.
        #[test]
        fn operations_contain_their_point_results(
            a in interval(), b in interval(), u in 0.0..=1.0f64, v in 0.0..=1.0f64,
        ) {
            let (x, y) = (inside(a, u), inside(b, v));
            prop_assert!((a + b).contains(x + y));
            prop_assert!((a - b).contains(x - y));
            prop_assert!((a * b).contains(x * y));
            prop_assert!((-a).contains(-x));
            prop_assert!(a.sqr().contains(x * x));
            prop_assert!(a.abs().contains(x.abs()));
            prop_assert!(a.sin().contains(x.sin()));
            prop_assert!(a.cos().contains(x.cos()));
            prop_assert!(a.abs().sqrt().contains(x.abs().sqrt()));
        }
    }

    #[test]
    fn sin_and_cos_reach_their_extrema_inside_the_interval() {
        use std::f64::consts::{FRAC_PI_2, PI};
        let around_half_pi = Interval::new(FRAC_PI_2 - 0.1, FRAC_PI_2 + 0.1);
        assert_eq!(around_half_pi.sin().hi(), 1.0);
        assert!(around_half_pi.sin().lo() < (FRAC_PI_2 - 0.1).sin());
        let around_pi = Interval::new(PI - 0.1, PI + 0.1);
        assert_eq!(around_pi.cos().lo(), -1.0);
        // Away from the extrema the enclosure is the endpoints' values, a few ulps wide.
        let monotone = Interval::new(0.1, 0.2);
        assert!((monotone.sin().lo() - 0.1f64.sin()).abs() < 1e-15);
        assert!((monotone.sin().hi() - 0.2f64.sin()).abs() < 1e-15);
    }

    #[test]
    fn outward_rounding_keeps_a_sum_that_round_to_nearest_loses() {
        // 0.1 + 0.2 rounds to 0.30000000000000004; the exact sum of the two doubles is below it.
        let s = Interval::point(0.1) + Interval::point(0.2);
        assert!(s.lo() < 0.1 + 0.2 && s.hi() > 0.1 + 0.2);
    }
}
