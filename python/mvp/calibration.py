"""Accelerometer calibration: what the sensors' tolerances leave in the reconstructed 6-DOF errors.

Conventions and units
---------------------
- DOF order Ax Ay Az (m/s2), Arx Ary Arz (rad/s2): x = [a; alpha], the acceleration of the {P}
  origin O and the angular acceleration, complex phasors (one per spectral line).
- Channel k sits at ``position_m[k]`` (m, in {P}) with the effective axis ``direction[k]``: its
  sensitive axis times its sensitivity relative to nominal (a unit vector for a perfect sensor,
  dimensionless). It reads ``y_k = d_k . u_k(x)`` with ``u_k(x) = a + alpha x r_k``, i.e. the
  sensor matrix row ``[d_k, r_k x d_k]`` (:func:`mvp.model.sensor_matrix` keeps the length).
- The controller believes a layout (its calibration: positions and directions) and reconstructs
  ``x_hat = T y`` with ``T = (S^T W S)^-1 S^T W`` (W diagonal weights over the channels in use). If
  the true axes differ by ``delta_d``, the reconstruction errs by ``delta_x = T delta_y``,
  ``delta_y_k = delta_d_k . u_k(x)``: linear in ``delta_d``.
- Axis uncertainty is a covariance of the true axes about the believed ones, (3n x 3n), channel
  k's block at rows and columns ``3k:3k+3`` (0-based k; channels are 1-based wherever they are
  *named*, as in :attr:`Calibration.excluded`).
- A sensor class (:class:`SensorClass`) gives half-widths of uniform distributions, as the
  virtual prototype draws them (``modelica/MVP/PrototypeEffects.mo``, ``sensorAxes``): along the
  axis the relative sensitivity error, across it (each of two components) the transverse
  sensitivity plus the mounting tilt, all scaled by ``|d_k|``. Its covariance is the uniform's:
  half-width^2 / 3.
- Amplitude errors are relative (percent of the DOF's amplitude), phase errors in degrees, and
  the phase is the paper's *relative* phase: that of DOF i at line j minus that of Ax at line 1.

What is here
------------
:func:`self_calibrate` refines the axes in situ from identification records (the rigid-body
constraint of a redundant layout sees every axis error except a gain common to all channels),
:func:`posterior_covariance` predicts its result without data, :func:`dof_uncertainty` turns an
axis covariance into 1-sigma amplitude and relative-phase uncertainties of the six DOF,
:func:`chain_response` / :func:`chain_uncertainty` do the same for the acquisition chain's delay
and anti-alias filter, and :func:`write_calibration` / :func:`read_calibration` keep a
calibration in a small TOML file.
"""
from __future__ import annotations

import json
import math
import os
import re
import tempfile
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import special      # chdtri: the chi-square quantile (scipy.stats costs a second to import)

__all__ = ["SensorClass", "Calibration", "CHI2_3DOF_999", "CALIBRATION_LEVEL", "calibration_patterns",
           "sensor_rows", "self_calibrate", "posterior_covariance", "dof_uncertainty", "chain_response",
           "chain_uncertainty", "write_calibration", "read_calibration"]

#: each calibration pattern's response as a fraction of its line's target norm (the targets' own level)
CALIBRATION_LEVEL = 1.0

#: the 0.999 quantile of chi-square with 3 degrees of freedom (about 16.27): a channel whose fitted
#: axis deviation, normalised by its class, is beyond it is implausible (no in-class channel can
#: reach it: the uniform draws bound the normalised deviation by 3 + 6 + 6 = 15)
CHI2_3DOF_999 = float(special.chdtri(3, 1 - 0.999))

METHODS = ("none", "self", "file")


# ---- the sensor class ---------------------------------------------------------------------------

@dataclass(frozen=True)
class SensorClass:
    """A sensor's tolerance class, half-widths of uniform distributions.

    Parameters
    ----------
    sensitivity_tolerance : float
        Relative sensitivity error along the axis (e.g. 0.01).
    transverse_tolerance : float
        Transverse sensitivity, relative, per across-axis component (e.g. 0.01).
    misalignment_deg : float
        Mounting tilt per across-axis component, deg (e.g. 0.5).
    """
    sensitivity_tolerance: float
    transverse_tolerance: float
    misalignment_deg: float

    def __post_init__(self):
        for name in ("sensitivity_tolerance", "transverse_tolerance", "misalignment_deg"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float, np.floating)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"SensorClass.{name}: a finite number >= 0, got {value!r}")

    @property
    def along_variance(self) -> float:
        """s_a^2: variance of the relative sensitivity error."""
        return self.sensitivity_tolerance ** 2 / 3

    @property
    def across_variance(self) -> float:
        """s_c^2: variance of each relative across-axis component (transverse + tilt)."""
        return (self.transverse_tolerance ** 2 + math.radians(self.misalignment_deg) ** 2) / 3

    def axis_covariance(self, direction: np.ndarray) -> np.ndarray:
        """Covariance (3 x 3) of the true effective axis about ``direction`` (3,).

        ``|d|^2 [s_a^2 dhat dhat^T + s_c^2 (I - dhat dhat^T)]``; zero for a zero direction (a dead
        channel has nothing to err).
        """
        d = np.asarray(direction, float).reshape(3)
        norm2 = float(d @ d)
        if norm2 == 0:
            return np.zeros((3, 3))
        along = np.outer(d, d) / norm2
        return norm2 * (self.along_variance * along + self.across_variance * (np.eye(3) - along))

    def prior_covariance(self, directions: np.ndarray) -> np.ndarray:
        """Block-diagonal covariance (3n x 3n) of n independent channels, channel k at [3k:3k+3]."""
        d = np.asarray(directions, float).reshape(-1, 3)
        out = np.zeros((3 * len(d), 3 * len(d)))
        for k, dk in enumerate(d):
            out[3 * k:3 * k + 3, 3 * k:3 * k + 3] = self.axis_covariance(dk)
        return out


