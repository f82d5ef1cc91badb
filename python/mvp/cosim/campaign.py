"""The campaign core: everything a master does around its hot loop, written once.

Data flows one way::

    scenario --plan()--> Plan --preflight()--> Campaign (start values, rig, watch)
             --master's loop--> IterationRecord per acquisition --> RunResult --> writer

- :func:`plan` turns a validated scenario (and an optional plant choice) into a
  :class:`Plan`: which FMUs, their start values, the step, the number of steps,
  the targets and the measurement window. Nothing here reads the scenario again.
- :func:`preflight` runs the FMUs' own checks before anything steps: every FMU
  is instantiated and initialised with the plan's start values through fmpy and
  freed again, so a parameter an FMU rejects (the controller also refuses an
  initial drive F0 = H A beyond its force limit) is reported with the FMU's own
  message, also for libcosim, which would abort the process on such an error.
- :class:`Campaign` is what a master runs inside: it starts the rig emulator
  behind the hardware adapter (and passes the rig's known loop delay to the
  controller as ``ioDelay``), hands out the start values, follows the
  controller's status (:class:`StatusWatch`), builds the iteration records from
  the controller's outputs and the logged true acceleration
  (:meth:`Campaign.record`), and at the end classifies the run (a campaign whose
  errors grew is "diverged", not "max-iterations") and gathers the run's
  metadata (master, coupling, FMUs, ``ioDelay``, link counters, clipped ADC
  samples) into one dictionary that every master returns alike.

The masters (:mod:`mvp.cosim.fmpy_master`, :mod:`mvp.cosim.libcosim_master`)
keep only their own loop.
"""
from __future__ import annotations

import contextlib
import dataclasses
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from mvp import contract, model, paths
from mvp.cosim.instance import FMUError, Instance, model_description
from mvp.noise import AccelerometerNoise
from mvp.records import IterationRecord, Outcome, Series
from mvp.report import line_phasors, max_abs, record_errors, relative_phase_deg, targets
from mvp.scenario import Scenario, ScenarioError
from mvp.scenario_values import check_parameter_names, controller_start_values, plant_start_values
from mvp import sweep_values
from mvp.uncertainty import Budget, budget, verdict, verdict_tolerances, window_noise_ci
from mvp.cosim import sensor_calibration
from mvp.cosim.operation import EnableControl, Operator, Progress
from mvp.rig import emulator_for

__all__ = ["PlantChoice", "resolve_plant", "Plan", "plan", "preflight", "Campaign", "StatusWatch", "RunResult",
           "Log", "GOOD_ENDINGS"]

#: outcome statuses of a run that did what the controller intended (exit code 0): the Controller's
#: converged or every iteration done, the SweepController's sweep completed (with or without blocks
#: beyond its warning band: the warning band reports, the abort band stops)
GOOD_ENDINGS = ("converged", "max-iterations", "completed", "completed-with-warnings")

# ---------------------------------------------------------------------------
# which FMU is the plant

PLANT_ALIASES = {"simplified": "SimplifiedPlant", "prototype": "VirtualPrototype", "rig": "HardwareAdapter"}
#: FMUs that are not plants: a scenario or ``--plant`` naming one is refused
NOT_PLANTS = ("Controller", "SweepController", "MountingLoads", "InstrumentOnIsolator")


class PlantError(ValueError):
    """A plant choice that is not an FMU with the plant's interface."""


@dataclass(frozen=True)
class PlantChoice:
    """Which FMU is the plant: ``label`` for run ids, ``fmu`` the binary FMU,
    ``rig`` True when a rig (emulator) must run behind the hardware adapter."""
    label: str
    fmu: Path
    rig: bool = False


def resolve_plant(name: str) -> PlantChoice:
    """``simplified`` | ``prototype`` | ``rig`` | a model name under fmus/build | a path to an .fmu.
    Raises :class:`PlantError` for a file that is not an FMU (a zip archive)."""
    name = str(name)
    if name.endswith(".fmu") or "/" in name:
        path = Path(name).resolve()
        if not path.is_file():
            raise PlantError(f"{name}: no such FMU file")
        if not zipfile.is_zipfile(path):
            raise PlantError(f"{name}: not an FMU (an FMU is a zip archive)")
        return PlantChoice(label=path.stem, fmu=path, rig=path.stem == "HardwareAdapter")
    model_name = PLANT_ALIASES.get(name, name)
    label = next((k for k, v in PLANT_ALIASES.items() if v == model_name), model_name)
    return PlantChoice(label=label, fmu=paths.built_fmu(model_name), rig=(model_name == "HardwareAdapter"))


def controller_fmu(scenario: Scenario) -> Path:
    """The controller FMU a scenario names (a model under fmus/build or a path)."""
    name = scenario.controller.fmu
    return Path(name).resolve() if name.endswith(".fmu") else paths.built_fmu(name)


def emulated_plant(scenario: Scenario) -> Path:
    """The plant FMU the rig emulator runs behind the hardware adapter: the scenario's plant, or
    its ``[rig] plant`` setting when the scenario's plant is the rig itself."""
    name = scenario.plant.fmu
    if resolve_plant(name).rig:
        name = scenario.rig.get("plant", "SimplifiedPlant")
    return resolve_plant(name).fmu


# ---------------------------------------------------------------------------
# the plan


