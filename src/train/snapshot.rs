//! A run's resumable checkpoints on disk: generations `checkpoint/step-NNNNNNNNN/`, each
//! written whole under a temporary name, synced, then renamed into place. A rename into
//! a new name is atomic and older generations are removed only after it, so at every
//! moment of a kill the newest generation on disk is complete: `--resume` reads it.

use crate::fault;
use std::fs::File;
use std::io;
use std::path::{Path, PathBuf};

const PREFIX: &str = "step-";
const TEMPORARY: &str = ".tmp";

/// Why a generation could not be written: the folder's own file operations, or what
/// the caller's writer returned.
#[derive(Debug)]
pub enum CommitError<E> {
    Io { path: PathBuf, source: io::Error },
    Write(E),
}

trait At<T> {
    fn at<E>(self, path: &Path) -> Result<T, CommitError<E>>;
}

impl<T> At<T> for io::Result<T> {
    fn at<E>(self, path: &Path) -> Result<T, CommitError<E>> {
        self.map_err(|source| CommitError::Io {
            path: path.to_path_buf(),
            source,
        })
    }
}

/// The checkpoint folder of one run (`RUN/checkpoint`).
#[derive(Debug, Clone)]
pub struct Snapshots {
    dir: PathBuf,
}

impl Snapshots {
    pub fn new(dir: PathBuf) -> Snapshots {
        Snapshots { dir }
    }

    /// The newest complete generation and its step, if there is one.
    pub fn latest(&self) -> io::Result<Option<(usize, PathBuf)>> {
        let mut best: Option<(usize, PathBuf)> = None;
        let entries = match std::fs::read_dir(&self.dir) {
            Ok(e) => e,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(e),
        };
        for entry in entries {
            let entry = entry?;
            let name = entry.file_name();
            let Some(step) = name.to_str().and_then(step_of) else {
                continue;
            };
            if best.as_ref().is_none_or(|(s, _)| step > *s) {
                best = Some((step, entry.path()));
            }
        }
        Ok(best)
    }

    /// Writes the generation of `step`: `write` fills a fresh folder, which is synced
    /// and renamed into place; then the older generations go.
    pub fn commit<E>(
        &self,
        step: usize,
        write: impl FnOnce(&Path) -> Result<(), E>,
    ) -> Result<PathBuf, CommitError<E>> {
        std::fs::create_dir_all(&self.dir).at(&self.dir)?;
        let name = format!("{PREFIX}{step:09}");
        let tmp = self.dir.join(format!("{name}{TEMPORARY}"));
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).at(&tmp)?; // left by a kill during an earlier write
        }
        std::fs::create_dir(&tmp).at(&tmp)?;
        write(&tmp).map_err(CommitError::Write)?;
        for entry in std::fs::read_dir(&tmp).at(&tmp)? {
            let path = entry.at(&tmp)?.path();
            File::open(&path).and_then(|f| f.sync_all()).at(&path)?;
        }
        sync_dir(&tmp).at(&tmp)?;
        fault::point("checkpoint:written");
        let done = self.dir.join(&name);
        if done.exists() {
            std::fs::remove_dir_all(&done).at(&done)?; // the same step again (a rerun)
        }
        std::fs::rename(&tmp, &done).at(&done)?;
        sync_dir(&self.dir).at(&self.dir)?;
        fault::point("checkpoint:renamed");
        self.prune(step).at(&self.dir)?;
        fault::point("checkpoint:pruned");
        Ok(done)
    }

    /// Removes every generation older than `keep` and every unfinished one.
    fn prune(&self, keep: usize) -> io::Result<()> {
        for entry in std::fs::read_dir(&self.dir)? {
            let entry = entry?;
            let name = entry.file_name();
            let Some(name) = name.to_str() else { continue };
            let stale = match step_of(name) {
                Some(step) => step < keep,
                None => name.starts_with(PREFIX) && name.ends_with(TEMPORARY),
            };
            if stale {
                std::fs::remove_dir_all(entry.path())?;
                fault::point("checkpoint:pruning");
            }
        }
        Ok(())
    }
}

/// The step of a complete generation's folder name.
fn step_of(name: &str) -> Option<usize> {
    let digits = name.strip_prefix(PREFIX)?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

/// Makes a folder's entries (a rename into it) durable.
fn sync_dir(dir: &Path) -> io::Result<()> {
    #[cfg(unix)]
    File::open(dir)?.sync_all()?;
    #[cfg(not(unix))]
    let _ = dir;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(text: &str) -> impl FnOnce(&Path) -> io::Result<()> + '_ {
        move |dir| std::fs::write(dir.join("x"), text)
    }

    impl<E> CommitError<E> {
        fn unwrap_io(self) -> io::Error {
            match self {
                CommitError::Io { source, .. } => source,
                CommitError::Write(_) => panic!("the writer failed"),
            }
        }
    }

    #[test]
    fn the_newest_complete_generation_is_found_and_the_older_ones_go() {
        let root = tempfile::tempdir().unwrap();
        let s = Snapshots::new(root.path().join("checkpoint"));
        assert!(s.latest().unwrap().is_none(), "no folder yet");
        s.commit(20, write("a")).map_err(|e| e.unwrap_io()).unwrap();
        // An unfinished newer write (a kill before its rename) is not a generation.
        std::fs::create_dir_all(root.path().join("checkpoint/step-000000040.tmp")).unwrap();
        let (step, dir) = s.latest().unwrap().unwrap();
        assert_eq!(step, 20);
        assert_eq!(std::fs::read_to_string(dir.join("x")).unwrap(), "a");
        // A kill between the rename and the pruning leaves two: the newer wins.
        std::fs::create_dir_all(root.path().join("checkpoint/step-000000100")).unwrap();
        assert_eq!(s.latest().unwrap().unwrap().0, 100);
        s.commit(120, write("b"))
            .map_err(|e| e.unwrap_io())
            .unwrap();
        let names: Vec<String> = std::fs::read_dir(root.path().join("checkpoint"))
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert_eq!(names, ["step-000000120"]);
        // A failing write leaves the last generation as it was.
        let err = s.commit(140, |_| Err::<(), _>("disk full")).unwrap_err();
        assert!(matches!(err, CommitError::Write("disk full")), "{err:?}");
        assert_eq!(s.latest().unwrap().unwrap().0, 120);
    }

    #[test]
    fn only_step_folders_count() {
        assert_eq!(step_of("step-000000120"), Some(120));
        for name in ["step-", "step-12.tmp", "step-1a", "state.json", "best"] {
            assert_eq!(step_of(name), None, "{name}");
        }
    }
}
