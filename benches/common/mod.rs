//! Set-up the planning benches share: a shipped scene and its arms' C-spaces (two builder
//! threads, as on the 2-core machines the README's figures come from).

use std::path::Path;

use workcell::cspace::{BuildOptions, CSpace};
use workcell::scene::Scene;

/// The scene at `rel`, a path relative to the repository (`scenes/head_on.toml`).
pub fn shipped_scene(rel: &str) -> Scene {
    Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)).expect("shipped scene")
}

/// Every arm's C-space of `scene`, built with two threads.
pub fn build(scene: &Scene) -> Vec<CSpace> {
    let options = BuildOptions {
        threads: 2,
        ..BuildOptions::default()
    };
    (0..scene.arms.len())
        .map(|i| CSpace::build(scene, i, &options).expect("C-space"))
        .collect()
}
