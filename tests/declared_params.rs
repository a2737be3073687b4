//! No declared parameter is silently ignored: for every scene, each declared physics
//! parameter is perturbed within its range and the scene rerun; some output (a scalar, a
//! curve value, the solver status, or a refusal of the input) must change. Numerical
//! knobs (every key a fidelity preset sets, `mesh.*`, `solver.*`) and output-only keys
//! (`output.*`) are exempt, as are the keys listed per scene below, each with the reason
//! it may leave the outputs of its context unchanged. A parameter that matters only in
//! some setting is tried in the contexts listed for its scene (it passes if any changes).
//! Runs at the draft preset with short heating to stay fast.

use morphgen::params::{Kind, Params, Spec, Value};
use morphgen::scene::{self, Fidelity, Scene, SceneOutput};

fn item(v: &str) -> toml::Value {
    morphgen::params::toml_literal(v).unwrap()
}

/// The inputs of one run: draft preset, then the overrides.
fn params(sc: &dyn Scene, overrides: &[(&str, &str)]) -> Params {
    let specs = sc.specs();
    let mut p = Params::defaults(&specs);
    scene::apply_preset(sc, Fidelity::Draft, &mut p).unwrap();
    for (k, v) in overrides {
        p.set(&specs, k, item(v)).unwrap_or_else(|e| panic!("{}: override {k} = {v}: {e}", sc.name()));
    }
    p
}

/// A different value of `spec` within its range, near `v`.
fn perturbed(spec: &Spec, v: &Value) -> Option<Value> {
    let inside = |x: f64, min: f64, max: f64, open: bool| {
        x.is_finite() && if open { x > min && x < max } else { x >= min && x <= max }
    };
    let pick = |x: f64, min: f64, max: f64, open: bool| {
        let span = if (max - min).is_finite() { max - min } else { 10.0 * x.abs().max(1.0) };
        [x * 1.1, x * 0.9, x + 0.1 * span, x - 0.1 * span, min + 0.3 * span]
            .into_iter()
            .find(|y| *y != x && inside(*y, min, max, open))
    };
    match (&spec.kind, v) {
        (Kind::Real { min, max, open, .. }, Value::Real(x)) => pick(*x, *min, *max, *open).map(Value::Real),
        (Kind::Integer { min, max }, Value::Integer(i)) => {
            [i + 1, i - 1].into_iter().find(|j| j >= min && j <= max).map(Value::Integer)
        }
        (Kind::Choice(opts), Value::Text(t)) => {
            let k = opts.iter().position(|o| o == t).unwrap_or(0);
            Some(Value::Text(opts[(k + 1) % opts.len()].to_string()))
        }
        (Kind::Bool, Value::Bool(b)) => Some(Value::Bool(!b)),
        (Kind::RealList { min, max, open, .. }, Value::RealList(xs)) => {
            let mut ys = xs.clone();
            let first = ys.first_mut()?;
            *first = pick(*first, *min, *max, *open)?;
            Some(Value::RealList(ys))
        }
        (Kind::RealGrid { min, max, .. }, Value::RealList(xs)) => {
            let mut ys = xs.clone();
            let first = ys.first_mut()?;
            *first = pick(*first, *min, *max, false)?;
            Some(Value::RealList(ys))
        }
        (Kind::Pattern { alphabet, .. } | Kind::Codes { alphabet, .. }, Value::TextList(ts)) => {
            let mut ts = ts.clone();
            let s = ts.first_mut()?;
            let c0 = s.chars().next()?;
            let next = alphabet.chars().cycle().skip_while(|c| *c != c0).nth(1)?;
            s.replace_range(0..c0.len_utf8(), &next.to_string());
            Some(Value::TextList(ts))
        }
        _ => None,
    }
}

/// Everything a run shows a user, compared bit for bit.
fn fingerprint(r: &Result<SceneOutput, String>) -> String {
    match r {
        Err(e) => format!("refused: {e}"),
        Ok(o) => {
            let mut s = format!("{:?}|", o.report.status);
            for (k, v) in &o.scalars {
                s += &format!("{k}={:x};", v.to_bits());
            }
            for c in &o.curves {
                s += &format!("{}:", c.name);
                for r in &c.rows {
                    for v in r {
                        s += &format!("{:x},", v.to_bits());
                    }
                }
            }
            // Pictures and VTU states are outputs too (fields in physical units).
            for snap in &o.snapshots {
                s += &format!("{}@{:x}:", snap.label, snap.at.to_bits());
                for (name, f) in snap.point_fields.iter().chain(&snap.cell_fields) {
                    s += name;
                    for v in f {
                        s += &format!("{:x},", v.to_bits());
                    }
                }
                for v in &snap.displacement {
                    s += &format!("{:x},", v.to_bits());
                }
            }
            s
        }
    }
}

