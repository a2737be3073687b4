//! Fidelity studies (`morphgen fidelity`): a sample set run at each preset and at chosen
//! knob sweeps, every output's error against the `reference` preset, and the wall time.
//! This is where the price of each accuracy knob is measured.
//!
//! Presets and sweeps override the numerical keys of the config (its [fixed] mesh, say):
//! every preset key is first reset to its spec default, then the level's knobs and the
//! sweep value are applied, so `standard` always means the scene defaults.
//!
//! Error of an output over the sample set: max over samples of |x − x_ref|, divided by
//! the largest |x_ref| over the samples (a curve: max over its rows and columns but the
//! first). Samples that fail at either level are counted, not compared.

use crate::dataset::campaign::Campaign;
use crate::fe::stepping::Status;
use crate::params::Params;
use crate::scene::{self, Fidelity, Headline, Scene, SceneOutput};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// Scalars that count work rather than describe the result.
const BOOKKEEPING: [&str; 7] = [
    "n_elements",
    "n_equations",
    "n_fibres",
    "light_recomputations",
    "macro_steps",
    "forward_evaluations",
    "forward_failures",
];

/// One setting of the knobs: a preset, optionally with one key changed.
#[derive(Clone, Debug)]
pub struct Variant {
    pub label: String,
    pub level: Fidelity,
    pub knob: Option<(String, toml::Value)>,
}

/// `--sweep key=v1,v2,…`: values of one knob run over the standard preset.
#[derive(Clone, Debug)]
pub struct Sweep {
    pub key: String,
    pub values: Vec<toml::Value>,
}

impl Sweep {
    /// Parses `key=v1,v2` (TOML values; quote strings: `heating.dt="0.1 s","1 s"`).
    pub fn parse(text: &str) -> Result<Self, String> {
        let (k, v) = text.split_once('=').ok_or_else(|| format!("--sweep {text}: expected section.key=v1,v2,…"))?;
        let values = format!("v = [{v}]")
            .parse::<toml::Table>()
            .ok()
            .and_then(|mut t| t.remove("v"))
            .and_then(|v| v.as_array().cloned())
            .filter(|a| !a.is_empty())
            .ok_or_else(|| format!("--sweep {text}: `{v}` is not a list of TOML values (quote strings)"))?;
        Ok(Self { key: k.trim().to_string(), values })
    }
}

/// The sample set of a study: `n` design points of a campaign, or the one run a scene
/// config describes.
pub fn samples_from(text: &str, n: u64) -> Result<(Box<dyn Scene>, Vec<Params>), String> {
    let table: toml::Table = crate::params::parse_toml(text)?;
    if table.contains_key("campaign") {
        let c = Campaign::parse(text)?;
        let n = n.min(c.samples);
        let samples = (0..n).map(|i| c.params_of(i)).collect::<Result<Vec<_>, _>>()?;
        Ok((c.scene, samples))
    } else {
        let (sc, p) = scene::parse_config(text)?;
        Ok((sc, vec![p]))
    }
}

/// Result of one sample at one variant.
#[derive(Clone, Debug)]
struct Outcome {
    wall: f64,
    failure: Option<String>,
    scalars: BTreeMap<String, f64>,
    headline: Vec<Vec<f64>>,
}

/// Per-variant summary.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Summary {
    pub label: String,
    pub wall_mean_s: f64,
    pub speedup_vs_reference: f64,
    pub headline_error: f64,
    pub worst_output: String,
    pub worst_error: f64,
    pub failures: usize,
}

pub struct Study {
    pub scene: String,
    pub headline: String,
    pub samples: usize,
    pub summaries: Vec<Summary>,
    /// CSV lines: variant, sample, output, value, reference, error, wall, status.
    pub detail: Vec<String>,
}

pub fn variants(sweeps: &[Sweep]) -> Vec<Variant> {
    let mut v: Vec<Variant> =
        Fidelity::ALL.iter().map(|&l| Variant { label: l.name().into(), level: l, knob: None }).collect();
    for s in sweeps {
        for val in &s.values {
            v.push(Variant {
                label: format!("{}={}", s.key, val),
                level: Fidelity::Standard,
                knob: Some((s.key.clone(), val.clone())),
            });
        }
    }
    v
}

/// The parameters of `sample` at `variant` (see the module doc for the precedence).
pub fn params_at(scene: &dyn Scene, sample: &Params, variant: &Variant) -> Result<Params, String> {
    let specs = scene.specs();
    let mut p = sample.clone();
    for level in Fidelity::ALL {
        for (key, _) in scene.preset(level) {
            if let Some(s) = specs.iter().find(|s| s.key == key) {
                p.values.insert(key.to_string(), s.default.clone());
            }
        }
    }
    scene::apply_preset(scene, variant.level, &mut p)?;
    if let Some((k, v)) = &variant.knob {
        p.set(&specs, k, v.clone()).map_err(|e| format!("--sweep: {e}"))?;
    }
    // Pictures and VTU states are not compared; leave them out of the timing.
    if specs.iter().any(|s| s.key == "output.fields") {
        p.set(&specs, "output.fields", toml::Value::Boolean(false))?;
    }
    Ok(p)
}

