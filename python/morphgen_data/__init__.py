"""Load a morphgen dataset (a folder of Parquet shards) into numpy, PyTorch or JAX.

    from morphgen_data import load_numpy, StreamingDataset, iter_batches, jax_batches
    arrays = load_numpy("datasets/quickstart", columns=["material.t_ni", "curve.rotation.rotation_deg"])
    arrays["curve.rotation.rotation_deg"].shape   # (rows, points)
    # voxel beams: load_numpy(d, ["design.voxels", "array.shape"]) gives
    # (rows, n_y, n_x) codes (letters: alphabet(d, "design.voxels")) and (rows, K, N, 2)

Only pyarrow and numpy are needed for `load_numpy` and `iter_batches`; torch and jax are
imported only by the helpers that use them. `load_*` return rows sorted by `index`; by
default only rows with status "ok"; with status=None failed rows are included, their
outputs NaN. `iter_batches` and `StreamingDataset` read one row group at a time, so a
dataset larger than memory streams; they keep the shards' order (index order) unless a
seed shuffles the row groups.
"""

from __future__ import annotations

import glob
import json
import os
from typing import Dict, Iterator, List, Optional, Sequence, Tuple

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.dataset as ds
import pyarrow.parquet as pq

__all__ = [
    "load_table",
    "column_to_numpy",
    "load_numpy",
    "alphabet",
    "units",
    "stats",
    "columns",
    "row_groups",
    "iter_batches",
    "StreamingDataset",
    "TorchDataset",
    "jax_batches",
]


def _shards(path: str) -> str:
    shards = os.path.join(path, "shards")
    return shards if os.path.isdir(shards) else path


def _filter(status: Optional[str], split: Optional[str]):
    filt = None
    if status is not None:
        filt = pc.field("status") == status
    if split is not None:
        f = pc.field("split") == split
        filt = f if filt is None else (filt & f)
    return filt


def load_table(path: str, columns: Optional[Sequence[str]] = None, status: Optional[str] = "ok",
               split: Optional[str] = None) -> pa.Table:
    """The dataset as one pyarrow Table, filtered and sorted by index."""
    dataset = ds.dataset(_shards(path), format="parquet")
    cols = None if columns is None else sorted(set(columns) | {"index"})
    table = dataset.to_table(columns=cols, filter=_filter(status, split))
    return table.sort_by("index")


def column_to_numpy(col, field: Optional[pa.Field] = None) -> np.ndarray:
    """Scalars -> (rows,); fixed_size_list[n] -> (rows, n), or (rows, *shape) when the
    field metadata gives a `shape` (voxel maps (rows, n_y, n_x), shapes (rows, K, N, 2));
    strings -> object. Null list slots (failed rows, maps left empty) become NaN rows
    (float) or -1 (codes). `col` is a ChunkedArray or an Array."""
    if isinstance(col, pa.ChunkedArray):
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
    """Unit of every column that has one (SI; °C for temperatures), from the field metadata."""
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


def columns(path: str) -> List[str]:
    return ds.dataset(_shards(path), format="parquet").schema.names


def _matrix(arrays: Dict[str, np.ndarray], names: Sequence[str]) -> np.ndarray:
    parts = [arrays[n].reshape(len(arrays[n]), -1).astype(np.float64) for n in names]
    if parts:
        return np.concatenate(parts, axis=1)
    n = len(next(iter(arrays.values()))) if arrays else 0
    return np.zeros((n, 0))


# ---------------------------------------------------------------- streaming


def row_groups(path: str, seed: Optional[int] = None) -> List[Tuple[str, int]]:
    """Every (shard file, row group) of the dataset: in file order (the rows' index order),
    or permuted by `seed`. The unit of streaming and of the split across workers."""
    files = sorted(glob.glob(os.path.join(_shards(path), "*.parquet")))
    units = [(f, g) for f in files for g in range(pq.ParquetFile(f).num_row_groups)]
    if seed is not None:
        order = np.random.default_rng(seed).permutation(len(units))
        units = [units[i] for i in order]
    return units


