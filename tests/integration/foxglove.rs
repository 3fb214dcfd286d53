//! The MCAP trace read back the way Foxglove reads it, with none of the code that wrote it: an
//! MCAP record parser written here from the format specification (magic, records, chunks with
//! their CRC, the summary's statistics), libzstd for the chunks, and `prost-reflect` decoding
//! every message with the descriptors embedded in the file. Checked: the embedded foxglove
//! schemas against the published `.proto` field tables (transcribed below), every message field
//! that Foxglove's schemas require is set, timestamps equal log times, every frame id resolves to
//! `/tf`, the clearance series' minima equal the report's, the metadata pairs the trace with its
//! scene and plan, contacts appear as `foxglove.Log` entries and markers, and reruns are
//! byte-identical.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use prost_reflect::{
    DescriptorPool, DynamicMessage, Kind, MessageDescriptor, ReflectMessage as _, Value,
};
use serde_json::Value as Json;

use crate::cli::repo;

// ---------------------------------------------------------------------------------------------
// An MCAP reader from the specification (https://mcap.dev/spec).

const MAGIC: &[u8] = b"\x89MCAP0\r\n";

#[derive(Debug, Clone, PartialEq)]
struct Schema {
    name: String,
    encoding: String,
    data: Vec<u8>,
}

#[derive(Debug, Clone, PartialEq)]
struct Channel {
    schema_id: u16,
    topic: String,
    message_encoding: String,
}

#[derive(Debug, Clone)]
struct Message {
    channel_id: u16,
    log_time: u64,
    publish_time: u64,
    data: Vec<u8>,
}

#[derive(Debug, Default)]
struct Mcap {
    schemas: BTreeMap<u16, Schema>,
    channels: BTreeMap<u16, Channel>,
    /// In file order.
    messages: Vec<Message>,
    metadata: Vec<(String, BTreeMap<String, String>)>,
    chunk_compressions: Vec<String>,
    statistics_message_count: Option<u64>,
}

/// Little-endian cursor over one record's content; every read is bounds-checked.
struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Cursor<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Cursor { bytes, at: 0 }
    }
    fn take(&mut self, n: usize) -> &'a [u8] {
        let end = self.at.checked_add(n).expect("length overflows");
        assert!(
            end <= self.bytes.len(),
            "record truncated: {n} bytes wanted at {}",
            self.at
        );
        let s = &self.bytes[self.at..end];
        self.at = end;
        s
    }
    fn u8(&mut self) -> u8 {
        self.take(1)[0]
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes(self.take(2).try_into().unwrap())
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take(4).try_into().unwrap())
    }
    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take(8).try_into().unwrap())
    }
    fn string(&mut self) -> String {
        let n = self.u32() as usize;
        String::from_utf8(self.take(n).to_vec()).expect("MCAP strings are UTF-8")
    }
    fn bytes32(&mut self) -> Vec<u8> {
        let n = self.u32() as usize;
        self.take(n).to_vec()
    }
    fn string_map(&mut self) -> BTreeMap<String, String> {
        let n = self.u32() as usize;
        let mut inner = Cursor::new(self.take(n));
        let mut map = BTreeMap::new();
        while inner.at < inner.bytes.len() {
            let k = inner.string();
            let v = inner.string();
            assert!(map.insert(k.clone(), v).is_none(), "duplicate key {k}");
        }
        map
    }
    fn rest(&mut self) -> &'a [u8] {
        self.take(self.bytes.len() - self.at)
    }
}

/// CRC-32 (ISO-HDLC, reflected 0xEDB88320), as MCAP specifies.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 == 1 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

impl Mcap {
    fn parse(bytes: &[u8]) -> Mcap {
        assert!(bytes.len() >= 2 * MAGIC.len(), "too short for MCAP");
        assert_eq!(&bytes[..8], MAGIC, "leading magic");
        assert_eq!(&bytes[bytes.len() - 8..], MAGIC, "trailing magic");
        let mut out = Mcap::default();
        let mut c = Cursor::new(&bytes[8..bytes.len() - 8]);
        let mut saw_footer = false;
        while c.at < c.bytes.len() {
            let op = c.u8();
            let len = usize::try_from(c.u64()).unwrap();
            let content = c.take(len);
            assert!(!saw_footer, "a record after the footer");
            match op {
                0x02 => saw_footer = true,
                0x06 => out.chunk(content),
                _ => out.record(op, content, false),
            }
        }
        assert!(saw_footer, "no footer record");
        out
    }

