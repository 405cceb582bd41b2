//! The `[workspace]` section: a joint-space box or a task-space region, and the options of its
//! search, validated into a [`WorkspaceSpec`].

use super::model::{CoverageOptions, Problem, Region, TaskSpec, WorkspaceSpec};
use super::raw::{
    Entries, Fixed, Qty, QtyPair, RawConfiguration, RawDirection, RawTask, RawWorkspace,
    TaskOrientation, TaskShape, Xyz,
};
use super::validate::Ctx;
use crate::error::Error;
use crate::error_model::Robot as Chain;
use crate::kinematics::{Frame, JointKind};
use crate::units::Dimension;
use crate::workspace::{
    BoundOptions, Configuration, Cylinder, ImageOptions, JointBox, JointRange, JointSign,
    OrientationRegion, PointRegion, SearchOptions, TaskRegion, WorkspaceError,
};
use nalgebra::Vector3;
use std::ops::{Range, RangeInclusive};
use std::time::Duration;
use toml::Spanned;

/// The default `ε` of the exchange method.
pub const DEFAULT_TOLERANCE: f64 = 1e-6;
/// The default number of exchange rounds at most.
pub const DEFAULT_MAX_ROUNDS: usize = 30;
/// The default number of uniform samples of a task region's statement (each costs an inverse
/// kinematics; a joint box's default is [`CoverageOptions::default`]).
pub const DEFAULT_TASK_COVERAGE: usize = 2000;

/// The `[workspace]` section of a chain's problem.
pub(super) fn workspace(
    ctx: &Ctx<'_>,
    raw: &Spanned<RawWorkspace>,
    problem: &Problem,
) -> Result<WorkspaceSpec, Error> {
    let message = "a [linear] problem has no workspace: [workspace] needs a [chain]";
    let chain = (problem.robot()).ok_or_else(|| ctx.at(raw.span(), "workspace", message))?;
    let w = raw.get_ref();
    let region_span = w.task.as_ref().map_or(raw.span(), |t| t.span());
    let region = match (&w.joints, &w.task) {
        (Some(_), Some(t)) => {
            return Err(ctx.at(
                t.span(),
                "workspace.task",
                "expected either `joints` (a joint-space box) or [workspace.task] (a task-space region), not both",
            ));
        }
        (_, Some(t)) => Region::Task(task(ctx, t, chain)?),
        (joints, None) => Region::Joints(joint_box(ctx, joints.as_ref(), raw.span(), chain)?),
    };
    let tolerance = match &w.tolerance {
        Some(t) => number(
            ctx,
            t,
            "workspace.tolerance",
            |v| (0.0..=0.1).contains(&v),
            "a relative margin from 0 to 0.1",
        )?,
        None => DEFAULT_TOLERANCE,
    };
    let max_rounds = match &w.max_rounds {
        Some(r) => count(ctx, r, "workspace.max_rounds", 1..=1000)?,
        None => DEFAULT_MAX_ROUNDS,
    };
    let mut search = SearchOptions::default();
    if let Some(s) = &w.search {
        let s = s.get_ref();
        if let Some(v) = &s.starts {
            search.starts = count(ctx, v, "workspace.search.starts", 1..=1_000_000)?;
        }
        if let Some(v) = &s.local_searches {
            search.local_searches = count(ctx, v, "workspace.search.local_searches", 1..=10_000)?;
        }
        if let Some(v) = &s.maxima {
            search.maxima = count(ctx, v, "workspace.search.maxima", 0..=1000)?;
        }
        if let Some(v) = &s.seed {
            search.seed = count(ctx, v, "workspace.search.seed", 0..=u32::MAX as usize)? as u32;
        }
    }
    let mut coverage = CoverageOptions::default();
    if let Region::Task(_) = region {
        // Each uniform task sample is an inverse kinematics from many starts.
        coverage.samples = DEFAULT_TASK_COVERAGE;
    }
    if let Some(c) = &w.coverage {
        let c = c.get_ref();
        if let Some(v) = &c.samples {
            coverage.samples = count(ctx, v, "workspace.coverage.samples", 1..=100_000_000)?;
        }
        if let Some(v) = &c.seed {
            coverage.seed = count(ctx, v, "workspace.coverage.seed", 0..=i64::MAX as usize)? as u64;
        }
    }
    let certify = match &w.certify {
        None => None,
        Some(c) => {
            if matches!(region, Region::Task(_)) {
                return Err(ctx.at(
                    c.span(),
                    "workspace.certify",
                    "the certified bound covers joint-space boxes only, not a [workspace.task] region",
                ));
            }
            let c = c.get_ref();
            let mut o = BoundOptions {
                search,
                ..BoundOptions::default()
            };
            if let Some(g) = &c.gap {
                o.gap = number(
                    ctx,
                    g,
                    "workspace.certify.gap",
                    |v| v > 0.0 && v <= 1.0,
                    "a relative gap above 0 and at most 1",
                )?;
            }
            if let Some(b) = &c.max_boxes {
                o.max_boxes = count(ctx, b, "workspace.certify.max_boxes", 1..=100_000_000)?;
            }
            if let Some(t) = &c.max_seconds {
                let v = number(
                    ctx,
                    t,
                    "workspace.certify.max_seconds",
                    |v| v > 0.0 && v <= 86_400.0,
                    "a time above 0 and at most 86400 s",
                )?;
                o.max_time = Duration::from_secs_f64(v);
            }
            Some(o)
        }
    };
    Ok(WorkspaceSpec {
        region,
        tolerance,
        max_rounds,
        search,
        coverage,
        certify,
        location: super::validate::line_col(ctx.text, region_span.start),
    })
}

