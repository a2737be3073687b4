//! Layer-by-layer cure (docs/model.md §4.5): each layer deposited on the stack below and
//! exposed by its own scan program, the light reaching the lower layers through the
//! material above, the kinetics state carried from one exposure to the next. Checked
//! against the single-pass cure, two independent cures and Beer–Lambert's closed form.

use morphgen::fe::element::{ElementValues, Quadrature};
use morphgen::fe::mesh::{Axis, Mesh, Order};
use morphgen::params::Params;
use morphgen::process::laser::Laser;
use morphgen::process::vat::{Layer, ProcessParams, Vat, cure_layers, cure_part, stack_mesh};
use morphgen::scene::{self, SceneOutput};

fn run_cure(over: &[(&str, &str)]) -> Result<SceneOutput, String> {
    let sc = scene::find("photo_cure").unwrap();
    let specs = sc.specs();
    let mut p = Params::defaults(&specs);
    for (k, v) in over {
        p.set_literal(&specs, k, v).unwrap_or_else(|e| panic!("{k} = {v}: {e}"));
    }
    sc.run(&p)
}

/// The scene: a stack of one layer whose program is given in the `layers` section (so the
/// layered path runs) has the single-pass scene's scalars to round-off; the per-layer
/// table of a 5-layer part has one row per layer, its Γ adds up, and a lower layer is
/// better cured than the fast-scanned top. Inputs that do not make a stack are refused.
#[test]
fn photo_cure_layers_section() {
    let one = run_cure(&[]).unwrap();
    let stacked = run_cure(&[("layers.speeds", "[\"1 mm/s\"]")]).unwrap();
    for k in ["mean_c_a_ratio", "mean_rho", "mean_G_ratio", "uncured_fraction", "cure_depth", "Gamma"] {
        let (a, b) = (one.scalars[k], stacked.scalars[k]);
        assert!((a - b).abs() <= 1e-15 * a.abs(), "{k}: single pass {a}, one layer {b}");
    }
    let five = run_cure(&[
        ("layers.count", "5"),
        ("layers.speeds", "[\"0.5 mm/s\", \"1 mm/s\", \"1 mm/s\", \"2 mm/s\", \"2 mm/s\"]"),
    ])
    .unwrap();
    assert!(five.report.ok(), "{:?}", five.report.status);
    let table = five.curves.iter().find(|c| c.name == "layers").unwrap();
    assert_eq!(table.rows.len(), 5);
    let gamma: f64 = table.column("Gamma").unwrap().iter().sum();
    assert!((gamma - five.scalars["Gamma"]).abs() < 1e-12 * gamma);
    let g = table.column("mean_G_ratio").unwrap();
    assert!(g[0] > g[4], "bottom {} vs top {}", g[0], g[4]);
    for (over, key) in [
        (vec![("layers.count", "3")], "mesh.cells_y"),
        (vec![("layers.count", "2"), ("layers.speeds", "[\"1 mm/s\", \"1 mm/s\", \"1 mm/s\"]")], "layers.speeds"),
    ] {
        match run_cure(&over) {
            Err(e) => assert!(e.contains(key) && e.contains("allowed"), "{e}"),
            Ok(_) => panic!("{over:?} accepted"),
        }
    }
}

const W: f64 = 0.01;

fn layer(thickness: f64, cells: usize, speed: f64, intensity: f64, dark: f64) -> Layer {
    Layer { thickness, cells, laser: Laser::new(intensity, speed, 1e-6, W, dark).unwrap(), passes: 1 }
}

/// The thesis' process (constant A = 600 1/m, constant rates, implicit kinetics) on a
/// 10 mm scan, so each cure takes a fraction of a second.
fn process() -> ProcessParams {
    let mut p = ProcessParams::thesis(1e-3, 150.0).unwrap();
    p.laser = Laser::new(150.0, 1e-3, 1e-6, W, 0.0).unwrap();
    p
}