    fn chunk(&mut self, content: &[u8]) {
        let mut c = Cursor::new(content);
        let _start = c.u64();
        let _end = c.u64();
        let uncompressed_size = usize::try_from(c.u64()).unwrap();
        let crc = c.u32();
        let compression = c.string();
        let n = usize::try_from(c.u64()).unwrap();
        let data = c.take(n);
        let records = match compression.as_str() {
            "" => data.to_vec(),
            "zstd" => zstd::bulk::decompress(data, uncompressed_size).expect("zstd chunk"),
            other => panic!("unexpected chunk compression {other:?}"),
        };
        assert_eq!(records.len(), uncompressed_size, "chunk size");
        if crc != 0 {
            assert_eq!(crc32(&records), crc, "chunk CRC");
        }
        self.chunk_compressions.push(compression);
        let mut r = Cursor::new(&records);
        while r.at < r.bytes.len() {
            let op = r.u8();
            let len = usize::try_from(r.u64()).unwrap();
            let content = r.take(len);
            self.record(op, content, true);
        }
    }

    fn record(&mut self, op: u8, content: &[u8], in_chunk: bool) {
        let mut c = Cursor::new(content);
        match op {
            0x03 => {
                let id = c.u16();
                let s = Schema {
                    name: c.string(),
                    encoding: c.string(),
                    data: c.bytes32(),
                };
                // The summary section repeats schemas and channels: they must agree.
                if let Some(old) = self.schemas.insert(id, s.clone()) {
                    assert_eq!(old, s, "schema {id} written twice differently");
                }
            }
            0x04 => {
                let id = c.u16();
                let ch = Channel {
                    schema_id: c.u16(),
                    topic: c.string(),
                    message_encoding: c.string(),
                };
                let _meta = c.string_map();
                if let Some(old) = self.channels.insert(id, ch.clone()) {
                    assert_eq!(old, ch, "channel {id} written twice differently");
                }
            }
            0x05 => {
                let channel_id = c.u16();
                let _sequence = c.u32();
                let log_time = c.u64();
                let publish_time = c.u64();
                let data = c.rest().to_vec();
                assert!(
                    self.channels.contains_key(&channel_id),
                    "message on channel {channel_id} before its channel record"
                );
                self.messages.push(Message {
                    channel_id,
                    log_time,
                    publish_time,
                    data,
                });
            }
            0x0C => {
                let name = c.string();
                let map = c.string_map();
                self.metadata.push((name, map));
            }
            0x0B => {
                self.statistics_message_count = Some(c.u64());
            }
            0x01 | 0x07 | 0x08 | 0x09 | 0x0A | 0x0D | 0x0E | 0x0F => {
                assert!(
                    !in_chunk || op == 0x01 || op == 0x09,
                    "op {op:#x} inside a chunk"
                );
            }
            other => panic!("unknown MCAP opcode {other:#x}"),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The published foxglove schemas (schemas/proto/foxglove/*.proto in foxglove/foxglove-sdk),
// transcribed by hand: (message, [(field, number, type)]); `[]` marks repeated fields.

/// (field, number, type) of one message.
type Fields = &'static [(&'static str, u32, &'static str)];

const PUBLISHED: &[(&str, Fields)] = &[
    (
        "foxglove.SceneUpdate",
        &[
            ("deletions", 1, "[foxglove.SceneEntityDeletion]"),
            ("entities", 2, "[foxglove.SceneEntity]"),
        ],
    ),
    (
        "foxglove.SceneEntity",
        &[
            ("timestamp", 1, "google.protobuf.Timestamp"),
            ("frame_id", 2, "string"),
            ("id", 3, "string"),
            ("lifetime", 4, "google.protobuf.Duration"),
            ("frame_locked", 5, "bool"),
            ("metadata", 6, "[foxglove.KeyValuePair]"),
            ("arrows", 7, "[foxglove.ArrowPrimitive]"),
            ("cubes", 8, "[foxglove.CubePrimitive]"),
            ("spheres", 9, "[foxglove.SpherePrimitive]"),
            ("cylinders", 10, "[foxglove.CylinderPrimitive]"),
            ("lines", 11, "[foxglove.LinePrimitive]"),
            ("triangles", 12, "[foxglove.TriangleListPrimitive]"),
            ("texts", 13, "[foxglove.TextPrimitive]"),
            ("models", 14, "[foxglove.ModelPrimitive]"),
        ],
    ),
    (
        "foxglove.FrameTransforms",
        &[("transforms", 1, "[foxglove.FrameTransform]")],
    ),
    (
        "foxglove.FrameTransform",
        &[
            ("timestamp", 1, "google.protobuf.Timestamp"),
            ("parent_frame_id", 2, "string"),
            ("child_frame_id", 3, "string"),
            ("translation", 4, "foxglove.Vector3"),
            ("rotation", 5, "foxglove.Quaternion"),
        ],
    ),
    (
        "foxglove.Log",
        &[
            ("timestamp", 1, "google.protobuf.Timestamp"),
            ("level", 2, "foxglove.Log.Level"),
            ("message", 3, "string"),
            ("name", 4, "string"),
            ("file", 5, "string"),
            ("line", 6, "fixed32"),
        ],
    ),
    (
        "foxglove.PointCloud",
        &[
            ("timestamp", 1, "google.protobuf.Timestamp"),
            ("frame_id", 2, "string"),
            ("pose", 3, "foxglove.Pose"),
            ("point_stride", 4, "fixed32"),
            ("fields", 5, "[foxglove.PackedElementField]"),
            ("data", 6, "bytes"),
        ],
    ),
    (
        "foxglove.PackedElementField",
        &[
            ("name", 1, "string"),
            ("offset", 2, "fixed32"),
            ("type", 3, "foxglove.PackedElementField.NumericType"),
        ],
    ),
    (
        "foxglove.Pose",
        &[
            ("position", 1, "foxglove.Vector3"),
            ("orientation", 2, "foxglove.Quaternion"),
        ],
    ),
    (
        "foxglove.Vector3",
        &[("x", 1, "double"), ("y", 2, "double"), ("z", 3, "double")],
    ),
    (
        "foxglove.Point3",
        &[("x", 1, "double"), ("y", 2, "double"), ("z", 3, "double")],
    ),
    (
        "foxglove.Quaternion",
        &[
            ("x", 1, "double"),
            ("y", 2, "double"),
            ("z", 3, "double"),
            ("w", 4, "double"),
        ],
    ),
    (
        "foxglove.Color",
        &[
            ("r", 1, "double"),
            ("g", 2, "double"),
            ("b", 3, "double"),
            ("a", 4, "double"),
        ],
    ),
    (
        "foxglove.SpherePrimitive",
        &[
            ("pose", 1, "foxglove.Pose"),
            ("size", 2, "foxglove.Vector3"),
            ("color", 3, "foxglove.Color"),
        ],
    ),
    (
        "foxglove.CubePrimitive",
        &[
            ("pose", 1, "foxglove.Pose"),
            ("size", 2, "foxglove.Vector3"),
            ("color", 3, "foxglove.Color"),
        ],
    ),
    (
        "foxglove.CylinderPrimitive",
        &[
            ("pose", 1, "foxglove.Pose"),
            ("size", 2, "foxglove.Vector3"),
            ("bottom_scale", 3, "double"),
            ("top_scale", 4, "double"),
            ("color", 5, "foxglove.Color"),
        ],
    ),
    (
        "foxglove.LinePrimitive",
        &[
            ("type", 1, "foxglove.LinePrimitive.Type"),
            ("pose", 2, "foxglove.Pose"),
            ("thickness", 3, "double"),
            ("scale_invariant", 4, "bool"),
            ("points", 5, "[foxglove.Point3]"),
            ("color", 6, "foxglove.Color"),
            ("colors", 7, "[foxglove.Color]"),
            ("indices", 8, "[fixed32]"),
        ],
    ),
    (
        "foxglove.TextPrimitive",
        &[
            ("pose", 1, "foxglove.Pose"),
            ("billboard", 2, "bool"),
            ("font_size", 3, "double"),
            ("scale_invariant", 4, "bool"),
            ("color", 5, "foxglove.Color"),
            ("text", 6, "string"),
        ],
    ),
    (
        "foxglove.KeyValuePair",
        &[("key", 1, "string"), ("value", 2, "string")],
    ),
];

fn kind_name(k: &Kind) -> String {
    match k {
        Kind::Double => "double".into(),
        Kind::Float => "float".into(),
        Kind::Int32 => "int32".into(),
        Kind::Int64 => "int64".into(),
        Kind::Uint32 => "uint32".into(),
        Kind::Uint64 => "uint64".into(),
        Kind::Sint32 => "sint32".into(),
        Kind::Sint64 => "sint64".into(),
        Kind::Fixed32 => "fixed32".into(),
        Kind::Fixed64 => "fixed64".into(),
        Kind::Sfixed32 => "sfixed32".into(),
        Kind::Sfixed64 => "sfixed64".into(),
        Kind::Bool => "bool".into(),
        Kind::String => "string".into(),
        Kind::Bytes => "bytes".into(),
        Kind::Message(m) => m.full_name().to_string(),
        Kind::Enum(e) => e.full_name().to_string(),
    }
}

/// The embedded descriptor of every published type it contains has exactly the published
/// fields (names, numbers, types, repetition). Returns how many types were compared.
fn compare_with_published(pool: &DescriptorPool) -> usize {
    let mut compared = 0;
    for (name, fields) in PUBLISHED {
        let Some(desc) = pool.get_message_by_name(name) else {
            continue;
        };
        let got: Vec<(String, u32, String)> = desc
            .fields()
            .map(|f| {
                let t = kind_name(&f.kind());
                let t = if f.is_list() { format!("[{t}]") } else { t };
                (f.name().to_string(), f.number(), t)
            })
            .collect();
        let want: Vec<(String, u32, String)> = fields
            .iter()
            .map(|(n, k, t)| ((*n).to_string(), *k, (*t).to_string()))
            .collect();
        assert_eq!(
            got, want,
            "{name}: embedded fields differ from the published schema"
        );
        compared += 1;
    }
    compared
}

// ---------------------------------------------------------------------------------------------
// Decoding and field checks.

/// One decoded message with its topic and log time.
struct Decoded {
    topic: String,
    log_time: u64,
    message: DynamicMessage,
}

/// Decodes every message with the descriptors its channel's schema embeds.
fn decode_all(mcap: &Mcap) -> (Vec<Decoded>, BTreeSet<String>) {
    let mut descriptors: BTreeMap<u16, MessageDescriptor> = BTreeMap::new();
    let mut published_types = BTreeSet::new();
    for (id, s) in &mcap.schemas {
        assert_eq!(s.encoding, "protobuf", "schema {} encoding", s.name);
        let pool = DescriptorPool::decode(s.data.as_slice())
            .unwrap_or_else(|e| panic!("schema {}: not a FileDescriptorSet: {e}", s.name));
        let desc = pool
            .get_message_by_name(&s.name)
            .unwrap_or_else(|| panic!("schema {} does not define its own message", s.name));
        if compare_with_published(&pool) > 0 {
            published_types.insert(s.name.clone());
        }
        descriptors.insert(*id, desc);
    }
    let mut out = Vec::new();
    for m in &mcap.messages {
        let ch = &mcap.channels[&m.channel_id];
        assert_eq!(ch.message_encoding, "protobuf", "{} encoding", ch.topic);
        assert_eq!(m.log_time, m.publish_time, "{}: publish time", ch.topic);
        let desc = descriptors[&ch.schema_id].clone();
        let message = DynamicMessage::decode(desc, m.data.as_slice())
            .unwrap_or_else(|e| panic!("{} at {} ns does not decode: {e}", ch.topic, m.log_time));
        out.push(Decoded {
            topic: ch.topic.clone(),
            log_time: m.log_time,
            message,
        });
    }
    (out, published_types)
}

/// Foxglove's schemas require every field; for protobuf that means every singular message
/// field is present (scalars always have a value). Also: no field unknown to the schema.
fn check_required(m: &DynamicMessage, path: &str, errors: &mut Vec<String>) {
    if m.unknown_fields().next().is_some() {
        errors.push(format!("{path}: fields unknown to the schema"));
    }
    for f in m.descriptor().fields() {
        let Kind::Message(_) = f.kind() else { continue };
        let here = format!("{path}.{}", f.name());
        if f.is_list() {
            if let Value::List(items) = &*m.get_field(&f) {
                for (i, v) in items.iter().enumerate() {
                    if let Some(sub) = v.as_message() {
                        check_required(sub, &format!("{here}[{i}]"), errors);
                    }
                }
            }
        } else if f.is_map() {
            continue;
        } else if !m.has_field(&f) {
            errors.push(format!("{here} is not set"));
        } else if let Some(sub) = m.get_field(&f).as_message() {
            check_required(sub, &here, errors);
        }
    }
}

fn field<'a>(m: &'a DynamicMessage, name: &str) -> std::borrow::Cow<'a, Value> {
    m.get_field_by_name(name)
        .unwrap_or_else(|| panic!("{} has no field {name}", m.descriptor().full_name()))
}

fn f64_of(m: &DynamicMessage, name: &str) -> f64 {
    field(m, name)
        .as_f64()
        .unwrap_or_else(|| panic!("{name} is not a double"))
}

fn str_of(m: &DynamicMessage, name: &str) -> String {
    field(m, name)
        .as_str()
        .unwrap_or_else(|| panic!("{name} is not a string"))
        .to_string()
}

fn list_of(m: &DynamicMessage, name: &str) -> Vec<Value> {
    field(m, name)
        .as_list()
        .unwrap_or_else(|| panic!("{name} is not repeated"))
        .to_vec()
}

fn sub(m: &DynamicMessage, name: &str) -> DynamicMessage {
    field(m, name)
        .as_message()
        .unwrap_or_else(|| panic!("{name} is not a message"))
        .clone()
}

/// A `google.protobuf.Timestamp` as ns.
fn stamp_ns(m: &DynamicMessage) -> u64 {
    let t = sub(m, "timestamp");
    let s = field(&t, "seconds").as_i64().unwrap();
    let n = field(&t, "nanos").as_i32().unwrap();
    assert!((0..1_000_000_000).contains(&n), "nanos {n}");
    u64::try_from(s).unwrap() * 1_000_000_000 + u64::try_from(n).unwrap()
}

// ---------------------------------------------------------------------------------------------
// The traces under test.

/// A scratch directory with copies of `scenes/` and `robots/` (the trace names them relative).
fn scratch(what: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("workcell-foxglove-{what}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    for sub in ["scenes", "robots"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
        for entry in std::fs::read_dir(repo(sub)).unwrap() {
            let path = entry.unwrap().path();
            if path.is_file() {
                std::fs::copy(&path, dir.join(sub).join(path.file_name().unwrap())).unwrap();
            }
        }
    }
    dir
}

fn workcell_in(dir: &Path, args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_workcell"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("the binary runs")
}

fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest as _;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Everything common to any trace: structure, schemas, required fields, times, frames.
/// Returns the decoded messages.
fn check_trace(bytes: &[u8]) -> Vec<Decoded> {
    let mcap = Mcap::parse(bytes);
    assert!(!mcap.chunk_compressions.is_empty(), "no chunks");
    assert!(
        mcap.chunk_compressions.iter().all(|c| c == "zstd"),
        "chunk compression {:?}",
        mcap.chunk_compressions
    );
    assert_eq!(
        mcap.statistics_message_count,
        Some(mcap.messages.len() as u64),
        "the statistics record counts every message"
    );
    let (decoded, published) = decode_all(&mcap);
    for t in [
        "foxglove.SceneUpdate",
        "foxglove.FrameTransforms",
        "foxglove.Log",
    ] {
        assert!(published.contains(t), "{t} not compared: {published:?}");
    }
    let mut errors = Vec::new();
    for d in &decoded {
        check_required(
            &d.message,
            &format!("{}@{}", d.topic, d.log_time),
            &mut errors,
        );
    }
    assert!(
        errors.is_empty(),
        "{} unset fields: {:?}",
        errors.len(),
        &errors[..errors.len().min(10)]
    );

    // Log time per topic never goes back, and each message's own timestamps equal it.
    let mut last: BTreeMap<&str, u64> = BTreeMap::new();
    for d in &decoded {
        let prev = last.insert(&d.topic, d.log_time).unwrap_or(0);
        assert!(d.log_time >= prev, "{}: log time goes back", d.topic);
        let name = d.message.descriptor().full_name().to_string();
        let stamps: Vec<u64> = match name.as_str() {
            "foxglove.SceneUpdate" => list_of(&d.message, "entities")
                .iter()
                .map(|e| stamp_ns(e.as_message().unwrap()))
                .collect(),
            "foxglove.FrameTransforms" => list_of(&d.message, "transforms")
                .iter()
                .map(|e| stamp_ns(e.as_message().unwrap()))
                .collect(),
            _ if d
                .message
                .descriptor()
                .get_field_by_name("timestamp")
                .is_some() =>
            {
                vec![stamp_ns(&d.message)]
            }
            _ => vec![],
        };
        for s in stamps {
            assert_eq!(s, d.log_time, "{}: timestamp vs log time", d.topic);
        }
    }

    // Frames: /tf children under `world`; every frame id used resolves.
    let mut parent_of: BTreeMap<String, String> = BTreeMap::new();
    for d in decoded.iter().filter(|d| d.topic == "/tf") {
        for t in list_of(&d.message, "transforms") {
            let t = t.as_message().unwrap();
            let child = str_of(t, "child_frame_id");
            let parent = str_of(t, "parent_frame_id");
            assert!(!child.is_empty() && !parent.is_empty());
            if let Some(p) = parent_of.insert(child.clone(), parent.clone()) {
                assert_eq!(p, parent, "{child} changes parent");
            }
        }
    }
    assert!(!parent_of.is_empty(), "no /tf frames");
    for child in parent_of.keys() {
        let mut f = child.clone();
        for _ in 0..=parent_of.len() {
            if f == "world" {
                break;
            }
            f = parent_of
                .get(&f)
                .unwrap_or_else(|| panic!("{child}: frame {f} has no parent on /tf"))
                .clone();
        }
        assert_eq!(f, "world", "{child} does not reach world");
    }
    let resolves = |f: &str| f == "world" || parent_of.contains_key(f);
    for d in &decoded {
        match d.message.descriptor().full_name() {
            "foxglove.SceneUpdate" => {
                for e in list_of(&d.message, "entities") {
                    let e = e.as_message().unwrap();
                    let f = str_of(e, "frame_id");
                    assert!(
                        resolves(&f),
                        "{}: entity {} in unknown frame {f:?}",
                        d.topic,
                        str_of(e, "id")
                    );
                    assert!(!str_of(e, "id").is_empty(), "an entity without id");
                }
            }
            "foxglove.PointCloud" => {
                let f = str_of(&d.message, "frame_id");
                assert!(resolves(&f), "{}: unknown frame {f:?}", d.topic);
            }
            _ => {}
        }
    }
    decoded
}

fn topics(decoded: &[Decoded]) -> BTreeSet<String> {
    decoded.iter().map(|d| d.topic.clone()).collect()
}

fn metadata(bytes: &[u8], name: &str) -> BTreeMap<String, String> {
    let mcap = Mcap::parse(bytes);
    let found: Vec<_> = mcap.metadata.iter().filter(|(n, _)| n == name).collect();
    assert_eq!(found.len(), 1, "one `{name}` metadata record");
    found[0].1.clone()
}

/// The minima of the clearance series against the report: overall and per arm and class.
fn check_clearance_minima(decoded: &[Decoded], report: &Json) {
    let mut sampled: BTreeMap<String, f64> = BTreeMap::new();
    let mut certified: BTreeMap<String, f64> = BTreeMap::new();
    let mut required = BTreeSet::new();
    for d in decoded
        .iter()
        .filter(|d| d.topic.starts_with("/clearance/"))
    {
        let m = &d.message;
        let s = f64_of(m, "sampled_m");
        let c = f64_of(m, "certified_lower_bound_m");
        required.insert(f64_of(m, "required_m").to_bits());
        let r = f64_of(m, "residual_m");
        assert!(r.abs() < 1e-9, "{}: kinematic residual {r}", d.topic);
        assert!(!str_of(m, "a").is_empty() && !str_of(m, "b").is_empty());
        let e = sampled.entry(d.topic.clone()).or_insert(f64::INFINITY);
        *e = e.min(s);
        if c.is_finite() {
            let e = certified.entry(d.topic.clone()).or_insert(f64::INFINITY);
            *e = e.min(c);
        }
    }
    assert_eq!(
        required.into_iter().map(f64::from_bits).collect::<Vec<_>>(),
        [report["required_clearance_m"].as_f64().unwrap()]
    );
    let min = |m: &BTreeMap<String, f64>, keep: &dyn Fn(&str) -> bool| {
        m.iter()
            .filter(|(t, _)| keep(t))
            .map(|(_, v)| *v)
            .fold(f64::INFINITY, f64::min)
    };
    assert_eq!(
        min(&sampled, &|_| true),
        report["min_clearance"]["distance_m"].as_f64().unwrap(),
        "sampled minimum"
    );
    assert_eq!(
        min(&certified, &|_| true),
        report["certified_min"]["lower_bound_m"].as_f64().unwrap(),
        "certified minimum"
    );
    let names: Vec<String> = report["arms"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["name"].as_str().unwrap().to_string())
        .collect();
    for arm in report["arms"].as_array().unwrap() {
        let a = arm["name"].as_str().unwrap();
        let arm_arm = |t: &str| {
            names.iter().any(|b| {
                b != a && (t == format!("/clearance/{a}-{b}") || t == format!("/clearance/{b}-{a}"))
            })
        };
        let obstacles = |t: &str| t == format!("/clearance/{a}-obstacles");
        let own = |t: &str| t == format!("/clearance/{a}-self");
        for (class, keep) in [
            ("arm", &arm_arm as &dyn Fn(&str) -> bool),
            ("obstacle", &obstacles),
            ("self", &own),
        ] {
            if let Some(want) = arm[format!("min_{class}")]["distance_m"].as_f64() {
                assert_eq!(min(&sampled, keep), want, "{a} {class} sampled minimum");
            }
            if let Some(want) = arm[format!("certified_{class}")]["lower_bound_m"].as_f64() {
                assert_eq!(min(&certified, keep), want, "{a} {class} certified minimum");
            }
        }
    }
}

/// Planned and simulated joints: one message per sample and arm, every vector of the arm's
/// DOF, the first planned one the plan's start, zero tracking error in kinematic mode.
fn check_joints(decoded: &[Decoded], plan: &Json) {
    for arm in plan["arms"].as_array().unwrap() {
        let name = arm["name"].as_str().unwrap();
        let topic = format!("/joints/{name}");
        let msgs: Vec<&Decoded> = decoded.iter().filter(|d| d.topic == topic).collect();
        assert!(!msgs.is_empty(), "no {topic}");
        let dof = arm["joint_names"].as_array().unwrap().len();
        for d in &msgs {
            for f in [
                "names",
                "planned_rad",
                "simulated_rad",
                "tracking_error_rad",
            ] {
                assert_eq!(list_of(&d.message, f).len(), dof, "{topic}.{f}");
            }
            for e in list_of(&d.message, "tracking_error_rad") {
                assert!(
                    e.as_f64().unwrap().abs() < 1e-9,
                    "{topic}: kinematic tracking error"
                );
            }
        }
        let first: Vec<f64> = list_of(&msgs[0].message, "planned_rad")
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let start: Vec<f64> = arm["joints_rad"][0]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        for (x, y) in first.iter().zip(&start) {
            assert!(
                (x - y).abs() < 1e-12,
                "{topic}: first planned {first:?} vs start {start:?}"
            );
        }
    }
}

#[test]
fn the_run_trace_decodes_with_its_own_descriptors_and_agrees_with_the_report() {
    let dir = scratch("run");
    let out = workcell_in(&dir, &["run", "--quiet", "--report", "report.json"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(dir.join("plan.mcap")).unwrap();
    let report: Json =
        serde_json::from_slice(&std::fs::read(dir.join("report.json")).unwrap()).unwrap();
    let plan_bytes = std::fs::read(dir.join("plan.json")).unwrap();
    let plan: Json = serde_json::from_slice(&plan_bytes).unwrap();
    let decoded = check_trace(&bytes);

    let t = topics(&decoded);
    for want in [
        "/scene",
        "/tf",
        "/clearance/R1-R2",
        "/clearance/R1-obstacles",
        "/clearance/R2-obstacles",
        "/clearance/R1-self",
        "/clearance/R2-self",
        "/joints/R1",
        "/joints/R2",
        "/cspace/R1",
        "/cspace/R2",
    ] {
        assert!(t.contains(want), "no messages on {want}: {t:?}");
    }
    check_clearance_minima(&decoded, &report);
    check_joints(&decoded, &plan);
    check_scene_entities(&decoded, &report);
    check_cspace_clouds(&decoded);

    let meta = metadata(&bytes, "workcell");
    assert_eq!(meta.get("verdict").map(String::as_str), Some("pass"));
    assert_eq!(meta["plan_sha256"], sha256_hex(&plan_bytes));
    assert_eq!(
        meta["scene_sha256"],
        sha256_hex(&std::fs::read(dir.join("scenes/paper_workcell.toml")).unwrap())
    );
    assert_eq!(meta["tool_version"], env!("CARGO_PKG_VERSION"));
    assert!(
        meta["command_line"].contains("run"),
        "{:?}",
        meta["command_line"]
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every link SSV and obstacle is an entity at t = 0 in a frame that resolves (checked above),
/// and the nearest-pair marker is redrawn at every clearance sample, its line joining two
/// points `sampled` apart.
fn check_scene_entities(decoded: &[Decoded], report: &Json) {
    let scene: Vec<&Decoded> = decoded.iter().filter(|d| d.topic == "/scene").collect();
    let first = &scene[0];
    assert_eq!(first.log_time, 0);
    let ids: BTreeSet<String> = list_of(&first.message, "entities")
        .iter()
        .map(|e| str_of(e.as_message().unwrap(), "id"))
        .collect();
    assert!(
        ids.contains("obstacle/sphere_a"),
        "no obstacle entity: {ids:?}"
    );
    assert!(ids.iter().any(|i| i.starts_with("R1/")) && ids.iter().any(|i| i.starts_with("R2/")));
    let mut nearest = 0;
    let mut closest = f64::INFINITY;
    for d in &scene {
        for e in list_of(&d.message, "entities") {
            let e = e.as_message().unwrap();
            if str_of(e, "id") != "nearest" {
                continue;
            }
            nearest += 1;
            let lines = list_of(e, "lines");
            assert_eq!(lines.len(), 1, "one line per nearest marker");
            let pts = list_of(lines[0].as_message().unwrap(), "points");
            assert_eq!(pts.len(), 2);
            let p: Vec<[f64; 3]> = pts
                .iter()
                .map(|p| {
                    let p = p.as_message().unwrap();
                    [f64_of(p, "x"), f64_of(p, "y"), f64_of(p, "z")]
                })
                .collect();
            let d = ((p[0][0] - p[1][0]).powi(2)
                + (p[0][1] - p[1][1]).powi(2)
                + (p[0][2] - p[1][2]).powi(2))
            .sqrt();
            closest = closest.min(d);
            assert!(!list_of(e, "texts").is_empty(), "the marker is labelled");
        }
    }
    let samples = report["samples"].as_u64().unwrap();
    assert_eq!(nearest, samples, "one nearest marker per sample");
    let want = report["min_clearance"]["distance_m"].as_f64().unwrap();
    assert!(
        (closest - want).abs() < 1e-9,
        "shortest marker {closest} vs minimum {want}"
    );
}

/// Each `/cspace/<arm>` cloud is one `PointCloud` of float32 x, y, z with a 12-byte stride,
/// at t = 0, its points finite and within reach of the workcell.
fn check_cspace_clouds(decoded: &[Decoded]) {
    for d in decoded.iter().filter(|d| d.topic.starts_with("/cspace/")) {
        assert_eq!(d.log_time, 0, "{}", d.topic);
        let m = &d.message;
        assert_eq!(field(m, "point_stride").as_u32(), Some(12));
        let fields: Vec<(String, u32, i32)> = list_of(m, "fields")
            .iter()
            .map(|f| {
                let f = f.as_message().unwrap();
                (
                    str_of(f, "name"),
                    field(f, "offset").as_u32().unwrap(),
                    field(f, "type").as_enum_number().unwrap(),
                )
            })
            .collect();
        // NumericType FLOAT32 = 7 in the published schema.
        assert_eq!(
            fields,
            [
                ("x".to_string(), 0, 7),
                ("y".to_string(), 4, 7),
                ("z".to_string(), 8, 7)
            ]
        );
        let data = field(m, "data").as_bytes().unwrap().clone();
        assert_eq!(data.len() % 12, 0);
        let n = data.len() / 12;
        assert!(n > 1000, "{}: only {n} points", d.topic);
        for p in data.chunks_exact(4) {
            let v = f32::from_le_bytes(p.try_into().unwrap());
            assert!(
                v.is_finite() && v.abs() < 10.0,
                "{}: coordinate {v}",
                d.topic
            );
        }
    }
    assert_eq!(
        decoded
            .iter()
            .filter(|d| d.topic.starts_with("/cspace/"))
            .count(),
        2
    );
}

#[test]
fn a_failing_trace_logs_each_contact_and_marks_it() {
    let p = crate::sim::paper();
    let plan = crate::sim::write_plan("foxglove_contacts", &p.step1);
    let dir = plan.parent().unwrap().to_path_buf();
    let mcap = dir.join("step1.mcap");
    let report = dir.join("step1.report.json");
    let run = crate::cli::workcell(&[
        "verify",
        repo("scenes/paper_workcell.toml").to_str().unwrap(),
        "--plan",
        plan.to_str().unwrap(),
        "--quiet",
        "--mcap",
        mcap.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 4, "{}", run.stderr);
    let bytes = std::fs::read(&mcap).unwrap();
    let report: Json = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let decoded = check_trace(&bytes);
    let contacts = report["contacts"].as_array().unwrap();
    assert!(!contacts.is_empty());
    let logs: Vec<&Decoded> = decoded.iter().filter(|d| d.topic == "/contacts").collect();
    assert_eq!(
        logs.len(),
        contacts.len(),
        "one log entry per contact event"
    );
    for (d, c) in logs.iter().zip(contacts) {
        assert_eq!(d.message.descriptor().full_name(), "foxglove.Log");
        // Level ERROR = 4 in the published schema.
        assert_eq!(field(&d.message, "level").as_enum_number(), Some(4));
        let text = str_of(&d.message, "message");
        for name in [c["a"].as_str().unwrap(), c["b"].as_str().unwrap()] {
            assert!(text.contains(name), "{text:?} does not name {name}");
        }
        let t = c["time_s"].as_f64().unwrap();
        assert!(
            (d.log_time as f64 * 1e-9 - t).abs() < 1e-6,
            "log at {} vs contact at {t}",
            d.log_time
        );
    }
    let markers: BTreeSet<String> = decoded
        .iter()
        .filter(|d| d.topic == "/scene")
        .flat_map(|d| list_of(&d.message, "entities"))
        .map(|e| str_of(e.as_message().unwrap(), "id"))
        .filter(|id| id.starts_with("contact/"))
        .collect();
    assert_eq!(
        markers.len(),
        contacts.len(),
        "one marker per contact: {markers:?}"
    );
    let meta = metadata(&bytes, "workcell");
    assert_eq!(meta.get("verdict").map(String::as_str), Some("fail"));
}

#[test]
fn a_verify_trace_is_byte_identical_on_rerun() {
    let dir = scratch("rerun");
    let plan = repo("tests/golden/paper_workcell.plan.json");
    let mut traces = Vec::new();
    // The same command line twice (the metadata records it), the first trace moved away.
    for _ in 0..2 {
        let name = "t.mcap".to_string();
        let out = workcell_in(
            &dir,
            &[
                "verify",
                "scenes/paper_workcell.toml",
                "--plan",
                plan.to_str().unwrap(),
                "--quiet",
                "--mcap",
                &name,
            ],
        );
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        traces.push(std::fs::read(dir.join(&name)).unwrap());
        std::fs::remove_file(dir.join(&name)).unwrap();
    }
    assert!(traces[0] == traces[1], "two runs wrote different traces");
    check_trace(&traces[0]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_reader_catches_a_corrupted_chunk() {
    // The reader must be able to fail: flip one byte inside the first chunk's compressed data.
    let dir = scratch("corrupt");
    let plan = repo("tests/golden/paper_workcell.plan.json");
    let out = workcell_in(
        &dir,
        &[
            "verify",
            "scenes/paper_workcell.toml",
            "--plan",
            plan.to_str().unwrap(),
            "--quiet",
            "--mcap",
            "t.mcap",
        ],
    );
    assert_eq!(out.status.code(), Some(0));
    let mut bytes = std::fs::read(dir.join("t.mcap")).unwrap();
    // Walk the top-level records to the first chunk; its compressed records start after
    // start, end, uncompressed size, CRC, the compression string and the records length.
    let mut at = 8;
    while bytes[at] != 0x06 {
        at += 9 + usize::try_from(u64::from_le_bytes(
            bytes[at + 1..at + 9].try_into().unwrap(),
        ))
        .unwrap();
    }
    let records = at + 9 + 8 * 3 + 4 + 4 + "zstd".len() + 8;
    bytes[records + 20] ^= 0x55;
    let caught = std::panic::catch_unwind(|| Mcap::parse(&bytes)).is_err();
    assert!(caught, "a corrupted chunk was read without complaint");
    assert_eq!(crc32(b"123456789"), 0xCBF4_3926, "the CRC-32 check value");
    let _ = std::fs::remove_dir_all(&dir);
}
