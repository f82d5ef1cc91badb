"""Scenario files: load and validate ``scenarios/<name>.toml``.

A scenario is everything one campaign needs: which plant FMU and with what
parameters, the controller's own model of that plant (their difference is the
model mismatch the iteration must remove), the lines and their 6-DOF targets,
the controller's timing and stopping rules, the co-simulation step and time
limit, the accelerometer noise, and the assumptions behind all of it, in words.
The format, with units (every key is required unless marked optional)::

    name = "trial2"                     # must equal the file's stem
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
    settle_s = 1.0                      # wait after a ramp before measuring
    window_s = 0.5                      # measurement window: whole periods of every line
    [controller.model]                  # optional; the controller's model of the plant,
    payloadMass = 10.0                  #   the plant's parameter names; omitted ones
    legDamping = 0.0                    #   take the controller FMU's defaults

    [[line]]                            # one table per line, 1 to 8 lines
    frequency_Hz = 40.0
    amplitude = [0.02, 0.02, 0.02, 0.02, 0.02, 0.02]   # Ax Ay Az m/s2, Arx Ary Arz rad/s2
    phase_deg = [0, 10, 30, 45, 20, 10]                # sine phase, the paper's relative phase

    [simulation]
    step_s = 1e-4                       # communication step = controller sample period
    stop_time_s = 20.0                  # hard limit on simulated time
    coupling = "gauss-seidel"           # or "jacobi" (see mvp.master)

    [rig]                               # optional; used only with the rig as the plant
    mode = "lockstep"                   #   (keys and defaults: mvp.rig.process.RIG_SETTINGS_DEFAULTS)

    [noise]                             # optional; absent = no noise
    seed = 1                            # integer >= 0
    density = 1e-5                      # accelerometer noise, (m/s2)/sqrt(Hz), one-sided, white
    adc_bits = 24                       # 0: no quantisation
    adc_full_scale = 49.0               # +- m/s2 at the ADC's full scale

A malformed file raises :class:`ScenarioError` naming the file, the field and
what was expected, before anything is simulated. Parameter *names* are checked
against an FMU's model description by :func:`check_parameter_names`.
"""
from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .paths import SCENARIOS_DIR

DOF_NAMES = ("Ax", "Ay", "Az", "Arx", "Ary", "Arz")
DOF_UNITS = ("m/s2", "m/s2", "m/s2", "rad/s2", "rad/s2", "rad/s2")
MAX_LINES = 8
COUPLINGS = ("gauss-seidel", "jacobi")


class ScenarioError(ValueError):
    """A scenario file that cannot be run: names the file, the field and what was expected."""

    def __init__(self, path: Path | str, field_name: str, expected: str, got: Any = dataclasses.MISSING):
        self.path = Path(path)
        self.field = field_name
        self.expected = expected
        message = f"{self.path}: field '{field_name}': expected {expected}"
        if got is not dataclasses.MISSING:
            message += f", got {got!r}"
        super().__init__(message)


@dataclass(frozen=True)
class Line:
    """One spectral line: frequency (Hz) and its 6-DOF target (amplitude, sine phase in deg)."""
    frequency_Hz: float
    amplitude: tuple[float, ...]      # 6: Ax Ay Az (m/s2), Arx Ary Arz (rad/s2)
    phase_deg: tuple[float, ...]      # 6: deg


