//! An MCAP trace of one replay for Foxglove, protobuf-encoded with Foxglove's own schemas
//! (`foxglove::messages`) and two of ours (`messages`), each schema carrying its
//! `FileDescriptorSet`. Channels: `/scene` (`foxglove.SceneUpdate`: every link SSV and obstacle
//! at t = 0, the `nearest` marker every sample, a `contact/<n>` marker per contact), `/tf`
//! (`foxglove.FrameTransforms` at a display rate), `/clearance/<class>` (`workcell.Clearance`
//! every sample), `/joints/<arm>` (`workcell.ArmJoints`), `/contacts` (`foxglove.Log`),
//! `/cspace/<arm>` (`foxglove.PointCloud`, when C-spaces are given) and a `workcell` metadata
//! record. Log time = publish time = replay time; zstd chunks, single-threaded, fixed chunk size
//! and no wall clock, so the same replay gives the same bytes. It owns the encoding, not the
//! judgement: the replay hands it every sample through [`ReplayObserver`].

mod entities;
pub mod messages;

use std::collections::BTreeMap;
use std::io::Cursor;
use std::sync::Arc;

use foxglove::Encode;
use foxglove::messages::{FrameTransform, FrameTransforms, Log, SceneUpdate, log};
use nalgebra::Isometry3;
use prost::Message as _;

use crate::cspace::CSpace;
use crate::scene::Scene;
use crate::sim::{ColliderOwner, PairClass, ReplayObserver, SampleView, VerifyReport};

pub use entities::{CSPACE_RAW_POINTS, CSPACE_VOXEL_M};

/// Default `--tf-hz`: link frames are written at 30 Hz of replay time, enough for a smooth
/// 3D view, while the clearances stay at every physics sample.
pub const DEFAULT_TF_HZ: f64 = 30.0;

/// Uncompressed chunk size (bytes): fixed, so chunk boundaries never depend on the machine.
const CHUNK_SIZE: u64 = 1024 * 1024;

/// Why a trace could not be written.
#[derive(Debug, thiserror::Error)]
pub enum McapError {
    /// The `mcap` writer refused a record.
    #[error("cannot write the mcap trace")]
    Write(#[source] mcap::McapError),
    /// A message could not be protobuf-encoded.
    #[error("cannot encode a `{schema}` message of the mcap trace")]
    Encode {
        /// The message's schema name.
        schema: &'static str,
        /// Why.
        #[source]
        source: prost::EncodeError,
    },
}

/// How a trace is written.
#[derive(Debug, Clone, PartialEq)]
pub struct TraceOptions {
    /// Display rate of `/tf` (Hz of replay time): the first sample, then every sample at least
    /// `1 / tf_hz` s after the last one written, and the last sample. 0 (or not a positive
    /// finite number) writes every sample.
    pub tf_hz: f64,
    /// The command line that made the trace (argv joined by spaces), for the metadata.
    pub command_line: String,
}

impl Default for TraceOptions {
    fn default() -> Self {
        TraceOptions {
            tf_hz: DEFAULT_TF_HZ,
            command_line: String::new(),
        }
    }
}

/// Replay time (s) to MCAP nanoseconds (negative times clamp to 0).
fn nanos(t_s: f64) -> u64 {
    (t_s.max(0.0) * 1e9).round() as u64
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

/// A `/clearance/<class>` topic: a pair of arms, one arm and every obstacle, one arm itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Class {
    Arms(usize, usize),
    Obstacles(usize),
    Own(usize),
}

impl Class {
    fn of(c: &crate::sim::Clearance) -> Class {
        match (c.class, c.arm_b) {
            (PairClass::ArmArm, Some(b)) => Class::Arms(c.arm_a.min(b), c.arm_a.max(b)),
            (PairClass::ArmSelf, _) => Class::Own(c.arm_a),
            _ => Class::Obstacles(c.arm_a),
        }
    }

    fn topic(self, scene: &Scene) -> String {
        let name = |a: usize| scene.arms[a].name.as_str();
        match self {
            Class::Arms(a, b) => format!("/clearance/{}-{}", name(a), name(b)),
            Class::Obstacles(a) => format!("/clearance/{}-obstacles", name(a)),
            Class::Own(a) => format!("/clearance/{}-self", name(a)),
        }
    }

