//! Forward kinematics of the joints from one index on (the chain's suffix), for many
//! configurations that agree on the joints before it, four at a time in [`f64x4`] lanes: the
//! C-space builder's rows, along which only the last planning joint and the rule joints move.
//!
//! Every lane runs exactly the floating-point operations of
//! [`Robot::forward_kinematics_into`]: nalgebra's isometry product, quaternion product and
//! vector rotation written out in nalgebra's order, each operation rounded once (no fused
//! multiply-add, see [`super::lanes`]). So the link frames and the flange origin are bit for
//! bit those of a full evaluation, in the portable and the AVX2 compilation alike (the tests
//! compare them on random chains with and without `z` axes). The DH frames are not kept: one
//! is a link frame times its joint's fixed `parent_from_joint`, which the caller computes with
//! nalgebra when it needs one. The sines and cosines of the half angles come from the caller
//! (libm's `sin_cos` or the builder's tables of it), as the scalar chain gets them.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};

use super::Robot;
use super::lanes::{Simd, f64x4};

/// Lanes per group.
pub const LANES: usize = 4;

/// An isometry per lane: the rotation's quaternion as nalgebra stores it (`i, j, k, w`) and
/// the translation.
#[derive(Debug, Clone, Copy, Default)]
struct LaneIso {
    q: [f64x4; 4],
    t: [f64x4; 3],
}

impl LaneIso {
    #[inline(always)]
    fn splat(iso: &Isometry3<f64>) -> LaneIso {
        let c = &iso.rotation.as_ref().coords;
        let t = &iso.translation.vector;
        LaneIso {
            q: [c[0], c[1], c[2], c[3]].map(f64x4::splat),
            t: [t[0], t[1], t[2]].map(f64x4::splat),
        }
    }

    /// Lane `lane` as an isometry.
    #[inline]
    fn lane(&self, lane: usize) -> Isometry3<f64> {
        let [i, j, k, w] = self.q.map(|v| v.as_array()[lane]);
        let [x, y, z] = self.t.map(|v| v.as_array()[lane]);
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::new_unchecked(Quaternion::new(w, i, j, k)),
        )
    }
}

/// `a × b` as nalgebra's `Vector3::cross` computes it.
#[inline(always)]
fn cross(a: [f64x4; 3], b: [f64x4; 3]) -> [f64x4; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `UnitQuaternion * Vector3` as nalgebra computes it: `t = 2 (v × r)`, `t w + v × t + r`.
#[inline(always)]
fn rotate(q: &[f64x4; 4], r: [f64x4; 3]) -> [f64x4; 3] {
    let v = [q[0], q[1], q[2]];
    let c = cross(v, r);
    let t = [c[0] * 2.0, c[1] * 2.0, c[2] * 2.0];
    let u = cross(v, t);
    [
        t[0] * q[3] + u[0] + r[0],
        t[1] * q[3] + u[1] + r[1],
        t[2] * q[3] + u[2] + r[2],
    ]
}

/// `Quaternion * Quaternion` as nalgebra computes it (`[i, j, k, w]` order).
#[inline(always)]
fn quaternion_product(a: &[f64x4; 4], b: &[f64x4; 4]) -> [f64x4; 4] {
    let w = a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2];
    let i = a[3] * b[0] + a[0] * b[3] + a[1] * b[2] - a[2] * b[1];
    let j = a[3] * b[1] - a[0] * b[2] + a[1] * b[3] + a[2] * b[0];
    let k = a[3] * b[2] + a[0] * b[1] - a[1] * b[0] + a[2] * b[3];
    [i, j, k, w]
}

/// `Isometry3 * Isometry3` as nalgebra computes it.
#[inline(always)]
fn product(a: &LaneIso, b: &LaneIso) -> LaneIso {
    let shift = rotate(&a.q, b.t);
    LaneIso {
        q: quaternion_product(&a.q, &b.q),
        t: [a.t[0] + shift[0], a.t[1] + shift[1], a.t[2] + shift[2]],
    }
}

/// [`super::joint_turned`] per lane, with the half angle's `(sin, cos)`.
#[inline(always)]
fn turned(frame: &LaneIso, axis: &[f64; 3], axis_is_z: bool, s: f64x4, c: f64x4) -> LaneIso {
    let r = &frame.q;
    let q = if axis_is_z {
        [
            r[0] * c + r[1] * s,
            r[1] * c - r[0] * s,
            r[2] * c + r[3] * s,
            r[3] * c - r[2] * s,
        ]
    } else {
        quaternion_product(r, &[axis[0] * s, axis[1] * s, axis[2] * s, c])
    };
    LaneIso { q, t: frame.t }
}

