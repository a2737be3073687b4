//! The cured part as a finite-element body, shared by the cantilever and tension scenes
//! and the process optimisation: geometry, mesh (with the rigid bar's cells), network law
//! from the local modulus G(X), supports and load, the stiffness field from the cure (or
//! uniform, for verification), and the load stepping that gives the F–δ points.

use crate::fe::assembly::DofMapBuilder;
use crate::fe::element::{ElementValues, Quadrature};
use crate::fe::mesh::{Axis, Mesh, Order};
use crate::fe::newton::NewtonSettings;
use crate::fe::solid::{PointLoad, Solid};
use crate::fe::stepping::{ReasonClass, SolveReport, Status, StepControl, march};
use crate::material::{ArrudaBoyce, Law, MooneyRivlin};
use crate::params::{Kind, Params, Spec, Unit, Value};
use crate::process::vat::{CureField, Layer, ProcessParams, cure_layers, cure_part};
use crate::scene::photo::cure::{layers_from, vat_mesh};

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

/// How the force is put on the part.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LoadKind {
    /// The whole force on the node nearest the load point. In 2D the displacement under a
    /// point force is log-singular, so the δ reported there grows like log(1/h) with
    /// refinement; only ratios to a part loaded the same way (δ/δ̄) converge.
    Point,
    /// A uniform traction over a boundary segment of this width (m) centred on the load
    /// point and shifted to lie on its face, as consistent nodal forces (the edge shape
    /// functions integrated over the segment); δ is the mean displacement over the
    /// segment, which converges with the mesh.
    Patch { width: f64 },
}

/// The boundary segment a patch load acts on: a grid column (x fixed) or row (y fixed) of
/// the body mesh and the interval [from, to] of the other coordinate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PatchSegment {
    pub along_y: bool,
    /// Grid column (along_y) or row index of the face in the body mesh.
    pub line: usize,
    pub from: f64,
    pub to: f64,
}

/// Consistent nodal weights of a unit uniform traction over [a, b] of one grid line:
/// `nodes` ordered along it with coordinates `s`, `st` grid steps per cell edge (1: Q4,
/// 2: Q9). w_m = ∫_a^b N_m ds / (b − a), so the weights sum to 1 and Σ w_m u_m is the mean
/// of the FE displacement over the segment. Gauss–Legendre with 3 points on each overlap
/// of the segment with an edge integrates the (at most quadratic) N_m exactly, also on an
/// edge the segment covers only in part.
pub fn segment_weights(nodes: &[usize], s: &[f64], st: usize, a: f64, b: f64) -> Vec<(usize, f64)> {
    let gauss = [(-(0.6f64).sqrt(), 5.0 / 9.0), (0.0, 8.0 / 9.0), ((0.6f64).sqrt(), 5.0 / 9.0)];
    let mut w = vec![0.0; nodes.len()];
    let n_cells = (nodes.len() - 1) / st;
    for k in 0..n_cells {
        let (s0, s1) = (s[k * st], s[k * st + st]);
        let (lo, hi) = (a.max(s0), b.min(s1));
        if hi <= lo {
            continue;
        }
        for (g, wg) in gauss {
            let x = 0.5 * (lo + hi) + 0.5 * (hi - lo) * g;
            let eta = 2.0 * (x - s0) / (s1 - s0) - 1.0;
            let n: &[f64] = if st == 1 {
                &[0.5 * (1.0 - eta), 0.5 * (1.0 + eta)]
            } else {
                &[0.5 * eta * (eta - 1.0), 1.0 - eta * eta, 0.5 * eta * (eta + 1.0)]
            };
            for (m, nm) in n.iter().enumerate() {
                w[k * st + m] += nm * wg * 0.5 * (hi - lo) / (b - a);
            }
        }
    }
    nodes.iter().zip(w).filter(|(_, x)| *x != 0.0).map(|(n, x)| (*n, x)).collect()
}

