//! The Rapier (f64) world of one scene: each arm a multibody with a fixed root at
//! `world_from_base` and one revolute joint per joint, built so that Rapier's link poses are our
//! forward kinematics; link and obstacle colliders are the same SSVs. Owns the Rapier handles and
//! the conversions to and from nalgebra; it does not judge contacts (that is `monitor`).
//!
//! Joint frames: Rapier turns a revolute multibody joint about the local X axis, as
//! `parent_from_child = frame1 · Rx(θ) · frame2⁻¹`. Our joint is
//! `parent_from_child = parent_from_joint · Rot(axis, q + offset)`. With `F` any rotation taking X
//! to `axis`, `Rot(axis, φ) = F · Rx(φ) · F⁻¹`, so `frame1 = parent_from_joint · F`,
//! `frame2 = F` and the Rapier coordinate is `θ = q + offset`.
//!
//! Contacts: all colliders are monitor-only (`solver_groups(none)`: contacts are computed,
//! no impulses). Adjacent links never touch in Rapier (`contacts_enabled(false)` on every
//! joint). Self-contacts are on in Rapier only for the link pairs our model checks
//! (non-adjacent, not an allowed pair), selected with one collision-group bit per link; the
//! overlapping pairs our model allows would otherwise report contacts all the time. When the
//! scene has more links than the 31 group bits can name, Rapier self-contacts are off and self
//! clearance is judged by the SSV monitor alone.

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::dynamics::{
    GenericJointBuilder, JointAxesMask, JointAxis, MotorModel, RigidBodyBuilder, RigidBodyHandle,
};
use rapier3d_f64::geometry::{
    ActiveCollisionTypes, ColliderBuilder, Group, InteractionGroups, InteractionTestMode,
    PairContacts,
};
use rapier3d_f64::math::{Pose, Rotation, Vector};
use rapier3d_f64::pipeline::PhysicsWorld;

use crate::geometry::Ssv;
use crate::scene::Scene;

use super::SimError;

/// Group bit of the obstacles; arms use bits 0.. for their links.
const OBSTACLE_BIT: u32 = 1 << 31;

/// Collider density (kg/m³): the SSV envelopes of a cast arm are mostly air, so less than
/// aluminium. Only servo mode feels masses.
pub const LINK_DENSITY_KG_M3: f64 = 500.0;

/// How the joints are driven.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Drive {
    /// Kinematic multibody joints: the replay sets each joint's generalized velocity so that the
    /// coordinates land exactly on the planned ones at the end of every step.
    Kinematic,
    /// Dynamic multibody under gravity with one position motor per joint.
    Servo(ServoGains),
}

/// Position-motor gains of servo mode (Rapier's acceleration-based motor model, so the gains do
/// not depend on link inertia): each joint is pulled towards the next sampled planned angle
/// with the planned velocity as feed-forward, with stiffness `stiffness` (1/s²) and damping
/// `damping` (1/s), and its generalized force clamped to `max_force` (N·m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoGains {
    /// Stiffness (1/s²) of the joint PD loop.
    pub stiffness: f64,
    /// Damping (1/s) of the joint PD loop.
    pub damping: f64,
    /// Per-joint torque limit (N·m); `None` uses the joint's `effort_nm` times `effort_scale`
    /// (no limit when the robot file gives no effort).
    pub max_force: Option<f64>,
    /// Factor on each joint's `effort_nm` that gives its torque limit when `max_force` is `None`.
    pub effort_scale: f64,
}

impl Default for ServoGains {
    fn default() -> Self {
        // FACTS.md measured k 1e6, c 2e3 as the best tracking at 240 Hz; with the robot file's
        // efforts as torque limits (scale 1) the paper plan tracks within about 5 mrad / 5 mm.
        ServoGains {
            stiffness: 1e6,
            damping: 2e3,
            max_force: None,
            effort_scale: 1.0,
        }
    }
}

/// Who a collider stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum ColliderOwner {
    /// `scene.arms[arm].robot.shapes[shape]`.
    Arm {
        /// Scene arm index.
        arm: usize,
        /// Shape index in that arm's robot.
        shape: usize,
    },
    /// `scene.obstacles[index]`.
    Obstacle {
        /// Scene obstacle index.
        index: usize,
    },
}

impl ColliderOwner {
    fn encode(self) -> u128 {
        match self {
            ColliderOwner::Arm { arm, shape } => (1 << 96) | ((arm as u128) << 32) | shape as u128,
            ColliderOwner::Obstacle { index } => (2 << 96) | index as u128,
        }
    }

    fn decode(data: u128) -> Option<ColliderOwner> {
        let low = (data & 0xffff_ffff) as usize;
        match data >> 96 {
            1 => Some(ColliderOwner::Arm {
                arm: ((data >> 32) & 0xffff_ffff) as usize,
                shape: low,
            }),
            2 => Some(ColliderOwner::Obstacle { index: low }),
            _ => None,
        }
    }
}

