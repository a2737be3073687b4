//! The vat under the laser: light and kinetics at every quadrature point of a structured
//! mesh, marched through the curing time (+ dark time), then the cured stiffness field.
//!
//! Time is cut into macro steps (a fraction of the spot's transit time √c/v, landing on
//! t_c and on output times). Within a macro step each point's kinetics is integrated
//! with its own light history:
//! - exact light: I(t) = Ī(x_q, t) T_q, the spot moving continuously; T_q = exp(−∫A) is
//!   the attenuation, fixed while the absorbance is constant;
//! - FE light: the nodal solution at the two ends of the macro step, linear in between.
//!
//! With state-dependent absorbance the light and the kinetics are coupled through A(C_I, ρ):
//! a predictor step with the light of the step start, the light recomputed from the
//! predicted state, and a corrector step with the light varying linearly between the two
//! (Heun's scheme: second order in the macro step, where freezing the light would be
//! first order). Constant absorbance builds the light once.
//!
//! Points are integrated one after the other: parallelism comes from running dataset
//! samples side by side.

use super::cure::CureLaw;
use super::kinetics::{self, Absorbance, Integrator, Kinetics, PointState, Stats};
use super::laser::{Laser, Surface};
use super::light::{Light, LightSolver};
use crate::fe::element::{ElementValues, Quadrature};
use crate::fe::mesh::{Axis, Mesh, Order};

/// Called after every macro step with the time, the index of the output stop reached
/// (if any) and the vat.
pub type Observer<'a> = dyn FnMut(f64, Option<usize>, &mut Vat) -> Result<(), String> + 'a;

/// Macro-step schedule: steps of at most `dt` up to `t_end`, landing on each of `breaks`;
/// from `dark.0` on (a break: no light from then on) steps of at most `dark.1`.
#[derive(Clone, Debug)]
pub struct Schedule {
    pub t_end: f64,
    pub dt: f64,
    pub breaks: Vec<f64>,
    pub dark: Option<(f64, f64)>,
}

/// Macro steps of a dark period. Without light a macro step resolves nothing: the
/// intensity is zero whatever the absorbance, so neither the light updates nor the
/// predictor–corrector coupling have anything to follow, and the adaptive kinetics
/// integrator sets its own steps inside each macro step to `kinetics.tolerance` (the
/// explicit one its fixed Δt). The macro steps there only sample the history (16 rows
/// show the dark cure's approach to its plateau) and bound the work of a long dark time
/// by a constant instead of dark time × v / √c.
pub const DARK_STEPS: f64 = 16.0;

impl Schedule {
    /// The marks `run` lands on after `from`: breaks and stops inside (from, t_end), then t_end.
    fn marks(&self, from: f64, stops: &[f64]) -> Vec<f64> {
        let tiny = self.tiny();
        let mut marks: Vec<f64> = self
            .breaks
            .iter()
            .chain(stops)
            .copied()
            .filter(|t| *t > from + tiny && *t < self.t_end)
            .chain(std::iter::once(self.t_end))
            .collect();
        marks.sort_by(f64::total_cmp);
        marks.dedup_by(|a, b| (*a - *b).abs() <= tiny);
        marks
    }

    fn tiny(&self) -> f64 {
        1e-12 * self.t_end.max(1.0)
    }

    /// The largest macro step of the segment that starts at `t`.
    fn step_at(&self, t: f64) -> f64 {
        match self.dark {
            Some((from, dt)) if t >= from - self.tiny() => dt,
            _ => self.dt,
        }
    }

    /// The macro steps `run` takes from `from` to the end, landing on `stops`: exactly the
    /// count of its loop, for the budget before the first step.
    pub fn steps(&self, from: f64, stops: &[f64]) -> f64 {
        let tiny = self.tiny();
        let mut t = from;
        let mut n = 0.0;
        for mark in self.marks(from, stops) {
            if mark <= t + tiny {
                continue;
            }
            n += ((mark - t) / self.step_at(t) * (1.0 - 1e-12)).ceil().max(1.0);
            t = mark;
        }
        n
    }
}

pub struct Vat {
    pub kinetics: Kinetics,
    pub absorbance: Absorbance,
    pub integrator: Integrator,
    pub light: Light,
    pub points: Vec<PointState>,
    pub time: f64,
    pub stats: Stats,
    pub macro_steps: usize,
    qp_x: Vec<f64>,
    qp_y: Vec<f64>,
    /// Light sample at the current time: attenuation (exact) or intensity (FE).
    now: Vec<f64>,
    end: Vec<f64>,
    saved: Vec<PointState>,
    a_buf: Vec<f64>,
    /// `now` holds the light sample of the current time.
    primed: bool,
}

