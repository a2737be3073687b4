//! Sparse direct solvers with faer's low-level API: the symbolic factorization
//! (ordering, elimination structure) is computed once per pattern; each Newton iteration
//! only refactors numerically into preallocated storage and solves with preallocated
//! scratch. faer runs sequentially here: parallelism comes from running samples side by
//! side.
//!
//! Symmetric systems (the hyperelastic tangent, heat) use a simplicial LDLᵀ with AMD
//! ordering, 5–9× faster than the simplicial LU on the beam meshes (`morphgen bench`).
//! LDLᵀ does not pivot, so an indefinite or nearly singular tangent can lose accuracy:
//! every solve is refined and its residual checked. A solver whose LDLᵀ breaks down, or
//! whose refined residual is above [`FALLBACK_RESIDUAL`] while LU does at least 10×
//! better on the same system, switches to LU for the rest of its life. When LU is no
//! better, the floor is the conditioning (stiff tiles on a soft hinge reach 1e-7 with
//! either), and LDLᵀ stays.
//! The supernodal variants are not used (faer 0.24 reports accuracy problems there).

use crate::fe::assembly::SparsePattern;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::cholesky::{self, SymbolicCholesky, SymmetricOrdering};
use faer::sparse::linalg::lu::{self, NumericLu, SymbolicLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

/// Refined relative residual above which a symmetric solver tries LU: 10× below what
/// Newton accepts (1e-6).
pub const FALLBACK_RESIDUAL: f64 = 1e-7;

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
        let _phase = crate::profile::scope(crate::profile::Phase::Symbolic);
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
        let _phase = crate::profile::scope(crate::profile::Phase::Factorization);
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
        let lu = lu::LuRef::new_unchecked(&self.symbolic, &self.numeric);
        let stack = MemStack::new(&mut self.scratch);
        checked_solve(self.factored, rhs, |m| lu.solve_in_place_with_conj(Conj::No, m, Par::Seq, stack))
    }
}

/// A triangular solve in place between the checks both factorizations need: a valid
/// factorization before, finite values after.
fn checked_solve(factored: bool, rhs: &mut [f64], solve: impl FnOnce(MatMut<'_, f64>)) -> Result<(), String> {
    let _phase = crate::profile::scope(crate::profile::Phase::Solve);
    if !factored {
        return Err("solve without a valid factorization".into());
    }
    let n = rhs.len();
    solve(MatMut::from_column_major_slice_mut(rhs, n, 1));
    if rhs.iter().any(|v| !v.is_finite()) {
        return Err("linear solve produced a non-finite value".into());
    }
    Ok(())
}

/// Solves A x = b (x overwritten) with `solve` and up to three steps of iterative
/// refinement; returns the final relative residual ‖A x − b‖∞/‖b‖∞.
fn refine(
    solve: &mut dyn FnMut(&mut [f64]) -> Result<(), String>,
    pattern: &SparsePattern,
    values: &[f64],
    b: &[f64],
    x: &mut [f64],
    work: &mut [f64],
    correction: &mut [f64],
) -> Result<f64, String> {
    let _phase = crate::profile::scope(crate::profile::Phase::Solve);
    x.copy_from_slice(b);
    solve(x)?;
    let mut rel = relative_residual(pattern, values, x, b, work);
    for _ in 0..3 {
        if rel <= 1e-13 {
            break;
        }
        for i in 0..b.len() {
            correction[i] = b[i] - work[i];
        }
        solve(correction)?;
        for i in 0..b.len() {
            x[i] += correction[i];
        }
        rel = relative_residual(pattern, values, x, b, work);
    }
    Ok(rel)
}

impl SparseLu {
    /// Solves A x = b with iterative refinement; see [`SymmetricSolver::solve_refined`].
    pub fn solve_refined(
        &mut self,
        pattern: &SparsePattern,
        values: &[f64],
        b: &[f64],
        x: &mut [f64],
        work: &mut [f64],
        correction: &mut [f64],
    ) -> Result<f64, String> {
        refine(&mut |r| self.solve(r), pattern, values, b, x, work, correction)
    }
}

/// Simplicial LDLᵀ of a symmetric matrix stored with both triangles (the lower is read).
pub struct SparseLdlt {
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    scratch: MemBuffer,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    factored: bool,
}

impl SparseLdlt {
    pub fn new(pattern: &SparsePattern) -> Result<Self, String> {
        let _phase = crate::profile::scope(crate::profile::Phase::Symbolic);
        let n = pattern.n;
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &pattern.col_ptr, None, &pattern.row_idx);
        let params = cholesky::CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: faer::sparse::linalg::SupernodalThreshold::FORCE_SIMPLICIAL,
            ..Default::default()
        };
        let symbolic = cholesky::factorize_symbolic_cholesky(sym, Side::Lower, SymmetricOrdering::Amd, params)
            .map_err(|e| format!("symbolic LDLT failed: {e:?}"))?;
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]);
        Ok(Self {
            l_values: vec![0.0; symbolic.len_val()],
            symbolic,
            scratch: MemBuffer::new(req),
            col_ptr: pattern.col_ptr.clone(),
            row_idx: pattern.row_idx.clone(),
            factored: false,
        })
    }

    pub fn factor(&mut self, values: &[f64]) -> Result<(), String> {
        let _phase = crate::profile::scope(crate::profile::Phase::Factorization);
        let n = self.col_ptr.len() - 1;
        self.factored = false;
        if values.iter().any(|v| !v.is_finite()) {
            return Err("non-finite entry in the system matrix".into());
        }
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &self.col_ptr, None, &self.row_idx);
        let mat = SparseColMatRef::new(sym, values);
        let stack = MemStack::new(&mut self.scratch);
        self.symbolic
            .factorize_numeric_ldlt(
                &mut self.l_values,
                mat,
                Side::Lower,
                Default::default(),
                Par::Seq,
                stack,
                Default::default(),
            )
            .map_err(|e| format!("LDLT failed ({e:?})"))?;
        self.factored = self.l_values.iter().all(|v| v.is_finite());
        if self.factored { Ok(()) } else { Err("LDLT produced a non-finite factor".into()) }
    }

    pub fn solve(&mut self, rhs: &mut [f64]) -> Result<(), String> {
        let ldlt = cholesky::LdltRef::new(&self.symbolic, &self.l_values);
        let stack = MemStack::new(&mut self.scratch);
        checked_solve(self.factored, rhs, |m| ldlt.solve_in_place_with_conj(Conj::No, m, Par::Seq, stack))
    }
}

