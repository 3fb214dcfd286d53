//! The URDF robot file: a kinematic tree whose revolute joints form one serial chain (fixed
//! joints are merged into their parent body; fixed branches become named frames), collision
//! capsules/spheres/boxes as SSVs, `<mesh>` collisions handed to `robot::mesh`, and
//! `<disable_collisions>` allowed pairs. urdf-rs parses the model; a quick-xml pass over the same text supplies
//! line/column positions, the URDF 1.2 `acceleration` attribute and the allowed pairs.
//!
//! Geometry mapping (link-body frames, after the `<collision><origin>`):
//! `<sphere radius>` → point SSV; `<capsule radius length>` → line SSV along the local z from
//! `-length/2` to `+length/2` (URDF's `length` is the cylinder part; it must be > 0, a ball is
//! a `<sphere>`); `<box size>` → rect SSV in the plane of its two largest sizes, radius half
//! the smallest size, half extents half the other two (covers the box, rounds its rim
//! outwards); `<mesh filename scale>` → a [`super::mesh::LinkMesh`] in the body frame.
//! `<cylinder>` is rejected.

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use quick_xml::events::{BytesStart, Event};

use crate::files::{FileError, Location};
use crate::geometry::{LineSsv, PointSsv, RectSsv, Ssv};
use crate::human::Num;

use super::mesh::{MeshSources, PendingMesh};
use super::{AllowedPair, Frame, Joint, LinkShape, Robot, RobotError};

pub(super) fn read(path: &Path, sources: &MeshSources) -> Result<Robot, RobotError> {
    let text = crate::files::read_input_text(path)?;
    from_text_with(path, &text, sources)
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
            value: crate::human::echo(&value.to_string()),
            allowed: allowed.to_string(),
        })
    }
}

/// Reads a URDF document into a [`Robot`], in phases: XML (positions, refused constructs,
/// the urdf-rs model) → names and joint types → the tree as one serial chain and fixed
/// branches (fixed joints merged, every link a named frame) → collision geometry as SSVs and
/// pending meshes → the allowed pairs → the meshes resolved and read through `sources`.
#[cfg(test)]
pub(super) fn from_text(path: &Path, text: &str) -> Result<Robot, RobotError> {
    from_text_with(path, text, &MeshSources::default())
}

/// As [`from_text`], with `package://` mesh URIs resolved through `sources`.
pub(super) fn from_text_with(
    path: &Path,
    text: &str,
    sources: &MeshSources,
) -> Result<Robot, RobotError> {
    let (index, model) = parse_xml(path, text)?;
    let link_of = check_names(&index, &model)?;
    let order = serial_order(&index, &model)?;
    let chain = walk_chain(&index, &order)?;
    let (shapes, pending) = collision_shapes(&index, &link_of, &order, &chain)?;
    let allowed_pairs = allowed_pairs(&index, &link_of, &chain)?;
    let (frames, tip) = (chain.frames, chain.tip);
    let mut robot = Robot::assemble(
        model.name.clone(),
        path.to_path_buf(),
        chain.joints,
        chain.links,
        shapes,
        allowed_pairs,
        chain.link_n_from_flange,
    );
    robot.frames = frames;
    robot.tcp_frame = tip;
    robot.meshes = super::mesh::load_all(path, &pending, sources)?;
    Ok(robot)
}

/// XML phase: takes the text and returns the position index and the urdf-rs model, after
/// refusing what urdf-rs would silently ignore (mimic, xacro) or report without a position
/// (missing limits).
fn parse_xml<'t>(path: &'t Path, text: &'t str) -> Result<(Index<'t>, urdf_rs::Robot), RobotError> {
    let index = Index::scan(path, text)?;
    check_constructs(&index)?;
    check_limits_present(&index)?;
    let model = urdf_rs::read_from_string(text).map_err(|e| RobotError::Urdf {
        path: path.to_path_buf(),
        location: index.at(index.elements.first()),
        message: e.to_string(),
    })?;
    Ok((index, model))
}

/// Names phase: takes the model and checks every robot, link, collision and joint name, that
/// link and joint names are unique, that joints name defined links and are revolute or fixed.
/// Returns the links by name.
fn check_names<'m>(
    index: &Index<'_>,
    model: &'m urdf_rs::Robot,
) -> Result<BTreeMap<&'m str, &'m urdf_rs::Link>, RobotError> {
    let name_error = |element: Option<&Element>, field: String, name: &str| {
        index.invalid(element, field, format!("{name:?}"), super::MODEL_NAME_RULE)
    };
    if !super::model_name_ok(&model.name) {
        let robot_element = index.elements.first();
        return Err(name_error(robot_element, "robot.name".into(), &model.name));
    }
    for link in &model.links {
        let at = index.top("link", &link.name);
        if !super::model_name_ok(&link.name) {
            let field = format!("link[{}]", link.name.escape_debug());
            return Err(name_error(at, field, &link.name));
        }
        for (k, c) in link.collision.iter().enumerate() {
            // An empty collision name means "unnamed" (a default name is made later).
            let bad = |n: &&str| !n.is_empty() && !super::model_name_ok(n);
            if let Some(name) = c.name.as_deref().filter(bad) {
                let at = index.inside(("link", &link.name), "collision", k).or(at);
                let field = format!("link[{}].collision[{k}].name", link.name.escape_debug());
                return Err(name_error(at, field, name));
            }
        }
    }
    for joint in &model.joints {
        if !super::model_name_ok(&joint.name) {
            let at = index.top("joint", &joint.name);
            let field = format!("joint[{}]", joint.name.escape_debug());
            return Err(name_error(at, field, &joint.name));
        }
    }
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
                    path: index.path.to_path_buf(),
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
                    path: index.path.to_path_buf(),
                    location: index.at(at),
                    joint: joint.name.clone(),
                    joint_type: format!("{other:?}").to_ascii_lowercase(),
                });
            }
        }
    }
    Ok(link_of)
}