impl Vat {
    pub fn new(
        mesh: &Mesh,
        values: &ElementValues,
        kinetics: Kinetics,
        absorbance: Absorbance,
        light: LightSolver,
        integrator: Integrator,
    ) -> Result<Self, String> {
        kinetics.validate()?;
        absorbance.validate()?;
        integrator.validate()?;
        let light = Light::new(mesh, values, light)?;
        let n = light.len();
        let mut vat = Self {
            kinetics,
            absorbance,
            integrator,
            light,
            points: vec![PointState::new(&kinetics); n],
            time: 0.0,
            stats: Stats::default(),
            macro_steps: 0,
            qp_x: values.xq.iter().map(|p| p[0]).collect(),
            qp_y: values.xq.iter().map(|p| p[1]).collect(),
            now: vec![0.0; n],
            end: vec![0.0; n],
            saved: Vec::with_capacity(n),
            a_buf: vec![0.0; n],
            primed: false,
        };
        vat.update_absorbance()?;
        Ok(vat)
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Replaces the state of every point (a later exposure of a layered part starts from
    /// the kinetics state the earlier ones left) and restarts the clock at t = 0, where a
    /// scan program starts; the light is rebuilt from the new state.
    pub fn restart_from(&mut self, states: &[PointState]) -> Result<(), String> {
        if states.len() != self.points.len() {
            return Err(format!("vat: {} point states for {} points", states.len(), self.points.len()));
        }
        self.points.copy_from_slice(states);
        self.time = 0.0;
        self.primed = false;
        self.update_absorbance()?;
        Ok(())
    }

    pub fn rho(&self, q: usize) -> f64 {
        self.kinetics.rho(&self.points[q].y)
    }

    fn is_fe(&self) -> bool {
        matches!(self.light.solver(), LightSolver::Fe { .. })
    }

    fn update_absorbance(&mut self) -> Result<bool, String> {
        if self.absorbance.is_constant() {
            return self.light.set_uniform_absorbance(self.absorbance.a_pol);
        }
        for (a, p) in self.a_buf.iter_mut().zip(&self.points) {
            *a = self.absorbance.at(&self.kinetics, &p.y);
        }
        self.light.set_absorbance(&self.a_buf)
    }

    /// The light sample of the current absorbance at time t into `end`.
    fn sample(&mut self, surface: &dyn Surface, t: f64) -> Result<(), String> {
        if self.is_fe() {
            self.light.intensity_qp(surface, t, &mut self.end)
        } else {
            self.end.copy_from_slice(self.light.attenuation());
            Ok(())
        }
    }

    fn integrate_all(&mut self, surface: &dyn Surface, t0: f64, t1: f64) -> Result<(), String> {
        let _phase = crate::profile::scope(crate::profile::Phase::Kinetics);
        let fe = self.is_fe();
        let span = t1 - t0;
        for q in 0..self.points.len() {
            let (a0, a1, x) = (self.now[q], self.end[q], self.qp_x[q]);
            let lerp = move |t: f64| a0 + (a1 - a0) * ((t - t0) / span).clamp(0.0, 1.0);
            let r = if fe {
                kinetics::advance(&self.kinetics, &mut self.points[q], t0, t1, lerp, &self.integrator, &mut self.stats)
            } else {
                let i = |t: f64| surface.intensity(x, t) * lerp(t);
                kinetics::advance(&self.kinetics, &mut self.points[q], t0, t1, i, &self.integrator, &mut self.stats)
            };
            r.map_err(|e| format!("point at ({:.4e}, {:.4e}) m: {e}", x, self.qp_y[q]))?;
        }
        Ok(())
    }

    /// Advances every point from the current time to t1 (one macro step).
    pub fn step(&mut self, surface: &dyn Surface, t1: f64) -> Result<(), String> {
        let t0 = self.time;
        if t1 <= t0 {
            return Ok(());
        }
        if !self.primed {
            self.sample(surface, t0)?;
            self.now.copy_from_slice(&self.end);
            self.primed = true;
        }
        if self.absorbance.is_constant() {
            self.sample(surface, t1)?;
            self.integrate_all(surface, t0, t1)?;
        } else {
            self.saved.clear();
            self.saved.extend_from_slice(&self.points);
            // Predictor: light of the step start held (FE: its end value from A_n).
            self.sample(surface, t1)?;
            if !self.is_fe() {
                self.end.copy_from_slice(&self.now);
            }
            self.integrate_all(surface, t0, t1)?;
            // Corrector: light recomputed from the predicted state.
            self.update_absorbance()?;
            self.sample(surface, t1)?;
            self.points.copy_from_slice(&self.saved);
            self.integrate_all(surface, t0, t1)?;
            self.update_absorbance()?;
            self.sample(surface, t1)?;
        }
        self.now.copy_from_slice(&self.end);
        self.time = t1;
        self.macro_steps += 1;
        Ok(())
    }

    /// Marches through the schedule; `observe(t, stop, vat)` after every macro step, with
    /// `Some(i)` when t is `stops[i]`.
    pub fn run(
        &mut self,
        surface: &dyn Surface,
        schedule: &Schedule,
        stops: &[f64],
        observe: &mut Observer,
    ) -> Result<(), String> {
        let dark_ok = schedule.dark.is_none_or(|(_, dt)| dt > 0.0);
        if !(schedule.dt > 0.0 && schedule.t_end >= 0.0 && dark_ok) {
            return Err(format!("vat: invalid macro step {} s or end time {} s", schedule.dt, schedule.t_end));
        }
        let tiny = schedule.tiny();
        for (i, s) in stops.iter().enumerate() {
            if *s <= self.time + tiny {
                let t = self.time;
                observe(t, Some(i), self)?;
            }
        }
        let marks = schedule.marks(self.time, stops);
        // The macro step is set by laser.c (√c / v / steps per spot): a tiny spot means
        // more steps than any budget allows, refused before the first.
        let planned = schedule.steps(self.time, stops);
        crate::budget::plan(planned, &format!("a macro step of {:e} s (laser.c, time.steps_per_spot)", schedule.dt))?;
        for &mark in &marks {
            if mark <= self.time + tiny {
                continue;
            }
            let n = ((mark - self.time) / schedule.step_at(self.time) * (1.0 - 1e-12)).ceil().max(1.0) as usize;
            let t0 = self.time;
            for k in 1..=n {
                let t1 = if k == n { mark } else { t0 + (mark - t0) * k as f64 / n as f64 };
                crate::budget::step(1)?;
                self.step(surface, t1)?;
                let stop = stops.iter().position(|s| (s - t1).abs() <= tiny);
                observe(t1, if k == n { stop } else { None }, self)?;
            }
        }
        Ok(())
    }
}

/// Everything that defines the process of a part.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ProcessParams {
    pub laser: Laser,
    pub kinetics: Kinetics,
    pub absorbance: Absorbance,
    pub light: LightSolver,
    pub integrator: Integrator,
    /// Macro steps per spot transit time √c/v.
    pub steps_per_spot: usize,
    pub cure: CureLaw,
}

impl ProcessParams {
    /// Thesis sect. 5.5 setup: w = 30 mm, c = 1e-6 m², constant A = 600 1/m, constant rates,
    /// implicit kinetics, exact light.
    pub fn thesis(speed: f64, i_max: f64) -> Result<Self, String> {
        Ok(Self {
            laser: Laser::new(i_max, speed, 1e-6, 0.03, 0.0)?,
            kinetics: Kinetics::thesis(),
            absorbance: Absorbance::constant(600.0),
            light: LightSolver::Exact,
            integrator: Integrator::Implicit(kinetics::ImplicitSettings::new(1e-5, f64::INFINITY)),
            steps_per_spot: 4,
            cure: CureLaw::thesis(),
        })
    }

