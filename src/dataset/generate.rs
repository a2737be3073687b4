//! `morphgen generate`: fan-out over samples (rayon, each sample single-threaded),
//! shards written atomically, a manifest updated after every shard, `--resume` after a
//! crash, `--shard I/N` for cluster runs, then statistics and the dataset card.

use super::campaign::Campaign;
use super::manifest::{
    Extension, Manifest, ShardEntry, SummariesSha256, campaign_identity, file_sha256, read_manifest, sha256_hex,
    shard_facts, shard_file,
};
use super::{pictures, row, stats, writer};
use crate::atomic::write_atomic;
use crate::build_info::{self, Provenance};
use crate::error::Error;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

/// Task I of N of a cluster run ("I/N"): it computes the shard files k with k mod N = I.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    /// The whole run (task 0 of 1).
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// Reads "I/N" with 0 ≤ I < N.
    pub fn parse(s: &str) -> Option<Shard> {
        let (i, n) = s.split_once('/')?;
        let (index, count) = (i.trim().parse::<u64>().ok()?, n.trim().parse::<u64>().ok()?);
        (count >= 1 && index < count).then_some(Shard { index, count })
    }

    /// "I/N", or `None` for the whole run (what a manifest's `cluster_shard` holds).
    pub fn label(&self) -> Option<String> {
        (self.count > 1).then(|| format!("{}/{}", self.index, self.count))
    }

    /// Whether shard file `k` belongs to this task.
    pub fn owns(&self, k: u64) -> bool {
        k % self.count == self.index
    }
}

pub struct Options {
    pub threads: usize,
    /// Grow the dataset in --out to this many samples (`--extend-to`).
    pub extend_to: Option<u64>,
    pub shard: Shard,
    pub resume: bool,
    pub force: bool,
    pub progress: bool,
}

/// The file in a dataset folder that names the process writing it (pid, host, start).
pub const WRITER_FILE: &str = ".morphgen-writer";

/// An exclusive advisory lock (flock) on the dataset folder, held while a process writes
/// it; the kernel releases it on any exit, a kill included.
pub struct OutLock {
    _dir: std::fs::File,
}

/// Creates `dir` if needed and locks it, or says who holds it.
pub fn lock_out(dir: &Path) -> Result<OutLock, Error> {
    let input = Error::Input;
    if dir.exists() && !dir.is_dir() {
        return Err(input(format!("--out {}: exists and is not a folder", dir.display())));
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| input(format!("--out {}: the folder is not writable: {e}", dir.display())))?;
    let f = std::fs::File::open(dir).map_err(|e| input(format!("--out {}: cannot open: {e}", dir.display())))?;
    match f.try_lock() {
        Ok(()) => Ok(OutLock { _dir: f }),
        Err(std::fs::TryLockError::WouldBlock) => {
            // Never through a link: what it points to is not ours to read out.
            let who = crate::atomic::open_nofollow(std::fs::OpenOptions::new().read(true), &dir.join(WRITER_FILE))
                .and_then(|mut f| {
                    let mut t = String::new();
                    f.read_to_string(&mut t).map(|_| t)
                })
                .ok()
                .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
                .map(|v| format!("pid {} on host {}", v["pid"], v["host"].as_str().unwrap_or("?")))
                .unwrap_or_else(|| "a process that has not yet named itself".into());
            Err(input(format!(
                "--out {}: another morphgen is writing this folder ({who}); wait for it to finish, or use another --out",
                dir.display()
            )))
        }
        Err(std::fs::TryLockError::Error(e)) => {
            Err(Error::Failure(format!("--out {}: cannot lock the folder: {e}", dir.display())))
        }
    }
}

/// Records this process as the folder's writer (after the folder was found to be ours).
fn name_writer(dir: &Path) -> Result<(), Error> {
    let who = serde_json::json!({
        "pid": std::process::id(),
        "host": build_info::host_name(),
        "started_unix_s": std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs()),
    });
    write_atomic(&dir.join(WRITER_FILE), who.to_string().as_bytes()).map_err(Error::Failure)
}

