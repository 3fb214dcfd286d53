//! Triangle meshes of simple solids, generated in code: the test data of SSV fitting (the
//! optimal SSV of each is known) and the meshes of generated test robots and benchmarks.

use std::collections::BTreeMap;

use nalgebra::{Point3, Vector3};

use crate::geometry::TriMesh;

/// A closed cylinder of `radius` and `length` (m) along z, centred at the origin: `segments`
/// vertices around each of `rings + 1` rings (at least 3 and 1), and a fan on each cap.
/// Every vertex lies on the cylinder's surface.
pub fn cylinder_mesh(radius: f64, length: f64, segments: usize, rings: usize) -> TriMesh {
    let segments = segments.max(3);
    let rings = rings.max(1);
    let mut m = TriMesh::default();
    for i in 0..=rings {
        let z = length * (i as f64 / rings as f64 - 0.5);
        for j in 0..segments {
            let a = std::f64::consts::TAU * j as f64 / segments as f64;
            m.vertices
                .push(Point3::new(radius * a.cos(), radius * a.sin(), z));
        }
    }
    let idx = |i: usize, j: usize| (i * segments + j % segments) as u32;
    for i in 0..rings {
        for j in 0..segments {
            m.triangles
                .push([idx(i, j), idx(i, j + 1), idx(i + 1, j + 1)]);
            m.triangles
                .push([idx(i, j), idx(i + 1, j + 1), idx(i + 1, j)]);
        }
    }
    let bottom = m.vertices.len() as u32;
    m.vertices.push(Point3::new(0.0, 0.0, -0.5 * length));
    m.vertices.push(Point3::new(0.0, 0.0, 0.5 * length));
    for j in 0..segments {
        m.triangles.push([bottom, idx(0, j + 1), idx(0, j)]);
        m.triangles
            .push([bottom + 1, idx(rings, j), idx(rings, j + 1)]);
    }
    m
}

/// A box of full edge lengths `size` (m) centred at the origin, each face an `n × n` grid of
/// quads (two triangles each): `12 n²` triangles.
pub fn box_mesh(size: [f64; 3], n: usize) -> TriMesh {
    let n = n.max(1);
    let mut m = TriMesh::default();
    let h = Vector3::new(size[0], size[1], size[2]) * 0.5;
    for axis in 0..3 {
        for sign in [-1.0, 1.0] {
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let base = m.vertices.len() as u32;
            for i in 0..=n {
                for j in 0..=n {
                    let mut p = Point3::origin();
                    p[axis] = sign * h[axis];
                    p[u] = h[u] * (2.0 * i as f64 / n as f64 - 1.0);
                    p[v] = h[v] * (2.0 * j as f64 / n as f64 - 1.0);
                    m.vertices.push(p);
                }
            }
            let at = |i: usize, j: usize| base + (i * (n + 1) + j) as u32;
            for i in 0..n {
                for j in 0..n {
                    m.triangles.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                    m.triangles.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
                }
            }
        }
    }
    m
}

/// An icosphere of `radius` (m) at the origin: the icosahedron with each triangle split in four
/// `subdivisions` times (`20 · 4^subdivisions` triangles), every vertex on the sphere.
pub fn icosphere_mesh(radius: f64, subdivisions: usize) -> TriMesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut verts: Vec<Vector3<f64>> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|v| Vector3::new(v[0], v[1], v[2]).normalize())
    .collect();
    let mut tris: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut mid: BTreeMap<(u32, u32), u32> = BTreeMap::new();
        let mut next = Vec::with_capacity(tris.len() * 4);
        for [a, b, c] in tris {
            let mut m = |x: u32, y: u32| {
                let key = (x.min(y), x.max(y));
                *mid.entry(key).or_insert_with(|| {
                    verts.push((verts[x as usize] + verts[y as usize]).normalize());
                    verts.len() as u32 - 1
                })
            };
            let (ab, bc, ca) = (m(a, b), m(b, c), m(c, a));
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        tris = next;
    }
    TriMesh {
        vertices: verts.iter().map(|v| Point3::from(v * radius)).collect(),
        triangles: tris,
    }
}

/// `mesh` moved by `offset` (m).
pub fn translated(mesh: &TriMesh, offset: Vector3<f64>) -> TriMesh {
    TriMesh {
        vertices: mesh.vertices.iter().map(|p| p + offset).collect(),
        triangles: mesh.triangles.clone(),
    }
}

/// Total triangle area (m²).
pub fn mesh_area(mesh: &TriMesh) -> f64 {
    (0..mesh.triangles.len())
        .filter_map(|t| mesh.triangle(t))
        .map(|[a, b, c]| 0.5 * (b - a).cross(&(c - a)).norm())
        .sum()
}
