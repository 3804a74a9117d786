//! External experts: any executable that reads an instance JSON on stdin and writes a
//! solution JSON on stdout. Registered by a manifest (`plugins/NAME.toml`) or named on
//! the command line as `cmd:/path/to/solver`. The time limit is enforced by killing it.

use dtzoo_mapf::format::json::{instance_to_string, parse_solution};
use dtzoo_mapf::{Budget, Expert, Guarantee, Instance, Solution, SolveError};
use serde::Deserialize;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::thread;
use std::time::{Duration, Instant};

/// A manifest file, `plugins/NAME.toml`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub name: String,
    /// Program and arguments. A program path with a `/` is relative to the manifest.
    pub command: Vec<String>,
    #[serde(default)]
    pub description: Option<String>,
    /// optimal, complete, incomplete or unknown (the default).
    #[serde(default)]
    pub guarantee: Option<String>,
}

/// An external solver.
#[derive(Debug, Clone)]
pub struct External {
    name: String,
    program: PathBuf,
    args: Vec<String>,
    workdir: Option<PathBuf>,
    description: String,
    guarantee: Guarantee,
}

/// Never wait longer than this for a command without a time limit.
const NO_LIMIT: Duration = Duration::from_secs(24 * 3600);
/// Most of a misbehaving command's stderr to quote.
const STDERR_TAIL: usize = 400;

impl External {
    /// `cmd:/path/to/solver` (no arguments).
    pub fn from_path(spec: &str, path: &Path) -> External {
        External {
            name: spec.to_string(),
            program: path.to_path_buf(),
            args: Vec::new(),
            workdir: None,
            description: format!("external command {}", path.display()),
            guarantee: Guarantee::Unknown,
        }
    }

    /// From a manifest read from `manifest_path`.
    pub fn from_manifest(manifest: Manifest, manifest_path: &Path) -> Result<External, String> {
        let dir = manifest_path
            .parent()
            .unwrap_or(Path::new("."))
            .to_path_buf();
        let (program, args) = manifest
            .command
            .split_first()
            .ok_or_else(|| "`command` is empty".to_string())?;
        let program = if program.contains('/') {
            dir.join(program)
        } else {
            PathBuf::from(program)
        };
        let guarantee = match manifest.guarantee.as_deref().unwrap_or("unknown") {
            "optimal" => Guarantee::Optimal,
            "complete" => Guarantee::Complete,
            "incomplete" => Guarantee::Incomplete,
            "unknown" => Guarantee::Unknown,
            other => {
                return Err(format!(
                    "guarantee {other:?} is not one of optimal, complete, incomplete, unknown"
                ));
            }
        };
        if manifest.name.is_empty() || manifest.name.contains([':', ' ', '/']) {
            return Err(format!(
                "name {:?} must be a plain word (no ':', ' ' or '/')",
                manifest.name
            ));
        }
        Ok(External {
            description: manifest
                .description
                .unwrap_or_else(|| format!("external command {}", program.display())),
            name: manifest.name,
            program,
            args: args.to_vec(),
            workdir: Some(dir),
            guarantee,
        })
    }

    fn spawn(&self, limit: Option<Duration>) -> Result<Child, SolveError> {
        let mut cmd = Command::new(&self.program);
        cmd.args(&self.args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        if let Some(dir) = &self.workdir {
            cmd.current_dir(dir);
        }
        if let Some(limit) = limit {
            cmd.env("DTZOO_TIME_LIMIT", format!("{}", limit.as_secs_f64()));
        }
        // Its own process group, so that a time-out kills whatever it started too.
        #[cfg(unix)]
        std::os::unix::process::CommandExt::process_group(&mut cmd, 0);
        cmd.spawn().map_err(|e| {
            SolveError::Failed(format!(
                "{}: cannot start {}: {e}",
                self.name,
                self.program.display()
            ))
        })
    }
}

/// Kills the command and everything in its process group.
fn kill_group(child: &mut Child) {
    #[cfg(unix)]
    if let Ok(pid) = i32::try_from(child.id()) {
        // SAFETY: kill(2) with a negative pid signals the group the child leads.
        unsafe {
            libc::kill(-pid, libc::SIGKILL);
        }
    }
    let _ = child.kill();
    let _ = child.wait();
}

fn read_all(mut pipe: impl Read + Send + 'static) -> thread::JoinHandle<Vec<u8>> {
    thread::spawn(move || {
        let mut buf = Vec::new();
        let _ = pipe.read_to_end(&mut buf);
        buf
    })
}

fn tail(bytes: &[u8]) -> String {
    let text = String::from_utf8_lossy(bytes);
    let text = text.trim();
    let start = text
        .char_indices()
        .rev()
        .nth(STDERR_TAIL)
        .map_or(0, |(i, _)| i);
    text[start..].to_string()
}

impl Expert for External {
    fn name(&self) -> &str {
        &self.name
    }

    fn description(&self) -> String {
        self.description.clone()
    }

    fn guarantee(&self) -> Guarantee {
        self.guarantee
    }

    fn solve(&self, instance: &Instance, budget: &Budget) -> Result<Solution, SolveError> {
        let started = Instant::now();
        let limit = budget.time_limit;
        let mut child = self.spawn(limit)?;
        let (stdin, stdout, stderr) =
            (child.stdin.take(), child.stdout.take(), child.stderr.take());
        let (Some(mut stdin), Some(stdout), Some(stderr)) = (stdin, stdout, stderr) else {
            let _ = child.kill();
            return Err(SolveError::Failed(format!(
                "{}: no pipes to the command",
                self.name
            )));
        };
        let text = instance_to_string(instance);
        let writer = thread::spawn(move || {
            let _ = stdin.write_all(text.as_bytes());
        });
        let (out, err) = (read_all(stdout), read_all(stderr));
        let deadline = started + limit.unwrap_or(NO_LIMIT);
        let status = loop {
            match child.try_wait() {
                Ok(Some(status)) => break status,
                Ok(None) if Instant::now() >= deadline => {
                    kill_group(&mut child);
                    return Err(SolveError::TimeLimit {
                        limit: limit.unwrap_or(NO_LIMIT),
                    });
                }
                Ok(None) => thread::sleep(Duration::from_millis(1)),
                Err(e) => {
                    return Err(SolveError::Failed(format!(
                        "{}: waiting for the command: {e}",
                        self.name
                    )));
                }
            }
        };
        // Stragglers it left behind would hold the pipes open.
        #[cfg(unix)]
        if let Ok(pid) = i32::try_from(child.id()) {
            // SAFETY: as in kill_group; the group may already be gone.
            unsafe {
                libc::kill(-pid, libc::SIGKILL);
            }
        }
        let _ = writer.join();
        let out = out.join().unwrap_or_default();
        let err = err.join().unwrap_or_default();
        if !status.success() {
            return Err(SolveError::Failed(format!(
                "{}: the command failed ({status}){}",
                self.name,
                match tail(&err) {
                    t if t.is_empty() => String::new(),
                    t => format!(": {t}"),
                }
            )));
        }
        let text = String::from_utf8_lossy(&out);
        let mut solution = parse_solution(&text).map_err(|e| {
            SolveError::Failed(format!(
                "{}: the command printed no solution JSON ({e}); it printed: {:?}",
                self.name,
                text.chars().take(120).collect::<String>()
            ))
        })?;
        solution.expert = self.name.clone();
        solution.runtime_ms = started.elapsed().as_secs_f64() * 1e3;
        Ok(solution)
    }
}
