//! Mechanics of photopolymerized parts (thesis sect. 5.2.3 and 5.5.2, docs/model.md §4.3, §5):
//! the w × h part is cured by the process model of `photo_cure` (ρ, G(X) and the uncured
//! flag at every quadrature point), then loaded as
//!
//! - `photo_cantilever`: clamped at x = 0, a vertical (downward) force at the top-right
//!   corner up to 20 N; F–δ_Y at the load point;
//! - `photo_tension`: a rigid bar on the right edge, a horizontal force up to 500 N on the
//!   bar at mid-height; F–δ_X at (w, −h/2) and the bending that the graded stiffness
//!   causes (vertical displacement and rotation of the bar).
//!
//! The force is the thesis' point force on the nearest node (`load.kind = "point"`,
//! default: δ there is log-singular in 2D) or a uniform traction over a face segment of
//! `load.patch_width` (`"patch"`: δ is the mean over it and converges), see
//! [`crate::scene::photo::part::LoadKind`].
//!
//! Coordinates follow the thesis' vat: x ∈ [0, w] along the scan, y ∈ [−h, 0] with the
//! irradiated surface at y = 0, so (w, −h/2) is mid-height on the right edge.
//!
//! **Rigid bar.** The thesis introduces the bar "to distribute the point load over the
//! entire height" and then reports a bending response of the graded part. A bar whose
//! nodes only share a translation (a tie) cannot rotate: the unknown end moment would be
//! supplied by the constraint and the bending suppressed. The bar meant is a rigid body
//! that translates and rotates, loaded at mid-height: the resultant then passes through
//! mid-height while the stiffness centroid of the graded section lies nearer the better
//! cured top, and the eccentricity bends the part. It is modelled as one column of very
//! stiff neo-Hookean cells (`bar.g_ratio` × Ḡ, default 1e3, assumed) attached to the
//! right edge; the ties are kept as options (`bar.kind = "tie_x" | "tie_xy"`): `tie_x`
//! with a roller at x = 0 is the homogeneous uniaxial test of the verification suite.
//!
//! **Uncured material** (ρ ≤ ρ_gel) is a liquid and not part of the loaded body
//! (`cure.uncured = "removed"`, [`crate::scene::photo::part::Uncured`]); under
//! `"ersatz"` it carries G_min = `cure.g_min_ratio` Ḡ (default 1e-4 here, not
//! docs/model.md's 1e-6: see [`ProcessParams::mechanics_specs`]).
//! The sample is flagged (`uncured_path` = 1) when no edge-connected chain of cured cells
//! joins the loaded cells to the clamped edge, i.e. when the load can only be carried
//! through uncured material, and `load_point_uncured` = 1 when the force is applied to
//! uncured cells only. A flagged run says so in its plot title as well.
//!
//! **Laws** (`material.network`), each mapped from the local G(X) = c_a k_B T:
//! Gaussian network = incompressible neo-Hookean, W = G/2 (I1 − 3) (default);
//! 8-chain Arruda–Boyce with prefactor G (same chain density, N Kuhn segments per chain:
//! N → ∞ recovers the Gaussian network, the small-strain modulus is G (1 + 3/(5N) + …));
//! Mooney–Rivlin with C2/C1 = `material.c2_c1` and 2(C1 + C2) = G (no chain-density
//! meaning, so the small-strain modulus is matched).
//!
//! Every run also loads the fully cured part (G = Ḡ everywhere) at the same load levels:
//! it is the thesis' reference δ̄* (Figs. 5.13, 5.15) and the target of the optimization.

use crate::fe::element::ElementValues;
use crate::fe::mesh::Mesh;
use crate::fe::solid::Solid;
use crate::fe::stepping::{ReasonClass, SolveReport, Status};
use crate::params::{Params, Spec, Unit, Value};
use crate::process::vat::ProcessParams;
use crate::process::vat::{cure_part, gel_depth};
use crate::scene::photo::cure::layer_specs;
use crate::scene::photo::cure::qp_column;
use crate::scene::photo::params::mech_preset;
use crate::scene::photo::part::Part;
use crate::scene::photo::part::{
    LoadCase, LoadKind, LoadPoint, Loaded, PartField, Source, Uncured, field_of, positive_list, process_at,
    relaxation_ratio, source_from, uniform_field,
};
use crate::scene::photo::point::report_from;
use crate::scene::{ArrayDecl, ArrayOut, Curve, OutputDecl, PlotSpec, Quantity, Scene, SceneOutput, Snapshot};
use std::collections::BTreeMap;

