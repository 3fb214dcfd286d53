//! The `verify --junit` document: one test suite with three cases (Rapier contacts, SSV
//! clearance, model residual or servo tracking), their failure lines and the certified and
//! sampled figures as properties, as a typed [`Junit`] and its writer. Pure and deterministic
//! (no times). Judging the replay is `sim`.

use std::fmt::Write as _;

use crate::scene::Scene;
use crate::sim::{self, FirstFailure, VerifyReport};

use super::text::{render_contact, render_failure};

/// `s` with `&`, `<`, `>` and `"` escaped: enough for our double-quoted attributes and text.
fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// One `JUnit` document: a single suite named after the scene and mode.
#[derive(Debug, Clone, PartialEq)]
pub struct Junit {
    /// The suite's name, also every case's `classname` (unescaped).
    pub suite: String,
    /// `(name, value)` properties of the suite, in output order.
    pub properties: Vec<(&'static str, String)>,
    /// The test cases, in output order.
    pub cases: Vec<JunitCase>,
}

/// One test case: its name and, when it failed, the failure line.
#[derive(Debug, Clone, PartialEq)]
pub struct JunitCase {
    /// The check's name (`rapier_contacts`, `ssv_clearance`, ...).
    pub name: &'static str,
    /// `None` passed; otherwise the one-line failure (unescaped).
    pub failure: Option<String>,
}

impl Junit {
    /// Three cases per replay: Rapier contacts (the first contact), SSV clearance (the first
    /// violation, else the first uncertified piece) and model residual (kinematic) or servo
    /// tracking (servo); properties: the required clearance and the certified and sampled
    /// minima (m, `none` when nothing was measured), the same figures as the summary, the
    /// report and the MCAP metadata.
    pub fn new(scene: &Scene, report: &VerifyReport) -> Self {
        let s = &report.summary;
        let model_name = match report.mode {
            sim::Mode::Kinematic => "model_residual",
            sim::Mode::Servo => "servo_tracking",
        };
        let required_m = report.required_clearance_m;
        let clearance_failure = s
            .first_violation
            .as_ref()
            .map(|t| FirstFailure::Clearance {
                at: t.clone(),
                required_m,
            })
            .or_else(|| {
                s.first_uncertified
                    .as_ref()
                    .map(|b| FirstFailure::Uncertified {
                        bound: b.clone(),
                        required_m,
                    })
            });
        let cases = vec![
            JunitCase {
                name: "rapier_contacts",
                failure: s.contacts.first().map(|c| render_contact(report, c)),
            },
            JunitCase {
                name: "ssv_clearance",
                failure: clearance_failure.map(|f| render_failure(report, &f)),
            },
            JunitCase {
                name: model_name,
                failure: s
                    .first_model_failure
                    .as_ref()
                    .map(|f| render_failure(report, f)),
            },
        ];
        let figure = |x: Option<f64>| x.map_or("none".to_string(), |v| v.to_string());
        let properties = vec![
            ("required_clearance_m", required_m.to_string()),
            (
                "certified_min_m",
                figure(s.certified_min.as_ref().map(|b| b.lower_bound_m)),
            ),
            (
                "sampled_min_m",
                figure(s.min_clearance.as_ref().map(|c| c.clearance.distance_m)),
            ),
        ];
        Junit {
            suite: format!("workcell verify {} ({})", scene.name, report.mode.as_str()),
            properties,
            cases,
        }
    }

