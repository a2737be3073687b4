//! The voxel beam (lce_voxel_beam) against independent references, and the voxel-map
//! samplers and design tables that feed it: a free strip's closed-form stretch,
//! Timoshenko's bimorph curvature, the symmetry of a mirrored design, the FE and beam
//! levels on random designs; sampler statistics, symmetries and refusals; a table
//! campaign that re-runs a dataset's designs; the Python loader's shapes.

mod common;

use common::{bin, python, scratch};
use morphgen::dataset::campaign::Campaign;
use morphgen::material::lce::{OrderLaw, spontaneous_stretch};
use morphgen::params::Params;
use morphgen::scene::{self, ArrayOut, SceneOutput};

fn run(overrides: &[(&str, String)]) -> SceneOutput {
    let sc = scene::find("lce_voxel_beam").unwrap();
    let specs = sc.specs();
    let mut p = Params::defaults(&specs);
    for (k, v) in overrides {
        p.set_literal(&specs, k, v).unwrap_or_else(|e| panic!("{k} = {v}: {e}"));
    }
    let out = sc.run(&p).unwrap();
    assert!(out.report.ok(), "{:?}", out.report.status);
    out
}

fn array<'a>(out: &'a SceneOutput, name: &str) -> &'a ArrayOut {
    out.arrays.iter().find(|a| a.name == name).unwrap()
}

fn rows(letters: &[&str]) -> String {
    format!("[{}]", letters.iter().map(|r| format!("\"{r}\"")).collect::<Vec<_>>().join(", "))
}

/// Every voxel x, heated uniformly: away from the clamp (which holds the transverse
/// contraction at X = 0) the midline stretches by the free strip's λ∥, and the beam,
/// symmetric about mid-thickness, stays straight at h/2.
#[test]
fn all_x_voxels_stretch_as_the_free_strip() {
    let (q0, t_ni, c) = (0.3, 50.0, 20.0);
    for model in ["fe", "reissner"] {
        let out = run(&[
            ("design.nx", "8".into()),
            ("design.voxels", rows(&["xxxxxxxx", "xxxxxxxx"])),
            ("output.shape_temperatures", "[\"80 degC\", \"150 degC\"]".into()),
            ("output.fields", "false".into()),
            ("model.beam", format!("\"{model}\"")),
        ]);
        let shape = array(&out, "shape");
        let (k_n, n) = (shape.shape[0], shape.shape[1]);
        let law = OrderLaw { q0, t_ni, c };
        let (l, h) = (8e-3, 0.5e-3);
        for (k, t) in [80.0, 150.0].into_iter().enumerate().take(k_n) {
            let lam = spontaneous_stretch(law.order(25.0), law.order(t));
            assert!(lam < 0.97, "the strip contracts along its director: λ∥ = {lam}");
            let at = |j: usize, d: usize| shape.values[(k * n + j) * 2 + d];
            // From a quarter of the length to the tip (past the clamp's influence).
            let (j0, j1) = (n / 4, n - 1);
            let ds = l / (n - 1) as f64;
            let stretch = (at(j1, 0) - at(j0, 0)) / ((j1 - j0) as f64 * ds);
            assert!((stretch - lam).abs() < 1e-7, "{model} T = {t}: stretch {stretch} vs λ∥ {lam}");
            for j in j0..n {
                let y = at(j, 1);
                assert!((y - h / 2.0).abs() < 1e-12, "{model} T = {t}: y = {y} at s_{j}");
            }
            let kappa = &array(&out, "curvature").values[k * n..(k + 1) * n];
            assert!(kappa[j0..].iter().all(|v| v.abs() * l < 1e-6), "{model}: a uniform beam stays straight");
        }
    }
}

