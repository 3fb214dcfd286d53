//! An MCAP trace of one replay for Foxglove: `/scene` (one `foxglove.SceneUpdate`: every link
//! SSV as frame-locked primitives in its link frame, obstacles in `world`), `/tf`
//! (`foxglove.FrameTransforms` of every link at every sample), `/clearance` (per-channel SSV
//! clearances), `/contacts` (touching pairs) and a `verify` metadata record. Messages are JSON
//! with the foxglove schema names; no compression. It owns the encoding, not the judgement: the
//! replay hands it every sample through [`ReplayObserver`].
//!
//! A capsule is drawn as a cylinder and two spheres (Foxglove has no capsule primitive); a
//! rectangle SSV as the box enclosing it (its rounded edges drawn square).

use std::collections::BTreeMap;
use std::io::Cursor;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde_json::{Value, json};

use crate::geometry::Ssv;
use crate::scene::Scene;
use crate::sim::{ColliderOwner, ReplayObserver, SampleView, VerifyReport};

/// Why a trace could not be written.
#[derive(Debug, thiserror::Error)]
pub enum McapError {
    /// The `mcap` writer refused a record.
    #[error("cannot write the mcap trace")]
    Write(#[source] mcap::McapError),
}

/// A schema that names the foxglove type; Foxglove recognises JSON messages by schema name.
fn schema_text(name: &str) -> Vec<u8> {
    json!({ "title": name, "type": "object" })
        .to_string()
        .into_bytes()
}

fn time(t_s: f64) -> Value {
    let ns = (t_s.max(0.0) * 1e9).round() as u64;
    json!({ "sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000 })
}

/// Rounds to 1e-7 (0.1 µm, 1e-7 of a unit quaternion): keeps the JSON short.
fn r(x: f64) -> f64 {
    (x * 1e7).round() / 1e7
}

fn v3(v: &Vector3<f64>) -> Value {
    json!({ "x": r(v.x), "y": r(v.y), "z": r(v.z) })
}

fn quat(q: &UnitQuaternion<f64>) -> Value {
    let q = q.as_ref();
    json!({ "x": r(q.i), "y": r(q.j), "z": r(q.k), "w": r(q.w) })
}

fn pose(iso: &Isometry3<f64>) -> Value {
    json!({
        "position": v3(&iso.translation.vector),
        "orientation": quat(&iso.rotation),
    })
}

fn at(p: &Point3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::from(p.coords), UnitQuaternion::identity())
}

/// Foxglove primitives of one SSV in its own frame: (spheres, cylinders, cubes).
fn primitives(ssv: &Ssv, color: &Value) -> (Vec<Value>, Vec<Value>, Vec<Value>) {
    let sphere = |p: &Point3<f64>, r: f64| json!({ "pose": pose(&at(p)), "size": v3(&Vector3::repeat(2.0 * r)), "color": color });
    match ssv {
        Ssv::Point(p) => (vec![sphere(&p.center, p.radius)], vec![], vec![]),
        Ssv::Line(l) => {
            let d = l.b - l.a;
            let mid = Point3::from((l.a.coords + l.b.coords) * 0.5);
            let rotation =
                UnitQuaternion::rotation_between(&Vector3::z(), &d).unwrap_or_else(|| {
                    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
                });
            let iso = Isometry3::from_parts(Translation3::from(mid.coords), rotation);
            let cylinder = json!({
                "pose": pose(&iso),
                "size": v3(&Vector3::new(2.0 * l.radius, 2.0 * l.radius, d.norm())),
                "bottom_scale": 1.0,
                "top_scale": 1.0,
                "color": color,
            });
            (
                vec![sphere(&l.a, l.radius), sphere(&l.b, l.radius)],
                vec![cylinder],
                vec![],
            )
        }
        Ssv::Rect(r) => {
            let n = r.axes[0].cross(&r.axes[1]);
            let m = nalgebra::Matrix3::from_columns(&[r.axes[0], r.axes[1], n]);
            let iso = Isometry3::from_parts(
                Translation3::from(r.center.coords),
                UnitQuaternion::from_matrix(&m),
            );
            let size = Vector3::new(
                2.0 * (r.half_extents[0] + r.radius),
                2.0 * (r.half_extents[1] + r.radius),
                2.0 * r.radius,
            );
            let cube = json!({ "pose": pose(&iso), "size": v3(&size), "color": color });
            (vec![], vec![], vec![cube])
        }
    }
}

fn entity(frame_id: &str, id: &str, ssv: &Ssv, color: &Value) -> Value {
    let (spheres, cylinders, cubes) = primitives(ssv, color);
    json!({
        "timestamp": time(0.0),
        "frame_id": frame_id,
        "id": id,
        "lifetime": time(0.0),
        "frame_locked": true,
        "metadata": [],
        "arrows": [], "cubes": cubes, "spheres": spheres, "cylinders": cylinders,
        "lines": [], "triangles": [], "texts": [], "models": [],
    })
}

fn link_frame(scene: &Scene, arm: usize, link: usize) -> String {
    let a = &scene.arms[arm];
    format!("{}/{}", a.name, a.robot.links[link])
}

fn owner_name(scene: &Scene, o: ColliderOwner) -> String {
    match o {
        ColliderOwner::Arm { arm, shape } => {
            let a = &scene.arms[arm];
            format!("{}/{}", a.name, a.robot.shapes[shape].name)
        }
        ColliderOwner::Obstacle { index } => scene.obstacles[index].name.clone(),
    }
}

/// Channel ids of the trace.
struct Channels {
    tf: u16,
    clearance: u16,
    contacts: u16,
}

/// Collects one replay in memory; [`McapTrace::finish`] returns the file's bytes.
pub struct McapTrace<'a> {
    scene: &'a Scene,
    writer: mcap::Writer<Cursor<Vec<u8>>>,
    channels: Channels,
    sequence: u32,
    error: Option<mcap::McapError>,
}

impl<'a> McapTrace<'a> {
    /// Starts a trace and writes the scene entities.
    pub fn new(scene: &'a Scene) -> Result<McapTrace<'a>, McapError> {
        let options = mcap::WriteOptions::new().compression(None).profile("");
        let mut writer = options
            .create(Cursor::new(Vec::new()))
            .map_err(McapError::Write)?;
        let no_meta = BTreeMap::new();
        let mut channel = |schema: &str, topic: &str| -> Result<u16, McapError> {
            let id = writer
                .add_schema(schema, "jsonschema", &schema_text(schema))
                .map_err(McapError::Write)?;
            writer
                .add_channel(id, topic, "json", &no_meta)
                .map_err(McapError::Write)
        };
        let scene_channel = channel("foxglove.SceneUpdate", "/scene")?;
        let channels = Channels {
            tf: channel("foxglove.FrameTransforms", "/tf")?,
            clearance: channel("workcell.Clearances", "/clearance")?,
            contacts: channel("workcell.Contacts", "/contacts")?,
        };
        let mut trace = McapTrace {
            scene,
            writer,
            channels,
            sequence: 0,
            error: None,
        };
        let arm_color = json!({ "r": 0.9, "g": 0.5, "b": 0.1, "a": 0.8 });
        let obstacle_color = json!({ "r": 0.3, "g": 0.5, "b": 0.9, "a": 0.8 });
        let mut entities = Vec::new();
        for (a, arm) in scene.arms.iter().enumerate() {
            for shape in &arm.robot.shapes {
                let frame = link_frame(scene, a, shape.link);
                let id = format!("{}/{}", arm.name, shape.name);
                entities.push(entity(&frame, &id, &shape.ssv, &arm_color));
            }
        }
        for o in &scene.obstacles {
            entities.push(entity("world", &o.name, &o.ssv, &obstacle_color));
        }
        let update = json!({ "deletions": [], "entities": entities });
        trace.write(scene_channel, 0.0, &update);
        Ok(trace)
    }

    fn write(&mut self, channel_id: u16, time_s: f64, message: &Value) {
        if self.error.is_some() {
            return;
        }
        let t = (time_s.max(0.0) * 1e9).round() as u64;
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: t,
            publish_time: t,
        };
        self.sequence += 1;
        if let Err(e) = self
            .writer
            .write_to_known_channel(&header, message.to_string().as_bytes())
        {
            self.error = Some(e);
        }
    }

