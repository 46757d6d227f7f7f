//! File writes shared by every writer in the crate: the writability check made before long work
//! starts, and the atomic write (temporary file in the same folder, synced, then renamed) that
//! every grid, image, mesh and report file goes through, so a failed or killed run never leaves
//! a half-written file where a good one was.

use std::fs::{self, File, OpenOptions};
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{Error, Result};

/// Checks, before long work starts, that a file can later be written at `path`: the path names
/// a file (not a directory), its directory exists, and a file can be created there (tested by
/// creating and removing a probe file, which is the only reliable test across platforms,
/// permissions and read-only mounts). Nothing at `path` itself is touched.
pub fn check_writable(path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    if path.file_name().is_none() {
        return Err(Error::InvalidArgument(format!(
            "{}: output path does not name a file",
            path.display()
        )));
    }
    if path.is_dir() {
        return Err(Error::InvalidArgument(format!(
            "{}: output path is a directory",
            path.display()
        )));
    }
    let dir = parent_dir(path);
    if !dir.is_dir() {
        return Err(Error::InvalidArgument(format!(
            "{}: the output directory {} does not exist",
            path.display(),
            dir.display()
        )));
    }
    let (probe, file) = create_temp_in(&dir, path)?;
    drop(file);
    fs::remove_file(&probe).map_err(|e| Error::io(&probe, e))?;
    Ok(())
}

/// The directory a file at `path` lives in (`.` for a bare file name).
fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Creates a fresh temporary file next to `target` (same directory, so the final rename never
/// crosses file systems). The name is hidden, carries the process id and a counter, and is
/// created with `create_new` so two writers never share one.
fn create_temp_in(dir: &Path, target: &Path) -> Result<(PathBuf, File)> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let stem = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    for _ in 0..100 {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = dir.join(format!(".{stem}.{}.{n}.tmp", std::process::id()));
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(f) => return Ok((tmp, f)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => {
                return Err(Error::io(
                    target,
                    std::io::Error::new(
                        e.kind(),
                        format!("cannot create a file in {}: {e}", dir.display()),
                    ),
                ));
            }
        }
    }
    Err(Error::io(
        target,
        std::io::Error::other(format!(
            "could not find a free temporary file name in {}",
            dir.display()
        )),
    ))
}

/// The file a rename is about to replace, held open (Unix): the rename then only unlinks it,
/// and the filesystem frees its blocks when the last descriptor closes. `None` where there is
/// none, or where an open file cannot be renamed over (Windows).
fn hold_replaced(path: &Path) -> Option<File> {
    // Regular files only: opening a named pipe would wait for a writer, and a symbolic link's
    // target is not what the rename replaces.
    let regular = fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_file());
    if cfg!(unix) && regular {
        File::open(path).ok()
    } else {
        None
    }
}

/// Closes a replaced file on a thread of its own, so that freeing its blocks (20 to 35 ms for
/// the 143 MB band of armadillo at 1024³ on ext4 with `discard`, inside the rename when
/// nothing holds the file) overlaps whatever the caller does next instead of delaying the
/// rename's return. Nothing waits for it: the file is already unlinked, and the kernel frees
/// it when the descriptor closes, at the latest as the process ends.
fn release_replaced(file: Option<File>) {
    if let Some(f) = file {
        // Where no thread can be started, the failed spawn drops `f` (and closes it) here.
        let _ = std::thread::Builder::new()
            .name("sdfbake-release".into())
            .spawn(move || drop(f));
    }
}

