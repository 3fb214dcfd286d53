//! `plan --cspace-out DIR`: a C-space's free nodes as a binary little-endian PLY point cloud,
//! one vertex per free node. Owns the encoding; which nodes are free is `cspace`.

use std::fmt::Write as _;

use crate::cspace::CSpace;

/// The PLY file of `cspace`: the free nodes, in node order, each with `x y z` (flange origin,
/// m, world frame, float), `node` (uint) and `q1..qn` (joint values, rad, float).
/// Deterministic.
pub fn encode_ply(cspace: &CSpace) -> Vec<u8> {
    let dof = cspace.dof();
    let free = cspace.lattice.free_count();
    let mut header = String::new();
    header.push_str("ply\nformat binary_little_endian 1.0\n");
    header.push_str(
        "comment workcell C-space: free nodes, flange origin x y z (m, world frame), \
         lattice node, joint values q1.. (rad)\n",
    );
    let _ = writeln!(header, "comment arm {}", cspace.arm);
    let _ = writeln!(header, "element vertex {free}");
    for p in ["x", "y", "z"] {
        let _ = writeln!(header, "property float {p}");
    }
    header.push_str("property uint node\n");
    for j in 1..=dof {
        let _ = writeln!(header, "property float q{j}");
    }
    header.push_str("end_header\n");

    let mut out = Vec::with_capacity(header.len() + free * (16 + 4 * dof));
    out.extend_from_slice(header.as_bytes());
    let mut q = vec![0.0; dof];
    for (node, _) in cspace
        .lattice
        .free_mask()
        .iter()
        .enumerate()
        .filter(|(_, f)| **f)
    {
        let node = node as u32;
        // Stored as f32, so the round trip through f64 is exact.
        let tcp = cspace.tcp(node);
        for v in [tcp.x, tcp.y, tcp.z] {
            out.extend_from_slice(&(v as f32).to_le_bytes());
        }
        out.extend_from_slice(&node.to_le_bytes());
        cspace.configuration_into(node, &mut q);
        for v in &q {
            out.extend_from_slice(&(*v as f32).to_le_bytes());
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use super::*;
    use crate::cspace::BuildOptions;
    use crate::scene::Scene;

    /// The bytes read back by the PLY layout alone (ASCII header, then fixed-stride
    /// little-endian records): every vertex is a free node, in node order, with its TCP and
    /// full configuration.
    #[test]
    fn ply_parses_back() {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_workcell.toml");
        let scene = Scene::load(&path).expect("paper scene loads");
        let cspace = CSpace::build(&scene, 0, &BuildOptions::default()).expect("builds");
        let bytes = encode_ply(&cspace);

        let end = b"end_header\n";
        let at = bytes
            .windows(end.len())
            .position(|w| w == end)
            .expect("header end")
            + end.len();
        let header = std::str::from_utf8(&bytes[..at]).expect("ascii header");
        let mut lines = header.lines();
        assert_eq!(lines.next(), Some("ply"));
        assert_eq!(lines.next(), Some("format binary_little_endian 1.0"));
        assert!(header.contains("\ncomment arm 0\n"));
        let vertices: usize = header
            .lines()
            .find_map(|l| l.strip_prefix("element vertex "))
            .expect("vertex count")
            .parse()
            .expect("a number");
        let properties: Vec<&str> = header
            .lines()
            .filter_map(|l| l.strip_prefix("property "))
            .collect();
        assert!(vertices > 0);
        assert_eq!(vertices, cspace.stats.free);
        assert_eq!(
            properties,
            [
                "float x",
                "float y",
                "float z",
                "uint node",
                "float q1",
                "float q2",
                "float q3",
                "float q4",
                "float q5",
                "float q6"
            ]
        );
        let stride = 4 * properties.len();
        assert_eq!(bytes.len() - at, vertices * stride);

        let free: Vec<u32> = (0..cspace.lattice.len() as u32)
            .filter(|&n| cspace.lattice.free_mask()[n as usize])
            .collect();
        let word = |k: usize| -> [u8; 4] { bytes[at + 4 * k..at + 4 * k + 4].try_into().unwrap() };
        for (v, &node) in free.iter().enumerate() {
            let base = v * properties.len();
            assert_eq!(u32::from_le_bytes(word(base + 3)), node);
            let tcp = cspace.tcp(node);
            let xyz = [0, 1, 2].map(|k| f32::from_le_bytes(word(base + k)));
            assert_eq!(xyz, [tcp.x as f32, tcp.y as f32, tcp.z as f32]);
            for (j, q) in cspace.configuration(node).iter().enumerate() {
                assert_eq!(f32::from_le_bytes(word(base + 4 + j)), *q as f32);
            }
        }
    }
}
