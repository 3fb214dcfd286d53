//! The crate's layering, read from the source: every `crate::<module>` path outside comments
//! names a module of a lower layer than the file it appears in (or the file's own module), so
//! no layer imports from one above it and no two modules import each other. A new upward
//! arrow fails here with the file, the line and both layers.
//!
//! Layers, bottom to top (README "Architecture"): the leaves `human`, `progress`, `geometry`,
//! `search`; then `files`; `robot`; `scene`; `collision`; {`cspace`, `plan`};
//! {`coordination`, `sim`}; `record`; `batch` (manifests, shards, batch `JUnit`); {`cli` (clap
//! types only), `limits` (an index)}; `commands`.

use std::path::Path;

/// Rank of each top-level module: a file may use modules of strictly lower rank.
const LAYERS: &[(&str, u32)] = &[
    ("human", 0),
    ("progress", 0),
    ("geometry", 0),
    ("search", 0),
    ("files", 1),
    ("robot", 2),
    ("scene", 3),
    ("collision", 4),
    ("cspace", 5),
    ("plan", 5),
    ("coordination", 6),
    ("sim", 6),
    ("record", 7),
    ("batch", 8),
    ("cli", 9),
    ("limits", 9),
    ("commands", 10),
];

fn rank(module: &str) -> Option<u32> {
    LAYERS.iter().find(|(m, _)| *m == module).map(|(_, r)| *r)
}

/// The top-level module a source file belongs to (`src/sim/replay.rs` → `sim`).
fn module_of(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).expect("a file under src/");
    let first = rel.components().next().expect("a path component");
    first
        .as_os_str()
        .to_string_lossy()
        .trim_end_matches(".rs")
        .to_string()
}

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .expect("read src/")
        .map(|e| e.expect("a directory entry").path())
        .collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// Every `crate::<name>` on a line, outside `//` comments.
fn crate_paths(line: &str) -> Vec<String> {
    let code = line.split("//").next().unwrap_or("");
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(at) = rest.find("crate::") {
        let tail = &rest[at + "crate::".len()..];
        let name: String = tail
            .chars()
            .take_while(|c| c.is_ascii_lowercase() || *c == '_' || c.is_ascii_digit())
            .collect();
        // `$crate::` in macros and `::crate::` are not paths of this crate's modules.
        let preceded = rest[..at].ends_with('$') || rest[..at].ends_with(':');
        if !name.is_empty() && !preceded {
            out.push(name);
        }
        rest = tail;
    }
    out
}

#[test]
fn no_module_imports_from_a_layer_above_it_or_beside_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    assert!(files.len() > 20, "found only {} source files", files.len());
    let mut violations = Vec::new();
    let mut checked = 0;
    for file in &files {
        let module = module_of(&src, file);
        if module == "lib" || module == "main" {
            continue;
        }
        let Some(own) = rank(&module) else {
            violations.push(format!(
                "{}: module `{module}` has no layer in tests/integration/layers.rs (add it)",
                file.display()
            ));
            continue;
        };
        let text = std::fs::read_to_string(file).expect("read a source file");
        for (n, line) in text.lines().enumerate() {
            for used in crate_paths(line) {
                if used == module {
                    continue;
                }
                checked += 1;
                match rank(&used) {
                    Some(r) if r < own => {}
                    Some(r) => violations.push(format!(
                        "{}:{}: `{module}` (layer {own}) uses `crate::{used}` (layer {r})",
                        file.display(),
                        n + 1
                    )),
                    None => violations.push(format!(
                        "{}:{}: `crate::{used}` is not a known module",
                        file.display(),
                        n + 1
                    )),
                }
            }
        }
    }
    assert!(
        checked > 100,
        "only {checked} crate paths found: the scan is broken"
    );
    assert!(violations.is_empty(), "{}", violations.join("\n"));
}

#[test]
fn the_scan_finds_paths_and_skips_comments() {
    assert_eq!(
        crate_paths("use crate::scene::{Scene, crate_x}; let x = crate::robot::Robot::x();"),
        ["scene", "robot"]
    );
    assert!(crate_paths("// see crate::record for the writer").is_empty());
    assert_eq!(crate_paths("$crate::x; crate::sim"), ["sim"]);
}
