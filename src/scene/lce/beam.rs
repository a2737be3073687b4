//! Slender LCE beams heated from below (docs/model.md §5, thesis 4.5.2–4.5.3): architected
//! block patterns of director x / y / passive in two layers (`lce_beam`), and layered
//! or graded cross-link density with director x (`lce_crosslink_beam`). Cantilever, or
//! resting on a rigid frictionless plane under its own weight (`support.gravity`, docs/model.md
//! §5). Outputs: midline shapes (at h/2) at chosen T_B, the path of the corner P = (L, 0) and
//! the end positions of P and of the midline tip (L, h/2).

use crate::fe::assembly::DofMapBuilder;
use crate::fe::element::Quadrature;
use crate::fe::mesh::{Axis, Mesh, Side};
use crate::fe::solid::{Contact, Solid};
use crate::material::lce::Material;
use crate::material::lce::{Director, Effectiveness, Lce, OrderLaw};
use crate::params::{Kind, Params, Spec, Unit, Value};
use crate::scene::lce::thermo::{self, Heating, ThermoMechanical};
use crate::scene::{Curve, PlotSpec, Quantity, Scene, SceneOutput};
use std::collections::BTreeMap;

pub(crate) fn geometry_specs() -> Vec<Spec> {
    vec![
        Spec::positive("geometry.length", Unit::Length, 8e-3, 10.0, "beam length L (L/h = 16)"),
        Spec::positive("geometry.thickness", Unit::Length, 0.5e-3, 1.0, "beam thickness h"),
        Spec::positive("geometry.depth", Unit::Length, 0.5e-3, 1.0, "out-of-plane depth t (= h)"),
        Spec::choice(
            "support.kind",
            &["cantilever", "plane"],
            "cantilever",
            "clamped at X = 0, or resting on a rigid frictionless plane (δy ≥ 0 at Y = 0)",
        ),
        Spec::real(
            "support.gravity",
            Unit::Acceleration,
            0.0,
            0.0,
            100.0,
            "gravity g of the self-weight ρ g (−y, ρ = heating.density); > 0 needed on the plane, where the weight holds the beam down (the thesis plane beam: 9.81 m/s2)",
        ),
        model_spec(),
    ]
}

fn model_spec() -> Spec {
    Spec::choice(
        "model.beam",
        &["fe", "reissner"],
        "fe",
        "2D plane-stress finite elements, or the geometrically exact (Reissner) beam: cantilever only, fibres through the thickness, heat through the thickness",
    )
}

/// Q0 and c; T_NI is declared by each scene where its blocks take it from.
pub(crate) fn order_specs() -> Vec<Spec> {
    vec![
        Spec::real("material.q0", Unit::None, 0.3, 0.0, 0.999, "initial order parameter Q0"),
        Spec::positive("material.c", Unit::TemperatureDifference, 20.0, 1e3, "transition width c"),
    ]
}

fn output_specs(ratios: &[f64], ratio_doc: &'static str) -> Vec<Spec> {
    vec![
        Spec::positive("output.curve_step", Unit::TemperatureDifference, 2.5, 100.0, "T_B spacing of the tip path"),
        thermo::fields_spec(),
        Spec::list("output.shape_ratios", Unit::None, ratios, 0.0, 100.0, ratio_doc),
    ]
}

/// What a beam run records: the midline shapes at `temps` (bottom temperatures, checked
/// against the heating range under `key`), named by `labels` in the curve columns and
/// `pictures` for the snapshots; the midline at `grid` (X values; `None`: the midline
/// nodes of the FE mesh); the path of the material point `track` (reference position).
pub(crate) struct Record {
    pub temps: Vec<f64>,
    pub key: &'static str,
    pub labels: Vec<String>,
    pub pictures: Vec<String>,
    /// Picture captions in words.
    pub captions: Vec<String>,
    pub grid: Option<Vec<f64>>,
    pub track: [f64; 2],
}