# ---- the calibration ----------------------------------------------------------------------------

@dataclass
class Calibration:
    """What the controller believes of its accelerometers, and how sure it may be.

    Attributes
    ----------
    position_m : ndarray (n, 3)
        Channel positions in {P}, m.
    direction : ndarray (n, 3)
        Effective axes (sensitive axis times relative sensitivity): the controller's belief.
    covariance : ndarray (3n, 3n)
        Covariance of the true axes about ``direction``.
    sensor_class : SensorClass
        The class the prior came from.
    method : str
        ``"none"`` (the nominal axes, the class's prior), ``"self"`` (:func:`self_calibrate`) or
        ``"file"`` (given by a calibration file from elsewhere).
    excluded : tuple of int
        1-based channels found implausible (the controller should not use them).
    diagnostics : dict
        JSON-able details of how the calibration was obtained.
    """
    position_m: np.ndarray
    direction: np.ndarray
    covariance: np.ndarray
    sensor_class: SensorClass
    method: str = "none"
    excluded: tuple[int, ...] = ()
    diagnostics: dict = field(default_factory=dict)

    def __post_init__(self):
        self.position_m = np.array(self.position_m, float).reshape(-1, 3)
        self.direction = np.array(self.direction, float).reshape(-1, 3)
        n = len(self.position_m)
        self.covariance = np.array(self.covariance, float)
        if self.direction.shape != (n, 3) or self.covariance.shape != (3 * n, 3 * n):
            raise ValueError(f"Calibration: {n} positions need {n} directions and a {3 * n} x {3 * n} covariance, "
                             f"got {self.direction.shape} and {self.covariance.shape}")
        if self.method not in METHODS:
            raise ValueError(f"Calibration.method: one of {METHODS}, got {self.method!r}")
        self.excluded = tuple(sorted(int(k) for k in self.excluded))
        if any(not 1 <= k <= n for k in self.excluded) or len(set(self.excluded)) != len(self.excluded):
            raise ValueError(f"Calibration.excluded: distinct 1-based channels 1..{n}, got {self.excluded}")

    @property
    def n_channels(self) -> int:
        return len(self.position_m)

    @property
    def in_use(self) -> tuple[int, ...]:
        """1-based channels not excluded."""
        return tuple(k for k in range(1, self.n_channels + 1) if k not in self.excluded)

    @classmethod
    def nominal(cls, position: np.ndarray, direction: np.ndarray, sensor_class: SensorClass) -> "Calibration":
        """The nominal axes with the class's prior (method ``"none"``)."""
        d = np.asarray(direction, float).reshape(-1, 3)
        return cls(position, d, sensor_class.prior_covariance(d), sensor_class, "none")


# ---- the rigid-body model -----------------------------------------------------------------------

