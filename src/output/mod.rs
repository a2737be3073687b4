//! Result writers: the result folder of one run (`folder`: summary.json, CSV, pictures,
//! VTU), VTU/PVD files for ParaView and PNG plots.
//!
//! Every writer produces its file under a temporary sibling name and renames it at the
//! end, so an interrupted run never leaves a truncated file under the final name (a
//! dataset generator that is killed half-way can be resumed by checking which files
//! exist).
pub mod folder;
pub mod plot;
pub mod vtu;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A fresh temporary path in the same folder as `path` (rename is only atomic within
/// one file system), ending in `extension` because some encoders pick the format from
/// the file name. The counter keeps concurrent writers of the same target apart.
pub(crate) fn temp_sibling(path: &Path, extension: &str) -> std::io::Result<PathBuf> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name().ok_or_else(|| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("output path {} has no file name", path.display()),
        )
    })?;
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let tmp_name = format!(".{}.{}-{}.tmp.{}", name.to_string_lossy(), std::process::id(), n, extension);
    Ok(match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.join(tmp_name),
        _ => PathBuf::from(tmp_name),
    })
}
