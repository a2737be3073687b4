//! Helpers shared by the integration tests that drive the binary or run scenes.
// Each test crate uses its own subset of these.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Command;

pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_morphgen"))
}

/// A fresh, empty scratch folder `morphgen-<prefix>-<pid>-<name>` in the temp dir.
pub fn scratch(prefix: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("morphgen-{prefix}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The Python interpreter of the tests that read datasets from Python: `MORPHGEN_PYTHON`,
/// which `scripts/test` sets to the project-local `.venv` made from scripts/requirements.txt.
pub fn python() -> Command {
    match std::env::var_os("MORPHGEN_PYTHON") {
        Some(p) if !p.is_empty() => Command::new(p),
        _ => panic!(
            "MORPHGEN_PYTHON is not set: run the tests with scripts/test (it makes .venv from \
             scripts/requirements.txt), or set MORPHGEN_PYTHON to a python that has those packages"
        ),
    }
}

/// A strip campaign of 40 samples in 5 shard files of 8 rows: four sampled parameters
/// (every distribution kind), a scalar and a curve output, a split.
pub const STRIP_CAMPAIGN: &str = r#"
[campaign]
scene = "lce_strip"
samples = 40
seed = 7
design = "lhs"
shard_rows = 8
row_group_rows = 4

[sample."material.t_ni"]
dist = "uniform"
low = "60 degC"
high = "100 degC"

[sample."material.c"]
dist = "log_uniform"
low = "2 K"
high = "20 K"

[sample."material.q0"]
dist = "truncated_normal"
mean = 0.4
std = 0.1
low = 0.1
high = 0.7

[sample."material.director"]
dist = "choice"
values = ["x", "y"]

[outputs]
scalars = ["lambda_par_end"]
curves = [{ name = "strip", columns = ["T", "lambda_par"], points = 12 }]

[split]
train = 0.5
val = 0.25
test = 0.25
"#;

/// A beam campaign of 64 samples in shards of 4, slow enough (tens of ms per sample) to
/// kill or meet a run part-way.
pub const BEAM_CAMPAIGN: &str = r#"
[campaign]
scene = "lce_beam"
samples = 64
seed = 3
design = "sobol"
shard_rows = 4

[fixed.heating]
mode = "uniform"
t_end = "80 degC"
dt = "1 s"

[fixed.mesh]
order = "quadratic"
cells_x = 4
cells_y = 1

[fixed.output]
shape_ratios = [1.2]
fields = false
curve_step = "2 K"

[sample."design.t_ni_y"]
dist = "uniform"
low = "40 degC"
high = "70 degC"

[outputs]
scalars = ["corner_x_end", "corner_y_end"]
curves = [{ name = "tip_path", columns = ["x_P", "y_P"], points = 8 }]
"#;

/// Every row of every shard in `dir`, without the wall-time column, in file order.
pub fn rows_without_wall_time(dir: &std::path::Path) -> Vec<arrow_array::RecordBatch> {
    shard_batches(dir)
        .into_iter()
        .map(|b| {
            let keep: Vec<usize> =
                (0..b.num_columns()).filter(|&i| b.schema().field(i).name() != "wall_time_s").collect();
            let b = b.project(&keep).unwrap();
            // Who computed a shard and when (file metadata) differs between identical reruns.
            let mut schema = b.schema().as_ref().clone();
            schema.metadata.retain(|k, _| !k.starts_with("morphgen.provenance."));
            b.with_schema(std::sync::Arc::new(schema)).unwrap()
        })
        .collect()
}

/// Every record batch of the `.parquet` files in `dir/shards`, in file order.
pub fn shard_batches(dir: &std::path::Path) -> Vec<arrow_array::RecordBatch> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir.join("shards"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
        .collect();
    files.sort();
    let mut out = Vec::new();
    for f in files {
        let r =
            parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(&f).unwrap())
                .unwrap()
                .build()
                .unwrap();
        out.extend(r.map(|b| b.unwrap()));
    }
    out
}

/// Files under `dir` (recursively) whose names end in `.tmp`.
pub fn temp_files(dir: &std::path::Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                out.extend(temp_files(&p));
            } else if p.to_string_lossy().ends_with(".tmp") {
                out.push(p);
            }
        }
    }
    out
}

/// Runs an example script of scripts/inverse_design/ in its quick mode, with the test's
/// binary and 2 threads, into a fresh folder (returned); panics with its output on failure.
pub fn run_quick_example(script: &str, tag: &str) -> PathBuf {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let d = std::env::temp_dir().join(format!("morphgen-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let py = python().get_program().to_owned();
    let o = Command::new("bash")
        .arg(root.join("scripts/inverse_design").join(script))
        .args(["--quick", "--threads", "2", "--out"])
        .arg(&d)
        .arg("--bin")
        .arg(env!("CARGO_BIN_EXE_morphgen"))
        .env("JAX_PLATFORMS", "cpu")
        .env("MORPHGEN_PYTHON", py)
        .output()
        .expect("bash must be installed");
    assert!(
        o.status.success(),
        "{script} --quick failed (MORPHGEN_PYTHON needs the packages of scripts/requirements.txt: run the tests with scripts/test)\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    d
}

/// The number at `path` in a JSON report.
pub fn num(v: &serde_json::Value, path: &[&str]) -> f64 {
    let mut x = v;
    for k in path {
        x = &x[*k];
    }
    x.as_f64().unwrap_or_else(|| panic!("report has no number at {path:?}: {v}"))
}

/// The inputs of one scene run: the declared defaults, then `over` (TOML literals).
pub fn scene_params(sc: &dyn morphgen::scene::Scene, over: &[(&str, &str)]) -> morphgen::params::Params {
    let specs = sc.specs();
    let mut p = morphgen::params::Params::defaults(&specs);
    for (k, v) in over {
        p.set_literal(&specs, k, v).unwrap_or_else(|e| panic!("{}: {k} = {v}: {e}", sc.name()));
    }
    p
}

/// Strip rows (a material point: milliseconds each) from an extensible design, in shards of
/// 4 so that 10 samples end in a partial shard.
pub fn sobol(samples: u64) -> String {
    STRIP_CAMPAIGN
        .replace("design = \"lhs\"", "design = \"sobol\"")
        .replace("samples = 40", &format!("samples = {samples}"))
        .replace("shard_rows = 8", "shard_rows = 4")
}

/// Writes `text` to `dir`/`name` and returns the path.
pub fn write(dir: &std::path::Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// `morphgen generate CFG --out OUT --quiet EXTRA…`, never under a fault plan.
pub fn generate(cfg: &std::path::Path, out: &std::path::Path, extra: &[&str]) -> std::process::Output {
    bin()
        .arg("generate")
        .arg(cfg)
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .args(extra)
        .env_remove("MORPHGEN_FAULT_AT")
        .output()
        .unwrap()
}

/// A command's stdout and stderr together.
pub fn text(o: &std::process::Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

pub fn ok(o: &std::process::Output) {
    assert!(o.status.success(), "{}", text(o));
}

pub fn json(p: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}
