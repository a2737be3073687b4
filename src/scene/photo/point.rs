//! PEGDA point cure (thesis sect. 5.4.1, docs/model.md §5): a static laser on one point of the
//! resin surface, ρ(t) for several intensities with and without oxygen inhibition.
//!
//! The point sits on the surface, so it sees the surface intensity itself and no light
//! solve is needed. Its resin, kinetics and integrator keys are the ones every
//! photopolymerization scene declares (`photo::params`; intensities, concentrations and
//! rate constants carry their units in configs, e.g. `"20 mol/m3"`, `"0.21 m3/(mol s)"`),
//! with the diffusion-controlled PEGDA-250 law as the default here. [`report_from`] is the
//! solve report of a cure, shared with the cure map.

use crate::fe::stepping::{ReasonClass, SolveReport, Status};
use crate::params::{Kind, Params, Spec, Unit, Value};
use crate::process::kinetics::{self, ImplicitSettings, Integrator, Kinetics, Stats, integrate_point};

use crate::scene::{Curve, PlotSpec, Quantity, Scene, SceneOutput};
use std::collections::BTreeMap;

/// SolveReport summing the kinetics work counters.
pub fn report_from(stats: &Stats, reached: f64, status: Status) -> SolveReport {
    let mut r = SolveReport::new(0.0);
    r.status = status;
    r.steps = stats.steps;
    r.cutbacks = stats.rejected;
    r.newton_iterations = stats.newton_iterations;
    r.reached = reached;
    r
}

fn label(i: f64) -> String {
    format!("rho_I{i}")
}

pub struct PhotoPoint;

