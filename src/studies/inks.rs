//! Validation of the LCE order law (docs/model.md §3) against the measured actuation of two
//! printed inks, LTNI and HTNI (data/inks, MIT licence): fit (Q0, T_NI, c) to the free-strip
//! L/L0(T) along the director, then compare the model's blocked stress with the measured one.
//! The method and the numbers are discussed in docs/validation.md.

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::material::inks::{Ink, preset};
use crate::material::lce::{OrderLaw, spontaneous_stretch, step_ratios};
use crate::optimize::levenberg_marquardt::{Residuals, Settings, minimise};

pub const ACTUATION_FILE: &str = "actuation_strain_vs_T.csv";
pub const STRAINS_MODULI_FILE: &str = "strains_moduli.csv";
pub const MODULUS_FILE: &str = "youngs_modulus_vs_T.csv";
/// Environment variable that names a folder to read instead of the embedded copy.
pub const DATA_ENV: &str = "MORPHGEN_INK_DATA";

/// The three data files, compiled into the binary so an installed `morphgen` (no checkout
/// beside it) still validates; the files and their licence live in data/inks.
const EMBEDDED: [(&str, &str); 3] = [
    (ACTUATION_FILE, include_str!("../../data/inks/actuation_strain_vs_T.csv")),
    (STRAINS_MODULI_FILE, include_str!("../../data/inks/strains_moduli.csv")),
    (MODULUS_FILE, include_str!("../../data/inks/youngs_modulus_vs_T.csv")),
];

/// Where the ink data is read from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum InkSource {
    /// The copy of data/inks compiled into the binary.
    Embedded,
    /// A folder holding the three CSV files.
    Dir(PathBuf),
}

impl InkSource {
    /// `--data` wins, then [`DATA_ENV`], then the embedded copy.
    pub fn resolve(flag: Option<PathBuf>) -> InkSource {
        Self::resolve_from(flag, std::env::var_os(DATA_ENV))
    }

    /// Split from [`InkSource::resolve`] so the override is testable without mutating the
    /// process environment, which races with other tests.
    fn resolve_from(flag: Option<PathBuf>, var: Option<std::ffi::OsString>) -> InkSource {
        match (flag, var) {
            (Some(dir), _) => InkSource::Dir(dir),
            (None, Some(dir)) if !dir.is_empty() => InkSource::Dir(PathBuf::from(dir)),
            _ => InkSource::Embedded,
        }
    }

    /// What a report says the data was read from.
    pub fn describe(&self) -> String {
        match self {
            InkSource::Embedded => "data/inks (embedded in the binary)".to_string(),
            InkSource::Dir(d) => d.display().to_string(),
        }
    }

    /// The text of one data file and the name errors cite.
    fn read(&self, file: &str) -> Result<(String, String), String> {
        match self {
            InkSource::Embedded => EMBEDDED
                .iter()
                .find(|(name, _)| *name == file)
                .map(|(name, text)| (format!("data/inks/{name}"), (*text).to_string()))
                .ok_or_else(|| format!("data/inks/{file}: not embedded")),
            InkSource::Dir(dir) => {
                let path = dir.join(file);
                let text = fs::read_to_string(&path).map_err(|e| {
                    format!(
                        "{}: cannot read: {e} (point --data or {DATA_ENV} at a folder with {ACTUATION_FILE}, \
                         {STRAINS_MODULI_FILE} and {MODULUS_FILE}, or leave both unset for the embedded copy)",
                        path.display()
                    )
                })?;
                Ok((path.display().to_string(), text))
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// CSV reading
// ---------------------------------------------------------------------------------------

/// One CSV file as records of raw cells, each with the line it starts on (for errors).
struct Csv {
    name: String,
    records: Vec<(usize, Vec<String>)>,
}

enum Cell<'a> {
    Empty,
    Num(f64),
    Text(&'a str),
}

fn classify(cell: Option<&str>) -> Cell<'_> {
    let s = cell.map_or("", str::trim);
    if s.is_empty() {
        return Cell::Empty;
    }
    // `f64::from_str` accepts "NaN" and "inf"; neither is a measurement.
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Cell::Num(v),
        _ => Cell::Text(s),
    }
}

/// Header names are matched loosely because the files mix case and double spaces.
fn normalize(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ").to_lowercase()
}

/// RFC 4180 style: quoted fields may hold commas, doubled quotes and newlines; CR is dropped
/// so CRLF files read the same.
fn parse_records(text: &str) -> Result<Vec<(usize, Vec<String>)>, usize> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut records = Vec::new();
    let mut fields = Vec::new();
    let mut field = String::new();
    let mut in_quotes = false;
    let mut line = 1;
    let mut start_line = 1;
    let mut chars = text.chars().peekable();
    while let Some(ch) = chars.next() {
        if in_quotes {
            match ch {
                '"' if chars.peek() == Some(&'"') => {
                    chars.next();
                    field.push('"');
                }
                '"' => in_quotes = false,
                '\n' => {
                    line += 1;
                    field.push('\n');
                }
                _ => field.push(ch),
            }
            continue;
        }
        match ch {
            '"' => in_quotes = true,
            ',' => fields.push(std::mem::take(&mut field)),
            '\r' => {}
            '\n' => {
                fields.push(std::mem::take(&mut field));
                records.push((start_line, std::mem::take(&mut fields)));
                line += 1;
                start_line = line;
            }
            _ => field.push(ch),
        }
    }
    if in_quotes {
        return Err(start_line);
    }
    if !field.is_empty() || !fields.is_empty() {
        fields.push(field);
        records.push((start_line, fields));
    }
    Ok(records)
}

impl Csv {
    fn read(source: &InkSource, file: &str) -> Result<Csv, String> {
        let (name, text) = source.read(file)?;
        let records = parse_records(&text).map_err(|line| format!("{name}:{line}: unterminated quoted field"))?;
        Ok(Csv { name, records })
    }

    fn name(&self) -> String {
        self.name.clone()
    }

    /// Index of the first record holding a cell named `name`.
    fn header_row(&self, name: &str) -> Result<usize, String> {
        let want = normalize(name);
        self.records
            .iter()
            .position(|(_, cells)| cells.iter().any(|c| normalize(c) == want))
            .ok_or_else(|| format!("{}: no header line with a column '{name}'", self.name()))
    }

    fn column(&self, header: usize, name: &str) -> Result<usize, String> {
        let want = normalize(name);
        let (line, cells) = &self.records[header];
        let hits: Vec<usize> = (0..cells.len()).filter(|&i| normalize(&cells[i]) == want).collect();
        match hits.as_slice() {
            [i] => Ok(*i),
            [] => Err(format!("{}:{line}: no column '{name}'", self.name())),
            _ => Err(format!("{}:{line}: column '{name}' appears {} times", self.name(), hits.len())),
        }
    }

