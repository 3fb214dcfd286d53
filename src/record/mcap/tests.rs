//! Unit tests of the trace: hand-made samples through the observer interface, read back with
//! the `mcap` crate's reader and decoded with `prost` into the foxglove and workcell types.

use std::collections::BTreeMap;

use foxglove::messages::{FrameTransforms, Log, SceneUpdate};
use nalgebra::{Isometry3, Point3};
use prost::Message as _;

use super::messages::{ArmJoints, Clearance};
use super::*;
use crate::record::fixtures;
use crate::sim::{RapierContact, StepClearances};

/// Messages by topic: (log time, data), with log time = publish time checked.
fn by_topic(bytes: &[u8]) -> BTreeMap<String, Vec<(u64, Vec<u8>)>> {
    let mut out: BTreeMap<String, Vec<(u64, Vec<u8>)>> = BTreeMap::new();
    for m in mcap::MessageStream::new(bytes).expect("parses") {
        let m = m.expect("reads");
        assert_eq!(m.log_time, m.publish_time);
        out.entry(m.channel.topic.clone())
            .or_default()
            .push((m.log_time, m.data.to_vec()));
    }
    out
}

/// The fixture report with a second arm `R2` (same figures), as the paper scene has two.
fn two_arm_report() -> VerifyReport {
    let mut r = fixtures::pass_report();
    let mut r2 = r.summary.arms[0].clone();
    r2.name = "R2".into();
    r.summary.arms.push(r2);
    r
}

