//! Command-line types only (clap). Help text comes from the doc comments.

// clap turns doc comments into `--help` text verbatim: the items without one have no help text
// today, documenting them would change the CLI's output (issue 8: no output changes), and
// backticks from `doc_markdown` would be printed literally.
#![allow(missing_docs, clippy::doc_markdown)]

use std::path::PathBuf;

use clap::{Parser, Subcommand};

/// Plan collision-free, coordinated paths for several industrial arms sharing one workcell, and
/// prove them contact-free.
///
/// Exit codes: 0 ok, 1 error (bad input, unusable scene), 2 usage, 3 no path found,
/// 4 verification failed.
#[derive(Debug, Parser)]
#[command(name = "workcell", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Load and validate a scene; report limits, obstacles, and each arm's clearances and
    /// singularity measures at its start and goal. Exit 0 if the scene is usable, 1 if not.
    Check(CheckArgs),
    /// Forward kinematics, world-frame link SSVs, Jacobian and singularity measures of one robot
    /// model at one configuration (base at the world origin).
    Inspect(InspectArgs),
    /// Fit SSVs to a URDF robot's collision meshes, prove each contains its mesh, find the
    /// link pairs that overlap by design, and write the sidecar (ROBOT.ssv.toml) that scenes
    /// name with `ssv = "..."`. Prints a table per link and piece.
    Fit(FitArgs),
    /// Plan coordinated, certified paths for every arm of a scene (the paper's two-step
    /// strategy) and write them as a JSON plan. Exit 3 when no path is found.
    Plan(PlanArgs),
    /// Run BFS, A* and LPA* on the same scene and print the paper's Table 2.
    Compare(CompareArgs),
    /// Replay a plan in Rapier (f64) and prove it contact-free: zero contacts and every SSV
    /// clearance at least the margin. Exit 0 pass, 4 failed (the first contact or violation is
    /// named), 1 when the plan does not belong to the scene.
    Verify(VerifyArgs),
    /// Plan (LPA*, writes the plan) and then verify it.
    Run(RunArgs),
    /// Verify every (scene, plan) entry of a manifest on all local cores, or one shard of it;
    /// one JUnit file (a suite per entry) and a JSON summary. Exit code: the worst over the
    /// entries run, 4 (failed) > 3 (no path) > 1 (entry error) > 0; 1 also for a bad manifest.
    VerifyBatch(VerifyBatchArgs),
    /// Merge the JUnit files of verify-batch shards into the file the unsharded run writes
    /// (suites in manifest order, totals recomputed); refuses overlapping or missing shards.
    /// Exit code: the worst exit_code of the merged entries (4 > 3 > 1 > 0); 1 when the files
    /// cannot be merged.
    MergeJunit(MergeJunitArgs),
}

#[derive(Debug, clap::Args)]
pub struct VerifyBatchArgs {
    /// Batch manifest (TOML): `[[entry]]` tables with `scene`, `plan` and optional `name`,
    /// `mode`, `min_clearance_mm`, `dt`, `max_steps` (paths relative to the manifest).
    pub manifest: PathBuf,
    /// Run only entries i with i mod COUNT == INDEX (0-based, manifest order). Default: from
    /// WORKCELL_SHARD=INDEX/COUNT, JOB_COMPLETION_INDEX (Kubernetes Indexed Job, count from
    /// --shard-count or WORKCELL_SHARD_COUNT) or SLURM_ARRAY_TASK_ID/_COUNT/_MIN/_STEP;
    /// otherwise every entry.
    #[arg(long, value_name = "INDEX/COUNT", value_parser = parse_shard)]
    pub shard: Option<crate::batch::Shard>,
    /// Shard count when the index comes from JOB_COMPLETION_INDEX (the Job's completions).
    #[arg(long, value_name = "COUNT",
          value_parser = clap::value_parser!(u32).range(1..=crate::batch::MAX_ENTRIES as i64))]
    pub shard_count: Option<u32>,
    /// Entries verified at once (default: every available core; at most 1024). Each replay is
    /// single-threaded; the outputs are identical for every count.
    #[arg(long, allow_negative_numbers = true, value_parser = clap::value_parser!(u16).range(1..=1024))]
    pub threads: Option<u16>,
    /// Write the JUnit file: one suite per entry run, in manifest order.
    #[arg(long, value_name = "OUT.xml")]
    pub junit: Option<PathBuf>,
    /// Write the JSON summary: every entry run (outcome, exit code, clearances, first
    /// failure) and the totals.
    #[arg(long, value_name = "OUT.json")]
    pub json: Option<PathBuf>,
    /// Print only the entries that did not pass and the totals line (no per-entry progress on
    /// stderr).
    #[arg(long, short)]
    pub quiet: bool,
}

