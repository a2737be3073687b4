//! Transient heat conduction ρ C ∂T/∂t = k ∇²T on the reference configuration
//! (docs/model.md §3.5): prescribed temperature on chosen nodes (the heated bottom), all other
//! edges insulated. Backward Euler with a fixed step, so the system matrix
//! M/Δt + K is assembled and factored once per scene; each step is one solve.

use crate::fe::assembly::{DofMapBuilder, FIXED, SparsePattern};
use crate::fe::element::ElementValues;
use crate::fe::linear::SymmetricSolver;
use crate::fe::mesh::Mesh;

#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct ThermalProperties {
    /// Conductivity k, W/(m K).
    pub conductivity: f64,
    /// Density ρ, kg/m³.
    pub density: f64,
    /// Specific heat C, J/(kg K).
    pub heat_capacity: f64,
}

impl ThermalProperties {
    pub fn diffusivity(&self) -> f64 {
        self.conductivity / (self.density * self.heat_capacity)
    }
}

/// Nodal temperature snapshots at increasing times, interpolated linearly between them.
#[derive(Clone, Debug)]
pub struct ThermalHistory {
    pub times: Vec<f64>,
    pub fields: Vec<Vec<f64>>,
}

impl ThermalHistory {
    /// A spatially uniform history T(t) sampled at the given times.
    pub fn uniform(n_nodes: usize, times: Vec<f64>, t_of: impl Fn(f64) -> f64) -> Self {
        let fields = times.iter().map(|&t| vec![t_of(t); n_nodes]).collect();
        Self { times, fields }
    }

    /// Nodal field at time t (clamped to the recorded range).
    pub fn at(&self, t: f64, out: &mut Vec<f64>) {
        let n = self.times.len();
        out.clear();
        if n == 0 {
            return;
        }
        if t <= self.times[0] || n == 1 {
            out.extend_from_slice(&self.fields[0]);
            return;
        }
        if t >= self.times[n - 1] {
            out.extend_from_slice(&self.fields[n - 1]);
            return;
        }
        let k = self.times.partition_point(|&x| x <= t).clamp(1, n - 1);
        let (t0, t1) = (self.times[k - 1], self.times[k]);
        let w = (t - t0) / (t1 - t0);
        out.extend(self.fields[k - 1].iter().zip(&self.fields[k]).map(|(a, b)| a + w * (b - a)));
    }
}

/// Time span and step of a heat solve, and the uniform initial temperature.
#[derive(Clone, Copy, Debug)]
pub struct Schedule {
    pub t_initial: f64,
    pub t_end: f64,
    pub dt: f64,
}

