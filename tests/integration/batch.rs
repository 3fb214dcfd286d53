//! `verify-batch` and `merge-junit` through the real binary: thread-count independence,
//! sharded runs merged back to the unsharded bytes (for every shard count 1..=7 every entry
//! runs exactly once), entries that fail or cannot run, shard variables, bad manifests, and the
//! shipped CI examples run as written.

use std::path::{Path, PathBuf};
use std::process::Command;

use super::cli::{Run, repo};

/// Every variable `verify-batch` reads a shard from: removed from each child, so a test run
/// inside a CI matrix or an Indexed Job is not sharded by its own engine.
const SHARD_VARS: [&str; 7] = [
    "WORKCELL_SHARD",
    "WORKCELL_SHARD_COUNT",
    "JOB_COMPLETION_INDEX",
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_COUNT",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_STEP",
];

/// Variables set for one child process.
type Env<'a> = Vec<(&'a str, &'a str)>;

fn workcell_env(args: &[&str], env: &[(&str, &str)]) -> Run {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_workcell"));
    cmd.args(args).current_dir(env!("CARGO_MANIFEST_DIR"));
    for v in SHARD_VARS {
        cmd.env_remove(v);
    }
    for (k, v) in env {
        cmd.env(k, v);
    }
    let out = cmd.output().expect("the workcell binary runs");
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

fn scratch_dir(test: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(test);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn s(p: &Path) -> &str {
    p.to_str().expect("UTF-8 path")
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The `"index"` values of the JSON summary's entries, in order.
fn json_indices(path: &Path) -> Vec<u64> {
    let doc: serde_json::Value = serde_json::from_str(&read(path)).expect("JSON");
    doc["entries"]
        .as_array()
        .expect("entries")
        .iter()
        .map(|e| e["index"].as_u64().expect("index"))
        .collect()
}

#[test]
fn the_shipped_batch_passes_with_identical_outputs_for_1_and_3_threads() {
    let dir = scratch_dir("batch_threads");
    let mut outputs = Vec::new();
    for threads in ["1", "3"] {
        let junit = dir.join(format!("t{threads}.xml"));
        let json = dir.join(format!("t{threads}.json"));
        let run = workcell_env(
            &[
                "verify-batch",
                "batches/shipped.toml",
                "--threads",
                threads,
                "--junit",
                s(&junit),
                "--json",
                s(&json),
            ],
            &[],
        );
        assert_eq!(run.code, 0, "{}{}", run.stdout, run.stderr);
        assert!(
            run.stderr.contains("no --shard and no shard variable"),
            "{}",
            run.stderr
        );
        outputs.push((run.stdout, read(&junit), read(&json)));
    }
    assert_eq!(outputs[0], outputs[1]);
    let (stdout, junit, json) = &outputs[0];
    assert!(
        stdout.ends_with("batch: 8 run, 8 pass, 0 fail, 0 error; exit 0\n"),
        "{stdout}"
    );
    assert_eq!(junit.matches("<testsuite ").count(), 8);
    assert!(junit.contains(r#"tests="24" failures="0" errors="0""#));
    assert_eq!(
        json_indices(&dir.join("t1.json")),
        (0..8).collect::<Vec<_>>()
    );
    // Each entry's figures are the ones `verify` prints for the same plan and options.
    let single = super::cli::workcell(&[
        "verify",
        "scenes/paper_workcell.toml",
        "--plan",
        "batches/plans/paper_bfs.json",
        "--min-clearance-mm",
        "25",
        "--quiet",
    ]);
    assert_eq!(single.code, 0);
    let verdict = single.stdout.trim_end().trim_start_matches("verdict: ");
    assert!(
        stdout.contains(&format!("  [5] paper-bfs-25mm: {verdict}\n")),
        "{stdout}"
    );
    assert!(json.contains("\"required_clearance_m\": 0.025"), "{json}");
}

#[test]
fn four_shards_merged_equal_the_unsharded_junit() {
    let dir = scratch_dir("batch_merge4");
    let whole = dir.join("whole.xml");
    let run = workcell_env(
        &[
            "verify-batch",
            "batches/shipped.toml",
            "-q",
            "--junit",
            s(&whole),
        ],
        &[],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    // Each shard from another source: the flag and each engine's variables.
    let shard_files: Vec<PathBuf> = (0..4).map(|k| dir.join(format!("s{k}.xml"))).collect();
    let sources: [(Vec<&str>, Env); 4] = [
        (vec!["--shard", "0/4"], vec![]),
        (vec![], vec![("WORKCELL_SHARD", "1/4")]),
        (
            vec![],
            vec![("JOB_COMPLETION_INDEX", "2"), ("WORKCELL_SHARD_COUNT", "4")],
        ),
        (
            vec![],
            vec![
                ("SLURM_ARRAY_TASK_ID", "7"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
                ("SLURM_ARRAY_TASK_MIN", "1"),
                ("SLURM_ARRAY_TASK_STEP", "2"),
            ],
        ),
    ];
    for (k, (flags, env)) in sources.iter().enumerate() {
        let mut args = vec!["verify-batch", "batches/shipped.toml", "-q", "--junit"];
        args.push(s(&shard_files[k]));
        args.extend(flags);
        let run = workcell_env(&args, env);
        assert_eq!(run.code, 0, "{}", run.stderr);
        assert!(
            run.stderr.contains(&format!("shard {k}/4 (")),
            "{}",
            run.stderr
        );
        assert_eq!(read(&shard_files[k]).matches("<testsuite ").count(), 2);
    }
    let merged = dir.join("merged.xml");
    let mut args = vec!["merge-junit", s(&merged)];
    args.extend(shard_files.iter().rev().map(|p| s(p)));
    let run = workcell_env(&args, &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_eq!(read(&merged), read(&whole));
    // Shard 1 twice, or shard 3 missing, is refused and writes nothing.
    let refused = dir.join("refused.xml");
    for inputs in [
        vec![
            &shard_files[0],
            &shard_files[1],
            &shard_files[1],
            &shard_files[2],
            &shard_files[3],
        ],
        vec![&shard_files[0], &shard_files[1], &shard_files[2]],
    ] {
        let mut args = vec!["merge-junit", s(&refused)];
        args.extend(inputs.iter().map(|p| s(p)));
        let run = workcell_env(&args, &[]);
        assert_eq!(run.code, 1, "{}", run.stderr);
        assert!(!refused.exists());
    }
}

/// A manifest of `n` entries whose plans do not exist: each is an entry error at once.
fn missing_plans_manifest(dir: &Path, n: usize) -> PathBuf {
    let mut text = String::new();
    for i in 0..n {
        text.push_str(&format!(
            "[[entry]]\nscene = \"{}\"\nplan = \"missing/p{i}.json\"\n\n",
            s(&repo("scenes/paper_workcell.toml"))
        ));
    }
    let path = dir.join("missing.toml");
    std::fs::write(&path, text).expect("manifest");
    path
}

#[test]
fn for_every_shard_count_each_entry_runs_exactly_once_and_the_merge_is_the_whole() {
    let dir = scratch_dir("batch_counts");
    let n = 11;
    let manifest = missing_plans_manifest(&dir, n);
    let whole = dir.join("whole.xml");
    let run = workcell_env(
        &["verify-batch", s(&manifest), "-q", "--junit", s(&whole)],
        &[],
    );
    assert_eq!(run.code, 1, "{}", run.stderr);
    for count in 1..=7usize {
        let mut seen = vec![0usize; n];
        let mut files = Vec::new();
        for index in 0..count {
            let shard = format!("{index}/{count}");
            let junit = dir.join(format!("c{count}_{index}.xml"));
            let json = dir.join(format!("c{count}_{index}.json"));
            let run = workcell_env(
                &[
                    "verify-batch",
                    s(&manifest),
                    "-q",
                    "--shard",
                    &shard,
                    "--junit",
                    s(&junit),
                    "--json",
                    s(&json),
                ],
                &[],
            );
            assert_eq!(run.code, 1, "{shard}: {}", run.stderr);
            for i in json_indices(&json) {
                seen[i as usize] += 1;
            }
            files.push(junit);
        }
        assert_eq!(seen, vec![1; n], "{count} shards");
        let merged = dir.join(format!("c{count}_merged.xml"));
        let mut args = vec!["merge-junit", s(&merged)];
        args.extend(files.iter().map(|p| s(p)));
        let run = workcell_env(&args, &[]);
        assert_eq!(
            run.code, 1,
            "the merge exits with the worst entry: {}",
            run.stderr
        );
        assert_eq!(read(&merged), read(&whole), "{count} shards");
    }
}

#[test]
fn a_failing_and_a_broken_entry_are_their_own_results_and_the_worst_code_wins() {
    let dir = scratch_dir("batch_mixed");
    let scene = repo("scenes/paper_workcell.toml");
    let bfs = repo("batches/plans/paper_bfs.json");
    let not_a_plan = dir.join("not_a_plan.json");
    std::fs::write(&not_a_plan, "{\"format\": 1}").expect("write");
    let entry = |name: &str, plan: &Path, extra: &str| {
        format!(
            "[[entry]]\nname = \"{name}\"\nscene = \"{}\"\nplan = \"{}\"\n{extra}\n",
            s(&scene),
            s(plan)
        )
    };
    let manifest = dir.join("mixed.toml");
    std::fs::write(
        &manifest,
        [
            entry("ok", &bfs, ""),
            entry("servo-fails", &bfs, "mode = \"servo\""),
            entry("broken", &not_a_plan, ""),
        ]
        .concat(),
    )
    .expect("manifest");
    let junit = dir.join("mixed.xml");
    let json = dir.join("mixed.json");
    let run = workcell_env(
        &[
            "verify-batch",
            s(&manifest),
            "--junit",
            s(&junit),
            "--json",
            s(&json),
        ],
        &[],
    );
    assert_eq!(run.code, 4, "{}{}", run.stdout, run.stderr);
    assert!(
        run.stdout
            .contains("  [1] servo-fails: FAIL: servo tracking"),
        "{}",
        run.stdout
    );
    assert!(
        run.stdout
            .contains("  [2] broken: ERROR: not a workcell plan: "),
        "{}",
        run.stdout
    );
    assert!(
        run.stdout
            .ends_with("batch: 3 run, 1 pass, 1 fail, 1 error; exit 4\n")
    );
    let xml = read(&junit);
    assert!(
        xml.contains(r#"tests="7" failures="1" errors="1""#),
        "{xml}"
    );
    assert!(
        xml.contains(r#"<testcase classname="broken" name="input">"#),
        "{xml}"
    );
    assert!(
        xml.contains("<error message=\"not a workcell plan: "),
        "{xml}"
    );
    let doc: serde_json::Value = serde_json::from_str(&read(&json)).expect("JSON");
    let outcomes: Vec<(&str, u64)> = doc["entries"]
        .as_array()
        .expect("entries")
        .iter()
        .map(|e| {
            (
                e["outcome"].as_str().expect("outcome"),
                e["exit_code"].as_u64().expect("code"),
            )
        })
        .collect();
    assert_eq!(outcomes, [("pass", 0), ("fail", 4), ("error", 1)]);
    assert_eq!(doc["totals"]["exit_code"], 4);
    assert!(
        doc["entries"][1]["first_failure"]
            .as_str()
            .is_some_and(|f| f.starts_with("servo tracking of arm `R1` out of tolerance"))
    );
    // Without the failing entry, the error decides: exit 1.
    let run = workcell_env(&["verify-batch", s(&manifest), "--shard", "0/3", "-q"], &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let run = workcell_env(&["verify-batch", s(&manifest), "--shard", "2/3", "-q"], &[]);
    assert_eq!(run.code, 1, "{}", run.stderr);
}

#[test]
fn bad_manifests_and_shard_variables_stop_the_whole_batch() {
    let dir = scratch_dir("batch_bad");
    let run = workcell_env(&["verify-batch", "no/such/manifest.toml"], &[]);
    assert_eq!(run.code, 1);
    assert!(
        run.stderr
            .contains("cannot load the batch manifest: cannot read no/such/manifest.toml"),
        "{}",
        run.stderr
    );
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        "[[entry]]\nscene = \"a.toml\"\nplan = \"p.json\"\nreport = \"r.json\"\n",
    )
    .expect("write");
    let run = workcell_env(&["verify-batch", s(&bad)], &[]);
    assert_eq!(run.code, 1);
    assert!(
        run.stderr.contains(&format!("{}:4:1: ", s(&bad))),
        "{}",
        run.stderr
    );
    assert!(
        run.stderr.contains("unknown field `report`"),
        "{}",
        run.stderr
    );
    let good = repo("batches/shipped.toml");
    let run = workcell_env(&["verify-batch", s(&good)], &[("WORKCELL_SHARD", "4/4")]);
    assert_eq!(run.code, 1);
    assert!(
        run.stderr
            .contains("environment variable WORKCELL_SHARD = `4/4`"),
        "{}",
        run.stderr
    );
    let run = workcell_env(
        &["verify-batch", s(&good)],
        &[("JOB_COMPLETION_INDEX", "0")],
    );
    assert_eq!(run.code, 1);
    assert!(
        run.stderr.contains("set WORKCELL_SHARD_COUNT"),
        "{}",
        run.stderr
    );
    let run = workcell_env(&["verify-batch", s(&good), "--shard", "4/4"], &[]);
    assert_eq!(run.code, 2, "a bad flag value is a usage error");
    // An output onto an input is refused before any replay.
    let run = workcell_env(
        &[
            "verify-batch",
            s(&good),
            "--junit",
            s(&repo("batches/plans/paper_bfs.json")),
        ],
        &[],
    );
    assert_eq!(run.code, 1);
    assert!(run.stderr.contains("paper_bfs.json"), "{}", run.stderr);
    assert!(!run.stderr.contains("[1/8]"), "{}", run.stderr);
}

/// The `workcell verify-batch ...` command of a YAML example, after `subst`: the line that
/// names it and the folded lines after it that continue it (`--flag value`), split into words
/// after the binary.
fn example_command(yaml: &str, subst: impl Fn(&str) -> String) -> Vec<String> {
    let lines: Vec<&str> = yaml.lines().collect();
    let start = lines
        .iter()
        .position(|l| l.contains("workcell verify-batch") && !l.trim_start().starts_with('#'))
        .expect("the example runs verify-batch");
    let mut text = String::new();
    for (k, line) in lines[start..].iter().enumerate() {
        let t = line.trim();
        if k > 0 && !t.starts_with("--") {
            break;
        }
        text.push_str(t);
        text.push(' ');
    }
    let mut words: Vec<String> = subst(&text)
        .split_whitespace()
        .map(str::to_string)
        .collect();
    let at = words
        .iter()
        .position(|w| w.ends_with("workcell"))
        .expect("the binary");
    words.split_off(at + 1)
}

#[test]
fn the_shipped_ci_examples_run_as_written_and_merge_to_the_unsharded_result() {
    let dir = scratch_dir("batch_examples");
    let whole = dir.join("whole.xml");
    let run = workcell_env(
        &[
            "verify-batch",
            "batches/shipped.toml",
            "-q",
            "--junit",
            s(&whole),
        ],
        &[],
    );
    assert_eq!(run.code, 0);
    // GitHub Actions: the matrix job's command for shards 0..4, then the merge job's.
    let gha = read(&repo("examples/ci/github-actions.yml"));
    assert!(!gha.contains('\t'), "YAML indents with spaces");
    assert!(gha.contains("shard: [0, 1, 2, 3]"));
    let gha_dir = dir.join("gha");
    std::fs::create_dir_all(gha_dir.join("shards")).expect("dir");
    for k in 0..4 {
        let cmd = example_command(&gha, |t| t.replace("${{ matrix.shard }}", &k.to_string()));
        assert_eq!(cmd[..2], ["verify-batch", "batches/shipped.toml"]);
        let args: Vec<String> = cmd
            .into_iter()
            .map(|w| {
                if w.starts_with("verify-shard-") {
                    s(&gha_dir.join("shards").join(&w)).to_string()
                } else {
                    w
                }
            })
            .collect();
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let run = workcell_env(&args, &[]);
        assert_eq!(run.code, 0, "{args:?}: {}", run.stderr);
    }
    let merge_line = gha
        .lines()
        .find(|l| l.contains("workcell merge-junit"))
        .expect("the merge job");
    assert!(
        merge_line.ends_with("merge-junit verify-batch.xml shards/verify-shard-*.xml"),
        "{merge_line}"
    );
    let mut shards: Vec<PathBuf> = std::fs::read_dir(gha_dir.join("shards"))
        .expect("shards")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "xml"))
        .collect();
    shards.sort();
    assert_eq!(shards.len(), 4);
    let merged = gha_dir.join("verify-batch.xml");
    let mut args = vec!["merge-junit", s(&merged)];
    args.extend(shards.iter().map(|p| s(p)));
    assert_eq!(workcell_env(&args, &[]).code, 0);
    assert_eq!(read(&merged), read(&whole));
    // Kubernetes: 4 completions, the index from JOB_COMPLETION_INDEX, the count set to match.
    let k8s = read(&repo("examples/ci/k8s-indexed-job.yaml"));
    for needle in [
        "completionMode: Indexed",
        "completions: 4",
        "parallelism: 4",
        "- name: WORKCELL_SHARD_COUNT\n              value: \"4\"",
    ] {
        assert!(k8s.contains(needle), "{needle}");
    }
    let results = dir.join("k8s");
    std::fs::create_dir_all(&results).expect("dir");
    let mut files = Vec::new();
    for k in 0..4 {
        let args = example_command(&k8s, |t| {
            t.replace("${JOB_COMPLETION_INDEX}", &k.to_string())
                .replace("/results", s(&results))
        });
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let index = k.to_string();
        let run = workcell_env(
            &args,
            &[
                ("JOB_COMPLETION_INDEX", &index),
                ("WORKCELL_SHARD_COUNT", "4"),
            ],
        );
        assert_eq!(run.code, 0, "{args:?}: {}", run.stderr);
        assert!(
            run.stderr.contains(&format!(
                "shard {k}/4 (JOB_COMPLETION_INDEX={k} and WORKCELL_SHARD_COUNT=4)"
            )),
            "{}",
            run.stderr
        );
        files.push(results.join(format!("verify-shard-{k}.xml")));
    }
    let merged = results.join("merged.xml");
    let mut args = vec!["merge-junit", s(&merged)];
    args.extend(files.iter().map(|p| s(p)));
    assert_eq!(workcell_env(&args, &[]).code, 0);
    assert_eq!(read(&merged), read(&whole));
}