    pub fn validate(&self) -> Result<(), String> {
        Laser::new(self.laser.i_max, self.laser.speed, self.laser.c, self.laser.width, self.laser.dark_time)?;
        self.kinetics.validate()?;
        self.absorbance.validate()?;
        self.integrator.validate()?;
        self.cure.validate()?;
        if self.steps_per_spot == 0 {
            return Err("process: steps per spot transit must be ≥ 1".into());
        }
        Ok(())
    }

    /// Macro step: the spot moves √c / steps_per_spot per step.
    pub fn macro_dt(&self) -> f64 {
        self.laser.transit_time() / self.steps_per_spot as f64
    }

    /// The scan at [`Self::macro_dt`], the dark time after it in [`DARK_STEPS`] steps
    /// (never finer than the scan's).
    pub fn schedule(&self) -> Schedule {
        let dt = self.macro_dt();
        Schedule {
            t_end: self.laser.end_time(),
            dt,
            breaks: vec![self.laser.curing_time()],
            dark: Some((self.laser.curing_time(), (self.laser.dark_time / DARK_STEPS).max(dt))),
        }
    }

    /// The macro steps of one exposure (scan and dark time), as [`Vat::run`] takes them.
    pub fn planned_steps(&self) -> f64 {
        self.schedule().steps(0.0, &[])
    }
}

/// The cured part at its quadrature points, `[e][q]` as in `ElementValues`.
#[derive(Clone, Debug)]
pub struct CureField {
    pub rho: Vec<f64>,
    /// Shear modulus G, Pa (the ersatz G_min where uncured).
    pub g: Vec<f64>,
    pub uncured: Vec<bool>,
    /// Volume fraction of uncured material.
    pub uncured_fraction: f64,
    pub stats: Stats,
    pub macro_steps: usize,
    pub light_recomputations: usize,
}

impl CureField {
    pub fn from_rho(rho: Vec<f64>, law: &CureLaw, jxw: &[f64]) -> Self {
        let s: Vec<_> = rho.iter().map(|r| law.stiffness(*r)).collect();
        let vol: f64 = jxw.iter().sum();
        let unc: f64 = s.iter().zip(jxw).filter(|(s, _)| s.uncured).map(|(_, w)| w).sum();
        Self {
            g: s.iter().map(|s| s.g).collect(),
            uncured: s.iter().map(|s| s.uncured).collect(),
            rho,
            uncured_fraction: if vol > 0.0 { unc / vol } else { 0.0 },
            stats: Stats::default(),
            macro_steps: 0,
            light_recomputations: 0,
        }
    }
}

/// Cures the part meshed by `mesh` (top edge irradiated, x ∈ [0, w] scanned) and returns
/// ρ, G and the uncured flag at every quadrature point. `Err` carries the reason when the
/// process cannot be simulated (bad parameters, an integrator that cannot resolve its step).
pub fn cure_part(mesh: &Mesh, values: &ElementValues, process: &ProcessParams) -> Result<CureField, String> {
    process.validate()?;
    let mut vat = Vat::new(mesh, values, process.kinetics, process.absorbance, process.light, process.integrator)?;
    vat.run(&process.laser, &process.schedule(), &[], &mut |_, _, _| Ok(()))?;
    let rho = (0..vat.len()).map(|q| vat.rho(q)).collect();
    let mut f = CureField::from_rho(rho, &process.cure, &values.jxw);
    f.stats = vat.stats;
    f.macro_steps = vat.macro_steps;
    f.light_recomputations = vat.light.recomputations();
    Ok(f)
}

/// One layer of a part cured layer by layer (the bottom layer first): its thickness, its
/// cells through the thickness, and the scan program that exposes it once it is deposited,
/// repeated `passes` times (each pass a full scan and its dark time).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layer {
    pub thickness: f64,
    pub cells: usize,
    pub laser: Laser,
    pub passes: usize,
}

