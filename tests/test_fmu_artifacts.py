"""The FMUs as artifacts for other tools (issue #12): hosts that end without freeing, other ways to
end an instance, the carried model code (relocated FMUs, runtime packages), reproducible and atomic
builds, and a user's plant FMU in OUT/fmus."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import site
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from uvms.fmus.build import build_fmus
from uvms.plant import Plant, build_model, load_vehicle

from exit_hosts import compile_c_host, exit_loop

HERE = Path(__file__).parent
ROOT = HERE.parent
SITE = next(p for p in site.getsitepackages() if Path(p, "fmpy").is_dir())  # this venv's packages


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return build_fmus("paper", out_dir=tmp_path_factory.mktemp("fmus"))


def isolated(case: str, fmus, tmp_path, *args: str) -> str:
    """Run a case of tests/fmu_cases.py in a fresh process, which ends as Python programs do."""
    done = subprocess.run([sys.executable, str(HERE / "fmu_cases.py"), case,
                           json.dumps({k: str(v) for k, v in fmus.items()}), str(tmp_path), *args],
                          capture_output=True, text=True, timeout=600, cwd=str(HERE))
    assert done.returncode == 0 and "CASE OK" in done.stdout, (done.returncode, done.stdout[-3000:],
                                                               done.stderr[-3000:])
    return done.stdout


# -- other hosts, other exits ------------------------------------------------------------------
def test_two_plant_instances_in_one_process_stepped_in_turn_keep_their_states_apart(fmus, tmp_path):
    isolated("two_plants_alternately", fmus, tmp_path)


def test_reset_gives_a_new_instance_and_free_without_terminate_is_clean(fmus, tmp_path):
    isolated("reset_and_free_without_terminate", fmus, tmp_path)


@pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler")
def test_a_c_host_without_python_resets_frees_without_terminate_or_never_frees(fmus, tmp_path):
    host = compile_c_host(tmp_path)
    for kind, path in fmus.items():
        with zipfile.ZipFile(path) as z:
            z.extractall(tmp_path / kind)
        md = read_model_description(str(path))
        outs = [str(v.valueReference) for v in md.modelVariables if v.causality == "output"][:4]
        args = [str(tmp_path / kind), md.coSimulation.modelIdentifier, md.guid, "15", "0.01", *outs]
        done = subprocess.run(["env", "-i", str(host), "-t", "-r", *args], capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, (kind, done.stderr[-2000:])
        first, again = done.stdout.splitlines()
        assert first == again and first.startswith("t=0.150000 "), done.stdout  # reset: a new instance
        done = subprocess.run(["env", "-i", str(host), "-k", *args], capture_output=True, text=True, timeout=300)
        assert done.returncode == 0 and done.stdout.splitlines() == [first], (kind, done.stderr[-2000:])


@pytest.mark.slow
def test_hosts_that_end_without_freeing_the_fmus_exit_cleanly(fmus):
    """libcosim (instances freed while Python finalises), fmpy (never freed) and a C host without
    Python (never freed): each run exits 0 after its results (the 200-run figures: README)."""
    counts = exit_loop(Path(fmus["plant"]).parent, runs=4)
    assert counts == {"libcosim": {0: 4}, "fmpy": {0: 4}, "c": {0: 4}}, counts


# -- the carried model code --------------------------------------------------------------------
_RELOCATED_HOST = r'''
import importlib.util, json, sys
assert importlib.util.find_spec("uvms") is None, "the checkout's uvms is reachable"
from fmpy import simulate_fmu
result = simulate_fmu(sys.argv[1], stop_time=0.5, output_interval=0.01,
                      start_values={"tau_thr[1]": 20.0, "tau_thr[2]": 20.0, "theta_start[3]": 0.3},
                      output=["p[1]", "p[3]", "theta[3]", "nu[6]"])
carried = [m.__file__ for n, m in sys.modules.items() if n.endswith(".plant.ccore") and n.startswith("uvms_")]
print(json.dumps({"values": [float(result[n][-1]) for n in ("p[1]", "p[3]", "theta[3]", "nu[6]")],
                  "time": float(result["time"][-1]), "carried": carried, "uvms": "uvms" in sys.modules}))
'''


def _host_without_uvms(args: list[str], env: dict | None = None, pythonpath: str = SITE) -> subprocess.CompletedProcess:
    """A Python host that has this venv's packages but not uvms: no site processing (the editable
    install of uvms is a .pth file), the packages on PYTHONPATH."""
    environment = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "HOME": os.environ.get("HOME", "/tmp"),
                   "PYTHONPATH": pythonpath, **(env or {})}
    return subprocess.run([sys.executable, "-S", *args], capture_output=True, text=True, timeout=600,
                          env=environment, cwd="/")


_BESIDE_THE_CHECKOUT = r'''
import json, sys
import numpy as np
from fmpy import simulate_fmu
from uvms.plant import Plant, build_model, load_vehicle
Plant(build_model(load_vehicle("aiauv"))).advance(0.01, np.zeros(9), np.zeros(8))  # the host's own kernels run
out = {}
for label, path in (("same", sys.argv[1]), ("other", sys.argv[2])):
    result = simulate_fmu(path, stop_time=0.5, output_interval=0.01,
                          start_values={"tau_thr[1]": 20.0, "tau_thr[2]": 20.0, "theta_start[3]": 0.3},
                          output=["p[1]", "p[3]", "theta[3]", "nu[6]"])
    out[label] = [float(result[n][-1]) for n in ("p[1]", "p[3]", "theta[3]", "nu[6]")]
adapters = {n.split(".")[0]: m for n, m in sys.modules.items() if n.startswith("uvms_") and n.endswith(".fmus.plant_fmu")}
out["shared"] = [p for p, m in adapters.items() if m is sys.modules["uvms.fmus.plant_fmu"]]
# the compiled core each carried copy loaded (fmpy has deleted the extractions since: the path, not the file)
out["own"] = [[p, sys.modules[p + ".plant.ccore"].lib()._name] for p, m in adapters.items()
              if m is not sys.modules.get("uvms.fmus.plant_fmu")]
print(json.dumps(out))
'''


def test_a_relocated_fmu_runs_without_its_build_checkout_or_uvms_and_gives_the_same_trajectory(fmus, tmp_path):
    # build from a copy of the sources (another version of the code: a comment added), then delete the
    # copy: the build checkout is gone
    source = tmp_path / "checkout" / "uvms"
    for sub in ("common", "plant", "controller", "fmus", "orchestration"):
        shutil.copytree(ROOT / sub, source / sub, ignore=shutil.ignore_patterns("__pycache__", "dist"))
    with open(source / "plant" / "rbda.py", "a") as f:
        f.write("# (a copy of the sources, changed, for the relocated-FMU test)\n")
    program = ("import sys, uvms.fmus.build as b; assert b.__file__.startswith(sys.argv[1]), b.__file__; "
               "print(b.build_fmus('paper', out_dir=sys.argv[2], kinds=('plant',))['plant'])")
    done = subprocess.run([sys.executable, "-c", program, str(source), str(tmp_path / "built")], capture_output=True,
                          text=True, timeout=900, env={**os.environ, "PYTHONPATH": str(source.parent)})
    assert done.returncode == 0, done.stderr[-3000:]
    shutil.rmtree(tmp_path / "checkout")
    moved = tmp_path / "elsewhere" / "plant.fmu"
    moved.parent.mkdir()
    shutil.move(done.stdout.strip(), moved)
    done = _host_without_uvms(["-c", _RELOCATED_HOST, str(moved)])
    assert done.returncode == 0, done.stderr[-3000:]
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert not out["uvms"] and out["carried"] and "/resources/code/uvms_" in out["carried"][0]  # the extraction
    plant = Plant(build_model(load_vehicle("aiauv")))
    plant.set_state(theta=[0, 0, 0.3, 0, 0, 0, 0, 0])
    tau = np.zeros(9)
    tau[0:2] = 20.0
    for _ in range(50):
        plant.advance(0.01, tau, np.zeros(8))
    assert abs(out["time"] - 0.5) < 1e-12
    expected = [plant.xi[0], plant.xi[2], plant.xi[9], plant.zeta[5]]
    assert np.allclose(out["values"], expected, rtol=0, atol=1e-12)
    # in a process that runs the checkout's uvms: an FMU of the same code uses it (no second copy to
    # load), the relocated one (other code) its own, under its own names, with the same trajectory
    done = subprocess.run([sys.executable, "-c", _BESIDE_THE_CHECKOUT, str(fmus["plant"]), str(moved)],
                          capture_output=True, text=True, timeout=600, cwd="/")
    assert done.returncode == 0, done.stderr[-3000:]
    beside = json.loads(done.stdout.strip().splitlines()[-1])
    assert len(beside["shared"]) == 1 and len(beside["own"]) == 1, beside
    package = beside["own"][0][0]
    assert package != beside["shared"][0] and f"/resources/code/{package}/plant/_core" in beside["own"][0][1]  # its carried core
    for label in ("same", "other"):
        assert np.allclose(beside[label], expected, rtol=0, atol=1e-12), label


_INSTANTIATE = r'''
import sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
md = read_model_description(sys.argv[1])
f = FMU2Slave(guid=md.guid, unzipDirectory=extract(sys.argv[1]), modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName="plant")
try:
    f.instantiate()
except Exception:
    print("REFUSED", flush=True)
'''


def test_a_missing_or_incompatible_runtime_package_is_one_error_line_with_the_install_command(fmus, tmp_path):
    with zipfile.ZipFile(fmus["plant"]) as z:
        requires = json.loads(z.read("resources/uvms_fmu.json"))["requires"]
    requirement = next(r for r in requires if not r.startswith("numpy"))  # (fmpy, the host, needs numpy)
    name = re.match(r"[A-Za-z0-9_.\-]+", requirement).group()
    module = name.replace("-", "_")
    without = tmp_path / f"without-{name}"
    without.mkdir()
    for entry in Path(SITE).iterdir():  # this venv's packages, the requirement left out
        if entry.name != module and not entry.name.lower().startswith(module.lower() + "-"):
            (without / entry.name).symlink_to(entry)
    env = {"UVMS_COSIM_SITE_PACKAGES": str(without)}
    done = _host_without_uvms(["-c", _INSTANTIATE, str(fmus["plant"])], env=env, pythonpath=str(without))
    errors = [line for line in done.stdout.splitlines() if line.startswith("[ERROR]")]
    assert done.stdout.rstrip().endswith("REFUSED") and len(errors) == 1, done.stdout + done.stderr
    assert f"UVMSPlant: the Python package {name} is missing" in errors[0]
    assert f"-m pip install '{requirement}'" in errors[0]
    fake = tmp_path / f"old-{name}"  # an incompatible version first on the path
    (fake / module).mkdir(parents=True)
    (fake / module / "__init__.py").write_text("")
    (fake / f"{module}-0.0.1.dist-info").mkdir()
    (fake / f"{module}-0.0.1.dist-info" / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.0.1\n")
    done = _host_without_uvms(["-c", _INSTANTIATE, str(fmus["plant"])],
                              env={"UVMS_COSIM_SITE_PACKAGES": f"{fake}{os.pathsep}{SITE}"},
                              pythonpath=f"{fake}{os.pathsep}{SITE}")
    errors = [line for line in done.stdout.splitlines() if line.startswith("[ERROR]")]
    assert len(errors) == 1 and f"{name} 0.0.1 is installed, the FMU needs {requirement}" in errors[0], done.stdout


def test_two_builds_of_the_same_inputs_are_identical_and_other_inputs_change_the_guid(fmus, tmp_path):
    again = build_fmus("paper", out_dir=tmp_path / "again")
    for kind, path in fmus.items():
        with zipfile.ZipFile(path) as a, zipfile.ZipFile(again[kind]) as b:
            names = a.namelist()
            assert names == b.namelist()
            for name in names:
                if name == "modelDescription.xml" or name.startswith("resources/"):
                    assert a.read(name) == b.read(name), (kind, name)
        assert path.read_bytes() == again[kind].read_bytes(), kind  # the whole archive, in fact
    other = build_fmus("paper", vehicle="aiauv-rigid", out_dir=tmp_path / "other", kinds=("plant",))
    assert read_model_description(str(other["plant"])).guid != read_model_description(str(fmus["plant"])).guid


def test_the_system_archive_of_the_same_fmus_is_the_same_file(fmus, tmp_path):
    """The .ssp of a build is reproducible too: fixed dates and modes, whatever the FMU files' own."""
    from uvms.controller.scenario import load_scenario
    from uvms.orchestration.cosim.ssp import write_ssp
    from uvms.orchestration.run.cosimulate import default_system
    scen = load_scenario("paper")
    archives = []
    for name in ("a", "b"):
        copies = {}
        for kind, path in fmus.items():
            copies[kind] = tmp_path / name / path.name
            copies[kind].parent.mkdir(exist_ok=True)
            shutil.copy(path, copies[kind])
            os.utime(copies[kind], (1e9 if name == "a" else 1.5e9,) * 2)  # other dates on disk
        system, connectors = default_system(scen, copies)
        archives.append(tmp_path / name / "paper.ssp")
        write_ssp(archives[-1], system, connectors)
    assert archives[0].read_bytes() == archives[1].read_bytes()


