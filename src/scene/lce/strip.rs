//! Homogeneous LCE strips (docs/model.md §5, thesis 4.5.1.1 and 4.5.1.3). The state is uniform,
//! so the scene solves one material point instead of a mesh; `tests/` checks the FE
//! strip agrees.

use crate::fe::stepping::{SolveReport, Status};
use crate::material::lce::{Director, Effectiveness, Lce, OrderLaw};
use crate::material::point;
use crate::params::{Params, Spec, Unit};
use crate::scene::{Curve, PlotSpec, Quantity, Scene, SceneOutput};
use std::collections::BTreeMap;

const Q0_MAX: f64 = 0.999;

/// The strips' section of `[material]`: the order law and the in-plane director.
struct StripMaterial {
    order: OrderLaw,
    director: Director,
}

impl StripMaterial {
    fn specs(q0: f64, t_ni: f64, c: f64, director: &str) -> Vec<Spec> {
        vec![
            Spec::real("material.q0", Unit::None, q0, 0.0, Q0_MAX, "initial order parameter Q0"),
            Spec::real("material.t_ni", Unit::Temperature, t_ni, -100.0, 400.0, "nematic–isotropic transition T_NI"),
            Spec::positive("material.c", Unit::TemperatureDifference, c, 1e3, "transition width c"),
            Spec::choice("material.director", &["x", "y"], director, "in-plane director of the strip"),
        ]
    }

    fn from_params(p: &Params) -> Self {
        let order = OrderLaw { q0: p.real("material.q0"), t_ni: p.real("material.t_ni"), c: p.real("material.c") };
        let director = if p.text("material.director") == "y" {
            Director::InPlane(std::f64::consts::FRAC_PI_2)
        } else {
            Director::InPlane(0.0)
        };
        Self { order, director }
    }
}

fn temperature_specs(t_start: f64, t_end: f64) -> Vec<Spec> {
    vec![
        Spec::real(
            "heating.t_start",
            Unit::Temperature,
            t_start,
            -100.0,
            400.0,
            "start (reference, stress-free) temperature",
        ),
        Spec::real("heating.t_end", Unit::Temperature, t_end, -100.0, 400.0, "final temperature"),
        Spec::positive("output.step", Unit::TemperatureDifference, 1.0, 100.0, "temperature spacing of the curves"),
    ]
}

/// λ along and across the director of a free strip at each temperature of the sweep.
fn sweep(m: &Lce, t_start: f64, t_end: f64, step: f64) -> Result<Curve, String> {
    let mut c = Curve::new("strip", &["T", "Q_eff", "lambda_par", "lambda_perp", "lambda_x", "lambda_y"]);
    let n = ((t_end - t_start).abs() / step).ceil().max(1.0);
    crate::budget::plan(n + 1.0, &format!("output.step = {step:e} K"))?;
    crate::budget::step(n as u64 + 1)?;
    let n = n as usize;
    let mut guess = [1.0, 1.0];
    let along = match m.director {
        Director::InPlane(th) if th.sin().abs() > 0.5 => 1,
        _ => 0,
    };
    for i in 0..=n {
        let t = t_start + (t_end - t_start) * i as f64 / n as f64;
        let l = point::free_stretches(&m.law(t_start, t), guess)?;
        guess = l;
        c.rows.push(vec![t, m.q_eff(t_start, t), l[along], l[1 - along], l[0], l[1]]);
    }
    Ok(c)
}

fn material_point_output(
    curves: Vec<Curve>,
    scalars: BTreeMap<String, f64>,
    plots: Vec<PlotSpec>,
    n: usize,
) -> SceneOutput {
    let mut report = SolveReport::new(0.0);
    report.steps = n;
    SceneOutput { arrays: Vec::new(), scalars, curves, mesh: None, snapshots: Vec::new(), report, plots }
}

fn failed(reason: String) -> SceneOutput {
    SceneOutput::failed(SolveReport {
        status: Status::Failed(crate::fe::stepping::ReasonClass::Other, reason),
        ..SolveReport::new(0.0)
    })
}

