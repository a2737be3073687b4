//! Scene-level checks: the homogeneous scenes equal the closed form, the hinge rotation
//! converges under mesh refinement, and the beams respect their contact and layers. (Every
//! shipped config is parsed and run by tests/configs.rs.)

mod common;

use common::scene_params as params;
use morphgen::material::lce::{OrderLaw, spontaneous_stretch};
use morphgen::scene;

/// lce_strip (material point) equals the Warner–Terentjev closed form at every T.
#[test]
fn lce_strip_scene_equals_closed_form() {
    let s = scene::find("lce_strip").unwrap();
    let out = s.run(&params(s.as_ref(), &[("material.c", "\"6 K\"")])).unwrap();
    let law = OrderLaw { q0: 0.46, t_ni: 86.0, c: 6.0 };
    let c = &out.curves[0];
    let (t, l) = (c.column("T").unwrap(), c.column("lambda_par").unwrap());
    for (t, l) in t.iter().zip(l) {
        let exact = spontaneous_stretch(law.order(120.0), law.order(*t));
        assert!((l - exact).abs() < 1e-12, "T = {t}: {l} vs {exact}");
    }
}

/// Above G_t the strip does not actuate; at Ḡ it actuates fully (φ = 1).
#[test]
fn crosslink_strip_limits() {
    let s = scene::find("lce_strip_crosslink").unwrap();
    let out = s.run(&params(s.as_ref(), &[("material.g", "\"6 MPa\"")])).unwrap();
    assert!((out.scalars["lambda_par_end"] - 1.0).abs() < 1e-12);
    let out = s.run(&params(s.as_ref(), &[("material.g", "\"1 MPa\"")])).unwrap();
    let law = OrderLaw { q0: 0.5, t_ni: 65.0, c: 8.0 };
    let exact = spontaneous_stretch(law.order(25.0), law.order(150.0));
    assert!((out.scalars["lambda_par_end"] - exact).abs() < 1e-12);
}

fn hinge_rotation(cells_x: i64, cells_y: i64, tile: i64) -> f64 {
    let s = scene::find("lce_hinge").unwrap();
    let p = params(
        s.as_ref(),
        &[
            ("heating.t_end", "\"65 degC\""),
            ("mesh.cells_x", &cells_x.to_string()),
            ("mesh.cells_y", &cells_y.to_string()),
            ("mesh.tile_cells_x", &tile.to_string()),
            ("heating.dt", "\"0.05 s\""),
            ("solver.rel_tol", "1e-10"),
            ("output.curve_step", "\"10 K\""),
            ("output.snapshot_ratios", "[1.2]"),
        ],
    );
    let out = s.run(&p).unwrap();
    assert!(out.report.ok(), "{:?}", out.report);
    out.scalars["rotation_end_deg"]
}

/// Mesh convergence of the hinge rotation at T_B = 65 °C (Q9, heat on the same mesh):
/// three meshes refined by 2; the observed order p = log2(|r1 − r2| / |r2 − r3|).
#[test]
fn hinge_rotation_converges_under_refinement() {
    let r: Vec<f64> =
        [(2, 1, 2), (4, 2, 4), (8, 4, 8), (16, 8, 16)].iter().map(|&(a, b, c)| hinge_rotation(a, b, c)).collect();
    let p0 = ((r[0] - r[1]).abs() / (r[1] - r[2]).abs()).log2();
    let p = ((r[1] - r[2]).abs() / (r[2] - r[3]).abs()).log2();
    eprintln!("observed orders: {p0:.2} (coarse triple), {p:.2} (fine triple)");
    let extrapolated = r[3] + (r[3] - r[2]) / (2f64.powf(p) - 1.0);
    eprintln!("hinge rotation at 65 °C: {r:?} deg, observed order {p:.2}, Richardson {extrapolated:.4} deg");
    assert!(r.iter().all(|v| v.is_finite() && *v > 1.0));
    assert!(p > 1.0, "observed order {p}");
    assert!((r[3] - extrapolated).abs() < 0.001 * extrapolated.abs());
}

