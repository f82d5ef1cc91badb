"""The closed-loop MVP as one FMI 2.0 Co-Simulation FMU, for system integrators.

``build(scenario, path)`` packs three FMUs into one with fmpy's container FMU
(``fmpy.container_fmu``, its prebuilt ``container_fmu`` binary):

- ``controller``: the controller FMU (``fmus/build/Controller.fmu``);
- ``plant``: the scenario's plant (simplified model or virtual prototype);
- ``loads``: ``MVP.MountingLoads`` (``modelica/MVP/MountingLoads.mo``), the force
  and moment the platform applies to the payload at its mounting surface.

Interface of the composite (FMI names; arrays scalarised ``name[i]``):

| variable | causality | unit | meaning |
|---|---|---|---|
| ``nLines``, ``lineFreq[1..8]`` | parameter | -, Hz | the lines |
| ``targetAmp[1..48]`` | parameter | m/s2, rad/s2 | target amplitudes, k = (line-1)*6 + dof |
| ``targetPhase[1..48]`` | parameter | deg | target phases (the paper's relative phase) |
| ``controller.<name>`` | parameter | | the controller's other settings: timing, gain, its model of the plant |
| ``plant.<name>`` | parameter | | the plant's parameters; the payload ones also set ``loads`` |
| ``mountingHeight`` | parameter | m | the interface point, above the {P} origin O |
| ``platformAccel[1..6]`` | output | m/s2, rad/s2 | platform acceleration at O, {B} axes (x y z rx ry rz) |
| ``interfaceForce[1..3]`` | output | N | force the platform applies to the payload at the mounting surface, {B} axes |
| ``interfaceMoment[1..3]`` | output | N m | moment it applies about the interface point, {B} axes |
| ``legForce[1..6]`` | output | N | the actuator forces |
| ``iteration``, ``state``, ``acquisitions`` | output | | the controller's progress (see ``modelica/MVP/Controller.mo``) |
| ``maxAmpErrPct``, ``maxPhaseErrDeg`` | output | %, deg | the controller's last measured errors |

Every parameter starts at the scenario's value, so the FMU run with its
defaults is the scenario's campaign (without the accelerometer noise, which is
Python in the masters).

The input ``enable`` (Real, start 1, mapped to the controller's ``enable``; present
whenever the controller FMU has that input, which ``fmus/Controller.fmu`` does): at
>= 0.5 the loop runs the scenario; below 0.5 the controller ramps the leg forces down
to zero over its ``rampTime`` (``controller.rampTime``) and holds them there (its
state 8, "disabled"), so the platform accelerations decay to zero with the plant's
own damping; back at >= 0.5 it ramps up to the drive level it had, settles, and
goes on iterating (see ``modelica/MVP/Controller.mo``).

Coupling inside the container: fixed step = the controller's sample period;
every component steps from t_k, then the connections are applied in this
order: plant ``sensorAccel[1..12]`` -> controller (every channel; those beyond the
plant's ``nSensors``, ``plant.nSensors`` here, read 0), plant ``platformAccel`` -> loads,
controller ``legForce`` -> plant. That is the Jacobi scheme of
:mod:`mvp.cosim.fmpy_master` (``coupling = "jacobi"``) and of libcosim. The plant's
accelerations have direct feedthrough from the force, so reading them after
the force has been updated would give the value just after t_k+1, not the one
the master logs (its force held over [t_k, t_k+1)); the composite therefore
outputs ``platformAccel`` through ``loads`` (its ``interfaceAccel``), which
received them before the force update. The composite's outputs at t_k are
the master's log row k (:func:`simulate`, tested against the fmpy master).

**Logging: the composite logs what its host asks for.** fmpy's container binary
(``fmpy/container_fmu/binaries/*/container_fmu.*``, fmpy 0.3.32) has no logging
setting in its ``container.json`` (its keys: containerVersion, instantiationToken,
fixedStepSize, parallelDoStep, components, variables, connections); it decides
from the ``loggingOn`` argument of ``fmi2Instantiate`` alone: with it true, it
instantiates every component with ``loggingOn`` true and traces every FMI call it
makes on them (category ``logFMICalls``, about ten messages per step, one per
variable read, so 160 per step when a host reads every output), and its
``fmi2SetDebugLogging`` returns Error ("Function is not implemented"). libcosim (through
FMI Library) always instantiates with ``loggingOn`` true, so 4 s of a 100 us
co-simulation printed 6.5 million lines and took 24 s, and even with libcosim's
log level at "error" the container still formatted every trace (58 us per step
against 15 us in fmpy). The composite therefore carries a small guest layer in C
(:data:`GUEST_SOURCE_FILE`, ``fmus/composite/mvp_guest.c``, compiled by :func:`guest_binary` with ``cc`` when the FMU is
built): it is the FMU's ``container_fmu.so`` and forwards every FMI call to fmpy's
binary, shipped beside it as ``container_core.so``, and it owns the logging:

- categories (``<LogCategories>`` of the composite, :data:`LOG_CATEGORIES`):
  ``logFMICalls`` (the container's trace of its components' FMI calls),
  ``logNested`` (the components' own messages), ``logStatusError`` (the
  container's errors) and ``logStatusWarning`` (the guest layer's warnings);
- ``loggingOn`` false at instantiation: no debug messages at all; messages with
  status Warning or worse always reach the host;
- ``loggingOn`` true at instantiation: every category except ``logFMICalls``
  (what a host that asks for "debug logging" and names no category gets, libcosim
  for instance); ``fmi2SetDebugLogging(c, true, 0, NULL)`` turns on every category,
  ``fmi2SetDebugLogging(c, true, n, names)`` exactly those, ``fmi2SetDebugLogging(c,
  false, ...)`` none (FMI 2.0, section 2.1.5); an unknown name is a Warning;
- tracing costs the container's formatting, so fmpy's binary runs with its own
  ``loggingOn`` true only while ``logFMICalls`` is wanted. Because that binary fixes
  its tracing at instantiation, the guest layer instantiates it again when
  ``fmi2SetDebugLogging`` changes whether the trace is wanted before any other call
  (right after ``fmi2Instantiate``, where hosts set categories); after that, turning
  the trace on is refused with a Warning and turning it off filters the messages
  (the cost stays).
"""
from __future__ import annotations