@dataclass
class Plan:
    """Everything one campaign needs, prepared once from the scenario."""
    scenario: Scenario
    plant: PlantChoice
    controller_fmu: Path
    physics_fmu: Path                      # the FMU that computes the plant (the emulated one behind a rig)
    step_s: float
    n_steps: int                           # the time limit, in steps
    jacobi: bool
    controller_values: dict[str, Any]
    plant_values: dict[str, float]         # the physics' parameters (to the emulator with a rig)
    frequency_Hz: np.ndarray
    target_amplitude: np.ndarray
    target_phase_deg: np.ndarray
    window_samples: int
    #: accelerometer channels in use (the physics' nSensors: the scenario's, else the FMU's default)
    n_sensors: int = 6
    #: the controller's sensor calibration before the campaign (a file's, or the nominal axes with the
    #: stated class; None without a class); ``calibration = "self"`` refines it in the campaign
    calibration: Any = None
    #: the controller outputs a master reads after every tick and logs from column legForce on: the leg
    #: forces, and for the SweepController its clock (contract.SWEEP_CLOCK: the analysis uses what the
    #: FMU did, not a copy of its clock)
    controller_logged: tuple[str, ...] = contract.CONTROLLER_OUTPUTS
    #: the controller's state codes and which end the run (read from its model, by the FMU's modelName)
    states: contract.StateTable = contract.CONTROLLER_STATES

    @property
    def log_width(self) -> int:
        """Columns of this campaign's log (and bus): :data:`LOG_WIDTH`, and a sweep's clock after them."""
        return LOG_COLUMNS["legForce"].start + len(self.controller_logged)

    @property
    def n_lines(self) -> int:
        return len(self.frequency_Hz)

    def noise(self) -> AccelerometerNoise | None:
        """A fresh accelerometer noise and ADC model (seeded), or None without noise: on the
        channels 1..n_sensors of the interface's sensorAccel[1..MAX_SENSORS] (the rest stay 0)."""
        sc = self.scenario
        return (AccelerometerNoise(sc.noise, self.step_s, self.n_sensors, contract.MAX_SENSORS)
                if sc.noise.enabled else None)


def plan(scenario: Scenario, plant: PlantChoice | None = None) -> Plan:
    """The campaign plan of ``scenario`` (``plant`` replaces its plant). Checks that the FMUs exist
    and know every parameter the scenario sets (:class:`ScenarioError` otherwise)."""
    try:
        plant = plant or resolve_plant(scenario.plant.fmu)
        physics = emulated_plant(scenario) if plant.rig else plant.fmu
    except PlantError as exc:
        raise ScenarioError(scenario.path, "plant.fmu", "a plant FMU", str(exc)) from None
    if plant.fmu.stem in NOT_PLANTS or physics.stem in NOT_PLANTS:
        raise ScenarioError(scenario.path, "plant.fmu",
                            "an FMU with the plant's interface (legForce in; platformAccel, sensorAccel out)",
                            plant.fmu.stem if plant.fmu.stem in NOT_PLANTS else physics.stem)
    ctrl = controller_fmu(scenario)
    plant_values = plant_start_values(scenario)
    n_sensors, states = 6, contract.CONTROLLER_STATES
    for field_name, fmu, section in (("plant.fmu", plant.fmu, None), ("controller.fmu", ctrl, "controller.model"),
                                     ("plant.fmu", physics, "plant.parameters")):
        if not fmu.is_file():
            raise ScenarioError(scenario.path, field_name, f"an FMU that exists ({fmu}; run `make fmus`)")
        try:
            md = model_description(fmu)
        except Exception as exc:
            raise ScenarioError(scenario.path, field_name, "a readable FMU", f"{fmu}: {exc}") from None
        if section:
            check_parameter_names(scenario, section, md)
        if section == "controller.model":
            try:
                states = contract.controller_states(md.modelName)
            except ValueError as exc:
                raise ScenarioError(scenario.path, "controller.fmu", "a controller FMU", str(exc)) from None
        if field_name == "plant.fmu":
            _check_plant_interface(scenario, fmu, md)
        if section == "plant.parameters":
            n_sensors = sensors_in_use(md, plant_values)
    h = scenario.simulation.step_s
    freq, amp, phase = targets(scenario)
    controller_values = controller_start_values(scenario)
    if scenario.sweep is not None:       # the SweepController's values; H from its model until mvp.cosim.swept
        names = {v.name for v in model_description(ctrl).modelVariables}       # fills in a measured one
        controller_values = sweep_values.controller_values(scenario, names, sweep_values.model_table(scenario, ctrl))
    p = Plan(scenario=scenario, plant=plant, controller_fmu=ctrl, physics_fmu=physics, step_s=h,
             n_steps=int(round(scenario.simulation.stop_time_s / h)),
             jacobi=scenario.simulation.coupling == "jacobi",
             controller_values=controller_values, plant_values=plant_values,
             frequency_Hz=freq, target_amplitude=amp, target_phase_deg=phase,
             window_samples=int(round(scenario.controller.window_s / h)), n_sensors=n_sensors,
             controller_logged=contract.CONTROLLER_OUTPUTS + (contract.SWEEP_CLOCK if scenario.sweep else ()),
             states=states)
    try:
        p.calibration = sensor_calibration.calibration_for(p)
    except ValueError as exc:
        raise ScenarioError(scenario.path, "sensors.calibration", "a calibration file of this layout",
                            str(exc)) from None
    if scenario.sensors.calibration not in ("none", "self"):     # a calibration file: the controller starts with its axes
        p.controller_values.update(sensor_calibration.controller_values(p.calibration))
    return p


def calibrated(p: Plan) -> Plan:
    """``p`` with its in-situ calibration done (``calibration = "self"``; other plans as they are):
    the refined axes in its controller values, for the tools that hand the FMUs to another host
    (the composite FMU, the SSP), which run no calibration drives of their own."""
    if p.scenario.sensors.calibration != "self":
        return p
    with Campaign(p, "calibrate") as cp:
        pass
    return dataclasses.replace(p, controller_values=cp.controller_values, calibration=cp.calibration)


