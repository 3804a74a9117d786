//! What several CLI test files share: stopping a command with Ctrl-C and running the
//! command it prints to resume.
#![allow(dead_code)] // each test file uses its part

use std::os::unix::process::CommandExt;

use std::process::{Child, Output};
use std::time::{Duration, Instant};

/// `dtzoo` with `args`, to be spawned with SIGINT at its default whatever this test
/// process inherited (a script's background job starts with it ignored).
pub fn sigint_default(args: &[&str]) -> std::process::Command {
    with_sigint(args, libc::SIG_DFL)
}

/// `dtzoo` with `args`, to be spawned with SIGINT's disposition `sigint`.
pub fn with_sigint(args: &[&str], sigint: libc::sighandler_t) -> std::process::Command {
    let mut c = std::process::Command::new(assert_cmd::cargo::cargo_bin("dtzoo"));
    c.args(args);
    // SAFETY: only an async-signal-safe call between fork and exec.
    unsafe {
        c.pre_exec(move || {
            libc::signal(libc::SIGINT, sigint);
            Ok(())
        });
    }
    c
}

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

/// `dtzoo` with `args`, to be spawned with no file larger than `bytes` (as `ulimit -f`
/// makes it) and SIGXFSZ ignored: a write past the limit fails as on a full disk.
pub fn with_file_size_limit(args: &[&str], bytes: u64) -> std::process::Command {
    let mut c = std::process::Command::new(assert_cmd::cargo::cargo_bin("dtzoo"));
    c.args(args);
    // SAFETY: only async-signal-safe calls between fork and exec.
    unsafe {
        c.pre_exec(move || {
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            let limit = libc::rlimit {
                rlim_cur: bytes as libc::rlim_t,
                rlim_max: bytes as libc::rlim_t,
            };
            if libc::setrlimit(libc::RLIMIT_FSIZE, &limit) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    c
}

/// Runs `dtzoo args` under a file-size limit of `bytes`, checks that it exits 2 as for
/// a full disk, and returns what it printed on stderr.
pub fn fails_for_want_of_room(args: &[&str], bytes: u64) -> String {
    let out = with_file_size_limit(args, bytes).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    stderr
}
