//! Extremes: every scene run at the corners of a box of its key parameters (order
//! parameter up to 0.999, very narrow and very wide transitions, moduli near zero and
//! exactly at Ḡ and G_t, thin layers, laser intensity and speed at their bounds, zero and
//! huge absorbance, explicit kinetics at a coarse step). Each case must not panic; an ok
//! output must hold only finite scalars and curve values; a failed status must carry a
//! reason; an input rejected by the scene (`Err`) must say why. The share of failed solves
//! per scene stays under a stated bound. Coarse meshes and short heating keep the file
//! fast. `cargo test --release --test extremes -- --nocapture` prints the table.

use morphgen::fe::stepping::Status;
use morphgen::params::Params;
use morphgen::scene::{self, SceneOutput};
use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};

type Case = Vec<(String, String)>;

fn item(v: &str) -> toml::Value {
    morphgen::params::toml_literal(v).unwrap()
}

/// Every combination of the axes (each axis: a list of alternative override sets),
/// appended to `base`.
fn corners(base: &[(&str, &str)], axes: &[Vec<Vec<(&str, &str)>>]) -> Vec<Case> {
    let mut cases: Vec<Case> = vec![base.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect()];
    for axis in axes {
        let mut next = Vec::new();
        for c in &cases {
            for alt in axis {
                let mut c = c.clone();
                c.extend(alt.iter().map(|(k, v)| (k.to_string(), v.to_string())));
                next.push(c);
            }
        }
        cases = next;
    }
    cases
}

fn axis<'a>(key: &'a str, values: &[&'a str]) -> Vec<Vec<(&'a str, &'a str)>> {
    values.iter().map(|v| vec![(key, *v)]).collect()
}

/// Cantilever without weight, or the plane with the self-weight that holds the beam on it.
fn support_axis() -> Vec<Vec<(&'static str, &'static str)>> {
    vec![
        vec![("support.kind", "\"cantilever\"")],
        vec![("support.kind", "\"plane\""), ("support.gravity", "\"9.81 m/s2\"")],
    ]
}

enum Outcome {
    Ok,
    Failed(String),
    Rejected(String),
}

fn non_finite(out: &SceneOutput) -> Option<String> {
    for (k, v) in &out.scalars {
        if !v.is_finite() {
            return Some(format!("scalar {k} = {v}"));
        }
    }
    for c in &out.curves {
        for (i, r) in c.rows.iter().enumerate() {
            for (j, v) in r.iter().enumerate() {
                if !v.is_finite() {
                    return Some(format!("curve {} row {i} column {} = {v}", c.name, c.columns[j]));
                }
            }
        }
    }
    None
}

/// The kind of a failure reason (its numbers differ from case to case).
fn kind(reason: &str) -> String {
    const KNOWN: &[&str] = &[
        "explicit Euler cannot resolve",
        "Newton did not converge",
        "linear solver: inaccurate solve",
        "inverted element",
        "negative or non-finite concentration",
        "singular",
        "diverge",
    ];
    match KNOWN.iter().find(|k| reason.contains(*k)) {
        Some(k) => k.to_string(),
        None => reason.chars().filter(|c| !c.is_ascii_digit()).take(60).collect(),
    }
}