/// `--shard INDEX/COUNT`.
fn parse_shard(s: &str) -> Result<crate::batch::Shard, String> {
    crate::batch::Shard::parse(s)
}

#[derive(Debug, clap::Args)]
pub struct MergeJunitArgs {
    /// The merged JUnit file.
    #[arg(value_name = "OUT.xml")]
    pub out: PathBuf,
    /// The shards' JUnit files (any order).
    #[arg(value_name = "IN.xml", required = true)]
    pub inputs: Vec<PathBuf>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ModeArg {
    /// Kinematic multibody joints follow the plan exactly.
    Kinematic,
    /// Dynamic multibodies under gravity, driven by position motors.
    Servo,
}

impl From<ModeArg> for crate::sim::Mode {
    fn from(m: ModeArg) -> Self {
        match m {
            ModeArg::Kinematic => crate::sim::Mode::Kinematic,
            ModeArg::Servo => crate::sim::Mode::Servo,
        }
    }
}

#[derive(Debug, Clone, clap::Args)]
pub struct ReplayArgs {
    #[arg(long, value_enum, default_value = "kinematic")]
    pub mode: ModeArg,
    /// Required clearance (mm) instead of the scene's safety margin.
    #[arg(long, value_name = "MM", allow_hyphen_values = true)]
    pub min_clearance_mm: Option<f64>,
    /// Physics step (s).
    #[arg(long, value_name = "S", default_value_t = crate::sim::DEFAULT_DT_S, allow_negative_numbers = true)]
    pub dt: f64,
    /// Most physics steps the replay may take (plan duration / dt); a longer replay is refused
    /// (exit 1) before it starts.
    #[arg(long, value_name = "N", default_value_t = crate::sim::DEFAULT_MAX_STEPS)]
    pub max_steps: u64,
    /// Most memory (MB) the MCAP trace and the --plot histories may hold during the replay
    /// (estimated from the step count before it starts).
    #[arg(long, value_name = "MB", default_value_t = crate::sim::DEFAULT_MAX_TRACE_MB)]
    pub max_trace_mb: u64,
    /// Also write the full result as JSON.
    #[arg(long, value_name = "FILE.json")]
    pub report: Option<PathBuf>,
    /// Also write a JUnit XML file (one test case per check: contacts, clearance, model).
    #[arg(long, value_name = "FILE.xml")]
    pub junit: Option<PathBuf>,
    /// Also write an MCAP trace for Foxglove (protobuf with Foxglove's schemas, zstd chunks):
    /// /scene (link and obstacle SSVs, nearest-pair and contact markers), /tf (link frames at
    /// --tf-hz), /clearance/CLASS and /joints/ARM (every sample), /contacts (log), and with
    /// C-spaces /cspace/ARM; open it with the layout foxglove/workcell.json.
    #[arg(long, value_name = "FILE.mcap")]
    pub mcap: Option<PathBuf>,
    /// Rate (Hz of replay time) at which the trace's /tf link frames are written; 0 writes
    /// every physics sample. Clearances and joints are written at every sample regardless.
    #[arg(long, value_name = "HZ", default_value_t = crate::record::mcap::DEFAULT_TF_HZ, allow_negative_numbers = true)]
    pub tf_hz: f64,
    /// Also write the clearance plot: the histories (per pair class and arm) over the whole
    /// run and zoomed on 0 to ~3x the required clearance, minima, contacts and first failure
    /// marked. SVG, or PNG when FILE ends in `.png`.
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    pub plot: Option<PathBuf>,
}

#[derive(Debug, clap::Args)]
pub struct VerifyArgs {
    /// Scene file (TOML) the plan was made for.
    pub scene: PathBuf,
    /// Plan file written by `workcell plan`.
    #[arg(long, value_name = "PLAN.json")]
    pub plan: PathBuf,
    #[command(flatten)]
    pub replay: ReplayArgs,
    /// Also put each arm's Cartesian C-space (TCP of every free node, thinned onto a 20 mm
    /// voxel grid above 100 000 points) into the --mcap trace as /cspace/ARM; builds the
    /// C-spaces first (0.5 s for both arms of the paper scene on 2 cores). `run` always includes them.
    #[arg(long, requires = "mcap")]
    pub mcap_cspace: bool,
    /// Print only the verdict line.
    #[arg(long, short)]
    pub quiet: bool,
    #[command(flatten)]
    pub packages: PackageArgs,
}

#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Scene file (TOML). Default: scenes/paper_workcell.toml.
    pub scene: Option<PathBuf>,
    /// Where to write the plan. Default: plan.json.
    #[arg(long, default_value = "plan.json")]
    pub out: PathBuf,
    /// Do not write the MCAP trace (by default `run` writes it next to the plan, as
    /// `<plan>.mcap`, unless `--mcap` names another file).
    #[arg(long)]
    pub no_mcap: bool,
    /// Coordination strategy: `replan` (the paper), `schedule` (arms wait on their step-1
    /// paths) or `auto` (`schedule`, else `replan` then `schedule`).
    #[arg(long, value_enum, default_value = "auto")]
    pub strategy: StrategyArg,
    #[command(flatten)]
    pub replay: ReplayArgs,
    #[command(flatten)]
    pub planning: PlanningArgs,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum AlgorithmArg {
    Bfs,
    Astar,
    Lpastar,
}

impl From<AlgorithmArg> for crate::coordination::Algorithm {
    fn from(a: AlgorithmArg) -> Self {
        match a {
            AlgorithmArg::Bfs => crate::coordination::Algorithm::Bfs,
            AlgorithmArg::Astar => crate::coordination::Algorithm::AStar,
            AlgorithmArg::Lpastar => crate::coordination::Algorithm::LpaStar,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum StrategyArg {
    /// The paper's strategy: remove conflicting regions and replan.
    Replan,
    /// Keep the step-1 paths and choose when each arm moves (arms wait).
    Schedule,
    /// Prioritized planning in configuration space-time (arms one after another, waits
    /// allowed, the earlier arms moving obstacles).
    Priority,
    /// `schedule`; if no schedule exists, `replan` and then schedule the replanned paths; if
    /// `replan` fails too, `priority`.
    Auto,
}

impl From<StrategyArg> for crate::coordination::Strategy {
    fn from(s: StrategyArg) -> Self {
        match s {
            StrategyArg::Replan => crate::coordination::Strategy::Replan,
            StrategyArg::Schedule => crate::coordination::Strategy::Schedule,
            StrategyArg::Priority => crate::coordination::Strategy::Priority,
            StrategyArg::Auto => crate::coordination::Strategy::Auto,
        }
    }
}

/// `compare --strategy`: one strategy, or every one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CompareStrategyArg {
    /// The paper's strategy.
    Replan,
    /// Schedule on the step-1 paths.
    Schedule,
    /// Prioritized planning in configuration space-time.
    Priority,
    /// `schedule`, then `replan`, then `priority`.
    Auto,
    /// Every strategy: one row per strategy and algorithm.
    All,
}

#[derive(Debug, clap::Args)]
pub struct PlanningArgs {
    /// Replanning rounds before giving up (each round lets every arm replan once; at most
    /// 10 000: every round is a search over each arm's C-space).
    #[arg(long, default_value_t = 200, allow_negative_numbers = true, value_parser = parse_max_rounds)]
    pub max_rounds: usize,
    /// Threads for building each C-space and for the arms' step-1 searches, one arm per thread
    /// (default: every available core; at most 1024). The results are identical for every count.
    #[arg(long, allow_negative_numbers = true, value_parser = clap::value_parser!(u16).range(1..=1024))]
    pub threads: Option<u16>,
    /// Most C-space nodes per arm (lattice values of the planning joints multiplied); a larger
    /// C-space is refused (exit 1) before anything is allocated. About 72 bytes per node while
    /// planning.
    #[arg(long, value_name = "N", default_value_t = crate::cspace::DEFAULT_MAX_NODES, allow_negative_numbers = true,
          value_parser = clap::value_parser!(u64).range(1..=u64::from(u32::MAX)))]
    pub max_nodes: u64,
    /// No progress bars on stderr.
    #[arg(long, short)]
    pub quiet: bool,
    #[command(flatten)]
    pub packages: PackageArgs,
}

/// Where `package://NAME/...` mesh URIs of URDF robots are found.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct PackageArgs {
    /// Directory of ROS package NAME for `package://NAME/...` mesh URIs (repeatable). Looked
    /// up before the scene's packages table and ROS_PACKAGE_PATH.
    #[arg(long = "package-path", value_name = "NAME=DIR", value_parser = parse_package_path)]
    pub package_path: Vec<(String, PathBuf)>,
}

