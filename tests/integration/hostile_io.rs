//! The I/O boundary under hostile use (issue 7, sections 2 and 3), one case per class, each
//! through the real binary with a timeout (a hang fails instead of blocking CI). Every case
//! asserts the exit code, the message, that no input changed (SHA-256 before and after) and
//! that no temp file remains.
//!
//! Bugs guarded: `println!` panicking on a closed pipe or `/dev/full`; a FIFO input blocking
//! forever; a symlink to `/dev/zero` or a huge file read into memory; outputs renamed over
//! inputs, over each other, over device nodes or over symlinks; a partial set of outputs after
//! a late failure; temp files left by SIGINT; `run` verifying a file instead of the plan it made.

use std::io::Read as _;
use std::os::fd::FromRawFd as _;
use std::os::unix::fs::{FileTypeExt as _, OpenOptionsExt as _};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use sha2::{Digest as _, Sha256};

use super::cli::{Run, repo};

/// Longer than any honest run of these commands on a loaded 2-core machine; a hang fails.
const TIMEOUT: Duration = Duration::from_secs(60);

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_workcell"));
    c.env_remove("WORKCELL_MAX_INPUT_MIB");
    c
}

/// Waits for `child` with [`TIMEOUT`], killing it (and failing the test) when it hangs.
/// stdout and stderr, when piped, are drained on threads so a full pipe cannot stall it.
fn wait_bounded(mut child: Child, what: &str) -> Run {
    let drain = |r: Option<Box<dyn std::io::Read + Send>>| {
        std::thread::spawn(move || {
            let mut s = Vec::new();
            if let Some(mut r) = r {
                let _ = r.read_to_end(&mut s);
            }
            String::from_utf8_lossy(&s).into_owned()
        })
    };
    let out = drain(child.stdout.take().map(|s| Box::new(s) as _));
    let err = drain(child.stderr.take().map(|s| Box::new(s) as _));
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("try_wait") {
            break status;
        }
        if started.elapsed() > TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            panic!("`{what}` hung for more than {TIMEOUT:?} and was killed");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    Run {
        code: status.code().unwrap_or_else(|| {
            -std::os::unix::process::ExitStatusExt::signal(&status).unwrap_or(0)
        }),
        stdout: out.join().expect("stdout thread"),
        stderr: err.join().expect("stderr thread"),
    }
}

/// Runs the binary in `dir` with piped stdout/stderr and a timeout.
fn run_in(dir: &Path, args: &[&str]) -> Run {
    let child = bin()
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn workcell");
    wait_bounded(child, &args.join(" "))
}

/// A fresh directory with a copy of the paper scene (`scenes/s.toml`) and its two robot files
/// (`robots/`), so that no test can touch the repository's own files.
fn cell(test: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("hostile_io")
        .join(test);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("scenes")).expect("scratch dir");
    std::fs::create_dir_all(dir.join("robots")).expect("scratch dir");
    for f in [
        "scenes/paper_workcell.toml",
        "robots/kuka_kr.dh.toml",
        "robots/kuka_kr.urdf",
    ] {
        let to = dir.join(f.replace("paper_workcell", "s"));
        std::fs::copy(repo(f), to).expect("copy fixture");
    }
    dir
}

