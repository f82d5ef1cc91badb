"""Study files: load and validate ``scenarios/studies/<name>.toml``.

A study asks how often a campaign reaches its tolerances when the plant is not
the controller's model: it takes a base scenario, draws the plant's parameters
from distributions for every sample, and keeps the controller's own model
(``[controller.model]``) at the base scenario's nominal values. The format
(every key is required unless marked optional)::

    name = "payload-uncertainty"        # a plain name equal to the file's stem
    title = "..."                       # one line
    assumptions = ["...", ...]          # optional: what the distributions stand for, in words
    base = "trial2"                     # the base scenario: a name (scenarios/<name>.toml) or a
                                        #   path relative to this file (e.g. "bases/quick-trial2.toml")
    plant = "simplified"                # optional: the plant FMU instead of the base's
    update_law = "secant"               # optional: the controller's update law instead of the base's
    max_iterations = 3                  # optional: iterations after F0 instead of the base's
    samples = 1000                      # number of samples (campaigns), 1 .. 1e6
    seed = 2026                         # integer >= 0: sample i's draws are a function of (seed, i)

    [parameters.payloadMass]            # a parameter of the plant FMU (its [plant.parameters] name)
    distribution = "uniform"            # "uniform" (low, high) | "normal" (mean, std) |
    low = -0.30                         #   "truncnormal" (mean, std, low, high: a normal cut to
    high = 0.30                         #   [low, high])
    relative = true                     # optional (default false): the draw x is a fraction of the
                                        #   nominal value, value = nominal * (1 + x); else x is the value
    per_element = false                 # optional, arrays only (default false): one draw for every
                                        #   element (all scaled alike) or one per element (independent,
                                        #   e.g. per-leg parameters)

    [noise]                             # optional
    seed = "per-sample"                 # "per-sample": a noise seed drawn for each sample;
                                        #   "base" (default): every sample has the base's seed
    [noise.density]                     # optional: a distribution of the noise density, as above
    distribution = "uniform"            #   (bounded at >= 0: uniform or truncnormal)
    low = 0.5e-5
    high = 2e-5

Parameter names are checked against the plant FMU's model description (settable
parameters: scalars and one-dimensional arrays, fmpy's ``read_model_description``);
the nominal value of a parameter is the base scenario's ``[plant.parameters]``
value, or the FMU's start value where the base does not set it. ``ioDelay`` is not
a plant parameter: it is the controller's compensation of a known loop delay
(``[controller.model]``), and the plant FMUs have no delay of their own, so a study
cannot draw one.

A malformed file raises :class:`StudyError` (a :class:`~mvp.scenario.ScenarioError`)
naming the file, the field and what was expected.
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mvp import scenario as scen
from mvp.paths import SCENARIOS_DIR
from mvp.scenario import Scenario, ScenarioError
from mvp.tables import Table
from mvp.cosim import campaign

__all__ = ["StudyError", "Distribution", "Draw", "Study", "load", "parse", "study_path", "available", "STUDIES_DIR",
           "DISTRIBUTIONS"]

STUDIES_DIR = SCENARIOS_DIR / "studies"
#: distribution -> its keys
DISTRIBUTIONS = {"uniform": ("low", "high"), "normal": ("mean", "std"), "truncnormal": ("mean", "std", "low", "high")}
NOISE_SEED_MODES = ("base", "per-sample")
MAX_SAMPLES = 1_000_000
#: a truncated normal must keep at least this probability of its normal (else the bounds are a typo)
MIN_TRUNCATED_MASS = 1e-9
#: the plant parameters' valid ranges where the plants state them (modelica/MVP/PlatformParameters.mo,
#: the controller's parameterProblem for the same names): name -> (bound, the bound allowed?, unit)
VALID_RANGES = {
    "payloadMass": (0.0, True, "kg"),
    "payloadInertia": (0.0, True, "kg.m2"),
    "massScale": (0.0, False, ""),
    "inertiaScale": (0.0, False, ""),
    "legStiffness": (0.0, False, "N/m"),
    "legDamping": (0.0, True, "N.s/m"),
}


class StudyError(ScenarioError):
    """A study file that cannot run: names the file, the field and what was expected."""


@dataclass(frozen=True)
class Distribution:
    """One distribution: ``kind`` of :data:`DISTRIBUTIONS` with its numbers (the others None)."""
    kind: str
    mean: float | None = None
    std: float | None = None
    low: float | None = None
    high: float | None = None
    relative: bool = False
    per_element: bool = False

    def bounds(self) -> tuple[float, float]:
        """The support of a draw x (before ``relative`` is applied)."""
        if self.kind == "normal":
            return -math.inf, math.inf
        return float(self.low), float(self.high)


@dataclass(frozen=True)
class Draw:
    """A drawn quantity: a plant parameter (``name``) or ``noise.density``; ``size`` is None for a
    scalar, the number of elements for an array; ``nominal`` the base's value (a float, or a tuple
    for an array)."""
    name: str
    distribution: Distribution
    nominal: float | tuple[float, ...]
    size: int | None = None

    def columns(self) -> list[str]:
        """The result table's columns of this draw (``payloadInertia[1]`` ... for an array)."""
        if self.name == "noise.density":
            return ["noise_density"]
        return [self.name] if self.size is None else [f"{self.name}[{i + 1}]" for i in range(self.size)]


