//! Reading the chain between two links of a URDF file.

use super::{UrdfError, UrdfErrorKind};
use crate::error::{Location, line_col};
use crate::kinematics::Frame;
use crate::kinematics::frames::{FrameChain, FrameJoint, Motion, rotation_from_rpy};
use nalgebra::{Quaternion, Unit, UnitQuaternion, Vector3};
use roxmltree::{Document, Node};
use std::collections::{HashMap, HashSet};
use std::path::Path;

/// Reads the chain from `base_link` down to `tip_link` of the URDF file at `path`.
///
/// The chain's base and tool are the identity: a URDF describes the links, not where the robot
/// stands or which tool it holds. Joint limits are the `<limit>`'s `lower` and `upper` for
/// revolute and prismatic joints (an omitted bound is 0 before URDF 1.2, as the specification
/// says, and unbounded from 1.2 on; a joint with an unbounded side, a continuous joint, and one
/// without `<limit>`, which the specification does not allow but which is harmless here, get
/// no limits). The axis is normalised, as ROS's tools do.
///
/// ```no_run
/// let chain = tolalloc::urdf::read_urdf("problems/urdf/ur5e.urdf", "base_link", "tool0")?;
/// assert_eq!(chain.dof(), 6);
/// # Ok::<(), tolalloc::urdf::UrdfError>(())
/// ```
pub fn read_urdf(
    path: impl AsRef<Path>,
    base_link: &str,
    tip_link: &str,
) -> Result<FrameChain, UrdfError> {
    let path = path.as_ref();
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| UrdfError {
        file: file.clone(),
        location: None,
        element: None,
        kind: Box::new(UrdfErrorKind::Io(e)),
    })?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        UrdfError {
            file: file.clone(),
            location: Some(crate::error::utf8_location(e.as_bytes(), at)),
            element: None,
            kind: Box::new(UrdfErrorKind::NotUtf8(e.as_bytes()[at])),
        }
    })?;
    if path
        .file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.ends_with(".xacro"))
    {
        return Err(UrdfError {
            kind: Box::new(UrdfErrorKind::Xacro {
                reason: "its name ends in .xacro".into(),
                file: file.clone(),
            }),
            file,
            location: None,
            element: None,
        });
    }
    parse_urdf(&text, &file, base_link, tip_link)
}

/// [`read_urdf`] on URDF text; `file` names it in errors.
pub fn parse_urdf(
    text: &str,
    file: &str,
    base_link: &str,
    tip_link: &str,
) -> Result<FrameChain, UrdfError> {
    let error = |pos: Option<Location>, element: Option<String>, kind| UrdfError {
        file: file.to_string(),
        location: pos,
        element,
        kind: Box::new(kind),
    };
    // Before parsing: an undeclared xacro prefix is also an XML error, and the xacro message is
    // the one that helps.
    for marker in ["xmlns:xacro", "<xacro:"] {
        if let Some(at) = text.find(marker) {
            let kind = UrdfErrorKind::Xacro {
                reason: format!("it uses `{marker}`"),
                file: file.to_string(),
            };
            return Err(error(Some(line_col(text, at)), None, kind));
        }
    }
    let doc = Document::parse(text).map_err(|e| {
        let at = location(e.pos());
        error(Some(at), None, UrdfErrorKind::Xml(e.to_string()))
    })?;
    let reader = Reader { file, doc: &doc };
    reader.chain(base_link, tip_link)
}

/// A position of roxmltree's as the crate's [`Location`].
fn location(p: roxmltree::TextPos) -> Location {
    Location {
        line: p.row as usize,
        column: p.col as usize,
    }
}

/// One `<joint>` as far as the tree needs it.
struct JointNode<'a, 'input> {
    node: Node<'a, 'input>,
    name: &'a str,
    parent: &'a str,
}

struct Reader<'a, 'input> {
    file: &'a str,
    doc: &'a Document<'input>,
}

/// `(major, minor)` of `<robot version>`.
type Version = (u32, u32);

impl<'a, 'input> Reader<'a, 'input> {
    /// A joint of a type the chain cannot hold, located at its `type` attribute.
    fn unsupported_joint(&self, node: Node, element: String, joint_type: &str) -> UrdfError {
        let at = node
            .attribute_node("type")
            .map_or(node.range().start, |a| a.range().start);
        self.error_at(
            at,
            Some(element),
            UrdfErrorKind::UnsupportedJoint(joint_type.into()),
        )
    }

    fn error_at(&self, pos: usize, element: Option<String>, kind: UrdfErrorKind) -> UrdfError {
        let p = self.doc.text_pos_at(pos);
        UrdfError {
            file: self.file.to_string(),
            location: Some(location(p)),
            element,
            kind: Box::new(kind),
        }
    }

