//! The thermo-mechanical LCE driver shared by the FE scenes: a temperature history
//! (heat conduction, or uniform when the scene does not need conduction) drives the
//! order parameter at every quadrature point; the solid is marched in time with
//! adaptive steps and output taken at the requested bottom temperatures.

use crate::fe::heat::{self, ThermalHistory, ThermalProperties};
use crate::fe::mesh::Side;
use crate::fe::newton::NewtonSettings;
use crate::fe::solid::Solid;
use crate::fe::stepping::{self, SolveReport, StepControl};
use crate::material::lce::Material;
use crate::params::{Params, Spec, Unit};
use crate::scene::{Fidelity, Preset};

/// Bottom-heating schedule: T_B ramps from `t_start` to `t_end` at `rate`, then holds.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Heating {
    pub t_start: f64,
    pub t_end: f64,
    pub rate: f64,
    pub hold: f64,
    /// Solve heat conduction (else the body follows T_B uniformly).
    pub conduction: bool,
    pub dt: f64,
    pub props: ThermalProperties,
}

impl Heating {
    pub fn specs(t_end: f64, rate: f64, k: f64, conduction: bool) -> Vec<Spec> {
        vec![
            Spec::real(
                "heating.t_start",
                Unit::Temperature,
                25.0,
                -100.0,
                400.0,
                "start (reference, stress-free) temperature",
            ),
            Spec::real("heating.t_end", Unit::Temperature, t_end, -100.0, 400.0, "final bottom temperature T_B"),
            Spec::positive("heating.rate", Unit::HeatingRate, rate, 1e4, "bottom heating rate").assumed(),
            Spec::real("heating.hold", Unit::Time, 0.0, 0.0, 1e5, "hold time at t_end"),
            Spec::choice(
                "heating.mode",
                &["conduction", "uniform"],
                if conduction { "conduction" } else { "uniform" },
                "conduction: transient heat from the heated bottom; uniform: the body follows T_B",
            ),
            Spec::positive("heating.conductivity", Unit::Conductivity, k, 1e4, "thermal conductivity k"),
            Spec::positive("heating.density", Unit::Density, 1000.0, 1e5, "mass density ρ_m").assumed(),
            Spec::positive("heating.heat_capacity", Unit::HeatCapacity, 1050.0, 1e6, "specific heat C"),
            Spec::positive("heating.dt", Unit::Time, 0.25, 1e4, "heat-conduction time step"),
        ]
    }

    pub fn from_params(p: &Params) -> Result<Self, String> {
        let h = Self {
            t_start: p.real("heating.t_start"),
            t_end: p.real("heating.t_end"),
            rate: p.real("heating.rate"),
            hold: p.real("heating.hold"),
            conduction: p.text("heating.mode") == "conduction",
            dt: p.real("heating.dt"),
            props: ThermalProperties {
                conductivity: p.real("heating.conductivity"),
                density: p.real("heating.density"),
                heat_capacity: p.real("heating.heat_capacity"),
            },
        };
        // The schedule heats: the order parameter, the stops and the snapshot ratios all
        // assume T_B rises (a cooling run would fail every sample).
        if h.t_end <= h.t_start {
            return Err(format!(
                "key `heating.t_end`: value {} degC is not above heating.t_start = {} degC; allowed ({}, 400] degC",
                h.t_end, h.t_start, h.t_start
            ));
        }
        Ok(h)
    }

    pub fn ramp_time(&self) -> f64 {
        (self.t_end - self.t_start).abs() / self.rate
    }
    pub fn duration(&self) -> f64 {
        self.ramp_time() + self.hold
    }
    /// T_B(time).
    pub fn bottom(&self, time: f64) -> f64 {
        let s = (time / self.ramp_time()).clamp(0.0, 1.0);
        self.t_start + s * (self.t_end - self.t_start)
    }
    /// Time at which T_B first reaches `tb` (clamped to the ramp).
    pub fn time_of(&self, tb: f64) -> f64 {
        ((tb - self.t_start) / (self.t_end - self.t_start)).clamp(0.0, 1.0) * self.ramp_time()
    }
}

pub fn solver_specs() -> Vec<Spec> {
    vec![
        Spec::real("solver.rel_tol", Unit::None, 1e-9, 1e-14, 1e-3, "Newton relative residual tolerance"),
        Spec::integer("solver.max_iterations", 25, 1, 200, "Newton iterations per step"),
        Spec::positive(
            "solver.max_step",
            Unit::TemperatureDifference,
            5.0,
            1e3,
            "largest bottom-temperature increment per step",
        ),
        Spec::positive(
            "solver.min_step",
            Unit::TemperatureDifference,
            1e-4,
            1e3,
            "smallest increment before the solve fails",
        ),
    ]
}