impl Record {
    /// The heating of `p`, refused when a shape temperature lies outside it or the list is
    /// not in the order the heating reaches it (the scenes' up-front check and their run).
    pub(crate) fn heating(&self, p: &Params) -> Result<Heating, String> {
        let heating = Heating::from_params(p)?;
        thermo::check_within(self.key, &self.temps, &heating)?;
        self.check_order(&heating)?;
        Ok(heating)
    }

    /// The shapes are recorded as the heating reaches them and labelled in list order:
    /// the list must be in that order.
    fn check_order(&self, heating: &Heating) -> Result<(), String> {
        let sign = (heating.t_end - heating.t_start).signum();
        if self.temps.windows(2).any(|w| (w[1] - w[0]) * sign <= 0.0) {
            return Err(format!(
                "key `{}`: values {:?} are not in the order the heating reaches them; allowed: strictly {} values",
                self.key,
                self.temps,
                if sign > 0.0 { "increasing" } else { "decreasing" }
            ));
        }
        Ok(())
    }

    /// The thesis beams: shapes at T_B = ratio × T_NI, the midline at its nodes, the corner
    /// P = (L, 0).
    fn by_ratio(p: &Params, t_ni_ref: f64) -> Self {
        let ratios = p.list("output.shape_ratios");
        Self {
            temps: ratios.iter().map(|r| r * t_ni_ref).collect(),
            key: "output.shape_ratios",
            labels: ratios.iter().map(|r| r.to_string()).collect(),
            pictures: ratios.iter().map(|r| format!("TB_over_TNI_{r:.2}")).collect(),
            captions: ratios.iter().map(|r| format!("T_B/T_NI = {r:.2}")).collect(),
            grid: None,
            track: [p.real("geometry.length"), 0.0],
        }
    }
}

