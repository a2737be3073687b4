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
//! **Uncured material** (ρ ≤ ρ_gel) carries the ersatz modulus G_min = `cure.g_min_ratio` Ḡ
//! (default 1e-4 here, not docs/model.md's 1e-6: see [`mechanics_process_specs`]).
//! The sample is flagged (`uncured_path` = 1) when no edge-connected chain of cured cells
//! joins the loaded cells to the clamped edge, i.e. when the load can only be carried
//! through ersatz material, and `load_point_uncured` = 1 when the force is applied to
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

use crate::fe::assembly::DofMapBuilder;
use crate::fe::element::{ElementValues, Quadrature};
use crate::fe::mesh::{Axis, Mesh, Order};
use crate::fe::newton::NewtonSettings;
use crate::fe::solid::{PointLoad, Solid};
use crate::fe::stepping::{SolveReport, Status, StepControl, march};
use crate::material::{ArrudaBoyce, Law, MooneyRivlin};
use crate::params::{Kind, Params, Spec, Unit, Value};
use crate::process::vat::gel_depth;
use crate::process::vat::{CureField, ProcessParams, cure_part};
use crate::scene::photo::cure::{cure_preset, process_from, process_specs, qp_column, vat_mesh};
use crate::scene::photo::point::report_from;
use crate::scene::{Curve, Fidelity, OutputDecl, PlotSpec, Preset, Scene, SceneOutput, Snapshot};
use std::collections::BTreeMap;

/// Constitutive law of the cured network, built from the local modulus G(X).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Network {
    /// Gaussian network: incompressible neo-Hookean.
    Gaussian,
    /// 8-chain (Arruda–Boyce) network, N Kuhn segments per chain, prefactor G.
    EightChain { n: f64 },
    /// Mooney–Rivlin with C2/C1 = `ratio` and small-strain modulus 2(C1 + C2) = G.
    MooneyRivlin { ratio: f64 },
}

impl Network {
    pub fn law(&self, g: f64) -> Result<Law, String> {
        match *self {
            Network::Gaussian => Ok(Law::neo_hookean(g)),
            Network::EightChain { n } => Ok(ArrudaBoyce::new(g, n)?.into()),
            Network::MooneyRivlin { ratio } => {
                let c1 = g / (2.0 * (1.0 + ratio));
                Ok(MooneyRivlin::new(c1, ratio * c1)?.into())
            }
        }
    }
}

/// How the right edge of the tension part is loaded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bar {
    /// A column of stiff cells (G = g_ratio Ḡ) of the given width: translates and rotates.
    Rigid { width: f64, g_ratio: f64 },
    /// All right-edge nodes share u_x; u_y free (a frictionless vertical guide).
    TieX,
    /// All right-edge nodes share u_x and u_y (a guided bar that cannot rotate).
    TieXY,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Loading {
    /// Clamped at x = 0, downward force at `point` (nearest node).
    Cantilever { point: [f64; 2] },
    /// Horizontal force on the bar at height `y`; x = 0 clamped, or a roller (u_x = 0,
    /// u_y = 0 at the bottom-left node only) when `roller`.
    Tension { y: f64, bar: Bar, roller: bool },
}

/// The part, its law, supports, load and solver settings: everything but the stiffness.
#[derive(Clone, Debug)]
pub struct Part {
    pub width: f64,
    pub height: f64,
    /// Out-of-plane thickness t.
    pub depth: f64,
    pub order: Order,
    pub cells: (usize, usize),
    pub network: Network,
    pub g_bar: f64,
    pub loading: Loading,
    /// Largest force, N (load factor 1).
    pub force: f64,
    pub newton: NewtonSettings,
    pub control: StepControl,
}

/// The stiffness of the part at its quadrature points (`[e][q]` of [`Part::mesh`]).
#[derive(Clone, Debug)]
pub struct PartField {
    pub rho: Vec<f64>,
    pub g: Vec<f64>,
    pub uncured: Vec<bool>,
    pub uncured_fraction: f64,
}

impl From<CureField> for PartField {
    fn from(f: CureField) -> Self {
        Self { rho: f.rho, g: f.g, uncured: f.uncured, uncured_fraction: f.uncured_fraction }
    }
}

