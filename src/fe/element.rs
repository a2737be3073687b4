//! Tensor-product Lagrange shape functions and Gauss quadrature on the reference square
//! (D = 2: Q4, Q9, Q16) and cube (D = 3: Q8, Q27, Q64), and the per-element values
//! (shape gradients in the reference configuration, integration weights) computed once
//! per mesh and reused by every assembly. The dimension is a const parameter, so one
//! code path serves both and each is monomorphised; it defaults to 2, the plane-stress
//! body's.

use crate::fe::mesh::{Grid, MAX_NODES, Order};

/// Gauss–Legendre points and weights on [−1, 1].
pub fn gauss_1d(n: usize) -> (Vec<f64>, Vec<f64>) {
    match n {
        1 => (vec![0.0], vec![2.0]),
        2 => {
            let a = 1.0 / 3f64.sqrt();
            (vec![-a, a], vec![1.0, 1.0])
        }
        3 => {
            let a = (0.6f64).sqrt();
            (vec![-a, 0.0, a], vec![5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0])
        }
        _ => {
            let a = ((3.0 - 2.0 * (1.2f64).sqrt()) / 7.0).sqrt();
            let b = ((3.0 + 2.0 * (1.2f64).sqrt()) / 7.0).sqrt();
            let wa = (18.0 + 30f64.sqrt()) / 36.0;
            let wb = (18.0 - 30f64.sqrt()) / 36.0;
            (vec![-b, -a, a, b], vec![wb, wa, wa, wb])
        }
    }
}

/// Tensor-product rule on the reference square (D = 2) or cube (D = 3).
#[derive(Clone, Debug)]
pub struct Quadrature<const D: usize = 2> {
    pub points: Vec<[f64; D]>,
    pub weights: Vec<f64>,
}

impl<const D: usize> Quadrature<D> {
    /// The n^D-point Gauss rule, the first coordinate running fastest; the weight is the
    /// product of the 1-D weights taken in axis order (so D = 2 is [`Quadrature::gauss`]).
    pub fn tensor(n: usize) -> Self {
        let (p, w) = gauss_1d(n);
        let total = n.pow(D as u32);
        let mut points = Vec::with_capacity(total);
        let mut weights = Vec::with_capacity(total);
        for flat in 0..total {
            let mut idx = [0usize; D];
            let mut r = flat;
            for v in idx.iter_mut() {
                *v = r % n;
                r /= n;
            }
            points.push(idx.map(|i| p[i]));
            let mut wt = w[idx[0]];
            for &i in &idx[1..] {
                wt *= w[i];
            }
            weights.push(wt);
        }
        Self { points, weights }
    }

    /// The full-integration rule of an element order in dimension D.
    pub fn full(order: Order) -> Self {
        Self::tensor(order.step() + 1)
    }
}

impl Quadrature {
    pub fn gauss(n: usize) -> Self {
        let (p, w) = gauss_1d(n);
        let mut points = Vec::new();
        let mut weights = Vec::new();
        for (j, yj) in p.iter().enumerate() {
            for (i, xi) in p.iter().enumerate() {
                points.push([*xi, *yj]);
                weights.push(w[i] * w[j]);
            }
        }
        Self { points, weights }
    }

    /// The full-integration rule of an element order.
    pub fn for_order(order: Order) -> Self {
        match order {
            Order::Linear => Self::gauss(2),
            Order::Quadratic => Self::gauss(3),
            Order::Cubic => Self::gauss(4),
        }
    }
}

/// 1-D Lagrange polynomials of degree 1–3 on equally spaced nodes of [−1, 1] and their
/// derivatives at x (the first `degree + 1` entries).
pub fn lagrange_1d(degree: usize, x: f64) -> ([f64; 4], [f64; 4]) {
    match degree {
        1 => ([0.5 * (1.0 - x), 0.5 * (1.0 + x), 0.0, 0.0], [-0.5, 0.5, 0.0, 0.0]),
        2 => ([0.5 * x * (x - 1.0), 1.0 - x * x, 0.5 * x * (x + 1.0), 0.0], [x - 0.5, -2.0 * x, x + 0.5, 0.0]),
        _ => {
            // Nodes −1, −1/3, 1/3, 1.
            let (a, b) = (9.0 / 16.0, 27.0 / 16.0);
            let (x2, t) = (x * x, 1.0 / 3.0);
            (
                [
                    -a * (x2 - t * t) * (x - 1.0),
                    b * (x2 - 1.0) * (x - t),
                    -b * (x2 - 1.0) * (x + t),
                    a * (x2 - t * t) * (x + 1.0),
                ],
                [
                    -a * (3.0 * x2 - 2.0 * x - t * t),
                    b * (3.0 * x2 - 2.0 * t * x - 1.0),
                    -b * (3.0 * x2 + 2.0 * t * x - 1.0),
                    a * (3.0 * x2 + 2.0 * x - t * t),
                ],
            )
        }
    }
}

