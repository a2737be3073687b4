//! Verification of the FE core against independent references (docs/model.md §6). Each test
//! states its reference and tolerance.

#![allow(clippy::needless_range_loop)]

use morphgen::fe::assembly::{DofMapBuilder, FIXED};
use morphgen::fe::element::Quadrature;
use morphgen::fe::mesh::{Axis, Mesh, Order, Side};
use morphgen::fe::newton::{self, NewtonSettings};
use morphgen::fe::solid::Solid;
use morphgen::fe::stepping::{StepControl, march};
use morphgen::material::lce::{Director, Lce, OrderLaw, spontaneous_stretch, step_ratios};
use morphgen::material::{ArrudaBoyce, Law, MooneyRivlin, NeoClassical};

const ORDERS: [Order; 3] = [Order::Linear, Order::Quadratic, Order::Cubic];

fn nq(order: Order) -> usize {
    Quadrature::for_order(order).weights.len()
}

fn strip_mesh(order: Order, l: f64, h: f64, nx: usize, ny: usize) -> Mesh {
    // Unequal blocks so the mesh is not uniform.
    Mesh::structured(
        &Axis::from_widths(0.0, &[0.3 * l, 0.7 * l], &[nx, nx + 1]),
        &Axis::from_widths(0.0, &[0.4 * h, 0.6 * h], &[ny, ny + 1]),
        order,
        |_, _| 0,
    )
}

/// Free homogeneous LCE strip under a uniform temperature: the FE stretches equal the
/// Warner–Terentjev closed form λ∥ = [(1+2Q)(1−Q_ref)/((1+2Q_ref)(1−Q))]^(1/3),
/// λ⊥ = λ∥^(-1/2), to 1e-9.
#[test]
fn fe_strip_matches_closed_form_stretch() {
    let lce = Lce {
        order: OrderLaw { q0: 0.46, t_ni: 86.0, c: 10.0 },
        g: 1e5,
        effectiveness: None,
        director: Director::InPlane(std::f64::consts::FRAC_PI_2),
    };
    for order in ORDERS {
        let mesh = strip_mesh(order, 1e-3, 4e-3, 2, 3);
        let mut b = DofMapBuilder::new(mesh.n_nodes(), 2);
        let o = mesh.nearest_node([0.0, 0.0]);
        let r = mesh.nearest_node([1e-3, 0.0]);
        b.fix(o, 0).fix(o, 1).fix(r, 1);
        let dofs = b.build();
        let n = mesh.n_elements() * nq(order);
        let mut solid = Solid::new(mesh, dofs, 1e-3, vec![lce.law(120.0, 120.0); n]).unwrap();
        let temps = [100.0, 86.0, 60.0, 25.0];
        let mut worst: f64 = 0.0;
        let report = march(
            &mut solid,
            -120.0,
            &[-100.0, -86.0, -60.0, -25.0],
            &StepControl::new(5.0, 1e-3, 10.0),
            &NewtonSettings { rel_tol: 1e-11, ..Default::default() },
            &mut |s, mt| {
                let law = Law::from(lce.law(120.0, -mt));
                s.laws.iter_mut().for_each(|l| *l = law);
            },
            &mut |s, i, _| {
                let exact = spontaneous_stretch(lce.order.order(120.0), lce.order.order(temps[i]));
                for e in 0..s.mesh.n_elements() {
                    for q in 0..s.n_qp() {
                        let f = s.deformation_gradient(&s.u, e, q);
                        worst = worst.max((f[1][1] - exact).abs()).max((f[0][0] - exact.powf(-0.5)).abs());
                        worst = worst.max(f[0][1].abs()).max(f[1][0].abs());
                    }
                }
            },
        );
        // The driver's pseudo-time is −T (it must increase); cooling 120 → 25 °C.
        assert!(report.ok(), "{report:?}");
        assert!(worst < 1e-9, "{order:?}: worst stretch error {worst:e}");
    }
}

