//! What every robot target does with a robot that loaded: what `inspect`, `check` and the
//! planner do first (forward kinematics, Jacobian, singularity, posed shapes, self pairs) at
//! the lower limits, the upper limits and half way, so a model that parses but cannot be used
//! is caught too.

use nalgebra::Isometry3;
use workcell::robot::Robot;

pub fn exercise(robot: &Robot) {
    let configurations: [Vec<f64>; 3] = [
        robot.joints.iter().map(|j| j.lower_rad).collect(),
        robot.joints.iter().map(|j| j.upper_rad).collect(),
        robot
            .joints
            .iter()
            .map(|j| 0.5 * (j.lower_rad + j.upper_rad))
            .collect(),
    ];
    let mut ssvs = Vec::new();
    for q in &configurations {
        if let Ok(kin) = robot.forward_kinematics(&Isometry3::identity(), q) {
            let _ = robot.jacobian(&kin);
            let _ = robot.singularity(&kin, 0.01);
            robot.posed_shapes(&kin, &mut ssvs);
        }
    }
    let _ = robot.self_collision_pairs();
}
