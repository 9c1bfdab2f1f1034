//! The `shaftslam` binary: `run` a case or a `sustained` slamming run from the command line, or
//! `serve` the HTTP API.

use std::path::PathBuf;
use std::process::ExitCode;

const USAGE: &str = "usage: shaftslam run CASE.json|-\n       shaftslam sustained RUN.json|-\n       shaftslam serve [--config FILE] [--bind ADDR]";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.iter().any(|a| a == "--help" || a == "-h") && args.first().map(String::as_str) != Some("serve") {
        println!("{USAGE}");
        return ExitCode::SUCCESS;
    }
    match args.first().map(String::as_str) {
        Some("run") if args.len() == 2 => shaftslam::cli::run(&PathBuf::from(&args[1])),
        Some("sustained") if args.len() == 2 => shaftslam::cli::sustained(&PathBuf::from(&args[1])),
        Some("serve") => shaftslam::service::serve_command(&args[1..]),
        _ => {
            eprintln!("{USAGE}");
            ExitCode::from(2)
        }
    }
}