/// Patch test: boundary nodes follow an arbitrary homogeneous F̄, the interior is solved;
/// every interior node reproduces the affine field and every point the stress P(F̄) of
/// the material point, to 1e-9 relative; for each law (anisotropic neo-classical,
/// Mooney–Rivlin, Arruda–Boyce with λch/√N ≈ 0.36 at F̄; with N = 2.5 the 20 %-short
/// start below would already lock the chains at some points of the Q9 mesh).
#[test]
fn patch_test_reproduces_homogeneous_deformation() {
    let fbar = [[1.25, 0.15], [-0.08, 0.9]];
    let laws: [Law; 3] = [
        NeoClassical { g: 3e5, a: [1.2, 0.1, 0.85], a33: 1.05 }.into(),
        MooneyRivlin::new(1e5, 0.5e5).unwrap().into(),
        ArrudaBoyce::new(2e5, 8.0).unwrap().into(),
    ];
    for (law, order) in laws.into_iter().flat_map(|l| ORDERS.map(|o| (l, o))) {
        let mesh = strip_mesh(order, 2e-3, 1e-3, 2, 2);
        let mut b = DofMapBuilder::new(mesh.n_nodes(), 2);
        let mut boundary = Vec::new();
        for side in [Side::Left, Side::Right, Side::Bottom, Side::Top] {
            boundary.extend(mesh.side_nodes(side));
        }
        b.fix_nodes(&boundary, 0).fix_nodes(&boundary, 1);
        let dofs = b.build();
        let n = mesh.n_elements() * nq(order);
        let mut s = Solid::new(mesh, dofs, 1e-3, vec![law; n]).unwrap();
        let affine = |x: [f64; 2]| {
            [(fbar[0][0] - 1.0) * x[0] + fbar[0][1] * x[1], fbar[1][0] * x[0] + (fbar[1][1] - 1.0) * x[1]]
        };
        // Boundary exact; interior started 20 % short so Newton has work to do (5 % for
        // Q16: its nodes a third of a cell inside the boundary would see a strain jump
        // that locks the Arruda–Boyce chains).
        let short = if order == Order::Cubic { 0.95 } else { 0.8 };
        for nd in 0..s.mesh.n_nodes() {
            let d = affine(s.mesh.nodes[nd]);
            let w = if boundary.contains(&nd) { 1.0 } else { short };
            s.u[2 * nd] = w * d[0];
            s.u[2 * nd + 1] = w * d[1];
        }
        newton::solve(&mut s, &NewtonSettings { rel_tol: 1e-12, ..Default::default() }, None).unwrap();
        for nd in 0..s.mesh.n_nodes() {
            let d = affine(s.mesh.nodes[nd]);
            assert!(
                (s.u[2 * nd] - d[0]).abs() < 1e-12 && (s.u[2 * nd + 1] - d[1]).abs() < 1e-12,
                "{order:?} node {nd}"
            );
        }
        let p = law.stress(&fbar).unwrap();
        for st in s.element_stress() {
            for i in 0..2 {
                for j in 0..2 {
                    assert!((st[i][j] - p[i][j]).abs() < 1e-9 * law.modulus(), "{law:?} {order:?}");
                }
            }
        }
    }
}

/// Objectivity at the FE level: superposing a rigid rotation R on a deformed state
/// rotates every nodal internal force by R.
#[test]
fn superposed_rotation_rotates_internal_forces() {
    let lce = Lce {
        order: OrderLaw { q0: 0.3, t_ni: 50.0, c: 10.0 },
        g: 5e5,
        effectiveness: None,
        director: Director::InPlane(0.4),
    };
    for order in ORDERS {
        let mesh = strip_mesh(order, 2e-3, 0.5e-3, 2, 1);
        let dofs = DofMapBuilder::new(mesh.n_nodes(), 2).build();
        let n = mesh.n_elements() * nq(order);
        let mut s = Solid::new(mesh, dofs, 1e-3, vec![lce.law(25.0, 90.0); n]).unwrap();
        let u: Vec<f64> = (0..s.u.len())
            .map(|d| {
                let x = s.mesh.nodes[d / 2];
                if d % 2 == 0 { 0.1 * x[0] + 0.2 * x[1] * x[0] / 2e-3 } else { 0.05 * x[0] - 0.1 * x[1] }
            })
            .collect();
        s.assemble(&u, false).unwrap();
        let f0 = s.residual_for_test().to_vec();
        let th: f64 = 1.1;
        let (c, si) = (th.cos(), th.sin());
        let mut ur = u.clone();
        for nd in 0..s.mesh.n_nodes() {
            let x = s.mesh.nodes[nd];
            let y = [x[0] + u[2 * nd], x[1] + u[2 * nd + 1]];
            ur[2 * nd] = c * y[0] - si * y[1] - x[0];
            ur[2 * nd + 1] = si * y[0] + c * y[1] - x[1];
        }
        s.assemble(&ur, false).unwrap();
        let f1 = s.residual_for_test().to_vec();
        let scale = f0.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for nd in 0..s.mesh.n_nodes() {
            let (a, b) = (s.dofs.eq[2 * nd], s.dofs.eq[2 * nd + 1]);
            let rot = [c * f0[a] - si * f0[b], si * f0[a] + c * f0[b]];
            assert!((rot[0] - f1[a]).abs() < 1e-10 * scale && (rot[1] - f1[b]).abs() < 1e-10 * scale, "{order:?}");
        }
    }
}

