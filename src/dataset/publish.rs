//! The dataset card (README.md: what was sampled, the outputs, the failures, the
//! pictures) and what lets ML tools read a dataset folder with no further arguments: the
//! Hugging Face YAML front matter of the card (`datasets.load_dataset(DIR)` finds the
//! shards and their features) and `croissant.json`, a Croissant 1.0 JSON-LD description of
//! the columns (with units), the files (with SHA-256) and the record set. The front matter
//! and `croissant.json` follow from the campaign's schema and the manifest's shard entries
//! only, so identical rows give identical files.

use super::campaign::Campaign;
use super::design::Distribution;
use super::manifest::{CROISSANT, ShardEntry};
use super::pictures::Picture;
use super::stats::DatasetStats;
use crate::atomic::write_atomic;
use arrow_schema::{DataType, Field, Schema};
use serde_json::{Value, json};
use std::fmt::Write;

/// The name of the one record set of `croissant.json`: one record per row.
pub const RECORD_SET: &str = "rows";

/// The `datasets` feature type of an arrow type as YAML lines below `- name: …`, or why
/// there is none.
fn hf_feature(dt: &DataType) -> Result<Vec<String>, String> {
    let scalar = |dt: &DataType| -> Result<&'static str, String> {
        Ok(match dt {
            DataType::UInt64 => "uint64",
            DataType::Int64 => "int64",
            DataType::Int8 => "int8",
            DataType::Float64 => "float64",
            DataType::Utf8 => "string",
            DataType::Boolean => "bool",
            other => return Err(format!("no Hugging Face feature type for {other}")),
        })
    };
    Ok(match dt {
        // A fixed length is part of the feature, so the Parquet type and the feature agree
        // (datasets maps List(…, length = n) to fixed_size_list<…, n>).
        DataType::FixedSizeList(item, n) => {
            vec![format!("list: {}", scalar(item.data_type())?), format!("length: {n}")]
        }
        DataType::List(item) => vec![format!("list: {}", scalar(item.data_type())?)],
        other => vec![format!("dtype: {}", scalar(other)?)],
    })
}

/// The card's YAML front matter: one config `default` whose data files are the shards, and
/// the features of every column (a voxel map or a shape array is its flat fixed-size list,
/// as stored; the field metadata `shape` says how to reshape it).
pub fn front_matter(schema: &Schema) -> Result<String, String> {
    let mut s = String::from(
        "---\nconfigs:\n- config_name: default\n  data_files: shards/*.parquet\ndataset_info:\n  features:\n",
    );
    for f in schema.fields() {
        let lines = hf_feature(f.data_type()).map_err(|e| format!("column {}: {e}", f.name()))?;
        // JSON strings are YAML double-quoted scalars: any column name is safe.
        let _ = writeln!(s, "  - name: {}", Value::String(f.name().clone()));
        for l in lines {
            let _ = writeln!(s, "    {l}");
        }
    }
    s.push_str("---\n\n");
    Ok(s)
}

/// Croissant's data type of an arrow scalar type.
fn cr_type(dt: &DataType) -> Result<&'static str, String> {
    Ok(match dt {
        DataType::UInt64 | DataType::Int64 | DataType::Int8 => "sc:Integer",
        DataType::Float64 => "sc:Float",
        DataType::Utf8 => "sc:Text",
        DataType::Boolean => "sc:Boolean",
        other => return Err(format!("no Croissant data type for {other}")),
    })
}

fn meta<'a>(f: &'a Field, key: &str) -> Option<&'a str> {
    f.metadata().get(key).map(|s| s.as_str())
}

