//! Regions of the workspace: joint-space boxes, task-space regions, configuration choices.
//!
//! Each is validated once by its constructor against the chain; past that it cannot be wrong.
//! Everything is SI and in the base frame.

use super::WorkspaceError;
use super::model::ChainModel;
use crate::kinematics::JointKind;
use nalgebra::{Matrix3, Vector3};
use std::f64::consts::{PI, TAU};

/// A box of joint values: one range `[lo, hi]` per joint, inside the joint's limits.
#[derive(Clone, Debug, PartialEq)]
pub struct JointBox {
    lo: Vec<f64>,
    hi: Vec<f64>,
}

/// The range a joint can take when nothing narrower is asked: its limits, or one turn
/// `[−π, π]` for a revolute joint without limits. A prismatic joint without limits has none.
pub(crate) fn joint_span<M: ChainModel>(model: &M, j: usize) -> Result<(f64, f64), WorkspaceError> {
    match (model.joint_limits(j), model.joint_kind(j)) {
        (Some(l), _) => Ok(l),
        (None, JointKind::Revolute) => Ok((-PI, PI)),
        (None, JointKind::Prismatic) => Err(WorkspaceError::UnboundedJoint { joint: j }),
    }
}

impl JointBox {
    /// One range per joint; `None` takes the joint's whole span (its limits, or `[−π, π]` for a
    /// revolute joint without limits). A range must be finite, non-empty (`min ≤ max`; equal ends
    /// hold the joint fixed) and inside the joint's limits.
    ///
    /// ```
    /// use tolalloc::workspace::JointBox;
    /// let chain = tolalloc::kinematics::puma560();
    /// let b = JointBox::new(&chain, &[None, Some((-1.0, 0.5)), None, None, None, None]).unwrap();
    /// assert_eq!((b.lo()[1], b.hi()[1]), (-1.0, 0.5));
    /// assert!(JointBox::new(&chain, &[Some((1.0, 0.0)), None, None, None, None, None]).is_err());
    /// ```
    pub fn new<M: ChainModel>(
        model: &M,
        ranges: &[Option<(f64, f64)>],
    ) -> Result<Self, WorkspaceError> {
        if ranges.len() != model.dof() {
            return Err(WorkspaceError::Length {
                what: "joint ranges (one per joint)",
                expected: model.dof(),
                found: ranges.len(),
            });
        }
        let mut lo = Vec::with_capacity(ranges.len());
        let mut hi = Vec::with_capacity(ranges.len());
        for (j, range) in ranges.iter().enumerate() {
            let (a, b) = match range {
                Some(r) => check_range(model, j, r.0, r.1)?,
                None => joint_span(model, j)?,
            };
            lo.push(a);
            hi.push(b);
        }
        Ok(JointBox { lo, hi })
    }

    /// Every joint over its whole span.
    pub fn full<M: ChainModel>(model: &M) -> Result<Self, WorkspaceError> {
        Self::new(model, &vec![None; model.dof()])
    }

    /// From bounds already known to be valid (sub-boxes of a validated box).
    pub(crate) fn from_bounds(lo: Vec<f64>, hi: Vec<f64>) -> Self {
        JointBox { lo, hi }
    }

    /// Lower ends.
    pub fn lo(&self) -> &[f64] {
        &self.lo
    }

    /// Upper ends.
    pub fn hi(&self) -> &[f64] {
        &self.hi
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.lo.len()
    }

    /// The centre.
    pub fn centre(&self) -> Vec<f64> {
        self.lo
            .iter()
            .zip(&self.hi)
            .map(|(a, b)| 0.5 * a + 0.5 * b)
            .collect()
    }

    /// The width `hi − lo` of each joint's range.
    pub fn widths(&self) -> Vec<f64> {
        self.lo.iter().zip(&self.hi).map(|(a, b)| b - a).collect()
    }

    /// Whether `q` lies in the box.
    pub fn contains(&self, q: &[f64]) -> bool {
        q.iter()
            .zip(self.lo.iter().zip(&self.hi))
            .all(|(x, (a, b))| *a <= *x && *x <= *b)
    }

    /// `q` with every joint clamped into its range: the projection onto the box.
    pub fn clamp(&self, q: &mut [f64]) {
        for (x, (a, b)) in q.iter_mut().zip(self.lo.iter().zip(&self.hi)) {
            *x = x.clamp(*a, *b);
        }
    }

