//! Atomic output: every file is written to a temporary file in the target's directory, flushed,
//! synced to disk and checked, then renamed over the target. A failed write (a full disk, an
//! I/O error, a writer that fails) removes the temporary file and leaves any previous file at
//! the target intact; a reader never sees a partial file.
//!
//! [`write_atomically`] takes a closure that writes to a [`Write`]; writers that insist on a path
//! (an image encoder that picks its format from the extension) use [`temporary_path`] and
//! [`commit`]. [`check_writable_dir`] detects an output directory that cannot be written before
//! the work starts.

use crate::{Error, Result};
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

static COUNTER: AtomicU64 = AtomicU64::new(0);

fn io_error(path: &Path, error: impl std::fmt::Display) -> Error {
    Error::Io {
        path: path.display().to_string(),
        message: error.to_string(),
    }
}

/// The directory a file `path` is written in (`.` for a bare file name).
fn directory_of(path: &Path) -> &Path {
    match path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent,
        _ => Path::new("."),
    }
}

/// A fresh hidden temporary path beside `target`, keeping its extension (so that writers which
/// choose a format by extension still work): `dir/.name.tmp-PID-K.ext`.
pub fn temporary_path(target: &Path) -> PathBuf {
    let name = target
        .file_stem()
        .map_or_else(|| "output".into(), |s| s.to_string_lossy().into_owned());
    let k = COUNTER.fetch_add(1, Ordering::Relaxed);
    let extension = target
        .extension()
        .map_or_else(String::new, |e| format!(".{}", e.to_string_lossy()));
    directory_of(target).join(format!(".{name}.tmp-{}-{k}{extension}", std::process::id()))
}

/// Syncs the written `temporary` file, checks that it holds `expected_len` bytes (if given),
/// and renames it over `target`; on any failure removes `temporary`.
///
/// # Errors
/// [`Error::Io`] naming `target`.
pub fn commit(temporary: &Path, target: &Path, expected_len: Option<u64>) -> Result<()> {
    let result = (|| -> std::io::Result<()> {
        let file = OpenOptions::new().read(true).write(true).open(temporary)?;
        file.sync_all()?;
        let len = file.metadata()?.len();
        if let Some(expected) = expected_len {
            if len != expected {
                return Err(std::io::Error::other(format!(
                    "wrote {expected} bytes but the file holds {len}"
                )));
            }
        }
        std::fs::rename(temporary, target)?;
        // Make the rename durable; a directory that cannot be opened or synced is not an error.
        if let Ok(directory) = File::open(directory_of(target)) {
            let _ = directory.sync_all();
        }
        Ok(())
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(temporary);
        io_error(target, e)
    })
}

/// Counts the bytes that reach the file.
struct Counting<W> {
    inner: W,
    written: u64,
}

impl<W: Write> Write for Counting<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.written += n as u64;
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Writes `target` atomically: `write` fills a buffered writer on a temporary file beside it,
/// which is then flushed, synced, checked for its length and renamed over `target`.
///
/// # Errors
/// [`Error::Io`] naming `target` if the temporary file cannot be created, `write` fails, or
/// the flush, sync, check or rename fails; the previous `target`, if any, is then untouched
/// and no temporary file is left.
pub fn write_atomically(
    target: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let temporary = temporary_path(target);
    let file = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&temporary)
        .map_err(|e| io_error(target, e))?;
    let mut writer = BufWriter::new(Counting {
        inner: file,
        written: 0,
    });
    let written = write(&mut writer).and_then(|()| writer.flush()).and_then(|()| {
        writer
            .into_inner()
            .map(|counting| counting.written)
            .map_err(|e| e.into_error())
    });
    match written {
        Ok(len) => commit(&temporary, target, Some(len)),
        Err(e) => {
            let _ = std::fs::remove_file(&temporary);
            Err(io_error(target, e))
        }
    }
}

/// Checks, before any work, that files can be created in `directory` (which must exist): a
/// probe file is created and removed.
///
/// # Errors
/// [`Error::NotWritable`] naming the directory and the reason (missing, not a directory,
/// read-only, no permission).
pub fn check_writable_dir(directory: &Path) -> Result<()> {
    let not_writable = |message: String| Error::NotWritable {
        path: directory.display().to_string(),
        message,
    };
    let metadata = std::fs::metadata(directory).map_err(|e| not_writable(e.to_string()))?;
    if !metadata.is_dir() {
        return Err(not_writable("not a directory".into()));
    }
    let probe = temporary_path(&directory.join("write-probe"));
    let file = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
        .map_err(|e| not_writable(e.to_string()))?;
    drop(file);
    std::fs::remove_file(&probe).map_err(|e| not_writable(e.to_string()))
}

/// [`check_writable_dir`] of the directory an output file `path` will be written in.
///
/// # Errors
/// As [`check_writable_dir`].
pub fn check_writable_file(path: &Path) -> Result<()> {
    check_writable_dir(directory_of(path))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A writer that fails after `left` bytes, as a full disk does.
    struct FailingAfter<'a> {
        inner: &'a mut dyn Write,
        left: usize,
    }

    impl Write for FailingAfter<'_> {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if self.left == 0 {
                return Err(std::io::Error::other("no space left on device (injected)"));
            }
            let n = buf.len().min(self.left);
            self.left -= n;
            self.inner.write(&buf[..n])
        }
        fn flush(&mut self) -> std::io::Result<()> {
            self.inner.flush()
        }
    }

    fn scratch_dir(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("meshless-atomic-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn leftovers(dir: &Path) -> Vec<String> {
        std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".tmp-"))
            .collect()
    }

    #[test]
    fn a_failing_writer_leaves_the_previous_file_intact() {
        let dir = scratch_dir("failing");
        let target = dir.join("solution.vtu");
        write_atomically(&target, |w| w.write_all(b"previous valid file")).unwrap();
        for k in [0, 5, 10_000] {
            let error = write_atomically(&target, |w| {
                let mut failing = FailingAfter { inner: w, left: k };
                for _ in 0..4096 {
                    failing.write_all(b"new contents that never fully arrive ")?;
                }
                Ok(())
            })
            .unwrap_err();
            assert!(
                matches!(&error, Error::Io { path, message } if path.ends_with("solution.vtu") && message.contains("injected")),
                "{error:?}"
            );
            assert_eq!(std::fs::read(&target).unwrap(), b"previous valid file");
            assert!(leftovers(&dir).is_empty(), "{:?}", leftovers(&dir));
        }
        write_atomically(&target, |w| w.write_all(b"replaced")).unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"replaced");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn unwritable_directories_are_detected_before_the_work() {
        let dir = scratch_dir("unwritable");
        check_writable_dir(&dir).unwrap();
        check_writable_file(&dir.join("out.csv")).unwrap();
        assert!(leftovers(&dir).is_empty());
        // A path whose parent is a regular file cannot be a directory (this holds for root too).
        let file = dir.join("regular");
        std::fs::write(&file, b"x").unwrap();
        for path in [file.join("sub"), file.clone(), dir.join("missing")] {
            let error = check_writable_dir(&path).unwrap_err();
            assert!(matches!(error, Error::NotWritable { .. }), "{error:?}");
        }
        assert!(matches!(
            check_writable_file(&file.join("out.vtu")),
            Err(Error::NotWritable { .. })
        ));
        // Writing there fails with an I/O error and creates nothing.
        assert!(matches!(
            write_atomically(&file.join("out.vtu"), |w| w.write_all(b"x")),
            Err(Error::Io { .. })
        ));
        // /proc refuses new files even to root.
        assert!(check_writable_dir(Path::new("/proc")).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
