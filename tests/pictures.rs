//! Pictures a user reads at a glance: every run picture of every shipped scene config
//! names its quantities and units, and a small campaign's folder holds the coverage,
//! failure, output and curve pictures, linked from its card and redrawn identically by
//! `inspect --plots`. Labels are checked through what the plotting code says it drew
//! (summary.json `pictures`, plots/pictures.json), not through pixels.

mod common;
use common::bin;

use serde_json::Value;
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    common::scratch("pictures", name)
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))).unwrap()
}

/// "quantity (unit)" with both parts present.
fn has_unit(label: &str) -> bool {
    label
        .strip_suffix(')')
        .and_then(|l| l.rsplit_once(" ("))
        .is_some_and(|(q, u)| !q.trim().is_empty() && !u.is_empty())
}

/// A token that reads like a file or column name (TB_over_TNI_1.25, rotation_deg_end).
fn file_like(title: &str) -> Option<&str> {
    title
        .split_whitespace()
        .find(|w| w.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '.') && w.matches('_').count() >= 2)
}

#[test]
fn label_checks_tell_words_from_names() {
    assert!(has_unit("bottom temperature T_B (°C)") && has_unit("stiffness G/Ḡ (–)"));
    assert!(!has_unit("T_B") && !has_unit("x") && !has_unit(" (mm)") && !has_unit("rotation ()"));
    assert_eq!(file_like("Q_eff, TB_over_TNI_1.25"), Some("TB_over_TNI_1.25"));
    assert_eq!(file_like("Effective order Q_eff at T_B/T_NI = 1.25"), None);
}

#[test]
fn every_run_picture_names_its_quantities_and_units() {
    let d = scratch("runs");
    let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
    let mut checked = 0;
    let mut problems = Vec::new();
    let mut files: Vec<PathBuf> = std::fs::read_dir(&configs).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    for cfg in files.iter().filter(|p| p.extension().is_some_and(|e| e == "toml")) {
        let text = std::fs::read_to_string(cfg).unwrap();
        if text.lines().any(|l| l.trim() == "[campaign]") {
            continue;
        }
        let name = cfg.file_stem().unwrap().to_string_lossy().to_string();
        let out = d.join(&name);
        let run = bin().arg("run").arg(cfg).args(["--fidelity", "draft", "--out"]).arg(&out).output().unwrap();
        assert!(run.status.success(), "{name}: {}", String::from_utf8_lossy(&run.stderr));
        let summary = json(&out.join("summary.json"));
        assert_eq!(summary["warnings"], Value::Array(vec![]), "{name}");
        let pictures = summary["pictures"].as_object().unwrap();
        let pngs: Vec<&str> = summary["files"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|f| f.as_str())
            .filter(|f| f.ends_with(".png"))
            .collect();
        assert!(!pngs.is_empty(), "{name}: no pictures");
        for png in pngs {
            let Some(p) = pictures.get(png) else {
                problems.push(format!("{name}/{png}: no description"));
                continue;
            };
            assert!(out.join(png).is_file(), "{name}/{png} missing");
            let title = p["title"].as_str().unwrap_or("");
            if title.split_whitespace().count() < 3 {
                problems.push(format!("{name}/{png}: title {title:?} is not in words"));
            }
            if let Some(w) = file_like(title) {
                problems.push(format!("{name}/{png}: title {title:?} holds the name {w:?}"));
            }
            for key in ["x_axis", "y_axis", "colorbar"] {
                match p.get(key).and_then(|v| v.as_str()) {
                    Some(l) if !has_unit(l) => problems.push(format!("{name}/{png}: {key} {l:?} has no unit")),
                    None if key != "colorbar" => problems.push(format!("{name}/{png}: no {key}")),
                    _ => {}
                }
            }
            for l in p["legend"].as_array().into_iter().flatten() {
                let l = l.as_str().unwrap_or("");
                if l.is_empty() || file_like(l).is_some() || (l.contains('_') && !l.contains(' ')) {
                    problems.push(format!("{name}/{png}: legend entry {l:?} is a column name"));
                }
            }
            checked += 1;
        }
        if name == "lce_hinge" {
            let r = &pictures["rotation_vs_T.png"];
            assert_eq!(r["x_axis"], "bottom temperature T_B (°C)");
            assert_eq!(r["y_axis"], "tile rotation (°)");
            let q = &pictures["shape_Q_eff_TB_over_TNI_1.25.png"];
            assert_eq!(q["title"], "Effective order Q_eff at T_B/T_NI = 1.25");
            assert_eq!(q["colorbar"], "effective order Q_eff (–)");
            // The hinge is a few millimetres long: drawn in mm, not in metres.
            let x = q["x_range"].as_array().unwrap();
            let len = x[1].as_f64().unwrap() - x[0].as_f64().unwrap();
            assert!((1.0..100.0).contains(&len), "hinge length {len} in the picture's unit");
        }
    }
    assert!(problems.is_empty(), "{} problem(s):\n  {}", problems.len(), problems.join("\n  "));
    assert!(checked > 50, "only {checked} pictures checked");
    let _ = std::fs::remove_dir_all(&d);
}