/// One load level of a loaded part.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoadPoint {
    pub force: f64,
    /// Displacement of the monitored node.
    pub u: [f64; 2],
    /// Rotation of the right edge (chord of its end nodes), degrees, counter-clockwise.
    pub rotation_deg: f64,
}

pub struct Loaded {
    /// The unloaded state, then one entry per converged stop.
    pub points: Vec<LoadPoint>,
    pub report: SolveReport,
    pub solid: Solid,
    pub monitor: usize,
}

const PART: u32 = 0;
const BAR: u32 = 1;

impl Part {
    /// The cured part alone (the vat mesh), on which the cure field lives.
    pub fn mesh(&self) -> Mesh {
        vat_mesh(self.width, self.height, self.cells.0, self.cells.1, self.order)
    }

    pub fn values(&self, mesh: &Mesh) -> Result<ElementValues, String> {
        ElementValues::new(mesh, &Quadrature::for_order(self.order))
    }

    fn bar(&self) -> Option<(f64, f64)> {
        match self.loading {
            Loading::Tension { bar: Bar::Rigid { width, g_ratio }, .. } => Some((width, g_ratio)),
            _ => None,
        }
    }

    /// The loaded body: the part plus, for the rigid bar, one column of bar cells.
    pub fn body_mesh(&self) -> Mesh {
        let (nx, ny) = self.cells;
        let y = Axis::uniform(-self.height, 0.0, ny);
        match self.bar() {
            Some((bw, _)) => {
                Mesh::structured(&Axis::from_widths(0.0, &[self.width, bw], &[nx, 1]), &y, self.order, |ix, _| {
                    if ix == 0 { PART } else { BAR }
                })
            }
            None => self.mesh(),
        }
    }

    /// Index of body element `e` in the part mesh, `None` for bar cells.
    fn part_element(&self, body: &Mesh, e: usize) -> Option<usize> {
        let ncx = body.cells.0;
        let (cx, cy) = (e % ncx, e / ncx);
        (cx < self.cells.0).then_some(cy * self.cells.0 + cx)
    }

    /// Grid column (in the body mesh) of the part's right edge x = w.
    fn right_column(&self) -> usize {
        let st = if self.order == Order::Quadratic { 2 } else { 1 };
        self.cells.0 * st
    }

    fn load_target(&self) -> [f64; 2] {
        match self.loading {
            Loading::Cantilever { point } => point,
            Loading::Tension { y, .. } => [self.width, y],
        }
    }

    /// Closed boundary of the part (nodes, counter-clockwise from the bottom-left corner).
    pub fn outline(&self, body: &Mesh) -> Vec<usize> {
        let st = if self.order == Order::Quadratic { 2 } else { 1 };
        let (ix, jy) = (self.cells.0 * st, self.cells.1 * st);
        let mut v: Vec<usize> = (0..ix).map(|i| body.grid_node(i, 0)).collect();
        v.extend((0..jy).map(|j| body.grid_node(ix, j)));
        v.extend((1..=ix).rev().map(|i| body.grid_node(i, jy)));
        v.extend((1..=jy).rev().map(|j| body.grid_node(0, j)));
        v.push(body.grid_node(0, 0));
        v
    }

