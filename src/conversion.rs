//! A problem file's robot in the other model: a DH problem written as a URDF file and a problem
//! file that refers to it, or a URDF problem written as a modified or standard DH problem.
//!
//! The kinematics are converted by [`crate::kinematics::convert`] (which checks itself), and the
//! files written are read back and checked again: the forward kinematics of the problem read
//! from the new files and of the original agree at [`CHECK_POSES`] pseudo-random poses within
//! the joint limits to 1e-9 of the reach (and 1e-9 rad), or the conversion fails and says at
//! which pose. Everything but `[chain]` is kept; per-source names are renamed where the models
//! share the source (joint offsets, resolutions, the tool) and dropped with a note where they
//! do not (a DH `a2` has no one URDF counterpart), and poses by joint name become lists. The
//! calibrated sources of a `[calibration]` are renamed the same way; `theta` (the zero offsets),
//! `static` and `tool` name the same kind of sources in both models.

use crate::error::Error;
use crate::error_model::Robot;
use crate::kinematics::convert::{dh_to_frames, frames_to_dh};
use crate::kinematics::frames::{FrameChain, rpy_from_rotation};
use crate::kinematics::{Chain, Convention, Frame, JointKind};
use crate::problem::Problem;
use crate::urdf::to_urdf;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use toml::{Table, Value};

/// Poses the written files are checked at.
pub const CHECK_POSES: usize = 1000;

/// What to convert to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// A URDF file and a problem file that refers to it.
    Urdf,
    /// A DH problem in this convention.
    Dh(Convention),
}

/// The files of a conversion, and what the reader should know about it.
#[derive(Clone, Debug)]
pub struct Converted {
    /// `(file name, text)`, the problem file first.
    pub files: Vec<(String, String)>,
    /// Per-source settings that were renamed or dropped, and what the base and tool hold.
    pub notes: Vec<String>,
    /// The largest tool position difference (m) and orientation difference (rad) found by the
    /// check of the written files.
    pub check: (f64, f64),
    /// The poses checked.
    pub poses: usize,
}

fn conversion_error(problem: &Problem, message: String) -> Error {
    problem.input_error("chain", message)
}

fn frame_table(f: &Frame) -> Value {
    let rpy = rpy_from_rotation(&f.r);
    let mut t = Table::new();
    let m = |x: f64| Value::String(format!("{x} m"));
    let r = |x: f64| Value::String(format!("{x} rad"));
    t.insert(
        "xyz".into(),
        Value::Array(vec![m(f.p.x), m(f.p.y), m(f.p.z)]),
    );
    t.insert(
        "rpy".into(),
        Value::Array(vec![r(rpy.x), r(rpy.y), r(rpy.z)]),
    );
    Value::Table(t)
}

fn limit_pair(lo: f64, hi: f64, kind: JointKind) -> Value {
    let unit = match kind {
        JointKind::Revolute => "rad",
        JointKind::Prismatic => "m",
    };
    Value::Array(vec![
        Value::String(format!("{lo} {unit}")),
        Value::String(format!("{hi} {unit}")),
    ])
}

