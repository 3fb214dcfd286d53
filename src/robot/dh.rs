//! The DH robot file (TOML): one `[[joint]]` per row of a standard DH table (the paper's
//! `A_i = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i)`), link shapes and allowed pairs, in millimetres and
//! degrees. Converted once into a [`Robot`]; every bad value is reported with its position.

use std::collections::BTreeSet;
use std::path::Path;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::Deserialize;

use crate::files::TomlSource;
use crate::geometry::{LineSsv, PointSsv, RectSsv, Ssv};

use super::{AllowedPair, Joint, LinkShape, Robot, RobotError};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DhFile {
    name: String,
    /// Name of link 0.
    base_link: String,
    #[serde(rename = "joint")]
    joints: Vec<DhJoint>,
    #[serde(rename = "shape", default)]
    shapes: Vec<ShapeEntry>,
    #[serde(rename = "allowed_pair", default)]
    allowed_pairs: Vec<AllowedPairEntry>,
}

/// One DH row `i` and the joint `i` that moves link `i`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DhJoint {
    name: String,
    /// Name of the link this joint moves.
    link: String,
    a_mm: f64,
    alpha_deg: f64,
    d_mm: f64,
    /// `θ_i = q_i + theta_offset_deg`.
    #[serde(default)]
    theta_offset_deg: f64,
    lower_deg: f64,
    upper_deg: f64,
    velocity_deg_s: f64,
    acceleration_deg_s2: Option<f64>,
    effort_nm: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ShapeEntry {
    name: String,
    link: String,
    /// `point`, `line` or `rect`.
    kind: String,
    radius_mm: f64,
    /// `point` and `rect`.
    center_mm: Option<[f64; 3]>,
    /// `line`: the segment's two ends.
    from_mm: Option<[f64; 3]>,
    to_mm: Option<[f64; 3]>,
    /// `rect`: two orthogonal in-plane directions (normalised on load) and half extents.
    axis_u: Option<[f64; 3]>,
    axis_v: Option<[f64; 3]>,
    half_extents_mm: Option<[f64; 2]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct AllowedPairEntry {
    a: String,
    b: String,
    reason: String,
}

const MM: f64 = 1e-3;

pub(super) fn read(path: &Path) -> Result<Robot, RobotError> {
    let source = TomlSource::read(path)?;
    from_source(&source)
}

/// Reads a DH robot file into a [`Robot`], in phases: TOML (typed, unknown keys refused) →
/// names → validated joint rows → chain (DH origins, flange) → link shapes as SSVs → allowed
/// pairs.
pub(super) fn from_source(src: &TomlSource) -> Result<Robot, RobotError> {
    let file: DhFile = src.deserialize()?;
    if file.joints.is_empty() {
        return Err(src
            .invalid("joint", "[]", "at least one [[joint]] (one per DH row)")
            .into());
    }
    check_names(src, &file)?;
    let chain = dh_chain(src, &file.base_link, &file.joints)?;
    let shapes = link_shapes(src, &file.shapes, &chain.links)?;
    let allowed_pairs = allowed_pairs(src, &file.allowed_pairs, &chain.links)?;
    Ok(Robot::assemble(
        file.name,
        src.path.clone(),
        chain.joints,
        chain.links,
        shapes,
        allowed_pairs,
        chain.link_n_from_flange,
    ))
}

/// `v` if it is finite and within the robot-file bound. Every number read through here is a
/// length (mm), an angle (deg) or a speed (deg/s).
fn finite(src: &TomlSource, field: String, v: f64) -> Result<f64, RobotError> {
    if v.is_finite() && v.abs() <= super::MAX_ROBOT_NUMBER {
        Ok(v)
    } else {
        let allowed = format!("a finite number within ±{}", super::MAX_ROBOT_NUMBER);
        Err(src.invalid(&field, v, allowed).into())
    }
}

/// Names phase: checks every name in the file (robot, base link, joints, their links,
/// shapes) against the model-name rule, once, before anything uses them.
fn check_names(src: &TomlSource, file: &DhFile) -> Result<(), RobotError> {
    let names = std::iter::once(("name".to_string(), &file.name))
        .chain(std::iter::once(("base_link".to_string(), &file.base_link)))
        .chain(file.joints.iter().enumerate().flat_map(|(i, j)| {
            [
                (format!("joint[{i}].name"), &j.name),
                (format!("joint[{i}].link"), &j.link),
            ]
        }))
        .chain(
            file.shapes
                .iter()
                .enumerate()
                .map(|(k, s)| (format!("shape[{k}].name"), &s.name)),
        );
    for (field, name) in names {
        if !super::model_name_ok(name) {
            return Err(src
                .invalid(&field, format!("{name:?}"), super::MODEL_NAME_RULE)
                .into());
        }
    }
    Ok(())
}

/// One DH row in SI units: `a` and `d` in metres, `alpha` in radians.
#[derive(Debug, Clone, Copy, PartialEq)]
struct DhRow {
    a: f64,
    alpha: f64,
    d: f64,
}

/// The joints and bodies of a DH table.
#[derive(Debug)]
struct DhChain {
    /// `base_link`, then the link each joint moves.
    links: Vec<String>,
    /// One per row, with `parent_from_joint` from the previous row.
    joints: Vec<Joint>,
    /// The last row's transform.
    link_n_from_flange: Isometry3<f64>,
}

/// Chain phase: takes the base link and the `[[joint]]` rows, refuses repeated joint or link
/// names, validates each row and returns the chain with `origin_1 = identity`,
/// `origin_{i+1} = Tz(d_i) Tx(a_i) Rx(α_i)` and flange `Tz(d_n) Tx(a_n) Rx(α_n)`.
fn dh_chain(src: &TomlSource, base_link: &str, entries: &[DhJoint]) -> Result<DhChain, RobotError> {
    let mut links = vec![base_link.to_string()];
    let mut joint_names = BTreeSet::new();
    let mut rows = Vec::with_capacity(entries.len());
    let mut joints: Vec<Joint> = Vec::with_capacity(entries.len());
    for (i, j) in entries.iter().enumerate() {
        let f = |key: &str| format!("joint[{i}].{key}");
        if !joint_names.insert(j.name.as_str()) {
            return Err(src
                .invalid(
                    &f("name"),
                    format!("{:?}", j.name),
                    "a joint name not used before",
                )
                .into());
        }
        if links.contains(&j.link) {
            return Err(src
                .invalid(
                    &f("link"),
                    format!("{:?}", j.link),
                    "a link name not used before (each joint moves its own link)",
                )
                .into());
        }
        links.push(j.link.clone());
        let (row, joint) = dh_joint(src, i, j)?;
        rows.push(row);
        joints.push(joint);
    }
    for i in 1..joints.len() {
        let DhRow { a, alpha, d } = rows[i - 1];
        joints[i].parent_from_joint = dh_row(a, alpha, d);
    }
    let link_n_from_flange = match rows.last() {
        Some(&DhRow { a, alpha, d }) => dh_row(a, alpha, d),
        None => Isometry3::identity(),
    };
    Ok(DhChain {
        links,
        joints,
        link_n_from_flange,
    })
}

/// Joint phase: takes row `i` of the file and returns its DH row and its [`Joint`] in SI
/// units (the joint's `parent_from_joint` is left at identity for [`dh_chain`] to fill),
/// after checking every number, the limits' order and bound, speed, acceleration, effort.
fn dh_joint(src: &TomlSource, i: usize, j: &DhJoint) -> Result<(DhRow, Joint), RobotError> {
    let f = |key: &str| format!("joint[{i}].{key}");
    let a = finite(src, f("a_mm"), j.a_mm)? * MM;
    let alpha = finite(src, f("alpha_deg"), j.alpha_deg)?.to_radians();
    let d = finite(src, f("d_mm"), j.d_mm)? * MM;
    let offset = finite(src, f("theta_offset_deg"), j.theta_offset_deg)?.to_radians();
    let lower = finite(src, f("lower_deg"), j.lower_deg)?;
    let upper = finite(src, f("upper_deg"), j.upper_deg)?;
    for (key, v) in [("lower_deg", lower), ("upper_deg", upper)] {
        if v.abs() > super::MAX_JOINT_LIMIT_DEG {
            let allowed = format!(
                "a limit within ±{} deg (ten turns)",
                super::MAX_JOINT_LIMIT_DEG
            );
            return Err(src.invalid(&f(key), v, allowed).into());
        }
    }
    if lower > upper {
        return Err(src
            .invalid(
                &f("upper_deg"),
                upper,
                format!("at least lower_deg = {lower} (store ranges as [low, high])"),
            )
            .into());
    }
    let velocity = finite(src, f("velocity_deg_s"), j.velocity_deg_s)?;
    if velocity <= 0.0 {
        return Err(src
            .invalid(&f("velocity_deg_s"), velocity, "a speed > 0")
            .into());
    }
    let acceleration = match j.acceleration_deg_s2 {
        Some(v) if !(v.is_finite() && v > 0.0) => {
            return Err(src
                .invalid(&f("acceleration_deg_s2"), v, "a finite acceleration > 0")
                .into());
        }
        v => v.map(f64::to_radians),
    };
    let effort = match j.effort_nm {
        Some(v) if !(v.is_finite() && v >= 0.0) => {
            return Err(src
                .invalid(&f("effort_nm"), v, "a finite torque >= 0")
                .into());
        }
        v => v,
    };
    let joint = Joint {
        name: j.name.clone(),
        // Filled by `dh_chain` once the previous row is known.
        parent_from_joint: Isometry3::identity(),
        axis: Vector3::z_axis(),
        offset_rad: offset,
        lower_rad: lower.to_radians(),
        upper_rad: upper.to_radians(),
        velocity_rad_s: velocity.to_radians(),
        acceleration_rad_s2: acceleration,
        effort_nm: effort,
    };
    Ok((DhRow { a, alpha, d }, joint))
}

/// Shapes phase: takes the `[[shape]]` entries and the chain's link names and returns each
/// shape on its link, refusing repeated names and unknown links.
fn link_shapes(
    src: &TomlSource,
    entries: &[ShapeEntry],
    links: &[String],
) -> Result<Vec<LinkShape>, RobotError> {
    let mut shapes = Vec::with_capacity(entries.len());
    let mut shape_names = BTreeSet::new();
    for (k, s) in entries.iter().enumerate() {
        let f = |key: &str| format!("shape[{k}].{key}");
        if !shape_names.insert(s.name.as_str()) {
            return Err(src
                .invalid(
                    &f("name"),
                    format!("{:?}", s.name),
                    "a shape name not used before",
                )
                .into());
        }
        let Some(link) = links.iter().position(|l| *l == s.link) else {
            return Err(src
                .invalid(
                    &f("link"),
                    format!("{:?}", s.link),
                    format!("one of the links {}", links.join(", ")),
                )
                .into());
        };
        shapes.push(LinkShape {
            name: s.name.clone(),
            link,
            ssv: shape_ssv(src, k, s)?,
        });
    }
    Ok(shapes)
}

/// SSV phase: takes shape `k` and returns its SSV in metres in the link-body frame: `point`
/// (center), `line` (two distinct ends) or `rect` (orthogonal axes, normalised; half extents
/// >= 0); keys another kind uses are refused, so are missing ones.
fn shape_ssv(src: &TomlSource, k: usize, s: &ShapeEntry) -> Result<Ssv, RobotError> {
    let f = |key: &str| format!("shape[{k}].{key}");
    let radius = finite(src, f("radius_mm"), s.radius_mm)?;
    if radius <= 0.0 {
        return Err(src.invalid(&f("radius_mm"), radius, "a radius > 0").into());
    }
    let radius = radius * MM;
    let point = |key: &str, v: Option<[f64; 3]>| -> Result<Point3<f64>, RobotError> {
        let Some(v) = v else {
            return Err(src
                .invalid(
                    &f("kind"),
                    format!("{:?}", s.kind),
                    format!("a {} shape also needs `{key}`", s.kind),
                )
                .into());
        };
        for (c, x) in v.iter().enumerate() {
            finite(src, f(&format!("{key}[{c}]")), *x)?;
        }
        Ok(Point3::new(v[0], v[1], v[2]) * MM)
    };
    let unused = |keys: &[(&str, bool)]| -> Result<(), RobotError> {
        match keys.iter().find(|(_, present)| *present) {
            Some((key, _)) => Err(src
                .invalid(&f(key), "given", format!("not used by a {} shape", s.kind))
                .into()),
            None => Ok(()),
        }
    };
    Ok(match s.kind.as_str() {
        "point" => {
            unused(&[
                ("from_mm", s.from_mm.is_some()),
                ("to_mm", s.to_mm.is_some()),
                ("axis_u", s.axis_u.is_some()),
                ("axis_v", s.axis_v.is_some()),
                ("half_extents_mm", s.half_extents_mm.is_some()),
            ])?;
            Ssv::Point(PointSsv {
                center: point("center_mm", s.center_mm)?,
                radius,
            })
        }
        "line" => {
            unused(&[
                ("center_mm", s.center_mm.is_some()),
                ("axis_u", s.axis_u.is_some()),
                ("axis_v", s.axis_v.is_some()),
                ("half_extents_mm", s.half_extents_mm.is_some()),
            ])?;
            let a = point("from_mm", s.from_mm)?;
            let b = point("to_mm", s.to_mm)?;
            if (b - a).norm() == 0.0 {
                return Err(src
                    .invalid(
                        &f("to_mm"),
                        format!("{:?} (same as from_mm)", s.to_mm.unwrap_or_default()),
                        "a point different from from_mm (use kind = \"point\" for a ball)",
                    )
                    .into());
            }
            Ssv::Line(LineSsv { a, b, radius })
        }
        "rect" => {
            unused(&[
                ("from_mm", s.from_mm.is_some()),
                ("to_mm", s.to_mm.is_some()),
            ])?;
            let center = point("center_mm", s.center_mm)?;
            let u = point("axis_u", s.axis_u)?.coords;
            let v = point("axis_v", s.axis_v)?.coords;
            rect_ssv(src, k, s, center, [u, v], radius)?
        }
        other => {
            return Err(src
                .invalid(
                    &f("kind"),
                    format!("{other:?}"),
                    "one of \"point\", \"line\", \"rect\"",
                )
                .into());
        }
    })
}

/// The `rect` kind of [`shape_ssv`]: takes the centre and the two axes as read (scaled like
/// points, so only their directions matter) and returns the rect after checking the axes are
/// non-zero and orthogonal and the half extents finite and >= 0.
fn rect_ssv(
    src: &TomlSource,
    k: usize,
    s: &ShapeEntry,
    center: Point3<f64>,
    [u, v]: [Vector3<f64>; 2],
    radius: f64,
) -> Result<Ssv, RobotError> {
    let f = |key: &str| format!("shape[{k}].{key}");
    if u.norm() == 0.0 {
        return Err(src
            .invalid(&f("axis_u"), "[0, 0, 0]", "a non-zero direction")
            .into());
    }
    if v.norm() == 0.0 {
        return Err(src
            .invalid(&f("axis_v"), "[0, 0, 0]", "a non-zero direction")
            .into());
    }
    let (u, v) = (u.normalize(), v.normalize());
    if u.dot(&v).abs() > 1e-9 {
        return Err(src
            .invalid(
                &f("axis_v"),
                format!("{:?}", s.axis_v.unwrap_or_default()),
                "a direction orthogonal to axis_u",
            )
            .into());
    }
    let Some(h) = s.half_extents_mm else {
        return Err(src
            .invalid(
                &f("kind"),
                "\"rect\"",
                "a rect shape also needs `half_extents_mm`",
            )
            .into());
    };
    for (c, x) in h.iter().enumerate() {
        let x = finite(src, f(&format!("half_extents_mm[{c}]")), *x)?;
        if x < 0.0 {
            return Err(src
                .invalid(
                    &f(&format!("half_extents_mm[{c}]")),
                    x,
                    "a half extent >= 0",
                )
                .into());
        }
    }
    Ok(Ssv::Rect(RectSsv {
        center,
        axes: [u, v],
        half_extents: [h[0] * MM, h[1] * MM],
        radius,
    }))
}

/// Allowed-pairs phase: takes the `[[allowed_pair]]` entries and returns them, each naming
/// two different links of the chain and a non-empty reason.
fn allowed_pairs(
    src: &TomlSource,
    entries: &[AllowedPairEntry],
    links: &[String],
) -> Result<Vec<AllowedPair>, RobotError> {
    let mut allowed_pairs = Vec::with_capacity(entries.len());
    for (k, p) in entries.iter().enumerate() {
        for (key, name) in [("a", &p.a), ("b", &p.b)] {
            if !links.contains(name) {
                return Err(src
                    .invalid(
                        &format!("allowed_pair[{k}].{key}"),
                        format!("{name:?}"),
                        format!("one of the links {}", links.join(", ")),
                    )
                    .into());
            }
        }
        if p.a == p.b {
            return Err(src
                .invalid(
                    &format!("allowed_pair[{k}].b"),
                    format!("{:?}", p.b),
                    "a link other than `a`",
                )
                .into());
        }
        if p.reason.trim().is_empty() {
            return Err(src
                .invalid(
                    &format!("allowed_pair[{k}].reason"),
                    "\"\"",
                    "a non-empty reason",
                )
                .into());
        }
        allowed_pairs.push(AllowedPair {
            a: p.a.clone(),
            b: p.b.clone(),
            reason: p.reason.clone(),
        });
    }
    Ok(allowed_pairs)
}

/// `Tz(d) Tx(a) Rx(α)`: translation `(a, 0, d)`, then roll `α`.
fn dh_row(a: f64, alpha: f64, d: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(a, 0.0, d),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), alpha),
    )
}