/// One `cr:Field` of the record set: its data type, and for a list column `repeated` with
/// a description of what the list holds (Croissant 1.0 has no fixed length or shape, so the
/// description states them); the unit, role and documentation from the field metadata.
fn cr_field(f: &Field) -> Result<Value, String> {
    let name = f.name();
    let (item, repeated) = match f.data_type() {
        DataType::FixedSizeList(item, _) | DataType::List(item) => (item.data_type(), true),
        other => (other, false),
    };
    let dtype = cr_type(item).map_err(|e| format!("column {name}: {e}"))?;
    let mut parts: Vec<String> = Vec::new();
    if let Some(d) = meta(f, "doc").filter(|d| !d.is_empty()) {
        parts.push(d.trim_end_matches('.').to_string());
    }
    if let Some(r) = meta(f, "role") {
        parts.push(format!("role: {r}"));
    }
    match f.data_type() {
        DataType::FixedSizeList(item, n) => {
            let ty = if *item.data_type() == DataType::Int8 { "int8" } else { "float64" };
            let mut what = format!("a fixed-size list of {n} {ty} values per row");
            if let Some(shape) = meta(f, "shape") {
                let layout = meta(f, "layout").unwrap_or("row-major");
                what.push_str(&format!(", an array of shape {shape} stored flat ({layout})"));
            }
            if let Some(axes) = meta(f, "axes") {
                what.push_str(&format!("; axes: {axes}"));
            }
            parts.push(what);
        }
        DataType::List(_) => parts.push("a list of values per row (its length may vary)".into()),
        _ => {}
    }
    if let Some(a) = meta(f, "alphabet") {
        let codes: Vec<String> = a.chars().enumerate().map(|(k, ch)| format!("{k} = {ch}")).collect();
        parts.push(format!("codes: {}", codes.join(", ")));
    }
    if let Some(r) = meta(f, "range").filter(|r| !r.is_empty()) {
        parts.push(format!("allowed: {r}"));
    }
    if let Some(v) = meta(f, "values") {
        parts.push(format!("one of: {v}"));
    }
    if f.is_nullable() {
        parts.push("null on a failed row".into());
    }
    let unit = meta(f, "unit").filter(|u| !u.is_empty());
    if let Some(u) = unit {
        parts.push(format!("unit: {u}"));
    }
    let mut v = json!({
        "@type": "cr:Field",
        "@id": format!("{RECORD_SET}/{name}"),
        "name": name,
        "description": parts.join("; "),
        "dataType": dtype,
        "source": { "fileSet": { "@id": "shards" }, "extract": { "column": name } },
    });
    if repeated {
        v["repeated"] = Value::Bool(true);
    }
    if let Some(u) = unit {
        // schema.org's unit of a value, for tools that read units without parsing text.
        v["unitText"] = Value::String(u.to_string());
    }
    Ok(v)
}

