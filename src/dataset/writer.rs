//! Parquet shards: the arrow schema of a campaign and the shard writer.
//!
//! One row per sample: index, seed, split, every scene parameter as its own column (unit
//! in the field metadata), status, reason and its class, the scalar outputs, each stored curve
//! column as FixedSizeList<Float64, points> (the shape is in the type), solver statistics
//! and wall time. zstd, byte-stream-split and no dictionary on floating-point columns,
//! small row groups for random access, campaign TOML (without a design table's rows), its
//! checksum and versions in the file metadata.

use super::campaign::Campaign;
use super::row::Row;
use crate::params::{Kind, Value};
use arrow_array::builder::{
    BooleanBuilder, FixedSizeListBuilder, Float64Builder, Int8Builder, Int64Builder, ListBuilder, StringBuilder,
    UInt64Builder,
};
use arrow_array::{ArrayRef, RecordBatch};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::{ArrowSchemaConverter, ArrowWriter};
use parquet::basic::{Compression, Encoding, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::schema::types::ColumnPath;
use std::collections::HashMap;
use std::io::Write;
use std::path::Path;
use std::sync::Arc;

/// The shard layout: 1 scalars, curves and fields; 2 adds `reason_class`, the `array.*`
/// columns and voxel maps as int8 codes, with units and shapes in the column metadata.
/// Rows of two layouts are never mixed in one dataset (`--resume` and `merge` refuse).
pub const SCHEMA_VERSION: &str = "2";

/// Column name of a stored curve column.
pub fn curve_column(curve: &str, column: &str) -> String {
    format!("curve.{curve}.{column}")
}

pub fn field_column(name: &str) -> String {
    format!("field.{name}")
}

pub fn array_column(name: &str) -> String {
    format!("array.{name}")
}

pub fn scalar_column(name: &str) -> String {
    format!("out.{name}")
}

fn meta(pairs: &[(&str, String)]) -> HashMap<String, String> {
    pairs.iter().map(|(k, v)| (k.to_string(), v.clone())).collect()
}

pub fn schema(c: &Campaign) -> Arc<Schema> {
    let mut fields = vec![
        Field::new("index", DataType::UInt64, false),
        Field::new("seed", DataType::UInt64, false),
        Field::new("split", DataType::Utf8, false),
    ];
    for s in &c.specs {
        let dt = match &s.kind {
            Kind::Real { .. } => DataType::Float64,
            Kind::Integer { .. } => DataType::Int64,
            Kind::Choice(_) => DataType::Utf8,
            Kind::Bool => DataType::Boolean,
            Kind::RealList { .. } => DataType::List(Arc::new(Field::new("item", DataType::Float64, true))),
            Kind::Pattern { .. } => DataType::List(Arc::new(Field::new("item", DataType::Utf8, true))),
            Kind::Codes { .. } => {
                DataType::FixedSizeList(Arc::new(Field::new("item", DataType::Int8, false)), c.grid_len(s) as i32)
            }
            Kind::RealGrid { .. } => {
                DataType::FixedSizeList(Arc::new(Field::new("item", DataType::Float64, false)), c.grid_len(s) as i32)
            }
        };
        let mut m = meta(&[
            ("unit", s.unit().si().to_string()),
            ("role", if c.is_sampled(s.key) { "sampled input" } else { "fixed input" }.to_string()),
            ("range", s.range()),
            ("doc", s.doc.to_string()),
        ]);
        if let Some(keys) = s.grid_shape() {
            // Readers reshape the flat list with these (row-major, row 0 at y = 0).
            let (rows, cols) = c.base.grid_dims(keys);
            m.insert("shape".into(), format!("[{rows}, {cols}]"));
            m.insert("layout".into(), "row-major, row 0 = bottom layer (y = 0), column 0 at x = 0".into());
            if let Kind::Codes { alphabet, .. } = s.kind {
                m.insert("alphabet".into(), alphabet.into());
            }
        }
        // A map left empty (the scene's stand-in applies) is null.
        fields.push(Field::new(s.key, dt, s.grid_shape().is_some()).with_metadata(m));
    }
    fields.push(Field::new("status", DataType::Utf8, false));
    fields.push(Field::new("reason", DataType::Utf8, true));
    fields.push(Field::new("reason_class", DataType::Utf8, true).with_metadata(meta(&[(
        "values",
        crate::fe::stepping::ReasonClass::ALL.iter().map(|c| c.as_str()).collect::<Vec<_>>().join(", "),
    )])));
    let unit = |name: &str| crate::scene::units::of(name).map(|u| ("unit", u.to_string()));
    for name in &c.scalars {
        let m: Vec<(&str, String)> = std::iter::once(("role", "output".into())).chain(unit(name)).collect();
        fields.push(Field::new(scalar_column(name), DataType::Float64, true).with_metadata(meta(&m)));
    }
    for co in &c.curves {
        for col in &co.columns {
            let item = Arc::new(Field::new("item", DataType::Float64, false));
            fields.push(
                Field::new(curve_column(&co.name, col), DataType::FixedSizeList(item, co.points as i32), true)
                    .with_metadata(meta(
                        &[("role", "output curve".into()), ("points", co.points.to_string())]
                            .into_iter()
                            .chain(unit(col))
                            .collect::<Vec<_>>(),
                    )),
            );
        }
    }
    for f in &c.fields {
        let item = Arc::new(Field::new("item", DataType::Float64, false));
        fields.push(
            Field::new(field_column(&f.name), DataType::FixedSizeList(item, f.len as i32), true).with_metadata(meta(
                &[("role", "output field".into()), ("snapshot", f.snapshot.to_string())]
                    .into_iter()
                    .chain(unit(&f.name))
                    .collect::<Vec<_>>(),
            )),
        );
    }
    for a in &c.arrays {
        let item = Arc::new(Field::new("item", DataType::Float64, false));
        let shape = a.shape.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(", ");
        fields.push(
            Field::new(array_column(a.decl.name), DataType::FixedSizeList(item, a.values() as i32), true)
                .with_metadata(meta(&[
                    ("role", "output array".into()),
                    ("shape", format!("[{shape}]")),
                    ("unit", a.decl.unit.into()),
                    ("axes", a.decl.axes.into()),
                    ("doc", a.decl.doc.into()),
                ])),
        );
    }
    for n in ["steps", "newton_iterations", "cutbacks"] {
        fields.push(Field::new(n, DataType::UInt64, false));
    }
    fields.push(Field::new("final_residual", DataType::Float64, false));
    // The one column that differs between identical reruns.
    fields.push(
        Field::new("wall_time_s", DataType::Float64, false)
            .with_metadata(meta(&[("role", "timing (not reproducible)".into())])),
    );
    Arc::new(Schema::new(fields))
}

/// Whether two column types hold the same values: list lengths and item types are
/// compared, the names, nullability and metadata of list items are not (other writers
/// name and flag them differently).
fn same_layout(a: &DataType, b: &DataType) -> bool {
    match (a, b) {
        (DataType::FixedSizeList(x, n), DataType::FixedSizeList(y, m)) => {
            n == m && same_layout(x.data_type(), y.data_type())
        }
        (DataType::List(x), DataType::List(y)) => same_layout(x.data_type(), y.data_type()),
        _ => a == b,
    }
}

/// How a shard's columns differ from the ones this build writes for campaign `c` (name,
/// order and type of each column); `None` when they match. Readers check it before any
/// cast or index, so a shard whose columns were rewritten (another string layout, a
/// dictionary, a shorter or float32 list, a signed index) is reported, never a panic.
pub fn schema_difference(c: &Campaign, have: &Schema) -> Option<String> {
    let want = schema(c);
    for (i, w) in want.fields().iter().enumerate() {
        let Some(h) = have.fields().get(i) else {
            return Some(format!(
                "column `{}` is missing (the shard has {} columns, this campaign writes {})",
                w.name(),
                have.fields().len(),
                want.fields().len()
            ));
        };
        if h.name() != w.name() {
            return Some(format!("column {i} is `{}`, this campaign writes `{}` there", h.name(), w.name()));
        }
        if !same_layout(h.data_type(), w.data_type()) {
            return Some(format!("column `{}` is {}, this campaign writes {}", w.name(), h.data_type(), w.data_type()));
        }
    }
    have.fields().get(want.fields().len()).map(|h| {
        format!(
            "column `{}` is not one this campaign writes (the shard has {} columns, this campaign {})",
            h.name(),
            have.fields().len(),
            want.fields().len()
        )
    })
}

pub fn batch(c: &Campaign, schema: &Arc<Schema>, rows: &[Row]) -> Result<RecordBatch, String> {
    let mut cols: Vec<ArrayRef> = Vec::new();
    let mut u = UInt64Builder::new();
    rows.iter().for_each(|r| u.append_value(r.index));
    cols.push(Arc::new(u.finish()));
    let mut u = UInt64Builder::new();
    rows.iter().for_each(|r| u.append_value(r.seed));
    cols.push(Arc::new(u.finish()));
    let mut s = StringBuilder::new();
    rows.iter().for_each(|r| s.append_value(r.split));
    cols.push(Arc::new(s.finish()));
    for spec in &c.specs {
        let get = |r: &Row| r.params.values.get(spec.key).cloned();
        let arr: ArrayRef = match &spec.kind {
            Kind::Real { .. } => {
                let mut b = Float64Builder::new();
                for r in rows {
                    b.append_value(match get(r) {
                        Some(Value::Real(x)) => x,
                        _ => return Err(format!("row {}: {} is not a real", r.index, spec.key)),
                    });
                }
                Arc::new(b.finish())
            }
            Kind::Integer { .. } => {
                let mut b = Int64Builder::new();
                for r in rows {
                    b.append_value(match get(r) {
                        Some(Value::Integer(x)) => x,
                        _ => return Err(format!("row {}: {} is not an integer", r.index, spec.key)),
                    });
                }
                Arc::new(b.finish())
            }
            Kind::Choice(_) => {
                let mut b = StringBuilder::new();
                for r in rows {
                    match get(r) {
                        Some(Value::Text(x)) => b.append_value(x),
                        _ => return Err(format!("row {}: {} is not a string", r.index, spec.key)),
                    }
                }
                Arc::new(b.finish())
            }
            Kind::Bool => {
                let mut b = BooleanBuilder::new();
                for r in rows {
                    b.append_value(matches!(get(r), Some(Value::Bool(true))));
                }
                Arc::new(b.finish())
            }
            Kind::RealList { .. } => {
                let mut b = ListBuilder::new(Float64Builder::new());
                for r in rows {
                    if let Some(Value::RealList(v)) = get(r) {
                        b.values().append_slice(&v);
                    }
                    b.append(true);
                }
                Arc::new(b.finish())
            }
            Kind::Codes { alphabet, .. } => {
                let len = c.grid_len(spec);
                let item = Arc::new(Field::new("item", DataType::Int8, false));
                let mut b = FixedSizeListBuilder::new(Int8Builder::new(), len as i32).with_field(item);
                for r in rows {
                    let v = match get(r) {
                        Some(Value::TextList(v)) => v,
                        _ => return Err(format!("row {}: {} is not a voxel map", r.index, spec.key)),
                    };
                    let codes: Vec<i8> = v
                        .iter()
                        .flat_map(|row| row.chars())
                        .filter_map(|ch| alphabet.find(ch).map(|k| k as i8))
                        .collect();
                    if codes.is_empty() {
                        b.values().append_slice(&vec![0; len]);
                        b.append(false);
                    } else if codes.len() == len {
                        b.values().append_slice(&codes);
                        b.append(true);
                    } else {
                        return Err(format!(
                            "row {}: {} has {} voxels, the campaign {len}",
                            r.index,
                            spec.key,
                            codes.len()
                        ));
                    }
                }
                Arc::new(b.finish())
            }
            Kind::RealGrid { .. } => {
                let len = c.grid_len(spec);
                let mut vals = Vec::with_capacity(rows.len());
                for r in rows {
                    match get(r) {
                        Some(Value::RealList(v)) if v.is_empty() => vals.push(None),
                        Some(Value::RealList(v)) if v.len() == len => vals.push(Some(v)),
                        _ => return Err(format!("row {}: {} is not a list of {len} values", r.index, spec.key)),
                    }
                }
                fixed_list(vals.iter().map(|v| v.as_deref()), len)
            }
            Kind::Pattern { .. } => {
                let mut b = ListBuilder::new(StringBuilder::new());
                for r in rows {
                    if let Some(Value::TextList(v)) = get(r) {
                        for x in v {
                            b.values().append_value(x);
                        }
                    }
                    b.append(true);
                }
                Arc::new(b.finish())
            }
        };
        cols.push(arr);
    }
    let mut s = StringBuilder::new();
    rows.iter().for_each(|r| s.append_value(r.status));
    cols.push(Arc::new(s.finish()));
    let mut s = StringBuilder::new();
    rows.iter().for_each(|r| s.append_option(r.reason.as_deref()));
    cols.push(Arc::new(s.finish()));
    let mut s = StringBuilder::new();
    rows.iter().for_each(|r| s.append_option(r.reason_class.map(|c| c.as_str())));
    cols.push(Arc::new(s.finish()));
    for i in 0..c.scalars.len() {
        let mut b = Float64Builder::new();
        rows.iter().for_each(|r| b.append_option(r.scalars[i]));
        cols.push(Arc::new(b.finish()));
    }
    let mut k = 0;
    for co in &c.curves {
        for _ in &co.columns {
            cols.push(fixed_list(rows.iter().map(|r| r.curves[k].as_deref()), co.points));
            k += 1;
        }
    }
    for (i, f) in c.fields.iter().enumerate() {
        cols.push(fixed_list(rows.iter().map(|r| r.fields[i].as_deref()), f.len));
    }
    for (i, a) in c.arrays.iter().enumerate() {
        cols.push(fixed_list(rows.iter().map(|r| r.arrays[i].as_deref()), a.values()));
    }
    for f in [|r: &Row| r.steps, |r: &Row| r.newton_iterations, |r: &Row| r.cutbacks] {
        let mut b = UInt64Builder::new();
        rows.iter().for_each(|r| b.append_value(f(r)));
        cols.push(Arc::new(b.finish()));
    }
    for f in [|r: &Row| r.final_residual, |r: &Row| r.wall_time_s] {
        let mut b = Float64Builder::new();
        rows.iter().for_each(|r| b.append_value(f(r)));
        cols.push(Arc::new(b.finish()));
    }
    RecordBatch::try_new(schema.clone(), cols).map_err(|e| format!("building the record batch: {e}"))
}

/// FixedSizeList<Float64, len> column; a null slot still owns `len` child values.
fn fixed_list<'a>(values: impl Iterator<Item = Option<&'a [f64]>>, len: usize) -> ArrayRef {
    let item = Arc::new(Field::new("item", DataType::Float64, false));
    let mut b = FixedSizeListBuilder::new(Float64Builder::new(), len as i32).with_field(item);
    for v in values {
        match v {
            Some(v) => {
                b.values().append_slice(v);
                b.append(true);
            }
            None => {
                b.values().append_slice(&vec![0.0; len]);
                b.append(false);
            }
        }
    }
    Arc::new(b.finish())
}

