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

``python -m mvp sensors`` prints the study (README, "Accelerometers").
"""
from __future__ import annotations

import argparse
from typing import Callable

import numpy as np

from mvp.contract import DOF_NAMES

__all__ = ["sensor_matrix", "noise_amplification", "triaxial_layout", "ring", "LAYOUTS", "layout_study",
           "format_study"]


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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mvp sensors", description=__doc__.splitlines()[0])
    parser.parse_args(argv)
    from mvp import model
    platform = model.load_platform()
    print(format_study(layout_study(platform), platform.upperRadius))
    return 0
