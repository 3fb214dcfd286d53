//! Reading the project's input files. Owns the one gate every loader goes through ([`read_input`]:
//! regular files only, never blocking on a FIFO, at most [`max_input_bytes`], UTF-8 checked),
//! turning TOML syntax and type errors into messages with file, line and column, and mapping a
//! field path found bad during validation (`arm[1].start_deg[2]`) back to its position in the
//! text. Knows nothing about what the files mean.

use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use toml::de::{DeTable, DeValue};

/// Where in a file something is: 1-based line and column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Location {
    /// 1-based line.
    pub line: usize,
    /// 1-based column (characters).
    pub column: usize,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.line, self.column)
    }
}

/// A file that could not be read, parsed or accepted. `location` is `None` only when the file
/// could not be read or the field is absent from the text (a missing required key).
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    #[error("cannot read {}", path.display())]
    /// The file could not be read.
    Read {
        /// The file.
        path: PathBuf,
        #[source]
        /// The read error.
        source: std::io::Error,
    },
    /// A FIFO, device, directory or socket where a file was expected.
    #[error("{}: is a {kind}; expected a regular file", path.display())]
    NotRegular {
        /// The file.
        path: PathBuf,
        /// What it is instead (`directory`, `FIFO`, ...).
        kind: &'static str,
    },
    #[error(
        "{}: larger than the input limit of {limit_mib} MiB ({size} bytes or more); set {MAX_INPUT_ENV} to a larger whole number of MiB to allow it",
        path.display()
    )]
    /// The file is larger than the input size limit.
    TooLarge {
        /// The file.
        path: PathBuf,
        /// The size seen: the file's length, or the bytes read before stopping.
        size: u64,
        /// The limit (MiB).
        limit_mib: u64,
    },
    #[error(
        "{}: {MAX_INPUT_ENV} = `{value}`: expected a whole number of MiB from 1 to {MAX_INPUT_MIB_CEILING}",
        path.display()
    )]
    /// The input size limit (from the environment) is not a positive whole number of MiB.
    BadLimit {
        /// The file.
        path: PathBuf,
        /// The limit's value as given.
        value: String,
    },
    #[error("{}:{location}: not UTF-8 text (invalid byte 0x{byte:02x}); expected a UTF-8 text file", path.display())]
    /// The file is not valid UTF-8.
    NotUtf8 {
        /// The file.
        path: PathBuf,
        /// Where the first invalid byte is.
        location: Location,
        /// The invalid byte.
        byte: u8,
    },
    #[error("{}: {message}", at(path, location))]
    /// The file is not valid TOML (or XML).
    Syntax {
        /// The file.
        path: PathBuf,
        /// Where the parser stopped, when known.
        location: Option<Location>,
        /// The parser's message.
        message: String,
    },
    #[error("{}: `{field}` = {value}: {allowed}", at(path, location))]
    /// A field has a value that is not allowed.
    Invalid {
        /// The file.
        path: PathBuf,
        /// Line and column of the field, when known.
        location: Option<Location>,
        /// Field path, e.g. `arm[1].start_deg[2]`.
        field: String,
        /// The value found.
        value: String,
        /// What is allowed.
        allowed: String,
    },
}

/// `path:line:column`, or the path alone when the position is unknown.
pub(crate) fn at(path: &Path, location: &Option<Location>) -> String {
    match location {
        Some(l) => format!("{}:{}", path.display(), l),
        None => path.display().to_string(),
    }
}

impl FileError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            FileError::Read { path, .. }
            | FileError::NotRegular { path, .. }
            | FileError::TooLarge { path, .. }
            | FileError::BadLimit { path, .. }
            | FileError::NotUtf8 { path, .. }
            | FileError::Syntax { path, .. }
            | FileError::Invalid { path, .. } => path,
        }
    }
}

