//! Conflicts between arms on the common clock: too close at a tick, or a step into a tick that
//! cannot be certified. Owns the detection and the plan file's sort order, not what is done
//! about a conflict (`resolve`).

use crate::collision::{ShapeRef, arm_arm_clearance, certify_pair};
use crate::plan::Conflict;

use super::ArmPath;
use super::arm::{ArmModel, PosedPath};

/// Configuration of a path at tick `t`: the arm holds its goal once it has arrived.
fn at(path: &ArmPath, t: usize) -> &[f64] {
    &path.configurations[t.min(path.configurations.len() - 1)]
}

/// Ticks at which arm `a` conflicts with arm `b` on the common clock: too close at the tick, or
/// the step into that tick cannot be certified. Sorted by tick.
pub(super) fn conflicts(
    models: &[ArmModel<'_>],
    paths: &[ArmPath],
    posed: &[PosedPath],
    a: usize,
    b: usize,
    depth: u32,
) -> Vec<Conflict> {
    let margin = models[a].scene.safety_margin_m;
    let ticks = paths[a]
        .configurations
        .len()
        .max(paths[b].configurations.len());
    let mut out = Vec::new();
    let mut prev: Option<f64> = None;
    for t in 0..ticks {
        let Some((i, j, d)) = arm_arm_clearance(posed[a].at(t), posed[b].at(t)) else {
            return out;
        };
        let mut bad = d < margin;
        if !bad && let Some(d0) = prev {
            bad = !certify_pair(
                &models[a].collider,
                &models[b].collider,
                (at(&paths[a], t - 1), at(&paths[a], t)),
                (at(&paths[b], t - 1), at(&paths[b], t)),
                d0,
                d,
                depth,
            );
        }
        if bad {
            out.push(Conflict {
                tick: t,
                a: ShapeRef { arm: a, shape: i },
                b: ShapeRef { arm: b, shape: j },
                distance_m: d,
            });
        }
        prev = Some(d);
    }
    out
}

/// Every conflict between every pair of arms, by tick and then by the name of the first arm's
/// shape.
pub(super) fn all_conflicts(
    models: &[ArmModel<'_>],
    paths: &[ArmPath],
    posed: &[PosedPath],
    depth: u32,
) -> Vec<Conflict> {
    let n = paths.len();
    let Some(scene) = models.first().map(|m| m.scene) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for a in 0..n {
        for b in a + 1..n {
            out.extend(conflicts(models, paths, posed, a, b, depth));
        }
    }
    // By tick, then by the name of `a` as a string (the order the plan file has always had).
    out.sort_by(|x, y| {
        x.tick
            .cmp(&y.tick)
            .then_with(|| x.a.cmp_by_name(y.a, scene))
    });
    out
}
