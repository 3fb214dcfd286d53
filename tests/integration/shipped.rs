//! Every file we ship parses, and every shipped scene is usable as it stands.

use std::path::Path;

use workcell::collision::endpoint_reports;
use workcell::robot::Robot;
use workcell::scene::Scene;

fn files_in(dir: &str) -> Vec<std::path::PathBuf> {
    let mut v: Vec<_> = std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(dir))
        .expect("directory exists")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.is_file())
        .collect();
    v.sort();
    v
}

#[test]
fn every_robot_file_parses() {
    let files: Vec<_> = files_in("robots")
        .into_iter()
        .filter(|p| {
            let n = p.to_string_lossy();
            n.ends_with(".dh.toml") || n.ends_with(".urdf")
        })
        .collect();
    assert!(
        files.len() >= 2,
        "expected the DH and URDF models, got {files:?}"
    );
    for f in files {
        let robot = Robot::from_file(&f).unwrap_or_else(|e| panic!("{}: {e:#}", f.display()));
        assert!(robot.dof() > 0, "{}", f.display());
    }
}

#[test]
fn every_scene_parses_and_is_usable() {
    let files = files_in("scenes");
    assert!(!files.is_empty());
    for f in files {
        let scene = Scene::load(&f)
            .unwrap_or_else(|e| panic!("{}: {:#}", f.display(), anyhow::Error::from(e)));
        let (_, problems) = endpoint_reports(&scene).expect("joint counts were validated");
        assert!(problems.is_empty(), "{}: {problems:#?}", f.display());
    }
}