    /// The temperature column that belongs to `col`: in strains_moduli.csv several blocks
    /// share one temperature header text, so the block's own column left of it is used.
    fn temperature_left_of(&self, header: usize, col: usize) -> Result<usize, String> {
        let (line, cells) = &self.records[header];
        match col.checked_sub(1) {
            Some(t) if normalize(&cells[t]).starts_with("temp") => Ok(t),
            _ => Err(format!("{}:{line}: no temperature column left of '{}'", self.name(), cells[col])),
        }
    }

    fn header_name(&self, header: usize, col: usize) -> &str {
        self.records[header].1.get(col).map_or("", |s| s.trim())
    }

    /// Numeric rows of `cols` below the header, with their line numbers. Rows empty in all
    /// of `cols` are skipped (the blocks have different lengths); rows all text before the
    /// first number are sub-headers (unit lines, or strains_moduli.csv's "T,avg_LTNI_L"
    /// labels under its real header). Anything else that is not a number is an error.
    fn numeric(&self, header: usize, cols: &[usize]) -> Result<Vec<(usize, Vec<f64>)>, String> {
        let mut out: Vec<(usize, Vec<f64>)> = Vec::new();
        for (line, cells) in &self.records[header + 1..] {
            let kinds: Vec<Cell> = cols.iter().map(|&c| classify(cells.get(c).map(String::as_str))).collect();
            if kinds.iter().all(|k| matches!(k, Cell::Empty)) {
                continue;
            }
            if out.is_empty() && kinds.iter().all(|k| matches!(k, Cell::Text(_))) {
                continue;
            }
            let mut row = Vec::with_capacity(cols.len());
            for (kind, &c) in kinds.iter().zip(cols) {
                let col_name = self.header_name(header, c);
                match kind {
                    Cell::Num(v) => row.push(*v),
                    Cell::Empty => {
                        return Err(format!(
                            "{}:{line}: column {} ('{col_name}') is empty while the row has data",
                            self.name(),
                            c + 1
                        ));
                    }
                    Cell::Text(t) => {
                        return Err(format!(
                            "{}:{line}: column {} ('{col_name}'): '{t}' is not a number",
                            self.name(),
                            c + 1
                        ));
                    }
                }
            }
            out.push((*line, row));
        }
        if out.is_empty() {
            let names: Vec<&str> = cols.iter().map(|&c| self.header_name(header, c)).collect();
            return Err(format!("{}: no numeric data in columns {names:?}", self.name()));
        }
        Ok(out)
    }
}

fn require_increasing(file: &str, rows: &[(usize, Vec<f64>)]) -> Result<(), String> {
    for w in rows.windows(2) {
        if w[1].1[0] <= w[0].1[0] {
            return Err(format!(
                "{file}:{}: temperature {} does not increase (previous {})",
                w[1].0, w[1].1[0], w[0].1[0]
            ));
        }
    }
    Ok(())
}

fn column_of(rows: &[(usize, Vec<f64>)], k: usize) -> Vec<f64> {
    rows.iter().map(|(_, r)| r[k]).collect()
}

// ---------------------------------------------------------------------------------------
// Data
// ---------------------------------------------------------------------------------------

/// Mean and standard deviation of L/L0 along the director (actuation_strain_vs_T.csv).
#[derive(Clone, Debug, Serialize)]
pub struct StrainCurve {
    pub temps: Vec<f64>,
    pub mean: Vec<f64>,
    pub std: Vec<f64>,
}

/// The second, coarser L/L0 and W/W0 set of strains_moduli.csv.
#[derive(Clone, Debug, Serialize)]
pub struct LengthWidth {
    pub temps: Vec<f64>,
    pub length: Vec<f64>,
    pub width: Vec<f64>,
}

/// One blocked-force run: temperature and axial stress (MPa, tensile positive) in the order
/// recorded, including the hold and unloading after the heating ramp.
#[derive(Clone, Debug, Serialize)]
pub struct StressSample {
    pub label: String,
    pub temps: Vec<f64>,
    pub stress_mpa: Vec<f64>,
}

impl StressSample {
    /// The heating ramp: the points up to the first maximum of temperature, dropping any
    /// that do not advance in temperature so the branch can be interpolated.
    pub fn heating_branch(&self) -> (Vec<f64>, Vec<f64>) {
        let mut end = 0;
        for (i, &t) in self.temps.iter().enumerate() {
            if t > self.temps[end] {
                end = i;
            }
        }
        let mut ts: Vec<f64> = Vec::new();
        let mut ss = Vec::new();
        for i in 0..self.temps.len().min(end + 1) {
            if ts.last().is_none_or(|&last| self.temps[i] > last) {
                ts.push(self.temps[i]);
                ss.push(self.stress_mpa[i]);
            }
        }
        (ts, ss)
    }
}

/// Young's modulus vs temperature, MPa; `std` is empty where the file gives none.
#[derive(Clone, Debug, Serialize)]
pub struct ModulusCurve {
    pub temps: Vec<f64>,
    pub mean_mpa: Vec<f64>,
    pub std_mpa: Vec<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct InkData {
    pub ink: Ink,
    pub strain: StrainCurve,
    pub length_width: LengthWidth,
    pub blocked: Vec<StressSample>,
    /// youngs_modulus_vs_T.csv (mean and std); the modulus used for the blocked stress.
    pub modulus: ModulusCurve,
    /// The modulus block of strains_moduli.csv (mean only; differs from `modulus` at room
    /// temperature, see docs/validation.md).
    pub modulus_alt: ModulusCurve,
}

/// Reads everything the validation uses for one ink from the three CSV files of `source`.
pub fn load_ink(source: &InkSource, ink: Ink) -> Result<InkData, String> {
    let lab = ink.label();

    let act = Csv::read(source, ACTUATION_FILE)?;
    let h = act.header_row("temp [C]")?;
    let cols =
        [act.column(h, "temp [C]")?, act.column(h, &format!("AVG {lab}"))?, act.column(h, &format!("STD {lab}"))?];
    let rows = act.numeric(h, &cols)?;
    require_increasing(&act.name(), &rows)?;
    if rows.len() < 4 {
        return Err(format!("{}: only {} {lab} strain points", act.name(), rows.len()));
    }
    if let Some((line, _)) = rows.iter().find(|(_, r)| r[1] <= 0.0 || r[2] < 0.0) {
        return Err(format!("{}:{line}: L/L0 must be > 0 and its std ≥ 0", act.name()));
    }
    let strain = StrainCurve { temps: column_of(&rows, 0), mean: column_of(&rows, 1), std: column_of(&rows, 2) };

    let sm = Csv::read(source, STRAINS_MODULI_FILE)?;
    let h = sm.header_row(&format!("Temp_{lab}1"))?;
    let len_col = sm.column(h, &format!("Avg Normalized Length L/L0 ({lab})"))?;
    let cols =
        [sm.temperature_left_of(h, len_col)?, len_col, sm.column(h, &format!("Avg Normalized Width W/W0 ({lab})"))?];
    let rows = sm.numeric(h, &cols)?;
    let length_width =
        LengthWidth { temps: column_of(&rows, 0), length: column_of(&rows, 1), width: column_of(&rows, 2) };

    let mod_col = sm.column(h, &format!("Avg Youngs Modulus of {lab} [Mpa]"))?;
    let rows = sm.numeric(h, &[sm.temperature_left_of(h, mod_col)?, mod_col])?;
    let modulus_alt = ModulusCurve { temps: column_of(&rows, 0), mean_mpa: column_of(&rows, 1), std_mpa: vec![] };

    let mut blocked = Vec::new();
    for k in 1.. {
        let t_name = format!("Temp_{lab}{k}");
        if sm.column(h, &t_name).is_err() {
            break;
        }
        let cols = [sm.column(h, &t_name)?, sm.column(h, &format!("stress_Mpa_{lab}{k}"))?];
        let rows = sm.numeric(h, &cols)?;
        blocked.push(StressSample {
            label: format!("{lab}{k}"),
            temps: column_of(&rows, 0),
            stress_mpa: column_of(&rows, 1),
        });
    }
    if blocked.is_empty() {
        return Err(format!("{}: no blocked-stress samples for {lab}", sm.name()));
    }

    let ym = Csv::read(source, MODULUS_FILE)?;
    let h = ym.header_row("Temp")?;
    let cols = [ym.column(h, "Temp")?, ym.column(h, &format!("{lab}avg"))?, ym.column(h, &format!("{lab}stdev"))?];
    let rows = ym.numeric(h, &cols)?;
    require_increasing(&ym.name(), &rows)?;
    if let Some((line, _)) = rows.iter().find(|(_, r)| r[1] <= 0.0) {
        return Err(format!("{}:{line}: Young's modulus must be > 0", ym.name()));
    }
    let modulus =
        ModulusCurve { temps: column_of(&rows, 0), mean_mpa: column_of(&rows, 1), std_mpa: column_of(&rows, 2) };

    Ok(InkData { ink, strain, length_width, blocked, modulus, modulus_alt })
}

// ---------------------------------------------------------------------------------------
// Free-strip model and its fit
// ---------------------------------------------------------------------------------------

/// L/L0 along the director of a free strip, stress-free at `t_ref` (docs/model.md §3.3).
pub fn free_strip_length(law: &OrderLaw, t_ref: f64, t: f64) -> f64 {
    spontaneous_stretch(law.order(t_ref), law.order(t))
}

/// Model − data at each temperature.
pub fn residuals(law: &OrderLaw, t_ref: f64, temps: &[f64], data: &[f64]) -> Vec<f64> {
    temps.iter().zip(data).map(|(&t, &y)| free_strip_length(law, t_ref, t) - y).collect()
}

pub fn sum_of_squares(law: &OrderLaw, t_ref: f64, temps: &[f64], data: &[f64]) -> f64 {
    residuals(law, t_ref, temps, data).iter().map(|r| r * r).sum()
}

/// s and ∂s/∂(Q0, T_NI, c).
fn order_and_gradient(law: &OrderLaw, t: f64) -> (f64, [f64; 3]) {
    let sig = OrderLaw { q0: 1.0, ..*law }.order(t);
    let s = law.q0 * sig;
    let w = law.q0 * sig * (1.0 - sig) / law.c;
    let z = (t - law.t_ni) / law.c;
    (s, [sig, w, w * z])
}

/// Residuals and their analytic Jacobian with respect to (Q0, T_NI, c).
fn residuals_and_jacobian(law: &OrderLaw, t_ref: f64, temps: &[f64], data: &[f64]) -> (Vec<f64>, Vec<[f64; 3]>) {
    let (qr, dqr) = order_and_gradient(law, t_ref);
    let mut r = Vec::with_capacity(temps.len());
    let mut jac = Vec::with_capacity(temps.len());
    for (&t, &y) in temps.iter().zip(data) {
        let (qe, dqe) = order_and_gradient(law, t);
        let lam = spontaneous_stretch(qr, qe);
        // λ³ = (1 − qr)(1 + 2qe) / ((1 + 2qr)(1 − qe)), differentiated through its logarithm.
        let dl_dqr = lam / 3.0 * (-1.0 / (1.0 - qr) - 2.0 / (1.0 + 2.0 * qr));
        let dl_dqe = lam / 3.0 * (1.0 / (1.0 - qe) + 2.0 / (1.0 + 2.0 * qe));
        r.push(lam - y);
        jac.push(std::array::from_fn(|k| dl_dqr * dqr[k] + dl_dqe * dqe[k]));
    }
    (r, jac)
}

/// max_j |J_j·r| / (‖J_j‖ ‖r‖): the MINPACK stationarity measure, invariant to how each
/// parameter is scaled, 0 at a least-squares optimum.
fn gradient_cosine(jac: &[[f64; 3]], r: &[f64]) -> f64 {
    let rn = r.iter().map(|v| v * v).sum::<f64>().sqrt();
    (0..3)
        .map(|k| {
            let jr: f64 = jac.iter().zip(r).map(|(j, v)| j[k] * v).sum();
            let jn = jac.iter().map(|j| j[k] * j[k]).sum::<f64>().sqrt();
            if jn == 0.0 || rn == 0.0 { 0.0 } else { jr.abs() / (jn * rn) }
        })
        .fold(0.0, f64::max)
}

/// The fit works in x = (logit Q0, T_NI, ln c) so that Q0 ∈ (0, 1) and c > 0 hold without
/// an active-set method; the bounds on x keep Q0 strictly inside (0, 1) in floating point.
const X_MIN: [f64; 3] = [-30.0, -1e4, -20.0];
const X_MAX: [f64; 3] = [30.0, 1e4, 10.0];

fn law_from_x(x: &[f64; 3]) -> OrderLaw {
    OrderLaw { q0: 1.0 / (1.0 + (-x[0]).exp()), t_ni: x[1], c: x[2].exp() }
}

fn x_from_law(law: &OrderLaw) -> [f64; 3] {
    [(law.q0 / (1.0 - law.q0)).ln(), law.t_ni, law.c.ln()]
}

/// Iteration limit and stationarity tolerance of the fit.
const LM: Settings = Settings { max_iterations: 2000, gradient_tolerance: 1e-12 };

fn evaluate(x: &[f64; 3], t_ref: f64, temps: &[f64], data: &[f64]) -> Option<Residuals> {
    let law = law_from_x(x);
    let (r, jp) = residuals_and_jacobian(&law, t_ref, temps, data);
    let sse: f64 = r.iter().map(|v| v * v).sum();
    if !sse.is_finite() || jp.iter().flatten().any(|v| !v.is_finite()) {
        return None;
    }
    let gcos = gradient_cosine(&jp, &r);
    let chain = [law.q0 * (1.0 - law.q0), 1.0, law.c];
    let jx = jp.iter().map(|row| std::array::from_fn(|k| row[k] * chain[k])).collect();
    Some(Residuals { r, jx, sse, gcos })
}

/// Levenberg–Marquardt (`optimize::levenberg_marquardt`) on the fit, from one start.
fn levenberg_marquardt(x0: [f64; 3], t_ref: f64, temps: &[f64], data: &[f64]) -> Option<[f64; 3]> {
    minimise(x0, (X_MIN, X_MAX), &LM, &|x| evaluate(x, t_ref, temps, data)).map(|(x, _)| x)
}

/// Result of fitting (Q0, T_NI, c) to one mean L/L0 curve.
#[derive(Clone, Debug, Serialize)]
pub struct OrderFit {
    pub law: OrderLaw,
    /// Stress-free reference temperature: the first measured one.
    pub t_ref: f64,
    /// s(T_ref), the order the strip starts from (s(T_ref) < Q0 unless T_ref ≪ T_NI).
    pub q_ref: f64,
    pub temps: Vec<f64>,
    pub data: Vec<f64>,
    /// Model − data at each temperature.
    pub residuals: Vec<f64>,
    pub sse: f64,
    pub rms: f64,
    pub max_abs_residual: f64,
    /// Stationarity at the optimum, see `gradient_cosine`.
    pub gradient_cosine: f64,
    pub starts: usize,
    /// Starts that ended within 1e-9 relative of the best sum of squares.
    pub starts_at_optimum: usize,
}

/// Unweighted nonlinear least squares of the free-strip L/L0(T) to `data` over
/// (Q0, T_NI, c), Q0 ∈ (0, 1), c > 0, by Levenberg–Marquardt from a grid of starts. The
/// measured std is not used as a weight: it is near zero at the reference point by
/// construction and does not reflect the model error that dominates the residual.
pub fn fit_order_law(temps: &[f64], data: &[f64]) -> Result<OrderFit, String> {
    if temps.len() != data.len() || temps.len() < 4 {
        return Err(format!("fit needs ≥ 4 (T, L/L0) pairs, got {} and {}", temps.len(), data.len()));
    }
    if temps.iter().chain(data).any(|v| !v.is_finite()) || data.iter().any(|&y| y <= 0.0) {
        return Err("fit data must be finite with L/L0 > 0".into());
    }
    if temps.windows(2).any(|w| w[1] <= w[0]) {
        return Err("fit temperatures must increase".into());
    }
    let t_ref = temps[0];
    let (t_lo, t_hi) = (temps[0], temps[temps.len() - 1]);

    let mut finals: Vec<([f64; 3], f64)> = Vec::new();
    let mut starts = 0;
    for q0 in [0.2, 0.4, 0.6, 0.8, 0.95] {
        for frac in [0.1, 0.3, 0.5, 0.7, 0.9] {
            for c in [1.0, 3.0, 10.0, 30.0] {
                starts += 1;
                let law0 = OrderLaw { q0, t_ni: t_lo + frac * (t_hi - t_lo), c };
                if let Some(x) = levenberg_marquardt(x_from_law(&law0), t_ref, temps, data) {
                    let sse = sum_of_squares(&law_from_x(&x), t_ref, temps, data);
                    if sse.is_finite() {
                        finals.push((x, sse));
                    }
                }
            }
        }
    }
    let &(x_best, sse) =
        finals.iter().min_by(|a, b| a.1.total_cmp(&b.1)).ok_or("no start of the fit gave a finite sum of squares")?;
    let starts_at_optimum = finals.iter().filter(|f| f.1 <= sse * (1.0 + 1e-9)).count();

    let law = law_from_x(&x_best);
    let (r, jp) = residuals_and_jacobian(&law, t_ref, temps, data);
    Ok(OrderFit {
        law,
        t_ref,
        q_ref: law.order(t_ref),
        temps: temps.to_vec(),
        data: data.to_vec(),
        rms: (sse / r.len() as f64).sqrt(),
        max_abs_residual: r.iter().fold(0.0, |m, v| f64::max(m, v.abs())),
        gradient_cosine: gradient_cosine(&jp, &r),
        residuals: r,
        sse,
        starts,
        starts_at_optimum,
    })
}

/// The measured curve past its minimum, where a monotone sigmoid cannot follow a rise
/// (LTNI above 68 °C).
#[derive(Clone, Debug, Serialize)]
pub struct RiseSummary {
    pub t_min: f64,
    pub data_min: f64,
    pub t_end: f64,
    pub data_end: f64,
    /// data_end − data_min.
    pub rise: f64,
    pub model_at_t_min: f64,
    pub model_end: f64,
    pub points_above: usize,
    /// rms of the residual for T > t_min and for T ≤ t_min.
    pub rms_above: f64,
    pub rms_below: f64,
    pub max_abs_residual_above: f64,
}

pub fn rise_summary(fit: &OrderFit) -> RiseSummary {
    let n = fit.temps.len();
    let i_min = (0..n).min_by(|&a, &b| fit.data[a].total_cmp(&fit.data[b])).unwrap_or(0);
    let rms = |r: &[f64]| {
        if r.is_empty() { 0.0 } else { (r.iter().map(|v| v * v).sum::<f64>() / r.len() as f64).sqrt() }
    };
    let below = &fit.residuals[..=i_min.min(n.saturating_sub(1))];
    let above = &fit.residuals[(i_min + 1).min(n)..];
    RiseSummary {
        t_min: fit.temps[i_min],
        data_min: fit.data[i_min],
        t_end: fit.temps[n - 1],
        data_end: fit.data[n - 1],
        rise: fit.data[n - 1] - fit.data[i_min],
        model_at_t_min: fit.data[i_min] + fit.residuals[i_min],
        model_end: fit.data[n - 1] + fit.residuals[n - 1],
        points_above: above.len(),
        rms_above: rms(above),
        rms_below: rms(below),
        max_abs_residual_above: above.iter().fold(0.0, |m, v| f64::max(m, v.abs())),
    }
}

// ---------------------------------------------------------------------------------------
// Presets
// ---------------------------------------------------------------------------------------

// ---------------------------------------------------------------------------------------
// Blocked stress
// ---------------------------------------------------------------------------------------

/// σ_nn / G of a strip held at its reference length along the director with free lateral
/// faces: the lateral stretches stay 1 and the pressure cancels the lateral stress, leaving
/// σ_nn = G (a∥ − a⊥).
pub fn blocked_stress_over_g(law: &OrderLaw, t_ref: f64, t: f64) -> f64 {
    let (a_perp, a_par) = step_ratios(law.order(t_ref), law.order(t));
    a_par - a_perp
}

/// k(T) = a⊥^(2/3) a∥^(1/3): about the free strip's natural state at T, F0 A F0ᵀ = k I, so
/// the neo-classical law is neo-Hookean there with shear modulus G k, and a Young's modulus
/// measured at T from that state means G = E(T) / (3 k(T)), not E(T)/3 (k(T_ref) = 1).
pub fn free_state_modulus_factor(law: &OrderLaw, t_ref: f64, t: f64) -> f64 {
    let (a_perp, a_par) = step_ratios(law.order(t_ref), law.order(t));
    (a_perp * a_perp * a_par).cbrt()
}

/// Linear interpolation; `None` outside [xs[0], xs[n−1]].
fn interpolate(xs: &[f64], ys: &[f64], x: f64) -> Option<f64> {
    let n = xs.len();
    if n == 0 || x < xs[0] || x > xs[n - 1] {
        return None;
    }
    if n == 1 {
        return Some(ys[0]);
    }
    let i = xs.partition_point(|&v| v <= x).clamp(1, n - 1);
    let (x0, x1) = (xs[i - 1], xs[i]);
    let w = if x1 > x0 { (x - x0) / (x1 - x0) } else { 0.0 };
    Some(ys[i - 1] + w * (ys[i] - ys[i - 1]))
}

/// Spacing of the common temperatures onto which the blocked-stress runs are interpolated.
pub const BLOCKED_STEP: f64 = 5.0;

#[derive(Clone, Debug, Serialize)]
pub struct BlockedRow {
    pub t: f64,
    /// Mean and sample std of the runs interpolated to `t`.
    pub measured_mean_mpa: f64,
    pub measured_std_mpa: f64,
    /// G = E(T_ref)/3.
    pub predicted_e_ref_mpa: f64,
    /// G = E at the hottest measured modulus temperature / 3.
    pub predicted_e_hot_mpa: f64,
    /// G = E_hot / (3 k(T_hot)), the G the model itself needs to show E_hot at T_hot.
    pub predicted_e_hot_model_mpa: f64,
    /// E(T), interpolated in youngs_modulus_vs_T.csv, held constant outside its range.
    pub e_local_mpa: f64,
    /// G = E(T)/3.
    pub predicted_e_local_mpa: f64,
    pub ratio_e_ref: f64,
    pub ratio_e_hot: f64,
    pub ratio_e_hot_model: f64,
    pub ratio_e_local: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct BlockedComparison {
    pub ink: Ink,
    pub law: OrderLaw,
    pub t_ref: f64,
    pub t_e_ref: f64,
    pub e_ref_mpa: f64,
    pub t_e_hot: f64,
    pub e_hot_mpa: f64,
    /// k(T_hot), see [`free_state_modulus_factor`].
    pub k_hot: f64,
    pub samples: usize,
    pub rows: Vec<BlockedRow>,
}

/// Predicted vs measured blocked stress on every `BLOCKED_STEP` °C that all runs' heating
/// ramps cover, with E from youngs_modulus_vs_T.csv.
pub fn blocked_comparison(data: &InkData, law: &OrderLaw, t_ref: f64) -> Result<BlockedComparison, String> {
    let m = &data.modulus;
    let e_ref = interpolate(&m.temps, &m.mean_mpa, t_ref)
        .ok_or_else(|| format!("{MODULUS_FILE}: T_ref = {t_ref} °C is outside the measured modulus range"))?;
    let (t_hot, e_hot) = match (m.temps.last(), m.mean_mpa.last()) {
        (Some(&t), Some(&e)) => (t, e),
        _ => return Err(format!("{MODULUS_FILE}: no modulus data")),
    };
    let k_hot = free_state_modulus_factor(law, t_ref, t_hot);
    let (t0, t1) = (m.temps[0], t_hot);
    let e_local = |t: f64| interpolate(&m.temps, &m.mean_mpa, t.clamp(t0, t1)).unwrap_or(e_hot);

    let branches: Vec<(Vec<f64>, Vec<f64>)> = data.blocked.iter().map(StressSample::heating_branch).collect();
    let mut lo = f64::NEG_INFINITY;
    let mut hi = f64::INFINITY;
    for (sample, (ts, _)) in data.blocked.iter().zip(&branches) {
        match (ts.first(), ts.last()) {
            (Some(&a), Some(&b)) => {
                lo = lo.max(a);
                hi = hi.min(b);
            }
            _ => {
                return Err(format!("{STRAINS_MODULI_FILE}: sample {} is empty", sample.label));
            }
        }
    }
    let first = (lo / BLOCKED_STEP).ceil() as i64;
    let last = (hi / BLOCKED_STEP).floor() as i64;
    if first > last {
        return Err(format!(
            "{STRAINS_MODULI_FILE}: the {} runs share no {BLOCKED_STEP} °C grid point",
            data.ink.label()
        ));
    }

    let mut rows = Vec::new();
    for k in first..=last {
        let t = k as f64 * BLOCKED_STEP;
        let vals: Vec<f64> = branches.iter().filter_map(|(ts, ss)| interpolate(ts, ss, t)).collect();
        let n = vals.len() as f64;
        let mean = vals.iter().sum::<f64>() / n;
        let std = if vals.len() > 1 {
            (vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
        } else {
            0.0
        };
        let per_g = blocked_stress_over_g(law, t_ref, t);
        let e_loc = e_local(t);
        let (p_ref, p_hot, p_loc) = (e_ref / 3.0 * per_g, e_hot / 3.0 * per_g, e_loc / 3.0 * per_g);
        rows.push(BlockedRow {
            t,
            measured_mean_mpa: mean,
            measured_std_mpa: std,
            predicted_e_ref_mpa: p_ref,
            predicted_e_hot_mpa: p_hot,
            predicted_e_hot_model_mpa: p_hot / k_hot,
            e_local_mpa: e_loc,
            predicted_e_local_mpa: p_loc,
            ratio_e_ref: p_ref / mean,
            ratio_e_hot: p_hot / mean,
            ratio_e_hot_model: p_hot / k_hot / mean,
            ratio_e_local: p_loc / mean,
        });
    }
    Ok(BlockedComparison {
        ink: data.ink,
        law: *law,
        t_ref,
        t_e_ref: t_ref,
        e_ref_mpa: e_ref,
        t_e_hot: t_hot,
        e_hot_mpa: e_hot,
        k_hot,
        samples: data.blocked.len(),
        rows,
    })
}

// ---------------------------------------------------------------------------------------
// Report
// ---------------------------------------------------------------------------------------

#[derive(Clone, Debug, Serialize)]
pub struct InkSummary {
    pub ink: Ink,
    pub fit: OrderFit,
    pub preset: OrderLaw,
    pub preset_rms: f64,
    pub rise: RiseSummary,
    pub blocked: BlockedComparison,
}

#[derive(Clone, Debug, Serialize)]
pub struct InkReport {
    /// Where the data was read from.
    pub data: String,
    pub inks: Vec<InkSummary>,
    /// The CSV files written.
    pub files: Vec<PathBuf>,
}

/// Fit, rise and blocked-stress comparison of one ink, without writing anything.
pub fn analyse_ink(source: &InkSource, ink: Ink) -> Result<(InkData, InkSummary), String> {
    let data = load_ink(source, ink)?;
    let fit = fit_order_law(&data.strain.temps, &data.strain.mean)?;
    let preset_law = preset(ink.label()).ok_or("missing preset")?;
    let preset_rms = (sum_of_squares(&preset_law, fit.t_ref, &fit.temps, &fit.data) / fit.temps.len() as f64).sqrt();
    let rise = rise_summary(&fit);
    let blocked = blocked_comparison(&data, &fit.law, fit.t_ref)?;
    Ok((data, InkSummary { ink, fit, preset: preset_law, preset_rms, rise, blocked }))
}

fn write_file(path: &Path, text: &str, files: &mut Vec<PathBuf>) -> Result<(), String> {
    fs::write(path, text).map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
    files.push(path.to_path_buf());
    Ok(())
}

/// Writes, per ink, `ink_strain_<ink>.csv` (data, model and residual at the measured
/// temperatures), `ink_strain_model_<ink>.csv` (fitted and preset curves every 0.5 °C) and
/// `ink_blocked_<ink>.csv` (the blocked-stress table) into `out_dir`.
pub fn write_report(source: &InkSource, out_dir: &Path) -> Result<InkReport, String> {
    fs::create_dir_all(out_dir).map_err(|e| format!("{}: cannot create: {e}", out_dir.display()))?;
    let mut inks = Vec::new();
    let mut files = Vec::new();
    for ink in Ink::ALL {
        let (data, summary) = analyse_ink(source, ink)?;
        let name = ink.label().to_lowercase();
        let fit = &summary.fit;

        let mut s = String::from("T_C,L_over_L0_mean,L_over_L0_std,model,residual\n");
        for i in 0..fit.temps.len() {
            let _ = writeln!(
                s,
                "{},{:.6},{:.6},{:.6},{:.6}",
                fit.temps[i],
                fit.data[i],
                data.strain.std[i],
                fit.data[i] + fit.residuals[i],
                fit.residuals[i]
            );
        }
        write_file(&out_dir.join(format!("ink_strain_{name}.csv")), &s, &mut files)?;

        let mut s = String::from("T_C,model_fit,model_preset\n");
        let t_end = fit.temps[fit.temps.len() - 1];
        let steps = ((t_end - fit.t_ref) / 0.5).round() as usize;
        for k in 0..=steps {
            let t = fit.t_ref + 0.5 * k as f64;
            let _ = writeln!(
                s,
                "{t},{:.6},{:.6}",
                free_strip_length(&fit.law, fit.t_ref, t),
                free_strip_length(&summary.preset, fit.t_ref, t)
            );
        }
        write_file(&out_dir.join(format!("ink_strain_model_{name}.csv")), &s, &mut files)?;

        let b = &summary.blocked;
        // The moduli go in columns, not a comment line, so plain CSV readers take the file.
        let mut s = String::from(
            "T_C,measured_mean_MPa,measured_std_MPa,E_ref_MPa,E_hot_MPa,k_hot,E_local_MPa,\
             predicted_E_ref_MPa,predicted_E_hot_MPa,predicted_E_hot_model_MPa,\
             predicted_E_local_MPa,ratio_E_ref,ratio_E_hot,ratio_E_hot_model,ratio_E_local\n",
        );
        for r in &b.rows {
            let _ = writeln!(
                s,
                "{},{:.6},{:.6},{},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.4},{:.4},{:.4},{:.4}",
                r.t,
                r.measured_mean_mpa,
                r.measured_std_mpa,
                b.e_ref_mpa,
                b.e_hot_mpa,
                b.k_hot,
                r.e_local_mpa,
                r.predicted_e_ref_mpa,
                r.predicted_e_hot_mpa,
                r.predicted_e_hot_model_mpa,
                r.predicted_e_local_mpa,
                r.ratio_e_ref,
                r.ratio_e_hot,
                r.ratio_e_hot_model,
                r.ratio_e_local
            );
        }
        write_file(&out_dir.join(format!("ink_blocked_{name}.csv")), &s, &mut files)?;
        inks.push(summary);
    }
    Ok(InkReport { data: source.describe(), inks, files })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::inks::{HTNI, LTNI, PRESET_T_REF, preset_names};
    use crate::material::lce::{Director, Lce};

    fn data_dir() -> InkSource {
        InkSource::Embedded
    }

    fn scratch_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("morphgen_inks_{}_{tag}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    fn fit_of(ink: Ink) -> (InkData, OrderFit) {
        let data = load_ink(&data_dir(), ink).unwrap();
        let fit = fit_order_law(&data.strain.temps, &data.strain.mean).unwrap();
        (data, fit)
    }

    fn rms_bound(ink: Ink) -> f64 {
        match ink {
            Ink::Ltni => 0.015,
            Ink::Htni => 0.026,
        }
    }

    #[test]
    fn csv_records_handle_quotes_bom_and_crlf() {
        let text = "\u{feff}a,\"b, with comma\",\"say \"\"hi\"\"\"\r\n,,3\r\n\"multi\nline\",4\n";
        let rec = parse_records(text).unwrap();
        assert_eq!(rec.len(), 3);
        assert_eq!(rec[0], (1, vec!["a".into(), "b, with comma".into(), "say \"hi\"".into()]));
        assert_eq!(rec[1], (2, vec!["".into(), "".into(), "3".into()]));
        assert_eq!(rec[2], (3, vec!["multi\nline".into(), "4".into()]));
        assert_eq!(parse_records("a,\"open\n"), Err(1));
    }

    #[test]
    fn reader_errors_name_file_and_line() {
        let dir = scratch_dir("bad");
        let src = InkSource::Dir(dir.clone());
        let err = load_ink(&src, Ink::Ltni).unwrap_err();
        assert!(err.contains(ACTUATION_FILE) && err.contains("cannot read") && err.contains(DATA_ENV), "{err}");

        let good = data_dir().read(ACTUATION_FILE).unwrap().1;
        let mut lines: Vec<&str> = good.lines().collect();
        lines[4] = "35,0.92x,0.003,,0.99,0.006";
        fs::write(dir.join(ACTUATION_FILE), lines.join("\n")).unwrap();
        let err = load_ink(&src, Ink::Ltni).unwrap_err();
        assert!(err.contains(&format!("{ACTUATION_FILE}:5:")) && err.contains("0.92x"), "{err}");
        lines[4] = "35,,0.003,,0.99,0.006";
        fs::write(dir.join(ACTUATION_FILE), lines.join("\n")).unwrap();
        let err = load_ink(&src, Ink::Ltni).unwrap_err();
        assert!(err.contains(&format!("{ACTUATION_FILE}:5:")) && err.contains("empty"), "{err}");
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn reader_reads_the_ink_files() {
        for ink in Ink::ALL {
            let d = load_ink(&data_dir(), ink).unwrap();
            assert_eq!(d.strain.temps.len(), 50);
            assert_eq!((d.strain.temps[0], d.strain.mean[0]), (25.0, 1.0));
            assert_eq!(d.strain.temps[49], 150.0);
            assert_eq!(d.blocked.len(), 3);
            assert!(d.blocked.iter().all(|s| s.temps.len() > 30));
            assert_eq!(d.modulus.temps.len(), 12);
            assert_eq!(d.modulus.temps[0], 25.0);
            assert!(!d.length_width.temps.is_empty() && !d.modulus_alt.temps.is_empty());
        }
        let l = load_ink(&data_dir(), Ink::Ltni).unwrap();
        assert_eq!(l.modulus.mean_mpa[0], 1.3365);
        assert_eq!(l.blocked[0].temps[0], 28.67);
        assert_eq!(l.blocked[0].stress_mpa[0], 0.00919398);
        // The LTNI length block carries a text sub-header ("T,avg_LTNI_L") under the header.
        assert_eq!((l.length_width.temps[0], l.length_width.length[0]), (22.0, 1.0));
        let h = load_ink(&data_dir(), Ink::Htni).unwrap();
        assert_eq!(h.modulus.mean_mpa[0], 7.321975);
        assert_eq!(h.modulus_alt.mean_mpa[0], 11.43702191);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let (data, _) = fit_of(Ink::Htni);
        let (t, y) = (&data.strain.temps, &data.strain.mean);
        let law = OrderLaw { q0: 0.7, t_ni: 100.0, c: 12.0 };
        let (_, jac) = residuals_and_jacobian(&law, t[0], t, y);
        for k in 0..3 {
            let mut p = [law.q0, law.t_ni, law.c];
            let h = 1e-6 * p[k];
            p[k] += h;
            let up = residuals(&OrderLaw { q0: p[0], t_ni: p[1], c: p[2] }, t[0], t, y);
            p[k] -= 2.0 * h;
            let dn = residuals(&OrderLaw { q0: p[0], t_ni: p[1], c: p[2] }, t[0], t, y);
            for i in 0..t.len() {
                let fd = (up[i] - dn[i]) / (2.0 * h);
                assert!((fd - jac[i][k]).abs() < 1e-7 * (1.0 + fd.abs()), "k={k} i={i}");
            }
        }
    }

    /// Independent of the LM solver: a coarse grid over the whole admissible box.
    fn grid_minimum(t: &[f64], y: &[f64]) -> (f64, OrderLaw) {
        let mut best = (f64::INFINITY, OrderLaw { q0: 0.5, t_ni: 0.0, c: 1.0 });
        for it in 0..=140 {
            let t_ni = 20.0 + it as f64;
            for ic in 0..=30 {
                let c = 0.25 * 1.2f64.powi(ic);
                for iq in 1..=99 {
                    let law = OrderLaw { q0: 0.01 * iq as f64, t_ni, c };
                    let s = sum_of_squares(&law, t[0], t, y);
                    if s < best.0 {
                        best = (s, law);
                    }
                }
            }
        }
        best
    }

    #[test]
    fn fit_reaches_the_least_squares_optimum() {
        for ink in Ink::ALL {
            let (_, fit) = fit_of(ink);
            let (t, y) = (&fit.temps, &fit.data);
            let l = fit.law;
            println!(
                "{}: Q0 = {:.6}, T_NI = {:.6} C, c = {:.6} C, T_ref = {} C, s(T_ref) = {:.6}, rms = {:.6}, \
                 max|r| = {:.6}, SSE = {:.6e}, gcos = {:.2e}, starts at optimum {}/{}",
                ink.label(),
                l.q0,
                l.t_ni,
                l.c,
                fit.t_ref,
                fit.q_ref,
                fit.rms,
                fit.max_abs_residual,
                fit.sse,
                fit.gradient_cosine,
                fit.starts_at_optimum,
                fit.starts
            );
            let rs: Vec<String> = t.iter().zip(&fit.residuals).map(|(t, r)| format!("{t}:{r:+.4}")).collect();
            println!("  residuals (model - data): {}", rs.join(" "));
            assert!(fit.rms <= rms_bound(ink), "{}: rms {}", ink.label(), fit.rms);
            assert!(l.q0 > 0.0 && l.q0 < 1.0 && l.c > 0.0);

            // Stationarity, analytic: every Jacobian column is orthogonal to r to 1e-9.
            assert!(fit.gradient_cosine < 1e-9, "gcos {}", fit.gradient_cosine);
            // Stationarity, by central differences of S: a relative change ε of any
            // parameter changes S by less than 1e-6 ε S to first order.
            let p = [l.q0, l.t_ni, l.c];
            for k in 0..3 {
                let h = 1e-6 * p[k];
                let mut q = p;
                q[k] += h;
                let up = sum_of_squares(&OrderLaw { q0: q[0], t_ni: q[1], c: q[2] }, t[0], t, y);
                q[k] -= 2.0 * h;
                let dn = sum_of_squares(&OrderLaw { q0: q[0], t_ni: q[1], c: q[2] }, t[0], t, y);
                let dlog = (up - dn) / 2e-6;
                println!("  p_{k} dS/dp_{k} / S = {:.2e}", dlog / fit.sse);
                assert!(dlog.abs() <= 1e-6 * fit.sse, "{}: k={k} {dlog}", ink.label());
            }

            let (s_grid, g) = grid_minimum(t, y);
            println!("  grid minimum S = {s_grid:.6e} at Q0 = {:.2}, T_NI = {}, c = {:.3}", g.q0, g.t_ni, g.c);
            assert!(s_grid >= fit.sse - 1e-9, "{}: grid {s_grid} < fit {}", ink.label(), fit.sse);
        }
    }

    fn digits_tolerance(x: f64) -> f64 {
        // Half a unit in the 4th significant digit, with a margin for the fit's own noise.
        0.55 * 10f64.powi(x.abs().log10().floor() as i32 - 3)
    }

    #[test]
    fn presets_match_fit_and_meet_the_rms_bound() {
        for ink in Ink::ALL {
            let (_, fit) = fit_of(ink);
            let p = preset(ink.label()).unwrap();
            for (name, a, b) in [("q0", p.q0, fit.law.q0), ("t_ni", p.t_ni, fit.law.t_ni), ("c", p.c, fit.law.c)] {
                assert!((a - b).abs() <= digits_tolerance(b), "{} preset {name} = {a}, fit gives {b:.6}", ink.label());
            }
            let rms = (sum_of_squares(&p, PRESET_T_REF, &fit.temps, &fit.data) / fit.temps.len() as f64).sqrt();
            println!("{} preset rms = {rms:.6}", ink.label());
            assert!(rms <= rms_bound(ink));
        }
    }

    #[test]
    fn data_source_override() {
        let dir = |d: &str| InkSource::Dir(PathBuf::from(d));
        assert_eq!(InkSource::resolve_from(None, Some("/x/inks".into())), dir("/x/inks"));
        assert_eq!(InkSource::resolve_from(Some("/y".into()), Some("/x/inks".into())), dir("/y"));
        assert_eq!(InkSource::resolve_from(None, None), InkSource::Embedded);
        assert_eq!(InkSource::resolve_from(None, Some("".into())), InkSource::Embedded);
    }

    #[test]
    fn embedded_copy_equals_the_project_files() {
        // A folder read and the compiled-in copy give the same data (the binary's copy is
        // not stale), and the folder needs no checkout beside the binary at run time.
        let folder = InkSource::Dir(PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/data/inks")));
        for ink in Ink::ALL {
            let a = serde_json::to_string(&load_ink(&folder, ink).unwrap()).unwrap();
            let b = serde_json::to_string(&load_ink(&InkSource::Embedded, ink).unwrap()).unwrap();
            assert_eq!(a, b);
        }
    }

    #[test]
    fn preset_lookup() {
        assert_eq!(preset_names(), &["ltni", "htni"]);
        assert_eq!(preset("LTNI"), Some(LTNI));
        assert_eq!(preset("Htni"), Some(HTNI));
        assert_eq!(preset("pdms"), None);
        for name in preset_names() {
            assert!(preset(name).is_some());
        }
    }

    #[test]
    fn rise_above_the_minimum_is_reported() {
        let (_, fit) = fit_of(Ink::Ltni);
        let r = rise_summary(&fit);
        println!("LTNI rise: {r:?}");
        assert_eq!(r.t_min, 68.0);
        assert!(r.rise > 0.03);
        // The model is monotone in T, so it cannot rise with the data.
        assert!(r.model_end <= r.model_at_t_min);
        let (_, fit) = fit_of(Ink::Htni);
        println!("HTNI rise: {:?}", rise_summary(&fit));
    }

    #[test]
    fn blocked_stress_facts() {
        for ink in Ink::ALL {
            let (data, fit) = fit_of(ink);
            let b = blocked_comparison(&data, &fit.law, fit.t_ref).unwrap();
            println!(
                "{}: E_ref = {} MPa at {} C, E_hot = {} MPa at {} C, k_hot = {:.4}",
                ink.label(),
                b.e_ref_mpa,
                b.t_e_ref,
                b.e_hot_mpa,
                b.t_e_hot,
                b.k_hot
            );
            println!("  T  measured(std)  pred: Eref Ehot Ehot/k E(T)  ratios: same order");
            for r in &b.rows {
                println!(
                    "  {:5.1} {:.4}({:.4}) {:.4} {:.4} {:.4} {:.4}  {:.3} {:.3} {:.3} {:.3}",
                    r.t,
                    r.measured_mean_mpa,
                    r.measured_std_mpa,
                    r.predicted_e_ref_mpa,
                    r.predicted_e_hot_mpa,
                    r.predicted_e_hot_model_mpa,
                    r.predicted_e_local_mpa,
                    r.ratio_e_ref,
                    r.ratio_e_hot,
                    r.ratio_e_hot_model,
                    r.ratio_e_local
                );
            }
            assert!(b.rows.len() > 10);
            assert_eq!(b.samples, 3);
            for w in b.rows.windows(2) {
                assert!(w[1].predicted_e_ref_mpa >= w[0].predicted_e_ref_mpa);
            }
            let (first, last) = (&b.rows[0], &b.rows[b.rows.len() - 1]);
            assert!(first.predicted_e_ref_mpa > 0.0);
            assert!(last.predicted_e_ref_mpa > first.predicted_e_ref_mpa);
            for r in &b.rows {
                for v in [
                    r.measured_mean_mpa,
                    r.measured_std_mpa,
                    r.predicted_e_ref_mpa,
                    r.predicted_e_hot_mpa,
                    r.predicted_e_hot_model_mpa,
                    r.predicted_e_local_mpa,
                    r.ratio_e_ref,
                    r.ratio_e_hot,
                    r.ratio_e_hot_model,
                    r.ratio_e_local,
                ] {
                    assert!(v.is_finite());
                }
            }
            assert_eq!(blocked_stress_over_g(&fit.law, fit.t_ref, fit.t_ref), 0.0);
        }
    }

    #[test]
    fn blocked_stress_agrees_with_the_crate_law() {
        // The plane-stress law with the director along x, held at F = I: P11 must be
        // G (a∥ − a⊥) and P22 (the free lateral face) zero.
        let law = OrderLaw { q0: 0.6, t_ni: 50.0, c: 4.0 };
        let lce = Lce { order: law, g: 2.0, effectiveness: None, director: Director::InPlane(0.0) };
        for t in [30.0, 50.0, 90.0] {
            let p = lce.law(25.0, t).stress(&[[1.0, 0.0], [0.0, 1.0]]).unwrap();
            assert!((p[0][0] - 2.0 * blocked_stress_over_g(&law, 25.0, t)).abs() < 1e-12);
            assert!(p[1][1].abs() < 1e-12 && p[0][1].abs() < 1e-12);
        }
    }

    #[test]
    fn free_state_modulus_factor_matches_the_crate_law() {
        // Uniaxial stretch along the director from the free state at T, lateral face and
        // thickness free: the small-strain Young's modulus of the law must be 3 G k(T).
        let law = OrderLaw { q0: 0.6, t_ni: 50.0, c: 4.0 };
        let g = 1.5;
        let lce = Lce { order: law, g, effectiveness: None, director: Director::InPlane(0.0) };
        for t in [25.0, 45.0, 80.0] {
            let nc = lce.law(25.0, t);
            let l_par = free_strip_length(&law, 25.0, t);
            let l_perp = l_par.powf(-0.5);
            let sigma = |eps: f64| {
                let f11 = l_par * (1.0 + eps);
                let p22 = |f22: f64| nc.stress(&[[f11, 0.0], [0.0, f22]]).unwrap()[1][1];
                let (mut lo, mut hi) = (0.5 * l_perp, 2.0 * l_perp);
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if p22(mid) > 0.0 { hi = mid } else { lo = mid }
                }
                let f22 = 0.5 * (lo + hi);
                // J = 1, so the Cauchy stress along x is P11 F11.
                nc.stress(&[[f11, 0.0], [0.0, f22]]).unwrap()[0][0] * f11
            };
            assert!(sigma(0.0).abs() < 1e-10, "free state at T={t} is not stress-free");
            let h = 1e-5;
            let e = (sigma(h) - sigma(-h)) / (2.0 * h);
            let k = free_state_modulus_factor(&law, 25.0, t);
            assert!((e - 3.0 * g * k).abs() < 1e-6 * e, "T={t}: E={e}, 3Gk={}", 3.0 * g * k);
        }
    }

    #[test]
    fn heating_branch_stops_at_the_temperature_maximum() {
        let s = StressSample {
            label: "x".into(),
            temps: vec![30.0, 29.9, 31.0, 40.0, 39.0, 38.0],
            stress_mpa: vec![0.1, 0.0, 0.2, 0.3, 0.4, 0.0],
        };
        assert_eq!(s.heating_branch(), (vec![30.0, 31.0, 40.0], vec![0.1, 0.2, 0.3]));
    }

    #[test]
    fn report_writes_csv_files() {
        let out = scratch_dir("report");
        let rep = write_report(&data_dir(), &out).unwrap();
        assert_eq!(rep.inks.len(), 2);
        assert_eq!(rep.files.len(), 6);
        for f in &rep.files {
            let text = fs::read_to_string(f).unwrap();
            assert!(text.lines().count() > 10, "{}", f.display());
            let head: Vec<&str> = text.lines().take(4).collect();
            println!("{}:\n  {}", f.display(), head.join("\n  "));
        }
        // The report must carry the same numbers as a direct fit.
        let (_, fit) = fit_of(Ink::Ltni);
        assert_eq!(rep.inks[0].fit.sse, fit.sse);
        let json = serde_json::to_string(&rep).unwrap();
        assert!(json.contains("\"t_ni\""));
        let _ = fs::remove_dir_all(&out);
    }
}
