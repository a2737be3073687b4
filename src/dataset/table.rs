//! Design tables: a campaign whose samples are the rows of a CSV or Parquet file (a
//! batch of proposed designs to verify, the next round of an active-learning loop).
//!
//! The file is read once, when the campaign is parsed next to it, and its rows are kept
//! in the campaign text as a `[table]` section (cells as strings), so a dataset folder's
//! campaign.toml needs no file beside it and a changed file is a different campaign. The
//! rows are stored once, there: a shard's metadata records the campaign without them and
//! the section's SHA-256 (`Campaign::shard_text`), so shards do not grow with the table.
//!
//! Cells are written as in a dataset: reals as numbers in the key's SI unit (°C for
//! temperatures) or as a quantity with a unit ("50 degC"); voxel maps as rows joined by
//! `/`, bottom row first ("pppp/xxyy"); per-voxel and other lists as numbers separated
//! by spaces. Parquet columns may also hold the dataset's own types (a voxel map as a
//! list of codes, a per-voxel list as a list of floats).

use crate::params::{Kind, Params, Spec, Value};
use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, Int8Type, Int16Type, Int32Type, Int64Type};
use arrow_array::{Array, ArrayRef};
use arrow_schema::DataType;
use std::path::Path;

/// Columns of a morphgen dataset that are not scene parameters (ignored in a table read
/// from a dataset shard).
const DATASET_COLUMNS: &[&str] = &[
    "index",
    "seed",
    "split",
    "status",
    "reason",
    "steps",
    "newton_iterations",
    "cutbacks",
    "final_residual",
    "wall_time_s",
];

fn is_dataset_column(name: &str) -> bool {
    DATASET_COLUMNS.contains(&name) || ["out.", "curve.", "field.", "array."].iter().any(|p| name.starts_with(p))
}

/// The parsed rows: `keys[k]` takes `rows[i][k]` in sample i.
#[derive(Clone, Debug)]
pub struct DesignTable {
    pub keys: Vec<String>,
    pub rows: Vec<Vec<Value>>,
}

impl DesignTable {
    /// Sets the row's values over `base`.
    pub fn params(&self, base: &Params, index: u64) -> Result<Params, String> {
        let row = self.rows.get(index as usize).ok_or_else(|| format!("the table has no row {index}"))?;
        let mut p = base.clone();
        for (k, v) in self.keys.iter().zip(row) {
            p.values.insert(k.clone(), v.clone());
        }
        Ok(p)
    }
}

/// Rows of cell strings, as read from a table file.
pub type Cells = Vec<Vec<String>>;

/// The largest design table read, in bytes (a table of a million designs is far below).
pub const MAX_TABLE_BYTES: u64 = 256 << 20;