/// Builds the solid (with support) and runs the heating; common to the beam scenes.
pub(crate) fn run_beam(p: &Params, mesh: Mesh, materials: Vec<Material>, rec: &Record) -> Result<SceneOutput, String> {
    let heating = rec.heating(p)?;
    let (l, h) = (p.real("geometry.length"), p.real("geometry.thickness"));
    let snaps = &rec.temps;
    let mut b = DofMapBuilder::new(mesh.n_nodes(), 2);
    let plane = p.text("support.kind") == "plane";
    let gravity = p.real("support.gravity");
    if plane && gravity <= 0.0 {
        return Err(format!(
            "key `support.gravity`: value {gravity} m/s2 with support.kind = \"plane\": a beam on a frictionless plane needs its weight to stay on it; allowed (0, 100] m/s2 (the thesis plane beam: \"9.81 m/s2\")"
        ));
    }
    if plane {
        // Horizontal rigid motion is free on a frictionless plane: pin u_x at mid-length.
        let bottom = mesh.side_nodes(Side::Bottom);
        b.fix(bottom[bottom.len() / 2], 0);
    } else {
        let left = mesh.side_nodes(Side::Left);
        b.fix_nodes(&left, 0).fix_nodes(&left, 1);
    }
    let laws = materials.iter().map(|m| m.law(heating.t_start, heating.t_start)).collect();
    let dofs = b.build();
    let mut solid = Solid::new(mesh, dofs, p.real("geometry.depth"), laws)?;
    if gravity > 0.0 {
        // On the plane the weight is what makes the contact problem well posed: without it
        // a body resting on a frictionless plane has no unique height.
        solid.body_force = [0.0, -p.real("heating.density") * gravity];
    }
    if plane {
        let penalty = 1e3 * solid.max_modulus() * solid.thickness;
        solid.contact = Some(Contact { plane_y: 0.0, nodes: solid.mesh.side_nodes(Side::Bottom), penalty });
    }
    // The midline at h/2 itself, interpolated with the shape functions where no node row
    // lies there (uneven layers).
    let (midline, grid_x): (Vec<Vec<(usize, f64)>>, Vec<f64>) = match &rec.grid {
        None => {
            let m = solid.mesh.row_interpolant(h / 2.0);
            let xs = m.iter().map(|col| solid.mesh.nodes[col[0].0][0]).collect();
            (m, xs)
        }
        Some(xs) => (xs.iter().map(|&x| solid.mesh.point_interpolant([x, h / 2.0])).collect(), xs.clone()),
    };
    let tip = solid.mesh.point_interpolant(rec.track);
    let mut tm = ThermoMechanical::new(solid, materials, heating, p)?;
    let stops = thermo::stop_times(&heating, p.real("output.curve_step"), snaps);
    let (times, snap_idx, on_curve) = (&stops.times, &stops.snapshots, &stops.on_curve);
    let mut path = Curve::new("tip_path", &["time", "T_B", "x_P", "y_P"]);
    let p0 = tip.iter().fold([0.0, 0.0], |acc, &(n, w)| {
        let x = tm.solid.mesh.nodes[n];
        [acc[0] + w * x[0], acc[1] + w * x[1]]
    });
    path.rows.push(vec![0.0, heating.t_start, p0[0], p0[1]]);
    let cols = shape_columns(&rec.labels);
    let mut shapes: Vec<Vec<f64>> = grid_x.iter().map(|&x| vec![x]).collect();
    let at = |solid: &Solid, col: &[(usize, f64)]| {
        col.iter().fold([0.0, 0.0], |acc, &(n, w)| {
            let x = solid.position(n);
            [acc[0] + w * x[0], acc[1] + w * x[1]]
        })
    };
    let mut mid_tip = [l, h / 2.0];
    let mut snapshots = Vec::new();
    let mut min_gap = f64::INFINITY;
    let fields = p.flag("output.fields");
    let report = tm.run(times, &mut |tm, i, time| {
        let pt = at(&tm.solid, &tip);
        if let Some(last) = midline.last() {
            mid_tip = at(&tm.solid, last);
        }
        if on_curve[i] {
            path.rows.push(vec![time, tm.heating.bottom(time), pt[0], pt[1]]);
        }
        if let Some(ct) = &tm.solid.contact {
            for &n in &ct.nodes {
                min_gap = min_gap.min(tm.solid.position(n)[1] - ct.plane_y);
            }
        }
        for (k, _) in snap_idx.iter().enumerate().filter(|(_, s)| **s == i) {
            for (row, col) in shapes.iter_mut().zip(&midline) {
                row.extend_from_slice(&at(&tm.solid, col));
            }
            if fields {
                snapshots.push(tm.snapshot(rec.pictures[k].clone(), snaps[k], time).captioned(rec.captions[k].clone()));
            }
        }
    });
    let complete = shapes.first().is_some_and(|r| r.len() == cols.len());
    let mut scalars = BTreeMap::new();
    if min_gap.is_finite() {
        // Penalty contact leaves a small penetration; report it.
        scalars.insert("max_penetration".into(), (-min_gap).max(0.0));
    }
    scalars.insert("n_elements".into(), tm.solid.mesh.n_elements() as f64);
    scalars.insert("mid_tip_x_end".into(), mid_tip[0]);
    scalars.insert("mid_tip_y_end".into(), mid_tip[1]);
    let mut out = beam_output(cols, if complete { shapes } else { Vec::new() }, path, scalars, report);
    out.mesh = Some(tm.solid.mesh.clone());
    out.snapshots = snapshots;
    Ok(out)
}

/// Columns of the midline curve: reference X, then x and y at each recorded shape.
fn shape_columns(labels: &[String]) -> Vec<String> {
    let mut cols = vec!["X".to_string()];
    for r in labels {
        cols.push(format!("x@{r}"));
        cols.push(format!("y@{r}"));
    }
    cols
}

/// What both beam models output: the midline shapes (`rows` empty when a shape is
/// missing), the tip path, the end position of the tip and the two plots.
fn beam_output(
    cols: Vec<String>,
    rows: Vec<Vec<f64>>,
    path: Curve,
    mut scalars: BTreeMap<String, f64>,
    report: crate::fe::stepping::SolveReport,
) -> SceneOutput {
    if let Some(last) = path.rows.last() {
        scalars.insert("corner_x_end".into(), last[2]);
        scalars.insert("corner_y_end".into(), last[3]);
    }
    let shape_cols: Vec<String> = cols[1..].to_vec();
    SceneOutput {
        arrays: Vec::new(),
        scalars,
        curves: vec![Curve { name: "midline".into(), columns: cols, rows }, path],
        mesh: None,
        snapshots: Vec::new(),
        report,
        plots: beam_plots(shape_cols),
    }
}

