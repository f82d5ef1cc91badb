"""The emulated rig's plant FMU, as its model description states it: the interface the rig
emulator steps and the parameters it is given.

Any FMI 2.0 Co-Simulation FMU with the plant interface of README.md works
(``legForce[1..6]`` in; ``sensorAccel[1..nSensors]``, ``platformAccel[1..6]``
out, ``nSensors`` its Integer parameter, 6..MAX_SENSORS; an FMU without one has
six). The rig's reading, as a SENSOR frame carries it, is the plant's
``nSensors`` accelerometers then ``platformAccel``: ``nSensors + 6`` channels.

:func:`plant_interface` reads the model description (no instance: the C
emulator, ``fmus/rig/rig_emulator.c``, instantiates the plant, initialises it
once with the parameters before it listens and reads its ``nSensors`` then)
and refuses, with :class:`PlantError`, a plant without that interface or a
parameter it does not have.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

from mvp.contract import LEG_FORCE, MAX_SENSORS, PLATFORM_ACCEL, SENSOR_ACCEL, vector

__all__ = ["FORCE_NAMES", "MIN_SENSORS", "READING_NAMES", "reading_names", "PlantError", "PlantInterface",
           "plant_interface"]

FORCE_NAMES = vector(LEG_FORCE, 6)
#: the least accelerometers a plant has (an FMU without ``nSensors`` has this many)
MIN_SENSORS = 6


def reading_names(n_sensors: int) -> list[str]:
    """The ``n_sensors + 6`` channels of a reading (and of a SENSOR frame), in this order."""
    return vector(SENSOR_ACCEL, n_sensors) + vector(PLATFORM_ACCEL, 6)


#: the channels of a six-accelerometer plant's reading (the default ``nSensors``)
READING_NAMES = reading_names(MIN_SENSORS)


class PlantError(ValueError):
    """The plant FMU or its parameters cannot be used; ``option`` is the emulator option to blame
    (``--plant`` or ``--param``), the message says why in one line."""

    def __init__(self, option: str, message: str):
        super().__init__(" ".join(message.split()))
        self.option = option


@dataclass(frozen=True)
class PlantInterface:
    """What the C emulator needs of a plant FMU: its identity and value references."""
    model_description: object            # fmpy's ModelDescription
    force_vrs: tuple[int, ...]           # legForce[1..6]
    sensor_vrs: tuple[int, ...]          # sensorAccel[1..k], as many outputs as the plant has (6..MAX_SENSORS)
    platform_vrs: tuple[int, ...]        # platformAccel[1..6]
    n_sensors: tuple[str, int] | None    # ("integer" or "real", value reference) of nSensors; None: six
    parameters: dict[str, tuple[str, int, float]]   # name -> ("real"|"integer"|"boolean", vr, value)


_KINDS = {"Real": "real", "Integer": "integer", "Enumeration": "integer", "Boolean": "boolean"}


def plant_interface(fmu_path: str | Path, params: Mapping[str, float]) -> PlantInterface:
    """The interface of the plant FMU at ``fmu_path`` and its scalar ``params`` (name -> value, as
    :func:`mvp.contract.start_values` gives them); :class:`PlantError` if either cannot be used."""
    from fmpy import read_model_description

    path = Path(fmu_path)
    try:
        md = read_model_description(str(path))
    except Exception as e:           # fmpy raises several kinds for a file that is not an FMU
        raise PlantError("--plant", f"cannot read {path}: {e}") from None
    if md.coSimulation is None:
        raise PlantError("--plant", f"{path.name} is not a Co-Simulation FMU")
    variables = {v.name: v for v in md.modelVariables}
    wrong = [f"no {n}" if n not in variables else f"{n} is an {variables[n].causality}"
             for names, causality in ((FORCE_NAMES, "input"), (READING_NAMES, "output"))
             for n in names if n not in variables or variables[n].causality != causality]
    if wrong:
        raise PlantError("--plant", f"{path.name} lacks the plant interface (inputs legForce[1..6], outputs "
                                    f"sensorAccel[1..{MIN_SENSORS}], platformAccel[1..6]): {', '.join(wrong[:6])}"
                                    f"{', ...' if len(wrong) > 6 else ''}")
    sensors = []
    for name in vector(SENSOR_ACCEL, MAX_SENSORS):
        v = variables.get(name)
        if v is None or v.causality != "output":
            break
        sensors.append(v.valueReference)
    unknown = [n for n in params if n not in variables or variables[n].causality != "parameter"]
    if unknown:
        raise PlantError("--param", f"{path.name}: " + "; ".join(_unknown_hint(variables, n) for n in unknown))
    parameters = {}
    for name, value in params.items():
        v = variables[name]
        kind = _KINDS.get(v.type)
        if kind is None:
            raise PlantError("--param", f"{path.name}: {name} is a {v.type} parameter; the rig emulator sets "
                                        f"Real, Integer and Boolean parameters")
        parameters[name] = (kind, v.valueReference, float(value))
    n_sensors = variables.get("nSensors")
    return PlantInterface(
        model_description=md,
        force_vrs=tuple(variables[n].valueReference for n in FORCE_NAMES),
        sensor_vrs=tuple(sensors),
        platform_vrs=tuple(variables[n].valueReference for n in vector(PLATFORM_ACCEL, 6)),
        n_sensors=None if n_sensors is None else ("real" if n_sensors.type == "Real" else "integer",
                                                  n_sensors.valueReference),
        parameters=parameters)


def _unknown_hint(variables: dict, name: str) -> str:
    if f"{name}[1]" in variables:
        size = sum(1 for v in variables if v.startswith(f"{name}[") and "," not in v)
        return f"{name!r} is an array of {size}: give {name}=[a,b,...]"
    if name in variables:
        return f"{name!r} is not a parameter (its causality is {variables[name].causality})"
    return f"no parameter {name!r}"
