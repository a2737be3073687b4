//! Which build of morphgen wrote a row, and when and where: recorded per shard in the
//! manifest and the Parquet file metadata, listed in the dataset card and the run history,
//! so a change of physics between builds can be traced to the rows it touched.

use std::time::{SystemTime, UNIX_EPOCH};

/// The identity of this binary (what changes the rows when it changes).
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
pub struct Build {
    pub morphgen_version: String,
    /// Full SHA of the commit it was built from; "unknown" when built outside a git checkout.
    pub git_commit: String,
    /// Whether the sources built (src/, build.rs, Cargo.toml, Cargo.lock) differed from that
    /// commit, so its rows may come from code no commit holds; absent when built outside a
    /// git checkout and in the records of older builds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub git_dirty: Option<bool>,
    pub rustc: String,
    pub target: String,
}

impl Build {
    pub fn this() -> Build {
        // vergen writes a placeholder when git or rustc cannot be asked; normalised here.
        let known =
            |v: Option<&str>| v.filter(|s| !s.is_empty() && !s.contains("VERGEN")).unwrap_or("unknown").to_string();
        Build {
            morphgen_version: env!("CARGO_PKG_VERSION").into(),
            git_commit: known(option_env!("VERGEN_GIT_SHA")),
            git_dirty: option_env!("MORPHGEN_GIT_DIRTY").and_then(|v| v.parse().ok()),
            rustc: known(option_env!("VERGEN_RUSTC_SEMVER")),
            target: known(option_env!("VERGEN_CARGO_TARGET_TRIPLE")),
        }
    }

    /// "0.1.0 (e96631b16b7f, rustc 1.95.0, x86_64-unknown-linux-gnu)", the commit followed by
    /// "-dirty" when the sources differed from it.
    pub fn label(&self) -> String {
        let short: String = self.git_commit.chars().take(12).collect();
        let dirty = if self.git_dirty == Some(true) { "-dirty" } else { "" };
        format!("{} ({short}{dirty}, rustc {}, {})", self.morphgen_version, self.rustc, self.target)
    }
}

/// Who computed one shard: the build, the worker threads, the host and the wall-clock span.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Provenance {
    #[serde(flatten)]
    pub build: Build,
    pub threads: u64,
    pub host: String,
    /// RFC 3339 UTC, when the shard's first sample started and when its file was complete.
    pub started: String,
    pub finished: String,
}

impl Provenance {
    /// The Parquet key-value pairs of a shard file (all under `morphgen.provenance.`, which
    /// readers comparing rows ignore: these differ between identical reruns).
    pub fn key_values(&self) -> Vec<(String, String)> {
        let b = &self.build;
        [
            ("morphgen_version", b.morphgen_version.clone()),
            ("git_commit", b.git_commit.clone()),
            ("git_dirty", b.git_dirty.map_or_else(String::new, |d| d.to_string())),
            ("rustc", b.rustc.clone()),
            ("target", b.target.clone()),
            ("threads", self.threads.to_string()),
            ("host", self.host.clone()),
            ("started", self.started.clone()),
            ("finished", self.finished.clone()),
        ]
        .into_iter()
        // An unknown git_dirty is left out, as older builds wrote no such key.
        .filter(|(k, v)| *k != "git_dirty" || !v.is_empty())
        .map(|(k, v)| (format!("{PREFIX}{k}"), v))
        .collect()
    }
}

/// Prefix of the provenance keys in a shard's Parquet metadata.
pub const PREFIX: &str = "morphgen.provenance.";

/// The host name (kernel, then /etc/hostname, then $HOSTNAME).
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|s| s.trim().to_string())
        .ok()
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown host".into())
}

/// Now as RFC 3339 UTC with milliseconds.
pub fn now_rfc3339() -> String {
    rfc3339(SystemTime::now())
}

pub fn rfc3339(t: SystemTime) -> String {
    let d = t.duration_since(UNIX_EPOCH).unwrap_or_default();
    let secs = d.as_secs();
    let (days, rem) = ((secs / 86_400) as i64, secs % 86_400);
    let (y, m, day) = civil_from_days(days);
    format!("{y:04}-{m:02}-{day:02}T{:02}:{:02}:{:02}.{:03}Z", rem / 3600, rem / 60 % 60, rem % 60, d.subsec_millis())
}

/// (year, month, day) of a day count since 1970-01-01 (H. Hinnant's civil_from_days).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rfc3339_matches_known_instants() {
        let at = |s: u64, ms: u64| rfc3339(UNIX_EPOCH + std::time::Duration::from_millis(s * 1000 + ms));
        assert_eq!(at(0, 0), "1970-01-01T00:00:00.000Z");
        assert_eq!(at(951_782_400, 5), "2000-02-29T00:00:00.005Z");
        assert_eq!(at(1_798_761_599, 999), "2026-12-31T23:59:59.999Z");
    }

    #[test]
    fn this_build_names_its_commit_and_compiler() {
        let b = Build::this();
        assert_eq!(b.morphgen_version, env!("CARGO_PKG_VERSION"));
        // Built from a git checkout with rustc: the build script must have found both.
        assert!(b.git_commit.len() == 40 && b.git_commit.chars().all(|c| c.is_ascii_hexdigit()), "{b:?}");
        assert!(b.rustc.chars().next().is_some_and(|c| c.is_ascii_digit()), "{b:?}");
        // …and asked git whether the sources differ from that commit.
        assert!(b.git_dirty.is_some(), "{b:?}");
        let mut dirty = b.clone();
        dirty.git_dirty = Some(true);
        assert!(dirty.label().contains(&format!("{}-dirty,", &b.git_commit[..12])), "{}", dirty.label());
        assert!(b.target.contains('-'), "{b:?}");
    }
}