/// Per-block T_NI: raising every block's T_NI far above the heating range stops the
/// actuation (the tip stays put), and the list length is checked.
#[test]
fn per_block_transition_temperatures() {
    let s = scene::find("lce_beam").unwrap();
    let base =
        s.run(&params(s.as_ref(), &[("heating.t_end", "\"60 degC\""), ("output.shape_ratios", "[1.1]")])).unwrap();
    let cold = s
        .run(&params(
            s.as_ref(),
            &[
                ("heating.t_end", "\"60 degC\""),
                ("output.shape_ratios", "[1.1]"),
                ("design.t_ni_blocks", "[\"390 degC\", \"390 degC\", \"390 degC\", \"390 degC\"]"),
            ],
        ))
        .unwrap();
    assert!(base.scalars["corner_y_end"].abs() > 1e-4);
    assert!(cold.scalars["corner_y_end"].abs() < 1e-3 * base.scalars["corner_y_end"].abs());
    let err = s.run(&params(s.as_ref(), &[("design.t_ni_blocks", "[\"50 degC\"]")])).err().unwrap();
    assert!(err.contains("design.t_ni_blocks") && err.contains("4 blocks"), "{err}");
}

/// The default beams run and bend; the plane-supported beam does not sink into the plane.
/// Bending: the last midline shape's tangent turns by more than 0.5 rad, and the corner
/// moves by more than 10 % of L. Direction, for the cross-link beam: both layers lie above
/// Ḡ, where φ falls with G, so the softer top layer (G_bottom/1.25) contracts more on
/// heating and the beam bends towards it (tip up).
#[test]
fn beams_run_and_respect_contact() {
    let l = 8e-3;
    for name in ["lce_beam", "lce_crosslink_beam"] {
        let s = scene::find(name).unwrap();
        let out = s.run(&params(s.as_ref(), &[])).unwrap();
        assert!(out.report.ok(), "{name}: {:?}", out.report);
        let tip = out.curves.iter().find(|c| c.name == "tip_path").unwrap();
        assert!(tip.rows.iter().flatten().all(|v| v.is_finite()));
        let mid = out.curves.iter().find(|c| c.name == "midline").unwrap();
        let (nx, ny) = (mid.columns.len() - 2, mid.columns.len() - 1);
        // Total turning of the midline's tangent (a straight beam has none; the alternating
        // blocks of lce_beam give an S, whose turning adds up over both bends).
        let angles: Vec<f64> = mid.rows.windows(2).map(|w| (w[1][ny] - w[0][ny]).atan2(w[1][nx] - w[0][nx])).collect();
        let turning: f64 = angles.windows(2).map(|a| (a[1] - a[0]).abs()).sum();
        assert!(turning > 0.5, "{name}: the midline turns by only {turning} rad");
        let (cx, cy) = (out.scalars["corner_x_end"], out.scalars["corner_y_end"]);
        assert!((cx - l).hypot(cy) > 0.1 * l, "{name}: corner at ({cx}, {cy})");
        if name == "lce_crosslink_beam" {
            assert!(cy > 0.0 && out.scalars["mid_tip_y_end"] > 0.0, "bends towards the softer top layer: {cy}");
        }
    }
    let s = scene::find("lce_beam").unwrap();
    let out = s
        .run(&params(
            s.as_ref(),
            &[
                ("support.kind", "\"plane\""),
                ("support.gravity", "\"9.81 m/s2\""),
                ("heating.t_end", "\"80 degC\""),
                ("output.shape_ratios", "[1.5]"),
            ],
        ))
        .unwrap();
    assert!(out.report.ok(), "{:?}", out.report);
    // Penalty contact: penetration is weight / penalty, far below the 0.5 mm thickness.
    assert!(out.scalars["max_penetration"] < 1e-5 * 0.5e-3, "{}", out.scalars["max_penetration"]);
}

/// Fields are written only on request; curves are the same either way.
#[test]
fn fields_only_on_request() {
    let s = scene::find("lce_beam").unwrap();
    let with =
        s.run(&params(s.as_ref(), &[("heating.t_end", "\"60 degC\""), ("output.shape_ratios", "[1.1]")])).unwrap();
    let without = s
        .run(&params(
            s.as_ref(),
            &[("heating.t_end", "\"60 degC\""), ("output.shape_ratios", "[1.1]"), ("output.fields", "false")],
        ))
        .unwrap();
    assert_eq!(with.snapshots.len(), 1);
    assert!(without.snapshots.is_empty());
    assert_eq!(with.curves[1].rows, without.curves[1].rows);
}