/// The interval of width `b` centred on `c`, shifted to lie inside [lo, hi].
fn place(c: f64, b: f64, lo: f64, hi: f64) -> (f64, f64) {
    let start = (c - 0.5 * b).clamp(lo, hi - b);
    (start, start + b)
}

/// What becomes of material below the gel point when the part is loaded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Uncured {
    /// Not part of the body: below the gel point there is no spanning network, the resin
    /// is a liquid without shear modulus (and is washed off the printed part). Cells less
    /// than half cured, and cells joined to the support by no chain of cured cells, are
    /// dropped and the nodes only they touch eliminated; a load on eliminated nodes, or
    /// with no cured path to the support, is a failed row.
    Removed,
    /// Kept with the ersatz modulus G_min = `cure.g_min_ratio` Ḡ (the thesis' treatment).
    Ersatz,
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
    pub load_kind: LoadKind,
    /// Largest force, N (load factor 1).
    pub force: f64,
    pub newton: NewtonSettings,
    pub control: StepControl,
    /// Bands of cell rows from the bottom, (thickness, rows): the layers of a part cured
    /// layer by layer, whose interfaces are cell edges; empty: `cells.1` uniform rows.
    pub bands: Vec<(f64, usize)>,
    pub uncured: Uncured,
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
    /// Displacement of the load: the loaded node (point load) or the mean over the patch.
    pub u: [f64; 2],
    /// Rotation of the right edge (chord of its end nodes), degrees, counter-clockwise.
    pub rotation_deg: f64,
}

pub struct Loaded {
    /// The unloaded state, then one entry per converged stop.
    pub points: Vec<LoadPoint>,
    pub report: SolveReport,
    pub solid: Solid,
    /// Loaded nodes of the body mesh and their share of the force (summing to 1).
    pub monitor: Vec<(usize, f64)>,
}

const PART: u32 = 0;
const BAR: u32 = 1;

impl Part {
    /// The cured part alone (the vat mesh), on which the cure field lives.
    pub fn mesh(&self) -> Mesh {
        if self.bands.is_empty() {
            return vat_mesh(self.width, self.height, self.cells.0, self.cells.1, self.order);
        }
        Mesh::structured(&Axis::uniform(0.0, self.width, self.cells.0), &self.y_axis(), self.order, |_, _| 0)
    }

    /// Rows of the part from the bottom y = −h to the top y = 0.
    fn y_axis(&self) -> Axis {
        if self.bands.is_empty() {
            return Axis::uniform(-self.height, 0.0, self.cells.1);
        }
        let (widths, rows): (Vec<f64>, Vec<usize>) = self.bands.iter().copied().unzip();
        Axis::from_widths(-self.height, &widths, &rows)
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
        let nx = self.cells.0;
        let y = self.y_axis();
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
        let st = self.order.step();
        self.cells.0 * st
    }

    fn load_target(&self) -> [f64; 2] {
        match self.loading {
            Loading::Cantilever { point } => point,
            Loading::Tension { y, .. } => [self.width, y],
        }
    }

