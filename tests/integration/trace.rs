//! The Foxglove trace of the shipped scene's golden plan against the trace contract: protobuf
//! schemas with their descriptor sets, the topics, frame ids that resolve to `/tf` frames,
//! time stamps equal to log times, clearance minima equal to the report's, the `workcell`
//! metadata, byte-identical reruns, and the shipped layout `foxglove/workcell.json` naming only
//! topics of this trace. Decoded with `prost` into Foxglove's types and ours; the lead's
//! read-back test decodes the same file with the embedded descriptors only.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::sync::OnceLock;

use foxglove::messages::{FrameTransforms, PointCloud, SceneUpdate};
use prost::Message as _;
use workcell::record::mcap::messages::{ArmJoints, Clearance};

use crate::cli::{repo, scratch_file, workcell};

struct Trace {
    bytes: Vec<u8>,
    report: serde_json::Value,
    /// A second run with `--tf-hz 0`.
    every_tf: Vec<u8>,
}

/// `verify` of the golden plan with `--mcap-cspace` and a report; once more with `--tf-hz 0`.
fn trace() -> &'static Trace {
    static TRACE: OnceLock<Trace> = OnceLock::new();
    TRACE.get_or_init(|| {
        let dir = scratch_file("trace", "x", "")
            .parent()
            .unwrap()
            .to_path_buf();
        let run = |name: &str, extra: &[&str]| -> (Vec<u8>, PathBuf) {
            let (mcap, report) = (
                dir.join(format!("{name}.mcap")),
                dir.join(format!("{name}.json")),
            );
            let mut args = vec![
                "verify",
                "scenes/paper_workcell.toml",
                "--plan",
                "tests/golden/paper_workcell.plan.json",
                "--mcap",
                mcap.to_str().unwrap(),
                "--report",
                report.to_str().unwrap(),
                "--mcap-cspace",
                "--quiet",
            ];
            args.extend_from_slice(extra);
            let out = workcell(&args);
            assert_eq!(out.code, 0, "{}\n{}", out.stdout, out.stderr);
            (std::fs::read(&mcap).unwrap(), report)
        };
        let (bytes, report) = run("t", &[]);
        let report = serde_json::from_slice(&std::fs::read(report).unwrap()).unwrap();
        let (every_tf, _) = run("all", &["--tf-hz", "0"]);
        Trace {
            bytes,
            report,
            every_tf,
        }
    })
}

struct Message {
    topic: String,
    schema: String,
    log_time: u64,
    data: Vec<u8>,
}

fn messages(bytes: &[u8]) -> Vec<Message> {
    mcap::MessageStream::new(bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            assert_eq!(m.log_time, m.publish_time, "{}", m.channel.topic);
            assert_eq!(
                m.channel.message_encoding, "protobuf",
                "{}",
                m.channel.topic
            );
            let schema = m
                .channel
                .schema
                .as_ref()
                .expect("every channel has a schema");
            assert_eq!(schema.encoding, "protobuf", "{}", schema.name);
            Message {
                topic: m.channel.topic.clone(),
                schema: schema.name.clone(),
                log_time: m.log_time,
                data: m.data.to_vec(),
            }
        })
        .collect()
}

fn ns(t: &Option<foxglove::messages::Timestamp>) -> u64 {
    let t = t.as_ref().expect("timestamp set");
    u64::from(t.sec()) * 1_000_000_000 + u64::from(t.nsec())
}

fn pns(t: &Option<prost_types::Timestamp>) -> u64 {
    let t = t.as_ref().expect("timestamp set");
    t.seconds as u64 * 1_000_000_000 + t.nanos as u64
}

const TOPICS: [&str; 12] = [
    "/clearance/R1-R2",
    "/clearance/R1-obstacles",
    "/clearance/R1-self",
    "/clearance/R2-obstacles",
    "/clearance/R2-self",
    "/contacts",
    "/cspace/R1",
    "/cspace/R2",
    "/joints/R1",
    "/joints/R2",
    "/scene",
    "/tf",
];