    /// The report's certified bound for this class, as a floor for the per-sample bounds: the
    /// larger of both arms' arm–arm bounds (each is at most this pair's), or the arm's own.
    fn certified_floor(self, report: &VerifyReport) -> Option<f64> {
        let arm = |a: usize| report.summary.arms.get(a);
        let b = |x: &Option<crate::sim::CertifiedBound>| x.as_ref().map(|b| b.lower_bound_m);
        match self {
            Class::Arms(a, c) => {
                let x = arm(a).and_then(|s| b(&s.certified_arm))?;
                let y = arm(c).and_then(|s| b(&s.certified_arm))?;
                Some(x.max(y))
            }
            Class::Obstacles(a) => arm(a).and_then(|s| b(&s.certified_obstacle)),
            Class::Own(a) => arm(a).and_then(|s| b(&s.certified_self)),
        }
    }
}

/// One class's figures at one sample, encoded at [`McapTrace::finish`] (the required
/// clearance and the certified floor are known only then).
#[derive(Debug, Clone)]
struct Row {
    class: usize,
    ns: u64,
    tick: f64,
    sampled_m: f64,
    certified_m: f64,
    residual_m: f64,
    a: Arc<str>,
    b: Arc<str>,
}

/// A message waiting for [`McapTrace::finish`], in time order.
enum Pending {
    /// Encoded into `McapTrace::encoded[start..end]`.
    Encoded {
        channel: u16,
        ns: u64,
        start: usize,
        end: usize,
    },
    Clearance(Row),
}

/// Channel ids of the trace.
struct Channels {
    scene: u16,
    tf: u16,
    contacts: u16,
    clearance: Vec<u16>,
    joints: Vec<u16>,
}

/// Collects one replay in memory; [`McapTrace::finish`] returns the file's bytes.
pub struct McapTrace<'a> {
    scene: &'a Scene,
    options: TraceOptions,
    writer: mcap::Writer<Cursor<Vec<u8>>>,
    channels: Channels,
    classes: Vec<Class>,
    sequence: u32,
    pending: Vec<Pending>,
    /// The encoded messages of `pending`, one after the other: one growing buffer instead of
    /// an allocation per message, so a trace does not fill the heap the replay allocates from
    /// with thousands of small blocks.
    encoded: Vec<u8>,
    error: Option<McapError>,
    /// When `/tf` was last written (ns), and when the last sample was if its poses were not
    /// (they are in `unwritten_links`).
    last_tf_ns: Option<u64>,
    unwritten_tf: Option<u64>,
    unwritten_links: Vec<Vec<Isometry3<f64>>>,
    /// Messages kept between samples and updated in place (their strings and vectors are
    /// allocated once): the `/tf` message, the `/scene` update with the `nearest` entity
    /// first, and per arm its `/joints` message.
    tf_message: FrameTransforms,
    /// Links per arm that `tf_message`'s frames were made for.
    tf_links: Vec<usize>,
    scene_update: SceneUpdate,
    joints_messages: Vec<messages::ArmJoints>,
    /// Per class, the certified bounds of the pieces ahead of the previous sample.
    ahead: Vec<f64>,
    /// Per class at the current sample (reused): the channel of its smallest sampled
    /// clearance, its smallest planned clearance and certified bound ahead.
    nearest_channel: Vec<Option<usize>>,
    planned_m: Vec<f64>,
    ahead_next: Vec<f64>,
    /// Per monitor channel: its class (index in `classes`), found at its first sample.
    channel_class: Vec<Option<Option<usize>>>,
    /// Indices in `pending` of the last sample's rows.
    last_rows: Vec<usize>,
    /// Collider pairs touching at the previous sample, and contact events so far.
    touching: Vec<(ColliderOwner, ColliderOwner)>,
    contacts: usize,
}

/// Registers `T`'s schema (name, `protobuf`, its `FileDescriptorSet`) and a channel on `topic`.
fn foxglove_channel<T: Encode>(
    writer: &mut mcap::Writer<Cursor<Vec<u8>>>,
    topic: &str,
) -> Result<u16, McapError> {
    let (name, encoding, data) = match T::get_schema() {
        Some(s) => (s.name, s.encoding, s.data.into_owned()),
        None => (String::new(), String::new(), Vec::new()),
    };
    protobuf_channel(writer, &name, &encoding, &data, topic)
}

fn protobuf_channel(
    writer: &mut mcap::Writer<Cursor<Vec<u8>>>,
    name: &str,
    encoding: &str,
    data: &[u8],
    topic: &str,
) -> Result<u16, McapError> {
    let schema = writer
        .add_schema(name, encoding, data)
        .map_err(McapError::Write)?;
    writer
        .add_channel(schema, topic, "protobuf", &BTreeMap::new())
        .map_err(McapError::Write)
}

