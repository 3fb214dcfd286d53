//! URDF robot: any bytes given to `Robot::from_text` as a `.urdf` must give a robot or an
//! error with a message, never a panic; a robot that loads is also posed (see `common`).
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match workcell::robot::Robot::from_text(Path::new("fuzz.urdf"), text) {
        Ok(robot) => common::exercise(&robot),
        Err(e) => assert!(!format!("{e:#}").is_empty()),
    }
});