    /// The point of the box at unit-cube coordinates `u` into `out` (as many joints as the
    /// shorter of the two holds).
    pub fn at(&self, u: &[f64], out: &mut [f64]) {
        for (j, (x, u)) in out.iter_mut().zip(u).enumerate() {
            *x = (self.lo[j] + u * (self.hi[j] - self.lo[j])).clamp(self.lo[j], self.hi[j]);
        }
    }

    /// The two halves along joint `j`.
    pub(crate) fn split(&self, j: usize) -> (JointBox, JointBox) {
        let mid = 0.5 * self.lo[j] + 0.5 * self.hi[j];
        let mut left = self.clone();
        let mut right = self.clone();
        left.hi[j] = mid;
        right.lo[j] = mid;
        (left, right)
    }
}

fn check_range<M: ChainModel>(
    model: &M,
    j: usize,
    min: f64,
    max: f64,
) -> Result<(f64, f64), WorkspaceError> {
    let bad = |reason: &str| WorkspaceError::JointRange {
        joint: j,
        min,
        max,
        reason: reason.to_string(),
    };
    if !(min.is_finite() && max.is_finite()) {
        return Err(bad("is not finite"));
    }
    if min > max {
        return Err(bad("is empty (min > max)"));
    }
    if let Some((lo, hi)) = model.joint_limits(j)
        && (min < lo || max > hi)
    {
        return Err(bad(&format!("leaves the joint's limits [{lo}, {hi}]")));
    }
    Ok((min, max))
}

fn region_error(
    what: &'static str,
    requirement: &'static str,
    found: impl ToString,
) -> WorkspaceError {
    WorkspaceError::Region {
        what,
        requirement,
        found: found.to_string(),
    }
}

fn finite_vector(what: &'static str, v: &Vector3<f64>) -> Result<(), WorkspaceError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(region_error(what, "finite", format!("{:?}", v.as_slice())))
    }
}

fn unit_axis(what: &'static str, v: &Vector3<f64>) -> Result<Vector3<f64>, WorkspaceError> {
    finite_vector(what, v)?;
    let n = v.norm();
    if n > 1e-12 {
        Ok(v / n)
    } else {
        Err(region_error(
            what,
            "a non-zero vector",
            format!("{:?}", v.as_slice()),
        ))
    }
}

fn non_negative(what: &'static str, x: f64) -> Result<(), WorkspaceError> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(region_error(what, "a finite non-negative number", x))
    }
}

/// Where the tool point may be, in the base frame.
#[derive(Clone, Debug, PartialEq)]
pub enum PointRegion {
    /// An axis-aligned box `min ≤ p ≤ max`.
    Box {
        /// Lowest corner (m).
        min: Vector3<f64>,
        /// Highest corner (m).
        max: Vector3<f64>,
    },
    /// A solid cylinder.
    Cylinder(Cylinder),
    /// A solid ball.
    Sphere {
        /// Centre (m).
        centre: Vector3<f64>,
        /// Radius (m).
        radius: f64,
    },
}

/// A solid cylinder: points within `radius` of the segment from `base` along the unit `axis`
/// for `height`.
#[derive(Clone, Debug, PartialEq)]
pub struct Cylinder {
    /// Centre of the bottom face (m).
    pub base: Vector3<f64>,
    /// Unit axis (normalised by [`TaskRegion::new`]).
    pub axis: Vector3<f64>,
    /// Radius (m).
    pub radius: f64,
    /// Height along the axis (m).
    pub height: f64,
}

impl Cylinder {
    /// `p` relative to the base: its height along the axis and its part across it.
    pub fn split(&self, p: &Vector3<f64>) -> (f64, Vector3<f64>) {
        let rel = p - self.base;
        let h = rel.dot(&self.axis);
        (h, rel - self.axis * h)
    }
}

impl PointRegion {
    fn validated(self) -> Result<Self, WorkspaceError> {
        Ok(match self {
            PointRegion::Box { min, max } => {
                finite_vector("box corner", &min)?;
                finite_vector("box corner", &max)?;
                if (0..3).any(|i| min[i] > max[i]) {
                    return Err(region_error(
                        "box",
                        "min ≤ max on every axis",
                        format!("min {:?}, max {:?}", min.as_slice(), max.as_slice()),
                    ));
                }
                PointRegion::Box { min, max }
            }
            PointRegion::Cylinder(c) => {
                finite_vector("cylinder base", &c.base)?;
                non_negative("cylinder radius", c.radius)?;
                non_negative("cylinder height", c.height)?;
                PointRegion::Cylinder(Cylinder {
                    axis: unit_axis("cylinder axis", &c.axis)?,
                    ..c
                })
            }
            PointRegion::Sphere { centre, radius } => {
                finite_vector("sphere centre", &centre)?;
                non_negative("sphere radius", radius)?;
                PointRegion::Sphere { centre, radius }
            }
        })
    }

