//! Light intensity in the vat (Beer–Lambert, thesis Eq. 5.8; docs/model.md §4.1), the light
//! travelling in −y from the top edge of a structured mesh (its highest grid row).
//!
//! `Exact` (default): I(X, τ) = Ī(x, τ) exp(−∫_y^{y_top} A dy') down each grid column.
//! The absorbance, known at the quadrature points, is projected to the nodes (lumped L2
//! projection: exact for a constant), taken piecewise linear between grid rows, which
//! the trapezoid rule integrates exactly, and the nodal optical depth is interpolated to
//! the quadrature points with the element shape functions (exact when the optical depth
//! is linear in y, i.e. for constant A). Ī is evaluated at each point's own abscissa.
//!
//! `Fe { q }`: the thesis' stabilised Galerkin form (Eqs. 5.28–5.31),
//! ∫ W (l·∇I + A I) dV + Q h_e ∫ ∇W·∇I dV = 0, l = −e_y, I = Ī on the top nodes, with
//! h_e the element height. The convective term is kept in the form before integration by
//! parts: Eq. 5.29 is the same after integrating by parts once the outflow boundary term
//! ∫ W I l·n dS on the bottom is kept (the printed form drops it). The artificial
//! diffusion Q h_e makes the scheme first order in h; it is kept to measure its error
//! against `Exact` ([`fe_error`]).
//!
//! Light is recomputed only when the absorbance changes: [`Light::set_absorbance`]
//! compares the new values with the last ones. With constant absorbance the attenuation
//! factor exp(−∫A) (exact) or the factorization (FE) is computed once and each time level
//! only rescales by Ī(x, τ) (exact) or re-solves with new boundary values (FE).

use super::laser::Surface;
use crate::fe::assembly::{DofMap, DofMapBuilder, FIXED, SparsePattern};
use crate::fe::element::{ElementValues, Quadrature};
use crate::fe::linear::SparseLu;
use crate::fe::mesh::{Axis, Mesh, Order};

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum LightSolver {
    /// Exact ray integral down each column.
    Exact,
    /// Stabilised finite elements with artificial diffusion Q h_e.
    Fe { q: f64 },
}

struct FeLight {
    map: DofMap,
    full: SparsePattern,
    red: SparsePattern,
    full_values: Vec<f64>,
    red_values: Vec<f64>,
    lu: SparseLu,
    top: Vec<usize>,
    /// Element heights h_e.
    h_e: Vec<f64>,
    /// Shape gradients `[e][q][a]`, copied from the element values.
    grads: Vec<[f64; 2]>,
    q: f64,
    tilde: Vec<f64>,
    lift: Vec<f64>,
    rhs: Vec<f64>,
    ke: Vec<f64>,
}

pub struct Light {
    solver: LightSolver,
    npe: usize,
    n_qp: usize,
    connectivity: Vec<usize>,
    shape: Vec<f64>,
    grid: (usize, usize),
    node_x: Vec<f64>,
    node_y: Vec<f64>,
    qp_x: Vec<f64>,
    jxw: Vec<f64>,
    lumped: Vec<f64>,
    a_nodes: Vec<f64>,
    tau_nodes: Vec<f64>,
    atten_nodes: Vec<f64>,
    atten_qp: Vec<f64>,
    absorbance: Vec<f64>,
    fe: Option<FeLight>,
    nodal: Vec<f64>,
    fresh: bool,
    recomputations: usize,
}