/// The solver of a symmetric system: LDLᵀ, with LU as the fallback (module doc).
pub struct SymmetricSolver {
    ldlt: SparseLdlt,
    /// Built on first need from the pattern the caller passes.
    lu: Option<SparseLu>,
    use_lu: bool,
    /// Residual above which LU is tried; raised when LU proves no better (the floor is
    /// then the conditioning, not the missing pivoting).
    threshold: f64,
    fallbacks: usize,
    /// MORPHGEN_DEBUG_LINEAR, read once: the solve path is hot.
    debug: bool,
}

impl SymmetricSolver {
    pub fn new(pattern: &SparsePattern) -> Result<Self, String> {
        Ok(Self {
            ldlt: SparseLdlt::new(pattern)?,
            lu: None,
            use_lu: false,
            threshold: FALLBACK_RESIDUAL,
            fallbacks: 0,
            debug: std::env::var_os("MORPHGEN_DEBUG_LINEAR").is_some(),
        })
    }

    /// Times this solver switched from LDLᵀ to LU (0 or 1).
    pub fn fallbacks(&self) -> usize {
        self.fallbacks
    }

    fn factor_lu(&mut self, pattern: &SparsePattern, values: &[f64]) -> Result<(), String> {
        if self.lu.is_none() {
            self.lu = Some(SparseLu::new(pattern)?);
        }
        self.lu.as_mut().map_or(Err("no LU".to_string()), |lu| lu.factor(values))
    }

    fn switch_to_lu(&mut self) {
        if self.debug {
            eprintln!("LDLT -> LU fallback");
        }
        self.use_lu = true;
        self.fallbacks += 1;
    }

    /// Numeric refactorization of the matrix with `values` on `pattern` (the pattern this
    /// solver was built for).
    pub fn factor(&mut self, pattern: &SparsePattern, values: &[f64]) -> Result<(), String> {
        if self.use_lu {
            return self.factor_lu(pattern, values);
        }
        match self.ldlt.factor(values) {
            Ok(()) => Ok(()),
            Err(e) if e.starts_with("non-finite entry") => Err(e),
            Err(_) => {
                self.switch_to_lu();
                self.factor_lu(pattern, values)
            }
        }
    }