import atexit
import functools
import hashlib
import json
import os
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from pathlib import Path
from typing import Any, Callable

import numpy as np
from fmpy.container_fmu import Configuration, write_configuration
from fmpy.container_fmu.config import Component, Connection
from fmpy.model_description import (Category, CoSimulation, DefaultExperiment, ModelDescription, ModelVariable,
                                    Unknown, write_model_description)

from mvp import paths
from mvp.contract import MAX_SENSORS, vector
from mvp.cosim.campaign import calibrated, plan as make_plan
from mvp.cosim.instance import Instance, model_description, model_variables
from mvp.scenario import Scenario
from mvp.cosim import libcosim_master as lm

LOADS_MODEL = "MountingLoads"
#: controller parameters exposed under their own names (the scenario's targets)
TARGET_PARAMETERS = ("nLines", "lineFreq", "targetAmp", "targetPhase")
#: the connections (source, output, destination, input, size), in the order the container applies them
#: after every step (see the module doc); the sensor path carries every channel, sensorAccel[1..MAX_SENSORS]
CONNECTIONS = (("plant", "sensorAccel", "controller", "sensorAccel", MAX_SENSORS),
               ("plant", "platformAccel", "loads", "platformAccel", 6),
               ("controller", "legForce", "plant", "legForce", 6))
#: (composite output, component, component output, size)
OUTPUTS = (("platformAccel", "loads", "interfaceAccel", 6), ("interfaceForce", "loads", "interfaceForce", 3),
           ("interfaceMoment", "loads", "interfaceMoment", 3), ("legForce", "controller", "legForce", 6))
STATUS_OUTPUTS = ("iteration", "state", "acquisitions", "maxAmpErrPct", "maxPhaseErrDeg")
PAYLOAD_PARAMETERS = ("payloadMass", "payloadInertia", "payloadComHeight")
#: the composite's log categories (its modelDescription's <LogCategories>; see the module doc)
LOG_CATEGORIES = (
    ("logFMICalls", "every FMI call the container makes on its components, with arguments and results "
                    "(about 10 messages per step, more when many outputs are read); off unless asked for by name "
                    "or with fmi2SetDebugLogging(true, 0, NULL)"),
    ("logNested", "messages of the component FMUs (controller, plant, loads), prefixed with the component"),
    ("logStatusError", "errors of the container itself (always reported)"),
    ("logStatusWarning", "warnings of the composite's logging layer (always reported)"),
)
#: fmpy's container binary inside the composite, next to the guest layer that is ``container_fmu.so``
CORE_BINARY = "container_core.so"