impl Light {
    /// Sets up the solver on a structured mesh (pattern and symbolic factorization for FE
    /// built here, once).
    pub fn new(mesh: &Mesh, values: &ElementValues, solver: LightSolver) -> Result<Self, String> {
        let (gx, gy) = mesh.grid;
        if gx * gy != mesh.n_nodes() || gy < 2 {
            return Err("light: the mesh must be a structured grid with at least two node rows".into());
        }
        let npe = values.nodes_per_element;
        let n_qp = values.n_qp;
        let ne = mesh.n_elements();
        let mut lumped = vec![0.0; mesh.n_nodes()];
        for e in 0..ne {
            let conn = mesh.element(e);
            for q in 0..n_qp {
                let w = values.jxw[e * n_qp + q];
                for (a, n) in values.values(q).iter().enumerate() {
                    lumped[conn[a]] += n * w;
                }
            }
        }
        if lumped.iter().any(|m| m.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)) {
            return Err("light: a node has no positive lumped mass for the absorbance projection".into());
        }
        let fe = match solver {
            LightSolver::Exact => None,
            LightSolver::Fe { q } => {
                if !(q.is_finite() && q >= 0.0) {
                    return Err(format!("light: stabilization Q = {q} must be ≥ 0"));
                }
                Some(FeLight::new(mesh, values, q)?)
            }
        };
        let nn = mesh.n_nodes();
        Ok(Self {
            solver,
            npe,
            n_qp,
            connectivity: mesh.connectivity.clone(),
            shape: values.n.clone(),
            grid: mesh.grid,
            node_x: mesh.nodes.iter().map(|p| p[0]).collect(),
            node_y: mesh.nodes.iter().map(|p| p[1]).collect(),
            qp_x: values.xq.iter().map(|p| p[0]).collect(),
            jxw: values.jxw.clone(),
            lumped,
            a_nodes: vec![0.0; nn],
            tau_nodes: vec![0.0; nn],
            atten_nodes: vec![1.0; nn],
            atten_qp: vec![1.0; values.xq.len()],
            absorbance: vec![0.0; values.xq.len()],
            fe,
            nodal: vec![0.0; nn],
            fresh: false,
            recomputations: 0,
        })
    }

    pub fn solver(&self) -> LightSolver {
        self.solver
    }

    /// Number of quadrature points (all elements).
    pub fn len(&self) -> usize {
        self.qp_x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.qp_x.is_empty()
    }

    /// Abscissa of each quadrature point.
    pub fn qp_x(&self) -> &[f64] {
        &self.qp_x
    }

    /// How many times the light operator was rebuilt (once per absorbance change).
    pub fn recomputations(&self) -> usize {
        self.recomputations
    }

    /// Attenuation exp(−∫A) at the quadrature points (exact solver).
    pub fn attenuation(&self) -> &[f64] {
        &self.atten_qp
    }

    /// Optical depth ∫A dy from the surface at the nodes (exact solver).
    pub fn optical_depth_nodes(&self) -> &[f64] {
        &self.tau_nodes
    }

    /// Sets the absorbance (1/m) at every quadrature point, `[e][q]`; rebuilds the light
    /// operator only when it differs from the last one. Returns whether it was rebuilt.
    pub fn set_absorbance(&mut self, a_qp: &[f64]) -> Result<bool, String> {
        let _phase = crate::profile::scope(crate::profile::Phase::Light);
        if a_qp.len() != self.absorbance.len() {
            return Err(format!("light: {} absorbance values for {} points", a_qp.len(), self.absorbance.len()));
        }
        if self.fresh && a_qp == self.absorbance.as_slice() {
            return Ok(false);
        }
        if let Some(bad) = a_qp.iter().position(|a| !(a.is_finite() && *a >= 0.0)) {
            return Err(format!("light: absorbance {} 1/m at point {bad} is negative or not finite", a_qp[bad]));
        }
        self.absorbance.copy_from_slice(a_qp);
        self.fresh = false;
        match self.solver {
            LightSolver::Exact => self.rebuild_exact(),
            LightSolver::Fe { .. } => {
                if let Some(fe) = self.fe.as_mut() {
                    fe.assemble(self.npe, self.n_qp, &self.connectivity, &self.shape, &self.jxw, &self.absorbance)?;
                }
                // Kept for the nodal optical depth output of FE runs as well.
                self.rebuild_exact();
            }
        }
        self.fresh = true;
        self.recomputations += 1;
        Ok(true)
    }

    pub fn set_uniform_absorbance(&mut self, a: f64) -> Result<bool, String> {
        if self.fresh && self.absorbance.iter().all(|v| *v == a) {
            return Ok(false);
        }
        let v = vec![a; self.absorbance.len()];
        self.set_absorbance(&v)
    }

    fn rebuild_exact(&mut self) {
        self.a_nodes.iter_mut().for_each(|v| *v = 0.0);
        let ne = self.connectivity.len() / self.npe;
        for e in 0..ne {
            let conn = &self.connectivity[e * self.npe..(e + 1) * self.npe];
            for q in 0..self.n_qp {
                let k = e * self.n_qp + q;
                let wa = self.jxw[k] * self.absorbance[k];
                for a in 0..self.npe {
                    self.a_nodes[conn[a]] += self.shape[q * self.npe + a] * wa;
                }
            }
        }
        for (a, m) in self.a_nodes.iter_mut().zip(&self.lumped) {
            // Q9 shape values are negative at some Gauss points; absorbance is not.
            *a = (*a / m).max(0.0);
        }
        let (gx, gy) = self.grid;
        for i in 0..gx {
            let top = (gy - 1) * gx + i;
            self.tau_nodes[top] = 0.0;
            for j in (0..gy - 1).rev() {
                let (lo, hi) = (j * gx + i, (j + 1) * gx + i);
                let dy = self.node_y[hi] - self.node_y[lo];
                self.tau_nodes[lo] = self.tau_nodes[hi] + 0.5 * dy * (self.a_nodes[hi] + self.a_nodes[lo]);
            }
        }
        for (t, a) in self.tau_nodes.iter().zip(self.atten_nodes.iter_mut()) {
            *a = (-t).exp();
        }
        for e in 0..ne {
            let conn = &self.connectivity[e * self.npe..(e + 1) * self.npe];
            for q in 0..self.n_qp {
                let n = &self.shape[q * self.npe..(q + 1) * self.npe];
                let tau: f64 = n.iter().zip(conn).map(|(n, &a)| n * self.tau_nodes[a]).sum();
                self.atten_qp[e * self.n_qp + q] = (-tau).exp();
            }
        }
    }

    fn require_fresh(&self) -> Result<(), String> {
        if self.fresh { Ok(()) } else { Err("light: absorbance not set".into()) }
    }

    /// Intensity at every quadrature point at time t. FE values are clipped at zero: the
    /// Galerkin solution can undershoot slightly where the light dies out, and a negative
    /// intensity would create initiator.
    pub fn intensity_qp(&mut self, surface: &dyn Surface, t: f64, out: &mut [f64]) -> Result<(), String> {
        let _phase = crate::profile::scope(crate::profile::Phase::Light);
        self.require_fresh()?;
        match self.solver {
            LightSolver::Exact => {
                for ((o, x), a) in out.iter_mut().zip(&self.qp_x).zip(&self.atten_qp) {
                    *o = surface.intensity(*x, t) * a;
                }
            }
            LightSolver::Fe { .. } => {
                self.solve_fe(surface, t)?;
                let ne = self.connectivity.len() / self.npe;
                for e in 0..ne {
                    let conn = &self.connectivity[e * self.npe..(e + 1) * self.npe];
                    for q in 0..self.n_qp {
                        let n = &self.shape[q * self.npe..(q + 1) * self.npe];
                        let v: f64 = n.iter().zip(conn).map(|(n, &a)| n * self.nodal[a]).sum();
                        out[e * self.n_qp + q] = v.max(0.0);
                    }
                }
            }
        }
        Ok(())
    }

    /// Intensity at every node at time t (the light map).
    pub fn intensity_nodes(&mut self, surface: &dyn Surface, t: f64, out: &mut [f64]) -> Result<(), String> {
        let _phase = crate::profile::scope(crate::profile::Phase::Light);
        self.require_fresh()?;
        match self.solver {
            LightSolver::Exact => {
                for ((o, x), a) in out.iter_mut().zip(&self.node_x).zip(&self.atten_nodes) {
                    *o = surface.intensity(*x, t) * a;
                }
            }
            LightSolver::Fe { .. } => {
                self.solve_fe(surface, t)?;
                out.copy_from_slice(&self.nodal);
            }
        }
        Ok(())
    }

    fn solve_fe(&mut self, surface: &dyn Surface, t: f64) -> Result<(), String> {
        let Some(fe) = self.fe.as_mut() else { return Err("light: FE solver not set up".into()) };
        fe.tilde.iter_mut().for_each(|v| *v = 0.0);
        for &k in &fe.top {
            fe.tilde[k] = surface.intensity(self.node_x[k], t);
        }
        fe.full.mul(&fe.full_values, &fe.tilde, &mut fe.lift);
        for (node, &eq) in fe.map.eq.iter().enumerate() {
            if eq != FIXED {
                fe.rhs[eq] = -fe.lift[node];
            }
        }
        fe.lu.solve(&mut fe.rhs)?;
        for (node, &eq) in fe.map.eq.iter().enumerate() {
            self.nodal[node] = if eq == FIXED { fe.tilde[node] } else { fe.rhs[eq] };
        }
        Ok(())
    }
}

