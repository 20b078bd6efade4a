"""The FMI 2.0 layer's contract, checked on any co-simulation FMU file this project builds (issue #24):
the GUID and the resource URI at instantiation, the state machine of FMI 2.0 section 4.2.4 (its table
of allowed calls), the time of each step, unknown value references, strings that are not UTF-8, and
the state machine state carried by an FMU state. Run in a fresh process per FMU by
tests/test_fmi_layer.py: ``python tests/fmi_layer_cases.py FMU_FILE``; prints ``CASE OK``.
"""

from __future__ import annotations

import ctypes
import sys
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CoSimulation

MESSAGES: list[str] = []


def _record(component, instance, status, category, message):
    MESSAGES.append(message.decode("utf-8", "replace"))


LOGGER = fmi2CallbackLoggerTYPE(_record)


def callbacks() -> fmi2CallbackFunctions:
    """The logger behind fmpy's proxy, which applies the variadic formatting (an FMU may log "%s", text)."""
    from fmpy.fmi2 import defaultCallbacks
    from fmpy.logging import addLoggerProxy

    cb = fmi2CallbackFunctions()
    cb.logger = LOGGER
    cb.allocateMemory, cb.freeMemory = defaultCallbacks.allocateMemory, defaultCallbacks.freeMemory
    addLoggerProxy(ctypes.byref(cb))
    return cb


CALLBACKS = callbacks()


def refused(fn, *args, says: tuple[str, ...]) -> None:
    """``fn(*args)`` returns fmi2Error, and the one message it logs holds every text of ``says``."""
    MESSAGES.clear()
    try:
        fn(*args)
    except FMICallException as exc:
        assert exc.status == 3, (fn, exc.status)  # fmi2Error
    else:
        raise AssertionError(f"{getattr(fn, '__name__', fn)}{args} was accepted")
    assert len(MESSAGES) == 1 and all(s in MESSAGES[0] for s in says), (says, MESSAGES)


def instance(md, unzipped: str, name: str = "layer") -> FMU2Slave:
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=name)
    fmu.instantiate(callbacks=CALLBACKS, loggingOn=False)
    return fmu


def instantiation(md, unzipped: str) -> None:
    """A wrong, empty or NULL GUID and a resource URI with %00 are refused, each with one message."""
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier)
    uri = Path(unzipped, "resources").as_uri().encode()
    for guid in (b"{not-this-one}", b"", None, md.guid.encode()[:-1]):  # each named beside the FMU's own
        MESSAGES.clear()
        c = fmu.fmi2Instantiate(b"g", fmi2CoSimulation, guid, uri, ctypes.byref(CALLBACKS), False, False)
        given = guid.decode() if guid else ""
        assert c is None and len(MESSAGES) == 1 and "fmi2Instantiate" in MESSAGES[0], MESSAGES
        assert not given or (given in MESSAGES[0] and MESSAGES[0].count(md.guid) == 1), MESSAGES
    MESSAGES.clear()
    c = fmu.fmi2Instantiate(b"u", fmi2CoSimulation, md.guid.encode(), uri + b"%00/elsewhere",
                            ctypes.byref(CALLBACKS), False, False)
    assert c is None and len(MESSAGES) == 1 and "%00" in MESSAGES[0], MESSAGES
    c = fmu.fmi2Instantiate(b"ok", fmi2CoSimulation, md.guid.encode(), uri, ctypes.byref(CALLBACKS), False, False)
    assert c is not None  # the right GUID and URI: the checks refuse nothing else
    fmu.component = c
    fmu.freeInstance()


