"""The interface every part of the toolkit agrees on, defined once.

- DOF order, names and units (x, y, z in m/s2; rx, ry, rz in rad/s2, frame {B});
- the plant's and the controller's FMU variable names (plant interface:
  ``legForce[1..6]`` in, ``platformAccel[1..6]`` and ``sensorAccel[1..MAX_SENSORS]`` out);
- each controller's state codes, read from the ``constant Integer`` table of its model
  (``modelica/MVP/Controller.mo``, ``modelica/MVP/SweepController.mo``: the one place they are
  written; the C code is generated from that model), and which of them end a run with which
  status (:class:`StateTable`, :func:`controller_states`);
- the hardware adapter's link counters;
- the scalariser: ``name[i]`` (1-based) for an array, and parameter dicts to
  FMI start values.

Nothing here imports fmpy, numpy or any master: everything else imports this.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from mvp.paths import MODELICA_DIR

__all__ = ["DOF_NAMES", "DOF_UNITS", "MAX_LINES", "LEG_FORCE", "PLATFORM_ACCEL", "SENSOR_ACCEL", "MAX_SENSORS",
           "MIN_SENSORS", "SENSOR_IN_USE", "SENSOR_REPORT_REALS", "SENSOR_STATUS",
           "SENSOR_NOT_IN_USE",
           "CONTROLLER_STATUS", "ControllerState", "StateTable", "CONTROLLER_STATES", "SWEEP_STATES",
           "controller_states", "STATES", "TERMINAL_STATES", "state_name",
           "LINK_COUNTERS", "vector", "start_values", "PLANT_INPUTS", "PLANT_OUTPUTS", "plant_outputs_read",
           "CONTROLLER_INPUTS", "CONTROLLER_OUTPUTS", "SWEEP_CLOCK", "SWEEP_PROGRESS"]

#: DOF order everywhere (accelerations of the {P} origin, in {B})
DOF_NAMES = ("Ax", "Ay", "Az", "Arx", "Ary", "Arz")
DOF_UNITS = ("m/s2", "m/s2", "m/s2", "rad/s2", "rad/s2", "rad/s2")
#: lines the controller FMU can drive at once (its 48-vectors: 8 lines x 6)
MAX_LINES = 8

# ---- FMU variable names (arrays scalarised as name[i]) ------------------------------
LEG_FORCE = "legForce"              # controller output -> plant input, N
PLATFORM_ACCEL = "platformAccel"    # plant output: true 6-DOF acceleration
SENSOR_ACCEL = "sensorAccel"        # plant output -> controller input, m/s2
#: accelerometer channels of the sensor interface, ``sensorAccel[1..MAX_SENSORS]``: the FMUs'
#: ``nSensors`` (6..MAX_SENSORS) says how many are mounted, the channels beyond it read 0. Read
#: from the layout's dimension, ``sensorPosition[MAX_SENSORS, 3]`` in modelica/MVP/PlatformData.mo
#: (the C side's MVP_MAX_SENSORS, fmus/adapter/frame.h, is kept equal to it by tests/test_protocol.py)
MAX_SENSORS = int(re.search(r"parameter\s+Real\s+sensorPosition\[\s*(\d+)\s*,\s*3\s*\]",
                            (MODELICA_DIR / "MVP" / "PlatformData.mo").read_text()).group(1))
#: the fewest channels that determine the six DOF (nSensors >= MIN_SENSORS)
MIN_SENSORS = 6
#: the controller's integer outputs a master follows every step, in this order
CONTROLLER_STATUS = ("iteration", "state", "acquisitions")
#: the controller's per-acquisition outputs (48-vectors stacked (line - 1)*6 + dof, and maxima)
MEASURED_AMPLITUDE, MEASURED_PHASE = "measAmp", "measPhase"
CONTROLLER_MAXIMA = ("maxAmpErrPct", "maxPhaseErrDeg")
#: ... the 95 % half-widths of the errors (48-vectors; 0 when the controller measured no noise floor)
AMPLITUDE_CI, PHASE_CI = "ampCiPct", "phaseCiDeg"
#: what the controller reports once, at the end: noise floor, identification, guards
CONTROLLER_REPORT_REALS = ("identSnr", "identCond")
CONTROLLER_REPORT_INTEGERS = ("identProblem", "identLine", "warnings", "abortReason", "windowFactor", "worstIndex",
                              "sensorWarnings", "suspectChannel", "sensorProblem")
#: the channels the controller uses (MAX_SENSORS, 1.0 in use), read with every acquisition
SENSOR_IN_USE = "sensorInUse"
#: ... and per accelerometer channel (MAX_SENSORS each): status code, apparent error (%), score
SENSOR_REPORT_REALS = ("sensorStatus", "sensorErrPct", "sensorScore")

#: Integer outputs of the hardware adapter that count what happened on the wire
LINK_COUNTERS = ("framesSent", "framesReceived", "framesLost", "framesLate", "framesDuplicated",
                 "framesReordered", "framesRejected", "samplesMissed", "retransmissions", "forceLimitHits")


# ---- controller states --------------------------------------------------------------

@dataclass(frozen=True)
class ControllerState:
    """One value of a controller's ``state`` output, as its Modelica model declares it."""
    code: int
    name: str              # the Modelica constant's name, e.g. "stoppedForceLimit"
    description: str
    outcome: str | None    # the run's status when this state ends it, None if it does not