impl FeLight {
    fn new(mesh: &Mesh, values: &ElementValues, q: f64) -> Result<Self, String> {
        let nn = mesh.n_nodes();
        let top = {
            let (gx, gy) = mesh.grid;
            (0..gx).map(|i| mesh.grid_node(i, gy - 1)).collect::<Vec<_>>()
        };
        let conn = |e: usize| mesh.element(e).to_vec();
        let full_map = DofMapBuilder::new(nn, 1).build();
        let mut b = DofMapBuilder::new(nn, 1);
        b.fix_nodes(&top, 0);
        let map = b.build();
        let full = SparsePattern::new(&full_map, mesh.n_elements(), conn);
        let red = SparsePattern::new(&map, mesh.n_elements(), conn);
        let lu = SparseLu::new(&red)?;
        let h_e = (0..mesh.n_elements())
            .map(|e| {
                let c = mesh.element(e);
                (mesh.nodes[c[3]][1] - mesh.nodes[c[0]][1]).abs()
            })
            .collect();
        let npe = mesh.order.nodes_per_element();
        Ok(Self {
            full_values: vec![0.0; full.nnz()],
            red_values: vec![0.0; red.nnz()],
            rhs: vec![0.0; map.n_eq],
            map,
            full,
            red,
            lu,
            top,
            h_e,
            grads: values.dndx.clone(),
            q,
            tilde: vec![0.0; nn],
            lift: vec![0.0; nn],
            ke: vec![0.0; npe * npe],
        })
    }