    /// Loads the part with stiffness `field` (per part quadrature point) through the load
    /// factors `stops` (increasing, last 1). Solver failures are in the report.
    pub fn load(&self, field: &PartField, stops: &[f64]) -> Result<Loaded, String> {
        let body = self.body_mesh();
        let nq = Quadrature::for_order(self.order).points.len();
        if field.g.len() != self.cells.0 * self.cells.1 * nq {
            return Err(format!(
                "stiffness field has {} values for {} points",
                field.g.len(),
                self.cells.0 * self.cells.1 * nq
            ));
        }
        let mut laws = Vec::with_capacity(body.n_elements() * nq);
        for e in 0..body.n_elements() {
            for q in 0..nq {
                let law = match self.part_element(&body, e) {
                    Some(pe) => self.network.law(field.g[pe * nq + q])?,
                    None => Law::neo_hookean(self.bar().map_or(1.0, |b| b.1) * self.g_bar),
                };
                laws.push(law);
            }
        }
        let mut b = DofMapBuilder::new(body.n_nodes(), 2);
        let left = body.side_nodes(crate::fe::mesh::Side::Left);
        let rc = self.right_column();
        let right: Vec<usize> = (0..body.grid.1).map(|j| body.grid_node(rc, j)).collect();
        let (component, sign) = match self.loading {
            Loading::Cantilever { .. } => {
                b.fix_nodes(&left, 0).fix_nodes(&left, 1);
                (1, -1.0)
            }
            Loading::Tension { bar, roller, .. } => {
                b.fix_nodes(&left, 0);
                if roller {
                    b.fix(left[0], 1);
                } else {
                    b.fix_nodes(&left, 1);
                }
                match bar {
                    Bar::TieX => {
                        b.tie(&right, 0);
                    }
                    Bar::TieXY => {
                        b.tie(&right, 0).tie(&right, 1);
                    }
                    Bar::Rigid { .. } => {}
                }
                (0, 1.0)
            }
        };
        let target = self.load_target();
        let monitor = match self.loading {
            // The load acts on the right edge of the part (the bar's inner face).
            Loading::Tension { .. } => *right
                .iter()
                .min_by(|&&a, &&c| {
                    (body.nodes[a][1] - target[1]).abs().total_cmp(&(body.nodes[c][1] - target[1]).abs())
                })
                .unwrap_or(&right[0]),
            Loading::Cantilever { .. } => body.nearest_node(target),
        };
        let (top, bottom) = (right[right.len() - 1], right[0]);
        let mut solid = Solid::new(body, b.build(), self.depth, laws)?;
        solid.loads.push(PointLoad { node: monitor, component, value: sign * self.force });
        let mut points = vec![LoadPoint { force: 0.0, u: [0.0, 0.0], rotation_deg: 0.0 }];
        let force = self.force;
        let report = march(
            &mut solid,
            0.0,
            stops,
            &self.control,
            &self.newton,
            &mut |s, lf| s.load_factor = lf,
            &mut |s, _, lf| {
                let (pt, pb) = (s.position(top), s.position(bottom));
                let rotation_deg = (-(pt[0] - pb[0])).atan2(pt[1] - pb[1]).to_degrees();
                points.push(LoadPoint { force: lf * force, u: [s.u[2 * monitor], s.u[2 * monitor + 1]], rotation_deg });
            },
        );
        Ok(Loaded { points, report, solid, monitor })
    }

    /// Cell-average of a per-part-point quantity over every body cell (`bar` for bar cells).
    pub fn cell_field(&self, body: &Mesh, values: &ElementValues, f: impl Fn(usize) -> f64, bar: f64) -> Vec<f64> {
        let nq = values.n_qp;
        (0..body.n_elements())
            .map(|e| match self.part_element(body, e) {
                Some(pe) => {
                    let (mut s, mut w) = (0.0, 0.0);
                    for q in 0..nq {
                        let k = pe * nq + q;
                        s += values.jxw[k] * f(k);
                        w += values.jxw[k];
                    }
                    s / w
                }
                None => bar,
            })
            .collect()
    }

