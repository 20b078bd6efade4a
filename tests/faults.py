"""Fault injection for the tests of issue #7: a copy of a built plant FMU whose model fails at a
given time, by raising or by publishing NaN. The copy's generated module (resources/uvms_plant_*.py)
gets a few lines appended that wrap the adapter's step; nothing else of the FMU changes."""

from __future__ import annotations

import zipfile
from pathlib import Path

_PATCH = '''

# --- fault injected by tests/faults.py ---------------------------------------------------------
def _faulty_step(self, t, h, _step=UVMSPlant.step, _at={at!r}, _kind={kind!r}):
    if t >= _at - 1e-9 and _kind == "raise":
        raise RuntimeError("injected fault")
    _step(self, t, h)
    if t >= _at - 1e-9 and _kind == "nan":
        self.signals.out["p"][0] = float("nan")


UVMSPlant.step = _faulty_step
'''


def faulty_plant(fmu: Path, out: Path, kind: str, at: float) -> Path:
    """``out``: the plant FMU ``fmu`` failing from the step that starts at ``at`` ("raise" or "nan")."""
    assert kind in ("raise", "nan")
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            name = item.filename
            if name.startswith("resources/uvms_plant_") and name.endswith(".py"):
                data = data + _PATCH.format(at=float(at), kind=kind).encode()
            dst.writestr(item, data)
    return Path(out)