#[cfg(test)]
mod tests {
    //! Each case breaks the shipped file in one place and checks that the error names the
    //! file, the field, its line and the bad value: a user must be able to fix the file from
    //! the message alone.

    use super::super::test_support::kuka_toml;
    use super::*;
    use crate::files::FileError;

    fn shipped() -> String {
        std::fs::read_to_string(kuka_toml()).expect("shipped dh file")
    }

    fn load(text: &str) -> Result<Robot, RobotError> {
        from_source(&TomlSource::from_text(Path::new("bad.toml"), text))
    }

    /// `text` with the `nth` (0-based) occurrence of `from` replaced by `to`.
    fn edit(from: &str, to: &str, nth: usize) -> String {
        crate::robot::test_support::replace_nth(&shipped(), from, to, nth)
    }

    fn line_of(text: &str, needle: &str, nth: usize) -> usize {
        let (i, _) = text.match_indices(needle).nth(nth).expect("needle in text");
        text[..i].matches('\n').count() + 1
    }

    /// Asserts an `Invalid` error at `field` on the line of the `nth` `needle`, whose message
    /// shows `value`.
    fn assert_invalid(text: &str, field: &str, needle: &str, nth: usize, value: &str) {
        let err = load(text).expect_err("must be rejected");
        let msg = err.to_string();
        match &err {
            RobotError::File(FileError::Invalid {
                field: f, location, ..
            }) => {
                assert_eq!(f, field, "{msg}");
                assert_eq!(
                    location.map(|l| l.line),
                    Some(line_of(text, needle, nth)),
                    "{msg}"
                );
            }
            other => panic!("expected Invalid at {field}, got {other:?}"),
        }
        let prefix = format!("bad.toml:{}:", line_of(text, needle, nth));
        assert!(msg.starts_with(&prefix), "{msg}");
        assert!(msg.contains(field) && msg.contains(value), "{msg}");
    }

