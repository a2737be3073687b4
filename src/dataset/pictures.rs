//! The pictures of a dataset, in `plots/` of its folder: what the design covered, what
//! the outputs look like and where samples failed. Drawn from the shards at the end of
//! `generate` and `merge` (and again by `inspect --plots`) and linked from the dataset
//! card. They are side files: no row depends on them and `validate` does not read them.

use super::campaign::Campaign;
use super::design::Distribution;
use super::writer;
use crate::output::figures::{self, Classes, Fan, GridAxis, Histogram};
use crate::output::plot::{Drawn, Series};
use crate::params::Kind;
use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, Int64Type, UInt64Type};
use arrow_array::{Array, ArrayRef, RecordBatch};
use arrow_schema::DataType;
use parquet::arrow::ProjectionMask;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The folder of the pictures inside a dataset folder.
pub const FOLDER: &str = "plots";
/// What each picture says (title, axes, legend), beside the pictures.
pub const INDEX: &str = "pictures.json";
/// Rows drawn at most: a larger dataset is thinned to every k-th index (failed rows are
/// all kept), so the same rows are drawn on every redraw and a picture stays cheap.
const MAX_ROWS: u64 = 5000;
/// Inputs of the pair plots at most (the first ones sampled).
const MAX_AXES: usize = 6;
/// Reason classes coloured apart; the rest are drawn as one.
const MAX_CLASSES: usize = 6;
/// Individual samples drawn in a fan.
const FAN_SAMPLES: usize = 5;
/// Curve pictures at most (one per stored curve column).
const MAX_FANS: usize = 12;

/// One picture: its path relative to the dataset folder, a sentence for the card and
/// the text the plotting code drew.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Picture {
    pub file: String,
    pub caption: String,
    pub drawn: Drawn,
}

/// The columns the pictures need, for the rows kept.
struct Data {
    rows: u64,
    index: Vec<u64>,
    ok: Vec<bool>,
    /// Reason class of each failed row ("" for ok rows).
    class: Vec<String>,
    /// One per numeric sampled input, in campaign order.
    inputs: Vec<Vec<f64>>,
    /// One per scalar output; `None` on failed rows.
    scalars: Vec<Vec<Option<f64>>>,
    /// One per stored curve column; `None` on failed rows.
    curves: Vec<Vec<Option<Vec<f64>>>>,
    stride: u64,
}

/// The sampled inputs drawn: (key, log axis), real or integer ones only.
fn numeric_inputs(c: &Campaign) -> Vec<(String, bool)> {
    c.sampled
        .iter()
        .filter(|p| matches!(p.spec.kind, Kind::Real { .. } | Kind::Integer { .. }))
        .map(|p| (p.key.clone(), matches!(p.dist, Distribution::LogUniform { .. })))
        .collect()
}

fn curve_columns(c: &Campaign) -> Vec<String> {
    c.curves.iter().flat_map(|co| co.columns.iter().map(|col| writer::curve_column(&co.name, col))).collect()
}

fn number(a: &ArrayRef, r: usize) -> Option<f64> {
    if !a.is_valid(r) {
        return None;
    }
    match a.data_type() {
        DataType::Float64 => Some(a.as_primitive::<Float64Type>().value(r)),
        DataType::Int64 => Some(a.as_primitive::<Int64Type>().value(r) as f64),
        DataType::UInt64 => Some(a.as_primitive::<UInt64Type>().value(r) as f64),
        _ => None,
    }
}

fn read(c: &Campaign, files: &[PathBuf]) -> Result<Data, String> {
    let inputs = numeric_inputs(c);
    let scalars: Vec<String> = c.scalars.iter().map(|s| writer::scalar_column(s)).collect();
    let curves = curve_columns(c);
    let total: u64 = c.samples;
    let stride = total.div_ceil(MAX_ROWS).max(1);
    let mut d = Data {
        rows: 0,
        index: Vec::new(),
        ok: Vec::new(),
        class: Vec::new(),
        inputs: vec![Vec::new(); inputs.len()],
        scalars: vec![Vec::new(); scalars.len()],
        curves: vec![Vec::new(); curves.len()],
        stride,
    };
    let mut wanted: Vec<&str> = vec!["index", "status", "reason", "reason_class"];
    wanted.extend(inputs.iter().map(|(k, _)| k.as_str()));
    wanted.extend(scalars.iter().map(String::as_str));
    wanted.extend(curves.iter().map(String::as_str));
    for f in files {
        for batch in columns_of(c, f, &wanted)? {
            let batch = batch.map_err(|e| format!("cannot read {}: {e}", f.display()))?;
            take(&mut d, &batch, &inputs, &scalars, &curves).map_err(|e| format!("{}: {e}", f.display()))?;
        }
    }
    Ok(d)
}

