//! A dataset folder against links that lead out of it, kills during an extension and a
//! first night, a history that must add up to the rows, and the smaller checks of merge,
//! validate and the nightly wrapper.

mod common;
use common::bin;
use common::{json, ok, text};

use std::path::{Path, PathBuf};
use std::process::Output;

/// Two shard files of 8 strip rows (a material point: milliseconds each).
fn small() -> String {
    common::STRIP_CAMPAIGN.replace("samples = 40", "samples = 16")
}

/// An extensible design in shards of 4, so that 10 samples end in a partial shard.
fn sobol(samples: u64) -> String {
    common::STRIP_CAMPAIGN
        .replace("design = \"lhs\"", "design = \"sobol\"")
        .replace("samples = 40", &format!("samples = {samples}"))
        .replace("shard_rows = 8", "shard_rows = 4")
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn run(args: &[&std::ffi::OsStr], fault: Option<&str>) -> Output {
    let mut c = bin();
    c.args(args);
    match fault {
        Some(f) => c.env("MORPHGEN_FAULT_AT", f),
        None => c.env_remove("MORPHGEN_FAULT_AT"),
    };
    c.output().unwrap()
}

fn generate(cfg: &Path, out: &Path, extra: &[&str], fault: Option<&str>) -> Output {
    let mut args: Vec<&std::ffi::OsStr> = vec!["generate".as_ref(), cfg.as_ref(), "--out".as_ref(), out.as_ref()];
    args.push("--quiet".as_ref());
    args.extend(extra.iter().map(std::ffi::OsStr::new));
    run(&args, fault)
}

fn validate(dir: &Path) -> Output {
    bin().arg("validate").arg(dir).output().unwrap()
}

/// Every file under `dir` with its bytes (links as their targets' names), for "untouched".
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            let md = std::fs::symlink_metadata(&p).unwrap();
            if md.is_dir() {
                stack.push(p);
            } else if md.file_type().is_symlink() {
                out.push((p.clone(), std::fs::read_link(&p).unwrap().to_string_lossy().as_bytes().to_vec()));
            } else {
                out.push((p.clone(), std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

fn symlink(target: &Path, link: &Path) {
    std::os::unix::fs::symlink(target, link).unwrap();
}

/// Refused with exit 2, naming the link and where it points.
fn refused_naming(o: &Output, link: &str, target: &Path) {
    assert_eq!(o.status.code(), Some(2), "{}", text(o));
    let t = text(o);
    assert!(t.contains("symbolic link") && t.contains(&format!("{link} → {}", target.display())), "{t}");
}

/// A linked `shards/`: `--resume` would delete the other folder's `*.tmp` files and take its
/// shards for this dataset's rows, `--force` and `--extend-to` would write there, validate
/// would read there. Every command refuses the folder, and the other folder is untouched.
#[test]
fn a_linked_shards_folder_is_refused_by_every_command_and_nothing_outside_is_touched() {
    let d = common::scratch("links", "shards");
    let cfg = write(&d, "c.toml", &sobol(10));
    let ds = d.join("ds");
    ok(&generate(&cfg, &ds, &[], None));
    let elsewhere = d.join("elsewhere");
    std::fs::rename(ds.join("shards"), &elsewhere).unwrap();
    std::fs::write(elsewhere.join("someone-elses.tmp"), b"keep me").unwrap();
    symlink(&elsewhere, &ds.join("shards"));
    let before = snapshot(&elsewhere);
    for extra in [&["--resume"][..], &["--force"], &["--extend-to", "14"]] {
        let o = generate(&cfg, &ds, extra, None);
        refused_naming(&o, "shards", &elsewhere);
        assert_eq!(snapshot(&elsewhere), before, "{extra:?}");
    }
    for cmd in [&["validate"][..], &["inspect"], &["inspect", "--plots"], &["spot-check", "--random", "2"]] {
        let o = bin().args(cmd).arg(&ds).output().unwrap();
        refused_naming(&o, "shards", &elsewhere);
    }
    assert_eq!(snapshot(&elsewhere), before);
    let _ = std::fs::remove_dir_all(&d);
}

/// A linked history.jsonl (appended to), plots/ or plots/pictures.tmp (overwritten),
/// .write-probe (truncated) or shard file: refused, the file it points to untouched.
#[test]
fn a_linked_file_in_the_folder_is_refused_and_never_written_through() {
    let d = common::scratch("links", "files");
    let cfg = write(&d, "c.toml", &small());
    let victim = write(&d, "victim.txt", "precious\n");
    let victim_dir = d.join("victim-dir");
    std::fs::create_dir_all(&victim_dir).unwrap();
    write(&victim_dir, "coverage.png", "not a picture");
    let reference = d.join("reference");
    ok(&generate(&cfg, &reference, &[], None));
    for (link, target) in [
        ("history.jsonl", &victim),
        (".write-probe", &victim),
        ("plots/pictures.tmp", &victim),
        ("plots", &victim_dir),
        ("shards/part-00001.parquet", &reference.join("shards/part-00001.parquet")),
        ("manifest.tmp", &victim),
    ] {
        let ds = d.join("ds");
        let _ = std::fs::remove_dir_all(&ds);
        // Killed after its first shard: the resume has rows to add, a line to append, pictures to draw.
        let o = generate(&cfg, &ds, &[], Some("7"));
        assert!(!o.status.success());
        let p = ds.join(link);
        if std::fs::symlink_metadata(&p).is_ok_and(|m| m.is_dir()) {
            std::fs::remove_dir_all(&p).unwrap();
        } else {
            let _ = std::fs::remove_file(&p);
        }
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        symlink(target, &p);
        let (v, vd) = (snapshot(&d.join("victim-dir")), std::fs::read(&victim).unwrap());
        let o = generate(&cfg, &ds, &["--resume"], None);
        refused_naming(&o, link, target);
        let o = bin().args(["inspect", "--plots"]).arg(&ds).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{link}: {}", text(&o));
        assert_eq!(std::fs::read(&victim).unwrap(), vd, "{link}");
        assert_eq!(snapshot(&victim_dir), v, "{link}");
        assert!(validate(&reference).status.success(), "{link}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// merge refuses a task folder holding a shard link (it would be hard-linked, as the link,
/// into the merged dataset) and writes nothing.
#[test]
fn merge_refuses_a_task_folder_with_a_linked_shard() {
    let d = common::scratch("links", "merge");
    let cfg = write(&d, "c.toml", &small());
    let parts: Vec<PathBuf> = (0..2).map(|i| d.join(format!("task{i}"))).collect();
    for (i, p) in parts.iter().enumerate() {
        ok(&generate(&cfg, p, &["--shard", &format!("{i}/2")], None));
    }
    let real = d.join("real-part-00001.parquet");
    std::fs::rename(parts[1].join("shards/part-00001.parquet"), &real).unwrap();
    symlink(&real, &parts[1].join("shards/part-00001.parquet"));
    let o = bin().arg("merge").args(&parts).arg("--out").arg(d.join("merged")).output().unwrap();
    refused_naming(&o, "shards/part-00001.parquet", &real);
    assert!(!d.join("merged").exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// The `--out` folder itself may be a link: the user named it on the command line.
#[test]
fn an_out_folder_given_as_a_link_is_used() {
    let d = common::scratch("links", "out");
    let cfg = write(&d, "c.toml", &small());
    std::fs::create_dir_all(d.join("real")).unwrap();
    symlink(&d.join("real"), &d.join("ds"));
    ok(&generate(&cfg, &d.join("ds"), &[], None));
    assert!(d.join("real/manifest.json").is_file());
    assert!(validate(&d.join("ds")).status.success());
    let _ = std::fs::remove_dir_all(&d);
}

/// A kill at every durable step of an extension: a folder whose manifest says complete
/// validates (campaign.toml never runs ahead of the manifest), and `--resume` with the
/// campaign file as it was finishes it into a valid folder.
#[test]
fn a_killed_extension_never_leaves_a_complete_folder_that_fails_validate() {
    let d = common::scratch("links", "extkill");
    let cfg = write(&d, "c.toml", &sobol(10));
    let base = d.join("base");
    ok(&generate(&cfg, &base, &[], None));
    let mut n = 1;
    loop {
        let ds = d.join(format!("ds-{n}"));
        std::fs::create_dir_all(ds.join("shards")).unwrap();
        for sub in ["", "shards"] {
            for e in std::fs::read_dir(base.join(sub)).unwrap() {
                let p = e.unwrap().path();
                if p.is_file() {
                    std::fs::copy(&p, ds.join(sub).join(p.file_name().unwrap())).unwrap();
                }
            }
        }
        let o = generate(&cfg, &ds, &["--extend-to", "18"], Some(&n.to_string()));
        if o.status.success() {
            break;
        }
        if json(&ds.join("manifest.json"))["complete"] == true {
            let v = validate(&ds);
            assert!(v.status.success(), "kill at {n}: {}", text(&v));
        }
        ok(&generate(&cfg, &ds, &["--resume"], None));
        let v = validate(&ds);
        assert!(v.status.success(), "kill at {n}, resumed: {}", text(&v));
        let _ = std::fs::remove_dir_all(&ds);
        n += 1;
    }
    assert!(n > 3, "the extension has more than {n} durable steps");
    let _ = std::fs::remove_dir_all(&d);
}

/// The computing lines of history.jsonl (merges left out) as (rows added, failed rows).
fn history_sums(dir: &Path) -> (u64, u64, Vec<String>) {
    let (entries, warnings) = morphgen::dataset::history::read(dir).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    let computing: Vec<_> = entries.iter().filter(|e| e.command != "merge").collect();
    (
        computing.iter().map(|e| e.rows_added).sum(),
        computing.iter().map(|e| e.failures_by_class.values().sum::<u64>()).sum(),
        computing.iter().map(|e| e.command.clone()).collect(),
    )
}

fn manifest_sums(dir: &Path) -> (u64, u64) {
    let m = json(&dir.join("manifest.json"));
    let shards = m["shards"].as_array().unwrap();
    (
        shards.iter().map(|s| s["rows"].as_u64().unwrap()).sum(),
        shards.iter().map(|s| s["failed"].as_u64().unwrap()).sum(),
    )
}

/// A run killed at any durable step writes no line; the resume's "unlogged" line accounts
/// for the rows (and failures) it left, so the rows added over the history are the rows
/// of the folder; the same through a killed extension.
#[test]
fn the_history_adds_up_to_the_rows_after_a_kill_at_every_step() {
    let d = common::scratch("links", "histkill");
    let cfg = write(&d, "c.toml", &sobol(10));
    let mut n = 1;
    loop {
        let ds = d.join(format!("ds-{n}"));
        let o = generate(&cfg, &ds, &[], Some(&n.to_string()));
        let done = o.status.success();
        ok(&generate(&cfg, &ds, &["--resume"], None));
        let (rows, failed, cmds) = history_sums(&ds);
        assert_eq!((rows, failed), manifest_sums(&ds), "kill at {n}: {cmds:?}");
        // Grown, killed at step n of the extension, finished.
        let o = generate(&cfg, &ds, &["--extend-to", "18"], Some(&n.to_string()));
        if !o.status.success() {
            ok(&generate(&cfg, &ds, &["--resume"], None));
            if json(&ds.join("manifest.json"))["samples"] == 10 {
                ok(&generate(&cfg, &ds, &["--extend-to", "18"], None));
            }
        }
        let (rows, failed, cmds) = history_sums(&ds);
        assert_eq!(rows, 18, "kill at {n} of the extension: {cmds:?}");
        assert_eq!((rows, failed), manifest_sums(&ds), "kill at {n} of the extension: {cmds:?}");
        let _ = std::fs::remove_dir_all(&ds);
        if done {
            break;
        }
        n += 1;
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// A torn last line (a killed append) stays one skipped line: the next run's line is kept.
#[test]
fn a_torn_history_line_does_not_swallow_the_next_runs_line() {
    let d = common::scratch("links", "torn");
    let cfg = write(&d, "c.toml", &sobol(10));
    let ds = d.join("ds");
    ok(&generate(&cfg, &ds, &[], None));
    let h = ds.join("history.jsonl");
    let mut text = std::fs::read_to_string(&h).unwrap();
    text.push_str("{\"command\": \"gen");
    std::fs::write(&h, text).unwrap();
    ok(&generate(&cfg, &ds, &["--extend-to", "14"], None));
    let (entries, warnings) = morphgen::dataset::history::read(&ds).unwrap();
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    let cmds: Vec<&str> = entries.iter().map(|e| e.command.as_str()).collect();
    assert_eq!(cmds, ["generate", "extend"]);
    let _ = std::fs::remove_dir_all(&d);
}

fn night(cfg: &Path, ds: &Path, per_night: &str, env: &[(&str, &str)]) -> Output {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/nightly/nightly.sh");
    let mut c = std::process::Command::new("bash");
    c.arg(script).arg(cfg).arg(ds).arg(per_night).env("MORPHGEN", env!("CARGO_BIN_EXE_morphgen"));
    c.env("MORPHGEN_NIGHTLY_CHECK_ROWS", "4").env("MORPHGEN_THREADS", "2").env_remove("MORPHGEN_FAULT_AT");
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

/// A first night killed before its first manifest is resumed by the next night, which
/// then validates and passes the drift guard.
#[test]
fn a_first_night_killed_before_its_manifest_is_resumed_by_the_next() {
    let d = common::scratch("links", "night1");
    let cfg = write(&d, "c.toml", &sobol(10));
    for n in 1..=3 {
        let ds = d.join(format!("ds-{n}"));
        let o = night(&cfg, &ds, "6", &[("MORPHGEN_FAULT_AT", &n.to_string())]);
        assert!(!o.status.success(), "kill at {n}: {}", text(&o));
        assert!(!ds.join("manifest.json").exists(), "kill at {n}: killed after its first manifest");
        let o = night(&cfg, &ds, "6", &[]);
        ok(&o);
        assert!(text(&o).contains("drift check passed"), "{}", text(&o));
        assert_eq!(json(&ds.join("manifest.json"))["samples"], 10);
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// PER_NIGHT, K and the tolerance are checked before any work: out of range is exit 2
/// naming the setting and its allowed range, and the dataset is not grown.
#[test]
fn the_nightly_settings_are_checked_before_the_dataset_is_grown() {
    let d = common::scratch("links", "nightbad");
    let cfg = write(&d, "c.toml", &sobol(10));
    let ds = d.join("ds");
    ok(&night(&cfg, &ds, "6", &[]));
    let before = snapshot(&ds);
    for (per_night, env, key) in [
        ("99999999999999999999", &[][..], "PER_NIGHT"),
        ("9223372036854775807", &[], "PER_NIGHT"),
        ("100000001", &[], "PER_NIGHT"),
        ("6", &[("MORPHGEN_NIGHTLY_TOLERANCE", "abc")], "MORPHGEN_NIGHTLY_TOLERANCE"),
        ("6", &[("MORPHGEN_NIGHTLY_TOLERANCE", "-1")], "MORPHGEN_NIGHTLY_TOLERANCE"),
        ("6", &[("MORPHGEN_NIGHTLY_TOLERANCE", "1e999")], "MORPHGEN_NIGHTLY_TOLERANCE"),
        ("6", &[("MORPHGEN_NIGHTLY_CHECK_ROWS", "0")], "MORPHGEN_NIGHTLY_CHECK_ROWS"),
        ("6", &[("MORPHGEN_NIGHTLY_CHECK_ROWS", "x")], "MORPHGEN_NIGHTLY_CHECK_ROWS"),
    ] {
        let o = night(&cfg, &ds, per_night, env);
        assert_eq!(o.status.code(), Some(2), "{key}: {}", text(&o));
        assert!(text(&o).contains(key) && text(&o).contains("allowed"), "{}", text(&o));
        assert_eq!(snapshot(&ds), before, "{key} {per_night}");
    }
    // A leading zero is a decimal count, not octal.
    ok(&night(&cfg, &ds, "08", &[]));
    assert_eq!(json(&ds.join("manifest.json"))["samples"], 18);
    let _ = std::fs::remove_dir_all(&d);
}

/// A task folder whose shard file was swapped for another shard's (checksum fixed in the
/// manifest) is refused by merge from the file's own index column: no duplicate indices
/// are published.
#[test]
fn merge_refuses_a_swapped_shard_whose_checksum_was_fixed() {
    let d = common::scratch("links", "swap");
    let cfg = write(&d, "c.toml", common::STRIP_CAMPAIGN);
    let parts: Vec<PathBuf> = (0..2).map(|i| d.join(format!("task{i}"))).collect();
    for (i, p) in parts.iter().enumerate() {
        ok(&generate(&cfg, p, &["--shard", &format!("{i}/2")], None));
    }
    // Task 0 holds shards 0, 2 and 4: shard 2's file becomes a copy of shard 0's.
    let (from, to) = (parts[0].join("shards/part-00000.parquet"), parts[0].join("shards/part-00002.parquet"));
    std::fs::copy(&from, &to).unwrap();
    let mp = parts[0].join("manifest.json");
    let mut m = json(&mp);
    let sha = morphgen::dataset::manifest::file_sha256(&to).unwrap();
    for e in m["shards"].as_array_mut().unwrap() {
        if e["file"] == "shards/part-00002.parquet" {
            e["sha256"] = sha.clone().into();
        }
    }
    std::fs::write(&mp, serde_json::to_string_pretty(&m).unwrap()).unwrap();
    let o = bin().arg("merge").args(&parts).arg("--out").arg(d.join("merged")).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("part-00002.parquet") && text(&o).contains("has index 0"), "{}", text(&o));
    assert!(!d.join("merged").exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// validate compares each shard's provenance in the manifest with the file's own metadata,
/// and the provenance records whether the build's sources were those of its commit.
#[test]
fn validate_finds_provenance_edited_in_the_manifest() {
    let d = common::scratch("links", "prov");
    let cfg = write(&d, "c.toml", &small());
    let ds = d.join("ds");
    ok(&generate(&cfg, &ds, &[], None));
    let mp = ds.join("manifest.json");
    let mut m = json(&mp);
    m["shards"][1]["provenance"]["host"] = "another-host".into();
    std::fs::write(&mp, serde_json::to_string_pretty(&m).unwrap()).unwrap();
    let o = validate(&ds);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("part-00001.parquet: provenance differs") && t.contains("host \"another-host\""), "{t}");
    assert!(m["shards"][0]["provenance"]["git_dirty"].is_boolean(), "{m}");
    let _ = std::fs::remove_dir_all(&d);
}

/// The next merge removes only its own killed assembly folders (a folder with merge's
/// marker naming the dead pid); a folder of that name without the marker, or a link of
/// that name, is left with everything it holds or points to.
#[test]
fn dead_merge_cleanup_removes_only_merges_own_folders() {
    let d = common::scratch("links", "deadmerge");
    let cfg = write(&d, "c.toml", &small());
    let parts: Vec<PathBuf> = (0..2).map(|i| d.join(format!("task{i}"))).collect();
    for (i, p) in parts.iter().enumerate() {
        ok(&generate(&cfg, p, &["--shard", &format!("{i}/2")], None));
    }
    // No process has these pids (above the kernel's pid_max).
    let own = d.join(".merged.merge-4194305");
    std::fs::create_dir_all(own.join("shards")).unwrap();
    std::fs::write(own.join(".morphgen-merge"), "{\"pid\": 4194305}").unwrap();
    let foreign = d.join(".merged.merge-4194306");
    std::fs::create_dir_all(&foreign).unwrap();
    write(&foreign, "thesis.tex", "years of work");
    let target = d.join("target");
    std::fs::create_dir_all(&target).unwrap();
    write(&target, ".morphgen-merge", "{\"pid\": 4194307}");
    write(&target, "data.bin", "more work");
    symlink(&target, &d.join(".merged.merge-4194307"));
    let o = bin().arg("merge").args(&parts).arg("--out").arg(d.join("merged")).output().unwrap();
    ok(&o);
    assert!(!own.exists(), "the dead merge's own folder is still there");
    assert!(foreign.join("thesis.tex").is_file());
    assert!(target.join("data.bin").is_file() && d.join(".merged.merge-4194307").exists());
    assert!(!d.join("merged/.morphgen-merge").exists(), "the marker is not part of the dataset");
    assert!(validate(&d.join("merged")).status.success());
    let _ = std::fs::remove_dir_all(&d);
}
