"""Accelerometer layouts: how well N single-axis channels determine the six DOF.

A channel at position p (m, from O in {P}) with sensitive axis d reads
``d . (a + alpha x p) = [d, p x d] . [a; alpha]``, so N channels give the N x 6
sensor matrix S (:func:`sensor_matrix`). With N = 6 it is inverted; with more
channels the six DOF follow by least squares, ``x = (S^T S)^-1 S^T y``, and
the residual ``y - S x`` is what lets a controller see a channel that lies
(a sensitivity error, a tilt, a dead channel): with six channels there is no
residual at all.

Independent noise of rms ``sigma`` on every channel gives DOF errors of rms
``sigma sqrt(diag((S^T S)^-1))``: :func:`noise_amplification` (per DOF,
dimensionless for x y z, 1/m for rx ry rz). :func:`layout_study` sets the
platform's own layouts, read from the plant FMU's parameters (Modelica's
``PlatformData``: ``nSensors``, ``sensorPosition``, ``sensorDirection``), beside
triaxial alternatives on the same ring (:data:`LAYOUTS`):

- the default six channels (``nSensors = 6``): a tangential and a vertical
  sensor at 0, 120 and 240 deg;
- the recommended twelve (``nSensors = 12`` with the default positions and
  directions): the same pairs at 60, 180 and 300 deg as well. Its S'S is twice
  the default's (a ring symmetric under rotations by 120 deg has an S'S that
  every rotation about z leaves unchanged, and the second half is the first
  rotated by 60 deg), so every DOF's noise amplification falls by sqrt(2).

What a layout can *verify* depends on its calibration as well: :func:`capability` gives, per
DOF, the half-width (as a campaign reports it: K_SYSTEMATIC = 2.58 sigma) of the amplitude (%) and relative-phase (deg) errors that the sensors'
tolerance class (:class:`mvp.calibration.SensorClass`) leaves in the reconstructed targets, with
the nominal axes (``calibration="none"``: the class's prior) or after the in-situ
self-calibration from the controller's identification (``"self"``:
:func:`mvp.calibration.posterior_covariance`). :func:`capability_study` compares the candidate
layouts of :data:`CANDIDATES` (at most twelve channels each), :func:`format_capability` prints it
and marks the DOF a tolerance cannot verify.

``python -m mvp sensors`` prints both studies (python/mvp/SENSORS_AND_FRF.md, "Accelerometers").
"""
from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from mvp import calibration as _calibration
from mvp.contract import DOF_NAMES
from mvp.uncertainty import K_SYSTEMATIC
from mvp import model
from mvp import scenario
from mvp.uncertainty import target_phasors

__all__ = ["sensor_matrix", "noise_amplification", "triaxial_layout", "ring", "LAYOUTS", "layout_study",
           "format_study", "CANDIDATES", "capability", "capability_study", "format_capability"]