/// The beam-theory fidelity level (src/fe/reissner.rs): the same stops, curves and scalars
/// as the FE run. `material_at(block, y)` gives the material of block `block` (a stretch
/// of uniform cross-section) at height y; `interfaces` are the material jumps in y;
/// `sublayers` equal fibre layers split the thickness (each with 4 Gauss fibres); the
/// midline is recorded at `midline_x`.
pub(crate) fn run_reissner(
    p: &Params,
    blocks: &[(f64, f64)],
    interfaces: &[f64],
    material_at: &dyn Fn(usize, f64) -> Material,
    sublayers: usize,
    rec: &Record,
    midline_x: Vec<f64>,
) -> Result<SceneOutput, String> {
    use crate::fe::reissner::{Beam, Section};
    use crate::fe::stepping::{ReasonClass, SolveReport, Status};
    if p.text("support.kind") != "cantilever" {
        return Err(format!(
            "key `model.beam`: value \"reissner\" needs support.kind = \"cantilever\" (the beam has no contact), found \"{}\"; allowed: fe",
            p.text("support.kind")
        ));
    }
    if p.real("support.gravity") != 0.0 {
        return Err(format!(
            "key `model.beam`: value \"reissner\" carries no loads, found support.gravity = {} m/s2; allowed: fe, or support.gravity = \"0 m/s2\"",
            p.real("support.gravity")
        ));
    }
    let heating = rec.heating(p)?;
    let (l, h) = (p.real("geometry.length"), p.real("geometry.thickness"));
    let snaps = &rec.temps;
    // Fibre layers: material jumps, the reference axis h/2 and the equal sublayers.
    let mut bounds: Vec<f64> = (0..=sublayers).map(|i| h * i as f64 / sublayers as f64).collect();
    bounds.extend(interfaces.iter().filter(|y| **y > 0.0 && **y < h));
    bounds.sort_by(f64::total_cmp);
    bounds.dedup_by(|a, b| (*a - *b).abs() < 1e-12 * h);
    let sections: Vec<Section> = blocks
        .iter()
        .enumerate()
        .map(|(k, &(x0, x1))| Section::layered(x0, x1, &bounds, 4, |y| material_at(k, y)))
        .collect();
    let mut beam = Beam::new(sections, h / 2.0, heating.t_start);
    // Heat through the thickness: one column of linear cells, the same heat solver.
    let column = Mesh::structured(
        &Axis::uniform(0.0, l, 1),
        &Axis::uniform(0.0, h, 2 * sublayers),
        crate::fe::mesh::Order::Linear,
        |_, _| 0,
    );
    let mut left = column.side_nodes(Side::Left);
    left.sort_by(|a, b| column.nodes[*a][1].total_cmp(&column.nodes[*b][1]));
    let ys: Vec<f64> = left.iter().map(|&n| column.nodes[n][1]).collect();
    let history = if heating.conduction {
        let values = crate::fe::element::ElementValues::new(&column, &Quadrature::for_order(column.order))?;
        let tb = |t: f64| heating.bottom(t);
        Some(crate::fe::heat::solve(
            &column,
            &values,
            &heating.props,
            &column.side_nodes(Side::Bottom),
            &tb,
            crate::fe::heat::Schedule { t_initial: heating.t_start, t_end: heating.duration(), dt: heating.dt },
        )?)
    } else {
        None
    };
    let mut nodal = Vec::new();
    let mut profile = |time: f64, out: &mut Vec<f64>| match &history {
        Some(hist) => {
            hist.at(time, &mut nodal);
            out.clear();
            out.extend(left.iter().map(|&n| nodal[n]));
        }
        None => {
            out.clear();
            out.resize(ys.len(), heating.bottom(time));
        }
    };
    let interp = |temps: &[f64], y: f64| {
        let k = ys.partition_point(|v| *v <= y).clamp(1, ys.len() - 1);
        let w = ((y - ys[k - 1]) / (ys[k] - ys[k - 1])).clamp(0.0, 1.0);
        temps[k - 1] + w * (temps[k] - temps[k - 1])
    };
    let stops = thermo::stop_times(&heating, p.real("output.curve_step"), snaps);
    let mut path = Curve::new("tip_path", &["time", "T_B", "x_P", "y_P"]);
    path.rows.push(vec![0.0, heating.t_start, rec.track[0], rec.track[1]]);
    let cols = shape_columns(&rec.labels);
    let mut shapes: Vec<Vec<f64>> = midline_x.iter().map(|&x| vec![x]).collect();
    let mut report = SolveReport::new(0.0);
    let mut mid_tip = [l, h / 2.0];
    // Equilibrium is local in time too (hyperelastic, unloaded): sub-steps only bound the
    // change between warm starts, by the same largest T_B step as the FE march.
    let max_dt = p.real("solver.max_step") / heating.rate;
    let mut temps = Vec::new();
    let mut t_prev = 0.0;
    'stops: for (i, &time) in stops.times.iter().enumerate() {
        let n_sub = ((time - t_prev) / max_dt).ceil().max(1.0) as usize;
        for j in 1..=n_sub {
            let t = t_prev + (time - t_prev) * j as f64 / n_sub as f64;
            profile(t, &mut temps);
            if let Err(why) = crate::budget::step(1) {
                report.status = Status::Failed(ReasonClass::BudgetExceeded, why);
                break 'stops;
            }
            match beam.update(&|y| interp(&temps, y)) {
                Ok(its) => {
                    report.steps += 1;
                    report.newton_iterations += its;
                    report.reached = t;
                }
                Err(e) => {
                    report.status = Status::Failed(
                        ReasonClass::BeamEquilibrium,
                        format!("at T_B = {:.3} °C: {e}", heating.bottom(t)),
                    );
                    break 'stops;
                }
            }
        }
        t_prev = time;
        let tip = beam.position(rec.track);
        mid_tip = beam.position([l, h / 2.0]);
        if stops.on_curve[i] {
            path.rows.push(vec![time, heating.bottom(time), tip[0], tip[1]]);
        }
        for _ in stops.snapshots.iter().filter(|s| **s == i) {
            for row in shapes.iter_mut() {
                let x = beam.position([row[0], h / 2.0]);
                row.extend_from_slice(&x);
            }
        }
    }
    let complete = report.status == Status::Ok && shapes.first().is_some_and(|r| r.len() == cols.len());
    let mut scalars = BTreeMap::new();
    scalars.insert("n_fibres".into(), (bounds.len() - 1) as f64 * 4.0);
    scalars.insert("mid_tip_x_end".into(), mid_tip[0]);
    scalars.insert("mid_tip_y_end".into(), mid_tip[1]);
    Ok(beam_output(cols, if complete { shapes } else { Vec::new() }, path, scalars, report))
}