/// The joints of the kinematic tree: the one serial chain that holds every revolute joint,
/// and the fixed-joint branches hanging off it.
#[derive(Debug)]
struct SerialOrder<'m> {
    /// The one link that no joint moves.
    root: &'m str,
    /// The main chain, root first; joint `k`'s child is joint `k + 1`'s parent. It holds every
    /// revolute joint, the fixed joints between them, and after the last revolute joint the
    /// fixed joints as long as each link has exactly one child joint (today's flange).
    joints: Vec<&'m urdf_rs::Joint>,
    /// Every other joint (all fixed), each after its parent link's joint: depth first from the
    /// main chain, in chain order, children in file order.
    branches: Vec<&'m urdf_rs::Joint>,
}

impl SerialOrder<'_> {
    /// The root and then each main-chain joint's child link, in chain order.
    fn links(&self) -> impl Iterator<Item = &str> {
        std::iter::once(self.root).chain(self.joints.iter().map(|j| j.child.link.as_str()))
    }

    /// Every link of the tree: the main chain, then the branch links in branch order.
    fn all_links(&self) -> impl Iterator<Item = &str> {
        self.links()
            .chain(self.branches.iter().map(|j| j.child.link.as_str()))
    }
}

/// A [`RobotError::NotSerialChain`] for this file.
fn not_serial(index: &Index<'_>, location: Option<Location>, detail: String) -> RobotError {
    RobotError::NotSerialChain {
        path: index.path.to_path_buf(),
        location,
        detail,
    }
}

/// Chain phase, topology: takes the model (names already checked) and returns its kinematic
/// tree as one main chain and its fixed branches, refusing two parents, several or no roots,
/// cycles, joints off the tree, and a link with two child joints that both lead to revolute
/// joints (two revolute branches).
fn serial_order<'m>(
    index: &Index<'_>,
    model: &'m urdf_rs::Robot,
) -> Result<SerialOrder<'m>, RobotError> {
    let mut parent_joint: BTreeMap<&str, &urdf_rs::Joint> = BTreeMap::new();
    let mut child_joints: BTreeMap<&str, Vec<&urdf_rs::Joint>> = BTreeMap::new();
    for joint in &model.joints {
        if let Some(other) = parent_joint.insert(joint.child.link.as_str(), joint) {
            return Err(not_serial(
                index,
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
    let root = tree_root(index, model, &parent_joint)?;
    let preorder = tree_preorder(index, model, root, &child_joints)?;
    // Whether a link's subtree holds a revolute joint, children before parents.
    let mut moving: BTreeMap<&str, bool> = BTreeMap::new();
    for joint in preorder.iter().rev() {
        let below = joint.joint_type != urdf_rs::JointType::Fixed
            || moving
                .get(joint.child.link.as_str())
                .copied()
                .unwrap_or(false);
        let parent = moving.entry(joint.parent.link.as_str()).or_insert(false);
        *parent |= below;
    }
    let leads_to_revolute = |j: &urdf_rs::Joint| {
        j.joint_type != urdf_rs::JointType::Fixed
            || moving.get(j.child.link.as_str()).copied().unwrap_or(false)
    };
    let mut main: Vec<&urdf_rs::Joint> = Vec::new();
    let mut current = root;
    loop {
        let children = child_joints.get(current).map_or(&[][..], Vec::as_slice);
        let next: Vec<&urdf_rs::Joint> = children
            .iter()
            .copied()
            .filter(|j| leads_to_revolute(j))
            .collect();
        let step = match (next.as_slice(), children) {
            ([one], _) => Some(*one),
            // Past the last revolute joint: follow the fixed joints while they do not branch.
            ([], [only]) => Some(*only),
            ([], _) => None,
            (several, _) => {
                let names: Vec<&str> = several.iter().map(|j| j.name.as_str()).collect();
                return Err(not_serial(
                    index,
                    index.at(index.top("link", current)),
                    format!(
                        "link `{current}` has {} child joints that lead to revolute joints ({}): branches of revolute joints are not supported (one serial chain, with fixed-joint branches off it)",
                        several.len(),
                        names.join(", ")
                    ),
                ));
            }
        };
        let Some(step) = step else { break };
        main.push(step);
        current = step.child.link.as_str();
    }
    // The branches, depth first below each off-chain joint, in preorder.
    let on_main: std::collections::BTreeSet<&str> = main.iter().map(|j| j.name.as_str()).collect();
    let branches = preorder
        .iter()
        .copied()
        .filter(|j| !on_main.contains(j.name.as_str()))
        .collect();
    Ok(SerialOrder {
        root,
        joints: main,
        branches,
    })
}

/// The one link that no joint moves.
fn tree_root<'m>(
    index: &Index<'_>,
    model: &'m urdf_rs::Robot,
    parent_joint: &BTreeMap<&str, &urdf_rs::Joint>,
) -> Result<&'m str, RobotError> {
    let roots: Vec<&str> = model
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|l| !parent_joint.contains_key(l))
        .collect();
    match roots.as_slice() {
        [root] => Ok(*root),
        [] => Err(not_serial(
            index,
            index.at(index.elements.first()),
            "every link is the child of a joint: the joints form a cycle".to_string(),
        )),
        [first, rest @ ..] => Err(not_serial(
            index,
            index.at(index.top("link", rest.first().copied().unwrap_or(first))),
            format!(
                "several root links (links that no joint moves): {}",
                roots.join(", ")
            ),
        )),
    }
}

