"""Scenario files: load and validate ``scenarios/<name>.toml``.

A scenario is everything one campaign needs: which plant FMU and with what
parameters, the controller's own model of that plant (their difference is the
model mismatch the iteration must remove), the lines and their 6-DOF targets,
the controller's timing and stopping rules, the co-simulation step and time
limit, the accelerometer noise, and the assumptions behind all of it, in words.
The format, with units (every key is required unless marked optional)::

    name = "trial2"                     # a plain name (see below), equal to the file's stem
    title = "..."                       # one line
    source = "..."                      # where in the paper it comes from
    assumptions = ["...", ...]          # what the paper does not say, in words

    [plant]
    fmu = "SimplifiedPlant"             # simplified | prototype | rig | <Model> | <path.fmu>
    [plant.parameters]                  # optional; the plant FMU's parameter names
    payloadMass = 10.0                  # kg; arrays as TOML arrays, e.g.
    payloadInertia = [0.04, 0.04, 0.07] # kg m2

    [controller]
    fmu = "Controller"
    update_law = "fixed"                # "fixed": the paper's eq. (12) with the model's H;
                                        # "secant": H corrected per line by Broyden steps
    secant_min_step = 0.01              # optional (secant only): smallest step, of |target|
    gain = 1.0                          # K_j of eq. (12), 0 < gain <= 2
    max_iterations = 3                  # iterations after F0 (0: measure F0 only)
    amplitude_tolerance_pct = 0.0       # stop early when every |error| is below
    phase_tolerance_deg = 0.0           #   both (0: never stop early)
    force_limit_N = 200.0               # a drive beyond this stops the campaign
    initial_ramp_s = 1.5                # raised-cosine onset of F0
    ramp_s = 0.5                        # raised-cosine change between drive levels
    settle_s = 1.0                      # wait after a ramp before measuring (> 0)
    window_s = 0.5                      # measurement window: whole periods of every line
    noise_windows = 4                   # optional (0): drive-off windows measuring the floor first;
                                        #   they give the 95 % intervals and the noise-aware finishing
    identification = true               # optional (false): identify H at the lines before F0
                                        #   (it measures at least 4 noise-check windows)
    ident_level = 0.5                   # optional: pattern response / target norm (0, 2]
    ident_min_snr = 10.0                # optional: stop if a line's identification SNR is below
    ident_max_cond = 1000.0             # optional: ... or its response matrix's condition above
    warn_error_pct = 50.0               # optional: warn when a line-DOF |amplitude error| is beyond
    abort_error_pct = 100.0             # optional: abort (ramp to zero) when beyond (>= warn)
    growth_tolerance_pct = 0.5          # optional: error-norm growth the step control allows
    stall_iterations = 3                # optional: abort after this many updates without progress
    window_max_factor = 16              # optional: noise-limited windows double up to this factor
    [controller.model]                  # optional; the controller's model of the plant,
    payloadMass = 10.0                  #   the plant's parameter names; omitted ones
    legDamping = 0.0                    #   take the controller FMU's defaults

    [[line]]                            # one table per line, 1 to 8 lines
    frequency_Hz = 40.0
    amplitude = [0.02, 0.02, 0.02, 0.02, 0.02, 0.02]   # Ax Ay Az m/s2, Arx Ary Arz rad/s2 (0..1e3)
    phase_deg = [0, 10, 30, 45, 20, 10]                # sine phase, the paper's relative phase (-360..360)

    [stepped]                           # instead of [[line]]: a stepped-sine survey, one line at a time
    start_Hz = 20.0                     #   (steps: start/stop/steps_per_octave or frequencies_Hz; the
    stop_Hz = 200.0                     #   profile in [[stepped.breakpoint]] tables; every key and the
    steps_per_octave = 6                #   interpolation: mvp.stepped; the run: mvp.cosim.stepped);
                                        #   simulation.stop_time_s is then each step's limit
    [sweep]                             # or instead: a closed-loop swept sine (start_Hz, stop_Hz,
    start_Hz = 10.0                     #   rate_oct_per_min or rate_Hz_per_s, h_source, the law, the
    stop_Hz = 200.0                     #   bands, [[sweep.breakpoint]]: mvp.swept; the run:
    rate_oct_per_min = 2.0              #   mvp.cosim.swept, with controller.fmu = "SweepController")

    [simulation]
    step_s = 1e-4                       # communication step = controller sample period
    stop_time_s = 20.0                  # hard limit on simulated time (>= the first acquisition)
    coupling = "gauss-seidel"           # or "jacobi" (see mvp.cosim.fmpy_master)

    [sensors]                           # optional; absent: the six built-in channels
    channels = 12                       # nSensors, 6..12, of the plant and the controller: channels
                                        #   1-6 the built-in ring, 7-12 the recommended additions
    position_m = [[0.1, 0, 0.02], ...]  # optional: one [x, y, z] per channel (m, from O in {P})
    direction = [[0, 1, 0], ...]        # optional: one sensitive axis per channel (unit vectors)
                                        #   (both: the layout as mounted and as the controller knows it)
    excluded = [7]                      # optional: channels the controller leaves out (sensorEnabled 0)
    weight = [1.0, ...]                 # optional: least-squares weights, one per channel
    range_m_s2 = 98.0                   # optional: a sample beyond it is saturated (sensorRange)
    residual_limit = 4.0                # optional: inconsistent beyond this x the noise (residualLimit)
    tolerance_pct = 1.0                 # optional: ... and an apparent error beyond (sensorTolPct)
    action = "exclude"                  # optional: "exclude" (the FMU's default) or "warn"
    sensitivity_tolerance = 0.01        # optional: the sensors' class, half-widths of uniform errors as a
    transverse_tolerance = 0.01         #   certificate states them: sensitivity (relative), transverse
    misalignment_deg = 0.5              #   sensitivity and mounting tilt (per across-axis component)
    calibration = "none"                # optional: "none" (the nominal axes), "self" (refined in situ
                                        #   from drives before the campaign, the class as the prior;
                                        #   needs the class) or the path of a calibration file
                                        #   (`python -m mvp calibrate`), relative to the scenario's folder
    [[sensors.fault]]                   # optional: what a mounted sensor does that nobody was told
    channel = 7                         #   1..channels
    gain = 1.05                         #   optional (1): sensitivity factor (0: a dead channel)
    tilt_deg = 0.0                      #   optional (0): its axis tilted about the channel's radial
                                        #   line (a horizontal axis towards the vertical, a vertical
                                        #   one towards the tangential)

    [acquisition]                       # optional: the acquisition chain between platform and samples, as
    delay_samples = 2                   #   a DAQ datasheet states it: converter delay (samples of step_s),
    anti_alias_hz = 4000.0              #   the Butterworth anti-alias filter's -3 dB frequency (0: none)
    anti_alias_order = 2                #   and order (0: none); the controller undoes its response at
                                        #   every line (absent: nothing is compensated)
    delay_tolerance_samples = 0.0       # optional: how well the delay is known (uniform +-)
    anti_alias_tolerance_pct = 0.0      # optional: how well the cutoff is known (uniform +-)

    [rig]                               # optional; used only with the rig as the plant
    mode = "lockstep"                   #   (keys and defaults: mvp.rig.settings.RIG_SETTINGS_DEFAULTS)

    [noise]                             # optional; absent = no noise
    seed = 1                            # integer >= 0
    density = 1e-5                      # accelerometer noise, (m/s2)/sqrt(Hz), one-sided, white
    adc_bits = 24                       # 0: no quantisation
    adc_full_scale = 49.0               # +- m/s2 at the ADC's full scale

A malformed file raises :class:`ScenarioError` naming the file, the field and
what was expected, before anything is simulated. Parameter *names* are checked
against an FMU's model description by :func:`check_parameter_names`.

Names and paths (:func:`scenario_path`): a *plain name* (ASCII letters, digits,
``-`` and ``_``, starting with a letter or digit; no ``/``, no ``.``) means
``scenarios/<name>.toml``; anything else (and any :class:`~pathlib.Path`) is a
path and must exist as given. A scenario's ``name`` must be a plain name equal
to its file's stem: it becomes the name of its results folder.

Beyond the types, the file is held to what the FMUs would refuse later, so
that a scenario fails here with its field's name instead of at the FMU's
initialization: target amplitudes finite and at most
:data:`MAX_TARGET_AMPLITUDE`, phases within +-:data:`MAX_TARGET_PHASE_DEG`,
``settle_s`` > 0, any ``ioDelay`` (``[controller.model]``,
``[plant.parameters]``, or the rig's real-time command lead) below
``settle_s``, and the controller FMU's upper limits on its times, tolerances
and force limit. Problems that do not stop a run (a time limit shorter than
the campaign, a tolerance that can never stop it early) are listed by
:func:`warnings`.

Command-line overrides (:meth:`Scenario.with_overrides`) go through the same
field rules and the same cross-field check; their errors name the field with
its option, e.g. ``simulation.stop_time_s (--stop-time)``, and say they come
from the command line.
"""
from __future__ import annotations