struct Case {
    scene: &'static str,
    /// Override sets, each a context the parameters are tried in.
    contexts: Vec<Vec<(&'static str, &'static str)>>,
    /// Keys that may leave every context's outputs unchanged, with the reason.
    exempt: Vec<(&'static str, &'static str)>,
}

fn ignored(case: &Case) -> Vec<String> {
    let sc = scene::find(case.scene).unwrap();
    let specs = sc.specs();
    let numerical: Vec<&str> = Fidelity::ALL.iter().flat_map(|l| sc.preset(*l)).map(|(k, _)| k).collect();
    let mut bad = Vec::new();
    let mut checked = 0;
    let mut baselines = Vec::new();
    for ctx in &case.contexts {
        let p = params(sc.as_ref(), ctx);
        let out = sc.run(&p);
        assert!(
            out.as_ref().is_ok_and(|o| o.report.ok()),
            "{}: context {ctx:?} does not run: {:?}",
            case.scene,
            out.as_ref().map(|o| &o.report.status)
        );
        baselines.push((p, fingerprint(&out)));
    }
    for spec in &specs {
        let key = spec.key;
        let exempt_kind = numerical.contains(&key)
            || ["mesh.", "solver.", "output."].iter().any(|s| key.starts_with(s))
            || case.exempt.iter().any(|(k, _)| *k == key);
        if exempt_kind {
            continue;
        }
        let changed = baselines.iter().any(|(p, base)| {
            let Some(v) = perturbed(spec, &p.values[key]) else { return false };
            let mut q = p.clone();
            q.values.insert(key.to_string(), v);
            fingerprint(&sc.run(&q)) != *base
        });
        if !changed {
            bad.push(format!("{}: {key}", case.scene));
        }
        checked += 1;
    }
    println!("{}: {checked} physics parameters perturbed, {} change no output", case.scene, bad.len());
    bad
}

const LCE_SHORT: &[(&str, &str)] = &[("heating.t_end", "\"70 degC\"")];
const EXPLICIT: &[(&str, &str)] = &[("kinetics.integrator", "\"explicit\""), ("kinetics.dt_explicit", "\"0.002 s\"")];
/// The cured-part mechanics: every network law, the uniform-stiffness check and a second
/// process setup compared.
const MECH: &[&[(&str, &str)]] = &[
    &[("material.network", "\"eight_chain\"")],
    &[("material.network", "\"mooney_rivlin\"")],
    &[("cure.source", "\"uniform\""), ("cure.uniform_ratio", "0.5")],
    &[("compare.speeds", "[\"2 mm/s\"]"), ("compare.intensities", "[\"200 W/m2\"]")],
    &[("load.kind", "\"patch\"")],
    // Cured layer by layer, each layer with its own program.
    &[
        ("layers.count", "2"),
        ("mesh.cells_y", "4"),
        ("layers.speeds", "[\"1 mm/s\", \"0.8 mm/s\"]"),
        ("layers.intensities", "[\"150 W/m2\", \"200 W/m2\"]"),
        ("layers.dark_times", "[\"1 s\"]"),
    ],
];

/// Keys of the process and network models that act only when a variant is selected.
const PHOTO_VARIANT_KEYS: &[&str] = &[
    "material.n",
    "material.c2_c1",
    "light.q",
    "absorbance.a_i",
    "absorbance.a_pol",
    "absorbance.a_mon",
    "resin.c_o0",
    "kinetics.k_p0",
    "kinetics.k_pd0",
    "kinetics.k_tsd",
    "kinetics.k_ttd0",
    "kinetics.d",
    "kinetics.c_rd",
    "kinetics.k_o",
    "kinetics.dt_explicit",
];

/// A TOML list of `item` repeated `n` times (per-voxel lists).
fn repeated(item: &str, n: usize) -> &'static str {
    Box::leak(format!("[{}]", vec![item; n].join(", ")).into_boxed_str())
}

/// `kv` added to every context.
fn with(
    kv: (&'static str, &'static str),
    contexts: Vec<Vec<(&'static str, &'static str)>>,
) -> Vec<Vec<(&'static str, &'static str)>> {
    contexts.into_iter().map(|c| [vec![kv], c].concat()).collect()
}

