//! Scenes: a declared parameter list, a forward simulation and named outputs.

pub mod lce;
pub mod photo;
pub mod plan;
pub mod units;

use crate::fe::mesh::Mesh;
use crate::fe::stepping::SolveReport;
use crate::params::{Params, Spec};
use std::collections::BTreeMap;

/// A named table: the scene's curves (x–y data, midline shapes, paths).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Curve {
    pub name: String,
    pub columns: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl Curve {
    pub fn new(name: &str, columns: &[&str]) -> Self {
        Self { name: name.into(), columns: columns.iter().map(|c| c.to_string()).collect(), rows: Vec::new() }
    }
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.columns.iter().position(|c| c == name)?;
        Some(self.rows.iter().map(|r| r[i]).collect())
    }
}

/// A state of the body for pictures and VTU files.
#[derive(Clone, Debug)]
pub struct Snapshot {
    pub label: String,
    /// The value of the scene's driving variable (e.g. bottom temperature, °C).
    pub at: f64,
    pub displacement: Vec<f64>,
    pub point_fields: Vec<(String, Vec<f64>)>,
    pub cell_fields: Vec<(String, Vec<f64>)>,
    /// The state in words for picture titles ("T_B/T_NI = 1.25"); the label when empty.
    pub caption: String,
}

impl Snapshot {
    pub fn captioned(mut self, caption: impl Into<String>) -> Self {
        self.caption = caption.into();
        self
    }

    /// What picture titles call this state.
    pub fn caption(&self) -> &str {
        if self.caption.is_empty() { &self.label } else { &self.caption }
    }
}

/// Everything a scene run produces.
#[derive(Clone, Debug)]
pub struct SceneOutput {
    pub scalars: BTreeMap<String, f64>,
    pub curves: Vec<Curve>,
    pub mesh: Option<Mesh>,
    pub snapshots: Vec<Snapshot>,
    pub report: SolveReport,
    /// Name of the curve to plot first and the columns (x, y) that make its headline plot.
    pub plots: Vec<PlotSpec>,
    /// Fixed-shape outputs (shapes at several temperatures, curvature profiles).
    pub arrays: Vec<ArrayOut>,
}

/// A fixed-shape array output: `values` row-major over `shape`.
#[derive(Clone, Debug, PartialEq)]
pub struct ArrayOut {
    pub name: String,
    pub shape: Vec<usize>,
    pub values: Vec<f64>,
}

/// An array output a scene can put into a dataset: its shape follows from the parameters
/// (the keys it depends on cannot be sampled: `shape_keys`).
#[derive(Clone, Debug)]
pub struct ArrayDecl {
    pub name: &'static str,
    pub unit: &'static str,
    /// What each dimension runs over, e.g. "temperature, s, (x, y)".
    pub axes: &'static str,
    pub doc: &'static str,
    pub shape: fn(&Params) -> Vec<usize>,
    pub shape_keys: &'static [&'static str],
}

impl SceneOutput {
    /// The output of a run that could not finish: no values, the report says why.
    pub fn failed(report: SolveReport) -> Self {
        Self {
            scalars: BTreeMap::new(),
            curves: Vec::new(),
            mesh: None,
            snapshots: Vec::new(),
            report,
            plots: Vec::new(),
            arrays: Vec::new(),
        }
    }
}

#[derive(Clone, Debug)]
pub struct PlotSpec {
    pub file: String,
    pub title: String,
    pub curve: String,
    pub x: String,
    /// Columns drawn as separate series against `x`.
    pub y: Vec<String>,
    /// Draw as a shape (equal aspect, x/y pairs) rather than a graph.
    pub shape: bool,
    /// What the axes show; the stored columns are multiplied by their `scale`.
    pub x_axis: Quantity,
    pub y_axis: Quantity,
    /// The series in words, one per `y` column (per x/y pair of a shape); the column
    /// names where missing.
    pub legend: Vec<String>,
}

/// What an axis or colour bar of a picture shows: the quantity in words, the unit it is
/// drawn in and the factor from the stored (SI) value to that unit, so a scene can keep
/// its columns in metres and still draw a millimetre-sized part in mm.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Quantity {
    pub name: String,
    pub unit: String,
    pub scale: f64,
}