    /// Records one judged sample: the link frames, the clearances and any contacts.
    fn record_sample(&mut self, view: &SampleView<'_>) {
        let scene = self.scene;
        let mut transforms = Vec::new();
        for (a, links) in view.rapier_links.iter().enumerate() {
            for (l, iso) in links.iter().enumerate() {
                transforms.push(json!({
                    "timestamp": time(view.time_s),
                    "parent_frame_id": "world",
                    "child_frame_id": link_frame(scene, a, l),
                    "translation": v3(&iso.translation.vector),
                    "rotation": quat(&iso.rotation),
                }));
            }
        }
        self.write(
            self.channels.tf,
            view.time_s,
            &json!({ "transforms": transforms }),
        );
        let channels: Vec<Value> = view
            .clearances
            .channels
            .iter()
            .map(|c| {
                json!({
                    "class": c.class.as_str(),
                    "a": &*c.a,
                    "b": &*c.b,
                    "distance_m": r(c.distance_m),
                })
            })
            .collect();
        self.write(
            self.channels.clearance,
            view.time_s,
            &json!({
                "timestamp": time(view.time_s),
                "tick": view.tick,
                "min_distance_m": r(view.clearances.min_distance_m()),
                "channels": channels,
            }),
        );
        if !view.contacts.is_empty() {
            let contacts: Vec<Value> = view
                .contacts
                .iter()
                .map(|c| {
                    json!({
                        "a": owner_name(scene, c.a),
                        "b": owner_name(scene, c.b),
                        "depth_m": c.depth_m,
                        "point": super::json::p3(&c.point_in_world),
                    })
                })
                .collect();
            self.write(
                self.channels.contacts,
                view.time_s,
                &json!({ "timestamp": time(view.time_s), "tick": view.tick, "contacts": contacts }),
            );
        }
    }

