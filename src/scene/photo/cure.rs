//! Cure map of a resin vat under the scanning laser (thesis sect. 5.5.1, docs/model.md §4–5):
//! the w × h domain is cured through t_c = w/v (+ dark time); outputs are the c_a/c̄_a,
//! G/Ḡ and ρ cell fields, the light map, the centre-column depth profiles, the
//! uncured-zone depth and the process energy Γ.
//!
//! The mechanics scenes built on the cured field reuse its process keys and presets
//! (`ProcessParams::specs` / `from_params` and `cure_preset`, in `photo::params`), its
//! `layers` section ([`layer_specs`], [`layers_from`]) and `process::vat::cure_part`. Speeds,
//! intensities, absorbances, concentrations and rate constants carry their units in
//! configs like every dimensional parameter (`"1 mm/s"`, `"150 W/m2"`).

use crate::fe::element::{ElementValues, Quadrature};
use crate::fe::mesh::{Axis, Mesh, Order};
use crate::fe::stepping::{ReasonClass, Status};
use crate::params::{Kind, Params, Spec, Unit, Value};
use crate::process::laser::Laser;
use crate::process::vat::CureField;
use crate::process::vat::ProcessParams;
use crate::process::vat::{Layer, LayeredCure, Vat, cure_layers, gel_depth};
use crate::scene::photo::params::cure_preset;
use crate::scene::photo::point::report_from;
use crate::scene::{Curve, PlotSpec, Quantity, Scene, SceneOutput, Snapshot};
use std::collections::BTreeMap;

fn vat_specs() -> Vec<Spec> {
    vec![
        Spec::positive("geometry.width", Unit::Length, 0.03, 10.0, "vat width w (scanned length)"),
        Spec::positive("geometry.height", Unit::Length, 0.01, 10.0, "vat depth h (layer thickness)"),
        Spec::choice("mesh.order", &["linear", "quadratic"], "linear", "element order (Q4 or Q9)"),
        Spec::integer("mesh.cells_x", 30, 1, 4096, "cells along x"),
        Spec::integer("mesh.cells_y", 10, 1, 4096, "cells through the depth"),
        Spec::flag("output.fields", true, "write VTU states (cell fields, light map) at the snapshot times"),
        Spec {
            key: "output.snapshots",
            kind: Kind::RealList { unit: Unit::None, min: 0.0, max: 1.0, open: false },
            default: Value::RealList(vec![0.5, 1.0]),
            doc: "snapshot times as fractions t* = t/t_c of the curing time",
            assumed: false,
        },
    ]
}

/// The vat mesh: x ∈ [0, w], y ∈ [−h, 0], irradiated at y = 0.
pub fn vat_mesh(width: f64, height: f64, cells_x: usize, cells_y: usize, order: Order) -> Mesh {
    Mesh::structured(&Axis::uniform(0.0, width, cells_x), &Axis::uniform(-height, 0.0, cells_y), order, |_, _| 0)
}

/// Quadrature points of the column nearest abscissa x, sorted from the surface down:
/// (abscissa of the column, point indices).
pub fn qp_column(values: &ElementValues, x: f64) -> (f64, Vec<usize>) {
    let xc = values.xq.iter().map(|p| p[0]).min_by(|a, b| (a - x).abs().total_cmp(&(b - x).abs())).unwrap_or(x);
    let mut idx: Vec<usize> =
        (0..values.xq.len()).filter(|&q| (values.xq[q][0] - xc).abs() <= 1e-9 * (1.0 + xc.abs())).collect();
    idx.sort_by(|&a, &b| values.xq[b][1].total_cmp(&values.xq[a][1]));
    (xc, idx)
}

/// The cure through the depth at mid-width: the column's abscissa, the `depth_profile`
/// curve (ξ, depth, ρ, c_a/c̄_a, G/Ḡ) and the gel depth.
fn depth_profile(
    values: &ElementValues,
    field: &CureField,
    law: &crate::process::cure::CureLaw,
    w: f64,
    h: f64,
) -> (f64, Curve, f64) {
    let (xc, column) = qp_column(values, 0.5 * w);
    let mut profile = Curve::new("depth_profile", &["xi", "depth", "rho", "c_a_ratio", "G_ratio"]);
    let (mut depths, mut rho_col) = (Vec::new(), Vec::new());
    for &q in &column {
        let d = -values.xq[q][1];
        let r = field.rho[q];
        profile.rows.push(vec![(h - d) / h, d, r, law.chain_ratio(r), field.g[q] / law.g_bar]);
        depths.push(d);
        rho_col.push(r);
    }
    (xc, profile, gel_depth(&depths, &rho_col, law.rho_gel))
}