fn beam_plots(shape_cols: Vec<String>) -> Vec<PlotSpec> {
    let legend = shape_cols.chunks(2).map(|xy| format!("T_B/T_NI = {}", xy[0].trim_start_matches("x@"))).collect();
    vec![
        PlotSpec {
            file: "midline.png".into(),
            title: "Midline shapes while heating".into(),
            curve: "midline".into(),
            x: String::new(),
            y: shape_cols,
            shape: true,
            x_axis: Quantity::mm("x"),
            y_axis: Quantity::mm("y"),
            legend,
        },
        PlotSpec {
            file: "tip_path.png".into(),
            title: "Path of the corner P = (L, 0) while heating".into(),
            curve: "tip_path".into(),
            x: String::new(),
            y: vec!["x_P".into(), "y_P".into()],
            shape: true,
            x_axis: Quantity::mm("x"),
            y_axis: Quantity::mm("y"),
            legend: vec!["corner P".into()],
        },
    ]
}

/// X of the midline nodes of the FE mesh, so both models report the same shape grid.
fn midline_x(mesh: &Mesh, h: f64) -> Vec<f64> {
    mesh.row_nodes_near(h / 2.0).iter().map(|&n| mesh.nodes[n][0]).collect()
}

fn qp_count(mesh: &Mesh) -> usize {
    Quadrature::for_order(mesh.order).points.len()
}

