//! Fault injection for the tests: `DTZOO_FAULT=NAME` (or `NAME@N`, the N-th time) kills
//! the process with SIGKILL when it reaches the point `NAME`, so a test can stop it
//! exactly inside a checkpoint write. Unset, a point costs one relaxed load.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The environment variable that arms a point.
pub const VAR: &str = "DTZOO_FAULT";

struct Armed {
    name: String,
    nth: usize,
    seen: AtomicUsize,
}

fn armed() -> Option<&'static Armed> {
    static ARMED: OnceLock<Option<Armed>> = OnceLock::new();
    ARMED
        .get_or_init(|| {
            let text = std::env::var(VAR).ok()?;
            let (name, nth) = match text.split_once('@') {
                Some((name, n)) => (name.to_string(), n.parse().ok()?),
                None => (text, 1),
            };
            Some(Armed {
                name,
                nth,
                seen: AtomicUsize::new(0),
            })
        })
        .as_ref()
}

/// A point where a test may kill the process.
pub fn point(name: &str) {
    let Some(a) = armed() else { return };
    if a.name == name && a.seen.fetch_add(1, Ordering::SeqCst) + 1 == a.nth {
        #[cfg(unix)]
        // SAFETY: raising a signal on this process has no memory effects.
        unsafe {
            libc::raise(libc::SIGKILL);
        }
        std::process::abort();
    }
}
