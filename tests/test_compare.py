"""`uvms-cosim compare` (issue #6, section 2): the proposed hierarchy (CG position and rotational
momentum first) against base pose first, same end-effector task and references, end to end on a
short horizon: the report is written, and it shows the paper's point, that the proposed stack
keeps the CG on its reference while base-first lets it drift (and the reverse for the base)."""

from __future__ import annotations

import re
import subprocess
import sys


def _row(report: str, label: str) -> tuple[float, float]:
    line = next(l for l in report.splitlines() if l.startswith(f"| {label}"))
    proposed, base_first = (float(x) for x in re.findall(r"\| ([-\d.]+) ", line)[:2])
    return proposed, base_first


def test_compare_writes_its_report_and_the_cg_first_stack_holds_the_cg(tmp_path):
    out = tmp_path / "compare"  # given relative to the working folder, as the default is
    done = subprocess.run([sys.executable, "-m", "uvms.orchestration.cli", "compare", "--stop", "10",
                           "--added-mass", "1", "--workers", "2", "--out", "compare"],
                          capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    report = (out / "report.md").read_text()
    for png in ("compare_timeseries.png", "compare_added_mass.png"):
        assert (out / png).read_bytes()[:4] == b"\x89PNG" and f"({png})" in report
    cg_proposed, cg_base_first = _row(report, "CG drift from the transfer")
    base_proposed, base_base_first = _row(report, "base drift from the transfer")
    assert cg_proposed < 0.2 * cg_base_first  # measured 2.3 mm against 57 mm
    assert base_base_first < 0.2 * base_proposed
    thr_proposed, thr_base_first = _row(report, "thruster effort")
    assert thr_proposed > 0 and thr_base_first > 0
