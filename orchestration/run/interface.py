"""The default wiring of the three FMUs by the signal names of docs/interface.md:
ReferenceGenerator -> TaskPriorityController <-> UVMSPlant."""

from __future__ import annotations

from ..cosim.system import Connection

STATE_SIGNALS = ("p", "q", "theta", "nu", "theta_dot")
INPUT_SIGNALS = ("tau_thr", "tau_joint")


def _names(model_description, causality: str) -> list[str]:
    return [v.name for v in model_description.modelVariables if v.causality == causality]


def interface_connections(plant_md, controller_md, reference_md, plant: str = "plant",
                          controller: str = "controller", reference: str = "reference") -> list[Connection]:
    """Every controller input fed by the output of the same name (state from the plant, references
    from the reference generator) and the plant's inputs fed by the controller."""
    plant_out, ref_out = set(_names(plant_md, "output")), set(_names(reference_md, "output"))
    ctrl_out = set(_names(controller_md, "output"))
    links = []
    for name in _names(controller_md, "input"):
        base = name.split("[", 1)[0]
        if base in STATE_SIGNALS and name in plant_out:
            links.append(Connection(plant, name, controller, name))
        elif name in ref_out:
            links.append(Connection(reference, name, controller, name))
        else:
            raise ValueError(f"controller input {name!r} has no matching output (docs/interface.md)")
    for name in _names(plant_md, "input"):
        if name not in ctrl_out:
            raise ValueError(f"plant input {name!r} has no matching controller output")
        links.append(Connection(controller, name, plant, name))
    return links
