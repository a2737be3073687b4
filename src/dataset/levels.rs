//! The cheapest adequate setting for a tolerance: a campaign's
//! `fidelity = { tolerance = 1e-3, output = "corner_y_end" }` picks, from the measured
//! fidelity tables (`data/fidelity/levels.toml`, the tables of docs/fidelity.md as data),
//! the cheapest preset, model level or knob whose measured error on that output meets
//! the tolerance. The tables are measurements on each scene's study samples; the choice
//! and the study it rests on go into every shard's metadata (`morphgen.fidelity`).

use crate::scene::{Fidelity, Headline, Scene};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The measured tables, compiled into the binary so a dataset's choice does not depend
/// on files beside it.
pub const LEVELS_TOML: &str = include_str!("../../data/fidelity/levels.toml");

/// One row of a scene's fidelity table.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Level {
    /// A preset name, or `key=value` (a TOML value) set over the standard preset.
    pub variant: String,
    /// preset, model, knob or physics (never chosen: it changes what is simulated).
    pub kind: String,
    pub wall_s: f64,
    pub headline_error: f64,
    pub worst_output: String,
    pub worst_error: f64,
    pub failures: u64,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneLevels {
    /// The config whose samples the table was measured on.
    pub study: String,
    pub level: Vec<Level>,
}

/// Every scene's table, by scene name.
pub fn tables() -> Result<BTreeMap<String, SceneLevels>, String> {
    toml::from_str(LEVELS_TOML).map_err(|e| format!("data/fidelity/levels.toml: {e}"))
}

/// What a tolerance chose; recorded in the shard metadata.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Choice {
    pub tolerance: f64,
    /// The output the tolerance is on, as the campaign named it.
    pub output: String,
    /// How the error of that output is known: "headline" (measured on it) or "scalar
    /// bound" (the largest error over the scene's scalar outputs, an upper bound).
    pub error_on: &'static str,
    /// The chosen table row (`standard`, `model.beam="reissner"`, …).
    pub variant: String,
    pub measured_error: f64,
    /// Mean wall time per sample in the study (2-core shared VM).
    pub study_wall_s: f64,
    pub study: String,
    pub source: &'static str,
    #[serde(skip)]
    pub preset: Fidelity,
    /// The knob the variant sets over its preset (none for a preset).
    #[serde(skip)]
    pub knob: Option<(String, toml::Value)>,
}

const SOURCE: &str = "data/fidelity/levels.toml (docs/fidelity.md, scripts/fidelity_all.sh)";

