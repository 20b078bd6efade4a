"""Every FMI value type through the master (issue #11, section 1): FMUs of every FMI 1.0, 2.0 and 3.0
type from another generator (tests/foreign_typed.py: hand-written C) chained under Jacobi and
Gauss-Seidel and recorded exactly as the closed-form recurrences say; results.csv (numbers as
numbers, Booleans 0/1, strings quoted) and results.parquet (the variables' column types); start
values of every type from SSP and OSP; the conversions allowed and those refused; libcosim on the
Integer, Boolean and String connections."""

from __future__ import annotations

import csv
import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
import foreign_typed as ft  # noqa: E402

from uvms.orchestration.run.cosimulate import run_system  # noqa: E402
from uvms.plant.errors import UvmsError  # noqa: E402


@pytest.fixture(scope="module")
def typed(tmp_path_factory):
    return ft.build_typed_fmus(tmp_path_factory.mktemp("typed"))


def test_the_typed_fmus_are_valid_fmi(typed):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    for key, version in (("typed1", "1.0"), ("typed2", "2.0"), ("integer2", "2.0"), ("typed3", "3.0")):
        assert validate_fmu(str(typed[key])) == [], key
        assert read_model_description(str(typed[key])).fmiVersion == version
    types = {v.type for v in read_model_description(str(typed["typed3"])).modelVariables}
    assert types == set(ft.TYPES3)  # every FMI 3.0 value type, and nothing else


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_every_type_follows_its_recurrence_exactly(typed, tmp_path, algorithm):
    summary = run_system(typed["ssd"], tmp_path, algorithm=algorithm)
    assert summary["complete"] and summary["rows"] == 21
    table = pq.read_table(tmp_path / "results.parquet").to_pydict()
    want = ft.expected(algorithm)
    assert set(table) == set(want)  # every output of every component, of every type
    for column, values in want.items():
        assert table[column] == values, column  # exactly: integers to the last bit, strings, bytes
    # the two algorithms differ where they must (a guard for the test itself)
    other = ft.expected("gauss-seidel" if algorithm == "jacobi" else "jacobi")
    assert other["fmi3_dst.y_uint64"] != want["fmi3_dst.y_uint64"] and other["fmi1_dst.y_str"] != want["fmi1_dst.y_str"]


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_integer_boolean_string_and_enumeration_chains_in_closed_form(typed, tmp_path, algorithm):
    """The FMI 2.0 chain (and FMI 1.0's, the same FMU) against closed forms, not a recurrence: the
    source counts k with its inputs at their starts (0, false, "", item 1); the destination adds,
    flips, appends and cycles with the source's values of t_{k-1} (Jacobi) or of t_k (Gauss-Seidel)."""
    run_system(typed["ssd"], tmp_path, algorithm=algorithm)
    table = pq.read_table(tmp_path / "results.parquet").to_pydict()
    src, dst = ft.BINDINGS12["src"], ft.BINDINGS12["dst"]
    lag = 1 if algorithm == "jacobi" else 0
    for v in ("1", "2"):
        s, d = f"fmi{v}_src", f"fmi{v}_dst"
        for k in range(21):
            assert table[f"{s}.y_int"][k] == src["int"] + k
            wrapped = (dst["int"] + k * src["int"] + (k * (k + 1) // 2 if lag else k * (k + 3) // 2) + 2**31) % 2**32 - 2**31
            assert table[f"{d}.y_int"][k] == wrapped, (v, k)
            assert table[f"{s}.y_bool"][k] == (src["bool"] != (k % 2 == 1))  # flips every step
            # the destination flips whenever the source it sees is false: at the source's steps j = 0-lag .. k-1-lag
            seen = [src["bool"] != (j % 2 == 1) for j in range(1 - lag, k + 1 - lag)]
            assert table[f"{d}.y_bool"][k] == (dst["bool"] != (seen.count(False) % 2 == 1)), (v, k)
            assert table[f"{s}.y_enum"][k] == (ft.MODE[src["enum"]] - 1 + k) % 3 + 1
            assert table[f"{s}.y_str"][k] == (src["str"] if k == 0 else str(k))
            if k >= 2 or (k == 1 and not lag):
                assert table[f"{d}.y_str"][k] == str(k - lag) + str(k)
        assert table[f"{d}.y_str"][1] == (src["str"] + "1" if lag else "11")


def test_parquet_columns_have_the_variables_types(typed, tmp_path):
    run_system(typed["ssd"], tmp_path)
    schema = pq.read_schema(tmp_path / "results.parquet")
    want = {"Float32": pa.float32(), "Float64": pa.float64(), "Boolean": pa.bool_(), "String": pa.string(),
            "Binary": pa.binary(), "Enumeration": pa.int64(),
            **{t: pa.from_numpy_dtype(np.dtype(t.lower())) for t in ft.BITS}}
    for t, arrow in want.items():
        for column in (f"fmi3_src.y_{t.lower()}", f"fmi3_dst.ya_{t.lower()}[2]"):
            assert schema.field(column).type == arrow, column
    fmi2 = {"real": pa.float64(), "int": pa.int32(), "bool": pa.bool_(), "str": pa.string(), "enum": pa.int32()}
    for t, arrow in fmi2.items():
        assert schema.field(f"fmi1_dst.y_{t}").type == arrow and schema.field(f"fmi2_src.y_{t}").type == arrow


def test_csv_writes_numbers_as_numbers_booleans_as_0_1_and_strings_quoted(typed, tmp_path):
    run_system(typed["ssd"], tmp_path)
    text = (tmp_path / "results.csv").read_text()
    with open(tmp_path / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    want = ft.expected("jacobi")
    assert len(rows) == 21
    first = text.splitlines()[1]
    assert '"say ""hi"", x"' in first and ',-9007199254740993,' in first and ',18446744073709551000,' in first
    for n, row in enumerate(rows):
        assert int(row["fmi3_src.y_uint64"]) == want["fmi3_src.y_uint64"][n]  # 64-bit integers exact
        assert int(row["fmi3_dst.y_int64"]) == want["fmi3_dst.y_int64"][n]
        assert row["fmi2_dst.y_bool"] == str(int(want["fmi2_dst.y_bool"][n]))  # 0 / 1
        assert row["fmi3_dst.ya_boolean[1]"] in ("0", "1")
        assert row["fmi2_dst.y_str"] == want["fmi2_dst.y_str"][n]  # quotes and commas survive
        assert bytes.fromhex(row["fmi3_dst.y_binary"]) == want["fmi3_dst.y_binary"][n]
        assert float(row["fmi2_dst.y_real"]) == want["fmi2_dst.y_real"][n]
        assert np.float32(row["fmi3_dst.y_float32"]) == np.float32(want["fmi3_dst.y_float32"][n])
    assert rows[2]["fmi3_dst.y_float32"] == "0.82500005"  # Float32 as the shortest text of the Float32


def test_fmpy_reads_the_csv_of_the_numeric_outputs_and_record_globs_select_them(typed, tmp_path):
    from fmpy.util import read_csv

    patterns = ["fmi2_*.y_int", "fmi2_*.y_bool", "fmi2_*.y_enum", "fmi3_dst.y_int*", "fmi3_dst.ya_uint8*",
                "fmi3_src.y_float32", "fmi1_dst.y_real"]
    run_system(typed["ssd"], tmp_path, record_patterns=patterns)
    data = read_csv(str(tmp_path / "results.csv"))
    want = ft.expected("jacobi")
    assert set(data.dtype.names) == {"time", "fmi2_src.y_int", "fmi2_dst.y_int", "fmi2_src.y_bool", "fmi2_dst.y_bool",
                                     "fmi2_src.y_enum", "fmi2_dst.y_enum", "fmi3_dst.y_int8", "fmi3_dst.y_int16",
                                     "fmi3_dst.y_int32", "fmi3_dst.y_int64", "fmi3_dst.ya_uint8[1]",
                                     "fmi3_dst.ya_uint8[2]", "fmi3_src.y_float32", "fmi1_dst.y_real"}
    for name in data.dtype.names:
        if "float32" in name:  # written as the shortest text of the Float32: equal as Float32
            assert np.array_equal(data[name].astype(np.float32), np.array(want[name], dtype=np.float32)), name
        else:
            assert np.array_equal(data[name], np.array(want[name], dtype=float)), name


def test_a_run_of_an_integer_only_fmu_records_its_outputs(typed, tmp_path):
    summary = run_system(typed["integer_only"], tmp_path, step=0.1)
    assert summary["complete"] and summary["rows"] == 21
    header, *rows = (tmp_path / "results.csv").read_text().splitlines()
    assert header == "time,counter.y_int"
    assert [int(r.split(",")[1]) for r in rows] == [7 + n for n in range(21)]  # p_int = 7 bound, + 1 per step
    assert pq.read_schema(tmp_path / "results.parquet").field("counter.y_int").type == pa.int32()


def test_osp_initial_values_of_every_type_and_no_algorithm_element(typed, tmp_path):
    """typed.xml: the bindings of typed.ssd as OSP InitialValues (Real, Integer, Boolean, String,
    Enumeration by item name; no Binary in OSP), and no <Algorithm> (fixed step)."""
    assert "<Algorithm>" not in typed["osp"].read_text()
    summary = run_system(typed["osp"], tmp_path, stop=2.0)
    assert summary["complete"] and summary["step_s"] == 0.1
    table = pq.read_table(tmp_path / "results.parquet").to_pydict()
    bound = ft.bindings()
    for side in ("src", "dst"):
        bound[f"fmi3_{side}"].pop("p_binary")
    want = ft.expected("jacobi", b=bound)
    for column, values in want.items():
        assert table[column] == values, column


def test_allowed_conversions_convert(typed, tmp_path):
    summary = run_system(typed["conversions"], tmp_path, step=0.1)
    assert summary["complete"]
    table = pq.read_table(tmp_path / "results.parquet").to_pydict()
    for column, values in ft.expected_conversions().items():
        assert table[column] == values, column


@pytest.mark.parametrize("output,input_,reason", [
    ("y_real", "u_int32", "type mismatch, Real -> Int32 (a real value has no implicit integer conversion)"),
    ("y_str", "u_boolean", "type mismatch, String -> Boolean (these types do not convert)"),
    ("y_int", "u_boolean", "type mismatch, Integer -> Boolean (an integer has no implicit Boolean conversion)"),
    ("y_real", "u_binary", "type mismatch, Real -> Binary"),
])
def test_type_mismatches_are_one_line_naming_both_ends(typed, tmp_path, output, input_, reason):
    ssd = tmp_path / "bad.ssd"
    ssd.write_text(ft.ssd_text("bad", {"src": str(typed["typed2"]), "dst": str(typed["typed3"])},
                               [("src", output, "dst", input_)], {}))
    with pytest.raises(UvmsError) as err:
        run_system(ssd, tmp_path / "out", step=0.1)
    message = str(err.value)
    assert message.startswith(f"connection src.{output} -> dst.{input_}: ") and reason in message and "\n" not in message


def test_an_integer_out_of_the_inputs_range_ends_the_run_naming_the_connection(typed, tmp_path):
    ssd = tmp_path / "range.ssd"
    ssd.write_text(ft.ssd_text("range", {"src": str(typed["typed2"]), "dst": str(typed["typed3"])},
                               [("src", "y_int", "dst", "u_int8")], {"src": {"p_int": 126}}))
    with pytest.raises(UvmsError, match=r"connection src.y_int -> dst.u_int8: the value 128 at t = 0.2 s is out of "
                                        r"the input's range \(int8\)"):
        run_system(ssd, tmp_path / "out", step=0.1)
    assert (tmp_path / "out" / "results.csv").read_text().count("\n") == 4  # header, the rows of t = 0, 0.1, 0.2


@pytest.mark.parametrize("value,reason", [
    ('<ssv:Integer value="300"/>', "start value for 'p_int8' (Int8): 300 is out of the range of int8 [-128, 127]"),
    ('<ssv:Enumeration value="medium"/>', "no enumeration item 'medium' (items: off, low, high)"),
    ('<ssv:Enumeration value="7"/>', "7 is not an item of the enumeration (off = 1, low = 2, high = 3)"),
    ('<ssv:String value="x"/>', "start value for 'p_int8' (Int8): 'x' is not an integer"),
])
def test_a_start_value_that_does_not_fit_its_variable_is_refused(typed, tmp_path, value, reason):
    name = "p_enumeration" if "Enumeration" in value else "p_int8"
    text = ft.ssd_text("bad", {"c": str(typed["typed3"])}, [], {"c": {name: 0}})
    text = re.sub(r'<ssv:\w+ value="0"/>', value, text, count=1)
    (tmp_path / "bad.ssd").write_text(text)
    with pytest.raises(UvmsError, match=reason.replace("(", r"\(").replace(")", r"\)").replace("[", r"\[")):
        run_system(tmp_path / "bad.ssd", tmp_path / "out", step=0.1)


@pytest.mark.skipif(importlib.util.find_spec("libcosimpy") is None, reason="libcosimpy is not installed")
def test_libcosim_gives_the_same_integer_boolean_and_string_values(tmp_path):
    # in a process of its own (libcosim's teardown at exit, see tests/fmu_cases.py)
    done = subprocess.run([sys.executable, str(HERE / "foreign_typed.py"), "libcosim", str(tmp_path)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and "CASE OK" in done.stdout, (done.stdout[-3000:], done.stderr[-3000:])
    assert "320 values equal" in done.stdout  # 20 steps x 4 components x Real, Integer, Boolean, String


# -- issue #24: typed values checked where they cross a connection ----------------------------------
def test_an_integer_into_an_enumeration_input_that_is_no_item_ends_the_run(typed, tmp_path):
    """y_int starts at p_int = 10 (then 10 + k (u + 1)); u_enumeration's items are 1, 2, 3: refused
    at t = 0, before the FMU sees it, as a start value 10 would be."""
    ssd = tmp_path / "enum.ssd"
    ssd.write_text(ft.ssd_text("enum", {"src": str(typed["typed2"]), "dst": str(typed["typed3"])},
                               [("src", "y_int", "dst", "u_enumeration")], {}))
    with pytest.raises(UvmsError, match=r"dst: input u_enumeration is 10 at t = 0 s: not an item of its enumeration "
                                        r"\(off = 1, low = 2, high = 3\)"):
        run_system(ssd, tmp_path / "out", step=0.1)


def test_raw_booleans_enumerations_and_strings_are_checked_where_they_are_read():
    """The one check of values crossing a connection (orchestration.cosim.wiring.value_check and the
    string decoding of orchestration.cosim.fmi): a raw fmi2Boolean 2, an enumeration value -3 and
    a string that is not UTF-8 are refused naming the variable and the time, not passed on as 1,
    kept, or turned into U+FFFD."""
    from types import SimpleNamespace

    from uvms.orchestration.cosim.fmi import CosimError, _decoded
    from uvms.orchestration.cosim.values import KINDS_12
    from uvms.orchestration.cosim.wiring import value_check

    comp = SimpleNamespace(name="c", vars={"b": SimpleNamespace(items=None), "e": SimpleNamespace(items={"A": 1, "B": 2})})
    booleans = np.array([1, 0], dtype=np.int32)
    check = value_check(comp, SimpleNamespace(kind=KINDS_12["Boolean"], names=["a", "b"], values=booleans), "output")
    check(0.0)
    booleans[1] = 2
    with pytest.raises(CosimError, match=r"c: output b is 2 at t = 0.5 s: not a Boolean \(0 or 1\)"):
        check(0.5)
    enums = np.array([2], dtype=np.int32)
    check = value_check(comp, SimpleNamespace(kind=KINDS_12["Enumeration"], names=["e"], values=enums), "input")
    check(0.0)
    enums[0] = -3
    with pytest.raises(CosimError, match=r"c: input e is -3 at t = 1 s: not an item of its enumeration \(A = 1, B = 2\)"):
        check(1.0)
    assert _decoded("c", ["s", "t"], [b"ok", "\u00e9".encode()], lambda: 0.0) == ["ok", "\u00e9"]
    with pytest.raises(CosimError, match=r"c: output t at t = 2 s: the string b'\\xff\\xfe' is not valid UTF-8"):
        _decoded("c", ["s", "t"], [b"ok", b"\xff\xfe"], lambda: 2.0)


def test_a_start_value_for_a_whole_fmi3_array_names_the_element_form(typed, tmp_path):
    text = ft.ssd_text("whole", {"c": str(typed["typed3"])}, [], {"c": {"p_float64": 0.5}})
    (tmp_path / "whole.ssd").write_text(text.replace('name="p_float64"', 'name="ua_float64"'))
    with pytest.raises(UvmsError, match=r"c: start value for 'ua_float64': an array of 2 elements; bind each element "
                                        r"\(ua_float64\[1\], \.\.\., ua_float64\[2\]\)"):
        run_system(tmp_path / "whole.ssd", tmp_path / "out", step=0.1)
