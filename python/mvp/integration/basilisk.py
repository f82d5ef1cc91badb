"""Basilisk and the MVP: a test profile from a spacecraft simulation, and the MVP inside one.

``python -m mvp basilisk profile <config>`` and ``python -m mvp basilisk mount <config>`` (configs
under ``scenarios/basilisk/``; ``--help`` on each).

**The spacecraft** (Basilisk 2.12, :func:`build`): a rigid hub (``spacecraft.Spacecraft``, mass,
inertia about its centre of mass and the centre of mass from the config, no gravity: a free
body) with reaction wheels from Basilisk's own wheel factory (``simIncludeRW.rwFactory``, e.g.
``Honeywell_HR16`` with 100 N m s: rotor 12 kg, static imbalance U_s = 4.8e-6 kg m, dynamic
imbalance U_d = 1.54e-6 kg m^2, J_s = 0.159 kg m^2), in ``JitterSimple`` mode at the speeds of
the config (``static_imbalance_kgm``, ``dynamic_imbalance_kgm2`` replace the factory's U_s, U_d),
optionally spun up by a constant motor torque. Basilisk's simple jitter model
gives the 1x line only: the force U_s Omega^2 (cos theta w2 + sin theta w3) at the wheel and the
torque U_d Omega^2 (cos theta w2 + sin theta w3) + r x F, with theta the wheel angle and w2, w3
the wheel's transverse axes (the convention this module's harmonics share: with h = 1 and the
factory's U_s, U_d they reproduce JitterSimple's hub motion to 1e-8, and ``tests/test_basilisk.py``
checks every line's phase to 1e-4 deg). Two wheel effects on the hub's rotation, a few 1e-4
relative, are Basilisk's and are kept: the wheels' momentum (gyroscopic) and their free spin axes
(the hub's inertia, which includes the wheels, acts less J_s gs gs').

**Higher harmonics** (:class:`WheelHarmonics`, a ``sysModel.SysModel`` writing a
``CmdForceBodyMsg`` and a ``CmdTorqueBodyMsg`` into an ``extForceTorque``): the empirical wheel
disturbance model of Masterson, Miller and Grogan ("Development and validation of reaction
wheel disturbance models: empirical model", J. Sound Vib. 249(3), 2002, 575-598; the model of
the HST wheels): discrete harmonics h_i of the wheel speed with amplitudes C_i Omega^2. Here,
per harmonic ``[[harmonic]]`` of the config, with Omega in rad/s:

- radial force C_i Omega^2 (cos phi w2 + sin phi w3) at the wheel, C_i = ``radial_force_kgm``;
- radial torque D_i Omega^2 (cos phi w2 + sin phi w3), D_i = ``radial_torque_kgm2``;
- axial force A_i Omega^2 sin(phi) along the spin axis, A_i = ``axial_force_kgm``;
- phi = h_i theta + ``phase_deg``; every force also acts with its moment r x F about B.

The radial terms are taken as whirling vectors, as the imbalance is; h_i need not be an integer.
The coefficients are the config's (each with a ``source`` string that says what kind of number
it is; ``scenarios/basilisk/*.toml`` use illustrative fractions of the HR16 fundamental, not
values fitted to an HR16, which Masterson et al. do not give: their fitted tables are for Ithaco
wheels). The module computes the load of each step [t_k, t_k+1] at the mid-step angle
theta_k + Omega dt / 2 and scales it by sinc(h Omega dt / 2), so that the step's impulse is that
of the continuous harmonic: the hub's sampled motion is then that of the continuous model.

**Profile** (:func:`profile`): the six-DOF acceleration at the instrument's mounting point P
(``mount_point_m``, hub frame): a_P = a_B + alpha x r_P, alpha (rigid hub; the centripetal term,
of order omega^2 r with omega ~ 1e-7 rad/s, is left out). Basilisk publishes a_B and alpha
(``nonConservativeAccelpntB_B``, ``omegaDot_BN_B``) as averages over the last step; the phasor of
each candidate line (h f_wheel for every wheel and harmonic, coinciding lines merged) over the
analysis window is divided by sinc(w dt/2) e^{-j w dt/2}, which makes it the phasor of the
instantaneous acceleration. The window must hold whole periods of every line. Lines are left out,
with the reason reported, when they are below the platform's band (``band_Hz``, default 30 Hz:
its rigid-body modes go up to about 24 Hz), above the acquisition's limit (default 1000 Hz),
too small (every DOF below its floor: ``min_amplitude`` in m/s2 and rad/s2, raised to
``min_snr`` times the acquisition noise of the template scenario's window, through the
accelerometer map), or beyond the controller's 8 lines (the smallest, relative to their floors).
A DOF below its floor, or below ``min_relative`` (1 %) of its line's largest DOF (rad/s2 counted
as the m/s2 they give at 0.1 m), gets target 0 (the MVP holds it still: the iteration's errors are
fractions of the whole line, so a DOF 100 times smaller than the rest would not reach a few % of
itself), also reported. The kept lines become an MVP scenario (the template's plant, controller,
timing and noise, ``mvp_window_s`` for a longer measurement window; first the line with the
largest Ax, the reference of the relative phases, then the others in ascending frequency), and
``--simulate`` runs its campaign and writes the comparison (``report.txt``, ``profile.json``,
``profile.png``).

**The MVP inside Basilisk** (:class:`MvpMount`, :func:`mount`): a SysModel that steps an FMU
through :class:`mvp.cosim.instance.Instance` at the Basilisk task rate, reads the hub's
``SCStatesMsg`` and writes the interface load on the hub as a ``CmdForceBodyMsg`` (force at B,
hub axes) and ``CmdTorqueBodyMsg`` (about B) into its own ``extForceTorque``. The hexapod's base
frame sits at ``mount_point_m`` with the hub's axes. Modes:

- ``passive`` / ``skyhook``: the plant FMU (simplified model) with the instrument as its
  payload. The plant models a fixed base; a moving base enters as the equivalent leg forces
  f_eq = -J^-T M S a_base (S moves the base acceleration [a_B; alpha] to the platform origin O,
  M is the plant's mass matrix from :mod:`mvp.model`), so the FMU integrates the relative
  motion q and its ``platformAccel`` is q''; the absolute acceleration is q'' + S a_base =
  M^-1 (-C q' - K q + J^T f_act), free of any direct feedthrough from the base. ``passive``:
  f_act = 0; ``skyhook``: f_act = -c_sky J v_abs (absolute-velocity feedback on the leg axes,
  v_abs integrated from the absolute acceleration through a 0.5 Hz high-pass).
- ``composite``: the closed-loop composite FMU (:mod:`mvp.integration.composite`) of an MVP
  scenario: the platform reproduces that scenario's environment and its legs push on the hub.
  The composite has no base input, so its platform moves as on a fixed base (the hub's recoil,
  the mount/hub mass ratio times the platform's motion, is not fed back: the controller's
  iteration would absorb it anyway).

The load on the hub is the reaction of the moving body's momentum rate, -S^T M a_abs (force at
B and moment about B), with the legs' effective mass treated as moving with the platform (it is
in M). Timing: at Basilisk tick t_k the hub has been integrated to t_k and its published
accelerations are the averages over [t_k-1, t_k]; the module steps the FMU over that same
interval with those accelerations held, then writes the load for [t_k, t_k+1], extrapolated to
mid-interval (1.5 L_k - 0.5 L_k-1). The coupling is explicit; its loop gain is the mass ratio
(about 2 % for an instrument on the hexapod on a 750 kg hub), so it is stable, and the coupled
run agrees with the monolithic linear model of hub + hexapod + instrument (:func:`linear_reference`,
solved exactly) to 3e-5 of each DOF's peak (``tests/test_basilisk.py``; without the coupling the
difference is 1e-1).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from mvp import paths
from mvp.contract import vector
from mvp.scenario import DOF_NAMES, DOF_UNITS, MAX_LINES, ScenarioError

BASILISK_DIR = paths.SCENARIOS_DIR / "basilisk"
RESULTS_DIR = paths.RESULTS_DIR / "basilisk"
KINDS = ("profile", "mount")
#: rotational DOFs are compared with linear ones as the acceleration they cause at this radius (m): the
#: platform's accelerometer circle
LEVER_M = 0.1
MOUNT_MODES = ("passive", "skyhook", "composite")
#: Basilisk's HR16 options (maximum momentum, N m s) -> what its factory sets
HR16_MOMENTA = (100.0, 75.0, 50.0)


# ---------------------------------------------------------------------------
# the configuration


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


class _Table:
    """Typed access to one TOML table; errors name the file and the dotted field."""

    def __init__(self, path: Path, prefix: str, data: Any):
        if not isinstance(data, dict):
            raise ScenarioError(path, prefix or "<file>", "a table", data)
        self.path, self.prefix, self.data = path, prefix, data

    def _name(self, key: str) -> str:
        return f"{self.prefix}.{key}" if self.prefix else key

    def check_keys(self, known: tuple[str, ...]) -> None:
        for key in self.data:
            if key not in known:
                raise ScenarioError(self.path, self._name(key), "a known field (one of: " + ", ".join(known) + ")")

    def has(self, key: str) -> bool:
        return key in self.data

    def string(self, key: str, default: str | None = None) -> str:
        v = self.data.get(key, default)
        if not isinstance(v, str) or not v.strip():
            raise ScenarioError(self.path, self._name(key), "a non-empty string", v)
        return v

    def number(self, key: str, default: float | None = None, minimum: float | None = None,
               maximum: float | None = None, positive: bool = False) -> float:
        v = self.data.get(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ScenarioError(self.path, self._name(key), "a finite number", v)
        if (positive and v <= 0) or (minimum is not None and v < minimum) or (maximum is not None and v > maximum):
            what = "> 0" if positive else f"in [{minimum}, {maximum}]"
            raise ScenarioError(self.path, self._name(key), f"a number {what}", v)
        return float(v)

    def vector(self, key: str, size: int, default: Any = None) -> tuple[float, ...]:
        v = self.data.get(key, default)
        if (not isinstance(v, list) or len(v) != size
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v)):
            raise ScenarioError(self.path, self._name(key), f"an array of {size} finite numbers", v)
        return tuple(float(x) for x in v)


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
        if not path.is_file():
            raise ScenarioError(path, "<file>", "an existing Basilisk config file")
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(path, "<file>", "valid TOML", str(exc)) from None
    top = _Table(path, "", data)
    top.check_keys(("name", "title", "kind", "assumptions", "spacecraft", "wheel", "harmonic", "profile", "mount"))
    name, title, kind = top.string("name"), top.string("title"), top.string("kind")
    if path.suffix == ".toml" and name != path.stem:
        raise ScenarioError(path, "name", f"the file's stem {path.stem!r}", name)
    if kind not in KINDS:
        raise ScenarioError(path, "kind", " or ".join(repr(k) for k in KINDS), kind)
    assumptions = data.get("assumptions", [])
    if not isinstance(assumptions, list) or not all(isinstance(a, str) for a in assumptions):
        raise ScenarioError(path, "assumptions", "an array of strings", assumptions)

    s = _Table(path, "spacecraft", data.get("spacecraft"))
    s.check_keys(("hub_mass_kg", "hub_inertia_kgm2", "hub_com_m", "mount_point_m", "step_s"))
    inertia = s.data.get("hub_inertia_kgm2")
    if (not isinstance(inertia, list) or len(inertia) != 3 or not all(isinstance(r, list) and len(r) == 3 for r in inertia)
            or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for r in inertia for x in r)):
        raise ScenarioError(path, "spacecraft.hub_inertia_kgm2", "a 3x3 array of numbers", inertia)
    I = np.array(inertia, dtype=float)
    if not np.allclose(I, I.T) or np.min(np.linalg.eigvalsh(I)) <= 0:
        raise ScenarioError(path, "spacecraft.hub_inertia_kgm2", "a symmetric positive-definite inertia", inertia)
    step = s.number("step_s", 1e-4, positive=True)
    spacecraft_spec = SpacecraftSpec(
        hub_mass_kg=s.number("hub_mass_kg", positive=True), hub_inertia_kgm2=tuple(tuple(r) for r in I.tolist()),
        hub_com_m=s.vector("hub_com_m", 3, [0.0, 0.0, 0.0]), mount_point_m=s.vector("mount_point_m", 3),
        step_s=step)
    if abs(step * 1e9 - round(step * 1e9)) > 1e-6:
        raise ScenarioError(path, "spacecraft.step_s", "a whole number of nanoseconds (Basilisk's clock)", step)

    raw_wheels = data.get("wheel", [])
    if not isinstance(raw_wheels, list) or not raw_wheels:
        raise ScenarioError(path, "wheel", "one or more [[wheel]] tables", raw_wheels)
    wheels = []
    for i, raw in enumerate(raw_wheels):
        w = _Table(path, f"wheel[{i + 1}]", raw)
        w.check_keys(("label", "type", "max_momentum_Nms", "spin_axis", "position_m", "speed_rpm",
                      "motor_torque_Nm", "max_torque_Nm", "static_imbalance_kgm", "dynamic_imbalance_kgm2"))
        label = w.string("label", f"RW{i + 1}")
        if len(label) > 5:
            raise ScenarioError(path, f"wheel[{i + 1}].label", "at most 5 characters (Basilisk's limit)", label)
        axis = np.array(w.vector("spin_axis", 3))
        if np.linalg.norm(axis) < 1e-9:
            raise ScenarioError(path, f"wheel[{i + 1}].spin_axis", "a non-zero vector", list(axis))
        wtype = w.string("type", "Honeywell_HR16")
        momentum = w.number("max_momentum_Nms", 100.0, positive=True)
        if wtype == "Honeywell_HR16" and momentum not in HR16_MOMENTA:
            raise ScenarioError(path, f"wheel[{i + 1}].max_momentum_Nms", "100, 75 or 50 (the HR16's sizes)", momentum)
        wheels.append(Wheel(
            label=label, type=wtype, max_momentum_Nms=momentum,
            spin_axis=tuple((axis / np.linalg.norm(axis)).tolist()),
            position_m=w.vector("position_m", 3, [0.0, 0.0, 0.0]),
            speed_rpm=w.number("speed_rpm", minimum=-6000.0, maximum=6000.0),
            motor_torque_Nm=w.number("motor_torque_Nm", 0.0),
            max_torque_Nm=w.number("max_torque_Nm", positive=True) if w.has("max_torque_Nm") else None,
            static_imbalance_kgm=(w.number("static_imbalance_kgm", minimum=0.0)
                                  if w.has("static_imbalance_kgm") else None),
            dynamic_imbalance_kgm2=(w.number("dynamic_imbalance_kgm2", minimum=0.0)
                                    if w.has("dynamic_imbalance_kgm2") else None)))
    labels = [w.label for w in wheels]
    if len(set(labels)) != len(labels):
        raise ScenarioError(path, "wheel", "distinct labels", labels)

    raw_harm = data.get("harmonic", [])
    if not isinstance(raw_harm, list):
        raise ScenarioError(path, "harmonic", "[[harmonic]] tables", raw_harm)
    harmonics = []
    for i, raw in enumerate(raw_harm):
        h = _Table(path, f"harmonic[{i + 1}]", raw)
        h.check_keys(("h", "radial_force_kgm", "radial_torque_kgm2", "axial_force_kgm", "phase_deg", "source"))
        number = h.number("h", positive=True)
        if abs(number - 1.0) < 1e-9:
            raise ScenarioError(path, f"harmonic[{i + 1}].h", "a harmonic other than 1 (the fundamental is "
                                "Basilisk's JitterSimple model with the factory's U_s and U_d)", number)
        harmonics.append(Harmonic(h=number, radial_force_kgm=h.number("radial_force_kgm", 0.0, minimum=0.0),
                                  radial_torque_kgm2=h.number("radial_torque_kgm2", 0.0, minimum=0.0),
                                  axial_force_kgm=h.number("axial_force_kgm", 0.0, minimum=0.0),
                                  phase_deg=h.number("phase_deg", 0.0), source=h.string("source")))

    prof = mnt = None
    if kind == "profile":
        p = _Table(path, "profile", data.get("profile"))
        p.check_keys(("mvp_scenario", "window_s", "band_Hz", "min_amplitude", "min_snr", "scale", "max_lines",
                      "mvp_window_s", "min_relative"))
        band = p.vector("band_Hz", 2, [30.0, 1000.0])
        if not 0 <= band[0] < band[1]:
            raise ScenarioError(path, "profile.band_Hz", "[low, high] with 0 <= low < high", list(band))
        max_lines = p.number("max_lines", MAX_LINES, minimum=1, maximum=MAX_LINES)
        prof = ProfileSpec(mvp_scenario=p.string("mvp_scenario", "trial2"), window_s=p.number("window_s", 1.0,
                           positive=True), band_Hz=band,
                           min_amplitude=p.vector("min_amplitude", 2, [1e-6, 1e-6]), min_snr=p.number(
                               "min_snr", 30.0, minimum=0.0), scale=p.number("scale", 1.0, positive=True),
                           max_lines=int(max_lines),
                           mvp_window_s=p.number("mvp_window_s", positive=True) if p.has("mvp_window_s") else None,
                           min_relative=p.number("min_relative", 0.01, minimum=0.0, maximum=1.0))
        if "mount" in data:
            raise ScenarioError(path, "mount", "no [mount] table in a kind = \"profile\" config")
    else:
        m = _Table(path, "mount", data.get("mount"))
        m.check_keys(("mode", "plant", "payload", "mvp_scenario", "mounting_height_m", "skyhook_damping_Ns_per_m",
                      "stop_time_s"))
        mode = m.string("mode", "passive")
        if mode not in MOUNT_MODES:
            raise ScenarioError(path, "mount.mode", " | ".join(MOUNT_MODES), mode)
        payload = m.data.get("payload", {})
        if not isinstance(payload, dict):
            raise ScenarioError(path, "mount.payload", "a table of plant payload parameters", payload)
        stop = m.number("stop_time_s", positive=True)
        steps = stop / step
        if abs(steps - round(steps)) > 1e-6 * steps:
            raise ScenarioError(path, "mount.stop_time_s", "a whole number of spacecraft.step_s", stop)
        mnt = MountSpec(mode=mode, plant=m.string("plant", "simplified"), payload=dict(payload),
                        mvp_scenario=m.string("mvp_scenario", "trial2"),
                        mounting_height_m=m.number("mounting_height_m", 0.0, minimum=0.0),
                        skyhook_damping_Ns_per_m=m.number("skyhook_damping_Ns_per_m", 0.0, minimum=0.0),
                        stop_time_s=stop)
        if "profile" in data:
            raise ScenarioError(path, "profile", "no [profile] table in a kind = \"mount\" config")
    return Config(name=name, path=path, title=title, kind=kind, assumptions=tuple(assumptions),
                  spacecraft=spacecraft_spec, wheels=tuple(wheels), harmonics=tuple(harmonics), profile=prof,
                  mount=mnt)


# ---------------------------------------------------------------------------
# Basilisk: the spacecraft, the harmonics, the mount

def _bsk():
    """Basilisk's modules (imported on first use: about a second)."""
    from Basilisk.architecture import messaging, sysModel
    from Basilisk.simulation import extForceTorque, reactionWheelStateEffector, spacecraft
    from Basilisk.utilities import SimulationBaseClass, macros, simIncludeRW
    return dict(messaging=messaging, sysModel=sysModel, extForceTorque=extForceTorque,
                reactionWheelStateEffector=reactionWheelStateEffector, spacecraft=spacecraft,
                SimulationBaseClass=SimulationBaseClass, macros=macros, simIncludeRW=simIncludeRW)


