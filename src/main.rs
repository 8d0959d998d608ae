//! The `groan` command line: the edge where errors become messages and exit codes
//! (`cli/exit.rs` lists them). The subcommands live in `cli/`, one file each.

mod cli;

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = cli::Cli::parse();
    match cli::dispatch(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            let code = cli::exit::code(&e);
            if code == cli::exit::INTERRUPTED {
                eprintln!("stopped: {e:#}");
            } else {
                eprintln!("error: {e:#}");
            }
            std::process::ExitCode::from(code)
        }
    }
}
