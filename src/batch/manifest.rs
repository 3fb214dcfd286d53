//! The batch manifest (`verify-batch MANIFEST.toml`): `[[entry]]` tables of a scene, a plan
//! and `verify`'s replay options, read through the input gate and validated once into a
//! [`Manifest`] whose paths are resolved against the manifest's directory.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::files::{FileError, TomlSource};
use crate::human::{Num, count};
use crate::sim::{DEFAULT_DT_S, DEFAULT_MAX_STEPS, Mode, ReplayOptions};

/// Most entries one manifest may hold. Every entry is one replay (about 25 ms kinematic and
/// 70 ms servo for the paper plan on one core here, so 100 000 entries are an hour or more of
/// one machine); a larger batch is split into several manifests.
pub const MAX_ENTRIES: usize = 100_000;

/// Longest entry name (characters): names become `JUnit` suite names and stdout lines.
pub const MAX_ENTRY_NAME_LEN: usize = 256;

/// Largest physics step an entry may ask for (s), as `verify --dt`.
pub const MAX_DT_S: f64 = 0.1;

/// A manifest file as written. Unknown keys are errors.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManifestFile {
    /// `[[entry]]`: the (scene, plan) pairs, in order.
    #[serde(default)]
    pub entry: Vec<EntryFile>,
}

/// One `[[entry]]` as written; paths are relative to the manifest file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EntryFile {
    /// Unique name (default: the `plan` path as written).
    pub name: Option<String>,
    /// Scene file the plan was made for.
    pub scene: String,
    /// Plan file written by `workcell plan`.
    pub plan: String,
    /// `kinematic` (default) or `servo`, as `verify --mode`.
    pub mode: Option<String>,
    /// Required clearance (mm) instead of the scene's safety margin, as `--min-clearance-mm`.
    pub min_clearance_mm: Option<f64>,
    /// Physics step (s), as `--dt`.
    pub dt: Option<f64>,
    /// Most physics steps of the replay, as `--max-steps`.
    pub max_steps: Option<u64>,
}

/// A validated manifest: entries in file order, names unique, paths resolved.
#[derive(Debug, Clone)]
pub struct Manifest {
    /// The manifest file, as given.
    pub path: PathBuf,
    /// SHA-256 of its bytes, lower-case hex: ties shard results to one manifest.
    pub sha256: String,
    /// The entries, in file order.
    pub entries: Vec<Entry>,
}

/// One validated entry.
#[derive(Debug, Clone)]
pub struct Entry {
    /// 0-based position in the manifest.
    pub index: usize,
    /// Unique name.
    pub name: String,
    /// The `scene` value as written (relative to the manifest).
    pub scene: String,
    /// The `plan` value as written (relative to the manifest).
    pub plan: String,
    /// The scene file: the manifest's directory joined with `scene`.
    pub scene_path: PathBuf,
    /// The plan file: the manifest's directory joined with `plan`.
    pub plan_path: PathBuf,
    /// The replay options (`verify`'s defaults where the entry says nothing).
    pub options: ReplayOptions,
}

impl Manifest {
    /// Reads and validates the manifest at `path` (input gate: regular file or FIFO-safe, size
    /// cap, UTF-8).
    pub fn load(path: &Path) -> Result<Manifest, FileError> {
        let source = TomlSource::read(path)?;
        Self::from_source(&source)
    }

    /// Validates a manifest's text, as if read from `source.path`. The `[[entry]]` headers are
    /// counted before the text is parsed, so an oversized manifest is refused without building
    /// its tables.
    pub fn from_source(source: &TomlSource) -> Result<Manifest, FileError> {
        let headers = source
            .text
            .lines()
            .filter(|l| l.trim_start().starts_with("[[entry]]"))
            .count();
        check_count(source, headers)?;
        let file: ManifestFile = source.deserialize()?;
        check_count(source, file.entry.len())?;
        let dir = source.path.parent().unwrap_or_else(|| Path::new("."));
        let mut entries: Vec<Entry> = Vec::with_capacity(file.entry.len());
        let mut names = std::collections::BTreeMap::new();
        for (index, e) in file.entry.iter().enumerate() {
            let entry = entry(source, dir, index, e)?;
            if let Some(first) = names.insert(entry.name.clone(), index) {
                let field = if e.name.is_some() {
                    format!("entry[{index}].name")
                } else {
                    format!("entry[{index}].plan")
                };
                return Err(source.invalid(
                    &field,
                    format!("\"{}\"", entry.name),
                    format!(
                        "a unique entry name (entry[{first}] already has it; set `name` to tell them apart)"
                    ),
                ));
            }
            entries.push(entry);
        }
        Ok(Manifest {
            path: source.path.clone(),
            sha256: crate::plan::sha256_hex(source.text.as_bytes()),
            entries,
        })
    }
}