def expected_budget(p: Plan) -> Budget | None:
    """The uncertainty budget before anything runs (``check``, the run's start): with
    ``calibration = "self"`` the posterior the calibration drives are expected to give."""
    c = p.calibration
    if c is not None and p.scenario.sensors.calibration == "self":
        c = sensor_calibration.expected_self_calibration(p)
    return budget(p.scenario, c)


def sensors_in_use(md, values: dict[str, Any] | None = None) -> int:
    """The accelerometer channels a plant FMU (its model description ``md``) has in use: its
    ``nSensors`` as ``values`` set it, else the FMU's start value; 6 for an FMU without one."""
    if values and "nSensors" in values:
        return int(values["nSensors"])
    v = next((v for v in md.modelVariables if v.name == "nSensors"), None)
    return int(float(v.start)) if v is not None and v.start is not None else 6


def _check_plant_interface(scenario: Scenario, fmu: Path, md) -> None:
    names = {v.name for v in md.modelVariables}
    wanted = contract.PLANT_INPUTS + contract.PLANT_OUTPUTS
    missing = [n for n in wanted if n not in names]
    if missing:
        raise ScenarioError(scenario.path, "plant.fmu",
                            "an FMU with the plant's interface (legForce in; platformAccel, sensorAccel out)",
                            f"{fmu.name} lacks {', '.join(missing[:3])}{' ...' if len(missing) > 3 else ''}")


def preflight(p: Plan) -> None:
    """The FMUs' own checks before anything steps (raises :class:`ScenarioError` naming the FMU's
    reason): the controller and the plant physics are instantiated and initialised with the
    plan's start values and freed again. The controller checks every setting there, including
    that the initial drive F0 = H A stays within its force limit. The plant physics also takes
    one communication step with every leg at the force limit (the largest drive the campaign
    may apply): a parameter it initialises with but cannot simulate (``legStiffness = 1e300``:
    a non-finite derivative, which the FMU reports without a reason) is named by stepping
    again with each of the scenario's plant parameters at the FMU's default."""
    sc = p.scenario
    for field_name, name, fmu, values in (("controller", "controller", p.controller_fmu, p.controller_values),
                                          ("plant.parameters", "plant", p.physics_fmu, p.plant_values)):
        try:
            with Instance(name, fmu, values) as inst:
                failure = _first_step(inst, p) if name == "plant" else None
        except FMUError as exc:
            raise ScenarioError(sc.path, field_name, f"values {fmu.stem} accepts", str(exc)) from None
        if failure is not None:
            raise _step_culprit(p, failure)


def _first_step(inst: Instance, p: Plan) -> FMUError | None:
    """One step of the plant physics ``inst`` from 0 with every leg at the force limit: its error, or None."""
    force = float(p.scenario.controller.force_limit_N)
    try:
        inst.set_reals({n: force for n in contract.vector(contract.LEG_FORCE, 6)})
        inst.step(0.0, p.step_s)
    except FMUError as exc:
        return exc
    return None


def _step_culprit(p: Plan, failure: FMUError) -> ScenarioError:
    """The error for a plant that initialises but fails its first step: names the scenario's plant
    parameter without which it steps (the first such, in the file's order), else all of them."""
    sc, fmu = p.scenario, p.physics_fmu
    reason = str(failure)
    for key, value in sc.plant.parameters.items():
        names = {key} | {f"{key}[{i + 1}]" for i in range(len(value))} if isinstance(value, list) else {key}
        try:
            with Instance("plant", fmu, {k: v for k, v in p.plant_values.items() if k not in names}) as inst:
                if _first_step(inst, p) is not None:
                    continue
        except FMUError:
            continue
        return ScenarioError(sc.path, f"plant.parameters.{key}", f"a value {fmu.stem} can simulate (its first step, "
                             f"legs at the force limit of {sc.controller.force_limit_N:g} N, fails with it: {reason}; "
                             f"with {fmu.stem}'s default it does not)", value)
    return ScenarioError(sc.path, "plant.parameters", f"values {fmu.stem} can simulate (its first step, legs at the "
                         f"force limit of {sc.controller.force_limit_N:g} N, fails)", reason)


# ---------------------------------------------------------------------------
# the log: grows with the campaign, not with the time limit


