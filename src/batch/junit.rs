//! The batch `JUnit` document (one `<testsuite>` per entry inside one `<testsuites>`), its
//! reader for exactly what the writer makes, and `merge-junit`: shard documents back into the
//! one document the unsharded run writes, byte for byte (suites sorted by the `entry_index`
//! property, totals recomputed). No times anywhere, so the bytes are deterministic.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use quick_xml::events::{BytesStart, Event};

/// The `<testsuites>` name of every batch document.
pub const DOCUMENT_NAME: &str = "workcell verify-batch";

/// One entry's suite.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchSuite {
    /// The entry's name (also every case's `classname`).
    pub name: String,
    /// `(name, value)` properties in output order; the first three are `entry_index`,
    /// `entry_count` and `manifest_sha256`.
    pub properties: Vec<(String, String)>,
    /// The cases in output order.
    pub cases: Vec<BatchCase>,
}

/// One test case.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchCase {
    /// The check's name (`rapier_contacts`, ..., or `input` for an entry that could not run).
    pub name: String,
    /// How it ended.
    pub result: CaseResult,
}

/// A case's result: `<failure>` is a failed check, `<error>` an entry that could not run.
#[derive(Debug, Clone, PartialEq)]
pub enum CaseResult {
    /// Passed: an empty element.
    Pass,
    /// A failed check, with its line.
    Failure(String),
    /// The entry could not be verified, with the message.
    Error(String),
}

impl BatchSuite {
    fn count(&self, f: impl Fn(&CaseResult) -> bool) -> usize {
        self.cases.iter().filter(|c| f(&c.result)).count()
    }

    /// The value of property `name`.
    pub fn property(&self, name: &str) -> Option<&str> {
        self.properties
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }
}

/// `s` escaped for a double-quoted attribute or text: `& < > "`, line breaks and tabs as
/// character references (an XML reader would otherwise turn them into spaces in attributes),
/// and other control characters, which XML 1.0 cannot hold at all, as U+FFFD.
fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            '\t' => out.push_str("&#9;"),
            c if c.is_control() => out.push('\u{FFFD}'),
            c => out.push(c),
        }
    }
    out
}

