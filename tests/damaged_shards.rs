//! Damaged, foreign and odd inputs: shards whose columns were rewritten by another tool,
//! a shard of another campaign, a drift guard fed NaN and infinities, design tables
//! (snappy Parquet, stored once, confined paths, checked cells) and a failed row's
//! outputs. None of them may end in a panic (exit 101).

mod common;
use common::{bin, python};
use common::{generate, json, ok, sobol, text, write};

use arrow_array::RecordBatch;
use std::path::Path;
use std::process::Output;

fn sha256_file(p: &Path) -> String {
    use sha2::{Digest, Sha256};
    Sha256::digest(std::fs::read(p).unwrap()).iter().map(|b| format!("{b:02x}")).collect()
}

/// Records the current checksum of shard `k` in the manifest, as someone covering an edit would.
fn fix_checksum(dir: &Path, k: usize) {
    let mp = dir.join("manifest.json");
    let mut m = json(&mp);
    let file = m["shards"][k]["file"].as_str().unwrap().to_string();
    m["shards"][k]["sha256"] = sha256_file(&dir.join(file)).into();
    std::fs::write(&mp, serde_json::to_string_pretty(&m).unwrap()).unwrap();
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &to.join(e.file_name()));
        } else {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

/// Every row of every shard without wall time or file metadata, in file order.
fn rows(dir: &Path) -> Vec<RecordBatch> {
    common::rows_without_wall_time(dir)
        .into_iter()
        .map(|b| {
            let fields = b.schema().fields().clone();
            b.with_schema(std::sync::Arc::new(arrow_schema::Schema::new(fields))).unwrap()
        })
        .collect()
}

fn no_panic(what: &str, o: &Output) {
    assert_ne!(o.status.code(), Some(101), "{what} panicked: {}", text(o));
    assert!(o.status.code().is_some(), "{what} was killed by a signal: {}", text(o));
}

/// Rewrites one column of a shard with pyarrow the way a careless tool would.
fn damage(shard: &Path, case: &str) {
    let script = r#"
import sys
import pyarrow as pa, pyarrow.parquet as pq
path, case = sys.argv[1], sys.argv[2]
t = pq.read_table(path)
def put(name, arr):
    global t
    i = t.schema.get_field_index(name)
    t = t.set_column(i, pa.field(name, arr.type), arr)
if case == "status_large":
    put("status", t.column("status").cast(pa.large_string()))
elif case == "status_dict":
    put("status", t.column("status").dictionary_encode())
elif case == "reason_large":
    put("reason", t.column("reason").cast(pa.large_string()))
elif case == "reason_dict":
    put("reason", t.column("reason").dictionary_encode())
elif case == "curve_short":
    v = t.column("curve.strip.T").to_pylist()
    put("curve.strip.T", pa.chunked_array([pa.array([r[:6] if r is not None else None for r in v], pa.list_(pa.float64(), 6))]))
elif case == "curve_f32":
    v = t.column("curve.strip.T").to_pylist()
    put("curve.strip.T", pa.chunked_array([pa.array(v, pa.list_(pa.float32(), 12))]))
elif case == "index_i64":
    put("index", t.column("index").cast(pa.int64()))
else:
    raise SystemExit("unknown case " + case)
pq.write_table(t, path)
"#;
    let o = python().args(["-c", script]).arg(shard).arg(case).output().unwrap();
    assert!(o.status.success(), "{case}: {}", text(&o));
}

/// A shard whose `status` or `reason` became a large-string or dictionary column, whose
/// curve list became shorter or float32, or whose `index` became int64 (checksum fixed in
/// the manifest): `validate` exits 1 naming the shard and the column, `inspect`,
/// `inspect --plots` and `spot-check` stop with a clear error, the pictures are refused
/// with one, and `--resume` recomputes the shard saying why, into the original rows.
/// Nothing panics.
#[test]
fn damaged_shards_are_named_and_recomputed_never_a_panic() {
    let d = common::scratch("damaged", "schema");
    let cfg = write(&d, "c.toml", &sobol(10));
    let clean = d.join("clean");
    ok(&generate(&cfg, &clean, &[]));
    let want = rows(&clean);
    let cases = [
        ("status_large", "status"),
        ("status_dict", "status"),
        ("reason_large", "reason"),
        ("reason_dict", "reason"),
        ("curve_short", "curve.strip.T"),
        ("curve_f32", "curve.strip.T"),
        ("index_i64", "index"),
    ];
    for (case, column) in cases {
        let ds = d.join(case);
        copy_dir(&clean, &ds);
        damage(&ds.join("shards/part-00000.parquet"), case);
        fix_checksum(&ds, 0);
        let run = |args: &[&str]| bin().args(args).arg(&ds).output().unwrap();
        let o = run(&["validate"]);
        no_panic(&format!("{case}: validate"), &o);
        assert_eq!(o.status.code(), Some(1), "{case}: {}", text(&o));
        let t = text(&o);
        assert!(
            t.contains("shards/part-00000.parquet: schema differs") && t.contains(&format!("column `{column}`")),
            "{case}: {t}"
        );
        for args in [&["inspect"][..], &["inspect", "--plots"], &["spot-check", "--index", "1"]] {
            let o = bin().args(&args[..1]).arg(&ds).args(&args[1..]).output().unwrap();
            no_panic(&format!("{case}: {args:?}"), &o);
            assert!(!o.status.success(), "{case}: {args:?}: {}", text(&o));
            assert!(text(&o).contains("schema differs from the campaign's"), "{case}: {args:?}: {}", text(&o));
        }
        let o = bin().args(["spot-check"]).arg(&ds).args(["--random", "10"]).output().unwrap();
        no_panic(&format!("{case}: spot-check --random"), &o);
        assert!(!o.status.success() && text(&o).contains(&format!("column `{column}`")), "{case}: {}", text(&o));
        // The pictures read the shards themselves (as `inspect --plots` and a resume do).
        let err = morphgen::dataset::query::redraw_pictures(&ds).unwrap_err();
        assert!(err.contains("part-00000.parquet") && err.contains(&format!("column `{column}`")), "{case}: {err}");
        let o = generate(&cfg, &ds, &["--resume"]);
        no_panic(&format!("{case}: --resume"), &o);
        ok(&o);
        assert!(
            text(&o).contains("--resume: shards/part-00000.parquet: its columns are not this campaign's"),
            "{case}: {}",
            text(&o)
        );
        ok(&run(&["validate"]));
        assert_eq!(rows(&ds), want, "{case}: the recomputed rows are the original ones");
        let _ = std::fs::remove_dir_all(&ds);
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// A shard copied from another campaign into the folder, with the manifest's checksum
/// fixed to match it, is not reused by `--resume`: its own metadata names the campaign.
#[test]
fn resume_recomputes_a_foreign_campaigns_shard() {
    let d = common::scratch("damaged", "foreign");
    let a = write(&d, "a.toml", &sobol(10));
    let b = write(&d, "b.toml", &sobol(10).replace("seed = 7", "seed = 8"));
    let (da, db) = (d.join("a"), d.join("b"));
    ok(&generate(&a, &da, &[]));
    ok(&generate(&b, &db, &[]));
    let want = rows(&da);
    assert_ne!(rows(&db), want);
    std::fs::copy(db.join("shards/part-00001.parquet"), da.join("shards/part-00001.parquet")).unwrap();
    fix_checksum(&da, 1);
    let o = bin().arg("validate").arg(&da).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("shards/part-00001.parquet: its metadata records another campaign"), "{}", text(&o));
    let o = generate(&a, &da, &["--resume"]);
    ok(&o);
    assert!(
        text(&o).contains("--resume: shards/part-00001.parquet: its metadata records another campaign"),
        "{}",
        text(&o)
    );
    assert_eq!(rows(&da), want);
    ok(&bin().arg("validate").arg(&da).output().unwrap());
    let _ = std::fs::remove_dir_all(&d);
}

/// A cluster task's shard replaced by the same shard of another campaign's task, its
/// manifest checksum fixed: merge checks the campaign the file names (as `--resume` does)
/// and refuses the folder, writing nothing.
#[test]
fn merge_refuses_a_foreign_campaigns_shard() {
    let d = common::scratch("damaged", "merge-foreign");
    let a = write(&d, "a.toml", &sobol(10));
    let b = write(&d, "b.toml", &sobol(10).replace("seed = 7", "seed = 8"));
    let task = |cfg: &Path, name: &str, i: u32| {
        let out = d.join(format!("{name}{i}"));
        ok(&generate(cfg, &out, &["--shard", &format!("{i}/2")]));
        out
    };
    let parts = [task(&a, "a", 0), task(&a, "a", 1)];
    let other = task(&b, "b", 0);
    std::fs::copy(other.join("shards/part-00000.parquet"), parts[0].join("shards/part-00000.parquet")).unwrap();
    fix_checksum(&parts[0], 0);
    let o = bin().arg("merge").args(&parts).arg("--out").arg(d.join("merged")).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("part-00000.parquet: its metadata records another campaign"), "{}", text(&o));
    assert!(!d.join("merged").exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// Rewrites shard 0 with `column` set to `value` in row `row` (checksum fixed), as a build
/// that turns outputs into NaN or infinities would have written it.
fn set_value(dir: &Path, column: &str, row: usize, value: f64) {
    use arrow_array::{Array, Float64Array};
    let p = dir.join("shards/part-00000.parquet");
    let batches: Vec<RecordBatch> =
        parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(&p).unwrap())
            .unwrap()
            .build()
            .unwrap()
            .map(|b| b.unwrap())
            .collect();
    let schema = batches[0].schema();
    let i = schema.index_of(column).unwrap();
    let mut w = parquet::arrow::ArrowWriter::try_new(std::fs::File::create(&p).unwrap(), schema.clone(), None).unwrap();
    let mut at = 0;
    for b in &batches {
        let old = b.column(i).as_any().downcast_ref::<Float64Array>().unwrap();
        let new: Float64Array = (0..old.len())
            .map(|k| if at + k == row { Some(value) } else { old.is_valid(k).then(|| old.value(k)) })
            .collect();
        at += old.len();
        let mut cols = b.columns().to_vec();
        cols[i] = std::sync::Arc::new(new);
        w.write(&RecordBatch::try_new(schema.clone(), cols).unwrap()).unwrap();
    }
    w.close().unwrap();
    fix_checksum(dir, 0);
}

/// A stored NaN or infinity against a recomputed number is a drift of infinite size at
/// any tolerance, reported by column name; `--random` that compares no stored output
/// (the rows it re-runs are all failed rows, or the manifest lists no shard) fails
/// saying it checked nothing.
#[test]
fn nan_and_inf_are_drift_and_a_check_of_nothing_fails() {
    let d = common::scratch("damaged", "drift");
    let cfg = write(&d, "c.toml", &sobol(10));
    let clean = d.join("clean");
    ok(&generate(&cfg, &clean, &[]));
    for (name, v) in [("nan", f64::NAN), ("inf", f64::INFINITY), ("neg_inf", f64::NEG_INFINITY)] {
        let ds = d.join(name);
        copy_dir(&clean, &ds);
        set_value(&ds, "out.lambda_par_end", 2, v);
        let o = bin().arg("spot-check").arg(&ds).args(["--random", "10", "--tolerance", "0.5"]).output().unwrap();
        assert_eq!(o.status.code(), Some(1), "{name}: {}", text(&o));
        let t = text(&o);
        assert!(
            t.contains("drift check failed: 1 column(s)") && t.contains("out.lambda_par_end (max abs inf"),
            "{name}: {t}"
        );
        let _ = std::fs::remove_dir_all(&ds);
    }
    // Every row fails (its wall-time budget is spent at once), stored and recomputed alike.
    let failing = write(&d, "f.toml", &sobol(6).replace("shard_rows = 4", "shard_rows = 4\nmax_sample_seconds = 1e-9"));
    let ds = d.join("failed");
    ok(&generate(&failing, &ds, &[]));
    assert_eq!(json(&ds.join("stats.json"))["failed"], 6);
    let o = bin().arg("spot-check").arg(&ds).args(["--random", "3"]).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("drift check checked nothing") && text(&o).contains("all failed rows"), "{}", text(&o));
    // A manifest that lists no shard yet (a run killed before its first one).
    let ds = d.join("empty");
    copy_dir(&clean, &ds);
    let mp = ds.join("manifest.json");
    let mut m = json(&mp);
    m["shards"] = serde_json::json!([]);
    m["complete"] = false.into();
    std::fs::write(&mp, serde_json::to_string_pretty(&m).unwrap()).unwrap();
    let o = bin().arg("spot-check").arg(&ds).args(["--random", "3"]).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("drift check checked nothing") && text(&o).contains("lists no shards"), "{}", text(&o));
    let _ = std::fs::remove_dir_all(&d);
}

