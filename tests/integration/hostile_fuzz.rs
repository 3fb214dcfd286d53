//! Mutated copies of the shipped files (scene TOML, DH TOML, URDF, plan JSON), made by a seeded
//! mutator: byte flips, truncation, duplicated, deleted and swapped lines, numbers replaced by
//! huge, negative, NaN, infinite or empty values, renamed keys, removed elements and tables.
//! Through the library (under `catch_unwind`) every case must load or return an error with a
//! message, never panic; a smaller sample through the real binary must exit 0 or 1 (4 allowed
//! for a plan that is still valid but now fails verification) with the file named on stderr,
//! never a panic, never a changed input and never a leftover temp file, each process killed
//! after 20 s. A failure prints the seed, the case number, the mutations and the mutated text.

use std::io::Read as _;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sha2::{Digest, Sha256};
use workcell::collision::endpoint_reports;
use workcell::plan::{Plan, PlanFile};
use workcell::robot::Robot;
use workcell::scene::Scene;
use workcell::sim::Trajectory;

use crate::cli::repo;

/// Fixed seeds: one per file kind, so a failure names the seed that reproduces it.
const LIBRARY_SEED: u64 = 0x5eed_f022_0007;
const BINARY_SEED: u64 = 0x5eed_b1a2_0007;
/// Library-level cases per file kind.
const LIBRARY_CASES: usize = 1500;
/// Binary-level cases per file kind (4 kinds: 52 processes).
const BINARY_CASES: usize = 13;
/// A process running longer than this is killed and the case fails as a hang.
const PROCESS_TIMEOUT: Duration = Duration::from_secs(20);

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Scene,
    Dh,
    Urdf,
    Plan,
}

impl Kind {
    const ALL: [Kind; 4] = [Kind::Scene, Kind::Dh, Kind::Urdf, Kind::Plan];

    /// The file name a mutated case is written as (the extension picks the robot format).
    fn file_name(self) -> &'static str {
        match self {
            Kind::Scene => "mutated_scene.toml",
            Kind::Dh => "mutated_robot.dh.toml",
            Kind::Urdf => "mutated_robot.urdf",
            Kind::Plan => "mutated_plan.json",
        }
    }

    fn seed_text(self) -> Vec<u8> {
        match self {
            Kind::Scene => read(&repo("scenes/paper_workcell.toml")),
            Kind::Dh => read(&repo("robots/kuka_kr.dh.toml")),
            Kind::Urdf => read(&repo("robots/kuka_kr.urdf")),
            Kind::Plan => shipped_plan().to_vec(),
        }
    }
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

fn sha256(path: &Path) -> String {
    let digest = Sha256::digest(read(path));
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// A plan of the shipped scene, made once by the real binary (`plan --out`).
fn shipped_plan() -> &'static [u8] {
    static PLAN: OnceLock<Vec<u8>> = OnceLock::new();
    PLAN.get_or_init(|| {
        let dir = fresh_dir("hostile_fuzz_seed_plan");
        let out = dir.join("plan.json");
        let scene = repo("scenes/paper_workcell.toml");
        let run = run_bounded(&["plan", path_str(&scene), "--out", path_str(&out), "--quiet"]);
        assert_eq!(run.code, Some(0), "the shipped scene plans: {}", run.stderr);
        read(&out)
    })
}

fn path_str(p: &Path) -> &str {
    p.to_str().expect("test paths are UTF-8")
}

fn fresh_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

// ---------------------------------------------------------------------------------------------
// The mutator.

/// Values a number is replaced with: out of every range, non-finite, empty, not a number.
const HOSTILE_NUMBERS: &[&str] = &[
    "1e308",
    "-1e308",
    "1e400",
    "-1e400",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "-0.0",
    "0",
    "-1",
    "",
    "1e-320",
    "18446744073709551616",
    "9223372036854775807",
    "-9223372036854775808",
    "4294967296",
    "99999999999",
    "0.0000001",
    "\"7\"",
    "[]",
    "true",
];