def sensor_matrix(positions_m: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """S (N x 6): channel signals = S @ [a_O; alpha], the directions normalised (the layout's
    geometry alone; :func:`mvp.model.sensor_matrix` keeps their lengths, the sensitivities)."""
    d = np.asarray(directions, float)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    return np.hstack([d, np.cross(np.asarray(positions_m, float), d)])


def noise_amplification(S: np.ndarray) -> np.ndarray:
    """rms DOF error per unit rms channel noise of the least-squares reconstruction (6,)."""
    return np.sqrt(np.diag(np.linalg.inv(S.T @ S)))


def triaxial_layout(n_sensors: int, radius_m: float, height_m: float, first_deg: float = 0.0):
    """``n_sensors`` triaxial sensors equally spaced on a circle: (positions (3n x 3), axes (3n x 3)),
    each sensor's x, y, z channels along {P}'s axes."""
    az = np.radians(first_deg) + 2 * np.pi * np.arange(n_sensors) / n_sensors
    points = np.stack([radius_m * np.cos(az), radius_m * np.sin(az), np.full(n_sensors, height_m)], axis=1)
    return np.repeat(points, 3, axis=0), np.tile(np.eye(3), (n_sensors, 1))


def ring(platform) -> tuple[float, float]:
    """Radius and height above O (m) of the platform's accelerometer ring (its first channel)."""
    p = np.asarray(platform.sensorPosition, float)[0]
    return float(np.hypot(p[0], p[1])), float(p[2])


def _channels(platform, n: int):
    """The platform's first ``n`` channels (positions, directions), as Modelica defines them."""
    return (np.asarray(platform.sensorPosition, float)[:n], np.asarray(platform.sensorDirection, float)[:n])


def _triaxial(n: int, factor: float = 1.0):
    def make(platform):
        r, h = ring(platform)
        return (f"{n} triaxial on {'the' if factor == 1 else 'a'} {factor * r:.2f} m circle", *triaxial_layout(n, factor * r, h))
    return make


#: layouts compared by :func:`layout_study`: key -> f(platform) -> (description, positions, directions)
LAYOUTS: dict[str, Callable] = {
    "default": lambda p: (f"default (nSensors = 6): 3 tangential + 3 vertical, {ring(p)[0]:.2f} m ring",
                          *_channels(p, 6)),
    "recommended": lambda p: (f"recommended (nSensors = 12): 6 tangential + 6 vertical, the same ring",
                              *_channels(p, len(p.sensorPosition))),
    "4 triaxial": _triaxial(4),
    "4 triaxial, double radius": _triaxial(4, 2.0),
    "3 triaxial": _triaxial(3),
}


def layout_study(platform) -> list[dict]:
    """Per layout: description, channels, largest radius of a channel (m), condition number of S,
    noise amplification per DOF."""
    out = []
    for key, make in LAYOUTS.items():
        description, positions, directions = make(platform)
        S = sensor_matrix(positions, directions)
        amp = noise_amplification(S)
        out.append({"layout": key, "description": description, "channels": len(S),
                    "radius_m": float(np.max(np.hypot(positions[:, 0], positions[:, 1]))),
                    "condition": float(np.linalg.cond(S)),
                    "noise_amplification": dict(zip(DOF_NAMES, map(float, amp)))})
    return out


def format_study(rows: list[dict], upper_radius_m: float | None = None) -> str:
    width = max(len(r["description"]) for r in rows) + 2
    head = f"{'layout':<{width}s}{'N':>4s}{'r (m)':>7s}{'cond':>7s}" + "".join(f"{d:>7s}" for d in DOF_NAMES)
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r['description']:<{width}s}{r['channels']:>4d}{r['radius_m']:>7.2f}{r['condition']:>7.1f}"
                     + "".join(f"{v:>7.2f}" for v in r["noise_amplification"].values()))
    lines.append("noise amplification: rms DOF error per rms channel noise (Ax Ay Az: -, Arx Ary Arz: 1/m), "
                 "least squares; r: the largest radius of a channel"
                 + (f" (upper joint circle: {upper_radius_m:.2f} m)" if upper_radius_m else ""))
    return "\n".join(lines)




def _max_over_lines(values: np.ndarray) -> list[float]:
    """Per DOF the largest of the lines' values (NaN where every line's is NaN: a DOF never driven)."""
    out = []
    for column in np.asarray(values, float).T:
        finite = column[np.isfinite(column)]
        out.append(float(finite.max()) if len(finite) else float("nan"))
    return out