/// One touching collider pair from Rapier's narrow phase: a manifold point with `dist <= 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RapierContact {
    /// Ordered so that `a <= b`.
    pub a: ColliderOwner,
    /// Owner of the second collider.
    pub b: ColliderOwner,
    /// Deepest penetration among the pair's points (m, >= 0).
    pub depth_m: f64,
    /// The deepest point on `a`, in the world frame.
    pub point_in_world: Point3<f64>,
}

struct SimArm {
    /// `dof + 1` link bodies; `[0]` is the fixed root.
    bodies: Vec<RigidBodyHandle>,
    offsets_rad: Vec<f64>,
    /// Kinematic drive: the generalized displacement of the current step (reused buffer).
    displacement: Vec<f64>,
    /// Kinematic drive: the multibody's link poses after the current step, in link order
    /// (reused buffer).
    world_from_link: Vec<Pose>,
}

/// A scene in Rapier. Field `physics` is public for benches and tests that reach into Rapier.
pub struct SimWorld {
    /// The Rapier world: bodies, colliders, joints and pipeline.
    pub physics: PhysicsWorld,
    arms: Vec<SimArm>,
    /// Whether Rapier computes the self-contacts of our checked pairs (see the module doc).
    pub rapier_self_contacts: bool,
    /// How the joints are driven; [`SimWorld::step`] integrates kinematic joints itself.
    drive: Drive,
}

pub fn pose_from_isometry(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.as_ref();
    Pose::from_parts(
        Vector::new(t.x, t.y, t.z),
        Rotation::from_xyzw(q.i, q.j, q.k, q.w),
    )
}

pub fn isometry_from_pose(pose: &Pose) -> Isometry3<f64> {
    let (t, r) = (pose.translation, pose.rotation);
    Isometry3::from_parts(
        Translation3::new(t.x, t.y, t.z),
        UnitQuaternion::new_normalize(Quaternion::new(r.w, r.x, r.y, r.z)),
    )
}

fn vector(p: &Point3<f64>) -> Vector {
    Vector::new(p.x, p.y, p.z)
}

/// A rotation taking the X axis to `axis` (unit).
fn x_to(axis: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::x(), axis).unwrap_or_else(|| {
        // Antiparallel: half a turn about Z.
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    })
}

/// The collider of one SSV given in some frame `f` (its pose in the body / world is `f`).
fn collider(ssv: &Ssv) -> ColliderBuilder {
    match ssv {
        Ssv::Point(p) => {
            ColliderBuilder::ball(p.radius).position(Pose::from_translation(vector(&p.center)))
        }
        Ssv::Line(l) if (l.b - l.a).norm() < 1e-12 => {
            ColliderBuilder::ball(l.radius).position(Pose::from_translation(vector(&l.a)))
        }
        Ssv::Line(l) => {
            ColliderBuilder::capsule_from_endpoints(vector(&l.a), vector(&l.b), l.radius)
        }
        Ssv::Rect(r) => {
            let n = r.axes[0].cross(&r.axes[1]);
            let m = nalgebra::Matrix3::from_columns(&[r.axes[0], r.axes[1], n]);
            let rotation = UnitQuaternion::from_matrix(&m);
            let iso = Isometry3::from_parts(Translation3::from(r.center.coords), rotation);
            ColliderBuilder::round_cuboid(r.half_extents[0], r.half_extents[1], 0.0, r.radius)
                .position(pose_from_isometry(&iso))
        }
    }
}

fn common(
    builder: ColliderBuilder,
    owner: ColliderOwner,
    groups: InteractionGroups,
) -> ColliderBuilder {
    builder
        .user_data(owner.encode())
        .collision_groups(groups)
        .solver_groups(InteractionGroups::none())
        .active_collision_types(ActiveCollisionTypes::all())
        .density(LINK_DENSITY_KG_M3)
}

/// Integration-parameters phase of [`SimWorld::new`]: an empty world with gravity only in
/// servo mode, the step `dt_s`, and in kinematic mode the cheap solver settings below.
fn physics_world(drive: Drive, dt_s: f64) -> PhysicsWorld {
    let mut physics = PhysicsWorld {
        gravity: match drive {
            Drive::Kinematic => Vector::ZERO,
            Drive::Servo(_) => Vector::new(0.0, 0.0, -9.81),
        },
        ..PhysicsWorld::default()
    };
    physics.integration_parameters.dt = dt_s;
    physics.integration_parameters.contact_recycling = false;
    if drive == Drive::Kinematic {
        // Nothing is solved: the joints are kinematic and every contact is monitor-only, so
        // one solver iteration does. The monitor reads only manifold points with
        // `dist <= 0`; a 2 mm prediction distance (default 2 cm) keeps fewer near pairs in
        // the narrow phase without losing any touching one. Together 50 -> 15 µs per step.
        physics.integration_parameters.num_solver_iterations = 1;
        physics
            .integration_parameters
            .num_internal_stabilization_iterations = 0;
        physics
            .integration_parameters
            .normalized_prediction_distance = 0.002;
    }
    physics
}