def skew(a) -> np.ndarray:
    x, y, z = a
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def sinc_half(w_dt: float | np.ndarray) -> float | np.ndarray:
    """sin(x)/x at x = w_dt / 2 (1 at 0): the step average of a sinusoid over its amplitude."""
    x = np.asarray(w_dt, dtype=float) / 2.0
    return np.where(np.abs(x) < 1e-12, 1.0, np.sin(x) / np.where(np.abs(x) < 1e-12, 1.0, x))


@dataclass(frozen=True)
class WheelGeometry:
    """A wheel as the harmonic model needs it (hub frame): spin axis, transverse axes at theta = 0, centre."""
    gs: np.ndarray
    w2: np.ndarray
    w3: np.ndarray
    r: np.ndarray
    U_s: float
    U_d: float
    J_s: float


def _wheel_class():
    sysModel = _bsk()["sysModel"]
    messaging = _bsk()["messaging"]

    class WheelHarmonics(sysModel.SysModel):
        """Wheel-speed harmonics beyond Basilisk's fundamental (the Masterson et al. model; see the module
        doc). In: the wheels' ``RWSpeedMsg`` (speeds and angles at t_k). Out: ``CmdForceBodyMsg``
        (force at B, hub frame) and ``CmdTorqueBodyMsg`` (about B) for the step [t_k, t_k+1]. Must run
        after the spacecraft in the task (lower priority)."""

        def __init__(self, wheels: list[WheelGeometry], harmonics: tuple[Harmonic, ...], step_s: float):
            super().__init__()
            self.ModelTag = "wheelHarmonics"
            self.rwSpeedInMsg = messaging.RWSpeedMsgReader()
            self.forceOutMsg = messaging.CmdForceBodyMsg()
            self.torqueOutMsg = messaging.CmdTorqueBodyMsg()
            self._force = messaging.CmdForceBodyMsgPayload()
            self._torque = messaging.CmdTorqueBodyMsgPayload()
            self.step_s = step_s
            # one column per (wheel, harmonic): the loads per Omega^2 of its cos and sin components
            idx, hs, phases, fc, fs, tc, ts = [], [], [], [], [], [], []
            for i, w in enumerate(wheels):
                rx = skew(w.r)
                for hm in harmonics:
                    f_cos = hm.radial_force_kgm * w.w2
                    f_sin = hm.radial_force_kgm * w.w3 + hm.axial_force_kgm * w.gs
                    idx.append(i)
                    hs.append(hm.h)
                    phases.append(math.radians(hm.phase_deg))
                    fc.append(f_cos)
                    fs.append(f_sin)
                    tc.append(hm.radial_torque_kgm2 * w.w2 + rx @ f_cos)
                    ts.append(hm.radial_torque_kgm2 * w.w3 + rx @ f_sin)
            self._idx, self._h, self._phase = np.array(idx, dtype=int), np.array(hs), np.array(phases)
            self._loads = np.vstack([np.array(fc).T, np.array(tc).T]) if idx else np.zeros((6, 0))   # 6 x n (cos)
            self._loads_s = np.vstack([np.array(fs).T, np.array(ts).T]) if idx else np.zeros((6, 0))  # 6 x n (sin)

        def Reset(self, CurrentSimNanos):
            self._write(np.zeros(6), CurrentSimNanos)

        def _write(self, load, t_ns):
            self._force.forceRequestBody = load[:3].tolist()
            self._torque.torqueRequestBody = load[3:].tolist()
            self.forceOutMsg.write(self._force, t_ns, self.moduleID)
            self.torqueOutMsg.write(self._torque, t_ns, self.moduleID)

        def loads(self, speeds: np.ndarray, thetas: np.ndarray) -> np.ndarray:
            """Force at B and torque about B (6,) held over the next step, from the wheels' speeds and
            angles at its start: mid-step phase, sinc-scaled amplitude (see the module doc)."""
            om, th, h = speeds[self._idx], thetas[self._idx], self._h
            x = (0.5 * self.step_s) * h * om
            safe = np.where(np.abs(x) > 1e-12, x, 1.0)
            gain = om * om * np.where(np.abs(x) > 1e-12, np.sin(safe) / safe, 1.0)
            phi = h * (th + (0.5 * self.step_s) * om) + self._phase
            return self._loads @ (np.cos(phi) * gain) + self._loads_s @ (np.sin(phi) * gain)

        def UpdateState(self, CurrentSimNanos):
            msg = self.rwSpeedInMsg()
            self._write(self.loads(np.asarray(msg.wheelSpeeds), np.asarray(msg.wheelThetas)), CurrentSimNanos)

    return WheelHarmonics


