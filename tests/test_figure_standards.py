"""The figures at the paper's standard (shared/paper.md, Figs. 1-5): every axis named with one unit,
components labelled, references drawn above the measured lines, legends readable, the quantities the
paper plots (h_rot and the end-effector orientation in Fig. 3, the applied actuation in Fig. 4, the
sliding variables in Fig. 5), Fig. 2's labels clear of each other, Fig. 1's title true to its table,
the viewer's arrowheads, and the index ``plot`` writes."""

from __future__ import annotations

import json
import re
import shutil

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.collections import PathCollection  # noqa: E402

from uvms.controller.scenario import load_scenario  # noqa: E402
from uvms.orchestration.cli import main  # noqa: E402
from uvms.orchestration.figures.figure1 import run_cases, title  # noqa: E402
from uvms.orchestration.figures.motion import motion_of  # noqa: E402
from uvms.orchestration.figures.plots import body_sequence_figure, fig3_tasks, fig4_actuators, fig5_errors  # noqa: E402
from uvms.orchestration.figures.runs import configurations, read_run, run_scenario, run_vehicle  # noqa: E402
from uvms.orchestration.figures.vehicle import vehicle_figure  # noqa: E402
from uvms.orchestration.figures.viewer import motion_json  # noqa: E402
from uvms.orchestration.run.simulate import simulate  # noqa: E402
from uvms.plant import build_model, load_vehicle  # noqa: E402
from uvms.plant.kinematics import momentum  # noqa: E402

UNIT = re.compile(r"\[([^\]]+)\]\s*$")
SHIPPED = ["aiauv", "aiauv-rigid", "space-robot", "uvms-heavy", "uvms-heavy-rigid"]


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    out = tmp_path_factory.mktemp("standards")
    simulate(load_scenario("paper"), out, stop=3.0, feasibility=False)
    return out


def units_of(fig) -> list[str]:
    """Check every drawn axes: x and y (and z) labels end in one unit in brackets, legends >= 8 pt;
    returns the y units."""
    units = []
    for ax in fig.axes:
        if not ax.axison:
            continue
        shared = [a.get_xlabel() for a in ax.get_shared_x_axes().get_siblings(ax) if a.get_xlabel()]
        xlabel = ax.get_xlabel() or (shared[0] if shared else "")  # stacked panels: the time axis named below
        labels = [xlabel, ax.get_ylabel()] + ([ax.get_zlabel()] if hasattr(ax, "get_zlabel") else [])
        for label in labels:
            m = UNIT.search(label)
            assert m, f"axis label {label!r}: no unit"
            assert not re.search(r",| and ", m.group(1)), f"axis label {label!r}: more than one unit"
        units.append(UNIT.search(ax.get_ylabel()).group(1))
        legend = ax.get_legend()
        if legend is not None:
            assert min(t.get_fontsize() for t in legend.get_texts()) >= 8, f"{ax.get_ylabel()!r}: legend too small"
    return units