/// An integer option within `range`.
fn count(
    ctx: &Ctx<'_>,
    v: &Spanned<i64>,
    key: &str,
    range: RangeInclusive<usize>,
) -> Result<usize, Error> {
    let x = *v.get_ref();
    match usize::try_from(x) {
        Ok(n) if range.contains(&n) => Ok(n),
        _ => Err(ctx.at(
            v.span(),
            key,
            format!(
                "expected a whole number from {} to {}, found {x}",
                range.start(),
                range.end()
            ),
        )),
    }
}

/// A number option that `valid` accepts; else an error that expected `what`.
fn number(
    ctx: &Ctx<'_>,
    v: &Spanned<f64>,
    key: &str,
    valid: impl Fn(f64) -> bool,
    what: &str,
) -> Result<f64, Error> {
    let x = *v.get_ref();
    if valid(x) {
        Ok(x)
    } else {
        Err(ctx.at(v.span(), key, format!("expected {what}, found {x}")))
    }
}

/// Joint `name` of the chain: `q1` … `qn`, or a frame chain's moving joint by its URDF name.
fn joint_index(
    ctx: &Ctx<'_>,
    chain: &Chain,
    name: &str,
    span: Range<usize>,
    key: &str,
) -> Result<usize, Error> {
    if chain.frames().is_some()
        && let Some(k) = (0..chain.dof()).find(|&k| chain.joint_name(k) == name)
    {
        return Ok(k);
    }
    name.strip_prefix('q')
        .and_then(|k| k.parse::<usize>().ok())
        .filter(|&k| (1..=chain.dof()).contains(&k) && name == format!("q{k}"))
        .map(|k| k - 1)
        .ok_or_else(|| {
            ctx.at(
                span,
                key,
                format!(
                    "unknown joint {name:?}: the chain's joints are q1 to q{}",
                    chain.dof()
                ),
            )
        })
}

fn joint_dimension(chain: &Chain, j: usize) -> Dimension {
    match chain.joint_kind(j) {
        JointKind::Revolute => Dimension::Angle,
        JointKind::Prismatic => Dimension::Length,
    }
}

/// A `[min, max]` of joint `j`: finite, ordered, within the joint's limits.
fn joint_range(
    ctx: &Ctx<'_>,
    chain: &Chain,
    j: usize,
    pair: &QtyPair,
    key: &str,
) -> Result<(f64, f64), Error> {
    let dim = joint_dimension(chain, j);
    let [a, b] = &pair.get_ref().0;
    let lo = ctx.quantity(a, dim, &format!("{key}[0]"))?;
    let hi = ctx.quantity(b, dim, &format!("{key}[1]"))?;
    if lo > hi {
        return Err(ctx.at(
            pair.span(),
            key,
            format!(
                "expected min ≤ max, found [{}, {}]",
                a.get_ref(),
                b.get_ref()
            ),
        ));
    }
    if let Some((llo, lhi)) = chain.joint_limits(j)
        && (lo < llo || hi > lhi)
    {
        return Err(ctx.at(
            pair.span(),
            key,
            format!(
                "expected a range within joint q{}'s limits [{}, {}], found [{}, {}]",
                j + 1,
                ctx.show(llo, dim),
                ctx.show(lhi, dim),
                a.get_ref(),
                b.get_ref()
            ),
        ));
    }
    Ok((lo, hi))
}

