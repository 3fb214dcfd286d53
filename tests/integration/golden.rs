//! Golden outputs of the shipped scene: `workcell run` on `scenes/paper_workcell.toml` must write
//! byte-identical plan, report, `JUnit`, plot and MCAP files (the trace and plot as SHA-256 digests
//! with their sizes), and the same human summary once wall-clock times are masked, and
//! `check` must print the same text and `--json` document. Structural changes must keep every one of them.
//!
//! Regenerate only on request, after reviewing why an output changed:
//! `UPDATE_GOLDEN=1 cargo test --release golden` (then commit `tests/golden/`).

use std::path::{Path, PathBuf};

use sha2::{Digest as _, Sha256};

use crate::process::workcell_in;

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

/// The scene as the outputs name it: relative, inside a scratch copy of `scenes/` and
/// `robots/`, so the golden bytes do not depend on where the checkout lives.
const SCENE: &str = "scenes/paper_workcell.toml";

/// A scratch directory holding copies of `scenes/` and `robots/`.
fn scratch_with_models(what: &str) -> PathBuf {
    let dir = tempfile_dir(what);
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for sub in ["scenes", "robots"] {
        std::fs::create_dir_all(dir.join(sub)).expect("create a model dir");
        for entry in std::fs::read_dir(root.join(sub)).expect("list the shipped models") {
            let path = entry.expect("a directory entry").path();
            if path.is_file() {
                let name = path.file_name().expect("a file name");
                std::fs::copy(&path, dir.join(sub).join(name)).expect("copy a model");
            }
        }
    }
    dir
}

fn updating() -> bool {
    std::env::var_os("UPDATE_GOLDEN").is_some_and(|v| v == "1")
}

/// Compares `got` with `tests/golden/<name>`, or writes it when `UPDATE_GOLDEN=1`.
fn check_golden(name: &str, got: &[u8]) {
    let path = golden_dir().join(name);
    if updating() {
        std::fs::create_dir_all(golden_dir()).expect("create tests/golden");
        std::fs::write(&path, got).expect("write a golden file");
        return;
    }
    let want = std::fs::read(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; regenerate with UPDATE_GOLDEN=1 cargo test --release golden",
            path.display()
        )
    });
    if want != got {
        let (w, g) = (String::from_utf8_lossy(&want), String::from_utf8_lossy(got));
        let line = w
            .lines()
            .zip(g.lines())
            .position(|(a, b)| a != b)
            .unwrap_or_else(|| w.lines().count().min(g.lines().count()));
        panic!(
            "{name} differs from {} at line {}:\n  golden: {:?}\n  got:    {:?}\n\
             ({} vs {} bytes; if the change is intended: UPDATE_GOLDEN=1 cargo test --release golden)",
            path.display(),
            line + 1,
            w.lines().nth(line).unwrap_or("<end>"),
            g.lines().nth(line).unwrap_or("<end>"),
            want.len(),
            got.len()
        );
    }
}

fn digest_line(name: &str, bytes: &[u8]) -> String {
    let hex: String = Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    format!("{name} {} bytes sha256 {hex}\n", bytes.len())
}

/// Replaces the digits of every wall-clock figure (`built in 200 ms`, `planning took 227 ms`,
/// `replay took 231 ms (18x real time)`) with `#`, so only deterministic text is compared.
fn mask_wall_clock(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        let mut l = line.to_string();
        for marker in ["built in ", "planning took ", "replay took "] {
            if let Some(at) = l.find(marker) {
                let start = at + marker.len();
                let end = l[start..].find(" ms").map_or(l.len(), |e| start + e);
                l.replace_range(start..end, "#");
            }
        }
        if let Some(at) = l.find("ms (")
            && let Some(x) = l[at..].find("x real time")
        {
            l.replace_range(at + 4..at + x, "#");
        }
        out.push_str(&l);
        out.push('\n');
    }
    out
}

#[test]
fn golden_run_on_the_shipped_scene() {
    let dir = scratch_with_models("run");
    let scene = SCENE;
    let run = workcell_in(
        &dir,
        &[
            "run",
            scene,
            "--out",
            "plan.json",
            "--report",
            "report.json",
            "--junit",
            "junit.xml",
            "--plot",
            "plot.svg",
        ],
    );
    assert_eq!(
        run.code,
        Some(0),
        "run failed:\n{}\n{}",
        run.stdout,
        run.stderr
    );
    let read = |n: &str| std::fs::read(dir.join(n)).unwrap_or_else(|e| panic!("{n}: {e}"));
    check_golden("paper_workcell.plan.json", &read("plan.json"));
    check_golden("paper_workcell.report.json", &read("report.json"));
    check_golden("paper_workcell.junit.xml", &read("junit.xml"));
    let digests =
        digest_line("plan.mcap", &read("plan.mcap")) + &digest_line("plot.svg", &read("plot.svg"));
    check_golden("paper_workcell.digests.txt", digests.as_bytes());
    let stdout = mask_wall_clock(&run.stdout);
    check_golden("paper_workcell.run.stdout.txt", stdout.as_bytes());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn golden_check_json_on_the_shipped_scene() {
    let dir = scratch_with_models("check");
    let run = workcell_in(&dir, &["check", SCENE, "--json"]);
    assert_eq!(run.code, Some(0), "check failed:\n{}", run.stderr);
    check_golden("paper_workcell.check.json", run.stdout.as_bytes());
    let human = workcell_in(&dir, &["check", SCENE]);
    assert_eq!(human.code, Some(0), "check failed:\n{}", human.stderr);
    check_golden("paper_workcell.check.txt", human.stdout.as_bytes());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn wall_clock_masking_keeps_everything_else() {
    let text = "  C-space R1: 1 of 2 free, built in 200 ms; free means 20.0..62.4 mm\n\
                planning took 227 ms\nreplay took 231 ms (18x real time)\ndt 4.167 ms\n";
    assert_eq!(
        mask_wall_clock(text),
        "  C-space R1: 1 of 2 free, built in # ms; free means 20.0..62.4 mm\n\
         planning took # ms\nreplay took # ms (#x real time)\ndt 4.167 ms\n"
    );
}

fn tempfile_dir(what: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("workcell-golden-{what}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create a temp dir");
    dir
}
