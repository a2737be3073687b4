//! Tolerance-driven model choice: `campaign.fidelity = { tolerance, output }` picks the
//! cheapest measured setting from data/fidelity/levels.toml, which must hold the tables
//! of docs/fidelity.md; the choice is in the shard metadata and its rows are those of
//! the setting named by hand; an unreachable tolerance is refused.

mod common;
use common::bin;

use arrow_array::RecordBatch;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// (wall, headline error, worst output, worst error, failures) of one table row.
type Row = (f64, f64, String, f64, u64);

/// (scene, variant) → its row, read from the doc's per-scene tables by their header row.
fn doc_tables() -> BTreeMap<(String, String), Row> {
    const HEADER: &str =
        "| variant | wall per sample (s) | speed-up vs reference | headline error | worst output (error) | failures |";
    let doc = std::fs::read_to_string(root().join("docs/fidelity.md")).unwrap();
    let (mut scene, mut in_table) = (String::new(), false);
    let mut out = BTreeMap::new();
    for line in doc.lines() {
        if let Some(s) = line.strip_prefix("### ").filter(|s| !s.contains(' ')) {
            scene = s.to_string();
        }
        // Two scenes share a section and are told apart by a "name:" line.
        if let Some(s) = line.strip_suffix(':').filter(|s| s.starts_with("photo_") && !s.contains(' ')) {
            scene = s.to_string();
        }
        if line == HEADER {
            in_table = true;
            continue;
        }
        if !in_table || line.starts_with("|---") {
            continue;
        }
        if !line.starts_with('|') {
            in_table = false;
            continue;
        }
        let c: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        assert_eq!(c.len(), 6, "{line}");
        let (worst, we) = c[4].trim_end_matches(')').split_once(" (").unwrap();
        let n = |s: &str| s.parse::<f64>().unwrap_or_else(|e| panic!("{line}: {s}: {e}"));
        let row = (n(c[1]), n(c[3]), worst.to_string(), n(we), c[5].parse().unwrap());
        assert!(out.insert((scene.clone(), c[0].to_string()), row).is_none(), "{scene} {line} twice");
    }
    out
}

#[test]
fn the_data_holds_exactly_the_doc_tables() {
    let doc = doc_tables();
    let data: toml::Table = std::fs::read_to_string(root().join("data/fidelity/levels.toml")).unwrap().parse().unwrap();
    let mut from_data = BTreeMap::new();
    for (scene, t) in &data {
        for l in t["level"].as_array().unwrap() {
            let f = |k: &str| l[k].as_float().unwrap();
            let row = (
                f("wall_s"),
                f("headline_error"),
                l["worst_output"].as_str().unwrap().to_string(),
                f("worst_error"),
                l["failures"].as_integer().unwrap() as u64,
            );
            from_data.insert((scene.clone(), l["variant"].as_str().unwrap().to_string()), row);
        }
    }
    assert!(doc.len() >= 50, "the doc's tables were not found ({} rows)", doc.len());
    for (k, v) in &doc {
        assert_eq!(from_data.get(k), Some(v), "{k:?}: docs/fidelity.md and data/fidelity/levels.toml differ");
    }
    let extra: Vec<_> = from_data.keys().filter(|k| !doc.contains_key(*k)).collect();
    assert!(extra.is_empty(), "rows in the data but not in the doc: {extra:?}");
}

fn campaign(fidelity: &str, fixed: &str) -> String {
    let base = std::fs::read_to_string(root().join("configs/fidelity/lce_crosslink_beam.toml")).unwrap();
    base.replace("samples = 4\n", "samples = 2\n")
        .replace("design = \"sobol\"\n", &format!("design = \"sobol\"\nfidelity = {fidelity}\n"))
        .replace("[fixed.output]\n", &format!("{fixed}[fixed.output]\n"))
}

fn generate(d: &Path, name: &str, text: &str) -> (std::process::Output, PathBuf) {
    let cfg = d.join(format!("{name}.toml"));
    std::fs::write(&cfg, text).unwrap();
    let out = d.join(name);
    let o = bin().arg("generate").arg(&cfg).arg("--out").arg(&out).arg("--quiet").output().unwrap();
    (o, out)
}

/// The column values of every row, without wall time and without schema metadata (the
/// campaign text and the fidelity record differ between the two ways of asking).
fn values(dir: &Path) -> Vec<(String, arrow_array::ArrayRef)> {
    let batches: Vec<RecordBatch> = common::rows_without_wall_time(dir);
    batches
        .iter()
        .flat_map(|b| (0..b.num_columns()).map(move |i| (b.schema().field(i).name().clone(), b.column(i).clone())))
        .collect()
}

