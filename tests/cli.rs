//! The command line: `run` writes its results, bad input exits 2 with a message naming
//! the key, the value and the allowed range, and leaves existing data untouched.

mod common;
use common::bin;

use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    common::scratch("cli", name)
}

fn run_config(dir: &std::path::Path, text: &str) -> (i32, String) {
    let cfg = dir.join("c.toml");
    std::fs::write(&cfg, text).unwrap();
    let out = bin().arg("run").arg(&cfg).arg("--out").arg(dir.join("out")).output().unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).to_string())
}

#[test]
fn hinge_run_writes_curve_pictures_and_vtu() {
    let d = scratch("hinge");
    let out = bin()
        .args(["run", concat!(env!("CARGO_MANIFEST_DIR"), "/configs/lce_hinge.toml"), "--out"])
        .arg(d.join("hinge"))
        .args(["--set", "heating.t_end=\"70 degC\"", "--set", "output.snapshot_ratios=[1.2]"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in ["summary.json", "rotation.csv", "rotation_vs_T.png", "states.pvd", "config.toml"] {
        assert!(d.join("hinge").join(f).is_file(), "missing {f}");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("hinge/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["solve"]["status"], "ok");
    assert!(summary["scalars"]["rotation_end_deg"].as_f64().unwrap() > 10.0);
    let csv = std::fs::read_to_string(d.join("hinge/rotation.csv")).unwrap();
    assert!(csv.starts_with("time,T_B,T_hinge_mean,rotation_deg"));
    assert!(std::fs::read_dir(&d).unwrap().all(|e| !e.unwrap().file_name().to_string_lossy().contains("partial")));
}

#[test]
fn bad_inputs_exit_2_with_key_value_and_range() {
    let d = scratch("bad");
    let cases: &[(&str, &[&str])] = &[
        ("scene = \"lce_hinge\"\n[material]\nq0 = 1.2\n", &["material.q0", "1.2", "[0, 0.999]"]),
        ("scene = \"lce_hinge\"\n[geometry]\nthickness = 0.25\n", &["geometry.thickness", "no unit"]),
        (
            "scene = \"lce_hinge\"\n[geometry]\nthickness = \"-0.25 mm\"\n",
            &["geometry.thickness", "-0.25 mm", "(0, 1) m"],
        ),
        (
            "scene = \"lce_hinge\"\n[geometry]\nthicknes = \"0.25 mm\"\n",
            &["unknown key `geometry.thicknes`", "thickness"],
        ),
        ("scene = \"lce_hinge\"\n[material]\nc = true\n", &["material.c", "expected a quantity"]),
        ("scene = \"lce_strip\"\n[material]\ndirector = \"z\"\n", &["material.director", "\"z\"", "x, y"]),
        ("scene = \"lce_bogus\"\n", &["unknown scene", "lce_hinge"]),
        ("[material]\nq0 = 0.3\n", &["missing key `scene`"]),
        ("scene = \"lce_beam\"\n[design]\nblock_width = 0.3\n", &["design.block_width", "0.3"]),
        ("scene = \"lce_beam\"\n[design]\npattern = [\"xq\"]\n", &["design.pattern", "xq"]),
        ("scene = \"lce_strip_crosslink\"\n[material]\ng_t = \"0.5 MPa\"\n", &["material.g_t", "material.g_opt"]),
        ("scene = \"lce_hinge\"\n[heating]\nt_end = \"25 degC\"\n", &["heating.t_end", "is not above heating.t_start"]),
        (
            "scene = \"lce_hinge\"\n[output]\nsnapshot_ratios = [5.0]\n",
            &["output.snapshot_ratios", "outside the heating range"],
        ),
        ("scene = \"lce_hinge\"\nmaterial = 3\n", &["key `material`", "section"]),
        ("scene = [1]\n", &["key `scene`"]),
        ("scene = \"lce_hinge\"\n[mesh]\norder = \"quartic\"\n", &["mesh.order", "linear, quadratic, cubic"]),
        ("scene = \"lce_hinge\"\n[mesh]\ncells_x = 0\n", &["mesh.cells_x", "0", "[1, 4096]"]),
        ("not toml = = \n", &["invalid TOML"]),
    ];
    for (text, needles) in cases {
        let (code, err) = run_config(&d, text);
        assert_eq!(code, 2, "config {text:?}: {err}");
        for n in *needles {
            assert!(err.contains(n), "config {text:?}: message {err:?} lacks {n:?}");
        }
        assert!(!d.join("out").exists(), "config {text:?} left output behind");
    }
    let out = bin().args(["run", "/nonexistent/x.toml"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read config /nonexistent/x.toml"));
}

#[test]
fn existing_foreign_folder_is_left_untouched() {
    let d = scratch("foreign");
    let target = d.join("precious");
    std::fs::create_dir_all(&target).unwrap();
    std::fs::write(target.join("data.txt"), "keep me").unwrap();
    let out = bin()
        .args(["run", concat!(env!("CARGO_MANIFEST_DIR"), "/configs/lce_strip.toml"), "--out"])
        .arg(&target)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a morphgen result"));
    assert_eq!(std::fs::read_to_string(target.join("data.txt")).unwrap(), "keep me");
    assert_eq!(std::fs::read_dir(&target).unwrap().count(), 1);
}

#[test]
fn scenes_lists_parameters_with_units_and_ranges() {
    let out = bin().arg("scenes").output().unwrap();
    assert!(out.status.success());
    let s = String::from_utf8_lossy(&out.stdout);
    for name in ["lce_strip", "lce_strip_crosslink", "lce_hinge", "lce_beam", "lce_crosslink_beam"] {
        assert!(s.contains(&format!("{name}:")), "missing {name}");
    }
    assert!(s.contains("geometry.hinge_width") && s.contains("0.001 m") && s.contains("(assumed)"));
    let out = bin().args(["scenes", "nope"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    // The outputs a campaign can store, with units.
    let out = bin().args(["scenes", "lce_voxel_beam"]).output().unwrap();
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(s.contains("outputs.arrays") && s.contains("outputs.scalars"), "{s}");
}

/// `scenes --json`: one document a program can read, every scene with its parameters
/// (unit, default, range), presets and storable outputs with units.
#[test]
fn scenes_json_lists_every_scene_and_its_outputs() {
    let text = bin().arg("scenes").output().unwrap().stdout;
    let names: Vec<String> = String::from_utf8_lossy(&text)
        .lines()
        .filter(|l| !l.starts_with(' ') && l.contains(": "))
        .map(|l| l.split(':').next().unwrap().to_string())
        .collect();
    let out = bin().args(["scenes", "--json"]).output().unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let listed: Vec<&str> = v.as_array().unwrap().iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(listed, names);
    let hinge = v.as_array().unwrap().iter().find(|s| s["name"] == "lce_hinge").unwrap();
    let w = hinge["params"].as_array().unwrap().iter().find(|p| p["key"] == "geometry.hinge_width").unwrap();
    assert_eq!((w["unit"].as_str(), w["default"].as_f64()), (Some("m"), Some(0.001)), "{w}");
    assert!(hinge["outputs"]["scalars"].as_array().unwrap().iter().any(|o| o["unit"] == "deg"), "{hinge}");
    let voxel = v.as_array().unwrap().iter().find(|s| s["name"] == "lce_voxel_beam").unwrap();
    assert!(!voxel["outputs"]["arrays"].as_array().unwrap().is_empty(), "{voxel}");
    assert!(voxel["presets"]["reference"].as_object().is_some_and(|m| !m.is_empty()), "{voxel}");
}

/// `-V` names the commit, compiler and target of the build (what a shard's provenance
/// records), not only the version.
#[test]
fn version_names_the_build() {
    let out = bin().arg("-V").output().unwrap();
    assert!(out.status.success());
    let v = String::from_utf8_lossy(&out.stdout);
    let b = morphgen::build_info::Build::this();
    assert!(v.contains(&b.label()), "{v}");
    assert!(v.contains("rustc ") && v.contains(env!("CARGO_PKG_VERSION")), "{v}");
}

/// Shell completions for the common shells, naming every command.
#[test]
fn completions_are_printed_for_each_shell() {
    for shell in ["bash", "zsh", "fish", "elvish", "powershell"] {
        let out = bin().args(["completions", shell]).output().unwrap();
        assert!(out.status.success(), "{shell}");
        let s = String::from_utf8_lossy(&out.stdout);
        for cmd in ["generate", "spot-check", "validate", "completions"] {
            assert!(s.contains(cmd), "{shell}: {cmd} missing");
        }
    }
    let out = bin().args(["completions", "tcsh"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
}

/// A campaign file given to `run` is refused with a pointer to `generate`.
#[test]
fn run_given_a_campaign_points_to_generate() {
    let d = scratch("run-campaign");
    let (code, err) = run_config(&d, "[campaign]\nscene = \"lce_strip\"\nsamples = 4\n");
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("a campaign file") && err.contains("morphgen generate"), "{err}");
    assert!(!d.join("out").exists());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn validate_inks_writes_fit_tables() {
    let d = scratch("inks");
    let out =
        bin().args(["validate-inks", "--out"]).arg(d.join("inks")).env_remove("MORPHGEN_INK_DATA").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(std::fs::read_dir(d.join("inks")).unwrap().count() >= 4);
    assert!(String::from_utf8_lossy(&out.stdout).contains("embedded"));
    // The project's folder, named explicitly, gives the same tables.
    let out = bin()
        .args(["validate-inks", "--out"])
        .arg(d.join("inks2"))
        .args(["--data", concat!(env!("CARGO_MANIFEST_DIR"), "/data/inks")])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in ["ink_strain_ltni.csv", "ink_blocked_htni.csv"] {
        assert_eq!(std::fs::read(d.join("inks").join(f)).unwrap(), std::fs::read(d.join("inks2").join(f)).unwrap());
    }
    let out =
        bin().args(["validate-inks", "--out"]).arg(d.join("x")).args(["--data", "/nonexistent"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
}

/// A preset that a config's own keys override says so: `--fidelity draft` on
/// configs/photo_point.toml (which pins kinetics.tolerance) warns naming the key, and
/// summary.json records the preset asked for, the pinned keys and every knob's value.
#[test]
fn fidelity_on_a_pinned_config_warns_and_records() {
    let d = scratch("fidelity-pins");
    let out = bin()
        .args(["run", concat!(env!("CARGO_MANIFEST_DIR"), "/configs/photo_point.toml"), "--fidelity", "draft", "--out"])
        .arg(d.join("r"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("warning") && err.contains("kinetics.tolerance") && err.contains("draft"), "{err}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("r/summary.json")).unwrap()).unwrap();
    assert_eq!(s["fidelity"]["requested"], "draft");
    assert_eq!(s["fidelity"]["pinned"], serde_json::json!(["kinetics.tolerance"]));
    // The config's value (1e-4), not the draft preset's.
    assert_eq!(s["fidelity"]["knobs"]["kinetics.tolerance"], serde_json::json!(1e-4));
    // Without a pinned knob: no warning.
    let out = bin()
        .args(["run", concat!(env!("CARGO_MANIFEST_DIR"), "/configs/lce_strip.toml"), "--fidelity", "draft", "--out"])
        .arg(d.join("s"))
        .output()
        .unwrap();
    assert!(out.status.success() && !String::from_utf8_lossy(&out.stderr).contains("warning"));
}

/// The beam's physics keys: gravity is explicit (the plane needs it, and it changes the
/// cantilever), lce_beam has no `material.t_ni` and says which keys set T_NI, and the
/// midline tip differs from the corner.
#[test]
fn beam_gravity_and_transition_keys() {
    let d = scratch("beam-keys");
    let (code, err) = run_config(&d, "scene = \"lce_beam\"\n[support]\nkind = \"plane\"\n");
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("support.gravity") && err.contains("9.81"), "{err}");
    let (code, err) = run_config(&d, "scene = \"lce_beam\"\n[material]\nt_ni = \"60 degC\"\n");
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("material.t_ni") && err.contains("design.t_ni_x") && err.contains("design.t_ni_blocks"),
        "{err}"
    );
    let end = |gravity: &str| {
        let out = bin()
            .args(["run", concat!(env!("CARGO_MANIFEST_DIR"), "/configs/lce_beam.toml"), "--fidelity", "draft"])
            .args(["--set", "heating.t_end=\"60 degC\"", "--set", "output.shape_ratios=[1.1]"])
            .args(["--set", &format!("support.gravity=\"{gravity}\""), "--out"])
            .arg(d.join(format!("g{gravity}")))
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join(format!("g{gravity}/summary.json"))).unwrap())
                .unwrap();
        let f = |k: &str| s["scalars"][k].as_f64().unwrap();
        (f("corner_y_end"), f("mid_tip_y_end"))
    };
    let (corner, mid) = end("0 m/s2");
    let (corner_g, _) = end("9.81 m/s2");
    assert!(corner_g < corner - 1e-4, "weight lowers the tip: {corner_g} vs {corner}");
    assert!((mid - corner).abs() > 1e-6, "the midline tip is not the corner: {mid} vs {corner}");
}

/// Campaign keys are read through typed sections: a value of another type is bad input
/// naming the key (a `design` that is no string was the Sobol design, silently, and any
/// `name` passed), and a parameter the scene does not declare has no spec (it was the
/// scene's first).
#[test]
fn campaign_values_of_another_type_and_undeclared_parameters_are_errors() {
    use morphgen::dataset::campaign::Campaign;
    let text = "[campaign]\nscene = \"lce_strip\"\nsamples = 4\nseed = 1\ndesign = \"lhs\"\n\n\
                [sample.\"material.t_ni\"]\ndist = \"uniform\"\nlow = \"60 degC\"\nhigh = \"100 degC\"\n\n\
                [outputs]\nscalars = [\"lambda_par_end\"]\n";
    let c = Campaign::parse(text).unwrap();
    assert_eq!(c.spec("material.t_ni").map(|s| s.key), Ok("material.t_ni"));
    let e = c.spec("material.tni").map(|s| s.key).unwrap_err().to_string();
    assert!(e.contains("`material.tni`"), "{e}");
    let outputs = "[outputs]\nscalars = [\"lambda_par_end\"]";
    for (from, to, expected) in [
        (
            "design = \"lhs\"",
            "design = 3",
            "key `campaign.design`: value 3 is not allowed; allowed one of iid, lhs, sobol, table",
        ),
        ("design = \"lhs\"", "design = \"lhs\"\nname = 3", "key `campaign.name`: expected a string, found integer `3`"),
        (
            "[outputs]",
            "[split]\ntrain = \"most\"\n\n[outputs]",
            "key `split.train`: value `\"most\"` is out of range; allowed [0, 1]",
        ),
        (
            outputs,
            "[outputs]\ncurves = [{ name = \"strain\", points = \"many\" }]",
            "key `outputs.curves.points`: expected an integer, found `\"many\"`; allowed [2, 100000]",
        ),
        (
            "dist = \"uniform\"",
            "dist = \"grid\"\nn = \"ten\"",
            "key `sample.\"material.t_ni\".n`: value `\"ten\"` is out of range; allowed integer in [1, 1000000]",
        ),
    ] {
        assert_eq!(Campaign::parse(&text.replacen(from, to, 1)).err().as_deref(), Some(expected), "{to}");
    }
}