/// Contact filtering: one collision-group bit per link of every arm, in arm order, while they
/// fit below [`OBSTACLE_BIT`] (see the module doc).
struct LinkGroups {
    /// The first bit of each arm's link 0.
    first_bit: Vec<usize>,
    /// Whether every link has its own bit, so Rapier can compute our checked self pairs.
    rapier_self_contacts: bool,
}

impl LinkGroups {
    fn new(scene: &Scene) -> LinkGroups {
        let total_links: usize = scene.arms.iter().map(|a| a.robot.dof() + 1).sum();
        let mut first_bit = Vec::with_capacity(scene.arms.len());
        let mut next = 0usize;
        for arm in &scene.arms {
            first_bit.push(next);
            next += arm.robot.dof() + 1;
        }
        LinkGroups {
            first_bit,
            rapier_self_contacts: total_links <= 31,
        }
    }

    /// The bit of `link` of `arm`, or none past the 31 arm bits.
    fn bit(&self, arm: usize, link: usize) -> u32 {
        let b = self.first_bit[arm] + link;
        if b < 31 { 1 << b } else { 0 }
    }

    /// The groups of `link` of arm `a`: it meets the obstacles, every link of the other arms
    /// and, with Rapier self-contacts on, the links of its own arm joined to it by a checked
    /// shape pair in `pairs`.
    fn link(
        &self,
        scene: &Scene,
        a: usize,
        link: usize,
        pairs: &[(usize, usize)],
    ) -> InteractionGroups {
        let robot = &scene.arms[a].robot;
        let mut filter = OBSTACLE_BIT;
        for (b, other) in scene.arms.iter().enumerate().filter(|(b, _)| *b != a) {
            for l in 0..=other.robot.dof() {
                filter |= self.bit(b, l);
            }
        }
        if self.rapier_self_contacts {
            for &(i, j) in pairs {
                let (li, lj) = (robot.shapes[i].link, robot.shapes[j].link);
                if li == link {
                    filter |= self.bit(a, lj);
                } else if lj == link {
                    filter |= self.bit(a, li);
                }
            }
        }
        InteractionGroups::new(
            Group::from_bits_truncate(self.bit(a, link)),
            Group::from_bits_truncate(filter),
            InteractionTestMode::And,
        )
    }
}

/// Obstacles phase of [`SimWorld::new`]: one fixed collider per obstacle, meeting every arm
/// link and no other obstacle.
fn add_obstacles(physics: &mut PhysicsWorld, scene: &Scene) {
    let all_arm_bits: u32 = !OBSTACLE_BIT;
    for (o, obstacle) in scene.obstacles.iter().enumerate() {
        let groups = InteractionGroups::new(
            Group::from_bits_truncate(OBSTACLE_BIT),
            Group::from_bits_truncate(all_arm_bits),
            InteractionTestMode::And,
        );
        let c = common(
            collider(&obstacle.ssv),
            ColliderOwner::Obstacle { index: o },
            groups,
        );
        physics.colliders.insert(c);
    }
}

/// Bodies-and-colliders phase of [`SimWorld::new`] for arm `a` at `q0`: inserts its
/// `dof + 1` link bodies at their forward-kinematics poses (link 0 fixed), each followed by
/// its shapes' colliders, and returns the body handles in link order.
fn add_links(
    physics: &mut PhysicsWorld,
    scene: &Scene,
    groups: &LinkGroups,
    a: usize,
    q0: &[f64],
) -> Result<Vec<RigidBodyHandle>, SimError> {
    let arm = &scene.arms[a];
    let robot = &arm.robot;
    let dof = robot.dof();
    let kin = robot
        .forward_kinematics(&arm.world_from_base, q0)
        .map_err(|_| {
            SimError::Plan(crate::plan::PlanError::Mismatch {
                field: format!("arms[{a}].joints_rad[0]"),
                found: format!("{} values", q0.len()),
                expected: format!("{dof} joints"),
            })
        })?;
    // Link-level self filter: links i and j collide iff some checked shape pair joins them.
    let pairs = robot.self_collision_pairs();
    let mut bodies = Vec::with_capacity(dof + 1);
    for link in 0..=dof {
        let builder = if link == 0 {
            RigidBodyBuilder::fixed()
        } else {
            // A small extra mass keeps shapeless links well defined for the solver.
            RigidBodyBuilder::dynamic()
                .additional_mass(0.1)
                .can_sleep(false)
        };
        let handle = physics
            .bodies
            .insert(builder.pose(pose_from_isometry(&kin.world_from_link[link])));
        bodies.push(handle);
        let link_groups = groups.link(scene, a, link, &pairs);
        for (s, shape) in robot
            .shapes
            .iter()
            .enumerate()
            .filter(|(_, s)| s.link == link)
        {
            let c = common(
                collider(&shape.ssv),
                ColliderOwner::Arm { arm: a, shape: s },
                link_groups,
            );
            physics
                .colliders
                .insert_with_parent(c, handle, &mut physics.bodies);
        }
    }
    Ok(bodies)
}