/// Characters a byte flip may write: the syntax of all three formats, and a NUL.
const SYNTAX_BYTES: &[u8] = b"[]{}<>\"'=,.:/#\n\\ -+e0\x00";

fn numbers(text: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut i = 0;
    while i < text.len() {
        let starts = text[i].is_ascii_digit()
            || (text[i] == b'-' && text.get(i + 1).is_some_and(u8::is_ascii_digit));
        if starts && (i == 0 || !text[i - 1].is_ascii_alphanumeric() && text[i - 1] != b'_') {
            let mut j = i + 1;
            while j < text.len()
                && (text[j].is_ascii_digit() || matches!(text[j], b'.' | b'e' | b'E' | b'-'))
            {
                j += 1;
            }
            spans.push((i, j));
            i = j;
        } else {
            i += 1;
        }
    }
    spans
}

/// Key-like words: a TOML key before `=`, an XML attribute before `="`, a JSON key before `":`.
fn keys(text: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let word = |c: u8| c.is_ascii_alphanumeric() || c == b'_';
    let mut i = 0;
    while i < text.len() {
        if word(text[i]) && (i == 0 || !word(text[i - 1])) {
            let mut j = i;
            while j < text.len() && word(text[j]) {
                j += 1;
            }
            let after = &text[j..];
            let trimmed = after
                .iter()
                .position(|&c| c != b' ')
                .map_or(after, |k| &after[k..]);
            if trimmed.starts_with(b"=") || after.starts_with(b"\":") {
                spans.push((i, j));
            }
            i = j;
        } else {
            i += 1;
        }
    }
    spans
}

/// Line ranges (start, end including the newline).
fn lines(text: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut start = 0;
    for (i, &c) in text.iter().enumerate() {
        if c == b'\n' {
            spans.push((start, i + 1));
            start = i + 1;
        }
    }
    if start < text.len() {
        spans.push((start, text.len()));
    }
    spans
}

/// XML elements: from `<name` to its `/>` or to the first matching `</name>` after it.
fn elements(text: &[u8]) -> Vec<(usize, usize)> {
    let s = String::from_utf8_lossy(text);
    let mut spans = Vec::new();
    for (i, _) in s.match_indices('<') {
        let rest = &s[i + 1..];
        let name: String = rest
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect();
        if name.is_empty() {
            continue;
        }
        let Some(close) = rest.find('>') else {
            continue;
        };
        if rest[..close].ends_with('/') {
            spans.push((i, i + 1 + close + 1));
        } else if let Some(end) = rest.find(&format!("</{name}>")) {
            spans.push((i, i + 1 + end + name.len() + 3));
        }
    }
    spans
}

/// TOML tables: from a `[` header at the start of a line to the next header.
fn tables(text: &[u8]) -> Vec<(usize, usize)> {
    let starts: Vec<usize> = lines(text)
        .into_iter()
        .filter(|&(a, _)| text[a] == b'[')
        .map(|(a, _)| a)
        .collect();
    starts
        .iter()
        .enumerate()
        .map(|(k, &a)| (a, starts.get(k + 1).copied().unwrap_or(text.len())))
        .collect()
}

/// JSON array elements of the innermost arrays of numbers (joint vectors, conflicts...): a
/// number and the comma before or after it.
fn json_items(text: &[u8]) -> Vec<(usize, usize)> {
    numbers(text)
        .into_iter()
        .map(|(a, b)| {
            if text.get(b) == Some(&b',') {
                (a, b + 1)
            } else if a > 0 && text[a - 1] == b',' {
                (a - 1, b)
            } else {
                (a, b)
            }
        })
        .collect()
}

fn pick<'a, T>(rng: &mut ChaCha8Rng, items: &'a [T]) -> Option<&'a T> {
    if items.is_empty() {
        None
    } else {
        Some(&items[rng.random_range(0..items.len())])
    }
}