/// Every schema's data is a `FileDescriptorSet` that declares the schema's message and holds
/// every file any of its files depends on.
#[test]
fn schemas_are_protobuf_descriptor_sets_with_their_dependencies() {
    let t = trace();
    let summary = mcap::Summary::read(&t.bytes).unwrap().expect("a summary");
    assert!(!summary.schemas.is_empty());
    for schema in summary.schemas.values() {
        assert_eq!(schema.encoding, "protobuf");
        let set =
            prost_types::FileDescriptorSet::decode(&schema.data[..]).expect("a descriptor set");
        let files: BTreeSet<&str> = set
            .file
            .iter()
            .map(prost_types::FileDescriptorProto::name)
            .collect();
        for f in &set.file {
            for d in &f.dependency {
                assert!(files.contains(d.as_str()), "{}: {d} missing", schema.name);
            }
        }
        let declared = set.file.iter().any(|f| {
            f.message_type
                .iter()
                .any(|m| format!("{}.{}", f.package(), m.name()) == schema.name)
        });
        assert!(declared, "{} is not declared in its set", schema.name);
    }
    let topics: BTreeSet<&str> = summary
        .channels
        .values()
        .map(|c| c.topic.as_str())
        .collect();
    assert_eq!(topics, TOPICS.into_iter().collect());
}

/// The scene at t = 0 (every link shape frame-locked in its link frame, every obstacle in
/// `world`), one `nearest` marker per sample, and every frame id on any channel is `world` or a
/// child frame of `/tf`; `/tf` at 30 Hz (first and last sample included) and at every sample
/// with `--tf-hz 0`.
#[test]
fn scene_entities_and_frames_resolve() {
    let t = trace();
    let samples = t.report["samples"].as_u64().unwrap() as usize;
    let scene = workcell::scene::Scene::load(&repo("scenes/paper_workcell.toml")).unwrap();
    let msgs = messages(&t.bytes);
    let mut frames_used = BTreeSet::new();
    let mut children = BTreeSet::new();
    let mut tf_times = Vec::new();
    let mut nearest = 0;
    let mut first = None;
    for m in &msgs {
        match m.topic.as_str() {
            "/scene" => {
                let u = SceneUpdate::decode(&m.data[..]).unwrap();
                for e in &u.entities {
                    assert_eq!(ns(&e.timestamp), m.log_time);
                    frames_used.insert(e.frame_id.clone());
                    nearest += usize::from(e.id == "nearest");
                }
                first.get_or_insert((m.log_time, u));
            }
            "/tf" => {
                let f = FrameTransforms::decode(&m.data[..]).unwrap();
                for x in &f.transforms {
                    assert_eq!(x.parent_frame_id, "world");
                    assert_eq!(ns(&x.timestamp), m.log_time);
                    children.insert(x.child_frame_id.clone());
                }
                tf_times.push(m.log_time);
            }
            "/cspace/R1" | "/cspace/R2" => {
                let c = PointCloud::decode(&m.data[..]).unwrap();
                assert_eq!((m.log_time, c.point_stride, c.fields.len()), (0, 12, 3));
                assert!(c.data.len() > 12_000, "{}", c.data.len());
                frames_used.insert(c.frame_id.clone());
            }
            _ => {}
        }
    }
    let (t0, first) = first.unwrap();
    assert_eq!(t0, 0);
    let mut want = BTreeSet::new();
    for arm in &scene.arms {
        for s in &arm.robot.shapes {
            want.insert(format!("{}/{}", arm.name, s.name));
        }
    }
    for o in &scene.obstacles {
        want.insert(format!("obstacle/{}", o.name));
    }
    let got: BTreeSet<String> = first.entities.iter().map(|e| e.id.clone()).collect();
    assert_eq!(got, want);
    for e in &first.entities {
        assert_eq!(e.frame_locked, e.frame_id != "world", "{}", e.id);
        let l = e.lifetime.as_ref().unwrap();
        assert_eq!((l.sec(), l.nsec()), (0, 0));
    }
    assert_eq!(nearest, samples);
    let links: usize = scene.arms.iter().map(|a| a.robot.links.len()).sum();
    assert_eq!(children.len(), links);
    for f in &frames_used {
        assert!(f == "world" || children.contains(f), "frame {f} not on /tf");
    }
    // 30 Hz: consecutive frames at least 1/30 s apart except the last; about 30 per second.
    let duration_ns = (t.report["duration_s"].as_f64().unwrap() * 1e9).round() as u64;
    assert_eq!(tf_times[0], 0);
    assert_eq!(*tf_times.last().unwrap(), duration_ns, "the last sample");
    for w in tf_times[..tf_times.len() - 1].windows(2) {
        assert!(w[1] - w[0] >= 33_333_333, "{w:?}");
    }
    let expected = duration_ns as f64 / 1e9 * 30.0;
    assert!(
        (tf_times.len() as f64 - expected).abs() <= 3.0,
        "{} vs {expected}",
        tf_times.len()
    );
    let every = messages(&t.every_tf)
        .iter()
        .filter(|m| m.topic == "/tf")
        .count();
    assert_eq!(every, samples);
}

