//! Declared scene parameters: each scene lists its parameters (key, unit, default,
//! allowed range, meaning); configs are read against that list, so an unknown key, a
//! missing unit, a wrong type or an out-of-range value is reported with the key, the
//! value and what is allowed. The same list documents the scene (`morphgen scenes`).

use std::collections::BTreeMap;
use std::fmt::Write as _;

/// The unit shown for quantities of dimension one.
pub const DIMENSIONLESS: &str = "–";

/// The most entries a list parameter takes (temperatures of recorded shapes, snapshot
/// times, intensities, comparison setups, block patterns). Each entry is a snapshot, a
/// curve or a solve of its own; the shipped configs use at most a dozen, and an
/// unbounded list only makes a run that fills the memory before it fails.
pub const MAX_LIST_LEN: usize = 256;

/// Physical dimension of a parameter and the units accepted for it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Unit {
    None,
    Length,
    /// Absolute temperature, stored in °C.
    Temperature,
    /// Temperature difference (K or °C alike).
    TemperatureDifference,
    Pressure,
    Conductivity,
    HeatCapacity,
    Density,
    HeatingRate,
    Time,
    Force,
    Angle,
    Speed,
    /// Light intensity, W/m².
    Intensity,
    Area,
    /// Absorbance (inverse length).
    Absorbance,
    /// Molar absorbance, m²/mol.
    MolarAbsorbance,
    Concentration,
    /// Second-order rate constant, m³/(mol s).
    RateConstant,
    /// Photo-decomposition constant per dose, m²/J.
    DoseConstant,
    /// Acceleration (gravity), m/s².
    Acceleration,
}

