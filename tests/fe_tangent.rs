//! The assembled FE tangent equals a central finite difference of the assembled
//! residual (docs/model.md §6), for the three element orders and, per layer, an anisotropic LCE
//! state, a Mooney–Rivlin solid and an Arruda–Boyce solid (N = 2, so the 8-chain
//! nonlinearity is strong at the test's strains).

use morphgen::fe::assembly::DofMapBuilder;
use morphgen::fe::mesh::{Axis, Mesh, Order, Side};
use morphgen::fe::solid::Solid;
use morphgen::material::lce::{Director, Lce, OrderLaw};
use morphgen::material::{ArrudaBoyce, Law, MooneyRivlin};

fn lce_layers(tag: u32) -> Law {
    Lce {
        order: OrderLaw { q0: 0.3, t_ni: 50.0, c: 10.0 },
        g: 5e5 * (1.0 + tag as f64),
        effectiveness: None,
        director: if tag == 0 { Director::OutOfPlane } else { Director::InPlane(0.3) },
    }
    .law(25.0, 80.0)
    .into()
}

fn mooney_rivlin_layers(tag: u32) -> Law {
    MooneyRivlin::new(2e5 * (1.0 + tag as f64), 1e5).unwrap().into()
}

fn arruda_boyce_layers(tag: u32) -> Law {
    ArrudaBoyce::new(3e5, 2.0 + 3.0 * tag as f64).unwrap().into()
}

/// The law of each layer (mesh tag 0 bottom, 1 top).
type Layers = fn(u32) -> Law;

fn solid(order: Order, law_of_layer: Layers) -> Solid {
    let mesh = Mesh::structured(
        &Axis::uniform(0.0, 2e-3, 3),
        &Axis::from_widths(0.0, &[1e-4, 1e-4], &[1, 1]),
        order,
        |_, j| j as u32,
    );
    let mut b = DofMapBuilder::new(mesh.n_nodes(), 2);
    let left = mesh.side_nodes(Side::Left);
    b.fix_nodes(&left, 0).fix_nodes(&left, 1);
    let nq = morphgen::fe::element::Quadrature::for_order(order).weights.len();
    let laws: Vec<Law> = mesh.tags.iter().flat_map(|&t| std::iter::repeat_n(law_of_layer(t), nq)).collect();
    let dofs = b.build();
    Solid::new(mesh, dofs, 1e-3, laws).unwrap()
}

#[test]
fn assembled_tangent_matches_central_difference() {
    let cases: [(&str, Layers); 3] =
        [("LCE", lce_layers), ("Mooney–Rivlin", mooney_rivlin_layers), ("Arruda–Boyce", arruda_boyce_layers)];
    for ((name, law), order) in
        cases.into_iter().flat_map(|c| [Order::Linear, Order::Quadratic, Order::Cubic].map(|o| (c, o)))
    {
        let mut s = solid(order, law);
        // A smooth, finite, non-trivial displacement.
        let u: Vec<f64> = (0..s.u.len())
            .map(|d| {
                let x = s.mesh.nodes[d / 2];
                if d % 2 == 0 { 0.05 * x[0] * (1.0 + 300.0 * x[1]) } else { 0.1 * x[0] * x[0] / 2e-3 + 0.02 * x[1] }
            })
            .collect();
        let mut u = u;
        for (d, &e) in s.dofs.eq.iter().enumerate() {
            if e == morphgen::fe::assembly::FIXED {
                u[d] = 0.0;
            }
        }
        s.assemble(&u, true).unwrap();
        let k = s.k_values_for_test().to_vec();
        let n = s.dofs.n_eq;
        let mut dense = vec![0.0; n * n];
        for c in 0..n {
            for idx in s.pattern.col_ptr[c]..s.pattern.col_ptr[c + 1] {
                dense[s.pattern.row_idx[idx] * n + c] = k[idx];
            }
        }
        let scale = k.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let h = 1e-8;
        let mut worst: f64 = 0.0;
        for c in 0..n {
            let mut up = u.clone();
            let mut um = u.clone();
            for (d, &e) in s.dofs.eq.iter().enumerate() {
                if e == c {
                    up[d] += h;
                    um[d] -= h;
                }
            }
            s.assemble(&up, false).unwrap();
            let rp = s.residual_for_test().to_vec();
            s.assemble(&um, false).unwrap();
            let rm = s.residual_for_test().to_vec();
            for r in 0..n {
                let fd = (rp[r] - rm[r]) / (2.0 * h);
                worst = worst.max((fd - dense[r * n + c]).abs() / scale);
            }
        }
        assert!(worst < 1e-6, "{name} {order:?}: worst relative tangent error {worst:e}");
    }
}