/// The batches of shard `f` holding only the `wanted` columns; a shard whose columns are
/// not the ones this build writes for `c` (a shorter or float32 curve list, …) is refused
/// before any value is indexed.
fn columns_of(
    c: &Campaign,
    f: &Path,
    wanted: &[&str],
) -> Result<parquet::arrow::arrow_reader::ParquetRecordBatchReader, String> {
    let file = std::fs::File::open(f).map_err(|e| format!("cannot open {}: {e}", f.display()))?;
    let b = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| format!("cannot read {}: {e}", f.display()))?;
    if let Some(why) = writer::schema_difference(c, b.schema()) {
        return Err(format!(
            "{}: schema differs from the campaign's: {why}; `morphgen validate` lists every damaged shard, `generate --resume` recomputes them",
            f.display()
        ));
    }
    let roots: Vec<usize> = b
        .schema()
        .fields()
        .iter()
        .enumerate()
        .filter(|(_, x)| wanted.contains(&x.name().as_str()))
        .map(|(i, _)| i)
        .collect();
    let mask = ProjectionMask::roots(b.parquet_schema(), roots);
    b.with_projection(mask).build().map_err(|e| format!("cannot read {}: {e}", f.display()))
}

fn take(
    d: &mut Data,
    b: &RecordBatch,
    inputs: &[(String, bool)],
    scalars: &[String],
    curves: &[String],
) -> Result<(), String> {
    let col = |name: &str| b.column_by_name(name).ok_or_else(|| format!("no column {name}"));
    let index = col("index")?.as_primitive_opt::<UInt64Type>().ok_or("index is not u64")?.clone();
    let status = col("status")?.as_string_opt::<i32>().ok_or("status is not text")?.clone();
    let reason = col("reason")?.as_string_opt::<i32>().ok_or("reason is not text")?.clone();
    // A stored reason class is preferred to recomputing it from the reason.
    let stored_class = b.column_by_name("reason_class").and_then(|a| a.as_string_opt::<i32>().cloned());
    let inputs: Vec<&ArrayRef> = inputs.iter().map(|(k, _)| col(k)).collect::<Result<_, _>>()?;
    let scalars: Vec<&ArrayRef> = scalars.iter().map(|k| col(k)).collect::<Result<_, _>>()?;
    let curves: Vec<&ArrayRef> = curves.iter().map(|k| col(k)).collect::<Result<_, _>>()?;
    for r in 0..b.num_rows() {
        d.rows += 1;
        let ok = status.value(r) == "ok";
        let i = index.value(r);
        if ok && i % d.stride != 0 {
            continue;
        }
        d.index.push(i);
        d.ok.push(ok);
        d.class.push(match (ok, &stored_class) {
            (true, _) => String::new(),
            (false, Some(sc)) if sc.is_valid(r) => sc.value(r).to_string(),
            (false, _) if reason.is_valid(r) => super::stats::reason_class(reason.value(r)),
            (false, _) => "unknown".into(),
        });
        for (v, a) in d.inputs.iter_mut().zip(&inputs) {
            v.push(number(a, r).ok_or_else(|| format!("input {} of row {i} is not a number", a.data_type()))?);
        }
        for (v, a) in d.scalars.iter_mut().zip(&scalars) {
            v.push(number(a, r));
        }
        for (v, a) in d.curves.iter_mut().zip(&curves) {
            let l = a.as_fixed_size_list_opt().ok_or("a curve column is not a fixed-size list")?;
            v.push(l.is_valid(r).then(|| l.value(r).as_primitive::<Float64Type>().values().to_vec()));
        }
    }
    Ok(())
}

/// A column name with its output's unit, e.g. "out.tip_y_end (m)".
fn with_unit(column: String, output: &str) -> String {
    match crate::scene::units::of(output) {
        Some("1") | None => column,
        Some(u) => format!("{column} ({})", u.replace("degC", "°C")),
    }
}

/// Designs in the voxel mosaic at most.
const MOSAIC_DESIGNS: usize = 4;