/// One layer is today's single-pass cure of the same vat: the same mesh (one block of
/// cells from −h to 0), the same schedule, so the same numbers to round-off (asserted
/// bit-identical: no operation differs).
#[test]
fn one_layer_equals_the_single_pass_cure() {
    let pr = process();
    for order in [Order::Linear, Order::Quadratic] {
        let l = layer(4e-3, 4, 1e-3, 150.0, 2.0);
        let mut single = pr;
        single.laser = l.laser;
        let mesh = Mesh::structured(&Axis::uniform(0.0, W, 5), &Axis::uniform(-4e-3, 0.0, 4), order, |_, _| 0);
        let values = ElementValues::new(&mesh, &Quadrature::for_order(order)).unwrap();
        let want = cure_part(&mesh, &values, &single).unwrap();
        let got = cure_layers(W, 5, order, &[l], &pr).unwrap();
        assert_eq!(got.mesh.nodes, mesh.nodes, "{order:?}: mesh");
        assert_eq!(got.field.rho, want.rho, "{order:?}: ρ");
        assert_eq!(got.field.g, want.g, "{order:?}: G");
        assert_eq!(got.energy, single.laser.energy());
    }
}

/// Two layers where the second receives no light (peak intensity 1e-300 W/m²: initiation
/// ~1e-300, far below round-off) are two independent cures: the top layer stays uncured
/// (ρ < 1e-12), and the bottom layer equals the bottom layer cured alone with a dark time
/// extended by the second exposure's duration (its radicals keep reacting while the second
/// layer is scanned in the dark). The two runs step time differently (the second exposure
/// has its own macro steps), so they agree to the kinetics tolerance (1e-5 per step), not
/// to round-off: measured 4.9e-8 relative, asserted 1e-6.
#[test]
fn an_unlit_second_layer_equals_two_independent_cures() {
    let pr = process();
    let (t1, t2) = (3e-3, 2e-3);
    let bottom = layer(t1, 3, 1e-3, 150.0, 1.0);
    let top = layer(t2, 2, 2e-3, 1e-300, 0.5);
    let got = cure_layers(W, 5, Order::Linear, &[bottom, top], &pr).unwrap();
    let mut alone = pr;
    alone.laser = Laser::new(150.0, 1e-3, 1e-6, W, 1.0 + top.laser.end_time()).unwrap();
    let mesh = Mesh::structured(&Axis::uniform(0.0, W, 5), &Axis::uniform(-t1, 0.0, 3), Order::Linear, |_, _| 0);
    let values = ElementValues::new(&mesh, &Quadrature::for_order(Order::Linear)).unwrap();
    let want = cure_part(&mesh, &values, &alone).unwrap();
    let n1 = want.rho.len();
    let mut worst = 0.0f64;
    for q in 0..n1 {
        // Same point: the bottom layer's rows are the first rows of the stack.
        assert!((got.values.xq[q][0] - values.xq[q][0]).abs() < 1e-15);
        assert!((got.values.xq[q][1] - (values.xq[q][1] - t2)).abs() < 1e-15);
        worst = worst.max((got.field.rho[q] - want.rho[q]).abs() / want.rho[q]);
    }
    println!("bottom layer vs independent cure: max relative Δρ {worst:.2e}");
    assert!(worst < 1e-6, "max relative Δρ {worst}");
    let top_rho = &got.field.rho[n1..];
    assert!(!top_rho.is_empty() && top_rho.iter().all(|r| *r < 1e-12), "{top_rho:?}");
    // After the first exposure the top layer did not exist yet.
    assert!(got.rho_after[0][n1..].iter().all(|r| *r == 0.0));
}

