//! The 3-D body on hexahedra: the compressible neo-Hookean law's stress and tangent against
//! finite differences, the assembled tangent against a central difference of the
//! assembled residual (Q8, Q27), the patch test (a homogeneous deformation reproduced
//! exactly by Q8 and Q27), a uniaxial large stretch against the closed-form answer with
//! Newton converging quadratically, and the VTU cells in VTK's node numbering.

use morphgen::fe::assembly::{DofMap, DofMapBuilder};
use morphgen::fe::mesh::{Axis, Face, HexMesh, Order};
use morphgen::fe::solid3d::Solid3D;
use morphgen::material::solid3d::{CompressibleNeoHookean, Law3D, Tensor3};

fn law() -> CompressibleNeoHookean {
    CompressibleNeoHookean::from_poisson(2e5, 0.45)
}

/// A small pseudo-random sequence (no dependency, reproducible).
fn lcg(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
}

fn body(mesh: HexMesh, dofs: DofMap) -> Solid3D<CompressibleNeoHookean> {
    let nq = (mesh.order.step() + 1).pow(3);
    let laws = vec![law(); mesh.n_elements() * nq];
    Solid3D::new(mesh, dofs, laws).unwrap()
}

/// P = ∂W/∂F and ∂P/∂F by central differences at a general F (det F ≈ 1.3).
#[test]
fn neo_hookean_3d_stress_and_tangent_are_derivatives() {
    let l = law();
    let f: Tensor3 = [[1.2, 0.15, -0.05], [0.1, 0.95, 0.2], [-0.1, 0.05, 1.1]];
    let (p, c) = l.stress_tangent(&f, true).unwrap();
    let h = 1e-6;
    for k in 0..3 {
        for m in 0..3 {
            let (mut a, mut b) = (f, f);
            a[k][m] += h;
            b[k][m] -= h;
            let dw = (l.energy(&a).unwrap() - l.energy(&b).unwrap()) / (2.0 * h);
            assert!((dw - p[k][m]).abs() < 1e-6 * l.mu, "P[{k}][{m}]: {dw} vs {}", p[k][m]);
            let (pa, pb) = (l.stress_tangent(&a, false).unwrap().0, l.stress_tangent(&b, false).unwrap().0);
            for i in 0..3 {
                for j in 0..3 {
                    let fd = (pa[i][j] - pb[i][j]) / (2.0 * h);
                    let exact = c[3 * i + j][3 * k + m];
                    assert!((fd - exact).abs() < 1e-5 * l.mu, "C[{i}{j}][{k}{m}]: {fd} vs {exact}");
                }
            }
        }
    }
    // Stress free and of modulus μ at F = I; outside the domain, None.
    let (p0, _) = l.stress_tangent(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], false).unwrap();
    assert!(p0.iter().flatten().all(|v| v.abs() < 1e-9));
    assert!(l.stress_tangent(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -0.1]], true).is_none());
    assert!(l.energy(&[[f64::NAN, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]).is_none());
}

/// K v equals (R(u + h v) − R(u − h v)) / 2h at a random finite deformation, Q8 and Q27.
#[test]
fn assembled_3d_tangent_matches_finite_differences() {
    for (order, cells) in [(Order::Linear, [2, 1, 2]), (Order::Quadratic, [1, 2, 1])] {
        let mesh = HexMesh::structured(
            [
                &Axis::uniform(0.0, 2e-3, cells[0]),
                &Axis::uniform(0.0, 1e-3, cells[1]),
                &Axis::uniform(0.0, 5e-4, cells[2]),
            ],
            order,
            |_, _, _| 0,
        );
        let mut b = DofMapBuilder::new(mesh.n_nodes(), 3);
        for c in 0..3 {
            b.fix_nodes(&mesh.face_nodes(Face::XMin), c);
        }
        let mut s = body(mesh, b.build());
        let mut seed = 7;
        let u: Vec<f64> = (0..s.u.len()).map(|_| 1e-4 * lcg(&mut seed)).collect();
        let mut u = u;
        for n in s.mesh.face_nodes(Face::XMin) {
            for c in 0..3 {
                u[3 * n + c] = 0.0;
            }
        }
        s.assemble(&u, true).unwrap();
        let k = s.k_values_for_test().to_vec();
        let n = s.dofs.n_eq;
        let v: Vec<f64> = (0..n).map(|_| lcg(&mut seed)).collect();
        let mut kv = vec![0.0; n];
        s.pattern.mul(&k, &v, &mut kv);
        let h = 1e-9;
        let (mut up, mut um) = (u.clone(), u.clone());
        s.dofs.scatter_add(&v, &mut up, h);
        s.dofs.scatter_add(&v, &mut um, -h);
        s.assemble(&up, false).unwrap();
        let rp = s.residual_for_test().to_vec();
        s.assemble(&um, false).unwrap();
        let rm = s.residual_for_test().to_vec();
        let scale = kv.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for i in 0..n {
            let fd = (rp[i] - rm[i]) / (2.0 * h);
            assert!((fd - kv[i]).abs() < 1e-6 * scale, "{order:?} eq {i}: {fd} vs {}", kv[i]);
        }
    }
}