/// For a campaign that varies a voxel map and stores the `shape` array: the first few ok
/// designs (by index) beside the midline each takes at the last recorded temperature.
fn mosaic(c: &Campaign, files: &[PathBuf], out: &Path) -> Result<Option<Picture>, String> {
    let Some(spec) = c.specs.iter().find(|s| matches!(s.kind, Kind::Codes { .. }) && c.is_sampled(s.key)) else {
        return Ok(None);
    };
    let Kind::Codes { alphabet, shape: [rk, ck], .. } = spec.kind else { return Ok(None) };
    let Some(arr) = c.arrays.iter().find(|a| a.decl.name == "shape" && a.shape.len() == 3) else { return Ok(None) };
    let (k_n, n) = (arr.shape[0], arr.shape[1]);
    let (rows, cols) = (c.base.integer(rk) as usize, c.base.integer(ck) as usize);
    let shape_col = writer::array_column("shape");
    let mut items = Vec::new();
    for f in files {
        for batch in columns_of(c, f, &["index", "status", spec.key, shape_col.as_str()])? {
            let batch = batch.map_err(|e| format!("cannot read {}: {e}", f.display()))?;
            let col =
                |name: &str| batch.column_by_name(name).ok_or_else(|| format!("{}: no column {name}", f.display()));
            let index = col("index")?.as_primitive_opt::<UInt64Type>().ok_or("index is not u64")?.clone();
            let status = col("status")?.as_string_opt::<i32>().ok_or("status is not text")?.clone();
            let codes = col(spec.key)?.as_fixed_size_list_opt().ok_or("a voxel map is not a fixed-size list")?.clone();
            let shapes = col(&shape_col)?.as_fixed_size_list_opt().ok_or("an array is not a fixed-size list")?.clone();
            for r in 0..batch.num_rows() {
                if items.len() == MOSAIC_DESIGNS {
                    break;
                }
                if status.value(r) != "ok" || !codes.is_valid(r) || !shapes.is_valid(r) {
                    continue;
                }
                let v = shapes.value(r);
                let xy = v.as_primitive::<Float64Type>().values();
                let last = &xy[(k_n - 1) * n * 2..k_n * n * 2];
                items.push(figures::MosaicItem {
                    label: format!("sample {}", index.value(r)),
                    rows,
                    cols,
                    codes: codes.value(r).as_primitive::<arrow_array::types::Int8Type>().values().to_vec(),
                    shape: last.chunks(2).map(|p| (p[0] * 1e3, p[1] * 1e3)).collect(),
                });
            }
        }
        if items.len() == MOSAIC_DESIGNS {
            break;
        }
    }
    if items.is_empty() {
        return Ok(None);
    }
    let letters: Vec<String> = alphabet.chars().map(|ch| letter_name(spec.key, ch)).collect();
    let t_last = c.base.list("output.shape_temperatures").last().copied();
    let at = t_last.map_or(String::new(), |t| format!(" at T_B = {t} °C"));
    let title = format!("Voxel designs (`{}`, bottom row at the bottom) and their midlines{at}", spec.key);
    let drawn = figures::mosaic(&out.join("designs.png"), &title, &letters, &items, "(mm)")?;
    Ok(Some(Picture {
        file: format!("{FOLDER}/designs.png"),
        caption: format!(
            "The first {} ok designs: the voxel map coloured by letter beside the midline it takes{at}.",
            items.len()
        ),
        drawn,
    }))
}

/// A voxel letter in words for the mosaic legend.
fn letter_name(key: &str, ch: char) -> String {
    let words = match (key, ch) {
        ("design.voxels", 'x') => "x: director along the beam",
        ("design.voxels", 'y') => "y: director through the thickness",
        ("design.voxels", 'z') => "z: director out of plane",
        ("design.voxels", 'p') => "p: passive",
        ("design.inks", 'm') => "m: material order law",
        ("design.inks", 'l') => "l: LTNI ink",
        ("design.inks", 'h') => "h: HTNI ink",
        _ => return ch.to_string(),
    };
    words.to_string()
}

/// Linear-interpolated quantile `p` of sorted values.
fn quantile(sorted: &[f64], p: f64) -> f64 {
    let pos = p * (sorted.len() - 1) as f64;
    let (i, w) = (pos.floor() as usize, pos - pos.floor());
    let j = (i + 1).min(sorted.len() - 1);
    sorted[i] + w * (sorted[j] - sorted[i])
}