pub struct LceBeam;

impl Scene for LceBeam {
    fn name(&self) -> &'static str {
        "lce_beam"
    }
    fn about(&self) -> &'static str {
        "architected two-layer LCE beam: blocks of director x / y / passive with per-block T_NI, heated from below; midline shapes (at h/2) and the path of the corner P = (L, 0). Scalars: corner_x_end/corner_y_end = P at the end, mid_tip_x_end/mid_tip_y_end = the midline tip (L, h/2) at the end"
    }
    fn specs(&self) -> Vec<Spec> {
        let mut s = geometry_specs();
        s.extend([
            Spec::real("design.block_width", Unit::None, 0.25, 1e-3, 1.0, "block width w/L (1/(w/L) blocks)"),
            Spec {
                key: "design.pattern",
                kind: Kind::Pattern { alphabet: "xyp", len: 2 },
                default: Value::TextList(vec!["xy".into(), "yx".into()]),
                doc: "per block (bottom, top) layer: x or y director, p passive; repeated cyclically along the beam",
                assumed: true,
            },
            Spec::real("design.t_ni_x", Unit::Temperature, 50.0, -100.0, 400.0, "T_NI of director-x blocks"),
            Spec::real(
                "design.t_ni_y",
                Unit::Temperature,
                50.0,
                -100.0,
                400.0,
                "T_NI of director-y blocks (50/70/100/130 in the thesis)",
            ),
            Spec::list(
                "design.t_ni_blocks",
                Unit::Temperature,
                &[],
                -100.0,
                400.0,
                "per-block T_NI overriding t_ni_x/t_ni_y (one entry per block, empty: by director)",
            ),
            Spec::positive("material.g", Unit::Pressure, 13.33e3, 1e12, "shear modulus μ of LCE and passive blocks"),
        ]);
        s.extend(order_specs());
        s.extend(Heating::specs(150.0, 2.083, 0.2, true));
        s.extend(thermo::solver_specs());
        s.extend(thermo::mesh_specs(8, 2));
        s.extend(output_specs(&[0.7, 1.0, 1.5], "T_B/T_NI of the midline shapes and pictures, T_NI = design.t_ni_x"));
        s
    }

    fn outputs(&self) -> crate::scene::OutputDecl {
        crate::scene::OutputDecl {
            scalars: vec!["corner_x_end", "corner_y_end", "mid_tip_x_end", "mid_tip_y_end"],
            curves: vec![("tip_path", vec!["time", "T_B", "x_P", "y_P"])],
        }
    }
    fn preset(&self, level: crate::scene::Fidelity) -> crate::scene::Preset {
        thermo::preset(level, [(4, 1), (24, 4)])
    }
    fn headline(&self) -> crate::scene::Headline {
        crate::scene::Headline::Scalar("corner_y_end")
    }
    fn check(&self, p: &Params) -> Result<(), String> {
        Record::by_ratio(p, p.real("design.t_ni_x")).heating(p).map(|_| ())
    }
    fn run(&self, p: &Params) -> Result<SceneOutput, String> {
        let wl = p.real("design.block_width");
        let nb = (1.0 / wl).round() as usize;
        if (nb as f64 * wl - 1.0).abs() > 1e-9 || nb == 0 {
            return Err(format!(
                "key `design.block_width`: value {wl} does not divide the beam into whole blocks; allowed 1/n (0.5, 0.25, 0.125, …)"
            ));
        }
        let (l, h) = (p.real("geometry.length"), p.real("geometry.thickness"));
        let (nx, ny) = (p.integer("mesh.cells_x") as usize, p.integer("mesh.cells_y") as usize);
        let pattern = p.texts("design.pattern");
        let per_block = p.list("design.t_ni_blocks");
        if !per_block.is_empty() && per_block.len() != nb {
            return Err(format!(
                "key `design.t_ni_blocks`: {} entries for {nb} blocks; allowed: empty or exactly {nb} temperatures",
                per_block.len()
            ));
        }
        let t_ni = |block: usize, key: &str| if per_block.is_empty() { p.real(key) } else { per_block[block] };
        let layer_of = |block: usize, layer: usize| pattern[block % pattern.len()].as_bytes()[layer];
        let mesh = Mesh::structured(
            &Axis::from_widths(0.0, &vec![l / nb as f64; nb], &vec![nx; nb]),
            &Axis::from_widths(0.0, &[h / 2.0, h / 2.0], &[ny, ny]),
            thermo::order_from(p),
            |ix, iy| (ix * 2 + iy) as u32,
        );
        let base = OrderLaw { q0: p.real("material.q0"), t_ni: 0.0, c: p.real("material.c") };
        let g = p.real("material.g");
        let material = |block: usize, layer: usize| match layer_of(block, layer) {
            b'x' => Material::Lce(Lce {
                order: OrderLaw { t_ni: t_ni(block, "design.t_ni_x"), ..base },
                g,
                effectiveness: None,
                director: Director::InPlane(0.0),
            }),
            b'y' => Material::Lce(Lce {
                order: OrderLaw { t_ni: t_ni(block, "design.t_ni_y"), ..base },
                g,
                effectiveness: None,
                director: Director::InPlane(std::f64::consts::FRAC_PI_2),
            }),
            _ => Material::Passive(g),
        };
        if p.text("model.beam") == "reissner" {
            let blocks: Vec<(f64, f64)> =
                (0..nb).map(|k| (k as f64 * l / nb as f64, (k + 1) as f64 * l / nb as f64)).collect();
            let at = |block: usize, y: f64| material(block, usize::from(y >= h / 2.0));
            let rec = Record::by_ratio(p, p.real("design.t_ni_x"));
            return run_reissner(p, &blocks, &[h / 2.0], &at, 2 * ny, &rec, midline_x(&mesh, h));
        }
        let nq = qp_count(&mesh);
        let materials =
            mesh.tags.iter().flat_map(|&t| std::iter::repeat_n(material(t as usize / 2, t as usize % 2), nq)).collect();
        run_beam(p, mesh, materials, &Record::by_ratio(p, p.real("design.t_ni_x")))
    }
}