@dataclass(frozen=True)
class PlantSpec:
    fmu: str                                  # alias, model name or path (see mvp.master.resolve_plant)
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

    @property
    def n_lines(self) -> int:
        return len(self.lines)

    def with_overrides(self, *, plant: str | None = None, seed: int | None = None,
                       noise: bool | None = None, max_iterations: int | None = None,
                       stop_time_s: float | None = None, update_law: str | None = None) -> "Scenario":
        """A copy with command-line overrides applied (None: keep the file's value)."""
        s = self
        if plant is not None:
            s = dataclasses.replace(s, plant=dataclasses.replace(s.plant, fmu=plant))
        if seed is not None:
            s = dataclasses.replace(s, noise=dataclasses.replace(s.noise, seed=seed))
        if noise is False:
            s = dataclasses.replace(s, noise=NoiseSpec(seed=s.noise.seed))
        if max_iterations is not None:
            s = dataclasses.replace(s, controller=dataclasses.replace(s.controller, max_iterations=max_iterations))
        if stop_time_s is not None:
            s = dataclasses.replace(s, simulation=dataclasses.replace(s.simulation, stop_time_s=stop_time_s))
        if update_law is not None:
            if update_law not in UPDATE_LAWS:
                raise ScenarioError(s.path, "controller.update_law", f"one of {sorted(UPDATE_LAWS)}", update_law)
            s = dataclasses.replace(s, controller=dataclasses.replace(s.controller, update_law=update_law))
        return s

    def campaign_time_s(self) -> float:
        """Simulated time the campaign needs if it runs every iteration (s)."""
        c = self.controller
        first = c.initial_ramp_s + c.settle_s + c.window_s
        return first + c.max_iterations * (c.ramp_s + c.settle_s + c.window_s)


# ---------------------------------------------------------------------------
# reading a TOML table field by field

class _Table:
    """A TOML table being validated: takes fields by name and rejects leftovers."""

    def __init__(self, path: Path, prefix: str, data: Any):
        self.path, self.prefix = path, prefix
        if not isinstance(data, dict):
            raise ScenarioError(path, prefix or "<file>", "a table", data)
        self.data = dict(data)

    def _name(self, key: str) -> str:
        return f"{self.prefix}.{key}" if self.prefix else key

    def error(self, key: str, expected: str, got: Any = dataclasses.MISSING) -> ScenarioError:
        return ScenarioError(self.path, self._name(key), expected, got)

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any = dataclasses.MISSING) -> Any:
        if key not in self.data:
            if default is dataclasses.MISSING:
                raise ScenarioError(self.path, self._name(key), "this field (it is missing)")
            return default
        return self.data.pop(key)

    def table(self, key: str, optional: bool = False) -> "_Table":
        if optional and key not in self.data:
            return _Table(self.path, self._name(key), {})
        return _Table(self.path, self._name(key), self.raw(key))

    def string(self, key: str, choices: tuple[str, ...] | None = None) -> str:
        value = self.raw(key)
        if not isinstance(value, str) or not value.strip():
            raise self.error(key, "a non-empty string", value)
        if choices is not None and value not in choices:
            raise self.error(key, "one of " + ", ".join(repr(c) for c in choices), value)
        return value

    def number(self, key: str, *, minimum: float | None = None, maximum: float | None = None,
               strict_minimum: bool = False, default: Any = dataclasses.MISSING, what: str = "a number") -> float:
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.error(key, what, value)
        value = float(value)
        if minimum is not None and (value < minimum or (strict_minimum and value == minimum)):
            raise self.error(key, f"{what} {'>' if strict_minimum else '>='} {minimum:g}", value)
        if maximum is not None and value > maximum:
            raise self.error(key, f"{what} <= {maximum:g}", value)
        return value

    def integer(self, key: str, *, minimum: int | None = None, maximum: int | None = None,
                default: Any = dataclasses.MISSING) -> int:
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, "an integer", value)
        if minimum is not None and value < minimum:
            raise self.error(key, f"an integer >= {minimum}", value)
        if maximum is not None and value > maximum:
            raise self.error(key, f"an integer <= {maximum}", value)
        return value

    def vector6(self, key: str, what: str, minimum: float | None = None) -> tuple[float, ...]:
        value = self.raw(key)
        ok = (isinstance(value, list) and len(value) == 6
              and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value))
        if not ok:
            raise self.error(key, f"6 numbers ({what}) in the order {' '.join(DOF_NAMES)}", value)
        if minimum is not None and any(v < minimum for v in value):
            raise self.error(key, f"6 numbers >= {minimum:g} ({what})", value)
        return tuple(float(v) for v in value)

    def parameters(self) -> dict[str, Any]:
        """The rest of the table as FMU parameter start values (numbers or arrays of numbers)."""
        out: dict[str, Any] = {}
        for key in list(self.data):
            value = self.data.pop(key)
            scalar_ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
            array_ok = (isinstance(value, list) and value and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value))
            if not (scalar_ok or array_ok):
                raise self.error(key, "a number or an array of numbers (an FMU parameter value)", value)
            out[key] = [float(v) for v in value] if isinstance(value, list) else float(value)
        return out

    def finish(self) -> None:
        """Reject keys nobody asked for (typos would otherwise be silently ignored)."""
        if self.data:
            key = sorted(self.data)[0]
            raise self.error(key, "no such field (unknown key; check its spelling)")