pub struct ThermoMechanical {
    pub solid: Solid,
    /// Material at every quadrature point.
    pub materials: Vec<Material>,
    pub heating: Heating,
    pub history: ThermalHistory,
    pub newton: NewtonSettings,
    pub control: StepControl,
}

impl ThermoMechanical {
    pub fn new(solid: Solid, materials: Vec<Material>, heating: Heating, p: &Params) -> Result<Self, String> {
        let history = if heating.conduction {
            let bottom = solid.mesh.side_nodes(Side::Bottom);
            let tb = |t: f64| heating.bottom(t);
            heat::solve(
                &solid.mesh,
                &solid.values,
                &heating.props,
                &bottom,
                &tb,
                heat::Schedule { t_initial: heating.t_start, t_end: heating.duration(), dt: heating.dt },
            )?
        } else {
            let n = (heating.duration() / heating.dt).ceil().max(1.0);
            crate::budget::plan(n, &format!("heating.dt = {:e} s", heating.dt))?;
            crate::budget::step(n as u64)?;
            let n = n as usize;
            let times = (0..=n).map(|i| heating.duration() * i as f64 / n as f64).collect();
            ThermalHistory::uniform(solid.mesh.n_nodes(), times, |t| heating.bottom(t))
        };
        // Step sizes are given as temperature increments of T_B; convert to time.
        let per_degree = 1.0 / heating.rate;
        let max = p.real("solver.max_step") * per_degree;
        let min = p.real("solver.min_step") * per_degree;
        Ok(Self {
            solid,
            materials,
            heating,
            history,
            newton: NewtonSettings {
                rel_tol: p.real("solver.rel_tol"),
                max_iterations: p.integer("solver.max_iterations") as usize,
                ..Default::default()
            },
            control: StepControl {
                min_key: Some(("solver.min_step", p.real("solver.min_step"), Unit::TemperatureDifference.si())),
                ..StepControl::new(max, min, max)
            },
        })
    }

    /// Nodal temperature and per-quadrature-point Q_eff at time t.
    pub fn fields_at(&self, time: f64, temp: &mut Vec<f64>, q: &mut Vec<f64>) {
        self.history.at(time, temp);
        let nq = self.solid.n_qp();
        q.clear();
        for e in 0..self.solid.mesh.n_elements() {
            let conn = self.solid.mesh.element(e);
            for k in 0..nq {
                let t = self.solid.values.interpolate(conn, k, temp);
                q.push(self.materials[e * nq + k].q_eff(self.heating.t_start, t));
            }
        }
    }

    /// Element means (area-weighted) of a quadrature-point field.
    pub fn cell_average(&self, qp: &[f64]) -> Vec<f64> {
        self.solid.values.cell_means(qp)
    }

    /// Marches through `stop_times` (increasing), calling `on_stop` at each.
    pub fn run(&mut self, stop_times: &[f64], on_stop: &mut dyn FnMut(&Self, usize, f64)) -> SolveReport {
        // Borrow the history and materials beside the mutably borrowed solid rather
        // than copying them (the history holds every heat step's nodal field).
        let (materials, history) = (&self.materials, &self.history);
        let t_start = self.heating.t_start;
        let mut temp = Vec::new();
        let mut set_state = move |solid: &mut Solid, time: f64| {
            history.at(time, &mut temp);
            let nq = solid.n_qp();
            let Solid { mesh, values, laws, .. } = solid;
            for e in 0..mesh.n_elements() {
                let conn = mesh.element(e);
                for k in 0..nq {
                    let t = values.interpolate(conn, k, &temp);
                    laws[e * nq + k] = materials[e * nq + k].law(t_start, t);
                }
            }
        };
        let mut stops_seen: Vec<(usize, f64)> = Vec::new();
        let mut snapshots: Vec<Vec<f64>> = Vec::new();
        let control = self.control;
        let newton = self.newton;
        let report =
            stepping::march(&mut self.solid, 0.0, stop_times, &control, &newton, &mut set_state, &mut |s, i, t| {
                stops_seen.push((i, t));
                snapshots.push(s.u.clone());
            });
        // Replay the recorded states so `on_stop` sees the whole driver.
        let final_u = self.solid.u.clone();
        for ((i, t), u) in stops_seen.into_iter().zip(snapshots) {
            self.solid.u = u;
            on_stop(self, i, t);
        }
        self.solid.u = final_u;
        report
    }
}

/// The stops of a heating run: the curve samples every `curve_step` of T_B (plus the
/// end of a hold) and the snapshot temperatures.
pub struct Stops {
    pub times: Vec<f64>,
    /// Index into `times` of each snapshot temperature.
    pub snapshots: Vec<usize>,
    /// Whether stop i is a curve sample. Snapshot-only stops stay out of the curves, so
    /// every sample of a campaign shares one curve grid whatever its snapshot temperatures.
    pub on_curve: Vec<bool>,
}

