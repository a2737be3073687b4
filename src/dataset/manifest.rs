//! What a dataset folder says about itself: the manifest (its shards, their index
//! ranges, row counts and SHA-256, and the checksums of the summaries written after them),
//! the layout it must describe, and the hashing every checksum of the folder goes through.

use crate::build_info::{self, Provenance};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;

/// The Croissant file written next to the card.
pub const CROISSANT: &str = "croissant.json";

#[derive(Clone, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct ShardEntry {
    pub file: String,
    pub rows: u64,
    pub index_lo: u64,
    /// Exclusive.
    pub index_hi: u64,
    pub sha256: String,
    pub failed: u64,
    /// The build, threads, host and time span that computed it; absent in the manifests
    /// of older builds, which are read (and resumed) all the same.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub provenance: Option<Provenance>,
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
    /// SHA-256 of stats.json and README.md, recorded in the complete manifest (written
    /// after them), so `validate` finds an edited or replaced summary.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub summaries_sha256: Option<SummariesSha256>,
    /// Present while `--extend-to` grows the dataset (removed when it is complete): what
    /// `--resume` needs to finish a killed extension.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extension: Option<Extension>,
}

/// A dataset growing from `from_samples` rows to the manifest's `samples`.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct Extension {
    pub from_samples: u64,
    /// The last shard before the extension when it was partial: its file stays as it was
    /// until the extended shard replaces it, and its rows are copied into that shard
    /// unchanged (wall times included), so the first `from_samples` rows stay byte-identical.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kept: Option<ShardEntry>,
}

#[derive(Clone, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct SummariesSha256 {
    pub stats: String,
    pub card: String,
    /// Of croissant.json; absent in the manifests of builds that did not write it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub croissant: Option<String>,
}

impl SummariesSha256 {
    /// The checksums of `dir`'s stats.json, README.md and croissant.json as they are on disk.
    pub fn of(dir: &Path) -> Result<Self, String> {
        let sha = |f: &str| file_sha256(&dir.join(f)).map_err(|e| format!("{}: {e}", dir.join(f).display()));
        Ok(Self { stats: sha("stats.json")?, card: sha("README.md")?, croissant: Some(sha(CROISSANT)?) })
    }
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

/// SHA-256 of a campaign without its `samples`: what stays the same while a dataset grows
/// (`--extend-to` and the `--resume` of an extension compare it; the manifest's
/// `campaign_sha256` stays the checksum of the folder's campaign.toml as written).
pub fn campaign_identity(text: &str) -> Result<String, String> {
    let mut t: toml::Table = text.parse().map_err(|e| format!("not TOML: {e}"))?;
    if let Some(toml::Value::Table(c)) = t.get_mut("campaign") {
        c.remove("samples");
    }
    Ok(sha256_hex(toml::to_string(&t).map_err(|e| e.to_string())?.as_bytes()))
}

pub fn shard_file(k: u64) -> String {
    format!("shards/part-{k:05}.parquet")
}

/// Reads manifest.json and checks that it describes this folder's own layout (see
/// [`Manifest::check`]); nothing it names is trusted before that.
pub fn read_manifest(dir: &Path) -> Result<Option<Manifest>, String> {
    let p = dir.join("manifest.json");
    if !p.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&p).map_err(|e| format!("cannot read {}: {e}", p.display()))?;
    let m: Manifest =
        serde_json::from_str(&text).map_err(|e| format!("{} is not a morphgen manifest: {e}", p.display()))?;
    m.check().map_err(|e| format!("{}: {e} (edited or damaged: nothing it names is used)", p.display()))?;
    Ok(Some(m))
}