_CONSTANT = re.compile(r'^\s*constant\s+Integer\s+(\w+)\s*=\s*(\d+)\s*"([^"]*)"\s*;', re.M)


def _read_states(source: str, outcomes: Mapping[str, str]) -> dict[int, ControllerState]:
    """The ``constant Integer`` state codes between the "state codes" section marker of a
    controller's model and its next section; ``outcomes``: the status each ending state gives."""
    start = source.index("state codes")
    end = source.index("// ----", start + 1)
    out = {}
    for name, code, desc in _CONSTANT.findall(source[start:end]):
        out[int(code)] = ControllerState(int(code), name, desc, outcomes.get(name))
    missing = set(outcomes) - {s.name for s in out.values()}
    if missing:
        raise ValueError(f"the state codes of the model have no {sorted(missing)}")
    return dict(sorted(out.items()))


class StateTable:
    """A controller's ``state`` codes, read from its model's state-code section, and which of
    them end a run with which status (summary.json "status"): the one table every master, the
    progress lines and the files read for the controller in use (:func:`controller_states`)."""

    def __init__(self, model: str, source: str, outcomes: Mapping[str, str]):
        self.model = model                 # the FMU's modelName, e.g. "MVP.SweepController"
        self.states: dict[int, ControllerState] = _read_states(source, outcomes)
        #: state code -> outcome status, for the states that end a run
        self.terminal: dict[int, str] = {s.code: s.outcome for s in self.states.values() if s.outcome}

    def name(self, code: int) -> str:
        """``"stoppedForceLimit (6)"`` for a known code, ``"unknown (n)"`` otherwise."""
        s = self.states.get(code)
        return f"{s.name if s else 'unknown'} ({code})"


def _model_source(model: str) -> str:
    return (MODELICA_DIR / Path(*model.split("."))).with_suffix(".mo").read_text()


_CONTROLLER_SOURCE = _model_source("MVP.Controller")
#: the fixed-line Controller's states: which end a campaign, with which status
CONTROLLER_STATES = StateTable("MVP.Controller", _CONTROLLER_SOURCE, {
    "converged": "converged", "finishedIterations": "max-iterations", "stoppedForceLimit": "force-limit",
    "stoppedOther": "stopped", "stoppedIdentification": "identification-failed", "aborted": "aborted"})
#: the SweepController's: its sweep's two completed endings have their own statuses (both good
#: endings, mvp.cosim.campaign.GOOD_ENDINGS: the warning band only reports), the stops the Controller's
SWEEP_STATES = StateTable("MVP.SweepController", _model_source("MVP.SweepController"), {
    "completed": "completed", "completedWithWarnings": "completed-with-warnings",
    "stoppedForceLimit": "force-limit", "stoppedOther": "stopped", "aborted": "aborted"})
_STATE_TABLES = {t.model: t for t in (CONTROLLER_STATES, SWEEP_STATES)}


def controller_states(model_name: str) -> StateTable:
    """The state table of the controller FMU whose modelName is ``model_name`` (ValueError for a
    model whose states the toolkit does not know)."""
    try:
        return _STATE_TABLES[model_name]
    except KeyError:
        raise ValueError(f"modelName {model_name!r} is not a controller whose state codes are known "
                         f"({', '.join(_STATE_TABLES)})") from None