fn output_specs() -> Vec<Spec> {
    vec![
        Spec::integer("output.points", 20, 1, 10_000, "load levels on the F–δ curve (equally spaced in F)"),
        Spec::flag("output.fields", true, "write VTU states and pictures of the loaded part and its reference"),
        positive_list(
            "compare.speeds",
            Unit::Speed,
            1.0,
            "extra setups: scan speeds v (paired with compare.intensities)",
        ),
        positive_list(
            "compare.intensities",
            Unit::Intensity,
            1e6,
            "extra setups: peak intensities I_m (a list of one value is reused for every speed)",
        ),
    ]
}

/// Summary of one cured-and-loaded setup.
struct Setup {
    label: String,
    speed: f64,
    intensity: f64,
    field: Option<PartField>,
    loaded: Option<Loaded>,
    gamma: f64,
    failure: Option<String>,
}

/// The displacement a test reports: deflection −u_y (cantilever), extension u_x (tension).
fn delta(test: LoadCase, lp: &LoadPoint) -> f64 {
    match test {
        LoadCase::Cantilever => -lp.u[1],
        LoadCase::Tension => lp.u[0],
    }
}

pub struct PhotoCantilever;
pub struct PhotoTension;

fn specs_for(test: LoadCase) -> Vec<Spec> {
    let mut s = Part::specs(test);
    s.extend(output_specs());
    s.extend(ProcessParams::mechanics_specs());
    s.extend(layer_specs(true));
    s
}

/// The dataset view of the F–δ curve: δ at the fixed force grid F_k = k F/n.
fn array_decl(test: LoadCase) -> ArrayDecl {
    let (name, doc) = match test {
        LoadCase::Cantilever => (
            "deflection",
            "deflection δY of the load (the mean over the patch under load.kind = \"patch\", which converges with the mesh) at each load level",
        ),
        LoadCase::Tension => (
            "extension",
            "displacement δX of the load (the mean over the patch under load.kind = \"patch\", which converges with the mesh) at each load level",
        ),
    };
    ArrayDecl {
        name,
        unit: "m",
        axes: "load level F_k = k load.force / output.points, k = 1 … output.points",
        doc,
        shape: |p| vec![p.integer("output.points").max(1) as usize],
        shape_keys: &["output.points"],
    }
}

fn decl(test: LoadCase) -> OutputDecl {
    let common = [
        "F_end",
        "delta_ratio_end",
        "delta_prime_end",
        "mean_G_ratio",
        "mean_c_a_ratio",
        "mean_c_a",
        "tau_prime",
        "uncured_fraction",
        "uncured_depth",
        "uncured_path",
        "load_point_uncured",
        "Gamma",
        "t_c",
    ];
    match test {
        LoadCase::Cantilever => OutputDecl {
            scalars: [&["delta_y_end", "delta_x_end", "delta_y_fc_end"][..], &common].concat(),
            curves: vec![
                ("load_deflection", vec!["F", "delta_y", "delta_x", "delta_y_fc"]),
                ("depth_profile", vec!["xi", "rho", "G_ratio", "c_a_ratio"]),
            ],
        },
        LoadCase::Tension => OutputDecl {
            scalars: [&["delta_x_end", "delta_y_end", "rotation_end_deg", "delta_x_fc_end"][..], &common].concat(),
            curves: vec![
                ("load_displacement", vec!["F", "delta_x", "delta_y", "rotation_deg", "delta_x_fc"]),
                ("depth_profile", vec!["xi", "rho", "G_ratio", "c_a_ratio"]),
            ],
        },
    }
}

fn setup_label(speed: f64, intensity: f64) -> String {
    format!("v{}_I{}", fmt_num(speed * 1e3), fmt_num(intensity))
}

/// A process setup as picture legends name it.
fn setup_words(speed: f64, intensity: f64) -> String {
    format!("v = {} mm/s, I_m = {} W/m²", fmt_num(speed * 1e3), fmt_num(intensity))
}

