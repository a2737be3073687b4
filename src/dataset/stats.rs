//! Streaming statistics over the shards (count, mean, std, min, max per numeric column,
//! failures by reason) and the generated dataset card.

use super::campaign::Campaign;
use super::design::Distribution;
use super::pictures::Picture;
use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, Int64Type, UInt64Type};
use arrow_array::{Array, RecordBatch};
use arrow_schema::DataType;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// Welford accumulator.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct ColumnStats {
    pub count: u64,
    pub mean: f64,
    #[serde(skip)]
    m2: f64,
    pub std: f64,
    pub min: f64,
    pub max: f64,
}

impl ColumnStats {
    pub fn push(&mut self, x: f64) {
        if !x.is_finite() {
            return;
        }
        if self.count == 0 {
            self.min = x;
            self.max = x;
        }
        self.count += 1;
        let d = x - self.mean;
        self.mean += d / self.count as f64;
        self.m2 += d * (x - self.mean);
        self.min = self.min.min(x);
        self.max = self.max.max(x);
        self.std = if self.count > 1 { (self.m2 / (self.count - 1) as f64).sqrt() } else { 0.0 };
    }
}

#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct DatasetStats {
    pub rows: u64,
    pub ok: u64,
    pub failed: u64,
    /// Failed rows by `reason_class`.
    #[serde(default)]
    pub failures_by_class: BTreeMap<String, u64>,
    /// Failed rows by reason with the numbers of each sample as `#`.
    pub failures_by_reason: BTreeMap<String, u64>,
    /// Per numeric column (curves: over all their values), ok and failed rows alike for
    /// inputs; outputs are null on failed rows and so count ok rows only.
    pub columns: BTreeMap<String, ColumnStats>,
}

/// A failure reason without the numbers that differ between samples, for grouping.
pub fn reason_class(r: &str) -> String {
    let mut out = String::new();
    let mut in_num = false;
    for ch in r.chars() {
        let numeric = ch.is_ascii_digit() || (in_num && (ch == '.' || ch == 'e' || ch == '-' || ch == '+'));
        if numeric {
            if !in_num {
                out.push('#');
            }
            in_num = true;
        } else {
            in_num = false;
            out.push(ch);
        }
    }
    out
}

fn accumulate(st: &mut DatasetStats, b: &RecordBatch) -> Result<(), String> {
    let schema = b.schema();
    for (i, f) in schema.fields().iter().enumerate() {
        let col = b.column(i);
        let name = f.name();
        if name == "index" || name == "seed" {
            continue;
        }
        let entry = || ColumnStats::default();
        match f.data_type() {
            DataType::Float64 => {
                let a = col.as_primitive::<Float64Type>();
                let s = st.columns.entry(name.clone()).or_insert_with(entry);
                a.iter().flatten().for_each(|x| s.push(x));
            }
            DataType::UInt64 => {
                let a = col.as_primitive::<UInt64Type>();
                let s = st.columns.entry(name.clone()).or_insert_with(entry);
                a.iter().flatten().for_each(|x| s.push(x as f64));
            }
            DataType::Int64 => {
                let a = col.as_primitive::<Int64Type>();
                let s = st.columns.entry(name.clone()).or_insert_with(entry);
                a.iter().flatten().for_each(|x| s.push(x as f64));
            }
            // Voxel codes (int8) are categories: no mean or spread.
            DataType::FixedSizeList(item, _) if item.data_type() == &DataType::Float64 => {
                let a = col.as_fixed_size_list();
                let s = st.columns.entry(name.clone()).or_insert_with(entry);
                for r in 0..a.len() {
                    if a.is_valid(r) {
                        let v = a.value(r);
                        v.as_primitive::<Float64Type>().iter().flatten().for_each(|x| s.push(x));
                    }
                }
            }
            _ => {}
        }
    }
    if let (Some(status), Some(reason)) = (b.column_by_name("status"), b.column_by_name("reason")) {
        // A shard edited to hold another string layout is an error, never a panic.
        let text = |a: &arrow_array::ArrayRef, name: &str| {
            a.as_string_opt::<i32>()
                .cloned()
                .ok_or_else(|| format!("column `{name}` is {}, not the Utf8 this build writes", a.data_type()))
        };
        let (status, reason) = (text(status, "status")?, text(reason, "reason")?);
        let class = b.column_by_name("reason_class").and_then(|c| c.as_string_opt::<i32>());
        for r in 0..b.num_rows() {
            st.rows += 1;
            if status.value(r) == "ok" {
                st.ok += 1;
            } else {
                st.failed += 1;
                let why = if reason.is_valid(r) { reason_class(reason.value(r)) } else { "unknown".into() };
                *st.failures_by_reason.entry(why).or_insert(0) += 1;
                let class = class.filter(|c| c.is_valid(r)).map_or("unknown", |c| c.value(r));
                *st.failures_by_class.entry(class.to_string()).or_insert(0) += 1;
            }
        }
    }
    Ok(())
}