/// Default cap on the size of any input file (scene, robot, plan): far above any real one, far
/// below what would exhaust memory.
pub const DEFAULT_MAX_INPUT_MIB: u64 = 64;
/// The environment variable that overrides [`DEFAULT_MAX_INPUT_MIB`] (whole MiB).
pub const MAX_INPUT_ENV: &str = "WORKCELL_MAX_INPUT_MIB";
/// The largest value [`MAX_INPUT_ENV`] accepts (1 TiB), so the byte count cannot overflow.
pub const MAX_INPUT_MIB_CEILING: u64 = 1 << 20;

/// The input size cap in bytes: [`MAX_INPUT_ENV`] if set, else [`DEFAULT_MAX_INPUT_MIB`].
/// `path` only names the file in the error when the variable is malformed.
pub fn max_input_bytes(path: &Path) -> Result<u64, FileError> {
    let mib = match std::env::var_os(MAX_INPUT_ENV) {
        None => DEFAULT_MAX_INPUT_MIB,
        Some(raw) => {
            let value = raw.to_string_lossy().into_owned();
            value
                .trim()
                .parse::<u64>()
                .ok()
                .filter(|m| (1..=MAX_INPUT_MIB_CEILING).contains(m))
                .ok_or_else(|| FileError::BadLimit {
                    path: path.to_path_buf(),
                    value,
                })?
        }
    };
    Ok(mib << 20)
}

/// What a non-regular file is, in words, for messages.
pub fn file_kind(file_type: &std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt as _;
    if file_type.is_dir() {
        "directory"
    } else if file_type.is_fifo() {
        "FIFO (named pipe)"
    } else if file_type.is_char_device() {
        "character device"
    } else if file_type.is_block_device() {
        "block device"
    } else if file_type.is_socket() {
        "socket"
    } else if file_type.is_symlink() {
        "symbolic link"
    } else if file_type.is_file() {
        "regular file"
    } else {
        "special file"
    }
}

/// Reads one input file's bytes. The path (symlinks followed) must be a regular file: FIFOs,
/// devices such as `/dev/zero`, directories and sockets are refused from their metadata before
/// opening; the open is non-blocking (a FIFO swapped in after the check cannot block) and the
/// open handle is checked again. At most [`max_input_bytes`] + 1 bytes are read, so neither a
/// huge file nor one that grows while read can exhaust memory.
pub fn read_input(path: &Path) -> Result<Vec<u8>, FileError> {
    use std::io::Read as _;
    use std::os::unix::fs::OpenOptionsExt as _;
    let read_err = |source| FileError::Read {
        path: path.to_path_buf(),
        source,
    };
    let limit = max_input_bytes(path)?;
    let too_large = |size| FileError::TooLarge {
        path: path.to_path_buf(),
        size,
        limit_mib: limit >> 20,
    };
    let not_regular = |meta: &std::fs::Metadata| -> Result<(), FileError> {
        if meta.file_type().is_file() {
            return Ok(());
        }
        Err(FileError::NotRegular {
            path: path.to_path_buf(),
            kind: file_kind(&meta.file_type()),
        })
    };
    let meta = std::fs::metadata(path).map_err(read_err)?;
    not_regular(&meta)?;
    if meta.len() > limit {
        return Err(too_large(meta.len()));
    }
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
        .map_err(read_err)?;
    // The file may have been replaced between the check and the open: check what was opened.
    let meta = file.metadata().map_err(read_err)?;
    not_regular(&meta)?;
    let mut bytes = Vec::with_capacity(meta.len().min(limit) as usize);
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(read_err)?;
    if bytes.len() as u64 > limit {
        return Err(too_large(bytes.len() as u64));
    }
    Ok(bytes)
}

