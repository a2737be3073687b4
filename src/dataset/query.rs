//! Reading datasets back: `spot-check` (find a row in the shards, re-run it, report
//! bit-identity, write its pictures), `inspect` (counts, failures, coverage, output
//! statistics, `--plots` redraws the pictures) and `validate` (checksums, schema,
//! completeness). Only `inspect`'s report needs polars (the `query` feature, on by
//! default); everything else reads the shards with arrow/parquet, so a generator built
//! without polars can still check what it wrote.

use super::campaign::Campaign;
use super::generate;
use super::manifest::{self, Manifest};
use super::{row, writer};
use arrow_array::cast::AsArray;
use arrow_array::types::UInt64Type;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
#[cfg(feature = "query")]
use polars::prelude::*;
use std::path::{Path, PathBuf};

/// A polars error as a sentence saying what was being read and what to do next.
#[cfg(feature = "query")]
fn polars_error(dir: &Path, what: &str) -> impl Fn(PolarsError) -> String {
    let dir = dir.display().to_string();
    let what = what.to_string();
    move |e| {
        format!(
            "inspect {dir}: reading the shards (shards/*.parquet) for {what} failed: {e}; run `morphgen validate {dir}` to find a damaged or stray shard"
        )
    }
}

pub enum Selector {
    Index(u64),
    Seed(u64),
}

#[cfg(feature = "query")]
fn scan(dir: &Path) -> Result<LazyFrame, String> {
    let glob = dir.join("shards").join("*.parquet");
    LazyFrame::scan_parquet(PlRefPath::new(glob.to_string_lossy().to_string()), ScanArgsParquet::default())
        .map_err(polars_error(dir, "the report"))
}

pub fn load_campaign(dir: &Path) -> Result<(Campaign, Manifest), String> {
    super::links::refuse_links(dir)?;
    let m = manifest::read_manifest(dir)?
        .ok_or_else(|| format!("{}: no manifest.json (not a morphgen dataset)", dir.display()))?;
    let text = std::fs::read_to_string(dir.join("campaign.toml"))
        .map_err(|e| format!("cannot read {}: {e}", dir.join("campaign.toml").display()))?;
    Ok((Campaign::parse(&text)?, m))
}

/// The files a reader of `shards/*.parquet` sees, sorted by name.
fn parquet_files(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let shards = dir.join("shards");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&shards)
        .map_err(|e| format!("cannot read {}: {e}", shards.display()))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "parquet"))
        .collect();
    files.sort();
    Ok(files)
}

/// The stored row(s) matching the selector, one single-row batch each, in file order.
pub fn find(c: &Campaign, dir: &Path, sel: &Selector) -> Result<Vec<arrow_array::RecordBatch>, String> {
    let (name, v) = match sel {
        Selector::Index(k) => ("index", *k),
        Selector::Seed(s) => ("seed", *s),
    };
    let files = parquet_files(dir)?;
    let mut rows = Vec::new();
    for path in &files {
        for batch in shard_batches(c, path)? {
            let batch = batch?;
            let col = batch
                .column_by_name(name)
                .and_then(|a| a.as_primitive_opt::<UInt64Type>())
                .ok_or_else(|| format!("{}: no u64 column {name}", path.display()))?;
            rows.extend(col.values().iter().enumerate().filter(|(_, x)| **x == v).map(|(i, _)| batch.slice(i, 1)));
        }
    }
    Ok(rows)
}

#[derive(Debug)]
pub struct SpotCheck {
    pub index: u64,
    pub identical: bool,
    /// Columns whose stored and recomputed values differ (wall_time_s excluded).
    pub differing: Vec<String>,
    pub status: String,
    /// Why no results were written: the rerun gave no scene output (an invalid sample, or a
    /// scene that stopped with an error); `None` when they were.
    pub no_output: Option<String>,
}

