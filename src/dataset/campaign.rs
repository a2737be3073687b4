//! Campaign configs: the scene, fixed parameters, sampled parameters with their
//! distributions, the design, sample count and seed, the outputs to store and the
//! train/val/test split. Everything is checked before any sample runs.

use super::design::{Design, Distribution, Draw};

/// The largest `samples` of a campaign.
pub const MAX_SAMPLES: i64 = 100_000_000;
use crate::params::{Kind, ParamError, Params, Spec, Value};
use crate::scene::{self, Scene};
use std::path::Path;

/// One sampled parameter.
#[derive(Clone, Debug)]
pub struct Sampled {
    pub key: String,
    pub dist: Distribution,
    /// The declaration of `key`.
    pub spec: Spec,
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

/// A fixed-shape array output (a scene's `ArrayDecl`), its shape from the fixed
/// parameters.
#[derive(Clone, Debug)]
pub struct ArrayField {
    pub decl: scene::ArrayDecl,
    pub shape: Vec<usize>,
}

impl ArrayField {
    /// Values per row.
    pub fn values(&self) -> usize {
        self.shape.iter().product()
    }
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
    pub arrays: Vec<ArrayField>,
    pub split: [f64; 3],
    /// The rows of a table design.
    pub table: Option<super::table::DesignTable>,
    /// The campaign file as given (a design table's rows included), the dataset's
    /// campaign.toml.
    pub text: String,
    /// What every shard's metadata records of it (`morphgen.campaign`): `text`, or for a
    /// table design the text without its `[table]` rows (kept once, in campaign.toml), so a
    /// shard does not grow with the table.
    pub shard_text: String,
    /// SHA-256 of `text` (the manifest's `campaign_sha256`).
    pub sha256: String,
    /// `manifest::campaign_identity` of `text`: the same while a dataset grows.
    pub identity: String,
    /// The preset asked for and the knobs `[fixed]`/`[sample]` pinned (file metadata).
    pub fidelity: scene::FidelityUse,
    /// Steps and wall time each sample may take (`campaign.max_steps`,
    /// `campaign.max_sample_seconds`).
    pub budget: crate::budget::Limits,
}

fn check_keys(t: &toml::Table, ctx: &str, allowed: &[&str]) -> Result<(), String> {
    for k in t.keys() {
        if !allowed.contains(&k.as_str()) {
            return Err(format!("unknown key `{ctx}.{k}`; keys of [{ctx}]: {}", allowed.join(", ")));
        }
    }
    Ok(())
}

/// `[campaign]`. Every field is optional to serde: a missing key gets its default or its
/// message where the section is read, so each message names the key.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct CampaignSection {
    /// For people: checked to be a string, kept only in the campaign text.
    #[serde(rename = "name")]
    _name: Option<String>,
    scene: Option<String>,
    samples: Option<i64>,
    seed: Option<i64>,
    design: Option<String>,
    shard_rows: Option<i64>,
    row_group_rows: Option<i64>,
    /// A preset name or a `{ tolerance, output }` table (`levels::choose_from`).
    fidelity: Option<toml::Value>,
    table: Option<String>,
    table_keys: Option<Vec<String>>,
    max_steps: Option<i64>,
    max_sample_seconds: Option<f64>,
}

/// `[outputs]`. Curves and fields are lists of tables, each read as its own section so
/// that its messages name `outputs.curves.…` / `outputs.fields.…`.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct OutputsSection {
    scalars: Option<Vec<String>>,
    curves: Option<Vec<toml::Value>>,
    fields: Option<Vec<toml::Value>>,
    arrays: Option<Vec<String>>,
}

/// One `[[outputs.curves]]` entry.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct CurveSection {
    name: Option<String>,
    columns: Option<Vec<String>>,
    points: Option<i64>,
}

/// One `[[outputs.fields]]` entry.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct FieldSection {
    name: Option<String>,
    snapshot: Option<i64>,
}

/// `[split]`: the train, val and test fractions.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct SplitSection {
    train: Option<f64>,
    val: Option<f64>,
    test: Option<f64>,
}

/// `[table]`: the rows of a table design inlined into the campaign text.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct TableSection {
    columns: Option<Vec<String>>,
    rows: Option<Vec<Vec<String>>>,
}

/// One `[sample."section.key"]` table: a distribution and its arguments. Which keys a
/// distribution takes is checked by `dist` before the section is read; bounds and
/// means carry units and are read by the parameter's spec.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct SampleSection {
    /// Read before the section, as it decides which keys are allowed.
    #[serde(rename = "dist")]
    _dist: Option<String>,
    low: Option<toml::Value>,
    high: Option<toml::Value>,
    mean: Option<toml::Value>,
    std: Option<f64>,
    n: Option<i64>,
    values: Option<Vec<toml::Value>>,
    /// The distribution of one voxel's value (`per_voxel`).
    element: Option<toml::Table>,
    /// Letter = probability of a voxel map's sampler.
    probabilities: Option<toml::Table>,
    shape: Option<Vec<i64>>,
    symmetry: Option<String>,
    uniform_rows: Option<bool>,
    mean_run: Option<f64>,
}