@dataclass
class SpacecraftRun:
    """What a Basilisk run logged, row k at t_k = k step_s (k = 0 .. n)."""
    time_s: np.ndarray
    accel_B: np.ndarray          # (n+1, 3) a_B, hub frame, average over [t_k-1, t_k] (row 0: 0)
    alpha: np.ndarray            # (n+1, 3) omegaDot_BN_B, average over [t_k-1, t_k]
    omega: np.ndarray            # (n+1, 3) hub angular rate, hub frame
    v_B: np.ndarray              # (n+1, 3) velocity of B, inertial frame
    wheel_speed: np.ndarray      # (n+1, n_wheels) rad/s
    wheel_theta: np.ndarray      # (n+1, n_wheels) rad
    wall_time_s: float
    wheels: list[WheelGeometry]
    mount: Any = None            # the MvpMount module, if any (its logs)

    def point_accel(self, r: np.ndarray) -> np.ndarray:
        """6-DOF acceleration of the hub point r (hub frame): [a_B + alpha x r, alpha], step averages."""
        lin = self.accel_B + np.cross(self.alpha, np.asarray(r, dtype=float))
        return np.hstack([lin, self.alpha])


def build(cfg: Config, stop_time_s: float, mount_factory: Callable[[dict], Any] | None = None) -> dict:
    """The Basilisk simulation of ``cfg`` (hub, wheels, harmonics; the mount module made by
    ``mount_factory(parts)`` if given), initialised. Returns its parts by name."""
    b = _bsk()
    messaging, macros, simIncludeRW = b["messaging"], b["macros"], b["simIncludeRW"]
    sc_spec = cfg.spacecraft
    sim = b["SimulationBaseClass"].SimBaseClass()
    sim.SetProgressBar(False)
    proc = sim.CreateNewProcess("dynamics")
    step_ns = int(round(sc_spec.step_s * 1e9))
    proc.addTask(sim.CreateNewTask("dyn", step_ns))
    hub = b["spacecraft"].Spacecraft()
    hub.ModelTag = "hub"
    hub.hub.mHub = sc_spec.hub_mass_kg
    hub.hub.IHubPntBc_B = [list(r) for r in sc_spec.hub_inertia_kgm2]
    hub.hub.r_BcB_B = [[x] for x in sc_spec.hub_com_m]
    factory = simIncludeRW.rwFactory()
    geometry = []
    for w in cfg.wheels:
        kwargs = dict(maxMomentum=w.max_momentum_Nms, Omega=float(w.speed_rpm), RWModel=messaging.JitterSimple,
                      rWB_B=list(w.position_m), label=w.label)
        if w.max_torque_Nm is not None:
            kwargs["u_max"] = float(w.max_torque_Nm)
        rw = factory.create(w.type, list(w.spin_axis), **kwargs)
        if w.static_imbalance_kgm is not None:
            rw.U_s = w.static_imbalance_kgm
        if w.dynamic_imbalance_kgm2 is not None:
            rw.U_d = w.dynamic_imbalance_kgm2
        geometry.append(WheelGeometry(gs=np.array([x[0] for x in rw.gsHat_B]), w2=np.array([x[0] for x in rw.w2Hat0_B]),
                                      w3=np.array([x[0] for x in rw.w3Hat0_B]), r=np.array(w.position_m),
                                      U_s=float(rw.U_s), U_d=float(rw.U_d), J_s=float(rw.Js)))
    wheels = b["reactionWheelStateEffector"].ReactionWheelStateEffector()
    factory.addToSpacecraft("wheels", wheels, hub)
    parts: dict[str, Any] = dict(sim=sim, hub=hub, wheels=wheels, factory=factory, geometry=geometry, keep=[])
    if any(w.motor_torque_Nm for w in cfg.wheels):
        cmd = messaging.ArrayMotorTorqueMsgPayload()
        cmd.motorTorque = [w.motor_torque_Nm for w in cfg.wheels]
        msg = messaging.ArrayMotorTorqueMsg().write(cmd)
        wheels.rwMotorCmdInMsg.subscribeTo(msg)
        parts["keep"].append(msg)
    # order within a tick (higher priority first): the external loads read the messages written at
    # the previous tick, the wheels and the hub integrate [t_k-1, t_k], then the Python modules
    # read the states at t_k and write the loads for [t_k, t_k+1], then the recorders
    sim.AddModelToTask("dyn", wheels, 20)
    sim.AddModelToTask("dyn", hub, 10)
    if cfg.harmonics:
        harmonics = _wheel_class()(geometry, cfg.harmonics, sc_spec.step_s)
        harmonics.rwSpeedInMsg.subscribeTo(wheels.rwSpeedOutMsg)
        ext = b["extForceTorque"].ExtForceTorque()
        ext.ModelTag = "harmonicLoads"
        ext.cmdForceBodyInMsg.subscribeTo(harmonics.forceOutMsg)
        ext.cmdTorqueInMsg.subscribeTo(harmonics.torqueOutMsg)
        hub.addDynamicEffector(ext)
        sim.AddModelToTask("dyn", ext, 30)
        sim.AddModelToTask("dyn", harmonics, 5)
        parts.update(harmonics=harmonics, harmonic_loads=ext)
    if mount_factory is not None:
        module = mount_factory(parts)
        module.scStateInMsg.subscribeTo(hub.scStateOutMsg)
        ext = b["extForceTorque"].ExtForceTorque()
        ext.ModelTag = "mountLoads"
        ext.cmdForceBodyInMsg.subscribeTo(module.forceOutMsg)
        ext.cmdTorqueInMsg.subscribeTo(module.torqueOutMsg)
        hub.addDynamicEffector(ext)
        sim.AddModelToTask("dyn", ext, 31)
        sim.AddModelToTask("dyn", module, 4)
        parts.update(mount=module, mount_loads=ext)
    parts["state_rec"] = hub.scStateOutMsg.recorder()
    parts["wheel_rec"] = wheels.rwSpeedOutMsg.recorder()
    sim.AddModelToTask("dyn", parts["state_rec"], 0)
    sim.AddModelToTask("dyn", parts["wheel_rec"], 0)
    sim.InitializeSimulation()
    sim.ConfigureStopTime(int(round(stop_time_s * 1e9)))
    return parts


