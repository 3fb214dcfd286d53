//! The only orchestration layer: one file per subcommand, each turning parsed arguments into
//! calls on the library layers and rendering the result. `main` maps the `Outcome` to an exit code.

pub mod check;
pub mod compare;
pub mod inspect;
pub mod plan;
pub mod run;
pub mod verify;

/// What a command concluded. Errors (bad input, I/O) are `anyhow::Error`s, not outcomes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    Success,
    /// The input is well-formed but cannot be used (e.g. a start in collision); reasons printed.
    Unusable,
    NoPath,
    VerificationFailed,
}

impl Outcome {
    pub fn exit_code(self) -> u8 {
        match self {
            Outcome::Success => 0,
            Outcome::Unusable => 1,
            Outcome::NoPath => 3,
            Outcome::VerificationFailed => 4,
        }
    }
}

/// Runs one parsed command line.
pub fn run(cli: crate::cli::Cli) -> anyhow::Result<Outcome> {
    match cli.command {
        crate::cli::Command::Check(args) => check::run(&args),
        crate::cli::Command::Inspect(args) => inspect::run(&args),
        crate::cli::Command::Plan(args) => plan::run(&args),
        crate::cli::Command::Compare(args) => compare::run(&args),
        crate::cli::Command::Verify(args) => verify::run(&args),
        crate::cli::Command::Run(args) => run::run(&args),
    }
}

/// Everything that makes a loaded scene unusable for the planner, shared by `check` (which
/// reports it) and `plan`, `run`, `compare` (which refuse to start): clearances and singularity
/// at each start and goal, and then, before anything is allocated, each arm's C-space size
/// against `max_nodes`, its lattice, and whether its start and goal nodes are free by the
/// C-space's margins (reported only where the plain clearance check found nothing).
pub(crate) fn readiness(
    scene: &crate::scene::Scene,
    max_nodes: u64,
) -> anyhow::Result<(
    Vec<crate::scene::EndpointReport>,
    Vec<crate::scene::Problem>,
)> {
    let (reports, mut problems) = crate::scene::endpoint_reports(scene)?;
    for b in crate::cspace::preflight_scene(scene, max_nodes) {
        if !problems.iter().any(|p| p.at() == b.at()) {
            problems.push(b);
        }
    }
    Ok((reports, problems))
}

/// Loads a scene (default: the paper's cell) and refuses it when [`readiness`] finds a problem.
pub(crate) fn load_usable_scene(
    path: Option<&std::path::Path>,
    max_nodes: u64,
) -> anyhow::Result<crate::scene::Scene> {
    use anyhow::Context as _;
    let path = path.unwrap_or(std::path::Path::new(crate::scene::DEFAULT_SCENE));
    let scene = crate::scene::Scene::load(path).context("cannot load the scene")?;
    let (_, problems) = readiness(&scene, max_nodes)?;
    if !problems.is_empty() {
        let list: Vec<String> = problems.iter().map(|p| format!("  {p}")).collect();
        anyhow::bail!(
            "the scene is not usable ({}):\n{}",
            scene.path.display(),
            list.join("\n")
        );
    }
    Ok(scene)
}

/// Builds every arm's C-space, with a progress bar when asked and stderr is a terminal.
pub(crate) fn build_cspaces(
    scene: &crate::scene::Scene,
    args: &crate::cli::PlanningArgs,
) -> anyhow::Result<Vec<crate::cspace::CSpace>> {
    use anyhow::Context as _;
    use std::io::IsTerminal as _;
    let options = crate::cspace::BuildOptions {
        threads: args
            .threads
            .map_or_else(crate::cspace::default_threads, usize::from)
            .max(1),
        progress: !args.quiet && std::io::stderr().is_terminal(),
        max_nodes: args.max_nodes,
    };
    (0..scene.arms.len())
        .map(|i| {
            crate::cspace::CSpace::build(scene, i, &options).with_context(|| {
                format!("cannot build the C-space of arm `{}`", scene.arms[i].name)
            })
        })
        .collect()
}
