//! The URDF robot file: a serial chain of revolute joints (fixed joints are merged into their
//! parent body), collision capsules/spheres/boxes as SSVs, and `<disable_collisions>`
//! allowed pairs. urdf-rs parses the model; a quick-xml pass over the same text supplies
//! line/column positions, the URDF 1.2 `acceleration` attribute and the allowed pairs.
//!
//! Geometry mapping (link-body frames, after the `<collision><origin>`):
//! `<sphere radius>` → point SSV; `<capsule radius length>` → line SSV along the local z from
//! `-length/2` to `+length/2` (URDF's `length` is the cylinder part; it must be > 0, a ball is
//! a `<sphere>`); `<box size>` → rect SSV in the plane of its two largest sizes, radius half
//! the smallest size, half extents half the other two (covers the box, rounds its rim
//! outwards). `<cylinder>` and `<mesh>` are rejected.

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use quick_xml::events::{BytesStart, Event};

use crate::files::{FileError, Location};
use crate::geometry::{LineSsv, PointSsv, RectSsv, Ssv};

use super::{AllowedPair, Joint, LinkShape, Robot, RobotError};

pub(super) fn read(path: &Path) -> Result<Robot, RobotError> {
    let text = std::fs::read_to_string(path).map_err(|source| FileError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    from_text(path, &text)
}

/// One element of the document, with its position and the `<link>`/`<joint>` it is in.
#[derive(Debug)]
struct Element {
    tag: String,
    attrs: Vec<(String, String)>,
    offset: usize,
    /// `("link" | "joint", name)` of the nearest enclosing link or joint.
    owner: Option<(String, String)>,
    /// Index among the earlier elements with the same tag and owner.
    ordinal: usize,
    depth: usize,
}

impl Element {
    fn attr(&self, name: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
}

/// Positions of everything in the text, for error messages.
struct Index<'t> {
    path: &'t Path,
    text: &'t str,
    elements: Vec<Element>,
}

impl<'t> Index<'t> {
    fn scan(path: &'t Path, text: &'t str) -> Result<Index<'t>, RobotError> {
        let mut index = Index {
            path,
            text,
            elements: Vec::new(),
        };
        let mut reader = quick_xml::Reader::from_str(text);
        // Open elements: (tag, name attribute, offset).
        let mut stack: Vec<(String, Option<String>, usize)> = Vec::new();
        let mut counts: BTreeMap<(Option<(String, String)>, String), usize> = BTreeMap::new();
        loop {
            let offset = usize::try_from(reader.buffer_position()).unwrap_or(usize::MAX);
            let event = match reader.read_event() {
                Ok(e) => e,
                Err(e) => {
                    let at = usize::try_from(reader.error_position()).unwrap_or(usize::MAX);
                    return Err(index.xml_error(at, e.to_string()));
                }
            };
            match event {
                Event::Start(ref e) | Event::Empty(ref e) => {
                    let is_empty = matches!(event, Event::Empty(_));
                    let tag = String::from_utf8_lossy(e.name().as_ref()).into_owned();
                    let attrs = index.attributes(e, offset)?;
                    if stack.is_empty() && tag != "robot" {
                        return Err(index.xml_error(
                            offset,
                            format!("the root element is <{tag}>, expected <robot>"),
                        ));
                    }
                    let owner = stack
                        .iter()
                        .rev()
                        .find(|(t, _, _)| t == "link" || t == "joint")
                        .map(|(t, n, _)| (t.clone(), n.clone().unwrap_or_default()));
                    let count = counts.entry((owner.clone(), tag.clone())).or_insert(0);
                    let name = attrs
                        .iter()
                        .find(|(k, _)| k == "name")
                        .map(|(_, v)| v.clone());
                    index.elements.push(Element {
                        tag: tag.clone(),
                        attrs,
                        offset,
                        owner,
                        ordinal: *count,
                        depth: stack.len(),
                    });
                    *count += 1;
                    if !is_empty {
                        stack.push((tag, name, offset));
                    }
                }
                Event::End(ref e) => {
                    let tag = String::from_utf8_lossy(e.name().as_ref()).into_owned();
                    match stack.pop() {
                        Some((open, _, _)) if open == tag => {}
                        Some((open, _, _)) => {
                            return Err(
                                index.xml_error(offset, format!("</{tag}> closes <{open}>"))
                            );
                        }
                        None => {
                            return Err(index.xml_error(offset, format!("unexpected </{tag}>")));
                        }
                    }
                }
                Event::Eof => break,
                _ => {}
            }
        }
        if let Some((tag, _, offset)) = stack.last() {
            return Err(index.xml_error(*offset, format!("<{tag}> is never closed")));
        }
        if index.elements.is_empty() {
            return Err(index.xml_error(0, "no <robot> element".to_string()));
        }
        Ok(index)
    }

    fn attributes(
        &self,
        e: &BytesStart<'_>,
        offset: usize,
    ) -> Result<Vec<(String, String)>, RobotError> {
        let mut attrs = Vec::new();
        for a in e.attributes() {
            let a = a.map_err(|err| self.xml_error(offset, err.to_string()))?;
            let key = String::from_utf8_lossy(a.key.as_ref()).into_owned();
            let value = a
                .unescape_value()
                .map_err(|err| self.xml_error(offset, err.to_string()))?
                .into_owned();
            attrs.push((key, value));
        }
        Ok(attrs)
    }

    fn location(&self, offset: usize) -> Location {
        let offset = offset.min(self.text.len());
        let before = self.text.get(..offset).unwrap_or(self.text);
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let column = before.get(line_start..).map_or(0, |s| s.chars().count()) + 1;
        Location { line, column }
    }

    fn xml_error(&self, offset: usize, message: String) -> RobotError {
        RobotError::Xml {
            path: self.path.to_path_buf(),
            location: Some(self.location(offset)),
            message,
        }
    }

    /// The `<tag name="name">` element (a direct child of `<robot>`).
    fn top(&self, tag: &str, name: &str) -> Option<&Element> {
        self.elements
            .iter()
            .find(|e| e.depth == 1 && e.tag == tag && e.attr("name") == Some(name))
    }

    /// The `ordinal`-th `<tag>` inside the link or joint `owner`.
    fn inside(&self, owner: (&str, &str), tag: &str, ordinal: usize) -> Option<&Element> {
        self.elements.iter().find(|e| {
            e.tag == tag
                && e.ordinal == ordinal
                && e.owner
                    .as_ref()
                    .is_some_and(|(t, n)| t == owner.0 && n == owner.1)
        })
    }

    fn at(&self, element: Option<&Element>) -> Option<Location> {
        element.map(|e| self.location(e.offset))
    }

    fn invalid(
        &self,
        element: Option<&Element>,
        field: String,
        value: impl std::fmt::Display,
        allowed: impl std::fmt::Display,
    ) -> RobotError {
        RobotError::File(FileError::Invalid {
            path: self.path.to_path_buf(),
            location: self.at(element),
            field,
            value: value.to_string(),
            allowed: allowed.to_string(),
        })
    }
}

