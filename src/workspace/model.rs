//! What a chain model must provide to the workspace algorithms, and the parts that follow from it
//! for any model: the derivative of the parameter Jacobian with respect to the joints.
//!
//! A model is an immutable description of a serial chain whose error sources are *elementary
//! motions*: each source rotates the rest of the chain about an axis, or translates it along one,
//! at one place ("stage") of the transform product. DH chains are such models (every α, θ is a
//! rotation, every a, d, tool offset a translation; `dh.rs`), and so are chains of URDF-like frames
//! `Tⱼ = Trans(xyz) · R(rpy) · Motion(axis, q)` whose sources are small rotations and translations
//! of the fixed part of each frame. The derivative of the Jacobian then needs only the Jacobian
//! and the order of the stages ([`MotionTable`]), so a new model brings its forward kinematics,
//! its Jacobian, its table and its interval enclosure, and everything else works unchanged.

use super::interval::{IVec3, Interval};
use crate::kinematics::{Frame, JointKind};
use nalgebra::{Matrix6xX, Vector3};

/// How a source moves the chain beyond its stage.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MotionKind {
    /// A rotation about a unit axis `u` through a point `o`: the Jacobian column is
    /// `[u × (p − o); u]` with `p` the tool point.
    Rotation,
    /// A translation along a unit axis `u`: the column is `[u; 0]`.
    Translation,
}

impl MotionKind {
    /// The motion of a joint of `kind`: a revolute joint rotates, a prismatic one translates.
    pub fn of_joint(kind: JointKind) -> MotionKind {
        match kind {
            JointKind::Revolute => MotionKind::Rotation,
            JointKind::Prismatic => MotionKind::Translation,
        }
    }
}

/// One source's elementary motion and where in the transform product it acts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SourceMotion {
    /// Position in the product: a source moves every stage after it and not those before it.
    /// A joint's own motion and the sources at the same stage are taken as after it (their axes
    /// lie on the joint's axis, so either reading gives the same derivative).
    pub stage: usize,
    /// Rotation or translation.
    pub kind: MotionKind,
}

/// One joint's motion: its stage, its kind and the Jacobian column that is its twist.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct JointMotion {
    /// Position in the product (see [`SourceMotion::stage`]).
    pub stage: usize,
    /// Revolute (a rotation) or prismatic (a translation).
    pub kind: JointKind,
    /// The column of the parameter Jacobian equal to the joint's twist (its joint-resolution
    /// source).
    pub column: usize,
}

/// The elementary motion of every source and every joint of a model.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MotionTable {
    /// One per source, in source order.
    pub sources: Vec<SourceMotion>,
    /// One per joint, base to tool.
    pub joints: Vec<JointMotion>,
}

impl MotionTable {
    /// The table of `sources`, every source before the joint resolutions, then one resolution
    /// per joint of `joints`: the joint's own motion at its stage.
    pub fn with_resolutions(mut sources: Vec<SourceMotion>, joints: Vec<JointMotion>) -> Self {
        sources.extend(joints.iter().map(|joint| SourceMotion {
            stage: joint.stage,
            kind: MotionKind::of_joint(joint.kind),
        }));
        MotionTable { sources, joints }
    }
}

/// A 6 × S interval matrix: an enclosure of the parameter Jacobian over a set of poses, column by
/// column, rows `[v; ω]` in the base frame as in [`crate::error_model::parameter_jacobian`].
#[derive(Clone, Debug, PartialEq)]
pub struct IntervalJacobian {
    /// One `[v; ω]` column per source.
    pub columns: Vec<[Interval; 6]>,
}

/// A serial chain as the workspace algorithms see it. Implemented for
/// [`crate::kinematics::Chain`] (Denavit–Hartenberg, `dh.rs`).
///
/// Every method is a plain function of the immutable model and its arguments; the `Buffers` are
/// scratch space reused across calls, one per thread.
pub trait ChainModel: Sync {
    /// Scratch space of the kinematics (intermediate frames).
    type Buffers: Default + Clone + Send;