/// Runs every case of `name`, prints the table, and checks the invariants and that the
/// failed share is at most `max_failed` (a fraction of the cases).
fn sweep(name: &str, cases: Vec<Case>, max_failed: f64) {
    let s = scene::find(name).unwrap();
    let specs = s.specs();
    let t0 = std::time::Instant::now();
    let mut problems = Vec::new();
    let (mut ok, mut failed, mut rejected) = (0, 0, 0);
    let mut reasons: BTreeMap<String, usize> = BTreeMap::new();
    for case in &cases {
        let mut p = Params::defaults(&specs);
        for (k, v) in case {
            p.set(&specs, k, item(v)).unwrap_or_else(|e| panic!("{name}: override {k} = {v}: {e}"));
        }
        let label = case.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(" ");
        let outcome = match catch_unwind(AssertUnwindSafe(|| s.run(&p))) {
            Err(e) => {
                let msg = e
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                problems.push(format!("PANIC ({msg}) at {label}"));
                continue;
            }
            Ok(Err(e)) => Outcome::Rejected(e),
            Ok(Ok(out)) => match &out.report.status {
                Status::Ok => {
                    if let Some(bad) = non_finite(&out) {
                        problems.push(format!("non-finite {bad} at {label}"));
                    }
                    Outcome::Ok
                }
                Status::Failed(_, r) => Outcome::Failed(r.clone()),
            },
        };
        match outcome {
            Outcome::Ok => ok += 1,
            Outcome::Failed(r) => {
                failed += 1;
                if r.trim().is_empty() {
                    problems.push(format!("failed without a reason at {label}"));
                }
                *reasons.entry(format!("failed: {}", kind(&r))).or_default() += 1;
                eprintln!("  {name} failed: {r} at {label}");
            }
            Outcome::Rejected(r) => {
                rejected += 1;
                if r.trim().is_empty() {
                    problems.push(format!("rejected without a reason at {label}"));
                }
                *reasons.entry(format!("rejected: {}", kind(&r))).or_default() += 1;
                eprintln!("  {name} rejected: {r} at {label}");
            }
        }
    }
    let n = cases.len();
    let reasons: Vec<String> = reasons.iter().map(|(r, k)| format!("{k}× {r}")).collect();
    eprintln!(
        "| {name:<20} | cases {n:>3} | ok {ok:>3} | failed {failed:>3} | rejected {rejected:>3} | {:.1} s | {}",
        t0.elapsed().as_secs_f64(),
        if reasons.is_empty() { "-".to_string() } else { reasons.join("; ") }
    );
    assert!(problems.is_empty(), "{name}:\n  {}", problems.join("\n  "));
    assert!(
        failed as f64 <= max_failed * n as f64,
        "{name}: {failed} of {n} cases failed, more than the bound {max_failed}"
    );
}

/// Material point: Q0 ∈ {0, 0.999} × c ∈ {1e-3 K, 999 K} × T_NI at both ends × both
/// directors, plus a fine temperature step. Bound: no failures (closed form).
#[test]
fn lce_strip_extremes() {
    let cases = corners(
        &[],
        &[
            axis("material.q0", &["0.0", "0.999"]),
            axis("material.c", &["\"0.001 K\"", "\"999 K\""]),
            axis("material.t_ni", &["\"-100 degC\"", "\"86 degC\"", "\"400 degC\""]),
            axis("material.director", &["\"x\"", "\"y\""]),
            vec![
                vec![],
                vec![
                    ("heating.t_start", "\"-100 degC\""),
                    ("heating.t_end", "\"400 degC\""),
                    ("output.step", "\"0.01 K\""),
                ],
            ],
        ],
    );
    sweep("lce_strip", cases, 0.0);
}

/// φ(G) at G → 0, exactly Ḡ, exactly G_t and far above, with extreme exponents and
/// Q0 at its bounds. Bound: no failures (closed form).
#[test]
fn lce_strip_crosslink_extremes() {
    let cases = corners(
        &[],
        &[
            axis("material.g", &["\"1e-6 Pa\"", "\"1 MPa\"", "\"5 MPa\"", "\"999 GPa\"", "\"4.999999 MPa\""]),
            axis("material.q0", &["0.0", "0.999"]),
            vec![
                vec![],
                vec![("material.alpha_1", "1e-6"), ("material.alpha_2", "1e-6")],
                vec![("material.alpha_1", "99.9"), ("material.alpha_2", "99.9")],
            ],
            axis("material.c", &["\"0.001 K\"", "\"999 K\""]),
        ],
    );
    sweep("lce_strip_crosslink", cases, 0.0);
}