/// The keys a section type takes, in declaration order, as serde's derive lists them
/// (so the unknown-key message and the type cannot disagree).
fn fields_of<T: serde::de::DeserializeOwned>() -> &'static [&'static str] {
    use serde::de::{Error as _, Visitor, value::Error};
    struct Probe<'a>(&'a mut &'static [&'static str]);
    impl<'de> serde::Deserializer<'de> for Probe<'_> {
        type Error = Error;
        fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Error> {
            Err(Error::custom("not a struct"))
        }
        fn deserialize_struct<V: Visitor<'de>>(
            self,
            _: &'static str,
            fields: &'static [&'static str],
            _: V,
        ) -> Result<V::Value, Error> {
            *self.0 = fields;
            Err(Error::custom("fields taken"))
        }
        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
            option unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier ignored_any
        }
    }
    let mut fields: &'static [&'static str] = &[];
    let _ = T::deserialize(Probe(&mut fields));
    fields
}

/// Reads section `t` (named `ctx` in messages) into its type: an unknown key is named
/// with the keys the type takes, a value of the wrong type by `bad(key, value)` (serde's
/// own message names the type it wanted but not the key, nor what is allowed).
fn section<T: serde::de::DeserializeOwned>(
    t: &toml::Table,
    ctx: &str,
    bad: impl Fn(&str, &toml::Value) -> String,
) -> Result<T, String> {
    check_keys(t, ctx, fields_of::<T>())?;
    t.clone().try_into::<T>().map_err(|e| {
        // Every field is optional, so the key whose value alone fails is the wrong one.
        let alone = |k: &String, v: &toml::Value| toml::Table::from_iter([(k.clone(), v.clone())]).try_into::<T>();
        t.iter().find(|(k, v)| alone(k, v).is_err()).map_or_else(|| format!("[{ctx}]: {e}"), |(k, v)| bad(k, v))
    })
}

/// A section that must be a table, or `missing` (a value of another type in its place
/// is as good as none).
fn section_table<'a>(root: &'a toml::Table, name: &str, missing: &str) -> Result<&'a toml::Table, String> {
    root.get(name).and_then(|v| v.as_table()).ok_or_else(|| missing.to_string())
}

/// An integer key that must lie in [1, max]: `default` where it is absent.
fn bounded(v: Option<i64>, key: &str, default: Option<i64>, max: i64) -> Result<i64, String> {
    bounded_in(v, key, default, 1, max)
}

/// An integer key in [min, max]; every message states that range.
fn bounded_in(v: Option<i64>, key: &str, default: Option<i64>, min: i64, max: i64) -> Result<i64, String> {
    let v = v.or(default).ok_or_else(|| format!("missing key `{key}`"))?;
    if v < min || v > max {
        return Err(format!("key `{key}`: value {v} is out of range; allowed [{min}, {max}]"));
    }
    Ok(v)
}

/// The message of an integer key in [1, max] given a value of another type.
fn not_integer(key: &str, v: &toml::Value, max: i64) -> String {
    not_integer_in(key, v, 1, max)
}

fn not_integer_in(key: &str, v: &toml::Value, min: i64, max: i64) -> String {
    format!("key `{key}`: expected an integer, found `{v}`; allowed [{min}, {max}]")
}

impl Campaign {
    /// Parses a campaign text that needs no file beside it (a dataset's campaign.toml).
    pub fn parse(text: &str) -> Result<Self, String> {
        Self::parse_at(text, None)
    }

