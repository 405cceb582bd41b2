//! The `[calibration]` section: the sources a calibration identifies, its poses, what it
//! measures and how noisily, validated into a [`CalibrationSpec`] that holds the linear model
//! ([`crate::calibration::LinearCalibration`]).

use super::model::PoseSet;
use super::raw::{RawCalibration, RawQty};
use super::validate::{Ctx, LimitSpans, poses_at};
use crate::calibration::{
    DEFAULT_RANK_TOLERANCE, LinearCalibration, Measured, Noise, NoiseFigure, NoiseKind,
};
use crate::error::Error;
use crate::error_model::{Group, Source, SourceKind};
use crate::kinematics::frames::FrameChain;
use crate::limits;
use crate::units::Dimension;
use std::sync::Arc;
use toml::Spanned;

/// Calibration poses at most: the stacked Jacobian is dense, 6 rows a pose.
pub const MAX_CALIBRATION_POSES: usize = 10_000;

/// A validated `[calibration]`: its poses and its linear model.
#[derive(Clone, Debug)]
pub struct CalibrationSpec {
    pub(super) poses: PoseSet,
    pub(super) linear: Arc<LinearCalibration>,
    /// What `sources` said, for reports: `theta`, `static`, or the list as written.
    pub(super) sources_text: String,
}

impl CalibrationSpec {
    /// The calibration poses.
    pub fn poses(&self) -> &PoseSet {
        &self.poses
    }

    /// The linear model: calibrated sources, pseudoinverse, residual and noise.
    pub fn linear(&self) -> &LinearCalibration {
        &self.linear
    }

    /// A shared handle on the linear model.
    pub fn linear_arc(&self) -> Arc<LinearCalibration> {
        Arc::clone(&self.linear)
    }

    /// The `sources` key as written: `theta`, `static`, or a list of names.
    pub fn sources_text(&self) -> &str {
        &self.sources_text
    }
}

/// Validates `[calibration]` of `problem` (validated but for it).
pub(super) fn validate(
    ctx: &Ctx<'_>,
    raw: &Spanned<RawCalibration>,
    problem: &super::Problem,
) -> Result<CalibrationSpec, Error> {
    let message =
        "a [linear] problem has no kinematics to calibrate; [calibration] needs a [chain]";
    let chain = (problem.robot()).ok_or_else(|| ctx.at(raw.span(), "calibration", message))?;
    let srcs: Vec<Source> = problem
        .sources()
        .iter()
        .map(|s| s.source().clone())
        .collect();
    let srcs = &srcs[..];
    // The spans of the limits only serve the message about the default pose of a missing
    // [poses], and the calibration poses are never missing.
    let limit_spans: LimitSpans = vec![None; chain.dof()];
    let limit_spans = &limit_spans;
    let r = raw.get_ref();
    let (calibrated, sources_text) = calibrated_sources(ctx, &r.sources, srcs, chain.frames())?;
    let poses = poses_at(
        ctx,
        Some(&r.poses),
        chain,
        limit_spans,
        raw.span(),
        "calibration.poses",
    )?;
    if poses.len() > MAX_CALIBRATION_POSES {
        return Err(ctx.at(
            r.poses.span(),
            "calibration.poses",
            format!(
                "expected at most {MAX_CALIBRATION_POSES} calibration poses, found {}",
                poses.len()
            ),
        ));
    }
    let measured = r.measure.map_or(Measured::Position, |w| w.0);
    let rank_tolerance = match &r.rank_tolerance {
        None => DEFAULT_RANK_TOLERANCE,
        Some(t) => {
            let v = *t.get_ref();
            if !(v.is_finite() && v > 0.0 && v < 1.0) {
                return Err(ctx.at(
                    t.span(),
                    "calibration.rank_tolerance",
                    format!(
                        "expected a relative tolerance between 0 and 1 (exclusive), found {}",
                        super::raw::num(v)
                    ),
                ));
            }
            v
        }
    };
    let mut noise = Noise::NONE;
    if let Some(n) = &r.noise {
        let n = n.get_ref();
        noise.kind = n.kind.map_or(NoiseKind::Bound, |w| w.0);
        let read = |q: &Spanned<RawQty>, dim: Dimension, key: &str| -> Result<f64, Error> {
            let v = ctx.finite(q, dim, key)?;
            if !(0.0..=limits::geometry(dim)).contains(&v) {
                let expected = format!(
                    "a non-negative noise of at most {}",
                    limits::geometry_text(dim)
                );
                return Err(ctx.expected(q, key, expected, ""));
            }
            Ok(v)
        };
        if let Some(p) = &n.position {
            noise.position = read(p, Dimension::Length, "calibration.noise.position")?;
        }
        if let Some(o) = &n.orientation {
            if measured == Measured::Position {
                return Err(ctx.at(
                    o.span(),
                    "calibration.noise.orientation",
                    "the calibration measures the tool position only (measure = \"position\"); orientation noise needs measure = \"pose\"",
                ));
            }
            noise.orientation = read(o, Dimension::Angle, "calibration.noise.orientation")?;
        }
    }
    let q: Vec<&[f64]> = (0..poses.len()).map(|i| poses.q(i)).collect();
    let linear = LinearCalibration::new(chain, &q, &calibrated, measured, noise, rank_tolerance);
    Ok(CalibrationSpec {
        poses,
        linear: Arc::new(linear),
        sources_text,
    })
}