# -- atomic builds -----------------------------------------------------------------------------
def _cli(*args: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "uvms.orchestration.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=str(ROOT), **kwargs)


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.iterdir()}


@pytest.mark.slow
def test_an_interrupted_or_failing_build_leaves_the_previous_files_in_place(tmp_path):
    out = tmp_path / "out"
    t0 = time.monotonic()
    first = _cli("build", "--out", str(out))
    assert first.wait(600) == 0, first.stderr.read()
    duration = time.monotonic() - t0
    before = _snapshot(out)
    assert len(before) == 5  # three FMUs, the .ssd and the .ssp
    built = sorted(n for n in before if n.endswith((".fmu", ".ssp")))  # the .ssd names them only
    phases = ((signal.SIGTERM, 0.0), (signal.SIGINT, 0.2), (signal.SIGTERM, 0.45), (signal.SIGINT, 0.7))
    for attempt, (sig, fraction) in enumerate(phases):  # signals at points spread over a build
        delay = fraction * duration
        env = {**os.environ, "SOURCE_DATE_EPOCH": str(1700000000 + attempt)}  # each build differs (its date)
        build = _cli("build", "--out", str(out), env=env)
        deadline = time.monotonic() + 120
        while not any(out.glob(".uvms-build-*")) and build.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        time.sleep(delay)
        build.send_signal(sig)
        status = build.wait(600)
        now = _snapshot(out)
        replaced = [n for n in built if now[n] != before[n]]
        assert not list(out.glob(".uvms-build-*")) and now.keys() == before.keys(), (sig, delay)
        if replaced:  # the signal came after the files were moved into place: all of them, then
            assert replaced == built and status in (0, 128 + sig, -sig), (sig, delay, status, replaced)
            before = now
        else:  # interrupted: the previous files, untouched, and the signal's exit status
            assert now == before and status in (128 + sig, -sig), (sig, delay, status, build.stderr.read())

    def small_files():  # a full disk, as far as this process is concerned
        import resource
        resource.setrlimit(resource.RLIMIT_FSIZE, (150_000, 150_000))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)

    build = _cli("build", "--out", str(out), env={**os.environ, "SOURCE_DATE_EPOCH": "1600000000"},
                 preexec_fn=small_files)
    status, err = build.wait(600), build.stderr.read()
    assert status == 2 and err.count("\n") == 1 and "cannot be written (File too large)" in err, err
    assert _snapshot(out) == before and not list(out.glob(".uvms-build-*"))