/// Re-runs the selected sample under the campaign's budget and compares it with the
/// stored row, column by column (everything but wall time must be bit-identical); writes
/// the results (pictures, VTU) of that same run to `out`.
pub fn spot_check(dir: &Path, sel: &Selector, out: &Path) -> Result<SpotCheck, String> {
    let (c, _) = load_campaign(dir)?;
    let found = find(&c, dir, sel)?;
    let [stored] = found.as_slice() else {
        return Err(format!("{} rows match the selector in {} (expected exactly one)", found.len(), dir.display()));
    };
    let index = stored
        .column_by_name("index")
        .and_then(|a| a.as_primitive_opt::<UInt64Type>())
        .map(|a| a.value(0))
        .ok_or("missing index")?;
    let row::Run { row: fresh, output } = row::compute(&c, index);
    let recomputed = writer::batch(&c, &writer::schema(&c), std::slice::from_ref(&fresh))?;
    let mut differing = Vec::new();
    for field in stored.schema().fields() {
        let name = field.name();
        if name == "wall_time_s" {
            continue;
        }
        let a = stored.column_by_name(name).ok_or("stored row lacks a column")?;
        let b = recomputed.column_by_name(name).ok_or_else(|| format!("recomputed row lacks column {name}"))?;
        // Bit-identity (NaN payloads aside): any difference at all is reported.
        if !column_difference(a.as_ref(), b.as_ref()).2 {
            differing.push(name.clone());
        }
    }
    let no_output = match &output {
        Some(result) => {
            crate::output::folder::write_results(
                out,
                c.scene.as_ref(),
                &fresh.params,
                Some(&c.fidelity),
                result,
                fresh.wall_time_s,
                &c.text,
            )
            .map_err(|e| e.to_string())?;
            None
        }
        None => Some(fresh.reason.clone().unwrap_or_else(|| "the scene gave no output".into())),
    };
    Ok(SpotCheck { index, identical: differing.is_empty(), differing, status: fresh.status.to_string(), no_output })
}

/// Text report: counts, failures by reason, per-parameter coverage, output statistics.
#[cfg(feature = "query")]
pub fn inspect(dir: &Path) -> Result<String, String> {
    let (c, m) = load_campaign(dir)?;
    check_shard_schemas(dir, &c)?;
    let lf = scan(dir)?;
    let mut s = String::new();
    let counts = lf
        .clone()
        .group_by([col("status")])
        .agg([len().alias("rows")])
        .sort(["status"], Default::default())
        .collect()
        .map_err(polars_error(dir, "the rows by status"))?;
    s.push_str(&format!(
        "dataset {} — scene {}, {} samples planned, manifest complete: {}\n\n",
        dir.display(),
        m.scene,
        m.samples,
        m.complete
    ));
    let missing = missing_shards(dir, &c, &m);
    if !missing.is_empty() {
        s.push_str(&format!(
            "warning: {} shard(s) missing ({}): every count below covers only the shards present; see `morphgen validate`\n\n",
            missing.len(),
            missing.join(", ")
        ));
    }
    s.push_str(&format!("rows by status\n{counts}\n\n"));
    let classes = lf
        .clone()
        .filter(col("status").neq(lit("ok")))
        .group_by([col("reason_class")])
        .agg([len().alias("rows")])
        .sort(["rows"], SortMultipleOptions::default().with_order_descending(true))
        .collect()
        .map_err(polars_error(dir, "the failures by class"))?;
    s.push_str(&format!("failures by class\n{classes}\n\n"));
    let fails = lf
        .clone()
        .filter(col("status").neq(lit("ok")))
        .group_by([col("reason")])
        .agg([len().alias("rows")])
        .sort(["rows"], SortMultipleOptions::default().with_order_descending(true))
        .collect()
        .map_err(polars_error(dir, "the failures by reason"))?;
    s.push_str(&format!("failures by reason\n{fails}\n\n"));
    let mut cov = Vec::new();
    for p in &c.sampled {
        if matches!(p.spec.kind, crate::params::Kind::Real { .. } | crate::params::Kind::Integer { .. }) {
            cov.push(col(p.key.as_str()).min().alias(format!("{} min", p.key)));
            cov.push(col(p.key.as_str()).max().alias(format!("{} max", p.key)));
        }
    }
    if !cov.is_empty() {
        let df = lf.clone().select(cov).collect().map_err(polars_error(dir, "the coverage"))?;
        s.push_str("coverage of the sampled parameters (SI units)\n");
        s.push_str(&one_row_listing(dir, &df)?);
    }
    let mut outs = Vec::new();
    for n in &c.scalars {
        let name = writer::scalar_column(n);
        outs.push(col(name.as_str()).mean().alias(format!("{name} mean")));
        outs.push(col(name.as_str()).std(1).alias(format!("{name} std")));
        outs.push(col(name.as_str()).min().alias(format!("{name} min")));
        outs.push(col(name.as_str()).max().alias(format!("{name} max")));
    }
    if !outs.is_empty() {
        let df = lf
            .filter(col("status").eq(lit("ok")))
            .select(outs)
            .collect()
            .map_err(polars_error(dir, "the output statistics"))?;
        s.push_str("scalar outputs over ok rows\n");
        s.push_str(&one_row_listing(dir, &df)?);
    }
    Ok(s)
}

