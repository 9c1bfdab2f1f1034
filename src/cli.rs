//! `shaftslam run CASE.json` — one case from a file (or `-` for standard input) to the result
//! document on standard output. The same document types and normalisation as the HTTP API, so
//! a case that works with curl works here and vice versa.

use std::io::Read;
use std::path::Path;
use std::process::ExitCode;

use crate::case::{Case, Limits};
use crate::result::simulate;

/// Exit status for input that is not a valid case.
const EXIT_INVALID: u8 = 2;
/// Exit status for a valid case whose event could not be completed.
const EXIT_SIMULATION: u8 = 3;

/// Runs the case at `path` (`-`: standard input) and prints the result or the problems.
pub fn run(path: &Path) -> ExitCode {
    let text = if path.as_os_str() == "-" {
        let mut text = String::new();
        match std::io::stdin().read_to_string(&mut text) {
            Ok(_) => text,
            Err(e) => return fail(EXIT_INVALID, &format!("cannot read standard input: {e}")),
        }
    } else {
        match std::fs::read_to_string(path) {
            Ok(text) => text,
            Err(e) => return fail(EXIT_INVALID, &format!("cannot read {}: {e}", path.display())),
        }
    };
    let case: Case = match serde_json::from_str(&text) {
        Ok(case) => case,
        Err(e) => return fail(EXIT_INVALID, &format!("not a valid case document: {e}")),
    };
    let normalised = match case.normalise(&Limits::default()) {
        Ok(n) => n,
        Err(invalid) => return fail(EXIT_INVALID, &format!("invalid case:\n{invalid}")),
    };
    match simulate(&normalised) {
        Ok(result) => {
            println!("{}", serde_json::to_string_pretty(&result).expect("results always serialise"));
            ExitCode::SUCCESS
        }
        Err(e) => fail(EXIT_SIMULATION, &e.to_string()),
    }
}

fn fail(code: u8, message: &str) -> ExitCode {
    eprintln!("shaftslam: {message}");
    ExitCode::from(code)
}