    /// K_ab = ∫ N_a (l·∇N_b) + A N_a N_b + Q h_e ∇N_a·∇N_b dV, then a numeric refactorization.
    fn assemble(
        &mut self,
        npe: usize,
        n_qp: usize,
        connectivity: &[usize],
        shape: &[f64],
        jxw: &[f64],
        absorbance: &[f64],
    ) -> Result<(), String> {
        self.full_values.iter_mut().for_each(|v| *v = 0.0);
        self.red_values.iter_mut().for_each(|v| *v = 0.0);
        let ne = connectivity.len() / npe;
        for e in 0..ne {
            self.ke.iter_mut().for_each(|v| *v = 0.0);
            let kappa = self.q * self.h_e[e];
            for q in 0..n_qp {
                let k = e * n_qp + q;
                let w = jxw[k];
                let n = &shape[q * npe..(q + 1) * npe];
                let g = &self.grads[k * npe..(k + 1) * npe];
                for a in 0..npe {
                    for b in 0..npe {
                        let conv = -n[a] * g[b][1];
                        let reac = absorbance[k] * n[a] * n[b];
                        let diff = kappa * (g[a][0] * g[b][0] + g[a][1] * g[b][1]);
                        self.ke[a * npe + b] += (conv + reac + diff) * w;
                    }
                }
            }
            self.full.add_element(e, &self.ke, &mut self.full_values);
            self.red.add_element(e, &self.ke, &mut self.red_values);
        }
        self.lu.factor(&self.red_values)
    }
}

/// Error of the FE light against the exact ray integral on one mesh.
#[derive(Clone, Debug, serde::Serialize)]
pub struct LightError {
    pub cells_x: usize,
    pub cells_y: usize,
    /// Cell height, m.
    pub h: f64,
    pub q: f64,
    /// max |I_fe − I_exact| over quadrature points, divided by the largest exact value.
    pub max_error: f64,
    /// ‖I_fe − I_exact‖_L2 / ‖I_exact‖_L2.
    pub l2_error: f64,
}

/// FE-vs-exact light error on `width × height` vats (top at y = 0) with constant
/// absorbance `a`, for every mesh in `cells` and every stabilization in `qs`, at time t.
#[allow(clippy::too_many_arguments)]
pub fn fe_error(
    width: f64,
    height: f64,
    order: Order,
    cells: &[(usize, usize)],
    qs: &[f64],
    a: f64,
    surface: &dyn Surface,
    t: f64,
) -> Result<Vec<LightError>, String> {
    let mut rows = Vec::new();
    for &(cx, cy) in cells {
        let mesh = Mesh::structured(&Axis::uniform(0.0, width, cx), &Axis::uniform(-height, 0.0, cy), order, |_, _| 0);
        let ev = ElementValues::new(&mesh, &Quadrature::for_order(order))?;
        let mut exact = Light::new(&mesh, &ev, LightSolver::Exact)?;
        exact.set_uniform_absorbance(a)?;
        let mut ie = vec![0.0; exact.len()];
        exact.intensity_qp(surface, t, &mut ie)?;
        let peak = ie.iter().fold(0.0f64, |m, v| m.max(*v)).max(f64::MIN_POSITIVE);
        for &q in qs {
            let mut fe = Light::new(&mesh, &ev, LightSolver::Fe { q })?;
            fe.set_uniform_absorbance(a)?;
            let mut ifem = vec![0.0; fe.len()];
            fe.intensity_qp(surface, t, &mut ifem)?;
            let (mut num, mut den, mut worst) = (0.0, 0.0, 0.0f64);
            for k in 0..ie.len() {
                let d = ifem[k] - ie[k];
                num += ev.jxw[k] * d * d;
                den += ev.jxw[k] * ie[k] * ie[k];
                worst = worst.max(d.abs());
            }
            rows.push(LightError {
                cells_x: cx,
                cells_y: cy,
                h: height / cy as f64,
                q,
                max_error: worst / peak,
                l2_error: (num / den.max(f64::MIN_POSITIVE)).sqrt(),
            });
        }
    }
    Ok(rows)
}