pub(super) fn from_text(path: &Path, text: &str) -> Result<Robot, RobotError> {
    let index = Index::scan(path, text)?;
    let robot_element = index.elements.first();
    let model = urdf_rs::read_from_string(text).map_err(|e| RobotError::Urdf {
        path: path.to_path_buf(),
        location: index.at(robot_element),
        message: e.to_string(),
    })?;

    // Names.
    let mut link_of: BTreeMap<&str, &urdf_rs::Link> = BTreeMap::new();
    for link in &model.links {
        if link_of.insert(link.name.as_str(), link).is_some() {
            return Err(index.invalid(
                index.top("link", &link.name),
                format!("link[{}]", link.name),
                format!("{:?}", link.name),
                "a link name not used before",
            ));
        }
    }
    let mut joint_names = BTreeMap::new();
    for joint in &model.joints {
        let at = index.top("joint", &joint.name);
        if joint_names.insert(joint.name.as_str(), ()).is_some() {
            return Err(index.invalid(
                at,
                format!("joint[{}]", joint.name),
                format!("{:?}", joint.name),
                "a joint name not used before",
            ));
        }
        for (role, link) in [("parent", &joint.parent.link), ("child", &joint.child.link)] {
            if !link_of.contains_key(link.as_str()) {
                return Err(RobotError::MissingLink {
                    path: path.to_path_buf(),
                    location: index.at(at),
                    joint: joint.name.clone(),
                    role,
                    link: link.clone(),
                });
            }
        }
        match joint.joint_type {
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Fixed => {}
            ref other => {
                return Err(RobotError::UnsupportedJoint {
                    path: path.to_path_buf(),
                    location: index.at(at),
                    joint: joint.name.clone(),
                    joint_type: format!("{other:?}").to_ascii_lowercase(),
                });
            }
        }
    }

    // The chain: one root, each link with at most one parent and one child joint.
    let chain_error = |location: Option<Location>, detail: String| RobotError::NotSerialChain {
        path: path.to_path_buf(),
        location,
        detail,
    };
    let mut parent_joint: BTreeMap<&str, &urdf_rs::Joint> = BTreeMap::new();
    let mut child_joints: BTreeMap<&str, Vec<&urdf_rs::Joint>> = BTreeMap::new();
    for joint in &model.joints {
        if let Some(other) = parent_joint.insert(joint.child.link.as_str(), joint) {
            return Err(chain_error(
                index.at(index.top("joint", &joint.name)),
                format!(
                    "link `{}` is the child of both joint `{}` and joint `{}`",
                    joint.child.link, other.name, joint.name
                ),
            ));
        }
        child_joints
            .entry(joint.parent.link.as_str())
            .or_default()
            .push(joint);
    }
    let roots: Vec<&str> = model
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|l| !parent_joint.contains_key(l))
        .collect();
    let root = match roots.as_slice() {
        [root] => *root,
        [] => {
            return Err(chain_error(
                index.at(robot_element),
                "every link is the child of a joint: the joints form a cycle".to_string(),
            ));
        }
        [first, rest @ ..] => {
            return Err(chain_error(
                index.at(index.top("link", rest.first().copied().unwrap_or(first))),
                format!(
                    "several root links (links that no joint moves): {}",
                    roots.join(", ")
                ),
            ));
        }
    };
    let mut path_joints: Vec<&urdf_rs::Joint> = Vec::new();
    let mut current = root;
    loop {
        match child_joints.get(current).map(Vec::as_slice) {
            None | Some([]) => break,
            Some([joint]) => {
                path_joints.push(joint);
                current = joint.child.link.as_str();
                if path_joints.len() > model.joints.len() {
                    return Err(chain_error(
                        index.at(index.top("joint", &joint.name)),
                        "the joints form a cycle".to_string(),
                    ));
                }
            }
            Some(several) => {
                let names: Vec<&str> = several.iter().map(|j| j.name.as_str()).collect();
                return Err(chain_error(
                    index.at(index.top("link", current)),
                    format!(
                        "link `{current}` has {} child joints ({}): branches are not supported",
                        several.len(),
                        names.join(", ")
                    ),
                ));
            }
        }
    }
    if path_joints.len() < model.joints.len() {
        let on_path: Vec<&str> = path_joints.iter().map(|j| j.name.as_str()).collect();
        let stray = model
            .joints
            .iter()
            .find(|j| !on_path.contains(&j.name.as_str()));
        let name = stray.map_or("", |j| j.name.as_str());
        return Err(chain_error(
            index.at(index.top("joint", name)),
            format!("joint `{name}` is not on the chain from the root link `{root}` (a cycle?)"),
        ));
    }

    // Walk the chain: revolute joints become `Joint`s, fixed joints are merged.
    let mut links = vec![root.to_string()];
    let mut body_of: BTreeMap<&str, (usize, Isometry3<f64>)> = BTreeMap::new();
    body_of.insert(root, (0, Isometry3::identity()));
    let mut joints: Vec<Joint> = Vec::new();
    let mut body_from_current = Isometry3::identity();
    for joint in &path_joints {
        let at = index.top("joint", &joint.name);
        let origin = pose(
            &index,
            at,
            &format!("joint[{}].origin", joint.name),
            &joint.origin,
        )?;
        let child = joint.child.link.as_str();
        if joint.joint_type == urdf_rs::JointType::Fixed {
            body_from_current *= origin;
            body_of.insert(child, (links.len() - 1, body_from_current));
            continue;
        }
        let axis_at = index.inside(("joint", &joint.name), "axis", 0);
        let axis = joint.axis.xyz.0;
        let axis_field = format!("joint[{}].axis.xyz", joint.name);
        let axis = Vector3::new(axis[0], axis[1], axis[2]);
        if !axis.iter().all(|v| v.is_finite()) || axis.norm() < 1e-9 {
            return Err(index.invalid(
                axis_at.or(at),
                axis_field,
                format!("{} {} {}", axis.x, axis.y, axis.z),
                "a finite, non-zero direction",
            ));
        }
        let limit = index.inside(("joint", &joint.name), "limit", 0);
        let Some(limit_element) = limit else {
            return Err(RobotError::MissingLimit {
                path: path.to_path_buf(),
                location: index.at(at),
                joint: joint.name.clone(),
                what: "<limit>",
            });
        };
        for (attr, what) in [
            ("lower", "lower limit"),
            ("upper", "upper limit"),
            ("velocity", "velocity limit"),
        ] {
            if limit_element.attr(attr).is_none() {
                return Err(RobotError::MissingLimit {
                    path: path.to_path_buf(),
                    location: index.at(limit),
                    joint: joint.name.clone(),
                    what,
                });
            }
        }
        let field = |attr: &str| format!("joint[{}].limit.{attr}", joint.name);
        let l = &joint.limit;
        for (attr, v) in [
            ("lower", l.lower),
            ("upper", l.upper),
            ("velocity", l.velocity),
        ] {
            if !v.is_finite() {
                return Err(index.invalid(limit, field(attr), v, "a finite number"));
            }
        }
        if l.lower > l.upper {
            return Err(index.invalid(
                limit,
                field("upper"),
                l.upper,
                format!("at least lower = {} (rad)", l.lower),
            ));
        }
        if l.velocity <= 0.0 {
            return Err(index.invalid(limit, field("velocity"), l.velocity, "a speed > 0 (rad/s)"));
        }
        let effort = match limit_element.attr("effort") {
            None => None,
            Some(_) if l.effort.is_finite() && l.effort >= 0.0 => Some(l.effort),
            Some(_) => {
                return Err(index.invalid(
                    limit,
                    field("effort"),
                    l.effort,
                    "a finite torque >= 0 (N·m)",
                ));
            }
        };
        let acceleration = match limit_element.attr("acceleration") {
            None => None,
            Some(text) => match text.trim().parse::<f64>() {
                Ok(v) if v.is_finite() && v > 0.0 => Some(v),
                _ => {
                    return Err(index.invalid(
                        limit,
                        field("acceleration"),
                        format!("{text:?}"),
                        "a finite acceleration > 0 (rad/s²)",
                    ));
                }
            },
        };
        joints.push(Joint {
            name: joint.name.clone(),
            parent_from_joint: body_from_current * origin,
            axis: Unit::new_normalize(axis),
            lower_rad: l.lower,
            upper_rad: l.upper,
            velocity_rad_s: l.velocity,
            acceleration_rad_s2: acceleration,
            effort_nm: effort,
        });
        links.push(child.to_string());
        body_from_current = Isometry3::identity();
        body_of.insert(child, (links.len() - 1, body_from_current));
    }
    if joints.is_empty() {
        return Err(chain_error(
            index.at(robot_element),
            "the chain has no revolute joint".to_string(),
        ));
    }
    let link_n_from_flange = body_from_current;

    // Shapes, in chain order.
    let mut shapes: Vec<LinkShape> = Vec::new();
    for link_name in std::iter::once(root).chain(path_joints.iter().map(|j| j.child.link.as_str()))
    {
        let (Some(link), Some(&(body, body_from_link))) =
            (link_of.get(link_name), body_of.get(link_name))
        else {
            continue;
        };
        for (k, collision) in link.collision.iter().enumerate() {
            let at = index.inside(("link", link_name), "collision", k);
            let f = |key: &str| format!("link[{link_name}].collision[{k}].{key}");
            let link_from_shape = pose(&index, at, &f("origin"), &collision.origin)?;
            let positive = |key: &str, v: f64| -> Result<f64, RobotError> {
                if v.is_finite() && v > 0.0 {
                    Ok(v)
                } else {
                    Err(index.invalid(at, f(key), v, "a finite length > 0 (m)"))
                }
            };
            let local = match &collision.geometry {
                urdf_rs::Geometry::Sphere { radius } => Ssv::Point(PointSsv {
                    center: Point3::origin(),
                    radius: positive("geometry.sphere.radius", *radius)?,
                }),
                urdf_rs::Geometry::Capsule { radius, length } => {
                    let radius = positive("geometry.capsule.radius", *radius)?;
                    let half = positive("geometry.capsule.length", *length)? / 2.0;
                    Ssv::Line(LineSsv {
                        a: Point3::new(0.0, 0.0, -half),
                        b: Point3::new(0.0, 0.0, half),
                        radius,
                    })
                }
                urdf_rs::Geometry::Box { size } => {
                    for (c, axis) in ["x", "y", "z"].iter().enumerate() {
                        positive(&format!("geometry.box.size.{axis}"), size.0[c])?;
                    }
                    box_to_rect(size.0)
                }
                urdf_rs::Geometry::Cylinder { .. } | urdf_rs::Geometry::Mesh { .. } => {
                    let geometry = match collision.geometry {
                        urdf_rs::Geometry::Cylinder { .. } => "cylinder",
                        _ => "mesh",
                    };
                    return Err(RobotError::UnsupportedGeometry {
                        path: path.to_path_buf(),
                        location: index.at(at),
                        link: link_name.to_string(),
                        index: k,
                        geometry,
                    });
                }
            };
            let name = match &collision.name {
                Some(n) if !n.is_empty() => n.clone(),
                _ => format!("{link_name}_collision{k}"),
            };
            if shapes.iter().any(|s| s.name == name) {
                return Err(index.invalid(
                    at,
                    f("name"),
                    format!("{name:?}"),
                    "a shape name not used before",
                ));
            }
            shapes.push(LinkShape {
                name,
                link: body,
                ssv: local.transformed(&(body_from_link * link_from_shape)),
            });
        }
    }

    // Allowed pairs: <disable_collisions link1 link2 reason/> under <robot>.
    let mut allowed_pairs = Vec::new();
    for (k, e) in index
        .elements
        .iter()
        .filter(|e| e.depth == 1 && e.tag == "disable_collisions")
        .enumerate()
    {
        let f = |key: &str| format!("disable_collisions[{k}].{key}");
        let mut bodies = [0usize; 2];
        for (slot, attr) in ["link1", "link2"].iter().enumerate() {
            let name = e.attr(attr).unwrap_or("");
            let Some(&(body, _)) = body_of.get(name) else {
                let known: Vec<&str> = link_of.keys().copied().collect();
                return Err(index.invalid(
                    Some(e),
                    f(attr),
                    format!("{name:?}"),
                    format!("one of the links {}", known.join(", ")),
                ));
            };
            bodies[slot] = body;
        }
        if bodies[0] == bodies[1] {
            return Err(index.invalid(
                Some(e),
                f("link2"),
                format!("{:?}", e.attr("link2").unwrap_or("")),
                "a link on another body than link1",
            ));
        }
        let reason = e.attr("reason").unwrap_or("").trim();
        if reason.is_empty() {
            return Err(index.invalid(Some(e), f("reason"), "\"\"", "a non-empty reason"));
        }
        allowed_pairs.push(AllowedPair {
            a: links[bodies[0]].clone(),
            b: links[bodies[1]].clone(),
            reason: reason.to_string(),
        });
    }

    Ok(Robot::assemble(
        model.name,
        path.to_path_buf(),
        joints,
        links,
        shapes,
        allowed_pairs,
        link_n_from_flange,
    ))
}

