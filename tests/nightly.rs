//! Nightly operation: provenance in the manifest, the file metadata and the card; the
//! drift guard (`spot-check --random`); the run history; growing a dataset in place
//! (`--extend-to`, killed and resumed); and the wrapper of scripts/nightly/ over two nights.

mod common;
use common::bin;
use common::{generate, json, ok, sobol, text, write};

use arrow_array::RecordBatch;
use std::path::{Path, PathBuf};
use std::process::Output;

fn validate(dir: &Path) {
    ok(&bin().arg("validate").arg(dir).output().unwrap());
}

/// Every row with every column (wall time included), in index order.
fn all_rows(dir: &Path) -> Vec<RecordBatch> {
    common::shard_batches(dir)
        .into_iter()
        .map(|b| {
            // Rows only: the file metadata says who wrote each file.
            let fields = b.schema().fields().clone();
            b.with_schema(std::sync::Arc::new(arrow_schema::Schema::new(fields))).unwrap()
        })
        .collect()
}

/// The first `n` rows of `batches`, one batch each.
fn first_rows(batches: &[RecordBatch], n: usize) -> Vec<RecordBatch> {
    batches.iter().flat_map(|b| (0..b.num_rows()).map(move |i| b.slice(i, 1))).take(n).collect()
}

/// Rewrites shard 0 with `out.lambda_par_end` of every row scaled by 1 + `rel` and records
/// the new checksum, as if another build had written those rows (its file metadata, which
/// names the campaign and the provenance, kept as any build writes it, so the manifest and
/// the file still agree on who wrote it).
fn tamper(dir: &Path, rel: f64) {
    use arrow_array::{Array, Float64Array};
    let p = dir.join("shards/part-00000.parquet");
    let b = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(&p).unwrap())
        .unwrap();
    let kv: Vec<_> = b.metadata().file_metadata().key_value_metadata().unwrap().clone();
    let kv = kv.into_iter().filter(|e| e.key != "ARROW:schema").collect();
    let batches: Vec<RecordBatch> = b.build().unwrap().map(|b| b.unwrap()).collect();
    let schema = batches[0].schema();
    let i = schema.index_of("out.lambda_par_end").unwrap();
    let props = parquet::file::properties::WriterProperties::builder().set_key_value_metadata(Some(kv)).build();
    let mut w =
        parquet::arrow::ArrowWriter::try_new(std::fs::File::create(&p).unwrap(), schema.clone(), Some(props)).unwrap();
    for b in &batches {
        let old = b.column(i).as_any().downcast_ref::<Float64Array>().unwrap();
        let new: Float64Array = (0..old.len()).map(|k| old.is_valid(k).then(|| old.value(k) * (1.0 + rel))).collect();
        let mut cols = b.columns().to_vec();
        cols[i] = std::sync::Arc::new(new);
        w.write(&RecordBatch::try_new(schema.clone(), cols).unwrap()).unwrap();
    }
    w.close().unwrap();
    let sha = {
        use sha2::{Digest, Sha256};
        Sha256::digest(std::fs::read(&p).unwrap()).iter().map(|b| format!("{b:02x}")).collect::<String>()
    };
    let mp = dir.join("manifest.json");
    let mut m = json(&mp);
    m["shards"][0]["sha256"] = serde_json::Value::String(sha);
    std::fs::write(&mp, serde_json::to_string_pretty(&m).unwrap()).unwrap();
}

