//! Readers find the data unaided: the card's Hugging Face front matter (`load_dataset(DIR)`
//! with no arguments, offline), `croissant.json` (validated and read with mlcroissant),
//! `validate` checking croissant.json, the run-history picture, and the installable Python
//! package (installed into a throwaway folder, then streamed). Needs MORPHGEN_PYTHON with the
//! packages of scripts/requirements.txt (scripts/test sets it).

mod common;
use common::bin;

use std::path::{Path, PathBuf};
use std::process::Output;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", text(o));
}

fn generate(cfg: &Path, out: &Path) {
    ok(&bin().arg("generate").arg(cfg).arg("--out").arg(out).args(["--quiet", "--threads", "2"]).output().unwrap());
}

/// The strip campaign (choices, curves, a split) on an extensible design: 40 rows in 5
/// shard files of 2 row groups each.
fn strip() -> String {
    common::STRIP_CAMPAIGN.replace("design = \"lhs\"", "design = \"sobol\"")
}

/// Voxel beams: a voxel map (int8 codes, shape [2, 16]) and shape arrays ([2, 5, 2]).
const VOXELS: &str = r#"
[campaign]
scene = "lce_voxel_beam"
samples = 4
seed = 11
design = "iid"
shard_rows = 2

[fixed.design]
nx = 16
ny = 2

[fixed.output]
fields = false
shape_points = 5
shape_temperatures = ["80 degC", "150 degC"]

[sample."design.voxels"]
dist = "categorical_grid"
probabilities = { x = 0.4, y = 0.3, p = 0.3 }

[outputs]
scalars = ["tip_x_end"]
arrays = ["shape"]
"#;