/// The stack of `layers` (bottom first) as a structured mesh: x ∈ [0, w], y from −h (h the
/// thickness of `total`, the whole part) up to the top of the last of `layers`, each layer
/// on its own rows of cells. The stack of the first k layers is the first k layers' rows of
/// the whole part's mesh, node for node and quadrature point for quadrature point, so point
/// states carry over between exposures by index.
pub fn stack_mesh(width: f64, cells_x: usize, order: Order, layers: &[Layer], total: &[Layer]) -> Mesh {
    let h: f64 = total.iter().map(|l| l.thickness).sum();
    let widths: Vec<f64> = layers.iter().map(|l| l.thickness).collect();
    let cells: Vec<usize> = layers.iter().map(|l| l.cells).collect();
    Mesh::structured(&Axis::uniform(0.0, width, cells_x), &Axis::from_widths(-h, &widths, &cells), order, |_, iy| {
        iy as u32
    })
}

/// A part cured layer by layer: the whole part's mesh and values, the cured field, the
/// layer of every cell, and the energy Γ of all exposures.
pub struct LayeredCure {
    pub mesh: Mesh,
    pub values: ElementValues,
    pub field: CureField,
    /// ρ at every quadrature point of the whole part after each exposure (points of
    /// layers not yet deposited: 0).
    pub rho_after: Vec<Vec<f64>>,
    pub energy: f64,
}