/// Five hand-made samples at 0, 10, 20, 50 and 60 ms through the observer interface, with
/// `--tf-hz 30`: `/tf` at 0 and 50 ms (at least 33.3 ms apart) and at the last sample; each
/// clearance row carries the bounds certified on the way to it (NaN where none; the last row
/// also its own piece), raised to the report's 25 mm floor; the pair touching at 10–20 ms and
/// again at 60 ms gives two contact events, `contact/0` and `contact/1`, each logged.
#[test]
fn hand_made_samples_read_back_with_decimated_frames_and_attributed_bounds() {
    let scene = fixtures::scene();
    let links: Vec<Vec<Isometry3<f64>>> = scene
        .arms
        .iter()
        .map(|a| vec![Isometry3::identity(); a.robot.links.len()])
        .collect();
    let planned_q: Vec<Vec<f64>> = scene
        .arms
        .iter()
        .map(|a| vec![0.5; a.robot.dof()])
        .collect();
    let simulated_q: Vec<Vec<f64>> = scene
        .arms
        .iter()
        .map(|a| vec![0.75; a.robot.dof()])
        .collect();
    let contact = RapierContact {
        a: ColliderOwner::Arm { arm: 0, shape: 0 },
        b: ColliderOwner::Obstacle { index: 0 },
        depth_m: 0.001,
        point_in_world: Point3::new(0.5, 0.0, 1.0),
    };
    let options = TraceOptions {
        tf_hz: 30.0,
        command_line: "workcell verify s.toml".into(),
    };
    let mut trace = McapTrace::new(&scene, options, &[]).expect("starts");
    let times = [0.0, 0.01, 0.02, 0.05, 0.06];
    let distances = [0.05, 0.04, 0.03, 0.035, 0.045];
    let ahead = [0.03, 0.02, f64::INFINITY, 0.026, 0.04];
    let touching = [false, true, true, false, true];
    for i in 0..5 {
        let clearances = StepClearances {
            channels: vec![fixtures::timed(times[i], distances[i]).clearance],
        };
        let planned = StepClearances {
            channels: vec![fixtures::timed(times[i], distances[i] - 0.001).clearance],
        };
        let contacts = if touching[i] { vec![contact] } else { vec![] };
        let observer: &mut dyn ReplayObserver = &mut trace;
        observer.sample(&SampleView {
            time_s: times[i],
            tick: 10.0 * times[i],
            rapier_links: &links,
            clearances: &clearances,
            contacts: &contacts,
            planned_clearances: &planned,
            planned_q: &planned_q,
            simulated_q: &simulated_q,
            certified_ahead_m: &ahead[i..=i],
        });
    }
    let bytes = trace
        .finish(&two_arm_report(), "ss", "pp")
        .expect("finishes");
    let topics = by_topic(&bytes);
    let ms = |v: &[(u64, Vec<u8>)]| v.iter().map(|(t, _)| t / 1_000_000).collect::<Vec<_>>();

    assert_eq!(ms(&topics["/tf"]), [0, 50, 60]);
    let tf = FrameTransforms::decode(&topics["/tf"][0].1[..]).expect("tf");
    let frames: usize = scene.arms.iter().map(|a| a.robot.links.len()).sum();
    assert_eq!(tf.transforms.len(), frames);

    let rows: Vec<Clearance> = topics["/clearance/R1-R2"]
        .iter()
        .map(|(_, d)| Clearance::decode(&d[..]).expect("clearance"))
        .collect();
    assert_eq!(ms(&topics["/clearance/R1-R2"]), [0, 10, 20, 50, 60]);
    let certified: Vec<String> = rows
        .iter()
        .map(|r| format!("{:.3}", r.certified_lower_bound_m))
        .collect();
    assert_eq!(certified, ["NaN", "0.030", "0.025", "NaN", "0.026"]);
    for (r, d) in rows.iter().zip(distances) {
        assert_eq!(r.sampled_m, d);
        assert!((r.residual_m - 0.001).abs() < 1e-12);
        assert_eq!(
            (r.required_m, r.a.as_str(), r.b.as_str()),
            (0.02, "R1/tool", "R2/upper")
        );
    }
    // No channel of the other classes was handed in: their topics carry nothing.
    assert!(!topics.contains_key("/clearance/R1-obstacles"));

    let logs: Vec<Log> = topics["/contacts"]
        .iter()
        .map(|(_, d)| Log::decode(&d[..]).expect("log"))
        .collect();
    assert_eq!(ms(&topics["/contacts"]), [10, 60]);
    let arm = &scene.arms[0];
    let pair = format!(
        "{}/{} ↔ {}",
        arm.name, arm.robot.shapes[0].name, scene.obstacles[0].name
    );
    for l in &logs {
        assert_eq!(
            (l.level, l.name.as_str(), l.line),
            (4, "workcell.contact", 0)
        );
        assert!(
            l.message.contains(&pair) && l.message.contains("depth 1.000 mm"),
            "{}",
            l.message
        );
    }
    let updates: Vec<SceneUpdate> = topics["/scene"]
        .iter()
        .map(|(_, d)| SceneUpdate::decode(&d[..]).expect("scene"))
        .collect();
    assert_eq!(
        updates.len(),
        6,
        "the t = 0 scene and one update per sample"
    );
    let ids = |u: &SceneUpdate| u.entities.iter().map(|e| e.id.clone()).collect::<Vec<_>>();
    assert_eq!(ids(&updates[2]), ["nearest", "contact/0"]);
    assert_eq!(ids(&updates[3]), ["nearest"]);
    assert_eq!(ids(&updates[5]), ["nearest", "contact/1"]);
    let label = &updates[1].entities[0].texts[0].text;
    assert_eq!(label, "R1/tool ↔ R2/upper 50.0 mm");

    let joints = ArmJoints::decode(&topics["/joints/R1"][0].1[..]).expect("joints");
    assert_eq!(joints.names.len(), arm.robot.dof());
    assert!(joints.tracking_error_rad.iter().all(|e| *e == 0.25));

    let summary = mcap::Summary::read(&bytes)
        .expect("reads")
        .expect("summary");
    let meta = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).expect("metadata");
    assert_eq!(meta.name, "workcell");
    for (k, v) in [
        ("verdict", "pass"),
        ("scene_sha256", "ss"),
        ("plan_sha256", "pp"),
        ("command_line", "workcell verify s.toml"),
        ("certified_min_m", "0.025"),
        ("R1.arm.sampled_min_m", "0.03"),
        ("R1.self.certified_min_m", "none"),
    ] {
        assert_eq!(meta.metadata.get(k).map(String::as_str), Some(v), "{k}");
    }
    for chunk in &summary.chunk_indexes {
        assert_eq!(chunk.compression, "zstd");
    }
}

/// Same samples, same bytes: no wall clock, no thread-dependent compression.
#[test]
fn the_same_samples_give_the_same_bytes() {
    let scene = fixtures::scene();
    let write = || {
        let links: Vec<Vec<Isometry3<f64>>> = scene
            .arms
            .iter()
            .map(|a| vec![Isometry3::identity(); a.robot.links.len()])
            .collect();
        let q: Vec<Vec<f64>> = scene
            .arms
            .iter()
            .map(|a| vec![0.0; a.robot.dof()])
            .collect();
        let mut trace = McapTrace::new(&scene, TraceOptions::default(), &[]).expect("starts");
        for i in 0..2000 {
            let t = f64::from(i) / 240.0;
            let c = StepClearances {
                channels: vec![fixtures::timed(t, 0.03 + 1e-6 * f64::from(i)).clearance],
            };
            trace.sample(&SampleView {
                time_s: t,
                tick: 10.0 * t,
                rapier_links: &links,
                clearances: &c,
                contacts: &[],
                planned_clearances: &c,
                planned_q: &q,
                simulated_q: &q,
                certified_ahead_m: &[0.025],
            });
        }
        trace.finish(&two_arm_report(), "s", "p").expect("finishes")
    };
    let (a, b) = (write(), write());
    assert!(a.len() > 10_000);
    assert!(a == b, "two traces of the same samples differ");
}