import copy
import dataclasses
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from mvp import contract
from mvp.contract import DOF_NAMES, DOF_UNITS, MAX_LINES, start_values  # noqa: F401  (re-exported)
from mvp.paths import SCENARIOS_DIR
from mvp.tables import ScenarioError, Table, field_error, read_toml  # noqa: F401  (ScenarioError re-exported)
from mvp.rig.settings import RIG_SETTINGS_DEFAULTS, RIG_SETTINGS_RULES, rig_setting_problem
from mvp import stepped as _stepped
from mvp.stepped import SteppedSpec
from mvp import swept as _swept
from mvp.swept import SweepSpec

COUPLINGS = ("gauss-seidel", "jacobi")

#: a scenario name: what ``scenarios/<name>.toml`` and ``results/<name>/`` are made of
PLAIN_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]*")
#: largest target amplitude accepted (m/s2 for Ax Ay Az, rad/s2 for Arx Ary Arz). A sanity bound,
#: not the platform's envelope (the force limit guards that, from F0 = H A, when the campaign is
#: planned): micro-vibration targets are 1e-3 to 1e-1 (the paper's 0.01-0.06), the virtual
#: prototype is characterised up to 3000 times those (180 m/s2, modelica/README.md), and 1e3 m/s2 (about
#: 100 g) is already 16 mm of stroke at 40 Hz and 1 m at the platform's 5 Hz first mode.
MAX_TARGET_AMPLITUDE = 1.0e3
#: largest |target phase| accepted (deg): one turn either way (the controller FMU refuses >= 1e6)
MAX_TARGET_PHASE_DEG = 360.0
#: the controller FMU's limits (modelica/MVP/ControlFunctions.mo, parameterProblem): its times
#: (settleTime, windowTime, rampTime, initialRampTime) below 1e4 s, tolerances and secantMinStep
#: below 1e6, forceLimit below 1e9 N, samplePeriod below 1 s
_FMU_MAX_TIME_S, _FMU_MAX_TOLERANCE, _FMU_MAX_FORCE_N, _FMU_MAX_STEP_S = 1.0e4, 1.0e6, 1.0e9, 1.0


@dataclass(frozen=True)
class Line:
    """One spectral line: frequency (Hz) and its 6-DOF target (amplitude, sine phase in deg)."""
    frequency_Hz: float
    amplitude: tuple[float, ...]      # 6: Ax Ay Az (m/s2), Arx Ary Arz (rad/s2)
    phase_deg: tuple[float, ...]      # 6: deg


# The spec dataclasses' field names are the TOML keys of their tables: with_overrides rebuilds a
# table from a spec (dataclasses.asdict) and parses it again.

@dataclass(frozen=True)
class PlantSpec:
    fmu: str                                  # alias, model name or path (see mvp.cosim.campaign.resolve_plant)
    parameters: dict[str, Any] = field(default_factory=dict)


UPDATE_LAWS = {"fixed": 0, "secant": 1}   # -> the controller FMU's modelUpdate


@dataclass(frozen=True)
class ControllerSpec:
    fmu: str
    update_law: str               # "fixed" (paper, eq. 12) | "secant"
    gain: float
    max_iterations: int
    amplitude_tolerance_pct: float
    phase_tolerance_deg: float
    force_limit_N: float
    initial_ramp_s: float
    ramp_s: float
    settle_s: float
    window_s: float
    model: dict[str, Any] = field(default_factory=dict)   # the controller's plant model parameters
    secant_min_step: float = 0.01
    # optional: None leaves the controller FMU's own default (modelica/MVP/Controller.mo)
    noise_windows: int | None = None
    identification: bool | None = None
    ident_level: float | None = None
    ident_min_snr: float | None = None
    ident_max_cond: float | None = None
    warn_error_pct: float | None = None
    abort_error_pct: float | None = None
    growth_tolerance_pct: float | None = None
    stall_iterations: int | None = None
    window_max_factor: int | None = None