/// Photopolymerization contexts: the defaults; the optional models switched on
/// (diffusion-controlled rates, variable absorbance, the FE light solver; oxygen); the
/// explicit integrator; then `extra`.
fn photo_contexts(extra: &[&[(&'static str, &'static str)]]) -> Vec<Vec<(&'static str, &'static str)>> {
    let mut v = vec![
        vec![],
        vec![("kinetics.rates", "\"diffusion\""), ("absorbance.case", "\"variable\""), ("light.solver", "\"fe\"")],
        // Oxygen delays the cure: a slower scan cures the part anyway.
        vec![("kinetics.oxygen", "true"), ("laser.speed", "\"0.1 mm/s\"")],
        EXPLICIT.to_vec(),
    ];
    v.extend(extra.iter().map(|c| c.to_vec()));
    v
}

fn cases() -> Vec<Case> {
    vec![
        Case { scene: "lce_strip", contexts: vec![vec![]], exempt: vec![] },
        Case { scene: "lce_strip_crosslink", contexts: vec![vec![]], exempt: vec![] },
        Case {
            scene: "lce_hinge",
            contexts: vec![
                vec![("heating.t_end", "\"70 degC\""), ("output.snapshot_ratios", "[1.2]")],
                vec![
                    ("heating.t_end", "\"70 degC\""),
                    ("output.snapshot_ratios", "[1.2]"),
                    ("material.ink", "\"ltni\""),
                ],
            ],
            exempt: vec![],
        },
        Case {
            scene: "lce_beam",
            contexts: vec![
                vec![("heating.t_end", "\"70 degC\""), ("output.shape_ratios", "[1.2]")],
                vec![
                    ("heating.t_end", "\"70 degC\""),
                    ("output.shape_ratios", "[1.2]"),
                    ("support.kind", "\"plane\""),
                    ("support.gravity", "\"9.81 m/s2\""),
                    ("design.pattern", "[\"xp\", \"py\"]"),
                ],
                vec![
                    ("heating.t_end", "\"70 degC\""),
                    ("output.shape_ratios", "[1.2]"),
                    ("design.t_ni_blocks", "[\"50 degC\", \"60 degC\", \"55 degC\", \"45 degC\"]"),
                ],
            ],
            exempt: vec![],
        },
        Case {
            scene: "lce_voxel_beam",
            contexts: vec![
                vec![("heating.t_end", "\"70 degC\""), ("output.shape_temperatures", "[\"70 degC\"]")],
                // Inks and every director code, heated from below.
                vec![
                    ("heating.t_end", "\"70 degC\""),
                    ("output.shape_temperatures", "[\"70 degC\"]"),
                    ("heating.mode", "\"conduction\""),
                    ("design.voxels", "[\"xyzpxyzpxyzpxyzp\", \"zzxxyyppxxyyzzpp\"]"),
                    ("design.inks", "[\"mlhmmlhmmlhmmlhm\", \"hmlhmlhmlhmlhmlh\"]"),
                ],
                // Per-voxel T_NI and G (through φ(G)).
                vec![
                    ("heating.t_end", "\"70 degC\""),
                    ("output.shape_temperatures", "[\"70 degC\"]"),
                    ("design.voxels", "[\"xxxxxxxxxxxxxxxx\", \"yyyyyyyyyyyyyyyy\"]"),
                    ("design.t_ni", repeated("\"45 degC\"", 32)),
                    // Voxels below and above the optimal modulus Ḡ: both branches of φ(G).
                    ("design.g", repeated("\"0.3 MPa\", \"1 MPa\"", 16)),
                ],
            ],
            exempt: vec![],
        },
        Case {
            scene: "lce_crosslink_beam",
            contexts: vec![
                vec![("heating.t_end", "\"70 degC\""), ("output.shape_ratios", "[1.2]")],
                vec![
                    ("heating.t_end", "\"70 degC\""),
                    ("output.shape_ratios", "[1.2]"),
                    ("design.g_bottom", "\"0.2 MPa\""),
                    ("support.kind", "\"plane\""),
                    ("support.gravity", "\"9.81 m/s2\""),
                ],
            ],
            exempt: vec![],
        },
        Case {
            scene: "photo_point",
            contexts: vec![
                vec![],
                vec![("kinetics.rates", "\"constant\"")],
                [EXPLICIT, &[("kinetics.oxygen", "\"off\"")]].concat(),
            ],
            exempt: vec![],
        },
        // Layered: two layers with their own programs, then one layer scanned twice.
        Case {
            scene: "photo_cure",
            contexts: photo_contexts(&[
                &[
                    ("layers.count", "2"),
                    ("mesh.cells_y", "6"),
                    ("layers.speeds", "[\"1 mm/s\"]"),
                    ("layers.intensities", "[\"150 W/m2\"]"),
                    ("layers.dark_times", "[\"1 s\"]"),
                ],
                &[("layers.passes", "2")],
            ]),
            exempt: vec![],
        },
        // A tenth of the shipped loads: every cure variant's part must carry them.
        Case {
            scene: "photo_cantilever",
            contexts: with(("load.force", "\"2 N\""), photo_contexts(MECH)),
            exempt: vec![],
        },
        Case {
            scene: "photo_tension",
            contexts: with(("load.force", "\"50 N\""), photo_contexts(MECH)),
            exempt: vec![],
        },
        // One weight, a 2 × 2 map and few iterations keep each run short; the default
        // context only (each run is an optimisation), so the keys that act only in another
        // model variant are checked through photo_tension, whose forward model and
        // declarations photo_optimize uses.
        Case {
            scene: "photo_optimize",
            contexts: vec![vec![
                ("optimize.weights", "[1.0]"),
                ("map.points", "2"),
                ("optimize.max_iterations", "3"),
                ("output.fields", "false"),
            ]],
            exempt: [
                ("optimize.tolerance", "a stopping criterion (numerical), not reached in 3 iterations"),
                (
                    "load.y",
                    "the point load acts on the right-edge node nearest load.y, 2.5 mm apart at this mesh; checked in photo_tension",
                ),
            ]
            .into_iter()
            .chain([("load.patch_width", "acts only with load.kind = \"patch\"; checked in photo_tension")])
            .chain([(
                "cure.uncured",
                "acts only where the part has uncured material, which none of this short search's parts has; checked in photo_tension",
            )])
            .chain(PHOTO_VARIANT_KEYS.iter().map(|k| (*k, "acts only in a model variant; checked in photo_tension")))
            .collect(),
        },
    ]
    .into_iter()
    .map(|mut c| {
        if c.scene.starts_with("lce_") && c.contexts.iter().all(|x| x.is_empty()) {
            c.contexts = vec![LCE_SHORT.to_vec()];
        }
        c
    })
    .collect()
}