/// The Croissant 1.0 JSON-LD of a dataset folder holding `shards` (its manifest's entries,
/// in index order): the shard files with their SHA-256, the file set they form, and one
/// record set whose fields are the columns.
pub fn croissant(
    c: &Campaign,
    schema: &Schema,
    shards: &[ShardEntry],
    cluster_shard: Option<&str>,
) -> Result<Value, String> {
    let context = json!({
        "@language": "en",
        "@vocab": "https://schema.org/",
        "citeAs": "cr:citeAs",
        "column": "cr:column",
        "conformsTo": "dct:conformsTo",
        "cr": "http://mlcommons.org/croissant/",
        "rai": "http://mlcommons.org/croissant/RAI/",
        "data": { "@id": "cr:data", "@type": "@json" },
        "dataType": { "@id": "cr:dataType", "@type": "@vocab" },
        "dct": "http://purl.org/dc/terms/",
        "equivalentProperty": "cr:equivalentProperty",
        "examples": { "@id": "cr:examples", "@type": "@json" },
        "extract": "cr:extract",
        "field": "cr:field",
        "fileProperty": "cr:fileProperty",
        "fileObject": "cr:fileObject",
        "fileSet": "cr:fileSet",
        "format": "cr:format",
        "includes": "cr:includes",
        "isLiveDataset": "cr:isLiveDataset",
        "jsonPath": "cr:jsonPath",
        "key": "cr:key",
        "md5": "cr:md5",
        "parentField": "cr:parentField",
        "path": "cr:path",
        "recordSet": "cr:recordSet",
        "references": "cr:references",
        "regex": "cr:regex",
        "repeated": "cr:repeated",
        "replace": "cr:replace",
        "samplingRate": "cr:samplingRate",
        "sc": "https://schema.org/",
        "separator": "cr:separator",
        "source": "cr:source",
        "subField": "cr:subField",
        "transform": "cr:transform",
    });
    let mut distribution: Vec<Value> = shards
        .iter()
        .map(|e| {
            json!({
                "@type": "cr:FileObject",
                "@id": e.file,
                "name": e.file,
                "description": format!("rows {} to {} ({} failed)", e.index_lo, e.index_hi.saturating_sub(1), e.failed),
                "contentUrl": e.file,
                "encodingFormat": "application/x-parquet",
                "sha256": e.sha256,
            })
        })
        .collect();
    distribution.push(json!({
        "@type": "cr:FileSet",
        "@id": "shards",
        "name": "shards",
        "description": "The Parquet shards, one row per sample, in index order by file name.",
        "encodingFormat": "application/x-parquet",
        "includes": "shards/*.parquet",
    }));
    let fields = schema.fields().iter().map(|f| cr_field(f)).collect::<Result<Vec<_>, _>>()?;
    let rows: u64 = shards.iter().map(|e| e.rows).sum();
    let part = cluster_shard
        .map_or(String::new(), |cs| format!(" This folder is cluster shard {cs}: it holds only part of the campaign."));
    Ok(json!({
        "@context": context,
        "@type": "sc:Dataset",
        "conformsTo": "http://mlcommons.org/croissant/1.0",
        "name": format!("morphgen-{}", c.scene.name()),
        "description": format!(
            "morphgen dataset of scene {}: {}. {rows} rows, one per sample of a {:?} design (campaign seed {}).{part} Written by morphgen {}; the campaign is campaign.toml; row counts, index ranges and checksums are in manifest.json. No license is stated: the data's owner chooses one.",
            c.scene.name(),
            c.scene.about().trim_end_matches('.'),
            c.design,
            c.seed,
            env!("CARGO_PKG_VERSION")
        ),
        "url": "README.md",
        "version": format!("{}.0.0", super::writer::SCHEMA_VERSION),
        "keywords": ["simulation", "finite elements", "programmable polymers", c.scene.name()],
        "distribution": distribution,
        "recordSet": [{
            "@type": "cr:RecordSet",
            "@id": RECORD_SET,
            "name": RECORD_SET,
            "description": "One record per sample; `index` is its key.",
            "key": { "@id": format!("{RECORD_SET}/index") },
            "field": fields,
        }],
    }))
}

/// `croissant.json` as written: pretty JSON with a final newline.
pub fn croissant_text(c: &Campaign, shards: &[ShardEntry], cluster_shard: Option<&str>) -> Result<String, String> {
    let schema = super::writer::schema(c);
    let v = croissant(c, &schema, shards, cluster_shard)?;
    serde_json::to_string_pretty(&v).map(|s| s + "\n").map_err(|e| e.to_string())
}

/// Writes the card (front matter, then `body`) and `croissant.json` into `dir`, each
/// atomically; `shards` are the manifest's entries in index order.
pub fn write_card(
    dir: &std::path::Path,
    c: &Campaign,
    body: &str,
    shards: &[ShardEntry],
    cluster_shard: Option<&str>,
) -> Result<(), String> {
    let card = format!("{}{body}", front_matter(&super::writer::schema(c))?);
    write_atomic(&dir.join("README.md"), card.as_bytes())?;
    write_atomic(&dir.join(CROISSANT), croissant_text(c, shards, cluster_shard)?.as_bytes())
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
