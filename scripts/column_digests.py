#!/usr/bin/env python3
"""SHA-256 of every column of a morphgen dataset but wall_time_s (the one column that is not
reproducible), over all shards in index order: two datasets with equal digests hold
bit-identical rows. Used to prove that a refactoring changed no result:

    python3 scripts/column_digests.py DATASET_DIR [DATASET_DIR ...] > digests.json
"""

from __future__ import annotations

import hashlib
import json
import sys

import pyarrow as pa
import pyarrow.dataset as ds


def digests(path: str) -> dict:
    table = ds.dataset(f"{path}/shards", format="parquet").to_table()
    table = table.sort_by("index")
    out = {}
    for name in table.column_names:
        if name == "wall_time_s":
            continue
        col = table.column(name).combine_chunks()
        sink = pa.BufferOutputStream()
        batch = pa.record_batch([col], names=[name])
        with pa.ipc.new_stream(sink, batch.schema) as w:
            w.write_batch(batch)
        out[name] = hashlib.sha256(sink.getvalue().to_pybytes()).hexdigest()
    return {"rows": table.num_rows, "columns": out}


if __name__ == "__main__":
    print(json.dumps({p: digests(p) for p in sys.argv[1:]}, indent=1, sort_keys=True))
