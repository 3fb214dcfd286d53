//! The only orchestration layer: one file per subcommand, each turning parsed arguments into
//! calls on the library layers and rendering the result. `main` maps the `Outcome` to an exit code.

pub mod batch;
pub mod check;
pub mod compare;
pub mod fit;
pub mod inspect;
pub mod merge_junit;
pub mod plan;
pub mod progress;
pub mod run;
pub mod verify;

/// What a command concluded. Errors (bad input, I/O) are `anyhow::Error`s, not outcomes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// The command did what it was asked; exit 0.
    Success,
    /// The input is well-formed but cannot be used (e.g. a start in collision); reasons printed.
    Unusable,
    /// No path was found; exit 3.
    NoPath,
    /// The verification failed; exit 4.
    VerificationFailed,
}

impl Outcome {
    /// The process exit code of this outcome.
    pub fn exit_code(self) -> u8 {
        match self {
            Outcome::Success => 0,
            Outcome::Unusable => 1,
            Outcome::NoPath => 3,
            Outcome::VerificationFailed => 4,
        }
    }
}

/// Set once stdout turned out to be a closed pipe: later text is dropped quietly.
static STDOUT_CLOSED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Writes `text` to stdout and flushes it. A closed pipe (`| head -c1`) is not an error: the
/// reader wanted no more, so the text is dropped and the command still ends with its own
/// outcome (a failed verification stays exit 4). Any other failure (`/dev/full`) is an error.
pub fn print_out(text: &str) -> anyhow::Result<()> {
    use std::io::Write as _;
    use std::sync::atomic::Ordering;
    if STDOUT_CLOSED.load(Ordering::Relaxed) {
        return Ok(());
    }
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {
            STDOUT_CLOSED.store(true, Ordering::Relaxed);
            Ok(())
        }
        Err(e) => Err(anyhow::Error::new(e).context("cannot write to stdout")),
    }
}

/// Writes `text` to stderr, ignoring failures: logs and progress must never stop a command.
pub fn print_err(text: &str) {
    use std::io::Write as _;
    let mut err = std::io::stderr().lock();
    let _ = err.write_all(text.as_bytes());
    let _ = err.flush();
}

/// True when `err` comes from a closed stdout pipe, which `main` treats as a quiet success.
pub fn is_broken_pipe(err: &anyhow::Error) -> bool {
    err.chain().any(|cause| {
        cause
            .downcast_ref::<std::io::Error>()
            .is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// The input files a scene was loaded from, for [`crate::record::output::OutputSet::new`]:
/// no output may overwrite the scene or a robot file it references.
pub(crate) fn scene_inputs(scene: &crate::scene::Scene) -> Vec<(String, &std::path::Path)> {
    let mut inputs = vec![("scene".to_string(), scene.path.as_path())];
    for arm in &scene.arms {
        inputs.push((
            format!("robot file of arm `{}`", arm.name),
            arm.robot_path.as_path(),
        ));
        if let crate::robot::fitted::SsvOrigin::Sidecar { path, .. } = &arm.robot.ssv_origin {
            inputs.push((format!("ssv sidecar of arm `{}`", arm.name), path.as_path()));
        }
        for m in &arm.robot.meshes {
            inputs.push((
                format!("mesh {} of arm `{}`", m.uri, arm.name),
                m.path.as_path(),
            ));
        }
    }
    inputs
}

/// Prints on stderr, per arm whose robot was fitted on load, how many links took how long and
/// that `workcell fit` writes a sidecar to skip it.
pub(crate) fn print_fit_notices(scene: &crate::scene::Scene) {
    for arm in &scene.arms {
        if let Some(notice) = arm.robot.ssv_origin.notice(&arm.robot.name) {
            print_err(&format!("arm `{}`: {notice}\n", arm.name));
        }
    }
}

/// Runs one parsed command line.
pub fn run(cli: crate::cli::Cli) -> anyhow::Result<Outcome> {
    match cli.command {
        crate::cli::Command::Check(args) => check::run(&args),
        crate::cli::Command::Inspect(args) => inspect::run(&args),
        crate::cli::Command::Fit(args) => fit::run(&args),
        crate::cli::Command::Plan(args) => plan::run(&args),
        crate::cli::Command::Compare(args) => compare::run(&args),
        crate::cli::Command::Verify(args) => verify::run(&args),
        crate::cli::Command::Run(args) => run::run(&args),
        crate::cli::Command::VerifyBatch(args) => batch::run(&args),
        crate::cli::Command::MergeJunit(args) => merge_junit::run(&args),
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
    Vec<crate::collision::EndpointReport>,
    Vec<crate::collision::Problem>,
)> {
    let (reports, mut problems) = crate::collision::endpoint_reports(scene)?;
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
    planning: &crate::cli::PlanningArgs,
) -> anyhow::Result<crate::scene::Scene> {
    use anyhow::Context as _;
    let path = path.unwrap_or(std::path::Path::new(crate::scene::DEFAULT_SCENE));
    let scene = crate::scene::Scene::load_with(path, &planning.packages.sources())
        .context("cannot load the scene")?;
    print_fit_notices(&scene);
    let (_, problems) = readiness(&scene, planning.max_nodes)?;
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

/// `--threads`, else every available core; at least 1. The C-space builds and the
/// coordination's per-arm work use it; their results are identical for every count.
pub(crate) fn threads(args: &crate::cli::PlanningArgs) -> usize {
    args.threads
        .map_or_else(crate::cspace::default_threads, usize::from)
        .max(1)
}

/// Builds every arm's C-space (all together, on one pool of workers), with a progress bar
/// when asked and stderr is a terminal.
pub(crate) fn build_cspaces(
    scene: &crate::scene::Scene,
    args: &crate::cli::PlanningArgs,
) -> anyhow::Result<Vec<crate::cspace::CSpace>> {
    use std::io::IsTerminal as _;
    let options = crate::cspace::BuildOptions {
        threads: threads(args),
        max_nodes: args.max_nodes,
    };
    let show_progress = !args.quiet && std::io::stderr().is_terminal();
    let mut bar = progress::CSpaceBar::new(show_progress);
    let built = crate::cspace::CSpace::build_all(scene, &options, &mut bar);
    bar.finish();
    built.map_err(|e| {
        let name = scene.arms.get(e.arm).map_or("?", |a| a.name.as_str());
        anyhow::Error::new(*e.source).context(format!("cannot build the C-space of arm `{name}`"))
    })
}
