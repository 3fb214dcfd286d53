//! A robot's collision meshes turned into SSVs: fitting every mesh body (`geometry::fit`, then
//! rounded and proven through [`sidecar_shapes`]), the self-collision pairs that overlap by
//! design, and applying a sidecar (read, checked fresh, containment proven again) or a fit made
//! on load to the [`Robot`]. Afterwards the robot is an ordinary SSV robot. It does not write
//! files (that is `workcell fit`) and knows nothing about scenes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nalgebra::Isometry3;

use crate::files::FileError;
use crate::geometry::fit::{FitError, FitOptions, fit_link, merge};
use crate::geometry::{Ssv, TriMesh, distance_ssv_ssv};

use super::{
    AllowedPair, LinkShape, MeshDigest, OVERLAP_BY_DESIGN, Robot, SelfCheck, Sidecar, SidecarError,
    SidecarShape, check_fresh, read_sidecar, recheck_containment, sha256_hex, sidecar_shapes,
};

/// Random joint samples (within the limits) a pair that overlaps at the zero configuration must
/// stay within [`SELF_CHECK_MARGIN_M`] over to be allowed ("overlap by design").
pub const SELF_CHECK_SAMPLES: usize = 2000;

/// Seed of the `SplitMix64` stream those samples come from (fixed: the pairs are deterministic).
pub const SELF_CHECK_SEED: u64 = 0x5EED_0011;

/// The distance (m) an overlapping pair must stay below at every sample: 20 mm, the shipped
/// scenes' safety margin. A pair that never separates by more than this would make every
/// configuration a self-collision at that margin; `MoveIt`'s setup assistant disables such pairs
/// the same way ("always in collision").
pub const SELF_CHECK_MARGIN_M: f64 = 0.02;

/// The self-collision check `fit` and fit-on-load run.
pub const DEFAULT_SELF_CHECK: SelfCheck = SelfCheck {
    samples: SELF_CHECK_SAMPLES,
    seed: SELF_CHECK_SEED,
    margin_m: SELF_CHECK_MARGIN_M,
};

/// Where a robot's SSVs came from.
#[derive(Debug, Clone, PartialEq)]
pub enum SsvOrigin {
    /// The robot file's own primitives (no meshes).
    Primitives,
    /// The meshes' SSVs were read from this sidecar (checked fresh, containment re-proven).
    Sidecar {
        /// The sidecar file.
        path: PathBuf,
        /// Its shapes' figures, in sidecar order.
        shapes: Vec<FittedShape>,
    },
    /// The meshes were fitted while loading (no sidecar given).
    FittedOnLoad {
        /// Mesh bodies fitted.
        links: usize,
        /// Wall-clock time of the fit (ms), for the notice only (never in an output file).
        elapsed_ms: f64,
        /// The shapes' figures, in fit order.
        shapes: Vec<FittedShape>,
    },
}

/// The tightness figures of one fitted SSV of the robot, for `inspect`.
#[derive(Debug, Clone, PartialEq)]
pub struct FittedShape {
    /// The sidecar's shape name (`LINK` or `LINK.K`).
    pub name: String,
    /// The body it is on.
    pub link: String,
    /// `point`, `line` or `rect`.
    pub kind: &'static str,
    /// SSV volume over hull volume.
    pub volume_ratio: f64,
    /// Signed distance (mm) of the piece's worst vertex (≤ 1e-6: proven).
    pub worst_distance_mm: f64,
    /// Largest outward gap (mm), sampled: an estimate from below.
    pub outward_gap_mm: f64,
}

fn figures(sidecar: &Sidecar) -> Vec<FittedShape> {
    sidecar
        .shapes
        .iter()
        .map(|s| FittedShape {
            name: s.name.clone(),
            link: s.link.clone(),
            kind: s.ssv.kind(),
            volume_ratio: s.volume_ratio,
            worst_distance_mm: s.worst_distance_mm,
            outward_gap_mm: s.outward_gap_mm,
        })
        .collect()
}