/// The suffix frames of up to `len` configurations (see the module docs), kept for reading
/// node by node. Reused between rows: [`SuffixFrames::compute`] allocates only when a row is
/// longer than any before.
#[derive(Debug, Default)]
pub struct SuffixFrames {
    first: usize,
    n: usize,
    /// Per group of [`LANES`] nodes: links `first + 1 ..= n`.
    frames: Vec<LaneIso>,
    /// Per group: the flange origin.
    tcp: Vec<[f64x4; 3]>,
    /// Scratch: the suffix joints' constants, splatted, and whether their axis is `z`.
    parent_from_joint: Vec<LaneIso>,
    axis_is_z: Vec<bool>,
}

impl SuffixFrames {
    /// Frames per group.
    fn per_group(&self) -> usize {
        (self.n - self.first).max(1)
    }

    /// Computes the frames of `len` configurations whose joints before `first` agree:
    /// `start` is their common `world_from_dh[first]` (or `world_from_link[n]` when `first ==
    /// n`), and `sin[(i − first) · stride + k]`, `cos[..]` the sine and cosine of joint `i`'s
    /// half angle `0.5 · (q_i + offset_i)` at configuration `k`, `i` in `first..n`; `stride`
    /// is `len` rounded up to a multiple of [`LANES`] (the padding lanes' frames are never
    /// read, any finite value will do).
    ///
    /// # Panics
    /// If `first > robot.dof()` or `sin` or `cos` is shorter than `(n − first) · stride`.
    pub fn compute(
        &mut self,
        robot: &Robot,
        simd: Simd,
        first: usize,
        start: &Isometry3<f64>,
        (sin, cos): (&[f64], &[f64]),
        len: usize,
    ) {
        let n = robot.dof();
        let stride = len.next_multiple_of(LANES);
        assert!(first <= n && sin.len().min(cos.len()) >= (n - first) * stride);
        self.first = first;
        self.n = n;
        let groups = len.div_ceil(LANES);
        let per = self.per_group();
        self.frames.resize(groups * per, LaneIso::default());
        self.tcp.resize(groups, [f64x4::ZERO; 3]);
        self.parent_from_joint.clear();
        self.parent_from_joint.extend(
            robot.joints[first..]
                .iter()
                .map(|j| LaneIso::splat(&j.parent_from_joint)),
        );
        self.axis_is_z.clear();
        self.axis_is_z
            .extend(robot.joints[first..].iter().map(super::Joint::axis_is_z));
        match simd {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `Simd::Avx2` is only ever made by `Simd::detect` on a CPU with AVX2.
            Simd::Avx2 => unsafe { self.groups_avx2(robot, start, (sin, cos), stride) },
            _ => self.groups(robot, start, (sin, cos), stride),
        }
    }

    /// [`SuffixFrames::groups`] compiled for AVX2.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline(never)]
    unsafe fn groups_avx2(
        &mut self,
        robot: &Robot,
        start: &Isometry3<f64>,
        half: (&[f64], &[f64]),
        stride: usize,
    ) {
        self.groups(robot, start, half, stride);
    }

    /// Every group of [`SuffixFrames::compute`].
    #[inline(always)]
    fn groups(
        &mut self,
        robot: &Robot,
        start: &Isometry3<f64>,
        (sin, cos): (&[f64], &[f64]),
        stride: usize,
    ) {
        let per = self.per_group();
        let start = LaneIso::splat(start);
        let flange = LaneIso::splat(&robot.link_n_from_flange);
        let joints = &robot.joints[self.first..];
        for (g, (frames, tcp)) in self
            .frames
            .chunks_exact_mut(per)
            .zip(self.tcp.iter_mut())
            .enumerate()
        {
            let mut link = start;
            for (r, joint) in joints.iter().enumerate() {
                let world_from_joint = if r == 0 {
                    start
                } else {
                    product(&link, &self.parent_from_joint[r])
                };
                let at = r * stride + g * LANES;
                // One bounds check and one load per vector (four indexed loads had 1.4 % of
                // the C-space build's instructions).
                let lanes = |v: &[f64]| {
                    let mut x = [0.0; LANES];
                    x.copy_from_slice(&v[at..at + LANES]);
                    f64x4::from(x)
                };
                let (s, c) = (lanes(sin), lanes(cos));
                let axis = joint.axis.as_ref();
                let axis = [axis.x, axis.y, axis.z];
                link = turned(&world_from_joint, &axis, self.axis_is_z[r], s, c);
                frames[r] = link;
            }
            let shift = rotate(&link.q, flange.t);
            *tcp = [
                link.t[0] + shift[0],
                link.t[1] + shift[1],
                link.t[2] + shift[2],
            ];
        }
    }