/// A table campaign over the strip scene reading `file` (relative to the campaign file).
fn table_campaign(file: &str, shard_rows: u64) -> String {
    format!(
        "[campaign]\nscene = \"lce_strip\"\nseed = 7\ndesign = \"table\"\ntable = \"{file}\"\nshard_rows = {shard_rows}\n\n[outputs]\nscalars = [\"lambda_par_end\"]\ncurves = [{{ name = \"strip\", columns = [\"T\", \"lambda_par\"], points = 12 }}]\n"
    )
}

/// The strip design of row `i` as CSV cells (T_NI in °C, c in K).
fn strip_row(i: usize) -> String {
    let t_ni = 60.0 + (i * 37 % 400) as f64 / 10.0;
    let c = 2.0 + (i * 53 % 180) as f64 / 10.0;
    let q0 = 0.1 + (i * 29 % 60) as f64 / 100.0;
    format!("{t_ni},{c},{q0},{}\n", if i.is_multiple_of(2) { "x" } else { "y" })
}

fn strip_csv(rows: usize) -> String {
    let mut s = String::from("material.t_ni,material.c,material.q0,material.director\n");
    (0..rows).for_each(|i| s += &strip_row(i));
    s
}

/// A pyarrow-written Parquet design table (snappy, pyarrow's default) is read like a CSV
/// one: the same rows.
#[test]
fn a_snappy_parquet_design_table_is_read() {
    let d = common::scratch("damaged", "snappy");
    write(&d, "t.csv", &strip_csv(5));
    let script = r#"
import sys
import pyarrow.csv as pc, pyarrow.parquet as pq
t = pc.read_csv(sys.argv[1] + "/t.csv")
pq.write_table(t, sys.argv[1] + "/t.parquet", compression="snappy")
assert pq.ParquetFile(sys.argv[1] + "/t.parquet").metadata.row_group(0).column(0).compression == "SNAPPY"
"#;
    let o = python().args(["-c", script]).arg(&d).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    ok(&generate(&write(&d, "p.toml", &table_campaign("t.parquet", 4)), &d.join("p"), &[]));
    ok(&generate(&write(&d, "c.toml", &table_campaign("t.csv", 4)), &d.join("c"), &[]));
    assert_eq!(rows(&d.join("p")), rows(&d.join("c")));
    assert_eq!(json(&d.join("p/manifest.json"))["samples"], 5);
    let _ = std::fs::remove_dir_all(&d);
}

