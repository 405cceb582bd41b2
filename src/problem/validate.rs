//! From the raw file to a validated [`Problem`]: units to SI, names to source indices, and every
//! rule of `problems/README.md` checked once, each failure located by line and key.

use super::model::{
    Allocatable, AllocationSpec, AnalysisSettings, LinearCase, Model, PoseSet, Problem, SourceSpec,
};
use super::raw::*;
use crate::cost::{CostError, CostModel, Rule};
use crate::error::{Error, InputError};
use crate::error_model::frames::Component;
use crate::error_model::{DhParam, Group, Robot, Source, SourceKind};
use crate::kinematics::{Chain, Frame, JointKind, Link};
use crate::limits;
use crate::measures::{Distribution, Measure};
use crate::units::Dimension;
use crate::units::{self, DisplayUnits, Quantity, QuantityError, Unit};
use nalgebra::{DMatrix, Vector3};
use std::fmt;
use std::ops::Range;
use toml::Spanned;

/// The word that makes a tolerance `None` (the source is taken as exact).
const EXACT: &str = "exact";
/// More random poses than this is surely a typo, and would exhaust memory later.
pub(crate) const MAX_RANDOM_POSES: i64 = 1_000_000;

/// A reader of one quantity of a problem file: [`Ctx::quantity`] or [`Ctx::positive`].
pub(super) type QuantityReader<'a> = fn(&Ctx<'a>, &Qty, Dimension, &str) -> Result<f64, Error>;

/// Where messages point: the file's text (for line numbers), its name, and its units.
pub(crate) struct Ctx<'a> {
    pub text: &'a str,
    pub file: &'a str,
    pub units: DisplayUnits,
}

pub(crate) use crate::error::line_col;

/// The tolerance classes: the keys of `[tolerances]`, `[allocation.bounds]` and
/// `[allocation.cost]` other than `parameters`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Class {
    Length,
    Angle,
    JointOffset,
    JointOffsetLinear,
    Tool,
    JointResolution,
    JointResolutionLinear,
}

impl Class {
    const ALL: [Class; 7] = [
        Class::Length,
        Class::Angle,
        Class::JointOffset,
        Class::JointOffsetLinear,
        Class::Tool,
        Class::JointResolution,
        Class::JointResolutionLinear,
    ];

    fn key(self) -> &'static str {
        match self {
            Class::Length => "length",
            Class::Angle => "angle",
            Class::JointOffset => "joint_offset",
            Class::JointOffsetLinear => "joint_offset_linear",
            Class::Tool => "tool",
            Class::JointResolution => "joint_resolution",
            Class::JointResolutionLinear => "joint_resolution_linear",
        }
    }

    fn dimension(self) -> Dimension {
        match self {
            Class::Angle | Class::JointOffset | Class::JointResolution => Dimension::Angle,
            _ => Dimension::Length,
        }
    }

    /// What the class holds in a URDF chain.
    fn what_frames(self) -> &'static str {
        match self {
            Class::Length => "the origin translations x, y, z of the joints",
            Class::Angle => "the origin rotations rx, ry, rz of the joints",
            other => other.what(),
        }
    }

    fn what(self) -> &'static str {
        match self {
            Class::Length => "link lengths a and the offsets d of revolute joints",
            Class::Angle => "link twists alpha and the angles theta of prismatic joints",
            Class::JointOffset => "the zero offsets theta of revolute joints",
            Class::JointOffsetLinear => "the zero offsets d of prismatic joints",
            Class::Tool => "the tool offset tool_x, tool_y, tool_z",
            Class::JointResolution => "the resolution of revolute joints",
            Class::JointResolutionLinear => "the resolution of prismatic joints",
        }
    }

    /// The class of a source; a linear model's parameters are `length` or `angle` by dimension.
    fn of(source: &Source, chain: Option<&Robot>) -> Class {
        let joint = |j: usize| {
            chain
                .filter(|c| j < c.dof())
                .map_or(JointKind::Revolute, |c| c.joint_kind(j))
        };
        match source.kind {
            SourceKind::Link { link, param } => match (param, joint(link)) {
                (DhParam::Alpha, _) => Class::Angle,
                (DhParam::A, _) => Class::Length,
                (DhParam::D, JointKind::Revolute) => Class::Length,
                (DhParam::D, JointKind::Prismatic) => Class::JointOffsetLinear,
                (DhParam::Theta, JointKind::Revolute) => Class::JointOffset,
                (DhParam::Theta, JointKind::Prismatic) => Class::Angle,
            },
            SourceKind::Frame { component, .. } => match component {
                Component::X | Component::Y | Component::Z => Class::Length,
                Component::Offset if source.dimension == Dimension::Length => {
                    Class::JointOffsetLinear
                }
                Component::Offset => Class::JointOffset,
                _ => Class::Angle,
            },
            SourceKind::Tool { .. } => Class::Tool,
            SourceKind::JointResolution { joint: j } => match joint(j) {
                JointKind::Revolute => Class::JointResolution,
                JointKind::Prismatic => Class::JointResolutionLinear,
            },
            SourceKind::Parameter { .. } => match source.dimension {
                Dimension::Length => Class::Length,
                Dimension::Angle => Class::Angle,
            },
        }
    }
}

impl<T> RawClasses<T> {
    fn get(&self, class: Class) -> Option<&Spanned<T>> {
        match class {
            Class::Length => self.length.as_ref(),
            Class::Angle => self.angle.as_ref(),
            Class::JointOffset => self.joint_offset.as_ref(),
            Class::JointOffsetLinear => self.joint_offset_linear.as_ref(),
            Class::Tool => self.tool.as_ref(),
            Class::JointResolution => self.joint_resolution.as_ref(),
            Class::JointResolutionLinear => self.joint_resolution_linear.as_ref(),
        }
    }

    /// Every per-source entry as (source name, value, key under the section): the per-joint
    /// tables first, then `parameters` (which win where both name a source).
    fn overrides(&self) -> Vec<(String, &Spanned<T>, String)> {
        let mut out = Vec::new();
        for (joint, table) in self.joints.iter().flat_map(|j| &j.0) {
            for (component, v) in table.entries() {
                out.push((
                    format!("{joint}.{component}"),
                    v,
                    format!("joints.{joint}.{component}"),
                ));
            }
        }
        for (name, v) in self.parameters.iter().flat_map(|p| &p.0) {
            out.push((name.clone(), v, format!("parameters.{name}")));
        }
        out
    }

    /// The entry for a source: its own override, else its class, else (for `tool`) `length`.
    fn resolve(&self, source: &Source, class: Class) -> Option<(&Spanned<T>, String)> {
        if let Some((_, v, key)) = self
            .overrides()
            .into_iter()
            .rev()
            .find(|(n, _, _)| *n == source.name)
        {
            return Some((v, key));
        }
        if let Some(v) = self.get(class) {
            return Some((v, class.key().to_string()));
        }
        if class == Class::Tool {
            return self.get(Class::Length).map(|v| (v, "length".to_string()));
        }
        None
    }
}