def capability(positions: np.ndarray, directions: np.ndarray, cls: "_calibration.SensorClass",
               target_phasors: np.ndarray, *, calibration: str = "none", noise_sigma=1e-5,
               level: float = _calibration.CALIBRATION_LEVEL) -> dict:
    """What a layout of sensors of class ``cls`` can verify: per DOF the reported half-width (the
    campaign's coverage factor on a systematic term, :data:`mvp.uncertainty.K_SYSTEMATIC` sigma)
    of the amplitude (%) and relative-phase (deg) errors its calibration leaves, max over the lines.

    Parameters
    ----------
    positions, directions : ndarray (n, 3)
        The layout (m, in {P}) and its nominal axes.
    cls : SensorClass
        The sensors' tolerance class.
    target_phasors : ndarray (L, 6) complex
        The lines' targets ``A e^{j phi}`` (m/s2, rad/s2).
    calibration : {"none", "self"}
        ``"none"``: the nominal axes with the class's prior; ``"self"``: the posterior of the in-situ
        self-calibration from its drives (:func:`mvp.calibration.calibration_patterns`), predicted by
        :func:`mvp.calibration.posterior_covariance`.
    noise_sigma : float or ndarray (n,)
        Standard deviation of each phasor component of a channel (m/s2), for ``"self"``.
    level : float
        The calibration patterns' response per target norm (``"self"``).

    Returns
    -------
    dict
        ``calibration``, ``channels``, ``amplitude_pct`` and ``phase_deg`` (DOF name -> half-width,
        max over the lines; NaN for a DOF no line drives), ``per_line`` (the same, (L, 6) lists).
    """
    x = np.asarray(target_phasors, complex).reshape(-1, 6)
    d = np.asarray(directions, float)
    if calibration == "none":
        covariance = cls.prior_covariance(d)
    elif calibration == "self":
        covariance = _calibration.posterior_covariance(positions, d, cls,
                                                       _calibration.calibration_patterns(x, level), noise_sigma)
    else:
        raise ValueError(f"calibration: 'none' or 'self', got {calibration!r}")
    cal = _calibration.Calibration(positions, d, covariance, cls, calibration)
    amplitude, phase = _calibration.dof_uncertainty(cal, x)
    amplitude, phase = K_SYSTEMATIC * amplitude, K_SYSTEMATIC * phase
    return {"calibration": calibration, "channels": len(d),
            "amplitude_pct": dict(zip(DOF_NAMES, _max_over_lines(amplitude))),
            "phase_deg": dict(zip(DOF_NAMES, _max_over_lines(phase))),
            "per_line": {"amplitude_pct": amplitude.tolist(), "phase_deg": phase.tolist()}}


def _triaxial_at(n: int, radius_m: float):
    def make(platform):
        h = ring(platform)[1]
        return (f"{n} triaxial on a {radius_m:.2f} m circle", *triaxial_layout(n, radius_m, h))
    return make


def _three_and_one_above(radius_m: float = 0.25, above_m: float = 0.18):
    def make(platform):
        h = ring(platform)[1]
        p3, d3 = triaxial_layout(3, radius_m, h)
        p1, d1 = triaxial_layout(1, 0.0, h + above_m)
        return (f"3 triaxial on a {radius_m:.2f} m circle + 1 triaxial {above_m:.2f} m above the centre",
                np.vstack([p3, p1]), np.vstack([d3, d1]))
    return make


#: layouts compared by :func:`capability_study` (at most 12 channels each): key -> f(platform) ->
#: (description, positions, directions). The circles are at the ring's height; 0.20 and 0.30 m lie
#: beyond the upper joint circle (on a payload plate or outriggers)
CANDIDATES: dict[str, Callable] = {
    "default": LAYOUTS["default"],
    "recommended": LAYOUTS["recommended"],
    "4 triaxial": _triaxial(4),
    "4 triaxial, 0.20 m": _triaxial_at(4, 0.20),
    "4 triaxial, 0.30 m": _triaxial_at(4, 0.30),
    "3 triaxial + 1 above": _three_and_one_above(),
}


def capability_study(platform, cls: "_calibration.SensorClass", target_phasors: np.ndarray,
                     candidates: dict[str, Callable] | None = None, *, noise_sigma=1e-5,
                     level: float = _calibration.CALIBRATION_LEVEL) -> list[dict]:
    """:func:`capability` of each candidate layout, without and with self-calibration.

    Returns one dict per layout: ``layout``, ``description``, ``channels``, ``radius_m``,
    ``sensor_class`` (its fields), ``none`` and ``self`` (:func:`capability`'s dicts).
    """
    rows = []
    for key, make in (CANDIDATES if candidates is None else candidates).items():
        description, positions, directions = make(platform)
        if len(positions) > 12:
            raise ValueError(f"layout {key!r}: {len(positions)} channels, at most 12")
        row = {"layout": key, "description": description, "channels": len(positions),
               "radius_m": float(np.max(np.hypot(positions[:, 0], positions[:, 1]))),
               "sensor_class": dataclasses.asdict(cls)}
        for method in ("none", "self"):
            row[method] = capability(positions, directions, cls, target_phasors, calibration=method,
                                     noise_sigma=noise_sigma, level=level)
        rows.append(row)
    return rows


