//! `morphgen generate`: fan-out over samples (rayon, each sample single-threaded),
//! shards written atomically, a manifest updated after every shard, `--resume` after a
//! crash, `--shard I/N` for cluster runs, then statistics and the dataset card.

use super::campaign::Campaign;
use super::{row, stats, writer};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

#[derive(Clone, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct ShardEntry {
    pub file: String,
    pub rows: u64,
    pub index_lo: u64,
    /// Exclusive.
    pub index_hi: u64,
    pub sha256: String,
    pub failed: u64,
}

#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Manifest {
    pub morphgen_version: String,
    pub schema_version: String,
    pub scene: String,
    pub campaign_sha256: String,
    pub samples: u64,
    pub shard_rows: u64,
    pub n_shards: u64,
    /// "I/N" for a cluster shard, absent for a whole run.
    pub cluster_shard: Option<String>,
    pub shards: Vec<ShardEntry>,
    pub complete: bool,
}

/// Bad input (exit 2) or a failure while running (exit 1).
#[derive(Debug)]
pub enum GenError {
    Input(String),
    Failure(String),
}

pub struct Options {
    pub threads: usize,
    /// (I, N): this process computes shard files k with k mod N = I.
    pub shard: (u64, u64),
    pub resume: bool,
    pub force: bool,
    pub progress: bool,
}

pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

pub fn file_sha256(path: &Path) -> std::io::Result<String> {
    let mut f = std::fs::File::open(path)?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

pub fn shard_file(k: u64) -> String {
    format!("shards/part-{k:05}.parquet")
}

pub fn read_manifest(dir: &Path) -> Result<Option<Manifest>, String> {
    let p = dir.join("manifest.json");
    if !p.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&p).map_err(|e| format!("cannot read {}: {e}", p.display()))?;
    serde_json::from_str(&text).map(Some).map_err(|e| format!("{} is not a morphgen manifest: {e}", p.display()))
}

/// Writes a file atomically (temp name, fsync, rename, fsync folder).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let tmp = path.with_extension("tmp");
    let r = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        std::io::Write::write_all(&mut f, bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    r.map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    writer::sync_dir(path.parent().unwrap_or(Path::new(".")));
    Ok(())
}

