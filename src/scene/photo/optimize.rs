//! Process optimization (thesis sect. 5.3 and 5.5.2, docs/model.md §4.4): find the scan speed v
//! and peak intensity I_m that make the tension part of `photo_tension` as stiff as the
//! fully cured one at the least process energy.
//!
//! Objectives, with ξ = (v′, I′_m) the design normalised to [0, 1]²:
//!
//!   h_1a = (δ* − δ̄*)/δ* + a Γ/Γ_max                                        (Eq. 5.22)
//!   h_2β = [1 − ∫ c_a^(1/3) dV / (V c̄_a^(1/3))] + β Γ/Γ_max                 (Eq. 5.24)
//!
//! **Reading of δ* and δ̄*.** δ* is the horizontal displacement of the monitored point
//! (w, −h/2) of the part made with (v, I_m) under the target load (500 N); δ̄* is the
//! same displacement of the fully cured part (the thesis: "when the optimization problem is
//! aimed at minimizing the compliance … the target displacement can be assumed to be equal
//! to that of a fully-cured component"). The part is never stiffer than the fully cured
//! one, so δ′ = (δ* − δ̄*)/δ* ∈ [0, 1): 0 for a fully cured part, → 1 as the part softens.
//! A part that cannot carry the load (the solve fails) is infinitely compliant: δ′ = 1,
//! counted in `forward_failures` and marked `solved = 0` in the map.
//! Γ ∝ I_m/v exactly (Eq. 5.19–5.20 with s = vτ), so Γ_max = Γ(v_min, I_max).
//!
//! **Minimiser**: `optimize::box_newton` (projected modified Newton with a line search,
//! Eqs. 5.25–5.27, on the normalised box).
//!
//! The forward model does not depend on the weight, so evaluations are cached and shared
//! by the map and every weight's search.

use crate::fe::element::ElementValues;
use crate::fe::mesh::Mesh;
use crate::fe::stepping::{SolveReport, Status};
use crate::optimize::box_newton::{Search, SearchResult, clamp01, minimise, stencil};
use crate::params::{Kind, Params, Spec, Unit, Value};
use crate::process::vat::ProcessParams;
use crate::process::vat::cure_part;
use crate::scene::photo::part::{LoadCase, Part, PartField, process_at, relaxation_ratio, uniform_field};
use crate::scene::{Curve, OutputDecl, PlotSpec, Quantity, Scene, SceneOutput, Snapshot};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::sync::Mutex;

/// The design box in physical units: v in m/s, I_m in W/m².
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProcessBox {
    pub v_min: f64,
    pub v_max: f64,
    pub i_min: f64,
    pub i_max: f64,
}

impl ProcessBox {
    pub fn physical(&self, x: [f64; 2]) -> (f64, f64) {
        (self.v_min + x[0] * (self.v_max - self.v_min), self.i_min + x[1] * (self.i_max - self.i_min))
    }
}

/// The forward model at one design point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForwardEval {
    /// δ* (m); the fully cured value when the solve failed.
    pub delta: f64,
    pub delta_prime: f64,
    pub gamma_prime: f64,
    /// 1 − τ̃_r/τ̄_r.
    pub tau_prime: f64,
    pub solved: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Objective {
    H1,
    H2,
}

impl Objective {
    pub fn value(&self, e: &ForwardEval, weight: f64) -> f64 {
        let first = match self {
            Objective::H1 => e.delta_prime,
            Objective::H2 => e.tau_prime,
        };
        first + weight * e.gamma_prime
    }
}

/// The forward model with its cache.
pub struct Forward<'a> {
    pub part: &'a Part,
    pub params: &'a Params,
    pub mesh: Mesh,
    pub values: ElementValues,
    pub design: ProcessBox,
    pub delta_fc: f64,
    pub gamma_max: f64,
    cache: Mutex<BTreeMap<(u64, u64), ForwardEval>>,
}

impl<'a> Forward<'a> {
    pub fn new(part: &'a Part, params: &'a Params, design: ProcessBox) -> Result<(Self, SolveReport), String> {
        let mesh = part.mesh();
        let values = part.values(&mesh)?;
        let gamma_max = process_at(params, part.width, design.v_min, design.i_max)?.laser.energy();
        let fc = part.load(&uniform_field(part, 1.0, params.real("cure.gamma")), &[1.0])?;
        let delta_fc = fc.points.last().map_or(0.0, |lp| lp.u[0]);
        let f = Self { part, params, mesh, values, design, delta_fc, gamma_max, cache: Mutex::new(BTreeMap::new()) };
        Ok((f, fc.report))
    }

