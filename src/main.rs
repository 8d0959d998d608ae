//! The `groan` command line: the edge where errors become messages and exit codes. The
//! subcommands live in `cli/`, one file each.

mod cli;

use clap::Parser;

fn main() {
    let cli = cli::Cli::parse();
    if let Err(e) = cli::dispatch(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
