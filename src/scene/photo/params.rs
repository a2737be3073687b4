//! Parameter sections shared by the photopolymerization scenes, each declared with its
//! units and ranges and read into the process model: resin and kinetics (`[resin]`,
//! `[kinetics]`: [`Kinetics::specs`]), the integrator ([`Integrator::specs`]), every
//! section of the process (laser, light, absorbance, time, cure: [`ProcessParams::specs`] /
//! [`ProcessParams::from_params`], [`ProcessParams::mechanics_specs`]), and the fidelity
//! presets of the cure and of the cured-part mechanics.

use crate::params::{Params, Spec, Unit, Value};
use crate::process::cure::CureLaw;
use crate::process::kinetics::Absorbance;
use crate::process::kinetics::{DiffusionRates, ImplicitSettings, Integrator, Kinetics, Rates};
use crate::process::laser::Laser;
use crate::process::light::LightSolver;
use crate::process::vat::ProcessParams;
use crate::scene::{Fidelity, Preset};

const BIG: f64 = 1e12;

/// `[resin]` and `[kinetics]`: declared, and read into the kinetics model.
impl Kinetics {
    /// Resin composition and rate constants: `[resin]` and `[kinetics]` (without the oxygen
    /// switch, which differs per scene). Defaults: the given rate law and k_pr.
    pub fn specs(rates: &str, k_pr: f64) -> Vec<Spec> {
        let pg = DiffusionRates::pegda250();
        vec![
            Spec::real(
                "resin.c_i0",
                Unit::Concentration,
                20.0,
                0.0,
                1e6,
                "initial photo-initiator concentration C_I0, mol/m3",
            ),
            Spec::positive(
                "resin.c_m0",
                Unit::Concentration,
                3000.0,
                1e6,
                "initial monomer concentration C_M0, mol/m3",
            ),
            Spec::real("resin.c_o0", Unit::Concentration, 1.0, 0.0, 1e6, "initial oxygen concentration C_O0, mol/m3")
                .assumed(),
            Spec::real("resin.k_pr", Unit::DoseConstant, k_pr, 0.0, 1e3, "photo-decomposition constant k_pr, m2/J"),
            Spec::choice(
                "kinetics.rates",
                &["constant", "diffusion"],
                rates,
                "propagation/termination: constant k_p, k_t or diffusion-controlled (PEGDA-250 law)",
            ),
            Spec::real("kinetics.k_p", Unit::RateConstant, 0.21, 0.0, BIG, "constant propagation rate k_p, m3/(mol s)"),
            Spec::real("kinetics.k_t", Unit::RateConstant, 0.21, 0.0, BIG, "constant termination rate k_t, m3/(mol s)"),
            Spec::positive("kinetics.k_p0", Unit::RateConstant, pg.k_p0, BIG, "diffusion law: k_p0, m3/(mol s)"),
            Spec::positive("kinetics.k_pd0", Unit::RateConstant, pg.k_pd0, BIG, "diffusion law: k_pD0, m3/(mol s)"),
            Spec::positive("kinetics.k_tsd", Unit::RateConstant, pg.k_tsd, BIG, "diffusion law: k_tSD, m3/(mol s)"),
            Spec::positive("kinetics.k_ttd0", Unit::RateConstant, pg.k_ttd0, BIG, "diffusion law: k_tTD0, m3/(mol s)"),
            Spec::real("kinetics.d", Unit::None, pg.d, 0.0, 200.0, "diffusion law: exponent d"),
            Spec::real(
                "kinetics.c_rd",
                Unit::None,
                pg.c_rd,
                0.0,
                1e3,
                "diffusion law: reaction-diffusion constant C_RD",
            ),
            Spec::real("kinetics.k_o", Unit::RateConstant, 3.5e3, 0.0, BIG, "oxygen inhibition rate k_O, m3/(mol s)")
                .assumed(),
        ]
    }

    pub fn from_params(p: &Params, oxygen: bool) -> Result<Kinetics, String> {
        let rates = if p.text("kinetics.rates") == "diffusion" {
            Rates::Diffusion(DiffusionRates {
                k_p0: p.real("kinetics.k_p0"),
                k_pd0: p.real("kinetics.k_pd0"),
                k_tsd: p.real("kinetics.k_tsd"),
                k_ttd0: p.real("kinetics.k_ttd0"),
                d: p.real("kinetics.d"),
                c_rd: p.real("kinetics.c_rd"),
            })
        } else {
            Rates::Constant { k_p: p.real("kinetics.k_p"), k_t: p.real("kinetics.k_t") }
        };
        let k = Kinetics {
            c_i0: p.real("resin.c_i0"),
            c_m0: p.real("resin.c_m0"),
            c_o0: p.real("resin.c_o0"),
            m: 2.0,
            k_pr: p.real("resin.k_pr"),
            rates,
            k_o: if oxygen { Some(p.real("kinetics.k_o")) } else { None },
        };
        k.validate()?;
        Ok(k)
    }
}