/// Every file polars would scan (shards/*.parquet) must have the columns this build
/// writes for `c`, so a damaged or foreign shard is named instead of failing (or worse)
/// inside a query.
#[cfg(feature = "query")]
fn check_shard_schemas(dir: &Path, c: &Campaign) -> Result<(), String> {
    let files = parquet_files(dir)?;
    for f in &files {
        shard_batches(c, f).map(drop)?;
    }
    Ok(())
}

/// Redraws the dataset's pictures (`plots/`) from the shards its manifest lists, holding
/// the folder's lock so a generation writing it is not raced.
pub fn redraw_pictures(dir: &Path) -> Result<Vec<super::pictures::Picture>, String> {
    let (c, m) = load_campaign(dir)?;
    let _lock = generate::lock_out(dir).map_err(|e| e.to_string())?;
    let files: Vec<PathBuf> = m.shards.iter().map(|e| dir.join(&e.file)).collect();
    super::pictures::draw(dir, &c, &files)
}

/// A one-row frame of aggregates as "name = value" lines (wide tables wrap unreadably).
#[cfg(feature = "query")]
fn one_row_listing(dir: &Path, df: &DataFrame) -> Result<String, String> {
    let mut s = String::new();
    for c in df.columns() {
        let v = c.get(0).map_err(polars_error(dir, "a summary"))?;
        s.push_str(&format!("  {:<40} {v}\n", c.name().as_str()));
    }
    s.push('\n');
    Ok(s)
}