    #[test]
    fn syntax_errors_unknown_keys_and_wrong_types_have_positions() {
        for (text, line_needle, what) in [
            (
                edit("a_mm = 280.0", "a_mm = [280.0", 0),
                "a_mm = [280.0",
                "syntax",
            ),
            (edit("a_mm = 280.0", "a_cm = 28.0", 0), "a_cm", "a_cm"),
            (
                edit("a_mm = 280.0", "a_mm = \"280\"", 0),
                "a_mm = \"280\"",
                "string",
            ),
        ] {
            let err = load(&text).expect_err(what);
            let RobotError::File(FileError::Syntax { location, .. }) = &err else {
                panic!("{what}: expected a syntax error, got {err:?}");
            };
            let line = location.map(|l| l.line).expect("a position");
            // toml may point at the value or at the next token; it must be this line or the next.
            let want = line_of(&text, line_needle, 0);
            assert!(line == want || line == want + 1, "{what}: {err}");
            assert!(err.to_string().starts_with("bad.toml:"), "{err}");
        }
    }

    #[test]
    fn nan_and_infinite_numbers_are_rejected() {
        let text = edit("a_mm = 280.0", "a_mm = nan", 0);
        assert_invalid(&text, "joint[0].a_mm", "a_mm = nan", 0, "NaN");
        let text = edit("d_mm = 540.0", "d_mm = inf", 0);
        assert_invalid(&text, "joint[3].d_mm", "d_mm = inf", 0, "inf");
    }