/// Integrates the heat equation from a uniform `t_initial` to `t_end` with step `dt`,
/// the nodes `heated` following `t_boundary(time)`.
pub fn solve(
    mesh: &Mesh,
    values: &ElementValues,
    props: &ThermalProperties,
    heated: &[usize],
    t_boundary: &dyn Fn(f64) -> f64,
    schedule: Schedule,
) -> Result<ThermalHistory, String> {
    let _phase = crate::profile::scope(crate::profile::Phase::Heat);
    let Schedule { t_initial, t_end, dt } = schedule;
    if !(dt > 0.0 && t_end >= 0.0) {
        return Err(format!("heat: invalid time step {dt} or end time {t_end}"));
    }
    // Before anything is allocated: the history keeps one nodal field per step.
    let n_steps = (t_end / dt).ceil().max(1.0);
    crate::budget::plan(n_steps, &format!("heating.dt = {dt:e} s"))?;
    let nn = mesh.n_nodes();
    let full_map = DofMapBuilder::new(nn, 1).build();
    let mut b = DofMapBuilder::new(nn, 1);
    b.fix_nodes(heated, 0);
    let red_map = b.build();
    let conn = |e: usize| mesh.element(e).to_vec();
    let full = SparsePattern::new(&full_map, mesh.n_elements(), conn);
    let red = SparsePattern::new(&red_map, mesh.n_elements(), conn);
    let npe = values.nodes_per_element;
    let rho_c = props.density * props.heat_capacity;
    let mut m_full = vec![0.0; full.nnz()];
    let mut a_full = vec![0.0; full.nnz()];
    let mut a_red = vec![0.0; red.nnz()];
    let mut me = vec![0.0; npe * npe];
    let mut ae = vec![0.0; npe * npe];
    for e in 0..mesh.n_elements() {
        me.iter_mut().for_each(|v| *v = 0.0);
        ae.iter_mut().for_each(|v| *v = 0.0);
        for q in 0..values.n_qp {
            let w = values.jxw[e * values.n_qp + q];
            let n = values.values(q);
            let g = values.grads(e, q);
            for a in 0..npe {
                for bb in 0..npe {
                    let m = rho_c * n[a] * n[bb] * w;
                    let k = props.conductivity * (g[a][0] * g[bb][0] + g[a][1] * g[bb][1]) * w;
                    me[a * npe + bb] += m;
                    ae[a * npe + bb] += m / dt + k;
                }
            }
        }
        full.add_element(e, &me, &mut m_full);
        full.add_element(e, &ae, &mut a_full);
        red.add_element(e, &ae, &mut a_red);
    }
    let mut lu = SymmetricSolver::new(&red)?;
    lu.factor(&red, &a_red)?;
    let n_steps = n_steps as usize;
    let mut temp = vec![t_initial; nn];
    let mut times = vec![0.0];
    let mut fields = vec![temp.clone()];
    let mut mt = vec![0.0; nn];
    let mut at = vec![0.0; nn];
    let mut tilde = vec![0.0; nn];
    let mut rhs = vec![0.0; red_map.n_eq];
    for step in 1..=n_steps {
        crate::budget::step(1)?;
        let time = step as f64 * dt;
        let tb = t_boundary(time);
        full.mul(&m_full, &temp, &mut mt);
        tilde.iter_mut().for_each(|v| *v = 0.0);
        for &h in heated {
            tilde[h] = tb;
        }
        full.mul(&a_full, &tilde, &mut at);
        for node in 0..nn {
            let eq = red_map.eq[node];
            if eq != FIXED {
                rhs[eq] = mt[node] / dt - at[node];
            }
        }
        lu.solve(&mut rhs)?;
        for node in 0..nn {
            let eq = red_map.eq[node];
            temp[node] = if eq == FIXED { tb } else { rhs[eq] };
        }
        times.push(time);
        fields.push(temp.clone());
    }
    Ok(ThermalHistory { times, fields })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::element::Quadrature;
    use crate::fe::mesh::{Axis, Order, Side};

    /// 1D slab of height H at T0, bottom held at T1 from t = 0, top insulated:
    /// θ = (T − T1)/(T0 − T1) = Σ 4/((2n+1)π) sin((2n+1)π y/(2H)) exp(−((2n+1)π/(2H))² α t).
    fn fourier(y: f64, t: f64, h: f64, alpha: f64) -> f64 {
        (0..200)
            .map(|n| {
                let k = (2 * n + 1) as f64 * std::f64::consts::PI / (2.0 * h);
                4.0 / ((2 * n + 1) as f64 * std::f64::consts::PI) * (k * y).sin() * (-k * k * alpha * t).exp()
            })
            .sum()
    }

    #[test]
    fn slab_matches_fourier_series() {
        let h = 1e-3;
        let props = ThermalProperties { conductivity: 0.2, density: 1000.0, heat_capacity: 1050.0 };
        let alpha = props.diffusivity();
        let tau = h * h / alpha;
        for order in [Order::Linear, Order::Quadratic] {
            let cells = if order == Order::Linear { 40 } else { 20 };
            let mesh = Mesh::structured(&Axis::uniform(0.0, 2e-4, 1), &Axis::uniform(0.0, h, cells), order, |_, _| 0);
            let ev = ElementValues::new(&mesh, &Quadrature::for_order(order)).unwrap();
            let bottom = mesh.side_nodes(Side::Bottom);
            let dt = tau / 4000.0;
            let hist =
                solve(&mesh, &ev, &props, &bottom, &|_| 100.0, Schedule { t_initial: 20.0, t_end: 0.5 * tau, dt })
                    .unwrap();
            let mut field = Vec::new();
            let mut worst: f64 = 0.0;
            for frac in [0.05, 0.2, 0.5] {
                hist.at(frac * tau, &mut field);
                for node in mesh.column_nodes_near(0.0) {
                    let y = mesh.nodes[node][1];
                    let exact = 100.0 + (20.0 - 100.0) * fourier(y, frac * tau, h, alpha);
                    worst = worst.max((field[node] - exact).abs());
                }
            }
            // 80 K step; backward Euler with Δt = τ/4000 and these meshes stay within 0.1 K.
            assert!(worst < 0.1, "{order:?}: max error {worst} K");
        }
    }
}
