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
//! **Minimiser** (Eqs. 5.25–5.27): modified Newton with a line search, projected onto the
//! box. Gradient d and Hessian H̃ are central finite differences of the forward model
//! (7 evaluations per iterate, run in parallel; near a face the stencil is shifted inward,
//! so the derivatives there are those one step inside). H̃ is made positive definite by
//! replacing its eigenvalues λ with max(|λ|, 1e-6 max|λ|); the direction is
//! p = −H̃⁻¹ d over the free coordinates (a coordinate on a face whose gradient points out
//! of the box is held). The update is ξ ← P(ξ + γ p) — along p: the printed Eq. 5.27 steps
//! along d, which contradicts the text around it — with γ = 1, ½, ¼, … until the Armijo
//! condition h(new) ≤ h(ξ) + 1e-4 d·(new − ξ) holds (the thesis only asks for a decrease).
//! Without a Newton decrease the steepest-descent direction is tried; without either the
//! search stops ("stalled"). Converged: projected-gradient norm ‖P(ξ − d) − ξ‖ below
//! `optimize.tolerance`, or a step shorter than 1e-4.
//!
//! The forward model does not depend on the weight, so evaluations are cached and shared
//! by the map and every weight's search.

use crate::fe::element::ElementValues;
use crate::fe::mesh::Mesh;
use crate::fe::stepping::{SolveReport, Status};
use crate::params::{Kind, Params, Spec, Unit, Value};
use crate::process::vat::cure_part;
use crate::scene::photo::mech::{
    LoadCase, Part, PartField, mechanics_process_specs, part_from, part_specs, process_at, relaxation_ratio,
    uniform_field,
};
use crate::scene::{Curve, OutputDecl, PlotSpec, Scene, SceneOutput, Snapshot};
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

/// Settings of the projected modified Newton search.
#[derive(Clone, Copy, Debug)]
pub struct Search {
    pub max_iterations: usize,
    /// Finite-difference step in normalised coordinates.
    pub fd_step: f64,
    /// Projected-gradient norm at convergence.
    pub tolerance: f64,
    pub max_halvings: usize,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Iterate {
    pub x: [f64; 2],
    pub h: f64,
    /// Projected-gradient norm at x (NaN for the last iterate when the search stopped before
    /// differentiating there: reported as the previous value).
    pub grad_norm: f64,
}

/// How a search ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    Gradient,
    Step,
    Stalled,
    MaxIterations,
}

impl Stop {
    /// The reason as the number the `optima` table stores in its `stop` column (tables
    /// hold numbers only): 0 iteration limit, 1 gradient, 2 step, 3 stalled.
    pub fn table_value(&self) -> f64 {
        match self {
            Stop::Gradient => 1.0,
            Stop::Step => 2.0,
            Stop::Stalled => 3.0,
            Stop::MaxIterations => 0.0,
        }
    }
}

#[derive(Clone, Debug)]
pub struct SearchResult {
    pub path: Vec<Iterate>,
    pub stop: Stop,
}

/// The objective on a batch of design points (`Err` only for inputs that cannot run).
pub type BatchObjective<'a> = dyn Fn(&[[f64; 2]]) -> Result<Vec<f64>, String> + Sync + 'a;

fn clamp01(x: [f64; 2]) -> [f64; 2] {
    [x[0].clamp(0.0, 1.0), x[1].clamp(0.0, 1.0)]
}