/// Joints phase of [`SimWorld::new`]: one revolute multibody joint per joint of `arm`
/// between consecutive `bodies` (frames as in the module doc, adjacent contacts off),
/// kinematic or with a position motor held at `q0`.
fn add_joints(
    physics: &mut PhysicsWorld,
    arm: &crate::scene::Arm,
    drive: Drive,
    bodies: &[RigidBodyHandle],
    q0: &[f64],
) -> Result<(), SimError> {
    for (j, joint) in arm.robot.joints.iter().enumerate() {
        let f = x_to(joint.axis.as_ref());
        let frame1 = joint.parent_from_joint * Isometry3::from_parts(Translation3::identity(), f);
        let frame2 = Isometry3::from_parts(Translation3::identity(), f);
        let mut builder = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
            .local_frame1(pose_from_isometry(&frame1))
            .local_frame2(pose_from_isometry(&frame2))
            .contacts_enabled(false);
        let inserted = match drive {
            Drive::Kinematic => physics.multibody_joints.insert_kinematic(
                bodies[j],
                bodies[j + 1],
                builder.build(),
                true,
            ),
            Drive::Servo(g) => {
                let max_force = g
                    .max_force
                    .or(joint.effort_nm.map(|e| e * g.effort_scale))
                    .unwrap_or(f64::MAX);
                builder = builder
                    .motor_model(JointAxis::AngX, MotorModel::AccelerationBased)
                    .motor_position(
                        JointAxis::AngX,
                        q0[j] + joint.offset_rad,
                        g.stiffness,
                        g.damping,
                    )
                    .motor_max_force(JointAxis::AngX, max_force);
                physics
                    .multibody_joints
                    .insert(bodies[j], bodies[j + 1], builder.build(), true)
            }
        };
        if inserted.is_none() {
            return Err(SimError::JointRejected {
                arm: arm.name.clone(),
                joint: j + 1,
            });
        }
    }
    Ok(())
}

impl SimWorld {
    /// Builds the world with every arm at `configurations[arm]` (rad) and the physics step `dt_s`.
    ///
    /// Phases, in the order Rapier sees them (insertion order fixes the handles, and with them
    /// the replay's bit-for-bit results): the integration parameters, the obstacle colliders,
    /// then per arm its link bodies with their colliders and its joints, and last each arm's
    /// multibody settled at its configuration.
    pub fn new(
        scene: &Scene,
        configurations: &[Vec<f64>],
        drive: Drive,
        dt_s: f64,
    ) -> Result<SimWorld, SimError> {
        let mut physics = physics_world(drive, dt_s);
        let groups = LinkGroups::new(scene);
        add_obstacles(&mut physics, scene);
        let mut arms = Vec::with_capacity(scene.arms.len());
        for (a, arm) in scene.arms.iter().enumerate() {
            let dof = arm.robot.dof();
            let q0 = configurations
                .get(a)
                .cloned()
                .unwrap_or_else(|| vec![0.0; dof]);
            let bodies = add_links(&mut physics, scene, &groups, a, &q0)?;
            add_joints(&mut physics, arm, drive, &bodies, &q0)?;
            arms.push(SimArm {
                bodies,
                offsets_rad: arm.robot.joints.iter().map(|j| j.offset_rad).collect(),
                displacement: vec![0.0; dof],
                world_from_link: Vec::with_capacity(dof + 1),
            });
        }
        let mut world = SimWorld {
            physics,
            arms,
            rapier_self_contacts: groups.rapier_self_contacts,
            drive,
        };
        world.settle(configurations);
        Ok(world)
    }

    /// Last phase of [`SimWorld::new`]: sets Rapier self-contacts on each multibody, fixes its
    /// number of dofs and poses it at `configurations[arm]` (zeros when not given).
    fn settle(&mut self, configurations: &[Vec<f64>]) {
        let self_contacts = self.rapier_self_contacts;
        for a in 0..self.arms.len() {
            if let Some(mb) = self.multibody_mut(a) {
                mb.set_self_contacts_enabled(self_contacts);
            }
            // Fixes the number of dofs (a fresh fixed-root multibody reports 12).
            self.forward_kinematics(a);
            let dof = self.arms[a].offsets_rad.len();
            let q0 = configurations
                .get(a)
                .cloned()
                .unwrap_or_else(|| vec![0.0; dof]);
            self.set_configuration(a, &q0);
        }
    }

    /// Number of arms.
    pub fn arm_count(&self) -> usize {
        self.arms.len()
    }

    fn multibody_mut(&mut self, arm: usize) -> Option<&mut rapier3d_f64::dynamics::Multibody> {
        let body = *self.arms.get(arm)?.bodies.get(1)?;
        let link = *self.physics.multibody_joints.rigid_body_link(body)?;
        self.physics
            .multibody_joints
            .get_multibody_mut(link.multibody)
    }

    fn multibody(&self, arm: usize) -> Option<&rapier3d_f64::dynamics::Multibody> {
        let body = *self.arms.get(arm)?.bodies.get(1)?;
        let link = *self.physics.multibody_joints.rigid_body_link(body)?;
        self.physics.multibody_joints.get_multibody(link.multibody)
    }