/// [`read_input`] for text files: invalid UTF-8 is named with its line and column.
pub fn read_input_text(path: &Path) -> Result<String, FileError> {
    let bytes = read_input(path)?;
    String::from_utf8(bytes).map_err(|e| {
        let bytes = e.as_bytes();
        let offset = e.utf8_error().valid_up_to();
        // The prefix is valid UTF-8 by definition, so columns count characters.
        let before = String::from_utf8_lossy(&bytes[..offset]);
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        FileError::NotUtf8 {
            path: path.to_path_buf(),
            location: Location {
                line,
                column: before[line_start..].chars().count() + 1,
            },
            byte: bytes[offset],
        }
    })
}

/// The text of one TOML file, kept so that validation errors can point into it.
#[derive(Debug, Clone)]
pub struct TomlSource {
    /// The file, as given.
    pub path: PathBuf,
    /// Its whole text.
    pub text: String,
}

impl TomlSource {
    /// Reads `path` as UTF-8 text within the input size limit.
    pub fn read(path: &Path) -> Result<Self, FileError> {
        let text = read_input_text(path)?;
        Ok(Self {
            path: path.to_path_buf(),
            text,
        })
    }

    /// A source with `text` that claims to come from `path` (tests, in-memory scenes).
    pub fn from_text(path: &Path, text: impl Into<String>) -> Self {
        Self {
            path: path.to_path_buf(),
            text: text.into(),
        }
    }

    /// Deserialises the whole file. Syntax errors, unknown keys and wrong types come back with
    /// the position toml reports.
    pub fn deserialize<T: DeserializeOwned>(&self) -> Result<T, FileError> {
        toml::from_str(&self.text).map_err(|e| FileError::Syntax {
            path: self.path.clone(),
            location: e.span().map(|s| self.location_of_offset(s.start)),
            message: self.explain(e.message().trim(), e.span()),
        })
    }

    /// toml's own message names neither the field of a wrong type (`invalid type: string "20",
    /// expected f64`) nor the key that is repeated (`duplicate key`); both are found here from
    /// the error's position, and serde's internal type names (`struct PlanningFile`) are
    /// replaced by what the file must hold.
    fn explain(&self, message: &str, span: Option<Range<usize>>) -> String {
        let message = readable_expectation(message);
        let Some(span) = span else {
            return message;
        };
        if message == "duplicate key" {
            let key = self.text.get(span.clone()).unwrap_or("").trim();
            let key = crate::human::echo(key);
            let own_line = self.line_at(span.start).trim_start();
            if own_line.starts_with('[') {
                // The repeated key is a table header's own name.
                let end = own_line.rfind(']').map_or(own_line.len(), |i| i + 1);
                return format!(
                    "duplicate key `{key}` in the table header `{}`: each key or table may be defined once",
                    &own_line[..end]
                );
            }
            let table = self.table_header_at(span.start, false);
            return format!("duplicate key `{key}` in {table}: each key may appear once per table");
        }
        if message.starts_with("missing field") {
            // toml gives the top level the empty span 0..0 (or the whole document), and the
            // document may open with a header that is not the table in question.
            let whole =
                span.start == 0 && (span.end == 0 || span.end >= self.text.trim_end().len());
            let table = if whole {
                "the top level".to_string()
            } else {
                self.table_header_at(span.start, true)
            };
            return format!("{message} in {table}");
        }
        let typed = ["invalid type", "invalid value", "invalid length"]
            .iter()
            .any(|p| message.starts_with(p));
        if typed && let Some(field) = self.field_at(span.start) {
            return format!("`{field}`: {message}");
        }
        message
    }

    /// The whole line holding byte `offset`.
    fn line_at(&self, offset: usize) -> &str {
        let offset = offset.min(self.text.len());
        let start = self.text[..offset].rfind('\n').map_or(0, |i| i + 1);
        let end = self.text[offset..]
            .find('\n')
            .map_or(self.text.len(), |i| offset + i);
        &self.text[start..end]
    }

    /// The field path (`arm[0].start_deg[3]`) of the key or value at byte `offset`.
    fn field_at(&self, offset: usize) -> Option<String> {
        let root = DeTable::parse(&self.text).ok()?;
        field_in_table(root.get_ref(), offset, "")
    }