const HINGE_BASE: &[(&str, &str)] = &[
    ("heating.t_end", "\"80 degC\""),
    ("heating.rate", "\"10 K/s\""),
    ("heating.dt", "\"0.5 s\""),
    ("mesh.cells_x", "2"),
    ("mesh.cells_y", "1"),
    ("mesh.tile_cells_x", "2"),
    ("output.curve_step", "\"10 K\""),
    ("output.snapshot_ratios", "[1.2]"),
    ("output.fields", "false"),
];

/// Hinge: Q0 ∈ {0, 0.999} × G ∈ {1 Pa, 1 GPa} × thin/thick layers × narrow/wide hinge,
/// plus a razor-sharp transition, uniform heating, extreme heating rates and steps and
/// T_NI at both ends. Measured: 3 of 32 fail, all Q0 = 0.999 with G = 1 Pa next to
/// 333 MPa tiles (stiffness ratio 3e8: the linear solve is inaccurate and the step is cut
/// back to the minimum, reported). Bound 0.3.
#[test]
fn lce_hinge_extremes() {
    let mut cases = corners(
        HINGE_BASE,
        &[
            axis("material.q0", &["0.0", "0.999"]),
            axis("material.g", &["\"1 Pa\"", "\"1 GPa\""]),
            axis("geometry.thickness", &["\"0.01 mm\"", "\"2 mm\""]),
            axis("geometry.hinge_width", &["\"0.05 mm\"", "\"5 mm\""]),
        ],
    );
    cases.extend(corners(
        HINGE_BASE,
        &[
            axis("material.c", &["\"0.001 K\"", "\"999 K\""]),
            axis("heating.mode", &["\"conduction\"", "\"uniform\""]),
            axis("mesh.order", &["\"linear\"", "\"quadratic\""]),
        ],
    ));
    cases.extend(corners(
        HINGE_BASE,
        &[
            axis("heating.rate", &["\"0.5 K/s\"", "\"9999 K/s\""]),
            axis("heating.dt", &["\"0.05 s\"", "\"50 s\""]),
            vec![
                vec![("material.t_ni", "\"-100 degC\""), ("output.snapshot_ratios", "[]")],
                vec![("material.t_ni", "\"400 degC\""), ("output.snapshot_ratios", "[]")],
            ],
        ],
    ));
    sweep("lce_hinge", cases, 0.3);
}

const BEAM_BASE: &[(&str, &str)] = &[
    ("heating.mode", "\"uniform\""),
    ("heating.t_end", "\"80 degC\""),
    ("heating.dt", "\"1 s\""),
    ("mesh.cells_x", "2"),
    ("mesh.cells_y", "1"),
    ("output.curve_step", "\"5 K\""),
    ("output.shape_ratios", "[1.2]"),
    ("output.fields", "false"),
];

/// Architected beam: Q0 × G × support × block width, plus a sharp transition under
/// conduction heating, all-passive and mixed patterns, T_NI at both ends. Measured: 1 of
/// 36 fails (Q0 = 0.999, G = 1 Pa on the plane: Newton stalls at the round-off floor of
/// the residual, reported). Bound 0.2.
#[test]
fn lce_beam_extremes() {
    let mut cases = corners(
        BEAM_BASE,
        &[
            axis("material.q0", &["0.0", "0.999"]),
            axis("material.g", &["\"1 Pa\"", "\"1 GPa\""]),
            support_axis(),
            axis("design.block_width", &["0.125", "1.0"]),
        ],
    );
    cases.extend(corners(
        BEAM_BASE,
        &[
            axis("material.c", &["\"0.001 K\"", "\"999 K\""]),
            axis("heating.mode", &["\"conduction\"", "\"uniform\""]),
            axis("geometry.thickness", &["\"0.01 mm\"", "\"5 mm\""]),
        ],
    ));
    cases.extend(corners(
        BEAM_BASE,
        &[
            axis("design.pattern", &["[\"pp\"]", "[\"xp\", \"py\"]", "[\"xy\", \"yx\"]"]),
            axis("design.t_ni_y", &["\"-100 degC\"", "\"400 degC\""]),
            axis("material.q0", &["0.0", "0.999"]),
        ],
    ));
    sweep("lce_beam", cases, 0.2);
}

