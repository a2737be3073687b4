//! Streaming statistics over the shards (count, mean, std, min, max per numeric column,
//! failures by reason).

use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, Int64Type, UInt64Type};
use arrow_array::{Array, RecordBatch};
use arrow_schema::DataType;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::collections::BTreeMap;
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