/// Checks checksums, schema and completeness; returns the list of problems (empty: valid).
pub fn validate(dir: &Path) -> Result<Vec<String>, String> {
    let (c, m) = load_campaign(dir)?;
    let mut problems = Vec::new();
    if m.campaign_sha256 != manifest::sha256_hex(c.text.as_bytes()) {
        problems.push("campaign.toml does not match the manifest's campaign checksum".to_string());
    }
    if !m.complete {
        problems.push("the manifest is not marked complete (generation interrupted: rerun with --resume)".into());
    }
    // A shard that cannot be read as this campaign's leaves the summaries unrecomputable.
    let mut damaged = false;
    if m.scene != c.scene.name() || m.samples != c.samples || m.shard_rows != c.shard_rows {
        problems.push(format!(
            "manifest.json: scene {} / samples {} / shard_rows {} differ from campaign.toml's {} / {} / {}",
            m.scene,
            m.samples,
            m.shard_rows,
            c.scene.name(),
            c.samples,
            c.shard_rows
        ));
    }
    let task = match &m.cluster_shard {
        None => generate::Shard::WHOLE,
        Some(l) => generate::Shard::parse(l).unwrap_or_else(|| {
            problems.push(format!("manifest.json: cluster_shard \"{l}\" is not I/N with 0 ≤ I < N"));
            generate::Shard::WHOLE
        }),
    };
    for e in &m.shards {
        let k = e.index_lo / c.shard_rows.max(1);
        if !task.owns(k) {
            problems.push(format!(
                "{}: listed in the manifest but not a shard of cluster task {}",
                e.file,
                m.cluster_shard.as_deref().unwrap_or("(whole run)")
            ));
        }
    }
    let shards: Vec<u64> = (0..c.n_shards()).filter(|k| task.owns(*k)).collect();
    // Files a reader of shards/*.parquet would see that the manifest does not vouch for.
    let listed: std::collections::BTreeSet<&str> = m.shards.iter().map(|e| e.file.as_str()).collect();
    if let Ok(rd) = std::fs::read_dir(dir.join("shards")) {
        let mut stray: Vec<String> = rd
            .flatten()
            .map(|e| format!("shards/{}", e.file_name().to_string_lossy()))
            .filter(|f| !listed.contains(f.as_str()))
            .collect();
        stray.sort();
        for f in stray {
            problems.push(format!("{f}: not in the manifest (readers of shards/*.parquet would see it); remove it"));
        }
    }
    for k in &shards {
        let rel = manifest::shard_file(*k);
        let Some(e) = m.shards.iter().find(|e| e.file == rel) else {
            problems.push(format!("shard {rel} is missing from the manifest"));
            continue;
        };
        let path: PathBuf = dir.join(&e.file);
        match manifest::file_sha256(&path) {
            Err(err) => {
                problems.push(format!("{}: {err}", e.file));
                continue;
            }
            Ok(h) if h != e.sha256 => {
                problems.push(format!("{}: SHA-256 {h} differs from the manifest's {}", e.file, e.sha256));
                // Bytes nobody vouches for are not parsed: a damaged footer can make the
                // Parquet reader itself fail in ways no check before it sees.
                damaged = true;
                continue;
            }
            Ok(_) => {}
        }
        if let Err(why) = manifest::check_provenance(&path, e) {
            problems.push(format!("{}: {why}", e.file));
        }
        let opened = std::fs::File::open(&path)
            .map_err(|err| err.to_string())
            .and_then(|f| ParquetRecordBatchReaderBuilder::try_new(f).map_err(|err| err.to_string()));
        let b = match opened {
            Ok(b) => b,
            Err(err) => {
                problems.push(format!("{}: unreadable Parquet: {err}", e.file));
                damaged = true;
                continue;
            }
        };
        if let Some(why) = writer::schema_difference(&c, b.schema()) {
            problems.push(format!(
                "{}: schema differs from the campaign's: {why}; rerun generate with --resume to recompute it",
                e.file
            ));
            damaged = true;
            continue;
        }
        if let Err(why) = writer::campaign_difference(&c, b.schema().metadata()) {
            problems.push(format!(
                "{}: {why} (a shard of another dataset); rerun generate with --resume to recompute it",
                e.file
            ));
        }
        let mut idx = Vec::new();
        let mut failed = 0u64;
        let mut unreadable = None;
        match b.build() {
            Err(err) => unreadable = Some(err.to_string()),
            Ok(reader) => {
                for batch in reader {
                    match batch {
                        Err(err) => {
                            unreadable = Some(err.to_string());
                            break;
                        }
                        Ok(batch) => {
                            if let Some(a) = batch.column_by_name("index") {
                                let a = a.as_primitive::<UInt64Type>();
                                idx.extend((0..a.len()).map(|i| a.value(i)));
                            }
                            if let Some(st) = batch.column_by_name("status").and_then(|a| a.as_string_opt::<i32>()) {
                                failed += st.iter().filter(|v| *v != Some("ok")).count() as u64;
                            }
                        }
                    }
                }
            }
        }
        if let Some(err) = unreadable {
            problems.push(format!("{}: unreadable Parquet: {err}", e.file));
            damaged = true;
            continue;
        }
        let want: Vec<u64> = (e.index_lo..e.index_hi).collect();
        if idx != want {
            problems.push(format!(
                "{}: indices are not exactly {}..{} in order ({} rows)",
                e.file,
                e.index_lo,
                e.index_hi,
                idx.len()
            ));
        }
        if failed != e.failed {
            problems
                .push(format!("{}: {failed} failed rows, the manifest says {} (edited manifest)", e.file, e.failed));
        }
        let lo = k * c.shard_rows;
        if e.index_lo != lo || e.index_hi != (lo + c.shard_rows).min(c.samples) || e.rows != e.index_hi - e.index_lo {
            problems.push(format!(
                "{}: manifest range {}..{} ({} rows) is not the shard's",
                e.file, e.index_lo, e.index_hi, e.rows
            ));
        }
    }
    if m.complete && !damaged {
        problems.extend(check_summaries(dir, &m));
    }
    Ok(problems)
}