pub fn stop_times(h: &Heating, curve_step: f64, snapshot_temps: &[f64]) -> Stops {
    let n = ((h.t_end - h.t_start).abs() / curve_step).ceil().max(1.0) as usize;
    let mut curve: Vec<f64> = (1..=n).map(|i| h.ramp_time() * i as f64 / n as f64).collect();
    if h.hold > 0.0 {
        curve.push(h.duration());
    }
    let tol = 1e-9 * h.duration().max(1.0);
    let mut times = curve.clone();
    times.extend(snapshot_temps.iter().map(|&t| h.time_of(t)));
    times.sort_by(f64::total_cmp);
    times.dedup_by(|a, b| (*a - *b).abs() < tol);
    times.retain(|&t| t > 0.0);
    let nearest = |tt: f64| {
        times.iter().enumerate().min_by(|a, b| (a.1 - tt).abs().total_cmp(&(b.1 - tt).abs())).map_or(0, |x| x.0)
    };
    let snapshots = snapshot_temps.iter().map(|&t| nearest(h.time_of(t))).collect();
    let on_curve = times.iter().map(|t| curve.iter().any(|c| (c - t).abs() < tol)).collect();
    Stops { times, snapshots, on_curve }
}

impl ThermoMechanical {
    /// Picture/VTU state at time t: displacement, nodal T, cell Q_eff and G.
    pub fn snapshot(&self, label: String, at: f64, time: f64) -> crate::scene::Snapshot {
        let (mut temp, mut q) = (Vec::new(), Vec::new());
        self.fields_at(time, &mut temp, &mut q);
        let g: Vec<f64> = self.solid.laws.iter().map(|l| l.modulus()).collect();
        crate::scene::Snapshot {
            label,
            at,
            displacement: self.solid.u.clone(),
            point_fields: vec![("T".into(), temp)],
            cell_fields: vec![("Q_eff".into(), self.cell_average(&q)), ("G".into(), self.cell_average(&g))],
            caption: String::new(),
        }
    }
}

/// Whether the scene writes full fields (VTU states and deformed-shape pictures) at its
/// snapshot temperatures; curves and scalars are always written.
pub fn fields_spec() -> Spec {
    Spec::flag("output.fields", true, "write VTU states and deformed-shape pictures at the snapshot temperatures")
}

pub fn mesh_specs(cells_x: i64, cells_y: i64) -> Vec<Spec> {
    vec![
        Spec::choice("mesh.order", &["linear", "quadratic", "cubic"], "quadratic", "element order (Q4, Q9 or Q16)"),
        Spec::integer("mesh.cells_x", cells_x, 1, 4096, "cells along x per block"),
        Spec::integer("mesh.cells_y", cells_y, 1, 1024, "cells through the thickness per layer"),
    ]
}

/// Presets of the thermo-mechanical FE scenes: `cells` gives (cells_x, cells_y) of the
/// draft and reference meshes; the heat step and the largest T_B step follow the level. Standard is the spec defaults.
pub fn preset(level: Fidelity, cells: [(i64, i64); 2]) -> Preset {
    // The Newton tolerance stays at its default: tighter ones stall at round-off on
    // fine meshes and buy nothing against the discretisation error.
    let (c, dt, step) = match level {
        Fidelity::Standard => return Vec::new(),
        Fidelity::Draft => (cells[0], "0.5 s", "10 K"),
        Fidelity::Reference => (cells[1], "0.05 s", "1 K"),
    };
    vec![
        ("mesh.cells_x", c.0.into()),
        ("mesh.cells_y", c.1.into()),
        ("heating.dt", dt.into()),
        ("solver.max_step", step.into()),
    ]
}

pub fn order_from(p: &Params) -> crate::fe::mesh::Order {
    use crate::fe::mesh::Order;
    match p.text("mesh.order") {
        "linear" => Order::Linear,
        "cubic" => Order::Cubic,
        _ => Order::Quadratic,
    }
}

/// Checks a list of output temperatures lies within the heating range.
pub fn check_within(key: &str, temps: &[f64], h: &Heating) -> Result<(), String> {
    let (lo, hi) = if h.t_start < h.t_end { (h.t_start, h.t_end) } else { (h.t_end, h.t_start) };
    for &t in temps {
        if !(t > lo && t <= hi) {
            return Err(format!(
                "key `{key}`: temperature {t} °C is outside the heating range; allowed ({lo}, {hi}] °C"
            ));
        }
    }
    Ok(())
}
