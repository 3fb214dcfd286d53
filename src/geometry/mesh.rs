//! Triangle meshes as plain data in one frame: the collision meshes of a link, as loaded from a
//! robot description. Fitting SSVs to them lives in `geometry::fit`; reading them from files
//! lives in `robot`.

use nalgebra::Point3;

/// An indexed triangle mesh (m). Triangles index into `vertices`; the loader has checked every
/// index is in range and every coordinate finite. Orientation and closedness are not assumed:
/// SSV fitting only needs the vertices' convex hull.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TriMesh {
    /// Vertex positions (m).
    pub vertices: Vec<Point3<f64>>,
    /// Vertex index triples.
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// True when the mesh has no triangle.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// The triangle `t` as three points.
    pub fn triangle(&self, t: usize) -> Option<[Point3<f64>; 3]> {
        let [a, b, c] = *self.triangles.get(t)?;
        Some([
            *self.vertices.get(a as usize)?,
            *self.vertices.get(b as usize)?,
            *self.vertices.get(c as usize)?,
        ])
    }
}