/// stats.json must be what the shards give (recomputed in manifest order, as `generate`
/// and `merge` compute it, and compared byte for byte) and both it and README.md must have
/// the checksums the complete manifest recorded, so an edited, stale or missing summary is
/// found before anyone reads it.
fn check_summaries(dir: &Path, m: &Manifest) -> Vec<String> {
    let files: Vec<PathBuf> = m.shards.iter().map(|e| dir.join(&e.file)).collect();
    if files.iter().any(|f| !f.exists()) {
        // Reported above; the summaries cannot be recomputed.
        return Vec::new();
    }
    let st = match super::stats::compute(&files) {
        Ok(st) => st,
        Err(e) => return vec![format!("stats.json: cannot recompute it: {e}")],
    };
    let mut problems = Vec::new();
    let rewrite = "rerun generate with --resume to rewrite it";
    match std::fs::read_to_string(dir.join("stats.json")) {
        Ok(have) if have != serde_json::to_string_pretty(&st).unwrap_or_default() => {
            problems.push(format!("stats.json: differs from what the shards give (edited or stale); {rewrite}"))
        }
        _ => {}
    }
    let Some(want) = &m.summaries_sha256 else {
        problems.push("manifest.json: no checksums of stats.json and README.md (an older or edited manifest)".into());
        return problems;
    };
    let mut recorded = vec![("stats.json", &want.stats), ("README.md", &want.card)];
    // Checked where the manifest recorded it (manifests of older builds did not).
    if let Some(sha) = &want.croissant {
        recorded.push((super::manifest::CROISSANT, sha));
    }
    for (name, sha) in recorded {
        match manifest::file_sha256(&dir.join(name)) {
            Err(e) => problems.push(format!("{name}: missing or unreadable ({e}); {rewrite}")),
            Ok(h) if h != *sha => {
                problems.push(format!("{name}: SHA-256 {h} differs from the manifest's {sha}; {rewrite}"))
            }
            Ok(_) => {}
        }
    }
    problems
}

/// The shards of this folder's task that are neither in the manifest nor on disk.
#[cfg(feature = "query")]
fn missing_shards(dir: &Path, c: &Campaign, m: &Manifest) -> Vec<String> {
    let task = m.cluster_shard.as_deref().and_then(generate::Shard::parse).unwrap_or(generate::Shard::WHOLE);
    (0..c.n_shards())
        .filter(|k| task.owns(*k))
        .map(manifest::shard_file)
        .filter(|f| !m.shards.iter().any(|e| &e.file == f) || !dir.join(f).exists())
        .collect()
}

/// The largest difference between stored and recomputed values of one column over the
/// rows a drift check re-ran.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ColumnDrift {
    pub column: String,
    /// Largest |stored − recomputed| over every value (list items included); infinite when
    /// one side is null or non-numeric values differ.
    pub max_abs: f64,
    /// Largest |stored − recomputed| / max(|stored|, |recomputed|).
    pub max_rel: f64,
    /// Rows in which the column is not bit-identical.
    pub rows_differing: u64,
}

#[derive(Debug, serde::Serialize)]
pub struct DriftReport {
    pub indices: Vec<u64>,
    /// Rows re-run whose stored status is ok: the ones whose outputs were compared.
    pub ok_rows: u64,
    pub tolerance: f64,
    /// Every column but `wall_time_s`, in schema order.
    pub columns: Vec<ColumnDrift>,
}