    /// Writes the metadata record and the summary; returns the file's bytes. `scene_sha256` and
    /// `plan_sha256` (of the exact plan bytes replayed) pair the trace with its scene and plan.
    pub fn finish(
        mut self,
        report: &VerifyReport,
        scene_sha256: &str,
        plan_sha256: &str,
    ) -> Result<Vec<u8>, McapError> {
        if let Some(e) = self.error.take() {
            return Err(McapError::Write(e));
        }
        let mut metadata = BTreeMap::new();
        metadata.insert("scene".to_string(), self.scene.name.clone());
        metadata.insert("scene_sha256".to_string(), scene_sha256.to_string());
        metadata.insert("plan_sha256".to_string(), plan_sha256.to_string());
        metadata.insert("mode".to_string(), report.mode.as_str().to_string());
        metadata.insert("dt_s".to_string(), report.dt_s.to_string());
        metadata.insert(
            "physics_steps".to_string(),
            report.physics_steps.to_string(),
        );
        metadata.insert("passed".to_string(), report.passed().to_string());
        metadata.insert(
            "contacts".to_string(),
            report.summary.contacts.len().to_string(),
        );
        certified_metadata(report, &mut metadata);
        self.writer
            .write_metadata(&mcap::records::Metadata {
                name: "verify".to_string(),
                metadata,
            })
            .map_err(McapError::Write)?;
        self.writer.finish().map_err(McapError::Write)?;
        Ok(self.writer.into_inner().into_inner())
    }
}

impl ReplayObserver for McapTrace<'_> {
    fn sample(&mut self, view: &SampleView<'_>) {
        self.record_sample(view);
    }
}