def run(cfg: Config, stop_time_s: float, mount_factory: Callable[[dict], Any] | None = None) -> SpacecraftRun:
    """Build and run ``cfg`` from 0 to ``stop_time_s``; returns the logs."""
    parts = build(cfg, stop_time_s, mount_factory)
    wall0 = time.perf_counter()
    parts["sim"].ExecuteSimulation()
    wall = time.perf_counter() - wall0
    st, wr = parts["state_rec"], parts["wheel_rec"]
    n_w = len(cfg.wheels)
    out = SpacecraftRun(time_s=st.times() * 1e-9, accel_B=np.array(st.nonConservativeAccelpntB_B),
                        alpha=np.array(st.omegaDot_BN_B), omega=np.array(st.omega_BN_B), v_B=np.array(st.v_BN_N),
                        wheel_speed=np.array(wr.wheelSpeeds)[:, :n_w], wheel_theta=np.array(wr.wheelThetas)[:, :n_w],
                        wall_time_s=wall, wheels=parts["geometry"], mount=parts.get("mount"))
    if parts.get("mount") is not None:
        parts["mount"].close()
    return out


def instantaneous_phasors(time_s: np.ndarray, step_average: np.ndarray, freq_Hz: np.ndarray,
                          step_s: float) -> np.ndarray:
    """Phasors (n_lines, channels) of the instantaneous signal whose averages over [t_k-1, t_k] are
    ``step_average`` (rows at t_k): line phasors divided by sinc(w dt/2) e^{-j w dt/2}."""
    from mvp.report import line_phasors
    w_dt = 2 * np.pi * np.asarray(freq_Hz) * step_s
    hold = sinc_half(w_dt) * np.exp(-0.5j * w_dt)
    return line_phasors(time_s, step_average, freq_Hz) / hold[:, None]


def sine_phase_deg(phasor: np.ndarray) -> np.ndarray:
    """Sine phase (deg, in (-180, 180]) of x = Re(X e^{j w t}) = |X| sin(w t + phase)."""
    from mvp.report import wrap_deg
    return wrap_deg(np.degrees(np.angle(phasor)) + 90.0)


# ---------------------------------------------------------------------------
# the profile


@dataclass
class CandidateLine:
    frequency_Hz: float
    sources: list[str]                   # e.g. ["RW1 1x", "RW2 2x"]
    amplitude: np.ndarray                # (6,) predicted at P, x scale (m/s2, rad/s2)
    phase_deg: np.ndarray                # (6,) sine phase, t from the window start
    kept: bool = False
    reason: str = ""                     # why it was left out
    zeroed: list[str] = field(default_factory=list)   # DOFs set to 0 (below their floor)
    target: np.ndarray | None = None     # (6,) the amplitudes in the scenario (zeroed DOFs 0)


@dataclass
class Profile:
    config: Config
    run: SpacecraftRun
    window: slice                        # rows of the analysis window
    candidates: list[CandidateLine]
    floors: np.ndarray                   # (6,) per DOF
    residual_rms: np.ndarray             # (6,) what the lines do not explain, over the window
    signal_rms: np.ndarray               # (6,)
    template: Any                        # the template Scenario

    @property
    def kept(self) -> list[CandidateLine]:
        return [c for c in self.candidates if c.kept]


def _noise_floors(template, window_s: float) -> np.ndarray:
    """Per-DOF standard deviation of a line-amplitude estimate from the template's noisy
    accelerometers over ``window_s``: density / sqrt(window) per sensor, through the inverse sensor map
    (of the accelerometers in use, the plant's nSensors: its least-squares inverse for more than six)."""
    if not template.noise.enabled or template.noise.density <= 0:
        return np.zeros(6)
    from mvp import model
    from mvp.cosim.campaign import resolve_plant
    from mvp.scenario import plant_start_values
    fmu = resolve_plant(template.plant.fmu).fmu if template.plant.fmu != "rig" else None
    known = model.parameter_defaults(fmu)
    p = model.load_platform(fmu, **{k: v for k, v in plant_start_values(template).items()
                                    if k.split("[")[0] in known})     # [sensors] (nSensors, layout) included
    g = model.sensor_to_dof(p)                        # 6 x the accelerometers in use
    return template.noise.density / math.sqrt(window_s) * np.sqrt(np.sum(g ** 2, axis=1))


def mvp_window_s(cfg: Config, template) -> float:
    """The generated campaign's measurement window: the config's ``mvp_window_s``, else the template's."""
    return cfg.profile.mvp_window_s or template.controller.window_s


def candidate_frequencies(cfg: Config) -> list[tuple[float, list[str]]]:
    """(frequency, sources) of every wheel's fundamental and harmonics, coinciding ones merged, ascending."""
    lines: list[tuple[float, list[str]]] = []
    for w in cfg.wheels:
        f_w = abs(w.speed_rpm) / 60.0
        if f_w <= 0:
            continue
        for h in [1.0] + [hm.h for hm in cfg.harmonics]:
            f = h * f_w
            label = f"{w.label} {h:g}x"
            for entry in lines:
                if abs(entry[0] - f) <= 1e-9 * max(f, 1.0):
                    entry[1].append(label)
                    break
            else:
                lines.append((f, [label]))
    return sorted(lines, key=lambda e: e[0])