/// Finite-difference gradient and Hessian of `h` at x.
///
/// Inside the box: central differences on the 7-point [`stencil`] (shifted inward by up
/// to one step near a face). On a face, the derivative across it is first probed one-sided
/// (one point inward); when it points out of the box that coordinate is held by the
/// search, and only the derivatives along the face are needed, taken on the face itself
/// (central, 2 more points): the optimum of this problem lies on the slow-scan face, and a
/// stencil shifted off it sees a different slope there (Γ ∝ 1/v changes by ~2 across it).
fn derivatives(h: &BatchObjective, x: [f64; 2], s: f64) -> Result<([f64; 2], [[f64; 2]; 2]), String> {
    let on_face = [x[0] <= 0.0 || x[0] >= 1.0, x[1] <= 0.0 || x[1] >= 1.0];
    if on_face[0] || on_face[1] {
        let inward = |i: usize| if x[i] <= 0.0 { 1.0 } else { -1.0 };
        let mut pts = vec![x];
        for i in 0..2 {
            if on_face[i] {
                let mut y = x;
                y[i] += inward(i) * s;
                pts.push(y);
            }
        }
        let f = h(&pts)?;
        let mut g = [0.0; 2];
        let mut k = 1;
        let mut held = [false; 2];
        for i in 0..2 {
            if on_face[i] {
                g[i] = (f[k] - f[0]) / (inward(i) * s);
                held[i] = g[i] * inward(i) > 0.0;
                k += 1;
            }
        }
        if held == on_face {
            let mut hm = [[0.0; 2]; 2];
            for j in (0..2).filter(|&j| !held[j]) {
                let cj = x[j].clamp(s, 1.0 - s);
                let (mut a, mut b, mut c) = (x, x, x);
                a[j] = cj - s;
                b[j] = cj;
                c[j] = cj + s;
                let fj = h(&[a, b, c])?;
                g[j] = (fj[2] - fj[0]) / (2.0 * s);
                hm[j][j] = (fj[2] - 2.0 * fj[1] + fj[0]) / (s * s);
            }
            return Ok((g, hm));
        }
    }
    let f = h(&stencil(x, s))?;
    let g = [(f[1] - f[2]) / (2.0 * s), (f[3] - f[4]) / (2.0 * s)];
    let h11 = (f[1] - 2.0 * f[0] + f[2]) / (s * s);
    let h22 = (f[3] - 2.0 * f[0] + f[4]) / (s * s);
    let h12 = (f[5] + f[6] - f[1] - f[2] - f[3] - f[4] + 2.0 * f[0]) / (2.0 * s * s);
    Ok((g, [[h11, h12], [h12, h22]]))
}

/// p = −H̃⁻¹ d on the free coordinates, H̃ with eigenvalues max(|λ|, 1e-6 max|λ|).
fn newton_direction(g: [f64; 2], hm: [[f64; 2]; 2], free: [bool; 2]) -> [f64; 2] {
    match free {
        [true, true] => {
            let (a, b, d) = (hm[0][0], hm[0][1], hm[1][1]);
            let mean = 0.5 * (a + d);
            let r = (0.25 * (a - d) * (a - d) + b * b).sqrt();
            let (l1, l2) = (mean + r, mean - r);
            // Eigenvector of l1: (b, l1 − a), or the axis when H is diagonal.
            let v1 = if r > 1e-14 * (a.abs() + d.abs() + b.abs()) {
                let (x, y) = if (l1 - a).abs() > (l1 - d).abs() { (b, l1 - a) } else { (l1 - d, b) };
                let n = (x * x + y * y).sqrt();
                [x / n, y / n]
            } else {
                [1.0, 0.0]
            };
            let v2 = [-v1[1], v1[0]];
            let floor = (1e-6 * l1.abs().max(l2.abs())).max(1e-12);
            let (m1, m2) = (l1.abs().max(floor), l2.abs().max(floor));
            let (c1, c2) = ((v1[0] * g[0] + v1[1] * g[1]) / m1, (v2[0] * g[0] + v2[1] * g[1]) / m2);
            [-(c1 * v1[0] + c2 * v2[0]), -(c1 * v1[1] + c2 * v2[1])]
        }
        [true, false] => [-g[0] / hm[0][0].abs().max(1e-12), 0.0],
        [false, true] => [0.0, -g[1] / hm[1][1].abs().max(1e-12)],
        [false, false] => [0.0, 0.0],
    }
}

