//! A cantilever LCE beam built from n_x × n_y voxels (docs/model.md §5.3): each voxel has a
//! material code (`x`/`y` in-plane director, `z` director e3, `p` passive), and optionally
//! its own ink (LTNI/HTNI presets), T_NI or cross-link level G (through φ(G)). Heated
//! uniformly or from below. Outputs are shapes: the deformed midline at N points equally
//! spaced in the reference arc length at K temperatures, its curvature profile, and the
//! path of the midline tip.

use super::beam::{self, Record};
use super::thermo::{self, Heating};
use crate::fe::element::Quadrature;
use crate::fe::mesh::{Axis, Mesh};
use crate::material::inks;
use crate::material::lce::{Director, Effectiveness, Lce, Material, OrderLaw};
use crate::params::{Kind, Params, Spec, Unit, Value};
use crate::scene::{
    ArrayDecl, ArrayOut, Curve, Fidelity, Headline, OutputDecl, PlotSpec, Preset, Quantity, Scene, SceneOutput,
};

/// Letters of `design.voxels`, in the order of the codes stored in datasets (0, 1, 2, 3).
pub const ALPHABET: &str = "xyzp";
/// Letters of `design.inks`: the order law of `material.*`, the LTNI or the HTNI ink.
pub const INKS: &str = "mlh";
const SHAPE: [&str; 2] = ["design.ny", "design.nx"];

pub struct LceVoxelBeam;

/// The design grid of one run: codes and optional per-voxel inks, T_NI and G.
struct Voxels<'a> {
    nx: usize,
    ny: usize,
    codes: Vec<&'a [u8]>,
    inks: Vec<&'a [u8]>,
    t_ni: &'a [f64],
    g: &'a [f64],
}

impl<'a> Voxels<'a> {
    fn from_params(p: &'a Params) -> Result<Self, String> {
        p.check_shapes(&LceVoxelBeam.specs())?;
        let v = Self {
            nx: p.integer("design.nx") as usize,
            ny: p.integer("design.ny") as usize,
            codes: p.texts("design.voxels").iter().map(|r| r.as_bytes()).collect(),
            inks: p.texts("design.inks").iter().map(|r| r.as_bytes()).collect(),
            t_ni: p.list("design.t_ni"),
            g: p.list("design.g"),
        };
        if !v.inks.is_empty() && !v.t_ni.is_empty() {
            return Err(
                "key `design.t_ni`: per-voxel T_NI and `design.inks` are alternatives (an ink carries its own T_NI); allowed: one of them, the other []".into(),
            );
        }
        Ok(v)
    }

    /// The material of voxel (column i, row j).
    fn material(&self, p: &Params, eff: Option<Effectiveness>, i: usize, j: usize) -> Material {
        let k = j * self.nx + i;
        let g = if self.g.is_empty() { p.real("material.g") } else { self.g[k] };
        let custom = OrderLaw {
            q0: p.real("material.q0"),
            t_ni: if self.t_ni.is_empty() { p.real("material.t_ni") } else { self.t_ni[k] },
            c: p.real("material.c"),
        };
        let order = match self.inks.get(j).map(|r| r[i]) {
            Some(b'l') => inks::LTNI,
            Some(b'h') => inks::HTNI,
            _ => custom,
        };
        // φ(G) acts only where the design sets G per voxel: a uniform G is the optimum.
        let effectiveness = if self.g.is_empty() { None } else { eff };
        let director = match self.codes[j][i] {
            b'x' => Director::InPlane(0.0),
            b'y' => Director::InPlane(std::f64::consts::FRAC_PI_2),
            b'z' => Director::OutOfPlane,
            _ => return Material::Passive(g),
        };
        Material::Lce(Lce { order, g, effectiveness, director })
    }
}

fn shape_of(p: &Params) -> Vec<usize> {
    vec![p.list("output.shape_temperatures").len(), p.integer("output.shape_points") as usize, 2]
}

fn curvature_of(p: &Params) -> Vec<usize> {
    vec![p.list("output.shape_temperatures").len(), p.integer("output.shape_points") as usize]
}