/// An x row over a passive row of the same modulus (m = h1/h2 = 1, n = E1/E2 = 1) at a
/// small mismatch Δε: Timoshenko's bimorph κ = 6 Δε (1+m)² / (h [3(1+m)² + (1+mn)(m² +
/// 1/(mn))]) = 1.5 Δε / h, against the `curvature` array over the middle half of an
/// L/h = 40 cantilever. Tolerance 1 % (beam theory itself carries O(Δε) and O(h/L)).
#[test]
fn x_over_passive_bends_as_timoshenko_bimorph() {
    let (q0, t_ni, c, t1) = (0.3, 50.0, 10.0, 25.4);
    let law = OrderLaw { q0, t_ni, c };
    let d_eps = 1.0 - spontaneous_stretch(law.order(25.0), law.order(t1));
    let h = 0.4e-3;
    let kappa_t = 1.5 * d_eps / h;
    for model in ["fe", "reissner"] {
        let out = run(&[
            ("geometry.length", "\"16 mm\"".into()),
            ("geometry.thickness", "\"0.4 mm\"".into()),
            ("design.nx", "32".into()),
            ("design.voxels", rows(&[&"p".repeat(32), &"x".repeat(32)])),
            ("material.c", "\"10 K\"".into()),
            ("heating.t_end", format!("\"{t1} degC\"")),
            ("output.shape_temperatures", format!("[\"{t1} degC\"]")),
            ("output.shape_points", "65".into()),
            ("mesh.cells_x", "1".into()),
            ("mesh.cells_y", "2".into()),
            ("output.fields", "false".into()),
            ("model.beam", format!("\"{model}\"")),
        ]);
        let kappa = &array(&out, "curvature").values;
        let n = kappa.len();
        let mid = &kappa[n / 4..3 * n / 4];
        let mean = mid.iter().sum::<f64>() / mid.len() as f64;
        let rel = (mean - kappa_t).abs() / kappa_t;
        eprintln!("{model}: κ = {mean:.5} 1/m, Timoshenko {kappa_t:.5} 1/m, rel {rel:.2e}");
        // The top contracts: the beam curls upward (κ > 0).
        assert!(mean > 0.0 && rel < 0.01, "{model}: κ {mean} vs {kappa_t}");
    }
}

/// Random voxel designs mirrored about mid-thickness, heated uniformly: every section is
/// symmetric, so the midline stays at h/2 (it only stretches).
#[test]
fn a_design_symmetric_about_mid_thickness_stays_straight() {
    let c = Campaign::parse(&voxel_campaign(6, 4, "sobol", "symmetry = \"thickness\"")).unwrap();
    for i in 0..6 {
        let p = c.params_of(i).unwrap();
        let map = p.texts("design.voxels").to_vec();
        assert_eq!(map[0], map[3]);
        assert_eq!(map[1], map[2]);
        let out = run(&[
            ("design.ny", "4".into()),
            ("design.voxels", rows(&map.iter().map(String::as_str).collect::<Vec<_>>())),
            ("output.fields", "false".into()),
        ]);
        let shape = array(&out, "shape");
        let worst = shape.values.chunks(2).map(|xy| (xy[1] - 0.25e-3).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-9 * 8e-3, "design {map:?}: the midline leaves h/2 by {worst} m");
    }
}

/// FE (standard preset) and the Reissner beam agree on random layered designs (each
/// voxel row one letter of {x, y, z, p}: sections constant along the beam, where beam
/// theory holds) to within 3 % of L in the max midline distance over the shapes. On
/// voxel-by-voxel layouts whose voxels are as long as the beam is thick, the beam level
/// is off by up to 8 % of L (docs/fidelity.md), so it is not this scene's cheap preset.
#[test]
fn fe_and_reissner_agree_on_layered_designs() {
    let text = voxel_campaign(8, 4, "sobol", "uniform_rows = true").replace("p = 0.3 }", "p = 0.2, z = 0.1 }");
    let c = Campaign::parse(&text).unwrap();
    let mut worst = 0.0f64;
    for i in 0..8 {
        let p = c.params_of(i).unwrap();
        let map = p.texts("design.voxels").to_vec();
        let mut set = vec![
            ("design.ny", "4".into()),
            ("design.voxels", rows(&map.iter().map(String::as_str).collect::<Vec<_>>())),
            ("output.fields", "false".into()),
        ];
        let fe = run(&set);
        set.push(("model.beam", "\"reissner\"".into()));
        let rs = run(&set);
        let (a, b) = (&array(&fe, "shape").values, &array(&rs, "shape").values);
        let d = a.chunks(2).zip(b.chunks(2)).map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1])).fold(0.0, f64::max);
        eprintln!("design {map:?}: max distance {:.3} % of L", 100.0 * d / 8e-3);
        worst = worst.max(d / 8e-3);
    }
    assert!(worst < 0.03, "FE and Reissner differ by {:.2} % of L", 100.0 * worst);
}