    /// Cured field and loaded part at x (for snapshots); `None` when the cure fails.
    pub fn solve(&self, x: [f64; 2]) -> Result<Option<(PartField, crate::scene::photo::part::Loaded)>, String> {
        let (v, i) = self.design.physical(x);
        let pr = process_at(self.params, self.part.width, v, i)?;
        let Ok(field) = cure_part(&self.mesh, &self.values, &pr).map(PartField::from) else { return Ok(None) };
        let loaded = self.part.load(&field, &[1.0])?;
        Ok(Some((field, loaded)))
    }

    fn eval_one(&self, x: [f64; 2]) -> Result<ForwardEval, String> {
        let (v, i) = self.design.physical(x);
        let pr = process_at(self.params, self.part.width, v, i)?;
        let gamma_prime = pr.laser.energy() / self.gamma_max;
        let failed =
            |tau_prime| ForwardEval { delta: self.delta_fc, delta_prime: 1.0, gamma_prime, tau_prime, solved: false };
        let field = match cure_part(&self.mesh, &self.values, &pr) {
            Ok(f) => PartField::from(f),
            Err(_) => return Ok(failed(1.0)),
        };
        let tau_prime = 1.0 - relaxation_ratio(&field, &self.values, self.part.g_bar);
        let loaded = self.part.load(&field, &[1.0])?;
        let delta = loaded.points.last().map_or(0.0, |lp| lp.u[0]);
        if !loaded.report.ok() || delta <= 0.0 {
            return Ok(failed(tau_prime));
        }
        Ok(ForwardEval { delta, delta_prime: (delta - self.delta_fc) / delta, gamma_prime, tau_prime, solved: true })
    }

    fn key(x: [f64; 2]) -> (u64, u64) {
        // Normalised to 1e-12 so stencil points computed two ways share an entry.
        let r = |v: f64| ((v * 1e12).round() / 1e12).to_bits();
        (r(x[0]), r(x[1]))
    }

    /// Evaluates a batch, the uncached points in parallel.
    pub fn eval(&self, xs: &[[f64; 2]]) -> Result<Vec<ForwardEval>, String> {
        let todo: Vec<[f64; 2]> = {
            let c = self.cache.lock().map_err(|_| "forward cache poisoned".to_string())?;
            let mut t: Vec<[f64; 2]> = xs.iter().copied().filter(|x| !c.contains_key(&Self::key(*x))).collect();
            t.sort_by(|a, b| Self::key(*a).cmp(&Self::key(*b)));
            t.dedup_by(|a, b| Self::key(*a) == Self::key(*b));
            t
        };
        // The forward runs count against the budget of the sample that asked for them.
        let budget = crate::budget::current();
        let done: Vec<([f64; 2], ForwardEval)> = todo
            .par_iter()
            .map(|x| crate::budget::within(&budget, || self.eval_one(*x).map(|e| (*x, e))))
            .collect::<Result<Vec<_>, String>>()?;
        let mut c = self.cache.lock().map_err(|_| "forward cache poisoned".to_string())?;
        for (x, e) in done {
            c.insert(Self::key(x), e);
        }
        xs.iter().map(|x| c.get(&Self::key(*x)).copied().ok_or_else(|| "forward cache miss".to_string())).collect()
    }

    pub fn evaluations(&self) -> usize {
        self.cache.lock().map_or(0, |c| c.len())
    }

    pub fn failures(&self) -> usize {
        self.cache.lock().map_or(0, |c| c.values().filter(|e| !e.solved).count())
    }
}

pub struct PhotoOptimize;

fn list_spec(key: &'static str, default: &[f64], min: f64, max: f64, doc: &'static str) -> Spec {
    Spec {
        key,
        kind: Kind::RealList { unit: Unit::None, min, max, open: false },
        default: Value::RealList(default.to_vec()),
        doc,
        assumed: false,
    }
}

