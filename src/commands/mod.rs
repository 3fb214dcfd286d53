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

/// Loads a scene (default: the paper's cell) and refuses it when its start or goal is unusable.
pub(crate) fn load_usable_scene(
    path: Option<&std::path::Path>,
) -> anyhow::Result<crate::scene::Scene> {
    use anyhow::Context as _;
    let path = path.unwrap_or(std::path::Path::new(crate::scene::DEFAULT_SCENE));
    let scene = crate::scene::Scene::load(path).context("cannot load the scene")?;
    let (_, problems) = crate::scene::endpoint_reports(&scene)?;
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
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get().min(2)))
            .max(1),
        progress: !args.quiet && std::io::stderr().is_terminal(),
    };
    (0..scene.arms.len())
        .map(|i| {
            crate::cspace::CSpace::build(scene, i, &options).with_context(|| {
                format!("cannot build the C-space of arm `{}`", scene.arms[i].name)
            })
        })
        .collect()
}
