//! Atomic file replacement.
//!
//! A result file is either absent, the complete old version or the complete
//! new version, never a half-written mixture, even if the process is killed
//! mid-write. The bytes go to a temporary file in the same folder (so the
//! final rename never crosses a file system), which is flushed and `fsync`ed
//! and then renamed over the target. On Unix the folder is `fsync`ed too, on
//! a best-effort basis, so that the rename itself is durable.

use std::ffi::OsString;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::ReportError;

/// Distinguishes temporary files of concurrent writers within one process.
static TMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writes `bytes` to `path` atomically (temporary file, `fsync`, rename).
///
/// The folder of `path` must exist. An existing file at `path` is replaced;
/// on error it is left untouched and no temporary file remains.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Writes a file atomically, streaming its contents from `write`.
///
/// `write` receives a buffered writer onto a temporary file next to `path`
/// (named `.<name>.tmp-<pid>-<n>`). If `write` returns `Ok`, the data are
/// flushed, `fsync`ed and the temporary file is renamed over `path`. If
/// `write` returns an error (or panics), or any later step fails, the
/// temporary file is removed and an existing file at `path` is left untouched.
pub fn write_atomic_with<F>(path: &Path, write: F) -> Result<(), ReportError>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    let file_name = path
        .file_name()
        .ok_or_else(|| ReportError::invalid(path, "path has no file name"))?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };

    let n = TMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    let mut tmp_name = OsString::from(".");
    tmp_name.push(file_name);
    tmp_name.push(format!(".tmp-{}-{}", std::process::id(), n));
    let tmp_path = dir.join(tmp_name);

    let file = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&tmp_path)
        .map_err(|e| ReportError::io(path, e))?;
    let mut guard = TmpGuard {
        path: Some(tmp_path),
    };

    let mut writer = BufWriter::with_capacity(1 << 16, file);
    write(&mut writer).map_err(|e| ReportError::io(path, e))?;
    let file = writer
        .into_inner()
        .map_err(|e| ReportError::io(path, e.into_error()))?;
    file.sync_all().map_err(|e| ReportError::io(path, e))?;
    drop(file);

    let tmp_path = guard.path.as_ref().expect("guard is armed");
    fs::rename(tmp_path, path).map_err(|e| ReportError::io(path, e))?;
    guard.path = None;

    sync_dir(&dir);
    Ok(())
}

/// Removes the temporary file unless disarmed (its `path` taken).
struct TmpGuard {
    path: Option<PathBuf>,
}

impl Drop for TmpGuard {
    fn drop(&mut self) {
        if let Some(p) = self.path.take() {
            let _ = fs::remove_file(p);
        }
    }
}

/// Makes a completed rename durable (Unix only; errors are ignored because
/// some file systems do not allow opening or syncing folders).
fn sync_dir(dir: &Path) {
    #[cfg(unix)]
    {
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    #[cfg(not(unix))]
    {
        let _ = dir;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::TestDir;

    fn leftovers(dir: &Path) -> Vec<String> {
        fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".tmp-"))
            .collect()
    }

    #[test]
    fn creates_and_replaces_without_temp_files() {
        let dir = TestDir::new("atomic_replace");
        let p = dir.path().join("out.txt");
        write_atomic(&p, b"first version, rather long").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"first version, rather long");
        write_atomic(&p, b"second").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"second");
        assert!(leftovers(dir.path()).is_empty());
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn streaming_writer_works() {
        let dir = TestDir::new("atomic_stream");
        let p = dir.path().join("lines.txt");
        write_atomic_with(&p, |w| {
            for i in 0..1000 {
                writeln!(w, "{i}")?;
            }
            Ok(())
        })
        .unwrap();
        let s = fs::read_to_string(&p).unwrap();
        assert_eq!(s.lines().count(), 1000);
        assert!(s.ends_with("999\n"));
        assert!(leftovers(dir.path()).is_empty());
    }

    #[test]
    fn failing_writer_keeps_old_file_and_cleans_up() {
        let dir = TestDir::new("atomic_fail");
        let p = dir.path().join("keep.txt");
        write_atomic(&p, b"old").unwrap();
        let err = write_atomic_with(&p, |w| {
            w.write_all(b"partial new content")?;
            Err(io::Error::other("simulated failure"))
        })
        .unwrap_err();
        assert_eq!(err.path(), p.as_path());
        assert!(err.to_string().contains("keep.txt"), "{err}");
        assert!(err.to_string().contains("simulated failure"), "{err}");
        assert_eq!(fs::read(&p).unwrap(), b"old");
        assert!(leftovers(dir.path()).is_empty());
    }

    #[test]
    fn panicking_writer_cleans_up() {
        let dir = TestDir::new("atomic_panic");
        let p = dir.path().join("keep.txt");
        write_atomic(&p, b"old").unwrap();
        let r = std::panic::catch_unwind(|| {
            let _ = write_atomic_with(&p, |w| {
                w.write_all(b"x")?;
                panic!("boom");
            });
        });
        assert!(r.is_err());
        assert_eq!(fs::read(&p).unwrap(), b"old");
        assert!(leftovers(dir.path()).is_empty());
    }

    #[test]
    fn missing_folder_is_an_error_naming_the_file() {
        let dir = TestDir::new("atomic_missing");
        let p = dir.path().join("no_such_dir").join("x.csv");
        let err = write_atomic(&p, b"data").unwrap_err();
        assert!(matches!(err, ReportError::Io { .. }));
        assert!(err.to_string().contains("x.csv"), "{err}");
    }

    #[test]
    fn path_without_file_name_is_rejected() {
        let err = write_atomic(Path::new("/"), b"data").unwrap_err();
        assert!(matches!(err, ReportError::InvalidInput { .. }));
    }
}
