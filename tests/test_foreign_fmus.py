"""The foreign FMUs of tests/foreign_fmus.py (FMI 1.0, 2.0, 3.0, not made by this project) and
their system files: compliance (fmpy.validate_fmu), each FMU alone in fmpy.simulate_fmu against the
analytic answer, the closed loop driven through fmpy's own slave classes against the recurrences
of ``foreign_fmus.expected``, the SSP/OSP files, and libcosim on the OSP files."""

from __future__ import annotations

import ctypes
import importlib.util
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException, FMU1Slave
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))

import foreign_fmus as ff  # noqa: E402

FMUS = ["fmi1_integrator", "fmi2_gain", "fmi3_template"]


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    return ff.build_foreign_fmus(tmp_path_factory.mktemp("foreign"))


def test_build_writes_the_fmus_and_system_files_deterministically(built, tmp_path):
    again = ff.build_foreign_fmus(tmp_path)
    assert set(again) == set(built)
    for key, path in built.items():
        assert path.is_file(), key
        assert again[key].read_bytes() == path.read_bytes(), f"{key}: not reproducible"
    platforms = {"fmi1_integrator": "binaries/linux64/integrator1.so", "fmi2_gain": "binaries/linux64/gain2.so",
                 "fmi3_template": "binaries/x86_64-linux/model.so"}
    for key, binary in platforms.items():
        with zipfile.ZipFile(built[key]) as zf:
            assert binary in zf.namelist(), (key, zf.namelist())
            assert "modelDescription.xml" in zf.namelist()


@pytest.mark.parametrize("key", FMUS)
def test_validate_fmu_reports_no_problem(built, key):
    assert validate_fmu(str(built[key])) == []
    md = read_model_description(str(built[key]))
    assert md.fmiVersion == {"fmi1_integrator": "1.0", "fmi2_gain": "2.0", "fmi3_template": "3.0"}[key]
    assert md.coSimulation is not None


def _constant(name: str, value: float, stop: float) -> np.ndarray:
    return np.array([(0.0, value), (stop, value)], dtype=[("time", np.float64), (name, np.float64)])


def test_fmpy_simulates_the_fmi1_integrator_alone_exactly(built):
    r = simulate_fmu(str(built["fmi1_integrator"]), start_values={"x_start": 2.0}, input=_constant("u", 0.5, 1.0),
                     stop_time=1.0, output_interval=0.1, output=["x"])
    assert len(r) == 11 and abs(r["time"][-1] - 1.0) < 1e-12
    assert np.abs(r["x"] - (2.0 + 0.5 * r["time"])).max() < 1e-12  # x = x_start + u t


def test_fmpy_simulates_the_fmi2_gain_alone_exactly(built):
    r = simulate_fmu(str(built["fmi2_gain"]), start_values={"k": -0.5}, input=_constant("u", 3.0, 1.0),
                     stop_time=1.0, output_interval=0.1, output=["y"])
    assert len(r) == 11
    assert np.abs(r["y"] - (-1.5)).max() < 1e-12  # y = k u, from t = 0 (direct feedthrough)


def test_fmpy_simulates_the_fmi3_template_alone_exactly(built):
    r = simulate_fmu(str(built["fmi3_template"]), start_values={"p0": 0.75}, input=_constant("u0", 2.0, 1.0),
                     stop_time=1.0, output_interval=0.1, output=["y0", "x0"])
    assert len(r) == 11
    assert np.abs(r["y0"] - 1.5).max() < 1e-12  # y0 = p0 u0
    assert np.abs(r["x0"] - 2.0 * r["time"]).max() < 1e-12  # x0 = integral of u0


# ------------------------------------------------------------------------------------------------
# the loop, driven through fmpy's slave classes (a minimal master, to pin the recurrences down)
# ------------------------------------------------------------------------------------------------

# fmpy 0.3.32 declares fmi1InitializeSlave, fmi1DoStep (and the other FMI 1.0 co-simulation calls
# that return a status) with restype fmi1String (c_char_p): their status is never checked, and a
# non-zero status is read as a string pointer, which crashes the process. Restore the checks.
FMI1_STATUS_FUNCTIONS = ["fmi1InitializeSlave", "fmi1DoStep", "fmi1CancelStep", "fmi1SetRealInputDerivatives",
                         "fmi1GetRealOutputDerivatives", "fmi1GetStatus", "fmi1GetRealStatus",
                         "fmi1GetIntegerStatus", "fmi1GetBooleanStatus", "fmi1GetStringStatus"]


