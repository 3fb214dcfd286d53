//! The trace's own protobuf messages, `workcell.Clearance` and `workcell.ArmJoints`, and the
//! `google.protobuf.FileDescriptorSet` embedded as their MCAP schema. The descriptors are built
//! here by hand (no `protoc`), field for field the same as the `prost` structs below; a test
//! decodes encoded messages through the descriptors with an independent reader.

use prost::Message as _;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{
    DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet, Timestamp,
};

/// One pair class's clearance at one sample (`/clearance/<class>`).
#[derive(Clone, PartialEq, prost::Message)]
pub struct Clearance {
    /// Replay time of the sample.
    #[prost(message, optional, tag = "1")]
    pub timestamp: Option<Timestamp>,
    /// Fractional plan tick of the sample.
    #[prost(double, tag = "2")]
    pub tick: f64,
    /// The class's smallest SSV clearance on Rapier's poses (m).
    #[prost(double, tag = "3")]
    pub sampled_m: f64,
    /// The smallest certified lower bound of the class over the pieces of planned motion that
    /// end at this sample (m); NaN where none was certified.
    #[prost(double, tag = "4")]
    pub certified_lower_bound_m: f64,
    /// The required clearance (m).
    #[prost(double, tag = "5")]
    pub required_m: f64,
    /// `sampled_m` minus the class's clearance on our FK of the planned configuration (m).
    #[prost(double, tag = "6")]
    pub residual_m: f64,
    /// First shape of the nearest pair (`arm/shape`).
    #[prost(string, tag = "7")]
    pub a: String,
    /// Second shape of the nearest pair (`arm/shape` or obstacle name).
    #[prost(string, tag = "8")]
    pub b: String,
}

/// One arm's joints at one sample (`/joints/<arm>`), all in joint order.
#[derive(Clone, PartialEq, prost::Message)]
pub struct ArmJoints {
    /// Replay time of the sample.
    #[prost(message, optional, tag = "1")]
    pub timestamp: Option<Timestamp>,
    /// Joint names.
    #[prost(string, repeated, tag = "2")]
    pub names: Vec<String>,
    /// Planned joint positions (rad).
    #[prost(double, repeated, tag = "3")]
    pub planned_rad: Vec<f64>,
    /// Rapier's joint positions (rad).
    #[prost(double, repeated, tag = "4")]
    pub simulated_rad: Vec<f64>,
    /// `simulated_rad − planned_rad` (rad).
    #[prost(double, repeated, tag = "5")]
    pub tracking_error_rad: Vec<f64>,
}

/// Full protobuf name of [`Clearance`].
pub const CLEARANCE: &str = "workcell.Clearance";
/// Full protobuf name of [`ArmJoints`].
pub const ARM_JOINTS: &str = "workcell.ArmJoints";

fn field(
    name: &str,
    number: i32,
    label: Label,
    ty: Type,
    type_name: Option<&str>,
) -> FieldDescriptorProto {
    FieldDescriptorProto {
        name: Some(name.to_string()),
        number: Some(number),
        label: Some(label as i32),
        r#type: Some(ty as i32),
        type_name: type_name.map(str::to_string),
        json_name: Some(name.to_string()),
        ..FieldDescriptorProto::default()
    }
}

fn message(name: &str, fields: Vec<FieldDescriptorProto>) -> DescriptorProto {
    DescriptorProto {
        name: Some(name.to_string()),
        field: fields,
        ..DescriptorProto::default()
    }
}

/// `google/protobuf/timestamp.proto` (the message only; comments and options left out).
fn timestamp_file() -> FileDescriptorProto {
    FileDescriptorProto {
        name: Some("google/protobuf/timestamp.proto".to_string()),
        package: Some("google.protobuf".to_string()),
        message_type: vec![message(
            "Timestamp",
            vec![
                field("seconds", 1, Label::Optional, Type::Int64, None),
                field("nanos", 2, Label::Optional, Type::Int32, None),
            ],
        )],
        syntax: Some("proto3".to_string()),
        ..FileDescriptorProto::default()
    }
}

/// `workcell/trace.proto`: both messages, as the structs above.
fn trace_file() -> FileDescriptorProto {
    use Label::{Optional, Repeated};
    let ts = Some(".google.protobuf.Timestamp");
    FileDescriptorProto {
        name: Some("workcell/trace.proto".to_string()),
        package: Some("workcell".to_string()),
        dependency: vec!["google/protobuf/timestamp.proto".to_string()],
        message_type: vec![
            message(
                "Clearance",
                vec![
                    field("timestamp", 1, Optional, Type::Message, ts),
                    field("tick", 2, Optional, Type::Double, None),
                    field("sampled_m", 3, Optional, Type::Double, None),
                    field("certified_lower_bound_m", 4, Optional, Type::Double, None),
                    field("required_m", 5, Optional, Type::Double, None),
                    field("residual_m", 6, Optional, Type::Double, None),
                    field("a", 7, Optional, Type::String, None),
                    field("b", 8, Optional, Type::String, None),
                ],
            ),
            message(
                "ArmJoints",
                vec![
                    field("timestamp", 1, Optional, Type::Message, ts),
                    field("names", 2, Repeated, Type::String, None),
                    field("planned_rad", 3, Repeated, Type::Double, None),
                    field("simulated_rad", 4, Repeated, Type::Double, None),
                    field("tracking_error_rad", 5, Repeated, Type::Double, None),
                ],
            ),
        ],
        syntax: Some("proto3".to_string()),
        ..FileDescriptorProto::default()
    }
}

