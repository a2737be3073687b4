//! Campaign configs: the scene, fixed parameters, sampled parameters with their
//! distributions, the design, sample count and seed, the outputs to store and the
//! train/val/test split. Everything is checked before any sample runs.

use super::design::{Design, Distribution, Draw};
use crate::params::{Kind, Params, Spec, Value};
use crate::scene::{self, Scene};

/// One sampled parameter.
#[derive(Clone, Debug)]
pub struct Sampled {
    pub key: String,
    pub dist: Distribution,
}

/// A curve stored as fixed-length columns, resampled to `points` rows evenly spaced in
/// the curve's row index (so the shape of every row is the same).
#[derive(Clone, Debug)]
pub struct CurveOut {
    pub name: String,
    pub columns: Vec<String>,
    pub points: usize,
}

/// A full field of one snapshot, stored flattened as FixedSizeList<Float64, len>. The
/// length comes from a probe run at the campaign's fixed parameters; a sample whose
/// mesh differs (a sampled mesh or geometry size) becomes a failed row saying so.
#[derive(Clone, Debug)]
pub struct FieldOut {
    pub name: String,
    /// Snapshot position, Python-style (−1: the last).
    pub snapshot: i64,
    pub len: usize,
}

pub struct Campaign {
    pub scene: Box<dyn Scene>,
    pub specs: Vec<Spec>,
    /// Scene defaults overridden by the campaign's `[fixed]` sections.
    pub base: Params,
    pub sampled: Vec<Sampled>,
    pub design: Design,
    pub samples: u64,
    pub seed: u64,
    pub shard_rows: u64,
    pub row_group_rows: usize,
    pub scalars: Vec<String>,
    pub curves: Vec<CurveOut>,
    pub fields: Vec<FieldOut>,
    pub split: [f64; 3],
    /// The campaign file as given, stored in every shard's metadata.
    pub text: String,
    /// The preset asked for and the knobs `[fixed]`/`[sample]` pinned (file metadata).
    pub fidelity: scene::FidelityUse,
    /// Steps and wall time each sample may take (`campaign.max_steps`,
    /// `campaign.max_sample_seconds`).
    pub budget: crate::budget::Limits,
}

fn get<'a>(t: &'a toml::Table, key: &str, ctx: &str) -> Result<&'a toml::Value, String> {
    t.get(key).ok_or_else(|| format!("missing key `{ctx}.{key}`"))
}

fn check_keys(t: &toml::Table, ctx: &str, allowed: &[&str]) -> Result<(), String> {
    for k in t.keys() {
        if !allowed.contains(&k.as_str()) {
            return Err(format!("unknown key `{ctx}.{k}`; keys of [{ctx}]: {}", allowed.join(", ")));
        }
    }
    Ok(())
}

fn positive_int(t: &toml::Table, key: &str, ctx: &str, default: Option<i64>, max: i64) -> Result<i64, String> {
    let v = match (t.get(key), default) {
        (Some(v), _) => v
            .as_integer()
            .ok_or_else(|| format!("key `{ctx}.{key}`: expected an integer, found `{v}`; allowed [1, {max}]"))?,
        (None, Some(d)) => d,
        (None, None) => return Err(format!("missing key `{ctx}.{key}`")),
    };
    if v < 1 || v > max {
        return Err(format!("key `{ctx}.{key}`: value {v} is out of range; allowed [1, {max}]"));
    }
    Ok(v)
}

