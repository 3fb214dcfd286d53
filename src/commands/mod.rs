//! The only orchestration layer: one file per subcommand, each turning parsed arguments into
//! calls on the library layers and rendering the result. `main` maps the `Outcome` to an exit code.

pub mod check;
pub mod inspect;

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
    }
}