def test_the_cli_ends_with_the_interpreters_teardown_after_running_the_fmus(tmp_path):
    """No os._exit after this project's FMI 2.0 FMUs ran: Python's exit handlers run, the status is kept."""
    program = ("import atexit, sys; atexit.register(lambda: print('exit handlers ran', flush=True)); "
               "from uvms.orchestration.cli import entry_point; "
               "sys.argv = ['uvms-cosim', 'run', 'paper', '--stop', '0.05', '--no-feasibility-check', "
               f"'--out', {str(tmp_path / 'run')!r}]; entry_point()")
    done = subprocess.run([sys.executable, "-c", program], capture_output=True, text=True, timeout=600, cwd=str(ROOT))
    assert done.returncode == 0 and done.stdout.strip().endswith("exit handlers ran"), done.stderr[-2000:]


def test_run_with_a_plant_fmu_lying_in_out_fmus_uses_it_and_never_overwrites_it(tmp_path):
    out = tmp_path / "run"
    rigid = build_fmus("paper", vehicle="aiauv-rigid", out_dir=tmp_path / "rigid", kinds=("plant",))["plant"]
    users = out / "fmus" / "UVMSPlant_aiauv.fmu"  # the name the build gives the scenario's own plant
    users.parent.mkdir(parents=True)
    shutil.copy(rigid, users)
    content = users.read_bytes()
    run = _cli("run", "paper", "--plant", str(users), "--stop", "0.2", "--no-feasibility-check", "--out", str(out))
    assert run.wait(600) == 0, run.stderr.read()
    assert users.read_bytes() == content
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] and summary["plant_fmu"] == str(users)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_a_signal_while_the_built_files_are_moved_acts_once_all_are_in_place(tmp_path, monkeypatch, sig):
    """The moves of a build's staged files are never split by a signal, whichever thread the kernel hands
    it to (numpy's BLAS workers are threads too): it acts, as it came, once every file is new."""
    from uvms.fmus.build import Staging
    out = tmp_path / "out"
    out.mkdir()
    for k in range(5):
        (out / f"f{k}.fmu").write_text("old")
    staging = Staging(out)
    for k in range(5):
        staging.path(f"f{k}.fmu").write_text("new")
    moved = os.replace

    def replace_and_signal(a, b):
        moved(a, b)
        if Path(b).name == "f1.fmu":  # a signal between two moves
            os.kill(os.getpid(), sig)
    seen = []
    monkeypatch.setattr(os, "replace", replace_and_signal)
    previous = signal.signal(sig, lambda signum, frame: seen.append((signum, sorted(p.read_text() for p in out.glob("f*")))))
    try:
        staging.commit()
    finally:
        signal.signal(sig, previous)
    assert seen == [(sig, ["new"] * 5)] and not staging.folder.exists()


