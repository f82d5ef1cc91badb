"""Test oracle: the controller's law in float64, the reference for ``modelica/MVP/Controller.mo``.

This module evaluates, in double precision, exactly what the Controller FMU
computes in single precision (Rumoca's GALEC C), tick for tick:

- the phase clock: line i completes ``m_i`` whole periods in a window of ``N``
  samples, so its phase at tick k is ``2 pi (m_i k mod N)/N``;
- the drive: leg forces ``sum_i Im(D_i e^{j phase_i})`` (sine convention
  ``A sin(wt + phi) <-> A e^{j phi}``), the drive level ``D`` ramping with a
  raised cosine from the previous level ``F_(j-1)`` to ``F_j``;
- the measurement: phasors ``(2/N) sum y (sin + j cos)`` of every accelerometer channel over
  one window of whole periods, fitted to the 6-DOF phasors by weighted least squares
  (:func:`least_squares_map`) and rotated to the paper's relative phase (Ax at line 1 is the
  reference); with more than six channels every window with the drive on checks each channel
  against the others (:func:`sensor_check`) and blames, and by default excludes, one that
  disagrees; a saturated or non-finite sample excludes its channel at once;
- eq. (12): ``F_(j+1) = F_j - K H (A_j - A)``, ``F_0 = H A``, and the stop rules;
- with ``io_delay_s`` (the FMU's ``ioDelay``), H of every line is first rotated by the
  loop's known transport delay, ``H_i e^{+j w_i ioDelay}`` (:attr:`LawSettings.model`);
- with ``model_update = 1`` (the FMU's ``modelUpdate``, its default), before each
  update the model of every line is corrected by a secant (Broyden) step from
  the last two drive levels and their measurements (see :func:`secant_update`);
- with ``noise_windows`` (``noiseWindows``), the noise check: that many windows with the
  drive off first, whose mean |phasor|^2 per line and DOF is the floor behind the 95 %
  intervals (:func:`confidence_95`), the identification's SNR, the step control's allowance
  and the noise-aware finishing (:func:`noise_limited`: averaging gains, longer windows);
- with ``identification = 1``, six pattern levels per line before F_0
  (:func:`identification_patterns`), from whose responses H = F A^-1
  (:func:`identified_model`), checked by SNR and condition number;
- the guards (:func:`_evaluate`): warning and abort limits on the amplitude errors
  (:func:`guard_errors_pct`), a step back to the best level with half the step when the
  error norm grows, an abort when it grows again or stalls.

Tick timeline (identical to the FMU): tick 0 (at fmi2ExitInitializationMode)
configures and outputs zero force; the noise check's windows (if any) take ticks
1..W N and are evaluated back to back; the identification's six pattern levels (if
any) are ramped, settled and measured like drive levels; the initial ramp takes ticks 1..R0, then
settling S ticks, acquiring N ticks; the window is evaluated at the next tick
(still driving F_j), after which the next ramp (R ticks) starts. In the
converged / finished states windows follow back to back.

Because the drive inside a phase does not depend on what is measured in it,
the law is simulated phase by phase against a linear plant given as a
discrete state space (:class:`LinearPlant`), vectorised with numpy, so a 60 s
run at 10 kHz takes well under a second.

Units: forces N, accelerations m/s^2 (rad/s^2), phases deg in reports,
frequencies Hz, times s. Arrays of lines are shaped (n_lines, 6).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm
from scipy.signal import lfilter

from mvp.contract import IDENTIFICATION_NOISE_WINDOWS, STATES

# State codes of the controller (output ``state`` of the FMU), from the one table (mvp.contract,
# read from Controller.mo); the law here uses the states up to the stops (disabled, 8, is the FMU's).
_CODE = {s.name: s.code for s in STATES.values()}
CONFIGURED, RAMPING, SETTLING, ACQUIRING = (_CODE[n] for n in ("configured", "ramping", "settling", "acquiring"))
CONVERGED, FINISHED = _CODE["converged"], _CODE["finishedIterations"]
STOPPED_FORCE_LIMIT, STOPPED_OTHER, DISABLED = _CODE["stoppedForceLimit"], _CODE["stoppedOther"], _CODE["disabled"]
NOISE_CHECK, STOPPED_IDENTIFICATION, ABORTED = (_CODE[n] for n in ("noiseCheck", "stoppedIdentification", "aborted"))
STOPS = (STOPPED_FORCE_LIMIT, STOPPED_OTHER, STOPPED_IDENTIFICATION, ABORTED)

#: identification problems (output ``identProblem``) and abort reasons (output ``abortReason``)
IDENT_LOW_SNR, IDENT_ILL_CONDITIONED = 1, 2
ABORT_LIMIT, ABORT_GREW, ABORT_STALLED = 1, 2, 3


# ---- settings ------------------------------------------------------------------------

@dataclass(frozen=True)
class LawSettings:
    """The controller's parameters (the FMU's names in comments); arrays per active line."""
    sample_period_s: float            # samplePeriod
    line_freq_hz: np.ndarray          # lineFreq[1..nLines], (nL,)
    target_amp: np.ndarray            # targetAmp, (nL, 6)
    target_phase_deg: np.ndarray      # targetPhase, (nL, 6)
    force_per_accel: np.ndarray       # H(w_i) of eq. (11), (nL, 6, 6) complex, N per m/s^2
    sensor_to_dof: np.ndarray | None = None   # the map of the channels in use at the start, (6, n)
    #                                   (default: the least squares of sensor_matrix)
    sensor_matrix: np.ndarray | None = None   # S (n x 6) of sensorPosition, sensorDirection, channels
    #                                   1..n = nSensors (default: the inverse of a 6 x 6 sensor_to_dof)
    gain: float = 1.0                 # gain
    line_gain: np.ndarray | None = None   # lineGain, (nL,)
    settle_time_s: float = 1.0        # settleTime
    window_time_s: float = 0.2        # windowTime
    ramp_time_s: float = 0.5          # rampTime
    initial_ramp_time_s: float = 1.0  # initialRampTime
    max_iterations: int = 8           # maxIterations
    amp_tol_pct: float = 0.1          # ampTolPct
    phase_tol_deg: float = 0.02       # phaseTolDeg
    force_limit_n: float = 50.0       # forceLimit
    model_update: int = 1             # modelUpdate: 0 the paper's law (fixed H), 1 secant update of H
    secant_min_step: float = 0.01     # secantMinStep: update line i only if |dA_i| >= this * |A_target,i|
    io_delay_s: float = 0.0           # ioDelay: the loop's known transport delay (see :attr:`model`)
    noise_windows: int = 0            # noiseWindows: drive-off windows measuring the floor first
    identification: int = 0           # identification: 1 measures H at the lines before F_0
    ident_level: float = 0.5          # identLevel: each pattern's predicted response / target norm
    ident_min_snr: float = 10.0       # identMinSnr
    ident_max_cond: float = 1000.0    # identMaxCond
    warn_err_pct: float = 50.0        # warnErrPct: |amplitude error| of a line-DOF that warns
    abort_err_pct: float = 100.0      # abortErrPct: ... that aborts
    growth_tol_pct: float = 0.5       # growthTolPct: growth of the error norm the step control allows
    stall_iterations: int = 3         # stallIterations: updates without improvement (above warnErrPct)
    window_max_factor: int = 16       # windowMaxFactor: the longest window, in windowTime, once noise-limited
    sensor_enabled: np.ndarray | None = None  # sensorEnabled[1..n] (default: all 1)
    sensor_weight: np.ndarray | None = None   # sensorWeight[1..n] (default: all 1)
    sensor_range: float = 1000.0      # sensorRange: |sample| beyond it (or not finite) excludes the channel
    residual_limit: float = 4.0       # residualLimit: score beyond its square (with a noise check) ...
    sensor_tol_pct: float = 0.5       # sensorTolPct: ... and apparent error beyond it: inconsistent
    sensor_action: int = 1            # sensorAction: 0 warn, 1 warn and exclude
    upper_radius_m: float = 0.120     # upperRadius: the guards convert rotations and translations there

    def __post_init__(self):
        if self.sensor_matrix is None and self.sensor_to_dof is None:
            raise ValueError("LawSettings needs sensor_matrix (n x 6) or sensor_to_dof")
        if self.sensor_matrix is None:
            object.__setattr__(self, "sensor_matrix", np.linalg.inv(np.asarray(self.sensor_to_dof, float)))
        n = len(self.sensor_matrix)
        for name in ("sensor_enabled", "sensor_weight"):
            if getattr(self, name) is None:
                object.__setattr__(self, name, np.ones(n))
        if self.sensor_to_dof is None:
            object.__setattr__(self, "sensor_to_dof", least_squares_map(self.sensor_matrix, self.initial_weights))

    @property
    def initial_in_use(self) -> np.ndarray:
        """The channels in use at the start (the FMU's initialUse), (n,) bool."""
        return np.asarray(self.sensor_enabled) > 0.5

    @property
    def initial_weights(self) -> np.ndarray:
        return np.where(self.initial_in_use, self.sensor_weight, 0.0)

    @property
    def check_windows(self) -> int:
        """Noise-check windows in use (the FMU's ``checkWindows``): ``noise_windows``, at least
        :data:`IDENTIFICATION_NOISE_WINDOWS` with the identification."""
        return max(self.noise_windows, IDENTIFICATION_NOISE_WINDOWS) if self.identification else self.noise_windows

    @property
    def n_lines(self) -> int:
        return len(self.line_freq_hz)

    def samples(self, time_s: float) -> int:
        """Whole samples in ``time_s`` (at least 1), as the FMU rounds them."""
        return max(1, int(np.floor(time_s / self.sample_period_s + 0.5)))

    @property
    def window_samples(self) -> int:
        return self.samples(self.window_time_s)

    @property
    def cycles(self) -> np.ndarray:
        """Whole periods of each line in one window, (nL,) int."""
        return np.floor(self.line_freq_hz * self.window_time_s + 0.5).astype(np.int64)

    @property
    def gains(self) -> np.ndarray:
        lg = np.ones(self.n_lines) if self.line_gain is None else np.asarray(self.line_gain, float)
        return self.gain * lg

    @property
    def model(self) -> np.ndarray:
        """The model the law starts from (the FMU's H at its configuration tick): every line's
        H(w_i) rotated by the loop's transport delay, ``H_i e^{+j w_i ioDelay}`` (a plant behind
        a delay tau responds ``G e^{-j w tau}``), (nL, 6, 6) complex."""
        rotation = np.exp(2j * np.pi * self.line_freq_hz * self.io_delay_s)
        return self.force_per_accel * rotation[:, None, None]

    @property
    def target_phasors(self) -> np.ndarray:
        """A e^{j phi}, (nL, 6) complex."""
        return self.target_amp * np.exp(1j * np.radians(self.target_phase_deg))


# ---- the law's pieces (each mirrors a function of MVP.ControlFunctions) --------------------

def raised_cosine(n: np.ndarray, n_total: int) -> np.ndarray:
    """Ramp factor after n of n_total samples: (1 - cos(pi n/n_total))/2 (1 from n_total on)."""
    n = np.asarray(n, dtype=float)
    return np.where(n >= n_total, 1.0, 0.5 - 0.5 * np.cos(np.pi * n / n_total))


def line_phases(ticks: np.ndarray, cycles: np.ndarray, window_samples: int) -> np.ndarray:
    """Phase (rad) of every line at every tick, (n_ticks, nL), from exact integer indices."""
    index = (np.outer(ticks, cycles)) % window_samples
    return 2 * np.pi * index / window_samples


def phasors(signals: np.ndarray, phases: np.ndarray) -> np.ndarray:
    """Phasors against the phase clock (nL, c) of one window: signals (N, c), phases (N, nL)."""
    return (np.sin(phases).T @ signals + 1j * (np.cos(phases).T @ signals)) * (2.0 / len(signals))


def relative_phase(clock: np.ndarray, target_phase_deg: np.ndarray) -> np.ndarray:
    """The paper's relative phase: every phasor rotated so that Ax at line 1 has its target phase."""
    reference = np.angle(clock[0, 0]) - np.radians(target_phase_deg[0, 0])
    return clock * np.exp(-1j * reference)


def measure(dof_accel: np.ndarray, phases: np.ndarray, target_phase_deg: np.ndarray, clock_frame: bool = False):
    """Relative-phase phasors (nL, 6) of one window: dof_accel (N, 6), phases (N, nL).

    With ``clock_frame``, returns (relative-phase phasors, phasors against the phase clock)."""
    raw = phasors(dof_accel, phases)
    relative = relative_phase(raw, target_phase_deg)
    return (relative, raw) if clock_frame else relative


# ---- accelerometers: least squares and the consistency check (MVP.ControlFunctions) --------

#: the condition number of S'WS beyond which the channels do not determine the six DOF
NORMAL_CONDITION_LIMIT = 1e7
#: a channel's redundancy 1 - h_kk below which it is not checked
MIN_REDUNDANCY = 0.05


def least_squares_map(S: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """R = (S'WS)^-1 S'W, (6, n): the 6-DOF acceleration of the weighted channels (weight 0: unused)."""
    SW = S.T * weights
    return np.linalg.solve(SW @ S, SW)


def determined(S: np.ndarray, weights: np.ndarray) -> bool:
    """Whether the weighted channels determine the six DOF (1-norm condition of S'WS)."""
    N = (S.T * weights) @ S
    with np.errstate(all="ignore"):
        return bool(np.linalg.cond(N, 1) < NORMAL_CONDITION_LIMIT)


@dataclass
class SensorCheck:
    """One window's check of every channel against the others (the FMU's sensor* outputs)."""
    residual_power: np.ndarray     # (n,) sum over lines of |r_k|^2
    redundancy: np.ndarray         # (n,) 1 - h_kk of the channels checked, 0 for the others
    apparent_pct: np.ndarray       # (n,) 100 |r_k|/((1 - h_kk)|y_k|)  (sensorErrPct)
    score: np.ndarray              # (n,) |r_k|^2 over the noise's  (sensorScore)
    blamed: int                    # 1-based channel, 0: none  (suspectChannel)

    def inconsistent(self, s: "LawSettings") -> np.ndarray:
        """(n,) bool: the checked channels beyond both thresholds (a score of 0: no floor known)."""
        return ((self.redundancy > 0) & (self.apparent_pct > s.sensor_tol_pct)
                & ((self.score <= 0) | (self.score > s.residual_limit ** 2)))

    def consistent(self, s: "LawSettings") -> bool:
        """No checked channel inconsistent (the FMU's ControlFunctions.consistent)."""
        return not self.inconsistent(s).any()


def sensor_check(chan: np.ndarray, S: np.ndarray, R: np.ndarray, in_use: np.ndarray,
                 residual_noise: np.ndarray | None, s: "LawSettings") -> SensorCheck:
    """Residuals of the channels' phasors ``chan`` (nL, n) against their fit ``R`` (6, n);
    ``residual_noise``: E|r_k|^2 summed over lines for this window's length (None: no noise check).

    The channel with the largest normalised residual ``w_k |r_k|^2/(1 - h_kk)`` is blamed when its
    apparent error exceeds ``sensor_tol_pct`` and (where a noise floor is known) its score exceeds
    ``residual_limit``^2."""
    residual = chan - (chan @ R.T) @ S.T
    q = 1.0 - np.einsum("kd,dk->k", S, R)
    q = np.where(in_use & (q > MIN_REDUNDANCY), q, 0.0)
    power = np.sum(np.abs(residual) ** 2, axis=0)
    signal = np.sum(np.abs(chan) ** 2, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        apparent = np.where((q > 0) & (signal > 0), 100.0 * np.sqrt(power / signal) / np.where(q > 0, q, 1), 0.0)
        noise = residual_noise if residual_noise is not None else np.zeros_like(power)
        score = np.where((q > 0) & (noise > 0), power / np.where(noise > 0, noise, 1), 0.0)
        metric = np.asarray(s.sensor_weight) * power / np.where(q > 0, q, 1)
    # the largest normalised residual is blamed first, then the thresholds judge it alone (a
    # neighbour with a small signal may show the larger apparent error); a score of 0: no floor
    # known for the channel, the apparent error alone decides
    check = SensorCheck(power, q, apparent, score, 0)
    worst = int(np.argmax(np.where(q > 0, metric, -1.0)))
    check.blamed = worst + 1 if check.inconsistent(s)[worst] else 0
    return check


def amplitude_errors_pct(meas_amp: np.ndarray, target_amp: np.ndarray) -> np.ndarray:
    """100 (measured - target)/target; for a zero target, relative to the largest target of its line."""
    line_max = target_amp.max(axis=1, keepdims=True)
    safe = np.where(target_amp > 0, target_amp, 1.0)
    return np.where(target_amp > 0, 100.0 * (meas_amp - target_amp) / safe, 100.0 * meas_amp / line_max)


def phase_errors_deg(meas_phase_deg: np.ndarray, target_phase_deg: np.ndarray, target_amp: np.ndarray) -> np.ndarray:
    """measured - target, wrapped to [-180, 180) deg; 0 where the target amplitude is 0."""
    d = meas_phase_deg - target_phase_deg
    return np.where(target_amp > 0, d - 360.0 * np.floor((d + 180.0) / 360.0), 0.0)


def peak_force_bound(level: np.ndarray) -> float:
    """max over legs of sum over lines |F_il| (N): a bound on the peak leg force."""
    return float(np.abs(level).sum(axis=0).max())


def update(level: np.ndarray, measured: np.ndarray, s: LawSettings, H: np.ndarray | None = None) -> np.ndarray:
    """eq. (12): F_(j+1) = F_j - K_j H (A_j - A), per line, (nL, 6) complex (H: the model to use,
    default the fixed one of the settings, :attr:`LawSettings.model`)."""
    error = measured - s.target_phasors
    H = s.model if H is None else H
    return level - s.gains[:, None] * np.einsum("ild,id->il", H, error)


def secant_update(H: np.ndarray, d_force: np.ndarray, d_accel: np.ndarray, s: LawSettings,
                  noise_power: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Broyden's update of the model of every line from one step of the iteration.

    ``d_force = F_j - F_(j-1)`` and ``d_accel = A_j - A_(j-1)`` (nL, 6) complex, both
    as measured against the controller's phase clock (the relative-phase rotation
    is a scalar phase common to all lines, which H commutes with, so the model
    learnt here is the one the law applies to e_j). Per line i,
    ``H_i + (dF_i - H_i dA_i) dA_i^H / (dA_i^H dA_i)``, applied only where
    ``|dA_i| >= secantMinStep |A_target,i|`` (and ``|dA_i|, |A_target,i| > 0``): below that the step is
    measurement-noise sized and the line's model is left as it is; likewise where
    ``|dA_i|^2 < 50 sum_d E|n_id|^2`` with the floor of one windowTime window (``noise_power``, from
    the noise check): the step's own noise (E|dn|^2 <= 2 E|n|^2) would be more than a fifth of it.
    Returns (the new H (nL, 6, 6), applied (nL,) bool)."""
    norm2 = np.sum(np.abs(d_accel) ** 2, axis=1)
    threshold2 = (s.secant_min_step ** 2) * np.sum(np.abs(s.target_phasors) ** 2, axis=1)
    target2 = np.sum(np.abs(s.target_phasors) ** 2, axis=1)
    applied = (norm2 >= threshold2) & (norm2 > 0) & (target2 > 0)
    if noise_power is not None:
        applied &= norm2 >= 50.0 * noise_power.sum(axis=1)
    residual = d_force - np.einsum("ild,id->il", H, d_accel)
    safe = np.where(applied, norm2, 1.0)
    correction = residual[:, :, None] * np.conj(d_accel)[:, None, :] / safe[:, None, None]
    return H + np.where(applied[:, None, None], correction, 0.0), applied


# ---- identification, noise and guards (each mirrors a function of MVP.ControlFunctions) ---------

def identification_patterns(s: LawSettings) -> np.ndarray:
    """The six leg-force patterns of every line, (nL, 6 legs, 6 patterns) complex.

    Pattern p is the force the controller's model asks for a response of
    ``identLevel |A_target,i|`` (Euclidean norm over the six DOF) in DOF p alone:
    ``F_ip = identLevel |A_target,i| H_model,i e_p``. The patterns are independent
    whatever the model, and for a model near the rig the measured responses are near a
    multiple of the identity, so their inversion amplifies the noise least."""
    level = s.ident_level * np.linalg.norm(s.target_phasors, axis=1)
    return s.model * level[:, None, None]


def identified_model(patterns: np.ndarray, responses: np.ndarray) -> np.ndarray:
    """H_i = F_i A_i^-1 per line, from the pattern forces F_i and their measured responses A_i
    (both (nL, 6, 6) complex, one column per pattern, responses against the phase clock)."""
    return np.array([F @ np.linalg.inv(A) for F, A in zip(patterns, responses)])


def condition_frobenius(A: np.ndarray) -> np.ndarray:
    """||A||_F ||A^-1||_F per line (>= the 2-norm condition number, at most 6 times it)."""
    return np.array([np.linalg.norm(a) * np.linalg.norm(np.linalg.inv(a)) for a in A])


def identification_snr(responses: np.ndarray, noise_power: np.ndarray) -> np.ndarray:
    """Per line: RMS response norm of one pattern over the RMS noise norm of one window."""
    signal = np.sum(np.abs(responses) ** 2, axis=(1, 2)) / 6.0
    return np.sqrt(signal / np.maximum(noise_power.sum(axis=1), 1e-30))


def t_quantile_975(dof: float) -> float:
    """Student's t 97.5 % quantile for ``dof`` degrees of freedom (Cornish-Fisher series to
    1/dof^3: 2.3056 for 8 dof against 2.3060, 2.1199 for 16); 1.96 for an infinite
    ``dof``."""
    z = 1.959964
    return (z + (z ** 3 + z) / (4 * dof) + (5 * z ** 5 + 16 * z ** 3 + 3 * z) / (96 * dof ** 2)
            + (3 * z ** 7 + 19 * z ** 5 + 17 * z ** 3 - 15 * z) / (384 * dof ** 3))


def confidence_95(measured: np.ndarray, noise_power: np.ndarray, s: LawSettings) -> tuple[np.ndarray, np.ndarray]:
    """95 % half-widths of the amplitude errors (%) and phase errors (deg) of one window, (nL, 6).

    The noise of one window's phasor has E|n|^2 = ``noise_power`` (measured with the drive
    off over noiseWindows windows: 2 noiseWindows degrees of freedom, hence Student's t);
    each real component carries half of it. The relative phase also carries the noise of
    the reference (Ax at line 1)."""
    factor = t_quantile_975(2.0 * max(s.check_windows, 1))
    sigma = np.sqrt(noise_power / 2.0)
    line_max = s.target_amp.max(axis=1, keepdims=True)
    scale = np.where(s.target_amp > 0, s.target_amp, line_max)
    amp_ci = 100.0 * factor * sigma / scale
    ref_var = (sigma[0, 0] / max(abs(measured[0, 0]), 1e-30)) ** 2
    var = (sigma / np.maximum(np.abs(measured), 1e-30)) ** 2 + ref_var
    var[0, 0] = 0.0                  # the reference's relative phase is its target by definition
    phase_ci = np.degrees(factor * np.sqrt(var))
    if s.check_windows == 0:
        return np.full_like(amp_ci, np.nan), np.full_like(phase_ci, np.nan)
    return amp_ci, np.where(s.target_amp > 0, phase_ci, 0.0)


def guard_errors_pct(meas_amp: np.ndarray, target_amp: np.ndarray, upper_radius_m: float) -> np.ndarray:
    """The guards' amplitude errors: 100 (measured - target)/max(target, a tenth of the line's
    largest target of the same kind), so that a DOF with a tiny target is not aborted for a tiny
    absolute error. Translations and rotations are compared within their kind; a line whose
    targets of one kind are all zero judges that kind against the other's largest, converted at
    the upper joint circle (alpha R_p)."""
    largest_translation = target_amp[:, :3].max(axis=1, keepdims=True)
    largest_rotation = target_amp[:, 3:].max(axis=1, keepdims=True)
    translation_ref = np.where(largest_translation > 0, largest_translation, largest_rotation * upper_radius_m)
    rotation_ref = np.where(largest_rotation > 0, largest_rotation, largest_translation / upper_radius_m)
    reference = np.concatenate([np.repeat(translation_ref, 3, axis=1), np.repeat(rotation_ref, 3, axis=1)], axis=1)
    scale = np.maximum(target_amp, 0.1 * reference)
    return np.where(reference > 0, 100.0 * (meas_amp - target_amp) / np.where(scale > 0, scale, 1.0), 0.0)


def error_norm_pct(error: np.ndarray, s: LawSettings) -> float:
    """100 max over lines of |A_i - A_target,i|/|A_target,i| (norms over the six DOF)."""
    norms = np.linalg.norm(s.target_phasors, axis=1)
    return float(100.0 * np.max(np.where(norms > 0, np.linalg.norm(error, axis=1) / np.where(norms > 0, norms, 1.0), 0.0)))


def noise_limited(error: np.ndarray, noise_power: np.ndarray, window: int, weight: np.ndarray) -> np.ndarray:
    """Per line: the error is noise sized. ``noise_power`` is the floor of one windowTime window;
    the measured error of a window ``window`` long holds that window's noise (E|n|^2/window)
    and the drive's own, left by the earlier measurements it was averaged from (E|n|^2/S,
    S = ``weight``, at least one window): noise sized is |e_i|^2 <= 4 sum_d E|n_id|^2 (1/window +
    1/S), twice the RMS of that sum (pure noise exceeds it with a probability below 1e-5)."""
    floor = noise_power.sum(axis=1) * (1.0 / window + 1.0 / np.maximum(weight, 1.0))
    return (np.sum(np.abs(error) ** 2, axis=1) <= 4.0 * floor) & (noise_power.sum(axis=1) > 0)


# ---- a linear plant, fast ----------------------------------------------------------------

class LinearPlant:
    """x[k+1] = Ad x[k] + Bd u[k], sensor output y[k+1] = Cd x[k+1] + Dd u[k].

    ``u[k]`` (leg forces, N) is held over step k; ``y[k+1]`` is what a
    Co-Simulation master reads at the end of that step (direct feedthrough of
    the held force). Simulated in modal coordinates with ``lfilter``.
    """

    def __init__(self, Ad: np.ndarray, Bd: np.ndarray, Cd: np.ndarray, Dd: np.ndarray):
        self.Ad, self.Bd, self.Cd, self.Dd = Ad, Bd, Cd, Dd
        self._lam, self._V = np.linalg.eig(Ad)
        self._Binv = np.linalg.solve(self._V, Bd.astype(complex))
        self.x = np.zeros(len(Ad))   # state after the last step

    @classmethod
    def zero_order_hold(cls, M: np.ndarray, C: np.ndarray, K: np.ndarray, J: np.ndarray,
                        sensor_matrix: np.ndarray, sample_period_s: float) -> "LinearPlant":
        """Exact ZOH discretisation of M q'' + C q' + K q = J' F with sensor outputs S q''."""
        n = len(M)
        Minv = np.linalg.inv(M)
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
        B = np.vstack([np.zeros((n, 6)), Minv @ J.T])
        aug = np.zeros((2 * n + 6, 2 * n + 6))
        aug[:2 * n, :2 * n] = A * sample_period_s
        aug[:2 * n, 2 * n:] = B * sample_period_s
        E = expm(aug)
        Ad, Bd = E[:2 * n, :2 * n], E[:2 * n, 2 * n:]
        Cd = sensor_matrix @ A[n:, :]
        Dd = sensor_matrix @ B[n:, :]
        return cls(Ad, Bd, Cd, Dd)

    def response(self, z: complex | np.ndarray) -> np.ndarray:
        """Sensor output per force, y = G(z) u, of one step as a master sees it:
        G(z) = Cd (zI - Ad)^-1 Bd + Dd z^-1 (6x6 complex)."""
        n = len(self.Ad)
        return self.Cd @ np.linalg.solve(z * np.eye(n) - self.Ad, self.Bd) + self.Dd / z

    def run(self, u: np.ndarray) -> np.ndarray:
        """Apply forces u (n, 6) over n steps; returns the outputs y (n, 6) at the end of each.

        Vectorised: in modal coordinates every mode is a first-order recursion (lfilter)."""
        g = u @ self._Binv.T                                   # modal input, (n, modes)
        z0 = np.linalg.solve(self._V, self.x.astype(complex))
        z = np.empty_like(g)
        for m, lam in enumerate(self._lam):
            z[:, m], _ = lfilter([1.0], [1.0, -lam], g[:, m], zi=[lam * z0[m]])
        x = np.real(z @ self._V.T)                             # states after each step, (n, states)
        self.x = x[-1].copy()
        return x @ self.Cd.T + u @ self.Dd.T

    def step(self, u: np.ndarray) -> np.ndarray:
        """One step (a master's per-sample loop); returns y at its end."""
        self.x = self.Ad @ self.x + self.Bd @ u
        return self.Cd @ self.x + self.Dd @ u


# ---- the law, simulated against a plant -----------------------------------------------------

@dataclass
class Evaluation:
    """One evaluated window of a drive level (what the FMU reports after an acquisition)."""
    tick: int                  # the tick at which it was evaluated
    iteration: int             # drive level F_j that was measured
    state: int                 # state after the evaluation
    meas_amp: np.ndarray       # (nL, 6)
    meas_phase_deg: np.ndarray
    amp_err_pct: np.ndarray
    phase_err_deg: np.ndarray
    amp_ci_pct: np.ndarray | None = None      # 95 % half-widths (NaN without noiseWindows)
    phase_ci_deg: np.ndarray | None = None
    error_norm_pct: float = 0.0               # 100 max_i |e_i|/|A_target,i|
    window_factor: int = 1                    # the window's length, in windowTime
    sensor: SensorCheck | None = None         # the window's check of the channels

    @property
    def max_amp_err_pct(self) -> float:
        return float(np.abs(self.amp_err_pct).max())

    @property
    def max_phase_err_deg(self) -> float:
        return float(np.abs(self.phase_err_deg).max())


@dataclass
class LawRun:
    """The result of :func:`simulate`: forces at every tick and every evaluation."""
    leg_force: np.ndarray                  # (n_ticks, 6), legForce after each tick
    sensor_accel: np.ndarray               # (n_ticks, n), the input of each tick (n channels)
    evaluations: list[Evaluation] = field(default_factory=list)
    final_state: int = CONFIGURED
    model: np.ndarray | None = None        # the controller's H at the end (nL, 6, 6)
    secant_updates: np.ndarray | None = None   # per line, how many secant updates were applied
    noise_power: np.ndarray | None = None  # E|n|^2 of one window's phasor, (nL, 6), from the noise check
    ident_snr: np.ndarray | None = None    # per line (identification = 1)
    ident_cond: np.ndarray | None = None
    ident_problem: int = 0                 # IDENT_LOW_SNR or IDENT_ILL_CONDITIONED
    ident_line: int = 0                    # 1-based line of the problem
    abort_reason: int = 0                  # ABORT_LIMIT, ABORT_GREW or ABORT_STALLED
    warnings: int = 0                      # evaluated windows with a line-DOF beyond warnErrPct
    sensor_warnings: int = 0               # windows with the drive on that blamed a channel
    suspect_channel: int = 0               # the channel blamed last (1-based, 0: none)
    sensor_in_use: np.ndarray | None = None    # (n,) bool at the end
    sensor_checks: list = field(default_factory=list)   # (tick, SensorCheck, excluded) per driven window
    hard_faults: list = field(default_factory=list)     # (tick, channel) excluded as saturated or not finite


def _check_drive_levels(s: LawSettings) -> None:
    """What the FMU rejects at initialization (forceLimit, the identification's settings)."""
    if peak_force_bound(np.einsum("ild,id->il", s.model, s.target_phasors)) > s.force_limit_n:
        raise ValueError("forceLimit is below the peak leg force of F_0 (the FMU rejects it at initialization)")
    if s.identification and np.abs(identification_patterns(s)).sum(axis=0).max() > s.force_limit_n:
        raise ValueError("identLevel: the identification patterns exceed forceLimit (rejected at initialization)")


def simulate(s: LawSettings, plant: LinearPlant, n_ticks: int) -> LawRun:
    """Run the law for ticks 0..n_ticks-1 against ``plant`` (plant stepped first, then the tick).

    The coupling is the one of tests/test_controller*.py: tick k reads the
    plant output at the end of the step over which legForce of tick k-1 was held.
    Phases: the noise check (noiseWindows windows with the drive off), the identification
    (identification = 1: six pattern levels, each ramped, settled and measured), then the
    drive levels F_0, F_1, ... with the guards (see :func:`_next_level`).
    """
    _check_drive_levels(s)
    N, cycles = s.window_samples, s.cycles
    R0, R, S = s.samples(s.initial_ramp_time_s), s.samples(s.ramp_time_s), s.samples(s.settle_time_s)
    layout = np.asarray(s.sensor_matrix, float)     # S of the controller's calibration
    n_sensors = len(layout)
    force = np.zeros((n_ticks, 6))
    accel = np.zeros((n_ticks, n_sensors))
    run = LawRun(force, accel)
    in_use = s.initial_in_use.copy()                  # the FMU's inUse
    dof_map = np.asarray(s.sensor_to_dof, float)      # the map of the channels in use (sensorMap)
    sensors_determined = True
    residual_noise_sum = np.zeros(n_sensors)
    H = s.model.astype(complex).copy()               # the controller's model, updated by the secant
    patterns = identification_patterns(s) if s.identification else None
    responses = np.zeros((s.n_lines, 6, 6), complex)
    pattern = 1 if s.identification else 0           # the FMU's identPattern: 1..6 while identifying
    current = patterns[:, :, 0] if s.identification else np.einsum("ild,id->il", H, s.target_phasors)
    previous = np.zeros_like(current)
    run.secant_updates = np.zeros(s.n_lines, dtype=int)
    noise_sum, noise_count = np.zeros((s.n_lines, 6)), 0
    run.noise_power = noise_sum
    guard = _Guard(s)
    last_level = last_clock = None                   # F_(j-1) and its measurement (phase-clock frame)
    iteration = 0
    state = NOISE_CHECK if s.check_windows > 0 else RAMPING
    k = 1                    # next tick to simulate (tick 0 configured, zero force)
    last_force = force[0]

    def drive_phase(n: int, ramp: bool, off: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Ticks k..k+n-1 at the current levels (ramping over all n if ``ramp``, zero if ``off``);
        returns (ticks, the signals of the channels in use read at those ticks, 0 for the others).
        A sample beyond sensorRange or not finite excludes its channel from its tick on."""
        nonlocal k, last_force, in_use, dof_map, sensors_determined
        r = raised_cosine(np.arange(1, n + 1), n) if ramp else np.ones(n)
        n = min(n, n_ticks - k)
        r = r[:n]
        ticks = np.arange(k, k + n)
        levels = previous[None] + r[:, None, None] * (current - previous)[None]
        f = np.imag(np.einsum("ti,til->tl", np.exp(1j * line_phases(ticks, cycles, N)), levels))
        if off:
            f = np.zeros_like(f)
        held = np.vstack([last_force[None], f[:-1]]) if n else f
        y = plant.run(held) if n else np.zeros((0, n_sensors))
        force[k:k + n], accel[k:k + n] = f, y
        use = np.broadcast_to(in_use, y.shape).copy()
        with np.errstate(invalid="ignore"):
            bad = use & ~(np.abs(y) <= s.sensor_range)
        for channel in np.flatnonzero(bad.any(axis=0)):
            first = int(np.argmax(bad[:, channel]))
            use[first:, channel] = False
            in_use[channel] = False
            run.hard_faults.append((int(ticks[first]), int(channel) + 1))
        if bad.any():
            weights = np.where(in_use, s.sensor_weight, 0.0)
            sensors_determined = determined(layout, weights)
            if sensors_determined:
                dof_map = least_squares_map(layout, weights)
        if n:
            last_force = f[-1]
        k += n
        return ticks, np.where(use, y, 0.0)

    while k < n_ticks:
        if state in (RAMPING,) + STOPS:
            first = state == RAMPING and iteration == 0 and pattern == (1 if s.identification else 0)
            drive_phase(R0 if first else R, ramp=True)
            previous = current.copy()
            if state == RAMPING:
                state = SETTLING
            continue
        if state == SETTLING:
            drive_phase(S, ramp=False)
            state = ACQUIRING
            continue
        # a window (noise check, identification pattern, drive level or monitoring), evaluated
        # at the next tick
        n_window = N * (guard.window_factor if state != NOISE_CHECK and pattern == 0 else 1)
        ticks, signals = drive_phase(n_window, ramp=False, off=state == NOISE_CHECK)
        if len(ticks) < n_window or k >= n_ticks:
            break
        chan = phasors(signals, line_phases(ticks, cycles, N))
        window = guard.window_factor if state != NOISE_CHECK and pattern == 0 else 1
        residual_noise = residual_noise_sum / (max(1, s.check_windows) * window) if s.check_windows else None
        check = sensor_check(chan, layout, dof_map, in_use, residual_noise, s)
        if state == NOISE_CHECK:
            residual_noise_sum += check.residual_power
        else:
            excluded = False
            if check.blamed:
                run.sensor_warnings += 1
                run.suspect_channel = check.blamed
                without = in_use.copy()
                without[check.blamed - 1] = False
                weights = np.where(without, s.sensor_weight, 0.0)
                if (s.sensor_action == 1 and pattern == 0 and in_use.sum() > 6
                        and determined(layout, weights)):
                    # one faulty channel: the others agree once it is left out (else a calibration
                    # problem, which excluding channel after channel would only make worse)
                    candidate = least_squares_map(layout, weights)
                    rest = sensor_check(chan, layout, candidate, without, residual_noise, s)
                    if rest.consistent(s):
                        in_use, dof_map, excluded = without, candidate, True
            run.sensor_checks.append((k, check, excluded))
        clock = chan @ dof_map.T
        measured = relative_phase(clock, s.target_phase_deg)
        finite = bool(np.all(np.isfinite(clock))) and sensors_determined
        if state == NOISE_CHECK:
            noise_sum += np.abs(clock) ** 2
            noise_count += 1
            decision = STOPPED_OTHER if not finite else (RAMPING if noise_count == s.check_windows else NOISE_CHECK)
            if decision == RAMPING:
                run.noise_power = noise_sum / noise_count
        elif pattern > 0:
            responses[:, :, pattern - 1] = clock
            decision = STOPPED_OTHER if not finite else RAMPING
            if finite and pattern == 6:
                decision, H = _identify(s, run, patterns, responses, H)
                nxt = np.einsum("ild,id->il", H, s.target_phasors)     # F_0 = H A, H identified
                if decision == RAMPING and peak_force_bound(nxt) > s.force_limit_n:
                    decision = STOPPED_FORCE_LIMIT
        else:
            decision, nxt, H_next, applied, ev = _evaluate(s, run, guard, state, iteration, k, measured, clock,
                                                         current, H, last_level, last_clock, finite, excluded)
            ev.sensor = check
            run.evaluations.append(ev)
        if decision == state:
            continue              # back-to-back windows: the evaluation tick is the first of the next one
        # the evaluation tick itself still drives the level it measured
        drive_phase(1, ramp=False, off=state == NOISE_CHECK)
        if decision in STOPS:            # ramp down from what was driven
            previous, current = (np.zeros_like(current) if state == NOISE_CHECK else current), np.zeros_like(current)
        elif state == NOISE_CHECK:
            pass                          # on to the first ramp: from zero to pattern 1 or F_0
        elif pattern > 0:
            previous, current = current, (patterns[:, :, pattern] if pattern < 6 else nxt)
            pattern = pattern + 1 if pattern < 6 else 0
        elif decision == RAMPING:
            last_level, last_clock = current, clock
            H = H_next
            run.secant_updates += applied
            previous, current, iteration = current, nxt, iteration + 1
        state = decision
    run.final_state = state
    run.model = H
    run.sensor_in_use = in_use
    return run


def _identify(s: LawSettings, run: LawRun, patterns, responses, H):
    """After the sixth pattern: H from the patterns, its checks; returns (decision, model)."""
    run.ident_snr = identification_snr(responses, run.noise_power)
    run.ident_cond = condition_frobenius(responses)
    for i in range(s.n_lines):
        if not run.ident_snr[i] >= s.ident_min_snr:
            run.ident_problem, run.ident_line = IDENT_LOW_SNR, i + 1
            return STOPPED_IDENTIFICATION, H
        if not run.ident_cond[i] <= s.ident_max_cond:
            run.ident_problem, run.ident_line = IDENT_ILL_CONDITIONED, i + 1
            return STOPPED_IDENTIFICATION, H
    return RAMPING, identified_model(patterns, responses)


class _Guard:
    """The guards' memory: the best drive level so far, growths in a row, updates since the best;
    the finishing's: the window's length (in windows of windowTime) and per line the summed
    length of the noise-limited windows being averaged."""

    def __init__(self, s: LawSettings):
        self.best_norm = np.inf
        self.best_level = self.best_error = None
        self.growths = 0
        self.since_best = 0
        self.window_factor = 1
        self.weight = np.zeros(s.n_lines)


def _evaluate(s, run, guard, state, iteration, tick, measured, clock, current, H, last_level, last_clock, valid,
              excluded=False):
    """A drive level's window: errors, confidence, the guards and eq. (12). ``excluded``: a channel
    left the fit at this window (no secant step across it; the step control starts afresh).

    Returns (decision, F_(j+1), the secant-updated model, lines updated, the evaluation)."""
    amp, phase = np.abs(measured), np.degrees(np.angle(measured))
    amp_err = amplitude_errors_pct(amp, s.target_amp)
    error = measured - s.target_phasors
    window = guard.window_factor               # this window's length in windowTime
    noise_power = run.noise_power / window     # white near the line: the phasor's variance ~ 1/length
    amp_ci, phase_ci = confidence_95(measured, noise_power, s)
    ev = Evaluation(tick, iteration, state, amp, phase, amp_err, phase_errors_deg(phase, s.target_phase_deg, s.target_amp),
                    amp_ci, phase_ci, error_norm_pct(error, s), window)
    H_next, applied = H, np.zeros(s.n_lines, bool)
    if s.model_update == 1 and iteration >= 1 and last_level is not None and not excluded:
        H_next, applied = secant_update(H, current - last_level, clock - last_clock, s, run.noise_power)
    # noise-aware finishing: a noise-sized line's drive becomes the running average of its
    # corrections, weighted by window length (gain K W/sum W); all lines noise-sized: the next
    # window is twice as long, up to windowMaxFactor
    limited = noise_limited(error, run.noise_power, window, guard.weight)
    weight = np.where(limited, guard.weight + window, window)
    gains = s.gains * window / weight
    nxt = current - gains[:, None] * np.einsum("ild,id->il", H_next, error)
    noise_norm = error_norm_pct(np.sqrt(run.noise_power), s)
    grew = (not excluded and iteration >= 1
            and ev.error_norm_pct > guard.best_norm + max(s.growth_tol_pct, 3.0 * noise_norm))
    guard_err = np.max(np.abs(guard_errors_pct(amp, s.target_amp, s.upper_radius_m)))
    if guard_err > s.warn_err_pct:
        run.warnings += 1
    if not valid:
        decision = STOPPED_OTHER
    elif guard_err > s.abort_err_pct:
        decision, run.abort_reason = ABORTED, ABORT_LIMIT
    elif state != ACQUIRING:
        decision = state
    elif ev.max_amp_err_pct < s.amp_tol_pct and ev.max_phase_err_deg < s.phase_tol_deg:
        decision = CONVERGED
    elif iteration >= s.max_iterations:
        decision = FINISHED
    elif grew and guard.growths >= 1:
        decision, run.abort_reason = ABORTED, ABORT_GREW
    elif (guard.since_best + 1 >= s.stall_iterations and not ev.error_norm_pct < guard.best_norm
          and guard_err > s.warn_err_pct and not excluded):
        decision, run.abort_reason = ABORTED, ABORT_STALLED
    else:
        decision = RAMPING
    if grew:
        # step control: back to the best level with half the step the (updated) model asks for
        nxt = guard.best_level - 0.5 * gains[:, None] * np.einsum("ild,id->il", H_next, guard.best_error)
    if decision == RAMPING and peak_force_bound(nxt) > s.force_limit_n:
        decision = STOPPED_FORCE_LIMIT
    if decision == RAMPING:
        guard.weight = weight
        guard.window_factor = min(2 * window, s.window_max_factor) if np.all(limited) else window
        guard.growths = guard.growths + 1 if grew else 0
        if ev.error_norm_pct < guard.best_norm or excluded:
            guard.best_norm, guard.best_level, guard.best_error, guard.since_best = ev.error_norm_pct, current, error, 0
        else:
            guard.since_best += 1
    ev.state = decision
    return decision, nxt, H_next, applied, ev