impl DriftReport {
    /// The columns whose relative difference exceeds the tolerance (with tolerance 0: any
    /// column that is not bit-identical).
    pub fn exceeding(&self) -> Vec<&ColumnDrift> {
        // Tolerance 0 means bit-identical: -0.0 against 0.0 differs with a relative difference 0.
        let over = |c: &ColumnDrift| self.tolerance == 0.0 || c.max_rel.is_nan() || c.max_rel > self.tolerance;
        self.columns.iter().filter(|c| c.rows_differing > 0 && over(c)).collect()
    }

    /// The output and solver columns, and any other column that differs (an input that
    /// differs means the design itself changed).
    pub fn table(&self) -> String {
        let output = |n: &str| {
            ["out.", "curve.", "field.", "array."].iter().any(|p| n.starts_with(p))
                || ["status", "reason", "reason_class", "steps", "newton_iterations", "cutbacks", "final_residual"]
                    .contains(&n)
        };
        let mut s = format!("{:<44} {:>12} {:>12} {:>8}\n", "column", "max abs", "max rel", "rows ≠");
        for c in self.columns.iter().filter(|c| output(&c.column) || c.rows_differing > 0) {
            s.push_str(&format!(
                "{:<44} {:>12.3e} {:>12.3e} {:>8}\n",
                c.column, c.max_abs, c.max_rel, c.rows_differing
            ));
        }
        s
    }
}

/// Seed of the row choice of `spot-check --random`: fixed, so successive checks of one
/// folder (before and after an upgrade) re-run the same rows.
const RANDOM_CHECK_SEED: u64 = 0x5907_c4ec_d21f_7a3b;

/// K indices spread over `indices` (sorted): one drawn uniformly from each of K equal strata.
pub fn spread_choice(indices: &[u64], k: usize) -> Vec<u64> {
    let n = indices.len();
    let k = k.min(n);
    (0..k)
        .map(|j| {
            let (lo, hi) = (j * n / k, (j + 1) * n / k);
            let mut rng = super::design::stream(RANDOM_CHECK_SEED, j as u64, "spot-check");
            let u = super::design::unit(&mut rng);
            indices[(lo + ((u * (hi - lo) as f64) as usize)).min(hi - 1)]
        })
        .collect()
}

/// Values of a numeric column (list items flattened) as f64, None for null slots; None
/// for a column of another type.
fn numeric(a: &dyn arrow_array::Array) -> Option<Vec<Option<f64>>> {
    use arrow_array::Array;
    use arrow_array::types::{Float64Type, Int8Type, Int64Type};
    use arrow_schema::DataType as T;
    let flat = |a: &dyn arrow_array::Array| -> Option<Vec<Option<f64>>> {
        Some(match a.data_type() {
            T::Float64 => a.as_primitive::<Float64Type>().iter().collect(),
            T::UInt64 => a.as_primitive::<UInt64Type>().iter().map(|v| v.map(|x| x as f64)).collect(),
            T::Int64 => a.as_primitive::<Int64Type>().iter().map(|v| v.map(|x| x as f64)).collect(),
            T::Int8 => a.as_primitive::<Int8Type>().iter().map(|v| v.map(f64::from)).collect(),
            _ => return None,
        })
    };
    match a.data_type() {
        T::FixedSizeList(_, n) => {
            let l = a.as_fixed_size_list();
            let mut out = Vec::new();
            for i in 0..l.len() {
                if l.is_null(i) {
                    out.extend(std::iter::repeat_n(None, *n as usize));
                } else {
                    out.extend(flat(l.value(i).as_ref())?);
                }
            }
            Some(out)
        }
        T::List(_) => {
            let l = a.as_list::<i32>();
            let mut out = Vec::new();
            for i in 0..l.len() {
                if l.is_null(i) {
                    out.push(None);
                } else {
                    out.extend(flat(l.value(i).as_ref())?);
                }
            }
            Some(out)
        }
        _ => flat(a),
    }
}

