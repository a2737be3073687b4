//! Sparse direct solvers: the symbolic analysis (ordering, elimination structure) is
//! computed once per pattern; each Newton iteration only refactors numerically into
//! preallocated storage and solves with preallocated scratch. Everything runs
//! sequentially: parallelism comes from running samples side by side.
//!
//! Symmetric systems (the hyperelastic tangent, heat) use LDLᵀ, in one of two forms
//! chosen per pattern by the work each would do ([`ENVELOPE_FLOP_RATIO`]):
//! - an envelope (skyline) LDLᵀ on a reverse Cuthill–McKee ordering, for long thin
//!   meshes (the beams, the hinge), where the band is a few columns of nodes wide. Its
//!   rows are dense, so the kernel is a contiguous dot product. It is hand-written
//!   because it was measured faster (`studies::factorization`, run by
//!   `cargo run --release --example factorization_candidates`): on the beam meshes
//!   1.5–2.3× faster than faer's simplicial LDLᵀ with AMD and about as fast as faer's
//!   supernodal one, while faer's own kernels
//!   on the same RCM ordering gain nothing. The Rust sparse factorizations (faer,
//!   nalgebra-sparse, sprs-ldl) are simplicial or supernodal; banded ones sit in C
//!   libraries (LAPACK's banded Cholesky, SPD only; GSL);
//! - faer's simplicial LDLᵀ with AMD ordering otherwise (squarish meshes, where the
//!   envelope grows with the width), 5–9× faster than the simplicial LU.
//!
//! LDLᵀ does not pivot, so an indefinite or nearly singular tangent can lose accuracy:
//! every solve is refined and its residual checked. A solver whose LDLᵀ breaks down, or
//! whose refined residual is above [`FALLBACK_RESIDUAL`] while LU does at least 10×
//! better on the same system, switches to LU for the rest of its life. When LU is no
//! better, the floor is the conditioning (stiff tiles on a soft hinge reach 1e-7 with
//! either), and LDLᵀ stays.
//! faer's supernodal variants are not used (faer 0.24 reports accuracy problems there).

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
pub(crate) fn checked_solve(
    factored: bool,
    rhs: &mut [f64],
    solve: impl FnOnce(MatMut<'_, f64>),
) -> Result<(), String> {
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

/// Iterative refinement stops at this relative residual: 1e4 below what Newton accepts
/// (1e-6) and 1e3 below [`FALLBACK_RESIDUAL`]. A linear error this small changes the
/// Newton iterate far below its own tolerance. On the beam and hinge tangents the first
/// LDLᵀ solve is at 1e-12–2e-10 and refinement stalls there (conditioning), so a
/// tighter target only adds solves that gain nothing.
pub const REFINE_TARGET: f64 = 1e-10;

/// Solves A x = b (x overwritten) with `solve` and up to three steps of iterative
/// refinement, stopping at [`REFINE_TARGET`] or when a step does not halve the residual
/// (the better iterate is kept); returns the final relative residual ‖A x − b‖∞/‖b‖∞.
pub(crate) fn refine(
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
        if rel <= REFINE_TARGET {
            break;
        }
        for i in 0..b.len() {
            correction[i] = b[i] - work[i];
        }
        solve(correction)?;
        for i in 0..b.len() {
            correction[i] += x[i];
        }
        let trial = relative_residual(pattern, values, correction, b, work);
        if trial < rel {
            x.copy_from_slice(correction);
        }
        let halved = trial <= 0.5 * rel;
        rel = rel.min(trial);
        if !halved {
            break;
        }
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

    /// Multiply–adds of one numeric factorization, Σⱼ cⱼ(cⱼ + 1)/2 over the columns of L
    /// (cⱼ entries below the diagonal): the measure [`EnvelopeLdlt::flops`] uses.
    pub fn flops(&self) -> f64 {
        match self.symbolic.raw() {
            cholesky::SymbolicCholeskyRaw::Simplicial(s) => s
                .col_ptr()
                .windows(2)
                .map(|w| {
                    let c = (w[1] - w[0]).saturating_sub(1) as f64;
                    c * (c + 1.0) / 2.0
                })
                .sum(),
            cholesky::SymbolicCholeskyRaw::Supernodal(_) => f64::INFINITY,
        }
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

/// An envelope factorization is chosen while its multiply–adds are at most this many
/// times those of the sparse (AMD) one. Per multiply–add its dense row kernel was
/// 1.5–3× faster than faer's simplicial kernel on beam, hinge and square Q2 meshes
/// (`studies::factorization`); the lower end keeps it from ever being the slower
/// choice. On the beam meshes the two do about the same work (the envelope has 5–10 %
/// more entries than AMD's factor); a square mesh has 8× the multiply–adds in its
/// envelope and stays sparse.
pub const ENVELOPE_FLOP_RATIO: f64 = 1.5;

/// The LDLᵀ a [`SymmetricSolver`] chose for its pattern.
enum Ldlt {
    Envelope(EnvelopeLdlt),
    Sparse(Box<SparseLdlt>),
}

/// The solver of a symmetric system: LDLᵀ, with LU as the fallback (module doc).
pub struct SymmetricSolver {
    ldlt: Ldlt,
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
        let envelope = EnvelopeLdlt::new(pattern);
        let sparse = SparseLdlt::new(pattern)?;
        // Tallying the envelope's multiply–adds takes time proportional to its size, so
        // an envelope far larger than AMD's factor is ruled out before it is tallied.
        let small = envelope.len_val() <= 4 * sparse.symbolic.len_val();
        let ldlt = if small && envelope.flops() <= ENVELOPE_FLOP_RATIO * sparse.flops() {
            Ldlt::Envelope(envelope)
        } else {
            Ldlt::Sparse(Box::new(sparse))
        };
        Ok(Self {
            ldlt,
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

    /// The factorization in use: "envelope LDLT", "sparse LDLT" or "LU".
    pub fn factorization(&self) -> &'static str {
        match (&self.ldlt, self.use_lu) {
            (_, true) => "LU",
            (Ldlt::Envelope(_), false) => "envelope LDLT",
            (Ldlt::Sparse(_), false) => "sparse LDLT",
        }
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
        let r = match &mut self.ldlt {
            Ldlt::Envelope(e) => e.factor(values),
            Ldlt::Sparse(s) => s.factor(values),
        };
        match r {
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
            _ => match &mut self.ldlt {
                Ldlt::Envelope(e) => e.solve(rhs),
                Ldlt::Sparse(s) => s.solve(rhs),
            },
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

/// Reverse Cuthill–McKee ordering of the graph of a structurally symmetric pattern:
/// `perm[new] = old`. Each connected component starts from a pseudo-peripheral vertex
/// (George–Liu), and neighbours are visited by increasing degree, index breaking ties,
/// so the ordering depends on the pattern only.
pub fn reverse_cuthill_mckee(n: usize, col_ptr: &[usize], row_idx: &[usize]) -> Vec<usize> {
    let degree: Vec<usize> = (0..n).map(|v| col_ptr[v + 1] - col_ptr[v]).collect();
    let mut placed = vec![false; n];
    let mut order = Vec::with_capacity(n);
    let mut level = vec![usize::MAX; n];
    let mut queue = Vec::with_capacity(n);
    let mut neighbours = Vec::new();
    // Breadth-first levels from `root` over the unplaced vertices; returns the visited
    // vertices in order and the eccentricity of `root`.
    let bfs = |root: usize, level: &mut Vec<usize>, queue: &mut Vec<usize>, placed: &[bool]| -> usize {
        for &v in queue.iter() {
            level[v] = usize::MAX;
        }
        queue.clear();
        queue.push(root);
        level[root] = 0;
        let mut head = 0;
        let mut depth = 0;
        while head < queue.len() {
            let v = queue[head];
            head += 1;
            depth = level[v];
            for &w in &row_idx[col_ptr[v]..col_ptr[v + 1]] {
                if !placed[w] && level[w] == usize::MAX {
                    level[w] = level[v] + 1;
                    queue.push(w);
                }
            }
        }
        depth
    };
    for seed in 0..n {
        if placed[seed] {
            continue;
        }
        // The lowest-degree vertex of this component, then pseudo-peripheral search.
        let _ = bfs(seed, &mut level, &mut queue, &placed);
        let mut root = *queue.iter().min_by_key(|&&v| (degree[v], v)).unwrap_or(&seed);
        let mut ecc = bfs(root, &mut level, &mut queue, &placed);
        loop {
            let far =
                queue.iter().filter(|&&v| level[v] == ecc).min_by_key(|&&v| (degree[v], v)).copied().unwrap_or(root);
            let e = bfs(far, &mut level, &mut queue, &placed);
            if e > ecc {
                root = far;
                ecc = e;
            } else {
                let _ = bfs(root, &mut level, &mut queue, &placed);
                break;
            }
        }
        for &v in queue.iter() {
            level[v] = usize::MAX;
        }
        // Cuthill–McKee from the root.
        let begin = order.len();
        order.push(root);
        placed[root] = true;
        let mut head = begin;
        while head < order.len() {
            let v = order[head];
            head += 1;
            neighbours.clear();
            neighbours.extend(row_idx[col_ptr[v]..col_ptr[v + 1]].iter().copied().filter(|&w| !placed[w]));
            neighbours.sort_unstable_by_key(|&w| (degree[w], w));
            for &w in &neighbours {
                placed[w] = true;
                order.push(w);
            }
        }
        queue.clear();
    }
    order.reverse();
    order
}

/// Dot product with four partial sums, so that the compiler can vectorize it; the
/// summation order is fixed, so results do not depend on anything but the inputs.
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut s = [0.0; 4];
    let mut ca = a.chunks_exact(4);
    let mut cb = b.chunks_exact(4);
    for (x, y) in (&mut ca).zip(&mut cb) {
        s[0] += x[0] * y[0];
        s[1] += x[1] * y[1];
        s[2] += x[2] * y[2];
        s[3] += x[3] * y[3];
    }
    let mut t = (s[0] + s[1]) + (s[2] + s[3]);
    for (x, y) in ca.remainder().iter().zip(cb.remainder()) {
        t += x * y;
    }
    t
}

/// LDLᵀ in envelope (skyline) storage on a reverse Cuthill–McKee ordering: row i of L
/// is stored densely from its first nonzero column to the diagonal, which holds dᵢ.
/// Every fill entry of LDLᵀ lies inside this envelope. No pivoting, like
/// [`SparseLdlt`]: the caller refines and checks the residual.
pub struct EnvelopeLdlt {
    /// `perm[new] = old`.
    perm: Vec<usize>,
    /// First stored column of each (permuted) row.
    first: Vec<usize>,
    /// Row i occupies `l[start[i]..start[i + 1]]`, its last entry the diagonal.
    start: Vec<usize>,
    l: Vec<f64>,
    /// Slot in `l` of each stored entry of the pattern on or below the permuted
    /// diagonal; `usize::MAX` above it (its mirror image is read instead).
    slot: Vec<usize>,
    y: Vec<f64>,
    factored: bool,
}

impl EnvelopeLdlt {
    pub fn new(pattern: &SparsePattern) -> Self {
        let _phase = crate::profile::scope(crate::profile::Phase::Symbolic);
        let n = pattern.n;
        let perm = reverse_cuthill_mckee(n, &pattern.col_ptr, &pattern.row_idx);
        let mut inv = vec![0; n];
        for (new, &old) in perm.iter().enumerate() {
            inv[old] = new;
        }
        let mut first: Vec<usize> = (0..n).collect();
        for c in 0..n {
            for &r in &pattern.row_idx[pattern.col_ptr[c]..pattern.col_ptr[c + 1]] {
                let (i, j) = (inv[r], inv[c]);
                let (hi, lo) = if i >= j { (i, j) } else { (j, i) };
                first[hi] = first[hi].min(lo);
            }
        }
        let mut start = Vec::with_capacity(n + 1);
        start.push(0);
        for i in 0..n {
            start.push(start[i] + i - first[i] + 1);
        }
        let mut slot = Vec::with_capacity(pattern.nnz());
        for c in 0..n {
            for &r in &pattern.row_idx[pattern.col_ptr[c]..pattern.col_ptr[c + 1]] {
                let (i, j) = (inv[r], inv[c]);
                slot.push(if i >= j { start[i] + j - first[i] } else { usize::MAX });
            }
        }
        // The storage of L is allocated on the first factorization, once the solver has
        // chosen this factorization over the sparse one (the envelope of a badly ordered
        // pattern can be large).
        Self { l: Vec::new(), perm, first, start, slot, y: vec![0.0; n], factored: false }
    }

    /// Entries of the envelope (the storage of L and D).
    pub fn len_val(&self) -> usize {
        self.start[self.first.len()]
    }

    /// Multiply–adds of one factorization: Σᵢ Σⱼ (j − max(fᵢ, fⱼ)) over the envelope.
    pub fn flops(&self) -> f64 {
        let mut f = 0.0;
        for i in 0..self.first.len() {
            for j in self.first[i]..i {
                f += (j - self.first[i].max(self.first[j])) as f64;
            }
            f += (i - self.first[i]) as f64;
        }
        f
    }

    pub fn factor(&mut self, values: &[f64]) -> Result<(), String> {
        let _phase = crate::profile::scope(crate::profile::Phase::Factorization);
        self.factored = false;
        if values.iter().any(|v| !v.is_finite()) {
            return Err("non-finite entry in the system matrix".into());
        }
        self.l.clear();
        self.l.resize(self.len_val(), 0.0);
        for (&s, &v) in self.slot.iter().zip(values) {
            if s != usize::MAX {
                self.l[s] = v;
            }
        }
        let n = self.first.len();
        for i in 0..n {
            let fi = self.first[i];
            let (done, rest) = self.l.split_at_mut(self.start[i]);
            let row = &mut rest[..i - fi + 1];
            // Row i of U = L D (u_ij = l_ij d_j), by dot products with the finished rows.
            for j in fi..i {
                let fj = self.first[j];
                let k0 = fi.max(fj);
                let rj = &done[self.start[j]..self.start[j + 1]];
                let s = dot(&row[k0 - fi..j - fi], &rj[k0 - fj..j - fj]);
                row[j - fi] -= s;
            }
            let mut d = row[i - fi];
            for j in fi..i {
                let u = row[j - fi];
                let lij = u / done[self.start[j + 1] - 1];
                d -= u * lij;
                row[j - fi] = lij;
            }
            if d == 0.0 || !d.is_finite() {
                return Err(format!("LDLT breakdown at pivot {i} (d = {d:e})"));
            }
            row[i - fi] = d;
        }
        self.factored = true;
        Ok(())
    }

    pub fn solve(&mut self, rhs: &mut [f64]) -> Result<(), String> {
        let (perm, first, start, l, y) = (&self.perm, &self.first, &self.start, &self.l, &mut self.y);
        checked_solve(self.factored, rhs, |mut m| {
            let n = perm.len();
            for (yi, &p) in y.iter_mut().zip(perm) {
                *yi = m[(p, 0)];
            }
            for i in 0..n {
                let s = dot(&l[start[i]..start[i + 1] - 1], &y[first[i]..i]);
                y[i] -= s;
            }
            for i in 0..n {
                y[i] /= l[start[i + 1] - 1];
            }
            for i in (0..n).rev() {
                let xi = y[i];
                let (head, _) = y.split_at_mut(i);
                for (yj, lij) in head[first[i]..].iter_mut().zip(&l[start[i]..start[i + 1] - 1]) {
                    *yj -= lij * xi;
                }
            }
            for (yi, &p) in y.iter().zip(perm) {
                m[(p, 0)] = *yi;
            }
        })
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

    /// A reproducible sequence in [−1, 1) (64-bit LCG), for test matrices.
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
    }

    fn dense(p: &SparsePattern, values: &[f64]) -> nalgebra::DMatrix<f64> {
        let mut m = nalgebra::DMatrix::zeros(p.n, p.n);
        for c in 0..p.n {
            for k in p.col_ptr[c]..p.col_ptr[c + 1] {
                m[(p.row_idx[k], c)] = values[k];
            }
        }
        m
    }

    /// The reference: nalgebra's dense LU with partial pivoting.
    fn dense_solve(p: &SparsePattern, values: &[f64], b: &[f64]) -> Vec<f64> {
        let x = dense(p, values).lu().solve(&nalgebra::DVector::from_column_slice(b)).expect("nonsingular");
        x.iter().copied().collect()
    }

    /// Factors and solves through `SymmetricSolver` (which must pick `factorization`) and
    /// returns (refined relative residual, max relative difference from the dense LU).
    fn against_dense(p: &SparsePattern, v: &[f64], b: &[f64], factorization: &str) -> (f64, f64) {
        let reference = dense_solve(p, v, b);
        let mut s = SymmetricSolver::new(p).unwrap();
        assert_eq!(s.factorization(), factorization);
        s.factor(p, v).unwrap();
        let (mut x, mut w, mut c) = (vec![0.0; p.n], vec![0.0; p.n], vec![0.0; p.n]);
        let rel = s.solve_refined(p, v, b, &mut x, &mut w, &mut c).unwrap();
        assert_eq!(s.fallbacks(), 0);
        (rel, max_rel_diff(&x, &reference))
    }

    fn max_rel_diff(x: &[f64], y: &[f64]) -> f64 {
        let scale = y.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        x.iter().zip(y).fold(0.0_f64, |m, (a, b)| m.max((a - b).abs())) / scale
    }

    /// A banded system whose unknowns are shuffled (so the ordering has to find the
    /// band): overlapping "elements" of `width` consecutive band positions with random
    /// symmetric matrices; `spd` adds MᵀM-type positivity, otherwise the diagonal gets
    /// alternating signs and dominance (indefinite, nonsingular).
    fn shuffled_band(n: usize, width: usize, spd: bool, seed: u64) -> (SparsePattern, Vec<f64>) {
        let mut rng = Lcg(seed);
        let mut shuffle: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            let j = ((rng.next() + 1.0) * 0.5 * (i + 1) as f64) as usize % (i + 1);
            shuffle.swap(i, j);
        }
        let d = DofMapBuilder::new(n, 1).build();
        let n_el = n - width + 1;
        let p = SparsePattern::new(&d, n_el, |e| (e..e + width).map(|k| shuffle[k]).collect());
        let mut v = vec![0.0; p.nnz()];
        for e in 0..n_el {
            let mut ke = vec![0.0; width * width];
            let b: Vec<f64> = (0..width * width).map(|_| rng.next()).collect();
            for r in 0..width {
                for s in 0..width {
                    ke[r * width + s] = if spd {
                        (0..width).map(|k| b[k * width + r] * b[k * width + s]).sum::<f64>()
                    } else {
                        0.5 * (b[r * width + s] + b[s * width + r])
                    };
                }
            }
            p.add_element(e, &ke, &mut v);
        }
        // Diagonal: SPD gets a small shift; indefinite gets ±(row sum + 1), so that the
        // matrix is diagonally dominant with both signs on its diagonal.
        for c in 0..n {
            let row_sum: f64 = (p.col_ptr[c]..p.col_ptr[c + 1]).map(|k| v[k].abs()).sum();
            for k in p.col_ptr[c]..p.col_ptr[c + 1] {
                if p.row_idx[k] == c {
                    v[k] = if spd {
                        v[k] + 1e-3
                    } else if c % 2 == 0 {
                        row_sum + 1.0
                    } else {
                        -(row_sum + 1.0)
                    };
                }
            }
        }
        (p, v)
    }

    fn bandwidth(p: &SparsePattern, perm: &[usize]) -> usize {
        let mut inv = vec![0; p.n];
        for (i, &o) in perm.iter().enumerate() {
            inv[o] = i;
        }
        let mut b = 0;
        for c in 0..p.n {
            for &r in &p.row_idx[p.col_ptr[c]..p.col_ptr[c + 1]] {
                b = b.max(inv[r].abs_diff(inv[c]));
            }
        }
        b
    }

    /// Reverse Cuthill–McKee on a shuffled band of width w finds a bandwidth of at most
    /// w − 1 (the band's own); the shuffled numbering is far wider.
    #[test]
    fn reverse_cuthill_mckee_recovers_a_shuffled_band() {
        for width in [2, 3, 5] {
            let (p, _) = shuffled_band(300, width, true, 7 + width as u64);
            let identity: Vec<usize> = (0..p.n).collect();
            assert!(bandwidth(&p, &identity) > 50, "the shuffle spreads the band");
            let perm = reverse_cuthill_mckee(p.n, &p.col_ptr, &p.row_idx);
            let mut sorted = perm.clone();
            sorted.sort_unstable();
            assert_eq!(sorted, identity, "a permutation");
            assert!(bandwidth(&p, &perm) < width, "width {width}: bandwidth {}", bandwidth(&p, &perm));
        }
    }

    /// The envelope LDLᵀ against the dense LU on random SPD and symmetric indefinite
    /// banded systems, through the solver the rest of the code uses.
    #[test]
    fn envelope_ldlt_matches_a_dense_solve_on_random_banded_systems() {
        for (spd, seed) in [(true, 1), (true, 2), (false, 3), (false, 4)] {
            let (p, v) = shuffled_band(400, 4, spd, seed);
            let mut rng = Lcg(100 + seed);
            let b: Vec<f64> = (0..p.n).map(|_| rng.next()).collect();
            let (rel, err) = against_dense(&p, &v, &b, "envelope LDLT");
            assert!(rel < 1e-12 && err < 1e-10, "spd {spd}: residual {rel:e}, error {err:e}");
            if !spd {
                let neg = dense(&p, &v).symmetric_eigenvalues().iter().filter(|&&e| e < 0.0).count();
                assert!(neg > 100, "indefinite: {neg} negative eigenvalues");
            }
        }
    }

    /// A real tangent: a two-layer Q9 beam bent into an arc (tip rotation 1 rad, so the
    /// geometric stiffness is in the tangent), solved against the dense LU.
    #[test]
    fn envelope_ldlt_matches_a_dense_solve_on_a_bent_beam_tangent() {
        use crate::fe::mesh::{Axis, Mesh, Order, Side as MeshSide};
        use crate::fe::solid::Solid;
        use crate::material::Law;
        let (l, h) = (8e-3, 5e-4);
        let mesh =
            Mesh::structured(&Axis::uniform(0.0, l, 24), &Axis::uniform(0.0, h, 2), Order::Quadratic, |_, iy| {
                iy as u32
            });
        let mut b = DofMapBuilder::new(mesh.n_nodes(), 2);
        let left = mesh.side_nodes(MeshSide::Left);
        b.fix_nodes(&left, 0).fix_nodes(&left, 1);
        let laws: Vec<Law> = mesh
            .tags
            .iter()
            .flat_map(|&t| std::iter::repeat_n(Law::neo_hookean(if t == 0 { 5e6 } else { 4e6 }), 9))
            .collect();
        let mut solid = Solid::new(mesh, b.build(), 1e-3, laws).unwrap();
        let mut u = vec![0.0; solid.u.len()];
        for (a, x) in solid.mesh.nodes.iter().enumerate() {
            let (th, yc) = (x[0] / l, x[1] - h / 2.0);
            u[2 * a] = (l - yc) * th.sin() - x[0];
            u[2 * a + 1] = h / 2.0 + l - (l - yc) * th.cos() - x[1];
        }
        solid.assemble(&u, true).unwrap();
        let (p, v) = (solid.pattern.clone(), solid.k_values.clone());
        let (rel, err) = against_dense(&p, &v, &solid.r, "envelope LDLT");
        assert!(rel <= REFINE_TARGET && err < 1e-8, "residual {rel:e}, error {err:e}");
    }

    /// A square grid: the envelope would do several times the work of AMD, so the
    /// solver keeps the sparse factorization, which also matches the dense solve.
    #[test]
    fn square_grid_keeps_the_sparse_factorization() {
        let k = 30;
        let mut b = DofMapBuilder::new((k + 1) * (k + 1), 1);
        b.fix(0, 0);
        let d = b.build();
        let node = |i: usize, j: usize| j * (k + 1) + i;
        let p = SparsePattern::new(&d, k * k, |e| {
            let (i, j) = (e % k, e / k);
            vec![node(i, j), node(i + 1, j), node(i + 1, j + 1), node(i, j + 1)]
        });
        // The Q1 Laplacian element matrix on a unit square cell.
        let ke = [4.0, -1.0, -2.0, -1.0, -1.0, 4.0, -1.0, -2.0, -2.0, -1.0, 4.0, -1.0, -1.0, -2.0, -1.0, 4.0]
            .map(|x| x / 6.0);
        let mut v = vec![0.0; p.nnz()];
        for e in 0..k * k {
            p.add_element(e, &ke, &mut v);
        }
        let rhs: Vec<f64> = (0..p.n).map(|i| ((i as f64) * 0.37).sin()).collect();
        let (rel, err) = against_dense(&p, &v, &rhs, "sparse LDLT");
        assert!(rel <= REFINE_TARGET && err < 1e-9, "residual {rel:e}, error {err:e}");
    }

    /// Refinement with a factorization of a slightly different matrix (1e-4 relative):
    /// each step gains about four orders (1e-4 → 1e-8 → 1e-12), so it reaches the target
    /// after two corrections, where a single solve stays at about 1e-4.
    #[test]
    fn refinement_reaches_the_target_from_an_inexact_factorization() {
        let (p, v) = shuffled_band(200, 3, true, 11);
        let perturbed: Vec<f64> = v.iter().map(|x| x * (1.0 + 1e-4)).collect();
        let mut env = EnvelopeLdlt::new(&p);
        env.factor(&perturbed).unwrap();
        let b: Vec<f64> = (0..p.n).map(|i| 1.0 + (i % 7) as f64).collect();
        let (mut x, mut w, mut c) = (vec![0.0; p.n], vec![0.0; p.n], vec![0.0; p.n]);
        let mut solves = 0;
        let rel = refine(
            &mut |r| {
                solves += 1;
                env.solve(r)
            },
            &p,
            &v,
            &b,
            &mut x,
            &mut w,
            &mut c,
        )
        .unwrap();
        let mut x1 = b.clone();
        env.solve(&mut x1).unwrap();
        let first = relative_residual(&p, &v, &x1, &b, &mut w);
        assert!(first > 1e-5, "one solve is inexact: {first:e}");
        assert!(rel <= 1e-11 && solves == 3, "{rel:e} after {solves} solves");
        assert!(max_rel_diff(&x, &dense_solve(&p, &v, &b)) < 1e-9);
    }
}