impl Scene for PhotoPoint {
    fn name(&self) -> &'static str {
        "photo_point"
    }
    fn about(&self) -> &'static str {
        "PEGDA-250 point cure under a static laser: degree of cure ρ(t) for several intensities, with and without oxygen"
    }
    fn specs(&self) -> Vec<Spec> {
        let mut s = vec![
            Spec {
                key: "exposure.intensities",
                kind: Kind::RealList { unit: Unit::Intensity, min: 0.0, max: 1e6, open: true },
                default: Value::RealList(vec![20.0, 50.0, 100.0]),
                doc: "surface light intensities I0, W/m2 (one ρ(t) curve each)",
                assumed: true,
            },
            Spec::positive("exposure.time", Unit::Time, 30.0, 1e5, "exposure time").assumed(),
            Spec::real("exposure.dark_time", Unit::Time, 0.0, 0.0, 1e5, "time without light after the exposure"),
            Spec::choice(
                "kinetics.oxygen",
                &["both", "on", "off"],
                "both",
                "oxygen inhibition (Eq. 5.35): curves with it, without it, or both",
            ),
        ];
        s.extend(Kinetics::specs("diffusion", 8.999e-4));
        s.extend(Integrator::specs(1e-4, 1e-4));
        s.push(Spec::integer("output.samples", 301, 2, 100_000, "output times of the ρ(t) curve"));
        s
    }
    fn preset(&self, level: crate::scene::Fidelity) -> crate::scene::Preset {
        match level {
            crate::scene::Fidelity::Draft => vec![("kinetics.tolerance", 1e-2.into())],
            crate::scene::Fidelity::Standard => Vec::new(),
            crate::scene::Fidelity::Reference => vec![("kinetics.tolerance", 1e-8.into())],
        }
    }
    fn headline(&self) -> crate::scene::Headline {
        crate::scene::Headline::Curve("cure")
    }
    fn run(&self, p: &Params) -> Result<SceneOutput, String> {
        let intensities = p.list("exposure.intensities").to_vec();
        if intensities.is_empty() {
            return Err("key `exposure.intensities`: the list is empty; allowed list of (0, 1000000)".into());
        }
        let oxygen: &[bool] = match p.text("kinetics.oxygen") {
            "on" => &[true],
            "off" => &[false],
            _ => &[false, true],
        };
        // Validate both variants before any solve.
        for &o in oxygen {
            Kinetics::from_params(p, o)?;
        }
        let integrator = Integrator::from_params(p);
        integrator.validate()?;
        let (t_exp, t_dark) = (p.real("exposure.time"), p.real("exposure.dark_time"));
        let t_end = t_exp + t_dark;
        let n = p.integer("output.samples").max(2) as usize;
        let times: Vec<f64> = (0..n).map(|k| t_end * k as f64 / (n - 1) as f64).collect();
        // The light switches off at t_exp: the error-controlled integrators (implicit,
        // Rosenbrock) must not step over it.
        let integrator = match integrator {
            Integrator::Implicit(s) => Integrator::Implicit(ImplicitSettings { h_max: t_exp.min(t_end), ..s }),
            Integrator::Rosenbrock(s) => Integrator::Rosenbrock(ImplicitSettings { h_max: t_exp.min(t_end), ..s }),
            e => e,
        };
        let mut columns = vec!["t".to_string()];
        let mut legend = Vec::new();
        let mut data: Vec<Vec<f64>> = Vec::new();
        let mut stats = Stats::default();
        let mut scalars = BTreeMap::new();
        for &i0 in &intensities {
            for &o in oxygen {
                let kin = Kinetics::from_params(p, o)?;
                let light = |t: f64| if t <= t_exp { i0 } else { 0.0 };
                let mut grid = times.clone();
                // Land exactly on the switch-off.
                let k_off = grid.partition_point(|t| *t < t_exp);
                if t_dark > 0.0 && grid.get(k_off).is_none_or(|t| *t != t_exp) {
                    grid.insert(k_off, t_exp);
                }
                let ys = match integrate_point(&kin, light, &grid, &integrator, &mut stats) {
                    Ok(ys) => ys,
                    Err(e) => {
                        let reason = format!("I0 = {i0} W/m2, oxygen {}: {e}", if o { "on" } else { "off" });
                        return Ok(SceneOutput::failed(report_from(
                            &stats,
                            0.0,
                            Status::Failed(ReasonClass::CureUnresolved, reason),
                        )));
                    }
                };
                let rho: Vec<f64> = grid
                    .iter()
                    .zip(&ys)
                    .filter(|(t, _)| times.binary_search_by(|x| x.total_cmp(t)).is_ok())
                    .map(|(_, y)| kin.rho(y))
                    .collect();
                let name = if o { format!("{}_O2", label(i0)) } else { label(i0) };
                scalars.insert(format!("{name}_end"), rho.last().copied().unwrap_or(f64::NAN));
                columns.push(name);
                legend.push(format!("I_0 = {i0} W/m², oxygen {}", if o { "on" } else { "off" }));
                data.push(rho);
            }
        }
        let mut curve = Curve { name: "cure".into(), columns: columns.clone(), rows: Vec::new() };
        for (k, t) in times.iter().enumerate() {
            let mut row = vec![*t];
            row.extend(data.iter().map(|c| c.get(k).copied().unwrap_or(f64::NAN)));
            curve.rows.push(row);
        }
        let plots = vec![PlotSpec {
            file: "rho_vs_t.png".into(),
            title: "PEGDA point cure: degree of cure over time".into(),
            curve: "cure".into(),
            x: "t".into(),
            y: columns[1..].to_vec(),
            shape: false,
            x_axis: Quantity::new("time t", "s"),
            y_axis: Quantity::ratio("degree of cure ρ"),
            legend,
        }];
        Ok(SceneOutput {
            arrays: Vec::new(),
            scalars,
            curves: vec![curve],
            mesh: None,
            snapshots: Vec::new(),
            report: report_from(&stats, t_end, Status::Ok),
            plots,
        })
    }
}

