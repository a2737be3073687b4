"""Reads a morphgen dataset with pyarrow, polars, HF datasets and JAX and checks shapes,
dtypes and values against a JSON of expectations written by the Rust test
(tests/dataset.rs). Exit code 0 only if every check passes.

    python3 scripts/check_consumers.py DATASET EXPECTED.json
"""

import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import morphgen_data as md  # noqa: E402


def main() -> int:
    path, expected_path = sys.argv[1], sys.argv[2]
    with open(expected_path) as fh:
        exp = json.load(fh)
    rows, curve, scalar, param = exp["rows_ok"], exp["curve"], exp["scalar"], exp["param"]
    points = exp["points"]
    checks = 0

    # pyarrow + numpy loader
    arrays = md.load_numpy(path, [param, scalar, curve])
    assert arrays[curve].shape == (rows, points), arrays[curve].shape
    assert arrays[curve].dtype == np.float64
    assert arrays[scalar].shape == (rows,) and arrays[scalar].dtype == np.float64
    for k, want in exp["values"].items():
        i = int(np.nonzero(arrays["index"] == int(k))[0][0])
        assert arrays[scalar][i] == want["scalar"], (k, arrays[scalar][i], want["scalar"])
        assert np.array_equal(arrays[curve][i], np.array(want["curve"])), k
        assert arrays[param][i] == want["param"], k
    assert md.units(path)[param] == exp["unit"], md.units(path)[param]
    checks += 1

    # polars (lazy scan with a predicate)
    import polars as pl

    df = pl.scan_parquet(os.path.join(path, "shards", "*.parquet")).filter(pl.col("status") == "ok").collect()
    assert df.height == rows, df.height
    assert df.schema[curve] == pl.Array(pl.Float64, points), df.schema[curve]
    k0 = next(iter(exp["values"]))
    r = df.filter(pl.col("index") == int(k0))
    assert r[scalar][0] == exp["values"][k0]["scalar"]
    assert r[curve].to_list()[0] == exp["values"][k0]["curve"]
    checks += 1

    # Hugging Face datasets
    import datasets

    hf = datasets.load_dataset("parquet", data_files=sorted(
        os.path.join(path, "shards", f) for f in os.listdir(os.path.join(path, "shards"))), split="train")
    assert hf.num_rows == exp["rows_total"], hf.num_rows
    hf_ok = hf.filter(lambda s: s == "ok", input_columns="status")
    # Arrow format keeps float64 exactly (the numpy formatter may downcast).
    hf_tab = hf_ok.with_format("arrow")[:]
    hf_curve = md.column_to_numpy(hf_tab.column(curve))
    assert hf_curve.shape == (rows, points) and hf_curve.dtype == np.float64, (hf_curve.shape, hf_curve.dtype)
    feat = hf.features[curve]
    assert getattr(feat, "length", None) == points, feat
    order = np.argsort(md.column_to_numpy(hf_tab.column("index")))
    assert np.array_equal(md.column_to_numpy(hf_tab.column(scalar))[order], arrays[scalar])
    assert np.array_equal(hf_curve[order], arrays[curve])
    checks += 1

    # JAX batches
    import jax.numpy as jnp

    seen = 0
    for x, y in md.jax_batches(path, [param], [scalar, curve], batch_size=7, seed=1):
        assert x.shape[1] == 1 and y.shape[1] == 1 + points
        assert isinstance(x, jnp.ndarray)
        seen += x.shape[0]
    assert seen == rows, seen
    checks += 1

    print(f"consumers: {checks} passed, 0 failed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
