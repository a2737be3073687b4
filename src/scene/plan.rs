//! What a sample's parameters alone say it will cost, checked before anything runs: the
//! heat steps of a heating schedule (duration / `heating.dt`), the macro steps of a laser
//! scan (scan time / (√c / v / steps per spot), each dark time in at most
//! `process::vat::DARK_STEPS`), summed over every layer and pass of a layered program, and
//! the temperatures of a strip sweep.
//! An input whose count exceeds the step budget is refused with the key, its value and
//! the range that fits; the same counts are checked again inside the loops (a sampled
//! value can differ from the campaign's fixed one), so a sample never starts a loop it
//! cannot finish.

use crate::budget::Limits;
use crate::params::Params;
use crate::scene::lce::thermo::Heating;

/// The steps one loop of a sample will take, with the key that sets their number.
pub struct Planned {
    pub steps: f64,
    pub key: &'static str,
    /// The key's value with its unit.
    pub value: String,
    /// What makes the count, for the message ("the 25 s heating schedule").
    pub over: String,
    /// The smallest value of `key` that fits `max_steps` steps.
    pub min_value: Box<dyn Fn(u64) -> f64>,
    pub unit: &'static str,
}

/// The loops of a sample of `p` whose step count follows from the parameters. `Err` when
/// the parameters themselves are inconsistent (e.g. a heating schedule that cools).
pub fn planned(p: &Params) -> Result<Vec<Planned>, String> {
    let has = |k: &str| p.values.contains_key(k);
    let mut out = Vec::new();
    if has("heating.dt") && has("heating.rate") {
        let h = Heating::from_params(p)?;
        let duration = h.duration();
        out.push(Planned {
            steps: (duration / h.dt).ceil().max(1.0),
            key: "heating.dt",
            value: format!("{:e} s", h.dt),
            over: format!("the {duration:.4e} s heating schedule"),
            min_value: Box::new(move |max| duration / max as f64),
            unit: "s",
        });
    } else if has("output.step") && has("heating.t_start") {
        let span = (p.real("heating.t_end") - p.real("heating.t_start")).abs();
        let step = p.real("output.step");
        out.push(Planned {
            steps: (span / step).ceil().max(1.0) + 1.0,
            key: "output.step",
            value: format!("{step:e} K"),
            over: format!("the {span:.4e} K temperature sweep"),
            min_value: Box::new(move |max| span / (max as f64 - 1.0).max(1.0)),
            unit: "K",
        });
    }
    // A scene without `cure.source` always scans its laser.
    if has("laser.c") && has("laser.speed") && has("time.steps_per_spot") && p.try_text("cure.source") != Ok("uniform")
    {
        let c = p.real("laser.c");
        let (steps, over) = crate::scene::photo::cure::program_steps(p)?;
        out.push(Planned {
            steps,
            key: "laser.c",
            value: format!("{c:e} m2"),
            over,
            // The scan's steps go as 1/√c and the dark times' are at most DARK_STEPS
            // each: scaling c by (steps/max)² is enough.
            min_value: Box::new(move |max| c * (steps / max as f64).powi(2)),
            unit: "m2",
        });
    }
    Ok(out)
}

/// Refuses parameters whose up-front step count exceeds `limits` (the message names the
/// key, its value and the values that fit).
pub fn check(p: &Params, limits: &Limits) -> Result<(), String> {
    for pl in planned(p)? {
        // A NaN count is refused too.
        let fits = pl.steps <= limits.max_steps as f64;
        if !fits {
            return Err(format!(
                "key `{}`: value {} needs {:.4e} time steps for {}, more than the {} allowed per sample (key `{}`); allowed {} ≥ {:.4e} {} (or raise `{}`)",
                pl.key,
                pl.value,
                pl.steps,
                pl.over,
                limits.max_steps,
                limits.steps_key,
                pl.key,
                (pl.min_value)(limits.max_steps),
                pl.unit,
                limits.steps_key
            ));
        }
    }
    Ok(())
}
