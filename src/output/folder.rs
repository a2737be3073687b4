//! `morphgen run`: one scene from a config into a result folder (JSON summary, CSV
//! curves, PNG plots, VTU + PVD). The folder is assembled under a temporary name and
//! renamed into place at the end, so a crash never leaves a half-written result that
//! looks complete.

use crate::error::Error;
use crate::output::{plot, vtu};
use crate::params::{Params, Spec, Value};
use crate::scene::{Curve, Quantity, Scene, SceneOutput};
use std::fs;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Runs a scene and times it.
pub fn simulate(scene: &dyn Scene, params: &Params) -> Result<(SceneOutput, f64), Error> {
    let t0 = Instant::now();
    let out = scene.run(params).map_err(Error::Input)?;
    Ok((out, t0.elapsed().as_secs_f64()))
}

/// Parameters as JSON with their SI units, for the summary.
pub fn params_json(params: &Params, specs: &[Spec]) -> serde_json::Value {
    let mut m = serde_json::Map::new();
    for s in specs {
        let v = match params.values.get(s.key) {
            Some(Value::Real(x)) => serde_json::json!({"value": x, "unit": s.unit().si()}),
            Some(Value::RealList(x)) => serde_json::json!({"value": x, "unit": s.unit().si()}),
            Some(v) => serde_json::to_value(v).unwrap_or(serde_json::Value::Null),
            None => serde_json::Value::Null,
        };
        m.insert(s.key.to_string(), v);
    }
    serde_json::Value::Object(m)
}

fn write_csv(path: &Path, c: &Curve) -> std::io::Result<()> {
    let mut s = c.columns.join(",");
    s.push('\n');
    for r in &c.rows {
        s.push_str(&r.iter().map(|v| format!("{v}")).collect::<Vec<_>>().join(","));
        s.push('\n');
    }
    fs::write(path, s)
}

