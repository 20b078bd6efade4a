"""The model code an FMU carries: this project's ``uvms`` package as it is at build time.

An FMU must not borrow its model from the checkout it was built in (editing or deleting the
checkout would change or break it). Each FMU therefore carries the subpackages its model needs
(``uvms.plant``, ``uvms.controller`` and the run-time modules of ``uvms.fmus``), with the compiled
core built for this platform (``plant/_core*.so``: nothing is compiled at run time), in
``resources/code/<package>``, and ``uvms.fmus.loader`` imports them from there at run time.

The carried package is named ``uvms_<content hash>``: all FMUs of a process share one interpreter,
and the host may have its own ``uvms`` imported (this project's CLI does) or FMUs built from other
versions loaded; under its own name, each version of the code is imported once, apart from the
others, and two FMUs of the same code share it (and its compiled core). The rename is textual:
every ``uvms.<subpackage>`` in the carried sources (imports, ``importlib.resources`` anchors)
becomes ``<package>.<subpackage>``; the build refuses code whose imports reach outside what is
carried. The third-party packages the carried code imports become the FMU's runtime requirements,
with the version ranges this project declares for them.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib.metadata
import importlib.util
import marshal
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

from uvms.plant.errors import UvmsError

from .loader import SUBPACKAGES, code_files, package_name

_REFERENCE = re.compile(rb"\buvms\.(" + b"|".join(s.encode() for s in (*SUBPACKAGES, "orchestration")) + rb")\b")


@dataclass(frozen=True)
class CarriedCode:
    """The files of the carried package (path inside it -> content, renamed) and what they need."""

    package: str
    files: dict[str, bytes]
    sources: dict[str, Path] = field(default_factory=dict)  # module name (uvms.x.y) -> source file

    @property
    def manifest(self) -> dict[str, str]:
        """Path inside the package -> sha256 of its content, as the loader checks the extracted code."""
        return {name: hashlib.sha256(data).hexdigest() for name, data in sorted(self.files.items())}

    def bytecode(self) -> dict[str, bytes]:
        """The FMU archive's entries of the carried modules' compiled Python (``_bytecode``)."""
        return {f"resources/code/{self.package}/{name}": data for name, data in sorted(self.files.items())
                if name.endswith(".pyc")}

    def write(self, folder: Path) -> Path:
        """Write the package into ``folder``; returns its root."""
        root = folder / self.package
        for name, data in sorted(self.files.items()):
            path = root / name
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)
        return root

    def requirements(self, entry: str, carried_by_builder: set[str] = frozenset({"pythonfmu"})
                     ) -> tuple[list[str], dict[str, str]]:
        """The runtime requirements (``numpy>=1.26``, ...) of the modules ``entry`` (``uvms.fmus.plant_fmu``)
        imports, directly or not, and the import name of each distribution; the distributions the FMU
        builder puts into every FMU (pythonfmu's FmuBuilder: pythonfmu) are not requirements."""
        seen, todo, third = set(), [entry], set()
        while todo:
            name = todo.pop()
            if name in seen or name not in self.sources:
                continue
            seen.add(name)
            for imported in _imports(self.sources[name], name, self.sources[name].stat().st_mtime_ns):
                if imported.split(".")[0] == "uvms":
                    if imported.startswith("uvms.orchestration"):
                        raise UvmsError(f"build: {self.sources[name]} imports {imported}: code an FMU carries "
                                        f"must not depend on the orchestration (it is not carried)")
                    parts = imported.split(".")
                    todo += [".".join(parts[:k]) for k in range(2, len(parts) + 1)]
                elif imported.split(".")[0] not in sys.stdlib_module_names and imported != "__future__":
                    third.add(imported.split(".")[0])
        declared = _declared_requirements()
        requires, modules = [], {}
        for module in sorted(third):
            dist = _distribution(module)
            if dist in carried_by_builder:
                continue
            key = _canonical(dist)
            if key not in declared:
                raise UvmsError(f"build: the carried code imports {module} ({dist}), which is not a dependency "
                                f"declared in pyproject.toml: declare it there")
            requires.append(declared[key])
            modules[_requirement_name(declared[key])] = module
        return requires, modules


def collect() -> CarriedCode:
    """The carried package for the sources of this checkout (the ``uvms`` package importable here)."""
    roots = {}
    for sub in SUBPACKAGES:
        spec = importlib.util.find_spec(f"uvms.{sub}")
        if spec is None or not spec.submodule_search_locations:
            raise UvmsError(f"build: the package uvms.{sub} cannot be found")
        roots[sub] = Path(list(spec.submodule_search_locations)[0])
    paths = code_files(roots)
    originals = {name: path.read_bytes() for name, path in paths.items()}
    sources = {".".join(("uvms", *Path(name).with_suffix("").parts)).removesuffix(".__init__"): path
               for name, path in paths.items() if name.endswith(".py")}
    package = package_name(originals)
    files = {name: _REFERENCE.sub(package.encode() + rb".\1", data) if name.endswith(".py") else data
             for name, data in originals.items()}
    files["__init__.py"] = b'"""The uvms package of uvms-cosim, as an FMU carries it (see uvms.fmus.carry)."""\n'
    files.update(_bytecode(package, files))
    return CarriedCode(package, files, sources)


def _bytecode(package: str, files: dict[str, bytes]) -> dict[str, bytes]:
    """The carried modules compiled for this Python (``__pycache__/<module>.<tag>.pyc``, PEP 552
    unchecked-hash pycs: valid wherever the FMU is extracted, whatever the files' dates), so that the
    first load on a machine compiles nothing (compiling the sources was half of a first
    fmi2Instantiate). Another Python ignores them and compiles the sources."""
    tag = sys.implementation.cache_tag
    if tag is None:
        return {}
    flags = (0b01).to_bytes(4, "little")  # hash-based, not checked against the source
    compiled = {}
    for name, data in files.items():
        if name.endswith(".py"):
            path = Path(name)
            code = compile(data, f"{package}/{name}", "exec", dont_inherit=True)
            pyc = importlib.util.MAGIC_NUMBER + flags + importlib.util.source_hash(data) + marshal.dumps(code)
            compiled[(path.parent / "__pycache__" / f"{path.stem}.{tag}.pyc").as_posix()] = pyc
    return compiled


def _distribution(module: str) -> str:
    """The distribution that provides the top-level module ``module`` (mostly of the same name)."""
    try:
        importlib.metadata.distribution(module)
        return module
    except importlib.metadata.PackageNotFoundError:
        return (_all_distributions().get(module) or [module])[0]


@functools.lru_cache(maxsize=1)
def _all_distributions() -> dict[str, list[str]]:
    return importlib.metadata.packages_distributions()  # slow: it reads every installed RECORD


@functools.lru_cache(maxsize=512)
def _imports(path: Path, module: str, mtime_ns: int) -> frozenset[str]:
    """The absolute names of the modules a source file imports (anywhere in it)."""
    tree = ast.parse(path.read_bytes(), str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            found.add(name)
            found.update(f"{name}.{alias.name}" for alias in node.names)  # submodules imported by name
    return frozenset(n for n in found if n)


def _canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _requirement_name(requirement: str) -> str:
    return re.match(r"[A-Za-z0-9_.\-]+", requirement).group()


def _declared_requirements() -> dict[str, str]:
    """This project's declared runtime dependencies: canonical name -> requirement (no extras, no markers)."""
    try:
        lines = importlib.metadata.requires("uvms-cosim") or []
    except importlib.metadata.PackageNotFoundError:
        raise UvmsError("build: uvms-cosim is not installed in this Python (pip install -e .): its declared "
                        "dependencies give the FMUs' runtime requirements") from None
    declared = {}
    for line in lines:
        if ";" in line:  # an extra (test, bench) or a platform marker: not a runtime need of the model
            continue
        name = _requirement_name(line)
        declared[_canonical(name)] = re.sub(r"\[[^]]*\]", "", line).replace(" ", "")
    return declared
