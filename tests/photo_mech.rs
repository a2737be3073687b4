//! Verification of the photopolymerized-part mechanics (docs/model.md §6) and of the process
//! optimization: closed-form references independent of the FE code, with the tolerance
//! and its reason next to each check.

mod common;

use common::scene_params as params;
use morphgen::fe::stepping::Status;
use morphgen::scene::photo::part::{LoadCase, Part, segment_weights};
use morphgen::scene::{self, Scene, SceneOutput};

const G_BAR: f64 = 267e6;

fn scene(name: &str) -> Box<dyn Scene> {
    scene::find(name).unwrap_or_else(|| panic!("scene {name} is registered"))
}

fn run(name: &str, over: &[(&str, &str)]) -> SceneOutput {
    let sc = scene(name);
    sc.run(&params(sc.as_ref(), over)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn column(out: &SceneOutput, curve: &str, col: &str) -> Vec<f64> {
    out.curves
        .iter()
        .find(|c| c.name == curve)
        .unwrap_or_else(|| panic!("no curve {curve}"))
        .column(col)
        .unwrap_or_else(|| panic!("no column {curve}.{col}"))
}

/// Exact inverse Langevin by Newton on L(β) = coth β − 1/β (series near 0).
fn inverse_langevin_exact(x: f64) -> f64 {
    let lang = |b: f64| if b.abs() < 1e-4 { b / 3.0 - b * b * b / 45.0 } else { 1.0 / b.tanh() - 1.0 / b };
    let dlang = |b: f64| if b.abs() < 1e-4 { 1.0 / 3.0 - b * b / 15.0 } else { 1.0 / (b * b) - 1.0 / b.sinh().powi(2) };
    let mut b = 3.0 * x / (1.0 - x * x);
    for _ in 0..100 {
        let step = (lang(b) - x) / dlang(b);
        b -= step;
        if step.abs() < 1e-15 * b.abs() {
            break;
        }
    }
    b
}

/// Uniaxial tension of the uniformly cured part, lateral faces free (roller at x = 0, the
/// right edge a tie in x with free y): the deformation is homogeneous, so the nominal stress
/// F/(h t) equals the incompressible plane-stress closed forms at the measured stretch
/// λ = 1 + δX/w, and the mid-height point moves by (λ^(−1/2) − 1) h/2 (λ2 = λ3 = λ^(−1/2)):
/// - Gaussian network: P = G (λ − λ⁻²);
/// - Mooney–Rivlin: P = 2 (C1 + C2/λ)(λ − λ⁻²), C1 = G/(2(1 + r)), C2 = r C1;
/// - 8-chain: P = G √N β (λ − λ⁻²)/(3 λch), β = L⁻¹(λch/√N), λch² = (λ² + 2/λ)/3,
///   against the exact L⁻¹ (the law uses Kröger's approximation, ≤ 0.28 % in β).
///
/// The FE is exact for a homogeneous state (patch test), so the first two match to the
/// Newton tolerance (1e-9 relative here; checked to 1e-7).
#[test]
fn uniaxial_tension_matches_the_incompressible_closed_forms() {
    let base = [
        ("cure.source", "\"uniform\""),
        ("bar.kind", "\"tie_x\""),
        ("support.left", "\"roller\""),
        ("mesh.order", "\"linear\""),
        ("mesh.cells_x", "4"),
        ("mesh.cells_y", "2"),
        ("load.force", "\"8000 N\""),
        ("output.points", "8"),
        ("output.fields", "false"),
    ];
    let (w, h, t) = (0.03, 0.01, 1e-3);
    let laws: [(&[(&str, &str)], f64); 4] = [
        (&[("material.network", "\"gaussian\"")], 1e-7),
        (&[("material.network", "\"gaussian\""), ("cure.uniform_ratio", "0.25")], 1e-7),
        (&[("material.network", "\"mooney_rivlin\""), ("material.c2_c1", "0.4")], 1e-7),
        (&[("material.network", "\"eight_chain\""), ("material.n", "6.0")], 2.9e-3),
    ];
    for (extra, tol) in laws {
        let mut over = base.to_vec();
        over.extend_from_slice(extra);
        let out = run("photo_tension", &over);
        assert!(out.report.ok(), "{extra:?}: {:?}", out.report.status);
        let ratio = extra.iter().find(|(k, _)| *k == "cure.uniform_ratio").map_or(1.0, |(_, v)| v.parse().unwrap());
        let g = ratio * G_BAR;
        let (f, dx, dy) = (
            column(&out, "load_displacement", "F"),
            column(&out, "load_displacement", "delta_x"),
            column(&out, "load_displacement", "delta_y"),
        );
        assert_eq!(f.len(), 9);
        let mut worst = 0.0f64;
        for k in 1..f.len() {
            let l = 1.0 + dx[k] / w;
            let s = l - l.powi(-2);
            let p = match extra[0].1 {
                "\"mooney_rivlin\"" => {
                    let r = 0.4;
                    let c1 = g / (2.0 * (1.0 + r));
                    2.0 * (c1 + r * c1 / l) * s
                }
                "\"eight_chain\"" => {
                    let n: f64 = 6.0;
                    let lch = ((l * l + 2.0 / l) / 3.0).sqrt();
                    g * n.sqrt() * inverse_langevin_exact(lch / n.sqrt()) * s / (3.0 * lch)
                }
                _ => g * s,
            };
            let fe = f[k] / (h * t);
            worst = worst.max((fe - p).abs() / p);
            // Lateral contraction at mid-height (the pinned node is the bottom-left one).
            let dy_exact = (l.powf(-0.5) - 1.0) * h / 2.0;
            assert!((dy[k] - dy_exact).abs() < 1e-7 * h, "{extra:?} F = {}: δy {} vs {dy_exact}", f[k], dy[k]);
        }
        println!("uniaxial {extra:?}: max relative stress error {worst:.2e}, final λ {:.3}", 1.0 + dx[8] / w);
        assert!(worst < tol, "{extra:?}: max relative error {worst:.3e} ≥ {tol}");
        assert!(1.0 + dx[8] / w > 1.5, "the check must reach large stretch");
    }
}

/// A slender uniformly cured cantilever (30 × 1 mm, Q9 60 × 2) under a small tip load
/// equals Euler–Bernoulli, δ = F L³/(3 E I), E = 3G. Expected deviations: shear
/// (Timoshenko adds 3EI/(κGAL²) ≈ 0.1 %) and the fully clamped root (stiffer, ~0.2 %);
/// δ/L = 1e-3 keeps the geometric nonlinearity at ~1e-6. Measured −0.12 %; tolerance 0.5 %.
/// The thesis' 30 × 10 mm part is only a consistency check against Timoshenko (+κ = 5/6
/// shear term): measured +3 %, within 10 %.
#[test]
fn slender_cantilever_matches_beam_theory() {
    let (g, l, t): (f64, f64, f64) = (G_BAR, 0.03, 1e-3);
    let e = 3.0 * g;
    let common = [("cure.source", "\"uniform\""), ("output.points", "2"), ("output.fields", "false")];
    let mut over = common.to_vec();
    over.extend([
        ("geometry.height", "\"1 mm\""),
        ("load.force", "\"2e-4 N\""),
        ("mesh.cells_x", "60"),
        ("mesh.cells_y", "2"),
    ]);
    let out = run("photo_cantilever", &over);
    assert!(out.report.ok(), "{:?}", out.report.status);
    let h = 1e-3;
    let i = t * h * h * h / 12.0;
    let eb = 2e-4 * l.powi(3) / (3.0 * e * i);
    let fe = out.scalars["delta_y_end"];
    println!("slender cantilever: FE {fe:.6e}, Euler–Bernoulli {eb:.6e}, ratio {:.5}", fe / eb);
    assert!((fe / eb - 1.0).abs() < 5e-3, "FE {fe} vs beam theory {eb}");
    // The fully cured reference of the same run is the same body.
    assert!((out.scalars["delta_y_fc_end"] - fe).abs() < 1e-9 * fe);

    let mut over = common.to_vec();
    over.push(("load.force", "\"0.02 N\""));
    let out = run("photo_cantilever", &over);
    let h = 0.01;
    let i = t * h * h * h / 12.0;
    let timo = 0.02 * l.powi(3) / (3.0 * e * i) + 0.02 * l / (5.0 / 6.0 * g * t * h);
    let fe = out.scalars["delta_y_end"];
    println!("30 x 10 mm cantilever: FE {fe:.6e}, Timoshenko {timo:.6e}, ratio {:.4}", fe / timo);
    assert!((fe / timo - 1.0).abs() < 0.1, "FE {fe} vs Timoshenko {timo}");
}

/// The consistent nodal forces of a patch load reproduce the moments of the uniform
/// traction they replace: Σ w_m s_m^k = ∫_a^b s^k ds/(b − a) for k = 0, 1, 2, exactly for
/// Q9 edges (quadratic shape functions interpolate s² exactly; Q4 edges only up to k = 1),
/// also when the segment ends inside an edge.
#[test]
fn patch_weights_integrate_the_uniform_traction() {
    let nodes: Vec<usize> = (0..9).collect();
    let s: Vec<f64> = (0..9).map(|k| 0.25 * k as f64).collect();
    for (st, kmax) in [(2usize, 2i32), (1, 1)] {
        for (a, b) in [(0.0, 2.0), (0.3, 1.1), (0.6, 0.7), (1.5, 2.0), (0.0, 0.45)] {
            let w = segment_weights(&nodes, &s, st, a, b);
            for k in 0..=kmax {
                let fe: f64 = w.iter().map(|&(n, x)| x * s[n].powi(k)).sum();
                let exact = (b.powi(k + 1) - a.powi(k + 1)) / ((k + 1) as f64 * (b - a));
                assert!((fe - exact).abs() < 1e-14, "st {st} [{a}, {b}] moment {k}: {fe} vs {exact}");
            }
            // Only nodes of edges the segment touches carry load.
            assert!(w.iter().all(|&(n, _)| s[n] >= a - 0.5 - 1e-12 && s[n] <= b + 0.5 + 1e-12), "{w:?}");
        }
    }
}

fn patch_delta(test: &str, cells: (usize, usize), over: &[(&str, &str)]) -> f64 {
    let (cx, cy) = (cells.0.to_string(), cells.1.to_string());
    let mut o = vec![
        ("cure.source", "\"uniform\""),
        ("output.points", "1"),
        ("output.fields", "false"),
        ("solver.initial_step", "1.0"),
        ("solver.max_step", "1.0"),
        ("mesh.cells_x", cx.as_str()),
        ("mesh.cells_y", cy.as_str()),
    ];
    o.extend_from_slice(over);
    let out = run(test, &o);
    assert!(out.report.ok(), "{test} {cells:?}: {:?}", out.report.status);
    let key = if test == "photo_cantilever" { "delta_y_end" } else { "delta_x_end" };
    out.scalars[key]
}

/// Under the patch load δ itself converges with the mesh; under the point load it does not.
/// The 30 × 10 mm fully cured cantilever at 0.02 N (δ/L = 1e-4: linear range), Q9 15 × 5,
/// 30 × 10, 60 × 20: the patch (2 mm of the end face at the top corner, δ = mean over it)
/// gives successive differences that shrink by 2.99 (measured; observed order 1.6, 1.5 on
/// the next pair, docs/fidelity.md), asserted within [2, 4], i.e. an order between 1 — the
/// compliance error of the clamped corners' singularity is O(h^2λ), λ > 1/2 — and 2. The
/// point load's differences do not shrink (ratio 1.07: δ grows like log(1/h), by about
/// the same amount per halving), asserted within [0.8, 1.3]: below, the point-load δ
/// would be diverging faster than the singularity allows, or not growing at all. The Richardson limit of the patch series is checked against Timoshenko
/// (κ = 5/6) as a consistency check only (L/h = 3 is not slender, the clamped root adds
/// compliance): measured +0.7 %, within 2 %.
#[test]
fn patch_load_deflection_converges_with_the_mesh() {
    let meshes = [(15, 5), (30, 10), (60, 20)];
    let patch: Vec<f64> = meshes
        .iter()
        .map(|&m| patch_delta("photo_cantilever", m, &[("load.force", "\"0.02 N\""), ("load.kind", "\"patch\"")]))
        .collect();
    let point: Vec<f64> = meshes
        .iter()
        .map(|&m| patch_delta("photo_cantilever", m, &[("load.force", "\"0.02 N\""), ("load.kind", "\"point\"")]))
        .collect();
    let ratio = |d: &[f64]| (d[1] - d[0]) / (d[2] - d[1]);
    println!("patch δ {patch:?}, ratio {:.3}; point δ {point:?}, ratio {:.3}", ratio(&patch), ratio(&point));
    assert!(patch[1] > patch[0] && patch[2] > patch[1], "patch δ not monotone: {patch:?}");
    assert!((2.0..4.0).contains(&ratio(&patch)), "patch: differences shrink by {}", ratio(&patch));
    assert!(point[1] > point[0] && point[2] > point[1], "point δ not monotone: {point:?}");
    assert!((0.8..1.3).contains(&ratio(&point)), "point: differences shrink by {}", ratio(&point));
    let order = ratio(&patch).log2();
    let limit = patch[2] + (patch[2] - patch[1]) / (2f64.powf(order) - 1.0);
    let (g, l, t, h, f): (f64, f64, f64, f64, f64) = (G_BAR, 0.03, 1e-3, 0.01, 0.02);
    let timo = f * l.powi(3) / (3.0 * 3.0 * g * t * h.powi(3) / 12.0) + f * l / (5.0 / 6.0 * g * t * h);
    println!("Richardson limit {limit:.6e} (order {order:.2}), Timoshenko {timo:.6e}, ratio {:.4}", limit / timo);
    assert!((limit / timo - 1.0).abs() < 0.02, "limit {limit} vs Timoshenko {timo}");
}

/// A slender fully cured cantilever (30 × 1 mm) loaded by a uniform shear traction over
/// its whole end face (patch width = h: δ is the mean end deflection) equals Timoshenko's
/// beam, δ = F L³/(3 E I) + F L/(κ G A), E = 3G, κ = 5/6, at δ/L = 1e-3. Expected
/// deviations: the fully clamped root (stiffer, ~0.2 %) and the end-load distribution
/// (uniform rather than parabolic shear, ≤ 0.1 % at L/h = 30); measured −0.23 % (both
/// widths), tolerance 0.5 %. A 0.5 mm patch at the top corner gives the same within 0.5 %
/// too: on a slender part the end section moves as a whole.
#[test]
fn slender_patch_loaded_cantilever_matches_timoshenko() {
    let (g, l, t, h, f): (f64, f64, f64, f64, f64) = (G_BAR, 0.03, 1e-3, 1e-3, 2e-4);
    let timo = f * l.powi(3) / (3.0 * 3.0 * g * t * h.powi(3) / 12.0) + f * l / (5.0 / 6.0 * g * t * h);
    for width in ["\"1 mm\"", "\"0.5 mm\""] {
        let fe = patch_delta(
            "photo_cantilever",
            (60, 2),
            &[
                ("geometry.height", "\"1 mm\""),
                ("load.force", "\"2e-4 N\""),
                ("load.kind", "\"patch\""),
                ("load.patch_width", width),
            ],
        );
        println!("slender cantilever, patch {width}: FE {fe:.6e}, Timoshenko {timo:.6e}, ratio {:.5}", fe / timo);
        assert!((fe / timo - 1.0).abs() < 5e-3, "patch {width}: FE {fe} vs Timoshenko {timo}");
    }
}

/// On a tied right edge (`tie_x`: one shared u_x) the mean over any patch is that u_x, and
/// the resultant is the same force, so the homogeneous uniaxial test gives the same δX
/// under the patch as under the point load (to the Newton tolerance); with the rotating
/// bar the tension patch converges too (differences shrink by more than 2).
#[test]
fn tension_patch_load_is_consistent_and_converges() {
    let uni = [("bar.kind", "\"tie_x\""), ("support.left", "\"roller\""), ("load.force", "\"500 N\"")];
    let point = patch_delta("photo_tension", (8, 4), &uni);
    let mut o = uni.to_vec();
    o.push(("load.kind", "\"patch\""));
    let patch = patch_delta("photo_tension", (8, 4), &o);
    assert!((patch - point).abs() < 1e-8 * point, "tie_x: patch {patch} vs point {point}");
    let d: Vec<f64> = [(15, 5), (30, 10), (60, 20)]
        .iter()
        .map(|&m| patch_delta("photo_tension", m, &[("load.force", "\"5 N\""), ("load.kind", "\"patch\"")]))
        .collect();
    let ratio = (d[1] - d[0]) / (d[2] - d[1]);
    println!("tension patch δX {d:?}, ratio {ratio:.3}");
    assert!(ratio > 2.0, "tension patch: differences shrink by {ratio}");
}

/// The cured part: F–δ is monotone, never stiffer than the fully cured part, and the
/// thesis' ordering holds: slower scan and higher intensity give a stiffer part
/// (A1 stiffest, A4 softest).
#[test]
fn cured_cantilever_is_monotone_and_ordered_by_the_process() {
    let setups = [("0.2 mm/s", "450 W/m2"), ("1 mm/s", "450 W/m2"), ("0.2 mm/s", "100 W/m2"), ("1 mm/s", "100 W/m2")];
    let mut ends = Vec::new();
    for (v, i) in setups {
        let (vs, is) = (format!("\"{v}\""), format!("\"{i}\""));
        let out = run(
            "photo_cantilever",
            &[("laser.speed", &vs), ("laser.intensity", &is), ("output.points", "10"), ("output.fields", "false")],
        );
        assert!(out.report.ok(), "{v}, {i}: {:?}", out.report.status);
        let (f, d, dfc) = (
            column(&out, "load_deflection", "F"),
            column(&out, "load_deflection", "delta_y"),
            column(&out, "load_deflection", "delta_y_fc"),
        );
        assert_eq!(f.len(), 11);
        assert!((f[10] - 20.0).abs() < 1e-12);
        for k in 1..f.len() {
            assert!(d[k] > d[k - 1] && dfc[k] > dfc[k - 1], "{v}, {i}: not monotone at F = {}", f[k]);
            assert!(d[k] >= dfc[k], "{v}, {i}: stiffer than fully cured at F = {}", f[k]);
        }
        assert_eq!(out.scalars["uncured_path"], 0.0, "{v}, {i}: the cured top carries the load");
        ends.push(out.scalars["delta_y_end"]);
    }
    println!("δY(20 N), A1..A4: {ends:?}");
    // A1 < A3 (intensity at 0.2 mm/s), A1 < A2 and A3 < A4 (speed), A4 softest.
    assert!(ends[0] < ends[2] && ends[0] < ends[1] && ends[2] < ends[3] && ends[1] < ends[3], "{ends:?}");
}

/// Loading through uncured material is flagged: the force at the bottom-right corner of a
/// part with an uncured bottom zone (setup A4) enters ersatz cells only, while at the top
/// corner the load path is cured. The flag comes from the cure field, not the solve.
#[test]
fn uncured_load_path_is_flagged() {
    let a4 = [("laser.speed", "\"1 mm/s\""), ("laser.intensity", "\"100 W/m2\""), ("output.points", "2")];
    let mut over = a4.to_vec();
    over.push(("output.fields", "false"));
    let top = run("photo_cantilever", &over);
    assert_eq!((top.scalars["uncured_path"], top.scalars["load_point_uncured"]), (0.0, 0.0));
    assert!(top.scalars["uncured_fraction"] > 0.1, "A4 leaves an uncured bottom zone");
    over.extend([("load.y", "\"-10 mm\""), ("load.force", "\"1e-6 N\"")]);
    let bottom = run("photo_cantilever", &over);
    assert_eq!((bottom.scalars["uncured_path"], bottom.scalars["load_point_uncured"]), (1.0, 1.0));
    assert!(bottom.plots[0].title.contains("FLAGGED"), "{}", bottom.plots[0].title);

    // A synthetic field: a column of uncured cells cuts every path; one cured cell in it
    // restores a path.
    let sc = scene("photo_tension");
    let part = Part::from_params(&params(sc.as_ref(), &[]), LoadCase::Tension).unwrap();
    let mesh = part.mesh();
    let values = part.values(&mesh).unwrap();
    let (nx, ny, nq) = (part.cells.0, part.cells.1, values.n_qp);
    let mut uncured = vec![false; nx * ny * nq];
    assert_eq!(part.load_path(&values, &uncured), (true, false));
    for cy in 0..ny {
        let e = cy * nx + 7;
        uncured[e * nq..(e + 1) * nq].iter_mut().for_each(|u| *u = true);
    }
    assert_eq!(part.load_path(&values, &uncured), (false, false));
    let e = 2 * nx + 7;
    uncured[e * nq..(e + 1) * nq].iter_mut().for_each(|u| *u = false);
    assert_eq!(part.load_path(&values, &uncured), (true, false));
}

/// A centred tensile load bends a graded part: the fully cured part stays symmetric (no
/// rotation of the bar, no vertical motion of the mid-height point), the graded one
/// (better cured at the top) rotates counter-clockwise, its softer bottom stretching more.
/// The ties cannot rotate by construction.
#[test]
fn centred_tension_bends_the_graded_part() {
    let out = run("photo_tension", &[("laser.speed", "\"0.2 mm/s\""), ("laser.intensity", "\"450 W/m2\"")]);
    assert!(out.report.ok(), "{:?}", out.report.status);
    assert!(out.scalars["rotation_fc_end_deg"].abs() < 1e-6, "{}", out.scalars["rotation_fc_end_deg"]);
    assert!(out.scalars["rotation_end_deg"] > 1.0, "{}", out.scalars["rotation_end_deg"]);
    assert!(out.scalars["delta_y_end"] > 0.0);
    assert!(out.scalars["delta_ratio_end"] > 1.0);
    let f = column(&out, "load_displacement", "F");
    let d = column(&out, "load_displacement", "delta_x");
    assert!(f.windows(2).zip(d.windows(2)).all(|(f, d)| f[1] > f[0] && d[1] > d[0]), "F–δX not monotone");
    let tie = run("photo_tension", &[("bar.kind", "\"tie_xy\""), ("output.points", "2"), ("output.fields", "false")]);
    assert!(tie.report.ok(), "{:?}", tie.report.status);
    assert!(tie.scalars["rotation_end_deg"].abs() < 1e-9);
}

/// A load no admissible state can carry is a failed status with a reason, never a panic
/// or NaN: the 8-chain law with N = 1.5 is cut off at λch/√N = 0.99, where the nominal
/// stress is at most ~2e10 Pa, far below the 9e10 Pa that 9e5 N on 10 mm² demands.
#[test]
fn an_impossible_load_is_a_status() {
    let out = run(
        "photo_tension",
        &[
            ("cure.source", "\"uniform\""),
            ("material.network", "\"eight_chain\""),
            ("material.n", "1.5"),
            ("load.force", "\"9e5 N\""),
            ("output.points", "4"),
        ],
    );
    match &out.report.status {
        Status::Failed(class, reason) => {
            assert!(reason.contains("failed after cut-back") && reason.contains("chain locking"), "{reason}");
            // The class follows the failure that ended the cut-backs, not the reason's text.
            assert_eq!(*class, morphgen::fe::stepping::ReasonClass::ChainLocking, "{reason}");
        }
        Status::Ok => panic!("an impossible load converged"),
    }
    assert!(out.scalars["F_end"] < 9e5);
    for (k, v) in &out.scalars {
        assert!(v.is_finite(), "scalar {k} = {v}");
    }
    for c in &out.curves {
        assert!(c.rows.iter().flatten().all(|v| v.is_finite()), "curve {}", c.name);
    }
}

/// Inputs that cannot be simulated are rejected before any solve, naming key, value and
/// the allowed range.
#[test]
fn bad_inputs_are_rejected_with_key_value_and_range() {
    let sc = scene("photo_cantilever");
    let specs = sc.specs();
    let mut p = morphgen::params::Params::defaults(&specs);
    for (key, v, range) in [
        ("load.force", toml::Value::String("0 N".into()), "(0, 1000000) N"),
        ("load.force", toml::Value::String("-20 N".into()), "(0, 1000000) N"),
        ("laser.speed", toml::Value::String("0 mm/s".into()), "(0, 1) m/s"),
        ("laser.intensity", toml::Value::String("-1 W/m2".into()), "(0, 1000000) W/m2"),
        ("load.y", toml::Value::String("5 mm".into()), "[-10, 0] m"),
    ] {
        let shown = v.to_string();
        let e = p.set(&specs, key, v).unwrap_err();
        assert!(e.contains(key) && e.contains(&shown) && e.contains(range), "{e}");
    }
    let e =
        p.set(&specs, "compare.speeds", toml::Value::Array(vec![toml::Value::String("0 mm/s".into())])).unwrap_err();
    assert!(e.contains("compare.speeds") && e.contains("(0, 1) m/s"), "{e}");
    for (over, key, range) in [
        (vec![("load.x", "\"40 mm\"")], "load.x", "(0, 0.03] m"),
        (vec![("load.x", "\"0 mm\"")], "load.x", "(0, 0.03] m"),
        (vec![("geometry.height", "\"5 mm\""), ("load.y", "\"-8 mm\"")], "load.y", "[-0.005, 0] m"),
        (vec![("load.kind", "\"patch\""), ("load.patch_width", "\"12 mm\"")], "load.patch_width", "(0, 0.01] m"),
        (
            vec![("load.kind", "\"patch\""), ("load.x", "\"15 mm\""), ("load.y", "\"-5 mm\"")],
            "load.kind",
            "on the boundary",
        ),
        (
            vec![("load.kind", "\"patch\""), ("load.x", "\"1 mm\""), ("load.patch_width", "\"3 mm\"")],
            "load.patch_width",
            "(0, 0.002) m",
        ),
        (
            vec![
                ("compare.speeds", "[\"1 mm/s\", \"2 mm/s\"]"),
                ("compare.intensities", "[\"1 W/m2\", \"2 W/m2\", \"3 W/m2\"]"),
            ],
            "compare.speeds",
            "equal lengths",
        ),
    ] {
        let e = match sc.run(&params(sc.as_ref(), &over)) {
            Err(e) => e,
            Ok(_) => panic!("{over:?} accepted"),
        };
        assert!(e.contains(key) && e.contains(range), "{e}");
    }
    let op = scene("photo_optimize");
    let e = match op.run(&params(op.as_ref(), &[("design.v_min", "\"2 mm/s\"")])) {
        Err(e) => e,
        Ok(_) => panic!("v_min > v_max accepted"),
    };
    assert!(e.contains("design.v_min") && e.contains("0.002"), "{e}");
}

/// The optimization on a coarse part: Γ′ is the closed form (I/v)/(I_max/v_min), δ′ lies
/// in [0, 1], every search decreases h monotonically and ends inside the box below its
/// start, and a heavier energy weight moves the optimum to less energy (for exact
/// minimisers Γ′(ξ_a) is non-increasing in a: h_a(ξ_a) ≤ h_a(ξ_b) and h_b(ξ_b) ≤ h_b(ξ_a)
/// add up to (a − b)(Γ′(ξ_a) − Γ′(ξ_b)) ≤ 0).
#[test]
fn optimization_decreases_h_and_trades_energy_for_stiffness() {
    let out = run(
        "photo_optimize",
        &[
            ("mesh.cells_x", "4"),
            ("mesh.cells_y", "2"),
            ("map.points", "3"),
            ("optimize.weights", "[0.2, 10.0]"),
            ("optimize.max_iterations", "8"),
            ("output.fields", "false"),
        ],
    );
    assert!(out.report.ok(), "{:?}", out.report.status);
    let (v_min, v_max, i_min, i_max) = (3.75e-5, 1e-3, 1.0, 450.0);
    let (v, im, gp, dp) = (
        column(&out, "map", "v"),
        column(&out, "map", "I_m"),
        column(&out, "map", "Gamma_prime"),
        column(&out, "map", "delta_prime"),
    );
    assert_eq!(v.len(), 9);
    for k in 0..v.len() {
        let exact = (im[k] / v[k]) / (i_max / v_min);
        assert!((gp[k] - exact).abs() < 1e-12, "Γ′ {} vs {exact}", gp[k]);
        assert!((0.0..=1.0).contains(&dp[k]), "δ′ = {}", dp[k]);
    }
    assert!((v[0] - v_min).abs() < 1e-15 && (v[8] - v_max).abs() < 1e-15 && (im[8] - i_max).abs() < 1e-9);
    assert!((im[0] - i_min).abs() < 1e-12);
    let (w, hs) = (column(&out, "path", "weight"), column(&out, "path", "h"));
    for k in 1..w.len() {
        if w[k] == w[k - 1] {
            assert!(hs[k] <= hs[k - 1], "h increased along the path of a = {}", w[k]);
        }
    }
    let (opt_h, opt_g) = (column(&out, "optima", "h"), column(&out, "optima", "Gamma_prime"));
    let starts: Vec<f64> = (0..w.len()).filter(|&k| k == 0 || w[k] != w[k - 1]).map(|k| hs[k]).collect();
    for (h, h0) in opt_h.iter().zip(&starts) {
        assert!(h < h0, "optimum {h} not below the start {h0}");
    }
    for c in ["v_prime", "I_prime"] {
        assert!(column(&out, "optima", c).iter().all(|x| (0.0..=1.0).contains(x)));
    }
    println!("optima: Γ′ = {opt_g:?}, h = {opt_h:?}");
    assert!(opt_g[1] <= opt_g[0], "a = 10 spends more energy ({}) than a = 0.2 ({})", opt_g[1], opt_g[0]);
}

/// The shipped configs of these scenes parse.
#[test]
fn shipped_photo_mechanics_configs_parse() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/configs");
    let mut n = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let stem = path.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
        if path.extension().is_some_and(|e| e == "toml")
            && ["photo_cantilever", "photo_tension", "photo_optimize"].iter().any(|p| stem.starts_with(p))
        {
            let text = std::fs::read_to_string(&path).unwrap();
            scene::parse_config(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            n += 1;
        }
    }
    assert!(n >= 4, "expected the cantilever, sensitivity, tension and optimization configs, found {n}");
}