def sensor_rows(position: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Sensor matrix rows [d_k, r_k x d_k] (n x 6), lengths kept."""
    return np.hstack([direction, np.cross(position, direction)])



def calibration_patterns(target_phasors: np.ndarray, level: float = CALIBRATION_LEVEL) -> np.ndarray:
    """The excitation of the in-situ calibration as records (6 L x 6, complex): per line j, pattern
    p drives DOF p alone with ``level`` times the Euclidean norm of the line's target (what
    :func:`mvp.cosim.sensor_calibration.calibration_drive` asks of the plant)."""
    x = np.asarray(target_phasors, complex).reshape(-1, 6)
    return np.concatenate([level * np.linalg.norm(row) * np.eye(6) for row in x]).astype(complex)


def _field(position: np.ndarray, x: np.ndarray) -> np.ndarray:
    """u_k(x_p) = a_p + alpha_p x r_k for records x (P, 6) complex: (P, n, 3)."""
    x = np.asarray(x)
    return x[:, None, :3] + np.cross(x[:, None, 3:], position[None, :, :])


def _normal(S: np.ndarray, w: np.ndarray) -> np.ndarray:
    M = S.T @ (w[:, None] * S)
    if np.linalg.matrix_rank(M) < 6:
        raise np.linalg.LinAlgError(f"the {len(S)} channels do not determine the six DOF "
                                    f"(sensor matrix of rank {np.linalg.matrix_rank(S)})")
    return M


def _reconstruction(S: np.ndarray, w: np.ndarray) -> np.ndarray:
    """T = (S^T W S)^-1 S^T W (6 x n)."""
    return np.linalg.solve(_normal(S, w), (w[:, None] * S).T)


def _prior_root(prior: np.ndarray) -> np.ndarray:
    """L (3n x m) with L L^T = prior (block-diagonal 3 x 3 blocks), the zero-variance directions
    dropped: d = d0 + L z whitens the prior (z ~ N(0, I))."""
    n = len(prior) // 3
    columns = []
    top = max(float(np.max(np.abs(prior))), 1e-300) if prior.size else 1.0
    for k in range(n):
        values, vectors = np.linalg.eigh(prior[3 * k:3 * k + 3, 3 * k:3 * k + 3])
        for v, e in zip(values, vectors.T):
            if v > 1e-12 * top:
                col = np.zeros(3 * n)
                col[3 * k:3 * k + 3] = math.sqrt(v) * e
                columns.append(col)
    return np.array(columns).T if columns else np.zeros((3 * n, 0))


def _information(position: np.ndarray, direction: np.ndarray, w: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Data information (3n x 3n) on the axes with the records' x profiled out (Gauss-Newton).

    J^T J of the weighted residuals in (d, x) (real parametrisation), Schur-complemented on x:
    ``F = A_dd - sum_p Re(C_p M^-1 C_p^H)``, A_dd block-diagonal ``sum_p Re(u_pk u_pk^H) w_k``,
    C_p rows of channel k ``u_pk S_k^T w_k``, M = S^T W S.
    """
    S = sensor_rows(position, direction)
    u = _field(position, x)                                         # (P, n, 3)
    P, n = u.shape[:2]
    blocks = np.einsum("pki,pkj->kij", u, u.conj()).real * w[:, None, None]
    F = np.zeros((3 * n, 3 * n))
    for k in range(n):
        F[3 * k:3 * k + 3, 3 * k:3 * k + 3] = blocks[k]
    C = (u[:, :, :, None] * (w[:, None] * S)[None, :, None, :]).reshape(P, 3 * n, 6)
    Q = np.linalg.solve(_normal(S, w)[None], C.transpose(0, 2, 1))   # M^-1 C_p^T: (P, 6, 3n)
    F -= np.einsum("pai,pib->ab", C, Q.conj()).real
    return 0.5 * (F + F.T)


@dataclass
class _Fit:
    direction: np.ndarray       # (n, 3)
    x: np.ndarray               # (P, 6)
    z: np.ndarray               # whitened deviation (m,)
    covariance: np.ndarray      # (3n, 3n)
    whitened_information: np.ndarray   # eigenvalues of L^T F L
    residual: np.ndarray        # (P, n) complex
    iterations: int