/// File metadata keys: the SHA-256 of the campaign text and its identity (the same while
/// the dataset grows).
const CAMPAIGN_SHA256: &str = "morphgen.campaign_sha256";
const CAMPAIGN_IDENTITY: &str = "morphgen.campaign_identity";

/// Whether the shard file at `path` can be reused as rows of campaign `c`: its columns are
/// the ones this build writes for `c`, and its own metadata names `c` — the same campaign
/// text, or the same identity where the rows do not depend on the sample count (a grown
/// `iid` or `sobol` dataset). A shard copied from another campaign is refused even when a
/// manifest vouches for its bytes.
pub fn check_reusable(c: &Campaign, path: &Path) -> Result<(), String> {
    let f = std::fs::File::open(path).map_err(|e| format!("cannot read it ({e})"))?;
    let b = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f)
        .map_err(|e| format!("unreadable Parquet: {e}"))?;
    if let Some(why) = schema_difference(c, b.schema()) {
        return Err(format!("its columns are not this campaign's: {why}"));
    }
    campaign_difference(c, b.schema().metadata())
}

/// Whether a shard's metadata `kv` (the file's key-value metadata, as the arrow reader
/// gives it with the schema: a file rewritten by an arrow writer keeps it that way) names
/// campaign `c` (see [`check_reusable`]).
pub fn campaign_difference(c: &Campaign, kv: &arrow_schema::Metadata) -> Result<(), String> {
    let get = |k: &str| kv.get(k).map(String::as_str);
    // Shards of older builds record only the campaign text (all of it).
    let text = get("morphgen.campaign");
    let sha =
        get(CAMPAIGN_SHA256).map(String::from).or_else(|| text.map(|t| super::manifest::sha256_hex(t.as_bytes())));
    let Some(sha) = sha else {
        return Err("its metadata records no campaign".into());
    };
    if sha == c.sha256 {
        return Ok(());
    }
    use super::design::Design;
    if matches!(c.design, Design::Iid | Design::Sobol) {
        let identity = match get(CAMPAIGN_IDENTITY) {
            Some(i) => Some(i.to_string()),
            None => text.and_then(|t| super::manifest::campaign_identity(t).ok()),
        };
        if identity.as_deref() == Some(c.identity.as_str()) {
            return Ok(());
        }
    }
    Err(format!(
        "its metadata records another campaign (sha256 {}…), not this one ({}…)",
        &sha[..sha.len().min(12)],
        &c.sha256[..12]
    ))
}