/// The minima of the clearance series are the report's: overall, certified, and per arm and
/// class; `required_m` is the report's; the joint messages carry every joint.
#[test]
fn clearance_series_minima_equal_the_report() {
    let t = trace();
    check_minima(&t.bytes, &t.report);
}

/// As above for a failing replay: the paper's `replan` plan (the v1 golden plan, kept as
/// `tests/fixtures/paper_workcell.v1.plan.json`) against a required 23.5 mm, above its sampled
/// minimum of 23.44 mm, so the certificate stops at the first sample below it; the series still
/// reproduce the report's (partial) certified minima exactly.
#[test]
fn clearance_series_of_a_failing_replay_equal_its_report() {
    let dir = scratch_file("trace_fail", "x", "")
        .parent()
        .unwrap()
        .to_path_buf();
    let (mcap, report) = (dir.join("f.mcap"), dir.join("f.json"));
    let out = workcell(&[
        "verify",
        "scenes/paper_workcell.toml",
        "--plan",
        "tests/fixtures/paper_workcell.v1.plan.json",
        "--min-clearance-mm",
        "23.5",
        "--mcap",
        mcap.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(out.code, 4, "{}\n{}", out.stdout, out.stderr);
    assert!(out.stdout.contains("FAIL"), "{}", out.stdout);
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(report).unwrap()).unwrap();
    let bytes = std::fs::read(mcap).unwrap();
    check_minima(&bytes, &r);
    let nan_rows = messages(&bytes)
        .iter()
        .filter(|m| m.topic.starts_with("/clearance/"))
        .filter(|m| {
            Clearance::decode(&m.data[..])
                .unwrap()
                .certified_lower_bound_m
                .is_nan()
        })
        .count();
    assert!(
        nan_rows > 100,
        "the certificate stops at the failure: {nan_rows} rows without"
    );
}

fn check_minima(bytes: &[u8], r: &serde_json::Value) {
    let samples = r["samples"].as_u64().unwrap() as usize;
    let mut sampled: BTreeMap<String, f64> = BTreeMap::new();
    let mut certified: BTreeMap<String, f64> = BTreeMap::new();
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for m in messages(bytes) {
        if let Some(class) = m.topic.strip_prefix("/clearance/") {
            assert_eq!(m.schema, "workcell.Clearance");
            let c = Clearance::decode(&m.data[..]).unwrap();
            assert_eq!(pns(&c.timestamp), m.log_time);
            assert_eq!(c.required_m, r["required_clearance_m"].as_f64().unwrap());
            assert!(c.residual_m.abs() < 1e-5, "{}", c.residual_m);
            assert!(!c.a.is_empty() && !c.b.is_empty());
            let s = sampled.entry(class.to_string()).or_insert(f64::INFINITY);
            *s = s.min(c.sampled_m);
            if c.certified_lower_bound_m.is_finite() {
                assert!(c.certified_lower_bound_m <= c.sampled_m + 1e-12);
                let x = certified.entry(class.to_string()).or_insert(f64::INFINITY);
                *x = x.min(c.certified_lower_bound_m);
            }
            *counts.entry(class.to_string()).or_default() += 1;
        }
        if let Some(arm) = m.topic.strip_prefix("/joints/") {
            let j = ArmJoints::decode(&m.data[..]).unwrap();
            assert_eq!(pns(&j.timestamp), m.log_time);
            assert_eq!(j.names.len(), 6, "{arm}");
            assert_eq!(j.planned_rad.len(), 6);
            for ((p, s), e) in j
                .planned_rad
                .iter()
                .zip(&j.simulated_rad)
                .zip(&j.tracking_error_rad)
            {
                assert_eq!(*e, s - p);
            }
        }
    }
    assert!(counts.values().all(|n| *n == samples), "{counts:?}");
    let min = |m: &BTreeMap<String, f64>| m.values().copied().fold(f64::INFINITY, f64::min);
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    let meta = mcap::read::metadata(bytes, &summary.metadata_indexes[0])
        .unwrap()
        .metadata;
    let exact = |k: &str| meta[k].parse::<f64>().unwrap();
    assert_eq!(min(&sampled), exact("sampled_min_m"));
    assert_eq!(min(&certified), exact("certified_min_m"));
    // serde_json (without `float_roundtrip`) may read the report's shortest round-trip
    // decimals one unit in the last place off: equal up to that.
    let same = |x: f64, y: f64, what: &str| {
        assert!(
            (x - y).abs() <= 4.0 * f64::EPSILON * y.abs(),
            "{what}: {x} vs {y}"
        );
    };
    same(
        min(&sampled),
        r["min_clearance"]["distance_m"].as_f64().unwrap(),
        "sampled",
    );
    same(
        min(&certified),
        r["certified_min"]["lower_bound_m"].as_f64().unwrap(),
        "certified",
    );
    // Per arm and class: the arm–arm class of an arm is every pair topic that names it.
    let arms: Vec<String> = r["arms"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["name"].as_str().unwrap().to_string())
        .collect();
    for (i, arm) in arms.iter().enumerate() {
        let a = &r["arms"][i];
        let pairs: Vec<String> = arms
            .iter()
            .enumerate()
            .filter(|(k, _)| *k != i)
            .map(|(k, other)| {
                let (x, y) = if k < i { (other, arm) } else { (arm, other) };
                format!("{x}-{y}")
            })
            .collect();
        for (key, cert, classes) in [
            ("min_arm", "certified_arm", pairs),
            (
                "min_obstacle",
                "certified_obstacle",
                vec![format!("{arm}-obstacles")],
            ),
            ("min_self", "certified_self", vec![format!("{arm}-self")]),
        ] {
            let lowest = |m: &BTreeMap<String, f64>| {
                classes.iter().map(|c| m[c]).fold(f64::INFINITY, f64::min)
            };
            same(
                lowest(&sampled),
                a[key]["distance_m"].as_f64().unwrap(),
                key,
            );
            same(
                lowest(&certified),
                a[cert]["lower_bound_m"].as_f64().unwrap(),
                cert,
            );
            // Exactly the monitor's figures (Rust's exact parse of their `to_string`).
            let per_arm = |k: &str| {
                meta[&format!("{arm}.{}.{k}", &key[4..])]
                    .parse::<f64>()
                    .unwrap()
            };
            assert_eq!(lowest(&sampled), per_arm("sampled_min_m"), "{arm} {key}");
            assert_eq!(
                lowest(&certified),
                per_arm("certified_min_m"),
                "{arm} {cert}"
            );
        }
    }
}

/// The metadata record and the contacts channel of a contact-free run (schema, no messages);
/// two runs give the same bytes.
#[test]
fn metadata_contacts_and_determinism() {
    let t = trace();
    let summary = mcap::Summary::read(&t.bytes).unwrap().unwrap();
    assert_eq!(summary.metadata_indexes.len(), 1);
    let meta = mcap::read::metadata(&t.bytes, &summary.metadata_indexes[0]).unwrap();
    assert_eq!(meta.name, "workcell");
    let m = &meta.metadata;
    assert_eq!(m["verdict"], "pass");
    assert_eq!(m["scene"], "paper_workcell");
    assert_eq!(
        m["plan_sha256"],
        t.report["plan"]["sha256"].as_str().unwrap()
    );
    assert_eq!(m["scene_sha256"].len(), 64);
    assert_eq!(m["tool_version"], env!("CARGO_PKG_VERSION"));
    assert!(
        m["command_line"].contains("verify scenes/paper_workcell.toml --plan"),
        "{}",
        m["command_line"]
    );
    assert!(
        m["command_line"].contains("--mcap-cspace --quiet"),
        "{}",
        m["command_line"]
    );
    let contacts = summary
        .channels
        .values()
        .find(|c| c.topic == "/contacts")
        .unwrap();
    assert_eq!(contacts.schema.as_ref().unwrap().name, "foxglove.Log");
    assert!(messages(&t.bytes).iter().all(|m| m.topic != "/contacts"));
    // Same command line again (the same file name, since it is in the metadata).
    let dir = scratch_file("trace_again", "x", "")
        .parent()
        .unwrap()
        .to_path_buf();
    let again = |n: &str| {
        let p = dir.join(n);
        let out = workcell(&[
            "verify",
            "scenes/paper_workcell.toml",
            "--plan",
            "tests/golden/paper_workcell.plan.json",
            "--mcap",
            p.to_str().unwrap(),
            "--quiet",
        ]);
        assert_eq!(out.code, 0, "{}", out.stderr);
        let bytes = std::fs::read(&p).unwrap();
        std::fs::remove_file(&p).unwrap();
        bytes
    };
    assert_eq!(again("same.mcap"), again("same.mcap"));
}

/// The shipped layout: the JSON Foxglove imports, with a 3D panel following `world`, plots,
/// a log panel on `/contacts`, and every topic it names a topic of the paper scene's trace.
#[test]
fn the_layout_names_only_topics_of_the_paper_trace() {
    let text = std::fs::read_to_string(repo("foxglove/workcell.json")).unwrap();
    let layout: serde_json::Value = serde_json::from_str(&text).unwrap();
    for key in ["configById", "layout", "globalVariables", "userNodes"] {
        assert!(layout.get(key).is_some(), "{key}");
    }
    let panels = layout["configById"].as_object().unwrap();
    let kind = |k: &str| {
        panels
            .keys()
            .filter(|id| id.starts_with(&format!("{k}!")))
            .count()
    };
    assert_eq!(kind("3D"), 1);
    assert_eq!(kind("Plot"), 2);
    assert_eq!(kind("RosOut"), 1);
    let mut named = BTreeSet::new();
    for (id, config) in panels {
        if id.starts_with("3D!") {
            assert_eq!(config["followTf"], "world");
            named.extend(config["topics"].as_object().unwrap().keys().cloned());
        } else if id.starts_with("Plot!") {
            for p in config["paths"].as_array().unwrap() {
                let value = p["value"].as_str().unwrap();
                named.insert(value.split('.').next().unwrap().to_string());
            }
        } else if id.starts_with("RosOut!") {
            assert_eq!(config["topicToRender"], "/contacts");
            named.insert("/contacts".to_string());
        }
    }
    // Every panel in the tree is configured, and every configured panel is in the tree.
    fn leaves(v: &serde_json::Value, out: &mut BTreeSet<String>) {
        match v {
            serde_json::Value::String(s) => {
                out.insert(s.clone());
            }
            serde_json::Value::Object(o) => {
                leaves(&o["first"], out);
                leaves(&o["second"], out);
            }
            _ => panic!("not a layout node: {v}"),
        }
    }
    let mut tree = BTreeSet::new();
    leaves(&layout["layout"], &mut tree);
    assert_eq!(tree, panels.keys().cloned().collect());
    let topics: BTreeSet<String> = messages(&trace().bytes)
        .into_iter()
        .map(|m| m.topic)
        .collect();
    let mut in_trace = topics;
    in_trace.insert("/contacts".to_string()); // a schema without messages in a passing run
    for t in &named {
        assert!(
            in_trace.contains(t),
            "the layout names {t}, not a topic of the trace"
        );
    }
    for class in [
        "R1-R2",
        "R1-obstacles",
        "R2-obstacles",
        "R1-self",
        "R2-self",
    ] {
        for field in ["sampled_m", "certified_lower_bound_m"] {
            assert!(
                text.contains(&format!("\"/clearance/{class}.{field}\"")),
                "{class}.{field}"
            );
        }
    }
    assert!(text.contains("\"/clearance/R1-R2.required_m\""));
}

/// The `/cspace/<arm>` clouds against the planner's own C-space export (`plan --cspace-out`, PLY
/// of every free node's TCP), thinned here independently onto the 20 mm grid: the same voxels
/// (up to the few TCPs whose f32 export falls across a voxel face), each point a voxel centre.
#[test]
fn cspace_clouds_are_the_free_tcps_on_a_20_mm_grid() {
    let dir = scratch_file("trace_cspace", "x", "")
        .parent()
        .unwrap()
        .to_path_buf();
    let out = workcell(&[
        "plan",
        "--quiet",
        "--out",
        dir.join("p.json").to_str().unwrap(),
        "--cspace-out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    let voxel = |x: f32| (f64::from(x) / 0.02).floor() as i64;
    for m in messages(&trace().bytes) {
        let Some(arm) = m.topic.strip_prefix("/cspace/") else {
            continue;
        };
        let ply = std::fs::read(dir.join(format!("{arm}.ply"))).unwrap();
        let end = b"end_header\n";
        let at = ply.windows(end.len()).position(|w| w == end).unwrap() + end.len();
        let header = String::from_utf8_lossy(&ply[..at]);
        let props = header.lines().filter(|l| l.starts_with("property")).count();
        let f = |b: &[u8], i: usize| f32::from_le_bytes(b[i..i + 4].try_into().unwrap());
        let want: BTreeSet<[i64; 3]> = ply[at..]
            .chunks_exact(4 * props)
            .map(|v| [voxel(f(v, 0)), voxel(f(v, 4)), voxel(f(v, 8))])
            .collect();
        let cloud = PointCloud::decode(&m.data[..]).unwrap();
        let got: BTreeSet<[i64; 3]> = cloud
            .data
            .chunks_exact(12)
            .map(|p| {
                let c = [f(p, 0), f(p, 4), f(p, 8)];
                for x in c {
                    let k = f64::from(x) / 0.02 - 0.5;
                    assert!((k - k.round()).abs() < 1e-3, "{x} is not a voxel centre");
                }
                c.map(voxel)
            })
            .collect();
        assert_eq!(got.len(), cloud.data.len() / 12, "{arm}: duplicate points");
        let common = got.intersection(&want).count();
        assert!(
            common as f64 >= 0.999 * want.len() as f64,
            "{arm}: {common} of {}",
            want.len()
        );
        assert!(got.len().abs_diff(want.len()) * 1000 <= want.len(), "{arm}");
    }
}

/// Three arms (the paper cell and a third arm beside it): three pair topics, and each arm's
/// arm–arm minima, sampled and certified, are the smallest over the two pair topics that name
/// it, exactly as the report has them.
#[test]
fn three_arms_have_three_pair_topics_with_the_reports_minima() {
    let paper = std::fs::read_to_string(repo("scenes/paper_workcell.toml")).unwrap();
    let robots = repo("robots");
    let scene = paper.replace("../robots", robots.to_str().unwrap())
        + &format!(
            r#"
[[arm]]
name = "R3"
robot = "{}"
base_xyz_mm = [1000.0, 2200.0, 0.0]
base_rpy_deg = [0.0, 0.0, -90.0]
start_deg = [20.0, -40.0, -180.0, -30.0, -120.0, 0.0]
goal_deg = [-20.0, -35.0, -170.0, 30.0, -150.0, 90.0]
"#,
            robots.join("kuka_kr.dh.toml").display()
        );
    let path = scratch_file("trace_three", "three.toml", &scene);
    let dir = path.parent().unwrap().to_path_buf();
    let (plan, report) = (dir.join("p.json"), dir.join("r.json"));
    let out = workcell(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        plan.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(out.code, 0, "{}\n{}", out.stdout, out.stderr);
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(report).unwrap()).unwrap();
    let bytes = std::fs::read(dir.join("p.mcap")).unwrap();
    let topics: BTreeSet<String> = messages(&bytes).into_iter().map(|m| m.topic).collect();
    for t in [
        "/clearance/R1-R2",
        "/clearance/R1-R3",
        "/clearance/R2-R3",
        "/cspace/R3",
        "/joints/R3",
    ] {
        assert!(topics.contains(t), "{t} missing: {topics:?}");
    }
    check_minima(&bytes, &r);
}