@dataclass(frozen=True)
class Study:
    name: str
    path: Path
    title: str
    assumptions: tuple[str, ...]
    base: Scenario                    # the base scenario with the study's overrides (plant, law, iterations)
    base_ref: str                     # "base" as the file gives it
    samples: int
    seed: int
    parameters: tuple[Draw, ...]      # plant parameters, in the file's order
    noise_seed: str = "base"          # "base" | "per-sample"
    noise_density: Draw | None = None
    fmu_guids: tuple[tuple[str, str], ...] = ()   # (FMU file name, GUID): part of the fingerprint

    def with_options(self, *, samples: int | None = None, seed: int | None = None) -> "Study":
        """A copy with the command line's ``--samples`` / ``--seed``."""
        if samples is not None and (isinstance(samples, bool) or not 1 <= samples <= MAX_SAMPLES):
            raise StudyError(self.path, "samples (--samples)", f"an integer from 1 to {MAX_SAMPLES}", samples,
                             origin="command line")
        if seed is not None and (isinstance(seed, bool) or seed < 0):
            raise StudyError(self.path, "seed (--seed)", "an integer >= 0", seed, origin="command line")
        return dataclasses.replace(self, samples=self.samples if samples is None else int(samples),
                                   seed=self.seed if seed is None else int(seed))

    @property
    def draws(self) -> tuple[Draw, ...]:
        return self.parameters + ((self.noise_density,) if self.noise_density else ())

    def parameter_columns(self) -> list[str]:
        """Columns of the drawn values, in order (noise seed last when it is drawn)."""
        cols = [c for d in self.draws for c in d.columns()]
        return cols + (["noise_seed"] if self.noise_seed == "per-sample" else [])

    def describe(self) -> dict[str, Any]:
        """What the study draws, for study.json and summary.json (JSON-able)."""
        def one(d: Draw) -> dict[str, Any]:
            dist = {k: v for k, v in dataclasses.asdict(d.distribution).items() if v is not None}
            nominal = list(d.nominal) if isinstance(d.nominal, tuple) else d.nominal
            return {"name": d.name, "nominal": nominal, "columns": d.columns(), **dist}
        return {"study": self.name, "title": self.title, "file": str(self.path), "base": self.base_ref,
                "base_scenario": self.base.name, "plant_fmu": self.base.plant.fmu,
                "update_law": self.base.controller.update_law, "max_iterations": self.base.controller.max_iterations,
                "samples": self.samples, "seed": self.seed, "noise_seed": self.noise_seed,
                "draws": [one(d) for d in self.draws], "assumptions": list(self.assumptions)}

    @functools.cached_property
    def fingerprint(self) -> str:
        """A hash of everything a sample's row depends on: the draws, the seed, the number of
        samples, the base scenario as parsed, the FMUs' GUIDs. A run is resumed only with the
        same fingerprint."""
        content = {"describe": self.describe(), "base": _jsonable(dataclasses.asdict(self.base)),
                   "fmus": [list(g) for g in self.fmu_guids]}
        content["describe"].pop("file", None)
        text = json.dumps(content, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _jsonable(o: Any) -> Any:
    if isinstance(o, dict):
        return {str(k): _jsonable(v) for k, v in o.items() if k != "path"}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    return o


# ---------------------------------------------------------------------------
# files

def study_path(name_or_path: str | Path) -> Path:
    """``"payload-uncertainty"`` (a plain name) -> ``scenarios/studies/payload-uncertainty.toml``;
    anything else is a path, as given."""
    if isinstance(name_or_path, str) and scen.is_plain_name(name_or_path):
        return STUDIES_DIR / f"{name_or_path}.toml"
    return Path(name_or_path)


def available() -> list[str]:
    """Names of the studies under ``scenarios/studies/``."""
    return sorted(p.stem for p in STUDIES_DIR.glob("*.toml"))


def load(name_or_path: str | Path) -> Study:
    """Read and validate a study file (a name or a path); raises :class:`StudyError`. The drawn
    names are checked against the plant FMU, and the base scenario's campaign is planned by the
    campaign core (so the FMUs must exist)."""
    path = study_path(name_or_path)
    if not path.is_file():
        if isinstance(name_or_path, str) and scen.is_plain_name(name_or_path):
            raise StudyError(path, "<file>", f"the name of a study in {STUDIES_DIR} (known: "
                             f"{', '.join(available()) or 'none'})", name_or_path)
        raise StudyError(path, "<file>", "an existing study file at this path",
                         "a directory" if path.is_dir() else "no such file")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise StudyError(path, "<file>", f"a readable UTF-8 text file ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(path, "<file>", f"valid TOML ({exc})") from None
    return parse(data, path)


def _study_table(path: Path, prefix: str, data: Any) -> Table:
    """The scenario reader's field rules (:class:`mvp.tables.Table`), raising :class:`StudyError`."""
    return Table(path, prefix, data, error_class=StudyError)


def _base_scenario(top: Table, path: Path) -> tuple[str, Scenario]:
    ref = top.string("base")
    target = ref if scen.is_plain_name(ref) else (path.parent / ref)
    try:
        return ref, scen.fixed_lines(scen.load(target), "a study")
    except ScenarioError as exc:
        raise StudyError(path, "base", "a scenario that loads (a name in scenarios/, or a path relative to the "
                         f"study file) [{exc}]", ref) from None


def _distribution(t: Table, *, array: bool) -> Distribution:
    kind = t.string("distribution", tuple(DISTRIBUTIONS))
    nums = {k: t.number(k) for k in DISTRIBUTIONS[kind]}
    relative = t.boolean("relative", False)
    per_element = t.boolean("per_element", False)
    if per_element and not array:
        raise t.error("per_element", "false or absent (the parameter is a scalar; per_element draws each element "
                                     "of an array parameter independently)", per_element)
    if "std" in nums and nums["std"] <= 0:
        raise t.error("std", "a standard deviation > 0", nums["std"])
    if "low" in nums and not nums["low"] < nums["high"]:
        raise t.error("high", f"a number above low = {nums['low']:g}", nums["high"])
    if kind == "truncnormal":
        mass = _normal_cdf((nums["high"] - nums["mean"]) / nums["std"]) - _normal_cdf(
            (nums["low"] - nums["mean"]) / nums["std"])
        if mass < MIN_TRUNCATED_MASS:
            raise t.error("low", f"bounds [low, high] that keep some of the normal's probability (mean "
                                 f"{nums['mean']:g}, std {nums['std']:g} puts {mass:.2g} of it there)",
                          [nums["low"], nums["high"]])
    if relative and "low" in nums and nums["low"] <= -1.0:
        raise t.error("low", "a relative deviation > -1 (value = nominal * (1 + x) would change sign)", nums["low"])
    t.finish()
    return Distribution(kind=kind, relative=relative, per_element=per_element, **nums)


def _normal_cdf(z: float) -> float:
    return 0.5 * math.erfc(-z / math.sqrt(2.0))


def _fmu_parameters(model_description) -> tuple[dict[str, float], dict[str, list[float]], set[str]]:
    """(scalars, 1-D arrays, other array names) among the FMU's settable parameters, with starts;
    the elements of a matrix are scalars by their scalarised names (``sensorPosition[1,3]``)."""
    scalars: dict[str, float] = {}
    arrays: dict[str, dict[int, float]] = {}
    other: set[str] = set()
    for v in model_description.modelVariables:
        if v.causality != "parameter" or v.variability not in ("fixed", "tunable") or v.name.startswith("_"):
            continue
        start = float(v.start) if v.start is not None else math.nan
        if "[" in v.name:
            base, index = v.name[:-1].split("[", 1)
            if "," in index or not index.isdigit():
                other.add(base)
                scalars[v.name] = start      # a matrix's element is drawn as a scalar: "sensorPosition[1,3]"
            else:
                arrays.setdefault(base, {})[int(index)] = start
        else:
            scalars[v.name] = start
    return scalars, {k: [d[i] for i in sorted(d)] for k, d in arrays.items()}, other


def _parameters(t: Table, base: Scenario, model_description, path: Path, model: str) -> list[Draw]:
    """The ``[parameters]`` draws, checked against the plant FMU ``model``'s settable parameters."""
    scalars, arrays, other = _fmu_parameters(model_description)
    known = sorted(scalars) + [f"{k}[{len(v)}]" for k, v in sorted(arrays.items())]
    draws = []
    for key in list(t.data):
        field_name = f"parameters.{key}"
        if key == "ioDelay":
            raise StudyError(path, field_name, f"a parameter of {model} (ioDelay is the controller's "
                             f"compensation of a known loop delay, not a plant parameter: the plant FMUs have no "
                             f"delay of their own, so a study cannot draw one)", key)
        if key in other:
            raise StudyError(path, field_name, f"a scalar or one-dimensional array parameter of {model} "
                             f"({key} is a matrix, which a study cannot draw whole; draw its elements, "
                             f"e.g. \"{key}[1,3]\")", key)
        if key not in scalars and key not in arrays:
            raise StudyError(path, field_name, f"a parameter of {model} (one of: {', '.join(known)})", key)
        size = len(arrays[key]) if key in arrays else None
        dist = _distribution(t.table(key), array=size is not None)
        given = base.plant.parameters.get(key)
        if size is None:
            nominal: float | tuple[float, ...] = float(given) if given is not None else scalars[key]
            zero = nominal == 0.0
        else:
            nominal = tuple(float(v) for v in given) if given is not None else tuple(arrays[key])
            zero = any(v == 0.0 for v in nominal)
        if dist.relative and zero:
            raise StudyError(path, f"{field_name}.relative", f"false: the nominal value of {key} is "
                             f"{list(nominal) if isinstance(nominal, tuple) else nominal} (the base scenario's, or "
                             f"{model}'s default), and a relative deviation of zero is zero; give absolute values",
                             True)
        _check_range(path, field_name, key, dist, nominal, model)
        draws.append(Draw(name=key, distribution=dist, nominal=nominal, size=size))
    return draws


def _check_range(path: Path, field_name: str, key: str, dist: Distribution, nominal: float | tuple[float, ...],
                 model: str) -> None:
    """Refuse a distribution of ``key`` whose draws the plant would refuse (:data:`VALID_RANGES`):
    a bounded one (uniform, truncnormal) must lie within the range, a normal must be centred in it."""
    if key not in VALID_RANGES:
        return
    bound, allowed, unit = VALID_RANGES[key]
    xs = (dist.mean, dist.mean) if dist.kind == "normal" else dist.bounds()
    values = [n * (1.0 + x) if dist.relative else x for n in (nominal if isinstance(nominal, tuple) else (nominal,))
              for x in xs]
    lowest, highest = min(values), max(values)
    if lowest > bound or (allowed and lowest == bound):
        return
    if dist.kind == "normal":
        where = f"are centred on {lowest:g}" + (f" to {highest:g}" if highest != lowest else "")
    else:
        where = f"lie in [{lowest:g}, {highest:g}]"
    raise StudyError(path, field_name, f"a distribution within the valid range of {key} ({'>=' if allowed else '>'} "
                     f"{bound:g}{' ' + unit if unit else ''}, {model}'s own check): its draws {where}",
                     {k: v for k, v in dataclasses.asdict(dist).items() if v is not None and v is not False})


def parse(data: dict[str, Any], path: Path | str) -> Study:
    """Validate the TOML content ``data`` of the study file ``path`` into a :class:`Study`."""
    path = Path(path)
    top = _study_table(path, "", data)
    name = top.string("name")
    if not scen.is_plain_name(name):
        raise top.error("name", "a plain name (ASCII letters, digits, '-' and '_'; it names the results folder)",
                        name)
    if name != path.stem:
        raise top.error("name", f"the file's stem {path.stem!r}", name)
    title = top.string("title")
    assumptions = top.raw("assumptions", [])
    if not (isinstance(assumptions, list) and all(isinstance(a, str) and a.strip() for a in assumptions)):
        raise top.error("assumptions", "an array of sentences (strings)", assumptions)
    base_ref, base = _base_scenario(top, path)
    overrides = {}
    for key, option in (("plant", "plant"), ("update_law", "update_law"), ("max_iterations", "max_iterations")):
        if top.has(key):
            overrides[option] = (top.string(key) if key != "max_iterations"
                                 else top.integer(key, minimum=0, maximum=100))
    if overrides:
        try:
            base = base.with_overrides(**overrides)
        except ScenarioError as exc:
            field_name = next(iter(overrides))
            raise StudyError(path, field_name, f"a value the base scenario accepts [{exc}]",
                             overrides[field_name]) from None
    samples = top.integer("samples", minimum=1, maximum=MAX_SAMPLES)
    seed = top.integer("seed", minimum=0)

    try:
        plant_choice = campaign.resolve_plant(base.plant.fmu)
    except campaign.PlantError as exc:
        raise StudyError(path, "plant" if "plant" in overrides else "base", "a plant FMU", str(exc)) from None
    if plant_choice.rig:
        raise StudyError(path, "plant" if "plant" in overrides else "base",
                         "a simulated plant (simplified, prototype or an FMU): a study runs many campaigns at once "
                         "and the hardware adapter needs one rig (emulator) per campaign", base.plant.fmu)
    try:
        p = campaign.plan(base)
    except ScenarioError as exc:
        raise StudyError(path, "base", f"a base scenario whose campaign can be planned [{exc}]", base_ref) from None
    from fmpy import read_model_description
    md = read_model_description(str(p.physics_fmu))
    guids = ((p.physics_fmu.name, md.guid),
             (p.controller_fmu.name, read_model_description(str(p.controller_fmu)).guid))
    draws = _parameters(top.table("parameters", optional=True), base, md, path, p.physics_fmu.stem)

    noise = top.table("noise", optional=True)
    noise_seed = noise.string("seed", NOISE_SEED_MODES) if noise.has("seed") else "base"
    density = None
    if noise.has("density"):
        dt = noise.table("density")
        dist = _distribution(dt, array=False)
        low = dist.bounds()[0]
        if low < (-1.0 if dist.relative else 0.0):
            raise StudyError(path, "noise.density.distribution", "a distribution bounded at a density >= 0 "
                             "(uniform or truncnormal with low >= 0, or >= -1 when relative)", dist.kind)
        if dist.relative and base.noise.density == 0:
            raise StudyError(path, "noise.density.relative", "false: the base scenario's noise density is 0", True)
        density = Draw("noise.density", dist, float(base.noise.density))
    noise.finish()
    if noise_seed == "per-sample" and not base.noise.enabled and density is None:
        raise StudyError(path, "noise.seed", f"'base' (the base scenario {base.name} has no noise: a drawn seed "
                         f"would change nothing)", noise_seed)
    if not draws and density is None and noise_seed == "base":
        raise top.error("parameters", "at least one [parameters.<name>] table (or drawn noise): a study that "
                        "draws nothing runs the same campaign every time")
    top.finish()
    return Study(name=name, path=path, title=title, assumptions=tuple(a.strip() for a in assumptions), base=base,
                 base_ref=base_ref, samples=samples, seed=seed, parameters=tuple(draws), noise_seed=noise_seed,
                 noise_density=density, fmu_guids=guids)
