//! `[chain] urdf = "robot.urdf"`: the chain of a problem read from a URDF file, between
//! `base_link` and `tip_link`, with the file's joint limits overridable by joint name.

use super::raw::{RawChain, num};
use super::validate::{Ctx, LimitSpans, frame_of};
use crate::error::Error;
use crate::error_model::Robot;
use crate::kinematics::frames::Motion;
use crate::units::Dimension;
use crate::urdf::{UrdfErrorKind, read_urdf};
use std::path::{Path, PathBuf};
use toml::Spanned;

/// Where the URDF file named in problem file `file` is: relative to the problem file's directory.
pub(crate) fn urdf_path(file: &str, urdf: &str) -> PathBuf {
    let given = Path::new(urdf);
    if given.is_absolute() {
        return given.to_path_buf();
    }
    match Path::new(file).parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.join(given),
        _ => given.to_path_buf(),
    }
}

/// The URDF chain of `[chain]`, and where each moving joint's limits are overridden.
pub(super) fn urdf_chain(
    ctx: &Ctx<'_>,
    raw: &Spanned<RawChain>,
    urdf: &Spanned<String>,
) -> Result<(Robot, LimitSpans), Error> {
    let c = raw.get_ref();
    if let Some(links) = &c.links {
        return Err(ctx.at(
            links.span(),
            "chain.links",
            "a URDF chain (`urdf = ...`) has no [[chain.links]]: its joints come from the file",
        ));
    }
    if c.convention.is_some() {
        return Err(ctx.at(
            urdf.span(),
            "chain.convention",
            "a URDF chain (`urdf = ...`) has no `convention`: remove it, or remove `urdf` for a DH chain",
        ));
    }
    let name = |v: &Option<Spanned<String>>, key: &str| -> Result<String, Error> {
        match v {
            Some(v) if v.get_ref().trim().is_empty() => Err(ctx.at(
                v.span(),
                format!("chain.{key}"),
                "expected the name of a link of the URDF file",
            )),
            Some(v) => Ok(v.get_ref().clone()),
            None => Err(ctx.at(
                raw.span(),
                format!("chain.{key}"),
                format!(
                    "missing required key `{key}`: the URDF link the chain {} at",
                    if key == "base_link" { "starts" } else { "ends" }
                ),
            )),
        }
    };
    let base_link = name(&c.base_link, "base_link")?;
    let tip_link = name(&c.tip_link, "tip_link")?;
    if urdf.get_ref().trim().is_empty() {
        return Err(ctx.at(
            urdf.span(),
            "chain.urdf",
            "expected the path of a URDF file, relative to this problem file",
        ));
    }
    let path = urdf_path(ctx.file, urdf.get_ref());
    let mut chain = read_urdf(&path, &base_link, &tip_link).map_err(|e| {
        // The problem file and its key first, then the URDF file, line and element.
        let what = match &*e.kind {
            UrdfErrorKind::Io(io) => format!("cannot read URDF file {}: {io}", path.display()),
            _ => format!("in URDF file {e}"),
        };
        let key = match &*e.kind {
            UrdfErrorKind::UnknownLink { name, .. } if *name == base_link => "chain.base_link",
            UrdfErrorKind::UnknownLink { name, .. } if *name == tip_link => "chain.tip_link",
            _ => "chain.urdf",
        };
        let span = match key {
            "chain.base_link" => c.base_link.as_ref().map_or(urdf.span(), |v| v.span()),
            "chain.tip_link" => c.tip_link.as_ref().map_or(urdf.span(), |v| v.span()),
            _ => urdf.span(),
        };
        ctx.at(span, key, what)
    })?;
    if let Some(b) = &c.base {
        chain.base = frame_of(ctx, b, "chain.base")?;
    }
    if let Some(t) = &c.tool {
        chain.tool = frame_of(ctx, t, "chain.tool")?;
    }
    let moving = chain.moving_joints();
    let mut spans: LimitSpans = vec![None; moving.len()];
    for (joint, pair) in c.limits.iter().flat_map(|l| &l.get_ref().0) {
        let key = format!("chain.limits.{joint}");
        let Some(k) = moving.iter().position(|&j| chain.joints[j].name == *joint) else {
            let names: Vec<&str> = moving
                .iter()
                .map(|&j| chain.joints[j].name.as_str())
                .collect();
            return Err(ctx.at(
                pair.span(),
                key,
                format!(
                    "unknown joint {joint:?}; the chain's moving joints are {}",
                    names.join(", ")
                ),
            ));
        };
        let j = moving[k];
        let dim = match chain.joints[j].motion {
            Motion::Prismatic(_) => Dimension::Length,
            _ => Dimension::Angle,
        };
        let limits = ctx.ordered(pair, dim, &key, (Ctx::quantity, ["min", "max"]))?;
        chain.joints[j].limits = Some(limits);
        spans[k] = Some((pair.span(), key));
    }
    // A URDF limit beyond the geometry limits would make every later figure meaningless.
    for &j in &moving {
        if let Some((lo, hi)) = chain.joints[j].limits {
            let dim = match chain.joints[j].motion {
                Motion::Prismatic(_) => Dimension::Length,
                _ => Dimension::Angle,
            };
            let limit = crate::limits::geometry(dim);
            if lo.abs() > limit || hi.abs() > limit {
                return Err(ctx.at(
                    urdf.span(),
                    "chain.urdf",
                    format!(
                        "joint {:?} of the URDF file has limits [{}, {}] (SI) beyond {} {}",
                        chain.joints[j].name,
                        num(lo),
                        num(hi),
                        crate::limits::geometry_text(dim),
                        crate::limits::BEYOND
                    ),
                ));
            }
        }
    }
    Ok((Robot::Frames(chain), spans))
}
