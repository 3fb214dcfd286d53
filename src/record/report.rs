//! The `verify --report` document (`workcell-verify/1`) as typed serde structs borrowed from a
//! [`VerifyReport`]. Every object's fields are declared in alphabetical order, the order the
//! document has always had (it was built with `json!`, whose maps sort their keys), so the bytes
//! stay the same. Deterministic: no wall-clock times. Judging the replay is `sim`.

use serde::Serialize;

use crate::scene::Scene;
use crate::sim::{CertifiedBound, ContactEvent, FirstFailure, TimedClearance, VerifyReport};

use super::json::p3;
use super::text::render_failure;

/// The format name written into every report.
pub const REPORT_FORMAT: &str = "workcell-verify/1";

/// The whole `--report` document. Field order is output order (alphabetical).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReportJson<'a> {
    /// Per arm, in scene order.
    pub arms: Vec<ArmJson<'a>>,
    /// How the motion between samples was certified.
    pub certification: CertificationJson,
    /// The smallest certified lower bound of the whole replay.
    pub certified_min: Option<CertifiedJson<'a>>,
    /// Samples with at least one Rapier contact.
    pub contact_samples: usize,
    /// Touching intervals, in time order.
    pub contacts: Vec<ContactJson<'a>>,
    /// Physics step (s).
    pub dt_s: f64,
    /// Replay duration (s).
    pub duration_s: f64,
    /// The first failure, `null` when the replay passed.
    pub first_failure: Option<FailureJson>,
    /// Always [`REPORT_FORMAT`].
    pub format: &'static str,
    /// Largest clearance difference between Rapier's poses and our FK of the plan (m).
    pub max_clearance_residual_m: f64,
    /// Largest link-origin difference between Rapier's poses and our FK of the plan (m).
    pub max_pose_residual_m: f64,
    /// The smallest sampled clearance of the whole replay.
    pub min_clearance: Option<TimedJson<'a>>,
    /// `kinematic` or `servo`.
    pub mode: &'static str,
    /// Zero contacts, every clearance certified, no mismatch or tracking error.
    pub passed: bool,
    /// Physics steps taken.
    pub physics_steps: usize,
    /// The plan replayed.
    pub plan: PlanRefJson<'a>,
    /// Duration of one plan tick (s).
    pub plan_tick_duration_s: f64,
    /// Ticks of the plan.
    pub plan_ticks: usize,
    /// Whether Rapier also judged the checked self pairs.
    pub rapier_self_contacts: bool,
    /// The clearance every pair had to keep (m).
    pub required_clearance_m: f64,
    /// Judged samples.
    pub samples: usize,
    /// The scene the plan was made for.
    pub scene: SceneRefJson<'a>,
    /// Physics steps split because the motion bound exceeded the clearance.
    pub subdivided_steps: usize,
}

/// One arm's figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArmJson<'a> {
    /// Smallest certified bound to the other arms.
    pub certified_arm: Option<CertifiedJson<'a>>,
    /// Smallest certified bound to the obstacles.
    pub certified_obstacle: Option<CertifiedJson<'a>>,
    /// Smallest certified bound between the arm's own shapes.
    pub certified_self: Option<CertifiedJson<'a>>,
    /// Rapier contacts involving the arm.
    pub contacts: usize,
    /// Servo tracking: largest joint error (rad).
    pub max_joint_error_rad: f64,
    /// Servo tracking: largest flange deviation (m).
    pub max_tool_error_m: f64,
    /// Smallest sampled clearance to the other arms.
    pub min_arm: Option<TimedJson<'a>>,
    /// Smallest sampled clearance to the obstacles.
    pub min_obstacle: Option<TimedJson<'a>>,
    /// Smallest sampled clearance between the arm's own shapes.
    pub min_self: Option<TimedJson<'a>>,
    /// The arm's scene name.
    pub name: &'a str,
    /// Lattice steps of the arm's path, from the plan.
    pub plan_steps: usize,
}

/// A sampled clearance with its time and witnesses (world frame, m).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TimedJson<'a> {
    /// First shape, `arm/shape` or the obstacle's name.
    pub a: &'a str,
    /// Second shape.
    pub b: &'a str,
    /// `arm-arm`, `arm-obstacle` or `arm-self`.
    pub class: &'static str,
    /// Signed SSV distance (m; negative is overlap).
    pub distance_m: f64,
    /// Link of `a`.
    pub link_a: &'a str,
    /// Link of `b`.
    pub link_b: &'a str,
    /// Plan tick (fractional).
    pub tick: f64,
    /// Replay time (s).
    pub time_s: f64,
    /// Nearest point on `a` (world, m).
    pub witness_a: [f64; 3],
    /// Nearest point on `b` (world, m).
    pub witness_b: [f64; 3],
}