#[test]
fn provenance_is_in_the_manifest_the_file_metadata_and_the_card() {
    let d = common::scratch("nightly", "prov");
    let cfg = write(&d, "c.toml", &sobol(10));
    let ds = d.join("ds");
    ok(&generate(&cfg, &ds, &["--threads", "2"]));
    let m = json(&ds.join("manifest.json"));
    let shards = m["shards"].as_array().unwrap();
    assert_eq!(shards.len(), 3);
    let commit = shards[0]["provenance"]["git_commit"].as_str().unwrap().to_string();
    assert_eq!(commit.len(), 40, "{m}");
    for s in shards {
        let p = &s["provenance"];
        assert_eq!(p["morphgen_version"], env!("CARGO_PKG_VERSION"));
        assert_eq!(p["git_commit"], commit.as_str());
        assert_eq!(p["threads"], 2);
        assert!(p["rustc"].as_str().unwrap().starts_with("1."), "{p}");
        assert!(p["target"].as_str().unwrap().contains('-'), "{p}");
        assert!(!p["host"].as_str().unwrap().is_empty());
        let (a, b) = (p["started"].as_str().unwrap(), p["finished"].as_str().unwrap());
        assert!(a.ends_with('Z') && a.len() == 24 && a <= b, "{a} {b}");
        // The same facts in the shard file itself.
        let f = std::fs::File::open(ds.join(s["file"].as_str().unwrap())).unwrap();
        let r = parquet::file::reader::SerializedFileReader::new(f).unwrap();
        use parquet::file::reader::FileReader;
        let kv = r.metadata().file_metadata().key_value_metadata().unwrap().clone();
        let get = |k: &str| kv.iter().find(|e| e.key == k).and_then(|e| e.value.clone());
        assert_eq!(get("morphgen.provenance.git_commit").as_deref(), Some(commit.as_str()));
        assert_eq!(get("morphgen.provenance.started").as_deref(), Some(a));
        assert_eq!(get("morphgen.provenance.threads").as_deref(), Some("2"));
    }
    let card = std::fs::read_to_string(ds.join("README.md")).unwrap();
    assert!(card.contains("## Builds that wrote it"), "{card}");
    assert!(card.contains(&format!("`{commit}`")), "{card}");
    validate(&ds);
    let _ = std::fs::remove_dir_all(&d);
}