fn splice(text: &mut Vec<u8>, (a, b): (usize, usize), with: &[u8]) {
    text.splice(a..b, with.iter().copied());
}

/// One mutation of `text`, described for the failure message.
fn mutate_once(rng: &mut ChaCha8Rng, kind: Kind, text: &mut Vec<u8>) -> String {
    if text.is_empty() {
        text.extend_from_slice(b"=");
        return "empty file: wrote `=`".into();
    }
    match rng.random_range(0..10) {
        0 => {
            let i = rng.random_range(0..text.len());
            let old = text[i];
            text[i] = if rng.random_bool(0.5) {
                old ^ (1 << rng.random_range(0..8))
            } else {
                SYNTAX_BYTES[rng.random_range(0..SYNTAX_BYTES.len())]
            };
            format!("byte {i}: {old:#04x} -> {:#04x}", text[i])
        }
        1 => {
            let at = rng.random_range(0..text.len());
            text.truncate(at);
            format!("truncated to {at} bytes")
        }
        2 => {
            let Some(&(a, b)) = pick(rng, &lines(text)) else {
                return "no line".into();
            };
            let line = text[a..b].to_vec();
            splice(text, (b, b), &line);
            format!("duplicated line at byte {a}")
        }
        3 => {
            let Some(&(a, b)) = pick(rng, &lines(text)) else {
                return "no line".into();
            };
            splice(text, (a, b), b"");
            format!("deleted line at byte {a}")
        }
        4 => {
            let ls = lines(text);
            let (Some(&x), Some(&y)) = (pick(rng, &ls), pick(rng, &ls)) else {
                return "no line".into();
            };
            let (first, second) = if x.0 <= y.0 { (x, y) } else { (y, x) };
            if first == second {
                return "swapped a line with itself".into();
            }
            let (l1, l2) = (
                text[first.0..first.1].to_vec(),
                text[second.0..second.1].to_vec(),
            );
            splice(text, second, &l1);
            splice(text, first, &l2);
            format!("swapped lines at bytes {} and {}", first.0, second.0)
        }
        5 | 6 => {
            let Some(&span) = pick(rng, &numbers(text)) else {
                return "no number".into();
            };
            let with = HOSTILE_NUMBERS[rng.random_range(0..HOSTILE_NUMBERS.len())];
            let old = String::from_utf8_lossy(&text[span.0..span.1]).into_owned();
            splice(text, span, with.as_bytes());
            format!("number `{old}` at byte {} -> `{with}`", span.0)
        }
        7 => {
            let ks = keys(text);
            let Some(&span) = pick(rng, &ks) else {
                return "no key".into();
            };
            let old = String::from_utf8_lossy(&text[span.0..span.1]).into_owned();
            // Half the time another key of the same file (a duplicate or a misplaced key),
            // else a near miss.
            let new = match pick(rng, &ks) {
                Some(&(a, b)) if rng.random_bool(0.5) => {
                    String::from_utf8_lossy(&text[a..b]).into_owned()
                }
                _ => format!("{old}_x"),
            };
            splice(text, span, new.as_bytes());
            format!("key `{old}` at byte {} -> `{new}`", span.0)
        }
        _ => {
            let spans = match kind {
                Kind::Urdf => elements(text),
                Kind::Scene | Kind::Dh => tables(text),
                Kind::Plan => json_items(text),
            };
            let Some(&span) = pick(rng, &spans) else {
                return "nothing to remove".into();
            };
            splice(text, span, b"");
            format!("removed bytes {}..{}", span.0, span.1)
        }
    }
}

/// One to three mutations of the seed text.
fn mutate(rng: &mut ChaCha8Rng, kind: Kind, seed: &[u8]) -> (Vec<u8>, Vec<String>) {
    let mut text = seed.to_vec();
    let n = rng.random_range(1..=3);
    let what = (0..n).map(|_| mutate_once(rng, kind, &mut text)).collect();
    (text, what)
}