    /// Generalized-coordinate index of joint `j` (0-based) of `arm`, and its multibody link id.
    fn assembly(&self, arm: usize, j: usize) -> Option<(usize, usize)> {
        let body = *self.arms.get(arm)?.bodies.get(j + 1)?;
        let link = *self.physics.multibody_joints.rigid_body_link(body)?;
        let mb = self
            .physics
            .multibody_joints
            .get_multibody(link.multibody)?;
        Some((mb.link(link.id)?.assembly_id(), link.id))
    }

    fn forward_kinematics(&mut self, arm: usize) {
        let PhysicsWorld {
            multibody_joints,
            bodies,
            ..
        } = &mut self.physics;
        let Some(&body) = self.arms.get(arm).and_then(|a| a.bodies.get(1)) else {
            return;
        };
        let Some(link) = multibody_joints.rigid_body_link(body).copied() else {
            return;
        };
        if let Some(mb) = multibody_joints.get_multibody_mut(link.multibody) {
            mb.forward_kinematics(bodies, true);
            mb.update_rigid_bodies(bodies, true);
        }
    }

    /// Joint values (rad) of `arm` as Rapier holds them.
    pub fn joint_positions(&self, arm: usize) -> Vec<f64> {
        let Some(a) = self.arms.get(arm) else {
            return Vec::new();
        };
        (0..a.offsets_rad.len())
            .map(|j| {
                let coords = self
                    .assembly(arm, j)
                    .and_then(|(_, id)| self.multibody(arm)?.link(id))
                    .map_or(f64::NAN, |l| l.joint().coords()[3]);
                coords - a.offsets_rad[j]
            })
            .collect()
    }

    /// Joint velocities (rad/s) of `arm`.
    pub fn joint_velocities(&self, arm: usize) -> Vec<f64> {
        let n = self.arms.get(arm).map_or(0, |a| a.offsets_rad.len());
        (0..n)
            .map(|j| {
                self.assembly(arm, j)
                    .and_then(|(i, _)| Some(self.multibody(arm)?.generalized_velocity()[i]))
                    .unwrap_or(f64::NAN)
            })
            .collect()
    }

    /// Teleports `arm` to `q` (rad): coordinates, link poses and rigid bodies, velocities zero.
    pub fn set_configuration(&mut self, arm: usize, q: &[f64]) {
        let current = self.joint_positions(arm);
        let Some(offsets) = self.arms.get(arm).map(|a| a.offsets_rad.len()) else {
            return;
        };
        let indices: Vec<Option<usize>> = (0..offsets)
            .map(|j| self.assembly(arm, j).map(|x| x.0))
            .collect();
        if let Some(mb) = self.multibody_mut(arm) {
            let mut disp = vec![0.0; mb.ndofs()];
            for (j, idx) in indices.iter().enumerate() {
                if let (Some(i), Some(target), Some(now)) = (idx, q.get(j), current.get(j))
                    && *i < disp.len()
                {
                    disp[*i] = target - now;
                }
            }
            mb.apply_displacements(&disp);
            mb.generalized_velocity_mut().fill(0.0);
        }
        self.forward_kinematics(arm);
    }

    /// Sets the generalized velocity (rad/s) of every joint of `arm` (kinematic drive).
    pub fn set_joint_velocities(&mut self, arm: usize, qdot: &[f64]) {
        let n = self.arms.get(arm).map_or(0, |a| a.offsets_rad.len());
        let indices: Vec<Option<usize>> =
            (0..n).map(|j| self.assembly(arm, j).map(|x| x.0)).collect();
        if let Some(mb) = self.multibody_mut(arm) {
            let mut v = mb.generalized_velocity_mut();
            for (idx, w) in indices.iter().zip(qdot) {
                if let Some(i) = idx
                    && *i < v.len()
                {
                    v[*i] = *w;
                }
            }
        }
    }

    /// Sets each servo motor's position target (rad) and velocity feed-forward (rad/s).
    pub fn set_motor_targets(&mut self, arm: usize, q: &[f64], qdot: &[f64], gains: &ServoGains) {
        let Some(a) = self.arms.get(arm) else {
            return;
        };
        let offsets = a.offsets_rad.clone();
        let bodies = a.bodies.clone();
        for (j, ((target, w), off)) in q.iter().zip(qdot).zip(&offsets).enumerate() {
            let Some(link) = self
                .physics
                .multibody_joints
                .rigid_body_link(bodies[j + 1])
                .copied()
            else {
                continue;
            };
            if let Some(mb) = self
                .physics
                .multibody_joints
                .get_multibody_mut(link.multibody)
                && let Some(l) = mb.link_mut(link.id)
            {
                l.joint.data.set_motor(
                    JointAxis::AngX,
                    target + off,
                    *w,
                    gains.stiffness,
                    gains.damping,
                );
            }
        }
    }