/// The picture of the `depth_profile` curve.
fn depth_profile_plot(title: String) -> PlotSpec {
    PlotSpec {
        file: "depth_profile.png".into(),
        title,
        curve: "depth_profile".into(),
        x: "xi".into(),
        y: vec!["c_a_ratio".into(), "G_ratio".into(), "rho".into()],
        shape: false,
        x_axis: Quantity::ratio("depth coordinate ξ = (h − d)/h"),
        y_axis: Quantity::ratio("c_a/c̄_a, G/Ḡ, ρ"),
        legend: vec!["chain density c_a/c̄_a".into(), "stiffness G/Ḡ".into(), "degree of cure ρ".into()],
    }
}

fn cell_average(values: &ElementValues, f: impl Fn(usize) -> f64) -> Vec<f64> {
    let nq = values.n_qp;
    (0..values.jxw.len() / nq).map(|e| values.cell_mean(e, |q| f(e * nq + q))).collect()
}

const LAYER_COLUMNS: &[&str] =
    &["layer", "thickness", "mean_rho", "mean_c_a_ratio", "mean_G_ratio", "uncured_fraction", "Gamma"];

/// The `layers` section: a part cured layer by layer (docs/model.md §4.5). With `per_layer`
/// the speeds and intensities are per-layer vectors (exactly `layers.count` values, or []),
/// which a campaign can sample value by value; otherwise lists of 0, 1 or N values.
pub fn layer_specs(per_layer: bool) -> Vec<Spec> {
    let list = |key, unit, min: f64, max, doc| Spec {
        key,
        kind: Kind::RealList { unit, min, max, open: min > 0.0 },
        default: Value::RealList(Vec::new()),
        doc,
        assumed: false,
    };
    let vector = |key, unit, min: f64, max, doc| Spec {
        key,
        kind: Kind::RealGrid { unit, min, max, shape: ["layers.count", ""] },
        default: Value::RealList(Vec::new()),
        doc,
        assumed: false,
    };
    let (speeds, intensities) = if per_layer {
        (
            vector(
                "layers.speeds",
                Unit::Speed,
                1e-7,
                1.0,
                "scan speed of each layer (bottom first; exactly layers.count values, or []: laser.speed)",
            ),
            vector(
                "layers.intensities",
                Unit::Intensity,
                1e-6,
                1e6,
                "peak intensity of each layer (bottom first; exactly layers.count values, or []: laser.intensity)",
            ),
        )
    } else {
        (
            list(
                "layers.speeds",
                Unit::Speed,
                0.0,
                1.0,
                "scan speed of each layer (bottom first; empty: laser.speed; one value: every layer)",
            ),
            list(
                "layers.intensities",
                Unit::Intensity,
                0.0,
                1e6,
                "peak intensity of each layer (bottom first; empty: laser.intensity; one value: every layer)",
            ),
        )
    };
    let count_doc = if per_layer {
        "layers N cured one after the other, bottom first, each h/N thick, the mesh.cells_y rows shared out among them (1: one pass)"
    } else {
        "layers N cured one after the other, bottom first, each h/N thick on mesh.cells_y/N rows (1: one pass)"
    };
    vec![
        Spec::integer("layers.count", 1, 1, 64, count_doc),
        speeds,
        intensities,
        list(
            "layers.dark_times",
            Unit::Time,
            0.0,
            1e5,
            "dark time after each layer's scan (bottom first; empty: laser.dark_time; one value: every layer)",
        ),
        Spec::integer("layers.passes", 1, 1, 100, "scans of each layer's program (each with its dark time)"),
    ]
}

