//! The `workcell` binary: parses the command line and maps each command's outcome to an exit
//! code; all logic lives in the library (`workcell::commands`).

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    // clap exits by itself with 2 on usage errors and 0 for --help/--version.
    let cli = workcell::cli::Cli::parse();
    if let Err(err) = workcell::record::output::install_interrupt_cleanup() {
        workcell::commands::print_err(&format!(
            "warning: cannot install the SIGINT/SIGTERM handler, an interrupt may leave temp files: {err}\n"
        ));
    }
    match workcell::commands::run(cli) {
        Ok(outcome) => ExitCode::from(outcome.exit_code()),
        // The reader of our stdout went away: nothing left to say to anyone (as ripgrep does).
        Err(err) if workcell::commands::is_broken_pipe(&err) => ExitCode::from(0),
        Err(err) => {
            workcell::commands::print_err(&format!("error: {err:#}\n"));
            ExitCode::from(1)
        }
    }
}
