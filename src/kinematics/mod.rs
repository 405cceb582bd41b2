//! Serial chains in Denavit–Hartenberg form and their forward kinematics.
//!
//! Two conventions are supported, each named after its transform product:
//!
//! * [`Convention::Modified`] (Craig; the paper's eq. 1):
//!   `ⁱ⁻¹Tᵢ = Rx(αᵢ₋₁) · Tx(aᵢ₋₁) · Rz(θᵢ) · Tz(dᵢ)`
//! * [`Convention::Standard`] (Denavit–Hartenberg, Paul):
//!   `ⁱ⁻¹Tᵢ = Rz(θᵢ) · Tz(dᵢ) · Tx(aᵢ) · Rx(αᵢ)`
//!
//! The tool frame is `T = base · ⁰T₁ · … · ⁿ⁻¹Tₙ · tool`. Everything is SI: metres and radians.

pub mod convert;
mod frame;
pub mod frames;
pub(crate) mod lanes;
pub mod trig;

pub use frame::{Frame, rotation_vector};

use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;
use std::f64::consts::FRAC_PI_2;

/// Which Denavit–Hartenberg transform product a chain uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Convention {
    /// Craig's modified DH: `Rx(αᵢ₋₁) · Tx(aᵢ₋₁) · Rz(θᵢ) · Tz(dᵢ)`.
    Modified,
    /// Standard DH: `Rz(θᵢ) · Tz(dᵢ) · Tx(aᵢ) · Rx(αᵢ)`.
    Standard,
}

crate::keyword::keywords!(Convention "convention": Modified "modified", Standard "standard");

/// The kind of a joint: which DH parameter its joint variable adds to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    /// The joint variable adds to θ (radians).
    Revolute,
    /// The joint variable adds to d (metres).
    Prismatic,
}

crate::keyword::keywords!(JointKind "joint": Revolute "revolute", Prismatic "prismatic");

/// One link of a chain: its four DH parameters and its joint.
///
/// For a revolute joint `theta` is the zero offset of the joint variable; for a prismatic joint `d`
/// is. The joint angle or stroke is `theta + q` or `d + q`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Link {
    /// Twist α (rad).
    pub alpha: f64,
    /// Length a (m).
    pub a: f64,
    /// Offset d (m).
    pub d: f64,
    /// Angle θ (rad).
    pub theta: f64,
    /// Revolute or prismatic.
    pub joint: JointKind,
    /// Joint limits `(min, max)` of the joint variable (rad or m), if any.
    pub limits: Option<(f64, f64)>,
}

impl Link {
    /// A revolute link with no joint limits.
    pub fn revolute(alpha: f64, a: f64, d: f64, theta: f64) -> Self {
        Link {
            alpha,
            a,
            d,
            theta,
            joint: JointKind::Revolute,
            limits: None,
        }
    }

    /// A prismatic link with no joint limits.
    pub fn prismatic(alpha: f64, a: f64, d: f64, theta: f64) -> Self {
        Link {
            joint: JointKind::Prismatic,
            ..Link::revolute(alpha, a, d, theta)
        }
    }

    /// The same link with joint limits.
    pub fn with_limits(self, min: f64, max: f64) -> Self {
        Link {
            limits: Some((min, max)),
            ..self
        }
    }

    /// θ and d with the joint variable `q` added to the one it drives.
    pub fn joint_values(&self, q: f64) -> (f64, f64) {
        match self.joint {
            JointKind::Revolute => (self.theta + q, self.d),
            JointKind::Prismatic => (self.theta, self.d + q),
        }
    }
}

/// A serial kinematic chain: links, convention, base and tool transforms.
#[derive(Clone, Debug, PartialEq)]
pub struct Chain {
    /// The DH convention of every link.
    pub convention: Convention,
    /// Links from base to flange.
    pub links: Vec<Link>,
    /// World-to-frame-0 transform.
    pub base: Frame,
    /// Flange-to-tool transform. Its translation is the tool offset (x, y, z) in flange axes.
    pub tool: Frame,
}

impl Chain {
    /// A chain with identity base and tool.
    pub fn new(convention: Convention, links: Vec<Link>) -> Self {
        Chain {
            convention,
            links,
            base: Frame::identity(),
            tool: Frame::identity(),
        }
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.links.len()
    }

    /// A characteristic length (m): the sum of the link lengths and offsets, the strokes of the
    /// prismatic joints (the larger limit) and the tool offset.
    pub fn reach(&self) -> f64 {
        let links: f64 = self
            .links
            .iter()
            .map(|l| {
                let stroke = match (l.joint, l.limits) {
                    (JointKind::Prismatic, Some((lo, hi))) => lo.abs().max(hi.abs()),
                    _ => 0.0,
                };
                l.a.abs() + l.d.abs() + stroke
            })
            .sum();
        links + self.tool.p.norm()
    }
}