fn py(script: &str, args: &[&Path], envs: &[(&str, &Path)]) -> String {
    let mut c = common::python();
    c.arg("-c").arg(script).args(args);
    for (k, v) in envs {
        c.env(k, v);
    }
    let o = c.output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// `datasets.load_dataset(DIR)` with nothing else: the front matter names the shards and
/// features that are exactly what datasets itself derives from the Parquet schema; the
/// values are the Parquet values.
const LOAD_DATASET: &str = r#"
import sys, glob, datasets, pyarrow.parquet as pq, pyarrow as pa, yaml
d = sys.argv[1]
card = open(d + "/README.md").read()
assert card.startswith("---\n"), card[:80]
front = yaml.safe_load(card.split("---\n")[1])
assert front["configs"] == [{"config_name": "default", "data_files": "shards/*.parquet"}], front["configs"]
files = sorted(glob.glob(d + "/shards/*.parquet"))
schema = pq.read_schema(files[0])
ref = datasets.Features.from_arrow_schema(schema)
assert datasets.Features._from_yaml_list(front["dataset_info"]["features"]) == ref, (front["dataset_info"], ref)
ds = datasets.load_dataset(d)
assert list(ds.keys()) == ["train"], ds
t = ds["train"]
table = pa.concat_tables([pq.read_table(f) for f in files])
assert t.num_rows == table.num_rows, (t.num_rows, table.num_rows)
assert t.features == ref, t.features
for name in table.column_names:
    assert list(t[name]) == table.column(name).to_pylist(), name
print("rows", t.num_rows)
"#;

/// mlcroissant: the CLI validates croissant.json; the Dataset API reads every record, whose
/// values, list lengths, units and file checksums are compared with pyarrow's reading of
/// the shards and hashlib.
const CROISSANT: &str = r#"
import sys, glob, json, hashlib, subprocess, os, math
import numpy as np, pyarrow as pa, pyarrow.parquet as pq
import mlcroissant as mlc
d = sys.argv[1]
jf = d + "/croissant.json"
cli = os.path.join(os.path.dirname(sys.executable), "mlcroissant")
r = subprocess.run([cli, "validate", "--jsonld", jf], capture_output=True, text=True)
assert r.returncode == 0, r.stdout + r.stderr
assert "Done" in r.stdout + r.stderr, r.stdout + r.stderr
j = json.load(open(jf))
assert j["conformsTo"] == "http://mlcommons.org/croissant/1.0"
files = sorted(glob.glob(d + "/shards/*.parquet"))
objs = {o["contentUrl"]: o for o in j["distribution"] if o["@type"] == "cr:FileObject"}
assert sorted(objs) == [os.path.relpath(f, d) for f in files], objs.keys()
for f in files:
    assert objs[os.path.relpath(f, d)]["sha256"] == hashlib.sha256(open(f, "rb").read()).hexdigest(), f
schema = pq.read_schema(files[0])
fields = {f["name"]: f for f in j["recordSet"][0]["field"]}
assert list(fields) == schema.names, (list(fields), schema.names)
for f in schema:
    cf = fields[f.name]
    meta = f.metadata or {}
    if b"unit" in meta and meta[b"unit"]:
        assert cf["unitText"] == meta[b"unit"].decode(), (f.name, cf)
        assert "unit: " + meta[b"unit"].decode() in cf["description"], cf
    else:
        assert "unitText" not in cf, cf
    nested = pa.types.is_fixed_size_list(f.type) or pa.types.is_list(f.type)
    assert cf.get("repeated", False) == nested, cf
    if pa.types.is_fixed_size_list(f.type):
        assert f"fixed-size list of {f.type.list_size} " in cf["description"], cf
        if b"shape" in meta:
            assert "shape " + meta[b"shape"].decode() + " stored flat" in cf["description"], cf
ds = mlc.Dataset(jsonld=jf)
records = list(ds.records(record_set="rows"))
table = pa.concat_tables([pq.read_table(f) for f in files]).to_pylist()
assert len(records) == len(table), (len(records), len(table))
def key(name): return "rows/" + name
for rec, row in zip(sorted(records, key=lambda r: r[key("index")]), table):
    for name, want in row.items():
        got = rec[key(name)]
        if isinstance(want, list):
            got = list(got) if got is not None else None
            assert got is not None and len(got) == len(want), (name, got, want)
            for a, b in zip(got, want):
                assert a == b or (isinstance(b, float) and math.isclose(a, b, rel_tol=0, abs_tol=0)), (name, a, b)
        elif want is None:
            assert got is None, (name, got)
        elif isinstance(want, str):
            got = got.decode() if isinstance(got, bytes) else got
            assert got == want, (name, got, want)
        else:
            assert got == want, (name, got, want)
print("records", len(records))
"#;

#[test]
fn the_card_loads_with_load_dataset_and_croissant_validates_and_reads() {
    let d = common::scratch("publish", "readers");
    let hf_home = d.join("hf-home");
    std::fs::create_dir_all(&hf_home).unwrap();
    for (name, cfg) in [("strip", strip()), ("voxels", VOXELS.to_string())] {
        let ds = d.join(name);
        generate(&write(&d, &format!("{name}.toml"), &cfg), &ds);
        let rows =
            serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(ds.join("manifest.json")).unwrap())
                .unwrap()["samples"]
                .as_u64()
                .unwrap();
        let out = py(LOAD_DATASET, &[&ds], &[("HF_HOME", &hf_home), ("HF_DATASETS_OFFLINE", Path::new("1"))]);
        assert!(out.contains(&format!("rows {rows}")), "{name}: {out}");
        let out = py(CROISSANT, &[&ds], &[]);
        assert!(out.contains(&format!("records {rows}")), "{name}: {out}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// The complete manifest records croissant.json's checksum; `validate` finds it edited.
#[test]
fn validate_checks_croissant_json() {
    let d = common::scratch("publish", "validate");
    let ds = d.join("ds");
    generate(&write(&d, "c.toml", &strip().replace("samples = 40", "samples = 8")), &ds);
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ds.join("manifest.json")).unwrap()).unwrap();
    let sha = m["summaries_sha256"]["croissant"].as_str().unwrap().to_string();
    let bytes = std::fs::read(ds.join("croissant.json")).unwrap();
    use sha2::Digest;
    let got: String = sha2::Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect();
    assert_eq!(sha, got);
    ok(&bin().arg("validate").arg(&ds).output().unwrap());
    let text0 = String::from_utf8(bytes).unwrap();
    let edited = text0.replacen("unit: ", "units: ", 1);
    assert_ne!(edited, text0);
    std::fs::write(ds.join("croissant.json"), edited).unwrap();
    let o = bin().arg("validate").arg(&ds).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("croissant.json: SHA-256"), "{}", text(&o));
    std::fs::remove_file(ds.join("croissant.json")).unwrap();
    let o = bin().arg("validate").arg(&ds).output().unwrap();
    assert!(text(&o).contains("croissant.json: missing or unreadable"), "{}", text(&o));
    let _ = std::fs::remove_dir_all(&d);
}

