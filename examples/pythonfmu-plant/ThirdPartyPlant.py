"""A plant FMU of your own, written with pythonfmu against docs/interface.md alone.

It meets the plant interface (inputs tau_thr[1..m] in N and tau_joint[1..n] in N.m; outputs p[1..3],
q[1..4], theta[1..n], nu[1..6], theta_dot[1..n]) and takes the start parameters a scenario binds
(p_start, q_start, theta_start, current). The dynamics here are this project's public library
(uvms.plant: eq. (1a)-(1b)); put your own model in ``do_step``. pythonfmu 0.7 cannot declare
units: run accepts that and says so once (docs/interface.md, "Units").

Build:  pythonfmu build -f examples/pythonfmu-plant/ThirdPartyPlant.py -d examples/pythonfmu-plant
Run:    uvms-cosim run paper --plant examples/pythonfmu-plant/ThirdPartyPlant.fmu
"""

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

from uvms.plant import Plant, build_model, load_vehicle

VEHICLE = "aiauv"  # the paper scenario's plant vehicle (a shipped name or a .toml path)


class ThirdPartyPlant(Fmi2Slave):
    author = "a user of uvms-cosim"
    description = "aiauv plant written with pythonfmu from docs/interface.md"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.plant = Plant(build_model(load_vehicle(VEHICLE)))
        n, m = self.plant.model.n, self.plant.model.m
        self.x = self.plant.x  # [p; q; theta; nu; theta_dot], what the outputs read
        self.tau_thr, self.tau_joint = np.zeros(m), np.zeros(n)
        self.start = {"p_start": np.zeros(3), "q_start": np.array([1.0, 0, 0, 0]),
                      "theta_start": np.zeros(n), "current": np.zeros(3)}
        self.state = {"p": slice(0, 3), "q": slice(3, 7), "theta": slice(7, 7 + n),
                      "nu": slice(7 + n, 13 + n), "theta_dot": slice(13 + n, 13 + 2 * n)}
        for name, array in (("tau_thr", self.tau_thr), ("tau_joint", self.tau_joint)):
            self._elements(name, array, Fmi2Causality.input, Fmi2Variability.continuous)
        for name, array in self.start.items():
            self._elements(name, array, Fmi2Causality.parameter, Fmi2Variability.fixed)
        for name, part in self.state.items():
            for k in range(part.stop - part.start):
                self.register_variable(Real(f"{name}[{k + 1}]", causality=Fmi2Causality.output,
                                            variability=Fmi2Variability.continuous,
                                            getter=lambda i=part.start + k: float(self.x[i])))

    def _elements(self, name, array, causality, variability):
        """``name[1]`` ... ``name[len]``, each reading and writing one element of ``array``."""
        for k in range(len(array)):
            def setter(value, k=k):
                array[k] = value
                if causality == Fmi2Causality.parameter:
                    self._apply_start()
            self.register_variable(Real(f"{name}[{k + 1}]", causality=causality, variability=variability,
                                        start=float(array[k]), getter=lambda k=k: float(array[k]), setter=setter))

    def _apply_start(self):
        s = self.start
        self.plant.current = s["current"].copy()
        self.plant.set_state(p=s["p_start"], q=s["q_start"], theta=s["theta_start"],
                             nu=np.zeros(6), theta_dot=np.zeros(self.plant.model.n))
        self.x = self.plant.x

    def exit_initialization_mode(self):
        self._apply_start()

    def do_step(self, current_time, step_size):
        self.x = self.plant.advance(step_size, self.tau_thr, self.tau_joint)
        return True
