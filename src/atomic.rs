//! Files that appear whole or not at all. Every writer of the crate (shards, manifests,
//! result files, pictures, VTU) writes under a temporary name in the target's own folder
//! (a rename is atomic only within one file system) and renames it into place once the
//! write succeeded; a durable write also fsyncs the file before and the folder after the
//! rename, so a crash or power cut leaves the old file or the new one, never a torn one.

use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A fresh temporary path in the same folder as `path`, ending in `extension` because
/// some encoders pick the format from the file name. The counter keeps concurrent writers
/// of the same target apart.
pub fn temp_sibling(path: &Path, extension: &str) -> io::Result<PathBuf> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name().ok_or_else(|| {
        io::Error::new(io::ErrorKind::InvalidInput, format!("output path {} has no file name", path.display()))
    })?;
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let tmp_name = format!(".{}.{}-{}.tmp.{}", name.to_string_lossy(), std::process::id(), n, extension);
    Ok(match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.join(tmp_name),
        _ => PathBuf::from(tmp_name),
    })
}

/// Runs `write` on `tmp`, then renames it to `path`; `durable` adds the fsyncs. On any
/// error the temporary file is removed and the error returned (a full disk says so).
pub fn replace(path: &Path, tmp: &Path, durable: bool, write: impl FnOnce(&Path) -> io::Result<()>) -> io::Result<()> {
    let result = (|| {
        write(tmp)?;
        if durable {
            fault_point()?;
            std::fs::File::open(tmp)?.sync_all()?;
            fault_point()?;
        }
        std::fs::rename(tmp, path)
    })();
    if let Err(e) = result {
        // Best effort: the original error is the one worth reporting.
        let _ = std::fs::remove_file(tmp);
        return Err(disk_full(e));
    }
    if durable {
        fault_point().map_err(disk_full)?;
        sync_dir(path.parent().unwrap_or(Path::new("."))).map_err(disk_full)
    } else {
        Ok(())
    }
}

/// ENOSPC as "disk full: …" (an encoder wraps the OS error, so its text is checked too).
fn disk_full(e: io::Error) -> io::Error {
    let text = e.to_string();
    if e.raw_os_error() == Some(28) || text.contains("No space left on device") {
        io::Error::new(e.kind(), format!("disk full: {text}"))
    } else {
        e
    }
}

/// A crash or a full disk at a chosen durable step, for the tests that check what a
/// dataset folder survives. `MORPHGEN_FAULT_AT=N` aborts the process just before its N-th
/// durable step (the fsync of a temporary file, its rename, the fsync of its folder);
/// `MORPHGEN_FAULT_AT=N:enospc` makes that step fail with ENOSPC instead. Unset (always,
/// outside those tests) it does nothing.
fn fault_point() -> io::Result<()> {
    use std::sync::OnceLock;
    static PLAN: OnceLock<Option<(u64, bool)>> = OnceLock::new();
    static STEPS: AtomicU64 = AtomicU64::new(0);
    let plan = PLAN.get_or_init(|| {
        let v = std::env::var("MORPHGEN_FAULT_AT").ok()?;
        let (n, mode) = v.split_once(':').unwrap_or((&v, "abort"));
        Some((n.trim().parse().ok()?, mode == "enospc"))
    });
    let Some((at, enospc)) = *plan else { return Ok(()) };
    if STEPS.fetch_add(1, Ordering::SeqCst) + 1 == at {
        if enospc {
            return Err(io::Error::from_raw_os_error(28));
        }
        std::process::abort();
    }
    Ok(())
}

/// fsyncs a folder, so the renames inside it survive a crash.
pub fn sync_dir(dir: &Path) -> io::Result<()> {
    let dir = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
    std::fs::File::open(dir)?.sync_all()
}
