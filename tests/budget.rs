//! Every sample is bounded: inputs whose step count exceeds the budget are refused before
//! anything runs, an overrun while running is a failed row of class `budget_exceeded`,
//! and every failure carries a stable `reason_class`.

mod common;
use common::bin;

use arrow_array::Array;
use arrow_array::cast::AsArray;
use std::path::{Path, PathBuf};

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

fn config(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("configs").join(name)
}

/// `morphgen run` with `--set` overrides into a scratch folder.
fn run(d: &Path, cfg: &str, set: &[&str], extra: &[&str]) -> std::process::Output {
    let mut c = bin();
    c.arg("run").arg(config(cfg)).arg("--out").arg(d.join("run"));
    for s in set {
        c.args(["--set", s]);
    }
    c.args(extra).output().unwrap()
}

fn generate(cfg: &Path, out: &Path) -> std::process::Output {
    bin().arg("generate").arg(cfg).arg("--out").arg(out).arg("--quiet").output().unwrap()
}

/// The (status, reason, reason_class) of every row of a dataset.
fn outcomes(dir: &Path) -> Vec<(String, Option<String>, Option<String>)> {
    let mut out = Vec::new();
    for b in common::rows_without_wall_time(dir) {
        let text = |n: &str| b.column_by_name(n).unwrap().as_string::<i32>().clone();
        let (s, r, c) = (text("status"), text("reason"), text("reason_class"));
        for i in 0..b.num_rows() {
            let opt = |a: &arrow_array::StringArray| a.is_valid(i).then(|| a.value(i).to_string());
            out.push((s.value(i).to_string(), opt(&r), opt(&c)));
        }
    }
    out
}