/// A campaign over `design.voxels` of a 16 × `ny` beam ({x 0.4, y 0.3, p 0.3}), with
/// extra keys for the sampler.
fn voxel_campaign(samples: u64, ny: usize, design: &str, extra: &str) -> String {
    format!(
        r#"
[campaign]
name = "voxels"
scene = "lce_voxel_beam"
samples = {samples}
seed = 11
design = "{design}"
shard_rows = 4

[fixed.design]
nx = 16
ny = {ny}

[fixed.output]
fields = false
shape_points = 9
shape_temperatures = ["80 degC", "150 degC"]

[sample."design.voxels"]
dist = "categorical_grid"
probabilities = {{ x = 0.4, y = 0.3, p = 0.3 }}
{extra}

[outputs]
scalars = ["tip_x_end", "tip_y_end"]
arrays = ["shape", "curvature"]
"#
    )
}

fn letter_counts(maps: &[Vec<String>]) -> std::collections::BTreeMap<char, usize> {
    let mut m = std::collections::BTreeMap::new();
    for r in maps.iter().flatten() {
        for ch in r.chars() {
            *m.entry(ch).or_insert(0) += 1;
        }
    }
    m
}

/// Letter frequencies follow the probabilities under every design (Sobol and LHS
/// stratify each voxel's coordinate); draws are reproducible per (seed, index); the
/// symmetry and one-letter-rows options hold.
#[test]
fn categorical_grid_follows_its_probabilities_and_constraints() {
    for design in ["sobol", "lhs", "iid"] {
        let c = Campaign::parse(&voxel_campaign(256, 4, design, "")).unwrap();
        let maps: Vec<Vec<String>> =
            (0..256).map(|i| c.params_of(i).unwrap().texts("design.voxels").to_vec()).collect();
        assert_eq!(maps[7], c.params_of(7).unwrap().texts("design.voxels").to_vec());
        let counts = letter_counts(&maps);
        let total = (256 * 64) as f64;
        for (ch, p) in [('x', 0.4), ('y', 0.3), ('p', 0.3)] {
            let f = counts.get(&ch).copied().unwrap_or(0) as f64 / total;
            // iid: binomial spread √(p(1−p)/n) ≈ 0.004; 0.02 is 5σ.
            assert!((f - p).abs() < 0.02, "{design}: frequency of {ch} {f} vs {p}");
        }
        assert!(!counts.contains_key(&'z'));
        let distinct: std::collections::BTreeSet<_> = maps.iter().collect();
        assert!(distinct.len() > 250, "{design}: {} distinct maps of 256", distinct.len());
    }
    let c = Campaign::parse(&voxel_campaign(20, 4, "sobol", "symmetry = \"length\"")).unwrap();
    for i in 0..20 {
        for r in c.params_of(i).unwrap().texts("design.voxels") {
            let rev: String = r.chars().rev().collect();
            assert_eq!(*r, rev);
        }
    }
    let c = Campaign::parse(&voxel_campaign(20, 4, "sobol", "uniform_rows = true")).unwrap();
    let mut seen = std::collections::BTreeSet::new();
    for i in 0..20 {
        for r in c.params_of(i).unwrap().texts("design.voxels") {
            let first = r.chars().next().unwrap();
            assert!(r.chars().all(|ch| ch == first), "{r}");
            seen.insert(first);
        }
    }
    assert_eq!(seen.len(), 3);
}

/// Runs along x: each run's letter differs from the previous run's, so the runs that end
/// inside the row have the geometric mean length `mean_run`.
#[test]
fn categorical_runs_have_the_mean_run_length() {
    let text = voxel_campaign(200, 4, "iid", "")
        .replace("nx = 16", "nx = 64")
        .replace("dist = \"categorical_grid\"", "dist = \"categorical_runs\"\nmean_run = 4");
    let c = Campaign::parse(&text).unwrap();
    let mut lengths = Vec::new();
    for i in 0..200 {
        for r in c.params_of(i).unwrap().texts("design.voxels") {
            let b = r.as_bytes();
            let mut start = 0;
            for j in 1..=b.len() {
                if j == b.len() {
                    break; // the last run is cut by the row's end
                }
                if b[j] != b[j - 1] {
                    lengths.push((j - start) as f64);
                    start = j;
                }
            }
        }
    }
    let mean = lengths.iter().sum::<f64>() / lengths.len() as f64;
    // Geometric with mean 4: σ = √12 ≈ 3.5 over ~3000 runs, so σ_mean ≈ 0.06.
    assert!((mean - 4.0).abs() < 0.3, "mean run length {mean} over {} runs", lengths.len());
}

