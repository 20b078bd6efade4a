"""Growth of the controller update's cost with the number of joints n and of tasks q (issue #13).

Synthetic snakes (a chain of n + 1 cylinders, 7 thrusters on the base) under a CG/momentum task,
frame-position tasks spread along the chain and the remaining joints as a joint-angle task:
n = 4..32 joints at q = 3 tasks (CG, tip position, joints), and q = 2..8 tasks at n = 32. Prints the
median microseconds per update (and its compiled stages) and the slopes on a log-log scale: the
fitted one and that of the last step (where the fixed cost of the call weighs least); saves the plot
as controller-growth.png in ``--out`` (default results/bench). Run:
``.venv/bin/python benchmarks/bench_controller_growth.py``.
"""

from __future__ import annotations

import argparse
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from uvms.controller.control_law import TaskGains, TaskReference
from uvms.controller.controller import TaskPriorityController
from uvms.controller.tasks import CGMomentumTask, FramePositionTask, JointAnglesTask
from uvms.controller.terms import configuration_terms
from uvms.plant import build_model, load_vehicle

THRUSTERS = [([0, 0.15, 0], [1, 0, 0]), ([0, -0.15, 0], [1, 0, 0]), ([0.1, 0, 0], [0, 1, 0]), ([0.4, 0, 0], [0, 1, 0]),
             ([0.1, 0.15, 0], [0, 0, 1]), ([0.4, 0, 0], [0, 0, 1]), ([0.4, -0.15, 0], [0, 0, 1])]


def snake(n: int) -> str:
    """A vehicle file: n + 1 cylinders (radius 0.1 m, 0.5 m) joined by pitch and yaw joints in turn."""
    parts = [f'format = "uvms-vehicle"\nversion = 1\nname = "snake{n}"\n']
    for i in range(n + 1):
        parts.append(f'[[links]]\nname = "l{i}"\nmass = {1025 * np.pi * 0.01 * 0.5!r}\ncg = [0.25, 0.0, 0.01]\n'
                     'inertia = "from-geometry"\nvolume = "from-geometry"\n'
                     'geometry = { shape = "cylinder", radius = 0.1, length = 0.5 }\n'
                     'damping = { method = "strip-theory" }\n')
    for i in range(1, n + 1):
        axis = "[0.0, 1.0, 0.0]" if i % 2 else "[0.0, 0.0, 1.0]"
        parts.append(f'[[joints]]\nname = "j{i}"\nparent = "l{i - 1}"\nchild = "l{i}"\naxis = {axis}\n'
                     'origin = [0.5, 0.0, 0.0]\n')
    for k, (pos, d) in enumerate(THRUSTERS):
        parts.append(f'[[thrusters]]\nname = "t{k}"\nlink = "l0"\nposition = {[float(x) for x in pos]}\n'
                     f'direction = {[float(x) for x in d]}\n')
    return "\n".join(parts)