/// Fixes every component of the nodes on all six faces at u = H X.
fn patch_body(order: Order, h: &Tensor3) -> Solid3D<CompressibleNeoHookean> {
    let mesh = HexMesh::structured(
        [
            &Axis::from_widths(0.0, &[0.3, 0.7], &[1, 2]),
            &Axis::from_widths(0.0, &[0.5, 0.25], &[2, 1]),
            &Axis::from_widths(0.1, &[0.2, 0.4], &[1, 2]),
        ],
        order,
        |_, _, _| 0,
    );
    let mut b = DofMapBuilder::new(mesh.n_nodes(), 3);
    for face in [Face::XMin, Face::XMax, Face::YMin, Face::YMax, Face::ZMin, Face::ZMax] {
        for c in 0..3 {
            b.fix_nodes(&mesh.face_nodes(face), c);
        }
    }
    let mut s = body(mesh, b.build());
    // The interior starts off the answer (90 % of it, perturbed) so Newton has work to do.
    let mut seed = 3;
    for (n, x) in s.mesh.nodes.iter().enumerate() {
        for (i, hi) in h.iter().enumerate() {
            s.u[3 * n + i] = 0.9 * (0..3).map(|j| hi[j] * x[j]).sum::<f64>() + 0.01 * lcg(&mut seed);
        }
    }
    for face in [Face::XMin, Face::XMax, Face::YMin, Face::YMax, Face::ZMin, Face::ZMax] {
        for n in s.mesh.face_nodes(face) {
            let x = s.mesh.nodes[n];
            for (i, hi) in h.iter().enumerate() {
                s.u[3 * n + i] = (0..3).map(|j| hi[j] * x[j]).sum();
            }
        }
    }
    s
}

/// Patch test: with u = H X on the boundary (a 25 % finite homogeneous deformation,
/// shear included) the interior nodes land on H X and F = I + H at every quadrature point,
/// to round-off, for Q8 and Q27 on an uneven block mesh.
#[test]
fn patch_test_reproduces_a_homogeneous_deformation() {
    let h: Tensor3 = [[0.25, 0.1, -0.05], [0.05, -0.1, 0.15], [0.0, 0.2, 0.1]];
    for order in [Order::Linear, Order::Quadratic] {
        let mut s = patch_body(order, &h);
        assert!(s.dofs.n_eq > 0, "{order:?} has interior nodes");
        let hist = s.solve(1e-12, 20).unwrap();
        assert!(hist.len() <= 8, "{order:?}: {hist:?}");
        for (n, x) in s.mesh.nodes.iter().enumerate() {
            for (i, hi) in h.iter().enumerate() {
                let want: f64 = (0..3).map(|j| hi[j] * x[j]).sum();
                assert!((s.u[3 * n + i] - want).abs() < 1e-12, "{order:?} node {n}: {} vs {want}", s.u[3 * n + i]);
            }
        }
        for e in 0..s.mesh.n_elements() {
            for q in 0..s.values.n_qp {
                let f = s.deformation_gradient(&s.u, e, q);
                for i in 0..3 {
                    for j in 0..3 {
                        let want = h[i][j] + if i == j { 1.0 } else { 0.0 };
                        assert!((f[i][j] - want).abs() < 1e-12, "{order:?}");
                    }
                }
            }
        }
    }
}

