//! Printed LCE bilayer hinge between two stiff tiles (docs/model.md §5, §5.2; thesis 4.5.1.2): the
//! bottom layer's director is out of plane (e3), the top layer's along x; heated from
//! below, the hinge bends towards the top layer and the right tile rotates.

use crate::fe::assembly::DofMapBuilder;
use crate::fe::mesh::{Axis, Mesh, Side};
use crate::fe::solid::Solid;
use crate::material::Law;
use crate::material::inks;
use crate::material::lce::Material;
use crate::material::lce::{Director, Lce, OrderLaw};
use crate::params::{Params, Spec, Unit};
use crate::scene::lce::thermo::{self, Heating, ThermoMechanical};
use crate::scene::{Curve, PlotSpec, Quantity, Scene, SceneOutput};
use std::collections::BTreeMap;

pub struct LceHinge;

const TILE: u32 = 0;
const BOTTOM: u32 = 1;
const TOP: u32 = 2;

impl Scene for LceHinge {
    fn name(&self) -> &'static str {
        "lce_hinge"
    }
    fn about(&self) -> &'static str {
        "3D-printed LCE bilayer hinge (bottom director e3, top director x) between stiff tiles, heated from below: tile rotation vs temperature. Assumed (docs/model.md §5.2): the whole bottom face, tiles included, is held at T_B, and the tiles conduct and store heat like the LCE (same k, ρ, C; only their stiffness differs)"
    }
    fn specs(&self) -> Vec<Spec> {
        let mut s = vec![
            Spec::positive("geometry.hinge_width", Unit::Length, 1e-3, 1.0, "hinge length w along x"),
            Spec::positive("geometry.thickness", Unit::Length, 0.25e-3, 1.0, "thickness h of hinge and tiles"),
            Spec::positive("geometry.tile_length", Unit::Length, 2e-3, 1.0, "length of each tile").assumed(),
            Spec::positive("geometry.depth", Unit::Length, 1e-3, 1.0, "out-of-plane depth t").assumed(),
            Spec::choice(
                "material.ink",
                &["custom", "ltni", "htni"],
                "custom",
                "order law: custom (q0, t_ni, c below) or a fitted ink preset",
            ),
            Spec::real("material.q0", Unit::None, 0.3, 0.0, 0.999, "initial order parameter Q0"),
            Spec::real(
                "material.t_ni",
                Unit::Temperature,
                50.0,
                -100.0,
                400.0,
                "transition temperature T_NI (LT 50, HT 95)",
            ),
            Spec::positive("material.c", Unit::TemperatureDifference, 10.0, 1e3, "transition width c"),
            Spec::positive("material.g", Unit::Pressure, 0.5e6, 1e12, "LCE shear modulus").assumed(),
            Spec::positive("material.tile_g", Unit::Pressure, 1e9 / 3.0, 1e13, "tile shear modulus (E/3, E = 1 GPa)")
                .assumed(),
        ];
        s.extend(Heating::specs(150.0, 2.083, 0.2, true));
        s.extend(thermo::solver_specs());
        s.extend(thermo::mesh_specs(8, 2));
        s.extend([
            Spec::integer("mesh.tile_cells_x", 6, 1, 4096, "cells along each tile"),
            Spec::positive(
                "output.curve_step",
                Unit::TemperatureDifference,
                2.5,
                100.0,
                "T_B spacing of the rotation curve",
            ),
            Spec::list(
                "output.snapshot_ratios",
                Unit::None,
                &[0.75, 1.25, 1.75],
                0.0,
                100.0,
                "T_B/T_NI of the pictures and profiles",
            ),
            thermo::fields_spec(),
        ]);
        s
    }

    fn outputs(&self) -> crate::scene::OutputDecl {
        crate::scene::OutputDecl {
            scalars: vec!["rotation_end_deg", "T_B_end"],
            curves: vec![("rotation", vec!["time", "T_B", "T_hinge_mean", "rotation_deg"])],
        }
    }
    fn preset(&self, level: crate::scene::Fidelity) -> crate::scene::Preset {
        let mut k = thermo::preset(level, [(4, 1), (24, 6)]);
        match level {
            crate::scene::Fidelity::Draft => k.push(("mesh.tile_cells_x", 2.into())),
            crate::scene::Fidelity::Reference => k.push(("mesh.tile_cells_x", 12.into())),
            crate::scene::Fidelity::Standard => {}
        }
        k
    }
    fn headline(&self) -> crate::scene::Headline {
        crate::scene::Headline::Scalar("rotation_end_deg")
    }
    fn run(&self, p: &Params) -> Result<SceneOutput, String> {
        let heating = Heating::from_params(p)?;
        let order = match p.text("material.ink") {
            "custom" => OrderLaw { q0: p.real("material.q0"), t_ni: p.real("material.t_ni"), c: p.real("material.c") },
            name => {
                // The preset is the whole order law: an order-law key set beside it would
                // be silently ignored, so it is refused.
                let specs = self.specs();
                for key in ["material.q0", "material.t_ni", "material.c"] {
                    let default = specs.iter().find(|s| s.key == key).map(|s| &s.default);
                    if p.values.get(key) != default {
                        return Err(format!(
                            "key `{key}`: value {} is set while material.ink = \"{name}\" gives the whole order law (q0, t_ni, c); allowed: material.ink = \"custom\" to use {key}, or leave {key} at its default",
                            p.real(key)
                        ));
                    }
                }
                inks::preset(name).ok_or_else(|| format!("key `material.ink`: no preset \"{name}\""))?
            }
        };
        let (w, h, lt) = (p.real("geometry.hinge_width"), p.real("geometry.thickness"), p.real("geometry.tile_length"));
        let (nx, ny, nt) = (
            p.integer("mesh.cells_x") as usize,
            p.integer("mesh.cells_y") as usize,
            p.integer("mesh.tile_cells_x") as usize,
        );
        let snaps: Vec<f64> = p.list("output.snapshot_ratios").iter().map(|r| r * order.t_ni).collect();
        thermo::check_within("output.snapshot_ratios", &snaps, &heating)?;
        let mesh = Mesh::structured(
            &Axis::from_widths(0.0, &[lt, w, lt], &[nt, nx, nt]),
            &Axis::from_widths(0.0, &[h / 2.0, h / 2.0], &[ny, ny]),
            thermo::order_from(p),
            |ix, iy| {
                if ix != 1 {
                    TILE
                } else if iy == 0 {
                    BOTTOM
                } else {
                    TOP
                }
            },
        );
        let lce = |director| Lce { order, g: p.real("material.g"), effectiveness: None, director };
        let nq = crate::fe::element::Quadrature::for_order(mesh.order).points.len();
        let materials: Vec<Material> = mesh
            .tags
            .iter()
            .flat_map(|&t| {
                let m = match t {
                    TILE => Material::Passive(p.real("material.tile_g")),
                    BOTTOM => Material::Lce(lce(Director::OutOfPlane)),
                    _ => Material::Lce(lce(Director::InPlane(0.0))),
                };
                std::iter::repeat_n(m, nq)
            })
            .collect();
        let mut b = DofMapBuilder::new(mesh.n_nodes(), 2);
        let left = mesh.side_nodes(Side::Left);
        b.fix_nodes(&left, 0).fix_nodes(&left, 1);
        let laws = materials.iter().map(|m| m.law(heating.t_start, heating.t_start)).collect::<Vec<Law>>();
        let dofs = b.build();
        let solid = Solid::new(mesh, dofs, p.real("geometry.depth"), laws)?;
        // The right tile's rotation: the chord between its two ends at mid-thickness.
        let mid = solid.mesh.row_nodes_near(h / 2.0);
        let x0 = lt + w;
        let a = *mid
            .iter()
            .min_by(|&&i, &&j| (solid.mesh.nodes[i][0] - x0).abs().total_cmp(&(solid.mesh.nodes[j][0] - x0).abs()))
            .unwrap_or(&0);
        let bnode = *mid.last().unwrap_or(&0);
        let centre: Vec<usize> = (0..solid.mesh.n_elements())
            .filter(|&e| {
                let c = solid.mesh.element(e);
                let (xa, xb) = (solid.mesh.nodes[c[0]][0], solid.mesh.nodes[c[1]][0]);
                xa <= lt + w / 2.0 && lt + w / 2.0 < xb
            })
            .collect();
        let mut tm = ThermoMechanical::new(solid, materials, heating, p)?;
        let stops = thermo::stop_times(&heating, p.real("output.curve_step"), &snaps);
        let (times, snap_idx, on_curve) = (&stops.times, &stops.snapshots, &stops.on_curve);
        let mut rot = Curve::new("rotation", &["time", "T_B", "T_hinge_mean", "rotation_deg"]);
        let mut profiles = Curve::new("centerline_profiles", &["T_B", "y", "T", "Q_eff", "strain_x"]);
        // The stress-free start state: no rotation.
        rot.rows.push(vec![0.0, heating.t_start, heating.t_start, 0.0]);
        let mut snapshots = Vec::new();
        let fields = p.flag("output.fields");
        let report = tm.run(times, &mut |tm, i, time| {
            let (pa, pb) = (tm.solid.position(a), tm.solid.position(bnode));
            // atan2 wraps at ±180°: unwrap against the previous stop so rolled-up
            // hinges report their full rotation.
            let mut angle = (pb[1] - pa[1]).atan2(pb[0] - pa[0]).to_degrees();
            if let Some(prev) = rot.rows.last().map(|r| r[3]) {
                angle += 360.0 * ((prev - angle) / 360.0).round();
            }
            let (mut temp, mut q) = (Vec::new(), Vec::new());
            tm.fields_at(time, &mut temp, &mut q);
            let nq = tm.solid.n_qp();
            // Area mean of T over the LCE (the hinge), not over tiles.
            let values = &tm.solid.values;
            let (mut tsum, mut n) = (0.0, 0.0);
            for e in 0..tm.solid.mesh.n_elements() {
                if tm.solid.mesh.tags[e] != TILE {
                    for k in 0..nq {
                        let w = values.jxw[e * nq + k];
                        tsum += w * values.interpolate(tm.solid.mesh.element(e), k, &temp);
                        n += w;
                    }
                }
            }
            let tb = tm.heating.bottom(time);
            if on_curve[i] {
                rot.rows.push(vec![time, tb, tsum / n, angle]);
            }
            if let Some(k) = snap_idx.iter().position(|&s| s == i) {
                for &e in &centre {
                    let conn = tm.solid.mesh.element(e);
                    let y: f64 = conn.iter().map(|&c| tm.solid.mesh.nodes[c][1]).sum::<f64>() / conn.len() as f64;
                    let f11 = values.cell_mean(e, |kq| tm.solid.deformation_gradient(&tm.solid.u, e, kq)[0][0]);
                    let te = values.cell_mean(e, |kq| values.interpolate(conn, kq, &temp));
                    let qe = values.cell_mean(e, |kq| q[e * nq + kq]);
                    profiles.rows.push(vec![tb, y, te, qe, f11 - 1.0]);
                }
                if fields {
                    snapshots.push(
                        tm.snapshot(format!("TB_over_TNI_{:.2}", snaps[k] / order.t_ni), snaps[k], time)
                            .captioned(format!("T_B/T_NI = {:.2}", snaps[k] / order.t_ni)),
                    );
                }
            }
        });
        let mut scalars = BTreeMap::new();
        if let Some(last) = rot.rows.last() {
            scalars.insert("rotation_end_deg".into(), last[3]);
            scalars.insert("T_B_end".into(), last[1]);
        }
        scalars.insert("n_elements".into(), tm.solid.mesh.n_elements() as f64);
        scalars.insert("n_equations".into(), tm.solid.dofs.n_eq as f64);
        Ok(SceneOutput {
            arrays: Vec::new(),
            scalars,
            curves: vec![rot, profiles],
            mesh: Some(tm.solid.mesh.clone()),
            snapshots,
            report,
            plots: vec![PlotSpec {
                file: "rotation_vs_T.png".into(),
                title: "Tile rotation vs bottom temperature".into(),
                curve: "rotation".into(),
                x: "T_B".into(),
                y: vec!["rotation_deg".into()],
                shape: false,
                x_axis: Quantity::new("bottom temperature T_B", "°C"),
                y_axis: Quantity::new("tile rotation", "°"),
                legend: vec!["rotation".into()],
            }],
        })
    }
}