# ---------------------------------------------------------------------------

def scenario_path(name_or_path: str | Path) -> Path:
    """``trial2`` -> ``scenarios/trial2.toml``; an existing path is returned as is."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        return p
    return SCENARIOS_DIR / f"{p.name}.toml"


def available() -> list[str]:
    """Names of the scenarios under ``scenarios/``."""
    return sorted(p.stem for p in SCENARIOS_DIR.glob("*.toml"))


def load(name_or_path: str | Path) -> Scenario:
    """Read and validate a scenario file; raises :class:`ScenarioError` if it is malformed."""
    path = scenario_path(name_or_path)
    if not path.exists():
        raise ScenarioError(path, "<file>", "an existing scenario file (known: " + ", ".join(available()) + ")")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(path, "<file>", f"valid TOML ({exc})") from None
    return parse(data, path)


def parse(data: dict[str, Any], path: Path | str) -> Scenario:
    """Validate the TOML content ``data`` of the file ``path`` into a :class:`Scenario`."""
    path = Path(path)
    top = _Table(path, "", data)

    name = top.string("name")
    if name != path.stem:
        raise top.error("name", f"the file's stem {path.stem!r}", name)
    title = top.string("title")
    source = top.string("source")
    assumptions = top.raw("assumptions")
    if not (isinstance(assumptions, list) and assumptions
            and all(isinstance(a, str) and a.strip() for a in assumptions)):
        raise top.error("assumptions", "a non-empty array of sentences (strings)", assumptions)

    pt = top.table("plant")
    plant = PlantSpec(fmu=pt.string("fmu"), parameters=pt.table("parameters", optional=True).parameters())
    pt.finish()

    ct = top.table("controller")
    controller = ControllerSpec(
        fmu=ct.string("fmu"),
        update_law=ct.string("update_law", tuple(UPDATE_LAWS)),
        secant_min_step=ct.number("secant_min_step", minimum=0.0, default=0.01),
        gain=ct.number("gain", minimum=0.0, strict_minimum=True, maximum=2.0),
        max_iterations=ct.integer("max_iterations", minimum=0, maximum=100),
        amplitude_tolerance_pct=ct.number("amplitude_tolerance_pct", minimum=0.0),
        phase_tolerance_deg=ct.number("phase_tolerance_deg", minimum=0.0),
        force_limit_N=ct.number("force_limit_N", minimum=0.0, strict_minimum=True),
        initial_ramp_s=ct.number("initial_ramp_s", minimum=0.0),
        ramp_s=ct.number("ramp_s", minimum=0.0),
        settle_s=ct.number("settle_s", minimum=0.0),
        window_s=ct.number("window_s", minimum=0.0, strict_minimum=True),
        model=ct.table("model", optional=True).parameters(),
    )
    ct.finish()

    raw_lines = top.raw("line")
    if not isinstance(raw_lines, list) or not 1 <= len(raw_lines) <= MAX_LINES:
        raise top.error("line", f"1 to {MAX_LINES} [[line]] tables",
                        f"{len(raw_lines)} lines" if isinstance(raw_lines, list) else raw_lines)
    lines = []
    for i, raw in enumerate(raw_lines):
        lt = _Table(path, f"line[{i + 1}]", raw)
        lines.append(Line(
            frequency_Hz=lt.number("frequency_Hz", minimum=0.0, strict_minimum=True, what="a frequency in Hz"),
            amplitude=lt.vector6("amplitude", "amplitudes, m/s2 and rad/s2", minimum=0.0),
            phase_deg=lt.vector6("phase_deg", "sine phases in deg"),
        ))
        lt.finish()

    st = top.table("simulation")
    simulation = SimulationSpec(
        step_s=st.number("step_s", minimum=0.0, strict_minimum=True, what="a step in s"),
        stop_time_s=st.number("stop_time_s", minimum=0.0, strict_minimum=True, what="a time in s"),
        coupling=st.string("coupling", COUPLINGS),
    )
    st.finish()

    if top.has("noise"):
        nt = top.table("noise")
        noise = NoiseSpec(
            seed=nt.integer("seed", minimum=0),
            density=nt.number("density", minimum=0.0, what="a noise density in (m/s2)/sqrt(Hz)"),
            adc_bits=nt.integer("adc_bits", minimum=0, maximum=32),
            adc_full_scale=nt.number("adc_full_scale", minimum=0.0, what="a full scale in m/s2"),
        )
        if noise.adc_bits > 0 and noise.adc_full_scale <= 0:
            raise nt.error("adc_full_scale", "a full scale > 0 m/s2 when adc_bits > 0", noise.adc_full_scale)
        nt.finish()
    else:
        noise = NoiseSpec()
    rig = _rig_settings(top.table("rig", optional=True))
    top.finish()

    _check_consistency(path, lines, controller, simulation)
    return Scenario(name=name, path=path, title=title, source=source,
                    assumptions=tuple(a.strip() for a in assumptions), plant=plant, controller=controller,
                    lines=tuple(lines), simulation=simulation, noise=noise, rig=rig)


def _rig_settings(t: _Table) -> dict[str, Any]:
    """The ``[rig]`` table, checked against the rig emulator's settings and their types."""
    if not t.data:
        return {}
    from .rig.process import RIG_SETTINGS_DEFAULTS
    out = {}
    for key in list(t.data):
        if key not in RIG_SETTINGS_DEFAULTS:
            raise t.error(key, "a rig setting (one of: " + ", ".join(sorted(RIG_SETTINGS_DEFAULTS)) + ")")
        default = RIG_SETTINGS_DEFAULTS[key]
        if isinstance(default, str):
            out[key] = t.string(key)
        elif isinstance(default, int) and not isinstance(default, bool) and key.endswith(("seed", "samples")):
            out[key] = t.integer(key, minimum=0)
        else:
            out[key] = t.number(key, minimum=0.0)
    return out