@dataclass(frozen=True)
class SensorFault:
    channel: int                  # 1-based
    gain: float = 1.0             # sensitivity factor of the mounted sensor (0: dead)
    tilt_deg: float = 0.0         # its axis tilted about the channel's radial line


SENSOR_ACTIONS = {"warn": 0, "exclude": 1}   # -> the controller FMU's sensorAction
#: [sensors] calibration values that are not a file
CALIBRATION_METHODS = ("none", "self")


@dataclass(frozen=True)
class SensorSpec:
    """The accelerometers: how many, where (None: the FMUs' defaults), what the controller does
    with them, and faults of the mounted sensors (applied to the plant only)."""
    channels: int = 6
    position_m: tuple[tuple[float, float, float], ...] | None = None
    direction: tuple[tuple[float, float, float], ...] | None = None
    excluded: tuple[int, ...] = ()
    weight: tuple[float, ...] | None = None
    range_m_s2: float | None = None
    residual_limit: float | None = None
    tolerance_pct: float | None = None
    action: str | None = None
    fault: tuple[SensorFault, ...] = ()
    # the sensors' class (None: not stated) and where the controller's axes come from
    sensitivity_tolerance: float | None = None
    transverse_tolerance: float | None = None
    misalignment_deg: float | None = None
    calibration: str = "none"             # "none" | "self" | a calibration file (absolute path)

    @property
    def class_stated(self) -> bool:
        return self.sensitivity_tolerance is not None


@dataclass(frozen=True)
class AcquisitionSpec:
    """The acquisition chain as a datasheet states it (the controller compensates it)."""
    delay_samples: float = 0.0
    anti_alias_hz: float = 0.0
    anti_alias_order: int = 0
    delay_tolerance_samples: float = 0.0
    anti_alias_tolerance_pct: float = 0.0


@dataclass(frozen=True)
class SimulationSpec:
    step_s: float
    stop_time_s: float
    coupling: str


@dataclass(frozen=True)
class NoiseSpec:
    seed: int = 0
    density: float = 0.0          # (m/s2)/sqrt(Hz), one-sided
    adc_bits: int = 0             # 0: no quantisation
    adc_full_scale: float = 0.0   # +- m/s2

    @property
    def enabled(self) -> bool:
        return self.density > 0 or self.adc_bits > 0


#: with_overrides keyword -> (the field it replaces, the command-line option that gives it)
OVERRIDE_OPTIONS = {
    "plant": ("plant.fmu", "--plant"),
    "seed": ("noise.seed", "--seed"),
    "noise": ("noise", "--no-noise"),
    "max_iterations": ("controller.max_iterations", "--max-iterations"),
    "stop_time_s": ("simulation.stop_time_s", "--stop-time"),
    "update_law": ("controller.update_law", "--update-law"),
}


@dataclass(frozen=True)
class Scenario:
    name: str
    path: Path
    title: str
    source: str
    assumptions: tuple[str, ...]
    plant: PlantSpec
    controller: ControllerSpec
    lines: tuple[Line, ...]
    simulation: SimulationSpec
    noise: NoiseSpec
    rig: dict[str, Any] = field(default_factory=dict)   # settings of the rig emulator (PLANT=rig)
    sensors: SensorSpec = field(default_factory=SensorSpec)
    acquisition: AcquisitionSpec | None = None    # None: no chain stated, nothing compensated
    #: a stepped-sine survey (mvp.stepped): ``lines`` is then its first step's line; None: fixed lines
    stepped: SteppedSpec | None = None
    #: a closed-loop swept sine (mvp.swept): ``lines`` is then the line at its start frequency
    sweep: SweepSpec | None = None

    @property
    def n_lines(self) -> int:
        return len(self.lines)

    def with_overrides(self, *, plant: str | None = None, seed: int | None = None,
                       noise: bool | None = None, max_iterations: int | None = None,
                       stop_time_s: float | None = None, update_law: str | None = None) -> "Scenario":
        """A copy with command-line overrides applied (None: keep the file's value; ``noise=False``
        removes the noise, keeping its seed).

        The overridden tables are rebuilt and parsed by the same rules as the file's, then the
        cross-field check runs on the result: :class:`ScenarioError` names the field with its
        option (``simulation.stop_time_s (--stop-time)``) and says it came from the command line.
        One rule is relaxed for a time limit given here: it may end the run before the first
        acquisition (a deliberately short run; :func:`warnings` says so)."""
        given = {"plant": plant, "seed": seed, "noise": noise, "max_iterations": max_iterations,
                 "stop_time_s": stop_time_s, "update_law": update_law}
        origins = {OVERRIDE_OPTIONS[k][0]: OVERRIDE_OPTIONS[k][1] for k, v in given.items() if v is not None}
        raw_plant = {"fmu": self.plant.fmu, "parameters": copy.deepcopy(self.plant.parameters)}
        raw_controller = {k: v for k, v in dataclasses.asdict(self.controller).items() if v is not None}
        if self.sweep is not None:       # a sweep's file holds none of the fixed-line fields (an override is refused)
            raw_controller = {k: v for k, v in raw_controller.items() if k not in (*SWEEP_UNREAD, *_SWEEP_REFUSED)}
        raw_simulation = dataclasses.asdict(self.simulation)
        raw_noise = dataclasses.asdict(self.noise)
        if plant is not None:
            raw_plant["fmu"] = plant
        if seed is not None:
            raw_noise["seed"] = seed
        if noise is not None:
            if not isinstance(noise, bool):
                raise field_error(self.path, "noise", "True or False (False: no noise)", noise, origins)
            if not noise:
                raw_noise = dataclasses.asdict(NoiseSpec(seed=raw_noise["seed"]))
        if max_iterations is not None:
            raw_controller["max_iterations"] = max_iterations
        if stop_time_s is not None:
            raw_simulation["stop_time_s"] = stop_time_s
        if update_law is not None:
            raw_controller["update_law"] = update_law
        new_plant = _plant(Table(self.path, "plant", raw_plant, origins))
        new_controller = _controller(Table(self.path, "controller", raw_controller, origins),
                                     sweep=self.sweep is not None)
        new_simulation = _simulation(Table(self.path, "simulation", raw_simulation, origins))
        new_noise = _noise(Table(self.path, "noise", raw_noise, origins))
        _check_consistency(self.path, new_plant, new_controller, self.lines, new_simulation, self.rig, origins)
        return dataclasses.replace(self, plant=new_plant, controller=new_controller, simulation=new_simulation,
                                   noise=new_noise)

    def first_acquisition_s(self) -> float:
        """Simulated time (s) by which the first window (of F0) has been evaluated: the noise check
        and identification if any, initial ramp, settling, one window, and the controller tick that
        evaluates the window."""
        return _first_acquisition_s(self.controller, self.simulation.step_s)

    def campaign_time_s(self) -> float:
        """Simulated time (s) the campaign needs if it runs every iteration: the noise check and
        identification if any, the initial ramp, settling and window of F0, then per iteration a
        ramp, settling and a window; plus, as the controller FMU runs, one tick per acquisition
        that evaluates its window and one tick at which the final state (finished iterations)
        shows. A time limit of at least this ends the run with the controller's own ending, not
        at the limit. With a noise check the noise-aware finishing may lengthen the windows once
        the errors are noise sized (doubling per update, up to window_max_factor): the time
        counts the longest they can be, window j at most min(2^j, window_max_factor) windows."""
        c, h, n = self.controller, self.simulation.step_s, self.controller.max_iterations
        longest = c.window_max_factor or contract.WINDOW_MAX_FACTOR
        # (a noise-free simulation measures a zero floor: nothing is ever noise sized, no window grows)
        grows = bool(_check_windows(c)) and self.noise.enabled
        extra = sum(min(2 ** j, longest) - 1 for j in range(1, n + 1)) if grows else 0
        samples = (_pre_drive_samples(c, h) + _samples(c.initial_ramp_s + c.settle_s + c.window_s, h)
                   + n * _samples(c.ramp_s + c.settle_s + c.window_s, h) + extra * _samples(c.window_s, h)
                   + (n + 1) + 1)
        return _samples_to_s(samples, h)


