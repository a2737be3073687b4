//! Sparse LU with faer's low-level API: the symbolic factorization (ordering, elimination
//! structure) is computed once per pattern; each Newton iteration only refactors
//! numerically into preallocated storage and solves with preallocated scratch.
//! faer runs sequentially here: parallelism comes from running samples side by side.

use crate::assembly::SparsePattern;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::lu::{self, NumericLu, SymbolicLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par};

pub struct SparseLu {
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, f64>,
    scratch: MemBuffer,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    factored: bool,
}

impl SparseLu {
    pub fn new(pattern: &SparsePattern) -> Result<Self, String> {
        let n = pattern.n;
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &pattern.col_ptr, None, &pattern.row_idx);
        // Simplicial LU: the supernodal variant lost accuracy on stiff-tile/soft-hinge
        // systems (relative residual 1e-9 where simplicial gives 1e-15).
        let params = lu::LuSymbolicParams {
            supernodal_flop_ratio_threshold: faer::sparse::linalg::SupernodalThreshold::FORCE_SIMPLICIAL,
            ..Default::default()
        };
        let symbolic = lu::factorize_symbolic_lu(sym, params).map_err(|e| format!("symbolic LU failed: {e:?}"))?;
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]);
        Ok(Self {
            symbolic,
            numeric: NumericLu::new(),
            scratch: MemBuffer::new(req),
            col_ptr: pattern.col_ptr.clone(),
            row_idx: pattern.row_idx.clone(),
            factored: false,
        })
    }

    /// Numeric refactorization with new values on the same pattern.
    pub fn factor(&mut self, values: &[f64]) -> Result<(), String> {
        let n = self.col_ptr.len() - 1;
        if values.iter().any(|v| !v.is_finite()) {
            self.factored = false;
            return Err("non-finite entry in the system matrix".into());
        }
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &self.col_ptr, None, &self.row_idx);
        let mat = SparseColMatRef::new(sym, values);
        let stack = MemStack::new(&mut self.scratch);
        let r = self.symbolic.factorize_numeric_lu(&mut self.numeric, mat, Par::Seq, stack, Default::default());
        self.factored = r.is_ok();
        r.map(|_| ()).map_err(|e| format!("singular system matrix ({e:?})"))
    }

    /// Solves in place with the last factorization.
    pub fn solve(&mut self, rhs: &mut [f64]) -> Result<(), String> {
        if !self.factored {
            return Err("solve without a valid factorization".into());
        }
        let n = rhs.len();
        let lu = lu::LuRef::new_unchecked(&self.symbolic, &self.numeric);
        let stack = MemStack::new(&mut self.scratch);
        lu.solve_in_place_with_conj(Conj::No, MatMut::from_column_major_slice_mut(rhs, n, 1), Par::Seq, stack);
        if rhs.iter().any(|v| !v.is_finite()) {
            return Err("linear solve produced a non-finite value".into());
        }
        Ok(())
    }
}

impl SparseLu {
    /// Solves A x = b (x overwritten) with up to three steps of iterative refinement
    /// and returns the final relative residual ‖A x − b‖∞/‖b‖∞.
    pub fn solve_refined(
        &mut self,
        pattern: &SparsePattern,
        values: &[f64],
        b: &[f64],
        x: &mut [f64],
        work: &mut [f64],
        correction: &mut [f64],
    ) -> Result<f64, String> {
        x.copy_from_slice(b);
        self.solve(x)?;
        let mut rel = relative_residual(pattern, values, x, b, work);
        for _ in 0..3 {
            if rel <= 1e-13 {
                break;
            }
            for i in 0..b.len() {
                correction[i] = b[i] - work[i];
            }
            self.solve(correction)?;
            for i in 0..b.len() {
                x[i] += correction[i];
            }
            rel = relative_residual(pattern, values, x, b, work);
        }
        Ok(rel)
    }
}

/// ‖A x − b‖∞ / max(‖b‖∞, tiny): the residual check after each solve.
pub fn relative_residual(pattern: &SparsePattern, values: &[f64], x: &[f64], b: &[f64], work: &mut [f64]) -> f64 {
    pattern.mul(values, x, work);
    let mut r: f64 = 0.0;
    let mut s: f64 = 0.0;
    for i in 0..b.len() {
        r = r.max((work[i] - b[i]).abs());
        s = s.max(b[i].abs());
    }
    r / s.max(f64::MIN_POSITIVE)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assembly::DofMapBuilder;

    #[test]
    fn refactor_on_same_pattern_solves_exactly() {
        let mut b = DofMapBuilder::new(6, 1);
        b.fix(0, 0);
        let d = b.build();
        let p = SparsePattern::new(&d, 5, |e| vec![e, e + 1]);
        let mut lu = SparseLu::new(&p).unwrap();
        for k in [1.0, 3.0] {
            let mut v = vec![0.0; p.nnz()];
            for e in 0..5 {
                p.add_element(e, &[k, -k, -k, k], &mut v);
            }
            lu.factor(&v).unwrap();
            // Unit load at the free end of a chain of springs: x_i = (i + 1) / k.
            let mut x = vec![0.0, 0.0, 0.0, 0.0, 1.0];
            let b = x.clone();
            lu.solve(&mut x).unwrap();
            for (i, xi) in x.iter().enumerate() {
                assert!((xi - (i + 1) as f64 / k).abs() < 1e-12);
            }
            let mut w = vec![0.0; 5];
            assert!(relative_residual(&p, &v, &x, &b, &mut w) < 1e-12);
        }
    }
}
