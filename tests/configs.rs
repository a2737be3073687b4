//! The shipped configs are examples, and every example is a test: each file in configs/
//! runs (its first sample, for a campaign) at the draft preset and its headline output is
//! pinned against an independent value — a closed form where one exists, otherwise a
//! run of the same input at the reference preset (finest mesh and steps), recorded below
//! with the date it was measured — within the measured draft error plus a quarter (the
//! runs are deterministic: the draft error is one number, not a spread, and the quarter
//! leaves room for a better discretisation only). Where the draft error is large (a coarse
//! draft preset) that check alone would let a change of several percent through, so each
//! reference-run pin also records the draft value itself: a regression value only, no
//! independent reference, held to 1e-6 relative. Every scene's declared dataset outputs
//! (`Scene::outputs`) are checked against what its run produces.

use morphgen::scene::{self, Headline, Scene, SceneOutput};
use morphgen::studies::fidelity;
use std::collections::BTreeSet;
use std::path::Path;

/// Where a pinned value comes from.
enum Reference {
    /// A closed form evaluated in this file.
    Exact(fn() -> f64),
    /// The value of a reference-preset run (`morphgen fidelity FILE --samples 1`,
    /// 2026-12-15).
    ReferenceRun(f64),
}

struct Pin {
    file: &'static str,
    output: &'static str,
    reference: Reference,
    /// Allowed |draft − reference| / max(|reference|, floor).
    rel_tol: f64,
    floor: f64,
    /// The draft run's value (measured 2026-12-19), a regression value held to
    /// `DRAFT_REL_TOL`; None where the reference is a closed form held tighter.
    draft: Option<f64>,
}

/// Allowed |draft − recorded draft| / |recorded draft|: the runs are deterministic, so
/// this only leaves room for round-off of a reordered sum.
const DRAFT_REL_TOL: f64 = 1e-6;

/// λ∥ of a free strip from the order law alone: s(T) = Q0 / (1 + exp((T − T_NI)/c)),
/// λ∥ = [(1 + 2 s)(1 − s_ref) / ((1 + 2 s_ref)(1 − s))]^(1/3), stress-free at T_ref.
fn free_lambda(q0: f64, t_ni: f64, c: f64, t_ref: f64, t: f64, phi: f64) -> f64 {
    let s = |t: f64| q0 / (1.0 + ((t - t_ni) / c).exp());
    let (s0, s1) = (s(t_ref), s(t_ref) + phi * (s(t) - s(t_ref)));
    ((1.0 + 2.0 * s1) * (1.0 - s0) / ((1.0 + 2.0 * s0) * (1.0 - s1))).cbrt()
}

/// configs/lce_strip.toml: director y, cooled 120 → 25 °C, Q0 0.46, T_NI 86 °C, c 10 K.
fn strip_lambda() -> f64 {
    free_lambda(0.46, 86.0, 10.0, 120.0, 25.0, 1.0)
}

/// configs/lce_strip_crosslink.toml: G = 2.8333 MPa above Ḡ = 1 MPa, below G_t = 5 MPa:
/// φ = 1 − ((G − Ḡ)/(G_t − Ḡ))^α_II (docs/model.md §3.4), α_II = 0.65; contraction 1 − λ∥
/// at 150 °C with Q_eff = s_ref + φ (s(T) − s_ref).
fn crosslink_contraction() -> f64 {
    let (g, g_opt, g_t, a2): (f64, f64, f64, f64) = (2.8333e6, 1e6, 5e6, 0.65);
    let phi = 1.0 - ((g - g_opt) / (g_t - g_opt)).powf(a2);
    1.0 - free_lambda(0.5, 65.0, 8.0, 25.0, 150.0, phi)
}