/// Strip with director x held at its length, lateral faces free, heated 25 → 100 °C:
/// σ_xx = G (a∥ − a⊥) (docs/model.md §6), tensile, σ_yy = 0; to 1e-9 relative.
#[test]
fn clamped_heated_strip_stress_equals_material_point() {
    let lce = Lce {
        order: OrderLaw { q0: 0.3, t_ni: 50.0, c: 10.0 },
        g: 5e5,
        effectiveness: None,
        director: Director::InPlane(0.0),
    };
    for order in ORDERS {
        let mesh = strip_mesh(order, 4e-3, 0.5e-3, 3, 1);
        let mut b = DofMapBuilder::new(mesh.n_nodes(), 2);
        let (left, right) = (mesh.side_nodes(Side::Left), mesh.side_nodes(Side::Right));
        b.fix_nodes(&left, 0).fix_nodes(&right, 0).fix(left[0], 1);
        let dofs = b.build();
        let n = mesh.n_elements() * nq(order);
        let mut s = Solid::new(mesh, dofs, 1e-3, vec![lce.law(25.0, 25.0); n]).unwrap();
        let report = march(
            &mut s,
            25.0,
            &[100.0],
            &StepControl::new(10.0, 1e-3, 25.0),
            &NewtonSettings { rel_tol: 1e-12, ..Default::default() },
            &mut |s, t| {
                let law = Law::from(lce.law(25.0, t));
                s.laws.iter_mut().for_each(|l| *l = law);
            },
            &mut |_, _, _| {},
        );
        assert!(report.ok());
        let (ap, apar) = step_ratios(lce.order.order(25.0), lce.order.order(100.0));
        let exact = lce.g * (apar - ap);
        assert!(exact > 0.0);
        for st in s.element_stress() {
            assert!((st[0][0] - exact).abs() < 1e-9 * lce.g, "{order:?}: {} vs {exact}", st[0][0]);
            assert!(st[1][1].abs() < 1e-9 * lce.g);
        }
        // The reaction on the right edge is the same stress times the section.
        let reaction = s.reaction(&s.mesh.side_nodes(Side::Right), 0);
        assert!((reaction - exact * 0.5e-3 * 1e-3).abs() < 1e-8 * exact * 0.5e-3 * 1e-3);
    }
}

/// Timoshenko bimorph: κ = 6 Δε (1+m)² / (h [3(1+m)² + (1+mn)(m² + 1/(mn))]),
/// m = h1/h2, n = E1/E2, at a small mismatch (|Δε| ≈ 4e-4). The top layer is LCE with
/// director x, the bottom passive; the curvature is fitted to the deformed midline over
/// the middle half of a cantilever with L/h = 40. Tolerance 0.5 % (beam theory itself
/// carries O(Δε) and O(h/L) errors).
#[test]
fn bilayer_curvature_matches_timoshenko() {
    let order_law = OrderLaw { q0: 0.3, t_ni: 50.0, c: 10.0 };
    for (g_top, g_bottom, h_top, h_bottom) in [(5e5, 5e5, 0.1e-3, 0.1e-3), (2.5e5, 5e5, 0.06e-3, 0.12e-3)] {
        let (h, l) = (h_top + h_bottom, 40.0 * (h_top + h_bottom));
        let mesh = Mesh::structured(
            &Axis::uniform(0.0, l, 80),
            &Axis::from_widths(0.0, &[h_bottom, h_top], &[2, 2]),
            Order::Quadratic,
            |_, j| j as u32,
        );
        let mut b = DofMapBuilder::new(mesh.n_nodes(), 2);
        let left = mesh.side_nodes(Side::Left);
        b.fix_nodes(&left, 0).fix_nodes(&left, 1);
        let dofs = b.build();
        let lce = Lce { order: order_law, g: g_top, effectiveness: None, director: Director::InPlane(0.0) };
        let t1 = 25.4;
        let laws: Vec<NeoClassical> = mesh
            .tags
            .iter()
            .flat_map(|&t| {
                std::iter::repeat_n(if t == 1 { lce.law(25.0, t1) } else { NeoClassical::neo_hookean(g_bottom) }, 9)
            })
            .collect();
        let mut s = Solid::new(mesh, dofs, 1e-3, laws).unwrap();
        newton::solve(&mut s, &NewtonSettings { rel_tol: 1e-11, ..Default::default() }, None).unwrap();
        let d_eps = spontaneous_stretch(order_law.order(25.0), order_law.order(t1)) - 1.0;
        let (m, n) = (h_bottom / h_top, g_bottom / g_top);
        let kappa = 6.0 * d_eps.abs() * (1.0 + m).powi(2)
            / (h * (3.0 * (1.0 + m).powi(2) + (1.0 + m * n) * (m * m + 1.0 / (m * n))));
        // Circle through the deformed midline (algebraic least squares, Kåsa fit).
        let pts: Vec<[f64; 2]> = s
            .mesh
            .row_nodes_near(h_bottom)
            .into_iter()
            .filter(|&nd| (0.25 * l..=0.75 * l).contains(&s.mesh.nodes[nd][0]))
            .map(|nd| s.position(nd))
            .collect();
        let fitted = kasa_curvature(&pts);
        // Top contracts on heating: the beam curls upward (centre above).
        assert!(pts[pts.len() - 1][1] > pts[0][1]);
        let rel = (fitted - kappa).abs() / kappa;
        eprintln!("bimorph m={m} n={n}: κ_FE = {fitted:.5} 1/m, κ_Timoshenko = {kappa:.5} 1/m, rel {rel:.2e}");
        assert!(rel < 0.005, "κ_FE {fitted} vs {kappa}");
    }
}

