//! `morphgen merge`: joins the folders of a cluster run (`generate --shard I/N`, one
//! folder per task) into one dataset equal to a single-process run.
//!
//! Every input folder is checked first (manifest complete, campaign checksum, labels
//! `I/N` with one N and every I exactly once, shard ranges); nothing is written before
//! all of them pass. The dataset is then assembled in a temporary sibling of `--out`:
//! shard files are hard-linked (copied across filesystems) and their SHA-256 checked
//! against the input manifests, then campaign.toml, stats.json, the card and the manifest
//! are written, everything is fsynced and the folder is renamed to `--out`. A refusal or
//! failure removes the temporary folder; the inputs are only ever read.

use super::campaign::Campaign;
use super::generate;
use super::manifest::{self, Manifest, ShardEntry};
use super::stats;
use crate::error::Error;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::path::{Component, Path, PathBuf};

/// What a merge did.
#[derive(Debug, serde::Serialize)]
pub struct MergeSummary {
    pub folders: u64,
    /// N of the cluster run.
    pub tasks: u64,
    pub shard_files: u64,
    pub rows: u64,
    pub failed: u64,
    pub linked: u64,
    pub copied: u64,
}

/// One checked input folder.
struct ShardFolder {
    dir: PathBuf,
    manifest: Manifest,
    /// (I, N) of `cluster_shard`; a folder without a label (a whole run) is 0/1.
    label: (u64, u64),
}

fn label_text(label: (u64, u64)) -> String {
    format!("{}/{}", label.0, label.1)
}

/// Parses a manifest's `cluster_shard` ("I/N", absent for a whole run).
fn parse_label(s: Option<&str>) -> Result<(u64, u64), String> {
    let Some(s) = s else { return Ok((0, 1)) };
    generate::Shard::parse(s)
        .map(|sh| (sh.index, sh.count))
        .ok_or_else(|| format!("cluster_shard \"{s}\" is not I/N with 0 ≤ I < N"))
}

/// Campaigns parsed so far, by the SHA-256 of their text (parsing may run a probe
/// simulation, so each distinct campaign is parsed once, not once per folder).
type Campaigns = BTreeMap<String, Campaign>;

