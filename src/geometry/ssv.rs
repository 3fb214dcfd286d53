//! Sphere-swept volumes (SSV): the point, line and rectangle primitives of the paper's section
//! 3.1.1, as plain data in one frame. Distances between them live in `distance`.

use nalgebra::{Isometry3, Point3, Vector3};

/// A sphere of `radius` (m) swept over a point: a ball.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointSsv {
    /// Centre (m).
    pub center: Point3<f64>,
    /// Sweep radius (m), ≥ 0.
    pub radius: f64,
}

/// A sphere of `radius` (m) swept over the segment `a`–`b`: a capsule. `a == b` is allowed and
/// degenerates to a ball.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineSsv {
    /// First end of the segment (m).
    pub a: Point3<f64>,
    /// Second end of the segment (m).
    pub b: Point3<f64>,
    /// Sweep radius (m), ≥ 0.
    pub radius: f64,
}

/// A sphere of `radius` (m) swept over the rectangle
/// `{center + s·axes[0] + t·axes[1] : |s| <= half_extents[0], |t| <= half_extents[1]}`:
/// a flat box with rounded edges and corners. `axes` are orthonormal; half extents are >= 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RectSsv {
    /// Centre of the rectangle (m).
    pub center: Point3<f64>,
    /// The rectangle's two orthonormal edge directions.
    pub axes: [Vector3<f64>; 2],
    /// Half lengths (m) along `axes[0]` and `axes[1]`, ≥ 0.
    pub half_extents: [f64; 2],
    /// Sweep radius (m), ≥ 0.
    pub radius: f64,
}

/// A ball enclosing a volume (m): any point of the volume is within `radius` of `center`. Used
/// to skip exact distances that cannot matter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundingBall {
    /// Centre (m).
    pub center: Point3<f64>,
    /// Radius (m): every point of the bounded shape lies within it.
    pub radius: f64,
}

/// One sphere-swept volume.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Ssv {
    /// A ball.
    Point(PointSsv),
    /// A capsule.
    Line(LineSsv),
    /// A rounded rectangle.
    Rect(RectSsv),
}

impl Ssv {
    /// The sweep radius (m).
    pub fn radius(&self) -> f64 {
        match self {
            Ssv::Point(p) => p.radius,
            Ssv::Line(l) => l.radius,
            Ssv::Rect(r) => r.radius,
        }
    }

    /// The ball around the core's centre that encloses the whole volume.
    pub fn bounding_ball(&self) -> BoundingBall {
        let radius = match self {
            Ssv::Point(p) => p.radius,
            Ssv::Line(l) => 0.5 * (l.b - l.a).norm() + l.radius,
            Ssv::Rect(r) => r.half_extents[0].hypot(r.half_extents[1]) + r.radius,
        };
        BoundingBall {
            center: self.core_center(),
            radius,
        }
    }

    /// The centre of [`Ssv::bounding_ball`]: the core's centre. A rigid motion moves it with
    /// the core and keeps the ball's radius, so a posed copy may reuse the radius.
    #[inline]
    pub fn core_center(&self) -> Point3<f64> {
        match self {
            Ssv::Point(p) => p.center,
            Ssv::Line(l) => nalgebra::center(&l.a, &l.b),
            Ssv::Rect(r) => r.center,
        }
    }

    /// A short lower-case name of the primitive kind: `point`, `line` or `rect`.
    pub fn kind(&self) -> &'static str {
        match self {
            Ssv::Point(_) => "point",
            Ssv::Line(_) => "line",
            Ssv::Rect(_) => "rect",
        }
    }

    /// The same volume expressed in frame `b`, given `b_from_a` and `self` in frame `a`.
    pub fn transformed(&self, b_from_a: &Isometry3<f64>) -> Ssv {
        match self {
            Ssv::Point(p) => Ssv::Point(PointSsv {
                center: b_from_a * p.center,
                radius: p.radius,
            }),
            Ssv::Line(l) => Ssv::Line(LineSsv {
                a: b_from_a * l.a,
                b: b_from_a * l.b,
                radius: l.radius,
            }),
            Ssv::Rect(r) => Ssv::Rect(RectSsv {
                center: b_from_a * r.center,
                axes: [b_from_a * r.axes[0], b_from_a * r.axes[1]],
                half_extents: r.half_extents,
                radius: r.radius,
            }),
        }
    }
}
