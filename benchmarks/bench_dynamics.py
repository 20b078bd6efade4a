"""Benchmark of the plant dynamics (issues #2, #13, #19): microseconds per call, side by side with Pinocchio.

Prints, measured in one run with the calls interleaved: forward dynamics with added mass (ABA, the
public ``forward_dynamics``) of aiauv against Pinocchio's ``aba`` on the rigid URDF, M (CRBA) against
``crba``, the bias forces (RNEA) against ``rnea``, and a 10 ms plant interval (``Plant.advance``: three
RK4 substeps, twelve evaluations of eq. (1b)); then both for synthetic chains of 4 to 64 links, with
the slope of a linear fit (microseconds per link) and the log-log slope (1 is linear).

Each figure is the minimum over many short repeats, interleaved across the calls: on a loaded machine
the minimum is what a quiet one measures, and the ratios are taken between figures of the same moment.
Run: ``.venv/bin/python benchmarks/bench_dynamics.py``.
"""

from __future__ import annotations

import platform
import tempfile
import timeit
from pathlib import Path

import numpy as np

from uvms.plant import Plant, bias_forces, build_model, forward_dynamics, load_vehicle, mass_matrix, to_urdf

TARGETS = {"fd": 1.2, "M": 1.2, "bias": 1.5}  # ratios to Pinocchio's aba, crba, rnea (issue #19)
TARGET_INTERVAL_US = 15.0  # on a machine whose Pinocchio aba takes AT_ABA_US
AT_ABA_US = 2.9


def minimum_us(calls: dict, repeats: int = 200, budget_s: float = 0.002) -> dict:
    """Microseconds per call of each zero-argument function: the minimum over ``repeats`` short timed
    batches (about ``budget_s`` each), the functions taking turns."""
    numbers = {}
    for name, fn in calls.items():
        fn()  # load the compiled kernels, warm up
        once = timeit.timeit(fn, number=5) / 5
        numbers[name] = max(1, int(budget_s / max(once, 1e-7)))
    best = dict.fromkeys(calls, np.inf)
    for _ in range(repeats):
        for name, fn in calls.items():
            best[name] = min(best[name], timeit.timeit(fn, number=numbers[name]) / numbers[name] * 1e6)
    return best


def chain_toml(n_links: int) -> str:
    """A uniform snake of n_links cylinders (radius 0.1 m, 0.5 m), 7 thrusters on the base."""
    parts = ['format = "uvms-vehicle"\nversion = 1\nname = "chain"\n']
    for i in range(n_links):
        parts.append(f"""[[links]]
name = "l{i}"
mass = {1025 * np.pi * 0.01 * 0.5!r}
cg = [0.25, 0.0, 0.01]
inertia = "from-geometry"
volume = "from-geometry"
geometry = {{ shape = "cylinder", radius = 0.1, length = 0.5 }}
added_mass = {{ method = "strip-theory" }}
damping = {{ method = "strip-theory" }}
""")
    for i in range(1, n_links):
        axis = "[0.0, 1.0, 0.0]" if i % 2 else "[0.0, 0.0, 1.0]"
        parts.append(f'[[joints]]\nname = "j{i}"\nparent = "l{i-1}"\nchild = "l{i}"\naxis = {axis}\norigin = [0.5, 0.0, 0.0]\n')
    for k, (pos, d) in enumerate([([0, 0.15, 0], [1, 0, 0]), ([0, -0.15, 0], [1, 0, 0]), ([0.1, 0, 0], [0, 1, 0]),
                                  ([0.4, 0, 0], [0, 1, 0]), ([0.1, 0.15, 0], [0, 0, 1]), ([0.4, 0, 0], [0, 0, 1]),
                                  ([0.4, -0.15, 0], [0, 0, 1])]):
        parts.append(f'[[thrusters]]\nname = "t{k}"\nlink = "l0"\nposition = {[float(x) for x in pos]}\n'
                     f'direction = {[float(x) for x in d]}\n')
    return "\n".join(parts)


def _state(model, rng):
    q = rng.normal(size=4)
    xi = np.concatenate([rng.normal(size=3), q / np.linalg.norm(q), rng.uniform(-0.5, 0.5, model.n)])
    return xi, 0.3 * rng.normal(size=6 + model.n), rng.normal(size=model.m + model.n)