impl Unit {
    /// SI unit (°C for temperatures) in which values are stored.
    pub fn si(self) -> &'static str {
        match self {
            Unit::None => "1",
            Unit::Length => "m",
            Unit::Temperature => "degC",
            Unit::TemperatureDifference => "K",
            Unit::Pressure => "Pa",
            Unit::Conductivity => "W/(m K)",
            Unit::HeatCapacity => "J/(kg K)",
            Unit::Density => "kg/m3",
            Unit::HeatingRate => "K/s",
            Unit::Time => "s",
            Unit::Force => "N",
            Unit::Angle => "deg",
            Unit::Speed => "m/s",
            Unit::Intensity => "W/m2",
            Unit::Area => "m2",
            Unit::Absorbance => "1/m",
            Unit::MolarAbsorbance => "m2/mol",
            Unit::Concentration => "mol/m3",
            Unit::RateConstant => "m3/(mol s)",
            Unit::DoseConstant => "m2/J",
            Unit::Acceleration => "m/s2",
        }
    }

    /// (unit token, factor, offset) with SI = value × factor + offset.
    fn table(self) -> &'static [(&'static str, f64, f64)] {
        match self {
            Unit::None => &[],
            Unit::Length => {
                &[("m", 1.0, 0.0), ("cm", 1e-2, 0.0), ("mm", 1e-3, 0.0), ("um", 1e-6, 0.0), ("µm", 1e-6, 0.0)]
            }
            Unit::Temperature => &[("degC", 1.0, 0.0), ("°C", 1.0, 0.0), ("C", 1.0, 0.0), ("K", 1.0, -273.15)],
            Unit::TemperatureDifference => &[("K", 1.0, 0.0), ("degC", 1.0, 0.0), ("°C", 1.0, 0.0), ("C", 1.0, 0.0)],
            Unit::Pressure => &[("Pa", 1.0, 0.0), ("kPa", 1e3, 0.0), ("MPa", 1e6, 0.0), ("GPa", 1e9, 0.0)],
            Unit::Conductivity => &[("W/(m K)", 1.0, 0.0), ("W/mK", 1.0, 0.0), ("W/m/K", 1.0, 0.0)],
            Unit::HeatCapacity => &[("J/(kg K)", 1.0, 0.0), ("J/kgK", 1.0, 0.0), ("J/kg/K", 1.0, 0.0)],
            Unit::Density => &[("kg/m3", 1.0, 0.0), ("kg/m^3", 1.0, 0.0), ("g/cm3", 1e3, 0.0)],
            Unit::HeatingRate => &[
                ("K/s", 1.0, 0.0),
                ("degC/s", 1.0, 0.0),
                ("°C/s", 1.0, 0.0),
                ("K/min", 1.0 / 60.0, 0.0),
                ("degC/min", 1.0 / 60.0, 0.0),
            ],
            Unit::Time => &[("s", 1.0, 0.0), ("ms", 1e-3, 0.0), ("min", 60.0, 0.0)],
            Unit::Force => &[("N", 1.0, 0.0), ("mN", 1e-3, 0.0), ("kN", 1e3, 0.0)],
            Unit::Angle => &[("deg", 1.0, 0.0), ("rad", 180.0 / std::f64::consts::PI, 0.0)],
            Unit::Speed => &[("m/s", 1.0, 0.0), ("mm/s", 1e-3, 0.0), ("um/s", 1e-6, 0.0), ("µm/s", 1e-6, 0.0)],
            Unit::Intensity => &[("W/m2", 1.0, 0.0), ("W/m^2", 1.0, 0.0), ("mW/cm2", 10.0, 0.0), ("W/cm2", 1e4, 0.0)],
            Unit::Area => &[("m2", 1.0, 0.0), ("m^2", 1.0, 0.0), ("mm2", 1e-6, 0.0), ("mm^2", 1e-6, 0.0)],
            Unit::Absorbance => &[("1/m", 1.0, 0.0), ("1/mm", 1e3, 0.0), ("1/cm", 1e2, 0.0)],
            Unit::MolarAbsorbance => &[("m2/mol", 1.0, 0.0), ("m^2/mol", 1.0, 0.0), ("L/(mol cm)", 0.1, 0.0)],
            Unit::Concentration => {
                &[("mol/m3", 1.0, 0.0), ("mol/m^3", 1.0, 0.0), ("mol/L", 1e3, 0.0), ("mM", 1.0, 0.0)]
            }
            Unit::RateConstant => &[("m3/(mol s)", 1.0, 0.0), ("m^3/(mol s)", 1.0, 0.0), ("L/(mol s)", 1e-3, 0.0)],
            Unit::DoseConstant => &[("m2/J", 1.0, 0.0), ("m^2/J", 1.0, 0.0), ("cm2/mJ", 0.1, 0.0)],
            Unit::Acceleration => &[("m/s2", 1.0, 0.0), ("m/s^2", 1.0, 0.0), ("g", 9.80665, 0.0)],
        }
    }

    /// The unit to show values of about `magnitude` (SI) in, and its factor (SI = shown ×
    /// factor): the first accepted unit in which the magnitude reads between 1 and 1000
    /// (0.002 m as 2 mm, 2e6 Pa as 2 MPa), else the SI unit. Spelled for pictures (°C, µm, m²).
    pub fn display(self, magnitude: f64) -> (String, f64) {
        let candidates: Vec<(&str, f64)> = self
            .table()
            .iter()
            .filter(|(u, _, o)| *o == 0.0 && !u.contains('^') && !["cm", "C", "°C", "µm"].contains(u))
            .map(|(u, f, _)| (*u, *f))
            .collect();
        let m = magnitude.abs();
        let pick = candidates
            .iter()
            .find(|(_, f)| m > 0.0 && (1.0..1000.0).contains(&(m / f)))
            .or(candidates.first())
            .copied()
            .unwrap_or((self.si(), 1.0));
        let pretty = match pick.0 {
            "1" => DIMENSIONLESS.to_string(),
            u => {
                u.replace("degC", "°C").replace("um", "µm").replace("m2", "m²").replace("m3", "m³").replace("s2", "s²")
            }
        };
        (pretty, pick.1)
    }

    fn accepted(self) -> String {
        self.table().iter().map(|(u, _, _)| *u).collect::<Vec<_>>().join(", ")
    }

    /// Parses "0.25 mm" into SI.
    fn parse(self, text: &str) -> Result<f64, String> {
        let t = text.trim();
        let split = t.find(|c: char| !(c.is_ascii_digit() || "+-.eE".contains(c))).unwrap_or(t.len());
        let (num, unit) = (t[..split].trim(), t[split..].trim());
        let v: f64 = num.parse().map_err(|_| format!("\"{text}\" does not start with a number"))?;
        if unit.is_empty() {
            return Err(format!("\"{text}\" has no unit (accepted: {})", self.accepted()));
        }
        let Some((_, f, o)) = self.table().iter().find(|(u, _, _)| *u == unit) else {
            return Err(format!("unknown unit \"{unit}\" in \"{text}\" (accepted: {})", self.accepted()));
        };
        Ok(v * f + o)
    }
}