    /// The point at unit-cube coordinates `u` (3 of them), uniform in volume for uniform `u`:
    /// the cylinder's radius as `R√u`, the ball's as `R∛u` with its direction from an
    /// area-preserving map of the sphere.
    pub fn at(&self, u: &[f64]) -> Vector3<f64> {
        match self {
            PointRegion::Box { min, max } => Vector3::new(
                min.x + u[0] * (max.x - min.x),
                min.y + u[1] * (max.y - min.y),
                min.z + u[2] * (max.z - min.z),
            ),
            PointRegion::Cylinder(c) => {
                let (e1, e2) = perpendicular_pair(&c.axis);
                let r = c.radius * u[0].sqrt();
                let phi = TAU * u[1];
                c.base + c.axis * (c.height * u[2]) + (e1 * phi.cos() + e2 * phi.sin()) * r
            }
            PointRegion::Sphere { centre, radius } => {
                let r = radius * u[0].cbrt();
                centre + unit_direction(u[1], u[2]) * r
            }
        }
    }

    /// The closest point of the region to `p`.
    pub fn project(&self, p: &Vector3<f64>) -> Vector3<f64> {
        match self {
            PointRegion::Box { min, max } => Vector3::new(
                p.x.clamp(min.x, max.x),
                p.y.clamp(min.y, max.y),
                p.z.clamp(min.z, max.z),
            ),
            PointRegion::Cylinder(c) => {
                let (h, radial) = c.split(p);
                let rn = radial.norm();
                let radial = if rn > c.radius {
                    radial * (c.radius / rn)
                } else {
                    radial
                };
                c.base + c.axis * h.clamp(0.0, c.height) + radial
            }
            PointRegion::Sphere { centre, radius } => {
                let rel = p - centre;
                let n = rel.norm();
                if n > *radius {
                    centre + rel * (radius / n)
                } else {
                    *p
                }
            }
        }
    }
}

/// A unit vector from two unit-cube coordinates, uniform on the sphere for uniform inputs
/// (Archimedes: z uniform on [−1, 1]).
fn unit_direction(u: f64, v: f64) -> Vector3<f64> {
    let z = 1.0 - 2.0 * u;
    let s = (1.0 - z * z).max(0.0).sqrt();
    let phi = TAU * v;
    Vector3::new(s * phi.cos(), s * phi.sin(), z)
}

/// Two unit vectors that make a right-handed orthonormal frame with the unit `axis`.
pub(crate) fn perpendicular_pair(axis: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if axis.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = axis.cross(&helper).normalize();
    let e2 = axis.cross(&e1);
    (e1, e2)
}

/// What the tool's orientation may be.
#[derive(Clone, Debug, PartialEq)]
pub enum OrientationRegion {
    /// Any orientation.
    Free,
    /// Exactly this rotation of the tool frame in the base frame.
    Fixed(Matrix3<f64>),
    /// The tool axis `tool_axis` (unit, tool frame) within `half_angle` of the unit `axis` (base
    /// frame); the turn about the tool axis is free.
    Cone {
        /// The tool's axis, in tool-frame coordinates (e.g. z = `[0, 0, 1]`).
        tool_axis: Vector3<f64>,
        /// The cone's axis in the base frame.
        axis: Vector3<f64>,
        /// Half-angle (rad), in `[0, π]`.
        half_angle: f64,
    },
}

impl OrientationRegion {
    fn validated(self) -> Result<Self, WorkspaceError> {
        Ok(match self {
            OrientationRegion::Free => OrientationRegion::Free,
            OrientationRegion::Fixed(r) => {
                let orthonormal = (r.transpose() * r - Matrix3::identity()).abs().max() < 1e-9;
                if !(r.iter().all(|x| x.is_finite()) && orthonormal && r.determinant() > 0.0) {
                    return Err(region_error(
                        "fixed orientation",
                        "a rotation matrix (orthonormal, determinant +1, within 1e-9)",
                        format!("{r:?}"),
                    ));
                }
                OrientationRegion::Fixed(r)
            }
            OrientationRegion::Cone {
                tool_axis,
                axis,
                half_angle,
            } => {
                let tool_axis = unit_axis("cone tool axis", &tool_axis)?;
                let axis = unit_axis("cone axis", &axis)?;
                if !(half_angle.is_finite() && (0.0..=PI).contains(&half_angle)) {
                    return Err(region_error("cone half-angle", "in [0, π] rad", half_angle));
                }
                OrientationRegion::Cone {
                    tool_axis,
                    axis,
                    half_angle,
                }
            }
        })
    }