fn outcome(scene: &dyn Scene, p: &Params) -> Outcome {
    let t0 = Instant::now();
    let r = scene.run(p);
    let wall = t0.elapsed().as_secs_f64();
    match r {
        Err(e) => Outcome { wall, failure: Some(e), scalars: BTreeMap::new(), headline: Vec::new() },
        Ok(out) => {
            let failure = match &out.report.status {
                Status::Ok => None,
                Status::Failed(_, why) => Some(why.clone()),
            };
            let headline = match scene.headline() {
                Headline::Curve(name) => curve_rows(&out, name),
                Headline::Scalar(_) => Vec::new(),
            };
            Outcome { wall, failure, scalars: out.scalars, headline }
        }
    }
}

fn curve_rows(out: &SceneOutput, name: &str) -> Vec<Vec<f64>> {
    out.curves
        .iter()
        .find(|c| c.name == name)
        .map(|c| c.rows.iter().map(|r| r[1..].to_vec()).collect())
        .unwrap_or_default()
}

/// Max-over-samples error normalised by the largest reference magnitude.
fn normalised(pairs: &[(f64, f64)]) -> f64 {
    let scale = pairs.iter().map(|p| p.1.abs()).fold(0.0, f64::max);
    let err = pairs.iter().map(|p| (p.0 - p.1).abs()).fold(0.0, f64::max);
    if pairs.is_empty() {
        f64::NAN
    } else if scale > 0.0 {
        err / scale
    } else {
        err
    }
}

/// Runs every sample at every variant, sequentially so the wall times are comparable.
pub fn run_study(
    scene: &dyn Scene,
    samples: &[Params],
    sweeps: &[Sweep],
    progress: &mut dyn FnMut(&str),
) -> Result<Study, String> {
    let vars = variants(sweeps);
    let mut grid: Vec<Vec<Outcome>> = Vec::new();
    for v in &vars {
        let ps = samples.iter().map(|s| params_at(scene, s, v)).collect::<Result<Vec<_>, _>>()?;
        let mut row = Vec::new();
        for (i, p) in ps.iter().enumerate() {
            let o = outcome(scene, p);
            progress(&format!("{} sample {}/{}: {:.3} s", v.label, i + 1, ps.len(), o.wall));
            row.push(o);
        }
        grid.push(row);
    }
    let reference = vars.iter().position(|v| v.level == Fidelity::Reference && v.knob.is_none()).unwrap_or(0);
    let compared: Vec<String> = {
        let decl = scene.outputs().scalars;
        let mut names: Vec<String> = if decl.is_empty() {
            grid[reference].iter().flat_map(|o| o.scalars.keys().cloned()).collect()
        } else {
            decl.iter().map(|s| s.to_string()).collect()
        };
        names.sort();
        names.dedup();
        names.retain(|n| !BOOKKEEPING.contains(&n.as_str()));
        names
    };
    let headline = match scene.headline() {
        Headline::Scalar(s) => s.to_string(),
        Headline::Curve(c) => format!("curve {c}"),
    };
    let ref_wall = mean(grid[reference].iter().map(|o| o.wall));
    let mut summaries = Vec::new();
    let mut detail = Vec::new();
    for (vi, v) in vars.iter().enumerate() {
        let both_ok: Vec<usize> = (0..samples.len())
            .filter(|&i| grid[vi][i].failure.is_none() && grid[reference][i].failure.is_none())
            .collect();
        let mut worst = (String::new(), 0.0f64);
        let mut headline_error = f64::NAN;
        for name in &compared {
            let pairs: Vec<(f64, f64)> = both_ok
                .iter()
                .filter_map(|&i| Some((*grid[vi][i].scalars.get(name)?, *grid[reference][i].scalars.get(name)?)))
                .collect();
            let e = normalised(&pairs);
            if e > worst.1 || worst.0.is_empty() {
                worst = (name.clone(), e);
            }
            if *name == headline {
                headline_error = e;
            }
        }
        if let Headline::Curve(_) = scene.headline() {
            let mut pairs = Vec::new();
            for &i in &both_ok {
                let (a, b) = (&grid[vi][i].headline, &grid[reference][i].headline);
                if a.len() != b.len() {
                    return Err(format!(
                        "{}: curve rows differ from the reference ({} vs {})",
                        v.label,
                        a.len(),
                        b.len()
                    ));
                }
                for (ra, rb) in a.iter().zip(b) {
                    pairs.extend(ra.iter().copied().zip(rb.iter().copied()));
                }
            }
            headline_error = normalised(&pairs);
        }
        for (i, o) in grid[vi].iter().enumerate() {
            let status = o.failure.as_deref().map_or("ok".to_string(), |r| format!("failed: {}", r.replace(',', ";")));
            for name in &compared {
                let (x, r) = (o.scalars.get(name).copied(), grid[reference][i].scalars.get(name).copied());
                let fmt = |x: Option<f64>| x.map_or(String::new(), |x| format!("{x:e}"));
                let err = match (x, r) {
                    (Some(x), Some(r)) => format!("{:e}", (x - r).abs()),
                    _ => String::new(),
                };
                detail.push(format!("{},{i},{name},{},{},{err},{:.6},{status}", v.label, fmt(x), fmt(r), o.wall));
            }
        }
        let wall = mean(grid[vi].iter().map(|o| o.wall));
        summaries.push(Summary {
            label: v.label.clone(),
            wall_mean_s: wall,
            speedup_vs_reference: ref_wall / wall,
            headline_error,
            worst_output: worst.0,
            worst_error: worst.1,
            failures: grid[vi].iter().filter(|o| o.failure.is_some()).count(),
        });
    }
    Ok(Study { scene: scene.name().into(), headline, samples: samples.len(), summaries, detail })
}

