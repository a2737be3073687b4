//! Fidelity presets and studies: presets set the numerical knobs and configs override
//! them; `morphgen fidelity` writes its table, CSV and Pareto plot; `standard` stays
//! within 1 % of `reference` on the headline output (the criterion docs/fidelity.md
//! states for every scene, checked here on the scenes cheap enough for CI).

use morphgen::dataset::campaign::Campaign;
use morphgen::scene::{self, Fidelity};
use morphgen::studies::fidelity::{self, Sweep};
use std::path::PathBuf;
use std::process::Command;

fn config(name: &str) -> String {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("configs").join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn presets_set_knobs_and_config_keys_override_them() {
    let hinge = "scene = \"lce_hinge\"\n";
    let (_, std) = scene::parse_config(hinge).unwrap();
    let (_, draft) = scene::parse_config(&format!("{hinge}fidelity = \"draft\"\n")).unwrap();
    let (_, reference) = scene::parse_config(&format!("fidelity = \"reference\"\n{hinge}")).unwrap();
    assert_eq!(std.integer("mesh.cells_x"), 8, "standard is the spec default");
    assert_eq!(draft.integer("mesh.cells_x"), 4);
    assert_eq!(draft.integer("mesh.tile_cells_x"), 2);
    assert_eq!(reference.integer("mesh.cells_x"), 24);
    assert!((reference.real("heating.dt") - 0.05).abs() < 1e-15);
    assert!((reference.real("solver.max_step") - 1.0).abs() < 1e-15);
    // A key in the config beats the preset; --fidelity beats the config's own level.
    let text = format!("{hinge}fidelity = \"draft\"\n[mesh]\ncells_x = 5\n");
    let (_, p) = scene::parse_config(&text).unwrap();
    assert_eq!((p.integer("mesh.cells_x"), p.integer("mesh.cells_y")), (5, 1));
    let (_, p) = scene::parse_config_at(&text, Some(Fidelity::Reference)).unwrap();
    assert_eq!((p.integer("mesh.cells_x"), p.integer("mesh.cells_y")), (5, 6));
    // Every scene's presets are valid parameter values.
    for s in scene::registry() {
        for level in Fidelity::ALL {
            let mut p = morphgen::params::Params::defaults(&s.specs());
            scene::apply_preset(s.as_ref(), level, &mut p).unwrap_or_else(|e| panic!("{}: {e}", s.name()));
        }
    }
}

#[test]
fn campaign_fidelity_key_sets_the_base_and_fixed_overrides_it() {
    let text = config("quickstart.toml").replace("design = \"sobol\"", "design = \"sobol\"\nfidelity = \"reference\"");
    let c = Campaign::parse(&text).unwrap();
    // [fixed.mesh] of the quickstart names cells_x = 4; cells per tile come from it too.
    assert_eq!(c.base.integer("mesh.cells_x"), 4);
    assert!((c.base.real("solver.max_step") - 1.0).abs() < 1e-15, "not in [fixed]: from the preset");
    let plain = Campaign::parse(&config("quickstart.toml")).unwrap();
    assert!((plain.base.real("solver.max_step") - 5.0).abs() < 1e-15);
}

/// The study's variants override the sample's numerical keys, whatever [fixed] says.
#[test]
fn study_variants_reset_fixed_numerics() {
    let (sc, samples) = fidelity::samples_from(&config("quickstart.toml"), 2).unwrap();
    assert_eq!(samples.len(), 2);
    assert_eq!(samples[0].integer("mesh.cells_x"), 4, "the campaign's [fixed] mesh");
    let sweeps = [Sweep::parse("mesh.cells_x=3,12").unwrap()];
    let vars = fidelity::variants(&sweeps);
    let labels: Vec<&str> = vars.iter().map(|v| v.label.as_str()).collect();
    assert_eq!(labels, ["draft", "standard", "reference", "mesh.cells_x=3", "mesh.cells_x=12"]);
    let cells: Vec<i64> = vars
        .iter()
        .map(|v| fidelity::params_at(sc.as_ref(), &samples[0], v).unwrap().integer("mesh.cells_x"))
        .collect();
    assert_eq!(cells, [4, 8, 24, 3, 12]);
    // Sampled parameters are untouched.
    let p = fidelity::params_at(sc.as_ref(), &samples[1], &vars[2]).unwrap();
    assert_eq!(p.real("material.t_ni"), samples[1].real("material.t_ni"));
    assert!(!p.flag("output.fields"));
}

/// photo_point through the command: files written, errors ordered, standard within 1 %.
#[test]
fn fidelity_command_on_point_kinetics() {
    let dir = std::env::temp_dir().join(format!("morphgen-fidelity-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let cfg = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("configs/photo_point.toml");
    let out = Command::new(env!("CARGO_BIN_EXE_morphgen"))
        .args(["fidelity", cfg.to_str().unwrap(), "--out", dir.to_str().unwrap(), "--sweep", "kinetics.tolerance=1e-3"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in ["fidelity.md", "fidelity.csv", "fidelity.json", "pareto.png"] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let rows: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("fidelity.json")).unwrap()).unwrap();
    let err = |label: &str| {
        rows.as_array().unwrap().iter().find(|r| r["label"] == label).unwrap()["headline_error"].as_f64().unwrap()
    };
    assert_eq!(err("reference"), 0.0);
    let (draft, standard, mid) = (err("draft"), err("standard"), err("kinetics.tolerance=0.001"));
    assert!(draft > mid && mid > standard, "error decreases with the tolerance: {draft} {mid} {standard}");
    assert!(standard < 0.01, "standard within 1 % of reference: {standard}");
    assert!(draft < 0.1, "draft error {draft}");
    // Rerunning into its own folder replaces it.
    let again = Command::new(env!("CARGO_BIN_EXE_morphgen"))
        .args(["fidelity", cfg.to_str().unwrap(), "--out", dir.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(again.status.success(), "{}", String::from_utf8_lossy(&again.stderr));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The hinge at its default config: the standard preset is within 1 % of the reference
/// preset on the end rotation, and the draft preset is within 5 %.
#[test]
fn hinge_standard_within_one_percent_of_reference() {
    let (sc, samples) = fidelity::samples_from(&config("lce_hinge.toml"), 1).unwrap();
    let study = fidelity::run_study(sc.as_ref(), &samples, &[], &mut |_| {}).unwrap();
    let by = |l: &str| study.summaries.iter().find(|s| s.label == l).unwrap();
    assert_eq!(by("reference").failures, 0);
    assert!(by("standard").headline_error < 0.01, "{}", study.markdown());
    assert!(by("draft").headline_error < 0.05, "{}", study.markdown());
    assert!(by("draft").wall_mean_s < by("reference").wall_mean_s);
}

fn tip(name: &str, sets: &[(&str, toml::Value)]) -> [f64; 2] {
    let (sc, mut p) = scene::parse_config(&config(name)).unwrap();
    let specs = sc.specs();
    p.set(&specs, "output.fields", toml::Value::Boolean(false)).unwrap();
    for (k, v) in sets {
        p.set(&specs, k, v.clone()).unwrap();
    }
    let out = sc.run(&p).unwrap();
    assert_eq!(out.report.status, morphgen::fe::stepping::Status::Ok, "{name} {sets:?}");
    [out.scalars["corner_x_end"], out.scalars["corner_y_end"]]
}

/// The Reissner beam level against the 2D FE (standard preset) of the same cantilever:
/// the tip P = (L, 0) agrees to 0.5 % of L for layered and graded cross-link beams with
/// conduction or uniform heating, and to 3 % of L for the architected x/y block beam,
/// whose block junctions carry 2D boundary layers the beam cannot represent.
#[test]
fn reissner_beam_matches_2d_fe() {
    let s = |v: &str| toml::Value::String(v.into());
    let length = 8e-3;
    type Sets = Vec<(&'static str, toml::Value)>;
    let cases: Vec<(&str, Sets, f64)> = vec![
        ("lce_crosslink_beam.toml", vec![], 0.005),
        ("lce_crosslink_beam.toml", vec![("design.kind", s("graded"))], 0.005),
        (
            "lce_crosslink_beam.toml",
            vec![("heating.mode", s("uniform")), ("design.thickness_ratio", 0.5.into())],
            0.005,
        ),
        ("lce_beam.toml", vec![], 0.03),
    ];
    for (name, sets, tol) in cases {
        let fe = tip(name, &sets);
        let mut with_beam = sets.clone();
        with_beam.push(("model.beam", s("reissner")));
        let beam = tip(name, &with_beam);
        let dist = ((fe[0] - beam[0]).powi(2) + (fe[1] - beam[1]).powi(2)).sqrt();
        assert!(
            dist < tol * length,
            "{name} {sets:?}: FE {fe:?}, beam {beam:?}, |Δ| = {:.3} % of L",
            100.0 * dist / length
        );
        // The tip moved: the comparison is not between two undeformed beams.
        assert!((fe[0] - length).abs() + fe[1].abs() > 0.1 * length, "{name}: {fe:?}");
    }
}

#[test]
fn reissner_beam_refuses_the_plane_support() {
    let (sc, mut p) = scene::parse_config(&config("lce_beam.toml")).unwrap();
    let specs = sc.specs();
    p.set(&specs, "model.beam", toml::Value::String("reissner".into())).unwrap();
    p.set(&specs, "support.kind", toml::Value::String("plane".into())).unwrap();
    let e = sc.run(&p).err().unwrap();
    assert!(e.contains("model.beam") && e.contains("cantilever"), "{e}");
}