/// (max abs, max rel, bit-identical) of one row's column, stored vs recomputed.
fn column_difference(a: &dyn arrow_array::Array, b: &dyn arrow_array::Array) -> (f64, f64, bool) {
    match (numeric(a), numeric(b)) {
        (Some(x), Some(y)) if x.len() == y.len() => {
            let (mut abs, mut rel, mut same) = (0.0f64, 0.0f64, true);
            for (p, q) in x.iter().zip(&y) {
                match (p, q) {
                    (None, None) => {}
                    (Some(p), Some(q)) if p.to_bits() == q.to_bits() => {}
                    // NaN in both places (the outputs of a failed row) is no drift.
                    (Some(p), Some(q)) if p.is_nan() && q.is_nan() => {}
                    // A NaN or an infinity against another value has no finite size, and a
                    // max over it would drop the NaN: the difference is infinite.
                    (Some(p), Some(q)) if !p.is_finite() || !q.is_finite() => {
                        same = false;
                        abs = f64::INFINITY;
                        rel = f64::INFINITY;
                    }
                    (Some(p), Some(q)) => {
                        same = false;
                        let d = (p - q).abs();
                        abs = abs.max(d);
                        rel = rel.max(if d == 0.0 { 0.0 } else { d / p.abs().max(q.abs()) });
                    }
                    _ => {
                        same = false;
                        abs = f64::INFINITY;
                        rel = f64::INFINITY;
                    }
                }
            }
            (abs, rel, same)
        }
        _ if a.to_data() == b.to_data() => (0.0, 0.0, true),
        _ => (f64::INFINITY, f64::INFINITY, false),
    }
}

/// `spot-check --random K`: re-runs K rows spread over the dataset (chosen from a fixed
/// seed) with this binary and reports, per column, the largest difference from the stored
/// rows. Stored rows are read from the shards the manifest lists (checksums checked first).
pub fn drift_check(dir: &Path, k: usize, tolerance: f64, threads: usize) -> Result<DriftReport, String> {
    use rayon::prelude::*;
    let (c, m) = load_campaign(dir)?;
    let mut indices: Vec<u64> = m.shards.iter().flat_map(|e| e.index_lo..e.index_hi).collect();
    indices.sort_unstable();
    let chosen = spread_choice(&indices, k);
    let schema = writer::schema(&c);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| e.to_string())?;
    let fresh: Vec<row::Row> = pool.install(|| chosen.par_iter().map(|&i| row::compute(&c, i).row).collect());
    let mut cols: Vec<ColumnDrift> = schema
        .fields()
        .iter()
        .filter(|f| f.name() != "wall_time_s")
        .map(|f| ColumnDrift { column: f.name().clone(), max_abs: 0.0, max_rel: 0.0, rows_differing: 0 })
        .collect();
    let mut ok_rows = 0;
    for (i, r) in chosen.iter().zip(&fresh) {
        let e = m.shards.iter().find(|e| (e.index_lo..e.index_hi).contains(i)).ok_or("index not in any shard")?;
        let path = dir.join(&e.file);
        let sha = manifest::file_sha256(&path).map_err(|err| format!("{}: {err}", e.file))?;
        if sha != e.sha256 {
            return Err(format!(
                "{}: SHA-256 {sha} differs from the manifest's {} (run `morphgen validate`)",
                e.file, e.sha256
            ));
        }
        let stored = stored_row(&c, &path, *i)?;
        if stored.column_by_name("status").and_then(|a| a.as_string_opt::<i32>()).is_some_and(|a| a.value(0) == "ok") {
            ok_rows += 1;
        }
        let recomputed = writer::batch(&c, &schema, std::slice::from_ref(r))?;
        for cd in cols.iter_mut() {
            let a = stored.column_by_name(&cd.column).ok_or_else(|| format!("{}: no column {}", e.file, cd.column))?;
            let b = recomputed.column_by_name(&cd.column).ok_or("recomputed row lacks a column")?;
            let (abs, rel, same) = column_difference(a.as_ref(), b.as_ref());
            if !same {
                cd.rows_differing += 1;
                cd.max_abs = cd.max_abs.max(abs);
                cd.max_rel = cd.max_rel.max(rel);
            }
        }
    }
    Ok(DriftReport { indices: chosen, ok_rows, tolerance, columns: cols })
}

