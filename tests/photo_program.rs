//! Mechanics of a part cured layer by layer (photo_cantilever / photo_tension with a
//! `[layers]` section) and its F–δ array: a one-layer stack is the single-pass part, a
//! program the mechanics cannot take is refused, and the deflection array under the patch
//! load converges with the mesh.

use morphgen::params::Params;
use morphgen::scene::{self, SceneOutput};

fn run(scene_name: &str, over: &[(&str, &str)]) -> Result<SceneOutput, String> {
    let sc = scene::find(scene_name).unwrap();
    let specs = sc.specs();
    let mut p = Params::defaults(&specs);
    for (k, v) in over {
        p.set_literal(&specs, k, v).map_err(|e| format!("{k} = {v}: {e}"))?;
    }
    p.check_shapes(&specs)?;
    sc.run(&p)
}

fn array<'a>(out: &'a SceneOutput, name: &str) -> &'a [f64] {
    &out.arrays.iter().find(|a| a.name == name).unwrap_or_else(|| panic!("no array {name}")).values
}

const PATCH: [(&str, &str); 4] = [
    ("load.kind", "\"patch\""),
    ("output.points", "8"),
    ("output.fields", "false"),
    ("laser.intensity", "\"150 W/m2\""),
];

/// One layer whose program is given in `[layers]` (the layered cure path) loads like the
/// single pass of the same scan, to round-off, in both tests; the array is the curve's δ
/// column at the fixed force grid.
#[test]
fn one_layer_stack_is_the_single_pass_part() {
    for (scene_name, name, col) in [("photo_cantilever", "deflection", 1), ("photo_tension", "extension", 1)] {
        let mut base: Vec<(&str, &str)> = PATCH.to_vec();
        base.extend([("mesh.cells_x", "8"), ("mesh.cells_y", "4")]);
        let single = run(scene_name, &base).unwrap();
        let mut layered = base.clone();
        layered.extend([("layers.speeds", "[\"1 mm/s\"]"), ("layers.intensities", "[\"150 W/m2\"]")]);
        let stack = run(scene_name, &layered).unwrap();
        assert!(single.report.ok() && stack.report.ok());
        let (a, b) = (array(&single, name), array(&stack, name));
        assert_eq!(a.len(), 8);
        let curve = &single.curves[0];
        for k in 0..8 {
            assert_eq!(a[k], curve.rows[k + 1][col], "{scene_name}: the array is the curve's δ");
            assert!((a[k] - b[k]).abs() <= 1e-9 * a[k].abs(), "{scene_name} level {k}: {} vs {}", a[k], b[k]);
        }
        for key in ["Gamma", "mean_G_ratio", "uncured_fraction"] {
            let (x, y) = (single.scalars[key], stack.scalars[key]);
            assert!((x - y).abs() <= 1e-9 * x.abs().max(1e-12), "{scene_name} {key}: {x} vs {y}");
        }
    }
}

/// Programs the mechanics cannot take: a per-layer vector of the wrong length (the key,
/// its length and the allowed one named), fewer cell rows than layers, and the
/// single-pass comparison setups next to a program.
#[test]
fn bad_layer_programs_are_refused() {
    let e = run("photo_cantilever", &[("layers.count", "2"), ("layers.speeds", "[\"1 mm/s\"]")]).unwrap_err();
    assert!(e.contains("layers.speeds") && e.contains("exactly 2"), "{e}");
    let e = run("photo_cantilever", &[("layers.count", "6")]).err().unwrap_or_default();
    assert!(e.contains("mesh.cells_y") && e.contains("allowed at least one row per layer"), "{e}");
    let e = run(
        "photo_cantilever",
        &[
            ("layers.count", "5"),
            ("layers.speeds", "[\"1 mm/s\", \"1 mm/s\", \"1 mm/s\", \"1 mm/s\", \"1 mm/s\"]"),
            ("compare.speeds", "[\"1 mm/s\"]"),
        ],
    )
    .unwrap_err();
    assert!(e.contains("compare.speeds") && e.contains("[layers]"), "{e}");
}

/// The deflection array of a three-layer part under the patch load converges with the
/// mesh: on 6×3, 12×6, 24×12 Q9 (cure and mechanics refined together) the differences of
/// successive meshes shrink with an observed order above 1 (measured 1.55), and the finest
/// step moves no load level by more than 1 % of its deflection (measured 0.7 %). The
/// program cures every layer through; one that leaves the bottom of a layer uncured at
/// the end of its scan (x = w) puts a soft notch beside the load, which converges more
/// slowly (docs/fidelity.md).
#[test]
fn deflection_array_converges_with_the_mesh() {
    let program = [
        ("layers.count", "3"),
        ("layers.speeds", "[\"0.5 mm/s\", \"1 mm/s\", \"1 mm/s\"]"),
        ("layers.intensities", "[\"150 W/m2\", \"100 W/m2\", \"200 W/m2\"]"),
    ];
    let mut curves = Vec::new();
    for (nx, ny) in [("6", "3"), ("12", "6"), ("24", "12")] {
        let mut over: Vec<(&str, &str)> = PATCH.to_vec();
        over.extend(program);
        over.extend([("mesh.cells_x", nx), ("mesh.cells_y", ny)]);
        let out = run("photo_cantilever", &over).unwrap();
        assert!(out.report.ok(), "{nx}×{ny}: {:?}", out.report.status);
        curves.push(array(&out, "deflection").to_vec());
    }
    let diff = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let (d1, d2) = (diff(&curves[0], &curves[1]), diff(&curves[1], &curves[2]));
    let order = (d1 / d2).log2();
    let end = curves[2][7];
    println!(
        "deflection at F_end: {:?}; differences {d1:.3e}, {d2:.3e} m; observed order {order:.2}",
        [curves[0][7], curves[1][7], curves[2][7]]
    );
    assert!(order > 1.0, "observed order {order} (differences {d1}, {d2})");
    for k in 0..8 {
        assert!((curves[2][k] - curves[1][k]).abs() < 1e-2 * curves[2][k], "level {k}: {:?}", curves);
    }
    assert!(end > 0.0);
}