/// The document: declaration, `<testsuites>` with the totals, each suite as `verify --junit`
/// writes its one suite (two-space indents, properties, cases), an `errors` count beside
/// `failures`.
pub fn render_document(suites: &[BatchSuite]) -> String {
    let is_failure = |r: &CaseResult| matches!(r, CaseResult::Failure(_));
    let is_error = |r: &CaseResult| matches!(r, CaseResult::Error(_));
    let tests: usize = suites.iter().map(|s| s.cases.len()).sum();
    let failures: usize = suites.iter().map(|s| s.count(is_failure)).sum();
    let errors: usize = suites.iter().map(|s| s.count(is_error)).sum();
    let mut out = String::new();
    let _ = writeln!(out, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        out,
        r#"<testsuites name="{DOCUMENT_NAME}" tests="{tests}" failures="{failures}" errors="{errors}">"#
    );
    for suite in suites {
        let name = escape(&suite.name);
        let _ = writeln!(
            out,
            r#"  <testsuite name="{name}" tests="{}" failures="{}" errors="{}">"#,
            suite.cases.len(),
            suite.count(is_failure),
            suite.count(is_error)
        );
        let _ = writeln!(out, "    <properties>");
        for (p, value) in &suite.properties {
            let _ = writeln!(
                out,
                r#"      <property name="{}" value="{}"/>"#,
                escape(p),
                escape(value)
            );
        }
        let _ = writeln!(out, "    </properties>");
        for case in &suite.cases {
            let case_name = escape(&case.name);
            let (tag, message) = match &case.result {
                CaseResult::Pass => {
                    let _ = writeln!(
                        out,
                        r#"    <testcase classname="{name}" name="{case_name}"/>"#
                    );
                    continue;
                }
                CaseResult::Failure(m) => ("failure", escape(m)),
                CaseResult::Error(m) => ("error", escape(m)),
            };
            let _ = writeln!(
                out,
                r#"    <testcase classname="{name}" name="{case_name}">"#
            );
            let _ = writeln!(out, r#"      <{tag} message="{message}">{message}</{tag}>"#);
            let _ = writeln!(out, "    </testcase>");
        }
        let _ = writeln!(out, "  </testsuite>");
    }
    let _ = writeln!(out, "</testsuites>");
    out
}

/// Why shard documents cannot be merged; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// Not a document `verify-batch` writes.
    #[error("{}:{line}: {message}; expected a JUnit file written by `workcell verify-batch`", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// 1-based line of the problem.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A suite without a valid `entry_index`, `entry_count` or `manifest_sha256`.
    #[error(
        "{}: suite `{suite}` has no valid `{property}` property (a number below `entry_count` for the index); expected a JUnit file written by `workcell verify-batch`",
        path.display()
    )]
    Property {
        /// The file.
        path: PathBuf,
        /// The suite's name.
        suite: String,
        /// The property.
        property: String,
    },
    /// Two inputs hold the same entry (the same shard twice, or overlapping shard counts).
    #[error(
        "{}: entry {index} (`{name}`) is also in {}: the shards overlap (the same shard given twice, or shards of different counts)",
        path.display(), first.display()
    )]
    Duplicate {
        /// The later file.
        path: PathBuf,
        /// The file that held it first.
        first: PathBuf,
        /// The entry's manifest index.
        index: usize,
        /// The entry's name.
        name: String,
    },
    /// The inputs come from different manifests (or different versions of one).
    #[error(
        "{}: entry {index} is from a manifest with {what} than {}: shards of different manifests cannot be merged",
        path.display(), first.display()
    )]
    OtherManifest {
        /// The file that disagrees.
        path: PathBuf,
        /// The first file.
        first: PathBuf,
        /// The entry.
        index: usize,
        /// `another SHA-256` or `another entry count`.
        what: &'static str,
    },
    /// Entries of the manifest are in no input.
    #[error(
        "{missing} of the manifest's {count} entries are in none of the inputs (entries {list}): a shard is missing"
    )]
    Missing {
        /// How many are missing.
        missing: usize,
        /// The manifest's entry count.
        count: usize,
        /// The first few missing indices.
        list: String,
    },
}

/// Reads a batch document back into its suites (in file order).
pub fn parse_document(path: &Path, text: &str) -> Result<Vec<BatchSuite>, MergeError> {
    let mut reader = quick_xml::Reader::from_str(text);
    reader.config_mut().trim_text(true);
    let mut parser = Parser {
        path,
        text,
        suites: Vec::new(),
        stack: Vec::new(),
        root_seen: false,
    };
    loop {
        let event = reader.read_event().map_err(|e| {
            let at = usize::try_from(reader.error_position()).unwrap_or(usize::MAX);
            parser.error(at, format!("not well-formed XML ({e})"))
        })?;
        // The last byte of the event just read: our elements are one line each.
        let at = usize::try_from(reader.buffer_position())
            .unwrap_or(usize::MAX)
            .saturating_sub(1);
        match event {
            Event::Eof => break,
            Event::Start(e) => parser.element(at, &e, true)?,
            Event::Empty(e) => parser.element(at, &e, false)?,
            Event::End(_) => {
                parser.stack.pop();
            }
            Event::Decl(_) | Event::Text(_) | Event::Comment(_) | Event::GeneralRef(_) => {}
            _ => return Err(parser.error(at, "unexpected XML content".to_string())),
        }
    }
    if !parser.stack.is_empty() || !parser.root_seen {
        let what = parser.stack.last().map_or_else(
            || "no <testsuites> element".to_string(),
            |open| format!("the file ends inside <{open}>"),
        );
        return Err(parser.error(text.len(), what));
    }
    Ok(parser.suites)
}