/// Curvature per reference length, dθ/dS, of a polyline sampled every `ds`: the turning
/// angle between neighbouring chords over `ds` (second order in `ds` for a smooth curve),
/// the end values copied from their neighbours.
pub fn discrete_curvature(pts: &[[f64; 2]], ds: f64) -> Vec<f64> {
    let n = pts.len();
    let angle: Vec<f64> = pts.windows(2).map(|w| (w[1][1] - w[0][1]).atan2(w[1][0] - w[0][0])).collect();
    let mut k = vec![0.0; n];
    for j in 1..n - 1 {
        let mut d = angle[j] - angle[j - 1];
        // Unwrap across ±π (a curled hook).
        d -= (d / std::f64::consts::TAU).round() * std::f64::consts::TAU;
        k[j] = d / ds;
    }
    if n > 2 {
        k[0] = k[1];
        k[n - 1] = k[n - 2];
    }
    k
}

impl Scene for LceVoxelBeam {
    fn name(&self) -> &'static str {
        "lce_voxel_beam"
    }
    fn about(&self) -> &'static str {
        "LCE cantilever of n_x × n_y voxels, each x / y (in-plane director), z (director e3) or p (passive), optionally with its own ink, T_NI or cross-link level; heated uniformly or from below. Outputs: the midline at N points equally spaced in arc length at K temperatures (array `shape`, (K, N, 2)), its curvature (array `curvature`, (K, N)), the path of the midline tip (L, h/2); scalars tip_x_end/tip_y_end"
    }
    fn specs(&self) -> Vec<Spec> {
        let mut s = beam::geometry_specs();
        let grid = |key, unit, min, max, doc| Spec {
            key,
            kind: Kind::RealGrid { unit, min, max, shape: SHAPE },
            default: Value::RealList(Vec::new()),
            doc,
            assumed: false,
        };
        s.extend([
            Spec::integer("design.nx", 16, 1, 64, "voxels along the length"),
            Spec::integer("design.ny", 2, 2, 8, "voxel rows through the thickness"),
            Spec {
                key: "design.voxels",
                kind: Kind::Codes { alphabet: ALPHABET, shape: SHAPE, optional: false },
                default: Value::TextList(vec!["p".repeat(16), "x".repeat(16)]),
                doc: "voxel map, one string per row from the bottom: x / y in-plane director, z director e3 (out of plane), p passive",
                assumed: false,
            },
            Spec {
                key: "design.inks",
                kind: Kind::Codes { alphabet: INKS, shape: SHAPE, optional: true },
                default: Value::TextList(Vec::new()),
                doc: "ink per voxel: m the order law of material.q0/t_ni/c, l the LTNI ink, h the HTNI ink ([]: m everywhere)",
                assumed: false,
            },
            grid(
                "design.t_ni",
                Unit::Temperature,
                -100.0,
                400.0,
                "T_NI per voxel of the m ink ([]: material.t_ni everywhere)",
            ),
            grid(
                "design.g",
                Unit::Pressure,
                1.0,
                1e12,
                "shear modulus G per voxel, with the cross-link effectiveness φ(G) of material.g_opt, g_t, alpha_* ([]: material.g everywhere at φ = 1)",
            ),
            Spec::positive("material.g", Unit::Pressure, 13.33e3, 1e12, "shear modulus G of every voxel (design.g = [])"),
            Spec::real("material.t_ni", Unit::Temperature, 50.0, -100.0, 400.0, "transition temperature T_NI of the m ink"),
        ]);
        s.extend(beam::order_specs());
        s.extend(Effectiveness::specs(0.4e6, 6e6, 2.0));
        s.extend(Heating::specs(150.0, 2.083, 0.2, false));
        s.extend(thermo::solver_specs());
        s.extend([
            Spec::choice("mesh.order", &["linear", "quadratic", "cubic"], "quadratic", "element order (Q4, Q9 or Q16)"),
            Spec::integer("mesh.cells_x", 2, 1, 64, "cells along x per voxel"),
            Spec::integer("mesh.cells_y", 1, 1, 64, "cells through the thickness per voxel row"),
        ]);
        s.extend([
            Spec::positive("output.curve_step", Unit::TemperatureDifference, 2.5, 100.0, "T_B spacing of the tip path"),
            thermo::fields_spec(),
            Spec::list(
                "output.shape_temperatures",
                Unit::Temperature,
                &[60.0, 100.0, 150.0],
                -100.0,
                400.0,
                "bottom temperatures T_B of the recorded shapes (K of them)",
            ),
            Spec::integer(
                "output.shape_points",
                33,
                3,
                1025,
                "midline points N, equally spaced in reference arc length",
            ),
        ]);
        s
    }

    fn outputs(&self) -> OutputDecl {
        OutputDecl {
            scalars: vec!["tip_x_end", "tip_y_end"],
            curves: vec![("tip_path", vec!["time", "T_B", "x_P", "y_P"])],
        }
    }

    fn arrays(&self) -> Vec<ArrayDecl> {
        vec![
            ArrayDecl {
                name: "shape",
                unit: "m",
                axes: "temperature (output.shape_temperatures), arc length s_j = j L/(N−1) from the clamp, (x, y)",
                doc: "deformed midline (at h/2) at N points equally spaced in the reference arc length",
                shape: shape_of,
                shape_keys: &["output.shape_temperatures", "output.shape_points"],
            },
            ArrayDecl {
                name: "curvature",
                unit: "1/m",
                axes: "temperature (output.shape_temperatures), arc length s_j = j L/(N−1) from the clamp",
                doc: "curvature dθ/dS of the midline per reference length (turning angle of the chords of `shape`; ends copied from their neighbours)",
                shape: curvature_of,
                shape_keys: &["output.shape_temperatures", "output.shape_points"],
            },
        ]
    }

    fn preset(&self, level: Fidelity) -> Preset {
        thermo::preset(level, [(1, 1), (4, 4)])
    }

    fn headline(&self) -> Headline {
        Headline::Curve("midline")
    }

    fn check(&self, p: &Params) -> Result<(), String> {
        let vox = Voxels::from_params(p)?;
        if !vox.g.is_empty() {
            Effectiveness::from_params(p)?;
        }
        record(p)?.heating(p).map(|_| ())
    }

    fn run(&self, p: &Params) -> Result<SceneOutput, String> {
        let vox = Voxels::from_params(p)?;
        let eff = if vox.g.is_empty() { None } else { Some(Effectiveness::from_params(p)?) };
        let (l, h) = (p.real("geometry.length"), p.real("geometry.thickness"));
        let (nx, ny) = (vox.nx, vox.ny);
        let (cx, cy) = (p.integer("mesh.cells_x") as usize, p.integer("mesh.cells_y") as usize);
        let rec = record(p)?;
        let ds = l / (p.integer("output.shape_points") - 1) as f64;
        let mesh = Mesh::structured(
            &Axis::from_widths(0.0, &vec![l / nx as f64; nx], &vec![cx; nx]),
            &Axis::from_widths(0.0, &vec![h / ny as f64; ny], &vec![cy; ny]),
            thermo::order_from(p),
            |ix, iy| (iy * nx + ix) as u32,
        );
        let mut out = if p.text("model.beam") == "reissner" {
            let blocks: Vec<(f64, f64)> =
                (0..nx).map(|i| (i as f64 * l / nx as f64, (i + 1) as f64 * l / nx as f64)).collect();
            let interfaces: Vec<f64> = (1..ny).map(|j| j as f64 * h / ny as f64).collect();
            let at = |i: usize, y: f64| vox.material(p, eff, i, ((y / h * ny as f64) as usize).min(ny - 1));
            let grid = rec.grid.clone().unwrap_or_default();
            beam::run_reissner(p, &blocks, &interfaces, &at, ny * cy, &rec, grid)?
        } else {
            let nq = Quadrature::for_order(mesh.order).points.len();
            let materials = mesh
                .tags
                .iter()
                .flat_map(|&t| std::iter::repeat_n(vox.material(p, eff, t as usize % nx, t as usize / nx), nq))
                .collect();
            beam::run_beam(p, mesh, materials, &rec)?
        };
        shape_outputs(&mut out, &rec, ds);
        Ok(out)
    }
}