impl Campaign {
    pub fn parse(text: &str) -> Result<Self, String> {
        let root: toml::Table = crate::params::parse_toml(text)?;
        check_keys(&root, "campaign file", &["campaign", "fixed", "sample", "outputs", "split"])?;
        let c = root.get("campaign").and_then(|v| v.as_table()).ok_or("missing section [campaign]")?;
        check_keys(
            c,
            "campaign",
            &[
                "name",
                "scene",
                "samples",
                "seed",
                "design",
                "shard_rows",
                "row_group_rows",
                "fidelity",
                "max_steps",
                "max_sample_seconds",
            ],
        )?;
        let names: Vec<&str> = scene::registry().iter().map(|s| s.name()).collect();
        let scene_v = get(c, "scene", "campaign")?;
        let name = scene_v.as_str().ok_or_else(|| {
            format!(
                "key `campaign.scene`: expected a scene name string, found {} `{scene_v}`; scenes: {}",
                scene_v.type_str(),
                names.join(", ")
            )
        })?;
        let scene = scene::find(name)
            .ok_or_else(|| format!("key `campaign.scene`: unknown scene \"{name}\"; scenes: {}", names.join(", ")))?;
        let specs = scene.specs();
        let samples = positive_int(c, "samples", "campaign", None, 100_000_000)? as u64;
        let seed_v = get(c, "seed", "campaign")?;
        let seed = seed_v
            .as_integer()
            .filter(|s| *s >= 0)
            .ok_or_else(|| format!("key `campaign.seed`: value `{seed_v}` must be a non-negative integer"))?
            as u64;
        let design_s = c.get("design").and_then(|v| v.as_str()).unwrap_or("sobol");
        let design = Design::parse(design_s).ok_or_else(|| {
            format!("key `campaign.design`: value \"{design_s}\" is not allowed; allowed one of iid, lhs, sobol")
        })?;
        if design == Design::Sobol && samples > u32::MAX as u64 {
            return Err(format!("key `campaign.samples`: {samples} exceeds the Sobol design's 2^32 points"));
        }
        let shard_rows = positive_int(c, "shard_rows", "campaign", Some(256), 1_000_000)? as u64;
        let row_group_rows = positive_int(c, "row_group_rows", "campaign", Some(64), 1_000_000)? as usize;
        let mut budget = crate::budget::Limits::new("campaign.max_steps", "campaign.max_sample_seconds");
        let max = crate::budget::MAX_STEPS_LIMIT as i64;
        budget.max_steps = positive_int(c, "max_steps", "campaign", Some(budget.max_steps as i64), max)? as u64;
        if let Some(v) = c.get("max_sample_seconds") {
            let top = crate::budget::MAX_SECONDS_LIMIT;
            budget.max_seconds = v
                .as_float()
                .or_else(|| v.as_integer().map(|i| i as f64))
                .filter(|x| *x > 0.0 && *x <= top)
                .ok_or_else(|| {
                    format!("key `campaign.max_sample_seconds`: value `{v}` is out of range; allowed (0, {top:e}] s")
                })?;
        }

        let empty = toml::Table::new();
        let fixed = match root.get("fixed") {
            Some(v) => v.as_table().ok_or("key `fixed`: expected a [fixed] section")?,
            None => &empty,
        };
        // The preset sets the numerical knobs; [fixed] overrides any of them.
        let fidelity = match c.get("fidelity") {
            Some(v) => scene::Fidelity::parse("campaign.fidelity", v)?,
            None => scene::Fidelity::Standard,
        };
        let mut preset = Params::defaults(&specs);
        scene::apply_preset(scene.as_ref(), fidelity, &mut preset)?;
        let base = Params::from_table_over(preset, fixed, &specs, &[]).map_err(|e| format!("[fixed]: {e}"))?;

        let mut sampled = Vec::new();
        if let Some(s) = root.get("sample") {
            let s = s.as_table().ok_or("key `sample`: expected [sample.\"section.key\"] tables")?;
            for (key, def) in s {
                let spec = specs.iter().find(|p| p.key == key).ok_or_else(|| {
                    format!("[sample]: unknown parameter `{key}` of scene {name}; see `morphgen scenes {name}`")
                })?;
                let def =
                    def.as_table().ok_or_else(|| format!("key `sample.\"{key}\"`: expected a table with `dist`"))?;
                let (section, leaf) = key.split_once('.').unwrap_or((key, ""));
                if fixed.get(section).and_then(|t| t.as_table()).is_some_and(|t| t.contains_key(leaf)) {
                    return Err(format!(
                        "key `sample.\"{key}\"`: also set in [fixed.{section}]; allowed: a parameter is either fixed or sampled"
                    ));
                }
                sampled.push(Sampled { key: key.clone(), dist: parse_dist(spec, def)? });
            }
        }
        if design == Design::Sobol && sampled.len() > sobol_burley::NUM_DIMENSIONS as usize {
            return Err(format!(
                "key `campaign.design`: sobol supports at most {} sampled parameters, this campaign has {}; use lhs",
                sobol_burley::NUM_DIMENSIONS,
                sampled.len()
            ));
        }
        if sampled.is_empty() {
            return Err("no sampled parameters: add at least one [sample.\"section.key\"] table".into());
        }
        check_plan(&base, &sampled, &specs, &budget)?;

        let decl = scene.outputs();
        if decl.scalars.is_empty() && decl.curves.is_empty() {
            return Err(format!("key `campaign.scene`: scene {name} declares no dataset outputs"));
        }
        let o = root.get("outputs").and_then(|v| v.as_table()).ok_or("missing section [outputs]")?;
        check_keys(o, "outputs", &["scalars", "curves", "fields"])?;
        let mut scalars = Vec::new();
        if let Some(v) = o.get("scalars") {
            let arr = v.as_array().ok_or("key `outputs.scalars`: expected a list of names")?;
            for s in arr {
                let s = s.as_str().ok_or("key `outputs.scalars`: expected a list of names")?;
                if !decl.scalars.contains(&s) {
                    return Err(format!(
                        "key `outputs.scalars`: scene {name} has no scalar \"{s}\"; available: {}",
                        decl.scalars.join(", ")
                    ));
                }
                scalars.push(s.to_string());
            }
        }
        let mut curves = Vec::new();
        if let Some(v) = o.get("curves") {
            let arr =
                v.as_array().ok_or("key `outputs.curves`: expected a list of { name, columns, points } tables")?;
            for c in arr {
                let t = c.as_table().ok_or("key `outputs.curves`: expected { name, columns, points } tables")?;
                check_keys(t, "outputs.curves", &["name", "columns", "points"])?;
                let cname =
                    get(t, "name", "outputs.curves")?.as_str().ok_or("key `outputs.curves.name`: expected a string")?;
                let Some((_, cols)) = decl.curves.iter().find(|(n, _)| *n == cname) else {
                    let avail: Vec<&str> = decl.curves.iter().map(|c| c.0).collect();
                    return Err(format!(
                        "key `outputs.curves.name`: scene {name} has no curve \"{cname}\"; available: {}",
                        avail.join(", ")
                    ));
                };
                let columns: Vec<String> = match t.get("columns") {
                    None => cols.iter().map(|c| c.to_string()).collect(),
                    Some(v) => {
                        let a = v.as_array().ok_or("key `outputs.curves.columns`: expected a list of column names")?;
                        let mut out = Vec::new();
                        for x in a {
                            let x =
                                x.as_str().ok_or("key `outputs.curves.columns`: expected a list of column names")?;
                            if !cols.contains(&x) {
                                return Err(format!(
                                    "key `outputs.curves.columns`: curve {cname} has no column \"{x}\"; available: {}",
                                    cols.join(", ")
                                ));
                            }
                            out.push(x.to_string());
                        }
                        out
                    }
                };
                let points = positive_int(t, "points", "outputs.curves", Some(32), 100_000)? as usize;
                if points < 2 {
                    return Err(format!(
                        "key `outputs.curves.points`: value {points} is out of range; allowed [2, 100000]"
                    ));
                }
                curves.push(CurveOut { name: cname.to_string(), columns, points });
            }
        }
        let mut field_defs = Vec::new();
        if let Some(v) = o.get("fields") {
            let arr = v.as_array().ok_or("key `outputs.fields`: expected a list of { name, snapshot } tables")?;
            for f in arr {
                let t = f.as_table().ok_or("key `outputs.fields`: expected { name, snapshot } tables")?;
                check_keys(t, "outputs.fields", &["name", "snapshot"])?;
                let fname =
                    get(t, "name", "outputs.fields")?.as_str().ok_or("key `outputs.fields.name`: expected a string")?;
                let snap = match t.get("snapshot") {
                    None => -1,
                    Some(x) => x
                        .as_integer()
                        .ok_or_else(|| format!("key `outputs.fields.snapshot`: expected an integer, found `{x}`"))?,
                };
                field_defs.push((fname.to_string(), snap));
            }
        }
        if scalars.is_empty() && curves.is_empty() && field_defs.is_empty() {
            return Err("[outputs]: store at least one scalar, curve or field".into());
        }
        let mut base = base;
        let fields = if field_defs.is_empty() {
            Vec::new()
        } else {
            if specs.iter().any(|s| s.key == "output.fields") {
                base.values.insert("output.fields".into(), Value::Bool(true));
            }
            let probe = scene
                .run(&base)
                .map_err(|e| format!("[outputs] fields: probe run at the fixed parameters failed: {e}"))?;
            let mut out = Vec::new();
            for (fname, snap) in field_defs {
                let v = field_values(&probe, &fname, snap).map_err(|e| format!("key `outputs.fields`: {e}"))?;
                out.push(FieldOut { name: fname, snapshot: snap, len: v.len() });
            }
            out
        };

        let mut split = [0.8, 0.1, 0.1];
        if let Some(v) = root.get("split") {
            let t = v.as_table().ok_or("key `split`: expected a [split] section")?;
            check_keys(t, "split", &["train", "val", "test"])?;
            for (i, k) in ["train", "val", "test"].iter().enumerate() {
                if let Some(x) = t.get(*k) {
                    let f = x.as_float().or_else(|| x.as_integer().map(|i| i as f64));
                    split[i] = f
                        .filter(|f| (0.0..=1.0).contains(f))
                        .ok_or_else(|| format!("key `split.{k}`: value `{x}` is out of range; allowed [0, 1]"))?;
                }
            }
            let sum: f64 = split.iter().sum();
            if (sum - 1.0).abs() > 1e-9 {
                return Err(format!("[split]: fractions sum to {sum}; allowed: they must sum to 1"));
            }
        }
        let fixed_keys = crate::params::table_keys(fixed);
        let fidelity = scene::FidelityUse::new(scene.as_ref(), fidelity, &base, |k| {
            fixed_keys.iter().any(|x| x == k) || sampled.iter().any(|s| s.key == k)
        });
        Ok(Self {
            fidelity,
            scene,
            specs,
            base,
            sampled,
            design,
            samples,
            seed,
            shard_rows,
            row_group_rows,
            scalars,
            curves,
            fields,
            split,
            text: text.to_string(),
            budget,
        })
    }

