//! Writes that fail for want of room or of permission: a full disk, a file-size limit, a
//! read-only folder. They are the machine's state, not dtzoo's fault nor the work's, so
//! every command says so in words a person acts on, names the folder, and exits 2; what
//! was stored before the failed write is kept whole (each write is one transaction or
//! one rename), so the same command goes on once there is room.

use rusqlite::ErrorCode;
use std::fmt;
use std::io;
use std::path::{Path, PathBuf};

/// What stopped a write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trouble {
    /// No space left, a quota, or a file-size limit (`ulimit -f`).
    Full,
    /// The folder or the file may not be written.
    ReadOnly,
    /// The device refused the write (SQLite's disk I/O error).
    Failed,
}

impl fmt::Display for Trouble {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Trouble::Full => "the disk is full (or a file-size limit or quota is reached)",
            Trouble::ReadOnly => "the folder is read-only",
            Trouble::Failed => "the disk refused a write (I/O error)",
        })
    }
}

impl Trouble {
    /// The trouble behind an I/O error, if it is one of these.
    pub fn of_io(e: &io::Error) -> Option<Trouble> {
        match e.kind() {
            io::ErrorKind::StorageFull
            | io::ErrorKind::QuotaExceeded
            | io::ErrorKind::FileTooLarge => Some(Trouble::Full),
            io::ErrorKind::ReadOnlyFilesystem | io::ErrorKind::PermissionDenied => {
                Some(Trouble::ReadOnly)
            }
            _ => None,
        }
    }

    /// The trouble named in an error that reached dtzoo as text only (a library that
    /// formats the I/O error it met, as burn's recorder does): the operating system's
    /// error number that Rust's I/O errors end with.
    pub fn of_message(text: &str) -> Option<Trouble> {
        const FULL: [&str; 3] = ["(os error 28)", "(os error 27)", "(os error 122)"];
        const READ_ONLY: [&str; 2] = ["(os error 30)", "(os error 13)"];
        if FULL.iter().any(|n| text.contains(n)) {
            Some(Trouble::Full)
        } else if READ_ONLY.iter().any(|n| text.contains(n)) {
            Some(Trouble::ReadOnly)
        } else {
            None
        }
    }

    /// The trouble behind an SQLite error, if it is one of these.
    pub fn of_sqlite(e: &rusqlite::Error) -> Option<Trouble> {
        let rusqlite::Error::SqliteFailure(f, _) = e else {
            return None;
        };
        match f.code {
            ErrorCode::DiskFull => Some(Trouble::Full),
            ErrorCode::ReadOnly | ErrorCode::CannotOpen | ErrorCode::PermissionDenied => {
                Some(Trouble::ReadOnly)
            }
            // A write that fails (ENOSPC, or EFBIG past a file-size limit) is SQLite's
            // IOERR_WRITE; other I/O errors are the device's.
            ErrorCode::SystemIoFailure
                if f.extended_code.get() == rusqlite::ffi::SQLITE_IOERR_WRITE =>
            {
                Some(Trouble::Full)
            }
            ErrorCode::SystemIoFailure => Some(Trouble::Failed),
            _ => None,
        }
    }
}

/// A write that failed for want of room or permission, with what it wrote to.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "{}: {trouble} while writing {}. What was stored before is kept whole: free some space \
     (or make the folder writable) and run the same command again to go on",
    folder.display(),
    file.display()
)]
pub struct DiskError {
    pub folder: PathBuf,
    pub file: PathBuf,
    pub trouble: Trouble,
}

impl DiskError {
    pub fn new(file: &Path, trouble: Trouble) -> DiskError {
        let folder = match file.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        DiskError {
            folder,
            file: file.to_path_buf(),
            trouble,
        }
    }

    /// The disk error behind an SQLite failure on `file`, if there is one.
    pub fn sqlite(file: &Path, e: &rusqlite::Error) -> Option<DiskError> {
        Trouble::of_sqlite(e).map(|t| DiskError::new(file, t))
    }

    /// The disk error behind an I/O failure on `file`, if there is one.
    pub fn io(file: &Path, e: &io::Error) -> Option<DiskError> {
        Trouble::of_io(e).map(|t| DiskError::new(file, t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_disks_and_read_only_folders_are_told_apart_from_other_failures() {
        let io = |kind| Trouble::of_io(&io::Error::from(kind));
        assert_eq!(io(io::ErrorKind::StorageFull), Some(Trouble::Full));
        assert_eq!(io(io::ErrorKind::FileTooLarge), Some(Trouble::Full));
        assert_eq!(io(io::ErrorKind::PermissionDenied), Some(Trouble::ReadOnly));
        assert_eq!(io(io::ErrorKind::NotFound), None);
        let sqlite = |code: i32| {
            Trouble::of_sqlite(&rusqlite::Error::SqliteFailure(
                rusqlite::ffi::Error::new(code),
                None,
            ))
        };
        assert_eq!(sqlite(rusqlite::ffi::SQLITE_FULL), Some(Trouble::Full));
        assert_eq!(
            sqlite(rusqlite::ffi::SQLITE_IOERR_WRITE),
            Some(Trouble::Full)
        );
        assert_eq!(
            sqlite(rusqlite::ffi::SQLITE_IOERR_FSYNC),
            Some(Trouble::Failed)
        );
        assert_eq!(
            sqlite(rusqlite::ffi::SQLITE_READONLY),
            Some(Trouble::ReadOnly)
        );
        assert_eq!(sqlite(rusqlite::ffi::SQLITE_CONSTRAINT), None);
        let message = |e: io::Error| Trouble::of_message(&format!("could not save: {e}"));
        assert_eq!(
            message(io::Error::from_raw_os_error(28)),
            Some(Trouble::Full)
        );
        assert_eq!(
            message(io::Error::from_raw_os_error(27)),
            Some(Trouble::Full)
        );
        assert_eq!(
            message(io::Error::from_raw_os_error(30)),
            Some(Trouble::ReadOnly)
        );
        assert_eq!(message(io::Error::from_raw_os_error(2)), None);
        let e = DiskError::new(Path::new("data/stores/tiny.db"), Trouble::Full);
        let text = e.to_string();
        assert!(text.starts_with("data/stores: the disk is full"), "{text}");
        assert!(text.contains("run the same command again"), "{text}");
    }
}
