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
        reserve(tmp)?;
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

/// Writes a file atomically (temp name, fsync, rename, fsync folder).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), String> {
    replace(path, &path.with_extension("tmp"), true, |tmp| std::fs::write(tmp, bytes))
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// Makes `tmp` a new empty regular file of this process: a leftover there (a killed
/// write's file, or a symbolic link) is removed first, the entry itself and never what a
/// link points to, and the file is then created exclusively (O_EXCL never follows a link),
/// so the write that follows cannot land outside the target's folder.
fn reserve(tmp: &Path) -> io::Result<()> {
    match std::fs::symlink_metadata(tmp) {
        Ok(md) if md.is_dir() => {
            return Err(io::Error::new(
                io::ErrorKind::AlreadyExists,
                format!("{} is a folder where a temporary file goes", tmp.display()),
            ));
        }
        Ok(_) => std::fs::remove_file(tmp)?,
        Err(e) if e.kind() == io::ErrorKind::NotFound => {}
        Err(e) => return Err(e),
    }
    std::fs::OpenOptions::new().write(true).create_new(true).open(tmp).map(drop)
}

/// Opens `path` with `opts`, refusing a symbolic link at its last component (O_NOFOLLOW),
/// for the files a dataset folder appends to or probes in place.
pub fn open_nofollow(opts: &mut std::fs::OpenOptions, path: &Path) -> io::Result<std::fs::File> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        opts.custom_flags(libc::O_NOFOLLOW);
    }
    opts.open(path).map_err(|e| {
        #[cfg(unix)]
        if e.raw_os_error() == Some(libc::ELOOP) {
            return io::Error::new(
                e.kind(),
                format!("{} is a symbolic link, which is never followed ({e})", path.display()),
            );
        }
        e
    })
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

#[cfg(all(test, unix))]
mod tests {
    use super::*;

    /// A link put where the temporary file goes (a fixed name such as `manifest.tmp`) is
    /// removed, never written through; the file it points to keeps its bytes.
    #[test]
    fn a_linked_temporary_file_is_replaced_not_written_through() {
        let d = std::env::temp_dir().join(format!("morphgen-atomic-unit-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let victim = d.join("victim");
        std::fs::write(&victim, b"precious").unwrap();
        let (path, tmp) = (d.join("out.json"), d.join("out.tmp"));
        std::os::unix::fs::symlink(&victim, &tmp).unwrap();
        replace(&path, &tmp, false, |t| std::fs::write(t, b"new")).unwrap();
        assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        assert!(std::fs::symlink_metadata(&tmp).is_err());
        // A link opened with no-follow is refused, never truncated.
        let link = d.join("probe");
        std::os::unix::fs::symlink(&victim, &link).unwrap();
        let e = open_nofollow(std::fs::OpenOptions::new().write(true).create(true).truncate(true), &link).unwrap_err();
        assert!(e.to_string().contains("is a symbolic link"), "{e}");
        assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
        let _ = std::fs::remove_dir_all(&d);
    }
}