    /// Number of joints.
    fn dof(&self) -> usize;

    /// Number of error sources (columns of the parameter Jacobian).
    fn source_count(&self) -> usize;

    /// Joint `j`'s kind.
    fn joint_kind(&self, j: usize) -> JointKind;

    /// Joint `j`'s limits `(min, max)` (rad or m), if any.
    fn joint_limits(&self, j: usize) -> Option<(f64, f64)>;

    /// A characteristic length of the chain (m): the sum of its link lengths and offsets and of
    /// the tool offset. Scales orientation residuals against position ones, and absolute
    /// tolerances in metres.
    fn reach(&self) -> f64;

    /// The tool frame in the base frame.
    fn fk(&self, q: &[f64], buffers: &mut Self::Buffers) -> Frame;

    /// The tool frame and the 6 × n geometric joint Jacobian at the tool point (rows `[v; ω]`,
    /// base frame; column `j` is joint `j`'s twist), into `out`.
    fn joint_jacobian_into(
        &self,
        q: &[f64],
        buffers: &mut Self::Buffers,
        out: &mut Matrix6xX<f64>,
    ) -> Frame;

    /// The 6 × S parameter Jacobian (rows `[v; ω]`, base frame, source order) into `out`.
    fn parameter_jacobian_into(
        &self,
        q: &[f64],
        buffers: &mut Self::Buffers,
        out: &mut Matrix6xX<f64>,
    );

    /// The elementary motion of every source and joint.
    fn motions(&self) -> MotionTable;

    /// An enclosure of the parameter Jacobian over the joint box `[lo, hi]`: every entry of
    /// `J(q)` for every `q` in the box lies in the corresponding interval. With `lo == hi` it
    /// encloses the Jacobian at one pose, rounding errors included.
    fn jacobian_enclosure(&self, lo: &[f64], hi: &[f64]) -> IntervalJacobian;
}

/// Writes column `col` of a geometric joint Jacobian at the tool point `tool` (rows `[v; ω]`,
/// base frame): the twist of a joint of kind `kind` whose unit axis `u` passes through `p`.
pub(super) fn write_joint_column(
    out: &mut Matrix6xX<f64>,
    col: usize,
    kind: JointKind,
    u: Vector3<f64>,
    p: &Vector3<f64>,
    tool: &Vector3<f64>,
) {
    let (v, w) = match kind {
        JointKind::Revolute => (u.cross(&(tool - p)), u),
        JointKind::Prismatic => (u, Vector3::zeros()),
    };
    let mut c = out.column_mut(col);
    c.fixed_rows_mut::<3>(0).copy_from(&v);
    c.fixed_rows_mut::<3>(3).copy_from(&w);
}

fn v3(c: &[f64]) -> Vector3<f64> {
    Vector3::new(c[0], c[1], c[2])
}