/// Draws every picture into `dir/plots/` from `files` (the dataset's shards) and
/// writes their index; returns what was drawn. Pictures of a previous campaign that
/// this one does not draw are removed.
pub fn draw(dir: &Path, c: &Campaign, files: &[PathBuf]) -> Result<Vec<Picture>, String> {
    let d = read(c, files)?;
    let out = dir.join(FOLDER);
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let rel = |name: &str| format!("{FOLDER}/{name}");
    let thinned = if d.stride > 1 {
        format!(" (drawn from one row in {} by index and every failed row, of {} rows)", d.stride, d.rows)
    } else {
        String::new()
    };
    let mut pics = Vec::new();
    let failed = d.ok.iter().filter(|ok| !**ok).count();
    let n_ok = d.ok.len() - failed;

    let axes = input_axes(c, &d)?;
    if !axes.is_empty() {
        let names = ["ok".to_string(), "failed".to_string()];
        let of: Vec<usize> = d.ok.iter().map(|ok| usize::from(!ok)).collect();
        let title = format!("Design coverage: sampled inputs of {} samples ({:?} design)", d.index.len(), c.design);
        let classes = Classes { names: &names, of: &of, muted_first: false };
        let drawn = figures::pair_plot(&out.join("coverage.png"), &title, &axes, &classes)?;
        let more = numeric_inputs(c).len().saturating_sub(MAX_AXES);
        let extra = if more > 0 { format!("; {more} further sampled inputs are not shown") } else { String::new() };
        pics.push(Picture {
            file: rel("coverage.png"),
            caption: format!(
                "Design coverage: each sampled input against each other, histograms on the diagonal, failed samples as red crosses{thinned}{extra}."
            ),
            drawn,
        });

        let mut by_class: BTreeMap<&str, usize> = BTreeMap::new();
        for (k, ok) in d.class.iter().zip(&d.ok) {
            if !ok {
                *by_class.entry(k.as_str()).or_default() += 1;
            }
        }
        let mut ranked: Vec<(&str, usize)> = by_class.into_iter().collect();
        ranked.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
        let shown: Vec<&str> = ranked.iter().take(MAX_CLASSES).map(|(k, _)| *k).collect();
        let mut names = vec!["ok".to_string()];
        names.extend(shown.iter().map(|k| short(k, 70)));
        if ranked.len() > MAX_CLASSES {
            names.push("other reasons".into());
        }
        let of: Vec<usize> = d
            .class
            .iter()
            .zip(&d.ok)
            .map(|(k, ok)| match (ok, shown.iter().position(|s| s == k)) {
                (true, _) => 0,
                (false, Some(p)) => p + 1,
                (false, None) => shown.len() + 1,
            })
            .collect();
        let title = if failed == 0 {
            format!("No failed samples among {}", d.index.len())
        } else {
            format!("Failed samples in the design space by reason: {failed} of {}", d.index.len())
        };
        let classes = Classes { names: &names, of: &of, muted_first: true };
        let drawn = figures::pair_plot(&out.join("failures.png"), &title, &axes, &classes)?;
        pics.push(Picture {
            file: rel("failures.png"),
            caption: format!(
                "Failures located in the design space, coloured by reason class (numbers in the reason as #), ok samples in grey{thinned}."
            ),
            drawn,
        });
    }

    let hists: Vec<Histogram> = c
        .scalars
        .iter()
        .zip(&d.scalars)
        .map(|(name, v)| Histogram {
            label: with_unit(writer::scalar_column(name), name),
            values: v.iter().flatten().copied().collect(),
        })
        .filter(|h| !h.values.is_empty())
        .collect();
    if !hists.is_empty() {
        let title = format!("Scalar outputs over {n_ok} ok samples");
        let drawn = figures::histogram_grid(&out.join("outputs.png"), &title, &hists)?;
        pics.push(Picture {
            file: rel("outputs.png"),
            caption: format!("Histograms of the scalar outputs over the ok samples{thinned}."),
            drawn,
        });
    }

    pics.extend(fans(c, &d, &out, &thinned)?);
    if let Some(p) = mosaic(c, files, &out)? {
        pics.push(p);
    }
    write_index(&out, &pics)?;
    remove_stale(&out, &pics);
    Ok(pics)
}

fn short(s: &str, n: usize) -> String {
    if s.chars().count() <= n { s.to_string() } else { s.chars().take(n - 1).chain(['…']).collect() }
}

/// Pair plot axes in display units (mm, MPa, °C, …), log10 for log-uniform inputs.
fn input_axes(c: &Campaign, d: &Data) -> Result<Vec<GridAxis>, String> {
    numeric_inputs(c)
        .into_iter()
        .zip(&d.inputs)
        .take(MAX_AXES)
        .map(|((key, log), v)| {
            let magnitude = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let (unit, factor) = c.spec(&key)?.unit().display(magnitude);
            let log = log && v.iter().all(|x| *x > 0.0);
            let values = v.iter().map(|x| if log { (x / factor).log10() } else { x / factor }).collect();
            let label = if log { format!("{key} ({unit}, log scale)") } else { format!("{key} ({unit})") };
            Ok(GridAxis { label, values, log })
        })
        .collect()
}