/// The joint-space box: the joint limits, narrowed where `joints` says.
fn joint_box(
    ctx: &Ctx<'_>,
    joints: Option<&Spanned<Entries<QtyPair>>>,
    section: Range<usize>,
    chain: &Chain,
) -> Result<JointBox, Error> {
    let mut ranges = vec![None; chain.dof()];
    let mut where_given = vec![None; chain.dof()];
    if let Some(joints) = joints {
        for (name, pair) in &joints.get_ref().0 {
            let key = format!("workspace.joints.{name}");
            let j = joint_index(ctx, chain, name, pair.span(), &key)?;
            ranges[j] = Some(joint_range(ctx, chain, j, pair, &key)?);
            where_given[j] = Some(pair.span());
        }
    }
    JointBox::new(chain, &ranges).map_err(|e| {
        let span = match &e {
            WorkspaceError::JointRange { joint, .. } | WorkspaceError::UnboundedJoint { joint } => {
                where_given[*joint].clone()
            }
            _ => None,
        }
        .unwrap_or(section);
        let message = match e {
            WorkspaceError::UnboundedJoint { joint } => format!(
                "joint q{} is prismatic and has no limits: give its range in workspace.joints",
                joint + 1
            ),
            other => other.to_string(),
        };
        ctx.at(span, "workspace.joints", message)
    })
}

/// A point `[x, y, z]` of lengths.
fn point(
    ctx: &Ctx<'_>,
    raw: &Spanned<Fixed<Qty, 3, Xyz>>,
    key: &str,
) -> Result<Vector3<f64>, Error> {
    let v = &raw.get_ref().0;
    let mut out = Vector3::zeros();
    for (i, q) in v.iter().enumerate() {
        out[i] = ctx.quantity(q, Dimension::Length, &format!("{key}[{i}]"))?;
    }
    Ok(out)
}

/// A direction `[x, y, z]` of plain numbers, not all zero.
fn direction(ctx: &Ctx<'_>, raw: &RawDirection, key: &str) -> Result<Vector3<f64>, Error> {
    let v = &raw.get_ref().0;
    let out = Vector3::new(*v[0].get_ref(), *v[1].get_ref(), *v[2].get_ref());
    if !(out.iter().all(|x| x.is_finite() && x.abs() <= 1e6) && out.norm() > 1e-12) {
        return Err(ctx.at(
            raw.span(),
            key,
            format!(
                "expected a direction: three finite numbers up to 1e6 in magnitude, not all zero, found [{}, {}, {}]",
                v[0].get_ref(),
                v[1].get_ref(),
                v[2].get_ref()
            ),
        ));
    }
    Ok(out)
}

/// The keys of `[workspace.task]` that are set, with their spans, by name.
fn task_keys(t: &RawTask) -> Vec<(&'static str, Range<usize>)> {
    let mut keys = Vec::new();
    let mut add = |name, span: Option<Range<usize>>| {
        if let Some(s) = span {
            keys.push((name, s));
        }
    };
    add("min", t.min.as_ref().map(|v| v.span()));
    add("max", t.max.as_ref().map(|v| v.span()));
    add("base", t.base.as_ref().map(|v| v.span()));
    add("axis", t.axis.as_ref().map(|v| v.span()));
    add("radius", t.radius.as_ref().map(|v| v.span()));
    add("height", t.height.as_ref().map(|v| v.span()));
    add("centre", t.centre.as_ref().map(|v| v.span()));
    add("rpy", t.rpy.as_ref().map(|v| v.span()));
    add("direction", t.direction.as_ref().map(|v| v.span()));
    add("tool_axis", t.tool_axis.as_ref().map(|v| v.span()));
    add("half_angle", t.half_angle.as_ref().map(|v| v.span()));
    keys
}