/// What a parameter holds.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub enum Kind {
    /// A real number with a unit, stored in SI; `min`/`max` are bounds in SI, `open`
    /// excludes the bounds themselves.
    Real {
        unit: Unit,
        min: f64,
        max: f64,
        open: bool,
    },
    Integer {
        min: i64,
        max: i64,
    },
    Choice(&'static [&'static str]),
    Bool,
    /// A list of reals (same unit and bounds for each entry).
    RealList {
        unit: Unit,
        min: f64,
        max: f64,
        open: bool,
    },
    /// A list of strings, each made of the given characters.
    Pattern {
        alphabet: &'static str,
        len: usize,
    },
    /// A voxel map: one string per voxel row, bottom row (y = 0) first, one letter of
    /// `alphabet` per voxel; rows × letters must equal the integer keys `shape`. Empty
    /// only where `optional` (the scene states what stands in).
    Codes {
        alphabet: &'static str,
        shape: [&'static str; 2],
        optional: bool,
    },
    /// One real per voxel, a flat list, row-major with the bottom row first; rows ×
    /// columns given by the integer keys `shape` (a second key "" is one column: one
    /// value per row, e.g. per layer). Empty: not given (the scene states what stands in).
    RealGrid {
        unit: Unit,
        min: f64,
        max: f64,
        shape: [&'static str; 2],
    },
}

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub enum Value {
    Real(f64),
    Integer(i64),
    Text(String),
    Bool(bool),
    RealList(Vec<f64>),
    TextList(Vec<String>),
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct Spec {
    /// "section.key".
    pub key: &'static str,
    pub kind: Kind,
    pub default: Value,
    pub doc: &'static str,
    /// The default is an assumption (docs/model.md marks it so), not a thesis value.
    pub assumed: bool,
}

impl Spec {
    pub fn real(key: &'static str, unit: Unit, default: f64, min: f64, max: f64, doc: &'static str) -> Self {
        Self {
            key,
            kind: Kind::Real { unit, min, max, open: false },
            default: Value::Real(default),
            doc,
            assumed: false,
        }
    }
    /// Strictly positive real (bounds excluded).
    pub fn positive(key: &'static str, unit: Unit, default: f64, max: f64, doc: &'static str) -> Self {
        Self {
            key,
            kind: Kind::Real { unit, min: 0.0, max, open: true },
            default: Value::Real(default),
            doc,
            assumed: false,
        }
    }
    pub fn integer(key: &'static str, default: i64, min: i64, max: i64, doc: &'static str) -> Self {
        Self { key, kind: Kind::Integer { min, max }, default: Value::Integer(default), doc, assumed: false }
    }
    pub fn choice(key: &'static str, options: &'static [&'static str], default: &str, doc: &'static str) -> Self {
        Self { key, kind: Kind::Choice(options), default: Value::Text(default.into()), doc, assumed: false }
    }
    pub fn flag(key: &'static str, default: bool, doc: &'static str) -> Self {
        Self { key, kind: Kind::Bool, default: Value::Bool(default), doc, assumed: false }
    }
    pub fn list(key: &'static str, unit: Unit, default: &[f64], min: f64, max: f64, doc: &'static str) -> Self {
        Self {
            key,
            kind: Kind::RealList { unit, min, max, open: false },
            default: Value::RealList(default.to_vec()),
            doc,
            assumed: false,
        }
    }
    pub fn assumed(mut self) -> Self {
        self.assumed = true;
        self
    }

    /// Allowed values, for messages and the scene listing.
    pub fn range(&self) -> String {
        fn bound(unit: Unit, min: f64, max: f64, open: bool) -> String {
            let u = if unit == Unit::None { String::new() } else { format!(" {}", unit.si()) };
            let (l, r) = if open { ("(", ")") } else { ("[", "]") };
            let hi = if max.is_infinite() { "inf".to_string() } else { format!("{max}") };
            let lo = if min.is_infinite() { "-inf".to_string() } else { format!("{min}") };
            format!("{l}{lo}, {hi}{r}{u}")
        }
        match &self.kind {
            Kind::Real { unit, min, max, open } => bound(*unit, *min, *max, *open),
            Kind::RealList { unit, min, max, open } => format!("list of {}", bound(*unit, *min, *max, *open)),
            Kind::Integer { min, max } => format!("integer in [{min}, {max}]"),
            Kind::Choice(o) => format!("one of {}", o.join(", ")),
            Kind::Bool => "true or false".into(),
            Kind::Pattern { alphabet, len } => format!("list of {len}-letter strings over \"{alphabet}\""),
            Kind::Codes { alphabet, shape, optional } => format!(
                "voxel map: {} strings (rows, bottom first) of {} letters over \"{alphabet}\"{}",
                shape[0],
                shape[1],
                if *optional { ", or [] (none)" } else { "" }
            ),
            Kind::RealGrid { unit, min, max, shape } if shape[1].is_empty() => {
                format!("{} values (bottom first), each {}, or [] (none)", shape[0], bound(*unit, *min, *max, false))
            }
            Kind::RealGrid { unit, min, max, shape } => format!(
                "{} × {} values (rows bottom first), each {}, or [] (none)",
                shape[0],
                shape[1],
                bound(*unit, *min, *max, false)
            ),
        }
    }

    /// The keys giving (rows, columns) of a voxel map or per-voxel list.
    pub fn grid_shape(&self) -> Option<[&'static str; 2]> {
        match &self.kind {
            Kind::Codes { shape, .. } | Kind::RealGrid { shape, .. } => Some(*shape),
            _ => None,
        }
    }

    pub fn unit(&self) -> Unit {
        match &self.kind {
            Kind::Real { unit, .. } | Kind::RealList { unit, .. } | Kind::RealGrid { unit, .. } => *unit,
            _ => Unit::None,
        }
    }

    fn check_real(&self, v: f64, unit: Unit, min: f64, max: f64, open: bool, shown: &str) -> Result<f64, String> {
        let _ = unit;
        let ok = v.is_finite() && if open { v > min && v < max } else { v >= min && v <= max };
        if ok {
            Ok(v)
        } else {
            Err(format!("key `{}`: value {shown} is out of range; allowed {}", self.key, self.range()))
        }
    }

    fn parse_real(&self, item: &toml::Value, unit: Unit, min: f64, max: f64, open: bool) -> Result<f64, String> {
        let v = match (item, unit) {
            (toml::Value::Float(f), Unit::None) => *f,
            (toml::Value::Integer(i), Unit::None) => *i as f64,
            (toml::Value::Float(_) | toml::Value::Integer(_), u) => {
                return Err(format!(
                    "key `{}`: value {item} has no unit; write it as a string with a unit, e.g. \"{item} {}\" (accepted: {}); allowed {}",
                    self.key,
                    u.table().first().map_or("", |x| x.0),
                    u.accepted(),
                    self.range()
                ));
            }
            (toml::Value::String(s), u) if u != Unit::None => {
                u.parse(s).map_err(|e| format!("key `{}`: {e}; allowed {}", self.key, self.range()))?
            }
            _ => {
                return Err(format!(
                    "key `{}`: expected {}, found {} `{item}`; allowed {}",
                    self.key,
                    if unit == Unit::None {
                        "a number".to_string()
                    } else {
                        format!("a quantity with a unit ({})", unit.accepted())
                    },
                    item.type_str(),
                    self.range()
                ));
            }
        };
        self.check_real(v, unit, min, max, open, &item.to_string())
    }

    /// Reads one TOML value against this spec (units converted, range checked).
    pub fn read(&self, item: &toml::Value) -> Result<Value, String> {
        self.parse(item)
    }

    fn parse(&self, item: &toml::Value) -> Result<Value, String> {
        let wrong = |what: &str| {
            let range = self.range();
            let allowed = if range == what { String::new() } else { format!("; allowed {range}") };
            format!("key `{}`: expected {what}, found {} `{item}`{allowed}", self.key, item.type_str())
        };
        if let (Kind::RealList { .. } | Kind::Pattern { .. }, Some(arr)) = (&self.kind, item.as_array())
            && arr.len() > MAX_LIST_LEN
        {
            return Err(format!(
                "key `{}`: value has {} entries; allowed at most {MAX_LIST_LEN} entries, each {}",
                self.key,
                arr.len(),
                self.range().trim_start_matches("list of ")
            ));
        }
        match &self.kind {
            Kind::Real { unit, min, max, open } => Ok(Value::Real(self.parse_real(item, *unit, *min, *max, *open)?)),
            Kind::RealList { unit, min, max, open } => {
                let arr = item.as_array().ok_or_else(|| wrong("a list"))?;
                let v =
                    arr.iter().map(|x| self.parse_real(x, *unit, *min, *max, *open)).collect::<Result<Vec<_>, _>>()?;
                Ok(Value::RealList(v))
            }
            Kind::Integer { min, max } => {
                let i = item.as_integer().ok_or_else(|| wrong("an integer"))?;
                if i < *min || i > *max {
                    return Err(format!("key `{}`: value {i} is out of range; allowed {}", self.key, self.range()));
                }
                Ok(Value::Integer(i))
            }
            Kind::Choice(options) => {
                let s = item.as_str().ok_or_else(|| wrong("a string"))?;
                if !options.contains(&s) {
                    return Err(format!("key `{}`: value \"{s}\" is not allowed; allowed {}", self.key, self.range()));
                }
                Ok(Value::Text(s.into()))
            }
            Kind::Bool => Ok(Value::Bool(item.as_bool().ok_or_else(|| wrong("true or false"))?)),
            Kind::Pattern { alphabet, len } => {
                let arr = item.as_array().ok_or_else(|| wrong("a list of strings"))?;
                let mut out = Vec::new();
                for x in arr {
                    let s = x.as_str().ok_or_else(|| wrong("a list of strings"))?;
                    if s.chars().count() != *len || !s.chars().all(|c| alphabet.contains(c)) {
                        return Err(format!(
                            "key `{}`: value \"{s}\" is not allowed; allowed {}",
                            self.key,
                            self.range()
                        ));
                    }
                    out.push(s.to_string());
                }
                if out.is_empty() {
                    return Err(format!("key `{}`: the list is empty; allowed {}", self.key, self.range()));
                }
                Ok(Value::TextList(out))
            }
            Kind::Codes { alphabet, optional, .. } => {
                let arr = item.as_array().ok_or_else(|| wrong("a list of strings"))?;
                let mut out = Vec::new();
                for x in arr {
                    let s = x.as_str().ok_or_else(|| wrong("a list of strings"))?;
                    if let Some(c) = s.chars().find(|c| !alphabet.contains(*c)) {
                        return Err(format!(
                            "key `{}`: letter '{c}' in \"{s}\" is not allowed; allowed {}",
                            self.key,
                            self.range()
                        ));
                    }
                    out.push(s.to_string());
                }
                if out.is_empty() && !optional {
                    return Err(format!("key `{}`: the map is empty; allowed {}", self.key, self.range()));
                }
                if let Some(bad) = out.iter().find(|r| r.chars().count() != out[0].chars().count()) {
                    return Err(format!(
                        "key `{}`: rows of unequal length (\"{}\" and \"{bad}\"); allowed {}",
                        self.key,
                        out[0],
                        self.range()
                    ));
                }
                Ok(Value::TextList(out))
            }
            Kind::RealGrid { unit, min, max, .. } => {
                // Flat only: nested rows could not be checked against the map's shape here,
                // and a transposed grid would be read silently.
                let arr = item.as_array().ok_or_else(|| wrong("a flat list"))?;
                if arr.iter().any(|x| x.is_array()) {
                    return Err(format!(
                        "key `{}`: a list of rows is not read (it could be transposed unnoticed); allowed a flat list of {}",
                        self.key,
                        self.range()
                    ));
                }
                let v =
                    arr.iter().map(|x| self.parse_real(x, *unit, *min, *max, false)).collect::<Result<Vec<_>, _>>()?;
                Ok(Value::RealList(v))
            }
        }
    }
}

impl Value {
    /// The value as plain JSON (numbers in SI, strings, lists), for reports and metadata.
    pub fn to_json(&self) -> serde_json::Value {
        match self {
            Value::Real(x) => serde_json::json!(x),
            Value::Integer(i) => serde_json::json!(i),
            Value::Text(t) => serde_json::json!(t),
            Value::Bool(b) => serde_json::json!(b),
            Value::RealList(v) => serde_json::json!(v),
            Value::TextList(v) => serde_json::json!(v),
        }
    }
}

/// A parameter read the declarations do not back: a key no spec declares, or a value
/// read as another kind than its spec's.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ParamError {
    #[error("parameter `{key}` is not declared by the scene")]
    Undeclared { key: String },
    #[error("parameter `{key}` holds {found}, read as {wanted}")]
    Kind { key: String, wanted: &'static str, found: &'static str },
}

impl ParamError {
    fn kind(key: &str, wanted: &'static str, v: &Value) -> Self {
        let found = match v {
            Value::Real(_) => "a real",
            Value::Integer(_) => "an integer",
            Value::Text(_) => "a string",
            Value::Bool(_) => "a flag",
            Value::RealList(_) => "a list of reals",
            Value::TextList(_) => "a list of strings",
        };
        ParamError::Kind { key: key.to_string(), wanted, found }
    }
}

impl From<ParamError> for String {
    fn from(e: ParamError) -> Self {
        e.to_string()
    }
}

/// The value of a read the sources are checked to make only of declared keys: a miss
/// is a bug in the reading code, stopped in debug builds.
fn declared<T>(read: Result<T, ParamError>, fallback: T) -> T {
    read.unwrap_or_else(|e| {
        debug_assert!(false, "{e}");
        fallback
    })
}

/// Parameter values of one scene run, keyed "section.key", defaults filled in.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Params {
    pub values: BTreeMap<String, Value>,
}

impl Params {
    /// Reads the sections of a config table against `specs`; `skip` lists top-level keys
    /// handled elsewhere (e.g. "scene").
    pub fn from_table(table: &toml::Table, specs: &[Spec], skip: &[&str]) -> Result<Self, String> {
        Self::from_table_over(Self::defaults(specs), table, specs, skip)
    }

    /// As [`Params::from_table`], starting from `base` instead of the defaults (a preset).
    pub fn from_table_over(base: Params, table: &toml::Table, specs: &[Spec], skip: &[&str]) -> Result<Self, String> {
        let mut values = base.values;
        for (section, content) in table {
            if skip.contains(&section.as_str()) {
                continue;
            }
            let sections: Vec<&str> = {
                let mut v: Vec<&str> = specs.iter().filter_map(|s| s.key.split_once('.').map(|x| x.0)).collect();
                v.dedup();
                v
            };
            let Some(inner) = content.as_table() else {
                return Err(format!(
                    "key `{section}`: expected a [{section}] section, found {} `{content}`; sections: {}",
                    content.type_str(),
                    sections.join(", ")
                ));
            };
            if !sections.contains(&section.as_str()) {
                return Err(format!("unknown section [{section}]; allowed sections: {}", sections.join(", ")));
            }
            for (k, item) in inner {
                let full = format!("{section}.{k}");
                let Some(spec) = specs.iter().find(|s| s.key == full) else {
                    return Err(unknown_key(specs, &full));
                };
                values.insert(full, spec.parse(item)?);
            }
        }
        Ok(Self { values })
    }

    pub fn defaults(specs: &[Spec]) -> Self {
        Self { values: specs.iter().map(|s| (s.key.to_string(), s.default.clone())).collect() }
    }

    /// Overrides one value from its TOML literal as a config would write it
    /// (`"0.25 mm"` with the quotes, `[1.2]`, `true`), checked against its spec.
    pub fn set_literal(&mut self, specs: &[Spec], key: &str, literal: &str) -> Result<(), String> {
        let item = toml_literal(literal)
            .ok_or_else(|| format!("key `{key}`: value `{literal}` is not a TOML value (quote strings: '\"2 mm\"')"))?;
        self.set(specs, key, item)
    }

    /// Overrides one value (used by campaigns and tests), checked against its spec.
    pub fn set(&mut self, specs: &[Spec], key: &str, item: toml::Value) -> Result<(), String> {
        let spec = specs.iter().find(|s| s.key == key).ok_or_else(|| unknown_key(specs, key))?;
        self.values.insert(key.to_string(), spec.parse(&item)?);
        Ok(())
    }

    /// The value of `key`: every declared key has one (its default where the config sets
    /// none), so a missing one is a key the scene does not declare.
    pub fn value(&self, key: &str) -> Result<&Value, ParamError> {
        self.values.get(key).ok_or_else(|| ParamError::Undeclared { key: key.to_string() })
    }
    pub fn try_real(&self, key: &str) -> Result<f64, ParamError> {
        match self.value(key)? {
            Value::Real(v) => Ok(*v),
            Value::Integer(i) => Ok(*i as f64),
            v => Err(ParamError::kind(key, "a number", v)),
        }
    }
    pub fn try_integer(&self, key: &str) -> Result<i64, ParamError> {
        match self.value(key)? {
            Value::Integer(i) => Ok(*i),
            v => Err(ParamError::kind(key, "an integer", v)),
        }
    }
    pub fn try_text(&self, key: &str) -> Result<&str, ParamError> {
        match self.value(key)? {
            Value::Text(s) => Ok(s),
            v => Err(ParamError::kind(key, "a string", v)),
        }
    }
    pub fn try_flag(&self, key: &str) -> Result<bool, ParamError> {
        match self.value(key)? {
            Value::Bool(b) => Ok(*b),
            v => Err(ParamError::kind(key, "true or false", v)),
        }
    }
    pub fn try_list(&self, key: &str) -> Result<&[f64], ParamError> {
        match self.value(key)? {
            Value::RealList(v) => Ok(v),
            v => Err(ParamError::kind(key, "a list of numbers", v)),
        }
    }
    pub fn try_texts(&self, key: &str) -> Result<&[String], ParamError> {
        match self.value(key)? {
            Value::TextList(v) => Ok(v),
            v => Err(ParamError::kind(key, "a list of strings", v)),
        }
    }

    // The plain getters are for keys the reading scene declares, with the kind it
    // declares: those always hold a value of that kind after parsing, which
    // `tests::every_key_a_scene_reads_is_declared_with_its_kind` checks for every read in
    // the sources. A read of any other key goes through the `try_` getters.
    pub fn real(&self, key: &str) -> f64 {
        declared(self.try_real(key), f64::NAN)
    }
    pub fn integer(&self, key: &str) -> i64 {
        declared(self.try_integer(key), 0)
    }
    /// (rows, columns) of a map or per-voxel list from its shape keys; a column key ""
    /// is one column.
    pub fn grid_dims(&self, [rk, ck]: [&str; 2]) -> (i64, i64) {
        (self.integer(rk), if ck.is_empty() { 1 } else { self.integer(ck) })
    }
    pub fn text(&self, key: &str) -> &str {
        declared(self.try_text(key), "")
    }
    pub fn flag(&self, key: &str) -> bool {
        declared(self.try_flag(key), false)
    }
    pub fn list(&self, key: &str) -> &[f64] {
        declared(self.try_list(key), &[])
    }
    pub fn texts(&self, key: &str) -> &[String] {
        declared(self.try_texts(key), &[])
    }

    /// Checks every voxel map and per-voxel list has the shape its `shape` keys give.
    pub fn check_shapes(&self, specs: &[Spec]) -> Result<(), String> {
        for s in specs {
            let Some([rk, ck]) = s.grid_shape() else { continue };
            let (rows, cols) = self.grid_dims([rk, ck]);
            match (&s.kind, self.values.get(s.key)) {
                (Kind::Codes { .. }, Some(Value::TextList(v))) if !v.is_empty() => {
                    let n = v[0].chars().count() as i64;
                    if v.len() as i64 != rows || n != cols {
                        return Err(format!(
                            "key `{}`: a map of {} rows × {n} letters, but {rk} = {rows} and {ck} = {cols}; allowed {rows} strings of {cols} letters",
                            s.key,
                            v.len()
                        ));
                    }
                }
                (Kind::RealGrid { .. }, Some(Value::RealList(v)))
                    if ck.is_empty() && !v.is_empty() && v.len() as i64 != rows =>
                {
                    return Err(format!(
                        "key `{}`: {} values, but {rk} = {rows}; allowed exactly {rows} values (one per row) or []",
                        s.key,
                        v.len()
                    ));
                }
                (Kind::RealGrid { .. }, Some(Value::RealList(v))) if !v.is_empty() && v.len() as i64 != rows * cols => {
                    return Err(format!(
                        "key `{}`: {} values, but {rk} × {ck} = {rows} × {cols}; allowed exactly {} values or []",
                        s.key,
                        v.len(),
                        rows * cols
                    ));
                }
                _ => {}
            }
        }
        Ok(())
    }
}

/// Parses a config or campaign file; a syntax error names its line and column and shows
/// the line (which names the key, where there is one).
pub fn parse_toml(text: &str) -> Result<toml::Table, String> {
    text.parse::<toml::Table>().map_err(|e| {
        let Some(span) = e.span() else { return format!("invalid TOML: {}", e.message()) };
        let start = span.start.min(text.len());
        let line = text[..start].matches('\n').count() + 1;
        let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
        let column = text[line_start..start].chars().count() + 1;
        let shown = text[line_start..].lines().next().unwrap_or("").trim_end();
        format!("invalid TOML at line {line}, column {column} (`{shown}`): {}", e.message())
    })
}

/// "section.key" of every key a config table sets in its sections.
pub fn table_keys(table: &toml::Table) -> Vec<String> {
    table
        .iter()
        .filter_map(|(section, v)| v.as_table().map(|t| (section, t)))
        .flat_map(|(section, t)| t.keys().map(move |k| format!("{section}.{k}")))
        .collect()
}

/// Reads one TOML value written as in a config (`"0.25 mm"`, `3`, `[1.2, 1.5]`).
pub fn toml_literal(literal: &str) -> Option<toml::Value> {
    format!("v = {literal}").parse::<toml::Table>().ok()?.remove("v")
}

/// "unknown key" naming the keys of its section, or the sections when that is unknown too.
fn unknown_key(specs: &[Spec], full: &str) -> String {
    let section = full.split_once('.').map_or(full, |x| x.0);
    let known: Vec<&str> =
        specs.iter().filter_map(|s| s.key.strip_prefix(section).and_then(|k| k.strip_prefix('.'))).collect();
    // Keys elsewhere that carry the same quantity (`material.t_ni` where T_NI is set per
    // block), so a user who reaches for the usual key learns where it lives here.
    let leaf = full.rsplit_once('.').map_or(full, |x| x.1);
    let related: Vec<&str> = specs
        .iter()
        .map(|s| s.key)
        .filter(|k| leaf.len() >= 3 && k.rsplit_once('.').is_some_and(|(_, l)| l.starts_with(leaf)))
        .collect();
    let hint =
        if related.is_empty() { String::new() } else { format!("; this scene sets it through {}", related.join(", ")) };
    if known.is_empty() {
        let mut sections: Vec<&str> = specs.iter().filter_map(|s| s.key.split_once('.').map(|x| x.0)).collect();
        sections.dedup();
        format!("unknown key `{full}`; sections: {}{hint}", sections.join(", "))
    } else {
        format!("unknown key `{full}`; keys of [{section}]: {}{hint}", known.join(", "))
    }
}

/// Markdown-ish table of a scene's parameters for `morphgen scenes`.
pub fn describe(specs: &[Spec]) -> String {
    let mut s = String::new();
    for p in specs {
        let default = match &p.default {
            Value::Real(v) => format_si(*v, p.unit()),
            Value::RealList(v) => {
                format!("[{}]", v.iter().map(|x| format_si(*x, p.unit())).collect::<Vec<_>>().join(", "))
            }
            Value::Integer(i) => i.to_string(),
            Value::Text(t) => format!("\"{t}\""),
            Value::Bool(b) => b.to_string(),
            Value::TextList(v) => format!("{v:?}"),
        };
        let _ = writeln!(
            s,
            "  {:<28} {:<24} {:<34} {}{}",
            p.key,
            default,
            p.range(),
            p.doc,
            if p.assumed { " (assumed)" } else { "" }
        );
    }
    s
}

fn format_si(v: f64, unit: Unit) -> String {
    if unit == Unit::None { format!("{v}") } else { format!("{v} {}", unit.si()) }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn specs() -> Vec<Spec> {
        vec![
            Spec::positive("geometry.h", Unit::Length, 0.25e-3, f64::INFINITY, "thickness"),
            Spec::real("material.q0", Unit::None, 0.3, 0.0, 0.999, "order"),
            Spec::real("heating.t_start", Unit::Temperature, 25.0, -273.15, 500.0, "start"),
            Spec::choice("support.kind", &["cantilever", "plane"], "cantilever", "support"),
        ]
    }

    fn read(text: &str) -> Result<Params, String> {
        let t: toml::Table = text.parse().map_err(|e| format!("{e}"))?;
        Params::from_table(&t, &specs(), &["scene"])
    }

    #[test]
    fn units_are_converted_to_si() {
        let p = read("scene='x'\n[geometry]\nh = \"250 um\"\n[heating]\nt_start = \"300 K\"").unwrap();
        assert!((p.real("geometry.h") - 2.5e-4).abs() < 1e-18);
        assert!((p.real("heating.t_start") - 26.85).abs() < 1e-12);
        assert_eq!(p.real("material.q0"), 0.3);
    }

    #[test]
    fn errors_name_key_value_and_range() {
        let e = read("[geometry]\nh = 0.25").unwrap_err();
        assert!(e.contains("geometry.h") && e.contains("no unit"), "{e}");
        let e = read("[geometry]\nh = \"-1 mm\"").unwrap_err();
        assert!(e.contains("geometry.h") && e.contains("\"-1 mm\"") && e.contains("(0, inf) m"), "{e}");
        let e = read("[material]\nq0 = 1.0").unwrap_err();
        assert!(e.contains("material.q0") && e.contains("1.0") && e.contains("[0, 0.999]"), "{e}");
        let e = read("[material]\nqq = 1.0").unwrap_err();
        assert!(e.contains("unknown key `material.qq`") && e.contains("q0"), "{e}");
        let e = read("[material]\nq0 = \"high\"").unwrap_err();
        assert!(e.contains("expected a number"), "{e}");
        let e = read("[support]\nkind = \"wall\"").unwrap_err();
        assert!(e.contains("support.kind") && e.contains("cantilever, plane"), "{e}");
        let e = read("[geometry]\nh = \"1 furlong\"").unwrap_err();
        assert!(e.contains("unknown unit"), "{e}");
        let e = read("[nope]\nx = 1").unwrap_err();
        assert!(e.contains("unknown section [nope]"), "{e}");
    }

    /// A read of an undeclared key, or of a key as another kind than declared, is an
    /// error naming the key (it was NaN, 0 or "" before: a silent default).
    #[test]
    fn undeclared_or_mistyped_reads_are_errors() {
        let p = read("").unwrap();
        assert_eq!(p.try_real("geometry.hh"), Err(ParamError::Undeclared { key: "geometry.hh".into() }));
        let e = p.try_text("geometry.h").unwrap_err();
        assert!(matches!(e, ParamError::Kind { .. }) && e.to_string().contains("geometry.h"), "{e}");
        assert_eq!(p.try_real("geometry.h"), Ok(0.25e-3));
        assert_eq!(p.try_text("support.kind"), Ok("cantilever"));
    }

    /// Every key a plain getter reads in the sources (`p.real("section.key")` and the
    /// like) is declared by a scene with the kind the getter reads, and every shape key
    /// of a voxel map is a declared integer: so the plain getters never fall back to a
    /// default, and a misspelt key fails here instead of reading NaN.
    #[test]
    fn every_key_a_scene_reads_is_declared_with_its_kind() {
        let scenes = crate::scene::registry();
        let declared: Vec<(String, Spec)> =
            scenes.iter().flat_map(|sc| sc.specs().into_iter().map(|s| (sc.name().to_string(), s))).collect();
        let fits = |getter: &str, kind: &Kind| match getter {
            "real" => matches!(kind, Kind::Real { .. } | Kind::Integer { .. }),
            "integer" => matches!(kind, Kind::Integer { .. }),
            "text" => matches!(kind, Kind::Choice(_)),
            "flag" => matches!(kind, Kind::Bool),
            "list" => matches!(kind, Kind::RealList { .. } | Kind::RealGrid { .. }),
            _ => matches!(kind, Kind::Pattern { .. } | Kind::Codes { .. }),
        };
        let mut files = vec![std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/src"))];
        let (mut reads, mut bad) = (0, Vec::new());
        while let Some(f) = files.pop() {
            if f.is_dir() {
                files.extend(std::fs::read_dir(&f).unwrap().map(|e| e.unwrap().path()));
                continue;
            }
            // This file's own tests read keys of their own small spec list.
            if f.extension().is_none_or(|e| e != "rs") || f.ends_with("src/params.rs") {
                continue;
            }
            let text = std::fs::read_to_string(&f).unwrap();
            for getter in ["real", "integer", "text", "flag", "list", "texts"] {
                let open = format!(".{getter}(\"");
                for (at, _) in text.match_indices(&open) {
                    let rest = &text[at + open.len()..];
                    let key = &rest[..rest.find('"').unwrap_or(0)];
                    let is_key = key.split_once('.').is_some_and(|(a, b)| {
                        [a, b].iter().all(|w| {
                            !w.is_empty() && w.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
                        })
                    });
                    if !is_key {
                        continue;
                    }
                    reads += 1;
                    if !declared.iter().any(|(_, s)| s.key == key && fits(getter, &s.kind)) {
                        bad.push(format!("{}: .{getter}(\"{key}\")", f.display()));
                    }
                }
            }
        }
        for (scene, s) in &declared {
            for k in s.grid_shape().into_iter().flatten().filter(|k| !k.is_empty()) {
                let ok =
                    declared.iter().any(|(sc, d)| sc == scene && d.key == k && matches!(d.kind, Kind::Integer { .. }));
                if !ok {
                    bad.push(format!("{scene}: shape key {k} of {}", s.key));
                }
            }
        }
        assert!(reads > 200, "only {reads} reads found: has the getter syntax changed?");
        assert!(bad.is_empty(), "reads of undeclared keys or of another kind:\n{}", bad.join("\n"));
    }
}