def profile(cfg: Config, *, template=None) -> Profile:
    """Run the spacecraft of ``cfg`` (constant wheel speeds) over its analysis window and turn the
    line spectrum at the mounting point into the lines of an MVP scenario (see the module doc)."""
    from mvp import scenario as scen
    if cfg.profile is None:
        raise ScenarioError(cfg.path, "kind", '"profile" for a profile', cfg.kind)
    if any(w.motor_torque_Nm for w in cfg.wheels):
        raise ScenarioError(cfg.path, "wheel.motor_torque_Nm", "0 for a profile (constant wheel speeds)")
    ps, h = cfg.profile, cfg.spacecraft.step_s
    template = template or scen.load(ps.mvp_scenario)
    cands = candidate_frequencies(cfg)
    if not cands:
        raise ScenarioError(cfg.path, "wheel.speed_rpm", "at least one spinning wheel")
    n = int(round(ps.window_s / h))
    for f, src in cands:
        periods = f * ps.window_s
        if abs(periods - round(periods)) > 1e-6 * max(periods, 1.0):
            raise ScenarioError(cfg.path, "profile.window_s", f"a whole number of periods of every line "
                                f"({f:g} Hz from {', '.join(src)} gives {periods:g})", ps.window_s)
    result = run(cfg, n * h)
    rows = slice(1, n + 1)               # averages over [t_0, t_1] ... [t_n-1, t_n]: the window [0, T]
    t = result.time_s[rows]
    a = result.point_accel(np.array(cfg.spacecraft.mount_point_m))[rows]
    freqs = np.array([f for f, _ in cands])
    X = instantaneous_phasors(t, a, freqs, h)
    from mvp.report import line_phasors
    recon = np.zeros_like(a)
    Xa = line_phasors(t, a, freqs)        # phasors of the step averages themselves, for the residual
    for i, f in enumerate(freqs):
        recon += np.real(Xa[i][None, :] * np.exp(2j * np.pi * f * t)[:, None])
    resid = a - a.mean(axis=0) - recon
    floors = np.array([ps.min_amplitude[0]] * 3 + [ps.min_amplitude[1]] * 3)
    if ps.min_snr > 0:
        floors = np.maximum(floors, ps.min_snr * _noise_floors(template, mvp_window_s(cfg, template)))
    out = []
    for (f, src), x in zip(cands, X):
        amp = ps.scale * np.abs(x)
        out.append(CandidateLine(frequency_Hz=float(f), sources=src, amplitude=amp, phase_deg=sine_phase_deg(x)))
    lo, hi = ps.band_Hz
    for c in out:
        if c.frequency_Hz < lo:
            c.reason = f"below the platform's band (< {lo:g} Hz; its rigid-body modes reach about 24 Hz)"
        elif c.frequency_Hz > hi:
            c.reason = f"above the acquisition's limit (> {hi:g} Hz)"
        else:
            # a DOF far below the line's largest cannot be held to a few % of itself: the iteration's
            # errors are a fraction of the whole line (rad/s2 compared as m/s2 at LEVER_M)
            normalised = c.amplitude * np.array([1.0] * 3 + [LEVER_M] * 3)
            tiny = normalised < ps.min_relative * normalised.max()
            small = (c.amplitude < floors) | tiny
            if (c.amplitude < floors).all():
                c.reason = "too small: every DOF below its floor (" + ", ".join(
                    f"{DOF_NAMES[d]} {c.amplitude[d]:.2e} < {floors[d]:.1e}" for d in range(6)) + ")"
            else:
                c.zeroed = [DOF_NAMES[d] for d in range(6) if small[d]]
                c.target = np.where(small, 0.0, c.amplitude)
    eligible = [c for c in out if not c.reason]
    eligible.sort(key=lambda c: -float(np.max(c.target / floors)))
    for rank, c in enumerate(eligible):
        if rank < ps.max_lines:
            c.kept = True
        else:
            c.reason = (f"beyond the controller's {ps.max_lines} lines (largest DOF {np.max(c.target / floors):.3g} "
                        f"x its floor, below the kept ones)")
    for c in out:
        if not c.kept:
            c.target = None
    return Profile(config=cfg, run=result, window=rows, candidates=out, floors=floors,
                   residual_rms=np.sqrt(np.mean(resid ** 2, axis=0)),
                   signal_rms=np.sqrt(np.mean((a - a.mean(axis=0)) ** 2, axis=0)), template=template)


def scenario_lines(p: Profile) -> list[CandidateLine]:
    """The kept lines in scenario order: first the line whose Ax is largest against its floor (the
    reference of every relative phase, so the best measured one), then the others in ascending
    frequency. ScenarioError if no line has an Ax component."""
    kept = sorted(p.kept, key=lambda c: c.frequency_Hz)
    if not kept:
        raise ScenarioError(p.config.path, "profile", "at least one line within the band and above its floor "
                            "(see the reasons: python -m mvp basilisk profile prints them)")
    with_ax = [c for c in kept if c.target[0] > 0]
    first = max(with_ax, key=lambda c: c.target[0]) if with_ax else None
    if first is None:
        raise ScenarioError(p.config.path, "spacecraft.mount_point_m", "a profile with an Ax component on some line "
                            "(the MVP's relative phases refer to Ax of line 1)")
    return [first] + [c for c in kept if c is not first]


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"cannot write {v} to TOML")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def to_toml(data: dict, comments: dict[str, list[str]] | None = None) -> str:
    """A small TOML writer for scenario files: scalars and arrays, tables, arrays of tables.
    ``comments`` maps a table name (``"line"`` for the i-th [[line]]: ``"line[i]"``) to comment lines."""
    comments = comments or {}
    out: list[str] = []

    def emit(prefix: str, table: dict) -> None:
        for k, v in table.items():
            if isinstance(v, dict) or (isinstance(v, list) and v and all(isinstance(x, dict) for x in v)):
                continue
            if isinstance(v, list) and v and all(isinstance(x, str) for x in v) and len(_toml_value(v)) > 100:
                out.append(f"{k} = [")
                out.extend(f"  {_toml_value(x)}," for x in v)
                out.append("]")
            else:
                out.append(f"{k} = {_toml_value(v)}")
        for k, v in table.items():
            name = f"{prefix}.{k}" if prefix else k
            if isinstance(v, dict):
                out.append("")
                out.extend(f"# {c}" for c in comments.get(name, []))
                out.append(f"[{name}]")
                emit(name, v)
            elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
                for i, item in enumerate(v):
                    out.append("")
                    out.extend(f"# {c}" for c in comments.get(f"{name}[{i + 1}]", []))
                    out.append(f"[[{name}]]")
                    emit(name, item)

    emit("", data)
    return "\n".join(out) + "\n"


def scenario_text(p: Profile, name: str) -> str:
    """The MVP scenario of profile ``p`` as TOML (the template's tables, the profile's lines)."""
    cfg, tpl = p.config, p.template
    data = tomllib.loads(tpl.path.read_text(encoding="utf-8"))
    lines = scenario_lines(p)
    dropped = [c for c in p.candidates if not c.kept]
    new: dict[str, Any] = {
        "name": name,
        "title": f"Basilisk profile of {cfg.name}: {cfg.title}"[:200],
        "source": (f"python -m mvp basilisk profile {cfg.path.name} (mvp.integration.basilisk): Basilisk "
                   f"spacecraft simulation, acceleration at the mounting point {list(cfg.spacecraft.mount_point_m)} m; "
                   f"template scenario {tpl.name}"),
        "assumptions": list(cfg.assumptions) + [
            f"Lines: the line spectrum of the mounting point's 6-DOF acceleration over {cfg.profile.window_s:g} s "
            f"of Basilisk (step {cfg.spacecraft.step_s:g} s), x {cfg.profile.scale:g}; phases are sine phases "
            f"with t from the start of the Basilisk window.",
            f"Plant, controller, timing and noise: those of the template scenario {tpl.name}"
            + (f", with a {cfg.profile.mvp_window_s:g} s measurement window." if cfg.profile.mvp_window_s else "."),
        ] + [f"Left out: {c.frequency_Hz:g} Hz ({', '.join(c.sources)}): {c.reason}." for c in dropped]
          + [f"{c.frequency_Hz:g} Hz: {', '.join(c.zeroed)} below the floor, target 0." for c in lines if c.zeroed],
    }
    for key in ("plant", "controller"):
        new[key] = data[key]
    if cfg.profile.mvp_window_s:
        new["controller"] = dict(new["controller"], window_s=float(cfg.profile.mvp_window_s))
    new["line"] = [{"frequency_Hz": float(c.frequency_Hz), "amplitude": [float(f"{a:.6g}") for a in c.target],
                    "phase_deg": [round(float(ph), 4) if c.target[d] > 0 else 0.0 for d, ph in enumerate(c.phase_deg)]}
                   for c in lines]
    sim = dict(data["simulation"])
    c = tpl.controller
    campaign = (c.initial_ramp_s + c.settle_s + (c.max_iterations + 1) * mvp_window_s(cfg, tpl)
                + c.max_iterations * (c.ramp_s + c.settle_s))
    sim["stop_time_s"] = float(max(float(sim.get("stop_time_s", 0.0)), round(campaign + 1.0, 6)))
    new["simulation"] = sim
    for key in ("noise", "rig"):
        if key in data:
            new[key] = data[key]
    comments = {f"line[{i + 1}]": [f"{c.frequency_Hz:g} Hz: {', '.join(c.sources)}"] for i, c in enumerate(lines)}
    header = (f"# Generated by `python -m mvp basilisk profile {cfg.path.name}` from the Basilisk spacecraft "
              f"simulation of {cfg.name};\n# edit the config, not this file. Format: mvp.scenario.\n")
    return header + to_toml(new, comments)