pub fn properties(
    c: &Campaign,
    schema: &Schema,
    prov: Option<&crate::build_info::Provenance>,
) -> Result<WriterProperties, String> {
    let mut kv = vec![
        KeyValue::new("morphgen.version".into(), env!("CARGO_PKG_VERSION").to_string()),
        KeyValue::new("morphgen.schema_version".into(), SCHEMA_VERSION.to_string()),
        KeyValue::new("morphgen.scene".into(), c.scene.name().to_string()),
        KeyValue::new("morphgen.campaign".into(), c.shard_text.clone()),
        // Which campaign the rows are of, checked before `--resume` reuses the file.
        KeyValue::new(CAMPAIGN_SHA256.into(), c.sha256.clone()),
        KeyValue::new(CAMPAIGN_IDENTITY.into(), c.identity.clone()),
        KeyValue::new("morphgen.fidelity".into(), serde_json::to_string(&c.fidelity).map_err(|e| e.to_string())?),
    ];
    kv.extend(prov.into_iter().flat_map(|p| p.key_values()).map(|(k, v)| KeyValue::new(k, v)));
    let zstd = ZstdLevel::try_new(3).map_err(|e| e.to_string())?;
    let mut b = WriterProperties::builder()
        .set_compression(Compression::ZSTD(zstd))
        .set_max_row_group_row_count(Some(c.row_group_rows))
        .set_created_by(format!("morphgen {}", env!("CARGO_PKG_VERSION")))
        .set_key_value_metadata(Some(kv));
    let descr = ArrowSchemaConverter::new().convert(schema).map_err(|e| e.to_string())?;
    for col in descr.columns() {
        if col.physical_type() == parquet::basic::Type::DOUBLE {
            let path = ColumnPath::new(col.path().parts().to_vec());
            b = b
                .set_column_dictionary_enabled(path.clone(), false)
                .set_column_encoding(path, Encoding::BYTE_STREAM_SPLIT);
        }
    }
    Ok(b.build())
}