/// `[workspace.task]`: the region, its configuration and its sampling.
fn task(ctx: &Ctx<'_>, raw: &Spanned<RawTask>, chain: &Chain) -> Result<TaskSpec, Error> {
    let t = raw.get_ref();
    let shape = t.shape.get_ref().0;
    let orientation = t
        .orientation
        .as_ref()
        .map_or(TaskOrientation::Free, |o| o.get_ref().0);
    let (shape_name, shape_keys): (&str, &[&str]) = match shape {
        TaskShape::Box => ("box", &["min", "max"]),
        TaskShape::Cylinder => ("cylinder", &["base", "axis", "radius", "height"]),
        TaskShape::Sphere => ("sphere", &["centre", "radius"]),
    };
    let (orientation_name, orientation_keys): (&str, &[&str]) = match orientation {
        TaskOrientation::Free => ("free", &[]),
        TaskOrientation::Fixed => ("fixed", &["rpy"]),
        TaskOrientation::Cone => ("cone", &["direction", "tool_axis", "half_angle"]),
    };
    let given = task_keys(t);
    for (name, span) in &given {
        if !shape_keys.contains(name) && !orientation_keys.contains(name) {
            let belongs = if ["rpy", "direction", "tool_axis", "half_angle"].contains(name) {
                format!("orientation = \"{orientation_name}\"")
            } else {
                format!("shape = \"{shape_name}\"")
            };
            return Err(ctx.at(
                span.clone(),
                format!("workspace.task.{name}"),
                format!(
                    "`{name}` is not a key of {belongs}: a {shape_name} takes {}",
                    shape_keys.join(", ")
                ),
            ));
        }
    }
    let missing = |name: &str| {
        ctx.at(
            raw.span(),
            "workspace.task",
            format!("a {shape_name} needs `{name}` ({})", shape_keys.join(", ")),
        )
    };
    let length = |q: &Option<Qty>, name: &str| -> Result<f64, Error> {
        let q = q.as_ref().ok_or_else(|| missing(name))?;
        let key = format!("workspace.task.{name}");
        let v = ctx.quantity(q, Dimension::Length, &key)?;
        if v < 0.0 {
            return Err(ctx.expected(q, key, "a length ≥ 0", ""));
        }
        Ok(v)
    };
    let point_of = |p: &Option<Spanned<_>>, name: &str| -> Result<Vector3<f64>, Error> {
        point(
            ctx,
            p.as_ref().ok_or_else(|| missing(name))?,
            &format!("workspace.task.{name}"),
        )
    };
    let point_region = match shape {
        TaskShape::Box => {
            let (min, max) = (point_of(&t.min, "min")?, point_of(&t.max, "max")?);
            if (0..3).any(|i| min[i] > max[i]) {
                return Err(ctx.at(
                    t.max.as_ref().map_or(raw.span(), |m| m.span()),
                    "workspace.task.max",
                    "expected min ≤ max on every axis",
                ));
            }
            PointRegion::Box { min, max }
        }
        TaskShape::Cylinder => PointRegion::Cylinder(Cylinder {
            base: point_of(&t.base, "base")?,
            axis: direction(
                ctx,
                t.axis.as_ref().ok_or_else(|| missing("axis"))?,
                "workspace.task.axis",
            )?,
            radius: length(&t.radius, "radius")?,
            height: length(&t.height, "height")?,
        }),
        TaskShape::Sphere => PointRegion::Sphere {
            centre: point_of(&t.centre, "centre")?,
            radius: length(&t.radius, "radius")?,
        },
    };
    let orientation_missing = |name: &str| {
        ctx.at(
            raw.span(),
            "workspace.task",
            format!(
                "orientation = \"{orientation_name}\" needs `{name}` ({})",
                orientation_keys.join(", ")
            ),
        )
    };
    let orientation_region = match orientation {
        TaskOrientation::Free => OrientationRegion::Free,
        TaskOrientation::Fixed => {
            let rpy = t.rpy.as_ref().ok_or_else(|| orientation_missing("rpy"))?;
            let mut angles = Vector3::zeros();
            for (i, q) in rpy.get_ref().0.iter().enumerate() {
                angles[i] =
                    ctx.quantity(q, Dimension::Angle, &format!("workspace.task.rpy[{i}]"))?;
            }
            OrientationRegion::Fixed(Frame::from_xyz_rpy(Vector3::zeros(), angles).r)
        }
        TaskOrientation::Cone => {
            let axis = direction(
                ctx,
                t.direction
                    .as_ref()
                    .ok_or_else(|| orientation_missing("direction"))?,
                "workspace.task.direction",
            )?;
            let tool_axis = match &t.tool_axis {
                Some(a) => direction(ctx, a, "workspace.task.tool_axis")?,
                None => Vector3::z(),
            };
            let h = t
                .half_angle
                .as_ref()
                .ok_or_else(|| orientation_missing("half_angle"))?;
            let half_angle = ctx.quantity(h, Dimension::Angle, "workspace.task.half_angle")?;
            if !(0.0..=std::f64::consts::PI).contains(&half_angle) {
                let key = "workspace.task.half_angle";
                return Err(ctx.expected(h, key, "an angle from 0 to 180 deg", ""));
            }
            OrientationRegion::Cone {
                tool_axis: tool_axis.normalize(),
                axis: axis.normalize(),
                half_angle,
            }
        }
    };
    let region = TaskRegion::new(point_region, orientation_region)
        .map_err(|e| ctx.at(raw.span(), "workspace.task", e.to_string()))?;
    let mut image = ImageOptions::default();
    if let Some(s) = &t.samples {
        image.samples = count(ctx, s, "workspace.task.samples", 1..=100_000)?;
    }
    let configuration = match &t.configuration {
        None => Configuration::All,
        Some(c) => configuration(ctx, c, chain)?,
    };
    Ok(TaskSpec {
        region,
        configuration,
        image,
    })
}