/// Converts `problem`, read from `text` (its file's text), to `target`; files are named after
/// `stem`.
///
/// # Errors
/// An input error of the problem's `[chain]` when the chain cannot be converted (DH cannot hold
/// nearly parallel axes; the message names the joints) or when the written files disagree with
/// the original.
pub fn convert(
    problem: &Problem,
    text: &str,
    target: Target,
    stem: &str,
) -> Result<Converted, Error> {
    let robot = (problem.robot()).ok_or_else(|| {
        problem.input_error("linear", "a linear model has no kinematic chain to convert")
    })?;
    let mut doc: Table = toml::from_str(text)
        .map_err(|e| conversion_error(problem, format!("the file's text does not parse: {e}")))?;
    let mut notes = Vec::new();
    let (chain_table, files, renames) = match (robot, target) {
        (Robot::Dh(chain), Target::Urdf) => {
            let (table, urdf) = dh_to_urdf(problem, chain, stem)?;
            (
                table,
                vec![(format!("{stem}.urdf"), urdf)],
                dh_to_frame_names(chain),
            )
        }
        (Robot::Frames(chain), Target::Dh(convention)) => {
            let (table, names) = frames_to_dh_table(problem, chain, convention)?;
            notes.push(
                "the DH base and tool transforms hold what DH cannot: the tool sources tool_x, tool_y, tool_z are now the DH tool's offset".into(),
            );
            (table, Vec::new(), names)
        }
        (Robot::Dh(chain), Target::Dh(convention)) => {
            let frames = dh_to_frames(chain)
                .map_err(|e| conversion_error(problem, format!("cannot convert: {e}")))?;
            let (table, _) = frames_to_dh_table(problem, &frames, convention)?;
            // Both conventions name joint k's offset theta{k} (d{k} if prismatic) and its
            // resolution q{k}.
            let names = crate::error_model::sources(chain)
                .into_iter()
                .filter(|s| {
                    s.name.starts_with("theta")
                        || s.name.starts_with("q")
                        || s.name.starts_with("tool")
                })
                .map(|s| (s.name.clone(), s.name))
                .collect();
            (table, Vec::new(), names)
        }
        (Robot::Frames(_), Target::Urdf) => {
            return Err(Error::argument(
                "--to",
                "the problem's chain is a URDF chain already: convert it --to modified or --to standard",
            ));
        }
    };
    doc.insert("chain".into(), Value::Table(chain_table));
    rename_sources(&mut doc, &renames, &mut notes);
    rename_calibrated(problem, &mut doc, robot, target, &renames, &mut notes)?;
    if let Robot::Frames(_) = robot {
        poses_as_lists(&mut doc, robot);
    }
    let header = format!(
        "# Converted by `tolalloc convert --to {}` from {}; checked against it at {CHECK_POSES} poses.\n",
        match target {
            Target::Urdf => "urdf".to_string(),
            Target::Dh(c) => format!("{c:?}").to_lowercase(),
        },
        problem.file()
    );
    let problem_text = header
        + &toml::to_string(&doc)
            .map_err(|e| conversion_error(problem, format!("cannot write the problem: {e}")))?;
    let problem_name = match target {
        Target::Urdf => format!("{stem}_urdf.toml"),
        Target::Dh(c) => format!("{stem}_{}.toml", format!("{c:?}").to_lowercase()),
    };
    let mut all = vec![(problem_name, problem_text)];
    all.extend(files);
    let (check, poses) = check_files(problem, &all)?;
    Ok(Converted {
        files: all,
        notes,
        check,
        poses,
    })
}

/// The DH chain as URDF text (base and tool left to the problem file) and the `[chain]` table
/// that refers to it.
fn dh_to_urdf(problem: &Problem, chain: &Chain, stem: &str) -> Result<(Table, String), Error> {
    let mut frames = dh_to_frames(chain)
        .map_err(|e| conversion_error(problem, format!("cannot convert: {e}")))?;
    let (base, tool) = (frames.base, frames.tool);
    frames.base = Frame::identity();
    frames.tool = Frame::identity();
    let urdf = to_urdf(&frames, problem.name());
    let mut t = Table::new();
    t.insert("urdf".into(), Value::String(format!("{stem}.urdf")));
    t.insert("base_link".into(), Value::String(urdf.base_link.clone()));
    t.insert("tip_link".into(), Value::String(urdf.tip_link.clone()));
    if base != Frame::identity() {
        t.insert("base".into(), frame_table(&base));
    }
    if tool != Frame::identity() {
        t.insert("tool".into(), frame_table(&tool));
    }
    Ok((t, urdf.text))
}