fn pins() -> Vec<Pin> {
    use Reference::*;
    let pin = |file, output, reference, rel_tol, draft| Pin { file, output, reference, rel_tol, floor: 0.0, draft };
    vec![
        pin("lce_strip.toml", "lambda_par_end", Exact(strip_lambda), 1e-12, None),
        pin("lce_strip_crosslink.toml", "contraction_end", Exact(crosslink_contraction), 1e-9, None),
        pin(
            "inverse_hinge.toml",
            "rotation_end_deg",
            ReferenceRun(112.3306293208675),
            6.1e-3,
            Some(1.117841848087394e2),
        ),
        pin(
            "inverse_hinge_quick.toml",
            "rotation_end_deg",
            ReferenceRun(112.3306293208675),
            6.1e-3,
            Some(1.117841848087394e2),
        ),
        pin(
            "quickstart.toml",
            "rotation_end_deg",
            ReferenceRun(184.55850939968872),
            3.4e-2,
            Some(1.7961290527152215e2),
        ),
        pin("lce_hinge.toml", "rotation_end_deg", ReferenceRun(107.4219192218515), 5.5e-3, Some(1.0695383550100205e2)),
        pin("lce_beam.toml", "corner_y_end", ReferenceRun(-0.00512368588036263), 2.5e-2, Some(-5.023572844717413e-3)),
        pin(
            "lce_crosslink_beam.toml",
            "corner_y_end",
            ReferenceRun(0.0036353286376776396),
            2.4e-3,
            Some(3.6286059557440868e-3),
        ),
        pin(
            "lce_voxel_beam.toml",
            "tip_y_end",
            ReferenceRun(0.0013349362668175506),
            6.2e-3,
            Some(1.3415163311235312e-3),
        ),
        // One Q9 cell per voxel, 10 K steps.
        pin("voxel_beam.toml", "tip_y_end", ReferenceRun(0.0011111152039407438), 8.7e-2, Some(1.188322852756692e-3)),
        // 8 × 2 voxels curled into a hook at the campaign's own draft preset: the CI design
        // space of the voxel inverse design.
        pin(
            "voxel_inverse_quick.toml",
            "tip_y_end",
            ReferenceRun(-0.0023474340197883097),
            2.2e-1,
            Some(-2.761623569672555e-3),
        ),
        // tip_x_end: at one Q9 cell per voxel and 10 K steps the LTNI transition flips the
        // sign of tip_y_end; the campaign runs standard.
        pin(
            "voxel_beam_inks.toml",
            "tip_x_end",
            ReferenceRun(0.005294566723080363),
            1.2e-1,
            Some(5.794522555905924e-3),
        ),
        pin("photo_point.toml", "rho_I50_end", ReferenceRun(0.8334568752706906), 7.8e-6, Some(8.334517250175244e-1)),
        pin("photo_cure.toml", "mean_c_a_ratio", ReferenceRun(0.2662695297384721), 2.5e-4, Some(2.663210740225955e-1)),
        pin(
            "photo_multilayer.toml",
            "mean_c_a_ratio",
            ReferenceRun(0.831292493479593),
            1.2e-5,
            Some(8.312845593079781e-1),
        ),
        pin(
            "photo_cantilever.toml",
            "delta_ratio_end",
            ReferenceRun(1.2239591197467088),
            9e-3,
            Some(1.2327581535938281e0),
        ),
        // Uncured material removed from the body: the draft cells are 3.3 mm high, so the
        // removed zone's boundary is a coarse staircase (with the ersatz bulk the draft
        // error was 6.1e-03).
        pin(
            "photo_cantilever_sensitivity.toml",
            "delta_ratio_end",
            ReferenceRun(5.313881703001199),
            4.2e-2,
            Some(5.490337e0),
        ),
        pin(
            "photo_tension.toml",
            "delta_ratio_end",
            ReferenceRun(1.3057296028986072),
            4.8e-3,
            Some(1.300775077062169e0),
        ),
        // 3 layers on 8 × 3 and 60 × 20: rows shared out.
        pin(
            "photo_program_cantilever.toml",
            "delta_ratio_end",
            ReferenceRun(1.015482469072143),
            8.1e-4,
            Some(1.0148312882845605e0),
        ),
        pin(
            "photo_program_tension.toml",
            "delta_ratio_end",
            ReferenceRun(1.045283884676254),
            4.8e-4,
            Some(1.0448863493992613e0),
        ),
        // A low-dose first sample, 15 × 5 against 60 × 20 (reference and draft re-run
        // 2026-12-19 with uncured material removed from the body).
        pin(
            "photo_energy_tension.toml",
            "delta_ratio_end",
            ReferenceRun(2.8167383115393227),
            6.4e-2,
            Some(2.6730467613936293e0),
        ),
        pin("photo_optimize.toml", "h_opt", ReferenceRun(0.0832021402891196), 1.8e-2, Some(8.202685149552086e-2)),
        pin(
            "bench/crosslink_beam_uniform.toml",
            "corner_y_end",
            ReferenceRun(0.003644082888026419),
            2.3e-3,
            Some(3.6375056392135828e-3),
        ),
        pin(
            "bench/photo_point_matched.toml",
            "rho_I50_O2_end",
            ReferenceRun(0.831961159540243),
            7.9e-6,
            Some(8.319559619325818e-1),
        ),
        pin(
            "fidelity/lce_beam.toml",
            "corner_y_end",
            ReferenceRun(-0.005045948192128236),
            2.6e-2,
            Some(-4.943008423838365e-3),
        ),
        // One Q9 cell per voxel.
        pin(
            "fidelity/lce_voxel_beam.toml",
            "tip_y_end",
            ReferenceRun(-0.001943693727605243),
            6.4e-2,
            Some(-1.8455795800624002e-3),
        ),
        pin(
            "fidelity/lce_crosslink_beam.toml",
            "corner_y_end",
            ReferenceRun(0.00190174390636773),
            1.5e-3,
            Some(1.9039697900978642e-3),
        ),
        pin(
            "fidelity/photo_cure.toml",
            "mean_c_a_ratio",
            ReferenceRun(0.19463120242886237),
            3.3e-3,
            Some(1.951422629390075e-1),
        ),
        // Reference and draft re-run 2026-12-19 with uncured material removed from the body.
        pin(
            "fidelity/photo_cantilever.toml",
            "delta_ratio_end",
            ReferenceRun(3.188093328469564),
            7e-3,
            Some(3.2058101619974257e0),
        ),
        pin(
            "fidelity/photo_tension.toml",
            "delta_ratio_end",
            ReferenceRun(5.887884329799304),
            5.2e-2,
            Some(5.646688055693292e0),
        ),
    ]
}