    /// The face segment of a patch load (`None` for a point load), or why the load point
    /// admits none. The cantilever's patch lies on the end face x = w when the point is on
    /// it (corners included: the lever arm stays w), otherwise on the top or bottom face;
    /// the tension patch lies on the right edge of the part x = w, where the bar is attached.
    pub fn patch(&self) -> Result<Option<PatchSegment>, String> {
        let LoadKind::Patch { width: b } = self.load_kind else { return Ok(None) };
        let (w, h) = (self.width, self.height);
        let st = self.order.step();
        let [x, y] = self.load_target();
        let on = |a: f64, c: f64| (a - c).abs() <= 1e-12 * w.max(h);
        let vertical = || {
            if b > h * (1.0 + 1e-12) {
                return Err(format!(
                    "key `load.patch_width`: value {b} m is longer than the loaded face x = w; allowed (0, {h}] m"
                ));
            }
            let (from, to) = place(y, b.min(h), -h, 0.0);
            Ok(Some(PatchSegment { along_y: true, line: self.right_column(), from, to }))
        };
        match self.loading {
            Loading::Tension { .. } => vertical(),
            Loading::Cantilever { .. } if on(x, w) => vertical(),
            Loading::Cantilever { .. } if on(y, 0.0) || on(y, -h) => {
                let (from, to) = place(x, b, 0.0, w);
                // The clamped edge would take part of the force as a reaction.
                let allowed = (2.0 * x).min(w);
                if from <= 0.0 || b >= w {
                    return Err(format!(
                        "key `load.patch_width`: value {b} m with load.x = {x} m reaches the clamped edge x = 0; allowed (0, {allowed}) m"
                    ));
                }
                let line = if on(y, 0.0) { self.cells.1 * st } else { 0 };
                Ok(Some(PatchSegment { along_y: false, line, from, to }))
            }
            Loading::Cantilever { .. } => Err(format!(
                "key `load.kind`: value \"patch\" needs the load point on the boundary (load.x = {w} m, or load.y = 0 or {} m); found ({x}, {y}) m",
                -h
            )),
        }
    }

    /// Loaded nodes of `body` (the body mesh) and their share of the force, summing to 1:
    /// one node for a point load, the consistent weights of the segment for a patch.
    pub fn load_weights(&self, body: &Mesh) -> Result<Vec<(usize, f64)>, String> {
        let target = self.load_target();
        let Some(seg) = self.patch()? else {
            let node = match self.loading {
                // The load acts on the right edge of the part (the bar's inner face).
                Loading::Tension { .. } => {
                    let rc = self.right_column();
                    (0..body.grid.1)
                        .map(|j| body.grid_node(rc, j))
                        .min_by(|&a, &c| {
                            (body.nodes[a][1] - target[1]).abs().total_cmp(&(body.nodes[c][1] - target[1]).abs())
                        })
                        .unwrap_or(0)
                }
                Loading::Cantilever { .. } => body.nearest_node(target),
            };
            return Ok(vec![(node, 1.0)]);
        };
        let st = self.order.step();
        let (nodes, s): (Vec<usize>, Vec<f64>) = if seg.along_y {
            (0..body.grid.1).map(|j| body.grid_node(seg.line, j)).map(|n| (n, body.nodes[n][1])).unzip()
        } else {
            (0..=self.cells.0 * st).map(|i| body.grid_node(i, seg.line)).map(|n| (n, body.nodes[n][0])).unzip()
        };
        Ok(segment_weights(&nodes, &s, st, seg.from, seg.to))
    }