/// Every joint reachable from `root`, depth first (a parent's joint before its children's,
/// children in file order), without recursion; a joint not reached lies on a cycle.
fn tree_preorder<'m>(
    index: &Index<'_>,
    model: &'m urdf_rs::Robot,
    root: &str,
    child_joints: &BTreeMap<&str, Vec<&'m urdf_rs::Joint>>,
) -> Result<Vec<&'m urdf_rs::Joint>, RobotError> {
    let mut preorder: Vec<&urdf_rs::Joint> = Vec::with_capacity(model.joints.len());
    let mut stack: Vec<&urdf_rs::Joint> = Vec::new();
    let push_children = |stack: &mut Vec<&'m urdf_rs::Joint>, link: &str| {
        if let Some(children) = child_joints.get(link) {
            stack.extend(children.iter().rev().copied());
        }
    };
    push_children(&mut stack, root);
    while let Some(joint) = stack.pop() {
        preorder.push(joint);
        if preorder.len() > model.joints.len() {
            return Err(not_serial(
                index,
                index.at(index.top("joint", &joint.name)),
                "the joints form a cycle".to_string(),
            ));
        }
        push_children(&mut stack, joint.child.link.as_str());
    }
    if preorder.len() < model.joints.len() {
        let reached: std::collections::BTreeSet<&str> =
            preorder.iter().map(|j| j.name.as_str()).collect();
        let stray = model
            .joints
            .iter()
            .find(|j| !reached.contains(j.name.as_str()));
        let name = stray.map_or("", |j| j.name.as_str());
        return Err(not_serial(
            index,
            index.at(index.top("joint", name)),
            format!("joint `{name}` is not on the tree below the root link `{root}` (a cycle?)"),
        ));
    }
    Ok(preorder)
}

/// The kinematic chain after fixed joints are merged into their parent bodies.
#[derive(Debug)]
struct MergedChain<'m> {
    /// Body names: the root, then the child link of each revolute joint.
    links: Vec<String>,
    /// Every URDF link (merged ones too) → its body index and `body_from_link`.
    body_of: BTreeMap<&'m str, (usize, Isometry3<f64>)>,
    /// The revolute joints, root first.
    joints: Vec<Joint>,
    /// The fixed joints after the last revolute one: the flange.
    link_n_from_flange: Isometry3<f64>,
    /// Every URDF link as a named frame on its body, in [`SerialOrder::all_links`] order.
    frames: Vec<Frame>,
    /// The last link of the main chain: the default TCP frame (its pose is the flange).
    tip: String,
}

/// Chain phase, kinematics: takes the joints in chain order and returns the bodies, with each
/// revolute joint's origin, axis and limits validated and fixed joints merged into their
/// parent body.
fn walk_chain<'m>(
    index: &Index<'_>,
    order: &SerialOrder<'m>,
) -> Result<MergedChain<'m>, RobotError> {
    let mut links = vec![order.root.to_string()];
    let mut body_of: BTreeMap<&str, (usize, Isometry3<f64>)> = BTreeMap::new();
    body_of.insert(order.root, (0, Isometry3::identity()));
    let mut joints: Vec<Joint> = Vec::new();
    let mut body_from_current = Isometry3::identity();
    for joint in &order.joints {
        let at = index.top("joint", &joint.name);
        let origin = pose(
            index,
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
        joints.push(revolute_joint(index, joint, body_from_current * origin)?);
        links.push(child.to_string());
        body_from_current = Isometry3::identity();
        body_of.insert(child, (links.len() - 1, body_from_current));
    }
    if joints.is_empty() {
        return Err(not_serial(
            index,
            index.at(index.elements.first()),
            "the chain has no revolute joint".to_string(),
        ));
    }
    // Branches: each joint comes after its parent's, so the parent is placed already.
    for joint in &order.branches {
        let at = index.top("joint", &joint.name);
        let origin = pose(
            index,
            at,
            &format!("joint[{}].origin", joint.name),
            &joint.origin,
        )?;
        let Some(&(body, body_from_parent)) = body_of.get(joint.parent.link.as_str()) else {
            continue;
        };
        body_of.insert(joint.child.link.as_str(), (body, body_from_parent * origin));
    }
    let frames = order
        .all_links()
        .filter_map(|name| {
            body_of.get(name).map(|&(body, body_from_frame)| Frame {
                name: name.to_string(),
                body,
                body_from_frame,
            })
        })
        .collect();
    let tip = order.links().last().unwrap_or(order.root).to_string();
    Ok(MergedChain {
        links,
        body_of,
        joints,
        link_n_from_flange: body_from_current,
        frames,
        tip,
    })
}

