"""Benchmark of the plant dynamics (issue #2): microseconds per call, side by side with Pinocchio.

Prints, measured in one run: M (CRBA), bias forces (RNEA with damping/restoring), forward
dynamics (ABA with added mass) of aiauv through the public API; Pinocchio's aba on the rigid
URDF; the ratio; and forward-dynamics time for synthetic chains of 4 to 64 links (it should grow
about linearly). Run: ``.venv/bin/python benchmarks/bench_dynamics.py``.
"""

from __future__ import annotations

import platform
import tempfile
import timeit
from pathlib import Path

import numpy as np

from uvms.plant import bias_forces, build_model, forward_dynamics, load_vehicle, mass_matrix, to_urdf
from uvms.plant.dynamics import rk4_interval


def per_call_us(fn, number: int = 2000, repeat: int = 7) -> float:
    fn()  # compile / warm up
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6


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


def main() -> None:
    rng = np.random.default_rng(0)
    vehicle = load_vehicle("aiauv")
    model = build_model(vehicle)
    n, m = model.n, model.m
    q = rng.normal(size=4)
    xi = np.concatenate([rng.normal(size=3), q / np.linalg.norm(q), rng.uniform(-1, 1, n)])
    zeta, u = 0.3 * rng.normal(size=6 + n), rng.normal(size=m + n)
    theta = xi[7:]
    print(f"machine: {platform.machine()}, {platform.processor() or platform.platform()}, python {platform.python_version()}")
    print("aiauv (n = 8, m = 9, with added mass), microseconds per call:")
    t_M = per_call_us(lambda: mass_matrix(model, theta))
    t_b = per_call_us(lambda: bias_forces(model, xi, zeta))
    t_fd = per_call_us(lambda: forward_dynamics(model, xi, zeta, u))
    x = np.concatenate([xi, zeta])
    cur = np.zeros(3)
    t_rk = per_call_us(lambda: rk4_interval(model.arrays, x, u[:m], u[m:], cur, 0.01, 3), number=500)
    print(f"  M (CRBA)                      {t_M:8.1f}")
    print(f"  bias forces (RNEA)            {t_b:8.1f}")
    print(f"  forward dynamics (ABA)        {t_fd:8.1f}")
    print(f"  plant interval 10 ms (3 RK4)  {t_rk:8.1f}   ({t_rk / 12:.1f} per derivative)")
    try:
        import pinocchio as pin
    except ImportError:
        print("  Pinocchio not installed (pip install pin): no side-by-side figure")
        pin = None
    if pin is not None:
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "aiauv.urdf"
            path.write_text(to_urdf(load_vehicle("aiauv-rigid")))
            pm = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
        pd = pm.createData()
        pq = np.concatenate([xi[0:3], xi[4:7], xi[3:4], theta])
        tau = np.concatenate([np.zeros(6), u[m:]])
        t_pin = per_call_us(lambda: pin.aba(pm, pd, pq, zeta, tau))
        print(f"  Pinocchio aba (rigid URDF)    {t_pin:8.1f}")
        print(f"  ratio ours / Pinocchio        {t_fd / t_pin:8.1f}   (target <= 10)")
    print("forward dynamics of synthetic chains (with added mass), microseconds per call:")
    base = None
    with tempfile.TemporaryDirectory() as tmp:
        for links in (4, 8, 16, 32, 64):
            path = Path(tmp) / f"chain{links}.toml"
            path.write_text(chain_toml(links))
            cm = build_model(load_vehicle(path))
            k = links - 1
            qq = rng.normal(size=4)
            cxi = np.concatenate([np.zeros(3), qq / np.linalg.norm(qq), rng.uniform(-0.5, 0.5, k)])
            czeta, cu = 0.3 * rng.normal(size=6 + k), rng.normal(size=6 + k)
            t = per_call_us(lambda: forward_dynamics(cm, cxi, czeta, cu), number=500)
            base = base or t / links
            print(f"  {links:3d} links  {t:8.1f}   ({t / links:.2f} per link, x{t / links / base:.2f} of the 4-link figure)")


if __name__ == "__main__":
    main()