    #[test]
    fn limits_must_be_ordered_and_speeds_positive() {
        // Joint 2 written high to low, as Table 1 prints it.
        let text = edit("lower_deg = -55.0", "lower_deg = -30.0", 0);
        let text = text.replacen("upper_deg = -30.0", "upper_deg = -55.0", 1);
        let err = load(&text).expect_err("reversed range");
        assert!(err.to_string().contains("joint[1].upper_deg"), "{err}");
        assert!(err.to_string().contains("-55"), "{err}");
        let text = edit("velocity_deg_s = 156.0", "velocity_deg_s = 0.0", 1);
        assert_invalid(
            &text,
            "joint[1].velocity_deg_s",
            "velocity_deg_s = 0.0",
            0,
            "0",
        );
        let text = edit(
            "acceleration_deg_s2 = 390.0",
            "acceleration_deg_s2 = -1.0",
            0,
        );
        assert_invalid(
            &text,
            "joint[0].acceleration_deg_s2",
            "acceleration_deg_s2 = -1.0",
            0,
            "-1",
        );
    }

    #[test]
    fn shape_errors_name_the_shape_field() {
        let text = edit("radius_mm = 160.0", "radius_mm = 0.0", 0);
        assert_invalid(&text, "shape[0].radius_mm", "radius_mm = 0.0", 0, "0");
        let text = edit(
            "to_mm = [280.0, 0.0, 715.0]",
            "to_mm = [0.0, 0.0, 715.0]",
            0,
        );
        assert_invalid(
            &text,
            "shape[1].to_mm",
            "to_mm = [0.0, 0.0, 715.0]",
            0,
            "same as from_mm",
        );
        let text = edit("link = \"link2\"\nkind", "link = \"link9\"\nkind", 0);
        assert_invalid(&text, "shape[2].link", "link = \"link9\"", 0, "link9");
        let text = edit("kind = \"point\"", "kind = \"ball\"", 0);
        assert_invalid(&text, "shape[5].kind", "kind = \"ball\"", 0, "ball");
        let text = edit("name = \"link6_tool\"", "name = \"link5_wrist\"", 0);
        assert_invalid(
            &text,
            "shape[6].name",
            "name = \"link5_wrist\"",
            1,
            "link5_wrist",
        );
        let text = edit("to_mm = [0.0, 0.0, 540.0]\n", "", 0);
        assert_invalid(&text, "shape[4].kind", "kind = \"line\"", 4, "to_mm");
        let text = edit(
            "center_mm = [0.0, 0.0, 200.0]",
            "center_mm = [0.0, 0.0, 200.0]\nto_mm = [1.0, 2.0, 3.0]",
            0,
        );
        assert_invalid(
            &text,
            "shape[6].to_mm",
            "to_mm = [1.0, 2.0, 3.0]",
            0,
            "not used by a point shape",
        );
    }