/// The quickstart hinge campaign, smaller, with T_NI reaching past the snapshot's reach
/// (1.5 × T_NI must stay below t_end = 110 °C): samples with T_NI above 73 °C fail as
/// invalid, so the failure picture has something to show.
fn campaign() -> String {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/quickstart.toml")).unwrap();
    let text = text.replace("samples = 200", "samples = 24").replace("shard_rows = 50", "shard_rows = 12");
    let widened = text.replace("high = \"70 degC\"", "high = \"90 degC\"");
    assert_ne!(widened, text, "the quickstart's T_NI range changed; update this test");
    widened
}

#[test]
fn a_small_campaign_has_pictures_linked_from_its_card_and_redrawn_by_inspect() {
    let d = scratch("campaign");
    let cfg = d.join("c.toml");
    std::fs::write(&cfg, campaign()).unwrap();
    let ds = d.join("ds");
    let out = bin().arg("generate").arg(&cfg).arg("--out").arg(&ds).arg("--quiet").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let slow = stdout.lines().find_map(|l| l.strip_prefix("slowest sample: index ")).expect("no slowest-sample line");
    let index: u64 = slow.split(',').next().unwrap().parse().unwrap();
    assert!(index < 24 && slow.contains(&format!("--index {index}")), "{slow}");

    let card = std::fs::read_to_string(ds.join("README.md")).unwrap();
    let index_json = json(&ds.join("plots/pictures.json"));
    let pictures = index_json.as_array().unwrap();
    let files: Vec<&str> = pictures.iter().map(|p| p["file"].as_str().unwrap()).collect();
    assert_eq!(
        files,
        ["plots/coverage.png", "plots/failures.png", "plots/outputs.png", "plots/curve_rotation_rotation_deg.png"]
    );
    for f in &files {
        let bytes = std::fs::read(ds.join(f)).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{f}");
        assert!(card.contains(&format!("]({f})")), "the card does not link {f}");
    }
    let leftovers: Vec<String> = std::fs::read_dir(ds.join("plots"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");

    let coverage = &pictures[0]["drawn"];
    let legend: Vec<&str> = coverage["legend"].as_array().unwrap().iter().map(|l| l.as_str().unwrap()).collect();
    let count = |l: &str| l.rsplit_once(" (").unwrap().1.trim_end_matches(')').parse::<u64>().unwrap();
    assert_eq!(legend.len(), 2);
    assert!(legend[0].starts_with("ok (") && legend[1].starts_with("failed ("), "{legend:?}");
    let (ok, failed) = (count(legend[0]), count(legend[1]));
    assert_eq!(ok + failed, 24);
    assert!(failed > 0 && ok > 0, "the campaign is built to fail in part: {legend:?}");
    let stats = json(&ds.join("stats.json"));
    assert_eq!(stats["failed"].as_u64(), Some(failed));
    let panels = coverage["panels"].as_array().unwrap();
    assert_eq!(panels.len(), 16, "four sampled inputs in pairs");
    let x_labels: Vec<&str> = panels[12..].iter().map(|p| p["x_axis"].as_str().unwrap()).collect();
    assert_eq!(
        x_labels,
        ["geometry.hinge_width (mm)", "material.c (K)", "material.g (MPa, log scale)", "material.t_ni (°C)"]
    );

    let failures = &pictures[1]["drawn"];
    let classes: Vec<&str> = failures["legend"].as_array().unwrap().iter().map(|l| l.as_str().unwrap()).collect();
    assert_eq!(classes[0], format!("ok ({ok})"));
    assert!(classes[1].starts_with("invalid_sample ") && count(classes[1]) == failed, "{classes:?}");
    let outputs = &pictures[2]["drawn"];
    let hist: Vec<&str> = outputs["panels"].as_array().unwrap().iter().map(|p| p["x_axis"].as_str().unwrap()).collect();
    assert_eq!(hist, ["out.rotation_end_deg (deg)"]);
    let fan = &pictures[3]["drawn"];
    assert_eq!(
        (fan["x_axis"].as_str(), fan["y_axis"].as_str()),
        (Some("curve.rotation.T_B (°C)"), Some("curve.rotation.rotation_deg (deg)"))
    );
    assert!(fan["legend"][0].as_str().unwrap().contains(&format!("of {ok} ok samples")), "{}", fan["legend"]);

    // The pictures are side files: the folder stays valid.
    let v = bin().arg("validate").arg(&ds).output().unwrap();
    assert!(v.status.success(), "{}", String::from_utf8_lossy(&v.stderr));

    // Redrawn from the shards alone, byte for byte.
    let before: Vec<Vec<u8>> = files.iter().map(|f| std::fs::read(ds.join(f)).unwrap()).collect();
    let index_before = std::fs::read_to_string(ds.join("plots/pictures.json")).unwrap();
    std::fs::remove_dir_all(ds.join("plots")).unwrap();
    let out = bin().arg("inspect").arg(&ds).arg("--plots").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("pictures (4):"));
    for (f, b) in files.iter().zip(&before) {
        assert_eq!(&std::fs::read(ds.join(f)).unwrap(), b, "{f} differs when redrawn");
    }
    assert_eq!(std::fs::read_to_string(ds.join("plots/pictures.json")).unwrap(), index_before);
    let _ = std::fs::remove_dir_all(&d);
}