    /// The scene parameters of sample `index` (design coordinates through each
    /// distribution's quantile function).
    pub fn params_of(&self, index: u64) -> Result<Params, String> {
        let u = super::design::coordinates(self.design, self.seed, index, self.samples, self.sampled.len());
        let mut p = self.base.clone();
        for (s, u) in self.sampled.iter().zip(u) {
            let spec = self.spec(&s.key);
            let v = match s.dist.quantile(u) {
                Draw::Real(x) => match spec.kind {
                    Kind::Integer { .. } => Value::Integer(x.round() as i64),
                    _ => Value::Real(x),
                },
                Draw::Value(v) => spec.read(&v)?,
            };
            p.values.insert(s.key.clone(), v);
        }
        Ok(p)
    }

    pub fn spec(&self, key: &str) -> &Spec {
        // Keys were checked against the specs when parsing.
        self.specs.iter().find(|s| s.key == key).unwrap_or(&self.specs[0])
    }

    pub fn n_shards(&self) -> u64 {
        self.samples.div_ceil(self.shard_rows)
    }

    pub fn is_sampled(&self, key: &str) -> bool {
        self.sampled.iter().any(|s| s.key == key)
    }
}

/// Refuses a campaign some of whose samples would need more steps than the budget allows
/// before they start (scene::plan): the fixed parameters, and each sampled parameter at
/// both ends of its distribution with the others fixed.
fn check_plan(
    base: &Params,
    sampled: &[Sampled],
    specs: &[Spec],
    budget: &crate::budget::Limits,
) -> Result<(), String> {
    scene::plan::check(base, budget).map_err(|e| format!("[fixed]: {e}"))?;
    for s in sampled {
        for (u, end) in [(0.0, "low"), (1.0, "high")] {
            let Some(spec) = specs.iter().find(|p| p.key == s.key) else { continue };
            let v = match s.dist.quantile(u) {
                Draw::Real(x) => match spec.kind {
                    Kind::Integer { .. } => Value::Integer(x.round() as i64),
                    _ => Value::Real(x),
                },
                Draw::Value(v) => match spec.read(&v) {
                    Ok(v) => v,
                    Err(_) => continue,
                },
            };
            let mut p = base.clone();
            p.values.insert(s.key.clone(), v);
            scene::plan::check(&p, budget).map_err(|e| format!("[sample.\"{}\"] at its {end} end: {e}", s.key))?;
        }
    }
    Ok(())
}