/// Per-voxel reals: every voxel has its own coordinate within the element's bounds, and
/// Sobol spreads each one over its range.
#[test]
fn per_voxel_values_fill_their_range() {
    let text = voxel_campaign(64, 2, "sobol", "").replace(
        "[outputs]",
        "[sample.\"design.t_ni\"]\ndist = \"per_voxel\"\nelement = { dist = \"uniform\", low = \"40 degC\", high = \"110 degC\" }\n\n[outputs]",
    );
    let c = Campaign::parse(&text).unwrap();
    let vals: Vec<Vec<f64>> = (0..64).map(|i| c.params_of(i).unwrap().list("design.t_ni").to_vec()).collect();
    assert!(vals.iter().all(|v| v.len() == 32 && v.iter().all(|t| (40.0..=110.0).contains(t))));
    for k in [0, 17, 31] {
        // 64 Sobol points: each eighth of the range holds 8 of them.
        let mut bins = [0; 8];
        for v in &vals {
            bins[(((v[k] - 40.0) / 70.0 * 8.0) as usize).min(7)] += 1;
        }
        assert_eq!(bins, [8; 8], "voxel {k}");
    }
}

fn generate_err(dir: &std::path::Path, text: &str) -> String {
    let f = dir.join("c.toml");
    std::fs::write(&f, text).unwrap();
    let out = bin().args(["generate", f.to_str().unwrap(), "--out", dir.join("d").to_str().unwrap()]).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!dir.join("d").exists());
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Bad maps and samplers exit 2 naming the key, and create nothing.
#[test]
fn bad_voxel_inputs_exit_2_naming_the_key() {
    let d = scratch("voxel", "bad");
    let base = voxel_campaign(4, 2, "sobol", "");
    let cases: Vec<(String, &str)> = vec![
        (base.replace("x = 0.4,", "q = 0.4,"), "key `sample.\"design.voxels\".probabilities.q`: not a letter of the alphabet \"xyzp\""),
        (base.replace("x = 0.4", "x = 0.3"), "key `sample.\"design.voxels\".probabilities`: the probabilities sum to 0.89"),
        (
            base.replace("probabilities = {", "shape = [3, 16]\nprobabilities = {"),
            "key `sample.\"design.voxels\".shape`: value `[3, 16]` does not match the scene's map (design.ny = 2, design.nx = 16); allowed [2, 16]",
        ),
        (base.replace("dist = \"categorical_grid\"", "dist = \"uniform\""), "is not allowed for the voxel map `design.voxels`"),
        (
            base.replace("ny = 2\n", "").replace(
                "[outputs]",
                "[sample.\"design.ny\"]\ndist = \"integer\"\nlow = 2\nhigh = 4\n\n[outputs]",
            ),
            "key `design.ny`: sets the shape of `design.voxels`, which must be the same in every row",
        ),
        (
            base.replace("ny = 2", "ny = 2\nvoxels = [\"xxxx\", \"pppp\"]").replace(
                "[sample.\"design.voxels\"]\ndist = \"categorical_grid\"\nprobabilities = { x = 0.4, y = 0.3, p = 0.3 }",
                "[sample.\"material.g\"]\ndist = \"uniform\"\nlow = \"1 kPa\"\nhigh = \"2 kPa\"",
            ),
            "[fixed]: key `design.voxels`: a map of 2 rows × 4 letters, but design.ny = 2 and design.nx = 16",
        ),
        (
            base.replace("[outputs]", "[sample.\"design.g\"]\ndist = \"uniform\"\nlow = \"1 kPa\"\nhigh = \"2 kPa\"\n\n[outputs]"),
            "allowed \"per_voxel\"",
        ),
        // Inputs the scene alone refuses are refused before the first row, not as a
        // failed row each.
        (
            base.replace("[\"80 degC\", \"150 degC\"]", "[\"150 degC\", \"80 degC\"]"),
            "[fixed] (sampled keys at mid-range): key `output.shape_temperatures`: values [150.0, 80.0] are not in the order the heating reaches them; allowed: strictly increasing values",
        ),
        (
            base.replace("ny = 2", "ny = 2\ninks = [\"llllllllllllllll\", \"hhhhhhhhhhhhhhhh\"]").replace(
                "[outputs]",
                "[sample.\"design.t_ni\"]\ndist = \"per_voxel\"\nelement = { dist = \"uniform\", low = \"40 degC\", high = \"110 degC\" }\n\n[outputs]",
            ),
            "key `design.t_ni`: per-voxel T_NI and `design.inks` are alternatives",
        ),
    ];
    for (text, want) in cases {
        let err = generate_err(&d, &text);
        assert!(err.contains(want), "want {want:?}, got {err}");
    }
    // Shapes are recorded in heating order and labelled in list order: the list must be
    // in that order. A per-voxel list of rows (possibly transposed) is not read.
    let sc = scene::find("lce_voxel_beam").unwrap();
    let specs = sc.specs();
    let mut p = Params::defaults(&specs);
    p.set_literal(&specs, "output.shape_temperatures", "[\"150 degC\", \"60 degC\"]").unwrap();
    let err = sc.run(&p).err().unwrap();
    assert!(err.starts_with("key `output.shape_temperatures`") && err.contains("strictly increasing"), "{err}");
    let err =
        Params::defaults(&specs).set_literal(&specs, "design.t_ni", "[[\"40 degC\"], [\"50 degC\"]]").unwrap_err();
    assert!(err.starts_with("key `design.t_ni`: a list of rows is not read"), "{err}");
}