/// The same certified and sampled figures as the summary and the report: the required clearance,
/// the smallest certified lower bound and sampled clearance overall and per arm and pair class
/// (metres; `none` where a class has no pair).
fn certified_metadata(report: &VerifyReport, metadata: &mut BTreeMap<String, String>) {
    let s = &report.summary;
    let m = |x: Option<f64>| x.map_or("none".to_string(), |v| v.to_string());
    metadata.insert(
        "required_clearance_m".to_string(),
        report.required_clearance_m.to_string(),
    );
    metadata.insert(
        "certified_min_m".to_string(),
        m(s.certified_min.as_ref().map(|b| b.lower_bound_m)),
    );
    metadata.insert(
        "sampled_min_m".to_string(),
        m(s.min_clearance.as_ref().map(|c| c.clearance.distance_m)),
    );
    for arm in &s.arms {
        for (class, sampled, certified) in [
            ("arm", &arm.min_arm, &arm.certified_arm),
            ("obstacle", &arm.min_obstacle, &arm.certified_obstacle),
            ("self", &arm.min_self, &arm.certified_self),
        ] {
            metadata.insert(
                format!("{}.{class}.certified_min_m", arm.name),
                m(certified.as_ref().map(|b| b.lower_bound_m)),
            );
            metadata.insert(
                format!("{}.{class}.sampled_min_m", arm.name),
                m(sampled.as_ref().map(|c| c.clearance.distance_m)),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::fixtures;
    use crate::sim::{RapierContact, StepClearances};

    /// One hand-made sample at 1 s (every link at the identity, one clearance, one contact)
    /// through the observer interface, read back with the `mcap` crate's reader: one message
    /// per topic with the JSON written out by hand, and the metadata record of the report.
    #[test]
    fn a_hand_made_sample_reads_back_topic_by_topic() {
        let scene = fixtures::scene();
        let links: Vec<Vec<Isometry3<f64>>> = scene
            .arms
            .iter()
            .map(|a| vec![Isometry3::identity(); a.robot.links.len()])
            .collect();
        let clearances = StepClearances {
            channels: vec![fixtures::timed(1.0, 0.03).clearance],
        };
        let contacts = [RapierContact {
            a: ColliderOwner::Arm { arm: 0, shape: 0 },
            b: ColliderOwner::Obstacle { index: 0 },
            depth_m: 0.001,
            point_in_world: Point3::new(0.5, 0.0, 1.0),
        }];
        let mut trace = McapTrace::new(&scene).expect("starts");
        let observer: &mut dyn ReplayObserver = &mut trace;
        observer.sample(&SampleView {
            time_s: 1.0,
            tick: 10.0,
            rapier_links: &links,
            clearances: &clearances,
            contacts: &contacts,
        });
        let bytes = trace
            .finish(&fixtures::pass_report(), "ss", "pp")
            .expect("finishes");

        let mut by_topic: BTreeMap<String, Vec<(u64, String)>> = BTreeMap::new();
        for m in mcap::MessageStream::new(&bytes).expect("parses") {
            let m = m.expect("reads");
            let text = String::from_utf8(m.data.to_vec()).expect("utf-8");
            by_topic
                .entry(m.channel.topic.clone())
                .or_default()
                .push((m.log_time, text));
        }
        let topics: Vec<&str> = by_topic.keys().map(String::as_str).collect();
        assert_eq!(topics, ["/clearance", "/contacts", "/scene", "/tf"]);
        assert_eq!(
            by_topic["/clearance"],
            [(
                1_000_000_000,
                r#"{"channels":[{"a":"R1/tool","b":"R2/upper","class":"arm-arm","distance_m":0.03}],"min_distance_m":0.03,"tick":10.0,"timestamp":{"nsec":0,"sec":1}}"#
                    .to_string()
            )]
        );
        let arm = &scene.arms[0];
        let contact = format!(
            r#"{{"contacts":[{{"a":"{}/{}","b":"{}","depth_m":0.001,"point":[0.5,0.0,1.0]}}],"tick":10.0,"timestamp":{{"nsec":0,"sec":1}}}}"#,
            arm.name, arm.robot.shapes[0].name, scene.obstacles[0].name
        );
        assert_eq!(by_topic["/contacts"], [(1_000_000_000, contact)]);
        let tf: Value = serde_json::from_str(&by_topic["/tf"][0].1).expect("json");
        let frames: usize = scene.arms.iter().map(|a| a.robot.links.len()).sum();
        assert_eq!(tf["transforms"].as_array().map(Vec::len), Some(frames));
        assert_eq!(
            tf["transforms"][0]["rotation"],
            json!({ "x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0 })
        );
        let update: Value = serde_json::from_str(&by_topic["/scene"][0].1).expect("json");
        let shapes: usize = scene.arms.iter().map(|a| a.robot.shapes.len()).sum();
        assert_eq!(
            update["entities"].as_array().map(Vec::len),
            Some(shapes + scene.obstacles.len())
        );

        let summary = mcap::Summary::read(&bytes)
            .expect("summary reads")
            .expect("a summary");
        assert_eq!(summary.metadata_indexes.len(), 1);
        let meta = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).expect("metadata");
        assert_eq!(meta.name, "verify");
        for (k, v) in [
            ("scene_sha256", "ss"),
            ("plan_sha256", "pp"),
            ("passed", "true"),
            ("contacts", "0"),
            ("certified_min_m", "0.025"),
            ("R1.arm.sampled_min_m", "0.03"),
            ("R1.self.certified_min_m", "none"),
        ] {
            assert_eq!(meta.metadata.get(k).map(String::as_str), Some(v), "{k}");
        }
    }
}