def _check_consistency(path: Path, lines: list[Line], c: ControllerSpec, s: SimulationSpec) -> None:
    """Cross-field rules: distinct lines below Nyquist, whole periods, a phase reference, enough time."""
    nyquist = 0.5 / s.step_s
    freqs = [ln.frequency_Hz for ln in lines]
    for i, f in enumerate(freqs):
        if f >= nyquist:
            raise ScenarioError(path, f"line[{i + 1}].frequency_Hz",
                                f"a frequency below the Nyquist frequency {nyquist:g} Hz of step_s", f)
        if f in freqs[:i]:
            raise ScenarioError(path, f"line[{i + 1}].frequency_Hz", "a frequency distinct from the other lines", f)
        periods = c.window_s * f
        if abs(periods - round(periods)) > 1e-6 * max(1.0, periods):
            raise ScenarioError(path, "controller.window_s",
                                f"a whole number of periods of every line ({f:g} Hz gives {periods:g})", c.window_s)
    for key in ("window_s", "settle_s", "ramp_s", "initial_ramp_s"):
        value = getattr(c, key)
        samples = value / s.step_s
        if abs(samples - round(samples)) > 1e-6 * max(1.0, samples):
            raise ScenarioError(path, f"controller.{key}", "a whole number of simulation.step_s", value)
    for key in ("ramp_s", "initial_ramp_s"):
        if getattr(c, key) < s.step_s:
            raise ScenarioError(path, f"controller.{key}", f"at least one simulation.step_s ({s.step_s:g} s)",
                                getattr(c, key))
    if lines[0].amplitude[0] <= 0:
        raise ScenarioError(path, "line[1].amplitude",
                            "a non-zero Ax amplitude on the first line (the reference of the relative phase)",
                            list(lines[0].amplitude))
    needed = c.initial_ramp_s + c.settle_s + c.window_s
    if s.stop_time_s < needed:
        raise ScenarioError(path, "simulation.stop_time_s",
                            f"at least initial_ramp_s + settle_s + window_s = {needed:g} s", s.stop_time_s)