/// Shape values and reference gradients at ξ; only the first `nodes_per_element` used.
pub fn shape(order: Order, xi: [f64; 2]) -> ([f64; MAX_NODES], [[f64; 2]; MAX_NODES]) {
    let mut n = [0.0; MAX_NODES];
    let mut d = [[0.0; 2]; MAX_NODES];
    match order {
        Order::Linear => {
            let s = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
            for (a, (sx, sy)) in s.iter().enumerate() {
                n[a] = 0.25 * (1.0 + sx * xi[0]) * (1.0 + sy * xi[1]);
                d[a] = [0.25 * sx * (1.0 + sy * xi[1]), 0.25 * sy * (1.0 + sx * xi[0])];
            }
        }
        Order::Quadratic | Order::Cubic => {
            let (lx, dx) = lagrange_1d(order.step(), xi[0]);
            let (ly, dy) = lagrange_1d(order.step(), xi[1]);
            for (a, (i, j)) in order.local_grid().iter().enumerate() {
                n[a] = lx[*i] * ly[*j];
                d[a] = [dx[*i] * ly[*j], lx[*i] * dy[*j]];
            }
        }
    }
    (n, d)
}

/// Shape values and reference gradients of the element of `order` in dimension D at ξ,
/// in the node order of [`Order::cell_grid`]: the 2-D elements are exactly [`shape`],
/// the 3-D ones the products of the 1-D Lagrange polynomials.
pub fn shape_nd<const D: usize>(order: Order, xi: &[f64; D]) -> (Vec<f64>, Vec<[f64; D]>) {
    if D == 2 {
        let (n, d) = shape(order, [xi[0], xi[1]]);
        let npe = order.nodes_per_element();
        let grads = d[..npe]
            .iter()
            .map(|g| {
                let mut o = [0.0; D];
                o[0] = g[0];
                o[1] = g[1];
                o
            })
            .collect();
        return (n[..npe].to_vec(), grads);
    }
    let p = order.step();
    let l: Vec<([f64; 4], [f64; 4])> = xi.iter().map(|&x| lagrange_1d(p, x)).collect();
    let grid = order.cell_grid::<D>();
    let mut n = Vec::with_capacity(grid.len());
    let mut d = Vec::with_capacity(grid.len());
    for ijk in &grid {
        let mut v = 1.0;
        let mut g = [1.0; D];
        for (ax, &i) in ijk.iter().enumerate() {
            v *= l[ax].0[i];
            for (m, gm) in g.iter_mut().enumerate() {
                *gm *= if m == ax { l[ax].1[i] } else { l[ax].0[i] };
            }
        }
        n.push(v);
        d.push(g);
    }
    (n, d)
}

/// Determinant and inverse of a D × D Jacobian (D = 2 or 3), the 2-D one written out as
/// it always was so plane results stay bit-identical.
#[inline]
pub fn det_inverse<const D: usize>(j: &[[f64; D]; D]) -> (f64, [[f64; D]; D]) {
    let mut inv = [[0.0; D]; D];
    if D == 2 {
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        inv[0][0] = j[1][1] / det;
        inv[0][1] = -j[0][1] / det;
        inv[1][0] = -j[1][0] / det;
        inv[1][1] = j[0][0] / det;
        return (det, inv);
    }
    let c = |r: usize, s: usize| {
        let (r1, r2) = ((r + 1) % 3, (r + 2) % 3);
        let (s1, s2) = ((s + 1) % 3, (s + 2) % 3);
        j[r1][s1] * j[r2][s2] - j[r1][s2] * j[r2][s1]
    };
    let det = j[0][0] * c(0, 0) + j[0][1] * c(0, 1) + j[0][2] * c(0, 2);
    for (r, row) in inv.iter_mut().enumerate() {
        for (s, v) in row.iter_mut().enumerate() {
            // inverse = adjugate / det, adjugate = cofactorᵀ
            *v = c(s, r) / det;
        }
    }
    (det, inv)
}

