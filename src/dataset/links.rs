//! A dataset folder never leads morphgen outside itself. A symbolic link inside it (a
//! linked `shards/` or `plots/`, a linked manifest, history or shard file) would make a
//! run delete, overwrite or append to files elsewhere, or take another folder's shards for
//! its own rows; on a shared volume, or in a folder received from someone else, that is
//! another user's data. So every command that reads or writes a dataset folder first
//! refuses one holding a link at its top level, in `shards/` or in `plots/`, naming the
//! link and where it points; the writers then open their files without following links
//! (see `crate::atomic`), in case one appears while they run.
//!
//! The folder given on the command line (`--out`, or the folder of `validate`) may itself
//! be a link, as may the folders above it: the user chose that path.

use std::path::Path;

/// The sub-folders whose entries are checked too (each must itself be a real folder).
const CHECKED: [&str; 2] = ["shards", super::pictures::FOLDER];

/// The links directly in `dir`, in `shards/` and in `plots/`, as "NAME → TARGET", sorted.
pub fn links_in(dir: &Path) -> Vec<String> {
    let mut found = Vec::new();
    let mut scan = |folder: &Path, prefix: &str| {
        let Ok(rd) = std::fs::read_dir(folder) else { return };
        for e in rd.flatten() {
            let is_link = e.file_type().is_ok_and(|t| t.is_symlink());
            if is_link {
                let target = std::fs::read_link(e.path())
                    .map_or_else(|err| format!("(unreadable: {err})"), |t| t.display().to_string());
                found.push(format!("{prefix}{} → {target}", e.file_name().to_string_lossy()));
            }
        }
    };
    scan(dir, "");
    for sub in CHECKED {
        let p = dir.join(sub);
        // A linked sub-folder is itself reported by the scan above; its entries are not read.
        if std::fs::symlink_metadata(&p).is_ok_and(|m| m.is_dir()) {
            scan(&p, &format!("{sub}/"));
        }
    }
    found.sort();
    found
}

/// Refuses a dataset folder that holds a link (see the module doc); the error names each.
pub fn refuse_links(dir: &Path) -> Result<(), String> {
    let found = links_in(dir);
    if found.is_empty() {
        return Ok(());
    }
    Err(format!(
        "{}: holds {} symbolic link(s): {}; morphgen never reads or writes through a link inside a dataset folder (it could lead outside it), so nothing was read or changed; replace each link with the file or folder itself",
        dir.display(),
        found.len(),
        found.join(", ")
    ))
}

/// Whether `path` is a regular file itself (not a link to one).
pub fn is_plain_file(path: &Path) -> bool {
    std::fs::symlink_metadata(path).is_ok_and(|m| m.is_file())
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;

    #[test]
    fn links_at_the_top_in_shards_and_in_plots_are_named_with_their_targets() {
        let d = std::env::temp_dir().join(format!("morphgen-links-unit-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(d.join("shards")).unwrap();
        std::fs::create_dir_all(d.join("elsewhere")).unwrap();
        assert_eq!(refuse_links(&d), Ok(()));
        std::os::unix::fs::symlink("/etc/hostname", d.join("shards/part-00000.parquet")).unwrap();
        std::os::unix::fs::symlink(d.join("elsewhere"), d.join("plots")).unwrap();
        let found = links_in(&d);
        assert_eq!(found.len(), 2, "{found:?}");
        assert!(found[0].starts_with("plots → ") && found[0].ends_with("elsewhere"), "{found:?}");
        assert_eq!(found[1], "shards/part-00000.parquet → /etc/hostname");
        let e = refuse_links(&d).unwrap_err();
        assert!(e.contains("2 symbolic link(s)") && e.contains("/etc/hostname"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
