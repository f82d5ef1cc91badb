"""A Basilisk config (``scenarios/basilisk/<name>.toml``): the spacecraft, its wheels and their
harmonics, and either the profile to derive or the mount to simulate.

Read through :class:`mvp.tables.Table`, as scenarios are: every bad value is one
:class:`~mvp.tables.ScenarioError` naming the file, the field and what was expected, and a
misspelt key is refused. The fields, with their units and defaults, are the dataclasses below.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mvp import paths
from mvp.contract import MAX_LINES
from mvp.tables import Table, read_toml

BASILISK_DIR = paths.SCENARIOS_DIR / "basilisk"
RESULTS_DIR = paths.RESULTS_DIR / "basilisk"
KINDS = ("profile", "mount")
#: rotational DOFs are compared with linear ones as the acceleration they cause at this radius (m): the
#: platform's accelerometer circle
LEVER_M = 0.1
MOUNT_MODES = ("passive", "skyhook", "composite")
#: Basilisk's HR16 options (maximum momentum, N m s) -> what its factory sets
HR16_MOMENTA = (100.0, 75.0, 50.0)


@dataclass(frozen=True)
class Wheel:
    """One reaction wheel of Basilisk's factory, in ``JitterSimple`` mode."""
    label: str
    type: str                          # rwFactory type, e.g. "Honeywell_HR16"
    max_momentum_Nms: float            # the factory's size option (HR16: 100, 75 or 50)
    spin_axis: tuple[float, ...]       # hub frame (normalised)
    position_m: tuple[float, ...]      # wheel centre, hub frame (from B)
    speed_rpm: float                   # initial (constant without a motor torque)
    motor_torque_Nm: float = 0.0       # constant motor torque (a spin-up)
    max_torque_Nm: float | None = None  # the wheel's torque limit u_max (None: the factory's)
    static_imbalance_kgm: float | None = None    # U_s instead of the factory's (the 1x force / Omega^2)
    dynamic_imbalance_kgm2: float | None = None  # U_d instead of the factory's (the 1x torque / Omega^2)


@dataclass(frozen=True)
class Harmonic:
    """One harmonic of the Masterson et al. model beyond Basilisk's fundamental."""
    h: float                           # harmonic number (multiple of the wheel speed)
    radial_force_kgm: float            # C_i: radial force amplitude / Omega^2 (N per (rad/s)^2)
    radial_torque_kgm2: float          # D_i: radial torque amplitude / Omega^2 (N m per (rad/s)^2)
    axial_force_kgm: float             # A_i: axial force amplitude / Omega^2
    phase_deg: float                   # phase at theta = 0
    source: str                        # what kind of number the coefficients are


@dataclass(frozen=True)
class SpacecraftSpec:
    hub_mass_kg: float
    hub_inertia_kgm2: tuple[tuple[float, ...], ...]   # about the hub's centre of mass, hub axes
    hub_com_m: tuple[float, ...]                      # centre of mass from B, hub frame
    mount_point_m: tuple[float, ...]                  # P: the instrument's mounting point, hub frame
    step_s: float                                     # Basilisk task rate


@dataclass(frozen=True)
class ProfileSpec:
    mvp_scenario: str                  # template: plant, controller, timing, noise
    window_s: float                    # Basilisk analysis window (whole periods of every line)
    band_Hz: tuple[float, float]       # lines outside are left out
    min_amplitude: tuple[float, float]  # floors (m/s2, rad/s2)
    min_snr: float                     # floor >= min_snr x the template's line noise (0: off)
    scale: float                       # test level = scale x the predicted level
    max_lines: int
    mvp_window_s: float | None = None  # the campaign's measurement window (None: the template's)
    min_relative: float = 0.01         # a DOF below this fraction of its line's largest is set to 0


