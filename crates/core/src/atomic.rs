//! Atomic output: write to a temporary file in the destination's folder, flush and sync, then rename
//! over the destination. A killed process or a full disk leaves the old file or none, never a torn one.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Why an atomic write failed. The temporary file is removed in every case.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AtomicWriteError<E: std::error::Error + 'static> {
    /// Creating, writing, syncing or renaming the file failed.
    #[error("{path}: {source}")]
    Io {
        /// The destination.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The writer callback failed.
    #[error("{path}: {source}")]
    Write {
        /// The destination.
        path: PathBuf,
        /// The callback's error.
        source: E,
    },
}

fn temp_path(dest: &Path) -> PathBuf {
    let name = dest.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = format!(".{name}.{}.tmp", std::process::id());
    match dest.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.join(tmp),
        _ => PathBuf::from(tmp),
    }
}

/// Writes `dest` atomically: `f` writes into a buffered temporary file beside `dest`, which is then
/// synced and renamed over `dest`. On any error the temporary file is removed and `dest` is untouched.
pub fn write_atomic<E, F>(dest: &Path, f: F) -> Result<(), AtomicWriteError<E>>
where
    E: std::error::Error + 'static,
    F: FnOnce(&mut dyn Write) -> Result<(), E>,
{
    let tmp = temp_path(dest);
    let io_err = |source| AtomicWriteError::Io { path: dest.to_path_buf(), source };
    let file = File::create(&tmp).map_err(io_err)?;
    let mut w = BufWriter::with_capacity(1 << 20, file);
    let result = (|| {
        f(&mut w).map_err(|source| AtomicWriteError::Write { path: dest.to_path_buf(), source })?;
        let file = w.into_inner().map_err(|e| io_err(e.into_error()))?;
        file.sync_all().map_err(io_err)?;
        drop(file);
        std::fs::rename(&tmp, dest).map_err(io_err)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_write_leaves_old_file_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("out.txt");
        std::fs::write(&dest, b"old").unwrap();
        let r: Result<(), AtomicWriteError<std::io::Error>> = write_atomic(&dest, |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("boom"))
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read(&dest).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        write_atomic::<std::io::Error, _>(&dest, |w| w.write_all(b"new")).unwrap();
        assert_eq!(std::fs::read(&dest).unwrap(), b"new");
    }
}