/// Geometry of every element at its quadrature points, computed once per mesh.
#[derive(Clone, Debug)]
pub struct ElementValues<const D: usize = 2> {
    pub nodes_per_element: usize,
    pub n_qp: usize,
    /// Shape values, `[q][a]` (identical for every element).
    pub n: Vec<f64>,
    /// Reference shape gradients ∂N_a/∂X, `[e][q][a]`.
    pub dndx: Vec<[f64; D]>,
    /// det(∂X/∂ξ) × weight, `[e][q]`.
    pub jxw: Vec<f64>,
    /// Reference coordinates of the quadrature points, `[e][q]`.
    pub xq: Vec<[f64; D]>,
}

impl<const D: usize> ElementValues<D> {
    pub fn new(mesh: &impl Grid<D>, quad: &Quadrature<D>) -> Result<Self, String> {
        let order = mesh.order();
        let npe = order.nodes_per_cell(D);
        let nq = quad.points.len();
        let mut n = Vec::with_capacity(nq * npe);
        let shapes: Vec<_> = quad.points.iter().map(|p| shape_nd::<D>(order, p)).collect();
        for (sv, _) in &shapes {
            n.extend_from_slice(&sv[..npe]);
        }
        let ne = mesh.n_cells();
        let nodes = mesh.points();
        let mut dndx = Vec::with_capacity(ne * nq * npe);
        let mut jxw = Vec::with_capacity(ne * nq);
        let mut xq = Vec::with_capacity(ne * nq);
        for e in 0..ne {
            let conn = mesh.cell(e);
            for (q, (sv, dv)) in shapes.iter().enumerate() {
                let mut jac = [[0.0; D]; D];
                let mut x = [0.0; D];
                for a in 0..npe {
                    let p = nodes[conn[a]];
                    for i in 0..D {
                        x[i] += sv[a] * p[i];
                        for k in 0..D {
                            jac[i][k] += p[i] * dv[a][k];
                        }
                    }
                }
                let (det, inv) = det_inverse(&jac);
                if det <= 0.0 {
                    return Err(format!("element {e} has a non-positive Jacobian ({det:e}) in the reference mesh"));
                }
                for a in 0..npe {
                    // ∂N/∂X_k = ∂N/∂ξ_m (∂ξ_m/∂X_k), summed from the first term (not
                    // from 0.0, which would turn −0 into +0)
                    let mut g = [0.0; D];
                    for (k, gk) in g.iter_mut().enumerate() {
                        let mut s = dv[a][0] * inv[0][k];
                        for m in 1..D {
                            s += dv[a][m] * inv[m][k];
                        }
                        *gk = s;
                    }
                    dndx.push(g);
                }
                jxw.push(det * quad.weights[q]);
                xq.push(x);
            }
        }
        Ok(Self { nodes_per_element: npe, n_qp: nq, n, dndx, jxw, xq })
    }

    pub fn grads(&self, e: usize, q: usize) -> &[[f64; D]] {
        let s = (e * self.n_qp + q) * self.nodes_per_element;
        &self.dndx[s..s + self.nodes_per_element]
    }

    pub fn values(&self, q: usize) -> &[f64] {
        &self.n[q * self.nodes_per_element..(q + 1) * self.nodes_per_element]
    }

    /// Mean over element e of a quadrature-point field `f(q)`, weighted by the quadrature
    /// weights and the Jacobian: ∫_e f dA / ∫_e dA.
    pub fn cell_mean(&self, e: usize, f: impl Fn(usize) -> f64) -> f64 {
        let w = &self.jxw[e * self.n_qp..(e + 1) * self.n_qp];
        w.iter().enumerate().map(|(q, w)| w * f(q)).sum::<f64>() / w.iter().sum::<f64>()
    }

    /// [`ElementValues::cell_mean`] of every element of a field stored `[e][q]`.
    pub fn cell_means(&self, qp: &[f64]) -> Vec<f64> {
        (0..qp.len() / self.n_qp).map(|e| self.cell_mean(e, |q| qp[e * self.n_qp + q])).collect()
    }