/// `∂J/∂q_k` for every joint k: `n` matrices of 6 × S, from the Jacobian `j` and the motion
/// table.
///
/// With `[vₛ; wₛ]` column s and `[v̇ₖ; ωₖ]` joint k's twist (ωₖ = 0 for a prismatic joint):
///
/// * source after joint k (stage ≥ joint k's stage): the joint carries the source's axis and
///   point with it while the tool point moves with them, so the column turns rigidly:
///   `∂[vₛ; wₛ]/∂qₖ = [ωₖ × vₛ; ωₖ × wₛ]` (by the Jacobi identity for `u × (p − o)`); a
///   prismatic joint translates all three, and the column does not change;
/// * source before joint k: its axis and point stay, only the tool point moves, by `v̇ₖ`: a
///   rotation's column changes by `[wₛ × v̇ₖ; 0]` (wₛ = u), a translation's not at all.
///
/// These are the standard expressions for the derivative of a geometric Jacobian (e.g.
/// Featherstone's `∂Jᵢ/∂qₖ`), applied to every source instead of only to the joints.
pub fn jacobian_derivative(table: &MotionTable, j: &Matrix6xX<f64>, out: &mut [Matrix6xX<f64>]) {
    debug_assert_eq!(out.len(), table.joints.len());
    for (joint, dj) in table.joints.iter().zip(out.iter_mut()) {
        let twist = j.column(joint.column);
        let omega = Vector3::new(twist[3], twist[4], twist[5]);
        let vel = Vector3::new(twist[0], twist[1], twist[2]);
        let revolute = joint.kind == JointKind::Revolute;
        let src = j.as_slice();
        let dst = dj.as_mut_slice();
        for (s, motion) in table.sources.iter().enumerate() {
            let c = &src[6 * s..6 * s + 6];
            let d = &mut dst[6 * s..6 * s + 6];
            let after = motion.stage >= joint.stage;
            let (dv, dw) = match (after, revolute, motion.kind) {
                (true, true, _) => (omega.cross(&v3(c)), omega.cross(&v3(&c[3..]))),
                (true, false, _) | (false, _, MotionKind::Translation) => {
                    (Vector3::zeros(), Vector3::zeros())
                }
                (false, _, MotionKind::Rotation) => (v3(&c[3..]).cross(&vel), Vector3::zeros()),
            };
            d[..3].copy_from_slice(dv.as_slice());
            d[3..].copy_from_slice(dw.as_slice());
        }
    }
}

/// [`jacobian_derivative`] over intervals: from an enclosure of `J` over a box, enclosures of
/// every `∂J/∂q_k` over the same box (the expressions are products of entries of `J`).
pub fn jacobian_derivative_enclosure(
    table: &MotionTable,
    j: &IntervalJacobian,
) -> Vec<IntervalJacobian> {
    let all: Vec<usize> = (0..table.sources.len()).collect();
    let linear = jacobian_derivative_enclosure_part(table, j, false, &all);
    let angular = jacobian_derivative_enclosure_part(table, j, true, &all);
    linear
        .into_iter()
        .zip(angular)
        .map(|(v, w)| IntervalJacobian {
            columns: v
                .iter()
                .zip(&w)
                .map(|(v, w)| [v.0[0], v.0[1], v.0[2], w.0[0], w.0[1], w.0[2]])
                .collect(),
        })
        .collect()
}

/// Part of [`jacobian_derivative_enclosure`]: for every joint k, the linear (`angular = false`,
/// rows 0..3) or angular (rows 3..6) half of `∂J/∂q_k` in the given columns only, `[k][i]` for
/// `columns[i]`. A measure reads one half of the rows and only its toleranced sources, and this
/// is the bound's innermost cost.
pub fn jacobian_derivative_enclosure_part(
    table: &MotionTable,
    j: &IntervalJacobian,
    angular: bool,
    columns: &[usize],
) -> Vec<Vec<IVec3>> {
    let vec = |c: &[Interval]| IVec3([c[0], c[1], c[2]]);
    table
        .joints
        .iter()
        .map(|joint| {
            let twist = &j.columns[joint.column];
            let omega = vec(&twist[3..]);
            let vel = vec(&twist[..3]);
            let revolute = joint.kind == JointKind::Revolute;
            columns
                .iter()
                .map(|&s| {
                    let (motion, c) = (&table.sources[s], &j.columns[s]);
                    let after = motion.stage >= joint.stage;
                    match (after, revolute, motion.kind, angular) {
                        (true, true, _, false) => omega.cross(&vec(c)),
                        (true, true, _, true) => omega.cross(&vec(&c[3..])),
                        (false, _, MotionKind::Rotation, false) => vec(&c[3..]).cross(&vel),
                        _ => IVec3::ZERO,
                    }
                })
                .collect()
        })
        .collect()
}