fn strip_plot() -> PlotSpec {
    PlotSpec {
        file: "stretch_vs_T.png".into(),
        title: "Free LCE strip: stretches and effective order while cooling".into(),
        curve: "strip".into(),
        x: "T".into(),
        y: vec!["lambda_par".into(), "lambda_perp".into(), "Q_eff".into()],
        shape: false,
        x_axis: Quantity::new("temperature T", "°C"),
        y_axis: Quantity::ratio("stretch λ, order Q_eff"),
        legend: vec![
            "stretch along the director λ∥".into(),
            "stretch across the director λ⊥".into(),
            "effective order Q_eff".into(),
        ],
    }
}

pub struct LceStrip;

impl Scene for LceStrip {
    fn name(&self) -> &'static str {
        "lce_strip"
    }
    fn about(&self) -> &'static str {
        "homogeneous LCE strip cooled through the transition (material point): Q(T), λ∥(T), λ⊥(T)"
    }
    fn specs(&self) -> Vec<Spec> {
        let mut s = StripMaterial::specs(0.46, 86.0, 10.0, "y");
        s.extend(temperature_specs(120.0, 25.0));
        s
    }
    fn outputs(&self) -> crate::scene::OutputDecl {
        crate::scene::OutputDecl {
            scalars: vec!["lambda_par_end", "lambda_perp_end", "q_eff_end"],
            curves: vec![("strip", vec!["T", "Q_eff", "lambda_par", "lambda_perp", "lambda_x", "lambda_y"])],
        }
    }
    // A closed-form material point: no discretisation knob, so every preset is the same.
    fn headline(&self) -> crate::scene::Headline {
        crate::scene::Headline::Scalar("lambda_par_end")
    }
    fn run(&self, p: &Params) -> Result<SceneOutput, String> {
        let StripMaterial { order, director } = StripMaterial::from_params(p);
        let m = Lce { order, g: 1.0, effectiveness: None, director };
        let (t0, t1) = (p.real("heating.t_start"), p.real("heating.t_end"));
        let c = match sweep(&m, t0, t1, p.real("output.step")) {
            Ok(c) => c,
            Err(e) => return Ok(failed(e)),
        };
        let last = c.rows.last().cloned().unwrap_or_default();
        let mut scalars = BTreeMap::new();
        scalars.insert("lambda_par_end".into(), last[2]);
        scalars.insert("lambda_perp_end".into(), last[3]);
        scalars.insert("q_eff_end".into(), last[1]);
        let n = c.rows.len();
        Ok(material_point_output(vec![c], scalars, vec![strip_plot()], n))
    }
}

pub struct LceStripCrosslink;