    /// Parses a campaign file in folder `dir`: a design table's path is read from there
    /// and its rows become part of the campaign text (`table::inline_section`).
    pub fn parse_at(text: &str, dir: Option<&Path>) -> Result<Self, String> {
        let root: toml::Table = crate::params::parse_toml(text)?;
        check_keys(&root, "campaign file", &["campaign", "fixed", "sample", "outputs", "split", "table"])?;
        let names: Vec<&str> = scene::registry().iter().map(|s| s.name()).collect();
        let c: CampaignSection =
            section(section_table(&root, "campaign", "missing section [campaign]")?, "campaign", |k, v| match k {
                "scene" => format!(
                    "key `campaign.scene`: expected a scene name string, found {} `{v}`; scenes: {}",
                    v.type_str(),
                    names.join(", ")
                ),
                "samples" => not_integer("campaign.samples", v, MAX_SAMPLES),
                "shard_rows" | "row_group_rows" => not_integer(&format!("campaign.{k}"), v, 1_000_000),
                "max_steps" => not_integer("campaign.max_steps", v, crate::budget::MAX_STEPS_LIMIT as i64),
                "seed" => format!("key `campaign.seed`: value `{v}` must be a non-negative integer"),
                "design" => {
                    format!("key `campaign.design`: value {v} is not allowed; allowed one of iid, lhs, sobol, table")
                }
                "max_sample_seconds" => format!(
                    "key `campaign.max_sample_seconds`: value `{v}` is out of range; allowed (0, {:e}] s",
                    crate::budget::MAX_SECONDS_LIMIT
                ),
                "table" => format!(
                    "key `campaign.table`: expected the path of the CSV or Parquet file of designs, found {} `{v}`",
                    v.type_str()
                ),
                "table_keys" => "key `campaign.table_keys`: expected a list of parameter keys".to_string(),
                _ => format!("key `campaign.{k}`: expected a string, found {} `{v}`", v.type_str()),
            })?;
        let name = c.scene.as_deref().ok_or("missing key `campaign.scene`")?;
        let scene = scene::find(name)
            .ok_or_else(|| format!("key `campaign.scene`: unknown scene \"{name}\"; scenes: {}", names.join(", ")))?;
        let specs = scene.specs();
        let design_s = c.design.as_deref().unwrap_or("sobol");
        let design = Design::parse(design_s).ok_or_else(|| {
            format!("key `campaign.design`: value \"{design_s}\" is not allowed; allowed one of iid, lhs, sobol, table")
        })?;
        // A table gives the sample count by its rows.
        let samples = if design == Design::Table && c.samples.is_none() {
            0
        } else {
            bounded(c.samples, "campaign.samples", None, MAX_SAMPLES)? as u64
        };
        let seed = c.seed.ok_or("missing key `campaign.seed`")?;
        let seed = u64::try_from(seed)
            .map_err(|_| format!("key `campaign.seed`: value `{seed}` must be a non-negative integer"))?;
        if design == Design::Sobol && samples > u32::MAX as u64 {
            return Err(format!("key `campaign.samples`: {samples} exceeds the Sobol design's 2^32 points"));
        }
        let shard_rows = bounded(c.shard_rows, "campaign.shard_rows", Some(256), 1_000_000)? as u64;
        let row_group_rows = bounded(c.row_group_rows, "campaign.row_group_rows", Some(64), 1_000_000)? as usize;
        let mut budget = crate::budget::Limits::new("campaign.max_steps", "campaign.max_sample_seconds");
        let max = crate::budget::MAX_STEPS_LIMIT as i64;
        budget.max_steps = bounded(c.max_steps, "campaign.max_steps", Some(budget.max_steps as i64), max)? as u64;
        if let Some(x) = c.max_sample_seconds {
            let top = crate::budget::MAX_SECONDS_LIMIT;
            if !(x > 0.0 && x <= top) {
                let v = root
                    .get("campaign")
                    .and_then(|c| c.get("max_sample_seconds"))
                    .map_or(x.to_string(), |v| v.to_string());
                return Err(format!(
                    "key `campaign.max_sample_seconds`: value `{v}` is out of range; allowed (0, {top:e}] s"
                ));
            }
            budget.max_seconds = x;
        }

        let empty = toml::Table::new();
        let fixed = match root.get("fixed") {
            Some(v) => v.as_table().ok_or("key `fixed`: expected a [fixed] section")?,
            None => &empty,
        };
        // The preset sets the numerical knobs; [fixed] overrides any of them.
        // A tolerance instead of a preset name chooses the cheapest measured setting.
        let (fidelity, choice) = match &c.fidelity {
            Some(toml::Value::Table(t)) => {
                let ch = super::levels::choose_from(scene.as_ref(), t)?;
                (ch.preset, Some(ch))
            }
            Some(v) => (
                scene::Fidelity::parse("campaign.fidelity", v)
                    .map_err(|e| format!("{e}, or a tolerance: {{ tolerance = 1e-3, output = \"headline\" }}"))?,
                None,
            ),
            None => (scene::Fidelity::Standard, None),
        };
        let mut preset = Params::defaults(&specs);
        scene::apply_preset(scene.as_ref(), fidelity, &mut preset)?;
        if let Some((k, v)) = choice.as_ref().and_then(|ch| ch.knob.clone()) {
            preset.set(&specs, &k, v).map_err(|e| format!("key `campaign.fidelity`: chosen {k}: {e}"))?;
        }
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
                sampled.push(Sampled { key: key.clone(), dist: parse_dist(spec, def, &base)?, spec: spec.clone() });
            }
        }
        let dims: usize = sampled.iter().map(|s| s.dist.dims()).sum();
        if design == Design::Sobol && dims > sobol_burley::NUM_DIMENSIONS as usize {
            return Err(format!(
                "key `campaign.design`: sobol supports at most {} design dimensions (one per sampled scalar and per free voxel), this campaign has {dims}; use lhs or iid",
                sobol_burley::NUM_DIMENSIONS,
            ));
        }
        let table = if design == Design::Table {
            if !sampled.is_empty() {
                return Err("[sample]: a table design takes every varied key from its table; allowed: no [sample] sections with design = \"table\"".into());
            }
            let Some(inline) = root.get("table") else {
                let path = c.table.as_deref().ok_or(
                    "missing key `campaign.table` (the CSV or Parquet file of designs, one row per sample) for design = \"table\"",
                )?;
                let dir = dir.ok_or_else(|| {
                    format!("key `campaign.table`: the rows of \"{path}\" are not in the campaign text and there is no folder to read it from")
                })?;
                let (header, cells, sha) = super::table::read_file(dir, path, &specs, &base)?;
                let full = format!("{text}{}", super::table::inline_section(path, &sha, &header, &cells));
                return Self::parse_at(&full, None);
            };
            Some(parse_inline_table(inline, &specs, c.table_keys.as_deref(), name)?)
        } else {
            if root.contains_key("table") || c.table.is_some() {
                return Err(format!(
                    "key `campaign.table`: only for design = \"table\", found design = \"{design_s}\""
                ));
            }
            None
        };
        let samples = match &table {
            Some(t) if samples == 0 => t.rows.len() as u64,
            Some(t) if samples != t.rows.len() as u64 => {
                return Err(format!(
                    "key `campaign.samples`: value {samples}, but the table has {} rows; allowed: the row count, or leave it out",
                    t.rows.len()
                ));
            }
            _ => samples,
        };
        if let Some(t) = &table {
            if let Some(k) = t.keys.iter().find(|k| fixed_keys_of(fixed).contains(k)) {
                return Err(format!(
                    "key `fixed.{k}`: also a column of the table; allowed: a parameter is either fixed or in the table"
                ));
            }
            for r in 0..t.rows.len() {
                let p = t.params(&base, r as u64)?;
                p.check_shapes(&specs).map_err(|e| format!("key `campaign.table`: row {r}: {e}"))?;
            }
        } else if sampled.is_empty() {
            return Err("no sampled parameters: add at least one [sample.\"section.key\"] table".into());
        }
        {
            // Sampled maps are checked by their sampler's shape, table rows above; the fixed ones here.
            let mut fixed_only = base.clone();
            let table_keys = table.as_ref().map_or(&[][..], |t| &t.keys[..]);
            for key in sampled.iter().map(|s| &s.key).chain(table_keys) {
                match fixed_only.values.get_mut(key) {
                    Some(Value::TextList(v)) => v.clear(),
                    Some(Value::RealList(v)) => v.clear(),
                    _ => {}
                }
            }
            fixed_only.check_shapes(&specs).map_err(|e| format!("[fixed]: {e}"))?;
        }
        // The shape of a voxel map is the same in every row (fixed-size columns).
        for spec in &specs {
            let Some(keys) = spec.grid_shape() else { continue };
            let varied = |k: &str| {
                sampled.iter().any(|s| s.key == k) || table.as_ref().is_some_and(|t| t.keys.iter().any(|x| x == k))
            };
            if let Some(k) = keys.iter().find(|k| !k.is_empty() && varied(k)) {
                return Err(format!(
                    "key `{k}`: sets the shape of `{}`, which must be the same in every row; allowed: set it in [fixed]",
                    spec.key
                ));
            }
        }
        check_plan(scene.as_ref(), &base, &sampled, &specs, &budget, table.is_some())?;

        let decl = scene.outputs();
        if decl.scalars.is_empty() && decl.curves.is_empty() && scene.arrays().is_empty() {
            return Err(format!("key `campaign.scene`: scene {name} declares no dataset outputs"));
        }
        let o: OutputsSection =
            section(section_table(&root, "outputs", "missing section [outputs]")?, "outputs", |k, _| match k {
                "curves" => "key `outputs.curves`: expected a list of { name, columns, points } tables".to_string(),
                "fields" => "key `outputs.fields`: expected a list of { name, snapshot } tables".to_string(),
                _ => format!("key `outputs.{k}`: expected a list of names"),
            })?;
        let mut scalars = Vec::new();
        for s in o.scalars.unwrap_or_default() {
            if !decl.scalars.contains(&s.as_str()) {
                return Err(format!(
                    "key `outputs.scalars`: scene {name} has no scalar \"{s}\"; available: {}",
                    decl.scalars.join(", ")
                ));
            }
            scalars.push(s);
        }
        let mut curves = Vec::new();
        for c in o.curves.unwrap_or_default() {
            let t = c.as_table().ok_or("key `outputs.curves`: expected { name, columns, points } tables")?;
            let t: CurveSection = section(t, "outputs.curves", |k, v| match k {
                "name" => "key `outputs.curves.name`: expected a string".to_string(),
                "columns" => "key `outputs.curves.columns`: expected a list of column names".to_string(),
                _ => not_integer_in("outputs.curves.points", v, 2, 100_000),
            })?;
            let cname = t.name.ok_or("missing key `outputs.curves.name`")?;
            let Some((_, cols)) = decl.curves.iter().find(|(n, _)| *n == cname) else {
                let avail: Vec<&str> = decl.curves.iter().map(|c| c.0).collect();
                return Err(format!(
                    "key `outputs.curves.name`: scene {name} has no curve \"{cname}\"; available: {}",
                    avail.join(", ")
                ));
            };
            let columns = match t.columns {
                None => cols.iter().map(|c| c.to_string()).collect(),
                Some(columns) => {
                    if let Some(x) = columns.iter().find(|x| !cols.contains(&x.as_str())) {
                        return Err(format!(
                            "key `outputs.curves.columns`: curve {cname} has no column \"{x}\"; available: {}",
                            cols.join(", ")
                        ));
                    }
                    columns
                }
            };
            // A resampled curve needs both ends.
            let points = bounded_in(t.points, "outputs.curves.points", Some(32), 2, 100_000)? as usize;
            curves.push(CurveOut { name: cname, columns, points });
        }
        let mut field_defs = Vec::new();
        for f in o.fields.unwrap_or_default() {
            let t = f.as_table().ok_or("key `outputs.fields`: expected { name, snapshot } tables")?;
            let t: FieldSection = section(t, "outputs.fields", |k, v| match k {
                "name" => "key `outputs.fields.name`: expected a string".to_string(),
                _ => format!("key `outputs.fields.snapshot`: expected an integer, found `{v}`"),
            })?;
            let fname = t.name.ok_or("missing key `outputs.fields.name`")?;
            field_defs.push((fname, t.snapshot.unwrap_or(-1)));
        }
        let mut arrays = Vec::new();
        if let Some(arr) = o.arrays {
            let decls = scene.arrays();
            let avail: Vec<&str> = decls.iter().map(|d| d.name).collect();
            for a in &arr {
                let decl = decls.iter().find(|d| d.name == a.as_str()).ok_or_else(|| {
                    format!(
                        "key `outputs.arrays`: scene {name} has no array \"{a}\"; available: {}",
                        if avail.is_empty() { "none".to_string() } else { avail.join(", ") }
                    )
                })?;
                let varied = |k: &str| {
                    sampled.iter().any(|s| s.key == k) || table.as_ref().is_some_and(|t| t.keys.iter().any(|x| x == k))
                };
                if let Some(k) = decl.shape_keys.iter().find(|k| varied(k)) {
                    return Err(format!(
                        "key `{k}`: sets the shape of the stored array `{a}`, which must be the same in every row; allowed: set it in [fixed]"
                    ));
                }
                arrays.push(ArrayField { shape: (decl.shape)(&base), decl: decl.clone() });
            }
        }
        if scalars.is_empty() && curves.is_empty() && field_defs.is_empty() && arrays.is_empty() {
            return Err("[outputs]: store at least one scalar, curve, field or array".into());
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
            let out_of_range =
                |k: &str, v: &toml::Value| format!("key `split.{k}`: value `{v}` is out of range; allowed [0, 1]");
            let s: SplitSection = section(t, "split", out_of_range)?;
            for (i, (k, x)) in [("train", s.train), ("val", s.val), ("test", s.test)].into_iter().enumerate() {
                let Some(x) = x else { continue };
                if !(0.0..=1.0).contains(&x) {
                    return Err(t.get(k).map_or_else(
                        || format!("key `split.{k}`: value {x} is out of range; allowed [0, 1]"),
                        |v| out_of_range(k, v),
                    ));
                }
                split[i] = x;
            }
            let sum: f64 = split.iter().sum();
            if (sum - 1.0).abs() > 1e-9 {
                return Err(format!("[split]: fractions sum to {sum}; allowed: they must sum to 1"));
            }
        }
        let fixed_keys = fixed_keys_of(fixed);
        let pinned = |k: &str| {
            fixed_keys.iter().any(|x| x == k)
                || sampled.iter().any(|s| s.key == k)
                || table.as_ref().is_some_and(|t| t.keys.iter().any(|x| x == k))
        };
        let mut fidelity = scene::FidelityUse::new(scene.as_ref(), fidelity, &base, pinned);
        if let Some(ch) = choice {
            let set: Vec<String> = super::levels::knobs_of(scene.as_ref()).into_iter().filter(|k| pinned(k)).collect();
            if !set.is_empty() {
                return Err(format!(
                    "key `campaign.fidelity`: a tolerance chooses the numerical knobs itself, but the campaign sets {} \
                     (the measured errors would not hold); remove {} or give a preset name instead",
                    set.join(", "),
                    if set.len() == 1 { "it" } else { "them" }
                ));
            }
            if let Some((k, _)) = &ch.knob {
                let v = base.values.get(k.as_str()).map_or(serde_json::Value::Null, |v| v.to_json());
                fidelity.knobs.insert(k.clone(), v);
            }
            fidelity.chosen = Some(serde_json::to_value(&ch).map_err(|e| e.to_string())?);
        }
        let campaign = Self {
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
            arrays,
            split,
            shard_text: shard_text(text, &root)?,
            sha256: super::manifest::sha256_hex(text.as_bytes()),
            identity: super::manifest::campaign_identity(text)?,
            table,
            text: text.to_string(),
            budget,
        };
        // Every row of a table is known now: a row the scene refuses is bad input.
        if campaign.table.is_some() {
            for i in 0..campaign.samples {
                let p = campaign.params_of(i)?;
                campaign.scene.check(&p).map_err(|e| format!("[table] row {i}: {e}"))?;
            }
        }
        Ok(campaign)
    }

    /// The scene parameters of sample `index` (design coordinates through each
    /// distribution's quantile function).
    pub fn params_of(&self, index: u64) -> Result<Params, String> {
        if let Some(t) = &self.table {
            return t.params(&self.base, index);
        }
        let dims = self.sampled.iter().map(|s| s.dist.dims()).sum();
        let u = super::design::coordinates(self.design, self.seed, index, self.samples, dims);
        let mut p = self.base.clone();
        let mut at = 0;
        for s in &self.sampled {
            let spec = &s.spec;
            let d = s.dist.dims();
            // Structured samplers draw beyond their coordinates from their own stream.
            let mut rng = None;
            let mut next = || {
                super::design::unit(
                    rng.get_or_insert_with(|| super::design::stream(self.seed, index, &format!("map:{}", s.key))),
                )
            };
            let v = match s.dist.draw(&u[at..at + d], &mut next) {
                Draw::Real(x) => match spec.kind {
                    Kind::Integer { .. } => Value::Integer(x.round() as i64),
                    _ => Value::Real(x),
                },
                Draw::Value(v) => spec.read(&v)?,
                Draw::Codes(rows) => Value::TextList(rows),
                Draw::Reals(v) => Value::RealList(v),
            };
            at += d;
            p.values.insert(s.key.clone(), v);
        }
        Ok(p)
    }

    /// The declaration of `key` (a sampled one's is also `Sampled::spec`).
    pub fn spec(&self, key: &str) -> Result<&Spec, ParamError> {
        self.specs.iter().find(|s| s.key == key).ok_or_else(|| ParamError::Undeclared { key: key.to_string() })
    }

    pub fn n_shards(&self) -> u64 {
        self.samples.div_ceil(self.shard_rows)
    }

    /// Voxels in the map or per-voxel list `spec` (its shape keys cannot be sampled).
    pub fn grid_len(&self, spec: &Spec) -> usize {
        spec.grid_shape().map_or(0, |k| {
            let (r, c) = self.base.grid_dims(k);
            (r * c).max(0) as usize
        })
    }

    /// Whether `key` varies between rows (sampled, or a column of the design table).
    pub fn is_sampled(&self, key: &str) -> bool {
        self.sampled.iter().any(|s| s.key == key)
            || self.table.as_ref().is_some_and(|t| t.keys.iter().any(|k| k == key))
    }
}

