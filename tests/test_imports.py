"""No import cycle in the uvms package (issue #21): neither between its modules nor between its
subpackages, so that each layer (common <- plant, controller <- fmus <- orchestration.cosim <- run <- cli)
can be read, tested and carried (an FMU carries common, plant, controller and fmus) without the ones
above it. The graph is read from the sources: every import a module makes when it runs (at its top
or inside a function), not those under ``if TYPE_CHECKING:``."""

from __future__ import annotations

import ast
import graphlib
import os
import sys
from pathlib import Path

import pytest

import uvms.common
import uvms.controller
import uvms.fmus
import uvms.orchestration
import uvms.plant

ROOTS = {f"uvms.{p.__name__.split('.')[-1]}": Path(p.__file__).parent
         for p in (uvms.common, uvms.plant, uvms.controller, uvms.fmus, uvms.orchestration)}


def _modules() -> dict[str, Path]:
    found = {}
    for package, root in ROOTS.items():
        for path in root.rglob("*.py"):
            rel = path.relative_to(root).with_suffix("")
            if any(part.startswith(".") or part == "__pycache__" for part in rel.parts):
                continue
            parts = [*package.split("."), *rel.parts]
            if parts[-1] == "__init__":
                parts.pop()
            found[".".join(parts)] = path
    return found


MODULES = _modules()


def _type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(name: str, path: Path, unknown: list[str] | None = None) -> set[str]:
    """The uvms modules ``name`` imports when it runs; ``unknown`` gets the uvms modules it names
    that do not exist (a move that left an import behind)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()

    def resolve(target: str) -> None:  # the module itself, else the package that holds the name
        while target and target not in MODULES:
            target = target.rpartition(".")[0]
        if target and target != name:
            out.add(target)

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _type_checking(child):
                visit(ast.Module(body=child.orelse, type_ignores=[]))
                continue
            if isinstance(child, ast.Import):
                for alias in child.names:
                    if unknown is not None and alias.name.startswith("uvms.") and alias.name not in MODULES:
                        unknown.append(f"{name}: {alias.name}")
                    resolve(alias.name)
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    base = package.split(".")
                    base = base[:len(base) - (child.level - 1)]
                    module = ".".join(base + ([child.module] if child.module else []))
                else:
                    module = child.module or ""
                if unknown is not None and module.startswith("uvms.") and module not in MODULES:
                    unknown.append(f"{name}: {module}")  # (a relative import too, resolved)
                for alias in child.names:  # ``from uvms.plant import vehicle``: the module vehicle
                    resolve(f"{module}.{alias.name}" if f"{module}.{alias.name}" in MODULES else module)
            visit(child)

    visit(ast.parse(path.read_text(), str(path)))
    return out


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    try:
        tuple(graphlib.TopologicalSorter(graph).static_order())
    except graphlib.CycleError as exc:
        return exc.args[1]
    return None


def _subpackage(module: str) -> str:
    """The subpackage a module belongs to: uvms.plant, uvms.orchestration.cosim, uvms.orchestration.run ..."""
    parts = module.split(".")
    if parts[1] == "orchestration" and len(parts) > 2 and f"uvms.orchestration.{parts[2]}" in MODULES \
            and MODULES[f"uvms.orchestration.{parts[2]}"].name == "__init__.py":
        return ".".join(parts[:3])
    return ".".join(parts[:2])


def test_the_graph_is_read_from_every_module():
    # the reader sees the imports it must (else the tests below pass on an empty graph)
    assert len(MODULES) > 80
    assert "uvms.plant.kinematics" in GRAPH["uvms.plant.actuation"]
    assert "uvms.orchestration.cosim.results" in GRAPH["uvms.orchestration.run.simulate"]  # (relative, ..)
    assert "uvms.orchestration.cli.commands" in GRAPH["uvms.orchestration.cli"]
    assert "uvms.plant.vehicle" not in GRAPH["uvms.plant.model"]  # (under TYPE_CHECKING only)
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) is not None  # the check finds a cycle


def test_every_uvms_module_imported_exists():
    unknown: list[str] = []
    for name, path in MODULES.items():
        _imports(name, path, unknown)
    assert not unknown, f"imports of modules that do not exist: {unknown}"


def test_no_module_of_uvms_imports_itself_through_others():
    cycle = _cycle(GRAPH)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_no_subpackage_of_uvms_depends_on_itself_through_others():
    packages: dict[str, set[str]] = {}
    for module, imported in GRAPH.items():
        own = _subpackage(module)
        packages.setdefault(own, set()).update(p for p in map(_subpackage, imported) if p != own)
    cycle = _cycle(packages)
    assert cycle is None, "subpackage cycle: " + " -> ".join(cycle)


@pytest.mark.parametrize("package", ["uvms.common", "uvms.orchestration.cosim"])
def test_the_lower_layers_import_nothing_above_them(package):
    """common imports only the standard library; the FMI engine (cosim) nothing of the plant, the
    controller, the FMUs, the run or the CLI (issue #21)."""
    allowed = {"uvms.common": ("uvms.common",),
               "uvms.orchestration.cosim": ("uvms.common", "uvms.orchestration.cosim")}[package]
    for module, imported in GRAPH.items():
        if _subpackage(module) == package:
            above = sorted(m for m in imported if not m.startswith(allowed))
            assert not above, f"{module} imports {above}"


def test_common_imports_only_the_standard_library():
    """common is carried by every FMU and loaded first (the compiled core's loader among it): outside
    uvms it may import only the standard library (numpy arrays reach it, numpy does not)."""
    for module, path in MODULES.items():
        if _subpackage(module) != "uvms.common":
            continue
        tree = ast.parse(path.read_text(), str(path))
        guarded = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If) and _type_checking(node)
                   for child in node.body for n in ast.walk(child)}
        for node in ast.walk(tree):
            if id(node) in guarded:
                continue
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                names = [node.module or ""]
            else:
                continue
            foreign = [n for n in names if n.split(".")[0] not in (*sys.stdlib_module_names, "uvms")]
            assert not foreign, f"{module} imports {foreign}"


def test_one_loader_of_the_compiled_core():
    """The FMI engine's loader (uvms.common.ccore, found by path) and the plant's are one: the same
    library, loaded once per process."""
    from uvms.common import ccore
    from uvms.plant import ccore as plant_ccore
    assert ccore.library_path().parent == ROOTS["uvms.plant"].resolve() or ccore.LIBRARY_ENV in os.environ
    assert plant_ccore.lib() is ccore.lib()
    assert "uvms.plant.ccore" not in GRAPH["uvms.orchestration.cosim.batch"]