    /// `world_from_link[l]` of configuration `k`, `l` in `first + 1 ..= n`.
    #[inline]
    pub fn link(&self, k: usize, l: usize) -> Isometry3<f64> {
        self.frames[(k / LANES) * self.per_group() + (l - self.first - 1)].lane(k % LANES)
    }

    /// The flange origin of configuration `k` in the world frame.
    #[inline]
    pub fn tcp(&self, k: usize) -> Vector3<f64> {
        let p = &self.tcp[k / LANES];
        let lane = k % LANES;
        Vector3::new(
            p[0].as_array()[lane],
            p[1].as_array()[lane],
            p[2].as_array()[lane],
        )
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{Unit, Vector3};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::super::Kinematics;
    use super::super::test_support::{kuka_toml, kuka_urdf};
    use super::*;

    fn bits(iso: &Isometry3<f64>) -> [u64; 7] {
        let c = &iso.rotation.as_ref().coords;
        let t = &iso.translation.vector;
        [c[0], c[1], c[2], c[3], t[0], t[1], t[2]].map(f64::to_bits)
    }

    /// The shipped robots (all axes `z`) and copies with random joint origins and axes (the
    /// general quaternion product).
    fn robots(rng: &mut ChaCha8Rng) -> Vec<Robot> {
        let mut all = Vec::new();
        for path in [kuka_toml(), kuka_urdf()] {
            let robot = Robot::from_file(&path).expect("shipped robot");
            let mut tilted = robot.clone();
            for joint in &mut tilted.joints {
                let axis = Vector3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                );
                joint.axis = Unit::new_normalize(axis + Vector3::new(0.0, 0.0, 1e-3));
                let turn = Vector3::new(rng.random(), rng.random(), rng.random()) * 2.0;
                joint.parent_from_joint = Isometry3::new(
                    Vector3::new(rng.random(), rng.random(), rng.random()) - Vector3::repeat(0.5),
                    turn,
                );
            }
            all.push(robot);
            all.push(tilted);
        }
        all
    }

    /// Every link frame and the flange origin equal a full `forward_kinematics_into` bit for bit,
    /// for every suffix start, row length (partial groups too) and instruction set.
    #[test]
    fn suffix_frames_equal_full_forward_kinematics_bit_for_bit() {
        let seed = 0x5f_f1c5;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let world_from_base = Isometry3::new(Vector3::new(0.3, -0.2, 0.1), Vector3::z() * 0.7);
        let mut compared = 0usize;
        for robot in robots(&mut rng) {
            let n = robot.dof();
            for first in 0..=n {
                for len in [1usize, 3, 4, 5, 9, 16] {
                    let shared: Vec<f64> = robot
                        .joints
                        .iter()
                        .map(|j| rng.random_range(j.lower_rad..=j.upper_rad))
                        .collect();
                    let qs: Vec<Vec<f64>> = (0..len)
                        .map(|_| {
                            let mut q = shared.clone();
                            for (qi, j) in q.iter_mut().zip(&robot.joints).skip(first) {
                                *qi = rng.random_range(j.lower_rad..=j.upper_rad);
                            }
                            q
                        })
                        .collect();
                    let kins: Vec<Kinematics> = qs
                        .iter()
                        .map(|q| robot.forward_kinematics(&world_from_base, q).expect("fk"))
                        .collect();
                    let start = if first < n {
                        kins[0].world_from_dh[first]
                    } else {
                        kins[0].world_from_link[n]
                    };
                    // Joint-major, padded to whole groups with a finite value.
                    let stride = len.next_multiple_of(LANES);
                    let (mut sin, mut cos) = (vec![0.5; n * stride], vec![0.5; n * stride]);
                    for (k, q) in qs.iter().enumerate() {
                        for i in first..n {
                            let (s, c) = (0.5 * (q[i] + robot.joints[i].offset_rad)).sin_cos();
                            sin[(i - first) * stride + k] = s;
                            cos[(i - first) * stride + k] = c;
                        }
                    }
                    for simd in Simd::available() {
                        let mut frames = SuffixFrames::default();
                        frames.compute(&robot, simd, first, &start, (&sin, &cos), len);
                        for (k, kin) in kins.iter().enumerate() {
                            let context = format!(
                                "seed {seed:#x}, {simd:?}, first {first}, len {len}, node {k}"
                            );
                            for l in first + 1..=n {
                                let got = bits(&frames.link(k, l));
                                assert_eq!(
                                    got,
                                    bits(&kin.world_from_link[l]),
                                    "link {l}, {context}"
                                );
                            }
                            let tcp = frames.tcp(k).map(f64::to_bits);
                            let want = kin.world_from_flange.translation.vector.map(f64::to_bits);
                            assert_eq!(tcp, want, "flange origin, {context}");
                            compared += 1;
                        }
                    }
                }
            }
        }
        assert!(compared > 1000, "{compared} configurations compared");
    }
}