    /// Whether an edge-connected chain of cured part cells (cured volume fraction ≥ ½)
    /// joins the loaded cells to the cells on the clamped edge x = 0, and whether every
    /// loaded cell is uncured.
    pub fn load_path(&self, values: &ElementValues, uncured: &[bool]) -> (bool, bool) {
        let (nx, ny) = self.cells;
        let nq = values.n_qp;
        let cured: Vec<bool> = (0..nx * ny)
            .map(|e| {
                let (mut c, mut w) = (0.0, 0.0);
                for q in 0..nq {
                    let k = e * nq + q;
                    w += values.jxw[k];
                    if !uncured[k] {
                        c += values.jxw[k];
                    }
                }
                c >= 0.5 * w
            })
            .collect();
        let loaded: Vec<usize> = match self.loading {
            Loading::Cantilever { point } => {
                // Cells whose closure contains the loaded node.
                let mesh = self.mesh();
                let node = mesh.nearest_node(point);
                (0..nx * ny).filter(|&e| mesh.element(e).contains(&node)).collect()
            }
            Loading::Tension { .. } => (0..ny).map(|cy| cy * nx + nx - 1).collect(),
        };
        let load_uncured = loaded.iter().all(|&e| !cured[e]);
        let mut seen = vec![false; nx * ny];
        let mut stack: Vec<usize> = loaded.iter().copied().filter(|&e| cured[e]).collect();
        for &e in &stack {
            seen[e] = true;
        }
        while let Some(e) = stack.pop() {
            let (cx, cy) = (e % nx, e / nx);
            if cx == 0 {
                return (true, load_uncured);
            }
            let mut nb = Vec::with_capacity(4);
            if cx > 0 {
                nb.push(e - 1);
            }
            if cx + 1 < nx {
                nb.push(e + 1);
            }
            if cy > 0 {
                nb.push(e - nx);
            }
            if cy + 1 < ny {
                nb.push(e + nx);
            }
            for n in nb {
                if cured[n] && !seen[n] {
                    seen[n] = true;
                    stack.push(n);
                }
            }
        }
        (false, load_uncured)
    }
}

/// The fully cured part: G = Ḡ at every point.
pub fn uniform_field(part: &Part, ratio: f64, gamma: f64) -> PartField {
    let nq = Quadrature::for_order(part.order).points.len();
    let n = part.cells.0 * part.cells.1 * nq;
    // ρ that gives this modulus through G = Ḡ exp(γ(ρ − 1)), for the reported fields.
    let rho = if gamma > 0.0 { (1.0 + ratio.ln() / gamma).clamp(0.0, 1.0) } else { 1.0 };
    PartField { rho: vec![rho; n], g: vec![ratio * part.g_bar; n], uncured: vec![false; n], uncured_fraction: 0.0 }
}

/// The process of `p` with the scan speed and intensity replaced.
pub fn process_at(p: &Params, width: f64, speed: f64, intensity: f64) -> Result<ProcessParams, String> {
    let mut q = p.clone();
    q.values.insert("laser.speed".into(), Value::Real(speed));
    q.values.insert("laser.intensity".into(), Value::Real(intensity));
    process_from(&q, width)
}

/// Which scene a spec list / run is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LoadCase {
    Cantilever,
    Tension,
}

fn positive_list(key: &'static str, unit: Unit, max: f64, doc: &'static str) -> Spec {
    Spec {
        key,
        kind: Kind::RealList { unit, min: 0.0, max, open: true },
        default: Value::RealList(Vec::new()),
        doc,
        assumed: false,
    }
}