/// Checks the output folder and returns the shards already done (resume).
/// Runs after [`lock_out`], which created `dir` (or found it a folder).
fn prepare(c: &Campaign, dir: &Path, opts: &Options, campaign_sha: &str) -> Result<Vec<ShardEntry>, Error> {
    let resume = opts.resume || opts.extend_to.is_some();
    let input = Error::Input;
    let manifest = read_manifest(dir).map_err(Error::Input)?;
    let nonempty = dir.exists()
        && std::fs::read_dir(dir).map(|d| d.flatten().any(|e| e.file_name() != WRITER_FILE)).unwrap_or(false);
    let mut done = Vec::new();
    match (&manifest, resume, opts.force) {
        (Some(m), true, _) => {
            if m.campaign_sha256 != campaign_sha {
                return Err(input(format!(
                    "--resume: {} holds a dataset of a different campaign (sha256 {}…); use another --out, or --force to replace it",
                    dir.display(),
                    &m.campaign_sha256[..12]
                )));
            }
            if m.schema_version != writer::SCHEMA_VERSION {
                return Err(input(format!(
                    "--resume: {} holds shards of layout version {}, this build writes version {}; use another --out, or --force to replace it",
                    dir.display(),
                    m.schema_version,
                    writer::SCHEMA_VERSION
                )));
            }
            let want = opts.shard_label();
            if m.cluster_shard != want {
                return Err(input(format!(
                    "--resume: {} was generated with --shard {}, not {}",
                    dir.display(),
                    m.cluster_shard.as_deref().unwrap_or("(none)"),
                    want.as_deref().unwrap_or("(none)")
                )));
            }
            for s in &m.shards {
                let p = dir.join(&s.file);
                // Reused only when the bytes match the checksum, the file's columns and
                // campaign metadata are this campaign's, and its own rows, index range and
                // failures match the entry; otherwise recomputed, said so.
                let verdict = match file_sha256(&p) {
                    Err(e) => Err(format!("cannot read it ({e})")),
                    Ok(h) if h != s.sha256 => Err("its bytes do not match the manifest's SHA-256".to_string()),
                    Ok(_) => match writer::check_reusable(c, &p).and_then(|()| shard_facts(&p)) {
                        Err(e) => Err(e),
                        Ok(f) if f != (s.rows, s.index_lo, s.index_hi, s.failed) => Err(format!(
                            "it holds rows {} indices {}..{} failed {}, the manifest says {} {}..{} {}",
                            f.0, f.1, f.2, f.3, s.rows, s.index_lo, s.index_hi, s.failed
                        )),
                        Ok(_) => Ok(()),
                    },
                };
                match verdict {
                    Ok(()) => done.push(s.clone()),
                    Err(why) => eprintln!("--resume: {}: {why}; recomputing it", s.file),
                }
            }
        }
        (Some(m), false, false) => {
            let what =
                if m.campaign_sha256 == campaign_sha { "this campaign" } else { "a dataset of a different campaign" };
            return Err(input(format!(
                "--out {}: the folder already holds {what}; use --resume to continue it or --force to replace it",
                dir.display()
            )));
        }
        (None, true, false) if nonempty && only_own_leftovers(dir, c) => {
            // Killed after creating the folder but before the first manifest: nothing
            // but this campaign's own first files is there, so resuming is safe.
        }
        (None, _, false) if nonempty => {
            return Err(input(format!(
                "--out {}: the folder is not empty and holds no morphgen dataset; choose an empty or new folder",
                dir.display()
            )));
        }
        (Some(m), false, true) => {
            // Replace our own dataset: remove only the files the manifest names.
            for s in &m.shards {
                let _ = std::fs::remove_file(dir.join(&s.file));
            }
            for f in [
                "manifest.json",
                "stats.json",
                "README.md",
                super::manifest::CROISSANT,
                "campaign.toml",
                super::history::FILE,
                super::history::PICTURE,
                KEPT_FILE,
            ] {
                let _ = std::fs::remove_file(dir.join(f));
            }
        }
        _ => {}
    }
    std::fs::create_dir_all(dir.join("shards"))
        .map_err(|e| input(format!("--out {}: the folder is not writable: {e}", dir.display())))?;
    let probe = dir.join(".write-probe");
    // Never through a link: opening one would truncate the file it points to.
    crate::atomic::open_nofollow(std::fs::OpenOptions::new().write(true).create(true).truncate(true), &probe)
        .map_err(|e| input(format!("--out {}: the folder is not writable: {e}", dir.display())))?;
    let _ = std::fs::remove_file(&probe);
    // Leftovers of a killed run or a full disk: the temporary names of write_atomic and
    // write_shard (only ours: nothing else in the folder is touched).
    if let Ok(rd) = std::fs::read_dir(dir.join("shards")) {
        for e in rd.flatten() {
            if e.file_name().to_string_lossy().ends_with(".tmp") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    for f in OWN_TEMPS {
        let _ = std::fs::remove_file(dir.join(f));
    }
    Ok(done)
}

/// The temporary files `write_atomic` leaves in a dataset folder when killed mid-write.
const OWN_TEMPS: [&str; 7] = [
    "manifest.tmp",
    "stats.tmp",
    "README.tmp",
    "croissant.tmp",
    "campaign.tmp",
    ".morphgen-writer.tmp",
    ".extension-kept.parquet.tmp",
];

/// True when `dir` holds only what a generation of campaign `c` writes before its first
/// manifest: campaign.toml (same text), an empty or temp-only shards/ folder.
fn only_own_leftovers(dir: &Path, c: &Campaign) -> bool {
    let Ok(rd) = std::fs::read_dir(dir) else { return false };
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let ok = match name.as_str() {
            "campaign.toml" => std::fs::read_to_string(e.path()).is_ok_and(|t| t == c.text),
            n if OWN_TEMPS.contains(&n) || n == WRITER_FILE => true,
            "shards" => std::fs::read_dir(e.path())
                .map(|d| d.flatten().all(|f| f.file_name().to_string_lossy().ends_with(".tmp")))
                .unwrap_or(false),
            _ => false,
        };
        if !ok {
            return false;
        }
    }
    true
}

impl Options {
    fn shard_label(&self) -> Option<String> {
        self.shard.label()
    }
}

/// The dataset's pictures; a picture that cannot be drawn is a warning, never a failed
/// dataset (the rows are what matters).
pub fn draw_pictures(dir: &Path, c: &Campaign, files: &[PathBuf]) -> Vec<pictures::Picture> {
    match pictures::draw(dir, c, files) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("warning: dataset pictures not drawn: {e}");
            Vec::new()
        }
    }
}