/// The binary `FileDescriptorSet` of both messages and their dependency (dependencies first).
pub fn descriptor_set() -> Vec<u8> {
    FileDescriptorSet {
        file: vec![timestamp_file(), trace_file()],
    }
    .encode_to_vec()
}

/// A protobuf timestamp of `ns` nanoseconds.
pub fn timestamp(ns: u64) -> Timestamp {
    Timestamp {
        seconds: (ns / 1_000_000_000) as i64,
        nanos: (ns % 1_000_000_000) as i32,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reads the varint-tagged fields of one message by hand (wire types 0, 1, 2 only): an
    /// encoder independent of `prost`, to check that the structs' tags and wire types are those
    /// the descriptors declare.
    fn fields(mut b: &[u8]) -> Vec<(u64, u64, Vec<u8>)> {
        fn varint(b: &mut &[u8]) -> u64 {
            let mut v = 0u64;
            let mut shift = 0;
            loop {
                let byte = b[0];
                *b = &b[1..];
                v |= u64::from(byte & 0x7f) << shift;
                if byte & 0x80 == 0 {
                    return v;
                }
                shift += 7;
            }
        }
        let mut out = Vec::new();
        while !b.is_empty() {
            let key = varint(&mut b);
            let (tag, wire) = (key >> 3, key & 7);
            let data = match wire {
                0 => varint(&mut b).to_le_bytes().to_vec(),
                1 => {
                    let d = b[..8].to_vec();
                    b = &b[8..];
                    d
                }
                2 => {
                    let n = varint(&mut b) as usize;
                    let d = b[..n].to_vec();
                    b = &b[n..];
                    d
                }
                w => panic!("wire type {w}"),
            };
            out.push((tag, wire, data));
        }
        out
    }

    /// Every field of the descriptor appears in an encoded message with the wire type its
    /// declared type needs (double = 1, string/message/packed = 2), and the doubles decode.
    #[test]
    fn encoded_messages_match_their_descriptors() {
        let set = FileDescriptorSet::decode(descriptor_set().as_slice()).expect("decodes");
        assert_eq!(set.file.len(), 2);
        let file = &set.file[1];
        assert_eq!(file.dependency, ["google/protobuf/timestamp.proto"]);
        let c = Clearance {
            timestamp: Some(timestamp(1_500_000_000)),
            tick: 2.5,
            sampled_m: 0.03,
            certified_lower_bound_m: f64::NAN,
            required_m: 0.02,
            residual_m: -1e-9,
            a: "R1/x".into(),
            b: "box".into(),
        };
        let got = fields(&c.encode_to_vec());
        let desc = &file.message_type[0];
        assert_eq!(got.len(), desc.field.len());
        for (f, (tag, wire, _)) in desc.field.iter().zip(&got) {
            assert_eq!(f.number, Some(*tag as i32));
            let want = if f.r#type == Some(Type::Double as i32) {
                1
            } else {
                2
            };
            assert_eq!(*wire, want, "{:?}", f.name);
        }
        assert_eq!(got[1].2, 2.5f64.to_le_bytes());
        assert!(f64::from_le_bytes(got[3].2[..8].try_into().expect("8")).is_nan());
        // The timestamp: seconds 1 (tag 1), nanos 5e8 (tag 2).
        let ts = fields(&got[0].2);
        assert_eq!((ts[0].0, ts[0].2[0]), (1, 1));
        assert_eq!(ts[1].0, 2);
        let j = ArmJoints {
            timestamp: Some(timestamp(0)),
            names: vec!["j1".into(), "j2".into()],
            planned_rad: vec![0.5, 1.0],
            simulated_rad: vec![0.5, 1.5],
            tracking_error_rad: vec![0.0, 0.5],
        };
        let got = fields(&j.encode_to_vec());
        let tags: Vec<u64> = got.iter().map(|f| f.0).collect();
        assert_eq!(tags, [1, 2, 2, 3, 4, 5]);
        // Packed doubles: 16 bytes each.
        assert_eq!(got[3].2.len(), 16);
        assert_eq!(got[5].2[8..], 0.5f64.to_le_bytes());
    }
}