def write_scenario(p: Profile, path: Path) -> Path:
    """Write the scenario of ``p`` to ``path`` (its stem is the scenario's name) and check that it loads."""
    from mvp import scenario as scen
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".toml.tmp")
    tmp.write_text(scenario_text(p, path.stem), encoding="utf-8")
    tmp.replace(path)
    scen.load(path)
    return path


def profile_table(p: Profile, record=None) -> str:
    """Per line and DOF: what Basilisk predicted (the target) and, given the campaign's last
    ``record``, what the MVP achieved (the master's true phasors)."""
    from mvp.report import wrap_deg
    lines = scenario_lines(p)
    head = f"{'line':>4s} {'f (Hz)':>7s} {'dof':>4s} {'unit':>7s} {'Basilisk amp':>13s} {'phase':>8s}"
    if record is not None:
        head += f" {'MVP amp':>11s} {'phase':>8s} {'err %':>8s} {'err deg':>8s}"
    out = [head]
    for i, c in enumerate(lines):
        for d in range(6):
            row = (f"{i + 1:4d} {c.frequency_Hz:7g} {DOF_NAMES[d]:>4s} {DOF_UNITS[d]:>7s} {c.target[d]:13.4e} "
                   f"{(c.phase_deg[d] if c.target[d] > 0 else 0.0):8.2f}")
            if record is not None:
                amp, ph = record.true_amplitude[i, d], record.true_phase_deg[i, d]
                if c.target[d] > 0:
                    row += (f" {amp:11.4e} {ph:8.2f} {100 * (amp - c.target[d]) / c.target[d]:8.3f} "
                            f"{float(wrap_deg(ph - c.phase_deg[d])):8.3f}")
                else:
                    row += f" {amp:11.4e} {'':>8s} {'(target 0)':>17s}"
            out.append(row)
    left = [c for c in p.candidates if not c.kept]
    if left:
        out.append("left out:")
        out.extend(f"  {c.frequency_Hz:8g} Hz ({', '.join(c.sources)}): {c.reason}" for c in left)
    zeroed = [c for c in lines if c.zeroed]
    if zeroed:
        out.append("DOFs below their floor (target 0): " + "; ".join(
            f"{c.frequency_Hz:g} Hz: {', '.join(c.zeroed)}" for c in zeroed))
    out.append("floors: " + ", ".join(f"{DOF_NAMES[d]} {p.floors[d]:.2e}" for d in range(6)))
    return "\n".join(out)


def profile_summary(p: Profile, record=None, run_info: dict | None = None) -> dict:
    lines = scenario_lines(p)
    out = {"config": p.config.name, "title": p.config.title, "template": p.template.name,
           "window_s": p.config.profile.window_s, "step_s": p.config.spacecraft.step_s,
           "mount_point_m": list(p.config.spacecraft.mount_point_m), "scale": p.config.profile.scale,
           "basilisk_wall_time_s": p.run.wall_time_s, "floors": p.floors.tolist(),
           "residual_rms_over_signal_rms": (p.residual_rms / np.maximum(p.signal_rms, 1e-300)).tolist(),
           "harmonics": [dataclasses.asdict(hm) for hm in p.config.harmonics],
           "wheels": [dict(dataclasses.asdict(w), U_s=g.U_s, U_d=g.U_d, J_s=g.J_s)
                      for w, g in zip(p.config.wheels, p.run.wheels)],
           "candidates": [{"frequency_Hz": c.frequency_Hz, "sources": c.sources, "amplitude": c.amplitude.tolist(),
                           "phase_deg": c.phase_deg.tolist(), "kept": c.kept, "reason": c.reason,
                           "zeroed": c.zeroed} for c in p.candidates],
           "lines": [{"frequency_Hz": c.frequency_Hz, "target_amplitude": c.target.tolist(),
                      "target_phase_deg": c.phase_deg.tolist()} for c in lines]}
    if record is not None:
        from mvp.report import max_abs, record_errors
        ta = np.array([c.target for c in lines])
        tp = np.array([c.phase_deg for c in lines])
        ea, ep = record_errors(record, ta, tp, "true")
        out["mvp"] = {"iteration": record.iteration, "true_amplitude": record.true_amplitude.tolist(),
                      "true_phase_deg": record.true_phase_deg.tolist(), "max_amplitude_error_pct": max_abs(ea),
                      "max_phase_error_deg": max_abs(ep), **(run_info or {})}
    return out


# ---------------------------------------------------------------------------
# the MVP inside Basilisk


def mount_platform(spec: MountSpec):
    """(plant FMU path, its start values, the platform model with the same parameters)."""
    from mvp import model, scenario as scen
    from mvp.cosim.campaign import resolve_plant
    if spec.mode == "composite":
        sc = scen.load(spec.mvp_scenario)
        fmu = resolve_plant(sc.plant.fmu).fmu
        return fmu, {}, model.load_platform(fmu, **sc.plant.parameters)
    fmu = resolve_plant(spec.plant).fmu
    return fmu, scen.start_values(spec.payload), model.load_platform(fmu, **spec.payload)


def transport(r: np.ndarray) -> np.ndarray:
    """S (6x6): [a_O; alpha] = S [a_B; alpha] for the point O at r from B (rigid body, small motion)."""
    S = np.eye(6)
    S[:3, 3:] = -skew(r)
    return S


