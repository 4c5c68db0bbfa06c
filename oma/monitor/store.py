"""Per-record results as Parquet parts (written as they arrive), read back for --resume."""

from __future__ import annotations

import os
import uuid
from pathlib import Path

__all__ = ["PartWriter", "read_parts", "done_paths", "clear_parts", "PARTS"]

PARTS = "parts"  # sub-folder of the output folder
_PREFIX = "identified-"


def _schema():
    import pyarrow as pa

    lf = pa.list_(pa.float64())
    return pa.schema([("path", pa.string()), ("record", pa.string()),
                      ("start", pa.timestamp("us")), ("start_source", pa.string()),
                      ("channels", pa.list_(pa.string())), ("fs", pa.float64()),
                      ("duration_s", pa.float64()), ("error", pa.string()),
                      ("notes", pa.string()), ("seconds", pa.float64()), ("worker", pa.int64()),
                      ("worker_rss_mb", pa.float64()), ("cpu_seconds", pa.float64()),
                      ("frequency_hz", lf), ("damping_ratio", lf), ("frequency_std", lf),
                      ("damping_std", lf), ("quality", pa.list_(pa.string())),
                      ("shape_re", lf), ("shape_im", lf)])


class PartWriter:
    """Collects worker results and writes them as Parquet parts of ``batch`` rows.

    Each part is written to a temporary name and renamed, so a crash leaves
    only whole parts behind; at most one batch is lost.
    """

    def __init__(self, folder, batch: int = 16):
        self.folder = Path(folder) / PARTS
        self.folder.mkdir(parents=True, exist_ok=True)
        self.batch = int(batch)
        self.rows: list[dict] = []
        self.run = uuid.uuid4().hex[:8]
        self.count = 0
        # imported here, before the records arrive: the first write would otherwise
        # import pyarrow's parquet and pandas (about a second) while results wait
        import pandas  # noqa: F401  (pyarrow converts the time stamps through it)
        import pyarrow.parquet  # noqa: F401

        self.schema = _schema()

    def add(self, row: dict) -> None:
        self.rows.append(row)
        if len(self.rows) >= self.batch:
            self.flush()

    def flush(self) -> None:
        if not self.rows:
            return
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_pylist(self.rows, schema=self.schema)
        name = f"{_PREFIX}{self.run}-{self.count:05d}.parquet"
        tmp = self.folder / (name + ".tmp")
        pq.write_table(table, tmp)
        os.replace(tmp, self.folder / name)
        self.count += 1
        self.rows = []


def _part_files(folder):
    d = Path(folder) / PARTS
    return sorted(d.glob(f"{_PREFIX}*.parquet")) if d.is_dir() else []


def read_parts(folder, columns=None):
    """All rows of the parts in ``folder`` as a pandas DataFrame (empty if none)."""
    import pandas as pd
    import pyarrow.parquet as pq

    files = _part_files(folder)
    if not files:
        return pd.DataFrame(columns=columns or _schema().names)
    import pyarrow as pa

    return pa.concat_tables([pq.read_table(f, columns=columns) for f in files]).to_pandas()


def done_paths(folder) -> set[str]:
    """Paths of the records already identified in ``folder``."""
    df = read_parts(folder, columns=["path"])
    return set(df["path"].astype(str))


def clear_parts(folder) -> int:
    """Delete the parts of an earlier run (only files this module wrote)."""
    n = 0
    for f in _part_files(folder):
        f.unlink()
        n += 1
    d = Path(folder) / PARTS
    if d.is_dir():
        for f in d.glob(f"{_PREFIX}*.parquet.tmp"):
            f.unlink()
    return n