const XBEAM_BASE: &[(&str, &str)] = &[
    ("heating.mode", "\"uniform\""),
    ("heating.t_end", "\"80 degC\""),
    ("heating.dt", "\"1 s\""),
    ("mesh.cells_x", "8"),
    ("mesh.cells_y", "1"),
    ("output.curve_step", "\"5 K\""),
    ("output.shape_ratios", "[1.2]"),
    ("output.fields", "false"),
];

/// Cross-link beam: G_bottom near 0, exactly Ḡ, exactly G_t and far above × layers or
/// gradient × extreme ratio; thin layers through the thickness ratio. Measured: 0 of 32
/// fail. Bound 0.1.
#[test]
fn lce_crosslink_beam_extremes() {
    let mut cases = corners(
        XBEAM_BASE,
        &[
            axis("design.g_bottom", &["\"1e-3 Pa\"", "\"0.4 MPa\"", "\"6 MPa\"", "\"1 GPa\""]),
            axis("design.kind", &["\"layers\"", "\"graded\""]),
            axis("design.ratio", &["0.001", "1.0", "1000.0"]),
        ],
    );
    cases.extend(corners(
        XBEAM_BASE,
        &[axis("design.thickness_ratio", &["0.001", "999.0"]), axis("material.q0", &["0.0", "0.999"]), support_axis()],
    ));
    sweep("lce_crosslink_beam", cases, 0.1);
}

/// Point cure: I0 tiny and very large × oxygen × rate law × integrator (explicit at a
/// coarse Δt) × no initiator. Explicit Euler at Δt = 0.5 s is beyond its stability
/// limit almost everywhere and must fail with that reason, not produce garbage.
/// Bound: see the test.
#[test]
fn photo_point_extremes() {
    let cases = corners(
        &[("exposure.time", "\"5 s\""), ("output.samples", "21")],
        &[
            axis("exposure.intensities", &["[\"1e-6 W/m2\"]", "[\"999999 W/m2\"]"]),
            axis("kinetics.oxygen", &["\"both\"", "\"off\""]),
            axis("kinetics.rates", &["\"constant\"", "\"diffusion\""]),
            vec![
                vec![("kinetics.integrator", "\"implicit\"")],
                vec![("kinetics.integrator", "\"explicit\""), ("kinetics.dt_explicit", "\"0.5 s\"")],
                vec![("kinetics.integrator", "\"explicit\""), ("kinetics.dt_explicit", "\"1e-3 s\"")],
            ],
            axis("resin.c_i0", &["\"0 mol/m3\"", "\"20 mol/m3\"", "\"1e5 mol/m3\""]),
        ],
    );
    // Measured: 33 of 72 fail, all explicit Euler: Δt = 0.5 s beyond its stability limit
    // (29) and Δt = 1 ms at I0 = 999999 W/m2 with C_I0 = 1e5 mol/m3 (negative C_M, 4);
    // the implicit integrator never fails. Bound 0.6.
    sweep("photo_point", cases, 0.6);
}

const CURE_BASE: &[(&str, &str)] =
    &[("mesh.cells_x", "6"), ("mesh.cells_y", "3"), ("output.fields", "false"), ("time.steps_per_spot", "1")];