/// Cures `layers` one after the other (docs/model.md §4.5): layer k is deposited as fresh
/// resin on top of layers 0..k and the stack is exposed by layer k's scan program on its
/// new top surface; the light reaches the layers below through the absorbance of all the
/// material above (cured and uncured, per the absorbance model), so lower layers keep
/// curing, and every point keeps its kinetics state from one exposure to the next. The
/// kinetics, absorbance, light solver, integrator, macro-step rule and cure law are
/// `process`'s; its laser is replaced by each layer's.
pub fn cure_layers(
    width: f64,
    cells_x: usize,
    order: Order,
    layers: &[Layer],
    process: &ProcessParams,
) -> Result<LayeredCure, String> {
    if layers.is_empty() {
        return Err("layers: at least one layer is needed".into());
    }
    let quadrature = Quadrature::for_order(order);
    let mut states: Vec<PointState> = Vec::new();
    let mut stats = Stats::default();
    let (mut macro_steps, mut recomputations, mut energy) = (0, 0, 0.0);
    let mut rho_after = Vec::with_capacity(layers.len());
    // The whole program against the budget before the first layer, rather than each
    // exposure against what the earlier ones left.
    let exposures: usize = layers.iter().map(|l| l.passes).sum();
    let planned: f64 =
        layers.iter().map(|l| l.passes as f64 * ProcessParams { laser: l.laser, ..*process }.planned_steps()).sum();
    crate::budget::plan(
        planned,
        &format!(
            "the {exposures} exposures of the {}-layer program (layers.count, layers.passes, laser.c, time.steps_per_spot)",
            layers.len()
        ),
    )?;
    let whole = stack_mesh(width, cells_x, order, layers, layers);
    let values = ElementValues::new(&whole, &quadrature)?;
    for (k, layer) in layers.iter().enumerate() {
        let pr = ProcessParams { laser: layer.laser, ..*process };
        pr.validate()?;
        let mesh = stack_mesh(width, cells_x, order, &layers[..=k], layers);
        let sub = ElementValues::new(&mesh, &quadrature)?;
        let mut vat = Vat::new(&mesh, &sub, pr.kinetics, pr.absorbance, pr.light, pr.integrator)?;
        states.resize(vat.len(), PointState::new(&pr.kinetics));
        for _ in 0..layer.passes {
            vat.restart_from(&states)?;
            vat.run(&pr.laser, &pr.schedule(), &[], &mut |_, _, _| Ok(()))
                .map_err(|e| format!("layer {}: {e}", k + 1))?;
            states.copy_from_slice(&vat.points);
            energy += pr.laser.energy();
        }
        stats.add(&vat.stats);
        macro_steps += vat.macro_steps;
        recomputations += vat.light.recomputations();
        let mut rho: Vec<f64> = states.iter().map(|p| pr.kinetics.rho(&p.y)).collect();
        rho.resize(values.jxw.len(), 0.0);
        rho_after.push(rho);
    }
    let rho = states.iter().map(|p| process.kinetics.rho(&p.y)).collect();
    let mut field = CureField::from_rho(rho, &process.cure, &values.jxw);
    field.stats = stats;
    field.macro_steps = macro_steps;
    field.light_recomputations = recomputations;
    Ok(LayeredCure { mesh: whole, values, field, rho_after, energy })
}

