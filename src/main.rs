use clap::Parser;
use dtzoo::cli::{Cli, Output, run};
use std::io::Write;
use std::process::ExitCode;

/// Prints `out`; a reader that went away (`dtzoo ... | head`) is not an error.
fn print(out: &Output) {
    let _ = writeln!(std::io::stdout().lock(), "{out}");
}

fn main() -> ExitCode {
    dtzoo::allocator::tune_for_tensors();
    match run(Cli::parse()) {
        Ok(out) => {
            print(&out);
            ExitCode::SUCCESS
        }
        Err(failure) => {
            if let Some(out) = failure.output() {
                print(out);
            }
            eprintln!("{}", failure.message());
            ExitCode::from(failure.exit_code() as u8)
        }
    }
}
