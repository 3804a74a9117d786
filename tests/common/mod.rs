//! What several CLI test files share: stopping a command with Ctrl-C and running the
//! command it prints to resume.

use std::process::{Child, Output};
use std::time::{Duration, Instant};

/// Waits (two minutes at most) until `ready` holds.
pub fn wait_until(mut ready: impl FnMut() -> bool) {
    let deadline = Instant::now() + Duration::from_secs(120);
    while !ready() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Sends SIGINT to `child` (spawned with stderr piped), checks that it exits 130 saying
/// how to resume, and returns the arguments of the resume command it printed (after
/// `dtzoo`), which never holds `--force`.
pub fn interrupt(child: Child) -> Vec<String> {
    // SAFETY: a signal to our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("resume with"), "{stderr}");
    let command: Vec<String> = stderr
        .lines()
        .last()
        .unwrap()
        .split_whitespace()
        .map(String::from)
        .collect();
    assert_eq!(command[0], "dtzoo");
    assert!(
        !command.iter().any(|a| a == "--force"),
        "resuming must not start again: {command:?}"
    );
    command[1..].to_vec()
}

/// Runs dtzoo with `args` (and `extra`) and checks that it succeeds.
pub fn resume(args: &[String], extra: &[&str]) -> Output {
    let out = std::process::Command::new(assert_cmd::cargo::cargo_bin("dtzoo"))
        .args(args)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}
