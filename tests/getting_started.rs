//! The getting-started chapter, walked as written: every `sh` block's commands run in
//! order in one empty folder (the built binary for `target/release/dtzoo` and `cargo run
//! --release --`), each must succeed, and the runs it compares are the ones it made.
//! The blocks that build, test or install (cargo) and "From any folder" (tests/anywhere.rs
//! walks that one) are left out.

use std::path::Path;
use std::process::Command;

const CHAPTER: &str = include_str!("../book/src/getting-started.md");

/// The chapter's `sh` blocks before "## From any folder", as (line, command) pairs.
fn commands() -> Vec<(usize, String)> {
    let walked = CHAPTER.split("## From any folder").next().unwrap_or("");
    let (mut out, mut in_sh) = (Vec::new(), false);
    for (n, line) in walked.lines().enumerate() {
        match line.trim() {
            "```sh" => in_sh = true,
            "```" => in_sh = false,
            cmd if in_sh && !cmd.is_empty() => {
                let cmd = cmd.split("  #").next().unwrap_or(cmd).trim();
                // A loop's body joins its `for` line, up to its `done`.
                let open = out.last().is_some_and(|(_, c): &(usize, String)| {
                    c.starts_with("for ") && !c.ends_with("done")
                });
                if open {
                    let last = out.last_mut().expect("an open loop");
                    last.1 = format!("{}\n{cmd}", last.1);
                } else if !cmd.starts_with("cargo test") {
                    out.push((n + 1, cmd.to_string()));
                }
            }
            _ => {}
        }
    }
    out
}

/// `cmd` as the shell runs it in `dir`, the binary in place of the build's paths.
fn run(dir: &Path, cmd: &str) -> std::process::Output {
    let bin = env!("CARGO_BIN_EXE_dtzoo");
    let cmd = cmd
        .replace("target/release/dtzoo", bin)
        .replace("cargo run --release --", bin);
    let mut c = Command::new("sh");
    c.arg("-c").arg(&cmd).current_dir(dir);
    for var in ["DTZOO_DATA", "DTZOO_ZOO", "DTZOO_BASELINES", "DTZOO_SHARED"] {
        c.env_remove(var);
    }
    c.env("DTZOO_CACHE", dir.join(".cache"));
    c.output().expect("sh runs")
}

#[test]
fn every_command_of_getting_started_runs_as_written() {
    let dir = tempfile::tempdir().unwrap();
    let cmds = commands();
    assert!(cmds.len() >= 20, "the chapter's commands: {cmds:?}");
    // The chapter's own files, as a reader has them beside it.
    std::fs::create_dir_all(dir.path().join("datasets")).unwrap();
    std::fs::copy("datasets/tiny.toml", dir.path().join("datasets/tiny.toml")).unwrap();
    let mut compared = String::new();
    for (line, cmd) in &cmds {
        let out = run(dir.path(), cmd);
        assert!(
            out.status.success(),
            "getting-started.md:{line}: `{cmd}` exited {:?}\n{}",
            out.status.code(),
            String::from_utf8_lossy(&out.stderr)
        );
        if cmd.contains(" compare ") {
            compared = String::from_utf8_lossy(&out.stdout).into_owned();
        }
    }
    // `compare` sets the two evaluations just made beside each other, not the
    // quickstart's.
    assert!(
        compared.contains("(run 3)") && compared.contains("(run 4)"),
        "{compared}"
    );
    assert!(!compared.contains("(run 1)"), "{compared}");
}
