//! `flexloop`: the command-line tool. It only parses arguments, calls the
//! `plant` and `design` libraries, and renders their results; every error
//! reaches the user as one line on stderr with a non-zero exit code.

mod analyze;
mod args;
mod design_cmd;
mod export_cmd;
mod files;
mod render;
mod reproduce;
mod sweep_cmd;

use clap::Parser;
use std::process::ExitCode;

/// Exit code for bad input (arguments, files, parameters).
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code for a design that could not meet its specification.
pub const EXIT_INFEASIBLE: u8 = 3;

/// An error for the user: message and exit code.
#[derive(Debug)]
pub struct CliError {
    pub message: String,
    pub code: u8,
}

impl CliError {
    pub fn input(message: impl Into<String>) -> Self {
        CliError { message: message.into(), code: EXIT_BAD_INPUT }
    }
}

impl From<plant::PlantError> for CliError {
    fn from(e: plant::PlantError) -> Self {
        CliError::input(e.to_string())
    }
}

fn main() -> ExitCode {
    // A panic is a bug; still, show one line instead of a backtrace.
    std::panic::set_hook(Box::new(|info| {
        eprintln!("flexloop: internal error: {info}");
    }));
    let cli = match args::Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { EXIT_BAD_INPUT } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        args::Command::Analyze(a) => analyze::run(&a),
        args::Command::Reproduce(a) => reproduce::run(&a),
        args::Command::Design(a) => design_cmd::run(&a),
        args::Command::Export(a) => export_cmd::run(&a),
        args::Command::Sweep(a) => sweep_cmd::run(&a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("flexloop: {}", e.message);
            ExitCode::from(e.code)
        }
    }
}