/// One fan per stored curve column against the curve's first column (its stored point
/// number for a curve of one column).
fn fans(c: &Campaign, d: &Data, out: &Path, thinned: &str) -> Result<Vec<Picture>, String> {
    let mut pics = Vec::new();
    let mut k0 = 0;
    let ok_rows: Vec<usize> = (0..d.ok.len()).filter(|&r| d.ok[r]).collect();
    if ok_rows.is_empty() {
        return Ok(pics);
    }
    // A few samples spread over the ok rows, the same on every redraw.
    let picks: Vec<usize> = (0..FAN_SAMPLES.min(ok_rows.len()))
        .map(|k| ok_rows[k * ok_rows.len() / FAN_SAMPLES.min(ok_rows.len())])
        .collect();
    for co in &c.curves {
        let cols = &d.curves[k0..k0 + co.columns.len()];
        k0 += co.columns.len();
        let (x_name, x_col, ys) = if co.columns.len() > 1 {
            (
                with_unit(writer::curve_column(&co.name, &co.columns[0]), &co.columns[0]),
                Some(&cols[0]),
                1..co.columns.len(),
            )
        } else {
            ("stored point".to_string(), None, 0..1)
        };
        for j in ys {
            if pics.len() >= MAX_FANS {
                return Ok(pics);
            }
            let y_name = with_unit(writer::curve_column(&co.name, &co.columns[j]), &co.columns[j]);
            let at = |r: usize, col: &[Option<Vec<f64>>], p: usize| col[r].as_ref().map(|v| v[p]);
            let xs = |r: usize, p: usize| x_col.map_or(Some(p as f64), |xc| at(r, xc, p));
            let mut fan = Fan {
                x: Vec::new(),
                lo: Vec::new(),
                median: Vec::new(),
                hi: Vec::new(),
                band_label: format!("5–95 % of {} ok samples", ok_rows.len()),
                samples: Vec::new(),
            };
            for p in 0..co.points {
                let mut x: Vec<f64> = ok_rows.iter().filter_map(|&r| xs(r, p)).collect();
                let mut y: Vec<f64> = ok_rows.iter().filter_map(|&r| at(r, &cols[j], p)).collect();
                if x.is_empty() || y.is_empty() {
                    continue;
                }
                x.sort_by(f64::total_cmp);
                y.sort_by(f64::total_cmp);
                fan.x.push(quantile(&x, 0.5));
                fan.lo.push(quantile(&y, 0.05));
                fan.median.push(quantile(&y, 0.5));
                fan.hi.push(quantile(&y, 0.95));
            }
            let indices: Vec<String> = picks.iter().map(|&r| d.index[r].to_string()).collect();
            for (k, &r) in picks.iter().enumerate() {
                let points = (0..co.points).filter_map(|p| Some((xs(r, p)?, at(r, &cols[j], p)?))).collect();
                let label = if k == 0 { format!("samples {}", indices.join(", ")) } else { String::new() };
                fan.samples.push(Series { label, points });
            }
            let file = format!("curve_{}_{}.png", co.name, co.columns[j]);
            let x_short = if x_col.is_some() { co.columns[0].as_str() } else { "stored point" };
            let title = format!("{} against {x_short}: median and 5–95 % band", co.columns[j]);
            let drawn = figures::fan_plot(&out.join(&file), &title, &x_name, &y_name, &fan)?;
            let across = if x_col.is_some() {
                format!(", against the median of {x_name} at each stored point")
            } else {
                String::new()
            };
            pics.push(Picture {
                file: format!("{FOLDER}/{file}"),
                caption: format!(
                    "Curve `{y_name}` over the ok samples: median, 5–95 % band and {} individual samples{across}{thinned}.",
                    picks.len()
                ),
                drawn,
            });
        }
    }
    Ok(pics)
}

fn write_index(out: &Path, pics: &[Picture]) -> Result<(), String> {
    let text = serde_json::to_string_pretty(pics).map_err(|e| e.to_string())?;
    crate::atomic::write_atomic(&out.join(INDEX), text.as_bytes())
}

/// Removes PNG files in the pictures folder that this drawing did not write (left by a
/// replaced campaign with other outputs).
fn remove_stale(out: &Path, pics: &[Picture]) {
    let Ok(rd) = std::fs::read_dir(out) else { return };
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let rel = format!("{FOLDER}/{name}");
        if name.ends_with(".png") && !pics.iter().any(|p| p.file == rel) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}
