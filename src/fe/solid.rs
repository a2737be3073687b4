//! The total-Lagrangian plane-stress solid: mesh, element values, constraints, loads and
//! the per-quadrature-point laws (the history kept apart from the element), with the
//! residual and exact tangent assembled into a pattern built once.

use crate::fe::assembly::{DofMap, FIXED, SparsePattern};
use crate::fe::element::{ElementValues, Quadrature};
use crate::fe::linear::SymmetricSolver;
use crate::fe::mesh::{MAX_NODES, Mesh};
use crate::material::Law;

/// A force on one node component, N; scaled by the solid's load factor.
#[derive(Clone, Copy, Debug)]
pub struct PointLoad {
    pub node: usize,
    pub component: usize,
    pub value: f64,
}

/// Unilateral frictionless contact of `nodes` with the rigid plane y = `plane_y`
/// (y + u_y ≥ plane_y), enforced by a penalty: a node at or below the plane gets the
/// restoring force −k·gap and stiffness k. The penetration left is |reaction|/k, so
/// `penalty` is chosen large against the element stiffness (the scenes use 1e3 G t).
/// A node exactly on the plane counts as in contact, so the first iteration of a body
/// resting on the plane is not singular.
#[derive(Clone, Debug)]
pub struct Contact {
    pub plane_y: f64,
    pub nodes: Vec<usize>,
    pub penalty: f64,
}

/// Why an assembly could not be completed.
#[derive(Clone, Debug, PartialEq)]
pub enum AssemblyError {
    /// det F ≤ 0 at a quadrature point of `element`.
    Inverted {
        element: usize,
    },
    /// A quadrature point of `element` left its law's domain otherwise (chain locking).
    Inadmissible {
        element: usize,
        reason: String,
    },
    NonFinite,
}

/// Norms reported by one residual assembly.
#[derive(Clone, Copy, Debug, Default)]
pub struct ResidualNorms {
    /// ‖R‖₂ over the equations.
    pub residual: f64,
    /// Scale of the forces in play (‖f_ext‖ + √Σ‖f_int,e‖²), for relative tolerances.
    pub force_scale: f64,
}

pub struct Solid {
    pub mesh: Mesh,
    pub values: ElementValues,
    pub dofs: DofMap,
    pub pattern: SparsePattern,
    /// Out-of-plane thickness t, m.
    pub thickness: f64,
    /// Law at every quadrature point, `[e * n_qp + q]`.
    pub laws: Vec<Law>,
    pub loads: Vec<PointLoad>,
    pub load_factor: f64,
    /// Body force per unit reference volume (N/m³), e.g. weight.
    pub body_force: [f64; 2],
    pub contact: Option<Contact>,
    /// Elements that are part of the body (all by default); an inactive one adds nothing
    /// to the residual or the tangent, and nodes only inactive elements touch must be
    /// fixed by the dof map.
    pub active: Vec<bool>,
    /// Displacement of every node component (fixed ones stay 0).
    pub u: Vec<f64>,
    pub(crate) lu: SymmetricSolver,
    pub(crate) k_values: Vec<f64>,
    pub(crate) r: Vec<f64>,
}

impl Solid {
    /// `laws` holds one law per quadrature point (anything convertible to [`Law`], e.g.
    /// `Vec<NeoClassical>`).
    pub fn new<L: Into<Law>>(mesh: Mesh, dofs: DofMap, thickness: f64, laws: Vec<L>) -> Result<Self, String> {
        let laws: Vec<Law> = laws.into_iter().map(Into::into).collect();
        let values = ElementValues::new(&mesh, &Quadrature::for_order(mesh.order))?;
        if laws.len() != mesh.n_elements() * values.n_qp {
            return Err(format!("{} laws for {} quadrature points", laws.len(), mesh.n_elements() * values.n_qp));
        }
        let pattern = SparsePattern::new(&dofs, mesh.n_elements(), |e| mesh.element(e).to_vec());
        let lu = SymmetricSolver::new(&pattern)?;
        let n = mesh.n_nodes() * 2;
        Ok(Self {
            k_values: vec![0.0; pattern.nnz()],
            r: vec![0.0; dofs.n_eq],
            u: vec![0.0; n],
            active: vec![true; mesh.n_elements()],
            mesh,
            values,
            dofs,
            pattern,
            thickness,
            laws,
            loads: Vec::new(),
            load_factor: 1.0,
            body_force: [0.0, 0.0],
            contact: None,
            lu,
        })
    }