/// Who computed the rows of the reused shards `reused` that no history line accounts for:
/// the shards that started after the last line's run ended (`after`), by their provenance;
/// `now` and this build when none says.
fn unlogged_by(
    entries: &BTreeMap<u64, ShardEntry>,
    reused: &[u64],
    after: Option<&str>,
    now: &str,
) -> super::history::Computed {
    let provs: Vec<&Provenance> = reused
        .iter()
        .filter_map(|k| entries.get(k)?.provenance.as_ref())
        .filter(|p| after.is_none_or(|a| p.started.as_str() > a))
        .collect();
    let started = provs.iter().map(|p| p.started.as_str()).min().unwrap_or(now).to_string();
    let finished = provs.iter().map(|p| p.finished.as_str()).max().unwrap_or(now).to_string();
    match provs.first() {
        Some(p) => super::history::Computed {
            started,
            finished,
            threads: p.threads,
            host: p.host.clone(),
            build: p.build.clone(),
        },
        None => super::history::Computed {
            started,
            finished,
            threads: 0,
            host: "unknown".into(),
            build: build_info::Build::this(),
        },
    }
}

/// The builds that wrote these shards with their shard counts (`None`: shards of a build
/// that did not record its provenance), for the card.
pub fn builds_of<'a>(entries: impl Iterator<Item = &'a ShardEntry>) -> Vec<(Option<build_info::Build>, u64)> {
    let mut n: BTreeMap<Option<build_info::Build>, u64> = BTreeMap::new();
    for e in entries {
        *n.entry(e.provenance.as_ref().map(|p| p.build.clone())).or_insert(0) += 1;
    }
    n.into_iter().collect()
}

/// Summary of a generation.
#[derive(Debug, serde::Serialize)]
pub struct Summary {
    pub rows_written: u64,
    pub rows_total: u64,
    pub failed: u64,
    pub shards_computed: u64,
    pub shards_reused: u64,
    pub wall_s: f64,
    pub write_s: f64,
    /// (index, wall time in s) of the slowest sample computed by this run.
    pub slowest: Option<(u64, f64)>,
}