    /// Closed boundary of the part (nodes, counter-clockwise from the bottom-left corner).
    pub fn outline(&self, body: &Mesh) -> Vec<usize> {
        let st = self.order.step();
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
        let kept = self.body_cells(field)?;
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
        let active: Vec<bool> =
            (0..body.n_elements()).map(|e| self.part_element(&body, e).is_none_or(|pe| kept[pe])).collect();
        // Nodes of the body: those an active element touches; the others are eliminated.
        let mut in_body = vec![false; body.n_nodes()];
        for e in (0..body.n_elements()).filter(|&e| active[e]) {
            for &n in body.element(e) {
                in_body[n] = true;
            }
        }
        let mut b = DofMapBuilder::new(body.n_nodes(), 2);
        for n in (0..body.n_nodes()).filter(|&n| !in_body[n]) {
            b.fix(n, 0).fix(n, 1);
        }
        let left: Vec<usize> =
            body.side_nodes(crate::fe::mesh::Side::Left).into_iter().filter(|&n| in_body[n]).collect();
        let rc = self.right_column();
        let right_all: Vec<usize> = (0..body.grid.1).map(|j| body.grid_node(rc, j)).collect();
        // A tie through an eliminated node would fix the whole edge.
        let right: Vec<usize> = right_all.iter().copied().filter(|&n| in_body[n]).collect();
        let (component, sign) = match self.loading {
            Loading::Cantilever { .. } => {
                b.fix_nodes(&left, 0).fix_nodes(&left, 1);
                (1, -1.0)
            }
            Loading::Tension { bar, roller, .. } => {
                b.fix_nodes(&left, 0);
                if roller {
                    // The lowest node of the body on x = 0 (the corner unless it was removed).
                    if let Some(&n) = left.first() {
                        b.fix(n, 1);
                    }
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
        let mut monitor = self.load_weights(&body)?;
        // The rotation of the right edge: the chord of its ends in the body.
        let edge = if right.is_empty() { &right_all } else { &right };
        let (top, bottom) = (edge[edge.len() - 1], edge[0]);
        // A tie is the guided bar itself: the horizontal force it takes acts on whichever
        // tied node remains, all of them sharing u_x.
        let tied = matches!(self.loading, Loading::Tension { bar: Bar::TieX | Bar::TieXY, .. });
        if tied && monitor.iter().any(|&(n, _)| !in_body[n]) {
            let y = self.load_target()[1];
            if let Some(&n) =
                right.iter().min_by(|&&a, &&c| (body.nodes[a][1] - y).abs().total_cmp(&(body.nodes[c][1] - y).abs()))
            {
                monitor = vec![(n, 1.0)];
            }
        }
        let lost = monitor.iter().any(|&(n, _)| !in_body[n]);
        let mut solid = Solid::new(body, b.build(), self.depth, laws)?;
        solid.active = active;
        for &(node, share) in &monitor {
            solid.loads.push(PointLoad { node, component, value: sign * share * self.force });
        }
        let mut points = vec![LoadPoint { force: 0.0, u: [0.0, 0.0], rotation_deg: 0.0 }];
        if let Some(why) = self.unloadable(lost, &kept) {
            let mut report = SolveReport::new(0.0);
            report.status = Status::Failed(ReasonClass::UncuredLoadPoint, why);
            return Ok(Loaded { points, report, solid, monitor });
        }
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
                let mut u = [0.0; 2];
                for &(n, share) in &monitor {
                    u[0] += share * s.u[2 * n];
                    u[1] += share * s.u[2 * n + 1];
                }
                points.push(LoadPoint { force: lf * force, u, rotation_deg });
            },
        );
        Ok(Loaded { points, report, solid, monitor })
    }

    /// Cell-average of a per-part-point quantity over every body cell (`bar` for bar cells).
    pub fn cell_field(&self, body: &Mesh, values: &ElementValues, f: impl Fn(usize) -> f64, bar: f64) -> Vec<f64> {
        let nq = values.n_qp;
        (0..body.n_elements())
            .map(|e| match self.part_element(body, e) {
                Some(pe) => values.cell_mean(pe, |q| f(pe * nq + q)),
                None => bar,
            })
            .collect()
    }

    /// Part cells whose cured volume fraction is at least ½.
    fn cured_cells(values: &ElementValues, uncured: &[bool]) -> Vec<bool> {
        let nq = values.n_qp;
        (0..values.jxw.len() / nq)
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
            .collect()
    }

    /// The part cells that belong to the loaded body: every cell under the ersatz
    /// treatment; with uncured material removed, the cells at least half cured (by
    /// volume) that an edge-connected chain of such cells joins to the support x = 0 (an
    /// island held by nothing carries nothing and would leave the stiffness singular).
    /// A kept cell the gel front cuts has G_min at its uncured points. Keeping every cell
    /// with a cured point instead would leave cells stiff at one or two points only:
    /// their nearly free modes fold over and stop the solve on fine meshes (240 × 80).
    fn body_cells(&self, field: &PartField) -> Result<Vec<bool>, String> {
        let (nx, ny) = self.cells;
        if self.uncured == Uncured::Ersatz || !field.uncured.iter().any(|u| *u) {
            return Ok(vec![true; nx * ny]);
        }
        let mesh = self.mesh();
        let values = self.values(&mesh)?;
        let cured = Self::cured_cells(&values, &field.uncured);
        let mut kept = vec![false; nx * ny];
        let mut stack: Vec<usize> = (0..ny).map(|cy| cy * nx).filter(|&e| cured[e]).collect();
        for &e in &stack {
            kept[e] = true;
        }
        while let Some(e) = stack.pop() {
            let (cx, cy) = (e % nx, e / nx);
            for n in edge_neighbours(cx, cy, nx, ny) {
                if cured[n] && !kept[n] {
                    kept[n] = true;
                    stack.push(n);
                }
            }
        }
        Ok(kept)
    }

    /// Why the part with uncured material removed cannot take the load, or `None`: a
    /// loaded node left out of the body (`lost`), or, for the bar, no body cell on the
    /// right edge it is attached to (`kept`: the body cells of [`Self::body_cells`]).
    fn unloadable(&self, lost: bool, kept: &[bool]) -> Option<String> {
        if self.uncured == Uncured::Ersatz || kept.iter().all(|k| *k) {
            return None;
        }
        let (nx, ny) = self.cells;
        let bar_held = match self.loading {
            Loading::Tension { .. } => (0..ny).any(|cy| kept[cy * nx + nx - 1]),
            Loading::Cantilever { .. } => true,
        };
        if !lost && bar_held {
            return None;
        }
        Some(
            "the load acts on material that is uncured or joined to the support by no cured material: below the gel point (ρ ≤ cure.rho_gel) the resin is liquid and not part of the body (cure.uncured = \"removed\"), so the part cannot carry the load".into(),
        )
    }

    /// Whether an edge-connected chain of cured part cells (cured volume fraction ≥ ½)
    /// joins the loaded cells to the cells on the clamped edge x = 0, and whether every
    /// loaded cell is uncured.
    pub fn load_path(&self, values: &ElementValues, uncured: &[bool]) -> (bool, bool) {
        let (nx, ny) = self.cells;
        let cured = Self::cured_cells(values, uncured);
        let loaded: Vec<usize> = match self.loading {
            Loading::Cantilever { .. } => {
                // Cells whose closure contains a loaded node (the cantilever's body mesh
                // is the part mesh).
                let mesh = self.mesh();
                let nodes: Vec<usize> = self.load_weights(&mesh).unwrap_or_default().iter().map(|w| w.0).collect();
                (0..nx * ny).filter(|&e| mesh.element(e).iter().any(|n| nodes.contains(n))).collect()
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
            for n in edge_neighbours(cx, cy, nx, ny) {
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
    ProcessParams::from_params(&q, width)
}

/// Which scene a spec list / run is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LoadCase {
    Cantilever,
    Tension,
}

/// A list of positive reals with a unit, empty by default.
pub fn positive_list(key: &'static str, unit: Unit, max: f64, doc: &'static str) -> Spec {
    Spec {
        key,
        kind: Kind::RealList { unit, min: 0.0, max, open: true },
        default: Value::RealList(Vec::new()),
        doc,
        assumed: false,
    }
}

/// The part's sections (geometry, mesh, law, supports, load, solver): declared, and read.
impl Part {
    /// Geometry, mesh, law, supports, load and solver parameters of a loaded part.
    pub fn specs(test: LoadCase) -> Vec<Spec> {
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
            Spec::real("material.c2_c1", Unit::None, 0.1, 0.0, 100.0, "Mooney–Rivlin: C2/C1 (2(C1 + C2) = G)")
                .assumed(),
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
            Spec::choice(
                "load.kind",
                &["point", "patch"],
                "point",
                "force on the nearest node (δ log-singular in 2D), or a uniform traction over load.patch_width (δ = mean over it, converges)",
            ),
            Spec::positive(
                "load.patch_width",
                Unit::Length,
                2e-3,
                10.0,
                "patch load: width of the loaded face segment, centred on the load point and shifted onto its face",
            ),
            Spec::real("solver.rel_tol", Unit::None, 1e-9, 1e-14, 1e-3, "Newton relative residual tolerance"),
            Spec::integer("solver.max_iterations", 25, 1, 200, "Newton iterations per step"),
            Spec::real("solver.initial_step", Unit::None, 0.05, 1e-6, 1.0, "first load-factor increment"),
            Spec::real("solver.max_step", Unit::None, 0.25, 1e-6, 1.0, "largest load-factor increment"),
            Spec::real("solver.min_step", Unit::None, 1e-5, 1e-12, 1.0, "smallest increment before the solve fails"),
        ]);
        s
    }

    /// Reads the part of `p`, checking the load point against the geometry.
    pub fn from_params(p: &Params, test: LoadCase) -> Result<Part, String> {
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
            load_kind: if p.text("load.kind") == "patch" {
                LoadKind::Patch { width: p.real("load.patch_width") }
            } else {
                LoadKind::Point
            },
            force: p.real("load.force"),
            newton: NewtonSettings {
                rel_tol: p.real("solver.rel_tol"),
                max_iterations: p.integer("solver.max_iterations") as usize,
                max_backtracks: 10,
            },
            control: StepControl::new(initial, min, max),
            bands: Vec::new(),
            uncured: if p.text("cure.uncured") == "ersatz" { Uncured::Ersatz } else { Uncured::Removed },
        };
        // A patch that does not fit its face is an input error.
        part.patch()?;
        // The law must exist at the extreme moduli of the part (input errors, not solve failures).
        part.network.law(part.g_bar)?;
        part.network.law(p.real("cure.g_min_ratio") * part.g_bar)?;
        Ok(part)
    }
}

/// Stiffness of the part: the cured field of `process` (one pass, or layer by layer), or
/// the uniform one.
pub enum Source {
    Process(Box<ProcessParams>),
    /// Cured layer by layer ([`cure_layers`]): `process` gives everything but the lasers.
    Layers(Box<ProcessParams>, Vec<Layer>),
    Uniform(f64),
}

impl Source {
    /// Process energy Γ of every exposure and the time under the laser (0 for uniform).
    pub fn energy_and_time(&self) -> (f64, f64) {
        match self {
            Source::Process(pr) => (pr.laser.energy(), pr.laser.curing_time()),
            Source::Layers(_, ls) => ls.iter().fold((0.0, 0.0), |(e, t), l| {
                (e + l.passes as f64 * l.laser.energy(), t + l.passes as f64 * l.laser.curing_time())
            }),
            Source::Uniform(_) => (0.0, 0.0),
        }
    }
}

/// The stiffness source of `p`: uniform, layered (a `[layers]` section other than one
/// layer scanned once by `[laser]`), or the single pass.
pub fn source_from(p: &Params, width: f64) -> Result<Source, String> {
    if p.text("cure.source") == "uniform" {
        return Ok(Source::Uniform(p.real("cure.uniform_ratio")));
    }
    let process = ProcessParams::from_params(p, width)?;
    match layers_from(p, &process, p.real("geometry.height"), true)? {
        Some(layers) => Ok(Source::Layers(Box::new(process), layers)),
        None => Ok(Source::Process(Box::new(process))),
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
        // The stack's mesh is the part's, quadrature point for quadrature point (both
        // structured bottom row first, each layer on mesh.cells_y/N rows).
        Source::Layers(pr, layers) => cure_layers(part.width, part.cells.0, part.order, layers, pr)
            .map(|c| PartField::from(c.field))
            .map_err(|e| format!("cure: {e}")),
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

/// The cells sharing an edge with cell (cx, cy) of an nx × ny grid (row-major index).
fn edge_neighbours(cx: usize, cy: usize, nx: usize, ny: usize) -> impl Iterator<Item = usize> {
    let e = cy * nx + cx;
    [(cx > 0).then(|| e - 1), (cx + 1 < nx).then(|| e + 1), (cy > 0).then(|| e - nx), (cy + 1 < ny).then(|| e + nx)]
        .into_iter()
        .flatten()
}
