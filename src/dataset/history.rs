//! `history.jsonl`: one JSON line per run that wrote a dataset folder (generate, resume,
//! extend, merge), so a folder grown night after night says what each night added, what
//! failed, how fast, and which build did it. `inspect --history` prints it as a table.

use crate::build_info::Build;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

pub const FILE: &str = "history.jsonl";

#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Entry {
    /// "generate", "resume", "extend" or "merge".
    pub command: String,
    /// RFC 3339 UTC.
    pub started: String,
    pub finished: String,
    pub rows_added: u64,
    /// Rows of the folder after the run.
    pub rows_total: u64,
    /// Failed rows among those added, by `reason_class`.
    pub failures_by_class: BTreeMap<String, u64>,
    pub wall_s: f64,
    /// Rows added per second of wall time.
    pub rows_per_s: f64,
    pub threads: u64,
    pub host: String,
    pub build: Build,
}

/// Appends one line (a single write on an O_APPEND file, then fsync): a crash leaves at
/// worst a torn last line, which [`read`] skips with a warning.
pub fn append(dir: &Path, e: &Entry) -> Result<(), String> {
    let p = dir.join(FILE);
    let mut line = serde_json::to_string(e).map_err(|err| err.to_string())?;
    line.push('\n');
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&p)
        .map_err(|err| format!("cannot open {}: {err}", p.display()))?;
    f.write_all(line.as_bytes())
        .and_then(|_| f.sync_all())
        .map_err(|err| format!("cannot append to {}: {err}", p.display()))
}

/// The entries, oldest first, and a warning per line that is not an entry.
pub fn read(dir: &Path) -> Result<(Vec<Entry>, Vec<String>), String> {
    let p = dir.join(FILE);
    let text = match std::fs::read_to_string(&p) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((Vec::new(), Vec::new())),
        Err(e) => return Err(format!("cannot read {}: {e}", p.display())),
    };
    let (mut out, mut warnings) = (Vec::new(), Vec::new());
    for (i, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        match serde_json::from_str::<Entry>(line) {
            Ok(e) => out.push(e),
            Err(err) => warnings.push(format!("{}:{}: skipped, not a history entry ({err})", p.display(), i + 1)),
        }
    }
    Ok((out, warnings))
}

/// The history as a text table, one run a line.
pub fn table(entries: &[Entry]) -> String {
    let mut s = format!(
        "{:<24} {:<8} {:>9} {:>9} {:>7} {:>8} {:>9} {:>9}  {}\n",
        "started (UTC)", "command", "added", "total", "failed", "fail %", "wall s", "rows/s", "build"
    );
    for e in entries {
        let failed: u64 = e.failures_by_class.values().sum();
        s.push_str(&format!(
            "{:<24} {:<8} {:>9} {:>9} {:>7} {:>8.2} {:>9.1} {:>9.2}  {}\n",
            e.started,
            e.command,
            e.rows_added,
            e.rows_total,
            failed,
            100.0 * failed as f64 / e.rows_added.max(1) as f64,
            e.wall_s,
            e.rows_per_s,
            e.build.label()
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_torn_last_line_is_skipped_with_a_warning() {
        let d = std::env::temp_dir().join(format!("morphgen-history-unit-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let e = Entry {
            command: "generate".into(),
            started: "2026-01-01T00:00:00.000Z".into(),
            finished: "2026-01-01T00:00:10.000Z".into(),
            rows_added: 10,
            rows_total: 10,
            failures_by_class: BTreeMap::from([("min_step".to_string(), 2)]),
            wall_s: 10.0,
            rows_per_s: 1.0,
            threads: 2,
            host: "h".into(),
            build: Build::this(),
        };
        append(&d, &e).unwrap();
        append(&d, &e).unwrap();
        let mut f = std::fs::OpenOptions::new().append(true).open(d.join(FILE)).unwrap();
        f.write_all(b"{\"command\": \"gen").unwrap();
        let (entries, warnings) = read(&d).unwrap();
        assert_eq!(entries.len(), 2);
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert!(warnings[0].contains(":3: skipped"), "{warnings:?}");
        let t = table(&entries);
        assert!(t.lines().nth(1).unwrap().contains("20.00"), "2 of 10 rows failed: {t}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