/// A TOML value's kind in the words of the other messages.
fn kind_of(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::String(_) => "a string",
        toml::Value::Integer(_) => "an integer",
        toml::Value::Float(_) => "a number",
        toml::Value::Boolean(_) => "a boolean",
        toml::Value::Datetime(_) => "a date-time",
        toml::Value::Array(_) => "a list",
        toml::Value::Table(_) => "a table",
    }
}

/// The calibrated source indices of `sources = "theta" | "static" | [names]`.
///
/// For a DH chain the names are its source names and the groups `d`, `a`, `alpha`, `theta`,
/// `tool`. For a frame chain (`frames`) they are its source names (`elbow_joint.offset`), the
/// same under the `joints.` prefix of the tolerance tables (`joints.elbow_joint.offset`),
/// `joints.<joint>` for every static source of one joint, and the groups `translation`,
/// `rotation`, `offset` (also called `theta`: the zero offsets of the moving joints) and `tool`.
fn calibrated_sources(
    ctx: &Ctx<'_>,
    raw: &Spanned<toml::Value>,
    srcs: &[Source],
    frames: Option<&FrameChain>,
) -> Result<(Vec<usize>, String), Error> {
    const KEY: &str = "calibration.sources";
    let expected = match frames {
        None => {
            "expected \"theta\" (the joint zero offsets), \"static\" (every static source) or a list of source and group names such as [\"theta\", \"a2\", \"tool\"]"
        }
        Some(_) => {
            "expected \"theta\" (the zero offsets of the moving joints), \"static\" (every static source) or a list of source, joint and group names such as [\"theta\", \"joints.elbow_joint.x\", \"tool\"]"
        }
    };
    let group_of = |name: &str| match frames {
        None => Group::STATIC.into_iter().find(|g| g.name() == name),
        Some(_) if name == "theta" => Some(Group::Offset),
        Some(_) => Group::FRAME_STATIC.into_iter().find(|g| g.name() == name),
    };
    // `joints.<joint>`: every static source of a frame chain's joint.
    let joint_of = |name: &str| {
        let chain = frames?;
        let joint = chain.joint_index(name.strip_prefix("joints.")?)?;
        Some(
            srcs.iter()
                .enumerate()
                .filter(|(_, s)| matches!(s.kind, SourceKind::Frame { joint: j, .. } if j == joint))
                .map(|(i, _)| i)
                .collect::<Vec<_>>(),
        )
    };
    let mut out: Vec<usize> = Vec::new();
    let mut add_name = |name: &str,
                        span: std::ops::Range<usize>,
                        key: String|
     -> Result<(), Error> {
        if name == "static" {
            out.extend(
                srcs.iter()
                    .enumerate()
                    .filter(|(_, s)| !s.is_joint_resolution())
                    .map(|(i, _)| i),
            );
            return Ok(());
        }
        if let Some(g) = group_of(name) {
            out.extend(
                srcs.iter()
                    .enumerate()
                    .filter(|(_, s)| s.group == g)
                    .map(|(i, _)| i),
            );
            return Ok(());
        }
        if let Some(sources) = joint_of(name) {
            out.extend(sources);
            return Ok(());
        }
        // A frame chain's source may be written as in the tolerance tables.
        let source = |n: &str| srcs.iter().position(|s| s.name == n);
        let found =
            source(name).or_else(|| frames.and(name.strip_prefix("joints.")).and_then(source));
        match found {
            Some(i) if srcs[i].is_joint_resolution() => Err(ctx.at(
                span,
                key,
                format!(
                    "{name} is a joint resolution: it changes from move to move, so a calibration cannot identify it (count it in [calibration.noise] instead)"
                ),
            )),
            Some(i) => {
                out.push(i);
                Ok(())
            }
            None => Err(ctx.at(span, key, unknown_source(name, srcs, frames))),
        }
    };
    let text = match raw.get_ref() {
        toml::Value::String(s) if s == "theta" || s == "static" => {
            add_name(s, raw.span(), KEY.into())?;
            s.clone()
        }
        toml::Value::Array(items) if !items.is_empty() => {
            let mut words = Vec::new();
            for (i, item) in items.iter().enumerate() {
                let toml::Value::String(name) = item else {
                    return Err(ctx.at(
                        raw.span(),
                        format!("{KEY}[{i}]"),
                        format!("expected a source or group name, found {}", kind_of(item)),
                    ));
                };
                if let Some(first) = words.iter().position(|w: &String| w == name) {
                    return Err(ctx.at(
                        raw.span(),
                        format!("{KEY}[{i}]"),
                        format!("{name:?} is listed twice (entries {first} and {i}): name each source or group once"),
                    ));
                }
                add_name(name, raw.span(), format!("{KEY}[{i}]"))?;
                words.push(name.clone());
            }
            words.join(", ")
        }
        toml::Value::Array(_) => {
            return Err(ctx.at(raw.span(), KEY, format!("{expected}, found an empty list")));
        }
        other => {
            let found = match other {
                toml::Value::String(s) => format!("{s:?}"),
                v => kind_of(v).to_string(),
            };
            return Err(ctx.at(raw.span(), KEY, format!("{expected}, found {found}")));
        }
    };
    out.sort_unstable();
    out.dedup();
    if out.is_empty() {
        return Err(ctx.at(
            raw.span(),
            KEY,
            "no source to calibrate: every source named is missing from this chain",
        ));
    }
    Ok((out, text))
}