/// A certified lower bound over a piece of the motion.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CertifiedJson<'a> {
    /// First shape.
    pub a: &'a str,
    /// Second shape.
    pub b: &'a str,
    /// `arm-arm`, `arm-obstacle` or `arm-self`.
    pub class: &'static str,
    /// Start of the piece (replay time, s).
    pub from_s: f64,
    /// Start of the piece (plan tick).
    pub from_tick: f64,
    /// The certified lower bound on the clearance over the piece (m).
    pub lower_bound_m: f64,
    /// End of the piece (replay time, s).
    pub to_s: f64,
    /// End of the piece (plan tick).
    pub to_tick: f64,
}

/// One Rapier touching interval.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContactJson<'a> {
    /// First shape.
    pub a: &'a str,
    /// Second shape.
    pub b: &'a str,
    /// `arm-arm`, `arm-obstacle` or `arm-self`.
    pub class: &'static str,
    /// Deepest penetration (m, >= 0).
    pub depth_m: f64,
    /// Link of `a`.
    pub link_a: &'a str,
    /// Link of `b`.
    pub link_b: &'a str,
    /// The deepest point on `a` (world, m).
    pub point: [f64; 3],
    /// Plan tick (fractional).
    pub tick: f64,
    /// Replay time (s).
    pub time_s: f64,
}

/// The first failure: its kind, time and the summary's one-line description.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FailureJson {
    /// `contact`, `clearance`, `uncertified`, `model_mismatch` or `tracking`.
    pub kind: &'static str,
    /// [`render_failure`]'s line.
    pub message: String,
    /// Replay time (s).
    pub time_s: f64,
}

/// The continuous-time certificate's rule and work.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CertificationJson {
    /// Bisections of pieces whose bound was undecided.
    pub bisections: usize,
    /// Clearance evaluations.
    pub evaluations: usize,
    /// How the motion between ticks is interpolated.
    pub interpolation: &'static str,
}

/// The scene a report belongs to.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneRefJson<'a> {
    /// The scene's name.
    pub name: &'a str,
    /// SHA-256 of the scene file, as the plan records it.
    pub sha256: &'a str,
}

/// The plan a report belongs to.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanRefJson<'a> {
    /// SHA-256 of the exact plan bytes replayed.
    pub sha256: &'a str,
}

impl<'a> TimedJson<'a> {
    /// `None` stays `null`.
    pub fn new(c: &'a Option<TimedClearance>) -> Option<Self> {
        c.as_ref().map(|t| TimedJson {
            a: &t.clearance.a,
            b: &t.clearance.b,
            class: t.clearance.class.as_str(),
            distance_m: t.clearance.distance_m,
            link_a: &t.clearance.link_a,
            link_b: &t.clearance.link_b,
            tick: t.tick,
            time_s: t.time_s,
            witness_a: p3(&t.clearance.witness_a),
            witness_b: p3(&t.clearance.witness_b),
        })
    }
}

impl<'a> CertifiedJson<'a> {
    /// `None` stays `null`.
    pub fn new(b: &'a Option<CertifiedBound>) -> Option<Self> {
        b.as_ref().map(|b| CertifiedJson {
            a: &b.a,
            b: &b.b,
            class: b.class.as_str(),
            from_s: b.from_s,
            from_tick: b.from_tick,
            lower_bound_m: b.lower_bound_m,
            to_s: b.to_s,
            to_tick: b.to_tick,
        })
    }
}

impl<'a> ContactJson<'a> {
    /// One contact event.
    pub fn new(c: &'a ContactEvent) -> Self {
        ContactJson {
            a: &c.a,
            b: &c.b,
            class: c.class.as_str(),
            depth_m: c.depth_m,
            link_a: &c.link_a,
            link_b: &c.link_b,
            point: p3(&c.point_in_world),
            tick: c.tick,
            time_s: c.time_s,
        }
    }
}