@dataclass(frozen=True)
class MountSpec:
    mode: str                          # passive | skyhook | composite
    plant: str                         # plant FMU for passive/skyhook (alias or model name)
    payload: dict[str, Any]            # the instrument: plant payload parameters
    mvp_scenario: str                  # composite: the campaign it runs
    mounting_height_m: float           # composite: interface point above O
    skyhook_damping_Ns_per_m: float    # skyhook: per-leg absolute-velocity gain
    stop_time_s: float


@dataclass(frozen=True)
class Config:
    name: str
    path: Path
    title: str
    kind: str
    assumptions: tuple[str, ...]
    spacecraft: SpacecraftSpec
    wheels: tuple[Wheel, ...]
    harmonics: tuple[Harmonic, ...]
    profile: ProfileSpec | None = None
    mount: MountSpec | None = None


def config_path(name_or_path: str | Path) -> Path:
    """A plain name means ``scenarios/basilisk/<name>.toml``; anything else is a path."""
    p = Path(name_or_path)
    return BASILISK_DIR / f"{p.name}.toml" if not p.suffix and len(p.parts) == 1 else p


def load(source: str | Path | dict, *, path: Path | None = None) -> Config:
    """Read and check a Basilisk config (a name, a path, or an already parsed TOML dict; ``path``
    names a dict's origin in messages). :class:`ScenarioError` names the file and the field."""
    if isinstance(source, dict):
        data, path = source, Path(path or "<config>")
    else:
        path = config_path(source)
        data = read_toml(path, "Basilisk config file")
    top = Table(path, "", data)
    name, title = top.string("name"), top.string("title")
    kind = top.string("kind", choices=KINDS)
    if path.suffix == ".toml" and name != path.stem:
        raise top.error("name", f"the file's stem {path.stem!r}", name)
    assumptions = top.strings("assumptions", default=[])
    spacecraft_spec = _spacecraft(top.table("spacecraft"))
    wheels = [_wheel(w, i) for i, w in enumerate(top.tables("wheel", minimum=1))]
    labels = [w.label for w in wheels]
    if len(set(labels)) != len(labels):
        raise top.error("wheel", "distinct labels", labels)
    harmonics = [_harmonic(h) for h in top.tables("harmonic")]
    prof = mnt = None
    if kind == "profile":
        if top.has("mount"):
            raise top.error("mount", "no [mount] table in a kind = \"profile\" config")
        prof = _profile(top.table("profile"))
    else:
        if top.has("profile"):
            raise top.error("profile", "no [profile] table in a kind = \"mount\" config")
        mnt = _mount(top.table("mount"), spacecraft_spec.step_s)
    top.finish()
    return Config(name=name, path=path, title=title, kind=kind, assumptions=assumptions,
                  spacecraft=spacecraft_spec, wheels=tuple(wheels), harmonics=tuple(harmonics), profile=prof,
                  mount=mnt)


def _spacecraft(s: Table) -> SpacecraftSpec:
    inertia = np.array(s.matrix("hub_inertia_kgm2", 3, 3), dtype=float)
    if not np.allclose(inertia, inertia.T) or np.min(np.linalg.eigvalsh(inertia)) <= 0:
        raise s.error("hub_inertia_kgm2", "a symmetric positive-definite inertia", inertia.tolist())
    step = s.positive("step_s", default=1e-4)
    if abs(step * 1e9 - round(step * 1e9)) > 1e-6:
        raise s.error("step_s", "a whole number of nanoseconds (Basilisk's clock)", step)
    spec = SpacecraftSpec(hub_mass_kg=s.positive("hub_mass_kg"),
                          hub_inertia_kgm2=tuple(tuple(r) for r in inertia.tolist()),
                          hub_com_m=s.vector("hub_com_m", 3, default=[0.0, 0.0, 0.0]),
                          mount_point_m=s.vector("mount_point_m", 3), step_s=step)
    s.finish()
    return spec