impl<'a> Ctx<'a> {
    pub fn error(&self, span: Option<Range<usize>>, key: Option<String>, message: String) -> Error {
        Error::Input(InputError {
            file: self.file.to_string(),
            location: span.map(|s| line_col(self.text, s.start)),
            key,
            message,
        })
    }

    pub(super) fn at(
        &self,
        span: Range<usize>,
        key: impl Into<String>,
        message: impl Into<String>,
    ) -> Error {
        self.error(Some(span), Some(key.into()), message.into())
    }

    /// "missing key `{key}`: {what}", at `span`, the table `{table}` that lacks it.
    pub(super) fn missing_key(
        &self,
        span: Range<usize>,
        table: &str,
        key: &str,
        what: impl fmt::Display,
    ) -> Error {
        self.at(
            span,
            format!("{table}.{key}"),
            format!("missing key `{key}`: {what}"),
        )
    }

    /// The elements of `list`, or "expected at least one {what}" at `key` when it has none.
    pub(super) fn non_empty<'v, T>(
        &self,
        list: &'v Spanned<Vec<T>>,
        key: impl Into<String>,
        what: &str,
    ) -> Result<&'v [T], Error> {
        match list.get_ref().as_slice() {
            [] => Err(self.at(list.span(), key, format!("expected at least one {what}"))),
            elements => Ok(elements),
        }
    }

    /// A quantity in SI units displayed in the file's units, for messages.
    pub(super) fn show(&self, si: f64, dim: Dimension) -> String {
        format!(
            "{} {}",
            num(self.units.from_si(dim, si)),
            self.units.symbol(dim)
        )
    }

    /// "expected {expected}, found {value}{after}", at `value` and `key`: the value quoted as it
    /// is written in the file.
    pub(super) fn expected<T: fmt::Display>(
        &self,
        value: &Spanned<T>,
        key: impl Into<String>,
        expected: impl fmt::Display,
        after: impl fmt::Display,
    ) -> Error {
        let message = format!("expected {expected}, found {}{after}", value.get_ref());
        self.at(value.span(), key, message)
    }

    fn quantity_error(&self, q: &Qty, dim: Dimension, key: &str, e: &QuantityError) -> Error {
        let expected = format!(
            "{} such as \"{}\"",
            units::article_name(dim),
            units::example(dim)
        );
        self.expected(q, key, expected, format_args!(" ({e})"))
    }

    /// A finite quantity of dimension `dim`, any sign, in SI.
    pub(super) fn finite(&self, q: &Qty, dim: Dimension, key: &str) -> Result<f64, Error> {
        self.si(q.get_ref(), dim)
            .map_err(|e| self.quantity_error(q, dim, key, &e))
    }

    /// A quantity of dimension `dim` in SI.
    fn si(&self, q: &RawQty, dim: Dimension) -> Result<f64, QuantityError> {
        self.to_si(q, Quantity::Of(dim))
    }

    /// A number of the file, bare (in the file's units) or a string with its unit, in SI.
    fn to_si(&self, q: &RawQty, quantity: Quantity) -> Result<f64, QuantityError> {
        match q {
            RawQty::Number(v) => units::bare_to_si(*v, quantity, &self.units),
            RawQty::Text(s) => units::parse_to_si(s, quantity, &self.units),
        }
    }

    /// What [`Ctx::quantity`] gives when it gives a value, without making its message.
    fn geometry_value(&self, q: &RawQty, dim: Dimension) -> Option<f64> {
        self.si(q, dim)
            .ok()
            .filter(|v| v.abs() <= limits::geometry(dim))
    }

    /// A length or angle of the geometry (links, base and tool, joint values and limits), any
    /// sign, within [`limits::geometry`], in SI.
    pub(super) fn quantity(&self, q: &Qty, dim: Dimension, key: &str) -> Result<f64, Error> {
        let v = self.finite(q, dim, key)?;
        if v.abs() <= limits::geometry(dim) {
            Ok(v)
        } else {
            let expected = format!(
                "{} of at most {} in magnitude",
                units::article_name(dim),
                limits::geometry_text(dim)
            );
            Err(self.expected(q, key, expected, format_args!(" {}", limits::BEYOND)))
        }
    }

    /// A positive quantity within [`limits::tolerance`] (targets, bounds).
    pub(super) fn positive(&self, q: &Qty, dim: Dimension, key: &str) -> Result<f64, Error> {
        self.within_tolerance_limits(q, dim, key, "", "")
    }

    /// A tolerance: a positive quantity within [`limits::tolerance`], or the word `exact`
    /// (`None`).
    fn tolerance(&self, q: &Qty, dim: Dimension, key: &str) -> Result<Option<f64>, Error> {
        if let RawQty::Text(s) = q.get_ref()
            && s.trim() == EXACT
        {
            return Ok(None);
        }
        let or_exact = format!(", or \"{EXACT}\"");
        self.within_tolerance_limits(q, dim, key, " tolerance", &or_exact)
            .map(Some)
    }

    /// A positive quantity within [`limits::tolerance`]; the messages call it `{dimension}{noun}`
    /// and offer `alternative` after the expected range.
    fn within_tolerance_limits(
        &self,
        q: &Qty,
        dim: Dimension,
        key: &str,
        noun: &str,
        alternative: &str,
    ) -> Result<f64, Error> {
        let v = self.finite(q, dim, key)?;
        let (min, max) = limits::tolerance(dim);
        let expected = if v <= 0.0 {
            format!(
                "a positive {}{noun} such as \"{}\"{alternative}, found {}",
                units::dimension_name(dim),
                units::example(dim),
                q.get_ref()
            )
        } else if !(min..=max).contains(&v) {
            format!(
                "{}{noun} from {}{alternative}, found {} {}",
                units::article_name(dim),
                limits::tolerance_text(dim),
                q.get_ref(),
                limits::BEYOND
            )
        } else {
            return Ok(v);
        };
        Err(self.at(q.span(), key, format!("expected {expected}")))
    }

    /// `[t_min, t_max]` with 0 < t_min < t_max.
    fn bounds(
        &self,
        pair: &Spanned<QtyBounds>,
        dim: Dimension,
        key: &str,
    ) -> Result<(f64, f64), Error> {
        self.ordered(pair, dim, key, (Ctx::positive, ["t_min", "t_max"]))
    }

    /// The two quantities of `pair`, each read by `read`, with the first below the second;
    /// `names` are theirs in the message.
    pub(super) fn ordered<L>(
        &self,
        pair: &Spanned<Fixed<Qty, 2, L>>,
        dim: Dimension,
        key: &str,
        (read, names): (QuantityReader<'a>, [&str; 2]),
    ) -> Result<(f64, f64), Error> {
        let [lo, hi] = &pair.get_ref().0;
        let lo = read(self, lo, dim, &format!("{key}[0]"))?;
        let hi = read(self, hi, dim, &format!("{key}[1]"))?;
        if lo < hi {
            return Ok((lo, hi));
        }
        let [a, b] = names;
        Err(self.at(
            pair.span(),
            key,
            format!(
                "expected [{a}, {b}] with {a} < {b}, found [{}, {}]",
                self.show(lo, dim),
                self.show(hi, dim)
            ),
        ))
    }

    fn unknown_source(&self, span: Range<usize>, key: String, name: &str, all: &[Source]) -> Error {
        let names: Vec<&str> = all.iter().map(|s| s.name.as_str()).collect();
        self.at(
            span,
            key,
            format!(
                "unknown source {name:?}; expected one of this problem's sources: {}",
                names.join(", ")
            ),
        )
    }
}

