"""The data a master hands over at the end of every acquisition and of the run.

- :class:`IterationRecord`: one completed acquisition: the controller's own
  measurement of every line and DOF (from the noisy accelerometers) and the
  master's measurement of the plant's true ``platformAccel`` over the same window;
- :class:`Series`: the logged time series of the run;
- :class:`Outcome`: how the run ended.

Plain containers: numerics are in :mod:`mvp.report`, files in :mod:`mvp.writer`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["IterationRecord", "Series", "Outcome"]




@dataclass
class IterationRecord:
    """One completed acquisition: the response to drive level F_j (j = ``iteration``, 0 = F0 = H A).

    Arrays have shape (n_lines, 6); amplitudes in m/s2 / rad/s2, phases in deg (relative phase).
    """
    iteration: int
    time_s: float                      # end of the acquisition window (s)
    state: int                         # controller state right after the acquisition
    measured_amplitude: np.ndarray     # the controller's measurement (noisy accelerometers)
    measured_phase_deg: np.ndarray
    true_amplitude: np.ndarray | None = None     # the master's, from the plant's platformAccel
    true_phase_deg: np.ndarray | None = None
    reference_phase_deg: float | None = None   # absolute sine phase of true Ax, line 1 (t from 0)
    controller_max_amplitude_error_pct: float | None = None   # as the controller reports it
    controller_max_phase_error_deg: float | None = None
    peak_leg_force_N: float | None = None         # max |leg force| over the window
    amplitude_ci_pct: np.ndarray | None = None    # 95 % half-width of each amplitude error (from the
    phase_ci_deg: np.ndarray | None = None        #   controller's noise check; None without one)
    sensors_in_use: tuple[int, ...] | None = None  # accelerometer channels the controller used (1-based)
    # with an uncertainty budget (mvp.uncertainty): the noise's own part of the intervals above,
    # which then also hold the calibration's and the acquisition chain's
    noise_amplitude_ci_pct: np.ndarray | None = None
    noise_phase_ci_deg: np.ndarray | None = None


@dataclass
class Series:
    """Logged time series, row k at t_k = k step_s (shapes (n,) and (n, 6)).

    ``leg_force_N`` is the force held over [t_k, t_k+1); the accelerations are the
    plant's outputs at t_k; ``controller_input`` is what the controller read at t_k
    (accelerometers after noise and ADC).
    """
    time_s: np.ndarray
    platform_accel: np.ndarray         # m/s2, rad/s2
    sensor_accel: np.ndarray           # m/s2, clean
    controller_input: np.ndarray       # m/s2, noisy
    leg_force_N: np.ndarray            # N
    events: list[tuple[float, int, int]] = field(default_factory=list)   # (t_s, iteration, state) at changes
    #: a sweep's: the SweepController's clock at t_k, (n, 4) columns contract.SWEEP_CLOCK (else None)
    sweep_clock: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.time_s)

    def decimated(self, factor: int) -> "Series":
        """Every ``factor``-th row (for storage; the spectra use the full-rate series)."""
        if factor <= 1:
            return self
        s = slice(None, None, factor)
        return Series(self.time_s[s], self.platform_accel[s], self.sensor_accel[s],
                      self.controller_input[s], self.leg_force_N[s], list(self.events),
                      None if self.sweep_clock is None else self.sweep_clock[s])


@dataclass
class Outcome:
    """How a run ended."""
    # the controller's endings (mvp.contract's state tables: converged, max-iterations, force-limit,
    # stopped, identification-failed, aborted; a sweep's completed, completed-with-warnings), or
    # the master's: diverged, time-limit, interrupted, error, starting, running
    status: str
    message: str = ""
    simulated_time_s: float = 0.0
    wall_time_s: float = 0.0
    steps: int = 0
    setup_time_s: float = 0.0   # loading and initialising the FMUs
    fmu_time_s: dict[str, float] = field(default_factory=dict)   # doStep wall time per FMU, if measured
    exchange_time_s: float = 0.0   # fmi2Get/SetReal/Integer wall time (inside the FMUs + ctypes), if measured
    core_time_s: float = 0.0   # wall time inside the stepping core's C calls (the FMUs and the C loop)