// ---------------------------------------------------------------------------------------------
// Library level.

fn shipped_scene() -> &'static Scene {
    static SCENE: OnceLock<Scene> = OnceLock::new();
    SCENE.get_or_init(|| {
        Scene::load(&repo("scenes/paper_workcell.toml")).expect("the shipped scene loads")
    })
}

/// An error and its sources, as `main` prints them.
fn chain(e: impl std::error::Error) -> String {
    let mut message = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        message = format!("{message}: {s}");
        source = s.source();
    }
    message
}

/// Loads `text` as `kind` the way the commands do; `Err` holds the error message.
fn load(kind: Kind, text: &str) -> Result<(), String> {
    match kind {
        Kind::Scene => {
            // As if it were in scenes/, so `../robots/...` resolves to the shipped robots.
            let scene =
                Scene::from_text(&repo("scenes").join(kind.file_name()), text).map_err(chain)?;
            endpoint_reports(&scene).map_err(chain)?;
            Ok(())
        }
        Kind::Dh | Kind::Urdf => {
            let robot = Robot::from_text(Path::new(kind.file_name()), text)
                .map_err(|e| format!("{e:#}"))?;
            let q: Vec<f64> = robot.joints.iter().map(|j| j.lower_rad).collect();
            let kin = robot
                .forward_kinematics(&nalgebra::Isometry3::identity(), &q)
                .map_err(|e| format!("{e:#}"))?;
            let _ = robot.jacobian(&kin);
            let _ = robot.singularity(&kin, 0.01);
            let _ = robot.self_collision_pairs();
            // A robot that loads is also placed in a scene (the fuzz seed with one obstacle of
            // every kind), so the scene's checks meet odd limits and shapes too.
            let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("hostile_fuzz_robot_in_scene");
            std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
            std::fs::write(dir.join(kind.file_name()), text).map_err(|e| e.to_string())?;
            let scene_text =
                String::from_utf8_lossy(&read(&repo("fuzz/seeds/scene_toml/all_kinds.toml")))
                    .replace("../robots/kuka_kr.urdf", kind.file_name());
            let scene = Scene::from_text(&dir.join("scene.toml"), &scene_text).map_err(chain)?;
            endpoint_reports(&scene).map_err(chain)?;
            Ok(())
        }
        Kind::Plan => {
            let plan: PlanFile = serde_json::from_str(text).map_err(|e| format!("{e:#}"))?;
            let scene = shipped_scene();
            let plan = Plan::from_file(plan, scene).map_err(|e| format!("{e:#}"))?;
            let trajectory = Trajectory::new(scene, &plan);
            let d = trajectory.duration_s();
            for t in [0.0, 0.5 * d, d] {
                let _ = trajectory.sample(t);
            }
            Ok(())
        }
    }
}

#[test]
fn mutated_files_load_or_fail_with_a_message_through_the_library() {
    let started = Instant::now();
    let mut failures = Vec::new();
    let mut counts = Vec::new();
    for kind in Kind::ALL {
        let seed_text = kind.seed_text();
        let seed = LIBRARY_SEED ^ kind as u64;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (mut ok, mut err) = (0, 0);
        for case in 0..LIBRARY_CASES {
            let (bytes, what) = mutate(&mut rng, kind, &seed_text);
            let text = String::from_utf8_lossy(&bytes).into_owned();
            match catch_unwind(AssertUnwindSafe(|| load(kind, &text))) {
                Ok(Ok(())) => ok += 1,
                Ok(Err(message)) if !message.trim().is_empty() => err += 1,
                Ok(Err(_)) => failures.push(format!(
                    "{kind:?} seed {seed:#x} case {case} ({what:?}): empty error message\n{text}"
                )),
                Err(_) => failures.push(format!(
                    "{kind:?} seed {seed:#x} case {case} ({what:?}): panicked\n{text}"
                )),
            }
        }
        counts.push(format!("{kind:?}: {ok} loaded, {err} rejected"));
        // A mutator that never breaks a file, or never leaves one valid, tests little.
        assert!(err > LIBRARY_CASES / 4, "{kind:?}: only {err} rejected");
    }
    eprintln!(
        "{} in {:.1} s",
        counts.join("; "),
        started.elapsed().as_secs_f64()
    );
    assert!(
        failures.is_empty(),
        "{} failing case(s); the first:\n{}",
        failures.len(),
        failures
            .iter()
            .take(3)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n\n")
    );
}