    /// One physics step of `dt_s`: Rapier's collision detection on the current poses, then the
    /// joints move on by their generalized velocities times `dt_s`.
    ///
    /// Servo drive: Rapier's full step. Kinematic drive: the same result without Rapier's
    /// dynamics. Every joint is position-driven and every contact is monitor-only, so the
    /// velocity solver (multibody mass matrix, accelerations, islands, CCD) cannot move
    /// anything: it hands the joint velocities back unchanged and integrates them as
    /// `coords += v · dt`. A zero-length Rapier step runs only the user changes and the
    /// collision detection (broad and narrow phase, as the full step does first), and
    /// `advance_kinematic` then integrates the joints with Rapier's own operations
    /// (`apply_displacements` adds `v · dt` to the coordinates; the link poses are composed as
    /// Rapier's forward kinematics composes them). The link poses, joint values and contacts
    /// are bit for bit those of the full step (tested against it), without the solver's cost
    /// (`cargo bench --bench sim`, `rapier_step_kinematic`, measures the step).
    pub fn step(&mut self, dt_s: f64) {
        match self.drive {
            Drive::Kinematic => {
                self.physics.integration_parameters.dt = 0.0;
                self.physics.step();
                self.physics.integration_parameters.dt = dt_s;
                for arm in 0..self.arms.len() {
                    self.advance_kinematic(arm, dt_s);
                }
            }
            Drive::Servo(_) => {
                self.physics.integration_parameters.dt = dt_s;
                self.physics.step();
            }
        }
    }

    /// Kinematic drive: moves `arm`'s joints by their generalized velocities times `dt_s` and
    /// its link bodies (and, through Rapier's change tracking, their colliders) to the new
    /// poses, as the end of a full Rapier step would.
    fn advance_kinematic(&mut self, arm: usize, dt_s: f64) {
        let Some(&body) = self.arms.get(arm).and_then(|a| a.bodies.get(1)) else {
            return;
        };
        let PhysicsWorld {
            multibody_joints,
            bodies,
            ..
        } = &mut self.physics;
        let Some(link) = multibody_joints.rigid_body_link(body).copied() else {
            return;
        };
        let Some(mb) = multibody_joints.get_multibody_mut(link.multibody) else {
            return;
        };
        let displacement = &mut self.arms[arm].displacement;
        displacement.clear();
        // Rapier's integration computes `v * dt` and adds it; `apply_displacements` adds
        // `d * 1.0`, the same bits.
        displacement.extend(mb.generalized_velocity().iter().map(|v| v * dt_s));
        mb.apply_displacements(displacement);
        // The link poses as `Multibody::forward_kinematics` composes them (root pose, then
        // `parent · joint.body_to_parent()` down the chain: the same products, so the same
        // bits) without its body Jacobians, which the next step's own forward kinematics
        // recomputes before anything reads them.
        let world_from_link = &mut self.arms[arm].world_from_link;
        world_from_link.clear();
        for l in mb.links() {
            let pose = match l.parent_id().and_then(|p| world_from_link.get(p)) {
                Some(parent) => *parent * l.joint().body_to_parent(),
                None => *l.local_to_world(),
            };
            world_from_link.push(pose);
        }
        // `set_position` flags the body as moved, so the next step moves its colliders
        // (`parent · pos_wrt_parent`, as the end of a full step does) and the broad and narrow
        // phases see them as changed; a link that did not move keeps its flags clear.
        for (l, pose) in mb.links().zip(world_from_link.iter()) {
            if let Some(rb) = bodies.get_mut(l.rigid_body_handle()) {
                rb.set_position(*pose, false);
            }
        }
    }

    /// World poses of the `dof + 1` link bodies of `arm`, as Rapier holds them.
    pub fn link_poses(&self, arm: usize, out: &mut Vec<Isometry3<f64>>) {
        out.clear();
        if let Some(a) = self.arms.get(arm) {
            out.extend(a.bodies.iter().map(|h| {
                self.physics
                    .bodies
                    .get(*h)
                    .map_or(Isometry3::identity(), |b| isometry_from_pose(b.position()))
            }));
        }
    }

    /// Where `collider` sits after the last step: its parent body's pose after the step times
    /// its offset, as Rapier's full step leaves it. (The kinematic step moves the colliders at
    /// the start of the next step, so `Collider::position` would still be the pose before.)
    fn pose_after_step(&self, collider: &rapier3d_f64::geometry::Collider) -> Pose {
        match (
            collider.parent().and_then(|h| self.physics.bodies.get(h)),
            collider.position_wrt_parent(),
        ) {
            (Some(body), Some(offset)) => *body.position() * *offset,
            _ => *collider.position(),
        }
    }

