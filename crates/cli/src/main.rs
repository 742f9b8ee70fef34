//! `flexloop`: the command-line tool. It only parses arguments, calls the
//! `plant` and `design` libraries, and renders their results; every error
//! reaches the user as one line on stderr with a non-zero exit code.

mod analyze;
mod args;
mod certify_cmd;
mod compare_cmd;
mod design_cmd;
mod evaluate_cmd;
mod export_cmd;
mod files;
mod layout;
mod move_cmd;
mod render;
mod report_cmd;
mod reproduce;
mod serve_cmd;
mod sweep_cmd;

use clap::Parser;
use std::process::ExitCode;

/// Exit code for bad input (arguments, files, parameters).
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code for a design that could not meet its specification.
pub const EXIT_INFEASIBLE: u8 = 3;
/// Exit code for an I/O failure on an output (a full disk, an unwritable
/// directory, a failing standard output).
pub const EXIT_IO: u8 = 4;

/// One line on stderr; never panics (stderr may be closed or full, e.g.
/// `2>/dev/full`: the exit code still tells).
pub fn err_line(msg: std::fmt::Arguments) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr().lock(), "flexloop: {msg}");
}

/// An error for the user: message and exit code.
#[derive(Debug)]
pub struct CliError {
    pub message: String,
    pub code: u8,
}

impl CliError {
    pub fn input(message: impl std::fmt::Display) -> Self {
        CliError { message: message.to_string(), code: EXIT_BAD_INPUT }
    }
}

impl From<plant::PlantError> for CliError {
    fn from(e: plant::PlantError) -> Self {
        CliError::input(e.to_string())
    }
}

/// Write to stdout; a closed pipe (`flexloop … | head`) ends the program
/// quietly with success instead of panicking like `println!`.
pub fn emit(args: std::fmt::Arguments, newline: bool) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let r = out.write_fmt(args).and_then(|_| if newline { out.write_all(b"\n") } else { Ok(()) });
    if let Err(e) = r {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        err_line(format_args!("cannot write to standard output: {e}"));
        std::process::exit(EXIT_IO as i32);
    }
}

/// `println!` that survives a closed stdout (see [`emit`]).
#[macro_export]
macro_rules! outln {
    () => { $crate::emit(format_args!(""), true) };
    ($($t:tt)*) => { $crate::emit(format_args!($($t)*), true) };
}

/// `print!` that survives a closed stdout (see [`emit`]).
#[macro_export]
macro_rules! out {
    ($($t:tt)*) => { $crate::emit(format_args!($($t)*), false) };
}

fn main() -> ExitCode {
    // A panic is a bug; still, show one line instead of a backtrace.
    std::panic::set_hook(Box::new(|info| {
        err_line(format_args!("internal error: {info}"));
    }));
    let cli = match args::Cli::try_parse() {
        Ok(c) => c,
        Err(e)
            if matches!(
                e.kind(),
                clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
                    | clap::error::ErrorKind::MissingSubcommand
            ) =>
        {
            // `flexloop` alone: say what is missing instead of the help's first line.
            let cmd = <args::Cli as clap::CommandFactory>::command();
            let names: Vec<&str> =
                cmd.get_subcommands().map(|c| c.get_name()).filter(|n| *n != "help").collect();
            err_line(format_args!(
                "missing subcommand: use one of {} (see `flexloop --help`)",
                names.join(", ")
            ));
            return ExitCode::from(EXIT_BAD_INPUT);
        }
        Err(e) if !e.use_stderr() => {
            // --help / --version.
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            // One line, like every other error: clap's first line without its prefix.
            let text = e.to_string();
            let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
            let first = lines.next().unwrap_or("invalid arguments");
            let mut msg = first.strip_prefix("error: ").unwrap_or(first).to_string();
            if msg.ends_with(':') {
                // "the following required arguments were not provided:" — name them.
                if let Some(next) = lines.next() {
                    msg = format!("{msg} {next}");
                }
            }
            err_line(format_args!("{msg} (see `flexloop --help`)"));
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    layout::init(cli.wide);
    let result = match cli.command {
        args::Command::Analyze(a) => analyze::run(&a),
        args::Command::Reproduce(a) => reproduce::run(&a),
        args::Command::Design(a) => design_cmd::run(&a),
        args::Command::Export(a) => export_cmd::run(&a),
        args::Command::Compare(a) => compare_cmd::run(&a),
        args::Command::Report(a) => report_cmd::run(&a),
        args::Command::Sweep(a) => sweep_cmd::run(&a),
        args::Command::Move(a) => move_cmd::run(&a),
        args::Command::Evaluate(a) => evaluate_cmd::run(&a),
        args::Command::Certify(a) => certify_cmd::run(&a),
        args::Command::Serve(a) => serve_cmd::run(&a),
    };
    // Buffered output still unwritten fails here, not silently at exit.
    if let Err(e) = std::io::Write::flush(&mut std::io::stdout()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            return ExitCode::SUCCESS;
        }
        err_line(format_args!("cannot write to standard output: {e}"));
        return ExitCode::from(EXIT_IO);
    }
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            err_line(format_args!("{}", e.message));
            ExitCode::from(e.code)
        }
    }
}