/// The layers of `p`, or `None` for the single pass (one layer, one pass, no
/// per-layer program). Each layer is h/N thick on mesh.cells_y/N rows; with `uneven` a
/// row count that N does not divide is shared out (layer k gets ⌊(k+1) n/N⌋ − ⌊k n/N⌋
/// rows, so the fidelity presets' meshes take any layer count up to their rows).
pub fn layers_from(p: &Params, process: &ProcessParams, h: f64, uneven: bool) -> Result<Option<Vec<Layer>>, String> {
    let n = p.integer("layers.count") as usize;
    let passes = p.integer("layers.passes") as usize;
    let lists = ["layers.speeds", "layers.intensities", "layers.dark_times"];
    if n == 1 && passes == 1 && lists.iter().all(|k| p.list(k).is_empty()) {
        return Ok(None);
    }
    for k in lists {
        let len = p.list(k).len();
        if len > 1 && len != n {
            return Err(format!("key `{k}`: {len} values for layers.count = {n}; allowed 0, 1 or {n} values"));
        }
    }
    let ny = p.integer("mesh.cells_y") as usize;
    if uneven && ny < n {
        return Err(format!(
            "key `mesh.cells_y`: value {ny} is below layers.count = {n}; allowed at least one row per layer ({n} or more)"
        ));
    }
    if !uneven && !ny.is_multiple_of(n) {
        return Err(format!(
            "key `mesh.cells_y`: value {ny} is not a multiple of layers.count = {n}; allowed multiples of {n}"
        ));
    }
    let pick = |k: &str, i: usize, fallback: f64| {
        let v = p.list(k);
        v.get(i).or(v.first()).copied().unwrap_or(fallback)
    };
    let l = process.laser;
    (0..n)
        .map(|i| {
            let laser = Laser::new(
                pick("layers.intensities", i, l.i_max),
                pick("layers.speeds", i, l.speed),
                l.c,
                l.width,
                pick("layers.dark_times", i, l.dark_time),
            )?;
            Ok(Layer { thickness: h / n as f64, cells: (i + 1) * ny / n - i * ny / n, laser, passes })
        })
        .collect::<Result<Vec<_>, String>>()
        .map(Some)
}

/// The macro steps of the whole cure of `p` (every layer, pass and comparison setup), and
/// what makes them, for the budget before anything runs.
pub fn program_steps(p: &Params) -> Result<(f64, String), String> {
    let w = p.real("geometry.width");
    let process = ProcessParams::from_params(p, w)?;
    let per_spot = process.steps_per_spot;
    let layers = if p.values.contains_key("layers.count") {
        layers_from(p, &process, p.real("geometry.height"), true)?
    } else {
        None
    };
    // The comparison setups are single passes of the same scan length and dark time.
    let setups = 1 + p.list("compare.speeds").len().max(p.list("compare.intensities").len());
    Ok(match layers {
        None => (
            setups as f64 * process.planned_steps(),
            format!(
                "{}the {:.4e} s scan and {:.4e} s dark time at {per_spot} macro steps per spot transit",
                if setups > 1 { format!("{setups} setups of ") } else { String::new() },
                process.laser.curing_time(),
                process.laser.dark_time
            ),
        ),
        Some(layers) => {
            let exposures: usize = layers.iter().map(|l| l.passes).sum();
            let steps =
                layers.iter().map(|l| l.passes as f64 * ProcessParams { laser: l.laser, ..process }.planned_steps());
            let time: f64 = layers.iter().map(|l| l.passes as f64 * l.laser.end_time()).sum();
            (
                steps.sum(),
                format!(
                    "the {exposures} exposures of the {}-layer program ({time:.4e} s with the dark times, layers.count × layers.passes) at {per_spot} macro steps per spot transit",
                    layers.len()
                ),
            )
        }
    })
}

