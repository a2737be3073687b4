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
/// error the temporary file is removed and the error returned.
pub fn replace(path: &Path, tmp: &Path, durable: bool, write: impl FnOnce(&Path) -> io::Result<()>) -> io::Result<()> {
    let result = (|| {
        write(tmp)?;
        if durable {
            std::fs::File::open(tmp)?.sync_all()?;
        }
        std::fs::rename(tmp, path)
    })();
    if result.is_err() {
        // Best effort: the original error is the one worth reporting.
        let _ = std::fs::remove_file(tmp);
        return result;
    }
    if durable { sync_dir(path.parent().unwrap_or(Path::new("."))) } else { Ok(()) }
}

/// fsyncs a folder, so the renames inside it survive a crash.
pub fn sync_dir(dir: &Path) -> io::Result<()> {
    let dir = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
    std::fs::File::open(dir)?.sync_all()
}