/// Reads every shard once, streaming batch by batch.
pub fn compute(files: &[impl AsRef<Path>]) -> Result<DatasetStats, String> {
    let mut st = DatasetStats::default();
    for f in files {
        let f = f.as_ref();
        let file = std::fs::File::open(f).map_err(|e| format!("cannot open {}: {e}", f.display()))?;
        let reader = ParquetRecordBatchReaderBuilder::try_new(file)
            .and_then(|b| b.build())
            .map_err(|e| format!("cannot read {}: {e}", f.display()))?;
        for b in reader {
            accumulate(&mut st, &b.map_err(|e| format!("cannot read {}: {e}", f.display()))?)
                .map_err(|e| format!("{}: {e}", f.display()))?;
        }
    }
    Ok(st)
}

/// `d` in words, its bounds in SI unit `u`.
fn describe_dist(u: &str, d: &Distribution) -> String {
    match d {
        Distribution::Uniform { low, high } => format!("uniform [{low}, {high}] {u}"),
        Distribution::LogUniform { low, high } => format!("log-uniform [{low}, {high}] {u}"),
        Distribution::TruncatedNormal { mean, std, low, high } => {
            format!("normal({mean}, {std}) on [{low}, {high}] {u}")
        }
        Distribution::Choice(v) => {
            format!("choice of {}", v.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(", "))
        }
        Distribution::Integer { low, high } => format!("integer in [{low}, {high}]"),
        Distribution::Grid { low, high, n } => format!("{n}-point grid on [{low}, {high}] {u}"),
        Distribution::CategoricalGrid { letters, rows, cols, symmetry, uniform_rows } => format!(
            "{rows} × {cols} voxel map, each {}voxel drawn from {}{}",
            if *uniform_rows { "row one letter, " } else { "" },
            letter_probs(letters),
            symmetry_text(*symmetry)
        ),
        Distribution::CategoricalRuns { letters, rows, cols, mean_run, symmetry } => format!(
            "{rows} × {cols} voxel map, runs along x of mean length {mean_run} voxels, each run drawn from {}{}",
            letter_probs(letters),
            symmetry_text(*symmetry)
        ),
        Distribution::PerVoxel { element, len } => {
            format!("{len} values (one per voxel), each {}", describe_dist(u, element))
        }
    }
}

fn letter_probs(l: &super::design::Letters) -> String {
    l.letters.iter().zip(&l.probs).map(|(c, p)| format!("{c}: {p}")).collect::<Vec<_>>().join(", ")
}

fn symmetry_text(s: super::design::Symmetry) -> &'static str {
    match s {
        super::design::Symmetry::None => "",
        super::design::Symmetry::Thickness => ", mirrored about mid-thickness",
        super::design::Symmetry::Length => ", mirrored about mid-length",
    }
}