/// The PUMA 560 in the modified convention, as in Table 2 of Shiakolas, Conrad & Yih (after
/// Craig, *Introduction to Robotics*): α₀…α₅ = 0, −90°, 0, −90°, 90°, −90°; a₂ = 431.8 mm,
/// a₃ = 20.32 mm, d₃ = 124.46 mm, d₄ = 431.8 mm; every other parameter 0; no joint limits, no
/// tool. `problems/puma560.toml` is the same robot as a file.
///
/// ```
/// let chain = tolalloc::kinematics::puma560();
/// let p = tolalloc::kinematics::fk(&chain, &[0.0; 6]).p;
/// // At θ = 0 the wrist centre is at (a2 + a3, d3, −d4): eq. (3) of the paper.
/// assert!((p.x - 0.45212).abs() < 1e-12 && (p.y - 0.12446).abs() < 1e-12 && (p.z + 0.4318).abs() < 1e-12);
/// ```
pub fn puma560() -> Chain {
    let mm = 1e-3;
    Chain::new(
        Convention::Modified,
        vec![
            Link::revolute(0.0, 0.0, 0.0, 0.0),
            Link::revolute(-FRAC_PI_2, 0.0, 0.0, 0.0),
            Link::revolute(0.0, 431.8 * mm, 124.46 * mm, 0.0),
            Link::revolute(-FRAC_PI_2, 20.32 * mm, 431.8 * mm, 0.0),
            Link::revolute(FRAC_PI_2, 0.0, 0.0, 0.0),
            Link::revolute(-FRAC_PI_2, 0.0, 0.0, 0.0),
        ],
    )
}

/// The transform of one link for given θ and d (joint variable already added).
///
/// Closed forms of the two products; eq. (1) of the paper for the modified convention.
pub fn link_transform(convention: Convention, alpha: f64, a: f64, theta: f64, d: f64) -> Frame {
    let (sa, ca) = alpha.sin_cos();
    let (st, ct) = theta.sin_cos();
    link_transform_sc(convention, sa, ca, a, st, ct, d)
}

/// [`link_transform`] from precomputed sines and cosines.
#[inline]
pub(crate) fn link_transform_sc(
    convention: Convention,
    sa: f64,
    ca: f64,
    a: f64,
    st: f64,
    ct: f64,
    d: f64,
) -> Frame {
    match convention {
        Convention::Modified => Frame {
            r: Matrix3::new(ct, -st, 0.0, st * ca, ct * ca, -sa, st * sa, ct * sa, ca),
            p: Vector3::new(a, -sa * d, ca * d),
        },
        Convention::Standard => Frame {
            r: Matrix3::new(ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0.0, sa, ca),
            p: Vector3::new(a * ct, a * st, d),
        },
    }
}

/// Forward kinematics: the tool frame in the base (world) frame at joint values `q`.
///
/// # Panics
/// If `q.len() != chain.dof()`; validated problems never do that.
///
/// ```
/// use tolalloc::kinematics::{fk, Chain, Convention, Link};
/// // A planar 2R arm with unit links, both joints at zero: the tool is at x = 2.
/// let chain = Chain::new(
///     Convention::Standard,
///     vec![Link::revolute(0.0, 1.0, 0.0, 0.0), Link::revolute(0.0, 1.0, 0.0, 0.0)],
/// );
/// let t = fk(&chain, &[0.0, 0.0]);
/// assert!((t.p.x - 2.0).abs() < 1e-12);
/// ```
pub fn fk(chain: &Chain, q: &[f64]) -> Frame {
    assert_eq!(q.len(), chain.dof(), "one joint value per joint");
    let mut t = chain.base;
    for (link, &qi) in chain.links.iter().zip(q) {
        let (theta, d) = link.joint_values(qi);
        t = t * link_transform(chain.convention, link.alpha, link.a, theta, d);
    }
    t * chain.tool
}

/// The frames of every link and the tool, in the base frame, at joint values `q`.
///
/// Entry `i` is the frame after link `i` (entry 0 is after the first link); the last entry is the
/// tool frame. Used by the Jacobian, which needs the intermediate axes.
pub fn link_frames(chain: &Chain, q: &[f64], out: &mut Vec<Frame>) {
    assert_eq!(q.len(), chain.dof(), "one joint value per joint");
    out.clear();
    let mut t = chain.base;
    for (link, &qi) in chain.links.iter().zip(q) {
        let (theta, d) = link.joint_values(qi);
        t = t * link_transform(chain.convention, link.alpha, link.a, theta, d);
        out.push(t);
    }
    out.push(t * chain.tool);
}