/// Refuses a campaign some of whose samples would need more steps than the budget allows
/// before they start (scene::plan), or would fail the scene's own input check: the fixed
/// parameters, then each sampled parameter at both ends of its distribution with the
/// others at mid-range (a voxel map or per-voxel list at the corners of its box).
fn check_plan(
    scene: &dyn scene::Scene,
    base: &Params,
    sampled: &[Sampled],
    specs: &[Spec],
    budget: &crate::budget::Limits,
    tabled: bool,
) -> Result<(), String> {
    let at = |s: &Sampled, u: f64| -> Option<Value> {
        let spec = specs.iter().find(|p| p.key == s.key)?;
        Some(match s.dist.quantile(u) {
            Draw::Real(x) => match spec.kind {
                Kind::Integer { .. } => Value::Integer(x.round() as i64),
                _ => Value::Real(x),
            },
            Draw::Value(v) => spec.read(&v).ok()?,
            Draw::Codes(rows) => Value::TextList(rows),
            Draw::Reals(v) => Value::RealList(v),
        })
    };
    let ends = |others: &Params, check: &dyn Fn(&Params) -> Result<(), String>| -> Result<(), String> {
        for s in sampled {
            for (u, end) in [(0.0, "low"), (1.0, "high")] {
                let Some(v) = at(s, u) else { continue };
                let mut p = others.clone();
                p.values.insert(s.key.clone(), v);
                check(&p).map_err(|e| format!("[sample.\"{}\"] at its {end} end: {e}", s.key))?;
            }
        }
        Ok(())
    };
    // Step counts follow from scalars: each sampled key varies alone from the fixed values.
    let plan = |p: &Params| scene::plan::check(p, budget);
    plan(base).map_err(|e| format!("[fixed]: {e}"))?;
    ends(base, &plan)?;
    // A table's rows are each checked once the campaign is built (the fixed parameters
    // alone may hold default maps of another shape than the rows').
    if tabled {
        return Ok(());
    }
    // The scene's check also reads maps, whose defaults need not fit the campaign's
    // shape: the other sampled keys sit at mid-range.
    let mut mid = base.clone();
    for s in sampled {
        if let Some(v) = at(s, 0.5) {
            mid.values.insert(s.key.clone(), v);
        }
    }
    let label = if sampled.is_empty() { "[fixed]" } else { "[fixed] (sampled keys at mid-range)" };
    scene.check(&mid).map_err(|e| format!("{label}: {e}"))?;
    ends(&mid, &|p| scene.check(p))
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

/// The campaign text a shard records: the text itself, or without its `[table]` section
/// (re-written from the parsed TOML, comments dropped) and with a line naming the
/// section's SHA-256; the whole text stays in the folder's campaign.toml.
fn shard_text(text: &str, root: &toml::Table) -> Result<String, String> {
    let Some(table) = root.get("table") else { return Ok(text.to_string()) };
    let rows = table.get("rows").and_then(|r| r.as_array()).map_or(0, |r| r.len());
    let sha = super::manifest::sha256_hex(toml::to_string(table).map_err(|e| e.to_string())?.as_bytes());
    let mut rest = root.clone();
    rest.remove("table");
    Ok(format!(
        "# The [table] section ({rows} rows, SHA-256 {sha} of the section) is in the dataset's campaign.toml.\n{}",
        toml::to_string(&rest).map_err(|e| e.to_string())?
    ))
}

fn fixed_keys_of(fixed: &toml::Table) -> Vec<String> {
    crate::params::table_keys(fixed)
}

/// The `[table]` section: `columns` and `rows` of cell strings; `only` the keys
/// `campaign.table_keys` picks.
fn parse_inline_table(
    v: &toml::Value,
    specs: &[Spec],
    only: Option<&[String]>,
    scene: &str,
) -> Result<super::table::DesignTable, String> {
    let t = v.as_table().ok_or("key `table`: expected a [table] section with `columns` and `rows`")?;
    let t: TableSection = section(t, "table", |k, v| match (k, v.as_array()) {
        ("rows", None) => "key `table.rows`: expected a list of rows".to_string(),
        _ => format!("key `table.{k}`: expected a list of strings"),
    })?;
    let header = t.columns.ok_or("missing key `table.columns`")?;
    let rows = t.rows.ok_or("missing key `table.rows`")?;
    super::table::parse_rows(&header, &rows, specs, only, scene)
}

/// Value `k` of `def` as the campaign file writes it (for messages).
fn shown(def: &toml::Table, k: &str) -> String {
    def.get(k).map_or_else(String::new, |v| v.to_string())
}

fn real_bound(spec: &Spec, v: Option<&toml::Value>, name: &str) -> Result<f64, String> {
    let ctx = format!("sample.\"{}\".{name}", spec.key);
    let v = v.ok_or_else(|| format!("missing key `{ctx}`"))?;
    match spec.read(v).map_err(|e| e.replace(&format!("key `{}`", spec.key), &format!("key `{ctx}`")))? {
        Value::Real(x) => Ok(x),
        Value::Integer(i) => Ok(i as f64),
        _ => Err(format!("key `{ctx}`: expected a number")),
    }
}

/// Samplers of a voxel map: `categorical_grid` (every free voxel its own draw) and
/// `categorical_runs` (runs along x with a mean length).
fn parse_map_dist(spec: &Spec, alphabet: &str, def: &toml::Table, base: &Params) -> Result<Distribution, String> {
    use super::design::{Letters, Symmetry};
    let key = spec.key;
    let ctx = format!("sample.\"{key}\"");
    let dist = def.get("dist").and_then(|v| v.as_str()).unwrap_or("");
    let allowed: &[&str] = match dist {
        "categorical_grid" => &["dist", "probabilities", "shape", "symmetry", "uniform_rows"],
        "categorical_runs" => &["dist", "probabilities", "shape", "symmetry", "mean_run"],
        _ => {
            return Err(format!(
                "key `{ctx}.dist`: value \"{dist}\" is not allowed for the voxel map `{key}`; allowed one of categorical_grid, categorical_runs"
            ));
        }
    };
    check_keys(def, &ctx, allowed)?;
    let Some([rk, ck]) = spec.grid_shape() else { return Err(format!("key `{key}` is not a voxel map")) };
    let (rows, cols) = (base.integer(rk) as usize, base.integer(ck) as usize);
    let shape_error = |v: &dyn std::fmt::Display| {
        format!(
            "key `{ctx}.shape`: value `{v}` does not match the scene's map ({rk} = {rows}, {ck} = {cols}); allowed [{rows}, {cols}]"
        )
    };
    let mean_run_error = |v: &dyn std::fmt::Display| {
        format!("key `{ctx}.mean_run`: value `{v}` is out of range; allowed [1, {cols}] voxels")
    };
    let s: SampleSection = section(def, &ctx, |k, v| match k {
        "shape" => shape_error(v),
        "probabilities" => {
            format!("key `{ctx}.probabilities`: expected a table of letter = probability, e.g. {{ x = 0.5, p = 0.5 }}")
        }
        "symmetry" => {
            format!("key `{ctx}.symmetry`: value `{v}` is not allowed; allowed one of none, thickness, length")
        }
        "uniform_rows" => format!("key `{ctx}.uniform_rows`: value `{v}`; allowed true or false"),
        "mean_run" => mean_run_error(v),
        _ => format!("key `{ctx}.{k}`: value `{v}` is not allowed"),
    })?;
    if let Some(shape) = &s.shape
        && shape[..] != [rows as i64, cols as i64]
    {
        return Err(shape_error(&shown(def, "shape")));
    }
    let pv = s.probabilities.as_ref().ok_or_else(|| format!("missing key `{ctx}.probabilities`"))?;
    let mut letters = Vec::new();
    let mut probs = Vec::new();
    for (letter, p) in pv {
        let ch = letter.chars().next().filter(|c| letter.chars().count() == 1 && alphabet.contains(*c)).ok_or_else(
            || format!("key `{ctx}.probabilities.{letter}`: not a letter of the alphabet \"{alphabet}\""),
        )?;
        let x = p.as_float().or_else(|| p.as_integer().map(|i| i as f64)).filter(|x| (0.0..=1.0).contains(x));
        let x = x.ok_or_else(|| {
            format!("key `{ctx}.probabilities.{letter}`: value `{p}` is out of range; allowed [0, 1]")
        })?;
        letters.push(ch);
        probs.push(x);
    }
    let sum: f64 = probs.iter().sum();
    if (sum - 1.0).abs() > 1e-9 {
        return Err(format!("key `{ctx}.probabilities`: the probabilities sum to {sum}; allowed: they must sum to 1"));
    }
    let symmetry = match s.symmetry.as_deref() {
        None | Some("none") => Symmetry::None,
        Some("thickness") => Symmetry::Thickness,
        Some("length") => Symmetry::Length,
        Some(other) => {
            return Err(format!(
                "key `{ctx}.symmetry`: value `\"{other}\"` is not allowed; allowed one of none, thickness, length"
            ));
        }
    };
    let letters = Letters { letters, probs };
    if dist == "categorical_grid" {
        let uniform_rows = s.uniform_rows.unwrap_or(false);
        return Ok(Distribution::CategoricalGrid { letters, rows, cols, symmetry, uniform_rows });
    }
    let mean_run = s.mean_run.ok_or_else(|| format!("missing key `{ctx}.mean_run`"))?;
    if !(mean_run >= 1.0 && mean_run <= cols as f64) {
        return Err(mean_run_error(&shown(def, "mean_run")));
    }
    Ok(Distribution::CategoricalRuns { letters, rows, cols, mean_run, symmetry })
}

fn parse_dist(spec: &Spec, def: &toml::Table, base: &Params) -> Result<Distribution, String> {
    let key = spec.key;
    match spec.kind {
        Kind::Codes { alphabet, .. } => return parse_map_dist(spec, alphabet, def, base),
        Kind::RealGrid { unit, min, max, .. } => {
            let ctx = format!("sample.\"{key}\"");
            if def.get("dist").and_then(|v| v.as_str()) != Some("per_voxel") {
                return Err(format!(
                    "key `{ctx}.dist`: `{key}` holds one value per voxel; allowed \"per_voxel\" with `element` = a distribution of one voxel's value"
                ));
            }
            check_keys(def, &ctx, &["dist", "element"])?;
            let s: SampleSection = section(def, &ctx, |_, _| {
                format!("key `{ctx}.element`: expected a table such as {{ dist = \"uniform\", low = …, high = … }}")
            })?;
            let el = s.element.as_ref().ok_or_else(|| format!("missing key `{ctx}.element`"))?;
            let one =
                Spec { kind: Kind::Real { unit, min, max, open: false }, default: Value::Real(min), ..spec.clone() };
            let element = parse_dist(&one, el, base).map_err(|e| e.replace(&ctx, &format!("{ctx}.element")))?;
            if !matches!(
                element,
                Distribution::Uniform { .. }
                    | Distribution::LogUniform { .. }
                    | Distribution::TruncatedNormal { .. }
                    | Distribution::Grid { .. }
            ) {
                return Err(format!(
                    "key `{ctx}.element.dist`: allowed one of uniform, log_uniform, truncated_normal, grid"
                ));
            }
            return Ok(Distribution::PerVoxel {
                element: Box::new(element),
                len: spec.grid_shape().map_or(0, |k| {
                    let (r, c) = base.grid_dims(k);
                    (r * c) as usize
                }),
            });
        }
        _ => {}
    }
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
    let ctx = format!("sample.\"{key}\"");
    check_keys(def, &ctx, allowed)?;
    let std_error = |v: &dyn std::fmt::Display| {
        format!("key `{ctx}.std`: value `{v}` must be a positive number in {}", spec.unit().si())
    };
    let n_error = |v: &dyn std::fmt::Display| {
        format!("key `{ctx}.n`: value `{v}` is out of range; allowed integer in [1, 1000000]")
    };
    let s: SampleSection = section(def, &ctx, |k, v| match k {
        "std" => std_error(v),
        "n" => n_error(v),
        "values" => format!("key `{ctx}.values`: expected a non-empty list"),
        _ => format!("key `{ctx}.{k}`: value `{v}` is not allowed"),
    })?;
    let real_kind = matches!(spec.kind, Kind::Real { .. });
    if matches!(dist, "uniform" | "log_uniform" | "truncated_normal" | "grid") && !real_kind {
        return Err(format!(
            "key `sample.\"{key}\".dist`: \"{dist}\" needs a real parameter; `{key}` is {}",
            spec.range()
        ));
    }
    let bounds = |s: &SampleSection| -> Result<(f64, f64), String> {
        let (lo, hi) = (real_bound(spec, s.low.as_ref(), "low")?, real_bound(spec, s.high.as_ref(), "high")?);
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
            let (low, high) = bounds(&s)?;
            Distribution::Uniform { low, high }
        }
        "log_uniform" => {
            let (low, high) = bounds(&s)?;
            if low <= 0.0 {
                return Err(format!(
                    "key `sample.\"{key}\".low`: value {low} must be > 0 for log_uniform; allowed (0, high)"
                ));
            }
            Distribution::LogUniform { low, high }
        }
        "truncated_normal" => {
            let (low, high) = bounds(&s)?;
            let mean = real_bound(spec, s.mean.as_ref(), "mean")?;
            // A spread has no offset (°C vs K), so it is a plain number in the
            // parameter's SI unit.
            let std = s.std.ok_or_else(|| format!("missing key `sample.\"{key}\".std`"))?;
            if !(std > 0.0 && std.is_finite()) {
                return Err(std_error(&shown(def, "std")));
            }
            Distribution::TruncatedNormal { mean, std, low, high }
        }
        "grid" => {
            let (low, high) = bounds(&s)?;
            let n =
                s.n.ok_or_else(|| format!("missing key `sample.\"{key}\".n` (grid points, integer in [1, 1000000])"))?;
            if !(1..=1_000_000).contains(&n) {
                return Err(n_error(&n));
            }
            let n = n as usize;
            Distribution::Grid { low, high, n }
        }
        "integer" => {
            if !matches!(spec.kind, Kind::Integer { .. }) {
                return Err(format!(
                    "key `sample.\"{key}\".dist`: \"integer\" needs an integer parameter; `{key}` is {}",
                    spec.range()
                ));
            }
            let int = |n: &str, v: Option<&toml::Value>| -> Result<i64, String> {
                let v = v.ok_or_else(|| format!("missing key `sample.\"{key}\".{n}`"))?;
                spec.read(v).map_err(|e| e.replace(&format!("key `{key}`"), &format!("key `sample.\"{key}\".{n}`")))?;
                v.as_integer().ok_or_else(|| format!("key `sample.\"{key}\".{n}`: expected an integer"))
            };
            let (low, high) = (int("low", s.low.as_ref())?, int("high", s.high.as_ref())?);
            if low > high {
                return Err(format!(
                    "key `sample.\"{key}\"`: inverted bounds low = {low} > high = {high}; allowed low ≤ high within {}",
                    spec.range()
                ));
            }
            Distribution::Integer { low, high }
        }
        _ => {
            let vals = s
                .values
                .as_ref()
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

/// Sample `index` of a campaign as the design gives it: what a row records about its
/// inputs and what the scene runs on.
#[derive(Clone, Debug)]
pub struct Sample {
    pub index: u64,
    /// The sample's own seed (its column; what `spot-check --seed` finds).
    pub seed: u64,
    /// "train", "val" or "test".
    pub split: &'static str,
    /// The scene parameters, or why the drawn values are not a valid sample.
    pub params: Result<Params, String>,
}

impl Campaign {
    /// Seed, split and parameters of sample `index` in one call (the design decides all
    /// three from the campaign seed and the index alone).
    pub fn sample(&self, index: u64) -> Sample {
        Sample {
            index,
            seed: super::design::sample_seed(self.seed, index),
            split: super::design::split(self.seed, index, self.split),
            params: self.params_of(index),
        }
    }
}