/// The values of field `name` in snapshot `snap` (−1 = last) of a scene output:
/// "displacement" (ux, uy per node), or a point or cell field of the snapshot.
pub fn field_values(out: &crate::scene::SceneOutput, name: &str, snap: i64) -> Result<Vec<f64>, String> {
    let n = out.snapshots.len() as i64;
    if n == 0 {
        return Err("the scene wrote no snapshots (are snapshot temperatures inside the run?)".into());
    }
    let k = if snap < 0 { n + snap } else { snap };
    if k < 0 || k >= n {
        return Err(format!("snapshot {snap} out of range; the scene writes {n} (allowed {} to {})", -n, n - 1));
    }
    let s = &out.snapshots[k as usize];
    if name == "displacement" {
        return Ok(s.displacement.clone());
    }
    s.point_fields.iter().chain(&s.cell_fields).find(|(f, _)| f == name).map(|(_, v)| v.clone()).ok_or_else(|| {
        let names: Vec<&str> = std::iter::once("displacement")
            .chain(s.point_fields.iter().chain(&s.cell_fields).map(|(f, _)| f.as_str()))
            .collect();
        format!("no field \"{name}\"; available: {}", names.join(", "))
    })
}

fn real_bound(spec: &Spec, def: &toml::Table, name: &str) -> Result<f64, String> {
    let ctx = format!("sample.\"{}\".{name}", spec.key);
    let v = def.get(name).ok_or_else(|| format!("missing key `{ctx}`"))?;
    match spec.read(v).map_err(|e| e.replace(&format!("key `{}`", spec.key), &format!("key `{ctx}`")))? {
        Value::Real(x) => Ok(x),
        Value::Integer(i) => Ok(i as f64),
        _ => Err(format!("key `{ctx}`: expected a number")),
    }
}

