//! The magnitudes a problem file may hold: what the program can compute with in 64-bit floating
//! point, with room to spare. Every limit is in SI units (metres, radians) and documented in
//! `problems/README.md`.
//!
//! A quantity past these is not a robot: a 1e300 mm link squares to infinity in the first norm,
//! a 1e-300 m tolerance makes a cost B/t infinite, and either turns every figure into NaN. They
//! are rejected where they are written, with the limit in the message.

use crate::units::Dimension;

/// The largest length of the geometry (link lengths a and offsets d, base and tool offsets,
/// prismatic joint values and limits), in metres: 1000 km. Products of two such lengths and a
/// sum over thousands of them stay far below `f64::MAX` (about 1.8e308).
pub const MAX_LENGTH: f64 = 1e6;

/// The largest angle of the geometry (twists α, angles θ, base and tool roll-pitch-yaw, revolute
/// joint values and limits), in radians. Any finite angle has a finite sine, but θ + q and the
/// width of a joint range must stay finite too; 1e6 rad is some 160,000 turns.
pub const MAX_ANGLE: f64 = 1e6;

/// The smallest and largest length tolerance, allocation bound and length target, in metres:
/// 1 pm to 1000 km. A tolerance enters squares and reciprocals (costs B/t, the scale √(t_min
/// t_max)), which stay well inside the normal range of `f64` here.
pub const LENGTH_TOLERANCE: (f64, f64) = (1e-12, 1e6);

/// The smallest and largest angle tolerance, allocation bound and orientation target, in
/// radians: 1e-15 rad to π. An angle error beyond half a turn is not an error of that angle.
pub const ANGLE_TOLERANCE: (f64, f64) = (1e-15, std::f64::consts::PI);

/// The largest sensitivity of a linear model in magnitude, in metres per metre or metres per
/// radian: the lever arm of a 1000 km link, like [`MAX_LENGTH`].
pub const MAX_SENSITIVITY: f64 = 1e6;

/// The range of the coverage factor k of the normal distribution (t = k σ). With the largest
/// tolerance, σ stays below 1e9 m.
pub const COVERAGE_FACTOR: (f64, f64) = (1e-3, 1e3);

/// The range of the exponent k of the reciprocal-power and Michael–Siddall cost models. Cost
/// laws in use have k of 0.5 to 3. At the top, t^k stays computable: (1e-3)^100 = 1e-300. At
/// the bottom, the power cone of A + B/tᵏ has α = 1/(1 + k), which is 1 (no cone) once k is
/// below the precision of 1 + k, about 1e-16; 0.01 keeps α well inside (0, 1).
pub const COST_EXPONENT: (f64, f64) = (0.01, 100.0);

/// The largest cost of one source, at its bounds and at its given tolerance. A marginal cost is
/// a cost's derivative by a tolerance, about k · cost / t: with k ≤ 100 and t ≥ 1e-15 it stays
/// below 1e120 here, where costs near `f64::MAX` overflow it.
pub const MAX_COST: f64 = 1e100;

/// The most robots a Monte Carlo simulates: 10¹⁰, hours at the kernel's speed on a 100-pose
/// set; a count beyond it would run for years.
pub const MAX_SAMPLES: u64 = 10_000_000_000;

/// The most joint values random poses may hold: `count` times the number of joints. A million
/// poses of up to 20 joints, 160 MB; a long chain gets fewer poses.
pub const MAX_RANDOM_JOINT_VALUES: i64 = 20_000_000;

/// The geometry limit of dimension `dim` ([`MAX_LENGTH`] or [`MAX_ANGLE`]).
pub fn geometry(dim: Dimension) -> f64 {
    match dim {
        Dimension::Length => MAX_LENGTH,
        Dimension::Angle => MAX_ANGLE,
    }
}

/// The tolerance range of dimension `dim` ([`LENGTH_TOLERANCE`] or [`ANGLE_TOLERANCE`]).
pub fn tolerance(dim: Dimension) -> (f64, f64) {
    match dim {
        Dimension::Length => LENGTH_TOLERANCE,
        Dimension::Angle => ANGLE_TOLERANCE,
    }
}

/// What a message says of a value past a limit.
pub(crate) const BEYOND: &str = "(beyond the range this program computes in)";

/// The tolerance range of `dim` as a message writes it: "1e-12 m to 1e6 m".
pub(crate) fn tolerance_text(dim: Dimension) -> &'static str {
    match dim {
        Dimension::Length => "1e-12 m to 1e6 m",
        Dimension::Angle => "1e-15 rad to pi rad (180 deg)",
    }
}

/// The geometry limit of `dim` as a message writes it: "1e6 m".
pub(crate) fn geometry_text(dim: Dimension) -> &'static str {
    match dim {
        Dimension::Length => "1e6 m",
        Dimension::Angle => "1e6 rad",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_texts_say_the_numbers() {
        assert_eq!(
            format!("{:e} m to {:e} m", LENGTH_TOLERANCE.0, LENGTH_TOLERANCE.1),
            "1e-12 m to 1e6 m"
        );
        assert!(tolerance_text(Dimension::Length).starts_with("1e-12 m to 1e6 m"));
        assert!(
            tolerance_text(Dimension::Angle).starts_with(&format!("{:e} rad", ANGLE_TOLERANCE.0))
        );
        assert_eq!(
            geometry_text(Dimension::Length),
            format!("{:e} m", MAX_LENGTH)
        );
        assert_eq!(
            geometry_text(Dimension::Angle),
            format!("{:e} rad", MAX_ANGLE)
        );
    }

    #[test]
    fn squares_and_reciprocals_at_the_limits_are_normal_numbers() {
        for dim in [Dimension::Length, Dimension::Angle] {
            let (lo, hi) = tolerance(dim);
            for t in [lo, hi] {
                assert!((t * t).is_normal() && (1.0 / t).is_normal(), "{t}");
            }
            let g = geometry(dim);
            assert!((g * g * 1e4).is_normal());
        }
        let (k_min, k_max) = COST_EXPONENT;
        assert!((1e-3f64).powf(k_max).is_normal());
        assert!(1.0 / (1.0 + k_min) < 1.0 - 1e-3);
        // The largest marginal cost, k · cost / t at the smallest angle tolerance.
        assert!((k_max * MAX_COST / ANGLE_TOLERANCE.0).is_normal());
    }
}