/// The DH names of the sources a DH chain shares with its URDF conversion, and their URDF names.
fn dh_to_frame_names(chain: &Chain) -> Vec<(String, String)> {
    let sources = crate::error_model::sources(chain);
    let mut out = Vec::new();
    for (k, link) in chain.links.iter().enumerate() {
        let offset = 4 * k
            + match link.joint {
                JointKind::Revolute => 3,
                JointKind::Prismatic => 2,
            };
        out.push((
            sources[offset].name.clone(),
            format!("joint{}.offset", k + 1),
        ));
        out.push((format!("q{}", k + 1), format!("joint{}.resolution", k + 1)));
    }
    for t in crate::error_model::TOOL_SOURCES {
        out.push((t.to_string(), t.to_string()));
    }
    out
}

/// The `[chain]` table of a frame chain as DH, and the names of the shared sources.
fn frames_to_dh_table(
    problem: &Problem,
    chain: &FrameChain,
    convention: Convention,
) -> Result<(Table, Vec<(String, String)>), Error> {
    let dh = frames_to_dh(chain, convention).map_err(|e| {
        conversion_error(
            problem,
            format!(
                "cannot write the chain as {} DH: {e}",
                format!("{convention:?}").to_lowercase()
            ),
        )
    })?;
    let mut t = Table::new();
    t.insert(
        "convention".into(),
        Value::String(format!("{convention:?}").to_lowercase()),
    );
    if dh.chain.base != Frame::identity() {
        t.insert("base".into(), frame_table(&dh.chain.base));
    }
    if dh.chain.tool != Frame::identity() {
        t.insert("tool".into(), frame_table(&dh.chain.tool));
    }
    let mut links = Vec::new();
    let mut names = Vec::new();
    let dh_sources = crate::error_model::sources(&dh.chain);
    for (k, link) in dh.chain.links.iter().enumerate() {
        let mut l = Table::new();
        let rad = |x: f64| Value::String(format!("{x} rad"));
        let m = |x: f64| Value::String(format!("{x} m"));
        l.insert("alpha".into(), rad(link.alpha));
        l.insert("a".into(), m(link.a));
        l.insert("d".into(), m(link.d));
        l.insert("theta".into(), rad(link.theta));
        if link.joint == JointKind::Prismatic {
            l.insert("joint".into(), Value::String("prismatic".into()));
        }
        if let Some((lo, hi)) = link.limits {
            l.insert("limits".into(), limit_pair(lo, hi, link.joint));
        }
        links.push(Value::Table(l));
        let offset = 4 * k
            + match link.joint {
                JointKind::Revolute => 3,
                JointKind::Prismatic => 2,
            };
        names.push((
            format!("{}.offset", dh.joints[k]),
            dh_sources[offset].name.clone(),
        ));
        names.push((
            format!("{}.resolution", dh.joints[k]),
            format!("q{}", k + 1),
        ));
    }
    for tool in crate::error_model::TOOL_SOURCES {
        names.push((tool.to_string(), tool.to_string()));
    }
    t.insert("links".into(), Value::Array(links));
    Ok((t, names))
}