/// Writes `kept` (rows read back from an earlier file of this shard, written first and
/// unchanged) and then `rows` (sorted by index) to `path` via a temporary file that is
/// fsynced and renamed, then fsyncs the folder: a crash leaves either the whole shard or
/// none. `prov` goes into the file's key-value metadata, never into a row column.
pub fn write_shard(
    c: &Campaign,
    path: &Path,
    kept: &[RecordBatch],
    rows: &[Row],
    prov: Option<&crate::build_info::Provenance>,
) -> Result<(), String> {
    let _phase = crate::profile::scope(crate::profile::Phase::Write);
    let schema = schema(c);
    let mut batches = Vec::with_capacity(kept.len() + 1);
    for k in kept {
        // The schema read back carries the old file's metadata; the columns are what count.
        batches.push(
            RecordBatch::try_new(schema.clone(), k.columns().to_vec())
                .map_err(|e| format!("{}: the kept rows do not fit the campaign's schema: {e}", path.display()))?,
        );
    }
    batches.push(batch(c, &schema, rows)?);
    let props = properties(c, &schema, prov)?;
    // `.tmp` names are what a resume recognises as a killed write's leftovers.
    let tmp = path.with_extension("parquet.tmp");
    crate::atomic::replace(path, &tmp, true, |tmp| {
        let file = std::fs::File::create(tmp)?;
        let mut w = ArrowWriter::try_new(file, schema, Some(props)).map_err(std::io::Error::other)?;
        for b in &batches {
            w.write(b).map_err(std::io::Error::other)?;
        }
        w.into_inner().map_err(std::io::Error::other)?.flush()
    })
    .map_err(|e| format!("cannot write {}: {e}", path.display()))
}