/// At least one entry and at most [`MAX_ENTRIES`].
fn check_count(source: &TomlSource, n: usize) -> Result<(), FileError> {
    if n == 0 {
        return Err(source.invalid(
            "entry",
            "none",
            "at least one [[entry]] table with `scene` and `plan`",
        ));
    }
    if n > MAX_ENTRIES {
        return Err(source.invalid(
            "entry",
            format!("{} [[entry]] tables", count(n as f64)),
            format!(
                "at most {} entries per manifest (one replay each); split the batch into several manifests",
                count(MAX_ENTRIES as f64)
            ),
        ));
    }
    Ok(())
}

/// A path or name value: non-empty and free of control characters.
fn text_value(source: &TomlSource, field: &str, value: &str, what: &str) -> Result<(), FileError> {
    if value.is_empty() || value.chars().any(char::is_control) {
        return Err(source.invalid(
            field,
            format!("{value:?}"),
            format!("{what}, non-empty and without control characters"),
        ));
    }
    Ok(())
}

/// Validates entry `index` into an [`Entry`].
fn entry(source: &TomlSource, dir: &Path, index: usize, e: &EntryFile) -> Result<Entry, FileError> {
    let field = |key: &str| format!("entry[{index}].{key}");
    text_value(source, &field("scene"), &e.scene, "a scene file path")?;
    text_value(source, &field("plan"), &e.plan, "a plan file path")?;
    let name = e.name.clone().unwrap_or_else(|| e.plan.clone());
    if let Some(n) = &e.name {
        text_value(source, &field("name"), n, "an entry name")?;
    }
    if name.chars().count() > MAX_ENTRY_NAME_LEN {
        return Err(source.invalid(
            &field(if e.name.is_some() { "name" } else { "plan" }),
            format!("\"{name}\""),
            format!("an entry name of at most {MAX_ENTRY_NAME_LEN} characters"),
        ));
    }
    let mode = match e.mode.as_deref() {
        None | Some("kinematic") => Mode::Kinematic,
        Some("servo") => Mode::Servo,
        Some(other) => {
            return Err(source.invalid(
                &field("mode"),
                format!("\"{other}\""),
                "\"kinematic\" or \"servo\"",
            ));
        }
    };
    let dt_s = e.dt.unwrap_or(DEFAULT_DT_S);
    if !(dt_s.is_finite() && dt_s > 0.0 && dt_s <= MAX_DT_S) {
        return Err(source.invalid(
            &field("dt"),
            Num(dt_s),
            format!("a physics step in (0, {MAX_DT_S}] s"),
        ));
    }
    if let Some(mm) = e.min_clearance_mm
        && !(mm.is_finite() && mm >= 0.0)
    {
        return Err(source.invalid(
            &field("min_clearance_mm"),
            Num(mm),
            "a finite clearance >= 0 mm (a negative one would accept overlapping volumes)",
        ));
    }
    let max_steps = e.max_steps.unwrap_or(DEFAULT_MAX_STEPS);
    if max_steps == 0 {
        return Err(source.invalid(&field("max_steps"), 0, "at least 1 physics step"));
    }
    Ok(Entry {
        index,
        name,
        scene: e.scene.clone(),
        plan: e.plan.clone(),
        scene_path: dir.join(&e.scene),
        plan_path: dir.join(&e.plan),
        options: ReplayOptions {
            mode,
            dt_s,
            min_clearance_m: e.min_clearance_mm.map(|mm| mm * 1e-3),
            max_steps,
            ..ReplayOptions::default()
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Manifest, FileError> {
        Manifest::from_source(&TomlSource::from_text(Path::new("dir/m.toml"), text))
    }

    fn message(text: &str) -> String {
        parse(text).expect_err("refused").to_string()
    }

    #[test]
    fn entries_resolve_against_the_manifest_directory_with_verify_defaults() {
        let m = parse(
            "[[entry]]\nscene = \"s.toml\"\nplan = \"p/a.json\"\n\n[[entry]]\nname = \"b\"\nscene = \"../s.toml\"\nplan = \"p/a.json\"\nmode = \"servo\"\nmin_clearance_mm = 15\ndt = 0.002\nmax_steps = 9\n",
        )
        .expect("valid");
        assert_eq!(m.entries.len(), 2);
        let a = &m.entries[0];
        assert_eq!(
            (a.index, a.name.as_str(), a.plan_path.as_path()),
            (0, "p/a.json", Path::new("dir/p/a.json"))
        );
        assert_eq!(a.options.mode, Mode::Kinematic);
        assert_eq!(a.options.dt_s, DEFAULT_DT_S);
        assert_eq!(a.options.min_clearance_m, None);
        assert_eq!(a.options.max_steps, DEFAULT_MAX_STEPS);
        let b = &m.entries[1];
        assert_eq!(b.scene_path, Path::new("dir/../s.toml"));
        assert_eq!(b.options.mode, Mode::Servo);
        assert_eq!(b.options.min_clearance_m, Some(0.015));
        assert_eq!((b.options.dt_s, b.options.max_steps), (0.002, 9));
        assert_eq!(m.sha256.len(), 64);
    }

    #[test]
    fn an_unknown_key_is_named_with_its_line_and_column() {
        let m =
            message("[[entry]]\nscene = \"s.toml\"\nplan = \"p.json\"\n  report = \"r.json\"\n");
        assert!(m.starts_with("dir/m.toml:4:3: "), "{m}");
        assert!(m.contains("unknown field `report`"), "{m}");
    }

    #[test]
    fn bad_values_name_the_field_line_and_what_is_allowed() {
        let m = message("[[entry]]\nscene = \"s.toml\"\nplan = \"p.json\"\nmode = \"fast\"\n");
        assert_eq!(
            m,
            "dir/m.toml:4:8: `entry[0].mode` = \"fast\": \"kinematic\" or \"servo\""
        );
        let m = message("[[entry]]\nscene = \"s.toml\"\nplan = \"p.json\"\ndt = 0.5\n");
        assert!(
            m.starts_with("dir/m.toml:4:6: `entry[0].dt` = 0.5: a physics step in (0, 0.1] s"),
            "{m}"
        );
        let m =
            message("[[entry]]\nscene = \"s.toml\"\nplan = \"p.json\"\nmin_clearance_mm = -1\n");
        assert!(m.contains("`entry[0].min_clearance_mm` = -1"), "{m}");
        let m = message("[[entry]]\nscene = \"\"\nplan = \"p.json\"\n");
        assert!(m.contains("`entry[0].scene` = \"\""), "{m}");
        let m = message("[[entry]]\nplan = \"p.json\"\n");
        assert!(m.contains("missing field `scene`"), "{m}");
    }

    #[test]
    fn names_must_be_unique_also_when_defaulted_from_the_plan() {
        let m = message(
            "[[entry]]\nscene = \"s.toml\"\nplan = \"p.json\"\n[[entry]]\nscene = \"t.toml\"\nplan = \"p.json\"\n",
        );
        assert!(
            m.starts_with("dir/m.toml:6:8: `entry[1].plan` = \"p.json\": a unique entry name (entry[0] already has it"),
            "{m}"
        );
        let m = message(
            "[[entry]]\nname = \"x\"\nscene = \"s.toml\"\nplan = \"p.json\"\n[[entry]]\nname = \"x\"\nscene = \"s.toml\"\nplan = \"q.json\"\n",
        );
        assert!(m.contains("`entry[1].name` = \"x\""), "{m}");
    }

    #[test]
    fn an_empty_or_oversized_manifest_is_refused_before_parsing() {
        assert!(message("").contains("at least one [[entry]]"));
        // Not valid TOML beyond the headers: the count is refused before the parser runs.
        let huge = "[[entry]]\n".repeat(MAX_ENTRIES + 1);
        let m = message(&huge);
        assert!(
            m.contains("100 001 [[entry]] tables: at most 100 000 entries per manifest"),
            "{m}"
        );
    }
}