#[test]
fn every_declared_physics_parameter_changes_an_output() {
    let bad: Vec<String> = cases().iter().flat_map(ignored).collect();
    assert!(bad.is_empty(), "declared parameters that change no output:\n  {}", bad.join("\n  "));
}

/// The perturbation itself stays in range and differs, for every spec of every scene
/// (otherwise a key would pass the test above by never being perturbed).
#[test]
fn perturbations_are_valid() {
    for sc in scene::registry() {
        let specs = sc.specs();
        let p = Params::defaults(&specs);
        for spec in &specs {
            let v = &p.values[spec.key];
            if let Some(w) = perturbed(spec, v) {
                assert_ne!(&w, v, "{}: {}", sc.name(), spec.key);
                let mut q = p.clone();
                let as_toml = match &w {
                    Value::Real(x) => toml::Value::Float(*x),
                    Value::Integer(i) => toml::Value::Integer(*i),
                    Value::Text(t) => toml::Value::String(t.clone()),
                    Value::Bool(b) => toml::Value::Boolean(*b),
                    Value::RealList(xs) => toml::Value::Array(xs.iter().map(|x| toml::Value::Float(*x)).collect()),
                    Value::TextList(ts) => {
                        toml::Value::Array(ts.iter().map(|t| toml::Value::String(t.clone())).collect())
                    }
                };
                // Dimensional reals are written with their SI unit.
                let as_toml = match (&as_toml, spec.unit()) {
                    (toml::Value::Float(x), u) if u != morphgen::params::Unit::None => {
                        toml::Value::String(format!("{x} {}", u.si()))
                    }
                    (toml::Value::Array(a), u) if u != morphgen::params::Unit::None => toml::Value::Array(
                        a.iter()
                            .map(|x| toml::Value::String(format!("{} {}", x.as_float().unwrap(), u.si())))
                            .collect(),
                    ),
                    _ => as_toml,
                };
                q.set(&specs, spec.key, as_toml).unwrap_or_else(|e| panic!("{}: {e}", sc.name()));
            }
        }
    }
}