impl Scene for LceStripCrosslink {
    fn name(&self) -> &'static str {
        "lce_strip_crosslink"
    }
    fn about(&self) -> &'static str {
        "homogeneous LCE strip heated well above T_NI: contraction vs cross-link density through φ(G) (material point)"
    }
    fn specs(&self) -> Vec<Spec> {
        let mut s = StripMaterial::specs(0.5, 65.0, 8.0, "x");
        s.push(Spec::positive("material.g", Unit::Pressure, 8.5e6 / 3.0, 1e12, "shear modulus G of the strip (E/3)"));
        s.extend(Effectiveness::specs(1e6, 5e6, 0.65));
        s.extend(temperature_specs(25.0, 150.0));
        s
    }
    fn outputs(&self) -> crate::scene::OutputDecl {
        crate::scene::OutputDecl {
            scalars: vec!["phi", "lambda_par_end", "contraction_end"],
            curves: vec![
                ("strip", vec!["T", "Q_eff", "lambda_par", "lambda_perp", "lambda_x", "lambda_y"]),
                ("contraction_vs_g", vec!["G", "phi", "lambda_par_end", "contraction"]),
            ],
        }
    }
    fn headline(&self) -> crate::scene::Headline {
        crate::scene::Headline::Scalar("contraction_end")
    }
    fn run(&self, p: &Params) -> Result<SceneOutput, String> {
        let eff = Effectiveness::from_params(p)?;
        let sm = StripMaterial::from_params(p);
        let m = Lce { order: sm.order, g: p.real("material.g"), effectiveness: Some(eff), director: sm.director };
        let (t0, t1) = (p.real("heating.t_start"), p.real("heating.t_end"));
        let c = match sweep(&m, t0, t1, p.real("output.step")) {
            Ok(c) => c,
            Err(e) => return Ok(failed(e)),
        };
        // λ∥ at t_end over a log sweep of G spanning both regimes of φ.
        let mut vs_g = Curve::new("contraction_vs_g", &["G", "phi", "lambda_par_end", "contraction"]);
        let (g_lo, g_hi) = (0.02 * eff.g_opt, 1.2 * eff.g_t);
        for i in 0..=120 {
            let g = g_lo * (g_hi / g_lo).powf(i as f64 / 120.0);
            let mg = Lce { g, ..m };
            match point::free_stretches(&mg.law(t0, t1), [1.0, 1.0]) {
                Ok(l) => {
                    let lp = if p.text("material.director") == "y" { l[1] } else { l[0] };
                    vs_g.rows.push(vec![g, eff.phi(g), lp, 1.0 - lp]);
                }
                Err(e) => return Ok(failed(e)),
            }
        }
        let last = c.rows.last().cloned().unwrap_or_default();
        let mut scalars = BTreeMap::new();
        scalars.insert("phi".into(), m.phi());
        scalars.insert("lambda_par_end".into(), last[2]);
        scalars.insert("contraction_end".into(), 1.0 - last[2]);
        let n = c.rows.len();
        let plots = vec![
            strip_plot(),
            PlotSpec {
                file: "contraction_vs_G.png".into(),
                title: "Contraction at the final temperature against shear modulus G".into(),
                curve: "contraction_vs_g".into(),
                x: "G".into(),
                y: vec!["contraction".into(), "phi".into()],
                shape: false,
                x_axis: Quantity::scaled("shear modulus G", "MPa", 1e-6),
                y_axis: Quantity::ratio("contraction 1 − λ∥, effectiveness φ"),
                legend: vec!["contraction 1 − λ∥".into(), "effectiveness φ(G)".into()],
            },
        ];
        Ok(material_point_output(vec![c, vs_g], scalars, plots, n))
    }
}

/// φ(G)'s section of `[material]`: declared (the defaults differ per scene), and read.
impl Effectiveness {
    pub fn specs(g_opt: f64, g_t: f64, alpha_2: f64) -> Vec<Spec> {
        vec![
            Spec::positive("material.g_opt", Unit::Pressure, g_opt, 1e12, "optimal shear modulus Ḡ"),
            Spec::positive("material.g_t", Unit::Pressure, g_t, 1e12, "modulus G_t above which there is no actuation"),
            Spec::positive("material.alpha_1", Unit::None, 1.0, 100.0, "exponent α_I of φ below Ḡ").assumed(),
            Spec::positive("material.alpha_2", Unit::None, alpha_2, 100.0, "exponent α_II of φ above Ḡ"),
        ]
    }

    /// Reads φ(G)'s parameters, checking Ḡ < G_t.
    pub fn from_params(p: &Params) -> Result<Effectiveness, String> {
        let e = Effectiveness {
            g_opt: p.real("material.g_opt"),
            g_t: p.real("material.g_t"),
            alpha_1: p.real("material.alpha_1"),
            alpha_2: p.real("material.alpha_2"),
        };
        if e.g_t <= e.g_opt {
            return Err(format!(
                "key `material.g_t`: value {} Pa must exceed material.g_opt = {} Pa; allowed ({} Pa, inf)",
                e.g_t, e.g_opt, e.g_opt
            ));
        }
        Ok(e)
    }
}