/// Renames per-source entries (`parameters`, per-joint tables, `fixed`) from the old model's
/// names to the new one's, dropping, with a note, those the new model does not share.
fn rename_sources(doc: &mut Table, renames: &[(String, String)], notes: &mut Vec<String>) {
    let rename = |name: &str| {
        renames
            .iter()
            .find(|(from, _)| from == name)
            .map(|(_, to)| to.clone())
    };
    let mut dropped: Vec<String> = Vec::new();
    let mut sections: Vec<Vec<&str>> = vec![vec!["tolerances"]];
    sections.push(vec!["allocation", "bounds"]);
    sections.push(vec!["allocation", "cost"]);
    for path in sections {
        let mut node: Option<&mut Table> = Some(doc);
        for key in &path {
            node = node
                .and_then(|t| t.get_mut(*key))
                .and_then(Value::as_table_mut);
        }
        let Some(section) = node else { continue };
        let mut parameters = Table::new();
        if let Some(Value::Table(old)) = section.remove("parameters") {
            for (name, v) in old {
                match rename(&name) {
                    Some(to) => {
                        parameters.insert(to, v);
                    }
                    None => dropped.push(format!("{}.parameters.{name}", path.join("."))),
                }
            }
        }
        if let Some(Value::Table(joints)) = section.remove("joints") {
            for (joint, table) in joints {
                for (component, v) in table.as_table().cloned().unwrap_or_default() {
                    let name = format!("{joint}.{component}");
                    match rename(&name) {
                        Some(to) => {
                            parameters.insert(to, v);
                        }
                        None => {
                            dropped.push(format!("{}.joints.{joint}.{component}", path.join(".")))
                        }
                    }
                }
            }
        }
        if !parameters.is_empty() {
            section.insert("parameters".into(), Value::Table(parameters));
        }
    }
    if let Some(Value::Array(fixed)) = doc
        .get_mut("allocation")
        .and_then(Value::as_table_mut)
        .and_then(|a| a.get_mut("fixed"))
    {
        let mut kept = Vec::new();
        for v in fixed.drain(..) {
            let name = v.as_str().unwrap_or_default().to_string();
            match rename(&name) {
                Some(to) => kept.push(Value::String(to)),
                None => dropped.push(format!("allocation.fixed: {name}")),
            }
        }
        *fixed = kept;
    }
    if !dropped.is_empty() {
        notes.push(format!(
            "settings of sources the other model does not have were dropped (the class settings `length`, `angle`, ... apply to them instead): {}",
            dropped.join(", ")
        ));
    }
}

/// Renames the names of `[calibration] sources` into the new model's: source names as the
/// per-source settings are renamed, a frame chain's `joints.<joint>.<component>` as its source
/// `<joint>.<component>`; groups the new model has are kept (`static`, `theta` and `tool` in
/// both, a frame chain's `offset` becomes `theta`). Groups and names the new model does not share
/// are dropped with a note, and a list left empty is an error: the calibration would identify
/// nothing.
fn rename_calibrated(
    problem: &Problem,
    doc: &mut Table,
    robot: &Robot,
    target: Target,
    renames: &[(String, String)],
    notes: &mut Vec<String>,
) -> Result<(), Error> {
    let Some(sources) = doc
        .get_mut("calibration")
        .and_then(Value::as_table_mut)
        .and_then(|c| c.get_mut("sources"))
    else {
        return Ok(());
    };
    let groups: &[&str] = match target {
        Target::Urdf => &[
            "static",
            "theta",
            "tool",
            "translation",
            "rotation",
            "offset",
        ],
        Target::Dh(_) => &["static", "theta", "tool", "d", "a", "alpha"],
    };
    let frames = matches!(robot, Robot::Frames(_));
    let mut dropped = Vec::new();
    let mut whole_model = false;
    match sources {
        Value::String(s) => whole_model = *s == "static",
        Value::Array(items) => {
            let mut kept = Vec::new();
            for item in items.drain(..) {
                let Some(name) = item.as_str() else {
                    kept.push(item);
                    continue;
                };
                whole_model |= name == "static";
                let source = if frames {
                    name.strip_prefix("joints.").unwrap_or(name)
                } else {
                    name
                };
                let to = if frames && name == "offset" && target != Target::Urdf {
                    Some("theta".to_string())
                } else if groups.contains(&name) {
                    Some(name.to_string())
                } else {
                    renames
                        .iter()
                        .find(|(from, _)| from == source)
                        .map(|(_, to)| to.clone())
                };
                match to {
                    Some(to) => kept.push(Value::String(to)),
                    None => dropped.push(name.to_string()),
                }
            }
            if kept.is_empty() {
                return Err(conversion_error(
                    problem,
                    format!(
                        "none of the calibrated sources ({}) has a counterpart in the other model; name its sources in [calibration] sources after converting",
                        dropped.join(", ")
                    ),
                ));
            }
            *items = kept;
        }
        _ => {}
    }
    if whole_model {
        notes.push(
            "calibration.sources: static now means every static source of the converted model, which are other sources than the original's".into(),
        );
    }
    if !dropped.is_empty() {
        notes.push(format!(
            "calibrated sources and groups the other model does not have were dropped from calibration.sources: {}",
            dropped.join(", ")
        ));
    }
    Ok(())
}

