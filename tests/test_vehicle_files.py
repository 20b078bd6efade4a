"""Vehicle files: each bad-file case gives a one-line error naming the file, the field and the reason."""

from __future__ import annotations

import subprocess
import sys

import pytest

from uvms.plant import VehicleError, load_vehicle, shipped_vehicles
from uvms.plant.vehicle import vehicle_path

AIAUV = vehicle_path("aiauv").read_text()

# (case id, edits of the aiauv file: (old, new), every occurrence replaced, expected field, expected reason)
CASES = [
    ("syntax", [('name = "aiauv"', 'name = "aiauv')], "syntax", "line"),
    ("missing-field", [("mass = 25.761059759", "")], "links[link0]", "'mass' is a required property"),
    ("unknown-field", [('base = "link0"', 'base = "link0"\ncolour = "yellow"')], "(top level)", "colour"),
    ("wrong-type", [('mass = 25.761059759', 'mass = "heavy"')], "links[link0].mass", "is not of type 'number'"),
    ("negative-mass", [('mass = 25.761059759', 'mass = -25.0')], "links[link0].mass", "must be positive"),
    ("infinite-mass", [('mass = 25.761059759', 'mass = inf')], "links[link0].mass", "must be finite (got inf)"),
    ("nan-axis", [('axis = [0.0, 1.0, 0.0]\norigin = [0.80', 'axis = [0.0, nan, 0.0]\norigin = [0.80')],
     "joints[joint1].axis[1]", "must be finite"),
    ("inertia-not-pd", [('inertia = "from-geometry"    # solid cylinder about the CG',
                         'inertia = { ixx = 1.0, iyy = -1.0, izz = 1.0 }')], "links[link0].inertia", "positive definite"),
    ("inertia-unphysical", [('inertia = "from-geometry"    # solid cylinder about the CG',
                             'inertia = { ixx = 0.1, iyy = 0.1, izz = 5.0 }')], "links[link0].inertia", "triangle"),
    ("added-mass-not-psd", [('added_mass = { method = "strip-theory", axial_fraction = 0.1 }',
                             'added_mass = { method = "matrix", diagonal = [1.0, 1.0, -3.0, 0.0, 0.0, 0.0] }')],
     "links[link0].added_mass", "positive semi-definite"),
    ("axis-not-unit", [('axis = [0.0, 1.0, 0.0]\norigin = [0.80', 'axis = [0.0, 1.1, 0.0]\norigin = [0.80')],
     "joints[joint1].axis", "unit vector"),
    ("unknown-parent", [('parent = "link0"', 'parent = "link99"')], "joints[joint1].parent", "no link named 'link99'"),
    ("two-parents", [('child = "link2"', 'child = "link1"')], "joints[joint2].child", "two parent joints"),
    ("cyclic-or-disconnected", [('parent = "link2"\nchild = "link3"', 'parent = "link4"\nchild = "link3"')],
     "joints", "not connected to the base"),
    ("base-as-child", [('child = "link1"', 'child = "link0"')], "joints[joint1].child", "base link"),
    ("thrust-direction-not-unit", [('direction = [1.0, 0.0, 0.0]', 'direction = [2.0, 0.0, 0.0]')],
     "thrusters[tail_port].direction", "unit vector"),
    ("thruster-unknown-link", [('link = "link8"', 'link = "head"')], "thrusters[front_heave].link", "no link named"),
    ("thrust-limits", [('thrust_min = -40.0   # N\nthrust_max = 50.0', 'thrust_min = 40.0   # N\nthrust_max = 10.0')],
     "thrusters[tail_port].thrust_max", "must exceed thrust_min"),
    ("assumption-1", [('direction = [0.0, 0.0, 1.0]', 'direction = [1.0, 0.0, 0.0]'),
                      ('direction = [0.0, 1.0, 0.0]', 'direction = [1.0, 0.0, 0.0]')], "thrusters",
     "Assumption 1 violated"),
    ("joint-limits", [('limits = [-1.5708, 1.5708]', 'limits = [1.0, -1.0]')], "joints[joint1].limits", "lower limit"),
    ("wrong-version", [('version = 1', 'version = 2')], "version", "1 was expected"),
]