impl Quantity {
    pub fn new(name: &str, unit: &str) -> Self {
        Self { name: name.into(), unit: unit.into(), scale: 1.0 }
    }
    pub fn scaled(name: &str, unit: &str, scale: f64) -> Self {
        Self { name: name.into(), unit: unit.into(), scale }
    }
    /// A length stored in metres, drawn in millimetres.
    pub fn mm(name: &str) -> Self {
        Self::scaled(name, "mm", 1e3)
    }
    /// A ratio or other quantity of dimension one.
    pub fn ratio(name: &str) -> Self {
        Self::new(name, DIMENSIONLESS)
    }
    /// "bottom temperature T_B (°C)".
    pub fn label(&self) -> String {
        if self.unit.is_empty() { self.name.clone() } else { format!("{} ({})", self.name, self.unit) }
    }
}

pub use crate::params::DIMENSIONLESS;

/// The quantity of a snapshot field by its name (the names are also VTU and dataset
/// column names, so they stay short; pictures say what they are).
pub fn field_quantity(name: &str) -> Option<Quantity> {
    let q = match name {
        "T" => Quantity::new("temperature T", "°C"),
        "Q_eff" => Quantity::ratio("effective order Q_eff"),
        "G" => Quantity::scaled("shear modulus G", "MPa", 1e-6),
        "I" => Quantity::new("light intensity I", "W/m²"),
        "rho" => Quantity::ratio("degree of cure ρ"),
        "c_a_ratio" => Quantity::ratio("chain density c_a/c̄_a"),
        "G_ratio" => Quantity::ratio("stiffness G/Ḡ"),
        "layer" => Quantity::ratio("layer, from the bottom"),
        "u_x_over_delta_fc" => Quantity::ratio("displacement u_x/δ̄_fc"),
        "u_y_over_delta_fc" => Quantity::ratio("deflection −u_y/δ̄_fc"),
        _ => return None,
    };
    Some(q)
}

/// The outputs a scene can put into a dataset row: scalar names and, per curve, its
/// columns. Declared up front so a campaign's schema is known before any sample runs.
#[derive(Clone, Debug, Default)]
pub struct OutputDecl {
    pub scalars: Vec<&'static str>,
    pub curves: Vec<(&'static str, Vec<&'static str>)>,
}

/// Accuracy/cost presets. Each scene maps a level to the numerical knobs it sets (mesh,
/// element order, step sizes, integrator tolerances, light solver); a config's own keys
/// override the preset, so every knob stays reachable. `Standard` is the spec defaults.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Fidelity {
    Draft,
    Standard,
    Reference,
}

impl Fidelity {
    pub const ALL: [Fidelity; 3] = [Fidelity::Draft, Fidelity::Standard, Fidelity::Reference];
    pub fn name(self) -> &'static str {
        match self {
            Fidelity::Draft => "draft",
            Fidelity::Standard => "standard",
            Fidelity::Reference => "reference",
        }
    }
    /// Reads the value of key `key` ("fidelity", "campaign.fidelity", "--fidelity").
    pub fn parse(key: &str, v: &toml::Value) -> Result<Self, String> {
        let s = v.as_str().ok_or_else(|| {
            format!(
                "key `{key}`: expected a string, found {} `{v}`; allowed one of draft, standard, reference",
                v.type_str()
            )
        })?;
        Self::ALL.into_iter().find(|f| f.name() == s).ok_or_else(|| {
            format!("key `{key}`: value \"{s}\" is not allowed; allowed one of draft, standard, reference")
        })
    }
}