fn fmt_num(v: f64) -> String {
    let s = format!("{v:.4}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// A fraction that is never negative and never −0.0 (`f64::max` may return either zero).
fn non_negative_zero(x: f64) -> f64 {
    if x > 0.0 { x } else { 0.0 }
}

/// What a run of the cured part needs before any solve: the part, the stiffness source,
/// the comparison processes, the load stops, the mesh and its element values.
struct Built {
    part: Part,
    gamma: f64,
    source: Source,
    compare: Vec<(f64, f64, ProcessParams)>,
    stops: Vec<f64>,
    mesh: Mesh,
    values: ElementValues,
}

/// The input checks of [`build`] that need no mesh: what a campaign runs before its first row.
fn check_inputs(p: &Params, test: LoadCase) -> Result<(), String> {
    let specs = specs_for(test);
    p.check_shapes(&specs)?;
    let part = Part::from_params(p, test)?;
    let source = source_from(p, part.width)?;
    compare_setups(p, part.width, &source).map(|_| ())
}

/// The single-pass comparison setups (v, I_m, process), paired as the keys say.
fn compare_setups(p: &Params, w: f64, source: &Source) -> Result<Vec<(f64, f64, ProcessParams)>, String> {
    let (speeds, intensities) = (p.list("compare.speeds").to_vec(), p.list("compare.intensities").to_vec());
    let n_cmp = speeds.len().max(intensities.len());
    if n_cmp > 0 && matches!(source, Source::Layers(..)) {
        return Err(format!(
            "keys `compare.speeds` and `compare.intensities` ({n_cmp} setups): the comparison setups are single passes and cannot be combined with a [layers] program; allowed: empty lists with [layers]"
        ));
    }
    let pairs_ok = n_cmp == 0
        || (speeds.len() == n_cmp || speeds.len() == 1) && (intensities.len() == n_cmp || intensities.len() == 1);
    if !pairs_ok {
        return Err(format!(
            "keys `compare.speeds` ({} values) and `compare.intensities` ({} values): allowed equal lengths, or one list with a single value",
            speeds.len(),
            intensities.len()
        ));
    }
    let mut compare = Vec::new();
    for k in 0..n_cmp {
        let v = speeds.get(k).or(speeds.first()).copied().unwrap_or(p.real("laser.speed"));
        let i = intensities.get(k).or(intensities.first()).copied().unwrap_or(p.real("laser.intensity"));
        compare.push((v, i, process_at(p, w, v, i)?));
    }
    Ok(compare)
}

fn build(p: &Params, test: LoadCase) -> Result<Built, String> {
    p.check_shapes(&specs_for(test))?;
    let mut part = Part::from_params(p, test)?;
    let w = part.width;
    let gamma = p.real("cure.gamma");
    let source = source_from(p, w)?;
    if let Source::Layers(_, layers) = &source {
        part.bands = layers.iter().map(|l| (l.thickness, l.cells)).collect();
    }
    let compare = compare_setups(p, w, &source)?;
    let n_stops = p.integer("output.points").max(1) as usize;
    let stops: Vec<f64> = (1..=n_stops).map(|k| k as f64 / n_stops as f64).collect();
    let mesh = part.mesh();
    let values = part.values(&mesh)?;
    Ok(Built { part, gamma, source, compare, stops, mesh, values })
}

/// The solves: the fully cured reference, the part, and each comparison setup.
struct Solved {
    fc: Loaded,
    field: PartField,
    loaded: Loaded,
    report: SolveReport,
    setups: Vec<Setup>,
}

/// `Ok(Err(output))` when the cure itself cannot be simulated: the output says why.
fn solve(b: &Built) -> Result<Result<Solved, SceneOutput>, String> {
    let Built { part, gamma, source, compare, stops, mesh, values } = b;
    let (part, gamma, stops, mesh, values) = (part, *gamma, stops.as_slice(), mesh, values);
    // Fully cured reference.
    let fc = part.load(&uniform_field(part, 1.0, gamma), stops)?;
    let field = match field_of(part, mesh, values, source, gamma) {
        Ok(f) => f,
        Err(e) => {
            return Ok(Err(SceneOutput::failed(report_from(
                &Default::default(),
                0.0,
                Status::Failed(ReasonClass::CureUnresolved, e),
            ))));
        }
    };
    let loaded = part.load(&field, stops)?;
    let mut report = loaded.report.clone();
    if let (Status::Failed(class, why), true) = (&fc.report.status, report.ok()) {
        report.status = Status::Failed(*class, format!("fully cured reference: {why}"));
    }
    // A load carried only by ersatz material is the usual cause of a failed solve: say so.
    if let (Status::Failed(class, why), Uncured::Ersatz) = (&report.status, part.uncured) {
        let (path_ok, load_uncured) = part.load_path(values, &field.uncured);
        if load_uncured || !path_ok {
            let what = if load_uncured { "the load point is uncured" } else { "no cured path carries the load" };
            // A budget overrun stays one: the ersatz material only explains a solver failure.
            let class = if *class == ReasonClass::BudgetExceeded { *class } else { ReasonClass::UncuredLoadPoint };
            report.status =
                Status::Failed(class, format!("{why} ({what}: only ersatz material, G_min = cure.g_min_ratio × Ḡ)"));
        }
    }
    let mut setups: Vec<Setup> = Vec::new();
    for &(v, i, ref pr) in compare {
        let label = setup_label(v, i);
        let same_as_base = matches!(source, Source::Process(b) if **b == *pr);
        if same_as_base {
            setups.push(Setup {
                label,
                speed: v,
                intensity: i,
                field: None,
                loaded: None,
                gamma: pr.laser.energy(),
                failure: None,
            });
            continue;
        }
        let (f, l, failure) = match cure_part(mesh, values, pr) {
            Ok(f) => {
                let f = PartField::from(f);
                let l = part.load(&f, stops)?;
                let failure = match &l.report.status {
                    Status::Failed(_, r) => Some(r.clone()),
                    Status::Ok => None,
                };
                (Some(f), Some(l), failure)
            }
            Err(e) => (None, None, Some(format!("cure: {e}"))),
        };
        setups.push(Setup { label, speed: v, intensity: i, field: f, loaded: l, gamma: pr.laser.energy(), failure });
    }
    Ok(Ok(Solved { fc, field, loaded, report, setups }))
}

/// Curves, scalars, pictures and states of the solved runs.
fn collect(test: LoadCase, p: &Params, b: Built, solved: Solved) -> Result<SceneOutput, String> {
    let Built { part, gamma, source, values, .. } = b;
    let Solved { fc, field, loaded, report, setups } = solved;
    let (w, h) = (part.width, part.height);
    let g_bar = part.g_bar;
    let rows = loaded.points.len().min(fc.points.len());

    // Curves.
    let mut curve = match test {
        LoadCase::Cantilever => Curve::new("load_deflection", &["F", "delta_y", "delta_x", "delta_y_fc"]),
        LoadCase::Tension => {
            Curve::new("load_displacement", &["F", "delta_x", "delta_y", "rotation_deg", "delta_x_fc"])
        }
    };
    for k in 0..rows {
        let (a, r) = (&loaded.points[k], &fc.points[k]);
        curve.rows.push(match test {
            LoadCase::Cantilever => vec![a.force, -a.u[1], a.u[0], -r.u[1]],
            LoadCase::Tension => vec![a.force, a.u[0], a.u[1], a.rotation_deg, r.u[0]],
        });
    }
    let law = match &source {
        Source::Process(pr) | Source::Layers(pr, _) => Some(pr.cure),
        Source::Uniform(_) => None,
    };
    let chain = |k: usize, f: &PartField| if f.uncured[k] { 0.0 } else { f.g[k] / g_bar };
    let (xc, column) = qp_column(&values, 0.5 * w);
    let mut profile = Curve::new("depth_profile", &["xi", "depth", "rho", "G_ratio", "c_a_ratio"]);
    let (mut depths, mut rho_col) = (Vec::new(), Vec::new());
    for &q in &column {
        let d = -values.xq[q][1];
        profile.rows.push(vec![(h - d) / h, d, field.rho[q], field.g[q] / g_bar, chain(q, &field)]);
        depths.push(d);
        rho_col.push(field.rho[q]);
    }

    // Scalars.
    let vol: f64 = values.jxw.iter().sum();
    let mean = |f: &dyn Fn(usize) -> f64| (0..field.g.len()).map(|k| values.jxw[k] * f(k)).sum::<f64>() / vol;
    let mut s = BTreeMap::new();
    let last = rows.saturating_sub(1);
    let (a_end, r_end) = (loaded.points[last], fc.points[last]);
    let (d_end, d_fc) = (delta(test, &a_end), delta(test, &r_end));
    s.insert("F_end".to_string(), a_end.force);
    match test {
        LoadCase::Cantilever => {
            s.insert("delta_y_end".into(), d_end);
            s.insert("delta_x_end".into(), a_end.u[0]);
            s.insert("delta_y_fc_end".into(), d_fc);
        }
        LoadCase::Tension => {
            s.insert("delta_x_end".into(), d_end);
            s.insert("delta_y_end".into(), a_end.u[1]);
            s.insert("rotation_end_deg".into(), a_end.rotation_deg);
            s.insert("delta_x_fc_end".into(), d_fc);
            s.insert("rotation_fc_end_deg".into(), r_end.rotation_deg);
        }
    }
    // At zero load (a failure on the first step) both ratios are undefined: report the
    // neutral values instead of 0/0.
    let (ratio, prime) = if d_end != 0.0 && d_fc != 0.0 { (d_end / d_fc, (d_end - d_fc) / d_end) } else { (1.0, 0.0) };
    s.insert("delta_ratio_end".into(), ratio);
    s.insert("delta_prime_end".into(), prime);
    s.insert("mean_G_ratio".into(), mean(&|k| field.g[k] / g_bar));
    s.insert("mean_c_a_ratio".into(), mean(&|k| chain(k, &field)));
    // Chain density c_a = G/(k_B T) (1/m³), the one output cure.temperature enters.
    let t_kelvin = p.real("cure.temperature") + 273.15;
    s.insert("mean_c_a".into(), mean(&|k| chain(k, &field)) * g_bar / (crate::process::cure::K_B * t_kelvin));
    s.insert("tau_prime".into(), 1.0 - relaxation_ratio(&field, &values, g_bar));
    s.insert("uncured_fraction".into(), non_negative_zero(field.uncured_fraction));
    let rho_gel = law.map_or(0.0, |l| l.rho_gel);
    let all_cured = rho_col.iter().all(|r| *r > rho_gel);
    s.insert("uncured_depth".into(), if all_cured { 0.0 } else { h - gel_depth(&depths, &rho_col, rho_gel) });
    s.insert("profile_x".into(), xc);
    let (path_ok, load_uncured) = part.load_path(&values, &field.uncured);
    s.insert("uncured_path".into(), if path_ok { 0.0 } else { 1.0 });
    s.insert("load_point_uncured".into(), if load_uncured { 1.0 } else { 0.0 });
    let (gamma_energy, t_c) = source.energy_and_time();
    s.insert("Gamma".into(), gamma_energy);
    s.insert("t_c".into(), t_c);
    s.insert("n_elements".into(), loaded.solid.mesh.n_elements() as f64);
    s.insert("n_equations".into(), loaded.solid.dofs.n_eq as f64);

    // Comparison setups (thesis Figs. 5.13–5.15 and the sensitivity study of Fig. 5.14).
    let base_label = match &source {
        Source::Process(pr) => setup_label(pr.laser.speed, pr.laser.i_max),
        Source::Layers(_, ls) => format!("layers{}", ls.len()),
        Source::Uniform(r) => format!("uniform{}", fmt_num(*r)),
    };
    let base_words = match &source {
        Source::Process(pr) => setup_words(pr.laser.speed, pr.laser.i_max),
        Source::Layers(_, ls) => format!("{} layers, each with its own scan", ls.len()),
        Source::Uniform(r) => format!("uniform G/Ḡ = {}", fmt_num(*r)),
    };
    let prefix = if test == LoadCase::Cantilever { "dY" } else { "dX" };
    let mut cmp_cols = vec!["F".to_string(), format!("{prefix}_fc")];
    let mut cmp_legend = vec!["fully cured".to_string()];
    let mut prof_legend = Vec::new();
    let mut cmp_data: Vec<Vec<f64>> =
        vec![fc.points.iter().map(|lp| lp.force).collect(), fc.points.iter().map(|lp| delta(test, lp)).collect()];
    let mut prof_cols = vec!["xi".to_string()];
    let mut prof_data: Vec<Vec<f64>> = vec![column.iter().map(|&q| (h + values.xq[q][1]) / h).collect()];
    let mut table = Curve::new(
        "setups",
        &[
            "v",
            "I_m",
            "Gamma",
            "mean_G_ratio",
            "uncured_fraction",
            "uncured_path",
            "F_end",
            "delta_end",
            "delta_ratio_end",
            "rotation_end_deg",
            "solved",
        ],
    );
    let body = loaded.solid.mesh.clone();
    let outline = part.outline(&body);
    let mut shape = Curve::new("outline", &[]);
    let mut shape_data: Vec<Vec<f64>> = Vec::new();
    let mut shape_legend = Vec::new();
    let mut push_shape = |name: &str, words: String, solid: Option<&Solid>, cols: &mut Vec<String>| {
        shape_legend.push(words);
        cols.push(format!("x_{name}"));
        cols.push(format!("y_{name}"));
        let pos = |n: usize| solid.map_or(body.nodes[n], |s| s.position(n));
        shape_data.push(outline.iter().map(|&n| pos(n)[0]).collect());
        shape_data.push(outline.iter().map(|&n| pos(n)[1]).collect());
    };
    let mut shape_cols = Vec::new();
    push_shape("undeformed", "undeformed".into(), None, &mut shape_cols);
    push_shape("fully_cured", "fully cured".into(), Some(&fc.solid), &mut shape_cols);
    let mut cmp_failures = 0usize;
    let n_fc = fc.points.len();
    if !setups.is_empty() {
        for st in &setups {
            let (fld, ld) = match (&st.field, &st.loaded) {
                (Some(f), Some(l)) => (f, l),
                _ if st.failure.is_none() => (&field, &loaded),
                _ => {
                    cmp_failures += 1;
                    continue;
                }
            };
            let end = ld.points[ld.points.len() - 1];
            let d = delta(test, &end);
            let d_ref = delta(test, &fc.points[(ld.points.len() - 1).min(n_fc - 1)]);
            let (path, _) = part.load_path(&values, &fld.uncured);
            let meang = (0..fld.g.len()).map(|k| values.jxw[k] * fld.g[k] / g_bar).sum::<f64>() / vol;
            table.rows.push(vec![
                st.speed,
                st.intensity,
                st.gamma,
                meang,
                non_negative_zero(fld.uncured_fraction),
                if path { 0.0 } else { 1.0 },
                end.force,
                d,
                if d_ref != 0.0 { d / d_ref } else { 1.0 },
                end.rotation_deg,
                if ld.report.ok() { 1.0 } else { 0.0 },
            ]);
            if ld.report.ok() && ld.points.len() == n_fc {
                cmp_cols.push(format!("{prefix}_{}", st.label));
                cmp_legend.push(setup_words(st.speed, st.intensity));
                cmp_data.push(ld.points.iter().map(|lp| delta(test, lp)).collect());
                push_shape(&st.label, setup_words(st.speed, st.intensity), Some(&ld.solid), &mut shape_cols);
            } else {
                cmp_failures += 1;
            }
            prof_cols.push(format!("G_{}", st.label));
            prof_legend.push(setup_words(st.speed, st.intensity));
            prof_data.push(column.iter().map(|&q| fld.g[q] / g_bar).collect());
        }
    } else {
        push_shape(&base_label, base_words.clone(), Some(&loaded.solid), &mut shape_cols);
    }
    s.insert("compare_failures".into(), cmp_failures as f64);
    shape.columns = shape_cols.clone();
    shape.rows = transpose(&shape_data);
    let mut curves = vec![curve, profile];
    let mut plots = Vec::new();
    let flagged = !path_ok || load_uncured;
    let note = if flagged { " — FLAGGED: load path through uncured material (ersatz G_min)" } else { "" };
    let patch = matches!(part.load_kind, LoadKind::Patch { .. });
    let (cname, dcol, fccol, what, moved) = match (test, patch) {
        (LoadCase::Cantilever, false) => (
            "load_deflection",
            "delta_y",
            "delta_y_fc",
            "Deflection of the load point",
            "deflection δY of the load point",
        ),
        (LoadCase::Cantilever, true) => (
            "load_deflection",
            "delta_y",
            "delta_y_fc",
            "Mean deflection of the load patch",
            "mean deflection δY of the load patch",
        ),
        (LoadCase::Tension, false) => {
            ("load_displacement", "delta_x", "delta_x_fc", "Displacement of (w, −h/2)", "displacement δX of (w, −h/2)")
        }
        (LoadCase::Tension, true) => (
            "load_displacement",
            "delta_x",
            "delta_x_fc",
            "Mean displacement of the load patch",
            "mean displacement δX of the load patch",
        ),
    };
    let load = Quantity::new("load F", "N");
    let depth = Quantity::ratio("depth coordinate ξ = (h − |Y|)/h");
    plots.push(PlotSpec {
        file: format!("{cname}.png"),
        title: format!("{what} under load, {base_words} and fully cured{note}"),
        curve: cname.into(),
        x: "F".into(),
        y: vec![dcol.into(), fccol.into()],
        shape: false,
        x_axis: load.clone(),
        y_axis: Quantity::mm(moved),
        legend: vec![base_words.clone(), "fully cured".into()],
    });
    plots.push(PlotSpec {
        file: "depth_profile.png".into(),
        title: format!("Stiffness, chain density and cure through the depth at x = {:.2} mm", xc * 1e3),
        curve: "depth_profile".into(),
        x: "xi".into(),
        y: vec!["G_ratio".into(), "c_a_ratio".into(), "rho".into()],
        shape: false,
        x_axis: depth.clone(),
        y_axis: Quantity::ratio("G/Ḡ, c_a/c̄_a, ρ"),
        legend: vec!["stiffness G/Ḡ".into(), "chain density c_a/c̄_a".into(), "degree of cure ρ".into()],
    });
    if !setups.is_empty() {
        let mut cmp = Curve::new("comparison", &[]);
        cmp.columns = cmp_cols.clone();
        cmp.rows = transpose(&cmp_data);
        let mut prof = Curve::new("comparison_profile", &[]);
        prof.columns = prof_cols.clone();
        prof.rows = transpose(&prof_data);
        plots.push(PlotSpec {
            file: "comparison.png".into(),
            title: format!("{what} under load: process setups and fully cured"),
            curve: "comparison".into(),
            x: "F".into(),
            y: cmp_cols[1..].to_vec(),
            shape: false,
            x_axis: load,
            y_axis: Quantity::mm(moved),
            legend: cmp_legend,
        });
        plots.push(PlotSpec {
            file: "comparison_profile.png".into(),
            title: format!("Stiffness through the depth at x = {:.2} mm per process setup", xc * 1e3),
            curve: "comparison_profile".into(),
            x: "xi".into(),
            y: prof_cols[1..].to_vec(),
            shape: false,
            x_axis: depth,
            y_axis: Quantity::ratio("stiffness G/Ḡ"),
            legend: prof_legend,
        });
        curves.push(cmp);
        curves.push(prof);
        curves.push(table);
    }
    plots.push(PlotSpec {
        file: "outline.png".into(),
        title: format!("Deformed outlines at F = {:.3} N (true scale)", a_end.force),
        curve: "outline".into(),
        x: String::new(),
        y: shape_cols,
        shape: true,
        x_axis: Quantity::mm("x"),
        y_axis: Quantity::mm("y"),
        legend: shape_legend,
    });
    curves.push(shape);

    let mut snapshots = Vec::new();
    if p.flag("output.fields") {
        let comp = if test == LoadCase::Cantilever { 1 } else { 0 };
        let scale = if d_fc != 0.0 { d_fc } else { 1.0 };
        let uname = if test == LoadCase::Cantilever { "u_y_over_delta_fc" } else { "u_x_over_delta_fc" };
        // Cantilever deflection is downward: the map shows −u_y/δ̄ so it is positive.
        let sign = if test == LoadCase::Cantilever { -1.0 } else { 1.0 };
        // Bar cells are drawn as fully cured (1): their true G/Ḡ (1e3) would flatten the
        // colour scale of the part.
        let bar_ratio = 1.0;
        for (label, fld, sol) in
            [("part", &field, &loaded.solid), ("fully_cured", &uniform_field(&part, 1.0, gamma), &fc.solid)]
        {
            let n = sol.mesh.n_nodes();
            snapshots.push(Snapshot {
                label: label.into(),
                at: sol.load_factor * part.force,
                displacement: sol.u.clone(),
                point_fields: vec![(uname.into(), (0..n).map(|a| sign * sol.u[2 * a + comp] / scale).collect())],
                cell_fields: vec![("G_ratio".into(), part.cell_field(&body, &values, |k| fld.g[k] / g_bar, bar_ratio))],
                caption: format!(
                    "F = {:.3} N, {}",
                    sol.load_factor * part.force,
                    if label == "part" { base_words.as_str() } else { "fully cured" }
                ),
            });
        }
    }
    // The array only for a curve that reached every load level (a failed row has none).
    let mut arrays = Vec::new();
    let n_levels = p.integer("output.points").max(1) as usize;
    if report.ok() && loaded.points.len() == n_levels + 1 {
        arrays.push(ArrayOut {
            name: array_decl(test).name.into(),
            shape: vec![n_levels],
            values: loaded.points[1..].iter().map(|lp| delta(test, lp)).collect(),
        });
    }
    Ok(SceneOutput { arrays, scalars: s, curves, mesh: Some(body), snapshots, report, plots })
}

/// build → solve → collect.
fn run_test(test: LoadCase, p: &Params) -> Result<SceneOutput, String> {
    let built = build(p, test)?;
    match solve(&built)? {
        Ok(solved) => collect(test, p, built, solved),
        Err(failed) => Ok(failed),
    }
}

/// Columns (equal length) to rows.
fn transpose(cols: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let n = cols.iter().map(|c| c.len()).min().unwrap_or(0);
    (0..n).map(|i| cols.iter().map(|c| c[i]).collect()).collect()
}

impl Scene for PhotoCantilever {
    fn name(&self) -> &'static str {
        "photo_cantilever"
    }
    fn about(&self) -> &'static str {
        "photopolymerized part clamped at x = 0, vertical force at the top-right corner: F–δY vs the fully cured part"
    }
    fn specs(&self) -> Vec<Spec> {
        specs_for(LoadCase::Cantilever)
    }
    fn outputs(&self) -> OutputDecl {
        decl(LoadCase::Cantilever)
    }
    fn arrays(&self) -> Vec<ArrayDecl> {
        vec![array_decl(LoadCase::Cantilever)]
    }
    fn preset(&self, level: crate::scene::Fidelity) -> crate::scene::Preset {
        mech_preset(level, [(8, 3), (60, 20)])
    }
    // δY/δ̄Y: under the default point load the displacement is log-singular in 2D, so δY
    // alone does not converge; the ratio to the fully cured part cancels that (under
    // `load.kind = "patch"` δY converges too, docs/fidelity.md).
    fn headline(&self) -> crate::scene::Headline {
        crate::scene::Headline::Scalar("delta_ratio_end")
    }
    fn check(&self, p: &Params) -> Result<(), String> {
        check_inputs(p, LoadCase::Cantilever)
    }
    fn run(&self, p: &Params) -> Result<SceneOutput, String> {
        run_test(LoadCase::Cantilever, p)
    }
}