def test_fig3_shows_each_quantity_against_its_reference_drawn_above_it(sim):
    run = read_run(sim)
    fig = fig3_tasks(run, run_scenario(run))
    try:
        assert units_of(fig) == ["m", "kg·m²/s", "m", "rad", "rad"]
        labels = [ax.get_ylabel().split("\n")[0] for ax in fig.axes]
        assert labels == ["CG position p_cg", "rotational momentum h_rot", "ee position", "ee orientation", "tail pointing"]
        for ax in fig.axes:
            measured = [ln for ln in ax.lines if ln.get_linestyle() == "-"]
            refs = [ln for ln in ax.lines if ln.get_linestyle() != "-"]
            assert len(refs) == len(measured) > 0
            assert min(r.get_zorder() for r in refs) > max(m.get_zorder() for m in measured)
        legend = {ax.get_ylabel().split("\n")[0]: [t.get_text() for t in ax.get_legend().get_texts()] for ax in fig.axes}
        assert legend["ee orientation"] == ["roll", "pitch", "yaw", "reference"]
        assert legend["CG position p_cg"] == ["x", "y", "z", "reference"]
        # h_rot is the controller model's rotational momentum about the CG (eq. 16) of the state the
        # command was computed from (one step before the row: the sampled-data delay)
        h = np.column_stack([ln.get_ydata() for ln in fig.axes[1].lines[:3]])
        model = build_model(load_vehicle("aiauv-rigid"))
        xi, zeta = configurations(run), np.hstack([run.block("plant.nu["), run.block("plant.theta_dot[")])
        for k in (50, 150, 299):
            assert np.allclose(h[k], momentum(model, xi[k - 1], zeta[k - 1])[3:6], atol=1e-12, rtol=1e-9)
        # roll, pitch, yaw rebuild the end-effector quaternion: R = Rz(yaw) Ry(pitch) Rx(roll)
        rpy = np.column_stack([ln.get_ydata() for ln in fig.axes[3].lines[:3]])
        q = run.block("controller.ee.x[")[:, 3:7]
        for k in (0, 299):
            (cr, sr), (cp, sp), (cy, sy) = ((np.cos(a), np.sin(a)) for a in rpy[k])
            R = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]]) @ np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]]) \
                @ np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
            w, x, y, z = q[k] / np.linalg.norm(q[k])
            Rq = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                           [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                           [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
            assert np.allclose(R, Rq, atol=1e-9)
    finally:
        plt.close(fig)


def test_fig4_applies_the_limits_and_marks_every_command_beyond_them(sim):
    run = read_run(sim)
    scenario = run_scenario(run)
    k = run.names.index("controller.tau_joint[3]")
    run.rows[100:, k] = 3e6  # a diverged run: 3e6 N·m on a joint of 100 N·m
    over = len(run.rows) - 100
    fig = fig4_actuators(run, scenario)
    try:
        assert units_of(fig) == ["rad", "N·m", "N"]
        torque = fig.axes[1]
        limit = scenario.controller_vehicle.joints[2].torque_limit
        applied = [ln.get_ydata() for ln in torque.lines if ln.get_label().startswith("J")]
        assert len(applied) == 8 and max(np.abs(a).max() for a in applied) <= limit
        marks = [c for c in torque.collections if isinstance(c, PathCollection)]
        assert sum(len(c.get_offsets()) for c in marks) == over  # every sample beyond the limit is marked
        assert np.allclose(np.abs(marks[0].get_offsets()[:, 1]), limit)  # at the limit the actuator holds
        assert torque.get_ylim()[1] < 1.2 * limit  # the diverged command does not squash the axis
        text = fig._suptitle.get_text()
        assert f"{over} command samples beyond their limits" in text and "J3 = 3e+06" in text
        assert "the scenario does not clip" in text
    finally:
        plt.close(fig)


def test_fig5_has_the_sliding_variables_one_unit_an_axis(sim):
    run = read_run(sim)
    fig = fig5_errors(run, run_scenario(run))
    try:
        assert sorted(units_of(fig)) == sorted(["m", "rad", "m/s", "rad/s", "kg·m²/s"])
        by_axis = {ax.get_ylabel(): {ln.get_label(): ln.get_ydata() for ln in ax.lines} for ax in fig.axes if ax.axison}
        s_ee = np.linalg.norm(run.block("controller.ee.s[")[:, 0:3], axis=1)
        plotted = by_axis["sliding variable |s|\n[m/s]"]["ee translation"]
        assert np.allclose(plotted[s_ee > 0], s_ee[s_ee > 0])
        e_tail = np.linalg.norm(run.block("controller.tail.error["), axis=1)
        plotted = by_axis["tracking error |x̃|\n[rad]"]["tail"]
        assert np.allclose(plotted[e_tail > 0], e_tail[e_tail > 0])
        assert set(by_axis["sliding variable |s|\n[kg·m²/s]"]) == {"cg momentum part h_rot"}
    finally:
        plt.close(fig)


@pytest.mark.parametrize("name", SHIPPED)
def test_fig2_labels_never_overlap_and_name_every_joint_and_thruster(name):
    model = build_model(load_vehicle(name))
    fig = vehicle_figure(model)
    try:
        renderer = fig.canvas.get_renderer()
        views = [ax for ax in fig.axes if ax.axison and ax.name == "rectilinear"]
        assert len(views) == 3
        for ax in views:
            texts = [t for t in ax.texts if t.get_text()]
            boxes = [t.get_window_extent(renderer) for t in texts]
            for i in range(len(boxes)):
                for j in range(i):
                    assert not boxes[i].overlaps(boxes[j]), (ax.get_title(), texts[i].get_text(), texts[j].get_text())
            joints, thrusters = set(), set()
            for t in texts:
                text = t.get_text()
                into = joints if text.startswith("J") else thrusters
                for part in text.lstrip("J").split(", "):
                    a, _, b = part.partition("-")
                    into.update(range(int(a), int(b or a) + 1))
            assert joints == set(range(1, model.vehicle.n + 1)), ax.get_title()
            assert thrusters == set(range(1, len(model.vehicle.thrusters) + 1)), ax.get_title()
        iso = next(ax for ax in fig.axes if ax.name == "3d")
        box = iso.get_position()  # drawn area; the cramped view of old took about 7 % of the figure
        assert box.width * box.height > 0.12, f"the isometric view takes {box.width * box.height:.0%} of the figure"
        for axis in (iso.xaxis, iso.yaxis, iso.zaxis):  # its tick labels clear of each other
            ticks = [t.get_window_extent(renderer) for t in axis.get_ticklabels() if t.get_text() and t.get_visible()]
            assert not any(a.overlaps(b) for k, a in enumerate(ticks) for b in ticks[:k]), name
        units_of(fig)
    finally:
        plt.close(fig)


def test_fig1_title_states_only_what_its_table_shows():
    cases = run_cases(angle=0.6, duration=2.0, hold=0.5)
    text = title(cases, 0.6, 2.0, 0.5)
    free = [c for c in cases if not c.fixed_base]
    dry = max(c.cg_displacement_no_fluid for c in free)
    bases = [c.reaction.base_displacement for c in free]
    assert f"the CG moved at most {dry:.2g} m" in text
    assert f"bases moved {min(bases):.2g}-{max(bases):.3g} m" in text
    assert dry < 1e-3 < min(bases)  # the statement is the momentum argument: the CG stays, the bases move
    assert "lighter" not in text  # the table does not order the bases' motion by their mass share


def test_body_sequence_has_its_axes(tmp_path):
    t = np.linspace(0, 1, 11)
    cols = {"time": t}
    for k, link in enumerate(("link0", "link1", "link2")):
        cols |= {f"plant.links.{link}.p[1]": k + 0.1 * t, f"plant.links.{link}.p[2]": 0 * t, f"plant.links.{link}.p[3]": t}
    (tmp_path / "results.csv").write_text(",".join(cols) + "\n" + "".join(
        ",".join(repr(float(v[i])) for v in cols.values()) + "\n" for i in range(len(t))))
    fig = body_sequence_figure(read_run(tmp_path))
    try:
        assert units_of(fig) == ["m", "m"]
        assert [ax.get_ylabel() for ax in fig.axes] == ["y east [m]", "z down [m]"]
    finally:
        plt.close(fig)


def test_the_viewers_thrust_arrows_have_heads(sim):
    run = read_run(sim)
    motion = motion_of(run, run_vehicle(run), fps=2.0)
    thrust = next(tr for tr in motion_json(motion)["traces"] if tr["name"].startswith("thrust"))
    k = len(motion.t) - 1
    pts = np.array(thrust["frames"][k], dtype=float).T  # points, NaN between segments
    segments = [pts[i:i + 2] for i in range(0, len(pts), 3)]
    active = int((np.abs(motion.thrust[k]) > 1e-9).sum())
    assert len(segments) == 5 * active  # a shaft and four barbs per working thruster
    for n in range(0, len(segments), 5):
        (tail, tip), barbs = segments[n], segments[n + 1:n + 5]
        for start, end in barbs:
            assert np.allclose(start, tip, atol=2e-3) and np.dot(end - tip, tip - tail) < 0  # back from the tip
    names = [tr["name"] for tr in motion_json(motion)["traces"]]
    assert "base link origin" in names and "end-effector" in names  # the body's two ends told apart


def test_plot_writes_an_index_of_its_figures(sim, tmp_path, capsys):
    folder = tmp_path / "run"
    shutil.copytree(sim, folder)
    summary = json.loads((folder / "summary.json").read_text())
    summary |= {"cg_error_after": 0.0123, "convergence_time_s": 2.0}
    (folder / "summary.json").write_text(json.dumps(summary))
    assert main(["plot", str(folder)]) == 0
    printed = capsys.readouterr().out.split()
    assert printed[-1] == str(folder / "figures.md")
    index = (folder / "figures.md").read_text()
    rows = [line for line in index.splitlines() if line.startswith("| [")]
    assert [re.match(r"\| \[([^\]]+)\]\(\1\) \| ([^|]+?) \|", r).groups() for r in rows] == [
        ("fig3_tasks.png", "Fig. 3"), ("fig4_actuators.png", "Fig. 4"), ("fig5_errors.png", "Fig. 5")]
    assert all((folder / p.split("/")[-1]).is_file() for p in printed)
    assert "within 12.3 mm of its reference after 2 s" in index  # the run's own numbers