def _interval(model, xi, zeta, u):
    plant = Plant(model)
    x = np.concatenate([xi, zeta])
    tau_thr, tau_joint = u[:model.m].copy(), u[model.m:].copy()

    def interval():
        plant.restore(x, 0.0)
        plant.advance(0.01, tau_thr, tau_joint, checked=True)
    return interval


def main() -> None:
    rng = np.random.default_rng(0)
    model = build_model(load_vehicle("aiauv"))
    n, m = model.n, model.m
    xi, zeta, u = _state(model, rng)
    theta = xi[7:]
    calls = {"fd": lambda: forward_dynamics(model, xi, zeta, u), "M": lambda: mass_matrix(model, theta),
             "bias": lambda: bias_forces(model, xi, zeta), "interval": _interval(model, xi, zeta, u)}
    try:
        import pinocchio as pin
    except ImportError:
        pin = None
    if pin is not None:
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "aiauv.urdf"
            path.write_text(to_urdf(load_vehicle("aiauv-rigid")))
            pm = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
        pd = pm.createData()
        pq = np.concatenate([xi[0:3], xi[4:7], xi[3:4], theta])
        tau = np.concatenate([np.zeros(6), u[m:]])
        zero = np.zeros(6 + n)
        calls |= {"pin_aba": lambda: pin.aba(pm, pd, pq, zeta, tau), "pin_crba": lambda: pin.crba(pm, pd, pq),
                  "pin_rnea": lambda: pin.rnea(pm, pd, pq, zeta, zero)}
    t = minimum_us(calls)
    print(f"machine: {platform.machine()}, {platform.processor() or platform.platform()}, python {platform.python_version()}")
    print("aiauv (n = 8, m = 9, with added mass, damping, restoring), microseconds per call from Python:")
    rows = [("forward dynamics (ABA)", "fd", "pin_aba"), ("M (CRBA)", "M", "pin_crba"),
            ("bias forces (RNEA)", "bias", "pin_rnea")]
    for label, ours, theirs in rows:
        line = f"  {label:34s} {t[ours]:7.2f}"
        if theirs in t:
            line += (f"   Pinocchio (rigid URDF) {t[theirs]:6.2f}   ratio {t[ours] / t[theirs]:5.2f}  "
                     f"target <= {TARGETS[ours]:g}")
        print(line)
    scaled = f"{TARGET_INTERVAL_US * t['pin_aba'] / AT_ABA_US:.1f}" if "pin_aba" in t else "n/a"
    print(f"  plant interval 10 ms (3 RK4 substeps) {t['interval']:7.1f}   ({t['interval'] / 12:.2f} per evaluation of "
          f"eq. (1b)); target <= {TARGET_INTERVAL_US:g} where aba takes {AT_ABA_US:g}, so <= {scaled} here"
          + (f"; {t['interval'] / t['pin_aba']:.1f} Pinocchio aba calls" if "pin_aba" in t else ""))
    print("synthetic chains (with added mass), microseconds per call:")
    links, fd, iv = [4, 8, 16, 32, 64], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for nl in links:
            path = Path(tmp) / f"chain{nl}.toml"
            path.write_text(chain_toml(nl))
            cm = build_model(load_vehicle(path))
            cxi, czeta, cu = _state(cm, rng)
            r = minimum_us({"fd": lambda: forward_dynamics(cm, cxi, czeta, cu),
                            "interval": _interval(cm, cxi, czeta, cu)}, repeats=60)
            fd.append(r["fd"])
            iv.append(r["interval"])
            print(f"  {nl:3d} links  forward dynamics {r['fd']:8.2f}   plant interval {r['interval']:8.1f}")
    for label, y in (("forward dynamics", np.array(fd)), ("plant interval", np.array(iv))):
        slope, intercept = np.polyfit(links, y, 1)
        worst = np.abs(intercept + slope * np.array(links) - y).max() / y.max()
        loglog = np.polyfit(np.log(links[2:]), np.log(y[2:]), 1)[0]
        print(f"  {label}: {slope:.3f} us per link + {intercept:.2f} us (linear fit, worst residual "
              f"{100 * worst:.1f}% of the largest); log-log slope over 16-64 links {loglog:.2f}")


if __name__ == "__main__":
    main()
