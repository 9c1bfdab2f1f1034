//! `shaftslam run CASE.json` — one case from a file (or `-` for standard input) to the result
//! document on standard output. The same document types and normalisation as the HTTP API, so
//! a case that works with curl works here and vice versa.
//!
//! `shaftslam sustained RUN.json` — the same for a sustained-slamming run (sustained.md):
//! invalid input prints every field with its allowed range and exits 2; a run that exceeds a
//! bound (contacts, steps, work, a contact's span limit) exits 3 naming the bound.

use std::io::Read;
use std::path::Path;
use std::process::ExitCode;

use crate::case::{Case, InvalidCase, Limits};
use crate::result::simulate;
use crate::sustained::{SustainedLimits, SustainedRequest};

/// Exit status for input that is not a valid case.
const EXIT_INVALID: u8 = 2;
/// Exit status for a valid case whose event could not be completed.
const EXIT_SIMULATION: u8 = 3;
/// Exit status when the result could not be written (a full disk, say).
const EXIT_OUTPUT: u8 = 4;

/// The text of `path` (`-`: standard input).
fn read(path: &Path) -> Result<String, ExitCode> {
    if path.as_os_str() == "-" {
        let mut text = String::new();
        match std::io::stdin().read_to_string(&mut text) {
            Ok(_) => Ok(text),
            Err(e) => Err(fail(EXIT_INVALID, &format!("cannot read standard input: {e}"))),
        }
    } else {
        std::fs::read_to_string(path)
            .map_err(|e| fail(EXIT_INVALID, &format!("cannot read {}: {e}", path.display())))
    }
}

/// Runs the sustained-slamming request at `path` (`-`: standard input) and prints the result
/// document or the problems.
pub fn sustained(path: &Path) -> ExitCode {
    let text = match read(path) {
        Ok(text) => text,
        Err(code) => return code,
    };
    let request: SustainedRequest = match serde_json::from_str(&text) {
        Ok(request) => request,
        Err(e) => return fail(EXIT_INVALID, &format!("not a valid sustained-slamming document: {e}")),
    };
    let normalised = match crate::sustained::normalise(&request, &SustainedLimits::default()) {
        Ok(n) => n,
        Err(errors) => {
            return fail(
                EXIT_INVALID,
                &format!("invalid sustained-slamming request:\n{}", InvalidCase { errors }),
            )
        }
    };
    match crate::sustained::simulate(&normalised, &|_| true) {
        Ok(result) => {
            print_document(&serde_json::to_string_pretty(&result).expect("results always serialise"))
        }
        Err(e) => fail(EXIT_SIMULATION, &e.to_string()),
    }
}

/// Runs the case at `path` (`-`: standard input) and prints the result or the problems.
pub fn run(path: &Path) -> ExitCode {
    let text = match read(path) {
        Ok(text) => text,
        Err(code) => return code,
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
            print_document(&serde_json::to_string_pretty(&result).expect("results always serialise"))
        }
        Err(e) => fail(EXIT_SIMULATION, &e.to_string()),
    }
}

/// Writes `document` and a newline to standard output. A reader that has gone (`| head`) ends
/// the program quietly with success, as other filters do; any other write error is reported.
/// (`println!` would panic on either.)
fn print_document(document: &str) -> ExitCode {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{document}").and_then(|()| out.flush()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
        Err(e) => fail(EXIT_OUTPUT, &format!("cannot write the result: {e}")),
    }
}

fn fail(code: u8, message: &str) -> ExitCode {
    eprintln!("shaftslam: {message}");
    ExitCode::from(code)
}
