//! Thread-count determinism: the C-space builder claims work units dynamically, so a result
//! that depended on which thread did which unit would change with the count. `plan` with 1, 2,
//! 3 and 8 threads (3 divides no lattice dimension evenly; 8 exceeds this machine's cores in CI)
//! must write byte-identical plan files and C-space PLY files.

use std::path::Path;

use crate::process::workcell_in;

#[test]
fn plan_and_cspace_bytes_are_identical_for_1_2_3_and_8_threads() {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_workcell.toml");
    let scene = scene.display().to_string();
    let root = std::env::temp_dir().join(format!("workcell-threads-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let mut first: Option<(u16, Vec<u8>, Vec<Vec<u8>>)> = None;
    for threads in [1u16, 2, 3, 8] {
        let dir = root.join(threads.to_string());
        std::fs::create_dir_all(&dir).expect("create a temp dir");
        let n = threads.to_string();
        let run = workcell_in(
            &dir,
            &[
                "plan",
                &scene,
                "--threads",
                &n,
                "--out",
                "plan.json",
                "--cspace-out",
                "cs",
                "--quiet",
            ],
        );
        assert_eq!(run.code, Some(0), "--threads {n}: {}", run.stderr);
        let plan = std::fs::read(dir.join("plan.json")).expect("plan written");
        let plys: Vec<Vec<u8>> = ["R1.ply", "R2.ply"]
            .iter()
            .map(|f| std::fs::read(dir.join("cs").join(f)).expect("PLY written"))
            .collect();
        match &first {
            None => first = Some((threads, plan, plys)),
            Some((t0, plan0, plys0)) => {
                assert!(
                    plan == *plan0,
                    "plan.json differs between --threads {t0} and {n}"
                );
                for (k, (a, b)) in plys0.iter().zip(&plys).enumerate() {
                    assert!(
                        a == b,
                        "PLY of arm {k} differs between --threads {t0} and {n}"
                    );
                }
            }
        }
    }
    let _ = std::fs::remove_dir_all(&root);
}