/// The display unit of dimension `dim` that `[units]` names in `word`.
fn display_unit<U: std::str::FromStr<Err = QuantityError>>(
    ctx: &Ctx<'_>,
    word: &Spanned<String>,
    dim: Dimension,
) -> Result<U, Error> {
    word.get_ref().trim().parse().map_err(|e: QuantityError| {
        ctx.at(
            word.span(),
            format!("units.{}", units::dimension_name(dim)),
            format!(
                "expected one of {}, found {:?} ({e})",
                units::unit_list(dim),
                word.get_ref()
            ),
        )
    })
}

/// Reads the chain of `[chain] urdf = ...` (the `urdf` key given): the robot and where each
/// moving joint's limits are overridden.
pub(crate) type ReadUrdf =
    fn(&Ctx<'_>, &Spanned<RawChain>, &Spanned<String>) -> Result<(Robot, LimitSpans), Error>;

/// Everything the file says, validated; `read_urdf_chain` reads a URDF chain.
pub(crate) fn validate(
    raw: RawProblem,
    ctx: &mut Ctx<'_>,
    read_urdf_chain: ReadUrdf,
) -> Result<Problem, Error> {
    if let Some(u) = &raw.units {
        if let Some(l) = &u.length {
            ctx.units.length = display_unit(ctx, l, Dimension::Length)?;
        }
        if let Some(a) = &u.angle {
            ctx.units.angle = display_unit(ctx, a, Dimension::Angle)?;
        }
    }
    let ctx: &Ctx<'_> = ctx;

    let name = match &raw.name {
        Some(n) if n.get_ref().trim().is_empty() => {
            return Err(ctx.at(n.span(), "name", "expected a non-empty name"));
        }
        Some(n) => n.get_ref().clone(),
        None => std::path::Path::new(ctx.file).file_stem().map_or_else(
            || ctx.file.to_string(),
            |s| s.to_string_lossy().into_owned(),
        ),
    };

    let (model, sources, tolerances, chain) = match (&raw.chain, &raw.linear) {
        (Some(_), Some(l)) => {
            return Err(ctx.at(
                l.span(),
                "linear",
                "expected either [chain] or [linear], not both",
            ));
        }
        (None, None) => {
            return Err(ctx.error(
                None,
                None,
                "expected a [chain] section (a robot) or a [linear] section (a stack-up)".into(),
            ));
        }
        (Some(c), None) => {
            let (chain, limit_spans) = match &c.get_ref().urdf {
                Some(path) => read_urdf_chain(ctx, c, path)?,
                None => {
                    let (chain, spans) = chain_of(ctx, c)?;
                    (Robot::Dh(chain), spans)
                }
            };
            let srcs = chain.sources();
            let tol = chain_tolerances(
                ctx,
                raw.tolerances.as_ref(),
                c.span(),
                &chain,
                &srcs,
                c.get_ref().tool.is_some(),
            )?;
            let poses = poses(ctx, raw.poses.as_ref(), &chain, &limit_spans, c.span())?;
            (
                Model::Chain {
                    robot: chain.clone(),
                    poses,
                },
                srcs,
                tol,
                Some(chain),
            )
        }
        (None, Some(l)) => {
            for (present, section) in [
                (raw.tolerances.as_ref().map(|t| t.span()), "tolerances"),
                (raw.poses.as_ref().map(|p| p.span()), "poses"),
            ] {
                if let Some(span) = present {
                    return Err(ctx.at(
                        span,
                        section,
                        format!("a [linear] problem has no [{section}] section; each parameter entry carries its tolerance"),
                    ));
                }
            }
            let (cases, srcs, tol) = linear(ctx, l)?;
            (Model::Linear { cases }, srcs, tol, None)
        }
    };

    let analysis = analysis(ctx, raw.analysis.as_ref())?;
    let (allocation, allocatable) = match &raw.allocation {
        Some(a) => {
            let (spec, per_source) = allocation(ctx, a, &sources, &tolerances, chain.as_ref())?;
            (Some(spec), per_source)
        }
        None => (None, vec![None; sources.len()]),
    };
    let sources = sources
        .into_iter()
        .zip(tolerances)
        .zip(allocatable)
        .map(|((source, tolerance), allocation)| SourceSpec {
            source,
            tolerance,
            allocation,
        })
        .collect();

    Ok(Problem {
        name,
        description: raw.description,
        citation: raw.source,
        file: ctx.file.to_string(),
        path: None,
        units: ctx.units,
        model,
        sources,
        analysis,
        allocation,
        workspace: None,
        calibration: None,
    })
}

fn joint_dimension(kind: JointKind) -> Dimension {
    match kind {
        JointKind::Revolute => Dimension::Angle,
        JointKind::Prismatic => Dimension::Length,
    }
}

/// Per joint, where its `limits` are written, if they are, and under which key.
pub(super) type LimitSpans = Vec<Option<(Range<usize>, String)>>;

/// A linear model's cases, its sources, and their tolerances.
type LinearParts = (Vec<LinearCase>, Vec<Source>, Vec<Option<f64>>);

/// The chain, and the span of each link's `limits` (for messages about poses).
fn chain_of(ctx: &Ctx<'_>, raw: &Spanned<RawChain>) -> Result<(Chain, LimitSpans), Error> {
    let c = raw.get_ref();
    for (span, key) in [
        (c.base_link.as_ref().map(|v| v.span()), "base_link"),
        (c.tip_link.as_ref().map(|v| v.span()), "tip_link"),
        (c.limits.as_ref().map(|v| v.span()), "limits"),
    ] {
        if let Some(span) = span {
            return Err(ctx.at(
                span,
                format!("chain.{key}"),
                "applies only to a URDF chain (`urdf = \"robot.urdf\"`); a DH chain's links carry their own limits",
            ));
        }
    }
    let Some(convention) = c.convention else {
        return Err(ctx.at(
            raw.span(),
            "chain.convention",
            "missing required key `convention`",
        ));
    };
    let Some(links_raw) = &c.links else {
        return Err(ctx.at(raw.span(), "chain.links", "missing required key `links`"));
    };
    ctx.non_empty(links_raw, "chain.links", "link ([[chain.links]])")?;
    let mut links = Vec::new();
    let mut limit_spans = Vec::new();
    for (i, l) in links_raw.get_ref().iter().enumerate() {
        let key = |k: &str| format!("chain.links[{i}].{k}");
        let l = l.get_ref();
        let joint = l.joint.map_or(JointKind::Revolute, |w| w.0);
        let mut link = Link {
            alpha: ctx.quantity(&l.alpha, Dimension::Angle, &key("alpha"))?,
            a: ctx.quantity(&l.a, Dimension::Length, &key("a"))?,
            d: ctx.quantity(&l.d, Dimension::Length, &key("d"))?,
            theta: ctx.quantity(&l.theta, Dimension::Angle, &key("theta"))?,
            joint,
            limits: None,
        };
        if let Some(pair) = &l.limits {
            let dim = joint_dimension(joint);
            let [lo, hi] = &pair.get_ref().0;
            let lo = ctx.quantity(lo, dim, &format!("{}[0]", key("limits")))?;
            let hi = ctx.quantity(hi, dim, &format!("{}[1]", key("limits")))?;
            if lo >= hi {
                return Err(ctx.at(
                    pair.span(),
                    key("limits"),
                    format!(
                        "expected [min, max] with min < max, found [{}, {}]",
                        ctx.show(lo, dim),
                        ctx.show(hi, dim)
                    ),
                ));
            }
            link.limits = Some((lo, hi));
        }
        limit_spans.push(l.limits.as_ref().map(|p| (p.span(), key("limits"))));
        links.push(link);
    }
    let mut chain = Chain::new(convention.0, links);
    if let Some(b) = &c.base {
        chain.base = frame_of(ctx, b, "chain.base")?;
    }
    if let Some(t) = &c.tool {
        chain.tool = frame_of(ctx, t, "chain.tool")?;
    }
    Ok((chain, limit_spans))
}

pub(super) fn frame_of(ctx: &Ctx<'_>, raw: &RawFrame, key: &str) -> Result<Frame, Error> {
    let read = |v: Option<&[Qty; 3]>, dim, k: &str| -> Result<Vector3<f64>, Error> {
        let mut out = Vector3::zeros();
        if let Some(v) = v {
            for (i, q) in v.iter().enumerate() {
                out[i] = ctx.quantity(q, dim, &format!("{key}.{k}[{i}]"))?;
            }
        }
        Ok(out)
    };
    Ok(Frame::from_xyz_rpy(
        read(raw.xyz.as_ref().map(|v| &v.0), Dimension::Length, "xyz")?,
        read(raw.rpy.as_ref().map(|v| &v.0), Dimension::Angle, "rpy")?,
    ))
}

fn chain_tolerances(
    ctx: &Ctx<'_>,
    raw: Option<&Spanned<RawClasses<RawQty>>>,
    chain_span: Range<usize>,
    chain: &Robot,
    srcs: &[Source],
    has_tool: bool,
) -> Result<Vec<Option<f64>>, Error> {
    let Some(raw) = raw else {
        // Pointed at [chain], the section that needs it.
        return Err(ctx.at(
            chain_span,
            "tolerances",
            "missing section [tolerances]: a chain needs at least `length`, `angle` and the joint resolution",
        ));
    };
    let has = |k: JointKind| (0..chain.dof()).any(|j| chain.joint_kind(j) == k);
    let mut class_value: Vec<Option<Option<f64>>> = Vec::new();
    for class in Class::ALL {
        class_value.push(match raw.get_ref().get(class) {
            Some(v) => {
                Some(ctx.tolerance(v, class.dimension(), &format!("tolerances.{}", class.key()))?)
            }
            None => None,
        });
    }
    let required = [
        (Class::Length, true),
        (Class::Angle, true),
        (Class::JointResolution, has(JointKind::Revolute)),
        (Class::JointResolutionLinear, has(JointKind::Prismatic)),
    ];
    for (class, needed) in required {
        if needed && class_value[class as usize].is_none() {
            let what = format!(
                "the tolerance of {}, such as \"{}\" or \"{EXACT}\"",
                if chain.frames().is_some() {
                    class.what_frames()
                } else {
                    class.what()
                },
                units::example(class.dimension())
            );
            return Err(ctx.missing_key(raw.span(), "tolerances", class.key(), what));
        }
    }
    // Absent joint offsets are exact (the paper's model); an absent tool tolerance is the length
    // tolerance when the file gives a tool offset, and exact when the tool point is the flange.
    let value = |class: Class| -> Option<f64> {
        match (class_value[class as usize], class) {
            (Some(v), _) => v,
            (None, Class::Tool) if has_tool => class_value[Class::Length as usize].flatten(),
            (None, _) => None,
        }
    };
    let mut tol: Vec<Option<f64>> = srcs
        .iter()
        .map(|s| value(Class::of(s, Some(chain))))
        .collect();
    for (name, v, key) in raw.get_ref().overrides() {
        let key = format!("tolerances.{key}");
        let Some(i) = srcs.iter().position(|s| s.name == name) else {
            return Err(ctx.unknown_source(v.span(), key, &name, srcs));
        };
        tol[i] = ctx.tolerance(v, srcs[i].dimension, &key)?;
    }
    Ok(tol)
}

fn poses(
    ctx: &Ctx<'_>,
    raw: Option<&Spanned<RawPoses>>,
    chain: &Robot,
    limit_spans: &LimitSpans,
    chain_span: Range<usize>,
) -> Result<PoseSet, Error> {
    poses_at(ctx, raw, chain, limit_spans, chain_span, "poses")
}

/// [`poses`] of the section at `prefix` (`poses`, `calibration.poses`).
pub(super) fn poses_at(
    ctx: &Ctx<'_>,
    raw: Option<&Spanned<RawPoses>>,
    chain: &Robot,
    limit_spans: &LimitSpans,
    chain_span: Range<usize>,
    prefix: &str,
) -> Result<PoseSet, Error> {
    let n = chain.dof();
    let mut out = PoseSet::new(n);
    let Some(raw) = raw else {
        let zero = vec![0.0; n];
        for (j, given) in limit_spans.iter().enumerate() {
            if let Some((lo, hi)) = chain.joint_limits(j)
                && !(lo..=hi).contains(&0.0)
            {
                let (span, key) = given
                    .clone()
                    .unwrap_or((chain_span.clone(), "chain.urdf".into()));
                return Err(ctx.at(
                    span,
                    key,
                    format!(
                        "the default pose (every joint at 0) is outside the limits of joint {}; give poses in a [poses] section",
                        joint_label(chain, j)
                    ),
                ));
            }
        }
        out.push_named("zero".into(), &zero);
        return Ok(out);
    };
    let p = raw.get_ref();
    // A joint value in SI within its limits. A message's key and place are found only when there
    // is a message: a pose list of many thousand values would otherwise format as many keys.
    let joint =
        |j: usize, v: &RawQty, place: &dyn Fn() -> (Range<usize>, String)| -> Result<f64, Error> {
            let dim = joint_dimension(chain.joint_kind(j));
            let range = chain.joint_limits(j);
            let within = |x: f64| range.is_none_or(|(lo, hi)| (lo..=hi).contains(&x));
            if let Some(x) = ctx.geometry_value(v, dim)
                && within(x)
            {
                return Ok(x);
            }
            let (span, k) = place();
            let q = Spanned::new(span, v.clone());
            let x = ctx.quantity(&q, dim, &k)?;
            match range {
                Some((lo, hi)) if !within(x) => Err(ctx.at(
                    q.span(),
                    k,
                    format!(
                        "expected joint {} within its limits [{}, {}], found {}",
                        joint_label(chain, j),
                        ctx.show(lo, dim),
                        ctx.show(hi, dim),
                        v
                    ),
                )),
                _ => Ok(x),
            }
        };
    let names: Vec<String> = (0..n).map(|j| chain.joint_name(j)).collect();
    let read = |q: &Spanned<RawPose>, key: &dyn Fn() -> String| -> Result<Vec<f64>, Error> {
        match q.get_ref() {
            RawPose::List(values) => {
                if values.len() != n {
                    return Err(ctx.at(
                        q.span(),
                        key(),
                        format!(
                            "expected {n} joint values (one per joint), found {}",
                            values.len()
                        ),
                    ));
                }
                let mut joints = Vec::with_capacity(n);
                for (j, v) in values.iter().enumerate() {
                    joints.push(joint(j, v, &|| {
                        let span = RawPose::value_span(ctx.text, q.span(), j);
                        (span, format!("{}[{j}]", key()))
                    })?);
                }
                Ok(joints)
            }
            RawPose::Table(entries) => {
                let mut joints: Vec<Option<f64>> = vec![None; n];
                for (name, v) in &entries.0 {
                    let Some(j) = names.iter().position(|m| m == name) else {
                        return Err(ctx.at(
                            v.span(),
                            format!("{}.{name}", key()),
                            format!(
                                "unknown joint {name:?}; the chain's moving joints are {}",
                                names.join(", ")
                            ),
                        ));
                    };
                    joints[j] = Some(joint(j, v.get_ref(), &|| {
                        (v.span(), format!("{}.{name}", key()))
                    })?);
                }
                if let Some(j) = joints.iter().position(Option::is_none) {
                    return Err(ctx.at(
                        q.span(),
                        key(),
                        format!(
                            "missing joint `{}`: a pose gives every moving joint",
                            names[j]
                        ),
                    ));
                }
                Ok(joints.into_iter().flatten().collect())
            }
        }
    };
    for (i, q) in p.list.iter().flatten().enumerate() {
        out.push_listed(&read(q, &|| format!("{prefix}.list[{i}]"))?);
    }
    for (name, q) in p.named.iter().flat_map(|e| &e.0) {
        out.push_named(
            name.clone(),
            &read(q, &|| format!("{prefix}.named.{name}"))?,
        );
    }
    if let Some(r) = &p.random {
        random_poses(ctx, r, chain, &mut out, prefix)?;
    }
    if out.is_empty() {
        return Err(ctx.at(
            raw.span(),
            prefix,
            "expected at least one pose: give `list`, `named` or `random`, or leave out [poses] for the zero pose",
        ));
    }
    Ok(out)
}

/// Joint `j` as messages name it: its number for a DH chain, its URDF name for a frame chain.
fn joint_label(chain: &Robot, j: usize) -> String {
    match chain {
        Robot::Dh(_) => (j + 1).to_string(),
        Robot::Frames(_) => format!("{:?}", chain.joint_name(j)),
    }
}

/// `count` poses uniform within the joint limits (revolute joints without limits: ±180°).
///
/// Uses Xoshiro256++ and maps each 64-bit output to [0, 1) by its top 53 bits, so the poses
/// depend on the seed alone: not on the platform, nor on `rand`'s sampling algorithms.
fn random_poses(
    ctx: &Ctx<'_>,
    r: &Spanned<RawRandom>,
    chain: &Robot,
    out: &mut PoseSet,
    prefix: &str,
) -> Result<(), Error> {
    use rand_xoshiro::rand_core::{RngCore, SeedableRng};
    let raw = r.get_ref();
    let count = *raw.count.get_ref();
    if !(1..=MAX_RANDOM_POSES).contains(&count) {
        return Err(ctx.at(
            raw.count.span(),
            format!("{prefix}.random.count"),
            format!("expected a count from 1 to {MAX_RANDOM_POSES}, found {count}"),
        ));
    }
    // A million poses of a 6-joint arm are 48 MB; of a 1000-link chain, 8 GB.
    let values = count.saturating_mul(chain.dof() as i64);
    if values > limits::MAX_RANDOM_JOINT_VALUES {
        return Err(ctx.at(
            raw.count.span(),
            format!("{prefix}.random.count"),
            format!(
                "expected at most {} random joint values (count × joints), found {count} × {} = {values}",
                limits::MAX_RANDOM_JOINT_VALUES,
                chain.dof()
            ),
        ));
    }
    let mut ranges = Vec::with_capacity(chain.dof());
    for j in 0..chain.dof() {
        ranges.push(match (chain.joint_limits(j), chain.joint_kind(j)) {
            (Some(l), _) => l,
            (None, JointKind::Revolute) => (-std::f64::consts::PI, std::f64::consts::PI),
            (None, JointKind::Prismatic) => {
                let give = match chain {
                    Robot::Dh(_) => format!("chain.links[{j}].limits"),
                    Robot::Frames(_) => format!("chain.limits.{}", chain.joint_name(j)),
                };
                return Err(ctx.at(
                    r.span(),
                    format!("{prefix}.random"),
                    format!(
                        "joint {} is prismatic and has no limits to sample within: give {give}",
                        joint_label(chain, j)
                    ),
                ));
            }
        });
    }
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(raw.seed.unwrap_or(0));
    let unit = |x: u64| (x >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    let mut q = vec![0.0; chain.dof()];
    for _ in 0..count {
        for (qj, &(lo, hi)) in q.iter_mut().zip(&ranges) {
            *qj = lo + (hi - lo) * unit(rng.next_u64());
        }
        out.push_random(&q);
    }
    Ok(())
}

fn linear(ctx: &Ctx<'_>, raw: &Spanned<RawLinear>) -> Result<LinearParts, Error> {
    let l = raw.get_ref();
    let params = ctx.non_empty(&l.parameters, "linear.parameters", "parameter")?;
    let mut srcs: Vec<Source> = Vec::new();
    let mut tol = Vec::new();
    for (i, p) in params.iter().enumerate() {
        let p = p.get_ref();
        let name = p.name.get_ref().trim();
        let key = format!("linear.parameters[{i}].name");
        if name.is_empty() {
            return Err(ctx.at(p.name.span(), key, "expected a non-empty name"));
        }
        if srcs.iter().any(|s| s.name == name) {
            return Err(ctx.at(
                p.name.span(),
                key,
                format!("expected a unique name, found {name:?} twice"),
            ));
        }
        tol.push(ctx.tolerance(
            &p.tolerance,
            p.dimension.0,
            &format!("linear.parameters[{i}].tolerance"),
        )?);
        srcs.push(Source {
            kind: SourceKind::Parameter { index: i },
            name: name.to_string(),
            group: Group::Parameter,
            dimension: p.dimension.0,
        });
    }
    let cases = ctx.non_empty(&l.cases, "linear.cases", "case ([[linear.cases]])")?;
    let mut out: Vec<LinearCase> = Vec::new();
    for (c, case) in cases.iter().enumerate() {
        let case = case.get_ref();
        let name = case.name.get_ref().trim();
        if name.is_empty() || out.iter().any(|o| o.name == name) {
            return Err(ctx.at(
                case.name.span(),
                format!("linear.cases[{c}].name"),
                format!("expected a unique, non-empty case name, found {name:?}"),
            ));
        }
        let rows = ctx.non_empty(&case.rows, format!("linear.cases[{c}].rows"), "row")?;
        let mut data = Vec::with_capacity(rows.len() * srcs.len());
        for (r, row) in rows.iter().enumerate() {
            let key = format!("linear.cases[{c}].rows[{r}]");
            if row.get_ref().len() != srcs.len() {
                return Err(ctx.at(
                    row.span(),
                    key,
                    format!(
                        "expected {} sensitivities (one per parameter), found {}",
                        srcs.len(),
                        row.get_ref().len()
                    ),
                ));
            }
            for (i, (v, s)) in row.get_ref().iter().zip(&srcs).enumerate() {
                let parsed = ctx.to_si(v.get_ref(), Quantity::LengthPer(s.dimension));
                let per = ctx.units.symbol(s.dimension);
                let sensitivity = parsed.map_err(|e| {
                    let expected = format!(
                        "the sensitivity to {} (output length per {}), such as 1.5 or \"1.5 mm/{per}\"",
                        s.name,
                        units::dimension_name(s.dimension)
                    );
                    ctx.expected(v, format!("{key}[{i}]"), expected, format_args!(" ({e})"))
                })?;
                if sensitivity.abs() > limits::MAX_SENSITIVITY {
                    let si = match s.dimension {
                        Dimension::Length => "m/m",
                        Dimension::Angle => "m/rad",
                    };
                    let expected = format!(
                        "a sensitivity to {} of at most {:e} {si} in magnitude",
                        s.name,
                        limits::MAX_SENSITIVITY
                    );
                    let beyond = format_args!(" {}", limits::BEYOND);
                    return Err(ctx.expected(v, format!("{key}[{i}]"), expected, beyond));
                }
                data.push(sensitivity);
            }
        }
        out.push(LinearCase {
            name: name.to_string(),
            rows: DMatrix::from_row_slice(rows.len(), srcs.len(), &data),
        });
    }
    Ok((out, srcs, tol))
}

fn analysis(ctx: &Ctx<'_>, raw: Option<&RawAnalysis>) -> Result<AnalysisSettings, Error> {
    let Some(a) = raw else {
        return Ok(AnalysisSettings::default());
    };
    let distribution = match (a.distribution.map(|w| w.0), &a.k) {
        (None | Some(RawDistribution::Uniform), Some(k)) => {
            return Err(ctx.at(
                k.span(),
                "analysis.k",
                "k applies only with distribution = \"normal\"",
            ));
        }
        (None | Some(RawDistribution::Uniform), None) => Distribution::Uniform,
        (Some(RawDistribution::Normal), None) => Distribution::Normal { k: 3.0 },
        (Some(RawDistribution::Normal), Some(k)) => {
            let v = *k.get_ref();
            let (min, max) = limits::COVERAGE_FACTOR;
            if !(min..=max).contains(&v) {
                return Err(ctx.at(
                    k.span(),
                    "analysis.k",
                    format!(
                        "expected a positive coverage factor such as 3, from {min:e} to {max:e}, found {}",
                        num(v)
                    ),
                ));
            }
            Distribution::Normal { k: v }
        }
    };
    Ok(AnalysisSettings {
        measure: a.measure.map_or(Measure::Paper, |w| w.0),
        distribution,
    })
}

fn allocation(
    ctx: &Ctx<'_>,
    raw: &Spanned<RawAllocation>,
    srcs: &[Source],
    tol: &[Option<f64>],
    chain: Option<&Robot>,
) -> Result<(AllocationSpec, Vec<Option<Allocatable>>), Error> {
    let a = raw.get_ref();
    let target_position = ctx.positive(&a.target, Dimension::Length, "allocation.target")?;
    if chain.is_none() {
        let chain_only = [
            (
                a.target_orientation.as_ref().map(|q| q.span()),
                "target_orientation",
            ),
            (
                a.target_repeatability.as_ref().map(|q| q.span()),
                "target_repeatability",
            ),
            (
                a.free_joint_resolution.as_ref().map(|q| q.span()),
                "free_joint_resolution",
            ),
        ];
        for (span, key) in chain_only {
            if let Some(span) = span {
                return Err(ctx.at(
                    span,
                    format!("allocation.{key}"),
                    "applies only to a [chain] problem: a linear model has no orientation or joints",
                ));
            }
        }
    }
    let target_orientation = match &a.target_orientation {
        Some(q) => Some(ctx.positive(q, Dimension::Angle, "allocation.target_orientation")?),
        None => None,
    };
    let target_repeatability = match &a.target_repeatability {
        Some(q) => Some(ctx.positive(q, Dimension::Length, "allocation.target_repeatability")?),
        None => None,
    };
    let free_joints = a
        .free_joint_resolution
        .as_ref()
        .is_some_and(|b| *b.get_ref());

    let mut fixed = vec![false; srcs.len()];
    let source_joints = chain.map(|c| c.source_joints());
    for (i, f) in a.fixed.iter().flatten().enumerate() {
        let key = format!("allocation.fixed[{i}]");
        // A URDF joint's name fixes every toleranced source of that joint.
        if let (Some(frames), Some(joints)) = (chain.and_then(Robot::frames), &source_joints)
            && let Some(j) = frames.joint_index(f.get_ref())
        {
            for (s, owner) in joints.iter().enumerate() {
                if *owner == Some(j) && tol[s].is_some() {
                    fixed[s] = true;
                }
            }
            continue;
        }
        let Some(s) = srcs.iter().position(|s| s.name == *f.get_ref()) else {
            return Err(ctx.unknown_source(f.span(), key, f.get_ref(), srcs));
        };
        if tol[s].is_none() {
            return Err(ctx.at(
                f.span(),
                key,
                format!(
                    "{} is exact: a fixed source keeps its given tolerance, so it needs one",
                    f.get_ref()
                ),
            ));
        }
        fixed[s] = true;
    }
    let free: Vec<bool> = (0..srcs.len())
        .map(|i| tol[i].is_some() && !fixed[i] && (srcs[i].group != Group::Joint || free_joints))
        .collect();
    if !free.contains(&true) {
        return Err(ctx.at(
            raw.span(),
            "allocation",
            "no source is free to allocate: every toleranced source is fixed (or a joint resolution with free_joint_resolution = false)",
        ));
    }

    let classes: Vec<Class> = srcs.iter().map(|s| Class::of(s, chain)).collect();
    let tables = PerSource {
        ctx,
        parent: raw.span(),
        srcs,
        classes: &classes,
        free: &free,
        is_chain: chain.is_some(),
    };
    let bounds = tables.read(
        a.bounds.as_ref(),
        "allocation.bounds",
        "bounds [t_min, t_max]",
        |v, dim, key| ctx.bounds(v, dim, key),
    )?;
    let costs = tables.read(
        a.cost.as_ref(),
        "allocation.cost",
        "a cost model",
        |v, dim, key| Ok((cost(ctx, v, dim, key)?, v.span(), key.to_string())),
    )?;
    check_costs(ctx, srcs, &free, tol, &bounds, &costs)?;
    let sources = (0..srcs.len())
        .map(|i| match (free[i], bounds[i], &costs[i]) {
            (true, Some(bounds), Some((cost, _, _))) => Some(Allocatable {
                bounds,
                cost: *cost,
            }),
            _ => None,
        })
        .collect();
    Ok((
        AllocationSpec {
            measure: a.measure.map_or(Measure::WorstCase, |w| w.0),
            target_position,
            target_orientation,
            target_repeatability,
        },
        sources,
    ))
}

/// The sources a per-source table of `[allocation]` is read for: each one's class and whether
/// it is free, and the span of `[allocation]` (`parent`).
struct PerSource<'c, 'a> {
    ctx: &'c Ctx<'a>,
    parent: Range<usize>,
    srcs: &'c [Source],
    classes: &'c [Class],
    free: &'c [bool],
    is_chain: bool,
}

impl PerSource<'_, '_> {
    /// Reads every entry of `[allocation.bounds]` or `[allocation.cost]` (`section`, naming what
    /// it gives as `what`), then resolves one per source (override, class, `length` for `tool`);
    /// every free source must get one.
    fn read<T, R>(
        &self,
        raw: Option<&Spanned<RawClasses<T>>>,
        section: &str,
        what: &str,
        read: impl Fn(&Spanned<T>, Dimension, &str) -> Result<R, Error>,
    ) -> Result<Vec<Option<R>>, Error> {
        let PerSource {
            ctx,
            srcs,
            classes,
            free,
            is_chain,
            ..
        } = *self;
        let Some(raw) = raw else {
            if let Some(i) = free.iter().position(|&f| f) {
                return Err(ctx.at(
                    self.parent.clone(),
                    section,
                    format!(
                        "missing section [{section}]: free source {} needs {what}",
                        srcs[i].name
                    ),
                ));
            }
            return Ok(srcs.iter().map(|_| None).collect());
        };
        let r = raw.get_ref();
        // Check every entry, used or not, so a mistake never hides behind an override.
        for class in Class::ALL {
            if let Some(v) = r.get(class) {
                let key = format!("{section}.{}", class.key());
                if !is_chain && !matches!(class, Class::Length | Class::Angle) {
                    return Err(ctx.at(
                        v.span(),
                        key,
                        "a linear model's parameters are classed only as `length` or `angle`",
                    ));
                }
                read(v, class.dimension(), &key)?;
            }
        }
        for (name, v, key) in r.overrides() {
            let key = format!("{section}.{key}");
            let Some(i) = srcs.iter().position(|s| s.name == name) else {
                return Err(ctx.unknown_source(v.span(), key, &name, srcs));
            };
            read(v, srcs[i].dimension, &key)?;
        }
        let mut out = Vec::with_capacity(srcs.len());
        for (i, s) in srcs.iter().enumerate() {
            match r.resolve(s, classes[i]) {
                Some((v, k)) => out.push(Some(read(v, s.dimension, &format!("{section}.{k}"))?)),
                None if free[i] => {
                    let class = classes[i];
                    // A URDF joint's sources are named `joint.component`: its table is the override.
                    let frame_source = matches!(s.kind, SourceKind::Frame { .. });
                    let what = format!(
                        "{what} for {} (free source {}), or `{}`",
                        if frame_source {
                            class.what_frames()
                        } else if is_chain {
                            class.what()
                        } else {
                            units::dimension_name(class.dimension())
                        },
                        s.name,
                        if frame_source {
                            format!("joints.{}", s.name)
                        } else {
                            format!("parameters.{}", s.name)
                        }
                    );
                    return Err(ctx.missing_key(raw.span(), section, class.key(), what));
                }
                None => out.push(None),
            }
        }
        Ok(out)
    }
}

/// A cost model with coefficients for `t` in `unit`, converted to SI `t` (see `CostModel`).
fn cost(
    ctx: &Ctx<'_>,
    raw: &Spanned<RawCost>,
    dim: Dimension,
    key: &str,
) -> Result<CostModel, Error> {
    let c = raw.get_ref();
    let unit = match &c.unit {
        Some(u) => {
            let parsed: Result<Unit, QuantityError> = u.get_ref().trim().parse();
            match parsed {
                Ok(unit) if unit.dimension() == dim => unit,
                Ok(_) | Err(_) => {
                    return Err(ctx.at(
                        u.span(),
                        format!("{key}.unit"),
                        format!(
                            "expected {} unit ({}), found {:?}",
                            units::article_name(dim),
                            units::unit_list(dim),
                            u.get_ref()
                        ),
                    ));
                }
            }
        }
        None => ctx.units.unit(dim),
    };
    let name = match c.model.0 {
        RawCostModel::Reciprocal => "reciprocal",
        RawCostModel::ReciprocalPower => "reciprocal-power",
        RawCostModel::Exponential => "exponential",
        RawCostModel::MichaelSiddall => "michael-siddall",
    };
    // Which coefficients each model takes; the optional ones default to 0.
    #[derive(Clone, Copy, PartialEq)]
    enum Need {
        Unused,
        Optional,
        Required,
    }
    use Need::*;
    let (need_a, need_b, need_k, need_m) = match c.model.0 {
        RawCostModel::Reciprocal => (Optional, Required, Unused, Unused),
        RawCostModel::ReciprocalPower => (Optional, Required, Required, Unused),
        RawCostModel::Exponential => (Optional, Required, Unused, Required),
        RawCostModel::MichaelSiddall => (Required, Optional, Required, Unused),
    };
    let coef = |v: &Option<Spanned<f64>>, letter: &str, need: Need| -> Result<f64, Error> {
        let k = format!("{key}.{letter}");
        match (v, need) {
            (Some(v), Unused) => Err(ctx.at(
                v.span(),
                k,
                format!("the {name} model has no coefficient `{letter}`"),
            )),
            (None, Unused | Optional) => Ok(0.0),
            (None, Required) => Err(ctx.at(
                raw.span(),
                k,
                format!("missing key `{letter}` of the {name} model"),
            )),
            (Some(v), _) => Ok(*v.get_ref()),
        }
    };
    let a = coef(&c.a, "a", need_a)?;
    let b = coef(&c.b, "b", need_b)?;
    let k = coef(&c.k, "k", need_k)?;
    let m = coef(&c.m, "m", need_m)?;
    // The coefficient rules of every cost model (signs, exponent), on the values as written.
    let as_written = match c.model.0 {
        RawCostModel::Reciprocal => CostModel::Reciprocal { a, b },
        RawCostModel::ReciprocalPower => CostModel::ReciprocalPower { a, b, k },
        RawCostModel::Exponential => CostModel::Exponential { a, b, m },
        RawCostModel::MichaelSiddall => CostModel::MichaelSiddall { a, b, k },
    };
    if let Err(CostError::Coefficient {
        coefficient,
        value,
        rule,
    }) = as_written.check_coefficients()
    {
        let v = match coefficient {
            'a' => &c.a,
            'b' => &c.b,
            'k' => &c.k,
            _ => &c.m,
        };
        let beyond = if rule == Rule::Exponent {
            format!(" {}", limits::BEYOND)
        } else {
            String::new()
        };
        return Err(ctx.at(
            v.as_ref().map_or(raw.span(), |v| v.span()),
            format!("{key}.{coefficient}"),
            format!("expected {}, found {}{beyond}", rule.words(), num(value)),
        ));
    }
    // With t_u = t / unit: B / t_u = (B·unit) / t, e^(−M t_u) = e^(−(M/unit) t), and so on. A
    // coefficient given non-zero must stay a normal number in SI: B·unitᵏ of 1 × 0.001⁴⁰⁰ is 0.
    let u = unit.si();
    let sym = unit.symbol();
    let si = |letter: &str, given: f64, converted: f64, formula: String| -> Result<f64, Error> {
        if given == 0.0 || converted.is_normal() {
            return Ok(converted);
        }
        let what = if converted.is_finite() {
            "underflows: it is below the smallest floating-point number"
        } else {
            "overflows: it is above the largest floating-point number"
        };
        let v = match letter {
            "a" => &c.a,
            "b" => &c.b,
            _ => &c.m,
        };
        Err(ctx.at(
            v.as_ref().map_or(raw.span(), |v| v.span()),
            format!("{key}.{letter}"),
            format!(
                "the {name} model's {letter} = {} for t in {sym} is {formula} for t in SI units, which {what}",
                num(given)
            ),
        ))
    };
    // A coefficient of t_u^(−k): times unitᵏ.
    let per_power = |letter: &str, x: f64| {
        let formula = format!("{letter}·{sym}^k = {} × {u:e}^{}", num(x), num(k));
        si(letter, x, x * u.powf(k), formula)
    };
    Ok(match c.model.0 {
        RawCostModel::Reciprocal => CostModel::Reciprocal {
            a,
            b: si("b", b, b * u, format!("b·{sym} = {} × {u:e}", num(b)))?,
        },
        RawCostModel::ReciprocalPower => CostModel::ReciprocalPower {
            a,
            b: per_power("b", b)?,
            k,
        },
        RawCostModel::Exponential => CostModel::Exponential {
            a,
            b,
            m: si("m", m, m / u, format!("m/{sym} = {} / {u:e}", num(m)))?,
        },
        RawCostModel::MichaelSiddall => CostModel::MichaelSiddall {
            a: per_power("a", a)?,
            b: si("b", b, b / u, format!("b/{sym} = {} / {u:e}", num(b)))?,
            k,
        },
    })
}

/// Every free source's cost is a positive number up to [`limits::MAX_COST`] at both bounds and
/// at its given tolerance: the figures the allocation and its report compute from.
fn check_costs(
    ctx: &Ctx<'_>,
    srcs: &[Source],
    free: &[bool],
    tol: &[Option<f64>],
    bounds: &[Option<(f64, f64)>],
    costs: &[Option<(CostModel, Range<usize>, String)>],
) -> Result<(), Error> {
    for (i, s) in srcs.iter().enumerate() {
        let (true, Some((lo, hi)), Some((model, span, key))) = (free[i], bounds[i], &costs[i])
        else {
            continue;
        };
        let mut points = vec![("its lower bound t_min", lo), ("its upper bound t_max", hi)];
        if let Some(t) = tol[i] {
            points.push(("its given tolerance", t));
        }
        for (what, t) in points {
            if let Err(CostError::Range { cost, variable, .. }) = model.check_at(&[t]) {
                let subnormal = variable.is_finite() && !variable.is_normal();
                let expected = if subnormal && cost > 0.0 && cost <= limits::MAX_COST {
                    format!(
                        "its part that depends on the tolerance, {variable:e}, has fallen below the smallest normal floating-point number"
                    )
                } else {
                    format!(
                        "expected a positive number up to {:e} at both bounds and at the given tolerance",
                        limits::MAX_COST
                    )
                };
                return Err(ctx.at(
                    span.clone(),
                    key.clone(),
                    format!(
                        "the {} cost of {} is {} at {what} {}: {expected} {}",
                        model.name(),
                        s.name,
                        num(cost),
                        ctx.show(t, s.dimension),
                        limits::BEYOND
                    ),
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column_are_one_based_and_count_characters() {
        let text = "a = 1\nb = \"µm\" x\n";
        let at = |offset| {
            let l = line_col(text, offset);
            (l.line, l.column)
        };
        assert_eq!(at(0), (1, 1));
        assert_eq!(at(6), (2, 1));
        // 'x' follows a two-byte character: byte 16, character column 10.
        assert_eq!(at(text.find('x').unwrap()), (2, 10));
        // Inside a multi-byte character or past the end: no panic.
        assert_eq!(at(text.find('µ').unwrap() + 1).0, 2);
        assert_eq!(at(1000).0, 3);
    }

    #[test]
    fn numbers_in_messages_drop_float_noise() {
        assert_eq!(num(160.00000000000003), "160");
        assert_eq!(num(-0.0), "0");
        assert_eq!(num(0.0635), "0.0635");
        // Small and large numbers keep their digits instead of rounding to 0.
        assert_eq!(num(5.7e-14), "5.7e-14");
        assert_eq!(num(-1.25e300), "-1.25e300");
        assert_eq!(num(1.0 / 3.0 * 1e-6), "3.333333e-7");
        assert_eq!(num(f64::INFINITY), "inf");
        assert_eq!(num(1.265e-320), "1.265e-320");
    }
}