struct Parser<'a> {
    path: &'a Path,
    text: &'a str,
    suites: Vec<BatchSuite>,
    /// Open elements.
    stack: Vec<String>,
    /// Whether the `<testsuites>` root was read.
    root_seen: bool,
}

impl Parser<'_> {
    fn error(&self, offset: usize, message: String) -> MergeError {
        let before = self.text.get(..offset.min(self.text.len())).unwrap_or("");
        MergeError::Format {
            path: self.path.to_path_buf(),
            line: before.matches('\n').count() + 1,
            message,
        }
    }

    fn attribute(&self, at: usize, e: &BytesStart<'_>, key: &str) -> Result<String, MergeError> {
        for a in e.attributes() {
            let a = a.map_err(|err| self.error(at, format!("bad attribute ({err})")))?;
            if a.key.as_ref() == key.as_bytes() {
                return a
                    .unescape_value()
                    .map(std::borrow::Cow::into_owned)
                    .map_err(|err| self.error(at, format!("bad attribute `{key}` ({err})")));
            }
        }
        Err(self.error(
            at,
            format!(
                "<{}> without the `{key}` attribute",
                String::from_utf8_lossy(e.name().as_ref())
            ),
        ))
    }

    /// One opening (`open`) or empty element, checked against its parent.
    fn element(&mut self, at: usize, e: &BytesStart<'_>, open: bool) -> Result<(), MergeError> {
        let tag = String::from_utf8_lossy(e.name().as_ref()).into_owned();
        let parent = self.stack.last().map(String::as_str);
        match (parent, tag.as_str()) {
            (None, "testsuites") if !self.root_seen => {
                self.root_seen = true;
                let name = self.attribute(at, e, "name")?;
                if name != DOCUMENT_NAME {
                    return Err(self.error(at, format!("<testsuites name=\"{name}\">")));
                }
            }
            (Some("testsuites"), "testsuite") => {
                let name = self.attribute(at, e, "name")?;
                self.suites.push(BatchSuite {
                    name,
                    properties: Vec::new(),
                    cases: Vec::new(),
                });
            }
            (Some("testsuite"), "properties") => {}
            (Some("properties"), "property") => {
                let name = self.attribute(at, e, "name")?;
                let value = self.attribute(at, e, "value")?;
                if let Some(s) = self.suites.last_mut() {
                    s.properties.push((name, value));
                }
            }
            (Some("testsuite"), "testcase") => {
                let name = self.attribute(at, e, "name")?;
                if let Some(s) = self.suites.last_mut() {
                    s.cases.push(BatchCase {
                        name,
                        result: CaseResult::Pass,
                    });
                }
            }
            (Some("testcase"), "failure" | "error") => {
                let message = self.attribute(at, e, "message")?;
                let result = if tag == "failure" {
                    CaseResult::Failure(message)
                } else {
                    CaseResult::Error(message)
                };
                if let Some(c) = self.suites.last_mut().and_then(|s| s.cases.last_mut()) {
                    c.result = result;
                }
            }
            (parent, tag) => {
                return Err(self.error(
                    at,
                    format!(
                        "unexpected <{tag}> inside {}",
                        parent.map_or("the document".to_string(), |p| format!("<{p}>"))
                    ),
                ));
            }
        }
        if open {
            self.stack.push(tag);
        }
        Ok(())
    }
}

/// The `(entry_index, entry_count, manifest_sha256)` of a suite.
fn suite_key(path: &Path, suite: &BatchSuite) -> Result<(usize, usize, String), MergeError> {
    let bad = |what: &str| MergeError::Property {
        path: path.to_path_buf(),
        suite: suite.name.clone(),
        property: what.to_string(),
    };
    let number = |what: &str| {
        suite
            .property(what)
            .and_then(|v| v.parse::<usize>().ok())
            .ok_or_else(|| bad(what))
    };
    let index = number("entry_index")?;
    let count = number("entry_count")?;
    let sha = suite
        .property("manifest_sha256")
        .ok_or_else(|| bad("manifest_sha256"))?;
    if index >= count {
        return Err(bad("entry_index"));
    }
    Ok((index, count, sha.to_string()))
}