    pub fn n_qp(&self) -> usize {
        self.values.n_qp
    }

    /// Largest shear modulus in the body, for tolerances and penalty scaling.
    pub fn max_modulus(&self) -> f64 {
        self.laws.iter().fold(0.0, |m, l| m.max(l.modulus()))
    }

    /// Deformation gradient at quadrature point q of element e for displacement `u`.
    pub fn deformation_gradient(&self, u: &[f64], e: usize, q: usize) -> [[f64; 2]; 2] {
        let conn = self.mesh.element(e);
        let mut f = [[1.0, 0.0], [0.0, 1.0]];
        for (g, &a) in self.values.grads(e, q).iter().zip(conn) {
            for i in 0..2 {
                f[i][0] += u[2 * a + i] * g[0];
                f[i][1] += u[2 * a + i] * g[1];
            }
        }
        f
    }

    /// Assembles R = f_int − λ f_ext + f_contact (into `self.r`) and, optionally, the
    /// tangent (into the value slots) at displacement `u`.
    pub fn assemble(&mut self, u: &[f64], with_tangent: bool) -> Result<ResidualNorms, AssemblyError> {
        let _phase = crate::profile::scope(crate::profile::Phase::Assembly);
        let npe = self.values.nodes_per_element;
        let nd = 2 * npe;
        self.r.iter_mut().for_each(|v| *v = 0.0);
        if with_tangent {
            self.k_values.iter_mut().for_each(|v| *v = 0.0);
        }
        let mut fe = [0.0f64; 2 * MAX_NODES];
        let mut ke = [0.0f64; 4 * MAX_NODES * MAX_NODES];
        let mut internal_sq = 0.0;
        let bf = self.body_force;
        for e in 0..self.mesh.n_elements() {
            if !self.active[e] {
                continue;
            }
            fe[..nd].iter_mut().for_each(|v| *v = 0.0);
            if with_tangent {
                ke[..nd * nd].iter_mut().for_each(|v| *v = 0.0);
            }
            for q in 0..self.values.n_qp {
                let f = self.deformation_gradient(u, e, q);
                let law = &self.laws[e * self.values.n_qp + q];
                let (p, c) = law.stress_tangent(&f, with_tangent).ok_or_else(|| match law.check(&f) {
                    Err(crate::material::Inadmissible::ChainLocking { .. }) => AssemblyError::Inadmissible {
                        element: e,
                        reason: law.check(&f).err().map(|r| r.to_string()).unwrap_or_default(),
                    },
                    _ => AssemblyError::Inverted { element: e },
                })?;
                let w = self.values.jxw[e * self.values.n_qp + q] * self.thickness;
                let grads = self.values.grads(e, q);
                let shp = self.values.values(q);
                for a in 0..npe {
                    let ga = grads[a];
                    for i in 0..2 {
                        fe[2 * a + i] += w * (p[i][0] * ga[0] + p[i][1] * ga[1] - bf[i] * shp[a]);
                    }
                }
                if with_tangent {
                    // The tangent of a hyperelastic law is symmetric (C_iJkL = C_kLiJ): only
                    // the upper triangle is summed here and mirrored once per element,
                    // which halves the work of the inner loop.
                    for a in 0..npe {
                        let ga = grads[a];
                        for i in 0..2 {
                            // row (a, i): contract w dN_a/dX_J with C_iJkL first.
                            let mut ck = [[0.0; 2]; 2]; // [k][L]
                            for k in 0..2 {
                                for l in 0..2 {
                                    ck[k][l] = w * (ga[0] * c[2 * i][2 * k + l] + ga[1] * c[2 * i + 1][2 * k + l]);
                                }
                            }
                            let row = (2 * a + i) * nd;
                            for k in i..2 {
                                ke[row + 2 * a + k] += ck[k][0] * ga[0] + ck[k][1] * ga[1];
                            }
                            for b in a + 1..npe {
                                let gb = grads[b];
                                let slot = &mut ke[row + 2 * b..row + 2 * b + 2];
                                slot[0] += ck[0][0] * gb[0] + ck[0][1] * gb[1];
                                slot[1] += ck[1][0] * gb[0] + ck[1][1] * gb[1];
                            }
                        }
                    }
                }
            }
            if with_tangent {
                for r in 1..nd {
                    for c in 0..r {
                        ke[r * nd + c] = ke[c * nd + r];
                    }
                }
            }
            let conn = self.mesh.element(e);
            for a in 0..npe {
                for i in 0..2 {
                    let eq = self.dofs.eq[2 * conn[a] + i];
                    if eq != FIXED {
                        self.r[eq] += fe[2 * a + i];
                    }
                    internal_sq += fe[2 * a + i] * fe[2 * a + i];
                }
            }
            if with_tangent {
                self.pattern.add_element(e, &ke[..nd * nd], &mut self.k_values);
            }
        }
        let mut ext_sq = 0.0;
        for l in &self.loads {
            let eq = self.dofs.eq[2 * l.node + l.component];
            let v = self.load_factor * l.value;
            if eq != FIXED {
                self.r[eq] -= v;
            }
            ext_sq += v * v;
        }
        if let Some(ct) = &self.contact {
            for &n in &ct.nodes {
                let eq = self.dofs.eq[2 * n + 1];
                let gap = self.mesh.nodes[n][1] + u[2 * n + 1] - ct.plane_y;
                if gap <= 0.0 && eq != FIXED {
                    self.r[eq] += ct.penalty * gap;
                    if with_tangent {
                        self.k_values[self.pattern.diagonal_slot(eq)] += ct.penalty;
                    }
                }
            }
        }
        let residual = self.r.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !residual.is_finite() {
            return Err(AssemblyError::NonFinite);
        }
        Ok(ResidualNorms { residual, force_scale: ext_sq.sqrt() + internal_sq.sqrt() })
    }

