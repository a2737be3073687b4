//! Degrees of freedom and sparse assembly.
//!
//! `DofMap` turns (node, component) into an equation number: fixed components have none,
//! and tied components (a rigid bar: every node of an edge shares one displacement) share
//! one. `SparsePattern` is the CSC pattern of the reduced system, built once per scene
//! together with a scatter table from element-local entries to value slots, so each
//! Newton iteration only overwrites values.

/// Marker for a component without an equation (prescribed).
pub const FIXED: usize = usize::MAX;

#[derive(Clone, Debug)]
pub struct DofMap {
    pub components: usize,
    /// Equation of each node component, `node * components + c`, or [`FIXED`].
    pub eq: Vec<usize>,
    pub n_eq: usize,
}

/// Collects constraints, then numbers the equations.
#[derive(Clone, Debug)]
pub struct DofMapBuilder {
    components: usize,
    fixed: Vec<bool>,
    /// Representative dof of each dof's tie group.
    parent: Vec<usize>,
}

impl DofMapBuilder {
    pub fn new(n_nodes: usize, components: usize) -> Self {
        let n = n_nodes * components;
        Self { components, fixed: vec![false; n], parent: (0..n).collect() }
    }

    pub fn fix(&mut self, node: usize, c: usize) -> &mut Self {
        self.fixed[node * self.components + c] = true;
        self
    }

    pub fn fix_nodes(&mut self, nodes: &[usize], c: usize) -> &mut Self {
        for &n in nodes {
            self.fix(n, c);
        }
        self
    }

    /// All `nodes` share one value of component `c`.
    pub fn tie(&mut self, nodes: &[usize], c: usize) -> &mut Self {
        if let Some(&first) = nodes.first() {
            let root = self.find(first * self.components + c);
            for &n in &nodes[1..] {
                let r = self.find(n * self.components + c);
                self.parent[r] = root;
            }
        }
        self
    }

    fn find(&mut self, mut d: usize) -> usize {
        while self.parent[d] != d {
            self.parent[d] = self.parent[self.parent[d]];
            d = self.parent[d];
        }
        d
    }

    /// A tie group containing a fixed dof is fixed as a whole.
    pub fn build(mut self) -> DofMap {
        let n = self.fixed.len();
        for d in 0..n {
            if self.fixed[d] {
                let r = self.find(d);
                self.fixed[r] = true;
            }
        }
        let mut eq_of_root = vec![FIXED; n];
        let mut eq = vec![FIXED; n];
        let mut n_eq = 0;
        for d in 0..n {
            let r = self.find(d);
            if self.fixed[r] {
                continue;
            }
            if eq_of_root[r] == FIXED {
                eq_of_root[r] = n_eq;
                n_eq += 1;
            }
            eq[d] = eq_of_root[r];
        }
        DofMap { components: self.components, eq, n_eq }
    }
}

impl DofMap {
    /// Equations of the local dofs of an element, `a * components + c`.
    pub fn element_eqs(&self, conn: &[usize], out: &mut Vec<usize>) {
        out.clear();
        for &a in conn {
            for c in 0..self.components {
                out.push(self.eq[a * self.components + c]);
            }
        }
    }

    /// Expands an equation-space vector into every node component (fixed ones untouched).
    pub fn scatter_add(&self, x_eq: &[f64], full: &mut [f64], scale: f64) {
        for (d, &e) in self.eq.iter().enumerate() {
            if e != FIXED {
                full[d] += scale * x_eq[e];
            }
        }
    }
}

/// CSC pattern of the reduced matrix plus the element scatter table.
#[derive(Clone, Debug)]
pub struct SparsePattern {
    pub n: usize,
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
    /// Per element, `ndof × ndof` slots (row-major local (r, s)), or [`FIXED`].
    pub scatter: Vec<usize>,
    pub local_dofs: usize,
}