    #[test]
    fn rect_shapes_load_with_normalised_axes_and_need_orthogonal_axes() {
        let rect = "[[shape]]\nname = \"plate\"\nlink = \"link6\"\nkind = \"rect\"\ncenter_mm = [0.0, 0.0, 10.0]\naxis_u = [2.0, 0.0, 0.0]\naxis_v = [0.0, 3.0, 0.0]\nhalf_extents_mm = [50.0, 20.0]\nradius_mm = 5.0\n\n[[allowed_pair]]";
        let text = edit("[[allowed_pair]]", rect, 0);
        let robot = load(&text).expect("rect shape");
        let Some(Ssv::Rect(r)) = robot.shapes.last().map(|s| s.ssv) else {
            panic!("last shape is the rect");
        };
        assert_eq!(r.axes[0], Vector3::x());
        assert_eq!(r.axes[1], Vector3::y());
        assert_eq!(r.half_extents, [0.05, 0.02]);
        let text = text.replace("axis_v = [0.0, 3.0, 0.0]", "axis_v = [1.0, 3.0, 0.0]");
        assert_invalid(
            &text,
            "shape[7].axis_v",
            "axis_v = [1.0, 3.0, 0.0]",
            0,
            "1.0, 3.0",
        );
    }

    #[test]
    fn allowed_pairs_must_name_known_links_and_give_a_reason() {
        let text = edit("a = \"base\"", "a = \"bse\"", 0);
        assert_invalid(&text, "allowed_pair[0].a", "a = \"bse\"", 0, "bse");
        let text = edit("b = \"link3\"", "b = \"link1\"", 0);
        assert_invalid(&text, "allowed_pair[1].b", "b = \"link1\"", 0, "link1");
        let text = edit(
            "reason = \"never within limits: with",
            "reason = \" \"\nx = \"",
            0,
        );
        // An unknown key is a syntax-level error with its own position.
        assert!(matches!(
            load(&text),
            Err(RobotError::File(FileError::Syntax { .. }))
        ));
    }

