//! The total-Lagrangian 3-D solid on a [`HexMesh`]: the same toolkit as the plane body
//! (element values of dimension 3, a DOF map of three components per node, the CSC
//! pattern built once, the symmetric sparse factorisation), with a [`Law3D`] at every
//! quadrature point. The law type is a parameter, so its kernel is monomorphised.

use crate::fe::assembly::{DofMap, FIXED, SparsePattern};
use crate::fe::element::{ElementValues, Quadrature};
use crate::fe::linear::SymmetricSolver;
use crate::fe::mesh::HexMesh;
use crate::fe::newton::StepFailure;
use crate::fe::solid::{AssemblyError, PointLoad, ResidualNorms};
use crate::material::solid3d::{Law3D, Tensor3};

pub struct Solid3D<L: Law3D> {
    pub mesh: HexMesh,
    pub values: ElementValues<3>,
    pub dofs: DofMap,
    pub pattern: SparsePattern,
    /// Law at every quadrature point, `[e * n_qp + q]`.
    pub laws: Vec<L>,
    pub loads: Vec<PointLoad>,
    pub load_factor: f64,
    /// Body force per unit reference volume, N/m³.
    pub body_force: [f64; 3],
    /// Displacement of every node component; fixed components keep the value set here
    /// (prescribed displacements).
    pub u: Vec<f64>,
    lu: SymmetricSolver,
    k_values: Vec<f64>,
    r: Vec<f64>,
}

impl<L: Law3D> Solid3D<L> {
    pub fn new(mesh: HexMesh, dofs: DofMap, laws: Vec<L>) -> Result<Self, String> {
        if dofs.components != 3 || dofs.eq.len() != 3 * mesh.n_nodes() {
            return Err(format!("a 3-D body needs 3 components per node, got a map of {} components", dofs.components));
        }
        let values = ElementValues::<3>::new(&mesh, &Quadrature::<3>::full(mesh.order))?;
        if laws.len() != mesh.n_elements() * values.n_qp {
            return Err(format!("{} laws for {} quadrature points", laws.len(), mesh.n_elements() * values.n_qp));
        }
        let pattern = SparsePattern::new(&dofs, mesh.n_elements(), |e| mesh.element(e).to_vec());
        let lu = SymmetricSolver::new(&pattern)?;
        Ok(Self {
            k_values: vec![0.0; pattern.nnz()],
            r: vec![0.0; dofs.n_eq],
            u: vec![0.0; 3 * mesh.n_nodes()],
            mesh,
            values,
            dofs,
            pattern,
            laws,
            loads: Vec::new(),
            load_factor: 1.0,
            body_force: [0.0; 3],
            lu,
        })
    }

    /// Deformation gradient at quadrature point q of element e for displacement `u`.
    pub fn deformation_gradient(&self, u: &[f64], e: usize, q: usize) -> Tensor3 {
        let mut f = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        for (g, &a) in self.values.grads(e, q).iter().zip(self.mesh.element(e)) {
            for (i, row) in f.iter_mut().enumerate() {
                for (j, v) in row.iter_mut().enumerate() {
                    *v += u[3 * a + i] * g[j];
                }
            }
        }
        f
    }

    /// Assembles R = f_int − λ f_ext (into the residual) and, optionally, the tangent.
    pub fn assemble(&mut self, u: &[f64], with_tangent: bool) -> Result<ResidualNorms, AssemblyError> {
        let npe = self.values.nodes_per_element;
        let nd = 3 * npe;
        let nq = self.values.n_qp;
        self.r.iter_mut().for_each(|v| *v = 0.0);
        if with_tangent {
            self.k_values.iter_mut().for_each(|v| *v = 0.0);
        }
        let mut fe = vec![0.0; nd];
        let mut ke = vec![0.0; nd * nd];
        let mut internal_sq = 0.0;
        for e in 0..self.mesh.n_elements() {
            fe.iter_mut().for_each(|v| *v = 0.0);
            if with_tangent {
                ke.iter_mut().for_each(|v| *v = 0.0);
            }
            for q in 0..nq {
                let f = self.deformation_gradient(u, e, q);
                let (p, c) = self.laws[e * nq + q]
                    .stress_tangent(&f, with_tangent)
                    .ok_or(AssemblyError::Inverted { element: e })?;
                let w = self.values.jxw[e * nq + q];
                let grads = self.values.grads(e, q);
                let shp = self.values.values(q);
                for a in 0..npe {
                    let ga = grads[a];
                    for i in 0..3 {
                        let pg = p[i][0] * ga[0] + p[i][1] * ga[1] + p[i][2] * ga[2];
                        fe[3 * a + i] += w * (pg - self.body_force[i] * shp[a]);
                    }
                }
                if with_tangent {
                    for a in 0..npe {
                        let ga = grads[a];
                        for i in 0..3 {
                            // w dN_a/dX_J C_iJkL, then contracted with dN_b/dX_L.
                            let mut ck = [[0.0; 3]; 3];
                            for (k, row) in ck.iter_mut().enumerate() {
                                for (l, v) in row.iter_mut().enumerate() {
                                    *v = w
                                        * (ga[0] * c[3 * i][3 * k + l]
                                            + ga[1] * c[3 * i + 1][3 * k + l]
                                            + ga[2] * c[3 * i + 2][3 * k + l]);
                                }
                            }
                            let row = (3 * a + i) * nd;
                            for (b, gb) in grads.iter().enumerate() {
                                for k in 0..3 {
                                    ke[row + 3 * b + k] += ck[k][0] * gb[0] + ck[k][1] * gb[1] + ck[k][2] * gb[2];
                                }
                            }
                        }
                    }
                }
            }
            let conn = self.mesh.element(e);
            for a in 0..npe {
                for i in 0..3 {
                    let eq = self.dofs.eq[3 * conn[a] + i];
                    if eq != FIXED {
                        self.r[eq] += fe[3 * a + i];
                    }
                    internal_sq += fe[3 * a + i] * fe[3 * a + i];
                }
            }
            if with_tangent {
                self.pattern.add_element(e, &ke, &mut self.k_values);
            }
        }
        let mut ext_sq = 0.0;
        for l in &self.loads {
            let eq = self.dofs.eq[3 * l.node + l.component];
            let v = self.load_factor * l.value;
            if eq != FIXED {
                self.r[eq] -= v;
            }
            ext_sq += v * v;
        }
        let residual = self.r.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !residual.is_finite() {
            return Err(AssemblyError::NonFinite);
        }
        Ok(ResidualNorms { residual, force_scale: ext_sq.sqrt() + internal_sq.sqrt() })
    }