    /// How many unit-cube coordinates a sample of the orientation takes.
    pub fn dims(&self) -> usize {
        match self {
            OrientationRegion::Free | OrientationRegion::Fixed(_) => 0,
            OrientationRegion::Cone { .. } => 2,
        }
    }

    /// The orientation target at unit-cube coordinates `u` ([`Self::dims`] of them): a cone's
    /// direction uniform on its spherical cap (`cos θ` uniform on `[cos β, 1]`).
    pub fn at(&self, u: &[f64]) -> OrientationTarget {
        match self {
            OrientationRegion::Free => OrientationTarget::Free,
            OrientationRegion::Fixed(r) => OrientationTarget::Fixed(*r),
            OrientationRegion::Cone {
                tool_axis,
                axis,
                half_angle,
            } => {
                let cos_t = 1.0 - u[0] * (1.0 - half_angle.cos());
                let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
                let phi = TAU * u[1];
                let (e1, e2) = perpendicular_pair(axis);
                OrientationTarget::Axis {
                    tool_axis: *tool_axis,
                    direction: axis * cos_t + (e1 * phi.cos() + e2 * phi.sin()) * sin_t,
                }
            }
        }
    }

    /// The orientation the tool must be brought to from `r` (tool frame in base frame) to be in
    /// the region: `None` if it already is; otherwise the nearest allowed target.
    pub fn project(&self, r: &Matrix3<f64>) -> Option<OrientationTarget> {
        match self {
            OrientationRegion::Free => None,
            OrientationRegion::Fixed(target) => Some(OrientationTarget::Fixed(*target)),
            OrientationRegion::Cone {
                tool_axis,
                axis,
                half_angle,
            } => {
                let a = r * tool_axis;
                let angle = a.cross(axis).norm().atan2(a.dot(axis));
                if angle <= *half_angle {
                    return None;
                }
                // Turn the tool axis towards the cone's axis, in their common plane, onto the
                // cone's surface.
                let perp = a - axis * a.dot(axis);
                let perp = if perp.norm() > 1e-12 {
                    perp.normalize()
                } else {
                    perpendicular_pair(axis).0
                };
                Some(OrientationTarget::Axis {
                    tool_axis: *tool_axis,
                    direction: axis * half_angle.cos() + perp * half_angle.sin(),
                })
            }
        }
    }
}

/// A task-space region: where the tool point may be and how the tool may be turned.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskRegion {
    point: PointRegion,
    orientation: OrientationRegion,
}

impl TaskRegion {
    /// A validated region (finite corners, non-negative radii, unit axes, a proper rotation, a
    /// half-angle in `[0, π]`).
    ///
    /// ```
    /// use nalgebra::Vector3;
    /// use tolalloc::workspace::{OrientationRegion, PointRegion, TaskRegion};
    /// let ball = PointRegion::Sphere { centre: Vector3::new(0.5, 0.0, 0.0), radius: 0.1 };
    /// assert!(TaskRegion::new(ball.clone(), OrientationRegion::Free).is_ok());
    /// let bad = PointRegion::Sphere { centre: Vector3::zeros(), radius: -1.0 };
    /// assert!(TaskRegion::new(bad, OrientationRegion::Free).is_err());
    /// ```
    pub fn new(point: PointRegion, orientation: OrientationRegion) -> Result<Self, WorkspaceError> {
        Ok(TaskRegion {
            point: point.validated()?,
            orientation: orientation.validated()?,
        })
    }

    /// Where the tool point may be.
    pub fn point(&self) -> &PointRegion {
        &self.point
    }

    /// How the tool may be turned.
    pub fn orientation(&self) -> &OrientationRegion {
        &self.orientation
    }

    /// How many unit-cube coordinates one sample takes.
    pub fn dims(&self) -> usize {
        3 + self.orientation.dims()
    }

    /// The pose target at unit-cube coordinates `u` ([`Self::dims`] of them).
    pub fn at(&self, u: &[f64]) -> PoseTarget {
        PoseTarget {
            point: self.point.at(&u[..3]),
            orientation: self.orientation.at(&u[3..]),
        }
    }
}

/// What the inverse kinematics is asked to reach.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseTarget {
    /// The tool point (m, base frame).
    pub point: Vector3<f64>,
    /// The orientation constraint.
    pub orientation: OrientationTarget,
}