def check_parameter_names(scenario: Scenario, section: str, model_description) -> None:
    """Raise :class:`ScenarioError` unless every parameter in ``section`` (``"plant.parameters"`` or
    ``"controller.model"``) is a settable variable of the FMU described by ``model_description``
    (an ``fmpy.model_description.ModelDescription``), with the right number of elements."""
    params = scenario.plant.parameters if section == "plant.parameters" else scenario.controller.model
    names = {v.name for v in model_description.modelVariables
             if v.causality in ("parameter", "input") and v.variability in ("fixed", "tunable")}
    for key, value in params.items():
        if isinstance(value, list):
            wanted = [f"{key}[{i + 1}]" for i in range(len(value))]
            missing = [w for w in wanted if w not in names]
            if missing or f"{key}[{len(value) + 1}]" in names:
                size = sum(1 for n in names if n.startswith(key + "["))
                raise ScenarioError(scenario.path, f"{section}.{key}",
                                    f"an array of {size} numbers (parameter {key} of "
                                    f"{model_description.modelName})" if size else
                                    f"a parameter of {model_description.modelName}", value)
        elif key not in names:
            near = sorted(n for n in names if not n.startswith("_"))
            raise ScenarioError(scenario.path, f"{section}.{key}",
                                f"a parameter of {model_description.modelName} (one of: {', '.join(near)})", value)


def start_values(parameters: dict[str, Any]) -> dict[str, float]:
    """Scalarise parameter values: ``{"payloadInertia": [a, b, c]}`` -> ``payloadInertia[1..3]``."""
    out: dict[str, float] = {}
    for key, value in parameters.items():
        if isinstance(value, list):
            for i, v in enumerate(value):
                out[f"{key}[{i + 1}]"] = float(v)
        else:
            out[key] = float(value)
    return out


# The controller FMU's parameter names for the scenario's fields (one place, shared by every master).
CONTROLLER_PARAMETER_NAMES = {
    "gain": "gain",
    "max_iterations": "maxIterations",
    "amplitude_tolerance_pct": "ampTolPct",
    "phase_tolerance_deg": "phaseTolDeg",
    "force_limit_N": "forceLimit",
    "initial_ramp_s": "initialRampTime",
    "ramp_s": "rampTime",
    "settle_s": "settleTime",
    "window_s": "windowTime",
    "secant_min_step": "secantMinStep",
}


def controller_start_values(scenario: Scenario, capacity: int = MAX_LINES) -> dict[str, float | int]:
    """Start values of the controller FMU for ``scenario``: timing, stopping rules, the lines and
    targets (stacked ``k = (line - 1)*6 + dof``, padded with zeros to ``capacity`` lines) and the
    controller's own plant model (``[controller.model]``)."""
    c = scenario.controller
    values: dict[str, float | int] = {"samplePeriod": scenario.simulation.step_s, "nLines": scenario.n_lines}
    for key, fmu_name in CONTROLLER_PARAMETER_NAMES.items():
        values[fmu_name] = getattr(c, key)
    values["maxIterations"] = int(c.max_iterations)
    values["modelUpdate"] = UPDATE_LAWS[c.update_law]
    for i in range(capacity):
        line = scenario.lines[i] if i < scenario.n_lines else None
        values[f"lineFreq[{i + 1}]"] = line.frequency_Hz if line else 0.0
        for d in range(6):
            k = i * 6 + d + 1
            values[f"targetAmp[{k}]"] = line.amplitude[d] if line else 0.0
            values[f"targetPhase[{k}]"] = line.phase_deg[d] if line else 0.0
    values.update(start_values(c.model))
    return values


def plant_start_values(scenario: Scenario) -> dict[str, float]:
    """Start values of the plant FMU for ``scenario`` (``[plant.parameters]``)."""
    return start_values(scenario.plant.parameters)
