"""The one reader of results columns (uvms.orchestration.run.columns, issue #21): a block is the same
columns whichever file holds the results and whoever reads them (figures, compare, metrics)."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from uvms.orchestration.run.columns import Columns, block_indices, csv_batches, csv_header, read_csv_rows, read_parquet

NAMES = ["time", "plant.p[0]", "plant.p[1]", "plant.p[2]", "plant.p_cg[0]", "plant.p_cg[1]", "plant.p_cg[2]",
         "controller.ee.error[0]", "controller.ee.error[1]"]


def _files(tmp_path, rows: np.ndarray):
    csv = tmp_path / "results.csv"
    csv.write_text(",".join(NAMES) + "\n" + "".join(",".join(repr(float(v)) for v in r) + "\n" for r in rows))
    parquet = tmp_path / "results.parquet"
    pq.write_table(pa.table({n: rows[:, j] for j, n in enumerate(NAMES)}), parquet)
    return csv, parquet


def test_a_block_is_its_own_columns_only():
    # plant.p is not plant.p_cg: the block is the name followed by "[", with or without it given
    assert block_indices(NAMES, "plant.p") == block_indices(NAMES, "plant.p[") == [1, 2, 3]
    assert block_indices(NAMES, "plant.p_cg") == [4, 5, 6]
    assert block_indices(NAMES, "plant.q") == []
    assert Columns(NAMES, np.zeros((3, len(NAMES)))).block("plant.q").shape == (3, 0)


def test_csv_and_parquet_read_the_same_columns(tmp_path):
    rows = np.random.default_rng(1).normal(size=(50, len(NAMES)))
    rows[:, 0] = np.arange(50) * 0.01
    csv, parquet = _files(tmp_path, rows)
    names, from_csv, skipped = read_csv_rows(csv)
    from_parquet = read_parquet(parquet)
    assert names == NAMES == from_parquet.names == csv_header(csv) and skipped == 0
    for block in ("plant.p", "plant.p_cg", "controller.ee.error"):
        np.testing.assert_array_equal(Columns(names, from_csv).block(block), from_parquet.block(block))
        np.testing.assert_array_equal(from_parquet.block(block), rows[:, block_indices(NAMES, block)])
    np.testing.assert_array_equal(from_parquet.time, rows[:, 0])
    streamed = np.vstack(list(csv_batches(csv, ["time", "plant.p_cg[1]"])))
    np.testing.assert_array_equal(streamed, rows[:, [0, 5]])


def test_a_row_cut_short_is_skipped_and_counted(tmp_path):
    rows = np.arange(4 * len(NAMES), dtype=float).reshape(4, len(NAMES))
    csv, _ = _files(tmp_path, rows)
    csv.write_bytes(csv.read_bytes()[:-7])  # a crash in the middle of the last row
    names, read, skipped = read_csv_rows(csv)
    assert skipped == 1 and read.shape == (3, len(NAMES))
    np.testing.assert_array_equal(read, rows[:3])