/// Takes one revolute URDF joint and its origin in the parent body, and returns the [`Joint`]
/// after checking its axis and `<limit>` (finite, within ten turns, ordered, positive speed,
/// optional effort and URDF 1.2 acceleration).
fn revolute_joint(
    index: &Index<'_>,
    joint: &urdf_rs::Joint,
    parent_from_joint: Isometry3<f64>,
) -> Result<Joint, RobotError> {
    let at = index.top("joint", &joint.name);
    let axis_at = index.inside(("joint", &joint.name), "axis", 0);
    let axis = joint.axis.xyz.0;
    let axis_field = format!("joint[{}].axis.xyz", joint.name);
    let axis = Vector3::new(axis[0], axis[1], axis[2]);
    if !axis.iter().all(|v| v.is_finite()) || axis.norm() < 1e-9 {
        return Err(index.invalid(
            axis_at.or(at),
            axis_field,
            format!("{} {} {}", Num(axis.x), Num(axis.y), Num(axis.z)),
            "a finite, non-zero direction",
        ));
    }
    let limit = index.inside(("joint", &joint.name), "limit", 0);
    let Some(limit_element) = limit else {
        return Err(missing_limit(index, at, &joint.name, "<limit>"));
    };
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
    let max_rad = super::MAX_JOINT_LIMIT_DEG.to_radians();
    for (attr, v) in [("lower", l.lower), ("upper", l.upper)] {
        if v.abs() > max_rad {
            let allowed = format!("a limit within ±{} rad (ten turns)", Num(max_rad));
            return Err(index.invalid(limit, field(attr), v, allowed));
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
    Ok(Joint {
        name: joint.name.clone(),
        parent_from_joint,
        axis: Unit::new_normalize(axis),
        offset_rad: 0.0,
        lower_rad: l.lower,
        upper_rad: l.upper,
        velocity_rad_s: l.velocity,
        acceleration_rad_s2: acceleration,
        effort_nm: effort,
    })
}

/// Collision phase: takes the links and the merged chain and returns every `<collision>` of
/// the tree's links as an SSV in its body frame, in frame order, with unique names (an
/// unnamed one becomes `<link>_collision<k>`), and every `<mesh>` collision, placed in its
/// body and still to be read.
fn collision_shapes(
    index: &Index<'_>,
    link_of: &BTreeMap<&str, &urdf_rs::Link>,
    order: &SerialOrder<'_>,
    chain: &MergedChain<'_>,
) -> Result<(Vec<LinkShape>, Vec<PendingMesh>), RobotError> {
    let mut shapes: Vec<LinkShape> = Vec::new();
    let mut pending: Vec<PendingMesh> = Vec::new();
    for link_name in order.all_links() {
        let (Some(link), Some(&(body, body_from_link))) =
            (link_of.get(link_name), chain.body_of.get(link_name))
        else {
            continue;
        };
        for (k, collision) in link.collision.iter().enumerate() {
            let at = index.inside(("link", link_name), "collision", k);
            let f = |key: &str| format!("link[{link_name}].collision[{k}].{key}");
            let link_from_shape = pose(index, at, &f("origin"), &collision.origin)?;
            if let urdf_rs::Geometry::Mesh { filename, scale } = &collision.geometry {
                let scale = scale.as_ref().map_or([1.0; 3], |s| s.0);
                if !scale
                    .iter()
                    .all(|v| v.is_finite() && *v != 0.0 && v.abs() <= MAX_URDF_LENGTH_M)
                {
                    return Err(index.invalid(
                        at,
                        f("geometry.mesh.scale"),
                        format!("{} {} {}", Num(scale[0]), Num(scale[1]), Num(scale[2])),
                        format!("three finite, non-zero factors within ±{MAX_URDF_LENGTH_M}"),
                    ));
                }
                pending.push(PendingMesh {
                    link: link_name.to_string(),
                    body,
                    body_from_mesh: body_from_link * link_from_shape,
                    uri: filename.clone(),
                    scale,
                    location: index.at(at),
                });
                continue;
            }
            let local = collision_ssv(index, at, link_name, k, &collision.geometry)?;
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
    Ok((shapes, pending))
}

/// SSV phase: takes the `k`-th collision geometry of `link_name` and returns its SSV in the
/// collision's own frame (sphere → point, capsule → line along z, box → covering rect);
/// sizes must be finite and positive, cylinders and meshes are refused.
fn collision_ssv(
    index: &Index<'_>,
    at: Option<&Element>,
    link_name: &str,
    k: usize,
    geometry: &urdf_rs::Geometry,
) -> Result<Ssv, RobotError> {
    let positive = |key: &str, v: f64| -> Result<f64, RobotError> {
        if v.is_finite() && v > 0.0 && v <= MAX_URDF_LENGTH_M {
            Ok(v)
        } else {
            let allowed = format!("a finite length in (0, {MAX_URDF_LENGTH_M}] m");
            let field = format!("link[{link_name}].collision[{k}].{key}");
            Err(index.invalid(at, field, v, allowed))
        }
    };
    Ok(match geometry {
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
            let geometry = match geometry {
                urdf_rs::Geometry::Cylinder { .. } => "cylinder",
                _ => "mesh",
            };
            return Err(RobotError::UnsupportedGeometry {
                path: index.path.to_path_buf(),
                location: index.at(at),
                link: link_name.to_string(),
                index: k,
                geometry,
            });
        }
    })
}

/// Allowed-pairs phase: takes the `<disable_collisions link1 link2 reason/>` elements under
/// `<robot>` and returns them as pairs of body names (a merged link names its body).
fn allowed_pairs(
    index: &Index<'_>,
    link_of: &BTreeMap<&str, &urdf_rs::Link>,
    chain: &MergedChain<'_>,
) -> Result<Vec<AllowedPair>, RobotError> {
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
            let Some(&(body, _)) = chain.body_of.get(name) else {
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
            a: chain.links[bodies[0]].clone(),
            b: chain.links[bodies[1]].clone(),
            reason: reason.to_string(),
        });
    }
    Ok(allowed_pairs)
}

fn missing_limit(
    index: &Index<'_>,
    at: Option<&Element>,
    joint: &str,
    what: &'static str,
) -> RobotError {
    RobotError::MissingLimit {
        path: index.path.to_path_buf(),
        location: index.at(at),
        joint: joint.to_string(),
        what,
    }
}

/// Revolute joints need `<limit lower upper velocity>`. Checked on the text before urdf-rs
/// sees it, because urdf-rs reports a missing `velocity` without saying where.
/// urdf-rs ignores elements it does not know, which for these two would give a wrong model
/// that loads: a `<mimic>` joint planned as if it moved on its own, or a xacro file whose
/// macros, includes and properties were never expanded. (A bare `xmlns:xacro` declaration is
/// fine: xacro keeps it in the URDF it prints.)
fn check_constructs(index: &Index<'_>) -> Result<(), RobotError> {
    const XACRO: &str = "unexpanded xacro; run `xacro` first and give the plain URDF it prints";
    for e in &index.elements {
        let construct = if e.tag.starts_with("xacro:") {
            Some((format!("element <{}>", e.tag), XACRO))
        } else if e.tag == "mimic" {
            let joint = e.owner.as_ref().map_or("", |(_, n)| n.as_str());
            Some((
                format!("joint `{joint}` has a <mimic>"),
                "only independent revolute joints are supported (a mimic joint would be planned as if it moved on its own)",
            ))
        } else {
            e.attrs
                .iter()
                .find(|(_, v)| v.contains("${") || v.contains("$("))
                .map(|(k, v)| {
                    (
                        format!("<{}> attribute {k}=\"{}\"", e.tag, crate::human::echo(v)),
                        XACRO,
                    )
                })
        };
        if let Some((construct, allowed)) = construct {
            return Err(RobotError::UnsupportedConstruct {
                path: index.path.to_path_buf(),
                location: index.at(Some(e)),
                construct,
                allowed,
            });
        }
    }
    Ok(())
}

fn check_limits_present(index: &Index<'_>) -> Result<(), RobotError> {
    let revolute = index
        .elements
        .iter()
        .filter(|e| e.depth == 1 && e.tag == "joint" && e.attr("type") == Some("revolute"));
    for joint in revolute {
        let name = joint.attr("name").unwrap_or("");
        let Some(limit) = index.inside(("joint", name), "limit", 0) else {
            return Err(missing_limit(index, Some(joint), name, "<limit>"));
        };
        for (attr, what) in [
            ("lower", "lower limit"),
            ("upper", "upper limit"),
            ("velocity", "velocity limit"),
        ] {
            if limit.attr(attr).is_none() {
                return Err(missing_limit(index, Some(limit), name, what));
            }
        }
    }
    Ok(())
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
        if !v
            .iter()
            .all(|x| x.is_finite() && x.abs() <= MAX_URDF_LENGTH_M)
        {
            return Err(index.invalid(
                at,
                format!("{field}.{key}"),
                format!("{} {} {}", Num(v[0]), Num(v[1]), Num(v[2])),
                format!("three finite numbers within ±{MAX_URDF_LENGTH_M} (m or rad)"),
            ));
        }
    }
    Ok(Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    ))
}