/// Writes a text file of a result folder; the error names the file.
pub fn write_text(path: &Path, text: &str) -> Result<(), String> {
    fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

fn io(e: std::io::Error, what: &Path) -> Error {
    Error::Failure(format!("cannot write {}: {e}", what.display()))
}

/// Writes everything under `out`. An existing `out` is replaced only if it holds a
/// previous morphgen result (summary.json); anything else is left untouched.
pub fn write_results(
    out: &Path,
    scene: &dyn Scene,
    params: &Params,
    fidelity: Option<&crate::scene::FidelityUse>,
    result: &SceneOutput,
    wall: f64,
    config_text: &str,
) -> Result<(), Error> {
    write_folder(out, "summary.json", |dir| write_contents(dir, scene, params, fidelity, result, wall, config_text))
}

/// Refuses an `out` that exists, is not empty and does not hold `marker`; commands that
/// compute for long check this before they start.
pub fn check_out(out: &Path, marker: &str) -> Result<(), Error> {
    if out.exists() {
        let is_result = out.join(marker).is_file();
        let empty = fs::read_dir(out).map(|mut d| d.next().is_none()).unwrap_or(false);
        if !is_result && !empty {
            return Err(Error::Input(format!(
                "--out {}: the folder exists and is not a morphgen result (no {marker}); choose another folder",
                out.display()
            )));
        }
    }
    Ok(())
}

/// Builds a result folder under a temporary name and renames it into place. An existing
/// `out` is replaced only when empty or when it holds `marker` (a previous result of
/// the same command); anything else is left untouched.
pub fn write_folder(out: &Path, marker: &str, fill: impl FnOnce(&Path) -> Result<(), Error>) -> Result<(), Error> {
    check_out(out, marker)?;
    let parent = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    fs::create_dir_all(parent)
        .map_err(|e| Error::Input(format!("--out {}: cannot create the parent folder: {e}", out.display())))?;
    let name = out.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_else(|| "result".into());
    let tmp = parent.join(format!(".{name}.partial-{}", std::process::id()));
    let _ = fs::remove_dir_all(&tmp);
    fs::create_dir_all(&tmp)
        .map_err(|e| Error::Input(format!("--out {}: folder is not writable: {e}", out.display())))?;
    let r = fill(&tmp);
    if let Err(e) = r {
        let _ = fs::remove_dir_all(&tmp);
        return Err(e);
    }
    if out.exists() {
        let old = parent.join(format!(".{name}.old-{}", std::process::id()));
        fs::rename(out, &old).map_err(|e| io(e, out))?;
        fs::rename(&tmp, out).map_err(|e| io(e, out))?;
        let _ = fs::remove_dir_all(&old);
    } else {
        fs::rename(&tmp, out).map_err(|e| io(e, out))?;
    }
    Ok(())
}

fn write_contents(
    dir: &Path,
    scene: &dyn Scene,
    params: &Params,
    fidelity: Option<&crate::scene::FidelityUse>,
    r: &SceneOutput,
    wall: f64,
    config_text: &str,
) -> Result<(), Error> {
    let mut files: Vec<String> = Vec::new();
    let mut warnings: Vec<String> = Vec::new();
    for c in &r.curves {
        let f = format!("{}.csv", c.name);
        write_csv(&dir.join(&f), c).map_err(|e| io(e, &dir.join(&f)))?;
        files.push(f);
    }
    // What each picture says (title, axes, legend), for readers and tests.
    let mut pictures: std::collections::BTreeMap<String, plot::Drawn> = std::collections::BTreeMap::new();
    for p in &r.plots {
        let Some(c) = r.curves.iter().find(|c| c.name == p.curve) else { continue };
        if c.rows.is_empty() {
            continue;
        }
        let name = |k: usize, column: &str| p.legend.get(k).cloned().unwrap_or_else(|| column.to_string());
        let series: Vec<plot::Series> = if p.shape {
            p.y.chunks(2)
                .enumerate()
                .filter_map(|(k, xy)| {
                    let (x, y) = (c.column(&xy[0])?, c.column(xy.get(1)?)?);
                    let label = name(k, xy[0].trim_start_matches("x@").trim_start_matches("x_"));
                    Some(plot::Series { label, points: x.into_iter().zip(y).collect() })
                })
                .collect()
        } else {
            let x = c.column(&p.x).unwrap_or_default();
            p.y.iter()
                .enumerate()
                .filter_map(|(k, col)| {
                    Some(plot::Series { label: name(k, col), points: x.iter().copied().zip(c.column(col)?).collect() })
                })
                .collect()
        };
        let path = dir.join(&p.file);
        let res = if p.shape {
            plot::shape_plot(&path, &p.title, &p.x_axis, &p.y_axis, &series)
        } else {
            plot::line_plot(&path, &p.title, &p.x_axis, &p.y_axis, &series)
        };
        match res {
            Ok(d) => {
                files.push(p.file.clone());
                pictures.insert(p.file.clone(), d);
            }
            Err(e) => warnings.push(format!("plot {}: {e}", p.file)),
        }
    }
    let mut pvd = Vec::new();
    if let Some(mesh) = &r.mesh {
        for s in &r.snapshots {
            let pf: Vec<vtu::Field> =
                s.point_fields.iter().map(|(n, v)| vtu::Field { name: n, components: 1, values: v }).collect();
            let cf: Vec<vtu::Field> =
                s.cell_fields.iter().map(|(n, v)| vtu::Field { name: n, components: 1, values: v }).collect();
            let f = format!("state_{}.vtu", s.label);
            vtu::write_vtu(&dir.join(&f), mesh, &s.displacement, &pf, &cf).map_err(|e| io(e, &dir.join(&f)))?;
            pvd.push((s.at, f.clone()));
            files.push(f);
            // Every field as a picture of the deformed body: cell fields directly,
            // point fields averaged over each element's nodes.
            let averaged: Vec<(String, Vec<f64>)> = s
                .point_fields
                .iter()
                .map(|(name, v)| {
                    let cells = (0..mesh.n_elements())
                        .map(|e| {
                            let c = mesh.element(e);
                            c.iter().map(|&a| v[a]).sum::<f64>() / c.len() as f64
                        })
                        .collect();
                    (name.clone(), cells)
                })
                .collect();
            for (name, values) in s.cell_fields.iter().chain(&averaged) {
                let f = format!("shape_{name}_{}.png", s.label);
                let quantity = crate::scene::field_quantity(name).unwrap_or_else(|| Quantity::new(name, ""));
                let mut title = format!("{} at {}", quantity.name, s.caption());
                if let Some(first) = title.get(..1) {
                    title = first.to_uppercase() + &title[1..];
                }
                match plot::field_plot(
                    &dir.join(&f),
                    &title,
                    mesh,
                    &s.displacement,
                    values,
                    &Quantity::mm("x"),
                    &Quantity::mm("y"),
                    &quantity,
                ) {
                    Ok(d) => {
                        files.push(f.clone());
                        pictures.insert(f, d);
                    }
                    Err(e) => warnings.push(format!("plot {f}: {e}")),
                }
            }
        }
        if !pvd.is_empty() {
            vtu::write_pvd(&dir.join("states.pvd"), &pvd).map_err(|e| io(e, &dir.join("states.pvd")))?;
            files.push("states.pvd".into());
        }
    }
    fs::write(dir.join("config.toml"), config_text).map_err(|e| io(e, &dir.join("config.toml")))?;
    let scalars: serde_json::Map<String, serde_json::Value> = r
        .scalars
        .iter()
        .map(|(k, v)| (k.clone(), if v.is_finite() { serde_json::json!(v) } else { serde_json::Value::Null }))
        .collect();
    let summary = serde_json::json!({
        "morphgen_version": env!("CARGO_PKG_VERSION"),
        "scene": scene.name(),
        "parameters": params_json(params, &scene.specs()),
        "fidelity": fidelity,
        "scalars": scalars,
        "solve": r.report,
        "wall_time_s": wall,
        "files": files,
        "pictures": pictures,
        "warnings": warnings,
    });
    let text = serde_json::to_string_pretty(&summary).map_err(|e| Error::Failure(e.to_string()))?;
    fs::write(dir.join("summary.json"), text).map_err(|e| io(e, &dir.join("summary.json")))?;
    Ok(())
}

/// Reads a config file, naming the path on failure.
pub fn read_config(path: &Path) -> Result<String, Error> {
    fs::read_to_string(path).map_err(|e| Error::Input(format!("cannot read config {}: {e}", path.display())))
}

pub fn default_out(config: &Path) -> PathBuf {
    let stem = config.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_else(|| "run".into());
    PathBuf::from("out").join(stem)
}