fn kasa_curvature(p: &[[f64; 2]]) -> f64 {
    // Solve min Σ (x² + y² + D x + E y + F)² in centred coordinates.
    let (mx, my) =
        (p.iter().map(|q| q[0]).sum::<f64>() / p.len() as f64, p.iter().map(|q| q[1]).sum::<f64>() / p.len() as f64);
    let mut a = [[0.0; 3]; 3];
    let mut r = [0.0; 3];
    for q in p {
        let (x, y) = (q[0] - mx, q[1] - my);
        let row = [x, y, 1.0];
        let z = -(x * x + y * y);
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] += row[i] * row[j];
            }
            r[i] += row[i] * z;
        }
    }
    let sol = solve3(a, r);
    let (d, e, f) = (sol[0], sol[1], sol[2]);
    let rad = (d * d / 4.0 + e * e / 4.0 - f).sqrt();
    1.0 / rad
}

fn solve3(mut a: [[f64; 3]; 3], mut b: [f64; 3]) -> [f64; 3] {
    for c in 0..3 {
        let p = (c..3).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs())).unwrap();
        a.swap(c, p);
        b.swap(c, p);
        for r in c + 1..3 {
            let f = a[r][c] / a[c][c];
            for k in c..3 {
                a[r][k] -= f * a[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = [0.0; 3];
    for c in (0..3).rev() {
        x[c] = (b[c] - (c + 1..3).map(|k| a[c][k] * x[k]).sum::<f64>()) / a[c][c];
    }
    x
}

/// Fixed dofs keep their prescribed values through Newton (the patch test relies on it).
#[test]
fn fixed_components_have_no_equation() {
    let mesh = strip_mesh(Order::Linear, 1.0, 1.0, 1, 1);
    let mut b = DofMapBuilder::new(mesh.n_nodes(), 2);
    b.fix(0, 1);
    let d = b.build();
    assert_eq!(d.eq[1], FIXED);
    assert_eq!(d.n_eq, 2 * mesh.n_nodes() - 1);
}

/// A state beyond the Arruda–Boyce locking stretch is reported as chain locking, not as
/// an inverted element and never as NaN.
#[test]
fn chain_locking_is_reported_by_name() {
    use morphgen::fe::solid::AssemblyError;
    use morphgen::material::{ArrudaBoyce, Law};
    let mesh = strip_mesh(Order::Linear, 1e-3, 1e-3, 1, 1);
    let dofs = DofMapBuilder::new(mesh.n_nodes(), 2).build();
    let law: Law = ArrudaBoyce::new(1e5, 1.5).unwrap().into();
    let n = mesh.n_elements() * 4;
    let mut s = Solid::new(mesh, dofs, 1e-3, vec![law; n]).unwrap();
    // Uniaxial stretch 3 (λch ≈ 1.77 > 0.99·√1.5 ≈ 1.21).
    let u: Vec<f64> = (0..s.u.len())
        .map(|d| {
            let x = s.mesh.nodes[d / 2];
            if d % 2 == 0 { 2.0 * x[0] } else { (3f64.powf(-0.5) - 1.0) * x[1] }
        })
        .collect();
    match s.assemble(&u, true) {
        Err(AssemblyError::Inadmissible { reason, .. }) => assert!(reason.contains("chain locking"), "{reason}"),
        other => panic!("expected chain locking, got {other:?}"),
    }
}

/// Convergence order against an exact large-deformation solution: a strip whose natural
/// metric stretches the fibre at height Y by λ(Y) = 1 + Y/R along x (neo-classical law with
/// A = diag(λ⁻⁴, λ⁻²), A33 = 1, stress-free at F = Rot · diag(λ, 1)) bends, clamped at
/// X = 0, into the arc x = (R + Y) sin(X/R), y = (R + Y) cos(X/R) − R, with no stress
/// anywhere (here to a tip rotation of 1 rad). The map is smooth, so the L2 error of the
/// displacement of degree p elements falls at least as h^(p+1): the observed order between
/// the two finest meshes must not be more than 0.3 below it, and Q16 must beat Q9 on the
/// same cells by 10×.
#[test]
fn elements_converge_at_their_order_to_the_exact_bent_strip() {
    let (l, h, r) = (4e-3, 1e-3, 4e-3);
    let exact = |x: [f64; 2]| {
        let (s, c) = (x[0] / r).sin_cos();
        [(r + x[1]) * s - x[0], (r + x[1]) * c - r - x[1]]
    };
    let error = |order: Order, nx: usize| -> f64 {
        let mesh = Mesh::structured(&Axis::uniform(0.0, l, nx), &Axis::uniform(0.0, h, nx / 4), order, |_, _| 0);
        let mut b = DofMapBuilder::new(mesh.n_nodes(), 2);
        let left = mesh.side_nodes(Side::Left);
        b.fix_nodes(&left, 0).fix_nodes(&left, 1);
        let dofs = b.build();
        let n = mesh.n_elements() * nq(order);
        let law = |y: f64, s: f64| {
            let lam = 1.0 + s * y / r;
            Law::from(NeoClassical { g: 1e5, a: [lam.powi(-4), 0.0, lam.powi(-2)], a33: 1.0 })
        };
        let mut solid = Solid::new(mesh, dofs, 1e-3, vec![law(0.0, 0.0); n]).unwrap();
        let report = march(
            &mut solid,
            0.0,
            &[1.0],
            &StepControl::new(0.1, 1e-3, 0.25),
            &NewtonSettings { rel_tol: 1e-12, ..Default::default() },
            &mut |s, t| {
                for (k, l) in s.laws.iter_mut().enumerate() {
                    *l = law(s.values.xq[k][1], t);
                }
            },
            &mut |_, _, _| {},
        );
        assert!(report.ok(), "{order:?} {nx}: {report:?}");
        // ‖u_h − u‖_L2 / (L √area), with the element's own quadrature.
        let (mut sq, mut area) = (0.0, 0.0);
        let v = &solid.values;
        for e in 0..solid.mesh.n_elements() {
            let conn = solid.mesh.element(e);
            for q in 0..v.n_qp {
                let k = e * v.n_qp + q;
                let ex = exact(v.xq[k]);
                let at = |c: usize| v.values(q).iter().zip(conn).map(|(n, &a)| n * solid.u[2 * a + c]).sum::<f64>();
                let (ux, uy) = (at(0), at(1));
                sq += v.jxw[k] * ((ux - ex[0]).powi(2) + (uy - ex[1]).powi(2));
                area += v.jxw[k];
            }
        }
        (sq / area).sqrt() / l
    };
    let mut finest = Vec::new();
    for (order, p) in [(Order::Linear, 1.0), (Order::Quadratic, 2.0), (Order::Cubic, 3.0)] {
        let e: Vec<f64> = [8, 16, 32].iter().map(|&nx| error(order, nx)).collect();
        let observed = (e[1] / e[2]).log2();
        eprintln!("{order:?}: errors {e:?} / L, observed order {observed:.2}");
        assert!(observed > p + 0.7, "{order:?}: order {observed:.2}, expected at least {}", p + 1.0);
        finest.push(e[2]);
    }
    assert!(finest[2] < 0.1 * finest[1], "Q16 {:e} against Q9 {:e}", finest[2], finest[1]);
}