def _base(name: str) -> str:
    return name.split("[")[0]


def _variable(name: str, vr: int, like: ModelVariable, causality: str, start: Any = None,
              description: str | None = None) -> ModelVariable:
    """A composite variable typed like the component variable ``like``."""
    v = ModelVariable(name=name, valueReference=vr, type=like.type, causality=causality,
                      variability="fixed" if causality == "parameter" else like.variability,
                      description=description or like.description)
    v.unit = getattr(like, "unit", None) if like.type == "Real" else None
    v.canHandleMultipleSetPerTimeInstant = False
    if causality == "parameter":
        v.initial = "exact"
        v.start = str(int(start)) if like.type == "Integer" else repr(float(start))
    return v


def configuration(scenario: Scenario, mounting_height_m: float = 0.0) -> tuple[Configuration, list[Path]]:
    """The container's configuration for ``scenario`` and the component FMU files."""
    p = calibrated(make_plan(scenario))   # the campaign core's FMUs and start values (a "self"
                                          # calibration done here: the host runs no drives of its own)
    plant = p.plant
    if plant.rig:
        raise ValueError("the rig cannot be packed into a composite FMU")
    files = {"controller": p.controller_fmu, "plant": plant.fmu, "loads": paths.built_fmu(LOADS_MODEL)}
    for f in files.values():
        if not f.exists():
            raise FileNotFoundError(f"{f} does not exist (run `make fmus`)")
    mds = {k: model_description(f) for k, f in files.items()}
    comps = {k: Component(name=k, filename=files[k], modelDescription=mds[k]) for k in files}
    var = {k: model_variables(f) for k, f in files.items()}

    h = scenario.simulation.step_s
    md = ModelDescription(fmiVersion="2.0", modelName="MVPClosedLoop",
                          description=f"6-MVP closed loop (controller + {plant.fmu.stem} + mounting loads), "
                                      f"scenario {scenario.name}: {scenario.title}",
                          generationTool="mvp.integration.composite (fmpy container FMU)")
    md.guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"mvp:composite:{scenario.name}:{plant.fmu.stem}")) + "}"
    md.coSimulation = CoSimulation(modelIdentifier="container_fmu", fixedInternalStepSize=h)
    md.defaultExperiment = DefaultExperiment(startTime="0.0", stopTime=repr(scenario.campaign_time_s()),
                                             stepSize=repr(h))
    md.logCategories = [Category(name=n, description=d) for n, d in LOG_CATEGORIES]
    units = {}
    for m in mds.values():
        for u in m.unitDefinitions:
            units.setdefault(u.name, u)
    md.unitDefinitions = list(units.values())

    # No explicit "time": FMI 2.0 has it implicitly when no variable is "independent", and an
    # explicit one (which may carry neither start nor initial) makes FMI Library, libcosim's
    # reader, log "Start attribute is required ..." for it. The container's value reference 0
    # stays its time; the composite's variables are value references 1, 2, ... (vr()), which
    # is how the container maps them (container.json: variable k is value reference k + 1).
    mappings: dict[ModelVariable, list[tuple[Component, ModelVariable]]] = {}

    def vr() -> int:
        return len(md.modelVariables) + 1

    def add(v: ModelVariable, targets: list[tuple[str, str]]) -> None:
        md.modelVariables.append(v)
        mappings[v] = [(comps[c], var[c][n]) for c, n in targets]

    ctrl_values, plant_values = p.controller_values, p.plant_values
    for name, value in ctrl_values.items():
        public = name if _base(name) in TARGET_PARAMETERS else f"controller.{name}"
        add(_variable(public, vr(), var["controller"][name], "parameter", value),
            [("controller", name)])
    for name, value in plant_values.items():
        targets = [("plant", name)] + ([("loads", name)] if _base(name) in PAYLOAD_PARAMETERS else [])
        add(_variable(f"plant.{name}", vr(), var["plant"][name], "parameter", value), targets)
    for name in var["loads"]:          # payload parameters the scenario leaves at the default (no payload)
        if _base(name) in PAYLOAD_PARAMETERS and name not in plant_values:
            add(_variable(f"plant.{name}", vr(), var["plant"][name], "parameter",
                          float(var["plant"][name].start or 0.0)), [("plant", name), ("loads", name)])
    add(_variable("mountingHeight", vr(), var["loads"]["mountingHeight"], "parameter",
                  mounting_height_m), [("loads", "mountingHeight")])
    if "enable" in var["controller"] and var["controller"]["enable"].causality == "input":
        like = var["controller"]["enable"]          # the controller's run/stop input, once it has one
        v = ModelVariable(name="enable", valueReference=vr(), type=like.type, causality="input",
                          variability=like.variability, description=like.description)
        v.start, v.canHandleMultipleSetPerTimeInstant = like.start if like.start is not None else "1", False
        add(v, [("controller", "enable")])
    for public, comp, name, size in OUTPUTS:
        for p, n in zip(vector(public, size), vector(name, size)):
            add(_variable(p, vr(), var[comp][n], "output"), [(comp, n)])
    for name in STATUS_OUTPUTS:
        add(_variable(name, vr(), var["controller"][name], "output"), [("controller", name)])
    md.outputs = [Unknown(index=i + 1, variable=v) for i, v in enumerate(md.modelVariables) if v.causality == "output"]
    md.initialUnknowns = [Unknown(index=u.index, variable=u.variable) for u in md.outputs]

    connections = []
    for src, out, dst, inp, n in CONNECTIONS:
        connections.append(Connection(startElement=comps[src], startConnectors=[var[src][x] for x in vector(out, n)],
                                      endElement=comps[dst], endConnectors=[var[dst][x] for x in vector(inp, n)]))
    config = Configuration(parallelDoStep=False, modelDescription=md, components=list(comps.values()),
                           connections=connections, variableMappings=mappings)
    return config, list(files.values())