/// Running failure counts by reason class, for the progress bar.
#[derive(Default)]
struct FailureTally {
    /// Failures in shards reused by `--resume` (their reasons are not read).
    reused: u64,
    by_class: BTreeMap<String, u64>,
}

impl FailureTally {
    fn any(&self) -> bool {
        self.reused > 0 || !self.by_class.is_empty()
    }

    fn add(&mut self, class: String) {
        *self.by_class.entry(class).or_insert(0) += 1;
    }

    /// "failed 5 (2.5 %): 3 newton did not converge at step #…; 2 invalid sample: …".
    fn message(&self, done: u64) -> String {
        const SHOWN: usize = 3;
        let total = self.reused + self.by_class.values().sum::<u64>();
        let mut ranked: Vec<(&String, &u64)> = self.by_class.iter().collect();
        ranked.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
        let mut parts: Vec<String> = ranked
            .iter()
            .take(SHOWN)
            .map(|(class, n)| {
                let short: String = if class.chars().count() > 40 {
                    class.chars().take(39).chain(['…']).collect()
                } else {
                    class.to_string()
                };
                format!("{n} {short}")
            })
            .collect();
        if ranked.len() > SHOWN {
            parts.push(format!("{} other reasons", ranked.len() - SHOWN));
        }
        if self.reused > 0 {
            parts.push(format!("{} in reused shards", self.reused));
        }
        format!("failed {total} ({:.1} %): {}", 100.0 * total as f64 / done.max(1) as f64, parts.join("; "))
    }
}

/// The campaign text with `[campaign] samples` set to `n` (its line replaced), checked by
/// parsing it back.
pub fn with_samples(text: &str, n: u64) -> Result<String, String> {
    let mut section = String::new();
    let mut found = false;
    let mut out = String::with_capacity(text.len() + 8);
    for line in text.split_inclusive('\n') {
        let t = line.trim();
        if t.starts_with('[') {
            section = t.trim_matches(|ch| ch == '[' || ch == ']').trim().to_string();
        }
        let is_samples =
            section == "campaign" && t.strip_prefix("samples").is_some_and(|rest| rest.trim_start().starts_with('='));
        if is_samples && !found {
            found = true;
            out.push_str(&format!("samples = {n}{}", if line.ends_with('\n') { "\n" } else { "" }));
        } else {
            out.push_str(line);
        }
    }
    if !found {
        return Err("no `samples = …` line in [campaign] to set".into());
    }
    let c = Campaign::parse(&out)?;
    if c.samples != n || campaign_identity(&out)? != campaign_identity(text)? {
        return Err(format!("setting samples = {n} changed more than the sample count"));
    }
    Ok(out)
}

/// What a run writes when it is not the campaign as given: an extension (the campaign at
/// its new sample count) or the `--resume` of one (the folder's own campaign).
struct Plan {
    campaign: Option<Campaign>,
    /// The checksum the folder's manifest must have (the campaign before the extension).
    disk_sha: Option<String>,
    extension: Option<Extension>,
}

/// The folder's campaign.toml, checked against its manifest. An extension killed between
/// its first manifest and its campaign.toml left the campaign as it was before the
/// extension: the grown campaign is then that text, or the one given (`given`), at the
/// manifest's sample count, when its checksum is the manifest's.
fn stored_campaign(dir: &Path, m: &Manifest, given: &str) -> Result<String, Error> {
    let p = dir.join("campaign.toml");
    let text = std::fs::read_to_string(&p).map_err(|e| Error::Input(format!("cannot read {}: {e}", p.display())))?;
    if sha256_hex(text.as_bytes()) != m.campaign_sha256 && m.extension.is_some() {
        for before in [text.as_str(), given] {
            if let Ok(grown) = with_samples(before, m.samples)
                && sha256_hex(grown.as_bytes()) == m.campaign_sha256
            {
                return Ok(grown);
            }
        }
    }
    if sha256_hex(text.as_bytes()) != m.campaign_sha256 {
        return Err(Error::Input(format!(
            "{}: does not match the manifest's campaign_sha256 (edited); nothing was changed",
            p.display()
        )));
    }
    Ok(text)
}