@pytest.mark.parametrize("refusal,message", [
    (["--record", "nomatch.*"], "--record nomatch.*"),
    (["--controller", "/nonexistent/c.fmu"], "--controller /nonexistent/c.fmu: no such FMU"),
    (["--step-timeout", "-1"], "--step-timeout"),
], ids=["record", "controller", "step-timeout"])
def test_a_refused_run_leaves_the_earlier_runs_fmus_as_they_were(tmp_path, refusal, message):
    """The run's FMUs are built beside OUT/fmus and moved in only once every check has passed: a run
    refused after its build (its --record, --controller or --step-timeout) leaves the earlier ones, the
    same files (inodes), and nothing staged behind."""
    out = tmp_path / "run"
    first = _cli("run", "paper", "--stop", "0.1", "--no-feasibility-check", "--out", str(out))
    assert first.wait(600) == 0, first.stderr.read()
    fmus = out / "fmus"
    before = {p.name: (p.stat().st_ino, p.read_bytes()) for p in fmus.iterdir()}
    refused = _cli("run", "paper", "--stop", "0.1", "--no-feasibility-check", "--out", str(out), *refusal)
    status, err = refused.wait(600), refused.stderr.read()
    assert status == 2 and err.count("\n") == 1 and message in err, err
    assert {p.name: (p.stat().st_ino, p.read_bytes()) for p in fmus.iterdir()} == before


def test_a_run_refused_after_its_build_into_a_new_folder_leaves_no_folder(tmp_path):
    """The folders a refused run made (OUT, OUT/fmus) go again: nothing of it is left on disk."""
    out = tmp_path / "new" / "run"
    refused = _cli("run", "paper", "--stop", "0.1", "--no-feasibility-check", "--record", "nomatch.*", "--out", str(out))
    status, err = refused.wait(600), refused.stderr.read()
    assert status == 2 and err.count("\n") == 1 and "--record nomatch.*" in err, err
    assert not (tmp_path / "new").exists()
