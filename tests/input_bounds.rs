//! Inputs bounded before anything runs: a layered program every row of which would fail is
//! refused before the first row, list sizes and the step counts of layered programs and
//! dark times are bounded up front, and dark periods are stepped with their own step.

mod common;

use common::{bin, scratch};
use morphgen::budget::{self, Limits};
use morphgen::params::Params;
use morphgen::process::vat::{ProcessParams, Schedule, Vat};
use morphgen::scene::{self, SceneOutput};

fn params(scene_name: &str, over: &[(&str, &str)]) -> (Box<dyn scene::Scene>, Params) {
    let sc = scene::find(scene_name).unwrap();
    let specs = sc.specs();
    let mut p = Params::defaults(&specs);
    for (k, v) in over {
        p.set_literal(&specs, k, v).unwrap_or_else(|e| panic!("{k} = {v}: {e}"));
    }
    (sc, p)
}

/// `morphgen generate` of `text` exits 2, creates nothing, and says why.
fn generate_err(name: &str, text: &str) -> String {
    let d = scratch("bounds", name);
    let f = d.join("c.toml");
    std::fs::write(&f, text).unwrap();
    let out = bin().args(["generate", f.to_str().unwrap(), "--out", d.join("d").to_str().unwrap()]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{name}: {err}");
    assert!(!d.join("d").exists(), "{name}: a refused campaign creates no dataset");
    err
}

fn campaign(scene_name: &str, fixed: &str, sample: &str, outputs: &str) -> String {
    format!(
        r#"
[campaign]
name = "bounds"
scene = "{scene_name}"
samples = 4
seed = 3
design = "sobol"
shard_rows = 4

{fixed}

{sample}

[outputs]
{outputs}
"#
    )
}

/// A layered program that the scene refuses in every row is refused before the first
/// row (exit 2, nothing written), naming the key, its value and what is allowed, and the
/// section it comes from: per-layer lists of the wrong length and fewer mesh rows than
/// layers, fixed or reached by a sampled key at one end of its range, in the cure and in
/// the mechanics scenes.
#[test]
fn layer_programs_every_row_of_which_would_fail_are_refused_before_the_first_row() {
    let cure_out = r#"scalars = ["mean_c_a_ratio"]"#;
    let mech_out = r#"scalars = ["delta_ratio_end"]"#;
    let cases = [
        (
            "dark_times",
            campaign(
                "photo_cure",
                "[fixed.layers]\ncount = 2\ndark_times = [\"1 s\", \"2 s\", \"3 s\"]",
                "[sample.\"laser.intensity\"]\ndist = \"uniform\"\nlow = \"100 W/m2\"\nhigh = \"200 W/m2\"",
                cure_out,
            ),
            vec!["[fixed]", "key `layers.dark_times`: 3 values for layers.count = 2; allowed 0, 1 or 2 values"],
        ),
        (
            "rows",
            campaign(
                "photo_cantilever",
                "[fixed.mesh]\ncells_x = 4\ncells_y = 3\n\n[fixed.layers]\ncount = 4",
                "[sample.\"laser.intensity\"]\ndist = \"uniform\"\nlow = \"100 W/m2\"\nhigh = \"200 W/m2\"",
                mech_out,
            ),
            vec![
                "[fixed]",
                "key `mesh.cells_y`: value 3 is below layers.count = 4; allowed at least one row per layer (4 or more)",
            ],
        ),
        (
            "sampled_count",
            campaign(
                "photo_cure",
                "[fixed.mesh]\ncells_x = 4\ncells_y = 4",
                "[sample.\"layers.count\"]\ndist = \"integer\"\nlow = 1\nhigh = 3",
                cure_out,
            ),
            vec![
                "[sample.\"layers.count\"] at its high end",
                "key `mesh.cells_y`: value 4 is not a multiple of layers.count = 3",
            ],
        ),
        (
            "tension_dark_times",
            campaign(
                "photo_tension",
                "[fixed.mesh]\ncells_x = 4\ncells_y = 4\n\n[fixed.layers]\ncount = 2\ndark_times = [\"1 s\", \"2 s\", \"3 s\"]",
                "[sample.\"load.force\"]\ndist = \"uniform\"\nlow = \"1 N\"\nhigh = \"2 N\"",
                mech_out,
            ),
            vec!["key `layers.dark_times`: 3 values for layers.count = 2"],
        ),
    ];
    for (name, text, wants) in cases {
        let err = generate_err(name, &text);
        for want in wants {
            assert!(err.contains(want), "{name}: want {want:?}, got {err}");
        }
    }
}

/// A list parameter takes at most `MAX_LIST_LEN` entries: 100 000 shape temperatures
/// (each a recorded shape of the voxel beam) are refused when read, naming the key, the
/// count and the allowed one, in a config and in a campaign, before anything runs.
#[test]
fn long_lists_are_refused_naming_the_key_and_the_allowed_length() {
    let sc = scene::find("lce_voxel_beam").unwrap();
    let specs = sc.specs();
    let temps: Vec<String> = (0..100_000).map(|k| format!("\"{} degC\"", 60.0 + k as f64 * 1e-4)).collect();
    let literal = format!("[{}]", temps.join(", "));
    let err = Params::defaults(&specs).set_literal(&specs, "output.shape_temperatures", &literal).unwrap_err();
    assert!(
        err.starts_with("key `output.shape_temperatures`: value has 100000 entries; allowed at most 256 entries"),
        "{err}"
    );
    let ok: Vec<String> = (0..256).map(|k| format!("\"{} degC\"", 60.0 + k as f64 * 0.1)).collect();
    assert!(
        Params::defaults(&specs)
            .set_literal(&specs, "output.shape_temperatures", &format!("[{}]", ok.join(", ")))
            .is_ok()
    );
    let text = campaign(
        "lce_voxel_beam",
        &format!("[fixed.output]\nshape_temperatures = {literal}"),
        "[sample.\"material.g\"]\ndist = \"uniform\"\nlow = \"1 kPa\"\nhigh = \"2 kPa\"",
        "scalars = [\"tip_y_end\"]",
    );
    let t0 = std::time::Instant::now();
    let err = generate_err("shape_temperatures", &text);
    assert!(err.contains("key `output.shape_temperatures`: value has 100000 entries; allowed at most 256"), "{err}");
    assert!(t0.elapsed().as_secs_f64() < 30.0, "refused before any row: {:?}", t0.elapsed());
}

/// A layered program's macro steps are counted whole before the first layer: every layer
/// and pass of the scan at √c/v/steps-per-spot plus each dark time, against the sample's
/// budget. 64 layers × 100 passes × 120 steps is refused up front by `morphgen run`
/// (exit 2, at once, naming `laser.c` and the count of exposures), where it used to run
/// layer by layer until the budget stopped it; a dark time of 1e5 s in every layer is no
/// longer refused at all: it costs at most `DARK_STEPS` macro steps.
#[test]
fn layered_step_counts_are_bounded_before_the_first_layer() {
    let (sc, p) = params(
        "photo_cure",
        &[
            ("layers.count", "64"),
            ("layers.passes", "100"),
            ("mesh.cells_y", "64"),
            ("mesh.cells_x", "4"),
            ("layers.speeds", "[\"1 m/s\"]"),
        ],
    );
    let limits = Limits::new("--max-steps", "--max-seconds");
    let err = scene::plan::check(&p, &limits).unwrap_err();
    assert!(
        err.starts_with(
            "key `laser.c`: value 1e-6 m2 needs 7.6800e5 time steps for the 6400 exposures of the 64-layer program"
        ),
        "{err}"
    );
    assert!(err.contains("more than the 100000 allowed per sample (key `--max-steps`)"), "{err}");
    assert!(sc.check(&p).is_ok(), "the program itself is valid: only its cost is refused");
    let d = scratch("bounds", "cli_layers");
    let cfg = d.join("c.toml");
    std::fs::write(
        &cfg,
        "scene = \"photo_cure\"\n[mesh]\ncells_x = 4\ncells_y = 64\n[layers]\ncount = 64\npasses = 100\nspeeds = [\"1 m/s\"]\n",
    )
    .unwrap();
    let t0 = std::time::Instant::now();
    let out = bin().args(["run", cfg.to_str().unwrap(), "--out", d.join("o").to_str().unwrap()]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("key `laser.c`") && err.contains("6400 exposures"), "{err}");
    assert!(t0.elapsed().as_secs_f64() < 10.0, "refused before the first layer: {:?}", t0.elapsed());

    // 1e5 s of dark time after each of two layers: 2 × (120 + 16) macro steps, fine.
    let (sc, p) = params(
        "photo_cure",
        &[("layers.count", "2"), ("layers.dark_times", "[\"1e5 s\"]"), ("mesh.cells_x", "6"), ("mesh.cells_y", "4")],
    );
    scene::plan::check(&p, &limits).unwrap();
    let (out, why) = budget::run(limits, || sc.run(&p));
    assert!(why.is_none(), "{why:?}");
    let out: SceneOutput = out.unwrap();
    assert!(out.report.ok(), "{:?}", out.report.status);
    assert_eq!(out.scalars["macro_steps"], 2.0 * (120.0 + 16.0));
}

/// Dark periods are stepped with their own step (`DARK_STEPS` per dark time, never finer
/// than the scan's): without light the macro step resolves nothing, the adaptive
/// integrator keeps the kinetics to its tolerance inside each step. Against a fine
/// reference (the scan's step all through the dark, kinetics tolerance 1e-8) the coarse
/// dark stepping is as accurate as the scan's step was, for constant and variable
/// absorbance: ρ after 60 s of dark cure within 2 × the fine-step error + 1e-5 at every
/// point, and both within 1e-3 (the default tolerance).
#[test]
fn dark_periods_stepped_coarsely_match_a_fine_reference() {
    use morphgen::fe::element::{ElementValues, Quadrature};
    use morphgen::fe::mesh::Order;
    use morphgen::process::kinetics::{ImplicitSettings, Integrator};
    use morphgen::scene::photo::cure::vat_mesh;
    for case in ["constant", "variable"] {
        let (_, p) =
            params("photo_cure", &[("laser.dark_time", "\"60 s\""), ("absorbance.case", &format!("\"{case}\""))]);
        let process = ProcessParams::from_params(&p, 0.03).unwrap();
        let mesh = vat_mesh(0.03, 0.01, 6, 4, Order::Linear);
        let values = ElementValues::new(&mesh, &Quadrature::for_order(Order::Linear)).unwrap();
        let rho_of = |pr: &ProcessParams, sched: &Schedule| {
            let mut vat = Vat::new(&mesh, &values, pr.kinetics, pr.absorbance, pr.light, pr.integrator).unwrap();
            vat.run(&pr.laser, sched, &[], &mut |_, _, _| Ok(())).unwrap();
            ((0..vat.len()).map(|q| vat.rho(q)).collect::<Vec<f64>>(), vat.macro_steps)
        };
        let coarse_sched = process.schedule();
        let fine_sched = Schedule { dark: None, ..process.schedule() };
        let tight =
            ProcessParams { integrator: Integrator::Rosenbrock(ImplicitSettings::new(1e-8, f64::INFINITY)), ..process };
        let (coarse, n_coarse) = rho_of(&process, &coarse_sched);
        let (fine, n_fine) = rho_of(&process, &fine_sched);
        let (reference, _) = rho_of(&tight, &fine_sched);
        assert_eq!(n_coarse, 120 + 16, "{case}");
        assert_eq!(n_fine, 120 + 240, "{case}");
        let err = |v: &[f64]| v.iter().zip(&reference).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        let (e_coarse, e_fine) = (err(&coarse), err(&fine));
        println!("{case}: max |Δρ| vs reference: dark step {:.2e}, scan step {:.2e}", e_coarse, e_fine);
        assert!(e_coarse <= 2.0 * e_fine + 1e-5, "{case}: coarse {e_coarse:.3e} vs fine {e_fine:.3e}");
        assert!(e_coarse < 1e-3 && e_fine < 1e-3, "{case}: {e_coarse:.3e}, {e_fine:.3e}");
        // The dark cure is real: ρ grows after the light is gone.
        let (lit, _) = rho_of(&process, &Schedule { t_end: process.laser.curing_time(), ..process.schedule() });
        assert!(reference.iter().zip(&lit).any(|(a, b)| a - b > 1e-3), "{case}: no dark cure");
    }
}

/// The resampled curve length `outputs.curves.points` states the range it takes: 0 and 1
/// both say [2, 100000] (1 used to be allowed by the message and refused by the check).
#[test]
fn curve_points_state_their_true_range() {
    for points in [0, 1] {
        let text = campaign(
            "photo_cure",
            "",
            "[sample.\"laser.intensity\"]\ndist = \"uniform\"\nlow = \"100 W/m2\"\nhigh = \"200 W/m2\"",
            &format!("curves = [{{ name = \"depth_profile\", columns = [\"xi\", \"rho\"], points = {points} }}]"),
        );
        let err = generate_err(&format!("points{points}"), &text);
        assert!(
            err.contains(&format!("key `outputs.curves.points`: value {points} is out of range; allowed [2, 100000]")),
            "{err}"
        );
    }
}

/// Material below the gel point is removed from the loaded body (docs/model.md §4.3), so
/// the patch deflection of a part with an uncured bottom zone no longer fails quietly:
/// photo_cantilever cured at 1 mm/s, 100 W/m² (21 % uncured), 2 mm patch at the top of
/// the end face, 20 N, Q9 30 × 10, 60 × 20, 120 × 40. Under the former ersatz bulk
/// (G_min = 1e-4 Ḡ in every uncured cell) δ drifted by 0.2 % per halving (observed order
/// 0.2) and 120 × 40 failed at 18 N; removed, every mesh reaches 20 N and the meshes agree
/// within the one-cell staircase of the gel front (measured 15.521, 15.549, 15.504 mm:
/// 0.29 % between the two finest, asserted below 0.5 %; docs/fidelity.md). A load that
/// acts on removed material is a failed row of class `uncured_load_point`, not a
/// deflection of liquid resin.
#[test]
fn a_part_with_uncured_material_is_loaded_without_it_on_every_mesh() {
    let base = [
        ("laser.speed", "\"1 mm/s\""),
        ("laser.intensity", "\"100 W/m2\""),
        ("load.kind", "\"patch\""),
        ("output.fields", "false"),
    ];
    let mut deltas = Vec::new();
    for (nx, ny) in [("30", "10"), ("60", "20"), ("120", "40")] {
        let mut over = base.to_vec();
        over.extend([("mesh.cells_x", nx), ("mesh.cells_y", ny)]);
        let (sc, p) = params("photo_cantilever", &over);
        let out = sc.run(&p).unwrap();
        assert!(out.report.ok(), "{nx} × {ny}: {:?}", out.report.status);
        assert!(out.scalars["uncured_fraction"] > 0.2, "the setup leaves an uncured zone");
        assert_eq!(out.scalars["F_end"], 20.0);
        deltas.push(out.scalars["delta_y_end"]);
    }
    let (d1, d2) = ((deltas[1] - deltas[0]).abs(), (deltas[2] - deltas[1]).abs());
    println!("δY_end {deltas:?} m, differences {d1:.3e}, {d2:.3e}");
    assert!(d1 < 5e-3 * deltas[2] && d2 < 5e-3 * deltas[2], "{deltas:?}");

    // The force at the bottom-right corner acts on liquid resin: a failed row that says so.
    let mut over = base.to_vec();
    over.extend([("load.y", "\"-10 mm\""), ("load.force", "\"1e-6 N\"")]);
    let (sc, p) = params("photo_cantilever", &over);
    let out = sc.run(&p).unwrap();
    match &out.report.status {
        morphgen::fe::stepping::Status::Failed(class, why) => {
            assert_eq!(*class, morphgen::fe::stepping::ReasonClass::UncuredLoadPoint);
            assert!(why.contains("cure.uncured = \"removed\""), "{why}");
        }
        s => panic!("a load on uncured material must fail: {s:?}"),
    }
    assert!(out.arrays.is_empty(), "a failed row has no array");
}