    #[test]
    fn an_empty_reason_is_rejected() {
        let shipped = shipped();
        let start = shipped
            .find("reason = \"never within limits: with")
            .expect("reason");
        let end = start + shipped[start..].find('\n').expect("end of line");
        let text = format!("{}reason = \"  \"{}", &shipped[..start], &shipped[end..]);
        assert_invalid(
            &text,
            "allowed_pair[0].reason",
            "reason = \"  \"",
            0,
            "non-empty",
        );
    }

    /// `θ = q + theta_offset`: an offset must act exactly like shifting q.
    #[test]
    fn theta_offset_shifts_the_joint_variable() {
        let plain = load(&shipped()).expect("plain");
        let text = edit("d_mm = 540.0", "d_mm = 540.0\ntheta_offset_deg = 10.0", 0);
        let shifted = load(&text).expect("offset");
        let q = [0.1, -0.6, -2.0, 0.3, -1.0, 0.5];
        let mut q_plus = q;
        q_plus[3] += 10f64.to_radians();
        let base = Isometry3::identity();
        let a = shifted.forward_kinematics(&base, &q).expect("fk");
        let b = plain.forward_kinematics(&base, &q_plus).expect("fk");
        for (x, y) in a.world_from_dh.iter().zip(&b.world_from_dh) {
            let d = x.inverse() * y;
            assert!(d.translation.vector.norm() < 1e-12 && d.rotation.angle() < 1e-12);
        }
    }