impl SsvOrigin {
    /// The notice a command prints for a robot fitted on load, `None` otherwise.
    pub fn notice(&self, robot: &str) -> Option<String> {
        match self {
            SsvOrigin::FittedOnLoad {
                links, elapsed_ms, ..
            } => Some(format!(
                "fitted {links} links of {robot} on load in {elapsed_ms:.0} ms; `workcell fit` writes a sidecar to skip this"
            )),
            _ => None,
        }
    }
}

/// Why a robot's meshes could not be given SSVs.
#[derive(Debug, thiserror::Error)]
pub enum FittedError {
    /// A link's meshes could not be fitted.
    #[error("{}: link `{link}`: cannot fit SSVs", robot.display())]
    Fit {
        /// The robot file.
        robot: PathBuf,
        /// The body whose meshes failed.
        link: String,
        /// Why.
        #[source]
        source: FitError,
    },
    /// A fitting thread stopped without a result (it panicked).
    #[error("{}: link `{link}`: the fitting thread stopped without a result", robot.display())]
    Worker {
        /// The robot file.
        robot: PathBuf,
        /// The body it was fitting.
        link: String,
    },
    /// The sidecar is unreadable, malformed, stale or unproven.
    #[error(transparent)]
    Sidecar(#[from] SidecarError),
    /// A robot or mesh file could not be read again for its digest.
    #[error(transparent)]
    File(#[from] FileError),
    /// The sidecar's allowed pair names a link the robot does not have.
    #[error(
        "{}: allowed pair {a:?}, {b:?}: no link {missing:?} in the robot (links: {links})",
        path.display()
    )]
    UnknownLink {
        /// The sidecar.
        path: PathBuf,
        /// First link of the pair.
        a: String,
        /// Second link.
        b: String,
        /// The name not found.
        missing: String,
        /// The robot's links, comma-separated.
        links: String,
    },
}

/// The merged collision mesh of every body with meshes (body name → mesh, body frame), the
/// point sets `fit` fits and the load re-proves. Several URDF links merged into one body by
/// fixed joints are one entry.
pub fn mesh_bodies(robot: &Robot) -> Result<BTreeMap<String, TriMesh>, FittedError> {
    let mut by_body: BTreeMap<usize, Vec<TriMesh>> = BTreeMap::new();
    for m in &robot.meshes {
        by_body.entry(m.body).or_default().push(m.mesh.clone());
    }
    let mut out = BTreeMap::new();
    for (body, meshes) in by_body {
        let link = robot.links.get(body).cloned().unwrap_or_default();
        let merged = merge(&meshes).map_err(|source| FittedError::Fit {
            robot: robot.source.clone(),
            link: link.clone(),
            source,
        })?;
        out.insert(link, merged);
    }
    Ok(out)
}

/// SHA-256 of the robot file and of every mesh file (by URI, first use kept), read again.
pub fn digests(robot: &Robot) -> Result<(String, Vec<MeshDigest>), FittedError> {
    let robot_sha = sha256_hex(&crate::files::read_input(&robot.source)?);
    let mut meshes: Vec<MeshDigest> = Vec::new();
    for m in &robot.meshes {
        if meshes.iter().any(|d| d.uri == m.uri) {
            continue;
        }
        meshes.push(MeshDigest {
            uri: m.uri.clone(),
            sha256: sha256_hex(&crate::files::read_input(&m.path)?),
        });
    }
    Ok((robot_sha, meshes))
}

/// Fits every mesh body of `robot` with `options` (bodies in chain order), proves the rounded
/// shapes, and finds the pairs that overlap by design with `check`: the sidecar `workcell fit`
/// writes and fit-on-load applies.
pub fn fit_sidecar(
    robot: &Robot,
    options: &FitOptions,
    check: &SelfCheck,
) -> Result<Sidecar, FittedError> {
    let bodies = mesh_bodies(robot)?;
    // Chain order (not the map's name order), so the sidecar lists base to tip.
    let links: Vec<(&String, &TriMesh)> = robot
        .links
        .iter()
        .filter_map(|l| bodies.get(l).map(|m| (l, m)))
        .collect();
    let mut shapes = Vec::new();
    for fitted in fit_links_in_parallel(robot, &links, options) {
        shapes.extend(fitted?);
    }
    let (robot_sha256, meshes) = digests(robot)?;
    let mut sidecar = Sidecar {
        robot: robot
            .source
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        robot_sha256,
        meshes,
        options: *options,
        shapes,
        allowed_pairs: Vec::new(),
        self_check: Some(*check),
    };
    let fitted = with_shapes(robot.clone(), &sidecar);
    sidecar.allowed_pairs = overlap_by_design(&fitted, check);
    Ok(sidecar)
}