/// Geometry, mesh, law, supports, load and solver parameters of a loaded part.
pub fn part_specs(test: LoadCase) -> Vec<Spec> {
    let mut s = vec![
        Spec::positive("geometry.width", Unit::Length, 0.03, 10.0, "part width w (scanned length)"),
        Spec::positive("geometry.height", Unit::Length, 0.01, 10.0, "part height h (layer thickness)"),
        Spec::positive("geometry.depth", Unit::Length, 1e-3, 10.0, "out-of-plane thickness t").assumed(),
        Spec::choice("mesh.order", &["linear", "quadratic"], "quadratic", "element order (Q4 or Q9)"),
        Spec::integer("mesh.cells_x", 15, 1, 4096, "cells along x (cure and mechanics)"),
        Spec::integer("mesh.cells_y", 5, 1, 4096, "cells through the height"),
        Spec::choice(
            "material.network",
            &["gaussian", "eight_chain", "mooney_rivlin"],
            "gaussian",
            "law from the local G: Gaussian (neo-Hookean), 8-chain Arruda–Boyce, Mooney–Rivlin",
        ),
        Spec::real("material.n", Unit::None, 10.0, 1.03, 1e6, "8-chain: Kuhn segments per chain N").assumed(),
        Spec::real("material.c2_c1", Unit::None, 0.1, 0.0, 100.0, "Mooney–Rivlin: C2/C1 (2(C1 + C2) = G)").assumed(),
        Spec::choice(
            "cure.source",
            &["process", "uniform"],
            "process",
            "stiffness from the simulated process, or uniform G = cure.uniform_ratio Ḡ (verification)",
        ),
        Spec::positive("cure.uniform_ratio", Unit::None, 1.0, 1.0 + 1e-12, "uniform source: G/Ḡ"),
    ];
    match test {
        LoadCase::Cantilever => s.extend([
            Spec::positive("load.force", Unit::Force, 20.0, 1e6, "largest vertical (downward) force F"),
            Spec::real("load.x", Unit::Length, 0.03, 0.0, 10.0, "load point x (0 < x ≤ w; thesis: w)"),
            Spec::real("load.y", Unit::Length, 0.0, -10.0, 0.0, "load point y (−h ≤ y ≤ 0; thesis: 0, the top)"),
        ]),
        LoadCase::Tension => s.extend([
            Spec::positive("load.force", Unit::Force, 500.0, 1e6, "largest horizontal force F on the bar"),
            Spec::real("load.y", Unit::Length, -0.005, -10.0, 0.0, "height of the load on the bar (thesis: −h/2)"),
            Spec::choice(
                "support.left",
                &["clamped", "roller"],
                "clamped",
                "x = 0 clamped, or u_x = 0 with one pinned node",
            )
            .assumed(),
            Spec::choice(
                "bar.kind",
                &["rigid", "tie_x", "tie_xy"],
                "rigid",
                "right edge: rotating rigid bar (stiff cells), shared u_x, or shared u_x and u_y",
            ),
            Spec::positive("bar.width", Unit::Length, 1e-3, 10.0, "rigid bar width").assumed(),
            Spec::real("bar.g_ratio", Unit::None, 1e3, 10.0, 1e8, "rigid bar modulus / Ḡ").assumed(),
        ]),
    }
    s.extend([
        Spec::real("solver.rel_tol", Unit::None, 1e-9, 1e-14, 1e-3, "Newton relative residual tolerance"),
        Spec::integer("solver.max_iterations", 25, 1, 200, "Newton iterations per step"),
        Spec::real("solver.initial_step", Unit::None, 0.05, 1e-6, 1.0, "first load-factor increment"),
        Spec::real("solver.max_step", Unit::None, 0.25, 1e-6, 1.0, "largest load-factor increment"),
        Spec::real("solver.min_step", Unit::None, 1e-5, 1e-12, 1.0, "smallest increment before the solve fails"),
    ]);
    s
}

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

/// Reads the part of `p`, checking the load point against the geometry.
pub fn part_from(p: &Params, test: LoadCase) -> Result<Part, String> {
    let (w, h) = (p.real("geometry.width"), p.real("geometry.height"));
    let network = match p.text("material.network") {
        "eight_chain" => Network::EightChain { n: p.real("material.n") },
        "mooney_rivlin" => Network::MooneyRivlin { ratio: p.real("material.c2_c1") },
        _ => Network::Gaussian,
    };
    let within_y = |y: f64| {
        if (-h..=0.0).contains(&y) {
            Ok(y)
        } else {
            Err(format!("key `load.y`: value {y} m is outside the part; allowed [{}, 0] m (y = 0 is the top)", -h))
        }
    };
    let loading = match test {
        LoadCase::Cantilever => {
            let x = p.real("load.x");
            if !(x > 0.0 && x <= w) {
                return Err(format!(
                    "key `load.x`: value {x} m is outside the loadable part; allowed (0, {w}] m (x = 0 is clamped)"
                ));
            }
            Loading::Cantilever { point: [x, within_y(p.real("load.y"))?] }
        }
        LoadCase::Tension => {
            let bar = match p.text("bar.kind") {
                "tie_x" => Bar::TieX,
                "tie_xy" => Bar::TieXY,
                _ => Bar::Rigid { width: p.real("bar.width"), g_ratio: p.real("bar.g_ratio") },
            };
            Loading::Tension { y: within_y(p.real("load.y"))?, bar, roller: p.text("support.left") == "roller" }
        }
    };
    let (initial, min, max) = (p.real("solver.initial_step"), p.real("solver.min_step"), p.real("solver.max_step"));
    if min > initial || initial > max {
        return Err(format!(
            "keys `solver.min_step` ≤ `solver.initial_step` ≤ `solver.max_step` required; found {min}, {initial}, {max}"
        ));
    }
    let part = Part {
        width: w,
        height: h,
        depth: p.real("geometry.depth"),
        order: if p.text("mesh.order") == "linear" { Order::Linear } else { Order::Quadratic },
        cells: (p.integer("mesh.cells_x") as usize, p.integer("mesh.cells_y") as usize),
        network,
        g_bar: p.real("cure.g_bar"),
        loading,
        force: p.real("load.force"),
        newton: NewtonSettings {
            rel_tol: p.real("solver.rel_tol"),
            max_iterations: p.integer("solver.max_iterations") as usize,
            max_backtracks: 10,
        },
        control: StepControl::new(initial, min, max),
    };
    // The law must exist at the extreme moduli of the part (input errors, not solve failures).
    part.network.law(part.g_bar)?;
    part.network.law(p.real("cure.g_min_ratio") * part.g_bar)?;
    Ok(part)
}