/// ρ(t) under a constant intensity, for callers that need a point reference.
pub fn point_cure(kin: &Kinetics, i0: f64, times: &[f64], integrator: &Integrator) -> Result<Vec<f64>, String> {
    let mut st = Stats::default();
    let ys = kinetics::integrate_point(kin, |_| i0, times, integrator, &mut st)?;
    Ok(ys.iter().map(|y| kin.rho(y)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(over: &[(&str, &str)]) -> Params {
        let specs = PhotoPoint.specs();
        let mut p = Params::defaults(&specs);
        for (k, v) in over {
            p.set_literal(&specs, k, v).unwrap();
        }
        p
    }

    #[test]
    fn oxygen_delays_and_intensity_accelerates_cure() {
        let out = PhotoPoint.run(&params(&[])).unwrap();
        assert!(out.report.ok(), "{:?}", out.report.status);
        let c = &out.curves[0];
        let t = c.column("t").unwrap();
        let no = c.column("rho_I50").unwrap();
        let o2 = c.column("rho_I50_O2").unwrap();
        let lo = c.column("rho_I20").unwrap();
        let hi = c.column("rho_I100").unwrap();
        for k in 1..t.len() {
            assert!(o2[k] <= no[k] + 1e-9 && lo[k] <= hi[k] + 1e-9, "t = {}", t[k]);
            assert!(no[k] >= no[k - 1] - 1e-12, "cure never reverses");
        }
        // Independent of the scene plumbing: the same point integrated directly.
        let kin = Kinetics::from_params(&params(&[]), false).unwrap();
        let tight = Integrator::Implicit(ImplicitSettings::new(1e-9, 1.0));
        let r = point_cure(&kin, 50.0, &[30.0], &tight).unwrap()[0];
        assert!((no[no.len() - 1] - r).abs() < 1e-3, "{} vs {r}", no[no.len() - 1]);
    }

    #[test]
    fn explicit_too_coarse_fails_with_reason() {
        let out = PhotoPoint
            .run(&params(&[("kinetics.integrator", "\"explicit\""), ("kinetics.dt_explicit", "\"10 ms\"")]))
            .unwrap();
        match &out.report.status {
            Status::Failed(_, r) => assert!(r.contains("cannot resolve") && r.contains("I0 = 20 W/m2"), "{r}"),
            // Fast termination (k_t ≈ 3e3) already bounds Δt to ~7 ms without oxygen, k_O C_O to 0.3 ms with it.
            Status::Ok => panic!("explicit Euler at 10 ms must fail on the PEGDA system"),
        }
        // Fine explicit steps agree with the default (Rosenbrock) integrator.
        let e = PhotoPoint
            .run(&params(&[
                ("kinetics.integrator", "\"explicit\""),
                ("kinetics.dt_explicit", "\"0.1 ms\""),
                ("exposure.intensities", "[\"50 W/m2\"]"),
            ]))
            .unwrap();
        let i = PhotoPoint.run(&params(&[("exposure.intensities", "[\"50 W/m2\"]")])).unwrap();
        assert!(e.report.ok());
        for key in ["rho_I50_end", "rho_I50_O2_end"] {
            assert!((e.scalars[key] - i.scalars[key]).abs() < 2e-3, "{key}: {} vs {}", e.scalars[key], i.scalars[key]);
        }
    }

    #[test]
    fn bad_inputs_are_rejected_with_key_value_and_range() {
        let specs = PhotoPoint.specs();
        let mut p = Params::defaults(&specs);
        let e = p
            .set(&specs, "exposure.intensities", toml::Value::Array(vec![toml::Value::String("-5 W/m2".into())]))
            .unwrap_err();
        assert!(e.contains("exposure.intensities") && e.contains("-5") && e.contains("(0, 1000000) W/m2"), "{e}");
        let e = p.set(&specs, "resin.c_i0", toml::Value::String("-1 mol/m3".into())).unwrap_err();
        assert!(e.contains("resin.c_i0") && e.contains("-1") && e.contains("[0, 1000000] mol/m3"), "{e}");
        let e = p.set(&specs, "resin.c_i0", toml::Value::Float(20.0)).unwrap_err();
        assert!(e.contains("resin.c_i0") && e.contains("no unit"), "{e}");
        let e = p.set(&specs, "kinetics.k_o", toml::Value::String("-3 m3/(mol s)".into())).unwrap_err();
        assert!(e.contains("kinetics.k_o") && e.contains("-3"), "{e}");
    }
}
