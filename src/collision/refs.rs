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

#[cfg(test)]
mod tests {
    use super::*;

    /// Conflicts are sorted by the name of their first shape, as the plan file's strings were:
    /// the order must be the string order even where it differs from (arm, shape) order, e.g.
    /// arms `R` and `R-2` (`R-2/…` < `R/…` because `-` sorts before `/`).
    #[test]
    fn cmp_by_name_is_the_order_of_the_rendered_names() {
        let path =
            std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_workcell.toml");
        let mut scene = Scene::load(&path).expect("paper scene loads");
        scene.arms[0].name = "R".into();
        scene.arms[1].name = "R-2".into();
        let refs: Vec<ShapeRef> = (0..2)
            .flat_map(|arm| {
                (0..scene.arms[arm].robot.shapes.len()).map(move |shape| ShapeRef { arm, shape })
            })
            .collect();
        let mut tuple_order_differs = false;
        for &x in &refs {
            for &y in &refs {
                let by_string = x.name(&scene).to_string().cmp(&y.name(&scene).to_string());
                assert_eq!(x.cmp_by_name(y, &scene), by_string, "{x:?} vs {y:?}");
                tuple_order_differs |= x.cmp(&y) != by_string;
            }
        }
        assert!(
            tuple_order_differs,
            "the case the test is for did not occur"
        );
        assert_eq!(refs[0].name(&scene).to_string(), "R/base_column");
        let obstacle = VolumeRef::Obstacle(ObstacleRef { index: 0 });
        assert_eq!(obstacle.name(&scene).to_string(), scene.obstacles[0].name);
    }
}