/// Largest magnitude of a URDF length (m) or origin angle (rad): the DH file's bound in metres.
const MAX_URDF_LENGTH_M: f64 = super::MAX_ROBOT_NUMBER * 1e-3;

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

#[cfg(test)]
mod tests {
    //! Each case breaks the shipped URDF in one place and checks the variant, and that the
    //! message names the file, the line and the joint, link or field.

    use super::super::test_support::kuka_urdf;
    use super::*;

    fn shipped() -> String {
        std::fs::read_to_string(kuka_urdf()).expect("shipped urdf")
    }

    fn load(text: &str) -> Result<Robot, RobotError> {
        from_text(Path::new("bad.urdf"), text)
    }

    fn edit(from: &str, to: &str, nth: usize) -> String {
        crate::robot::test_support::replace_nth(&shipped(), from, to, nth)
    }

    fn line_of(text: &str, needle: &str) -> usize {
        let i = text.find(needle).expect("needle in text");
        text[..i].matches('\n').count() + 1
    }

    /// The error's message starts with `bad.urdf:<line of needle>:` and contains `words`.
    fn assert_message(err: &RobotError, text: &str, needle: &str, words: &[&str]) {
        let msg = err.to_string();
        let prefix = format!("bad.urdf:{}:", line_of(text, needle));
        assert!(msg.starts_with(&prefix), "want prefix {prefix}: {msg}");
        for w in words {
            assert!(msg.contains(w), "want `{w}` in: {msg}");
        }
    }

    const JOINT_A3: &str = "<joint name=\"a3\" type=\"revolute\">";

    #[test]
    fn malformed_xml_is_located() {
        // An unclosed <axis>: the next </joint> closes the wrong element.
        let text = edit("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"0 0 1\">", 2);
        let err = load(&text).expect_err("mismatched tags");
        assert!(matches!(err, RobotError::Xml { .. }), "{err:?}");
        let after_axis = &text[text.find(JOINT_A3).expect("a3")..];
        let line = line_of(&text, JOINT_A3)
            + after_axis[..after_axis.find("</joint>").expect("end")]
                .matches('\n')
                .count();
        assert!(
            err.to_string().starts_with(&format!("bad.urdf:{line}:")),
            "{err}"
        );
        assert!(err.to_string().contains("</joint>"), "{err}");
        // An unquoted attribute value.
        let text = edit("<axis xyz=\"0 0 1\"/>", "<axis xyz=1/>", 0);
        let err = load(&text).expect_err("bad attribute");
        assert!(matches!(err, RobotError::Xml { .. }), "{err:?}");
        assert_message(&err, &text, "<axis xyz=1/>", &["malformed xml"]);
        // Truncated document.
        let text = shipped().replace("</robot>", "");
        let err = load(&text).expect_err("unclosed robot");
        assert_message(&err, &text, "<robot name", &["<robot> is never closed"]);
    }