/// Reads the design table `path` of `[campaign] table`, relative to `dir` (the campaign
/// file's folder), into column names, rows of cell strings and the SHA-256 of its bytes.
/// Before a byte is read: the name must end in `.csv` or `.parquet`, the path must stay
/// inside `dir` (no absolute path, no `..`, no link out of it) and name a regular file of
/// at most [`MAX_TABLE_BYTES`], so neither a device nor a file elsewhere is read or
/// echoed. A Parquet list of codes becomes its map's letters, row length from `base`'s
/// shape keys.
pub fn read_file(
    dir: &Path,
    path: &str,
    specs: &[Spec],
    base: &Params,
) -> Result<(Vec<String>, Cells, String), String> {
    use std::io::Read;
    let key = format!("key `campaign.table`: value \"{path}\"");
    let inside = "allowed: a .csv or .parquet file inside the campaign file's folder, named relative to it";
    let rel = Path::new(path);
    let ext = rel.extension().and_then(|e| e.to_str()).unwrap_or("");
    if !matches!(ext, "csv" | "parquet") {
        return Err(format!("{key} is neither .csv nor .parquet; {inside}"));
    }
    if rel.is_absolute() || rel.has_root() {
        return Err(format!("{key} is an absolute path; {inside} (copy the table there)"));
    }
    if rel.components().any(|c| !matches!(c, std::path::Component::Normal(_) | std::path::Component::CurDir)) {
        return Err(format!("{key} leads out of the campaign file's folder (`..`); {inside} (copy the table there)"));
    }
    let folder = dir.canonicalize().map_err(|e| format!("{key}: cannot read the folder {}: {e}", dir.display()))?;
    let file = folder.join(rel);
    let real = file.canonicalize().map_err(|e| format!("{key}: cannot read {}: {e}", file.display()))?;
    if !real.starts_with(&folder) {
        return Err(format!("{key} is a link to a file outside the campaign file's folder; {inside}"));
    }
    let meta = std::fs::metadata(&real).map_err(|e| format!("{key}: cannot read {}: {e}", file.display()))?;
    if !meta.is_file() {
        return Err(format!("{key} is not a regular file (a device, a pipe or a folder); {inside}"));
    }
    let too_big = |n: u64| {
        format!("{key} holds {n} bytes; allowed at most {MAX_TABLE_BYTES} bytes ({} MiB)", MAX_TABLE_BYTES >> 20)
    };
    if meta.len() > MAX_TABLE_BYTES {
        return Err(too_big(meta.len()));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    std::fs::File::open(&real)
        .and_then(|f| f.take(MAX_TABLE_BYTES + 1).read_to_end(&mut bytes))
        .map_err(|e| format!("{key}: cannot read {}: {e}", file.display()))?;
    // A file that grew after its size was read.
    if bytes.len() as u64 > MAX_TABLE_BYTES {
        return Err(too_big(bytes.len() as u64));
    }
    let sha = super::manifest::sha256_hex(&bytes);
    let (header, cells) = match ext {
        "csv" => read_csv(&bytes, path)?,
        _ => read_parquet(bytes, path, specs, base)?,
    };
    Ok((header, cells, sha))
}

fn read_csv(bytes: &[u8], path: &str) -> Result<(Vec<String>, Vec<Vec<String>>), String> {
    let what = |e: &dyn std::fmt::Display| {
        format!(
            "key `campaign.table`: value \"{path}\" is not a CSV table ({e}); allowed: a header line of parameter keys, then one line of cells per design"
        )
    };
    let mut r = csv::ReaderBuilder::new().trim(csv::Trim::All).comment(Some(b'#')).from_reader(bytes);
    let header: Vec<String> = r.headers().map_err(|e| what(&e))?.iter().map(String::from).collect();
    let mut rows = Vec::new();
    for rec in r.records() {
        let rec = rec.map_err(|e| what(&e))?;
        rows.push(rec.iter().map(String::from).collect());
    }
    Ok((header, rows))
}

fn read_parquet(
    bytes: Vec<u8>,
    path: &str,
    specs: &[Spec],
    base: &Params,
) -> Result<(Vec<String>, Vec<Vec<String>>), String> {
    let ctx = |e: &dyn std::fmt::Display| format!("key `campaign.table`: value \"{path}\": {e}");
    let unreadable = |e: &dyn std::fmt::Display| {
        ctx(&format!(
            "not a readable Parquet file ({e}); allowed: a Parquet file (uncompressed, snappy or zstd) or a CSV table"
        ))
    };
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(bytes::Bytes::from(bytes))
        .map_err(|e| unreadable(&e))?
        .build()
        .map_err(|e| unreadable(&e))?;
    let mut header: Vec<String> = Vec::new();
    let mut rows: Vec<Vec<String>> = Vec::new();
    for batch in reader {
        let batch = batch.map_err(|e| unreadable(&e))?;
        if header.is_empty() {
            header = batch.schema().fields().iter().map(|f| f.name().clone()).collect();
        }
        let n0 = rows.len();
        rows.extend((0..batch.num_rows()).map(|_| Vec::with_capacity(header.len())));
        for ((name, col), field) in header.iter().zip(batch.columns()).zip(batch.schema().fields()) {
            let spec = specs.iter().find(|s| s.key == name);
            // A map written by another campaign must have this campaign's shape.
            if let (Some(stored), Some([rk, ck])) = (field.metadata().get("shape"), spec.and_then(|s| s.grid_shape())) {
                let (rows, cols) = base.grid_dims([rk, ck]);
                let want = format!("[{rows}, {cols}]");
                if *stored != want {
                    return Err(ctx(&format!(
                        "column `{name}` holds maps of shape {stored}, but {rk} × {ck} = {want}; allowed: set {rk} and {ck} in [fixed] to the table's shape"
                    )));
                }
            }
            for (i, row) in rows[n0..].iter_mut().enumerate() {
                row.push(if is_dataset_column(name) {
                    String::new()
                } else {
                    cell_of(col, i, spec, base).map_err(|e| ctx(&format!("row {}, column `{name}`: {e}", n0 + i)))?
                });
            }
        }
    }
    Ok((header, rows))
}

/// One Parquet value as a table cell.
fn cell_of(col: &ArrayRef, i: usize, spec: Option<&Spec>, base: &Params) -> Result<String, String> {
    if col.is_null(i) {
        return Ok(String::new());
    }
    Ok(match col.data_type() {
        DataType::Float64 => col.as_primitive::<Float64Type>().value(i).to_string(),
        DataType::Int64 => col.as_primitive::<Int64Type>().value(i).to_string(),
        DataType::Int32 => col.as_primitive::<Int32Type>().value(i).to_string(),
        DataType::Boolean => col.as_boolean().value(i).to_string(),
        DataType::Utf8 => col.as_string::<i32>().value(i).to_string(),
        DataType::LargeUtf8 => col.as_string::<i64>().value(i).to_string(),
        DataType::FixedSizeList(..) => list_cell(&col.as_fixed_size_list().value(i), spec, base)?,
        DataType::List(_) => list_cell(&col.as_list::<i32>().value(i), spec, base)?,
        DataType::LargeList(_) => list_cell(&col.as_list::<i64>().value(i), spec, base)?,
        t => return Err(format!("type {t} is not a parameter type")),
    })
}

/// A list value: codes of a voxel map become its letters (rows joined by `/`), numbers
/// are joined by spaces, strings by `/`.
fn list_cell(v: &ArrayRef, spec: Option<&Spec>, base: &Params) -> Result<String, String> {
    // A null item has a placeholder value underneath (code 0, 0.0) that must not be read.
    if let Some(k) = (0..v.len()).find(|&k| v.is_null(k)) {
        return Err(format!(
            "item {k} of the list is null; allowed: a value at every position (a code for every voxel of a map)"
        ));
    }
    let ints: Option<Vec<i64>> = match v.data_type() {
        DataType::Int8 => Some(v.as_primitive::<Int8Type>().values().iter().map(|x| *x as i64).collect()),
        DataType::Int16 => Some(v.as_primitive::<Int16Type>().values().iter().map(|x| *x as i64).collect()),
        DataType::Int32 => Some(v.as_primitive::<Int32Type>().values().iter().map(|x| *x as i64).collect()),
        DataType::Int64 => Some(v.as_primitive::<Int64Type>().values().to_vec()),
        _ => None,
    };
    if let Some(codes) = ints {
        let Some(Spec { kind: Kind::Codes { alphabet, shape, .. }, .. }) = spec else {
            return Err("a list of integers is read only as the codes of a voxel map".into());
        };
        let letters: Vec<char> = alphabet.chars().collect();
        let cols = base.integer(shape[1]).max(1) as usize;
        let mut s = String::new();
        for (k, c) in codes.iter().enumerate() {
            let letter = usize::try_from(*c).ok().and_then(|c| letters.get(c)).ok_or_else(|| {
                format!("code {c} is not a letter of \"{alphabet}\"; allowed 0 to {}", letters.len() - 1)
            })?;
            if k > 0 && k % cols == 0 {
                s.push('/');
            }
            s.push(*letter);
        }
        return Ok(s);
    }
    match v.data_type() {
        DataType::Float64 => {
            Ok(v.as_primitive::<Float64Type>().values().iter().map(|x| x.to_string()).collect::<Vec<_>>().join(" "))
        }
        DataType::Utf8 => {
            let a = v.as_string::<i32>();
            Ok((0..a.len()).map(|k| a.value(k)).collect::<Vec<_>>().join("/"))
        }
        t => Err(format!("a list of {t} is not a parameter type")),
    }
}

/// A number in the spec's SI unit as the TOML value its spec reads.
fn number(spec: &Spec, x: &str) -> Result<toml::Value, String> {
    let unit = spec.unit();
    if unit == crate::params::Unit::None {
        let v: f64 = x.parse().map_err(|_| format!("key `{}`: value \"{x}\" is not a number", spec.key))?;
        return Ok(toml::Value::Float(v));
    }
    if x.parse::<f64>().is_ok() {
        Ok(toml::Value::String(format!("{x} {}", unit.si())))
    } else {
        Ok(toml::Value::String(x.to_string()))
    }
}

/// Reads one cell against its spec (units and range checked as in a config).
pub fn cell_value(spec: &Spec, cell: &str) -> Result<Value, String> {
    let item = match &spec.kind {
        Kind::Real { .. } => number(spec, cell)?,
        Kind::Integer { .. } => toml::Value::Integer(
            cell.parse().map_err(|_| format!("key `{}`: value \"{cell}\" is not an integer", spec.key))?,
        ),
        Kind::Choice(_) => toml::Value::String(cell.to_string()),
        Kind::Bool => toml::Value::Boolean(match cell {
            "true" => true,
            "false" => false,
            _ => return Err(format!("key `{}`: value \"{cell}\" is not true or false", spec.key)),
        }),
        Kind::Codes { .. } | Kind::Pattern { .. } => toml::Value::Array(
            cell.split('/').map(str::trim).filter(|r| !r.is_empty()).map(|r| toml::Value::String(r.into())).collect(),
        ),
        Kind::RealList { .. } | Kind::RealGrid { .. } => toml::Value::Array(
            cell.split(|c: char| c.is_whitespace() || c == ';')
                .filter(|x| !x.is_empty())
                .map(|x| number(spec, x))
                .collect::<Result<_, _>>()?,
        ),
    };
    spec.read(&item)
}

/// The table's keys and parsed rows; `only` (the campaign's `table_keys`) picks columns,
/// otherwise every column named by a scene key is taken and the dataset's own
/// non-parameter columns are skipped. Unknown columns are refused.
pub fn parse_rows(
    header: &[String],
    cells: &[Vec<String>],
    specs: &[Spec],
    only: Option<&[String]>,
    scene: &str,
) -> Result<DesignTable, String> {
    // Two columns of one name would leave it to the column order which one a key takes.
    for (i, h) in header.iter().enumerate() {
        if header[..i].contains(h) {
            return Err(format!(
                "key `campaign.table`: column `{h}` appears more than once in the table; allowed: each column once"
            ));
        }
    }
    let mut picked = Vec::new();
    match only {
        Some(keys) => {
            for k in keys {
                let col = header.iter().position(|h| h == k).ok_or_else(|| {
                    format!(
                        "key `campaign.table_keys`: the table has no column `{k}`; its columns: {}",
                        header.join(", ")
                    )
                })?;
                picked.push(col);
            }
        }
        None => {
            for (i, h) in header.iter().enumerate() {
                if specs.iter().any(|s| s.key == h) {
                    picked.push(i);
                } else if !is_dataset_column(h) {
                    return Err(format!(
                        "key `campaign.table`: column `{h}` is not a parameter of scene {scene}; allowed: its keys (see `morphgen scenes {scene}`), or name the columns to take in `campaign.table_keys`"
                    ));
                }
            }
        }
    }
    if picked.is_empty() {
        return Err("key `campaign.table`: the table has no parameter columns".into());
    }
    let mut keys = Vec::new();
    let mut key_specs = Vec::new();
    for &i in &picked {
        let spec = specs
            .iter()
            .find(|s| s.key == header[i])
            .ok_or_else(|| format!("key `campaign.table_keys`: `{}` is not a parameter of scene {scene}", header[i]))?;
        keys.push(header[i].clone());
        key_specs.push(spec);
    }
    let mut rows = Vec::with_capacity(cells.len());
    for (r, row) in cells.iter().enumerate() {
        let mut vals = Vec::with_capacity(picked.len());
        for (&i, spec) in picked.iter().zip(&key_specs) {
            let cell =
                row.get(i).ok_or_else(|| format!("key `campaign.table`: row {r} has no column `{}`", header[i]))?;
            vals.push(cell_value(spec, cell).map_err(|e| format!("key `campaign.table`: row {r}: {e}"))?);
        }
        rows.push(vals);
    }
    if rows.is_empty() {
        return Err("key `campaign.table`: the table has no rows".into());
    }
    Ok(DesignTable { keys, rows })
}

/// The `[table]` section that keeps the rows in the campaign text.
pub fn inline_section(source: &str, sha256: &str, header: &[String], cells: &[Vec<String>]) -> String {
    let strings = |v: &[String]| toml::Value::Array(v.iter().map(|c| toml::Value::String(c.clone())).collect());
    let mut s = format!(
        "\n# The rows of {source} (sha256 {sha256}), kept here so the dataset stands alone.\n[table]\ncolumns = {}\nrows = [\n",
        strings(header)
    );
    for row in cells {
        s.push_str(&format!("  {},\n", strings(row)));
    }
    s.push_str("]\n");
    s
}