fn first_sample(file: &str) -> (Box<dyn Scene>, morphgen::params::Params) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs").join(file);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let (sc, samples) = fidelity::samples_from(&text, 1).unwrap_or_else(|e| panic!("{file}: {e}"));
    let draft = &fidelity::variants(&[])[0];
    assert_eq!(draft.label, "draft");
    let p = fidelity::params_at(sc.as_ref(), &samples[0], draft).unwrap_or_else(|e| panic!("{file}: {e}"));
    (sc, p)
}

/// Every declared scalar and curve column is produced; a failed run is not accepted here.
fn check_declared_outputs(file: &str, sc: &dyn Scene, out: &SceneOutput) {
    let decl = sc.outputs();
    for s in &decl.scalars {
        assert!(out.scalars.contains_key(*s), "{file}: {} declares scalar {s}, the run has none", sc.name());
    }
    for (name, cols) in &decl.curves {
        let c = out.curves.iter().find(|c| c.name == *name);
        let c = c.unwrap_or_else(|| panic!("{file}: {} declares curve {name}, the run has none", sc.name()));
        for col in cols {
            assert!(c.columns.iter().any(|x| x == col), "{file}: curve {name} lacks declared column {col}");
        }
        assert!(!c.rows.is_empty(), "{file}: curve {name} is empty");
    }
    for a in sc.arrays() {
        let got = out.arrays.iter().find(|x| x.name == a.name);
        let got = got.unwrap_or_else(|| panic!("{file}: {} declares array {}, the run has none", sc.name(), a.name));
        assert_eq!(got.values.len(), got.shape.iter().product::<usize>(), "{file}: array {}", a.name);
    }
}

#[test]
fn every_shipped_config_meets_its_pinned_headline() {
    let mut failures = Vec::new();
    for pin in pins() {
        let (sc, p) = first_sample(pin.file);
        let out = sc.run(&p).unwrap_or_else(|e| panic!("{}: {e}", pin.file));
        assert!(out.report.ok(), "{}: {:?}", pin.file, out.report.status);
        check_declared_outputs(pin.file, sc.as_ref(), &out);
        let got = out.scalars.get(pin.output).copied().unwrap_or(f64::NAN);
        let want = match pin.reference {
            Reference::Exact(f) => f(),
            Reference::ReferenceRun(v) => v,
        };
        let err = (got - want).abs() / want.abs().max(pin.floor);
        println!("{:<40} {:<18} {got:<24e} {want:<24e} {err:.2e} (tol {:.1e})", pin.file, pin.output, pin.rel_tol);
        if err.is_nan() || err > pin.rel_tol {
            failures.push(format!(
                "{} {}: {got} vs {want} (rel. error {err:.2e} > {:.1e})",
                pin.file, pin.output, pin.rel_tol
            ));
        }
        if let Some(d) = pin.draft {
            let drift = (got - d).abs() / d.abs();
            if drift.is_nan() || drift > DRAFT_REL_TOL {
                failures.push(format!(
                    "{} {}: {got:e} vs the recorded draft run {d:e} (rel. change {drift:.2e} > {DRAFT_REL_TOL:.0e})",
                    pin.file, pin.output
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Every config file has a pin, and every scene is covered by one (so its outputs are
/// checked against its declaration).
#[test]
fn every_config_file_and_scene_is_pinned() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
    let mut files = BTreeSet::new();
    for dir in [root.clone(), root.join("bench"), root.join("fidelity")] {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "toml") {
                files.insert(p.strip_prefix(&root).unwrap().to_string_lossy().to_string());
            }
        }
    }
    let pinned: BTreeSet<String> = pins().iter().map(|p| p.file.to_string()).collect();
    let missing: Vec<&String> = files.difference(&pinned).collect();
    assert!(missing.is_empty(), "configs without a pinned headline: {missing:?}");
    let scenes: BTreeSet<&str> = pins().iter().map(|p| first_sample(p.file).0.name()).collect();
    for sc in scene::registry() {
        assert!(scenes.contains(sc.name()), "no config exercises scene {}", sc.name());
        if let Headline::Scalar(h) = sc.headline() {
            assert!(
                sc.outputs().scalars.contains(&h) || sc.outputs().scalars.is_empty(),
                "{}: headline {h}",
                sc.name()
            );
        }
    }
}