fn plan(c: &Campaign, dir: &Path, opts: &Options) -> Result<Plan, Error> {
    let input = Error::Input;
    let none = Plan { campaign: None, disk_sha: None, extension: None };
    let identity = |t: &str| campaign_identity(t).map_err(|e| input(format!("campaign: {e}")));
    if let Some(n) = opts.extend_to {
        use super::design::Design;
        if matches!(c.design, Design::Lhs | Design::Table) {
            let why = if c.design == Design::Lhs {
                "its strata depend on the sample count, so the first rows would change"
            } else {
                "its rows are the table's"
            };
            return Err(input(format!(
                "--extend-to: design \"{}\" cannot grow in place ({why}); allowed designs: iid, sobol",
                if c.design == Design::Lhs { "lhs" } else { "table" }
            )));
        }
        let m = read_manifest(dir).map_err(Error::Input)?.ok_or_else(|| {
            input(format!("--extend-to: {} holds no dataset; generate it first (without --extend-to)", dir.display()))
        })?;
        // A cluster task grows its own folder: the shard files k ≡ I (mod N) of the larger
        // campaign, the partial last shard included when it is this task's; `merge` then
        // joins the grown folders as it joined the first ones.
        let want = opts.shard_label();
        if m.cluster_shard != want {
            let name = |l: &Option<String>| {
                l.as_deref().map_or("no --shard (a whole run)".to_string(), |l| format!("--shard {l}"))
            };
            return Err(input(format!(
                "--extend-to: {} was generated with {}, not {}; extend each folder with its own --shard",
                dir.display(),
                name(&m.cluster_shard),
                name(&want)
            )));
        }
        if !m.complete {
            return Err(input(format!(
                "--extend-to: {} is not complete; finish it first with --resume",
                dir.display()
            )));
        }
        // The campaign file the folder was made with, or one that differs from the folder's
        // campaign.toml in `samples` only. (A kill between the writes of campaign.toml and
        // of the manifest leaves campaign.toml ahead of the manifest; the first test covers it.)
        let same = m.campaign_sha256 == sha256_hex(c.text.as_bytes())
            || identity(&stored_campaign(dir, &m, &c.text)?)? == identity(&c.text)?;
        if !same {
            return Err(input(format!(
                "--extend-to: {} holds a dataset of a different campaign (more than `samples` differs); use another --out",
                dir.display()
            )));
        }
        // The most samples a campaign may ask for (Campaign::parse; below Sobol's 2^32).
        let max = super::campaign::MAX_SAMPLES as u64;
        if n <= m.samples || n > max {
            return Err(input(format!(
                "--extend-to: value {n} is out of range; allowed {} to {max} (the dataset has {} samples)",
                m.samples + 1,
                m.samples
            )));
        }
        let text = with_samples(&c.text, n).map_err(|e| input(format!("--extend-to: campaign: {e}")))?;
        let grown = Campaign::parse(&text).map_err(|e| input(format!("--extend-to: campaign: {e}")))?;
        let kept = (m.samples % m.shard_rows != 0)
            .then(|| m.shards.iter().find(|e| e.index_hi == m.samples).cloned())
            .flatten();
        let extension = Extension { from_samples: m.samples, kept };
        return Ok(Plan { campaign: Some(grown), disk_sha: Some(m.campaign_sha256), extension: Some(extension) });
    }
    if opts.resume
        && let Ok(Some(m)) = read_manifest(dir)
        && m.campaign_sha256 != sha256_hex(c.text.as_bytes())
    {
        // A grown folder (or one growing, killed), resumed with the campaign file as it was
        // before: the folder's campaign.toml, the same campaign at its new sample count, is
        // what is finished.
        let stored = stored_campaign(dir, &m, &c.text)?;
        if identity(&stored)? == identity(&c.text)? {
            if c.samples > m.samples {
                return Err(input(format!(
                    "--resume: the campaign has {} samples, {} holds {}; grow it with --extend-to {}",
                    c.samples,
                    dir.display(),
                    m.samples,
                    c.samples
                )));
            }
            let grown =
                Campaign::parse(&stored).map_err(|e| input(format!("{}: {e}", dir.join("campaign.toml").display())))?;
            if let Some(x) = &m.extension {
                eprintln!(
                    "--resume: finishing the extension of {} from {} to {} samples",
                    dir.display(),
                    x.from_samples,
                    m.samples
                );
            }
            return Ok(Plan { campaign: Some(grown), disk_sha: None, extension: m.extension.clone() });
        }
    }
    Ok(none)
}