def _pre_drive_samples(c: ControllerSpec, h: float) -> int:
    """Samples before the ramp to F0 begins, the ticks evaluating windows included: the noise
    check (noise_windows back-to-back windows, drive off) and, with the identification, six
    pattern levels (the first ramped in over initial_ramp_s, the others over ramp_s, each
    settled and measured); the ramp to F0 then takes ramp_s instead of initial_ramp_s."""
    windows = _check_windows(c)
    samples = windows * _samples(c.window_s, h) + (1 if windows else 0)
    if c.identification:
        samples += (_samples(c.initial_ramp_s + c.settle_s + c.window_s, h)
                    + 5 * _samples(c.ramp_s + c.settle_s + c.window_s, h) + 6)
        samples += _samples(c.ramp_s, h) - _samples(c.initial_ramp_s, h)
    return samples


def _check_windows(c: ControllerSpec) -> int:
    """The noise-check windows the controller measures: noise_windows, at least
    ControlFunctions.identificationNoiseWindows (4) with the identification."""
    n = c.noise_windows or 0
    return max(n, contract.IDENTIFICATION_NOISE_WINDOWS) if c.identification else n


def _first_acquisition_s(c: ControllerSpec, h: float) -> float:
    """Simulated time (s) by which F0's window has been evaluated (see Scenario.first_acquisition_s)."""
    return _samples_to_s(_pre_drive_samples(c, h) + _samples(c.initial_ramp_s + c.settle_s + c.window_s, h) + 1, h)


def _samples(duration_s: float, step_s: float) -> int:
    return int(round(duration_s / step_s))


def _samples_to_s(samples: int, step_s: float) -> float:
    return round(samples * step_s, 12)


def warnings(scenario: Scenario) -> list[str]:
    """Non-fatal problems of ``scenario``, one sentence each (empty if none): the run goes ahead,
    but not as the file suggests. A time limit far beyond the campaign is not one (the run ends
    when the controller does)."""
    out: list[str] = []
    c, s = scenario.controller, scenario.simulation
    needed, first = scenario.campaign_time_s(), scenario.first_acquisition_s()
    n = c.max_iterations
    early = c.amplitude_tolerance_pct > 0 and c.phase_tolerance_deg > 0
    if s.stop_time_s < first:
        out.append(f"simulation.stop_time_s = {s.stop_time_s:g} s is shorter than the first acquisition needs "
                   f"({first:g} s: {'noise check, ' if _check_windows(c) else ''}{'identification, ' if c.identification else ''}"
                   f"initial ramp, settling, one window): the run will end at the time limit "
                   f"before anything is measured")
    elif s.stop_time_s < needed:
        out.append(f"simulation.stop_time_s = {s.stop_time_s:g} s is shorter than the campaign needs "
                   f"({needed:g} s for {n} iteration{'' if n == 1 else 's'}): the run will end at the time limit"
                   + (" unless it converges earlier" if early else ""))
    if scenario.acquisition is None and scenario.plant.fmu in ("prototype", "VirtualPrototype", "rig",
                                                                  "HardwareAdapter"):
        out.append(f"plant {scenario.plant.fmu!r} is the rig as built, but the scenario states no [acquisition] "
                   f"chain: the measured phases carry the anti-alias filter's and the converter's lag, and the "
                   f"platform will lead the targets by it")
    if (c.amplitude_tolerance_pct > 0) != (c.phase_tolerance_deg > 0):
        zero = "phase_tolerance_deg" if c.amplitude_tolerance_pct > 0 else "amplitude_tolerance_pct"
        other = "amplitude_tolerance_pct" if zero == "phase_tolerance_deg" else "phase_tolerance_deg"
        out.append(f"controller.{other} = {getattr(c, other):g} has no effect while controller.{zero} = 0: "
                   f"the campaign stops early only when both errors are below both tolerances")
    return out


# ---------------------------------------------------------------------------
# names, paths, files

def is_plain_name(text: Any) -> bool:
    """True for a scenario name: ASCII letters, digits, ``-`` and ``_``, starting with a letter or
    digit (so no ``/``, no ``.``, not empty): ``scenarios/<name>.toml`` and ``results/<name>/``."""
    return isinstance(text, str) and PLAIN_NAME.fullmatch(text) is not None


def scenario_path(name_or_path: str | Path) -> Path:
    """``"trial2"`` (a plain name, see :func:`is_plain_name`) -> ``scenarios/trial2.toml``;
    anything else (``"mydir/trial2"``, ``"x.toml"``, any :class:`~pathlib.Path`) is a path, returned
    as given (:func:`load` requires it to exist; it never falls back to ``scenarios/``)."""
    if isinstance(name_or_path, str) and is_plain_name(name_or_path):
        return SCENARIOS_DIR / f"{name_or_path}.toml"
    return Path(name_or_path)


