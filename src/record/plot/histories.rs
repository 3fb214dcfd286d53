//! The `--plot` histories: per pair class and arm, the smallest clearance of every replay
//! sample, gathered as a [`ReplayObserver`]. Owns the series' grouping and order, not their
//! drawing.

use std::collections::BTreeMap;

use crate::scene::Scene;
use crate::sim::{PairClass, ReplayObserver, SampleView};

/// One named series of `(time_s, distance_m)` samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// The legend text.
    pub name: String,
    /// `(time_s, distance_m)`, in time order.
    pub points: Vec<(f64, f64)>,
}

/// The `--plot` histories of a replay: the arms' closest pair (`arm-arm`), then per arm in
/// scene order its clearance to the obstacles, then per arm its self clearance.
pub struct ClearanceHistories<'a> {
    scene: &'a Scene,
    /// Keyed by (class, arm): a fixed order that does not depend on names; the arm-arm series
    /// (one for all arm pairs) uses arm 0.
    series: BTreeMap<(PairClass, usize), Vec<(f64, f64)>>,
}

impl<'a> ClearanceHistories<'a> {
    /// No samples yet.
    pub fn new(scene: &'a Scene) -> Self {
        ClearanceHistories {
            scene,
            series: BTreeMap::new(),
        }
    }

    /// The series in legend order (see the type's doc).
    pub fn into_series(self) -> Vec<Series> {
        let scene = self.scene;
        self.series
            .into_iter()
            .map(|((class, arm), points)| {
                let arm_name = scene.arms.get(arm).map_or("?", |a| a.name.as_str());
                let name = match class {
                    PairClass::ArmArm => "arm-arm (closest pair)".to_string(),
                    PairClass::ArmObstacle => format!("{arm_name} to obstacles"),
                    PairClass::ArmSelf => format!("{arm_name} self"),
                };
                Series { name, points }
            })
            .collect()
    }
}

impl ReplayObserver for ClearanceHistories<'_> {
    fn sample(&mut self, view: &SampleView<'_>) {
        let mut mins: BTreeMap<(PairClass, usize), f64> = BTreeMap::new();
        for c in &view.clearances.channels {
            let arm = if c.class == PairClass::ArmArm {
                0
            } else {
                c.arm_a
            };
            let e = mins.entry((c.class, arm)).or_insert(f64::INFINITY);
            *e = e.min(c.distance_m);
        }
        for (k, d) in mins {
            self.series.entry(k).or_default().push((view.time_s, d));
        }
    }
}
