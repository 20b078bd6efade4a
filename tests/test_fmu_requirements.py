"""The packages each pythonfmu FMU declares (resources/uvms_fmu.json, checked by the loader on every
host) are exactly the packages its model imports (issue 19): a model run in a fresh Python imports no
distribution it does not declare (or that a declared one depends on), and every declared one is
imported. An undeclared import would fail on a clean host that installed only what the FMU declares
(numba's linear algebra needed scipy, undeclared: "scipy 0.16+ is required")."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import zipfile
from importlib import metadata
from pathlib import Path

import pytest

from uvms.fmus.build import build_fmus

_RUN = r'''
import json, sys
before = set(sys.modules)
import pythonfmu  # the FMU binary's own package (carried by pythonfmu's builder), not a requirement
from pythonfmu import Fmi2Slave
resources, module, name = sys.argv[1:4]
sys.path.insert(0, resources)
base = set(sys.modules)
model = __import__(module)
slave = getattr(model, name)(instance_name="probe", resources=resources, visible=False)
slave.setup_experiment(0.0, None, None)
slave.enter_initialization_mode()
slave.exit_initialization_mode()
for k in range(3):
    slave.do_step(k * 0.01, 0.01)
slave.terminate()
print(json.dumps(sorted({m.split(".")[0] for m in set(sys.modules) - base})))
'''


def _name(requirement: str) -> str:
    return re.sub(r"[-_.]+", "-", re.match(r"[A-Za-z0-9_.\-]+", requirement).group()).lower()


def _with_dependencies(names: set[str]) -> set[str]:
    """The distributions and, transitively, what they require, their extras included: a package's
    optional dependency (jsonschema's format checkers) is imported when present, and the package
    works without it."""
    todo, seen = list(names), set()
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        try:
            requires = metadata.requires(name) or []
        except metadata.PackageNotFoundError:
            continue
        todo += [_name(r) for r in requires]
    return seen


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return build_fmus("paper", out_dir=tmp_path_factory.mktemp("fmus"))


@pytest.mark.parametrize("kind", ["plant", "controller", "reference"])
def test_an_fmu_declares_exactly_the_packages_its_model_imports(fmus, kind, tmp_path):
    with zipfile.ZipFile(fmus[kind]) as z:
        z.extractall(tmp_path)
    resources = tmp_path / "resources"
    config = json.loads((resources / "uvms_fmu.json").read_text())
    declared = {_name(r) for r in config["requires"]}
    model = next(p.stem for p in resources.glob("*.py") if "_loader" not in p.stem and p.stem != "__init__")
    script = (resources / f"{model}.py").read_text()
    cls = re.search(r"^class (\w+)\(", script, re.M).group(1)
    done = subprocess.run([sys.executable, "-I", "-c", _RUN, str(resources), model, cls], capture_output=True,
                          text=True, timeout=900, env={"UVMS_COSIM_OWN_CODE": "1", "PATH": "/usr/bin:/bin"})
    assert done.returncode == 0, done.stderr[-3000:]
    imported = set(json.loads(done.stdout.splitlines()[-1]))
    distributions = metadata.packages_distributions()
    third = {_name(distributions[m][0]) for m in imported
             if m not in sys.stdlib_module_names and m in distributions and _name(distributions[m][0]) != "pythonfmu"}
    undeclared = third - _with_dependencies(declared)
    assert undeclared == set(), f"{kind}: imported, neither declared nor a dependency of a declared package: {undeclared}"
    assert declared - third == set(), f"{kind}: declared, not imported: {declared - third}"