    #[test]
    fn urdf_rs_rejections_carry_the_file() {
        let text = edit(
            "<joint name=\"a1\" type=\"revolute\">",
            "<joint name=\"a1\">",
            0,
        );
        let err = load(&text).expect_err("no joint type");
        assert!(matches!(err, RobotError::Urdf { .. }), "{err:?}");
        assert!(err.to_string().starts_with("bad.urdf:"), "{err}");
    }

    #[test]
    fn a_joint_naming_an_undefined_link_is_reported() {
        let text = edit("<child link=\"link3\"/>", "<child link=\"link9\"/>", 0);
        let err = load(&text).expect_err("undefined link");
        assert!(
            matches!(err, RobotError::MissingLink { role: "child", .. }),
            "{err:?}"
        );
        assert_message(&err, &text, JOINT_A3, &["`a3`", "`link9`"]);
    }

    #[test]
    fn prismatic_and_continuous_joints_are_rejected() {
        for kind in ["prismatic", "continuous"] {
            let text = edit(JOINT_A3, &format!("<joint name=\"a3\" type=\"{kind}\">"), 0);
            let err = load(&text).expect_err(kind);
            assert!(
                matches!(err, RobotError::UnsupportedJoint { .. }),
                "{err:?}"
            );
            assert_message(
                &err,
                &text,
                "<joint name=\"a3\"",
                &[kind, "allowed: revolute, fixed"],
            );
        }
    }

    /// A fixed branch is a named frame on its parent's body (KUKA's `base`, a camera mount);
    /// a second branch with a revolute joint is not one serial chain.
    #[test]
    fn branches_and_cycles_are_not_a_serial_chain() {
        let fixed = "<link name=\"extra\"/>\n  <joint name=\"x\" type=\"fixed\"><parent link=\"link2\"/><child link=\"extra\"/><origin xyz=\"0 0.1 0\"/></joint>\n</robot>";
        let robot = load(&shipped().replace("</robot>", fixed)).expect("a fixed branch loads");
        let extra = robot
            .frames
            .iter()
            .find(|f| f.name == "extra")
            .expect("frame");
        assert_eq!(extra.body, 2);
        assert_eq!(extra.body_from_frame, Isometry3::translation(0.0, 0.1, 0.0));
        assert_eq!(robot.dof(), 6);

        let branch = "<link name=\"extra\"/>\n  <joint name=\"x\" type=\"revolute\"><parent link=\"link2\"/><child link=\"extra\"/><limit lower=\"-1\" upper=\"1\" velocity=\"1\"/></joint>\n</robot>";
        let text = shipped().replace("</robot>", branch);
        let err = load(&text).expect_err("branch");
        assert!(matches!(err, RobotError::NotSerialChain { .. }), "{err:?}");
        assert_message(
            &err,
            &text,
            "<link name=\"link2\"",
            &["`link2`", "branches"],
        );

        let cycle = "<joint name=\"x\" type=\"fixed\"><parent link=\"flange\"/><child link=\"base\"/></joint>\n</robot>";
        let text = shipped().replace("</robot>", cycle);
        let err = load(&text).expect_err("cycle");
        assert!(matches!(err, RobotError::NotSerialChain { .. }), "{err:?}");
        assert!(err.to_string().contains("cycle"), "{err}");

        let two_parents = "<joint name=\"x\" type=\"fixed\"><parent link=\"base\"/><child link=\"link2\"/></joint>\n</robot>";
        let text = shipped().replace("</robot>", two_parents);
        let err = load(&text).expect_err("two parents");
        assert!(matches!(err, RobotError::NotSerialChain { .. }), "{err:?}");
        assert!(err.to_string().contains("child of both"), "{err}");
    }

    #[test]
    fn missing_limits_are_reported() {
        let shipped = shipped();
        let start = shipped.find("<limit").expect("limit");
        let end = start + shipped[start..].find("/>").expect("end") + 2;
        let text = format!("{}{}", &shipped[..start], &shipped[end..]);
        let err = load(&text).expect_err("no limit");
        assert!(
            matches!(
                err,
                RobotError::MissingLimit {
                    what: "<limit>",
                    ..
                }
            ),
            "{err:?}"
        );
        assert_message(&err, &text, "<joint name=\"a1\"", &["`a1`"]);

        let text = edit(" velocity=\"2.722713633111154\"", "", 0);
        let err = load(&text).expect_err("no velocity");
        assert!(
            matches!(
                err,
                RobotError::MissingLimit {
                    what: "velocity limit",
                    ..
                }
            ),
            "{err:?}"
        );
        assert_message(&err, &text, "<limit", &["`a1`", "velocity"]);
    }

    #[test]
    fn bad_limit_values_are_invalid_fields() {
        for (from, to, field, value) in [
            (
                "lower=\"-3.141592653589793\"",
                "lower=\"nan\"",
                "joint[a1].limit.lower",
                "NaN",
            ),
            (
                "upper=\"2.6179938779914944\"",
                "upper=\"inf\"",
                "joint[a1].limit.upper",
                "inf",
            ),
            (
                "upper=\"2.6179938779914944\"",
                "upper=\"-4\"",
                "joint[a1].limit.upper",
                "-4",
            ),
            (
                "velocity=\"2.722713633111154\"",
                "velocity=\"0\"",
                "joint[a1].limit.velocity",
                "0",
            ),
            (
                "acceleration=\"6.806784082777885\"",
                "acceleration=\"fast\"",
                "joint[a1].limit.acceleration",
                "fast",
            ),
        ] {
            let text = edit(from, to, 0);
            let err = load(&text).expect_err(field);
            assert!(
                matches!(&err, RobotError::File(FileError::Invalid { field: f, .. }) if f == field),
                "{err:?}"
            );
            assert_message(&err, &text, "<limit", &[field, value]);
        }
        let text = edit("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"0 0 0\"/>", 0);
        let err = load(&text).expect_err("zero axis");
        assert_message(
            &err,
            &text,
            "<axis xyz=\"0 0 0\"/>",
            &["joint[a1].axis.xyz"],
        );
    }