impl Scene for PhotoTension {
    fn name(&self) -> &'static str {
        "photo_tension"
    }
    fn about(&self) -> &'static str {
        "photopolymerized part pulled through a rigid bar at mid-height: F–δX at (w, −h/2), bending of the graded part"
    }
    fn specs(&self) -> Vec<Spec> {
        let mut s = specs_for(LoadCase::Tension);
        // δX/δ̄X of the bending graded part needs the mesh along x: 15 × 5 is 6.5 % off the
        // 60 × 20 reference, 40 × 10 within 0.6 % (docs/fidelity.md).
        for sp in s.iter_mut() {
            match sp.key {
                "mesh.cells_x" => sp.default = Value::Integer(40),
                "mesh.cells_y" => sp.default = Value::Integer(10),
                _ => {}
            }
        }
        s
    }
    fn outputs(&self) -> OutputDecl {
        decl(LoadCase::Tension)
    }
    fn arrays(&self) -> Vec<ArrayDecl> {
        vec![array_decl(LoadCase::Tension)]
    }
    fn preset(&self, level: crate::scene::Fidelity) -> crate::scene::Preset {
        mech_preset(level, [(15, 5), (60, 20)])
    }
    fn headline(&self) -> crate::scene::Headline {
        crate::scene::Headline::Scalar("delta_ratio_end")
    }
    fn check(&self, p: &Params) -> Result<(), String> {
        check_inputs(p, LoadCase::Tension)
    }
    fn run(&self, p: &Params) -> Result<SceneOutput, String> {
        run_test(LoadCase::Tension, p)
    }
}
