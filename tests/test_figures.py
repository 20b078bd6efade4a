"""The pictures of issue #15 (orchestration/figures): Fig. 2 of any vehicle, Fig. 1, plot on system runs
and on incomplete runs, and the animation with its viewer page (the page in a browser:
tests/test_viewer_browser.py)."""

from __future__ import annotations

import json
import re
import shutil
import zipfile

import numpy as np
import pytest
from PIL import Image

from uvms.controller.scenario import load_scenario
from uvms.orchestration.cli import main
from uvms.orchestration.run.simulate import simulate

from test_workspace import arm_vehicle

BLUE, ORANGE = (31, 119, 180), (255, 127, 14)  # matplotlib's tab:blue (joints) and tab:orange (thrusters)


def _pixels(path, colour, tol=40) -> int:
    rgb = np.asarray(Image.open(path).convert("RGB")).astype(int)
    return int((np.abs(rgb - np.array(colour)).max(axis=2) < tol).sum())


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    """A short closed-loop run of the paper scenario (simulate: no link-pose columns, the vehicle's
    kinematics draw the body)."""
    out = tmp_path_factory.mktemp("sim")
    simulate(load_scenario("paper"), out, stop=1.5, feasibility=False)
    return out


@pytest.mark.parametrize("name", ["aiauv", "aiauv-rigid", "space-robot", "uvms-heavy", "uvms-heavy-rigid", "user"])
def test_vehicle_draw_shows_joints_in_blue_and_thrusters_in_orange(tmp_path, capsys, name):
    if name == "user":  # a user's own file, not shipped
        name = str(arm_vehicle(tmp_path / "my-arm.toml", 20.0, 5.0))
    png = tmp_path / "fig2.png"
    assert main(["vehicle", "draw", name, "-o", str(png)]) == 0
    assert capsys.readouterr().out.strip() == str(png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert _pixels(png, BLUE) > 300 and _pixels(png, ORANGE) > 300  # axes and thrusters are drawn


def test_vehicle_draw_takes_a_shape_and_refuses_a_wrong_one(tmp_path, capsys):
    straight, bent = tmp_path / "straight.png", tmp_path / "bent.png"
    assert main(["vehicle", "draw", "aiauv", "-o", str(straight)]) == 0
    assert main(["vehicle", "draw", "aiauv", "--scenario", "paper", "-o", str(bent)]) == 0
    a, b = (np.asarray(Image.open(p).convert("L")) for p in (straight, bent))
    assert a.shape != b.shape or np.abs(a.astype(int) - b).mean() > 1  # another shape, another picture
    capsys.readouterr()
    for theta, reason in (("0.1,0.2", "give 8 finite angles"), ("0,0,0,0,0,0,0,2.0", "joint8 = 2 rad is outside"),
                          ("a,b", "in radians")):
        assert main(["vehicle", "draw", "aiauv", "--theta", theta, "-o", str(tmp_path / "x.png")]) == 2
        err = capsys.readouterr().err
        assert reason in err and err.count("\n") == 1, err


def test_figure1_writes_the_snapshots_and_the_table(tmp_path, capsys):
    assert main(["figure1", "--out", str(tmp_path), "--stop", "2"]) == 0
    out = capsys.readouterr().out
    assert "space-robot" in out and "uvms-heavy (heavy base)" in out
    doc = json.loads((tmp_path / "figure1.json").read_text())
    rows = {r["case"]: r for r in doc["cases"]}
    fixed, heavy, aiauv, space = (rows[k] for k in ("fixed base (uvms-heavy's arm)", "uvms-heavy (heavy base)",
                                                    "aiauv (light base)", "space-robot"))
    assert fixed["base_displacement_m"] == 0 and fixed["cg_displacement_m"] > 0.01  # a fixed base moves the CG
    assert space["cg_displacement_m"] < 1e-9 and space["base_displacement_m"] > 0.005  # in space the CG stays
    for r in (heavy, aiauv):  # under water: the CG stays once the fluid's forces are taken away
        assert r["cg_displacement_no_fluid_m"] < 1e-3 < r["base_displacement_m"]
    assert aiauv["base_displacement_m"] > 10 * max(heavy["base_displacement_m"], space["base_displacement_m"])
    assert aiauv["base_mass_share"] < space["base_mass_share"] < heavy["base_mass_share"]
    assert _pixels(tmp_path / "figure1.png", (214, 39, 40)) > 20  # the CG paths (tab:red)


def test_plot_of_a_system_run_draws_every_output(tmp_path, capsys):
    """A run of other FMUs (no task columns): each recorded output against time, not a failure."""
    folder = tmp_path / "system"
    folder.mkdir()
    names = ["fmi1_integrator.x", "fmi2_gain.y", "gain.A[1;2]", "gain.A[2;2]"]
    t = np.linspace(0, 2, 21)
    rows = np.column_stack([t, np.exp(-t), -np.exp(-t), np.sin(t), np.cos(t)])
    (folder / "results.csv").write_text("time," + ",".join(names) + "\n"
                                        + "".join(",".join(map(repr, r)) + "\n" for r in rows.tolist()))
    (folder / "summary.json").write_text(json.dumps({"complete": True, "system": "foreign"}))
    assert main(["plot", str(folder)]) == 0
    assert capsys.readouterr().out.split() == [str(folder / "outputs_1.png"), str(folder / "figures.md")]
    assert _pixels(folder / "outputs_1.png", BLUE) > 200


def test_plot_of_an_incomplete_run_draws_what_is_there(sim, tmp_path, capsys):
    folder = tmp_path / "cut"
    folder.mkdir()
    text = (sim / "results.csv").read_text()
    cut = text[: len(text) // 2]  # a crash mid-row: the last line is cut short
    assert not cut.endswith("\n")
    (folder / "results.csv").write_text(cut)
    (folder / "summary.json").write_text(json.dumps({"complete": False, "reason": "interrupted", "scenario": "paper"}))
    assert main(["plot", str(folder)]) == 0
    out = capsys.readouterr().out.splitlines()
    rows = cut.count("\n") - 1
    assert out[0].startswith(f"{folder}: incomplete run (interrupted): {rows} rows, up to t = ")
    assert {p.split("/")[-1] for p in out[1:]} == {"fig3_tasks.png", "fig4_actuators.png", "fig5_errors.png",
                                                   "figures.md"}
    assert "incomplete run (interrupted)" in (folder / "figures.md").read_text()
    (folder / "results.csv").write_text(text.splitlines(keepends=True)[0])  # only the header
    assert main(["plot", str(folder)]) == 2
    err = capsys.readouterr().err
    assert "0 complete row(s) (incomplete run: interrupted): nothing to draw" in err and err.count("\n") == 1


def test_animate_writes_the_motion_and_a_self_contained_viewer(sim, tmp_path, capsys):
    folder = tmp_path / "run"
    shutil.copytree(sim, folder)
    assert main(["animate", str(folder), "--format", "gif", "--fps", "8"]) == 0
    out = capsys.readouterr().out
    assert "13 frames, 1.5 s simulated" in out  # 1.5 s at 8 frames per simulated second, and the last row
    gif = Image.open(folder / "motion.gif")
    assert gif.n_frames == 13
    first = np.asarray(gif.convert("RGB")).astype(int)
    gif.seek(12)
    assert np.abs(np.asarray(gif.convert("RGB")).astype(int) - first).sum() > 0  # the body moved
    page = (folder / "viewer.html").read_text()
    assert "default-src 'none'" in page  # the page may fetch nothing
    assert not re.search(r"<(script|link|img|iframe)[^>]+(src|href)=", page)  # every script inline
    data = json.loads(re.search(r'<script id="motion" type="application/json">(.*?)</script>', page, re.S).group(1))
    assert len(data["t"]) == 16 and data["t"][-1] == pytest.approx(1.5)  # 10 frames per second in the page
    body = next(tr for tr in data["traces"] if tr["name"] == "body")
    assert len(body["frames"]) == 16 and body["frames"][0] != body["frames"][-1]
    assert main(["animate", str(folder), "--still", "1.0", "-o", str(tmp_path / "frame.png")]) == 0
    assert _pixels(tmp_path / "frame.png", (140, 140, 140), tol=12) > 500  # the body's grey


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="ffmpeg is not installed (.ci/run installs it)")
def test_animate_writes_mp4_where_ffmpeg_is(sim, tmp_path, capsys):
    folder = tmp_path / "run"
    shutil.copytree(sim, folder)
    assert main(["animate", str(folder), "--no-viewer"]) == 0
    mp4 = (folder / "motion.mp4").read_bytes()
    assert mp4[4:8] == b"ftyp" and len(mp4) > 5_000
    assert not (folder / "viewer.html").exists()


def test_animate_needs_to_know_the_vehicle(sim, tmp_path, capsys):
    folder = tmp_path / "anonymous"
    folder.mkdir()
    shutil.copy(sim / "results.csv", folder)
    assert main(["animate", str(folder)]) == 2
    err = capsys.readouterr().err
    assert "give --vehicle" in err and err.count("\n") == 1
    assert main(["animate", str(folder), "--plant", "space-robot"]) == 2
    assert "has 6 joints, the results 8" in capsys.readouterr().err
    assert main(["animate", str(folder), "--plant", "aiauv-rigid", "--format", "gif", "--no-viewer"]) == 0
    capsys.readouterr()
    (folder / "summary.json").write_text(json.dumps({"complete": False, "reason": "interrupted"}))
    (folder / "fmus").mkdir()  # the plant FMU a `run` built carries its resolved vehicle file
    from uvms.plant.vehicle import vehicle_path
    with zipfile.ZipFile(folder / "fmus" / "UVMSPlant_mine.fmu", "w") as fmu:
        fmu.writestr("resources/plant.toml", vehicle_path("aiauv").read_text())
    assert main(["animate", str(folder), "--still", "0.5"]) == 0
    out = capsys.readouterr().out
    assert "incomplete run (interrupted)" in out and (folder / "frame.png").is_file()