    #[test]
    fn unsupported_geometry_is_rejected_with_what_is_allowed() {
        let collision_line = "<collision name=\"link2_upper_arm\">";
        let mesh = "<mesh filename=\"package://kuka/upper_arm.stl\"/>";
        let text = edit("<capsule radius=\"0.12\" length=\"0.615\"/>", mesh, 1);
        let err = load(&text).expect_err("no package directory");
        assert!(
            matches!(&err, RobotError::Mesh(e) if matches!(**e, super::super::mesh::MeshError::NotFound { .. })),
            "{err:?}"
        );
        assert_message(
            &err,
            &text,
            collision_line,
            &["`link2`", "package://kuka/upper_arm.stl", "--package-path"],
        );
        let cylinder = "<cylinder radius=\"0.12\" length=\"0.615\"/>";
        let text = edit("<capsule radius=\"0.12\" length=\"0.615\"/>", cylinder, 1);
        let err = load(&text).expect_err("cylinder");
        assert!(
            matches!(err, RobotError::UnsupportedGeometry { .. }),
            "{err:?}"
        );
        assert_message(
            &err,
            &text,
            collision_line,
            &["`link2`", "cylinder", "sphere, capsule, box"],
        );
    }

    #[test]
    fn bad_shape_sizes_are_invalid_fields() {
        for (from, to, nth, needle, field) in [
            (
                "<sphere radius=\"0.1\"/>",
                "<sphere radius=\"0\"/>",
                1,
                "<collision name=\"link5_wrist\">",
                "link[link5].collision[0].geometry.sphere.radius",
            ),
            (
                "<capsule radius=\"0.12\" length=\"0.615\"/>",
                "<capsule radius=\"0.12\" length=\"0\"/>",
                1,
                "<collision name=\"link2_upper_arm\">",
                "link[link2].collision[0].geometry.capsule.length",
            ),
            (
                "<capsule radius=\"0.12\" length=\"0.615\"/>",
                "<capsule radius=\"-0.1\" length=\"0.615\"/>",
                1,
                "<collision name=\"link2_upper_arm\">",
                "link[link2].collision[0].geometry.capsule.radius",
            ),
            (
                "<capsule radius=\"0.12\" length=\"0.615\"/>",
                "<capsule radius=\"nan\" length=\"0.615\"/>",
                1,
                "<collision name=\"link2_upper_arm\">",
                "link[link2].collision[0].geometry.capsule.radius",
            ),
        ] {
            let text = edit(from, to, nth);
            let err = load(&text).expect_err(field);
            assert!(
                matches!(&err, RobotError::File(FileError::Invalid { field: f, .. }) if f == field),
                "{err:?}"
            );
            assert_message(&err, &text, needle, &[field]);
        }
    }

    #[test]
    fn allowed_pairs_must_name_known_links() {
        let text = edit("link1=\"base\"", "link1=\"bse\"", 0);
        let err = load(&text).expect_err("unknown link");
        assert_message(
            &err,
            &text,
            "<disable_collisions link1=\"bse\"",
            &["disable_collisions[0].link1", "bse"],
        );
        let text = edit("reason=\"never", "reason=\"\" x=\"", 0);
        let err = load(&text).expect_err("empty reason");
        assert_message(
            &err,
            &text,
            "<disable_collisions link1=\"base\"",
            &["disable_collisions[0].reason"],
        );
    }

    /// Fixed joints are merged: a world link above the base shifts everything by its origin,
    /// and names of merged links map to their body.
    #[test]
    fn fixed_joints_merge_into_their_parent_body() {
        let world = "<robot name=\"kuka_kr\">\n  <link name=\"world\"/>\n  <joint name=\"mount\" type=\"fixed\"><parent link=\"world\"/><child link=\"base\"/><origin xyz=\"0 0 0.1\"/></joint>";
        let text = shipped().replace("<robot name=\"kuka_kr\">", world);
        let mounted = load(&text).expect("mounted");
        let plain = load(&shipped()).expect("plain");
        assert_eq!(mounted.links[0], "world");
        assert_eq!(mounted.allowed_pairs[0].a, "world");
        let q = [0.1, -0.6, -2.0, 0.3, -1.0, 0.5];
        let km = mounted
            .forward_kinematics(&Isometry3::identity(), &q)
            .expect("fk");
        let base = Isometry3::translation(0.0, 0.0, 0.1);
        let kp = plain.forward_kinematics(&base, &q).expect("fk");
        for i in 1..=6 {
            let d = km.world_from_link[i].inverse() * kp.world_from_link[i];
            assert!(d.translation.vector.norm() < 1e-12 && d.rotation.angle() < 1e-12);
        }
        let (mut sm, mut sp) = (Vec::new(), Vec::new());
        mounted.posed_shapes(&km, &mut sm);
        plain.posed_shapes(&kp, &mut sp);
        assert_eq!(sm.len(), sp.len());
        for (a, b) in sm.iter().zip(&sp) {
            let (Ssv::Line(a), Ssv::Line(b)) = (a, b) else {
                continue;
            };
            assert!((a.a - b.a).norm() < 1e-12 && (a.b - b.b).norm() < 1e-12);
        }
    }