fn encode<T: Encode<Error = prost::EncodeError>>(
    schema: &'static str,
    message: &T,
) -> Result<Vec<u8>, McapError> {
    let mut data = Vec::with_capacity(message.encoded_len().unwrap_or(0));
    message
        .encode(&mut data)
        .map_err(|source| McapError::Encode { schema, source })?;
    Ok(data)
}

impl<'a> McapTrace<'a> {
    /// Starts a trace: registers every channel and writes the scene entities and, for each of
    /// `cspaces` (scene order; empty for none), its `/cspace/<arm>` cloud at t = 0.
    pub fn new(
        scene: &'a Scene,
        options: TraceOptions,
        cspaces: &[CSpace],
    ) -> Result<McapTrace<'a>, McapError> {
        let write = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(0)
            .chunk_size(Some(CHUNK_SIZE))
            .profile("");
        let mut writer = write
            .create(Cursor::new(Vec::new()))
            .map_err(McapError::Write)?;
        let classes = classes(scene);
        let mut clearance = Vec::new();
        let set = messages::descriptor_set();
        for c in &classes {
            let topic = c.topic(scene);
            clearance.push(protobuf_channel(
                &mut writer,
                messages::CLEARANCE,
                "protobuf",
                &set,
                &topic,
            )?);
        }
        let mut joints = Vec::new();
        for arm in &scene.arms {
            let topic = format!("/joints/{}", arm.name);
            joints.push(protobuf_channel(
                &mut writer,
                messages::ARM_JOINTS,
                "protobuf",
                &set,
                &topic,
            )?);
        }
        let channels = Channels {
            scene: foxglove_channel::<SceneUpdate>(&mut writer, "/scene")?,
            tf: foxglove_channel::<FrameTransforms>(&mut writer, "/tf")?,
            contacts: foxglove_channel::<Log>(&mut writer, "/contacts")?,
            clearance,
            joints,
        };
        let mut trace = McapTrace {
            scene,
            options,
            writer,
            channels,
            ahead: vec![f64::INFINITY; classes.len()],
            nearest_channel: Vec::new(),
            planned_m: Vec::new(),
            ahead_next: Vec::new(),
            channel_class: Vec::new(),
            classes,
            sequence: 0,
            pending: Vec::new(),
            encoded: Vec::new(),
            error: None,
            last_tf_ns: None,
            unwritten_tf: None,
            unwritten_links: Vec::new(),
            tf_message: FrameTransforms::default(),
            tf_links: Vec::new(),
            scene_update: SceneUpdate::default(),
            joints_messages: scene
                .arms
                .iter()
                .map(|arm| messages::ArmJoints {
                    names: arm.robot.joints.iter().map(|j| j.name.clone()).collect(),
                    ..messages::ArmJoints::default()
                })
                .collect(),
            last_rows: Vec::new(),
            touching: Vec::new(),
            contacts: 0,
        };
        trace.write_start(cspaces)?;
        Ok(trace)
    }

    /// The t = 0 records: every link SSV (frame-locked in its link frame) and obstacle as
    /// entities, and the C-space clouds.
    fn write_start(&mut self, cspaces: &[CSpace]) -> Result<(), McapError> {
        let scene = self.scene;
        let mut entities = Vec::new();
        for (a, arm) in scene.arms.iter().enumerate() {
            let color = entities::arm_color(a);
            for shape in &arm.robot.shapes {
                let frame = link_frame(scene, a, shape.link);
                let id = format!("{}/{}", arm.name, shape.name);
                entities.push(entities::ssv_entity(&frame, &id, &shape.ssv, &color, true));
            }
        }
        for o in &scene.obstacles {
            let id = format!("obstacle/{}", o.name);
            let color = entities::obstacle_color();
            entities.push(entities::ssv_entity("world", &id, &o.ssv, &color, false));
        }
        let update = SceneUpdate {
            deletions: Vec::new(),
            entities,
        };
        let data = encode("foxglove.SceneUpdate", &update)?;
        self.write(self.channels.scene, 0, &data)?;
        for cs in cspaces {
            let topic = format!("/cspace/{}", scene.arms[cs.arm].name);
            let id = foxglove_channel::<foxglove::messages::PointCloud>(&mut self.writer, &topic)?;
            let data = encode("foxglove.PointCloud", &entities::cspace_cloud(cs))?;
            self.write(id, 0, &data)?;
        }
        Ok(())
    }

    fn write(&mut self, channel_id: u16, ns: u64, data: &[u8]) -> Result<(), McapError> {
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: ns,
            publish_time: ns,
        };
        self.sequence = self.sequence.wrapping_add(1);
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(McapError::Write)
    }

    /// Encodes `message` into `encoded` and queues it for `channel` at `ns`; the first
    /// encoding error is kept for `finish`.
    fn push<T: prost::Message>(
        &mut self,
        channel: u16,
        ns: u64,
        schema: &'static str,
        message: &T,
    ) {
        let start = self.encoded.len();
        match prost::Message::encode(message, &mut self.encoded) {
            Ok(()) => self.pending.push(Pending::Encoded {
                channel,
                ns,
                start,
                end: self.encoded.len(),
            }),
            Err(source) => {
                self.encoded.truncate(start);
                self.error
                    .get_or_insert(McapError::Encode { schema, source });
            }
        }
    }

    /// Queues `/tf` of `links` at `ns`: parent `world`, child `<arm>/<link>` for every link.
    /// The message is kept and its poses overwritten (its frame names are made once).
    fn push_frame_transforms(&mut self, ns: u64, links: &[Vec<Isometry3<f64>>]) {
        let named = links
            .iter()
            .enumerate()
            .flat_map(|(a, links)| (0..links.len()).map(move |l| (a, l)));
        let transforms = &mut self.tf_message.transforms;
        // The frames follow from the link count per arm (a replay's never changes).
        let same_frames = self.tf_links.len() == links.len()
            && self.tf_links.iter().zip(links).all(|(n, l)| *n == l.len());
        if !same_frames {
            self.tf_links = links.iter().map(Vec::len).collect();
            *transforms = named
                .map(|(a, l)| FrameTransform {
                    parent_frame_id: "world".to_string(),
                    child_frame_id: link_frame(self.scene, a, l),
                    ..FrameTransform::default()
                })
                .collect();
        }
        for (t, iso) in transforms.iter_mut().zip(links.iter().flatten()) {
            t.timestamp = Some(entities::stamp(ns));
            t.translation = Some(entities::vector(&iso.translation.vector));
            t.rotation = Some(entities::quaternion(&iso.rotation));
        }
        let message = std::mem::take(&mut self.tf_message);
        self.push(self.channels.tf, ns, "foxglove.FrameTransforms", &message);
        self.tf_message = message;
    }

    /// Records one judged sample.
    fn record_sample(&mut self, view: &SampleView<'_>) {
        let ns = nanos(view.time_s);
        let period_ns = if self.options.tf_hz.is_finite() && self.options.tf_hz > 0.0 {
            nanos(1.0 / self.options.tf_hz)
        } else {
            0
        };
        if self
            .last_tf_ns
            .is_none_or(|last| ns.saturating_sub(last) >= period_ns)
        {
            self.push_frame_transforms(ns, view.rapier_links);
            self.last_tf_ns = Some(ns);
            self.unwritten_tf = None;
        } else {
            // Copied into the kept buffers (no allocation once they have grown).
            let kept = &mut self.unwritten_links;
            kept.resize_with(view.rapier_links.len(), Vec::new);
            for (kept, links) in kept.iter_mut().zip(view.rapier_links) {
                kept.clone_from(links);
            }
            self.unwritten_tf = Some(ns);
        }
        self.record_markers(ns, view);
        self.record_joints(ns, view);
        self.record_clearances(ns, view);
    }

    /// The `nearest` marker and, for every pair that starts touching, a `contact/<n>` marker
    /// and a `/contacts` log entry (the monitor's contact events: a pair not touching at the
    /// previous sample).
    fn record_markers(&mut self, ns: u64, view: &SampleView<'_>) {
        let scene = self.scene;
        // The kept update: the `nearest` entity first (moved in place), the previous
        // sample's contact markers dropped.
        let mut update = std::mem::take(&mut self.scene_update);
        let nearest = view
            .clearances
            .channels
            .iter()
            .min_by(|x, y| x.distance_m.total_cmp(&y.distance_m));
        let entities = &mut update.entities;
        let kept = entities.first().is_some_and(|e| e.id == "nearest");
        match (nearest, entities.first_mut()) {
            (Some(c), Some(e)) if kept => {
                entities::set_nearest(e, ns, c);
                entities.truncate(1);
            }
            (Some(c), _) => {
                entities.clear();
                entities.push(entities::nearest_entity(ns, c));
            }
            (None, _) => entities.clear(),
        }
        let mut new: Vec<(String, String, &crate::sim::RapierContact)> = view
            .contacts
            .iter()
            .filter(|c| !self.touching.contains(&(c.a, c.b)))
            .map(|c| (owner_name(scene, c.a), owner_name(scene, c.b), c))
            .collect();
        new.sort_by(|x, y| (&x.0, &x.1).cmp(&(&y.0, &y.1)));
        for (a, b, c) in new {
            entities.push(entities::contact_entity(
                ns,
                self.contacts,
                &c.point_in_world,
            ));
            self.contacts += 1;
            let p = c.point_in_world;
            let message = Log {
                timestamp: Some(entities::stamp(ns)),
                level: log::Level::Error as i32,
                message: format!(
                    "contact {a} ↔ {b}: depth {:.3} mm at ({:.4}, {:.4}, {:.4}) m, tick {:.3}",
                    c.depth_m * 1e3,
                    p.x,
                    p.y,
                    p.z,
                    view.tick
                ),
                name: "workcell.contact".to_string(),
                file: String::new(),
                line: 0,
            };
            self.push(self.channels.contacts, ns, "foxglove.Log", &message);
        }
        self.touching = view.contacts.iter().map(|c| (c.a, c.b)).collect();
        if !update.entities.is_empty() {
            self.push(self.channels.scene, ns, "foxglove.SceneUpdate", &update);
        }
        self.scene_update = update;
    }

    /// `/joints/<arm>`: planned and Rapier's joint positions and their difference.
    fn record_joints(&mut self, ns: u64, view: &SampleView<'_>) {
        let none: &[f64] = &[];
        let mut messages = std::mem::take(&mut self.joints_messages);
        for (a, message) in messages.iter_mut().enumerate() {
            let planned = view.planned_q.get(a).map_or(none, Vec::as_slice);
            let simulated = view.simulated_q.get(a).map_or(none, Vec::as_slice);
            message.timestamp = Some(messages::timestamp(ns));
            message.tracking_error_rad.clear();
            let error = simulated.iter().zip(planned).map(|(s, p)| s - p);
            message.tracking_error_rad.extend(error);
            message.planned_rad.clear();
            message.planned_rad.extend_from_slice(planned);
            message.simulated_rad.clear();
            message.simulated_rad.extend_from_slice(simulated);
            self.push(self.channels.joints[a], ns, messages::ARM_JOINTS, message);
        }
        self.joints_messages = messages;
    }

    /// One row per class: its smallest sampled clearance (and pair), the residual against the
    /// planned poses, and the bounds certified on the way to this sample.
    fn record_clearances(&mut self, ns: u64, view: &SampleView<'_>) {
        let n = self.classes.len();
        let channels = &view.clearances.channels;
        let (nearest, planned, ahead) = (
            &mut self.nearest_channel,
            &mut self.planned_m,
            &mut self.ahead_next,
        );
        nearest.clear();
        nearest.resize(n, None);
        planned.clear();
        planned.resize(n, f64::INFINITY);
        ahead.clear();
        ahead.resize(n, f64::INFINITY);
        self.channel_class.resize(channels.len(), None);
        for (i, c) in channels.iter().enumerate() {
            // A channel's class never changes during a replay.
            let class = *self.channel_class[i]
                .get_or_insert_with(|| self.classes.iter().position(|x| *x == Class::of(c)));
            let Some(k) = class else {
                continue;
            };
            if nearest[k].is_none_or(|m| c.distance_m < channels[m].distance_m) {
                nearest[k] = Some(i);
            }
            if let Some(p) = view.planned_clearances.channels.get(i) {
                planned[k] = planned[k].min(p.distance_m);
            }
            if let Some(b) = view.certified_ahead_m.get(i) {
                ahead[k] = ahead[k].min(*b);
            }
        }
        self.last_rows.clear();
        for k in 0..n {
            let Some(c) = self.nearest_channel[k].map(|i| &channels[i]) else {
                continue;
            };
            self.last_rows.push(self.pending.len());
            self.pending.push(Pending::Clearance(Row {
                class: k,
                ns,
                tick: view.tick,
                sampled_m: c.distance_m,
                certified_m: self.ahead[k],
                residual_m: c.distance_m - self.planned_m[k],
                a: c.a.clone(),
                b: c.b.clone(),
            }));
        }
        std::mem::swap(&mut self.ahead, &mut self.ahead_next);
    }

    /// Writes every pending message in time order, the metadata record and the summary;
    /// returns the file's bytes. `scene_sha256` and `plan_sha256` (of the exact plan bytes
    /// replayed) pair the trace with its scene and plan.
    pub fn finish(
        mut self,
        report: &VerifyReport,
        scene_sha256: &str,
        plan_sha256: &str,
    ) -> Result<Vec<u8>, McapError> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        // The last sample also ends the piece without motion certified at it.
        for &i in &self.last_rows {
            if let Pending::Clearance(row) = &mut self.pending[i] {
                row.certified_m = row.certified_m.min(self.ahead[row.class]);
            }
        }
        if let Some(ns) = self.unwritten_tf.take() {
            let links = std::mem::take(&mut self.unwritten_links);
            self.push_frame_transforms(ns, &links);
            if let Some(e) = self.error.take() {
                return Err(e);
            }
        }
        let floors: Vec<Option<f64>> = self
            .classes
            .iter()
            .map(|c| c.certified_floor(report))
            .collect();
        let encoded = std::mem::take(&mut self.encoded);
        for p in std::mem::take(&mut self.pending) {
            match p {
                Pending::Encoded {
                    channel,
                    ns,
                    start,
                    end,
                } => self.write(channel, ns, &encoded[start..end])?,
                Pending::Clearance(row) => {
                    let data = clearance_message(&row, floors[row.class], report).encode_to_vec();
                    self.write(self.channels.clearance[row.class], row.ns, &data)?;
                }
            }
        }
        let metadata = self.metadata(report, scene_sha256, plan_sha256);
        self.writer
            .write_metadata(&mcap::records::Metadata {
                name: "workcell".to_string(),
                metadata,
            })
            .map_err(McapError::Write)?;
        self.writer.finish().map_err(McapError::Write)?;
        Ok(self.writer.into_inner().into_inner())
    }

    /// The `workcell` metadata record: verdict, inputs, tool, command line, and the figures
    /// the report judges by.
    fn metadata(
        &self,
        report: &VerifyReport,
        scene_sha256: &str,
        plan_sha256: &str,
    ) -> BTreeMap<String, String> {
        let mut metadata = BTreeMap::new();
        let verdict = if report.passed() { "pass" } else { "fail" };
        for (k, v) in [
            ("verdict", verdict.to_string()),
            ("scene", self.scene.name.clone()),
            ("scene_sha256", scene_sha256.to_string()),
            ("plan_sha256", plan_sha256.to_string()),
            ("tool_version", env!("CARGO_PKG_VERSION").to_string()),
            ("command_line", self.options.command_line.clone()),
            ("tf_hz", self.options.tf_hz.to_string()),
            ("mode", report.mode.as_str().to_string()),
            ("dt_s", report.dt_s.to_string()),
            ("physics_steps", report.physics_steps.to_string()),
            ("passed", report.passed().to_string()),
            ("contacts", report.summary.contacts.len().to_string()),
        ] {
            metadata.insert(k.to_string(), v);
        }
        certified_metadata(report, &mut metadata);
        metadata
    }
}