def _mount_class():
    sysModel = _bsk()["sysModel"]
    messaging = _bsk()["messaging"]

    class MvpMount(sysModel.SysModel):
        """The MVP's FMUs as a hexapod mount on the Basilisk hub (see the module doc for the physics and
        the timing). In: the hub's ``SCStatesMsg``. Out: ``CmdForceBodyMsg`` (force at B, hub frame) and
        ``CmdTorqueBodyMsg`` (about B) for [t_k, t_k+1]. Logs, row k at t_k: ``base`` (the hub's [a_B;
        alpha], average over [t_k-1, t_k]), ``platform`` (the FMU's platformAccel), ``absolute`` (the
        platform at O), ``instrument`` (at the payload's centre of mass), ``hard`` (the hub's rigid
        motion at that same point: the instrument without the hexapod), ``load`` (on the hub)."""

        def __init__(self, cfg: Config, n_steps: int):
            super().__init__()
            from mvp import model
            from mvp.cosim.instance import Instance
            spec = cfg.mount
            self.ModelTag = "mvpMount"
            self.mode = spec.mode
            self.scStateInMsg = messaging.SCStatesMsgReader()
            self.forceOutMsg = messaging.CmdForceBodyMsg()
            self.torqueOutMsg = messaging.CmdTorqueBodyMsg()
            self._force = messaging.CmdForceBodyMsgPayload()
            self._torque = messaging.CmdTorqueBodyMsgPayload()
            self.h = cfg.spacecraft.step_s
            fmu, start, self.platform = mount_platform(spec)
            if spec.mode == "composite":
                from mvp import scenario as scen
                from mvp.integration import composite
                sc = scen.load(spec.mvp_scenario).with_overrides(noise=False)
                if abs(sc.simulation.step_s - self.h) > 1e-12:
                    raise ScenarioError(cfg.path, "spacecraft.step_s", f"the composite's step "
                                        f"{sc.simulation.step_s:g} s (the controller's sample period)", self.h)
                fmu = composite.build(sc, paths.BUILD_DIR / f"MVPClosedLoop-{sc.name}.fmu", spec.mounting_height_m)
            p = self.platform
            self.M = model.mass_matrix(p)
            J = model.jacobian(p)
            self.J = J
            r_mount = np.array(cfg.spacecraft.mount_point_m)
            self.r_O = r_mount + np.array([0.0, 0.0, p.height])     # the {P} origin O, from B, hub frame
            self.S = transport(self.r_O)
            self.f_eq = -np.linalg.solve(J.T, self.M @ self.S)       # leg forces per base acceleration
            self.hub_load = -self.S.T @ self.M                        # load on the hub per absolute acceleration
            zc = float(p.payloadComHeight)
            self.T_instr = transport(np.array([0.0, 0.0, zc]))          # O -> the payload's centre of mass
            self.S_hard = transport(self.r_O + np.array([0.0, 0.0, zc]))
            self._by_base = np.vstack([self.f_eq, self.S, self.S_hard])     # 18 x 6, one product per step
            self._by_abs = np.vstack([self.hub_load, self.T_instr])          # 12 x 6
            self._base = np.zeros(6)
            self.c_sky = spec.skyhook_damping_Ns_per_m if spec.mode == "skyhook" else 0.0
            self.inst = Instance("mount", fmu, start)
            names = vector("platformAccel", 6)
            self._out_vr = self.inst.refs(names, "output")
            self._out = np.zeros(6)
            import ctypes
            self._ctypes = ctypes
            self._out_ptr = self._out.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
            self._six = ctypes.c_size_t(6)
            if spec.mode != "composite":
                self._in_vr = self.inst.refs(vector("legForce", 6), "input")
                self._in = np.zeros(6)
                self._in_ptr = self._in.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
            self._t, self._h, self._one = ctypes.c_double(0.0), ctypes.c_double(self.h), ctypes.c_int(1)
            n = n_steps + 1
            self.log = {k: np.zeros((n, 6)) for k in ("base", "platform", "absolute", "instrument", "hard", "load")}
            self.k = 0
            self._load_prev = np.zeros(6)
            self._v_hp = np.zeros(6)              # skyhook: high-passed absolute velocity (generalised, at O)
            self._hp = math.exp(-2 * math.pi * 0.5 * self.h)
            self.update_wall_s = 0.0
            self.fmu_wall_s = 0.0
            self.steps = 0

        def close(self) -> None:
            self.inst.close()

        def Reset(self, CurrentSimNanos):
            self.k = 0
            self._write(np.zeros(6), CurrentSimNanos)

        def _write(self, load: np.ndarray, t_ns) -> None:
            self._force.forceRequestBody = load[:3].tolist()
            self._torque.torqueRequestBody = load[3:].tolist()
            self.forceOutMsg.write(self._force, t_ns, self.moduleID)
            self.torqueOutMsg.write(self._torque, t_ns, self.moduleID)

        def UpdateState(self, CurrentSimNanos):
            w0 = time.perf_counter()
            k = int(round(CurrentSimNanos * 1e-9 / self.h))
            if k == 0 or k >= len(self.log["base"]):
                self._write(np.zeros(6), CurrentSimNanos)
                return
            s = self.scStateInMsg()
            base = self._base
            base[:3] = s.nonConservativeAccelpntB_B                  # averages over [t_k-1, t_k]
            base[3:] = s.omegaDot_BN_B
            from_base = self._by_base @ base                          # f_eq, S a_base, the hard-mounted point
            inst = self.inst
            if self.mode != "composite":
                self._in[:] = from_base[:6]
                if self.c_sky:
                    self._in -= self.c_sky * (self.J @ self._v_hp)
                inst.check(inst.set_real(inst.c, self._in_vr, self._six, self._in_ptr), "fmi2SetReal")
            self._t.value = (k - 1) * self.h
            f0 = time.perf_counter()
            inst.check(inst.do_step(inst.c, self._t, self._h, self._one), "fmi2DoStep", (k - 1) * self.h)
            self.fmu_wall_s += time.perf_counter() - f0
            inst.check(inst.get_real(inst.c, self._out_vr, self._six, self._out_ptr), "fmi2GetReal")
            lg = self.log
            lg["platform"][k] = self._out
            absolute = lg["absolute"][k]
            absolute[:] = self._out if self.mode == "composite" else self._out + from_base[6:12]
            if self.c_sky:
                self._v_hp = self._hp * (self._v_hp + 0.5 * self.h * (lg["absolute"][k - 1] + absolute))
            from_abs = self._by_abs @ absolute
            load = from_abs[:6]
            lg["base"][k] = base
            lg["instrument"][k] = from_abs[6:]
            lg["hard"][k] = from_base[12:]
            lg["load"][k] = load
            self._write(1.5 * load - 0.5 * self._load_prev, CurrentSimNanos)   # at mid [t_k, t_k+1]
            self._load_prev = load
            self.steps += 1
            self.update_wall_s += time.perf_counter() - w0

    return MvpMount


@dataclass
class MountRun:
    config: Config
    run: SpacecraftRun
    log: dict[str, np.ndarray]
    cost: dict[str, float]


def mount(cfg: Config, stop_time_s: float | None = None, *, baseline_wall_s: float | None = None) -> MountRun:
    """Run the spacecraft of ``cfg`` with the MVP mount module; the instrument's motion on the hexapod and
    without it (the hub's rigid motion at the same point). ``cost``: wall time per step of the whole
    Basilisk run, of the mount module (FMU included) and of the FMU's doStep."""
    if cfg.mount is None:
        raise ScenarioError(cfg.path, "kind", '"mount" for the MVP inside Basilisk', cfg.kind)
    stop = stop_time_s or cfg.mount.stop_time_s
    n = int(round(stop / cfg.spacecraft.step_s))
    cls = _mount_class()
    holder = {}

    def factory(parts):
        holder["m"] = cls(cfg, n)
        return holder["m"]

    result = run(cfg, stop, factory)
    m = holder["m"]
    steps = max(m.steps, 1)
    cost = {"steps": n, "basilisk_wall_s": result.wall_time_s, "per_step_us": 1e6 * result.wall_time_s / n,
            "mount_module_per_step_us": 1e6 * m.update_wall_s / steps, "fmu_do_step_per_step_us": 1e6 * m.fmu_wall_s / steps}
    if baseline_wall_s is not None:
        cost["without_mount_per_step_us"] = 1e6 * baseline_wall_s / n
    return MountRun(cfg, result, m.log, cost)


# ---------------------------------------------------------------------------
# the linear reference: hub + hexapod + instrument as one linear system


def wheel_phasors(cfg: Config, geometry: list[WheelGeometry]) -> list[tuple[float, np.ndarray]]:
    """The wheels' loads at constant speed (theta = Omega t) as (frequency, phasor (6,) of [force at B;
    torque about B]) with load(t) = Re(phasor e^{j w t}): Basilisk's JitterSimple 1x line and the
    harmonics of the Masterson et al. model, continuous in time."""
    out: list[tuple[float, np.ndarray]] = []
    for w, g in zip(cfg.wheels, geometry):
        om = w.speed_rpm * math.pi / 30.0
        for h, C, D, A, ph in [(1.0, g.U_s, g.U_d, 0.0, 0.0)] + [
                (hm.h, hm.radial_force_kgm, hm.radial_torque_kgm2, hm.axial_force_kgm, math.radians(hm.phase_deg))
                for hm in cfg.harmonics]:
            if om == 0:
                continue
            rot = np.exp(1j * ph) * (g.w2 - 1j * g.w3)            # cos(phi) w2 + sin(phi) w3
            force = om ** 2 * (C * rot + A * np.exp(1j * ph) * (-1j) * g.gs)
            torque = om ** 2 * D * rot + np.cross(g.r, force)
            f = h * om / (2 * math.pi)
            if f < 0:                                              # a wheel spinning backwards
                f, force, torque = -f, np.conj(force), np.conj(torque)
            out.append((f, np.concatenate([force, torque])))
    return out


def hub_mass_matrix(spec: SpacecraftSpec, geometry: list[WheelGeometry] | None = None) -> np.ndarray:
    """6x6 mass matrix of the rigid hub about B (generalised coordinates: B's displacement, rotation).
    With ``geometry``: Basilisk's hub inertia includes the wheels, and a wheel whose motor torque is
    given does not follow the hub about its spin axis, so J_s gs gs' is taken off (measured: the hub's
    angular response then agrees to 1e-7)."""
    m, c = spec.hub_mass_kg, np.array(spec.hub_com_m)
    C = skew(c)
    inertia = np.array(spec.hub_inertia_kgm2) - sum((g.J_s * np.outer(g.gs, g.gs) for g in geometry or []),
                                                    np.zeros((3, 3)))
    return np.block([[m * np.eye(3), -m * C], [m * C, inertia + m * C.T @ C]])