def build(scenario: Scenario, path: Path | str, mounting_height_m: float = 0.0) -> Path:
    """Write the composite FMU of ``scenario`` to ``path`` (atomically); returns the path."""
    path = Path(path)
    config, files = configuration(scenario, mounting_height_m)
    with tempfile.TemporaryDirectory(prefix="mvp-composite-") as tmp:
        root = Path(tmp) / "fmu"
        for f in files:
            with zipfile.ZipFile(f) as zf:
                zf.extractall(root / "resources" / f.stem)
        write_model_description(config.modelDescription, root / "modelDescription.xml")
        write_configuration(config, root / "resources" / "container.json")
        _fix_connection_types(root / "resources" / "container.json")
        (root / "binaries" / "linux64").mkdir(parents=True)
        shutil.copyfile(container_binary(), root / "binaries" / "linux64" / CORE_BINARY)
        shutil.copyfile(guest_binary(), root / "binaries" / "linux64" / "container_fmu.so")
        tmp_fmu = path.with_suffix(".fmu.tmp")
        path.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(tmp_fmu, "w", zipfile.ZIP_DEFLATED) as zf:
            for p in sorted(q for q in root.rglob("*") if q.is_file()):
                zf.write(p, p.relative_to(root).as_posix())
        tmp_fmu.replace(path)
    return path


def container_binary() -> Path:
    """fmpy's prebuilt container binary (x86_64 Linux)."""
    import fmpy.container_fmu as cf
    return Path(cf.__file__).parent / "binaries" / "x86_64-linux" / "container_fmu.so"


@functools.lru_cache(maxsize=None)
def guest_binary() -> Path:
    """The guest layer (:data:`GUEST_SOURCE_FILE`) compiled into a shared library, once per process
    (``$CC`` or ``cc``; a few tenths of a second). RuntimeError if no C compiler works."""
    source_text = GUEST_SOURCE_FILE.read_text()
    digest = hashlib.sha256(source_text.encode()).hexdigest()[:16]
    out_dir = Path(tempfile.mkdtemp(prefix="mvp-composite-guest-"))
    atexit.register(shutil.rmtree, out_dir, True)       # the FMUs carry copies
    source, target = out_dir / "mvp_guest.c", out_dir / f"mvp_guest_{digest}.so"
    source.write_text(source_text)
    cc = os.environ.get("CC", "cc")
    command = [cc, "-O2", "-std=c99", "-fPIC", "-shared", "-o", str(target), str(source), "-ldl"]
    try:
        subprocess.run(command, check=True, capture_output=True, text=True)
    except FileNotFoundError:
        raise RuntimeError(f"no C compiler {cc!r} for the composite's logging layer (set CC)") from None
    except subprocess.CalledProcessError as exc:
        raise RuntimeError(f"compiling the composite's logging layer failed: {exc.stderr.strip()}") from None
    return target