/// Lateral stretch t and nominal stress P11 of the compressible neo-Hookean solid in
/// uniaxial stress at axial stretch s: P22 = μ (t − 1/t) + λ ln(s t²)/t = 0.
fn uniaxial(l: &CompressibleNeoHookean, s: f64) -> (f64, f64) {
    let mut t = 1.0;
    for _ in 0..50 {
        let g = l.mu * (t - 1.0 / t) + l.lambda * (s * t * t).ln() / t;
        let dg = l.mu * (1.0 + 1.0 / (t * t)) + l.lambda * (2.0 - (s * t * t).ln()) / (t * t);
        t -= g / dg;
    }
    (t, l.mu * (s - 1.0 / s) + l.lambda * (s * t * t).ln() / s)
}

/// A cube stretched to 1.6 × its length between symmetry planes (x = 0, y = 0, z = 0)
/// and a displaced face x = L (four steps), the lateral faces free: the lateral contraction and the
/// end force equal the closed-form uniaxial-stress answer, and every load step's Newton
/// iterations converge quadratically (e_{k+1} ≤ C e_k² once e_k < 1e-2, e the residual
/// relative to the step's first).
#[test]
fn uniaxial_large_stretch_matches_the_closed_form_with_quadratic_newton() {
    let len = 1e-2;
    let mesh = HexMesh::structured(
        [&Axis::uniform(0.0, len, 2), &Axis::uniform(0.0, len, 2), &Axis::uniform(0.0, len, 2)],
        Order::Quadratic,
        |_, _, _| 0,
    );
    let mut b = DofMapBuilder::new(mesh.n_nodes(), 3);
    b.fix_nodes(&mesh.face_nodes(Face::XMin), 0)
        .fix_nodes(&mesh.face_nodes(Face::XMax), 0)
        .fix_nodes(&mesh.face_nodes(Face::YMin), 1)
        .fix_nodes(&mesh.face_nodes(Face::ZMin), 2);
    let mut s = body(mesh, b.build());
    let end = s.mesh.face_nodes(Face::XMax);
    let stretch = 1.6;
    let steps = 4;
    for k in 1..=steps {
        let st = 1.0 + (stretch - 1.0) * k as f64 / steps as f64;
        // Predictor: the axial stretch applied uniformly (exact on the ends); the lateral
        // contraction, the nonlinear part, is left to Newton.
        for n in 0..s.mesh.n_nodes() {
            s.u[3 * n] = (st - 1.0) * s.mesh.nodes[n][0];
        }
        let hist = s.solve(1e-12, 20).unwrap();
        assert!(hist.len() >= 3 && hist.len() <= 8, "step {k}: {hist:?}");
        let e: Vec<f64> = hist.iter().map(|r| r / hist[0]).collect();
        let mut checked = 0;
        for w in e.windows(2) {
            if w[0] < 1e-2 && w[1] > 1e-13 {
                assert!(w[1] <= 10.0 * w[0] * w[0], "step {k}: not quadratic: {e:?}");
                checked += 1;
            }
        }
        assert!(checked >= 1, "step {k}: no iteration in the asymptotic range: {e:?}");
    }
    let l = law();
    let (t, p11) = uniaxial(&l, stretch);
    assert!(t < 0.85, "a real lateral contraction ({t})");
    let corner = s.mesh.grid_node(4, 4, 4);
    let x = s.position(corner);
    assert!((x[0] - stretch * len).abs() < 1e-15);
    assert!((x[1] / len - t).abs() < 1e-10 && (x[2] / len - t).abs() < 1e-10, "{:?} vs {t}", x);
    let force = s.reaction(&end, 0);
    assert!((force - p11 * len * len).abs() < 1e-9 * p11 * len * len, "{force} vs {}", p11 * len * len);
}