fn fidelity_metadata(dir: &Path) -> serde_json::Value {
    let shard = dir.join("shards/part-00000.parquet");
    let r = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(shard).unwrap())
        .unwrap();
    let kv = r.metadata().file_metadata().key_value_metadata().unwrap();
    let v = kv.iter().find(|k| k.key == "morphgen.fidelity").and_then(|k| k.value.clone()).unwrap();
    serde_json::from_str(&v).unwrap()
}

#[test]
fn a_tolerance_chooses_the_cheapest_measured_setting() {
    let d = common::scratch("tol", "choose");
    // docs/fidelity.md, lce_crosslink_beam on tip y (corner_y_end): draft 3.37e-3 at
    // 0.0227 s, standard 9.16e-4 at 0.110 s, Reissner 1.07e-2 at 0.0007 s; uniform
    // heating is another physics and never chosen.
    for (tol, output, want, how) in [
        ("1e-2", "headline", "draft", "[fixed]\n"),
        ("2e-2", "corner_y_end", "model.beam=\"reissner\"", "[fixed.model]\nbeam = \"reissner\"\n"),
        ("1e-3", "headline", "standard", "[fixed]\n"),
    ] {
        let (o, by_tol) = generate(
            &d,
            &format!("tol-{tol}"),
            &campaign(&format!("{{ tolerance = {tol}, output = \"{output}\" }}"), ""),
        );
        assert!(o.status.success(), "{tol}: {}", String::from_utf8_lossy(&o.stderr));
        let m = fidelity_metadata(&by_tol);
        assert_eq!(m["chosen"]["variant"], want, "{tol}: {m}");
        assert_eq!(m["chosen"]["tolerance"].as_f64(), Some(tol.parse().unwrap()), "{m}");
        assert!(m["chosen"]["measured_error"].as_f64().unwrap() <= tol.parse::<f64>().unwrap(), "{m}");
        assert_eq!(m["chosen"]["study"], "configs/fidelity/lce_crosslink_beam.toml", "{m}");
        // The same rows as the setting asked for by name.
        let preset = if want == "draft" { "\"draft\"" } else { "\"standard\"" };
        let (o, by_name) = generate(&d, &format!("name-{tol}"), &campaign(preset, how));
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let (a, b) = (values(&by_tol), values(&by_name));
        assert_eq!(a.len(), b.len());
        for ((na, ca), (nb, cb)) in a.iter().zip(&b) {
            assert!(na == nb && ca.to_data() == cb.to_data(), "{tol}: column {na} differs from the named setting");
        }
    }
}

#[test]
fn an_unreachable_tolerance_and_conflicting_keys_are_refused() {
    let d = common::scratch("tol", "refuse");
    let existing = d.join("kept");
    std::fs::create_dir_all(&existing).unwrap();
    std::fs::write(existing.join("data.txt"), "mine").unwrap();
    let strip = "[campaign]\nname = \"s\"\nscene = \"lce_strip\"\nsamples = 2\nseed = 1\nfidelity = { tolerance = 1e-2 }\n\
                 [outputs]\nscalars = [\"lambda_par_end\"]\n";
    for (text, want) in [
        (campaign("{ tolerance = 1e-4 }", ""), vec!["campaign.fidelity.tolerance", "1e-4", "achievable [9.160e-4"]),
        (campaign("{ tolerance = 0 }", ""), vec!["campaign.fidelity.tolerance", "(0, ∞)"]),
        (
            campaign("{ tolerance = 1e-2, output = \"tip\" }", ""),
            vec!["campaign.fidelity.output", "\"tip\"", "corner_y_end"],
        ),
        (campaign("{ tolerance = 1e-2, norm = 2 }", ""), vec!["campaign.fidelity.norm"]),
        (campaign("{ tolerance = 1e-2 }", "[fixed.mesh]\ncells_x = 20\n"), vec!["campaign.fidelity", "mesh.cells_x"]),
        (strip.to_string(), vec!["campaign.fidelity", "lce_strip", "no measured fidelity table"]),
    ] {
        let cfg = d.join("c.toml");
        std::fs::write(&cfg, &text).unwrap();
        let o = bin().arg("generate").arg(&cfg).arg("--out").arg(&existing).arg("--quiet").output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        for w in want {
            assert!(err.contains(w), "`{w}` not in: {err}");
        }
        assert_eq!(std::fs::read_to_string(existing.join("data.txt")).unwrap(), "mine");
        assert!(!existing.join("manifest.json").exists());
    }
}
