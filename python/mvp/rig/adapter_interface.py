"""The HardwareAdapter FMU's variables, as data: names, causality, types, units, starts, meanings.

This is the one list of the adapter's variables. The exporter
(:mod:`mvp.fmu.adapter_export`) writes ``modelDescription.xml`` and the C
runtime's variable table from it (the value reference of a variable is its
position in :data:`VARIABLES`); at run time :mod:`mvp.rig.process` describes
the adapter's parameters from it (:data:`ADAPTER_PARAMETERS`). It imports
nothing but :mod:`mvp.contract`, so run-time code never depends on the
build-time exporter.
"""
from __future__ import annotations

from dataclasses import dataclass

from mvp.contract import LEG_FORCE, LINK_COUNTERS, MAX_SENSORS, PLATFORM_ACCEL, SENSOR_ACCEL, vector

__all__ = ["ADAPTER_PARAMETERS", "DEFAULT_STEP_S", "VARIABLES", "Variable"]

#: s, the adapter's default sample period (and the FMU's default experiment step)
DEFAULT_STEP_S = 1e-4


@dataclass(frozen=True)
class Variable:
    """One FMU variable; ``field`` is its C expression in struct ModelData."""
    name: str
    type: str              # "Real", "Integer", "String"
    causality: str         # "input", "output", "parameter"
    field: str             # e.g. "legForce[2]"
    start: float | int | str | None
    unit: str | None
    description: str


#: the adapter's Integer outputs: the link counters of mvp.contract, then the rig's status bits
_COUNTER_TEXT = {
    "framesSent": "frames sent to the rig, retransmissions included",
    "framesReceived": "valid frames of this session received from the rig",
    "framesLost": "rig frames never received (by sequence number)",
    "framesLate": "rig frames that arrived after their samples were needed",
    "framesDuplicated": "rig frames received more than once",
    "framesReordered": "rig frames received after a newer one",
    "framesRejected": "datagrams rejected: invalid, of another session or unexpected",
    "samplesMissed": "real time: sensor samples not received in time (last value held)",
    "retransmissions": "frames sent again for want of an answer",
    "forceLimitHits": "leg-force values clamped to +-forceLimit",
    "rigStatus": "status bits of the rig's sensor frames received in the last step, OR-ed "
                 "(1 ramping down, 2 a command arrived late and the previous one was held)",
}

#: (name, type, start, unit, meaning) of the adapter's parameters
_PARAMETERS = (
    ("rigAddress", "String", "127.0.0.1", None, "IPv4 address or host name of the rig"),
    ("rigPort", "Integer", 50600, None, "UDP port of the rig"),
    ("mode", "Integer", 0, None, "0 lockstep (the rig waits for each command), 1 real time (the rig's clock)"),
    ("samplePeriod", "Real", DEFAULT_STEP_S, "s", "sample period of the rig; steps are whole multiples"),
    ("connectTimeout", "Real", 5.0, "s", "longest wait for the rig's answer to the handshake"),
    ("replyTimeout", "Real", 2.0, "s", "longest wait for one step's sensor samples, then fmi2Error"),
    ("retransmitInterval", "Real", 0.02, "s", "resend an unanswered frame after this long"),
    ("lateTolerance", "Real", 0.005, "s", "real time: wait this long for missing samples once the rig has moved on"),
    ("commandLeadSamples", "Integer", 0, None, "real time: commands are stamped this many samples ahead"),
    ("commandRepeatSamples", "Integer", 8, None, "real time: each command frame repeats this many earlier samples"),
    ("maxSamplesPerFrame", "Integer", 256, None, "most samples in one command frame"),
    ("forceLimit", "Real", 200.0, "N", "every leg force is clamped to +-forceLimit before it is sent"),
    ("nSensors", "Integer", 6, None, f"accelerometers of the rig, 6..{MAX_SENSORS}: sensorAccel[1..nSensors] are "
                                     "measured, the rest read 0 (must be the rig's, checked in the handshake)"),
)


def _variables() -> list[Variable]:
    v: list[Variable] = []
    for i, name in enumerate(vector(LEG_FORCE, 6)):
        v.append(Variable(name, "Real", "input", f"{LEG_FORCE}[{i}]", 0.0, "N",
                          f"actuator force of leg {i + 1}, positive extending (clamped to +-forceLimit)"))
    for i, name in enumerate(vector(PLATFORM_ACCEL, 6)):
        v.append(Variable(name, "Real", "output", f"{PLATFORM_ACCEL}[{i}]", None, "m/s2" if i < 3 else "rad/s2",
                          f"6-DOF acceleration of the upper platform, {'x y z rx ry rz'.split()[i]}, "
                          "as the rig measured it at the end of the step"))
    for i, name in enumerate(vector(SENSOR_ACCEL, MAX_SENSORS)):
        v.append(Variable(name, "Real", "output", f"{SENSOR_ACCEL}[{i}]", None, "m/s2",
                          f"accelerometer {i + 1}, as the rig measured it at the end of the step "
                          f"(0 if {i + 1} > nSensors)"))
    for name in (*LINK_COUNTERS, "rigStatus"):
        v.append(Variable(name, "Integer", "output", name, None, None, _COUNTER_TEXT[name]))
    for name, vtype, start, unit, text in _PARAMETERS:
        v.append(Variable(name, vtype, "parameter", name, start, unit, text))
    return v


#: every variable of the adapter FMU, in value-reference order
VARIABLES: list[Variable] = _variables()

#: the HardwareAdapter FMU's parameters: name -> "meaning (type, unit; default)"
ADAPTER_PARAMETERS = {
    v.name: f"{v.description} ({v.type}{', ' + v.unit if v.unit else ''}; default {v.start!r})"
    for v in VARIABLES if v.causality == "parameter"
}