/// Writes a file atomically: `write` fills a buffered temporary file in the same directory as
/// `path`; on success the file is flushed, synced to disk and renamed over `path`. On any error
/// (from `write`, the flush, the sync or the rename) the temporary file is removed and whatever
/// was at `path` before is left untouched.
///
/// The writer is a `BufWriter<File>`, so it is `Write + Seek` (EXR needs to seek); pass it on as
/// `&mut dyn Write` where only writing is needed. Errors `write` returns should name `path`
/// (e.g. `Error::io(path, e)`); they are passed through unchanged.
///
/// ```
/// use std::io::Write;
/// use sdfbake::{Error, write_atomic};
///
/// let path = std::env::temp_dir().join(format!("sdfbake-doc-{}.txt", std::process::id()));
/// write_atomic(&path, |w| w.write_all(b"hello").map_err(|e| Error::io(&path, e)))?;
/// assert_eq!(std::fs::read(&path).unwrap(), b"hello");
/// # std::fs::remove_file(&path).ok();
/// # Ok::<(), Error>(())
/// ```
pub fn write_atomic<F>(path: impl AsRef<Path>, write: F) -> Result<()>
where
    F: FnOnce(&mut BufWriter<File>) -> Result<()>,
{
    let path = path.as_ref();
    if path.is_dir() {
        return Err(Error::InvalidArgument(format!(
            "{}: output path is a directory",
            path.display()
        )));
    }
    let dir = parent_dir(path);
    let (tmp, file) = create_temp_in(&dir, path)?;
    let result = (|| {
        let mut w = BufWriter::with_capacity(1 << 16, file);
        write(&mut w)?;
        let file = w
            .into_inner()
            .map_err(|e| Error::io(path, e.into_error()))?;
        file.sync_all().map_err(|e| Error::io(path, e))?;
        drop(file);
        let replaced = hold_replaced(path);
        fs::rename(&tmp, path).map_err(|e| Error::io(path, e))?;
        release_replaced(replaced);
        Ok(())
    })();
    match result {
        Ok(()) => {
            // Make the rename itself durable. Best effort: not every platform can open or sync
            // a directory, and the data is already safe in the file.
            #[cfg(unix)]
            if let Ok(d) = File::open(&dir) {
                let _ = d.sync_all();
            }
            Ok(())
        }
        Err(e) => {
            let _ = fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// Asks the kernel to start writing `file`'s dirty pages to disk now, without waiting (Linux;
/// elsewhere nothing). A large file written in pieces with this after each leaves little for
/// the final sync of [`write_atomic`]: armadillo's band at 1024³ (143 MB) waited 60 ms in
/// `fsync` without it and 1 ms with it.
pub(crate) fn start_writeback(file: &File) {
    #[cfg(target_os = "linux")]
    {
        use std::os::fd::AsRawFd;
        // SAFETY: a system call on a descriptor `file` keeps open; it reads no memory. Offset
        // 0 and length 0 mean the whole file. A failure only means no early writeback: the
        // final sync still writes everything, so the result is ignored.
        unsafe {
            libc::sync_file_range(file.as_raw_fd(), 0, 0, libc::SYNC_FILE_RANGE_WRITE);
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = file;
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    #[test]
    fn check_writable_refuses_missing_dirs_and_directories() {
        let d = tempfile::tempdir().unwrap();
        check_writable(d.path().join("out.sdfb")).unwrap();
        // The probe is gone again.
        assert_eq!(fs::read_dir(d.path()).unwrap().count(), 0);
        let e = check_writable(d.path().join("missing/out.sdfb")).unwrap_err();
        assert!(e.to_string().contains("does not exist"), "{e}");
        let e = check_writable(d.path()).unwrap_err();
        assert!(e.to_string().contains("directory"), "{e}");
    }

    /// A named pipe at the output path is replaced like any file, without waiting for a
    /// writer (the replaced file is held open only when it is a regular file).
    #[cfg(unix)]
    #[test]
    fn write_atomic_replaces_a_named_pipe_without_opening_it() {
        use std::os::unix::ffi::OsStrExt;
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("pipe");
        let c = std::ffi::CString::new(p.as_os_str().as_bytes()).unwrap();
        // SAFETY: a NUL-terminated path that outlives the call.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        write_atomic(&p, |w| w.write_all(b"data").map_err(|e| Error::io(&p, e))).unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"data");
    }

    #[test]
    fn write_atomic_replaces_on_success_and_cleans_up_on_failure() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("f.bin");
        write_atomic(&p, |w| w.write_all(b"first").map_err(|e| Error::io(&p, e))).unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"first");
        let e = write_atomic(&p, |w| {
            w.write_all(&[7u8; 100_000]).map_err(|e| Error::io(&p, e))?;
            Err(Error::parse(&p, "writer gave up midway"))
        })
        .unwrap_err();
        assert!(e.to_string().contains("midway"));
        assert_eq!(fs::read(&p).unwrap(), b"first");
        // Only the target remains: the temporary file was removed.
        assert_eq!(fs::read_dir(d.path()).unwrap().count(), 1);
    }
}