/// A heat step of 1e-300 s (memory grew by the gigabyte) and a laser spot of 1e-18 m²
/// (hours of macro steps) are refused with exit 2 naming the key, the value and the values
/// that fit, by `run` and by a campaign, fixed or at the end of a sampled range; no folder
/// is created.
#[test]
fn step_counts_over_the_budget_are_refused_up_front() {
    let d = common::scratch("budget", "upfront");
    let o = run(&d, "lce_beam.toml", &["heating.dt=\"1e-300 s\""], &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("key `heating.dt`: value 1e-300 s") && e.contains("allowed heating.dt ≥"), "{e}");
    assert!(e.contains("100000 allowed per sample (key `--max-steps`)"), "{e}");
    let o = run(&d, "photo_cure.toml", &["laser.c=\"1e-18 m2\""], &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("key `laser.c`: value 1e-18 m2") && stderr(&o).contains("allowed laser.c ≥"));
    // A lower --max-steps refuses the shipped config itself, a higher one lets it through.
    assert_eq!(run(&d, "lce_beam.toml", &[], &["--max-steps", "50"]).status.code(), Some(2));
    assert!(!d.join("run").exists(), "a refused run writes nothing");

    let beam = common::BEAM_CAMPAIGN.replace("samples = 64", "samples = 2");
    let fixed = beam.replace("dt = \"1 s\"", "dt = \"1e-300 s\"");
    let sampled = format!(
        "{}\n[sample.\"heating.dt\"]\ndist = \"log_uniform\"\nlow = \"1e-300 s\"\nhigh = \"1 s\"\n",
        beam.replace("dt = \"1 s\"\n", "")
    );
    for (name, text, says) in [
        ("fixed", fixed, "[fixed]: key `heating.dt`: value 1e-300 s"),
        ("sampled", sampled, "[sample.\"heating.dt\"] at its low end: key `heating.dt`"),
        ("low max_steps", beam.replace("shard_rows = 4", "shard_rows = 4\nmax_steps = 5"), "key `campaign.max_steps`"),
    ] {
        let cfg = write(&d, &format!("{}.toml", name.replace(' ', "_")), &text);
        let out = d.join(format!("ds-{}", name.replace(' ', "_")));
        let o = generate(&cfg, &out);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{name}: {}", stderr(&o));
        assert!(!out.exists(), "{name}: a refused campaign creates no folder");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// Budget keys out of range are bad input naming key, value and range.
#[test]
fn budget_keys_are_range_checked() {
    let d = common::scratch("budget", "keys");
    for (line, says) in [
        ("max_steps = 0", "key `campaign.max_steps`: value 0 is out of range; allowed [1, 1000000000]"),
        (
            "max_sample_seconds = -1",
            "key `campaign.max_sample_seconds`: value `-1` is out of range; allowed (0, 1e7] s",
        ),
    ] {
        let text = common::STRIP_CAMPAIGN.replace("shard_rows = 8", &format!("shard_rows = 8\n{line}"));
        let cfg = write(&d, "c.toml", &text);
        let o = generate(&cfg, &d.join("ds"));
        assert_eq!(o.status.code(), Some(2), "{line}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{line}: {}", stderr(&o));
    }
    let o = run(&d, "lce_beam.toml", &[], &["--max-seconds", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--max-seconds: value 0 is out of range"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&d);
}

/// Samples that run over the step or the wall-time budget are failed rows of class
/// `budget_exceeded` whose reason names the limit and its key; stats.json, the card and
/// `inspect` group them by class. Ok rows have no class.
#[test]
fn an_overrun_is_a_failed_row_of_class_budget_exceeded() {
    let d = common::scratch("budget", "overrun");
    let beam = common::BEAM_CAMPAIGN.replace("samples = 64", "samples = 4");
    // The 27 heat steps fit; the temperature march does not.
    for (name, key, says) in [
        ("steps", "max_steps = 30", "more than the 30 time steps allowed per sample (key `campaign.max_steps` = 30)"),
        ("seconds", "max_sample_seconds = 1e-9", "(key `campaign.max_sample_seconds` = 0.000000001)"),
    ] {
        let cfg =
            write(&d, &format!("{name}.toml"), &beam.replace("shard_rows = 4", &format!("shard_rows = 4\n{key}")));
        let ds = d.join(name);
        let o = generate(&cfg, &ds);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let rows = outcomes(&ds);
        assert_eq!(rows.len(), 4);
        for (status, reason, class) in &rows {
            assert_eq!((status.as_str(), class.as_deref()), ("failed", Some("budget_exceeded")), "{name}: {reason:?}");
            assert!(reason.as_deref().unwrap_or("").contains(says), "{name}: {reason:?}");
        }
        let stats: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(ds.join("stats.json")).unwrap()).unwrap();
        assert_eq!(stats["failures_by_class"]["budget_exceeded"], 4, "{name}");
        let card = std::fs::read_to_string(ds.join("README.md")).unwrap();
        assert!(card.contains("## Failures by class") && card.contains("| `budget_exceeded` | 4 |"), "{card}");
        let o = bin().arg("inspect").arg(&ds).output().unwrap();
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(text.contains("failures by class") && text.contains("budget_exceeded"), "{text}");
        assert!(bin().arg("validate").arg(&ds).output().unwrap().status.success());
        if name == "steps" {
            // spot-check reruns the row under the same budget and draws from that run, not
            // from a second one without a budget (which would finish ok).
            let spot = d.join("spot");
            let o = bin().arg("spot-check").arg(&ds).args(["--index", "1", "--out"]).arg(&spot).output().unwrap();
            assert!(o.status.success(), "{}", stderr(&o));
            assert!(String::from_utf8_lossy(&o.stdout).contains("bit-identically (status failed)"), "{o:?}");
            let summary: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(spot.join("summary.json")).unwrap()).unwrap();
            assert_eq!(summary["solve"]["reason_class"], "budget_exceeded", "{summary}");
        }
    }
    // The default budget changes nothing for the campaign: every row ok, no class.
    let cfg = write(&d, "plain.toml", &beam);
    assert!(generate(&cfg, &d.join("plain")).status.success());
    for (status, _, class) in outcomes(&d.join("plain")) {
        assert_eq!((status.as_str(), class), ("ok", None));
    }
    // Python: load_numpy(status=None) gives failed rows as NaN rows of the right shape.
    let check = r#"
import sys
import numpy as np
sys.path.insert(0, sys.argv[1])
from morphgen_data import load_numpy
cols = ["curve.tip_path.x_P", "out.corner_x_end"]
failed = load_numpy(sys.argv[2], cols, status=None)
assert failed[cols[0]].shape == (4, 8) and np.isnan(failed[cols[0]]).all(), failed
assert np.isnan(failed[cols[1]]).all(), failed
every, ok = load_numpy(sys.argv[3], cols, status=None), load_numpy(sys.argv[3], cols)
assert every[cols[0]].shape == (4, 8) and np.array_equal(every[cols[0]], ok[cols[0]]), (every, ok)
"#;
    let o = common::python()
        .arg("-c")
        .arg(check)
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/scripts"))
        .arg(d.join("steps"))
        .arg(d.join("plain"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&d);
}

/// A solve that fails at the minimum step says so in the key's unit (solver.min_step is a
/// T_B increment in kelvin; the march runs in seconds) and has class `min_step`.
#[test]
fn min_step_failure_states_the_key_and_its_unit() {
    let d = common::scratch("budget", "minstep");
    let o = run(
        &d,
        "lce_beam.toml",
        &["solver.max_iterations=1", "solver.rel_tol=1e-14", "mesh.cells_x=2", "mesh.cells_y=1", "output.fields=false"],
        &[],
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("run/summary.json")).unwrap()).unwrap();
    let report = &summary["solve"];
    let reason = report["reason"].as_str().unwrap_or_default();
    assert!(reason.contains("cut-back to the minimum step 1e-4 K (solver.min_step)"), "{summary}");
    assert_eq!(report["reason_class"], "min_step", "{summary}");
    let _ = std::fs::remove_dir_all(&d);
}

/// A heating schedule that does not heat (t_end ≤ t_start: every sample would fail) is
/// refused, by `run` and by a campaign.
#[test]
fn t_end_below_t_start_is_refused() {
    let d = common::scratch("budget", "tend");
    let o = run(&d, "lce_beam.toml", &["heating.t_end=\"20 degC\""], &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains(
            "key `heating.t_end`: value 20 degC is not above heating.t_start = 25 degC; allowed (25, 400] degC"
        ),
        "{}",
        stderr(&o)
    );
    let text = common::BEAM_CAMPAIGN.replace("t_end = \"80 degC\"", "t_end = \"20 degC\"");
    let cfg = write(&d, "c.toml", &text);
    let o = generate(&cfg, &d.join("ds"));
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("key `heating.t_end`"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&d);
}

/// Scalar output and curve columns carry their unit in the field metadata, like inputs.
#[test]
fn outputs_carry_their_units() {
    let d = common::scratch("budget", "units");
    let cfg = write(&d, "c.toml", &common::STRIP_CAMPAIGN.replace("samples = 40", "samples = 8"));
    let ds = d.join("ds");
    assert!(generate(&cfg, &ds).status.success());
    let f = std::fs::File::open(ds.join("shards/part-00000.parquet")).unwrap();
    let schema = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f).unwrap().schema().clone();
    for (col, unit) in [
        ("out.lambda_par_end", "1"),
        ("curve.strip.T", "degC"),
        ("curve.strip.lambda_par", "1"),
        ("material.t_ni", "degC"),
    ] {
        let field = schema.field_with_name(col).unwrap();
        assert_eq!(field.metadata().get("unit").map(String::as_str), Some(unit), "{col}");
    }
    let _ = std::fs::remove_dir_all(&d);
}