    /// Nominal (first Piola) stress averaged over each element's quadrature points.
    pub fn element_stress(&self) -> Vec<[[f64; 2]; 2]> {
        let nq = self.values.n_qp;
        (0..self.mesh.n_elements())
            .map(|e| {
                let mut s = [[0.0; 2]; 2];
                let mut wsum = 0.0;
                for q in 0..nq {
                    let f = self.deformation_gradient(&self.u, e, q);
                    let w = self.values.jxw[e * nq + q];
                    if let Some(p) = self.laws[e * nq + q].stress(&f) {
                        for i in 0..2 {
                            for j in 0..2 {
                                s[i][j] += w * p[i][j];
                            }
                        }
                    }
                    wsum += w;
                }
                s.map(|r| r.map(|v| v / wsum))
            })
            .collect()
    }

    /// Sum of the internal forces on the given node components: the reaction there.
    pub fn reaction(&self, nodes: &[usize], component: usize) -> f64 {
        let npe = self.values.nodes_per_element;
        let nq = self.values.n_qp;
        let mut total = 0.0;
        let mut mask = vec![false; self.mesh.n_nodes()];
        for &n in nodes {
            mask[n] = true;
        }
        for e in 0..self.mesh.n_elements() {
            let conn = self.mesh.element(e);
            if !self.active[e] || !conn.iter().any(|&a| mask[a]) {
                continue;
            }
            for q in 0..nq {
                let f = self.deformation_gradient(&self.u, e, q);
                let Some(p) = self.laws[e * nq + q].stress(&f) else { continue };
                let w = self.values.jxw[e * nq + q] * self.thickness;
                let grads = self.values.grads(e, q);
                for a in 0..npe {
                    if mask[conn[a]] {
                        total += w * (p[component][0] * grads[a][0] + p[component][1] * grads[a][1]);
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
    pub fn position(&self, n: usize) -> [f64; 2] {
        let x = self.mesh.nodes[n];
        [x[0] + self.u[2 * n], x[1] + self.u[2 * n + 1]]
    }
}