impl FailureJson {
    /// The first failure of `report`.
    pub fn new(report: &VerifyReport, f: &FirstFailure) -> Self {
        let kind = match f {
            FirstFailure::Contact(_) => "contact",
            FirstFailure::Clearance { .. } => "clearance",
            FirstFailure::Uncertified { .. } => "uncertified",
            FirstFailure::ModelMismatch { .. } => "model_mismatch",
            FirstFailure::Tracking { .. } => "tracking",
        };
        FailureJson {
            kind,
            message: render_failure(report, f),
            time_s: f.time_s(),
        }
    }
}

impl<'a> ReportJson<'a> {
    /// The report of one replay of the plan with SHA-256 `plan_sha256` (of its exact bytes),
    /// made for the scene file with SHA-256 `scene_sha256`.
    pub fn new(
        scene: &'a Scene,
        scene_sha256: &'a str,
        plan_sha256: &'a str,
        report: &'a VerifyReport,
    ) -> Self {
        let s = &report.summary;
        let arms = s
            .arms
            .iter()
            .zip(&report.arm_steps)
            .map(|(a, steps)| ArmJson {
                certified_arm: CertifiedJson::new(&a.certified_arm),
                certified_obstacle: CertifiedJson::new(&a.certified_obstacle),
                certified_self: CertifiedJson::new(&a.certified_self),
                contacts: a.contacts,
                max_joint_error_rad: a.max_joint_error_rad,
                max_tool_error_m: a.max_tool_error_m,
                min_arm: TimedJson::new(&a.min_arm),
                min_obstacle: TimedJson::new(&a.min_obstacle),
                min_self: TimedJson::new(&a.min_self),
                name: &a.name,
                plan_steps: *steps,
            })
            .collect();
        ReportJson {
            arms,
            certification: CertificationJson {
                bisections: s.certification_bisections,
                evaluations: s.certification_evaluations,
                interpolation: "linear in joint space between ticks",
            },
            certified_min: CertifiedJson::new(&s.certified_min),
            contact_samples: s.contact_samples,
            contacts: s.contacts.iter().map(ContactJson::new).collect(),
            dt_s: report.dt_s,
            duration_s: report.duration_s,
            first_failure: s
                .first_failure
                .as_ref()
                .map(|f| FailureJson::new(report, f)),
            format: REPORT_FORMAT,
            max_clearance_residual_m: s.max_clearance_residual_m,
            max_pose_residual_m: s.max_pose_residual_m,
            min_clearance: TimedJson::new(&s.min_clearance),
            mode: report.mode.as_str(),
            passed: report.passed(),
            physics_steps: report.physics_steps,
            plan: PlanRefJson {
                sha256: plan_sha256,
            },
            plan_tick_duration_s: report.plan_tick_duration_s,
            plan_ticks: report.plan_ticks,
            rapier_self_contacts: report.rapier_self_contacts,
            required_clearance_m: report.required_clearance_m,
            samples: s.samples,
            scene: SceneRefJson {
                name: &scene.name,
                sha256: scene_sha256,
            },
            subdivided_steps: report.subdivided_steps,
        }
    }

