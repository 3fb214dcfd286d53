//! The PLY encoding of a C-space's free nodes (binary little-endian, one vertex per free node).

use std::fmt::Write as _;

use super::CSpace;

/// Header and body of [`CSpace::write_ply`].
pub(super) fn encode(cspace: &CSpace) -> Vec<u8> {
    let dof = cspace.rule.dof;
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
        for v in cspace.tcp_m[node as usize] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&node.to_le_bytes());
        cspace.configuration_into(node, &mut q);
        for v in &q {
            out.extend_from_slice(&(*v as f32).to_le_bytes());
        }
    }
    out
}