class Slave:
    """One FMU instance through fmpy's FMU1Slave / FMU2Slave / FMU3Slave."""

    def __init__(self, path: Path, name: str):
        self.md = read_model_description(str(path))
        self.version = self.md.fmiVersion
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        cls = {"1.0": FMU1Slave, "2.0": FMU2Slave, "3.0": FMU3Slave}[self.version]
        self.fmu = cls(guid=self.md.guid, unzipDirectory=extract(str(path)),
                       modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        if self.version == "1.0":
            for f in FMI1_STATUS_FUNCTIONS:
                self.fmu._functions[f].restype = ctypes.c_int
        self.fmu.instantiate()

    def start(self, parameters: dict[str, float], t0: float, stop: float) -> None:
        """Set the parameters and enter initialisation (FMI 1.0: set, then initialise at once)."""
        names = list(parameters)
        if self.version == "1.0":
            self.set(names, list(parameters.values()))
            self.fmu.initialize(tStart=t0, stopTime=stop)
        elif self.version == "2.0":
            self.fmu.setupExperiment(startTime=t0, stopTime=stop)
            self.fmu.enterInitializationMode()
            self.set(names, list(parameters.values()))
        else:
            self.fmu.enterInitializationMode(startTime=t0, stopTime=stop)
            self.set(names, list(parameters.values()))

    def running(self) -> None:
        if self.version != "1.0":
            self.fmu.exitInitializationMode()

    def get(self, name: str) -> float:
        vr = [self.vr[name]]
        return (self.fmu.getFloat64(vr) if self.version == "3.0" else self.fmu.getReal(vr))[0]

    def set(self, names, values) -> None:
        vr = [self.vr[n] for n in ([names] if isinstance(names, str) else names)]
        values = [values] if np.isscalar(values) else list(values)
        (self.fmu.setFloat64 if self.version == "3.0" else self.fmu.setReal)(vr, values)

    def step(self, t: float, h: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def run_loop(built, algorithm: str, transform: bool, n_steps: int = 20, h: float = ff.STEP) -> dict[str, np.ndarray]:
    a, b = (ff.FACTOR, ff.OFFSET) if transform else (1.0, 0.0)
    s = {name: Slave(built[name], name) for name in FMUS}
    it, gain, tmpl = s["fmi1_integrator"], s["fmi2_gain"], s["fmi3_template"]
    try:
        for name, slave in s.items():
            slave.start(ff.PARAMETERS[name], 0.0, n_steps * h)
        # initial values through the feedthrough chain integrator -> gain -> template
        gain.set("u", it.get("x"))
        tmpl.set("u0", a * gain.get("y") + b)
        it.set("u", tmpl.get("y0"))
        for slave in s.values():
            slave.running()
        X, G, T = [it.get("x")], [gain.get("y")], [tmpl.get("y0")]
        held = X[0]
        for n in range(n_steps):
            t = n * h
            if algorithm == "jacobi":  # every component from t_n with the outputs of t_n
                it.set("u", T[-1])
                gain.set("u", X[-1])
                tmpl.set("u0", a * G[-1] + b)
                for slave in s.values():
                    slave.step(t, h)
                X.append(it.get("x"))
                G.append(gain.get("y"))
                T.append(tmpl.get("y0"))
            elif algorithm == "gauss-seidel":  # integrator, gain, template, each with the new outputs
                it.set("u", T[-1])
                it.step(t, h)
                X.append(it.get("x"))
                gain.set("u", X[-1])
                gain.step(t, h)
                G.append(gain.get("y"))
                tmpl.set("u0", a * G[-1] + b)
                tmpl.step(t, h)
                T.append(tmpl.get("y0"))
            else:  # multirate, libcosim's rules: the integrator steps 2h at even n, exchanges at even n
                if n % 2 == 0:
                    held = X[-1]
                    it.set("u", T[-1])
                    it.step(t, 2 * h)
                gain.set("u", held)
                tmpl.set("u0", a * G[-1] + b)
                gain.step(t, h)
                tmpl.step(t, h)
                X.append(it.get("x") if n % 2 == 1 else held)
                G.append(gain.get("y"))
                T.append(tmpl.get("y0"))
    finally:
        for slave in s.values():
            slave.close()
    return {"fmi1_integrator.x": np.array(X), "fmi2_gain.y": np.array(G), "fmi3_template.y0": np.array(T)}


@pytest.mark.parametrize("transform", [True, False], ids=["transformed", "plain"])
@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel", "multirate"])
def test_the_loop_through_fmpys_slaves_follows_the_recurrence(built, algorithm, transform):
    got = run_loop(built, algorithm, transform)
    want = ff.expected(algorithm, transform=transform)
    for key, values in got.items():
        assert np.abs(values - want[key]).max() < 1e-12, (key, values, want[key])
    if not transform and algorithm != "multirate":  # sanity: the loop x' = p0 k x decays
        assert 0 < want["fmi1_integrator.x"][-1] < ff.X_START


def test_the_recurrences_are_what_the_readme_says():
    h, pk = ff.STEP, ff.P0 * ff.K
    j = ff.expected("jacobi", transform=False)["fmi1_integrator.x"]
    ext = np.concatenate([[ff.X_START, ff.X_START], j])  # X_{-2} = X_{-1} = X_0
    assert np.allclose(j[1:], j[:-1] + h * pk * ext[:-3], atol=1e-14, rtol=0)
    g = ff.expected("gauss-seidel", transform=True)["fmi1_integrator.x"]
    assert np.allclose(g[1:], (1 + h * ff.P0 * ff.FACTOR * ff.K) * g[:-1] + h * ff.P0 * ff.OFFSET, atol=1e-14, rtol=0)
    m = ff.expected("multirate", transform=True)["fmi1_integrator.x"][::2]
    ext = np.concatenate([[ff.X_START], m])
    assert np.allclose(m[1:], m[:-1] + 2 * h * ff.P0 * (ff.FACTOR * ff.K * ext[:-2] + ff.OFFSET), atol=1e-14, rtol=0)


@pytest.mark.parametrize("key", FMUS)
def test_a_step_from_the_wrong_time_or_of_no_length_is_an_error(built, key):
    s = Slave(built[key], key)
    try:
        s.start({}, 0.0, 1.0)
        s.running()
        s.step(0.0, 0.1)
        with pytest.raises(FMICallException):
            s.step(0.5, 0.1)  # the FMU is at t = 0.1
        with pytest.raises(FMICallException):
            s.step(0.1, 0.0)
        s.step(0.1, 0.1)
    finally:
        s.close()


# ------------------------------------------------------------------------------------------------
# system files
# ------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("key", ["ssd", "ssd_plain"])
def test_the_ssd_files_are_valid_ssp_1_0_with_the_bindings_and_one_transformation(built, key):
    from fmpy.ssp.ssd import handle_system, ns, validate_tree
    from lxml import etree

    root = etree.parse(str(built[key])).getroot()
    validate_tree(root, "SystemStructureDescription.xsd")
    system = handle_system(root.find("ssd:System", namespaces=ns), filename=str(built[key]))
    assert {e.name: e.source for e in system.elements} == ff.COMPONENTS
    for e in system.elements:
        values = {p.name: float(p.value) for b in e.parameterBindings for ps in b.parameterValues for p in ps.parameters}
        assert values == ff.PARAMETERS[e.name]
        assert [(c.name, c.kind) for c in e.connectors] == ff.CONNECTORS[e.name]
    assert [(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in system.connections] == \
        [c[:4] for c in ff.CONNECTIONS]
    # fmpy 0.3.32 looks for ssd:LinearTransformation, the schema puts it in ssc: read it with lxml
    transforms = [(c.get("startElement"), c.get("endElement"), dict(lt.attrib))
                  for c in root.iterfind("ssd:System/ssd:Connections/ssd:Connection", namespaces=ns)
                  for lt in c.iterfind("ssc:LinearTransformation", namespaces=ns)]
    if key == "ssd":
        assert transforms == [("fmi2_gain", "fmi3_template", {"factor": "2.0", "offset": "0.5"})]
    else:
        assert transforms == []


@pytest.mark.parametrize("key", ["osp", "osp_multirate", "osp_plain", "osp_plain_multirate"])
def test_the_osp_files_describe_the_same_loop(built, key):
    from lxml import etree

    osp = {"o": "http://opensimulationplatform.com/MSMI/OSPSystemStructure"}
    root = etree.parse(str(built[key])).getroot()
    assert root.get("version") == "0.1" and float(root.findtext("o:BaseStepSize", namespaces=osp)) == ff.STEP
    sims = {s.get("name"): s for s in root.iterfind("o:Simulators/o:Simulator", namespaces=osp)}
    assert {n: s.get("source") for n, s in sims.items()} == ff.COMPONENTS
    for name, sim in sims.items():
        values = {iv.get("variable"): float(iv.find("o:Real", namespaces=osp).get("value"))
                  for iv in sim.iterfind("o:InitialValues/o:InitialValue", namespaces=osp)}
        assert values == ff.PARAMETERS[name]
        multiple = 2 if (key.endswith("multirate") and name == ff.SLOW) else 1
        assert float(sim.get("stepSize")) == multiple * ff.STEP
    functions = root.findall("o:Functions/o:LinearTransformation", namespaces=osp)
    assert [(f.get("factor"), f.get("offset")) for f in functions] == ([] if "plain" in key else [("2.0", "0.5")])


@pytest.mark.skipif(importlib.util.find_spec("libcosimpy") is None, reason="libcosimpy is not installed")
def test_libcosim_runs_the_osp_loop_as_the_recurrences_say(built):
    # in a process of its own (libcosim's teardown at exit, see tests/fmu_cases.py)
    done = subprocess.run([sys.executable, str(HERE / "foreign_fmus.py"), "libcosim", str(built["osp"].parent)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and "CASE OK" in done.stdout, (done.stdout[-3000:], done.stderr[-3000:])