    /// Newton from the current `u` (prescribed components as set there), halving a step
    /// only where it would invert an element, until
    /// ‖R‖ ≤ rel_tol · max(force scale, μ_max h_min²); returns the residual norm of every
    /// iteration. Quadratic convergence is what the exact tangent buys.
    pub fn solve(&mut self, rel_tol: f64, max_iterations: usize) -> Result<Vec<f64>, StepFailure> {
        let floor = self.laws.iter().fold(0.0f64, |m, l| m.max(l.modulus())) * self.mesh.min_cell_size().powi(2);
        let n = self.dofs.n_eq;
        let (mut du, mut work, mut rhs, mut corr) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut history = Vec::new();
        for _ in 0..=max_iterations {
            let u = self.u.clone();
            let norms = self.assemble(&u, true)?;
            history.push(norms.residual);
            if norms.residual <= rel_tol * norms.force_scale.max(floor) {
                return Ok(history);
            }
            for (r, v) in rhs.iter_mut().zip(&self.r) {
                *r = -v;
            }
            self.lu.factor(&self.pattern, &self.k_values).map_err(StepFailure::Linear)?;
            let lr = self
                .lu
                .solve_refined(&self.pattern, &self.k_values, &rhs, &mut du, &mut work, &mut corr)
                .map_err(StepFailure::Linear)?;
            if lr > 1e-6 {
                return Err(StepFailure::Inaccurate { residual: lr });
            }
            // A step that inverts an element is halved (a guess far from equilibrium,
            // e.g. a prescribed face moved ahead of the interior); near the solution the
            // full step is taken and the convergence stays quadratic.
            let base = self.u.clone();
            let mut alpha = 1.0;
            for halving in 0..=10 {
                self.u.copy_from_slice(&base);
                self.dofs.scatter_add(&du, &mut self.u, alpha);
                let trial = self.u.clone();
                match self.assemble(&trial, false) {
                    Ok(_) => break,
                    Err(e) if halving == 10 => return Err(e.into()),
                    Err(_) => alpha *= 0.5,
                }
            }
        }
        let last = history.last().copied().unwrap_or(f64::NAN);
        Err(StepFailure::Diverged { residual: last, tolerance: rel_tol })
    }

    /// Sum of the internal forces on the given node components: the reaction there.
    pub fn reaction(&self, nodes: &[usize], component: usize) -> f64 {
        let nq = self.values.n_qp;
        let mut mask = vec![false; self.mesh.n_nodes()];
        for &n in nodes {
            mask[n] = true;
        }
        let mut total = 0.0;
        for e in 0..self.mesh.n_elements() {
            let conn = self.mesh.element(e);
            if !conn.iter().any(|&a| mask[a]) {
                continue;
            }
            for q in 0..nq {
                let f = self.deformation_gradient(&self.u, e, q);
                let Some((p, _)) = self.laws[e * nq + q].stress_tangent(&f, false) else { continue };
                let w = self.values.jxw[e * nq + q];
                for (g, &a) in self.values.grads(e, q).iter().zip(conn) {
                    if mask[a] {
                        let row = p[component];
                        total += w * (row[0] * g[0] + row[1] * g[1] + row[2] * g[2]);
                    }
                }
            }
        }
        total
    }

    /// Tangent values of the last assembly (for verification tests).
    pub fn k_values_for_test(&self) -> &[f64] {
        &self.k_values
    }

    /// Residual of the last assembly, per equation.
    pub fn residual_for_test(&self) -> &[f64] {
        &self.r
    }

    /// Deformed position of node n.
    pub fn position(&self, n: usize) -> [f64; 3] {
        let x = self.mesh.nodes[n];
        [x[0] + self.u[3 * n], x[1] + self.u[3 * n + 1], x[2] + self.u[3 * n + 2]]
    }
}