/// The midline is taken at h/2 itself, also when no node row lies there (layers of
/// thickness ratio 0.7, the nearest node row 6 % of h above h/2). Reference: a homogeneous
/// cantilever (equal layers, uniform heating) is symmetric about its mid-plane, so the
/// mid-plane stays at y = h/2 (u_y is odd about it), within 1e-3 h here (measured 3e-4 h:
/// the uneven mesh breaks the symmetry at discretisation level near the clamp; the row
/// nearest h/2 would be 6e-2 h off). Away from the clamp the strip stretches freely: x(L) ≈ L λ∥ from the order law.
#[test]
fn midline_is_at_half_thickness_on_uneven_layers() {
    let s = scene::find("lce_crosslink_beam").unwrap();
    let out = s
        .run(&params(
            s.as_ref(),
            &[
                ("design.ratio", "1.0"),
                ("design.thickness_ratio", "0.7"),
                ("heating.mode", "\"uniform\""),
                ("heating.t_end", "\"80 degC\""),
                ("output.shape_ratios", "[1.5]"),
            ],
        ))
        .unwrap();
    assert!(out.report.ok(), "{:?}", out.report);
    let (h, l) = (0.5e-3, 8e-3);
    // Free stretch along x from the order law with φ(G_bottom) (docs/model.md §3.4), at
    // T = 1.5 T_NI = 75 °C.
    let (g, g_opt, g_t, a2): (f64, f64, f64, f64) = (5e6, 0.4e6, 6e6, 2.0);
    let phi = 1.0 - ((g - g_opt) / (g_t - g_opt)).powf(a2);
    let order = |t: f64| 0.3 / (1.0 + ((t - 50.0) / 20.0).exp());
    let (s0, s1) = (order(25.0), order(25.0) + phi * (order(75.0) - order(25.0)));
    let lam = ((1.0 + 2.0 * s1) * (1.0 - s0) / ((1.0 + 2.0 * s0) * (1.0 - s1))).cbrt();
    let mid = out.curves.iter().find(|c| c.name == "midline").unwrap();
    let worst = mid.rows.iter().map(|r| (r[2] - 0.5 * h).abs()).fold(0.0, f64::max);
    println!("midline |y − h/2| ≤ {:.2e} h", worst / h);
    assert!(worst < 1e-3 * h, "the midline leaves h/2 by {:.2e} h", worst / h);
    let tip = mid.rows.last().unwrap();
    // Within 1 % of the contraction L(1 − λ∥) (measured 0.23 %: the clamp holds the lateral
    // contraction back over a length of about h).
    assert!((tip[1] - l * lam).abs() < 1e-2 * l * (1.0 - lam).abs(), "x(L) {} vs L λ∥ {}", tip[1], l * lam);
}

/// An ink preset is the whole order law: an order-law key set beside it is refused, not
/// silently replaced; at its default it is accepted.
#[test]
fn hinge_ink_preset_refuses_order_law_keys() {
    let sc = scene::find("lce_hinge").unwrap();
    let short = [("heating.t_end", "\"90 degC\""), ("output.snapshot_ratios", "[1.1]"), ("output.fields", "false")];
    for (key, value) in [("material.t_ni", "\"60 degC\""), ("material.q0", "0.4"), ("material.c", "\"12 K\"")] {
        let mut set = short.to_vec();
        set.extend([("material.ink", "\"ltni\""), (key, value)]);
        let err =
            sc.run(&params(sc.as_ref(), &set)).err().unwrap_or_else(|| panic!("{key} beside an ink was accepted"));
        assert!(err.starts_with(&format!("key `{key}`")) && err.contains("material.ink = \"ltni\""), "{err}");
        // The same key is used with the custom order law.
        let mut custom = short.to_vec();
        custom.push((key, value));
        assert!(sc.run(&params(sc.as_ref(), &custom)).is_ok());
    }
    let set = [
        ("heating.t_end", "\"130 degC\""),
        ("output.snapshot_ratios", "[1.1]"),
        ("output.fields", "false"),
        ("material.ink", "\"htni\""),
    ];
    let out = sc.run(&params(sc.as_ref(), &set));
    assert!(out.as_ref().is_ok_and(|o| o.report.ok()), "{:?}", out.map(|o| o.report.status));
}