/// Where an extension keeps the partial last shard as it was (a hard link, or a copy),
/// since the extended shard replaces the file of that name before the manifest says so.
pub const KEPT_FILE: &str = ".extension-kept.parquet";

fn keep_partial_shard(dir: &Path, e: &ShardEntry) -> Result<(), Error> {
    let (from, to) = (dir.join(&e.file), dir.join(KEPT_FILE));
    let _ = std::fs::remove_file(&to);
    if std::fs::hard_link(&from, &to).is_err() {
        let tmp = dir.join(format!("{KEPT_FILE}.tmp"));
        crate::atomic::replace(&to, &tmp, true, |t| std::fs::copy(&from, t).map(|_| ()))
            .map_err(|err| Error::Failure(format!("cannot copy {} to {}: {err}", from.display(), to.display())))?;
    }
    crate::atomic::sync_dir(dir).map_err(|err| Error::Failure(format!("cannot fsync {}: {err}", dir.display())))
}

/// The rows of the kept partial shard, after checking its bytes and its own facts.
fn read_kept(dir: &Path, e: &ShardEntry) -> Result<Vec<arrow_array::RecordBatch>, String> {
    let p = dir.join(KEPT_FILE);
    match file_sha256(&p) {
        Err(err) => return Err(format!("cannot read it ({err})")),
        Ok(h) if h != e.sha256 => return Err("its bytes do not match the recorded SHA-256".into()),
        Ok(_) => {}
    }
    if shard_facts(&p)? != (e.rows, e.index_lo, e.index_hi, e.failed) {
        return Err("its rows differ from the recorded ones".into());
    }
    let f = std::fs::File::open(&p).map_err(|err| err.to_string())?;
    parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f)
        .and_then(|b| b.build())
        .map_err(|err| format!("unreadable Parquet: {err}"))?
        .map(|b| b.map_err(|err| format!("unreadable Parquet: {err}")))
        .collect()
}