/// Projected modified Newton with line search from `start` (module docs). `h` evaluates
/// a batch of points; `Err` aborts the search (input errors only).
///
/// When neither direction gives a decrease the finite-difference step is cut by 4 (once)
/// before the search is declared stalled: near the slow-scan face Γ ∝ 1/v
/// changes by a factor ~2 across one stencil, and the coarse derivatives there can point
/// the wrong way.
pub fn minimise(h: &BatchObjective, start: [f64; 2], set: &Search) -> Result<SearchResult, String> {
    let mut x = clamp01(start);
    let mut hx = h(&[x])?[0];
    let mut path: Vec<Iterate> = Vec::new();
    let mut s = set.fd_step;
    let mut refinements = 0;
    let mut k = 0;
    while k < set.max_iterations {
        let (g, hm) = derivatives(h, x, s)?;
        let pg = clamp01([x[0] - g[0], x[1] - g[1]]);
        let pg_norm = ((pg[0] - x[0]).powi(2) + (pg[1] - x[1]).powi(2)).sqrt();
        match path.last_mut() {
            Some(last) if last.x == x => last.grad_norm = pg_norm,
            _ => path.push(Iterate { x, h: hx, grad_norm: pg_norm }),
        }
        if pg_norm < set.tolerance {
            return Ok(SearchResult { path, stop: Stop::Gradient });
        }
        let free = [
            !((x[0] <= 0.0 && g[0] > 0.0) || (x[0] >= 1.0 && g[0] < 0.0)),
            !((x[1] <= 0.0 && g[1] > 0.0) || (x[1] >= 1.0 && g[1] < 0.0)),
        ];
        let mask = |p: [f64; 2]| [if free[0] { p[0] } else { 0.0 }, if free[1] { p[1] } else { 0.0 }];
        let mut p = newton_direction(g, hm, free);
        if g[0] * p[0] + g[1] * p[1] >= 0.0 {
            p = mask([-g[0], -g[1]]);
        }
        let steepest = mask([-g[0], -g[1]]);
        let mut accepted = None;
        'dirs: for dir in [p, steepest] {
            // The box has unit size: a longer step only moves along a face.
            let len = dir[0].abs().max(dir[1].abs());
            let dir = if len > 1.0 { [dir[0] / len, dir[1] / len] } else { dir };
            let trials: Vec<([f64; 2], [f64; 2])> = (0..=set.max_halvings)
                .map(|j| {
                    let gam = 0.5f64.powi(j as i32);
                    let y = clamp01([x[0] + gam * dir[0], x[1] + gam * dir[1]]);
                    (y, [y[0] - x[0], y[1] - x[1]])
                })
                .take_while(|(_, dx)| dx[0].abs().max(dx[1].abs()) >= 1e-12)
                .collect();
            for (y, dx) in trials {
                let hy = h(&[y])?[0];
                if hy <= hx + 1e-4 * (g[0] * dx[0] + g[1] * dx[1]) {
                    accepted = Some((y, hy));
                    break 'dirs;
                }
            }
        }
        let Some((y, hy)) = accepted else {
            if refinements < 1 {
                refinements += 1;
                s *= 0.25;
                continue;
            }
            return Ok(SearchResult { path, stop: Stop::Stalled });
        };
        let step = ((y[0] - x[0]).powi(2) + (y[1] - x[1]).powi(2)).sqrt();
        x = y;
        hx = hy;
        k += 1;
        if step < 1e-4 {
            path.push(Iterate { x, h: hx, grad_norm: pg_norm });
            return Ok(SearchResult { path, stop: Stop::Step });
        }
    }
    let (g, _) = derivatives(h, x, s)?;
    let pg = clamp01([x[0] - g[0], x[1] - g[1]]);
    let pg_norm = ((pg[0] - x[0]).powi(2) + (pg[1] - x[1]).powi(2)).sqrt();
    path.push(Iterate { x, h: hx, grad_norm: pg_norm });
    let stop = if pg_norm < set.tolerance { Stop::Gradient } else { Stop::MaxIterations };
    Ok(SearchResult { path, stop })
}