/// A folder whose manifest a build without provenance wrote (killed before its last shard)
/// resumes, validates, and its card says which shards have no recorded build.
#[test]
fn an_older_builds_folder_resumes_and_its_card_says_so() {
    let d = common::scratch("nightly", "older");
    let cfg = write(&d, "c.toml", &sobol(10));
    let ds = d.join("ds");
    ok(&generate(&cfg, &ds, &[]));
    let mp = ds.join("manifest.json");
    let mut m = json(&mp);
    let o = m.as_object_mut().unwrap();
    o.remove("summaries_sha256");
    o.insert("complete".into(), false.into());
    let shards = o["shards"].as_array_mut().unwrap();
    shards.pop();
    for s in shards.iter_mut() {
        s.as_object_mut().unwrap().remove("provenance");
    }
    std::fs::write(&mp, serde_json::to_string_pretty(&m).unwrap()).unwrap();
    ok(&generate(&cfg, &ds, &["--resume"]));
    validate(&ds);
    let card = std::fs::read_to_string(ds.join("README.md")).unwrap();
    assert!(card.contains("| not recorded (an older build) | | | | 2 |"), "{card}");
    assert!(card.contains("| 1 |"), "the resumed shard's build: {card}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn drift_guard_reports_per_column_and_fails_above_the_tolerance() {
    let d = common::scratch("nightly", "drift");
    let cfg = write(&d, "c.toml", &sobol(10));
    let ds = d.join("ds");
    ok(&generate(&cfg, &ds, &[]));
    let spot = |extra: &[&str]| bin().arg("spot-check").arg(&ds).args(extra).output().unwrap();
    let o = spot(&["--random", "4"]);
    ok(&o);
    assert!(text(&o).contains("drift check passed: every column bit-identical"), "{}", text(&o));
    // The same rows every time, spread over the dataset.
    let first = text(&o).lines().next().unwrap().to_string();
    assert_eq!(text(&spot(&["--random", "4"])).lines().next().unwrap(), first);
    tamper(&ds, 1e-6);
    let o = spot(&["--random", "10"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("drift check failed: 1 column(s)") && t.contains("out.lambda_par_end (max abs"), "{t}");
    let row = t.lines().find(|l| l.starts_with("out.lambda_par_end")).unwrap();
    let cells: Vec<&str> = row.split_whitespace().collect();
    let rel: f64 = cells[2].parse().unwrap();
    assert!((rel - 1e-6).abs() < 1e-8, "{row}");
    assert_eq!(cells[3], "4", "the four rows of shard 0 differ: {row}");
    ok(&spot(&["--random", "10", "--tolerance", "1e-3"]));
    for (args, want) in [
        (&["--random", "0"][..], "--random: value 0 is out of range; allowed at least 1"),
        (&["--random", "3", "--tolerance=-1"][..], "--tolerance: value -1 is out of range; allowed [0, ∞)"),
    ] {
        let o = spot(args);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains(want), "{}", text(&o));
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn extend_to_equals_a_run_of_the_larger_campaign() {
    let d = common::scratch("nightly", "extend");
    let small = write(&d, "small.toml", &sobol(10));
    let big = write(&d, "big.toml", &sobol(21));
    let (ds, reference) = (d.join("ds"), d.join("ref"));
    ok(&generate(&small, &ds, &[]));
    let before = all_rows(&ds);
    let shard0 = std::fs::read(ds.join("shards/part-00000.parquet")).unwrap();
    ok(&generate(&small, &ds, &["--extend-to", "21"]));
    ok(&generate(&big, &reference, &[]));
    validate(&ds);
    assert_eq!(common::rows_without_wall_time(&ds), common::rows_without_wall_time(&reference));
    // The first 10 rows as they were, wall times included; full shards not even rewritten.
    assert_eq!(first_rows(&all_rows(&ds), 10), first_rows(&before, 10));
    assert_eq!(std::fs::read(ds.join("shards/part-00000.parquet")).unwrap(), shard0);
    let m = json(&ds.join("manifest.json"));
    assert_eq!(m["samples"], 21);
    assert!(m.get("extension").is_none(), "{m}");
    assert!(std::fs::read_to_string(ds.join("campaign.toml")).unwrap().contains("samples = 21"));
    // Grown once more, from the campaign file as it was (it differs only in `samples`).
    ok(&generate(&small, &ds, &["--extend-to", "22"]));
    validate(&ds);
    let o = bin().args(["inspect", "--history"]).arg(&ds).arg("--out").arg(d.join("history")).output().unwrap();
    ok(&o);
    let t = text(&o);
    let runs: Vec<(&str, &str, &str)> = t
        .lines()
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .map(|l| {
            let c: Vec<&str> = l.split_whitespace().collect();
            (c[1], c[2], c[3])
        })
        .collect();
    assert_eq!(runs, vec![("generate", "10", "10"), ("extend", "11", "21"), ("extend", "1", "22")], "{t}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn extend_to_is_refused_for_lhs_and_bad_counts_and_leaves_the_folder_alone() {
    let d = common::scratch("nightly", "refuse");
    let lhs = write(&d, "lhs.toml", &common::STRIP_CAMPAIGN.replace("samples = 40", "samples = 8"));
    let cfg = write(&d, "c.toml", &sobol(10));
    let other = write(&d, "other.toml", &sobol(10).replace("seed = 7", "seed = 8"));
    let (a, b) = (d.join("a"), d.join("b"));
    ok(&generate(&lhs, &a, &[]));
    ok(&generate(&cfg, &b, &[]));
    let snapshot = |dir: &Path| {
        let mut v: Vec<(PathBuf, Vec<u8>)> = Vec::new();
        for sub in [dir.to_path_buf(), dir.join("shards")] {
            for e in std::fs::read_dir(&sub).unwrap() {
                let p = e.unwrap().path();
                if p.is_file() {
                    v.push((p.clone(), std::fs::read(&p).unwrap()));
                }
            }
        }
        v.sort();
        v
    };
    let (sa, sb) = (snapshot(&a), snapshot(&b));
    for (c, out, n, want) in [
        (
            &lhs,
            &a,
            "16",
            "--extend-to: design \"lhs\" cannot grow in place (its strata depend on the sample count, so the first rows would change); allowed designs: iid, sobol",
        ),
        (&cfg, &b, "10", "--extend-to: value 10 is out of range; allowed 11 to 100000000 (the dataset has 10 samples)"),
        (&cfg, &b, "5", "--extend-to: value 5 is out of range; allowed 11 to"),
        (&other, &b, "20", "holds a dataset of a different campaign (more than `samples` differs)"),
    ] {
        let o = generate(c, out, &["--extend-to", n]);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains(want), "{}", text(&o));
    }
    let o = generate(&cfg, &d.join("new"), &["--extend-to", "20"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("holds no dataset; generate it first"), "{}", text(&o));
    assert!(!d.join("new").exists(), "a refused extension creates no folder");
    assert_eq!(snapshot(&a), sa);
    assert_eq!(snapshot(&b), sb);
    let _ = std::fs::remove_dir_all(&d);
}

/// A kill just before each durable step of an extension (every one in turn) leaves a folder
/// that `--resume`, given the campaign file as it was before, finishes into the rows of the
/// larger campaign, with the first rows unchanged.
#[test]
fn a_killed_extension_is_finished_by_resume() {
    let d = common::scratch("nightly", "kill");
    let small = write(&d, "small.toml", &sobol(10));
    let big = write(&d, "big.toml", &sobol(18));
    let (base, reference) = (d.join("base"), d.join("ref"));
    ok(&generate(&small, &base, &[]));
    ok(&generate(&big, &reference, &[]));
    let before = all_rows(&base);
    let mut n = 1;
    loop {
        let ds = d.join(format!("ds-{n}"));
        let _ = std::fs::remove_dir_all(&ds);
        let cp = |from: &Path, to: &Path| {
            std::fs::create_dir_all(to.join("shards")).unwrap();
            for sub in ["", "shards"] {
                for e in std::fs::read_dir(from.join(sub)).unwrap() {
                    let p = e.unwrap().path();
                    if p.is_file() {
                        std::fs::copy(&p, to.join(sub).join(p.file_name().unwrap())).unwrap();
                    }
                }
            }
        };
        cp(&base, &ds);
        let o = bin()
            .arg("generate")
            .arg(&small)
            .arg("--out")
            .arg(&ds)
            .args(["--quiet", "--extend-to", "18"])
            .env("MORPHGEN_FAULT_AT", n.to_string())
            .output()
            .unwrap();
        if o.status.success() {
            assert!(n > 3, "the extension has more than {n} durable steps");
            break;
        }
        ok(&generate(&small, &ds, &["--resume"]));
        validate(&ds);
        if json(&ds.join("manifest.json"))["samples"] == 10 {
            // Killed before the extension's first manifest: the folder is the dataset it was,
            // and the extension runs again from the start.
            assert_eq!(all_rows(&ds), before, "kill at {n}");
            ok(&generate(&small, &ds, &["--extend-to", "18"]));
            validate(&ds);
        }
        assert_eq!(common::rows_without_wall_time(&ds), common::rows_without_wall_time(&reference), "kill at {n}");
        assert_eq!(first_rows(&all_rows(&ds), 10), first_rows(&before, 10), "kill at {n}");
        let _ = std::fs::remove_dir_all(&ds);
        n += 1;
    }
    let _ = std::fs::remove_dir_all(&d);
}

fn night(cfg: &Path, ds: &Path, extra_env: &[(&str, &str)]) -> Output {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/nightly/nightly.sh");
    let mut c = std::process::Command::new("bash");
    c.arg(script).arg(cfg).arg(ds).arg("6").env("MORPHGEN", env!("CARGO_BIN_EXE_morphgen"));
    c.env("MORPHGEN_NIGHTLY_CHECK_ROWS", "100").env("MORPHGEN_THREADS", "2").env_remove("MORPHGEN_FAULT_AT");
    for (k, v) in extra_env {
        c.env(k, v);
    }
    c.output().unwrap()
}

/// Two simulated nights of the wrapper: the first generates, the second extends, and both
/// validate and pass the drift guard; after a row is tampered with the third night fails.
#[test]
fn two_nights_of_the_wrapper_then_a_tampered_row_fails_the_third() {
    let d = common::scratch("nightly", "wrapper");
    let cfg = write(&d, "c.toml", &sobol(10));
    let ds = d.join("ds");
    let o = night(&cfg, &ds, &[]);
    ok(&o);
    assert!(text(&o).contains("drift check passed"), "{}", text(&o));
    assert_eq!(json(&ds.join("manifest.json"))["samples"], 10);
    let first = all_rows(&ds);
    let o = night(&cfg, &ds, &[]);
    ok(&o);
    assert!(text(&o).contains("extend") && text(&o).contains("drift check passed"), "{}", text(&o));
    assert_eq!(json(&ds.join("manifest.json"))["samples"], 16);
    assert_eq!(first_rows(&all_rows(&ds), 10), first_rows(&first, 10));
    let history = std::fs::read_to_string(ds.join("history.jsonl")).unwrap();
    assert_eq!(history.lines().count(), 2, "{history}");
    tamper(&ds, 1e-9);
    let o = night(&cfg, &ds, &[]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("drift check failed") && text(&o).contains("out.lambda_par_end"), "{}", text(&o));
    let _ = std::fs::remove_dir_all(&d);
}