/// A table campaign re-runs a dataset's designs: read from a shard of a sampled voxel
/// dataset (Parquet, codes as int8 lists) and from CSV, it gives back the same shapes
/// bit for bit; its campaign.toml keeps the rows, so the folder spot-checks with nothing
/// beside it; Python loads (rows, n_y, n_x) maps and (rows, K, N, 2) shapes.
#[test]
fn a_table_campaign_reruns_a_datasets_designs() {
    let d = scratch("voxel", "table");
    let src = voxel_campaign(6, 2, "sobol", "").replace(
        "[outputs]",
        "[sample.\"design.t_ni\"]\ndist = \"per_voxel\"\nelement = { dist = \"uniform\", low = \"40 degC\", high = \"110 degC\" }\n\n[outputs]",
    );
    std::fs::write(d.join("a.toml"), &src).unwrap();
    let st = bin().args(["generate", "a.toml", "--out", "a", "--quiet"]).current_dir(&d).status().unwrap();
    assert!(st.success());
    // The dataset's pictures show a few designs beside their shapes, linked from its card.
    let index: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("a/plots/pictures.json")).unwrap()).unwrap();
    let mosaic = index.as_array().unwrap().iter().find(|p| p["file"] == "plots/designs.png").expect("no designs.png");
    let legend: Vec<&str> = mosaic["drawn"]["legend"].as_array().unwrap().iter().map(|l| l.as_str().unwrap()).collect();
    assert_eq!(legend[3], "p: passive");
    assert_eq!(mosaic["drawn"]["panels"].as_array().unwrap().len(), 8, "4 designs, map and shape each");
    assert_eq!(mosaic["drawn"]["panels"][1]["x_axis"], "x (mm)");
    assert!(std::fs::read_to_string(d.join("a/README.md")).unwrap().contains("plots/designs.png"));
    let shard = d.join("a/shards/part-00000.parquet");
    let fixed = src[src.find("[fixed.design]").unwrap()..src.find("[sample.").unwrap()].to_string();
    let table = |file: &str, keys: &str| {
        format!(
            "[campaign]\nname = \"verify\"\nscene = \"lce_voxel_beam\"\nseed = 1\ndesign = \"table\"\ntable = \"{file}\"\n{keys}shard_rows = 4\n\n{fixed}\n[outputs]\nscalars = [\"tip_x_end\", \"tip_y_end\"]\narrays = [\"shape\", \"curvature\"]\n"
        )
    };
    std::fs::copy(&shard, d.join("designs.parquet")).unwrap();
    std::fs::write(d.join("b.toml"), table("designs.parquet", "table_keys = [\"design.voxels\", \"design.t_ni\"]\n"))
        .unwrap();
    let st = bin().args(["generate", "b.toml", "--out", "b", "--quiet"]).current_dir(&d).status().unwrap();
    assert!(st.success());
    // The first shard's 4 designs as CSV (maps as rows joined by '/', T_NI in °C).
    let a = Campaign::parse(&src).unwrap();
    let mut csv = String::from("design.voxels,design.t_ni\n");
    for i in 0..4 {
        let p = a.params_of(i).unwrap();
        let t: Vec<String> = p.list("design.t_ni").iter().map(|x| x.to_string()).collect();
        csv += &format!("{},{}\n", p.texts("design.voxels").join("/"), t.join(" "));
    }
    std::fs::write(d.join("designs.csv"), csv).unwrap();
    std::fs::write(d.join("c.toml"), table("designs.csv", "")).unwrap();
    let st = bin().args(["generate", "c.toml", "--out", "c", "--quiet"]).current_dir(&d).status().unwrap();
    assert!(st.success());
    let script = r#"