/// Preset and knob of a table row.
pub fn variant_setting(variant: &str) -> Result<(Fidelity, Option<(String, toml::Value)>), String> {
    if let Some(f) = Fidelity::ALL.into_iter().find(|f| f.name() == variant) {
        return Ok((f, None));
    }
    let (k, v) =
        variant.split_once('=').ok_or_else(|| format!("fidelity table: variant `{variant}` is not key=value"))?;
    let value = format!("v = {v}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .ok_or_else(|| format!("fidelity table: variant `{variant}`: `{v}` is not a TOML value"))?;
    Ok((Fidelity::Standard, Some((k.trim().to_string(), value))))
}

/// The output names a tolerance may be on for `scene`: "headline", the headline's own
/// name, "scalars" (every scalar output) and each scalar output.
pub fn allowed_outputs(scene: &dyn Scene) -> Vec<String> {
    let mut v = vec!["headline".to_string()];
    let head = match scene.headline() {
        Headline::Scalar(s) | Headline::Curve(s) => s.to_string(),
    };
    v.push(head.clone());
    v.push("scalars".into());
    v.extend(scene.outputs().scalars.iter().map(|s| s.to_string()).filter(|s| *s != head));
    v
}

/// Parses `campaign.fidelity = { tolerance = …, output = … }` and chooses the cheapest
/// adequate row of the scene's table. Errors name the key, the value and what is allowed.
pub fn choose_from(scene: &dyn Scene, t: &toml::Table) -> Result<Choice, String> {
    for k in t.keys() {
        if !["tolerance", "output"].contains(&k.as_str()) {
            return Err(format!("unknown key `campaign.fidelity.{k}`; keys of campaign.fidelity: tolerance, output"));
        }
    }
    let tv = t.get("tolerance").ok_or("missing key `campaign.fidelity.tolerance` (a relative error, e.g. 1e-3)")?;
    let tolerance =
        tv.as_float().or_else(|| tv.as_integer().map(|i| i as f64)).filter(|x| x.is_finite() && *x > 0.0).ok_or_else(
            || format!("key `campaign.fidelity.tolerance`: value `{tv}` is out of range; allowed a number in (0, ∞)"),
        )?;
    let allowed = allowed_outputs(scene);
    let output = match t.get("output") {
        None => "headline".to_string(),
        Some(v) => {
            let s = v.as_str().ok_or_else(|| {
                format!(
                    "key `campaign.fidelity.output`: expected a string, found `{v}`; allowed one of {}",
                    allowed.join(", ")
                )
            })?;
            if !allowed.iter().any(|a| a == s) {
                return Err(format!(
                    "key `campaign.fidelity.output`: value \"{s}\" is not allowed for scene {}; allowed one of {}",
                    scene.name(),
                    allowed.join(", ")
                ));
            }
            s.to_string()
        }
    };
    choose(scene, tolerance, &output)
}

/// The cheapest row of `scene`'s table (reference and physics rows excluded: the
/// reference is the yardstick, its own error is not measured) whose error on `output`
/// is at most `tolerance`.
pub fn choose(scene: &dyn Scene, tolerance: f64, output: &str) -> Result<Choice, String> {
    let all = tables()?;
    let table = all.get(scene.name()).ok_or_else(|| {
        format!(
            "key `campaign.fidelity`: scene {} has no measured fidelity table (scenes with one: {}); give a preset: \
             fidelity = \"draft\" | \"standard\" | \"reference\"",
            scene.name(),
            all.keys().cloned().collect::<Vec<_>>().join(", ")
        )
    })?;
    let (head_scalar, head_name) = match scene.headline() {
        Headline::Scalar(s) => (true, s),
        Headline::Curve(c) => (false, c),
    };
    // The headline's own error is measured; any other scalar is bounded by the largest
    // scalar error (for a scalar headline that includes the headline).
    let on_headline = output == "headline" || output == head_name;
    let error_on = if on_headline { "headline" } else { "scalar bound" };
    let error_of = |l: &Level| {
        if on_headline {
            l.headline_error
        } else if head_scalar {
            l.worst_error.max(l.headline_error)
        } else {
            l.worst_error
        }
    };
    let candidates: Vec<&Level> = table
        .level
        .iter()
        .filter(|l| l.kind != "physics" && l.variant != Fidelity::Reference.name() && l.failures == 0)
        .collect();
    let best = candidates
        .iter()
        .filter(|l| error_of(l) <= tolerance)
        .min_by(|a, b| a.wall_s.total_cmp(&b.wall_s).then(error_of(a).total_cmp(&error_of(b))));
    let Some(l) = best else {
        let lo = candidates.iter().map(|l| (error_of(l), l.variant.as_str())).min_by(|a, b| a.0.total_cmp(&b.0));
        let (lo, which) = lo.ok_or_else(|| format!("fidelity table of {}: no row to choose from", scene.name()))?;
        return Err(format!(
            "key `campaign.fidelity.tolerance`: value {tolerance:e} is out of range for output {output} of scene {}; \
             achievable [{lo:.3e}, ∞) (the most accurate measured setting, {which}; the reference preset is the \
             yardstick, its own error is unknown)",
            scene.name()
        ));
    };
    let (preset, knob) = variant_setting(&l.variant)?;
    Ok(Choice {
        tolerance,
        output: output.to_string(),
        error_on,
        variant: l.variant.clone(),
        measured_error: error_of(l),
        study_wall_s: l.wall_s,
        study: table.study.clone(),
        source: SOURCE,
        preset,
        knob,
    })
}

/// Every knob a choice for `scene` may set (all presets' knobs and every choosable
/// row's knob): a campaign that pins one of them would void the measured error.
pub fn knobs_of(scene: &dyn Scene) -> Vec<String> {
    let mut keys: Vec<String> =
        Fidelity::ALL.iter().flat_map(|l| scene.preset(*l)).map(|(k, _)| k.to_string()).collect();
    if let Some(t) = tables().ok().and_then(|mut t| t.remove(scene.name())) {
        keys.extend(
            t.level
                .iter()
                .filter(|l| l.kind != "physics")
                .filter_map(|l| variant_setting(&l.variant).ok().and_then(|(_, k)| k))
                .map(|(k, _)| k),
        );
    }
    keys.sort();
    keys.dedup();
    keys
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_row_names_a_setting_of_its_scene() {
        for (name, t) in tables().unwrap() {
            let scene = crate::scene::find(&name).unwrap_or_else(|| panic!("unknown scene {name}"));
            let specs = scene.specs();
            assert!(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(&t.study).is_file(), "{}", t.study);
            for l in &t.level {
                assert!(["preset", "model", "knob", "physics"].contains(&l.kind.as_str()), "{name}: {l:?}");
                let (_, knob) = variant_setting(&l.variant).unwrap();
                if let Some((k, v)) = knob {
                    let mut p = crate::params::Params::defaults(&specs);
                    p.set(&specs, &k, v).unwrap_or_else(|e| panic!("{name}: {e}"));
                }
            }
        }
    }
}
