//! Typed identities of the volumes in a pair: an arm's shape or an obstacle, by index into the
//! scene. Names (`arm/shape`, `obstacle`) are produced only when rendering.

use std::cmp::Ordering;
use std::fmt;

use crate::scene::Scene;

/// Shape `shape` (index into the robot's shapes) of arm `arm` (index into the scene's arms).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ShapeRef {
    /// Index into [`Scene::arms`].
    pub arm: usize,
    /// Index into that arm's [`crate::robot::Robot::shapes`].
    pub shape: usize,
}

/// Obstacle `index` of the scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ObstacleRef {
    /// Index into [`Scene::obstacles`].
    pub index: usize,
}

/// Either side of a pair: an arm's shape or an obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum VolumeRef {
    /// A shape of an arm.
    Shape(ShapeRef),
    /// A static obstacle.
    Obstacle(ObstacleRef),
}

/// A reference rendered with the names of its scene: `arm/shape` or the obstacle's name.
#[derive(Debug, Clone, Copy)]
pub struct Named<'s, R> {
    scene: &'s Scene,
    what: R,
}

impl ShapeRef {
    /// Renders as `arm/shape` (the names every output uses).
    pub fn name(self, scene: &Scene) -> Named<'_, ShapeRef> {
        Named { scene, what: self }
    }

    /// The order of the rendered names (`arm/shape` as a string), without building them:
    /// outputs sorted by name must keep that order.
    pub fn cmp_by_name(self, other: ShapeRef, scene: &Scene) -> Ordering {
        let bytes = |r: ShapeRef| {
            let arm = &scene.arms[r.arm];
            arm.name
                .bytes()
                .chain(std::iter::once(b'/'))
                .chain(arm.robot.shapes[r.shape].name.bytes())
        };
        bytes(self).cmp(bytes(other))
    }
}

impl ObstacleRef {
    /// Renders as the obstacle's name.
    pub fn name(self, scene: &Scene) -> Named<'_, ObstacleRef> {
        Named { scene, what: self }
    }
}

impl VolumeRef {
    /// Renders as `arm/shape` or the obstacle's name.
    pub fn name(self, scene: &Scene) -> Named<'_, VolumeRef> {
        Named { scene, what: self }
    }
}

impl fmt::Display for Named<'_, ShapeRef> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let arm = &self.scene.arms[self.what.arm];
        write!(f, "{}/{}", arm.name, arm.robot.shapes[self.what.shape].name)
    }
}

impl fmt::Display for Named<'_, ObstacleRef> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.scene.obstacles[self.what.index].name)
    }
}

impl fmt::Display for Named<'_, VolumeRef> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.what {
            VolumeRef::Shape(s) => s.name(self.scene).fmt(f),
            VolumeRef::Obstacle(o) => o.name(self.scene).fmt(f),
        }
    }
}
