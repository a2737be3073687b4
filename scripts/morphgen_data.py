"""Load a morphgen dataset (a folder of Parquet shards) into numpy, PyTorch or JAX.

    from morphgen_data import load_numpy, TorchDataset, jax_batches
    arrays = load_numpy("datasets/quickstart", columns=["material.t_ni", "curve.rotation.rotation_deg"])
    arrays["curve.rotation.rotation_deg"].shape   # (rows, points)
    # voxel beams: load_numpy(d, ["design.voxels", "array.shape"]) gives
    # (rows, n_y, n_x) codes (letters: alphabet(d, "design.voxels")) and (rows, K, N, 2)

Only pyarrow and numpy are needed for `load_numpy`; torch and jax are imported only by
the helpers that use them. Rows are returned sorted by `index`; by default only rows with
status "ok"; with status=None failed rows are included, their outputs NaN.
"""

from __future__ import annotations

import json
import os
from typing import Dict, Iterator, List, Optional, Sequence

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.dataset as ds


def _shards(path: str) -> str:
    shards = os.path.join(path, "shards")
    return shards if os.path.isdir(shards) else path


def load_table(path: str, columns: Optional[Sequence[str]] = None, status: Optional[str] = "ok",
               split: Optional[str] = None) -> pa.Table:
    """The dataset as one pyarrow Table, filtered and sorted by index."""
    dataset = ds.dataset(_shards(path), format="parquet")
    filt = None
    if status is not None:
        filt = pc.field("status") == status
    if split is not None:
        f = pc.field("split") == split
        filt = f if filt is None else (filt & f)
    cols = None if columns is None else sorted(set(columns) | {"index"})
    table = dataset.to_table(columns=cols, filter=filt)
    return table.sort_by("index")


def column_to_numpy(col: pa.ChunkedArray, field: Optional[pa.Field] = None) -> np.ndarray:
    """Scalars -> (rows,); fixed_size_list[n] -> (rows, n), or (rows, *shape) when the
    field metadata gives a `shape` (voxel maps (rows, n_y, n_x), shapes (rows, K, N, 2));
    strings -> object. Null list slots (failed rows, maps left empty) become NaN rows
    (float) or -1 (codes)."""
    col = col.combine_chunks()
    if pa.types.is_fixed_size_list(col.type):
        # A null slot (a failed row) still owns n child values, which flatten() would
        # skip: take the children slot by slot and mark null slots NaN.
        n = col.type.list_size
        values = col.values.slice(col.offset * n, len(col) * n)
        floating = pa.types.is_floating(col.type.value_type)
        # Codes stay int8 with -1 where the map is null; everything else is float64.
        flat = values.to_numpy(zero_copy_only=False).astype(np.float64 if floating else np.int8, copy=True)
        out = flat.reshape(len(col), n)
        if col.null_count:
            out[col.is_null().to_numpy(zero_copy_only=False)] = np.nan if floating else -1
        meta = (field.metadata or {}) if field is not None else {}
        if b"shape" in meta:
            out = out.reshape((len(col),) + tuple(json.loads(meta[b"shape"].decode())))
        return out
    if pa.types.is_list(col.type):
        return np.array(col.to_pylist(), dtype=object)
    return col.to_numpy(zero_copy_only=False)


def load_numpy(path: str, columns: Optional[Sequence[str]] = None, status: Optional[str] = "ok",
               split: Optional[str] = None) -> Dict[str, np.ndarray]:
    table = load_table(path, columns, status, split)
    names = table.column_names if columns is None else list(columns) + ["index"]
    return {name: column_to_numpy(table.column(name), table.schema.field(name)) for name in dict.fromkeys(names)}


def alphabet(path: str, column: str) -> str:
    """The letters of a voxel-map column: code k stands for alphabet[k]."""
    schema = ds.dataset(_shards(path), format="parquet").schema
    return schema.field(column).metadata[b"alphabet"].decode()


def units(path: str) -> Dict[str, str]:
    """Unit (SI; °C for temperatures) of every input column, from the field metadata."""
    schema = ds.dataset(_shards(path), format="parquet").schema
    out = {}
    for f in schema:
        if f.metadata and b"unit" in f.metadata:
            out[f.name] = f.metadata[b"unit"].decode()
    return out


def stats(path: str) -> dict:
    """Normalisation statistics written by morphgen (count, mean, std, min, max)."""
    with open(os.path.join(path, "stats.json")) as fh:
        return json.load(fh)["columns"]


def _matrix(arrays: Dict[str, np.ndarray], names: Sequence[str]) -> np.ndarray:
    parts = [arrays[n].reshape(len(arrays[n]), -1).astype(np.float64) for n in names]
    return np.concatenate(parts, axis=1) if parts else np.zeros((0, 0))


class TorchDataset:
    """A map-style PyTorch dataset: item i is (inputs, outputs) as float32 tensors, inputs
    and outputs being the concatenation of the named columns (curves flattened)."""

    def __init__(self, path: str, inputs: Sequence[str], outputs: Sequence[str], split: Optional[str] = None):
        import torch  # noqa: F401  (imported here so numpy/JAX users need no torch)

        arrays = load_numpy(path, list(inputs) + list(outputs), split=split)
        self.x = _matrix(arrays, inputs).astype(np.float32)
        self.y = _matrix(arrays, outputs).astype(np.float32)

    def __len__(self) -> int:
        return len(self.x)

    def __getitem__(self, i: int):
        import torch

        return torch.from_numpy(self.x[i]), torch.from_numpy(self.y[i])


def jax_batches(path: str, inputs: Sequence[str], outputs: Sequence[str], batch_size: int, seed: int = 0,
                split: Optional[str] = None, epochs: int = 1) -> Iterator[tuple]:
    """Shuffled (x, y) batches as jax arrays; the last partial batch is kept."""
    import jax.numpy as jnp

    arrays = load_numpy(path, list(inputs) + list(outputs), split=split)
    x, y = _matrix(arrays, inputs), _matrix(arrays, outputs)
    rng = np.random.default_rng(seed)
    for _ in range(epochs):
        order = rng.permutation(len(x))
        for s in range(0, len(x), batch_size):
            idx = order[s:s + batch_size]
            yield jnp.asarray(x[idx]), jnp.asarray(y[idx])


def columns(path: str) -> List[str]:
    return ds.dataset(_shards(path), format="parquet").schema.names
