//! Cluster runs: `generate --shard I/N` into one folder per task, then `merge` into one
//! dataset equal to a single-process run; every refusal of merge; rerunning a killed or
//! damaged task with `--resume`.

mod common;
use common::bin;

use arrow_array::RecordBatch;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};

fn scratch(name: &str) -> PathBuf {
    common::scratch("cluster", name)
}

const STRIP: &str = common::STRIP_CAMPAIGN;

/// 24 samples in shards of 2 of the common beam campaign: a task can be killed part-way.
fn beam() -> String {
    common::BEAM_CAMPAIGN.replace("samples = 64", "samples = 24").replace("shard_rows = 4", "shard_rows = 2")
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn generate(campaign: &Path, out: &Path, extra: &[&str]) -> Output {
    bin().arg("generate").arg(campaign).arg("--out").arg(out).arg("--quiet").args(extra).output().unwrap()
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}\n{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
}

fn merge(inputs: &[&Path], out: &Path) -> Output {
    bin().arg("merge").args(inputs).arg("--out").arg(out).output().unwrap()
}

/// One folder per task I of N.
fn shards(campaign: &Path, dir: &Path, n: u64) -> Vec<PathBuf> {
    (0..n)
        .map(|i| {
            let s = dir.join(format!("shard-{i}"));
            ok(&generate(campaign, &s, &["--shard", &format!("{i}/{n}"), "--threads", "2", "--resume"]));
            s
        })
        .collect()
}

/// Every file below `dir` with its bytes (relative paths).
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, d: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.insert(p.strip_prefix(root).unwrap().to_path_buf(), std::fs::read(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

fn copy_dir(from: &Path, to: &Path) {
    for (rel, bytes) in snapshot(from) {
        let p = to.join(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, bytes).unwrap();
    }
}

/// Every row, in index order, without the wall-time column.
fn content(dir: &Path) -> Vec<RecordBatch> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir.join("shards"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
        .collect();
    files.sort();
    let mut out = Vec::new();
    for f in files {
        let r = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(&f).unwrap()).unwrap().build().unwrap();
        for b in r {
            let b = b.unwrap();
            let keep: Vec<usize> =
                (0..b.num_columns()).filter(|&i| b.schema().field(i).name() != "wall_time_s").collect();
            out.push(b.project(&keep).unwrap());
        }
    }
    out
}

/// Every file of a dataset folder but history.jsonl, which says when each run was.
fn dataset_files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut files = snapshot(dir);
    assert!(files.remove(Path::new("history.jsonl")).is_some(), "{} has no history", dir.display());
    files
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// A manifest without the shard checksums (the shards hold wall times, so they differ
/// between runs).
fn manifest_sans_sha(dir: &Path) -> serde_json::Value {
    let mut m = json(&dir.join("manifest.json"));
    // stats.json holds the wall-time column's statistics, so its checksum differs too.
    m.as_object_mut().unwrap().remove("summaries_sha256");
    for s in m["shards"].as_array_mut().unwrap() {
        s.as_object_mut().unwrap().remove("sha256");
        s.as_object_mut().unwrap().remove("provenance");
    }
    m
}

fn stats_sans_wall(dir: &Path) -> serde_json::Value {
    let mut s = json(&dir.join("stats.json"));
    assert!(s["columns"].as_object_mut().unwrap().remove("wall_time_s").is_some());
    s
}

fn validate(dir: &Path) {
    ok(&bin().arg("validate").arg(dir).output().unwrap());
}

/// The merged dataset is the single-process dataset, and merging again gives the same bytes.
fn assert_equals_single_run(merged: &Path, single: &Path) {
    validate(merged);
    let rows = content(merged);
    assert_eq!(rows.iter().map(|b| b.num_rows()).sum::<usize>(), 40);
    assert_eq!(rows, content(single));
    assert_eq!(manifest_sans_sha(merged), manifest_sans_sha(single));
    assert!(json(&merged.join("manifest.json"))["cluster_shard"].is_null());
    assert_eq!(stats_sans_wall(merged), stats_sans_wall(single));
    assert_eq!(std::fs::read(merged.join("README.md")).unwrap(), std::fs::read(single.join("README.md")).unwrap());
    // The pictures depend on the rows only, so the merged ones are the single run's.
    let pictures = snapshot(&merged.join("plots"));
    assert!(pictures.contains_key(Path::new("coverage.png")), "{:?}", pictures.keys());
    assert!(pictures == snapshot(&single.join("plots")), "merged pictures differ from the single run's");
    assert_eq!(std::fs::read(merged.join("campaign.toml")).unwrap(), STRIP.as_bytes());
}

#[test]
fn merge_equals_a_single_process_run() {
    let d = scratch("happy");
    let cfg = write(&d, "strip.toml", STRIP);
    let single = d.join("single");
    ok(&generate(&cfg, &single, &["--threads", "1"]));
    for n in [3u64, 6] {
        // 6 tasks for 5 shard files: one task has nothing to do and still takes part.
        let parts = shards(&cfg, &d.join(format!("n{n}")), n);
        let before: Vec<_> = parts.iter().map(|p| snapshot(p)).collect();
        let inputs: Vec<&Path> = parts.iter().rev().map(|p| p.as_path()).collect(); // any order
        let merged = d.join(format!("merged-{n}"));
        let o = merge(&inputs, &merged);
        ok(&o);
        assert!(String::from_utf8_lossy(&o.stdout).contains("40 rows in 5 shard files (5 hard-linked, 0 copied)"));
        assert_equals_single_run(&merged, &single);
        // Same inputs into a fresh folder (here: an existing empty one): the same files.
        let again = d.join(format!("again-{n}"));
        std::fs::create_dir_all(&again).unwrap();
        ok(&merge(&inputs, &again));
        assert_eq!(dataset_files(&merged), dataset_files(&again));
        // The inputs are untouched, and no temporary folder is left next to --out.
        let after: Vec<_> = parts.iter().map(|p| snapshot(p)).collect();
        assert!(before == after, "merge changed an input folder");
        let leftovers: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
            .filter(|n| n.starts_with('.'))
            .collect();
        assert!(leftovers.is_empty(), "{leftovers:?}");
    }
    // Across filesystems the shard files are copied, not linked: the same dataset.
    let shm = Path::new("/dev/shm");
    let dev = |p: &Path| std::os::unix::fs::MetadataExt::dev(&std::fs::metadata(p).unwrap());
    if shm.is_dir() && dev(shm) != dev(&d) {
        let parts: Vec<PathBuf> = (0..3).map(|i| d.join(format!("n3/shard-{i}"))).collect();
        let inputs: Vec<&Path> = parts.iter().map(|p| p.as_path()).collect();
        let copied = shm.join(format!("morphgen-cluster-{}-copied", std::process::id()));
        let _ = std::fs::remove_dir_all(&copied);
        let o = merge(&inputs, &copied);
        ok(&o);
        assert!(String::from_utf8_lossy(&o.stdout).contains("(0 hard-linked, 5 copied)"));
        let same = dataset_files(&copied) == dataset_files(&d.join("merged-3"));
        std::fs::remove_dir_all(&copied).unwrap();
        assert!(same, "a copied merge differs from a linked one");
    }
    // A whole run is a cluster run of one task.
    let whole = d.join("whole");
    ok(&merge(&[&single], &whole));
    assert_equals_single_run(&whole, &single);
}

/// Runs a merge that must be refused: exit 2, stderr naming every needle, `out` not
/// created, the inputs byte-identical, no temporary folder left.
fn refused(inputs: &[&Path], out: &Path, needles: &[&str]) {
    let before: Vec<_> = inputs.iter().filter(|p| p.is_dir()).map(|p| snapshot(p)).collect();
    let out_before = out.is_dir().then(|| snapshot(out));
    let o = merge(inputs, out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{needles:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{err:?} lacks {n:?}");
    }
    let after: Vec<_> = inputs.iter().filter(|p| p.is_dir()).map(|p| snapshot(p)).collect();
    assert!(before == after, "{needles:?}: an input folder changed");
    assert_eq!(out.is_dir().then(|| snapshot(out)), out_before, "{needles:?}: --out changed");
    let parent = out.parent().unwrap();
    let tmp_prefix = format!(".{}.merge-", out.file_name().unwrap().to_string_lossy());
    assert!(
        std::fs::read_dir(parent).unwrap().all(|e| !e.unwrap().file_name().to_string_lossy().starts_with(&tmp_prefix)),
        "{needles:?}: temporary folder left behind"
    );
}

#[test]
fn merge_refuses_bad_inputs_and_leaves_them_untouched() {
    let d = scratch("refuse");
    let cfg = write(&d, "strip.toml", STRIP);
    let p = shards(&cfg, &d.join("three"), 3);
    let (s0, s1, s2) = (p[0].as_path(), p[1].as_path(), p[2].as_path());
    let out = d.join("out");
    let n = |p: &Path| p.display().to_string();

    // Missing and duplicate indices.
    refused(&[s0, s2], &out, &["missing shard index 1/3"]);
    let s2b = d.join("shard-2-copy");
    copy_dir(s2, &s2b);
    refused(&[s0, s1, s2, &s2b], &out, &["duplicate shard index 2/3", &n(s2), &n(&s2b)]);
    refused(&[s0, s1, s2, s2], &out, &["given twice"]);

    // A folder of another campaign, and one of a run with another N.
    let other_cfg = write(&d, "other.toml", &STRIP.replace("seed = 7", "seed = 8"));
    let other = d.join("other-2");
    ok(&generate(&other_cfg, &other, &["--shard", "2/3"]));
    refused(&[s0, s1, &other], &out, &["campaign mismatch", &n(&other)]);
    let rows_cfg = write(&d, "rows.toml", &STRIP.replace("samples = 40", "samples = 48"));
    let rows = d.join("rows-2");
    ok(&generate(&rows_cfg, &rows, &["--shard", "2/3"]));
    refused(&[s0, s1, &rows], &out, &["campaign mismatch", "samples = 48", &n(&rows)]);
    let four = d.join("four-3");
    ok(&generate(&cfg, &four, &["--shard", "3/4"]));
    refused(&[s0, s1, s2, &four], &out, &["N = 4", "N = 3", &n(&four)]);

    // Incomplete folders: the manifest not marked complete, or a shard not listed.
    let inc = d.join("incomplete-1");
    copy_dir(s1, &inc);
    let mut m = json(&inc.join("manifest.json"));
    m["complete"] = serde_json::Value::Bool(false);
    std::fs::write(inc.join("manifest.json"), serde_json::to_string_pretty(&m).unwrap()).unwrap();
    refused(&[s0, &inc, s2], &out, &["incomplete shard folder", &n(&inc), "--shard 1/3 --resume"]);
    let short = d.join("short-1");
    copy_dir(s1, &short);
    let mut m = json(&short.join("manifest.json"));
    m["shards"].as_array_mut().unwrap().pop();
    std::fs::write(short.join("manifest.json"), serde_json::to_string_pretty(&m).unwrap()).unwrap();
    refused(&[s0, &short, s2], &out, &["shards/part-00004.parquet is missing from the manifest", &n(&short)]);

    // A shard file whose bytes do not match the manifest, and one that is gone.
    let bad = d.join("corrupt-1");
    copy_dir(s1, &bad);
    let f = bad.join("shards/part-00004.parquet");
    let mut bytes = std::fs::read(&f).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x5a;
    std::fs::write(&f, bytes).unwrap();
    refused(&[s0, &bad, s2], &out, &["checksum mismatch", &n(&bad), "part-00004.parquet"]);
    let gone = d.join("gone-1");
    copy_dir(s1, &gone);
    std::fs::remove_file(gone.join("shards/part-00001.parquet")).unwrap();
    refused(&[s0, &gone, s2], &out, &[&n(&gone), "part-00001.parquet", "cannot read"]);

    // campaign.toml edited after the run.
    let edited = d.join("edited-0");
    copy_dir(s0, &edited);
    std::fs::write(edited.join("campaign.toml"), STRIP.replace("seed = 7", "seed = 9")).unwrap();
    refused(&[&edited, s1, s2], &out, &["does not match the manifest's campaign_sha256", &n(&edited)]);

    // Not a shard folder at all.
    let plain = d.join("plain");
    std::fs::create_dir_all(&plain).unwrap();
    refused(&[s0, s1, &plain], &out, &["no manifest.json", &n(&plain)]);
    refused(&[s0, s1, &d.join("nowhere")], &out, &["does not exist", "nowhere"]);

    // --out: non-empty, a file, inside an input.
    std::fs::create_dir_all(&out).unwrap();
    write(&out, "keep.txt", "mine");
    refused(&[s0, s1, s2], &out, &["not empty", &n(&out)]);
    assert_eq!(std::fs::read_to_string(out.join("keep.txt")).unwrap(), "mine");
    let file = write(&d, "a-file", "x");
    refused(&[s0, s1, s2], &file, &["is not a folder"]);
    refused(&[s0, s1, s2], &s1.join("merged"), &["inside the input folder", &n(s1)]);
    assert!(!s1.join("merged").exists());

    // After all that, the good folders still merge.
    let fine = d.join("fine");
    ok(&merge(&[s0, s1, s2], &fine));
    validate(&fine);
}

#[test]
fn a_damaged_or_repeated_task_is_finished_by_resume() {
    let d = scratch("resume");
    let cfg = write(&d, "strip.toml", STRIP);
    let single = d.join("single");
    ok(&generate(&cfg, &single, &[]));
    let p = shards(&cfg, &d.join("three"), 3);

    // A finished task run again: nothing is recomputed and no file changes.
    let before = snapshot(&p[1]);
    let o = generate(&cfg, &p[1], &["--shard", "1/3", "--resume"]);
    ok(&o);
    assert!(String::from_utf8_lossy(&o.stdout).contains("0 computed in 0 shards, 2 shards reused"));
    assert!(before == snapshot(&p[1]), "rerunning a finished task changed its folder");

    // Task 1 as a crash leaves it: its last shard file unwritten (a temporary file left
    // over), the manifest listing only the first and not complete.
    std::fs::remove_file(p[1].join("shards/part-00004.parquet")).unwrap();
    write(&p[1], "shards/part-00004.parquet.tmp", "half a shard");
    let mut m = json(&p[1].join("manifest.json"));
    m["complete"] = serde_json::Value::Bool(false);
    m["shards"].as_array_mut().unwrap().pop();
    std::fs::write(p[1].join("manifest.json"), serde_json::to_string_pretty(&m).unwrap()).unwrap();
    // Task 2's shard file damaged on disk.
    let f = p[2].join("shards/part-00002.parquet");
    let len = std::fs::metadata(&f).unwrap().len();
    std::fs::OpenOptions::new().write(true).open(&f).unwrap().set_len(len / 2).unwrap();

    let out = d.join("merged");
    let inputs: Vec<&Path> = p.iter().map(|p| p.as_path()).collect();
    refused(&inputs, &out, &["incomplete shard folder", "1 of 2 shard files done", &p[1].display().to_string()]);
    ok(&generate(&cfg, &p[1], &["--shard", "1/3", "--resume"]));
    refused(&inputs, &out, &["checksum mismatch", &p[2].display().to_string(), "part-00002.parquet"]);
    // The cluster reruns the tasks exactly as the job script does.
    for (i, s) in p.iter().enumerate() {
        ok(&generate(&cfg, s, &["--shard", &format!("{i}/3"), "--resume", "--threads", "1"]));
    }
    assert!(!p[1].join("shards/part-00004.parquet.tmp").exists());
    ok(&merge(&inputs, &out));
    assert_equals_single_run(&out, &single);
}

#[test]
fn a_task_killed_mid_run_is_finished_by_resume_and_merges() {
    let d = scratch("kill");
    let cfg = write(&d, "beam.toml", &beam());
    let single = d.join("single");
    ok(&generate(&cfg, &single, &["--threads", "2"]));
    let s0 = d.join("shard-0");
    ok(&generate(&cfg, &s0, &["--shard", "0/2", "--threads", "2"]));
    let s1 = d.join("shard-1");
    // SIGKILL task 1 once its manifest lists a first shard (so part of its work is done).
    let mut killed = false;
    for _ in 0..5 {
        let mut child = bin()
            .arg("generate")
            .arg(&cfg)
            .arg("--out")
            .arg(&s1)
            .args(["--shard", "1/2", "--threads", "1", "--quiet", "--force"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let t0 = std::time::Instant::now();
        while child.try_wait().unwrap().is_none() && t0.elapsed().as_secs() < 60 {
            let started = std::fs::read_to_string(s1.join("manifest.json"))
                .ok()
                .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
                .is_some_and(|m| m["shards"].as_array().is_some_and(|a| !a.is_empty()));
            if started {
                child.kill().unwrap();
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        child.wait().unwrap();
        if json(&s1.join("manifest.json"))["complete"] == serde_json::Value::Bool(false) {
            killed = true;
            break;
        }
    }
    assert!(killed, "task 1 always finished before it could be killed; the test did not exercise resume");
    let out = d.join("merged");
    refused(&[&s0, &s1], &out, &["incomplete shard folder", &s1.display().to_string()]);
    let o = generate(&cfg, &s1, &["--shard", "1/2", "--resume", "--threads", "2"]);
    ok(&o);
    assert!(!String::from_utf8_lossy(&o.stdout).contains(" 0 shards reused"), "resume reused nothing");
    ok(&merge(&[&s0, &s1], &out));
    validate(&out);
    assert_eq!(content(&out), content(&single));
    assert_eq!(manifest_sans_sha(&out), manifest_sans_sha(&single));
    assert_eq!(std::fs::read(out.join("README.md")).unwrap(), std::fs::read(single.join("README.md")).unwrap());
}

/// The strip campaign on an extensible design, in shards of 4 so that 10 samples end in a
/// partial shard (which task 0 of 2 owns and grows).
fn sobol(samples: u64) -> String {
    STRIP
        .replace("design = \"lhs\"", "design = \"sobol\"")
        .replace("samples = 40", &format!("samples = {samples}"))
        .replace("shard_rows = 8", "shard_rows = 4")
}

/// Every row with every column (wall time included) of the first `n` rows, one batch each;
/// the file metadata (who wrote each file, when) left out.
fn first_rows(dir: &Path, n: usize) -> Vec<RecordBatch> {
    common::shard_batches(dir)
        .into_iter()
        .flat_map(|b| {
            let fields = b.schema().fields().clone();
            let b = b.with_schema(std::sync::Arc::new(arrow_schema::Schema::new(fields))).unwrap();
            (0..b.num_rows()).map(move |i| b.slice(i, 1)).collect::<Vec<_>>()
        })
        .take(n)
        .collect()
}

/// Night 1: two tasks generate and merge. Night 2: each task grows its own folder with
/// `--shard I/N --extend-to M`, and the merge of the grown folders is the single-process
/// extension of the first merged dataset, row for row (the first rows with their wall times).
#[test]
fn cluster_tasks_extend_their_folders_and_merge_into_the_single_process_extension() {
    let d = scratch("extend");
    let cfg = write(&d, "sobol.toml", &sobol(10));
    let parts = shards(&cfg, &d.join("tasks"), 2);
    let night1 = d.join("night1");
    ok(&merge(&[&parts[0], &parts[1]], &night1));
    let single = d.join("single");
    copy_dir(&night1, &single);
    ok(&generate(&cfg, &single, &["--extend-to", "21"]));
    validate(&single);

    // A task's folder grows only with its own label; refused, nothing changes.
    let before = snapshot(&parts[1]);
    for (extra, want) in [
        (vec!["--extend-to", "21"], "was generated with --shard 1/2, not no --shard (a whole run)"),
        (vec!["--shard", "0/2", "--extend-to", "21"], "was generated with --shard 1/2, not --shard 0/2"),
        (vec!["--shard", "1/3", "--extend-to", "21"], "was generated with --shard 1/2, not --shard 1/3"),
    ] {
        let o = generate(&cfg, &parts[1], &extra);
        assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(String::from_utf8_lossy(&o.stderr).contains(want), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let o = generate(&cfg, &night1, &["--shard", "0/2", "--extend-to", "21"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not --shard 0/2"), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(before == snapshot(&parts[1]), "a refused extension changed the folder");

    // Task 0 alone grown: the folders now hold different campaigns and merge says so.
    ok(&generate(&cfg, &parts[0], &["--shard", "0/2", "--extend-to", "21", "--threads", "2"]));
    refused(&[&parts[0], &parts[1]], &d.join("half"), &["campaign mismatch"]);
    ok(&generate(&cfg, &parts[1], &["--shard", "1/2", "--extend-to", "21", "--threads", "2"]));
    let m0 = json(&parts[0].join("manifest.json"));
    assert_eq!(m0["cluster_shard"], "0/2");
    let files: Vec<&str> = m0["shards"].as_array().unwrap().iter().map(|s| s["file"].as_str().unwrap()).collect();
    assert_eq!(files, ["shards/part-00000.parquet", "shards/part-00002.parquet", "shards/part-00004.parquet"]);
    assert!(m0.get("extension").is_none(), "{m0}");

    let night2 = d.join("night2");
    ok(&merge(&[&parts[0], &parts[1]], &night2));
    validate(&night2);
    assert_eq!(common::rows_without_wall_time(&night2), common::rows_without_wall_time(&single));
    assert_eq!(first_rows(&night2, 10), first_rows(&night1, 10));
    assert_eq!(first_rows(&single, 10), first_rows(&night1, 10));
    assert_eq!(manifest_sans_sha(&night2), manifest_sans_sha(&single));
    assert_eq!(stats_sans_wall(&night2), stats_sans_wall(&single));
    // Full shards of night 1 are the same files in both.
    for k in [0, 1] {
        let f = format!("shards/part-0000{k}.parquet");
        assert_eq!(std::fs::read(night2.join(&f)).unwrap(), std::fs::read(night1.join(&f)).unwrap(), "{f}");
    }
    // Each task's history says what it added.
    let h0 = std::fs::read_to_string(parts[0].join("history.jsonl")).unwrap();
    let added: Vec<u64> = h0
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["rows_added"].as_u64().unwrap())
        .collect();
    assert_eq!(added, [6, 6], "task 0 computed rows 0..4 and 8..10, then 10..12 and 16..20: {h0}");
    // The merged folder's history: both tasks' runs of both nights, oldest first, then the
    // merge; `inspect --history` draws the runs that computed rows.
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(night2.join("history.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let runs: Vec<(&str, &str, u64)> = lines
        .iter()
        .map(|l| {
            (
                l["command"].as_str().unwrap(),
                l["cluster_shard"].as_str().unwrap_or("-"),
                l["rows_added"].as_u64().unwrap(),
            )
        })
        .collect();
    let mut tasks: Vec<_> = runs[..4].to_vec();
    tasks.sort();
    assert_eq!(
        tasks,
        // `shards` runs the first night with --resume, as the cluster job scripts do.
        [("extend", "0/2", 6), ("extend", "1/2", 5), ("resume", "0/2", 6), ("resume", "1/2", 4)],
        "{runs:?}"
    );
    assert_eq!(runs[4], ("merge", "-", 21), "{runs:?}");
    let started: Vec<&str> = lines.iter().map(|l| l["started"].as_str().unwrap()).collect();
    assert!(started.windows(2).all(|w| w[0] <= w[1]), "{started:?}");
    let pics = d.join("history-pictures");
    let o = bin().args(["inspect", "--history"]).arg(&night2).arg("--out").arg(&pics).output().unwrap();
    ok(&o);
    let t = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(t.contains("history.png: Run history") && pics.join("history.png").is_file(), "{t}");
    assert_eq!(t.lines().filter(|l| l.contains(" 0/2 ") || l.contains(" 1/2 ")).count(), 4, "{t}");
    let _ = std::fs::remove_dir_all(&d);
}