/// Stiffness of the part: the cured field of `process`, or the uniform one.
pub enum Source {
    Process(Box<ProcessParams>),
    Uniform(f64),
}

pub fn source_from(p: &Params, width: f64) -> Result<Source, String> {
    if p.text("cure.source") == "uniform" {
        Ok(Source::Uniform(p.real("cure.uniform_ratio")))
    } else {
        Ok(Source::Process(Box::new(process_from(p, width)?)))
    }
}

/// The stiffness field; `Err` when the cure cannot be simulated (a status, not an input error).
pub fn field_of(
    part: &Part,
    mesh: &Mesh,
    values: &ElementValues,
    source: &Source,
    gamma: f64,
) -> Result<PartField, String> {
    match source {
        Source::Uniform(r) => Ok(uniform_field(part, *r, gamma)),
        Source::Process(pr) => cure_part(mesh, values, pr).map(PartField::from).map_err(|e| format!("cure: {e}")),
    }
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

/// Mean of (c_a/c̄_a)^(1/3) over the part: the relaxation-time ratio τ̃_r/τ̄_r of Eq. 5.24.
pub fn relaxation_ratio(field: &PartField, values: &ElementValues, g_bar: f64) -> f64 {
    let vol: f64 = values.jxw.iter().sum();
    let s: f64 = (0..field.g.len())
        .map(|k| if field.uncured[k] { 0.0 } else { values.jxw[k] * (field.g[k] / g_bar).cbrt() })
        .sum();
    s / vol
}

pub struct PhotoCantilever;
pub struct PhotoTension;

fn specs_for(test: LoadCase) -> Vec<Spec> {
    let mut s = part_specs(test);
    s.extend(output_specs());
    s.extend(mechanics_process_specs());
    s
}

/// The process parameters of `photo_cure`, with the ersatz modulus the mechanics needs.
///
/// docs/model.md §4.3 sets G_min = 1e-6 Ḡ. Loaded, cells that soft fold over (they cost no energy
/// the Newton line search can see next to 267 MPa material) and the solve stalls at a few
/// newtons for the thesis' A4 part. At 1e-4 Ḡ every thesis setup converges, and δ moves by
/// at most 0.7 % between 1e-5 and 1e-4 where both converge (at most 0.8 % more at 1e-3):
/// the ersatz still carries nothing that shows.
pub fn mechanics_process_specs() -> Vec<Spec> {
    let mut s = process_specs();
    for sp in s.iter_mut() {
        if sp.key == "cure.g_min_ratio" {
            sp.default = Value::Real(1e-4);
            sp.doc = "ersatz modulus of uncured material G_min/Ḡ (1e-4 for the mechanics, docs/model.md: 1e-6)";
            sp.assumed = true;
        }
    }
    s
}

/// Cure presets plus the load stepping of the mechanics.
pub fn mech_preset(level: Fidelity, cells: [(i64, i64); 2]) -> Preset {
    let mut k = cure_preset(level, cells);
    match level {
        Fidelity::Draft => k.push(("solver.max_step", 0.5.into())),
        Fidelity::Reference => k.push(("solver.max_step", 0.1.into())),
        Fidelity::Standard => {}
    }
    k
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

fn fmt_num(v: f64) -> String {
    let s = format!("{v:.4}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// A fraction that is never negative and never −0.0 (`f64::max` may return either zero).
fn non_negative_zero(x: f64) -> f64 {
    if x > 0.0 { x } else { 0.0 }
}

fn run_test(test: LoadCase, p: &Params) -> Result<SceneOutput, String> {
    let part = part_from(p, test)?;
    let (w, h) = (part.width, part.height);
    let gamma = p.real("cure.gamma");
    let source = source_from(p, w)?;
    let (speeds, intensities) = (p.list("compare.speeds").to_vec(), p.list("compare.intensities").to_vec());
    let n_cmp = speeds.len().max(intensities.len());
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
    let n_stops = p.integer("output.points").max(1) as usize;
    let stops: Vec<f64> = (1..=n_stops).map(|k| k as f64 / n_stops as f64).collect();
    let mesh = part.mesh();
    let values = part.values(&mesh)?;
    let g_bar = part.g_bar;

    // Fully cured reference.
    let fc = part.load(&uniform_field(&part, 1.0, gamma), &stops)?;
    let field = match field_of(&part, &mesh, &values, &source, gamma) {
        Ok(f) => f,
        Err(e) => return Ok(SceneOutput::failed(report_from(&Default::default(), 0.0, Status::Failed(e)))),
    };
    let loaded = part.load(&field, &stops)?;
    let mut report = loaded.report.clone();
    if !fc.report.ok() && report.ok() {
        report.status = Status::Failed(format!(
            "fully cured reference: {}",
            match &fc.report.status {
                Status::Failed(r) => r.as_str(),
                Status::Ok => "",
            }
        ));
    }
    // A load carried only by ersatz material is the usual cause of a failed solve: say so.
    if let Status::Failed(why) = &report.status {
        let (path_ok, load_uncured) = part.load_path(&values, &field.uncured);
        if load_uncured || !path_ok {
            let what = if load_uncured { "the load point is uncured" } else { "no cured path carries the load" };
            report.status =
                Status::Failed(format!("{why} ({what}: only ersatz material, G_min = cure.g_min_ratio × Ḡ)"));
        }
    }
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
        Source::Process(pr) => Some(pr.cure),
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
    let (gamma_energy, t_c) = match &source {
        Source::Process(pr) => (pr.laser.energy(), pr.laser.curing_time()),
        Source::Uniform(_) => (0.0, 0.0),
    };
    s.insert("Gamma".into(), gamma_energy);
    s.insert("t_c".into(), t_c);
    s.insert("n_elements".into(), loaded.solid.mesh.n_elements() as f64);
    s.insert("n_equations".into(), loaded.solid.dofs.n_eq as f64);

    // Comparison setups (thesis Figs. 5.13–5.15 and the sensitivity study of Fig. 5.14).
    let base_label = match &source {
        Source::Process(pr) => setup_label(pr.laser.speed, pr.laser.i_max),
        Source::Uniform(r) => format!("uniform{}", fmt_num(*r)),
    };
    let mut setups: Vec<Setup> = Vec::new();
    for (v, i, pr) in compare {
        let label = setup_label(v, i);
        let same_as_base = matches!(&source, Source::Process(b) if **b == pr);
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
        let (f, l, failure) = match cure_part(&mesh, &values, &pr) {
            Ok(f) => {
                let f = PartField::from(f);
                let l = part.load(&f, &stops)?;
                let failure = match &l.report.status {
                    Status::Failed(r) => Some(r.clone()),
                    Status::Ok => None,
                };
                (Some(f), Some(l), failure)
            }
            Err(e) => (None, None, Some(format!("cure: {e}"))),
        };
        setups.push(Setup { label, speed: v, intensity: i, field: f, loaded: l, gamma: pr.laser.energy(), failure });
    }
    let prefix = if test == LoadCase::Cantilever { "dY" } else { "dX" };
    let mut cmp_cols = vec!["F".to_string(), format!("{prefix}_fc")];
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
    let mut push_shape = |name: &str, solid: Option<&Solid>, cols: &mut Vec<String>| {
        cols.push(format!("x_{name}"));
        cols.push(format!("y_{name}"));
        let pos = |n: usize| solid.map_or(body.nodes[n], |s| s.position(n));
        shape_data.push(outline.iter().map(|&n| pos(n)[0]).collect());
        shape_data.push(outline.iter().map(|&n| pos(n)[1]).collect());
    };
    let mut shape_cols = Vec::new();
    push_shape("undeformed", None, &mut shape_cols);
    push_shape("fully_cured", Some(&fc.solid), &mut shape_cols);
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
                cmp_data.push(ld.points.iter().map(|lp| delta(test, lp)).collect());
                push_shape(&st.label, Some(&ld.solid), &mut shape_cols);
            } else {
                cmp_failures += 1;
            }
            prof_cols.push(format!("G_{}", st.label));
            prof_data.push(column.iter().map(|&q| fld.g[q] / g_bar).collect());
        }
    } else {
        push_shape(&base_label, Some(&loaded.solid), &mut shape_cols);
    }
    s.insert("compare_failures".into(), cmp_failures as f64);
    shape.columns = shape_cols.clone();
    shape.rows = transpose(&shape_data);
    let mut curves = vec![curve, profile];
    let mut plots = Vec::new();
    let flagged = !path_ok || load_uncured;
    let note = if flagged { " — FLAGGED: load path through uncured material (ersatz G_min)" } else { "" };
    let (cname, dcol, fccol, what) = match test {
        LoadCase::Cantilever => ("load_deflection", "delta_y", "delta_y_fc", "F–δY at the load point"),
        LoadCase::Tension => ("load_displacement", "delta_x", "delta_x_fc", "F–δX at (w, −h/2)"),
    };
    plots.push(PlotSpec {
        file: format!("{cname}.png"),
        title: format!("{what}, {base_label} vs fully cured{note}"),
        curve: cname.into(),
        x: "F".into(),
        y: vec![dcol.into(), fccol.into()],
        shape: false,
    });
    plots.push(PlotSpec {
        file: "depth_profile.png".into(),
        title: format!("G/Ḡ and c_a/c̄_a at x = {:.2} mm vs ξ = (h − |Y|)/h", xc * 1e3),
        curve: "depth_profile".into(),
        x: "xi".into(),
        y: vec!["G_ratio".into(), "c_a_ratio".into(), "rho".into()],
        shape: false,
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
            title: format!("{what}: displacement (m) vs F (N), setups and fully cured"),
            curve: "comparison".into(),
            x: "F".into(),
            y: cmp_cols[1..].to_vec(),
            shape: false,
        });
        plots.push(PlotSpec {
            file: "comparison_profile.png".into(),
            title: format!("G/Ḡ at x = {:.2} mm vs ξ = (h − |Y|)/h", xc * 1e3),
            curve: "comparison_profile".into(),
            x: "xi".into(),
            y: prof_cols[1..].to_vec(),
            shape: false,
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
            });
        }
    }
    Ok(SceneOutput { scalars: s, curves, mesh: Some(body), snapshots, report, plots })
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
    fn preset(&self, level: crate::scene::Fidelity) -> crate::scene::Preset {
        mech_preset(level, [(8, 3), (60, 20)])
    }
    // δY/δ̄Y: the displacement under a point load is log-singular in 2D, so δY alone
    // converges only like 1/log(1/h); the ratio to the fully cured part cancels that.
    fn headline(&self) -> crate::scene::Headline {
        crate::scene::Headline::Scalar("delta_ratio_end")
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
    fn preset(&self, level: crate::scene::Fidelity) -> crate::scene::Preset {
        mech_preset(level, [(15, 5), (60, 20)])
    }
    fn headline(&self) -> crate::scene::Headline {
        crate::scene::Headline::Scalar("delta_ratio_end")
    }
    fn run(&self, p: &Params) -> Result<SceneOutput, String> {
        run_test(LoadCase::Tension, p)
    }
}