/// Vat cure: I_m tiny and very large × v at both ends × absorbance 0, default and huge ×
/// integrator (explicit at a coarse Δt) × light solver; then variable absorbance,
/// oxygen and the diffusion-controlled rates at I_m's bounds. Bound: see the test.
#[test]
fn photo_cure_extremes() {
    let mut cases = corners(
        CURE_BASE,
        &[
            axis("laser.intensity", &["\"1e-6 W/m2\"", "\"999999 W/m2\""]),
            axis("laser.speed", &["\"1e-5 m/s\"", "\"0.999 m/s\""]),
            axis("absorbance.a", &["\"0 1/m\"", "\"600 1/m\"", "\"9999999 1/m\""]),
            vec![
                vec![("kinetics.integrator", "\"rosenbrock\"")],
                vec![("kinetics.integrator", "\"implicit\"")],
                vec![("kinetics.integrator", "\"explicit\""), ("kinetics.dt_explicit", "\"5 s\"")],
            ],
            axis("light.solver", &["\"exact\"", "\"fe\""]),
        ],
    );
    cases.extend(corners(
        CURE_BASE,
        &[
            axis("laser.intensity", &["\"1e-6 W/m2\"", "\"999999 W/m2\""]),
            axis("absorbance.case", &["\"constant\"", "\"variable\""]),
            axis("kinetics.oxygen", &["false", "true"]),
            axis("kinetics.rates", &["\"constant\"", "\"diffusion\""]),
        ],
    ));
    // Measured: only explicit Euler at Δt = 5 s under I_m = 999999 W/m2 fails (and says
    // why), 5 of 64 cases; bound 0.2.
    sweep("photo_cure", cases, 0.2);
}

const MECH_BASE: &[(&str, &str)] = &[
    ("mesh.cells_x", "6"),
    ("mesh.cells_y", "2"),
    ("output.fields", "false"),
    ("output.points", "3"),
    ("time.steps_per_spot", "1"),
];

/// The cured part under load: I_m at its bounds (nothing cures / everything cures) × v at
/// its bounds × the three network laws, then the ersatz modulus at both ends and the
/// largest force. Bound: see the tests.
fn mech_cases() -> Vec<Case> {
    let mut cases = corners(
        MECH_BASE,
        &[
            axis("laser.intensity", &["\"1e-6 W/m2\"", "\"150 W/m2\"", "\"999999 W/m2\""]),
            axis("laser.speed", &["\"1e-5 m/s\"", "\"0.999 m/s\""]),
            axis("material.network", &["\"gaussian\"", "\"eight_chain\"", "\"mooney_rivlin\""]),
        ],
    );
    cases.extend(corners(
        MECH_BASE,
        &[axis("cure.g_min_ratio", &["1e-6", "0.5"]), axis("material.n", &["1.03", "999999"])],
    ));
    cases
}

/// Measured: 12 of 23 fail, all with the load on uncured material (class
/// `uncured_load_point`): I_m = 1e-6 W/m2 cures nothing at either speed and v = 0.999 m/s
/// leaves the load corner uncured, and uncured resin is not part of the body (docs/model.md
/// §4.3; under the former ersatz bulk 4 of these failed, the 8-chain law locking in the
/// ersatz material, and the rest reported a deflection of liquid resin); bound 0.55.
#[test]
fn photo_cantilever_extremes() {
    let mut cases = mech_cases();
    cases.extend(corners(MECH_BASE, &[axis("load.force", &["\"999999 N\""])]));
    sweep("photo_cantilever", cases, 0.55);
}

/// Measured: 13 of 23 fail: 12 with the load on uncured material (I_m = 1e-6 W/m2 cures
/// nothing, v = 0.999 m/s leaves 97 % of the part uncured even at I_m = 1e6 W/m2; uncured
/// resin is not part of the body, docs/model.md §4.3) and the reason says so, one with
/// Newton failing under 999999 N; bound 0.6.
#[test]
fn photo_tension_extremes() {
    let mut cases = mech_cases();
    cases.extend(corners(MECH_BASE, &[axis("load.force", &["\"999999 N\""])]));
    sweep("photo_tension", cases, 0.6);
}