def format_capability(rows: list[dict], tolerance: tuple[float, float] = (1.0, 1.0)) -> str:
    """The capability study as a table: per layout and calibration, per DOF ``amplitude/phase``
    (half-widths at K_SYSTEMATIC sigma, % and deg), ``*`` where either exceeds ``tolerance`` = (amplitude %, phase
    deg): a DOF the calibration alone does not let that tolerance verify."""
    amp_tol, phase_tol = tolerance
    width = max(len(r["description"]) for r in rows) + 2
    cell = 13
    head = f"{'layout':<{width}s}{'N':>4s}  {'calib':<6s}" + "".join(f"{d:>{cell}s}" for d in DOF_NAMES)
    lines = []
    if rows:
        c = rows[0]["sensor_class"]
        lines.append(f"sensor class: sensitivity +-{100 * c['sensitivity_tolerance']:g} %, transverse "
                     f"+-{100 * c['transverse_tolerance']:g} %, misalignment +-{c['misalignment_deg']:g} deg")
    lines += [head, "-" * len(head)]
    for r in rows:
        for i, method in enumerate(("none", "self")):
            cap = r[method]
            cells = []
            for dof in DOF_NAMES:
                a, p = cap["amplitude_pct"][dof], cap["phase_deg"][dof]
                if not np.isfinite(a):
                    cells.append(f"{'-':>{cell}s}")
                    continue
                bad = a > amp_tol or (np.isfinite(p) and p > phase_tol)
                cells.append(f"{f'{a:.2f}/{p:.2f}' + ('*' if bad else ' '):>{cell}s}")
            label = (f"{r['description']:<{width}s}{r['channels']:>4d}" if i == 0 else " " * (width + 4))
            lines.append(f"{label}  {method:<6s}" + "".join(cells))
    lines.append(f"half-widths ({K_SYSTEMATIC:.2f} sigma, as a campaign reports the calibration's term) of the "
                 "amplitude (%) / relative phase (deg) errors the sensors' calibration leaves, max over the lines; "
                 "none: nominal axes, self: after the in-situ self-calibration")
    lines.append(f"*: not verifiable at +-{amp_tol:g} % / +-{phase_tol:g} deg (the calibration alone leaves more)")
    return "\n".join(lines)


def _scenario_targets(name: str) -> tuple[np.ndarray, tuple[float, float] | None]:
    s = scenario.load(name)
    x = target_phasors(s)
    c = s.controller
    tol = ((c.amplitude_tolerance_pct, c.phase_tolerance_deg)
           if c.amplitude_tolerance_pct > 0 and c.phase_tolerance_deg > 0 else None)
    return x, tol


def command(sensor_class=(0.01, 0.01, 0.5), scenario="trial2", tolerance=None, noise=1e-5) -> int:
    """``python -m mvp sensors``'s work (:mod:`mvp.cli.tools` parses its options); returns the exit code."""
    platform = model.load_platform()
    print(format_study(layout_study(platform), platform.upperRadius))
    try:
        cls = _calibration.SensorClass(*sensor_class)
        targets, scenario_tolerance = _scenario_targets(scenario)
    except (ValueError, OSError) as exc:
        raise ValueError(str(exc)) from None
    tolerance = tuple(tolerance) if tolerance else (scenario_tolerance or (1.0, 1.0))
    print()
    print(f"capability with the targets of {scenario}:")
    print(format_capability(capability_study(platform, cls, targets, noise_sigma=noise), tolerance))
    return 0