/// Checks the output folder and returns the shards already done (resume).
fn prepare(c: &Campaign, dir: &Path, opts: &Options, campaign_sha: &str) -> Result<Vec<ShardEntry>, GenError> {
    let input = GenError::Input;
    if dir.exists() && !dir.is_dir() {
        return Err(input(format!("--out {}: exists and is not a folder", dir.display())));
    }
    let manifest = read_manifest(dir).map_err(GenError::Input)?;
    let nonempty = dir.exists() && std::fs::read_dir(dir).map(|mut d| d.next().is_some()).unwrap_or(false);
    let mut done = Vec::new();
    match (&manifest, opts.resume, opts.force) {
        (Some(m), true, _) => {
            if m.campaign_sha256 != campaign_sha {
                return Err(input(format!(
                    "--resume: {} holds a dataset of a different campaign (sha256 {}…); use another --out, or --force to replace it",
                    dir.display(),
                    &m.campaign_sha256[..12]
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
                if file_sha256(&p).is_ok_and(|h| h == s.sha256) {
                    done.push(s.clone());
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
            for f in ["manifest.json", "stats.json", "README.md", "campaign.toml"] {
                let _ = std::fs::remove_file(dir.join(f));
            }
        }
        _ => {}
    }
    std::fs::create_dir_all(dir.join("shards"))
        .map_err(|e| input(format!("--out {}: the folder is not writable: {e}", dir.display())))?;
    let probe = dir.join(".write-probe");
    std::fs::write(&probe, b"")
        .map_err(|e| input(format!("--out {}: the folder is not writable: {e}", dir.display())))?;
    let _ = std::fs::remove_file(&probe);
    // Leftovers of a killed run.
    if let Ok(rd) = std::fs::read_dir(dir.join("shards")) {
        for e in rd.flatten() {
            if e.file_name().to_string_lossy().ends_with(".tmp") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    Ok(done)
}

/// True when `dir` holds only what a generation of campaign `c` writes before its first
/// manifest: campaign.toml (same text), an empty or temp-only shards/ folder.
fn only_own_leftovers(dir: &Path, c: &Campaign) -> bool {
    let Ok(rd) = std::fs::read_dir(dir) else { return false };
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let ok = match name.as_str() {
            "campaign.toml" => std::fs::read_to_string(e.path()).is_ok_and(|t| t == c.text),
            "campaign.tmp" | "manifest.tmp" => true,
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
        (self.shard.1 > 1).then(|| format!("{}/{}", self.shard.0, self.shard.1))
    }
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
}

pub fn generate(c: &Campaign, dir: &Path, opts: &Options) -> Result<Summary, GenError> {
    let t0 = std::time::Instant::now();
    let campaign_sha = sha256_hex(c.text.as_bytes());
    let done = prepare(c, dir, opts, &campaign_sha)?;
    write_atomic(&dir.join("campaign.toml"), c.text.as_bytes()).map_err(GenError::Failure)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads)
        .build()
        .map_err(|e| GenError::Failure(format!("thread pool: {e}")))?;
    let mine: Vec<u64> = (0..c.n_shards()).filter(|k| k % opts.shard.1 == opts.shard.0).collect();
    let mut entries: BTreeMap<u64, ShardEntry> = BTreeMap::new();
    for s in done {
        entries.insert(s.index_lo / c.shard_rows, s);
    }
    let total_rows: u64 = mine.iter().map(|k| (c.samples - k * c.shard_rows).min(c.shard_rows)).sum();
    let reused_rows: u64 = entries.values().map(|e| e.rows).sum();
    let pb = if opts.progress { ProgressBar::new(total_rows) } else { ProgressBar::hidden() };
    pb.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} samples  {per_sec}  eta {eta}  {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    pb.set_position(reused_rows);
    let mut failed: u64 = entries.values().map(|e| e.failed).sum();
    pb.set_message(format!("failed {failed}"));
    let (mut written, mut computed, mut write_s) = (0u64, 0u64, 0.0f64);
    let write_manifest = |entries: &BTreeMap<u64, ShardEntry>, complete: bool| -> Result<(), GenError> {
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
        };
        let text = serde_json::to_string_pretty(&m).map_err(|e| GenError::Failure(e.to_string()))?;
        write_atomic(&dir.join("manifest.json"), text.as_bytes()).map_err(GenError::Failure)
    };
    write_manifest(&entries, false)?;
    for &k in &mine {
        if entries.contains_key(&k) {
            continue;
        }
        let (lo, hi) = (k * c.shard_rows, ((k + 1) * c.shard_rows).min(c.samples));
        let rows: Vec<row::Row> = pool.install(|| {
            (lo..hi)
                .into_par_iter()
                .map(|i| {
                    let r = row::compute(c, i);
                    pb.inc(1);
                    r
                })
                .collect()
        });
        let nf = rows.iter().filter(|r| r.status != "ok").count() as u64;
        failed += nf;
        pb.set_message(format!("failed {failed}"));
        let tw = std::time::Instant::now();
        let rel = shard_file(k);
        let path = dir.join(&rel);
        writer::write_shard(c, &path, &rows).map_err(GenError::Failure)?;
        let sha = file_sha256(&path).map_err(|e| GenError::Failure(format!("{}: {e}", path.display())))?;
        entries.insert(k, ShardEntry { file: rel, rows: hi - lo, index_lo: lo, index_hi: hi, sha256: sha, failed: nf });
        write_manifest(&entries, false)?;
        write_s += tw.elapsed().as_secs_f64();
        written += hi - lo;
        computed += 1;
    }
    pb.finish_and_clear();
    let tw = std::time::Instant::now();
    let files: Vec<PathBuf> = entries.values().map(|e| dir.join(&e.file)).collect();
    let st = stats::compute(&files).map_err(GenError::Failure)?;
    let text = serde_json::to_string_pretty(&st).map_err(|e| GenError::Failure(e.to_string()))?;
    write_atomic(&dir.join("stats.json"), text.as_bytes()).map_err(GenError::Failure)?;
    let card = stats::card(c, &st, opts.shard_label().as_deref());
    write_atomic(&dir.join("README.md"), card.as_bytes()).map_err(GenError::Failure)?;
    write_manifest(&entries, true)?;
    write_s += tw.elapsed().as_secs_f64();
    Ok(Summary {
        rows_written: written,
        rows_total: total_rows,
        failed,
        shards_computed: computed,
        shards_reused: entries.len() as u64 - computed,
        wall_s: t0.elapsed().as_secs_f64(),
        write_s,
    })
}