/// Reads and checks one input folder on its own; problems are prefixed with the folder.
fn read_folder(dir: &Path, campaigns: &mut Campaigns) -> Result<ShardFolder, Vec<String>> {
    let d = dir.display();
    if !dir.is_dir() {
        let what = if dir.exists() { "is not a folder" } else { "does not exist" };
        return Err(vec![format!("{d}: {what}")]);
    }
    // A linked shard would be hard-linked as the link itself into the merged dataset.
    super::links::refuse_links(dir).map_err(|e| vec![e])?;
    let manifest = match manifest::read_manifest(dir) {
        Ok(Some(m)) => m,
        Ok(None) => return Err(vec![format!("{d}: no manifest.json (not a folder written by morphgen generate)")]),
        Err(e) => return Err(vec![e]),
    };
    let cpath = dir.join("campaign.toml");
    let text = std::fs::read_to_string(&cpath).map_err(|e| vec![format!("{d}: cannot read campaign.toml: {e}")])?;
    let sha = manifest::sha256_hex(text.as_bytes());
    if sha != manifest.campaign_sha256 {
        return Err(vec![format!(
            "{d}: campaign.toml (sha256 {}…) does not match the manifest's campaign_sha256 {}…",
            short(&sha),
            short(&manifest.campaign_sha256)
        )]);
    }
    if !campaigns.contains_key(&sha) {
        let c = Campaign::parse(&text).map_err(|e| vec![format!("{d}: campaign.toml: {e}")])?;
        campaigns.insert(sha.clone(), c);
    }
    let campaign = &campaigns[&sha];
    let label = parse_label(manifest.cluster_shard.as_deref()).map_err(|e| vec![format!("{d}: manifest {e}")])?;
    let mut problems = Vec::new();
    let resume_hint =
        format!("finish it with `morphgen generate CAMPAIGN --out {d} --shard {} --resume`", label_text(label));
    if (manifest.samples, manifest.shard_rows, manifest.n_shards)
        != (campaign.samples, campaign.shard_rows, campaign.n_shards())
    {
        problems.push(format!(
            "{d}: manifest says samples = {}, shard_rows = {}, n_shards = {}; its campaign.toml says {}, {}, {}",
            manifest.samples,
            manifest.shard_rows,
            manifest.n_shards,
            campaign.samples,
            campaign.shard_rows,
            campaign.n_shards()
        ));
        return Err(problems);
    }
    // The manifest must list exactly this task's shard files, with their ranges.
    let (i, n) = label;
    let mut listed: BTreeMap<&str, &ShardEntry> = BTreeMap::new();
    for e in &manifest.shards {
        if listed.insert(e.file.as_str(), e).is_some() {
            problems.push(format!("{d}: the manifest lists {} twice", e.file));
        }
    }
    let mine: Vec<u64> = (0..campaign.n_shards()).filter(|k| k % n == i).collect();
    if !manifest.complete {
        let done = mine.iter().filter(|k| listed.contains_key(manifest::shard_file(**k).as_str())).count();
        problems.push(format!(
            "{d}: incomplete shard folder (manifest complete = false, {done} of {} shard files done: generation interrupted or still running); {resume_hint}",
            mine.len()
        ));
        return Err(problems);
    }
    for &k in &mine {
        let rel = manifest::shard_file(k);
        let Some(e) = listed.remove(rel.as_str()) else {
            problems
                .push(format!("{d}: incomplete shard folder: shard {rel} is missing from the manifest; {resume_hint}"));
            continue;
        };
        let lo = k * campaign.shard_rows;
        let hi = (lo + campaign.shard_rows).min(campaign.samples);
        if (e.index_lo, e.index_hi, e.rows) != (lo, hi, hi - lo) || e.failed > e.rows {
            problems.push(format!(
                "{d}: manifest entry {rel} has rows {}..{} ({} rows, {} failed); shard {k} is rows {lo}..{hi}",
                e.index_lo, e.index_hi, e.rows, e.failed
            ));
        }
    }
    for f in listed.keys() {
        problems.push(format!("{d}: the manifest lists {f}, which is not a shard file of task {}", label_text(label)));
    }
    if problems.is_empty() { Ok(ShardFolder { dir: dir.to_path_buf(), manifest, label }) } else { Err(problems) }
}

fn describe_label(m: &Manifest) -> String {
    match &m.cluster_shard {
        Some(l) => format!("cluster_shard \"{l}\""),
        None => "no cluster_shard (a whole dataset, 0/1)".into(),
    }
}

fn short(sha: &str) -> &str {
    sha.get(..12).unwrap_or(sha)
}

/// `p` made absolute with its existing part resolved (symlinks, `..`), for comparing
/// folders; the part that does not exist yet is appended as given.
fn resolved(p: &Path) -> PathBuf {
    let abs = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let mut existing = abs.as_path();
    let mut rest = Vec::new();
    loop {
        if let Ok(c) = existing.canonicalize() {
            let mut out = c;
            for r in rest.iter().rev() {
                out.push(r);
            }
            return out;
        }
        match (existing.parent(), existing.file_name()) {
            (Some(parent), Some(name)) => {
                rest.push(name.to_os_string());
                existing = parent;
            }
            _ => return abs,
        }
    }
}

