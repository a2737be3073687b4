//! `history.jsonl`: one JSON line per run that wrote a dataset folder (generate, resume,
//! extend, merge), so a folder grown night after night says what each night added, what
//! failed, how fast, and which build did it. `inspect --history` prints it as a table.
//! A run killed before its line is accounted for by the next run's "unlogged" line, so
//! the rows added over the history sum to the rows of the folder.

use crate::build_info::Build;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

pub const FILE: &str = "history.jsonl";

#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Entry {
    /// "generate", "resume", "extend", "merge", or "unlogged": the rows of runs that wrote
    /// no line (killed or failed ones, or builds before the history), written by the run
    /// that found them (its build, host and times are those of the shards holding them).
    pub command: String,
    /// RFC 3339 UTC.
    pub started: String,
    pub finished: String,
    /// The rows this run computed (for a merge: the rows it linked). Over the lines other
    /// than merges they sum to the folder's rows.
    pub rows_added: u64,
    /// Rows of the folder after the run (of the task's folder for a cluster task).
    pub rows_total: u64,
    /// Failed rows among those added, by `reason_class`.
    pub failures_by_class: BTreeMap<String, u64>,
    pub wall_s: f64,
    /// Rows added per second of wall time.
    pub rows_per_s: f64,
    pub threads: u64,
    pub host: String,
    pub build: Build,
    /// "I/N" when the run wrote the folder of cluster task I of N (a merge carries those
    /// lines into the merged folder, so its history says what each task computed); absent
    /// for a whole run and in the lines of older builds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cluster_shard: Option<String>,
}

/// Appends one line (a single write on an O_APPEND file, then fsync): a crash leaves at
/// worst a torn last line, which [`read`] skips with a warning.
pub fn append(dir: &Path, e: &Entry) -> Result<(), String> {
    append_all(dir, std::slice::from_ref(e))
}

/// Appends the lines of `entries` in their order, as one write. The file is opened
/// without following a link (a linked history would append elsewhere), and a file whose
/// last line is torn (a killed append) first gets its line ended, so the torn line stays
/// one skipped line and never swallows these.
pub fn append_all(dir: &Path, entries: &[Entry]) -> Result<(), String> {
    use std::io::{Read, Seek, SeekFrom};
    let p = dir.join(FILE);
    let mut text = String::new();
    for e in entries {
        text.push_str(&serde_json::to_string(e).map_err(|err| err.to_string())?);
        text.push('\n');
    }
    let mut f = crate::atomic::open_nofollow(std::fs::OpenOptions::new().create(true).read(true).append(true), &p)
        .map_err(|err| format!("cannot open {}: {err}", p.display()))?;
    let mut last = [b'\n'];
    let len = f.metadata().map_err(|err| format!("cannot read {}: {err}", p.display()))?.len();
    if len > 0 {
        f.seek(SeekFrom::End(-1))
            .and_then(|_| f.read_exact(&mut last))
            .map_err(|err| format!("cannot read {}: {err}", p.display()))?;
    }
    if last[0] != b'\n' {
        text.insert(0, '\n');
    }
    f.write_all(text.as_bytes())
        .and_then(|_| f.sync_all())
        .map_err(|err| format!("cannot append to {}: {err}", p.display()))
}