/// The rows of a design table are kept once, in the folder's campaign.toml: a shard does
/// not grow with the table's row count, and the folder validates, spot-checks, resumes
/// and merges into the same rows.
#[test]
fn a_design_table_is_stored_once_not_in_every_shard() {
    let d = common::scratch("damaged", "table_once");
    write(&d, "small.csv", &strip_csv(40));
    write(&d, "big.csv", &strip_csv(2000));
    let (small, big) = (d.join("small"), d.join("big"));
    ok(&generate(&write(&d, "small.toml", &table_campaign("small.csv", 20)), &small, &[]));
    let big_cfg = write(&d, "big.toml", &table_campaign("big.csv", 20));
    ok(&generate(&big_cfg, &big, &["--threads", "2"]));
    let size = |dir: &Path| std::fs::metadata(dir.join("shards/part-00000.parquet")).unwrap().len();
    let (s, b) = (size(&small), size(&big));
    // The 1960 further rows would add some 60 kB of TOML to every shard.
    assert!(b < s + 512, "shard 0: {s} bytes with a 40-row table, {b} with a 2000-row one");
    let first = |dir: &Path| rows(dir).into_iter().take(2).collect::<Vec<_>>();
    assert_eq!(first(&small), first(&big), "the same designs give the same rows");
    assert!(std::fs::read_to_string(big.join("campaign.toml")).unwrap().contains("[table]"));
    ok(&bin().arg("validate").arg(&big).output().unwrap());
    let o = bin().arg("spot-check").arg(&big).args(["--index", "1234"]).output().unwrap();
    assert!(o.status.success() && text(&o).contains("bit-identically"), "{}", text(&o));
    ok(&bin().arg("spot-check").arg(&big).args(["--random", "5"]).output().unwrap());
    // A lost shard is recomputed into the same rows.
    let want = rows(&big);
    std::fs::remove_file(big.join("shards/part-00042.parquet")).unwrap();
    ok(&generate(&big_cfg, &big, &["--resume"]));
    assert_eq!(rows(&big), want);
    // Two cluster tasks of the small table merge into its rows.
    let small_cfg = d.join("small.toml");
    for task in ["0/2", "1/2"] {
        ok(&generate(&small_cfg, &d.join(format!("task{}", &task[..1])), &["--shard", task]));
    }
    let merged = d.join("merged");
    let o = bin().arg("merge").arg(d.join("task0")).arg(d.join("task1")).arg("--out").arg(&merged).output().unwrap();
    ok(&o);
    assert_eq!(rows(&merged), rows(&small));
    ok(&bin().arg("validate").arg(&merged).output().unwrap());
    let _ = std::fs::remove_dir_all(&d);
}