/// `configuration = { signs = {...}, about = {...} }` or `{ ranges = {...} }`.
fn configuration(
    ctx: &Ctx<'_>,
    raw: &Spanned<RawConfiguration>,
    chain: &Chain,
) -> Result<Configuration, Error> {
    let c = raw.get_ref();
    let key = "workspace.task.configuration";
    match (&c.signs, &c.ranges) {
        (Some(_), Some(r)) => Err(ctx.at(
            r.span(),
            format!("{key}.ranges"),
            "expected `signs` or `ranges`, not both",
        )),
        (None, None) => Err(ctx.at(
            raw.span(),
            key,
            "expected `signs` (each joint \"+\" or \"-\") or `ranges` (each joint [min, max])",
        )),
        (None, Some(ranges)) => {
            if let Some(a) = &c.about {
                return Err(ctx.at(
                    a.span(),
                    format!("{key}.about"),
                    "`about` moves the point where a joint's sign changes: it goes with `signs`",
                ));
            }
            let mut out = Vec::new();
            for (name, pair) in &ranges.get_ref().0 {
                let k = format!("{key}.ranges.{name}");
                let j = joint_index(ctx, chain, name, pair.span(), &k)?;
                let (min, max) = joint_range(ctx, chain, j, pair, &k)?;
                out.push(JointRange { joint: j, min, max });
            }
            Ok(Configuration::Ranges(out))
        }
        (Some(signs), None) => {
            let mut about = vec![0.0; chain.dof()];
            for (name, q) in c.about.iter().flat_map(|a| &a.get_ref().0) {
                let k = format!("{key}.about.{name}");
                let j = joint_index(ctx, chain, name, q.span(), &k)?;
                if !signs.get_ref().0.iter().any(|(n, _)| n == name) {
                    return Err(ctx.at(
                        q.span(),
                        k,
                        format!("joint {name} has no sign in `signs`"),
                    ));
                }
                about[j] = ctx.quantity(q, joint_dimension(chain, j), &k)?;
            }
            let mut out = Vec::new();
            for (name, sign) in &signs.get_ref().0 {
                let k = format!("{key}.signs.{name}");
                let j = joint_index(ctx, chain, name, sign.span(), &k)?;
                let positive = match sign.get_ref().trim() {
                    "+" => true,
                    "-" => false,
                    other => {
                        return Err(ctx.at(
                            sign.span(),
                            k,
                            format!("expected \"+\" or \"-\", found {other:?}"),
                        ));
                    }
                };
                out.push(JointSign {
                    joint: j,
                    positive,
                    about: about[j],
                });
            }
            Ok(Configuration::Signs(out))
        }
    }
}