/// The dataset card (README.md in the dataset folder), linking `pictures` by their paths
/// relative to the folder.
pub fn card(
    c: &Campaign,
    st: &DatasetStats,
    cluster_shard: Option<&str>,
    pictures: &[Picture],
    builds: &[(Option<crate::build_info::Build>, u64)],
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# morphgen dataset: {}\n", c.scene.name());
    let _ = writeln!(s, "{}\n", c.scene.about());
    if let Some(cs) = cluster_shard {
        let _ = writeln!(s, "**This folder is cluster shard {cs}: it holds only part of the campaign.**\n");
    }
    let _ = writeln!(
        s,
        "- samples: {} ({} ok, {} failed, failure rate {:.2} %)\n- design: {:?}, campaign seed {}\n- split fractions: train {}, val {}, test {}\n- files: `shards/part-*.parquet` (zstd), `manifest.json` (row counts, index ranges, SHA-256), `stats.json`, `campaign.toml`\n- morphgen {} , schema version {}\n",
        st.rows,
        st.ok,
        st.failed,
        if st.rows > 0 { 100.0 * st.failed as f64 / st.rows as f64 } else { 0.0 },
        c.design,
        c.seed,
        c.split[0],
        c.split[1],
        c.split[2],
        env!("CARGO_PKG_VERSION"),
        super::writer::SCHEMA_VERSION
    );
    if !builds.is_empty() {
        let _ = writeln!(
            s,
            "## Builds that wrote it\n\n| morphgen | git commit | rustc | target | shards |\n|---|---|---|---|---|"
        );
        for (b, n) in builds {
            match b {
                Some(b) => {
                    let _ = writeln!(
                        s,
                        "| {} | `{}` | {} | {} | {n} |",
                        b.morphgen_version, b.git_commit, b.rustc, b.target
                    );
                }
                None => {
                    let _ = writeln!(s, "| not recorded (an older build) | | | | {n} |");
                }
            }
        }
        let _ = writeln!(
            s,
            "\nPer shard, `manifest.json` (`provenance`) and each file's metadata (`morphgen.provenance.*`) also hold the thread count, host and start and end time.\n"
        );
    }
    if !pictures.is_empty() {
        let _ = writeln!(s, "## Pictures\n");
        for p in pictures {
            let _ = writeln!(s, "{}\n\n![{}]({})\n", p.caption, p.drawn.title.replace(['[', ']'], ""), p.file);
        }
        let _ = writeln!(
            s,
            "Drawn from the shards at the end of the run; `morphgen inspect <this folder> --plots` redraws them. What each one shows (title, axes, legend) is in `{}/{}`.\n",
            super::pictures::FOLDER,
            super::pictures::INDEX
        );
    }
    let _ = writeln!(
        s,
        "## Sampled parameters\n\n| column | distribution | observed min | observed max |\n|---|---|---|---|"
    );
    if let Some(t) = &c.table {
        let _ = writeln!(
            s,
            "| {} | the rows of the design table in campaign.toml | | |",
            t.keys.iter().map(|k| format!("`{k}`")).collect::<Vec<_>>().join(", ")
        );
    }
    for p in &c.sampled {
        let o = st.columns.get(&p.key);
        let _ = writeln!(
            s,
            "| `{}` | {} | {} | {} |",
            p.key,
            describe_dist(p.spec.unit().si(), &p.dist),
            o.map_or("–".into(), |o| format!("{:.6e}", o.min)),
            o.map_or("–".into(), |o| format!("{:.6e}", o.max))
        );
    }
    let _ = writeln!(
        s,
        "\nEvery other scene parameter is a column too (fixed for the campaign); units are in each field's metadata (`unit`).\n"
    );
    for spec in &c.specs {
        if let crate::params::Kind::Codes { alphabet, .. } = spec.kind {
            let letters: Vec<String> = alphabet.chars().enumerate().map(|(k, ch)| format!("{k} = `{ch}`")).collect();
            let _ = writeln!(
                s,
                "`{}` is a voxel map stored as fixed_size_list<int8> of {} codes, row-major with row 0 at the bottom (field metadata `shape`, `alphabet`): {}; null where the map is left empty.\n",
                spec.key,
                c.grid_len(spec),
                letters.join(", ")
            );
        }
    }
    let _ = writeln!(s, "## Outputs\n\n| column | type | shape |\n|---|---|---|");
    for n in &c.scalars {
        let _ = writeln!(s, "| `{}` | float64, null on failure | () |", super::writer::scalar_column(n));
    }
    for co in &c.curves {
        for col in &co.columns {
            let _ = writeln!(
                s,
                "| `{}` | fixed_size_list<float64>, null on failure | ({},) |",
                super::writer::curve_column(&co.name, col),
                co.points
            );
        }
    }
    for f in &c.fields {
        let _ = writeln!(
            s,
            "| `{}` | fixed_size_list<float64>, null on failure (snapshot {}) | ({},) |",
            super::writer::field_column(&f.name),
            f.snapshot,
            f.len
        );
    }
    for a in &c.arrays {
        let dims = a.shape.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(", ");
        let _ = writeln!(
            s,
            "| `{}` | fixed_size_list<float64> of {} ({}), null on failure; values in {}, axes: {} | ({dims}) |",
            super::writer::array_column(a.decl.name),
            a.values(),
            a.decl.doc,
            a.decl.unit,
            a.decl.axes
        );
    }
    let _ = writeln!(
        s,
        "\nAlso: `index`, `seed`, `split`, `status` (ok/failed), `reason`, `reason_class` (one of a fixed set, null when ok), `steps`, `newton_iterations`, `cutbacks`, `final_residual`, `wall_time_s` (the only column that differs between identical reruns).\n"
    );
    let _ = writeln!(s, "## Failures by class\n");
    if st.failures_by_class.is_empty() {
        let _ = writeln!(s, "none\n");
    } else {
        let _ = writeln!(s, "| reason_class | rows |\n|---|---|");
        for (r, n) in &st.failures_by_class {
            let _ = writeln!(s, "| `{r}` | {n} |");
        }
        s.push('\n');
    }
    let _ = writeln!(s, "## Failures by reason\n");
    if st.failures_by_reason.is_empty() {
        let _ = writeln!(s, "none\n");
    } else {
        let _ = writeln!(s, "| reason (numbers as #) | rows |\n|---|---|");
        for (r, n) in &st.failures_by_reason {
            let _ = writeln!(s, "| {} | {n} |", r.replace('|', "/"));
        }
        s.push('\n');
    }
    let _ = writeln!(
        s,
        "## Loading\n\n```python\nimport pyarrow.dataset as ds\ntable = ds.dataset(\"shards\", format=\"parquet\").to_table()\n\nimport polars as pl\ndf = pl.scan_parquet(\"shards/*.parquet\").filter(pl.col(\"status\") == \"ok\").collect()\n\nfrom datasets import load_dataset  # the front matter above names the shards and features\nhf = load_dataset(\"<this folder>\")\n\n# numpy arrays (reshaped by the `shape` metadata), streaming by row group (a PyTorch\n# IterableDataset when torch is importable) and JAX batches: pip install ./python\nimport morphgen_data\n```\n\n`croissant.json` describes the columns (units included), the files (SHA-256) and the record set in Croissant 1.0.\n\nRe-run and check one row: `morphgen spot-check <this folder> --index K`."
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn welford_matches_two_pass() {
        let xs = [1.0, 4.0, -2.5, 8.0, 3.25];
        let mut s = ColumnStats::default();
        xs.iter().for_each(|x| s.push(*x));
        let mean = xs.iter().sum::<f64>() / 5.0;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 4.0;
        assert!((s.mean - mean).abs() < 1e-14 && (s.std - var.sqrt()).abs() < 1e-14);
        assert_eq!((s.min, s.max, s.count), (-2.5, 8.0, 5));
    }

    #[test]
    fn reasons_group_without_numbers() {
        assert_eq!(reason_class("step from 3.45 to 3.5 failed: residual 1e-3"), "step from # to # failed: residual #");
    }
}
