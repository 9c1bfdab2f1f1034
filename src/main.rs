use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "shaftslam", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Serve the HTTP API (settings: config/default.toml, SHAFTSLAM__SECTION__KEY, flags).
    Serve(shaftslam::service::ServeArgs),
}

fn main() -> ExitCode {
    match Cli::parse().command {
        Command::Serve(args) => match shaftslam::service::run(&args) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("shaftslam serve: {e}");
                ExitCode::FAILURE
            }
        },
    }
}