/// The message for a name in `calibration.sources` that is no source, joint or group.
fn unknown_source(name: &str, srcs: &[Source], frames: Option<&FrameChain>) -> String {
    match frames {
        None => {
            let names: Vec<&str> = srcs
                .iter()
                .filter(|s| !s.is_joint_resolution())
                .map(|s| s.name.as_str())
                .collect();
            format!(
                "unknown source or group {name:?}; expected static, a group ({}) or a source ({})",
                Group::STATIC.map(|g| g.name()).join(", "),
                names.join(", ")
            )
        }
        Some(chain) => {
            let joints: Vec<&str> = chain.joints.iter().map(|j| j.name.as_str()).collect();
            format!(
                "unknown source, joint or group {name:?}; expected static, theta, a group ({}), joints.<joint> (every static source of the joint) or joints.<joint>.<component> with a joint of the chain ({}) and a component x, y, z, rx, ry, rz or offset, or tool_x, tool_y, tool_z",
                Group::FRAME_STATIC.map(|g| g.name()).join(", "),
                joints.join(", ")
            )
        }
    }
}

impl super::Problem {
    /// The noise figure of the calibration at every pose of the pose set under `measure`, in
    /// pose order, computed from each pose's parameter Jacobian; `None` without a calibration or
    /// without noise (every figure zero).
    pub fn calibration_noise(&self, measure: crate::measures::Measure) -> Option<Vec<NoiseFigure>> {
        use rayon::prelude::*;
        let (Some(spec), Some(robot), Some(poses)) =
            (self.calibration(), self.robot(), self.poses())
        else {
            return None;
        };
        let linear = spec.linear();
        if linear.noise.is_zero() {
            return None;
        }
        let figures = (0..poses.len())
            .into_par_iter()
            .map_init(
                || {
                    (
                        crate::error_model::JacobianWorkspace::new(),
                        nalgebra::Matrix6xX::zeros(robot.source_count()),
                    )
                },
                |(ws, j), i| {
                    robot.parameter_jacobian_into(poses.q(i), ws, j);
                    linear.noise_figure(&linear.noise_axes(j), measure)
                },
            )
            .collect();
        Some(figures)
    }
}

impl super::Problem {
    /// The same problem with the upper allocation bound of each source in `caps` lowered to
    /// the given value (SI), never below its lower bound; other sources unchanged.
    pub(crate) fn with_upper_bounds(&self, caps: &[(usize, f64)]) -> super::Problem {
        let mut p = self.clone();
        for &(s, cap) in caps {
            if let Some(a) = p.sources[s].allocation.as_mut() {
                a.bounds.1 = cap.clamp(a.bounds.0, a.bounds.1);
            }
        }
        p
    }
}