    /// The table header (`[planning]`, `[[arm]]`) governing byte `offset`, or "the top level".
    /// With `own_line`, a header on the line of `offset` itself counts (a table's missing
    /// field is reported at its header; a repeated header belongs to the table above it).
    fn table_header_at(&self, offset: usize, own_line: bool) -> String {
        let before = self.text.get(..offset).unwrap_or("");
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let end = if own_line {
            self.text[line_start..]
                .find('\n')
                .map_or(self.text.len(), |i| line_start + i)
        } else {
            line_start
        };
        self.text[..end]
            .lines()
            .rev()
            .map(str::trim_start)
            .find(|l| l.starts_with('['))
            .map_or_else(
                || "the top level".to_string(),
                |l| {
                    // The header up to its closing bracket, without a trailing comment.
                    let end = l.rfind(']').map_or(l.len(), |i| i + 1);
                    format!("`{}`", &l[..end])
                },
            )
    }

    /// An error about `field` (a path like `arm[1].start_deg[2]`) with its position in the
    /// text, the offending `value` and what is `allowed`.
    pub fn invalid(
        &self,
        field: &str,
        value: impl fmt::Display,
        allowed: impl fmt::Display,
    ) -> FileError {
        FileError::Invalid {
            path: self.path.clone(),
            location: self.locate(field),
            field: field.to_string(),
            value: crate::human::echo(&value.to_string()),
            allowed: allowed.to_string(),
        }
    }

    /// Position of the value at `field`, or of the deepest enclosing part that exists.
    pub fn locate(&self, field: &str) -> Option<Location> {
        let root = DeTable::parse(&self.text).ok()?;
        let span = locate_in_table(root.get_ref(), &parse_field_path(field), root.span())?;
        Some(self.location_of_offset(span.start))
    }

    fn location_of_offset(&self, offset: usize) -> Location {
        let offset = offset.min(self.text.len());
        let before = &self.text[..offset];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let column = self.text[line_start..offset].chars().count() + 1;
        Location { line, column }
    }
}

#[derive(Debug, PartialEq)]
enum Step {
    Key(String),
    Index(usize),
}

