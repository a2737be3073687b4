//! Candidates for the symmetric factorization of the tangent, timed side by side on
//! tangents of the beam, voxel-beam and hinge meshes: faer's simplicial and supernodal
//! LDLᵀ / LLᵀ under AMD, RCM and the mesh numbering, against the envelope LDLᵀ on RCM, with
//! the refinement to 1e-13 and to `REFINE_TARGET`. The measurement behind the choice
//! `SymmetricSolver` makes (a benchmark: nothing is asserted). Prints a Markdown table:
//!
//! ```text
//! cargo run --release --example factorization_candidates
//! ```

use crate::fe::assembly::{DofMapBuilder, SparsePattern};
use crate::fe::linear::{
    EnvelopeLdlt, SymmetricSolver, checked_solve, refine, relative_residual, reverse_cuthill_mckee,
};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::cholesky::{self, SymbolicCholesky, SymmetricOrdering};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, Par, Side};

/// Runs every candidate on every mesh and prints one table row per pair.
pub fn factorization_candidates() {
    use crate::fe::mesh::{Axis, Mesh, Order, Side as MeshSide};
    use crate::fe::solid::Solid;
    use crate::material::Law;
    use faer::perm::PermRef;
    use faer::sparse::linalg::SupernodalThreshold;
    use std::time::Instant;

    struct Faer {
        sym: SymbolicCholesky<usize>,
        l: Vec<f64>,
        buf: MemBuffer,
        llt: bool,
        col_ptr: Vec<usize>,
        row_idx: Vec<usize>,
        ok: bool,
    }
    impl Faer {
        fn new(p: &SparsePattern, perm: Option<&[usize]>, supernodal: bool, llt: bool) -> Self {
            let n = p.n;
            let s = SymbolicSparseColMatRef::new_checked(n, n, &p.col_ptr, None, &p.row_idx);
            let inv: Vec<usize> = match perm {
                Some(f) => {
                    let mut v = vec![0; n];
                    for (i, &o) in f.iter().enumerate() {
                        v[o] = i;
                    }
                    v
                }
                None => Vec::new(),
            };
            let ordering = match perm {
                Some(f) => SymmetricOrdering::Custom(PermRef::new_checked(f, &inv, n)),
                None => SymmetricOrdering::Amd,
            };
            let params = cholesky::CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: if supernodal {
                    SupernodalThreshold::FORCE_SUPERNODAL
                } else {
                    SupernodalThreshold::FORCE_SIMPLICIAL
                },
                ..Default::default()
            };
            let sym = cholesky::factorize_symbolic_cholesky(s, Side::Lower, ordering, params).unwrap();
            let req = StackReq::any_of(&[
                sym.factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default()),
                sym.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
                sym.solve_in_place_scratch::<f64>(1, Par::Seq),
            ]);
            Self {
                l: vec![0.0; sym.len_val()],
                sym,
                buf: MemBuffer::new(req),
                llt,
                col_ptr: p.col_ptr.clone(),
                row_idx: p.row_idx.clone(),
                ok: false,
            }
        }
        fn factor(&mut self, values: &[f64]) -> Result<(), String> {
            let n = self.col_ptr.len() - 1;
            let s = SymbolicSparseColMatRef::new_checked(n, n, &self.col_ptr, None, &self.row_idx);
            let m = SparseColMatRef::new(s, values);
            let stack = MemStack::new(&mut self.buf);
            let r = if self.llt {
                self.sym
                    .factorize_numeric_llt(
                        &mut self.l,
                        m,
                        Side::Lower,
                        Default::default(),
                        Par::Seq,
                        stack,
                        Default::default(),
                    )
                    .map(|_| ())
                    .map_err(|e| format!("{e:?}"))
            } else {
                self.sym
                    .factorize_numeric_ldlt(
                        &mut self.l,
                        m,
                        Side::Lower,
                        Default::default(),
                        Par::Seq,
                        stack,
                        Default::default(),
                    )
                    .map(|_| ())
                    .map_err(|e| format!("{e:?}"))
            };
            self.ok = r.is_ok();
            r
        }
        fn solve(&mut self, rhs: &mut [f64]) -> Result<(), String> {
            let stack = MemStack::new(&mut self.buf);
            let (sym, l, llt) = (&self.sym, &self.l, self.llt);
            checked_solve(self.ok, rhs, |m| {
                if llt {
                    cholesky::LltRef::new(sym, l).solve_in_place_with_conj(Conj::No, m, Par::Seq, stack)
                } else {
                    cholesky::LdltRef::new(sym, l).solve_in_place_with_conj(Conj::No, m, Par::Seq, stack)
                }
            })
        }
    }
    enum Cand {
        Faer(Box<Faer>),
        Env(EnvelopeLdlt),
    }
    impl Cand {
        fn factor(&mut self, v: &[f64]) -> Result<(), String> {
            match self {
                Cand::Faer(f) => f.factor(v),
                Cand::Env(e) => e.factor(v),
            }
        }
        fn solve(&mut self, r: &mut [f64]) -> Result<(), String> {
            match self {
                Cand::Faer(f) => f.solve(r),
                Cand::Env(e) => e.solve(r),
            }
        }
        fn len_val(&self) -> usize {
            match self {
                Cand::Faer(f) => f.l.len(),
                Cand::Env(e) => e.len_val(),
            }
        }
        fn flops(&self) -> f64 {
            match self {
                Cand::Faer(f) => match f.sym.raw() {
                    cholesky::SymbolicCholeskyRaw::Simplicial(s) => s
                        .col_ptr()
                        .windows(2)
                        .map(|w| {
                            let c = (w[1] - w[0]).saturating_sub(1) as f64;
                            c * (c + 1.0) / 2.0
                        })
                        .sum(),
                    cholesky::SymbolicCholeskyRaw::Supernodal(_) => f64::NAN,
                },
                Cand::Env(e) => e.flops(),
            }
        }
    }
    fn median(mut v: Vec<f64>) -> f64 {
        v.sort_by(|a, b| a.total_cmp(b));
        v[v.len() / 2]
    }

    // (label, x widths and cells, y widths and cells, moduli by tag)
    type Case = (String, Vec<f64>, Vec<usize>, Vec<f64>, Vec<usize>);
    let beam = |nx: usize, ny: usize| -> Case {
        (format!("beam Q2 {nx}×({ny}+{ny})"), vec![8e-3], vec![nx], vec![2.5e-4, 2.5e-4], vec![ny, ny])
    };
    let cases: Vec<Case> = vec![
        beam(8, 1),
        beam(24, 1),
        beam(64, 2),
        beam(96, 2),
        beam(112, 3),
        ("voxel beam Q2 32×(1+1)".into(), vec![8e-3], vec![32], vec![2.5e-4, 2.5e-4], vec![1, 1]),
        ("hinge Q2 6+8+6 × (2+2)".into(), vec![2e-3, 1e-3, 2e-3], vec![6, 8, 6], vec![1.25e-4, 1.25e-4], vec![2, 2]),
        (
            "hinge ×4 Q2 24+32+24 × (8+8)".into(),
            vec![2e-3, 1e-3, 2e-3],
            vec![24, 32, 24],
            vec![1.25e-4, 1.25e-4],
            vec![8, 8],
        ),
        ("square Q2 40×40".into(), vec![1e-2], vec![40], vec![1e-2], vec![40]),
    ];
    println!(
        "| mesh | equations | candidate | entries of L | multiply–adds | symbolic (ms) | factor (ms) | solve (ms) | first residual | refined to 1e-13 (solves) | refined to REFINE_TARGET (solves) | factor + refined solve to 1e-13 (ms) | factor + refined solve to REFINE_TARGET (ms) |"
    );
    println!("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for (label, xw, xc, yw, yc) in cases {
        let mesh = Mesh::structured(
            &Axis::from_widths(0.0, &xw, &xc),
            &Axis::from_widths(0.0, &yw, &yc),
            Order::Quadratic,
            |ix, iy| if xw.len() == 3 && ix != 1 { 2 } else { iy as u32 },
        );
        let (l, h): (f64, f64) = (xw.iter().sum(), yw.iter().sum());
        let mut b = DofMapBuilder::new(mesh.n_nodes(), 2);
        let left = mesh.side_nodes(MeshSide::Left);
        b.fix_nodes(&left, 0).fix_nodes(&left, 1);
        let nq = 9;
        // Two layers 5 and 4 MPa; hinge tiles 50× stiffer than the hinge.
        let laws: Vec<Law> = mesh
            .tags
            .iter()
            .flat_map(|&t| {
                let g = match t {
                    0 => 5e6,
                    1 => 4e6,
                    _ => 2.5e8,
                };
                std::iter::repeat_n(Law::neo_hookean(g), nq)
            })
            .collect();
        let mut solid = Solid::new(mesh, b.build(), 1e-3, laws).unwrap();
        // Bent into an arc with a tip rotation of 1 rad (geometric stiffness included).
        let r = l;
        let mut u = vec![0.0; solid.u.len()];
        for (a, x) in solid.mesh.nodes.iter().enumerate() {
            let (th, yc) = (x[0] / r, x[1] - h / 2.0);
            u[2 * a] = (r - yc) * th.sin() - x[0];
            u[2 * a + 1] = h / 2.0 + r - (r - yc) * th.cos() - x[1];
        }
        solid.assemble(&u, true).unwrap();
        let p = solid.pattern.clone();
        let values = solid.k_values.clone();
        let n = p.n;
        let rcm = reverse_cuthill_mckee(n, &p.col_ptr, &p.row_idx);
        let identity: Vec<usize> = (0..n).collect();
        let rhs: Vec<f64> = (0..n).map(|i| ((i as f64) * 0.61).sin()).collect();
        type Make<'a> = Box<dyn Fn() -> Cand + 'a>;
        let mut names: Vec<(&str, Make)> = vec![
            ("simplicial LDLᵀ, AMD (today)", Box::new(|| Cand::Faer(Box::new(Faer::new(&p, None, false, false))))),
            ("supernodal LDLᵀ, AMD", Box::new(|| Cand::Faer(Box::new(Faer::new(&p, None, true, false))))),
            ("supernodal LLᵀ, AMD", Box::new(|| Cand::Faer(Box::new(Faer::new(&p, None, true, true))))),
            (
                "simplicial LDLᵀ, mesh numbering",
                Box::new(|| Cand::Faer(Box::new(Faer::new(&p, Some(&identity), false, false)))),
            ),
            ("simplicial LDLᵀ, RCM", Box::new(|| Cand::Faer(Box::new(Faer::new(&p, Some(&rcm), false, false))))),
            ("supernodal LDLᵀ, RCM", Box::new(|| Cand::Faer(Box::new(Faer::new(&p, Some(&rcm), true, false))))),
            ("envelope LDLᵀ, RCM", Box::new(|| Cand::Env(EnvelopeLdlt::new(&p)))),
        ];
        let reps = if n > 4000 { 25 } else { 40 };
        let chosen = SymmetricSolver::new(&p).unwrap();
        println!("| {label} | {n} | SymmetricSolver chooses: {} | | | | | | | | | | |", chosen.factorization());
        for (name, make) in names.drain(..) {
            // The mesh numbering (rows of nodes along the beam) is 20–400× slower:
            // a few repeats tell that.
            let reps = if name.contains("mesh numbering") { 3 } else { reps };
            let t0 = Instant::now();
            let mut c = make();
            let sym_s = t0.elapsed().as_secs_f64();
            let mut fs = Vec::new();
            let mut failed = None;
            for _ in 0..reps {
                let t = Instant::now();
                if let Err(e) = c.factor(&values) {
                    failed = Some(e);
                    break;
                }
                fs.push(t.elapsed().as_secs_f64());
            }
            if let Some(e) = failed {
                println!(
                    "| {label} | {n} | {name} | {} | | {:.2} | failed: {e} | | | | | | |",
                    c.len_val(),
                    sym_s * 1e3
                );
                continue;
            }
            let mut ss = Vec::new();
            let mut x = rhs.clone();
            for _ in 0..reps {
                x.copy_from_slice(&rhs);
                let t = Instant::now();
                c.solve(&mut x).unwrap();
                ss.push(t.elapsed().as_secs_f64());
            }
            let mut w = vec![0.0; n];
            let first = relative_residual(&p, &values, &x, &rhs, &mut w);
            // The refinement before REFINE_TARGET: to 1e-13, three steps at most.
            let old_refine = |c: &mut Cand, xr: &mut [f64], w: &mut [f64], corr: &mut [f64]| {
                let mut count = 1;
                xr.copy_from_slice(&rhs);
                c.solve(xr).unwrap();
                let mut rel = relative_residual(&p, &values, xr, &rhs, w);
                for _ in 0..3 {
                    if rel <= 1e-13 {
                        break;
                    }
                    for i in 0..n {
                        corr[i] = rhs[i] - w[i];
                    }
                    c.solve(corr).unwrap();
                    count += 1;
                    for i in 0..n {
                        xr[i] += corr[i];
                    }
                    rel = relative_residual(&p, &values, xr, &rhs, w);
                }
                (rel, count)
            };
            let new_refine = |c: &mut Cand, xr: &mut [f64], w: &mut [f64], corr: &mut [f64]| {
                let mut count = 0;
                let rel = refine(
                    &mut |v| {
                        count += 1;
                        c.solve(v)
                    },
                    &p,
                    &values,
                    &rhs,
                    xr,
                    w,
                    corr,
                )
                .unwrap();
                (rel, count)
            };
            let (mut xr, mut corr) = (vec![0.0; n], vec![0.0; n]);
            let (old_rel, old_count) = old_refine(&mut c, &mut xr, &mut w, &mut corr);
            let (refined, count) = new_refine(&mut c, &mut xr, &mut w, &mut corr);
            // A Newton iteration's linear algebra: factorization and refined solve.
            let (mut it_old, mut it_new) = (Vec::new(), Vec::new());
            for _ in 0..reps {
                let t = Instant::now();
                c.factor(&values).unwrap();
                old_refine(&mut c, &mut xr, &mut w, &mut corr);
                it_old.push(t.elapsed().as_secs_f64());
                let t = Instant::now();
                c.factor(&values).unwrap();
                new_refine(&mut c, &mut xr, &mut w, &mut corr);
                it_new.push(t.elapsed().as_secs_f64());
            }
            println!(
                "| {label} | {n} | {name} | {} | {:.3e} | {:.2} | {:.3} | {:.3} | {first:.1e} | {old_rel:.1e} ({old_count}) | {refined:.1e} ({count}) | {:.3} | {:.3} |",
                c.len_val(),
                c.flops(),
                sym_s * 1e3,
                median(fs) * 1e3,
                median(ss) * 1e3,
                median(it_old) * 1e3,
                median(it_new) * 1e3
            );
        }
    }
}