fn refused(dir: &Path, campaign: &str) -> String {
    let cfg = write(dir, "bad.toml", campaign);
    let out = dir.join("bad-out");
    let o = generate(&cfg, &out, &[]);
    assert_eq!(o.status.code(), Some(2), "{campaign}: {}", text(&o));
    assert!(!out.exists(), "a refused campaign creates no folder");
    text(&o)
}

/// A table path is checked before a byte is read: its extension, that it stays inside
/// the campaign file's folder (no absolute path, no `..`, no link out), that it is a
/// regular file and its size; each refusal exits 2 naming the key, the value and what is
/// allowed, and echoes nothing of a file outside.
#[test]
fn table_paths_are_confined_and_checked_before_reading() {
    let d = common::scratch("damaged", "paths");
    let inner = d.join("campaigns");
    std::fs::create_dir_all(&inner).unwrap();
    let secret = "material.t_ni,secret_column_4711\n80,1\n";
    let outside = write(&d, "outside.csv", secret);
    std::os::unix::fs::symlink(&outside, inner.join("link.csv")).unwrap();
    std::os::unix::fs::symlink("/dev/zero", inner.join("zero.csv")).unwrap();
    std::fs::create_dir_all(inner.join("folder.csv")).unwrap();
    write(&inner, "notes.txt", "material.t_ni\n80\n");
    // Sparse: 300 MiB that take no disk.
    std::fs::File::create(inner.join("huge.csv")).unwrap().set_len(300 << 20).unwrap();
    let abs = outside.to_str().unwrap().to_string();
    for (value, says) in [
        (abs.as_str(), "is an absolute path"),
        ("../outside.csv", "leads out of the campaign file's folder"),
        ("sub/../../outside.csv", "leads out of the campaign file's folder"),
        ("link.csv", "is a link to a file outside the campaign file's folder"),
        ("zero.csv", "is a link to a file outside the campaign file's folder"),
        ("folder.csv", "is not a regular file"),
        ("notes.txt", "is neither .csv nor .parquet"),
        ("huge.csv", "holds 314572800 bytes; allowed at most 268435456 bytes (256 MiB)"),
    ] {
        let t = refused(&inner, &table_campaign(value, 4));
        assert!(t.contains(&format!("key `campaign.table`: value \"{value}\" {says}")), "{value}: {t}");
        assert!(t.contains("allowed"), "{value}: {t}");
        assert!(!t.contains("secret_column_4711"), "{value}: the contents of a file outside are echoed: {t}");
    }
    // A file inside the folder, named with `./`, is read.
    write(&inner, "t.csv", &strip_csv(2));
    ok(&generate(&write(&inner, "ok.toml", &table_campaign("./t.csv", 4)), &inner.join("ok"), &[]));
    let _ = std::fs::remove_dir_all(&d);
}