    fn error(&self, node: Node, element: Option<String>, kind: UrdfErrorKind) -> UrdfError {
        self.error_at(node.range().start, element, kind)
    }

    fn chain(&self, base_link: &str, tip_link: &str) -> Result<FrameChain, UrdfError> {
        let root = self.doc.root_element();
        if root.tag_name().name() != "robot" {
            let name = root.tag_name().name().to_string();
            return Err(self.error(root, None, UrdfErrorKind::NotARobot(name)));
        }
        let version = self.version(root)?;
        let elements = |tag: &'static str| {
            root.children()
                .filter(move |n| n.is_element() && n.tag_name().name() == tag)
        };

        let mut links: HashMap<&str, Node> = HashMap::new();
        for link in elements("link") {
            let name = self.required(link, "name", || "<link>".into())?;
            if links.insert(name, link).is_some() {
                return Err(self.error(
                    link,
                    None,
                    UrdfErrorKind::Duplicate {
                        what: "link",
                        name: name.into(),
                    },
                ));
            }
        }
        let mut joints: Vec<JointNode> = Vec::new();
        let mut joint_names = HashSet::new();
        // The joint above each link: the tree, read upwards.
        let mut parent_joint: HashMap<&str, usize> = HashMap::new();
        for node in elements("joint") {
            let name = self.required(node, "name", || "<joint>".into())?;
            let element = || format!("joint \"{name}\"");
            if !joint_names.insert(name) {
                return Err(self.error(
                    node,
                    None,
                    UrdfErrorKind::Duplicate {
                        what: "joint",
                        name: name.into(),
                    },
                ));
            }
            let joint_type = self.required(node, "type", element)?;
            if !matches!(
                joint_type,
                "revolute" | "continuous" | "prismatic" | "fixed" | "floating" | "planar"
            ) {
                return Err(self.unsupported_joint(node, element(), joint_type));
            }
            let parent = self.link_ref(node, "parent", name, &links)?;
            let child = self.link_ref(node, "child", name, &links)?;
            if let Some(&other) = parent_joint.get(child) {
                return Err(self.error(
                    node,
                    Some(element()),
                    UrdfErrorKind::NotATree {
                        link: child.into(),
                        first: joints[other].name.into(),
                        second: name.into(),
                    },
                ));
            }
            parent_joint.insert(child, joints.len());
            joints.push(JointNode { node, name, parent });
        }

        for wanted in [base_link, tip_link] {
            if !links.contains_key(wanted) {
                let mut known: Vec<String> = elements("link")
                    .filter_map(|l| l.attribute("name"))
                    .take(12)
                    .map(String::from)
                    .collect();
                if links.len() > known.len() {
                    known.push("…".into());
                }
                return Err(UrdfError {
                    file: self.file.to_string(),
                    location: None,
                    element: None,
                    kind: Box::new(UrdfErrorKind::UnknownLink {
                        name: wanted.into(),
                        known,
                    }),
                });
            }
        }
        if base_link == tip_link {
            return Err(UrdfError {
                file: self.file.to_string(),
                location: None,
                element: None,
                kind: Box::new(UrdfErrorKind::EmptyChain(base_link.into())),
            });
        }