/// The orientation part of an IK target.
#[derive(Clone, Debug, PartialEq)]
pub enum OrientationTarget {
    /// No constraint: position only.
    Free,
    /// The whole tool rotation (base frame).
    Fixed(Matrix3<f64>),
    /// The unit tool axis `tool_axis` (tool frame) along the unit `direction` (base frame); the
    /// turn about it is free.
    Axis {
        /// Tool-frame axis.
        tool_axis: Vector3<f64>,
        /// Base-frame direction.
        direction: Vector3<f64>,
    },
}

/// One joint's sign in a configuration: `wrap(qⱼ − about)` positive or negative, `wrap` taking a
/// revolute joint's angle into `(−π, π]` (a prismatic joint's value is used as it is).
///
/// With `about = 0` this is the joint's plain sign, e.g. the PUMA 560's wrist flip (the sign of
/// θ₅); `about` moves the split, e.g. its elbow (θ₃ against `atan2(a₃, d₄) − π/2`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointSign {
    /// 0-based joint index.
    pub joint: usize,
    /// Positive (`> 0`; zero counts as positive) or negative.
    pub positive: bool,
    /// Where the sign changes (rad or m).
    pub about: f64,
}

/// One joint's range in a configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointRange {
    /// 0-based joint index.
    pub joint: usize,
    /// Lower end (rad or m).
    pub min: f64,
    /// Upper end.
    pub max: f64,
}

/// Which inverse-kinematics branches of a task region count.
#[derive(Clone, Debug, PartialEq)]
pub enum Configuration {
    /// Every solution within the joint limits.
    All,
    /// The solutions whose joints have these signs.
    Signs(Vec<JointSign>),
    /// The solutions whose joints lie in these ranges.
    Ranges(Vec<JointRange>),
}

/// `x` taken into `(−π, π]`.
pub(crate) fn wrap_angle(x: f64) -> f64 {
    let y = x.rem_euclid(TAU);
    if y > PI { y - TAU } else { y }
}

impl Configuration {
    /// The joints the choice names.
    fn joints(&self) -> Box<dyn Iterator<Item = usize> + '_> {
        match self {
            Configuration::All => Box::new(std::iter::empty()),
            Configuration::Signs(s) => Box::new(s.iter().map(|s| s.joint)),
            Configuration::Ranges(r) => Box::new(r.iter().map(|r| r.joint)),
        }
    }

    /// Checks the choice against the chain: joint indices in range, finite values, ranges
    /// non-empty.
    pub fn validate<M: ChainModel>(&self, model: &M) -> Result<(), WorkspaceError> {
        let joint_ok = |joint: usize| {
            if joint < model.dof() {
                Ok(())
            } else {
                Err(WorkspaceError::NoSuchJoint {
                    joint,
                    dof: model.dof(),
                })
            }
        };
        match self {
            Configuration::All => Ok(()),
            Configuration::Signs(signs) => signs.iter().try_for_each(|s| {
                joint_ok(s.joint)?;
                if s.about.is_finite() {
                    Ok(())
                } else {
                    Err(region_error("a joint sign's split", "finite", s.about))
                }
            }),
            Configuration::Ranges(ranges) => ranges.iter().try_for_each(|r| {
                joint_ok(r.joint)?;
                if !(r.min.is_finite() && r.max.is_finite()) || r.min > r.max {
                    return Err(WorkspaceError::JointRange {
                        joint: r.joint,
                        min: r.min,
                        max: r.max,
                        reason: "must be finite with min ≤ max".into(),
                    });
                }
                Ok(())
            }),
        }
    }

    /// Whether the joint values `q` are of this configuration (never, for a choice naming a
    /// joint `q` does not have: [`Configuration::validate`] reports those).
    pub fn contains<M: ChainModel>(&self, model: &M, q: &[f64]) -> bool {
        if !self.joints().all(|j| j < q.len() && j < model.dof()) {
            return false;
        }
        match self {
            Configuration::All => true,
            Configuration::Signs(signs) => signs.iter().all(|s| {
                let x = q[s.joint] - s.about;
                let x = match model.joint_kind(s.joint) {
                    JointKind::Revolute => wrap_angle(x),
                    JointKind::Prismatic => x,
                };
                (x >= 0.0) == s.positive
            }),
            Configuration::Ranges(ranges) => {
                ranges.iter().all(|r| (r.min..=r.max).contains(&q[r.joint]))
            }
        }
    }
}