fn fmt_w(a: f64) -> String {
    let s = format!("{a:.4}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

impl Scene for PhotoOptimize {
    fn name(&self) -> &'static str {
        "photo_optimize"
    }
    fn about(&self) -> &'static str {
        "optimal (v, I_m) of the tension part: min h_1a (Eq. 5.22) or h_2β (Eq. 5.24) by projected modified Newton; objective map"
    }
    fn specs(&self) -> Vec<Spec> {
        let mut s: Vec<Spec> =
            Part::specs(LoadCase::Tension).into_iter().filter(|s| !s.key.starts_with("cure.")).collect();
        s.extend([
            Spec::positive("design.v_min", Unit::Speed, 3.75e-5, 1.0, "smallest scan speed v_min"),
            Spec::positive("design.v_max", Unit::Speed, 1e-3, 1.0, "largest scan speed v_max"),
            Spec::positive("design.i_min", Unit::Intensity, 1.0, 1e6, "smallest peak intensity I_m,min"),
            Spec::positive("design.i_max", Unit::Intensity, 450.0, 1e6, "largest peak intensity I_m,max"),
            Spec::choice(
                "optimize.objective",
                &["h1", "h2"],
                "h1",
                "h1: compliance + energy (Eq. 5.22); h2: relaxation + energy (Eq. 5.24)",
            ),
            list_spec("optimize.weights", &[0.2, 1.0, 5.0, 10.0], 0.0, 1e6, "energy weights a (h1) or β (h2)"),
            list_spec("optimize.start", &[0.5, 0.5], 0.0, 1.0, "start (v′, I′_m) in the normalised box"),
            Spec::integer("optimize.max_iterations", 15, 1, 1000, "Newton iterations per weight"),
            Spec::real("optimize.fd_step", Unit::None, 0.03, 1e-4, 0.25, "finite-difference step (normalised)"),
            Spec::positive("optimize.tolerance", Unit::None, 1e-3, 1.0, "projected-gradient norm at convergence"),
            Spec::integer("map.points", 6, 2, 200, "objective map: points per axis (n × n forward runs)"),
            Spec::flag("output.fields", true, "VTU states and pictures of the optimal parts (one per weight)"),
        ]);
        // The cure keys except the process design variables, which the search sets.
        s.extend(
            ProcessParams::mechanics_specs()
                .into_iter()
                .filter(|s| s.key != "laser.speed" && s.key != "laser.intensity"),
        );
        // A coarser default than the single-part scenes: the search runs ~10² parts.
        for sp in s.iter_mut() {
            match sp.key {
                "mesh.cells_x" => sp.default = Value::Integer(8),
                "mesh.cells_y" => sp.default = Value::Integer(3),
                "solver.rel_tol" => sp.default = Value::Real(1e-8),
                "solver.initial_step" => sp.default = Value::Real(0.1),
                // δ moves by 3e-4 relative against 1e-3 and smoothly in (v, I_m), at half the cost.
                "kinetics.tolerance" => sp.default = Value::Real(1e-2),
                _ => {}
            }
        }
        s
    }
    fn outputs(&self) -> OutputDecl {
        OutputDecl {
            scalars: vec![
                "v_opt",
                "I_opt",
                "v_prime_opt",
                "I_prime_opt",
                "h_opt",
                "delta_prime_opt",
                "Gamma_prime_opt",
                "delta_fc",
                "Gamma_max",
                "forward_evaluations",
                "forward_failures",
            ],
            curves: vec![
                (
                    "optima",
                    vec!["weight", "v_prime", "I_prime", "v", "I_m", "h", "delta_prime", "Gamma_prime", "tau_prime"],
                ),
                ("map", vec!["v_prime", "I_prime", "delta_prime", "Gamma_prime", "tau_prime"]),
            ],
        }
    }
    fn preset(&self, level: crate::scene::Fidelity) -> crate::scene::Preset {
        crate::scene::photo::params::mech_preset(level, [(6, 2), (15, 5)])
    }
    fn headline(&self) -> crate::scene::Headline {
        crate::scene::Headline::Scalar("h_opt")
    }
    fn run(&self, p: &Params) -> Result<SceneOutput, String> {
        let part = Part::from_params(p, LoadCase::Tension)?;
        let design = ProcessBox {
            v_min: p.real("design.v_min"),
            v_max: p.real("design.v_max"),
            i_min: p.real("design.i_min"),
            i_max: p.real("design.i_max"),
        };
        if design.v_min >= design.v_max {
            return Err(format!(
                "key `design.v_min`: value {} m/s must be below design.v_max = {} m/s",
                design.v_min, design.v_max
            ));
        }
        if design.i_min >= design.i_max {
            return Err(format!(
                "key `design.i_min`: value {} W/m2 must be below design.i_max = {} W/m2",
                design.i_min, design.i_max
            ));
        }
        let weights = p.list("optimize.weights").to_vec();
        if weights.is_empty() {
            return Err("key `optimize.weights`: the list is empty; allowed a list of reals in [0, 1000000]".into());
        }
        let start = p.list("optimize.start");
        if start.len() != 2 {
            return Err(format!(
                "key `optimize.start`: value has {} entries; allowed a pair [v′, I′_m] in [0, 1]",
                start.len()
            ));
        }
        let start = [start[0], start[1]];
        let objective = if p.text("optimize.objective") == "h2" { Objective::H2 } else { Objective::H1 };
        let search = Search {
            max_iterations: p.integer("optimize.max_iterations") as usize,
            fd_step: p.real("optimize.fd_step"),
            tolerance: p.real("optimize.tolerance"),
            max_halvings: 6,
        };
        let (fwd, fc_report) = Forward::new(&part, p, design)?;
        if !fc_report.ok() {
            let mut r = fc_report;
            if let Status::Failed(class, why) = &r.status {
                r.status = Status::Failed(*class, format!("fully cured reference: {why}"));
            }
            return Ok(SceneOutput::failed(r));
        }

        // Objective map.
        let n = p.integer("map.points") as usize;
        let grid: Vec<[f64; 2]> =
            (0..n).flat_map(|j| (0..n).map(move |i| [i as f64 / (n - 1) as f64, j as f64 / (n - 1) as f64])).collect();
        let evals = fwd.eval(&grid)?;
        let wl: Vec<String> = weights.iter().map(|a| fmt_w(*a)).collect();
        let mut cols: Vec<String> =
            ["v_prime", "I_prime", "v", "I_m", "delta", "delta_prime", "Gamma_prime", "tau_prime", "solved"]
                .iter()
                .map(|s| s.to_string())
                .collect();
        cols.extend(wl.iter().map(|a| format!("h_a{a}")));
        let mut map = Curve::new("map", &[]);
        map.columns = cols;
        for (x, e) in grid.iter().zip(&evals) {
            let (v, i) = design.physical(*x);
            let mut row = vec![
                x[0],
                x[1],
                v,
                i,
                e.delta,
                e.delta_prime,
                e.gamma_prime,
                e.tau_prime,
                if e.solved { 1.0 } else { 0.0 },
            ];
            row.extend(weights.iter().map(|a| objective.value(e, *a)));
            map.rows.push(row);
        }

        // One search per weight.
        let mut path_c =
            Curve::new("path", &["weight", "iteration", "v_prime", "I_prime", "v", "I_m", "h", "grad_norm"]);
        let mut optima = Curve::new(
            "optima",
            &[
                "weight",
                "v_prime",
                "I_prime",
                "v",
                "I_m",
                "h",
                "delta_prime",
                "Gamma_prime",
                "tau_prime",
                "iterations",
                "stop",
            ],
        );
        // Every search starts with the same stencil: evaluate it once for all of them, then
        // run the searches side by side (results do not depend on the order).
        fwd.eval(&stencil(clamp01(start), search.fd_step))?;
        fwd.eval(&[clamp01(start)])?;
        let budget = crate::budget::current();
        let paths: Vec<SearchResult> = weights
            .par_iter()
            .map(|&a| {
                let h = |xs: &[[f64; 2]]| -> Result<Vec<f64>, String> {
                    Ok(fwd.eval(xs)?.iter().map(|e| objective.value(e, a)).collect())
                };
                crate::budget::within(&budget, || minimise(&h, start, &search))
            })
            .collect::<Result<Vec<_>, String>>()?;
        for (&a, r) in weights.iter().zip(&paths) {
            for (k, it) in r.path.iter().enumerate() {
                let (v, i) = design.physical(it.x);
                path_c.rows.push(vec![a, k as f64, it.x[0], it.x[1], v, i, it.h, it.grad_norm]);
            }
            let best = r.path[r.path.len() - 1];
            let e = fwd.eval(&[best.x])?[0];
            let (v, i) = design.physical(best.x);
            optima.rows.push(vec![
                a,
                best.x[0],
                best.x[1],
                v,
                i,
                best.h,
                e.delta_prime,
                e.gamma_prime,
                e.tau_prime,
                (r.path.len() - 1) as f64,
                r.stop.table_value(),
            ]);
        }

        // Picture of the paths: one x/y pair per weight, padded with its optimum so all
        // columns have the same length, plus the box.
        let len = paths.iter().map(|r| r.path.len()).max().unwrap_or(1).max(5);
        let mut pp = Curve::new("path_plot", &[]);
        let boxp = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0]];
        let mut pcols = vec!["x_box".to_string(), "y_box".to_string()];
        for a in &wl {
            pcols.push(format!("x_a={a}"));
            pcols.push(format!("y_a={a}"));
        }
        for k in 0..len {
            let b = boxp[k.min(4)];
            let mut row = vec![b[0], b[1]];
            for r in &paths {
                let it = r.path[k.min(r.path.len() - 1)];
                row.extend([it.x[0], it.x[1]]);
            }
            pp.rows.push(row);
        }
        pp.columns = pcols.clone();
        let mut plots = vec![PlotSpec {
            file: "paths.png".into(),
            title: format!(
                "Searches minimising {} in the normalised process plane from (v′, I′_m) = ({}, {})",
                if objective == Objective::H1 { "h_1a" } else { "h_2β" },
                start[0],
                start[1]
            ),
            curve: "path_plot".into(),
            x: String::new(),
            y: pcols,
            shape: true,
            x_axis: Quantity::ratio("normalised speed v′"),
            y_axis: Quantity::ratio("normalised intensity I′_m"),
            legend: std::iter::once("design box".to_string())
                .chain(wl.iter().map(|a| format!("weight a = {a}")))
                .collect(),
        }];
        let mut curves = vec![map, path_c, optima.clone(), pp];
        // Objective maps as families of lines h(v′) at fixed I′_m, one picture per weight.
        for (a, label) in weights.iter().zip(&wl) {
            let mut c = Curve::new(&format!("map_a{label}"), &[]);
            let mut cc = vec!["v_prime".to_string()];
            cc.extend((0..n).map(|j| format!("Ip={}", fmt_w(j as f64 / (n - 1) as f64))));
            let legend = (0..n).map(|j| format!("I′_m = {}", fmt_w(j as f64 / (n - 1) as f64))).collect();
            c.columns = cc.clone();
            for i in 0..n {
                let mut row = vec![i as f64 / (n - 1) as f64];
                row.extend((0..n).map(|j| objective.value(&evals[j * n + i], *a)));
                c.rows.push(row);
            }
            plots.push(PlotSpec {
                file: format!("map_a{label}.png"),
                title: format!("Objective at weight a = {label} along the speed, one line per intensity"),
                curve: c.name.clone(),
                x: "v_prime".into(),
                y: cc[1..].to_vec(),
                shape: false,
                x_axis: Quantity::ratio("normalised speed v′"),
                y_axis: Quantity::ratio("objective h"),
                legend,
            });
            curves.push(c);
        }

        let mut s = BTreeMap::new();
        let first = &optima.rows[0];
        for (k, name) in [
            (3, "v_opt"),
            (4, "I_opt"),
            (1, "v_prime_opt"),
            (2, "I_prime_opt"),
            (5, "h_opt"),
            (6, "delta_prime_opt"),
            (7, "Gamma_prime_opt"),
        ] {
            s.insert(name.to_string(), first[k]);
        }
        s.insert("delta_fc".into(), fwd.delta_fc);
        s.insert("Gamma_max".into(), fwd.gamma_max);
        // Chain density of the fully cured resin c̄_a = Ḡ/(k_B T), 1/m³: what the
        // c_a/c̄_a ratios of the optimal parts are relative to.
        s.insert(
            "c_a_bar".into(),
            p.real("cure.g_bar") / (crate::process::cure::K_B * (p.real("cure.temperature") + 273.15)),
        );

        let mut snapshots = Vec::new();
        let mut mesh_out = None;
        if p.flag("output.fields") {
            for (r, label) in paths.iter().zip(&wl) {
                let x = r.path[r.path.len() - 1].x;
                let Some((field, l)) = fwd.solve(x)? else { continue };
                let body = l.solid.mesh.clone();
                // Bar cells drawn as fully cured (1), not at their 1e3 × Ḡ.
                let ca = part.cell_field(
                    &body,
                    &fwd.values,
                    |k| if field.uncured[k] { 0.0 } else { field.g[k] / part.g_bar },
                    1.0,
                );
                let nn = body.n_nodes();
                let scale = if fwd.delta_fc != 0.0 { fwd.delta_fc } else { 1.0 };
                snapshots.push(Snapshot {
                    label: format!("optimum_a{label}"),
                    at: *weights.get(snapshots.len()).unwrap_or(&0.0),
                    displacement: l.solid.u.clone(),
                    point_fields: vec![(
                        "u_x_over_delta_fc".into(),
                        (0..nn).map(|k| l.solid.u[2 * k] / scale).collect(),
                    )],
                    cell_fields: vec![("c_a_ratio".into(), ca)],
                    caption: format!("the optimum for weight a = {label}"),
                });
                mesh_out = Some(body);
            }
        }
        s.insert("forward_evaluations".into(), fwd.evaluations() as f64);
        s.insert("forward_failures".into(), fwd.failures() as f64);
        let mut report = SolveReport::new(0.0);
        report.steps = fwd.evaluations();
        report.reached = 1.0;
        Ok(SceneOutput { arrays: Vec::new(), scalars: s, curves, mesh: mesh_out, snapshots, report, plots })
    }
}
