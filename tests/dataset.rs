//! The dataset engine end to end: determinism across threads and cluster shards,
//! resume after SIGKILL, bad input, spot-check, validate, and the Python consumers.

mod common;
use common::bin;

use arrow_array::RecordBatch;
use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt64Type};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::path::{Path, PathBuf};
use std::process::Stdio;

fn scratch(name: &str) -> PathBuf {
    common::scratch("ds", name)
}

const STRIP: &str = common::STRIP_CAMPAIGN;

const BEAM: &str = common::BEAM_CAMPAIGN;

fn generate(campaign: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    bin().arg("generate").arg(campaign).arg("--out").arg(out).arg("--quiet").args(extra).output().unwrap()
}

/// Every row of every shard in `dir`, without the wall-time column, in index order.
fn content(dir: &Path) -> Vec<RecordBatch> {
    common::rows_without_wall_time(dir)
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn rows_are_identical_across_threads_and_cluster_shards() {
    let d = scratch("det");
    let cfg = write(&d, "strip.toml", STRIP);
    let one = d.join("one");
    let two = d.join("two");
    let o = generate(&cfg, &one, &["--threads", "1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(generate(&cfg, &two, &["--threads", "2"]).status.success());
    let a = content(&one);
    assert_eq!(a.iter().map(|b| b.num_rows()).sum::<usize>(), 40);
    assert_eq!(a, content(&two));
    // Cluster shards 0/3, 1/3, 2/3 into separate folders: their union is the single run.
    let mut union = Vec::new();
    for i in 0..3 {
        let s = d.join(format!("s{i}"));
        let o = generate(&cfg, &s, &["--shard", &format!("{i}/3"), "--threads", "2"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        for e in std::fs::read_dir(s.join("shards")).unwrap() {
            let e = e.unwrap();
            union.push((e.file_name(), e.path()));
        }
    }
    let merged = d.join("merged");
    std::fs::create_dir_all(merged.join("shards")).unwrap();
    for (n, p) in union {
        std::fs::copy(p, merged.join("shards").join(n)).unwrap();
    }
    assert_eq!(content(&merged), a);
    // The realised design: LHS puts exactly one sample in each of the 40 strata of T_NI.
    let mut strata = vec![0; 40];
    for b in &a {
        let t = b.column_by_name("material.t_ni").unwrap().as_primitive::<Float64Type>();
        for i in 0..t.len() {
            strata[(((t.value(i) - 60.0) / 40.0 * 40.0) as usize).min(39)] += 1;
        }
    }
    assert!(strata.iter().all(|&n| n == 1), "{strata:?}");
}

#[test]
fn resume_after_sigkill_equals_an_uninterrupted_run() {
    let d = scratch("kill");
    let cfg = write(&d, "beam.toml", BEAM);
    let reference = d.join("ref");
    let t0 = std::time::Instant::now();
    let o = generate(&cfg, &reference, &["--threads", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Kill moments spread over the duration of an uninterrupted run.
    let span = t0.elapsed().as_millis() as u64;
    let target = d.join("killed");
    // Kill moments from a fixed pseudo-random sequence (milliseconds).
    let mut state: u64 = 0x9e3779b97f4a7c15;
    let mut kills = 0;
    for attempt in 0..8 {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let wait = span / 30 + state % (span / 6).max(1);
        let mut cmd = bin();
        cmd.arg("generate").arg(&cfg).arg("--out").arg(&target).args(["--quiet", "--threads", "2"]);
        if attempt > 0 {
            cmd.arg("--resume");
        }
        let mut child = cmd.stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
        std::thread::sleep(std::time::Duration::from_millis(wait));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL
            kills += 1;
        }
        child.wait().unwrap();
    }
    let o = generate(&cfg, &target, &["--resume", "--threads", "1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(kills >= 3, "only {kills} runs were interrupted; the test did not exercise resume");
    assert_eq!(content(&target), content(&reference));
    let v = bin().arg("validate").arg(&target).output().unwrap();
    assert!(v.status.success(), "{}", String::from_utf8_lossy(&v.stderr));
    assert!(
        std::fs::read_dir(target.join("shards")).unwrap().all(|e| !e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .ends_with(".tmp"))
    );
}

#[test]
fn bad_campaigns_exit_2_and_leave_data_untouched() {
    let d = scratch("bad");
    let cfg = write(&d, "strip.toml", STRIP);
    let existing = d.join("existing");
    assert!(generate(&cfg, &existing, &[]).status.success());
    let before = std::fs::read(existing.join("manifest.json")).unwrap();
    let shard0 = std::fs::read(existing.join("shards/part-00000.parquet")).unwrap();
    let cases: Vec<(String, &[&str])> = vec![
        (STRIP.replace("scene = \"lce_strip\"", "scene = \"lce_nope\""), &["campaign.scene", "lce_nope", "lce_hinge"]),
        (STRIP.replace("[sample.\"material.c\"]", "[sample.\"material.cc\"]"), &["unknown parameter `material.cc`"]),
        (
            STRIP.replace("low = \"60 degC\"\nhigh = \"100 degC\"", "low = \"100 degC\"\nhigh = \"60 degC\""),
            &["material.t_ni", "inverted bounds"],
        ),
        (STRIP.replace("low = \"2 K\"", "low = \"0 K\""), &["sample.\"material.c\".low", "0 K"]),
        (STRIP.replace("samples = 40", "samples = 0"), &["campaign.samples", "0", "[1, 100000000]"]),
        (STRIP.replace("design = \"lhs\"", "design = \"halton\""), &["campaign.design", "halton", "iid, lhs, sobol"]),
        (
            STRIP.replace("scalars = [\"lambda_par_end\"]", "scalars = [\"lambda\"]"),
            &["outputs.scalars", "lambda", "lambda_par_end"],
        ),
        (STRIP.replace("train = 0.5", "train = 0.6"), &["[split]", "sum to"]),
        (
            STRIP.replace("low = 0.1\nhigh = 0.7", "low = 0.1\nhigh = 1.5"),
            &["sample.\"material.q0\".high", "1.5", "[0, 0.999]"],
        ),
        (STRIP.replace("dist = \"choice\"", "dist = \"sometimes\""), &["material.director", "sometimes", "uniform"]),
        (STRIP.replace("seed = 7", "seed = -1"), &["campaign.seed", "-1"]),
    ];
    for (i, (text, needles)) in cases.iter().enumerate() {
        let c = write(&d, &format!("bad{i}.toml"), text);
        let out = d.join(format!("out{i}"));
        let o = generate(&c, &out, &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "case {i}: {err}");
        for n in *needles {
            assert!(err.contains(n), "case {i}: {err:?} lacks {n:?}");
        }
        assert!(!out.exists(), "case {i} created its output folder");
    }
    // A folder holding a different campaign's dataset, without --resume/--force.
    let other = write(&d, "other.toml", &STRIP.replace("seed = 7", "seed = 8"));
    for extra in [&[][..], &["--resume"][..]] {
        let o = generate(&other, &existing, extra);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains("different campaign"), "{err}");
    }
    // Rows of another shard layout are not continued.
    let old = d.join("old-layout");
    std::fs::create_dir_all(&old).unwrap();
    let m = String::from_utf8(before.clone()).unwrap();
    let v2 = "\"schema_version\": \"2\"";
    assert!(m.contains(v2), "{m}");
    std::fs::write(old.join("manifest.json"), m.replace(v2, "\"schema_version\": \"1\"")).unwrap();
    let o = generate(&cfg, &old, &["--resume"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("layout version 1, this build writes version 2"));
    // Same campaign again without --resume.
    let o = generate(&cfg, &existing, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--resume"));
    // An unwritable output (a path below a regular file).
    let file = write(&d, "plainfile", "x");
    let o = generate(&cfg, &file.join("sub"), &[]);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("sub"));
    // Conflicting flags and a bad shard spec.
    assert_eq!(generate(&cfg, &d.join("x"), &["--resume", "--force"]).status.code(), Some(2));
    assert_eq!(generate(&cfg, &d.join("y"), &["--shard", "3/3"]).status.code(), Some(2));
    assert_eq!(std::fs::read(existing.join("manifest.json")).unwrap(), before);
    assert_eq!(std::fs::read(existing.join("shards/part-00000.parquet")).unwrap(), shard0);
}

/// A copy of `ds` whose row 13 has its headline scalar moved by one ulp: spot-check must
/// name that column (and only it), and an index no shard holds is a usage error.
fn spot_check_finds_an_edited_value(ds: &Path, copy: &Path) {
    use arrow_array::{ArrayRef, Float64Array};
    std::fs::create_dir_all(copy.join("shards")).unwrap();
    for f in ["campaign.toml", "manifest.json"] {
        std::fs::copy(ds.join(f), copy.join(f)).unwrap();
    }
    let mut edited = false;
    for e in std::fs::read_dir(ds.join("shards")).unwrap() {
        let path = e.unwrap().path();
        let reader = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(&path).unwrap()).unwrap();
        let schema = reader.schema().clone();
        let mut batches: Vec<RecordBatch> = reader.build().unwrap().map(|b| b.unwrap()).collect();
        for b in batches.iter_mut() {
            let idx = b.column_by_name("index").unwrap().as_primitive::<UInt64Type>().clone();
            let Some(r) = idx.values().iter().position(|&i| i == 13) else { continue };
            let k = schema.index_of("out.lambda_par_end").unwrap();
            let mut v: Vec<Option<f64>> = b.column(k).as_primitive::<Float64Type>().iter().collect();
            v[r] = v[r].map(|x| f64::from_bits(x.to_bits() + 1));
            let mut cols: Vec<ArrayRef> = b.columns().to_vec();
            cols[k] = std::sync::Arc::new(Float64Array::from(v));
            *b = RecordBatch::try_new(schema.clone(), cols).unwrap();
            edited = true;
        }
        let out = std::fs::File::create(copy.join("shards").join(path.file_name().unwrap())).unwrap();
        let mut w = parquet::arrow::ArrowWriter::try_new(out, schema, None).unwrap();
        for b in &batches {
            w.write(b).unwrap();
        }
        w.close().unwrap();
    }
    assert!(edited, "row 13 found");
    let o = bin().arg("spot-check").arg(copy).args(["--index", "13", "--out"]).arg(copy.join("spot")).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("differs in out.lambda_par_end") && !err.contains(','), "{err}");
    let o = bin().arg("spot-check").arg(copy).args(["--index", "100000"]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("0 rows match"), "{err}");
}

#[test]
fn spot_check_validate_inspect_and_python_consumers() {
    let d = scratch("spot");
    let cfg = write(&d, "strip.toml", STRIP);
    let ds = d.join("ds");
    assert!(generate(&cfg, &ds, &[]).status.success());
    for f in ["manifest.json", "stats.json", "README.md", "campaign.toml"] {
        assert!(ds.join(f).is_file(), "missing {f}");
    }
    let card = std::fs::read_to_string(ds.join("README.md")).unwrap();
    assert!(card.contains("material.t_ni") && card.contains("curve.strip.lambda_par") && card.contains("(12,)"));
    let o = bin().arg("spot-check").arg(&ds).args(["--index", "13", "--out"]).arg(d.join("spot")).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("bit-identically"));
    assert!(d.join("spot/summary.json").is_file() && d.join("spot/stretch_vs_T.png").is_file());
    // Seeds are u64: half of them are at least 2^63, and spot-check finds those too.
    let big = content(&ds)
        .iter()
        .flat_map(|b| b.column_by_name("seed").unwrap().as_primitive::<UInt64Type>().values().to_vec())
        .find(|s| *s >= 1 << 63)
        .expect("some seed ≥ 2^63");
    let o = bin()
        .arg("spot-check")
        .arg(&ds)
        .args(["--seed", &big.to_string(), "--out"])
        .arg(d.join("spot-big"))
        .output()
        .unwrap();
    assert!(o.status.success(), "seed {big}: {}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("bit-identically"));
    // Without --out the results go outside the dataset (spot-check only reads it), to
    // out/spot-check/<folder name>-index-K of the working directory.
    let before: Vec<_> = std::fs::read_dir(&ds).unwrap().map(|e| e.unwrap().file_name()).collect();
    let o = bin().current_dir(&d).arg("spot-check").arg(&ds).args(["--index", "13"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let name = ds.file_name().unwrap().to_string_lossy();
    assert!(d.join(format!("out/spot-check/{name}-index-13/summary.json")).is_file());
    let after: Vec<_> = std::fs::read_dir(&ds).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(before, after, "spot-check wrote into the dataset folder");
    // Each shard records the preset and its knobs in its file metadata.
    let shard = std::fs::read_dir(ds.join("shards")).unwrap().map(|e| e.unwrap().path()).next().unwrap();
    let meta = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(&shard).unwrap()).unwrap();
    let kv = meta.metadata().file_metadata().key_value_metadata().unwrap();
    let fid = kv.iter().find(|k| k.key == "morphgen.fidelity").and_then(|k| k.value.clone()).unwrap();
    let fid: serde_json::Value = serde_json::from_str(&fid).unwrap();
    assert_eq!(fid["requested"], "standard", "{fid}");
    let o = bin().arg("inspect").arg(&ds).output().unwrap();
    if cfg!(feature = "query") {
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(String::from_utf8_lossy(&o.stdout).contains("material.t_ni min"));
    } else {
        // A lean build names the feature its report needs, and is a usage error.
        assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(String::from_utf8_lossy(&o.stderr).contains("feature `query`"));
    }
    let o = bin().arg("validate").arg(&ds).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    spot_check_finds_an_edited_value(&ds, &d.join("edited"));

    // Expected values for the Python side, read here with arrow.
    let batches = content(&ds);
    let mut expected = serde_json::Map::new();
    let (mut ok, mut total) = (0, 0);
    for b in &batches {
        let idx = b.column_by_name("index").unwrap().as_primitive::<UInt64Type>();
        let status = b.column_by_name("status").unwrap().as_string::<i32>();
        let sc = b.column_by_name("out.lambda_par_end").unwrap().as_primitive::<Float64Type>();
        let cv = b.column_by_name("curve.strip.lambda_par").unwrap().as_fixed_size_list();
        let p = b.column_by_name("material.t_ni").unwrap().as_primitive::<Float64Type>();
        for r in 0..b.num_rows() {
            total += 1;
            if status.value(r) != "ok" {
                continue;
            }
            ok += 1;
            if idx.value(r) % 9 == 4 {
                let curve: Vec<f64> = cv.value(r).as_primitive::<Float64Type>().values().to_vec();
                expected.insert(
                    idx.value(r).to_string(),
                    serde_json::json!({"scalar": sc.value(r), "curve": curve, "param": p.value(r)}),
                );
            }
        }
    }
    let exp = serde_json::json!({
        "rows_ok": ok, "rows_total": total, "points": 12, "unit": "degC",
        "curve": "curve.strip.lambda_par", "scalar": "out.lambda_par_end", "param": "material.t_ni",
        "values": expected,
    });
    let exp_path = d.join("expected.json");
    std::fs::write(&exp_path, serde_json::to_string(&exp).unwrap()).unwrap();
    let o = common::python()
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/check_consumers.py"))
        .arg(&ds)
        .arg(&exp_path)
        .env("HF_DATASETS_OFFLINE", "1")
        .env("HF_HUB_OFFLINE", "1")
        .env("HF_DATASETS_CACHE", d.join("hf-cache"))
        .output()
        .expect("MORPHGEN_PYTHON must name a python interpreter (scripts/test makes one)");
    assert!(
        o.status.success(),
        "python consumers failed:\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );

    // Tampering with a shard is caught by validate.
    let shard = ds.join("shards/part-00001.parquet");
    let mut bytes = std::fs::read(&shard).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0xff;
    std::fs::write(&shard, bytes).unwrap();
    let o = bin().arg("validate").arg(&ds).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("part-00001.parquet"));
}

#[test]
fn fields_are_stored_with_their_shape() {
    let d = scratch("fields");
    let text = BEAM.replace("samples = 64", "samples = 6").replace(
        "curves = [{ name = \"tip_path\", columns = [\"x_P\", \"y_P\"], points = 8 }]",
        "curves = [{ name = \"tip_path\", columns = [\"x_P\", \"y_P\"], points = 8 }]\nfields = [{ name = \"Q_eff\" }, { name = \"displacement\", snapshot = 0 }]",
    );
    let cfg = write(&d, "beam.toml", &text);
    let ds = d.join("ds");
    let o = generate(&cfg, &ds, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let batches = content(&ds);
    let b = &batches[0];
    // 4 blocks × 4 cells along x, 2 layers × 1 cell: 32 cells; Q9 nodes (2·16+1) × (2·2+1) = 165.
    let q = b.column_by_name("field.Q_eff").unwrap().as_fixed_size_list();
    assert_eq!(q.value_length(), 32);
    let u = b.column_by_name("field.displacement").unwrap().as_fixed_size_list();
    assert_eq!(u.value_length(), 2 * 165);
    // Each field carries its unit like the inputs.
    for (name, unit) in [("field.Q_eff", "1"), ("field.displacement", "m")] {
        let f = b.schema().field_with_name(name).unwrap().clone();
        assert_eq!(f.metadata().get("unit").map(String::as_str), Some(unit), "{name}");
    }
    // Q_eff at T_B = 60 °C lies between 0 and Q0 = 0.3 and is not uniform in y-blocks.
    let v = q.value(0);
    let v = v.as_primitive::<Float64Type>();
    assert!(v.values().iter().all(|x| (0.0..=0.3).contains(x)));
    // Asking for a field the scene does not write is refused before any sample runs.
    let bad = write(&d, "bad.toml", &text.replace("name = \"Q_eff\"", "name = \"Q\""));
    let o = generate(&bad, &d.join("bad"), &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no field \"Q\""));
}

#[test]
fn resume_accepts_a_folder_killed_before_its_first_manifest() {
    let d = scratch("early");
    let cfg = write(&d, "strip.toml", STRIP);
    let out = d.join("ds");
    std::fs::create_dir_all(out.join("shards")).unwrap();
    std::fs::write(out.join("campaign.toml"), STRIP).unwrap();
    std::fs::write(out.join("shards/part-00000.parquet.tmp"), b"partial").unwrap();
    let o = generate(&cfg, &out, &["--resume"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // A foreign file in the folder still blocks it.
    let other = d.join("other");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::write(other.join("notes.txt"), b"mine").unwrap();
    let o = generate(&cfg, &other, &["--resume"]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(std::fs::read(other.join("notes.txt")).unwrap(), b"mine");
}