/// Fits `links` (name, merged mesh) on every core, one link per task; the results come back in
/// `links`' order and each link is fitted alone, so they are the same for any core count. (The
/// largest ROS-Industrial robot tried, FANUC's CR-35iA with 55 000 triangles, took 1.4 s on
/// one core.)
fn fit_links_in_parallel(
    robot: &Robot,
    links: &[(&String, &TriMesh)],
    options: &FitOptions,
) -> Vec<Result<Vec<SidecarShape>, FittedError>> {
    let one = |(link, mesh): (&String, &TriMesh)| -> Result<Vec<SidecarShape>, FittedError> {
        let fit =
            fit_link(std::slice::from_ref(mesh), options).map_err(|source| FittedError::Fit {
                robot: robot.source.clone(),
                link: link.clone(),
                source,
            })?;
        Ok(sidecar_shapes(link, mesh, &fit)?)
    };
    let workers = std::thread::available_parallelism()
        .map_or(1, std::num::NonZeroUsize::get)
        .min(links.len());
    if workers <= 1 {
        return links.iter().map(|&l| one(l)).collect();
    }
    // Worker w takes links w, w + workers, ...; the results are put back in order.
    let mut slots: Vec<Option<Result<Vec<SidecarShape>, FittedError>>> =
        (0..links.len()).map(|_| None).collect();
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|w| {
                let one = &one;
                scope.spawn(move || {
                    (w..links.len())
                        .step_by(workers)
                        .map(|i| (i, one(links[i])))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        for handle in handles {
            if let Ok(done) = handle.join() {
                for (i, r) in done {
                    slots[i] = Some(r);
                }
            }
        }
    });
    slots
        .into_iter()
        .zip(links)
        .map(|(slot, (link, _))| {
            slot.unwrap_or_else(|| {
                Err(FittedError::Worker {
                    robot: robot.source.clone(),
                    link: (*link).clone(),
                })
            })
        })
        .collect()
}

/// `robot` with the sidecar's shapes added to their bodies (names made unique with `_ssv` if a
/// primitive already has one) and its allowed pairs added; shapes stay in link order.
fn with_shapes(mut robot: Robot, sidecar: &Sidecar) -> Robot {
    for s in &sidecar.shapes {
        let Some(link) = robot.link_index(&s.link) else {
            continue;
        };
        let mut name = s.name.clone();
        while robot.shapes.iter().any(|x| x.name == name) {
            name.push_str("_ssv");
        }
        robot.shapes.push(LinkShape {
            name,
            link,
            ssv: s.ssv,
        });
    }
    // Stable: primitives before fitted shapes within a link, each in file order.
    robot.shapes.sort_by_key(|s| s.link);
    for p in &sidecar.allowed_pairs {
        let known = robot
            .allowed_pairs
            .iter()
            .any(|q| (q.a == p.a && q.b == p.b) || (q.a == p.b && q.b == p.a));
        if !known {
            robot.allowed_pairs.push(p.clone());
        }
    }
    robot
}

/// Body pairs that [`Robot::self_collision_pairs`] would check (not adjacent, not allowed yet,
/// both with shapes) whose shapes overlap at the zero configuration (each joint's 0 clamped to
/// its limits) and stay closer than `check.margin_m` at every one of `check.samples` uniform
/// joint samples from the seeded stream. Sorted by link index.
pub fn overlap_by_design(robot: &Robot, check: &SelfCheck) -> Vec<AllowedPair> {
    let candidates: Vec<(usize, usize)> = {
        let mut links: Vec<(usize, usize)> = robot
            .self_collision_pairs()
            .iter()
            .map(|&(i, j)| (robot.shapes[i].link, robot.shapes[j].link))
            .map(|(a, b)| (a.min(b), a.max(b)))
            .collect();
        links.sort_unstable();
        links.dedup();
        links
    };
    if candidates.is_empty() {
        return Vec::new();
    }
    let zero: Vec<f64> = robot
        .joints
        .iter()
        .map(|j| 0.0_f64.clamp(j.lower_rad, j.upper_rad))
        .collect();
    let mut posed = Vec::new();
    if !pose_at(robot, &zero, &mut posed) {
        return Vec::new();
    }
    let mut alive: Vec<(usize, usize)> = candidates
        .into_iter()
        .filter(|&(a, b)| link_distance(robot, &posed, a, b) < 0.0)
        .collect();
    let mut rng = SplitMix64(check.seed);
    let mut q = vec![0.0; robot.dof()];
    for _ in 0..check.samples {
        if alive.is_empty() {
            break;
        }
        for (qi, j) in q.iter_mut().zip(&robot.joints) {
            *qi = j.lower_rad + (j.upper_rad - j.lower_rad) * rng.unit();
        }
        if !pose_at(robot, &q, &mut posed) {
            return Vec::new();
        }
        alive.retain(|&(a, b)| link_distance(robot, &posed, a, b) < check.margin_m);
    }
    alive
        .into_iter()
        .map(|(a, b)| AllowedPair {
            a: robot.links[a].clone(),
            b: robot.links[b].clone(),
            reason: OVERLAP_BY_DESIGN.to_string(),
        })
        .collect()
}

/// Poses every shape at `q` (base at the origin) into `out`; false on a joint-count mismatch.
fn pose_at(robot: &Robot, q: &[f64], out: &mut Vec<Ssv>) -> bool {
    match robot.forward_kinematics(&Isometry3::identity(), q) {
        Ok(kin) => {
            robot.posed_shapes(&kin, out);
            true
        }
        Err(_) => false,
    }
}

/// Least signed distance (m) between the posed shapes of links `a` and `b`.
fn link_distance(robot: &Robot, posed: &[Ssv], a: usize, b: usize) -> f64 {
    let mut best = f64::INFINITY;
    for (i, _) in robot.shapes.iter().enumerate().filter(|(_, s)| s.link == a) {
        for (j, _) in robot.shapes.iter().enumerate().filter(|(_, s)| s.link == b) {
            best = best.min(distance_ssv_ssv(&posed[i], &posed[j]).distance);
        }
    }
    best
}

/// `SplitMix64` (Steele, Lea, Flood 2014): a fixed, portable stream for the seeded samples.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1) from the top 53 bits.
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Reads the sidecar at `path`, checks it is fresh against the robot file and meshes, proves
/// every shape again against the meshes, and returns the robot with its SSVs and allowed pairs.
/// A robot without meshes is returned unchanged only if the sidecar lists no shapes.
pub fn load_sidecar(robot: Robot, path: &Path) -> Result<Robot, FittedError> {
    let text = crate::files::read_input_text(path)?;
    let sidecar = read_sidecar(path, &text)?;
    let (robot_sha, meshes) = digests(&robot)?;
    check_fresh(&sidecar, path, &robot_sha, &meshes)?;
    recheck_containment(&sidecar, path, &mesh_bodies(&robot)?)?;
    for p in &sidecar.allowed_pairs {
        if let Some(missing) = [&p.a, &p.b]
            .into_iter()
            .find(|l| robot.link_index(l).is_none())
        {
            return Err(FittedError::UnknownLink {
                path: path.to_path_buf(),
                a: p.a.clone(),
                b: p.b.clone(),
                missing: missing.clone(),
                links: robot.links.join(", "),
            });
        }
    }
    let mut robot = with_shapes(robot, &sidecar);
    robot.ssv_origin = SsvOrigin::Sidecar {
        path: path.to_path_buf(),
        shapes: figures(&sidecar),
    };
    Ok(robot)
}

/// Fits a robot with meshes on load (the defaults of `workcell fit`: [`FitOptions::default`],
/// [`DEFAULT_SELF_CHECK`]); the same SSVs and pairs as its sidecar. No meshes: unchanged.
pub fn fit_on_load(robot: Robot) -> Result<Robot, FittedError> {
    if robot.meshes.is_empty() {
        return Ok(robot);
    }
    let started = std::time::Instant::now();
    let sidecar = fit_sidecar(&robot, &FitOptions::default(), &DEFAULT_SELF_CHECK)?;
    let mut robot = with_shapes(robot, &sidecar);
    robot.ssv_origin = SsvOrigin::FittedOnLoad {
        links: mesh_bodies(&robot)?.len(),
        elapsed_ms: started.elapsed().as_secs_f64() * 1e3,
        shapes: figures(&sidecar),
    };
    Ok(robot)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three z joints at the origin chain; `base_link` a ball of 0.3 m. `link_2`'s ball sits on
    /// the common axis 0.1 m up, so it overlaps the base ball at every configuration;
    /// `link_3`'s ball (r 0.2) is 0.25 m off its axis at 0.3 m: its centre is 0.05 m from the
    /// base centre at zero (overlap) and 0.55 m at q3 = π (0.05 m clear: more than the margin).
    const URDF: &str = r#"<?xml version="1.0"?>
<robot name="three">
  <link name="base_link"><collision><geometry><sphere radius="0.3"/></geometry></collision></link>
  <link name="link_1"><collision><origin xyz="1 0 0"/><geometry><sphere radius="0.05"/></geometry></collision></link>
  <link name="link_2"><collision><origin xyz="0 0 0.1"/><geometry><sphere radius="0.2"/></geometry></collision></link>
  <link name="link_3"><collision><origin xyz="-0.25 0 0"/><geometry><sphere radius="0.2"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="link_1"/><axis xyz="0 0 1"/><limit lower="-3.14159" upper="3.14159" velocity="1" effort="0"/></joint>
  <joint name="j2" type="revolute"><parent link="link_1"/><child link="link_2"/><axis xyz="0 0 1"/><limit lower="-3.14159" upper="3.14159" velocity="1" effort="0"/></joint>
  <joint name="j3" type="revolute"><parent link="link_2"/><child link="link_3"/><origin xyz="0.3 0 0"/><axis xyz="0 0 1"/><limit lower="-3.14159" upper="3.14159" velocity="1" effort="0"/></joint>
</robot>
"#;

    fn robot() -> Robot {
        Robot::from_text(Path::new("three.urdf"), URDF).expect("the test robot loads")
    }

    #[test]
    fn only_the_pair_that_overlaps_everywhere_is_allowed_by_design() {
        let robot = robot();
        let pairs = overlap_by_design(&robot, &DEFAULT_SELF_CHECK);
        let names: Vec<(&str, &str, &str)> = pairs
            .iter()
            .map(|p| (p.a.as_str(), p.b.as_str(), p.reason.as_str()))
            .collect();
        assert_eq!(names, [("base_link", "link_2", OVERLAP_BY_DESIGN)]);
        // Deterministic, and a seed that samples nothing keeps every pair overlapping at zero.
        assert_eq!(pairs, overlap_by_design(&robot, &DEFAULT_SELF_CHECK));
        let none = SelfCheck {
            samples: 0,
            ..DEFAULT_SELF_CHECK
        };
        let zero_only: Vec<_> = overlap_by_design(&robot, &none)
            .into_iter()
            .map(|p| (p.a, p.b))
            .collect();
        assert_eq!(
            zero_only,
            [
                ("base_link".to_string(), "link_2".to_string()),
                ("base_link".to_string(), "link_3".to_string())
            ]
        );
    }

    #[test]
    fn a_robot_without_meshes_is_unchanged_by_fit_on_load() {
        let robot = robot();
        let fitted = fit_on_load(robot.clone()).expect("no meshes");
        assert_eq!(fitted.shapes, robot.shapes);
        assert_eq!(fitted.ssv_origin, SsvOrigin::Primitives);
        assert!(fitted.ssv_origin.notice("three").is_none());
    }

    #[test]
    fn the_sample_stream_is_splitmix64() {
        // First outputs of SplitMix64 seeded with 0 (the reference implementation's values).
        let mut r = SplitMix64(0);
        assert_eq!(r.next(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(r.next(), 0x6E78_9E6A_A1B9_65F4);
    }
}
