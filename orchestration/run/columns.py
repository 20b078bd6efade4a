"""The one reader of results columns (named as in docs/interface.md: ``time``, ``plant.p[0]``,
``controller.<task>.error[0]`` ...), from a results.csv or a results.parquet, for the figures
(uvms.orchestration.figures.runs), compare (uvms.orchestration.studies.compare) and the summary
metrics (uvms.orchestration.run.metrics): the same block of columns is the same columns for each.

Two ways to read a CSV: ``read_csv_rows`` takes every row before a damaged end (a crash cuts the last
rows short), ``csv_batches`` streams only the columns asked for (the metrics of a long run).
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Iterator

import numpy as np

from uvms.common.errors import UvmsError


def block_indices(names: list[str], prefix: str) -> list[int]:
    """The positions in ``names`` of the block ``prefix`` (``plant.theta`` or ``plant.theta[``: the
    columns ``plant.theta[0]``, ``plant.theta[1]`` ...), in file order."""
    start = prefix if prefix.endswith("[") else prefix + "["
    return [k for k, c in enumerate(names) if c.startswith(start)]


class Columns:
    """Results as named columns: ``names`` ("time" first) and ``rows`` (rows x columns, float)."""

    def __init__(self, names: list[str], rows: np.ndarray):
        self.names, self.rows = list(names), rows
        self.index = {c: k for k, c in enumerate(self.names)}

    @property
    def time(self) -> np.ndarray:
        return self.rows[:, self.index["time"]]

    def has(self, name: str) -> bool:
        return name in self.index

    def column(self, name: str) -> np.ndarray:
        return self.rows[:, self.index[name]]

    def block(self, prefix: str) -> np.ndarray:
        """The block ``prefix`` (see ``block_indices``) as rows x its columns (no column: rows x 0)."""
        cols = block_indices(self.names, prefix)
        return self.rows[:, cols] if cols else np.zeros((len(self.rows), 0))


def read_parquet(path: Path) -> Columns:
    """A results.parquet (a sweep point's, uvms.orchestration.studies.sweep) as columns."""
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except (OSError, ValueError) as exc:
        raise UvmsError(f"{path}: cannot be read ({' '.join(str(exc).split())[:200]})") from None
    rows = np.column_stack([table.column(c).to_numpy() for c in table.column_names]) if table.num_columns \
        else np.zeros((table.num_rows, 0))
    return Columns(table.column_names, rows.astype(float, copy=False))


def csv_header(path: Path) -> list[str]:
    """The column names of a results.csv."""
    try:
        with open(path, encoding="utf-8") as f:
            return next(csv.reader([f.readline().rstrip("\r\n")]), [])
    except (OSError, UnicodeDecodeError) as exc:
        raise UvmsError(f"{path}: cannot be read ({exc})") from None


def csv_batches(path: Path, names: list[str]) -> Iterator[np.ndarray]:
    """The columns ``names`` of a results.csv, streamed in batches of rows (rows x len(names)):
    only those columns are parsed, so memory is a batch's whatever the run's length."""
    import pyarrow as pa
    import pyarrow.csv as pa_csv

    reader = pa_csv.open_csv(path, convert_options=pa_csv.ConvertOptions(
        include_columns=names, column_types={n: pa.float64() for n in names}))
    for batch in reader:
        yield np.column_stack([batch.column(i).to_numpy(zero_copy_only=False) for i in range(len(names))])


class _Bounded:
    """A binary file read from where it is up to ``size`` more bytes (the rows before a damaged end)."""

    def __init__(self, f, size: int):
        self.f, self.left, self.closed = f, size, False

    def read(self, n: int = -1) -> bytes:
        n = self.left if n is None or n < 0 else min(n, self.left)
        data = self.f.read(n)
        self.left -= len(data)
        return data

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return False


CHUNK = 1 << 20  # bytes read at a time from the end of a results file, looking for its last whole row


def read_csv_rows(path: Path) -> tuple[list[str], np.ndarray, int]:
    """The header and the rows of a results.csv whose last rows may be cut short or damaged (a crash):
    those are skipped (their count returned). Streamed: Arrow's CSV reader parses the file in blocks,
    memory-mapped, into one preallocated array, so a long run takes its rows' size in memory and no
    text copy of the file."""
    import pyarrow as pa
    import pyarrow.csv as pa_csv

    try:
        with open(path, "rb") as f:
            header = f.readline()
            size = f.seek(0, 2)
            if not header:
                raise UvmsError(f"{path}: empty (the run wrote no header)")
            names = next(csv.reader([header.decode("utf-8")]))
            start, end, skipped = len(header), size, 0
            while end > start:  # the last whole row with every column ends the part read
                low = max(start, end - CHUNK)
                f.seek(low)
                tail = f.read(end - low)
                if not tail.endswith(b"\n"):  # the last row cut short (no newline): dropped
                    cut = tail.rfind(b"\n")
                    if cut < 0 and low > start:
                        raise UvmsError(f"{path}: a row longer than {CHUNK} bytes")
                    end, skipped = low + cut + 1, skipped + 1
                    continue
                before = tail.rfind(b"\n", 0, len(tail) - 1)
                if before < 0 and low > start:
                    raise UvmsError(f"{path}: a row longer than {CHUNK} bytes")
                if tail[before + 1:-1].count(b",") == len(names) - 1:
                    break
                end, skipped = low + before + 1, skipped + 1  # a damaged row: dropped
            rows_count = 0
            f.seek(start)
            while f.tell() < end:
                rows_count += f.read(min(CHUNK, end - f.tell())).count(b"\n")
    except (OSError, UnicodeDecodeError) as exc:
        raise UvmsError(f"{path}: cannot be read ({exc})") from None
    rows = np.zeros((rows_count, len(names)))
    if rows_count:
        try:
            with open(path, "rb") as f:
                f.seek(start)
                reader = pa_csv.open_csv(_Bounded(f, end - start), read_options=pa_csv.ReadOptions(
                    column_names=[f"c{j}" for j in range(len(names))], block_size=4 << 20),
                    convert_options=pa_csv.ConvertOptions(column_types={f"c{j}": pa.float64()
                                                                        for j in range(len(names))}),
                    memory_pool=pa.system_memory_pool())  # given back to the system as it goes
                done = 0
                for batch in reader:
                    for j, column in enumerate(batch.columns):
                        rows[done:done + batch.num_rows, j] = column.to_numpy(zero_copy_only=False)
                    done += batch.num_rows
        except (pa.ArrowInvalid, ValueError) as exc:
            raise UvmsError(f"{path}: unreadable rows ({' '.join(str(exc).split())[:200]})") from None
        except OSError as exc:
            raise UvmsError(f"{path}: cannot be read ({exc})") from None
    return names, rows, skipped