/// The knob values of one preset: (parameter key, TOML value as a config would write it).
pub type Preset = Vec<(&'static str, toml::Value)>;

/// The output a fidelity study judges a scene by.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Headline {
    Scalar(&'static str),
    /// Every column but the first of a curve, compared row by row.
    Curve(&'static str),
}

pub trait Scene: Sync {
    fn name(&self) -> &'static str;
    fn about(&self) -> &'static str;
    fn specs(&self) -> Vec<Spec>;
    /// Runs the scene; `Err` only for inputs that cannot be simulated (checked before any
    /// solve). A solver failure is an `Ok` output whose report carries the status.
    fn run(&self, params: &Params) -> Result<SceneOutput, String>;
    /// The input errors that the parameters alone decide, without solving anything; `run`
    /// makes the same checks. A campaign calls it before its first sample, so a design that
    /// would fail every row is refused with exit 2 instead.
    fn check(&self, params: &Params) -> Result<(), String> {
        let _ = params;
        Ok(())
    }
    /// Outputs available to datasets (empty: the scene cannot be used in a campaign).
    fn outputs(&self) -> OutputDecl {
        OutputDecl::default()
    }
    /// Array outputs available to datasets.
    fn arrays(&self) -> Vec<ArrayDecl> {
        Vec::new()
    }
    /// The knobs each fidelity level sets (empty for `Standard`: the defaults).
    fn preset(&self, level: Fidelity) -> Preset {
        let _ = level;
        Vec::new()
    }
    /// The output that fidelity studies and the default preset are judged by.
    fn headline(&self) -> Headline;
}

/// The preset a run asked for, the knobs of it that the input pinned itself (those keep
/// the input's value: a preset never overrides an explicit key) and the value every knob
/// of the preset has in the run. Recorded in summary.json and in a dataset's metadata.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FidelityUse {
    pub requested: &'static str,
    pub pinned: Vec<String>,
    pub knobs: BTreeMap<String, serde_json::Value>,
    /// What a campaign's `fidelity = { tolerance, output }` chose and the measurement it
    /// rests on (`dataset::levels::Choice`); absent when a preset was named.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chosen: Option<serde_json::Value>,
}

impl FidelityUse {
    /// `pinned(key)`: whether the config, `[fixed]`, `[sample]` or `--set` sets `key`.
    pub fn new(scene: &dyn Scene, level: Fidelity, params: &Params, pinned: impl Fn(&str) -> bool) -> Self {
        // The knobs of every level, so a pinned knob shows whichever preset is asked for.
        let mut keys: Vec<&'static str> = Fidelity::ALL.iter().flat_map(|l| scene.preset(*l)).map(|(k, _)| k).collect();
        keys.sort_unstable();
        keys.dedup();
        let knobs = keys
            .iter()
            .map(|k| (k.to_string(), params.values.get(*k).map_or(serde_json::Value::Null, |v| v.to_json())))
            .collect();
        let pinned = scene.preset(level).into_iter().map(|(k, _)| k).filter(|k| pinned(k)).map(String::from).collect();
        Self { requested: level.name(), pinned, knobs, chosen: None }
    }

    /// A warning when the input pins knobs of a non-default preset it asked for.
    pub fn warning(&self) -> Option<String> {
        (!self.pinned.is_empty()).then(|| {
            format!(
                "fidelity \"{}\": the input sets {} itself, so the preset does not change {}; the input's value is used",
                self.requested,
                self.pinned.join(", "),
                if self.pinned.len() == 1 { "it" } else { "them" }
            )
        })
    }
}

/// Applies a preset's knobs to `params` (the preset overrides what is there).
pub fn apply_preset(scene: &dyn Scene, level: Fidelity, params: &mut Params) -> Result<(), String> {
    let specs = scene.specs();
    for (key, v) in scene.preset(level) {
        params.set(&specs, key, v).map_err(|e| format!("preset {} of {}: {e}", level.name(), scene.name()))?;
    }
    Ok(())
}

pub fn registry() -> Vec<Box<dyn Scene>> {
    vec![
        Box::new(lce::strip::LceStrip),
        Box::new(lce::strip::LceStripCrosslink),
        Box::new(lce::hinge::LceHinge),
        Box::new(lce::beam::LceBeam),
        Box::new(lce::beam::LceCrosslinkBeam),
        Box::new(lce::voxel::LceVoxelBeam),
        Box::new(photo::point::PhotoPoint),
        Box::new(photo::cure::PhotoCure),
        Box::new(photo::mech::PhotoCantilever),
        Box::new(photo::mech::PhotoTension),
        Box::new(photo::optimize::PhotoOptimize),
    ]
}

pub fn find(name: &str) -> Option<Box<dyn Scene>> {
    registry().into_iter().find(|s| s.name() == name)
}

/// Reads a scene config: `scene = "name"`, optional `fidelity = "draft" | "standard" |
/// "reference"`, plus one section per topic.
pub fn parse_config(text: &str) -> Result<(Box<dyn Scene>, Params), String> {
    parse_config_at(text, None)
}

/// As [`parse_config`], with `level` (e.g. from `--fidelity`) replacing the config's own
/// `fidelity`. The config's keys override the preset.
pub fn parse_config_at(text: &str, level: Option<Fidelity>) -> Result<(Box<dyn Scene>, Params), String> {
    parse_config_full(text, level).map(|c| (c.scene, c.params))
}

/// A parsed scene config: the scene, its parameters, the preset level used and the
/// keys the config set itself.
pub struct Config {
    pub scene: Box<dyn Scene>,
    pub params: Params,
    pub level: Fidelity,
    pub keys: Vec<String>,
}

/// As [`parse_config_at`], keeping the level and the keys the config set.
pub fn parse_config_full(text: &str, level: Option<Fidelity>) -> Result<Config, String> {
    let table: toml::Table = crate::params::parse_toml(text)?;
    let names: Vec<&str> = registry().iter().map(|s| s.name()).collect();
    let name = match table.get("scene") {
        Some(toml::Value::String(s)) => s.clone(),
        Some(v) => {
            return Err(format!(
                "key `scene`: expected a scene name string, found {} `{v}`; scenes: {}",
                v.type_str(),
                names.join(", ")
            ));
        }
        None => return Err("missing key `scene` (the scene name; see `morphgen scenes`)".into()),
    };
    let scene =
        find(&name).ok_or_else(|| format!("key `scene`: unknown scene \"{name}\"; scenes: {}", names.join(", ")))?;
    let fidelity = match (level, table.get("fidelity")) {
        (Some(l), _) => l,
        (None, Some(v)) => Fidelity::parse("fidelity", v)?,
        (None, None) => Fidelity::Standard,
    };
    let specs = scene.specs();
    let mut base = Params::defaults(&specs);
    apply_preset(scene.as_ref(), fidelity, &mut base)?;
    let params = Params::from_table_over(base, &table, &specs, &["scene", "fidelity"])?;
    Ok(Config { scene, params, level: fidelity, keys: crate::params::table_keys(&table) })
}

/// A scene as `morphgen scenes --json` lists it: parameters (key, unit, default, allowed
/// range, doc), the knobs of each preset, the headline output and the outputs a campaign
/// can store, each with its unit.
pub fn describe_json(s: &dyn Scene) -> serde_json::Value {
    use crate::params::Value;
    use serde_json::json;
    let params: Vec<serde_json::Value> = s
        .specs()
        .iter()
        .map(|p| {
            let default = match &p.default {
                Value::Real(v) => json!(v),
                Value::Integer(i) => json!(i),
                Value::Text(t) => json!(t),
                Value::Bool(b) => json!(b),
                Value::RealList(v) => json!(v),
                Value::TextList(v) => json!(v),
            };
            json!({"key": p.key, "unit": p.unit().si(), "default": default, "range": p.range(), "doc": p.doc, "assumed": p.assumed})
        })
        .collect();
    let presets: serde_json::Map<String, serde_json::Value> = Fidelity::ALL
        .iter()
        .map(|l| {
            let knobs: serde_json::Map<String, serde_json::Value> =
                s.preset(*l).into_iter().map(|(k, v)| (k.to_string(), json!(v.to_string()))).collect();
            (l.name().to_string(), serde_json::Value::Object(knobs))
        })
        .collect();
    let headline = match s.headline() {
        Headline::Scalar(n) => json!({"scalar": n}),
        Headline::Curve(c) => json!({"curve": c}),
    };
    let d = s.outputs();
    let named = |n: &str| json!({"name": n, "unit": units::of(n)});
    let outputs = json!({
        "scalars": d.scalars.iter().map(|n| named(n)).collect::<Vec<_>>(),
        "curves": d.curves.iter().map(|(c, cols)| json!({"name": c, "columns": cols.iter().map(|n| named(n)).collect::<Vec<_>>()})).collect::<Vec<_>>(),
        "arrays": s.arrays().iter().map(|a| json!({"name": a.name, "unit": a.unit, "axes": a.axes, "doc": a.doc, "shape_keys": a.shape_keys})).collect::<Vec<_>>(),
    });
    json!({"name": s.name(), "about": s.about(), "params": params, "presets": presets, "headline": headline, "outputs": outputs})
}