def state_machine(md, unzipped: str) -> None:
    """Every call the table does not allow in a state is fmi2Error naming the call and the state, and
    changes nothing: the same instance then runs its life cycle as if the call had not been made."""
    reals = [v for v in md.modelVariables if v.type == "Real"]
    out = next(v.valueReference for v in reals if v.causality == "output")
    fmu = instance(md, unzipped)
    # instantiated
    refused(fmu.doStep, 0.0, 0.01, says=("fmi2DoStep", "state instantiated"))
    refused(fmu.getReal, [out], says=("fmi2GetReal", "state instantiated"))
    refused(fmu.exitInitializationMode, says=("fmi2ExitInitializationMode", "state instantiated"))
    refused(fmu.terminate, says=("fmi2Terminate", "state instantiated"))
    refused(fmu.enterInitializationMode, says=("fmi2EnterInitializationMode before fmi2SetupExperiment",))
    fmu.setupExperiment(startTime=0.0)
    # initializationMode
    fmu.enterInitializationMode()
    refused(fmu.doStep, 0.0, 0.01, says=("fmi2DoStep", "state initializationMode"))
    refused(fmu.setupExperiment, None, 0.0, None, says=("fmi2SetupExperiment", "initializationMode"))
    refused(fmu.enterInitializationMode, says=("fmi2EnterInitializationMode", "state initializationMode"))
    refused(fmu.terminate, says=("fmi2Terminate", "state initializationMode"))
    fmu.getReal([out])  # allowed here
    fmu.exitInitializationMode()
    # stepComplete: steps start where the last one ended
    refused(fmu.doStep, 5.0, 0.01, says=("fmi2DoStep at t = 5 s", "the FMU is at t = 0 s"))
    refused(fmu.doStep, -0.01, 0.01, says=("fmi2DoStep at t = -0.01 s",))
    refused(fmu.setupExperiment, None, 0.0, None, says=("fmi2SetupExperiment", "state stepComplete"))
    refused(fmu.exitInitializationMode, says=("fmi2ExitInitializationMode", "state stepComplete"))
    for k in range(3):
        fmu.doStep(k * 0.01, 0.01)
    refused(fmu.doStep, 0.0, 0.01, says=("fmi2DoStep at t = 0 s", "the FMU is at t = 0.03"))
    # an FMU state carries the state machine state and the time, also serialised
    saved = fmu.getFMUstate()
    blob = fmu.serializeFMUstate(saved)
    fmu.doStep(0.03, 0.01)
    fmu.setFMUstate(saved)
    fmu.doStep(0.03, 0.01)  # from the restored time
    refused(fmu.deSerializeFMUstate, blob[16:], says=("fmi2DeSerializeFMUstate", "not a state this FMU serialised"))
    # an unknown value reference, by every getter and setter
    for fn, args in [(fmu.getReal, ([999999],)), (fmu.getInteger, ([999999],)), (fmu.getBoolean, ([999999],)),
                     (fmu.getString, ([999999],)), (fmu.setReal, ([999999], [0.0])),
                     (fmu.setInteger, ([999999], [0])), (fmu.setBoolean, ([999999], [True]))]:
        call = "fmi2" + fn.__name__[0].upper() + fn.__name__[1:]
        refused(fn, *args, says=(call, "no variable has value reference 999999"))
    strings = [v.valueReference for v in md.modelVariables if v.type == "String" and v.causality == "parameter"]
    if strings:  # not UTF-8: refused, not turned into U+FFFD
        refused(fmu.setString, strings[:1], [b"\xff\xfe"], says=("not valid UTF-8",))
    # terminated
    fmu.terminate()
    refused(fmu.doStep, 0.04, 0.01, says=("fmi2DoStep", "state terminated"))
    refused(fmu.enterInitializationMode, says=("fmi2EnterInitializationMode", "state terminated"))
    refused(fmu.terminate, says=("fmi2Terminate", "state terminated"))
    refused(fmu.setReal, [out], [0.0], says=("fmi2SetReal", "state terminated"))
    fmu.getReal([out])  # allowed after terminate
    fmu.setFMUstate(saved)  # allowed, and it brings stepComplete back
    fmu.doStep(0.03, 0.01)
    fmu.freeFMUstate(saved)
    # reset: instantiated again, with the experiment to set up anew
    fmu.reset()
    refused(fmu.doStep, 0.0, 0.01, says=("fmi2DoStep", "state instantiated"))
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 0.01)
    fmu.terminate()
    fmu.freeInstance()


if __name__ == "__main__":
    path = sys.argv[1]
    md = read_model_description(path)
    unzipped = extract(path)
    instantiation(md, unzipped)
    state_machine(md, unzipped)
    print("CASE OK")
