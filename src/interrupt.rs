//! Ctrl-C as users make it: in `collect`, `train` and `eval` (which [`install`] the
//! handler) the first SIGINT asks the long loops to stop after the write in flight, so
//! that the command can print how to resume and exit 130; a second SIGINT ends the
//! process at once. Every other command ends on the first, as without the handler.

use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Exit code of a command stopped by SIGINT (128 + 2, as shells report it).
pub const EXIT_CODE: u8 = 130;

/// Catches SIGINT from now on (a no-op off Unix, where Ctrl-C ends the process). A
/// process that was started with SIGINT ignored (a background job of a script, `nohup`)
/// keeps ignoring it, as Unix programs do.
pub fn install() {
    #[cfg(unix)]
    // SAFETY: the handler only touches an atomic and calls async-signal-safe functions.
    unsafe {
        let before = libc::signal(libc::SIGINT, on_sigint as *const () as libc::sighandler_t);
        if before == libc::SIG_IGN {
            libc::signal(libc::SIGINT, libc::SIG_IGN);
        }
    }
}

#[cfg(unix)]
extern "C" fn on_sigint(_: libc::c_int) {
    if REQUESTED.swap(true, Ordering::SeqCst) {
        // SAFETY: signal and raise are async-signal-safe.
        unsafe {
            libc::signal(libc::SIGINT, libc::SIG_DFL);
            libc::raise(libc::SIGINT);
        }
    }
}

/// Whether the user asked the command to stop.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}

/// The command line of this process, quoted for a POSIX shell, with `edit` applied to
/// its arguments (after the program's name, which is written as `dtzoo`).
pub fn command_line(edit: impl FnOnce(&mut Vec<String>)) -> String {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    edit(&mut args);
    std::iter::once("dtzoo".to_string())
        .chain(args.iter().map(|a| quote(a)))
        .collect::<Vec<_>>()
        .join(" ")
}

/// `arg` as a POSIX shell reads it back.
pub fn quote(arg: &str) -> String {
    let plain = !arg.is_empty()
        && arg
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c));
    if plain {
        arg.to_string()
    } else {
        format!("'{}'", arg.replace('\'', r"'\''"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arguments_are_quoted_only_where_a_shell_needs_it() {
        assert_eq!(quote("--db"), "--db");
        assert_eq!(quote("data/stores/a.db"), "data/stores/a.db");
        assert_eq!(quote("my run"), "'my run'");
        assert_eq!(quote("it's"), r"'it'\''s'");
        assert_eq!(quote(""), "''");
    }
}