fn mean(x: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = x.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    if n == 0 { f64::NAN } else { s / n as f64 }
}

impl Study {
    pub fn markdown(&self) -> String {
        let mut s = format!(
            "### {}\n\n{} samples; headline output: {}; error = max over samples of |x − x_ref| / max |x_ref|.\n\n",
            self.scene, self.samples, self.headline
        );
        s.push_str("| variant | wall per sample (s) | speed-up vs reference | headline error | worst output (error) | failures |\n");
        s.push_str("|---|---|---|---|---|---|\n");
        for r in &self.summaries {
            let _ = writeln!(
                s,
                "| {} | {:.4} | {:.1} | {:.2e} | {} ({:.2e}) | {} |",
                r.label,
                r.wall_mean_s,
                r.speedup_vs_reference,
                r.headline_error,
                r.worst_output,
                r.worst_error,
                r.failures
            );
        }
        s
    }

    pub fn csv(&self) -> String {
        let mut s = "variant,sample,output,value,reference,abs_error,wall_s,status\n".to_string();
        for l in &self.detail {
            s.push_str(l);
            s.push('\n');
        }
        s
    }

    /// Error against cost, log–log: the presets as one polyline, each sweep as another.
    pub fn pareto(&self, path: &Path) -> Result<(), String> {
        use crate::output::plot::{Series, line_plot};
        use crate::scene::Quantity;
        // The reference is the zero of the error axis: it has no point on a log scale.
        let point = |r: &Summary| (r.wall_mean_s.max(1e-9).log10(), r.headline_error.max(1e-16).log10());
        let mut series = vec![Series {
            label: "draft, standard".into(),
            points: self
                .summaries
                .iter()
                .take(3)
                .filter(|r| r.label != "reference" && r.headline_error.is_finite())
                .map(point)
                .collect(),
        }];
        let mut by_key: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
        for r in self.summaries.iter().skip(3).filter(|r| r.headline_error.is_finite()) {
            let key = r.label.split('=').next().unwrap_or("").to_string();
            by_key.entry(key).or_default().push(point(r));
        }
        series.extend(by_key.into_iter().map(|(label, points)| Series { label, points }));
        line_plot(
            path,
            &format!("{}: error against cost per preset and swept knob", self.scene),
            &Quantity::new("log10 of the wall time per sample", "s"),
            &Quantity::ratio(&format!("log10 of the relative error of {} against reference", self.headline)),
            &series,
        )
        .map(|_| ())
    }

    /// Writes fidelity.md, fidelity.csv, fidelity.json and pareto.png into `dir`.
    pub fn write(&self, dir: &Path) -> Result<(), String> {
        let w = |name: &str, text: String| crate::output::folder::write_text(&dir.join(name), &text);
        w("fidelity.md", self.markdown())?;
        w("fidelity.csv", self.csv())?;
        w("fidelity.json", serde_json::to_string_pretty(&self.summaries).map_err(|e| e.to_string())?)?;
        // Nothing to plot when every compared sample failed; the tables still say so.
        let plottable = self.summaries.iter().any(|r| r.label != "reference" && r.headline_error.is_finite());
        if plottable { self.pareto(&dir.join("pareto.png")) } else { Ok(()) }
    }
}