def linear_reference(cfg: Config, geometry: list[WheelGeometry], t: np.ndarray,
                     coupled: bool = True) -> dict[str, np.ndarray]:
    """The coupled system as one linear model, solved exactly from rest at the samples ``t`` (uniform):
    hub (6 DOF about B, :func:`hub_mass_matrix`, the wheels' momentum h as the gyroscopic term
    -skew(h) omega), the hexapod's relative motion q (M, K, C of :mod:`mvp.model`, base motion through
    S), passive legs; forced by :func:`wheel_phasors` (steady state per line plus the free response
    e^{At} that starts it from rest). Returns ``hub`` ([a_B; alpha]), ``absolute`` (platform at O),
    ``instrument`` (payload centre of mass), as :class:`MvpMount` logs them. ``coupled=False``: the
    hexapod's reaction on the hub left out (the hub moves as if alone), for comparison."""
    from scipy.linalg import expm
    from mvp import model
    _, _, p = mount_platform(cfg.mount)
    M, K, C = model.mass_matrix(p), model.stiffness_matrix(p), model.damping_matrix(p)
    r_O = np.array(cfg.spacecraft.mount_point_m) + np.array([0.0, 0.0, p.height])
    S = transport(r_O)
    Mh = hub_mass_matrix(cfg.spacecraft, geometry)
    Msys = (np.block([[Mh + S.T @ M @ S, S.T @ M], [M @ S, M]]) if coupled
            else np.block([[Mh, np.zeros((6, 6))], [M @ S, M]]))
    Csys, Ksys = np.zeros((12, 12)), np.zeros((12, 12))
    Csys[6:, 6:], Ksys[6:, 6:] = C, K
    hw = sum((g.J_s * w.speed_rpm * math.pi / 30.0 * g.gs for w, g in zip(cfg.wheels, geometry)), np.zeros(3))
    Csys[3:6, 3:6] = -skew(hw)
    Minv = np.linalg.inv(Msys)
    A = np.block([[np.zeros((12, 12)), np.eye(12)], [-Minv @ Ksys, -Minv @ Csys]])
    B = np.vstack([np.zeros((12, 6)), Minv[:, :6]])
    t = np.asarray(t, dtype=float)
    x_p = np.zeros((len(t), 24))
    dx_p = np.zeros((len(t), 24), dtype=complex)
    x0_p = np.zeros(24)
    for f, load in wheel_phasors(cfg, geometry):
        w = 2 * math.pi * f
        X = np.linalg.solve(1j * w * np.eye(24) - A, B @ load)
        e = np.exp(1j * w * t)[:, None]
        x_p += np.real(X[None, :] * e)
        dx_p += 1j * w * X[None, :] * e
        x0_p += np.real(X)
    # free response from x(0) = 0: e^{A t_k} (0 - x_p(0)), by powers of e^{A dt}
    step = expm(A * (t[1] - t[0]))
    free = np.zeros((len(t), 24))
    z = -x0_p
    for k in range(len(t)):
        free[k] = z
        z = step @ z
    acc = (np.real(dx_p) + free @ A.T)[:, 12:]          # d/dt of the velocities
    hub, q_dd = acc[:, :6], acc[:, 6:]
    absolute = hub @ S.T + q_dd
    zc = float(p.payloadComHeight)
    return {"hub": hub, "absolute": absolute, "instrument": absolute @ transport(np.array([0.0, 0.0, zc])).T}


# ---------------------------------------------------------------------------
# the command line


def _write_json(path: Path, data: dict) -> None:
    from mvp.writer import write_json
    write_json(path, data)


def cmd_profile(args) -> int:
    from mvp import scenario as scen
    cfg = load(args.config)
    out_dir = Path(args.out or RESULTS_DIR / cfg.name)
    p = profile(cfg)
    name = f"{cfg.name}-profile"
    path = write_scenario(p, Path(args.scenario_out) if args.scenario_out else out_dir / f"{name}.toml")
    print(f"{cfg.name}: Basilisk, {p.config.profile.window_s:g} s of {cfg.spacecraft.step_s:g} s steps in "
          f"{p.run.wall_time_s:.2f} s wall; {len(p.kept)} line(s) kept of {len(p.candidates)}; scenario {path}")
    record, info = None, None
    if args.simulate:
        from mvp.cosim import fmpy_master
        sc = scen.load(path)
        if args.no_noise:
            sc = sc.with_overrides(noise=False)
        wall0 = time.perf_counter()
        result = fmpy_master.run_closed_loop(sc)
        info = {"status": result.outcome.status, "wall_time_s": time.perf_counter() - wall0,
                "noise": sc.noise.enabled, "scenario": str(path)}
        record = result.records[-1] if result.records else None
        print(f"{sc.name}: MVP campaign {result.outcome.status} ({result.outcome.message}), "
              f"{len(result.records)} acquisitions, {info['wall_time_s']:.1f} s wall")
    table = profile_table(p, record)
    print(table)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "report.txt").write_text(table + "\n", encoding="utf-8")
    summary = profile_summary(p, record, info)
    _write_json(out_dir / "profile.json", summary)
    if record is not None:
        print(f"{cfg.name}: MVP after iteration {record.iteration}: max |amplitude error| "
              f"{summary['mvp']['max_amplitude_error_pct']:.3f} %, max |phase error| "
              f"{summary['mvp']['max_phase_error_deg']:.3f} deg (true phasors)")
    if not args.no_plot:
        from mvp.integration import basilisk_plots
        from mvp.plots import save
        save(basilisk_plots.profile_figure(p, record), out_dir / "profile.png")
        print(f"{cfg.name}: figure {out_dir / 'profile.png'}")
    return 0


def mount_summary(r: MountRun) -> dict:
    lg, h = r.log, r.config.spacecraft.step_s
    n = len(lg["instrument"])
    last = slice(max(1, n - int(round(1.0 / h))), n)       # the last second
    out = {"config": r.config.name, "title": r.config.title, "mode": r.config.mount.mode,
           "simulated_s": float(r.run.time_s[-1]), "cost": r.cost,
           "wheel_speed_rpm_start_end": [[float(s[0] * 30 / math.pi), float(s[-1] * 30 / math.pi)]
                                        for s in r.run.wheel_speed.T],
           "rms_last_second": {"with_hexapod": np.sqrt(np.mean(lg["instrument"][last] ** 2, axis=0)).tolist(),
                               "without_hexapod": np.sqrt(np.mean(lg["hard"][last] ** 2, axis=0)).tolist()},
           "units": list(DOF_UNITS), "dofs": list(DOF_NAMES)}
    return out


def cmd_mount(args) -> int:
    cfg = load(args.config)
    out_dir = Path(args.out or RESULTS_DIR / cfg.name)
    stop = args.stop_time or cfg.mount.stop_time_s
    r = mount(cfg, stop)
    print(f"{cfg.name}: {cfg.mount.mode} mount, {stop:g} s simulated in {r.run.wall_time_s:.1f} s wall: "
          f"{r.cost['per_step_us']:.0f} us per step (mount module {r.cost['mount_module_per_step_us']:.0f} us, "
          f"its FMU doStep {r.cost['fmu_do_step_per_step_us']:.1f} us)")
    summary = mount_summary(r)
    out_dir.mkdir(parents=True, exist_ok=True)
    _write_json(out_dir / "mount.json", summary)
    np.savez_compressed(out_dir / "mount.npz", time_s=r.run.time_s, wheel_speed=r.run.wheel_speed,
                        **{k: v for k, v in r.log.items()})
    rms = summary["rms_last_second"]
    for d in range(6):
        print(f"  {DOF_NAMES[d]:>3s}: rms over the last second {rms['with_hexapod'][d]:.3e} on the hexapod, "
              f"{rms['without_hexapod'][d]:.3e} hard-mounted ({DOF_UNITS[d]})")
    if not args.no_plot:
        from mvp.integration import basilisk_plots
        from mvp.plots import save
        save(basilisk_plots.mount_figure(r), out_dir / "mount.png")
        print(f"{cfg.name}: figure {out_dir / 'mount.png'}")
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m mvp basilisk", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    a = sub.add_parser("profile", help="a Basilisk spacecraft's line spectrum at the mounting point -> an MVP scenario",
                       description="Run the spacecraft of a kind = \"profile\" config, write the MVP scenario of its "
                                   "line spectrum at the mounting point (and, with --simulate, run its campaign and "
                                   "compare).")
    a.add_argument("config", help="scenarios/basilisk/<name>.toml (a name or a path)")
    a.add_argument("--out", type=Path, help="results folder (default results/basilisk/<config>)")
    a.add_argument("--scenario-out", type=Path, help="the scenario file (default <out>/<config>-profile.toml)")
    a.add_argument("--simulate", action="store_true", help="run the MVP campaign on the generated scenario")
    a.add_argument("--no-noise", action="store_true", help="with --simulate: without the accelerometer noise")
    a.add_argument("--no-plot", action="store_true")
    m = sub.add_parser("mount", help="the MVP's FMUs as a hexapod mount on a Basilisk spacecraft",
                       description="Run the spacecraft of a kind = \"mount\" config with the MVP mount module; "
                                   "plot the instrument's acceleration with and without the hexapod.")
    m.add_argument("config")
    m.add_argument("--out", type=Path, help="results folder (default results/basilisk/<config>)")
    m.add_argument("--stop-time", type=float, help="simulated seconds instead of the config's")
    m.add_argument("--no-plot", action="store_true")
    args = p.parse_args(argv)
    try:
        return cmd_profile(args) if args.command == "profile" else cmd_mount(args)
    except ScenarioError as exc:
        print(f"mvp.integration.basilisk: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