/// The 7-point stencil [`derivatives`] evaluates about x.
fn stencil(x: [f64; 2], s: f64) -> [[f64; 2]; 7] {
    let c = [x[0].clamp(s, 1.0 - s), x[1].clamp(s, 1.0 - s)];
    [
        c,
        [c[0] + s, c[1]],
        [c[0] - s, c[1]],
        [c[0], c[1] + s],
        [c[0], c[1] - s],
        [c[0] + s, c[1] + s],
        [c[0] - s, c[1] - s],
    ]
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
    pub fn solve(&self, x: [f64; 2]) -> Result<Option<(PartField, crate::scene::photo::mech::Loaded)>, String> {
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
        let done: Vec<([f64; 2], ForwardEval)> =
            todo.par_iter().map(|x| self.eval_one(*x).map(|e| (*x, e))).collect::<Result<Vec<_>, String>>()?;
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
            part_specs(LoadCase::Tension).into_iter().filter(|s| !s.key.starts_with("cure.")).collect();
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
            mechanics_process_specs().into_iter().filter(|s| s.key != "laser.speed" && s.key != "laser.intensity"),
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
        crate::scene::photo::mech::mech_preset(level, [(6, 2), (15, 5)])
    }
    fn headline(&self) -> crate::scene::Headline {
        crate::scene::Headline::Scalar("h_opt")
    }
    fn run(&self, p: &Params) -> Result<SceneOutput, String> {
        let part = part_from(p, LoadCase::Tension)?;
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
            if let Status::Failed(why) = &r.status {
                r.status = Status::Failed(format!("fully cured reference: {why}"));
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
        let paths: Vec<SearchResult> = weights
            .par_iter()
            .map(|&a| {
                let h = |xs: &[[f64; 2]]| -> Result<Vec<f64>, String> {
                    Ok(fwd.eval(xs)?.iter().map(|e| objective.value(e, a)).collect())
                };
                minimise(&h, start, &search)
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
                "{} search paths in (v′, I′_m) from ({}, {})",
                if objective == Objective::H1 { "h_1a" } else { "h_2β" },
                start[0],
                start[1]
            ),
            curve: "path_plot".into(),
            x: String::new(),
            y: pcols,
            shape: true,
        }];
        let mut curves = vec![map, path_c, optima.clone(), pp];
        // Objective maps as families of lines h(v′) at fixed I′_m, one picture per weight.
        for (a, label) in weights.iter().zip(&wl) {
            let mut c = Curve::new(&format!("map_a{label}"), &[]);
            let mut cc = vec!["v_prime".to_string()];
            cc.extend((0..n).map(|j| format!("Ip={}", fmt_w(j as f64 / (n - 1) as f64))));
            c.columns = cc.clone();
            for i in 0..n {
                let mut row = vec![i as f64 / (n - 1) as f64];
                row.extend((0..n).map(|j| objective.value(&evals[j * n + i], *a)));
                c.rows.push(row);
            }
            plots.push(PlotSpec {
                file: format!("map_a{label}.png"),
                title: format!("objective, weight {label}: h vs v′ at fixed I′_m"),
                curve: c.name.clone(),
                x: "v_prime".into(),
                y: cc[1..].to_vec(),
                shape: false,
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
                });
                mesh_out = Some(body);
            }
        }
        s.insert("forward_evaluations".into(), fwd.evaluations() as f64);
        s.insert("forward_failures".into(), fwd.failures() as f64);
        let mut report = SolveReport::new(0.0);
        report.steps = fwd.evaluations();
        report.reached = 1.0;
        Ok(SceneOutput { scalars: s, curves, mesh: mesh_out, snapshots, report, plots })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn batch(f: impl Fn([f64; 2]) -> f64) -> impl Fn(&[[f64; 2]]) -> Result<Vec<f64>, String> {
        move |xs: &[[f64; 2]]| Ok(xs.iter().map(|x| f(*x)).collect())
    }

    fn settings() -> Search {
        Search { max_iterations: 50, fd_step: 1e-3, tolerance: 1e-8, max_halvings: 30 }
    }

    /// A rotated, anisotropic quadratic with its minimum inside the box: Newton with exact
    /// (FD of a quadratic is exact up to round-off) derivatives lands on it in one step.
    #[test]
    fn interior_quadratic_minimum_in_one_newton_step() {
        let m = [0.3, 0.7];
        let f = batch(move |x| {
            let (a, b) = (x[0] - m[0], x[1] - m[1]);
            3.0 * a * a + 2.0 * a * b + 0.5 * b * b
        });
        let r = minimise(&f, [0.5, 0.5], &settings()).unwrap();
        let x = r.path.last().unwrap().x;
        assert!((x[0] - m[0]).abs() < 1e-6 && (x[1] - m[1]).abs() < 1e-6, "{x:?}");
        assert_eq!(r.path.len(), 2, "{:?}", r.path);
        assert_eq!(r.stop, Stop::Gradient);
    }

    /// Minimum outside the box: the projected search stops on the face at the minimiser of
    /// the function restricted to it (KKT point), found analytically.
    #[test]
    fn minimum_outside_the_box_lands_on_the_face() {
        // f = (x − 1.4)² + (y − 0.2)² + x y: on x = 1 the minimiser is y = 0.2 − 0.5 = −0.3 → 0.
        // Check x = 1 is optimal there: ∂f/∂x = 2(1 − 1.4) + 0 = −0.8 < 0 (pushes out).
        let f = batch(|x| (x[0] - 1.4).powi(2) + (x[1] - 0.2).powi(2) + x[0] * x[1]);
        let r = minimise(&f, [0.5, 0.5], &settings()).unwrap();
        let x = r.path.last().unwrap().x;
        assert!((x[0] - 1.0).abs() < 1e-9 && x[1].abs() < 1e-9, "{x:?} after {:?}", r.stop);
        // Rosenbrock-like non-convex valley: the modified Hessian keeps every step a descent.
        let f = batch(|x| 10.0 * (x[1] - x[0] * x[0]).powi(2) + (0.6 - x[0]).powi(2));
        let r = minimise(&f, [0.05, 0.9], &settings()).unwrap();
        let x = r.path.last().unwrap().x;
        assert!((x[0] - 0.6).abs() < 1e-4 && (x[1] - 0.36).abs() < 1e-4, "{x:?} after {:?}", r.stop);
        for w in r.path.windows(2) {
            assert!(w[1].h <= w[0].h, "h increased: {:?}", r.path);
        }
    }

    /// Indefinite Hessian: eigenvalue modification turns the saddle direction into descent.
    #[test]
    fn modified_direction_is_descent_for_indefinite_hessian() {
        let g = [0.3, -0.4];
        let hm = [[1.0, 2.0], [2.0, -1.0]];
        let p = newton_direction(g, hm, [true, true]);
        assert!(g[0] * p[0] + g[1] * p[1] < 0.0, "{p:?}");
        // For a positive definite H it is exactly −H⁻¹g.
        let hm = [[2.0, 0.5], [0.5, 1.0]];
        let p = newton_direction(g, hm, [true, true]);
        let det = 2.0 - 0.25;
        let exact = [-(1.0 * g[0] - 0.5 * g[1]) / det, -(-0.5 * g[0] + 2.0 * g[1]) / det];
        assert!((p[0] - exact[0]).abs() < 1e-12 && (p[1] - exact[1]).abs() < 1e-12, "{p:?} vs {exact:?}");
    }
}