impl PackageArgs {
    /// The mesh sources: these directories, then `ROS_PACKAGE_PATH`.
    pub fn sources(&self) -> crate::robot::mesh::MeshSources {
        crate::robot::mesh::MeshSources::from_env().with_cli(&self.package_path)
    }
}

/// `--package-path NAME=DIR`: a non-empty name without `/` and a non-empty directory.
fn parse_package_path(s: &str) -> Result<(String, PathBuf), String> {
    match s.split_once('=') {
        Some((name, dir)) if !name.trim().is_empty() && !name.contains('/') && !dir.is_empty() => {
            Ok((name.to_string(), PathBuf::from(dir)))
        }
        _ => Err(format!(
            "`{s}` is not NAME=DIR (a package name without `/`, `=`, then its directory)"
        )),
    }
}

/// `--max-rounds`: 1 to 10 000.
fn parse_max_rounds(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if (1..=10_000).contains(&n) => Ok(n),
        _ => Err(format!("`{s}` is not a round count from 1 to 10000")),
    }
}

#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// Scene file (TOML). Default: scenes/paper_workcell.toml.
    pub scene: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "lpastar")]
    pub algorithm: AlgorithmArg,
    /// Coordination strategy: `replan` (the paper), `schedule` (arms wait on their step-1
    /// paths) or `auto` (`schedule`, else `replan` then `schedule`).
    #[arg(long, value_enum, default_value = "auto")]
    pub strategy: StrategyArg,
    /// Where to write the plan. Default: plan.json.
    #[arg(long, default_value = "plan.json")]
    pub out: PathBuf,
    /// Also export each arm's Cartesian C-space as a PLY point cloud into this directory
    /// (`DIR/<arm>.ply`; created if missing, its parent must exist).
    #[arg(long, value_name = "DIR")]
    pub cspace_out: Option<PathBuf>,
    /// Also draw the coordination diagram as an SVG: blocked and deadlock cells of the two
    /// arms' paths, the chosen schedule and the both-move diagonal. With more than two arms one
    /// file per pair, named FILE-A-B.svg (A and B the arm names).
    #[arg(long, value_name = "FILE.svg")]
    pub diagram: Option<PathBuf>,
    #[command(flatten)]
    pub planning: PlanningArgs,
}