/// The `<origin xyz rpy>` as an isometry (`R = Rz(yaw) Ry(pitch) Rx(roll)`).
fn pose(
    index: &Index<'_>,
    at: Option<&Element>,
    field: &str,
    pose: &urdf_rs::Pose,
) -> Result<Isometry3<f64>, RobotError> {
    let (xyz, rpy) = (pose.xyz.0, pose.rpy.0);
    for (key, v) in [("xyz", xyz), ("rpy", rpy)] {
        if !v.iter().all(|x| x.is_finite()) {
            return Err(index.invalid(
                at,
                format!("{field}.{key}"),
                format!("{} {} {}", v[0], v[1], v[2]),
                "three finite numbers",
            ));
        }
    }
    Ok(Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    ))
}

/// A box of `size` centred at the origin as a rect SSV that contains it.
fn box_to_rect(size: [f64; 3]) -> Ssv {
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| size[j].total_cmp(&size[i]));
    let unit = |i: usize| {
        let mut v = Vector3::zeros();
        v[i] = 1.0;
        v
    };
    Ssv::Rect(RectSsv {
        center: Point3::origin(),
        axes: [unit(order[0]), unit(order[1])],
        half_extents: [size[order[0]] / 2.0, size[order[1]] / 2.0],
        radius: size[order[2]] / 2.0,
    })
}