    #[test]
    fn unsupported_extension_names_the_allowed_ones_and_the_path() {
        let err = Robot::from_file(Path::new("robots/arm.stl")).expect_err("stl");
        assert!(
            matches!(err, RobotError::UnsupportedExtension { .. }),
            "{err:?}"
        );
        let msg = err.to_string();
        assert!(
            msg.contains(".toml") && msg.contains(".urdf") && msg.ends_with("robots/arm.stl"),
            "{msg}"
        );
    }

    #[test]
    fn missing_file_is_a_read_error_with_the_path() {
        let err = Robot::from_file(Path::new("robots/none.dh.toml")).expect_err("missing");
        assert!(
            matches!(err, RobotError::File(FileError::Read { .. })),
            "{err:?}"
        );
        assert!(err.to_string().contains("robots/none.dh.toml"), "{err}");
    }
    /// Two rows worked by hand: joint 2's origin is row 1 (`a` 100 mm, `α` 90°, `d` 200 mm),
    /// i.e. a translation (0.1, 0, 0.2) m then a quarter turn about x; the flange is row 2.
    #[test]
    fn the_chain_phase_places_each_joint_at_the_previous_row() {
        let text = "name = \"two\"\nbase_link = \"base\"\n\
            [[joint]]\nname = \"j1\"\nlink = \"l1\"\na_mm = 100.0\nalpha_deg = 90.0\nd_mm = 200.0\n\
            lower_deg = -90.0\nupper_deg = 90.0\nvelocity_deg_s = 180.0\n\
            [[joint]]\nname = \"j2\"\nlink = \"l2\"\na_mm = 0.0\nalpha_deg = 0.0\nd_mm = 50.0\n\
            theta_offset_deg = -90.0\nlower_deg = 0.0\nupper_deg = 45.0\nvelocity_deg_s = 90.0\n";
        let src = TomlSource::from_text(Path::new("two.toml"), text);
        let file: DhFile = src.deserialize().expect("parses");
        let chain = dh_chain(&src, &file.base_link, &file.joints).expect("chain");
        assert_eq!(chain.links, ["base", "l1", "l2"]);
        assert_eq!(chain.joints[0].parent_from_joint, Isometry3::identity());
        let p = chain.joints[1].parent_from_joint;
        assert!((p.translation.vector - Vector3::new(0.1, 0.0, 0.2)).norm() < 1e-15);
        // Rx(90°) takes y to z.
        assert!((p.rotation * Vector3::y() - Vector3::z()).norm() < 1e-15);
        let flange = chain.link_n_from_flange.translation.vector;
        assert!((flange - Vector3::new(0.0, 0.0, 0.05)).norm() < 1e-15);
        let pi = std::f64::consts::PI;
        let j2 = &chain.joints[1];
        assert!((j2.offset_rad + pi / 2.0).abs() < 1e-15);
        assert!((j2.upper_rad - pi / 4.0).abs() < 1e-15 && j2.lower_rad == 0.0);
        assert!((j2.velocity_rad_s - pi / 2.0).abs() < 1e-15);
    }

    /// A rect's axes are normalised (only their direction is read) and its sizes are metres.
    #[test]
    fn the_ssv_phase_normalises_rect_axes() {
        let text = "name = \"r\"\nlink = \"l1\"\nkind = \"rect\"\nradius_mm = 10.0\n\
            center_mm = [0.0, 0.0, 100.0]\naxis_u = [2.0, 0.0, 0.0]\naxis_v = [0.0, 0.0, -3.0]\n\
            half_extents_mm = [50.0, 20.0]\n";
        let src = TomlSource::from_text(Path::new("shape.toml"), text);
        let entry: ShapeEntry = src.deserialize().expect("parses");
        let Ssv::Rect(r) = shape_ssv(&src, 0, &entry).expect("rect") else {
            panic!("a rect");
        };
        assert_eq!(r.axes, [Vector3::x(), -Vector3::z()]);
        assert!((r.center - Point3::new(0.0, 0.0, 0.1)).norm() < 1e-15);
        assert!(
            (r.half_extents[0] - 0.05).abs() < 1e-15 && (r.half_extents[1] - 0.02).abs() < 1e-15
        );
        assert!((r.radius - 0.01).abs() < 1e-15);
    }
}