pub struct LceCrosslinkBeam;

impl Scene for LceCrosslinkBeam {
    fn name(&self) -> &'static str {
        "lce_crosslink_beam"
    }
    fn about(&self) -> &'static str {
        "LCE cantilever with director x whose cross-link density (G) differs between two layers or is graded through the thickness; midline shapes (at h/2) and the path of the corner P = (L, 0). Scalars: corner_x_end/corner_y_end = P at the end, mid_tip_x_end/mid_tip_y_end = the midline tip (L, h/2) at the end"
    }
    fn specs(&self) -> Vec<Spec> {
        let mut s = geometry_specs();
        s.extend([
            Spec::choice(
                "design.kind",
                &["layers", "graded"],
                "layers",
                "two layers of different G, or a linear gradient of G",
            ),
            Spec::positive(
                "design.g_bottom",
                Unit::Pressure,
                5e6,
                1e12,
                "shear modulus of the bottom layer / bottom face",
            ),
            Spec::positive("design.ratio", Unit::None, 1.25, 1e6, "c_a(1)/c_a(2) = G_bottom/G_top"),
            Spec::positive("design.thickness_ratio", Unit::None, 1.0, 1e3, "h1/h2, bottom to top layer (layers only)"),
        ]);
        s.extend(Effectiveness::specs(0.4e6, 6e6, 2.0));
        s.extend(order_specs());
        s.push(Spec::real("material.t_ni", Unit::Temperature, 50.0, -100.0, 400.0, "transition temperature T_NI"));
        s.extend(Heating::specs(100.0, 2.083, 0.8, true));
        s.extend(thermo::solver_specs());
        s.extend(thermo::mesh_specs(32, 2));
        s.extend(output_specs(&[0.75, 2.0], "T_B/T_NI of the midline shapes and pictures"));
        s
    }

    fn outputs(&self) -> crate::scene::OutputDecl {
        crate::scene::OutputDecl {
            scalars: vec!["corner_x_end", "corner_y_end", "mid_tip_x_end", "mid_tip_y_end"],
            curves: vec![("tip_path", vec!["time", "T_B", "x_P", "y_P"])],
        }
    }
    fn preset(&self, level: crate::scene::Fidelity) -> crate::scene::Preset {
        thermo::preset(level, [(16, 1), (96, 6)])
    }
    fn headline(&self) -> crate::scene::Headline {
        crate::scene::Headline::Scalar("corner_y_end")
    }
    fn check(&self, p: &Params) -> Result<(), String> {
        Effectiveness::from_params(p)?;
        Record::by_ratio(p, p.real("material.t_ni")).heating(p).map(|_| ())
    }
    fn run(&self, p: &Params) -> Result<SceneOutput, String> {
        let eff = Effectiveness::from_params(p)?;
        let (l, h) = (p.real("geometry.length"), p.real("geometry.thickness"));
        let (nx, ny) = (p.integer("mesh.cells_x") as usize, p.integer("mesh.cells_y") as usize);
        let graded = p.text("design.kind") == "graded";
        let (g1, ratio) = (p.real("design.g_bottom"), p.real("design.ratio"));
        let y_axis = if graded {
            Axis::uniform(0.0, h, 2 * ny)
        } else {
            let m = p.real("design.thickness_ratio");
            let h1 = h * m / (1.0 + m);
            // Keep the cell aspect similar in both layers.
            let n1 = ((2 * ny) as f64 * m / (1.0 + m)).round().max(1.0) as usize;
            let n2 = (2 * ny).saturating_sub(n1).max(1);
            Axis::from_widths(0.0, &[h1, h - h1], &[n1, n2])
        };
        let mesh = Mesh::structured(&Axis::uniform(0.0, l, nx), &y_axis, thermo::order_from(p), |_, iy| iy as u32);
        let order = OrderLaw { q0: p.real("material.q0"), t_ni: p.real("material.t_ni"), c: p.real("material.c") };
        let h1 = h * p.real("design.thickness_ratio") / (1.0 + p.real("design.thickness_ratio"));
        if p.text("model.beam") == "reissner" {
            let g_at = |y: f64| {
                if graded {
                    g1 * (1.0 + (1.0 / ratio - 1.0) * y / h)
                } else if y < h1 {
                    g1
                } else {
                    g1 / ratio
                }
            };
            let at = |_: usize, y: f64| {
                Material::Lce(Lce { order, g: g_at(y), effectiveness: Some(eff), director: Director::InPlane(0.0) })
            };
            let interfaces = if graded { Vec::new() } else { vec![h1] };
            let rec = Record::by_ratio(p, order.t_ni);
            return run_reissner(p, &[(0.0, l)], &interfaces, &at, 2 * ny, &rec, midline_x(&mesh, h));
        }
        let quad = Quadrature::for_order(mesh.order);
        let values = crate::fe::element::ElementValues::new(&mesh, &quad)?;
        let mut materials = Vec::with_capacity(values.xq.len());
        for (i, xq) in values.xq.iter().enumerate() {
            let e = i / quad.points.len();
            let g = if graded {
                g1 * (1.0 + (1.0 / ratio - 1.0) * xq[1] / h)
            } else if mesh.tags[e] == 0 {
                g1
            } else {
                g1 / ratio
            };
            materials.push(Material::Lce(Lce { order, g, effectiveness: Some(eff), director: Director::InPlane(0.0) }));
        }
        run_beam(p, mesh, materials, &Record::by_ratio(p, order.t_ni))
    }
}