/// SHA-256 of every regular file under `dir` (recursively), by relative path, sorted.
fn hashes(dir: &Path) -> Vec<(String, String)> {
    fn walk(base: &Path, dir: &Path, out: &mut Vec<(String, String)>) {
        for e in std::fs::read_dir(dir).expect("read dir") {
            let path = e.expect("entry").path();
            let meta = std::fs::symlink_metadata(&path).expect("metadata");
            if meta.is_dir() {
                walk(base, &path, out);
            } else if meta.is_file() {
                let rel = path
                    .strip_prefix(base)
                    .expect("prefix")
                    .display()
                    .to_string();
                // The sparse oversize fixture is known by its length: hashing 1 GiB of zeros
                // would take longer than the command under test.
                if meta.len() > 16 << 20 {
                    out.push((rel, format!("{} bytes", meta.len())));
                    continue;
                }
                let digest = Sha256::digest(std::fs::read(&path).expect("read"));
                out.push((rel, format!("{digest:x}")));
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

fn inputs(dir: &Path) -> Vec<(String, String)> {
    hashes(dir)
        .into_iter()
        .filter(|(p, _)| p.starts_with("scenes/") || p.starts_with("robots/"))
        .collect()
}

/// Every file under `dir` whose name looks like one of our temp files.
fn temps(dir: &Path) -> Vec<String> {
    hashes(dir)
        .into_iter()
        .map(|(p, _)| p)
        .filter(|p| p.ends_with(".tmp"))
        .collect()
}

#[track_caller]
fn assert_error(run: &Run, needles: &[&str]) {
    assert_eq!(
        run.code, 1,
        "expected exit 1\nstdout:\n{}\nstderr:\n{}",
        run.stdout, run.stderr
    );
    assert!(!run.stderr.contains("panicked"), "{}", run.stderr);
    for n in needles {
        assert!(
            run.stderr.contains(n),
            "stderr lacks {n:?}:\n{}",
            run.stderr
        );
    }
}

/// Runs `args` in `dir` and asserts exit 1 with `needles`, unchanged inputs, no temp file and
/// no new file at all (nothing was written).
#[track_caller]
fn assert_refused(dir: &Path, args: &[&str], needles: &[&str]) -> Run {
    let before = hashes(dir);
    let run = run_in(dir, args);
    assert_error(&run, needles);
    assert_eq!(hashes(dir), before, "files changed or appeared: {args:?}");
    assert!(temps(dir).is_empty(), "temp files left: {:?}", temps(dir));
    assert!(
        !run.stdout.contains("verdict"),
        "worked anyway:\n{}",
        run.stdout
    );
    run
}

fn mkfifo(path: &Path) {
    let c = std::ffi::CString::new(path.to_str().expect("utf-8 path")).expect("c path");
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0, "mkfifo");
}

/// Plans the paper scene into `dir/p.json` (the fixture most verify cases need).
fn planned(dir: &Path) {
    let run = run_in(dir, &["plan", "scenes/s.toml", "--out", "p.json", "-q"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
}

// ---------------------------------------------------------------------------------------------
// stdout: a closed pipe is quiet, a full device is an error; neither panics.

/// Runs `args` with stdout a pipe whose reader reads `read_first` bytes and then closes it
/// (0: closed before the child writes anything, so the first write surely fails).
fn with_closed_stdout(dir: &Path, args: &[&str], read_first: usize) -> Run {
    let mut fds = [0; 2];
    // SAFETY: `fds` has room for the two descriptors pipe2 writes.
    assert_eq!(unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC) }, 0);
    // SAFETY: both descriptors were just created and are owned here only.
    let (mut reader, writer) = unsafe {
        (
            std::fs::File::from_raw_fd(fds[0]),
            std::fs::File::from_raw_fd(fds[1]),
        )
    };
    let mut cmd = bin();
    cmd.args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::from(writer))
        .stderr(Stdio::piped());
    let child = cmd.spawn().expect("spawn workcell");
    // The parent's copy of the write end lives in `cmd`; drop it so EOF/EPIPE can happen.
    drop(cmd);
    if read_first == 0 {
        drop(reader);
    } else {
        let reading = std::thread::spawn(move || {
            let mut buf = vec![0; read_first];
            let _ = reader.read_exact(&mut buf);
            drop(reader);
        });
        let run = wait_bounded(child, &args.join(" "));
        reading.join().expect("reader thread");
        return run;
    }
    wait_bounded(child, &args.join(" "))
}

#[test]
fn a_closed_stdout_pipe_is_a_quiet_success() {
    let dir = cell("closed_pipe");
    let before = inputs(&dir);
    for read_first in [0, 1] {
        for args in [
            vec!["check", "--json", "scenes/s.toml"],
            vec!["check", "scenes/s.toml"],
            vec![
                "inspect",
                "robots/kuka_kr.dh.toml",
                "--joints-deg",
                "0,-40,-120,0,30,0",
                "--json",
            ],
        ] {
            let run = with_closed_stdout(&dir, &args, read_first);
            assert_eq!(
                run.code, 0,
                "{args:?} after {read_first} byte(s):\n{}",
                run.stderr
            );
            assert!(
                run.stderr.is_empty(),
                "{args:?}: not quiet:\n{}",
                run.stderr
            );
        }
    }
    // `plan` still writes its plan: files are committed before the summary is printed.
    let run = with_closed_stdout(&dir, &["plan", "scenes/s.toml", "--out", "p.json", "-q"], 0);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(!run.stderr.contains("panicked"), "{}", run.stderr);
    assert!(dir.join("p.json").is_file());
    assert_eq!(inputs(&dir), before);
    assert!(temps(&dir).is_empty());
}

#[test]
fn a_closed_stdout_pipe_keeps_a_failed_verdict() {
    // A broken pipe must not turn a failure into a success: a plan for a stricter clearance
    // fails verification whether or not anyone reads the verdict.
    let dir = cell("closed_pipe_fail");
    planned(&dir);
    let args = [
        "verify",
        "scenes/s.toml",
        "--plan",
        "p.json",
        "--min-clearance-mm",
        "1000",
    ];
    let run = with_closed_stdout(&dir, &args, 0);
    assert_eq!(run.code, 4, "{}", run.stderr);
    assert!(!run.stderr.contains("panicked"), "{}", run.stderr);
}

#[test]
fn stdout_on_dev_full_is_an_error_not_a_panic() {
    let dir = cell("dev_full");
    let before = inputs(&dir);
    for args in [
        vec!["check", "--json", "scenes/s.toml"],
        vec!["check", "scenes/s.toml"],
        vec![
            "inspect",
            "robots/kuka_kr.dh.toml",
            "--joints-deg",
            "0,-40,-120,0,30,0",
        ],
    ] {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .expect("/dev/full");
        let child = bin()
            .args(&args)
            .current_dir(&dir)
            .stdout(Stdio::from(full))
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn");
        let run = wait_bounded(child, &args.join(" "));
        assert_error(
            &run,
            &["error: cannot write to stdout", "No space left on device"],
        );
    }
    assert_eq!(inputs(&dir), before);
}

// ---------------------------------------------------------------------------------------------
// Inputs: regular files only, never blocking, bounded in size, UTF-8.

#[test]
fn a_fifo_as_robot_scene_or_plan_is_refused_without_blocking() {
    let dir = cell("fifo_input");
    mkfifo(&dir.join("robots/fifo.dh.toml"));
    let scene = std::fs::read_to_string(dir.join("scenes/s.toml")).expect("scene");
    let text = scene.replace("../robots/kuka_kr.dh.toml", "../robots/fifo.dh.toml");
    assert_ne!(text, scene, "the fixture names the DH robot");
    std::fs::write(dir.join("scenes/fifo_robot.toml"), text).expect("write");
    let started = Instant::now();
    assert_refused(
        &dir,
        &["check", "scenes/fifo_robot.toml"],
        &["robots/fifo.dh.toml", "FIFO", "expected a regular file"],
    );
    assert!(started.elapsed() < Duration::from_secs(20));
    mkfifo(&dir.join("scenes/fifo.toml"));
    assert_refused(
        &dir,
        &["check", "scenes/fifo.toml"],
        &["scenes/fifo.toml", "FIFO"],
    );
    mkfifo(&dir.join("plan.json"));
    assert_refused(
        &dir,
        &["verify", "scenes/s.toml", "--plan", "plan.json"],
        &["plan.json", "FIFO"],
    );
}

#[test]
fn a_symlink_to_dev_zero_is_refused_as_scene_robot_and_plan() {
    let dir = cell("dev_zero");
    std::os::unix::fs::symlink("/dev/zero", dir.join("scenes/zero.toml")).expect("symlink");
    std::os::unix::fs::symlink("/dev/zero", dir.join("robots/zero.urdf")).expect("symlink");
    std::os::unix::fs::symlink("/dev/zero", dir.join("zero.json")).expect("symlink");
    let scene = std::fs::read_to_string(dir.join("scenes/s.toml")).expect("scene");
    let text = scene.replace("../robots/kuka_kr.urdf", "../robots/zero.urdf");
    std::fs::write(dir.join("scenes/zero_robot.toml"), text).expect("write");
    let started = Instant::now();
    for (args, name) in [
        (vec!["check", "scenes/zero.toml"], "zero.toml"),
        (vec!["check", "scenes/zero_robot.toml"], "zero.urdf"),
        (
            vec!["inspect", "robots/zero.urdf", "--joints-deg", "0"],
            "zero.urdf",
        ),
        (
            vec!["verify", "scenes/s.toml", "--plan", "zero.json"],
            "zero.json",
        ),
    ] {
        assert_refused(
            &dir,
            &args,
            &[name, "character device", "expected a regular file"],
        );
    }
    // Refused from the metadata, not after reading gigabytes.
    assert!(started.elapsed() < Duration::from_secs(20));
    assert_refused(&dir, &["check", "scenes"], &["is a directory"]);
}

#[test]
fn an_oversize_input_is_refused_before_reading_it() {
    let dir = cell("oversize");
    // Sparse: 1 GiB of length, no blocks; reading it whole would allocate 1 GiB.
    let f = std::fs::File::create(dir.join("scenes/huge.toml")).expect("create");
    f.set_len(1 << 30).expect("set_len");
    drop(f);
    let started = Instant::now();
    assert_refused(
        &dir,
        &["check", "scenes/huge.toml"],
        &[
            "huge.toml",
            "larger than the input limit of 64 MiB",
            "WORKCELL_MAX_INPUT_MIB",
        ],
    );
    assert!(started.elapsed() < Duration::from_secs(20));

    // The limit is overridable: 1 MiB refuses a 2 MiB robot file that 64 MiB would read.
    let big = dir.join("robots/big.urdf");
    let mut text = std::fs::read_to_string(dir.join("robots/kuka_kr.urdf")).expect("urdf");
    let pad = format!("<!-- {} -->\n", "x".repeat(1 << 21));
    text.push_str(&pad);
    std::fs::write(&big, text).expect("write");
    let args = [
        "inspect",
        "robots/big.urdf",
        "--joints-deg",
        "0,-40,-120,0,30,0",
    ];
    let run = run_in(&dir, &args);
    assert_eq!(
        run.code, 0,
        "the 64 MiB default reads 2 MiB:\n{}",
        run.stderr
    );
    let child = bin()
        .args(args)
        .env("WORKCELL_MAX_INPUT_MIB", "1")
        .current_dir(&dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    assert_error(
        &wait_bounded(child, "inspect with a 1 MiB limit"),
        &["big.urdf", "input limit of 1 MiB"],
    );
    let child = bin()
        .args(args)
        .env("WORKCELL_MAX_INPUT_MIB", "lots")
        .current_dir(&dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    assert_error(
        &wait_bounded(child, "inspect with a bad limit"),
        &["WORKCELL_MAX_INPUT_MIB = `lots`", "whole number of MiB"],
    );
}

#[test]
fn a_non_utf8_scene_is_named_with_its_position() {
    let dir = cell("latin1");
    let mut bytes = std::fs::read(dir.join("scenes/s.toml")).expect("scene");
    bytes.splice(0..0, b"# caf\xe9\n".iter().copied());
    std::fs::write(dir.join("scenes/latin1.toml"), bytes).expect("write");
    assert_refused(
        &dir,
        &["check", "scenes/latin1.toml"],
        &["scenes/latin1.toml:1:6", "not UTF-8"],
    );
}

// ---------------------------------------------------------------------------------------------
// Outputs: never onto an input or onto each other, never replacing devices or symlinks, all or
// none.

#[test]
fn an_output_onto_an_input_is_refused_naming_both() {
    let dir = cell("onto_input");
    planned(&dir);
    let cases: &[(&[&str], &[&str])] = &[
        (
            &[
                "verify",
                "scenes/s.toml",
                "--plan",
                "p.json",
                "--report",
                "p.json",
            ],
            &["--report p.json", "input --plan p.json"],
        ),
        (
            &[
                "verify",
                "scenes/s.toml",
                "--plan",
                "p.json",
                "--plot",
                "scenes/s.toml",
            ],
            &["--plot scenes/s.toml", "input scene"],
        ),
        (
            &[
                "verify",
                "scenes/s.toml",
                "--plan",
                "p.json",
                "--junit",
                "robots/kuka_kr.urdf",
            ],
            &["--junit robots/kuka_kr.urdf", "robot file of arm `R2`"],
        ),
        (
            &["plan", "scenes/s.toml", "--out", "robots/kuka_kr.dh.toml"],
            &["--out robots/kuka_kr.dh.toml", "robot file of arm `R1`"],
        ),
        (
            &["run", "scenes/s.toml", "--out", "scenes/s.toml"],
            &["--out scenes/s.toml", "input scene"],
        ),
        (
            &[
                "run",
                "scenes/s.toml",
                "--out",
                "x.json",
                "--report",
                "robots/../scenes/s.toml",
            ],
            &["--report robots/../scenes/s.toml", "input scene"],
        ),
    ];
    for (args, needles) in cases {
        assert_refused(&dir, args, needles);
    }
    // Through a symlink or a hard link it is the same file.
    std::os::unix::fs::symlink("p.json", dir.join("alias.json")).expect("symlink");
    std::fs::hard_link(dir.join("p.json"), dir.join("hard.json")).expect("hard link");
    for alias in ["alias.json", "hard.json"] {
        assert_refused(
            &dir,
            &[
                "verify",
                "scenes/s.toml",
                "--plan",
                "p.json",
                "--mcap",
                alias,
            ],
            &["refusing to overwrite an input"],
        );
    }
}

#[test]
fn two_outputs_onto_one_file_are_refused_naming_both() {
    let dir = cell("same_output");
    planned(&dir);
    // `run --out x.mcap` would write the plan and its default trace `x.mcap` to one file.
    assert_refused(
        &dir,
        &["run", "scenes/s.toml", "--out", "x.mcap"],
        &["default trace", "--out x.mcap", "same file"],
    );
    assert_refused(
        &dir,
        &[
            "verify",
            "scenes/s.toml",
            "--plan",
            "p.json",
            "--report",
            "r.json",
            "--junit",
            "./r.json",
        ],
        &["--junit ./r.json and --report r.json", "same file"],
    );
}

#[test]
fn an_output_onto_a_symlink_replaces_its_target_and_keeps_the_link() {
    let dir = cell("symlink_out");
    std::fs::write(dir.join("real.json"), "old\n").expect("write");
    std::os::unix::fs::symlink("real.json", dir.join("link.json")).expect("symlink");
    let before = inputs(&dir);
    let run = run_in(&dir, &["plan", "scenes/s.toml", "--out", "link.json", "-q"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let meta = std::fs::symlink_metadata(dir.join("link.json")).expect("link");
    assert!(
        meta.file_type().is_symlink(),
        "the link was replaced by a file"
    );
    let text = std::fs::read_to_string(dir.join("real.json")).expect("target");
    assert!(text.contains("workcell-plan/2"), "{text}");
    assert_eq!(inputs(&dir), before);
    assert!(temps(&dir).is_empty());
    // A dangling link is refused (documented): its target is not created behind the user.
    std::os::unix::fs::symlink("missing/x.json", dir.join("dangling.json")).expect("symlink");
    assert_refused(
        &dir,
        &["plan", "scenes/s.toml", "--out", "dangling.json"],
        &["dangling symbolic link", "missing/x.json"],
    );
}

#[test]
fn outputs_onto_a_fifo_or_a_char_device_are_written_through() {
    let dir = cell("through");
    planned(&dir);
    let fifo = dir.join("report.fifo");
    mkfifo(&fifo);
    // No reader: reported, not waited for; nothing else written.
    assert_refused(
        &dir,
        &[
            "verify",
            "scenes/s.toml",
            "--plan",
            "p.json",
            "--report",
            "report.fifo",
            "--plot",
            "o.svg",
        ],
        &["--report report.fifo", "no reader"],
    );
    // With a reader the report arrives through the FIFO, which stays a FIFO.
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(fifo).expect("read fifo"))
    };
    // The reader must have opened the FIFO before the writer's non-blocking open.
    std::thread::sleep(Duration::from_millis(300));
    let run = run_in(
        &dir,
        &[
            "verify",
            "scenes/s.toml",
            "--plan",
            "p.json",
            "--report",
            "report.fifo",
            "--junit",
            "/dev/null",
            "--mcap",
            "/dev/null",
        ],
    );
    // Release the reader should the command have failed without opening the FIFO.
    let _ = std::fs::OpenOptions::new()
        .write(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(&fifo);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let report = reader.join().expect("reader");
    assert!(report.contains("workcell-verify/1"), "{report}");
    assert!(
        std::fs::metadata(&fifo)
            .expect("fifo")
            .file_type()
            .is_fifo()
    );
    let null = std::fs::metadata("/dev/null").expect("/dev/null");
    assert!(null.file_type().is_char_device(), "/dev/null was replaced");
    assert!(temps(&dir).is_empty());
    // A full device fails the command with exit 1, and the regular outputs are not committed.
    let before = hashes(&dir);
    let run = run_in(
        &dir,
        &[
            "verify",
            "scenes/s.toml",
            "--plan",
            "p.json",
            "--report",
            "r.json",
            "--plot",
            "/dev/full",
        ],
    );
    assert_error(&run, &["--plot /dev/full", "cannot write", "No space left"]);
    assert!(!run.stdout.contains("verdict"), "{}", run.stdout);
    assert_eq!(hashes(&dir), before);
    assert!(temps(&dir).is_empty());
    assert!(
        std::fs::metadata("/dev/full")
            .expect("full")
            .file_type()
            .is_char_device()
    );
}

#[test]
fn an_output_onto_dev_stdout_goes_through_our_stdout() {
    // Redirected to a regular file, `/dev/stdout` resolves to that file: replacing it would
    // unlink the file the shell opened and lose the summary printed after the report.
    let dir = cell("dev_stdout");
    planned(&dir);
    let out_path = dir.join("out.txt");
    let out = std::fs::File::create(&out_path).expect("create");
    let child = bin()
        .args([
            "verify",
            "scenes/s.toml",
            "--plan",
            "p.json",
            "--report",
            "/dev/stdout",
            "-q",
        ])
        .current_dir(&dir)
        .stdout(Stdio::from(out))
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let run = wait_bounded(child, "verify --report /dev/stdout");
    assert_eq!(run.code, 0, "{}", run.stderr);
    let text = std::fs::read_to_string(&out_path).expect("out.txt");
    assert!(
        text.starts_with('{') && text.contains("workcell-verify/1"),
        "{text}"
    );
    let verdict = text
        .find("verdict: PASS")
        .expect("the verdict follows the report");
    assert!(
        text.find("workcell-verify/1").is_some_and(|r| r < verdict),
        "{text}"
    );
    assert!(temps(&dir).is_empty());
    // Piped, the same: the report, then the verdict.
    let run = run_in(
        &dir,
        &[
            "verify",
            "scenes/s.toml",
            "--plan",
            "p.json",
            "--report",
            "/dev/stdout",
            "-q",
        ],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let report_at = run
        .stdout
        .find("workcell-verify/1")
        .expect("report on stdout");
    assert!(
        report_at < run.stdout.find("verdict: PASS").expect("verdict"),
        "{}",
        run.stdout
    );
}

#[test]
fn a_missing_output_directory_fails_before_any_work_and_writes_nothing() {
    let dir = cell("missing_dir");
    planned(&dir);
    let run = assert_refused(
        &dir,
        &[
            "verify",
            "scenes/s.toml",
            "--plan",
            "p.json",
            "--plot",
            "o.svg",
            "--report",
            "nodir/r.json",
        ],
        &[
            "--report nodir/r.json",
            "the directory nodir does not exist",
        ],
    );
    assert!(run.stdout.is_empty(), "{}", run.stdout);
    assert!(!dir.join("o.svg").exists());
    assert_refused(
        &dir,
        &["run", "scenes/s.toml", "--out", "nodir/p.json"],
        &["--out nodir/p.json", "does not exist"],
    );
    assert_refused(
        &dir,
        &[
            "verify",
            "scenes/s.toml",
            "--plan",
            "p.json",
            "--report",
            "scenes",
        ],
        &["--report scenes", "is a directory"],
    );
    assert_refused(
        &dir,
        &[
            "verify",
            "scenes/s.toml",
            "--plan",
            "p.json",
            "--junit",
            "p.json/j.xml",
        ],
        &[
            "--junit p.json/j.xml",
            "p.json is a regular file, not a directory",
        ],
    );
    // `--cspace-out` wants a directory, and says so when given a file.
    assert_refused(
        &dir,
        &[
            "plan",
            "scenes/s.toml",
            "--out",
            "q.json",
            "--cspace-out",
            "p.json",
        ],
        &["--cspace-out p.json", "expected a directory"],
    );
}

#[test]
fn sigint_during_run_leaves_no_temp_file() {
    let dir = cell("sigint");
    let before = inputs(&dir);
    for delay_ms in [150, 500, 900, 1400] {
        let child = bin()
            .args(["run", "scenes/s.toml", "--out", "p.json", "-q"])
            .current_dir(&dir)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn");
        std::thread::sleep(Duration::from_millis(delay_ms));
        let status = Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status()
            .expect("kill");
        assert!(status.success());
        let run = wait_bounded(child, "run interrupted");
        assert!(
            run.code == 130 || run.code == 0,
            "after {delay_ms} ms: exit {}\n{}",
            run.code,
            run.stderr
        );
        assert!(!run.stderr.contains("panicked"), "{}", run.stderr);
        assert!(
            temps(&dir).is_empty(),
            "after {delay_ms} ms: {:?}",
            temps(&dir)
        );
        if run.code == 130 {
            // Interrupted before the commit: nothing or everything, never half a set.
            let plan = dir.join("p.json").exists();
            assert_eq!(plan, dir.join("p.mcap").exists(), "after {delay_ms} ms");
        }
        let _ = std::fs::remove_file(dir.join("p.json"));
        let _ = std::fs::remove_file(dir.join("p.mcap"));
    }
    assert_eq!(inputs(&dir), before);
}

// ---------------------------------------------------------------------------------------------
// Pairing and what `run` says it wrote.

#[test]
fn run_lists_its_files_and_pairs_report_and_trace_with_the_plan_bytes() {
    let dir = cell("pairing");
    let before = inputs(&dir);
    let run = run_in(
        &dir,
        &[
            "run",
            "scenes/s.toml",
            "--out",
            "p.json",
            "--report",
            "r.json",
            "-q",
        ],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let verdict = run.stdout.find("verdict: PASS").expect("verdict");
    assert!(
        run.stdout
            .trim_end()
            .lines()
            .last()
            .unwrap_or_default()
            .starts_with("verdict: PASS"),
        "the verdict is the last line:\n{}",
        run.stdout
    );
    for f in ["wrote p.json", "wrote p.mcap", "wrote r.json"] {
        let at = run
            .stdout
            .find(f)
            .unwrap_or_else(|| panic!("{f} missing:\n{}", run.stdout));
        assert!(
            at < verdict,
            "files are listed before the verdict line:\n{}",
            run.stdout
        );
    }
    let plan = std::fs::read(dir.join("p.json")).expect("plan");
    let sha = format!("{:x}", Sha256::digest(&plan));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("r.json")).expect("report"))
            .expect("report json");
    assert_eq!(report["plan"]["sha256"], sha.as_str());
    let mcap = std::fs::read(dir.join("p.mcap")).expect("mcap");
    let needle = sha.as_bytes();
    assert!(
        mcap.windows(needle.len()).any(|w| w == needle),
        "the MCAP metadata lacks plan_sha256 {sha}"
    );
    // `verify` hashes the plan bytes it reads: the same digest for the same file.
    let run = run_in(
        &dir,
        &[
            "verify",
            "scenes/s.toml",
            "--plan",
            "p.json",
            "--report",
            "r2.json",
            "-q",
        ],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("r2.json")).expect("report"))
            .expect("report json");
    assert_eq!(report["plan"]["sha256"], sha.as_str());
    assert_eq!(inputs(&dir), before);
    assert!(temps(&dir).is_empty());
}

// ---------------------------------------------------------------------------------------------
// Human messages.

#[test]
fn numbers_in_messages_are_short_and_negative_options_read_alike() {
    let dir = cell("numbers");
    let scene = std::fs::read_to_string(dir.join("scenes/s.toml")).expect("scene");
    let margin = scene
        .lines()
        .find(|l| l.starts_with("safety_margin_mm"))
        .expect("margin line")
        .to_string();
    std::fs::write(
        dir.join("scenes/huge.toml"),
        scene.replace(&margin, "safety_margin_mm = -1e308"),
    )
    .expect("write");
    let run = assert_refused(&dir, &["check", "scenes/huge.toml"], &["-1e308"]);
    assert!(!run.stderr.contains("0000000000"), "{}", run.stderr);

    let run = assert_refused(
        &dir,
        &[
            "inspect",
            "robots/kuka_kr.dh.toml",
            "--joints-deg",
            "0,-60,-120,0,30,0",
        ],
        &["-60 deg", "[-55, -30] deg"],
    );
    assert!(!run.stderr.contains("-55.000000"), "{}", run.stderr);

    planned(&dir);
    let spaced = assert_refused(
        &dir,
        &["verify", "scenes/s.toml", "--plan", "p.json", "--dt", "-1"],
        &["--dt -1", "(0, 0.1] s"],
    );
    let joined = assert_refused(
        &dir,
        &["verify", "scenes/s.toml", "--plan", "p.json", "--dt=-1"],
        &["--dt -1"],
    );
    assert_eq!(spaced.stderr, joined.stderr);
    assert_refused(
        &dir,
        &[
            "verify",
            "scenes/s.toml",
            "--plan",
            "p.json",
            "--dt",
            "1e308",
        ],
        &["--dt 1e308"],
    );
}