/// Checks --out: new, or an empty folder, and not inside an input folder.
fn check_out(out: &Path, inputs: &[PathBuf]) -> Result<(), String> {
    let o = out.display();
    if out.exists() {
        if !out.is_dir() {
            return Err(format!("--out {o}: exists and is not a folder"));
        }
        let nonempty =
            std::fs::read_dir(out).map_err(|e| format!("--out {o}: cannot list the folder: {e}"))?.next().is_some();
        if nonempty {
            return Err(format!(
                "--out {o}: the folder exists and is not empty; merge publishes into a new or empty folder"
            ));
        }
    }
    if out.components().next_back().is_none_or(|c| !matches!(c, Component::Normal(_))) {
        return Err(format!("--out {o}: name a folder (not `.`, `..` or a root)"));
    }
    let ro = resolved(out);
    for i in inputs {
        let ri = resolved(i);
        if ro.starts_with(&ri) {
            return Err(format!(
                "--out {o}: lies inside the input folder {}; merge never writes into its inputs",
                i.display()
            ));
        }
    }
    Ok(())
}

/// Checks all inputs together; returns them sorted by shard index I, with their campaign.
fn check_inputs(inputs: &[PathBuf]) -> Result<(Vec<ShardFolder>, Campaign), String> {
    let mut campaigns = Campaigns::new();
    let mut problems = Vec::new();
    let mut seen: BTreeMap<PathBuf, &Path> = BTreeMap::new();
    for dir in inputs {
        if let Some(first) = seen.insert(resolved(dir), dir) {
            problems.push(format!("{}: given twice (also as {})", dir.display(), first.display()));
        }
    }
    let mut folders = Vec::new();
    for dir in inputs {
        match read_folder(dir, &mut campaigns) {
            Ok(f) => folders.push(f),
            Err(p) => problems.extend(p),
        }
    }
    if let Some(r) = folders.first() {
        let (rd, rm) = (r.dir.display().to_string(), &r.manifest);
        for f in &folders[1..] {
            let (d, m) = (f.dir.display(), &f.manifest);
            if m.campaign_sha256 != rm.campaign_sha256 {
                problems.push(format!(
                    "{d}: campaign mismatch: its campaign sha256 is {}…, {rd}'s is {}… (all folders must come from the same campaign file)",
                    short(&m.campaign_sha256),
                    short(&rm.campaign_sha256)
                ));
            }
            for (key, a, b) in [("samples", m.samples, rm.samples), ("shard_rows", m.shard_rows, rm.shard_rows)] {
                if a != b {
                    problems.push(format!("{d}: {key} = {a} differs from {rd}'s {key} = {b}"));
                }
            }
            for (key, a, b) in [
                ("scene", &m.scene, &rm.scene),
                ("morphgen_version", &m.morphgen_version, &rm.morphgen_version),
                ("schema_version", &m.schema_version, &rm.schema_version),
            ] {
                if a != b {
                    problems.push(format!("{d}: {key} \"{a}\" differs from {rd}'s \"{b}\""));
                }
            }
            if f.label.1 != r.label.1 {
                problems.push(format!(
                    "{d}: {} has N = {}, {rd}'s {} has N = {} (all folders must come from one --shard I/N run)",
                    describe_label(m),
                    f.label.1,
                    describe_label(rm),
                    r.label.1
                ));
            }
        }
        let n = r.label.1;
        let mut by_index: BTreeMap<u64, Vec<&Path>> = BTreeMap::new();
        for f in folders.iter().filter(|f| f.label.1 == n) {
            by_index.entry(f.label.0).or_default().push(&f.dir);
        }
        for (i, dirs) in &by_index {
            if dirs.len() > 1 {
                let names: Vec<String> = dirs.iter().map(|p| p.display().to_string()).collect();
                problems.push(format!("duplicate shard index {i}/{n}: held by {}", names.join(" and ")));
            }
        }
        // A folder that failed its own checks still counts as present (its problem is reported).
        let failed_labels: Vec<(u64, u64)> = inputs
            .iter()
            .filter(|d| !folders.iter().any(|f| &f.dir == *d))
            .filter_map(|d| manifest::read_manifest(d).ok().flatten())
            .filter_map(|m| parse_label(m.cluster_shard.as_deref()).ok())
            .collect();
        let missing: Vec<String> = (0..n)
            .filter(|i| !by_index.contains_key(i) && !failed_labels.contains(&(*i, n)))
            .map(|i| format!("{i}/{n}"))
            .collect();
        if !missing.is_empty() {
            problems.push(format!(
                "missing shard index {}: no input folder holds cluster_shard \"{}\" (all N = {n} task folders are needed)",
                missing.join(", "),
                missing.join("\", \"")
            ));
        }
    }
    if problems.is_empty() {
        folders.sort_by_key(|f| f.label.0);
        let c = folders.first().and_then(|f| campaigns.remove(&f.manifest.campaign_sha256));
        c.map(|c| (folders, c)).ok_or_else(|| "merge: no input folder could be read".to_string())
    } else {
        Err(format!("merge refused ({} problem(s)); nothing was written:\n  {}", problems.len(), problems.join("\n  ")))
    }
}