/// Poses written as tables by joint name become lists in chain order (a DH chain's joints have
/// no names).
fn poses_as_lists(doc: &mut Table, robot: &Robot) {
    let names: Vec<String> = (0..robot.dof()).map(|k| robot.joint_name(k)).collect();
    let as_list = |v: &mut Value| {
        if let Value::Table(t) = v {
            let list = names
                .iter()
                .map(|n| t.get(n).cloned().unwrap_or(Value::Integer(0)))
                .collect();
            *v = Value::Array(list);
        }
    };
    // The work poses and the calibration poses.
    for path in [&["poses"][..], &["calibration", "poses"][..]] {
        let mut node = Some(&mut *doc);
        for key in path {
            node = node
                .and_then(|t| t.get_mut(*key))
                .and_then(Value::as_table_mut);
        }
        let Some(poses) = node else { continue };
        if let Some(Value::Array(list)) = poses.get_mut("list") {
            list.iter_mut().for_each(as_list);
        }
        if let Some(Value::Table(named)) = poses.get_mut("named") {
            named.iter_mut().for_each(|(_, v)| as_list(v));
        }
    }
}

/// Reads the written files back (in a scratch folder) and compares their robot with the
/// original's at [`CHECK_POSES`] poses within the limits.
fn check_files(
    problem: &Problem,
    files: &[(String, String)],
) -> Result<((f64, f64), usize), Error> {
    let dir = tempfile::tempdir().map_err(|reason| Error::Io {
        path: std::env::temp_dir(),
        reason,
    })?;
    for (name, text) in files {
        std::fs::write(dir.path().join(name), text).map_err(|reason| Error::Io {
            path: dir.path().join(name),
            reason,
        })?;
    }
    let written = Problem::from_path(dir.path().join(&files[0].0)).map_err(|e| {
        conversion_error(
            problem,
            format!("the converted problem does not read back: {e}"),
        )
    })?;
    let (a, b) = (
        problem.robot().expect("a chain"),
        written.robot().expect("a chain"),
    );
    let reach = crate::workspace::ChainModel::reach(a).max(f64::MIN_POSITIVE);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(20_240_611);
    let mut worst = (0.0f64, 0.0f64);
    for _ in 0..CHECK_POSES {
        let q: Vec<f64> = (0..a.dof())
            .map(|k| {
                let (lo, hi) = a.joint_limits(k).unwrap_or(match a.joint_kind(k) {
                    JointKind::Revolute => (-std::f64::consts::PI, std::f64::consts::PI),
                    JointKind::Prismatic => (-1.0, 1.0),
                });
                lo + (hi - lo) * rng.random::<f64>()
            })
            .collect();
        let (ta, tb) = (a.fk(&q), b.fk(&q));
        let (dp, dr) = ((ta.p - tb.p).norm(), ta.rotation_error(&tb).norm());
        worst = (worst.0.max(dp), worst.1.max(dr));
        if !(dp <= 1e-9 * reach && dr <= 1e-9) {
            return Err(conversion_error(
                problem,
                format!(
                    "the converted files disagree with the original at joint values {q:?} (SI): tool position off by {dp:.3e} m, orientation by {dr:.3e} rad (allowed {:.3e} m and 1e-9 rad)",
                    1e-9 * reach
                ),
            ));
        }
    }
    Ok((worst, CHECK_POSES))
}