/// The `workcell.Clearance` of `row`: its certified bound raised to the class's `floor` from
/// the report (still a lower bound: the refinement at the end of the replay proved at least the
/// floor everywhere on the class), NaN where no piece ended at this sample.
fn clearance_message(row: &Row, floor: Option<f64>, report: &VerifyReport) -> messages::Clearance {
    let certified = if row.certified_m.is_finite() {
        floor.map_or(row.certified_m, |f| row.certified_m.max(f))
    } else {
        f64::NAN
    };
    messages::Clearance {
        timestamp: Some(messages::timestamp(row.ns)),
        tick: row.tick,
        sampled_m: row.sampled_m,
        certified_lower_bound_m: certified,
        required_m: report.required_clearance_m,
        residual_m: row.residual_m,
        a: row.a.to_string(),
        b: row.b.to_string(),
    }
}

/// The scene's clearance classes in topic order: arm pairs (scene order), then per arm its
/// obstacles (when the scene has any) and itself (when its robot has self pairs) — the
/// monitor's channels grouped by arm and class.
fn classes(scene: &Scene) -> Vec<Class> {
    let n = scene.arms.len();
    let mut out = Vec::new();
    for a in 0..n {
        for b in a + 1..n {
            out.push(Class::Arms(a, b));
        }
    }
    for a in 0..n {
        if !scene.obstacles.is_empty() {
            out.push(Class::Obstacles(a));
        }
        if !scene.arms[a].robot.self_collision_pairs().is_empty() {
            out.push(Class::Own(a));
        }
    }
    out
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
mod tests;