def _wheel(w: Table, i: int) -> Wheel:
    label = w.string("label", default=f"RW{i + 1}")
    if len(label) > 5:
        raise w.error("label", "at most 5 characters (Basilisk's limit)", label)
    axis = np.array(w.vector("spin_axis", 3))
    if np.linalg.norm(axis) < 1e-9:
        raise w.error("spin_axis", "a non-zero vector", list(axis))
    wtype = w.string("type", default="Honeywell_HR16")
    momentum = w.positive("max_momentum_Nms", default=100.0)
    if wtype == "Honeywell_HR16" and momentum not in HR16_MOMENTA:
        raise w.error("max_momentum_Nms", "100, 75 or 50 (the HR16's sizes)", momentum)
    optional = {key: (w.positive(key) if key == "max_torque_Nm" else w.number(key, minimum=0.0))
                for key in ("max_torque_Nm", "static_imbalance_kgm", "dynamic_imbalance_kgm2") if w.has(key)}
    wheel = Wheel(label=label, type=wtype, max_momentum_Nms=momentum,
                  spin_axis=tuple((axis / np.linalg.norm(axis)).tolist()),
                  position_m=w.vector("position_m", 3, default=[0.0, 0.0, 0.0]),
                  speed_rpm=w.number("speed_rpm", minimum=-6000.0, maximum=6000.0),
                  motor_torque_Nm=w.number("motor_torque_Nm", default=0.0), **optional)
    w.finish()
    return wheel


def _harmonic(h: Table) -> Harmonic:
    number = h.positive("h")
    if abs(number - 1.0) < 1e-9:
        raise h.error("h", "a harmonic other than 1 (the fundamental is Basilisk's JitterSimple model with the "
                      "factory's U_s and U_d)", number)
    harmonic = Harmonic(h=number, radial_force_kgm=h.number("radial_force_kgm", minimum=0.0, default=0.0),
                        radial_torque_kgm2=h.number("radial_torque_kgm2", minimum=0.0, default=0.0),
                        axial_force_kgm=h.number("axial_force_kgm", minimum=0.0, default=0.0),
                        phase_deg=h.number("phase_deg", default=0.0), source=h.string("source"))
    h.finish()
    return harmonic


def _profile(p: Table) -> ProfileSpec:
    band = p.vector("band_Hz", 2, default=[30.0, 1000.0])
    if not 0 <= band[0] < band[1]:
        raise p.error("band_Hz", "[low, high] with 0 <= low < high", list(band))
    spec = ProfileSpec(mvp_scenario=p.string("mvp_scenario", default="trial2"),
                       window_s=p.positive("window_s", default=1.0), band_Hz=band,
                       min_amplitude=p.vector("min_amplitude", 2, default=[1e-6, 1e-6]),
                       min_snr=p.number("min_snr", minimum=0.0, default=30.0),
                       scale=p.positive("scale", default=1.0),
                       max_lines=p.integer("max_lines", minimum=1, maximum=MAX_LINES, default=MAX_LINES),
                       mvp_window_s=p.positive("mvp_window_s") if p.has("mvp_window_s") else None,
                       min_relative=p.number("min_relative", minimum=0.0, maximum=1.0, default=0.01))
    p.finish()
    return spec


def _mount(m: Table, step_s: float) -> MountSpec:
    mode = m.string("mode", choices=MOUNT_MODES, default="passive")
    payload = m.table("payload", optional=True).parameters()
    stop = m.positive("stop_time_s")
    steps = stop / step_s
    if abs(steps - round(steps)) > 1e-6 * steps:
        raise m.error("stop_time_s", "a whole number of spacecraft.step_s", stop)
    spec = MountSpec(mode=mode, plant=m.string("plant", default="simplified"), payload=payload,
                     mvp_scenario=m.string("mvp_scenario", default="trial2"),
                     mounting_height_m=m.number("mounting_height_m", minimum=0.0, default=0.0),
                     skyhook_damping_Ns_per_m=m.number("skyhook_damping_Ns_per_m", minimum=0.0, default=0.0),
                     stop_time_s=stop)
    m.finish()
    return spec