/// `inspect --history` draws failure rate and throughput against the run date and
/// says what the picture shows; the plotted points are the history's own numbers.
#[test]
fn inspect_history_draws_failure_rate_and_throughput() {
    let d = common::scratch("publish", "history");
    let ds = d.join("ds");
    let cfg = write(&d, "c.toml", &strip().replace("samples = 40", "samples = 8"));
    generate(&cfg, &ds);
    ok(&bin().arg("generate").arg(&cfg).arg("--out").arg(&ds).args(["--quiet", "--extend-to", "12"]).output().unwrap());
    let pics = d.join("pictures");
    let o = bin().args(["inspect", "--history"]).arg(&ds).arg("--out").arg(&pics).output().unwrap();
    ok(&o);
    let t = text(&o);
    assert!(t.contains("history.png: Run history from history.jsonl"), "{t}");
    // inspect only reads the dataset: the picture goes to --out.
    assert!(!ds.join("history.png").exists());
    let png = std::fs::read(pics.join("history.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    // IHDR: width and height, big-endian: 900 wide, two panels of 320 plus the title.
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    assert_eq!((be(&png[16..20]), be(&png[20..24])), (900, 690));
    let (entries, _) = morphgen::dataset::history::read(&ds).unwrap();
    let pts = morphgen::dataset::history::series(&entries).unwrap();
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(ds.join("history.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(pts.len(), 2);
    for (p, l) in pts.iter().zip(&lines) {
        let failed: u64 = l["failures_by_class"].as_object().unwrap().values().map(|v| v.as_u64().unwrap()).sum();
        assert_eq!(p.1, 100.0 * failed as f64 / l["rows_added"].as_f64().unwrap());
        assert_eq!(p.2, l["rows_per_s"].as_f64().unwrap());
    }
    assert_eq!(pts[0].0, 0.0);
    assert!(pts[1].0 >= 0.0 && pts[1].0 < 1.0, "{pts:?}");
    // Replacing the dataset removes its old history.
    ok(&bin().arg("generate").arg(&cfg).arg("--out").arg(&ds).args(["--quiet", "--force"]).output().unwrap());
    assert_eq!(std::fs::read_to_string(ds.join("history.jsonl")).unwrap().lines().count(), 1);
    let _ = std::fs::remove_dir_all(&d);
}

/// `pip install ./python` into a throwaway folder (no build isolation, no index: the pinned
/// flit_core builds it), then, outside the source tree, the installed package streams a
/// dataset by row group: every row once over any worker split, shape metadata reshaping,
/// equal to `load_numpy`; StreamingDataset's pairs and the JAX batches. PyTorch cannot be
/// installed here: its `IterableDataset` path is checked against a stand-in `torch` module
/// that has the three names the package uses (IterableDataset, get_worker_info, from_numpy).
#[test]
fn the_python_package_installs_and_streams() {
    let d = common::scratch("publish", "package");
    let site = d.join("site");
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("python");
    let o = common::python()
        .args(["-m", "pip", "install", "--quiet", "--no-build-isolation", "--no-deps", "--no-index", "--target"])
        .arg(&site)
        .arg(&src)
        .output()
        .unwrap();
    ok(&o);
    assert!(site.join("morphgen_data/__init__.py").is_file());
    let strip_ds = d.join("strip");
    generate(&write(&d, "strip.toml", &strip()), &strip_ds);
    let vox = d.join("voxels");
    generate(&write(&d, "voxels.toml", VOXELS), &vox);
    let fake = d.join("fake-torch");
    std::fs::create_dir_all(fake.join("torch/utils")).unwrap();
    write(&fake, "torch/__init__.py", "import torch.utils.data\ndef from_numpy(a):\n    return ('tensor', a)\n");
    write(&fake, "torch/utils/__init__.py", "");
    write(
        &fake,
        "torch/utils/data.py",
        "class IterableDataset:\n    pass\nclass _Info:\n    def __init__(self, i, n):\n        self.id, self.num_workers = i, n\nWORKER = None\ndef get_worker_info():\n    return WORKER\n",
    );
    let script = r#"
import sys, os, subprocess, numpy as np
site, strip, vox, fake = sys.argv[1:5]
sys.path.insert(0, site)
import morphgen_data as md
assert os.path.realpath(md.__file__).startswith(os.path.realpath(site)), md.__file__
# Row groups: 5 shard files of 2 row groups each.
assert len(md.row_groups(strip)) == 10, md.row_groups(strip)
cols = ["material.t_ni", "material.director", "curve.strip.T", "out.lambda_par_end"]
full = md.load_numpy(strip, cols, status=None)
def joined(batches):
    out = {}
    for b in batches:
        for k, v in b.items():
            out.setdefault(k, []).append(v)
    return {k: np.concatenate(v) for k, v in out.items()}
for n in (1, 2, 3, 4):
    parts = [joined(md.iter_batches(strip, cols, batch_size=3, status=None, worker=w, num_workers=n)) for w in range(n)]
    idx = np.concatenate([p["index"] for p in parts if p])
    assert sorted(idx.tolist()) == list(range(40)) and len(set(idx.tolist())) == 40, (n, idx)
s = joined(md.iter_batches(strip, cols, batch_size=3, status=None))
for k in cols + ["index"]:
    assert s[k].shape == full[k].shape and (s[k] == full[k]).all(), k
assert s["curve.strip.T"].shape == (40, 12)
shuffled = joined(md.iter_batches(strip, cols, batch_size=5, status=None, seed=3))
assert sorted(shuffled["index"].tolist()) == list(range(40)) and shuffled["index"].tolist() != list(range(40))
# Filters as load_numpy's.
val = joined(md.iter_batches(strip, cols, split="val"))
ref = md.load_numpy(strip, cols, split="val")
assert (val["index"] == ref["index"]).all() and len(ref["index"]) > 0
# Shape metadata: voxel codes (rows, 2, 16) int8, shapes (rows, 2, 5, 2).
v = joined(md.iter_batches(vox, ["design.voxels", "array.shape"], batch_size=1, status=None))
vr = md.load_numpy(vox, ["design.voxels", "array.shape"], status=None)
assert v["design.voxels"].shape == (4, 2, 16) and v["design.voxels"].dtype == np.int8, v["design.voxels"].shape
assert v["array.shape"].shape == (4, 2, 5, 2)
assert (v["design.voxels"] == vr["design.voxels"]).all()
assert np.array_equal(v["array.shape"], vr["array.shape"], equal_nan=True)
# StreamingDataset without torch: numpy pairs, inputs and outputs concatenated.
assert md.StreamingDataset.__mro__[1] is object
sd = md.StreamingDataset(strip, ["material.t_ni", "curve.strip.T"], ["out.lambda_par_end"], batch_size=4)
pairs = list(sd)
okrows = md.load_numpy(strip, ["material.t_ni", "curve.strip.T", "out.lambda_par_end"])
x = np.concatenate([okrows["material.t_ni"][:, None], okrows["curve.strip.T"]], axis=1).astype(np.float32)
assert len(pairs) == len(x) and all((p[0] == x[i]).all() for i, p in enumerate(pairs))
assert all(p[1][0] == np.float32(okrows["out.lambda_par_end"][i]) for i, p in enumerate(pairs))
# The JAX batch iterator of the package.
xs = [b[0].shape for b in md.jax_batches(strip, ["material.t_ni"], ["out.lambda_par_end"], batch_size=16)]
assert sum(s[0] for s in xs) == len(x) and xs[0] == (16, 1), xs
# With a torch module importable: a torch IterableDataset, each worker its own row groups.
code = '''
import sys
sys.path[:0] = [sys.argv[1], sys.argv[2]]
import numpy as np, torch, torch.utils.data as tud, morphgen_data as md
assert issubclass(md.StreamingDataset, tud.IterableDataset)
sd = md.StreamingDataset(sys.argv[3], ["material.t_ni"], ["out.lambda_par_end"], status=None, batch_size=3)
seen = []
for w in range(3):
    tud.WORKER = tud._Info(w, 3)
    items = list(sd)
    assert all(x[0] == "tensor" and y[0] == "tensor" for x, y in items)
    seen.append([float(x[1][0]) for x, _ in items])
tud.WORKER = None
whole = [float(x[1][0]) for x, _ in sd]
assert sorted(sum(seen, [])) == sorted(whole) and len(whole) == 40 and all(seen), seen
print("torch path ok")
'''
r = subprocess.run([sys.executable, "-c", code, fake, site, strip], capture_output=True, text=True)
assert r.returncode == 0, r.stdout + r.stderr
print(r.stdout.strip())
print("streamed")
"#;
    let o =
        common::python().arg("-c").arg(script).args([&site, &strip_ds, &vox, &fake]).current_dir(&d).output().unwrap();
    ok(&o);
    assert!(text(&o).contains("torch path ok") && text(&o).contains("streamed"), "{}", text(&o));
    let _ = std::fs::remove_dir_all(&d);
}