    /// The file's bytes: pretty-printed JSON and a final newline.
    pub fn to_bytes(&self) -> Result<Vec<u8>, serde_json::Error> {
        let mut text = serde_json::to_string_pretty(self)?;
        text.push('\n');
        Ok(text.into_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::fixtures;

    /// [`fixtures::pass_report`]'s document, written out by hand: keys sorted at every level.
    const PASS_JSON: &str = r#"{
  "arms": [
    {
      "certified_arm": {
        "a": "R1/tool",
        "b": "R2/upper",
        "class": "arm-arm",
        "from_s": 1.0,
        "from_tick": 10.0,
        "lower_bound_m": 0.025,
        "to_s": 1.5,
        "to_tick": 15.0
      },
      "certified_obstacle": null,
      "certified_self": null,
      "contacts": 0,
      "max_joint_error_rad": 0.0,
      "max_tool_error_m": 0.0,
      "min_arm": {
        "a": "R1/tool",
        "b": "R2/upper",
        "class": "arm-arm",
        "distance_m": 0.03,
        "link_a": "R1/link6",
        "link_b": "R2/link2",
        "tick": 10.0,
        "time_s": 1.0,
        "witness_a": [
          1.0,
          0.5,
          0.25
        ],
        "witness_b": [
          1.0,
          0.5,
          0.28
        ]
      },
      "min_obstacle": null,
      "min_self": null,
      "name": "R1",
      "plan_steps": 20
    }
  ],
  "certification": {
    "bisections": 2,
    "evaluations": 7,
    "interpolation": "linear in joint space between ticks"
  },
  "certified_min": {
    "a": "R1/tool",
    "b": "R2/upper",
    "class": "arm-arm",
    "from_s": 1.0,
    "from_tick": 10.0,
    "lower_bound_m": 0.025,
    "to_s": 1.5,
    "to_tick": 15.0
  },
  "contact_samples": 0,
  "contacts": [],
  "dt_s": 0.01,
  "duration_s": 2.0,
  "first_failure": null,
  "format": "workcell-verify/1",
  "max_clearance_residual_m": 0.0,
  "max_pose_residual_m": 0.0,
  "min_clearance": {
    "a": "R1/tool",
    "b": "R2/upper",
    "class": "arm-arm",
    "distance_m": 0.03,
    "link_a": "R1/link6",
    "link_b": "R2/link2",
    "tick": 10.0,
    "time_s": 1.0,
    "witness_a": [
      1.0,
      0.5,
      0.25
    ],
    "witness_b": [
      1.0,
      0.5,
      0.28
    ]
  },
  "mode": "kinematic",
  "passed": true,
  "physics_steps": 200,
  "plan": {
    "sha256": "pp"
  },
  "plan_tick_duration_s": 0.1,
  "plan_ticks": 21,
  "rapier_self_contacts": false,
  "required_clearance_m": 0.02,
  "samples": 200,
  "scene": {
    "name": "paper_workcell",
    "sha256": "ss"
  },
  "subdivided_steps": 3
}
"#;

    #[test]
    fn a_passing_report_serializes_to_the_hand_written_document() {
        let scene = fixtures::scene();
        let report = fixtures::pass_report();
        let bytes = ReportJson::new(&scene, "ss", "pp", &report)
            .to_bytes()
            .expect("serializes");
        assert_eq!(String::from_utf8(bytes).expect("utf-8"), PASS_JSON);
    }

    #[test]
    fn a_contact_report_lists_the_contact_and_names_the_failure() {
        let scene = fixtures::scene();
        let report = fixtures::contact_report();
        let bytes = ReportJson::new(&scene, "ss", "pp", &report)
            .to_bytes()
            .expect("serializes");
        let doc: serde_json::Value = serde_json::from_slice(&bytes).expect("parses");
        let contact = serde_json::json!({
            "a": "R1/tool", "b": "box", "class": "arm-obstacle", "depth_m": 0.001,
            "link_a": "R1/link6", "link_b": "box", "point": [0.5, 0.0, 1.0],
            "tick": 15.0, "time_s": 1.5,
        });
        assert_eq!(doc["contacts"], serde_json::json!([contact]));
        assert_eq!(doc["contact_samples"], 4);
        assert_eq!(doc["passed"], false);
        assert_eq!(doc["arms"][0]["contacts"], 1);
        assert_eq!(
            doc["first_failure"],
            serde_json::json!({
                "kind": "contact",
                "message": "arm-obstacle contact at 1.5000 s (tick 15.00, plan time 1.5000 s) between R1/link6 (R1/tool) and box (box), depth 1.000 mm",
                "time_s": 1.5,
            })
        );
        // The contact object's keys in the text are in alphabetical order, as `json!` wrote them.
        let text = String::from_utf8(bytes).expect("utf-8");
        let at = text.find("\"contacts\": [").expect("contacts list");
        let end = at + text[at..].find("\n  ],").expect("end of the list");
        // The contact's own keys are the lines indented by exactly six spaces.
        let keys: Vec<&str> = text[at..end]
            .lines()
            .filter(|l| l.starts_with("      \""))
            .filter_map(|l| l.trim().split('"').nth(1))
            .collect();
        let mut sorted = keys.clone();
        sorted.sort_unstable();
        assert_eq!(keys.len(), 9);
        assert_eq!(keys, sorted);
    }

    #[test]
    fn an_uncertified_report_names_its_kind_and_start() {
        let scene = fixtures::scene();
        let report = fixtures::uncertified_report();
        let doc =
            serde_json::to_value(ReportJson::new(&scene, "ss", "pp", &report)).expect("serializes");
        assert_eq!(doc["first_failure"]["kind"], "uncertified");
        assert_eq!(doc["first_failure"]["time_s"], 1.0);
        assert_eq!(doc["certified_min"]["lower_bound_m"], 0.015);
    }
}