impl SparsePattern {
    pub fn new(dofs: &DofMap, n_elements: usize, conn: impl Fn(usize) -> Vec<usize>) -> Self {
        let n = dofs.n_eq;
        let mut cols: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (i, c) in cols.iter_mut().enumerate() {
            c.push(i);
        }
        let mut eqs = Vec::new();
        let mut local_dofs = 0;
        for e in 0..n_elements {
            dofs.element_eqs(&conn(e), &mut eqs);
            local_dofs = eqs.len();
            for &s in &eqs {
                if s == FIXED {
                    continue;
                }
                for &r in &eqs {
                    if r != FIXED {
                        cols[s].push(r);
                    }
                }
            }
        }
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for c in &mut cols {
            c.sort_unstable();
            c.dedup();
            row_idx.extend_from_slice(c);
            col_ptr.push(row_idx.len());
        }
        let mut scatter = Vec::with_capacity(n_elements * local_dofs * local_dofs);
        for e in 0..n_elements {
            dofs.element_eqs(&conn(e), &mut eqs);
            for &r in &eqs {
                for &s in &eqs {
                    if r == FIXED || s == FIXED {
                        scatter.push(FIXED);
                    } else {
                        let rows = &row_idx[col_ptr[s]..col_ptr[s + 1]];
                        // present by construction
                        let k = rows.binary_search(&r).unwrap_or(0);
                        scatter.push(col_ptr[s] + k);
                    }
                }
            }
        }
        Self { n, col_ptr, row_idx, scatter, local_dofs }
    }

    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Value slot of the diagonal entry of equation `i`.
    pub fn diagonal_slot(&self, i: usize) -> usize {
        let rows = &self.row_idx[self.col_ptr[i]..self.col_ptr[i + 1]];
        self.col_ptr[i] + rows.binary_search(&i).unwrap_or(0)
    }

    /// Adds a local matrix (row-major, `local_dofs²`) of element `e`.
    pub fn add_element(&self, e: usize, ke: &[f64], values: &mut [f64]) {
        let m = self.local_dofs * self.local_dofs;
        for (slot, v) in self.scatter[e * m..(e + 1) * m].iter().zip(ke) {
            if *slot != FIXED {
                values[*slot] += v;
            }
        }
    }

    /// y = A x.
    pub fn mul(&self, values: &[f64], x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        for c in 0..self.n {
            for k in self.col_ptr[c]..self.col_ptr[c + 1] {
                y[self.row_idx[k]] += values[k] * x[c];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ties_and_fixes_number_equations() {
        let mut b = DofMapBuilder::new(4, 2);
        b.fix(0, 0).fix(0, 1).tie(&[2, 3], 0).tie(&[1, 3], 0);
        let m = b.build();
        assert_eq!(m.eq[0], FIXED);
        assert_eq!(m.eq[2], m.eq[4]);
        assert_eq!(m.eq[4], m.eq[6]);
        assert_eq!(m.n_eq, 4);
        let mut b = DofMapBuilder::new(3, 1);
        b.tie(&[0, 1], 0).fix(1, 0);
        let m = b.build();
        assert_eq!((m.eq[0], m.eq[1], m.n_eq), (FIXED, FIXED, 1));
    }

    #[test]
    fn pattern_assembles_a_chain() {
        // Three 1D two-node "elements" on four nodes, node 0 fixed.
        let mut b = DofMapBuilder::new(4, 1);
        b.fix(0, 0);
        let d = b.build();
        let p = SparsePattern::new(&d, 3, |e| vec![e, e + 1]);
        let mut v = vec![0.0; p.nnz()];
        for e in 0..3 {
            p.add_element(e, &[1.0, -1.0, -1.0, 1.0], &mut v);
        }
        let mut y = vec![0.0; 3];
        p.mul(&v, &[1.0, 2.0, 3.0], &mut y);
        assert_eq!(y, vec![0.0, 0.0, 1.0]);
        assert_eq!(v[p.diagonal_slot(0)], 2.0);
    }
}