/// Merges shard documents `(file, text)` into the document of the whole manifest: every
/// entry exactly once, from one manifest (same SHA-256 and entry count), in manifest order.
pub fn merge(inputs: &[(PathBuf, String)]) -> Result<String, MergeError> {
    // (suite, its file, manifest count, sha), indexed by entry.
    let mut slots: Vec<Option<(BatchSuite, usize)>> = Vec::new();
    let mut manifest: Option<(usize, String, usize)> = None;
    for (file, (path, text)) in inputs.iter().enumerate() {
        for suite in parse_document(path, text)? {
            let (index, count, sha) = suite_key(path, &suite)?;
            let (m_count, m_sha, m_file) =
                manifest.get_or_insert_with(|| (count, sha.clone(), file));
            if (*m_count, m_sha.as_str()) != (count, sha.as_str()) {
                return Err(MergeError::OtherManifest {
                    path: path.clone(),
                    first: inputs[*m_file].0.clone(),
                    index,
                    what: if *m_sha == sha {
                        "another entry count"
                    } else {
                        "another SHA-256"
                    },
                });
            }
            slots.resize_with(count, || None);
            if let Some((_, first)) = &slots[index] {
                return Err(MergeError::Duplicate {
                    path: path.clone(),
                    first: inputs[*first].0.clone(),
                    index,
                    name: suite.name,
                });
            }
            slots[index] = Some((suite, file));
        }
    }
    let missing: Vec<usize> = (0..slots.len()).filter(|&i| slots[i].is_none()).collect();
    if !missing.is_empty() {
        let mut list: Vec<String> = missing.iter().take(10).map(usize::to_string).collect();
        if missing.len() > 10 {
            list.push("...".to_string());
        }
        return Err(MergeError::Missing {
            missing: missing.len(),
            count: slots.len(),
            list: list.join(", "),
        });
    }
    let suites: Vec<BatchSuite> = slots.into_iter().flatten().map(|(s, _)| s).collect();
    Ok(render_document(&suites))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn suite(index: usize, count: usize, result: CaseResult) -> BatchSuite {
        BatchSuite {
            name: format!("entry <{index}> & \"q\""),
            properties: vec![
                ("entry_index".into(), index.to_string()),
                ("entry_count".into(), count.to_string()),
                ("manifest_sha256".into(), "ab".into()),
            ],
            cases: vec![
                BatchCase {
                    name: "rapier_contacts".into(),
                    result: CaseResult::Pass,
                },
                BatchCase {
                    name: "ssv_clearance".into(),
                    result,
                },
            ],
        }
    }

    #[test]
    fn the_document_has_totals_and_escapes_what_xml_cannot_hold() {
        let doc = render_document(&[
            suite(0, 2, CaseResult::Failure("a\nb\u{1}".into())),
            suite(1, 2, CaseResult::Error("x & y".into())),
        ]);
        assert!(doc.contains(
            r#"<testsuites name="workcell verify-batch" tests="4" failures="1" errors="1">"#
        ));
        assert!(doc.contains(r#"<testsuite name="entry &lt;0&gt; &amp; &quot;q&quot;" tests="2" failures="1" errors="0">"#));
        assert!(
            doc.contains(r#"<failure message="a&#10;b�">a&#10;b�</failure>"#),
            "{doc}"
        );
        assert!(doc.contains(r#"<error message="x &amp; y">x &amp; y</error>"#));
    }

    #[test]
    fn parse_reads_back_what_render_writes() {
        let suites = vec![
            suite(0, 3, CaseResult::Failure("line\n2 <&>".into())),
            suite(2, 3, CaseResult::Pass),
            suite(1, 3, CaseResult::Error("\"quoted\"\ttab".into())),
        ];
        let doc = render_document(&suites);
        let back = parse_document(Path::new("a.xml"), &doc).expect("parses");
        assert_eq!(back, suites);
        assert_eq!(
            parse_document(Path::new("e.xml"), &render_document(&[])).expect("parses"),
            vec![]
        );
    }

    #[test]
    fn merge_restores_manifest_order_and_refuses_overlaps_gaps_and_other_manifests() {
        let all: Vec<BatchSuite> = (0..5).map(|i| suite(i, 5, CaseResult::Pass)).collect();
        let whole = render_document(&all);
        let shard = |k: usize, n: usize| {
            let s: Vec<BatchSuite> = all
                .iter()
                .filter(|s| {
                    s.property("entry_index")
                        .and_then(|v| v.parse::<usize>().ok())
                        .is_some_and(|i| i % n == k)
                })
                .cloned()
                .collect();
            (PathBuf::from(format!("s{k}.xml")), render_document(&s))
        };
        // Given in reverse order, three shards of five entries (shard 2 holds one entry).
        let merged = merge(&[shard(2, 3), shard(1, 3), shard(0, 3)]).expect("merges");
        assert_eq!(merged, whole);
        // More shards than entries: the empty shards' documents hold no suites.
        let seven: Vec<_> = (0..7).map(|k| shard(k, 7)).collect();
        assert_eq!(seven[6].1, render_document(&[]));
        assert_eq!(merge(&seven).expect("merges"), whole);
        let dup = merge(&[shard(0, 3), shard(1, 3), shard(2, 3), shard(1, 3)]).unwrap_err();
        assert!(
            dup.to_string()
                .starts_with("s1.xml: entry 1 (`entry <1> & \"q\"`) is also in s1.xml"),
            "{dup}"
        );
        let overlap = merge(&[shard(0, 2), shard(0, 3)]).unwrap_err();
        assert!(
            matches!(overlap, MergeError::Duplicate { index: 0, .. }),
            "{overlap}"
        );
        let gap = merge(&[shard(0, 3), shard(2, 3)]).unwrap_err();
        assert_eq!(
            gap.to_string(),
            "2 of the manifest's 5 entries are in none of the inputs (entries 1, 4): a shard is missing"
        );
        let mut other = suite(1, 5, CaseResult::Pass);
        other.properties[2].1 = "cd".into();
        let other = (PathBuf::from("o.xml"), render_document(&[other]));
        let err = merge(&[shard(0, 2), other]).unwrap_err();
        assert!(err.to_string().contains("another SHA-256"), "{err}");
    }

    #[test]
    fn foreign_documents_are_refused_with_the_file_and_line() {
        let verify = "<?xml version=\"1.0\"?>\n<testsuites name=\"workcell verify x\" tests=\"0\">\n</testsuites>\n";
        let err = parse_document(Path::new("v.xml"), verify).unwrap_err();
        assert!(
            err.to_string()
                .starts_with("v.xml:2: <testsuites name=\"workcell verify x\">"),
            "{err}"
        );
        let nested =
            "<testsuites name=\"workcell verify-batch\">\n<testcase name=\"a\"/>\n</testsuites>";
        let err = parse_document(Path::new("n.xml"), nested).unwrap_err();
        assert!(
            err.to_string()
                .contains("n.xml:2: unexpected <testcase> inside <testsuites>"),
            "{err}"
        );
        let broken = "<testsuites name=\"workcell verify-batch\">\n<testsuite name=\"a\">";
        assert!(parse_document(Path::new("b.xml"), broken).is_err());
        let no_index = render_document(&[BatchSuite {
            name: "a".into(),
            properties: vec![],
            cases: vec![],
        }]);
        let err = merge(&[(PathBuf::from("p.xml"), no_index)]).unwrap_err();
        assert!(
            err.to_string().contains("no valid `entry_index` property"),
            "{err}"
        );
    }
}