/// The integrator keys of `[kinetics]`: declared, and read.
impl Integrator {
    /// `[kinetics]` integrator choice and settings.
    pub fn specs(tolerance: f64, dt_explicit: f64) -> Vec<Spec> {
        vec![
            Spec::choice(
                "kinetics.integrator",
                &["rosenbrock", "implicit", "explicit"],
                "rosenbrock",
                "implicit (backward Euler, step doubling, error control), rosenbrock (ROS3P, third order, error control) or the thesis' explicit Euler",
            ),
            Spec::positive(
                "kinetics.tolerance",
                Unit::None,
                tolerance,
                1.0,
                "implicit, rosenbrock: local error tolerance (ρ per step)",
            ),
            Spec::positive("kinetics.dt_explicit", Unit::Time, dt_explicit, 1e4, "explicit: time step Δt"),
        ]
    }

    pub fn from_params(p: &Params) -> Integrator {
        let settings = ImplicitSettings::new(p.real("kinetics.tolerance"), f64::INFINITY);
        match p.text("kinetics.integrator") {
            "explicit" => Integrator::Explicit { dt: p.real("kinetics.dt_explicit") },
            "rosenbrock" => Integrator::Rosenbrock(settings),
            _ => Integrator::Implicit(settings),
        }
    }
}

/// Every section of the process (laser, light, absorbance, resin, kinetics, time, cure):
/// declared, and read into the process model.
impl ProcessParams {
    /// Laser, light, absorbance, resin, kinetics, time resolution and cure-law parameters.
    pub fn specs() -> Vec<Spec> {
        let mut s = vec![
            Spec::positive("laser.speed", Unit::Speed, 1e-3, 1.0, "scan speed v, m/s (thesis: 1e-4 or 1e-3)"),
            Spec::positive("laser.intensity", Unit::Intensity, 150.0, 1e6, "peak surface intensity I_m, W/m2"),
            Spec::positive("laser.c", Unit::Area, 1e-6, 1e-2, "Gaussian spot parameter c, m2 (Ī = I_m/e at √c)"),
            Spec::real("laser.dark_time", Unit::Time, 0.0, 0.0, 1e5, "time without light after the scan"),
            Spec::choice("light.solver", &["exact", "fe"], "exact", "exact ray integral or the stabilised FE form"),
            Spec::real("light.q", Unit::None, 0.1, 0.0, 100.0, "FE artificial diffusion coefficient Q (Q h_e)")
                .assumed(),
            Spec::choice(
                "absorbance.case",
                &["constant", "variable"],
                "constant",
                "A = absorbance.a, or A = A_I C_I + A_pol ρ + A_mon (1 − ρ)",
            ),
            Spec::real("absorbance.a", Unit::Absorbance, 600.0, 0.0, 1e7, "constant absorbance A, 1/m"),
            Spec::real(
                "absorbance.a_i",
                Unit::MolarAbsorbance,
                30.0,
                0.0,
                1e6,
                "variable: initiator molar absorbance A_I, m2/mol",
            ),
            Spec::real("absorbance.a_pol", Unit::Absorbance, 2400.0, 0.0, 1e7, "variable: cured absorbance A_pol, 1/m"),
            Spec::real("absorbance.a_mon", Unit::Absorbance, 0.0, 0.0, 1e7, "variable: monomer absorbance A_mon, 1/m"),
            Spec::flag("kinetics.oxygen", false, "oxygen inhibition (Eq. 5.35)"),
        ];
        s.extend(Kinetics::specs("constant", 8e-4));
        s.extend(Integrator::specs(1e-3, 0.02));
        s.extend([
            Spec::integer(
                "time.steps_per_spot",
                4,
                1,
                10_000,
                "macro steps while the spot moves by √c (light updates)",
            ),
            Spec::positive("cure.g_bar", Unit::Pressure, 267e6, 1e12, "modulus of the fully cured polymer Ḡ"),
            Spec::real("cure.gamma", Unit::None, 3.0, 0.0, 100.0, "stiffening exponent γ"),
            Spec::positive("cure.rho_gel", Unit::None, 0.1, 1.0, "gel point ρ_gel").assumed(),
            Spec::positive("cure.g_min_ratio", Unit::None, 1e-6, 1.0, "ersatz modulus of uncured material, G_min/Ḡ"),
            Spec::real("cure.temperature", Unit::Temperature, 25.0, -273.0, 1000.0, "temperature for c_a = G/(k_B T)")
                .assumed(),
        ]);
        s
    }