import sys, numpy as np
sys.path.insert(0, sys.argv[1])
from morphgen_data import load_numpy, alphabet
a = load_numpy(sys.argv[2] + "/a", ["design.voxels", "array.shape", "array.curvature"])
for other in ("b", "c"):
    b = load_numpy(sys.argv[2] + "/" + other, ["design.voxels", "array.shape", "array.curvature"])
    n = len(b["index"])
    assert n == 4, (other, n)
    for k in ("design.voxels", "array.shape", "array.curvature"):
        assert np.array_equal(a[k][:n], b[k]), (other, k)
assert a["design.voxels"].shape == (6, 2, 16) and a["design.voxels"].dtype == np.int8
assert a["array.shape"].shape == (6, 2, 9, 2)
assert a["array.curvature"].shape == (6, 2, 9)
assert alphabet(sys.argv[2] + "/a", "design.voxels") == "xyzp"
print("ok")
"#;
    let scripts = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts");
    let out = python().args(["-c", script, scripts.to_str().unwrap(), d.to_str().unwrap()]).output().unwrap();
    assert!(out.status.success(), "{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    // The rows live in the dataset's campaign.toml: no file beside it is needed.
    std::fs::remove_file(d.join("designs.csv")).unwrap();
    let text = std::fs::read_to_string(d.join("c/campaign.toml")).unwrap();
    assert!(text.contains("[table]"));
    let out = bin().args(["spot-check", "c", "--index", "2"]).current_dir(&d).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("bit-identically"));
    let out = bin().args(["validate", "c"]).current_dir(&d).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stdout));
    // A missing column, and a column that is no parameter, are refused.
    std::fs::write(d.join("bad.toml"), table("designs.parquet", "table_keys = [\"design.voxels\", \"design.nope\"]\n"))
        .unwrap();
    let out = bin().args(["generate", "bad.toml", "--out", "bad"]).current_dir(&d).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr)
            .contains("key `campaign.table_keys`: the table has no column `design.nope`")
    );
    // A row the scene refuses (its own T_NI beside fixed inks) is refused before any run.
    let inked = table("designs.parquet", "table_keys = [\"design.voxels\", \"design.t_ni\"]\n")
        .replace("ny = 2", "ny = 2\ninks = [\"llllllllllllllll\", \"hhhhhhhhhhhhhhhh\"]");
    std::fs::write(d.join("inked.toml"), inked).unwrap();
    let out = bin().args(["generate", "inked.toml", "--out", "inked"]).current_dir(&d).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr)
            .contains("[table] row 0: key `design.t_ni`: per-voxel T_NI and `design.inks` are alternatives"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!d.join("inked").exists());
    std::fs::write(d.join("odd.csv"), "design.voxels,colour\npppppppppppppppp/xxxxxxxxxxxxxxxx,red\n").unwrap();
    std::fs::write(d.join("odd.toml"), table("odd.csv", "")).unwrap();
    let out = bin().args(["generate", "odd.toml", "--out", "odd"]).current_dir(&d).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("column `colour` is not a parameter of scene lce_voxel_beam")
    );
    assert!(!d.join("odd").exists() && !d.join("bad").exists());
}
