use clap::Parser;
use dtzoo::cli::{Cli, run};
use std::process::ExitCode;

fn main() -> ExitCode {
    dtzoo::allocator::tune_for_tensors();
    match run(Cli::parse()) {
        Ok(out) => {
            println!("{out}");
            ExitCode::SUCCESS
        }
        Err(failure) => {
            if let Some(out) = failure.output() {
                println!("{out}");
            }
            eprintln!("{}", failure.message());
            ExitCode::from(failure.exit_code() as u8)
        }
    }
}
