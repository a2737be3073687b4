//! What a dataset folder survives beyond a crash: a second writer, a tampered or edited
//! manifest, stray files, and inputs that would silently resolve a conflict.

mod common;
use common::bin;

use std::path::{Path, PathBuf};
use std::process::Stdio;

const STRIP: &str = common::STRIP_CAMPAIGN;

/// Long enough (256 beam samples on one thread, seconds) to meet a second writer.
fn slow() -> String {
    common::BEAM_CAMPAIGN.replace("samples = 64", "samples = 256")
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn generate(campaign: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    bin().arg("generate").arg(campaign).arg("--out").arg(out).arg("--quiet").args(extra).output().unwrap()
}

/// A one-thread `generate` in the background, its stderr captured.
fn spawn_generate(cfg: &Path, out: &Path) -> std::process::Child {
    bin()
        .arg("generate")
        .arg(cfg)
        .arg("--out")
        .arg(out)
        .args(["--quiet", "--threads", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Waits (at most a minute) until `path` exists.
fn wait_for(path: &Path) {
    let t0 = std::time::Instant::now();
    while !path.exists() {
        assert!(t0.elapsed().as_secs() < 60, "{} never appeared", path.display());
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// A second `generate` on a folder being written is refused, naming the writer's pid
/// and host; the first run finishes and its dataset validates.
#[test]
fn a_second_writer_is_refused() {
    let d = common::scratch("rel", "lock");
    let cfg = write(&d, "slow.toml", &slow());
    let out = d.join("ds");
    let mut first = spawn_generate(&cfg, &out);
    wait_for(&out.join(".morphgen-writer"));
    for extra in [&[][..], &["--resume"][..], &["--force"][..], &["--resume", "--shard", "0/2"][..]] {
        let o = generate(&cfg, &out, extra);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains("another morphgen is writing") && e.contains(&format!("pid {}", first.id())), "{e}");
    }
    let status = first.wait().unwrap();
    assert!(status.success());
    assert!(!out.join(".morphgen-writer").exists(), "the writer's note is removed at the end");
    let o = bin().arg("validate").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
    let _ = std::fs::remove_dir_all(&d);
}

fn edit_manifest(dir: &Path, f: impl Fn(&mut serde_json::Value)) {
    let p = dir.join("manifest.json");
    let mut m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    f(&mut m);
    std::fs::write(&p, serde_json::to_string_pretty(&m).unwrap()).unwrap();
}

/// A manifest naming a path outside the folder, or an edited range, is refused by
/// `--force`, `--resume` and `validate`, and nothing it names is deleted or reused.
#[test]
fn a_tampered_manifest_is_never_followed() {
    let d = common::scratch("rel", "tamper");
    let cfg = write(&d, "strip.toml", STRIP);
    let victim = write(&d, "victim.txt", "keep me");
    type Edit = Box<dyn Fn(&mut serde_json::Value)>;
    let cases: Vec<(&str, Edit)> = vec![
        ("path outside", Box::new(|m| m["shards"][0]["file"] = "../../victim.txt".into())),
        ("other shard's file", Box::new(|m| m["shards"][0]["file"] = "shards/part-00001.parquet".into())),
        ("edited index_lo", Box::new(|m| m["shards"][1]["index_lo"] = 9.into())),
        ("edited rows", Box::new(|m| m["shards"][1]["rows"] = 5.into())),
        ("failed above rows", Box::new(|m| m["shards"][1]["failed"] = 9.into())),
        (
            "duplicate entry",
            Box::new(|m| {
                let e = m["shards"][0].clone();
                m["shards"].as_array_mut().unwrap().push(e);
            }),
        ),
        ("edited n_shards", Box::new(|m| m["n_shards"] = 7.into())),
    ];
    for (name, edit) in cases {
        let ds = d.join(name.replace(' ', "_"));
        assert!(generate(&cfg, &ds, &[]).status.success());
        edit_manifest(&ds, &edit);
        for extra in [&["--force"][..], &["--resume"][..]] {
            let o = generate(&cfg, &ds, extra);
            assert_eq!(o.status.code(), Some(2), "{name} {extra:?}: {}", stderr(&o));
            assert!(stderr(&o).contains("manifest.json") && stderr(&o).contains("shard"), "{name}: {}", stderr(&o));
        }
        let o = bin().arg("validate").arg(&ds).output().unwrap();
        assert!(!o.status.success(), "{name}: validate accepted it");
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep me", "{name}");
        assert!(ds.join("shards/part-00000.parquet").is_file(), "{name}: a shard was deleted");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// The manifest without its checksums (a recomputed shard, and so stats.json and the card,
/// differ in the wall-time column).
fn manifest_sans_sha(dir: &Path) -> serde_json::Value {
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    m.as_object_mut().unwrap().remove("summaries_sha256");
    for e in m["shards"].as_array_mut().unwrap() {
        e.as_object_mut().unwrap().remove("sha256");
        e.as_object_mut().unwrap().remove("provenance");
    }
    m
}

/// An edited failure count that stays plausible passes the manifest check, but `--resume`
/// compares it with the shard's own rows, says which shard it recomputes, and ends with
/// the manifest of an untouched run (checksums aside) that validates.
#[test]
fn resume_rederives_entries_from_the_shards() {
    let d = common::scratch("rel", "rederive");
    let cfg = write(&d, "strip.toml", STRIP);
    let ds = d.join("ds");
    assert!(generate(&cfg, &ds, &[]).status.success());
    let original = manifest_sans_sha(&ds);
    edit_manifest(&ds, |m| m["shards"][2]["failed"] = 3.into());
    let o = generate(&cfg, &ds, &["--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("shards/part-00002.parquet") && stderr(&o).contains("recomputing"), "{}", stderr(&o));
    assert_eq!(manifest_sans_sha(&ds), original);
    assert!(bin().arg("validate").arg(&ds).output().unwrap().status.success());
    // A shard whose bytes changed is named too.
    let p = ds.join("shards/part-00001.parquet");
    let mut bytes = std::fs::read(&p).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0xff;
    std::fs::write(&p, bytes).unwrap();
    let o = generate(&cfg, &ds, &["--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("part-00001") && stderr(&o).contains("SHA-256"), "{}", stderr(&o));
    assert_eq!(manifest_sans_sha(&ds), original);
    assert!(bin().arg("validate").arg(&ds).output().unwrap().status.success());
    let _ = std::fs::remove_dir_all(&d);
}

/// A stray Parquet file in shards/ (readers would see duplicate rows) fails `validate`.
#[test]
fn validate_names_stray_shard_files() {
    let d = common::scratch("rel", "stray");
    let cfg = write(&d, "strip.toml", STRIP);
    let ds = d.join("ds");
    assert!(generate(&cfg, &ds, &[]).status.success());
    std::fs::copy(ds.join("shards/part-00000.parquet"), ds.join("shards/copy.parquet")).unwrap();
    let o = bin().arg("validate").arg(&ds).output().unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
    assert!(!o.status.success() && text.contains("shards/copy.parquet"), "{text}");
    let _ = std::fs::remove_dir_all(&d);
}

/// A key both fixed and sampled is refused, naming it.
#[test]
fn fixed_and_sampled_key_is_refused() {
    let d = common::scratch("rel", "both");
    let cfg = write(&d, "c.toml", &format!("{STRIP}\n[fixed.material]\nt_ni = \"70 degC\"\n"));
    let o = generate(&cfg, &d.join("ds"), &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("material.t_ni") && stderr(&o).contains("[fixed.material]"), "{}", stderr(&o));
    assert!(!d.join("ds").exists(), "a refused input creates no folder");
    let _ = std::fs::remove_dir_all(&d);
}

/// SIGTERM (a scheduler's stop) ends `generate` with one line that says the folder is
/// resumable and how; `--resume` then finishes it into a valid dataset.
#[test]
fn sigterm_says_how_to_resume() {
    let d = common::scratch("rel", "sigterm");
    let cfg = write(&d, "slow.toml", &slow());
    let out = d.join("ds");
    let first = spawn_generate(&cfg, &out);
    wait_for(&out.join("shards/part-00001.parquet"));
    let killed = std::process::Command::new("kill").args(["-TERM", &first.id().to_string()]).status().unwrap();
    assert!(killed.success());
    let o = first.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(128 + 15), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("interrupted (SIGTERM)") && e.contains("--resume") && e.contains("resumable"), "{e}");
    let o = generate(&cfg, &out, &["--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(bin().arg("validate").arg(&out).output().unwrap().status.success());
    let _ = std::fs::remove_dir_all(&d);
}