fn parse_field_path(field: &str) -> Vec<Step> {
    let mut steps = Vec::new();
    for part in field.split('.') {
        let (key, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if !key.is_empty() {
            steps.push(Step::Key(key.to_string()));
        }
        while let Some(close) = rest.find(']') {
            if let Ok(i) = rest[1..close].parse() {
                steps.push(Step::Index(i));
            }
            rest = &rest[close + 1..];
        }
    }
    steps
}

fn locate_in_table(
    table: &DeTable<'_>,
    steps: &[Step],
    here: Range<usize>,
) -> Option<Range<usize>> {
    let Some((first, rest)) = steps.split_first() else {
        return Some(here);
    };
    let Step::Key(key) = first else {
        return Some(here);
    };
    let Some((k, v)) = table
        .iter()
        .find(|(k, _)| k.get_ref().as_ref() == key.as_str())
    else {
        return Some(here);
    };
    if rest.is_empty() {
        // Point at the value when there is one on the key's line, else at the key.
        return Some(if v.span().start > k.span().start {
            v.span()
        } else {
            k.span()
        });
    }
    locate_in_value(v.get_ref(), rest, v.span())
}

fn locate_in_value(
    value: &DeValue<'_>,
    steps: &[Step],
    here: Range<usize>,
) -> Option<Range<usize>> {
    match (value, steps.first()) {
        (_, None) => Some(here),
        (DeValue::Table(t), Some(Step::Key(_))) => locate_in_table(t, steps, here),
        (DeValue::Array(a), Some(Step::Index(i))) => match a.get(*i) {
            Some(item) => locate_in_value(item.get_ref(), &steps[1..], item.span()),
            None => Some(here),
        },
        _ => Some(here),
    }
}

/// serde names Rust types in what it expected (`expected struct PlanningFile`, `expected a
/// sequence`); a person editing a TOML file needs the TOML word.
fn readable_expectation(message: &str) -> String {
    let mut out = message.to_string();
    if let Some(i) = out.find("expected struct ") {
        out.replace_range(i.., "expected a table");
    }
    out.replace("expected a sequence", "expected an array")
        .replace("expected f64", "expected a number")
        .replace("expected i64", "expected an integer")
        .replace("invalid type: map,", "invalid type: table,")
        .replace("invalid type: sequence,", "invalid type: array,")
}

fn contains(span: &Range<usize>, offset: usize) -> bool {
    span.start <= offset && offset < span.end.max(span.start + 1)
}

fn field_in_table(table: &DeTable<'_>, offset: usize, prefix: &str) -> Option<String> {
    for (k, v) in table {
        let name = if prefix.is_empty() {
            k.get_ref().to_string()
        } else {
            format!("{prefix}.{}", k.get_ref())
        };
        if contains(&k.span(), offset) {
            return Some(name);
        }
        if let Some(found) = field_in_value(v.get_ref(), &v.span(), offset, &name) {
            return Some(found);
        }
    }
    None
}

/// Tables and arrays of tables are searched even when their own span does not cover `offset`:
/// the entries of `[[arm]]` lie all over the document.
fn field_in_value(
    value: &DeValue<'_>,
    span: &Range<usize>,
    offset: usize,
    name: &str,
) -> Option<String> {
    let deeper = match value {
        DeValue::Table(t) => field_in_table(t, offset, name),
        DeValue::Array(a) => a.iter().enumerate().find_map(|(i, item)| {
            field_in_value(
                item.get_ref(),
                &item.span(),
                offset,
                &format!("{name}[{i}]"),
            )
        }),
        _ => None,
    };
    deeper.or_else(|| contains(span, offset).then(|| name.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "name = \"x\"\n\n[[arm]]\nname = \"a\"\nstart_deg = [1, 2, 3]\n\n[[arm]]\nname = \"b\"\nstart_deg = [4, 5.5, 6]\n";

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("workcell-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("scratch dir");
        dir.join(name)
    }

    #[test]
    fn devices_and_directories_are_refused_without_reading() {
        let err = read_input(Path::new("/dev/zero")).unwrap_err();
        assert!(
            matches!(
                err,
                FileError::NotRegular {
                    kind: "character device",
                    ..
                }
            ),
            "{err}"
        );
        let err = read_input(Path::new("src")).unwrap_err();
        assert!(
            err.to_string()
                .contains("is a directory; expected a regular file"),
            "{err}"
        );
    }

    #[test]
    fn invalid_utf8_is_located() {
        let path = scratch("latin1.toml");
        std::fs::write(&path, b"a = 1\nname = \"caf\xe9\"\n").expect("write");
        let err = read_input_text(&path).unwrap_err();
        assert!(
            matches!(
                err,
                FileError::NotUtf8 {
                    location: Location {
                        line: 2,
                        column: 12
                    },
                    byte: 0xe9,
                    ..
                }
            ),
            "{err}"
        );
        assert!(err.to_string().contains("not UTF-8"), "{err}");
    }

    #[test]
    fn field_paths_map_to_the_value_position() {
        let src = TomlSource::from_text(Path::new("s.toml"), TEXT);
        assert_eq!(src.locate("name"), Some(Location { line: 1, column: 8 }));
        assert_eq!(
            src.locate("arm[1].name"),
            Some(Location { line: 8, column: 8 })
        );
        assert_eq!(
            src.locate("arm[1].start_deg[1]"),
            Some(Location {
                line: 9,
                column: 17
            })
        );
        assert_eq!(
            src.locate("arm[0].start_deg[2]"),
            Some(Location {
                line: 5,
                column: 20
            })
        );
    }

    #[test]
    fn syntax_errors_carry_line_and_column() {
        let src = TomlSource::from_text(Path::new("s.toml"), "a = 1\nb = [1, 2\n");
        let err = src.deserialize::<toml::Table>().unwrap_err();
        match &err {
            FileError::Syntax { location, .. } => assert_eq!(location.map(|l| l.line), Some(2)),
            other => panic!("expected a syntax error, got {other:?}"),
        }
        assert!(err.to_string().starts_with("s.toml:2:"), "{err}");
    }

    #[test]
    fn unknown_keys_are_located() {
        #[derive(serde::Deserialize, Debug)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct S {
            a: f64,
        }
        let src = TomlSource::from_text(Path::new("s.toml"), "a = 1.0\nradius_cm = 2\n");
        let err = src.deserialize::<S>().unwrap_err().to_string();
        assert!(err.starts_with("s.toml:2:1:"), "{err}");
        assert!(err.contains("radius_cm"), "{err}");
    }

    #[derive(serde::Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Doc {
        name: String,
        #[serde(default)]
        planning: Option<Planning>,
        #[serde(default)]
        arm: Vec<Arm>,
    }

    #[derive(serde::Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Planning {
        resolution_deg: f64,
    }

    #[derive(serde::Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Arm {
        name: String,
        start_deg: Vec<f64>,
    }

    fn message(text: &str) -> String {
        TomlSource::from_text(Path::new("s.toml"), text)
            .deserialize::<Doc>()
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn a_wrong_type_names_its_field_path() {
        let err = message(
            "name = \"x\"\n[[arm]]\nname = \"a\"\nstart_deg = [1.0]\n[[arm]]\nname = \"b\"\nstart_deg = [1.0, \"2\"]\n",
        );
        assert!(
            err.starts_with(
                "s.toml:7:19: `arm[1].start_deg[1]`: invalid type: string \"2\", expected a number"
            ),
            "{err}"
        );
        let err = message("name = 3\n");
        assert!(
            err.contains("`name`: invalid type: integer `3`, expected a string"),
            "{err}"
        );
    }

    #[test]
    fn serde_type_names_become_toml_words() {
        let err = message("name = \"x\"\nplanning = 3\n");
        assert!(
            err.contains("`planning`: invalid type: integer `3`, expected a table"),
            "{err}"
        );
        assert!(!err.contains("struct"), "{err}");
        let err = message("name = \"x\"\n[arm]\nname = \"a\"\n");
        assert!(
            err.contains("`arm`: invalid type: table, expected an array"),
            "{err}"
        );
    }

    #[test]
    fn a_duplicate_key_is_named_with_its_table() {
        let err = message("name = \"x\"\nname = \"y\"\n");
        assert!(
            err.starts_with("s.toml:2:1: duplicate key `name` in the top level"),
            "{err}"
        );
        let err = message(
            "name = \"x\"\n[planning] # defaults\nresolution_deg = 1.0\nresolution_deg = 2.0\n",
        );
        assert!(
            err.contains(":4:1: duplicate key `resolution_deg` in `[planning]`"),
            "{err}"
        );
        let err = message(
            "name = \"x\"\n[planning]\nresolution_deg = 1.0\n[planning]\nresolution_deg = 1.0\n",
        );
        assert!(
            err.contains("duplicate key `planning` in the table header `[planning]`"),
            "{err}"
        );
    }

    #[test]
    fn a_missing_field_names_its_table() {
        let err = message("[planning]\nresolution_deg = 1.0\n");
        assert!(
            err.contains("missing field `name` in the top level"),
            "{err}"
        );
        let err = message("name = \"x\"\n[[arm]]\nname = \"a\"\n");
        assert!(
            err.contains(":2:1: missing field `start_deg` in `[[arm]]`"),
            "{err}"
        );
    }
}