/// [`Link::joint_values`] of up to [`trig::BATCH`] links at their joint values `q`: the angles
/// and the offsets, zero past the last link.
#[inline(always)]
pub(crate) fn joint_values_of(
    links: &[Link],
    q: &[f64],
) -> ([f64; trig::BATCH], [f64; trig::BATCH]) {
    let mut angles = [0.0; trig::BATCH];
    let mut offsets = [0.0; trig::BATCH];
    for (i, (link, &qi)) in links.iter().zip(q).enumerate() {
        (angles[i], offsets[i]) = link.joint_values(qi);
    }
    (angles, offsets)
}

/// [`link_frames`] with the sines and cosines of the twists given (`twists[i]` of link `i`'s α,
/// as `sin_cos` gives them), without two of the four sines and cosines per link, and the joint
/// angles' by [`trig::sin_cos_batch`]: the same frames to a few units in the last place.
pub(crate) fn link_frames_with(
    chain: &Chain,
    q: &[f64],
    twists: &[(f64, f64)],
    out: &mut Vec<Frame>,
) {
    assert_eq!(q.len(), chain.dof(), "one joint value per joint");
    assert_eq!(twists.len(), chain.dof(), "one twist per joint");
    out.clear();
    // The joint angles' sines and cosines first, several at a time; chains longer than the
    // buffer take it in pieces.
    let mut t = chain.base;
    for (links, q) in chain.links.chunks(trig::BATCH).zip(q.chunks(trig::BATCH)) {
        let (angles, offsets) = joint_values_of(links, q);
        let sc = trig::sin_cos_batch(&angles[..links.len()]);
        let at = out.len();
        for ((link, &(sa, ca)), (&(st, ct), &d)) in
            links.iter().zip(&twists[at..]).zip(sc.iter().zip(&offsets))
        {
            t = t * link_transform_sc(chain.convention, sa, ca, link.a, st, ct, d);
            out.push(t);
        }
    }
    out.push(t * chain.tool);
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn rx(a: f64) -> Frame {
        Frame::from_rotation(*nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), a).matrix())
    }
    fn rz(a: f64) -> Frame {
        Frame::from_rotation(*nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), a).matrix())
    }
    fn tx(a: f64) -> Frame {
        Frame::from_translation(Vector3::new(a, 0.0, 0.0))
    }
    fn tz(d: f64) -> Frame {
        Frame::from_translation(Vector3::new(0.0, 0.0, d))
    }

    #[test]
    fn closed_forms_equal_the_elementary_products() {
        let (al, a, th, d) = (0.3, 0.7, -1.1, 0.25);
        let m = link_transform(Convention::Modified, al, a, th, d);
        let m_ref = rx(al) * tx(a) * rz(th) * tz(d);
        let s = link_transform(Convention::Standard, al, a, th, d);
        let s_ref = rz(th) * tz(d) * tx(a) * rx(al);
        assert_relative_eq!(m.r, m_ref.r, epsilon = 1e-14);
        assert_relative_eq!(m.p, m_ref.p, epsilon = 1e-14);
        assert_relative_eq!(s.r, s_ref.r, epsilon = 1e-14);
        assert_relative_eq!(s.p, s_ref.p, epsilon = 1e-14);
    }

    /// The paper's eq. (3): closed-form tool position of the PUMA 560 (Table 2 parameters).
    #[test]
    fn puma560_matches_eq3() {
        let (a2, a3, d3, d4): (f64, f64, f64, f64) = (0.4318, 0.02032, 0.12446, 0.4318);
        let chain = puma560();
        let q: [f64; 6] = [0.3, -0.7, 0.4, 1.0, -0.5, 2.0];
        let (t1, t2, t23) = (q[0], q[1], q[1] + q[2]);
        let r = a2 * t2.cos() + a3 * t23.cos() - d4 * t23.sin();
        let expected = Vector3::new(
            t1.cos() * r - d3 * t1.sin(),
            t1.sin() * r + d3 * t1.cos(),
            -a3 * t23.sin() - a2 * t2.sin() - d4 * t23.cos(),
        );
        assert_relative_eq!(fk(&chain, &q).p, expected, epsilon = 1e-14);
    }

    #[test]
    fn prismatic_joint_adds_to_d() {
        let chain = Chain::new(
            Convention::Standard,
            vec![Link::prismatic(0.0, 0.0, 0.1, 0.0)],
        );
        assert_relative_eq!(fk(&chain, &[0.25]).p.z, 0.35, epsilon = 1e-15);
    }
}