def _posterior(L: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Posterior covariance L (I + L^T F L)^-1 L^T and the eigenvalues of L^T F L."""
    G = L.T @ F @ L
    G = 0.5 * (G + G.T)
    H = np.eye(len(G)) + G
    cov = L @ np.linalg.solve(H, L.T)
    return 0.5 * (cov + cov.T), np.linalg.eigvalsh(G) if len(G) else np.zeros(0)


def _fit(position, d0, L, Y, w, iterations) -> _Fit:
    """Gauss-Newton by variable projection: x_p by weighted least squares at the current axes, the
    whitened axis deviation z by the Schur-complemented normal equations, halving a step that does
    not lower the cost."""
    n = len(d0)

    def at(z):
        d = d0 + (L @ z).reshape(n, 3)
        x = Y @ _reconstruction(sensor_rows(position, d), w).T            # (P, 6)
        res = Y - x @ sensor_rows(position, d).T
        cost = 0.5 * (float(np.sum(np.abs(res) ** 2 * w)) + float(z @ z))
        return d, x, res, cost

    z = np.zeros(L.shape[1])
    d, x, res, cost = at(z)
    done = 0
    for _ in range(iterations if len(z) else 0):
        u = _field(position, x)
        grad_d = -np.einsum("pki,pk->ki", u.conj(), res).real * w[:, None]
        grad = L.T @ grad_d.reshape(-1) + z
        G = L.T @ _information(position, d, w, x) @ L
        step = -np.linalg.solve(np.eye(len(z)) + 0.5 * (G + G.T), grad)
        if np.max(np.abs(step)) < 1e-7:            # converged (prior sigmas)
            break
        scale = 1.0
        trial = at(z + step)
        while trial[3] > cost and scale > 1e-3:
            scale *= 0.5
            trial = at(z + scale * step)
        if trial[3] > cost:                          # no descent left: at the minimum to rounding
            break
        z = z + scale * step
        d, x, res, cost = trial
        done += 1
    cov, eig = _posterior(L, _information(position, d, w, x))
    return _Fit(d, x, z, cov, eig, res, done)


def _sigma(noise_sigma, n: int) -> np.ndarray:
    sigma = np.broadcast_to(np.asarray(noise_sigma, float), (n,)).copy()
    if not np.all(np.isfinite(sigma) & (sigma > 0)):
        raise ValueError(f"noise_sigma: {n} finite numbers > 0, got {noise_sigma!r}")
    return sigma


def _layout(position, direction) -> tuple[np.ndarray, np.ndarray]:
    r = np.asarray(position, float)
    d = np.asarray(direction, float)
    if r.ndim != 2 or r.shape[1] != 3 or d.shape != r.shape:
        raise ValueError(f"position and direction: (n, 3) arrays of the same shape, got {r.shape} and {d.shape}")
    if not (np.all(np.isfinite(r)) and np.all(np.isfinite(d))):
        raise ValueError("position and direction: finite numbers")
    return r, d


# ---- self-calibration ---------------------------------------------------------------------------

def self_calibrate(position: np.ndarray, direction: np.ndarray, cls: SensorClass, channel_phasors: np.ndarray,
                   noise_sigma, *, iterations: int = 5, exclude_threshold: float = CHI2_3DOF_999,
                   detection_level: float = 0.999, residual_threshold: float = 3.0) -> Calibration:
    """Refine the channels' effective axes from excitation records (in-situ calibration).

    Model ``Y_pk = d_k . u_k(x_p)`` with an unknown 6-DOF phasor x_p per record and unknown axes
    d_k; minimises ``sum |Y - model|^2 / sigma_k^2 + (d - d0)^T Sigma0^-1 (d - d0)`` (d0 the given
    directions, Sigma0 the class's prior) by Gauss-Newton with x profiled out (variable
    projection), from d0 and the least-squares x_p at d0.

    Parameters
    ----------
    position, direction : ndarray (n, 3)
        The layout (m, in {P}) and the nominal effective axes d0.
    cls : SensorClass
        The prior on the true axes about d0.
    channel_phasors : ndarray (P, n) complex
        P excitation records: row p holds the n channels' phasors (m/s2) of one identification
        pattern at one line (any common phase per row).
    noise_sigma : float or ndarray (n,)
        Standard deviation of each real and imaginary component of a channel's phasor (m/s2).
    iterations : int
        Gauss-Newton iterations (at most; stops once a step is below 1e-7 prior sigmas).
    exclude_threshold : float
        Largest plausible normalised axis deviation ``(d_k - d0_k)^T Sigma0_k^-1 (d_k - d0_k)``
        (default: the 0.999 quantile of chi-square with 3 dof; an in-class channel cannot exceed
        15, the bound of the uniform draws).
    detection_level : float
        Quantile of chi-square (with the statistic's dof) beyond which a channel's detection
        statistic is implausible: its fitted deviation normalised by the covariance that deviation
        has for an in-class channel, ``Sigma0_k - Sigma_post,k``, over the directions the data told
        at least 1 % of their prior variance (the generalised likelihood ratio of freeing that
        channel's prior). Where the records cannot tell one channel's error from a combination of
        the others' (the unobservable directions), the prior-normalised deviation shrinks a gross
        error towards its share; this statistic counts only what the data attribute. With in-class
        channels drawn uniformly, about 0.4 % of the calibrations of the 12-channel ring drop one
        channel falsely at 0.999.
    residual_threshold : float
        Largest plausible normalised rms residual of a channel (1 for pure noise).

    Returns
    -------
    Calibration
        Method ``"self"``: the fitted axes and their posterior covariance (the axis block of the
        inverse Gauss-Newton normal matrix, x profiled out), the prior's along any direction the
        records cannot see (at least the gain common to all channels: d -> c d, x -> x / c).
        Channels found implausible are refitted without, named in ``excluded`` (1-based) and
        keep d0 and their prior (their fit is in ``diagnostics``). The worst one is dropped at a
        time while at least six channels determining the six DOF remain.

    Notes
    -----
    ``diagnostics``: ``records``, ``iterations``, ``residual_chi2``, ``residual_dof`` (effective,
    the prior-regularised axis fit counted by its effective parameters), ``residual_chi2_per_dof``,
    ``unobservable`` (eigenvalues of the data information in prior-whitened coordinates below 1:
    directions the data do not know better than the prior), ``information_eigenvalues``,
    per channel ``channel_deviation``, ``channel_detection`` (and its ``channel_detection_dof``)
    and ``channel_residual_rms`` (at the fit that excluded it, for an excluded channel),
    ``exclusions`` (why), the thresholds.
    """
    r, d0 = _layout(position, direction)
    n = len(r)
    Y = np.asarray(channel_phasors, complex)
    if Y.ndim != 2 or Y.shape[1] != n or not np.all(np.isfinite(Y)):
        raise ValueError(f"channel_phasors: (P, {n}) finite complex phasors, got shape {Y.shape}")
    w = 1.0 / _sigma(noise_sigma, n) ** 2
    prior = cls.prior_covariance(d0)
    detect_level = float(detection_level)
    used = list(range(n))
    deviation, detection, detection_dof, residual_rms = np.zeros(n), np.zeros(n), np.zeros(n, int), np.zeros(n)
    exclusions: list[str] = []
    while True:
        idx = np.array(used)
        block = _blocks(idx)
        fit = _fit(r[idx], d0[idx], _prior_root(prior[np.ix_(block, block)]), Y[:, idx], w[idx], iterations)
        stats_ = _channel_statistics(r[idx], d0[idx], prior[np.ix_(block, block)], fit, w[idx])
        deviation[idx], detection[idx], detection_dof[idx], residual_rms[idx] = stats_[:4]
        dof_total = stats_[4]
        detect_threshold = np.where(detection_dof[idx] > 0,
                                    special.chdtri(np.maximum(detection_dof[idx], 1), 1 - detect_level), np.inf)
        badness = np.maximum.reduce([deviation[idx] / exclude_threshold, detection[idx] / detect_threshold,
                                     np.nan_to_num(residual_rms[idx], nan=0.0) / residual_threshold])
        worst = int(np.argmax(badness))
        if len(idx) <= 6 or badness[worst] <= 1:
            break
        k = int(idx[worst])
        rest = [j for j in used if j != k]
        if np.linalg.matrix_rank(sensor_rows(r[rest], d0[rest])) < 6:
            break
        exclusions.append(f"channel {k + 1}: normalised axis deviation {deviation[k]:.3g} (plausible up to "
                          f"{exclude_threshold:.3g}), detection statistic {detection[k]:.3g} with "
                          f"{detection_dof[k]} dof (plausible up to {detect_threshold[worst]:.3g}), normalised "
                          f"rms residual {residual_rms[k]:.3g} (plausible up to {residual_threshold:.3g})")
        used = rest
    direction_out = d0.copy()
    direction_out[idx] = fit.direction
    covariance = prior.copy()
    covariance[np.ix_(block, block)] = fit.covariance
    chi2_total = float(np.sum(np.abs(fit.residual) ** 2 * w[idx]))
    diagnostics = {
        "records": int(len(Y)),
        "iterations": int(fit.iterations),
        "channels_used": [int(k) + 1 for k in idx],
        "residual_chi2": chi2_total,
        "residual_dof": float(dof_total),
        "residual_chi2_per_dof": float(chi2_total / dof_total) if dof_total > 0 else float("nan"),
        "unobservable": int(np.sum(fit.whitened_information < 1)),
        "information_eigenvalues": [float(v) for v in fit.whitened_information],
        "channel_deviation": [float(v) for v in deviation],
        "channel_detection": [float(v) for v in detection],
        "channel_detection_dof": [int(v) for v in detection_dof],
        "channel_residual_rms": [float(v) for v in residual_rms],
        "exclusions": exclusions,
        "exclude_threshold": float(exclude_threshold),
        "detection_level": detect_level,
        "residual_threshold": float(residual_threshold),
    }
    excluded = tuple(sorted(k + 1 for k in range(n) if k not in used))
    return Calibration(r, direction_out, covariance, cls, "self", excluded, diagnostics)


def _blocks(idx) -> np.ndarray:
    """Rows/columns of channels ``idx`` (0-based) in a 3n x 3n matrix."""
    return np.concatenate([np.arange(3 * k, 3 * k + 3) for k in idx]) if len(idx) else np.zeros(0, int)


def _channel_statistics(position, d0, prior, fit: _Fit, w):
    """Per channel of a fit: the prior-normalised deviation, the detection statistic and its dof,
    the normalised rms residual; and the residual's effective degrees of freedom.

    The detection statistic normalises the fitted deviation by the covariance the fitted deviation
    has when the channel is in its class, ``Sigma0_k - Sigma_post,k`` (the prior less what the
    data left), over the directions the data told at least 1 % of their prior variance: chi-square
    with that many dof for Gaussian axes (the generalised likelihood ratio of freeing the channel's
    prior). It sees the part of a gross error the data can attribute, where the prior-normalised
    deviation also counts the shrinkage along the directions the data cannot see.
    """
    m = len(d0)
    dev = (fit.direction - d0).reshape(-1)
    deviation, detection, dof = np.zeros(m), np.zeros(m), np.zeros(m, int)
    for j in range(m):
        s = slice(3 * j, 3 * j + 3)
        values, vectors = np.linalg.eigh(prior[s, s])
        keep = values > 1e-12 * max(float(values.max()), 1e-300)
        if not np.any(keep):
            continue
        white = vectors[:, keep] / np.sqrt(values[keep])        # z = white^T dev: prior-whitened
        z = white.T @ dev[s]
        deviation[j] = float(z @ z)
        told, basis = np.linalg.eigh(white.T @ fit.covariance[s, s] @ white)   # posterior/prior, 0..1
        q = basis.T @ z
        seen = (1 - told) > 0.01
        detection[j] = float(np.sum(q[seen] ** 2 / (1 - told[seen])))
        dof[j] = int(np.sum(seen))
    P = len(fit.residual)
    S = sensor_rows(position, fit.direction)
    leverage = np.einsum("ki,ki->k", S @ np.linalg.inv(_normal(S, w)), S) * w
    effective = float(np.sum(fit.whitened_information / (1 + fit.whitened_information)))
    free = 2 * P * (m - 6)
    dof_total = max(free - effective, 0.0)
    chi2_k = np.sum(np.abs(fit.residual) ** 2, axis=0) * w
    dof_k = 2 * P * (1 - leverage) * (dof_total / free if free > 0 else 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        rms = np.where(dof_k > 1e-9, np.sqrt(chi2_k / np.maximum(dof_k, 1e-300)), np.nan)
    return deviation, detection, dof, rms, dof_total


def posterior_covariance(position: np.ndarray, direction: np.ndarray, cls: SensorClass, dof_patterns: np.ndarray,
                         noise_sigma) -> np.ndarray:
    """The axis covariance (3n x 3n) :func:`self_calibrate` would return, predicted without data.

    Parameters
    ----------
    position, direction : ndarray (n, 3)
        The layout and its nominal axes (where the information is evaluated).
    cls : SensorClass
        The prior.
    dof_patterns : ndarray (P, 6) complex
        The assumed excitation x_p of the P records (m/s2, rad/s2).
    noise_sigma : float or ndarray (n,)
        Standard deviation of each phasor component of a channel (m/s2).
    """
    r, d = _layout(position, direction)
    x = np.asarray(dof_patterns, complex).reshape(-1, 6)
    w = 1.0 / _sigma(noise_sigma, len(r)) ** 2
    L = _prior_root(cls.prior_covariance(d))
    return _posterior(L, _information(r, d, w, x))[0]


# ---- what the calibration leaves in the DOF -----------------------------------------------------

def _in_use(calibration: Calibration, in_use) -> np.ndarray:
    n = calibration.n_channels
    if in_use is None:
        return np.array([k - 1 for k in calibration.in_use], int)
    arr = np.asarray(in_use)
    if arr.dtype == bool:
        if arr.shape != (n,):
            raise ValueError(f"in_use: a boolean mask of {n} channels, got shape {arr.shape}")
        return np.flatnonzero(arr)
    idx = np.array(sorted(set(int(k) for k in np.ravel(arr))), int)
    if len(idx) and (idx.min() < 1 or idx.max() > n):
        raise ValueError(f"in_use: 1-based channels 1..{n}, got {tuple(np.ravel(arr))}")
    return idx - 1


def dof_uncertainty(calibration: Calibration, dof_phasors: np.ndarray, in_use=None,
                    weights=None) -> tuple[np.ndarray, np.ndarray]:
    """1-sigma amplitude and relative-phase uncertainty the calibration leaves in each line-DOF.

    Linearised: the reconstruction error ``delta_x_j = T U_j delta_d`` (U_j row k: ``u_k(x_j)``)
    gives the relative amplitude error ``Re(conj(x_ji) delta_x_ji) / |x_ji|^2`` and the phase error
    ``Im(conj(x_ji) delta_x_ji) / |x_ji|^2`` (rad), each ``g . delta_d``; the relative phase takes
    the difference of its gradient and that of Ax at line 1 (the same delta_d at every line), and
    the variance is ``g^T Sigma g`` with Sigma the calibration's covariance.

    Parameters
    ----------
    calibration : Calibration
        Positions and axes the controller believes (T is built from them) and the covariance.
    dof_phasors : ndarray (L, 6) complex
        The lines' 6-DOF phasors (e.g. targets ``A e^{j phi}``; any common phase per line).
    in_use : tuple of int (1-based) or boolean mask (n,), optional
        Channels of the reconstruction; default all but ``calibration.excluded``.
    weights : ndarray, optional
        Diagonal weights W, over all n channels or over the channels in use; default 1.

    Returns
    -------
    amplitude_sigma_pct, phase_sigma_deg : ndarray (L, 6)
        Percent of the DOF's amplitude, and degrees; NaN for a DOF with a zero phasor (every
        phase NaN if Ax at line 1 is zero: the reference is undefined); line 1's Ax phase is 0.
    """
    x = np.asarray(dof_phasors, complex)
    if x.ndim == 1:
        x = x[None]
    if x.ndim != 2 or x.shape[1] != 6:
        raise ValueError(f"dof_phasors: (L, 6) complex, got shape {x.shape}")
    n = calibration.n_channels
    idx = _in_use(calibration, in_use)
    if weights is None:
        w = np.ones(len(idx))
    else:
        w = np.asarray(weights, float).reshape(-1)
        if len(w) == n:
            w = w[idx]
        elif len(w) != len(idx):
            raise ValueError(f"weights: {n} or {len(idx)} numbers, got {len(w)}")
    r = calibration.position_m[idx]
    T = _reconstruction(sensor_rows(r, calibration.direction[idx]), w)          # (6, m)
    u = _field(r, x)                                                       # (L, m, 3)
    G = np.zeros((len(x), 6, n, 3), complex)
    G[:, :, idx, :] = T[None, :, :, None] * u[:, None, :, :]
    G = G.reshape(len(x), 6, 3 * n)                                        # d delta_x / d delta_d
    mag2 = np.abs(x) ** 2
    R = x.conj()[..., None] * G / np.where(mag2 > 0, mag2, 1.0)[..., None]
    amp_grad = R.real
    phase_grad = R.imag - R[0, 0].imag
    Sigma = calibration.covariance

    def sd(g):
        return np.sqrt(np.maximum(np.einsum("lia,ab,lib->li", g, Sigma, g), 0.0))

    amplitude = 100 * sd(amp_grad)
    phase = np.degrees(sd(phase_grad))
    phase[0, 0] = 0.0
    zero = mag2 == 0
    amplitude[zero] = np.nan
    phase[zero | bool(zero[0, 0])] = np.nan
    return amplitude, phase


# ---- the acquisition chain ----------------------------------------------------------------------

def chain_response(frequency_Hz, delay_samples: float, sample_period_s: float, anti_alias_hz: float,
                   anti_alias_order: int) -> np.ndarray:
    """The acquisition chain's response: delay times an order-n Butterworth low-pass.

    ``exp(-j w N T) / prod_k (s / wc - p_k)``, ``s = j w``, ``p_k = exp(j pi (2k + n - 1) / (2n))``
    (k = 1..n; -3 dB at ``anti_alias_hz``, unit gain at DC); ``anti_alias_order = 0`` or
    ``anti_alias_hz = 0``: no filter.

    Parameters
    ----------
    frequency_Hz : float or array
        Frequencies (Hz).
    delay_samples : float
        Converter delay N (samples, may be fractional).
    sample_period_s : float
        T (s).
    anti_alias_hz : float
        Cut-off fc (Hz).
    anti_alias_order : int
        n.

    Returns
    -------
    complex ndarray, the shape of ``frequency_Hz``.
    """
    f = np.asarray(frequency_Hz, float)
    w = 2 * np.pi * f
    H = np.exp(-1j * w * delay_samples * sample_period_s)
    order = int(anti_alias_order)
    if order < 0 or order != anti_alias_order:
        raise ValueError(f"anti_alias_order: an integer >= 0, got {anti_alias_order!r}")
    if order > 0 and anti_alias_hz > 0:
        k = np.arange(1, order + 1)
        poles = np.exp(1j * np.pi * (2 * k + order - 1) / (2 * order))
        s = 1j * f / anti_alias_hz
        H = H / np.prod(s[..., None] - poles, axis=-1)
    return H


def chain_uncertainty(frequency_Hz, delay_samples: float, sample_period_s: float, anti_alias_hz: float,
                      anti_alias_order: int, delay_tolerance_samples: float,
                      anti_alias_tolerance_pct: float) -> tuple[np.ndarray, np.ndarray]:
    """1-sigma error of compensating the chain with its nominal response (linearised).

    The true delay is uniform within ``delay_samples +- delay_tolerance_samples``, the true
    cut-off within ``anti_alias_hz (1 +- anti_alias_tolerance_pct / 100)``, independently; the
    derivatives of ``log H`` come from central differences.

    Returns
    -------
    amplitude_sigma_pct : ndarray (L,)
        Of every DOF at line j (the chain is common to the channels), percent.
    relative_phase_sigma_deg : ndarray (L,)
        Of the phase at line j minus that at line 1 (the reference), deg; 0 at line 1.
    """
    f = np.atleast_1d(np.asarray(frequency_Hz, float))

    def dlog(N_plus, fc_plus, N_minus, fc_minus, step):
        # log of a ratio near 1: no branch cut to cross, whatever the phase of H itself
        ratio = (chain_response(f, N_plus, sample_period_s, fc_plus, anti_alias_order)
                 / chain_response(f, N_minus, sample_period_s, fc_minus, anti_alias_order))
        return np.log(ratio) / (2 * step)

    h = 1e-4                  # samples
    d_delay = dlog(delay_samples + h, anti_alias_hz, delay_samples - h, anti_alias_hz, h)
    if anti_alias_hz > 0 and anti_alias_order > 0:
        e = 1e-6              # relative step of fc
        d_fc = dlog(delay_samples, anti_alias_hz * (1 + e), delay_samples, anti_alias_hz * (1 - e), e)
    else:
        d_fc = np.zeros_like(d_delay)
    var_delay = delay_tolerance_samples ** 2 / 3
    var_fc = (anti_alias_tolerance_pct / 100) ** 2 / 3
    amplitude = 100 * np.sqrt(d_delay.real ** 2 * var_delay + d_fc.real ** 2 * var_fc)
    rel_delay = d_delay.imag - d_delay.imag[0]
    rel_fc = d_fc.imag - d_fc.imag[0]
    phase = np.degrees(np.sqrt(rel_delay ** 2 * var_delay + rel_fc ** 2 * var_fc))
    return amplitude, phase


# ---- the calibration file -----------------------------------------------------------------------

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _toml_key(key: str) -> str:
    return key if _BARE_KEY.match(key) else json.dumps(key)


def _toml_value(value: Any) -> str:
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(value, str):
        return json.dumps(value)            # a TOML basic string (JSON's escapes are TOML's)
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        if any(v is None for v in value):
            raise ValueError("diagnostics: TOML has no null (an array holds None)")
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_toml_key(str(k))} = {_toml_value(v)}" for k, v in value.items()
                               if v is not None) + "}"
    raise ValueError(f"diagnostics: cannot write {type(value).__name__} {value!r} to TOML")


def _matrix(rows: np.ndarray) -> str:
    return "[\n" + "".join(f"  {_toml_value([float(v) for v in row])},\n" for row in rows) + "]"


def write_calibration(cal: Calibration, path) -> None:
    """Write ``cal`` to ``path`` as TOML, atomically (a temporary file in the same folder, then
    ``os.replace``). ``None`` values of the diagnostics' tables are left out (TOML has no null)."""
    path = Path(path)
    c = cal.sensor_class
    text = [
        "# 6-MVP accelerometer calibration (written by mvp.calibration.write_calibration)",
        "# position_m: channel positions in the platform frame {P}, m; direction: effective sensitive axes",
        "# (axis times sensitivity relative to nominal, the controller's belief); covariance: of the true",
        "# axes about direction, 3n x 3n, channel k's block at rows/columns 3(k-1)+1..3k; excluded: 1-based",
        "# channels found implausible. sensor_class: half-widths of uniform distributions.",
        f"method = {_toml_value(cal.method)}",
        f"channels = {cal.n_channels}",
        f"excluded = {_toml_value(list(cal.excluded))}",
        f"position_m = {_matrix(cal.position_m)}",
        f"direction = {_matrix(cal.direction)}",
        f"covariance = {_matrix(cal.covariance)}",
        "",
        "[sensor_class]",
        f"sensitivity_tolerance = {_toml_value(c.sensitivity_tolerance)}",
        f"transverse_tolerance = {_toml_value(c.transverse_tolerance)}",
        f"misalignment_deg = {_toml_value(c.misalignment_deg)}",
        "",
        "[diagnostics]",
    ]
    text += [f"{_toml_key(str(k))} = {_toml_value(v)}" for k, v in cal.diagnostics.items() if v is not None]
    body = "\n".join(text) + "\n"
    tomllib.loads(body)                      # what is written must read back
    folder = path.parent if str(path.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(body)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def _shown(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _finite_matrix(name: str, value: Any, rows: int | None, columns: int | None, fail) -> np.ndarray:
    what = (f"{rows if rows is not None else 'n'} rows of {columns if columns is not None else 'n'} finite numbers")
    if not isinstance(value, list) or not all(isinstance(row, list) for row in value):
        fail(name, what, value)
    if rows is not None and len(value) != rows:
        fail(name, what, f"{len(value)} rows")
    for i, row in enumerate(value):
        if (columns is not None and len(row) != columns) or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in row):
            fail(name, what, f"row {i + 1} = {_shown(row)}")
    return np.array(value, float).reshape(len(value), -1 if value else 0)


def read_calibration(path) -> Calibration:
    """Read a calibration file (:func:`write_calibration`'s format).

    Raises
    ------
    ValueError
        Naming the file, the field and what was expected, for a file that is not TOML or whose
        fields are missing or malformed.
    """
    path = Path(path)

    def fail(name, expected, got):
        raise ValueError(f"{path}: {name}: {expected}, got {_shown(got) if not isinstance(got, str) else got}")

    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not a valid TOML file ({exc})") from None
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not a UTF-8 text file ({exc})") from None
    for name in ("method", "position_m", "direction", "covariance", "sensor_class"):
        if name not in data:
            fail(name, "present", "nothing (missing)")
    method = data["method"]
    if method not in METHODS:
        fail("method", " or ".join(f'"{m}"' for m in METHODS), method)
    position = _finite_matrix("position_m", data["position_m"], None, 3, fail)
    n = len(position)
    if n == 0:
        fail("position_m", "at least one row of 3 finite numbers", "no rows")
    if "channels" in data and data["channels"] != n:
        fail("channels", f"the number of rows of position_m ({n})", data["channels"])
    direction = _finite_matrix("direction", data["direction"], n, 3, fail)
    covariance = _finite_matrix("covariance", data["covariance"], 3 * n, 3 * n, fail)
    if not np.allclose(covariance, covariance.T, rtol=1e-9, atol=1e-15 * max(1.0, float(np.max(np.abs(covariance))))):
        fail("covariance", f"a symmetric {3 * n} x {3 * n} matrix", "an asymmetric one")
    smallest = float(np.min(np.linalg.eigvalsh(0.5 * (covariance + covariance.T))))
    if smallest < -1e-9 * max(float(np.max(np.abs(covariance))), 1e-300):
        fail("covariance", "a positive semi-definite matrix", f"an eigenvalue {smallest:.3g}")
    table = data["sensor_class"]
    if not isinstance(table, dict):
        fail("sensor_class", "a table", table)
    values = {}
    for name in ("sensitivity_tolerance", "transverse_tolerance", "misalignment_deg"):
        v = table.get(name)
        if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0):
            fail(f"sensor_class.{name}", "a finite number >= 0", "nothing (missing)" if v is None else v)
        values[name] = float(v)
    excluded = data.get("excluded", [])
    if not (isinstance(excluded, list) and all(isinstance(k, int) and not isinstance(k, bool) and 1 <= k <= n
                                               for k in excluded) and len(set(excluded)) == len(excluded)):
        fail("excluded", f"a list of distinct 1-based channels 1..{n}", excluded)
    diagnostics = data.get("diagnostics", {})
    if not isinstance(diagnostics, dict):
        fail("diagnostics", "a table", diagnostics)
    return Calibration(position, direction, covariance, SensorClass(**values), method, tuple(excluded), diagnostics)
