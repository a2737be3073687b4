//! `morphgen bench`: what a sample costs and where the time goes. Per scene and preset:
//! time per sample, Newton iterations per step, the split over assembly, factorization,
//! solves, heat, light and kinetics ([`crate::profile`]), peak heap and allocations;
//! generation throughput at 1..N threads; time per sample against mesh size with the
//! fitted exponent; and the hot-path alternatives measured side by side in the same run.
//! Every figure is a median of repeats on this machine at this moment: compare ratios
//! within one report, not absolute times across reports.

use crate::dataset::{campaign::Campaign, generate};
use crate::params::Params;
use crate::profile::{self, PHASES, Phase};
use crate::scene::{self, Fidelity, Scene};
use crate::studies::fidelity::{Variant, params_at};
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

#[derive(Clone, Debug, serde::Serialize)]
pub struct SampleCost {
    pub scene: String,
    pub preset: String,
    pub wall_s: f64,
    pub steps: usize,
    pub newton_per_step: f64,
    /// Seconds per phase (median sample), in [`PHASES`] order, then "other".
    pub split_s: Vec<f64>,
    pub peak_heap_bytes: usize,
    pub allocations: usize,
    pub status: String,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct Throughput {
    pub threads: usize,
    pub samples: u64,
    pub wall_s: f64,
    pub samples_per_s: f64,
    pub efficiency: f64,
    pub write_fraction: f64,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct ScalingPoint {
    pub refinement: usize,
    pub equations: f64,
    pub wall_s: f64,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct Comparison {
    pub what: String,
    pub before: String,
    pub before_s: f64,
    pub after: String,
    pub after_s: f64,
    pub note: String,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct Report {
    pub samples: Vec<SampleCost>,
    pub throughput: Vec<Throughput>,
    pub scaling: Vec<ScalingPoint>,
    pub scaling_exponent: f64,
    pub comparisons: Vec<Comparison>,
}

pub struct Options {
    pub repeats: usize,
    pub reference: bool,
    pub threads: usize,
    /// Scenes to time (empty: every scene with a config in `configs/`).
    pub scenes: Vec<String>,
    pub configs: std::path::PathBuf,
    /// A smaller run (20 generated samples, meshes refined up to ×2): for tests.
    pub quick: bool,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() { f64::NAN } else { v[v.len() / 2] }
}

/// One sample with its phase split and memory.
fn measure(sc: &dyn Scene, p: &Params) -> SampleCost {
    let _ = profile::take();
    crate::alloc::reset_peak();
    let (live0, _, count0) = crate::alloc::stats();
    let t0 = Instant::now();
    let r = sc.run(p);
    let wall = t0.elapsed().as_secs_f64();
    let (_, peak, count1) = crate::alloc::stats();
    let phases = profile::take();
    let mut split: Vec<f64> = phases.to_vec();
    split.push((wall - phases.iter().sum::<f64>()).max(0.0));
    let (steps, its, status) = match &r {
        Ok(o) => (
            o.report.steps,
            o.report.newton_iterations,
            match &o.report.status {
                crate::fe::stepping::Status::Ok => "ok".to_string(),
                crate::fe::stepping::Status::Failed(_, w) => format!("failed: {w}"),
            },
        ),
        Err(e) => (0, 0, format!("error: {e}")),
    };
    SampleCost {
        scene: sc.name().into(),
        preset: String::new(),
        wall_s: wall,
        steps,
        newton_per_step: if steps > 0 { its as f64 / steps as f64 } else { 0.0 },
        split_s: split,
        peak_heap_bytes: peak.saturating_sub(live0),
        allocations: count1 - count0,
        status,
    }
}

fn scene_costs(opts: &Options, log: &mut dyn FnMut(&str)) -> Result<Vec<SampleCost>, String> {
    let mut out = Vec::new();
    let levels: Vec<Fidelity> =
        if opts.reference { Fidelity::ALL.to_vec() } else { vec![Fidelity::Draft, Fidelity::Standard] };
    for sc in scene::registry() {
        if !opts.scenes.is_empty() && !opts.scenes.iter().any(|s| s == sc.name()) {
            continue;
        }
        let path = opts.configs.join(format!("{}.toml", sc.name()));
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue;
        };
        let (sc, base) = scene::parse_config(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        for &level in &levels {
            let v = Variant { label: level.name().into(), level, knob: None };
            let p = params_at(sc.as_ref(), &base, &v)?;
            let repeats = if level == Fidelity::Reference { 1 } else { opts.repeats.max(1) };
            let mut runs: Vec<SampleCost> = (0..repeats).map(|_| measure(sc.as_ref(), &p)).collect();
            runs.sort_by(|a, b| a.wall_s.total_cmp(&b.wall_s));
            let mut m = runs.swap_remove(runs.len() / 2);
            m.preset = level.name().into();
            log(&format!("{} {}: {:.4} s", m.scene, m.preset, m.wall_s));
            out.push(m);
        }
    }
    Ok(out)
}

/// Generation of the quickstart campaign at 1..N threads. The thread counts are
/// interleaved over `repeats` rounds and the median rate kept, so a burst of load from
/// elsewhere on the machine hits every thread count alike.
fn throughput(opts: &Options, log: &mut dyn FnMut(&str)) -> Result<Vec<Throughput>, String> {
    let path = opts.configs.join("quickstart.toml");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut c = Campaign::parse(&text)?;
    if opts.quick {
        c.samples = c.samples.min(20);
    }
    let counts: Vec<usize> = (1..=opts.threads.max(1)).collect();
    let mut runs: Vec<Vec<generate::Summary>> = counts.iter().map(|_| Vec::new()).collect();
    for round in 0..opts.repeats.max(1) {
        for (k, &threads) in counts.iter().enumerate() {
            let dir = std::env::temp_dir().join(format!("morphgen-bench-{}-{threads}", std::process::id()));
            let _ = std::fs::remove_dir_all(&dir);
            let o = generate::Options {
                threads,
                extend_to: None,
                shard: generate::Shard::WHOLE,
                resume: false,
                force: false,
                progress: false,
            };
            let s = generate::generate(&c, &dir, &o).map_err(|e| e.to_string());
            let _ = std::fs::remove_dir_all(&dir);
            let s = s?;
            log(&format!(
                "generate quickstart, round {round}, {threads} thread(s): {:.2} samples/s",
                s.rows_written as f64 / s.wall_s
            ));
            runs[k].push(s);
        }
    }
    let mut out: Vec<Throughput> = Vec::new();
    for (k, &threads) in counts.iter().enumerate() {
        let mut r = std::mem::take(&mut runs[k]);
        r.sort_by(|a, b| a.wall_s.total_cmp(&b.wall_s));
        let s = &r[r.len() / 2];
        let rate = s.rows_written as f64 / s.wall_s;
        let base = out.first().map_or(rate, |t| t.samples_per_s);
        out.push(Throughput {
            threads,
            samples: s.rows_written,
            wall_s: s.wall_s,
            samples_per_s: rate,
            efficiency: rate / (base * threads as f64),
            write_fraction: s.write_s / s.wall_s,
        });
    }
    Ok(out)
}

/// The hinge at its standard preset with the mesh refined k times in each direction.
fn scaling(opts: &Options, log: &mut dyn FnMut(&str)) -> Result<(Vec<ScalingPoint>, f64), String> {
    let sc = scene::find("lce_hinge").ok_or("no lce_hinge scene")?;
    let specs = sc.specs();
    let mut pts = Vec::new();
    let ks: &[usize] = if opts.quick { &[1, 2] } else { &[1, 2, 3, 4] };
    for &k in ks {
        let mut p = Params::defaults(&specs);
        for (key, v) in [("mesh.cells_x", 8 * k), ("mesh.cells_y", 2 * k), ("mesh.tile_cells_x", 6 * k)] {
            p.set(&specs, key, toml::Value::Integer(v as i64))?;
        }
        p.set(&specs, "output.fields", toml::Value::Boolean(false))?;
        let runs = if k <= 2 { opts.repeats.max(1) } else { 1 };
        let mut walls = Vec::new();
        let mut eqs = 0.0;
        for _ in 0..runs {
            let t0 = Instant::now();
            let o = sc.run(&p)?;
            walls.push(t0.elapsed().as_secs_f64());
            eqs = o.scalars.get("n_equations").copied().unwrap_or(f64::NAN);
        }
        let w = median(walls);
        log(&format!("lce_hinge refined ×{k}: {eqs} equations, {w:.3} s"));
        pts.push(ScalingPoint { refinement: k, equations: eqs, wall_s: w });
    }
    // Least-squares slope of log t against log n.
    let xs: Vec<f64> = pts.iter().map(|p| p.equations.ln()).collect();
    let ys: Vec<f64> = pts.iter().map(|p| p.wall_s.ln()).collect();
    let (mx, my) = (xs.iter().sum::<f64>() / xs.len() as f64, ys.iter().sum::<f64>() / ys.len() as f64);
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    Ok((pts, sxy / sxx))
}

/// Runs `f` `n` times and returns the median seconds per call.
fn time_n(n: usize, mut f: impl FnMut()) -> f64 {
    median(
        (0..n)
            .map(|_| {
                let t0 = Instant::now();
                f();
                t0.elapsed().as_secs_f64()
            })
            .collect(),
    )
}

fn comparisons(log: &mut dyn FnMut(&str)) -> Result<Vec<Comparison>, String> {
    use crate::fe::assembly::DofMapBuilder;
    use crate::fe::linear::{SparseLdlt, SparseLu};
    use crate::fe::mesh::{Axis, Mesh, Order, Side};
    use crate::fe::solid::Solid;
    use crate::material::Law;
    let mut out = Vec::new();
    // A bilayer-beam-sized solid (the standard lce_beam mesh: 32 × 4 Q9).
    let mesh =
        Mesh::structured(&Axis::uniform(0.0, 8e-3, 32), &Axis::uniform(0.0, 5e-4, 4), Order::Quadratic, |_, _| 0);
    let mut b = DofMapBuilder::new(mesh.n_nodes(), 2);
    let left = mesh.side_nodes(Side::Left);
    b.fix_nodes(&left, 0).fix_nodes(&left, 1);
    let nqp = mesh.n_elements() * 9;
    let mut solid = Solid::new(mesh, b.build(), 5e-4, vec![Law::neo_hookean(1e5); nqp])?;
    let u: Vec<f64> = (0..solid.u.len()).map(|i| 1e-6 * ((i as f64) * 0.37).sin()).collect();
    let reps = 50;

    // Assembly into the preallocated pattern vs. a triplet list compressed every iteration.
    let (_, _, a0) = crate::alloc::stats();
    let after = time_n(reps, || {
        let _ = solid.assemble(&u, true);
    });
    let (_, _, a1) = crate::alloc::stats();
    let per_call = (a1 - a0) as f64 / reps as f64;
    let n_el = solid.mesh.n_elements();
    let mut eqs = Vec::new();
    let before = time_n(reps, || {
        let _ = solid.assemble(&u, true);
        let mut trip = Vec::new();
        for e in 0..n_el {
            solid.dofs.element_eqs(solid.mesh.element(e), &mut eqs);
            for &i in &eqs {
                for &j in &eqs {
                    if i != crate::fe::assembly::FIXED && j != crate::fe::assembly::FIXED {
                        trip.push(faer::sparse::Triplet::new(i, j, 1.0));
                    }
                }
            }
        }
        let n = solid.dofs.n_eq;
        let _ = faer::sparse::SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &trip);
    });
    out.push(Comparison {
        what: format!("tangent assembly (32×4 Q9, {} equations)", solid.dofs.n_eq),
        before: "assemble + triplets compressed to CSC per iteration".into(),
        before_s: before,
        after: "scatter into the preallocated CSC pattern".into(),
        after_s: after,
        note: format!("{per_call:.1} heap allocations per assembly"),
    });
    log("assembly compared");

    // Symbolic factorization once per pattern vs. once per iteration, and LDLᵀ vs. LU.
    let _ = solid.assemble(&u, true);
    let values = solid.k_values.clone();
    let mut ldlt = SparseLdlt::new(&solid.pattern)?;
    let ldlt_numeric = time_n(reps, || {
        let _ = ldlt.factor(&values);
    });
    let ldlt_full = time_n(reps, || {
        if let Ok(mut fresh) = SparseLdlt::new(&solid.pattern) {
            let _ = fresh.factor(&values);
        }
    });
    let mut lu = SparseLu::new(&solid.pattern)?;
    let lu_numeric = time_n(reps, || {
        let _ = lu.factor(&values);
    });
    let n_eq = solid.dofs.n_eq;
    out.push(Comparison {
        what: format!("factorization per Newton iteration ({n_eq} equations)"),
        before: "LDLᵀ symbolic + numeric".into(),
        before_s: ldlt_full,
        after: "LDLᵀ numeric only (symbolic once per pattern)".into(),
        after_s: ldlt_numeric,
        note: String::new(),
    });
    out.push(Comparison {
        what: format!("numeric factorization of the symmetric tangent ({n_eq} equations)"),
        before: "simplicial LU".into(),
        before_s: lu_numeric,
        after: "simplicial LDLᵀ (AMD)".into(),
        after_s: ldlt_numeric,
        note: String::new(),
    });
    log("factorization compared");

    // Light with constant absorbance: built once vs. rebuilt at every time level.
    {
        use crate::fe::element::{ElementValues, Quadrature};
        use crate::process::light::{Light, LightSolver};
        let vat =
            Mesh::structured(&Axis::uniform(0.0, 0.03, 30), &Axis::uniform(0.0, 0.002, 10), Order::Linear, |_, _| 0);
        let ev = ElementValues::new(&vat, &Quadrature::for_order(vat.order))?;
        let surface = crate::process::laser::Uniform { i0: 100.0, until: f64::INFINITY };
        let levels = 200;
        let mut light = Light::new(&vat, &ev, LightSolver::Exact)?;
        let mut buf = vec![0.0; light.len()];
        let a = vec![600.0; light.len()];
        let a2 = vec![600.0 * (1.0 + 1e-12); light.len()];
        let after = time_n(5, || {
            for k in 0..levels {
                let _ = light.set_absorbance(&a);
                let _ = light.intensity_qp(&surface, k as f64 * 0.01, &mut buf);
            }
        });
        let before = time_n(5, || {
            for k in 0..levels {
                let _ = light.set_absorbance(if k % 2 == 0 { &a } else { &a2 });
                let _ = light.intensity_qp(&surface, k as f64 * 0.01, &mut buf);
            }
        });
        out.push(Comparison {
            what: format!("light over {levels} time levels (30×10 vat, constant absorbance)"),
            before: "attenuation rebuilt every level".into(),
            before_s: before,
            after: "attenuation once, rescaled per level".into(),
            after_s: after,
            note: String::new(),
        });
    }
    log("light compared");
    out.push(material_point_vs_fe()?);
    log("material point compared");
    out.push(fields_vs_none()?);
    log("output fields compared");
    Ok(out)
}

/// lce_strip as the scene runs it (homogeneous: the material point) against the same
/// cooling path on a 4 × 4 Q9 mesh of the strip.
fn material_point_vs_fe() -> Result<Comparison, String> {
    use crate::fe::assembly::DofMapBuilder;
    use crate::fe::mesh::{Axis, Mesh, Order};
    use crate::fe::newton::NewtonSettings;
    use crate::fe::solid::Solid;
    use crate::fe::stepping::{StepControl, march};
    use crate::material::lce::{Director, Lce, OrderLaw};
    use crate::material::{Law, point};
    let sc = scene::find("lce_strip").ok_or("no lce_strip scene")?;
    let p = Params::defaults(&sc.specs());
    let after = time_n(20, || {
        let _ = sc.run(&p);
    });
    let lce = Lce {
        order: OrderLaw { q0: p.real("material.q0"), t_ni: p.real("material.t_ni"), c: p.real("material.c") },
        g: 1e5,
        effectiveness: None,
        director: Director::InPlane(std::f64::consts::FRAC_PI_2),
    };
    let (t0, t1, dt) = (p.real("heating.t_start"), p.real("heating.t_end"), p.real("output.step"));
    let n_stops = ((t0 - t1).abs() / dt).round().max(1.0) as usize;
    // The driver's pseudo-time is −T so that it increases while cooling.
    let stops: Vec<f64> = (1..=n_stops).map(|k| -(t0 + (t1 - t0) * k as f64 / n_stops as f64)).collect();
    let mut last = f64::NAN;
    let before = time_n(3, || {
        let mesh =
            Mesh::structured(&Axis::uniform(0.0, 1e-3, 4), &Axis::uniform(0.0, 4e-3, 4), Order::Quadratic, |_, _| 0);
        let mut b = DofMapBuilder::new(mesh.n_nodes(), 2);
        let (o, r) = (mesh.nearest_node([0.0, 0.0]), mesh.nearest_node([1e-3, 0.0]));
        b.fix(o, 0).fix(o, 1).fix(r, 1);
        let n = mesh.n_elements() * 9;
        let Ok(mut solid) = Solid::new(mesh, b.build(), 1e-3, vec![lce.law(t0, t0); n]) else { return };
        let top = solid.mesh.nearest_node([0.0, 4e-3]);
        let _ = march(
            &mut solid,
            -t0,
            &stops,
            &StepControl::new(2.0, 1e-4, 5.0),
            &NewtonSettings::default(),
            &mut |s, mt| {
                let law = Law::from(lce.law(t0, -mt));
                s.laws.iter_mut().for_each(|l| *l = law);
            },
            &mut |s, _, _| last = 1.0 + s.u[2 * top + 1] / 4e-3,
        );
    });
    let exact = point::free_stretches(&lce.law(t0, t1), [1.0, 1.0]).map(|l| l[1]).unwrap_or(f64::NAN);
    Ok(Comparison {
        what: format!("lce_strip, {n_stops} output temperatures"),
        before: "4×4 Q9 mesh of the homogeneous strip".into(),
        before_s: before,
        after: "material point (the scene)".into(),
        after_s: after,
        note: format!("λ∥ at the end: FE {last:.10}, material point {exact:.10}"),
    })
}

/// A hinge run written to a result folder with and without the VTU states and pictures.
fn fields_vs_none() -> Result<Comparison, String> {
    let sc = scene::find("lce_hinge").ok_or("no lce_hinge scene")?;
    let specs = sc.specs();
    let dir = std::env::temp_dir().join(format!("morphgen-bench-fields-{}", std::process::id()));
    let timed = |fields: bool| -> Result<f64, String> {
        let mut p = Params::defaults(&specs);
        p.set(&specs, "output.fields", toml::Value::Boolean(fields))?;
        let t0 = Instant::now();
        let (r, wall) = crate::output::folder::simulate(sc.as_ref(), &p).map_err(|e| e.to_string())?;
        crate::output::folder::write_results(&dir, sc.as_ref(), &p, None, &r, wall, "").map_err(|e| e.to_string())?;
        Ok(t0.elapsed().as_secs_f64())
    };
    let before = timed(true)?;
    let after = timed(false)?;
    let _ = std::fs::remove_dir_all(&dir);
    Ok(Comparison {
        what: "lce_hinge run and result folder".into(),
        before: "output.fields = true (VTU states, field pictures)".into(),
        before_s: before,
        after: "output.fields = false (curves and scalars)".into(),
        after_s: after,
        note: String::new(),
    })
}

pub fn run(opts: &Options, log: &mut dyn FnMut(&str)) -> Result<Report, String> {
    let samples = scene_costs(opts, log)?;
    let (scaling, scaling_exponent) = scaling(opts, log)?;
    let comparisons = comparisons(log)?;
    let throughput = throughput(opts, log)?;
    Ok(Report { samples, throughput, scaling, scaling_exponent, comparisons })
}

fn pct(x: f64, total: f64) -> String {
    if total > 0.0 { format!("{:.1}", 100.0 * x / total) } else { "-".into() }
}

impl Report {
    pub fn markdown(&self) -> String {
        let mut s = String::from("## Time per sample\n\nMedian of repeats; split in % of the sample's wall time.\n\n");
        s.push_str("| scene | preset | time (s) | steps | Newton/step |");
        for p in PHASES {
            let _ = write!(s, " {} |", p.name());
        }
        s.push_str(" other | peak heap (MiB) | allocations | status |\n|---|---|---|---|---|");
        s.push_str(&"---|".repeat(PHASES.len() + 4));
        s.push('\n');
        for r in &self.samples {
            let _ =
                write!(s, "| {} | {} | {:.4} | {} | {:.2} |", r.scene, r.preset, r.wall_s, r.steps, r.newton_per_step);
            for x in &r.split_s {
                let _ = write!(s, " {} |", pct(*x, r.wall_s));
            }
            let _ = writeln!(
                s,
                " {:.2} | {} | {} |",
                r.peak_heap_bytes as f64 / (1u64 << 20) as f64,
                r.allocations,
                r.status
            );
        }
        let _ = writeln!(
            s,
            "\n## Factorization and solves against the whole sample\n\n| scene | preset | time / (symbolic + factorization + solves) |\n|---|---|---|"
        );
        for r in &self.samples {
            let lin = r.split_s[Phase::Symbolic as usize]
                + r.split_s[Phase::Factorization as usize]
                + r.split_s[Phase::Solve as usize];
            if lin > 0.0 {
                let _ = writeln!(s, "| {} | {} | {:.2} |", r.scene, r.preset, r.wall_s / lin);
            }
        }
        s.push_str("\n## Generation throughput (configs/quickstart.toml, median of interleaved rounds)\n\n| threads | samples | wall (s) | samples/s | parallel efficiency | Parquet writing (% of wall) |\n|---|---|---|---|---|---|\n");
        for t in &self.throughput {
            let _ = writeln!(
                s,
                "| {} | {} | {:.2} | {:.2} | {:.1} % | {:.2} |",
                t.threads,
                t.samples,
                t.wall_s,
                t.samples_per_s,
                100.0 * t.efficiency,
                100.0 * t.write_fraction
            );
        }
        s.push_str("\n## Time per sample against mesh size (lce_hinge, standard, refined ×k)\n\n| k | equations | time (s) |\n|---|---|---|\n");
        for p in &self.scaling {
            let _ = writeln!(s, "| {} | {} | {:.3} |", p.refinement, p.equations, p.wall_s);
        }
        let _ = writeln!(s, "\nFitted exponent: time ∝ equations^{:.2}\n", self.scaling_exponent);
        s.push_str("## Hot paths, the alternatives measured side by side\n\n| what | before | time (s) | after | time (s) | speed-up | note |\n|---|---|---|---|---|---|---|\n");
        for c in &self.comparisons {
            let _ = writeln!(
                s,
                "| {} | {} | {:.3e} | {} | {:.3e} | {:.1} | {} |",
                c.what,
                c.before,
                c.before_s,
                c.after,
                c.after_s,
                c.before_s / c.after_s,
                c.note
            );
        }
        s
    }

    pub fn write(&self, dir: &Path) -> Result<(), String> {
        let w = |name: &str, text: String| crate::output::folder::write_text(&dir.join(name), &text);
        w("bench.md", self.markdown())?;
        w("bench.json", serde_json::to_string_pretty(self).map_err(|e| e.to_string())?)
    }
}