#: The composite's own ``container_fmu.so`` (C source, fmus/composite/mvp_guest.c): forwards every FMI 2.0
#: Co-Simulation call to fmpy's container binary (:data:`CORE_BINARY`, loaded from the same directory) and
#: filters its log messages by the host's loggingOn and categories (see the module doc).
GUEST_SOURCE_FILE = paths.FMUS_DIR / "composite" / "mvp_guest.c"


def _fix_connection_types(config_path: Path) -> None:
    """fmpy 0.3.32 writes FMI 2 connection types as FMI 2 names ("Real", "Integer") while the
    container binary reads FMI 3 names ("Float64", "Int32"), as it does for variables."""
    data = json.loads(config_path.read_text())
    for c in data["connections"]:
        c["variableType"] = {"Real": "Float64", "Integer": "Int32"}.get(c["variableType"], c["variableType"])
    config_path.write_text(json.dumps(data, indent=2))


# ---------------------------------------------------------------------------
# running it


def simulate(fmu: Path | str, stop_time_s: float, step_s: float,
             outputs: tuple[str, ...] = ("platformAccel",),
             inputs: dict[str, Callable[[float], float]] | None = None) -> dict[str, np.ndarray]:
    """Step the composite FMU with fmpy from 0 to ``stop_time_s`` at ``step_s``; returns
    ``time_s`` (n+1,) and, per name in ``outputs``, its values (n+1, size) at t_0 .. t_n.

    ``inputs`` maps a Real input (e.g. ``"enable"``) to a function of time: its value at
    t_k is set before the step from t_k (and at t_0 in initialization mode)."""
    md = model_description(fmu)
    unknown = sorted(n for n in inputs or {} if getattr(model_variables(fmu).get(n), "causality", None) != "input")
    if unknown:
        raise ValueError(f"{Path(fmu).name} has no input(s) {', '.join(unknown)}")
    schedule = list((inputs or {}).items())
    with Instance("mvp", fmu, initialize=False) as inst:
        inst.initialize({name: float(f(0.0)) for name, f in schedule})
        names = {o: sorted((v for v in md.modelVariables if _base(v.name) == o),
                           key=lambda v: int(v.name.split("[")[1].rstrip("]")) if "[" in v.name else 0)
                 for o in outputs}
        read = [v.name for o in outputs for v in names[o]]
        n = int(round(stop_time_s / step_s))
        data = np.zeros((n + 1, len(read)))
        data[0] = inst.get_reals(read)
        for k in range(n):
            if schedule:
                inst.set_reals({name: float(f(k * step_s)) for name, f in schedule}, k * step_s)
            inst.step(k * step_s, step_s)
            data[k + 1] = inst.get_reals(read)
    out = {"time_s": np.arange(n + 1) * step_s}
    col = 0
    for o in outputs:
        out[o] = data[:, col:col + len(names[o])]
        col += len(names[o])
    return out


def host_step_cost_s(fmu: Path | str, host: str, steps: int = 5000, step_s: float = 1e-4) -> float:
    """Wall time per step of the composite ``fmu`` alone in a host: ``"fmpy"`` (raw fmi2DoStep from
    Python through :class:`~mvp.cosim.instance.Instance`) or ``"libcosim"`` (its own ``step(n)``, at
    its default log level): what a guest costs its host (``make bench`` reports the ratio)."""
    import ctypes
    import time
    if host == "fmpy":
        with Instance("mvp", fmu, {}) as inst:
            h, t, one = ctypes.c_double(step_s), ctypes.c_double(0.0), ctypes.c_int(1)
            t0 = time.perf_counter()
            for k in range(steps):
                t.value = k * step_s
                inst.check(inst.do_step(inst.c, t, h, one), "fmi2DoStep", k * step_s)
            return (time.perf_counter() - t0) / steps
    from libcosimpy.CosimExecution import CosimExecution
    lm.quiet_libcosim()
    execution = CosimExecution.from_step_size(lm.step_size_ns(step_s))
    try:
        lm.add_slave(execution, "mvp", Path(fmu), {})
        execution.step(1)                    # initialisation happens in the first step
        t0 = time.perf_counter()
        execution.step(steps)
        return (time.perf_counter() - t0) / steps
    finally:
        execution.stop()