/// Depth (from the surface) at which ρ falls to `rho_gel` along a column of points given
/// by increasing `depths`, linearly interpolated; 0 when the first point is uncured, the
/// last depth when every point is cured.
pub fn gel_depth(depths: &[f64], rho: &[f64], rho_gel: f64) -> f64 {
    for j in 0..depths.len() {
        if rho[j] <= rho_gel {
            if j == 0 {
                return 0.0;
            }
            let s = (rho[j - 1] - rho_gel) / (rho[j - 1] - rho[j]);
            return depths[j - 1] + s * (depths[j] - depths[j - 1]);
        }
    }
    depths.last().copied().unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::element::Quadrature;
    use crate::fe::mesh::{Axis, Order};
    use crate::process::kinetics::ImplicitSettings;
    use crate::process::laser::Uniform;

    /// Photobleaching with A = A_I C_I only (Wegscheider): with ζ = A_I C_I0 d and
    /// τ = k_pr I0 t, C_I/C_I0 = e^ζ/(e^ζ + e^τ − 1) and I/I0 = e^τ/(e^τ + e^ζ − 1).
    #[test]
    fn photobleaching_column_matches_wegscheider() {
        let depth = 0.01;
        let mesh =
            Mesh::structured(&Axis::uniform(0.0, 1e-4, 1), &Axis::uniform(-depth, 0.0, 100), Order::Linear, |_, _| 0);
        let ev = ElementValues::new(&mesh, &Quadrature::for_order(Order::Linear)).unwrap();
        let kin = Kinetics::thesis();
        let absorbance = Absorbance { a_i: 30.0, a_pol: 0.0, a_mon: 0.0 };
        let integ = Integrator::Implicit(ImplicitSettings::new(1e-6, f64::INFINITY));
        let mut vat = Vat::new(&mesh, &ev, kin, absorbance, LightSolver::Exact, integ).unwrap();
        let i0 = 150.0;
        let surface = Uniform { i0, until: f64::INFINITY };
        let rate = kin.k_pr * i0;
        let stops = [1.0 / rate, 3.0 / rate];
        let sched = Schedule { t_end: stops[1], dt: 0.25, breaks: vec![], dark: None };
        let mut worst = (0.0f64, 0.0f64);
        let mut seen = 0;
        let mut intensity = vec![0.0; vat.len()];
        vat.run(&surface, &sched, &stops, &mut |t, stop, vat| {
            if stop.is_some() {
                seen += 1;
                vat.light.intensity_qp(&surface, t, &mut intensity)?;
                let tau = rate * t;
                for (q, p) in ev.xq.iter().enumerate() {
                    let zeta = 30.0 * kin.c_i0 * (-p[1]);
                    let ci = zeta.exp() / (zeta.exp() + tau.exp() - 1.0);
                    let ii = tau.exp() / (tau.exp() + zeta.exp() - 1.0);
                    worst.0 = worst.0.max((vat.points[q].y[0] / kin.c_i0 - ci).abs() / ci);
                    worst.1 = worst.1.max((intensity[q] / i0 - ii).abs() / ii);
                }
            }
            Ok(())
        })
        .unwrap();
        assert_eq!(seen, 2);
        // Measured: 5.7e-4 here; 1.9e-4 with 200 cells, 3.7e-5 with 400 cells and Δt/4, while
        // halving Δt alone changes it by < 10 %: the spatial error (trapezoid optical depth,
        // end-row lumping) dominates the Heun coupling error.
        println!("Wegscheider: max relative error C_I {:.2e}, I {:.2e}", worst.0, worst.1);
        assert!(worst.0 < 1e-3 && worst.1 < 1e-3, "max relative error C_I {:.2e}, I {:.2e}", worst.0, worst.1);
        // Variable absorbance: the light is rebuilt twice per macro step.
        assert!(vat.light.recomputations() > vat.macro_steps);
    }

    #[test]
    fn gel_depth_interpolates() {
        let d = [0.0, 1.0, 2.0, 3.0];
        assert_eq!(gel_depth(&d, &[0.9, 0.5, 0.05, 0.0], 0.1), 1.0 + 0.4 / 0.45);
        assert_eq!(gel_depth(&d, &[0.05, 0.0, 0.0, 0.0], 0.1), 0.0);
        assert_eq!(gel_depth(&d, &[0.9, 0.8, 0.7, 0.6], 0.1), 3.0);
    }

    #[test]
    fn constant_absorbance_light_built_once_and_matches_point_kinetics() {
        let p = ProcessParams::thesis(1e-3, 150.0).unwrap();
        let mesh =
            Mesh::structured(&Axis::uniform(0.0, 0.03, 6), &Axis::uniform(-0.01, 0.0, 4), Order::Linear, |_, _| 0);
        let ev = ElementValues::new(&mesh, &Quadrature::for_order(Order::Linear)).unwrap();
        let f = cure_part(&mesh, &ev, &p).unwrap();
        assert_eq!(f.light_recomputations, 1);
        // Each point equals a point-kinetics run under its own exact light history.
        for q in [0, 37, 95] {
            let [x, y] = ev.xq[q];
            let att = (600.0 * y).exp();
            let tight = Integrator::Implicit(ImplicitSettings::new(1e-9, p.macro_dt()));
            let mut st = Stats::default();
            let t = [p.laser.curing_time()];
            let yq = kinetics::integrate_point(&p.kinetics, |t| p.laser.intensity(x, t) * att, &t, &tight, &mut st)
                .unwrap()[0];
            let r = p.kinetics.rho(&yq);
            assert!((f.rho[q] - r).abs() < 1e-4 * r.max(1e-3), "q {q}: {} vs {r}", f.rho[q]);
        }
    }
}