/// Beer–Lambert through the stack: with constant absorbance A the light of exposure k at
/// a point of any layer below is I = Ī exp(−A d), d its depth below the top of layer k —
/// the light crosses every layer above, whatever its state. Checked on the stacks of one,
/// two and three layers of a three-layer part (the trapezoid optical depth is exact for
/// constant A: 1e-12). And a lower layer keeps curing: its ρ grows with every exposure.
#[test]
fn light_crosses_the_stack_as_beer_lambert() {
    let pr = process();
    let a = pr.absorbance.a_pol;
    assert!(pr.absorbance.is_constant() && a > 0.0);
    let layers =
        [layer(2e-3, 2, 1e-3, 150.0, 0.0), layer(1e-3, 2, 1e-3, 150.0, 0.0), layer(1.5e-3, 3, 1e-3, 150.0, 0.0)];
    let h: f64 = layers.iter().map(|l| l.thickness).sum();
    for order in [Order::Linear, Order::Quadratic] {
        for k in 1..=3 {
            let mesh = stack_mesh(W, 4, order, &layers[..k], &layers);
            let values = ElementValues::new(&mesh, &Quadrature::for_order(order)).unwrap();
            let vat = Vat::new(&mesh, &values, pr.kinetics, pr.absorbance, pr.light, pr.integrator).unwrap();
            let top = -h + layers[..k].iter().map(|l| l.thickness).sum::<f64>();
            for (q, p) in values.xq.iter().enumerate() {
                let exact = (-a * (top - p[1])).exp();
                let got = vat.light.attenuation()[q];
                assert!((got - exact).abs() < 1e-12, "{order:?} stack {k}, y = {}: {got} vs {exact}", p[1]);
            }
        }
    }
    let cured = cure_layers(W, 4, Order::Linear, &layers, &pr).unwrap();
    let bottom = layers[0].cells * 4 * 4; // cells of layer 0 × Q4 points per cell
    for q in 0..bottom {
        let r: Vec<f64> = cured.rho_after.iter().map(|r| r[q]).collect();
        assert!(r[0] > 0.0 && r[1] > r[0] && r[2] > r[1], "point {q}: ρ after each exposure {r:?}");
    }
}

/// Beer–Lambert through a stack of different materials: a fresh top layer (ρ = 0,
/// A_mon = 600 1/m) on a fully cured one (ρ = 1, A_pol = 2400 1/m; A_I = 0), the state the
/// bottom layer carries into the next exposure. Closed form: τ = A_mon d above the
/// interface, A_mon t_top + A_pol (d − t_top) below. The light projects the absorbance on
/// the nodes (lumped, Q4) and integrates τ by the trapezoid rule down each column, so the
/// interface node carries the mean of the two absorbances: in the two cells touching the
/// interface τ is off by at most Δy ΔA/4, and the errors of those two cells cancel below
/// them, where τ is exact to round-off (asserted 1e-12).
#[test]
fn light_crosses_a_cured_layer_with_its_own_absorbance() {
    let mut pr = process();
    pr.absorbance.a_i = 0.0;
    pr.absorbance.a_pol = 2400.0;
    pr.absorbance.a_mon = 600.0;
    let (cells, dy) = (4, 0.5e-3);
    let layers = [layer(cells as f64 * dy, cells, 1e-3, 150.0, 0.0), layer(cells as f64 * dy, cells, 1e-3, 150.0, 0.0)];
    let mesh = stack_mesh(W, 3, Order::Linear, &layers, &layers);
    let values = ElementValues::new(&mesh, &Quadrature::for_order(Order::Linear)).unwrap();
    let mut vat = Vat::new(&mesh, &values, pr.kinetics, pr.absorbance, pr.light, pr.integrator).unwrap();
    let t_top = layers[1].thickness;
    let interface = -t_top;
    let mut states = vat.points.clone();
    for (q, s) in states.iter_mut().enumerate() {
        if values.xq[q][1] < interface {
            s.y[2] = 0.0; // all monomer converted: ρ = 1
        }
    }
    vat.restart_from(&states).unwrap();
    let (a_t, a_l) = (pr.absorbance.a_mon, pr.absorbance.a_pol);
    let (mut near, mut far) = (0.0f64, 0.0f64);
    for (q, p) in values.xq.iter().enumerate() {
        let d = -p[1];
        let exact = if d <= t_top { a_t * d } else { a_t * t_top + a_l * (d - t_top) };
        let got = -vat.light.attenuation()[q].ln();
        if (p[1] - interface).abs() < dy {
            near = near.max((got - exact).abs());
        } else {
            far = far.max((got - exact).abs() / exact);
        }
    }
    println!(
        "optical depth through the cured layer: max error {near:.3e} next to the interface, {far:.2e} relative elsewhere"
    );
    assert!(near <= dy * (a_l - a_t) / 4.0 * (1.0 + 1e-9), "next to the interface: {near}");
    assert!(far < 1e-12, "away from the interface: {far}");
}
