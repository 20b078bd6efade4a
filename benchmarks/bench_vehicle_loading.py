"""Benchmark of vehicle loading (issue #14 §6): ``load_vehicle`` on generated chains of N links
(aiauv-like cylinders, joints alternating pitch and yaw, seven thrusters on the base and one on every
tenth link), with the time split into reading and schema, building and the Assumption 1 check.
Loading should be linear in N: the last column (time per link) should stay flat as N grows.
Run: ``.venv/bin/python benchmarks/bench_vehicle_loading.py [N ...]`` (default 250 500 1000 2000 4000)."""

from __future__ import annotations

import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import tomli_w

from uvms.plant import load_vehicle
from uvms.plant import vehicle as vehicle_module


def chain(n_links: int) -> dict:
    """A vehicle document: a chain of n_links cylinders of 0.45 m, neutrally buoyant."""
    r, L, rho = 0.1, 0.45, 1025.0
    mass = rho * np.pi * r**2 * L
    links = [{"name": f"link{i}", "mass": mass, "cg": [L / 2, 0.0, 0.01], "inertia": "from-geometry",
              "volume": "from-geometry", "cb": [L / 2, 0.0, 0.0],
              "geometry": {"shape": "cylinder", "radius": r, "length": L, "origin": [0.0, 0.0, 0.0]},
              "added_mass": {"method": "strip-theory"}, "damping": {"method": "strip-theory"}}
             for i in range(n_links)]
    joints = [{"name": f"joint{i}", "parent": f"link{i - 1}", "child": f"link{i}",
               "axis": [0.0, 1.0, 0.0] if i % 2 else [0.0, 0.0, 1.0], "origin": [L, 0.0, 0.0],
               "limits": [-0.5, 0.5]} for i in range(1, n_links)]
    base = [("surge_port", [0.0, -0.08, 0.0], [1.0, 0.0, 0.0]), ("surge_stbd", [0.0, 0.08, 0.0], [1.0, 0.0, 0.0]),
            ("sway_aft", [0.05, 0.0, 0.0], [0.0, 1.0, 0.0]), ("sway_fwd", [0.4, 0.0, 0.0], [0.0, 1.0, 0.0]),
            ("heave_aft", [0.05, 0.08, 0.0], [0.0, 0.0, 1.0]), ("heave_mid", [0.2, 0.08, 0.0], [0.0, 0.0, 1.0]),
            ("heave_fwd", [0.4, -0.08, 0.0], [0.0, 0.0, 1.0])]
    thrusters = [{"name": name, "link": "link0", "position": p, "direction": d, "thrust_min": -40.0,
                  "thrust_max": 40.0} for name, p, d in base]
    thrusters += [{"name": f"tunnel{i}", "link": f"link{i}", "position": [L / 2, 0.0, 0.0],
                   "direction": [0.0, 0.0, 1.0], "thrust_min": -35.0, "thrust_max": 35.0}
                  for i in range(10, n_links, 10)]
    return {"format": "uvms-vehicle", "version": 1, "name": f"chain{n_links}", "base": "link0",
            "links": links, "joints": joints, "thrusters": thrusters}


def _timed(fn, *args):
    t0 = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - t0


def main(sizes: list[int]) -> None:
    print(f"vehicle loading, {platform.processor() or platform.machine()}, Python {platform.python_version()}")
    load_vehicle("aiauv")  # compile the kernels first
    print(f"{'links':>6s} {'read+schema s':>14s} {'build s':>8s} {'actuation s':>12s} {'total s':>8s} {'ms/link':>8s}")
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            path = Path(tmp) / f"chain{n}.toml"
            path.write_text(tomli_w.dumps(chain(n)))
            t0 = time.perf_counter()
            doc = vehicle_module._read_toml(path)
            vehicle_module.check_document(doc, vehicle_module._schema(), path.name, vehicle_module.VehicleError)
            t1 = time.perf_counter()
            v, _ = _timed(vehicle_module._build, doc, path.name)
            t2 = time.perf_counter()
            vehicle_module.check_actuation(v)
            t3 = time.perf_counter()
            _, total = _timed(load_vehicle, path)
            print(f"{n:6d} {t1 - t0:14.3f} {t2 - t1:8.3f} {t3 - t2:12.3f} {total:8.3f} {1e3 * total / n:8.3f}")


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [250, 500, 1000, 2000, 4000])
