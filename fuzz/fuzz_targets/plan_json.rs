//! Plan JSON: any bytes parsed as a plan and checked against the shipped scene
//! (`scenes/paper_workcell.toml`) with `plan::Plan::from_file` must give an error with a message
//! or a plan from which a `Trajectory` is built and sampled, never a panic. The scene's hash is
//! written into every parsed plan first: a seed plan keeps it anyway, and without that nearly
//! every mutation of the hash would stop at the first check.
#![no_main]

use std::path::Path;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use workcell::plan::{Plan, PlanFile, sha256_hex};
use workcell::scene::Scene;
use workcell::sim::Trajectory;

fn scene() -> &'static Scene {
    static SCENE: OnceLock<Scene> = OnceLock::new();
    SCENE.get_or_init(|| {
        let path = Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../scenes/paper_workcell.toml"
        ));
        match Scene::load(path) {
            Ok(scene) => scene,
            Err(e) => panic!("the shipped scene must load: {e:#}"),
        }
    })
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let scene = scene();
    let Ok(mut plan) = serde_json::from_str::<PlanFile>(text) else {
        return;
    };
    plan.scene.sha256 = sha256_hex(scene.text.as_bytes());
    match Plan::from_file(plan, scene) {
        Ok(plan) => {
            let trajectory = Trajectory::new(scene, &plan);
            let d = trajectory.duration_s();
            for t in [0.0, 0.25 * d, 0.5 * d, d, d + 1.0] {
                let _ = trajectory.sample(t);
            }
            for k in 0..trajectory.tick_count() {
                let _ = trajectory.time_of_tick(k);
            }
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
});