def _scenario_files() -> list[Path]:
    return sorted(SCENARIOS_DIR.glob("*.toml"))


def available() -> list[str]:
    """Names of the scenarios under ``scenarios/`` (the stems of its ``*.toml`` files)."""
    return [p.stem for p in _scenario_files()]


def load_all() -> tuple[list[Scenario], list[ScenarioError]]:
    """Every scenario under ``scenarios/``: (those that load, the errors of those that do not;
    each error's ``path`` names its file), both in file-name order."""
    good: list[Scenario] = []
    bad: list[ScenarioError] = []
    for path in _scenario_files():
        try:
            good.append(load(path))
        except ScenarioError as exc:
            bad.append(exc)
    return good, bad


def load(name_or_path: str | Path) -> Scenario:
    """Read and validate a scenario (a name or a path, see :func:`scenario_path`); raises
    :class:`ScenarioError` if it does not exist or is malformed."""
    path = scenario_path(name_or_path)
    if not path.is_file():
        known = ", ".join(available())
        if isinstance(name_or_path, str) and is_plain_name(name_or_path):
            raise ScenarioError(path, "<file>", f"the name of a scenario in {SCENARIOS_DIR} (known: {known})",
                                name_or_path)
        raise ScenarioError(path, "<file>", f"an existing scenario file at this path ({str(name_or_path)!r} is not "
                            f"a plain scenario name, so it is taken as a path; a name has only letters, digits, "
                            f"'-' and '_' and means scenarios/<name>.toml, known: {known})",
                            "a directory" if path.is_dir() else "no such file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(path, "<file>", f"a readable UTF-8 text file ({exc})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(path, "<file>", f"valid TOML ({exc})") from None
    return parse(data, path)


# ---------------------------------------------------------------------------
# the tables: one definition of every field's rule, used for the file and for the overrides

def _plant(t: Table) -> PlantSpec:
    spec = PlantSpec(fmu=t.string("fmu"), parameters=t.table("parameters", optional=True).parameters())
    t.finish()
    return spec


#: what a swept sine's ControllerSpec holds for the fixed-line fields it does not read (no iteration,
#: no stop rule: the SweepController's law, gain and bands are [sweep]'s); given in its [controller],
#: they are refused (:func:`_controller`)
SWEEP_UNREAD = {"update_law": "fixed", "gain": 1.0, "max_iterations": 0, "amplitude_tolerance_pct": 0.0,
                "phase_tolerance_deg": 0.0}
#: ... and the fixed-line fields a sweep refuses besides those (the Controller's; absent: None anyway)
_SWEEP_REFUSED = ("secant_min_step", "noise_windows", "identification", "ident_level", "ident_min_snr",
                  "ident_max_cond", "warn_error_pct", "abort_error_pct", "growth_tolerance_pct", "stall_iterations",
                  "window_max_factor")


def _controller(t: Table, sweep: bool = False) -> ControllerSpec:
    """``[controller]``; of a swept sine (``sweep``), only what the sweep reads: ``fmu``,
    ``force_limit_N``, the ramps and ``settle_s``, ``window_s`` (optional, 1 s: the in-situ
    calibration's window, ``sensors.calibration = "self"``) and ``[controller.model]``."""
    fmu_time = dict(maximum=_FMU_MAX_TIME_S, strict_maximum=True, what="a time in s")
    tolerance = dict(minimum=0.0, maximum=_FMU_MAX_TOLERANCE, strict_maximum=True)
    if sweep:
        for key in (*SWEEP_UNREAD, *_SWEEP_REFUSED):
            if t.has(key):
                raise t.error(key, "no such field in a swept sine's [controller] (a fixed-line campaign's, which "
                              "the SweepController does not read: its law, gain, tolerances and bands are "
                              "[sweep]'s law, gain, alpha, amplitude_tolerance_pct, ...)", t.raw(key))
    fmu = t.string("fmu")
    if sweep:
        iteration = dict(SWEEP_UNREAD)
    else:
        iteration = dict(update_law=t.string("update_law", tuple(UPDATE_LAWS)),
                         gain=t.number("gain", minimum=0.0, strict_minimum=True, maximum=2.0),
                         max_iterations=t.integer("max_iterations", minimum=0, maximum=100),
                         amplitude_tolerance_pct=t.number("amplitude_tolerance_pct", **tolerance),
                         phase_tolerance_deg=t.number("phase_tolerance_deg", **tolerance))
    spec = ControllerSpec(
        fmu=fmu, **iteration,
        secant_min_step=t.number("secant_min_step", default=0.01, **tolerance),
        force_limit_N=t.number("force_limit_N", minimum=0.0, strict_minimum=True, maximum=_FMU_MAX_FORCE_N,
                               strict_maximum=True, what="a force in N"),
        initial_ramp_s=t.number("initial_ramp_s", minimum=0.0, **fmu_time),
        ramp_s=t.number("ramp_s", minimum=0.0, **fmu_time),
        settle_s=t.number("settle_s", minimum=0.0, strict_minimum=True, **fmu_time,
                          why="the controller measures only after the drive has settled after each ramp, "
                              "and its ioDelay (default 0) must be below settle_s"),
        window_s=t.number("window_s", minimum=0.0, strict_minimum=True, **fmu_time,
                          **({"default": 1.0} if sweep else {})),
        model=t.table("model", optional=True).parameters(),
        **_guards(t),
    )
    t.finish()
    if (spec.warn_error_pct is not None and spec.abort_error_pct is not None
            and spec.abort_error_pct < spec.warn_error_pct):
        raise t.error("abort_error_pct", f"a percentage >= warn_error_pct ({spec.warn_error_pct:g})",
                      spec.abort_error_pct)
    return spec


def _guards(t: Table) -> dict[str, Any]:
    """The optional fields of the noise check, the identification, the guards and the finishing
    (absent: None, the controller FMU's default)."""
    def opt(key, parse, **rule):
        return parse(key, **rule) if t.has(key) else None
    identification = None
    if t.has("identification"):
        identification = t.raw("identification")
        if not isinstance(identification, bool):
            raise t.error("identification", "true or false", identification)
    big = dict(maximum=1.0e30, strict_maximum=True)
    return dict(
        noise_windows=opt("noise_windows", t.integer, minimum=0, maximum=1000),
        identification=identification,
        ident_level=opt("ident_level", t.number, minimum=0.0, strict_minimum=True, maximum=2.0),
        ident_min_snr=opt("ident_min_snr", t.number, minimum=0.0, **big),
        ident_max_cond=opt("ident_max_cond", t.number, minimum=1.0, **big),
        warn_error_pct=opt("warn_error_pct", t.number, minimum=0.0, strict_minimum=True, **big),
        abort_error_pct=opt("abort_error_pct", t.number, minimum=0.0, strict_minimum=True, **big),
        growth_tolerance_pct=opt("growth_tolerance_pct", t.number, minimum=0.0, **big),
        stall_iterations=opt("stall_iterations", t.integer, minimum=1, maximum=1000),
        window_max_factor=opt("window_max_factor", t.integer, minimum=1, maximum=64),
    )


def _lines(path: Path, raw_lines: Any, top: Table) -> list[Line]:
    if not isinstance(raw_lines, list) or not 1 <= len(raw_lines) <= MAX_LINES:
        raise top.error("line", f"1 to {MAX_LINES} [[line]] tables",
                        f"{len(raw_lines)} lines" if isinstance(raw_lines, list) else raw_lines)
    lines = []
    for i, raw in enumerate(raw_lines):
        lt = Table(path, f"line[{i + 1}]", raw)
        lines.append(Line(
            frequency_Hz=lt.number("frequency_Hz", minimum=0.0, strict_minimum=True, what="a frequency in Hz"),
            amplitude=lt.vector("amplitude", 6, "amplitudes, m/s2 and rad/s2", names=DOF_NAMES, minimum=0.0,
                                 maximum=MAX_TARGET_AMPLITUDE,
                                 why=f"{MAX_TARGET_AMPLITUDE:g} m/s2 is about 100 g, far beyond any "
                                     f"micro-vibration target: mvp.scenario.MAX_TARGET_AMPLITUDE"),
            phase_deg=lt.vector("phase_deg", 6, "sine phases in deg", names=DOF_NAMES, minimum=-MAX_TARGET_PHASE_DEG,
                                 maximum=MAX_TARGET_PHASE_DEG),
        ))
        lt.finish()
    return lines


def _simulation(t: Table) -> SimulationSpec:
    spec = SimulationSpec(
        step_s=t.number("step_s", minimum=0.0, strict_minimum=True, maximum=_FMU_MAX_STEP_S, strict_maximum=True,
                        what="a step in s"),
        stop_time_s=t.number("stop_time_s", minimum=0.0, strict_minimum=True, what="a time in s"),
        coupling=t.string("coupling", COUPLINGS),
    )
    t.finish()
    return spec


def _noise(t: Table) -> NoiseSpec:
    spec = NoiseSpec(
        seed=t.integer("seed", minimum=0),
        density=t.number("density", minimum=0.0, what="a noise density in (m/s2)/sqrt(Hz)"),
        adc_bits=t.integer("adc_bits", minimum=0, maximum=32),
        adc_full_scale=t.number("adc_full_scale", minimum=0.0, what="a full scale in m/s2"),
    )
    if spec.adc_bits > 0 and spec.adc_full_scale <= 0:
        raise t.error("adc_full_scale", "a full scale > 0 m/s2 when adc_bits > 0", spec.adc_full_scale)
    t.finish()
    return spec


def parse(data: dict[str, Any], path: Path | str) -> Scenario:
    """Validate the TOML content ``data`` of the file ``path`` into a :class:`Scenario`."""
    path = Path(path)
    top = Table(path, "", data)

    name = top.string("name")
    if not is_plain_name(name):
        raise top.error("name", "a plain name (ASCII letters, digits, '-' and '_', starting with a letter or "
                                "digit; it names the results folder)", name)
    if name != path.stem:
        raise top.error("name", f"the file's stem {path.stem!r}", name)
    title = top.string("title")
    source = top.string("source")
    assumptions = top.raw("assumptions")
    if not (isinstance(assumptions, list) and assumptions
            and all(isinstance(a, str) and a.strip() for a in assumptions)):
        raise top.error("assumptions", "a non-empty array of sentences (strings)", assumptions)

    plant = _plant(top.table("plant"))
    controller = _controller(top.table("controller"), sweep=top.has("sweep"))
    simulation = _simulation(top.table("simulation"))
    survey = sweep = None
    if top.has("stepped"):        # a survey: one line at a time, the first step's stands for the file
        if top.has("line"):
            raise top.error("line", "no [[line]] tables beside [stepped] (the survey's profile gives each step's "
                            "line)")
        survey = _stepped.parse(top.table("stepped"), controller.window_s, simulation.step_s,
                                MAX_TARGET_AMPLITUDE, MAX_TARGET_PHASE_DEG)
        lines = [step_line(survey, 0)]
    elif top.has("sweep"):        # a swept sine: the line at the start frequency stands for the file
        if top.has("line"):
            raise top.error("line", "no [[line]] tables beside [sweep] (the sweep's profile gives the target)")
        sweep = _swept.parse(top.table("sweep"), path.parent, simulation.step_s, MAX_TARGET_AMPLITUDE,
                             MAX_TARGET_PHASE_DEG)
        amplitude, phase = sweep.profile(sweep.start_Hz)
        lines = [Line(frequency_Hz=sweep.start_Hz, amplitude=tuple(float(v) for v in amplitude),
                      phase_deg=tuple(float(v) for v in phase))]
        needed = controller.initial_ramp_s + controller.settle_s + sweep.duration_s + controller.ramp_s
        if simulation.stop_time_s < needed:
            raise field_error(path, "simulation.stop_time_s", f"at least the sweep's {needed:g} s (initial_ramp_s + "
                              f"settle_s + the sweep + ramp_s)", simulation.stop_time_s)
    else:
        lines = _lines(path, top.raw("line"), top)
    noise = _noise(top.table("noise")) if top.has("noise") else NoiseSpec()
    rig = _rig_settings(top.table("rig", optional=True))
    sensors = _sensors(top.table("sensors", optional=True))
    acquisition = _acquisition(top.table("acquisition")) if top.has("acquisition") else None
    top.finish()

    _check_consistency(path, plant, controller, lines, simulation, rig)
    for section, params in (("plant.parameters", plant.parameters), ("controller.model", controller.model)):
        clash = sorted(set(params) & set(SENSOR_PARAMETERS))
        if clash and sensors != SensorSpec():
            raise ScenarioError(path, f"{section}.{clash[0]}", "no accelerometer parameter beside a [sensors] "
                                "table (the table sets nSensors, sensorPosition and sensorDirection of both FMUs)")
    return Scenario(name=name, path=path, title=title, source=source,
                    assumptions=tuple(a.strip() for a in assumptions), plant=plant, controller=controller,
                    lines=tuple(lines), simulation=simulation, noise=noise, rig=rig, sensors=sensors,
                    acquisition=acquisition, stepped=survey, sweep=sweep)


def fixed_lines(scenario: Scenario, tool: str) -> Scenario:
    """``scenario`` if it has fixed lines; a :class:`ScenarioError` naming ``tool`` for a stepped-sine
    survey, which only ``simulate`` and ``check`` run (one campaign per step): a tool that packages
    or compares one campaign would otherwise take its first step alone."""
    if scenario.stepped is not None:
        raise ScenarioError(scenario.path, "stepped", f"[[line]] tables: {tool} runs one fixed-line campaign; a "
                            "[stepped] survey runs through `python -m mvp simulate` (one campaign per step)")
    if scenario.sweep is not None:
        raise ScenarioError(scenario.path, "sweep", f"[[line]] tables: {tool} runs one fixed-line campaign; a "
                            "[sweep] runs through `python -m mvp simulate` (the SweepController FMU)")
    return scenario


def step_line(survey: SteppedSpec, k: int) -> Line:
    """The line of step ``k`` (0-based) of a stepped survey: its frequency and the profile there."""
    amplitude, phase = survey.target(k)
    return Line(frequency_Hz=survey.frequencies_Hz[k], amplitude=amplitude, phase_deg=phase)


def step_scenario(scenario: Scenario, k: int) -> Scenario:
    """The one-line scenario of step ``k`` (0-based) of ``scenario``'s survey: a campaign of its own."""
    return dataclasses.replace(scenario, lines=(step_line(scenario.stepped, k),))


def _acquisition(t: Table) -> AcquisitionSpec:
    """The ``[acquisition]`` table: the chain between the platform and the samples."""
    spec = AcquisitionSpec(
        delay_samples=t.number("delay_samples", minimum=0.0, maximum=1000.0, what="a delay in samples"),
        anti_alias_hz=t.number("anti_alias_hz", minimum=0.0, maximum=1.0e9, strict_maximum=True,
                               what="a frequency in Hz (0: no filter)"),
        anti_alias_order=t.integer("anti_alias_order", minimum=0, maximum=8),
        delay_tolerance_samples=t.number("delay_tolerance_samples", minimum=0.0, maximum=1000.0, default=0.0,
                                         what="a tolerance in samples"),
        anti_alias_tolerance_pct=t.number("anti_alias_tolerance_pct", minimum=0.0, maximum=50.0, default=0.0,
                                          what="a tolerance in %"),
    )
    if (spec.anti_alias_hz > 0) != (spec.anti_alias_order > 0):
        raise t.error("anti_alias_order", "an order > 0 with anti_alias_hz > 0, and 0 with anti_alias_hz = 0",
                      spec.anti_alias_order)
    t.finish()
    return spec


#: the FMU parameters the [sensors] table sets
SENSOR_PARAMETERS = ("nSensors", "sensorPosition", "sensorDirection")


def _sensors(t: Table) -> SensorSpec:
    """The ``[sensors]`` table (empty: the defaults, six channels)."""
    if not t.data:
        return SensorSpec()
    n = t.integer("channels", minimum=contract.MIN_SENSORS, maximum=contract.MAX_SENSORS, default=6)

    def rows(key: str, what: str):
        if not t.has(key):
            return None
        value = t.raw(key)
        ok = (isinstance(value, list) and len(value) == n and all(
            isinstance(r, list) and len(r) == 3 and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in r)
            for r in value))
        if not ok:
            raise t.error(key, f"{n} rows (one per channel) of 3 finite numbers ({what})", value)
        return tuple(tuple(float(v) for v in r) for r in value)

    position = rows("position_m", "x, y, z in m from O in {P}")
    direction = rows("direction", "a sensitive axis in {P}")
    if direction is not None:
        for k, d in enumerate(direction):
            if abs(math.sqrt(sum(v * v for v in d)) - 1.0) > 1e-6:
                raise t.error("direction", f"unit vectors (row {k + 1} has length "
                              f"{math.sqrt(sum(v * v for v in d)):.6g}; a sensitivity error is a [[sensors.fault]])",
                              list(direction[k]))
    excluded = t.raw("excluded", [])
    if not (isinstance(excluded, list) and all(isinstance(k, int) and not isinstance(k, bool) and 1 <= k <= n
                                               for k in excluded) and len(set(excluded)) == len(excluded)):
        raise t.error("excluded", f"distinct channel numbers 1..{n}", excluded)
    if n - len(excluded) < contract.MIN_SENSORS:
        raise t.error("excluded", f"at most {n - contract.MIN_SENSORS} channels (six must remain)", excluded)
    weight = None
    if t.has("weight"):
        weight = t.raw("weight")
        if not (isinstance(weight, list) and len(weight) == n and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0
                for v in weight)):
            raise t.error("weight", f"{n} numbers > 0 (one per channel)", weight)
        weight = tuple(float(v) for v in weight)
    big = dict(maximum=1.0e15, strict_maximum=True)
    spec = SensorSpec(
        channels=n, position_m=position, direction=direction, excluded=tuple(excluded), weight=weight,
        range_m_s2=t.number("range_m_s2", minimum=0.0, strict_minimum=True, what="an acceleration in m/s2",
                            **big) if t.has("range_m_s2") else None,
        residual_limit=t.number("residual_limit", minimum=0.0, **big) if t.has("residual_limit") else None,
        tolerance_pct=t.number("tolerance_pct", minimum=0.0, **big) if t.has("tolerance_pct") else None,
        action=t.string("action", tuple(SENSOR_ACTIONS)) if t.has("action") else None,
        fault=_sensor_faults(t, n),
        **_sensor_class(t),
    )
    t.finish()
    return spec