@pytest.mark.parametrize("case,edits,field,reason", CASES, ids=[c[0] for c in CASES])
def test_bad_vehicle_file_gives_one_line_error(tmp_path, case, edits, field, reason):
    text = AIAUV
    for old, new in edits:
        assert old in text, f"the edit of case {case} no longer applies to aiauv.toml"
        text = text.replace(old, new)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(VehicleError) as info:
        load_vehicle(path)
    msg = str(info.value)
    assert msg.startswith("bad.toml: "), msg
    assert f": {field}: " in msg or msg.startswith(f"bad.toml: {field}:"), msg
    assert reason in msg, msg
    assert "\n" not in msg


def test_shipped_vehicles_load_and_the_rigid_variant_has_no_added_mass():
    assert set(shipped_vehicles()) >= {"aiauv", "aiauv-rigid", "space-robot", "uvms-heavy"}
    rigid, full = load_vehicle("aiauv-rigid"), load_vehicle("aiauv")
    assert all((lk.added_mass == 0).all() for lk in rigid.links)
    assert all(lk.added_mass[1, 1] > 0 for lk in full.links)
    assert rigid.n == full.n == 8 and rigid.m == full.m == 9 and len(full.links) == 9
    # neutrally buoyant in sea water
    assert abs(full.total_mass - 1025 * sum(lk.volume for lk in full.links)) < 1e-6


def test_cli_check_reports_a_bad_file_in_one_line_without_traceback(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(AIAUV.replace("mass = 25.761059759", "mass = -1.0", 1))
    res = subprocess.run([sys.executable, "-m", "uvms.orchestration.cli", "vehicle", "check", str(path)],
                         capture_output=True, text=True)
    assert res.returncode == 2
    assert res.stderr.strip() == "error: bad.toml: links[link0].mass: must be positive (got -1)"
    assert "Traceback" not in res.stderr
    ok = subprocess.run([sys.executable, "-m", "uvms.orchestration.cli", "vehicle", "check",
                         str(vehicle_path("aiauv"))], capture_output=True, text=True)
    assert ok.returncode == 0 and ok.stdout.startswith("ok: aiauv.toml")


def test_missing_file_and_unknown_name(tmp_path):
    with pytest.raises(VehicleError, match="does not exist"):
        load_vehicle(tmp_path / "nothere.toml")
    with pytest.raises(VehicleError, match="no shipped vehicle of that name"):
        load_vehicle("no-such-vehicle")


def test_shipped_vehicles_and_scenarios_pass_the_plausibility_checks_without_a_warning(caplog):
    """Issue #14 §7: the checks of valid but meaningless values refuse nothing that ships."""
    from uvms.controller.scenario import load_scenario, shipped_scenarios
    import logging
    with caplog.at_level(logging.WARNING):
        for name in shipped_vehicles():
            load_vehicle(name)
        for name in shipped_scenarios():
            load_scenario(name)
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING], caplog.text


@pytest.mark.parametrize("name", ["aiauv", "space-robot", "uvms-heavy"])
def test_the_thrust_matrix_of_the_actuation_check_is_the_base_block_of_B(name):
    """Assumption 1 is checked on B_thr from the link poses (linear in the number of links); it must be
    the 6 x m base block of eq. (3)'s B(theta) that the dynamics use."""
    import numpy as np
    from uvms.plant import build_model, input_matrix
    from uvms.plant.actuation import thrust_matrix
    model = build_model(load_vehicle(name))
    rng = np.random.default_rng(14)
    for _ in range(5):
        theta = rng.uniform(-1.5, 1.5, model.n)
        np.testing.assert_allclose(thrust_matrix(model, theta), input_matrix(model, theta)[0:6, 0:model.m],
                                   rtol=0, atol=1e-12)