// ---------------------------------------------------------------------------------------------
// Process level.

pub struct BoundedRun {
    /// `None` when killed by a signal (or by us after the timeout).
    pub code: Option<i32>,
    pub timed_out: bool,
    pub stdout: String,
    pub stderr: String,
}

/// Runs the real binary with a deadline; stdout and stderr are drained on threads so a chatty
/// process cannot block on a full pipe.
pub fn run_bounded(args: &[&str]) -> BoundedRun {
    let mut child = Command::new(env!("CARGO_BIN_EXE_workcell"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the workcell binary starts");
    let drain = |mut pipe: Box<dyn std::io::Read + Send>| {
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            let _ = pipe.read_to_end(&mut bytes);
            String::from_utf8_lossy(&bytes).into_owned()
        })
    };
    let out = drain(Box::new(child.stdout.take().expect("piped stdout")));
    let err = drain(Box::new(child.stderr.take().expect("piped stderr")));
    let deadline = Instant::now() + PROCESS_TIMEOUT;
    let (status, timed_out) = loop {
        if let Some(status) = child.try_wait().expect("wait on the child") {
            break (status, false);
        }
        if Instant::now() >= deadline {
            let _ = child.kill();
            break (child.wait().expect("wait on the killed child"), true);
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    BoundedRun {
        code: status.code(),
        timed_out,
        stdout: out.join().unwrap_or_default(),
        stderr: err.join().unwrap_or_default(),
    }
}

/// Names of the files in `dir`, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("list scratch dir")
        .filter_map(std::result::Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn mutated_files_exit_cleanly_through_the_binary() {
    let shipped_scene = repo("scenes/paper_workcell.toml");
    let shipped: Vec<PathBuf> = [
        "scenes/paper_workcell.toml",
        "robots/kuka_kr.dh.toml",
        "robots/kuka_kr.urdf",
    ]
    .iter()
    .map(|p| repo(p))
    .collect();
    let shipped_hashes: Vec<String> = shipped.iter().map(|p| sha256(p)).collect();
    let mut failures = Vec::new();
    let mut summary = Vec::new();
    for kind in Kind::ALL {
        let mut codes = std::collections::BTreeMap::<Option<i32>, usize>::new();
        let seed_text = kind.seed_text();
        let seed = BINARY_SEED ^ kind as u64;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for case in 0..BINARY_CASES {
            let (bytes, what) = mutate(&mut rng, kind, &seed_text);
            // A mutated scene sits beside copies of the robots so `../robots/` still resolves
            // whatever directory the scene is in.
            let dir = fresh_dir(&format!("hostile_fuzz_{kind:?}_{case}"));
            let input = match kind {
                Kind::Scene => {
                    std::fs::create_dir_all(dir.join("robots")).expect("robots dir");
                    for robot in ["kuka_kr.dh.toml", "kuka_kr.urdf"] {
                        std::fs::copy(repo("robots").join(robot), dir.join("robots").join(robot))
                            .expect("copy robot");
                    }
                    std::fs::create_dir_all(dir.join("scenes")).expect("scenes dir");
                    dir.join("scenes").join(kind.file_name())
                }
                _ => dir.join(kind.file_name()),
            };
            std::fs::write(&input, &bytes).expect("write the mutated file");
            let before = sha256(&input);
            let files_before = listing(input.parent().expect("input dir"));
            let args: Vec<&str> = match kind {
                Kind::Scene => vec!["check", path_str(&input)],
                Kind::Dh | Kind::Urdf => {
                    vec![
                        "inspect",
                        path_str(&input),
                        "--joints-deg",
                        "0,-40,-180,0,-135,0",
                    ]
                }
                Kind::Plan => vec![
                    "verify",
                    path_str(&shipped_scene),
                    "--plan",
                    path_str(&input),
                    "--quiet",
                ],
            };
            let run = run_bounded(&args);
            *codes.entry(run.code).or_default() += 1;
            let allowed: &[i32] = if kind == Kind::Plan {
                &[0, 1, 4]
            } else {
                &[0, 1]
            };
            let mut wrong = Vec::new();
            if run.timed_out {
                wrong.push(format!("killed after {PROCESS_TIMEOUT:?}"));
            }
            if !run.code.is_some_and(|c| allowed.contains(&c)) {
                wrong.push(format!("exit {:?}, allowed {allowed:?}", run.code));
            }
            if run.stderr.contains("panicked") {
                wrong.push("a panic message on stderr".into());
            }
            if run.code == Some(1) && !run.stderr.contains(kind.file_name()) {
                wrong.push(format!("stderr does not name `{}`", kind.file_name()));
            }
            if sha256(&input) != before {
                wrong.push("the input file changed".into());
            }
            if listing(input.parent().expect("input dir")) != files_before {
                wrong.push(format!(
                    "files left beside the input: {:?}",
                    listing(input.parent().expect("input dir"))
                ));
            }
            if !wrong.is_empty() {
                failures.push(format!(
                    "{kind:?} seed {seed:#x} case {case} ({what:?}): {}\n$ workcell {}\nstdout:\n{}\nstderr:\n{}\nmutated file:\n{}",
                    wrong.join("; "),
                    args.join(" "),
                    run.stdout,
                    run.stderr,
                    String::from_utf8_lossy(&bytes)
                ));
            }
        }
        // The sample must reach the error path, or "names the file" was never checked.
        assert!(
            codes.get(&Some(1)).is_some_and(|&n| n > 0),
            "{kind:?}: no case exited 1: {codes:?}"
        );
        summary.push(format!("{kind:?}: exit codes {codes:?}"));
    }
    eprintln!("{}", summary.join("; "));
    for (path, hash) in shipped.iter().zip(&shipped_hashes) {
        assert_eq!(&sha256(path), hash, "{} changed", path.display());
    }
    assert!(
        failures.is_empty(),
        "{} failing case(s); the first:\n{}",
        failures.len(),
        failures
            .iter()
            .take(3)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n\n")
    );
}

// ---------------------------------------------------------------------------------------------
// The mutator itself: a harness whose mutations never change anything would pass vacuously.

#[test]
fn the_mutator_finds_numbers_keys_elements_and_tables_in_the_shipped_files() {
    let urdf = Kind::Urdf.seed_text();
    let dh = Kind::Dh.seed_text();
    let scene = Kind::Scene.seed_text();
    assert!(numbers(&dh).len() > 50, "{}", numbers(&dh).len());
    assert!(keys(&dh).len() > 50);
    assert!(keys(&urdf).len() > 50);
    assert!(elements(&urdf).len() > 20);
    assert!(tables(&scene).len() >= 5);
    assert_eq!(
        numbers(b"a = -1.5e3, b2 = 7"),
        vec![(4, 10), (17, 18)],
        "a number inside a key (`b2`) is not a number"
    );
    assert_eq!(
        elements(b"<a><b x=\"1\"/></a>"),
        vec![(0, 17), (3, 13)],
        "an element spans to its `/>` or its closing tag"
    );
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let changed = (0..200)
        .filter(|_| mutate(&mut rng, Kind::Dh, &dh).0 != dh)
        .count();
    assert!(
        changed > 190,
        "only {changed} of 200 mutations changed the file"
    );
}