#[derive(Debug, clap::Args)]
pub struct CompareArgs {
    /// Scene file (TOML). Default: scenes/paper_workcell.toml.
    pub scene: Option<PathBuf>,
    /// Print one JSON document on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Compare coordination strategies too: one row per strategy and algorithm (success,
    /// makespan, waits, path lengths, nodes, time). Without it: the paper's Table 2 (`replan`).
    #[arg(long, value_enum)]
    pub strategy: Option<CompareStrategyArg>,
    #[command(flatten)]
    pub planning: PlanningArgs,
}

#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// Scene file (TOML). Default: scenes/paper_workcell.toml.
    pub scene: Option<PathBuf>,
    /// As for `plan`: the scene is usable only if every arm's C-space fits in this many nodes.
    #[arg(long, value_name = "N", default_value_t = crate::cspace::DEFAULT_MAX_NODES,
          value_parser = clap::value_parser!(u64).range(1..=u64::from(u32::MAX)))]
    pub max_nodes: u64,
    /// Print one JSON document on stdout instead of text.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub packages: PackageArgs,
}

#[derive(Debug, clap::Args)]
pub struct InspectArgs {
    /// Robot model: a `.dh.toml` or `.urdf` file.
    pub robot: PathBuf,
    /// Joint angles in degrees, comma-separated, one per joint (e.g. `0,-40,-120,0,30,0`).
    #[arg(long, value_name = "J1,...,JN", allow_hyphen_values = true)]
    pub joints_deg: String,
    /// Singularity threshold (dimensionless, see README).
    #[arg(long, default_value_t = crate::scene::DEFAULT_SINGULARITY_THRESHOLD, allow_negative_numbers = true)]
    pub singularity_threshold: f64,
    /// Print one JSON document on stdout instead of text.
    #[arg(long)]
    pub json: bool,
    /// The robot's SSV sidecar (written by `workcell fit`); without it a robot with collision
    /// meshes is fitted on load.
    #[arg(long, value_name = "FILE.ssv.toml")]
    pub ssv: Option<PathBuf>,
    #[command(flatten)]
    pub packages: PackageArgs,
}