/// The entries, oldest first, and a warning per line that is not an entry.
pub fn read(dir: &Path) -> Result<(Vec<Entry>, Vec<String>), String> {
    let p = dir.join(FILE);
    let opened = crate::atomic::open_nofollow(std::fs::OpenOptions::new().read(true), &p);
    let text = match opened.and_then(|mut f| {
        let mut t = String::new();
        std::io::Read::read_to_string(&mut f, &mut t).map(|_| t)
    }) {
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

/// The command of the line that accounts for rows whose runs wrote no line of their own.
pub const UNLOGGED: &str = "unlogged";

/// What the lines of the runs that computed rows add up to: rows and failed rows by class
/// (merge lines are left out: a merge links the rows its tasks' lines account for).
pub fn accounted(entries: &[Entry]) -> (u64, BTreeMap<String, u64>) {
    let (mut rows, mut failures) = (0u64, BTreeMap::new());
    for e in entries.iter().filter(|e| e.command != "merge") {
        rows += e.rows_added;
        for (class, n) in &e.failures_by_class {
            *failures.entry(class.clone()).or_insert(0) += n;
        }
    }
    (rows, failures)
}

/// Who computed the rows no line accounts for, as far as the shard files say.
pub struct Computed {
    pub started: String,
    pub finished: String,
    pub threads: u64,
    pub host: String,
    pub build: Build,
}

/// The line for the rows a folder holds that neither its history (`logged`) nor the run
/// now ending (`added` rows, `added_failures`) accounts for: rows of runs killed or failed
/// before they wrote their line (or whose line was torn), or of a build before the history. With it the rows added over the
/// computing lines sum to the folder's rows, and their failures by class to the folder's.
/// `None` when every row is accounted for.
pub fn unlogged(
    logged: &[Entry],
    rows: u64,
    failures: &BTreeMap<String, u64>,
    added: u64,
    added_failures: &BTreeMap<String, u64>,
    who: Computed,
    cluster_shard: Option<String>,
) -> Option<Entry> {
    let (done, done_failures) = accounted(logged);
    let missing = rows.checked_sub(done + added).filter(|n| *n > 0)?;
    let mut by_class = BTreeMap::new();
    for (class, n) in failures {
        let known = done_failures.get(class).unwrap_or(&0) + added_failures.get(class).unwrap_or(&0);
        if *n > known {
            by_class.insert(class.clone(), n - known);
        }
    }
    let wall_s = match (unix_s(&who.started), unix_s(&who.finished)) {
        (Ok(a), Ok(b)) if b > a => b - a,
        _ => 0.0,
    };
    Some(Entry {
        command: UNLOGGED.into(),
        started: who.started,
        finished: who.finished,
        rows_added: missing,
        rows_total: rows - added,
        failures_by_class: by_class,
        wall_s,
        rows_per_s: if wall_s > 0.0 { missing as f64 / wall_s } else { 0.0 },
        threads: who.threads,
        host: who.host,
        build: who.build,
        cluster_shard,
    })
}

/// The history as a text table, one run a line.
pub fn table(entries: &[Entry]) -> String {
    let mut s = format!(
        "{:<24} {:<8} {:>9} {:>9} {:>7} {:>8} {:>9} {:>9} {:>6}  {}\n",
        "started (UTC)", "command", "added", "total", "failed", "fail %", "wall s", "rows/s", "task", "build"
    );
    for e in entries {
        let failed: u64 = e.failures_by_class.values().sum();
        s.push_str(&format!(
            "{:<24} {:<8} {:>9} {:>9} {:>7} {:>8.2} {:>9.1} {:>9.2} {:>6}  {}\n",
            e.started,
            e.command,
            e.rows_added,
            e.rows_total,
            failed,
            100.0 * failed as f64 / e.rows_added.max(1) as f64,
            e.wall_s,
            e.rows_per_s,
            e.cluster_shard.as_deref().unwrap_or("-"),
            e.build.label()
        ));
    }
    s
}

/// The picture `inspect --history` draws, beside history.jsonl (not in plots/, which each
/// run redraws from the rows).
pub const PICTURE: &str = "history.png";

/// Seconds since the Unix epoch of an entry's RFC 3339 time.
fn unix_s(t: &str) -> Result<f64, String> {
    let st = humantime::parse_rfc3339(t).map_err(|e| format!("\"{t}\" is not an RFC 3339 UTC time ({e})"))?;
    Ok(st.duration_since(std::time::UNIX_EPOCH).map_err(|e| e.to_string())?.as_secs_f64())
}

/// The runs that computed rows (generate, resume, extend) as (days after the first run's
/// start, failure rate in %, rows per second); merges only link files, so their
/// throughput says nothing about the simulations and is left out, and so are the lines of
/// unlogged runs, whose times are pieced together from their shards.
pub fn series(entries: &[Entry]) -> Result<Vec<(f64, f64, f64)>, String> {
    let computing: Vec<&Entry> = entries.iter().filter(|e| plotted(e)).collect();
    let Some(first) = computing.first() else { return Ok(Vec::new()) };
    let t0 = unix_s(&first.started)?;
    computing
        .iter()
        .map(|e| {
            let failed: u64 = e.failures_by_class.values().sum();
            Ok(((unix_s(&e.started)? - t0) / 86_400.0, 100.0 * failed as f64 / e.rows_added as f64, e.rows_per_s))
        })
        .collect()
}

fn plotted(e: &Entry) -> bool {
    e.command != "merge" && e.command != UNLOGGED && e.rows_added > 0
}

/// Draws failure rate and throughput against the run date into `dir`/[`PICTURE`]; `None`
/// when no run computed rows.
pub fn draw(dir: &Path, entries: &[Entry]) -> Result<Option<super::pictures::Picture>, String> {
    use crate::output::plot::{self, Series};
    use crate::scene::Quantity;
    let pts = series(entries)?;
    let Some(first) = entries.iter().find(|e| plotted(e)) else { return Ok(None) };
    let merges = entries.iter().filter(|e| e.command == "merge").count();
    let one = |f: fn(&(f64, f64, f64)) -> (f64, f64)| {
        vec![Series { label: String::new(), points: pts.iter().map(f).collect() }]
    };
    let x = Quantity::new(&format!("run start after {}", first.started), "d");
    let panels = [
        (Quantity::new("failure rate of the rows added", "%"), one(|p| (p.0, p.1))),
        (Quantity::new("throughput", "rows/s"), one(|p| (p.0, p.2))),
    ];
    let title = format!("Run history: {} runs that computed rows", pts.len());
    let drawn = plot::stacked_line_plots(&dir.join(PICTURE), &title, &x, &panels)?;
    let left_out = if merges > 0 {
        format!("; merges (they link files, computing nothing) are left out: {merges}")
    } else {
        String::new()
    };
    Ok(Some(super::pictures::Picture {
        file: PICTURE.into(),
        caption: format!(
            "Run history from {FILE}: per run that computed rows (generate, resume, extend), the share of the rows it added that failed (top) and the rows it added per second of wall time (bottom), against the run's start{left_out}."
        ),
        drawn,
    }))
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
            cluster_shard: None,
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

    /// A killed append leaves a line without its '\n': the next append ends it first, so
    /// only the torn line is lost, and a linked history is never appended to.
    #[test]
    fn an_append_after_a_torn_line_starts_a_new_line() {
        let d = std::env::temp_dir().join(format!("morphgen-history-torn-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let e = Entry {
            command: "generate".into(),
            started: "2026-01-01T00:00:00.000Z".into(),
            finished: "2026-01-01T00:00:10.000Z".into(),
            rows_added: 10,
            rows_total: 10,
            failures_by_class: BTreeMap::new(),
            wall_s: 10.0,
            rows_per_s: 1.0,
            threads: 2,
            host: "h".into(),
            build: Build::this(),
            cluster_shard: None,
        };
        append(&d, &e).unwrap();
        std::fs::OpenOptions::new().append(true).open(d.join(FILE)).unwrap().write_all(b"{\"command\": \"gen").unwrap();
        append(&d, &Entry { command: "resume".into(), ..e.clone() }).unwrap();
        let (entries, warnings) = read(&d).unwrap();
        assert_eq!(entries.iter().map(|e| e.command.as_str()).collect::<Vec<_>>(), ["generate", "resume"]);
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        #[cfg(unix)]
        {
            let other = d.join("other");
            std::fs::write(&other, b"x").unwrap();
            std::fs::remove_file(d.join(FILE)).unwrap();
            std::os::unix::fs::symlink(&other, d.join(FILE)).unwrap();
            assert!(append(&d, &e).unwrap_err().contains("symbolic link"));
            assert_eq!(std::fs::read(&other).unwrap(), b"x");
        }
        let _ = std::fs::remove_dir_all(&d);
    }

    /// Rows a killed run left are an "unlogged" line, with the failures no line counts.
    #[test]
    fn rows_no_line_accounts_for_are_an_unlogged_line() {
        let e = |rows: u64, failed: u64| Entry {
            command: "generate".into(),
            started: "2026-01-01T00:00:00.000Z".into(),
            finished: "2026-01-01T00:00:10.000Z".into(),
            rows_added: rows,
            rows_total: rows,
            failures_by_class: BTreeMap::from([("min_step".to_string(), failed)]),
            wall_s: 10.0,
            rows_per_s: 1.0,
            threads: 2,
            host: "h".into(),
            build: Build::this(),
            cluster_shard: None,
        };
        let who = || Computed {
            started: "2026-01-02T00:00:00.000Z".into(),
            finished: "2026-01-02T00:00:04.000Z".into(),
            threads: 4,
            host: "node7".into(),
            build: Build::this(),
        };
        let merge = Entry { command: "merge".into(), ..e(10, 1) };
        let logged = [e(10, 1), merge];
        let all = BTreeMap::from([("min_step".to_string(), 4), ("newton".to_string(), 1)]);
        let added = BTreeMap::from([("min_step".to_string(), 2)]);
        let u = unlogged(&logged, 30, &all, 12, &added, who(), None).unwrap();
        assert_eq!((u.command.as_str(), u.rows_added, u.rows_total), (UNLOGGED, 8, 18));
        assert_eq!(u.failures_by_class, BTreeMap::from([("min_step".to_string(), 1), ("newton".to_string(), 1)]));
        assert_eq!((u.wall_s, u.rows_per_s, u.host.as_str()), (4.0, 2.0, "node7"));
        assert!(unlogged(&logged, 22, &all, 12, &added, who(), None).is_none());
    }

    #[test]
    fn the_history_picture_plots_computing_runs_against_days() {
        let e = |command: &str, started: &str, added: u64, failed: u64, rate: f64| Entry {
            command: command.into(),
            started: started.into(),
            finished: started.into(),
            rows_added: added,
            rows_total: added,
            failures_by_class: BTreeMap::from([("min_step".to_string(), failed)]),
            wall_s: added as f64 / rate,
            rows_per_s: rate,
            threads: 2,
            host: "h".into(),
            build: Build::this(),
            cluster_shard: None,
        };
        let entries = [
            e("generate", "2026-01-01T00:00:00.000Z", 10, 2, 5.0),
            e("merge", "2026-01-01T06:00:00.000Z", 10, 2, 900.0),
            e("extend", "2026-01-02T12:00:00.000Z", 4, 1, 2.5),
        ];
        // 36 h later is 1.5 days; 2 of 10 and 1 of 4 rows failed.
        assert_eq!(series(&entries).unwrap(), vec![(0.0, 20.0, 5.0), (1.5, 25.0, 2.5)]);
        let d = std::env::temp_dir().join(format!("morphgen-history-picture-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let p = draw(&d, &entries).unwrap().unwrap();
        assert!(d.join(PICTURE).is_file());
        assert!(p.caption.contains("are left out: 1"), "{}", p.caption);
        assert_eq!(p.drawn.panels.len(), 2);
        assert_eq!(p.drawn.panels[1].y_range, Some([2.5, 5.0]));
        let bad = [e("generate", "yesterday", 1, 0, 1.0)];
        assert!(series(&bad).unwrap_err().contains("\"yesterday\" is not an RFC 3339"));
        assert!(draw(&d, &entries[1..2]).unwrap().is_none(), "a merge alone computed nothing");
        let _ = std::fs::remove_dir_all(&d);
    }
}