def _sensor_class(t: Table) -> dict[str, Any]:
    """The sensors' tolerance class and the calibration of ``[sensors]``."""
    keys = ("sensitivity_tolerance", "transverse_tolerance", "misalignment_deg")
    given = [k for k in keys if t.has(k)]
    out: dict[str, Any] = {}
    if given and len(given) != len(keys):
        missing = next(k for k in keys if k not in given)
        raise t.error(missing, f"the whole class ({', '.join(keys)}) when {given[0]} is given")
    if given:
        out["sensitivity_tolerance"] = t.number("sensitivity_tolerance", minimum=0.0, maximum=0.5,
                                                what="a relative half-width (0.01 = +-1 %)")
        out["transverse_tolerance"] = t.number("transverse_tolerance", minimum=0.0, maximum=0.5,
                                               what="a relative half-width per across-axis component")
        out["misalignment_deg"] = t.number("misalignment_deg", minimum=0.0, maximum=20.0, what="an angle in deg")
    if t.has("calibration"):
        value = t.raw("calibration")
        if not isinstance(value, str) or not value.strip():
            raise t.error("calibration", '"none", "self" or the path of a calibration file', value)
        if value not in CALIBRATION_METHODS:
            path = (t.path.parent / value).resolve()
            if not path.is_file():
                raise t.error("calibration", '"none", "self" or a calibration file that exists (relative to the '
                              f"scenario's folder: {path})", value)
            value = str(path)
        elif value == "self" and not given:
            raise t.error("calibration", 'the sensors\' class beside "self" (sensitivity_tolerance, '
                          "transverse_tolerance, misalignment_deg: the prior of the refinement)", value)
        out["calibration"] = value
    return out