/// Observed order log(e_k/e_{k+1}) / log(h_k/h_{k+1}) between consecutive rows.
pub fn observed_orders(rows: &[LightError], error: impl Fn(&LightError) -> f64) -> Vec<f64> {
    rows.windows(2).map(|w| (error(&w[0]) / error(&w[1])).ln() / (w[0].h / w[1].h).ln()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::process::laser::{Laser, Uniform};

    fn vat(order: Order, cx: usize, cy: usize, w: f64, h: f64) -> (Mesh, ElementValues) {
        let mesh = Mesh::structured(&Axis::uniform(0.0, w, cx), &Axis::uniform(-h, 0.0, cy), order, |_, _| 0);
        let ev = ElementValues::new(&mesh, &Quadrature::for_order(order)).unwrap();
        (mesh, ev)
    }

    #[test]
    fn beer_lambert_constant_absorbance_exact() {
        let laser = Laser::new(150.0, 1e-3, 1e-6, 0.03, 0.0).unwrap();
        for order in [Order::Linear, Order::Quadratic] {
            let (mesh, ev) = vat(order, 30, 10, 0.03, 0.01);
            let mut light = Light::new(&mesh, &ev, LightSolver::Exact).unwrap();
            light.set_uniform_absorbance(600.0).unwrap();
            let mut i = vec![0.0; light.len()];
            for t in [3.0, 15.0, 27.5] {
                light.intensity_qp(&laser, t, &mut i).unwrap();
                for (k, p) in ev.xq.iter().enumerate() {
                    let exact = laser.intensity(p[0], t) * (-600.0 * (0.0 - p[1])).exp();
                    assert!((i[k] - exact).abs() <= 1e-12 * exact.max(1e-300), "{order:?} {p:?}: {} vs {exact}", i[k]);
                }
            }
            let mut nodal = vec![0.0; mesh.n_nodes()];
            light.intensity_nodes(&laser, 15.0, &mut nodal).unwrap();
            for (k, p) in mesh.nodes.iter().enumerate() {
                let exact = laser.intensity(p[0], 15.0) * (600.0 * p[1]).exp();
                assert!((nodal[k] - exact).abs() <= 1e-12 * exact.max(1e-300));
            }
            // Constant absorbance: built once, later calls with the same values are free.
            assert!(!light.set_uniform_absorbance(600.0).unwrap());
            assert_eq!(light.recomputations(), 1);
            assert!(light.set_uniform_absorbance(2400.0).unwrap());
            assert_eq!(light.recomputations(), 2);
        }
    }

    #[test]
    fn linear_absorbance_optical_depth_within_the_lumping_bound() {
        // A = a0 + a1 d (d = depth). The lumped projection reproduces a linear field at
        // interior nodes of a uniform column (symmetric hats) and the trapezoid rule is
        // exact for it; an end-row node sees its half hat, whose centroid lies h/3 inside,
        // so its A is off by a1 h/3. That enters the optical depth over one cell:
        // a1 h²/6 below the top row, twice that at the bottom row.
        let (a0, a1) = (600.0, 1.8e5);
        for cy in [20, 40, 80] {
            let (mesh, ev) = vat(Order::Linear, 2, cy, 1e-3, 0.01);
            let h = 0.01 / cy as f64;
            let mut light = Light::new(&mesh, &ev, LightSolver::Exact).unwrap();
            let a: Vec<f64> = ev.xq.iter().map(|p| a0 + a1 * (-p[1])).collect();
            light.set_absorbance(&a).unwrap();
            let tau = light.optical_depth_nodes();
            for (k, p) in mesh.nodes.iter().enumerate() {
                let d = -p[1];
                let exact = a0 * d + 0.5 * a1 * d * d;
                let bound = if d > 0.01 - 1e-12 { a1 * h * h / 3.0 } else { a1 * h * h / 6.0 };
                let err = (tau[k] - exact).abs();
                assert!(err <= bound * (1.0 + 1e-9) + 1e-13, "cy {cy}, depth {d}: error {err} > {bound}");
            }
        }
    }

    #[test]
    fn fe_light_converges_to_exact_at_first_order() {
        let surface = Uniform { i0: 150.0, until: f64::INFINITY };
        let cells: Vec<(usize, usize)> = [10, 20, 40, 80, 160].iter().map(|&n| (1, n)).collect();
        let rows = fe_error(1e-3, 0.01, Order::Linear, &cells, &[0.1], 600.0, &surface, 0.0).unwrap();
        let orders = observed_orders(&rows, |r| r.l2_error);
        println!("FE light, uniform Ī, A = 600 1/m, Q = 0.1: errors {:?} orders {orders:?}", rows);
        for w in rows.windows(2) {
            assert!(w[1].l2_error < w[0].l2_error && w[1].max_error < w[0].max_error);
        }
        let last = orders[orders.len() - 1];
        assert!((last - 1.0).abs() < 0.15, "observed order {last}");
        assert!(rows[rows.len() - 1].l2_error < 0.02);
    }

    #[test]
    fn fe_light_reuses_factorization_while_absorbance_is_constant() {
        let laser = Laser::new(150.0, 1e-3, 1e-6, 0.03, 0.0).unwrap();
        let (mesh, ev) = vat(Order::Linear, 30, 10, 0.03, 0.01);
        let mut fe = Light::new(&mesh, &ev, LightSolver::Fe { q: 0.1 }).unwrap();
        fe.set_uniform_absorbance(600.0).unwrap();
        let mut i = vec![0.0; fe.len()];
        for t in [5.0, 10.0, 15.0] {
            fe.set_uniform_absorbance(600.0).unwrap();
            fe.intensity_qp(&laser, t, &mut i).unwrap();
            assert!(i.iter().all(|v| v.is_finite() && *v >= 0.0));
        }
        assert_eq!(fe.recomputations(), 1);
        // Top-node values are the Dirichlet data.
        let mut nodal = vec![0.0; mesh.n_nodes()];
        fe.intensity_nodes(&laser, 15.0, &mut nodal).unwrap();
        for n in mesh.side_nodes(crate::fe::mesh::Side::Top) {
            assert_eq!(nodal[n], laser.intensity(mesh.nodes[n][0], 15.0));
        }
    }

    /// FE-vs-exact light for the thesis vat (30 × 10 mm, A = 600 1/m) with the spot at the
    /// centre (t = t_c/2), against mesh size and Q. Printed for the closing note.
    #[test]
    fn print_fe_light_error_table() {
        let laser = Laser::new(150.0, 1e-3, 1e-6, 0.03, 0.0).unwrap();
        let cells = [(30, 10), (60, 20), (120, 40), (240, 80)];
        let qs = [0.0, 0.02, 0.1, 0.5];
        let rows = fe_error(0.03, 0.01, Order::Linear, &cells, &qs, 600.0, &laser, 15.0).unwrap();
        println!("FE light vs exact, Gaussian spot at x = w/2, A = 600 1/m, Q4:");
        println!("{:>8} {:>9} {:>6} {:>10} {:>10}", "cells", "h (mm)", "Q", "max err", "L2 err");
        for r in &rows {
            println!(
                "{:>4}x{:<3} {:>9.4} {:>6} {:>10.3e} {:>10.3e}",
                r.cells_x,
                r.cells_y,
                r.h * 1e3,
                r.q,
                r.max_error,
                r.l2_error
            );
        }
        for (k, &q) in qs.iter().enumerate() {
            let series: Vec<LightError> = rows.iter().skip(k).step_by(qs.len()).cloned().collect();
            let orders = observed_orders(&series, |r| r.l2_error);
            println!("Q = {q}: observed L2 orders {orders:.2?}");
            for w in series.windows(2) {
                assert!(w[1].l2_error < w[0].l2_error, "Q = {q}: no convergence {series:?}");
            }
        }
    }
}