/// The shapes a run records: at `output.shape_temperatures`, the midline on
/// `output.shape_points` equally spaced reference arc lengths, the tip at mid-thickness.
fn record(p: &Params) -> Result<Record, String> {
    let (l, h) = (p.real("geometry.length"), p.real("geometry.thickness"));
    let temps = p.list("output.shape_temperatures").to_vec();
    if temps.is_empty() {
        return Err("key `output.shape_temperatures`: the list is empty; allowed: at least one temperature".into());
    }
    let n_pts = p.integer("output.shape_points") as usize;
    let ds = l / (n_pts - 1) as f64;
    Ok(Record {
        labels: temps.iter().map(|t| format!("{t}C")).collect(),
        pictures: temps.iter().map(|t| format!("TB_{t}C")).collect(),
        captions: temps.iter().map(|t| format!("T_B = {t} °C")).collect(),
        temps,
        key: "output.shape_temperatures",
        grid: Some((0..n_pts).map(|j| j as f64 * ds).collect()),
        track: [l, h / 2.0],
    })
}

/// The dataset view of a finished run: the `shape` and `curvature` arrays, the
/// curvature curve, and the tip scalars under the names of this scene.
fn shape_outputs(out: &mut SceneOutput, rec: &Record, ds: f64) {
    for k in ["corner_x_end", "corner_y_end"] {
        out.scalars.remove(k);
    }
    if let (Some(x), Some(y)) = (out.scalars.remove("mid_tip_x_end"), out.scalars.remove("mid_tip_y_end")) {
        out.scalars.insert("tip_x_end".into(), x);
        out.scalars.insert("tip_y_end".into(), y);
    }
    let Some(mid) = out.curves.iter().find(|c| c.name == "midline") else { return };
    if mid.rows.is_empty() {
        return;
    }
    let (k_n, n) = (rec.temps.len(), mid.rows.len());
    let mut shape = Vec::with_capacity(k_n * n * 2);
    let mut kappa = Vec::with_capacity(k_n * n);
    let mut curv = Curve::new("curvature", &["s"]);
    curv.rows = mid.rows.iter().map(|r| vec![r[0]]).collect();
    for (k, label) in rec.labels.iter().enumerate() {
        let pts: Vec<[f64; 2]> = mid.rows.iter().map(|r| [r[1 + 2 * k], r[2 + 2 * k]]).collect();
        pts.iter().for_each(|q| shape.extend_from_slice(q));
        let kk = discrete_curvature(&pts, ds);
        curv.columns.push(format!("kappa@{label}"));
        for (row, v) in curv.rows.iter_mut().zip(&kk) {
            row.push(*v);
        }
        kappa.extend(kk);
    }
    for plot in out.plots.iter_mut() {
        match plot.file.as_str() {
            "midline.png" => plot.legend = rec.captions.clone(),
            "tip_path.png" => {
                plot.title = "Path of the midline tip (L, h/2) while heating".into();
                plot.legend = vec!["midline tip".into()];
            }
            _ => {}
        }
    }
    out.plots.push(PlotSpec {
        file: "curvature.png".into(),
        title: "Midline curvature along the beam".into(),
        curve: "curvature".into(),
        x: "s".into(),
        y: curv.columns[1..].to_vec(),
        shape: false,
        x_axis: Quantity::mm("arc length s"),
        y_axis: Quantity::new("curvature κ", "1/m"),
        legend: rec.captions.clone(),
    });
    out.curves.push(curv);
    out.arrays.push(ArrayOut { name: "shape".into(), shape: vec![k_n, n, 2], values: shape });
    out.arrays.push(ArrayOut { name: "curvature".into(), shape: vec![k_n, n], values: kappa });
}

#[cfg(test)]
mod tests {
    use super::discrete_curvature;

    /// Points on a circle of radius R at equal arc length turn by ds/R per chord: κ = 1/R
    /// at every point, through the wrap of the chord angle at ±π (1.5 turns of π).
    #[test]
    fn discrete_curvature_of_a_circle() {
        let r = 0.02;
        for n in [9usize, 33] {
            let ds = 1.5 * std::f64::consts::PI * r / (n - 1) as f64;
            let pts: Vec<[f64; 2]> = (0..n)
                .map(|j| {
                    let t = j as f64 * ds / r;
                    [r * t.sin(), r * (1.0 - t.cos())]
                })
                .collect();
            let k = discrete_curvature(&pts, ds);
            for v in &k {
                assert!((v * r - 1.0).abs() < 1e-9, "n = {n}: κR = {}", v * r);
            }
        }
    }
}