/// The file inside an assembly folder that marks it as a merge's own, naming its pid.
const MARKER: &str = ".morphgen-merge";

/// Whether `dir` is an assembly folder a merge of process `pid` made: a folder itself (not
/// a link) holding the marker file (not a link) that names that pid. Anything else of
/// that name is someone else's and is never removed.
fn own_assembly(dir: &Path, pid: u32) -> bool {
    let marker = dir.join(MARKER);
    std::fs::symlink_metadata(dir).is_ok_and(|m| m.is_dir())
        && super::links::is_plain_file(&marker)
        && std::fs::read_to_string(&marker)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .is_some_and(|v| v["pid"].as_u64() == Some(u64::from(pid)))
}

/// Removes the assembly folders `.NAME.merge-PID` of merges into NAME that were killed
/// (no process PID any more); a merge still running keeps its own, and a folder of that
/// name that a merge did not make stays.
fn remove_dead_merges(parent: &Path, name: &str) {
    let prefix = format!(".{name}.merge-");
    let Ok(rd) = std::fs::read_dir(parent) else { return };
    for e in rd.flatten() {
        let file = e.file_name().to_string_lossy().to_string();
        let Some(pid) = file.strip_prefix(&prefix).and_then(|p| p.parse::<u32>().ok()) else { continue };
        let gone = Path::new("/proc/self").exists() && !Path::new(&format!("/proc/{pid}")).exists();
        if pid != std::process::id() && gone && own_assembly(&e.path(), pid) {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

/// Removes the temporary assembly folder unless the merge was published.
struct TempDir {
    path: PathBuf,
    keep: bool,
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if !self.keep {
            let _ = std::fs::remove_dir_all(&self.path);
        }
    }
}

/// Why a shard file could not be brought over: the input cannot be read (a problem of
/// the input, exit 2) or the output cannot be written (exit 1).
enum Transfer {
    Read(String),
    Write(String),
}

/// Hard-links `src` to `dst` or, where that is impossible (another filesystem), copies
/// it; returns the SHA-256 of what `dst` holds and whether it was linked.
fn link_or_copy(src: &Path, dst: &Path) -> Result<(String, bool), Transfer> {
    let read = |e: std::io::Error| Transfer::Read(format!("cannot read {}: {e}", src.display()));
    let write = |e: std::io::Error| Transfer::Write(format!("cannot write {}: {e}", dst.display()));
    if std::fs::hard_link(src, dst).is_ok() {
        return Ok((manifest::file_sha256(dst).map_err(read)?, true));
    }
    let mut from = std::fs::File::open(src).map_err(read)?;
    let mut to = std::fs::File::create(dst).map_err(write)?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = from.read(&mut buf).map_err(read)?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
        to.write_all(&buf[..n]).map_err(write)?;
    }
    to.sync_all().map_err(write)?;
    Ok((h.finalize().iter().map(|b| format!("{b:02x}")).collect(), false))
}

/// Checks that the shard file holds exactly the rows its entry names: its columns and the
/// campaign its metadata names are this campaign's (as `--resume` requires of a shard it
/// reuses), then its own `index` column (indices index_lo, index_lo + 1, …, index_hi − 1
/// in order) and its `status` column (the failed count): a checksum vouches for the bytes,
/// not for them being this shard's rows.
fn own_rows(c: &Campaign, path: &Path, e: &ShardEntry) -> Result<(), String> {
    super::writer::check_reusable(c, path)?;
    use arrow_array::Array;
    use arrow_array::cast::AsArray;
    use arrow_array::types::UInt64Type;
    let f = std::fs::File::open(path).map_err(|err| format!("cannot read it: {err}"))?;
    let b = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f)
        .map_err(|err| format!("unreadable Parquet: {err}"))?;
    // The two columns only: a merge otherwise just links files.
    let roots: Vec<usize> = b
        .schema()
        .fields()
        .iter()
        .enumerate()
        .filter(|(_, x)| matches!(x.name().as_str(), "index" | "status"))
        .map(|(i, _)| i)
        .collect();
    let mask = parquet::arrow::ProjectionMask::roots(b.parquet_schema(), roots);
    let reader = b.with_projection(mask).build().map_err(|err| format!("unreadable Parquet: {err}"))?;
    let (mut next, mut failed) = (e.index_lo, 0u64);
    for batch in reader {
        let batch = batch.map_err(|err| format!("unreadable Parquet: {err}"))?;
        let idx = batch
            .column_by_name("index")
            .and_then(|a| a.as_primitive_opt::<UInt64Type>())
            .ok_or("its `index` column is missing or not uint64")?;
        for k in 0..idx.len() {
            let i = idx.is_valid(k).then(|| idx.value(k));
            if i != Some(next) || next >= e.index_hi {
                let found = i.map_or("null".to_string(), |i| i.to_string());
                return Err(format!(
                    "its row {} has index {found}, the manifest names rows {}..{}",
                    next - e.index_lo,
                    e.index_lo,
                    e.index_hi
                ));
            }
            next += 1;
        }
        let status = batch
            .column_by_name("status")
            .and_then(|a| a.as_string_opt::<i32>())
            .ok_or("its `status` column is missing or not text")?;
        failed += status.iter().filter(|s| *s != Some("ok")).count() as u64;
    }
    if next != e.index_hi {
        return Err(format!(
            "it holds rows {}..{next}, the manifest names rows {}..{}",
            e.index_lo, e.index_lo, e.index_hi
        ));
    }
    if failed != e.failed {
        return Err(format!("it holds {failed} failed rows, the manifest says {}", e.failed));
    }
    Ok(())
}

