"""Plants that differ from the controller's model the way a real rig does (helpers, no tests).

Each is a linear plant in float64, stepped sample by sample like a Co-Simulation slave
(the force is held over the step): the sensor outputs of ``M q'' + C q' + K q = J' f``
with ``f`` the applied leg forces. What differs from the controller's model:

- the moving body's mass and inertia (``massScale``/``inertiaScale``, or a payload the
  controller is told wrongly);
- an unknown transport delay of the drive (whole samples);
- an unmodelled axial mode of every leg: the applied force follows the command through
  ``w^2/(s^2 + 2 z w s + w^2)`` (the actuator's moving mass against the leg's axial
  stiffness), which at 150 Hz shifts the response at 50-100 Hz by 12-80 % and up to 5 deg;
- a leg whose force acts with the wrong sign (a miswired actuator), which no controller
  of this kind can follow.
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from mvp import model
from oracles import control_law

TS = 1e-4


def _zoh(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, ts: float) -> control_law.LinearPlant:
    """Exact zero-order-hold discretisation of x' = A x + B u, y = C x + D u."""
    n, m = B.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n], aug[:n, n:] = A * ts, B * ts
    E = expm(aug)
    return control_law.LinearPlant(E[:n, :n], E[:n, n:], C, D)


def rig(platform: model.Platform, leg_mode_hz: float | None = None, leg_mode_damping: float = 0.02,
        leg_sign: np.ndarray | None = None, ts: float = TS) -> control_law.LinearPlant:
    """The platform's linear plant, optionally with a leg mode and a sign per leg."""
    M, C, K = model.mass_matrix(platform), model.damping_matrix(platform), model.stiffness_matrix(platform)
    J, S = model.jacobian(platform), model.sensor_matrix(platform)
    Minv = np.linalg.inv(M)
    sign = np.diag(np.ones(6) if leg_sign is None else np.asarray(leg_sign, float))
    A_body = np.block([[np.zeros((6, 6)), np.eye(6)], [-Minv @ K, -Minv @ C]])
    B_body = np.vstack([np.zeros((6, 6)), Minv @ J.T @ sign])
    C_body = S @ A_body[6:, :]
    D_body = S @ B_body[6:, :]
    if leg_mode_hz is None:
        return _zoh(A_body, B_body, C_body, D_body, ts)
    w, z = 2 * np.pi * leg_mode_hz, leg_mode_damping
    # leg filter states (applied force f and its rate), driven by the command u
    A_leg = np.block([[np.zeros((6, 6)), np.eye(6)], [-w * w * np.eye(6), -2 * z * w * np.eye(6)]])
    B_leg = np.vstack([np.zeros((6, 6)), w * w * np.eye(6)])
    A = np.block([[A_body, B_body @ np.hstack([np.eye(6), np.zeros((6, 6))])], [np.zeros((12, 12)), A_leg]])
    B = np.vstack([np.zeros((12, 6)), B_leg])
    Cm = np.hstack([C_body, D_body @ np.hstack([np.eye(6), np.zeros((6, 6))])])
    return _zoh(A, B, Cm, np.zeros((6, 6)), ts)


class Delayed:
    """``inner`` fed through a delay line of ``samples`` samples (zero before the first input)."""

    def __init__(self, inner, samples: int):
        self.inner = inner
        self._line = np.zeros((samples, 6))     # a ring: the oldest input at _head
        self._head = 0

    def run(self, u: np.ndarray) -> np.ndarray:
        ext = np.vstack([np.roll(self._line, -self._head, axis=0), u])
        self._line, self._head = ext[len(u):].copy(), 0
        return self.inner.run(ext[:len(u)])

    def step(self, u: np.ndarray) -> np.ndarray:
        if not len(self._line):
            return self.inner.step(u)
        oldest = self._line[self._head].copy()
        self._line[self._head] = u
        self._head = (self._head + 1) % len(self._line)
        return self.inner.step(oldest)


class Noisy:
    """``inner`` with white Gaussian noise of ``rms`` (m/s2 per sample) on every sensor."""

    def __init__(self, inner, rms: float, seed: int):
        self.inner, self.rms = inner, rms
        self._rng = np.random.default_rng(seed)
        self.true = []          # the noise-free outputs, for the true errors

    def run(self, u: np.ndarray) -> np.ndarray:
        y = self.inner.run(u)
        self.true.append(y)
        return y + self.rms * self._rng.standard_normal(y.shape)

    def step(self, u: np.ndarray) -> np.ndarray:
        y = self.inner.step(np.asarray(u, float))
        self.true.append(y[None, :])
        return y + self.rms * self._rng.standard_normal(6)


def variants(platform: model.Platform) -> dict[str, tuple[object, model.Platform]]:
    """The plants of issue "identify the rig": name -> (a factory of fresh plants, the
    controller's model of it). The payload case is a 10 kg disc on a model told 5 kg."""
    values = platform.values
    disc = {"payloadInertia": [0.0264, 0.0264, 0.050], "payloadComHeight": 0.040}
    payload10 = model.Platform({**values, **disc, "payloadMass": 10.0})
    told5 = model.Platform({**values, **disc, "payloadMass": 5.0})
    heavy = model.Platform({**values, "massScale": 1.6, "inertiaScale": 1.6})
    everything = model.Platform({**payload10.values, "massScale": 1.6, "inertiaScale": 1.6})
    return {
        "mass and inertia +60 %": (lambda: rig(heavy), platform),
        "35-sample delay": (lambda: Delayed(rig(platform), 35), platform),
        "150 Hz leg mode": (lambda: rig(platform, leg_mode_hz=150.0), platform),
        "10 kg payload, model told 5 kg": (lambda: rig(payload10), told5),
        "all at once": (lambda: Delayed(rig(everything, leg_mode_hz=150.0), 35), told5),
    }