def stack(model, q: int) -> list:
    """CG/momentum, q - 2 frame positions at links spread from the tip down to the middle, each moved
    by the three joints before it, and the other joints as one joint-angle task."""
    n = model.n
    tasks = [CGMomentumTask("cg")]
    links = np.linspace(n, n // 2, q - 2).round().astype(int) if q > 2 else np.zeros(0, int)
    if q > 2 and (links.min() < 4 or (q > 3 and np.diff(-links).min() < 3) or n - 3 * (q - 2) < 1):
        raise ValueError(f"{q} tasks do not fit n = {n} joints")
    tasks += [FramePositionTask(f"p{k}", frame=f"l{i}", model=model) for k, i in enumerate(links)]
    moving = {j for i in links for j in (i - 4, i - 3, i - 2)}  # joints j{i-3} .. j{i-1}, 0-based
    tasks.append(JointAnglesTask("joints", joints=tuple(j for j in range(n) if j not in moving), model=model))
    return tasks


def controller(model, tasks) -> TaskPriorityController:
    gains = [TaskGains(np.eye(3), 10 * np.eye(3), 20 * np.eye(3), np.eye(3))]
    gains += [TaskGains(np.eye(t.dim), 10 * np.eye(t.dim), 20 * np.eye(t.dim)) for t in tasks[1:]]
    return TaskPriorityController(model, tasks, gains)


def state(model, tasks, rng):
    """A random, well-conditioned state and references at it (fixed seed)."""
    for _ in range(100):
        theta = rng.uniform(-0.6, 0.6, model.n)
        qq = rng.normal(size=4)
        xi = np.concatenate([rng.normal(size=3), qq / np.linalg.norm(qq), theta])
        s = configuration_terms(model, xi)
        J = np.vstack([t.jacobian(s) for t in tasks])
        sv = np.linalg.svd(J, compute_uv=False)
        if sv[-1] > 1e-3 * sv[0]:
            break
    zeta = 0.2 * rng.normal(size=model.dof)
    refs = [TaskReference(t.value(s), 0.1 * rng.normal(size=t.dim), np.zeros(t.dim)) for t in tasks]
    refs[0] = TaskReference(refs[0].x, np.r_[0.1 * rng.normal(size=3), np.zeros(3)], np.zeros(6))
    return xi, zeta, refs


def per_update_us(ctrl, xi, zeta, refs, repeats: int) -> dict[str, float]:
    ctrl.update(xi, zeta, refs)
    wall, stages = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = ctrl.update(xi, zeta, refs)
        wall.append(time.perf_counter() - t0)
        stages.append(out.timings["hierarchy"] + out.timings["law"] + out.timings["allocation"])
    return {"total": float(np.median(wall)) * 1e6, "compiled": float(np.median(stages)) * 1e6}


def slopes(x, y) -> tuple[float, float]:
    """Fitted log-log slope over all points, and that of the last step."""
    lx, ly = np.log(np.asarray(x, float)), np.log(np.asarray(y, float))
    return float(np.polyfit(lx, ly, 1)[0]), float((ly[-1] - ly[-2]) / (lx[-1] - lx[-2]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("results/bench"), help="folder of the plot")
    ap.add_argument("--repeats", type=int, default=200)
    args = ap.parse_args()
    rng = np.random.default_rng(13)
    joints, tasks_q = [4, 6, 8, 12, 16, 24, 32], [2, 3, 4, 5, 6, 7, 8]
    models = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in sorted(set(joints + [32])):
            path = Path(tmp) / f"snake{n}.toml"
            path.write_text(snake(n))
            models[n] = build_model(load_vehicle(path), added_mass=False)  # Assumption 4: a rigid model
    print(f"machine: {platform.machine()}, {platform.processor() or platform.platform()}, python {platform.python_version()}")
    print(f"controller update, synthetic snakes (7 base thrusters), median of {args.repeats} updates; microseconds")
    rows = {}
    for label, sweep in (("n", [(n, 3) for n in joints]), ("q", [(32, q) for q in tasks_q])):
        res = []
        for n, q in sweep:
            model = models[n]
            tasks = stack(model, q)
            r = per_update_us(controller(model, tasks), *state(model, tasks, rng), args.repeats)
            res.append(r)
            print(f"  n = {n:2d} joints (N = {n + 6:2d}), q = {q} tasks: total {r['total']:8.1f}   "
                  f"compiled stages {r['compiled']:8.1f}")
        xs = [n for n, _ in sweep] if label == "n" else [q for _, q in sweep]
        rows[label] = (xs, res)
        for key in ("total", "compiled"):
            fit, last = slopes(xs, [r[key] for r in res])
            print(f"  slope over {label} ({'q = 3' if label == 'n' else 'n = 32'}), {key}: fitted {fit:.2f}, "
                  f"last step {last:.2f}")
    plot(rows, args.out / "controller-growth.png")


def plot(rows: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter, ScalarFormatter
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, label, title in ((axes[0], "n", "joints n (q = 3 tasks)"), (axes[1], "q", "tasks q (n = 32 joints)")):
        xs, res = rows[label]
        for key, style in (("total", "o-"), ("compiled", "s--")):
            ys = [r[key] for r in res]
            ax.loglog(xs, ys, style, label=f"{key} (slope {slopes(xs, ys)[0]:.2f})")
        ax.set_xticks(xs, [str(x) for x in xs], minor=False)
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.yaxis.set_major_formatter(ScalarFormatter())
        ax.yaxis.set_minor_formatter(ScalarFormatter())
        ax.set_xlabel(title)
        ax.set_ylabel("µs per update")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.suptitle("controller update cost, synthetic snakes")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print(f"plot: {path}")


if __name__ == "__main__":
    main()
