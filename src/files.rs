//! Reading the project's TOML files. Owns turning syntax and type errors into messages with file,
//! line and column, and mapping a field path found bad during validation (`arm[1].start_deg[2]`)
//! back to its position in the text. Knows nothing about what the files mean.

use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use toml::de::{DeTable, DeValue};

/// Where in a file something is: 1-based line and column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Location {
    pub line: usize,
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
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: {message}", at(path, location))]
    Syntax {
        path: PathBuf,
        location: Option<Location>,
        message: String,
    },
    #[error("{}: `{field}` = {value}: {allowed}", at(path, location))]
    Invalid {
        path: PathBuf,
        location: Option<Location>,
        field: String,
        value: String,
        allowed: String,
    },
}

fn at(path: &Path, location: &Option<Location>) -> String {
    match location {
        Some(l) => format!("{}:{}", path.display(), l),
        None => path.display().to_string(),
    }
}

impl FileError {
    pub fn path(&self) -> &Path {
        match self {
            FileError::Read { path, .. }
            | FileError::Syntax { path, .. }
            | FileError::Invalid { path, .. } => path,
        }
    }
}

/// The text of one TOML file, kept so that validation errors can point into it.
#[derive(Debug, Clone)]
pub struct TomlSource {
    pub path: PathBuf,
    pub text: String,
}

impl TomlSource {
    pub fn read(path: &Path) -> Result<Self, FileError> {
        let text = std::fs::read_to_string(path).map_err(|source| FileError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(Self {
            path: path.to_path_buf(),
            text,
        })
    }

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
            message: e.message().trim().to_string(),
        })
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
            value: value.to_string(),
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

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "name = \"x\"\n\n[[arm]]\nname = \"a\"\nstart_deg = [1, 2, 3]\n\n[[arm]]\nname = \"b\"\nstart_deg = [4, 5.5, 6]\n";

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
}