    /// Every collider pair the narrow phase reports as touching (a manifold point with
    /// `dist <= 0`), sorted. Rapier computes these at the start of a step, so after `step()` they
    /// describe the poses before that step. Each point is the deepest manifold point on
    /// Rapier's first collider of the pair, placed with that collider's pose *after* the step
    /// (what every replay has always reported; kept so the outputs stay the same bytes).
    pub fn touching_contacts(&self) -> Vec<RapierContact> {
        let mut out = Vec::new();
        let colliders = &self.physics.colliders;
        for pair in self.physics.narrow_phase.contact_pairs() {
            let PairContacts::Rigid(rigid) = &pair.contacts else {
                continue;
            };
            let (Some(c1), Some(c2)) =
                (colliders.get(pair.collider1), colliders.get(pair.collider2))
            else {
                continue;
            };
            let (Some(o1), Some(o2)) = (
                ColliderOwner::decode(c1.user_data),
                ColliderOwner::decode(c2.user_data),
            ) else {
                continue;
            };
            let mut deepest: Option<(f64, Vector)> = None;
            for m in &rigid.manifolds {
                for p in &m.points {
                    if p.dist <= 0.0 && deepest.is_none_or(|(d, _)| p.dist < d) {
                        deepest = Some((p.dist, p.local_p1));
                    }
                }
            }
            let Some((dist, local_p1)) = deepest else {
                continue;
            };
            let p1 = self.pose_after_step(c1).transform_point(local_p1);
            let (a, b) = if o1 <= o2 { (o1, o2) } else { (o2, o1) };
            out.push(RapierContact {
                a,
                b,
                depth_m: -dist,
                point_in_world: Point3::new(p1.x, p1.y, p1.z),
            });
        }
        out.sort_by_key(|x| (x.a, x.b));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn paper() -> Scene {
        crate::scene::test_support::paper_scene()
    }

    /// Guards the joint-frame mapping (X axis, frame1/frame2, offsets): at random
    /// configurations Rapier's link bodies must sit exactly where our FK puts them.
    #[test]
    fn rapier_link_poses_equal_our_forward_kinematics() {
        let scene = paper();
        let starts: Vec<Vec<f64>> = scene.arms.iter().map(|a| a.start_rad.clone()).collect();
        let mut world =
            SimWorld::new(&scene, &starts, Drive::Kinematic, 1.0 / 240.0).expect("world");
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut poses = Vec::new();
        let mut worst: f64 = 0.0;
        for _ in 0..200 {
            for (a, arm) in scene.arms.iter().enumerate() {
                let q: Vec<f64> = arm
                    .robot
                    .joints
                    .iter()
                    .map(|j| rng.random_range(j.lower_rad..=j.upper_rad))
                    .collect();
                world.set_configuration(a, &q);
                let back = world.joint_positions(a);
                for (x, y) in q.iter().zip(&back) {
                    assert!(
                        (x - y).abs() < 1e-12,
                        "joint coordinate {x} read back as {y}"
                    );
                }
                let kin = arm
                    .robot
                    .forward_kinematics(&arm.world_from_base, &q)
                    .expect("fk");
                world.link_poses(a, &mut poses);
                assert_eq!(poses.len(), kin.world_from_link.len());
                for (r, o) in poses.iter().zip(&kin.world_from_link) {
                    let dt = (r.translation.vector - o.translation.vector).norm();
                    let dr = r.rotation.angle_to(&o.rotation);
                    worst = worst.max(dt).max(dr);
                }
            }
        }
        assert!(worst < 1e-9, "largest pose difference {worst:e}");
    }

    /// The paper scene with every obstacle grown by 80 mm, so that both arms swept straight
    /// from start to goal touch the obstacles as well as each other.
    fn crowded_paper() -> Scene {
        let mut scene = paper();
        for o in &mut scene.obstacles {
            match &mut o.ssv {
                Ssv::Point(p) => p.radius += 0.08,
                Ssv::Line(l) => l.radius += 0.08,
                Ssv::Rect(r) => r.radius += 0.08,
            }
        }
        scene
    }

    /// Every manifold point of every contact pair Rapier holds, as bits, in Rapier's collider
    /// order within a pair (which collider is `1` decides the point `touching_contacts`
    /// reports): (owner 1, owner 2, [dist, local p1, local p2, normal]), sorted by owners.
    fn manifolds(world: &SimWorld) -> Vec<(u128, u128, Vec<[u64; 10]>)> {
        let colliders = &world.physics.colliders;
        let mut out = Vec::new();
        for pair in world.physics.narrow_phase.contact_pairs() {
            let PairContacts::Rigid(rigid) = &pair.contacts else {
                continue;
            };
            let owner = |h| colliders.get(h).map_or(0, |c| c.user_data);
            let mut points = Vec::new();
            for m in &rigid.manifolds {
                for p in &m.points {
                    let n = m.local_n1;
                    points.push([
                        p.dist.to_bits(),
                        p.local_p1.x.to_bits(),
                        p.local_p1.y.to_bits(),
                        p.local_p1.z.to_bits(),
                        p.local_p2.x.to_bits(),
                        p.local_p2.y.to_bits(),
                        p.local_p2.z.to_bits(),
                        n.x.to_bits(),
                        n.y.to_bits(),
                        n.z.to_bits(),
                    ]);
                }
            }
            out.push((owner(pair.collider1), owner(pair.collider2), points));
        }
        out.sort();
        out
    }

    fn pose_bits(world: &SimWorld, arm: usize) -> Vec<[u64; 7]> {
        let mut poses = Vec::new();
        world.link_poses(arm, &mut poses);
        poses
            .iter()
            .map(|p| {
                let (t, q) = (p.translation.vector, p.rotation.coords);
                [t.x, t.y, t.z, q.x, q.y, q.z, q.w].map(f64::to_bits)
            })
            .collect()
    }

    /// Guards the kinematic `step` (a zero-length Rapier step for the contacts, then the joints
    /// integrated by us): after every step its joint values, link poses and every contact
    /// manifold point must be bit for bit those of Rapier's full step (solver and all), on a
    /// sweep that touches obstacles and the other arm, with full and cut steps.
    #[test]
    fn kinematic_step_is_rapiers_full_step_bit_for_bit() {
        let scene = crowded_paper();
        let starts: Vec<Vec<f64>> = scene.arms.iter().map(|a| a.start_rad.clone()).collect();
        let dt = 1.0 / 240.0;
        let mut ours = SimWorld::new(&scene, &starts, Drive::Kinematic, dt).expect("world");
        let mut full = SimWorld::new(&scene, &starts, Drive::Kinematic, dt).expect("world");
        let steps: u32 = 720;
        let (mut touching_samples, mut obstacle, mut arm_arm) = (0, false, false);
        for k in 0..=steps {
            // Full, half and third steps in turn, as the replay's subdivision cuts them.
            let h = dt / f64::from(1 + k % 3);
            for (a, arm) in scene.arms.iter().enumerate() {
                let s = f64::from((k + 1).min(steps)) / f64::from(steps);
                let now = ours.joint_positions(a);
                let v: Vec<f64> = arm
                    .start_rad
                    .iter()
                    .zip(&arm.goal_rad)
                    .zip(&now)
                    .map(|((x, y), q)| (x + (y - x) * s - q) / h)
                    .collect();
                ours.set_joint_velocities(a, &v);
                full.set_joint_velocities(a, &v);
            }
            ours.step(h);
            full.physics.integration_parameters.dt = h;
            full.physics.step();
            for a in 0..scene.arms.len() {
                let bits = |q: Vec<f64>| q.into_iter().map(f64::to_bits).collect::<Vec<_>>();
                assert_eq!(
                    bits(ours.joint_positions(a)),
                    bits(full.joint_positions(a)),
                    "step {k}, arm {a}: joint values"
                );
                assert_eq!(
                    pose_bits(&ours, a),
                    pose_bits(&full, a),
                    "step {k}, arm {a}"
                );
            }
            assert_eq!(
                manifolds(&ours),
                manifolds(&full),
                "step {k}: contact manifolds"
            );
            let contacts = ours.touching_contacts();
            assert_eq!(
                format!("{contacts:?}"),
                format!("{:?}", full.touching_contacts())
            );
            touching_samples += usize::from(!contacts.is_empty());
            for c in &contacts {
                match c.b {
                    ColliderOwner::Obstacle { .. } => obstacle = true,
                    ColliderOwner::Arm { .. } => arm_arm |= c.a != c.b,
                }
            }
        }
        assert!(touching_samples > 50, "{touching_samples} samples touch");
        assert!(obstacle && arm_arm, "obstacle {obstacle}, arm {arm_arm}");
    }

    #[test]
    fn owners_round_trip_through_user_data() {
        for o in [
            ColliderOwner::Arm { arm: 0, shape: 0 },
            ColliderOwner::Arm { arm: 3, shape: 17 },
            ColliderOwner::Obstacle { index: 5 },
        ] {
            assert_eq!(ColliderOwner::decode(o.encode()), Some(o));
        }
        assert_eq!(ColliderOwner::decode(0), None);
    }
    /// The paper scene has two 6-joint arms: 7 links each, bits 0..=6 for R1 and 7..=13 for
    /// R2, well within the 31 arm bits. A link of R1 meets the obstacles and every link of R2
    /// (mask 0x3f80), never itself nor its neighbours (adjacent links are never checked).
    #[test]
    fn link_groups_give_each_link_one_bit_and_filter_by_arm() {
        let scene = paper();
        let groups = LinkGroups::new(&scene);
        assert!(groups.rapier_self_contacts);
        assert_eq!(groups.first_bit, [0, 7]);
        assert_eq!(groups.bit(1, 0), 1 << 7);
        let pairs = scene.arms[0].robot.self_collision_pairs();
        for link in 0..=6 {
            let g = groups.link(&scene, 0, link, &pairs);
            assert_eq!(g.memberships, Group::from_bits_truncate(1 << link));
            let filter = g.filter.bits();
            assert_eq!(filter & !0x7f, OBSTACLE_BIT | 0x3f80, "link {link}");
            let neighbours = (link.saturating_sub(1)..=(link + 1).min(6)).map(|l| 1u32 << l);
            for own in neighbours {
                assert_eq!(filter & own, 0, "link {link} meets itself or a neighbour");
            }
        }
        // Past 31 links the arm bits run out: those links get none (and self-contacts are
        // judged by the SSV monitor alone).
        let crowded = LinkGroups {
            first_bit: vec![0, 28],
            rapier_self_contacts: false,
        };
        assert_eq!(crowded.bit(1, 2), 1 << 30);
        assert_eq!(crowded.bit(1, 3), 0);
    }
}