/// The written hexahedra carry VTK's cell types (12, 29, 72) and, cell by cell, the node
/// order of VTK's Lagrange hexahedron: node a of a cell sits at the (i, j, k) position
/// whose VTK point index is a.
#[test]
fn vtu_hexahedra_follow_vtk_numbering() {
    fn vtk_index(i: usize, j: usize, k: usize, p: usize) -> usize {
        let (ib, jb, kb) = (i == 0 || i == p, j == 0 || j == p, k == 0 || k == p);
        let corner = |i: usize, j: usize| [[0, 3], [1, 2]][(i != 0) as usize][(j != 0) as usize];
        let e = p - 1;
        match ib as usize + jb as usize + kb as usize {
            3 => corner(i, j) + 4 * (k != 0) as usize,
            2 if !ib => 8 + (i - 1) + 2 * e * (j != 0) as usize + 4 * e * (k != 0) as usize,
            2 if !jb => 8 + (j - 1) + if i != 0 { e } else { 3 * e } + 4 * e * (k != 0) as usize,
            2 => 8 + 8 * e + (k - 1) + e * corner(i, j),
            1 if ib => 8 + 12 * e + (j - 1) + e * (k - 1) + e * e * (i != 0) as usize,
            1 if jb => 8 + 12 * e + 2 * e * e + (i - 1) + e * (k - 1) + e * e * (j != 0) as usize,
            1 => 8 + 12 * e + 4 * e * e + (i - 1) + e * (j - 1) + e * e * (k != 0) as usize,
            _ => 8 + 12 * e + 6 * e * e + (i - 1) + e * ((j - 1) + e * (k - 1)),
        }
    }
    let dir = std::env::temp_dir().join(format!("morphgen-fe3d-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (order, ty) in [(Order::Linear, 12), (Order::Quadratic, 29), (Order::Cubic, 72)] {
        let mesh = HexMesh::structured(
            [&Axis::uniform(0.0, 2.0, 2), &Axis::uniform(0.0, 1.0, 1), &Axis::uniform(0.0, 1.0, 1)],
            order,
            |i, _, _| i as u32,
        );
        let u = vec![0.5; 3 * mesh.n_nodes()];
        let path = dir.join(format!("{order:?}.vtu"));
        morphgen::output::vtu::write_vtu_3d(&path, &mesh, &u, &[], &[]).unwrap();
        let xml = std::fs::read_to_string(&path).unwrap();
        let array = |name: &str| -> Vec<f64> {
            let start = xml.find(&format!("Name=\"{name}\"")).unwrap();
            let body = &xml[start..];
            let body = &body[body.find('>').unwrap() + 1..body.find("</DataArray>").unwrap()];
            body.split_whitespace().map(|v| v.parse().unwrap()).collect()
        };
        let (points, conn, types) = (array("Points"), array("connectivity"), array("types"));
        assert_eq!(points.len(), 3 * mesh.n_nodes());
        assert!(types.iter().all(|&t| t == ty as f64), "{order:?}");
        let p = order.step();
        let npe = (p + 1).pow(3);
        assert_eq!(conn.len(), 2 * npe);
        for (cell, nodes) in conn.chunks(npe).enumerate() {
            for (a, &n) in nodes.iter().enumerate() {
                let x = &points[3 * n as usize..3 * n as usize + 3];
                let ijk: Vec<usize> =
                    [x[0] - cell as f64, x[1], x[2]].iter().map(|v| (v * p as f64).round() as usize).collect();
                assert_eq!(vtk_index(ijk[0], ijk[1], ijk[2], p), a, "{order:?} cell {cell} node {a} at {x:?}");
            }
        }
        assert!(xml.contains("0.5 0.5 0.5"), "3 displacement components");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The 3-D neo-classical law: stress and tangent are derivatives (anisotropic A), A = I
/// is the compressible neo-Hookean solid, and with κ = 10⁴ G under plane stress (F33
/// from P33 = 0) its in-plane stress is the plane-stress incompressible law's to
/// O(G/κ): the 3-D interface and the plane reduction describe one material.
#[test]
fn neo_classical_3d_is_consistent_with_its_plane_stress_reduction() {
    use morphgen::material::NeoClassical;
    use morphgen::material::solid3d::NeoClassical3D;
    let g = 3e5;
    let a = [[1.3, 0.2, 0.0], [0.2, 0.8, 0.0], [0.0, 0.0, 1.1]];
    let l = NeoClassical3D { g, a, kappa: 1e4 * g };
    let f: Tensor3 = [[1.1, 0.12, -0.03], [0.04, 0.93, 0.08], [-0.05, 0.02, 0.98]];
    let (p, c) = l.stress_tangent(&f, true).unwrap();
    let h = 1e-7;
    for k in 0..3 {
        for m in 0..3 {
            let (mut fa, mut fb) = (f, f);
            fa[k][m] += h;
            fb[k][m] -= h;
            let dw = (l.energy(&fa).unwrap() - l.energy(&fb).unwrap()) / (2.0 * h);
            assert!((dw - p[k][m]).abs() < 1e-5 * g, "P[{k}][{m}]: {dw} vs {}", p[k][m]);
            let (pa, pb) = (l.stress_tangent(&fa, false).unwrap().0, l.stress_tangent(&fb, false).unwrap().0);
            for i in 0..3 {
                for j in 0..3 {
                    let fd = (pa[i][j] - pb[i][j]) / (2.0 * h);
                    let exact = c[3 * i + j][3 * k + m];
                    assert!((fd - exact).abs() < 1e-5 * exact.abs().max(g), "C[{i}{j}][{k}{m}]: {fd} vs {exact}");
                }
            }
        }
    }
    let iso = NeoClassical3D { g, a: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], kappa: 4e6 };
    let nh = CompressibleNeoHookean { mu: g, lambda: 4e6 };
    let (pi, ci) = iso.stress_tangent(&f, true).unwrap();
    let (pn, cn) = nh.stress_tangent(&f, true).unwrap();
    for i in 0..3 {
        for j in 0..3 {
            assert!((pi[i][j] - pn[i][j]).abs() < 1e-9 * g);
        }
    }
    assert!(ci.iter().flatten().zip(cn.iter().flatten()).all(|(x, y)| (x - y).abs() < 1e-6 * g));
    // Plane stress: F = diag(F2, f33), f33 from P33 = 0.
    let f2: [[f64; 2]; 2] = [[1.15, 0.1], [0.05, 0.9]];
    let j2 = f2[0][0] * f2[1][1] - f2[0][1] * f2[1][0];
    let mut f33 = 1.0 / j2;
    for _ in 0..50 {
        let lj = (j2 * f33).ln();
        let r = g * a[2][2] * f33 - g / f33 + l.kappa * lj / f33;
        let dr = g * a[2][2] + g / (f33 * f33) + l.kappa * (1.0 - lj) / (f33 * f33);
        f33 -= r / dr;
    }
    let f3 = [[f2[0][0], f2[0][1], 0.0], [f2[1][0], f2[1][1], 0.0], [0.0, 0.0, f33]];
    let p3 = l.stress_tangent(&f3, false).unwrap().0;
    assert!(p3[2][2].abs() < 1e-6 * g);
    assert!((j2 * f33 - 1.0).abs() < 1e-3, "volume error O(G/κ): J = {}", j2 * f33);
    let p2 = NeoClassical { g, a: [a[0][0], a[0][1], a[1][1]], a33: a[2][2] }.stress(&f2).unwrap();
    for i in 0..2 {
        for j in 0..2 {
            assert!((p3[i][j] - p2[i][j]).abs() < 1e-3 * g, "P{i}{j}: 3-D {} vs plane stress {}", p3[i][j], p2[i][j]);
        }
    }
}

/// A 3-D body is drawn as its 12 deformed outer edges projected on two axes: a sheared
/// brick's x–z view has its edges where the shear puts them, and the picture renders.
#[test]
fn a_3d_body_is_drawn_by_its_outline() {
    use morphgen::output::plot::{hex_outline, shape_plot};
    use morphgen::scene::Quantity;
    let mesh = HexMesh::structured(
        [&Axis::uniform(0.0, 2e-3, 2), &Axis::uniform(0.0, 1e-3, 1), &Axis::uniform(0.0, 5e-4, 1)],
        Order::Quadratic,
        |_, _, _| 0,
    );
    // u_x = 0.5 z: the top face moves +x by 0.25 mm.
    let u: Vec<f64> = mesh.nodes.iter().flat_map(|x| [0.5 * x[2], 0.0, 0.0]).collect();
    let edges = hex_outline(&mesh, &u, (0, 2));
    assert_eq!(edges.len(), 12);
    assert!(edges.iter().all(|s| s.points.len() >= 3), "through every node along an edge");
    let ends: Vec<(f64, f64)> = edges.iter().flat_map(|s| [s.points[0], *s.points.last().unwrap()]).collect();
    for corner in [(0.0, 0.0), (2e-3, 0.0), (2.25e-3, 5e-4), (0.25e-3, 5e-4)] {
        assert!(ends.iter().any(|p| (p.0 - corner.0).abs() < 1e-15 && (p.1 - corner.1).abs() < 1e-15), "{corner:?}");
    }
    let dir = std::env::temp_dir().join(format!("morphgen-fe3d-plot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("body.png");
    let drawn = shape_plot(&path, "sheared brick", &Quantity::mm("x"), &Quantity::mm("z"), &edges).unwrap();
    assert!(std::fs::metadata(&path).unwrap().len() > 1000);
    assert!(drawn.title.is_empty() || drawn.title == "sheared brick");
    let _ = std::fs::remove_dir_all(&dir);
}