/// The record batches of one shard file, each error naming the file; a shard whose
/// columns are not the ones this build writes for `c` is refused before any is read.
fn shard_batches<'a>(
    c: &Campaign,
    path: &'a Path,
) -> Result<impl Iterator<Item = Result<arrow_array::RecordBatch, String>> + 'a, String> {
    let unreadable = move |e: &dyn std::fmt::Display| format!("{}: unreadable Parquet: {e}", path.display());
    let f = std::fs::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let b = ParquetRecordBatchReaderBuilder::try_new(f).map_err(|e| unreadable(&e))?;
    if let Some(why) = writer::schema_difference(c, b.schema()) {
        return Err(format!(
            "{}: schema differs from the campaign's: {why}; `morphgen validate` lists every damaged shard, `generate --resume` recomputes them",
            path.display()
        ));
    }
    let reader = b.build().map_err(|e| unreadable(&e))?;
    Ok(reader.map(move |b| b.map_err(|e| unreadable(&e))))
}

/// The row of `index` in one shard file, as a one-row batch.
fn stored_row(c: &Campaign, path: &Path, index: u64) -> Result<arrow_array::RecordBatch, String> {
    for batch in shard_batches(c, path)? {
        let batch = batch?;
        let idx = batch
            .column_by_name("index")
            .and_then(|a| a.as_primitive_opt::<UInt64Type>())
            .ok_or_else(|| format!("{}: no u64 column index", path.display()))?;
        if let Some(pos) = idx.values().iter().position(|&v| v == index) {
            return Ok(batch.slice(pos, 1));
        }
    }
    Err(format!("{}: holds no row with index {index}", path.display()))
}

#[cfg(test)]
mod drift_tests {
    use super::*;

    #[test]
    fn random_rows_are_spread_and_fixed() {
        let idx: Vec<u64> = (0..1000).collect();
        let a = spread_choice(&idx, 10);
        assert_eq!(a, spread_choice(&idx, 10), "the choice depends on nothing but the indices");
        for (j, i) in a.iter().enumerate() {
            assert!((j as u64 * 100..(j as u64 + 1) * 100).contains(i), "{a:?}");
        }
        assert_eq!(spread_choice(&idx[..3], 10), vec![0, 1, 2]);
    }

    #[test]
    fn differences_are_absolute_and_relative() {
        use arrow_array::Float64Array;
        let a = Float64Array::from(vec![Some(1.0), Some(2.0), None]);
        let b = Float64Array::from(vec![Some(1.0), Some(2.002), None]);
        let (abs, rel, same) = column_difference(&a, &b);
        assert!(!same && (abs - 0.002).abs() < 1e-12 && (rel - 0.002 / 2.002).abs() < 1e-12, "{abs} {rel}");
        assert_eq!(column_difference(&a, &a), (0.0, 0.0, true));
        let c = Float64Array::from(vec![Some(1.0), Some(2.0), Some(0.0)]);
        assert_eq!(column_difference(&a, &c), (f64::INFINITY, f64::INFINITY, false));
        // NaN or an infinity against a number, or infinities of opposite sign, are a
        // drift of infinite size; NaN against NaN in the same place is none.
        let num = |v: f64| Float64Array::from(vec![Some(1.0), Some(v)]);
        for (x, y) in [(f64::NAN, 2.0), (2.0, f64::NAN), (f64::INFINITY, 2.0), (f64::INFINITY, f64::NEG_INFINITY)] {
            assert_eq!(column_difference(&num(x), &num(y)), (f64::INFINITY, f64::INFINITY, false), "{x} vs {y}");
        }
        assert_eq!(column_difference(&num(f64::NAN), &num(f64::NAN)), (0.0, 0.0, true));
        assert_eq!(column_difference(&num(f64::INFINITY), &num(f64::INFINITY)), (0.0, 0.0, true));
        let s = arrow_array::StringArray::from(vec!["ok"]);
        let t = arrow_array::StringArray::from(vec!["failed"]);
        assert!(!column_difference(&s, &t).2 && column_difference(&s, &s).2);
    }
}