        let path = self.path(base_link, tip_link, &joints, &parent_joint)?;
        let joints = path
            .into_iter()
            .map(|j| self.joint(&joints[j], version))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(FrameChain::new(base_link, joints))
    }

    fn version(&self, root: Node) -> Result<Version, UrdfError> {
        let Some(attr) = root.attribute_node("version") else {
            return Ok((1, 0));
        };
        let v = attr.value().trim();
        let parsed = v
            .split_once('.')
            .and_then(|(a, b)| Some((a.parse::<u32>().ok()?, b.parse::<u32>().ok()?)));
        match parsed {
            Some((1, minor)) if minor <= 2 => Ok((1, minor)),
            _ => Err(self.error_at(
                attr.range().start,
                Some("<robot>".into()),
                UrdfErrorKind::Version(v.into()),
            )),
        }
    }

    /// The value of a required attribute.
    fn required(
        &self,
        node: Node<'a, 'input>,
        attr: &str,
        element: impl Fn() -> String,
    ) -> Result<&'a str, UrdfError> {
        node.attribute(attr).ok_or_else(|| {
            self.error(
                node,
                Some(element()),
                UrdfErrorKind::Missing(format!("the {attr} attribute")),
            )
        })
    }

    /// `<parent link>` or `<child link>` of a joint, checked against the defined links.
    fn link_ref(
        &self,
        joint: Node<'a, 'input>,
        tag: &str,
        name: &str,
        links: &HashMap<&str, Node>,
    ) -> Result<&'a str, UrdfError> {
        let element = || format!("joint \"{name}\"");
        let Some(node) = child(joint, tag) else {
            return Err(self.error(
                joint,
                Some(element()),
                UrdfErrorKind::Missing(format!("<{tag} link=\"…\"/>")),
            ));
        };
        let link = self.required(node, "link", || format!("joint \"{name}\": <{tag}>"))?;
        if !links.contains_key(link) {
            return Err(self.error(
                node,
                Some(format!("joint \"{name}\": <{tag} link=\"{link}\">")),
                UrdfErrorKind::UnknownLink {
                    name: link.into(),
                    known: Vec::new(),
                },
            ));
        }
        Ok(link)
    }

    /// Indices of the joints from `base` down to `tip`.
    fn path(
        &self,
        base: &str,
        tip: &str,
        joints: &[JointNode],
        parent_joint: &HashMap<&str, usize>,
    ) -> Result<Vec<usize>, UrdfError> {
        // The joints from `from` up to the root, and the root link.
        let up_to_root = |from: &str| -> Result<(Vec<usize>, String), UrdfError> {
            let mut path = Vec::new();
            let mut seen = HashSet::new();
            let mut link = from;
            while let Some(&j) = parent_joint.get(link) {
                if !seen.insert(j) {
                    return Err(self.error(
                        joints[j].node,
                        None,
                        UrdfErrorKind::Cycle(from.into()),
                    ));
                }
                path.push(j);
                link = joints[j].parent;
            }
            Ok((path, link.to_string()))
        };
        let (from_tip, root) = up_to_root(tip)?;
        if let Some(k) = from_tip.iter().position(|&j| joints[j].parent == base) {
            let mut path = from_tip[..=k].to_vec();
            path.reverse();
            return Ok(path);
        }
        let (from_base, _) = up_to_root(base)?;
        let message = if from_base.iter().any(|&j| joints[j].parent == tip) {
            format!("tip_link \"{tip}\" is above base_link \"{base}\", not below it: swap them")
        } else {
            format!(
                "tip_link \"{tip}\" is not below base_link \"{base}\": going up from \"{tip}\" \
                 leads to the root link \"{root}\" without passing \"{base}\""
            )
        };
        Err(UrdfError {
            file: self.file.to_string(),
            location: None,
            element: None,
            kind: Box::new(UrdfErrorKind::NoPath(message)),
        })
    }

    fn joint(&self, j: &JointNode<'a, 'input>, version: Version) -> Result<FrameJoint, UrdfError> {
        let node = j.node;
        let name = j.name;
        let element = || format!("joint \"{name}\"");
        let joint_type = node.attribute("type").unwrap_or_default();
        if let Some(mimic) = child(node, "mimic") {
            let of = mimic.attribute("joint").unwrap_or("?");
            return Err(self.error(mimic, Some(element()), UrdfErrorKind::Mimic(of.into())));
        }
        let origin = match child(node, "origin") {
            Some(o) => self.origin(o, name, version)?,
            None => Frame::identity(),
        };
        let axis = || -> Result<Unit<Vector3<f64>>, UrdfError> {
            let Some(a) = child(node, "axis") else {
                return Ok(Vector3::x_axis());
            };
            let xyz = self.numbers::<3>(a, "xyz", name)?.ok_or_else(|| {
                self.error(
                    a,
                    Some(format!("joint \"{name}\": <axis>")),
                    UrdfErrorKind::Missing("the xyz attribute".into()),
                )
            })?;
            let v = Vector3::from(xyz);
            // The axis is normalised, so only an exact zero lacks a direction; anything this
            // small is a typo rather than a direction.
            if v.norm() < 1e-12 {
                return Err(self.error(
                    a,
                    Some(describe(
                        name,
                        "axis",
                        "xyz",
                        a.attribute("xyz").unwrap_or_default(),
                    )),
                    UrdfErrorKind::ZeroAxis,
                ));
            }
            Ok(Unit::new_normalize(v))
        };
        let motion = match joint_type {
            "revolute" | "continuous" => Motion::Revolute(axis()?),
            "prismatic" => Motion::Prismatic(axis()?),
            "fixed" => Motion::Fixed,
            other => {
                return Err(self.unsupported_joint(node, element(), other));
            }
        };
        let limits = match joint_type {
            "revolute" | "prismatic" => self.limits(node, name, version)?,
            _ => None,
        };
        Ok(FrameJoint {
            name: name.into(),
            child: child(node, "child")
                .and_then(|c| c.attribute("link"))
                .unwrap_or_default()
                .into(),
            origin,
            motion,
            limits,
        })
    }

    fn origin(&self, o: Node, joint: &str, version: Version) -> Result<Frame, UrdfError> {
        let xyz = self.numbers::<3>(o, "xyz", joint)?.unwrap_or_default();
        let rpy = self.numbers::<3>(o, "rpy", joint)?;
        let r = match o.attribute_node("quat_xyzw") {
            None => rotation_from_rpy(&Vector3::from(rpy.unwrap_or_default())),
            Some(attr) => {
                let element = Some(describe(joint, "origin", "quat_xyzw", attr.value()));
                if version < (1, 1) {
                    return Err(self.error_at(
                        attr.range().start,
                        element,
                        UrdfErrorKind::Orientation(
                            "quat_xyzw needs <robot version=\"1.1\"> or later; ROS ignores it in \
                             older files, so say which is meant"
                                .into(),
                        ),
                    ));
                }
                if rpy.is_some() {
                    return Err(self.error_at(
                        attr.range().start,
                        element,
                        UrdfErrorKind::Orientation("both rpy and quat_xyzw are given".into()),
                    ));
                }
                let [x, y, z, w] = self
                    .numbers::<4>(o, "quat_xyzw", joint)?
                    .unwrap_or_default();
                let quaternion = Quaternion::new(w, x, y, z);
                if quaternion.norm() < 1e-12 {
                    return Err(self.error_at(
                        attr.range().start,
                        element,
                        UrdfErrorKind::Orientation("the quaternion is zero".into()),
                    ));
                }
                *UnitQuaternion::from_quaternion(quaternion)
                    .to_rotation_matrix()
                    .matrix()
            }
        };
        Ok(Frame {
            r,
            p: Vector3::from(xyz),
        })
    }

    fn limits(
        &self,
        joint: Node,
        name: &str,
        version: Version,
    ) -> Result<Option<(f64, f64)>, UrdfError> {
        let Some(limit) = child(joint, "limit") else {
            return Ok(None);
        };
        // URDF 1.0 and 1.1 default an omitted bound to 0; 1.2 leaves it unbounded.
        let omitted = |sign: f64| {
            if version < (1, 2) {
                0.0
            } else {
                sign * f64::INFINITY
            }
        };
        let lower = self
            .numbers::<1>(limit, "lower", name)?
            .map_or(omitted(-1.0), |[v]| v);
        let upper = self
            .numbers::<1>(limit, "upper", name)?
            .map_or(omitted(1.0), |[v]| v);
        if lower > upper {
            return Err(self.error(
                limit,
                Some(format!("joint \"{name}\": <limit>")),
                UrdfErrorKind::Limits { lower, upper },
            ));
        }
        Ok((lower.is_finite() && upper.is_finite()).then_some((lower, upper)))
    }

    /// `N` finite numbers from attribute `attr` of `node`, or `None` if it is absent.
    fn numbers<const N: usize>(
        &self,
        node: Node,
        attr: &str,
        joint: &str,
    ) -> Result<Option<[f64; N]>, UrdfError> {
        let Some(a) = node.attribute_node(attr) else {
            return Ok(None);
        };
        let text = a.value();
        let element = || Some(describe(joint, node.tag_name().name(), attr, text));
        let at = a.range().start;
        let bad_count = || {
            self.error_at(
                at,
                element(),
                UrdfErrorKind::BadNumber {
                    expected: count_name(N),
                    found: text.into(),
                },
            )
        };
        let mut out = [0.0; N];
        let mut tokens = text.split_whitespace();
        for slot in out.iter_mut() {
            let token = tokens.next();
            let Some(v) = token.and_then(|t| t.parse::<f64>().ok()) else {
                return Err(bad_count());
            };
            if !v.is_finite() {
                return Err(self.error_at(
                    at,
                    element(),
                    UrdfErrorKind::NonFinite(token.unwrap_or_default().into()),
                ));
            }
            *slot = v;
        }
        if tokens.next().is_some() {
            return Err(bad_count());
        }
        Ok(Some(out))
    }
}

fn count_name(n: usize) -> &'static str {
    match n {
        1 => "a number",
        3 => "three numbers",
        4 => "four numbers",
        _ => "numbers",
    }
}

/// `joint "elbow": <origin xyz="1 2">`.
fn describe(joint: &str, tag: &str, attr: &str, value: &str) -> String {
    format!("joint \"{joint}\": <{tag} {attr}=\"{value}\">")
}

/// The first child element called `tag`.
fn child<'a, 'input>(node: Node<'a, 'input>, tag: &str) -> Option<Node<'a, 'input>> {
    node.children()
        .find(|n| n.is_element() && n.tag_name().name() == tag)
}