pub fn generate(c_given: &Campaign, dir: &Path, opts: &Options) -> Result<Summary, Error> {
    let t0 = std::time::Instant::now();
    let run_started = build_info::now_rfc3339();
    // An empty folder this run created is removed again when the input is refused.
    let existed = dir.exists();
    let _lock = lock_out(dir)?;
    let refused = |e: Error| {
        if !existed {
            let _ = std::fs::remove_dir(dir);
        }
        e
    };
    super::links::refuse_links(dir).map_err(|e| refused(Error::Input(format!("--out {e}"))))?;
    let Plan { campaign: grown, disk_sha, extension } = plan(c_given, dir, opts).map_err(refused)?;
    let c = grown.as_ref().unwrap_or(c_given);
    let campaign_sha = sha256_hex(c.text.as_bytes());
    let mut done = prepare(c, dir, opts, disk_sha.as_deref().unwrap_or(&campaign_sha)).map_err(refused)?;
    let kept = extension.as_ref().and_then(|x| x.kept.clone());
    if let (Some(k), Some(_)) = (&kept, opts.extend_to) {
        keep_partial_shard(dir, k)?;
    }
    if let Some(k) = &kept {
        // Replaced by the extended shard, whose first rows are these.
        done.retain(|e| e.index_lo != k.index_lo || e.index_hi > k.index_hi);
    }
    name_writer(dir)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads)
        .build()
        .map_err(|e| Error::Failure(format!("thread pool: {e}")))?;
    let mine: Vec<u64> = (0..c.n_shards()).filter(|k| opts.shard.owns(*k)).collect();
    let mut entries: BTreeMap<u64, ShardEntry> = BTreeMap::new();
    for s in done {
        entries.insert(s.index_lo / c.shard_rows, s);
    }
    let total_rows: u64 = mine.iter().map(|k| (c.samples - k * c.shard_rows).min(c.shard_rows)).sum();
    let reused_rows: u64 = entries.values().map(|e| e.rows).sum();
    let reused: Vec<u64> = entries.keys().copied().collect();
    let pb = if opts.progress { ProgressBar::new(total_rows) } else { ProgressBar::hidden() };
    pb.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} samples  {per_sec}  eta {eta}  {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    pb.set_position(reused_rows);
    let mut failed: u64 = entries.values().map(|e| e.failed).sum();
    // Failures of this run by reason class as they happen; reused shards only count.
    let tally = std::sync::Mutex::new(FailureTally { reused: failed, ..FailureTally::default() });
    pb.set_message(format!("failed {failed}"));
    let mut slowest: Option<(u64, f64)> = None;
    let (mut written, mut computed, mut write_s) = (0u64, 0u64, 0.0f64);
    let write_manifest = |entries: &BTreeMap<u64, ShardEntry>, complete: bool| -> Result<(), Error> {
        let m = Manifest {
            morphgen_version: env!("CARGO_PKG_VERSION").into(),
            schema_version: writer::SCHEMA_VERSION.into(),
            scene: c.scene.name().into(),
            campaign_sha256: campaign_sha.clone(),
            samples: c.samples,
            shard_rows: c.shard_rows,
            n_shards: c.n_shards(),
            cluster_shard: opts.shard_label(),
            shards: entries.values().cloned().collect(),
            complete,
            summaries_sha256: if complete { Some(SummariesSha256::of(dir).map_err(Error::Failure)?) } else { None },
            extension: if complete { None } else { extension.clone() },
        };
        let text = serde_json::to_string_pretty(&m).map_err(|e| Error::Failure(e.to_string()))?;
        write_atomic(&dir.join("manifest.json"), text.as_bytes()).map_err(Error::Failure)
    };
    write_manifest(&entries, false)?;
    // After the manifest: until it names this campaign the folder stays the dataset it was
    // (a killed extension leaves no campaign.toml ahead of a complete manifest); a kill
    // between the two is finished by --resume, which derives campaign.toml from the
    // manifest (see `stored_campaign`).
    write_atomic(&dir.join("campaign.toml"), c.text.as_bytes()).map_err(Error::Failure)?;
    let host = build_info::host_name();
    let mut run_failures: BTreeMap<String, u64> = BTreeMap::new();
    for &k in &mine {
        if entries.contains_key(&k) {
            continue;
        }
        let (lo, hi) = (k * c.shard_rows, ((k + 1) * c.shard_rows).min(c.samples));
        let started = build_info::now_rfc3339();
        let mut kept_rows = Vec::new();
        let mut first = lo;
        let mut kept_failed = 0;
        if let Some(kp) = kept.as_ref().filter(|kp| kp.index_lo == lo) {
            match read_kept(dir, kp) {
                Ok(b) => {
                    (kept_rows, first, kept_failed) = (b, kp.index_hi, kp.failed);
                    pb.inc(kp.rows);
                }
                Err(why) => eprintln!("--extend-to: {}: {why}; recomputing its rows", kp.file),
            }
        }
        let rows: Vec<row::Row> = pool.install(|| {
            (first..hi)
                .into_par_iter()
                .map(|i| {
                    let r = row::compute(c, i).row;
                    pb.inc(1);
                    let mut t = tally.lock().unwrap_or_else(|e| e.into_inner());
                    if r.status != "ok" {
                        t.add(r.reason.as_deref().map_or_else(|| "unknown".into(), stats::reason_class));
                    }
                    // Every row moves the failure rate, not only a failed one.
                    if t.any() {
                        pb.set_message(t.message(pb.position()));
                    }
                    r
                })
                .collect()
        });
        for r in rows.iter().filter(|r| r.status != "ok") {
            let class = r.reason_class.map_or("unknown", |c| c.as_str());
            *run_failures.entry(class.to_string()).or_insert(0) += 1;
        }
        let nf = rows.iter().filter(|r| r.status != "ok").count() as u64 + kept_failed;
        failed += nf;
        for r in &rows {
            if slowest.is_none_or(|(_, t)| r.wall_time_s > t) {
                slowest = Some((r.index, r.wall_time_s));
            }
        }
        let tw = std::time::Instant::now();
        let rel = shard_file(k);
        let path = dir.join(&rel);
        let prov = Provenance {
            build: build_info::Build::this(),
            threads: opts.threads as u64,
            host: host.clone(),
            started,
            finished: build_info::now_rfc3339(),
        };
        writer::write_shard(c, &path, &kept_rows, &rows, Some(&prov)).map_err(Error::Failure)?;
        let sha = file_sha256(&path).map_err(|e| Error::Failure(format!("{}: {e}", path.display())))?;
        let provenance = Some(prov);
        entries.insert(
            k,
            ShardEntry { file: rel, rows: hi - lo, index_lo: lo, index_hi: hi, sha256: sha, failed: nf, provenance },
        );
        write_manifest(&entries, false)?;
        write_s += tw.elapsed().as_secs_f64();
        written += hi - first;
        computed += 1;
    }
    pb.finish_and_clear();
    let tw = std::time::Instant::now();
    let files: Vec<PathBuf> = entries.values().map(|e| dir.join(&e.file)).collect();
    let st = stats::compute(&files).map_err(Error::Failure)?;
    let text = serde_json::to_string_pretty(&st).map_err(|e| Error::Failure(e.to_string()))?;
    write_atomic(&dir.join("stats.json"), text.as_bytes()).map_err(Error::Failure)?;
    let pictures = draw_pictures(dir, c, &files);
    let card = super::publish::card(c, &st, opts.shard_label().as_deref(), &pictures, &builds_of(entries.values()));
    let listed: Vec<ShardEntry> = entries.values().cloned().collect();
    super::publish::write_card(dir, c, &card, &listed, opts.shard_label().as_deref()).map_err(Error::Failure)?;
    write_manifest(&entries, true)?;
    write_s += tw.elapsed().as_secs_f64();
    let wall_s = t0.elapsed().as_secs_f64();
    let command = if opts.extend_to.is_some() {
        "extend"
    } else if opts.resume {
        "resume"
    } else {
        "generate"
    };
    let rows_now: u64 = entries.values().map(|e| e.rows).sum();
    // A history that cannot be read is not guessed at: its lines may account for every row.
    let lost = super::history::read(dir).ok().and_then(|(logged, _)| {
        let who = unlogged_by(&entries, &reused, logged.last().map(|e| e.finished.as_str()), &run_started);
        super::history::unlogged(
            &logged,
            rows_now,
            &st.failures_by_class,
            written,
            &run_failures,
            who,
            opts.shard_label(),
        )
    });
    let line = super::history::Entry {
        command: command.into(),
        started: run_started,
        finished: build_info::now_rfc3339(),
        rows_added: written,
        rows_total: rows_now,
        failures_by_class: run_failures,
        wall_s,
        rows_per_s: written as f64 / wall_s.max(1e-9),
        threads: opts.threads as u64,
        host,
        build: build_info::Build::this(),
        cluster_shard: opts.shard_label(),
    };
    // The rows are complete and valid by now; a history that cannot be written is a warning
    // (the next run accounts for these rows). A run that added no rows (a finished task run
    // again) leaves the folder as it was.
    let lines: Vec<_> = lost.into_iter().chain((written > 0).then_some(line)).collect();
    if !lines.is_empty()
        && let Err(e) = super::history::append_all(dir, &lines)
    {
        eprintln!("warning: {e}");
    }
    let _ = std::fs::remove_file(dir.join(KEPT_FILE));
    let _ = std::fs::remove_file(dir.join(WRITER_FILE));
    Ok(Summary {
        rows_written: written,
        rows_total: total_rows,
        failed,
        shards_computed: computed,
        shards_reused: entries.len() as u64 - computed,
        wall_s,
        write_s,
        slowest,
    })
}

#[cfg(test)]
mod tests {
    use super::FailureTally;

    #[test]
    fn progress_names_failures_by_reason_class() {
        let mut t = FailureTally { reused: 2, ..FailureTally::default() };
        for class in [
            "newton: residual # after # iterations",
            "invalid sample: key `x`",
            "newton: residual # after # iterations",
        ] {
            t.add(class.to_string());
        }
        assert_eq!(
            t.message(50),
            "failed 5 (10.0 %): 2 newton: residual # after # iterations; 1 invalid sample: key `x`; 2 in reused shards"
        );
        for class in ["c", "d", "a very long reason class that goes on and on about a step"] {
            t.add(class.to_string());
        }
        let m = t.message(100);
        assert!(m.starts_with("failed 8 (8.0 %): 2 newton"), "{m}");
        assert!(m.contains("; 2 other reasons;"), "only the three largest classes are named: {m}");
        assert!(!m.contains("goes on and on about a step"), "{m}");
    }
}