fn parse_dist(spec: &Spec, def: &toml::Table) -> Result<Distribution, String> {
    let key = spec.key;
    let dist = def.get("dist").and_then(|v| v.as_str()).ok_or_else(|| {
        format!("missing key `sample.\"{key}\".dist` (uniform, log_uniform, truncated_normal, choice, integer, grid)")
    })?;
    let allowed: &[&str] = match dist {
        "uniform" | "log_uniform" => &["dist", "low", "high"],
        "truncated_normal" => &["dist", "low", "high", "mean", "std"],
        "choice" => &["dist", "values"],
        "integer" => &["dist", "low", "high"],
        "grid" => &["dist", "low", "high", "n"],
        _ => {
            return Err(format!(
                "key `sample.\"{key}\".dist`: value \"{dist}\" is not allowed; allowed one of uniform, log_uniform, truncated_normal, choice, integer, grid"
            ));
        }
    };
    check_keys(def, &format!("sample.\"{key}\""), allowed)?;
    let real_kind = matches!(spec.kind, Kind::Real { .. });
    if matches!(dist, "uniform" | "log_uniform" | "truncated_normal" | "grid") && !real_kind {
        return Err(format!(
            "key `sample.\"{key}\".dist`: \"{dist}\" needs a real parameter; `{key}` is {}",
            spec.range()
        ));
    }
    let bounds = |d: &toml::Table| -> Result<(f64, f64), String> {
        let (lo, hi) = (real_bound(spec, d, "low")?, real_bound(spec, d, "high")?);
        if lo >= hi {
            let u =
                if spec.unit() == crate::params::Unit::None { String::new() } else { format!(" {}", spec.unit().si()) };
            return Err(format!(
                "key `sample.\"{key}\"`: inverted bounds low = {lo}{u} ≥ high = {hi}{u}; allowed low < high within {}",
                spec.range()
            ));
        }
        Ok((lo, hi))
    };
    Ok(match dist {
        "uniform" => {
            let (low, high) = bounds(def)?;
            Distribution::Uniform { low, high }
        }
        "log_uniform" => {
            let (low, high) = bounds(def)?;
            if low <= 0.0 {
                return Err(format!(
                    "key `sample.\"{key}\".low`: value {low} must be > 0 for log_uniform; allowed (0, high)"
                ));
            }
            Distribution::LogUniform { low, high }
        }
        "truncated_normal" => {
            let (low, high) = bounds(def)?;
            let mean = real_bound(spec, def, "mean")?;
            // A spread has no offset (°C vs K), so it is a plain number in the
            // parameter's SI unit.
            let sv = def.get("std").ok_or_else(|| format!("missing key `sample.\"{key}\".std`"))?;
            let std = sv.as_float().or_else(|| sv.as_integer().map(|i| i as f64)).unwrap_or(f64::NAN);
            if !(std > 0.0 && std.is_finite()) {
                return Err(format!(
                    "key `sample.\"{key}\".std`: value `{sv}` must be a positive number in {}",
                    spec.unit().si()
                ));
            }
            Distribution::TruncatedNormal { mean, std, low, high }
        }
        "grid" => {
            let (low, high) = bounds(def)?;
            let nv = def
                .get("n")
                .ok_or_else(|| format!("missing key `sample.\"{key}\".n` (grid points, integer in [1, 1000000])"))?;
            let n = nv.as_integer().filter(|n| *n >= 1 && *n <= 1_000_000).ok_or_else(|| {
                format!("key `sample.\"{key}\".n`: value `{nv}` is out of range; allowed integer in [1, 1000000]")
            })? as usize;
            Distribution::Grid { low, high, n }
        }
        "integer" => {
            if !matches!(spec.kind, Kind::Integer { .. }) {
                return Err(format!(
                    "key `sample.\"{key}\".dist`: \"integer\" needs an integer parameter; `{key}` is {}",
                    spec.range()
                ));
            }
            let int = |n: &str| -> Result<i64, String> {
                let v = def.get(n).ok_or_else(|| format!("missing key `sample.\"{key}\".{n}`"))?;
                spec.read(v).map_err(|e| e.replace(&format!("key `{key}`"), &format!("key `sample.\"{key}\".{n}`")))?;
                v.as_integer().ok_or_else(|| format!("key `sample.\"{key}\".{n}`: expected an integer"))
            };
            let (low, high) = (int("low")?, int("high")?);
            if low > high {
                return Err(format!(
                    "key `sample.\"{key}\"`: inverted bounds low = {low} > high = {high}; allowed low ≤ high within {}",
                    spec.range()
                ));
            }
            Distribution::Integer { low, high }
        }
        _ => {
            let vals = def
                .get("values")
                .and_then(|v| v.as_array())
                .filter(|a| !a.is_empty())
                .ok_or_else(|| format!("key `sample.\"{key}\".values`: expected a non-empty list"))?;
            for v in vals {
                spec.read(v)
                    .map_err(|e| e.replace(&format!("key `{key}`"), &format!("key `sample.\"{key}\".values`")))?;
            }
            Distribution::Choice(vals.clone())
        }
    })
}