class Log:
    """Rows of ``width`` float64 (row k = time t_k), in chunks of ``chunk_rows``: memory follows the
    steps actually taken, so a time limit of a day costs nothing until a campaign runs that long.
    A master writes row k at :meth:`row_address` (allocating chunks as it goes)."""

    #: rows per chunk (a class attribute, so a test can make chunks small): 26 s at 100 us, so a
    #: campaign like trial2 fits one chunk and :meth:`array` hands it over without a copy (np.zeros
    #: maps the pages lazily: an unused part costs address space only)
    CHUNK_ROWS = 1 << 18

    def __init__(self, width: int, chunk_rows: int | None = None):
        self.width, self.chunk_rows = width, chunk_rows or self.CHUNK_ROWS
        self.chunks: list[np.ndarray] = []

    def ensure(self, rows: int) -> None:
        """Room for rows 0 .. rows - 1."""
        while len(self.chunks) * self.chunk_rows < rows:
            self.chunks.append(np.zeros((self.chunk_rows, self.width)))

    def chunk(self, k: int) -> tuple[np.ndarray, int]:
        """The chunk holding row k and row k's index in it."""
        self.ensure(k + 1)
        return self.chunks[k // self.chunk_rows], k % self.chunk_rows

    def rows(self, index: np.ndarray) -> np.ndarray:
        """Rows ``index`` (an integer array) as one array."""
        index = np.asarray(index)
        if len(index) and index[-1] - index[0] == len(index) - 1 and (np.diff(index) == 1).all():
            first, last = divmod(int(index[0]), self.chunk_rows), divmod(int(index[-1]), self.chunk_rows)
            if first[0] == last[0]:           # a window in one chunk (the usual case): a slice
                self.ensure(int(index[-1]) + 1)
                return self.chunks[first[0]][first[1]:last[1] + 1].copy()
        c, r = np.divmod(index, self.chunk_rows)
        out = np.empty((len(index), self.width))
        for ci in np.unique(c):
            sel = c == ci
            out[sel] = self.chunks[ci][r[sel]]
        return out

    def array(self, n_rows: int) -> np.ndarray:
        """Rows 0 .. n_rows - 1 as one array: the first chunk itself (a view) when they fit in it,
        else a copy into which the chunks move one by one, each freed once copied (a 130 s sweep's
        log, 420 MB, then needs one chunk more, not twice its size). The log is handed over: a
        master does not read or write it afterwards."""
        if n_rows <= 0:
            return np.zeros((0, self.width))
        self.ensure(n_rows)
        if n_rows <= self.chunk_rows:
            return self.chunks[0][:n_rows]
        out = np.empty((n_rows, self.width))
        for i in range(len(self.chunks)):
            start = i * self.chunk_rows
            if start < n_rows:
                out[start:start + self.chunk_rows] = self.chunks[i][:n_rows - start]
            self.chunks[i] = None
        self.chunks = []
        return out


# ---------------------------------------------------------------------------
# the controller's status


class StatusWatch:
    """Follows the controller's (iteration, state, acquisitions) outputs for a master's loop.

    ``last`` is the status last seen (compare ``status[:]`` with it in the hot loop, and call
    ``changed`` only when they differ). ``changed`` calls ``on_acquisition(index, state)`` when
    the acquisitions count moved (index: the completed acquisition, from 0), records a
    (time, iteration, state) event in ``events`` when iteration or state moved, and returns the
    campaign's :class:`Outcome` once the state is terminal in ``states``, the controller's own
    table (:attr:`Plan.states`; None before)."""

    def __init__(self, status, events: list, on_acquisition: Callable[[int, int], None],
                 states: contract.StateTable, time_s: float = 0.0):
        self.states = states
        self.last = list(status[:])
        self.events = events
        self.on_acquisition = on_acquisition
        events.append((time_s, self.last[0], self.last[1]))

    def changed(self, status, time_s: float) -> Outcome | None:
        iteration, state, acquisitions = status[0], status[1], status[2]
        previous, self.last = self.last, list(status[:])
        if acquisitions != previous[2]:
            self.on_acquisition(acquisitions - 1, state)
        if (iteration, state) == (previous[0], previous[1]):
            return None
        self.events.append((time_s, iteration, state))
        if state in self.states.terminal:
            return Outcome(status=self.states.terminal[state], message=f"controller state {self.states.name(state)}")
        return None


# ---------------------------------------------------------------------------
# the campaign


@dataclass
class RunResult:
    """What a master returns: per-iteration records, the logged series, how it ended, and the
    run's metadata (the same keys from every master)."""
    records: list[IterationRecord]
    series: Series
    outcome: Outcome
    plant: PlantChoice | None = None
    run: dict = field(default_factory=dict)


#: controller outputs an iteration record reads (besides the 48-vectors)
def record_variables(n_lines: int) -> list[str]:
    n = n_lines * 6
    return (contract.vector(contract.MEASURED_AMPLITUDE, n) + contract.vector(contract.MEASURED_PHASE, n)
            + list(contract.CONTROLLER_MAXIMA) + contract.vector(contract.AMPLITUDE_CI, n)
            + contract.vector(contract.PHASE_CI, n) + contract.vector(contract.SENSOR_IN_USE, contract.MAX_SENSORS))


#: log columns every master writes, in this order (row k = time t_k)
#: (platformAccel 6, sensorAccel and controllerInput MAX_SENSORS each: channels beyond nSensors are 0),
#: and in a sweep's log (:attr:`Plan.log_width`) the SweepController's clock (contract.SWEEP_CLOCK) at t_k
_M = contract.MAX_SENSORS
LOG_COLUMNS = {"platformAccel": slice(0, 6), "sensorAccel": slice(6, 6 + _M),
               "controllerInput": slice(6 + _M, 6 + 2 * _M), "legForce": slice(6 + 2 * _M, 12 + 2 * _M),
               "sweepClock": slice(12 + 2 * _M, 12 + 2 * _M + len(contract.SWEEP_CLOCK))}
LOG_WIDTH = 12 + 2 * _M


class Campaign:
    """The context every master runs its loop in (``with Campaign(plan, master) as c: ...``).

    On entry: the rig emulator (behind the hardware adapter) is started, and
    :attr:`controller_values` / :attr:`plant_values` are the start values to instantiate with
    (the adapter's when the plant is the rig; ``ioDelay`` set from the rig's command lead).
    In the loop: :meth:`record` for each completed acquisition. At the end: :meth:`result`.
    ``on_record(record)`` is called after every acquisition; ``on_start()`` once, when the FMUs
    are initialised and stepping begins (:meth:`started`); ``on_progress(progress)``
    (:class:`mvp.cosim.operation.Progress`) after every block of steps and every acquisition.
    ``operator`` (:class:`mvp.cosim.operation.Operator`): Abort / Hold / Resume requests, applied
    through the controller's enable input (:meth:`between_blocks`)."""

    def __init__(self, p: Plan, master: str, *, on_record: Callable[[IterationRecord], None] | None = None,
                 on_start: Callable[[], None] | None = None, context=None,
                 on_progress: Callable[[Progress], None] | None = None, operator: Operator | None = None):
        self.plan, self.master = p, master
        self.on_record, self.on_start = on_record, on_start
        self.on_progress = on_progress
        self.enable_control = (EnableControl(operator, float(p.controller_values.get("rampTime", 0.5)), p.step_s)
                               if operator is not None else None)
        self.records: list[IterationRecord] = []
        self.events: list[tuple[float, int, int]] = []
        self.noise = p.noise()
        self._context = context
        self._stack = contextlib.ExitStack()
        self.wall0 = time.perf_counter()
        self.setup_time_s = 0.0
        self.link_counters: dict[str, int] = {}
        self.controller_values: dict[str, Any] = dict(p.controller_values)
        self.plant_values: dict[str, Any] = dict(p.plant_values)
        self.calibration = p.calibration
        self.budget: Budget | None = budget(p.scenario, p.calibration)
        #: sessions the rig serves this campaign: the calibration drives are one of their own
        self.rig_sessions = 1

    def __enter__(self) -> "Campaign":
        p = self.plan
        if p.plant.rig or self._context is not None:
            ctx = self._context
            if ctx is None:
                ctx = emulator_for(p.scenario, plant_start_values(p.scenario))
            extra = self._stack.enter_context(ctx)
            if p.plant.rig:
                self.plant_values = dict(extra)
                if "commandLeadSamples" in extra and "ioDelay" not in p.scenario.controller.model:
                    # a rig in real-time mode applies each command commandLeadSamples samples late
                    # (fmus/adapter/PROTOCOL.md): the controller compensates that known loop delay
                    self.controller_values["ioDelay"] = int(extra["commandLeadSamples"]) * p.step_s
            else:
                self.plant_values.update(extra)
        if p.calibration is not None and p.scenario.sensors.calibration == "self":
            self.calibrate()
        return self

    def calibrate(self) -> None:
        """The in-situ calibration (``calibration = "self"``): its drives on the plan's plant (the rig
        through the adapter), then the controller starts with the refined axes."""
        p = self.plan
        c = sensor_calibration.self_calibration(p, p.plant.fmu, self.plant_values)
        if p.plant.rig:
            self.rig_sessions += 1
        self.calibration = c
        self.controller_values.update(sensor_calibration.controller_values(c))
        self.budget = budget(p.scenario, c)

    def __exit__(self, *exc) -> None:
        self._stack.close()

    def started(self) -> None:
        """The FMUs are initialised; stepping begins."""
        self.setup_time_s = time.perf_counter() - self.wall0
        if self.on_start is not None:
            self.on_start()

    # ---- between blocks: the heartbeat and the operator --------------------------------

    def between_blocks(self, k: int, status, sweep: dict[str, float] | None = None) -> tuple[float | None, bool]:
        """A master calls this after every block of steps (``k`` steps taken, ``status`` the
        controller's (iteration, state, acquisitions); in a sweep, when :attr:`follows_sweep`, the
        SweepController's :data:`mvp.contract.SWEEP_PROGRESS` values): publishes the progress and
        returns (the value the controller's ``enable`` input (:data:`mvp.cosim.operation.ENABLE_INPUT`)
        must take before step k, or None to leave it; True when an Abort's ramp-down is over and the
        run ends with :meth:`aborted_outcome`)."""
        if self.on_progress is not None:
            self.on_progress(Progress(k * self.plan.step_s, int(status[0]), int(status[1]), int(status[2]),
                                      sweep=sweep))
        if self.enable_control is None:
            return None, False
        return self.enable_control.after_block(k)

    @property
    def follows_sweep(self) -> bool:
        """Whether a master should read the sweep's progress for :meth:`between_blocks` (a sweep
        whose progress someone follows)."""
        return self.on_progress is not None and self.plan.scenario.sweep is not None

    def aborted_outcome(self, k: int) -> Outcome:
        return self.enable_control.outcome(k)

    # ---- records -------------------------------------------------------------------

    def record(self, n_report: int, iteration: int, state: int, controller_outputs: np.ndarray,
               window_rows: Callable[[np.ndarray], np.ndarray], sample_lag: int) -> IterationRecord:
        """The acquisition reported by the controller's tick at t_{n_report}.

        ``controller_outputs``: the values of :func:`record_variables`; ``window_rows(index)``
        returns the log rows ``index`` (columns :data:`LOG_COLUMNS`). The controller's tick at
        t_n reads log row n - ``sample_lag`` (0 with Gauss-Seidel, 1 with Jacobi) and uses the
        phase of t_n; its window ends at the tick before the one that reports it. The master's
        own phasors use the same samples and the same clock, so that the relative phases of
        different lines are comparable with the controller's."""
        p = self.plan
        n, shape = p.n_lines * 6, (p.n_lines, 6)
        values = np.asarray(controller_outputs, dtype=float)
        amp, phase, maxima = values[:n].reshape(shape), values[n:2 * n].reshape(shape), values[2 * n:2 * n + 2]
        ci = values[2 * n + 2:4 * n + 2].reshape(2, *shape) if len(values) >= 4 * n + 2 else None
        in_use = values[4 * n + 2:]
        channels = tuple(int(k + 1) for k in np.flatnonzero(in_use > 0.5)) if len(in_use) else None
        if not (self.controller_values.get("noiseWindows") or self.controller_values.get("identification")):
            ci = None             # no noise check: the controller reports no interval
        noise_ci = ci
        b = self.budget
        if b is not None and self.calibration is not None and channels and channels != self.calibration.in_use:
            b = budget(p.scenario, self.calibration, channels)     # the sensor check left a channel out
        if b is not None:                   # the noise's interval with the calibration's and the chain's
            ci = np.stack(b.combine(None if ci is None else ci[0], None if ci is None else ci[1]))
        last_tick = n_report - 1
        ticks = np.arange(max(1, last_tick - p.window_samples + 1), last_tick + 1)
        rows = window_rows(ticks - sample_lag)
        ph = line_phasors(ticks * p.step_s, rows[:, LOG_COLUMNS["platformAccel"]], p.frequency_Hz)
        force = rows[:, LOG_COLUMNS["legForce"]]
        rec = IterationRecord(
            iteration=iteration, time_s=n_report * p.step_s, state=state,
            measured_amplitude=amp, measured_phase_deg=phase,
            true_amplitude=np.abs(ph), true_phase_deg=relative_phase_deg(ph, p.target_phase_deg),
            reference_phase_deg=float(np.degrees(np.angle(ph[0, 0])) + 90.0),
            controller_max_amplitude_error_pct=float(maxima[0]) if len(maxima) else None,
            controller_max_phase_error_deg=float(maxima[1]) if len(maxima) > 1 else None,
            peak_leg_force_N=float(np.abs(force).max()) if len(force) else None,
            amplitude_ci_pct=None if ci is None else ci[0], phase_ci_deg=None if ci is None else ci[1],
            sensors_in_use=channels,
            noise_amplitude_ci_pct=None if noise_ci is None or self.budget is None else noise_ci[0],
            noise_phase_ci_deg=None if noise_ci is None or self.budget is None else noise_ci[1],
        )
        self.records.append(rec)
        if self.on_record is not None:
            self.on_record(rec)
        if self.on_progress is not None:
            self.on_progress(Progress(rec.time_s, iteration, state, len(self.records), record=rec,
                                      leg_force_peak_N=np.abs(force).max(axis=0) if len(force) else None))
        return rec

    # ---- the end -------------------------------------------------------------------

    def result(self, outcome: Outcome, log: Log, rows: int, steps: int, coupling: str,
               plant: Instance | None = None, link_counters: dict[str, int] | None = None,
               timing: dict | None = None, controller: Instance | None = None,
               report: dict | None = None) -> RunResult:
        """Classify the run and return the :class:`RunResult` with the series of log rows
        0 .. rows - 1. The hardware adapter's link counters are read from ``plant`` (an fmpy
        :class:`Instance`) or given as ``link_counters`` (a master that reads them its own way).
        ``timing``: a paced (or rig-paced) run's timing log (:meth:`mvp.cosim.core.SteppingCore.timing`),
        the run's ``timing`` entry. ``controller`` (an fmpy :class:`Instance`): its end-of-run report
        (noise floor, identification, guards) becomes the run's ``controller_report`` entry, and
        for a stop in state 10 or 11 its reason (:func:`stop_reason`) extends the outcome's message. ``report``: the
        same report from a master that reads the controller its own way (libcosim)."""
        p = self.plan
        data = log.array(rows)
        if self.noise is None:        # the controller read the plant's accelerometers as they were
            data[:, LOG_COLUMNS["controllerInput"]] = data[:, LOG_COLUMNS["sensorAccel"]]
        series = Series(time_s=np.arange(rows) * p.step_s, platform_accel=data[:, LOG_COLUMNS["platformAccel"]],
                        sensor_accel=data[:, LOG_COLUMNS["sensorAccel"]],
                        controller_input=data[:, LOG_COLUMNS["controllerInput"]],
                        leg_force_N=data[:, LOG_COLUMNS["legForce"]], events=self.events,
                        sweep_clock=data[:, LOG_COLUMNS["sweepClock"]] if p.log_width > LOG_WIDTH else None)
        outcome.simulated_time_s = steps * p.step_s
        outcome.steps = steps
        outcome.wall_time_s = time.perf_counter() - self.wall0
        outcome.setup_time_s = self.setup_time_s
        if link_counters:
            self.link_counters = dict(link_counters)
        elif plant is not None and not plant.failed:
            names = [n for n in contract.LINK_COUNTERS if plant.has(n)]
            with contextlib.suppress(FMUError):
                self.link_counters = dict(zip(names, plant.get_integers(names))) if names else {}
        report = report if report is not None else _controller_report(controller, p.n_lines)
        if report and outcome.status in STOPS_WITH_REASONS and stop_reason(report, p):
            outcome.message += ": " + stop_reason(report, p)
        clipped = self.noise.clipped if self.noise is not None else 0
        judged = judge(outcome, self.records, p)
        if report and sensor_warning(report):
            judged.message += "; " + sensor_warning(report)
        # which channels, from the acquired log (the count alone comes from the ADC model)
        clipped_channels = self.noise.clipped_channels(data[:, LOG_COLUMNS["controllerInput"]]) if clipped else []
        if clipped and judged.status in GOOD_ENDINGS + ("diverged",):
            worst = (f"sensorAccel[{clipped_channels[0]['channel']}] on {100 * clipped_channels[0]['fraction']:.1f} % "
                     f"of the samples, " if clipped_channels else "")
            judged.message += (f"; the ADC clipped {clipped} sensor samples ({worst}adc_full_scale = "
                               f"{p.scenario.noise.adc_full_scale:g} m/s2): the measurement is not the motion")
        run = {"master": self.master, "coupling": coupling,
               "plant_fmu": str(p.plant.fmu), "controller_fmu": str(p.controller_fmu),
               "io_delay_s": float(self.controller_values.get("ioDelay", 0.0)),
               "adc_clipped_samples": int(clipped)}
        if clipped_channels:
            run["adc_clipped_channels"] = clipped_channels
        if p.plant.rig:
            run["emulated_plant_fmu"] = str(p.physics_fmu)
        if self.link_counters:
            run["link_counters"] = self.link_counters
        if report:
            run["controller_report"] = report
        if timing:
            run["timing"] = timing
        if self.calibration is not None:
            run["calibration"] = calibration_summary(self.calibration)
        if self.budget is not None:
            run["uncertainty_budget"] = self.budget.table()
        if self.records:
            run["verdict"] = record_verdict(self.records[-1], p)
        if self.enable_control is not None and self.enable_control.events:
            run["operator"] = self.enable_control.summary()
        return RunResult(records=self.records, series=series, outcome=judged, plant=p.plant, run=run)


def calibration_summary(c) -> dict:
    """The calibration as summary.json states it (the file format holds the covariance too)."""
    sd = np.sqrt(np.clip(np.diag(c.covariance), 0, None)).reshape(-1, 3)
    return {"method": c.method, "class": dataclasses.asdict(c.sensor_class), "excluded": list(c.excluded),
            "direction": c.direction.tolist(), "axis_sigma": sd.tolist(), "diagnostics": c.diagnostics}


def record_verdict(record: IterationRecord, p: Plan) -> list[dict]:
    """The verdict of an acquisition (:func:`mvp.uncertainty.verdict`) at the scenario's own
    tolerance (if it states one) and the paper's 3 % / 1 deg, from the measured errors and the
    reported 95 % intervals."""
    ea, ep = record_errors(record, p.target_amplitude, p.target_phase_deg, "measured")
    return verdict(ea, ep, record.amplitude_ci_pct, record.phase_ci_deg, verdict_tolerances(p.scenario))


#: campaign statuses whose controller logged why (identification, guards)
STOPS_WITH_REASONS = ("identification-failed", "aborted", "stopped")


def report_variables(n_lines: int) -> tuple[list[str], list[str]]:
    """The controller's end-of-run outputs (Real names, Integer names) of :func:`controller_report`."""
    n = n_lines * 6
    sensors = [name for base in contract.SENSOR_REPORT_REALS for name in contract.vector(base, contract.MAX_SENSORS)]
    return (contract.vector("noiseAccel", n) + contract.vector("identSnr", n_lines)
            + contract.vector("identCond", n_lines) + ["errorNormPct"] + sensors), list(contract.CONTROLLER_REPORT_INTEGERS)


def controller_report(reals, integers, n_lines: int) -> dict:
    """The run's ``controller_report`` from the values of :func:`report_variables`: the noise floor
    the controller measured (per line and DOF, the RMS of one windowTime window's phasor), the
    identification's per-line SNR and condition number (0 without one), its problem and line, the
    guards' warning count and abort reason, the last window's length in windowTime, and the
    accelerometers: per channel its status, apparent error (%) and score at the last window with
    the drive on, the windows that found a channel inconsistent and the channel blamed last."""
    n = n_lines * 6
    reals = np.asarray(reals, dtype=float)
    ints = dict(zip(contract.CONTROLLER_REPORT_INTEGERS, (int(v) for v in integers)))
    worst = max(ints["worstIndex"], 1) - 1
    return {"noise_floor": reals[:n].reshape(n_lines, 6).tolist(),
            "ident_snr": reals[n:n + n_lines].tolist(), "ident_condition": reals[n + n_lines:n + 2 * n_lines].tolist(),
            "ident_problem": ints["identProblem"], "ident_line": ints["identLine"],
            "warnings": ints["warnings"], "abort_reason": ints["abortReason"],
            "window_factor": ints["windowFactor"], "error_norm_pct": float(reals[n + 2 * n_lines]),
            "worst_line": worst // 6 + 1, "worst_dof": contract.DOF_NAMES[worst % 6],
            "sensors": _sensor_report(reals[n + 2 * n_lines + 1:], ints)}


def _sensor_report(reals: np.ndarray, ints: dict) -> dict:
    m = contract.MAX_SENSORS
    status, apparent, score = reals[:m], reals[m:2 * m], reals[2 * m:3 * m]
    channels = [{"channel": k + 1, "status": contract.SENSOR_STATUS.get(int(round(status[k])), "unknown"),
                 "apparent_error_pct": float(apparent[k]), "score": float(score[k])}
                for k in range(m) if int(round(status[k])) != contract.SENSOR_NOT_IN_USE]
    return {"channels": channels, "warnings": ints["sensorWarnings"], "suspect_channel": ints["suspectChannel"],
            "undetermined": bool(ints["sensorProblem"]),
            "excluded": [c["channel"] for c in channels if c["status"].startswith("excluded")]}


def sensor_warning(report: dict) -> str:
    """The accelerometer check's finding in words ("" when every channel agreed)."""
    sensors = report.get("sensors") or {}
    if not sensors.get("warnings"):
        return ""
    k = sensors["suspect_channel"]
    entry = next((c for c in sensors["channels"] if c["channel"] == k), None)
    text = (f"accelerometer channel {k} disagreed with the others in {sensors['warnings']} window"
            f"{'' if sensors['warnings'] == 1 else 's'}")
    if entry is not None:
        text += f" ({entry['status']})"
    if sensors["excluded"]:
        text += "; excluded: " + ", ".join(f"channel {c}" for c in sensors["excluded"])
    return text


def stop_reason(report: dict, p: Plan) -> str:
    """Why the controller stopped in state 10 or 11, in words, from its report ("" if it did not)."""
    c = p.controller_values
    sensors = report.get("sensors") or {}
    if sensors.get("undetermined"):
        return ("the accelerometer channels left in use do not determine the six DOF (excluded: "
                + ", ".join(f"channel {k}" for k in sensors.get("excluded", [])) + ")")
    if report.get("ident_problem"):
        i = report["ident_line"]
        f = p.frequency_Hz[i - 1] if 1 <= i <= len(p.frequency_Hz) else float("nan")
        if report["ident_problem"] == 1:
            return (f"identification failed at line {i} ({f:g} Hz): signal-to-noise ratio "
                    f"{report['ident_snr'][i - 1]:.3g} below ident_min_snr {c.get('identMinSnr', 10.0):g} "
                    f"(raise ident_level or window_s, or lower the noise)")
        return (f"identification failed at line {i} ({f:g} Hz): the responses' condition number "
                f"{report['ident_condition'][i - 1]:.3g} is above ident_max_cond {c.get('identMaxCond', 1000.0):g}")
    reason = report.get("abort_reason", 0)
    if reason == 1:
        return (f"aborted: line {report['worst_line']}, DOF {report['worst_dof']} amplitude error beyond "
                f"abort_error_pct {c.get('abortErrPct', 100.0):g} %")
    if reason == 2:
        return (f"aborted: the error norm grew again after a step back ({report['error_norm_pct']:.3g} %): "
                f"the rig does not respond as the controller's model says (identification = true measures it)")
    if reason == 3:
        return (f"aborted: no improvement in {c.get('stallIterations', 3)} updates while a line-DOF is beyond "
                f"warn_error_pct {c.get('warnErrPct', 50.0):g} % (error norm {report['error_norm_pct']:.3g} %)")
    return ""


def _controller_report(controller: Instance | None, n_lines: int) -> dict:
    """:func:`controller_report` read from an fmpy instance ({} if it cannot be read)."""
    real_names, integer_names = report_variables(n_lines)
    if controller is None or controller.failed or not controller.has(real_names[-1]):
        return {}
    with contextlib.suppress(FMUError):
        return controller_report(controller.get_reals(real_names), controller.get_integers(integer_names), n_lines)
    return {}


#: how much larger than the best earlier acquisition the last one's error must be to call a run diverged
DIVERGENCE_FACTOR = 1.5
#: and by how many of the last acquisition's noise intervals (95 %): the difference of two errors each
#: known to +-u (95 %) is known to +-sqrt(2) u
NOISE_GROWTH = 2.0 ** 0.5


def noise_margins(record: IterationRecord, p: Plan) -> tuple[np.ndarray, np.ndarray]:
    """The 95 % half-widths (amplitude %, phase deg; (n_lines, 6)) the measurement noise gives each
    error of ``record``: its own intervals (the controller's noise check, and a budget's terms), else
    one window's noise as the scenario's noise model predicts it through the controller's sensor
    map; zeros without noise. The true errors carry it too: the drive was corrected from the
    measurement."""
    if record.amplitude_ci_pct is not None:
        a, ph = record.amplitude_ci_pct, record.phase_ci_deg
    elif p.scenario.noise.density > 0:      # (without noise the controller's sensor map is not read)
        a, ph = window_noise_ci(p.scenario, model.controller_sensor_map(p.controller_fmu, p.controller_values))
    else:
        a = ph = np.zeros(p.target_amplitude.shape)
    return np.nan_to_num(np.asarray(a, float)), np.nan_to_num(np.asarray(ph, float))


def judge(outcome: Outcome, records: list[IterationRecord], p: Plan) -> Outcome:
    """A campaign that ended "max-iterations" (or "converged") while its errors grew is
    "diverged": the last acquisition's largest error (measured, and true where the master
    knows it) is above :data:`DIVERGENCE_FACTOR` times the best earlier acquisition's, above the
    paper's tolerance of 3 % / 1 deg, and above the best earlier one by more than the noise can
    explain (:data:`NOISE_GROWTH` times the last acquisition's 95 % interval where its error is
    largest, :func:`noise_margins`). (One poor step that the next one repairs, as the secant
    law's first update can be, is not divergence; nor is a noise-limited error that moves within
    the noise; a run that keeps growing is.) The true error counts too: a measurement that
    converges while the motion runs away (a clipping ADC, sensors with their own errors) is what
    the test engineer must be told about. Anything else is returned unchanged."""
    if outcome.status not in GOOD_ENDINGS or len(records) < 2:
        return outcome
    last = records[-1]
    margins = None                  # the noise's intervals, read only for an error that grew
    grew = []
    for which in ("measured", "true"):
        if which == "true" and last.true_amplitude is None:
            continue
        errors = [record_errors(r, p.target_amplitude, p.target_phase_deg, which) for r in records]
        largest = [tuple(max_abs(e) or 0.0 for e in pair) for pair in errors]
        best_a, best_p = min(e[0] for e in largest[:-1]), min(e[1] for e in largest[:-1])
        a1, p1 = largest[-1]
        if a1 <= max(DIVERGENCE_FACTOR * best_a, 3.0) and p1 <= max(DIVERGENCE_FACTOR * best_p, 1.0):
            continue
        margins = margins or noise_margins(last, p)
        ea, ep = (np.nan_to_num(np.abs(np.asarray(e, float)), nan=-1.0) for e in errors[-1])
        ua, up = margins[0].flat[int(np.argmax(ea))], margins[1].flat[int(np.argmax(ep))]
        if (a1 > max(DIVERGENCE_FACTOR * best_a, 3.0, best_a + NOISE_GROWTH * ua)
                or p1 > max(DIVERGENCE_FACTOR * best_p, 1.0, best_p + NOISE_GROWTH * up)):
            grew.append(f"{which}: best {best_a:.3g} % / {best_p:.3g} deg before, {a1:.3g} % / {p1:.3g} deg "
                        f"at iteration {last.iteration}")
    if not grew:
        return outcome
    return dataclasses.replace(outcome, status="diverged",
                               message=f"the errors grew instead of falling ({'; '.join(grew)}); "
                                       f"the controller ended in {outcome.message}")