def _sensor_faults(t: Table, n: int) -> tuple[SensorFault, ...]:
    raw = t.raw("fault", [])
    if not isinstance(raw, list):
        raise t.error("fault", "[[sensors.fault]] tables", raw)
    faults = []
    for i, item in enumerate(raw):
        ft = Table(t.path, f"{t.prefix}.fault[{i + 1}]", item, t.origins)
        faults.append(SensorFault(
            channel=ft.integer("channel", minimum=1, maximum=n),
            gain=ft.number("gain", minimum=0.0, maximum=10.0, default=1.0),
            tilt_deg=ft.number("tilt_deg", minimum=-90.0, maximum=90.0, default=0.0, what="an angle in deg")))
        ft.finish()
    channels = [f.channel for f in faults]
    if len(set(channels)) != len(channels):
        raise t.error("fault", "one [[sensors.fault]] per channel", channels)
    return tuple(faults)


def _rig_settings(t: Table) -> dict[str, Any]:
    """The ``[rig]`` table, checked against the rig emulator's settings, their types and their
    ranges (mvp.rig.settings.RIG_SETTINGS_RULES: the modes, probabilities 0..1, a real-time factor
    > 0, times >= 0)."""
    if not t.data:
        return {}
    out = {}
    for key in list(t.data):
        if key not in RIG_SETTINGS_DEFAULTS:
            raise t.error(key, "a rig setting (one of: " + ", ".join(sorted(RIG_SETTINGS_DEFAULTS)) + ")")
        value = t.raw(key)
        expected = rig_setting_problem(key, value)
        if expected:
            raise t.error(key, expected, value)
        kind = RIG_SETTINGS_RULES[key]["kind"]
        out[key] = value if kind in ("string", "choice", "integer") else float(value)
    return out