    pub fn solve(&mut self, rhs: &mut [f64]) -> Result<(), String> {
        match (&mut self.lu, self.use_lu) {
            (Some(lu), true) => lu.solve(rhs),
            _ => self.ldlt.solve(rhs),
        }
    }

    /// Solves A x = b with iterative refinement and returns the relative residual. An
    /// LDLᵀ solve above the threshold is redone with LU; LU is kept when it is at least
    /// 10× more accurate, otherwise the LDLᵀ answer stands and the threshold rises.
    pub fn solve_refined(
        &mut self,
        pattern: &SparsePattern,
        values: &[f64],
        b: &[f64],
        x: &mut [f64],
        work: &mut [f64],
        correction: &mut [f64],
    ) -> Result<f64, String> {
        let rel = refine(&mut |r| self.solve(r), pattern, values, b, x, work, correction);
        if self.debug {
            eprintln!("refined residual {rel:?} (lu: {})", self.use_lu);
        }
        let r = match rel {
            Ok(r) if r <= self.threshold || self.use_lu => return Ok(r),
            Err(e) if self.use_lu => return Err(e),
            Ok(r) => r,
            Err(_) => f64::INFINITY,
        };
        // Rare (a poorly conditioned tangent): the copy is not on the common path.
        let ldlt_x = x.to_vec();
        self.factor_lu(pattern, values)?;
        let lu = self.lu.as_mut().ok_or("no LU")?;
        let lu_r = refine(&mut |v| lu.solve(v), pattern, values, b, x, work, correction)?;
        if lu_r < 0.1 * r {
            self.switch_to_lu();
            Ok(lu_r)
        } else {
            x.copy_from_slice(&ldlt_x);
            self.threshold = 10.0 * r;
            Ok(r)
        }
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
    use crate::fe::assembly::DofMapBuilder;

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

    /// A symmetric indefinite matrix with a zero leading pivot: LDLᵀ without pivoting
    /// breaks down, the solver switches to LU and still solves exactly.
    #[test]
    fn symmetric_solver_falls_back_to_lu_on_a_zero_pivot() {
        let d = DofMapBuilder::new(2, 1).build();
        let p = SparsePattern::new(&d, 1, |_| vec![0, 1]);
        let mut v = vec![0.0; p.nnz()];
        p.add_element(0, &[0.0, 1.0, 1.0, 0.0], &mut v);
        let mut s = SymmetricSolver::new(&p).unwrap();
        s.factor(&p, &v).unwrap();
        let b = [2.0, 3.0];
        let (mut x, mut w, mut c) = (vec![0.0; 2], vec![0.0; 2], vec![0.0; 2]);
        let rel = s.solve_refined(&p, &v, &b, &mut x, &mut w, &mut c).unwrap();
        assert!(rel < 1e-14 && (x[0] - 3.0).abs() < 1e-14 && (x[1] - 2.0).abs() < 1e-14, "{x:?} {rel}");
        assert_eq!(s.fallbacks(), 1);
    }

    /// The LDLᵀ path on an SPD chain of springs: exact, no fallback.
    #[test]
    fn symmetric_solver_uses_ldlt_on_spd() {
        let mut b = DofMapBuilder::new(6, 1);
        b.fix(0, 0);
        let d = b.build();
        let p = SparsePattern::new(&d, 5, |e| vec![e, e + 1]);
        let mut v = vec![0.0; p.nnz()];
        for e in 0..5 {
            p.add_element(e, &[2.0, -2.0, -2.0, 2.0], &mut v);
        }
        let mut s = SymmetricSolver::new(&p).unwrap();
        s.factor(&p, &v).unwrap();
        let rhs = [0.0, 0.0, 0.0, 0.0, 1.0];
        let (mut x, mut w, mut c) = (vec![0.0; 5], vec![0.0; 5], vec![0.0; 5]);
        let rel = s.solve_refined(&p, &v, &rhs, &mut x, &mut w, &mut c).unwrap();
        for (i, xi) in x.iter().enumerate() {
            assert!((xi - (i + 1) as f64 / 2.0).abs() < 1e-12);
        }
        assert!(rel < 1e-13);
        assert_eq!(s.fallbacks(), 0);
    }
}