/// The layered cure: the final maps and scalars of the whole part, one snapshot and one
/// history row after each layer's exposure, and the per-layer table.
fn run_layered(p: &Params, process: &ProcessParams, order: Order, layers: &[Layer]) -> Result<SceneOutput, String> {
    let (w, h) = (p.real("geometry.width"), p.real("geometry.height"));
    let law = process.cure;
    let cured = match cure_layers(w, p.integer("mesh.cells_x") as usize, order, layers, process) {
        Ok(c) => c,
        Err(e) => {
            return Ok(SceneOutput::failed(report_from(
                &Default::default(),
                0.0,
                Status::Failed(ReasonClass::CureUnresolved, e),
            )));
        }
    };
    let LayeredCure { mesh, values, field, rho_after, energy } = cured;
    let volume: f64 = values.jxw.iter().sum();
    let nq = values.n_qp;
    let ncx = mesh.cells.0;
    // Layer of each quadrature point (its cell row).
    let layer_of = |k: usize| (k / nq / ncx) / layers[0].cells;
    let total_time: f64 = layers.iter().map(|l| l.passes as f64 * l.laser.end_time()).sum();
    let mut history = Curve::new("history", &["t", "t_star", "mean_c_a_ratio", "mean_rho"]);
    history.rows.push(vec![0.0, 0.0, 0.0, 0.0]);
    let mut snapshots = Vec::new();
    let mut t = 0.0;
    for (i, rho) in rho_after.iter().enumerate() {
        t += layers[i].passes as f64 * layers[i].laser.end_time();
        let ca: f64 = (0..rho.len()).map(|k| values.jxw[k] * law.chain_ratio(rho[k])).sum();
        let r: f64 = (0..rho.len()).map(|k| values.jxw[k] * rho[k]).sum();
        history.rows.push(vec![t, t / total_time, ca / volume, r / volume]);
        if p.flag("output.fields") {
            snapshots.push(Snapshot {
                label: format!("layer_{}", i + 1),
                at: t,
                displacement: vec![0.0; 2 * mesh.n_nodes()],
                point_fields: Vec::new(),
                cell_fields: vec![
                    ("rho".into(), cell_average(&values, |k| rho[k])),
                    ("c_a_ratio".into(), cell_average(&values, |k| law.chain_ratio(rho[k]))),
                    ("G_ratio".into(), cell_average(&values, |k| law.stiffness(rho[k]).g / law.g_bar)),
                    ("layer".into(), cell_average(&values, |k| (layer_of(k) + 1) as f64)),
                ],
                caption: format!("the end of exposure {} of {} (layer {} on top)", i + 1, layers.len(), i + 1),
            });
        }
    }
    let (xc, profile, cure_depth) = depth_profile(&values, &field, &law, w, h);
    let mean_over = |sel: &dyn Fn(usize) -> bool, f: &dyn Fn(usize) -> f64| {
        let (mut a, mut v) = (0.0, 0.0);
        for k in (0..field.rho.len()).filter(|k| sel(*k)) {
            a += values.jxw[k] * f(k);
            v += values.jxw[k];
        }
        a / v
    };
    let all = |_: usize| true;
    let mut scalars = BTreeMap::new();
    scalars.insert("mean_G_ratio".into(), mean_over(&all, &|k| field.g[k] / law.g_bar));
    scalars.insert("mean_c_a_ratio".into(), mean_over(&all, &|k| law.chain_ratio(field.rho[k])));
    scalars.insert("mean_c_a".into(), mean_over(&all, &|k| law.chain_density(field.rho[k])));
    scalars.insert("mean_rho".into(), mean_over(&all, &|k| field.rho[k]));
    scalars.insert("uncured_fraction".into(), if field.uncured_fraction > 0.0 { field.uncured_fraction } else { 0.0 });
    scalars.insert("profile_x".into(), xc);
    scalars.insert("cure_depth".into(), cure_depth);
    let all_cured = profile.rows.iter().all(|r| r[2] > law.rho_gel);
    scalars.insert("uncured_depth".into(), if all_cured { 0.0 } else { h - cure_depth });
    scalars.insert("Gamma".into(), energy);
    // t_c is the time under the laser, as in the single pass; the dark times add to it.
    scalars.insert("t_c".into(), layers.iter().map(|l| l.passes as f64 * l.laser.curing_time()).sum::<f64>());
    scalars.insert("process_time".into(), total_time);
    scalars.insert("light_recomputations".into(), field.light_recomputations as f64);
    scalars.insert("macro_steps".into(), field.macro_steps as f64);
    let mut table = Curve::new("layers", LAYER_COLUMNS);
    for (i, l) in layers.iter().enumerate() {
        let sel = |k: usize| layer_of(k) == i;
        let unc = mean_over(&sel, &|k| if field.uncured[k] { 1.0 } else { 0.0 });
        table.rows.push(vec![
            (i + 1) as f64,
            l.thickness,
            mean_over(&sel, &|k| field.rho[k]),
            mean_over(&sel, &|k| law.chain_ratio(field.rho[k])),
            mean_over(&sel, &|k| field.g[k] / law.g_bar),
            if unc > 0.0 { unc } else { 0.0 },
            l.passes as f64 * l.laser.energy(),
        ]);
    }
    let plots = vec![
        depth_profile_plot(format!(
            "Chain density, stiffness and cure through the depth at x = {:.2} mm, {} layers",
            xc * 1e3,
            layers.len()
        )),
        PlotSpec {
            file: "layers.png".into(),
            title: "Mean cure and stiffness per layer (1 = bottom)".into(),
            curve: "layers".into(),
            x: "layer".into(),
            y: vec!["mean_rho".into(), "mean_G_ratio".into()],
            shape: false,
            x_axis: Quantity::ratio("layer, from the bottom"),
            y_axis: Quantity::ratio("ρ, G/Ḡ"),
            legend: vec!["mean degree of cure ρ".into(), "mean stiffness G/Ḡ".into()],
        },
    ];
    Ok(SceneOutput {
        arrays: Vec::new(),
        scalars,
        curves: vec![profile, history, table],
        mesh: Some(mesh),
        snapshots,
        report: report_from(&field.stats, total_time, Status::Ok),
        plots,
    })
}

