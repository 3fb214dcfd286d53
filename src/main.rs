use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    // clap exits by itself with 2 on usage errors and 0 for --help/--version.
    let cli = workcell::cli::Cli::parse();
    match workcell::commands::run(cli) {
        Ok(outcome) => ExitCode::from(outcome.exit_code()),
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::from(1)
        }
    }
}