def _check_consistency(path: Path, plant: PlantSpec, c: ControllerSpec, lines: list[Line] | tuple[Line, ...],
                       s: SimulationSpec, rig: Mapping[str, Any], origins: Mapping[str, str] | None = None) -> None:
    """Cross-field rules: distinct lines below Nyquist, whole periods, a phase reference, the loop
    delay below the settling time, enough time for one acquisition (unless the time limit came
    from the command line: a short run on purpose)."""
    def error(name: str, expected: str, got: Any = dataclasses.MISSING) -> ScenarioError:
        return field_error(path, name, expected, got, origins)

    nyquist = 0.5 / s.step_s
    freqs = [ln.frequency_Hz for ln in lines]
    for i, f in enumerate(freqs):
        if f >= nyquist:
            raise error(f"line[{i + 1}].frequency_Hz", f"a frequency below the Nyquist frequency {nyquist:g} Hz "
                        f"of step_s", f)
        if f in freqs[:i]:
            raise error(f"line[{i + 1}].frequency_Hz", "a frequency distinct from the other lines", f)
        periods = c.window_s * f
        if abs(periods - round(periods)) > 1e-6 * max(1.0, periods):
            raise error("controller.window_s", f"a whole number of periods of every line ({f:g} Hz gives "
                        f"{periods:g})", c.window_s)
    for key in ("window_s", "settle_s", "ramp_s", "initial_ramp_s"):
        value = getattr(c, key)
        samples = value / s.step_s
        if abs(samples - round(samples)) > 1e-6 * max(1.0, samples):
            raise error(f"controller.{key}", "a whole number of simulation.step_s", value)
    for key in ("ramp_s", "initial_ramp_s"):
        if getattr(c, key) < s.step_s:
            raise error(f"controller.{key}", f"at least one simulation.step_s ({s.step_s:g} s)", getattr(c, key))
    if lines[0].amplitude[0] <= 0:
        raise error("line[1].amplitude", "a non-zero Ax amplitude on the first line (the reference of the "
                    "relative phase)", list(lines[0].amplitude))
    for section, params in (("controller.model", c.model), ("plant.parameters", plant.parameters)):
        if "ioDelay" in params:
            delay = params["ioDelay"]
            if isinstance(delay, list) or not 0.0 <= delay < c.settle_s:
                raise error(f"{section}.ioDelay", f"a loop delay in s, >= 0 and below controller.settle_s = "
                            f"{c.settle_s:g} s (with a longer one the window would still see the previous drive "
                            f"level; the controller FMU refuses it)", delay)
    lead = rig.get("command_lead_samples", 0)
    if rig.get("mode") == "realtime" and lead and "ioDelay" not in c.model and lead * s.step_s >= c.settle_s:
        raise error("rig.command_lead_samples",
                    f"fewer than controller.settle_s / simulation.step_s = {_samples(c.settle_s, s.step_s)} samples "
                    f"(in real-time mode the command lead is the loop delay the controller compensates as its "
                    f"ioDelay, which must be below settle_s)", lead)
    h = s.step_s
    first = _first_acquisition_s(c, h)
    if s.stop_time_s < first and "simulation.stop_time_s" not in (origins or {}):
        raise error("simulation.stop_time_s", f"at least the noise check and identification if any, "
                    f"initial_ramp_s + settle_s + window_s and one step_s (the tick that evaluates the "
                    f"window) = {first:g} s", s.stop_time_s)