pub struct PhotoCure;

impl Scene for PhotoCure {
    fn name(&self) -> &'static str {
        "photo_cure"
    }
    fn about(&self) -> &'static str {
        "resin vat cured by a scanning Gaussian laser: c_a/c̄_a and G/Ḡ maps, light map, depth profiles, Γ"
    }
    fn specs(&self) -> Vec<Spec> {
        let mut s = vat_specs();
        s.extend(ProcessParams::specs());
        s.extend(layer_specs(false));
        s
    }
    fn outputs(&self) -> crate::scene::OutputDecl {
        crate::scene::OutputDecl {
            scalars: vec![
                "mean_G_ratio",
                "mean_c_a_ratio",
                "mean_c_a",
                "mean_rho",
                "uncured_fraction",
                "cure_depth",
                "uncured_depth",
                "Gamma",
            ],
            curves: vec![
                ("depth_profile", vec!["xi", "depth", "rho", "c_a_ratio", "G_ratio"]),
                ("history", vec!["t", "t_star", "mean_c_a_ratio", "mean_rho"]),
                (
                    "layers",
                    vec![
                        "layer",
                        "thickness",
                        "mean_rho",
                        "mean_c_a_ratio",
                        "mean_G_ratio",
                        "uncured_fraction",
                        "Gamma",
                    ],
                ),
            ],
        }
    }
    fn preset(&self, level: crate::scene::Fidelity) -> crate::scene::Preset {
        cure_preset(level, [(15, 5), (90, 30)])
    }
    fn headline(&self) -> crate::scene::Headline {
        crate::scene::Headline::Scalar("mean_c_a_ratio")
    }
    fn check(&self, p: &Params) -> Result<(), String> {
        let process = ProcessParams::from_params(p, p.real("geometry.width"))?;
        layers_from(p, &process, p.real("geometry.height"), false).map(|_| ())
    }
    fn run(&self, p: &Params) -> Result<SceneOutput, String> {
        let (w, h) = (p.real("geometry.width"), p.real("geometry.height"));
        let process = ProcessParams::from_params(p, w)?;
        let order = if p.text("mesh.order") == "quadratic" { Order::Quadratic } else { Order::Linear };
        if let Some(layers) = layers_from(p, &process, h, false)? {
            return run_layered(p, &process, order, &layers);
        }
        let mesh = vat_mesh(w, h, p.integer("mesh.cells_x") as usize, p.integer("mesh.cells_y") as usize, order);
        let values = ElementValues::new(&mesh, &Quadrature::for_order(order))?;
        let law = process.cure;
        let t_c = process.laser.curing_time();
        let mut stops: Vec<f64> = p.list("output.snapshots").iter().map(|s| s * t_c).collect();
        if process.laser.dark_time > 0.0 {
            stops.push(process.laser.end_time());
        }
        let labels: Vec<String> = p
            .list("output.snapshots")
            .iter()
            .map(|s| format!("t_star_{s:.2}"))
            .chain(std::iter::once("end".to_string()))
            .collect();
        let captions: Vec<String> = p
            .list("output.snapshots")
            .iter()
            .map(|s| format!("t/t_c = {s:.2}"))
            .chain(std::iter::once("the end of the dark time".to_string()))
            .collect();
        let fields = p.flag("output.fields");
        let mut vat =
            Vat::new(&mesh, &values, process.kinetics, process.absorbance, process.light, process.integrator)?;
        let mut history = Curve::new("history", &["t", "t_star", "mean_c_a_ratio", "mean_rho"]);
        history.rows.push(vec![0.0, 0.0, 0.0, 0.0]);
        let mut snapshots = Vec::new();
        let volume: f64 = values.jxw.iter().sum();
        let mut nodal = vec![0.0; mesh.n_nodes()];
        let laser = process.laser;
        let result = vat.run(&laser, &process.schedule(), &stops, &mut |t, stop, vat| {
            let (mut ca, mut rho) = (0.0, 0.0);
            for q in 0..vat.len() {
                let r = vat.rho(q);
                ca += values.jxw[q] * law.chain_ratio(r);
                rho += values.jxw[q] * r;
            }
            if t > 0.0 {
                history.rows.push(vec![t, t / t_c, ca / volume, rho / volume]);
            }
            if let (Some(i), true) = (stop, fields) {
                vat.light.intensity_nodes(&laser, t, &mut nodal)?;
                let rho_q: Vec<f64> = (0..vat.len()).map(|q| vat.rho(q)).collect();
                snapshots.push(Snapshot {
                    label: labels.get(i).cloned().unwrap_or_else(|| format!("stop_{i}")),
                    at: t,
                    displacement: vec![0.0; 2 * mesh.n_nodes()],
                    point_fields: vec![("I".into(), nodal.clone())],
                    cell_fields: vec![
                        ("rho".into(), cell_average(&values, |k| rho_q[k])),
                        ("c_a_ratio".into(), cell_average(&values, |k| law.chain_ratio(rho_q[k]))),
                        ("G_ratio".into(), cell_average(&values, |k| law.stiffness(rho_q[k]).g / law.g_bar)),
                    ],
                    caption: captions.get(i).cloned().unwrap_or_default(),
                });
            }
            Ok(())
        });
        if let Err(e) = result {
            return Ok(SceneOutput::failed(report_from(
                &vat.stats,
                vat.time,
                Status::Failed(ReasonClass::CureUnresolved, e),
            )));
        }
        let rho: Vec<f64> = (0..vat.len()).map(|q| vat.rho(q)).collect();
        let field = CureField::from_rho(rho, &law, &values.jxw);
        let (xc, profile, cure_depth) = depth_profile(&values, &field, &law, w, h);
        let mut scalars = BTreeMap::new();
        let mean = |f: &dyn Fn(usize) -> f64| (0..field.rho.len()).map(|k| values.jxw[k] * f(k)).sum::<f64>() / volume;
        scalars.insert("mean_G_ratio".into(), mean(&|k| field.g[k] / law.g_bar));
        scalars.insert("mean_c_a_ratio".into(), mean(&|k| law.chain_ratio(field.rho[k])));
        scalars.insert("mean_c_a".into(), mean(&|k| law.chain_density(field.rho[k])));
        scalars.insert("mean_rho".into(), mean(&|k| field.rho[k]));
        // Never −0.0 (a sum of zero volumes can carry the sign).
        scalars
            .insert("uncured_fraction".into(), if field.uncured_fraction > 0.0 { field.uncured_fraction } else { 0.0 });
        scalars.insert("profile_x".into(), xc);
        scalars.insert("cure_depth".into(), cure_depth);
        // Below the deepest point of the column everything counts as uncured once the gel
        // front is inside the column.
        let all_cured = profile.rows.iter().all(|r| r[2] > law.rho_gel);
        scalars.insert("uncured_depth".into(), if all_cured { 0.0 } else { h - cure_depth });
        scalars.insert("Gamma".into(), laser.energy());
        scalars.insert("Gamma_asymptotic".into(), laser.energy_asymptotic());
        scalars.insert("t_c".into(), t_c);
        scalars.insert("light_recomputations".into(), vat.light.recomputations() as f64);
        scalars.insert("macro_steps".into(), vat.macro_steps as f64);
        let plots = vec![
            depth_profile_plot(format!(
                "Chain density, stiffness and cure through the depth at x = {:.2} mm",
                xc * 1e3
            )),
            PlotSpec {
                file: "history.png".into(),
                title: "Mean chain density and cure during the process".into(),
                curve: "history".into(),
                x: "t_star".into(),
                y: vec!["mean_c_a_ratio".into(), "mean_rho".into()],
                shape: false,
                x_axis: Quantity::ratio("time over curing time t/t_c"),
                y_axis: Quantity::ratio("C_a/C̄_a, ρ"),
                legend: vec!["mean chain density C_a/C̄_a".into(), "mean degree of cure ρ".into()],
            },
        ];
        // The single pass is a stack of one layer.
        let mut layer_table = Curve::new("layers", LAYER_COLUMNS);
        layer_table.rows.push(vec![
            1.0,
            h,
            scalars["mean_rho"],
            scalars["mean_c_a_ratio"],
            scalars["mean_G_ratio"],
            scalars["uncured_fraction"],
            laser.energy(),
        ]);
        Ok(SceneOutput {
            arrays: Vec::new(),
            scalars,
            curves: vec![profile, history, layer_table],
            mesh: Some(mesh),
            snapshots,
            report: report_from(&vat.stats, vat.time, Status::Ok),
            plots,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::process::kinetics::{ImplicitSettings, Integrator, Stats, integrate_point};
    use crate::process::laser::Surface;
    use crate::process::vat::cure_part;

    fn params(over: &[(&str, &str)]) -> Params {
        let specs = PhotoCure.specs();
        let mut p = Params::defaults(&specs);
        for (k, v) in over {
            p.set_literal(&specs, k, v).unwrap();
        }
        p
    }

    /// The uncured-zone depth equals the depth at which an independent point-kinetics
    /// calculation, under the exact light history of that depth in the profile column,
    /// ends exactly at the gel point.
    #[test]
    fn uncured_depth_matches_point_kinetics_at_the_gel_dose() {
        let p = params(&[]);
        let out = PhotoCure.run(&p).unwrap();
        assert!(out.report.ok(), "{:?}", out.report.status);
        let (x, d_scene) = (out.scalars["profile_x"], out.scalars["cure_depth"]);
        let h = 0.01;
        assert!(d_scene > 0.5 * h && d_scene < h, "the thesis setup leaves an uncured bottom layer: {d_scene}");
        assert!((out.scalars["uncured_depth"] - (h - d_scene)).abs() < 1e-15);
        let process = ProcessParams::from_params(&p, 0.03).unwrap();
        let laser = process.laser;
        let tight = Integrator::Implicit(ImplicitSettings::new(1e-9, laser.transit_time() / 8.0));
        let rho_end = |d: f64| {
            let att = (-600.0 * d).exp();
            let mut st = Stats::default();
            let y = integrate_point(
                &process.kinetics,
                |t| laser.intensity(x, t) * att,
                &[laser.end_time()],
                &tight,
                &mut st,
            )
            .unwrap()[0];
            process.kinetics.rho(&y)
        };
        let (mut lo, mut hi) = (0.0, h);
        assert!(rho_end(lo) > 0.1 && rho_end(hi) < 0.1);
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if rho_end(mid) > 0.1 { lo = mid } else { hi = mid }
        }
        let d_ref = 0.5 * (lo + hi);
        // The scene interpolates ρ linearly between Gauss points ~0.5 mm apart; near the
        // front ρ(d) is close to exponential with rate α ≲ A = 600 1/m, so the crossing
        // moves by at most α Δ²/8 ≈ 0.03 mm.
        println!("cure depth: scene {:.5} mm, point kinetics {:.5} mm", d_scene * 1e3, d_ref * 1e3);
        assert!((d_scene - d_ref).abs() < 5e-5, "scene {d_scene} vs reference {d_ref}");
        // Γ: the closed form of the laser module, and the cure is non-trivial.
        assert!((out.scalars["Gamma"] - laser.energy()).abs() < 1e-12 * laser.energy());
        assert!(out.scalars["mean_G_ratio"] > 0.1 && out.scalars["mean_G_ratio"] < 1.0);
        assert_eq!(out.scalars["light_recomputations"], 1.0);
        assert_eq!(out.snapshots.len(), 2);
    }

    #[test]
    fn slower_scan_cures_more_and_absorbance_orders_the_maps() {
        let base = PhotoCure.run(&params(&[])).unwrap();
        let slow = PhotoCure.run(&params(&[("laser.speed", "\"0.1 mm/s\"")])).unwrap();
        assert!(slow.scalars["mean_c_a_ratio"] > base.scalars["mean_c_a_ratio"]);
        assert!(slow.scalars["cure_depth"] >= base.scalars["cure_depth"]);
        assert!((slow.scalars["Gamma"] / base.scalars["Gamma"] - 10.0).abs() < 1e-12);
        // Thesis sect. 5.5.1.3: A = 600 cures most, A = 2400 least, the variable case between.
        let high = PhotoCure.run(&params(&[("absorbance.a", "\"2400 1/m\"")])).unwrap();
        let var = PhotoCure.run(&params(&[("absorbance.case", "\"variable\"")])).unwrap();
        assert!(var.report.ok(), "{:?}", var.report.status);
        let m = |o: &SceneOutput| o.scalars["mean_c_a_ratio"];
        assert!(m(&base) > m(&var) && m(&var) > m(&high), "{} {} {}", m(&base), m(&var), m(&high));
        assert!(var.scalars["light_recomputations"] > var.scalars["macro_steps"]);
    }

    #[test]
    fn fe_light_and_explicit_kinetics_run_and_explicit_failure_is_a_status() {
        let fe = PhotoCure.run(&params(&[("light.solver", "\"fe\"")])).unwrap();
        assert!(fe.report.ok(), "{:?}", fe.report.status);
        let fe_small_q = PhotoCure.run(&params(&[("light.solver", "\"fe\""), ("light.q", "0.02")])).unwrap();
        let ex = PhotoCure.run(&params(&[])).unwrap();
        // The artificial diffusion Q h_e carries light deeper (decay rate ≈ A(1 − Q h_e A)):
        // on 1 mm cells with Q = 0.1 that is +6 % in the exponent, so FE over-predicts cure,
        // less so with a smaller Q.
        let m = |o: &SceneOutput| o.scalars["mean_c_a_ratio"];
        let (a, a2, b) = (m(&fe), m(&fe_small_q), m(&ex));
        assert!(a > b && a < 1.15 * b, "FE {a} vs exact {b}");
        assert!((a2 - b).abs() < (a - b).abs(), "Q = 0.02: {a2}, Q = 0.1: {a}, exact {b}");
        let coarse = PhotoCure
            .run(&params(&[
                ("kinetics.integrator", "\"explicit\""),
                ("kinetics.dt_explicit", "\"1 s\""),
                ("time.steps_per_spot", "1"),
            ]))
            .unwrap();
        match &coarse.report.status {
            Status::Failed(_, r) => assert!(r.contains("explicit Euler"), "{r}"),
            Status::Ok => panic!("explicit Euler at 1 s must fail (Δt · 2 m k_t C_R > 1 under the spot)"),
        }
        let fine = PhotoCure.run(&params(&[("kinetics.integrator", "\"explicit\"")])).unwrap();
        assert!(fine.report.ok(), "{:?}", fine.report.status);
        let (c, d) = (fine.scalars["mean_c_a_ratio"], ex.scalars["mean_c_a_ratio"]);
        assert!((c - d).abs() < 1e-2 * d, "explicit {c} vs implicit {d}");
    }

    #[test]
    fn cure_part_reproduces_the_scene_field() {
        let p = params(&[]);
        let process = ProcessParams::from_params(&p, 0.03).unwrap();
        let mesh = vat_mesh(0.03, 0.01, 30, 10, Order::Linear);
        let values = ElementValues::new(&mesh, &Quadrature::for_order(Order::Linear)).unwrap();
        let f = cure_part(&mesh, &values, &process).unwrap();
        assert_eq!(f.g.len(), values.xq.len());
        for k in 0..f.g.len() {
            let s = process.cure.stiffness(f.rho[k]);
            assert_eq!((f.g[k], f.uncured[k]), (s.g, s.uncured));
        }
        assert!(f.uncured.iter().any(|u| *u) && f.uncured.iter().any(|u| !*u));
        let out = PhotoCure.run(&p).unwrap();
        assert!((f.uncured_fraction - out.scalars["uncured_fraction"]).abs() < 1e-15);
    }

    #[test]
    fn bad_process_inputs_are_rejected() {
        let specs = PhotoCure.specs();
        let mut p = Params::defaults(&specs);
        for (key, v, range) in [
            ("laser.speed", toml::Value::String("0 mm/s".into()), "(0, 1) m/s"),
            ("laser.intensity", toml::Value::String("-10 W/m2".into()), "(0, 1000000) W/m2"),
            ("cure.rho_gel", toml::Value::Float(1.0), "(0, 1)"),
            ("cure.rho_gel", toml::Value::Float(0.0), "(0, 1)"),
            ("resin.c_m0", toml::Value::String("-3000 mol/m3".into()), "(0, 1000000) mol/m3"),
            ("kinetics.k_p", toml::Value::String("-0.21 m3/(mol s)".into()), "[0, 1000000000000] m3/(mol s)"),
            ("absorbance.a", toml::Value::String("-600 1/m".into()), "[0, 10000000] 1/m"),
            ("laser.speed", toml::Value::Float(1e-3), "no unit"),
        ] {
            let shown = v.to_string();
            let e = p.set(&specs, key, v).unwrap_err();
            assert!(e.contains(key) && e.contains(&shown) && e.contains(range), "{e}");
        }
    }

    /// The shipped configs parse and state the thesis defaults the scenes declare.
    #[test]
    fn shipped_configs_parse_to_the_declared_defaults() {
        for (file, scene) in [("photo_cure.toml", "photo_cure"), ("photo_point.toml", "photo_point")] {
            let path = format!("{}/configs/{file}", env!("CARGO_MANIFEST_DIR"));
            let text = std::fs::read_to_string(&path).unwrap();
            let (sc, p) = crate::scene::parse_config(&text).unwrap_or_else(|e| panic!("{path}: {e}"));
            assert_eq!(sc.name(), scene);
            let defaults = Params::defaults(&sc.specs());
            for (k, v) in &p.values {
                assert_eq!(Some(v), defaults.values.get(k), "{file}: {k}");
            }
        }
    }
}
