//! The `argus` binary: parses arguments, dispatches to a command, prints the error chain, picks the exit code.

mod cli;

use clap::Parser;
use std::io::Write;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(cli::Outcome::Success) => ExitCode::SUCCESS,
        Ok(cli::Outcome::Failed) => ExitCode::from(1),
        // A closed pipe (`argus cat f | head`) ends the output early; that is not an error.
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            // One write of the whole line: stderr is unbuffered, so `eprintln!` writes its pieces apart, and
            // a workflow engine's messages on the same stream could land inside the line.
            let line = format!("argus: error: {e:#}\n");
            let _ = std::io::stderr().lock().write_all(line.as_bytes());
            ExitCode::from(2)
        }
    }
}

fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}