#[derive(Debug, clap::Args)]
pub struct FitArgs {
    /// Robot model: a `.urdf` file with mesh collision geometry.
    pub robot: PathBuf,
    /// Where to write the sidecar (TOML), e.g. ROBOT.ssv.toml.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// At most K SSVs per link (1 to 64); with K >= 2 a link is split into slabs along its
    /// principal axis when that saves --split-gain of the volume.
    #[arg(long, value_name = "K", default_value_t = 1, allow_negative_numbers = true, value_parser = parse_max_per_link)]
    pub max_per_link: usize,
    /// A split is kept only when it cuts the link's total SSV volume by at least this
    /// fraction (>= 0 and < 1).
    #[arg(long, value_name = "G", default_value_t = crate::geometry::fit::DEFAULT_SPLIT_GAIN, allow_negative_numbers = true, value_parser = parse_split_gain)]
    pub split_gain: f64,
    #[command(flatten)]
    pub packages: PackageArgs,
}

/// `--max-per-link`: 1 to the sidecar's limit.
fn parse_max_per_link(s: &str) -> Result<usize, String> {
    let max = crate::robot::MAX_PIECES_PER_LINK;
    match s.parse::<usize>() {
        Ok(n) if (1..=max).contains(&n) => Ok(n),
        _ => Err(format!(
            "`{s}` is not a whole number of SSVs per link from 1 to {max}"
        )),
    }
}

/// `--split-gain`: a fraction in [0, 1).
fn parse_split_gain(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(g) if (0.0..1.0).contains(&g) => Ok(g),
        _ => Err(format!("`{s}` is not a fraction >= 0 and < 1")),
    }
}
