//! Scene TOML: any bytes given to `Scene::from_text` must give a scene or an error with a
//! message, never a panic; a scene that loads also gets what `check` computes first (the
//! endpoint clearances). The input is parsed as if it were `scenes/fuzz.toml`, so the
//! `robot = "../robots/..."` references of seeds from `scenes/` resolve to the shipped robots.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/fuzz.toml"));
    match workcell::scene::Scene::from_text(path, text) {
        Ok(scene) => {
            let _ = workcell::collision::endpoint_reports(&scene);
        }
        Err(e) => assert!(!format!("{e:#}").is_empty()),
    }
});