    /// The XML text: declaration, `<testsuites>` holding one `<testsuite>`, two-space indents,
    /// a passing case as an empty element, a failure's line both as `message` and as text.
    pub fn render(&self) -> String {
        let tests = self.cases.len();
        let failures = self.cases.iter().filter(|c| c.failure.is_some()).count();
        let suite = xml_escape(&self.suite);
        let mut out = String::new();
        let _ = writeln!(out, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
        let _ = writeln!(
            out,
            r#"<testsuites name="{suite}" tests="{tests}" failures="{failures}">"#
        );
        let _ = writeln!(
            out,
            r#"  <testsuite name="{suite}" tests="{tests}" failures="{failures}">"#
        );
        let _ = writeln!(out, "    <properties>");
        for (name, value) in &self.properties {
            let _ = writeln!(
                out,
                r#"      <property name="{name}" value="{}"/>"#,
                xml_escape(value)
            );
        }
        let _ = writeln!(out, "    </properties>");
        for case in &self.cases {
            let name = case.name;
            match &case.failure {
                None => {
                    let _ = writeln!(out, r#"    <testcase classname="{suite}" name="{name}"/>"#);
                }
                Some(message) => {
                    let m = xml_escape(message);
                    let _ = writeln!(out, r#"    <testcase classname="{suite}" name="{name}">"#);
                    let _ = writeln!(out, r#"      <failure message="{m}">{m}</failure>"#);
                    let _ = writeln!(out, "    </testcase>");
                }
            }
        }
        let _ = writeln!(out, "  </testsuite>");
        let _ = writeln!(out, "</testsuites>");
        out
    }
}

/// The `JUnit` document of one replay ([`Junit::new`] then [`Junit::render`]).
pub fn render_junit(scene: &Scene, report: &VerifyReport) -> String {
    Junit::new(scene, report).render()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::fixtures;

    #[test]
    fn the_writer_escapes_and_closes_every_element() {
        let junit = Junit {
            suite: "s <&> \"q\"".into(),
            properties: vec![("p", "1 < 2".into())],
            cases: vec![
                JunitCase {
                    name: "ok",
                    failure: None,
                },
                JunitCase {
                    name: "bad",
                    failure: Some("a & b".into()),
                },
            ],
        };
        let s = "s &lt;&amp;&gt; &quot;q&quot;";
        let want = format!(
            r#"<?xml version="1.0" encoding="UTF-8"?>
<testsuites name="{s}" tests="2" failures="1">
  <testsuite name="{s}" tests="2" failures="1">
    <properties>
      <property name="p" value="1 &lt; 2"/>
    </properties>
    <testcase classname="{s}" name="ok"/>
    <testcase classname="{s}" name="bad">
      <failure message="a &amp; b">a &amp; b</failure>
    </testcase>
  </testsuite>
</testsuites>
"#
        );
        assert_eq!(junit.render(), want);
    }

    #[test]
    fn a_passing_replay_has_three_passing_cases_and_its_figures() {
        let scene = fixtures::scene();
        let got = render_junit(&scene, &fixtures::pass_report());
        let s = "workcell verify paper_workcell (kinematic)";
        let want = format!(
            r#"<?xml version="1.0" encoding="UTF-8"?>
<testsuites name="{s}" tests="3" failures="0">
  <testsuite name="{s}" tests="3" failures="0">
    <properties>
      <property name="required_clearance_m" value="0.02"/>
      <property name="certified_min_m" value="0.025"/>
      <property name="sampled_min_m" value="0.03"/>
    </properties>
    <testcase classname="{s}" name="rapier_contacts"/>
    <testcase classname="{s}" name="ssv_clearance"/>
    <testcase classname="{s}" name="model_residual"/>
  </testsuite>
</testsuites>
"#
        );
        assert_eq!(got, want);
    }

    #[test]
    fn failures_land_in_their_own_case() {
        let scene = fixtures::scene();
        let contact = Junit::new(&scene, &fixtures::contact_report());
        let failures: Vec<Option<&str>> =
            contact.cases.iter().map(|c| c.failure.as_deref()).collect();
        assert_eq!(
            failures,
            [
                Some(
                    "arm-obstacle contact at 1.5000 s (tick 15.00, plan time 1.5000 s) between R1/link6 (R1/tool) and box (box), depth 1.000 mm"
                ),
                None,
                None
            ]
        );
        let uncertified = Junit::new(&scene, &fixtures::uncertified_report());
        assert_eq!(uncertified.cases[0].failure, None);
        assert!(
            uncertified.cases[1]
                .failure
                .as_deref()
                .is_some_and(|f| f.starts_with("arm-arm clearance cannot be certified >= the required 20.000 mm: lower bound 15.000 mm"))
        );
        let mut servo = fixtures::pass_report();
        servo.mode = sim::Mode::Servo;
        servo.summary.certified_min = None;
        servo.summary.min_clearance = None;
        let servo = Junit::new(&scene, &servo);
        assert_eq!(servo.suite, "workcell verify paper_workcell (servo)");
        assert_eq!(servo.cases[2].name, "servo_tracking");
        assert_eq!(servo.properties[1], ("certified_min_m", "none".to_string()));
        assert_eq!(servo.properties[2], ("sampled_min_m", "none".to_string()));
    }
}