    #[test]
    fn a_box_becomes_a_rect_that_covers_it() {
        let text = edit(
            "<sphere radius=\"0.06\"/>",
            "<box size=\"0.1 0.02 0.3\"/>",
            1,
        );
        let robot = load(&text).expect("box");
        let Some(Ssv::Rect(r)) = robot.shapes.last().map(|s| s.ssv) else {
            panic!("tool is a rect now");
        };
        assert_eq!(r.center, Point3::new(0.0, 0.0, 0.2));
        assert_eq!(r.axes, [Vector3::z(), Vector3::x()]);
        assert_eq!(r.half_extents, [0.15, 0.05]);
        assert_eq!(r.radius, 0.01);
    }
    /// One revolute joint, a capsule on its link and a trailing fixed flange: small enough
    /// that each phase's result can be written down by hand.
    const ONE_JOINT: &str = r#"<robot name="one">
  <link name="base"/>
  <link name="arm">
    <collision name="stick"><origin xyz="0 0 0.5"/><geometry><capsule radius="0.05" length="0.8"/></geometry></collision>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="arm"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 2"/>
    <limit lower="-1" upper="1" velocity="2" effort="10"/>
  </joint>
  <link name="tool"/>
  <joint name="flange" type="fixed"><parent link="arm"/><child link="tool"/><origin xyz="0 0 1"/></joint>
</robot>
"#;

    #[test]
    fn the_xml_phase_indexes_elements_with_owner_and_position() {
        let (index, model) = parse_xml(Path::new("one.urdf"), ONE_JOINT).expect("parses");
        assert_eq!(model.name, "one");
        assert_eq!(model.joints.len(), 2);
        assert_eq!(model.links.len(), 3);
        let root = index.elements.first().expect("the robot element");
        assert_eq!((root.tag.as_str(), root.depth), ("robot", 0));
        // `<limit` is on line 9, after four spaces.
        let limit = index.inside(("joint", "j1"), "limit", 0).expect("limit");
        assert_eq!(limit.attr("velocity"), Some("2"));
        assert_eq!(index.at(Some(limit)), Some(Location { line: 9, column: 5 }));
        let arm = index.top("link", "arm").expect("link arm");
        assert_eq!(index.at(Some(arm)), Some(Location { line: 3, column: 3 }));
        assert!(index.inside(("joint", "flange"), "limit", 0).is_none());
    }

    #[test]
    fn the_chain_phases_order_joints_and_merge_the_fixed_flange() {
        let (index, model) = parse_xml(Path::new("one.urdf"), ONE_JOINT).expect("parses");
        let order = serial_order(&index, &model).expect("serial");
        assert_eq!(order.root, "base");
        let names: Vec<&str> = order.joints.iter().map(|j| j.name.as_str()).collect();
        assert_eq!(names, ["j1", "flange"]);
        assert_eq!(order.links().collect::<Vec<_>>(), ["base", "arm", "tool"]);

        let chain = walk_chain(&index, &order).expect("chain");
        assert_eq!(chain.links, ["base", "arm"]);
        assert_eq!(chain.joints.len(), 1);
        let j1 = &chain.joints[0];
        assert_eq!(j1.parent_from_joint, Isometry3::translation(0.0, 0.0, 0.1));
        // The axis `0 0 2` is normalised; limits stay in radians.
        assert_eq!(j1.axis.into_inner(), Vector3::z());
        assert_eq!(
            (j1.lower_rad, j1.upper_rad, j1.velocity_rad_s),
            (-1.0, 1.0, 2.0)
        );
        assert_eq!(j1.effort_nm, Some(10.0));
        assert_eq!(
            chain.link_n_from_flange,
            Isometry3::translation(0.0, 0.0, 1.0)
        );
        // The tool is merged into the arm's body, 1 m along its z.
        let (body, body_from_tool) = chain.body_of["tool"];
        assert_eq!(body, 1);
        assert_eq!(body_from_tool, Isometry3::translation(0.0, 0.0, 1.0));
    }

    /// The capsule's cylinder part (0.8 m) is centred on its origin 0.5 m up the link: a line
    /// SSV from z = 0.1 to z = 0.9.
    #[test]
    fn the_collision_phase_places_the_capsule_in_its_body() {
        let (index, model) = parse_xml(Path::new("one.urdf"), ONE_JOINT).expect("parses");
        let link_of = check_names(&index, &model).expect("names");
        let order = serial_order(&index, &model).expect("serial");
        let chain = walk_chain(&index, &order).expect("chain");
        let (shapes, pending) = collision_shapes(&index, &link_of, &order, &chain).expect("shapes");
        assert!(pending.is_empty());
        assert_eq!(shapes.len(), 1);
        assert_eq!((shapes[0].name.as_str(), shapes[0].link), ("stick", 1));
        let Ssv::Line(l) = shapes[0].ssv else {
            panic!("a capsule is a line SSV");
        };
        assert!((l.a - Point3::new(0.0, 0.0, 0.1)).norm() < 1e-15, "{l:?}");
        assert!((l.b - Point3::new(0.0, 0.0, 0.9)).norm() < 1e-15, "{l:?}");
        assert_eq!(l.radius, 0.05);
        let robot = load(ONE_JOINT).expect("the whole loader agrees");
        assert_eq!(robot.shapes, shapes);
    }
}