impl Manifest {
    /// Every entry is shard k of this dataset: file shards/part-k.parquet inside the
    /// folder, index range and row count those of shard k, failures at most its rows,
    /// each k once; the shard count follows from samples and shard_rows. A manifest edited
    /// to name another path or another range is refused, never followed.
    pub fn check(&self) -> Result<(), String> {
        if self.shard_rows == 0 || self.n_shards != self.samples.div_ceil(self.shard_rows) {
            return Err(format!(
                "n_shards {} does not follow from samples {} and shard_rows {}",
                self.n_shards, self.samples, self.shard_rows
            ));
        }
        if let Some(x) = &self.extension {
            if x.from_samples >= self.samples {
                return Err(format!("extension.from_samples {} is not below samples {}", x.from_samples, self.samples));
            }
            if let Some(e) = &x.kept {
                let k = e.index_lo / self.shard_rows;
                let hi = ((k + 1) * self.shard_rows).min(self.samples);
                if e.index_lo != k * self.shard_rows
                    || e.file != shard_file(k)
                    || e.index_hi != x.from_samples
                    || e.index_hi >= hi
                    || e.rows != e.index_hi - e.index_lo
                    || e.failed > e.rows
                {
                    return Err(format!(
                        "extension.kept: {} {}..{} ({} rows) is not the partial last shard of {} samples",
                        e.file, e.index_lo, e.index_hi, e.rows, x.from_samples
                    ));
                }
            }
        }
        let mut seen = std::collections::BTreeSet::new();
        for (i, e) in self.shards.iter().enumerate() {
            let k = e.index_lo / self.shard_rows;
            let (lo, hi) = (k * self.shard_rows, ((k + 1) * self.shard_rows).min(self.samples));
            let bad = if k >= self.n_shards || e.index_lo != lo {
                Some(format!(
                    "index_lo {} is not the start of a shard (multiples of {} below {})",
                    e.index_lo, self.shard_rows, self.samples
                ))
            } else if e.file != shard_file(k) {
                Some(format!("file \"{}\"; allowed \"{}\"", e.file, shard_file(k)))
            } else if e.index_hi != hi || e.rows != hi - lo {
                Some(format!("index_hi {} / rows {}; allowed {hi} / {}", e.index_hi, e.rows, hi - lo))
            } else if e.failed > e.rows {
                Some(format!("failed {} exceeds its {} rows", e.failed, e.rows))
            } else if !seen.insert(k) {
                Some(format!("shard {} is listed twice", e.file))
            } else {
                None
            };
            if let Some(b) = bad {
                return Err(format!("shard entry {i}: {b}"));
            }
        }
        Ok(())
    }
}

/// What a shard file itself says: its rows, index range [lo, hi) and failed rows.
pub fn shard_facts(path: &Path) -> Result<(u64, u64, u64, u64), String> {
    use arrow_array::cast::AsArray;
    use arrow_array::types::UInt64Type;
    let f = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f)
        .and_then(|b| b.build())
        .map_err(|e| format!("unreadable Parquet: {e}"))?;
    let (mut rows, mut lo, mut hi, mut failed) = (0u64, u64::MAX, 0u64, 0u64);
    for batch in reader {
        let batch = batch.map_err(|e| format!("unreadable Parquet: {e}"))?;
        let idx = batch.column_by_name("index").ok_or("no index column")?;
        let idx = idx.as_primitive_opt::<UInt64Type>().ok_or("index column is not u64")?;
        for &i in idx.values() {
            lo = lo.min(i);
            hi = hi.max(i + 1);
        }
        rows += batch.num_rows() as u64;
        let status = batch.column_by_name("status").ok_or("no status column")?;
        let status = status.as_string_opt::<i32>().ok_or("status column is not text")?;
        failed += status.iter().filter(|s| *s != Some("ok")).count() as u64;
    }
    Ok((rows, if rows == 0 { 0 } else { lo }, hi, failed))
}

/// Checks that the provenance a manifest entry records is the one in the shard file's own
/// metadata (`morphgen.provenance.*`), key by key, so an entry edited to credit another
/// build, host or time is found. An entry without provenance (older builds) is not checked.
pub fn check_provenance(path: &Path, e: &ShardEntry) -> Result<(), String> {
    let Some(p) = &e.provenance else { return Ok(()) };
    let f = std::fs::File::open(path).map_err(|err| format!("cannot read it ({err})"))?;
    let reader =
        parquet::file::reader::SerializedFileReader::new(f).map_err(|err| format!("unreadable Parquet: {err}"))?;
    let stored: BTreeMap<String, String> = parquet::file::reader::FileReader::metadata(&reader)
        .file_metadata()
        .key_value_metadata()
        .into_iter()
        .flatten()
        .filter(|kv| kv.key.starts_with(build_info::PREFIX))
        .map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default()))
        .collect();
    let recorded: BTreeMap<String, String> = p.key_values().into_iter().collect();
    let differing: Vec<String> = recorded
        .keys()
        .chain(stored.keys())
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .filter(|k| recorded.get(*k) != stored.get(*k))
        .map(|k| {
            let show = |v: Option<&String>| v.map_or("(absent)".to_string(), |v| format!("\"{v}\""));
            format!(
                "{} {} in the manifest, {} in the file",
                k.trim_start_matches(build_info::PREFIX),
                show(recorded.get(k)),
                show(stored.get(k))
            )
        })
        .collect();
    if differing.is_empty() {
        Ok(())
    } else {
        Err(format!("provenance differs between the manifest and the file's metadata: {}", differing.join("; ")))
    }
}