/// Table cells are refused, not guessed: a null inside a Parquet list of voxel codes
/// (naming row and column), a CSV column given twice (naming it); a damaged shard polars
/// would read makes `inspect` say which file and what to do, not a bare polars error.
#[test]
fn table_cells_are_checked_and_errors_say_what_was_read() {
    let d = common::scratch("damaged", "cells");
    let script = r#"
import sys
import pyarrow as pa, pyarrow.parquet as pq
codes = [[0] * 16 + [3] * 16, [0] * 16 + [3] * 15 + [None]]
# Uncompressed: the null is what is checked here, not the codec.
t = pa.table({"design.voxels": pa.array(codes, pa.list_(pa.int8()))})
pq.write_table(t, sys.argv[1] + "/v.parquet", compression="none")
"#;
    let o = python().args(["-c", script]).arg(&d).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let voxels = "[campaign]\nscene = \"lce_voxel_beam\"\nseed = 1\ndesign = \"table\"\ntable = \"v.parquet\"\nshard_rows = 4\n\n[fixed.design]\nnx = 16\nny = 2\n\n[fixed.output]\nfields = false\nshape_points = 9\nshape_temperatures = [\"150 degC\"]\n\n[outputs]\nscalars = [\"tip_y_end\"]\n";
    let t = refused(&d, voxels);
    assert!(t.contains("value \"v.parquet\": row 1, column `design.voxels`: item 31 of the list is null"), "{t}");
    write(&d, "dup.csv", "material.t_ni,material.c,material.t_ni\n80,5,90\n");
    let t = refused(&d, &table_campaign("dup.csv", 4));
    assert!(t.contains("column `material.t_ni` appears more than once in the table; allowed: each column once"), "{t}");
    // A file in shards/ that is no Parquet at all.
    let cfg = write(&d, "c.toml", &sobol(6));
    let ds = d.join("ds");
    ok(&generate(&cfg, &ds, &[]));
    std::fs::write(ds.join("shards/part-00009.parquet"), b"not parquet").unwrap();
    let o = bin().arg("inspect").arg(&ds).output().unwrap();
    no_panic("inspect", &o);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("part-00009.parquet: unreadable Parquet") && !t.contains("polars:"), "{t}");
    let _ = std::fs::remove_dir_all(&d);
}