#: the Controller's (fixed-line campaigns': its progress lines, files and live view)
STATES: dict[int, ControllerState] = CONTROLLER_STATES.states
#: sensorStatus codes -> their meaning, read from the output's description in Controller.mo
#: ("per channel: 0 in use, 1 inconsistent but kept, ..."), the one table of them
SENSOR_STATUS: dict[int, str] = {int(code): text.strip() for code, text in re.findall(r"(\d+) ([^,]+)", re.search(
    r'output\s+Real\s+sensorStatus\[\d+\][^"]*"per channel: ([^"]+)"', _CONTROLLER_SOURCE).group(1))}
SENSOR_NOT_IN_USE = next(code for code, text in SENSOR_STATUS.items() if text == "not in use")
#: the controller's default windowMaxFactor: the longest window of the noise-aware finishing, in
#: windowTime (what a campaign with a noise check may need, mvp.scenario.Scenario.campaign_time_s)
#: noise-check windows the identification measures at least (ControlFunctions.identificationNoiseWindows)
IDENTIFICATION_NOISE_WINDOWS = int(re.search(r"constant\s+Integer\s+identificationNoiseWindows\s*=\s*(\d+)",
                                             (MODELICA_DIR / "MVP" / "ControlFunctions.mo").read_text()).group(1))
WINDOW_MAX_FACTOR = int(re.search(r"parameter\s+Integer\s+windowMaxFactor\s*=\s*(\d+)", _CONTROLLER_SOURCE).group(1))
#: the Controller's state code -> outcome status, for the states that end a campaign
TERMINAL_STATES: dict[int, str] = CONTROLLER_STATES.terminal
state_name = CONTROLLER_STATES.name


# ---- the scalariser -----------------------------------------------------------------

def vector(name: str, size: int) -> list[str]:
    """``name[1]`` ... ``name[size]``: the FMI names of a scalarised array."""
    return [f"{name}[{i + 1}]" for i in range(size)]


# ---- what a master moves at every step (the stepping core, libcosim, the bench) ------

#: plant inputs: the controller's leg forces (N)
PLANT_INPUTS = tuple(vector(LEG_FORCE, 6))
#: plant outputs: the true 6-DOF acceleration, then every accelerometer channel (in use or not)
PLANT_OUTPUTS = tuple(vector(PLATFORM_ACCEL, 6) + vector(SENSOR_ACCEL, MAX_SENSORS))


def plant_outputs_read(n_sensors: int) -> tuple[str, ...]:
    """What a master reads of :data:`PLANT_OUTPUTS` at every step: platformAccel and the channels in
    use. The channels beyond nSensors are 0 by the interface, and a plant FMU may pay for every value
    it serves (Rumoca's ``fmi2GetReal`` settles the model's algebraics once per value)."""
    return PLANT_OUTPUTS[:len(PLANT_OUTPUTS) - MAX_SENSORS + n_sensors]


#: controller inputs: every accelerometer channel (after the noise and ADC)
CONTROLLER_INPUTS = tuple(vector(SENSOR_ACCEL, MAX_SENSORS))
#: controller outputs: the leg forces it holds over the next step (N)
CONTROLLER_OUTPUTS = tuple(vector(LEG_FORCE, 6))
#: the SweepController's clock, read after every tick with the leg forces (one fmi2GetReal) and
#: logged after them: the drive's frequency (Hz) and phase theta (rad, 0 .. 2 pi) at the tick, the
#: tracking filter's block the tick's sample is fitted in, and 1.0 at the last tick of a block it judged
#: against its bands (modelica/MVP/SweepController.mo); the master analyses the sweep with these
SWEEP_CLOCK = ("sweepFreq", "sweepPhase", "sweepBlock", "blockJudged")
#: ... and what the live view follows between the core's blocks of steps: the drive's frequency
#: now, the last evaluated block's centre frequency and its errors per DOF (signed, as it judged them)
SWEEP_PROGRESS = ("sweepFreq", "blockFreq", *vector("ampErrPct", 6), *vector("phaseErrDeg", 6))


def start_values(parameters: Mapping[str, Any]) -> dict[str, float]:
    """Scalarise parameter values: ``{"payloadInertia": [a, b, c]}`` -> ``payloadInertia[1..3]``
    (every value as a float; arrays, tuples and numpy arrays become their elements)."""
    out: dict[str, float] = {}
    for key, value in (parameters or {}).items():
        if hasattr(value, "__len__"):
            for i, v in enumerate(value):
                out[f"{key}[{i + 1}]"] = float(v)
        else:
            out[key] = float(value)
    return out


def finite_or_none(x: Any) -> Any:
    """``x`` as a JSON-safe number: NaN and infinities become None (standard JSON has neither)."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x