    /// Interpolates a nodal scalar field at quadrature point q of element e.
    pub fn interpolate(&self, conn: &[usize], q: usize, field: &[f64]) -> f64 {
        self.values(q).iter().zip(conn).map(|(n, &a)| n * field[a]).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::mesh::{Axis, Mesh};

    #[test]
    fn partition_of_unity_and_quadrature_exactness() {
        for order in [Order::Linear, Order::Quadratic, Order::Cubic] {
            let npe = order.nodes_per_element();
            for xi in [[0.3, -0.7], [-1.0, 1.0], [0.0, 0.0]] {
                let (n, d) = shape(order, xi);
                assert!((n[..npe].iter().sum::<f64>() - 1.0).abs() < 1e-14);
                assert!(d[..npe].iter().map(|g| g[0]).sum::<f64>().abs() < 1e-14);
            }
        }
        // ∫_{-1}^{1} x^6 dx = 2/7 is exact with 4 points; x^4 with 3.
        let (p, w) = gauss_1d(4);
        let s: f64 = p.iter().zip(&w).map(|(x, w)| w * x.powi(6)).sum();
        assert!((s - 2.0 / 7.0).abs() < 1e-14);
        let (p, w) = gauss_1d(3);
        let s: f64 = p.iter().zip(&w).map(|(x, w)| w * x.powi(4)).sum();
        assert!((s - 0.4).abs() < 1e-14);
    }

    /// Each element interpolates the polynomials of its space exactly: the nodal values of
    /// x³y³ (Q16), x²y² (Q9), xy (Q4) give back the field and its gradient at every
    /// quadrature point; the shape gradients are the central differences of the values.
    #[test]
    fn elements_reproduce_their_polynomial_space() {
        let x = Axis::from_widths(0.0, &[1.0, 2.0], &[1, 2]);
        let y = Axis::from_widths(0.5, &[0.5, 1.0], &[1, 1]);
        for order in [Order::Linear, Order::Quadratic, Order::Cubic] {
            let p = order.step() as i32;
            let f = |x: [f64; 2]| x[0].powi(p) * x[1].powi(p) + 0.3 * x[0] - x[1];
            let g = |x: [f64; 2]| {
                let d = p as f64;
                [d * x[0].powi(p - 1) * x[1].powi(p) + 0.3, d * x[0].powi(p) * x[1].powi(p - 1) - 1.0]
            };
            let m = Mesh::structured(&x, &y, order, |_, _| 0);
            let ev = ElementValues::new(&m, &Quadrature::for_order(order)).unwrap();
            let field: Vec<f64> = m.nodes.iter().map(|n| f(*n)).collect();
            for e in 0..m.n_elements() {
                let conn = m.element(e);
                for q in 0..ev.n_qp {
                    let xq = ev.xq[e * ev.n_qp + q];
                    assert!((ev.interpolate(conn, q, &field) - f(xq)).abs() < 1e-12, "{order:?}");
                    let gr = ev.grads(e, q);
                    let gx: f64 = gr.iter().zip(conn).map(|(d, &a)| d[0] * field[a]).sum();
                    let gy: f64 = gr.iter().zip(conn).map(|(d, &a)| d[1] * field[a]).sum();
                    let want = g(xq);
                    assert!((gx - want[0]).abs() < 1e-11 && (gy - want[1]).abs() < 1e-11, "{order:?}");
                }
            }
            let h = 1e-6;
            let npe = order.nodes_per_element();
            for xi in [[0.3, -0.7], [-0.9, 0.2]] {
                let (_, d) = shape(order, xi);
                let (np, _) = shape(order, [xi[0] + h, xi[1]]);
                let (nm, _) = shape(order, [xi[0] - h, xi[1]]);
                for a in 0..npe {
                    assert!(((np[a] - nm[a]) / (2.0 * h) - d[a][0]).abs() < 1e-8, "{order:?} node {a}");
                }
            }
            // Kronecker property at the nodes of one element.
            for (a, &(i, j)) in order.local_grid().iter().enumerate() {
                let xi = [-1.0 + 2.0 * i as f64 / p as f64, -1.0 + 2.0 * j as f64 / p as f64];
                let (n, _) = shape(order, xi);
                for b in 0..npe {
                    assert!((n[b] - if a == b { 1.0 } else { 0.0 }).abs() < 1e-14, "{order:?} {a} {b}");
                }
            }
        }
    }

    #[test]
    fn area_and_gradients_on_a_block_mesh() {
        let x = Axis::from_widths(0.0, &[1.0, 2.0], &[2, 3]);
        let y = Axis::uniform(0.0, 0.5, 2);
        for order in [Order::Linear, Order::Quadratic, Order::Cubic] {
            let m = Mesh::structured(&x, &y, order, |_, _| 0);
            let ev = ElementValues::new(&m, &Quadrature::for_order(order)).unwrap();
            let area: f64 = ev.jxw.iter().sum();
            assert!((area - 1.5).abs() < 1e-13);
            // Gradient of the linear field f = 2X + 3Y is reproduced exactly.
            let f: Vec<f64> = m.nodes.iter().map(|p| 2.0 * p[0] + 3.0 * p[1]).collect();
            for e in 0..m.n_elements() {
                let conn = m.element(e);
                for q in 0..ev.n_qp {
                    let g = ev.grads(e, q);
                    let gx: f64 = g.iter().zip(conn).map(|(d, &a)| d[0] * f[a]).sum();
                    let gy: f64 = g.iter().zip(conn).map(|(d, &a)| d[1] * f[a]).sum();
                    assert!((gx - 2.0).abs() < 1e-12 && (gy - 3.0).abs() < 1e-12);
                }
            }
        }
    }

    /// Cell means weight the points: the mean of X² over [a, b] is (a² + ab + b²)/3,
    /// which the plain average of the 3 × 3 Gauss values misses.
    #[test]
    fn cell_means_are_area_weighted() {
        let m = Mesh::structured(&Axis::uniform(1.0, 3.0, 1), &Axis::uniform(0.0, 0.5, 1), Order::Quadratic, |_, _| 0);
        let ev = ElementValues::new(&m, &Quadrature::for_order(Order::Quadratic)).unwrap();
        let f: Vec<f64> = ev.xq.iter().map(|x| x[0] * x[0]).collect();
        let exact = (1.0 + 3.0 + 9.0) / 3.0;
        assert!((ev.cell_means(&f)[0] - exact).abs() < 1e-12);
        let plain = f.iter().sum::<f64>() / f.len() as f64;
        assert!((plain - exact).abs() > 1e-2, "the unweighted mean {plain} would pass too");
    }

    /// The hexahedra (Q8, Q27, Q64): partition of unity, the Kronecker property at their
    /// nodes, and reference gradients equal to central differences of the values.
    #[test]
    fn hex_shape_functions() {
        for order in [Order::Linear, Order::Quadratic, Order::Cubic] {
            let p = order.step();
            let npe = order.nodes_per_cell(3);
            for xi in [[0.3, -0.7, 0.1], [-1.0, 1.0, 0.5], [0.0, 0.0, 0.0], [0.9, 0.2, -0.6]] {
                let (n, d) = shape_nd::<3>(order, &xi);
                assert_eq!((n.len(), d.len()), (npe, npe));
                assert!((n.iter().sum::<f64>() - 1.0).abs() < 1e-13, "{order:?}");
                for k in 0..3 {
                    assert!(d.iter().map(|g| g[k]).sum::<f64>().abs() < 1e-12, "{order:?}");
                }
                let h = 1e-6;
                for k in 0..3 {
                    let (mut a, mut b) = (xi, xi);
                    a[k] += h;
                    b[k] -= h;
                    let (na, nb) = (shape_nd::<3>(order, &a).0, shape_nd::<3>(order, &b).0);
                    for m in 0..npe {
                        let fd = (na[m] - nb[m]) / (2.0 * h);
                        assert!((fd - d[m][k]).abs() < 1e-8, "{order:?} node {m} axis {k}: {fd} vs {}", d[m][k]);
                    }
                }
            }
            for (a, ijk) in order.cell_grid::<3>().iter().enumerate() {
                let xi = ijk.map(|i| -1.0 + 2.0 * i as f64 / p as f64);
                let (n, _) = shape_nd::<3>(order, &xi);
                for (b, v) in n.iter().enumerate() {
                    assert!((v - if a == b { 1.0 } else { 0.0 }).abs() < 1e-14, "{order:?} {a} {b}");
                }
            }
        }
    }

    /// The 2-D path of the generic shape functions and rule is the plane one, bit for bit.
    #[test]
    fn generic_2d_is_the_plane_element() {
        for order in [Order::Linear, Order::Quadratic, Order::Cubic] {
            let (q, g) = (Quadrature::for_order(order), Quadrature::<2>::full(order));
            assert_eq!((q.points.clone(), q.weights.clone()), (g.points, g.weights));
            for xi in &q.points {
                let (n, d) = shape(order, *xi);
                let (gn, gd) = shape_nd::<2>(order, xi);
                let npe = order.nodes_per_element();
                assert_eq!(&n[..npe], &gn[..]);
                assert_eq!(&d[..npe], &gd[..]);
            }
        }
    }

    /// The n³-point rule integrates x^a y^b z^c exactly for a, b, c ≤ 2n − 1 (and not
    /// beyond: the 2n-th power is missed).
    #[test]
    fn hex_gauss_rules_integrate_polynomials_exactly() {
        let exact_1d = |a: i32| if a % 2 == 1 { 0.0 } else { 2.0 / (a as f64 + 1.0) };
        for n in 1..=4 {
            let q = Quadrature::<3>::tensor(n);
            assert_eq!(q.points.len(), n * n * n);
            let top = 2 * n as i32 - 1;
            for (a, b, c) in [(top, 0, 0), (0, top, 1), (top - 1, 1, top - 1), (top, top, top - 1)] {
                let v: f64 =
                    q.points.iter().zip(&q.weights).map(|(x, w)| w * x[0].powi(a) * x[1].powi(b) * x[2].powi(c)).sum();
                let want = exact_1d(a) * exact_1d(b) * exact_1d(c);
                assert!((v - want).abs() < 1e-13, "n = {n}, x^{a} y^{b} z^{c}: {v} vs {want}");
            }
            let v: f64 = q.points.iter().zip(&q.weights).map(|(x, w)| w * x[2].powi(2 * n as i32)).sum();
            assert!((v - exact_1d(2 * n as i32) * 4.0).abs() > 1e-6, "n = {n}");
        }
    }

    /// A hexahedron distorted by a trilinear map (one corner pulled out) has the volume
    /// of that map, integrated exactly by every order; a linear field's gradient is exact.
    #[test]
    fn volume_of_a_distorted_hex() {
        use crate::fe::mesh::HexMesh;
        // Unit cube with corner (1, 1, 1) moved to (1.3, 1.2, 1.4): X = ξ-cube + δ·(xyz).
        let delta = [0.3, 0.2, 0.4];
        for order in [Order::Linear, Order::Quadratic, Order::Cubic] {
            let ax = Axis::uniform(0.0, 1.0, 1);
            let mut m = HexMesh::structured([&ax, &ax, &ax], order, |_, _, _| 0);
            for n in &mut m.nodes {
                let w = n[0] * n[1] * n[2];
                for d in 0..3 {
                    n[d] += delta[d] * w;
                }
            }
            let ev = ElementValues::<3>::new(&m, &Quadrature::<3>::full(order)).unwrap();
            // The reference: the closed-form det J of the map, of degree ≤ 2 in each
            // coordinate, integrated by a 4-point rule per axis (exact for it).
            let detj = |x: f64, y: f64, z: f64| {
                let j = [
                    [1.0 + delta[0] * y * z, delta[0] * x * z, delta[0] * x * y],
                    [delta[1] * y * z, 1.0 + delta[1] * x * z, delta[1] * x * y],
                    [delta[2] * y * z, delta[2] * x * z, 1.0 + delta[2] * x * y],
                ];
                det_inverse(&j).0
            };
            let g = Quadrature::<3>::tensor(4);
            let want: f64 = g
                .points
                .iter()
                .zip(&g.weights)
                .map(|(p, w)| w / 8.0 * detj(0.5 * (p[0] + 1.0), 0.5 * (p[1] + 1.0), 0.5 * (p[2] + 1.0)))
                .sum();
            let vol: f64 = ev.jxw.iter().sum();
            assert!((vol - want).abs() < 1e-13, "{order:?}: {vol} vs {want}");
            assert!(want > 1.2, "the distortion changes the volume ({want})");
            let f: Vec<f64> = m.nodes.iter().map(|p| 2.0 * p[0] - p[1] + 0.5 * p[2]).collect();
            for q in 0..ev.n_qp {
                let gr = ev.grads(0, q);
                for (k, want) in [2.0, -1.0, 0.5].iter().enumerate() {
                    let v: f64 = gr.iter().zip(m.element(0)).map(|(d, &a)| d[k] * f[a]).sum();
                    assert!((v - want).abs() < 1e-12, "{order:?}");
                }
            }
        }
    }
}