def iter_batches(path: str, columns: Optional[Sequence[str]] = None, batch_size: int = 1024,
                 status: Optional[str] = "ok", split: Optional[str] = None, seed: Optional[int] = None,
                 worker: int = 0, num_workers: int = 1) -> Iterator[Dict[str, np.ndarray]]:
    """Dicts of numpy arrays (as `load_numpy`, `index` always included), at most
    `batch_size` rows each, read one row group at a time: memory holds one row group, not
    the dataset. Worker `worker` of `num_workers` reads row groups worker, worker +
    num_workers, …, so the workers together read every row exactly once."""
    if not 0 <= worker < num_workers:
        raise ValueError(f"worker {worker} is not in 0..{num_workers - 1}")
    if batch_size < 1:
        raise ValueError(f"batch_size {batch_size} is below 1")
    names = None if columns is None else list(dict.fromkeys(["index"] + list(columns)))
    # status and split are read for filtering even when not asked for.
    read = None if names is None else list(dict.fromkeys(names + [c for c, v in (("status", status), ("split", split)) if v is not None]))
    units = row_groups(path, seed)[worker::num_workers]
    files: Dict[str, pq.ParquetFile] = {}
    for f, g in units:
        pf = files.get(f)
        if pf is None:
            files.clear()  # one file open at a time
            pf = files[f] = pq.ParquetFile(f)
        schema = pf.schema_arrow
        for rb in pf.iter_batches(batch_size=batch_size, row_groups=[g], columns=read):
            if status is not None:
                rb = rb.filter(pc.equal(rb.column("status"), status))
            if split is not None:
                rb = rb.filter(pc.equal(rb.column("split"), split))
            if rb.num_rows == 0:
                continue
            keep = rb.schema.names if names is None else names
            yield {n: column_to_numpy(rb.column(n), schema.field(n)) for n in keep}


try:  # PyTorch is optional: with it StreamingDataset is a torch IterableDataset.
    import torch as _torch
    import torch.utils.data as _torch_data

    _IterableBase = _torch_data.IterableDataset
except ImportError:  # pragma: no cover - depends on the environment
    _torch = None
    _torch_data = None
    _IterableBase = object


class StreamingDataset(_IterableBase):
    """(inputs, outputs) per row, streamed over row groups (see `iter_batches`): inputs and
    outputs are the named columns concatenated (curves and grids flattened), float32.

    With torch importable this is a `torch.utils.data.IterableDataset` yielding tensors, and
    each DataLoader worker (torch.utils.data.get_worker_info) reads its own share of the
    row groups; without torch it is a plain iterable of numpy pairs. `epoch` (set_epoch)
    reshuffles the row groups when a seed is given."""

    def __init__(self, path: str, inputs: Sequence[str], outputs: Sequence[str], split: Optional[str] = None,
                 status: Optional[str] = "ok", batch_size: int = 1024, seed: Optional[int] = None):
        super().__init__()
        self.path, self.inputs, self.outputs = path, list(inputs), list(outputs)
        self.split, self.status, self.batch_size, self.seed = split, status, batch_size, seed
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def _worker(self) -> Tuple[int, int]:
        info = _torch_data.get_worker_info() if _torch_data is not None else None
        return (0, 1) if info is None else (info.id, info.num_workers)

    def rows(self, worker: int = 0, num_workers: int = 1) -> Iterator[Tuple[np.ndarray, np.ndarray]]:
        """The (x, y) numpy pairs worker `worker` of `num_workers` yields."""
        seed = None if self.seed is None else self.seed + self.epoch
        for b in iter_batches(self.path, self.inputs + self.outputs, self.batch_size, self.status, self.split,
                              seed, worker, num_workers):
            x = _matrix(b, self.inputs).astype(np.float32)
            y = _matrix(b, self.outputs).astype(np.float32)
            for i in range(len(x)):
                yield x[i], y[i]

    def __iter__(self):
        worker, n = self._worker()
        for x, y in self.rows(worker, n):
            yield (_torch.from_numpy(x), _torch.from_numpy(y)) if _torch is not None else (x, y)


class TorchDataset:
    """A map-style PyTorch dataset held in memory: item i is (inputs, outputs) as float32
    tensors, inputs and outputs being the concatenation of the named columns (curves
    flattened). For datasets larger than memory: StreamingDataset."""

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