    /// Reads the process of a part whose scanned length is `width` (m).
    pub fn from_params(p: &Params, width: f64) -> Result<ProcessParams, String> {
        let laser = Laser::new(
            p.real("laser.intensity"),
            p.real("laser.speed"),
            p.real("laser.c"),
            width,
            p.real("laser.dark_time"),
        )?;
        let absorbance = if p.text("absorbance.case") == "variable" {
            Absorbance {
                a_i: p.real("absorbance.a_i"),
                a_pol: p.real("absorbance.a_pol"),
                a_mon: p.real("absorbance.a_mon"),
            }
        } else {
            Absorbance::constant(p.real("absorbance.a"))
        };
        let light =
            if p.text("light.solver") == "fe" { LightSolver::Fe { q: p.real("light.q") } } else { LightSolver::Exact };
        let process = ProcessParams {
            laser,
            kinetics: Kinetics::from_params(p, p.flag("kinetics.oxygen"))?,
            absorbance,
            light,
            integrator: Integrator::from_params(p),
            steps_per_spot: p.integer("time.steps_per_spot").max(1) as usize,
            cure: CureLaw {
                g_bar: p.real("cure.g_bar"),
                gamma: p.real("cure.gamma"),
                rho_gel: p.real("cure.rho_gel"),
                g_min_ratio: p.real("cure.g_min_ratio"),
                temperature: p.real("cure.temperature") + 273.15,
            },
        };
        process.validate()?;
        Ok(process)
    }

    /// The process parameters of `photo_cure`, with the ersatz modulus the mechanics needs.
    ///
    /// `photo_cure` keeps G_min = 1e-6 Ḡ (docs/model.md §4.3). Loaded, cells that soft fold
    /// over (their energy is invisible to the Newton line search's energy slope next to
    /// 267 MPa material) and the solve stalls at a few newtons for the thesis' A4 part. At 1e-4 Ḡ every thesis setup converges, and δ moves by
    /// at most 0.7 % between 1e-5 and 1e-4 where both converge (at most 0.8 % more at 1e-3):
    /// the ersatz still carries nothing that shows.
    pub fn mechanics_specs() -> Vec<Spec> {
        let mut s = ProcessParams::specs();
        s.push(Spec::choice(
            "cure.uncured",
            &["removed", "ersatz"],
            "removed",
            "material below the gel point: removed from the loaded body (a liquid, docs/model.md §4.3), or kept with the ersatz modulus cure.g_min_ratio Ḡ",
        ));
        for sp in s.iter_mut() {
            if sp.key == "cure.g_min_ratio" {
                sp.default = Value::Real(1e-4);
                sp.doc = "ersatz modulus of uncured material G_min/Ḡ (1e-4 for the mechanics, 1e-6 for the cure map: docs/model.md §4.3)";
                sp.assumed = true;
            }
        }
        s
    }
}

/// Presets of the cure: mesh (draft, reference), light updates per spot and the kinetics
/// tolerance. Standard is the spec defaults.
pub fn cure_preset(level: Fidelity, cells: [(i64, i64); 2]) -> Preset {
    let (c, steps, tol) = match level {
        Fidelity::Standard => return Vec::new(),
        Fidelity::Draft => (cells[0], 2, 1e-2),
        Fidelity::Reference => (cells[1], 12, 1e-5),
    };
    vec![
        ("mesh.cells_x", c.0.into()),
        ("mesh.cells_y", c.1.into()),
        ("time.steps_per_spot", steps.into()),
        ("kinetics.tolerance", tol.into()),
    ]
}

/// Cure presets plus the load stepping of the mechanics.
pub fn mech_preset(level: Fidelity, cells: [(i64, i64); 2]) -> Preset {
    let mut k = cure_preset(level, cells);
    match level {
        Fidelity::Draft => k.push(("solver.max_step", 0.5.into())),
        Fidelity::Reference => k.push(("solver.max_step", 0.1.into())),
        Fidelity::Standard => {}
    }
    k
}
