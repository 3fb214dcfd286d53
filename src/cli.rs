//! Command-line types only (clap). Help text comes from the doc comments.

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
}

#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// Scene file (TOML). Default: scenes/paper_workcell.toml.
    pub scene: Option<PathBuf>,
    /// Print one JSON document on stdout instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, clap::Args)]
pub struct InspectArgs {
    /// Robot model: a `.dh.toml` or `.urdf` file.
    pub robot: PathBuf,
    /// Joint angles in degrees, comma-separated, one per joint (e.g. `0,-40,-120,0,30,0`).
    #[arg(long, value_name = "J1,...,JN", allow_hyphen_values = true)]
    pub joints_deg: String,
    /// Singularity threshold (dimensionless, see README).
    #[arg(long, default_value_t = crate::scene::DEFAULT_SINGULARITY_THRESHOLD)]
    pub singularity_threshold: f64,
    /// Print one JSON document on stdout instead of text.
    #[arg(long)]
    pub json: bool,
}