/// Merges the cluster shard folders `inputs` into one dataset at `out`.
pub fn merge(inputs: &[PathBuf], out: &Path) -> Result<MergeSummary, Error> {
    let input = Error::Input;
    let fail = Error::Failure;
    let (t0, started) = (std::time::Instant::now(), crate::build_info::now_rfc3339());
    if inputs.is_empty() {
        return Err(input("merge: give at least one shard folder".into()));
    }
    check_out(out, inputs).map_err(input)?;
    let (folders, c) = check_inputs(inputs).map_err(input)?;
    let first = &folders[0];

    // Assemble next to --out (same filesystem, so the final rename is atomic).
    let name = out.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_else(|| "dataset".into());
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent)
        .map_err(|e| input(format!("--out {}: cannot create the parent folder: {e}", out.display())))?;
    remove_dead_merges(&parent, &name);
    let pid = std::process::id();
    let tmp_path = parent.join(format!(".{name}.merge-{pid}"));
    if std::fs::symlink_metadata(&tmp_path).is_ok() {
        // Left by a merge of an earlier process with this pid, or someone else's.
        if !own_assembly(&tmp_path, pid) {
            return Err(input(format!(
                "--out {}: {} exists and is not a merge's assembly folder; remove or rename it",
                out.display(),
                tmp_path.display()
            )));
        }
        let _ = std::fs::remove_dir_all(&tmp_path);
    }
    // create_dir (not _all) fails on anything that appeared meanwhile, a link included.
    std::fs::create_dir(&tmp_path)
        .map_err(|e| input(format!("--out {}: the parent folder is not writable: {e}", out.display())))?;
    let tmp = TempDir { path: tmp_path, keep: false };
    let marker = serde_json::json!({ "pid": pid, "host": crate::build_info::host_name() }).to_string();
    std::fs::write(tmp.path.join(MARKER), marker)
        .and_then(|_| std::fs::create_dir(tmp.path.join("shards")))
        .map_err(|e| input(format!("--out {}: the parent folder is not writable: {e}", out.display())))?;

    let mut entries: Vec<ShardEntry> = Vec::new();
    let mut problems = Vec::new();
    let (mut linked, mut copied) = (0u64, 0u64);
    for f in &folders {
        for e in &f.manifest.shards {
            let src = f.dir.join(&e.file);
            let dst = tmp.path.join(&e.file);
            match link_or_copy(&src, &dst) {
                Err(Transfer::Write(err)) => return Err(fail(err)),
                Err(Transfer::Read(err)) => problems.push(format!("{}: {err}", f.dir.display())),
                Ok((h, l)) => {
                    if l {
                        linked += 1;
                    } else {
                        copied += 1;
                    }
                    if h == e.sha256
                        && let Err(why) = own_rows(&c, &dst, e)
                    {
                        problems.push(format!(
                            "{}: {}: {why} (a file swapped in with its checksum fixed; `morphgen generate CAMPAIGN --out {} --shard {} --resume` recomputes it)",
                            f.dir.display(),
                            e.file,
                            f.dir.display(),
                            label_text(f.label)
                        ));
                    }
                    if h != e.sha256 {
                        problems.push(format!(
                            "{}: checksum mismatch: {} has SHA-256 {h}, the manifest says {} (the file changed or is corrupt; `morphgen generate CAMPAIGN --out {} --shard {} --resume` recomputes it)",
                            f.dir.display(),
                            e.file,
                            e.sha256,
                            f.dir.display(),
                            label_text(f.label)
                        ));
                    }
                    entries.push(e.clone());
                }
            }
        }
    }
    if !problems.is_empty() {
        return Err(input(format!(
            "merge refused ({} problem(s)); nothing was written:\n  {}",
            problems.len(),
            problems.join("\n  ")
        )));
    }
    entries.sort_by_key(|e| e.index_lo);
    let synced = |d: &Path| crate::atomic::sync_dir(d).map_err(|e| fail(format!("cannot fsync {}: {e}", d.display())));
    synced(&tmp.path.join("shards"))?;

    crate::atomic::write_atomic(&tmp.path.join("campaign.toml"), c.text.as_bytes()).map_err(fail)?;
    let files: Vec<PathBuf> = entries.iter().map(|e| tmp.path.join(&e.file)).collect();
    let st = stats::compute(&files).map_err(fail)?;
    let text = serde_json::to_string_pretty(&st).map_err(|e| fail(e.to_string()))?;
    crate::atomic::write_atomic(&tmp.path.join("stats.json"), text.as_bytes()).map_err(fail)?;
    let pictures = generate::draw_pictures(&tmp.path, &c, &files);
    let card = super::publish::card(&c, &st, None, &pictures, &generate::builds_of(entries.iter()));
    super::publish::write_card(&tmp.path, &c, &card, &entries, None).map_err(fail)?;
    let m = &first.manifest;
    let manifest = Manifest {
        morphgen_version: m.morphgen_version.clone(),
        schema_version: m.schema_version.clone(),
        scene: m.scene.clone(),
        campaign_sha256: m.campaign_sha256.clone(),
        samples: m.samples,
        shard_rows: m.shard_rows,
        n_shards: m.n_shards,
        cluster_shard: None,
        shards: entries.clone(),
        complete: true,
        summaries_sha256: Some(manifest::SummariesSha256::of(&tmp.path).map_err(fail)?),
        extension: None,
    };
    let text = serde_json::to_string_pretty(&manifest).map_err(|e| fail(e.to_string()))?;
    crate::atomic::write_atomic(&tmp.path.join("manifest.json"), text.as_bytes()).map_err(fail)?;
    let rows: u64 = entries.iter().map(|e| e.rows).sum();
    let wall_s = t0.elapsed().as_secs_f64();
    let line = super::history::Entry {
        command: "merge".into(),
        started: started.clone(),
        finished: crate::build_info::now_rfc3339(),
        rows_added: rows,
        rows_total: rows,
        failures_by_class: st.failures_by_class.clone(),
        wall_s,
        rows_per_s: rows as f64 / wall_s.max(1e-9),
        threads: 1,
        host: crate::build_info::host_name(),
        build: crate::build_info::Build::this(),
        cluster_shard: None,
    };
    // The runs that computed these rows, from each task's own history, oldest first, then
    // this merge: the merged folder's history says what each task added, how fast.
    let mut runs = Vec::new();
    for f in &folders {
        let (lines, warnings) = super::history::read(&f.dir).map_err(input)?;
        for w in warnings {
            eprintln!("warning: {w}");
        }
        let label = (f.label.1 > 1).then(|| label_text(f.label));
        runs.extend(lines.into_iter().map(|mut e| {
            if e.cluster_shard.is_none() {
                e.cluster_shard = label.clone();
            }
            e
        }));
    }
    runs.sort_by(|a, b| a.started.cmp(&b.started));
    runs.push(line);
    super::history::append_all(&tmp.path, &runs).map_err(fail)?;
    // Not part of the dataset. Killed from here to the rename, the folder stays (unmarked,
    // so never removed by another merge): the safe side.
    std::fs::remove_file(tmp.path.join(MARKER)).map_err(|e| fail(format!("cannot remove the merge marker: {e}")))?;
    synced(&tmp.path)?;

    // Publish. rename(2) replaces an empty folder atomically; a folder that gained files
    // meanwhile makes it fail and is left alone.
    if let Err(e) = std::fs::rename(&tmp.path, out) {
        return Err(fail(format!("cannot publish {} as {}: {e}", tmp.path.display(), out.display())));
    }
    let mut tmp = tmp;
    tmp.keep = true;
    synced(&parent)?;
    Ok(MergeSummary {
        folders: folders.len() as u64,
        tasks: first.label.1,
        shard_files: entries.len() as u64,
        rows: entries.iter().map(|e| e.rows).sum(),
        failed: entries.iter().map(|e| e.failed).sum(),
        linked,
        copied,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_parse_and_reject() {
        assert_eq!(parse_label(None), Ok((0, 1)));
        assert_eq!(parse_label(Some("2/6")), Ok((2, 6)));
        for bad in ["6/6", "1", "a/3", "1/0", "-1/3"] {
            let e = parse_label(Some(bad)).unwrap_err();
            assert!(e.contains(bad), "{e}");
        }
    }

    #[test]
    fn resolved_handles_missing_tails_and_dotdot() {
        let base = std::env::temp_dir().join(format!("morphgen-merge-unit-{}", std::process::id()));
        std::fs::create_dir_all(base.join("a")).unwrap();
        let r = resolved(&base.join("a/../a/new/deeper"));
        assert_eq!(r, base.canonicalize().unwrap().join("a/new/deeper"));
        assert!(r.starts_with(resolved(&base.join("a"))));
        let _ = std::fs::remove_dir_all(&base);
    }
}
