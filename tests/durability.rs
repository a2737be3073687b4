//! A dataset folder against a crash or a full disk at every durable step of `generate`
//! (the MORPHGEN_FAULT_AT hook in src/atomic.rs), and against each way of damaging a
//! finished folder, with what `validate` and `--resume` then do.

mod common;
use common::bin;

use std::path::{Path, PathBuf};

/// Two shard files of 8 strip rows: every durable step of a run, in under a second.
fn campaign() -> String {
    common::STRIP_CAMPAIGN.replace("samples = 40", "samples = 16")
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn generate(cfg: &Path, out: &Path, extra: &[&str], fault: Option<&str>) -> std::process::Output {
    let mut c = bin();
    c.arg("generate").arg(cfg).arg("--out").arg(out).arg("--quiet").args(extra);
    match fault {
        Some(f) => c.env("MORPHGEN_FAULT_AT", f),
        None => c.env_remove("MORPHGEN_FAULT_AT"),
    };
    c.output().unwrap()
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

fn validate(dir: &Path) -> (bool, String) {
    let o = bin().arg("validate").arg(dir).output().unwrap();
    (o.status.success(), format!("{}{}", String::from_utf8_lossy(&o.stdout), stderr(&o)))
}

/// The folder after `--resume` holds the rows of the uninterrupted run, validates, and no
/// temporary file is left.
fn assert_resumes_to(cfg: &Path, ds: &Path, reference: &Path, what: &str) {
    let o = generate(cfg, ds, &["--resume"], None);
    assert!(o.status.success(), "{what}: --resume failed: {}", stderr(&o));
    assert_eq!(common::rows_without_wall_time(ds), common::rows_without_wall_time(reference), "{what}");
    let (ok, text) = validate(ds);
    assert!(ok, "{what}: {text}");
    assert_eq!(common::temp_files(ds), Vec::<PathBuf>::new(), "{what}: temporary files left");
}

/// A kill just before each fsync and rename of a run (every one of them, in turn) leaves a
/// folder that `--resume` finishes into the rows of an uninterrupted run.
#[test]
fn a_crash_at_every_durable_step_resumes_to_the_same_rows() {
    let d = common::scratch("dur", "crash");
    let cfg = write(&d, "c.toml", &campaign());
    let reference = d.join("reference");
    assert!(generate(&cfg, &reference, &[], None).status.success());
    let mut n = 1;
    loop {
        let ds = d.join(format!("kill-{n}"));
        let o = generate(&cfg, &ds, &[], Some(&n.to_string()));
        if o.status.success() {
            break;
        }
        assert_eq!(o.status.code(), None, "step {n}: not killed: {}", stderr(&o));
        assert_resumes_to(&cfg, &ds, &reference, &format!("killed at durable step {n}"));
        let _ = std::fs::remove_dir_all(&ds);
        n += 1;
    }
    // Three steps per file: the writer's note, campaign, manifests, 2 shards, stats, card.
    assert!(n > 20, "only {} durable steps were met", n - 1);
    let _ = std::fs::remove_dir_all(&d);
}

/// A full disk at any durable step exits 1 with "disk full" and the file it was writing,
/// leaves no temporary file behind, and `--resume` then finishes the run.
#[test]
fn disk_full_at_every_durable_step_is_reported_and_resumable() {
    let d = common::scratch("dur", "enospc");
    let cfg = write(&d, "c.toml", &campaign());
    let reference = d.join("reference");
    assert!(generate(&cfg, &reference, &[], None).status.success());
    let mut n = 1;
    loop {
        let ds = d.join(format!("full-{n}"));
        let o = generate(&cfg, &ds, &[], Some(&format!("{n}:enospc")));
        if o.status.success() {
            break;
        }
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "step {n}: {e}");
        assert!(e.contains("disk full") && e.contains(&ds.display().to_string()), "step {n}: {e}");
        assert_resumes_to(&cfg, &ds, &reference, &format!("disk full at durable step {n}"));
        let _ = std::fs::remove_dir_all(&ds);
        n += 1;
    }
    assert!(n > 20, "only {} durable steps were met", n - 1);
    let _ = std::fs::remove_dir_all(&d);
}

type Damage = Box<dyn Fn(&Path)>;

fn edit_manifest(f: impl Fn(&mut serde_json::Value) + 'static) -> Damage {
    Box::new(move |ds: &Path| {
        let p = ds.join("manifest.json");
        let mut m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
        f(&mut m);
        std::fs::write(&p, serde_json::to_string_pretty(&m).unwrap()).unwrap();
    })
}

/// What `--resume` does with a damaged folder.
enum Resume {
    /// Exit 0, says this (the shard it recomputes), and ends with the reference rows and
    /// a valid folder.
    Repairs(&'static str),
    /// Exit 2 naming this; nothing changes.
    Refuses(&'static str),
    /// Exit 0, but the damage is not the run's to undo (a file it did not write): validate
    /// still names it.
    Keeps,
}

/// Each way of damaging a finished folder, the problem `validate` names, and what
/// `--resume` does.
#[test]
fn corruption_table() {
    let d = common::scratch("dur", "table");
    let cfg = write(&d, "c.toml", &campaign());
    let reference = d.join("reference");
    assert!(generate(&cfg, &reference, &[], None).status.success());
    let shard = |k: u32| format!("shards/part-{k:05}.parquet");
    let cases: Vec<(&str, Damage, &str, Resume)> = vec![
        (
            "flipped byte",
            Box::new(move |ds: &Path| {
                let p = ds.join(shard(1));
                let mut b = std::fs::read(&p).unwrap();
                let mid = b.len() / 2;
                b[mid] ^= 0x55;
                std::fs::write(&p, b).unwrap();
            }),
            "SHA-256",
            Resume::Repairs("part-00001.parquet"),
        ),
        (
            "truncated shard",
            Box::new(move |ds: &Path| {
                let p = ds.join(shard(0));
                let b = std::fs::read(&p).unwrap();
                std::fs::write(&p, &b[..b.len() / 3]).unwrap();
            }),
            "part-00000.parquet",
            Resume::Repairs("part-00000.parquet"),
        ),
        (
            "garbage shard",
            Box::new(move |ds: &Path| std::fs::write(ds.join(shard(1)), b"not parquet").unwrap()),
            "part-00001.parquet",
            Resume::Repairs("part-00001.parquet"),
        ),
        (
            "deleted shard",
            Box::new(move |ds: &Path| std::fs::remove_file(ds.join(shard(1))).unwrap()),
            "part-00001.parquet",
            Resume::Repairs("part-00001.parquet"),
        ),
        (
            "stray file",
            Box::new(move |ds: &Path| {
                std::fs::copy(ds.join(shard(0)), ds.join("shards/extra.parquet")).unwrap();
            }),
            "shards/extra.parquet",
            Resume::Keeps,
        ),
        (
            "edited failed count",
            edit_manifest(|m| m["shards"][1]["failed"] = 2.into()),
            "failed rows",
            Resume::Repairs("part-00001.parquet"),
        ),
        ("edited samples", edit_manifest(|m| m["samples"] = 24.into()), "n_shards", Resume::Refuses("manifest.json")),
        ("edited n_shards", edit_manifest(|m| m["n_shards"] = 3.into()), "n_shards", Resume::Refuses("manifest.json")),
        (
            "edited cluster_shard",
            edit_manifest(|m| m["cluster_shard"] = "0/2".into()),
            "not a shard of cluster task 0/2",
            Resume::Refuses("--shard"),
        ),
        (
            "duplicate entry",
            edit_manifest(|m| {
                let e = m["shards"][0].clone();
                m["shards"].as_array_mut().unwrap().push(e);
            }),
            "listed twice",
            Resume::Refuses("listed twice"),
        ),
        (
            "path outside the folder",
            edit_manifest(|m| m["shards"][0]["file"] = "../c.toml".into()),
            "../c.toml",
            Resume::Refuses("manifest.json"),
        ),
        (
            "edited stats.json",
            Box::new(|ds: &Path| {
                let p = ds.join("stats.json");
                let t = std::fs::read_to_string(&p).unwrap().replacen("\"ok\": 16", "\"ok\": 15", 1);
                std::fs::write(&p, t).unwrap();
            }),
            "stats.json",
            Resume::Repairs(""),
        ),
        (
            "deleted stats.json",
            Box::new(|ds: &Path| std::fs::remove_file(ds.join("stats.json")).unwrap()),
            "stats.json",
            Resume::Repairs(""),
        ),
        (
            "edited README.md",
            Box::new(|ds: &Path| {
                let p = ds.join("README.md");
                let t = std::fs::read_to_string(&p).unwrap().replace("0 failed", "no failed");
                std::fs::write(&p, t).unwrap();
            }),
            "README.md",
            Resume::Repairs(""),
        ),
        (
            "deleted README.md",
            Box::new(|ds: &Path| std::fs::remove_file(ds.join("README.md")).unwrap()),
            "README.md",
            Resume::Repairs(""),
        ),
    ];
    for (name, damage, problem, resume) in cases {
        let ds = d.join(name.replace(' ', "_"));
        assert!(generate(&cfg, &ds, &[], None).status.success());
        assert!(validate(&ds).0, "{name}: the fresh folder must validate");
        damage(&ds);
        let (ok, text) = validate(&ds);
        assert!(!ok && text.contains(problem), "{name}: validate must fail naming `{problem}`: {text}");
        let o = generate(&cfg, &ds, &["--resume"], None);
        match resume {
            Resume::Repairs(says) => {
                assert!(o.status.success(), "{name}: {}", stderr(&o));
                assert!(stderr(&o).contains(says), "{name}: --resume must name {says}: {}", stderr(&o));
                assert_eq!(common::rows_without_wall_time(&ds), common::rows_without_wall_time(&reference), "{name}");
                let (ok, text) = validate(&ds);
                assert!(ok, "{name}: after --resume: {text}");
            }
            Resume::Refuses(says) => {
                assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
                assert!(stderr(&o).contains(says), "{name}: {}", stderr(&o));
                assert!(!validate(&ds).0, "{name}: still invalid");
                assert!(d.join("c.toml").is_file() && ds.join(shard(0)).is_file(), "{name}: a file was removed");
            }
            Resume::Keeps => {
                assert!(o.status.success(), "{name}: {}", stderr(&o));
                let (ok, text) = validate(&ds);
                assert!(!ok && text.contains(problem), "{name}: {text}");
            }
        }
        let _ = std::fs::remove_dir_all(&ds);
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// `inspect` on a folder with a shard missing says so before its counts.
#[test]
fn inspect_warns_about_missing_shards() {
    let d = common::scratch("dur", "inspect");
    let cfg = write(&d, "c.toml", &campaign());
    let ds = d.join("ds");
    assert!(generate(&cfg, &ds, &[], None).status.success());
    let o = bin().arg("inspect").arg(&ds).output().unwrap();
    assert!(o.status.success() && !String::from_utf8_lossy(&o.stdout).contains("missing"));
    std::fs::remove_file(ds.join("shards/part-00001.parquet")).unwrap();
    let o = bin().arg("inspect").arg(&ds).output().unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
    assert!(text.contains("warning: 1 shard(s) missing (shards/part-00001.parquet)"), "{text}");
    let _ = std::fs::remove_dir_all(&d);
}

/// A killed merge's assembly folder `.OUT.merge-PID` is removed by the next merge into OUT.
#[test]
fn a_killed_merges_folder_is_removed_by_the_next_merge() {
    let d = common::scratch("dur", "merge");
    let cfg = write(&d, "c.toml", &campaign());
    let parts: Vec<PathBuf> = (0..2).map(|i| d.join(format!("task{i}"))).collect();
    for (i, p) in parts.iter().enumerate() {
        assert!(generate(&cfg, p, &["--shard", &format!("{i}/2")], None).status.success());
    }
    // No process has this pid (above the kernel's pid_max).
    let dead = d.join(".merged.merge-4194305");
    std::fs::create_dir_all(dead.join("shards")).unwrap();
    // The marker a merge writes into its assembly folder first.
    std::fs::write(dead.join(".morphgen-merge"), "{\"pid\": 4194305}").unwrap();
    let o = bin().arg("merge").args(&parts).arg("--out").arg(d.join("merged")).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!dead.exists(), "the dead merge's folder is still there");
    assert!(validate(&d.join("merged")).0);
    let _ = std::fs::remove_dir_all(&d);
}
